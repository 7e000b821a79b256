//! Faults that must not win, second part: the bounds on "last
//! current repeated", the messages of `verify-recording`, `replay` and
//! `recover` on damaged input, a CSV row of a million fields, and the
//! advice of docs/PROTOCOL.md for reading a `kill -9` file from Python.
//! Each test is named after the fault it pins (docs/FAULTS.md lists them).

use std::path::{Path, PathBuf};
use std::process::{Command as Process, Output};

use rorag_core::{Config, Generator};
use rorag_daemon::control::{ControlLoop, RecorderReport};
use rorag_protocol::SensorSample;
use rorag_record::{Record, RecordingInfo, SegmentWriter, WriterOptions};
use rorag_suite::daemon::{
    Client, instance, python, python_mcap, send_walk, start_daemon, write_config,
};
use rorag_suite::{repo_root, rorag_bin, temp_dir};

fn rorag(args: &[&str]) -> Output {
    Process::new(rorag_bin())
        .args(args)
        .output()
        .expect("run rorag")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A walk-like sample at 1 kHz.
fn sample(k: u64) -> SensorSample {
    let t = k as f64 * 1e-3;
    let w = std::f64::consts::TAU / 1.1;
    SensorSample::new(
        k,
        1_000_000_000 + k * 1_000_000,
        10.0 + 20.0 * (w * t).sin(),
        20.0 + 15.0 * (w * t).sin().max(0.0),
        0,
    )
}

/// Writes a recording the way the daemon does (a real control loop, one
/// `Record::Step` per sample), without the records of `skip` (as a full
/// queue drops them), ending with a status record that counts them as
/// `recorder_drops`. Returns the file.
fn write_recording(dir: &Path, name: &str, n: u64, skip: std::ops::Range<u64>) -> PathBuf {
    let cfg = Config::default();
    let path = dir.join(name);
    let options = WriterOptions {
        naming: rorag_record::Naming::Exact,
        path: path.clone(),
        chunk_size_bytes: 4096,
        rotate_size_bytes: 0,
        rotate_duration_s: 0.0,
        // Every command recorded: what the verdict counts below.
        full_rate_commands: true,
    };
    let info = RecordingInfo {
        core_toml: rorag_formats::commented::to_commented_toml(&cfg, "test"),
        file_toml: String::new(),
        instance: "test".into(),
    };
    let mut w = SegmentWriter::open(&options, &info).expect("open recording");
    let mut lp = ControlLoop::new(Generator::new(&cfg).unwrap(), 20_000_000, 0);
    for k in 0..n {
        let s = sample(k);
        let command = lp.on_sample(&s, s.t_ns).expect("current layout");
        if !skip.contains(&k) {
            w.write(&Record::Step {
                sample: s,
                command,
                recv_ns: s.t_ns,
                sent_ns: s.t_ns + 10_000,
            })
            .unwrap();
        }
    }
    let report = RecorderReport {
        drops: skip.end - skip.start,
        ..RecorderReport::default()
    };
    w.write(&Record::Status(lp.status(n * 1_000_000, report)))
        .unwrap();
    w.finish().unwrap();
    path
}

/// Regression: `deadline_ms = 60000` and
/// `reject_burst_limit = 1e9` were legal, so the last current (seen at
/// 2.0 A) could repeat for a minute. Both are refused, the key named.
#[test]
fn deadline_and_reject_burst_beyond_the_repeat_limit_are_refused_with_the_key() {
    let dir = temp_dir("faults2-bounds");
    let cfg = write_config(&dir, "bounds", "[loop]\ndeadline_ms = 60000.0\n");
    let o = rorag(&["run", "--config", s(&cfg)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("loop.deadline_ms"), "{}", stderr(&o));
    assert!(stderr(&o).contains("100"), "says the limit: {}", stderr(&o));

    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("deadline_ms = 60000.0", "deadline_ms = 20.0")
        + "[filter]\nreject_burst_limit = 1000000000\n";
    std::fs::write(&cfg, text).unwrap();
    let o = rorag(&["run", "--config", s(&cfg)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("filter.reject_burst_limit"),
        "{}",
        stderr(&o)
    );
    // The same file for an offline replay: refused the same way.
    let walk = dir.join("w.csv");
    std::fs::write(&walk, "t_s,thigh_deg\n0,1\n0.01,2\n").unwrap();
    let out = dir.join("o.csv");
    let o = rorag(&[
        "replay",
        "--config",
        s(&cfg),
        "--input",
        s(&walk),
        "--output",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("filter.reject_burst_limit"));
}

/// Ragged rows are errors with file:line (rorag-formats); a row of 10^6
/// fields (item 6: accepted silently) gives one short line.
#[test]
fn a_csv_row_of_a_million_fields_is_refused_with_file_and_line() {
    let dir = temp_dir("faults2-wide");
    let cfg = dir.join("c.toml");
    std::fs::write(
        &cfg,
        rorag_formats::commented::to_commented_toml(&Config::default(), "test"),
    )
    .unwrap();
    let walk = dir.join("wide.csv");
    let mut text = String::from("t_s,thigh_deg\n0,1\n0.01");
    text.push_str(&",2".repeat(999_999));
    text.push('\n');
    std::fs::write(&walk, text).unwrap();
    let out = dir.join("o.csv");
    let o = rorag(&[
        "replay",
        "--config",
        s(&cfg),
        "--input",
        s(&walk),
        "--output",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    assert!(
        e.len() < 300,
        "a short line, not the row: {} bytes",
        e.len()
    );
    assert!(
        e.contains("wide.csv:3: 1000000 cells, the header has 2"),
        "{e}"
    );
}

/// Regression: on a recording with counted drops
/// `verify-recording` said "7498 of 7559 commands differ". It names the
/// drops, checks the commands before the first one bit for bit and passes.
#[test]
fn verify_recording_names_the_records_the_recorder_dropped_and_checks_the_rest() {
    let dir = temp_dir("faults2-drops");
    let file = write_recording(&dir, "drops.mcap", 3000, 1500..1600);
    let o = rorag(&["verify-recording", "--input", s(&file)]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("100 records dropped by the recorder"), "{e}");
    assert!(e.contains("the first at step 1501"), "{e}");
    assert!(
        e.contains("all 1500 checked commands bit-identical"),
        "the 1500 before the drop: {e}"
    );
    assert!(!e.contains("commands differ"), "{e}");

    // Without drops every command is checked; nothing is called dropped.
    let whole = write_recording(&dir, "whole.mcap", 2000, 0..0);
    let o = rorag(&["verify-recording", "--input", s(&whole)]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("all 2000 checked commands bit-identical"), "{e}");
    assert!(!e.contains("dropped by the recorder"), "{e}");
}

/// Regression: `replay` of a truncated MCAP exited 0
/// without saying so. It says the recording was cut short and fails,
/// unless `--accept-cut-short` is given (then it warns).
#[test]
fn replay_of_a_cut_short_recording_says_so_and_fails_without_the_flag() {
    let dir = temp_dir("faults2-cut");
    let file = write_recording(&dir, "full.mcap", 3000, 0..0);
    let bytes = std::fs::read(&file).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = dir.join("o.csv");
    let o = rorag(&["replay", "--input", s(&cut), "--output", s(&out)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("cut short") && e.contains("--accept-cut-short"),
        "{e}"
    );
    assert!(!out.exists(), "no partial output without the flag");

    let o = rorag(&[
        "replay",
        "--input",
        s(&cut),
        "--output",
        s(&out),
        "--accept-cut-short",
    ]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("warning: the recording was cut short"), "{e}");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count() - 1;
    assert!(
        rows > 0 && rows < 3000,
        "{rows} rows: the part before the cut"
    );

    // A whole recording replays without a word about it.
    let o = rorag(&["replay", "--input", s(&file), "--output", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("cut short"));
}

/// Regression: `rorag recover` exited 0 and wrote a
/// file for random bytes or an empty file.
#[test]
fn recover_refuses_input_that_is_not_mcap_with_exit_1_and_writes_nothing() {
    let dir = temp_dir("faults2-recover");
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let random: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    for (name, content, needle) in [
        ("random.mcap", random, "no MCAP magic"),
        ("empty.mcap", Vec::new(), "empty file"),
    ] {
        let input = dir.join(name);
        std::fs::write(&input, content).unwrap();
        let output = dir.join(format!("fixed-{name}"));
        let o = rorag(&["recover", "--input", s(&input), "--output", s(&output)]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {e}");
        assert!(
            e.contains("not an MCAP file") && e.contains(needle),
            "{name}: {e}"
        );
        assert!(e.contains(name), "names the file: {e}");
        assert!(!output.exists(), "{name}: nothing written");
    }
}

/// What plain Python `mcap` does on a file cut by `kill -9`: the naive
/// `NonSeekingReader` loop (prints the exception it ends with) and the
/// reading docs/PROTOCOL.md advises (prints how many `/rorag/sensor`
/// messages it got). Keep the advice here and in PROTOCOL.md the same.
const PY_KILL9: &str = r#"
import json, struct, sys
from mcap.reader import NonSeekingReader
from mcap.exceptions import McapError
naive = "none"
try:
    with open(sys.argv[1], "rb") as f:
        for _ in NonSeekingReader(f).iter_messages():
            pass
except Exception as e:
    naive = type(e).__name__

# --- the advice of docs/PROTOCOL.md ("Recovery") ---
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
topics, sensor, tail = {}, [], None
with open(sys.argv[1], "rb") as f:
    try:
        for record in StreamReader(f).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message) and topics.get(record.channel_id) == "/rorag/sensor":
                sensor.append(json.loads(record.data)["sequence"])
    except (McapError, struct.error) as e:  # the unfinished tail
        tail = type(e).__name__
# ---
print(naive, tail, len(sensor), sensor[0] if sensor else -1, sensor[-1] if sensor else -1)
"#;

/// Regression: PROTOCOL.md said Python's
/// `NonSeekingReader` ends a `kill -9` file with `EndOfFile`; it may raise
/// `RecordLengthLimitExceeded` (or `struct.error`) instead. The advised
/// reading gets exactly the samples the Rust reader gets, whichever it is.
#[test]
fn python_reads_a_kill_9_recording_as_protocol_md_advises() {
    if !python_mcap() {
        if std::env::var_os("RORAG_REQUIRE_PYTHON_MCAP").is_some() {
            panic!("Python `mcap` is required (RORAG_REQUIRE_PYTHON_MCAP) but not importable");
        }
        eprintln!(
            "SKIP: Python `mcap` not importable by {} (pip install mcap)",
            python()
        );
        return;
    }
    let dir = temp_dir("faults2-kill9-py");
    let inst = instance("kill9py");
    let file = dir.join("crash.mcap");
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[recorder]\nenabled = true\npath = \"{}\"\nchunk_size_bytes = 8192\nflush_interval_ms = 0\nfull_rate_commands = true\n",
            file.display()
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 1500);
    // Killed with a chunk open (flushed by size only).
    daemon.signal(libc::SIGKILL);
    let _ = daemon.wait(std::time::Duration::from_secs(5));
    let file = rorag_suite::daemon::the_run(&dir, "crash").remove(0);
    let rec = rorag_record::read(std::slice::from_ref(&file)).expect("an unfinished file reads");
    assert!(!rec.sensor.is_empty(), "some chunks were written");

    let out = Process::new(python())
        .args(["-c", PY_KILL9, s(&file)])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "the advised reading raised: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "python on a kill -9 file: naive NonSeekingReader ends with, advised tail, n, first, last: {text}"
    );
    let f: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(f.len(), 5, "{text}");
    assert_ne!(
        f[0], "none",
        "the naive loop fails on an unfinished file: {text}"
    );
    assert_ne!(f[1], "None", "the file was cut: {text}");
    let n: usize = f[2].parse().unwrap();
    assert_eq!(n, rec.sensor.len(), "Python gets what Rust gets: {text}");
    assert_eq!(f[3], rec.sensor[0].sequence.to_string());
    assert_eq!(f[4], rec.sensor.last().unwrap().sequence.to_string());
}

/// docs/FAULTS.md stays true: every test it names is a `fn` in the file it
/// names, every fuzz target it names exists, every row names at least one
/// (or says **untested**), and every fuzz target in the tree is listed.
#[test]
fn the_fault_matrix_names_only_tests_that_exist() {
    let root = repo_root();
    let text = std::fs::read_to_string(root.join("docs/FAULTS.md")).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| #"))
        .collect();
    assert!(rows.len() >= 15, "{} rows", rows.len());
    let mut named = 0;
    let mut targets = Vec::new();
    for row in &rows {
        let tests = row.rsplit(" | ").next().unwrap();
        let refs: Vec<&str> = tests
            .split('`')
            .skip(1)
            .step_by(2)
            .filter(|r| r.contains(".rs"))
            .collect();
        assert!(
            !refs.is_empty() || tests.contains("**untested**"),
            "a row without a test: {row}"
        );
        for r in refs {
            let (file, function) = r.split_once("::").unwrap_or((r, ""));
            let path = root.join(file);
            let source = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{file} (named in docs/FAULTS.md): {e}"));
            if function.is_empty() {
                assert!(
                    source.contains("fuzz_target!"),
                    "{file} is not a fuzz target"
                );
                targets.push(file.to_string());
            } else {
                assert!(
                    source.contains(&format!("fn {function}(")),
                    "docs/FAULTS.md names `{function}`, which is not a fn in {file}"
                );
            }
            named += 1;
        }
    }
    assert!(named >= 30, "{named} tests named");
    for dir in ["fuzz/fuzz_targets", "fuzz/io/fuzz_targets"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let file = format!("{dir}/{}", e.unwrap().file_name().to_string_lossy());
            assert!(
                targets.contains(&file),
                "fuzz target {file} is not in docs/FAULTS.md"
            );
        }
    }
}

/// Found by the `ipc_payloads` fuzz target: a sample with sequence
/// `u64::MAX`, then any other, overflowed `last + 1` in the loop's gap
/// count (a panic with overflow checks, a wrapped count without).
#[test]
fn a_sequence_number_of_u64_max_then_any_other_is_answered_without_overflow() {
    let mut lp = ControlLoop::new(Generator::new(&Config::default()).unwrap(), 20_000_000, 0);
    let mut s = sample(0);
    s.sequence = u64::MAX;
    assert!(lp.on_sample(&s, s.t_ns).is_some());
    let s = sample(1);
    let c = lp.on_sample(&s, s.t_ns).expect("answered");
    assert_eq!(c.sequence, 1);
    assert_eq!(lp.counters().sequence_lost, 0, "a wrap is not a gap");
    // Two jumps of almost 2^64 each: the lost count saturates.
    for sequence in [u64::MAX - 1, 0, u64::MAX - 1] {
        let mut s = sample(2);
        s.sequence = sequence;
        assert!(lp.on_sample(&s, s.t_ns).is_some());
    }
    assert_eq!(lp.counters().sequence_lost, u64::MAX);
}
