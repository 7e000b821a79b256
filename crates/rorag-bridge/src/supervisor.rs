//! What the bridge does with each command and with silence: the
//! plausibility checks and the command timeout, as a value with no I/O and
//! no clock (time is passed in, ns of `CLOCK_MONOTONIC`), so that every rule
//! is tested without processes or sleeps.
//!
//! **Safe state.** `i_safe_a` holds the knee (stance-stable damping); 0 A
//! releases it, and a released knee under load is a fall. So the bridge
//! sets `i_safe_a`, never 0 A, whenever it cannot follow the daemon: at its
//! start before the first valid command, when no valid command has come for
//! `command_timeout_ms` (again every `command_timeout_ms` while none comes,
//! which also retries a driver that failed), after a failed write, and when
//! it stops.
//!
//! **Plausibility.** A command is refused (counted by reason, not applied,
//! and the timeout keeps running from the last valid one) when
//! - its `layout_version` is not [`LAYOUT_VERSION`];
//! - its `damper_current_a` is not finite or outside `[0, i_max_a]`;
//! - its `step` is not above the last valid command's from the same
//!   publisher. `step` is the daemon's own counter (+1 per sample answered,
//!   timeout or parameter change), so it increases strictly over a daemon's
//!   life; the command's `sequence` is the *sample's* number, which a
//!   timeout command repeats and a restarted sensor starts again, so it
//!   cannot tell a replayed command. A new publisher (a restarted daemon,
//!   whose steps start again at 1) starts a new sequence.

use rorag_protocol::{Command, LAYOUT_VERSION};

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// `step` not above the last valid command's of the same publisher.
    Sequence,
    /// A foreign `layout_version`.
    Layout,
    /// The current is non-finite or outside `[0, i_max_a]`.
    Current,
}

/// Where the bridge is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Started; no valid command yet: `i_safe_a`.
    Starting,
    /// Following the daemon's commands.
    Following,
    /// No valid command for the timeout: `i_safe_a` until one comes.
    TimedOut,
}

/// The rules: the timeout and the current limits (validated once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supervisor {
    timeout_ns: u64,
    i_safe_a: f64,
    i_max_a: f64,
}

/// Why [`Supervisor::new`] refused its settings (the configuration names
/// the keys; these are the same rules, checked again where they matter).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SupervisorError {
    /// A zero timeout would leave the safe state at once.
    #[error("the command timeout must be above 0 ns")]
    Timeout,
    /// `i_max_a` must be finite and above 0.
    #[error("i_max_a {0} must be finite and above 0")]
    MaxCurrent(f64),
    /// `i_safe_a` must be within `(0, i_max_a]`: 0 A releases the knee.
    #[error("i_safe_a {i_safe_a} must be within (0, {i_max_a}] (0 A releases the knee)")]
    SafeCurrent {
        /// The safe current.
        i_safe_a: f64,
        /// The largest current.
        i_max_a: f64,
    },
}

/// The bridge's state under a [`Supervisor`]: the mode, the timeout and the
/// last valid command's origin and step. Counters live here too: the status
/// reports them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorState {
    /// The mode.
    pub mode: Mode,
    /// When the last valid command was taken (or the start), ns.
    pub last_valid_ns: u64,
    /// When the safe current is (re)asserted next unless a valid command
    /// comes, ns.
    pub next_deadline_ns: u64,
    /// The publisher (iceoryx2's unique id) and step of the last valid
    /// command.
    pub last: Option<(u128, u64)>,
    /// Whether any valid command came yet.
    pub any_valid: bool,
    /// Refusals by reason: sequence, layout, current.
    pub refused_sequence: u64,
    /// Refused for the layout.
    pub refused_layout: u64,
    /// Refused for the current.
    pub refused_current: u64,
    /// Transitions into [`Mode::TimedOut`].
    pub timeouts: u64,
}

impl Supervisor {
    /// The rules for a timeout of `timeout_ns`, safe current `i_safe_a` and
    /// largest current `i_max_a`.
    pub fn new(timeout_ns: u64, i_safe_a: f64, i_max_a: f64) -> Result<Self, SupervisorError> {
        check_settings(timeout_ns, i_safe_a, i_max_a)?;
        Ok(Self {
            timeout_ns,
            i_safe_a,
            i_max_a,
        })
    }

    /// The safe current, A.
    pub fn i_safe_a(&self) -> f64 {
        self.i_safe_a
    }

    /// The timeout, ns.
    pub fn timeout_ns(&self) -> u64 {
        self.timeout_ns
    }

    /// The state at the bridge's start at `now_ns`: [`Mode::Starting`]
    /// (the caller sets `i_safe_a`), the first re-assertion one timeout on.
    pub fn start(&self, now_ns: u64) -> SupervisorState {
        SupervisorState {
            mode: Mode::Starting,
            last_valid_ns: now_ns,
            next_deadline_ns: now_ns.saturating_add(self.timeout_ns),
            last: None,
            any_valid: false,
            refused_sequence: 0,
            refused_layout: 0,
            refused_current: 0,
            timeouts: 0,
        }
    }

    /// Checks `command` from publisher `origin` (module docs); a valid one
    /// is noted as the last (its step the one to beat) and returns its
    /// current, a refused one is counted. Does not touch the timeout: that
    /// is [`Self::on_valid`], once per wake-up for the newest valid command.
    pub fn check(
        &self,
        state: &mut SupervisorState,
        command: &Command,
        origin: u128,
    ) -> Result<f64, Refusal> {
        let refusal = if command.layout_version != LAYOUT_VERSION {
            Some(Refusal::Layout)
        } else if !(command.damper_current_a >= 0.0 && command.damper_current_a <= self.i_max_a) {
            // Written so that NaN is refused too.
            Some(Refusal::Current)
        } else if matches!(state.last, Some((o, step)) if o == origin && command.step <= step) {
            Some(Refusal::Sequence)
        } else {
            None
        };
        match refusal {
            Some(r) => {
                *match r {
                    Refusal::Sequence => &mut state.refused_sequence,
                    Refusal::Layout => &mut state.refused_layout,
                    Refusal::Current => &mut state.refused_current,
                } += 1;
                Err(r)
            }
            None => {
                state.last = Some((origin, command.step));
                Ok(command.damper_current_a)
            }
        }
    }

    /// A valid command was taken at `now_ns`: follow it, the timeout
    /// re-armed from now.
    pub fn on_valid(&self, state: &mut SupervisorState, now_ns: u64) {
        state.mode = Mode::Following;
        state.any_valid = true;
        state.last_valid_ns = now_ns;
        state.next_deadline_ns = now_ns.saturating_add(self.timeout_ns);
    }

    /// Whether the safe current is due at `now_ns` (no valid command for
    /// the timeout, or the next re-assertion of a safe state).
    pub fn deadline_due(&self, state: &SupervisorState, now_ns: u64) -> bool {
        now_ns >= state.next_deadline_ns
    }

    /// The deadline passed at `now_ns`: returns `i_safe_a` for the driver.
    /// From [`Mode::Following`] this is a timeout (counted); in a safe mode
    /// it re-asserts the safe current. The next re-assertion is one timeout
    /// on.
    pub fn on_deadline(&self, state: &mut SupervisorState, now_ns: u64) -> f64 {
        if state.mode == Mode::Following {
            state.mode = Mode::TimedOut;
            state.timeouts += 1;
        }
        state.next_deadline_ns = now_ns.saturating_add(self.timeout_ns);
        self.i_safe_a
    }
}

/// The rules of [`Supervisor::new`].
fn check_settings(timeout_ns: u64, i_safe_a: f64, i_max_a: f64) -> Result<(), SupervisorError> {
    if timeout_ns == 0 {
        return Err(SupervisorError::Timeout);
    }
    if !(i_max_a.is_finite() && i_max_a > 0.0) {
        return Err(SupervisorError::MaxCurrent(i_max_a));
    }
    if !(i_safe_a > 0.0 && i_safe_a <= i_max_a) {
        return Err(SupervisorError::SafeCurrent { i_safe_a, i_max_a });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn sup() -> Supervisor {
        Supervisor::new(30 * MS, 1.0, 2.0).unwrap()
    }

    fn command(step: u64, current_a: f64) -> Command {
        Command {
            layout_version: LAYOUT_VERSION,
            step,
            sequence: step,
            damper_current_a: current_a,
            ..Command::default()
        }
    }

    /// Takes `c` at `now` as the adapter does: check, then re-arm if valid.
    fn take(
        s: &Supervisor,
        st: &mut SupervisorState,
        c: &Command,
        now: u64,
    ) -> Result<f64, Refusal> {
        let r = s.check(st, c, 7);
        if r.is_ok() {
            s.on_valid(st, now);
        }
        r
    }

    #[test]
    fn settings_that_could_release_the_knee_are_refused() {
        assert_eq!(Supervisor::new(0, 1.0, 2.0), Err(SupervisorError::Timeout));
        assert!(matches!(
            Supervisor::new(MS, 0.0, 2.0),
            Err(SupervisorError::SafeCurrent { .. })
        ));
        assert!(matches!(
            Supervisor::new(MS, 2.5, 2.0),
            Err(SupervisorError::SafeCurrent { .. })
        ));
        assert!(matches!(
            Supervisor::new(MS, f64::NAN, 2.0),
            Err(SupervisorError::SafeCurrent { .. })
        ));
        for bad in [f64::NAN, f64::INFINITY, 0.0, -1.0] {
            assert!(
                matches!(
                    Supervisor::new(MS, 1.0, bad),
                    Err(SupervisorError::MaxCurrent(_))
                ),
                "i_max_a {bad}"
            );
        }
        assert!(Supervisor::new(MS, 2.0, 2.0).is_ok());
    }

    #[test]
    fn the_adapter_reads_the_safe_current_and_timeout_it_was_given() {
        // What the bridge writes at start, timeout, error and stop, and the
        // log's timeout: the configured values, not defaults.
        let s = Supervisor::new(37 * MS, 1.25, 2.0).unwrap();
        assert_eq!(s.i_safe_a(), 1.25);
        assert_eq!(s.timeout_ns(), 37 * MS);
        let mut st = s.start(0);
        assert_eq!(s.on_deadline(&mut st, 37 * MS), s.i_safe_a());
    }

    #[test]
    fn from_the_start_the_safe_current_is_reasserted_every_timeout_until_a_command() {
        let s = sup();
        let mut st = s.start(1_000 * MS);
        assert_eq!(st.mode, Mode::Starting);
        assert!(!s.deadline_due(&st, 1_029 * MS));
        assert!(s.deadline_due(&st, 1_030 * MS));
        assert_eq!(s.on_deadline(&mut st, 1_030 * MS), 1.0);
        assert_eq!(
            st.mode,
            Mode::Starting,
            "silence before any command is no timeout"
        );
        assert_eq!(st.timeouts, 0);
        assert!(!s.deadline_due(&st, 1_059 * MS));
        assert!(s.deadline_due(&st, 1_060 * MS));
    }

    #[test]
    fn the_timeout_runs_from_the_last_valid_command() {
        let s = sup();
        let mut st = s.start(0);
        assert_eq!(take(&s, &mut st, &command(1, 1.7), 10 * MS), Ok(1.7));
        assert_eq!(st.mode, Mode::Following);
        // A refused command 20 ms later does not re-arm it.
        assert_eq!(
            take(&s, &mut st, &command(2, f64::NAN), 30 * MS),
            Err(Refusal::Current)
        );
        assert!(!s.deadline_due(&st, 39 * MS));
        assert!(
            s.deadline_due(&st, 40 * MS),
            "30 ms after the last *valid* command"
        );
        assert_eq!(s.on_deadline(&mut st, 40 * MS), 1.0);
        assert_eq!((st.mode, st.timeouts), (Mode::TimedOut, 1));
        // Still silent: re-asserted, not counted again.
        assert!(!s.deadline_due(&st, 69 * MS));
        assert_eq!(s.on_deadline(&mut st, 70 * MS), 1.0);
        assert_eq!((st.mode, st.timeouts), (Mode::TimedOut, 1));
        // A valid command leaves the safe state at once.
        assert_eq!(take(&s, &mut st, &command(3, 0.2), 75 * MS), Ok(0.2));
        assert_eq!(st.mode, Mode::Following);
        assert!(!s.deadline_due(&st, 104 * MS));
        assert!(s.deadline_due(&st, 105 * MS));
        s.on_deadline(&mut st, 105 * MS);
        assert_eq!(st.timeouts, 2);
    }

    #[test]
    fn commands_every_period_never_time_out() {
        let s = sup();
        let mut st = s.start(0);
        for k in 1..=1000u64 {
            let now = k * 5 * MS; // 200 Hz, the slowest supported sensor
            assert!(!s.deadline_due(&st, now), "at {now} ns");
            assert_eq!(take(&s, &mut st, &command(k, 0.5), now), Ok(0.5));
        }
        assert_eq!(st.timeouts, 0);
    }

    #[test]
    fn a_step_that_goes_back_or_repeats_is_refused_per_publisher() {
        let s = sup();
        let mut st = s.start(0);
        assert_eq!(take(&s, &mut st, &command(10, 1.0), MS), Ok(1.0));
        assert_eq!(
            take(&s, &mut st, &command(10, 1.5), 2 * MS),
            Err(Refusal::Sequence)
        );
        assert_eq!(
            take(&s, &mut st, &command(9, 1.5), 3 * MS),
            Err(Refusal::Sequence)
        );
        assert_eq!(
            take(&s, &mut st, &command(12, 1.5), 4 * MS),
            Ok(1.5),
            "gaps are fine"
        );
        assert_eq!(st.refused_sequence, 2);
        // A restarted daemon (a new publisher) starts again at step 1.
        assert_eq!(s.check(&mut st, &command(1, 0.5), 8), Ok(0.5));
        assert_eq!(
            s.check(&mut st, &command(1, 0.5), 8),
            Err(Refusal::Sequence)
        );
        // A refused command does not become the one to beat.
        assert_eq!(
            s.check(&mut st, &command(50, 9.0), 8),
            Err(Refusal::Current)
        );
        assert_eq!(s.check(&mut st, &command(2, 0.5), 8), Ok(0.5));
    }

    #[test]
    fn foreign_layouts_and_currents_out_of_range_are_refused() {
        let s = sup();
        let mut st = s.start(0);
        let mut old = command(1, 1.0);
        old.layout_version = LAYOUT_VERSION - 1;
        assert_eq!(take(&s, &mut st, &old, MS), Err(Refusal::Layout));
        for bad in [-0.001, 2.001, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(
                take(&s, &mut st, &command(2, bad), MS),
                Err(Refusal::Current),
                "{bad}"
            );
        }
        assert_eq!((st.refused_layout, st.refused_current), (1, 5));
        assert_eq!(st.mode, Mode::Starting, "nothing valid yet");
        assert_eq!(
            take(&s, &mut st, &command(2, 0.0), MS),
            Ok(0.0),
            "0 A is a valid command"
        );
        assert_eq!(
            take(&s, &mut st, &command(3, 2.0), MS),
            Ok(2.0),
            "so is i_max_a"
        );
    }
}
