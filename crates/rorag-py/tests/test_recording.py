"""read_mcap: JSON channels of a rorag-style recording -> numpy arrays;
an unfinished file gives what precedes the damage."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rorag

mcap_writer = pytest.importorskip("mcap.writer")


def write_recording(path: Path, n: int = 500, chunk_size: int = 4096) -> None:
    with open(path, "wb") as f:
        w = mcap_writer.Writer(f, chunk_size=chunk_size)
        w.start(profile="", library="rorag-test")
        schema = w.register_schema("rorag.Sensor", "jsonschema", json.dumps({"type": "object"}).encode())
        sensor = w.register_channel("rorag/sensor", "json", schema)
        command = w.register_channel("rorag/command", "json", schema)
        for i in range(n):
            t_ns = 1_000_000 * i
            w.add_message(sensor, log_time=t_ns, publish_time=t_ns, data=json.dumps(
                {"seq": i, "t_ns": t_ns, "thigh_deg": 0.1 * i + 1e-17, "knee_deg": None if i == 3 else 2.5,
                 "flags": {"valid": i % 2 == 0}}).encode())
            w.add_message(command, log_time=t_ns, publish_time=t_ns, data=json.dumps(
                {"seq": i, "knee_ref_deg": 1.0 / (i + 1), "mode": "paper"}).encode())
        w.add_metadata("rorag", {"version": "0.1.0", "config": "[gait]\n"})
        w.finish()


def test_read_mcap_channels(tmp_path: Path) -> None:
    p = tmp_path / "run.mcap"
    write_recording(p)
    rec = rorag.read_mcap(p)
    assert set(rec) == {"rorag/sensor", "rorag/command"}
    s = rec["rorag/sensor"]
    assert s["seq"].dtype == np.int64 and np.array_equal(s["seq"], np.arange(500))
    assert s["log_time_ns"].dtype == np.uint64 and s["log_time_ns"][10] == 10_000_000
    assert s["thigh_deg"].dtype == np.float64
    assert s["thigh_deg"][7] == 0.1 * 7 + 1e-17  # bit-exact JSON round trip
    assert np.isnan(s["knee_deg"][3]) and s["knee_deg"][4] == 2.5
    assert s["flags.valid"].dtype == bool and s["flags.valid"][0] and not s["flags.valid"][1]
    c = rec["rorag/command"]
    assert c["mode"].dtype == object and c["mode"][0] == "paper"
    assert c["knee_ref_deg"][9] == 0.1
    only = rorag.read_mcap(p, topics=["rorag/command"])
    assert set(only) == {"rorag/command"}
    # What a partial read cannot do, it says (not a KeyError).
    with pytest.raises(rorag.InputError, match="topics="):
        only.verify()
    with pytest.raises(rorag.InputError, match="no `config` metadata"):
        _ = only.config
    info = rorag.recording.read_mcap_info(p)
    assert info["metadata"]["rorag"]["version"] == "0.1.0"
    assert info["message_counts"] == {"rorag/sensor": 500, "rorag/command": 500}
    assert not info["recovered"]


def test_unfinished_recording_is_recovered(tmp_path: Path) -> None:
    p = tmp_path / "run.mcap"
    write_recording(p, n=2000)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    with pytest.warns(RuntimeWarning, match="damaged or unfinished"):
        rec = rorag.read_mcap(cut)
    seq = rec["rorag/sensor"]["seq"]
    assert 0 < len(seq) < 2000
    assert np.array_equal(seq, np.arange(len(seq)))  # every message before the cut


def test_missing_mcap_package_is_a_clear_import_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "run.mcap"
    write_recording(p, n=5)
    monkeypatch.setitem(sys.modules, "mcap.stream_reader", None)
    with pytest.raises(ImportError, match="pip install mcap"):
        rorag.read_mcap(p)


def test_read_a_daemon_recording(rorag_bin: Path, tmp_path: Path) -> None:
    """A real `rorag demo` recording (daemon + simulator over iceoryx2) reads
    back with every sequence number, relative times and its recorded
    Config, and verifies in one call with no mismatch."""
    probe = subprocess.run([str(rorag_bin), "demo", "--help"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip("this rorag has no `demo`")
    out = tmp_path / "demo.mcap"
    res = subprocess.run([str(rorag_bin), "demo", "--output", str(out), "--duration-s", "12"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    rec = rorag.read_mcap(out)
    sensor = rec["/rorag/sensor"]
    # A default recording: every sample, from the CDR batches.
    assert np.array_equal(np.sort(sensor["sequence"]), np.arange(len(sensor["sequence"])))
    assert len(sensor["sequence"]) >= 11000
    assert np.all(np.diff(sensor["step"].astype(np.int64)) >= 1)
    # The commands of every 40th step (CDR) and every timeout; the rest only
    # as digests, which `rorag replay` checks.
    command = rec["/rorag/command"]
    assert rec.digest_only and rec.decimation == 40
    sample_commands = command["step"][~command["timeout"].astype(bool)]
    assert np.all(sample_commands % 40 == 0) and len(sample_commands) >= 11000 // 40
    assert set(command["sequence"][~command["timeout"].astype(bool)]) <= set(sensor["sequence"])
    assert len(rec["/rorag/command/digest"]["sha256"]) >= 11
    assert np.all(np.isfinite(command["thigh_ref_deg"]))
    info = rorag.recording.read_mcap_info(out)
    cfg = rorag.Config.from_toml(info["metadata"]["config"]["core_toml"])
    assert cfg.cycle_time_s > 0
    assert isinstance(rec.config, rorag.Config) and rec.config.cycle_time_s == cfg.cycle_time_s
    assert sensor["t_s"][0] == 0.0 and sensor["t_ns"].dtype == np.uint64
    assert command["status"].dtype == np.uint32 and command["phase_a"].dtype == bool
    v = rec.verify()
    assert v["compared"] >= 11000 // 40 and v["mismatches"] == 0 and v["missing"] == 0, v
    assert v["decimation"] == 40 and v["digests_unchecked"] >= 11, v
    # Every step's command, regenerated: the replay has a row per sample.
    assert len(rec.replay()["step"]) >= len(sensor["step"])
