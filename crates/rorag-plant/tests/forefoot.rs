//! The forefoot rocker of the `walk` variant (docs/PLANT.md, "Pre-swing"):
//! the stance measures the hip's speed, pre-swing holds the forefoot within
//! friction, and the hold is what bends the knee.

mod support;

use rorag_plant::{Contact, PlantConfig, PlantInput, PlantVariant, ThighKinematics};
use support::plant;

const DT: f64 = 0.001;

fn walk() -> PlantConfig {
    PlantConfig {
        variant: PlantVariant::Walk,
        ..PlantConfig::default()
    }
}

/// A thigh moving at a constant rate from `from_deg`.
fn ramp(t_s: f64, from_deg: f64, rate_deg_s: f64) -> ThighKinematics {
    ThighKinematics {
        angle_deg: from_deg + rate_deg_s * t_s,
        rate_deg_s,
        accel_deg_s2: 0.0,
    }
}

/// A held straight knee over a stance of 0.6 s, the thigh from +20 to -16
/// deg: the ankle moves back by `(L_t + L_s)(sin 20 - sin(-16))` relative to
/// the hip, which is the distance the hip travelled over the planted foot.
#[test]
fn the_stance_measures_the_hip_speed_from_the_ankle_travel() {
    let cfg = walk();
    let p = plant(&cfg);
    let mut s = p.initial_state_with_current(0.0, 2.0);
    let (from, rate, stance_s) = (20.0, -60.0, 0.6);
    let n = (stance_s / DT).round() as usize;
    for k in 0..=n {
        let input = PlantInput {
            thigh: ramp(k as f64 * DT, from, rate),
            current_a: 2.0,
            contact: Contact::Stance,
        };
        p.step(&mut s, &input, DT);
    }
    assert_eq!(s.hip_speed_m_s(), 0.0, "nothing measured before pre-swing");
    let input = PlantInput {
        thigh: ramp((n + 1) as f64 * DT, from, rate),
        current_a: 2.0,
        contact: Contact::PreSwing { fraction: 1.0 },
    };
    let out = p.step(&mut s, &input, DT);
    let leg = cfg.thigh_length_m + cfg.shank.length_m;
    let end = from + rate * (n + 1) as f64 * DT;
    let want = leg * (from.to_radians().sin() - end.to_radians().sin()) / (stance_s + DT);
    println!("hip speed {:.4} m/s, expected {want:.4}", out.hip_speed_m_s);
    assert!(
        (out.hip_speed_m_s - want).abs() < 0.01 * want,
        "{}",
        out.hip_speed_m_s
    );
    assert!((0.8..1.0).contains(&want), "{want}");
}

/// In pre-swing the hip moves on over a held forefoot: with the damper
/// off the knee bends, and the traction on the forefoot stays within
/// friction (`mu N`), backwards (the leg drags the foot forward).
#[test]
fn pre_swing_bends_a_free_knee_within_friction() {
    let cfg = walk();
    let p = plant(&cfg);
    let mut s = p.initial_state_with_current(0.0, 2.0);
    // Stance: measure the hip speed.
    for k in 0..=600 {
        let input = PlantInput {
            thigh: ramp(k as f64 * DT, 20.0, -60.0),
            current_a: 2.0,
            contact: Contact::Stance,
        };
        p.step(&mut s, &input, DT);
    }
    let limit =
        |fraction: f64| cfg.forefoot.friction_coefficient * fraction * cfg.body.mass_kg * 9.81;
    let mut max_knee = 0.0_f64;
    let (mut forward, mut backward) = (0.0_f64, 0.0_f64);
    for k in 0..100 {
        let fraction = 1.0 - k as f64 / 100.0;
        let input = PlantInput {
            thigh: ThighKinematics::still(-16.0),
            current_a: 0.0,
            contact: Contact::PreSwing { fraction },
        };
        let o = p.step(&mut s, &input, DT);
        assert!(
            o.forefoot_traction_n.abs() <= limit(fraction) + 1e-9,
            "{} beyond {}",
            o.forefoot_traction_n,
            limit(fraction)
        );
        forward = forward.max(o.forefoot_traction_n);
        backward = backward.max(-o.forefoot_traction_n);
        max_knee = max_knee.max(o.knee_deg);
    }
    println!(
        "knee after 0.1 s of pre-swing with the thigh still: {max_knee:.1} deg; traction back {backward:.1} N, forward {forward:.2} N"
    );
    // Backwards, but for the contact's own small ringing.
    assert!(forward < 0.05 * backward, "{forward} vs {backward}");
    assert!(max_knee > 2.0, "the knee did not bend: {max_knee}");
    // Off the forefoot the traction is gone.
    let o = p.step(
        &mut s,
        &PlantInput {
            thigh: ThighKinematics::still(-16.0),
            current_a: 0.0,
            contact: Contact::Swing,
        },
        DT,
    );
    assert_eq!(o.forefoot_traction_n, 0.0);
}

/// A knee held at 2 A against a forefoot held by friction: the forefoot
/// slides (the traction sits at the limit) and the knee bends much less
/// than a free one, which body weight then buckles (the load is full
/// throughout here, unlike a real pre-swing's).
#[test]
fn a_held_knee_makes_the_forefoot_slide() {
    let cfg = walk();
    let p = plant(&cfg);
    let bend = |current_a: f64| {
        let mut s = p.initial_state_with_current(0.0, current_a);
        for k in 0..=600 {
            let input = PlantInput {
                thigh: ramp(k as f64 * DT, 20.0, -60.0),
                current_a,
                contact: Contact::Stance,
            };
            p.step(&mut s, &input, DT);
        }
        let mut knee = 0.0_f64;
        let mut at_limit = 0;
        for _ in 0..100 {
            let input = PlantInput {
                thigh: ThighKinematics::still(-16.0),
                current_a,
                contact: Contact::PreSwing { fraction: 1.0 },
            };
            let o = p.step(&mut s, &input, DT);
            knee = knee.max(o.knee_deg);
            let limit = cfg.forefoot.friction_coefficient * cfg.body.mass_kg * 9.81;
            at_limit += usize::from((o.forefoot_traction_n.abs() - limit).abs() < 1e-6);
        }
        (knee, at_limit)
    };
    let (free, _) = bend(0.0);
    let (held, slid) = bend(2.0);
    println!("bend free {free:.2} deg, held {held:.2} deg, {slid} steps sliding");
    assert!(held < 0.2 * free, "held {held} vs free {free}");
    assert!(slid > 10, "{slid}");
}

/// The bench has no ground: pre-swing contact changes nothing.
#[test]
fn the_bench_ignores_pre_swing() {
    let p = plant(&PlantConfig::default());
    let mut a = p.initial_state(10.0);
    let mut b = p.initial_state(10.0);
    for _ in 0..200 {
        let mut input = PlantInput {
            thigh: ThighKinematics::still(5.0),
            current_a: 0.0,
            contact: Contact::Swing,
        };
        let oa = p.step(&mut a, &input, DT);
        input.contact = Contact::PreSwing { fraction: 1.0 };
        let ob = p.step(&mut b, &input, DT);
        assert_eq!(oa, ob);
    }
}
