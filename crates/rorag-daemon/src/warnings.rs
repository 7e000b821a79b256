//! Rate-limited warnings of the recorder thread: what a sensor, a
//! parameter client or a flaky link can repeat without bound (refused
//! parameter requests, rejected samples, sequence gaps, sensor-stale
//! transitions) is logged the first time, then at most once per
//! [`WARNING_INTERVAL`] with the number of repeats since the last line
//! ("N more since"); a stream that went quiet gets its last count at the
//! next status period ([`Warnings::flush`]). The counters themselves are
//! exact in `P/status` and the recording; the log is for people.
//!
//! Why: one line per refused request makes a flood of 10^5 requests/s
//! tens of MB/s of log; the recorder thread formatting and writing it (and
//! journald reading it) takes the CPU the control loop runs on, and fills
//! its queue. Nothing here runs on the control thread: the loop only
//! pushes fixed-size records ([`crate::recorder::Record`]) into a lock-free
//! queue, and every log line comes from the recorder thread, so a slow or
//! blocked log (a full pipe to journald) can delay the recording, never a
//! command.

use rorag_protocol::{
    ACK_APPLIED, Command, ParamsAck, ParamsRequest, STATUS_SEQUENCE_GAP, SensorSample,
};

/// At most one line per kind of warning per this period, ns (1 s: a
/// person reads the log; the exact counts are in `P/status`).
pub const WARNING_INTERVAL_NS: u64 = 1_000_000_000;

/// [`WARNING_INTERVAL_NS`] as a duration.
pub const WARNING_INTERVAL: std::time::Duration =
    std::time::Duration::from_nanos(WARNING_INTERVAL_NS);

/// One kind of warning: the first occurrence passes, then at most one per
/// interval, carrying how many were held back since the last that passed.
#[derive(Debug, Clone, Default)]
pub struct Limiter {
    last_ns: Option<u64>,
    held: u64,
}

impl Limiter {
    /// An occurrence at `now_ns` (monotonic): `Some(held)` when it is to be
    /// logged (`held` repeats were not logged since the last line), `None`
    /// when it is held back (and counted).
    pub fn hit(&mut self, now_ns: u64) -> Option<u64> {
        match self.last_ns {
            Some(last) if now_ns.saturating_sub(last) < WARNING_INTERVAL_NS => {
                self.held += 1;
                None
            }
            _ => {
                self.last_ns = Some(now_ns);
                Some(core::mem::take(&mut self.held))
            }
        }
    }

    /// The repeats held back, once an interval has passed since the last
    /// line (`None` if none or too soon): the closing count of a stream
    /// that went quiet.
    pub fn flush(&mut self, now_ns: u64) -> Option<u64> {
        let due = self
            .last_ns
            .is_none_or(|last| now_ns.saturating_sub(last) >= WARNING_INTERVAL_NS);
        if self.held > 0 && due {
            self.last_ns = Some(now_ns);
            Some(core::mem::take(&mut self.held))
        } else {
            None
        }
    }
}

/// The recorder thread's warnings, one [`Limiter`] per kind.
#[derive(Debug, Clone, Default)]
pub struct Warnings {
    refused: Limiter,
    rejected: Limiter,
    gaps: Limiter,
    stale: Limiter,
    live: Limiter,
    /// The live view's drop count at its last line.
    live_logged: u64,
}

impl Warnings {
    /// The live view's hand-off drops so far (`total`, `LiveHealth::drops`):
    /// a line when the count rose, at most one per interval, with the
    /// records dropped since the last line and the total (records the
    /// server thread did not take in time; what the Foxglove SDK drops for
    /// a slow client after it took them is not counted, `crate::live`).
    /// Returns what it logged: `(dropped since the last line, total)`.
    pub fn live_drops(&mut self, total: u64, now_ns: u64) -> Option<(u64, u64)> {
        if total <= self.live_logged || self.live.hit(now_ns).is_none() {
            return None;
        }
        let dropped = total - self.live_logged;
        tracing::warn!(
            dropped,
            total,
            "live view: records dropped since the last report (its server was slow to take them)"
        );
        self.live_logged = total;
        Some((dropped, total))
    }

    /// A parameter request was answered with `ack`.
    pub fn params(&mut self, request: &ParamsRequest, ack: &ParamsAck, now_ns: u64) {
        if ack.result == ACK_APPLIED {
            tracing::info!(
                request_id = request.request_id,
                revision = ack.params_revision,
                step = ack.step,
                "parameters applied"
            );
        } else if let Some(held) = self.refused.hit(now_ns) {
            tracing::warn!(
                request_id = request.request_id,
                result = ack.result,
                reason = ack.message_str(),
                more_since_last = held,
                "parameters refused ({held} more since the last report)"
            );
        }
    }

    /// A sample was answered with `command`: rejected samples and gaps in
    /// the sequence numbers.
    pub fn step(&mut self, sample: &SensorSample, command: &Command, now_ns: u64) {
        if command.status & rorag_core::Status::REJECTED != 0
            && let Some(held) = self.rejected.hit(now_ns)
        {
            tracing::warn!(
                sequence = sample.sequence,
                status = command.status,
                more_since_last = held,
                "sensor sample rejected ({held} more since the last report)"
            );
        }
        if command.status & STATUS_SEQUENCE_GAP != 0
            && let Some(held) = self.gaps.hit(now_ns)
        {
            tracing::warn!(
                sequence = sample.sequence,
                more_since_last = held,
                "sequence numbers missing before this sample ({held} more gaps since the last report)"
            );
        }
    }

    /// The sensor went stale (safe state) after `last_sequence`.
    pub fn stale(&mut self, last_sequence: u64, now_ns: u64) {
        if let Some(held) = self.stale.hit(now_ns) {
            tracing::warn!(
                last_sequence,
                more_since_last = held,
                "sensor stale: safe state ({held} more times since the last report)"
            );
        }
    }

    /// The closing counts of the kinds that went quiet (called once per
    /// status period).
    pub fn flush(&mut self, now_ns: u64) {
        for (limiter, what) in [
            (&mut self.refused, "parameter requests refused"),
            (&mut self.rejected, "sensor samples rejected"),
            (&mut self.gaps, "sequence gaps"),
            (&mut self.stale, "sensor-stale safe states"),
        ] {
            if let Some(held) = limiter.flush(now_ns) {
                tracing::warn!(
                    more_since_last = held,
                    "{held} more {what} since the last report"
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = WARNING_INTERVAL_NS;

    #[test]
    fn the_first_passes_then_one_per_interval_with_the_count_held_back() {
        let mut l = Limiter::default();
        assert_eq!(l.hit(5), Some(0), "the first is logged");
        let mut passed = Vec::new();
        // 10^5 occurrences over 3.5 intervals, evenly.
        for k in 1..=100_000u64 {
            if let Some(held) = l.hit(5 + k * 35 * (S / 1_000_000)) {
                passed.push(held);
            }
        }
        assert_eq!(passed.len(), 3, "one line per interval: {passed:?}");
        let logged = 1 + passed.len() as u64;
        let held: u64 = passed.iter().sum::<u64>() + l.held;
        assert_eq!(
            logged + held,
            100_001,
            "every occurrence is logged or counted"
        );
    }

    #[test]
    fn a_quiet_stream_gets_its_count_at_the_next_flush_and_then_nothing() {
        let mut l = Limiter::default();
        assert_eq!(l.flush(0), None, "nothing to say");
        assert_eq!(l.hit(0), Some(0));
        assert_eq!(l.hit(1), None);
        assert_eq!(l.hit(2), None);
        assert_eq!(l.flush(S / 2), None, "too soon");
        assert_eq!(l.flush(S), Some(2));
        assert_eq!(l.flush(3 * S), None, "said once");
        assert_eq!(l.hit(3 * S + 1), Some(0), "a new burst starts with a line");
    }

    #[test]
    fn live_drops_are_said_when_they_rise_at_most_once_an_interval() {
        let mut w = Warnings::default();
        assert_eq!(w.live_drops(0, 0), None, "nothing dropped, nothing said");
        assert_eq!(w.live_drops(3, 1), Some((3, 3)), "the first rise at once");
        assert_eq!(w.live_drops(3, 2 * S), None, "no rise, no line");
        assert_eq!(w.live_drops(5, 2 * S + 1), Some((2, 5)));
        assert_eq!(w.live_drops(9, 2 * S + 2), None, "within the interval");
        assert_eq!(
            w.live_drops(9, 3 * S + 2),
            Some((4, 9)),
            "the held drops with the next line"
        );
    }
}
