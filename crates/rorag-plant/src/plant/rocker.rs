//! The forefoot rocker in the plant's step (`crate::forefoot`,
//! docs/PLANT.md "Pre-swing"): the stance that measures the hip's speed,
//! the anchor the forefoot holds in pre-swing, and the knee torque of its
//! traction.

use super::{Plant, PlantState, StepConstants, ThighRad};
use crate::forefoot::{Legs, traction_n};

/// Shortest stance whose ankle travel gives a hip speed, s: shorter
/// contacts (a touch, a detector's stray phase) measure nothing and the
/// last speed is kept. A walking stance lasts 0.3 s or more even at a
/// running cadence.
const MIN_MEASURED_STANCE_S: f64 = 0.1;

/// Fastest hip speed the stance measurement is believed up to, m/s (a
/// brisk walk is 2 m/s; a measurement beyond this is taken as this).
const MAX_HIP_SPEED_M_S: f64 = 4.0;

/// Where the foot is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Foot {
    /// In the air.
    #[default]
    Air,
    /// Flat on the ground, loaded: the stance that measures the hip's speed.
    Stance,
    /// On its forefoot, which holds its place: pre-swing.
    PreSwing,
}

/// The rocker's memory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Rocker {
    foot: Foot,
    /// Time in the current stance, s.
    stance_s: f64,
    /// The ankle's forward position relative to the hip when the stance
    /// began, m.
    stance_ankle_x_m: f64,
    /// The hip's forward speed, m/s: measured over the last stance.
    pub hip_speed_m_s: f64,
    /// The forefoot's anchor relative to the hip, m.
    anchor_x_m: f64,
    /// The last sub-step's traction on the forefoot, N (forward positive).
    pub traction_n: f64,
}

/// What the sub-steps of one call need of the rocker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Traction {
    hip_speed_m_s: f64,
    limit_n: f64,
    stiffness: f64,
    damping: f64,
}

impl Plant {
    fn legs(&self) -> Legs {
        Legs {
            thigh_m: self.cfg.thigh_length_m,
            shank_m: self.cfg.shank.length_m,
            foot_m: self.cfg.forefoot.ankle_to_pivot_m,
        }
    }

    /// Advances the rocker's phase for a call of `dt_s` whose contact is
    /// `state.load_fraction` (`pre_swing`: on the forefoot), with the thigh
    /// where the call starts.
    pub(super) fn update_rocker(
        &self,
        state: &mut PlantState,
        pre_swing: bool,
        thigh: &crate::ThighKinematics,
        dt_s: f64,
    ) {
        let legs = self.legs();
        let theta_t = thigh.angle_deg * super::DEG;
        let r = &mut state.rocker;
        let foot = if !(state.load_fraction > 0.0) {
            Foot::Air
        } else if pre_swing {
            Foot::PreSwing
        } else {
            Foot::Stance
        };
        match (r.foot, foot) {
            (Foot::Stance, Foot::Stance) => r.stance_s = (r.stance_s + dt_s).min(1.0e6),
            (_, Foot::Stance) => {
                r.stance_s = 0.0;
                r.stance_ankle_x_m = legs.ankle_x_m(theta_t, state.knee_rad);
            }
            (Foot::PreSwing, Foot::PreSwing) => {}
            (previous, Foot::PreSwing) => {
                if previous == Foot::Stance && r.stance_s >= MIN_MEASURED_STANCE_S {
                    let travel = r.stance_ankle_x_m - legs.ankle_x_m(theta_t, state.knee_rad);
                    let v = travel / r.stance_s;
                    if v.is_finite() {
                        r.hip_speed_m_s = v.clamp(0.0, MAX_HIP_SPEED_M_S);
                    }
                }
                r.anchor_x_m = legs
                    .pivot(theta_t, thigh.rate_deg_s * super::DEG, state.knee_rad, 0.0)
                    .x_m;
            }
            (_, Foot::Air) => {}
        }
        r.foot = foot;
        if foot != Foot::PreSwing {
            r.traction_n = 0.0;
        }
    }

    /// The traction's constants for this call; `None` unless on the forefoot.
    pub(super) fn traction_constants(&self, state: &PlantState) -> Option<Traction> {
        if state.rocker.foot != Foot::PreSwing {
            return None;
        }
        let f = &self.cfg.forefoot;
        let shank = self.cfg.shank.length_m;
        Some(Traction {
            hip_speed_m_s: state.rocker.hip_speed_m_s,
            limit_n: f.friction_coefficient * state.load_fraction * self.body_weight_n,
            stiffness: f.stiffness_n_per_m,
            damping: 2.0 * libm::sqrt(f.stiffness_n_per_m * self.inertia_knee_kg_m2) / shank,
        })
    }

    /// The traction's knee torque over one sub-step at the knee's midpoint
    /// angle `theta` (rad), flexion positive, N m; moves the anchor on by
    /// the sub-step. 0 off the forefoot.
    pub(super) fn forefoot_torque_nm(
        &self,
        st: &mut PlantState,
        k: &StepConstants,
        theta: f64,
        thigh: &ThighRad,
    ) -> f64 {
        let Some(t) = k.traction else {
            return 0.0;
        };
        let pivot = self
            .legs()
            .pivot(thigh.angle, thigh.rate, theta, st.knee_rate_rad_s);
        let r = &mut st.rocker;
        // The anchor moves back at the hip's speed: evaluated at the
        // sub-step's midpoint, then carried to its end.
        let mut anchor = r.anchor_x_m - 0.5 * k.h * t.hip_speed_m_s;
        let h = traction_n(
            &pivot,
            &mut anchor,
            t.hip_speed_m_s,
            t.stiffness,
            t.damping,
            t.limit_n,
        );
        r.anchor_x_m = anchor - 0.5 * k.h * t.hip_speed_m_s;
        r.traction_n = h;
        -pivot.lever_m * h
    }
}
