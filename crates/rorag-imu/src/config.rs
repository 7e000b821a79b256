//! The estimator's configuration: the mounting (what
//! [`crate::calibrate()`] finds), the filter and the sensor's limits. Built
//! once and validated ([`ImuConfig::validate`], called by
//! [`crate::Estimator::new`]); the step never fails.
//!
//! Frames (docs/IMU.md §1): the **thigh frame** T has `x` forward, `y` to
//! the wearer's left and `z` up along the thigh (hip above knee), and
//! coincides with the world frame (x walking direction, z up) when the thigh
//! hangs vertical. The **sensor frame** S is the IMU's own, mounted at any
//! orientation. The mounting is the thigh's axes in sensor coordinates: the
//! rows of `R_TS` (sensor -> thigh), so `v_T = R_TS v_S`.

use core::f64::consts::PI;

/// Standard gravity, m/s^2 (CGPM 1901; ISO 80000-3).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// Why a configuration was refused: the offending field as a dotted TOML
/// path (`estimator.crossover_hz`) and the rule it broke.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ImuConfigError {
    /// A value is NaN or infinite.
    #[error("invalid `{field}` = {value}: must be a finite number")]
    NonFinite {
        /// Dotted path of the field.
        field: &'static str,
        /// The refused value.
        value: f64,
    },
    /// A value is outside its range.
    #[error("invalid `{field}` = {value}: must be within [{min}, {max}]")]
    OutOfRange {
        /// Dotted path of the field.
        field: &'static str,
        /// The refused value.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// The three thigh axes are not a rotation (unit, orthogonal,
    /// right-handed `x × y = z`).
    #[error(
        "invalid `{field}`: the thigh axes must be unit vectors, orthogonal and right-handed (x × y = z) within {tolerance} (error {value})"
    )]
    NotARotation {
        /// Dotted path of the first axis that breaks the rule.
        field: &'static str,
        /// The largest deviation found.
        value: f64,
        /// The tolerance.
        tolerance: f64,
    },
    /// The fastest loop is too fast for the longest integrated interval.
    #[error(
        "invalid `{field}` = {value}: 2 pi estimator.init_crossover_hz * estimator.max_gap_s must be <= {max} (the filter's explicit update is accurate only for short steps)"
    )]
    StepTooLong {
        /// Dotted path of the field.
        field: &'static str,
        /// The product `2 pi f0 max_gap_s`.
        value: f64,
        /// Its limit.
        max: f64,
    },
}

impl ImuConfigError {
    /// The offending field's dotted path.
    pub fn field(&self) -> &'static str {
        match self {
            Self::NonFinite { field, .. }
            | Self::OutOfRange { field, .. }
            | Self::NotARotation { field, .. }
            | Self::StepTooLong { field, .. } => field,
        }
    }
}

/// How the IMU sits on the thigh: found by [`crate::calibrate()`] and stored
/// in the `[mounting]` table.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MountingConfig {
    /// The thigh frame's `x` axis (forward when the thigh is vertical) in
    /// sensor coordinates: the first row of `R_TS`.
    pub thigh_x_in_sensor: [f64; 3],
    /// The thigh frame's `y` axis (to the wearer's left; the flexion axis
    /// reversed: flexion is a rotation about `-y`) in sensor coordinates.
    pub thigh_y_in_sensor: [f64; 3],
    /// The thigh frame's `z` axis (up along the thigh) in sensor coordinates.
    pub thigh_z_in_sensor: [f64; 3],
    /// Gyro bias at rest, rad/s, sensor axes (the mean rate of the still
    /// pose); subtracted before the online estimate takes over.
    pub gyro_bias_rad_s: [f64; 3],
    /// The specific force's magnitude in the still pose, m/s^2 (local
    /// gravity as this accelerometer reads it).
    pub gravity_m_s2: f64,
    /// The sensor's position from the hip joint centre in the thigh's
    /// sagittal plane, m: `[x forward, z up]` (a sensor below the hip has a
    /// negative `z`). Its acceleration about the hip is removed from the
    /// accelerometer before the tilt is read (docs/IMU.md §3).
    pub sensor_position_m: [f64; 2],
    /// The thigh's inclination in the still pose the calibration saw, deg
    /// (flexion positive): the zero of the output is that pose minus this.
    pub standing_thigh_deg: f64,
}

impl Default for MountingConfig {
    fn default() -> Self {
        Self {
            thigh_x_in_sensor: [1.0, 0.0, 0.0],
            thigh_y_in_sensor: [0.0, 1.0, 0.0],
            thigh_z_in_sensor: [0.0, 0.0, 1.0],
            gyro_bias_rad_s: [0.0; 3],
            gravity_m_s2: STANDARD_GRAVITY_M_S2,
            sensor_position_m: [0.0, 0.0],
            standing_thigh_deg: 0.0,
        }
    }
}

/// The filter's gains and limits (`[estimator]`; docs/IMU.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct EstimatorConfig {
    /// `fc`: the complementary filter's crossover, Hz; its three poles sit
    /// at `-p`, `p = 2 pi fc`. Default 0.05 Hz: one decade below the
    /// slowest stride frequency the core accepts as walking at a normal
    /// pace (0.5 Hz, a 2 s stride: slow treadmill walking at 0.5 m/s takes
    /// 1.8 s, Fukuchi et al. 2018), so the thigh's own acceleration at the
    /// stride frequency reaches the angle attenuated 30 dB and falling 40
    /// dB per decade above it (docs/IMU.md §2).
    pub crossover_hz: f64,
    /// `f0`: the crossover right after a (re)start, Hz, falling linearly to
    /// `crossover_hz` over `init_s`: the initial tilt and a gyro bias that
    /// differs from the stored one are corrected in seconds instead of
    /// minutes (the ramped start of Madgwick's filter in x-io's Fusion
    /// library). Default 0.5 Hz (ten times `fc`).
    pub init_crossover_hz: f64,
    /// Length of the ramp from `init_crossover_hz` to `crossover_hz`, s.
    /// Default 10 s: the fast loop settles to 1 % of an initial error in
    /// `8.4 / p0` = 2.7 s (a triple pole: `(1 + x + x^2/2) e^-x = 0.01` at
    /// `x = 8.4`), and the ramp takes more than three times that so the
    /// gain changes slowly against the loop's own response.
    pub init_s: f64,
    /// Longest interval between two samples integrated as one, s; longer is
    /// a gap, after which the estimate restarts from the accelerometer.
    /// Default 25 ms: a rate held over a missing sample errs by
    /// `theta'' h^2 / 2`, 0.7 deg at the swing's 40 rad/s^2 and `h` = 25
    /// ms; longer holds would feed degrees of error into the core.
    pub max_gap_s: f64,
    /// The accelerometer corrects the angle only while its magnitude (after
    /// removing the thigh's rotation about the hip) is within
    /// `g (1 +- accel_gate_fraction)`. Default 0.75: the hip's vertical
    /// motion (5 cm peak to peak at twice the stride frequency; Saunders,
    /// Inman & Eberhart 1953) accelerates it by `0.025 (4 pi / T)^2`, 0.63 g
    /// at a fast 0.8 s stride, and passes; heel-strike impacts at the socket
    /// (2-5 g for some 20 ms) do not.
    pub accel_gate_fraction: f64,
    /// Largest correction of the stored gyro bias the online estimate may
    /// make, rad/s (per the flexion axis). Default 0.1 rad/s (5.7 deg/s):
    /// above the zero-rate offsets of consumer MEMS gyroscopes (BMI160
    /// +-3 deg/s, Bosch BST-BMI160-DS000; ICM-42688-P +-0.5 deg/s, TDK
    /// DS-000347) and their drift over temperature, so that a long
    /// accelerometer outage cannot wind the estimate up without bound.
    pub bias_limit_rad_s: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            crossover_hz: 0.05,
            init_crossover_hz: 0.5,
            init_s: 10.0,
            max_gap_s: 0.025,
            accel_gate_fraction: 0.75,
            bias_limit_rad_s: 0.1,
        }
    }
}

/// The sensor's limits (`[sensor]`), for the bad-input checks.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SensorConfig {
    /// The accelerometer's configured full scale, m/s^2. A reading at
    /// `SATURATION_FRACTION` of it or beyond is saturated. Default 8 g
    /// (78.45 m/s^2; BMI160 ranges are 2/4/8/16 g).
    pub acc_full_scale_m_s2: f64,
    /// The gyroscope's configured full scale, rad/s. Default 2000 deg/s
    /// (34.9 rad/s; the BMI160's largest range; the thigh turns at most
    /// about 300 deg/s in walking).
    pub gyro_full_scale_rad_s: f64,
    /// An axis whose reading repeats bit for bit this many samples in a row
    /// is dead (stuck). Default 50: a live axis's noise spans about one LSB
    /// or more (BMI160 gyro at 2000 deg/s: 61 mdeg/s per LSB against 0.07
    /// deg/s noise at 100 Hz bandwidth), so two equal readings in a row
    /// have probability about 0.25 and fifty about 1e-30.
    pub dead_axis_samples: u32,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            acc_full_scale_m_s2: 8.0 * STANDARD_GRAVITY_M_S2,
            gyro_full_scale_rad_s: 2000.0 * PI / 180.0,
            dead_axis_samples: 50,
        }
    }
}

/// A reading at this fraction of the full scale or beyond is saturated: a
/// 16-bit converter's last 33 codes, where a real reading cannot be told
/// from a clipped one.
pub const SATURATION_FRACTION: f64 = 0.999;

/// Tolerance of the mounting rotation's orthonormality: the calibration
/// writes it to 1e-12; 1e-6 leaves room for a hand-edited file rounded to
/// seven digits.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// Largest `2 pi f0 max_gap_s`: the filter's explicit (Euler) update of the
/// bias and angle errs by about half this fraction per step.
pub const MAX_LOOP_STEP: f64 = 0.3;

/// The whole configuration: one IMU config file (`[mounting]`,
/// `[estimator]`, `[sensor]`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ImuConfig {
    /// The mounting (required in a file: it is this sensor on this socket).
    pub mounting: MountingConfig,
    /// The filter.
    #[cfg_attr(feature = "serde", serde(default))]
    pub estimator: EstimatorConfig,
    /// The sensor's limits.
    #[cfg_attr(feature = "serde", serde(default))]
    pub sensor: SensorConfig,
}

fn finite(field: &'static str, value: f64) -> Result<f64, ImuConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ImuConfigError::NonFinite { field, value })
    }
}

fn within(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, ImuConfigError> {
    finite(field, value)?;
    if value >= min && value <= max {
        Ok(value)
    } else {
        Err(ImuConfigError::OutOfRange {
            field,
            value,
            min,
            max,
        })
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl MountingConfig {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), ImuConfigError> {
        let axes = [
            ("mounting.thigh_x_in_sensor", self.thigh_x_in_sensor),
            ("mounting.thigh_y_in_sensor", self.thigh_y_in_sensor),
            ("mounting.thigh_z_in_sensor", self.thigh_z_in_sensor),
        ];
        for (field, axis) in axes {
            for v in axis {
                finite(field, v)?;
            }
        }
        let [x, y, z] = [axes[0].1, axes[1].1, axes[2].1];
        let xy = cross(x, y);
        let deviations = [
            ("mounting.thigh_x_in_sensor", (dot(x, x) - 1.0).abs()),
            ("mounting.thigh_y_in_sensor", (dot(y, y) - 1.0).abs()),
            ("mounting.thigh_z_in_sensor", (dot(z, z) - 1.0).abs()),
            ("mounting.thigh_y_in_sensor", dot(x, y).abs()),
            (
                "mounting.thigh_z_in_sensor",
                (xy[0] - z[0])
                    .abs()
                    .max((xy[1] - z[1]).abs())
                    .max((xy[2] - z[2]).abs()),
            ),
        ];
        for (field, value) in deviations {
            if !(value <= ROTATION_TOLERANCE) {
                return Err(ImuConfigError::NotARotation {
                    field,
                    value,
                    tolerance: ROTATION_TOLERANCE,
                });
            }
        }
        for v in self.gyro_bias_rad_s {
            // Twice the largest zero-rate offset of the datasheets cited at
            // `bias_limit_rad_s`, in case of an older part: 0.1 rad/s.
            within("mounting.gyro_bias_rad_s", v, -0.1, 0.1)?;
        }
        // +-10 %: an accelerometer's sensitivity tolerance is a few percent;
        // g itself varies 0.5 % over the Earth.
        within(
            "mounting.gravity_m_s2",
            self.gravity_m_s2,
            0.9 * STANDARD_GRAVITY_M_S2,
            1.1 * STANDARD_GRAVITY_M_S2,
        )?;
        for v in self.sensor_position_m {
            // A socket sensor sits within a thigh's length of the hip (0.245
            // of body height, Winter 2009, ch. 4: 0.54 m at 2.2 m).
            within("mounting.sensor_position_m", v, -0.6, 0.6)?;
        }
        within(
            "mounting.standing_thigh_deg",
            self.standing_thigh_deg,
            -45.0,
            45.0,
        )?;
        Ok(())
    }

    /// `R_TS` (sensor -> thigh) as rows.
    pub fn rotation_rows(&self) -> [[f64; 3]; 3] {
        [
            self.thigh_x_in_sensor,
            self.thigh_y_in_sensor,
            self.thigh_z_in_sensor,
        ]
    }
}

impl EstimatorConfig {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), ImuConfigError> {
        let fc = within("estimator.crossover_hz", self.crossover_hz, 1e-3, 1.0)?;
        let f0 = within(
            "estimator.init_crossover_hz",
            self.init_crossover_hz,
            fc,
            5.0,
        )?;
        within("estimator.init_s", self.init_s, 0.0, 3600.0)?;
        let gap = within("estimator.max_gap_s", self.max_gap_s, 1e-4, 1.0)?;
        within(
            "estimator.accel_gate_fraction",
            self.accel_gate_fraction,
            0.01,
            1.0,
        )?;
        within(
            "estimator.bias_limit_rad_s",
            self.bias_limit_rad_s,
            0.0,
            1.0,
        )?;
        let step = 2.0 * PI * f0 * gap;
        if !(step <= MAX_LOOP_STEP) {
            return Err(ImuConfigError::StepTooLong {
                field: "estimator.max_gap_s",
                value: step,
                max: MAX_LOOP_STEP,
            });
        }
        Ok(())
    }
}

impl SensorConfig {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), ImuConfigError> {
        // At least 2 g: standing must not read as saturated.
        within(
            "sensor.acc_full_scale_m_s2",
            self.acc_full_scale_m_s2,
            2.0 * STANDARD_GRAVITY_M_S2,
            1e4,
        )?;
        within(
            "sensor.gyro_full_scale_rad_s",
            self.gyro_full_scale_rad_s,
            1.0,
            1e3,
        )?;
        within(
            "sensor.dead_axis_samples",
            f64::from(self.dead_axis_samples),
            2.0,
            1e9,
        )?;
        Ok(())
    }
}

impl ImuConfig {
    /// Checks every table; the first broken rule is the error.
    pub fn validate(&self) -> Result<(), ImuConfigError> {
        self.mounting.validate()?;
        self.estimator.validate()?;
        self.sensor.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(ImuConfig::default().validate(), Ok(()));
    }

    #[test]
    fn every_rule_names_its_field() {
        let mut c = ImuConfig::default();
        c.mounting.thigh_x_in_sensor = [0.0, 1.0, 0.0];
        assert_eq!(
            c.validate().unwrap_err().field(),
            "mounting.thigh_y_in_sensor"
        );
        let mut c = ImuConfig::default();
        c.mounting.thigh_z_in_sensor = [0.0, 0.0, -1.0];
        assert!(matches!(
            c.validate(),
            Err(ImuConfigError::NotARotation {
                field: "mounting.thigh_z_in_sensor",
                ..
            })
        ));
        let mut c = ImuConfig::default();
        c.mounting.thigh_x_in_sensor[0] = f64::NAN;
        assert!(matches!(
            c.validate(),
            Err(ImuConfigError::NonFinite { .. })
        ));
        let mut c = ImuConfig::default();
        c.estimator.init_crossover_hz = 0.01;
        assert_eq!(
            c.validate().unwrap_err().field(),
            "estimator.init_crossover_hz"
        );
        let mut c = ImuConfig::default();
        c.estimator.max_gap_s = 0.5;
        assert!(matches!(
            c.validate(),
            Err(ImuConfigError::StepTooLong { .. })
        ));
        let mut c = ImuConfig::default();
        c.sensor.acc_full_scale_m_s2 = 9.0;
        assert_eq!(
            c.validate().unwrap_err().field(),
            "sensor.acc_full_scale_m_s2"
        );
        let mut c = ImuConfig::default();
        c.sensor.dead_axis_samples = 1;
        assert_eq!(
            c.validate().unwrap_err().field(),
            "sensor.dead_axis_samples"
        );
        let mut c = ImuConfig::default();
        c.mounting.sensor_position_m = [0.0, -0.7];
        assert_eq!(
            c.validate().unwrap_err().field(),
            "mounting.sensor_position_m"
        );
    }
}
