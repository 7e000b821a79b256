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

/// Exactly 1e-3 rad of room left is no room: the stop asks for all the
/// current, though the energy over that room is far below the off-state
/// resistance for a knee this slow.
#[test]
fn the_stop_takes_exactly_a_milliradian_of_room_as_none() {
    let m = crate::mr_damper::BinghamModel::default();
    let deg = core::f64::consts::PI / 180.0;
    // Without lookahead the room is the angle to the peak alone.
    let g = TrackingGains {
        lookahead_s: 0.0,
        ..tracking_gains(0.015, 10.0)
    };
    let mut peak = 1.0e-3 / deg;
    for _ in 0..64 {
        if peak * deg == 1.0e-3 {
            break;
        }
        peak = if peak * deg < 1.0e-3 {
            peak.next_up()
        } else {
            peak.next_down()
        };
    }
    assert_eq!(peak * deg, 1.0e-3, "a peak exactly 1e-3 rad away");
    let x = LawInput {
        knee_deg: 0.0,
        knee_peak_deg: peak,
        knee_rate_deg_s: 3.0,
        ..input(0.7, 0.0, f64::NAN)
    };
    let w = 3.0 * deg;
    assert!(m.resistance_nm(0.0, w) > 0.5 * 0.236 * w * w / 1.0e-3);
    assert_eq!(stop_current_a(&m, 0.236, &g, &x), m.max_current_a);
    // Twice that room: the energy over it, which the off-state damper
    // already resists.
    let x = LawInput {
        knee_peak_deg: 2.0 * peak,
        ..x
    };
    assert_eq!(stop_current_a(&m, 0.236, &g, &x), 0.0);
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
