//! The MR damper's torque as a function of coil current and knee speed: the
//! Bingham model (docs/MODEL.md §6). One implementation for the damper law,
//! which inverts it to choose a current, and for the simulated knee of
//! `rorag-plant`, which applies it.
//!
//! ```text
//! tau_damper = -( tau_y(i) sgn(knee') + c(i) knee' )                  [N m, flexion +]
//! tau_y(i)   = tau_y0 + (tau_y,max - tau_y0) tanh(i / i_s) / tanh(i_max / i_s)
//! c(i)       = c0 + c1 i                                               [N m s / rad]
//! ```
//!
//! A damper only resists: its torque opposes the knee's motion, and at rest
//! it holds any torque up to `tau_y(i)` (the yield torque a purely viscous
//! model lacks, which is what holds a loaded knee still).
//!
//! Defaults (sources):
//! - `max_current_a` 2.0: LORD RD-8040-1 product bulletin, 2 A intermittent.
//! - `yield_torque_max_nm` 50 at 2 A: above the stance knee moment of level
//!   walking, of order 0.5 N m/kg, i.e. ~40 N m at 75 kg (Winter 2009,
//!   Biomechanics and Motor Control of Human Movement, normative knee
//!   moments), as MR prosthetic knees are sized (Herr & Wilkenfeld 2003,
//!   "User-adaptive control of a magnetorheological prosthetic knee",
//!   Industrial Robot 30(1):42-55).
//! - `yield_torque_off_nm` 0.5: off-state seal and bearing friction and the
//!   fluid's residual, a 100:1 turn-down (Carlson & Jolly 2000, "MR fluid,
//!   foam and elastomer devices", Mechatronics 10:555-569).
//! - `saturation_current_a` 1.5: yield stress rises about linearly with the
//!   field and saturates with the iron (Carlson & Jolly 2000).
//! - `viscous_off_nm_s_per_rad` 0.2, `viscous_per_amp_nm_s_per_rad_a` 0.5:
//!   post-yield viscosity growing linearly with the input (Spencer, Dyke,
//!   Sain & Carlson 1997, "Phenomenological model for magnetorheological
//!   dampers", J. Eng. Mech. 123(3):230-238).
//!
//! Sanity check against Driessen et al. 2023 (LegSim), whose viscous knee
//! uses 20 N m s/rad in stance, 50 near the swing-flexion limit and 200 at
//! the end of extension: this model's equivalent `tau / knee'` at 1 rad/s is
//! 19 N m s/rad at 0.5 A and 51 at 2 A, and 200 at 0.25 rad/s and 2 A.

use crate::error::{ConfigError, Reason, positive, within};

/// The largest coil current any configuration may command, A.
///
/// MR dampers of a prosthetic knee's size are 1-2 A parts: the LORD
/// RD-8040-1 damper (the short-stroke MR damper of knee prototypes; its
/// product bulletin gives a 2 A maximum input current, and the < 15 ms
/// response of [`crate::damper::COIL_TIME_CONSTANT_S`]). 5 A is 2.5 times
/// that rating: room for a stronger coil, while a unit slip (mA written
/// as A, `i_max_a = 1000`) or a runaway value is refused at load, never
/// commanded to a coil and its driver.
pub const MAX_COIL_CURRENT_A: f64 = 5.0;

/// Bingham MR-damper model (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct BinghamModel {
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
    /// `i_max`: the current at which `tau_y,max` is reached, A; currents
    /// are clamped to `[0, i_max]`.
    pub max_current_a: f64,
}

impl Default for BinghamModel {
    fn default() -> Self {
        Self {
            yield_torque_off_nm: 0.5,
            yield_torque_max_nm: 50.0,
            saturation_current_a: 1.5,
            viscous_off_nm_s_per_rad: 0.2,
            viscous_per_amp_nm_s_per_rad_a: 0.5,
            max_current_a: 2.0,
        }
    }
}

impl BinghamModel {
    /// A damper that does nothing: every torque and viscosity 0.
    pub fn off() -> Self {
        Self {
            yield_torque_off_nm: 0.0,
            yield_torque_max_nm: 0.0,
            viscous_off_nm_s_per_rad: 0.0,
            viscous_per_amp_nm_s_per_rad_a: 0.0,
            ..Self::default()
        }
    }

    /// Checks the model; `fields` names its keys in messages.
    /// Bounds: torques within [0, 1000] N m (a prosthetic knee's damper is of
    /// order 50 N m), viscosities within [0, 1000] N m s/rad, the largest
    /// current within (0, [`MAX_COIL_CURRENT_A`]], the saturation scale
    /// within (0, 10] A (a shape parameter: above `i_max` the law is nearly
    /// linear in the current).
    pub fn validate(&self, fields: &BinghamFields) -> Result<(), ConfigError> {
        within(fields.yield_off, self.yield_torque_off_nm, 0.0, 1000.0)?;
        within(fields.yield_max, self.yield_torque_max_nm, 0.0, 1000.0)?;
        if self.yield_torque_max_nm < self.yield_torque_off_nm {
            return Err(ConfigError::new(
                fields.yield_max,
                self.yield_torque_max_nm,
                Reason::OutOfRange {
                    min: self.yield_torque_off_nm,
                    max: 1000.0,
                },
            ));
        }
        positive(fields.saturation, self.saturation_current_a)?;
        within(fields.saturation, self.saturation_current_a, 0.0, 10.0)?;
        within(
            fields.viscous_off,
            self.viscous_off_nm_s_per_rad,
            0.0,
            1000.0,
        )?;
        within(
            fields.viscous_per_amp,
            self.viscous_per_amp_nm_s_per_rad_a,
            0.0,
            1000.0,
        )?;
        positive(fields.max_current, self.max_current_a)?;
        within(
            fields.max_current,
            self.max_current_a,
            0.0,
            MAX_COIL_CURRENT_A,
        )?;
        Ok(())
    }

    /// `current_a` clamped to `[0, i_max]`; NaN counts as 0 A.
    #[inline]
    fn clamp_current(&self, current_a: f64) -> f64 {
        if current_a > self.max_current_a {
            self.max_current_a
        } else if current_a > 0.0 {
            current_a
        } else {
            0.0
        }
    }

    /// `tanh(i_max / i_s)`, the yield curve's normalisation.
    #[inline]
    fn full_scale(&self) -> f64 {
        libm::tanh(self.max_current_a / self.saturation_current_a)
    }

    /// Yield torque `tau_y(i)`, N m.
    #[inline]
    pub fn yield_torque_nm(&self, current_a: f64) -> f64 {
        let i = self.clamp_current(current_a);
        self.yield_of_shape(libm::tanh(i / self.saturation_current_a) / self.full_scale())
    }

    /// Yield torque for the yield curve's shape `tanh(i / i_s) / tanh(i_max /
    /// i_s)` (0 at 0 A, 1 at `i_max`), N m.
    #[inline]
    fn yield_of_shape(&self, shape: f64) -> f64 {
        self.yield_torque_off_nm + (self.yield_torque_max_nm - self.yield_torque_off_nm) * shape
    }

    /// Post-yield viscous coefficient `c(i)`, N m s/rad.
    #[inline]
    pub fn viscous_nm_s_per_rad(&self, current_a: f64) -> f64 {
        self.viscous_off_nm_s_per_rad
            + self.viscous_per_amp_nm_s_per_rad_a * self.clamp_current(current_a)
    }

    /// The magnitude of the damper's torque while the knee slips at
    /// `speed_rad_s` (>= 0): `tau_y(i) + c(i) speed`, N m.
    #[inline]
    pub fn resistance_nm(&self, current_a: f64, speed_rad_s: f64) -> f64 {
        self.yield_torque_nm(current_a) + self.viscous_nm_s_per_rad(current_a) * speed_rad_s
    }

    /// Bingham torque while slipping, N m, flexion positive:
    /// `-(tau_y sgn(rate) + c rate)`; 0 at exactly zero rate (where the real
    /// damper holds whatever torque up to `tau_y` is applied).
    pub fn slip_torque_nm(&self, current_a: f64, knee_rate_rad_s: f64) -> f64 {
        let sign = if knee_rate_rad_s > 0.0 {
            1.0
        } else if knee_rate_rad_s < 0.0 {
            -1.0
        } else {
            0.0
        };
        -(self.yield_torque_nm(current_a) * sign
            + self.viscous_nm_s_per_rad(current_a) * knee_rate_rad_s)
    }

    /// The smallest current in `[0, i_max]` whose resistance at
    /// `speed_rad_s` is at least `torque_nm`: 0 A when even the off-state
    /// damper resists that much, `i_max` when even `i_max` does not.
    ///
    /// Inverts `r(i) = tau_y(i) + c(i) s`, increasing in `i`: a start from
    /// the yield curve alone (`i = i_s atanh(y tanh(i_max / i_s))`, `y` the
    /// yield share of the torque still wanted), then four Newton steps on the
    /// whole `r(i)`; bounded work, no loop on data. Within 1e-9 A of the
    /// exact inverse on the default model (tested).
    pub fn current_for_resistance_a(&self, torque_nm: f64, speed_rad_s: f64) -> f64 {
        let s = if speed_rad_s > 0.0 { speed_rad_s } else { 0.0 };
        // `r(i)` from the yield curve's shape `tanh(i / i_s) / tanh(i_max /
        // i_s)`, each `tanh` computed once: the same operations as
        // `resistance_nm`, so the same bits, in a third of the `tanh` calls
        // (a software `tanh` is most of this function's cost). The shape is
        // exactly 0 at 0 A and exactly 1 at `i_max`.
        let full = self.full_scale();
        let r = |shape: f64, i: f64| self.yield_of_shape(shape) + self.viscous_nm_s_per_rad(i) * s;
        if !(torque_nm > r(0.0, 0.0)) {
            return 0.0;
        }
        if !(torque_nm < r(1.0, self.max_current_a)) {
            return self.max_current_a;
        }
        let span = self.yield_torque_max_nm - self.yield_torque_off_nm;
        let mut i = if span > 0.0 {
            let y = (torque_nm - self.yield_torque_off_nm - self.viscous_off_nm_s_per_rad * s)
                / span
                * full;
            let y = y.clamp(0.0, 0.999_999);
            self.saturation_current_a * 0.5 * libm::log((1.0 + y) / (1.0 - y))
        } else {
            0.5 * self.max_current_a
        };
        for _ in 0..4 {
            i = i.clamp(0.0, self.max_current_a);
            let t = libm::tanh(i / self.saturation_current_a);
            let r = r(t / full, i);
            let slope = span * (1.0 - t * t) / (self.saturation_current_a * full)
                + self.viscous_per_amp_nm_s_per_rad_a * s;
            if slope > 0.0 {
                i -= (r - torque_nm) / slope;
            }
        }
        i.clamp(0.0, self.max_current_a)
    }
}

/// The field names a [`BinghamModel`] is validated under, so that an error
/// names the key of the table it was read from.
#[derive(Clone, Copy, Debug)]
pub struct BinghamFields {
    /// The model's own prefix, for messages that name the table.
    pub table: &'static str,
    /// `yield_torque_off_nm`.
    pub yield_off: &'static str,
    /// `yield_torque_max_nm`.
    pub yield_max: &'static str,
    /// `saturation_current_a`.
    pub saturation: &'static str,
    /// `viscous_off_nm_s_per_rad`.
    pub viscous_off: &'static str,
    /// `viscous_per_amp_nm_s_per_rad_a`.
    pub viscous_per_amp: &'static str,
    /// `max_current_a`.
    pub max_current: &'static str,
}

impl BinghamFields {
    /// The keys of the `[damper]` table of a RORAG config file (the model's
    /// `i_max` is the table's `i_max_a`).
    pub const DAMPER: Self = Self {
        table: "damper",
        yield_off: "damper.yield_torque_off_nm",
        yield_max: "damper.yield_torque_max_nm",
        saturation: "damper.saturation_current_a",
        viscous_off: "damper.viscous_off_nm_s_per_rad",
        viscous_per_amp: "damper.viscous_per_amp_nm_s_per_rad_a",
        max_current: "damper.i_max_a",
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inverse_gives_the_torque_asked_for() {
        let m = BinghamModel::default();
        for &s in &[0.0, 0.3, 1.0, 4.0, 10.0] {
            for k in 0..=200 {
                let i = m.max_current_a * k as f64 / 200.0;
                let tau = m.resistance_nm(i, s);
                let back = m.current_for_resistance_a(tau, s);
                assert!(
                    (back - i).abs() < 1e-9 || k == 0 || k == 200,
                    "speed {s}: {i} A -> {tau} N m -> {back} A"
                );
            }
        }
    }

    #[test]
    fn out_of_reach_torques_clamp_and_nan_gives_zero() {
        let m = BinghamModel::default();
        assert_eq!(m.current_for_resistance_a(0.1, 1.0), 0.0);
        assert_eq!(m.current_for_resistance_a(1e6, 1.0), m.max_current_a);
        assert_eq!(m.current_for_resistance_a(f64::NAN, 1.0), 0.0);
        assert_eq!(
            m.current_for_resistance_a(10.0, f64::NAN),
            m.current_for_resistance_a(10.0, 0.0)
        );
        assert_eq!(m.yield_torque_nm(f64::NAN), m.yield_torque_off_nm);
    }

    #[test]
    fn the_equivalent_damping_matches_the_legsim_check() {
        let m = BinghamModel::default();
        let eq = |i: f64, w: f64| m.resistance_nm(i, w) / w;
        assert!((15.0..25.0).contains(&eq(0.5, 1.0)));
        assert!((45.0..55.0).contains(&eq(2.0, 1.0)));
        assert!((180.0..220.0).contains(&eq(2.0, 0.25)));
    }

    #[test]
    fn the_off_damper_does_nothing() {
        let m = BinghamModel::off();
        for i in [0.0, 1.0, 2.0] {
            assert_eq!(m.yield_torque_nm(i), 0.0);
            assert_eq!(m.viscous_nm_s_per_rad(i), 0.0);
            assert_eq!(m.slip_torque_nm(i, 3.0), 0.0);
        }
        assert_eq!(m.max_current_a, BinghamModel::default().max_current_a);
    }

    #[test]
    fn validation_names_the_broken_key() {
        let f = BinghamFields::DAMPER;
        let bad = |m: BinghamModel, field: &str| {
            assert_eq!(m.validate(&f).unwrap_err().field, field, "{m:?}");
        };
        let d = BinghamModel::default();
        assert_eq!(d.validate(&f), Ok(()));
        bad(
            BinghamModel {
                yield_torque_off_nm: -1.0,
                ..d
            },
            f.yield_off,
        );
        bad(
            BinghamModel {
                yield_torque_max_nm: 0.4,
                ..d
            },
            f.yield_max,
        );
        // Equal yield torques are a flat (current-independent) damper: valid.
        assert!(
            BinghamModel {
                yield_torque_max_nm: 0.5,
                ..d
            }
            .validate(&f)
            .is_ok()
        );
        bad(
            BinghamModel {
                saturation_current_a: 0.0,
                ..d
            },
            f.saturation,
        );
        bad(
            BinghamModel {
                viscous_off_nm_s_per_rad: f64::NAN,
                ..d
            },
            f.viscous_off,
        );
        bad(
            BinghamModel {
                viscous_per_amp_nm_s_per_rad_a: 2000.0,
                ..d
            },
            f.viscous_per_amp,
        );
        bad(
            BinghamModel {
                max_current_a: 0.0,
                ..d
            },
            f.max_current,
        );
    }

    #[test]
    fn currents_are_clamped_at_the_ends_exactly() {
        let m = BinghamModel::default();
        assert_eq!(m.yield_torque_nm(m.max_current_a), m.yield_torque_max_nm);
        assert_eq!(m.yield_torque_nm(5.0), m.yield_torque_max_nm);
        assert_eq!(m.yield_torque_nm(0.0), m.yield_torque_off_nm);
        assert_eq!(m.yield_torque_nm(-1.0), m.yield_torque_off_nm);
        assert_eq!(
            m.viscous_nm_s_per_rad(m.max_current_a),
            m.viscous_off_nm_s_per_rad + m.viscous_per_amp_nm_s_per_rad_a * m.max_current_a
        );
        assert_eq!(
            m.viscous_nm_s_per_rad(3.0),
            m.viscous_nm_s_per_rad(m.max_current_a)
        );
    }

    #[test]
    fn the_slip_torque_opposes_the_motion_with_its_bingham_value() {
        let m = BinghamModel::default();
        let (i, w) = (1.2, 2.5);
        let want = m.yield_torque_nm(i) + m.viscous_nm_s_per_rad(i) * w;
        assert_eq!(m.slip_torque_nm(i, w), -want);
        assert_eq!(m.slip_torque_nm(i, -w), want);
        assert_eq!(m.slip_torque_nm(i, 0.0), 0.0);
        assert_eq!(m.resistance_nm(i, w), want);
    }

    #[test]
    fn the_inverse_meets_its_ends_exactly() {
        let m = BinghamModel::default();
        let s = 1.0;
        // Exactly the off-state resistance needs no current; exactly the
        // full-current resistance needs all of it.
        assert_eq!(m.current_for_resistance_a(m.resistance_nm(0.0, s), s), 0.0);
        assert_eq!(
            m.current_for_resistance_a(m.resistance_nm(m.max_current_a, s), s),
            m.max_current_a
        );
        // A negative speed counts as its magnitude's zero: the yield alone.
        let tau = m.resistance_nm(0.7, 0.0);
        assert!((m.current_for_resistance_a(tau, -3.0) - 0.7).abs() < 1e-9);
        // A flat damper (no yield span) still meets the viscous part.
        let flat = BinghamModel {
            yield_torque_max_nm: m.yield_torque_off_nm,
            ..m
        };
        let tau = flat.resistance_nm(1.5, 2.0);
        assert!((flat.current_for_resistance_a(tau, 2.0) - 1.5).abs() < 1e-9);
    }

    /// The exact ends for dampers unlike the default: a flat one (no
    /// yield span) and strongly saturating ones without viscous growth,
    /// where four Newton steps from the yield-curve start do not reach
    /// `i_max` by themselves.
    #[test]
    fn the_inverse_meets_its_ends_exactly_for_other_dampers() {
        let d = BinghamModel::default();
        let models = [
            BinghamModel {
                yield_torque_max_nm: d.yield_torque_off_nm,
                ..d
            },
            BinghamModel {
                saturation_current_a: 0.5,
                viscous_per_amp_nm_s_per_rad_a: 0.0,
                ..d
            },
            BinghamModel {
                yield_torque_off_nm: 2.0,
                yield_torque_max_nm: 200.0,
                saturation_current_a: 0.2,
                ..d
            },
        ];
        for m in models {
            for k in 0..=100 {
                let s = f64::from(k) * 0.1;
                let (off, full) = (m.resistance_nm(0.0, s), m.resistance_nm(m.max_current_a, s));
                if !(off < full) {
                    continue;
                }
                assert_eq!(m.current_for_resistance_a(off, s), 0.0, "{m:?} {s}");
                assert_eq!(
                    m.current_for_resistance_a(full, s),
                    m.max_current_a,
                    "{m:?} {s}"
                );
            }
        }
    }

    /// A damper with a stiff off state (10 N m of seal friction): the
    /// yield-curve start still puts four Newton steps within 1e-9 A.
    #[test]
    fn the_inverse_is_exact_for_a_stiff_off_state() {
        let m = BinghamModel {
            yield_torque_off_nm: 10.0,
            ..BinghamModel::default()
        };
        for ks in 0..=100 {
            let s = f64::from(ks) * 0.1;
            for k in 1..200 {
                let i = m.max_current_a * f64::from(k) / 200.0;
                let back = m.current_for_resistance_a(m.resistance_nm(i, s), s);
                assert!((back - i).abs() < 1e-9, "{s} rad/s: {i} A -> {back} A");
            }
        }
    }

    /// A flat damper asked for a hair more than its off-state resistance
    /// (where the torque less the off-state parts rounds to 0) still gets
    /// a current within `[0, i_max]`, never a NaN.
    #[test]
    fn a_flat_damper_just_above_its_off_state_gets_a_current_in_range() {
        let m = BinghamModel {
            yield_torque_off_nm: 1.1,
            yield_torque_max_nm: 1.1,
            viscous_off_nm_s_per_rad: 0.5,
            ..BinghamModel::default()
        };
        for k in 1..=2000 {
            let s = f64::from(k) * 0.01;
            let mut tau = m.resistance_nm(0.0, s);
            for _ in 0..3 {
                tau = tau.next_up();
                let i = m.current_for_resistance_a(tau, s);
                assert!((0.0..=m.max_current_a).contains(&i), "{s}: {tau} -> {i}");
            }
        }
    }
}
