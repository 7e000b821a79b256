//! Stage 5, damper: the coil current of the MR damper (docs/MODEL.md §6).
//!
//! - standing: `damper.i_stand_a` (at least `i_safe_a`), the knee held, at
//!   once;
//! - walking with a knee angle: the configured law of [`crate::damper_law`]
//!   (`rorag`, `passive` or `fsm`), a falling command slew-limited from the
//!   last one (the coil's time constant, [`crate::damper`]), and at least
//!   `i_safe_a` until the knee's rate is settled after its filter restarted;
//! - walking without one: `i_safe_a`, at once.
//!
//! [`DamperInput`] names everything a damper law may read.

use crate::config::Config;
use crate::damper::DamperConfig;
use crate::damper_law::{
    LawInput, LawState, TrackingGains, law_current_a, release_thigh_rate_deg_s, still_hold_s,
    tracking_gains,
};
use crate::gait_state::GaitState;
use crate::mr_damper::BinghamModel;
use crate::stage::conditioning::FilteredKnee;

/// The damper stage's settings: the `[damper]` table and what follows from
/// it and the gait, validated with the configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct DamperControl {
    damper: DamperConfig,
    model: BinghamModel,
    gains: TrackingGains,
    release_thigh_rate_deg_s: f64,
    still_hold_s: f64,
    knee_peak_deg: f64,
}

/// The damper stage's state: the law's memory. The slew limit's memory is
/// the last command, which the generator owns (the safe state and a sensor
/// timeout command it too) and passes in [`DamperInput::last_command_a`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DamperState {
    law: LawState,
}

/// Everything a damper law may read of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamperInput {
    /// Knee reference, degrees.
    pub knee_ref_deg: f64,
    /// Its rate, degrees per second (0 while standing and on a gait-state
    /// transition).
    pub knee_ref_rate_deg_per_s: f64,
    /// The filtered knee angle and rate; `None` when the knee angle is
    /// missing or invalid.
    pub knee: Option<FilteredKnee>,
    /// The filtered thigh angle, degrees (flexion positive).
    pub thigh_deg: f64,
    /// The filtered thigh's rate, degrees per second (flexion positive).
    pub thigh_rate_deg_per_s: f64,
    /// That rate low-passed once more, degrees per second
    /// ([`crate::stage::conditioning::Conditioned::thigh_cue_rate_deg_per_s`]).
    pub thigh_rate_smooth_deg_per_s: f64,
    /// Centre of the wearer's thigh swing, degrees: the middle of its
    /// extremes, stride by stride ([`crate::phase::ThighPortrait::centre_deg`];
    /// the calibrated `At / 2 - ht` until the first turning points), so that
    /// it follows a thigh whose offset drifts (a socket that rotates, a
    /// sensor that slips).
    pub thigh_centre_deg: f64,
    /// What the wearer is doing.
    pub gait_state: GaitState,
    /// Continuous gait phase of the wearer, `[0, 1)` per stride, 0 at the
    /// heel strike.
    pub gait_phase: f64,
    /// Flag `A` of eq. 9: the wearer in stance.
    pub phase_a: bool,
    /// Flag `B` of eq. 9: the reference in stance.
    pub phase_b: bool,
    /// Axial load on the prosthesis, N, when a load sensor reports one.
    pub axial_load_n: Option<f64>,
    /// Interval since the previous accepted sample, s (0 for the first).
    pub dt_s: f64,
    /// The current commanded on the previous output, A.
    pub last_command_a: f64,
}

/// What the damper stage commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamperCommand {
    /// Coil current, A, within `[i_min, i_max]`.
    pub current_a: f64,
}

impl DamperControl {
    /// The stage for `cfg` (validated).
    pub fn new(cfg: &Config) -> Self {
        Self {
            damper: cfg.damper.clone(),
            model: cfg.damper.model(),
            gains: tracking_gains(cfg.damper.coil_time_constant_s, cfg.filter.knee_cutoff_hz),
            release_thigh_rate_deg_s: release_thigh_rate_deg_s(
                cfg.gait.thigh_amplitude_deg,
                cfg.gait.cycle_time_s,
            ),
            still_hold_s: still_hold_s(cfg.gait.cycle_time_s),
            knee_peak_deg: cfg.gait.knee_offset_deg + cfg.gait.knee_swing_extension(),
        }
    }

    /// Takes `cfg` (validated) in place.
    pub fn configure(&mut self, cfg: &Config) {
        self.damper.clone_from(&cfg.damper);
        self.model = cfg.damper.model();
        self.gains = tracking_gains(cfg.damper.coil_time_constant_s, cfg.filter.knee_cutoff_hz);
        self.release_thigh_rate_deg_s =
            release_thigh_rate_deg_s(cfg.gait.thigh_amplitude_deg, cfg.gait.cycle_time_s);
        self.still_hold_s = still_hold_s(cfg.gait.cycle_time_s);
        self.knee_peak_deg = cfg.gait.knee_offset_deg + cfg.gait.knee_swing_extension();
    }

    /// One step (module docs).
    #[inline]
    pub fn step(&self, state: &mut DamperState, input: &DamperInput) -> DamperCommand {
        let d = &self.damper;
        let current_a = if input.gait_state == GaitState::Standing {
            // A stand ends any stride: the next step starts loaded.
            state.law = LawState::default();
            d.stand_current_a()
        } else if let Some(knee) = input.knee {
            let law_input = LawInput {
                knee_ref_deg: input.knee_ref_deg,
                knee_ref_rate_deg_s: input.knee_ref_rate_deg_per_s,
                knee_deg: knee.angle_deg,
                knee_rate_deg_s: knee.rate_deg_per_s,
                thigh_deg: input.thigh_deg,
                thigh_centre_deg: input.thigh_centre_deg,
                knee_peak_deg: self.knee_peak_deg,
                thigh_rate_deg_s: input.thigh_rate_deg_per_s,
                thigh_rate_smooth_deg_s: input.thigh_rate_smooth_deg_per_s,
                gait_phase: input.gait_phase,
                axial_load_n: input.axial_load_n.unwrap_or(f64::NAN),
                release_thigh_rate_deg_s: self.release_thigh_rate_deg_s,
                still_hold_s: self.still_hold_s,
                dt_s: input.dt_s,
                wearer_in_stance: input.phase_a,
            };
            let wanted = law_current_a(d, &self.model, &self.gains, &mut state.law, &law_input);
            let limited = d.slew_limited(input.last_command_a, wanted, input.dt_s);
            if knee.settled {
                limited
            } else {
                limited.max(d.i_safe_a)
            }
        } else {
            d.i_safe_a
        };
        DamperCommand { current_a }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One walking step with the knee at rest at 5 deg (no tracking or
    /// stop current: only the support decides), flag `A` in stance (only
    /// the pre-swing cue releases), no load cell.
    fn walking(p: f64, thigh_deg: f64, thigh_rate: f64, last_command_a: f64) -> DamperInput {
        DamperInput {
            knee_ref_deg: 5.0,
            knee_ref_rate_deg_per_s: 0.0,
            knee: Some(FilteredKnee {
                angle_deg: 5.0,
                rate_deg_per_s: 0.0,
                settled: true,
            }),
            thigh_deg,
            thigh_rate_deg_per_s: thigh_rate,
            thigh_rate_smooth_deg_per_s: thigh_rate,
            thigh_centre_deg: 5.0,
            gait_state: GaitState::Walking,
            gait_phase: p,
            phase_a: true,
            phase_b: true,
            axial_load_n: None,
            dt_s: 0.001,
            last_command_a,
        }
    }

    /// Held at 50 %, released by a thigh swinging forward at 60 deg/s,
    /// then the thigh at `thigh_deg` slowed to 40 deg/s (by far more than
    /// half the release rate, 11.4 deg/s with the default gait): the
    /// current commanded on that last step.
    fn after_slowing_at(thigh_deg: f64) -> f64 {
        let cfg = Config::default();
        let c = DamperControl::new(&cfg);
        let mut s = DamperState::default();
        let held = c.step(&mut s, &walking(0.5, -10.0, 0.0, 0.0)).current_a;
        assert_eq!(held, cfg.damper.i_max_a);
        let released = c.step(&mut s, &walking(0.51, -10.0, 60.0, held)).current_a;
        assert!(released < held, "released: {released}");
        c.step(&mut s, &walking(0.52, thigh_deg, 40.0, released))
            .current_a
    }

    /// The stopping cue reads the swing's centre it is given (5 deg here):
    /// a thigh slowing behind it holds the knee again, one ahead of it
    /// walks on.
    #[test]
    fn a_thigh_slowing_behind_the_centre_holds_the_knee_again() {
        let cfg = Config::default();
        assert_eq!(after_slowing_at(3.0), cfg.damper.i_max_a, "behind: a stop");
        let ahead = after_slowing_at(15.0);
        assert!(ahead < cfg.damper.i_max_a, "ahead: walking on ({ahead})");
    }

    /// Taking a configuration in place gives the stage built for it, and
    /// its currents.
    #[test]
    fn configure_takes_every_setting_of_the_new_configuration() {
        let mut cfg = Config::default();
        cfg.gait.knee_offset_deg = 5.0;
        cfg.gait.thigh_amplitude_deg = 30.0;
        cfg.gait.cycle_time_s = 1.3;
        cfg.filter.knee_cutoff_hz = 8.0;
        cfg.damper.coil_time_constant_s = 0.02;
        cfg.damper.i_stand_a = Some(1.5);
        let mut c = DamperControl::new(&Config::default());
        c.configure(&cfg);
        assert_eq!(c, DamperControl::new(&cfg));
        let standing = DamperInput {
            gait_state: GaitState::Standing,
            ..walking(0.5, 0.0, 0.0, 0.0)
        };
        assert_eq!(
            c.step(&mut DamperState::default(), &standing).current_a,
            1.5
        );
    }
}
