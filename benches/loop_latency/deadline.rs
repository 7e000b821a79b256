//! The deadline variants: how late the sensor deadline's
//! first safe-state command is, event mode against busy mode.
//!
//! A trial: [`BURST`] samples at 1 kHz, each answered (the stream is
//! live), then silence. Measured, as the client sees it: the time from the
//! last sample's publish to the receipt of the first command flagged
//! `STATUS_TIMEOUT_COMMAND`, minus `loop.deadline_ms` (20 ms): the
//! lateness. The client waits as a client of that mode would: it sleeps
//! on `P/command/event` in event mode (its own wake-up is inside the
//! figure) and spins on `P/command` in busy mode; the sample's publish ->
//! receive time (a few µs) is inside it too. After [`SETTLE_NS`]
//! more of silence the next trial starts. The daemon's own view is its
//! `P/status` `deadline_late_max_ns` (deadline passed -> safe state
//! handled, every deadline of the run, the repeats every 20 ms of silence
//! included) and `deadline_misses`.
//!
//! Trials: [`TRIALS`] per mode, [`QUICK_TRIALS`] with `RORAG_BENCH_QUICK=1`,
//! or `RORAG_BENCH_DEADLINE_TRIALS=N` (a p99.9 needs 1000 or more).

use std::time::Duration;

use rorag_protocol::{DaemonStatus, STATUS_TIMEOUT_COMMAND, SensorSample};

use crate::iceoryx::{IceoryxLink, start_daemon, write_config};
use crate::{INTERRUPTED, PERIOD_NS, Settings};

/// Samples before each silence.
const BURST: usize = 30;
/// Trials per mode.
const TRIALS: usize = 400;
/// Trials per mode in quick mode.
const QUICK_TRIALS: usize = 60;
/// The documented default sensor deadline the daemon runs with here.
pub(crate) const DEADLINE_NS: u64 = 20_000_000;
/// Silence after the first safe command, before the next trial.
const SETTLE_NS: u64 = 5_000_000;
/// A trial whose safe command does not come within this long is lost.
const GIVE_UP_NS: u64 = 500_000_000;

/// Lateness of one mode's trials.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DeadlineStats {
    pub p50_ns: u64,
    pub p90_ns: u64,
    pub p99_ns: u64,
    pub p999_ns: u64,
    pub max_ns: u64,
    /// Trials measured.
    pub trials: usize,
    /// Trials without a safe command within [`GIVE_UP_NS`].
    pub lost: usize,
    /// The daemon's last `P/status`.
    pub daemon: Option<DaemonStatus>,
}

impl DeadlineStats {
    fn from(late: &mut [u64], lost: usize) -> Self {
        late.sort_unstable();
        let q = |q: f64| crate::quantile(late, q);
        Self {
            p50_ns: q(0.5),
            p90_ns: q(0.9),
            p99_ns: q(0.99),
            p999_ns: q(0.999),
            max_ns: late.last().copied().unwrap_or(0),
            trials: late.len() + lost,
            lost,
            daemon: None,
        }
    }
}

/// Waits for the first safe-state (deadline) command; its receipt time.
fn first_timeout(link: &mut IceoryxLink, busy: bool, until_ns: u64) -> Option<u64> {
    loop {
        while let Ok(Some(c)) = link.commands.receive() {
            if c.payload().status & STATUS_TIMEOUT_COMMAND != 0 {
                return Some(rorag_protocol::clock::monotonic_ns());
            }
        }
        let now = rorag_protocol::clock::monotonic_ns();
        if now >= until_ns {
            return None;
        }
        if busy {
            core::hint::spin_loop();
        } else {
            link.wait_command(Duration::from_nanos(until_ns - now));
        }
    }
}

/// Measures the real daemon's deadline in `wait` mode (`busy` or `event`).
pub(crate) fn run_deadline(
    busy: bool,
    walk: &[(f64, f64)],
    settings: &Settings,
) -> Result<DeadlineStats, String> {
    let key = if busy {
        "deadline_busy"
    } else {
        "deadline_event"
    };
    let tmp = rorag_suite::temp_dir(&format!("loop-latency-{key}"));
    let instance = rorag_suite::daemon::instance(key);
    let config = write_config(
        &tmp,
        &instance,
        if busy { "busy" } else { "event" },
        settings,
    )?;
    let mut link = IceoryxLink::open(&instance, busy)?;
    let mut daemon = start_daemon(&link, &config, &tmp)?;
    let trials = std::env::var("RORAG_BENCH_DEADLINE_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if settings.quick { QUICK_TRIALS } else { TRIALS });
    let mut late = Vec::with_capacity(trials);
    let mut lost = 0;
    let mut k = 0usize;
    let result = (|| {
        for _ in 0..trials {
            let mut tick = rorag_protocol::clock::monotonic_ns() + PERIOD_NS;
            let mut last_published = 0;
            for _ in 0..BURST {
                if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err("interrupted".to_string());
                }
                rorag_protocol::clock::sleep_until_ns(tick);
                let (thigh, knee) = walk[k % walk.len()];
                k += 1;
                last_published = rorag_protocol::clock::monotonic_ns();
                let sequence = k as u64;
                crate::Link::publish(
                    &mut link,
                    &SensorSample::new(sequence, last_published, thigh, knee, 0),
                );
                crate::Link::answer(&mut link, sequence, last_published + 50_000_000);
                tick += PERIOD_NS;
            }
            crate::Link::idle(&mut link);
            match first_timeout(&mut link, busy, last_published + GIVE_UP_NS) {
                Some(t) => late.push(t.saturating_sub(last_published + DEADLINE_NS)),
                None => lost += 1,
            }
            rorag_protocol::clock::sleep_until_ns(
                rorag_protocol::clock::monotonic_ns() + SETTLE_NS,
            );
            while let Ok(Some(_)) = link.commands.receive() {}
            crate::Link::idle(&mut link);
        }
        Ok(())
    })();
    std::thread::sleep(Duration::from_millis(250));
    let status = link.last_status();
    let alive = daemon.running();
    let clean = daemon.stop();
    result?;
    if !alive || !clean {
        return Err(format!(
            "rorag run died or did not stop cleanly; log:\n{}",
            daemon.log_text()
        ));
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let mut stats = DeadlineStats::from(&mut late, lost);
    stats.daemon = status;
    Ok(stats)
}
