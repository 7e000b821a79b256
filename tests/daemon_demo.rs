//! `rorag demo` (the README's main job), shortened: exit 0, the report's
//! sections (the closed-loop figures of the simulated knee included), the
//! recording written where asked and bit-identical on replay, the simulated
//! knee's recording beside it;
//! its walk stops (quiet standing) and restarts, and on the recording the
//! daemon meets the standing targets while the wearer stands.

use std::time::Duration;

use rorag_analysis::metrics::standing_metrics;
use rorag_analysis::scenario::StandingInterval;
use rorag_suite::daemon::{Proc, steady_mb_per_hour};
use rorag_suite::temp_dir;

/// The stand the demo announces: `stop: quiet standing from A s to B s`.
fn announced_stand(report: &str) -> Option<(f64, f64)> {
    let line = report
        .lines()
        .find_map(|l| l.strip_prefix("stop: quiet standing from "))?;
    let (a, rest) = line.split_once(" s to ")?;
    let (b, _) = rest.split_once(" s")?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

#[test]
fn demo_runs_records_and_reports() {
    let dir = temp_dir("demo");
    let out = dir.join("short.mcap");
    let log = dir.join("demo.log");
    let stdout = dir.join("demo.out");
    let rate_hz = 1000.0;
    let (walking_s, stand_s) = (10.0, 4.0);
    let mut cmd = std::process::Command::new(rorag_suite::rorag_bin());
    cmd.args([
        "demo",
        "--duration-s",
        &walking_s.to_string(),
        "--stand-s",
        &stand_s.to_string(),
        "--speed",
        "step:1.0:1.2:3",
        "--output",
        out.to_str().unwrap(),
    ])
    .current_dir(&dir)
    .stdout(std::fs::File::create(&stdout).unwrap())
    .stderr(std::fs::File::create(&log).unwrap());
    let child = cmd.spawn().unwrap();
    let mut p = Proc { child, log };
    let status = p.wait(Duration::from_secs(90));
    let report = std::fs::read_to_string(&stdout).unwrap();
    assert!(status.success(), "demo failed:\n{report}\n{}", p.log_text());
    for needle in [
        "synchronization (MODEL.md §8",
        "(this run)",
        "previous-cycle (baseline)",
        "knee shape (knee_ref against the sensor's knee, the simulated one): RMSE",
        "closed loop over ",
        "from the wearer's knee",
        "standing (",
        "thigh_ref range",
        "at >= i_safe_a",
        "first motion -> lock",
        "loop latency (sample received -> command sent): p50",
        "recorder drops: 0",
        "commands bit-identical",
    ] {
        assert!(
            report.contains(needle),
            "report lacks `{needle}`:\n{report}"
        );
    }
    assert!(out.exists(), "recording written to --output");
    let mut rec = rorag_record::read(std::slice::from_ref(&out)).unwrap();
    assert_eq!(
        rec.decimation(),
        rorag_record::writer::DECIMATION_STEPS,
        "the default recording"
    );
    let mb_per_hour = steady_mb_per_hour(&out, &rec);
    eprintln!("demo recording: {mb_per_hour:.1} MB an hour at 1 kHz");
    assert!(mb_per_hour <= 80.0, "{mb_per_hour} MB an hour");
    // Every step's command, replayed and proved against the recorded 1 in
    // 40 and the digests: what the figures below are computed on.
    let v = rorag_cli::verify::fill_commands(&mut rec).unwrap();
    assert!(v.identical() && v.digests > 0, "{v:?}");
    // Closed loop with a load cell: every sample carries the plant's load
    // (0 on the bench), and the simulated knee's file holds one row a tick.
    assert!(
        rec.sensor.iter().all(|s| s.axial_load_n == 0.0),
        "the bench's load reaches the recording"
    );
    let mut sim = rorag_record::Recording::default();
    rorag_record::reader::read_into(&dir.join("short.sim.mcap"), &mut sim, true).unwrap();
    assert!(
        sim.plant.len() >= rec.sensor.len(),
        "{} plant rows for {} samples",
        sim.plant.len(),
        rec.sensor.len()
    );
    let by_seq: std::collections::HashMap<u64, _> =
        sim.plant.iter().map(|p| (p.sequence, p)).collect();
    for s in &rec.sensor {
        assert_eq!(
            by_seq[&s.sequence].knee_plant_deg.to_bits(),
            s.knee_deg.to_bits(),
            "the sensor's knee is the plant's"
        );
    }
    assert!(
        sim.plant.iter().any(|p| p.wearer_knee_deg.is_finite()),
        "the wearer's knee is in the simulator's file"
    );
    let expected = (walking_s + stand_s) * rate_hz;
    assert!(
        rec.sensor.len() as f64 >= 0.98 * expected,
        "{} samples",
        rec.sensor.len()
    );

    // The stand, in the played walk's time (sample k at k / rate).
    let (a, b) = announced_stand(&report).expect("the demo announces its stop");
    assert!((b - a - stand_s).abs() < 0.01, "stand {a}-{b} s");
    let by_step: std::collections::HashMap<u64, _> = rec
        .command
        .iter()
        .filter(|c| !c.timeout)
        .map(|c| (c.step, c))
        .collect();
    let (mut t, mut thigh, mut knee, mut thigh_ref, mut knee_ref, mut current) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for s in &rec.sensor {
        if let Some(c) = by_step.get(&s.step) {
            t.push(s.sequence as f64 / rate_hz);
            thigh.push(s.thigh_deg);
            knee.push(s.knee_deg);
            thigh_ref.push(c.thigh_ref_deg);
            knee_ref.push(c.knee_ref_deg);
            current.push(c.damper_current_a);
        }
    }
    // The sensor really stood still there, and walked before and after.
    let range = |x: &[f64], lo: f64, hi: f64| {
        let v: Vec<f64> = t
            .iter()
            .zip(x)
            .filter(|(t, _)| **t >= lo && **t < hi)
            .map(|(_, x)| *x)
            .collect();
        v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
    };
    assert!(
        range(&thigh, a + 0.01, b) < 5.0,
        "thigh still while standing"
    );
    assert!(range(&thigh, a - 1.5, a) > 20.0, "walking before the stop");
    assert!(range(&thigh, b + 0.01, b + 1.5) > 20.0, "walking after it");
    // Standing targets, from 1 s after the last motion.
    let i_safe_a = rorag_core::Config::default().damper.i_safe_a;
    let st = standing_metrics(
        &t,
        &knee,
        &knee_ref,
        &thigh_ref,
        &current,
        &[StandingInterval {
            last_motion_s: a,
            next_motion_s: b,
        }],
        i_safe_a,
    );
    assert!(
        st.samples as f64 >= 0.9 * (stand_s - 1.0) * rate_hz,
        "{} standing samples",
        st.samples
    );
    assert!(
        st.max_knee_deviation_deg <= 10.0,
        "knee_ref {:.2} deg from the knee",
        st.max_knee_deviation_deg
    );
    assert!(
        st.max_thigh_ref_range_deg <= 10.0,
        "thigh_ref range {:.2} deg",
        st.max_thigh_ref_range_deg
    );
    assert!(
        st.share_at_safe_current >= 0.95,
        "{:.1} % at >= i_safe_a",
        100.0 * st.share_at_safe_current
    );
}

/// Regression: with a `TMPDIR` so long that the demo's iceoryx2 root
/// inside its working directory exceeds iceoryx2's socket-path limit
/// (`rorag_protocol::domain::MAX_ROOT_DIR_BYTES`), the demo failed at
/// start. It now takes a short fresh root of its own under `/tmp` (no
/// `XDG_RUNTIME_DIR` here), runs, and removes it at the end.
#[test]
fn demo_runs_with_a_long_tmpdir() {
    let dir = temp_dir("demo-long-tmpdir");
    let tmpdir = dir.join("a-temporary-directory-far-longer-than-iceoryx2-allows");
    std::fs::create_dir_all(&tmpdir).unwrap();
    assert!(
        tmpdir.join("rorag-demo-4194304/ipc").as_os_str().len()
            > rorag_protocol::domain::MAX_ROOT_DIR_BYTES
    );
    let log = dir.join("demo.log");
    let stdout = dir.join("demo.out");
    let child = std::process::Command::new(rorag_suite::rorag_bin())
        .args(["demo", "--duration-s", "5", "--stand-s", "0"])
        .env("TMPDIR", &tmpdir)
        .env_remove("XDG_RUNTIME_DIR")
        .current_dir(&dir)
        .stdout(std::fs::File::create(&stdout).unwrap())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut p = Proc { child, log };
    let status = p.wait(Duration::from_secs(90));
    let report = std::fs::read_to_string(&stdout).unwrap();
    assert!(status.success(), "demo failed:\n{report}\n{}", p.log_text());
    assert!(
        report.contains("commands bit-identical"),
        "the demo ran to its report:\n{report}"
    );
    let root = std::path::PathBuf::from(format!("/tmp/rorag-demo-{pid}-0"));
    assert!(!root.exists(), "{} left behind", root.display());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A number right after `prefix` in `text` (the report's figures).
fn figure_after(text: &str, prefix: &str) -> f64 {
    text.split(prefix)
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.trim_end_matches([',', 's']).parse().ok())
        .unwrap_or_else(|| panic!("no number after `{prefix}` in:\n{text}"))
}

#[test]
fn demo_chain_runs_the_sensor_daemon_and_actuator_processes_and_reports_the_chain() {
    let dir = temp_dir("demo-chain");
    let out = dir.join("chain.mcap");
    let log = dir.join("demo.log");
    let stdout = dir.join("demo.out");
    let mut cmd = std::process::Command::new(rorag_suite::rorag_bin());
    cmd.args([
        "demo",
        "--chain",
        "--duration-s",
        "10",
        "--stand-s",
        "0",
        "--speed",
        "constant:1",
        "--rate-hz",
        "500",
        "--output",
        out.to_str().unwrap(),
    ])
    .current_dir(&dir)
    .stdout(std::fs::File::create(&stdout).unwrap())
    .stderr(std::fs::File::create(&log).unwrap());
    let child = cmd.spawn().unwrap();
    let mut p = Proc { child, log };
    let status = p.wait(Duration::from_secs(90));
    let report = std::fs::read_to_string(&stdout).unwrap();
    assert!(
        status.success(),
        "demo --chain failed:\n{report}\n{}",
        p.log_text()
    );
    for needle in [
        "synchronization (MODEL.md §8",
        "chain: IMU bridge read ",
        "0 short reads, 0 read errors",
        "chain: thigh from the IMU against the walk's",
        "chain against `rorag replay` on the walk's true thigh",
        "chain: knee_ref against the walk's knee",
        "FIFO write -> PWM duty written p50",
        "commands bit-identical",
    ] {
        assert!(report.contains(needle), "`{needle}` missing:\n{report}");
    }
    // Every scan written was read and published (the estimate starts on
    // the first sample of a still sensor).
    let scans = figure_after(&report, "chain: IMU bridge read ");
    let published = figure_after(&report, "scans, published ");
    assert!(scans > 5000.0 && published >= scans - 5.0, "{report}");
    // The thigh within the estimator's documented error (docs/IMU.md §6).
    let rms = figure_after(&report, "samples): RMS ");
    assert!(rms <= 1.0, "thigh RMS {rms} deg:\n{report}");
    // The damper bridge left the knee held: the duty of i_safe_a.
    assert!(
        report.contains("(i_safe_a)") && !report.contains("left at duty ? ns"),
        "{report}"
    );
    assert!(out.exists(), "the recording");
    let _ = std::fs::remove_dir_all(&dir);
}
