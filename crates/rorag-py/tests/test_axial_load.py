"""The optional axial-load channel (the pylon's load cell, N): ``process``
and ``step`` take it as arrays, scalars or a table's ``axial_load_n``
column, it changes the damper current exactly as ``rorag replay`` does
with the CSV column, NaN means "no load cell", and ``read_walk`` reads the
column with the CLI's rules."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest

import rorag
from test_cli_identity import assert_bit_identical, cli_replay
from test_generator import same_bits


def stance_load(walk: Dict[str, np.ndarray]) -> np.ndarray:
    """A load cell's reading: body weight while the thigh moves back (a rough
    stance), none while it swings forward."""
    rate = np.gradient(walk["thigh_deg"], walk["t_s"])
    return np.where(rate < 0.0, 750.0, 0.0)


def test_nan_load_is_no_load_cell(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    n = 4000
    t, th, kn = walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n]
    without = rorag.Generator(walk_config).process(t, th, kn)
    same_bits(without, rorag.Generator(walk_config).process(t, th, kn, axial_load=np.full(n, np.nan)))


def test_a_held_load_holds_the_knee(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    n = 6000
    t, th, kn = walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n]
    i_safe = walk_config.get("damper.i_safe_a")
    loaded = rorag.Generator(walk_config).process(t, th, kn, axial_load=np.full(n, 800.0))
    unloaded = rorag.Generator(walk_config).process(t, th, kn, axial_load=np.zeros(n))
    walking = (loaded["gait_state"] == 2) & (unloaded["gait_state"] == 2)
    assert walking.sum() > 1000
    # A held knee is a current at or above i_safe_a. From terminal swing
    # through loading response a knee low in its swing is held on any cell
    # (it is about to be loaded; docs/MODEL.md section 6); between them only
    # the support decides: the loaded walk holds its knee whenever it does
    # not extend, but for each stride's pre-swing release (which the landing
    # ends although this cell never reads a toe-off), and the unloaded one
    # only tracks. Were the load lost, the two would agree.
    phase = loaded["gait_phase"]
    support = walking & (phase >= 0.1) & (phase < 0.87)
    assert support.sum() > 1000
    held_loaded = np.mean(loaded["damper_current_a"][support] >= i_safe)
    held_unloaded = np.mean(unloaded["damper_current_a"][support] >= i_safe)
    assert held_loaded > held_unloaded + 0.15 and held_unloaded < 0.02, (held_loaded, held_unloaded)


def test_table_column_array_and_steps_agree(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    n = 3000
    t, th, kn = walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n]
    load = stance_load(walk)[:n]
    arrays = rorag.Generator(walk_config).process(t, th, kn, axial_load=load)
    table = {"t_s": t, "thigh_deg": th, "knee_deg": kn, "axial_load_n": load}
    same_bits(arrays, rorag.Generator(walk_config).process(table))
    pd = pytest.importorskip("pandas")
    same_bits(arrays, rorag.Generator(walk_config).process(pd.DataFrame(table)))
    g = rorag.Generator(walk_config)
    rows = [g.step(t[i], th[i], kn[i], axial_load_n=float(load[i])) for i in range(n)]
    for k in ("damper_current_a", "knee_ref_deg", "status"):
        assert np.array_equal(np.asarray([r[k] for r in rows]), arrays[k]), k
    # The load really mattered here.
    assert not np.array_equal(arrays["damper_current_a"],
                              rorag.Generator(walk_config).process(t, th, kn)["damper_current_a"])


def test_a_pickled_generator_continues_with_its_loads(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    n = 2000
    t, th, kn = walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n]
    load = stance_load(walk)[:n]
    g = rorag.Generator(walk_config)
    g.process(t[:1000], th[:1000], kn[:1000], axial_load=load[:1000])
    g.step(t[1000], th[1000], kn[1000], axial_load_n=float(load[1000]))
    copy = pickle.loads(pickle.dumps(g))
    rest = (t[1001:], th[1001:], kn[1001:])
    same_bits(g.process(*rest, axial_load=load[1001:]), copy.process(*rest, axial_load=load[1001:]))


def test_bad_load_arrays_are_input_errors(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    t, th = walk["t_s"][:100], walk["thigh_deg"][:100]
    with pytest.raises(rorag.InputError, match="axial_load has 99"):
        rorag.Generator(walk_config).process(t, th, axial_load=np.zeros(99))
    # Out of range or infinite: no load cell, never a refused row.
    out = rorag.Generator(walk_config).process(t, th, axial_load=np.full(100, np.inf))
    same_bits(out, rorag.Generator(walk_config).process(t, th))


def test_read_walk_reads_the_column_like_the_cli(tmp_path: Path) -> None:
    path = tmp_path / "w.csv"
    path.write_text("t_s,thigh_deg,axial_load_n\n0,1,700.5\n0.01,2,\n")
    w = rorag.read_walk(path)
    assert w["axial_load_n"][0] == 700.5 and np.isnan(w["axial_load_n"][1])
    path.write_text("t_s,thigh_deg\n0,1\n")
    assert "axial_load_n" not in rorag.read_walk(path)
    path.write_text("t_s,thigh_deg,axial_load_n\n0,1,700\n0.01,2,heavy\n")
    with pytest.raises(rorag.InputError, match="w.csv:3: column `axial_load_n`: `heavy` is not a number"):
        rorag.read_walk(path)


def test_process_with_a_load_column_is_bit_identical_to_cli_replay(
        rorag_bin: Path, walk: Dict[str, np.ndarray], walk_config: rorag.Config, tmp_path: Path) -> None:
    n = 4000
    cols = {"t_s": walk["t_s"][:n], "thigh_deg": walk["thigh_deg"][:n], "knee_deg": walk["knee_deg"][:n],
            "axial_load_n": stance_load(walk)[:n]}
    path = tmp_path / "loaded.csv"
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(cols[c][i])) for c in cols) + "\n")
    cfg_path = tmp_path / "cfg.toml"
    rorag.save_config(walk_config, cfg_path)
    cli = cli_replay(rorag_bin, cfg_path, path, tmp_path / "out.csv", None)
    py = rorag.Generator(walk_config).process(rorag.read_walk(path))
    assert_bit_identical(py, cli, "with a load column")


def test_a_knee_column_by_another_name_warns(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    n = 2000
    table = {"t_s": walk["t_s"][:n], "thigh_deg": walk["thigh_deg"][:n], "knee": walk["knee_deg"][:n]}
    with pytest.warns(rorag.ColumnWarning, match="'knee'"):
        out = rorag.Generator(walk_config).process(table)
    # Thigh only, as warned: every row flags the missing knee.
    assert np.all(out["status"] & rorag.STATUS_BITS["KNEE_MISSING"])


def test_calibrate_and_process_take_a_walk_path(walk_paths: List[Path]) -> None:
    path = walk_paths[0]
    table = rorag.read_walk(path)
    assert rorag.calibrate(path).to_dict() == rorag.calibrate(table).to_dict()
    cfg = rorag.calibrate(table)
    same_bits(rorag.Generator(cfg).process(path), rorag.Generator(cfg).process(table))


def test_a_flipped_thigh_warns(walks: Dict[str, Dict[str, np.ndarray]], walk_config: rorag.Config) -> None:
    import warnings as w

    for name, walk in walks.items():
        t, th, kn = walk["t_s"], walk["thigh_deg"], walk["knee_deg"]
        with w.catch_warnings():
            w.simplefilter("error", rorag.UnitWarning)
            rorag.Generator(walk_config).process(t, th, kn)  # the right sign: silent
            rorag.Generator(walk_config).process(t, th)
        with pytest.warns(rorag.UnitWarning, match="sign flipped"):
            rorag.Generator(walk_config).process(t, -th, kn)
        if "middle" not in name:
            # Thigh only, this walk's flipped thigh rises 53 % of the time:
            # too near a half to judge (SIGN_RISING_MAX).
            with pytest.warns(rorag.UnitWarning, match="sign flipped"):
                rorag.Generator(walk_config).process(t, -th)
        with pytest.raises(rorag.InputError, match="sign flipped"):
            rorag.calibrate(t, -th, kn, strict=True)
