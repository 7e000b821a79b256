"""``Generator.process`` is bit-identical to ``rorag replay``.

For every real walk and every mode: the walk is replayed by the built
``rorag`` binary and by Python on the same config file, and every column is
compared bit for bit (float64 bit patterns; NaN only where both are NaN).
Also with rows the core rejects (NaN, repeated time, out-of-range angle,
missing knee cells) and on a thigh-only walk, with ``on_invalid="flag"``.
"""

from __future__ import annotations

import csv
import math
import subprocess
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import pytest

import rorag


def read_replay_csv(path: Path) -> Dict[str, np.ndarray]:
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    assert header[: len(rorag.COLUMNS)] == list(rorag.COLUMNS), header
    out: Dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = [r[j] for r in rows]
        if name in ("phase_a", "phase_b"):
            out[name] = np.array([c.strip().lower() in ("1", "true") for c in cells], dtype=bool)
        elif name == "status":
            out[name] = np.array([int(c) for c in cells], dtype=np.uint32)
        else:
            out[name] = np.array([float(c) for c in cells], dtype=np.float64)
    return out


def assert_bit_identical(py: Dict[str, np.ndarray], cli: Dict[str, np.ndarray], what: str) -> None:
    for name in rorag.COLUMNS:
        a, b = np.asarray(py[name]), cli[name]
        assert a.shape == b.shape, f"{what}: {name}: {a.shape} vs {b.shape}"
        if a.dtype == np.float64:
            both_nan = np.isnan(a) & np.isnan(b)
            differ = (a.view(np.uint64) != b.view(np.uint64)) & ~both_nan
        else:
            differ = a != b
        if differ.any():
            i = int(np.flatnonzero(differ)[0])
            pytest.fail(f"{what}: column {name} differs at row {i} of {len(a)} "
                        f"({int(differ.sum())} rows): python {a[i]!r} vs cli {b[i]!r}")


def run(cmd: List[str]) -> subprocess.CompletedProcess:
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, f"{' '.join(cmd)} failed ({res.returncode}): {res.stderr}"
    return res


def cli_replay(exe: Path, config: Path, walk: Path, out: Path, mode: Optional[str]) -> Dict[str, np.ndarray]:
    cmd = [str(exe), "replay", "--config", str(config), "--input", str(walk), "--output", str(out)]
    if mode is not None:
        cmd += ["--mode", mode]
    run(cmd)
    return read_replay_csv(out)


def write_walk(path: Path, columns: Dict[str, np.ndarray]) -> None:
    names = list(columns)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i in range(len(columns[names[0]])):
            w.writerow(["" if math.isnan(float(columns[n][i])) and n == "knee_deg" else repr(float(columns[n][i]))
                        for n in names])


@pytest.mark.parametrize("mode", rorag.MODES)
def test_process_bit_identical_to_cli_replay(rorag_bin: Path, walk_paths: List[Path], tmp_path: Path, mode: str) -> None:
    for walk_path in walk_paths:
        w = rorag.read_walk(walk_path)
        cfg = rorag.calibrate(w["t_s"], w["thigh_deg"], w["knee_deg"])
        cfg_path = tmp_path / f"{walk_path.stem}.toml"
        rorag.save_config(cfg, cfg_path)
        cli = cli_replay(rorag_bin, cfg_path, walk_path, tmp_path / f"{walk_path.stem}_{mode}.csv", mode)
        py = rorag.Generator(rorag.load_config(cfg_path), mode).process(w["t_s"], w["thigh_deg"], w["knee_deg"])
        assert_bit_identical(py, cli, f"{walk_path.name} mode={mode}")


def test_cli_calibrate_matches_python_calibrate(rorag_bin: Path, walk_paths: List[Path], tmp_path: Path) -> None:
    for walk_path in walk_paths:
        out = tmp_path / f"{walk_path.stem}.toml"
        run([str(rorag_bin), "calibrate", "--input", str(walk_path), "--output", str(out)])
        w = rorag.read_walk(walk_path)
        py_cfg = rorag.calibrate(w["t_s"], w["thigh_deg"], w["knee_deg"])
        cli_cfg = rorag.load_config(out)
        assert cli_cfg.gait_params() == py_cfg.gait_params(), walk_path.name
        # The CLI's file (with its daemon tables) drives Python exactly like the CLI.
        for mode in rorag.MODES:
            cli = cli_replay(rorag_bin, out, walk_path, tmp_path / f"{walk_path.stem}_{mode}.csv", mode)
            py = rorag.Generator(cli_cfg, mode).process(w["t_s"], w["thigh_deg"], w["knee_deg"])
            assert_bit_identical(py, cli, f"{walk_path.name} (CLI config) mode={mode}")


def test_default_mode_is_the_configs(rorag_bin: Path, walk_paths: List[Path], walk_config: rorag.Config,
                                     tmp_path: Path) -> None:
    walk_path = walk_paths[0]
    cfg = walk_config.copy()
    cfg.mode = "previous-cycle"
    cfg_path = tmp_path / "cfg.toml"
    rorag.save_config(cfg, cfg_path)
    w = rorag.read_walk(walk_path)
    cli = cli_replay(rorag_bin, cfg_path, walk_path, tmp_path / "out.csv", None)
    py = rorag.Generator(cfg).process(w["t_s"], w["thigh_deg"], w["knee_deg"])
    assert_bit_identical(py, cli, "no --mode")


@pytest.mark.parametrize("mode", rorag.MODES)
def test_rejected_rows_flagged_like_cli(rorag_bin: Path, walk: Dict[str, np.ndarray], walk_config: rorag.Config,
                                        tmp_path: Path, mode: str) -> None:
    t, thigh, knee = walk["t_s"].copy(), walk["thigh_deg"].copy(), walk["knee_deg"].copy()
    thigh[100] = np.nan           # non-finite angle
    thigh[200:230] = np.inf        # a burst longer than reject_burst_limit -> safe state
    thigh[300] = 500.0             # beyond the angle limit
    t[400] = t[399]                # time not increasing
    t[500] = t[498]                # time going back
    knee[600:650] = np.nan         # knee missing (empty cells)
    path = tmp_path / "bad_walk.csv"
    write_walk(path, {"t_s": t, "thigh_deg": thigh, "knee_deg": knee})
    cfg_path = tmp_path / "cfg.toml"
    rorag.save_config(walk_config, cfg_path)
    cli = cli_replay(rorag_bin, cfg_path, path, tmp_path / "out.csv", mode)
    w = rorag.read_walk(path)
    with pytest.raises(rorag.InputError):
        rorag.Generator(walk_config, mode).process(w["t_s"], w["thigh_deg"], w["knee_deg"])
    py = rorag.Generator(walk_config, mode).process(w["t_s"], w["thigh_deg"], w["knee_deg"], on_invalid="flag")
    assert_bit_identical(py, cli, f"walk with bad rows, mode={mode}")
    rejected = (py["status"] & rorag.STATUS_BITS["REJECTED"]) != 0
    assert rejected[[100, 200, 229, 300, 400, 500]].all()
    assert (py["status"][600:650] & rorag.STATUS_BITS["KNEE_MISSING"]).all()


def test_thigh_only_walk_like_cli(rorag_bin: Path, walk: Dict[str, np.ndarray], walk_config: rorag.Config,
                                  tmp_path: Path) -> None:
    path = tmp_path / "thigh_only.csv"
    write_walk(path, {"t_s": walk["t_s"], "thigh_deg": walk["thigh_deg"]})
    cfg_path = tmp_path / "cfg.toml"
    rorag.save_config(walk_config, cfg_path)
    for mode in rorag.MODES:
        cli = cli_replay(rorag_bin, cfg_path, path, tmp_path / f"out_{mode}.csv", mode)
        py = rorag.Generator(walk_config, mode).process(walk["t_s"], walk["thigh_deg"])
        assert_bit_identical(py, cli, f"thigh-only, mode={mode}")


def test_thigh_only_calibration_like_cli(rorag_bin: Path, walk_paths: List[Path], tmp_path: Path) -> None:
    """A thigh-only walk: knee shape from the population defaults, or from
    another walk (`--knee-from` / `knee_from=`), the same as the CLI."""
    src, other = walk_paths[0], walk_paths[-1]
    w, o = rorag.read_walk(src), rorag.read_walk(other)
    thigh_only = tmp_path / "thigh_only.csv"
    write_walk(thigh_only, {"t_s": w["t_s"], "thigh_deg": w["thigh_deg"]})

    out = tmp_path / "population.toml"
    run([str(rorag_bin), "calibrate", "--input", str(thigh_only), "--output", str(out)])
    cfg, info = rorag.calibrate(w["t_s"], w["thigh_deg"], return_info=True)
    assert info["knee_source"] == "population"
    assert rorag.load_config(out).gait_params() == cfg.gait_params()

    out = tmp_path / "other.toml"
    run([str(rorag_bin), "calibrate", "--input", str(thigh_only), "--output", str(out), "--knee-from", str(other)])
    cfg, info = rorag.calibrate(w["t_s"], w["thigh_deg"], knee_from=(o["t_s"], o["thigh_deg"], o["knee_deg"]),
                                return_info=True)
    assert info["knee_source"] == "other-walk"
    assert rorag.load_config(out).gait_params() == cfg.gait_params()


def parse_markdown_rows(text: str) -> List[Dict[str, str]]:
    """Rows of the markdown table(s) in ``text`` that have a ``mode`` column."""
    rows: List[Dict[str, str]] = []
    header: Optional[List[str]] = None
    for line in text.splitlines():
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            # repeated names (two "lag ms" columns) get a suffix; lookups take the first
            header = [c if c not in cells[:i] else f"{c} #{i}" for i, c in enumerate(cells)]
        elif set(line) <= set("|-: "):
            continue
        elif len(cells) == len(header) and "mode" in header:
            rows.append(dict(zip(header, cells)))
    return rows


def close_to_printed(value: float, printed: str) -> bool:
    """Whether ``printed`` is ``value`` rounded to the digits shown."""
    if printed.lower() in ("nan", "-", ""):
        return value is None or not np.isfinite(value)
    digits = len(printed.split(".")[1]) if "." in printed else 0
    return abs(float(printed) - value) <= 0.5 * 10.0 ** -digits + 1e-12


def test_metrics_equal_rorag_evaluate(rorag_bin: Path, walk_paths: List[Path], tmp_path: Path) -> None:
    """The MODEL.md §8 numbers from Python (example protocol: calibrate on the
    first 15 s, score the rest, knee lag within 0.3 s) equal the ones
    `rorag evaluate` prints for the walks as recorded."""
    if subprocess.run([str(rorag_bin), "evaluate", "--help"], capture_output=True).returncode != 0:
        pytest.skip("this rorag has no `evaluate`")
    data = tmp_path / "data"
    data.mkdir()
    walk_path = walk_paths[0]
    (data / walk_path.name).write_bytes(walk_path.read_bytes())
    # The accuracy tables only (the scenario tables have no `speed` column).
    res = run([str(rorag_bin), "evaluate", "--data-dir", str(data), "--no-scenarios"])
    rows = [r for r in parse_markdown_rows(res.stdout) if r.get("speed") == "constant"]
    assert rows, res.stdout
    w = rorag.read_walk(walk_path)
    t, th, kn = w["t_s"], w["thigh_deg"], w["knee_deg"]
    window = t < 15.0
    cfg = rorag.calibrate(t[window], th[window], kn[window])

    def column(row: Dict[str, str], *words: str) -> Optional[str]:
        for name, cell in row.items():
            if all(word in name.lower() for word in words):
                return cell
        return None

    checked = 0
    for row in rows:
        mode = row["mode"]
        if mode not in rorag.MODES:
            continue
        out = rorag.Generator(cfg, mode).process(t, th, kn, on_invalid="flag")
        # min_cycles=1: the CLI prints cycle figures over any number of
        # strides (this 30 s walk scores 4 after 15 s); Python's default
        # makes fewer than 5 NaN.
        e = rorag.metrics.evaluate(t, th, kn, out, from_s=15.0, max_lag_s=0.3, min_cycles=1)
        c, k = e["cycle"], e["knee"]
        expected = {
            ("cycle", "rmse"): c["reference"]["rmse"],
            ("cycle", "max"): c["reference"]["max_abs"],
            ("cycle", "cum"): c["reference"]["cumulative"],
            ("baseline", "rmse"): c["baseline"]["rmse"],
            ("knee", "rmse"): k["rmse_deg"],
            ("knee", "max"): k["max_abs_deg"],
            ("knee", "rel"): k["max_relative_pct"],
            ("lag",): 1e3 * k["lag_s"],
        }
        for words, value in expected.items():
            cell = column(row, *words)
            if cell is not None:
                assert close_to_printed(value, cell), f"{mode} {' '.join(words)}: python {value} vs cli {cell}"
                checked += 1
        lost = column(row, "lost")
        if lost is not None:
            assert lost.split("/")[0].strip() == str(c["lost_cycles"]), (mode, lost, c["lost_cycles"])
    assert checked >= 4 * len(rorag.MODES) // 2, (checked, rows)


def test_save_config_and_cli_calibrate_write_the_same_file_read_by_both(
    rorag_bin: Path, walk_paths: List[Path], tmp_path: Path
) -> None:
    """: Python and the CLI read and write the same files. A config
    written by ``rorag.save_config`` and one written by ``rorag calibrate``
    (same walk) are the same commented file below their provenance comment;
    ``rorag.load_config`` reads both to equal configs, and ``rorag replay``
    reads both to byte-identical outputs."""
    walk_path = walk_paths[0]
    cli_path, py_path = tmp_path / "cli.toml", tmp_path / "py.toml"
    run([str(rorag_bin), "calibrate", "--input", str(walk_path), "--output", str(cli_path)])
    w = rorag.read_walk(walk_path)
    # `rorag calibrate` takes the heel strikes of `<stem>_events.csv` beside
    # the walk when it exists; Python is given the same events.
    events = walk_path.with_name(walk_path.stem + "_events.csv")
    strikes = rorag.read_events(events)["heel_strike"] if events.exists() else None
    rorag.save_config(
        rorag.calibrate(w["t_s"], w["thigh_deg"], w["knee_deg"], heel_strikes_s=strikes), py_path
    )

    def body(p: Path) -> str:
        text = p.read_text()
        head, sep, rest = text.partition("\n\n")
        assert sep and all(l.startswith("#") for l in head.splitlines()), text[:300]
        return rest

    assert body(py_path) == body(cli_path)
    # Python reads both.
    from_cli, from_py = rorag.load_config(cli_path), rorag.load_config(py_path)
    assert from_cli == from_py
    # The CLI reads both.
    outputs = [(tmp_path / f"{p.stem}.out.csv") for p in (cli_path, py_path)]
    for p, out in zip((cli_path, py_path), outputs):
        run([str(rorag_bin), "replay", "--config", str(p), "--input", str(walk_path), "--output", str(out)])
    assert outputs[0].read_bytes() == outputs[1].read_bytes()
    # Daemon tables set in Python are written and read back by both.
    cfg = from_py.copy()
    cfg["loop.deadline_ms"] = 30.0
    cfg["realtime.cpu_affinity"] = [1]
    rorag.save_config(cfg, py_path)
    assert rorag.load_config(py_path) == cfg and rorag.load_config(py_path).extra["loop"]["deadline_ms"] == 30.0
    run([str(rorag_bin), "replay", "--config", str(py_path), "--input", str(walk_path),
         "--output", str(outputs[1])])
    assert outputs[0].read_bytes() == outputs[1].read_bytes()
    # And both refuse the same typo, naming file:line.
    bad = tmp_path / "typo.toml"
    bad.write_text(cli_path.read_text().replace("[damper]", "[dampr]"))
    line = next(i for i, l in enumerate(bad.read_text().splitlines(), start=1) if l == "[dampr]")
    res = subprocess.run([str(rorag_bin), "replay", "--config", str(bad), "--input", str(walk_path),
                          "--output", str(tmp_path / "x.csv")], capture_output=True, text=True)
    assert res.returncode == 2 and f"{bad}:{line}:" in res.stderr, res.stderr
    with pytest.raises(rorag.ConfigError, match=f"{bad}:{line}:"):
        rorag.load_config(bad)


def test_cli_and_python_refuse_a_ragged_walk_alike(rorag_bin: Path, walk_paths: List[Path], tmp_path: Path) -> None:
    cfg_path = tmp_path / "cfg.toml"
    run([str(rorag_bin), "calibrate", "--input", str(walk_paths[0]), "--output", str(cfg_path)])
    bad = tmp_path / "ragged.csv"
    bad.write_text("t_s,thigh_deg,knee_deg\n0,1,2\n0.005,1.5\n")
    res = subprocess.run([str(rorag_bin), "replay", "--config", str(cfg_path), "--input", str(bad),
                          "--output", str(tmp_path / "x.csv")], capture_output=True, text=True)
    assert res.returncode != 0 and f"{bad}:3: 2 cells, the header has 3" in res.stderr, res.stderr
    with pytest.raises(rorag.InputError, match="ragged.csv:3: 2 cells, the header has 3"):
        rorag.read_walk(bad)
