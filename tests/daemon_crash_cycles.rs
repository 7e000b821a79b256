//! The all-day crash/restart proof, with real processes over real
//! iceoryx2: `rorag sim` publishes at 1 kHz for the whole test while the
//! recording daemon is killed with SIGKILL [`CYCLES`] times, each at a
//! seeded random point, and restarted with the same configuration (what
//! `Restart=on-failure` does). Afterwards:
//! - no file was overwritten: every file's SHA-256 once it is closed (the
//!   crash's files after the kill, a recovered file once it exists) is its
//!   SHA-256 at the end;
//! - every crash's run was completed by a later start (`.recovered.mcap`
//!   next to the unfinished file) and reads whole and replays bit for bit
//!   (the reader and `verify::verify`; `verify-recording` on the last);
//! - per crash, the samples the daemon answered but the file lacks are at
//!   most one flush interval's plus the recorder's polling slack
//!   ([`LOSS_BOUND_SAMPLES`]), and within a run none is missing;
//! - each restart is READY (`READY=1` on `NOTIFY_SOCKET`) within 0.5 s of
//!   its spawn.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rorag_cli::verify;
use rorag_protocol::STATUS_TIMEOUT_COMMAND;
use rorag_record as recording;
use rorag_suite::daemon::{
    Client, NotifySocket, Proc, instance, root_arg, start_notified, write_config,
};
use rorag_suite::temp_dir;
use sha2::{Digest, Sha256};

/// SIGKILL/restart cycles. 20 at 0.25..0.65 s of recorded run each keep
/// the test near 20 s on two cores; each cycle is shorter than a day's
/// run, not different in kind (the crash points fall anywhere in a chunk).
const CYCLES: usize = 20;

/// The seed of the kill points.
const SEED: u64 = 0x5eed_c4a5;

/// The recorder's flush interval, ms: what bounds a crash's loss in time.
const FLUSH_INTERVAL_MS: u64 = 100;

/// Samples a crash may lose of what the daemon answered: one flush
/// interval at 1 kHz (100) plus 50 ms of slack for the recorder thread's
/// polling (a 2 ms sleep when its queue is empty), the queue it had not
/// drained yet and a busy machine's scheduling delay of that thread.
const LOSS_BOUND_SAMPLES: u64 = FLUSH_INTERVAL_MS + 50;

/// How long a restart may take from its spawn to `READY=1`.
const READY_BOUND: Duration = Duration::from_millis(500);

/// splitmix64: the seeded kill points (a test needs no better generator).
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn sha256(path: &Path) -> [u8; 32] {
    Sha256::digest(std::fs::read(path).expect("read a recording")).into()
}

/// Every recording file in `dir` (no `.part` of a recovery in progress).
fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    v.sort();
    v
}

/// Waits for `READY=1` on `socket`; the time it took.
/// The highest sequence answered with a sample's command (not a timeout).
fn last_answered(client: &Client, so_far: &mut Option<u64>) {
    for c in client.commands() {
        if c.status & STATUS_TIMEOUT_COMMAND == 0 {
            *so_far = Some(so_far.map_or(c.sequence, |s| s.max(c.sequence)));
        }
    }
}

#[test]
fn twenty_kill_9_restarts_lose_at_most_a_flush_interval_each_and_overwrite_nothing() {
    let dir = temp_dir("crash-cycles");
    let inst = instance("crash-cycles");
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\nstatus_interval_ms = 50.0\n[recorder]\nenabled = true\npath = \"{}\"\nchunk_size_bytes = 65536\nflush_interval_ms = {FLUSH_INTERVAL_MS}\n",
            dir.join("r.mcap").display()
        ),
    );
    let notify = NotifySocket::bind(&dir, "notify.sock");
    let start = |k: usize| start_notified(&cfg, &[], dir.join(format!("daemon{k}.log")), &notify);

    let (mut daemon, _) = start(0);
    let client = Client::new(&inst);
    let mut sim = Proc::start(
        &[
            "sim",
            "--root-dir",
            &root_arg(),
            "--instance",
            &inst,
            "--duration-s",
            "120",
        ],
        &[],
        dir.join("sim.log"),
    );
    let mut rng = SEED;
    let mut closed: BTreeMap<PathBuf, [u8; 32]> = BTreeMap::new();
    let mut answered_at_crash = Vec::new();
    let mut ready_times = Vec::new();
    for cycle in 0..=CYCLES {
        // The sim's first samples reach the first daemon (it waits for it);
        // each restart answers the running sim again.
        let mut answered = None;
        let until = Instant::now() + Duration::from_secs(5);
        while answered.is_none() {
            assert!(
                Instant::now() < until,
                "cycle {cycle}: no answer; log:\n{}\nsim:\n{}",
                daemon.log_text(),
                sim.log_text()
            );
            last_answered(&client, &mut answered);
            std::thread::sleep(Duration::from_millis(2));
        }
        if cycle == CYCLES {
            break;
        }
        let run_ms = 250 + next(&mut rng) % 400;
        let until = Instant::now() + Duration::from_millis(run_ms);
        while Instant::now() < until {
            last_answered(&client, &mut answered);
            std::thread::sleep(Duration::from_millis(5));
        }
        daemon.kill9();
        // Every command it sent is in the client's buffer by now.
        last_answered(&client, &mut answered);
        answered_at_crash.push(answered.expect("answered"));
        for f in mcap_files(&dir) {
            let h = sha256(&f);
            if let Some(before) = closed.insert(f.clone(), h) {
                assert_eq!(before, h, "{} changed after it was closed", f.display());
            }
        }
        let (d, ready) = start(cycle + 1);
        daemon = d;
        ready_times.push(ready);
    }
    // The last run ends cleanly; a start after it would find nothing to do.
    daemon.terminate();
    sim.kill9();

    // The last crash's files are recovered by the last start.
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        let runs = recording::naming::runs_in(&dir, "r");
        if runs.iter().all(|r| r.unfinished.is_empty()) {
            break;
        }
        assert!(Instant::now() < until, "unrecovered: {runs:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
    for (f, h) in &closed {
        assert_eq!(&sha256(f), h, "{} overwritten", f.display());
    }

    let runs = recording::naming::runs_in(&dir, "r");
    assert_eq!(runs.len(), CYCLES + 1, "one run per start: {runs:?}");
    let mut losses = Vec::new();
    let mut previous_last: Option<u64> = None;
    for (k, run) in runs.iter().enumerate() {
        let rec = recording::read(&run.segments)
            .unwrap_or_else(|e| panic!("run {k} ({}) unreadable: {e}", run.id));
        assert!(rec.damage.is_none(), "run {k}: {:?}", rec.damage);
        let v = verify::verify(&rec).expect("replay");
        assert_eq!((v.mismatches, v.missing), (0, 0), "run {k}: {v:?}");
        let seqs: Vec<u64> = rec.sensor.iter().map(|s| s.sequence).collect();
        let (first, last) = (seqs[0], *seqs.last().expect("samples"));
        assert_eq!(
            seqs.len() as u64,
            last - first + 1,
            "run {k}: no sample missing within the run"
        );
        if let Some(p) = previous_last {
            assert!(first > p, "run {k} starts after the last one");
        }
        previous_last = Some(last);
        if k < CYCLES {
            assert!(
                run.segments
                    .last()
                    .is_some_and(|f| f.to_string_lossy().ends_with(".recovered.mcap")),
                "crash run {k} recovered: {run:?}"
            );
            let answered = answered_at_crash[k];
            assert!(
                answered >= last,
                "run {k}: recorded {last} > answered {answered}"
            );
            losses.push(answered - last);
        }
    }
    let last_crash = &runs[CYCLES - 1].segments;
    let mut args = vec!["verify-recording".to_string(), "--input".to_string()];
    args.extend(last_crash.iter().map(|f| f.display().to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut v = Proc::start(&args, &[], dir.join("verify.log"));
    assert!(
        v.wait(Duration::from_secs(60)).success(),
        "{}",
        v.log_text()
    );

    let worst_loss = losses.iter().copied().max().unwrap_or(0);
    let worst_ready = ready_times.iter().copied().max().unwrap_or_default();
    println!(
        "{CYCLES} crashes: samples answered but not recorded per crash {losses:?} (max {worst_loss}); \
         READY after spawn max {:.1} ms",
        worst_ready.as_secs_f64() * 1e3
    );
    assert!(
        worst_loss <= LOSS_BOUND_SAMPLES,
        "a crash lost {worst_loss} samples > {LOSS_BOUND_SAMPLES}: {losses:?}"
    );
    assert!(
        worst_ready <= READY_BOUND,
        "READY {worst_ready:?} after spawn: {ready_times:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
