//! The `[damper]` settings (docs/MODEL.md §6): which law chooses the coil
//! current while the wearer walks ([`crate::damper_law`]), the current
//! limits, the safe and standing currents, the coil's time constant, the
//! damper's torque model ([`crate::mr_damper::BinghamModel`]) and what each
//! law reads.
//!
//! Safe state (stale sensor, rejected-input burst, missing knee angle):
//! `i = i_safe`, a constant stance-stable damping, at once. Standing
//! ([`crate::GaitState::Standing`]): `i = i_stand >= i_safe`, the knee held.
//!
//! # Slew limit
//!
//! An MR damper's coil is an inductance: its current (and the fluid's yield
//! stress) follows a command with a time constant `tau` of about 10-30 ms
//! (LORD RD-8040-1 product bulletin: response time < 15 ms; the rotary MR
//! knee dampers in the literature report 10-30 ms). A command that falls
//! faster than the coil can follow only heats the coil and the driver, so a
//! law's falling command is limited to the rate at which a first-order coil
//! of time constant `tau` crosses the full range:
//!
//! ```text
//! slew = (i_max - i_min) / tau                                 [A/s]
//! i[n] = max(i_wanted, i[n-1] - slew dt)                       (a rise is at once)
//! ```
//!
//! (`coil_time_constant_s` = 0 disables the limit.) **Safety first:** a
//! rising command, the safe-state current and the standing current are
//! commanded at once, never slew-limited (the coil then rises as fast as it
//! physically can): the knee is held at once and let go at the rate the
//! coil allows.

use crate::error::{ConfigError, Reason, finite, positive, within};
use crate::mr_damper::{BinghamFields, BinghamModel, MAX_COIL_CURRENT_A};

/// The law that chooses the current while the wearer walks
/// ([`crate::damper_law`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum DamperLaw {
    /// Held while loaded, tracking `knee_ref` while not (the default).
    #[default]
    Rorag,
    /// One constant current.
    Passive,
    /// Finite-state variable damping.
    Fsm,
}

impl DamperLaw {
    /// Every law, the default first.
    pub const ALL: [DamperLaw; 3] = [DamperLaw::Rorag, DamperLaw::Passive, DamperLaw::Fsm];

    /// The name used in config files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            DamperLaw::Rorag => "rorag",
            DamperLaw::Passive => "passive",
            DamperLaw::Fsm => "fsm",
        }
    }

    /// The law of a name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.name() == name)
    }
}

/// Default coil time constant, s: LORD RD-8040-1 product bulletin, response
/// time < 15 ms (MR coils: about 10-30 ms).
pub const COIL_TIME_CONSTANT_S: f64 = 0.015;

/// MR-damper settings and what the damper laws read (module docs).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct DamperConfig {
    /// The law that chooses the current while the wearer walks.
    pub law: DamperLaw,
    /// Smallest coil current, A.
    pub i_min_a: f64,
    /// Largest coil current, A; also the damper model's `i_max`, at which
    /// its yield torque is `yield_torque_max_nm`.
    pub i_max_a: f64,
    /// Safe-state current (stance-stable damping), A.
    pub i_safe_a: f64,
    /// Standing current (the knee held while the wearer stands), A; within
    /// `[i_safe_a, i_max_a]`. Absent: `i_safe_a`.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub i_stand_a: Option<f64>,
    /// Coil time constant `tau`, s: a law's falling command moves by at most
    /// `(i_max - i_min) / tau` per second (module docs); the `rorag` law's
    /// bandwidth follows from it. 0 = no limit. Default 0.015 s.
    pub coil_time_constant_s: f64,
    /// `tau_y0`: the damper's yield torque at zero current, N m.
    pub yield_torque_off_nm: f64,
    /// `tau_y,max`: its yield torque at `i_max_a`, N m.
    pub yield_torque_max_nm: f64,
    /// `i_s`: current scale of the yield torque's saturation, A.
    pub saturation_current_a: f64,
    /// `c0`: post-yield viscous coefficient at zero current, N m s/rad.
    pub viscous_off_nm_s_per_rad: f64,
    /// `c1`: growth of the viscous coefficient per ampere, N m s/(rad A).
    pub viscous_per_amp_nm_s_per_rad_a: f64,
    /// Shank and foot inertia about the knee, kg m^2 (`rorag` law). Default
    /// 0.236: a 2.5 kg prosthetic shank and foot (Hale 1990, "Analysis of
    /// the swing phase dynamics and muscular effort of the above-knee
    /// amputee for varying prosthetic shank loads", Prosthetics and
    /// Orthotics International 14:125-135: 1.3-3.4 kg), centre of mass
    /// 0.25 m below the knee, 0.080 kg m^2 about it (docs/PLANT.md):
    /// `0.080 + 2.5 * 0.25^2`.
    pub shank_inertia_kg_m2: f64,
    /// Shank and foot first moment about the knee `m r`, kg m (`rorag`
    /// law's swing-flexion stop: the gravity and swing it counts). Default
    /// 0.625: the same 2.5 kg at 0.25 m.
    pub shank_moment_kg_m: f64,
    /// Hip joint centre to knee axis, m (`rorag` law's swing-flexion stop:
    /// the knee's circle about the hip). Default 0.43: the thigh segment,
    /// 0.245 of body height (Winter 2009, Biomechanics and Motor Control of
    /// Human Movement, 4th ed., Fig. 4.1, after Drillis & Contini 1966) at
    /// 1.75 m.
    pub thigh_length_m: f64,
    /// Current while the leg is loaded (`rorag` law), A; absent: `i_max_a`.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub stance_current_a: Option<f64>,
    /// Axial load above which the leg counts as loaded, N (when the sample
    /// carries one); unloaded again below half of it. Default 150 N, 20 % of
    /// a 75 kg wearer's weight: above a swinging shank's own pull (its weight
    /// and centripetal force, under 60 N) and well below the stance load.
    pub load_on_n: f64,
    /// Gait phase from which a thigh swinging forward releases the knee
    /// (thigh only), stride fraction from heel strike. Default 0.3: the end
    /// of mid-stance (Perry & Burnfield 2010, Gait Analysis: Normal and
    /// Pathological Function, 2nd ed.); the thigh moves backward until its
    /// peak extension in terminal stance, so the release waits for that.
    pub release_phase: f64,
    /// `passive` law: its constant current, A.
    pub passive_current_a: f64,
    /// `fsm` law: stance current, A.
    pub fsm_stance_current_a: f64,
    /// `fsm` law: knee angle above which swing flexion is damped, deg.
    pub fsm_flexion_target_deg: f64,
    /// `fsm` law: current above the flexion target, A.
    pub fsm_flexion_current_a: f64,
    /// `fsm` law: knee angle below which swing extension is damped, deg.
    pub fsm_extension_target_deg: f64,
    /// `fsm` law: current below the extension target, A.
    pub fsm_extension_current_a: f64,
}

impl Default for DamperConfig {
    /// The damper of docs/PLANT.md: 50 N m of yield torque at 2 A, the
    /// `rorag` law, baselines at mid-range values until calibrated.
    fn default() -> Self {
        let m = BinghamModel::default();
        Self {
            law: DamperLaw::Rorag,
            i_min_a: 0.0,
            i_max_a: m.max_current_a,
            i_safe_a: 1.0,
            i_stand_a: None,
            coil_time_constant_s: COIL_TIME_CONSTANT_S,
            yield_torque_off_nm: m.yield_torque_off_nm,
            yield_torque_max_nm: m.yield_torque_max_nm,
            saturation_current_a: m.saturation_current_a,
            viscous_off_nm_s_per_rad: m.viscous_off_nm_s_per_rad,
            viscous_per_amp_nm_s_per_rad_a: m.viscous_per_amp_nm_s_per_rad_a,
            shank_inertia_kg_m2: 0.080 + 2.5 * 0.25 * 0.25,
            shank_moment_kg_m: 2.5 * 0.25,
            thigh_length_m: 0.43,
            stance_current_a: None,
            load_on_n: 150.0,
            release_phase: 0.3,
            // Baselines before calibration: mid-range constant damping; the
            // fsm's targets at a typical swing (60 deg peak, Winter 2009) and
            // terminal swing.
            passive_current_a: 0.5,
            fsm_stance_current_a: m.max_current_a,
            fsm_flexion_target_deg: 50.0,
            fsm_flexion_current_a: 1.0,
            fsm_extension_target_deg: 20.0,
            fsm_extension_current_a: 1.0,
        }
    }
}

impl DamperConfig {
    /// Validates the settings. Every current is within
    /// `[0, MAX_COIL_CURRENT_A]` (5 A; [`crate::mr_damper::MAX_COIL_CURRENT_A`]
    /// gives the datasheets), ordered `i_min <= i_safe <= i_stand <= i_max`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        within("damper.i_min_a", self.i_min_a, 0.0, MAX_COIL_CURRENT_A)?;
        finite("damper.i_max_a", self.i_max_a)?;
        within("damper.i_max_a", self.i_max_a, 0.0, MAX_COIL_CURRENT_A)?;
        finite("damper.i_safe_a", self.i_safe_a)?;
        if !(self.i_min_a < self.i_max_a) {
            return Err(ConfigError::new(
                "damper.i_max_a",
                self.i_max_a,
                Reason::CurrentOrder,
            ));
        }
        if !(self.i_min_a <= self.i_safe_a && self.i_safe_a <= self.i_max_a) {
            return Err(ConfigError::new(
                "damper.i_safe_a",
                self.i_safe_a,
                Reason::CurrentOrder,
            ));
        }
        if let Some(i_stand) = self.i_stand_a {
            within("damper.i_stand_a", i_stand, self.i_safe_a, self.i_max_a)?;
        }
        within(
            "damper.coil_time_constant_s",
            self.coil_time_constant_s,
            0.0,
            1.0,
        )?;
        self.model().validate(&BinghamFields::DAMPER)?;
        positive("damper.shank_inertia_kg_m2", self.shank_inertia_kg_m2)?;
        within(
            "damper.shank_inertia_kg_m2",
            self.shank_inertia_kg_m2,
            0.0,
            10.0,
        )?;
        positive("damper.shank_moment_kg_m", self.shank_moment_kg_m)?;
        within(
            "damper.shank_moment_kg_m",
            self.shank_moment_kg_m,
            0.0,
            10.0,
        )?;
        positive("damper.thigh_length_m", self.thigh_length_m)?;
        within("damper.thigh_length_m", self.thigh_length_m, 0.0, 1.5)?;
        if let Some(i) = self.stance_current_a {
            within("damper.stance_current_a", i, self.i_safe_a, self.i_max_a)?;
        }
        within("damper.load_on_n", self.load_on_n, 0.0, 5000.0)?;
        within("damper.release_phase", self.release_phase, 0.0, 1.0)?;
        self.validate_baselines()
    }

    /// The `passive` and `fsm` laws' settings.
    fn validate_baselines(&self) -> Result<(), ConfigError> {
        let (lo, hi) = (self.i_min_a, self.i_max_a);
        within("damper.passive_current_a", self.passive_current_a, lo, hi)?;
        within(
            "damper.fsm_stance_current_a",
            self.fsm_stance_current_a,
            lo,
            hi,
        )?;
        within(
            "damper.fsm_flexion_current_a",
            self.fsm_flexion_current_a,
            lo,
            hi,
        )?;
        within(
            "damper.fsm_extension_current_a",
            self.fsm_extension_current_a,
            lo,
            hi,
        )?;
        within(
            "damper.fsm_flexion_target_deg",
            self.fsm_flexion_target_deg,
            0.0,
            180.0,
        )?;
        within(
            "damper.fsm_extension_target_deg",
            self.fsm_extension_target_deg,
            0.0,
            180.0,
        )?;
        Ok(())
    }

    /// The damper's torque model (docs/MODEL.md §6).
    pub fn model(&self) -> BinghamModel {
        BinghamModel {
            yield_torque_off_nm: self.yield_torque_off_nm,
            yield_torque_max_nm: self.yield_torque_max_nm,
            saturation_current_a: self.saturation_current_a,
            viscous_off_nm_s_per_rad: self.viscous_off_nm_s_per_rad,
            viscous_per_amp_nm_s_per_rad_a: self.viscous_per_amp_nm_s_per_rad_a,
            max_current_a: self.i_max_a,
        }
    }

    /// Standing current, A: `i_stand_a`, else `i_safe_a`.
    pub fn stand_current_a(&self) -> f64 {
        self.i_stand_a.unwrap_or(self.i_safe_a)
    }

    /// The `rorag` law's current while the leg is loaded, A:
    /// `stance_current_a`, else `i_max_a`.
    pub fn loaded_current_a(&self) -> f64 {
        self.stance_current_a.unwrap_or(self.i_max_a)
    }

    /// Slew limit of a law's falling command, A/s (`+inf` when
    /// `coil_time_constant_s` is 0).
    pub fn slew_a_per_s(&self) -> f64 {
        if self.coil_time_constant_s > 0.0 {
            (self.i_max_a - self.i_min_a) / self.coil_time_constant_s
        } else {
            f64::INFINITY
        }
    }

    /// The command `wanted` after the slew limit, from the last command
    /// `previous` over `dt_s` (module docs): a rise passes at once, a fall
    /// by at most `slew dt`. Non-finite `previous` or a non-positive `dt_s`
    /// (the first sample) passes `wanted` through.
    pub fn slew_limited(&self, previous: f64, wanted: f64, dt_s: f64) -> f64 {
        let step = self.slew_a_per_s() * dt_s;
        if !(dt_s > 0.0) || !previous.is_finite() || !(step < f64::INFINITY) {
            return wanted;
        }
        if wanted < previous - step {
            previous - step
        } else {
            wanted
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Config files and the command line name the laws; a name selects its
    /// law and nothing else.
    #[test]
    fn every_law_is_found_by_its_own_name_only() {
        let names = ["rorag", "passive", "fsm"];
        for (law, name) in DamperLaw::ALL.into_iter().zip(names) {
            assert_eq!(law.name(), name);
            assert_eq!(DamperLaw::from_name(name), Some(law));
        }
        assert_eq!(DamperLaw::from_name("xyzzy"), None);
        assert_eq!(DamperLaw::from_name(""), None);
        assert_eq!(DamperLaw::from_name("Passive"), None);
    }

    /// The slew crosses the whole range `[i_min, i_max]` in one time
    /// constant, whatever `i_min`.
    #[test]
    fn the_slew_spans_the_range_from_i_min() {
        let cfg = DamperConfig {
            i_min_a: 0.5,
            ..DamperConfig::default()
        };
        assert_eq!(cfg.slew_a_per_s(), 1.5 / 0.015);
        let fell = cfg.slew_limited(2.0, 0.5, 0.003);
        assert!((fell - (2.0 - 0.3)).abs() < 1e-12, "{fell}");
    }

    /// The first sample (no interval) and a previous command that is not
    /// finite pass the wanted current through: nothing to limit from.
    #[test]
    fn without_an_interval_or_a_finite_previous_command_the_wanted_current_passes() {
        let cfg = DamperConfig::default();
        assert_eq!(cfg.slew_limited(1.0, 0.0, 0.0), 0.0, "no interval");
        assert_eq!(cfg.slew_limited(1.0, 0.0, -1e-3), 0.0, "a negative one");
        for previous in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert_eq!(cfg.slew_limited(previous, 1.0, 1e-3), 1.0, "{previous}");
        }
    }
}
