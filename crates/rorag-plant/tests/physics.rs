//! Physical validation of the plant: each test checks a number the
//! equations predict (docs/PLANT.md) and fails if the model is wrong.

mod support;

use core::f64::consts::PI;

use rorag_plant::{
    Contact, ContactDetector, ContactDetectorConfig, DetectedPhase, MrDamperConfig, Plant,
    PlantConfig, PlantVariant, StopConfig,
};
use support::{damper_off, knee_range_deg, plant, run, sine_thigh, still, walk_thigh};

const G: f64 = 9.81;

/// Free shank pendulum (damper off, thigh still at 30 deg so the shank
/// hangs at knee 30 deg, clear of the stops), 5 deg amplitude: its period
/// is `2 pi sqrt(I_k / (m g r))` computed from the configuration's numbers.
#[test]
fn free_pendulum_period_matches_small_angle_formula() {
    let cfg = damper_off(PlantVariant::Bench);
    let p = plant(&cfg);
    let s = &cfg.shank;
    let i_knee = s.inertia_about_com_kg_m2 + s.mass_kg * s.com_from_knee_m.powi(2);
    let expected = 2.0 * PI * (i_knee / (s.mass_kg * G * s.com_from_knee_m)).sqrt();

    let mut state = p.initial_state(35.0);
    let dt = 0.001;
    let out = run(&p, &mut state, dt, 12_000, |_| {
        still(30.0, 0.0, Contact::Swing)
    });
    // Upward crossings of the equilibrium, interpolated between samples.
    let mut crossings = Vec::new();
    for k in 1..out.len() {
        let (a, b) = (out[k - 1].knee_deg - 30.0, out[k].knee_deg - 30.0);
        if a < 0.0 && b >= 0.0 {
            crossings.push((k as f64 + a / (a - b)) * dt);
        }
    }
    assert!(crossings.len() >= 8, "{} crossings", crossings.len());
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let err = (period - expected).abs() / expected;
    println!("pendulum period {period:.5} s, expected {expected:.5} s, error {err:.2e}");
    assert!(err < 0.01, "period {period} vs {expected}");
    // The amplitude survives ten periods: no numerical damping.
    let late = &out[out.len() - 2000..];
    assert!(
        (knee_range_deg(late) - 10.0).abs() < 0.05,
        "range {}",
        knee_range_deg(late)
    );
}

/// With the damper on and the thigh still, the shank's mechanical energy
/// (kinetic + gravity + assist spring) never grows, from several starts,
/// currents and step sizes; and the damper does dissipate it.
#[test]
fn energy_never_grows_with_damper_on() {
    let assist = StopConfig {
        assist_preload_nm: 0.3,
        assist_stiffness_nm_per_rad: 2.0,
        ..StopConfig::default()
    };
    let cases = [
        // (thigh deg, knee deg, current A, dt s, extension assist)
        (0.0, 60.0, 0.0, 0.001, false),
        (30.0, 120.0, 0.0, 0.001, false),
        (-20.0, 90.0, 0.05, 0.005, false),
        (40.0, 5.0, 0.0, 0.01, false),
        (10.0, 100.0, 0.02, 0.002, true),
        (20.0, 80.0, 2.0, 0.001, false),
    ];
    for (thigh, knee, current, dt, with_assist) in cases {
        let cfg = PlantConfig {
            stops: if with_assist {
                assist
            } else {
                StopConfig::default()
            },
            ..PlantConfig::default()
        };
        let p = plant(&cfg);
        let mut state = p.initial_state_with_current(knee, current);
        let e0 = p.shank_energy_j(&state, thigh);
        let mut min_so_far = e0;
        let mut worst_rise = 0.0_f64;
        let steps = (20.0 / dt) as usize;
        for _ in 0..steps {
            p.step(&mut state, &still(thigh, current, Contact::Swing), dt);
            let e = p.shank_energy_j(&state, thigh);
            worst_rise = worst_rise.max(e - min_so_far);
            min_so_far = min_so_far.min(e);
        }
        let e_end = p.shank_energy_j(&state, thigh);
        println!(
            "thigh {thigh} knee {knee} i {current} dt {dt}: E0 {e0:.4} J, end {e_end:.4} J, worst rise {worst_rise:.2e} J"
        );
        assert!(
            worst_rise <= 1e-6 * e0.max(1e-3),
            "energy rose by {worst_rise} J"
        );
        if current < 0.1 {
            assert!(
                e_end < 0.5 * e0,
                "the damper dissipated too little: {e_end} of {e0}"
            );
        }
    }
}

/// Walk variant, full body weight, thigh still at 10 deg, knee at 5 deg: the
/// load's knee moment (~14 N m) is held by a 2 A damper (50 N m yield) and
/// buckles a 0 A one (0.5 N m).
#[test]
fn loaded_knee_holds_below_yield_and_buckles_above() {
    let cfg = PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    };
    let p = plant(&cfg);
    let input = still(10.0, 2.0, Contact::Stance);
    let mut held = p.initial_state_with_current(5.0, 2.0);
    let out = run(&p, &mut held, 0.001, 1000, |_| input);
    let last = out.last().unwrap();
    println!(
        "2 A: knee {:.6} deg, load moment {:.2} N m, axial {:.1} N, damper {:.2} N m, stuck {}",
        last.knee_deg, last.load_moment_nm, last.axial_load_n, last.damper_torque_nm, last.stuck
    );
    assert!(
        (last.knee_deg - 5.0).abs() < 1e-9,
        "moved to {}",
        last.knee_deg
    );
    assert!(last.stuck && last.contact);
    assert!(last.load_moment_nm > 10.0 && last.load_moment_nm < 20.0);
    // Body weight is nearly along the shank.
    assert!((last.axial_load_n - 75.0 * G).abs() < 0.01 * 75.0 * G);

    let mut buckled = p.initial_state_with_current(5.0, 0.0);
    let out = run(&p, &mut buckled, 0.001, 500, |_| {
        still(10.0, 0.0, Contact::Stance)
    });
    let last = out.last().unwrap();
    println!("0 A: knee after 0.5 s {:.1} deg", last.knee_deg);
    assert!(last.knee_deg > 30.0, "did not buckle: {}", last.knee_deg);
}

/// The stick threshold is the yield torque exactly: the same static flexing
/// torque is held by a yield torque 2 % above it and not by one 2 % below.
#[test]
fn stick_threshold_is_the_yield_torque() {
    let base = PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    };
    let p = plant(&base);
    let (thigh, knee) = (10.0_f64, 5.0_f64);
    let mut probe = p.initial_state_with_current(knee, 2.0);
    let o = p.step(&mut probe, &still(thigh, 2.0, Contact::Stance), 0.001);
    // Static flexing torque = load moment + gravity on the shank (which
    // hangs 5 deg ahead of vertical and so pulls the knee into flexion).
    let s = &base.shank;
    let phi = (thigh - knee).to_radians();
    let needed = o.load_moment_nm + s.mass_kg * G * s.com_from_knee_m * phi.sin();
    for (factor, holds) in [(1.02, true), (0.98, false)] {
        let mut cfg = base;
        cfg.damper = MrDamperConfig {
            yield_torque_off_nm: factor * needed,
            yield_torque_max_nm: factor * needed,
            viscous_off_nm_s_per_rad: 0.0,
            viscous_per_amp_nm_s_per_rad_a: 0.0,
            ..MrDamperConfig::default()
        };
        let p = plant(&cfg);
        let mut state = p.initial_state(knee);
        let out = run(&p, &mut state, 0.001, 300, |_| {
            still(thigh, 0.0, Contact::Stance)
        });
        let moved = out.last().unwrap().knee_deg - knee;
        println!(
            "yield {:.3} N m vs needed {needed:.3}: moved {moved:.4} deg",
            factor * needed
        );
        assert_eq!(moved.abs() < 1e-9, holds, "factor {factor}: moved {moved}");
    }
}

/// Coil lag: after a 0 -> 2 A step the effective current reaches 63.2 % at
/// one time constant and 95 % at three.
#[test]
fn coil_lag_reaches_63_percent_at_one_time_constant() {
    let cfg = PlantConfig::default();
    let p = plant(&cfg);
    let tau = cfg.damper.coil_time_constant_s;
    let dt = 0.001;
    let mut state = p.initial_state(20.0);
    let out = run(&p, &mut state, dt, 45, |_| still(20.0, 2.0, Contact::Swing));
    let at = |t: f64| out[(t / dt).round() as usize - 1].effective_current_a / 2.0;
    println!("i_eff/i at tau {:.4}, 3 tau {:.4}", at(tau), at(3.0 * tau));
    assert!((at(tau) - (1.0 - (-1.0_f64).exp())).abs() < 0.01);
    assert!((at(3.0 * tau) - (1.0 - (-3.0_f64).exp())).abs() < 0.01);
    let last = out.last().unwrap();
    assert!((last.coil_power_w - last.effective_current_a.powi(2) * 5.0).abs() < 1e-12);
}

/// Hyperextension stop: a shank released at 40 deg flexion (thigh still at
/// 0, damper off) strikes the stop at the speed energy conservation
/// predicts, is reported, never passes 0 deg, and rests there (inelastic).
#[test]
fn extension_stop_holds_and_reports_impact_speed() {
    let cfg = damper_off(PlantVariant::Bench);
    let p = plant(&cfg);
    let s = &cfg.shank;
    let i_knee = p.inertia_about_knee_kg_m2();
    let drop = s.mass_kg * G * s.com_from_knee_m * (1.0 - 40.0_f64.to_radians().cos());
    let expected_deg_s = (2.0 * drop / i_knee).sqrt().to_degrees();

    let mut state = p.initial_state(40.0);
    let out = run(&p, &mut state, 0.001, 2000, |_| {
        still(0.0, 0.0, Contact::Swing)
    });
    let min = out.iter().map(|o| o.knee_deg).fold(f64::MAX, f64::min);
    let impacts: Vec<f64> = out
        .iter()
        .map(|o| o.extension_impact_deg_s)
        .filter(|&v| v > 0.0)
        .collect();
    println!("impacts {impacts:?} deg/s, expected {expected_deg_s:.2}; min knee {min:e} deg");
    assert!(min >= 0.0, "passed the stop: {min}");
    assert_eq!(impacts.len(), 1);
    assert!((impacts[0] - expected_deg_s).abs() < 0.01 * expected_deg_s);
    let last = out.last().unwrap();
    assert!(last.at_extension_stop && last.knee_deg == 0.0 && last.knee_rate_deg_s == 0.0);

    // With restitution 0.5 the shank rebounds to a quarter of the drop
    // height (energy scales as speed squared).
    let bouncy = PlantConfig {
        stops: StopConfig {
            restitution: 0.5,
            ..StopConfig::default()
        },
        ..cfg
    };
    let p = plant(&bouncy);
    let mut state = p.initial_state(40.0);
    let out = run(&p, &mut state, 0.001, 1200, |_| {
        still(0.0, 0.0, Contact::Swing)
    });
    let first = out
        .iter()
        .position(|o| o.extension_impact_deg_s > 0.0)
        .unwrap();
    let rebound = out[first..]
        .iter()
        .map(|o| o.knee_deg)
        .fold(f64::MIN, f64::max);
    let expected = (1.0 - 0.25 * (1.0 - 40.0_f64.to_radians().cos()))
        .acos()
        .to_degrees();
    println!("rebound peak {rebound:.3} deg, expected {expected:.3}");
    assert!((rebound - expected).abs() < 0.2);
}

/// Body weight on a straight knee: the knee lies on the ankle-hip line,
/// so the load has no moment; with the thigh behind the hip (terminal
/// stance) gravity presses the shank into the extension stop, which holds
/// it even at 0 A. Flex it by 2 deg and the same load buckles it.
#[test]
fn loaded_straight_knee_rests_on_extension_stop() {
    let cfg = PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    };
    let p = plant(&cfg);
    let mut state = p.initial_state(0.0);
    let out = run(&p, &mut state, 0.001, 500, |_| {
        still(-10.0, 0.0, Contact::Stance)
    });
    assert!(out.iter().all(|o| o.knee_deg == 0.0 && o.at_extension_stop));
    assert!(
        out.iter()
            .all(|o| o.extension_impact_deg_s == 0.0 && o.load_moment_nm.abs() < 1e-9)
    );
    assert!(out.iter().all(|o| o.damper_torque_nm == 0.0 && !o.stuck));
    let mut state = p.initial_state(2.0);
    let out = run(&p, &mut state, 0.001, 500, |_| {
        still(-10.0, 0.0, Contact::Stance)
    });
    assert!(out.last().unwrap().knee_deg > 30.0);
}

/// Bench, thigh 25 deg amplitude at 1 Hz: at 0 A the passive shank swings
/// (the knee flexes by tens of degrees); at 2 A the damper holds it nearly
/// rigid.
#[test]
fn bench_sine_thigh_swings_free_knee_and_not_a_locked_one() {
    let cfg = PlantConfig::default();
    let p = plant(&cfg);
    for (current, check) in [(0.0, "swings"), (2.0, "rigid")] {
        let mut state = p.initial_state_with_current(5.0, current);
        let out = run(&p, &mut state, 0.001, 6000, |t| rorag_plant::PlantInput {
            thigh: sine_thigh(t, 0.0, 25.0, 1.0),
            current_a: current,
            contact: Contact::Swing,
        });
        let range = knee_range_deg(&out[2000..]);
        let max = out[2000..]
            .iter()
            .map(|o| o.knee_deg)
            .fold(f64::MIN, f64::max);
        println!("{current} A: knee range {range:.3} deg, max {max:.1} deg");
        match check {
            "swings" => assert!(range > 20.0 && max > 20.0, "range {range}"),
            _ => assert!(range < 1.0, "range {range}"),
        }
    }
}

/// A flexion-stop strike is caught and reported too.
#[test]
fn flexion_stop_holds() {
    let cfg = damper_off(PlantVariant::Bench);
    let p = plant(&cfg);
    let mut state = p.initial_state(0.0);
    // The thigh swings back hard: the shank lags and the knee flexes to the stop.
    let out = run(&p, &mut state, 0.001, 3000, |t| rorag_plant::PlantInput {
        thigh: sine_thigh(t, 0.0, 80.0, 1.5),
        current_a: 0.0,
        contact: Contact::Swing,
    });
    let max = out.iter().map(|o| o.knee_deg).fold(f64::MIN, f64::max);
    let hits = out.iter().filter(|o| o.flexion_impact_deg_s > 0.0).count();
    println!("max knee {max} deg, {hits} flexion-stop strikes");
    assert!(max <= cfg.stops.flexion_deg && hits > 0);
}

/// Same inputs, same bits: two runs of a walk with a detector-driven load
/// and a switching current.
#[test]
fn identical_inputs_give_bit_identical_outputs() {
    let cfg = PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    };
    let walk = || {
        let p = plant(&cfg);
        let mut det = rorag_plant::ContactDetector::new(
            &rorag_plant::ContactDetectorConfig::default(),
            rorag_plant::DetectedPhase::Stance,
        )
        .unwrap();
        let mut state = p.initial_state(0.0);
        let mut bits = Vec::new();
        for k in 1..=5000 {
            let dt = if k % 7 == 0 { 0.0013 } else { 0.001 };
            let thigh = sine_thigh(k as f64 * 0.001, 7.5, 17.5, 0.9);
            let contact = det.update(&thigh, dt);
            let current = if k % 300 < 150 { 1.3 } else { 0.1 };
            let o = p.step(
                &mut state,
                &rorag_plant::PlantInput {
                    thigh,
                    current_a: current,
                    contact,
                },
                dt,
            );
            bits.extend([
                o.knee_deg.to_bits(),
                o.knee_rate_deg_s.to_bits(),
                o.axial_load_n.to_bits(),
                o.damper_torque_nm.to_bits(),
                o.effective_current_a.to_bits(),
            ]);
        }
        bits
    };
    assert_eq!(walk(), walk());
}

/// Per stride of a walk: (knee min and max under more than half body
/// weight in stance, peak knee in swing, knee at the end), deg.
type StrideKnee = (f64, f64, f64, f64);

/// Walks `strides` strides of the template thigh (1.1 s stride) from heel
/// strike with the knee at `knee0_deg`; contact and load from the
/// detector; `stance_current_a` in the detector's stance phase, 0 A from
/// pre-swing on (when the thigh starts flexing).
fn template_walk(
    knee0_deg: f64,
    stance_current_a: f64,
    swing_current_a: f64,
    strides: usize,
) -> Vec<StrideKnee> {
    template_walk_with(
        knee0_deg,
        stance_current_a,
        swing_current_a,
        strides,
        |_| {},
    )
}

/// [`template_walk`] with the configuration changed by `edit`.
fn template_walk_with(
    knee0_deg: f64,
    stance_current_a: f64,
    swing_current_a: f64,
    strides: usize,
    edit: impl Fn(&mut PlantConfig),
) -> Vec<StrideKnee> {
    let mut cfg = PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    };
    edit(&mut cfg);
    let p = plant(&cfg);
    let stride_s = 1.1;
    let mut det =
        ContactDetector::new(&ContactDetectorConfig::default(), DetectedPhase::Stance).unwrap();
    let mut state = p.initial_state_with_current(knee0_deg, stance_current_a);
    let dt = 0.001;
    let mut out: Vec<StrideKnee> = vec![(f64::MAX, f64::MIN, 0.0, 0.0)];
    let mut was_swing = false;
    for k in 1..=(strides as f64 * stride_s / dt) as usize {
        let thigh = walk_thigh(k as f64 * dt, stride_s);
        let contact = det.update(&thigh, dt);
        let phase = det.phase();
        if was_swing && phase == DetectedPhase::Stance {
            out.push((f64::MAX, f64::MIN, 0.0, 0.0));
        }
        was_swing = phase == DetectedPhase::Swing;
        let current_a = if phase == DetectedPhase::Stance {
            stance_current_a
        } else {
            swing_current_a
        };
        let o = p.step(
            &mut state,
            &rorag_plant::PlantInput {
                thigh,
                current_a,
                contact,
            },
            dt,
        );
        let s = out.last_mut().unwrap();
        if phase == DetectedPhase::Stance && o.axial_load_n > 0.5 * 75.0 * G {
            s.0 = s.0.min(o.knee_deg);
            s.1 = s.1.max(o.knee_deg);
        }
        if phase == DetectedPhase::Swing {
            s.2 = s.2.max(o.knee_deg);
        }
        s.3 = o.knee_deg;
    }
    println!(
        "walk from knee {knee0_deg} deg, {stance_current_a} A in stance, {swing_current_a} A after; per stride (loaded min, loaded max, swing peak, end), deg:"
    );
    for s in &out {
        println!("  {:.3} {:.3} {:.1} {:.3}", s.0, s.1, s.2, s.3);
    }
    out
}

/// A heel strike on a knee flexed 8 deg (body weight ~30 N m of knee
/// moment): a 2 A damper holds it through stance, a 0 A one lets it buckle.
#[test]
fn walk_loaded_flexed_knee_holds_at_2_a_and_buckles_at_0_a() {
    let held = template_walk(8.0, 2.0, 0.0, 1)[0];
    assert!(
        held.1 - held.0 < 0.01 && (held.0 - 8.0).abs() < 0.01,
        "{held:?}"
    );
    let buckled = template_walk(8.0, 0.0, 0.0, 1)[0];
    assert!(buckled.1 > 40.0, "did not buckle: {buckled:?}");
}

/// A periodic walk from a straight knee held in stance: straight under load
/// in every stance, and bent by the forefoot rocker in pre-swing, free from
/// then on, far past 15 deg: pre-swing is what flexes a walking knee (with
/// the rocker off, the thigh's motion alone bends it much less). A free
/// knee over-flexes and is still flexed at the next heel strike: a swing
/// needs a damper law (and a constant current holds the knee where it
/// stops, on the yield torque).
#[test]
fn walk_bends_the_knee_in_pre_swing_and_stays_straight_in_stance() {
    let strides = template_walk(0.0, 2.0, 0.0, 5);
    assert!(strides.len() >= 5, "{} strides", strides.len());
    let first = strides[0];
    assert!(first.1 < 0.5, "stance not straight: {first:?}");
    assert!(first.2 > 60.0, "swing peak {}", first.2);
    let no_rocker = template_walk_with(0.0, 2.0, 0.0, 1, |c| c.forefoot.stiffness_n_per_m = 1e-9);
    assert!(
        no_rocker[0].2 < 0.5 * first.2,
        "without the rocker {} vs {}",
        no_rocker[0].2,
        first.2
    );
}

/// A damper held (stuck) knee reports the holding torque, within the yield
/// torque, and dissipates nothing.
#[test]
fn stuck_damper_reports_holding_torque() {
    let cfg = PlantConfig::default();
    let p = plant(&cfg);
    let mut state = p.initial_state_with_current(30.0, 1.0);
    let o = run(&p, &mut state, 0.001, 100, |_| {
        still(0.0, 1.0, Contact::Swing)
    });
    let o = o.last().unwrap();
    let s = &cfg.shank;
    let gravity = s.mass_kg * G * s.com_from_knee_m * 30.0_f64.to_radians().sin();
    println!(
        "holding {:.4} N m, gravity {gravity:.4} N m",
        o.damper_torque_nm
    );
    assert!(o.stuck && (o.knee_deg - 30.0).abs() < 1e-12 && o.damper_power_w == 0.0);
    // Gravity extends the knee; the damper holds with an equal flexing torque.
    assert!((o.damper_torque_nm - gravity).abs() < 1e-9);
    assert!(o.damper_torque_nm < cfg.damper.yield_torque_nm(1.0));
}

#[test]
fn damper_law_matches_its_definition() {
    let d = MrDamperConfig::default();
    assert!((d.yield_torque_nm(0.0) - 0.5).abs() < 1e-12);
    assert!((d.yield_torque_nm(2.0) - 50.0).abs() < 1e-12);
    assert!((d.yield_torque_nm(5.0) - 50.0).abs() < 1e-12); // clamped to i_max
    assert_eq!(d.yield_torque_nm(f64::NAN), d.yield_torque_nm(0.0));
    assert!((d.viscous_nm_s_per_rad(2.0) - 1.2).abs() < 1e-12);
    // Equivalent damping tau / rate, N m s / rad (the LegSim sanity check).
    let eq = |i: f64, w: f64| -d.slip_torque_nm(i, w) / w;
    println!(
        "equivalent damping: 0.5 A at 1 rad/s {:.1}, 2 A at 1 rad/s {:.1}, 2 A at 0.25 rad/s {:.1}",
        eq(0.5, 1.0),
        eq(2.0, 1.0),
        eq(2.0, 0.25)
    );
    assert!((15.0..25.0).contains(&eq(0.5, 1.0)));
    assert!((45.0..55.0).contains(&eq(2.0, 1.0)));
    assert!((180.0..220.0).contains(&eq(2.0, 0.25)));
    let _ = Plant::new(&PlantConfig::default()).unwrap();
}

/// Independent check of the equation of motion's base-excitation terms: a
/// knee locked by the damper makes a rigid leg, and the torque the damper
/// then holds must equal the Newton-Euler torque about the knee computed
/// from the shank's centre-of-mass trajectory, differentiated numerically
/// (thigh 25 deg at 1 Hz; bench with the hip fixed, walk with the gait
/// model's hip bobbing).
#[test]
fn locked_knee_holding_torque_matches_newton_euler() {
    for variant in [PlantVariant::Bench, PlantVariant::Walk] {
        let cfg = PlantConfig {
            variant,
            ..PlantConfig::default()
        };
        let p = plant(&cfg);
        let (s, l_t) = (cfg.shank, cfg.thigh_length_m);
        let knee = 20.0_f64.to_radians();
        let thigh_at = |t: f64| sine_thigh(t, 5.0, 25.0, 1.0).angle_deg.to_radians();
        let body = cfg.body;
        let hip_y = |th: f64| -> f64 {
            match variant {
                PlantVariant::Bench => 0.0,
                PlantVariant::Walk => {
                    let x = (th - body.gait_thigh_mean_deg.to_radians())
                        / body.gait_thigh_amplitude_deg.to_radians();
                    body.hip_vertical_amplitude_m * (1.0 - 2.0 * x * x)
                }
            }
        };
        // Knee and centre of mass positions, m.
        let knee_at = |t: f64| {
            let th = thigh_at(t);
            (l_t * th.sin(), hip_y(th) - l_t * th.cos())
        };
        let com_at = |t: f64| {
            let (kx, ky) = knee_at(t);
            let phi = thigh_at(t) - knee;
            (
                kx + s.com_from_knee_m * phi.sin(),
                ky - s.com_from_knee_m * phi.cos(),
            )
        };
        let h = 1e-4;
        let expected_at = |t: f64| {
            let (c0, c1, c2) = (com_at(t - h), com_at(t), com_at(t + h));
            let a = (
                (c2.0 - 2.0 * c1.0 + c0.0) / (h * h),
                (c2.1 - 2.0 * c1.1 + c0.1) / (h * h),
            );
            let phi_dd = (thigh_at(t + h) - 2.0 * thigh_at(t) + thigh_at(t - h)) / (h * h);
            let k = knee_at(t);
            let (rx, ry) = (c1.0 - k.0, c1.1 - k.1);
            let (fx, fy) = (s.mass_kg * a.0, s.mass_kg * (a.1 + G));
            // Counter-clockwise joint torque on the shank; flexion is clockwise.
            let ccw = s.inertia_about_com_kg_m2 * phi_dd + (rx * fy - ry * fx);
            -ccw
        };
        let mut state = p.initial_state_with_current(20.0, 2.0);
        let dt = 0.001;
        let mut worst = 0.0_f64;
        let mut peak = 0.0_f64;
        for k in 1..=2000 {
            let t = k as f64 * dt;
            let o = p.step(
                &mut state,
                &rorag_plant::PlantInput {
                    thigh: sine_thigh(t, 5.0, 25.0, 1.0),
                    current_a: 2.0,
                    contact: Contact::Swing,
                },
                dt,
            );
            assert!(o.stuck);
            // The reported torque is the last sub-step's, at its midpoint;
            // the first step has no earlier thigh sample to interpolate from.
            let expected = expected_at(t - 0.25 * dt);
            if k > 1 {
                worst = worst.max((o.damper_torque_nm - expected).abs());
            }
            peak = peak.max(expected.abs());
        }
        println!("{variant:?}: holding torque error {worst:.2e} N m (peak torque {peak:.2} N m)");
        assert!(worst < 1e-3 && peak > 5.0, "error {worst}");
    }
}

/// The load's knee moment is body weight times the knee's signed distance
/// from the ankle-hip line (computed here from the three joint positions),
/// and the axial load is body weight times the cosine between that line
/// and the shank.
#[test]
fn load_moment_is_weight_times_distance_from_ankle_hip_line() {
    let cfg = PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    };
    let p = plant(&cfg);
    let (l_t, l_s) = (cfg.thigh_length_m, cfg.shank.length_m);
    let weight = cfg.body.mass_kg * G;
    for (thigh, knee) in [
        (20.0_f64, 5.0_f64),
        (0.0, 30.0),
        (-15.0, 10.0),
        (25.0, 60.0),
        (10.0, 0.0),
    ] {
        let mut state = p.initial_state_with_current(knee, 2.0);
        let o = p.step(
            &mut state,
            &still(thigh, 2.0, Contact::Load { fraction: 0.5 }),
            0.001,
        );
        // Geometry at the end of the step (a knee beyond the yield moves).
        let (t, phi) = (thigh.to_radians(), (thigh - o.knee_deg).to_radians());
        let k = (l_t * t.sin(), -l_t * t.cos());
        let a = (k.0 + l_s * phi.sin(), k.1 - l_s * phi.cos());
        let len = a.0.hypot(a.1);
        let distance = (a.0 * k.1 - a.1 * k.0) / len;
        // The knee ahead of the hip-ankle line flexes: a x k > 0 when it is.
        let expected = 0.5 * weight * distance;
        let shank = ((k.0 - a.0) / l_s, (k.1 - a.1) / l_s);
        let axial = 0.5 * weight * (shank.0 * -a.0 + shank.1 * -a.1) / len;
        println!(
            "thigh {thigh} knee {knee}: moment {:.3} (expected {expected:.3}) N m, axial {:.1} ({axial:.1}) N",
            o.load_moment_nm, o.axial_load_n
        );
        assert!((o.load_moment_nm - expected).abs() < 1e-9);
        assert!((o.axial_load_n - axial).abs() < 1e-9);
        assert_eq!(expected > 1e-9, knee > 0.0);
    }
}

/// A purely viscous damper (no yield torque, `c` = 0.1 N m s/rad) makes the
/// shank a damped pendulum: successive peaks shrink by the logarithmic
/// decrement `2 pi z / sqrt(1 - z^2)`, `z = c / (2 sqrt(I_k m g r))`.
#[test]
fn viscous_damper_gives_the_damped_pendulum_decrement() {
    let c = 0.1;
    let cfg = PlantConfig {
        damper: MrDamperConfig {
            viscous_off_nm_s_per_rad: c,
            ..MrDamperConfig::off()
        },
        ..PlantConfig::default()
    };
    let p = plant(&cfg);
    let s = &cfg.shank;
    let z = c / (2.0 * (p.inertia_about_knee_kg_m2() * s.mass_kg * G * s.com_from_knee_m).sqrt());
    let expected = 2.0 * PI * z / (1.0 - z * z).sqrt();
    let mut state = p.initial_state(34.0);
    let out = run(&p, &mut state, 0.001, 6000, |_| {
        still(30.0, 0.0, Contact::Swing)
    });
    let x: Vec<f64> = out.iter().map(|o| o.knee_deg - 30.0).collect();
    let peaks: Vec<f64> = (1..x.len() - 1)
        .filter(|&k| x[k] > x[k - 1] && x[k] >= x[k + 1] && x[k] > 0.0)
        .map(|k| x[k])
        .collect();
    let decrement = (peaks[0] / peaks[3]).ln() / 3.0;
    println!("decrement {decrement:.4}, expected {expected:.4} (z {z:.4})");
    assert!((decrement - expected).abs() < 0.01 * expected);
}
