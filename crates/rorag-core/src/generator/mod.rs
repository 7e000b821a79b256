//! The one entry point: [`Generator::process`] turns a sensor sample into the
//! thigh/knee references and the damper current (docs/MODEL.md §1-7).
//!
//! Per accepted sample the stages of [`crate::stage`] run in this order:
//! 1. conditioning (docs/MODEL.md §5): the input check (finite, within the
//!    angle limit, timestamp after the last accepted one; otherwise the
//!    sample is counted as rejected and never reaches the model), `dt` from
//!    the timestamps (at most `filter.max_gap_s`), low-pass of thigh and
//!    knee;
//! 2. wearer estimate: turning-point detector -> flag `A`, wearer events
//!    (§4, eq. 9); the thigh portrait, the gait state and the gait phase;
//! 3. synchronization: frequency control -> half frequencies (§4, eqs. 8,
//!    10), CPG integration over `dt` (§2), flag `B`, Figure-6 timer;
//! 4. references: amplitude module (§3) or the knee template;
//! 5. damper: damper law -> current (§6), slew-limited ([`crate::damper`]);
//! 6. fault guard (§6): a non-finite CPG state, frequency, reference or
//!    current answers with the safe state
//!    ([`Status::SAFE_STATE`] | [`Status::INTERNAL_FAULT`], `i_safe_a`,
//!    counted in [`Counters::internal_faults`]) and restarts the CPG on its
//!    nominal limit cycle at stance onset ([`CpgState::default`]) with the
//!    nominal frequencies (the frequency unit has already replaced a
//!    non-finite value it reports by a safe one).
//!
//! Events (turning points, eq. 8 ticks, the Figure-6 timer, the gait state)
//! are dated on the time model's own clock ([`crate::input::TimeModel`]), so
//! a sensor clock that jumps leaves no state waiting for a stamp.
//!
//! # Gait state ([`crate::gait_state`])
//! The wearer estimate decides, from the filtered thigh, whether the wearer
//! stands. The generator **starts standing**. While standing (every mode):
//! - the CPG is not integrated and the frequency unit is not fed (a stand
//!   never becomes a gait of eq. 8 or a previous-cycle stride);
//! - `thigh_ref` follows the filtered thigh, `knee_ref` holds the filtered
//!   knee, or `gait_state.standing_knee_deg` (default `gait.knee_offset_deg`)
//!   when the knee is missing; both clamped into the calibrated ranges
//!   (`[-ht, At - ht]`, `knee_offset + [0, Ak4]`) every reference keeps;
//! - the damper current is `damper.i_stand_a` (>= `i_safe_a`), not
//!   slew-limited; [`Status::STANDING`] is set.
//!
//! While walking, until a stop is recognised: the CPG is not integrated on
//! a sample where its stance has run more than a quarter swing ahead of a
//! slow wearer thigh in stance ([`crate::gait_state::holds_stance`], counted
//! in [`Counters::stance_holds`], flagged [`Status::STANCE_HOLD`]), so a
//! wearer who stops dead in mid-stance is not walked on into pre-swing and
//! swing, whose knee flexion the damper law would release.
//!
//! On the first stepping motion ([`GaitState::Starting`]) the frequency unit
//! restarts from the nominal `T, T2`
//! ([`crate::frequency::FrequencyControl::restart`]), the Figure-6 timer is
//! cleared and the CPG is put on its limit cycle at the wearer's phase (the
//! stride-by-stride thigh portrait,
//! [`crate::phase::ThighPortrait::phase_rad`], and
//! [`CpgState::on_limit_cycle`]): no free-running cycle to wait out. The
//! step of a transition reports a zero `knee_ref` rate to the tracking law
//! (the reference jumps, the knee does not).
//!
//! Work per call is bounded: at most `ceil(max_gap_s / max_step_s)` RK4
//! sub-steps and one eq. 8 tick. No allocation, no clock, no panic.

mod output;
mod pipeline;

pub use crate::input::Sample;
use output::Step;
pub use output::{Counters, Output};

use crate::config::Config;
use crate::error::ConfigError;
use crate::frequency::{SyncMode, max_frequency_ratio_in_force};
use crate::gait_phase::GaitPhaseEstimator;
use crate::gait_state::GaitState;
use crate::input::{Rejection, TimeModel};
use crate::oscillator::CpgState;
use crate::params::GaitParams;
use crate::phase::oscillator_phase_rad;
use crate::stage::damper::DamperInput;
use crate::stage::fault_guard::GuardInput;
use crate::stage::references::ReferencesInput;
use crate::stage::synchronization::SynchronizationInput;
use crate::status::Status;
use pipeline::{Stages, States};

/// The RORAG reference generator: configuration plus all state.
#[derive(Clone, Debug)]
pub struct Generator {
    cfg: Config,
    /// Every stage's settings, derived from `cfg`.
    stages: Stages,
    /// Every stage's state.
    state: States,
    last: Output,
    counters: Counters,
    stale: bool,
}

impl Generator {
    /// Validates `cfg` and builds a generator at the start of a stance half.
    pub fn new(cfg: &Config) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let stages = Stages::new(cfg);
        let nominal = *stages.sync.nominal();
        let rest = stages.references.at_rest(&nominal);
        let gait_state = initial_state(cfg);
        let standing = gait_state == GaitState::Standing;
        let last = Output {
            t_ns: 0,
            thigh_ref_deg: rest.thigh_ref_deg,
            knee_ref_deg: rest.knee_ref_deg,
            damper_current_a: if standing {
                cfg.damper.stand_current_a()
            } else {
                cfg.damper.i_safe_a
            },
            omega_rad_s: nominal.stance_rad_s,
            thigh_filtered_deg: 0.0,
            phase_a: false,
            phase_b: true,
            mode: cfg.sync.mode,
            status: Status(Status::BEFORE_FIRST_GAIT | if standing { Status::STANDING } else { 0 }),
            gait_state,
            gait_phase: GaitPhaseEstimator::new(cfg.gait.cycle_time_s)
                .gait_phase(cfg.sync.heel_strike_phase),
        };
        let state = States::new(cfg, &stages, gait_state, rest.knee_ref_deg);
        Ok(Self {
            cfg: cfg.clone(),
            stages,
            state,
            last,
            counters: Counters::default(),
            stale: false,
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Counters since construction.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The oscillator state.
    pub fn cpg_state(&self) -> &CpgState {
        &self.state.sync.cpg
    }

    /// Phase of the reference oscillator, rad in `(-pi, pi]`, 0 at the
    /// thigh reference's peak flexion (see [`crate::phase::oscillator_phase_rad`]).
    pub fn reference_phase_rad(&self) -> f64 {
        oscillator_phase_rad(&self.state.sync.cpg, &self.state.sync.frequencies)
    }

    /// The last output produced.
    pub fn last_output(&self) -> &Output {
        &self.last
    }

    /// Replaces the gait parameters between two steps (validated; on error
    /// nothing changes). The oscillator keeps its phase.
    pub fn set_params(&mut self, gait: &GaitParams) -> Result<(), ConfigError> {
        gait.validate()?;
        // The integration step against the new shortest half (docs/MODEL.md §2).
        self.cfg
            .cpg
            .validate_with(gait, max_frequency_ratio_in_force(&self.cfg.sync, gait))?;
        self.cfg.gait = *gait;
        self.stages.configure(&self.cfg);
        Ok(())
    }

    /// Switches the synchronization mode between two steps. The frequency
    /// unit keeps what it has learned of the wearer.
    pub fn set_mode(&mut self, mode: SyncMode) {
        self.cfg.sync.mode = mode;
        self.stages.configure(&self.cfg);
    }

    /// Replaces the whole configuration between two steps (validated; on
    /// error nothing changes). State is kept.
    pub fn set_config(&mut self, cfg: &Config) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = cfg.clone();
        self.stages.configure(&self.cfg);
        if !cfg.gait_state.enabled {
            self.state.wearer.gait.force(GaitState::Walking);
        }
        Ok(())
    }

    /// The sensor went stale (the caller's deadline passed without a valid
    /// sample): returns the last references with the safe-state current,
    /// flagged [`Status::SAFE_STATE`] | [`Status::SENSOR_STALE`]. The next
    /// accepted sample leaves the safe state.
    pub fn sensor_timeout(&mut self) -> Output {
        self.stale = true;
        let mut out = self.last;
        out.damper_current_a = self.cfg.damper.i_safe_a;
        // GAP, CLOCK_RESTART and INTERNAL_FAULT belong to the sample that
        // raised them, not to the outputs that repeat it.
        let events =
            Status::REJECTED | Status::GAP | Status::CLOCK_RESTART | Status::INTERNAL_FAULT;
        out.status = Status((out.status.0 & !events) | Status::SAFE_STATE | Status::SENSOR_STALE);
        self.last = out;
        out
    }

    /// The input check of docs/MODEL.md §5 that [`Generator::process`]
    /// applies to `s` now: `Ok` if it would be accepted, else why not.
    /// Pure: nothing changes.
    pub fn check(&self, s: &Sample) -> Result<(), Rejection> {
        self.state
            .conditioning
            .time
            .check(s, &self.cfg.filter)
            .map(|_| ())
    }

    /// The current gait state.
    pub fn gait_state(&self) -> GaitState {
        self.state.wearer.gait.state()
    }

    /// Timestamp of the last accepted sample, ns (`None` before the first).
    pub fn last_accepted_ns(&self) -> Option<u64> {
        self.state.conditioning.time.last_accepted_ns()
    }

    /// The time model (last accepted stamp, model time, restart run).
    pub fn time_model(&self) -> &TimeModel {
        &self.state.conditioning.time
    }

    /// One control step: the stages of [`crate::stage`] in order (module
    /// docs). Never fails, never allocates, bounded work.
    pub fn process(&mut self, s: Sample) -> Output {
        let (stages, st) = (&self.stages, &mut self.state);
        let Ok(c) = stages.conditioning.step(&mut st.conditioning, &s) else {
            return self.reject(s.t_ns);
        };
        self.counters.accepted(&c);
        self.stale = false;
        let w = stages.wearer.step(&mut st.wearer, &c);
        let input = SynchronizationInput {
            conditioned: &c,
            wearer: &w,
        };
        let sync = stages.sync.step(&mut st.sync, input);
        self.counters.synchronized(&sync);
        let input = ReferencesInput {
            conditioned: &c,
            wearer: &w,
            sync: &sync,
        };
        let refs = stages.references.step(&mut st.references, input);
        let input = DamperInput {
            knee_ref_deg: refs.knee_ref_deg,
            knee_ref_rate_deg_per_s: refs.knee_ref_rate_deg_per_s,
            knee: c.knee,
            thigh_deg: c.thigh_deg,
            thigh_rate_deg_per_s: c.thigh_rate_deg_per_s,
            thigh_rate_smooth_deg_per_s: c.thigh_cue_rate_deg_per_s,
            thigh_centre_deg: w.centre_deg,
            gait_state: w.gait_state,
            gait_phase: w.gait_phase,
            phase_a: w.a,
            phase_b: sync.phase_b,
            axial_load_n: c.axial_load_n,
            dt_s: c.dt_s,
            last_command_a: self.last.damper_current_a,
        };
        let command = stages.damper.step(&mut st.damper, &input);
        let input = GuardInput {
            thigh_deg: c.thigh_deg,
            raw_thigh_deg: s.thigh_deg,
            references: refs,
            current_a: command.current_a,
            omega_rad_s: sync.omega_rad_s,
            phase_b: sync.phase_b,
            reported_fault: sync.fault,
        };
        let guarded = stages.guard.step(&mut st.guard_targets(), &input);
        self.counters.internal_faults += u64::from(guarded.fault);
        let step = Step {
            conditioned: &c,
            wearer: &w,
            sync: &sync,
            guarded: &guarded,
        };
        let out = Output::of_step(s.t_ns, self.cfg.sync.mode, &step);
        self.last = out;
        out
    }

    /// A refused sample: the last output again, flagged
    /// [`Status::REJECTED`]; the safe state after a burst or while stale.
    fn reject(&mut self, t_ns: u64) -> Output {
        self.counters.rejected += 1;
        self.counters.consecutive_rejected = self.counters.consecutive_rejected.saturating_add(1);
        let mut out = self.last;
        out.t_ns = t_ns;
        let events = Status::GAP | Status::CLOCK_RESTART | Status::INTERNAL_FAULT;
        let mut status = (out.status.0 & !events) | Status::REJECTED;
        if self.counters.consecutive_rejected >= self.cfg.filter.reject_burst_limit || self.stale {
            status |= Status::SAFE_STATE;
            out.damper_current_a = self.cfg.damper.i_safe_a;
        }
        out.status = Status(status);
        out
    }
}

/// Gait state a new generator starts in: standing, unless the gait state is
/// disabled.
fn initial_state(cfg: &Config) -> GaitState {
    if cfg.gait_state.enabled {
        GaitState::Standing
    } else {
        GaitState::Walking
    }
}

#[cfg(test)]
mod fault_tests {
    //! A corrupted (non-finite) CPG state is an internal fault.
    use super::*;

    #[test]
    fn a_non_finite_cpg_state_raises_the_safe_state_once() {
        let cfg = Config::default();
        let mut g = Generator::new(&cfg).unwrap();
        let s = |k: u64| Sample {
            t_ns: k * 1_000_000,
            thigh_deg: 10.0,
            knee_deg: 5.0,
            axial_load_n: f64::NAN,
        };
        for k in 1..10 {
            g.process(s(k));
        }
        for (i, bad) in [f64::NAN, f64::INFINITY].into_iter().enumerate() {
            g.state.sync.cpg.x[i] = bad;
            let o = g.process(s(20 + 2 * i as u64));
            assert!(o.status.has(Status::SAFE_STATE | Status::INTERNAL_FAULT));
            assert_eq!(o.damper_current_a, cfg.damper.i_safe_a);
            assert!(o.thigh_ref_deg.is_finite() && o.knee_ref_deg.is_finite());
            assert_eq!(g.state.sync.cpg, CpgState::default());
            let o = g.process(s(21 + 2 * i as u64));
            assert!(!o.status.has(Status::INTERNAL_FAULT), "recovered");
            assert!(!o.status.has(Status::SAFE_STATE));
        }
        assert_eq!(g.counters().internal_faults, 2);
    }
}
