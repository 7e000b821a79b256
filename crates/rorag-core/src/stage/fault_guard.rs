//! Stage 6, fault guard: the internal-fault check of docs/MODEL.md §6.
//!
//! Nothing non-finite leaves the model, and the model does not keep it
//! either. A non-finite CPG state, frequency, reference, current, filtered
//! thigh or knee-reference rate, a frequency that is not positive, or a
//! fault the frequency unit or the integration reported (they have already
//! replaced the value by a safe one) answers with the safe state
//! ([`Status::SAFE_STATE`] | [`Status::INTERNAL_FAULT`], `i_safe_a`) and
//! the references of the CPG at rest, and restarts the model: the CPG on its
//! nominal limit cycle at stance onset ([`crate::oscillator::CpgState::default`])
//! with the nominal frequencies, the Figure-6 timer cleared, and, when the
//! filtered thigh itself is not finite, both filters (the output then
//! carries the raw thigh).

use crate::oscillator::HalfFrequencies;
use crate::stage::conditioning::ConditioningState;
use crate::stage::references::{ReferenceState, References};
use crate::stage::synchronization::SyncState;
use crate::status::Status;

/// The fault guard's settings, derived from the configuration when it is
/// set: what the safe state answers with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultGuard {
    i_safe_a: f64,
    nominal: HalfFrequencies,
    /// The references of the CPG at rest.
    at_rest: References,
    /// Flag `B` and `W1` of the CPG at rest.
    at_rest_phase_b: bool,
    at_rest_omega_rad_s: f64,
}

/// The states a fault restarts: the fault guard's own state is the model's.
#[derive(Debug)]
pub struct GuardTargets<'a> {
    /// The filters (restarted when the filtered thigh is not finite).
    pub conditioning: &'a mut ConditioningState,
    /// The oscillators, their frequencies and the Figure-6 timer.
    pub sync: &'a mut SyncState,
    /// The last knee reference (the next rate is taken from the safe one).
    pub references: &'a mut ReferenceState,
}

/// What the fault guard checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardInput {
    /// The filtered thigh, degrees.
    pub thigh_deg: f64,
    /// The sample's raw thigh, degrees (output when the filtered one is not
    /// finite).
    pub raw_thigh_deg: f64,
    /// The references of this step.
    pub references: References,
    /// The damper current of this step, A.
    pub current_a: f64,
    /// `W1` in use, rad/s.
    pub omega_rad_s: f64,
    /// Flag `B` of eq. 9.
    pub phase_b: bool,
    /// An internal fault the frequency unit or the integration reported.
    pub reported_fault: bool,
}

/// The step's answer after the check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guarded {
    /// Thigh reference, degrees.
    pub thigh_ref_deg: f64,
    /// Knee reference, degrees.
    pub knee_ref_deg: f64,
    /// Damper current, A.
    pub current_a: f64,
    /// `W1` in use, rad/s.
    pub omega_rad_s: f64,
    /// Flag `B` of eq. 9.
    pub phase_b: bool,
    /// The thigh angle to report, degrees.
    pub thigh_deg: f64,
    /// This step was an internal fault.
    pub fault: bool,
    /// [`Status`] bits this stage raises: `SAFE_STATE`, `INTERNAL_FAULT`.
    pub status: u32,
}

impl FaultGuard {
    /// The guard for the safe current `i_safe_a`, the nominal frequencies
    /// and the references of the CPG at rest on them.
    pub fn new(i_safe_a: f64, nominal: &HalfFrequencies, at_rest: References) -> Self {
        // At rest the CPG is at stance onset, `th1' = 0`: in stance.
        let b = crate::oscillator::CpgState::default().in_stance();
        Self {
            i_safe_a,
            nominal: *nominal,
            at_rest,
            at_rest_phase_b: b,
            at_rest_omega_rad_s: nominal.for_half(b),
        }
    }

    /// The check, and the safe state and restart on a fault (module docs).
    #[inline]
    pub fn step(&self, state: &mut GuardTargets<'_>, input: &GuardInput) -> Guarded {
        let r = &input.references;
        let cpg = &state.sync.cpg;
        let x = &cpg.x;
        let fault = input.reported_fault
            || !all_finite(&[
                x[0],
                x[1],
                x[2],
                x[3],
                cpg.w1_rad_s,
                input.omega_rad_s,
                r.thigh_ref_deg,
                r.knee_ref_deg,
                input.current_a,
                input.thigh_deg,
                r.knee_ref_rate_deg_per_s,
            ])
            || !(input.omega_rad_s > 0.0);
        if !fault {
            return Guarded {
                thigh_ref_deg: r.thigh_ref_deg,
                knee_ref_deg: r.knee_ref_deg,
                current_a: input.current_a,
                omega_rad_s: input.omega_rad_s,
                phase_b: input.phase_b,
                thigh_deg: input.thigh_deg,
                fault: false,
                status: 0,
            };
        }
        self.restart(state, input)
    }

    /// The safe state and the model's restart.
    fn restart(&self, state: &mut GuardTargets<'_>, input: &GuardInput) -> Guarded {
        state.sync.restart_after_fault(&self.nominal);
        let thigh_deg = if input.thigh_deg.is_finite() {
            input.thigh_deg
        } else {
            state.conditioning.reset_filters();
            input.raw_thigh_deg
        };
        state.references.restart(&self.at_rest);
        Guarded {
            thigh_ref_deg: self.at_rest.thigh_ref_deg,
            knee_ref_deg: self.at_rest.knee_ref_deg,
            current_a: self.i_safe_a,
            omega_rad_s: self.at_rest_omega_rad_s,
            phase_b: self.at_rest_phase_b,
            thigh_deg,
            fault: true,
            status: Status::SAFE_STATE | Status::INTERNAL_FAULT,
        }
    }
}

/// Whether every value is finite, without a branch per value: `v * 0` is 0
/// for a finite `v` and NaN for an infinite or NaN one, and a sum with a NaN
/// is NaN (in any order: two running sums, one per lane of a pair, so a
/// compiler can keep them in one vector register).
#[inline(always)]
fn all_finite<const N: usize>(values: &[f64; N]) -> bool {
    let mut sum = [0.0; 2];
    for pair in values.chunks(2) {
        for (s, v) in sum.iter_mut().zip(pair) {
            *s += v * 0.0;
        }
    }
    sum[0] + sum[1] == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frequency that is not positive, zero included, is a fault: the
    /// safe current and the flags, whatever else is finite.
    #[test]
    fn a_zero_frequency_is_a_fault_with_the_safe_current() {
        let nominal = HalfFrequencies::from_times(1.1, 0.66);
        let at_rest = References {
            thigh_ref_deg: 25.0,
            knee_ref_deg: 2.0,
            knee_ref_rate_deg_per_s: 0.0,
        };
        let guard = FaultGuard::new(1.0, &nominal, at_rest);
        let mut conditioning = ConditioningState::new();
        let mut sync = SyncState::new(&nominal);
        let mut references = ReferenceState::new(10.0);
        let mut targets = GuardTargets {
            conditioning: &mut conditioning,
            sync: &mut sync,
            references: &mut references,
        };
        let input = |omega_rad_s: f64| GuardInput {
            thigh_deg: 5.0,
            raw_thigh_deg: 5.0,
            references: References {
                thigh_ref_deg: 10.0,
                knee_ref_deg: 30.0,
                knee_ref_rate_deg_per_s: 100.0,
            },
            current_a: 0.2,
            omega_rad_s,
            phase_b: false,
            reported_fault: false,
        };
        let ok = guard.step(&mut targets, &input(nominal.stance_rad_s));
        assert!(!ok.fault);
        assert_eq!((ok.current_a, ok.status), (0.2, 0));
        for omega in [0.0, -0.0, -1.0] {
            let g = guard.step(&mut targets, &input(omega));
            assert!(g.fault, "{omega}");
            assert_eq!(g.current_a, 1.0, "{omega}");
            assert_eq!(g.status, Status::SAFE_STATE | Status::INTERNAL_FAULT);
            assert_eq!(g.knee_ref_deg, at_rest.knee_ref_deg);
        }
    }
}
