//! Stage 1, conditioning (docs/MODEL.md §5): the input check and the time
//! model ([`crate::input`]), the first-order low-passes of the thigh and
//! the knee ([`crate::filter`]), and whether the knee angle is usable.
//!
//! A refused sample never reaches the model: [`Conditioning::step`] answers
//! it with the [`Rejection`] and changes nothing but the time model's
//! restart run. A gap (or a clock restart) restarts both filters, since
//! the old filter state says nothing about the new samples. A knee angle
//! that is not finite or out of range does not refuse the sample: the
//! knee filter restarts and the knee is reported missing
//! ([`Status::KNEE_MISSING`]).

use crate::filter::{FilterConfig, LowPass};
use crate::input::{self, Rejection, Sample, TimeModel};
use crate::status::Status;

/// The conditioning stage's settings: the `[filter]` table, validated with
/// the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditioning {
    filter: FilterConfig,
}

/// The conditioning stage's state: the time model and the two filters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConditioningState {
    pub(crate) time: TimeModel,
    thigh: LowPass,
    /// The thigh's rate, low-passed once more ([`Conditioned::thigh_cue_rate_deg_per_s`]).
    thigh_rate: LowPass,
    knee: LowPass,
    /// Time the knee filter has run since it last (re)started, s.
    knee_age_s: f64,
}

/// The filtered knee angle and its rate (the backward difference of the
/// filtered angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredKnee {
    /// Filtered knee angle, flexion positive, degrees.
    pub angle_deg: f64,
    /// Its rate, degrees per second.
    pub rate_deg_per_s: f64,
    /// Whether the filter has run long enough since it (re)started for the
    /// rate to be believed: three time constants of the knee low-pass
    /// (`3 / (2 pi knee_cutoff_hz)`, 48 ms at 10 Hz), after which a step in
    /// the true rate shows at 95 %. Before that the rate reads low (it
    /// restarts from zero), which a damper law must not take for a knee at
    /// rest.
    pub settled: bool,
}

/// An accepted sample, conditioned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditioned {
    /// Model time of the sample, ns ([`TimeModel::model_ns`]): every event
    /// downstream is dated on it.
    pub t_ns: u64,
    /// Interval the model advances by, s (0 for the first sample, at most
    /// `filter.max_gap_s`).
    pub dt_s: f64,
    /// This is the first accepted sample (the CPG is not advanced on it).
    pub first: bool,
    /// Filtered thigh angle, degrees.
    pub thigh_deg: f64,
    /// Its rate, degrees per second.
    pub thigh_rate_deg_per_s: f64,
    /// The thigh's rate low-passed once more at `thigh_cutoff_hz`, degrees
    /// per second: the derivative of a critically damped second-order
    /// low-pass of the thigh. The damper law's support cues read it. The
    /// first-order filter's derivative passes white sensor noise at a gain
    /// that levels off at `2 pi f_c` above the cutoff, so its rate is as
    /// noisy as `2 pi f_c sigma` (about 8 deg/s rms for 0.3 deg at 1 kHz);
    /// the second order's gain falls as `1 / f` there, leaving
    /// `2 pi sigma sqrt(pi f_c^3 dt / 2)` (1.1 deg/s rms), and its
    /// sample-to-sample change is smoother still, which is what a cue that
    /// asks "is the thigh slowing?" reads. The price is one more lag of
    /// `1 / (2 pi f_c)` (26.5 ms at 6 Hz) on the cues.
    pub thigh_cue_rate_deg_per_s: f64,
    /// The filtered knee; `None` when the knee angle is missing or invalid.
    pub knee: Option<FilteredKnee>,
    /// The axial load, N, when the sample carries a usable one
    /// ([`input::axial_load_usable`]).
    pub axial_load_n: Option<f64>,
    /// [`Status`] bits this stage raises: `GAP`, `CLOCK_RESTART`,
    /// `KNEE_MISSING`.
    pub status: u32,
}

impl Conditioning {
    /// The stage for `filter` (validated settings).
    pub fn new(filter: &FilterConfig) -> Self {
        Self { filter: *filter }
    }

    /// One sample: admitted by the time model and filtered, or refused.
    #[inline]
    pub fn step(
        &self,
        state: &mut ConditioningState,
        s: &Sample,
    ) -> Result<Conditioned, Rejection> {
        let first = state.time.last_accepted_ns().is_none();
        let admission = state.time.admit(s, &self.filter)?;
        let dt_s = admission.dt_s;
        if admission.gap {
            state.reset_filters();
        }
        let thigh_deg = state
            .thigh
            .update(s.thigh_deg, dt_s, self.filter.thigh_cutoff_hz);
        let thigh_rate_deg_per_s = state.thigh.derivative_per_s();
        let thigh_cue_rate_deg_per_s =
            state
                .thigh_rate
                .update(thigh_rate_deg_per_s, dt_s, self.filter.thigh_cutoff_hz);
        let knee_ok = input::knee_usable(s.knee_deg, self.filter.angle_limit_deg);
        if knee_ok {
            state.knee_age_s = if state.knee.is_primed() {
                state.knee_age_s + dt_s
            } else {
                0.0
            };
            state
                .knee
                .update(s.knee_deg, dt_s, self.filter.knee_cutoff_hz);
        } else {
            state.knee.reset();
        }
        let settle_s = 3.0 / (2.0 * core::f64::consts::PI * self.filter.knee_cutoff_hz);
        let knee = (knee_ok && state.knee.is_primed()).then(|| FilteredKnee {
            angle_deg: state.knee.value(),
            rate_deg_per_s: state.knee.derivative_per_s(),
            settled: state.knee_age_s >= settle_s,
        });
        let mut status = 0;
        if admission.gap {
            status |= Status::GAP;
        }
        if admission.clock_restart {
            status |= Status::CLOCK_RESTART;
        }
        if knee.is_none() {
            status |= Status::KNEE_MISSING;
        }
        Ok(Conditioned {
            t_ns: admission.model_ns,
            dt_s,
            first,
            thigh_deg,
            thigh_rate_deg_per_s,
            thigh_cue_rate_deg_per_s,
            knee,
            axial_load_n: input::axial_load_usable(s.axial_load_n),
            status,
        })
    }
}

impl ConditioningState {
    /// Nothing accepted yet, both filters unprimed.
    pub fn new() -> Self {
        Self {
            time: TimeModel::new(),
            thigh: LowPass::default(),
            thigh_rate: LowPass::default(),
            knee: LowPass::default(),
            knee_age_s: 0.0,
        }
    }

    /// Restarts the filters: the next sample primes them again.
    #[inline]
    pub(crate) fn reset_filters(&mut self) {
        self.thigh.reset();
        self.thigh_rate.reset();
        self.knee.reset();
    }
}

impl Default for ConditioningState {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn sample(t_ns: u64, thigh_deg: f64, knee_deg: f64) -> Sample {
        Sample {
            t_ns,
            thigh_deg,
            knee_deg,
            axial_load_n: f64::NAN,
        }
    }

    /// The knee's rate is believed three time constants of its filter
    /// after the filter (re)starts: 47.7 ms at 10 Hz, from the 48th sample
    /// at 1 kHz; a missing knee restarts the wait.
    #[test]
    fn the_knee_is_settled_three_time_constants_after_its_filter_starts() {
        let filter = FilterConfig::default();
        assert_eq!(filter.knee_cutoff_hz, 10.0);
        let c = Conditioning::new(&filter);
        let mut s = ConditioningState::new();
        let mut settled = |k: u64, knee: f64| {
            c.step(&mut s, &sample(k * MS, 0.0, knee))
                .unwrap()
                .knee
                .map(|k| k.settled)
        };
        for k in 0..48 {
            assert_eq!(settled(k, 10.0), Some(false), "{k} ms");
        }
        assert_eq!(settled(48, 10.0), Some(true));
        assert_eq!(settled(49, f64::NAN), None, "missing");
        for k in 50..98 {
            assert_eq!(settled(k, 10.0), Some(false), "{k} ms");
        }
        assert_eq!(settled(98, 10.0), Some(true));
    }

    /// A gap restarts both filters: the first sample after it is taken as
    /// it is (no blend with the samples before the gap), with no rate, and
    /// the knee waits to settle again.
    #[test]
    fn a_gap_restarts_both_filters() {
        let filter = FilterConfig::default();
        let c = Conditioning::new(&filter);
        let mut s = ConditioningState::new();
        for k in 0..100 {
            c.step(&mut s, &sample(k * MS, 0.0, 10.0)).unwrap();
        }
        let after = c.step(&mut s, &sample(300 * MS, 20.0, 30.0)).unwrap();
        assert_ne!(after.status & Status::GAP, 0);
        assert_eq!(after.thigh_deg, 20.0);
        assert_eq!(after.thigh_rate_deg_per_s, 0.0);
        assert_eq!(after.thigh_cue_rate_deg_per_s, 0.0);
        let knee = after.knee.unwrap();
        assert_eq!((knee.angle_deg, knee.rate_deg_per_s), (30.0, 0.0));
        assert!(!knee.settled);
    }

    /// The cue rate follows a steady slope as the prompt rate does, and on
    /// white sensor noise (0.3 deg at 1 kHz) it is far quieter: about
    /// 1.1 deg/s rms against 8 (the field's docs), so at least 5 times.
    #[test]
    fn the_cue_rate_follows_the_slope_and_quiets_the_noise() {
        let filter = FilterConfig::default();
        let c = Conditioning::new(&filter);
        let mut s = ConditioningState::new();
        let mut last = None;
        for k in 0..2000u64 {
            last = Some(
                c.step(&mut s, &sample(k * MS, 0.05 * k as f64, 0.0))
                    .unwrap(),
            );
        }
        let ramp = last.unwrap();
        assert!((ramp.thigh_rate_deg_per_s - 50.0).abs() < 1e-6, "{ramp:?}");
        assert!(
            (ramp.thigh_cue_rate_deg_per_s - 50.0).abs() < 1e-6,
            "{ramp:?}"
        );

        // A deterministic Gaussian-ish noise: the sum of 12 uniforms.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut s = ConditioningState::new();
        let (mut prompt, mut cue, mut n) = (0.0, 0.0, 0.0);
        for k in 0..20_000u64 {
            let noise = 0.3 * ((0..12).map(|_| uniform()).sum::<f64>() - 6.0);
            let o = c.step(&mut s, &sample(k * MS, noise, 0.0)).unwrap();
            if k >= 1000 {
                prompt += o.thigh_rate_deg_per_s * o.thigh_rate_deg_per_s;
                cue += o.thigh_cue_rate_deg_per_s * o.thigh_cue_rate_deg_per_s;
                n += 1.0;
            }
        }
        let (prompt, cue) = ((prompt / n).sqrt(), (cue / n).sqrt());
        assert!(prompt > 5.0 && prompt < 12.0, "prompt {prompt}");
        assert!(cue < prompt / 5.0, "cue {cue}, prompt {prompt}");
    }
}
