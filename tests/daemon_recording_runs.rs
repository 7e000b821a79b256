//! Recordings across restarts and failing disks, with real processes: a
//! restart after `kill -9` leaves the crash's files as they were, completes
//! them next to them and records into new files; `verify-recording`
//! refuses segments of different runs; a recording that cannot be created
//! leaves the knee controlled, the failure logged once and reported on
//! `P/status` and the STATUS= line.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rorag_cli::verify;
use rorag_record as recording;
use rorag_suite::daemon::{
    Client, NotifySocket, Proc, instance, send_walk, start_daemon, write_config,
};
use rorag_suite::temp_dir;

fn run_config(dir: &Path, inst: &str) -> PathBuf {
    write_config(
        dir,
        inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\nchunk_size_bytes = 8192\nflush_interval_ms = 100\nrotate_size_bytes = 65536\n",
            dir.join("r.mcap").display()
        ),
    )
}

fn verify_cli(dir: &Path, files: &[PathBuf], log: &str) -> (bool, String) {
    let mut args = vec!["verify-recording".to_string(), "--input".to_string()];
    args.extend(files.iter().map(|f| f.display().to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut p = Proc::start(&args, &[], dir.join(log));
    let ok = p.wait(Duration::from_secs(60)).success();
    (ok, p.log_text())
}

#[test]
fn a_restart_after_kill_9_keeps_the_crash_recording_completes_it_and_writes_a_new_run() {
    let dir = temp_dir("runs-restart");
    let inst = instance("restart-rec");
    let cfg = run_config(&dir, &inst);

    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon1.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 3000);
    let _ = client.commands_until(Duration::from_secs(3), |c| {
        c.iter().any(|c| c.sequence == 2999)
    });
    std::thread::sleep(Duration::from_millis(600)); // > flush interval
    daemon.signal(libc::SIGKILL);
    let _ = daemon.wait(Duration::from_secs(5));
    drop(client);

    let runs = recording::naming::runs_in(&dir, "r");
    assert_eq!(runs.len(), 1, "{runs:?}");
    let crashed = runs[0].clone();
    assert!(crashed.segments.len() >= 2, "rotated: {crashed:?}");
    assert_eq!(
        crashed.unfinished,
        vec![crashed.segments.last().unwrap().clone()],
        "the open segment is the unfinished one"
    );
    let before: Vec<Vec<u8>> = crashed
        .segments
        .iter()
        .map(|f| std::fs::read(f).unwrap())
        .collect();
    let read_before = recording::read(&crashed.segments).expect("the crash's files read");
    assert!(
        read_before.sensor.len() >= 2900,
        "{}",
        read_before.sensor.len()
    );

    // The same configuration again, as Restart=on-failure does.
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon2.log"), &inst);
    let mut client = Client::new(&inst);
    let recovered = recording::naming::recovered_path(crashed.segments.last().unwrap());
    let until = Instant::now() + Duration::from_secs(20);
    while !recovered.exists() {
        assert!(
            Instant::now() < until,
            "no {} within 20 s; log:\n{}",
            recovered.display(),
            daemon.log_text()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    send_walk(&mut client, 0, 500);
    let _ = client.commands_until(Duration::from_secs(3), |c| {
        c.iter().any(|c| c.sequence == 499)
    });
    std::thread::sleep(Duration::from_millis(100));
    daemon.terminate();

    // The crash's files are byte for byte what they were.
    for (f, bytes) in crashed.segments.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(f).unwrap(),
            bytes,
            "{} changed by the restart",
            f.display()
        );
    }
    let runs = recording::naming::runs_in(&dir, "r");
    assert_eq!(runs.len(), 2, "the old run and a new one: {runs:?}");
    let (old, new) = (&runs[0], &runs[1]);
    assert_eq!(old.id, crashed.id, "the old run sorts first");
    assert!(old.unfinished.is_empty(), "completed: {old:?}");
    assert_eq!(old.segments.last(), Some(&recovered));

    // The old run, completed, reads whole and replays bit for bit.
    let old_rec = recording::read(&old.segments).unwrap();
    assert!(old_rec.damage.is_none(), "{:?}", old_rec.damage);
    assert_eq!(old_rec.sensor.len(), read_before.sensor.len());
    let v = verify::verify(&old_rec).unwrap();
    assert_eq!((v.mismatches, v.missing), (0, 0), "{v:?}");
    let (ok, log) = verify_cli(&dir, &old.segments, "verify-old.log");
    assert!(ok, "{log}");

    // The new run has its own files, finished, with what it was sent.
    assert!(new.segments.iter().all(|f| !crashed.segments.contains(f)));
    let new_rec = recording::read(&new.segments).unwrap();
    assert!(new_rec.damage.is_none(), "{:?}", new_rec.damage);
    assert_eq!(new_rec.sensor.len(), 500);
    assert_ne!(new_rec.files[0].run_id, old_rec.files[0].run_id);

    // A set mixing the two runs is refused, by name.
    let mixed = vec![old.segments[0].clone(), new.segments[0].clone()];
    let (ok, log) = verify_cli(&dir, &mixed, "verify-mixed.log");
    assert!(!ok, "a mix of runs must not verify: {log}");
    assert!(log.contains("segment of run"), "{log}");
    assert!(!log.contains("dropped by the recorder"), "{log}");
    // So is a run with a segment missing.
    if old.segments.len() >= 3 {
        let gap = vec![old.segments[0].clone(), old.segments[2].clone()];
        let (ok, log) = verify_cli(&dir, &gap, "verify-gap.log");
        assert!(!ok && log.contains("follows segment 0"), "{log}");
    }
}

/// A recording directory that cannot exist (its parent is a file: refused
/// for root too) or that is not writable: the daemon starts, answers every
/// sample, says `recorder_state` failed on `P/status` and on the STATUS=
/// line, logs the failure once, and exits 3 at SIGTERM.
#[test]
fn a_recording_that_cannot_be_created_leaves_the_knee_controlled_and_says_so() {
    let dir = temp_dir("runs-unwritable");
    let blocker = dir.join("not-a-dir");
    std::fs::write(&blocker, b"a file").unwrap();
    let read_only = dir.join("read-only");
    std::fs::create_dir_all(&read_only).unwrap();
    let mut perms = std::fs::metadata(&read_only).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
    std::fs::set_permissions(&read_only, perms).unwrap();
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let mut places = vec![blocker.join("r.mcap")];
    if !root {
        places.push(read_only.join("r.mcap"));
    }
    for (k, path) in places.iter().enumerate() {
        let inst = instance(&format!("norec{k}"));
        let cfg = write_config(
            &dir,
            &inst,
            &format!(
                "[loop]\nstatus_interval_ms = 20.0\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\n",
                path.display()
            ),
        );
        let socket = NotifySocket::bind(&dir, &format!("notify{k}.sock"));
        let mut daemon = start_daemon(
            &cfg,
            &[],
            &[socket.env()],
            dir.join(format!("daemon{k}.log")),
            &inst,
        );
        let mut client = Client::new(&inst);
        send_walk(&mut client, 0, 1000);
        let status = client
            .status_until(Duration::from_secs(5), |s| {
                s.recorder_state == rorag_protocol::RECORDER_FAILED && s.samples >= 1000
            })
            .expect("status");
        assert_eq!(
            status.recorder_state,
            rorag_protocol::RECORDER_FAILED,
            "{status:?}\n{}",
            daemon.log_text()
        );
        assert_eq!(status.samples, 1000, "every sample received");
        assert!(status.commands >= 1000, "and answered: {status:?}");
        assert!(status.recorder_lost > 0, "records counted lost: {status:?}");
        assert!(daemon.running(), "the daemon goes on");
        let until = Instant::now() + Duration::from_secs(5);
        let mut said = false;
        while let Some(m) = socket.next_message(until) {
            if m.starts_with("STATUS=") && m.contains("RECORDER FAILED") {
                said = true;
                break;
            }
        }
        assert!(
            said,
            "STATUS= names the failure; log:\n{}",
            daemon.log_text()
        );
        daemon.signal(libc::SIGTERM);
        let exit = daemon.wait(Duration::from_secs(10));
        assert_eq!(exit.code(), Some(3), "{}", daemon.log_text());
        let log = daemon.log_text();
        assert_eq!(
            log.matches("recorder_failed").count(),
            1,
            "logged once:\n{log}"
        );
    }
}
