"""Evaluation metrics of MODEL.md §8 (the paper's Table 1 and III-B).

Thin wrappers: the numbers are computed by ``rorag_core::metrics``, the one
implementation the CLI, the benchmarks and the tests use. The wrappers only
make the results honest: a metric over nothing is NaN with a ``reason``
(never a 0.0 that looks like a perfect score), and a knee lag that stopped
at the edge of its search says so (``lag_at_limit``), each with a
:class:`rorag.MetricWarning`.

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
* :func:`gait_phase_metrics` -- the continuous gait phase against the phase
  that runs linearly between heel strikes (RMS % of the cycle).
* :func:`time_to_lock_s` -- time to the first stride whose reference cycle
  is within 10 % of the wearer's.
* :func:`real_life_metrics` -- the standing figures, the time from the
  first motion to lock and the walking periods' cycle errors (MODEL.md §8,
  "Real-life scenarios"), the stands found by the core's gait state.
* :func:`evaluate` -- all of them for one ``Generator.process`` output.

Arrays go through :func:`rorag.as_column` (1-D float64; NaN samples are
skipped by the metrics, not refused).
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Mapping, Optional, cast

import numpy as np
import numpy.typing as npt

from . import _rorag
from ._checks import as_column
from ._reasons import MIN_CYCLES, REASONS
from ._types import (CycleMetrics, ErrorStats, Evaluation, GaitPhaseMetrics, KneeMetrics, LockWarning, MetricWarning,
                     RealLifeMetrics, StandingMetrics)

__all__ = [
    "MAX_LAG_S",
    "MIN_CYCLES",
    "REASONS",
    "WARMUP_CYCLES",
    "cycle_events",
    "cycle_metrics",
    "cycle_metrics_from_events",
    "evaluate",
    "gait_phase_metrics",
    "knee_metrics",
    "real_life_metrics",
    "time_to_lock_s",
]

#: Wearer cycles skipped at the start (MODEL.md §8).
WARMUP_CYCLES = 3
#: Largest knee delay searched by default, seconds (as ``rorag evaluate``).
MAX_LAG_S = 0.3


def _col(name: str, values: npt.ArrayLike) -> npt.NDArray[np.float64]:
    return as_column(name, values)


def _warn(message: str, quiet: bool) -> None:
    if not quiet:
        warnings.warn(message, MetricWarning, stacklevel=3)


def _honest_stats(s: Mapping[str, Any]) -> ErrorStats:
    count = int(s["count"])
    nan = math.nan
    return {
        "count": count,
        "rmse": float(s["rmse"]) if count else nan,
        "max_abs": float(s["max_abs"]) if count else nan,
        "cumulative": float(s["cumulative"]) if count else nan,
    }


def _cycle_result(raw: Mapping[str, Any], reason_if_empty: str, detail: str, min_cycles: int,
                  quiet: bool) -> CycleMetrics:
    m: CycleMetrics = {
        "reference": _honest_stats(raw["reference"]),
        "baseline": _honest_stats(raw["baseline"]),
        "wearer_cycles": int(raw["wearer_cycles"]),
        "lost_cycles": int(raw["lost_cycles"]),
        "errors_s": raw["errors_s"],
        "cycle_start_s": raw["cycle_start_s"],
        "reason": None,
    }
    scored = m["reference"]["count"]
    if scored < min_cycles:
        if scored == 0 and m["wearer_cycles"] > 0:
            reason = "all_cycles_lost"
            detail = f"all {m['wearer_cycles']} wearer cycles were lost (no reference cycle within half a cycle)"
        elif scored == 0:
            reason = reason_if_empty
        else:
            reason = "too_few_cycles"
            detail = (f"only {scored} wearer cycle(s) (strides) scored after the warm-up "
                      f"({m['lost_cycles']} lost); at least {min_cycles} are needed")
        # The counts stay (they say how little there was); the figures go.
        for stats in (m["reference"], m["baseline"]):
            stats["rmse"] = stats["max_abs"] = stats["cumulative"] = math.nan
        m["reason"] = reason
        _warn(f"cycle metrics: nothing scored ({reason}): {detail}", quiet)
    return m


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
    min_cycles: int = MIN_CYCLES,
    quiet: bool = False,
) -> CycleMetrics:
    """Cycle-time errors of ``reference`` (e.g. ``thigh_ref_deg``) against the
    ``wearer`` thigh, over ``t >= from_s``.

    Returns ``{"reference": stats, "baseline": stats, "wearer_cycles",
    "lost_cycles", "errors_s", "cycle_start_s", "reason"}`` where ``stats``
    is ``{"count", "rmse", "max_abs", "cumulative"}`` in seconds. When
    fewer than ``min_cycles`` (5) wearer cycles -- strides, counted after
    the ``warmup`` cycles, not cycle events -- were scored, the figures are
    NaN (the counts stay) and ``reason`` is a code of
    :data:`rorag.metrics.REASONS` (``from_s_after_end``,
    ``too_few_cycles``, ``all_cycles_lost``), with a
    :class:`rorag.MetricWarning` unless ``quiet``.
    """
    tt = _col("t", t)
    raw = _rorag.cycle_metrics(tt, _col("wearer", wearer), _col("reference", reference), float(from_s), int(warmup))
    if len(tt) == 0 or float(from_s) > float(tt[-1]):
        end = f"{float(tt[-1]):g} s" if len(tt) else "no samples"
        reason, detail = "from_s_after_end", f"from_s={float(from_s):g} s is after the end of the walk ({end})"
    else:
        reason, detail = "too_few_cycles", (f"no wearer cycle after the {int(warmup)} warm-up cycles from "
                                            f"{float(from_s):g} s on (too short, or no gait)")
    return _cycle_result(raw, reason, detail, int(min_cycles), quiet)


def cycle_metrics_from_events(
    wearer_events: npt.ArrayLike,
    reference_events: npt.ArrayLike,
    *,
    warmup: int = WARMUP_CYCLES,
    min_cycles: int = MIN_CYCLES,
    quiet: bool = False,
) -> CycleMetrics:
    """:func:`cycle_metrics` from event times already detected (seconds, increasing)."""
    raw = _rorag.cycle_metrics_from_events(
        _col("wearer_events", wearer_events), _col("reference_events", reference_events), int(warmup)
    )
    return _cycle_result(raw, "too_few_cycles", f"no wearer cycle after the {int(warmup)} warm-up cycles",
                         int(min_cycles), quiet)


def _knee(
    t: npt.ArrayLike, knee: npt.ArrayLike, reference: npt.ArrayLike, from_s: float, max_lag_s: float, quiet: bool
) -> "tuple[Optional[KneeMetrics], Optional[str]]":
    tt = _col("t", t)
    raw = _rorag.knee_metrics(tt, _col("knee", knee), _col("reference", reference), float(from_s), float(max_lag_s))
    if raw is None:
        after_end = len(tt) and float(from_s) > float(tt[-1])
        reason = "from_s_after_end" if after_end else "too_few_knee_samples"
        detail = (f"fewer than 10 finite (knee, reference) pairs from {float(from_s):g} s on"
                  + (f" (the walk ends at {float(tt[-1]):g} s)" if after_end else ""))
        _warn(f"knee metrics: nothing scored ({reason}): {detail}", quiet)
        return None, reason
    m = cast(KneeMetrics, raw)
    if m["lag_at_limit"]:
        _warn(f"knee metrics: the best lag {m['lag_s']:+.3f} s is the edge of the +-{float(max_lag_s):g} s search; "
              "the true delay may be larger and the errors overstated (raise max_lag_s)", quiet)
    return m, None


def knee_metrics(
    t: npt.ArrayLike,
    knee: npt.ArrayLike,
    reference: npt.ArrayLike,
    *,
    from_s: float = 0.0,
    max_lag_s: float = MAX_LAG_S,
    quiet: bool = False,
) -> Optional[KneeMetrics]:
    """Knee-shape errors of ``reference`` (``knee_ref_deg``) against the
    wearer's ``knee``: ``{"rmse_deg", "max_abs_deg", "max_relative_pct",
    "lag_s", "samples", "lag_at_limit"}``, or None (with a
    :class:`rorag.MetricWarning` unless ``quiet``) when fewer than 10 finite
    pairs remain. ``lag_at_limit`` (also warned) means the delay search
    stopped at ``+-max_lag_s``."""
    return _knee(t, knee, reference, from_s, max_lag_s, quiet)[0]


def gait_phase_metrics(
    t: npt.ArrayLike, phase: npt.ArrayLike, heel_strikes_s: npt.ArrayLike, *, from_s: float = 0.0
) -> Optional[GaitPhaseMetrics]:
    """Gait-phase error of ``phase`` (``gait_phase``, 0..1 per stride, 0 at
    heel strike) against the phase that runs linearly between consecutive
    ``heel_strikes_s`` (e.g. ``read_events(path)["heel_strike"]``), over
    strides of plausible length from ``from_s`` on: ``{"rms_pct",
    "max_abs_pct", "offset_cycles", "strides", "skipped_strides",
    "samples"}``; None when no sample can be scored."""
    raw = _rorag.gait_phase_metrics(_col("t", t), _col("phase", phase), _col("heel_strikes_s", heel_strikes_s),
                                    float(from_s))
    return None if raw is None else cast(GaitPhaseMetrics, raw)


def time_to_lock_s(
    t: npt.ArrayLike, wearer: npt.ArrayLike, reference: npt.ArrayLike, *, restart_s: Optional[float] = None
) -> Optional[float]:
    """Seconds from ``restart_s`` (default: the first sample) to the start of
    the first wearer stride whose reference cycle time is within 10 % of the
    stride's (MODEL.md §8); None if none gets there (the run never locks)."""
    tt = _col("t", t)
    start = float(tt[0]) if restart_s is None and len(tt) else float(restart_s or 0.0)
    return _rorag.time_to_lock_s(tt, _col("wearer", wearer), _col("reference", reference), start)


def real_life_metrics(
    t: npt.ArrayLike,
    thigh: npt.ArrayLike,
    knee: Optional[npt.ArrayLike],
    output: Mapping[str, Any],
    *,
    i_safe_a: float,
    from_s: float = 0.0,
    min_cycles: int = MIN_CYCLES,
    quiet: bool = False,
) -> RealLifeMetrics:
    """The real-life figures of MODEL.md §8 for one ``Generator.process``
    output, computed by ``rorag_analysis::metrics`` as ``rorag evaluate``'s
    scenarios and ``rorag demo`` compute them: the standing figures
    (``standing``: periods, samples, the largest knee-reference deviation
    and thigh-reference range while standing, the share of samples at
    ``>= i_safe_a``; scored from 1 s after each stop), the time from the
    first motion to lock (``time_to_lock_s``, from ``restart_s``), and the
    cycle-time metrics of the walking periods only (``walking``, the stands
    masked, each period from its 3rd stride).

    The CLI scores its scenarios against their ground-truth stands; a
    recorded walk has none, so the stands here are the runs of
    ``gait_state == 0`` (standing) in ``output``: the core's own detector,
    which recognises a stop within about a second of the last stepping
    motion and a restart within a fraction of a stride (the generator
    starts standing, so ``restart_s`` is the walk's first motion).
    ``standing_reason`` is ``"no_standing"`` when no stand lasted past its
    first second; ``time_to_lock_s`` None with ``lock_reason``
    ``"never_locked"`` when no stride locks after ``restart_s``.
    """
    tt, th = _col("t", t), _col("thigh", thigh)
    kn = None if knee is None else _col("knee", knee)
    gait = np.require(output["gait_state"], dtype=np.uint8, requirements=["C_CONTIGUOUS", "ALIGNED"])
    raw = _rorag.real_life_metrics(tt, th, kn, _col("thigh_ref", output["thigh_ref_deg"]),
                                   _col("knee_ref", output["knee_ref_deg"]),
                                   _col("current", output["damper_current_a"]), gait, float(i_safe_a),
                                   float(from_s))
    standing = raw["standing"]
    standing_reason: Optional[str] = None
    if standing is None or standing["periods"] == 0:
        standing, standing_reason = None, "no_standing"
    elif kn is None or not np.isfinite(kn).any():
        standing = dict(standing)
        standing["max_knee_deviation_deg"] = math.nan  # no knee to deviate from
    lock = raw["time_to_lock_s"]
    return {
        "stand_start_s": raw["stand_start_s"],
        "stand_end_s": raw["stand_end_s"],
        "restart_s": raw["restart_s"],
        "standing": cast(Optional[StandingMetrics], standing),
        "standing_reason": standing_reason,
        "time_to_lock_s": lock,
        "lock_reason": None if lock is not None else "never_locked",
        "walking": _cycle_result(raw["walking"], "too_few_cycles", "no walking-period cycle after the warm-up",
                                 int(min_cycles), quiet),
    }


def evaluate(
    t: npt.ArrayLike,
    thigh: npt.ArrayLike,
    knee: Optional[npt.ArrayLike],
    output: Mapping[str, Any],
    *,
    from_s: float = 0.0,
    warmup: int = WARMUP_CYCLES,
    max_lag_s: float = MAX_LAG_S,
    heel_strikes_s: Optional[npt.ArrayLike] = None,
    i_safe_a: Optional[float] = None,
    min_cycles: int = MIN_CYCLES,
    quiet: bool = False,
) -> Evaluation:
    """Every MODEL.md §8 metric of one ``Generator.process`` output: ``{"cycle",
    "knee", "knee_reason", "gait_phase", "phase_reason", "time_to_lock_s",
    "lock_reason", "real_life"}``.

    ``knee`` None (a thigh-only walk) gives ``knee`` None with
    ``knee_reason`` ``"no_knee"``; ``gait_phase`` needs ``heel_strikes_s``
    (else None, ``phase_reason`` ``"no_heel_strikes"``). Cycle figures
    over fewer than ``min_cycles`` strides are NaN (``too_few_cycles``;
    ``rorag evaluate`` prints them over any count: ``min_cycles=1``
    reproduces it). ``time_to_lock_s``
    counts from the first sample (the paper's figure); the time from the
    first *motion* to lock, the standing figures and the walking periods
    are in ``real_life`` (:func:`real_life_metrics`, with ``i_safe_a`` the
    config's ``damper.i_safe_a``, default 1.0 A). A run that never locks
    gives ``time_to_lock_s`` None, ``lock_reason`` ``"never_locked"`` and a
    :class:`rorag.LockWarning`; metrics over nothing are NaN with a reason
    code of :data:`REASONS` (see :func:`cycle_metrics`). ``quiet``
    silences the warnings.
    """
    tt, th = _col("t", t), _col("thigh", thigh)
    thigh_ref = output["thigh_ref_deg"]
    knee_m: Optional[KneeMetrics] = None
    if knee is None:
        knee_reason: Optional[str] = "no_knee"
    else:
        knee_m, knee_reason = _knee(tt, knee, output["knee_ref_deg"], from_s, max_lag_s, quiet)
    phase = None
    phase_reason: Optional[str] = "no_heel_strikes"
    if heel_strikes_s is not None and "gait_phase" in output:
        phase = gait_phase_metrics(tt, output["gait_phase"], heel_strikes_s, from_s=from_s)
        phase_reason = None if phase is not None else "no_phase_strides"
    lock = time_to_lock_s(tt, th, thigh_ref)
    if lock is None and not quiet:
        warnings.warn("the run never locked: no wearer stride had a reference cycle within 10 % of its length "
                      "(a wrong config for this walk, a walk without gait, or the wrong units?)",
                      LockWarning, stacklevel=2)
    real_life = None
    if "gait_state" in output and "damper_current_a" in output:
        real_life = real_life_metrics(tt, th, knee, output, i_safe_a=1.0 if i_safe_a is None else float(i_safe_a),
                                      from_s=from_s, min_cycles=min_cycles, quiet=True)
    return {
        "cycle": cycle_metrics(tt, th, thigh_ref, from_s=from_s, warmup=warmup, min_cycles=min_cycles, quiet=quiet),
        "knee": knee_m,
        "knee_reason": knee_reason,
        "gait_phase": phase,
        "phase_reason": phase_reason,
        "time_to_lock_s": lock,
        "lock_reason": None if lock is not None else "never_locked",
        "real_life": real_life,
    }
