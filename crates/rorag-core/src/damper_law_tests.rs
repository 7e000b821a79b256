//! Unit tests of `damper_law.rs`.

use super::*;

fn input(p: f64, thigh_rate: f64, load: f64) -> LawInput {
    LawInput {
        knee_ref_deg: 0.0,
        knee_ref_rate_deg_s: 0.0,
        knee_deg: 0.0,
        knee_rate_deg_s: 0.0,
        knee_peak_deg: 65.0,
        thigh_deg: 0.0,
        thigh_centre_deg: 10.0,
        thigh_rate_deg_s: thigh_rate,
        thigh_rate_smooth_deg_s: thigh_rate,
        gait_phase: p,
        axial_load_n: load,
        release_thigh_rate_deg_s: 4.0,
        still_hold_s: 0.11,
        dt_s: 0.001,
        wearer_in_stance: false,
    }
}

#[test]
fn thigh_only_support_releases_after_the_release_phase_only_with_the_thigh_forward() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    assert!(
        update_support(&cfg, &mut s, &input(0.2, 50.0, f64::NAN)),
        "a thigh moving forward before the release phase"
    );
    assert!(
        update_support(&cfg, &mut s, &input(0.45, -20.0, f64::NAN)),
        "thigh still back"
    );
    assert!(
        update_support(&cfg, &mut s, &input(0.46, 3.9, f64::NAN)),
        "below the release rate"
    );
    assert!(
        !update_support(&cfg, &mut s, &input(0.47, 5.0, f64::NAN)),
        "thigh forward"
    );
    assert!(!update_support(&cfg, &mut s, &input(0.95, 100.0, f64::NAN)));
    assert!(
        update_support(&cfg, &mut s, &input(0.02, 100.0, f64::NAN)),
        "heel strike"
    );
}

#[test]
fn a_load_cell_decides_with_hysteresis_whatever_the_phase() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    // A thigh at rest: no pre-swing cue, the cell alone decides.
    assert!(
        update_support(&cfg, &mut s, &input(0.7, 0.0, 100.0)),
        "above half"
    );
    assert!(!update_support(&cfg, &mut s, &input(0.7, 0.0, 70.0)));
    assert!(
        !update_support(&cfg, &mut s, &input(0.1, 0.0, 140.0)),
        "below on"
    );
    assert!(update_support(&cfg, &mut s, &input(0.1, 0.0, 160.0)));
}

#[test]
fn tracking_resists_only_against_the_motion() {
    let m = crate::mr_damper::BinghamModel::default();
    let g = tracking_gains(0.015, 10.0);
    let mut x = input(0.7, 0.0, f64::NAN);
    // Flexing past the reference: brake.
    x.knee_deg = 50.0;
    x.knee_ref_deg = 45.0;
    x.knee_rate_deg_s = 200.0;
    assert!(tracking_current_a(&m, 0.236, &g, &x) > 0.0);
    // Flexing behind the reference: the damper cannot help.
    x.knee_ref_deg = 60.0;
    x.knee_ref_rate_deg_s = 300.0;
    assert_eq!(tracking_current_a(&m, 0.236, &g, &x), 0.0);
    // NaN anywhere: no resistance asked (the fault guard acts upstream).
    x.knee_deg = f64::NAN;
    assert_eq!(tracking_current_a(&m, 0.236, &g, &x), 0.0);
}

#[test]
fn the_fsm_damps_above_and_below_its_targets() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    let mut x = input(0.7, 50.0, f64::NAN);
    assert_eq!(
        fsm_current_a(&cfg, &mut s, true, &x),
        cfg.fsm_stance_current_a
    );
    x.knee_deg = 30.0;
    x.knee_rate_deg_s = 200.0;
    assert_eq!(fsm_current_a(&cfg, &mut s, false, &x), 0.0);
    x.knee_deg = 55.0;
    assert_eq!(
        fsm_current_a(&cfg, &mut s, false, &x),
        cfg.fsm_flexion_current_a
    );
    x.knee_rate_deg_s = -100.0;
    assert_eq!(fsm_current_a(&cfg, &mut s, false, &x), 0.0);
    assert_eq!(s.fsm, FsmPhase::SwingExtension);
    x.knee_deg = 10.0;
    assert_eq!(
        fsm_current_a(&cfg, &mut s, false, &x),
        cfg.fsm_extension_current_a
    );
}

#[test]
fn the_derived_thresholds_have_their_formulas() {
    let pi = core::f64::consts::PI;
    assert_eq!(release_thigh_rate_deg_s(40.0, 1.25), 0.1 * pi * 40.0 / 1.25);
    assert!((release_thigh_rate_deg_s(45.0, 1.1) - 12.852).abs() < 1e-3);
    assert_eq!(still_hold_s(1.3), 0.1 * 1.3);
    let g = tracking_gains(0.015, 10.0);
    let lag = 0.015 + 1.0 / (2.0 * pi * 10.0);
    assert_eq!(g.lookahead_s, lag);
    assert_eq!(g.velocity_gain_per_s, pi / (6.0 * lag));
    assert!((g.velocity_gain_per_s - 16.93).abs() < 0.01);
    assert_eq!(
        g.position_gain_per_s2,
        0.25 * g.velocity_gain_per_s * g.velocity_gain_per_s
    );
    let floor = 0.005 + 1.0 / (2.0 * pi * 10.0);
    assert_eq!(
        tracking_gains(0.0, 10.0).lookahead_s,
        floor,
        "a coil without lag: 5 ms"
    );
    assert_eq!(tracking_gains(0.002, 10.0).lookahead_s, floor);
    assert_eq!(
        tracking_gains(0.02, 5.0).lookahead_s,
        0.02 + 1.0 / (2.0 * pi * 5.0)
    );
}

/// The loop's phase margin at the velocity gain's crossover is 60 deg
/// (module docs, "Gains"): the two first-order lags cost no more than
/// 30 deg there, for any split of `T` between the coil and the filter.
#[test]
fn the_gains_keep_a_sixty_degree_margin() {
    for (coil, cutoff) in [(0.015, 10.0), (0.005, 50.0), (0.05, 2.0), (0.03, 5.3)] {
        let g = tracking_gains(coil, cutoff);
        let k = g.velocity_gain_per_s;
        let tau_f = 1.0 / (2.0 * core::f64::consts::PI * cutoff);
        let lag_deg = ((k * coil).atan() + (k * tau_f).atan()).to_degrees();
        assert!(lag_deg <= 30.0 + 1e-9, "{coil} s, {cutoff} Hz: {lag_deg}");
        assert!(lag_deg > 25.0, "{coil} s, {cutoff} Hz: {lag_deg}");
    }
}

#[test]
fn the_support_thresholds_hold_at_their_boundaries() {
    let cfg = DamperConfig::default();
    let half = 0.5 * cfg.load_on_n;
    // Loaded: exactly half the threshold still counts as loaded.
    let mut s = LawState::default();
    assert!(update_support(&cfg, &mut s, &input(0.5, 0.0, half)));
    // Unloaded: exactly the threshold is not yet loaded.
    s.loaded = false;
    assert!(!update_support(
        &cfg,
        &mut s,
        &input(0.5, 0.0, cfg.load_on_n)
    ));
    // Thigh only: a phase drop of exactly half a stride is not a heel
    // strike; the thigh moving back at exactly the release rate is not yet
    // landing; releasing happens at exactly the release phase.
    let mut s = LawState::default();
    let mut x = input(0.75, 20.0, f64::NAN);
    x.release_thigh_rate_deg_s = 10.0;
    // Ahead of the swing's centre: a slowing thigh there is no stop.
    x.thigh_deg = 20.0;
    assert!(!{
        s.loaded = false;
        update_support(&cfg, &mut s, &x)
    });
    x.gait_phase = 0.25;
    assert!(
        !update_support(&cfg, &mut s, &x),
        "a drop of exactly 0.5 is no wrap"
    );
    x.gait_phase = 0.3;
    x.thigh_rate_deg_s = -10.0;
    x.thigh_rate_smooth_deg_s = -10.0;
    assert!(
        !update_support(&cfg, &mut s, &x),
        "exactly the rate back is not landing"
    );
    x.thigh_rate_deg_s = -10.5;
    x.thigh_rate_smooth_deg_s = -10.5;
    assert!(update_support(&cfg, &mut s, &x), "faster back: landing");
    // Released at exactly the release phase, with the thigh forward.
    x.gait_phase = cfg.release_phase;
    x.thigh_rate_deg_s = 10.5;
    x.thigh_rate_smooth_deg_s = 10.5;
    assert!(!update_support(&cfg, &mut s, &x));
    // A thigh forward but slower than the release rate does not land it.
    x.thigh_rate_deg_s = 5.0;
    x.thigh_rate_smooth_deg_s = 5.0;
    x.gait_phase = 0.6;
    assert!(!update_support(&cfg, &mut s, &x));
}

#[test]
fn a_still_thigh_is_a_stop_after_exactly_the_hold_time() {
    let cfg = DamperConfig::default();
    let mut s = LawState {
        loaded: false,
        last_phase: 0.7,
        ..LawState::default()
    };
    let mut x = input(0.7, 0.0, f64::NAN);
    x.still_hold_s = 0.1;
    x.dt_s = 0.025;
    for k in 1..=4 {
        let loaded = update_support(&cfg, &mut s, &x);
        assert_eq!(loaded, k == 4, "after {} s still", f64::from(k) * 0.025);
    }
    // Moving again resets the clock.
    let mut s = LawState {
        loaded: false,
        last_phase: 0.7,
        ..LawState::default()
    };
    // Ahead of the swing's centre, where a slowing thigh is no stop.
    x.thigh_deg = 20.0;
    for _ in 0..3 {
        update_support(&cfg, &mut s, &x);
    }
    x.thigh_rate_deg_s = 50.0;
    x.thigh_rate_smooth_deg_s = 50.0;
    update_support(&cfg, &mut s, &x);
    x.thigh_rate_deg_s = 0.0;
    x.thigh_rate_smooth_deg_s = 0.0;
    assert!(
        !update_support(&cfg, &mut s, &x),
        "the still time restarted"
    );
}

#[test]
fn the_exact_release_rate_neither_releases_nor_counts_as_still() {
    let cfg = DamperConfig::default();
    let mut x = input(0.6, 10.0, f64::NAN);
    x.release_thigh_rate_deg_s = 10.0;
    x.still_hold_s = 0.002;
    x.dt_s = 0.001;
    let mut s = LawState::default();
    for _ in 0..5 {
        assert!(
            update_support(&cfg, &mut s, &x),
            "exactly the rate: not forward yet"
        );
    }
    assert_eq!(s.still_s, 0.0, "exactly the rate: not still either");
}

#[test]
fn a_law_asking_beyond_the_limits_is_clamped() {
    // Validation keeps a configured current within the limits; the law
    // clamps whatever it is handed all the same.
    let cfg = DamperConfig {
        law: DamperLaw::Passive,
        passive_current_a: 5.0,
        ..DamperConfig::default()
    };
    let (m, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
    let x = input(0.6, 0.0, 0.0);
    assert_eq!(
        law_current_a(&cfg, &m, &g, &mut LawState::default(), &x),
        cfg.i_max_a
    );
    let low = DamperConfig {
        passive_current_a: -1.0,
        ..cfg
    };
    assert_eq!(
        law_current_a(&low, &m, &g, &mut LawState::default(), &x),
        low.i_min_a
    );
}

#[test]
fn the_fsm_turns_to_extension_only_once_the_knee_extends() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    let mut x = input(0.7, 50.0, f64::NAN);
    fsm_current_a(&cfg, &mut s, false, &x);
    assert_eq!(s.fsm, FsmPhase::SwingFlexion);
    x.knee_rate_deg_s = 0.0;
    fsm_current_a(&cfg, &mut s, false, &x);
    assert_eq!(s.fsm, FsmPhase::SwingFlexion, "at the peak: still flexion");
    x.knee_rate_deg_s = -0.1;
    fsm_current_a(&cfg, &mut s, false, &x);
    assert_eq!(s.fsm, FsmPhase::SwingExtension);
}

#[test]
fn the_fsm_targets_are_exclusive() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    let mut x = input(0.7, 50.0, f64::NAN);
    x.knee_rate_deg_s = 100.0;
    x.knee_deg = cfg.fsm_flexion_target_deg;
    assert_eq!(
        fsm_current_a(&cfg, &mut s, false, &x),
        0.0,
        "at the flexion target"
    );
    x.knee_rate_deg_s = -100.0;
    x.knee_deg = cfg.fsm_extension_target_deg;
    assert_eq!(
        fsm_current_a(&cfg, &mut s, false, &x),
        0.0,
        "at the extension target"
    );
}

/// The pre-swing cue (module docs, "Support"): a thigh out of its peak
/// extension at twice the release rate (4 deg/s here), inside the window; a
/// released thigh that slows down before mid-swing holds the knee again,
/// and no pre-swing release follows until the next heel strike.
#[test]
fn pre_swing_releases_a_thigh_at_twice_the_release_rate_and_a_stop_holds_again() {
    let cfg = DamperConfig::default();
    // Flag A still says stance: only the cue can release.
    let at = |p: f64, rate: f64| LawInput {
        thigh_deg: -10.0,
        wearer_in_stance: true,
        ..input(p, rate, f64::NAN)
    };
    let mut s = LawState::default();
    assert!(update_support(&cfg, &mut s, &at(0.5, 0.0)));
    assert!(
        update_support(&cfg, &mut s, &at(0.505, 8.0)),
        "exactly twice"
    );
    assert!(!update_support(&cfg, &mut s, &at(0.51, 8.5)), "past twice");
    assert!(!update_support(&cfg, &mut s, &at(0.52, 30.0)), "faster");
    assert!(
        !update_support(&cfg, &mut s, &at(0.53, 28.5)),
        "slower by less than half the release rate: noise"
    );
    assert!(
        update_support(&cfg, &mut s, &at(0.54, 27.5)),
        "slower by more: a stop"
    );
    assert!(
        update_support(&cfg, &mut s, &at(0.55, 40.0)),
        "no second pre-swing release in this stride"
    );
    // Just released and slowing while still slow: a stop at once.
    let mut s = LawState::default();
    update_support(&cfg, &mut s, &at(0.5, 0.0));
    assert!(!update_support(&cfg, &mut s, &at(0.51, 9.0)));
    assert!(update_support(&cfg, &mut s, &at(0.52, 8.9)));
    // Ahead of the swing's centre a slowing thigh is walking on.
    let mut s = LawState::default();
    update_support(&cfg, &mut s, &at(0.5, 0.0));
    assert!(!update_support(&cfg, &mut s, &at(0.51, 50.0)));
    let ahead = LawInput {
        thigh_deg: 20.0,
        wearer_in_stance: false,
        ..at(0.6, 20.0)
    };
    assert!(!update_support(&cfg, &mut s, &ahead));
    // The same thigh after mid-swing, or before the release phase, releases
    // nothing.
    for p in [PRE_SWING_END_PHASE + 0.01, cfg.release_phase - 0.01] {
        let mut s = LawState::default();
        update_support(&cfg, &mut s, &at(p - 0.005, 0.0));
        assert!(update_support(&cfg, &mut s, &at(p, 50.0)), "{p}");
    }
}

/// With a load cell, the pre-swing cue releases a knee whose cell still
/// reads the weight passing to the other leg; that load does not hold it
/// again, a stop does, and toe-off re-arms the cell.
#[test]
fn a_load_cell_releases_in_pre_swing_until_toe_off_or_a_stop() {
    let cfg = DamperConfig::default();
    let heavy = 700.0;
    let at = |p: f64, rate: f64, load: f64, thigh: f64| LawInput {
        thigh_deg: thigh,
        ..input(p, rate, load)
    };
    let mut s = LawState::default();
    assert!(update_support(&cfg, &mut s, &at(0.5, 0.0, heavy, -10.0)));
    assert!(!update_support(&cfg, &mut s, &at(0.51, 20.0, heavy, -10.0)));
    assert!(s.pre_swing_release);
    assert!(
        !update_support(&cfg, &mut s, &at(0.52, 30.0, heavy, -9.0)),
        "the load still on does not hold it again"
    );
    assert!(
        update_support(&cfg, &mut s, &at(0.53, 25.0, heavy, -9.0)),
        "a slowing thigh behind the centre does"
    );
    assert!(!s.pre_swing_release);
    // Released again, then toe-off: the next loading holds.
    let mut s = LawState::default();
    update_support(&cfg, &mut s, &at(0.5, 0.0, heavy, -10.0));
    assert!(!update_support(&cfg, &mut s, &at(0.51, 20.0, heavy, -10.0)));
    assert!(!update_support(&cfg, &mut s, &at(0.6, 100.0, 10.0, 0.0)));
    assert!(!s.pre_swing_release, "toe-off ends the pre-swing release");
    assert!(update_support(&cfg, &mut s, &at(0.02, -50.0, heavy, 20.0)));
    // A cell stuck at body weight never reads the toe-off: the landing
    // holds the knee all the same.
    let mut s = LawState::default();
    update_support(&cfg, &mut s, &at(0.5, 0.0, heavy, -10.0));
    assert!(!update_support(&cfg, &mut s, &at(0.51, 20.0, heavy, -10.0)));
    assert!(!update_support(&cfg, &mut s, &at(0.7, 150.0, heavy, 20.0)));
    assert!(
        update_support(&cfg, &mut s, &at(0.9, -10.0, heavy, 30.0)),
        "the thigh moving back"
    );
    let mut s = LawState::default();
    update_support(&cfg, &mut s, &at(0.5, 0.0, heavy, -10.0));
    assert!(!update_support(&cfg, &mut s, &at(0.51, 20.0, heavy, -10.0)));
    assert!(!update_support(&cfg, &mut s, &at(0.97, 10.0, heavy, 30.0)));
    assert!(
        update_support(&cfg, &mut s, &at(0.01, 10.0, heavy, 30.0)),
        "the heel strike"
    );
}

/// The default shank, with no natural torque: a shank without mass off its
/// axis (only its inertia).
fn massless_shank() -> ShankModel {
    ShankModel {
        moment_kg_m: 0.0,
        ..ShankModel::of(&DamperConfig::default())
    }
}

#[test]
fn the_swing_flexion_stop_asks_for_the_energy_over_the_room() {
    let m = crate::mr_damper::BinghamModel::default();
    let g = tracking_gains(0.015, 10.0);
    let shank = massless_shank();
    let inertia = shank.inertia_kg_m2;
    let deg = core::f64::consts::PI / 180.0;
    let mut x = input(0.7, 0.0, f64::NAN);
    x.knee_peak_deg = 60.0;
    x.knee_deg = 30.0;
    x.knee_rate_deg_s = -200.0;
    assert_eq!(stop_current_a(&m, &shank, &g, &x), 0.0, "extending");
    x.knee_rate_deg_s = f64::NAN;
    assert_eq!(stop_current_a(&m, &shank, &g, &x), 0.0, "NaN");
    x.knee_rate_deg_s = 300.0;
    let w = 300.0 * deg;
    let room = 30.0 * deg - w * g.lookahead_s;
    let i = stop_current_a(&m, &shank, &g, &x);
    let want = 0.5 * inertia * w * w / room;
    assert!(
        (m.resistance_nm(i, w) - want).abs() < 1e-6,
        "{} vs {want}",
        m.resistance_nm(i, w)
    );
    x.knee_deg = 50.0;
    assert!(stop_current_a(&m, &shank, &g, &x) > i, "less room, more");
    // Past the peak: stopped within the distance the lags cover, not
    // locked at once.
    x.knee_deg = 61.0;
    let past = stop_current_a(&m, &shank, &g, &x);
    let want = 0.5 * inertia * w / g.lookahead_s;
    assert!(
        (m.resistance_nm(past, w) - want).abs() < 1e-6,
        "{} vs {want}",
        m.resistance_nm(past, w)
    );
    assert!(past < m.max_current_a, "{past}");
    x.knee_deg = 80.0;
    assert_eq!(
        stop_current_a(&m, &shank, &g, &x),
        past,
        "the same further on"
    );
}

#[test]
fn gravity_and_the_thigh_swing_extend_a_flexed_hanging_shank() {
    let shank = ShankModel::of(&DamperConfig::default());
    let deg = core::f64::consts::PI / 180.0;
    let mut x = input(0.7, 0.0, f64::NAN);
    // Thigh vertical and still, knee flexed 30 deg: gravity alone,
    // -m r g sin 30 deg.
    x.thigh_deg = 0.0;
    x.knee_deg = 30.0;
    let want = -shank.moment_kg_m * 9.806_65 * 0.5;
    assert!((natural_torque_nm(&shank, &x) - want).abs() < 1e-9);
    // Shank vertical under a thigh flexed 30 deg and still: no gravity
    // torque.
    x.thigh_deg = 30.0;
    assert!(natural_torque_nm(&shank, &x).abs() < 1e-9);
    // The thigh swinging at 200 deg/s adds the centripetal term.
    x.thigh_rate_deg_s = 200.0;
    let w = 200.0 * deg;
    let want = -shank.moment_kg_m * shank.thigh_length_m * w * w * 0.5;
    assert!((natural_torque_nm(&shank, &x) - want).abs() < 1e-9);
    // Swinging the other way: the same (it goes as the rate squared).
    x.thigh_rate_deg_s = -200.0;
    assert!((natural_torque_nm(&shank, &x) - want).abs() < 1e-9);
    // Behind the centre of its swing (10 deg) the thigh accelerates
    // forward, flexing the knee as much as the centripetal term extends it:
    // gravity alone, at the centre the two.
    x.thigh_deg = 9.0;
    let gravity = shank.moment_kg_m * 9.806_65 * libm::sin((9.0 - 30.0) * deg);
    assert!((natural_torque_nm(&shank, &x) - gravity).abs() < 1e-9);
    x.thigh_deg = 10.0;
    let both = shank.moment_kg_m * 9.806_65 * libm::sin((10.0 - 30.0) * deg) + want;
    assert!((natural_torque_nm(&shank, &x) - both).abs() < 1e-9);
    x.thigh_deg = f64::NAN;
    assert_eq!(natural_torque_nm(&shank, &x), 0.0, "NaN");
}

#[test]
fn the_stop_counts_what_gravity_and_the_swing_already_brake() {
    let m = crate::mr_damper::BinghamModel::default();
    let g = tracking_gains(0.015, 10.0);
    let heavy = ShankModel::of(&DamperConfig::default());
    let light = massless_shank();
    let mut x = input(0.7, 150.0, f64::NAN);
    x.knee_peak_deg = 60.0;
    x.knee_deg = 40.0;
    x.thigh_deg = 10.0;
    x.knee_rate_deg_s = 300.0;
    let with = stop_current_a(&m, &heavy, &g, &x);
    let without = stop_current_a(&m, &light, &g, &x);
    assert!(with < without, "{with} vs {without}");
    // Slow enough that the natural torque stops it alone: no current.
    x.knee_rate_deg_s = 30.0;
    assert!(natural_torque_nm(&heavy, &x) < 0.0);
    assert_eq!(stop_current_a(&m, &heavy, &g, &x), 0.0);
    assert!(stop_current_a(&m, &light, &g, &x) >= 0.0);
}

#[test]
fn tracking_lets_a_knee_go_that_the_reference_has_turned_from() {
    let m = crate::mr_damper::BinghamModel::default();
    let g = tracking_gains(0.015, 10.0);
    let mut x = input(0.7, 0.0, f64::NAN);
    // Flexing past a reference that still flexes: brake.
    x.knee_deg = 62.0;
    x.knee_ref_deg = 58.0;
    x.knee_rate_deg_s = 100.0;
    x.knee_ref_rate_deg_s = 20.0;
    assert!(tracking_current_a(&m, 0.236, &g, &x) > 0.0);
    // The reference already extends: let the knee turn by itself.
    x.knee_ref_rate_deg_s = -20.0;
    assert_eq!(tracking_current_a(&m, 0.236, &g, &x), 0.0);
    // Just inside the upper half of the swing (knee_peak 65): still let go.
    x.knee_ref_deg = 32.6;
    x.knee_deg = 40.0;
    assert_eq!(tracking_current_a(&m, 0.236, &g, &x), 0.0);
}

#[test]
fn tracking_brakes_a_knee_swinging_back_into_flexion_in_terminal_swing() {
    let m = crate::mr_damper::BinghamModel::default();
    let g = tracking_gains(0.015, 10.0);
    let mut x = input(0.95, 0.0, f64::NAN);
    // The reference extends towards the heel strike (below half of the
    // 65 deg peak) while the shank swings back into flexion.
    x.knee_ref_deg = 32.4;
    x.knee_ref_rate_deg_s = -60.0;
    x.knee_deg = 40.0;
    x.knee_rate_deg_s = 80.0;
    let braking = tracking_current_a(&m, 0.236, &g, &x);
    assert!(braking > 0.0, "{braking}");
    // At exactly half the peak: not yet the top of the swing, braked.
    let at_half = LawInput {
        knee_ref_deg: 32.5,
        ..x
    };
    assert!(tracking_current_a(&m, 0.236, &g, &at_half) > 0.0);
    x.knee_ref_deg = 0.0;
    x.knee_deg = 14.0;
    assert!(tracking_current_a(&m, 0.236, &g, &x) >= braking);
}

#[test]
fn a_loaded_knee_that_extends_is_not_held() {
    let cfg = DamperConfig::default();
    let (m, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
    let mut x = input(0.05, -50.0, f64::NAN);
    x.knee_deg = 10.0;
    x.knee_ref_deg = 0.0;
    x.knee_rate_deg_s = -100.0;
    let mut s = LawState::default();
    let i = law_current_a(&cfg, &m, &g, &mut s, &x);
    assert!(s.loaded);
    assert!(i < cfg.loaded_current_a(), "{i}");
    x.knee_rate_deg_s = 0.0;
    assert_eq!(
        law_current_a(&cfg, &m, &g, &mut s, &x),
        cfg.loaded_current_a(),
        "held once it stops extending"
    );
}

/// From terminal swing on, an unloaded knee may extend but not flex: a
/// flexing one meets the stance current before the ground (or the thigh)
/// says the leg is loaded; just before that phase, and for an extending
/// knee, only the tracking law decides.
#[test]
fn from_terminal_swing_a_flexing_knee_meets_the_stance_current() {
    let cfg = DamperConfig::default();
    let (m, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
    let released = LawState {
        loaded: false,
        last_phase: 0.86,
        ..LawState::default()
    };
    // The thigh still swinging forward (neither still nor landing), the
    // knee flexing slowly towards a reference above it: the tracking law
    // asks for nothing.
    let mut x = input(TERMINAL_SWING_PHASE, 20.0, f64::NAN);
    x.knee_deg = 10.0;
    x.knee_ref_deg = 12.0;
    x.knee_rate_deg_s = 30.0;
    x.knee_ref_rate_deg_s = 30.0;
    let mut s = released;
    assert_eq!(
        law_current_a(&cfg, &m, &g, &mut s, &x),
        cfg.loaded_current_a()
    );
    assert!(!s.loaded, "terminal swing is not support");
    let before = LawInput {
        gait_phase: TERMINAL_SWING_PHASE - 0.001,
        ..x
    };
    let mut s = released;
    assert_eq!(law_current_a(&cfg, &m, &g, &mut s, &before), cfg.i_min_a);
    let extending = LawInput {
        knee_rate_deg_s: -30.0,
        knee_ref_rate_deg_s: -30.0,
        knee_ref_deg: 8.0,
        ..x
    };
    let mut s = released;
    assert_eq!(law_current_a(&cfg, &m, &g, &mut s, &extending), cfg.i_min_a);
}

/// Low in its swing in the landing window, an extending knee's brake
/// never eases before the knee comes to rest (and is held), however little
/// the tracking law asks for on the way; it is let go again for a loaded
/// knee that extends once it was held, and outside the landing window.
#[test]
fn the_landing_brake_only_rises_until_the_knee_is_held() {
    let cfg = DamperConfig::default();
    let (m, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
    let mut s = LawState {
        loaded: false,
        last_phase: 0.94,
        ..LawState::default()
    };
    // Extending faster than the reference, which is above the knee: braked.
    let mut x = input(0.95, 20.0, f64::NAN);
    x.knee_deg = 12.0;
    x.knee_ref_deg = 15.0;
    x.knee_rate_deg_s = -250.0;
    x.knee_ref_rate_deg_s = -100.0;
    let braked = law_current_a(&cfg, &m, &g, &mut s, &x);
    assert!(braked > 0.1 && braked < cfg.loaded_current_a(), "{braked}");
    // On the reference, extending with it: tracking asks for nothing.
    let on_ref = LawInput {
        knee_deg: 6.0,
        knee_ref_deg: 6.0,
        knee_rate_deg_s: -100.0,
        gait_phase: 0.97,
        ..x
    };
    assert_eq!(
        tracking_current_a(&m, cfg.shank_inertia_kg_m2, &g, &on_ref),
        0.0
    );
    assert_eq!(law_current_a(&cfg, &m, &g, &mut s, &on_ref), braked);
    // At rest on the end stop: held.
    let at_rest = LawInput {
        knee_deg: 0.0,
        knee_rate_deg_s: 0.0,
        ..on_ref
    };
    assert_eq!(
        law_current_a(&cfg, &m, &g, &mut s, &at_rest),
        cfg.loaded_current_a()
    );
    // Extending again after the hold: the tracking law alone, as for any
    // loaded knee that extends.
    assert_eq!(law_current_a(&cfg, &m, &g, &mut s, &on_ref), 0.0);
    // The same brake, then the same easing, before the landing window:
    // the brake follows the tracking law down.
    let mut s = LawState {
        loaded: false,
        last_phase: 0.8,
        ..LawState::default()
    };
    let early = LawInput {
        gait_phase: TERMINAL_SWING_PHASE - 0.01,
        ..x
    };
    assert!(law_current_a(&cfg, &m, &g, &mut s, &early) > 0.1);
    let early_on_ref = LawInput {
        gait_phase: TERMINAL_SWING_PHASE - 0.005,
        ..on_ref
    };
    assert_eq!(law_current_a(&cfg, &m, &g, &mut s, &early_on_ref), 0.0);
}

/// A loaded leg gets `i_max` unless `stance_current_a` says otherwise.
#[test]
fn a_loaded_knee_at_rest_gets_i_max_or_the_stance_current() {
    let held = |cfg: &DamperConfig| {
        let (m, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
        let x = input(0.1, 0.0, 700.0);
        law_current_a(cfg, &m, &g, &mut LawState::default(), &x)
    };
    let cfg = DamperConfig::default();
    assert_eq!(held(&cfg), 2.0);
    let low = DamperConfig {
        stance_current_a: Some(1.5),
        ..cfg
    };
    assert_eq!(held(&low), 1.5);
}

#[path = "damper_law_cue_tests.rs"]
mod cues;
