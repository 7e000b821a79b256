//! `rorag status`: one screen of a running daemon, read from its `P/status`
//! service (`DaemonStatus`, docs/PROTOCOL.md): its state, sample and
//! command rates, misses, rejects, the recorder and the latency quantiles.
//! It opens only services that exist (a monitor never brings up the
//! services of an instance nobody serves) and says so when no daemon
//! answers within `--timeout-s`: no status service, no status, or only one
//! older than the timeout (a hung daemon's last).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rorag_protocol::clock::monotonic_ns;
use rorag_protocol::services::{self as ipc};
use rorag_protocol::{
    DaemonStatus, LIVE_FAILED, LIVE_SERVING, RECORDER_FAILED, RECORDER_RECORDING, ServiceNames,
};

use crate::error::{CliError, stop_on_signals};

/// `rorag status`'s arguments.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// Service-name prefix of the daemon (`[ipc] instance`).
    #[arg(long, default_value = rorag_protocol::DEFAULT_INSTANCE)]
    pub instance: String,
    /// The daemon's `[ipc] root_dir` (its iceoryx2 domain; run as its owner).
    #[arg(long, default_value = rorag_protocol::DEFAULT_ROOT_DIR)]
    pub root_dir: PathBuf,
    /// Take `instance` and `root_dir` from the daemon's config file instead.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Refresh the screen every `--interval-s` until Ctrl-C.
    #[arg(long)]
    pub watch: bool,
    /// Refresh period with `--watch`, s.
    #[arg(long, default_value_t = 1.0)]
    pub interval_s: f64,
    /// No status newer than this: no daemon answers, s.
    #[arg(long, default_value_t = 2.0)]
    pub timeout_s: f64,
}

/// `rorag status`: one screen, or one per `--interval-s` with `--watch`.
pub fn status_command(args: StatusArgs) -> Result<(), CliError> {
    let (instance, root_dir) = match &args.config {
        Some(path) => {
            let cfg = rorag_daemon::daemon_config::RunConfig::load(path)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            (
                cfg.daemon.ipc.instance.clone(),
                PathBuf::from(&cfg.daemon.ipc.root_dir),
            )
        }
        None => (args.instance.clone(), args.root_dir.clone()),
    };
    rorag_protocol::validate_instance(&instance).map_err(|e| CliError::Usage(e.to_string()))?;
    for (name, v, lo, hi) in [
        ("--timeout-s", args.timeout_s, 0.01, 3600.0),
        ("--interval-s", args.interval_s, 0.05, 3600.0),
    ] {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            return Err(CliError::Usage(format!(
                "{name} {v} must be within [{lo}, {hi}]"
            )));
        }
    }
    let domain =
        rorag_protocol::Domain::new(&root_dir).map_err(|e| CliError::Usage(e.to_string()))?;
    let monitor = Monitor::open(&domain, &instance)?;
    let timeout = Duration::from_secs_f64(args.timeout_s);
    let first = monitor.newest(timeout, None)?;
    if !args.watch {
        // A second status gives the rates (one status interval later).
        let second = monitor.newest(timeout, Some(first.t_ns)).ok();
        let (now, before) = match second {
            Some(s) => (s, Some(first)),
            None => (first, None),
        };
        print!("{}", render(&instance, &domain, &now, before.as_ref()));
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_signals(&stop)?;
    let mut before = first;
    let interval = Duration::from_secs_f64(args.interval_s);
    while !stop.load(Ordering::Relaxed) {
        let next_at = Instant::now() + interval;
        while Instant::now() < next_at && !stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(20));
        }
        // Home, clear: one screen, redrawn.
        print!("\x1b[H\x1b[2J");
        match monitor.newest(timeout, Some(before.t_ns)) {
            Ok(now) => {
                print!("{}", render(&instance, &domain, &now, Some(&before)));
                before = now;
            }
            Err(e) => println!("{e}"),
        }
        use std::io::Write as _;
        let _ = std::io::stdout().flush();
    }
    Ok(())
}

/// The monitor's end of `P/status`. The subscriber comes first, so that it
/// is dropped before the service and the node.
struct Monitor {
    status: iceoryx2::port::subscriber::Subscriber<ipc::Ipc, DaemonStatus, ()>,
    _service: ipc::PubSub<DaemonStatus>,
    _node: iceoryx2::node::Node<ipc::Ipc>,
    name: String,
}

impl Monitor {
    fn open(domain: &rorag_protocol::Domain, instance: &str) -> Result<Self, CliError> {
        let failed = |e: rorag_protocol::IpcError| CliError::Failed(e.to_string());
        let (node, _) = ipc::create_node_in("rorag-status", domain).map_err(failed)?;
        let name = ServiceNames::new(instance).status;
        let Some(service) = ipc::pubsub_existing::<DaemonStatus>(
            &node,
            &name,
            ipc::DAEMON_MAX_PUBLISHERS,
            ipc::STATUS_HISTORY,
        )
        .map_err(failed)?
        else {
            return Err(CliError::Failed(format!(
                "no daemon serves instance `{instance}` in {}: service `{name}` does not exist",
                domain.root_dir().display()
            )));
        };
        let status = ipc::subscriber(&service, 4).map_err(failed)?;
        Ok(Self {
            status,
            _service: service,
            _node: node,
            name,
        })
    }

    /// The newest status published within `timeout` (and later than
    /// `after_t_ns`, if given); an error when none comes, or only one older
    /// than `timeout` (the history of a daemon whose loop hangs).
    fn newest(&self, timeout: Duration, after_t_ns: Option<u64>) -> Result<DaemonStatus, CliError> {
        let until = Instant::now() + timeout;
        let timeout_ns = timeout.as_nanos() as u64;
        let mut last: Option<DaemonStatus> = None;
        loop {
            while let Ok(Some(s)) = self.status.receive() {
                last = Some(*s.payload());
            }
            if let Some(s) = last {
                let fresh = monotonic_ns().saturating_sub(s.t_ns) <= timeout_ns;
                let newer = after_t_ns.is_none_or(|t| s.t_ns > t);
                if fresh && newer {
                    return Ok(s);
                }
            }
            if Instant::now() >= until {
                return Err(CliError::Failed(match last {
                    Some(s) => format!(
                        "no daemon answers on `{}`: its last status is {:.1} s old",
                        self.name,
                        monotonic_ns().saturating_sub(s.t_ns) as f64 / 1e9
                    ),
                    None => format!(
                        "no daemon answers on `{}` within {:.1} s",
                        self.name,
                        timeout.as_secs_f64()
                    ),
                }));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// Microseconds, one decimal.
fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

/// The screen: `now`, and the rates since `before` when given.
fn render(
    instance: &str,
    domain: &rorag_protocol::Domain,
    now: &DaemonStatus,
    before: Option<&DaemonStatus>,
) -> String {
    let rate = |f: fn(&DaemonStatus) -> u64| -> String {
        match before {
            Some(b) if now.t_ns > b.t_ns => format!(
                "{:.1}/s",
                f(now).saturating_sub(f(b)) as f64 / ((now.t_ns - b.t_ns) as f64 / 1e9)
            ),
            _ => "-".into(),
        }
    };
    let state = if now.sensor_stale != 0 {
        "SENSOR STALE: safe state (i_safe) until a valid sample"
    } else if now.samples == 0 {
        "running, no sample yet"
    } else {
        "running"
    };
    let recorder = match now.recorder_state {
        RECORDER_RECORDING => format!("recording, {:.1} MB", now.recorder_bytes as f64 / 1e6),
        RECORDER_FAILED => format!(
            "FAILED, {:.1} MB written, {} records lost",
            now.recorder_bytes as f64 / 1e6,
            now.recorder_lost
        ),
        _ => "off".into(),
    };
    let mut s = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(
        s,
        "rorag daemon `{instance}` ({})",
        domain.root_dir().display()
    );
    let _ = writeln!(s, "state       {state}");
    let _ = writeln!(
        s,
        "samples     {} ({})  rejected {} ({})  malformed {}  sequence lost {}  last sequence {}",
        now.samples,
        rate(|s| s.samples),
        now.rejected,
        rate(|s| s.rejected),
        now.malformed,
        now.sequence_lost,
        now.last_sequence
    );
    let _ = writeln!(
        s,
        "commands    {} ({})  failed {}",
        now.commands,
        rate(|s| s.commands),
        now.command_failures
    );
    let _ = writeln!(
        s,
        "deadline    misses {}  late max {} us  backlog dropped {}",
        now.deadline_misses,
        us(now.deadline_late_max_ns),
        now.backlog_dropped
    );
    let _ = writeln!(
        s,
        "parameters  revision {}  applied {}  refused {} ({})",
        now.params_revision,
        now.params_applied,
        now.params_refused,
        rate(|s| s.params_refused)
    );
    let _ = writeln!(
        s,
        "recorder    {recorder}  queue drops {}",
        now.recorder_drops
    );
    let live = match now.live_state {
        LIVE_SERVING => "serving (Foxglove WebSocket, [live] bind)",
        LIVE_FAILED => "FAILED (see the daemon's log: live_failed)",
        _ => "off",
    };
    let _ = writeln!(s, "live view   {live}");
    let _ = writeln!(
        s,
        "latency us  loop p50 {}  p99 {}  max {}",
        us(now.loop_p50_ns),
        us(now.loop_p99_ns),
        us(now.loop_max_ns)
    );
    let _ = writeln!(
        s,
        "            sensor->command p50 {}  p99 {}  max {}",
        us(now.e2e_p50_ns),
        us(now.e2e_p99_ns),
        us(now.e2e_max_ns)
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_screen_shows_state_rates_and_quantiles() {
        let domain = rorag_protocol::Domain::new(std::path::Path::new("/run/rorag")).unwrap();
        let before = DaemonStatus {
            t_ns: 1_000_000_000,
            samples: 1000,
            commands: 1000,
            ..Default::default()
        };
        let now = DaemonStatus {
            t_ns: 1_500_000_000,
            samples: 1500,
            commands: 1500,
            rejected: 3,
            deadline_misses: 2,
            sensor_stale: 1,
            loop_p99_ns: 12_300,
            e2e_p99_ns: 1_200_000,
            recorder_state: RECORDER_FAILED,
            recorder_lost: 7,
            ..Default::default()
        };
        let text = render("knee_left", &domain, &now, Some(&before));
        assert!(text.contains("`knee_left` (/run/rorag)"), "{text}");
        assert!(text.contains("SENSOR STALE"), "{text}");
        assert!(text.contains("samples     1500 (1000.0/s)"), "{text}");
        assert!(text.contains("misses 2"), "{text}");
        assert!(text.contains("p99 12.3"), "{text}");
        assert!(text.contains("p99 1200.0"), "{text}");
        assert!(
            text.contains("FAILED") && text.contains("7 records lost"),
            "{text}"
        );
        assert!(text.lines().count() <= 24, "one screen");
        let once = render("knee_left", &domain, &now, None);
        assert!(once.contains("samples     1500 (-)"), "{once}");
    }
}
