//! Bounded memory on any input: `rorag recover`, `verify-recording` and
//! `replay --input X.mcap` on 50 MB of generated garbage (zeros, random
//! bytes, and both behind a valid MCAP start; a file of a thousand
//! well-formed but useless records; a chunk that claims a huge size) answer
//! with an error naming the file and write nothing, under a 32 MiB limit on
//! their data memory (`RLIMIT_DATA`, set for the child): a reader that
//! slurped the 50 MB file (or trusted a length) would fail to allocate and
//! abort instead. They stream the file, one record at a time.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rorag_suite::temp_dir;

/// 50 MB: larger than the bound, so a reader that slurps the file fails.
const SIZE: usize = 50 << 20;

/// The data memory (heap and private writable mappings) allowed: half the
/// 64 MB the tools promise, and less than the 50 MB file, so a reader that
/// read the whole file fails to allocate (a binary that does that reaches
/// 60 MB on these files; this one stays near 10 MB).
const DATA_LIMIT: u64 = 32 << 20;

/// Runs `rorag ARGS` under [`DATA_LIMIT`]; its exit status and stderr.
fn rorag_limited(args: &[&str], log: &Path) -> (std::process::ExitStatus, String) {
    use std::os::unix::process::CommandExt;
    let err = std::fs::File::create(log).unwrap();
    let mut cmd = std::process::Command::new(rorag_suite::rorag_bin());
    cmd.args(args)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(err);
    let limit = || {
        let l = libc::rlimit {
            rlim_cur: DATA_LIMIT as libc::rlim_t,
            rlim_max: DATA_LIMIT as libc::rlim_t,
        };
        // SAFETY: setrlimit with a valid struct, async-signal-safe.
        if unsafe { libc::setrlimit(libc::RLIMIT_DATA, &l) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(())
    };
    // SAFETY: the hook only calls setrlimit(2).
    unsafe { cmd.pre_exec(limit) };
    let mut child = cmd.spawn().expect("spawn rorag");
    let until = std::time::Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > until {
            let _ = child.kill();
            panic!("rorag {args:?} did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (status, std::fs::read_to_string(log).unwrap_or_default())
}

/// xorshift64*: reproducible "random" bytes without a dependency.
struct Random(u64);

impl Random {
    fn fill(&mut self, out: &mut [u8]) {
        for b in out.chunks_mut(8) {
            let x = &mut self.0;
            *x ^= *x >> 12;
            *x ^= *x << 25;
            *x ^= *x >> 27;
            let v = x.wrapping_mul(0x2545_f491_4f6c_dd1d).to_le_bytes();
            b.copy_from_slice(&v[..b.len()]);
        }
    }
}

fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

/// The magic and an empty Header record: what every MCAP file starts with.
fn mcap_start() -> Vec<u8> {
    [
        rorag_record::reader::MCAP_MAGIC.as_slice(),
        &record(0x01, &[0u8; 8]),
    ]
    .concat()
}

/// What follows a file's start.
enum Fill {
    Zeros,
    Random(u64),
}

/// Writes `start`, then `n` bytes of `fill`, 1 MiB at a time: the test
/// process stays small, because a child's peak RSS counts its parent's
/// memory at the fork.
fn write_file(path: &Path, start: &[u8], fill: Fill, n: usize) {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    f.write_all(start).unwrap();
    let mut buf = vec![0u8; 1 << 20];
    let mut rng = match fill {
        Fill::Zeros => None,
        Fill::Random(seed) => Some(Random(seed)),
    };
    let mut left = n;
    while left > 0 {
        let k = left.min(buf.len());
        if let Some(r) = rng.as_mut() {
            r.fill(&mut buf[..k]);
        }
        f.write_all(&buf[..k]).unwrap();
        left -= k;
    }
    f.flush().unwrap();
}

fn garbage_files(dir: &Path) -> Vec<(PathBuf, &'static str)> {
    let mut files = Vec::new();
    let mut put = |name: &str, start: &[u8], fill: Fill, n: usize, expect: &'static str| {
        let p = dir.join(name);
        write_file(&p, start, fill, n);
        files.push((p, expect));
    };
    put("zeros.mcap", &[], Fill::Zeros, SIZE, "no MCAP magic");
    put(
        "random.mcap",
        &[],
        Fill::Random(0x9e37_79b9),
        SIZE,
        "no MCAP magic",
    );
    let start = mcap_start();
    put(
        "start-then-zeros.mcap",
        &start,
        Fill::Zeros,
        SIZE,
        "opcode 0x00",
    );
    put("start-then-random.mcap", &start, Fill::Random(7), SIZE, "");
    // A thousand 50 kB records of a private opcode: well-formed, skipped,
    // never all in memory.
    let p = dir.join("many-records.mcap");
    {
        use std::io::Write;
        let mut f = std::io::BufWriter::new(std::fs::File::create(&p).unwrap());
        f.write_all(&start).unwrap();
        let one = record(0x80, &vec![0x5au8; SIZE / 1000]);
        for _ in 0..1000 {
            f.write_all(&one).unwrap();
        }
        f.flush().unwrap();
    }
    files.push((p, "no `config` metadata|nothing to recover"));
    // A chunk whose header claims 1 TiB uncompressed.
    let mut chunk = Vec::new();
    chunk.extend_from_slice(&0u64.to_le_bytes());
    chunk.extend_from_slice(&0u64.to_le_bytes());
    chunk.extend_from_slice(&(1u64 << 40).to_le_bytes());
    chunk.extend_from_slice(&0u32.to_le_bytes());
    chunk.extend_from_slice(&4u32.to_le_bytes());
    chunk.extend_from_slice(b"zstd");
    let mut data = vec![0u8; 1 << 20];
    Random(3).fill(&mut data);
    chunk.extend_from_slice(&(data.len() as u64).to_le_bytes());
    chunk.extend_from_slice(&data);
    let p = dir.join("huge-chunk.mcap");
    std::fs::write(&p, [start.clone(), record(0x06, &chunk)].concat()).unwrap();
    files.push((p, "exceeds"));
    files
}

#[test]
fn garbage_files_are_refused_by_name_in_bounded_memory() {
    let dir = temp_dir("recording-memory");
    // The limit leaves room for the binary itself.
    let (status, text) = rorag_limited(&["--version"], &dir.join("version.log"));
    assert!(
        status.success(),
        "rorag runs under {DATA_LIMIT} bytes: {text}"
    );
    let files = garbage_files(&dir);
    for (file, expect) in &files {
        let name = file.display().to_string();
        let out = dir.join("out.mcap");
        let csv = dir.join("out.csv");
        let commands: [Vec<&str>; 3] = [
            vec![
                "recover",
                "--input",
                &name,
                "--output",
                out.to_str().unwrap(),
            ],
            vec!["verify-recording", "--input", &name],
            vec![
                "replay",
                "--input",
                &name,
                "--output",
                csv.to_str().unwrap(),
            ],
        ];
        let file_name = file.file_name().unwrap().to_str().unwrap();
        for args in &commands {
            let (status, text) = rorag_limited(args, &dir.join("cmd.log"));
            assert_eq!(
                status.code(),
                Some(1),
                "{args:?} (not killed, not aborted): {text}"
            );
            assert!(text.contains(file_name), "{args:?} names the file: {text}");
            assert!(
                expect.split('|').any(|e| text.contains(e)),
                "{args:?}: `{expect}` in {text}"
            );
            assert!(!out.exists(), "{args:?} wrote nothing");
            assert!(!csv.exists(), "{args:?} wrote no CSV");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Writes a synthetic recording of `seconds` at 1 kHz through the daemon's
/// recorder thread (commands computed by a control loop, as the daemon
/// does, with sensor noise from [`Random`]), as fast as it can, in `dir`
/// (run naming, stem `long`); the run's id.
fn long_recording(dir: &Path, seconds: u64) -> String {
    use rorag_daemon::recorder::{Record, RecorderSetup, RecordingInfo, spawn};
    let core = rorag_daemon::testing::core_config();
    let setup = RecorderSetup {
        config: rorag_daemon::daemon_config::RecorderConfig {
            enabled: true,
            path: dir.join("long.mcap").to_string_lossy().into_owned(),
            ..Default::default()
        },
        info: RecordingInfo {
            core_toml: toml::to_string(&core).unwrap(),
            file_toml: String::new(),
            instance: "long".into(),
        },
    };
    let (mut handle, thread) = spawn(setup, rorag_daemon::notify::Notifier::default());
    let mut lp = rorag_daemon::control::ControlLoop::new(
        rorag_core::Generator::new(&core).unwrap(),
        u64::MAX,
        0,
    );
    let mut noise = Random(0x9e37_79b9_7f4a_7c15);
    let mut bytes = [0u8; 16];
    for k in 0..seconds * 1000 {
        let t_ns = 1_000_000_000 + k * 1_000_000;
        let phase = k as f64 * 1e-3 * 2.0 * std::f64::consts::PI / 1.1;
        noise.fill(&mut bytes);
        let [a, b] = [0, 8].map(|i| {
            (u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap()) >> 11) as f64
                / (1u64 << 53) as f64
                - 0.5
        });
        let sample = rorag_protocol::SensorSample::new(
            k,
            t_ns,
            10.0 + 20.0 * phase.cos() + a,
            30.0 - 30.0 * phase.cos() + b,
            0,
        );
        let command = lp.on_sample(&sample, t_ns).unwrap();
        while !handle.push(Record::Step {
            sample,
            command,
            recv_ns: t_ns + 10,
            sent_ns: t_ns + 20,
        }) {
            std::thread::sleep(Duration::from_micros(200));
        }
    }
    let summary = thread.finish();
    assert_eq!(summary.error, None);
    let runs = rorag_record::naming::runs_in(dir, "long");
    assert_eq!(runs.len(), 1, "{runs:?}");
    runs[0].id.clone()
}

/// Runs `rorag ARGS` to its end; its exit status, stderr and peak resident
/// memory (`ru_maxrss` of wait4), bytes.
fn rorag_peak_rss(args: &[&str], log: &Path) -> (std::process::ExitStatus, String, u64) {
    use std::os::unix::process::ExitStatusExt;
    let err = std::fs::File::create(log).unwrap();
    // Reaped by wait4 below, which also gives its peak memory.
    #[allow(clippy::zombie_processes)]
    let child = std::process::Command::new(rorag_suite::rorag_bin())
        .args(args)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(err)
        .spawn()
        .expect("spawn rorag");
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value to be written over.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: wait4 on our own child with valid pointers.
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4");
    (
        std::process::ExitStatus::from_raw(status),
        std::fs::read_to_string(log).unwrap_or_default(),
        usage.ru_maxrss as u64 * 1024,
    )
}

/// `rorag replay --input` and `rorag recordings export` stream a long run:
/// their peak memory stays within 64 MB (measured, `ru_maxrss`) on a run of
/// `RORAG_LONG_RECORDING_S` seconds at 1 kHz (default 600; BENCHMARKS.md
/// has the hour's figures), where a replay of the run in memory takes
/// about 0.3 MB a second of it; every sample gets its row.
#[test]
fn a_long_recording_replays_and_exports_in_bounded_memory() {
    let seconds: u64 = rorag_suite::env_setting("RORAG_LONG_RECORDING_S", 600);
    let dir = temp_dir("long-recording");
    let run = long_recording(&dir, seconds);
    let csv = dir.join("replay.csv");
    let (status, log, replay_rss) = rorag_peak_rss(
        &[
            "replay",
            "--input",
            dir.join(&run).to_str().unwrap(),
            "--output",
            csv.to_str().unwrap(),
        ],
        &dir.join("replay.log"),
    );
    assert!(status.success(), "{log}");
    let rows = |p: &Path| {
        std::io::BufRead::lines(std::io::BufReader::new(std::fs::File::open(p).unwrap())).count()
    };
    assert_eq!(
        rows(&csv),
        seconds as usize * 1000 + 1,
        "header + a row a sample"
    );
    let _ = std::fs::remove_file(&csv);
    let export = dir.join("export.csv");
    let (status, log, export_rss) = rorag_peak_rss(
        &[
            "recordings",
            "export",
            "--dir",
            dir.to_str().unwrap(),
            &run,
            "--output",
            export.to_str().unwrap(),
        ],
        &dir.join("export.log"),
    );
    assert!(status.success(), "{log}");
    assert_eq!(rows(&export), seconds as usize * 1000 + 1);
    eprintln!(
        "{seconds} s at 1 kHz: replay peak {:.1} MB, export peak {:.1} MB",
        replay_rss as f64 / 1e6,
        export_rss as f64 / 1e6
    );
    assert!(replay_rss <= 64 << 20, "replay took {replay_rss} bytes");
    assert!(export_rss <= 64 << 20, "export took {export_rss} bytes");
    let _ = std::fs::remove_dir_all(&dir);
}
