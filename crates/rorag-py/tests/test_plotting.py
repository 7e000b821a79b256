"""plot_walk returns a matplotlib Figure (saved as PNG); without matplotlib
a clear ImportError."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Dict

import numpy as np
import pytest

import rorag

pytest.importorskip("matplotlib")


def test_plot_walk_png(walk: Dict[str, np.ndarray], walk_config: rorag.Config, tmp_path: Path) -> None:
    n = 2000
    out = rorag.Generator(walk_config).process(walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n])
    fig = rorag.plot_walk(out, walk["knee_deg"][:n], title="test", events={"heel_strike": [1.0, 2.0]},
                          t_range=(0.0, 5.0))
    from matplotlib.figure import Figure

    assert isinstance(fig, Figure) and len(fig.axes) == 2
    png = tmp_path / "walk.png"
    fig.savefig(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    onsets = rorag.plotting.stance_onsets(out["t_s"], out["phase_a"])
    assert len(onsets) >= 5 and np.all(np.diff(onsets) > 0.3)
    rorag.plot_walk(out)  # thigh-only panel layout works too


def test_missing_matplotlib_is_a_clear_import_error(walk_config: rorag.Config,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    out = rorag.Generator(walk_config).process(np.arange(10) * 0.01, np.zeros(10))
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match="pip install matplotlib"):
        rorag.plot_walk(out)
