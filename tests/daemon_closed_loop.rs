//! The closed loop over iceoryx2 with real processes: `rorag run` and
//! `rorag sim --plant`, the simulator's knee the plant's that the daemon's
//! commands move. The recording shows the knee the plant reached (not the
//! walk's), every command answered, and it replays bit-identically. The
//! axial load a sensor publishes reaches the daemon's core: a loaded leg is
//! held, and the simulated knee's load is recorded and replayed.

use std::time::Duration;

use rorag_cli::verify;
use rorag_record as recording;
use rorag_suite::daemon::{
    Client, instance, send_walk_with_load, start_daemon, start_recording_daemon, start_sim,
    write_config,
};
use rorag_suite::temp_dir;

#[test]
fn the_daemon_closes_the_loop_on_a_simulated_knee_over_iceoryx2() {
    let dir = temp_dir("daemon-closed-loop");
    let inst = instance("closed");
    let file = dir.join("run.mcap");
    let mut daemon = start_recording_daemon(
        &dir,
        &inst,
        "[loop]\ndeadline_ms = 40.0\n[recorder]\nnaming = \"exact\"\n",
        &file,
    );
    let mut sim = start_sim(
        &inst,
        &["--duration-s", "4", "--plant", "bench", "--no-load-cell"],
        dir.join("sim.log"),
    );
    let status = sim.wait(Duration::from_secs(15));
    assert!(status.success(), "sim failed: {}", sim.log_text());
    std::thread::sleep(Duration::from_millis(100));
    daemon.terminate();
    let took = rorag_suite::daemon::number_after(&sim.log_text(), "the simulated knee took ");

    let rec = recording::read(std::slice::from_ref(&file)).expect("read back");
    assert!(rec.sensor.len() > 3000, "{} samples", rec.sensor.len());
    assert!(
        took as f64 > 0.9 * rec.command.len() as f64,
        "the plant took {took} of {} commands",
        rec.command.len()
    );
    // The knee the daemon saw is the plant's, not the walk's (whose swing
    // reaches some 60 deg): it starts straight, at rest, and moves under the
    // thigh as the currents let it (held while loaded: over iceoryx2 the
    // daemon has no load cell, so the law decides from the thigh).
    let knee: Vec<f64> = rec.sensor.iter().map(|s| s.knee_deg).collect();
    assert!(
        knee[0].abs() < 1.0,
        "the plant starts straight: {}",
        knee[0]
    );
    let (lo, hi) = knee
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &k| (a.min(k), b.max(k)));
    assert!(
        lo >= 0.0 && hi > 0.0 && hi < 40.0,
        "plant knee {lo}..{hi} deg"
    );
    // The currents that moved it are the daemon's, replayed bit for bit.
    let v = verify::verify(&rec).expect("replay");
    assert_eq!(v.mismatches, 0, "{v:?}");
    assert_eq!(v.compared, rec.command.len());
}

/// The walking commands of a daemon fed the test walk with its load cell
/// reading `axial_load_n` on every sample: the answers from the 2nd second
/// on that are neither a safe state nor standing.
fn walking_currents(name: &str, axial_load_n: f64) -> Vec<f64> {
    let dir = temp_dir(&format!("daemon-load-{name}"));
    let inst = instance(&format!("load-{name}"));
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 100.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    // In blocks well within a subscriber's buffer (1024), read after each.
    let mut commands = Vec::new();
    for block in 0..8 {
        send_walk_with_load(&mut client, block * 500, 500, axial_load_n);
        commands.extend(client.commands());
    }
    commands.extend(client.commands_until(Duration::from_secs(2), |c| {
        c.last().is_some_and(|c| c.sequence == 3999)
    }));
    daemon.terminate();
    assert!(commands.len() >= 3900, "{} commands", commands.len());
    let skip = rorag_core::Status::SAFE_STATE | rorag_core::Status::STANDING;
    commands
        .iter()
        .filter(|c| c.sequence >= 1500 && c.status & skip == 0)
        .map(|c| c.damper_current_a)
        .collect()
}

#[test]
fn a_load_published_over_iceoryx2_reaches_the_core_and_holds_the_knee() {
    let i_safe_a = rorag_core::Config::default().damper.i_safe_a;
    // The same walk, the load cell reading body weight throughout: the law
    // holds the knee (a current at or above i_safe_a) but for the pre-swing
    // release of each stride (docs/MODEL.md §6), which the next landing
    // ends although the cell never reads a toe-off ...
    let held = |c: &[f64]| c.iter().filter(|&&i| i >= i_safe_a).count() as f64 / c.len() as f64;
    let loaded = walking_currents("loaded", 800.0);
    assert!(loaded.len() > 1000, "{} walking commands", loaded.len());
    // ... and reading nothing (the foot always in the air): it tracks, and
    // holds only from terminal swing on (13 % of the stride, p >= 0.87) and
    // where the tracking law brakes.
    let unloaded = walking_currents("unloaded", 0.0);
    assert!(unloaded.len() > 1000, "{} walking commands", unloaded.len());
    println!(
        "held: {:.2} of the loaded walk's samples, {:.2} of the unloaded's",
        held(&loaded),
        held(&unloaded)
    );
    // Were the load lost on the way, the two runs would be the same.
    assert!(
        held(&loaded) > 0.4 && held(&loaded) > held(&unloaded) + 0.1,
        "held {:.2} loaded vs {:.2} unloaded",
        held(&loaded),
        held(&unloaded)
    );
}

#[test]
fn the_simulated_knee_publishes_its_load_and_the_recording_replays() {
    let dir = temp_dir("daemon-closed-loop-load");
    let inst = instance("closed-load");
    let file = dir.join("run.mcap");
    let sim_file = dir.join("run.sim.mcap");
    let mut daemon = start_recording_daemon(
        &dir,
        &inst,
        "[loop]\ndeadline_ms = 40.0\n[recorder]\nnaming = \"exact\"\n",
        &file,
    );
    let mut sim = start_sim(
        &inst,
        &[
            "--duration-s",
            "4",
            "--plant",
            "walk",
            "--record",
            sim_file.to_str().unwrap(),
        ],
        dir.join("sim.log"),
    );
    let status = sim.wait(Duration::from_secs(15));
    assert!(status.success(), "sim failed: {}", sim.log_text());
    std::thread::sleep(Duration::from_millis(100));
    daemon.terminate();
    let rec = recording::read(std::slice::from_ref(&file)).expect("read back");
    assert!(rec.sensor.len() > 3000, "{} samples", rec.sensor.len());
    // The walk plant bears body weight in stance and none in swing: the
    // recorded loads are the plant's, as its own recording has them.
    let mut plant = recording::Recording::default();
    recording::reader::read_into(&sim_file, &mut plant, true).expect("sim recording");
    let by_seq: std::collections::HashMap<u64, _> =
        plant.plant.iter().map(|p| (p.sequence, p)).collect();
    for s in &rec.sensor {
        assert_eq!(
            s.axial_load_n.to_bits(),
            by_seq[&s.sequence].axial_load_n.to_bits(),
            "sample {}",
            s.sequence
        );
    }
    let load_on_n = rorag_core::Config::default().damper.load_on_n;
    assert!(
        rec.sensor.iter().any(|s| s.axial_load_n > load_on_n),
        "some samples loaded"
    );
    assert!(
        rec.sensor.iter().any(|s| s.axial_load_n == 0.0),
        "some in swing"
    );
    let v = verify::verify(&rec).expect("replay");
    assert_eq!(v.mismatches, 0, "{v:?}");
    assert_eq!(v.compared, rec.command.len());
}
