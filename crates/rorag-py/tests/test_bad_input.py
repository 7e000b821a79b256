"""Bad input raises the documented exception, never crashes:

* arrays of different lengths, not 1-D          -> rorag.InputError (ValueError)
* non-increasing t, NaN/inf, angle beyond limit  -> rorag.InputError with .index
  (default on_invalid="raise"; "flag" processes them as the CLI does)
* non-numeric dtype (str, object, complex, bool) -> TypeError
"""

from __future__ import annotations

from typing import Any, Dict

import numpy as np
import pytest

import rorag


@pytest.fixture()
def short(walk: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    return {k: v[:200].copy() for k, v in walk.items()}


def process(cfg: rorag.Config, **kw: Any) -> Dict[str, np.ndarray]:
    return rorag.Generator(cfg).process(**kw)


def test_different_lengths(short: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    t, th, kn = short["t_s"], short["thigh_deg"], short["knee_deg"]
    with pytest.raises(rorag.InputError, match="differ in length"):
        process(walk_config, t=t, thigh=th[:-1])
    with pytest.raises(rorag.InputError, match="knee has 199"):
        process(walk_config, t=t, thigh=th, knee=kn[:-1])
    with pytest.raises(rorag.InputError):
        rorag.metrics.cycle_metrics(t, th, th[:-1])
    with pytest.raises(rorag.InputError):
        rorag.metrics.knee_metrics(t, kn[:-1], kn)
    with pytest.raises(rorag.InputError):
        rorag.calibrate(t, th[:-1])


@pytest.mark.parametrize("shape", [(10, 2), (2, 10), (1, 1, 5)])
def test_not_one_dimensional(walk_config: rorag.Config, shape: tuple) -> None:
    bad = np.zeros(shape)
    with pytest.raises(rorag.InputError, match="1-D"):
        process(walk_config, t=bad, thigh=bad)
    with pytest.raises(rorag.InputError, match="1-D"):
        process(walk_config, t=np.arange(10.0), thigh=np.zeros(10), knee=np.zeros((10, 1)))
    with pytest.raises(rorag.InputError):
        rorag.calibrate(bad, bad)


def test_one_sample_as_numbers_is_a_row(short: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    """Numbers are one sample (the streaming path): the row step() gives,
    and the same numbers as the batch."""
    batch = rorag.Generator(walk_config).process(short)
    g = rorag.Generator(walk_config)
    for i in range(len(short["t_s"])):
        t, th, kn = short["t_s"][i], short["thigh_deg"][i], short["knee_deg"][i]
        row = g.process(float(t), float(th), float(kn)) if i % 2 else g.process(t, th, kn)  # numpy scalars too
        for col in rorag.COLUMNS:
            assert row[col] == batch[col][i], (i, col)
    with pytest.raises(rorag.InputError, match="not after the previous sample"):
        g.process(0.0, 1.0)
    with pytest.raises(TypeError, match="thigh is missing"):
        g.process(1.0)
    with pytest.raises(TypeError, match="as_frame"):
        g.process(100.0, 1.0, as_frame=True)  # type: ignore[call-overload]


@pytest.mark.parametrize(
    "bad",
    [
        np.array(["0.0", "0.1"]),
        np.array([0.0, None], dtype=object),
        np.array([1 + 2j, 3 + 0j]),
        np.array([True, False]),
        np.array([b"a", b"b"]),
    ],
    ids=["str", "object", "complex", "bool", "bytes"],
)
def test_wrong_dtype_is_type_error(walk_config: rorag.Config, bad: np.ndarray) -> None:
    good = np.array([0.0, 0.01])
    with pytest.raises(TypeError, match="dtype"):
        process(walk_config, t=bad, thigh=good)
    with pytest.raises(TypeError, match="dtype"):
        process(walk_config, t=good, thigh=bad)
    with pytest.raises(TypeError, match="dtype"):
        process(walk_config, t=good, thigh=good, knee=bad)
    with pytest.raises(TypeError):
        rorag.metrics.cycle_events(good, bad)


def test_numeric_dtypes_lists_and_strided_views_are_accepted(short: Dict[str, np.ndarray],
                                                            walk_config: rorag.Config) -> None:
    t, th = short["t_s"], short["thigh_deg"]
    ref = process(walk_config, t=t, thigh=th)
    assert np.array_equal(process(walk_config, t=list(t), thigh=list(th))["thigh_ref_deg"], ref["thigh_ref_deg"])
    f32 = process(walk_config, t=t, thigh=th.astype(np.float32))
    assert f32["thigh_deg"].dtype == np.float64
    ints = process(walk_config, t=np.arange(200) * 5, thigh=np.zeros(200, dtype=np.int32))  # 5 s steps: gaps
    assert ints["status"].shape == (200,)
    both = np.stack([t, th], axis=1)  # columns of a 2-D array are strided views
    strided = process(walk_config, t=both[:, 0], thigh=both[:, 1])
    assert np.array_equal(strided["thigh_ref_deg"], ref["thigh_ref_deg"])
    empty = process(walk_config, t=np.array([]), thigh=np.array([]))
    assert all(len(v) == 0 for v in empty.values())


@pytest.mark.parametrize(
    "column, index, value, message",
    [
        ("t_s", 50, np.nan, "not a valid time"),
        ("t_s", 50, -1.0, "not a valid time"),
        ("t_s", 50, np.inf, "not a valid time"),
        ("t_s", 50, "dup", "not after the previous sample"),
        ("t_s", 50, "back", "not after the previous sample"),
        ("thigh_deg", 70, np.nan, "not finite"),
        ("thigh_deg", 70, -np.inf, "not finite"),
        ("thigh_deg", 70, 181.0, "outside"),
        ("knee_deg", 90, np.nan, "knee"),
        ("knee_deg", 90, 400.0, "knee"),
    ],
)
def test_invalid_rows_raise_with_index_and_change_nothing(short: Dict[str, np.ndarray], walk_config: rorag.Config,
                                                         column: str, index: int, value: Any, message: str) -> None:
    cols = {k: v.copy() for k, v in short.items()}
    if value == "dup":
        cols["t_s"][index] = cols["t_s"][index - 1]
    elif value == "back":
        cols["t_s"][index] = cols["t_s"][index - 1] - 0.001
    else:
        cols[column][index] = value
    g = rorag.Generator(walk_config)
    with pytest.raises(rorag.InputError, match=message) as e:
        g.process(cols["t_s"], cols["thigh_deg"], cols["knee_deg"])
    assert e.value.index == index
    assert g.counters["accepted"] == 0  # nothing ran
    flagged = g.process(cols["t_s"], cols["thigh_deg"], cols["knee_deg"], on_invalid="flag")
    bit = rorag.STATUS_BITS["KNEE_MISSING" if column == "knee_deg" else "REJECTED"]
    assert flagged["status"][index] & bit
    assert g.counters["accepted"] + g.counters["rejected"] == 200


def test_time_must_increase_across_calls(short: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    g = rorag.Generator(walk_config)
    g.process(short["t_s"][:100], short["thigh_deg"][:100])
    with pytest.raises(rorag.InputError, match="not after") as e:
        g.process(short["t_s"][50:150], short["thigh_deg"][50:150])
    assert e.value.index == 0
    with pytest.raises(rorag.InputError):
        g.step(short["t_s"][99], 1.0)
    # times that differ as floats but not as integer nanoseconds are a repeat
    with pytest.raises(rorag.InputError):
        g.step(short["t_s"][99] + 1e-13, 1.0)
    g.step(short["t_s"][100], short["thigh_deg"][100])


def test_step_rejections(walk_config: rorag.Config) -> None:
    g = rorag.Generator(walk_config)
    with pytest.raises(rorag.InputError):
        g.step(0.0, float("nan"))
    with pytest.raises(rorag.InputError):
        g.step(0.0, 1.0, float("nan"))
    with pytest.raises(TypeError):
        g.step("now", 1.0)  # type: ignore[arg-type]
    row = g.step(0.0, float("nan"), on_invalid="flag")
    assert row["status"] & rorag.STATUS_BITS["REJECTED"]
    with pytest.raises(ValueError, match="on_invalid"):
        g.step(0.1, 1.0, on_invalid="ignore")  # type: ignore[arg-type]


def test_metrics_need_an_increasing_finite_time_axis(short: Dict[str, np.ndarray]) -> None:
    t, th, kn = short["t_s"].copy(), short["thigh_deg"], short["knee_deg"]
    t[20] = t[19]
    for f in (lambda: rorag.metrics.cycle_events(t, th), lambda: rorag.metrics.cycle_metrics(t, th, th),
              lambda: rorag.metrics.knee_metrics(t, kn, kn)):
        with pytest.raises(rorag.InputError, match="increase") as e:
            f()
        assert e.value.index == 20
    t[20] = np.nan
    with pytest.raises(rorag.InputError, match="not finite"):
        rorag.metrics.cycle_events(t, th)
    with pytest.raises(ValueError, match="max_lag_s"):
        rorag.metrics.knee_metrics(short["t_s"], kn, kn, max_lag_s=np.inf)


def test_calibration_errors(short: Dict[str, np.ndarray], walk: Dict[str, np.ndarray]) -> None:
    with pytest.raises(rorag.CalibrationError, match="strides"):
        rorag.calibrate(short["t_s"], short["thigh_deg"], short["knee_deg"])
    with pytest.raises(rorag.CalibrationError):
        rorag.calibrate(walk["t_s"], np.zeros_like(walk["thigh_deg"]))
    t = walk["t_s"].copy()
    t[1234] = t[1233]
    with pytest.raises(rorag.InputError) as e:
        rorag.calibrate(t, walk["thigh_deg"], walk["knee_deg"])
    assert e.value.index == 1234
    with pytest.raises(TypeError):
        rorag.calibrate(walk["t_s"], walk["thigh_deg"], knee_from=(walk["t_s"],))  # type: ignore[arg-type]


def test_read_walk_errors(tmp_path: Any) -> None:
    p = tmp_path / "w.csv"
    p.write_text("t_s,knee_deg\n0,1\n")
    with pytest.raises(rorag.InputError, match=":1: missing column `thigh_deg`"):
        rorag.read_walk(p)
    p.write_text("t_s,thigh_deg\n0,1\n0.1,abc\n")
    with pytest.raises(rorag.InputError, match=":3: column `thigh_deg`: `abc` is not a number"):
        rorag.read_walk(p)
    for text in ("", "t_s,thigh_deg,knee_deg\n"):  # no data rows: refused, as by `rorag replay`
        p.write_text(text)
        with pytest.raises(rorag.InputError, match="no data rows"):
            rorag.read_walk(p)
    p.write_text("t_s,thigh_deg,knee_deg\n0,1,\n0.1,2,3\n")
    w = rorag.read_walk(p)
    assert np.isnan(w["knee_deg"][0]) and w["knee_deg"][1] == 3.0
    with pytest.raises(FileNotFoundError):
        rorag.read_walk(tmp_path / "nope.csv")


def test_read_walk_ragged_row_is_an_error_with_file_and_line(tmp_path: Any) -> None:
    p = tmp_path / "w.csv"
    p.write_text("t_s,thigh_deg,knee_deg\n0,1,2\n0.005,1.5\n")
    with pytest.raises(rorag.InputError) as e:
        rorag.read_walk(p)
    assert str(e.value) == f"{p}:3: 2 cells, the header has 3"
    p.write_text("t_s,thigh_deg\n0,1\n0.005,1.5,7\n")
    with pytest.raises(rorag.InputError, match=":3: 3 cells"):
        rorag.read_walk(p)


def test_read_walk_empty_required_cell_is_an_error(tmp_path: Any) -> None:
    p = tmp_path / "w.csv"
    p.write_text("t_s,thigh_deg,knee_deg\n0,1,2\n0.005,,3\n")
    with pytest.raises(rorag.InputError, match=":3: column `thigh_deg` is empty"):
        rorag.read_walk(p)


def test_read_walk_ignores_other_columns(tmp_path: Any) -> None:
    p = tmp_path / "w.csv"
    p.write_text("side,thigh_deg,t_s\nR,1.5,0\nR,2.5,0.01\n")
    w = rorag.read_walk(p)
    assert set(w) == {"t_s", "thigh_deg"}
    assert list(w["thigh_deg"]) == [1.5, 2.5]


def test_read_events(tmp_path: Any) -> None:
    p = tmp_path / "e.csv"
    p.write_text("t_s,event\n0.1,heel_strike\n0.7,toe_off\n1.2,heel_strike\n")
    e = rorag.read_events(p)
    assert list(e["heel_strike"]) == [0.1, 1.2] and list(e["toe_off"]) == [0.7]
    p.write_text("t_s,event\n0.1,heel_strike\n0.2,foot_flat\n")
    with pytest.raises(rorag.InputError, match=":3: column `event`"):
        rorag.read_events(p)


def test_arbitrary_bit_patterns_never_crash(walk_config: rorag.Config) -> None:
    rng = np.random.default_rng(7)
    for trial in range(20):
        n = int(rng.integers(1, 400))
        t, th, kn = (rng.integers(0, 2**64, n, dtype=np.uint64).view(np.float64) for _ in range(3))
        if trial % 2:
            t = np.sort(np.abs(np.nan_to_num(t, nan=0.0, posinf=1e300)))
        g = rorag.Generator(walk_config)
        out = g.process(t, th, kn, on_invalid="flag")
        assert len(out["status"]) == n
        assert np.all(np.isfinite(out["damper_current_a"]))
        try:
            g.process(t, th, kn)
        except rorag.InputError:
            pass
        # (max_lag_s=0: a finite, increasing but sub-nanosecond time axis
        # would make the core's lag search enormous; see the README.)
        for f in (lambda: rorag.metrics.cycle_metrics(t, th, kn),
                  lambda: rorag.metrics.knee_metrics(t, th, kn, max_lag_s=0.0),
                  lambda: rorag.metrics.cycle_events(t, th)):
            try:
                f()
            except rorag.InputError:
                pass
        try:
            rorag.calibrate(t, th, kn)
        except (rorag.CalibrationError, rorag.InputError):
            pass
