//! The control loop as a value: [`ControlLoop`] owns the [`Generator`] and
//! every counter of the daemon, and answers each event with what to send.
//! It never waits, receives, sends, reads a clock or allocates: `run_daemon` does
//! the waiting and the I/O and passes the times in; `verify-recording` and
//! `replay --input run.mcap` drive the same methods over a recording, so a
//! replay equals the live run by construction.
//!
//! Events, in the order `run_daemon` handles them per wake-up:
//! - [`ControlLoop::on_params`]: a parameter request, applied between two
//!   steps (validated by the core; all or nothing) -> the [`ParamsAck`].
//! - [`ControlLoop::on_sample`]: a sensor sample -> the [`Command`]
//!   (`None` for a payload of another layout version, counted
//!   `malformed`). Sequence numbers that skip ahead are counted and flag
//!   the command [`STATUS_SEQUENCE_GAP`]. A sample the core accepts re-arms
//!   the deadline.
//! - [`ControlLoop::on_deadline`]: when [`ControlLoop::deadline_due`], the
//!   safe-state command ([`STATUS_TIMEOUT_COMMAND`], core
//!   `SAFE_STATE | SENSOR_STALE`), again every `deadline_ns` while the
//!   sensor stays silent; the first accepted sample leaves the safe state.
//!   The first timeout after valid samples counts one deadline miss.
//! - [`ControlLoop::status`]: the periodic [`DaemonStatus`].
//!
//! **A stalled loop** (preempted, `SIGSTOP`, a page fault storm) does not
//! work off its backlog as if nothing happened: `run_daemon` checks the deadline
//! *before* it takes the samples that queued up, so the first command after
//! the stall is the safe state (and the stall counts one deadline miss);
//! of the samples then waiting, those dated more than one deadline before
//! a sample that arrived after them ([`ControlLoop::is_backlog`], on the
//! sensor's own stamps, so a stamp that went backwards is not taken for
//! backlog: the core's time model handles it) are
//! dropped unanswered and counted ([`ControlLoop::on_dropped`]); the rest
//! are answered. A command never answers a sample more than one deadline
//! older than a sample received after it.
//!
//! Every sample, timeout and parameter request takes one step number;
//! recordings carry it, and replay checks it.

use rorag_core::{Generator, Status, SyncMode};
use rorag_protocol::{
    ACK_APPLIED, ACK_BAD_MODE, ACK_INVALID, ACK_MALFORMED, ACK_MESSAGE_LEN, Command, DaemonStatus,
    LAYOUT_VERSION, PARAMS_SET_GAIT, PARAMS_SET_MODE, ParamsAck, ParamsRequest,
    STATUS_SEQUENCE_GAP, STATUS_TIMEOUT_COMMAND, SensorSample,
};

use crate::latency::Histogram;

/// What the recorder reports into [`DaemonStatus`] (read from its shared
/// counters by `run_daemon`; all zero without a recorder).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecorderReport {
    /// Records the queue could not take (full).
    pub drops: u64,
    /// `RECORDER_*` state.
    pub state: u32,
    /// Bytes written.
    pub bytes: u64,
    /// Records taken but not written (after a failure).
    pub lost: u64,
    /// Recording files the retention budget deleted.
    pub deleted_files: u64,
    /// `LIVE_*` state of the live view ([`crate::live`]).
    pub live_state: u32,
}

/// The control loop's state and logic (see the module doc).
#[derive(Debug, Clone)]
pub struct ControlLoop {
    generator: Generator,
    deadline_ns: u64,
    next_deadline_ns: u64,
    /// The counters, the parameter revision and the deadline lateness, kept
    /// in the status payload itself; [`ControlLoop::status`] fills in the
    /// rest (time, stale flag, latency quantiles, last sequence, recorder).
    counters: DaemonStatus,
    loop_hist: Histogram,
    e2e_hist: Histogram,
    step: u64,
    last_sequence: Option<u64>,
    stale: bool,
    received_any: bool,
}

impl ControlLoop {
    /// A loop around `generator` whose sensor deadline is `deadline_ns`,
    /// started at `now_ns` (the first deadline is `now_ns + deadline_ns`).
    pub fn new(generator: Generator, deadline_ns: u64, now_ns: u64) -> Self {
        Self {
            generator,
            deadline_ns,
            next_deadline_ns: now_ns.saturating_add(deadline_ns),
            counters: DaemonStatus {
                layout_version: LAYOUT_VERSION,
                ..DaemonStatus::default()
            },
            loop_hist: Histogram::default(),
            e2e_hist: Histogram::default(),
            step: 0,
            last_sequence: None,
            stale: false,
            received_any: false,
        }
    }

    /// The generator (configuration, core counters).
    pub fn generator(&self) -> &Generator {
        &self.generator
    }

    /// The counters so far: the [`DaemonStatus`] counter fields (samples
    /// ... backlog_dropped, params_revision, deadline_late_max_ns); its time,
    /// stale flag, latency, last sequence and recorder fields are zero
    /// (those are [`ControlLoop::status`]'s).
    pub fn counters(&self) -> DaemonStatus {
        self.counters
    }

    /// Steps taken so far (the last step number handed out).
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Parameter revision (applied requests so far).
    pub fn params_revision(&self) -> u64 {
        self.counters.params_revision
    }

    /// Whether the sensor is stale (safe state until the next accepted sample).
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// When the sensor deadline passes, `CLOCK_MONOTONIC` ns.
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_deadline_ns
    }

    /// Skips `n` step numbers (a replay over records the recorder dropped).
    pub fn skip_steps(&mut self, n: u64) {
        self.step += n;
    }

    /// Validates and applies one parameter request (all or nothing); takes
    /// one step and returns the acknowledgement to publish.
    pub fn on_params(&mut self, request: &ParamsRequest) -> ParamsAck {
        self.step += 1;
        let (result, message) = apply_params(&mut self.generator, request);
        if result == ACK_APPLIED {
            self.counters.params_revision += 1;
            self.counters.params_applied += 1;
        } else {
            self.counters.params_refused += 1;
        }
        ParamsAck {
            layout_version: LAYOUT_VERSION,
            result,
            request_id: request.request_id,
            params_revision: self.counters.params_revision,
            step: self.step,
            message,
        }
    }

    /// One sensor sample received at `recv_ns`: the command to publish, or
    /// `None` (counted `malformed`) for a payload of another layout.
    pub fn on_sample(&mut self, s: &SensorSample, recv_ns: u64) -> Option<Command> {
        self.counters.samples += 1;
        if s.layout_version != LAYOUT_VERSION {
            self.counters.malformed += 1;
            return None;
        }
        let daemon_status = if self.note_sequence(s.sequence) {
            STATUS_SEQUENCE_GAP
        } else {
            0
        };
        self.step += 1;
        let out = self.generator.process(s.to_core());
        if out.status.has(Status::REJECTED) {
            self.counters.rejected += 1;
        } else {
            self.next_deadline_ns = recv_ns.saturating_add(self.deadline_ns);
            self.stale = false;
            self.received_any = true;
        }
        Some(Command::from_output(
            &out,
            s.sequence,
            self.step,
            self.counters.params_revision,
            daemon_status,
        ))
    }

    /// Whether `s` is stale backlog: dated more than one deadline before
    /// `later_newest_t_ns`, the newest stamp among the samples taken after
    /// it in the same wake-up (0 if none).
    pub fn is_backlog(&self, s: &SensorSample, later_newest_t_ns: u64) -> bool {
        later_newest_t_ns.saturating_sub(s.t_ns) > self.deadline_ns
    }

    /// Drops stale backlog sample `s` unanswered (counted; it takes a step,
    /// and its sequence number counts as received). Returns the step.
    pub fn on_dropped(&mut self, s: &SensorSample) -> u64 {
        self.counters.samples += 1;
        self.counters.backlog_dropped += 1;
        self.note_sequence(s.sequence);
        self.step += 1;
        self.step
    }

    /// Takes `sequence` as the last one received; the numbers it skips
    /// ahead of the previous one are counted lost. Returns whether it
    /// skipped any. A number at or behind the previous one (a restarted or
    /// wrapped sensor) is no gap.
    fn note_sequence(&mut self, sequence: u64) -> bool {
        // `checked_add` / `saturating_add`: a client may send any sequence
        // number (found by the `ipc_payloads` fuzz target: `last + 1`
        // overflowed at `u64::MAX`, the lost count after jumps near it).
        let skipped = self.last_sequence.and_then(|last| {
            let next = last.checked_add(1)?;
            (sequence > next).then(|| sequence - next)
        });
        if let Some(n) = skipped {
            self.counters.sequence_lost = self.counters.sequence_lost.saturating_add(n);
        }
        self.last_sequence = Some(sequence);
        skipped.is_some()
    }

    /// Whether the sensor deadline has passed at `now_ns`.
    pub fn deadline_due(&self, now_ns: u64) -> bool {
        now_ns >= self.next_deadline_ns
    }

    /// The sensor deadline passed (at `now_ns`): the safe-state command to
    /// publish; the next deadline is one `deadline_ns` after `now_ns`. The
    /// repeats are timed from this call, not from the due time it missed:
    /// after a late wake-up (lateness in `deadline_late_max_ns`) they do not
    /// come in a catch-up burst, and no two are closer than `deadline_ns`.
    pub fn on_deadline(&mut self, now_ns: u64) -> Command {
        self.step += 1;
        self.counters.deadline_late_max_ns = self
            .counters
            .deadline_late_max_ns
            .max(now_ns.saturating_sub(self.next_deadline_ns));
        let out = self.generator.sensor_timeout();
        if !self.stale && self.received_any {
            self.counters.deadline_misses += 1;
        }
        self.stale = true;
        self.next_deadline_ns = now_ns.saturating_add(self.deadline_ns);
        Command::from_output(
            &out,
            self.last_sequence.unwrap_or(0),
            self.step,
            self.counters.params_revision,
            STATUS_TIMEOUT_COMMAND,
        )
    }

    /// A command was handed to the publisher (`sent`: whether it went out).
    pub fn note_command(&mut self, sent: bool) {
        if sent {
            self.counters.commands += 1;
        } else {
            self.counters.command_failures += 1;
        }
    }

    /// Timing of one answered sample: received at `recv_ns`, its command
    /// sent at `sent_ns`, the sensor stamped it `t_ns` (all monotonic ns).
    pub fn note_timing(&mut self, recv_ns: u64, sent_ns: u64, t_ns: u64) {
        self.loop_hist.record(sent_ns.saturating_sub(recv_ns));
        if sent_ns > t_ns {
            self.e2e_hist.record(sent_ns - t_ns);
        }
    }

    /// The status report at `now_ns`, with the recorder's account: the
    /// counters with the time, the stale flag, the latency quantiles, the
    /// last sequence number and the recorder's fields filled in.
    pub fn status(&self, now_ns: u64, recorder: RecorderReport) -> DaemonStatus {
        DaemonStatus {
            sensor_stale: u32::from(self.stale),
            t_ns: now_ns,
            loop_p50_ns: self.loop_hist.quantile(0.5),
            loop_p99_ns: self.loop_hist.quantile(0.99),
            loop_max_ns: self.loop_hist.max(),
            e2e_p50_ns: self.e2e_hist.quantile(0.5),
            e2e_p99_ns: self.e2e_hist.quantile(0.99),
            e2e_max_ns: self.e2e_hist.max(),
            last_sequence: self.last_sequence.unwrap_or(0),
            recorder_drops: recorder.drops,
            recorder_state: recorder.state,
            recorder_bytes: recorder.bytes,
            recorder_lost: recorder.lost,
            recorder_deleted_files: recorder.deleted_files,
            live_state: recorder.live_state,
            ..self.counters
        }
    }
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

/// Validates and applies one parameter request (all or nothing): the
/// `ACK_*` result and the refusal message.
fn apply_params(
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

#[cfg(test)]
#[path = "control_tests.rs"]
mod tests;
