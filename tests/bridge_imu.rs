//! `rorag bridge imu` as a real process on a fake IIO device (a sysfs tree
//! in a temporary directory, a FIFO standing in for `/dev/iio:deviceN`),
//! over real iceoryx2, with a real `rorag run` where the daemon matters:
//!
//! - every layout (s16 little-endian, 24 bits in a big-endian 32-bit word
//!   shifted by 8, with and without the timestamp channel, offsets) decodes
//!   to what was written: the published thigh angle is bit for bit the
//!   estimator's on the quantised values the test wrote, and bad input
//!   (saturation, a stuck axis) is counted, never a NaN published;
//! - the chain on the real walks: a synthetic IMU log of each walk
//!   (`rorag_imu::synth`, an arbitrary mounting, calibrated from the log
//!   as `rorag calibrate-imu` does) played into the FIFO, the bridge
//!   publishes, the daemon answers; the daemon's thigh is the walk's within
//!   the estimator's documented error (docs/IMU.md §6), and the chain's
//!   cycle and knee RMSE are those of the core run on the true thigh
//!   (`rorag replay`) within 5 %; then the device disappears: the bridge
//!   says so and exits 1, the daemon's deadline puts the knee at `i_safe_a`;
//! - sysfs polling (`in_*_raw`) where the device has no buffer;
//! - a malformed `scan_elements` is a clear error naming the file.

use std::time::{Duration, Instant};

use rorag_analysis::metrics::{WARMUP_CYCLES, cycle_metrics, knee_metrics};
use rorag_core::{Generator, Status};
use rorag_imu::synth::{SynthImu, SynthImuSettings, mounting_from_angles_deg, synthesize_imu};
use rorag_imu::{Estimator, ImuConfig, ImuSample};
use rorag_protocol::services as ipc;
use rorag_protocol::{IMU_BRIDGE_DEVICE_LOST, SENSOR_FLAG_NO_KNEE, STATUS_TIMEOUT_COMMAND};
use rorag_suite::daemon::{Client, Proc, instance, ipc_table, start_daemon, write_config};
use rorag_suite::iio::{
    FakeIio, FakeLayout, ImuBridgeClient, play_log, start_imu_bridge, write_imu_bridge_config,
    write_imu_config,
};
use rorag_suite::temp_dir;

/// A short synthetic log: 3 s standing, then a thigh swinging 25 deg at
/// a 1.1 s stride, sampled at 200 Hz, the sensor 20 cm below the hip.
fn short_log(seed: u64) -> (SynthImu, SynthImuSettings) {
    let n = 4 * 200;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 200.0).collect();
    let thigh: Vec<f64> = t
        .iter()
        .map(|t| 10.0 + 25.0 * (2.0 * std::f64::consts::PI * t / 1.1).sin())
        .collect();
    let s = SynthImuSettings {
        stand_s: 1.0,
        ramp_s: 0.5,
        seed,
        ..SynthImuSettings::default()
    };
    (synthesize_imu(&t, &thigh, &s).expect("synthetic log"), s)
}

/// The estimator's config for a log made with `s` (its true mounting).
fn true_config(s: &SynthImuSettings) -> ImuConfig {
    let mut c = ImuConfig::default();
    c.mounting.thigh_x_in_sensor = s.mounting_rows[0];
    c.mounting.thigh_y_in_sensor = s.mounting_rows[1];
    c.mounting.thigh_z_in_sensor = s.mounting_rows[2];
    c.mounting.sensor_position_m = s.sensor_position_m;
    c
}

/// What the writer encoded, read back as the bridge must: `raw * scale`
/// with the scale as the attribute's text says, plus the offsets.
fn quantised(
    layout: FakeLayout,
    iio: &FakeIio,
    acc: [f64; 3],
    gyro: [f64; 3],
) -> ([f64; 3], [f64; 3]) {
    let read = |name: &str| -> f64 {
        std::fs::read_to_string(iio.device_dir().join(name))
            .expect("scale")
            .trim()
            .parse()
            .expect("number")
    };
    let (sa, sg) = (read("in_accel_scale"), read("in_anglvel_scale"));
    let (ea, eg) = layout.scales();
    let bits = match layout {
        FakeLayout::S16Le { .. } => 16,
        FakeLayout::S32BeShift { .. } => 24,
    };
    let half = (1i64 << (bits - 1)) as f64;
    let q = |v: f64, s_exact: f64, s_text: f64, off: f64| {
        let raw = (v / s_exact - off).round().clamp(-half, half - 1.0);
        (raw + off) * s_text
    };
    let (oa, og) = iio.offsets;
    (
        acc.map(|v| q(v, ea, sa, oa)),
        gyro.map(|v| q(v, eg, sg, og)),
    )
}

#[test]
fn every_layout_decodes_to_what_was_written_and_bad_input_is_counted() {
    let layouts = [
        FakeLayout::S16Le { timestamp: true },
        FakeLayout::S16Le { timestamp: false },
        FakeLayout::S32BeShift { timestamp: true },
        FakeLayout::S32BeShift { timestamp: false },
    ];
    for (k, layout) in layouts.into_iter().enumerate() {
        let dir = temp_dir(&format!("imu-layout-{k}"));
        let inst = instance(&format!("imu-layout-{k}"));
        let daemon_config = write_config(&dir, &inst, "");
        let mut iio = FakeIio::new(&dir, layout, 200.0);
        if k == 2 {
            iio.set_offsets(12.0, -3.0);
        }
        let (log, settings) = short_log(k as u64 + 1);
        let imu = true_config(&settings);
        let imu_path = write_imu_config(&dir, &imu);
        // Without the timestamp the device is used as it is: the bridge's
        // set-up would enable the timestamp channel, and a real device
        // would then write it; the fake's writer would not.
        let extra = if matches!(
            layout,
            FakeLayout::S16Le { timestamp: false } | FakeLayout::S32BeShift { timestamp: false }
        ) {
            "sampling_frequency_hz = 200.0\nset_up = false\n"
        } else {
            "sampling_frequency_hz = 200.0\n"
        };
        let config = write_imu_bridge_config(&dir, &inst, &daemon_config, &imu_path, &iio, extra);
        // The daemon's side of P/sensor: what it would receive.
        let client = Client::new(&inst);
        let sensor = ipc::subscriber(&client.services.sensor, 1024).expect("sensor subscriber");
        let monitor = ImuBridgeClient::new(&inst);
        let mut bridge = start_imu_bridge(&config, dir.join("bridge.log"), &monitor);
        let mut writer = iio.open_writer(Duration::from_secs(5));
        // Bad input after the log: 10 saturated scans, then 60 with a stuck
        // gyro axis (the rest moving).
        let mut bad = log.clone();
        let last = log.t_s.len() - 1;
        let dt = log.t_s[1] - log.t_s[0];
        for j in 0..70 {
            let mut acc = log.acc_m_s2[last];
            let mut gyro = log.gyro_rad_s[last];
            if j < 10 {
                acc[0] = 1e6;
            } else {
                gyro[0] = 0.0;
                gyro[1] = 0.01 * (j as f64).sin();
            }
            bad.t_s.push(log.t_s[last] + dt * (j + 1) as f64);
            bad.acc_m_s2.push(acc);
            bad.gyro_rad_s.push(gyro);
        }
        let mut received = Vec::new();
        let stamps = std::thread::scope(|s| {
            // Stamped by the device: faster than real time is the same
            // to the bridge; stamped at read: real time.
            let speed = if extra.contains("set_up = false") {
                1.0
            } else {
                4.0
            };
            let (w, bad, offsets) = (&mut writer, &bad, iio.offsets);
            let play = s.spawn(move || play_log(w, layout, offsets, bad, speed));
            while !play.is_finished() {
                while let Ok(Some(x)) = sensor.receive() {
                    received.push(*x.payload());
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            play.join().expect("writer")
        });
        let status = monitor
            .status_until(Duration::from_secs(3), |s| s.scans >= bad.t_s.len() as u64)
            .expect("status");
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some(x)) = sensor.receive() {
            received.push(*x.payload());
        }
        assert!(
            bridge.stop(),
            "the bridge stops cleanly; log:\n{}",
            bridge.log_text()
        );
        let n = bad.t_s.len();
        assert_eq!(status.scans, n as u64, "{layout:?}: every scan read");
        assert_eq!(status.short_reads, 0, "{layout:?}");
        assert!(status.saturated >= 10, "{layout:?}: {status:?}");
        assert!(status.dead_axis >= 10, "{layout:?}: {status:?}");
        assert!(
            received.len() >= n - 70,
            "{layout:?}: {} published of {n}",
            received.len()
        );
        for s in &received {
            assert!(s.thigh_deg.is_finite(), "{layout:?}: a NaN published");
            assert!(s.knee_deg.is_nan() && s.flags & SENSOR_FLAG_NO_KNEE != 0);
        }
        for w in received.windows(2) {
            assert!(
                w[1].sequence > w[0].sequence && w[1].t_ns > w[0].t_ns,
                "{layout:?}"
            );
        }
        if layout == (FakeLayout::S16Le { timestamp: true })
            || layout == (FakeLayout::S32BeShift { timestamp: true })
        {
            // The device's stamps, and the estimator's output on exactly
            // the values written.
            let mut e = Estimator::new(&imu).expect("config");
            let mut expected = Vec::new();
            for i in 0..n {
                let (acc, gyro) = quantised(layout, &iio, bad.acc_m_s2[i], bad.gyro_rad_s[i]);
                let out = e.step(ImuSample {
                    t_s: (stamps[i] - stamps[0]) as f64 * 1e-9,
                    acc_m_s2: acc,
                    gyro_rad_s: gyro,
                });
                if out.is_valid() {
                    expected.push((i as u64, stamps[i], out.thigh_deg));
                }
            }
            let got: Vec<(u64, u64, f64)> = received
                .iter()
                .map(|s| (s.sequence, s.t_ns, s.thigh_deg))
                .collect();
            assert_eq!(got.len(), expected.len(), "{layout:?}");
            for (g, x) in got.iter().zip(&expected) {
                assert_eq!(
                    g, x,
                    "{layout:?}: published != the estimate of the written values"
                );
            }
        } else {
            // Stamped at read: the angle within the estimator's error of
            // the truth once walking (docs/IMU.md §6).
            let walking: Vec<f64> = received
                .iter()
                .filter(|s| {
                    (s.sequence as usize) >= log.walk_from && (s.sequence as usize) < log.t_s.len()
                })
                .map(|s| s.thigh_deg - log.thigh_deg[s.sequence as usize])
                .collect();
            let rms = (walking.iter().map(|e| e * e).sum::<f64>() / walking.len() as f64).sqrt();
            assert!(walking.len() > 400, "{layout:?}");
            assert!(rms <= 1.0, "{layout:?}: RMS {rms} deg");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The chain's rows: `(t_s, true thigh, thigh_ref, knee_ref, walk knee)`.
type Rows = Vec<(f64, f64, f64, f64, f64)>;

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn the_chain_on_the_real_walks_keeps_the_accuracy_and_a_lost_device_ends_in_the_safe_state() {
    let walks = rorag_suite::real_walks();
    let mountings = [
        (35.0, -60.0, 140.0),
        (170.0, 25.0, -75.0),
        (-100.0, 80.0, 10.0),
    ];
    for (k, file) in walks.iter().enumerate() {
        let name = file.file_stem().unwrap().to_string_lossy().to_string();
        let walk = rorag_suite::load_csv(file).expect("walk").window(0.0, 20.0);
        let rate_hz = 1.0 / (walk.t_s[1] - walk.t_s[0]);
        let knee = walk.knee_deg.clone().expect("the walks have a knee");
        let (r, p, y) = mountings[k % mountings.len()];
        let settings = SynthImuSettings {
            mounting_rows: mounting_from_angles_deg(r, p, y),
            sensor_position_m: [0.06, -0.22],
            // The calibration's 2 s still and its trim, with room.
            stand_s: 3.0,
            seed: 7 + k as u64,
            ..SynthImuSettings::default()
        };
        let log = synthesize_imu(&walk.t_s, &walk.thigh_deg, &settings).expect("log");
        assert_eq!(
            log.t_s.len() - log.walk_from,
            walk.t_s.len(),
            "one row per walk row"
        );
        let samples: Vec<ImuSample> = (0..log.t_s.len())
            .map(|i| ImuSample {
                t_s: log.t_s[i],
                acc_m_s2: log.acc_m_s2[i],
                gyro_rad_s: log.gyro_rad_s[i],
            })
            .collect();
        let (imu, _) = rorag_imu::calibrate(samples.iter().copied(), &Default::default())
            .expect("the log calibrates");
        let core = rorag_analysis::calibrate::calibrate(&walk.as_core(), None)
            .expect("the walk calibrates")
            .config();

        let dir = temp_dir(&format!("imu-chain-{k}"));
        let inst = instance(&format!("imu-chain-{k}"));
        let daemon_config = dir.join("rorag.toml");
        let mut text = rorag_formats::commented::to_commented_toml(&core, "test");
        text.push('\n');
        text.push_str(&ipc_table(&inst));
        std::fs::write(&daemon_config, text).expect("daemon config");
        let iio = FakeIio::new(&dir, FakeLayout::S16Le { timestamp: true }, rate_hz);
        let imu_path = write_imu_config(&dir, &imu);
        let config = write_imu_bridge_config(&dir, &inst, &daemon_config, &imu_path, &iio, "");
        let mut daemon = start_daemon(&daemon_config, &[], &[], dir.join("daemon.log"), &inst);
        let client = Client::new(&inst);
        let sensor = ipc::subscriber(&client.services.sensor, 1024).expect("sensor subscriber");
        let monitor = ImuBridgeClient::new(&inst);
        let mut bridge = start_imu_bridge(&config, dir.join("bridge.log"), &monitor);
        let mut writer = iio.open_writer(Duration::from_secs(5));
        let mut received = Vec::new();
        let mut commands = Vec::new();
        // Twice the log's rate: the samples carry the device's stamps (the
        // log's own times), which are all the estimator and the core see.
        // (The daemon's deadline and backlog rules run on its clock: a
        // stall of half the deadline may drop a backlog, counted below.)
        let stamps = std::thread::scope(|s| {
            let play = s.spawn(|| {
                let st = play_log(&mut writer, iio.layout, iio.offsets, &log, 2.0);
                (st, writer)
            });
            while !play.is_finished() {
                while let Ok(Some(x)) = sensor.receive() {
                    received.push(*x.payload());
                }
                commands.extend(client.commands());
                std::thread::sleep(Duration::from_millis(2));
            }
            let (st, w) = play.join().expect("writer");
            // Let the last samples through before the device goes.
            let until = Instant::now() + Duration::from_millis(300);
            while Instant::now() < until {
                while let Ok(Some(x)) = sensor.receive() {
                    received.push(*x.payload());
                }
                commands.extend(client.commands());
                std::thread::sleep(Duration::from_millis(2));
            }
            // The device disappears: the FIFO's writer goes.
            drop(w);
            st
        });

        // The bridge says so and exits 1; its last status says lost.
        let exit = bridge.wait(Duration::from_secs(5));
        let log_text = bridge.log_text();
        assert_eq!(exit.code(), Some(1), "{name}: {log_text}");
        assert!(
            log_text.contains("iio:device0") && log_text.contains("lost"),
            "{log_text}"
        );
        let last = monitor.status_until(Duration::from_secs(1), |s| {
            s.state == IMU_BRIDGE_DEVICE_LOST
        });
        assert_eq!(
            last.map(|s| s.state),
            Some(IMU_BRIDGE_DEVICE_LOST),
            "{name}"
        );
        // The daemon's deadline: a safe-state command at i_safe_a.
        let safe = client.commands_until(Duration::from_secs(2), |all| {
            all.iter().any(|c| c.status & STATUS_TIMEOUT_COMMAND != 0)
        });
        let timeout = safe
            .iter()
            .find(|c| c.status & STATUS_TIMEOUT_COMMAND != 0)
            .unwrap_or_else(|| panic!("{name}: no deadline command after the device went"));
        assert!(
            timeout.damper_current_a >= core.damper.i_safe_a,
            "{name}: {} A below i_safe_a {}",
            timeout.damper_current_a,
            core.damper.i_safe_a
        );
        assert!(daemon.stop(), "{name}: {}", daemon.log_text());

        // The daemon's thigh against the walk's (the log's truth) while
        // walking.
        let errors: Vec<f64> = received
            .iter()
            .filter(|s| s.sequence as usize >= log.walk_from)
            .map(|s| s.thigh_deg - log.thigh_deg[s.sequence as usize])
            .collect();
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        assert!(
            received.len() + 10 >= log.t_s.len(),
            "{name}: {} of {} published",
            received.len(),
            log.t_s.len()
        );
        // docs/IMU.md §6: RMS <= 1.0 deg on every walk.
        assert!(rms <= 1.0, "{name}: thigh RMS {rms} deg");

        // The chain against the core on the true thigh, on the same rows.
        let by_seq: std::collections::HashMap<u64, &rorag_protocol::Command> = commands
            .iter()
            .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
            .map(|c| (c.sequence, c))
            .collect();
        let mut g = Generator::new(&core).expect("core config");
        let (mut chain, mut replay): (Rows, Rows) = (Vec::new(), Vec::new());
        let mut missing = Vec::new();
        // The replay sees the samples the daemon's core saw: a sample the
        // daemon dropped (a backlog older than its deadline on a loaded
        // machine, docs/FAULTS.md) is left out of both.
        for (i, &t_ns) in stamps.iter().enumerate() {
            let Some(c) = by_seq.get(&(i as u64)) else {
                if i >= log.walk_from {
                    missing.push(i);
                }
                continue;
            };
            let out = g.process(
                rorag_protocol::SensorSample::new(
                    i as u64,
                    t_ns,
                    log.thigh_deg[i],
                    f64::NAN,
                    SENSOR_FLAG_NO_KNEE,
                )
                .to_core(),
            );
            if i < log.walk_from {
                continue;
            }
            assert_eq!(
                c.status & Status::REJECTED,
                0,
                "{name}: sample {i} rejected"
            );
            let t = (t_ns - stamps[0]) as f64 * 1e-9;
            let kw = knee[i - log.walk_from];
            chain.push((t, log.thigh_deg[i], c.thigh_ref_deg, c.knee_ref_deg, kw));
            replay.push((t, log.thigh_deg[i], out.thigh_ref_deg, out.knee_ref_deg, kw));
        }
        let figures = |rows: &Rows| {
            let col =
                |f: fn(&(f64, f64, f64, f64, f64)) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
            let (t, th, tr, kr, kw) = (
                col(|r| r.0),
                col(|r| r.1),
                col(|r| r.2),
                col(|r| r.3),
                col(|r| r.4),
            );
            let from = t[0] + 2.0;
            let c = cycle_metrics(&t, &th, &tr, from, WARMUP_CYCLES);
            let kn = knee_metrics(&t, &kw, &kr, from, 0.3).expect("knee metrics");
            (c.reference.rmse, kn.rmse_deg)
        };
        let (chain_cycle, chain_knee) = figures(&chain);
        let (replay_cycle, replay_knee) = figures(&replay);
        println!(
            "{name}: {} rows ({} not answered); thigh RMS {rms:.3} deg; cycle RMSE chain {chain_cycle:.4} s, replay {replay_cycle:.4} s; \
             knee RMSE chain {chain_knee:.3} deg, replay {replay_knee:.3} deg",
            chain.len(),
            missing.len()
        );
        assert!(
            // A loaded machine may make the daemon drop a stale backlog
            // now and then (left out of the replay too); at most 5 %.
            chain.len() + walk.t_s.len() / 20 >= walk.t_s.len(),
            "{name}: {} answered rows; unanswered {:?}; published {}",
            chain.len(),
            &missing[..missing.len().min(60)],
            received.len()
        );
        assert!(
            chain_knee <= 1.05 * replay_knee,
            "{name}: knee RMSE {chain_knee} against {replay_knee}"
        );
        assert!(
            chain_cycle <= 1.05 * replay_cycle + 1e-3,
            "{name}: cycle RMSE {chain_cycle} against {replay_cycle}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn without_a_buffer_the_sysfs_values_are_polled() {
    let dir = temp_dir("imu-sysfs");
    let inst = instance("imu-sysfs");
    let daemon_config = write_config(&dir, &inst, "");
    let mut iio = FakeIio::new(&dir, FakeLayout::S16Le { timestamp: false }, 100.0);
    iio.set_offsets(-20.0, 4.0);
    let (_, settings) = short_log(1);
    let imu = true_config(&settings);
    let imu_path = write_imu_config(&dir, &imu);
    // The thigh held at 20 deg of flexion: f_T = g (sin, 0, cos).
    let th = 20f64.to_radians();
    let g = 9.80665;
    iio.set_raw([g * th.sin(), 0.0, g * th.cos()], [0.0; 3]);
    let config = write_imu_bridge_config(
        &dir,
        &inst,
        &daemon_config,
        &imu_path,
        &iio,
        "sampling_frequency_hz = 200.0\n",
    );
    // A device without a buffer: `source = "auto"` (the default) polls.
    std::fs::remove_dir_all(iio.device_dir().join("scan_elements")).unwrap();
    let client = Client::new(&inst);
    let sensor = ipc::subscriber(&client.services.sensor, 1024).expect("sensor subscriber");
    let monitor = ImuBridgeClient::new(&inst);
    let t0 = rorag_protocol::clock::monotonic_ns();
    let mut bridge = start_imu_bridge(&config, dir.join("bridge.log"), &monitor);
    let mut received = Vec::new();
    // A live sensor's noise: one LSB up and down on every axis (a value
    // that repeats bit for bit is a stuck axis, docs/IMU.md §4).
    let (sa, sg) = iio.layout.scales();
    let until = Instant::now() + Duration::from_millis(1000);
    let mut k = 0u32;
    while Instant::now() < until {
        let d = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        k += 1;
        iio.set_raw(
            [g * th.sin() + d * sa, d * sa, g * th.cos() - d * sa],
            [d * sg, -d * sg, d * sg],
        );
        std::thread::sleep(Duration::from_millis(2));
        while let Ok(Some(x)) = sensor.receive() {
            received.push(*x.payload());
        }
    }
    let status = monitor
        .status_until(Duration::from_secs(1), |s| s.published > 0)
        .expect("status");
    assert!(bridge.stop(), "{}", bridge.log_text());
    // The rate set on the device and polled: 200 Hz, about 200 samples in
    // the second (start-up takes some of it).
    let text = std::fs::read_to_string(iio.device_dir().join("sampling_frequency")).unwrap();
    assert_eq!(
        text.trim().parse::<f64>().ok(),
        Some(200.0),
        "the rate was set"
    );
    assert!(
        received.len() >= 100 && received.len() <= 220,
        "{} samples",
        received.len()
    );
    for s in &received {
        assert!(
            (s.thigh_deg - 20.0).abs() <= 0.2,
            "thigh {} deg (offsets applied?)",
            s.thigh_deg
        );
        assert!(s.t_ns >= t0);
    }
    for w in received.windows(2) {
        assert!(w[1].sequence > w[0].sequence && w[1].t_ns > w[0].t_ns);
    }
    // On the 5 ms grid (a late poll is late, the next one on the grid).
    let (first, last) = (received[0], received[received.len() - 1]);
    let mean_ns = (last.t_ns - first.t_ns) as f64 / (last.sequence - first.sequence) as f64;
    assert!(
        (4.9e6..=5.5e6).contains(&mean_ns),
        "polls {mean_ns} ns apart at 200 Hz"
    );
    assert_eq!(status.source, rorag_protocol::IMU_SOURCE_SYSFS);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_malformed_scan_elements_is_a_clear_error_naming_the_file() {
    let cases: [(&str, &str, &str); 4] = [
        ("in_accel_x_type", "le:s16/12>>0\n", "in_accel_x_type"),
        ("in_accel_z_en", "0\n", "in_accel_z_en"),
        ("in_anglvel_y_index", "two\n", "in_anglvel_y_index"),
        ("in_anglvel_x_index", "4\n", "share scan index 4"),
    ];
    for (k, (file, value, named)) in cases.into_iter().enumerate() {
        let dir = temp_dir(&format!("imu-malformed-{k}"));
        let inst = instance(&format!("imu-malformed-{k}"));
        let daemon_config = write_config(&dir, &inst, "");
        let iio = FakeIio::new(&dir, FakeLayout::S16Le { timestamp: true }, 200.0);
        std::fs::write(iio.device_dir().join("scan_elements").join(file), value).unwrap();
        // A read-only enable: the bridge may not change the layout, and
        // says so.
        let (_, settings) = short_log(1);
        let imu_path = write_imu_config(&dir, &true_config(&settings));
        let config = write_imu_bridge_config(
            &dir,
            &inst,
            &daemon_config,
            &imu_path,
            &iio,
            "set_up = false\n",
        );
        let mut p = Proc::start(
            &["bridge", "imu", "--config", config.to_str().unwrap()],
            &[],
            dir.join("bridge.log"),
        );
        let exit = p.wait(Duration::from_secs(10));
        let text = p.log_text();
        assert_eq!(exit.code(), Some(1), "{file}: {text}");
        assert!(text.contains(named), "{file}: the error names it:\n{text}");
        assert!(!text.contains("panicked"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }
    // A missing scale: named too.
    let dir = temp_dir("imu-malformed-scale");
    let inst = instance("imu-malformed-scale");
    let daemon_config = write_config(&dir, &inst, "");
    let iio = FakeIio::new(&dir, FakeLayout::S16Le { timestamp: true }, 200.0);
    std::fs::remove_file(iio.device_dir().join("in_anglvel_scale")).unwrap();
    let (_, settings) = short_log(1);
    let imu_path = write_imu_config(&dir, &true_config(&settings));
    let config = write_imu_bridge_config(&dir, &inst, &daemon_config, &imu_path, &iio, "");
    let mut p = Proc::start(
        &["bridge", "imu", "--config", config.to_str().unwrap()],
        &[],
        dir.join("bridge.log"),
    );
    let exit = p.wait(Duration::from_secs(10));
    let text = p.log_text();
    assert_eq!(exit.code(), Some(1), "{text}");
    assert!(
        text.contains("in_anglvel_x_scale") && text.contains("no scale"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
