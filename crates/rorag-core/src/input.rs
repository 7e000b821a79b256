//! The input check of MODEL.md §5 and the time model: which samples may
//! reach the model, and how the model's time follows the sensor's stamps.
//!
//! A sample is accepted when its thigh angle is finite and within
//! `filter.angle_limit_deg` and its timestamp is strictly after the last
//! accepted one (integer nanoseconds). A knee angle that is non-finite or out
//! of range does not reject the sample: the tracking law is skipped and the
//! damper holds `i_safe_a` (flag [`crate::Status::KNEE_MISSING`]).
//!
//! [`crate::Generator::check`] applies exactly this check, and
//! [`crate::Generator::process`] calls it: the bindings and tools that want
//! to explain a refusal ask the same function instead of re-writing it.
//!
//! # Time model (MODEL.md §5 "whose timestamp does not increase is rejected")
//!
//! Read literally, MODEL.md §5 lets one bad stamp capture the generator: a single
//! sample dated in the future (`t_ns = 2^64 - 1`, a +5 s glitch) is accepted,
//! and every later, correct sample is "not increasing" until the sensor clock
//! catches up with the bad stamp (584 years for `2^64 - 1`); a sensor clock
//! that steps back by `D` (a bridge restarts, a driver resyncs) costs `D` of
//! refused input and safe state. The model here keeps MODEL.md §5's rule for
//! single samples and adds one recovery, the **clock restart**:
//!
//! - **Forward jumps** are accepted (they are indistinguishable from a long
//!   sensor gap) but cannot poison the model: `dt` is clamped to
//!   `filter.max_gap_s`, the filters restart and the output is flagged
//!   [`crate::Status::GAP`], as for any gap.
//! - **Clock restart.** Let `K = filter.clock_restart_samples`. When `K`
//!   consecutive samples are refused *only* because their stamps are not after
//!   the last accepted one, and they agree with each other (each strictly
//!   after the previous one of the run, spaced by at most `filter.max_gap_s`,
//!   thigh angle valid), the `K`-th is accepted as the first sample of a
//!   restarted stream: the time is re-anchored at its stamp, the step is
//!   treated as a gap (filters restart, [`crate::Status::GAP`]) and flagged
//!   [`crate::Status::CLOCK_RESTART`], and counted
//!   ([`crate::Counters::clock_restarts`]). The model advances over it by the
//!   run's own span (first to `K`-th stamp: the time the new clock vouches
//!   for), at most `filter.max_gap_s`.
//! - A sample refused for any other reason (angle not finite or out of range),
//!   a duplicate stamp, a stamp before the run's last one or a spacing beyond
//!   `max_gap_s` ends the run; an accepted sample clears it.
//!
//! Bounds (`K` = 4 by default; `P` = sample period):
//! - a stamp in the future or a clock step back costs at most `K - 1`
//!   refused samples, `(K - 1) P` (3 ms at 1 kHz, 15 ms at 200 Hz), whatever
//!   the size of the jump; with `K - 1 < filter.reject_burst_limit` (3 < 20
//!   by default) it never raises the safe state;
//! - a single stray old sample (or `K - 1` of them) is refused and restarts
//!   nothing; a stuck sensor clock (duplicate stamps) never restarts;
//! - a far-future stamp advances the model by at most `max_gap_s`, the
//!   restart by at most `max_gap_s` more;
//! - the work is O(1) per sample: the run is three integers.
//!
//! **Model time.** Everything downstream of this check that dates events
//! (turning points, eq. 8 ticks, the Figure-6 timer) runs on the *model
//! time* [`TimeModel::model_ns`]: the sum of the `dt` the model was advanced
//! by (clamped over gaps, the run's span over a restart), from 0 at the first
//! accepted sample. It never jumps with the sensor's clock, so no state is
//! left waiting for a time the stamps will not reach again. Without gaps or
//! restarts it differs from the sensor stamps by the constant first stamp
//! only, and every output is bit-identical to dating events on the stamps.
//! Across a gap longer than `max_gap_s` it advances by `max_gap_s`, like the
//! CPG: intervals that span a gap (the previous-cycle baseline's `T`, the
//! paper mode's tick grid) are shortened by the part of the gap the model
//! did not integrate, so one far-future stamp moves them by `max_gap_s` at
//! most.

use crate::filter::FilterConfig;

/// One sensor sample. The timestamp is the sensor's, never a clock read here.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Sample time, ns (monotonic clock of the sensor).
    pub t_ns: u64,
    /// Residual-thigh angle from vertical, flexion positive, degrees.
    pub thigh_deg: f64,
    /// Prosthetic knee angle, flexion positive, degrees; NaN if not measured.
    pub knee_deg: f64,
    /// Axial load on the prosthesis' pylon, N, compression positive (a
    /// load cell, as microprocessor knees use to know that the leg bears
    /// weight); NaN when the sensor has none. Optional: a load that is not
    /// finite or outside `[-AXIAL_LOAD_LIMIT_N, AXIAL_LOAD_LIMIT_N]` is
    /// taken as absent, never as a reason to reject the sample.
    pub axial_load_n: f64,
}

/// Largest axial load believed, N: 10 kN, five times the peak ground
/// reaction of running for a 100 kg wearer (about 2.5 body weights,
/// Winter 2009); beyond it the reading is a fault, taken as no reading.
pub const AXIAL_LOAD_LIMIT_N: f64 = 10_000.0;

/// The sample's axial load when it is usable, N (see [`Sample::axial_load_n`]).
#[inline]
pub fn axial_load_usable(load_n: f64) -> Option<f64> {
    (load_n.abs() <= AXIAL_LOAD_LIMIT_N).then_some(load_n)
}

/// Why the input check refuses a sample (MODEL.md §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// The timestamp is not after the last accepted sample's.
    TimeNotIncreasing {
        /// Timestamp of the last accepted sample, ns.
        last_accepted_ns: u64,
    },
    /// The thigh angle is NaN or infinite.
    ThighNotFinite,
    /// The thigh angle is beyond `filter.angle_limit_deg`.
    ThighOutOfRange {
        /// The limit in force, degrees.
        limit_deg: f64,
    },
}

impl core::fmt::Display for Rejection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TimeNotIncreasing { last_accepted_ns } => write!(
                f,
                "time not increasing: not after the last accepted sample ({last_accepted_ns} ns)"
            ),
            Self::ThighNotFinite => f.write_str("thigh angle is not finite"),
            Self::ThighOutOfRange { limit_deg } => write!(
                f,
                "thigh angle is outside +-{limit_deg} deg (filter.angle_limit_deg)"
            ),
        }
    }
}

/// The angle part of the MODEL.md §5 check.
fn check_angle(s: &Sample, angle_limit_deg: f64) -> Result<(), Rejection> {
    if !s.thigh_deg.is_finite() {
        return Err(Rejection::ThighNotFinite);
    }
    if s.thigh_deg.abs() > angle_limit_deg {
        return Err(Rejection::ThighOutOfRange {
            limit_deg: angle_limit_deg,
        });
    }
    Ok(())
}

/// Whether a knee angle can drive the tracking law (finite, within the limit).
pub fn knee_usable(knee_deg: f64, angle_limit_deg: f64) -> bool {
    knee_deg.is_finite() && knee_deg.abs() <= angle_limit_deg
}

/// How an accepted sample enters the model (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Admission {
    /// Interval the model advances by, seconds: `0` for the first sample,
    /// the stamp difference, at most `filter.max_gap_s`.
    pub dt_s: f64,
    /// The interval was a gap (longer than `max_gap_s`) or a clock restart:
    /// the filters restart.
    pub gap: bool,
    /// This sample restarts the stream after a clock step or a bad stamp.
    pub clock_restart: bool,
    /// Model time of this sample, ns (see [`TimeModel::model_ns`]).
    pub model_ns: u64,
}

/// Consecutive refused-as-not-increasing samples that agree with each other.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct RestartRun {
    len: u32,
    first_ns: u64,
    last_ns: u64,
}

/// The time model of MODEL.md §5 with the clock restart (module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TimeModel {
    last_accepted_ns: Option<u64>,
    model_ns: u64,
    run: RestartRun,
}

impl TimeModel {
    /// A model that has accepted nothing.
    pub const fn new() -> Self {
        Self {
            last_accepted_ns: None,
            model_ns: 0,
            run: RestartRun {
                len: 0,
                first_ns: 0,
                last_ns: 0,
            },
        }
    }

    /// Sensor stamp of the last accepted sample, ns.
    pub fn last_accepted_ns(&self) -> Option<u64> {
        self.last_accepted_ns
    }

    /// Model time of the last accepted sample, ns: 0 at the first, then the
    /// sum of the intervals the model advanced by. Monotone, never jumps.
    pub fn model_ns(&self) -> u64 {
        self.model_ns
    }

    /// Length of the current restart run (0 when none is building).
    pub fn restart_run_len(&self) -> u32 {
        self.run.len
    }

    /// What [`TimeModel::admit`] would decide for `s`; pure.
    pub fn check(&self, s: &Sample, cfg: &FilterConfig) -> Result<Admission, Rejection> {
        self.decide(s, cfg).0
    }

    /// Decides on `s` and updates the model: an accepted sample moves the
    /// time on, a refused one extends or ends the restart run.
    #[inline]
    pub fn admit(&mut self, s: &Sample, cfg: &FilterConfig) -> Result<Admission, Rejection> {
        // The steady case (a stamp after the last accepted one, a valid
        // angle) decided here, as `decide` decides it, without building the
        // restart run `decide` returns beside it.
        if let Some(last) = self.last_accepted_ns
            && s.t_ns > last
            && check_angle(s, cfg.angle_limit_deg).is_ok()
        {
            let a = self.after(s, last, cfg);
            self.last_accepted_ns = Some(s.t_ns);
            self.model_ns = a.model_ns;
            self.run = RestartRun::default();
            return Ok(a);
        }
        let (decision, run) = self.decide(s, cfg);
        match decision {
            Ok(a) => {
                self.last_accepted_ns = Some(s.t_ns);
                self.model_ns = a.model_ns;
                self.run = RestartRun::default();
            }
            Err(_) => self.run = run,
        }
        decision
    }

    /// The admission of a valid sample stamped after `last`, the last
    /// accepted stamp: the stamp difference, at most `max_gap_s` (a gap).
    #[inline]
    fn after(&self, s: &Sample, last: u64, cfg: &FilterConfig) -> Admission {
        let raw_ns = s.t_ns - last;
        let raw_dt_s = raw_ns as f64 * 1e-9;
        let gap = raw_dt_s > cfg.max_gap_s;
        let (dt_s, dt_ns) = if gap {
            (cfg.max_gap_s, max_gap_ns(cfg))
        } else {
            (raw_dt_s, raw_ns)
        };
        Admission {
            dt_s,
            gap,
            clock_restart: false,
            model_ns: self.model_ns.saturating_add(dt_ns),
        }
    }

    /// The decision and the restart run after it.
    fn decide(&self, s: &Sample, cfg: &FilterConfig) -> (Result<Admission, Rejection>, RestartRun) {
        let Some(last) = self.last_accepted_ns else {
            let first = check_angle(s, cfg.angle_limit_deg).map(|()| Admission {
                dt_s: 0.0,
                gap: false,
                clock_restart: false,
                model_ns: 0,
            });
            return (first, RestartRun::default());
        };
        if s.t_ns > last {
            let decision = check_angle(s, cfg.angle_limit_deg).map(|()| self.after(s, last, cfg));
            return (decision, RestartRun::default());
        }
        let refused = Rejection::TimeNotIncreasing {
            last_accepted_ns: last,
        };
        if check_angle(s, cfg.angle_limit_deg).is_err() {
            // Time refuses it first (MODEL.md §5 order); it also breaks the run.
            return (Err(refused), RestartRun::default());
        }
        let r = self.run;
        let continues =
            r.len > 0 && s.t_ns > r.last_ns && (s.t_ns - r.last_ns) as f64 * 1e-9 <= cfg.max_gap_s;
        let run = if continues {
            RestartRun {
                len: r.len.saturating_add(1),
                last_ns: s.t_ns,
                ..r
            }
        } else {
            RestartRun {
                len: 1,
                first_ns: s.t_ns,
                last_ns: s.t_ns,
            }
        };
        if run.len < cfg.clock_restart_samples {
            return (Err(refused), run);
        }
        let span_ns = run.last_ns - run.first_ns;
        let span_s = span_ns as f64 * 1e-9;
        let (dt_s, dt_ns) = if span_s > cfg.max_gap_s {
            (cfg.max_gap_s, max_gap_ns(cfg))
        } else {
            (span_s, span_ns)
        };
        let restart = Admission {
            dt_s,
            gap: true,
            clock_restart: true,
            model_ns: self.model_ns.saturating_add(dt_ns),
        };
        (Ok(restart), RestartRun::default())
    }
}

/// `filter.max_gap_s` in whole nanoseconds (validated within [1 ms, 1 s]).
fn max_gap_ns(cfg: &FilterConfig) -> u64 {
    libm::round(cfg.max_gap_s * 1e9) as u64
}

#[cfg(test)]
#[path = "input_tests.rs"]
mod tests;
