//! Knee reference shape: the paper's four cosine pieces (eq. 7, SPEC 3) or a
//! calibrated template (beyond the paper).
//!
//! The paper's shape puts the swing peak a fixed quarter of the swing half
//! after the thigh's peak extension and the stance bump at half the stance
//! half; on real walks that leaves 8-10 deg RMSE even with perfect timing.
//! The **template** keeps the paper's CPG as the clock and reads the knee
//! off a short Fourier series in the oscillator's phase:
//!
//! ```text
//! p        = stride fraction of the oscillator phase phi_r (0 at peak flexion):
//!            p = d phi/pi                  for phi in [0, pi]   (stance half)
//!            p = d + (1 - d)(phi + pi)/pi  for phi in (-pi, 0)  (swing half),  d = T2 / T
//! knee_ref = a_0 + sum_{h=1..H} a_h cos(2 pi h p) + b_h sin(2 pi h p)     [deg]
//! ```
//!
//! `rorag calibrate` fits `a_h, b_h` from the walk's knee against the
//! wearer's phase computed exactly as the phase-lock mode computes it in real
//! time ([`crate::phase::thigh_phase_rad`]), so a locked oscillator replays
//! the knee at the phase it had, with no systematic lag. The template's
//! `a_0` includes the knee offset. The harmonics are evaluated by the
//! angle-addition recurrence: two `sin`/`cos` per step whatever `H`.

use heapless::Vec;

use crate::error::{ConfigError, Reason, within};

/// Largest number of coefficients per series (`a_0..a_15`).
pub const TEMPLATE_CAPACITY: usize = 16;

/// Which knee shape the generator outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum KneeShapeKind {
    /// Eq. 7 from `Ak1..Ak4` (SPEC 3).
    #[default]
    Paper,
    /// The calibrated Fourier template.
    Template,
}

/// Knee-shape settings (the `[knee]` table).
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct KneeShapeConfig {
    /// Which shape is output.
    pub shape: KneeShapeKind,
    /// `a_0, a_1, ..`: cosine coefficients, degrees.
    pub template_cos_deg: Vec<f64, TEMPLATE_CAPACITY>,
    /// `b_0 (unused, 0), b_1, ..`: sine coefficients, degrees.
    pub template_sin_deg: Vec<f64, TEMPLATE_CAPACITY>,
}

impl KneeShapeConfig {
    /// Validates the settings: a template needs equal-length series of
    /// finite coefficients whose curve stays within +-180 deg.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for &c in self.template_cos_deg.iter() {
            within("knee.template_cos_deg", c, -180.0, 180.0)?;
        }
        for &c in self.template_sin_deg.iter() {
            within("knee.template_sin_deg", c, -180.0, 180.0)?;
        }
        if self.shape == KneeShapeKind::Template {
            let n = self.template_cos_deg.len();
            if n == 0 || n != self.template_sin_deg.len() {
                return Err(ConfigError::new(
                    "knee.template_cos_deg",
                    n as f64,
                    Reason::BadTable,
                ));
            }
            let bound: f64 = self
                .template_cos_deg
                .iter()
                .chain(self.template_sin_deg.iter())
                .map(|c| c.abs())
                .sum();
            within("knee.template_cos_deg", bound, 0.0, 180.0)?;
        }
        Ok(())
    }

    /// Evaluates the template at stride fraction `p` (cycles).
    pub fn template_deg(&self, p: f64) -> f64 {
        // One argument reduction for both (`sincos` gives the same bits as
        // `sin` and `cos` apart: the same reduction and kernels).
        let (s1, c1) = libm::sincos(2.0 * core::f64::consts::PI * p);
        let (a, b) = (&self.template_cos_deg, &self.template_sin_deg);
        let (Some((&a0, a_rest)), false) = (a.split_first(), b.is_empty()) else {
            return 0.0;
        };
        let mut sum = a0;
        let (mut ch, mut sh) = (1.0, 0.0);
        // `b[0]` is unused; `zip` stops at the shorter series.
        for (&ah, &bh) in a_rest.iter().zip(b.iter().skip(1)) {
            // cos/sin of h x from (h-1) x: angle addition.
            let c = ch * c1 - sh * s1;
            let s = sh * c1 + ch * s1;
            ch = c;
            sh = s;
            sum += ah * ch + bh * sh;
        }
        sum
    }
}

/// Stride fraction `p` in `[0, 1)` of a phase `phi` in `(-pi, pi]` (0 at
/// peak flexion) with stance duty `d = T2 / T`.
pub fn stride_fraction(phase_rad: f64, duty: f64) -> f64 {
    let pi = core::f64::consts::PI;
    if phase_rad >= 0.0 {
        duty * (phase_rad / pi).min(1.0)
    } else {
        duty + (1.0 - duty) * ((phase_rad + pi) / pi).max(0.0)
    }
}
