//! Configuration errors: one variant per rule, each naming the offending field.
//!
//! Validation happens once, when a [`crate::Generator`] or a parameter set is
//! built; the real-time path never fails (MODEL.md §7).

use core::fmt;

/// Why a configuration value was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reason {
    /// The value is NaN or infinite.
    NonFinite,
    /// The value must be strictly positive.
    NotPositive,
    /// The value must be zero or positive.
    Negative,
    /// The value lies outside the closed interval `[min, max]`.
    OutOfRange {
        /// Lower bound (inclusive).
        min: f64,
        /// Upper bound (inclusive).
        max: f64,
    },
    /// `T2` must satisfy `0 < T2 < T` (MODEL.md §1).
    StanceNotInsideCycle,
    /// A given `Ak4` differs from the derived `Ak3 + Ak1 - Ak2` by more than 1e-6.
    Ak4Mismatch {
        /// The value `Ak3 + Ak1 - Ak2`.
        expected: f64,
    },
    /// `i_min <= i_safe <= i_max` and `i_min < i_max` must hold.
    CurrentOrder,
    /// A damper table needs at least two points, the same number of currents
    /// and dampings, currents strictly increasing and dampings non-decreasing.
    BadTable,
    /// A count must be at least one.
    Zero,
}

/// A configuration value that failed validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfigError {
    /// Dotted path of the field, as written in the TOML file (`gait.cycle_time_s`).
    pub field: &'static str,
    /// The value that was refused.
    pub value: f64,
    /// The rule it broke.
    pub reason: Reason,
}

impl ConfigError {
    pub(crate) const fn new(field: &'static str, value: f64, reason: Reason) -> Self {
        Self {
            field,
            value,
            reason,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid `{}` = {}: ", self.field, self.value)?;
        match self.reason {
            Reason::NonFinite => f.write_str("must be a finite number"),
            Reason::NotPositive => f.write_str("must be > 0"),
            Reason::Negative => f.write_str("must be >= 0"),
            Reason::OutOfRange { min, max } => write!(f, "must be within [{min}, {max}]"),
            Reason::StanceNotInsideCycle => {
                f.write_str("stance time T2 must satisfy 0 < T2 < T (gait.cycle_time_s)")
            }
            Reason::Ak4Mismatch { expected } => write!(
                f,
                "Ak4 is derived: it must equal Ak3 + Ak1 - Ak2 = {expected} (or be omitted)"
            ),
            Reason::CurrentOrder => f.write_str("currents must satisfy i_min <= i_safe <= i_max, i_min < i_max"),
            Reason::BadTable => f.write_str(
                "damper table needs >= 2 points, equal lengths, strictly increasing currents, non-decreasing damping",
            ),
            Reason::Zero => f.write_str("must be at least 1"),
        }
    }
}

impl core::error::Error for ConfigError {}

/// Checks `x` is finite.
pub(crate) fn finite(field: &'static str, x: f64) -> Result<f64, ConfigError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ConfigError::new(field, x, Reason::NonFinite))
    }
}

/// Checks `x` is finite and `> 0`.
pub(crate) fn positive(field: &'static str, x: f64) -> Result<f64, ConfigError> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(ConfigError::new(field, x, Reason::NotPositive))
    }
}

/// Checks `x` is finite and within `[min, max]`.
pub(crate) fn within(field: &'static str, x: f64, min: f64, max: f64) -> Result<f64, ConfigError> {
    finite(field, x)?;
    if (min..=max).contains(&x) {
        Ok(x)
    } else {
        Err(ConfigError::new(field, x, Reason::OutOfRange { min, max }))
    }
}
