"""Config: TOML/dict round trips, validation errors naming the field, gait
parameters by name (API contract)."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

import rorag

DAEMON_FILE = """
# a full daemon config file: core tables plus the daemon's own
[gait]
thigh_amplitude_deg = 42.5
thigh_offset_deg = 18.0
knee_stance_flexion_deg = 9.0
knee_stance_extension_deg = 4.0
knee_swing_flexion_deg = 55.0
knee_swing_extension_deg = 60.0
cycle_time_s = 1.05
stance_time_s = 0.61
knee_offset_deg = 3.5

[sync]
mode = "previous-cycle"
kp_per_deg = 0.02

[ipc]
instance = "left-knee"

[loop]
deadline_ms = 25.0
wait = "busy"

[recorder]
path = "/var/lib/rorag/run.mcap"
rotate_size_bytes = 268435456

[realtime]
fifo_priority = 80
cpu_affinity = [1]
"""


def test_defaults_are_valid() -> None:
    cfg = rorag.Config()
    assert cfg.mode in rorag.MODES
    assert cfg.knee_swing_extension_deg == pytest.approx(
        cfg.knee_swing_flexion_deg + cfg.knee_stance_flexion_deg - cfg.knee_stance_extension_deg
    )
    rorag.Generator(cfg)


def test_load_config_accepts_daemon_file_and_keeps_daemon_tables(tmp_path: Path) -> None:
    p = tmp_path / "rorag.toml"
    p.write_text(DAEMON_FILE)
    cfg = rorag.load_config(p)
    assert cfg.mode == "previous-cycle"
    assert cfg.cycle_time_s == 1.05 and cfg["T2"] == 0.61 and cfg.get("sync.kp_per_deg") == 0.02
    # The daemon tables are typed (the daemon's defaults for keys not given).
    extra = cfg.extra
    assert set(extra) == {"ipc", "loop", "recorder", "realtime", "live"}
    assert extra["live"]["enabled"] is False  # default: no live view
    assert extra["ipc"]["instance"] == "left-knee"
    assert extra["loop"]["deadline_ms"] == 25.0 and extra["loop"]["wait"] == "busy"
    assert extra["recorder"]["path"] == "/var/lib/rorag/run.mcap"
    assert extra["recorder"]["rotate_size_bytes"] == 268435456
    assert extra["recorder"]["enabled"] is False  # default
    assert extra["realtime"] == {"lock_memory": False, "fifo_priority": 80, "cpu_affinity": [1]}
    assert cfg.get("loop.deadline_ms") == 25.0
    again = rorag.Config.from_toml(cfg.to_toml())
    assert again == cfg
    assert again.extra == cfg.extra
    assert cfg.to_toml().index("[gait]") < cfg.to_toml().index("[cpg]") < cfg.to_toml().index("[ipc]")


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ("[sync]", "[synk]", "synk"),  # unknown core table
        ("[recorder]", "[dampr]", "dampr"),  # unknown table (a typo of [damper])
        ("kp_per_deg", "kp_per_degree", "kp_per_degree"),  # unknown core key
        ("wait = ", "busy_poll = ", "busy_poll"),  # unknown daemon key
        ("fifo_priority", "priority", "priority"),
    ],
)
def test_unknown_tables_and_keys_are_refused_with_file_and_line(tmp_path: Path, old: str, new: str,
                                                                 needle: str) -> None:
    text = DAEMON_FILE.replace(old, new, 1)
    line = next(i for i, l in enumerate(text.splitlines(), start=1) if needle in l)
    p = tmp_path / "typo.toml"
    p.write_text(text)
    with pytest.raises(rorag.ConfigError) as e:
        rorag.load_config(p)
    assert str(e.value).startswith(f"{p}:{line}:"), str(e.value)
    assert needle in str(e.value)
    assert e.value.field is None and e.value.reason == "parse"
    with pytest.raises(rorag.ConfigError, match=f"^{line}:"):
        rorag.Config.from_toml(text)


def test_daemon_values_are_validated_naming_the_field(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(DAEMON_FILE.replace("fifo_priority = 80", "fifo_priority = 120"))
    with pytest.raises(rorag.ConfigError) as e:
        rorag.load_config(p)
    assert e.value.field == "realtime.fifo_priority", str(e.value)
    assert str(p) in str(e.value)
    cfg = rorag.Config()
    with pytest.raises(rorag.ConfigError) as e:
        cfg["loop.deadline_ms"] = -1.0
    assert e.value.field == "loop.deadline_ms"


def test_toml_and_dict_round_trips_are_exact(walk_config: rorag.Config, tmp_path: Path) -> None:
    d = walk_config.to_dict()
    assert set(d) >= {"gait", "cpg", "sync", "filter", "damper"}
    assert rorag.Config.from_dict(d) == walk_config
    assert rorag.Config(d) == walk_config
    p = tmp_path / "c.toml"
    rorag.save_config(walk_config, p)
    back = rorag.load_config(p)
    assert back == walk_config
    for k, v in walk_config.gait_params().items():
        assert back.gait_params()[k] == v  # exact, not approx


def test_gait_parameters_by_name_and_symbol() -> None:
    cfg = rorag.Config()
    names = {
        "At": "thigh_amplitude_deg", "ht": "thigh_offset_deg", "Ak1": "knee_stance_flexion_deg",
        "Ak2": "knee_stance_extension_deg", "Ak3": "knee_swing_flexion_deg", "T": "cycle_time_s",
        "T2": "stance_time_s",
    }
    for sym, field in names.items():
        assert cfg[sym] == getattr(cfg, field) == cfg[field] == cfg[f"gait.{field}"]
    cfg.cycle_time_s = 1.3
    cfg["T2"] = 0.8
    cfg.knee_swing_flexion_deg = 50.0
    cfg["ht"] = 12.0
    assert (cfg.cycle_time_s, cfg.stance_time_s, cfg["Ak3"], cfg.thigh_offset_deg) == (1.3, 0.8, 50.0, 12.0)
    assert cfg["Ak4"] == cfg.knee_swing_extension_deg == 50.0 + cfg["Ak1"] - cfg["Ak2"]
    cfg["mode"] = "open-loop"
    assert cfg.mode == "open-loop"
    cfg.mode = "previous_cycle"
    assert cfg.mode == "previous-cycle"
    cfg["sync.kt_rad_per_s2"] = 3
    assert cfg.get("sync.kt_rad_per_s2") == 3.0


def test_setting_knee_amplitude_moves_derived_ak4(tmp_path: Path) -> None:
    p = tmp_path / "rorag.toml"
    p.write_text(DAEMON_FILE)  # states Ak4 = 60
    cfg = rorag.load_config(p)
    cfg.knee_swing_flexion_deg = 50.0  # a stale stated Ak4 must not veto it
    assert cfg.knee_swing_extension_deg == 50.0 + 9.0 - 4.0


def test_replace_changes_several_fields_atomically() -> None:
    cfg = rorag.Config()
    with pytest.raises(rorag.ConfigError):
        cfg.stance_time_s = 2.0  # T2 > T (1.1): refused alone
    new = cfg.replace(T=3.0, T2=2.0)
    assert (new.cycle_time_s, new.stance_time_s) == (3.0, 2.0)
    assert cfg.cycle_time_s == 1.1  # unchanged


@pytest.mark.parametrize(
    "name, value, field",
    [
        ("T", 0.1, "gait.cycle_time_s"),
        ("T", math.nan, "gait.cycle_time_s"),
        ("T2", 0.0, "gait.stance_time_s"),
        ("At", -3.0, "gait.thigh_amplitude_deg"),
        ("Ak1", 0.0, "gait.knee_stance_flexion_deg"),
        ("Ak2", 500.0, "gait.knee_stance_extension_deg"),
        ("ht", 200.0, "gait.thigh_offset_deg"),
        ("sync.tick_period_s", 5.0, "sync.tick_period_s"),
        ("filter.thigh_cutoff_hz", 0.0, "filter.thigh_cutoff_hz"),
        ("damper.i_safe_a", 99.0, "damper.i_safe_a"),
    ],
)
def test_invalid_value_raises_config_error_naming_field(name: str, value: float, field: str) -> None:
    cfg = rorag.Config()
    before = cfg.to_dict()
    with pytest.raises(rorag.ConfigError) as e:
        cfg[name] = value
    assert isinstance(e.value, ValueError)
    assert e.value.field == field, str(e.value)
    assert field in str(e.value)
    assert cfg.to_dict() == before  # nothing changed


def test_ak4_mismatch_in_file(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(DAEMON_FILE.replace("knee_swing_extension_deg = 60.0", "knee_swing_extension_deg = 61.0"))
    with pytest.raises(rorag.ConfigError) as e:
        rorag.load_config(p)
    assert e.value.field == "gait.knee_swing_extension_deg"
    assert e.value.reason == "ak4-mismatch"
    assert str(p) in str(e.value)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[gait\n", "not valid TOML"),
        ("[sync]\nmode = 'paper'\n", "gait"),  # [gait] is required
        (DAEMON_FILE.replace("kp_per_deg", "kp_per_degree"), "kp_per_degree"),  # unknown field
        (DAEMON_FILE.replace('mode = "previous-cycle"', 'mode = "fastest"'), "fastest"),
        (DAEMON_FILE.replace("cycle_time_s = 1.05", 'cycle_time_s = "slow"'), "cycle_time_s"),
    ],
)
def test_unparsable_files_raise_config_error(tmp_path: Path, text: str, needle: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(rorag.ConfigError) as e:
        rorag.load_config(p)
    assert needle in str(e.value)
    assert e.value.field is None and e.value.reason == "parse"


def test_missing_file_is_os_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        rorag.load_config(tmp_path / "nope.toml")


def test_unknown_names_and_bad_types() -> None:
    cfg = rorag.Config()
    with pytest.raises(rorag.ConfigError) as e:
        cfg["gait.knee_height"] = 1.0
    assert e.value.reason == "unknown-field"
    with pytest.raises(rorag.ConfigError):
        cfg.get("nonsense")
    with pytest.raises(ValueError):
        cfg.mode = "fastest"
    with pytest.raises(TypeError):
        cfg.cycle_time_s = "slow"  # type: ignore[assignment]
    with pytest.raises(TypeError):
        cfg["T"] = object()
    with pytest.raises(rorag.ConfigError):
        rorag.Config.from_dict({"gait": {"cycle_time_s": 1.0}})  # incomplete [gait]


def test_pickle_round_trip(tmp_path: Path) -> None:
    import pickle

    p = tmp_path / "rorag.toml"
    p.write_text(DAEMON_FILE)
    cfg = rorag.load_config(p)
    back = pickle.loads(pickle.dumps(cfg))
    assert back == cfg and back.extra == cfg.extra


def test_copies_are_independent() -> None:
    cfg = rorag.Config()
    for other in (cfg.copy(), copy.copy(cfg), copy.deepcopy(cfg)):
        other.cycle_time_s = 2.0
        assert cfg.cycle_time_s == 1.1
    assert "T=1.1" in repr(cfg)
    assert cfg != 1


def test_a_retired_key_loads_with_a_deprecation_warning(tmp_path: Path) -> None:
    text = rorag.Config().to_toml().replace("[sync]\n", "[sync]\nlock_bandwidth_hz = 0.2\n", 1)
    assert "lock_bandwidth_hz" in text
    with pytest.warns(DeprecationWarning, match="lock_bandwidth_hz.*no longer used"):
        cfg = rorag.Config.from_toml(text)
    assert cfg.to_toml() == rorag.Config().to_toml()
    path = tmp_path / "old.toml"
    path.write_text(text)
    with pytest.warns(DeprecationWarning, match=r"old\.toml:\d+: `sync\.lock_bandwidth_hz`"):
        rorag.load_config(path)
