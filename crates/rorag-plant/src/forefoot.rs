//! Pre-swing: the forefoot rocker (docs/PLANT.md, "Pre-swing").
//!
//! From the opposite heel strike to toe-off the trailing foot stands on its
//! forefoot while the body, carried by the other leg, moves on. The
//! forefoot holds its place on the ground as far as friction lets it; the
//! hip moving forward over a held forefoot is what bends the knee in
//! pre-swing (Perry & Burnfield 2010, "Gait Analysis: Normal and
//! Pathological Function", 2nd ed.: the forefoot rocker; passive knee
//! flexion in pre-swing). Without it a walking knee only flexes in swing
//! from the thigh's motion, far too little.
//!
//! The model, in the hip's frame (`x` forward), a straight foot rigid with
//! the shank (a prosthetic foot has no ankle joint):
//!
//! ```text
//! pivot  x_p = L_t sin theta_t + L_s sin phi + l_f cos phi             (l_f: ankle to the pivot, forward)
//! rate   x_p' = L_t cos theta_t theta_t' + (L_s cos phi - l_f sin phi) phi',   phi' = theta_t' - theta_k'
//! anchor x_a: x_p when pre-swing starts, then x_a' = -v                 (v: the hip's forward speed)
//! H      = clamp(-k (x_p - x_a) - c (x_p' + v), -mu N, mu N)           (horizontal force on the foot)
//! tau    = -(L_s cos phi - l_f sin phi) H                               (on the knee, flexion positive)
//! c      = 2 sqrt(k I_k) / L_s                                          (critical for the shank about the knee)
//! ```
//!
//! `N` is the normal load (`load_fraction M g`). A forefoot held while the
//! hip moves on drags the foot backwards (`H < 0`), which flexes the knee.
//! The hip's speed `v` is measured over the stance before: the foot does
//! not slide in stance, so the ankle moves back relative to the hip by the
//! distance the hip travels, `v = (x_ankle(heel strike) - x_ankle(now)) /
//! t_stance`, with `x_ankle = L_t sin theta_t + L_s sin phi`.

use crate::error::{PlantConfigError, above_within, within};

/// The forefoot in pre-swing ([`crate::Contact::PreSwing`]).
///
/// Defaults:
/// - `ankle_to_pivot_m` 0.13: the pivot of the forefoot rocker is the line
///   of the metatarsal heads. Foot length 0.152 H (Winter 2009, after
///   Drillis & Contini 1966), 0.266 m at H = 1.75 m; the ankle stands about
///   a quarter of it from the heel and the metatarsal heads about three
///   quarters, so the pivot is about half a foot length ahead of the ankle
///   (an approximation of a prosthetic foot's keel, which ends there).
/// - `friction_coefficient` 0.2: the horizontal force a walking foot puts on
///   the ground stays below about 0.2 of the normal force (the required
///   coefficient of friction; Redfern et al. 2001, "Biomechanics of slips",
///   Ergonomics 44(13):1138-1166), though a shoe on a dry floor could take
///   0.5-1.0. The hip's motion is prescribed, an unlimited source of power:
///   against a knee held stiff, the floor's full friction would bend it,
///   where a real body pushing a stiff leg decelerates or vaults over it.
/// - `stiffness_n_per_m` 2e5: a penalty contact (the sole's compliance),
///   stiff enough that the forefoot moves at most `mu M g / k` = 0.7 mm
///   before it slides, soft enough that the shank's mode on it
///   (`sqrt(k L_s^2 / I_k)` = 400 rad/s) keeps `w h` = 0.2 at the 0.5 ms
///   sub-step, where the leapfrog scheme is stable (below 2) and its
///   damping term `c h / m` = 0.4 too.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ForefootConfig {
    /// Ankle to the forefoot pivot, along the foot, m.
    pub ankle_to_pivot_m: f64,
    /// Shoe-floor friction coefficient.
    pub friction_coefficient: f64,
    /// Horizontal contact stiffness, N/m.
    pub stiffness_n_per_m: f64,
}

impl Default for ForefootConfig {
    fn default() -> Self {
        Self {
            ankle_to_pivot_m: 0.13,
            friction_coefficient: 0.2,
            stiffness_n_per_m: 2.0e5,
        }
    }
}

impl ForefootConfig {
    pub(crate) fn validate(&self) -> Result<(), PlantConfigError> {
        within("forefoot.ankle_to_pivot_m", self.ankle_to_pivot_m, 0.0, 0.4)?;
        within(
            "forefoot.friction_coefficient",
            self.friction_coefficient,
            0.0,
            2.0,
        )?;
        // Stiffer than 1e6 N/m the shank's mode on the contact would need
        // sub-steps well below the default 0.5 ms.
        above_within(
            "forefoot.stiffness_n_per_m",
            self.stiffness_n_per_m,
            0.0,
            1.0e6,
        )
    }
}

/// The forefoot's geometry and rate at one instant, from the shank angle
/// `phi` (rad) and the thigh (rad, rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pivot {
    /// `x_p`, m, relative to the hip.
    pub x_m: f64,
    /// `x_p'`, m/s, relative to the hip.
    pub rate_m_s: f64,
    /// `L_s cos phi - l_f sin phi`, m: the pivot's height below the knee,
    /// the lever of a horizontal force about it.
    pub lever_m: f64,
}

/// Lengths the forefoot needs, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Legs {
    /// Hip to knee.
    pub thigh_m: f64,
    /// Knee to ankle.
    pub shank_m: f64,
    /// Ankle to the forefoot pivot.
    pub foot_m: f64,
}

impl Legs {
    /// The pivot for thigh `(theta_t, theta_t')` and knee `(theta_k, theta_k')`, rad.
    pub fn pivot(&self, theta_t: f64, rate_t: f64, theta_k: f64, rate_k: f64) -> Pivot {
        let phi = theta_t - theta_k;
        let (sin_p, cos_p) = (libm::sin(phi), libm::cos(phi));
        let lever = self.shank_m * cos_p - self.foot_m * sin_p;
        Pivot {
            x_m: self.thigh_m * libm::sin(theta_t) + self.shank_m * sin_p + self.foot_m * cos_p,
            rate_m_s: self.thigh_m * libm::cos(theta_t) * rate_t + lever * (rate_t - rate_k),
            lever_m: lever,
        }
    }

    /// The ankle's forward position relative to the hip, m.
    pub fn ankle_x_m(&self, theta_t: f64, theta_k: f64) -> f64 {
        self.thigh_m * libm::sin(theta_t) + self.shank_m * libm::sin(theta_t - theta_k)
    }
}

/// The horizontal force on the foot, N (module docs): the contact's spring
/// and damper on the pivot's slip from its anchor, within the friction
/// limit `limit_n` (>= 0). Where the limit binds the forefoot slides: the
/// anchor is moved with it to where the spring gives exactly the limit (an
/// elastic-plastic friction contact), so a slide never stores a stretch.
pub(crate) fn traction_n(
    pivot: &Pivot,
    anchor_m: &mut f64,
    hip_speed_m_s: f64,
    stiffness: f64,
    damping: f64,
    limit_n: f64,
) -> f64 {
    let viscous = damping * (pivot.rate_m_s + hip_speed_m_s);
    let h = -stiffness * (pivot.x_m - *anchor_m) - viscous;
    if !h.is_finite() {
        *anchor_m = pivot.x_m;
        return 0.0;
    }
    let clamped = h.clamp(-limit_n, limit_n);
    if clamped != h {
        // -k (x_p - anchor) - viscous = clamped
        *anchor_m = pivot.x_m + (clamped + viscous) / stiffness;
    }
    clamped
}
