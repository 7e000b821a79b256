//! Closed-loop figures (docs/MODEL.md §8, "Closed loop"): how the knee that
//! the damper current moves ([`crate::closed_loop`]) follows the reference
//! and the wearer, whether it ever gives way under load, and what the
//! current costs. One implementation for `rorag evaluate --plant`, the demo
//! and Python.
//!
//! Strides are cut at the plant's heel strikes (contact onsets); only
//! strides while the generator reports walking count, from `from_s` on.
//!
//! - **delay**: the shift of `knee_plant` against `knee_ref` that maximises
//!   their cross-correlation (positive: the plant's knee is late), within
//!   +-0.3 s; **tracking RMSE**: `knee_plant - knee_ref` as it is, and over
//!   swing only (foot off the ground);
//! - **wearer RMSE**: `knee_plant` against the wearer's recorded knee over
//!   whole strides;
//! - **peak swing flexion error**: per stride, the plant's swing peak minus
//!   the wearer's peak, mean of the absolute values;
//! - **terminal impact**: the knee's speed when it reaches the extension
//!   stop, largest per stride;
//! - **stance flexion**: per stride, the knee's largest flexion while loaded
//!   (the plant bearing weight: the `walk` variant), from heel strike to
//!   pre-swing (where the knee is meant to flex, the body's weight passing
//!   to the other leg over the forefoot; docs/PLANT.md); a **buckle** is a
//!   stance flexion beyond [`BUCKLE_FLEXION_DEG`] (a knee that lands
//!   collapsed included), or a loaded knee still flexing
//!   ([`BUCKLE_RATE_DEG_S`]) [`BUCKLE_TIME_S`] after loading;
//! - **current**: reversals per stride (5 % of `i_max` hysteresis), coil
//!   energy `i_eff^2 R` per stride, share of walking time at `i_max`.

use crate::closed_loop::ClosedLoopRow;
use crate::metrics::current_reversals_per_stride;
use crate::metrics::knee_metrics;
use rorag_core::GaitState;

/// Stance flexion beyond which a stride counts as a buckle, deg.
pub const BUCKLE_FLEXION_DEG: f64 = 25.0;
/// Time after loading at which a loaded knee must have stopped flexing, s.
pub const BUCKLE_TIME_S: f64 = 0.3;
/// Flexion rate that counts as "still flexing", deg/s.
pub const BUCKLE_RATE_DEG_S: f64 = 5.0;
/// Largest delay searched, s.
pub const MAX_DELAY_S: f64 = 0.3;
/// Load fraction above which the leg counts as loaded.
pub const LOADED_FRACTION: f64 = 0.5;

/// The closed-loop figures of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClosedLoopMetrics {
    /// Strides scored.
    pub strides: usize,
    /// Delay of `knee_plant` behind `knee_ref`, s.
    pub delay_s: f64,
    /// RMSE of `knee_plant - knee_ref`, deg.
    pub tracking_rmse_deg: f64,
    /// The same over swing (foot off the ground), deg.
    pub swing_rmse_deg: f64,
    /// RMSE of `knee_plant` against the wearer's knee, deg (NaN without one).
    pub wearer_rmse_deg: f64,
    /// Mean |plant swing peak - wearer swing peak| per stride, deg.
    pub peak_flexion_error_deg: f64,
    /// Median plant swing peak, deg.
    pub plant_peak_flexion_deg: f64,
    /// Median plant swing peak over the strides that did not buckle, deg
    /// (NaN when all did): a collapsed knee's swing is not a swing.
    pub sound_stride_peak_flexion_deg: f64,
    /// Median wearer swing peak, deg.
    pub wearer_peak_flexion_deg: f64,
    /// Largest knee speed at the extension stop, deg/s.
    pub max_impact_deg_s: f64,
    /// Largest stance flexion under load, deg.
    pub max_stance_flexion_deg: f64,
    /// Strides that buckled.
    pub buckles: usize,
    /// Current reversals per stride.
    pub reversals_per_stride: f64,
    /// Coil energy per stride, J.
    pub coil_energy_per_stride_j: f64,
    /// Share of walking samples at `i_max`.
    pub share_at_i_max: f64,
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// What one stride (`rows` from one heel strike to the next) shows.
#[derive(Clone, Copy, Debug)]
struct Stride {
    duration_s: f64,
    stance_flexion_deg: f64,
    buckled: bool,
    plant_peak_deg: f64,
    wearer_peak_deg: f64,
    max_impact_deg_s: f64,
    coil_energy_j: f64,
}

/// The leg bears weight on this row: loaded by the contact timing, the
/// plant has ground (the `walk` variant: the bench carries no weight), and
/// the foot is not yet on its forefoot (pre-swing flexes the knee by
/// design, the weight passing to the other leg).
fn bearing(r: &ClosedLoopRow) -> bool {
    r.load_fraction >= LOADED_FRACTION && r.plant.contact && !r.pre_swing
}

/// The figures of one stride, `rows[a..b]` (`b` the next heel strike).
fn score_stride(rows: &[ClosedLoopRow], a: usize, b: usize, coil_resistance_ohm: f64) -> Stride {
    let stride = &rows[a..b];
    let t0 = stride[0].t_s;
    let mut s = Stride {
        duration_s: rows[b].t_s - t0,
        stance_flexion_deg: 0.0,
        buckled: false,
        plant_peak_deg: f64::NAN,
        wearer_peak_deg: f64::NAN,
        max_impact_deg_s: 0.0,
        coil_energy_j: 0.0,
    };
    for (k, r) in stride.iter().enumerate() {
        let dt = rows[a + k + 1].t_s - r.t_s;
        if bearing(r) {
            // The loaded knee's flexion itself: a knee that lands already
            // collapsed is a buckle too, not a stance that did not move.
            s.stance_flexion_deg = s.stance_flexion_deg.max(r.knee_plant_deg);
            // Still flexing on the sample nearest BUCKLE_TIME_S after loading.
            if (r.t_s - t0 - BUCKLE_TIME_S).abs() <= 0.5 * dt
                && r.knee_plant_rate_deg_s > BUCKLE_RATE_DEG_S
            {
                s.buckled = true;
            }
        } else {
            s.plant_peak_deg = s.plant_peak_deg.max(r.knee_plant_deg);
        }
        s.wearer_peak_deg = s.wearer_peak_deg.max(r.wearer_knee_deg);
        s.max_impact_deg_s = s.max_impact_deg_s.max(r.plant.extension_impact_deg_s);
        s.coil_energy_j += r.plant.effective_current_a.powi(2) * coil_resistance_ohm * dt;
    }
    s.buckled |= s.stance_flexion_deg > BUCKLE_FLEXION_DEG;
    s
}

/// The heel strikes from `from_s` on while walking: the loaded flag rising.
fn heel_strikes(rows: &[ClosedLoopRow], from_s: f64) -> Vec<usize> {
    let loaded = |r: &ClosedLoopRow| r.load_fraction >= LOADED_FRACTION;
    (1..rows.len())
        .filter(|&k| {
            rows[k].t_s >= from_s
                && loaded(&rows[k])
                && !loaded(&rows[k - 1])
                && rows[k].output.gait_state == GaitState::Walking
        })
        .collect()
}

/// The figures of `rows` from `from_s` on (module docs); `i_max_a` is the
/// current range's top, `coil_resistance_ohm` the coil's `R`.
pub fn closed_loop_metrics(
    rows: &[ClosedLoopRow],
    from_s: f64,
    i_max_a: f64,
    coil_resistance_ohm: f64,
) -> ClosedLoopMetrics {
    let walking = |r: &ClosedLoopRow| r.output.gait_state == GaitState::Walking;
    let mut m = ClosedLoopMetrics::default();
    let mut strides = Vec::new();
    let (mut reversal_t, mut reversal_i, mut wearer_errors) = (vec![], vec![], vec![]);
    for w in heel_strikes(rows, from_s).windows(2) {
        if rows[w[0]..w[1]].iter().all(walking) {
            strides.push(score_stride(rows, w[0], w[1], coil_resistance_ohm));
            reversal_t.extend(rows[w[0]..w[1]].iter().map(|r| r.t_s));
            reversal_i.extend(rows[w[0]..w[1]].iter().map(|r| r.output.damper_current_a));
            wearer_errors.extend(
                rows[w[0]..w[1]]
                    .iter()
                    .map(|r| r.knee_plant_deg - r.wearer_knee_deg),
            );
        }
    }
    m.wearer_rmse_deg = rms(wearer_errors.into_iter());
    m.strides = strides.len();
    for s in &strides {
        m.max_stance_flexion_deg = m.max_stance_flexion_deg.max(s.stance_flexion_deg);
        m.max_impact_deg_s = m.max_impact_deg_s.max(s.max_impact_deg_s);
        m.buckles += usize::from(s.buckled);
    }
    let peak_err: Vec<f64> = strides
        .iter()
        .map(|s| (s.plant_peak_deg - s.wearer_peak_deg).abs())
        .filter(|e| e.is_finite())
        .collect();
    m.peak_flexion_error_deg = if peak_err.is_empty() {
        f64::NAN
    } else {
        peak_err.iter().sum::<f64>() / peak_err.len() as f64
    };
    m.plant_peak_flexion_deg = median(strides.iter().map(|s| s.plant_peak_deg).collect());
    m.sound_stride_peak_flexion_deg = median(
        strides
            .iter()
            .filter(|s| !s.buckled)
            .map(|s| s.plant_peak_deg)
            .collect(),
    );
    m.wearer_peak_flexion_deg = median(strides.iter().map(|s| s.wearer_peak_deg).collect());
    if m.strides > 0 {
        let mean_stride = strides.iter().map(|s| s.duration_s).sum::<f64>() / m.strides as f64;
        m.reversals_per_stride =
            current_reversals_per_stride(&reversal_t, &reversal_i, 0.05 * i_max_a, mean_stride);
        m.coil_energy_per_stride_j =
            strides.iter().map(|s| s.coil_energy_j).sum::<f64>() / m.strides as f64;
    }
    whole_record_figures(&mut m, rows, from_s, i_max_a);
    m
}

/// The figures over every walking row from `from_s` on: the RMSEs, the
/// share at `i_max` and the delay.
fn whole_record_figures(
    m: &mut ClosedLoopMetrics,
    rows: &[ClosedLoopRow],
    from_s: f64,
    i_max_a: f64,
) {
    let scored: Vec<&ClosedLoopRow> = rows
        .iter()
        .filter(|r| r.t_s >= from_s && r.output.gait_state == GaitState::Walking)
        .collect();
    let error = |r: &&ClosedLoopRow| r.knee_plant_deg - r.output.knee_ref_deg;
    m.tracking_rmse_deg = rms(scored.iter().map(error));
    m.swing_rmse_deg = rms(scored.iter().filter(|r| r.load_fraction == 0.0).map(error));
    let at_max = scored
        .iter()
        .filter(|r| r.output.damper_current_a >= i_max_a - 1e-9)
        .count();
    m.share_at_i_max = if scored.is_empty() {
        f64::NAN
    } else {
        at_max as f64 / scored.len() as f64
    };
    // Delay: the plant's knee as the "knee", knee_ref as the reference, so a
    // positive lag is the plant late.
    let t: Vec<f64> = scored.iter().map(|r| r.t_s).collect();
    let plant: Vec<f64> = scored.iter().map(|r| r.knee_plant_deg).collect();
    let reference: Vec<f64> = scored.iter().map(|r| r.output.knee_ref_deg).collect();
    m.delay_s = knee_metrics(&t, &reference, &plant, f64::NEG_INFINITY, MAX_DELAY_S)
        .map_or(f64::NAN, |k| k.lag_s);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rorag_core::{Output, Status, SyncMode};
    use rorag_plant::PlantOutput;

    /// Two strides of 1 s at 100 Hz: stance straight (0-0.5 s), pre-swing
    /// (0.5-0.6 s, loaded, the knee bending to 40 deg), swing back to
    /// straight, the knee in swing at `swing_deg` peak.
    fn stride_rows(pre_swing_flag: bool) -> Vec<ClosedLoopRow> {
        (0..300)
            .map(|k| {
                let t = f64::from(k) * 0.01;
                let p = t.fract();
                let (fraction, knee) = if p < 0.5 {
                    (1.0, 0.0)
                } else if p < 0.6 {
                    (1.0 - (p - 0.5) / 0.1 * 0.5, (p - 0.5) / 0.1 * 40.0)
                } else {
                    (
                        0.0,
                        40.0 + 20.0 * ((p - 0.6) / 0.4 * core::f64::consts::PI).sin()
                            - 40.0 * (p - 0.6) / 0.4,
                    )
                };
                ClosedLoopRow {
                    t_s: t,
                    thigh_deg: 0.0,
                    wearer_knee_deg: knee,
                    knee_plant_deg: knee,
                    knee_plant_rate_deg_s: 0.0,
                    axial_load_n: 0.0,
                    load_fraction: fraction,
                    pre_swing: pre_swing_flag && (0.5..0.6).contains(&p),
                    output: Output {
                        t_ns: 0,
                        thigh_ref_deg: 0.0,
                        knee_ref_deg: knee,
                        damper_current_a: 0.0,
                        omega_rad_s: 0.0,
                        thigh_filtered_deg: 0.0,
                        phase_a: false,
                        phase_b: false,
                        mode: SyncMode::PhaseLock,
                        status: Status::default(),
                        gait_state: GaitState::Walking,
                        gait_phase: p,
                    },
                    plant: PlantOutput {
                        contact: fraction > 0.0,
                        ..PlantOutput::default()
                    },
                }
            })
            .collect()
    }

    /// Pre-swing bends the knee by design: flexion there, under the load
    /// that is passing to the other leg, is no buckle. The same flexion
    /// in stance is.
    #[test]
    fn pre_swing_flexion_is_no_buckle() {
        let m = closed_loop_metrics(&stride_rows(true), 0.0, 2.0, 5.0);
        assert_eq!(m.buckles, 0, "{m:?}");
        assert!(m.max_stance_flexion_deg < 1.0, "{m:?}");
        let m = closed_loop_metrics(&stride_rows(false), 0.0, 2.0, 5.0);
        assert!(m.buckles > 0, "{m:?}");
        assert!(m.max_stance_flexion_deg > 25.0, "{m:?}");
    }
}
