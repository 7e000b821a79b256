//! Plant configuration: every physical parameter, its unit, its default and
//! where the default comes from. Full derivations: `docs/PLANT.md`.
//!
//! Each struct reads from a TOML table with `serde(default,
//! deny_unknown_fields)`: a missing field takes its default, a misspelt one
//! is refused. [`crate::Plant::new`] validates the whole set once.

use crate::error::{PlantConfigError, above_within, within};
use crate::forefoot::ForefootConfig;
use rorag_core::mr_damper::BinghamModel;

/// Which test rig the plant reproduces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum PlantVariant {
    /// The paper's motion platform: the thigh simulator rotates about a hip
    /// pivot fixed in the lab; the foot never touches ground.
    #[default]
    Bench,
    /// Walking: the hip rises and falls with a simple gait model and, while
    /// the foot is in contact, body weight acts along the ankle-hip line.
    Walk,
}

/// Prosthetic shank + foot (+ shoe), one rigid body hinged at the knee.
///
/// Defaults (derivation in `docs/PLANT.md`, "Parameters"):
/// - `mass_kg` 2.5: Hale 1990 (Prosthetics and Orthotics International
///   14:125-135) studies prosthetic shank loads of 1.3-3.4 kg; 2.5 kg is an
///   MR knee's lower half (~1 kg), pylon and adapters (~0.4 kg), foot and
///   shoe (~1.1 kg), and about 55 % of the intact leg + foot (Winter 2009,
///   Biomechanics and Motor Control of Human Movement, Table 4.1: 0.061 of
///   body mass = 4.6 kg at 75 kg).
/// - `length_m` 0.43, knee axis to ankle: Winter 2009 (after Drillis &
///   Contini 1966) leg = 0.246 H, 0.430 m at H = 1.75 m; de Leva 1996
///   (J. Biomech. 29(9):1223-1230) male shank 0.434 m.
/// - `com_from_knee_m` 0.25: Winter's leg + foot centre of mass lies 0.606 of
///   the leg length below the knee (0.26 m); a prosthesis carries part of
///   its mass in the knee mechanism, so slightly more proximal.
/// - `inertia_about_com_kg_m2` 0.080: Winter's leg + foot radius of
///   gyration about the centre of mass, 0.416 of the leg length (0.179 m),
///   applied to 2.5 kg: 2.5 * 0.179^2.
///
/// Inertia about the knee `I_k = I_c + m r^2` = 0.236 kg m^2; small-angle
/// pendulum period `2 pi sqrt(I_k / (m g r))` = 1.23 s.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ShankConfig {
    /// Mass `m` of shank + foot, kg.
    pub mass_kg: f64,
    /// Knee axis to ankle `L_s`, m: where the ground reaction acts in
    /// [`PlantVariant::Walk`].
    pub length_m: f64,
    /// Knee axis to the centre of mass `r`, m, along the shank axis.
    pub com_from_knee_m: f64,
    /// Sagittal moment of inertia about the centre of mass `I_c`, kg m^2.
    pub inertia_about_com_kg_m2: f64,
}

impl Default for ShankConfig {
    fn default() -> Self {
        Self {
            mass_kg: 2.5,
            length_m: 0.43,
            com_from_knee_m: 0.25,
            inertia_about_com_kg_m2: 0.080,
        }
    }
}

/// Bingham MR damper at the knee and its coil.
///
/// ```text
/// tau_damper = -( tau_y(i_eff) sgn(knee') + c(i_eff) knee' )      [N m, flexion +]
/// tau_y(i)   = tau_y0 + (tau_y,max - tau_y0) tanh(i / i_s) / tanh(i_max / i_s)
/// c(i)       = c0 + c1 i                                           [N m s / rad]
/// i_eff'     = (i_cmd - i_eff) / coil_time_constant_s
/// ```
///
/// At `knee' = 0` the yield term is set-valued: the damper holds any torque
/// up to `tau_y` (stick), see [`crate::Plant`].
///
/// Defaults:
/// - `max_current_a` 2.0: LORD RD-8040-1 product bulletin, 2 A intermittent
///   (1 A continuous); also the core's `damper.i_max_a`.
/// - `yield_torque_max_nm` 50 at 2 A: above the stance knee moment of level
///   walking, of order 0.5 N m/kg, i.e. ~40 N m at 75 kg (Winter 2009,
///   normative knee moments), as MR prosthetic knees are sized (Herr &
///   Wilkenfeld 2003, "User-adaptive control of a magnetorheological
///   prosthetic knee", Industrial Robot 30(1):42-55). It holds full body
///   weight on a knee flexed up to ~18 deg (`docs/PLANT.md`).
/// - `yield_torque_off_nm` 0.5: off-state seal and bearing friction plus the
///   fluid's residual; low so the shank swings freely at 0 A (a 100:1
///   turn-down, within what MR brakes reach: Carlson & Jolly 2000, "MR
///   fluid, foam and elastomer devices", Mechatronics 10:555-569).
/// - `saturation_current_a` 1.5: yield stress rises about linearly with
///   field and saturates with the iron (Carlson & Jolly 2000); with 1.5 A,
///   1 A gives 67 % of the 2 A yield torque.
/// - `viscous_off_nm_s_per_rad` 0.2 and `viscous_per_amp_nm_s_per_rad_a`
///   0.5: post-yield viscosity growing linearly with the input as in Spencer,
///   Dyke, Sain & Carlson 1997 ("Phenomenological model for
///   magnetorheological dampers", J. Eng. Mech. 123(3):230-238); small:
///   1.2 N m s/rad at 2 A adds ~7 N m at a peak swing speed of 6 rad/s.
///   Sanity check against Driessen et al. 2023 (LegSim), whose viscous knee
///   uses 20 N m s/rad in stance, 50 near the swing-flexion limit and 200 at
///   end of extension: this damper's equivalent `tau / knee'` at 1 rad/s is
///   19 N m s/rad at 0.5 A and 51 at 2 A; 200 at 0.25 rad/s and 2 A.
/// - `coil_time_constant_s` 0.015: LORD RD-8040-1, response time < 15 ms;
///   also the core's default.
/// - `coil_resistance_ohm` 5: LORD RD-8040-1, 5 ohm at ambient temperature;
///   coil power `i^2 R` = 20 W at 2 A.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct MrDamperConfig {
    /// `tau_y0`: yield torque at zero current, N m.
    pub yield_torque_off_nm: f64,
    /// `tau_y,max`: yield torque at `max_current_a`, N m.
    pub yield_torque_max_nm: f64,
    /// `i_s`: current scale of the yield torque's saturation, A.
    pub saturation_current_a: f64,
    /// `c0`: post-yield viscous coefficient at zero current, N m s/rad.
    pub viscous_off_nm_s_per_rad: f64,
    /// `c1`: growth of the viscous coefficient per ampere, N m s/(rad A).
    pub viscous_per_amp_nm_s_per_rad_a: f64,
    /// `i_max`: the driver's largest current, A; commands are clamped to
    /// `[0, i_max]`.
    pub max_current_a: f64,
    /// Coil time constant (L/R), s; 0 = the effective current follows the
    /// command at once.
    pub coil_time_constant_s: f64,
    /// Coil resistance `R`, ohm: `coil_power_w = i_eff^2 R`.
    pub coil_resistance_ohm: f64,
}

impl Default for MrDamperConfig {
    fn default() -> Self {
        // The torque law's numbers are the core's defaults (their sources
        // are there): the controller's model and the simulated damper agree
        // unless a config says otherwise.
        let m = BinghamModel::default();
        Self {
            yield_torque_off_nm: m.yield_torque_off_nm,
            yield_torque_max_nm: m.yield_torque_max_nm,
            saturation_current_a: m.saturation_current_a,
            viscous_off_nm_s_per_rad: m.viscous_off_nm_s_per_rad,
            viscous_per_amp_nm_s_per_rad_a: m.viscous_per_amp_nm_s_per_rad_a,
            max_current_a: m.max_current_a,
            coil_time_constant_s: 0.015,
            coil_resistance_ohm: 5.0,
        }
    }
}

impl MrDamperConfig {
    /// A damper that does nothing (every torque and viscosity 0): for
    /// checking the bare pendulum.
    pub fn off() -> Self {
        Self {
            yield_torque_off_nm: 0.0,
            yield_torque_max_nm: 0.0,
            viscous_off_nm_s_per_rad: 0.0,
            viscous_per_amp_nm_s_per_rad_a: 0.0,
            ..Self::default()
        }
    }

    /// The damper's torque law: the core's Bingham model
    /// ([`rorag_core::mr_damper::BinghamModel`]) with this damper's numbers,
    /// so the plant applies the very formula the damper law inverts.
    pub fn model(&self) -> BinghamModel {
        BinghamModel {
            yield_torque_off_nm: self.yield_torque_off_nm,
            yield_torque_max_nm: self.yield_torque_max_nm,
            saturation_current_a: self.saturation_current_a,
            viscous_off_nm_s_per_rad: self.viscous_off_nm_s_per_rad,
            viscous_per_amp_nm_s_per_rad_a: self.viscous_per_amp_nm_s_per_rad_a,
            max_current_a: self.max_current_a,
        }
    }

    /// Yield torque `tau_y(i)`, N m, for a current clamped to
    /// `[0, max_current_a]` (a NaN current counts as 0 A).
    pub fn yield_torque_nm(&self, current_a: f64) -> f64 {
        self.model().yield_torque_nm(current_a)
    }

    /// Post-yield viscous coefficient `c(i)`, N m s/rad, for a current clamped
    /// to `[0, max_current_a]` (a NaN current counts as 0 A).
    pub fn viscous_nm_s_per_rad(&self, current_a: f64) -> f64 {
        self.model().viscous_nm_s_per_rad(current_a)
    }

    /// Bingham torque while slipping, N m, flexion positive:
    /// `-(tau_y sgn(rate) + c rate)`; 0 at exactly zero rate (where the
    /// real damper holds whatever torque up to `tau_y` is applied).
    pub fn slip_torque_nm(&self, current_a: f64, knee_rate_rad_s: f64) -> f64 {
        self.model().slip_torque_nm(current_a, knee_rate_rad_s)
    }

    fn validate(&self) -> Result<(), PlantConfigError> {
        within(
            "damper.yield_torque_off_nm",
            self.yield_torque_off_nm,
            0.0,
            1000.0,
        )?;
        within(
            "damper.yield_torque_max_nm",
            self.yield_torque_max_nm,
            self.yield_torque_off_nm,
            1000.0,
        )?;
        above_within(
            "damper.saturation_current_a",
            self.saturation_current_a,
            0.0,
            100.0,
        )?;
        within(
            "damper.viscous_off_nm_s_per_rad",
            self.viscous_off_nm_s_per_rad,
            0.0,
            1000.0,
        )?;
        within(
            "damper.viscous_per_amp_nm_s_per_rad_a",
            self.viscous_per_amp_nm_s_per_rad_a,
            0.0,
            1000.0,
        )?;
        above_within(
            "damper.max_current_a",
            self.max_current_a,
            0.0,
            rorag_core::mr_damper::MAX_COIL_CURRENT_A,
        )?;
        within(
            "damper.coil_time_constant_s",
            self.coil_time_constant_s,
            0.0,
            1.0,
        )?;
        within(
            "damper.coil_resistance_ohm",
            self.coil_resistance_ohm,
            0.0,
            1000.0,
        )
    }
}

/// A current within the driver's range `[0, max]`; NaN maps to 0.
pub(crate) fn clamp_current(current_a: f64, max_current_a: f64) -> f64 {
    if current_a > 0.0 {
        if current_a < max_current_a {
            current_a
        } else {
            max_current_a
        }
    } else {
        0.0
    }
}

/// Knee end stops and the extension-assist spring.
///
/// Both stops are rigid, unilateral constraints with Newton's impact law:
/// a knee that reaches a stop is put on it, its rate reversed and scaled by
/// `restitution` (0 = perfectly inelastic); while pressed it stays there,
/// the stop taking whatever torque pushes it in. There is no penetration.
///
/// Extension assist, flexion positive, for `knee > extension_deg`:
/// `tau_assist = -(assist_preload_nm + assist_stiffness_nm_per_rad * (knee - extension))`.
///
/// Defaults:
/// - `extension_deg` 0: the hyperextension stop of a prosthetic knee at
///   full extension.
/// - `flexion_deg` 130: prosthetic knees stop at 120-140 deg; walking needs
///   about 65 deg in swing (Winter 2009).
/// - `restitution` 0: the extension bumper absorbs the terminal impact; the
///   reported impact speed does not depend on it.
/// - assist 0 (none): extension-assist springs are common in mechanical
///   knees (Radcliffe 1977, "The Knud Jansen lecture: above-knee
///   prosthetics", Prosthetics and Orthotics International 1:146-160) but
///   an MR knee does not need one; set it to study one.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct StopConfig {
    /// Hyperextension stop, deg (knee angle, flexion positive).
    pub extension_deg: f64,
    /// Flexion stop, deg.
    pub flexion_deg: f64,
    /// Coefficient of restitution of both stops, in `[0, 1]`.
    pub restitution: f64,
    /// Extension-assist torque at the extension stop, N m (>= 0).
    pub assist_preload_nm: f64,
    /// Extension-assist stiffness, N m/rad (>= 0).
    pub assist_stiffness_nm_per_rad: f64,
}

impl Default for StopConfig {
    fn default() -> Self {
        Self {
            extension_deg: 0.0,
            flexion_deg: 130.0,
            restitution: 0.0,
            assist_preload_nm: 0.0,
            assist_stiffness_nm_per_rad: 0.0,
        }
    }
}

impl StopConfig {
    fn validate(&self) -> Result<(), PlantConfigError> {
        within("stops.extension_deg", self.extension_deg, -30.0, 30.0)?;
        within(
            "stops.flexion_deg",
            self.flexion_deg,
            self.extension_deg + 10.0,
            175.0,
        )?;
        within("stops.restitution", self.restitution, 0.0, 1.0)?;
        within(
            "stops.assist_preload_nm",
            self.assist_preload_nm,
            0.0,
            100.0,
        )?;
        within(
            "stops.assist_stiffness_nm_per_rad",
            self.assist_stiffness_nm_per_rad,
            0.0,
            1000.0,
        )
    }
}

/// The wearer, for [`PlantVariant::Walk`]: body weight on the foot in
/// stance and the hip's vertical motion.
///
/// Hip model (`docs/PLANT.md`, "Walk"): the hip moves forward at constant
/// speed and vertically as
///
/// ```text
/// y_hip = A (1 - 2 s^2),   s = (thigh - gait_thigh_mean) / gait_thigh_amplitude
/// ```
///
/// which, for a thigh swinging sinusoidally about its mean, is `A cos 2wt`:
/// lowest in double support (thigh at either extreme), highest in mid
/// stance and mid swing, twice per stride, as Saunders, Inman & Eberhart
/// 1953 ("The major determinants in normal and pathological gait", J. Bone
/// Joint Surg. 35-A:543-558) describe the pelvis.
///
/// Defaults:
/// - `mass_kg` 75: an adult; the stance load is `load_fraction * mass * g`.
/// - `hip_vertical_amplitude_m` 0.02: 4 cm peak to peak (Saunders et al.
///   1953: about 4-5 cm at natural speed).
/// - `gait_thigh_mean_deg` 7.5 and `gait_thigh_amplitude_deg` 17.5: the
///   thigh inclination of level walking spans about -10 deg (terminal
///   stance) to +25 deg (terminal swing) (Winter 2009). A tool playing a
///   recorded walk sets both from that walk's thigh instead
///   (`rorag_analysis::closed_loop::plant_config_for_walk`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct BodyConfig {
    /// Body mass, kg.
    pub mass_kg: f64,
    /// Amplitude `A` of the hip's vertical motion, m (0 = hip level).
    pub hip_vertical_amplitude_m: f64,
    /// Mean thigh angle of the gait model, deg.
    pub gait_thigh_mean_deg: f64,
    /// Thigh swing amplitude (half the peak-to-peak) of the gait model, deg.
    pub gait_thigh_amplitude_deg: f64,
}

impl Default for BodyConfig {
    fn default() -> Self {
        Self {
            mass_kg: 75.0,
            hip_vertical_amplitude_m: 0.02,
            gait_thigh_mean_deg: 7.5,
            gait_thigh_amplitude_deg: 17.5,
        }
    }
}

impl BodyConfig {
    fn validate(&self) -> Result<(), PlantConfigError> {
        above_within("body.mass_kg", self.mass_kg, 0.0, 500.0)?;
        within(
            "body.hip_vertical_amplitude_m",
            self.hip_vertical_amplitude_m,
            0.0,
            0.2,
        )?;
        within(
            "body.gait_thigh_mean_deg",
            self.gait_thigh_mean_deg,
            -90.0,
            90.0,
        )?;
        within(
            "body.gait_thigh_amplitude_deg",
            self.gait_thigh_amplitude_deg,
            1.0,
            90.0,
        )
    }
}

/// Complete plant configuration (a `[plant]` TOML table).
///
/// Defaults:
/// - `thigh_length_m` 0.43, hip joint centre to knee axis: Winter 2009
///   (after Drillis & Contini 1966) thigh = 0.245 H, 0.429 m at H = 1.75 m;
///   de Leva 1996 male thigh 0.422 m.
/// - `gravity_m_s2` 9.81.
/// - `max_sub_step_s` 0.0005: the integrator's largest internal step. The
///   fastest dynamics are the loaded knee's buckling (growth rate
///   `sqrt(F L_t L_s / (ell I_k))` ~ 26 1/s) and the shank pendulum
///   (5 rad/s); 0.5 ms keeps `w h` below 0.015, where the leapfrog
///   scheme's relative period error `(w h)^2 / 24` is below 1e-5
///   (`docs/PLANT.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct PlantConfig {
    /// Bench (fixed hip) or walk (moving hip, stance load).
    pub variant: PlantVariant,
    /// Shank + foot.
    pub shank: ShankConfig,
    /// Hip to knee `L_t`, m.
    pub thigh_length_m: f64,
    /// MR damper and coil.
    pub damper: MrDamperConfig,
    /// End stops and extension assist.
    pub stops: StopConfig,
    /// Wearer (walk variant only).
    pub body: BodyConfig,
    /// The forefoot in pre-swing (walk variant only).
    pub forefoot: ForefootConfig,
    /// Gravitational acceleration, m/s^2.
    pub gravity_m_s2: f64,
    /// Largest internal integration step, s.
    pub max_sub_step_s: f64,
}

/// Default thigh length, m (see [`PlantConfig`]).
pub const THIGH_LENGTH_M: f64 = 0.43;
/// Default gravitational acceleration, m/s^2.
pub const GRAVITY_M_S2: f64 = 9.81;
/// Default largest internal step, s (see [`PlantConfig`]).
pub const MAX_SUB_STEP_S: f64 = 0.0005;

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            variant: PlantVariant::default(),
            shank: ShankConfig::default(),
            thigh_length_m: THIGH_LENGTH_M,
            damper: MrDamperConfig::default(),
            stops: StopConfig::default(),
            body: BodyConfig::default(),
            forefoot: ForefootConfig::default(),
            gravity_m_s2: GRAVITY_M_S2,
            max_sub_step_s: MAX_SUB_STEP_S,
        }
    }
}

impl PlantConfig {
    /// Checks every field; the error names the first one refused.
    pub fn validate(&self) -> Result<(), PlantConfigError> {
        let s = &self.shank;
        above_within("shank.mass_kg", s.mass_kg, 0.0, 50.0)?;
        above_within("shank.length_m", s.length_m, 0.0, 1.5)?;
        above_within("shank.com_from_knee_m", s.com_from_knee_m, 0.0, s.length_m)?;
        above_within(
            "shank.inertia_about_com_kg_m2",
            s.inertia_about_com_kg_m2,
            0.0,
            10.0,
        )?;
        above_within("thigh_length_m", self.thigh_length_m, 0.0, 1.5)?;
        self.damper.validate()?;
        self.stops.validate()?;
        self.body.validate()?;
        self.forefoot.validate()?;
        within("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
        above_within("max_sub_step_s", self.max_sub_step_s, 0.0, 0.01)
    }
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;
