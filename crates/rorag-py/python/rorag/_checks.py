"""Input checks of the public functions: dtypes and shapes, and warnings for
likely unit mistakes. None of this changes a number the core computes; it
only refuses or warns before the core runs."""

from __future__ import annotations

import warnings
from typing import Any, Dict, List, NamedTuple, Optional

import numpy as np
import numpy.typing as npt

from ._rorag import InputError
from ._types import FloatArray, PrecisionWarning, UnitWarning

__all__ = ["INPUT_PROBLEMS", "InputProblem", "as_column", "check_units", "unit_problems"]

#: A median sample interval at or above this many "seconds" means the time
#: axis is almost surely in milliseconds (gait data are sampled at >= 50 Hz).
MS_SUSPECT_DT_S = 0.5
#: A thigh whose 1st-99th percentile span is below this many "degrees" while
#: every value is within +-pi: almost surely radians (a walking thigh swings
#: 30-60 deg; radians give 0.5-1).
RAD_SUSPECT_SPAN = 3.5
#: The radians check needs this many samples (a short chunk may be a stand).
RAD_CHECK_MIN_SAMPLES = 200


def input_error(message: str, index: Optional[int] = None) -> InputError:
    """An :class:`InputError` with its ``index``."""
    err = InputError(message)
    err.index = index
    return err


def as_column(name: str, values: npt.ArrayLike, *, strict: bool = False) -> FloatArray:
    """``values`` as a contiguous 1-D float64 array, or a clear error.

    Integer dtypes and float64 convert exactly. float32/float16 also convert
    exactly, but such samples already lost digits (a float32 thigh angle is
    off by up to ~1e-6 deg, which moves ``thigh_ref`` by ~0.07 deg through
    the oscillator): a :class:`PrecisionWarning`, or with ``strict`` an
    :class:`InputError`. Other dtypes raise ``TypeError``; anything not 1-D
    raises :class:`InputError`. The result is contiguous and aligned (a
    copy only when needed).
    """
    a = np.asarray(values)
    if a.dtype.kind not in "fiu":
        raise TypeError(f"{name}: expected real numbers (a float or int array), got dtype {a.dtype}")
    if a.ndim != 1:
        raise input_error(f"{name}: expected a 1-D array, got shape {a.shape}")
    if a.dtype.kind == "f" and a.dtype.itemsize < 8:
        msg = (f"{name} is {a.dtype} ({np.finfo(a.dtype).precision} significant digits): converted to float64, "
               "but the outputs differ from those of a float64 recording of the same walk; pass float64")
        if strict:
            raise input_error(msg)
        warnings.warn(msg, PrecisionWarning, stacklevel=3)
    # Aligned too: arrays unpickled from a byte stream (Dask moves data that
    # way) can start at an odd address, which the native module refuses.
    return np.require(a, dtype=np.float64, requirements=["C_CONTIGUOUS", "ALIGNED"])


class InputProblem(NamedTuple):
    """One finding of the plausibility checks: ``code`` (one of
    :data:`INPUT_PROBLEMS`), the ``column`` it is about and a ``message``
    that says what was seen and what to do."""

    code: str
    column: str
    message: str


#: The plausibility findings, by code, and the metrics each one
#: invalidates: ``"all"`` every metric (the reference is computed from a
#: wrong thigh or time), ``"knee"`` the knee and standing metrics (the
#: standing figures include the knee's deviation), ``"knee_only"`` the knee
#: metrics (a thigh-only run is scored as such), ``"cycle"`` the cycle-time
#: metrics of the whole walk and of its walking periods.
INPUT_PROBLEMS: Dict[str, str] = {
    "time_units": "all",
    "thigh_units": "all",
    "thigh_sign": "all",
    "knee_units": "knee",
    "knee_column": "knee_only",
    "too_short": "cycle",
}


def _raise_or_warn(problems: List[InputProblem], strict: bool, prefix: str = "", category: Any = None) -> None:
    for p in problems:
        message = f"{prefix}{p.message}"
        if strict:
            raise input_error(message)
        warnings.warn(message, category or UnitWarning, stacklevel=4)


def check_units(t: FloatArray, thigh: FloatArray, knee: Optional[FloatArray], *, strict: bool) -> None:
    """Warns (:class:`UnitWarning`) or, with ``strict``, raises
    :class:`InputError` for each of :func:`unit_problems`."""
    _raise_or_warn(unit_problems(t, thigh, knee), strict)


def unit_problems(t: FloatArray, thigh: FloatArray, knee: Optional[FloatArray]) -> List[InputProblem]:
    """Input that looks like the wrong unit: a median time step >= 0.5 s
    (``t`` in milliseconds?), angles that stay within +-pi with a span of a
    few units (radians?), and a thigh whose sign looks flipped
    (:func:`sign_problems`). Cheap: one pass over (a subsample of) the
    columns."""
    found: List[InputProblem] = []
    n = len(t)
    if n < 3:
        return found
    step = max(1, n // 20_000)
    dt = np.diff(t[::step]) / step if step > 1 else np.diff(t)
    finite = dt[np.isfinite(dt)]
    if finite.size and float(np.median(finite)) >= MS_SUSPECT_DT_S:
        median = float(np.median(finite))
        found.append(InputProblem("time_units", "t_s", f"the median time step is {median:g} s "
                                  f"({1.0 / median:.3g} Hz): is t in milliseconds? t must be in seconds"))
    if n < RAD_CHECK_MIN_SAMPLES:
        return found  # a short chunk (streaming) may well be a quiet stand
    for name, x in (("thigh", thigh), ("knee", knee)):
        if x is None:
            continue
        v = x[::step]
        v = v[np.isfinite(v)]
        if v.size < 3:
            continue
        lo, hi = np.percentile(v, [1.0, 99.0])
        if float(np.max(np.abs(v))) <= np.pi and 0.0 < hi - lo < RAD_SUSPECT_SPAN:
            found.append(InputProblem(f"{name}_units", f"{name}_deg",
                                      f"{name} spans only {hi - lo:.3g} (1st-99th percentile) and stays within "
                                      "+-pi: is it in radians? angles must be in degrees"))
    if not any(p.code == "thigh_units" for p in found):
        found.extend(sign_problems(t, thigh, knee))
    return found


#: Shortest walk the sign check judges, s: a few strides.
SIGN_CHECK_MIN_S = 5.0

# The sign check's thresholds. A flipped sign turns every rising sample into
# a falling one, so a share of rising samples ``r`` becomes ``1 - r``: 0.5
# cannot tell the two apart, and each threshold sits halfway between 0.5
# and what a flipped thigh gives by the physiology of walking (Perry &
# Burnfield 2010, Gait Analysis, 2nd ed., ch. 8: the hip extends from initial
# contact to its peak extension at 50-55 % of the stride, then flexes to its
# peak near 85 %, and extends a little in terminal swing).

#: Least share of the knee's swing-flexion peak (its top tenth, mid-swing)
#: at which the thigh rises: the hip flexes through all of mid-swing, so a
#: right sign gives about 1 and a flipped one about 0; halfway from 0.5 to 0.
SIGN_RISING_AT_KNEE_PEAK_MIN = 0.25

#: Largest share of its moving time a thigh may rise: the hip flexes over
#: 30-35 % of the stride (peak extension to peak flexion), so a flipped thigh
#: rises over 65-70 %; halfway from 0.5 to 0.65.
SIGN_RISING_MAX = 0.575


def check_sign(t: FloatArray, thigh: FloatArray, knee: Optional[FloatArray], *, strict: bool) -> None:
    """Warns or, with ``strict``, raises for each of :func:`sign_problems`."""
    _raise_or_warn(sign_problems(t, thigh, knee), strict)


def sign_problems(t: FloatArray, thigh: FloatArray, knee: Optional[FloatArray]) -> List[InputProblem]:
    """A thigh whose sign looks flipped (flexion must be positive,
    docs/MODEL.md §1). With a knee: the knee's swing flexion (its
    top tenth) comes while the thigh swings forward, so the thigh rises
    there: flagged when it rises at fewer than
    :data:`SIGN_RISING_AT_KNEE_PEAK_MIN` of them. Thigh only: the thigh
    rises from its peak extension to its peak flexion, about a third of a
    stride: flagged when it rises more than :data:`SIGN_RISING_MAX` of its
    moving time. A walk between the two (rising about half the time) is not
    judged."""
    n = len(t)
    if n < RAD_CHECK_MIN_SAMPLES or not (t[-1] - t[0] >= SIGN_CHECK_MIN_S):
        return []
    dt = float(np.median(np.diff(t)))
    if not (1e-5 <= dt <= 0.1):
        return []  # no walk's sampling (the unit check speaks for milliseconds)
    k = max(1, min(n // 4, int(round(0.05 / dt))))  # 50 ms of smoothing against sensor noise
    with np.errstate(all="ignore"):  # repeated stamps, NaN: judged on what is finite
        smooth = np.convolve(thigh, np.ones(k) / k, mode="same")
        rate = np.gradient(smooth, t)
        moving = np.abs(rate) > 5.0
        if knee is not None and np.isfinite(knee).sum() > RAD_CHECK_MIN_SAMPLES:
            top = knee > np.nanpercentile(knee, 90.0)
            sel = top & moving
            if sel.sum() >= 20:
                rising = float(np.mean(rate[sel] > 0.0))
                if rising < SIGN_RISING_AT_KNEE_PEAK_MIN:
                    return [InputProblem("thigh_sign", "thigh_deg",
                                         f"the thigh falls during the knee's swing flexion ({rising:.0%} rising): "
                                         "is the thigh's sign flipped? thigh flexion must be positive")]
                return []
        if moving.sum() >= 100:
            rising = float(np.mean(rate[moving] > 0.0))
            if rising > SIGN_RISING_MAX:
                return [InputProblem("thigh_sign", "thigh_deg",
                                     f"the thigh rises {rising:.0%} of its moving time (swing is about 40 % of a "
                                     "stride): is its sign flipped? thigh flexion must be positive")]
    return []


def scalar(name: str, value: Any) -> float:
    """A real number as float, or ``TypeError``."""
    if isinstance(value, (str, bytes, bool)) or not hasattr(value, "__float__"):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    return float(value)
