//! Faults that must not win, reproduced with real processes over
//! real iceoryx2. Each test is named after the fault it pins.

use std::time::Duration;

use rorag_suite::daemon::{Proc, assert_one_of_each_pair_runs, instance, write_config};
use rorag_suite::temp_dir;

/// Regression: started together, both daemons of a pair ran in 2 of 10
/// tries (the "already publishes" check came before either had created
/// its publisher). With the instance lock exactly one of each pair runs.
#[test]
fn two_daemons_started_together_on_one_instance_one_runs() {
    let dir = temp_dir("daemon-pairs");
    let mut pairs = Vec::new();
    for k in 0..10 {
        let inst = instance(&format!("pair{k}"));
        let pair_dir = dir.join(format!("pair{k}"));
        std::fs::create_dir_all(&pair_dir).unwrap();
        let cfg = write_config(&pair_dir, &inst, "");
        let cfg_s = cfg.to_string_lossy().into_owned();
        let a = Proc::start(
            &["run", "--config", &cfg_s],
            &[],
            dir.join(format!("{k}a.log")),
        );
        let b = Proc::start(
            &["run", "--config", &cfg_s],
            &[],
            dir.join(format!("{k}b.log")),
        );
        pairs.push((a, b));
    }
    assert_one_of_each_pair_runs(pairs);
}

/// Regression: with the recording on a full disk the loop
/// answered every sample but the recording lost seconds while
/// `recorder_drops` stayed 0, `P/status` said nothing and SIGTERM exited 1.
/// Now: `recorder_state` = failed and `recorder_lost` count in `P/status`,
/// every sample is still answered, a `recorder_failed` log event, exit 3.
/// Needs root for a 192 KiB tmpfs (CI runs as root; skipped otherwise).
#[test]
fn a_full_disk_fails_the_recorder_visibly_and_the_loop_goes_on() {
    use rorag_suite::daemon::{Client, send_walk, start_daemon};
    // SAFETY: geteuid(2) cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIP: mounting a small tmpfs needs root");
        return;
    }
    let dir = temp_dir("daemon-full-disk");
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=192k", "tmpfs"])
        .arg(&disk)
        .status()
        .is_ok_and(|s| s.success());
    assert!(mounted, "cannot mount a tmpfs at {}", disk.display());
    struct Unmount(std::path::PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(&self.0).status();
        }
    }
    let _unmount = Unmount(disk.clone());

    let inst = instance("fulldisk");
    let cfg = write_config(
        &dir,
        &inst,
        // No free-space minimum: the disk fills while recording.
        "[loop]\nstatus_interval_ms = 50.0\n[recorder]\nflush_interval_ms = 20\nchunk_size_bytes = 4096\nmin_free_bytes = 0\n",
    );
    let record = disk.join("run.mcap");
    let mut daemon = start_daemon(
        &cfg,
        &["--record", record.to_str().unwrap()],
        &[],
        dir.join("daemon.log"),
        &inst,
    );
    let mut client = Client::new(&inst);
    // 6 s at 1 kHz: far more than 192 KiB of recording.
    send_walk(&mut client, 0, 6000);
    let status = client
        .status_until(Duration::from_secs(3), |s| {
            s.recorder_state == rorag_protocol::RECORDER_FAILED && s.samples >= 6000
        })
        .expect("status");
    assert_eq!(
        status.recorder_state,
        rorag_protocol::RECORDER_FAILED,
        "{status:?}\n{}",
        daemon.log_text()
    );
    assert!(status.recorder_lost > 0, "{status:?}");
    assert!(status.recorder_bytes > 0, "{status:?}");
    assert_eq!(status.samples, 6000, "every sample received");
    assert!(status.commands >= 6000, "and answered: {status:?}");
    daemon.signal(libc::SIGTERM);
    let exit = daemon.wait(Duration::from_secs(10));
    assert_eq!(exit.code(), Some(3), "{}", daemon.log_text());
    assert!(
        daemon.log_text().contains("recorder_failed"),
        "{}",
        daemon.log_text()
    );
}

/// A disk too full for `min_free_bytes` at start: the recording does not
/// start (the knee is controlled, `recorder_state` failed, said once);
/// the retention pass has only a file that is no recording to look at, so
/// it deletes nothing; once that file is gone, the next pass (within
/// `RETRY_INTERVAL_S`) starts a new run and the state is recording again.
/// An old closed run on the same disk is deleted to make room, first.
/// Needs root for a tmpfs (skipped otherwise).
#[test]
fn a_disk_below_the_free_minimum_pauses_the_recording_until_space_is_back() {
    use rorag_suite::daemon::{Client, send_walk, start_daemon};
    // SAFETY: geteuid(2) cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIP: mounting a small tmpfs needs root");
        return;
    }
    let dir = temp_dir("daemon-min-free");
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=4m"])
        .arg("tmpfs")
        .arg(&disk)
        .status()
        .is_ok_and(|s| s.success());
    assert!(mounted, "cannot mount a tmpfs at {}", disk.display());
    struct Unmount(std::path::PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(&self.0).status();
        }
    }
    let _unmount = Unmount(disk.clone());
    // 1 MB of an old run (2020) and 1.5 MB of something else: 1.5 MB free.
    let old_id = rorag_record::naming::run_id("r", 1_577_836_800, "00000000", 1);
    let old = rorag_record::naming::segment_file(&disk, &old_id, 0);
    std::fs::write(&old, vec![1u8; 1_000_000]).unwrap();
    let junk = disk.join("not-a-recording.bin");
    std::fs::write(&junk, vec![2u8; 1_500_000]).unwrap();
    let inst = instance("minfree");
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\nstatus_interval_ms = 50.0\n[recorder]\nenabled = true\npath = \"{}\"\nflush_interval_ms = 100\nmin_free_bytes = 3000000\n",
            disk.join("r.mcap").display()
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 1000);
    let status = client
        .status_until(Duration::from_secs(3), |s| s.samples >= 1000)
        .expect("status");
    assert_eq!(
        status.recorder_state,
        rorag_protocol::RECORDER_FAILED,
        "{status:?}"
    );
    assert_eq!(status.recorder_deleted_files, 1, "the old run went first");
    assert!(
        !old.exists() && junk.exists(),
        "only recordings are deleted"
    );
    assert!(
        status.commands >= 1000,
        "the knee is controlled: {status:?}"
    );
    assert!(rorag_record::naming::runs_in(&disk, "r").is_empty());
    // Counted while paused (samples, their commands' records, statuses).
    let paused = client
        .status_until(Duration::from_secs(3), |s| s.recorder_lost >= 1000)
        .expect("status");
    assert!(paused.recorder_lost >= 1000, "{paused:?}");
    // Room again: the recording resumes, into a new run.
    std::fs::remove_file(&junk).unwrap();
    let status = client
        .status_until(Duration::from_secs(15), |s| {
            s.recorder_state == rorag_protocol::RECORDER_RECORDING
        })
        .expect("status");
    assert_eq!(
        status.recorder_state,
        rorag_protocol::RECORDER_RECORDING,
        "{}",
        daemon.log_text()
    );
    // Nothing is lost once recording: the count the new run must note.
    let lost_before_resume = status.recorder_lost;
    send_walk(&mut client, 1000, 1000);
    std::thread::sleep(Duration::from_millis(300));
    daemon.signal(libc::SIGTERM);
    let exit = daemon.wait(Duration::from_secs(10));
    let log = daemon.log_text();
    assert_eq!(
        exit.code(),
        Some(3),
        "a recording with a gap fails the run: {log}"
    );
    assert_eq!(
        log.matches("recorder_failed").count(),
        1,
        "said once: {log}"
    );
    assert!(log.contains("recording_resumed"), "{log}");
    let runs = rorag_record::naming::runs_in(&disk, "r");
    assert_eq!(runs.len(), 1, "{runs:?}");
    let rec = rorag_record::read(&runs[0].segments).unwrap();
    assert!(
        rec.sensor.iter().any(|s| s.sequence >= 1000),
        "recorded after the resume"
    );
    // The new run says what precedes it is missing: the 1000 samples sent
    // while paused, and as many records as `P/status` counted lost.
    let (lost_records, lost_samples) = rec.files[0].gap.expect("a `gap` in the resumed run");
    assert_eq!(lost_samples, 1000, "every sample of the pause");
    assert_eq!(lost_records, lost_before_resume, "{paused:?}");
    assert!(
        rec.sensor.iter().all(|s| s.sequence >= 1000),
        "none of the pause's samples recorded"
    );
    drop(_unmount);
    let _ = std::fs::remove_dir_all(&dir);
}
