//! A cheaper `atan2` for the two phases every step reads (the wearer's,
//! [`crate::phase::ThighPortrait::phase_rad`], and the oscillator's,
//! [`crate::phase::oscillator_phase_rad`]): libm's correctly-rounded-ish
//! `atan2` costs about 100 instructions a call, this one about 40.
//!
//! Method: the octant reduction `a = min(|x|, |y|) / max(|x|, |y|)` in
//! `[0, 1]`, `atan(a)` from the odd polynomial of degree 15 of Abramowitz &
//! Stegun, *Handbook of Mathematical Functions* (1964), formula 4.4.49
//! (C. Hastings, *Approximations for Digital Computers*, 1955):
//!
//! ```text
//! atan(a) = a (c1 + c3 a^2 + c5 a^4 + ... + c15 a^14) + e(a)
//! ```
//!
//! (A&S give `|e| <= 2e-8`; with their ten-digit coefficients evaluated in
//! `f64` the error equioscillates between -3.78e-8 at `a = 0.727` and
//! +3.75e-8 at `a = 0.842`, measured on 2 million points of `[0, 1]`), then
//! `pi/2 - r` when `|y| > |x|`, `pi - r` when `x < 0`, and the sign of `y`.
//! The error against `libm::atan2`, tested on 3 million arguments around the
//! circle and 12 million near the octant edges and axes: at most
//! [`MAX_ERROR_RAD`] (4e-8 rad, 2.3e-6 degrees). Zero, infinite and NaN arguments
//! (where `a` is not a number in `[0, 1]`) go to `libm::atan2`, so the
//! special cases (`atan2(+-0, -0) = +-pi`, `atan2(inf, inf) = pi/4`, NaN)
//! are libm's.

/// Bound on `|atan2(y, x) - libm::atan2(y, x)|`, rad (tested).
pub const MAX_ERROR_RAD: f64 = 4e-8;

/// Abramowitz & Stegun 4.4.49: the coefficients of `a^1, a^3, ..., a^15`.
const C: [f64; 8] = [
    0.999_999_332_9,
    -0.333_298_560_5,
    0.199_465_359_9,
    -0.139_085_335_1,
    0.096_420_044_1,
    -0.055_909_886_1,
    0.021_861_228_8,
    -0.004_054_058_0,
];

/// `atan2(y, x)`, rad in `[-pi, pi]`, within [`MAX_ERROR_RAD`] of
/// `libm::atan2` (module docs); the sign of a zero `y` is kept as libm does.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (lo, hi) = if swap { (ax, ay) } else { (ay, ax) };
    let a = lo / hi;
    // 0/0, inf/inf and NaN: libm's special cases.
    if !(a <= 1.0) {
        return libm::atan2(y, x);
    }
    let s = a * a;
    let p = C[0]
        + s * (C[1] + s * (C[2] + s * (C[3] + s * (C[4] + s * (C[5] + s * (C[6] + s * C[7]))))));
    let mut r = a * p;
    if swap {
        r = core::f64::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = core::f64::consts::PI - r;
    }
    if y.is_sign_negative() { -r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(y: f64, x: f64) -> f64 {
        (atan2(y, x) - libm::atan2(y, x)).abs()
    }

    #[test]
    fn within_the_stated_error_around_the_circle() {
        let n = 1_000_000;
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let t =
                -core::f64::consts::PI + 2.0 * core::f64::consts::PI * (k as f64 + 0.5) / n as f64;
            for r in [1e-3, 1.0, 37.0] {
                worst = worst.max(err(r * libm::sin(t), r * libm::cos(t)));
            }
        }
        assert!(worst <= MAX_ERROR_RAD, "worst {worst:e}");
        // The octant edges |y| = |x| and the axes.
        for k in 0..1_000_000 {
            let d = (k as f64 - 500_000.0) * 1e-9;
            for (sy, sx) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                assert!(err(sy * (1.0 + d), sx * 1.0) <= MAX_ERROR_RAD);
                assert!(err(sy * d, sx * 1.0) <= MAX_ERROR_RAD);
                assert!(err(sy * 1.0, sx * d) <= MAX_ERROR_RAD);
            }
        }
    }

    #[test]
    fn the_special_cases_are_libms() {
        let cases = [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, -0.0),
            (f64::INFINITY, f64::INFINITY),
            (f64::INFINITY, -f64::INFINITY),
            (-f64::INFINITY, 3.0),
            (3.0, f64::NEG_INFINITY),
            (f64::NAN, 1.0),
            (1.0, f64::NAN),
        ];
        for (y, x) in cases {
            let (got, want) = (atan2(y, x), libm::atan2(y, x));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "atan2({y}, {x}) = {got}, libm {want}"
            );
        }
    }

    #[test]
    fn stays_in_minus_pi_to_pi_and_keeps_the_half_plane() {
        let pi = core::f64::consts::PI;
        for y in [-1e-300, -1e-12, -1.0, 1e-300, 1e-12, 1.0] {
            for x in [-1e300, -1.0, -1e-300, 1e-300, 1.0, 1e300] {
                let a = atan2(y, x);
                assert!((-pi..=pi).contains(&a));
                assert_eq!(a.is_sign_negative(), y < 0.0, "atan2({y}, {x}) = {a}");
            }
        }
    }
}
