//! The knee: equation of motion, stick-slip damper, end stops, stance load,
//! integration. Derivation: `docs/PLANT.md`.

use core::f64::consts::PI;

use crate::config::{PlantConfig, PlantVariant, clamp_current};
use crate::contact::Contact;
use crate::error::PlantConfigError;
use crate::thigh::ThighKinematics;

const DEG: f64 = PI / 180.0;

/// Most internal sub-steps per [`Plant::step`]: with the default
/// `max_sub_step_s` of 0.5 ms a step may span up to 0.128 s; a longer
/// `dt_s` is cut to `MAX_SUB_STEPS * max_sub_step_s` (the plant's time then
/// runs slower than the caller's, flagged in [`PlantOutput::dt_clamped`]).
pub const MAX_SUB_STEPS: u32 = 256;

/// Thigh rate beyond which inputs are clamped, deg/s: a numerical guard,
/// far above any human thigh (walking peaks at a few hundred deg/s).
pub const MAX_THIGH_RATE_DEG_S: f64 = 5000.0;
/// Thigh acceleration beyond which inputs are clamped, deg/s^2 (guard, as
/// [`MAX_THIGH_RATE_DEG_S`]; walking peaks at a few 1000 deg/s^2).
pub const MAX_THIGH_ACCEL_DEG_S2: f64 = 200_000.0;
/// Knee rate beyond which the state is clamped, rad/s (5730 deg/s; a
/// guard: the swinging knee peaks near 7 rad/s).
pub const MAX_KNEE_RATE_RAD_S: f64 = 100.0;

/// The plant's memory (one [`Plant`] can drive many).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    knee_rad: f64,
    knee_rate_rad_s: f64,
    command_a: f64,
    effective_current_a: f64,
    thigh: ThighKinematics,
    thigh_valid: bool,
    load_fraction: f64,
    damper_torque_nm: f64,
    stuck: bool,
    rocker: Rocker,
}

impl PlantState {
    /// Knee angle, deg.
    pub fn knee_deg(&self) -> f64 {
        self.knee_rad / DEG
    }

    /// Knee rate, deg/s.
    pub fn knee_rate_deg_s(&self) -> f64 {
        self.knee_rate_rad_s / DEG
    }

    /// Coil current after the lag, A.
    pub fn effective_current_a(&self) -> f64 {
        self.effective_current_a
    }

    /// Last valid current command, A.
    pub fn command_a(&self) -> f64 {
        self.command_a
    }

    /// Last valid thigh kinematics (still at 0 deg before the first).
    pub fn thigh(&self) -> ThighKinematics {
        self.thigh
    }

    /// The damper held the knee at the end of the last step.
    pub fn stuck(&self) -> bool {
        self.stuck
    }

    /// The hip's forward speed measured over the last stance, m/s (0
    /// before the first; [`crate::ForefootConfig`]).
    pub fn hip_speed_m_s(&self) -> f64 {
        self.rocker.hip_speed_m_s
    }
}

/// Simulated prosthetic knee: a validated [`PlantConfig`] and its derived
/// constants. [`Plant::step`] advances a [`PlantState`].
///
/// # Equation of motion
///
/// Sagittal plane, `x` forward, `y` up; angles in rad inside, positive
/// counter-clockwise seen with `x` to the right (flexion of the thigh =
/// knee ahead of the hip). Thigh `theta_t` (prescribed), knee `theta_k`
/// (flexion positive), absolute shank `phi = theta_t - theta_k`. The knee
/// point, `L_t` from the hip along `(sin theta_t, -cos theta_t)`,
/// accelerates by
///
/// ```text
/// a_k = a_hip + L_t theta_t'' (cos theta_t, sin theta_t) + L_t theta_t'^2 (-sin theta_t, cos theta_t)
/// ```
///
/// In the knee's translating frame the shank (mass `m`, centre of mass `r`
/// from the knee, `I_k = I_c + m r^2`) is a pendulum under `g - a_k`:
///
/// ```text
/// I_k phi'' = G - tau_flex
/// G = -m r [ (g + a_k,y) sin phi + a_k,x cos phi ]
/// theta_k'' = theta_t'' + (tau_flex - G) / I_k
/// tau_flex = tau_damper + tau_assist + tau_load           (flexion positive)
/// ```
///
/// `tau_load` ([`PlantVariant::Walk`] in contact) is the ground reaction
/// `F = load_fraction * M g` acting at the ankle along the ankle-hip line:
/// `F` times the knee's perpendicular distance from that line, flexing when
/// the knee lies ahead of it.
///
/// # Integration
///
/// `n = ceil(dt / max_sub_step_s)` sub-steps of `h = dt / n` (at most
/// [`MAX_SUB_STEPS`]), each a leapfrog (position Verlet) step, symplectic
/// and second order:
///
/// ```text
/// theta_half = theta + h/2 omega
/// omega_free = omega + h alpha_free(theta_half)        (every torque but the damper's)
/// omega_new  = the backward-Euler solution of omega_free - (h / I_k)(tau_y Sgn(omega_new) + c omega_new):
///              0                                             if |omega_free| <= h tau_y / I_k  (stick)
///              (omega_free - sgn(omega_free) h tau_y / I_k) / (1 + h c / I_k)   otherwise     (slip)
/// theta_new  = theta_half + h/2 omega_new, then the stops
/// ```
///
/// The stick test is Karnopp's: the knee stays put while the torque needed
/// to keep it still is within the yield torque, exactly, with no velocity
/// window to tune and no iteration. The thigh's kinematics are interpolated
/// linearly from the previous step's sample to this one (evaluated at each
/// sub-step's midpoint); the coil's first-order lag is integrated exactly
/// for the held command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    cfg: PlantConfig,
    inertia_knee_kg_m2: f64,
    mass_r_kg_m: f64,
    extension_rad: f64,
    flexion_rad: f64,
    body_weight_n: f64,
    gait_mean_rad: f64,
    gait_amplitude_rad: f64,
}

/// Everything a sub-step needs that stays fixed over one call.
struct StepConstants {
    h: f64,
    command_a: f64,
    coil_half: f64,
    coil_full: f64,
    load_fraction: f64,
    traction: Option<rocker::Traction>,
}

/// Per-step accumulation.
#[derive(Default)]
struct StepEvents {
    extension_impact_rad_s: f64,
    flexion_impact_rad_s: f64,
}

/// Thigh kinematics in rad.
#[derive(Clone, Copy)]
struct ThighRad {
    angle: f64,
    rate: f64,
    accel: f64,
}

impl ThighRad {
    fn from_deg(t: &ThighKinematics) -> Self {
        Self {
            angle: t.angle_deg * DEG,
            rate: t.rate_deg_s * DEG,
            accel: t.accel_deg_s2 * DEG,
        }
    }

    fn lerp(a: &Self, b: &Self, s: f64) -> Self {
        Self {
            angle: a.angle + (b.angle - a.angle) * s,
            rate: a.rate + (b.rate - a.rate) * s,
            accel: a.accel + (b.accel - a.accel) * s,
        }
    }
}

impl Plant {
    /// Validates `cfg` and derives the plant's constants.
    ///
    /// ```
    /// use rorag_plant::{Plant, PlantConfig, PlantInput, ThighKinematics};
    ///
    /// let plant = Plant::new(&PlantConfig::default()).unwrap();
    /// // Shank pendulum about the knee: 2 pi sqrt(I_k / (m g r)) = 1.23 s.
    /// assert!((plant.pendulum_period_s() - 1.233).abs() < 0.001);
    ///
    /// let mut state = plant.initial_state(30.0);
    /// let input = PlantInput { thigh: ThighKinematics::still(0.0), current_a: 0.0, ..Default::default() };
    /// let out = plant.step(&mut state, &input, 0.01);
    /// assert!(out.knee_deg < 30.0); // the flexed shank falls back towards straight
    ///
    /// let mut bad = PlantConfig::default();
    /// bad.damper.coil_time_constant_s = -1.0;
    /// let err = Plant::new(&bad).unwrap_err();
    /// assert_eq!(err.field, "damper.coil_time_constant_s");
    /// ```
    pub fn new(cfg: &PlantConfig) -> Result<Self, PlantConfigError> {
        cfg.validate()?;
        let s = &cfg.shank;
        Ok(Self {
            cfg: *cfg,
            inertia_knee_kg_m2: s.inertia_about_com_kg_m2
                + s.mass_kg * s.com_from_knee_m * s.com_from_knee_m,
            mass_r_kg_m: s.mass_kg * s.com_from_knee_m,
            extension_rad: cfg.stops.extension_deg * DEG,
            flexion_rad: cfg.stops.flexion_deg * DEG,
            body_weight_n: cfg.body.mass_kg * cfg.gravity_m_s2,
            gait_mean_rad: cfg.body.gait_thigh_mean_deg * DEG,
            gait_amplitude_rad: cfg.body.gait_thigh_amplitude_deg * DEG,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    /// Moment of inertia of shank + foot about the knee, `I_c + m r^2`,
    /// kg m^2.
    pub fn inertia_about_knee_kg_m2(&self) -> f64 {
        self.inertia_knee_kg_m2
    }

    /// Small-angle period of the free shank pendulum under gravity (hip
    /// and thigh still, damper and assist off), s: `2 pi sqrt(I_k / (m g r))`;
    /// infinite without gravity.
    pub fn pendulum_period_s(&self) -> f64 {
        let k = self.mass_r_kg_m * self.cfg.gravity_m_s2;
        if k > 0.0 {
            2.0 * PI * libm::sqrt(self.inertia_knee_kg_m2 / k)
        } else {
            f64::INFINITY
        }
    }

    /// The knee at rest at `knee_deg` (clamped between the stops; NaN: the
    /// extension stop), coil off, no thigh sample yet.
    pub fn initial_state(&self, knee_deg: f64) -> PlantState {
        let knee = if knee_deg.is_finite() {
            (knee_deg * DEG).clamp(self.extension_rad, self.flexion_rad)
        } else {
            self.extension_rad
        };
        PlantState {
            knee_rad: knee,
            knee_rate_rad_s: 0.0,
            command_a: 0.0,
            effective_current_a: 0.0,
            thigh: ThighKinematics::still(0.0),
            thigh_valid: false,
            load_fraction: 0.0,
            damper_torque_nm: 0.0,
            stuck: false,
            rocker: Rocker::default(),
        }
    }

    /// As [`Plant::initial_state`], with the coil already settled at
    /// `current_a` (clamped to the driver's range; NaN: 0 A).
    pub fn initial_state_with_current(&self, knee_deg: f64, current_a: f64) -> PlantState {
        let i = clamp_current(current_a, self.cfg.damper.max_current_a);
        PlantState {
            command_a: i,
            effective_current_a: i,
            ..self.initial_state(knee_deg)
        }
    }

    /// Mechanical energy of the shank with the hip and thigh still at
    /// `thigh_deg`, J: `I_k omega^2 / 2 + m g r (1 - cos phi)` plus the
    /// extension-assist spring's energy. It cannot grow while the thigh is
    /// still and no load acts (the damper and the stops only dissipate).
    pub fn shank_energy_j(&self, state: &PlantState, thigh_deg: f64) -> f64 {
        let phi = thigh_deg * DEG - state.knee_rad;
        let stops = &self.cfg.stops;
        let x = (state.knee_rad - self.extension_rad).max(0.0);
        0.5 * self.inertia_knee_kg_m2 * state.knee_rate_rad_s * state.knee_rate_rad_s
            + self.mass_r_kg_m * self.cfg.gravity_m_s2 * (1.0 - libm::cos(phi))
            + stops.assist_preload_nm * x
            + 0.5 * stops.assist_stiffness_nm_per_rad * x * x
    }

    /// Advances `state` by `dt_s` under `input`; never fails, never panics,
    /// allocates nothing, and does at most [`MAX_SUB_STEPS`] fixed sub-steps.
    ///
    /// A non-finite or non-positive `dt_s` advances no time (the inputs are
    /// still taken in). See [`PlantInput`] for how each input is sanitised.
    pub fn step(&self, state: &mut PlantState, input: &PlantInput, dt_s: f64) -> PlantOutput {
        let thigh_end = if input.thigh.is_finite() {
            clamp_thigh(&input.thigh)
        } else {
            state.thigh
        };
        let thigh_start = if state.thigh_valid {
            state.thigh
        } else {
            thigh_end
        };
        if input.thigh.is_finite() {
            state.thigh_valid = true;
        }
        if input.current_a.is_finite() {
            state.command_a = clamp_current(input.current_a, self.cfg.damper.max_current_a);
        }
        let fraction = |f: f64| {
            if f.is_finite() {
                f.clamp(0.0, 3.0)
            } else {
                state.load_fraction
            }
        };
        let (load_fraction, pre_swing) = match (self.cfg.variant, input.contact) {
            (PlantVariant::Bench, _) | (_, Contact::Swing) => (0.0, false),
            (_, Contact::Stance) => (1.0, false),
            (_, Contact::Load { fraction: f }) => (fraction(f), false),
            (_, Contact::PreSwing { fraction: f }) => (fraction(f), true),
        };
        state.load_fraction = load_fraction;

        let max_h = self.cfg.max_sub_step_s;
        let max_dt = max_h * f64::from(MAX_SUB_STEPS);
        let (dt, dt_clamped) = if dt_s.is_finite() && dt_s > 0.0 {
            if dt_s > max_dt {
                (max_dt, true)
            } else {
                (dt_s, false)
            }
        } else {
            (0.0, false)
        };
        // `as` saturates; the clamp keeps n within [1, MAX_SUB_STEPS].
        let n = if dt > 0.0 {
            (libm::ceil(dt / max_h) as u32).clamp(1, MAX_SUB_STEPS)
        } else {
            0
        };
        self.update_rocker(state, pre_swing, &thigh_start, dt);
        let mut events = StepEvents::default();
        if n > 0 {
            let h = dt / f64::from(n);
            let tau = self.cfg.damper.coil_time_constant_s;
            let coil_half = if tau > 0.0 {
                libm::exp(-0.5 * h / tau)
            } else {
                0.0
            };
            let k = StepConstants {
                h,
                command_a: state.command_a,
                coil_half,
                coil_full: coil_half * coil_half,
                load_fraction: state.load_fraction,
                traction: self.traction_constants(state),
            };
            let t0 = ThighRad::from_deg(&thigh_start);
            let t1 = ThighRad::from_deg(&thigh_end);
            for j in 0..n {
                let s = (f64::from(j) + 0.5) / f64::from(n);
                let thigh = ThighRad::lerp(&t0, &t1, s);
                self.sub_step(state, &k, &thigh, &mut events);
            }
        }
        state.thigh = thigh_end;
        self.output(state, &thigh_end, &events, dt_clamped)
    }

    /// One leapfrog sub-step (see the type's docs).
    fn sub_step(
        &self,
        st: &mut PlantState,
        k: &StepConstants,
        thigh: &ThighRad,
        events: &mut StepEvents,
    ) {
        let h = k.h;
        let i_k = self.inertia_knee_kg_m2;
        let damper = &self.cfg.damper;
        let eps = 1.0e-12;
        let at_extension_before = st.knee_rad <= self.extension_rad + eps;
        let at_flexion_before = st.knee_rad >= self.flexion_rad - eps;

        // Coil: exact first-order response to the held command; the damper
        // uses the current at the sub-step's midpoint.
        let i_mid = k.command_a + (st.effective_current_a - k.command_a) * k.coil_half;
        st.effective_current_a = k.command_a + (st.effective_current_a - k.command_a) * k.coil_full;

        let theta_half = st.knee_rad + 0.5 * h * st.knee_rate_rad_s;
        let torque_other = self.torque_other_nm(theta_half, thigh, k.load_fraction)
            + self.forefoot_torque_nm(st, k, theta_half, thigh);
        let alpha_free = thigh.accel + torque_other / i_k;
        let omega_free = st.knee_rate_rad_s + h * alpha_free;

        // Damper, backward Euler on the set-valued Bingham law. A knee
        // resting on a stop and pushed into it is held by the stop, not the
        // damper (which then carries no torque).
        let coulomb = h * damper.yield_torque_nm(i_mid) / i_k;
        let viscous = damper.viscous_nm_s_per_rad(i_mid);
        let pressed =
            (at_extension_before && omega_free <= 0.0) || (at_flexion_before && omega_free >= 0.0);
        let (mut omega, stuck) = if pressed {
            (omega_free, false)
        } else if libm::fabs(omega_free) <= coulomb {
            (0.0, true)
        } else {
            let sign = if omega_free > 0.0 { 1.0 } else { -1.0 };
            (
                (omega_free - sign * coulomb) / (1.0 + h * viscous / i_k),
                false,
            )
        };
        st.damper_torque_nm = if pressed {
            0.0
        } else {
            i_k * (omega - omega_free) / h
        };
        st.stuck = stuck;
        omega = omega.clamp(-MAX_KNEE_RATE_RAD_S, MAX_KNEE_RATE_RAD_S);

        let mut theta = theta_half + 0.5 * h * omega;
        let e = self.cfg.stops.restitution;
        if theta < self.extension_rad {
            theta = self.extension_rad;
            if omega < 0.0 {
                if at_extension_before {
                    omega = 0.0;
                } else {
                    events.extension_impact_rad_s = events.extension_impact_rad_s.max(-omega);
                    omega *= -e;
                }
            }
        } else if theta > self.flexion_rad {
            theta = self.flexion_rad;
            if omega > 0.0 {
                if at_flexion_before {
                    omega = 0.0;
                } else {
                    events.flexion_impact_rad_s = events.flexion_impact_rad_s.max(omega);
                    omega *= -e;
                }
            }
        }
        st.knee_rad = theta;
        st.knee_rate_rad_s = omega;
    }
}

#[cfg(test)]
mod tests;

mod io;
mod loads;
mod rocker;

use io::clamp_thigh;
use rocker::Rocker;

pub use io::{PlantInput, PlantOutput};
