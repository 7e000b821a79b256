"""Evaluation metrics of SPEC section 8 (the paper's Table 1 and III-B).

Thin wrappers: the numbers are computed by ``rorag_core::metrics``, the one
implementation the CLI, the benchmarks and the tests use.

* :func:`cycle_events` -- robust cycle events: downward crossings of the
  mid-range level (midway between the 5th and 95th percentiles), interpolated
  between samples, re-armed after the signal rose 15 % of the range above it.
* :func:`cycle_metrics` -- each wearer cycle paired with the reference cycle
  whose event is nearest (within half a cycle, else **lost**); RMSE, max |error|
  and cumulative (signed sum) of reference minus wearer cycle time, after
  ``warmup`` (3) cycles; plus the previous-cycle baseline from the wearer's own
  cycles (``T[i-1] - T[i]``).
* :func:`knee_metrics` -- RMSE, max |error| and max relative error (percent of
  the wearer's knee range) of the knee reference after removing the constant
  delay (``lag_s``, positive when the reference lags) that maximizes the
  cross-correlation within ``+-max_lag_s``.

Arrays go through :func:`rorag.as_column` (1-D float64; NaN samples are
skipped by the metrics, not refused).
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np
import numpy.typing as npt

from . import _rorag

__all__ = [
    "MAX_LAG_S",
    "WARMUP_CYCLES",
    "cycle_events",
    "cycle_metrics",
    "cycle_metrics_from_events",
    "evaluate",
    "knee_metrics",
]

#: Wearer cycles skipped at the start (SPEC section 8).
WARMUP_CYCLES = 3
#: Largest knee delay searched by default, seconds (as ``rorag evaluate``).
MAX_LAG_S = 0.3


def _col(name: str, values: npt.ArrayLike) -> npt.NDArray[np.float64]:
    from . import as_column

    return as_column(name, values)


def cycle_events(t: npt.ArrayLike, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Cycle event times (seconds) of a thigh-like signal ``x`` sampled at ``t``."""
    return _rorag.cycle_events(_col("t", t), _col("x", x))


def cycle_metrics(
    t: npt.ArrayLike,
    wearer: npt.ArrayLike,
    reference: npt.ArrayLike,
    *,
    from_s: float = 0.0,
    warmup: int = WARMUP_CYCLES,
) -> Dict[str, Any]:
    """Cycle-time errors of ``reference`` (e.g. ``thigh_ref_deg``) against the
    ``wearer`` thigh, over ``t >= from_s``.

    Returns ``{"reference": stats, "baseline": stats, "wearer_cycles",
    "lost_cycles", "errors_s", "cycle_start_s"}`` where ``stats`` is
    ``{"count", "rmse", "max_abs", "cumulative"}`` in seconds.
    """
    return _rorag.cycle_metrics(
        _col("t", t), _col("wearer", wearer), _col("reference", reference), float(from_s), int(warmup)
    )


def cycle_metrics_from_events(
    wearer_events: npt.ArrayLike, reference_events: npt.ArrayLike, *, warmup: int = WARMUP_CYCLES
) -> Dict[str, Any]:
    """:func:`cycle_metrics` from event times already detected (seconds, increasing)."""
    return _rorag.cycle_metrics_from_events(
        _col("wearer_events", wearer_events), _col("reference_events", reference_events), int(warmup)
    )


def knee_metrics(
    t: npt.ArrayLike,
    knee: npt.ArrayLike,
    reference: npt.ArrayLike,
    *,
    from_s: float = 0.0,
    max_lag_s: float = MAX_LAG_S,
) -> Optional[Dict[str, Any]]:
    """Knee-shape errors of ``reference`` (``knee_ref_deg``) against the
    wearer's ``knee``: ``{"rmse_deg", "max_abs_deg", "max_relative_pct",
    "lag_s", "samples"}``, or None when fewer than 10 finite pairs remain."""
    return _rorag.knee_metrics(
        _col("t", t), _col("knee", knee), _col("reference", reference), float(from_s), float(max_lag_s)
    )


def evaluate(
    t: npt.ArrayLike,
    thigh: npt.ArrayLike,
    knee: Optional[npt.ArrayLike],
    output: Dict[str, Any],
    *,
    from_s: float = 0.0,
    warmup: int = WARMUP_CYCLES,
    max_lag_s: float = MAX_LAG_S,
) -> Dict[str, Any]:
    """Both metrics for one ``Generator.process`` output: ``{"cycle": ...,
    "knee": ... or None}`` (knee None when ``knee`` is None)."""
    result: Dict[str, Any] = {
        "cycle": cycle_metrics(t, thigh, output["thigh_ref_deg"], from_s=from_s, warmup=warmup),
        "knee": None,
    }
    if knee is not None:
        result["knee"] = knee_metrics(t, knee, output["knee_ref_deg"], from_s=from_s, max_lag_s=max_lag_s)
    return result
