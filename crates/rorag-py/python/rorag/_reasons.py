"""The one set of reasons a metric is missing (NaN, NA or None), shared by
:mod:`rorag.metrics` and :func:`rorag.study`.

A metric that was not computed, or whose input failed a plausibility
check, is NaN (a nullable count or flag is ``pandas.NA``) and its group's
``*_reason`` is one of these codes; a metric that was computed has reason
None. The codes are stable (compare against them); the warnings that go
with them carry the details (the walk, the column, the numbers).
"""

from __future__ import annotations

from typing import Dict

__all__ = ["MIN_CYCLES", "REASONS"]

#: Fewest wearer cycles (strides, after the warm-up) a cycle-time metric is
#: reported over: an RMSE over fewer strides is one stride's noise, not a
#: figure (MODEL.md §8; calibration asks the same 5 strides).
MIN_CYCLES = 5

#: Every reason code, with what it means.
REASONS: Dict[str, str] = {
    # Nothing to score.
    "from_s_after_end": "from_s is after the end of the walk: nothing is scored",
    "too_few_cycles": f"fewer than {MIN_CYCLES} wearer cycles (strides) after the warm-up (a short walk, or no gait)",
    "all_cycles_lost": "every wearer cycle was lost (no reference cycle within half a cycle)",
    "no_knee": "no knee angle (a thigh-only walk)",
    "too_few_knee_samples": "fewer than 10 finite (knee, knee reference) pairs",
    "no_heel_strikes": "the walk has no heel-strike events (the gait-phase metric needs them)",
    "no_phase_strides": "no stride between two heel strikes could be scored",
    "never_locked": "no wearer stride had a reference cycle within 10 % of its length",
    "no_standing": "the run has no standing period (no stand, so no standing figures and no restart)",
    "open_loop": "open-loop mode holds the nominal T, T2 by design (nothing to compare)",
    "no_gait": "no sample came after a complete wearer gait",
    # The input failed a plausibility check (the row's input_warnings say which).
    "time_units": "t looks like milliseconds, not seconds: every metric is invalid",
    "thigh_units": "the thigh looks like radians, not degrees: every metric is invalid",
    "thigh_sign": "the thigh's sign looks flipped (flexion must be positive): every metric is invalid",
    "knee_units": "the knee looks like radians, not degrees: the knee metrics are invalid",
    "knee_column": "a column looks like the knee but is not named knee_deg: the walk ran thigh only",
    "too_short": "the walk has too few strides to score",
    # The run itself.
    "run_error": "the run failed (its error column says why)",
}
