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
    thigh_centre_deg: f64,
    knee_peak_deg: f64,
}

/// Centre of the calibrated thigh swing, deg: the thigh reference's range
/// is `[-ht, At - ht]` (MODEL.md §3), its middle `At / 2 - ht`.
fn thigh_centre_deg(gait: &crate::GaitParams) -> f64 {
    0.5 * gait.thigh_amplitude_deg - gait.thigh_offset_deg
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
            thigh_centre_deg: thigh_centre_deg(&cfg.gait),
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
        self.thigh_centre_deg = thigh_centre_deg(&cfg.gait);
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
                thigh_centre_deg: self.thigh_centre_deg,
                knee_peak_deg: self.knee_peak_deg,
                thigh_rate_deg_s: input.thigh_rate_deg_per_s,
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
