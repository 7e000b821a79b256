//! Offline analysis: calibration (MODEL.md §1) and the evaluation metrics
//! of MODEL.md §8. Both only call [`rorag_analysis::calibrate`] and
//! [`rorag_analysis::metrics`], the implementations the CLI uses.

use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rorag_analysis::calibrate::{
    self as core_calibrate, CalibrationError as CoreCalibrationError, KneeSource, Walk,
};
use rorag_analysis::metrics::{self as core_metrics, CycleMetrics, ErrorStats};
use rorag_analysis::scenario::StandingInterval;
use rorag_analysis::signal::median;
use rorag_analysis::warp::{SpeedProfile, warp as core_warp};
use rorag_core::gait_state::STANDING_SWAY_BAND_DEG;

use crate::config::Config;
use crate::errors::{CalibrationError, input_error};

/// A contiguous float64 view, or an `InputError` naming the argument.
fn slice<'a>(py: Python<'_>, name: &str, a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| input_error(py, format!("{name} must be a C-contiguous array"), None))
}

/// Checks that every column has the length of the first.
fn same_length(py: Python<'_>, columns: &[(&str, usize)]) -> PyResult<()> {
    let Some(&(first, n)) = columns.first() else {
        return Ok(());
    };
    for &(name, len) in &columns[1..] {
        if len != n {
            return Err(input_error(
                py,
                format!("arrays differ in length: {first} has {n}, {name} has {len}"),
                None,
            ));
        }
    }
    Ok(())
}

/// Metrics need a time axis: finite and strictly increasing (`InputError`
/// naming the first bad row otherwise).
fn time_axis(py: Python<'_>, t: &[f64]) -> PyResult<()> {
    if let Some(i) = t.iter().position(|x| !x.is_finite()) {
        return Err(input_error(
            py,
            format!("t[{i}] = {} is not finite", t[i]),
            Some(i),
        ));
    }
    if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
        let msg = format!(
            "t must increase strictly: t[{}] = {} after {}",
            i + 1,
            t[i + 1],
            t[i]
        );
        return Err(input_error(py, msg, Some(i + 1)));
    }
    Ok(())
}

/// Columns of a metric over time: contiguous float64 slices of equal length,
/// the first (`t`) finite and strictly increasing (`InputError` otherwise).
fn timed<'a, const N: usize>(
    py: Python<'_>,
    columns: [(&str, &'a PyReadonlyArray1<'_, f64>); N],
) -> PyResult<[&'a [f64]; N]> {
    let mut out: [&'a [f64]; N] = [&[]; N];
    let mut lengths = Vec::with_capacity(N);
    for (i, (name, a)) in columns.into_iter().enumerate() {
        out[i] = slice(py, name, a)?;
        lengths.push((name, out[i].len()));
    }
    same_length(py, &lengths)?;
    if let Some(t) = out.first() {
        time_axis(py, t)?;
    }
    Ok(out)
}

fn calibration_error(py: Python<'_>, e: &CoreCalibrationError, which: &str) -> PyErr {
    match e {
        CoreCalibrationError::LengthMismatch { .. } => {
            input_error(py, format!("{which}: {e}"), None)
        }
        CoreCalibrationError::TimeNotIncreasing { row } => {
            input_error(py, format!("{which}: {e}"), Some(*row))
        }
        _ => CalibrationError::new_err(format!("{which}: {e}")),
    }
}

/// Calibrates a walk: `(config, info)`. `info` holds `strides`
/// (onset/cycle/stance arrays, seconds), `dropped_strides` and `knee_source`
/// (`"walk"`, `"other-walk"`, `"population"`).
#[pyfunction]
#[pyo3(signature = (t, thigh, knee = None, knee_from = None, heel_strikes_s = None))]
#[allow(clippy::type_complexity)]
pub fn calibrate<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    thigh: PyReadonlyArray1<'py, f64>,
    knee: Option<PyReadonlyArray1<'py, f64>>,
    knee_from: Option<(
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
    )>,
    heel_strikes_s: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<(Config, Bound<'py, PyDict>)> {
    let t = slice(py, "t", &t)?;
    let thigh = slice(py, "thigh", &thigh)?;
    let knee = knee.as_ref().map(|k| slice(py, "knee", k)).transpose()?;
    let mut lengths = vec![("t", t.len()), ("thigh", thigh.len())];
    if let Some(k) = knee {
        lengths.push(("knee", k.len()));
    }
    same_length(py, &lengths)?;
    let walk = Walk {
        t_s: t,
        thigh_deg: thigh,
        knee_deg: knee,
    };
    let other = match &knee_from {
        Some((ot, oth, ok)) => {
            let (ot, oth, ok) = (
                slice(py, "knee_from t", ot)?,
                slice(py, "knee_from thigh", oth)?,
                slice(py, "knee_from knee", ok)?,
            );
            same_length(
                py,
                &[
                    ("knee_from t", ot.len()),
                    ("knee_from thigh", oth.len()),
                    ("knee_from knee", ok.len()),
                ],
            )?;
            Some(Walk {
                t_s: ot,
                thigh_deg: oth,
                knee_deg: Some(ok),
            })
        }
        None => None,
    };
    let result = py.detach(|| core_calibrate::calibrate(&walk, other.as_ref()));
    let cal = result.map_err(|e| calibration_error(py, &e, "calibration"))?;
    let info = PyDict::new(py);
    let strides = PyDict::new(py);
    strides.set_item(
        "onset_s",
        cal.strides
            .iter()
            .map(|s| s.onset_s)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    strides.set_item(
        "cycle_s",
        cal.strides
            .iter()
            .map(|s| s.cycle_s)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    strides.set_item(
        "stance_s",
        cal.strides
            .iter()
            .map(|s| s.stance_s)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    info.set_item("strides", strides)?;
    info.set_item("dropped_strides", cal.dropped_strides)?;
    let source = match cal.knee_source {
        KneeSource::Walk => "walk",
        KneeSource::OtherWalk => "other-walk",
        KneeSource::Population => "population",
    };
    info.set_item("knee_source", source)?;
    info.set_item("strides_used", cal.strides_used())?;
    info.set_item("start_stop_strides", cal.start_stop_strides)?;
    info.set_item("standing_s", cal.standing_s)?;
    let mut core_cfg = cal.config();
    // The gait phase's heel-strike offset, as `rorag calibrate` does it.
    let mut heel_phase = None;
    if let Some(h) = &heel_strikes_s {
        let strikes = slice(py, "heel_strikes_s", h)?;
        heel_phase = core_calibrate::heel_strike_phase(&walk, &core_cfg, strikes);
        if let Some(p) = heel_phase {
            core_cfg.sync.heel_strike_phase = p;
        }
    }
    info.set_item("heel_strike_phase", heel_phase)?;
    let config = Config::from_core(&core_cfg);
    Ok((config, info))
}

fn stats_dict<'py>(py: Python<'py>, s: &ErrorStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("count", s.count)?;
    d.set_item("rmse", s.rmse)?;
    d.set_item("max_abs", s.max_abs)?;
    d.set_item("cumulative", s.cumulative)?;
    Ok(d)
}

fn cycle_dict<'py>(py: Python<'py>, m: CycleMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("reference", stats_dict(py, &m.reference)?)?;
    d.set_item("baseline", stats_dict(py, &m.baseline)?)?;
    d.set_item("wearer_cycles", m.wearer_cycles)?;
    d.set_item("lost_cycles", m.lost_cycles)?;
    d.set_item("errors_s", m.errors_s.into_pyarray(py))?;
    d.set_item("cycle_start_s", m.cycle_start_s.into_pyarray(py))?;
    Ok(d)
}

// The Python signatures below spell the MODEL.md §8 warm-up as the literal 3 (a
// constant expression would show as `...` in the text signature).
const _: () = assert!(core_metrics::WARMUP_CYCLES == 3);

/// Robust cycle events of a thigh-like signal (MODEL.md §8), seconds.
#[pyfunction]
pub fn cycle_events<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    x: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let [t, x] = timed(py, [("t", &t), ("x", &x)])?;
    Ok(py
        .detach(|| core_metrics::cycle_events(t, x))
        .into_pyarray(py))
}

/// Cycle-time metrics of `reference` against `wearer` (MODEL.md §8).
#[pyfunction]
#[pyo3(signature = (t, wearer, reference, from_s = 0.0, warmup = 3))]
pub fn cycle_metrics<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    wearer: PyReadonlyArray1<'py, f64>,
    reference: PyReadonlyArray1<'py, f64>,
    from_s: f64,
    warmup: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let [t, w, r] = timed(
        py,
        [("t", &t), ("wearer", &wearer), ("reference", &reference)],
    )?;
    let m = py.detach(|| core_metrics::cycle_metrics(t, w, r, from_s, warmup));
    cycle_dict(py, m)
}

/// Cycle-time metrics from already detected events (seconds, increasing).
#[pyfunction]
#[pyo3(signature = (wearer_events, reference_events, warmup = 3))]
pub fn cycle_metrics_from_events<'py>(
    py: Python<'py>,
    wearer_events: PyReadonlyArray1<'py, f64>,
    reference_events: PyReadonlyArray1<'py, f64>,
    warmup: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let w = slice(py, "wearer_events", &wearer_events)?;
    let r = slice(py, "reference_events", &reference_events)?;
    let m = core_metrics::cycle_metrics_from_events(w, r, warmup);
    cycle_dict(py, m)
}

/// Knee-shape errors (MODEL.md §8) or None when fewer than 10 pairs.
#[pyfunction]
#[pyo3(signature = (t, knee, reference, from_s = 0.0, max_lag_s = 0.3))]
pub fn knee_metrics<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    knee: PyReadonlyArray1<'py, f64>,
    reference: PyReadonlyArray1<'py, f64>,
    from_s: f64,
    max_lag_s: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let [t, k, r] = timed(py, [("t", &t), ("knee", &knee), ("reference", &reference)])?;
    if !(max_lag_s.is_finite() && max_lag_s >= 0.0) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "max_lag_s must be finite and >= 0, got {max_lag_s}"
        )));
    }
    let Some(m) = py.detach(|| core_metrics::knee_metrics(t, k, r, from_s, max_lag_s)) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("rmse_deg", m.rmse_deg)?;
    d.set_item("max_abs_deg", m.max_abs_deg)?;
    d.set_item("max_relative_pct", m.max_relative_pct)?;
    d.set_item("lag_s", m.lag_s)?;
    d.set_item("samples", m.samples)?;
    d.set_item("lag_at_limit", m.lag_at_limit)?;
    Ok(Some(d))
}

/// Time-warps a walk (`rorag_analysis::warp`): resampled at `rate_hz` (None:
/// the walk's own rate, 1 / median sample interval, as `rorag evaluate` does)
/// with the playback-rate `profile` (`"constant:1.1"`,
/// `"ramp:1.0:1.25:20:40"`, `"step:1.0:0.8:30"`). Returns `t_s`,
/// `thigh_deg`, `knee_deg` (NaN when `knee` is None) and `source_t_s` arrays.
#[pyfunction]
#[pyo3(signature = (t, thigh, knee, profile, rate_hz))]
pub fn warp<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    thigh: PyReadonlyArray1<'py, f64>,
    knee: Option<PyReadonlyArray1<'py, f64>>,
    profile: &str,
    rate_hz: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (t, thigh) = (slice(py, "t", &t)?, slice(py, "thigh", &thigh)?);
    let knee = knee.as_ref().map(|k| slice(py, "knee", k)).transpose()?;
    let mut lengths = vec![("t", t.len()), ("thigh", thigh.len())];
    if let Some(k) = knee {
        lengths.push(("knee", k.len()));
    }
    same_length(py, &lengths)?;
    time_axis(py, t)?;
    let profile: SpeedProfile =
        profile
            .parse()
            .map_err(|e: rorag_analysis::warp::ProfileParseError| {
                pyo3::exceptions::PyValueError::new_err(format!("{e}, got {profile:?}"))
            })?;
    let rate_hz = match rate_hz {
        Some(r) => r,
        None => {
            let dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            rorag_analysis::signal::median(&dts).map_or(f64::NAN, |dt| 1.0 / dt)
        }
    };
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "rate_hz must be > 0, got {rate_hz}"
        )));
    }
    let w = py.detach(|| core_warp(t, thigh, knee.unwrap_or(&[]), &profile, rate_hz));
    let d = PyDict::new(py);
    d.set_item("t_s", w.t_s.into_pyarray(py))?;
    d.set_item("thigh_deg", w.thigh_deg.into_pyarray(py))?;
    d.set_item("knee_deg", w.knee_deg.into_pyarray(py))?;
    d.set_item("source_t_s", w.source_t_s.into_pyarray(py))?;
    Ok(d)
}

/// Gait-phase errors against heel strikes (MODEL.md §8) or None.
#[pyfunction]
#[pyo3(signature = (t, phase, heel_strikes_s, from_s = 0.0))]
pub fn gait_phase_metrics<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    phase: PyReadonlyArray1<'py, f64>,
    heel_strikes_s: PyReadonlyArray1<'py, f64>,
    from_s: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let [t, p] = timed(py, [("t", &t), ("phase", &phase)])?;
    let h = slice(py, "heel_strikes_s", &heel_strikes_s)?;
    let Some(m) = py.detach(|| core_metrics::gait_phase_metrics(t, p, h, from_s)) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("rms_pct", m.rms_pct)?;
    d.set_item("max_abs_pct", m.max_abs_pct)?;
    d.set_item("offset_cycles", m.offset_cycles)?;
    d.set_item("strides", m.strides)?;
    d.set_item("skipped_strides", m.skipped_strides)?;
    d.set_item("samples", m.samples)?;
    Ok(Some(d))
}

/// Seconds from `restart_s` to the first locked stride (MODEL.md §8), or
/// None when no stride locks.
#[pyfunction]
pub fn time_to_lock_s<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    wearer: PyReadonlyArray1<'py, f64>,
    reference: PyReadonlyArray1<'py, f64>,
    restart_s: f64,
) -> PyResult<Option<f64>> {
    let [t, w, r] = timed(
        py,
        [("t", &t), ("wearer", &wearer), ("reference", &reference)],
    )?;
    Ok(py.detach(|| core_metrics::time_to_lock_s(t, w, r, restart_s)))
}

/// The standing periods of a run, from the core's own gait state (one
/// entry per output row, [`rorag_core::GaitState::code`]: 0 standing): each
/// maximal run of standing rows is one interval. It starts at the run's
/// first row (the detector's "stopped", which comes at most the still time
/// `D` after the last stepping motion, docs/MODEL.md §8: the standing
/// figures are scored from 1 s after it, so the stop itself is not scored).
/// It ends at the first motion: the detector recognises a step only once
/// the thigh has moved `E` from the stand, up to a fraction of a stride
/// after the step began, so the end is moved back to just after the last
/// row of the run whose thigh was still within the sway band `B`
/// ([`STANDING_SWAY_BAND_DEG`]) of the stand's posture (its median thigh):
/// where the step left the stand. A run that ends standing ends at the
/// last row.
fn standing_intervals(t: &[f64], thigh: &[f64], gait_state: &[u8]) -> Vec<StandingInterval> {
    let standing = rorag_core::GaitState::Standing.code();
    let n = t.len().min(thigh.len()).min(gait_state.len());
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if gait_state[i] != standing {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && gait_state[i] == standing {
            i += 1;
        }
        let next_motion_s = if i < n {
            let posture = median(&thigh[start..i]).unwrap_or(thigh[start]);
            let last_still = (start..i)
                .rev()
                .find(|&k| (thigh[k] - posture).abs() <= STANDING_SWAY_BAND_DEG);
            match last_still {
                Some(k) => t[k + 1],
                None => t[i],
            }
        } else {
            t[n - 1]
        };
        out.push(StandingInterval {
            last_motion_s: t[start],
            next_motion_s,
        });
    }
    out
}

/// The real-life figures of one run (MODEL.md §8, "Real-life scenarios"),
/// as `rorag evaluate`'s scenarios and `rorag demo` compute them, with the
/// standing periods taken from the run's `gait_state` column (the core's
/// detector, the end moved back to the step's start: [`standing_intervals`])
/// instead of a scenario's ground truth: `stand_start_s` /
/// `stand_end_s` arrays (the intervals), `standing`
/// ([`core_metrics::standing_metrics`], None without a stand),
/// `time_to_lock_s` from the first motion after the first stand
/// ([`core_metrics::time_to_lock_s`], None without a stand or a lock),
/// `restart_s` (that first motion, None without a stand) and `walking` (the
/// cycle metrics of the walking periods,
/// [`core_metrics::walking_cycle_metrics`], from `from_s` on).
#[pyfunction]
#[pyo3(signature = (t, thigh, knee, thigh_ref, knee_ref, current, gait_state, i_safe_a, from_s = 0.0))]
#[allow(clippy::too_many_arguments)]
pub fn real_life_metrics<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    thigh: PyReadonlyArray1<'py, f64>,
    knee: Option<PyReadonlyArray1<'py, f64>>,
    thigh_ref: PyReadonlyArray1<'py, f64>,
    knee_ref: PyReadonlyArray1<'py, f64>,
    current: PyReadonlyArray1<'py, f64>,
    gait_state: PyReadonlyArray1<'py, u8>,
    i_safe_a: f64,
    from_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let [t, thigh, thigh_ref, knee_ref, current] = timed(
        py,
        [
            ("t", &t),
            ("thigh", &thigh),
            ("thigh_ref", &thigh_ref),
            ("knee_ref", &knee_ref),
            ("current", &current),
        ],
    )?;
    let knee = knee.as_ref().map(|k| slice(py, "knee", k)).transpose()?;
    let gait_state = gait_state
        .as_slice()
        .map_err(|_| input_error(py, "gait_state must be a C-contiguous array".into(), None))?;
    let mut lengths = vec![("t", t.len()), ("gait_state", gait_state.len())];
    if let Some(k) = knee {
        lengths.push(("knee", k.len()));
    }
    same_length(py, &lengths)?;
    let (intervals, standing, lock, walking) = py.detach(|| {
        let intervals = standing_intervals(t, thigh, gait_state);
        let standing = (!intervals.is_empty()).then(|| {
            core_metrics::standing_metrics(
                t,
                knee.unwrap_or(&[]),
                knee_ref,
                thigh_ref,
                current,
                &intervals,
                i_safe_a,
            )
        });
        let lock = intervals
            .first()
            .and_then(|iv| core_metrics::time_to_lock_s(t, thigh, thigh_ref, iv.next_motion_s));
        let walking = core_metrics::walking_cycle_metrics(t, thigh, thigh_ref, &intervals, from_s);
        (intervals, standing, lock, walking)
    });
    let d = PyDict::new(py);
    let starts: Vec<f64> = intervals.iter().map(|iv| iv.last_motion_s).collect();
    let ends: Vec<f64> = intervals.iter().map(|iv| iv.next_motion_s).collect();
    d.set_item("restart_s", intervals.first().map(|iv| iv.next_motion_s))?;
    d.set_item("stand_start_s", starts.into_pyarray(py))?;
    d.set_item("stand_end_s", ends.into_pyarray(py))?;
    match standing {
        Some(m) => {
            let s = PyDict::new(py);
            s.set_item("periods", m.periods)?;
            s.set_item("samples", m.samples)?;
            s.set_item("max_knee_deviation_deg", m.max_knee_deviation_deg)?;
            s.set_item("max_thigh_ref_range_deg", m.max_thigh_ref_range_deg)?;
            s.set_item("share_at_safe_current", m.share_at_safe_current)?;
            d.set_item("standing", s)?;
        }
        None => d.set_item("standing", py.None())?,
    }
    d.set_item("time_to_lock_s", lock)?;
    d.set_item("walking", cycle_dict(py, walking)?)?;
    Ok(d)
}
