"""examples/analyze_walk.py runs on a real walk: calibrates, prints the
metrics table for every mode, writes the PNG."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import List

import pytest

import rorag

REPO = Path(__file__).resolve().parents[3]


def test_analyze_walk_example(walk_paths: List[Path], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "walk.png"
    cfg = tmp_path / "cfg.toml"
    res = subprocess.run([sys.executable, str(REPO / "examples" / "analyze_walk.py"), str(walk_paths[0]),
                          "--png", str(png), "--save-config", str(cfg)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    for mode in rorag.MODES:
        assert f"\n{mode} " in res.stdout, res.stdout
    assert "cycle RMSE" in res.stdout and "knee RMSE" in res.stdout
    assert png.stat().st_size > 10_000
    w = rorag.read_walk(walk_paths[0])
    window = w["t_s"] < 15.0  # the default calibration window, as `rorag evaluate`
    assert rorag.load_config(cfg) == rorag.calibrate(w["t_s"][window], w["thigh_deg"][window], w["knee_deg"][window])
    warped = subprocess.run([sys.executable, str(REPO / "examples" / "analyze_walk.py"), str(walk_paths[0]),
                             "--png", str(png), "--speed", "ramp:1.0:1.2:20:30"], capture_output=True, text=True)
    assert warped.returncode == 0 and "time-warped" in warped.stdout, warped.stderr
    bad = subprocess.run([sys.executable, str(REPO / "examples" / "analyze_walk.py"), str(tmp_path / "none.csv")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "error" in bad.stderr


def test_readme_study_runs_verbatim(walk_paths: List[Path]) -> None:
    """The README's Python study block, run as written from the repository
    root (its glob is relative to it), gives a table of every walk and mode
    with the honest pairing (each walk with its own calibration)."""
    import re
    import warnings

    pytest.importorskip("pandas")
    if (REPO / ".." / "shared" / "data").resolve() != walk_paths[0].parent.resolve():
        pytest.skip("the README's paths assume the data in ../shared/data next to the checkout")
    text = (REPO / "README.md").read_text()
    section = text[text.index("\n## Python\n"):]
    block = re.search(r"```python\n(.*?)```", section, re.S)
    assert block is not None
    scope: dict = {}
    cwd = Path.cwd()
    try:
        os.chdir(REPO)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the short walk's too_short warning is expected
            exec(compile(block.group(1), "README.md", "exec"), scope)
    finally:
        os.chdir(cwd)
    table = scope["table"]
    assert len(table) == len(walk_paths) * len(rorag.MODES)
    assert (table["walk"] == table["config"]).all() and table["error"].isna().all()
