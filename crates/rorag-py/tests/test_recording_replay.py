"""read_mcap's Recording: relative times, process dtypes, named status bits,
the recorded Config, one-call replay/verify, and refusal of non-MCAP files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Dict

import numpy as np
import pytest

import rorag

mcap_writer = pytest.importorskip("mcap.writer")

T0_NS = 7_000_000_000_123  # a daemon's CLOCK_MONOTONIC reading


def _num(x: float) -> object:
    return None if not np.isfinite(x) else float(x)


def write_run(path: Path, walk: Dict[str, np.ndarray], config: rorag.Config, n: int = 3000,
              corrupt_step: int = -1) -> None:
    """A daemon-style recording of the first ``n`` samples of ``walk``: the
    sensor messages and the commands the core computes for them (a timeout
    after sample 1000), the config in the metadata."""
    t_ns = T0_NS + np.round(walk["t_s"][:n] * 1e9).astype(np.uint64)
    kinds = np.zeros(n + 1, np.uint8)
    kinds[1000] = 1
    order = [i for i in range(n)]
    order.insert(1000, -1)
    tn = np.array([t_ns[i] if i >= 0 else 0 for i in order], np.uint64)
    th = np.array([walk["thigh_deg"][i] if i >= 0 else 0.0 for i in order])
    kn = np.array([walk["knee_deg"][i] if i >= 0 else 0.0 for i in order])
    out = rorag.Generator(config).replay_steps(kinds, tn, th, kn)
    with open(path, "wb") as f:
        w = mcap_writer.Writer(f)
        w.start(profile="", library="rorag-test")
        schema = w.register_schema("rorag", "jsonschema", b"{}")
        sensor = w.register_channel(rorag.recording.SENSOR, "json", schema)
        command = w.register_channel(rorag.recording.COMMAND, "json", schema)
        seq = 0
        for step, i in enumerate(order, start=1):
            stamp = int(tn[step - 1]) if i >= 0 else int(t_ns[999]) + 1
            if i >= 0:
                w.add_message(sensor, log_time=stamp, publish_time=stamp, data=json.dumps(
                    {"step": step, "sequence": seq, "t_ns": stamp, "thigh_deg": _num(th[step - 1]),
                     "knee_deg": _num(kn[step - 1]), "flags": 0, "dropped": False}).encode())
            row = {c: out[c][step - 1].item() for c in rorag.COLUMNS if c not in ("t_s", "thigh_deg")}
            row = {k: (_num(v) if isinstance(v, float) else int(v) if isinstance(v, (bool, np.bool_)) else v)
                   for k, v in row.items()}
            if step == corrupt_step:
                row["knee_ref_deg"] = float(row["knee_ref_deg"]) + 1e-12  # type: ignore[arg-type]
            row.update({"step": step, "sequence": max(seq - 1, 0) if i < 0 else seq,
                        "t_ns": int(round(out["t_s"][step - 1] * 1e9)) if i < 0 else stamp,
                        "mode": 0, "mode_name": config.mode, "timeout": i < 0})
            w.add_message(command, log_time=stamp, publish_time=stamp, data=json.dumps(row).encode())
            if i >= 0:
                seq += 1
        w.add_metadata("config", {"core_toml": config.to_toml()})
        w.finish()


def test_recording_columns_times_and_config(tmp_path: Path, walk: Dict[str, np.ndarray],
                                            walk_config: rorag.Config) -> None:
    p = tmp_path / "run.mcap"
    write_run(p, walk, walk_config)
    rec = rorag.read_mcap(p)
    assert isinstance(rec, rorag.Recording) and isinstance(rec, dict)
    s, c = rec["/rorag/sensor"], rec["/rorag/command"]
    assert s["t_ns"].dtype == np.uint64 and s["t_ns"][0] == T0_NS + round(walk["t_s"][0] * 1e9)
    assert s["t_s"][0] == 0.0 and s["t_s"][-1] == pytest.approx(walk["t_s"][2999] - walk["t_s"][0], abs=1e-9)
    assert s["log_time_s"][0] == 0.0
    out = rorag.Generator(walk_config).process(walk["t_s"][:10], walk["thigh_deg"][:10], walk["knee_deg"][:10])
    for col in ("phase_a", "phase_b", "status", "gait_state", "thigh_ref_deg"):
        assert c[col].dtype == out[col].dtype, col
    flags = rec.status_flags()
    assert list(flags) == list(rorag.STATUS_BITS)
    assert flags["SENSOR_STALE"][1000] and not flags["SENSOR_STALE"][999]
    assert np.array_equal(flags["REJECTED"], (c["status"] & rorag.STATUS_BITS["REJECTED"]) != 0)
    assert rec.config == walk_config
    assert rec.frame()["thigh_ref_deg"].dtype == np.float64


def test_verify_replays_and_finds_one_changed_bit(tmp_path: Path, walk: Dict[str, np.ndarray],
                                                   walk_config: rorag.Config) -> None:
    p = tmp_path / "run.mcap"
    write_run(p, walk, walk_config)
    v = rorag.read_mcap(p).verify()
    assert v == {"steps": 3001, "compared": 3001, "mismatches": 0, "missing": 0, "first_mismatch_step": None,
                 "differing_columns": [], "decimation": 1, "digests_unchecked": 0}
    bad = tmp_path / "bad.mcap"
    write_run(bad, walk, walk_config, corrupt_step=2500)
    v = rorag.read_mcap(bad).verify()
    assert v["mismatches"] == 1 and v["first_mismatch_step"] == 2500 and v["differing_columns"] == ["knee_ref_deg"]


def test_not_an_mcap_file_raises(tmp_path: Path, walk_paths: list) -> None:  # type: ignore[type-arg]
    with pytest.raises(rorag.InputError, match="not an MCAP file"):
        rorag.read_mcap(walk_paths[0])
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(rorag.InputError, match="not an MCAP file"):
        rorag.recording.read_mcap_info(empty)

