//! The IMU estimator end to end (docs/IMU.md §6): synthetic IMU logs made
//! from the real walks' thigh angles by `rorag_imu::synth` (the exact
//! inverse: gravity, the thigh's rotation, the sensor's acceleration about
//! the hip, the hip's vertical motion, BMI160 noise, a gyro bias with a
//! drift, an accelerometer bias, an arbitrary mounting), calibrated by
//! `rorag_imu::calibrate` as `rorag calibrate-imu` does, then estimated:
//! the angle must come back. And ten minutes of standing with a gyro bias
//! the stored calibration does not know.

use rorag_imu::synth::{HipMotion, ImuNoise, SynthImu, SynthImuSettings, mounting_from_angles_deg};
use rorag_imu::{CalibrationSettings, Estimator, ImuConfig, ImuSample, calibrate};

fn samples(log: &SynthImu) -> impl Iterator<Item = ImuSample> + Clone + '_ {
    (0..log.t_s.len()).map(|i| ImuSample {
        t_s: log.t_s[i],
        acc_m_s2: log.acc_m_s2[i],
        gyro_rad_s: log.gyro_rad_s[i],
    })
}

/// `(rms, max |error|)` of the estimate against the truth from `from`, deg.
fn errors(config: &ImuConfig, log: &SynthImu, from: usize) -> (f64, f64, usize) {
    let mut e = Estimator::new(config).expect("valid config");
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for (i, s) in samples(log).enumerate() {
        let out = e.step(s);
        assert!(out.thigh_deg.is_finite(), "row {i}");
        if i >= from {
            assert!(out.is_valid(), "row {i}: {:?}", out.flags);
            let err = out.thigh_deg - log.thigh_deg[i];
            sum += err * err;
            max = max.max(err.abs());
            n += 1;
        }
    }
    ((sum / n as f64).sqrt(), max, n)
}

/// The angle between two rotations given as rows, deg.
fn rotation_error_deg(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> f64 {
    // trace(A B^T) = 1 + 2 cos(angle)
    let trace: f64 = (0..3)
        .map(|i| (0..3).map(|k| a[i][k] * b[i][k]).sum::<f64>())
        .sum();
    ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
}

/// A consumer IMU (Bosch BMI160, datasheet BST-BMI160-DS000): gyro noise
/// 0.007 deg/s/sqrt(Hz), accelerometer noise 180 ug/sqrt(Hz); a 0.5 deg/s
/// gyro bias per axis (the ICM-42688-P's +-0.5 deg/s zero-rate offset, TDK
/// DS-000347; a sixth of the BMI160's +-3 deg/s) drifting by 0.05 deg/s per
/// minute (BMI160: 0.05 deg/s/K, a socket warming 1 K a minute); a 40 mg
/// accelerometer offset (BMI160 zero-g offset +-40 mg).
fn consumer_imu(mounting: [[f64; 3]; 3], seed: u64) -> SynthImuSettings {
    let bias = 0.5f64.to_radians();
    let drift = (0.05f64 / 60.0).to_radians();
    let offset = 0.040 * 9.80665 / 3f64.sqrt();
    SynthImuSettings {
        mounting_rows: mounting,
        // On the socket's front, 22 cm below the hip: the middle of a
        // 0.43 m thigh (0.245 of a 1.75 m height, Winter 2009, ch. 4),
        // 6 cm in front of its axis.
        sensor_position_m: [0.06, -0.22],
        stand_s: 5.0,
        ramp_s: 1.5,
        standing_thigh_deg: 0.0,
        noise: ImuNoise::bmi160(),
        gyro_bias_rad_s: [bias, -bias, bias],
        gyro_bias_drift_rad_s2: [drift, drift, -drift],
        acc_bias_m_s2: [offset, -offset, offset],
        gravity_m_s2: 9.80665,
        hip: None,
        smoothing_hz: Some(6.0),
        seed,
    }
}

/// Mountings far from the thigh's axes, one per walk.
const MOUNTINGS: [(f64, f64, f64); 3] = [
    (35.0, -60.0, 140.0),
    (170.0, 25.0, -75.0),
    (-100.0, 80.0, 10.0),
];

/// The target of the brief: RMS <= 1.0 deg while walking on every walk,
/// with the hip moving 5 cm up and down twice a stride (lowest at heel
/// strike; Saunders, Inman & Eberhart 1953) and every sensor error above.
#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn the_thigh_angle_comes_back_from_a_synthetic_imu_on_every_real_walk() {
    let walks = rorag_formats::data::real_walks();
    for (k, walk) in walks.iter().enumerate() {
        let (roll, pitch, yaw) = MOUNTINGS[k % MOUNTINGS.len()];
        let rows = mounting_from_angles_deg(roll, pitch, yaw);
        let strikes = &walk.heel_strikes_s;
        assert!(strikes.len() >= 2, "{}: heel strikes needed", walk.name);
        let stride_s = (strikes[strikes.len() - 1] - strikes[0]) / (strikes.len() - 1) as f64;
        let mut settings = consumer_imu(rows, 7 + k as u64);
        settings.hip = Some(HipMotion {
            vertical_m: 0.05,
            stride_s,
            lowest_at_s: strikes[0],
        });
        let log = rorag_imu::synth::synthesize_imu(&walk.t_s, &walk.thigh_deg, &settings)
            .expect("synthetic log");
        let (config, report) =
            calibrate(samples(&log), &CalibrationSettings::default()).expect("calibrates");
        let mount_err = rotation_error_deg(config.mounting.rotation_rows(), rows);
        let (rms, max, n) = errors(&config, &log, log.walk_from);
        let [rx, rz] = config.mounting.sensor_position_m;
        eprintln!(
            "{}: RMS {rms:.3} deg, max {max:.3} deg over {n} walking samples; mounting off by {mount_err:.2} deg, position ({rx:.3}, {rz:.3}) m, planarity {:.0}, skewness {:.2}",
            walk.name, report.planarity, report.rate_skewness
        );
        assert!(rms <= 1.0, "{}: RMS {rms} deg", walk.name);
        // The accelerometer's offset tilts "up" by at most 40 mg / 1 g =
        // 2.3 deg; the rest of the mounting is exact.
        assert!(
            mount_err <= 2.5,
            "{}: mounting off by {mount_err} deg",
            walk.name
        );
        // The fit reads the horizontal specific force, where the hip's
        // vertical bounce does not show: the position comes back within 3 cm.
        assert!(
            (rx - 0.06).abs() <= 0.03 && (rz + 0.22).abs() <= 0.03,
            "{}: ({rx}, {rz})",
            walk.name
        );
    }
}

/// Ten minutes of quiet standing (0.5 deg of postural sway below 0.5 Hz)
/// on a calibration made in another session, whose stored gyro bias is off
/// by 0.5 deg/s on every axis and drifts on: the angle stays within 0.5 deg
/// of the truth over the whole ten minutes, the start included.
#[test]
fn ten_minutes_of_standing_with_an_unknown_gyro_bias_drift_at_most_half_a_degree() {
    let rows = mounting_from_angles_deg(-20.0, 110.0, 45.0);
    // The calibration session: a synthetic sinusoidal walk, no bias.
    let t: Vec<f64> = (0..6000).map(|k| k as f64 * 0.005).collect();
    let walk: Vec<f64> = t
        .iter()
        .map(|x| {
            let p = 2.0 * std::f64::consts::PI * x / 1.1;
            8.0 + 20.0 * p.sin() + 4.0 * (2.0 * p).sin()
        })
        .collect();
    let mut session = consumer_imu(rows, 3);
    session.gyro_bias_rad_s = [0.0; 3];
    session.gyro_bias_drift_rad_s2 = [0.0; 3];
    let log = rorag_imu::synth::synthesize_imu(&t, &walk, &session).unwrap();
    let (config, _) = calibrate(samples(&log), &CalibrationSettings::default()).unwrap();

    // Today: 10 min standing, the bias 0.5 deg/s and drifting.
    let t: Vec<f64> = (0..120_000).map(|k| k as f64 * 0.005).collect();
    let sway: Vec<f64> = t
        .iter()
        .map(|x| {
            0.3 * (2.0 * std::f64::consts::PI * 0.2 * x).sin()
                + 0.2 * (2.0 * std::f64::consts::PI * 0.07 * x).cos()
        })
        .collect();
    let mut today = consumer_imu(rows, 4);
    today.stand_s = 0.0;
    today.ramp_s = 0.0;
    let log = rorag_imu::synth::synthesize_imu(&t, &sway, &today).unwrap();
    let (rms, max, n) = errors(&config, &log, 0);
    eprintln!("10 min standing: RMS {rms:.3} deg, max {max:.3} deg over {n} samples");
    assert!(n == 120_000);
    assert!(max <= 0.5, "max drift {max} deg");
}

/// The calibration's rules, on synthetic walks: a known standing angle
/// moves the zero; a thigh that swings symmetrically (a pure sinusoid) has
/// no direction to read, and a log without a still pose no "up"; both are
/// refused, not guessed.
#[test]
fn the_standing_angle_moves_the_zero_and_ambiguous_logs_are_refused() {
    let t: Vec<f64> = (0..8000).map(|k| k as f64 * 0.005).collect();
    let gait = |x: &f64| {
        let p = 2.0 * std::f64::consts::PI * x / 1.1;
        8.0 + 20.0 * p.sin() + 4.0 * (2.0 * p).sin()
    };
    let walk: Vec<f64> = t.iter().map(gait).collect();
    let rows = mounting_from_angles_deg(60.0, 10.0, -120.0);
    let mut s = consumer_imu(rows, 11);
    s.standing_thigh_deg = 6.0;
    let log = rorag_imu::synth::synthesize_imu(&t, &walk, &s).unwrap();
    let settings = CalibrationSettings {
        standing_thigh_deg: 6.0,
        ..CalibrationSettings::default()
    };
    let (config, _) = calibrate(samples(&log), &settings).unwrap();
    let (rms, _, _) = errors(&config, &log, log.walk_from);
    assert!(rms <= 1.0, "with the standing angle given: RMS {rms}");
    // Taken as vertical instead, the whole walk reads 6 deg low.
    let (config, _) = calibrate(samples(&log), &CalibrationSettings::default()).unwrap();
    let (rms, _, _) = errors(&config, &log, log.walk_from);
    assert!(
        (rms - 6.0).abs() <= 1.0,
        "standing taken as vertical: RMS {rms}"
    );

    let symmetric: Vec<f64> = t
        .iter()
        .map(|x| 20.0 * (2.0 * std::f64::consts::PI * x / 1.1).sin())
        .collect();
    let log = rorag_imu::synth::synthesize_imu(&t, &symmetric, &consumer_imu(rows, 12)).unwrap();
    let e = calibrate(samples(&log), &CalibrationSettings::default()).unwrap_err();
    assert!(
        matches!(e, rorag_imu::CalibrationError::DirectionAmbiguous { .. }),
        "{e}"
    );
    let mut s = consumer_imu(rows, 13);
    s.stand_s = 0.0;
    let log = rorag_imu::synth::synthesize_imu(&t, &walk, &s).unwrap();
    let e = calibrate(samples(&log), &CalibrationSettings::default()).unwrap_err();
    assert!(
        matches!(e, rorag_imu::CalibrationError::NoStillPose { .. }),
        "{e}"
    );
}
