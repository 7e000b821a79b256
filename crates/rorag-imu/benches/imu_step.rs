//! `cargo bench -p rorag-imu --features synth --bench imu_step`: the cost of
//! one `Estimator::step` on a synthetic 200 Hz walk (a 60 s sinusoidal
//! thigh through `rorag_imu::synth`, BMI160 noise, an arbitrary mounting),
//! ns per sample. docs/IMU.md §6 has the figure.

use std::hint::black_box;

use criterion::{Criterion, Throughput};
use rorag_imu::synth::{SynthImuSettings, mounting_from_angles_deg, synthesize_imu};
use rorag_imu::{Estimator, ImuConfig, ImuSample, MountingConfig};

fn main() {
    let t: Vec<f64> = (0..12_000).map(|k| k as f64 * 0.005).collect();
    let thigh: Vec<f64> = t
        .iter()
        .map(|x| 5.0 + 20.0 * (2.0 * std::f64::consts::PI * x).sin())
        .collect();
    let rows = mounting_from_angles_deg(40.0, -70.0, 130.0);
    let settings = SynthImuSettings {
        mounting_rows: rows,
        ..SynthImuSettings::default()
    };
    let log = synthesize_imu(&t, &thigh, &settings).expect("synthetic log");
    let samples: Vec<ImuSample> = (0..log.t_s.len())
        .map(|i| ImuSample {
            t_s: log.t_s[i],
            acc_m_s2: log.acc_m_s2[i],
            gyro_rad_s: log.gyro_rad_s[i],
        })
        .collect();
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
    let lap = log.t_s.last().copied().unwrap_or(0.0) + 0.005;
    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("imu_step");
    group.throughput(Throughput::Elements(1));
    group.bench_function("step_200hz_walk", |b| {
        let mut estimator = Estimator::new(&config).expect("valid config");
        let (mut i, mut laps) = (0usize, 0u64);
        b.iter(|| {
            let mut s = samples[i];
            s.t_s += laps as f64 * lap;
            i += 1;
            if i == samples.len() {
                i = 0;
                laps += 1;
            }
            black_box(estimator.step(black_box(s)))
        });
    });
    group.finish();
    c.final_summary();
}
