//! The step never panics and never reports a non-finite number, whatever
//! it is fed; non-finite inputs are handled as documented.

mod support;

use proptest::prelude::*;
use rorag_plant::{
    Contact, Plant, PlantConfig, PlantInput, PlantOutput, PlantVariant, ThighKinematics,
};
use support::{plant, still};

fn all_finite(o: &PlantOutput) -> bool {
    [
        o.knee_deg,
        o.knee_rate_deg_s,
        o.shank_deg,
        o.axial_load_n,
        o.load_moment_nm,
        o.damper_torque_nm,
        o.damper_power_w,
        o.effective_current_a,
        o.coil_power_w,
        o.extension_impact_deg_s,
        o.flexion_impact_deg_s,
        o.forefoot_traction_n,
        o.hip_speed_m_s,
    ]
    .iter()
    .all(|x| x.is_finite())
}

/// Any f64: finite of any size, 0, subnormal, infinite, NaN.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::ANY,
        -200.0..200.0_f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(1e300),
        Just(-1e300),
    ]
}

fn any_contact() -> impl Strategy<Value = Contact> {
    prop_oneof![
        Just(Contact::Swing),
        Just(Contact::Stance),
        any_f64().prop_map(|fraction| Contact::Load { fraction }),
        any_f64().prop_map(|fraction| Contact::PreSwing { fraction }),
    ]
}

fn any_input() -> impl Strategy<Value = (PlantInput, f64)> {
    (
        any_f64(),
        any_f64(),
        any_f64(),
        any_f64(),
        any_contact(),
        prop_oneof![any_f64(), 0.0..0.05_f64],
    )
        .prop_map(|(angle, rate, accel, current, contact, dt)| {
            (
                PlantInput {
                    thigh: ThighKinematics {
                        angle_deg: angle,
                        rate_deg_s: rate,
                        accel_deg_s2: accel,
                    },
                    current_a: current,
                    contact,
                },
                dt,
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn step_output_is_always_finite(
        walk in any::<bool>(),
        knee0 in any_f64(),
        inputs in prop::collection::vec(any_input(), 1..40),
    ) {
        let cfg = PlantConfig {
            variant: if walk { PlantVariant::Walk } else { PlantVariant::Bench },
            ..PlantConfig::default()
        };
        let p = plant(&cfg);
        let mut state = p.initial_state(knee0);
        for (input, dt) in &inputs {
            let o = p.step(&mut state, input, *dt);
            prop_assert!(all_finite(&o), "{o:?} from {input:?}, dt {dt}");
            prop_assert!(o.knee_deg >= cfg.stops.extension_deg && o.knee_deg <= cfg.stops.flexion_deg);
            prop_assert!(o.effective_current_a >= 0.0 && o.effective_current_a <= cfg.damper.max_current_a);
            prop_assert!(o.damper_power_w >= 0.0);
        }
    }
}

/// A non-finite thigh keeps the last valid kinematics: the run is the same
/// as one fed that last sample again.
#[test]
fn non_finite_thigh_keeps_last_valid_kinematics() {
    let p = plant(&PlantConfig::default());
    let good = PlantInput {
        thigh: ThighKinematics {
            angle_deg: 20.0,
            rate_deg_s: 50.0,
            accel_deg_s2: -100.0,
        },
        current_a: 0.3,
        contact: Contact::Swing,
    };
    let mut a = p.initial_state(30.0);
    let mut b = p.initial_state(30.0);
    p.step(&mut a, &good, 0.01);
    p.step(&mut b, &good, 0.01);
    for bad in [f64::NAN, f64::INFINITY] {
        let mut broken = good;
        broken.thigh.rate_deg_s = bad;
        let oa = p.step(&mut a, &broken, 0.01);
        let ob = p.step(&mut b, &good, 0.01);
        assert_eq!(oa, ob);
    }
}

/// A non-finite current keeps the last valid command (not 0 A): the coil
/// keeps rising towards it.
#[test]
fn non_finite_current_keeps_last_valid_command() {
    let p = plant(&PlantConfig::default());
    let mut s = p.initial_state(10.0);
    p.step(&mut s, &still(10.0, 1.5, Contact::Swing), 0.005);
    for _ in 0..20 {
        p.step(&mut s, &still(10.0, f64::NAN, Contact::Swing), 0.005);
    }
    assert_eq!(s.command_a(), 1.5);
    assert!((s.effective_current_a() - 1.5).abs() < 0.01);
}

/// A non-positive or non-finite dt advances no time; an oversized one is cut
/// and flagged.
#[test]
fn degenerate_dt_is_harmless() {
    let p = plant(&PlantConfig::default());
    let mut s = p.initial_state(40.0);
    let before = s;
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let o = p.step(&mut s, &still(0.0, 0.0, Contact::Swing), dt);
        assert_eq!(o.knee_deg, before.knee_deg());
        assert!(!o.dt_clamped);
    }
    let o = p.step(&mut s, &still(0.0, 0.0, Contact::Swing), 10.0);
    assert!(o.dt_clamped && o.knee_deg < 40.0);
}

/// Two plants from one configuration, and one plant driving two states,
/// give identical results: the plant holds no hidden state.
#[test]
fn one_plant_drives_many_states() {
    let cfg = PlantConfig::default();
    let (p1, p2) = (plant(&cfg), Plant::new(&cfg).unwrap());
    let mut a = p1.initial_state(50.0);
    let mut b = p1.initial_state(50.0);
    let mut c = p2.initial_state(50.0);
    for k in 0..500 {
        let input = still(10.0 * (k as f64 * 0.01).sin(), 0.2, Contact::Swing);
        let oa = p1.step(&mut a, &input, 0.004);
        let ob = p1.step(&mut b, &input, 0.004);
        let oc = p2.step(&mut c, &input, 0.004);
        assert_eq!(oa, ob);
        assert_eq!(oa, oc);
    }
}
