//! Recordings that fit a budget, with real processes over real iceoryx2:
//! the default recording (samples at full rate, 1 command in 20 and
//! digests of every command) replays bit for bit through `rorag replay`
//! given the run, and `rorag recordings` lists, verifies and exports it;
//! the retention budget deletes the oldest closed runs, whole, at start and
//! at a rotation, never the daemon's own run nor one another process
//! writes, and counts the deletions in `P/status`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rorag_record as recording;
use rorag_suite::daemon::{Client, instance, send_walk, start_daemon, the_run, write_config};
use rorag_suite::temp_dir;

/// Runs `rorag ARGS` to its end; its exit status and output (stdout, then
/// stderr).
fn rorag(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(rorag_suite::rorag_bin())
        .args(args)
        .output()
        .expect("run rorag");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

#[test]
fn a_default_recording_replays_every_command_bit_for_bit_from_its_run() {
    let dir = temp_dir("budget-default");
    let inst = instance("budget-default");
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\nflush_interval_ms = 200\nrotate_size_bytes = 65536\nmin_free_bytes = 0\n",
            dir.join("r.mcap").display()
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    let n = 6000;
    send_walk(&mut client, 0, n);
    let _ = client.commands_until(Duration::from_secs(3), |c| {
        c.iter().any(|c| c.sequence == n - 1)
    });
    std::thread::sleep(Duration::from_millis(300));
    daemon.terminate();
    assert!(
        daemon.wait(Duration::from_secs(10)).success(),
        "{}",
        daemon.log_text()
    );

    let segments = the_run(&dir, "r");
    assert!(segments.len() >= 2, "rotated: {segments:?}");
    let rec = recording::read(&segments).unwrap();
    assert_eq!(rec.sensor.len() as u64, n, "every sample, at full rate");
    assert_eq!(rec.decimation(), recording::writer::DECIMATION_STEPS);
    let sample_commands = rec.command.iter().filter(|c| !c.timeout).count() as u64;
    let every = recording::writer::DECIMATION_STEPS;
    assert!(
        sample_commands <= n / every + 1 && sample_commands + 1 >= n / every,
        "1 command in {every}: {sample_commands}"
    );
    assert!(rec.command.iter().all(|c| c.timeout || c.step % every == 0));
    let digested: u64 = rec.digests.iter().map(|d| d.commands).sum();
    assert!(digested >= n, "every command digested: {digested}");

    // The size of an hour at 1 kHz, from this run (the demo's figure is in
    // docs/PROTOCOL.md): the bytes over the samples' time span.
    let bytes: u64 = segments
        .iter()
        .map(|f| std::fs::metadata(f).unwrap().len())
        .sum();
    let span_s = (rec.sensor.last().unwrap().t_ns - rec.sensor[0].t_ns) as f64 * 1e-9;
    let mb_per_hour = bytes as f64 / span_s * 3600.0 / 1e6;
    // Not asserted here: 6 s in 65 kB segments is mostly per-segment
    // metadata (the config, about 10 kB a segment) and 5 chunks a second;
    // `tests/daemon_demo.rs` holds a 24 s closed-loop run to the budget.
    eprintln!(
        "default recording: {bytes} bytes over {span_s:.2} s in {} segments: {mb_per_hour:.1} MB an hour at 1 kHz",
        segments.len()
    );

    // `rorag replay` takes the whole run by its id and proves every command.
    let run_id = recording::naming::runs_in(&dir, "r")[0].id.clone();
    let run_path = dir.join(&run_id);
    let out = dir.join("replay.csv");
    let (ok, log) = rorag(&[
        "replay",
        "--input",
        run_path.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{log}");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count() as u64;
    assert_eq!(rows, n + 1, "header and one row per sample");
    let (ok, log) = rorag(&[
        "recordings",
        "verify",
        "--dir",
        dir.to_str().unwrap(),
        "latest",
    ]);
    assert!(ok, "{log}");
    assert!(
        log.contains("bit-identical") && log.contains("digests of"),
        "{log}"
    );
    let (ok, log) = rorag(&["recordings", "list", "--dir", dir.to_str().unwrap()]);
    assert!(
        ok && log.contains(&run_id) && log.contains("complete"),
        "{log}"
    );
    let csv = dir.join("export.csv");
    let (ok, log) = rorag(&[
        "recordings",
        "export",
        "--dir",
        dir.to_str().unwrap(),
        &run_id,
        "--output",
        csv.to_str().unwrap(),
        "--from-s",
        "1",
        "--to-s",
        "2",
    ]);
    assert!(ok, "{log}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(rorag_cli::recordings::EXPORT_COLUMNS));
    let rows = lines.count();
    assert!((990..=1010).contains(&rows), "1 s at 1 kHz: {rows}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Writes a closed run of stem `r` started at `unix_s`: one segment of
/// `bytes` bytes (its content is never read by the retention pass).
fn old_run(dir: &Path, unix_s: u64, bytes: usize) -> PathBuf {
    let id = recording::naming::run_id("r", unix_s, "00000000", 1);
    let f = recording::naming::segment_file(dir, &id, 0);
    std::fs::write(&f, vec![0u8; bytes]).unwrap();
    f
}

#[test]
fn the_budget_deletes_the_oldest_closed_runs_never_the_open_one_nor_one_being_written() {
    let dir = temp_dir("budget-retention");
    let inst = instance("budget-retention");
    // 2020: older than any run the daemon starts now.
    let written = old_run(&dir, 1_577_836_800, 100_000);
    let oldest = old_run(&dir, 1_577_836_801, 100_000);
    let second = old_run(&dir, 1_577_836_802, 100_000);
    let third = old_run(&dir, 1_577_836_803, 100_000);
    // Another daemon still writing this one: it holds the segment locked.
    let holder = std::fs::File::open(&written).unwrap();
    holder.lock().unwrap();
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\nflush_interval_ms = 200\nrotate_size_bytes = 65536\nmax_total_bytes = 250000\nmin_free_bytes = 0\n",
            dir.join("r.mcap").display()
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    // At start: 400 kB of runs against 250 kB; the locked run stays, the
    // two oldest closed ones go.
    let status = client
        .status_until(Duration::from_secs(5), |s| s.recorder_deleted_files >= 2)
        .expect("a status");
    assert_eq!(status.recorder_deleted_files, 2, "{}", daemon.log_text());
    assert!(!oldest.exists() && !second.exists());
    assert!(written.exists() && third.exists());
    // Recording: the first rotation (65 kB) takes the total past the
    // budget again: the third goes; later rotations find only the locked run
    // and the daemon's own, and delete nothing more.
    send_walk(&mut client, 0, 9000);
    let status = client
        .status_until(Duration::from_secs(5), |s| s.recorder_deleted_files >= 3)
        .expect("a status");
    std::thread::sleep(Duration::from_millis(300));
    daemon.terminate();
    assert!(
        daemon.wait(Duration::from_secs(10)).success(),
        "{}",
        daemon.log_text()
    );
    assert_eq!(status.recorder_deleted_files, 3, "{}", daemon.log_text());
    assert!(!third.exists());
    assert!(
        written.exists(),
        "a run another process writes is never deleted"
    );
    let runs = recording::naming::runs_in(&dir, "r");
    assert_eq!(runs.len(), 2, "{runs:?}");
    let own = &runs[1];
    assert!(own.segments.len() >= 3, "the open run, rotated: {own:?}");
    let rec = recording::read(&own.segments).unwrap();
    assert_eq!(rec.sensor.len(), 9000, "the daemon's own run is whole");
    let log = daemon.log_text();
    assert_eq!(
        log.matches("recording_deleted").count(),
        3,
        "each deletion logged once:\n{log}"
    );
    assert!(log.contains(&recording::naming::run_id(
        "r",
        1_577_836_801,
        "00000000",
        1
    )));
    drop(holder);
    // By hand: a dry run names the locked run (now free) and deletes nothing.
    let (ok, out) = rorag(&[
        "recordings",
        "prune",
        "--dir",
        dir.to_str().unwrap(),
        "--max-total-bytes",
        "65536",
        "--dry-run",
    ]);
    assert!(ok, "{out}");
    assert!(out.contains("would delete r-20200101T000000Z"), "{out}");
    assert!(written.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
