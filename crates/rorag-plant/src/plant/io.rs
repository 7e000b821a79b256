//! What one step of the plant takes and gives.

use super::{DEG, MAX_THIGH_ACCEL_DEG_S2, MAX_THIGH_RATE_DEG_S, Plant, PlantState, StepEvents};
use crate::contact::Contact;
use crate::thigh::ThighKinematics;

/// What the plant receives each step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlantInput {
    /// The prescribed thigh at the end of the step. Any non-finite
    /// component: the last valid kinematics are kept. Finite values are
    /// clamped to +-180 deg, [`MAX_THIGH_RATE_DEG_S`],
    /// [`MAX_THIGH_ACCEL_DEG_S2`].
    pub thigh: ThighKinematics,
    /// Commanded coil current, A, held over the step (the driver's
    /// zero-order hold); clamped to `[0, damper.max_current_a]`. Non-finite:
    /// the last valid command is kept.
    pub current_a: f64,
    /// Foot contact ([`crate::PlantVariant::Walk`] only).
    pub contact: Contact,
}

/// What the plant reports after a step (values at the end of the step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlantOutput {
    /// Knee angle, deg, flexion positive, 0 = straight.
    pub knee_deg: f64,
    /// Knee rate, deg/s.
    pub knee_rate_deg_s: f64,
    /// Absolute shank angle from vertical, deg (`thigh - knee`; positive =
    /// ankle ahead of the knee).
    pub shank_deg: f64,
    /// Force along the shank axis, compression positive, N: the ground
    /// reaction's component along the pylon (what a pylon load cell reads,
    /// the weight of the foot below it neglected). 0 without contact.
    pub axial_load_n: f64,
    /// Knee moment of the ground reaction, N m, flexion positive: body
    /// weight times the knee's distance from the ankle-hip line.
    pub load_moment_nm: f64,
    /// Whether the foot carries load.
    pub contact: bool,
    /// Damper torque on the shank, N m, flexion positive (opposes the knee
    /// rate; while stuck, the holding torque).
    pub damper_torque_nm: f64,
    /// Power the damper dissipates, W (>= 0).
    pub damper_power_w: f64,
    /// The damper holds the knee (static friction regime).
    pub stuck: bool,
    /// Coil current after the coil's lag, A.
    pub effective_current_a: f64,
    /// Coil heating `i_eff^2 R`, W.
    pub coil_power_w: f64,
    /// The knee rests on the hyperextension stop.
    pub at_extension_stop: bool,
    /// The knee rests on the flexion stop.
    pub at_flexion_stop: bool,
    /// Knee speed at which it struck the extension stop during this step,
    /// deg/s (>= 0); 0 if it did not.
    pub extension_impact_deg_s: f64,
    /// Knee speed at which it struck the flexion stop during this step,
    /// deg/s; 0 if it did not.
    pub flexion_impact_deg_s: f64,
    /// Horizontal force of the ground on the forefoot in pre-swing, N,
    /// forward positive (0 otherwise; [`crate::ForefootConfig`]).
    pub forefoot_traction_n: f64,
    /// The hip's forward speed measured over the last stance, m/s (the
    /// forefoot's anchor moves back at it in pre-swing; 0 before the first
    /// stance).
    pub hip_speed_m_s: f64,
    /// `dt_s` was longer than [`MAX_SUB_STEPS`] sub-steps and was cut.
    pub dt_clamped: bool,
}

impl Plant {
    pub(super) fn output(
        &self,
        st: &PlantState,
        thigh: &ThighKinematics,
        events: &StepEvents,
        dt_clamped: bool,
    ) -> PlantOutput {
        let theta_t = thigh.angle_deg * DEG;
        let phi = theta_t - st.knee_rad;
        let (moment, axial) = self.load_geometry(
            libm::sin(theta_t),
            libm::cos(theta_t),
            libm::sin(phi),
            libm::cos(phi),
            st.load_fraction,
        );
        let i = st.effective_current_a;
        let eps = 1.0e-12;
        PlantOutput {
            knee_deg: st.knee_rad / DEG,
            knee_rate_deg_s: st.knee_rate_rad_s / DEG,
            shank_deg: phi / DEG,
            axial_load_n: axial,
            load_moment_nm: moment,
            contact: st.load_fraction > 0.0,
            damper_torque_nm: st.damper_torque_nm,
            damper_power_w: (-st.damper_torque_nm * st.knee_rate_rad_s).max(0.0),
            stuck: st.stuck,
            effective_current_a: i,
            coil_power_w: i * i * self.cfg.damper.coil_resistance_ohm,
            at_extension_stop: st.knee_rad <= self.extension_rad + eps,
            at_flexion_stop: st.knee_rad >= self.flexion_rad - eps,
            extension_impact_deg_s: events.extension_impact_rad_s / DEG,
            flexion_impact_deg_s: events.flexion_impact_rad_s / DEG,
            forefoot_traction_n: st.rocker.traction_n,
            hip_speed_m_s: st.rocker.hip_speed_m_s,
            dt_clamped,
        }
    }
}

/// Finite thigh kinematics within the guards.
pub(super) fn clamp_thigh(t: &ThighKinematics) -> ThighKinematics {
    ThighKinematics {
        angle_deg: t.angle_deg.clamp(-180.0, 180.0),
        rate_deg_s: t
            .rate_deg_s
            .clamp(-MAX_THIGH_RATE_DEG_S, MAX_THIGH_RATE_DEG_S),
        accel_deg_s2: t
            .accel_deg_s2
            .clamp(-MAX_THIGH_ACCEL_DEG_S2, MAX_THIGH_ACCEL_DEG_S2),
    }
}
