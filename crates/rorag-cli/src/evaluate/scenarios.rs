//! The real-life scenarios of `rorag evaluate` (MODEL.md §8):
//! on every walk, stop-and-go, start from standing, the cadence sweep
//! 1 -> 0.6 -> 1.5 and thigh swing/offset drift, built with the core's
//! [`rorag_analysis::scenario`] builders (ground-truth standing intervals
//! included) and scored with the core's [`rorag_analysis::metrics`].
//!
//! Calibration: the plain walk's first [`CALIBRATION_S`] (as the speed
//! variants), plus the heel-strike phase from the walk's heel strikes in
//! that window when it has an events file (what `rorag calibrate --events`
//! does). Scoring, per scenario and mode:
//! - walking: lost cycles and cycle RMSE / previous-cycle baseline of the
//!   walking periods from their 3rd stride ([`walking_cycle_metrics`]); knee
//!   RMSE with its lag removed and gait-phase RMS against the heel strikes
//!   (mapped to the scenario's time), both with every standing interval and
//!   the two strides after it masked (MODEL.md §8: a walking period counts from
//!   its 3rd stride);
//! - standing: [`standing_metrics`] (from 1 s after the last motion) and the
//!   time from the first motion to lock ([`time_to_lock_s`]);
//! - damper: current reversals per stride over the whole scenario.
//!
//! Scored from the end of the calibration window, except start-standing
//! (from 0: its walking period starts after the stand, and its first 15 s
//! of walking are the calibration walk time-shifted).

use std::path::Path;

use rorag_analysis::calibrate::{calibrate, heel_strike_phase};
use rorag_analysis::metrics::{
    CycleMetrics, GaitPhaseMetrics, KneeMetrics, StandingMetrics, current_reversals_per_stride,
    gait_phase_metrics, knee_metrics, standing_metrics, time_to_lock_s, walking_cycle_metrics,
};
use rorag_analysis::scenario::{self, Scenario, StandingInterval, Sway};
use rorag_core::{Generator, SyncMode};
use rorag_formats::walk::Walk;

use super::{CALIBRATION_S, MAX_LAG_S};
use crate::offline::OfflineError;

/// Stop-and-go: the stand starts at the first mid-stance at or after this
/// time, seconds: after the calibration window plus the MODEL.md §8 warm-up
/// (a few strides of at most ~1.5 s), so that the stop interrupts settled
/// walking.
pub const STOP_AT_S: f64 = 20.0;
/// Stop-and-go: length of the stand, seconds (the scenario's definition:
/// 6 s of standing inserted into a walk).
pub const STOP_FOR_S: f64 = 6.0;
/// Start from standing: length of the initial stand, seconds, as in the
/// powered-prosthesis recording the scenario is modelled on, which starts
/// with 10 s of quiet standing.
pub const START_STANDING_S: f64 = 10.0;
/// Swing drift: the thigh's swing goes through `1 +- this` (the scenario's
/// definition: +-40 %).
pub const DRIFT_SWING_FRACTION: f64 = 0.4;
/// Offset drift: the thigh's offset goes through `-+ this`, degrees (the
/// scenario's definition: +-10 deg).
pub const DRIFT_OFFSET_DEG: f64 = 10.0;
/// Reversals of the damper current count once it moves back by this share
/// of `i_max - i_min` (the hysteresis of the chatter figure; 5 % is well
/// above the slew-limited step yet far below a real stance/swing change).
pub const REVERSAL_SWING_SHARE: f64 = 0.05;

/// Names of the scenarios, in report order.
pub const SCENARIOS: [&str; 4] = [
    "stop-and-go",
    "start-standing",
    "cadence-1-0.6-1.5",
    "swing-offset-drift",
];

/// A built scenario and, per sample, the source walk's time (NaN while
/// standing): what maps the walk's heel strikes onto the scenario.
#[derive(Clone, Debug)]
pub struct BuiltScenario {
    /// The scenario (name, signals, ground-truth standing).
    pub scenario: Scenario,
    /// Source time per sample, seconds (NaN in the inserted stands).
    pub source_t_s: Vec<f64>,
    /// Whether the cadence changes (the 0.5x ratio target) or not (0.7x).
    pub speed_changing: bool,
    /// Score from this time, seconds.
    pub from_s: f64,
}

/// Builds the four scenarios of [`SCENARIOS`] from a walk (thigh; knee
/// optional). A scenario the walk cannot make (no mid-stance after
/// [`STOP_AT_S`]) is left out. The source times are the same builder run on
/// the walk's own time as its "knee" column (builders copy or linearly
/// interpolate that column), with the stands set to NaN.
pub fn build(walk: &Walk) -> Vec<BuiltScenario> {
    let (t, thigh) = (&walk.t_s, &walk.thigh_deg);
    let knee: &[f64] = walk.knee_deg.as_deref().unwrap_or(&[]);
    let sway = Sway::default();
    let make = |k: &[f64]| -> Vec<Option<Scenario>> {
        vec![
            scenario::stop_and_go(t, thigh, k, STOP_AT_S, STOP_FOR_S, &sway),
            scenario::start_from_standing(t, thigh, k, START_STANDING_S, &sway),
            Some(scenario::cadence_sweep(t, thigh, k)),
            Some(scenario::swing_offset_drift(
                t,
                thigh,
                k,
                CALIBRATION_S,
                DRIFT_SWING_FRACTION,
                DRIFT_OFFSET_DEG,
            )),
        ]
    };
    let t0 = t.first().copied().unwrap_or(0.0);
    let source_t: Vec<f64> = t.iter().map(|x| x - t0).collect();
    let mut out = Vec::new();
    for (sc, src) in make(knee).into_iter().zip(make(&source_t)) {
        let (Some(mut sc), Some(src)) = (sc, src) else {
            continue;
        };
        if knee.is_empty() {
            // The builders fill NaN without a knee.
            sc.knee_deg = vec![f64::NAN; sc.t_s.len()];
        }
        let mut source_t_s = src.knee_deg;
        for (s, &ts) in source_t_s.iter_mut().zip(&sc.t_s) {
            if sc
                .standing
                .iter()
                .any(|iv| ts > iv.last_motion_s && ts <= iv.next_motion_s)
            {
                *s = f64::NAN;
            }
            *s += t0;
        }
        let speed_changing = sc.name.starts_with("cadence");
        let from_s = if sc.name == "start-standing" {
            0.0
        } else {
            CALIBRATION_S
        };
        out.push(BuiltScenario {
            scenario: sc,
            source_t_s,
            speed_changing,
            from_s,
        });
    }
    out
}

/// Maps source-time events onto a scenario's time: each event inside a
/// pair of consecutive samples with finite, increasing source times is
/// interpolated there; events in an inserted stand or outside the
/// scenario are dropped. Both inputs increasing.
pub fn map_events(t_s: &[f64], source_t_s: &[f64], events_s: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut j = 0;
    let n = t_s.len().min(source_t_s.len());
    for k in 0..n.saturating_sub(1) {
        let (s0, s1) = (source_t_s[k], source_t_s[k + 1]);
        if !(s0.is_finite() && s1.is_finite() && s1 > s0) {
            continue;
        }
        while j < events_s.len() && events_s[j] < s0 {
            j += 1;
        }
        while j < events_s.len() && events_s[j] < s1 {
            let f = (events_s[j] - s0) / (s1 - s0);
            out.push(t_s[k] + f * (t_s[k + 1] - t_s[k]));
            j += 1;
        }
    }
    out
}

/// One mode on one scenario.
#[derive(Clone, Debug)]
pub struct ScenarioModeResult {
    /// The mode.
    pub mode: SyncMode,
    /// Cycle metrics of the walking periods.
    pub cycles: CycleMetrics,
    /// Knee metrics while walking (None without a knee).
    pub knee: Option<KneeMetrics>,
    /// Gait phase against heel strikes while walking (None without events).
    pub gait_phase: Option<GaitPhaseMetrics>,
    /// Standing figures (None for scenarios without a stand).
    pub standing: Option<StandingMetrics>,
    /// First motion after the first stand -> lock, seconds (None: no stand,
    /// or never locked).
    pub time_to_lock_s: Option<f64>,
    /// Damper-current reversals per stride.
    pub reversals_per_stride: f64,
    /// Thigh reference per sample, degrees (for traces).
    pub thigh_ref_deg: Vec<f64>,
    /// Knee reference per sample, degrees (for traces).
    pub knee_ref_deg: Vec<f64>,
}

/// Every mode on one scenario of one walk.
#[derive(Clone, Debug)]
pub struct ScenarioResult {
    /// Walk file stem.
    pub walk: String,
    /// Scenario name ([`SCENARIOS`]).
    pub scenario: String,
    /// Whether the cadence changes.
    pub speed_changing: bool,
    /// The scenario's ground-truth stands.
    pub standing: Vec<StandingInterval>,
    /// Per mode.
    pub modes: Vec<ScenarioModeResult>,
}

/// Calibrates on the walk's first [`CALIBRATION_S`] (and the heel-strike
/// phase from `heel_strikes_s` there), then scores `modes` on every
/// scenario of [`build`]; `progress` is told each scenario. With
/// `traces_dir`, the default mode's run of each scenario is written there
/// as `<stem>_<scenario>.csv` (the columns of [`super::write_trace`]).
pub fn evaluate_scenarios(
    stem: &str,
    walk: &Walk,
    heel_strikes_s: &[f64],
    modes: &[SyncMode],
    traces_dir: Option<&Path>,
    mut progress: impl FnMut(&str),
) -> Result<Vec<ScenarioResult>, OfflineError> {
    let base = calibrate_start(stem, walk, heel_strikes_s)?;
    let mut out = Vec::new();
    for b in build(walk) {
        let sc = &b.scenario;
        progress(&format!("{stem} / {}", sc.name));
        let hs = map_events(&sc.t_s, &b.source_t_s, heel_strikes_s);
        let mut result = ScenarioResult {
            walk: stem.to_string(),
            scenario: sc.name.clone(),
            speed_changing: b.speed_changing,
            standing: sc.standing.clone(),
            modes: Vec::new(),
        };
        for &mode in modes {
            if let Some(m) = score_mode(&b, &base, mode, &hs) {
                result.modes.push(m);
            }
        }
        if let (Some(dir), Some(m)) = (
            traces_dir,
            result.modes.iter().find(|m| m.mode == SyncMode::default()),
        ) {
            write_scenario_trace(&dir.join(format!("{stem}_{}.csv", sc.name)), sc, m)?;
        }
        out.push(result);
    }
    Ok(out)
}

/// The configuration every scenario of a walk runs with: calibrated on the
/// plain walk's first [`CALIBRATION_S`], with the heel-strike phase from
/// the heel strikes in that window when there are any (what `rorag
/// calibrate --events` does).
fn calibrate_start(
    stem: &str,
    walk: &Walk,
    heel_strikes_s: &[f64],
) -> Result<rorag_core::Config, OfflineError> {
    let window = walk.window(0.0, CALIBRATION_S);
    let core = window.as_core();
    let cal = calibrate(&core, None).map_err(|source| OfflineError::Calibration {
        path: stem.to_string(),
        source,
    })?;
    let mut base = cal.config();
    let hs_cal: Vec<f64> = heel_strikes_s
        .iter()
        .copied()
        .filter(|&h| h < CALIBRATION_S)
        .collect();
    if let Some(p) = heel_strike_phase(&core, &base, &hs_cal) {
        base.sync.heel_strike_phase = p;
    }
    Ok(base)
}

/// Runs `mode` (on `base`) over one scenario and scores it; `hs` are the
/// heel strikes in the scenario's time. None when the configuration does
/// not make a generator.
fn score_mode(
    b: &BuiltScenario,
    base: &rorag_core::Config,
    mode: SyncMode,
    hs: &[f64],
) -> Option<ScenarioModeResult> {
    let sc = &b.scenario;
    let stride_s = base.gait.cycle_time_s;
    let mut cfg = base.clone();
    cfg.sync.mode = mode;
    let mut g = Generator::new(&cfg).ok()?;
    let o =
        rorag_analysis::replay::process_rows(&mut g, &sc.t_s, &sc.thigh_deg, Some(&sc.knee_deg));
    let col = |f: fn(&rorag_core::Output) -> f64| o.iter().map(f).collect::<Vec<f64>>();
    let thigh_ref = col(|o| o.thigh_ref_deg);
    let knee_ref = col(|o| o.knee_ref_deg);
    let current = col(|o| o.damper_current_a);
    // Walking only: each stand and the two strides after it masked.
    let walking = |t: f64| {
        !sc.standing
            .iter()
            .any(|iv| t >= iv.last_motion_s && t < iv.next_motion_s + 2.0 * stride_s)
    };
    let mask = |x: &[f64]| -> Vec<f64> {
        x.iter()
            .zip(&sc.t_s)
            .map(|(&v, &t)| if walking(t) { v } else { f64::NAN })
            .collect()
    };
    let cycles = walking_cycle_metrics(&sc.t_s, &sc.thigh_deg, &thigh_ref, &sc.standing, b.from_s);
    let knee = if sc.knee_deg.iter().any(|k| k.is_finite()) {
        knee_metrics(&sc.t_s, &mask(&sc.knee_deg), &knee_ref, b.from_s, MAX_LAG_S)
    } else {
        None
    };
    let gait_phase = if hs.len() >= 2 {
        gait_phase_metrics(&sc.t_s, &mask(&col(|o| o.gait_phase)), hs, b.from_s)
    } else {
        None
    };
    let (standing, time_to_lock_s) = standing_figures(sc, &knee_ref, &thigh_ref, &current, &cfg);
    let swing_a = REVERSAL_SWING_SHARE * (cfg.damper.i_max_a - cfg.damper.i_min_a);
    Some(ScenarioModeResult {
        mode,
        cycles,
        knee,
        gait_phase,
        standing,
        time_to_lock_s,
        reversals_per_stride: current_reversals_per_stride(&sc.t_s, &current, swing_a, stride_s),
        thigh_ref_deg: thigh_ref,
        knee_ref_deg: knee_ref,
    })
}

/// The standing figures of one run and the time from the first motion
/// after the first stand to lock; both None for a scenario without a stand.
fn standing_figures(
    sc: &Scenario,
    knee_ref: &[f64],
    thigh_ref: &[f64],
    current: &[f64],
    cfg: &rorag_core::Config,
) -> (Option<StandingMetrics>, Option<f64>) {
    if sc.standing.is_empty() {
        return (None, None);
    }
    (
        Some(standing_metrics(
            &sc.t_s,
            &sc.knee_deg,
            knee_ref,
            thigh_ref,
            current,
            &sc.standing,
            cfg.damper.i_safe_a,
        )),
        time_to_lock_s(
            &sc.t_s,
            &sc.thigh_deg,
            thigh_ref,
            sc.standing[0].next_motion_s,
        ),
    )
}

/// Writes one mode's run of a scenario to `path`, in the columns of the
/// speed variants' traces ([`super::write_trace`]), for the plots.
fn write_scenario_trace(
    path: &Path,
    sc: &Scenario,
    m: &ScenarioModeResult,
) -> Result<(), OfflineError> {
    let w = Walk {
        t_s: sc.t_s.clone(),
        thigh_deg: sc.thigh_deg.clone(),
        knee_deg: Some(sc.knee_deg.clone()),
        axial_load_n: None,
    };
    let trace = super::ModeResult {
        mode: m.mode,
        cycles: m.cycles.clone(),
        knee: m.knee,
        knee_paper: None,
        thigh_ref_deg: m.thigh_ref_deg.clone(),
        knee_ref_deg: m.knee_ref_deg.clone(),
        knee_ref_paper_deg: Vec::new(),
    };
    super::write_trace(path, &w, &trace).map_err(|source| OfflineError::Write {
        path: path.display().to_string(),
        source,
    })
}

/// [`evaluate_scenarios`] on every walk of `dir` ([`super::walk_files`]),
/// with the heel strikes of `<stem>_events.csv` beside each walk.
pub fn evaluate_scenarios_dir(
    dir: &Path,
    modes: &[SyncMode],
    traces_dir: Option<&Path>,
    mut progress: impl FnMut(&str),
) -> Result<Vec<ScenarioResult>, OfflineError> {
    let files = super::walk_files(dir).map_err(|source| {
        OfflineError::Walk(rorag_formats::walk::WalkError::Io {
            path: dir.into(),
            source,
        })
    })?;
    let mut out = Vec::new();
    for f in &files {
        let walk = rorag_formats::walk::load_csv(f)?;
        let stem = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let hs = heel_strikes_beside(f);
        out.extend(evaluate_scenarios(
            &stem,
            &walk,
            &hs,
            modes,
            traces_dir,
            &mut progress,
        )?);
    }
    Ok(out)
}

/// The heel strikes of walk `path` from `<stem>_events.csv` beside it
/// (empty when there is none or it cannot be read).
pub fn heel_strikes_beside(path: &Path) -> Vec<f64> {
    let Some(stem) = path.file_stem() else {
        return Vec::new();
    };
    let events = path.with_file_name(format!("{}_events.csv", stem.to_string_lossy()));
    rorag_formats::events::load_events(&events).map_or_else(
        |_| Vec::new(),
        |e| e.times(rorag_formats::events::EventKind::HeelStrike),
    )
}

pub use super::scenario_report::{markdown, report};

#[cfg(test)]
mod tests {
    use super::map_events;

    #[test]
    fn events_map_through_time_shifts_and_skip_stands() {
        // Source 0..=4 s, a stand (NaN) inserted after 2 s, the rest 3 s later.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let src = [0.0, 1.0, 2.0, f64::NAN, f64::NAN, 3.0, 4.0];
        let m = map_events(&t, &src, &[0.5, 2.0, 3.5, 9.0]);
        // 2.0 is the last sample before the stand (not inside a pair that
        // ends in it): dropped, as is the event past the end.
        assert_eq!(m, vec![0.5, 5.5]);
        // A time-warped source (half speed): events land twice as late.
        let t = [0.0, 1.0, 2.0, 3.0];
        let src = [0.0, 0.5, 1.0, 1.5];
        assert_eq!(map_events(&t, &src, &[0.25, 1.25]), vec![0.5, 2.5]);
    }
}
