"""Plots of a walk against the generated references (needs ``matplotlib``:
``pip install rorag[plot]``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # optional extras, imported only when a plot is made
    import pandas
    from matplotlib.figure import Figure as _Figure

__all__ = ["plot_walk", "stance_onsets"]


def _import_figure() -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError as e:
        raise ImportError(
            "rorag.plot_walk needs matplotlib: pip install matplotlib  (or pip install rorag[plot])"
        ) from e
    return Figure


def stance_onsets(t: npt.ArrayLike, flag: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Times where a phase flag (``phase_a`` wearer, ``phase_b`` reference)
    turns on: the stance onsets (peak thigh flexion, eq. 9)."""
    tt = np.asarray(t, dtype=np.float64)
    f = np.asarray(flag, dtype=bool)
    rising = np.flatnonzero(f[1:] & ~f[:-1]) + 1
    return tt[rising]


def plot_walk(
    output: Union[Mapping[str, npt.NDArray[Any]], "pandas.DataFrame"],
    knee: Optional[npt.ArrayLike] = None,
    *,
    title: Optional[str] = None,
    events: Optional[Mapping[str, Sequence[float]]] = None,
    t_range: Optional[Sequence[float]] = None,
) -> "_Figure":
    """A ``matplotlib.figure.Figure`` of the wearer's thigh and knee against
    the references of one ``Generator.process`` output, with the stance onsets
    of the wearer (flag A) and of the reference (flag B) marked.

    ``knee``: the wearer's knee angle (omitted: the knee panel shows only the
    reference). ``events``: extra event times to mark, by name (e.g. the
    ``heel_strike`` column of an events file). ``t_range``: ``(start, end)``
    seconds to show. Save with ``fig.savefig("walk.png")``; no pyplot state
    is touched, so it works headless.

    Raises ``ImportError`` with an install hint when matplotlib is missing.
    """
    Figure = _import_figure()
    t = np.asarray(output["t_s"], dtype=np.float64)
    fig: "_Figure" = Figure(figsize=(11, 6.5), layout="constrained")
    ax_thigh, ax_knee = fig.subplots(2, 1, sharex=True)
    ax_thigh.plot(t, output["thigh_deg"], color="0.55", lw=1.0, label="thigh (wearer)")
    ax_thigh.plot(t, output["thigh_ref_deg"], color="C0", lw=1.4, label="thigh reference")
    if "thigh_filtered_deg" in output:
        ax_thigh.plot(t, output["thigh_filtered_deg"], color="C2", lw=0.8, ls=":", label="thigh filtered")
    if knee is not None:
        ax_knee.plot(t, np.asarray(knee, dtype=np.float64), color="0.55", lw=1.0, label="knee (wearer)")
    ax_knee.plot(t, output["knee_ref_deg"], color="C1", lw=1.4, label="knee reference")

    marks: Dict[str, Any] = {}
    if "phase_a" in output:
        marks["stance onset (wearer, A)"] = (stance_onsets(t, output["phase_a"]), "0.35", "--")
    if "phase_b" in output:
        marks["stance onset (reference, B)"] = (stance_onsets(t, output["phase_b"]), "C0", ":")
    for i, (name, times) in enumerate((events or {}).items()):
        marks[name] = (np.asarray(times, dtype=np.float64), f"C{(i + 3) % 10}", "-.")
    for name, (times, color, style) in marks.items():
        for j, x in enumerate(times):
            for ax in (ax_thigh, ax_knee):
                ax.axvline(x, color=color, ls=style, lw=0.7, alpha=0.7, label=name if (j == 0 and ax is ax_thigh) else None)

    ax_thigh.set_ylabel("thigh angle, deg (flexion +)")
    ax_knee.set_ylabel("knee angle, deg (flexion +)")
    ax_knee.set_xlabel("time, s")
    ax_thigh.legend(loc="upper right", fontsize=7, ncol=3)
    ax_knee.legend(loc="upper right", fontsize=7)
    for ax in (ax_thigh, ax_knee):
        ax.grid(True, alpha=0.3)
    if t_range is not None:
        ax_knee.set_xlim(float(t_range[0]), float(t_range[1]))
    if title:
        fig.suptitle(title)
    return fig
