//! `cargo bench --bench loop_latency`: end-to-end latency of the control
//! loop, sample publish -> command receive, measured by a sensor process
//! against the real `rorag run` daemon, with a UDP loopback baseline in the
//! same run.
//!
//! Four variants, one after the other, 100 000 samples each after 2 000 of
//! warm-up (`RORAG_BENCH_QUICK=1`: 10 000 after 500, under a minute in
//! all), paced at 1 kHz with real `CLOCK_MONOTONIC` timestamps:
//!
//! - `iceoryx2_busy`: `rorag run` with `[loop] wait = "busy"`; this process
//!   publishes each [`SensorSample`] on `P/sensor` and spins on `P/command`
//!   until the [`Command`] with the same sequence number arrives. (A busy
//!   daemon ignores `P/wake`, so the sensor does not notify it.)
//! - `iceoryx2_event`: `rorag run` with `wait = "event"`; the sensor
//!   notifies `P/wake` after each sample and sleeps on `P/command/event`.
//! - `udp_busy` / `udp_blocking`: the same 48-byte sample and 96-byte
//!   command (the `#[repr(C)]` layouts of [`rorag_protocol`]) over
//!   a connected UDP loopback socket pair, non-blocking and spinning or
//!   blocking on both sides. The answering side is a child process (this
//!   binary re-executed) that runs the same `Generator::process` per sample
//!   on the same configuration.
//!
//! A **missed deadline** is a command that arrived more than one period
//! (1 ms) after its sample was published, i.e. after the next sample was
//! due; a sample without an answer within 50 ms counts as missed too.
//!
//! CPUs: with two or more CPUs, the sensor (this process) is pinned to one
//! and the answering side (the daemon's control thread, the UDP child) to
//! another, so the two spinners of the busy variants never share a core.
//! `RORAG_BENCH_CPUS=S,A` picks them (sensor S, answerer A; e.g. an
//! isolated core for A). `RORAG_BENCH_FIFO_PRIORITY=P` (1..99) adds
//! `mlockall` and `SCHED_FIFO` priority P on both sides. `RORAG_BIN` names
//! a `rorag` binary to use instead of building `target/<profile>/rorag`.
//!
//! Then the sensor deadline (`deadline_event`, `deadline_busy`, issue
//! 13.3; see [`deadline`]): the sensor goes silent after a burst, and the
//! time from its last sample to the first safe-state command, minus the
//! 20 ms deadline, is the lateness; percentiles per mode and the daemon's
//! own `deadline_late_max_ns`. Its own table, `deadline` section.
//! `RORAG_BENCH_ONLY=latency` or `=deadline` runs one part.
//!
//! Output: a table on stdout, `target/bench-results/loop_latency.json` of
//! the repository (whatever `CARGO_TARGET_DIR` is) and, when
//! `RORAG_BENCHMARKS_MD` names a file, its `latency` section.

mod deadline;
mod iceoryx;
mod report;
mod udp;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use rorag_cli::synth::{SynthSettings, synthesize};
use rorag_daemon::realtime;
use rorag_protocol::{DaemonStatus, SensorSample};

/// Sample period, ns (1 kHz).
pub(crate) const PERIOD_NS: u64 = 1_000_000;
/// A sample not answered within this long is lost (and a missed deadline).
const ANSWER_TIMEOUT_NS: u64 = 50_000_000;
/// Env var that turns this binary into the UDP answering child (`busy` or `blocking`).
const CHILD_ENV: &str = "RORAG_LOOP_LATENCY_CHILD";
/// Env vars of the child: the parent's UDP port, the config file, its CPU, FIFO priority.
const CHILD_PEER_ENV: &str = "RORAG_LOOP_LATENCY_PEER";
const CHILD_CONFIG_ENV: &str = "RORAG_LOOP_LATENCY_CONFIG";
const CHILD_CPU_ENV: &str = "RORAG_LOOP_LATENCY_CPU";
/// The datagram that stops the UDP child.
const STOP_DATAGRAM: &[u8] = b"stop";

/// Set by SIGINT/SIGTERM: the measurement stops and everything is cleaned up.
pub(crate) static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// The four measured exchanges.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Variant {
    IceoryxBusy,
    IceoryxEvent,
    UdpBusy,
    UdpBlocking,
}

impl Variant {
    const ALL: [Variant; 4] = [
        Variant::IceoryxBusy,
        Variant::IceoryxEvent,
        Variant::UdpBusy,
        Variant::UdpBlocking,
    ];

    /// Key in `loop_latency.json`.
    fn key(self) -> &'static str {
        match self {
            Variant::IceoryxBusy => "iceoryx2_busy",
            Variant::IceoryxEvent => "iceoryx2_event",
            Variant::UdpBusy => "udp_busy",
            Variant::UdpBlocking => "udp_blocking",
        }
    }

    /// Human-readable name.
    fn label(self) -> &'static str {
        match self {
            Variant::IceoryxBusy => "iceoryx2 + `rorag run`, busy-poll",
            Variant::IceoryxEvent => "iceoryx2 + `rorag run`, event-driven",
            Variant::UdpBusy => "UDP loopback, busy (non-blocking spin)",
            Variant::UdpBlocking => "UDP loopback, blocking",
        }
    }

    fn busy(self) -> bool {
        matches!(self, Variant::IceoryxBusy | Variant::UdpBusy)
    }

    /// The UDP variant this one is compared with.
    fn baseline(self) -> Option<Variant> {
        match self {
            Variant::IceoryxBusy => Some(Variant::UdpBusy),
            Variant::IceoryxEvent => Some(Variant::UdpBlocking),
            _ => None,
        }
    }
}

/// Run settings, from the environment.
#[derive(Clone, Debug)]
struct Settings {
    quick: bool,
    samples: usize,
    warmup: usize,
    sensor_cpu: Option<usize>,
    answer_cpu: Option<usize>,
    fifo_priority: i32,
}

impl Settings {
    fn from_env() -> Result<Self, String> {
        let quick = std::env::var("RORAG_BENCH_QUICK").is_ok_and(|v| !v.is_empty() && v != "0");
        let (sensor_cpu, answer_cpu) = match std::env::var("RORAG_BENCH_CPUS") {
            Ok(v) => {
                let cpus: Vec<usize> = v
                    .split(',')
                    .map(|c| c.trim().parse::<usize>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| format!("RORAG_BENCH_CPUS={v}: expected `S,A` (CPU ids)"))?;
                match cpus[..] {
                    [s, a] => (Some(s), Some(a)),
                    _ => return Err(format!("RORAG_BENCH_CPUS={v}: expected two CPU ids")),
                }
            }
            Err(_) => {
                let cpus = realtime::allowed_cpus();
                match cpus[..] {
                    [.., s, a] => (Some(s), Some(a)),
                    _ => (None, None),
                }
            }
        };
        let fifo_priority = match std::env::var("RORAG_BENCH_FIFO_PRIORITY") {
            Ok(v) => v
                .parse::<i32>()
                .ok()
                .filter(|p| (0..=99).contains(p))
                .ok_or_else(|| format!("RORAG_BENCH_FIFO_PRIORITY={v}: expected 0..99"))?,
            Err(_) => 0,
        };
        Ok(Self {
            quick,
            samples: if quick { 10_000 } else { 100_000 },
            warmup: if quick { 500 } else { 2_000 },
            sensor_cpu,
            answer_cpu,
            fifo_priority,
        })
    }
}

/// Latency distribution of one variant.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    p50_ns: u64,
    p99_ns: u64,
    p999_ns: u64,
    max_ns: u64,
    /// Samples measured (answered or lost).
    samples: usize,
    /// Answers later than one period, plus lost samples.
    missed: usize,
    /// Samples never answered (within [`ANSWER_TIMEOUT_NS`]).
    lost: usize,
    /// The daemon's own last `P/status` (iceoryx2 variants): its
    /// receive -> send loop time, since start.
    daemon: Option<DaemonStatus>,
}

impl Stats {
    /// Quantiles of the answered latencies (sorted in place).
    fn from_latencies(latencies: &mut [u64], missed: usize, lost: usize) -> Self {
        latencies.sort_unstable();
        let q = |q: f64| quantile(latencies, q);
        Self {
            p50_ns: q(0.5),
            p99_ns: q(0.99),
            p999_ns: q(0.999),
            max_ns: latencies.last().copied().unwrap_or(0),
            samples: latencies.len() + lost,
            missed,
            lost,
            daemon: None,
        }
    }
}

/// The `q` quantile (nearest rank) of `sorted`; 0 when it is empty.
pub(crate) fn quantile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// One side of an exchange, as the sensor sees it.
trait Link {
    /// Publishes one sample.
    fn publish(&mut self, sample: &SensorSample);
    /// Waits for the command answering `sequence`; returns its receive time
    /// (monotonic ns), or `None` once `until_ns` has passed.
    fn answer(&mut self, sequence: u64, until_ns: u64) -> Option<u64>;
    /// Housekeeping between samples (outside the measured window).
    fn idle(&mut self) {}
}

/// The walk the sensor plays: (thigh, knee) at 1 kHz, cycled.
fn walk_angles() -> Vec<(f64, f64)> {
    let walk = synthesize(&SynthSettings {
        duration_s: 60.0,
        rate_hz: 1000.0,
        cycle_time_s: 1.1,
        ..SynthSettings::default()
    })
    .expect("synthetic walk");
    let knee = walk.knee_deg.as_deref().unwrap_or(&[]);
    walk.thigh_deg
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, knee.get(i).copied().unwrap_or(f64::NAN)))
        .collect()
}

/// Plays `settings.warmup + settings.samples` samples at 1 kHz through
/// `link` and measures the last `settings.samples`.
fn measure(link: &mut dyn Link, walk: &[(f64, f64)], settings: &Settings) -> Result<Stats, String> {
    let total = settings.warmup + settings.samples;
    let mut latencies = Vec::with_capacity(settings.samples);
    let (mut missed, mut lost) = (0usize, 0usize);
    let mut tick = rorag_protocol::clock::monotonic_ns() + PERIOD_NS;
    for k in 0..total {
        if INTERRUPTED.load(Ordering::Relaxed) {
            return Err("interrupted".into());
        }
        rorag_protocol::clock::sleep_until_ns(tick);
        let (thigh, knee) = walk[k % walk.len()];
        let sequence = k as u64 + 1;
        let published = rorag_protocol::clock::monotonic_ns();
        link.publish(&SensorSample::new(sequence, published, thigh, knee, 0));
        let answered = link.answer(sequence, published + ANSWER_TIMEOUT_NS);
        if k >= settings.warmup {
            match answered {
                Some(t) => {
                    let latency = t.saturating_sub(published);
                    latencies.push(latency);
                    if latency > PERIOD_NS {
                        missed += 1;
                    }
                }
                None => {
                    lost += 1;
                    missed += 1;
                }
            }
        }
        link.idle();
        tick += PERIOD_NS;
        let now = rorag_protocol::clock::monotonic_ns();
        if now > tick + PERIOD_NS {
            // Fell behind by more than a period (preempted): resynchronize
            // instead of sending a burst.
            tick = now + PERIOD_NS;
        }
    }
    Ok(Stats::from_latencies(&mut latencies, missed, lost))
}

/// `mlockall` and `SCHED_FIFO` at `priority` for the calling thread.
fn make_realtime(priority: i32) -> Result<(), String> {
    realtime::lock_memory().map_err(|e| format!("mlockall: {e}"))?;
    realtime::set_fifo_priority(priority).map_err(|e| format!("SCHED_FIFO {priority}: {e}"))
}

/// `<repository>/target/bench-results`, where other tools look for it
/// (whatever the target directory of the build; as `core_step`).
fn results_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-results")
}

fn run() -> Result<(), String> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic (async-signal-safe).
        unsafe { libc::signal(sig, on_signal as *const () as libc::sighandler_t) };
    }
    let settings = Settings::from_env()?;
    let bin = rorag_suite::rorag_bin();
    eprintln!("loop_latency: {}", bin.display());
    if let Some(cpu) = settings.sensor_cpu {
        // Before spawning: the daemon's non-real-time threads inherit this
        // CPU and stay off the answering core.
        realtime::pin_current_thread(&[cpu])
            .map_err(|e| format!("cannot pin to CPU {cpu}: {e}"))?;
    }
    if settings.fifo_priority > 0 {
        make_realtime(settings.fifo_priority)?;
    }
    let walk = walk_angles();
    eprintln!(
        "loop_latency: {} samples + {} warm-up per variant at 1 kHz; {}",
        settings.samples,
        settings.warmup,
        report::machine(&settings)
    );
    let only = std::env::var("RORAG_BENCH_ONLY").unwrap_or_default();
    if !matches!(only.as_str(), "" | "latency" | "deadline") {
        return Err(format!(
            "RORAG_BENCH_ONLY={only}: expected `latency` or `deadline`"
        ));
    }
    let dir = results_dir();
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let md = std::env::var_os("RORAG_BENCHMARKS_MD").map(PathBuf::from);
    if only != "deadline" {
        latency(&walk, &settings, &dir, md.as_deref())?;
    }
    if only != "latency" {
        let mut results = Vec::new();
        for busy in [false, true] {
            let key = if busy {
                "deadline_busy"
            } else {
                "deadline_event"
            };
            eprintln!("loop_latency: {key} ...");
            let stats = deadline::run_deadline(busy, &walk, &settings)
                .map_err(|e| format!("{key}: {e}"))?;
            results.push((key, stats));
        }
        let table = report::deadline_markdown(&results, &settings);
        println!("{table}");
        let path = dir.join("loop_deadline.json");
        std::fs::write(&path, report::deadline_json(&results))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("loop_latency: wrote {}", path.display());
        if let Some(md) = &md {
            rorag_cli::report::update_section(md, "deadline", &table)
                .map_err(|e| format!("{}: {e}", md.display()))?;
            eprintln!(
                "loop_latency: updated the deadline section of {}",
                md.display()
            );
        }
    }
    Ok(())
}

/// The four latency variants, their table and `loop_latency.json`.
fn latency(
    walk: &[(f64, f64)],
    settings: &Settings,
    dir: &Path,
    md: Option<&Path>,
) -> Result<(), String> {
    let mut results = Vec::new();
    for v in Variant::ALL {
        eprintln!("loop_latency: {} ...", v.label());
        let stats = match v {
            Variant::IceoryxBusy | Variant::IceoryxEvent => {
                iceoryx::run_iceoryx2(v, walk, settings)
            }
            Variant::UdpBusy | Variant::UdpBlocking => udp::run_udp(v, walk, settings),
        }
        .map_err(|e| format!("{}: {e}", v.key()))?;
        if stats.lost > 0 {
            eprintln!(
                "loop_latency: {}: {} samples unanswered",
                v.key(),
                stats.lost
            );
        }
        results.push((v, stats));
    }
    let table = report::markdown(&results, settings);
    println!("{table}");
    let path = dir.join("loop_latency.json");
    std::fs::write(&path, report::json(&results))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("loop_latency: wrote {}", path.display());
    if let Some(md) = md {
        rorag_cli::report::update_section(md, "latency", &table)
            .map_err(|e| format!("{}: {e}", md.display()))?;
        eprintln!(
            "loop_latency: updated the latency section of {}",
            md.display()
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    if let Ok(mode) = std::env::var(CHILD_ENV) {
        return match udp::udp_child(&mode) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("loop_latency UDP child: {e}");
                ExitCode::FAILURE
            }
        };
    }
    // `cargo bench` passes `--bench`; `cargo test --benches` does not: a
    // benchmark measures, it is no test, so it does nothing there.
    let args: Vec<String> = std::env::args().skip(1).collect();
    if !args.iter().any(|a| a == "--bench") {
        eprintln!("loop_latency: not run without --bench (use `cargo bench --bench loop_latency`)");
        return ExitCode::SUCCESS;
    }
    // A name filter (`cargo bench -- NAME`) that does not name this benchmark skips it.
    let filters: Vec<&String> = args.iter().filter(|a| !a.starts_with('-')).collect();
    if !filters.is_empty() && !filters.iter().any(|f| "loop_latency".contains(f.as_str())) {
        return ExitCode::SUCCESS;
    }
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("loop_latency: {e}");
            ExitCode::FAILURE
        }
    }
}
