//! Closed loop, offline: the generator's damper current moves a simulated
//! prosthetic knee ([`rorag_plant`]), whose angle (and axial load) is the
//! next sample's (docs/MODEL.md §17). The software version of the paper's
//! thigh-simulator test: the thigh is prescribed from a walk, the knee is
//! the plant's.
//!
//! Per row `k` of the walk, in order:
//! 1. the sample: the walk's thigh at `t_k`, the plant's knee at `t_k`
//!    (and its axial load, with a load cell fitted);
//! 2. `Generator::process` -> the damper current;
//! 3. the plant integrates from `t_k` to `t_{k+1}` with that current and the
//!    thigh's kinematics at `t_k`.
//!
//! The thigh's rate and acceleration come from
//! [`rorag_plant::ThighDifferentiator::offline`] over the whole walk (zero
//! lag); foot contact from the walk's heel-strike and toe-off events when
//! given, else from the thigh's motion ([`rorag_plant::ContactDetector`]).
//! Deterministic: the same walk and configs give the same rows, bit for bit.

use rorag_core::{Generator, Output};
use rorag_plant::{
    Contact, ContactDetector, ContactDetectorConfig, DetectedPhase, Plant, PlantConfig, PlantInput,
    PlantOutput, PlantVariant, ThighDifferentiator, ThighKinematics,
};

use crate::replay::row_sample;
use crate::signal::{median, percentile};

/// Where foot contact comes from.
#[derive(Clone, Copy, Debug)]
pub enum ContactTiming<'a> {
    /// Heel strikes and toe-offs of the walk, s (each sorted).
    Events {
        /// Heel strikes, s.
        heel_strikes_s: &'a [f64],
        /// Toe-offs, s.
        toe_offs_s: &'a [f64],
    },
    /// Inferred from the thigh's motion.
    FromThigh,
    /// Given per row (as many as the walk's rows; a missing one is swing).
    PerRow(&'a [Contact]),
}

/// Loading response and pre-swing ramps of event-timed contact, s: 0.1 s
/// each (Perry & Burnfield 2010: loading response 0-10 % of the cycle,
/// pre-swing 50-60 %, at about 1 s a cycle).
pub const EVENT_RAMP_S: f64 = 0.1;

/// One row of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedLoopRow {
    /// Time, s.
    pub t_s: f64,
    /// The walk's thigh, deg.
    pub thigh_deg: f64,
    /// The walk's recorded knee (the wearer's), deg; NaN where absent.
    pub wearer_knee_deg: f64,
    /// The plant's knee at `t_s` (what the generator was given), deg.
    pub knee_plant_deg: f64,
    /// Its rate, deg/s.
    pub knee_plant_rate_deg_s: f64,
    /// The plant's axial load at `t_s`, N.
    pub axial_load_n: f64,
    /// Load fraction of body weight the plant was given for this step.
    pub load_fraction: f64,
    /// The foot was on its forefoot (pre-swing) over this step.
    pub pre_swing: bool,
    /// What the generator produced.
    pub output: Output,
    /// What the plant did over the step that follows.
    pub plant: PlantOutput,
}

/// Why a closed-loop run could not start.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClosedLoopError {
    /// Fewer than two rows, or columns of different lengths.
    #[error("a closed-loop run needs at least two rows of equal-length columns (got {0})")]
    TooShort(usize),
    /// Times that are not finite and increasing (the plant integrates
    /// between them).
    #[error("time must be finite and increasing (row {0})")]
    BadTime(usize),
    /// The thigh differentiator refused the walk's sample interval.
    #[error("thigh kinematics: {0}")]
    Thigh(String),
}

/// The plant for playing a walk whose thigh is `thigh_deg`: `variant`,
/// with the walking hip model's thigh centre and half-swing
/// ([`rorag_plant::BodyConfig`]: `y_hip = A (1 - 2 s^2)`,
/// `s = (thigh - c) / a`) the walk's own, so that the hip is lowest at this
/// thigh's extremes and its vertical acceleration is the model's `4 A w^2`
/// whatever the wearer's swing (the defaults, -10 to +25 deg, stand for a
/// typical one; a 50 deg swing taken for a 35 deg one doubles it). The
/// extremes are the thigh's 2nd and 98th percentiles: every stride's turning
/// points, not a stray sample. A thigh that swings less than 2 deg (no
/// walking in it) keeps the defaults.
pub fn plant_config_for_walk(variant: PlantVariant, thigh_deg: &[f64]) -> PlantConfig {
    let mut cfg = PlantConfig {
        variant,
        ..PlantConfig::default()
    };
    if let (Some(lo), Some(hi)) = (percentile(thigh_deg, 2.0), percentile(thigh_deg, 98.0))
        && hi - lo >= 2.0
        && lo >= -90.0
        && hi <= 90.0
    {
        cfg.body.gait_thigh_mean_deg = 0.5 * (lo + hi);
        cfg.body.gait_thigh_amplitude_deg = 0.5 * (hi - lo);
    }
    cfg
}

/// Contact per row of a scenario built from a walk: from the walk's events
/// at each row's source time ([`contact_from_events`]), and, where the row
/// has none (NaN: a stand the scenario inserted), standing on both legs,
/// half the body's weight on this one.
pub fn contact_of_scenario(
    heel_strikes_s: &[f64],
    toe_offs_s: &[f64],
    source_t_s: &[f64],
) -> Vec<Contact> {
    source_t_s
        .iter()
        .map(|&s| {
            if s.is_finite() {
                contact_from_events(heel_strikes_s, toe_offs_s, s)
            } else {
                Contact::Load {
                    fraction: STANDING_LOAD_FRACTION,
                }
            }
        })
        .collect()
}

/// Share of body weight on the prosthesis while standing: half, both legs
/// loaded alike.
pub const STANDING_LOAD_FRACTION: f64 = 0.5;

/// Contact at `t_s` from sorted events: stance from a heel strike to the
/// next toe-off, ramped over [`EVENT_RAMP_S`] after the heel strike and
/// before the toe-off; the unloading ramp is pre-swing
/// ([`Contact::PreSwing`], the foot on its forefoot). Before the first event the phase is the opposite of
/// that event's (a walk that starts with a toe-off starts in stance).
pub fn contact_from_events(heel_strikes_s: &[f64], toe_offs_s: &[f64], t_s: f64) -> Contact {
    let last = |v: &[f64]| {
        let i = v.partition_point(|&x| x <= t_s);
        if i == 0 { None } else { Some(v[i - 1]) }
    };
    let next = |v: &[f64]| {
        let i = v.partition_point(|&x| x <= t_s);
        v.get(i).copied()
    };
    let (hs, to) = (last(heel_strikes_s), last(toe_offs_s));
    let in_stance = match (hs, to) {
        (Some(h), Some(o)) => h > o,
        (Some(_), None) => true,
        (None, Some(_)) => false,
        (None, None) => match (next(heel_strikes_s), next(toe_offs_s)) {
            (Some(h), Some(o)) => o < h,
            (None, Some(_)) => true,
            _ => false,
        },
    };
    if !in_stance {
        return Contact::Swing;
    }
    let up = hs.map_or(1.0, |h| ((t_s - h) / EVENT_RAMP_S).clamp(0.0, 1.0));
    let down = next(toe_offs_s).map_or(1.0, |o| ((o - t_s) / EVENT_RAMP_S).clamp(0.0, 1.0));
    if down < 1.0 && down <= up {
        // The unloading ramp is pre-swing: the foot on its forefoot.
        Contact::PreSwing { fraction: down }
    } else {
        Contact::Load {
            fraction: up.min(down),
        }
    }
}

/// Whether the samples carry the plant's axial load (a load cell on the
/// pylon) or not (thigh and knee only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadCell {
    /// The sample's `axial_load_n` is the plant's.
    Fitted,
    /// The sample's `axial_load_n` is NaN: the law decides from the thigh.
    Absent,
}

/// Runs the generator and the plant together over a walk (module docs).
/// `wearer_knee_deg` is carried into the rows for scoring only; the
/// generator is given the plant's knee (and, with a [`LoadCell::Fitted`],
/// its axial load: 0 on the bench, which has no ground). The plant starts at
/// rest with the knee straight.
pub fn simulate(
    generator: &mut Generator,
    plant: &Plant,
    t_s: &[f64],
    thigh_deg: &[f64],
    wearer_knee_deg: &[f64],
    contact: ContactTiming<'_>,
    load_cell: LoadCell,
) -> Result<Vec<ClosedLoopRow>, ClosedLoopError> {
    let n = t_s.len();
    if n < 2 || thigh_deg.len() != n || wearer_knee_deg.len() != n {
        return Err(ClosedLoopError::TooShort(n));
    }
    if let Some(k) = (0..n).find(|&k| !t_s[k].is_finite() || (k > 0 && !(t_s[k] > t_s[k - 1]))) {
        return Err(ClosedLoopError::BadTime(k));
    }
    let dts: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
    let dt = median(&dts).unwrap_or(0.0);
    let mut kin = vec![ThighKinematics::default(); n];
    ThighDifferentiator::default()
        .offline(thigh_deg, dt, &mut kin)
        .map_err(|e| ClosedLoopError::Thigh(e.to_string()))?;
    let mut detector =
        ContactDetector::new(&ContactDetectorConfig::default(), DetectedPhase::Stance)
            .map_err(|e| ClosedLoopError::Thigh(e.to_string()))?;
    let mut state = plant.initial_state(0.0);
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let dt_k = if k + 1 < n { dts[k] } else { dts[k - 1] };
        let contact_k = match contact {
            ContactTiming::Events {
                heel_strikes_s,
                toe_offs_s,
            } => contact_from_events(heel_strikes_s, toe_offs_s, t_s[k]),
            ContactTiming::FromThigh => {
                detector.update(&kin[k], if k == 0 { 0.0 } else { dts[k - 1] })
            }
            ContactTiming::PerRow(c) => c.get(k).copied().unwrap_or(Contact::Swing),
        };
        let knee = state.knee_deg();
        let knee_rate = state.knee_rate_deg_s();
        let load = last_axial_load(&rows);
        let mut sample = row_sample(t_s[k], thigh_deg[k], knee);
        if load_cell == LoadCell::Fitted {
            sample.axial_load_n = load;
        }
        let output = generator.process(sample);
        let plant_out = plant.step(
            &mut state,
            &PlantInput {
                thigh: kin[k],
                current_a: output.damper_current_a,
                contact: contact_k,
            },
            dt_k,
        );
        rows.push(ClosedLoopRow {
            t_s: t_s[k],
            thigh_deg: thigh_deg[k],
            wearer_knee_deg: wearer_knee_deg[k],
            knee_plant_deg: knee,
            knee_plant_rate_deg_s: knee_rate,
            axial_load_n: load,
            load_fraction: contact_k.fraction(),
            pre_swing: matches!(contact_k, Contact::PreSwing { .. }),
            output,
            plant: plant_out,
        });
    }
    Ok(rows)
}

/// The axial load the plant reported at the end of the last step, N (0
/// before the first).
fn last_axial_load(rows: &[ClosedLoopRow]) -> f64 {
    rows.last().map_or(0.0, |r| r.plant.axial_load_n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walking_hip_follows_the_walk_s_own_thigh_swing() {
        // A thigh from -10 to +40 deg (a long stride) with a stray sample.
        let mut thigh: Vec<f64> = (0..2000)
            .map(|k| 15.0 + 25.0 * (f64::from(k) * 0.01 * core::f64::consts::TAU).sin())
            .collect();
        thigh[7] = 80.0;
        let cfg = plant_config_for_walk(PlantVariant::Walk, &thigh);
        assert_eq!(cfg.variant, PlantVariant::Walk);
        assert!((cfg.body.gait_thigh_mean_deg - 15.0).abs() < 0.1, "{cfg:?}");
        assert!(
            (cfg.body.gait_thigh_amplitude_deg - 25.0).abs() < 0.1,
            "{cfg:?}"
        );
        assert!(Plant::new(&cfg).is_ok());
        // No walking in it (standing sway, or no samples): the defaults.
        let body = PlantConfig::default().body;
        let still: Vec<f64> = thigh.iter().map(|t| 2.0 + 0.01 * t).collect();
        assert_eq!(
            plant_config_for_walk(PlantVariant::Bench, &still).body,
            body
        );
        assert_eq!(
            plant_config_for_walk(PlantVariant::Walk, &[f64::NAN]).body,
            body
        );
        assert_eq!(plant_config_for_walk(PlantVariant::Walk, &[]).body, body);
    }

    #[test]
    fn event_contact_is_stance_from_heel_strike_to_toe_off_with_ramps() {
        let hs = [1.0, 2.0];
        let to = [1.6, 2.6];
        let f = |t: f64| contact_from_events(&hs, &to, t).fraction();
        assert_eq!(f(0.5), 0.0, "before a heel strike that comes first: swing");
        assert!((f(1.05) - 0.5).abs() < 1e-9, "loading ramp");
        assert_eq!(f(1.3), 1.0);
        assert!((f(1.55) - 0.5).abs() < 1e-9, "unloading ramp");
        assert!(
            matches!(
                contact_from_events(&hs, &to, 1.55),
                Contact::PreSwing { .. }
            ),
            "the unloading ramp is pre-swing"
        );
        assert_eq!(f(1.8), 0.0);
        assert_eq!(f(2.2), 1.0);
        assert_eq!(f(3.0), 0.0);
        assert_eq!(
            contact_from_events(&[1.0], &[0.5], 0.2),
            Contact::Load { fraction: 1.0 },
            "a walk starting with a toe-off starts in stance"
        );
        assert!(
            matches!(contact_from_events(&[1.0], &[0.5], 0.45), Contact::PreSwing { fraction } if (fraction - 0.5).abs() < 1e-9),
            "... and unloads before it"
        );
    }
}
