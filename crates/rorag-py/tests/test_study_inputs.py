"""A study never reports a believable wrong number: each bad input of a walk
warns naming the walk and the column, lands in the row's
``input_warnings``, and makes every metric it invalidates NaN (NA) with a
reason code; ``strict=True`` raises instead. Plus the one convention for
missing values, the "< 5 cycles" rule and the real-life (standing) figures."""

from __future__ import annotations

import math
import warnings
from typing import Any, Dict, List, Sequence

import numpy as np
import pytest

import rorag

pd = pytest.importorskip("pandas")

METRIC_GROUPS: Dict[str, Sequence[str]] = rorag.study.METRIC_GROUPS  # type: ignore[attr-defined]
REASONS: Dict[str, str] = rorag.study.REASONS  # type: ignore[attr-defined]
COUNTS = ("cycle_count", "wearer_cycles", "lost_cycles", "knee_samples", "phase_strides", "standing_periods",
          "walking_count", "walking_lost_cycles")


@pytest.fixture(scope="module")
def good(walk: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    return {k: np.array(v, copy=True) for k, v in walk.items()}


@pytest.fixture(scope="module")
def cfg(walk_config: rorag.Config) -> rorag.Config:
    return walk_config


def _run(walk: Any, cfg: rorag.Config, name: str, **kw: Any) -> "tuple[pd.Series, List[warnings.WarningMessage]]":
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = rorag.study({name: walk}, {"cfg": cfg}, modes="phase-lock", progress=False, **kw)
    assert len(table) == 1
    return table.iloc[0], list(caught)


def _invalid(row: "pd.Series", groups: Sequence[str], code: str) -> None:
    """Every metric of ``groups`` is NaN/NA and its reason is ``code``."""
    for group in groups:
        assert row[f"{group}_reason"] == code, group
        for col in METRIC_GROUPS[group]:
            assert pd.isna(row[col]), col


def _named_warning(caught: List[warnings.WarningMessage], category: type, walk: str, column: str) -> str:
    found = [str(w.message) for w in caught if issubclass(w.category, category)
             and f"walk {walk!r}" in str(w.message) and f"column {column}" in str(w.message)]
    assert found, [str(w.message) for w in caught]
    return found[0]


def test_angles_in_radians(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    rad = {"t_s": good["t_s"], "thigh_deg": np.radians(good["thigh_deg"]), "knee_deg": np.radians(good["knee_deg"])}
    row, caught = _run(rad, cfg, "rad")
    assert "radians" in _named_warning(caught, rorag.UnitWarning, "rad", "thigh_deg")
    assert "thigh_deg: " in row["input_warnings"] and "knee_deg: " in row["input_warnings"]
    _invalid(row, list(METRIC_GROUPS), "thigh_units")  # the reference came from a wrong thigh
    with pytest.raises(rorag.InputError, match="walk 'rad', column thigh_deg.*radians"):
        rorag.study({"rad": rad}, [cfg], modes="phase-lock", progress=False, strict=True)


def test_knee_alone_in_radians(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    bad = {**good, "knee_deg": np.radians(good["knee_deg"])}
    row, caught = _run(bad, cfg, "kneerad")
    _named_warning(caught, rorag.UnitWarning, "kneerad", "knee_deg")
    _invalid(row, ["knee", "standing"], "knee_units")
    assert row["cycle_reason"] is None and math.isfinite(row["cycle_rmse_s"])  # the thigh is right


def test_time_in_milliseconds(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    ms = {**good, "t_s": good["t_s"] * 1000.0}
    row, caught = _run(ms, cfg, "ms")
    assert "milliseconds" in _named_warning(caught, rorag.UnitWarning, "ms", "t_s")
    assert row["input_warnings"].startswith("t_s: ")
    _invalid(row, list(METRIC_GROUPS), "time_units")
    with pytest.raises(rorag.InputError, match="walk 'ms', column t_s"):
        rorag.study({"ms": ms}, [cfg], modes="phase-lock", progress=False, strict=True)


def test_thigh_sign_flipped(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    flipped = {**good, "thigh_deg": -good["thigh_deg"]}
    row, caught = _run(flipped, cfg, "flipped")
    assert "sign" in _named_warning(caught, rorag.UnitWarning, "flipped", "thigh_deg")
    _invalid(row, list(METRIC_GROUPS), "thigh_sign")
    with pytest.raises(rorag.InputError, match="walk 'flipped', column thigh_deg.*sign"):
        rorag.study({"flipped": flipped}, [cfg], modes="phase-lock", progress=False, strict=True)


def test_knee_column_misnamed(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    df = pd.DataFrame({"t_s": good["t_s"], "thigh_deg": good["thigh_deg"], "knee": good["knee_deg"]})
    row, caught = _run(df, cfg, "knee")
    assert "rename the column" in _named_warning(caught, rorag.ColumnWarning, "knee", "knee_deg")
    assert "'knee'" in row["input_warnings"]
    _invalid(row, ["knee"], "knee_column")  # not "no_knee": the walk has one, misnamed
    assert row["knee_lag_at_limit"] is pd.NA
    assert math.isfinite(row["cycle_rmse_s"])  # the thigh-only run is scored as such
    with pytest.raises(rorag.InputError, match="walk 'knee', column knee_deg"):
        rorag.study({"knee": df}, [cfg], modes="phase-lock", progress=False, strict=True)


def test_short_walk(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    keep = good["t_s"] < good["t_s"][0] + 6.0
    short = {k: v[keep] for k, v in good.items()}
    row, caught = _run(short, cfg, "short")
    assert "strides" in _named_warning(caught, rorag.UnitWarning, "short", "t_s")
    _invalid(row, ["cycle", "walking"], "too_short")  # no RMSE over 1-3 strides
    with pytest.raises(rorag.InputError, match="walk 'short', column t_s.*strides"):
        rorag.study({"short": short}, [cfg], modes="phase-lock", progress=False, strict=True)


def test_a_good_walk_has_no_input_warnings(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    row, caught = _run(good, cfg, "good")
    assert row["input_warnings"] is None
    assert not [w for w in caught if issubclass(w.category, (rorag.UnitWarning, rorag.ColumnWarning))]
    assert math.isfinite(row["cycle_rmse_s"]) and math.isfinite(row["knee_rmse_deg"])


def test_fewer_than_five_cycles_count_strides_not_events() -> None:
    """With the 3 warm-up cycles, 9 events hold 8 strides, 5 scored: a
    figure; 8 events hold 7 strides, 4 scored: NaN, the counts kept."""
    ev = np.arange(9.0)
    five = rorag.metrics.cycle_metrics_from_events(ev, ev + 0.1, quiet=True)
    assert five["reference"]["count"] == 5 and five["reason"] is None
    assert five["reference"]["rmse"] == pytest.approx(0.0, abs=1e-12)
    with pytest.warns(rorag.MetricWarning, match="only 4 wearer cycle"):
        four = rorag.metrics.cycle_metrics_from_events(ev[:-1], ev[:-1] + 0.1)
    assert four["reference"]["count"] == 4 and four["wearer_cycles"] == 4
    assert math.isnan(four["reference"]["rmse"]) and math.isnan(four["baseline"]["max_abs"])
    assert four["reason"] == "too_few_cycles" and rorag.metrics.MIN_CYCLES == 5


def test_missing_values_follow_one_convention(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    thigh_only = {"t_s": good["t_s"], "thigh_deg": good["thigh_deg"]}
    table = rorag.study({"both": good, "thigh": thigh_only}, [cfg], progress=False)
    assert table["knee_lag_at_limit"].dtype == "boolean"
    for col in COUNTS:
        assert table[col].dtype == "Int64", col
    reasons = [c for c in table.columns if c.endswith("_reason")]
    assert sorted(reasons) == sorted(f"{g}_reason" for g in METRIC_GROUPS)
    for col in reasons + ["input_warnings", "error"]:
        assert table[col].dtype == object, col
        assert all(v is None or isinstance(v, str) for v in table[col]), col
        assert all(v is None or v in REASONS for v in table[col]) or not col.endswith("_reason"), col
    by = table[table["walk"] == "thigh"]
    assert (by["knee_reason"] == "no_knee").all()
    assert by["knee_lag_at_limit"].isna().all() and by["knee_samples"].isna().all()
    assert (table[table["walk"] == "both"]["knee_lag_at_limit"] == False).all()  # noqa: E712
    # No heel strikes for a dict walk: the gait phase is NaN with its reason.
    assert (table["phase_reason"] == "no_heel_strikes").all() and table["phase_rms_pct"].isna().all()
    # Every reason code is documented in study's docstring.
    for code in REASONS:
        assert f"``{code}``" in (rorag.study.__doc__ or ""), code


def test_a_failed_row_has_every_reason_run_error(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    bad = {k: np.array(v, copy=True) for k, v in good.items()}
    bad["thigh_deg"][500] = np.nan
    row, _ = _run(bad, cfg, "nan")
    assert "thigh[500]" in row["error"]
    _invalid(row, list(METRIC_GROUPS), "run_error")


def _with_stand(walk: Dict[str, np.ndarray], stand_s: float) -> Dict[str, np.ndarray]:
    """``walk`` after ``stand_s`` of quiet standing (the walk's first thigh
    and knee angles held, with +-0.35 deg of sway, so the walk starts from
    where the stand was), then the walk itself."""
    dt = float(np.median(np.diff(walk["t_s"])))
    n = int(round(stand_s / dt))
    rng = np.random.default_rng(7)
    t = np.concatenate([np.arange(n) * dt, walk["t_s"] - walk["t_s"][0] + n * dt])
    sway = 0.3 * np.sin(2 * np.pi * 0.3 * np.arange(n) * dt) + 0.05 * rng.standard_normal(n)
    thigh = np.concatenate([walk["thigh_deg"][0] + sway - sway[-1], walk["thigh_deg"]])
    knee = np.concatenate([walk["knee_deg"][0] + 0.1 * (sway - sway[-1]), walk["knee_deg"]])
    return {"t_s": t, "thigh_deg": thigh, "knee_deg": knee}


def test_standing_figures_and_lock_from_the_first_motion(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    """A walk that starts with 10 s of standing: ``time_to_lock_s`` (from
    the first sample) is over 10 s, the time from the first motion to lock
    is what the CLI demo reports, and the stand is scored."""
    walk = _with_stand(good, 10.0)
    row, _ = _run(walk, cfg, "stand")
    assert row["time_to_lock_s"] > 10.0
    assert 10.0 <= row["restart_s"] <= 10.0 + cfg.cycle_time_s  # the first step, found by the core
    assert 0.0 <= row["restart_to_lock_s"] <= 3.0 * cfg.cycle_time_s
    assert row["restart_to_lock_s"] == pytest.approx(row["time_to_lock_s"] - row["restart_s"], abs=1e-9)
    assert row["standing_reason"] is None and row["standing_periods"] >= 1
    # Standing: the references hold still and the damper holds the knee.
    # Within the sway band B = 4 deg either side of the posture (the stand ends
    # where the step leaves it; docs/MODEL.md §8).
    assert row["standing_max_thigh_ref_range_deg"] <= 2 * 4.0
    assert row["standing_share_at_safe_current"] == pytest.approx(1.0)
    assert math.isfinite(row["standing_max_knee_deviation_deg"])
    # The walking periods are scored with the stand masked.
    assert row["walking_reason"] is None and row["walking_count"] >= 30
    assert row["walking_rmse_s"] <= 2.0 * row["cycle_rmse_s"] + 0.01


def test_real_life_metrics_are_the_cores(good: Dict[str, np.ndarray], cfg: rorag.Config) -> None:
    """metrics.real_life_metrics reports the stands the core's gait state
    saw and the core's time to lock from the first motion."""
    walk = _with_stand(good, 10.0)
    out = rorag.Generator(cfg).process(walk)
    life = rorag.metrics.real_life_metrics(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out, i_safe_a=1.0)
    standing = out["gait_state"] == 0
    detected = walk["t_s"][np.argmax(~standing)]
    # The stand starts where the generator does (standing) and ends where the
    # step left the sway band, before the detector could tell (within a stride).
    assert life["stand_start_s"][0] == walk["t_s"][0]
    assert detected - cfg.cycle_time_s <= life["stand_end_s"][0] <= detected
    assert life["stand_end_s"][0] >= 10.0  # not before the walk began
    first_motion = life["restart_s"]
    assert first_motion == life["stand_end_s"][0]
    direct = rorag.metrics.time_to_lock_s(walk["t_s"], walk["thigh_deg"], out["thigh_ref_deg"],
                                          restart_s=first_motion)
    assert life["time_to_lock_s"] == direct and life["lock_reason"] is None
    thigh_only = rorag.metrics.real_life_metrics(walk["t_s"], walk["thigh_deg"], None, out, i_safe_a=1.0)
    assert thigh_only["standing"] is not None and math.isnan(thigh_only["standing"]["max_knee_deviation_deg"])


def test_previous_cycle_held_at_nominal_is_flagged(walks: Dict[str, Dict[str, np.ndarray]]) -> None:
    """A config whose band excludes every gait of the walk: previous-cycle
    holds the nominal T, T2, bit-identical to open-loop, and says so."""
    w = next(v for k, v in walks.items() if "middle" in k)
    cfg = rorag.calibrate(w).replace(T=0.6 * rorag.calibrate(w)["T"], T2=0.6 * rorag.calibrate(w)["T2"])
    with pytest.warns(rorag.MetricWarning, match="held the nominal T, T2"):
        table = rorag.study({"w": w}, {"fast": cfg}, modes=["previous-cycle", "open-loop"], progress=False)
    by = table.set_index("mode")
    prev = rorag.Generator(cfg, "previous-cycle").process(w)
    ol = rorag.Generator(cfg, "open-loop").process(w)
    assert np.array_equal(prev["thigh_ref_deg"], ol["thigh_ref_deg"])  # what the flag says
    assert by.loc["previous-cycle", "held_at_nominal"] == True  # noqa: E712
    assert by.loc["previous-cycle", "nominal_share"] == 1.0
    assert by.loc["open-loop", "held_at_nominal"] is pd.NA and by.loc["open-loop", "nominal_reason"] == "open_loop"
    own = rorag.study({"w": w}, {"own": rorag.calibrate(w)}, modes=["previous-cycle"], progress=False)
    assert own.iloc[0]["held_at_nominal"] == False and own.iloc[0]["nominal_share"] < 0.1  # noqa: E712
