"""Types of the public API: the mode names as a ``Literal``, the result
records as ``TypedDict``\\ s, and the warnings the package emits."""

from __future__ import annotations

import os
from typing import Dict, Literal, Optional, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__all__ = [
    "CalibrationInfo",
    "Counters",
    "CycleMetrics",
    "ErrorStats",
    "Evaluation",
    "GaitPhaseMetrics",
    "KneeMetrics",
    "LockWarning",
    "MetricWarning",
    "Mode",
    "MODE_NAMES",
    "ColumnWarning",
    "PrecisionWarning",
    "RealLifeMetrics",
    "RoragWarning",
    "StandingMetrics",
    "UnitWarning",
]

#: A synchronization mode of the core (``rorag_core::SyncMode``):
#: ``"phase-lock"`` (the default: continuous phase lock to the wearer's
#: thigh), ``"paper"`` (the paper's frequency control, eqs. 8-10),
#: ``"previous-cycle"`` (the last measured gait's ``T, T2``; the paper's
#: baseline) and ``"open-loop"`` (nominal ``T, T2``, no synchronization).
Mode = Literal["phase-lock", "paper", "previous-cycle", "open-loop"]

#: The mode names in report order (equal to :data:`rorag.MODES`, which comes
#: from the core; a test checks they agree).
MODE_NAMES: Tuple[Mode, ...] = ("phase-lock", "paper", "previous-cycle", "open-loop")

FloatArray = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]


class RoragWarning(UserWarning):
    """Base class of the warnings of the ``rorag`` package."""


class UnitWarning(RoragWarning):
    """The input looks like it is in the wrong unit: time steps that look
    like milliseconds, angles that look like radians (``strict=True`` raises
    :class:`rorag.InputError` instead)."""


class ColumnWarning(RoragWarning):
    """A table has a column that looks like a walk column under another name
    (``knee`` or ``knee_angle`` where ``knee_deg`` is read): the run goes on
    without it (thigh only, for the knee), which is rarely what was meant."""


class PrecisionWarning(RoragWarning):
    """Input of a lower precision than float64 (float32, float16) was
    converted: exact, but the samples already lost digits, so the outputs
    differ from those of the float64 recording (``strict=True`` raises)."""


class LockWarning(RoragWarning):
    """A run never locked: no wearer stride had a reference cycle within
    10 % of its length (``rorag_core::metrics::time_to_lock_s``)."""


class MetricWarning(RoragWarning):
    """A metric could not be computed as asked: nothing was scored (the
    value is NaN and ``reason`` says why) or the knee lag search stopped at
    its limit (``lag_at_limit``)."""


class ErrorStats(TypedDict):
    """Signed errors, seconds: ``count``, ``rmse``, ``max_abs``,
    ``cumulative`` (sum). NaN (not 0) when ``count`` is 0."""

    count: int
    rmse: float
    max_abs: float
    cumulative: float


class CycleMetrics(TypedDict):
    """Gait-cycle-time errors of the reference against the wearer (MODEL.md §8)."""

    reference: ErrorStats
    baseline: ErrorStats
    wearer_cycles: int
    lost_cycles: int
    errors_s: FloatArray
    cycle_start_s: FloatArray
    #: None when cycles were scored, else why not.
    reason: Optional[str]


class KneeMetrics(TypedDict):
    """Knee-shape errors with the delay removed (MODEL.md §8)."""

    rmse_deg: float
    max_abs_deg: float
    max_relative_pct: float
    lag_s: float
    samples: int
    #: The best delay is the edge of the ``+-max_lag_s`` search: the true
    #: delay may be larger and the errors are then overstated.
    lag_at_limit: bool


class GaitPhaseMetrics(TypedDict):
    """Gait-phase error against heel-strike events (MODEL.md §8, "Gait phase")."""

    rms_pct: float
    max_abs_pct: float
    offset_cycles: float
    strides: int
    skipped_strides: int
    samples: int


class StandingMetrics(TypedDict):
    """Standing figures of MODEL.md §8 (``rorag_analysis::metrics::StandingMetrics``)."""

    periods: int
    samples: int
    #: NaN on a thigh-only walk.
    max_knee_deviation_deg: float
    max_thigh_ref_range_deg: float
    share_at_safe_current: float


class RealLifeMetrics(TypedDict):
    """:func:`rorag.metrics.real_life_metrics`: the real-life figures of one run."""

    stand_start_s: FloatArray
    stand_end_s: FloatArray
    #: The first motion after the first stand (the walk's first motion), s.
    restart_s: Optional[float]
    standing: Optional[StandingMetrics]
    standing_reason: Optional[str]
    #: Seconds from ``restart_s`` to the first locked stride; None: never.
    time_to_lock_s: Optional[float]
    lock_reason: Optional[str]
    walking: CycleMetrics


class Evaluation(TypedDict):
    """:func:`rorag.metrics.evaluate`: the MODEL.md §8 metrics of one run.
    Every ``*_reason`` is None or a code of :data:`rorag.metrics.REASONS`."""

    cycle: CycleMetrics
    knee: Optional[KneeMetrics]
    #: Why ``knee`` is None (``no_knee``, ``too_few_knee_samples`` ...), else None.
    knee_reason: Optional[str]
    gait_phase: Optional[GaitPhaseMetrics]
    phase_reason: Optional[str]
    #: Seconds from the first sample to the first locked stride; None: never.
    time_to_lock_s: Optional[float]
    lock_reason: Optional[str]
    #: None when ``output`` lacks ``gait_state``/``damper_current_a``.
    real_life: Optional[RealLifeMetrics]


class Counters(TypedDict):
    """``Generator.counters``."""

    accepted: int
    rejected: int
    consecutive_rejected: int
    gaits: int


class Strides(TypedDict):
    """The strides calibration used, seconds."""

    onset_s: FloatArray
    cycle_s: FloatArray
    stance_s: FloatArray


class CalibrationInfo(TypedDict):
    """``calibrate(..., return_info=True)``'s second item."""

    strides: Strides
    dropped_strides: int
    knee_source: Literal["walk", "other-walk", "population"]
    strides_used: int
    start_stop_strides: int
    standing_s: float
    heel_strike_phase: Optional[float]


#: ``Generator.process``'s result: one array per :data:`rorag.COLUMNS` name.
Output = Dict[str, npt.NDArray[np.generic]]
