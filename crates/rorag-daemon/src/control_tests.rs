//! Unit tests of the control loop value: deadline -> safe state -> recovery,
//! reject bursts, parameter requests, sequence gaps, malformed payloads. No
//! IPC, no threads, no clock: time is an argument.

use super::*;
use crate::testing::{core_config, gait};

const MS: u64 = 1_000_000;
const DEADLINE_NS: u64 = 20 * MS;

/// A loop whose standing current (1.5 A) differs from its safe current
/// (1 A), so a test of the safe state sees the current change, not only a
/// flag.
fn control_loop() -> ControlLoop {
    let mut cfg = core_config();
    cfg.damper.i_stand_a = Some(1.5);
    assert_ne!(cfg.damper.stand_current_a(), cfg.damper.i_safe_a);
    ControlLoop::new(Generator::new(&cfg).unwrap(), DEADLINE_NS, 0)
}

/// A walking-like sample `k` ms after 1 s, with the knee measured.
fn sample(k: u64) -> SensorSample {
    let t = k as f64 * 1e-3;
    let phase = 2.0 * core::f64::consts::PI * t / 1.1;
    SensorSample::new(
        k,
        1_000 * MS + k * MS,
        10.0 + 20.0 * phase.cos(),
        30.0 - 30.0 * phase.cos(),
        0,
    )
}

fn current_of(c: &Command) -> f64 {
    c.damper_current_a
}

#[test]
fn deadline_gives_the_safe_state_and_the_next_accepted_sample_leaves_it() {
    let mut lp = control_loop();
    let i_safe = lp.generator().config().damper.i_safe_a;
    let mut last_recv = 0;
    for k in 0..200 {
        let s = sample(k);
        last_recv = s.t_ns;
        let c = lp.on_sample(&s, s.t_ns).unwrap();
        assert_eq!(c.status & STATUS_TIMEOUT_COMMAND, 0);
        assert_eq!(c.step, k + 1);
    }
    // Not due 1 ns before the deadline, due at it.
    assert!(!lp.deadline_due(last_recv + DEADLINE_NS - 1));
    assert!(lp.deadline_due(last_recv + DEADLINE_NS));
    let t0 = last_recv + DEADLINE_NS;
    let c = lp.on_deadline(t0);
    assert_ne!(c.status & STATUS_TIMEOUT_COMMAND, 0);
    assert!(Status(c.status).has(Status::SAFE_STATE | Status::SENSOR_STALE));
    assert_eq!(current_of(&c), i_safe);
    assert_eq!(c.sequence, 199, "a timeout names the last sample received");
    assert!(lp.is_stale());
    assert_eq!(lp.counters().deadline_misses, 1);
    // Re-armed one deadline later; a second timeout is not a second miss.
    assert!(!lp.deadline_due(t0 + DEADLINE_NS - 1));
    let c2 = lp.on_deadline(t0 + DEADLINE_NS);
    assert_eq!(current_of(&c2), i_safe);
    assert_eq!(lp.counters().deadline_misses, 1);
    assert_eq!(
        lp.status(
            t0,
            RecorderReport {
                drops: 0,
                ..Default::default()
            }
        )
        .sensor_stale,
        1
    );
    // The next accepted sample leaves the safe state and re-arms.
    let s = sample(200);
    let c = lp.on_sample(&s, t0 + 2 * DEADLINE_NS).unwrap();
    assert!(!Status(c.status).has(Status::SAFE_STATE));
    assert!(!lp.is_stale());
    assert_eq!(lp.next_deadline_ns(), t0 + 3 * DEADLINE_NS);
    assert_eq!(
        lp.status(
            t0,
            RecorderReport {
                drops: 0,
                ..Default::default()
            }
        )
        .sensor_stale,
        0
    );
}

/// A late wake-up: the safe command goes out late, its lateness is
/// reported, and the next repeat is one deadline after the late send, not
/// at the missed schedule (no burst of catch-up repeats).
#[test]
fn a_late_timeout_is_reported_and_repeats_are_timed_from_it() {
    let mut lp = control_loop();
    let s = sample(0);
    lp.on_sample(&s, s.t_ns).unwrap();
    let due = lp.next_deadline_ns();
    let late = 7 * DEADLINE_NS;
    lp.on_deadline(due + late);
    assert_eq!(
        lp.status(due + late, RecorderReport::default())
            .deadline_late_max_ns,
        late
    );
    assert!(!lp.deadline_due(due + late + DEADLINE_NS - 1));
    assert!(lp.deadline_due(due + late + DEADLINE_NS));
}

#[test]
fn timeouts_before_any_sample_are_not_deadline_misses() {
    let mut lp = control_loop();
    assert!(lp.deadline_due(DEADLINE_NS));
    let c = lp.on_deadline(DEADLINE_NS);
    assert!(Status(c.status).has(Status::SAFE_STATE));
    assert_eq!(
        current_of(&c),
        lp.generator().config().damper.i_safe_a,
        "the safe current, not only the flag"
    );
    assert_eq!(lp.counters().deadline_misses, 0);
}

#[test]
fn rejected_samples_do_not_rearm_the_deadline_and_a_burst_is_safe_state() {
    let mut lp = control_loop();
    let burst = lp.generator().config().filter.reject_burst_limit as u64;
    let i_safe = lp.generator().config().damper.i_safe_a;
    for k in 0..10 {
        let s = sample(k);
        lp.on_sample(&s, s.t_ns).unwrap();
    }
    let armed = lp.next_deadline_ns();
    for k in 10..10 + burst {
        let mut s = sample(k);
        s.thigh_deg = f64::NAN;
        let c = lp.on_sample(&s, s.t_ns).unwrap();
        assert!(Status(c.status).has(Status::REJECTED));
        let in_burst = k - 10 + 1 >= burst;
        assert_eq!(Status(c.status).has(Status::SAFE_STATE), in_burst, "k={k}");
        if in_burst {
            assert_eq!(current_of(&c), i_safe);
        }
    }
    assert_eq!(
        lp.next_deadline_ns(),
        armed,
        "rejected samples keep the deadline"
    );
    assert_eq!(lp.counters().rejected, burst);
}

#[test]
fn params_are_all_or_nothing_and_acknowledged_with_the_step() {
    let mut lp = control_loop();
    let before = lp.generator().config().clone();
    let mut g = gait();
    g.stance_time_s = 5.0; // > T: invalid
    let ack = lp.on_params(&ParamsRequest::new(1, Some(&g), Some(SyncMode::OpenLoop)));
    assert_eq!(ack.result, ACK_INVALID);
    assert!(
        ack.message_str().contains("stance_time_s"),
        "{}",
        ack.message_str()
    );
    assert_eq!(
        *lp.generator().config(),
        before,
        "a refused request changes nothing"
    );
    assert_eq!((ack.step, ack.params_revision), (1, 0));

    g.stance_time_s = 0.6;
    let ack = lp.on_params(&ParamsRequest::new(2, Some(&g), Some(SyncMode::OpenLoop)));
    assert_eq!(ack.result, ACK_APPLIED);
    assert_eq!((ack.step, ack.params_revision, ack.request_id), (2, 1, 2));
    assert_eq!(lp.generator().config().gait.stance_time_s, 0.6);
    assert_eq!(lp.generator().config().sync.mode, SyncMode::OpenLoop);
    let s = sample(0);
    let c = lp.on_sample(&s, s.t_ns).unwrap();
    assert_eq!((c.params_revision, c.step), (1, 3));
    assert_eq!(c.mode, SyncMode::OpenLoop.code());

    let mut bad_mode = ParamsRequest::new(3, None, Some(SyncMode::Paper));
    bad_mode.mode = 200;
    assert_eq!(lp.on_params(&bad_mode).result, ACK_BAD_MODE);
    assert_eq!(
        lp.on_params(&ParamsRequest::new(4, None, None)).result,
        ACK_MALFORMED
    );
    let c = lp.counters();
    assert_eq!((c.params_applied, c.params_refused), (1, 3));
}

#[test]
fn skipped_sequence_numbers_are_counted_and_flagged() {
    let mut lp = control_loop();
    let s = sample(0);
    let c = lp.on_sample(&s, s.t_ns).unwrap();
    assert_eq!(c.status & STATUS_SEQUENCE_GAP, 0);
    let s = sample(5);
    let c = lp.on_sample(&s, s.t_ns).unwrap();
    assert_ne!(c.status & STATUS_SEQUENCE_GAP, 0);
    assert_eq!(lp.counters().sequence_lost, 4);
    let s = sample(6);
    let c = lp.on_sample(&s, s.t_ns).unwrap();
    assert_eq!(c.status & STATUS_SEQUENCE_GAP, 0);
    assert_eq!(
        lp.status(
            0,
            RecorderReport {
                drops: 0,
                ..Default::default()
            }
        )
        .last_sequence,
        6
    );
}

#[test]
fn a_foreign_layout_is_dropped_and_counted_without_a_step() {
    let mut lp = control_loop();
    let mut s = sample(0);
    s.layout_version = LAYOUT_VERSION + 1;
    assert!(lp.on_sample(&s, s.t_ns).is_none());
    assert_eq!(lp.step(), 0);
    let c = lp.counters();
    assert_eq!((c.samples, c.malformed), (1, 1));
}

#[test]
fn commands_and_timing_are_counted() {
    let mut lp = control_loop();
    lp.note_command(true);
    lp.note_command(false);
    lp.note_timing(100, 150, 90);
    let st = lp.status(
        1,
        RecorderReport {
            drops: 7,
            ..Default::default()
        },
    );
    assert_eq!(
        (st.commands, st.command_failures, st.recorder_drops),
        (1, 1, 7)
    );
    assert!(st.loop_max_ns >= 50);
}

#[test]
fn long_messages_are_truncated_not_overflowed() {
    let m = ack_message(format_args!("{}", "x".repeat(500)));
    assert!(m.iter().all(|&b| b == b'x'));
}

#[test]
fn after_a_stall_the_safe_state_comes_first_and_stale_backlog_is_dropped() {
    // A stalled loop must not work off its backlog as if nothing happened:
    // after SIGSTOP for 2 s it would answer up to 256 queued samples, 2 s
    // old, and report no deadline miss.
    let mut lp = control_loop();
    for k in 0..100 {
        let s = sample(k);
        lp.on_sample(&s, s.t_ns).unwrap();
    }
    let stalled_until = sample(99).t_ns + 2_000 * MS;
    // `run_daemon` checks the deadline before it takes the queued samples.
    assert!(lp.deadline_due(stalled_until));
    let c = lp.on_deadline(stalled_until);
    assert!(Status(c.status).has(Status::SAFE_STATE));
    assert_eq!(
        current_of(&c),
        lp.generator().config().damper.i_safe_a,
        "the safe current, not only the flag"
    );
    assert_eq!(lp.counters().deadline_misses, 1);
    // 256 samples queued, the newest taken just now.
    let backlog: Vec<SensorSample> = (2100 - 256..2100).map(sample).collect();
    let newest = backlog.iter().map(|s| s.t_ns).max().unwrap();
    let mut answered = Vec::new();
    for (i, s) in backlog.iter().enumerate() {
        let later_newest = backlog[i + 1..].iter().map(|s| s.t_ns).max().unwrap_or(0);
        if lp.is_backlog(s, later_newest) {
            lp.on_dropped(s);
        } else {
            answered.push(lp.on_sample(s, stalled_until).unwrap());
        }
    }
    assert_eq!(
        answered.len(),
        21,
        "one deadline (20 ms at 1 kHz) and the newest"
    );
    assert!(answered.iter().all(|c| newest - c.t_ns <= DEADLINE_NS));
    assert_eq!(lp.counters().backlog_dropped, 256 - 21);
    assert!(
        answered.iter().all(|c| c.status & STATUS_SEQUENCE_GAP == 0),
        "dropped samples were received: no sequence gap"
    );
    assert_eq!(
        lp.counters().sequence_lost,
        1844 - 99 - 1,
        "only the ones the buffer lost"
    );
}

#[test]
fn a_stamp_that_went_backwards_is_not_backlog() {
    let lp = control_loop();
    let s = sample(10);
    let mut back = sample(11);
    back.t_ns = s.t_ns - 1_000 * MS;
    // `back` arrived last: nothing after it is newer, so the core decides.
    assert!(!lp.is_backlog(&back, 0));
    assert!(lp.is_backlog(&back, s.t_ns + 1_000 * MS) || back.t_ns + DEADLINE_NS >= s.t_ns);
    assert!(
        !lp.is_backlog(&s, s.t_ns + DEADLINE_NS),
        "exactly one deadline is still answered"
    );
    assert!(lp.is_backlog(&s, s.t_ns + DEADLINE_NS + 1));
}

/// The step and revision counters as a replay reads them: every event takes
/// the next step, a replay over records the recorder dropped skips theirs,
/// and the revision counts applied requests only.
#[test]
fn steps_and_the_revision_follow_the_events_and_a_replay_skips_steps() {
    let mut lp = control_loop();
    let s = sample(0);
    let c = lp.on_sample(&s, s.t_ns).unwrap();
    assert_eq!((c.step, lp.step()), (1, 1));
    lp.skip_steps(3);
    assert_eq!(lp.step(), 4);
    let s = sample(1);
    assert_eq!(lp.on_sample(&s, s.t_ns).unwrap().step, 5);
    assert_eq!(lp.params_revision(), 0);
    let ack = lp.on_params(&ParamsRequest::new(1, Some(&gait()), None));
    assert_eq!(ack.result, ACK_APPLIED);
    assert_eq!((lp.params_revision(), lp.step()), (1, 6));
    let mut bad = gait();
    bad.stance_time_s = 5.0;
    let ack = lp.on_params(&ParamsRequest::new(2, Some(&bad), None));
    assert_eq!(ack.result, ACK_INVALID);
    assert_eq!((lp.params_revision(), lp.step()), (1, 7));
    let ack = lp.on_params(&ParamsRequest::new(3, Some(&gait()), None));
    assert_eq!((lp.params_revision(), ack.params_revision), (2, 2));
}

#[test]
fn a_dropped_sample_and_a_timeout_each_take_a_step_and_are_counted() {
    let mut lp = control_loop();
    let s = sample(0);
    lp.on_sample(&s, s.t_ns).unwrap();
    assert_eq!(lp.on_dropped(&sample(1)), 2);
    assert_eq!(lp.step(), 2);
    let c = lp.counters();
    assert_eq!((c.samples, c.backlog_dropped), (2, 1));
    let due = lp.next_deadline_ns();
    assert_eq!(lp.on_deadline(due).step, 3);
    assert_eq!(lp.step(), 3);
}

/// A request sets what it selects: a gait-only request leaves the mode
/// (whatever its mode field holds), a mode-only one leaves the gait.
#[test]
fn a_request_sets_only_the_fields_it_selects() {
    let mut lp = control_loop();
    let mode = lp.generator().config().sync.mode;
    let other = if mode == SyncMode::OpenLoop {
        SyncMode::PhaseLock
    } else {
        SyncMode::OpenLoop
    };
    let mut g = gait();
    g.stance_time_s = 0.6;
    for (id, field) in [(1, 200), (2, other.code())] {
        let mut req = ParamsRequest::new(id, Some(&g), None);
        req.mode = field;
        assert_eq!(lp.on_params(&req).result, ACK_APPLIED, "mode field {field}");
        assert_eq!(lp.generator().config().gait.stance_time_s, 0.6);
        assert_eq!(
            lp.generator().config().sync.mode,
            mode,
            "mode field {field}"
        );
    }
    let ack = lp.on_params(&ParamsRequest::new(3, None, Some(other)));
    assert_eq!(ack.result, ACK_APPLIED);
    assert_eq!(lp.generator().config().sync.mode, other);
    assert_eq!(lp.generator().config().gait.stance_time_s, 0.6, "gait kept");
}

/// The end-to-end latency counts only commands sent after the sensor's
/// stamp (a stamp at or after the send is another clock's); the status
/// reports every latency, its time and the recorder's account.
#[test]
fn the_status_reports_the_latencies_the_time_and_the_recorder() {
    let mut lp = control_loop();
    lp.note_timing(1_000, 1_000, 1_000);
    lp.note_timing(2_000, 2_500, 3_000);
    lp.note_timing(10 * MS, 10 * MS + 40_000, 6 * MS);
    let report = RecorderReport {
        drops: 1,
        state: 2,
        bytes: 3,
        lost: 4,
        deleted_files: 5,
        live_state: 2,
    };
    let st = lp.status(77, report);
    assert_eq!(st.t_ns, 77);
    assert_eq!(
        (
            st.recorder_drops,
            st.recorder_state,
            st.recorder_bytes,
            st.recorder_lost,
            st.recorder_deleted_files,
            st.live_state
        ),
        (1, 2, 3, 4, 5, 2)
    );
    let e2e = 4 * MS + 40_000;
    assert_eq!(
        (st.e2e_p50_ns, st.e2e_p99_ns, st.e2e_max_ns),
        (e2e, e2e, e2e),
        "one end-to-end value"
    );
    // Loop times 0, 500 ns and 40 us.
    assert_eq!((st.loop_p99_ns, st.loop_max_ns), (40_000, 40_000));
    assert!(
        st.loop_p50_ns >= 500 && st.loop_p50_ns < 40_000,
        "{}",
        st.loop_p50_ns
    );
}
