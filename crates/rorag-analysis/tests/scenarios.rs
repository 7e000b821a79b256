//! Real-life scenarios on the real walks of `RORAG_DATA_DIR` (skipped with a note when
//! the directory is missing and `CI` is not `true`): stop-and-go and
//! start-from-standing scenarios meet the standing targets in every mode,
//! the default mode restarts without losing a cycle, calibration copes with
//! a recording that starts standing, and the gait state does not make the
//! plain walks worse.

use rorag_analysis::calibrate::{Calibration, Walk, calibrate};
use rorag_analysis::metrics::{
    WARMUP_CYCLES, cycle_metrics, knee_metrics, standing_metrics, time_to_lock_s,
    walking_cycle_metrics,
};
use rorag_analysis::scenario::{self, Scenario, Sway};
use rorag_core::{Config, GaitState, Generator, Output, SyncMode};
use rorag_formats::data::{RealWalk, real_walks};

/// As `rorag evaluate`: calibrate on the first 15 s, score the rest.
const CALIBRATION_S: f64 = 15.0;
const MAX_LAG_S: f64 = 0.3;

fn calibrated(w: &RealWalk) -> Calibration {
    let n = w.t_s.partition_point(|&t| t < CALIBRATION_S);
    calibrate(
        &Walk {
            t_s: &w.t_s[..n],
            thigh_deg: &w.thigh_deg[..n],
            knee_deg: Some(&w.knee_deg[..n]),
        },
        None,
    )
    .expect("the plain walk calibrates")
}

fn run(cfg: &Config, t: &[f64], thigh: &[f64], knee: &[f64]) -> Vec<Output> {
    let mut g = Generator::new(cfg).unwrap();
    rorag_analysis::replay::process_rows(&mut g, t, thigh, Some(knee))
}

fn column(out: &[Output], f: fn(&Output) -> f64) -> Vec<f64> {
    out.iter().map(f).collect()
}

fn standing_scenarios(w: &RealWalk) -> Vec<Scenario> {
    let sway = Sway::default();
    vec![
        scenario::stop_and_go(&w.t_s, &w.thigh_deg, &w.knee_deg, 20.0, 6.0, &sway).unwrap(),
        scenario::start_from_standing(&w.t_s, &w.thigh_deg, &w.knee_deg, 10.0, &sway).unwrap(),
    ]
}

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn standing_targets_hold_on_real_walks_in_every_mode() {
    for w in real_walks() {
        let cal = calibrated(&w);
        for sc in standing_scenarios(&w) {
            for mode in SyncMode::ALL {
                let mut cfg = cal.config();
                cfg.sync.mode = mode;
                let out = run(&cfg, &sc.t_s, &sc.thigh_deg, &sc.knee_deg);
                let name = format!("{} / {} / {}", w.name, sc.name, mode.name());
                let st = standing_metrics(
                    &sc.t_s,
                    &sc.knee_deg,
                    &column(&out, |o| o.knee_ref_deg),
                    &column(&out, |o| o.thigh_ref_deg),
                    &column(&out, |o| o.damper_current_a),
                    &sc.standing,
                    cfg.damper.i_safe_a,
                );
                assert_eq!(st.periods, 1, "{name}");
                // The standing targets (`docs/MODEL.md` §8), from 1 s
                // after the last motion.
                assert!(
                    st.max_knee_deviation_deg <= 10.0,
                    "{name}: knee_ref {:.2} deg off the knee",
                    st.max_knee_deviation_deg
                );
                assert!(
                    st.max_thigh_ref_range_deg <= 10.0,
                    "{name}: thigh_ref range {:.2} deg",
                    st.max_thigh_ref_range_deg
                );
                assert!(
                    st.share_at_safe_current >= 0.95,
                    "{name}: {:.1} % at >= i_safe_a",
                    100.0 * st.share_at_safe_current
                );
                // The walk resumes: the state leaves standing after it.
                let iv = sc.standing[0];
                assert!(
                    out.iter()
                        .zip(&sc.t_s)
                        .any(|(o, &t)| t > iv.next_motion_s && o.gait_state == GaitState::Walking),
                    "{name}: walks again"
                );
            }
        }
    }
}

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn default_mode_restarts_in_sync_without_losing_a_cycle() {
    for w in real_walks() {
        let cal = calibrated(&w);
        let cfg = cal.config();
        let stride = cfg.gait.cycle_time_s;
        for sc in standing_scenarios(&w) {
            let out = run(&cfg, &sc.t_s, &sc.thigh_deg, &sc.knee_deg);
            let thigh_ref = column(&out, |o| o.thigh_ref_deg);
            let name = format!("{} / {}", w.name, sc.name);
            let from = if sc.standing[0].last_motion_s == 0.0 {
                0.0
            } else {
                CALIBRATION_S
            };
            let c = walking_cycle_metrics(&sc.t_s, &sc.thigh_deg, &thigh_ref, &sc.standing, from);
            // (Fukuchi's 1.8 s strides leave few cycles per walking period.)
            assert!(c.wearer_cycles >= 2, "{name}: {} cycles", c.wearer_cycles);
            assert_eq!(c.lost_cycles, 0, "{name}: lost cycles");
            let lock = time_to_lock_s(
                &sc.t_s,
                &sc.thigh_deg,
                &thigh_ref,
                sc.standing[0].next_motion_s,
            )
            .unwrap_or(f64::INFINITY);
            // "In sync from the 3rd stride on": the first stride within 10 %
            // starts no later than the 3rd.
            assert!(
                lock <= 3.0 * stride,
                "{name}: lock {lock:.2} s ({:.1} strides)",
                lock / stride
            );
        }
    }
}

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn calibration_of_a_walk_that_starts_standing_skips_the_stand() {
    for w in real_walks() {
        let plain = calibrated(&w);
        let sc = scenario::start_from_standing(
            &w.t_s,
            &w.thigh_deg,
            &w.knee_deg,
            10.0,
            &Sway::default(),
        )
        .unwrap();
        let n = sc.t_s.partition_point(|&t| t < 30.0);
        let cal = calibrate(
            &Walk {
                t_s: &sc.t_s[..n],
                thigh_deg: &sc.thigh_deg[..n],
                knee_deg: Some(&sc.knee_deg[..n]),
            },
            None,
        )
        .unwrap();
        let name = &w.name;
        assert!(
            (cal.standing_s - 10.0).abs() < 1.0,
            "{name}: {:.2} s standing",
            cal.standing_s
        );
        assert!(cal.strides_used() >= 5);
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        assert!(
            rel(cal.gait.cycle_time_s, plain.gait.cycle_time_s) < 0.03,
            "{name}: T {:.3} vs {:.3}",
            cal.gait.cycle_time_s,
            plain.gait.cycle_time_s
        );
        assert!(
            rel(cal.gait.thigh_amplitude_deg, plain.gait.thigh_amplitude_deg) < 0.05,
            "{name}: At {:.1} vs {:.1}",
            cal.gait.thigh_amplitude_deg,
            plain.gait.thigh_amplitude_deg
        );
    }
}

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn gait_state_does_not_make_the_plain_walks_worse() {
    for w in real_walks() {
        let cal = calibrated(&w);
        for mode in [SyncMode::PhaseLock, SyncMode::Paper] {
            let score = |enabled: bool| {
                let mut cfg = cal.config();
                cfg.sync.mode = mode;
                cfg.gait_state.enabled = enabled;
                let out = run(&cfg, &w.t_s, &w.thigh_deg, &w.knee_deg);
                let c = cycle_metrics(
                    &w.t_s,
                    &w.thigh_deg,
                    &column(&out, |o| o.thigh_ref_deg),
                    CALIBRATION_S,
                    WARMUP_CYCLES,
                );
                let k = knee_metrics(
                    &w.t_s,
                    &w.knee_deg,
                    &column(&out, |o| o.knee_ref_deg),
                    CALIBRATION_S,
                    MAX_LAG_S,
                )
                .unwrap();
                let stood = out
                    .iter()
                    .zip(&w.t_s)
                    .filter(|(o, t)| **t > 3.0 && o.gait_state == GaitState::Standing)
                    .count();
                (c, k, stood)
            };
            let (c_on, k_on, stood) = score(true);
            let (c_off, k_off, _) = score(false);
            let name = format!("{} / {}", w.name, mode.name());
            assert_eq!(stood, 0, "{name}: stood while walking");
            assert!(c_on.lost_cycles <= c_off.lost_cycles, "{name}");
            assert!(
                c_on.reference.rmse <= 1.05 * c_off.reference.rmse + 1e-3,
                "{name}: cycle RMSE {:.4} vs {:.4} s",
                c_on.reference.rmse,
                c_off.reference.rmse
            );
            assert!(
                k_on.rmse_deg <= k_off.rmse_deg + 0.1,
                "{name}: knee RMSE {:.3} vs {:.3} deg",
                k_on.rmse_deg,
                k_off.rmse_deg
            );
        }
    }
}

/// A knee released while its wearer stands is a fall. Every walk is frozen
/// at 24 points of one stride after 20 s (the angles held for 3 s), and in
/// every mode, at every stop:
/// - the damper is never below `i_safe_a` while the knee reference asks for
///   more than 5 deg of flexion over the standing knee, except for a stop
///   with the foot in the air (between a toe-off and the next heel strike of
///   the recording's events), which is held
///   once the thigh has been still for a tenth of a stride
///   (`damper_law::still_hold_s`) plus the settling of the smooth thigh
///   rate the hold cues read (to 5 %: 4.74 time constants, 126 ms at 6 Hz):
///   the wearer puts the foot down no sooner; and a stop in pre-swing (the
///   thigh out of its peak extension, the foot down), where the law has
///   released the knee for the swing while walking, which is held as soon as
///   the stopped thigh's smooth rate shows it, at most 0.96 time constants
///   (25.5 ms at 6 Hz) after the stop, plus a sample;
/// - the run ends standing.
///
/// In the default mode, a stop in mid-stance (the thigh falling through the
/// middle half of its range) keeps the reference from walking on into swing
/// (`gait_state::holds_stance`): it never asks for 20 deg more than the
/// knee, and on every walk the hold is flagged (`Status::STANCE_HOLD`) in
/// at least one of its own mid-stance stops.
/// `x` where `(1 + x) e^-x = fraction` (0 < fraction < 1): the time, in
/// time constants, a critically damped second-order low-pass takes to fall
/// to `fraction` of a step (bisection; the function falls monotonically).
fn decay_time(fraction: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 50.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if (1.0 + mid) * (-mid).exp() > fraction {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn the_decay_time_solves_its_equation() {
    assert!(
        (decay_time(0.75) - 0.9613).abs() < 1e-4,
        "{}",
        decay_time(0.75)
    );
    assert!(
        (decay_time(0.05) - 4.7439).abs() < 1e-4,
        "{}",
        decay_time(0.05)
    );
}

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn a_stop_never_releases_a_loaded_knee_in_any_mode() {
    for w in real_walks() {
        let cal = calibrated(&w);
        let stride = cal.gait.cycle_time_s;
        let dt = w.t_s[1] - w.t_s[0];
        let (lo, hi) = (
            rorag_analysis::signal::percentile(&w.thigh_deg, 5.0).unwrap(),
            rorag_analysis::signal::percentile(&w.thigh_deg, 95.0).unwrap(),
        );
        // The hold cues read the thigh's rate through two first-order
        // low-passes of time constant `tau` (critically damped): after a dead
        // stop from rate `r` it reads `r (1 + x) e^-x`, `x = t / tau`.
        let thigh_tau_s = 1.0 / (2.0 * core::f64::consts::PI * cal.config().filter.thigh_cutoff_hz);
        // A stop with the foot in the air is held once the thigh has been
        // still for a tenth of a stride, from when the smooth rate has
        // settled (to 5 % of the swing's rate).
        let swing_release_s =
            rorag_core::damper_law::still_hold_s(stride) + decay_time(0.05) * thigh_tau_s;
        // Released at pre-swing (the thigh at twice the release rate or
        // more), a knee is held again once the dead-stopped thigh's smooth
        // rate has fallen by half the release rate: to 3/4 of twice it, plus
        // a sample.
        let pre_swing_release_s = decay_time(0.75) * thigh_tau_s + dt;
        let (mut mid_stance_stops, mut held_stops) = (0, 0);
        for k in 0..24 {
            let ts = 20.0 + stride * f64::from(k) / 24.0;
            let i = w.t_s.partition_point(|&t| t < ts);
            let (th, kn) = (w.thigh_deg[i - 1], w.knee_deg[i - 1]);
            let falling = th < w.thigh_deg[i - 2];
            let mid_stance = falling && (th - 0.5 * (lo + hi)).abs() <= 0.25 * (hi - lo);
            // The foot in the air: the recording's last event before the
            // stop is a toe-off.
            let last = |v: &[f64]| {
                v.iter()
                    .copied()
                    .filter(|&e| e <= ts)
                    .fold(f64::MIN, f64::max)
            };
            let in_swing = last(&w.toe_offs_s) > last(&w.heel_strikes_s);
            // Pre-swing: the foot down, the thigh out of its peak extension
            // and still behind the middle of its range.
            let pre_swing = !in_swing && !falling && th < 0.5 * (lo + hi);
            mid_stance_stops += usize::from(mid_stance);
            let mut t = w.t_s[..i].to_vec();
            let (mut thigh, mut knee) = (w.thigh_deg[..i].to_vec(), w.knee_deg[..i].to_vec());
            for j in 1..(3.0 / dt) as usize {
                t.push(ts + j as f64 * dt);
                thigh.push(th);
                knee.push(kn);
            }
            for mode in SyncMode::ALL {
                let mut cfg = cal.config();
                cfg.sync.mode = mode;
                let i_safe = cfg.damper.i_safe_a;
                let out = run(&cfg, &t, &thigh, &knee);
                let name = format!("{} / {} / stop at {ts:.2} s", w.name, mode.name());
                let mut lead = 0.0f64;
                let mut released = 0;
                for (o, &k) in out[i..].iter().zip(&knee[i..]) {
                    let d = o.knee_ref_deg - k;
                    lead = lead.max(d);
                    if d > 5.0 && o.damper_current_a < i_safe {
                        released += 1;
                    }
                }
                let released_s = released as f64 * dt;
                println!(
                    "{name}: knee_ref up to {lead:.1} deg over the knee, released {released_s:.3} s{}",
                    if in_swing { " (foot in the air)" } else { "" }
                );
                assert_eq!(
                    out.last().unwrap().gait_state,
                    GaitState::Standing,
                    "{name}"
                );
                let allowed = if in_swing {
                    swing_release_s
                } else if pre_swing {
                    pre_swing_release_s
                } else {
                    0.0
                };
                assert!(
                    released_s <= allowed + 1e-9,
                    "{name}: the damper let go for {released_s:.3} s (allowed {allowed:.3} s)"
                );
                if mode == SyncMode::PhaseLock && mid_stance {
                    assert!(lead < 20.0, "{name}: knee_ref {lead:.1} deg over the knee");
                    held_stops += usize::from(
                        out.iter()
                            .any(|o| o.status.has(rorag_core::Status::STANCE_HOLD)),
                    );
                }
            }
        }
        assert!(
            mid_stance_stops >= 4,
            "{}: {mid_stance_stops} mid-stance stops",
            w.name
        );
        // The hold acts (and is flagged) on this walk's own mid-stance stops,
        // where the reference would otherwise run ahead of the stopped thigh.
        assert!(
            held_stops >= 1,
            "{}: no mid-stance stop flagged STANCE_HOLD",
            w.name
        );
    }
}

/// The references stay continuous across a stop and the restart after it
/// (docs/MODEL.md §9, "Transitions"): in every mode, no step of `thigh_ref`
/// or `knee_ref` around the gait-state transitions is larger than the
/// largest step either takes while walking (plus a tenth of a degree).
#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn the_references_stay_continuous_across_a_stop_and_a_start() {
    for w in real_walks() {
        let cal = calibrated(&w);
        let sway = Sway::default();
        let sc =
            scenario::stop_and_go(&w.t_s, &w.thigh_deg, &w.knee_deg, 20.0, 6.0, &sway).unwrap();
        for mode in SyncMode::ALL {
            let mut cfg = cal.config();
            cfg.sync.mode = mode;
            let out = run(&cfg, &sc.t_s, &sc.thigh_deg, &sc.knee_deg);
            let step = |k: usize, f: fn(&Output) -> f64| (f(&out[k]) - f(&out[k - 1])).abs();
            let (mut walking, mut switching) = ([0.0f64; 2], [0.0f64; 2]);
            let mut switches = 0;
            for k in 1..out.len() {
                let steps = [step(k, |o| o.thigh_ref_deg), step(k, |o| o.knee_ref_deg)];
                let both_walking = out[k].gait_state == GaitState::Walking
                    && out[k - 1].gait_state == GaitState::Walking;
                let switch = out[k].gait_state != out[k - 1].gait_state;
                switches += usize::from(switch);
                for (i, s) in steps.into_iter().enumerate() {
                    if both_walking && sc.t_s[k] > 15.0 {
                        walking[i] = walking[i].max(s);
                    }
                    if switch {
                        switching[i] = switching[i].max(s);
                    }
                }
            }
            let name = format!("{} / {}", w.name, mode.name());
            assert!(switches >= 2, "{name}: {switches} transitions");
            for (i, which) in ["thigh_ref", "knee_ref"].into_iter().enumerate() {
                println!(
                    "{name}: {which} largest step {:.3} deg at a transition, {:.3} walking",
                    switching[i], walking[i]
                );
                assert!(
                    switching[i] <= walking[i] + 0.1,
                    "{name}: {which} jumps {:.2} deg at a transition (walking at most {:.2})",
                    switching[i],
                    walking[i]
                );
            }
        }
    }
}
