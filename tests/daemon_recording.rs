//! MCAP recording of a real `rorag run` fed by a real `rorag sim`: every
//! sequence number is in the file, the file reads back in Rust and in
//! Python `mcap`, replaying it gives bit-identical commands (also across
//! silences, NaN bursts and a live parameter change), and a file cut short
//! by `kill -9` is recovered.

use std::path::Path;
use std::time::Duration;

use rorag_cli::verify;
use rorag_core::SyncMode;
use rorag_protocol::{ACK_APPLIED, ParamsRequest};
use rorag_record as recording;
use rorag_suite::daemon::{
    Client, GAIT_TOML, Proc, instance, python_mcap, send_walk, start_daemon,
    start_recording_daemon, start_sim, steady_mb_per_hour, write_config,
};
use rorag_suite::temp_dir;

/// Python check: reads FILE with `mcap` and prints `sensor_count first last
/// status_count config_bytes`; the sensor samples of a default recording
/// from its CDR batches (docs/PROTOCOL.md: the sequence column, after the
/// step column, byte plane by byte plane, as differences).
const PY_READ: &str = r#"
import json, sys
from mcap.reader import make_reader
seqs, status, cfg = [], 0, 0
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    for schema, channel, message in r.iter_messages():
        if channel.topic == "/rorag/sensor":
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            m = json.loads(message.data)
            assert message.log_time == m["t_ns"]
            seqs.append(m["sequence"])
        elif channel.topic == "/rorag/sensor/batch":
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            d = message.data
            n = int.from_bytes(d[4:8], "little")
            col = d[12 + 8 * n:12 + 16 * n]
            prev = 0  # the first row is its difference to 0
            for i in range(n):
                prev = (prev + sum(col[j * n + i] << (8 * j) for j in range(8))) % (1 << 64)
                seqs.append(prev)
        elif channel.topic == "/rorag/command":
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        elif channel.topic == "/rorag/status":
            status += 1
    for md in r.iter_metadata():
        if md.name == "config":
            cfg = len(md.metadata["core_toml"])
print(len(seqs), seqs[0], seqs[-1], status, cfg)
"#;

fn python_read(path: &Path) -> Option<Vec<u64>> {
    if !python_mcap() {
        if std::env::var_os("RORAG_REQUIRE_PYTHON_MCAP").is_some() {
            panic!("Python `mcap` is required (RORAG_REQUIRE_PYTHON_MCAP) but not importable");
        }
        eprintln!(
            "SKIP: Python `mcap` not importable by {} (pip install mcap, or set RORAG_PYTHON); \
             Python read-back not checked",
            rorag_suite::daemon::python()
        );
        return None;
    }
    let out = std::process::Command::new(rorag_suite::daemon::python())
        .args(["-c", PY_READ, path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python mcap failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(
        String::from_utf8_lossy(&out.stdout)
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect(),
    )
}

#[test]
fn recording_has_every_sample_reads_back_and_replays_bit_identically() {
    let dir = temp_dir("daemon-record");
    let inst = instance("record");
    let file = dir.join("run.mcap");
    let mut daemon = start_recording_daemon(
        &dir,
        &inst,
        "[loop]\ndeadline_ms = 40.0\nstatus_interval_ms = 50.0\n[recorder]\nnaming = \"exact\"\n",
        &file,
    );
    let client = Client::new(&inst);
    let mut sim = start_sim(
        &inst,
        &[
            "--duration-s",
            "2.5",
            "--silence",
            "0.8:0.15",
            "--nan",
            "1.5:0.03",
            "--noise-deg",
            "0.2",
        ],
        dir.join("sim.log"),
    );
    // A live parameter change in the middle of the walk.
    std::thread::sleep(Duration::from_millis(1200));
    let mut gait = rorag_daemon::daemon_config::RunConfig::from_toml(GAIT_TOML)
        .unwrap()
        .core
        .gait;
    gait.cycle_time_s = 1.2;
    client.request(ParamsRequest::new(
        1,
        Some(&gait),
        Some(SyncMode::PreviousCycle),
    ));
    assert_eq!(
        client.ack(1, Duration::from_secs(2)).expect("ack").result,
        ACK_APPLIED
    );
    let status = sim.wait(Duration::from_secs(10));
    assert!(status.success(), "sim failed: {}", sim.log_text());
    std::thread::sleep(Duration::from_millis(100));
    daemon.terminate();

    let published = rorag_suite::daemon::number_after(&sim.log_text(), "published ") as usize;

    let rec = recording::read(std::slice::from_ref(&file)).expect("read back");
    assert!(
        rec.damage.is_none(),
        "a cleanly stopped file is complete: {:?}",
        rec.damage
    );
    let seqs: Vec<u64> = rec.sensor.iter().map(|s| s.sequence).collect();
    assert_eq!(seqs.len(), published, "every published sample is recorded");
    assert!(
        seqs.windows(2).all(|w| w[1] > w[0]),
        "in order, no duplicates"
    );
    // Only the silence leaves a hole: every sequence outside it is present.
    let holes: Vec<u64> = seqs
        .windows(2)
        .filter(|w| w[1] != w[0] + 1)
        .flat_map(|w| w[0] + 1..w[1])
        .collect();
    assert!(
        holes.len() >= 140 && holes.len() <= 160,
        "the 150 ms silence at 1 kHz: {} missing",
        holes.len()
    );
    assert!(
        holes.iter().all(|&s| (790..=960).contains(&s)),
        "holes only in the silence: {holes:?}"
    );
    assert_eq!(seqs[0], 0);
    // The NaN burst was recorded as sent (null in JSON -> NaN) and rejected.
    let nans = rec.sensor.iter().filter(|s| s.thigh_deg.is_nan()).count();
    assert!((25..=35).contains(&nans), "{nans} NaN samples");
    // Timeouts during the silence, one parameter change, statuses, timings.
    assert!(
        rec.command.iter().any(|c| c.timeout),
        "the silence produced safe-state commands"
    );
    assert_eq!(rec.params.len(), 1);
    // The default recording: timing of 1 step in 100, commands of 1 in 20
    // (and every timeout), digests of every command.
    assert!(rec.timing.iter().all(|t| t.step % 100 == 0));
    assert!(
        rec.timing.len() + 2 >= published / 100,
        "{}",
        rec.timing.len()
    );
    assert!(
        rec.command
            .iter()
            .all(|c| c.timeout || c.step % rorag_record::writer::DECIMATION_STEPS == 0)
    );
    assert!(!rec.digests.is_empty());
    assert!(rec.status.len() >= 10);
    assert!(rec.core_toml.contains("cycle_time_s"));

    let v = verify::verify(&rec).expect("replay");
    assert_eq!(
        v.mismatches, 0,
        "replay differs from the recorded commands: {v:?}"
    );
    assert_eq!(v.missing, 0);
    assert_eq!(v.compared, rec.command.len());
    assert!(
        v.compared > published / rorag_record::writer::DECIMATION_STEPS as usize,
        "1 in 40 samples' commands and the timeouts compared"
    );
    assert_eq!(v.digest_mismatches, 0, "{v:?}");
    assert!(
        v.digested_commands > published,
        "every sample's and timeout's command in a digest: {v:?}"
    );

    // The CLI check agrees.
    let mut verify = Proc::start(
        &["verify-recording", "--input", file.to_str().unwrap()],
        &[],
        dir.join("verify.log"),
    );
    assert!(
        verify.wait(Duration::from_secs(30)).success(),
        "{}",
        verify.log_text()
    );

    if let Some(py) = python_read(&file) {
        assert_eq!(py[0] as usize, published, "Python sees every sample");
        assert_eq!((py[1], py[2]), (seqs[0], *seqs.last().unwrap()));
        assert_eq!(py[3] as usize, rec.status.len());
        assert!(py[4] > 0, "config metadata");
    }
}

#[test]
fn kill_9_while_recording_loses_at_most_the_open_chunk_and_recovers() {
    let dir = temp_dir("daemon-crash");
    let inst = instance("crash");
    let file = dir.join("crash.mcap");
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\nchunk_size_bytes = 16384\nflush_interval_ms = 100\n",
            file.display()
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 1500);
    let _ = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 1499)
    });
    std::thread::sleep(Duration::from_millis(600)); // > flush interval (100 ms), with margin
    daemon.signal(libc::SIGKILL);
    let _ = daemon.wait(Duration::from_secs(5));

    let run = rorag_suite::daemon::the_run(&dir, "crash");
    assert_eq!(run.len(), 1, "{run:?}");
    let file = run[0].clone();
    let rec = recording::read(std::slice::from_ref(&file)).expect("an unfinished file still reads");
    let seqs: Vec<u64> = rec.sensor.iter().map(|s| s.sequence).collect();
    assert_eq!(
        seqs,
        (0..seqs.len() as u64).collect::<Vec<_>>(),
        "a gap-free prefix"
    );
    assert_eq!(
        seqs.len(),
        1500,
        "flushed within the flush interval before the kill"
    );
    let v = verify::verify(&rec).unwrap();
    assert_eq!((v.mismatches, v.missing), (0, 0));

    let fixed = dir.join("fixed.mcap");
    let mut recover = Proc::start(
        &[
            "recover",
            "--input",
            file.to_str().unwrap(),
            "--output",
            fixed.to_str().unwrap(),
        ],
        &[],
        dir.join("recover.log"),
    );
    assert!(
        recover.wait(Duration::from_secs(30)).success(),
        "{}",
        recover.log_text()
    );
    let again = recording::read(std::slice::from_ref(&fixed)).unwrap();
    assert!(again.damage.is_none(), "the recovered file is complete");
    assert_eq!(again.sensor.len(), rec.sensor.len());
    assert_eq!(again.command.len(), rec.command.len());
    assert_eq!(again.core_toml, rec.core_toml, "metadata carried over");
    assert_eq!(verify::verify(&again).unwrap().mismatches, 0);
    if let Some(py) = python_read(&fixed) {
        assert_eq!(py[0], 1500, "Python reads the recovered file");
    }
}

#[test]
fn rotation_by_size_splits_the_recording_into_segments_that_replay_together() {
    let dir = temp_dir("daemon-rotate");
    let inst = instance("rotate");
    let file = dir.join("rot.mcap");
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\nchunk_size_bytes = 8192\nrotate_size_bytes = 65536\nfull_rate_commands = true\n",
            file.display()
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 2000);
    let _ = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 1999)
    });
    std::thread::sleep(Duration::from_millis(100));
    daemon.terminate();
    let segments = rorag_suite::daemon::the_run(&dir, "rot");
    assert!(segments.len() >= 2, "rotated: {segments:?}");
    for s in &segments {
        assert!(
            std::fs::metadata(s).unwrap().len() < 65536 + 40_000,
            "{} too large",
            s.display()
        );
    }
    let rec = recording::read(&segments).unwrap();
    assert_eq!(rec.sensor.len(), 2000);
    let v = verify::verify(&rec).unwrap();
    assert_eq!(
        (v.mismatches, v.missing),
        (0, 0),
        "segments in order replay as one run"
    );
}

/// The default recording of a noisy 1 kHz sensor fits the budget of 80 MB
/// an hour (a month of 16-hour days on a 32 GB card), and every command is
/// still reproducible from it bit for bit. The noise is `rorag sim
/// --noise-deg 0.3`: white Gaussian noise of 0.3 deg standard deviation on
/// both angles, independent per sample, on the synthetic walker, with the
/// simulator's real clock jitter in the stamps. The size is the sensor's
/// noise: a lossless code cannot go below its entropy, about 6 bytes an
/// angle (docs/PROTOCOL.md, *Recording*).
#[test]
fn a_noisy_sensor_records_within_80_mb_an_hour_and_replays_bit_identically() {
    let dir = temp_dir("daemon-record-noisy");
    let inst = instance("noisy");
    let file = dir.join("noisy.mcap");
    let mut daemon = start_recording_daemon(&dir, &inst, "[recorder]\nnaming = \"exact\"\n", &file);
    let mut sim = start_sim(
        &inst,
        &["--duration-s", "20", "--noise-deg", "0.3"],
        dir.join("sim.log"),
    );
    let status = sim.wait(Duration::from_secs(40));
    assert!(status.success(), "sim failed: {}", sim.log_text());
    std::thread::sleep(Duration::from_millis(100));
    daemon.terminate();
    let published = rorag_suite::daemon::number_after(&sim.log_text(), "published ") as usize;

    let mut rec = recording::read(std::slice::from_ref(&file)).expect("read back");
    assert_eq!(rec.sensor.len(), published, "every sample recorded");
    let mb_per_hour = steady_mb_per_hour(&file, &rec);
    eprintln!("noisy recording (0.3 deg): {mb_per_hour:.1} MB an hour at 1 kHz");
    assert!(mb_per_hour <= 80.0, "{mb_per_hour} MB an hour");
    let v = verify::fill_commands(&mut rec).expect("replay");
    assert!(v.identical() && v.digests > 0, "{v:?}");
    // Every sample the loop answered (a loaded machine may leave it stale
    // backlog to drop, recorded as such) has its command back.
    let answered = rec.sensor.iter().filter(|s| !s.dropped).count();
    let regenerated = rec.command.iter().filter(|c| !c.timeout).count();
    assert!(
        answered + 100 >= published,
        "{answered} of {published} answered"
    );
    assert_eq!(
        regenerated, answered,
        "every answered sample's command regenerated"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
