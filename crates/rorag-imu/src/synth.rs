//! Synthetic IMU logs from a walk's thigh angle (feature `synth`): the
//! exact inverse of the estimator's model, with a consumer MEMS sensor's
//! noise and bias, for `rorag synth-imu`, the tests and Python alike
//! (docs/IMU.md §5).
//!
//! The walk is first low-passed at `smoothing_hz` (6 Hz by default, both
//! ways: a zero-phase fourth-order Butterworth): the kinematics of walking
//! lie below 6 Hz (Winter 2009, Biomechanics and Motor Control of Human
//! Movement, ch. 2 on smoothing kinematic data), and what a recording carries above is its own
//! noise, whose second derivative (hundreds of rad/s^2 from a marker's
//! millimetre) no thigh performs. That smoothed angle is the truth
//! ([`SynthImu::thigh_deg`]). The thigh angle `theta(t)` is then a natural
//! cubic spline through it (so its rate and angular acceleration exist
//! everywhere), after a
//! still pose at `standing_thigh_deg` of `stand_s` and a half-cosine ramp of
//! `ramp_s` into the walk's first angle. The sensor sits at `(r_x, r_z)`
//! from the hip in the thigh's sagittal plane; the hip is fixed, or moves
//! vertically ([`HipMotion`]). In the thigh frame (crate::config):
//!
//! ```text
//! w_T = (0, -theta', 0)
//! f_T = (g + a_hip) (sin theta, 0, cos theta)
//!       + (-r_z theta'' - r_x theta'^2, 0, r_x theta'' - r_z theta'^2)
//! ```
//!
//! and in sensor axes `v_S = R_TS^T v_T`, plus a bias (gyro: plus a linear
//! drift) and white noise of standard deviation `density sqrt(bandwidth)`.

use std::vec;
use std::vec::Vec;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

use crate::config::STANDARD_GRAVITY_M_S2;

/// White-noise densities of the sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuNoise {
    /// Gyro rate noise density, rad/s/sqrt(Hz).
    pub gyro_density_rad_s_rt_hz: f64,
    /// Accelerometer noise density, m/s^2/sqrt(Hz).
    pub acc_density_m_s2_rt_hz: f64,
    /// The noise bandwidth, Hz; None: half the sample rate.
    pub bandwidth_hz: Option<f64>,
}

impl ImuNoise {
    /// Bosch BMI160 (datasheet BST-BMI160-DS000, Table 1 and 2): gyro
    /// output noise density 0.007 deg/s/sqrt(Hz), accelerometer 180
    /// ug/sqrt(Hz).
    pub fn bmi160() -> Self {
        Self {
            gyro_density_rad_s_rt_hz: 0.007f64.to_radians(),
            acc_density_m_s2_rt_hz: 180e-6 * STANDARD_GRAVITY_M_S2,
            bandwidth_hz: None,
        }
    }

    /// No noise.
    pub fn none() -> Self {
        Self {
            gyro_density_rad_s_rt_hz: 0.0,
            acc_density_m_s2_rt_hz: 0.0,
            bandwidth_hz: None,
        }
    }
}

/// The hip's vertical motion: lowest in double support, twice a stride.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HipMotion {
    /// Peak-to-peak excursion, m (about 0.05 at a normal pace: Saunders,
    /// Inman & Eberhart, J Bone Joint Surg 35-A, 1953).
    pub vertical_m: f64,
    /// Stride time, s.
    pub stride_s: f64,
    /// A time of the walk (its own time base) at which the hip is lowest
    /// (a heel strike), s.
    pub lowest_at_s: f64,
}

/// How the log is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthImuSettings {
    /// The true mounting: the thigh's axes in sensor coordinates (the rows
    /// of `R_TS`), as [`crate::MountingConfig`] stores them.
    pub mounting_rows: [[f64; 3]; 3],
    /// The sensor's position from the hip, `[x forward, z up]`, m.
    pub sensor_position_m: [f64; 2],
    /// Still pose before the walk, s.
    pub stand_s: f64,
    /// Half-cosine ramp from the still pose into the walk's first angle, s.
    pub ramp_s: f64,
    /// The still pose's thigh angle, deg.
    pub standing_thigh_deg: f64,
    /// The sensor's noise.
    pub noise: ImuNoise,
    /// Gyro bias at the log's start, rad/s, sensor axes.
    pub gyro_bias_rad_s: [f64; 3],
    /// Its drift, rad/s per s.
    pub gyro_bias_drift_rad_s2: [f64; 3],
    /// Accelerometer bias, m/s^2, sensor axes.
    pub acc_bias_m_s2: [f64; 3],
    /// Gravity, m/s^2.
    pub gravity_m_s2: f64,
    /// The hip's vertical motion during the walk (None: a fixed hip).
    pub hip: Option<HipMotion>,
    /// Cutoff of the zero-phase low-pass applied to the walk first, Hz
    /// (None: the walk as it is).
    pub smoothing_hz: Option<f64>,
    /// Seed of the noise: the same settings give the same log.
    pub seed: u64,
}

impl Default for SynthImuSettings {
    fn default() -> Self {
        Self {
            mounting_rows: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            sensor_position_m: [0.0, -0.2],
            stand_s: 5.0,
            ramp_s: 1.5,
            standing_thigh_deg: 0.0,
            noise: ImuNoise::bmi160(),
            gyro_bias_rad_s: [0.0; 3],
            gyro_bias_drift_rad_s2: [0.0; 3],
            acc_bias_m_s2: [0.0; 3],
            gravity_m_s2: STANDARD_GRAVITY_M_S2,
            hip: None,
            smoothing_hz: Some(6.0),
            seed: 1,
        }
    }
}

/// A synthetic log and its truth.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SynthImu {
    /// Time, s (the still pose and ramp first, then the walk).
    pub t_s: Vec<f64>,
    /// Specific force, m/s^2, sensor axes.
    pub acc_m_s2: Vec<[f64; 3]>,
    /// Angular rate, rad/s, sensor axes.
    pub gyro_rad_s: Vec<[f64; 3]>,
    /// The true thigh angle, deg.
    pub thigh_deg: Vec<f64>,
    /// Index of the walk's first sample (after the still pose and ramp).
    pub walk_from: usize,
    /// The walk's own time of sample `walk_from` is `t_s[walk_from] -
    /// walk_offset_s`.
    pub walk_offset_s: f64,
}

/// Why a log could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SynthImuError {
    /// The walk's columns differ in length or have fewer than 2 rows.
    #[error("the walk needs at least 2 rows of equal length (t_s {t}, thigh_deg {thigh})")]
    Shape {
        /// Rows of `t_s`.
        t: usize,
        /// Rows of `thigh_deg`.
        thigh: usize,
    },
    /// A non-finite value or a time that does not increase.
    #[error("walk row {row}: {what}")]
    Row {
        /// 0-based row.
        row: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// A setting is out of range.
    #[error("synth-imu: {0}")]
    Setting(&'static str),
}

/// `R_TS` rows of a sensor turned by roll (about x), then pitch (about y),
/// then yaw (about z), deg: `R_TS = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn mounting_from_angles_deg(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
    let (a, b, c) = (roll.to_radians(), pitch.to_radians(), yaw.to_radians());
    let rx = [
        [1.0, 0.0, 0.0],
        [0.0, a.cos(), -a.sin()],
        [0.0, a.sin(), a.cos()],
    ];
    let ry = [
        [b.cos(), 0.0, b.sin()],
        [0.0, 1.0, 0.0],
        [-b.sin(), 0.0, b.cos()],
    ];
    let rz = [
        [c.cos(), -c.sin(), 0.0],
        [c.sin(), c.cos(), 0.0],
        [0.0, 0.0, 1.0],
    ];
    mul(&rz, &mul(&ry, &rx))
}

fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

/// Second derivatives of the natural cubic spline through `(t, y)` (the
/// tridiagonal system solved by the Thomas algorithm).
fn spline_second_derivatives(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    for i in 1..n - 1 {
        let (h0, h1) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        let (a, b, cc) = (h0, 2.0 * (h0 + h1), h1);
        let r = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
        let denom = b - a * c[i - 1];
        c[i] = cc / denom;
        d[i] = (r - a * d[i - 1]) / denom;
    }
    for i in (1..n - 1).rev() {
        m[i] = d[i] - c[i] * m[i + 1];
    }
    m
}

/// `y` low-passed by a second-order Butterworth section at `cutoff_hz`
/// (bilinear transform, prewarped), forward then backward, each pass
/// starting at rest on its first value.
fn zero_phase_lowpass(y: &[f64], dt: f64, cutoff_hz: f64) -> Vec<f64> {
    let k = (core::f64::consts::PI * cutoff_hz * dt).tan();
    let q = core::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - k / q + k * k) * norm;
    let pass = |x: &mut Vec<f64>| {
        let Some(&first) = x.first() else { return };
        let (mut x1, mut x2, mut y1, mut y2) = (first, first, first, first);
        for v in x.iter_mut() {
            let out = b0 * *v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = *v;
            y2 = y1;
            y1 = out;
            *v = out;
        }
    };
    let mut out = y.to_vec();
    pass(&mut out);
    out.reverse();
    pass(&mut out);
    out.reverse();
    out
}

/// The log for a walk (`t_s` strictly increasing, `thigh_deg` finite).
pub fn synthesize_imu(
    t_s: &[f64],
    thigh_deg: &[f64],
    s: &SynthImuSettings,
) -> Result<SynthImu, SynthImuError> {
    if t_s.len() != thigh_deg.len() || t_s.len() < 2 {
        return Err(SynthImuError::Shape {
            t: t_s.len(),
            thigh: thigh_deg.len(),
        });
    }
    for (row, (t, y)) in t_s.iter().zip(thigh_deg).enumerate() {
        if !(t.is_finite() && y.is_finite()) {
            return Err(SynthImuError::Row {
                row,
                what: "not finite",
            });
        }
        if row > 0 && !(*t > t_s[row - 1]) {
            return Err(SynthImuError::Row {
                row,
                what: "time does not increase",
            });
        }
    }
    let ok = |v: f64, lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
    if !(ok(s.stand_s, 0.0, 86_400.0) && ok(s.ramp_s, 0.0, 60.0)) {
        return Err(SynthImuError::Setting(
            "stand_s within [0, 86400] s, ramp_s within [0, 60] s",
        ));
    }
    if !(ok(s.gravity_m_s2, 1.0, 20.0) && ok(s.standing_thigh_deg, -90.0, 90.0)) {
        return Err(SynthImuError::Setting(
            "gravity within [1, 20] m/s^2, standing angle within +-90 deg",
        ));
    }
    let n_density = [
        s.noise.gyro_density_rad_s_rt_hz,
        s.noise.acc_density_m_s2_rt_hz,
    ];
    if !n_density.iter().all(|v| ok(*v, 0.0, 1.0))
        || !s.noise.bandwidth_hz.is_none_or(|b| ok(b, 0.0, 1e5))
    {
        return Err(SynthImuError::Setting(
            "noise densities within [0, 1], bandwidth within [0, 1e5] Hz",
        ));
    }
    let flat = s
        .mounting_rows
        .iter()
        .flatten()
        .chain(&s.sensor_position_m)
        .chain(&s.gyro_bias_rad_s)
        .chain(&s.gyro_bias_drift_rad_s2)
        .chain(&s.acc_bias_m_s2);
    if !flat.into_iter().all(|v| ok(*v, -100.0, 100.0)) {
        return Err(SynthImuError::Setting(
            "mounting, position and biases must be finite (within +-100)",
        ));
    }
    if let Some(h) = s.hip
        && !(ok(h.vertical_m, 0.0, 1.0) && ok(h.stride_s, 0.2, 10.0) && h.lowest_at_s.is_finite())
    {
        return Err(SynthImuError::Setting(
            "hip: vertical within [0, 1] m, stride within [0.2, 10] s",
        ));
    }

    // The median interval sets the still pose's and ramp's rate.
    let mut intervals: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
    intervals.sort_by(f64::total_cmp);
    let dt = intervals[intervals.len() / 2];
    let smoothed;
    let thigh_deg = match s.smoothing_hz {
        Some(fc) if ok(fc, 0.1, 0.45 / dt) => {
            smoothed = zero_phase_lowpass(thigh_deg, dt, fc);
            &smoothed[..]
        }
        Some(_) => {
            return Err(SynthImuError::Setting(
                "smoothing cutoff within [0.1 Hz, 0.45 of the sample rate]",
            ));
        }
        None => thigh_deg,
    };
    let stand_n = (s.stand_s / dt).round() as usize;
    let ramp_n = (s.ramp_s / dt).round() as usize;
    let prefix = stand_n + ramp_n;
    let offset = prefix as f64 * dt - t_s[0];
    let theta0 = s.standing_thigh_deg.to_radians();
    let first = thigh_deg[0].to_radians();
    let mut t = Vec::with_capacity(prefix + t_s.len());
    let mut theta = Vec::with_capacity(prefix + t_s.len());
    for k in 0..prefix {
        t.push(k as f64 * dt);
        let ramp = if k < stand_n {
            0.0
        } else {
            0.5 * (1.0 - (core::f64::consts::PI * (k - stand_n) as f64 / ramp_n as f64).cos())
        };
        theta.push(theta0 + (first - theta0) * ramp);
    }
    for (ti, yi) in t_s.iter().zip(thigh_deg) {
        t.push(ti + offset);
        theta.push(yi.to_radians());
    }
    let m = spline_second_derivatives(&t, &theta);
    let n = t.len();

    let fs = 1.0 / dt;
    let bandwidth = s.noise.bandwidth_hz.unwrap_or(fs / 2.0);
    let normal = |sd: f64| Normal::new(0.0, sd).map_err(|_| SynthImuError::Setting("noise"));
    let gyro_noise = normal(s.noise.gyro_density_rad_s_rt_hz * bandwidth.sqrt())?;
    let acc_noise = normal(s.noise.acc_density_m_s2_rt_hz * bandwidth.sqrt())?;
    let mut rng = StdRng::seed_from_u64(s.seed);
    let rows = s.mounting_rows;
    // v_S = R_TS^T v_T.
    let to_sensor = |v: [f64; 3]| -> [f64; 3] {
        let mut out = [0.0; 3];
        for (j, o) in out.iter_mut().enumerate() {
            *o = rows[0][j] * v[0] + rows[1][j] * v[1] + rows[2][j] * v[2];
        }
        out
    };
    let [rx, rz] = s.sensor_position_m;
    let mut out = SynthImu {
        t_s: t.clone(),
        acc_m_s2: Vec::with_capacity(n),
        gyro_rad_s: Vec::with_capacity(n),
        thigh_deg: theta.iter().map(|x| x.to_degrees()).collect(),
        walk_from: prefix,
        walk_offset_s: offset,
    };
    for i in 0..n {
        // The spline's slope at knot i (from the interval after it; the
        // last knot from the one before).
        let rate = if i + 1 < n {
            let h = t[i + 1] - t[i];
            (theta[i + 1] - theta[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0
        } else {
            let h = t[i] - t[i - 1];
            (theta[i] - theta[i - 1]) / h + h * (m[i - 1] + 2.0 * m[i]) / 6.0
        };
        let accel = m[i];
        let th = theta[i];
        let hip = match s.hip {
            Some(h) if i >= prefix => {
                let w = 4.0 * core::f64::consts::PI / h.stride_s;
                let walk_t = t[i] - offset;
                0.5 * h.vertical_m * w * w * (w * (walk_t - h.lowest_at_s)).cos()
            }
            _ => 0.0,
        };
        let g = s.gravity_m_s2 + hip;
        let f_t = [
            g * th.sin() - rz * accel - rx * rate * rate,
            0.0,
            g * th.cos() + rx * accel - rz * rate * rate,
        ];
        let w_t = [0.0, -rate, 0.0];
        let f = to_sensor(f_t);
        let w = to_sensor(w_t);
        let mut acc = [0.0; 3];
        let mut gyro = [0.0; 3];
        for j in 0..3 {
            acc[j] = f[j] + s.acc_bias_m_s2[j] + acc_noise.sample(&mut rng);
            gyro[j] = w[j]
                + s.gyro_bias_rad_s[j]
                + s.gyro_bias_drift_rad_s2[j] * t[i]
                + gyro_noise.sample(&mut rng);
        }
        out.acc_m_s2.push(acc);
        out.gyro_rad_s.push(gyro);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spline_is_exact_on_a_cubic_inside() {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|x| (3.0 * x).sin()).collect();
        let m = spline_second_derivatives(&t, &y);
        // Far from the natural ends the second derivative matches.
        for i in 50..150 {
            assert!((m[i] + 9.0 * (3.0 * t[i]).sin()).abs() < 1e-3, "{i}");
        }
    }

    #[test]
    fn the_low_pass_keeps_slow_and_drops_fast() {
        let dt = 0.005;
        let slow: Vec<f64> = (0..2000)
            .map(|k| (k as f64 * dt * std::f64::consts::TAU).sin())
            .collect();
        let fast: Vec<f64> = (0..2000)
            .map(|k| (k as f64 * dt * std::f64::consts::TAU * 40.0).sin())
            .collect();
        let (s, f) = (
            zero_phase_lowpass(&slow, dt, 6.0),
            zero_phase_lowpass(&fast, dt, 6.0),
        );
        for i in 200..1800 {
            assert!((s[i] - slow[i]).abs() < 1e-3, "{i}");
            assert!(f[i].abs() < 0.01, "{i}");
        }
    }

    #[test]
    fn a_mounting_is_a_rotation() {
        let r = mounting_from_angles_deg(30.0, -50.0, 120.0);
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                assert!((d - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
    }
}
