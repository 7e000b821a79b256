"""Generator: output layout, determinism, batch == step == chunked batches,
GIL released during batch work."""

from __future__ import annotations

import pickle
import threading
import time
from typing import Dict

import numpy as np
import pytest

import rorag


def same_bits(a: Dict[str, np.ndarray], b: Dict[str, np.ndarray]) -> None:
    for k in rorag.COLUMNS:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype == np.float64:
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), k
        else:
            assert np.array_equal(x, y), k


def test_output_columns_and_dtypes(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    out = rorag.Generator(walk_config).process(walk["t_s"], walk["thigh_deg"], walk["knee_deg"])
    assert list(out) == list(rorag.COLUMNS) == [
        "t_s", "thigh_deg", "thigh_ref_deg", "knee_ref_deg", "damper_current_a",
        "omega_rad_s", "thigh_filtered_deg", "phase_a", "phase_b", "status",
        "gait_state", "gait_phase",
    ]
    n = len(walk["t_s"])
    for k, v in out.items():
        assert v.shape == (n,), k
    assert out["phase_a"].dtype == bool and out["phase_b"].dtype == bool
    assert out["status"].dtype == np.uint32
    assert out["gait_state"].dtype == np.uint8 and set(np.unique(out["gait_state"])) <= {0, 1, 2}
    assert out["gait_phase"].dtype == np.float64
    assert np.all((out["gait_phase"] >= 0.0) & (out["gait_phase"] < 1.0))
    assert out["t_s"] is not walk["t_s"] and np.array_equal(out["t_s"], walk["t_s"])
    assert np.all(np.isfinite(out["thigh_ref_deg"])) and np.all(np.isfinite(out["knee_ref_deg"]))
    cfg = walk_config
    assert out["damper_current_a"].min() >= cfg.get("damper.i_min_a")
    assert out["damper_current_a"].max() <= cfg.get("damper.i_max_a")


@pytest.mark.parametrize("mode", rorag.MODES)
def test_deterministic_and_batch_equals_steps_and_chunks(walk: Dict[str, np.ndarray], walk_config: rorag.Config,
                                                         mode: str) -> None:
    n = 3000
    t, th, kn = walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n]
    whole = rorag.Generator(walk_config, mode).process(t, th, kn)
    same_bits(whole, rorag.Generator(walk_config, mode).process(t, th, kn))

    g = rorag.Generator(walk_config, mode)
    parts = [g.process(t[a:b], th[a:b], kn[a:b]) for a, b in ((0, 1), (1, 1000), (1000, 1001), (1001, n))]
    same_bits(whole, {k: np.concatenate([p[k] for p in parts]) for k in rorag.COLUMNS})

    g = rorag.Generator(walk_config, mode)
    rows = [g.step(t[i], th[i], kn[i]) for i in range(n)]
    stepped = {k: np.array([r[k] for r in rows], dtype=whole[k].dtype) for k in rorag.COLUMNS}
    same_bits(whole, stepped)
    assert g.counters == {"accepted": n, "rejected": 0, "consecutive_rejected": 0,
                          "gaits": g.counters["gaits"]}
    assert g.counters["gaits"] > 0

    g.reset()
    same_bits(whole, g.process(t, th, kn))

    # The streaming paths: Python floats to step() and to process(), and
    # one-row float64 chunks, all bit-identical to the batch; a generator
    # pickled after them continues the same.
    tl, thl, knl = t.tolist(), th.tolist(), kn.tolist()
    g = rorag.Generator(walk_config, mode)
    rows = [g.step(tl[i], thl[i], knl[i]) if i % 3 == 0 else g.process(tl[i], thl[i], knl[i]) if i % 3 == 1
            else {k: v[0] for k, v in g.process(t[i:i + 1], th[i:i + 1], kn[i:i + 1]).items()}
            for i in range(n - 100)]
    copy = pickle.loads(pickle.dumps(g))
    rows += [copy.step(tl[i], thl[i], knl[i]) for i in range(n - 100, n)]
    streamed = {k: np.array([r[k] for r in rows], dtype=whole[k].dtype) for k in rorag.COLUMNS}
    same_bits(whole, streamed)


def test_a_streamed_row_reads_as_the_dict_of_its_columns(walk: Dict[str, np.ndarray],
                                                          walk_config: rorag.Config) -> None:
    import collections.abc
    import json

    import pandas as pd

    n = 200
    t, th, kn = walk["t_s"][:n].tolist(), walk["thigh_deg"][:n].tolist(), walk["knee_deg"][:n].tolist()
    whole = rorag.Generator(walk_config).process(np.array(t), np.array(th), np.array(kn))
    g = rorag.Generator(walk_config)
    rows = [g.step(t[i], th[i], kn[i]) for i in range(n)]
    row = rows[-1]
    assert isinstance(row, rorag.Row) and isinstance(row, collections.abc.Mapping)
    assert list(row) == list(row.keys()) == rorag.COLUMNS and len(row) == len(rorag.COLUMNS)
    plain = {k: whole[k][-1].item() for k in rorag.COLUMNS}
    assert dict(row) == plain and row.to_dict() == plain and row == plain and plain == row and not row != plain
    assert row == rows[-1] and row != rows[-2] and row != [1, 2]
    assert [type(v) for v in row.values()] == [type(v) for v in plain.values()]  # Python scalars
    assert row.items() == list(plain.items())
    assert "knee_ref_deg" in row and "knee" not in row and 3 not in row
    assert row.get("knee", "none") == "none" and row.get("status") == plain["status"]
    with pytest.raises(KeyError, match="knee_angle"):
        row["knee_angle"]
    with pytest.raises(TypeError):
        row["knee_ref_deg"] = 0.0  # type: ignore[index]
    assert pickle.loads(pickle.dumps(row)) == plain and json.loads(json.dumps(row.to_dict())) == plain
    assert "knee_ref_deg" in repr(row)
    table = pd.DataFrame(rows)
    assert list(table.columns) == rorag.COLUMNS
    same_bits(whole, {k: table[k].to_numpy(dtype=whole[k].dtype) for k in rorag.COLUMNS})


def test_mode_argument_overrides_config(walk_config: rorag.Config) -> None:
    cfg = walk_config.copy()
    cfg.mode = "open-loop"
    assert rorag.Generator(cfg).mode == "open-loop"
    g = rorag.Generator(cfg, mode="paper")
    assert g.mode == "paper" and g.config.mode == "paper"
    g.mode = "previous-cycle"
    assert g.mode == "previous-cycle"
    with pytest.raises(ValueError, match="valid modes"):
        rorag.Generator(cfg, mode="fast")
    with pytest.raises(TypeError):
        rorag.Generator({"gait": {}})  # type: ignore[arg-type]


def test_modes_differ_and_open_loop_ignores_wearer(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    outs = rorag.run_modes(walk_config, walk["t_s"], walk["thigh_deg"], walk["knee_deg"])
    assert set(outs) == set(rorag.MODES)
    assert not np.array_equal(outs["paper"]["thigh_ref_deg"], outs["open-loop"]["thigh_ref_deg"])
    # open loop: while walking, the same reference whatever the wearer does
    # (the gait state still follows the wearer: switched off here)
    cfg = walk_config.copy()
    cfg["gait_state.enabled"] = False
    g = rorag.Generator(cfg, "open-loop")
    plain = g.process(walk["t_s"], walk["thigh_deg"], walk["knee_deg"])
    shifted = rorag.Generator(cfg, "open-loop").process(walk["t_s"], walk["thigh_deg"] * 0.5, walk["knee_deg"])
    assert np.array_equal(plain["thigh_ref_deg"], shifted["thigh_ref_deg"])


def test_thigh_only_marks_knee_missing(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    out = rorag.Generator(walk_config).process(walk["t_s"][:500], walk["thigh_deg"][:500])
    assert np.all(out["status"] & rorag.STATUS_BITS["KNEE_MISSING"])
    assert np.all(out["damper_current_a"] == walk_config.get("damper.i_safe_a"))
    # The generator starts standing (the daemon starts while its wearer stands).
    assert rorag.status_names(int(out["status"][0])) == ["BEFORE_FIRST_GAIT", "KNEE_MISSING", "STANDING"]


def test_sensor_timeout_safe_state(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    g = rorag.Generator(walk_config)
    g.process(walk["t_s"][:100], walk["thigh_deg"][:100], walk["knee_deg"][:100])
    row = g.sensor_timeout()
    assert row["status"] & rorag.STATUS_BITS["SAFE_STATE"] and row["status"] & rorag.STATUS_BITS["SENSOR_STALE"]
    assert row["damper_current_a"] == walk_config.get("damper.i_safe_a")


def test_gil_is_released_during_process(walk_config: rorag.Config) -> None:
    n = 1_000_000
    t = np.arange(n) * 1e-3
    thigh = 20.0 * np.cos(2 * np.pi * t / walk_config.cycle_time_s)
    g = rorag.Generator(walk_config)
    ticks = 0
    running = True

    def spin() -> None:
        nonlocal ticks
        while running:
            ticks += 1
            time.sleep(0)

    th = threading.Thread(target=spin)
    th.start()
    try:
        time.sleep(0.01)
        before = ticks
        t0 = time.perf_counter()
        g.process(t, thigh)
        elapsed = time.perf_counter() - t0
        during = ticks - before
    finally:
        running = False
        th.join()
    # With the GIL held the spinning thread could not run at all during the call.
    assert during > 100, (during, elapsed)


def test_warp_speeds_up_the_walk(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    w = rorag.warp(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], profile="constant:1.25", rate_hz=1000.0)
    assert set(w) == {"t_s", "thigh_deg", "knee_deg", "source_t_s"}
    assert np.allclose(np.diff(w["t_s"]), 1e-3)
    assert w["t_s"][-1] == pytest.approx((walk["t_s"][-1] - walk["t_s"][0]) / 1.25, abs=2e-3)
    ev_src = rorag.metrics.cycle_events(walk["t_s"], walk["thigh_deg"])
    ev_fast = rorag.metrics.cycle_events(w["t_s"], w["thigh_deg"])
    assert np.median(np.diff(ev_fast)) == pytest.approx(np.median(np.diff(ev_src)) / 1.25, rel=0.02)
    ramp = rorag.warp(walk["t_s"], walk["thigh_deg"], profile="ramp:1.0:1.3:10:20")
    assert np.all(np.isnan(ramp["knee_deg"]))
    rorag.Generator(walk_config).process(ramp["t_s"], ramp["thigh_deg"])
    with pytest.raises(ValueError, match="speed profile"):
        rorag.warp(walk["t_s"], walk["thigh_deg"], profile="fast")
    with pytest.raises(ValueError, match="speed profile"):
        rorag.warp(walk["t_s"], walk["thigh_deg"], profile="constant:50")
    with pytest.raises(ValueError, match="rate_hz"):
        rorag.warp(walk["t_s"], walk["thigh_deg"], rate_hz=0)
    t = walk["t_s"].copy()
    t[5] = t[4]
    with pytest.raises(rorag.InputError):
        rorag.warp(t, walk["thigh_deg"])


def test_status_bits_are_the_cores_table_with_the_daemon_bits() -> None:
    assert rorag.STATUS_BITS["TIMEOUT_COMMAND"] == 1 << 16
    assert rorag.STATUS_BITS["SEQUENCE_GAP"] == 1 << 17
    assert rorag.status_names((1 << 17) | rorag.STATUS_BITS["REJECTED"]) == ["REJECTED", "SEQUENCE_GAP"]
    bits = list(rorag.STATUS_BITS.values())
    assert all(b & (b - 1) == 0 for b in bits) and bits == sorted(bits)


def test_one_set_of_mode_names_with_aliases_everywhere(walk: Dict[str, np.ndarray],
                                                      walk_config: rorag.Config) -> None:
    """``previous_cycle`` is ``previous-cycle`` wherever a mode is given:
    the generator, its mode setter, a config, run_modes and study."""
    short = {k: v[:1000] for k, v in walk.items()}
    g = rorag.Generator(walk_config, "previous_cycle")  # type: ignore[arg-type]
    assert g.mode == "previous-cycle"
    g.mode = "open_loop"  # type: ignore[assignment]
    assert g.mode == "open-loop"
    cfg = walk_config.copy()
    cfg.mode = "phase_lock"  # type: ignore[assignment]
    assert cfg.mode == "phase-lock"
    assert list(rorag.run_modes(walk_config, short, modes="previous_cycle")) == ["previous-cycle"]  # type: ignore[arg-type]
    assert list(rorag.run_modes(walk_config, short, modes=["paper", "open_loop"])) == ["paper", "open-loop"]  # type: ignore[list-item]
    for bad in ("p", "fast"):
        with pytest.raises(ValueError, match=f"unknown mode '{bad}'.*phase-lock"):
            rorag.Generator(walk_config, bad)  # type: ignore[arg-type]
