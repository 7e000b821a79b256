//! Evaluation metrics of SPEC section 8 (the paper's Table 1 and III-B):
//! gait-cycle-time errors against the wearer, the previous-cycle baseline,
//! lost cycles, and the knee-shape errors with the delay removed.
//!
//! These are the only implementation of the metrics: the CLI, the
//! benchmarks, the tests and the Python bindings all call them.

use alloc::vec::Vec;

use crate::signal::{index_range, percentile};

/// Cycle events skipped at the start of the evaluated part (SPEC 8: 3).
pub const WARMUP_CYCLES: usize = 3;

/// Robust cycle events of a thigh-like signal (SPEC 8): downward crossings of
/// the mid-range level (midway between the 5th and 95th percentiles),
/// interpolated between samples, re-armed only after the signal has risen
/// 15 % of the range above that level. Non-finite samples are skipped.
pub fn cycle_events(t_s: &[f64], x: &[f64]) -> Vec<f64> {
    let mut events = Vec::new();
    let (Some(p5), Some(p95)) = (percentile(x, 5.0), percentile(x, 95.0)) else {
        return events;
    };
    let level = 0.5 * (p5 + p95);
    let rearm = level + 0.15 * (p95 - p5);
    let mut armed = false;
    let mut prev: Option<(f64, f64)> = None;
    for (&t, &v) in t_s.iter().zip(x) {
        if !(t.is_finite() && v.is_finite()) {
            continue;
        }
        if v >= rearm {
            armed = true;
        }
        if let Some((t0, v0)) = prev
            && armed
            && v0 >= level
            && v < level
        {
            events.push(t0 + (v0 - level) / (v0 - v) * (t - t0));
            armed = false;
        }
        prev = Some((t, v));
    }
    events
}

/// Summary statistics of signed errors, seconds or degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Number of errors.
    pub count: usize,
    /// Root mean square.
    pub rmse: f64,
    /// Largest magnitude.
    pub max_abs: f64,
    /// Sum of the signed errors.
    pub cumulative: f64,
}

impl ErrorStats {
    /// Statistics of `errors` (all finite by construction).
    pub fn of(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return Self::default();
        }
        let sq: f64 = errors.iter().map(|e| e * e).sum();
        Self {
            count: errors.len(),
            rmse: libm::sqrt(sq / errors.len() as f64),
            max_abs: errors
                .iter()
                .fold(0.0, |m, e| if e.abs() > m { e.abs() } else { m }),
            cumulative: errors.iter().sum(),
        }
    }
}

/// Gait-cycle-time comparison of a reference against the wearer (SPEC 8).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CycleMetrics {
    /// Reference cycle time minus wearer cycle time, over the paired cycles.
    pub reference: ErrorStats,
    /// The previous-cycle baseline from the wearer's own cycles:
    /// `T[i-1] - T[i]`, over the same cycles.
    pub baseline: ErrorStats,
    /// Wearer cycles evaluated (after the warm-up).
    pub wearer_cycles: usize,
    /// Wearer cycles with no reference cycle within half a cycle.
    pub lost_cycles: usize,
    /// The per-cycle errors (reference - wearer), seconds, in time order.
    pub errors_s: Vec<f64>,
    /// Start times of the evaluated wearer cycles, seconds.
    pub cycle_start_s: Vec<f64>,
}

/// Cycle-time metrics of `reference` against `wearer` (both thigh-like,
/// sampled at `t_s`), over the part from `from_s` on, skipping the first
/// `warmup` wearer cycles of that part.
pub fn cycle_metrics(
    t_s: &[f64],
    wearer: &[f64],
    reference: &[f64],
    from_s: f64,
    warmup: usize,
) -> CycleMetrics {
    let (lo, _) = index_range(t_s, from_s, f64::INFINITY);
    let w = cycle_events(&t_s[lo..], &wearer[lo..wearer.len().min(t_s.len())]);
    let r = cycle_events(&t_s[lo..], &reference[lo..reference.len().min(t_s.len())]);
    cycle_metrics_from_events(&w, &r, warmup)
}

/// Cycle-time metrics from already detected events (seconds).
pub fn cycle_metrics_from_events(w: &[f64], r: &[f64], warmup: usize) -> CycleMetrics {
    let mut m = CycleMetrics::default();
    let mut errors = Vec::new();
    let mut baseline = Vec::new();
    for i in warmup.max(1)..w.len().saturating_sub(1) {
        let cycle = w[i + 1] - w[i];
        m.wearer_cycles += 1;
        let j = nearest(r, w[i]);
        match j {
            Some(j) if j + 1 < r.len() && (r[j] - w[i]).abs() <= 0.5 * cycle => {
                errors.push((r[j + 1] - r[j]) - cycle);
                baseline.push((w[i] - w[i - 1]) - cycle);
                m.cycle_start_s.push(w[i]);
            }
            _ => m.lost_cycles += 1,
        }
    }
    m.reference = ErrorStats::of(&errors);
    m.baseline = ErrorStats::of(&baseline);
    m.errors_s = errors;
    m
}

fn nearest(events: &[f64], t: f64) -> Option<usize> {
    if events.is_empty() {
        return None;
    }
    let i = events.partition_point(|&e| e < t);
    let mut best = if i < events.len() {
        i
    } else {
        events.len() - 1
    };
    if i > 0 && (t - events[i - 1]).abs() <= (events[best] - t).abs() {
        best = i - 1;
    }
    Some(best)
}

/// Knee-shape comparison (SPEC 8).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KneeMetrics {
    /// RMSE with the delay removed, degrees.
    pub rmse_deg: f64,
    /// Largest |error| with the delay removed, degrees.
    pub max_abs_deg: f64,
    /// Largest |error| in percent of the wearer's knee range.
    pub max_relative_pct: f64,
    /// Constant delay removed, seconds; positive when the reference lags.
    pub lag_s: f64,
    /// Samples compared.
    pub samples: usize,
    /// The best delay is the edge of the `+-max_lag_s` search (and the
    /// search was not empty): the true delay may be larger, the errors
    /// are then overstated.
    pub lag_at_limit: bool,
}

/// Knee errors of `reference` against `knee` over the part from `from_s` on.
/// The samples are taken as uniformly spaced at their median interval; the
/// delay is the shift within `+-max_lag_s` that maximizes the
/// cross-correlation of the mean-removed signals. Pairs with a non-finite
/// value are skipped. `None` when fewer than 10 pairs remain.
pub fn knee_metrics(
    t_s: &[f64],
    knee: &[f64],
    reference: &[f64],
    from_s: f64,
    max_lag_s: f64,
) -> Option<KneeMetrics> {
    let n = t_s.len().min(knee.len()).min(reference.len());
    let (lo, _) = index_range(&t_s[..n], from_s, f64::INFINITY);
    let (k, r) = (&knee[lo..n], &reference[lo..n]);
    if k.len() < 10 {
        return None;
    }
    let dts: Vec<f64> = t_s[lo..n].windows(2).map(|w| w[1] - w[0]).collect();
    let dt = percentile(&dts, 50.0)?;
    if !(dt > 0.0) {
        return None;
    }
    // Never search beyond the signal (a tiny dt or a huge lag would
    // otherwise loop for ever).
    let max_shift = libm::round((max_lag_s / dt).clamp(0.0, k.len() as f64)) as isize;
    let mean = |v: &[f64]| {
        let (s, c) = v
            .iter()
            .filter(|x| x.is_finite())
            .fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
        if c == 0 { 0.0 } else { s / c as f64 }
    };
    let (mk, mr) = (mean(k), mean(r));
    let len = k.len() as isize;
    let mut best = (f64::NEG_INFINITY, 0isize);
    for shift in -max_shift..=max_shift {
        let mut acc = 0.0;
        let mut count = 0usize;
        for i in 0..len {
            let j = i + shift;
            if j < 0 || j >= len {
                continue;
            }
            let (a, b) = (k[i as usize], r[j as usize]);
            if a.is_finite() && b.is_finite() {
                acc += (a - mk) * (b - mr);
                count += 1;
            }
        }
        if count > 0 {
            let c = acc / count as f64;
            if c > best.0 {
                best = (c, shift);
            }
        }
    }
    let shift = best.1;
    let mut errors = Vec::new();
    let (mut kmin, mut kmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..len {
        let j = i + shift;
        if j < 0 || j >= len {
            continue;
        }
        let (a, b) = (k[i as usize], r[j as usize]);
        if a.is_finite() && b.is_finite() {
            errors.push(b - a);
            kmin = kmin.min(a);
            kmax = kmax.max(a);
        }
    }
    if errors.len() < 10 {
        return None;
    }
    let stats = ErrorStats::of(&errors);
    let range = kmax - kmin;
    Some(KneeMetrics {
        rmse_deg: stats.rmse,
        max_abs_deg: stats.max_abs,
        max_relative_pct: if range > 0.0 {
            100.0 * stats.max_abs / range
        } else {
            f64::INFINITY
        },
        lag_s: shift as f64 * dt,
        samples: errors.len(),
        lag_at_limit: max_shift > 0 && shift.abs() == max_shift,
    })
}

/// Standing periods are scored from this long after the last stepping
/// motion (SPEC 8), seconds.
pub const STANDING_SETTLE_S: f64 = 1.0;

/// Standing figures of SPEC 8 over the standing periods of a scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StandingMetrics {
    /// Standing periods scored (those with at least one sample).
    pub periods: usize,
    /// Samples scored.
    pub samples: usize,
    /// Largest `|knee_ref - knee|`, degrees (samples with a finite knee).
    pub max_knee_deviation_deg: f64,
    /// Largest range (max - min) of `thigh_ref` within one period, degrees.
    pub max_thigh_ref_range_deg: f64,
    /// Share of the samples with damper current `>= i_safe_a`, 0..1.
    pub share_at_safe_current: f64,
}

/// Standing metrics (SPEC 8): over each `(last_motion_s, next_motion_s)`
/// interval, the samples from `last_motion_s + STANDING_SETTLE_S` to
/// `next_motion_s` (exclusive). Columns of equal length (extra entries
/// ignored); `knee` may hold NaN (skipped for the deviation).
pub fn standing_metrics(
    t_s: &[f64],
    knee: &[f64],
    knee_ref: &[f64],
    thigh_ref: &[f64],
    current_a: &[f64],
    intervals: &[crate::scenario::StandingInterval],
    i_safe_a: f64,
) -> StandingMetrics {
    let n = t_s
        .len()
        .min(knee_ref.len())
        .min(thigh_ref.len())
        .min(current_a.len());
    let mut m = StandingMetrics::default();
    let mut at_safe = 0usize;
    for iv in intervals {
        let (lo, hi) = index_range(
            &t_s[..n],
            iv.last_motion_s + STANDING_SETTLE_S,
            iv.next_motion_s,
        );
        if hi <= lo {
            continue;
        }
        m.periods += 1;
        let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in lo..hi {
            m.samples += 1;
            if let Some(&k) = knee.get(i)
                && k.is_finite()
            {
                m.max_knee_deviation_deg = m.max_knee_deviation_deg.max((knee_ref[i] - k).abs());
            }
            tmin = tmin.min(thigh_ref[i]);
            tmax = tmax.max(thigh_ref[i]);
            if current_a[i] >= i_safe_a {
                at_safe += 1;
            }
        }
        m.max_thigh_ref_range_deg = m.max_thigh_ref_range_deg.max(tmax - tmin);
    }
    if m.samples > 0 {
        m.share_at_safe_current = at_safe as f64 / m.samples as f64;
    }
    m
}

/// Time from the first motion after standing (`restart_s`) to the start of
/// the first wearer stride whose reference cycle time is within 10 % of the
/// stride's (SPEC 8), seconds; `None` if no stride after `restart_s` gets
/// there. Cycle events as [`cycle_events`] over the whole signals.
pub fn time_to_lock_s(
    t_s: &[f64],
    wearer: &[f64],
    reference: &[f64],
    restart_s: f64,
) -> Option<f64> {
    let w = cycle_events(t_s, wearer);
    let r = cycle_events(t_s, reference);
    for i in 0..w.len().saturating_sub(1) {
        if w[i] < restart_s {
            continue;
        }
        let cycle = w[i + 1] - w[i];
        if let Some(j) = nearest(&r, w[i])
            && j + 1 < r.len()
            && (r[j] - w[i]).abs() <= 0.5 * cycle
            && ((r[j + 1] - r[j]) - cycle).abs() <= 0.1 * cycle
        {
            return Some(w[i] - restart_s);
        }
    }
    None
}

/// Cycle metrics of the walking periods only (SPEC 8: each walking period
/// from its 3rd stride): the wearer's cycle events inside each period
/// between the `standing` intervals, the first `WARMUP_CYCLES - 1` of each
/// skipped (the metric's own pairing needs one event before), paired with
/// the reference's events over the whole signal; the periods' errors pooled.
pub fn walking_cycle_metrics(
    t_s: &[f64],
    wearer: &[f64],
    reference: &[f64],
    standing: &[crate::scenario::StandingInterval],
    from_s: f64,
) -> CycleMetrics {
    let w = cycle_events(t_s, wearer);
    let r = cycle_events(t_s, reference);
    let mut bounds: Vec<(f64, f64)> = Vec::new();
    let mut start = from_s;
    for iv in standing {
        if iv.last_motion_s > start {
            bounds.push((start, iv.last_motion_s));
        }
        start = start.max(iv.next_motion_s);
    }
    bounds.push((start, f64::INFINITY));
    let mut all = CycleMetrics::default();
    for (a, b) in bounds {
        // A stride must end inside the period too.
        let part: Vec<f64> = w.iter().copied().filter(|&e| e >= a && e <= b).collect();
        let m = cycle_metrics_from_events(&part, &r, WARMUP_CYCLES - 1);
        all.wearer_cycles += m.wearer_cycles;
        all.lost_cycles += m.lost_cycles;
        all.errors_s.extend_from_slice(&m.errors_s);
        all.cycle_start_s.extend_from_slice(&m.cycle_start_s);
    }
    // The previous-cycle baseline over the same cycles.
    let mut baseline = Vec::new();
    for &s in &all.cycle_start_s {
        let i = w.partition_point(|&e| e < s);
        if i >= 1 && i + 1 < w.len() {
            baseline.push((w[i] - w[i - 1]) - (w[i + 1] - w[i]));
        }
    }
    all.reference = ErrorStats::of(&all.errors_s);
    all.baseline = ErrorStats::of(&baseline);
    all
}

/// Damper-current reversals per stride: direction changes of `current_a`
/// counted with a hysteresis of `min_swing_a` (a reversal counts once the
/// current has moved `min_swing_a` back from its last extreme, so noise
/// below that does not count), divided by the strides in the record
/// (`duration / stride_s`). The chatter figure of issue 9.
pub fn current_reversals_per_stride(
    t_s: &[f64],
    current_a: &[f64],
    min_swing_a: f64,
    stride_s: f64,
) -> f64 {
    let n = t_s.len().min(current_a.len());
    if n < 2 || !(stride_s > 0.0) {
        return 0.0;
    }
    let mut reversals = 0usize;
    let mut extreme = current_a[0];
    // 0: unknown, 1: rising, -1: falling.
    let mut dir = 0i8;
    for &c in &current_a[1..n] {
        if !c.is_finite() {
            continue;
        }
        match dir {
            1 if c > extreme => extreme = c,
            1 if extreme - c >= min_swing_a => {
                reversals += 1;
                dir = -1;
                extreme = c;
            }
            -1 if c < extreme => extreme = c,
            -1 if c - extreme >= min_swing_a => {
                reversals += 1;
                dir = 1;
                extreme = c;
            }
            0 if (c - extreme).abs() >= min_swing_a => {
                dir = if c > extreme { 1 } else { -1 };
                extreme = c;
            }
            _ => {}
        }
    }
    let strides = (t_s[n - 1] - t_s[0]) / stride_s;
    if strides > 0.0 {
        reversals as f64 / strides
    } else {
        0.0
    }
}

/// Gait-phase accuracy against heel-strike events (SPEC 8, "Gait phase").
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GaitPhaseMetrics {
    /// RMS error, percent of the cycle, after removing `offset_cycles`.
    pub rms_pct: f64,
    /// Largest |error|, percent of the cycle, after removing the offset.
    pub max_abs_pct: f64,
    /// Mean circular offset removed (estimate - truth), cycles in `(-0.5, 0.5]`.
    pub offset_cycles: f64,
    /// Strides scored.
    pub strides: usize,
    /// Strides skipped as implausible (a missed or spurious heel strike).
    pub skipped_strides: usize,
    /// Samples scored.
    pub samples: usize,
}

/// Relative tolerance of a plausible stride around the median of its
/// neighbourhood: the bad-stride rule of calibration (30 %), so that a missed
/// heel strike (a "stride" of twice the length) or a spurious one (about
/// half) is never scored.
pub const STRIDE_TOLERANCE: f64 = 0.3;

/// Gait-phase error of `phase` (0..1 per stride, 0 at heel strike; one value
/// per `t_s`, non-finite values skipped) against the phase that runs
/// linearly from 0 to 1 between consecutive `heel_strikes_s` (SPEC 8), over
/// the samples from `from_s` on.
///
/// A stride `[h_i, h_i+1)` is scored when its length is within
/// `[CYCLE_TIME_MIN_S, CYCLE_TIME_MAX_S]` and within [`STRIDE_TOLERANCE`]
/// of the median of the (up to) five strides centred on it. Errors are
/// wrapped to half a cycle, `e = wrap(estimate - truth)`; the mean circular
/// offset `atan2(mean sin 2 pi e, mean cos 2 pi e) / 2 pi` is removed before
/// the RMS. `None` when no sample can be scored.
pub fn gait_phase_metrics(
    t_s: &[f64],
    phase: &[f64],
    heel_strikes_s: &[f64],
    from_s: f64,
) -> Option<GaitPhaseMetrics> {
    use crate::params::{CYCLE_TIME_MAX_S, CYCLE_TIME_MIN_S};
    let n = t_s.len().min(phase.len());
    let h: Vec<f64> = heel_strikes_s
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    let strides: Vec<f64> = h.windows(2).map(|w| w[1] - w[0]).collect();
    let mut m = GaitPhaseMetrics::default();
    let mut errors = Vec::new();
    let wrap = |x: f64| x - libm::round(x);
    for (i, &len) in strides.iter().enumerate() {
        let (a, b) = (h[i], h[i + 1]);
        if b <= from_s {
            continue;
        }
        let lo = i.saturating_sub(2);
        let hi = (i + 3).min(strides.len());
        let local = crate::signal::median(&strides[lo..hi]).unwrap_or(len);
        let plausible = (CYCLE_TIME_MIN_S..=CYCLE_TIME_MAX_S).contains(&len)
            && (len - local).abs() <= STRIDE_TOLERANCE * local;
        if !plausible {
            m.skipped_strides += 1;
            continue;
        }
        let (i0, i1) = index_range(&t_s[..n], a.max(from_s), b);
        let before = errors.len();
        for k in i0..i1 {
            let p = phase[k];
            if p.is_finite() {
                errors.push(wrap(p - (t_s[k] - a) / len));
            }
        }
        if errors.len() > before {
            m.strides += 1;
        }
    }
    if errors.is_empty() {
        return None;
    }
    let tau = 2.0 * core::f64::consts::PI;
    let (s, c) = errors.iter().fold((0.0, 0.0), |(s, c), e| {
        (s + libm::sin(tau * e), c + libm::cos(tau * e))
    });
    let offset = libm::atan2(s, c) / tau;
    let centred: Vec<f64> = errors.iter().map(|e| 100.0 * wrap(e - offset)).collect();
    let stats = ErrorStats::of(&centred);
    m.rms_pct = stats.rmse;
    m.max_abs_pct = stats.max_abs;
    m.offset_cycles = offset;
    m.samples = centred.len();
    Some(m)
}

#[cfg(test)]
mod gait_tests {
    use super::*;
    use crate::scenario::StandingInterval;

    #[test]
    fn knee_lag_at_the_search_limit_is_flagged() {
        let t: Vec<f64> = (0..4000).map(|k| k as f64 * 0.005).collect();
        let wave = |d: f64| -> Vec<f64> {
            t.iter()
                .map(|&t| 30.0 + 30.0 * libm::sin(2.0 * core::f64::consts::PI * (t - d) / 1.1))
                .collect()
        };
        let (knee, late) = (wave(0.0), wave(0.2));
        let found = knee_metrics(&t, &knee, &late, 0.0, 0.3).expect("scored");
        assert!(
            (found.lag_s - 0.2).abs() < 1e-9 && !found.lag_at_limit,
            "{found:?}"
        );
        let capped = knee_metrics(&t, &knee, &late, 0.0, 0.05).expect("scored");
        assert!(
            (capped.lag_s - 0.05).abs() < 1e-9 && capped.lag_at_limit,
            "{capped:?}"
        );
        let none = knee_metrics(&t, &knee, &late, 0.0, 0.0).expect("scored");
        assert!(!none.lag_at_limit, "no search, no limit: {none:?}");
    }

    #[test]
    fn reversals_count_with_hysteresis() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.001).collect();
        // A square wave 0 <-> 2 A every 10 ms: 100 edges per second.
        let c: Vec<f64> = (0..1000)
            .map(|k| if (k / 10) % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        let r = current_reversals_per_stride(&t, &c, 0.1, 1.0);
        assert!((r - 98.0).abs() <= 2.0, "{r}");
        // Noise below the hysteresis does not count.
        let small: Vec<f64> = c.iter().map(|x| 1.0 + 0.01 * x).collect();
        assert_eq!(current_reversals_per_stride(&t, &small, 0.1, 1.0), 0.0);
    }

    #[test]
    fn standing_metrics_score_from_one_second_after_the_stop() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        let knee: Vec<f64> = (0..1000).map(|_| 5.0).collect();
        // The reference is off by 30 deg for the first second of the stand
        // (not scored), then by 2 deg.
        let knee_ref: Vec<f64> = t
            .iter()
            .map(|&t| if (2.0..3.0).contains(&t) { 35.0 } else { 7.0 })
            .collect();
        let thigh_ref: Vec<f64> = t
            .iter()
            .map(|&t| if t >= 3.0 { 1.0 } else { 30.0 * t })
            .collect();
        let current: Vec<f64> = t
            .iter()
            .map(|&t| if t >= 9.0 { 0.0 } else { 1.5 })
            .collect();
        let iv = [StandingInterval {
            last_motion_s: 2.0,
            next_motion_s: 8.0,
        }];
        let m = standing_metrics(&t, &knee, &knee_ref, &thigh_ref, &current, &iv, 1.0);
        assert_eq!(m.periods, 1);
        assert_eq!(m.samples, 500);
        assert!((m.max_knee_deviation_deg - 2.0).abs() < 1e-12);
        assert_eq!(m.max_thigh_ref_range_deg, 0.0);
        assert_eq!(m.share_at_safe_current, 1.0);
    }
}
