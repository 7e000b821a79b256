//! Mounting calibration (docs/IMU.md §3): from a log that starts with the
//! wearer standing still and then walking, the thigh frame in sensor axes,
//! the gyro bias at rest, the local gravity and the sensor's position from
//! the hip. No allocation: a few passes over a cloneable iterator of
//! samples, each accumulating sums.
//!
//! 1. **Still pose**: the first run of at least `still_min_s` of samples
//!    with `|w| < still_rate_rad_s` and `||f| - g| < still_acc_tolerance_m_s2`.
//!    Its mean specific force is "up" (`u`) in sensor axes, its magnitude
//!    the local gravity, its mean rate the gyro bias at rest `b`.
//! 2. **Walking plane**: over the `walk_window_s` after it, the samples
//!    turning faster than `walk_rate_rad_s` give the second moment
//!    `M = sum (w - b)(w - b)^T`; walking turns the thigh about its flexion
//!    axis, so `M`'s dominant eigenvector is that axis (nalgebra's
//!    `SymmetricEigen`). It must dominate (`lambda_1 / lambda_2 >=
//!    MIN_PLANARITY`) and be near horizontal (within `MAX_AXIS_TILT_DEG` of
//!    `u`'s normal plane); it is then projected onto that plane.
//! 3. **Which way is flexion**: the axis's sign is chosen so that the
//!    flexion rate's third moment is positive. Reason: the thigh flexes
//!    forward in swing (about 40 % of the stride) and extends back in
//!    stance (about 60 %; Perry & Burnfield 2010, Gait Analysis, ch. 2)
//!    through about the same angle, so the forward rate is the larger and
//!    briefer one: the rate's distribution is skewed toward flexion. (On
//!    the bundled walks the skew is 0.3-0.5; the other rule, "the walking
//!    thigh's mean angle is flexed", agrees on all of them but leans on the
//!    standing pose being vertical.)
//! 4. **Frame**: `y_T = -axis` (flexion is a rotation about `-y`), the
//!    forward direction `w = y_T x u`; the still pose is the inclination
//!    `theta_0` (`standing_thigh_deg`, default 0: the standing thigh taken
//!    as vertical), so `z_T = cos theta_0 u - sin theta_0 w`,
//!    `x_T = sin theta_0 u + cos theta_0 w`.
//! 5. **Sensor position**: two passes of the estimator over the log; on the
//!    walking samples the specific force's horizontal component,
//!    `h = f_x cos theta - f_z sin theta` (gravity and the hip's vertical
//!    bounce, the largest acceleration of the hip, have none), is the
//!    thigh's acceleration about the hip along the horizontal, linear in the
//!    position `(r_x, r_z)` (crate::estimator), solved by least squares
//!    with the angular acceleration from central differences (the
//!    constants `c` take an accelerometer offset):
//!
//! ```text
//! h = r_x (-theta'^2 cos theta - theta'' sin theta)
//!   + r_z (-theta'' cos theta + theta'^2 sin theta) + c_x cos theta - c_z sin theta
//! ```

use core::f64::consts::PI;

use libm::{asin, cos, sin, sqrt};
use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3, Vector4};

use crate::config::{
    EstimatorConfig, ImuConfig, ImuConfigError, MountingConfig, STANDARD_GRAVITY_M_S2, SensorConfig,
};
use crate::estimator::{Estimator, ImuSample};

/// The dominant eigenvalue of the walking rates' second moment must be at
/// least this many times the next: the off-axis rate's RMS at most half the
/// flexion rate's (hip ab/adduction and rotation in walking span about a
/// quarter of its flexion range; Perry & Burnfield 2010).
pub const MIN_PLANARITY: f64 = 4.0;

/// The flexion axis must be within this of horizontal, deg (the thigh's
/// rotation in the transverse plane stays within about 10 deg in walking;
/// a steeper axis is turning on the spot, not walking).
pub const MAX_AXIS_TILT_DEG: f64 = 30.0;

/// The flexion rate's skewness (`m3 / m2^1.5`) must reach this for its sign
/// to decide which way is flexion (the bundled walks show 0.3-0.5; a
/// symmetric rate leaves the direction unknown).
pub const MIN_SKEWNESS: f64 = 0.1;

/// The end of a still run left out of its averages, s (module docs).
pub const STILL_TRIM_S: f64 = 0.5;

/// How the calibration reads its log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationSettings {
    /// The thigh's inclination in the still pose, deg (flexion positive);
    /// 0 takes the standing thigh as vertical.
    pub standing_thigh_deg: f64,
    /// Shortest still pose, s. Default 2 s: the protocol asks for 3 s of
    /// quiet standing; 2 s of 100+ samples averages the noise to well below
    /// the bias's own repeatability.
    pub still_min_s: f64,
    /// A sample turning slower than this is still, rad/s. Default 0.15
    /// rad/s: above three axes at the largest consumer zero-rate offset
    /// (3 deg/s each, BMI160) and postural sway (under 1 deg at under 0.5
    /// Hz); a walking thigh turns at up to 4-5 rad/s and is never that slow
    /// for 2 s.
    pub still_rate_rad_s: f64,
    /// A still sample's specific force is within this of standard gravity,
    /// m/s^2. Default 1.0: a 10 % sensitivity or offset error still reads
    /// as still; walking adds more.
    pub still_acc_tolerance_m_s2: f64,
    /// How long after the still pose the walking plane is looked for, s.
    /// Default 30 s: some 25 strides.
    pub walk_window_s: f64,
    /// A sample turning faster than this (bias removed) is walking, rad/s.
    /// Default 0.5 rad/s: a tenth of the swing's peak rate, which drops the
    /// turning points and whatever sway lies between the steps.
    pub walk_rate_rad_s: f64,
    /// The filter used for the sensor-position passes and written to the
    /// result.
    pub estimator: EstimatorConfig,
    /// The sensor's limits, written to the result.
    pub sensor: SensorConfig,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            standing_thigh_deg: 0.0,
            still_min_s: 2.0,
            still_rate_rad_s: 0.15,
            still_acc_tolerance_m_s2: 1.0,
            walk_window_s: 30.0,
            walk_rate_rad_s: 0.5,
            estimator: EstimatorConfig::default(),
            sensor: SensorConfig::default(),
        }
    }
}

/// What the calibration saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationReport {
    /// The still pose used, s: `[from, until)`.
    pub still_from_s: f64,
    /// End of the still pose, s.
    pub still_until_s: f64,
    /// Its samples.
    pub still_samples: u64,
    /// Walking samples used for the plane and the position.
    pub walking_samples: u64,
    /// `lambda_1 / lambda_2` of the walking rates.
    pub planarity: f64,
    /// The flexion axis's angle from horizontal before projection, deg.
    pub axis_tilt_deg: f64,
    /// The flexion rate's skewness (positive by construction).
    pub rate_skewness: f64,
}

/// Why a log could not be calibrated.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// No still pose of `still_min_s`.
    #[error(
        "no still pose of {min_s} s (|gyro| < {rate_rad_s} rad/s, |acc| within {tolerance_m_s2} m/s^2 of g): the log must start with the wearer standing still"
    )]
    NoStillPose {
        /// The length needed, s.
        min_s: f64,
        /// The rate limit, rad/s.
        rate_rad_s: f64,
        /// The specific-force tolerance, m/s^2.
        tolerance_m_s2: f64,
    },
    /// Too few walking samples after the still pose.
    #[error(
        "only {samples} walking samples (|gyro - bias| > {rate_rad_s} rad/s) in the {window_s} s after the still pose; {needed} are needed"
    )]
    NoWalking {
        /// Found.
        samples: u64,
        /// Needed.
        needed: u64,
        /// The rate threshold, rad/s.
        rate_rad_s: f64,
        /// The window, s.
        window_s: f64,
    },
    /// The walking rates have no dominant axis.
    #[error(
        "the walking rotation has no dominant axis (eigenvalue ratio {ratio:.2} < {min}): not walking in a plane"
    )]
    NotPlanar {
        /// `lambda_1 / lambda_2`.
        ratio: f64,
        /// Its minimum.
        min: f64,
    },
    /// The rotation axis is far from horizontal.
    #[error("the walking rotation axis is {tilt_deg:.1} deg from horizontal (at most {max_deg})")]
    AxisNotHorizontal {
        /// Its tilt, deg.
        tilt_deg: f64,
        /// The limit, deg.
        max_deg: f64,
    },
    /// The rate's skewness is too small to tell flexion from extension.
    #[error(
        "the walking rate is too symmetric (skewness {skewness:.3}, at least {min} needed) to tell flexion from extension"
    )]
    DirectionAmbiguous {
        /// `|m3| / m2^1.5`.
        skewness: f64,
        /// Its minimum.
        min: f64,
    },
    /// The result broke a rule of the configuration (a sensor position
    /// beyond a thigh's length, a bias beyond any datasheet's).
    #[error("the calibration's result is refused: {0}")]
    Invalid(#[from] ImuConfigError),
}

fn finite(s: &ImuSample) -> bool {
    s.t_s.is_finite()
        && s.acc_m_s2.iter().all(|x| x.is_finite())
        && s.gyro_rad_s.iter().all(|x| x.is_finite())
}

fn norm(v: [f64; 3]) -> f64 {
    sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
}

/// A run of still samples: `(from, until, samples, sum f, sum w)`.
type StillRun = (f64, f64, u64, [f64; 3], [f64; 3]);

/// The first still run of `still_min_s`.
fn still_pose<I: Iterator<Item = ImuSample>>(
    samples: I,
    s: &CalibrationSettings,
) -> Option<StillRun> {
    let mut run: Option<StillRun> = None;
    for x in samples {
        let still = finite(&x)
            && norm(x.gyro_rad_s) < s.still_rate_rad_s
            && (norm(x.acc_m_s2) - STANDARD_GRAVITY_M_S2).abs() < s.still_acc_tolerance_m_s2;
        match (&mut run, still) {
            (Some((from, until, n, f, w)), true) if x.t_s > *until => {
                *until = x.t_s;
                *n += 1;
                for i in 0..3 {
                    f[i] += x.acc_m_s2[i];
                    w[i] += x.gyro_rad_s[i];
                }
                let _ = from;
            }
            (None, true) => run = Some((x.t_s, x.t_s, 1, x.acc_m_s2, x.gyro_rad_s)),
            _ => {
                if let Some(r) = run
                    && r.1 - r.0 >= s.still_min_s
                {
                    return Some(r);
                }
                run = None;
            }
        }
    }
    run.filter(|r| r.1 - r.0 >= s.still_min_s)
}

/// Calibrates the mounting from `samples` (a log that starts still, then
/// walks); the whole configuration (with `settings`' estimator and sensor
/// tables) and what it saw.
pub fn calibrate<I>(
    samples: I,
    settings: &CalibrationSettings,
) -> Result<(ImuConfig, CalibrationReport), CalibrationError>
where
    I: Iterator<Item = ImuSample> + Clone,
{
    let no_still = CalibrationError::NoStillPose {
        min_s: settings.still_min_s,
        rate_rad_s: settings.still_rate_rad_s,
        tolerance_m_s2: settings.still_acc_tolerance_m_s2,
    };
    let (from, until, _, _, _) = still_pose(samples.clone(), settings).ok_or(no_still)?;
    // The run's last part is the motion's onset, slow enough to pass as
    // still (a thigh starting to swing turns below `still_rate_rad_s` for a
    // few tenths of a second): averaged over the run without its last
    // `STILL_TRIM_S` (at most a quarter of it).
    let end = until - STILL_TRIM_S.min(0.25 * (until - from));
    let (mut n, mut f_sum, mut w_sum) = (0u64, [0.0; 3], [0.0; 3]);
    for x in samples.clone().filter(|x| x.t_s >= from && x.t_s <= end) {
        n += 1;
        for i in 0..3 {
            f_sum[i] += x.acc_m_s2[i];
            w_sum[i] += x.gyro_rad_s[i];
        }
    }
    let inv = 1.0 / n as f64;
    let f_mean = Vector3::new(f_sum[0] * inv, f_sum[1] * inv, f_sum[2] * inv);
    let bias = [w_sum[0] * inv, w_sum[1] * inv, w_sum[2] * inv];
    let gravity = f_mean.norm();
    let up = f_mean / gravity;
    let b = Vector3::from(bias);

    let walking = |x: &ImuSample| {
        finite(x)
            && x.t_s > until
            && x.t_s <= until + settings.walk_window_s
            && (Vector3::from(x.gyro_rad_s) - b).norm() > settings.walk_rate_rad_s
    };
    let mut m = Matrix3::zeros();
    let mut count = 0u64;
    for x in samples.clone().filter(walking) {
        let w = Vector3::from(x.gyro_rad_s) - b;
        m += w * w.transpose();
        count += 1;
    }
    // One second of walking at 100 Hz: a stride at least.
    let needed = 100;
    if count < needed {
        return Err(CalibrationError::NoWalking {
            samples: count,
            needed,
            rate_rad_s: settings.walk_rate_rad_s,
            window_s: settings.walk_window_s,
        });
    }
    let eig = SymmetricEigen::new(m);
    let mut order = [0usize, 1, 2];
    order.sort_unstable_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let (l1, l2) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    let planarity = if l2 > 0.0 { l1 / l2 } else { f64::INFINITY };
    if !(planarity >= MIN_PLANARITY) {
        return Err(CalibrationError::NotPlanar {
            ratio: planarity,
            min: MIN_PLANARITY,
        });
    }
    let axis: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned();
    let along_up = axis.dot(&up);
    let axis_tilt_deg = asin(along_up.abs().min(1.0)) * 180.0 / PI;
    if !(axis_tilt_deg <= MAX_AXIS_TILT_DEG) {
        return Err(CalibrationError::AxisNotHorizontal {
            tilt_deg: axis_tilt_deg,
            max_deg: MAX_AXIS_TILT_DEG,
        });
    }
    let mut axis = (axis - up * along_up).normalize();

    let (mut m2, mut m3) = (0.0, 0.0);
    for x in samples.clone().filter(walking) {
        let r = (Vector3::from(x.gyro_rad_s) - b).dot(&axis);
        m2 += r * r;
        m3 += r * r * r;
    }
    let skewness = (m3 / count as f64) / libm::pow(m2 / count as f64, 1.5);
    if !(skewness.abs() >= MIN_SKEWNESS) {
        return Err(CalibrationError::DirectionAmbiguous {
            skewness: skewness.abs(),
            min: MIN_SKEWNESS,
        });
    }
    if skewness < 0.0 {
        axis = -axis;
    }

    let y = -axis;
    let forward = y.cross(&up);
    let theta0 = settings.standing_thigh_deg * PI / 180.0;
    let z = up * cos(theta0) - forward * sin(theta0);
    let x_axis = up * sin(theta0) + forward * cos(theta0);
    let mut config = ImuConfig {
        mounting: MountingConfig {
            thigh_x_in_sensor: [x_axis[0], x_axis[1], x_axis[2]],
            thigh_y_in_sensor: [y[0], y[1], y[2]],
            thigh_z_in_sensor: [z[0], z[1], z[2]],
            gyro_bias_rad_s: bias,
            gravity_m_s2: gravity,
            sensor_position_m: [0.0, 0.0],
            standing_thigh_deg: settings.standing_thigh_deg,
        },
        estimator: settings.estimator,
        sensor: settings.sensor,
    };
    config.validate()?;
    // Two passes: the second reads the angle with the first's position
    // removed, which takes the thigh's own acceleration out of the angle
    // the regression leans on.
    for _ in 0..2 {
        config.mounting.sensor_position_m = sensor_position(samples.clone(), &config, &walking)?;
        config.validate()?;
    }
    Ok((
        config,
        CalibrationReport {
            still_from_s: from,
            still_until_s: until,
            still_samples: n,
            walking_samples: count,
            planarity,
            axis_tilt_deg,
            rate_skewness: skewness.abs(),
        },
    ))
}

/// The least-squares sensor position `(r_x, r_z)` (module docs, step 5),
/// fitted on the horizontal specific force, with a constant per thigh axis
/// beside it: an accelerometer offset reads as constants, not as position.
fn sensor_position<I, W>(
    samples: I,
    config: &ImuConfig,
    walking: &W,
) -> Result<[f64; 2], CalibrationError>
where
    I: Iterator<Item = ImuSample>,
    W: Fn(&ImuSample) -> bool,
{
    let mut estimator = Estimator::new(config)?;
    let rows = config.mounting.rotation_rows();
    let mut normal = Matrix4::<f64>::zeros();
    let mut rhs = Vector4::<f64>::zeros();
    // The angular acceleration at a sample is the central difference of the
    // rates around it (a backward difference lags half a sample, which the
    // fit would read as position): the loop works one sample behind.
    // `(t, rate, theta, f_x, f_z, walking)` of the last two valid samples.
    type Row = (f64, f64, f64, f64, f64, bool);
    let mut window: [Option<Row>; 2] = [None, None];
    for x in samples {
        let out = estimator.step(x);
        if !out.is_valid() || out.flags.any(crate::ImuFlags::TIME_REFUSED) {
            window = [None, None];
            continue;
        }
        let f = x.acc_m_s2;
        let row: Row = (
            x.t_s,
            out.thigh_rate_deg_s * PI / 180.0,
            out.thigh_deg * PI / 180.0,
            rows[0][0] * f[0] + rows[0][1] * f[1] + rows[0][2] * f[2],
            rows[2][0] * f[0] + rows[2][1] * f[1] + rows[2][2] * f[2],
            walking(&x),
        );
        let [before, middle] = window;
        window = [middle, Some(row)];
        let (Some(b), Some(m)) = (before, middle) else {
            continue;
        };
        let (_, rate, theta, fx, fz, is_walking) = m;
        if !is_walking || !(row.0 > b.0) {
            continue;
        }
        let accel = (row.1 - b.1) / (row.0 - b.0);
        let r2 = rate * rate;
        let (c, sn) = (cos(theta), sin(theta));
        // The horizontal component (along (cos theta, -sin theta) in the
        // thigh's x-z plane) of the specific force: gravity and any
        // vertical acceleration of the hip drop out, the thigh's
        // acceleration about the hip and a constant offset stay.
        let a = Vector4::new(-r2 * c - accel * sn, -accel * c + r2 * sn, c, -sn);
        normal += a * a.transpose();
        rhs += a * (fx * c - fz * sn);
    }
    match normal.cholesky() {
        Some(c) => {
            let u = c.solve(&rhs);
            Ok([u[0], u[1]])
        }
        None => Ok([0.0, 0.0]),
    }
}
