//! `rorag bridge damper`: the adapter around the [`Supervisor`] value and a
//! [`Driver`]. It waits, receives, writes and reports; what to write is
//! decided by the supervisor.
//!
//! Start: the driver is set to `i_safe_a` first, before any iceoryx2
//! resource exists, so the knee is held whatever happens next. Then the
//! loop, per wake-up:
//!
//! 1. wait on `P/command/event` with `ppoll(2)` until the next deadline or
//!    status tick (an absolute `CLOCK_MONOTONIC` time; no busy loop);
//! 2. the deadline first: no valid command for `command_timeout_ms` ->
//!    `i_safe_a` (and again every `command_timeout_ms` while none comes);
//! 3. every command that arrived is checked in order (refusals counted),
//!    and the newest valid one is written to the driver; a failed write is
//!    followed at once by an attempt at `i_safe_a`;
//! 4. the status, every `status_interval_ms` and on every change of state.
//!
//! SIGTERM/SIGINT set the stop flag (the caller installs the handlers; a
//! signal also ends the `ppoll`); the bridge sets `i_safe_a`, publishes its
//! last status ([`BRIDGE_STOPPED`]) and returns. The channel stays
//! enabled at `i_safe_a`.
//!
//! Per command: no allocation of ours, no lock, no formatting; log lines
//! (refusals, timeouts, driver errors) are rate-limited to one per kind per
//! [`LOG_INTERVAL_NS`], with the number left out.

use std::sync::atomic::{AtomicBool, Ordering};

use rorag_protocol::clock::monotonic_ns;
use rorag_protocol::latency::Histogram;
use rorag_protocol::services::{self as ipc, Ipc, IpcError};
use rorag_protocol::{
    BRIDGE_FOLLOWING, BRIDGE_STARTING, BRIDGE_STOPPED, BRIDGE_TIMED_OUT, Command,
    DamperBridgeServices, DamperBridgeStatus, LAYOUT_VERSION, STATUS_TIMEOUT_COMMAND,
};

use crate::config::BridgeConfig;
use crate::driver::{Driver, DriverError};
use crate::supervisor::{Mode, Refusal, Supervisor, SupervisorError, SupervisorState};

/// Commands the bridge's subscriber buffers. Only the newest is written,
/// so a bridge that was held up skips what queued meanwhile; beyond this
/// the oldest are overwritten.
pub const COMMAND_BUFFER: usize = 16;

/// At most one log line per kind (refusal, timeout, driver error) this
/// often, ns.
pub const LOG_INTERVAL_NS: u64 = 1_000_000_000;

/// Why the bridge could not run.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The settings are refused (exit code 2).
    #[error("invalid configuration: {0}")]
    Config(#[from] SupervisorError),
    /// iceoryx2 could not be set up (exit code 1); the driver was left at
    /// `i_safe_a` (if it could be written).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The iceoryx2 domain's directory is refused (exit code 1): not ours,
    /// open to others, or planted resources; the driver was left at
    /// `i_safe_a`.
    #[error(transparent)]
    Domain(#[from] rorag_protocol::DomainError),
}

/// One log line per [`LOG_INTERVAL_NS`], counting the rest.
#[derive(Debug, Default)]
pub(crate) struct RateLimit {
    last_ns: Option<u64>,
    suppressed: u64,
}

impl RateLimit {
    /// `Some(left out since the last line)` when a line may be written now.
    pub(crate) fn allow(&mut self, now_ns: u64) -> Option<u64> {
        if self
            .last_ns
            .is_some_and(|t| now_ns.saturating_sub(t) < LOG_INTERVAL_NS)
        {
            self.suppressed += 1;
            return None;
        }
        self.last_ns = Some(now_ns);
        Some(core::mem::take(&mut self.suppressed))
    }
}

/// The loop's account: the status it publishes, the latency histograms and
/// the log's rate limits.
struct Account {
    status: DamperBridgeStatus,
    apply: Histogram,
    e2e: Histogram,
    log_refusal: RateLimit,
    log_driver: RateLimit,
    log_state: RateLimit,
}

impl Account {
    fn new() -> Self {
        Self {
            status: DamperBridgeStatus {
                layout_version: LAYOUT_VERSION,
                state: BRIDGE_STARTING,
                current_a: f64::NAN,
                ..DamperBridgeStatus::default()
            },
            apply: Histogram::default(),
            e2e: Histogram::default(),
            log_refusal: RateLimit::default(),
            log_driver: RateLimit::default(),
            log_state: RateLimit::default(),
        }
    }

    /// The status at `now_ns`, in state `mode`, with the supervisor's
    /// counters.
    fn snapshot(&mut self, st: &SupervisorState, now_ns: u64) -> DamperBridgeStatus {
        let s = &mut self.status;
        s.t_ns = now_ns;
        s.state = match st.mode {
            Mode::Starting => BRIDGE_STARTING,
            Mode::Following => BRIDGE_FOLLOWING,
            Mode::TimedOut => BRIDGE_TIMED_OUT,
        };
        s.refused_sequence = st.refused_sequence;
        s.refused_layout = st.refused_layout;
        s.refused_current = st.refused_current;
        s.timeouts = st.timeouts;
        s.apply_p50_ns = self.apply.quantile(0.5);
        s.apply_p99_ns = self.apply.quantile(0.99);
        s.apply_max_ns = self.apply.max();
        s.e2e_p50_ns = self.e2e.quantile(0.5);
        s.e2e_p99_ns = self.e2e.quantile(0.99);
        s.e2e_max_ns = self.e2e.max();
        *s
    }

    /// Writes `current_a` to the driver; `Ok(written_ns)` or the error
    /// (counted, logged at most once per interval).
    fn write(&mut self, driver: &mut dyn Driver, current_a: f64) -> Result<u64, DriverError> {
        let result = driver.set_current(current_a);
        let now = monotonic_ns();
        let s = &mut self.status;
        match result {
            Ok(output) => {
                if s.driver_ok == 0 && s.driver_errors > 0 {
                    tracing::info!(current_a, output, "driver writes again");
                }
                s.driver_ok = 1;
                s.current_a = current_a;
                s.output = output;
                Ok(now)
            }
            Err(e) => {
                s.driver_ok = 0;
                s.driver_errors += 1;
                s.driver_last_errno = e.errno;
                if let Some(left_out) = self.log_driver.allow(now) {
                    tracing::error!(
                        error = %e,
                        driver = %driver.describe(),
                        current_a,
                        errors = s.driver_errors,
                        left_out,
                        "driver write failed; retried at the next command, and every \
                         command_timeout_ms meanwhile"
                    );
                }
                Err(e)
            }
        }
    }

    /// Sets `i_safe_a` on the bridge's own decision; `Some(written_ns)`
    /// when the driver took it. A transition into a safe state (not a
    /// re-assertion) is stamped in `safe_since_ns`.
    fn safe(&mut self, driver: &mut dyn Driver, sup: &Supervisor, transition: bool) -> Option<u64> {
        let at = self.write(driver, sup.i_safe_a()).ok()?;
        if transition || self.status.safe_since_ns == 0 {
            self.status.safe_since_ns = at;
        }
        Some(at)
    }
}

/// What a run did: the last status.
#[derive(Debug, Clone, Copy)]
pub struct BridgeSummary {
    /// The last status published ([`BRIDGE_STOPPED`]).
    pub status: DamperBridgeStatus,
}

/// Runs the damper bridge on `driver` until `stop` is set.
pub fn run_damper_bridge(
    config: &BridgeConfig,
    driver: &mut dyn Driver,
    stop: &AtomicBool,
) -> Result<BridgeSummary, BridgeError> {
    let timeout_ns = (config.command_timeout_ms * 1e6).round() as u64;
    let status_ns = (config.status_interval_ms * 1e6).round() as u64;
    let sup = Supervisor::new(timeout_ns, config.i_safe_a, config.i_max_a)?;
    let mut acct = Account::new();
    // The knee held before anything else.
    let mut st = sup.start(monotonic_ns());
    acct.safe(driver, &sup, true);

    let domain = rorag_protocol::Domain::new(&config.root_dir)?;
    let (node, cleaned) = ipc::create_node_in("rorag-bridge-damper", &domain)?;
    if cleaned > 0 {
        tracing::info!(
            count = cleaned,
            "removed stale resources of dead iceoryx2 nodes"
        );
    }
    let services = DamperBridgeServices::open(&node, &config.instance)?;
    let commands = ipc::subscriber(&services.command, COMMAND_BUFFER)?;
    let wake = ipc::listener(&services.command_event)?;
    let status = ipc::publisher(&services.status)?;
    tracing::info!(
        instance = %config.instance,
        command = %services.names.command,
        status = %services.names.damper_bridge_status,
        driver = %driver.describe(),
        i_safe_a = config.i_safe_a,
        i_max_a = config.i_max_a,
        command_timeout_ms = config.command_timeout_ms,
        driver_ok = acct.status.driver_ok == 1,
        "damper bridge ready: holding i_safe_a until the daemon's first command"
    );
    let now = monotonic_ns();
    ipc::send(&status, acct.snapshot(&st, now));
    let mut next_status = now + status_ns;

    while !stop.load(Ordering::Relaxed) {
        ipc::wait_until(&wake, st.next_deadline_ns.min(next_status));
        let before = acct.status.state;
        let driver_before = acct.status.driver_ok;
        answer_deadline(&sup, &mut st, &mut acct, driver);
        answer_commands(&sup, &mut st, &mut acct, driver, &commands);
        let now = monotonic_ns();
        let changed =
            acct.snapshot(&st, now).state != before || acct.status.driver_ok != driver_before;
        if changed {
            log_state(&mut acct, &st, &sup, now);
        }
        if changed || now >= next_status {
            ipc::send(&status, acct.status);
            next_status = now + status_ns;
        }
    }

    acct.safe(driver, &sup, true);
    let mut last = acct.snapshot(&st, monotonic_ns());
    last.state = BRIDGE_STOPPED;
    ipc::send(&status, last);
    tracing::info!(
        commands = last.commands,
        applied = last.applied,
        refused_sequence = last.refused_sequence,
        refused_layout = last.refused_layout,
        refused_current = last.refused_current,
        timeouts = last.timeouts,
        driver_errors = last.driver_errors,
        driver_ok = last.driver_ok == 1,
        current_a = last.current_a,
        apply_p99_us = last.apply_p99_ns as f64 / 1e3,
        "damper bridge stopped at i_safe_a"
    );
    drop(status);
    drop(wake);
    drop(commands);
    drop(services);
    drop(node);
    Ok(BridgeSummary { status: last })
}

/// The deadline, right after the wake-up: a bridge that wakes for (or late
/// for) the timeout sets `i_safe_a` before it looks at anything else.
#[inline]
fn answer_deadline(
    sup: &Supervisor,
    st: &mut SupervisorState,
    acct: &mut Account,
    driver: &mut dyn Driver,
) {
    let now = monotonic_ns();
    if sup.deadline_due(st, now) {
        let timed_out = st.mode == Mode::Following;
        sup.on_deadline(st, now);
        // A timeout is a transition; a safe state re-asserted is not.
        if let Some(at) = acct.safe(driver, sup, timed_out)
            && timed_out
        {
            acct.status.timeout_after_ns = at.saturating_sub(st.last_valid_ns);
        }
    }
}

/// Every command that arrived, in order: checked (refusals counted and
/// logged, rate-limited); the newest valid one is written.
#[inline]
fn answer_commands(
    sup: &Supervisor,
    st: &mut SupervisorState,
    acct: &mut Account,
    driver: &mut dyn Driver,
    commands: &iceoryx2::port::subscriber::Subscriber<Ipc, Command, ()>,
) {
    // (current, step, sample stamp when it answers a sample, taken at)
    let mut newest: Option<(f64, u64, Option<u64>, u64)> = None;
    while let Ok(Some(sample)) = commands.receive() {
        let taken_ns = monotonic_ns();
        let command = *sample.payload();
        let origin = sample.origin().value();
        drop(sample);
        acct.status.commands += 1;
        match sup.check(st, &command, origin) {
            Ok(current_a) => {
                if newest.is_some() {
                    acct.status.superseded += 1;
                }
                // A deadline command repeats the last sample's stamp: no
                // sample-to-coil time to measure.
                let answers_sample = command.status & STATUS_TIMEOUT_COMMAND == 0;
                let stamp = answers_sample.then_some(command.t_ns);
                newest = Some((current_a, command.step, stamp, taken_ns));
            }
            Err(reason) => {
                if let Some(left_out) = acct.log_refusal.allow(taken_ns) {
                    tracing::warn!(
                        reason = match reason {
                            Refusal::Sequence => "step not above the last valid one",
                            Refusal::Layout => "foreign layout version",
                            Refusal::Current => "current not finite or outside [0, i_max_a]",
                        },
                        step = command.step,
                        layout_version = command.layout_version,
                        damper_current_a = command.damper_current_a,
                        left_out,
                        "command refused (not applied; the timeout runs on)"
                    );
                }
            }
        }
    }
    let Some((current_a, step, t_ns, taken_ns)) = newest else {
        return;
    };
    sup.on_valid(st, taken_ns);
    acct.status.last_step = step;
    acct.status.last_command_ns = taken_ns;
    match acct.write(driver, current_a) {
        Ok(written_ns) => {
            acct.status.applied += 1;
            acct.apply.record(written_ns.saturating_sub(taken_ns));
            if let Some(t_ns) = t_ns
                && t_ns <= written_ns
            {
                acct.e2e.record(written_ns - t_ns);
            }
        }
        // Any error: the safe current (the next command tries again).
        Err(_) => {
            acct.safe(driver, sup, true);
        }
    }
}

/// The log line of a change of state (rate-limited).
fn log_state(acct: &mut Account, st: &SupervisorState, sup: &Supervisor, now_ns: u64) {
    let Some(left_out) = acct.log_state.allow(now_ns) else {
        return;
    };
    let s = &acct.status;
    match st.mode {
        Mode::Following => tracing::info!(
            current_a = s.current_a,
            step = s.last_step,
            driver_ok = s.driver_ok == 1,
            left_out,
            "following the daemon's commands"
        ),
        Mode::TimedOut => tracing::warn!(
            timeout_ms = sup.timeout_ns() as f64 / 1e6,
            after_ms = s.timeout_after_ns as f64 / 1e6,
            i_safe_a = sup.i_safe_a(),
            driver_ok = s.driver_ok == 1,
            timeouts = st.timeouts,
            left_out,
            "no valid command: holding i_safe_a"
        ),
        Mode::Starting => tracing::info!(
            driver_ok = s.driver_ok == 1,
            left_out,
            "waiting for the daemon's first command, holding i_safe_a"
        ),
    }
}
