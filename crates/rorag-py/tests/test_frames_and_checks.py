"""DataFrames in and out; honest metrics; unit and precision checks; typing
and a clean namespace."""

from __future__ import annotations

import inspect
import math
import typing
import warnings
from typing import Dict

import numpy as np
import pytest

import rorag
from rorag import metrics

pd = pytest.importorskip("pandas")

CLI_DTYPES = {"phase_a": np.bool_, "phase_b": np.bool_, "status": np.uint32, "gait_state": np.uint8}


def test_process_and_calibrate_take_a_dataframe(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    df = pd.DataFrame(walk)
    assert rorag.calibrate(df) == walk_config
    arrays = rorag.Generator(walk_config).process(walk["t_s"], walk["thigh_deg"], walk["knee_deg"])
    frame = rorag.Generator(walk_config).process(df, as_frame=True)
    assert list(frame.columns) == rorag.COLUMNS
    for col in rorag.COLUMNS:
        assert frame[col].dtype == CLI_DTYPES.get(col, np.float64), col
        assert np.array_equal(frame[col].to_numpy(), arrays[col], equal_nan=arrays[col].dtype.kind == "f"), col
    thigh_only = rorag.Generator(walk_config).process(df[["t_s", "thigh_deg"]])
    assert np.array_equal(thigh_only["thigh_ref_deg"],
                          rorag.Generator(walk_config).process(walk["t_s"], walk["thigh_deg"])["thigh_ref_deg"])
    with pytest.raises(rorag.InputError, match="no column 'thigh_deg'"):
        rorag.Generator(walk_config).process(df.rename(columns={"thigh_deg": "thigh"}))
    with pytest.raises(TypeError, match="either a table"):
        rorag.Generator(walk_config).process(df, walk["thigh_deg"])


def test_metrics_over_nothing_are_nan_with_a_reason(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    out = rorag.Generator(walk_config).process(walk)
    with pytest.warns(rorag.MetricWarning, match="after the end of the walk"):
        m = metrics.evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out, from_s=100.0)
    ref = m["cycle"]["reference"]
    assert ref["count"] == 0 and math.isnan(ref["rmse"]) and math.isnan(ref["max_abs"])
    assert m["cycle"]["reason"] == "from_s_after_end"
    assert m["knee"] is None and m["knee_reason"] == "from_s_after_end"
    ok = metrics.evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out, quiet=True)
    assert ok["cycle"]["reason"] is None and ok["cycle"]["reference"]["rmse"] > 0
    assert ok["knee"] is not None and ok["knee"]["lag_at_limit"] is False


def test_knee_lag_at_the_search_limit_is_reported() -> None:
    t = np.arange(4000) * 0.005
    knee = 30 + 30 * np.sin(2 * np.pi * t / 1.1)
    late = 30 + 30 * np.sin(2 * np.pi * (t - 0.2) / 1.1)  # the reference lags 0.2 s
    found = metrics.knee_metrics(t, knee, late, max_lag_s=0.3)
    assert found is not None and found["lag_s"] == pytest.approx(0.2) and not found["lag_at_limit"]
    with pytest.warns(rorag.MetricWarning, match="edge of the"):
        capped = metrics.knee_metrics(t, knee, late, max_lag_s=0.05)
    assert capped is not None and capped["lag_at_limit"] and capped["lag_s"] == pytest.approx(0.05)


def test_unit_mistakes_warn_or_raise(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    t, th, kn = walk["t_s"], walk["thigh_deg"], walk["knee_deg"]
    with pytest.warns(rorag.UnitWarning, match="milliseconds"):
        rorag.Generator(walk_config).process(t * 1000.0, th, kn)
    with pytest.raises(rorag.InputError, match="milliseconds"):
        rorag.Generator(walk_config).process(t * 1000.0, th, kn, strict=True)
    with pytest.warns(rorag.UnitWarning, match="radians"):
        rorag.Generator(walk_config).process(t, np.deg2rad(th), kn)
    with pytest.raises(rorag.InputError, match="radians"):
        rorag.calibrate(t, np.deg2rad(th), np.deg2rad(kn), strict=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # degrees and seconds: silent
        rorag.Generator(walk_config).process(t, th, kn)
        rorag.Generator(walk_config).process(t[:50], th[:50] * 0 + 1.0, kn[:50])  # a short quiet chunk


def test_float32_converts_with_a_warning_or_is_refused(walk: Dict[str, np.ndarray],
                                                       walk_config: rorag.Config) -> None:
    t, th = walk["t_s"], walk["thigh_deg"]
    with pytest.warns(rorag.PrecisionWarning, match="float32"):
        out32 = rorag.Generator(walk_config).process(t, th.astype(np.float32))
    exact = rorag.Generator(walk_config).process(t, th.astype(np.float32).astype(np.float64))
    assert np.array_equal(out32["thigh_ref_deg"], exact["thigh_ref_deg"])  # converted exactly
    with pytest.raises(rorag.InputError, match="float32"):
        rorag.Generator(walk_config).process(t, th.astype(np.float32), strict=True)


def test_a_run_that_never_locks_warns(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    slow = walk_config.replace(T=3.0 * walk_config.cycle_time_s, T2=3.0 * walk_config.stance_time_s)
    out = rorag.Generator(slow, "open-loop").process(walk)
    with pytest.warns(rorag.LockWarning, match="never locked"):
        m = metrics.evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out)
    assert m["time_to_lock_s"] is None
    good = rorag.Generator(walk_config).process(walk)
    lock = metrics.evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], good, quiet=True)["time_to_lock_s"]
    assert lock is not None and 0 <= lock < 20


def test_modes_are_literal_and_documented() -> None:
    assert typing.get_args(rorag.Mode) == tuple(rorag.MODES) == ("phase-lock", "paper", "previous-cycle", "open-loop")
    for doc in (rorag.Generator.__doc__, rorag.Config.mode.__doc__, rorag.__doc__, rorag.study.__doc__):
        for mode in rorag.MODES:
            assert mode in str(doc), (mode, doc)
    hints = typing.get_type_hints(rorag.Generator.__init__)
    assert rorag.Mode in typing.get_args(hints["mode"])
    assert typing.get_type_hints(rorag.metrics.evaluate)["return"] is rorag.Evaluation


def test_dir_is_clean() -> None:
    names = dir(rorag)
    for private in ("np", "os", "csv", "_rorag", "Any", "Optional", "annotations"):
        assert private not in names, private
    assert names == sorted(rorag.__all__)
    for name in rorag.__all__:
        assert getattr(rorag, name) is not None
        obj = getattr(rorag, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert obj.__doc__, name
