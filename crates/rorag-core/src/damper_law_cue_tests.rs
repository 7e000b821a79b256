//! Unit tests of `damper_law.rs`: the support cues and the swing-flexion
//! stop at their exact boundaries, judged by the current the `rorag` law
//! commands (a held knee at rest gets `loaded_current_a`, a released one at
//! rest none).

use super::*;

/// The `rorag` law's current for `x` with a knee at rest (no tracking, no
/// stop current: only the support decides), and whether the leg is loaded.
fn at_rest_current(cfg: &DamperConfig, s: &mut LawState, x: &LawInput) -> (f64, bool) {
    let (m, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
    let x = LawInput {
        knee_rate_deg_s: 0.0,
        knee_ref_rate_deg_s: 0.0,
        ..*x
    };
    let i = law_current_a(cfg, &m, &g, s, &x);
    (i, s.loaded)
}

/// A thigh behind its swing centre (10 deg) with flag `A` still in stance:
/// only the pre-swing cue releases it, only the stopping cue holds it again.
fn behind(p: f64, rate: f64) -> LawInput {
    LawInput {
        thigh_deg: -10.0,
        wearer_in_stance: true,
        ..input(p, rate, f64::NAN)
    }
}

/// Held at `0.5` with a still thigh, then released at `0.51` by a thigh at
/// `rate` (more than twice the release rate, 4 deg/s): the state after the
/// release, its current checked.
fn released_at(cfg: &DamperConfig, rate: f64) -> LawState {
    let mut s = LawState::default();
    assert_eq!(
        at_rest_current(cfg, &mut s, &behind(0.5, 0.0)),
        (cfg.loaded_current_a(), true)
    );
    assert_eq!(
        at_rest_current(cfg, &mut s, &behind(0.51, rate)),
        (cfg.i_min_a, false),
        "released at {rate} deg/s"
    );
    s
}

#[test]
fn the_pre_swing_window_is_closed_at_exactly_mid_swing() {
    let cfg = DamperConfig::default();
    let mut s = LawState {
        last_phase: PRE_SWING_END_PHASE - 0.005,
        ..LawState::default()
    };
    let x = LawInput {
        wearer_in_stance: false,
        ..behind(PRE_SWING_END_PHASE, 50.0)
    };
    assert_eq!(
        at_rest_current(&cfg, &mut s, &x),
        (cfg.loaded_current_a(), true),
        "a thigh swinging forward at exactly PRE_SWING_END_PHASE"
    );
}

#[test]
fn a_slowing_thigh_at_exactly_its_swing_centre_is_walking_on() {
    let cfg = DamperConfig::default();
    let mut s = released_at(&cfg, 30.0);
    // Slower by 10 deg/s, far more than half the release rate.
    let x = LawInput {
        thigh_deg: 10.0,
        ..behind(0.52, 20.0)
    };
    assert_eq!(x.thigh_deg, x.thigh_centre_deg);
    assert_eq!(
        at_rest_current(&cfg, &mut s, &x),
        (cfg.i_min_a, false),
        "at the centre: no stop"
    );
}

#[test]
fn a_thigh_slower_by_exactly_half_the_release_rate_is_noise() {
    let cfg = DamperConfig::default();
    let mut s = released_at(&cfg, 30.0);
    // 30 - 0.5 * 4 = 28 exactly; above 2.5 times the release rate (10).
    assert_eq!(
        at_rest_current(&cfg, &mut s, &behind(0.52, 28.0)),
        (cfg.i_min_a, false)
    );
    assert_eq!(
        at_rest_current(&cfg, &mut s, &behind(0.53, 27.9)),
        (cfg.loaded_current_a(), true),
        "slower by more: a stop"
    );
}

#[test]
fn a_just_released_thigh_slowing_at_exactly_two_and_a_half_times_the_rate_is_no_stop() {
    let cfg = DamperConfig::default();
    let mut s = released_at(&cfg, 10.5);
    // Slowing from 10.5 to exactly 2.5 * 4 = 10 (by less than half the
    // release rate): not "slowing while still slow".
    assert_eq!(
        at_rest_current(&cfg, &mut s, &behind(0.52, 10.0)),
        (cfg.i_min_a, false)
    );
    assert_eq!(
        at_rest_current(&cfg, &mut s, &behind(0.53, 9.9)),
        (cfg.loaded_current_a(), true),
        "under it and slowing: a stop"
    );
}

/// With no lag to cover (a lookahead of 0) and no room left, the stop asks
/// for all the current, though the energy is far below the off-state
/// resistance for a knee this slow.
#[test]
fn the_stop_with_no_room_and_no_lag_asks_for_all_the_current() {
    let m = crate::mr_damper::BinghamModel::default();
    let g = TrackingGains {
        lookahead_s: 0.0,
        ..tracking_gains(0.015, 10.0)
    };
    let shank = ShankModel {
        moment_kg_m: 0.0,
        ..ShankModel::of(&DamperConfig::default())
    };
    let x = LawInput {
        knee_deg: 30.0,
        knee_peak_deg: 30.0,
        knee_rate_deg_s: 3.0,
        ..input(0.7, 0.0, f64::NAN)
    };
    assert_eq!(stop_current_a(&m, &shank, &g, &x), m.max_current_a);
    // A hair of room: the energy over it, which the off-state damper
    // already resists.
    let x = LawInput {
        knee_peak_deg: 31.0,
        ..x
    };
    assert_eq!(stop_current_a(&m, &shank, &g, &x), 0.0);
}

/// The release cues read the prompt (first-order) thigh rate, the hold cues
/// the smooth one: a pre-swing release comes as soon as the prompt rate is
/// past twice the release rate, whatever the smooth rate says; and a
/// released thigh whose prompt rate drops (noise, or a dip the smooth rate
/// does not see) walks on, while the smooth rate slowing holds the knee.
#[test]
fn the_release_cues_read_the_prompt_rate_and_the_hold_cues_the_smooth_one() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    assert!(update_support(&cfg, &mut s, &behind(0.5, 0.0)));
    let prompt_only = LawInput {
        thigh_rate_smooth_deg_s: 0.0,
        ..behind(0.51, 30.0)
    };
    assert!(!update_support(&cfg, &mut s, &prompt_only), "released");
    // The smooth rate catches up and keeps rising.
    for (k, smooth) in [5.0, 10.0, 20.0, 30.0].into_iter().enumerate() {
        let x = LawInput {
            thigh_rate_smooth_deg_s: smooth,
            ..behind(0.52 + 0.001 * k as f64, 30.0)
        };
        assert!(!update_support(&cfg, &mut s, &x), "swinging on at {smooth}");
    }
    // The prompt rate collapses (a noise spike): still walking on.
    let dip = LawInput {
        thigh_rate_smooth_deg_s: 31.0,
        ..behind(0.53, 0.0)
    };
    assert!(!update_support(&cfg, &mut s, &dip), "a prompt-rate dip");
    // The smooth rate slows by more than half the release rate (2 deg/s):
    // a stop.
    let stop = LawInput {
        thigh_rate_smooth_deg_s: 28.0,
        ..behind(0.54, 40.0)
    };
    assert!(
        update_support(&cfg, &mut s, &stop),
        "held on the smooth rate"
    );
}

/// With a load cell, the weight leaving the leg releases the knee at the
/// thigh's peak extension, before the thigh swings forward: the knee's
/// pre-swing flexion. Not while the thigh still moves back (the landing cue
/// would hold it again at once), nor before the release phase, nor after a
/// stop.
#[test]
fn the_cell_releases_the_knee_once_the_weight_leaves_at_the_thigh_reversal() {
    let cfg = DamperConfig::default();
    let weight = 750.0;
    let mut s = LawState::default();
    assert_eq!(
        at_rest_current(&cfg, &mut s, &input(0.2, -60.0, 1.1 * weight)),
        (cfg.loaded_current_a(), true),
        "stance"
    );
    assert!(
        at_rest_current(&cfg, &mut s, &input(0.25, -1.0, 0.8 * weight)).1,
        "mid-stance: before the release phase"
    );
    assert!(
        at_rest_current(&cfg, &mut s, &input(0.45, -30.0, 0.8 * weight)).1,
        "the thigh still moving back"
    );
    assert!(
        at_rest_current(&cfg, &mut s, &input(0.47, -1.0, 0.995 * weight)).1,
        "within 10 % of the stance peak: the weight still on"
    );
    assert_eq!(
        at_rest_current(&cfg, &mut s, &input(0.5, -1.0, 0.8 * weight)),
        (0.0, false),
        "at the reversal, the weight leaving"
    );
    assert!(s.pre_swing_release, "the cell still reads load");
    // A release cue, it reads the prompt rate: the smooth one, a filter lag
    // behind, may still read the thigh moving back, and neither releases
    // then nor holds again the knee so released.
    let mut s = LawState::default();
    at_rest_current(&cfg, &mut s, &input(0.2, -60.0, weight));
    let lagging = |p: f64, load: f64| LawInput {
        thigh_rate_smooth_deg_s: -30.0,
        ..input(p, -1.0, load)
    };
    assert_eq!(
        at_rest_current(&cfg, &mut s, &lagging(0.5, 0.8 * weight)),
        (0.0, false),
        "released on the prompt rate"
    );
    assert!(
        !at_rest_current(&cfg, &mut s, &lagging(0.505, 0.7 * weight)).1,
        "not held again while the smooth rate lags"
    );
    // Both rates reading the thigh moving back: the swing is over.
    assert!(
        at_rest_current(&cfg, &mut s, &input(0.51, -30.0, 0.7 * weight)).1,
        "the thigh moving back on both rates"
    );
    let mut s = LawState::default();
    at_rest_current(&cfg, &mut s, &input(0.2, -60.0, weight));
    let prompt_back = LawInput {
        thigh_rate_smooth_deg_s: -1.0,
        ..input(0.5, -30.0, 0.8 * weight)
    };
    assert!(
        at_rest_current(&cfg, &mut s, &prompt_back).1,
        "the prompt rate still moving back: not yet"
    );
    // The peak is the stance's own: a lighter next stance is measured
    // against its own peak.
    let mut s = LawState::default();
    at_rest_current(&cfg, &mut s, &input(0.2, -60.0, 0.0));
    assert!(!s.loaded, "toe-off");
    at_rest_current(&cfg, &mut s, &input(0.02, -60.0, 400.0));
    assert!(s.loaded, "the next loading");
    assert_eq!(s.stance_load_peak_n, 400.0);
    assert!(
        !at_rest_current(&cfg, &mut s, &input(0.5, 0.0, 350.0)).1,
        "under 90 % of 400 N"
    );
    // A stop holds the knee until the next heel strike.
    let mut s = LawState {
        stopped: true,
        ..LawState::default()
    };
    at_rest_current(&cfg, &mut s, &input(0.2, 0.0, weight));
    assert!(at_rest_current(&cfg, &mut s, &input(0.5, 0.0, 0.6 * weight)).1);
}

/// From terminal swing through loading response a knee at rest low in its
/// swing is held before the cell reads the weight (it lands as straight as
/// it got); one at rest high in its swing is not (held there, it would land
/// flexed, and the yield torque would keep it from extending).
#[test]
fn a_landing_knee_is_held_only_low_in_its_swing() {
    let cfg = DamperConfig::default();
    let released = || LawState {
        loaded: false,
        stance_load_peak_n: 750.0,
        ..LawState::default()
    };
    let at = |p: f64, knee: f64| LawInput {
        knee_deg: knee,
        ..input(p, 100.0, 0.0)
    };
    let held = (cfg.loaded_current_a(), false);
    assert_eq!(
        at_rest_current(&cfg, &mut released(), &at(0.8, 10.0)),
        (0.0, false),
        "mid-swing"
    );
    assert_eq!(
        at_rest_current(&cfg, &mut released(), &at(0.9, 10.0)),
        held,
        "terminal swing"
    );
    assert_eq!(
        at_rest_current(&cfg, &mut released(), &at(0.05, 10.0)),
        held,
        "loading response"
    );
    assert_eq!(
        at_rest_current(&cfg, &mut released(), &at(0.15, 10.0)),
        (0.0, false),
        "after loading response, the cell decides"
    );
    assert_eq!(
        at_rest_current(&cfg, &mut released(), &at(0.9, 40.0)),
        (0.0, false),
        "above half the swing peak (65 deg)"
    );
}
