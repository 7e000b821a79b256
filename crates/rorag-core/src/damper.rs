//! Knee tracking law for a semi-active MR damper (SPEC section 6).
//!
//! ```text
//! tau_d = Kp (knee_ref - knee) + Kd (knee_ref' - knee')          [N m]
//! if tau_d * knee' < 0  (the wanted torque opposes the motion):
//!     b = |tau_d| / max(|knee'|, eps)                          [N m s / deg]
//!     i = model^-1(b), clamped to [i_min, i_max]                [A]
//! else
//!     i = i_min            (a damper cannot drive the knee)
//! ```
//!
//! Sign convention: knee flexion positive, `knee'` in deg/s; a positive
//! `tau_d` is a flexing torque. The damper can only resist, i.e. produce a
//! torque of sign `-sign(knee')`.
//!
//! Safe state (stale sensor, rejected-input burst, missing knee angle):
//! `i = i_safe`, a constant stance-stable damping.

use heapless::Vec;

use crate::error::{ConfigError, Reason, finite, non_negative, positive};

/// Largest number of points in a damper table.
pub const TABLE_CAPACITY: usize = 16;

/// How coil current maps to damping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum DamperModelKind {
    /// `b = b0 + b1 i`.
    #[default]
    Linear,
    /// Piecewise-linear table of `(i, b)` points, interpolated inversely.
    Table,
}

/// MR-damper and tracking-law settings (SPEC section 6).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct DamperConfig {
    /// `Kp`: stiffness of the tracking law, N m / deg.
    pub kp_nm_per_deg: f64,
    /// `Kd`: damping of the tracking law, N m s / deg.
    pub kd_nm_s_per_deg: f64,
    /// `eps`: floor of `|knee'|` in the damping division, deg/s.
    pub min_speed_deg_per_s: f64,
    /// Smallest coil current, A.
    pub i_min_a: f64,
    /// Largest coil current, A.
    pub i_max_a: f64,
    /// Safe-state current (stance-stable damping), A.
    pub i_safe_a: f64,
    /// Which damper model maps damping to current.
    pub model: DamperModelKind,
    /// Linear model `b0`: damping at zero current, N m s / deg.
    pub linear_b0_nm_s_per_deg: f64,
    /// Linear model `b1`: damping per ampere, N m s / (deg A).
    pub linear_b1_nm_s_per_deg_a: f64,
    /// Table model: currents, A, strictly increasing.
    pub table_current_a: Vec<f64, TABLE_CAPACITY>,
    /// Table model: damping at those currents, N m s / deg, non-decreasing.
    pub table_damping_nm_s_per_deg: Vec<f64, TABLE_CAPACITY>,
}

impl Default for DamperConfig {
    /// A small rotary MR damper: 0.002 N m s/deg passive, +0.02 per A, 0..2 A.
    fn default() -> Self {
        Self {
            kp_nm_per_deg: 1.0,
            kd_nm_s_per_deg: 0.02,
            min_speed_deg_per_s: 1.0,
            i_min_a: 0.0,
            i_max_a: 2.0,
            i_safe_a: 1.0,
            model: DamperModelKind::Linear,
            linear_b0_nm_s_per_deg: 0.002,
            linear_b1_nm_s_per_deg_a: 0.02,
            table_current_a: Vec::new(),
            table_damping_nm_s_per_deg: Vec::new(),
        }
    }
}

impl DamperConfig {
    /// Validates the settings.
    pub fn validate(&self) -> Result<(), ConfigError> {
        non_negative("damper.kp_nm_per_deg", self.kp_nm_per_deg)?;
        non_negative("damper.kd_nm_s_per_deg", self.kd_nm_s_per_deg)?;
        positive("damper.min_speed_deg_per_s", self.min_speed_deg_per_s)?;
        non_negative("damper.i_min_a", self.i_min_a)?;
        finite("damper.i_max_a", self.i_max_a)?;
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
        match self.model {
            DamperModelKind::Linear => {
                non_negative("damper.linear_b0_nm_s_per_deg", self.linear_b0_nm_s_per_deg)?;
                positive(
                    "damper.linear_b1_nm_s_per_deg_a",
                    self.linear_b1_nm_s_per_deg_a,
                )?;
            }
            DamperModelKind::Table => {
                let (i, b) = (&self.table_current_a, &self.table_damping_nm_s_per_deg);
                for &x in i.iter() {
                    finite("damper.table_current_a", x)?;
                }
                for &x in b.iter() {
                    non_negative("damper.table_damping_nm_s_per_deg", x)?;
                }
                let ok = i.len() >= 2
                    && i.len() == b.len()
                    && i.windows(2).all(|w| w[0] < w[1])
                    && b.windows(2).all(|w| w[0] <= w[1]);
                if !ok {
                    return Err(ConfigError::new(
                        "damper.table_current_a",
                        i.len() as f64,
                        Reason::BadTable,
                    ));
                }
            }
        }
        Ok(())
    }

    /// Coil current that gives damping `b` (N m s / deg), before clamping.
    fn current_for(&self, b: f64) -> f64 {
        match self.model {
            DamperModelKind::Linear => {
                (b - self.linear_b0_nm_s_per_deg) / self.linear_b1_nm_s_per_deg_a
            }
            DamperModelKind::Table => {
                let (i, d) = (&self.table_current_a, &self.table_damping_nm_s_per_deg);
                let n = i.len();
                if n < 2 {
                    return self.i_safe_a;
                }
                if b <= d[0] {
                    return i[0];
                }
                for k in 1..n {
                    if b <= d[k] {
                        let span = d[k] - d[k - 1];
                        if span <= 0.0 {
                            return i[k - 1];
                        }
                        return i[k - 1] + (i[k] - i[k - 1]) * (b - d[k - 1]) / span;
                    }
                }
                i[n - 1]
            }
        }
    }

    /// Coil current of the tracking law, A, always within `[i_min, i_max]`.
    ///
    /// Inputs in degrees and deg/s. Non-finite inputs give `i_safe`.
    pub fn current_a(
        &self,
        knee_ref_deg: f64,
        knee_ref_rate: f64,
        knee_deg: f64,
        knee_rate: f64,
    ) -> f64 {
        let tau = self.kp_nm_per_deg * (knee_ref_deg - knee_deg)
            + self.kd_nm_s_per_deg * (knee_ref_rate - knee_rate);
        if !tau.is_finite() || !knee_rate.is_finite() {
            return self.i_safe_a;
        }
        if tau * knee_rate >= 0.0 {
            return self.i_min_a;
        }
        let speed = if knee_rate.abs() > self.min_speed_deg_per_s {
            knee_rate.abs()
        } else {
            self.min_speed_deg_per_s
        };
        let i = self.current_for(tau.abs() / speed);
        if i >= self.i_max_a {
            self.i_max_a
        } else if i > self.i_min_a {
            i
        } else {
            self.i_min_a
        }
    }
}
