//! `cargo run --release -p rorag-imu --features synth --example steps -- N`:
//! N estimator steps on a synthetic 200 Hz walk, for counting instructions
//! per step under callgrind (docs/IMU.md §6): run it for two N and divide
//! the difference of the counts by the difference of the N.

use std::hint::black_box;

use rorag_imu::synth::{SynthImuSettings, mounting_from_angles_deg, synthesize_imu};
use rorag_imu::{Estimator, ImuConfig, ImuSample, MountingConfig};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let t: Vec<f64> = (0..n.max(2)).map(|k| k as f64 * 0.005).collect();
    let thigh: Vec<f64> = t
        .iter()
        .map(|x| 5.0 + 20.0 * (2.0 * std::f64::consts::PI * x).sin())
        .collect();
    let rows = mounting_from_angles_deg(40.0, -70.0, 130.0);
    let settings = SynthImuSettings {
        mounting_rows: rows,
        stand_s: 0.0,
        ramp_s: 0.0,
        ..SynthImuSettings::default()
    };
    let log = synthesize_imu(&t, &thigh, &settings).expect("synthetic log");
    let config = ImuConfig {
        mounting: MountingConfig {
            thigh_x_in_sensor: rows[0],
            thigh_y_in_sensor: rows[1],
            thigh_z_in_sensor: rows[2],
            sensor_position_m: settings.sensor_position_m,
            ..MountingConfig::default()
        },
        ..ImuConfig::default()
    };
    let mut estimator = Estimator::new(&config).expect("valid config");
    let mut sum = 0.0;
    for i in 0..n {
        let out = estimator.step(black_box(ImuSample {
            t_s: log.t_s[i],
            acc_m_s2: log.acc_m_s2[i],
            gyro_rad_s: log.gyro_rad_s[i],
        }));
        sum += out.thigh_deg;
    }
    println!("{n} steps, mean angle {:.3} deg", sum / n as f64);
}
