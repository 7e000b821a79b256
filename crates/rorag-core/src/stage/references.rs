//! Stage 4, references: the thigh and knee references and the knee
//! reference's rate.
//!
//! While walking, the amplitude module of docs/MODEL.md §3 reads the
//! oscillators: `thigh_ref` from `th1` (eq. 7; in the phase-lock mode about
//! the wearer's swing centre, [`thigh_ref_centred_deg`]), `knee_ref` in the
//! configured shape, eq. 7's four pieces or the calibrated template
//! ([`crate::knee_shape`]). While standing the references hold the wearer:
//! `thigh_ref` follows the filtered thigh, `knee_ref` the filtered knee, or
//! `gait_state.standing_knee_deg` (default `gait.knee_offset_deg`) when the
//! knee is missing; both clamped into the calibrated ranges every reference
//! keeps (`[-ht, At - ht]`, `knee_offset + [0, Ak4]`).
//!
//! A gait-state transition (a start, a stop) switches both references to
//! another source, which would make them jump (the CPG's thigh_ref against
//! the wearer's held thigh: 14 deg in one sample at a real stop). They stay
//! continuous instead: the difference at the switch is carried over and
//! decays with a time constant of a tenth of the calibrated stride
//! ([`blend_time_constant_s`]), gone to 1 % within half a stride.
//!
//! The knee reference's rate is the backward difference of `knee_ref`
//! (0 while standing).

use crate::amplitude::{KneePiece, knee_ref_deg, thigh_ref_centred_deg, thigh_ref_deg};
use crate::frequency::SyncMode;
use crate::gait_state::{GaitState, Transition};
use crate::knee_shape::{KneeShapeConfig, KneeShapeKind, TemplateTable, stride_fraction};
use crate::oscillator::{CpgState, HalfFrequencies};
use crate::params::GaitParams;
use crate::phase::oscillator_phase_rad;
use crate::stage::conditioning::Conditioned;
use crate::stage::synchronization::Synchronized;
use crate::stage::wearer::WearerEstimate;

/// The references stage's settings, derived from the configuration when it
/// is set (with the knee template's table).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceGeneration {
    gait: GaitParams,
    /// The phase-lock mode centres the thigh reference on the wearer.
    centred_thigh: bool,
    knee: KneeShapeConfig,
    table: TemplateTable,
    /// Stance duty `T2 / T` of the knee template.
    duty: f64,
    /// Knee reference while standing without a knee angle, degrees.
    standing_knee_deg: f64,
    /// Time constant of the transition blend, s ([`blend_time_constant_s`]).
    blend_s: f64,
}

/// Time constant of the blend that keeps the references continuous across
/// a gait-state transition (module docs), s: a tenth of the calibrated
/// stride, the `damper_law::still_hold_s` scale. Short against a stride (a
/// start's first swing is not smeared), long against a sample (no jump at
/// any rate the core accepts).
pub fn blend_time_constant_s(cycle_time_s: f64) -> f64 {
    0.1 * cycle_time_s
}

/// The references stage's state: the last references (the knee's for its
/// rate) and what is left of a transition's blend (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceState {
    pub(crate) last_knee_ref_deg: f64,
    last_thigh_ref_deg: f64,
    thigh_blend_deg: f64,
    knee_blend_deg: f64,
}

impl ReferenceState {
    /// The state after an output whose knee reference was `knee_ref_deg`
    /// (and no thigh reference yet: the first transition blends the knee
    /// only).
    pub fn new(knee_ref_deg: f64) -> Self {
        Self {
            last_knee_ref_deg: knee_ref_deg,
            last_thigh_ref_deg: f64::NAN,
            thigh_blend_deg: 0.0,
            knee_blend_deg: 0.0,
        }
    }

    /// Restarts from `refs` with no blend (an internal fault's restart of
    /// the model: the references of the CPG at rest, a deliberate jump).
    pub(crate) fn restart(&mut self, refs: &References) {
        *self = Self {
            last_thigh_ref_deg: refs.thigh_ref_deg,
            ..Self::new(refs.knee_ref_deg)
        };
    }
}

/// The references of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct References {
    /// Thigh reference, degrees.
    pub thigh_ref_deg: f64,
    /// Knee reference, degrees.
    pub knee_ref_deg: f64,
    /// Rate of the knee reference, degrees per second.
    pub knee_ref_rate_deg_per_s: f64,
}

/// The inputs of [`ReferenceGeneration::step`].
#[derive(Clone, Copy, Debug)]
pub struct ReferencesInput<'a> {
    /// The conditioned sample.
    pub conditioned: &'a Conditioned,
    /// What the wearer is doing.
    pub wearer: &'a WearerEstimate,
    /// The oscillators after synchronization.
    pub sync: &'a Synchronized,
}

impl ReferenceGeneration {
    /// The stage for `cfg` (a validated configuration).
    pub fn new(cfg: &crate::config::Config) -> Self {
        let mut stage = Self {
            gait: cfg.gait,
            centred_thigh: false,
            knee: cfg.knee.clone(),
            table: TemplateTable::new(&cfg.knee),
            duty: 0.0,
            standing_knee_deg: 0.0,
            blend_s: 0.0,
        };
        stage.configure(cfg);
        stage
    }

    /// Takes `cfg` (a validated configuration) in place; the template's
    /// table is rebuilt in place (no temporary table on the stack), and
    /// only when the knee settings changed in a bit.
    pub fn configure(&mut self, cfg: &crate::config::Config) {
        let g = &cfg.gait;
        self.gait = *g;
        self.centred_thigh = cfg.sync.mode == SyncMode::PhaseLock;
        if !same_bits(&self.knee, &cfg.knee) {
            self.knee.clone_from(&cfg.knee);
            self.table.rebuild(&cfg.knee);
        }
        self.duty = g.stance_time_s / g.cycle_time_s;
        self.blend_s = blend_time_constant_s(g.cycle_time_s);
        self.standing_knee_deg = cfg
            .gait_state
            .standing_knee_deg
            .unwrap_or(g.knee_offset_deg);
    }

    /// One step.
    #[inline]
    pub fn step(&self, state: &mut ReferenceState, input: ReferencesInput<'_>) -> References {
        let (c, w, sync) = (input.conditioned, input.wearer, input.sync);
        let standing = w.gait_state == GaitState::Standing;
        let raw = if standing {
            self.standing(c)
        } else {
            let th1 = sync.cpg.th1();
            let thigh_ref_deg = if self.centred_thigh {
                thigh_ref_centred_deg(&self.gait, w.centre_deg, th1)
            } else {
                thigh_ref_deg(&self.gait, th1)
            };
            References {
                thigh_ref_deg,
                knee_ref_deg: self.knee_ref_deg(&sync.cpg, sync.oscillator_phase_rad),
                knee_ref_rate_deg_per_s: 0.0,
            }
        };
        if matches!(w.transition, Transition::Start | Transition::Stop) {
            // The source switches (the CPG restarted at the wearer's phase,
            // or the held wearer): carry the difference over (module docs).
            state.thigh_blend_deg = finite_or_zero(state.last_thigh_ref_deg - raw.thigh_ref_deg);
            state.knee_blend_deg = finite_or_zero(state.last_knee_ref_deg - raw.knee_ref_deg);
        } else if (state.thigh_blend_deg != 0.0 || state.knee_blend_deg != 0.0) && c.dt_s > 0.0 {
            let decay = libm::exp(-c.dt_s / self.blend_s);
            state.thigh_blend_deg = negligible_to_zero(state.thigh_blend_deg * decay);
            state.knee_blend_deg = negligible_to_zero(state.knee_blend_deg * decay);
        }
        // The blend never takes a reference out of the calibrated range
        // (docs/MODEL.md §3) unless its source is already there.
        let g = &self.gait;
        let thigh_ref_deg = within_or_at(
            raw.thigh_ref_deg + state.thigh_blend_deg,
            raw.thigh_ref_deg,
            -g.thigh_offset_deg,
            g.thigh_amplitude_deg - g.thigh_offset_deg,
        );
        let knee_ref_deg = within_or_at(
            raw.knee_ref_deg + state.knee_blend_deg,
            raw.knee_ref_deg,
            g.knee_offset_deg,
            g.knee_offset_deg + g.knee_swing_extension(),
        );
        let knee_ref_rate_deg_per_s = if !standing && c.dt_s > 0.0 {
            (knee_ref_deg - state.last_knee_ref_deg) / c.dt_s
        } else {
            0.0
        };
        state.last_knee_ref_deg = knee_ref_deg;
        state.last_thigh_ref_deg = thigh_ref_deg;
        References {
            thigh_ref_deg,
            knee_ref_deg,
            knee_ref_rate_deg_per_s,
        }
    }

    /// The held references of a standing wearer (module docs).
    #[inline]
    fn standing(&self, c: &Conditioned) -> References {
        let knee = match c.knee {
            Some(k) => k.angle_deg,
            None => self.standing_knee_deg,
        };
        // Held references stay inside the calibrated gait's ranges (the
        // bounds every reference keeps, docs/MODEL.md §3).
        let g = &self.gait;
        References {
            thigh_ref_deg: c.thigh_deg.clamp(
                -g.thigh_offset_deg,
                g.thigh_amplitude_deg - g.thigh_offset_deg,
            ),
            knee_ref_deg: knee.clamp(
                g.knee_offset_deg,
                g.knee_offset_deg + g.knee_swing_extension(),
            ),
            knee_ref_rate_deg_per_s: 0.0,
        }
    }

    /// Knee reference of the configured shape for the oscillators `cpg`
    /// at phase `phase_rad` (docs/MODEL.md §3, or the template).
    #[inline]
    fn knee_ref_deg(&self, cpg: &CpgState, phase_rad: f64) -> f64 {
        match self.knee.shape {
            KneeShapeKind::Paper => knee_ref_deg(&self.gait, KneePiece::of(cpg), cpg.th2()),
            KneeShapeKind::Template => {
                let p = stride_fraction(phase_rad, self.duty);
                self.table
                    .value_deg(p)
                    .unwrap_or_else(|| self.knee.template_deg(p))
            }
        }
    }

    /// The references of the CPG at rest ([`CpgState::default`], on the
    /// nominal frequencies): where the generator starts, and what an
    /// internal fault answers with.
    pub fn at_rest(&self, nominal: &HalfFrequencies) -> References {
        let cpg = CpgState::default();
        References {
            thigh_ref_deg: thigh_ref_deg(&self.gait, cpg.th1()),
            knee_ref_deg: self.knee_ref_deg(&cpg, oscillator_phase_rad(&cpg, nominal)),
            knee_ref_rate_deg_per_s: 0.0,
        }
    }
}

/// `x` clamped into `[lo, hi]` widened to include `source` (a reference's
/// own value, which the blend does not judge).
fn within_or_at(x: f64, source: f64, lo: f64, hi: f64) -> f64 {
    let (lo, hi) = (lo.min(source), hi.max(source));
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// `x`, or 0 when it is not finite (no previous reference yet).
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

/// `x`, or 0 once it is below a micro-degree: a blend that has decayed
/// stops costing an `exp` per step.
fn negligible_to_zero(x: f64) -> f64 {
    if libm::fabs(x) < 1.0e-6 { 0.0 } else { x }
}

/// Whether two knee settings are the same to the bit (a table built from
/// one is then the table of the other).
fn same_bits(a: &KneeShapeConfig, b: &KneeShapeConfig) -> bool {
    let bits = |x: &[f64], y: &[f64]| {
        x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
    };
    a.shape == b.shape
        && bits(&a.template_cos_deg, &b.template_cos_deg)
        && bits(&a.template_sin_deg, &b.template_sin_deg)
}
