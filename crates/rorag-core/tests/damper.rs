//! MODEL.md §6: every law's current lies in `[i_min, i_max]` for any
//! input; the `rorag` law never resists a motion its tracking torque does
//! not oppose, holds a loaded leg, and asks for the resistance the Bingham
//! model gives back.

use proptest::prelude::*;
use rorag_core::damper_law::{
    LawInput, LawState, law_current_a, tracking_current_a, tracking_gains, update_support,
};
use rorag_core::{DamperConfig, DamperLaw};

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6..1e6f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0)
    ]
}

fn input(knee_ref: f64, ref_rate: f64, knee: f64, rate: f64) -> LawInput {
    LawInput {
        knee_ref_deg: knee_ref,
        knee_ref_rate_deg_s: ref_rate,
        knee_deg: knee,
        knee_rate_deg_s: rate,
        knee_peak_deg: 65.0,
        thigh_deg: 0.0,
        thigh_centre_deg: 10.0,
        thigh_rate_deg_s: 0.0,
        thigh_rate_smooth_deg_s: 0.0,
        gait_phase: 0.7,
        axial_load_n: 0.0,
        release_thigh_rate_deg_s: 10.0,
        still_hold_s: 0.11,
        dt_s: 0.001,
        wearer_in_stance: false,
    }
}

proptest! {
    #[test]
    fn every_law_stays_within_the_current_limits(
        law in 0usize..3,
        r in any_f64(), rr in any_f64(), k in any_f64(), kr in any_f64(),
        thigh in any_f64(), phase in any_f64(), load in any_f64(),
    ) {
        let cfg = DamperConfig { law: DamperLaw::ALL[law], ..DamperConfig::default() };
        let model = cfg.model();
        let g = tracking_gains(cfg.coil_time_constant_s, 10.0);
        let mut state = LawState::default();
        for _ in 0..3 {
            let x = LawInput {
                thigh_rate_deg_s: thigh,
                thigh_rate_smooth_deg_s: thigh,
                gait_phase: phase,
                axial_load_n: load,
                ..input(r, rr, k, kr)
            };
            let i = law_current_a(&cfg, &model, &g, &mut state, &x);
            prop_assert!(i >= cfg.i_min_a && i <= cfg.i_max_a, "{i}");
        }
    }

    #[test]
    fn tracking_never_resists_what_its_torque_does_not_oppose(
        r in -90.0..90.0f64, rr in -500.0..500.0f64, k in -90.0..90.0f64, kr in -500.0..500.0f64,
    ) {
        let cfg = DamperConfig::default();
        let g = tracking_gains(cfg.coil_time_constant_s, 10.0);
        let i_k = cfg.shank_inertia_kg_m2;
        let deg = core::f64::consts::PI / 180.0;
        let e_rate = (rr - kr) * deg;
        let e = (r - k) * deg + g.lookahead_s * e_rate;
        let tau = i_k * (g.position_gain_per_s2 * e + g.velocity_gain_per_s * e_rate);
        let i = tracking_current_a(&cfg.model(), i_k, &g, &input(r, rr, k, kr));
        // Only near the top of the swing (the reference above half of the
        // 65 deg peak) is a knee the reference turned from let go.
        let leaving = rr * kr < 0.0
            && rr.abs() >= rorag_core::damper_law::REST_SPEED_DEG_S
            && r > 0.5 * 65.0;
        if tau * kr >= 0.0 || kr.abs() < rorag_core::damper_law::REST_SPEED_DEG_S || leaving {
            prop_assert_eq!(i, 0.0);
        } else {
            // The resistance asked is the tracking torque, through the model.
            let got = cfg.model().resistance_nm(i, (kr * deg).abs());
            let cap = cfg.model().resistance_nm(cfg.i_max_a, (kr * deg).abs());
            let off = cfg.model().resistance_nm(0.0, (kr * deg).abs());
            prop_assert!((got - tau.abs().clamp(off, cap)).abs() < 1e-6 * (1.0 + tau.abs()), "{got} vs {tau}");
        }
    }
}

#[test]
fn a_loaded_leg_is_held_whatever_the_reference_asks() {
    let cfg = DamperConfig::default();
    let (model, g) = (cfg.model(), tracking_gains(cfg.coil_time_constant_s, 10.0));
    let mut state = LawState::default();
    // A load cell reading body weight, the reference asking for 40 deg more
    // flexion than the knee has (what would release it).
    let x = LawInput {
        axial_load_n: 700.0,
        ..input(45.0, 300.0, 5.0, 0.0)
    };
    assert_eq!(
        law_current_a(&cfg, &model, &g, &mut state, &x),
        cfg.loaded_current_a()
    );
    // Unloaded (load below half the threshold): the same reference frees it.
    let x = LawInput {
        axial_load_n: 10.0,
        ..x
    };
    assert_eq!(law_current_a(&cfg, &model, &g, &mut state, &x), cfg.i_min_a);
    // The passive law ignores the load, the fsm holds with its stance current.
    let passive = DamperConfig {
        law: DamperLaw::Passive,
        ..cfg.clone()
    };
    assert_eq!(
        law_current_a(&passive, &model, &g, &mut LawState::default(), &x),
        passive.passive_current_a
    );
    let fsm = DamperConfig {
        law: DamperLaw::Fsm,
        ..cfg.clone()
    };
    let loaded = LawInput {
        axial_load_n: 700.0,
        ..x
    };
    assert_eq!(
        law_current_a(&fsm, &model, &g, &mut LawState::default(), &loaded),
        fsm.fsm_stance_current_a
    );
}

#[test]
fn thigh_only_support_follows_the_stride() {
    let cfg = DamperConfig::default();
    let mut s = LawState::default();
    let at = |p: f64, thigh: f64| LawInput {
        axial_load_n: f64::NAN,
        gait_phase: p,
        thigh_rate_deg_s: thigh,
        thigh_rate_smooth_deg_s: thigh,
        ..input(0.0, 0.0, 0.0, 0.0)
    };
    for (p, thigh, loaded) in [
        (0.05, -80.0, true),
        (0.25, 40.0, true),  // before the release phase: held
        (0.45, -30.0, true), // the thigh still moving back: held
        (0.5, 9.9, true),    // not yet forward enough
        (0.52, 10.1, false), // swinging forward: released
        (0.9, 40.0, false),
        (0.95, -40.0, true), // the thigh reversing: the foot lands
        (0.01, -60.0, true), // heel strike: held
    ] {
        assert_eq!(
            update_support(&cfg, &mut s, &at(p, thigh)),
            loaded,
            "phase {p}, thigh {thigh}"
        );
    }
}
