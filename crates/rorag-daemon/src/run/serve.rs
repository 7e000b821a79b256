//! The loop of `rorag run` (see [`super`]): per wake-up the deadline, the
//! parameter changes, the samples, the periodic status. Everything here runs
//! per sample or per wake-up, so nothing here allocates, formats or takes a
//! lock; the helpers are `#[inline]` so the loop compiles as one piece.

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier as EventNotifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use rorag_core::Generator;
use rorag_protocol::clock::monotonic_ns;
use rorag_protocol::services::{self as ipc, Ipc};
use rorag_protocol::{
    Command, DaemonStatus, EVENT_ACK, EVENT_COMMAND, ParamsAck, ParamsRequest, SensorSample,
};

use crate::control::ControlLoop;
use crate::daemon_config::{RunTables, WaitMode};
use crate::notify::Notifier;
use crate::recorder::{Record, RecorderHandle};

/// Shortest time between two parameter requests the loop takes, ns (at
/// most one per wake-up, and 1 kHz at most).
///
/// A parameter change is a clinician's or a tuning tool's act, a few per
/// second at most, and each costs the loop a validation, an ack, a
/// notification and a record: unbounded, a flood of requests (10^6/s from
/// one spinning client) would keep the loop answering requests instead of
/// samples. At most one per millisecond (the 1 kHz sensor rate: never more
/// than one request's work per sample) a flood costs the loop at most that
/// much; requests beyond it wait in the subscriber's buffer (64, see
/// `claim_instance`), whose oldest are overwritten when it is full, so a
/// flood loses requests (they get no ack), never samples.
pub(crate) const PARAMS_MIN_INTERVAL_NS: u64 = 1_000_000;

/// The ports the loop receives on and sends to.
pub(super) struct Ports {
    pub(super) sensor: Subscriber<Ipc, SensorSample, ()>,
    pub(super) wake: Listener<Ipc>,
    pub(super) command: Publisher<Ipc, Command, ()>,
    pub(super) command_event: EventNotifier<Ipc>,
    pub(super) params: Subscriber<Ipc, ParamsRequest, ()>,
    pub(super) ack: Publisher<Ipc, ParamsAck, ()>,
    pub(super) status: Publisher<Ipc, DaemonStatus, ()>,
}

/// A sample as taken from the subscriber: its arrival time, and the newest
/// sensor stamp among the samples that arrived after it in the same
/// wake-up (what tells backlog from a fresh sample).
#[derive(Clone, Copy)]
struct Received {
    sample: SensorSample,
    recv_ns: u64,
    later_newest_t_ns: u64,
}

/// The loop: waits for a sample, the deadline or the next status, answers
/// each, until `stop` is set; returns the loop value for the shutdown.
/// Everything it needs is allocated before the first wait.
pub(super) fn serve(
    generator: Generator,
    d: &RunTables,
    ports: &Ports,
    rec: &mut RecorderHandle,
    notifier: &Notifier,
    stop: &AtomicBool,
) -> ControlLoop {
    let deadline_ns = (d.control_loop.deadline_ms * 1e6) as u64;
    let status_ns = (d.control_loop.status_interval_ms * 1e6) as u64;
    let busy = d.control_loop.wait == WaitMode::Busy;
    let start = monotonic_ns();
    let mut lp = ControlLoop::new(generator, deadline_ns, start);
    let mut next_status = start + status_ns;
    let mut next_params_ns = start;
    // One wake-up's samples; allocated here, never in the loop.
    let mut batch: Vec<Received> = Vec::with_capacity(d.ipc.sensor_buffer_samples.max(1));
    loop {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if !busy {
            let mut wake_at = lp.next_deadline_ns().min(next_status);
            // A request held back by the rate bound is taken when it is due.
            if ports.params.has_samples().unwrap_or(false) {
                wake_at = wake_at.min(next_params_ns);
            }
            ipc::wait_until(&ports.wake, wake_at);
        }
        answer_deadline(&mut lp, ports, rec);
        // Samples before parameter requests: a request waits at most one
        // wake-up, a sample never waits for requests.
        let got = take_samples(&mut batch, &ports.sensor);
        answer_samples(&mut lp, ports, rec, &batch);
        let now = monotonic_ns();
        if now >= next_params_ns && apply_params(&mut lp, ports, rec) {
            next_params_ns = now + PARAMS_MIN_INTERVAL_NS;
        }
        if now >= next_status {
            publish_status(&mut lp, ports, rec, notifier, now);
            next_status = now + status_ns;
        }
        if busy && !got {
            core::hint::spin_loop();
        }
    }
    lp
}

/// The deadline first, right after the wake-up: a loop that wakes on (or
/// late for) the deadline sends the safe state before any other work, and
/// one that was stalled answers with it before it looks at what queued up
/// meanwhile.
#[inline]
fn answer_deadline(lp: &mut ControlLoop, ports: &Ports, rec: &mut RecorderHandle) {
    let now = monotonic_ns();
    if lp.deadline_due(now) {
        let command = lp.on_deadline(now);
        lp.note_command(ipc::send(&ports.command, command));
        ipc::notify(&ports.command_event, EVENT_COMMAND);
        rec.push(Record::Timeout {
            command,
            at_ns: now,
        });
    }
}

/// One parameter change, between two steps ([`PARAMS_MIN_INTERVAL_NS`]):
/// applied (or refused), acknowledged and recorded as one step; `true`
/// when there was one.
#[inline]
fn apply_params(lp: &mut ControlLoop, ports: &Ports, rec: &mut RecorderHandle) -> bool {
    if let Ok(Some(sample)) = ports.params.receive() {
        let request = *sample.payload();
        drop(sample);
        let ack = lp.on_params(&request);
        ipc::send(&ports.ack, ack);
        ipc::notify(&ports.command_event, EVENT_ACK);
        // A full queue drops the record and counts it (never blocks).
        rec.push(Record::Params {
            request,
            ack,
            at_ns: monotonic_ns(),
        });
        true
    } else {
        false
    }
}

/// Takes the samples that are there (at most the subscriber's buffer, into
/// `batch`, allocated before the loop) and marks each with the newest stamp
/// that arrived after it; `true` when there was any.
#[inline]
fn take_samples(batch: &mut Vec<Received>, sensor: &Subscriber<Ipc, SensorSample, ()>) -> bool {
    batch.clear();
    while batch.len() < batch.capacity()
        && let Ok(Some(sample)) = sensor.receive()
    {
        batch.push(Received {
            sample: *sample.payload(),
            recv_ns: monotonic_ns(),
            later_newest_t_ns: 0,
        });
    }
    let got = !batch.is_empty();
    // For each sample, the newest stamp among those that arrived after it.
    let mut later_newest = 0;
    for entry in batch.iter_mut().rev() {
        entry.later_newest_t_ns = later_newest;
        if entry.sample.layout_version == rorag_protocol::LAYOUT_VERSION {
            later_newest = later_newest.max(entry.sample.t_ns);
        }
    }
    got
}

/// Answers one wake-up's samples in arrival order: the stale backlog is
/// dropped (and recorded), every other sample gets its command.
#[inline]
fn answer_samples(
    lp: &mut ControlLoop,
    ports: &Ports,
    rec: &mut RecorderHandle,
    batch: &[Received],
) {
    for &Received {
        sample: s,
        recv_ns,
        later_newest_t_ns,
    } in batch
    {
        if lp.is_backlog(&s, later_newest_t_ns) {
            let step = lp.on_dropped(&s);
            rec.push(Record::Dropped {
                sample: s,
                step,
                recv_ns,
            });
            continue;
        }
        let Some(command) = lp.on_sample(&s, recv_ns) else {
            continue;
        };
        lp.note_command(ipc::send(&ports.command, command));
        ipc::notify(&ports.command_event, EVENT_COMMAND);
        let sent_ns = monotonic_ns();
        lp.note_timing(recv_ns, sent_ns, s.t_ns);
        rec.push(Record::Step {
            sample: s,
            command,
            recv_ns,
            sent_ns,
        });
    }
}

/// The periodic status: published, recorded, and the systemd watchdog
/// pinged (a loop that stops publishing gets restarted).
#[inline]
fn publish_status(
    lp: &mut ControlLoop,
    ports: &Ports,
    rec: &mut RecorderHandle,
    notifier: &Notifier,
    now: u64,
) {
    let status = lp.status(now, rec.report());
    ipc::send(&ports.status, status);
    rec.push(Record::Status(status));
    notifier.watchdog();
}
