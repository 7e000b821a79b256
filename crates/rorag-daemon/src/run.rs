//! `rorag run`: the control loop.
//!
//! One thread owns the [`Generator`]. Per sample:
//! receive (iceoryx2 zero-copy) -> `Generator::process` -> publish the
//! [`Command`] -> notify `P/command/event` -> push a [`Record`] to the
//! recorder queue. No allocation, no formatting, no lock of ours, no file
//! I/O on that path (the histogram is a fixed array, the queue is a
//! pre-allocated SPSC ring).
//!
//! **Deadline**: when no *valid* sample (one the core accepts) has arrived
//! for `loop.deadline_ms`, the loop calls [`Generator::sensor_timeout`]
//! and publishes its safe-state command ([`STATUS_TIMEOUT_COMMAND`], core
//! `SAFE_STATE | SENSOR_STALE`), again every `deadline_ms` while the sensor
//! stays silent; the first accepted sample leaves the safe state. (The
//! deadline is kept by the loop, not by an iceoryx2 WaitSet deadline
//! attachment: a WaitSet deadline is reset by *any* event, also by samples
//! the core rejects, and `WaitSet::wait_and_process_once` allocates a
//! vector per wake-up in iceoryx2 0.10.)
//!
//! **Parameters** (`P/params`) are applied between two samples, validated
//! by the core (nothing changes on error), acknowledged on `P/params/ack`
//! and recorded, each as one step, so replay applies them at the same point.
//!
//! **Shutdown**: SIGTERM/SIGINT set a flag; the loop ends within one
//! `status_interval_ms` (waits are bounded by it), the recorder drains and
//! finishes its file.

use core::time::Duration;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::prelude::PortFactory;
use rorag_core::{Generator, Status, SyncMode};

use crate::daemon_config::{RunConfig, WaitMode};
use crate::ipc::{self, IpcError, Services};
use crate::latency::Histogram;
use crate::notify::Notifier;
use crate::protocol::{
    ACK_APPLIED, ACK_BAD_MODE, ACK_INVALID, ACK_MALFORMED, ACK_MESSAGE_LEN, Command, DaemonStatus,
    EVENT_ACK, EVENT_COMMAND, LAYOUT_VERSION, PARAMS_SET_GAIT, PARAMS_SET_MODE, ParamsAck,
    ParamsRequest, STATUS_SEQUENCE_GAP, STATUS_TIMEOUT_COMMAND,
};
use crate::recorder::{self, Record, RecorderSetup, RecorderSummary, RecordingInfo};

/// Why `rorag run` could not run (or stopped).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The configuration is invalid (exit code 2).
    #[error("invalid configuration: {0}")]
    Config(String),
    /// iceoryx2 could not be set up (exit code 1).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The recorder could not start (exit code 1).
    #[error("recorder: {0}")]
    Recorder(String),
}

impl RunError {
    /// Process exit code: 2 for configuration errors, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Config(_) => 2,
            _ => 1,
        }
    }
}

/// Everything `rorag run` needs.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The validated configuration.
    pub config: RunConfig,
    /// The configuration file's text (goes into the recording's metadata).
    pub file_text: String,
    /// Record to this file (overrides `[recorder] enabled/path`).
    pub record: Option<PathBuf>,
    /// Override of `ipc.instance`.
    pub instance: Option<String>,
    /// External stop request (the demo); SIGTERM/SIGINT also set it when
    /// `handle_signals`.
    pub stop: Arc<AtomicBool>,
    /// Install SIGTERM/SIGINT handlers that set `stop`.
    pub handle_signals: bool,
    /// Set once every service exists and the loop is about to start.
    pub ready: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    /// Options for `config`, signals handled, no overrides.
    pub fn new(config: RunConfig) -> Self {
        Self {
            config,
            file_text: String::new(),
            record: None,
            instance: None,
            stop: Arc::new(AtomicBool::new(false)),
            handle_signals: true,
            ready: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// The last status (counters and latency).
    pub status: DaemonStatus,
    /// Dead iceoryx2 nodes cleaned up at start-up.
    pub dead_nodes_cleaned: u64,
    /// The recorder's account.
    pub recorder: RecorderSummary,
}

struct Counters {
    samples: u64,
    rejected: u64,
    malformed: u64,
    sequence_lost: u64,
    deadline_misses: u64,
    commands: u64,
    command_failures: u64,
    params_applied: u64,
    params_refused: u64,
}

/// Writes formatted text into a fixed byte array (no allocation).
struct FixedText<'a> {
    buf: &'a mut [u8; ACK_MESSAGE_LEN],
    len: usize,
}

impl core::fmt::Write for FixedText<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for &b in s.as_bytes() {
            if self.len < ACK_MESSAGE_LEN {
                self.buf[self.len] = b;
                self.len += 1;
            }
        }
        Ok(())
    }
}

fn ack_message(text: core::fmt::Arguments<'_>) -> [u8; ACK_MESSAGE_LEN] {
    let mut buf = [0u8; ACK_MESSAGE_LEN];
    let mut w = FixedText {
        buf: &mut buf,
        len: 0,
    };
    let _ = core::fmt::write(&mut w, text);
    buf
}

/// Validates and applies one parameter request (all or nothing).
pub fn apply_params(
    generator: &mut Generator,
    request: &ParamsRequest,
) -> (u32, [u8; ACK_MESSAGE_LEN]) {
    if request.layout_version != LAYOUT_VERSION
        || request.fields & (PARAMS_SET_GAIT | PARAMS_SET_MODE) == 0
        || request.fields & !(PARAMS_SET_GAIT | PARAMS_SET_MODE) != 0
    {
        return (
            ACK_MALFORMED,
            ack_message(format_args!(
                "wrong layout version or no known field selected"
            )),
        );
    }
    let mode = if request.fields & PARAMS_SET_MODE != 0 {
        match SyncMode::from_code(request.mode) {
            Some(m) => Some(m),
            None => {
                return (
                    ACK_BAD_MODE,
                    ack_message(format_args!("unknown mode code {}", request.mode)),
                );
            }
        }
    } else {
        None
    };
    if request.fields & PARAMS_SET_GAIT != 0 {
        let gait = request.gait();
        if let Err(e) = generator.set_params(&gait) {
            return (ACK_INVALID, ack_message(format_args!("{e}")));
        }
    }
    if let Some(m) = mode {
        generator.set_mode(m);
    }
    (ACK_APPLIED, [0; ACK_MESSAGE_LEN])
}

/// Runs the daemon until `options.stop` is set (or a signal arrives).
pub fn run(options: RunOptions) -> Result<RunSummary, RunError> {
    let RunOptions {
        mut config,
        file_text,
        record,
        instance,
        stop,
        handle_signals,
        ready,
    } = options;
    if let Some(i) = instance {
        config.daemon.ipc.instance = i;
    }
    if let Some(p) = record {
        config.daemon.recorder.enabled = true;
        config.daemon.recorder.path = p.to_string_lossy().into_owned();
    }
    config.daemon.validate().map_err(RunError::Config)?;
    let mut generator =
        Generator::new(&config.core).map_err(|e| RunError::Config(e.to_string()))?;
    if handle_signals {
        for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            signal_hook::flag::register(sig, stop.clone()).map_err(|e| {
                RunError::Ipc(IpcError(format!("cannot install signal handler: {e}")))
            })?;
        }
    }
    let d = &config.daemon;
    let instance = d.ipc.instance.clone();

    // iceoryx2: node (after dead-node cleanup), services, ports.
    let (node, dead_nodes_cleaned) = ipc::create_node("rorag-daemon")?;
    if dead_nodes_cleaned > 0 {
        tracing::info!(
            count = dead_nodes_cleaned,
            "removed stale resources of dead iceoryx2 nodes"
        );
    }
    let services = Services::open(&node, &instance)?;
    if services.command.dynamic_config().number_of_publishers() > 0 {
        return Err(RunError::Ipc(IpcError(format!(
            "another daemon already publishes `{}`: one daemon per instance (choose another ipc.instance)",
            services.names.command
        ))));
    }
    let sensor = ipc::subscriber(&services.sensor, d.ipc.sensor_buffer_samples)?;
    let wake = ipc::listener(&services.wake)?;
    let command_pub = ipc::publisher(&services.command)?;
    let command_event = ipc::notifier(&services.command_event)?;
    let params = ipc::subscriber(&services.params, 64)?;
    let ack_pub = ipc::publisher(&services.params_ack)?;
    let status_pub = ipc::publisher(&services.status)?;

    // Recorder / status thread, started before the real-time set-up so it
    // inherits neither the FIFO priority nor the pinning.
    let notifier = Notifier::from_env();
    let core_toml = toml::to_string(&config.core).unwrap_or_default();
    let setup = RecorderSetup {
        config: d.recorder.clone(),
        info: RecordingInfo {
            core_toml,
            file_toml: file_text,
            instance: instance.clone(),
        },
    };
    let (mut rec, recorder_thread) =
        recorder::spawn(setup, notifier.try_clone()).map_err(RunError::Recorder)?;
    let applied = crate::realtime::apply(&d.realtime);

    tracing::info!(
        instance = %instance,
        sensor = %services.names.sensor,
        command = %services.names.command,
        deadline_ms = d.control_loop.deadline_ms,
        wait = ?d.control_loop.wait,
        mode = config.core.sync.mode.name(),
        memory_locked = applied.memory_locked,
        fifo_priority = ?applied.fifo_priority,
        "rorag daemon ready"
    );
    if let Some(usec) = notifier.watchdog_usec()
        && d.control_loop.status_interval_ms * 1e3 * 2.0 > usec as f64
    {
        tracing::warn!(
            watchdog_usec = usec,
            status_interval_ms = d.control_loop.status_interval_ms,
            "the watchdog is pinged every status interval, which is more than half of WatchdogSec: \
             systemd may restart a healthy daemon (lower loop.status_interval_ms)"
        );
    }
    notifier.ready();
    if let Some(r) = &ready {
        r.store(true, Ordering::Release);
    }
    notifier.status(&format!(
        "running on `{instance}`, waiting for samples on `{}`",
        services.names.sensor
    ));

    let deadline_ns = (d.control_loop.deadline_ms * 1e6) as u64;
    let status_ns = (d.control_loop.status_interval_ms * 1e6) as u64;
    let busy = d.control_loop.wait == WaitMode::Busy;
    let loop_state = LoopState {
        counters: Counters {
            samples: 0,
            rejected: 0,
            malformed: 0,
            sequence_lost: 0,
            deadline_misses: 0,
            commands: 0,
            command_failures: 0,
            params_applied: 0,
            params_refused: 0,
        },
        loop_hist: Histogram::default(),
        e2e_hist: Histogram::default(),
        step: 0,
        params_revision: 0,
        last_sequence: None,
        stale: false,
        received_any: false,
    };
    let mut st = loop_state;

    let start = ipc::monotonic_ns();
    let mut next_deadline = start + deadline_ns;
    let mut next_status = start + status_ns;

    // The loop.
    loop {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let now = ipc::monotonic_ns();
        if !busy {
            let until = next_deadline.min(next_status).saturating_sub(now);
            if until > 0 {
                ipc::wait(&wake, Duration::from_nanos(until));
            } else {
                ipc::drain(&wake);
            }
        }

        // Parameter changes, between two steps.
        while let Ok(Some(sample)) = params.receive() {
            let request = *sample.payload();
            drop(sample);
            st.step += 1;
            let (result, message) = apply_params(&mut generator, &request);
            if result == ACK_APPLIED {
                st.params_revision += 1;
                st.counters.params_applied += 1;
            } else {
                st.counters.params_refused += 1;
            }
            let ack = ParamsAck {
                layout_version: LAYOUT_VERSION,
                result,
                request_id: request.request_id,
                params_revision: st.params_revision,
                step: st.step,
                message,
            };
            ipc::send(&ack_pub, ack);
            ipc::notify(&command_event, EVENT_ACK);
            // A full queue drops the record and counts it (never blocks).
            rec.push(Record::Params {
                request,
                ack,
                at_ns: ipc::monotonic_ns(),
            });
        }

        // Samples.
        let mut got = false;
        while let Ok(Some(sample)) = sensor.receive() {
            let recv_ns = ipc::monotonic_ns();
            let s = *sample.payload();
            drop(sample);
            got = true;
            st.counters.samples += 1;
            if s.layout_version != LAYOUT_VERSION {
                st.counters.malformed += 1;
                continue;
            }
            let mut daemon_status = 0;
            if let Some(last) = st.last_sequence
                && s.sequence > last + 1
            {
                st.counters.sequence_lost += s.sequence - last - 1;
                daemon_status |= STATUS_SEQUENCE_GAP;
            }
            st.last_sequence = Some(s.sequence);
            st.step += 1;
            let out = generator.process(s.to_core());
            if out.status.has(Status::REJECTED) {
                st.counters.rejected += 1;
            } else {
                next_deadline = recv_ns + deadline_ns;
                st.stale = false;
                st.received_any = true;
            }
            let command =
                Command::from_output(&out, s.sequence, st.step, st.params_revision, daemon_status);
            if ipc::send(&command_pub, command) {
                st.counters.commands += 1;
            } else {
                st.counters.command_failures += 1;
            }
            ipc::notify(&command_event, EVENT_COMMAND);
            let sent_ns = ipc::monotonic_ns();
            st.loop_hist.record(sent_ns.saturating_sub(recv_ns));
            if sent_ns > s.t_ns {
                st.e2e_hist.record(sent_ns - s.t_ns);
            }
            rec.push(Record::Step {
                sample: s,
                command,
                recv_ns,
                sent_ns,
            });
        }

        let now = ipc::monotonic_ns();
        if now >= next_deadline {
            st.step += 1;
            let out = generator.sensor_timeout();
            let command = Command::from_output(
                &out,
                st.last_sequence.unwrap_or(0),
                st.step,
                st.params_revision,
                STATUS_TIMEOUT_COMMAND,
            );
            if ipc::send(&command_pub, command) {
                st.counters.commands += 1;
            } else {
                st.counters.command_failures += 1;
            }
            ipc::notify(&command_event, EVENT_COMMAND);
            if !st.stale && st.received_any {
                st.counters.deadline_misses += 1;
            }
            st.stale = true;
            rec.push(Record::Timeout {
                command,
                at_ns: now,
            });
            next_deadline = now + deadline_ns;
        }
        if now >= next_status {
            let status = st.status(now, rec.drops());
            ipc::send(&status_pub, status);
            rec.push(Record::Status(status));
            notifier.watchdog();
            next_status = now + status_ns;
        }
        if busy && !got {
            core::hint::spin_loop();
        }
    }

    // Shutdown: one last status, then the recorder drains and finishes.
    notifier.stopping();
    let status = st.status(ipc::monotonic_ns(), rec.drops());
    ipc::send(&status_pub, status);
    rec.push(Record::Status(status));
    let recorder = recorder_thread.finish();
    tracing::info!(
        samples = status.samples,
        rejected = status.rejected,
        deadline_misses = status.deadline_misses,
        recorder_drops = status.recorder_drops,
        loop_p50_us = status.loop_p50_ns as f64 / 1e3,
        loop_p99_us = status.loop_p99_ns as f64 / 1e3,
        loop_max_us = status.loop_max_ns as f64 / 1e3,
        files = ?recorder.files,
        "rorag daemon stopped"
    );
    drop(node);
    Ok(RunSummary {
        status,
        dead_nodes_cleaned,
        recorder,
    })
}

struct LoopState {
    counters: Counters,
    loop_hist: Histogram,
    e2e_hist: Histogram,
    step: u64,
    params_revision: u64,
    last_sequence: Option<u64>,
    stale: bool,
    received_any: bool,
}

impl LoopState {
    fn status(&self, now: u64, recorder_drops: u64) -> DaemonStatus {
        let c = &self.counters;
        DaemonStatus {
            layout_version: LAYOUT_VERSION,
            sensor_stale: u32::from(self.stale),
            t_ns: now,
            samples: c.samples,
            rejected: c.rejected,
            malformed: c.malformed,
            sequence_lost: c.sequence_lost,
            deadline_misses: c.deadline_misses,
            commands: c.commands,
            command_failures: c.command_failures,
            recorder_drops,
            params_applied: c.params_applied,
            params_refused: c.params_refused,
            params_revision: self.params_revision,
            loop_p50_ns: self.loop_hist.quantile(0.5),
            loop_p99_ns: self.loop_hist.quantile(0.99),
            loop_max_ns: self.loop_hist.max(),
            e2e_p50_ns: self.e2e_hist.quantile(0.5),
            e2e_p99_ns: self.e2e_hist.quantile(0.99),
            e2e_max_ns: self.e2e_hist.max(),
            last_sequence: self.last_sequence.unwrap_or(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{ACK_MALFORMED, ParamsRequest};

    fn generator() -> Generator {
        let text = "[gait]\nthigh_amplitude_deg = 40.0\nthigh_offset_deg = 10.0\nknee_stance_flexion_deg = 10.5\nknee_stance_extension_deg = 2.5\nknee_swing_flexion_deg = 36.0\ncycle_time_s = 1.1\nstance_time_s = 0.62\n";
        Generator::new(&RunConfig::from_toml(text).unwrap().core).unwrap()
    }

    #[test]
    fn params_are_all_or_nothing() {
        let mut g = generator();
        let before = g.config().clone();
        let mut gait = before.gait;
        gait.stance_time_s = 5.0; // > T: invalid
        let (r, msg) = apply_params(
            &mut g,
            &ParamsRequest::new(1, Some(&gait), Some(SyncMode::OpenLoop)),
        );
        assert_eq!(r, ACK_INVALID);
        assert!(
            String::from_utf8_lossy(&msg).contains("stance_time_s"),
            "{}",
            String::from_utf8_lossy(&msg)
        );
        assert_eq!(*g.config(), before, "a refused request must change nothing");

        gait.stance_time_s = 0.6;
        let (r, _) = apply_params(
            &mut g,
            &ParamsRequest::new(2, Some(&gait), Some(SyncMode::OpenLoop)),
        );
        assert_eq!(r, ACK_APPLIED);
        assert_eq!(g.config().gait.stance_time_s, 0.6);
        assert_eq!(g.config().sync.mode, SyncMode::OpenLoop);

        let mut bad_mode = ParamsRequest::new(3, None, Some(SyncMode::Paper));
        bad_mode.mode = 200;
        assert_eq!(apply_params(&mut g, &bad_mode).0, ACK_BAD_MODE);
        assert_eq!(
            apply_params(&mut g, &ParamsRequest::new(4, None, None)).0,
            ACK_MALFORMED
        );
    }

    #[test]
    fn long_messages_are_truncated_not_overflowed() {
        let m = ack_message(format_args!("{}", "x".repeat(500)));
        assert!(m.iter().all(|&b| b == b'x'));
    }
}
