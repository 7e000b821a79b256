//! Bad input (docs/IMU.md §4): saturation, a dead axis, a gap, NaN, a time
//! that does not increase, each flagged and counted, the angle finite and
//! what the rules say it is; and, for any input at all, never a non-finite
//! output (proptest).

use proptest::prelude::*;
use rorag_imu::{Estimator, ImuConfig, ImuFlags, ImuSample};

const G: f64 = 9.80665;
const DT: f64 = 0.005;

/// A still thigh at `theta_deg`, with a little deterministic noise on every
/// axis (a live sensor: no axis repeats).
fn still(k: u64, theta_deg: f64) -> ImuSample {
    let th = theta_deg.to_radians();
    let n = |a: f64| 1e-3 * (k as f64 * a).sin();
    ImuSample {
        t_s: k as f64 * DT,
        acc_m_s2: [G * th.sin() + n(1.3), n(1.7), G * th.cos() + n(2.1)],
        gyro_rad_s: [
            1e-4 * n(0.7) * 1e3,
            1e-4 * n(1.1) * 1e3,
            1e-4 * n(0.3) * 1e3,
        ],
    }
}

fn settled(theta_deg: f64, samples: u64) -> Estimator {
    let mut e = Estimator::new(&ImuConfig::default()).unwrap();
    for k in 0..samples {
        let out = e.step(still(k, theta_deg));
        assert!(out.is_valid());
    }
    e
}

#[test]
fn a_saturated_accelerometer_is_flagged_and_the_gyro_carries_the_angle() {
    let mut e = settled(10.0, 400);
    let full = ImuConfig::default().sensor.acc_full_scale_m_s2;
    for k in 400..420 {
        let mut s = still(k, 10.0);
        s.acc_m_s2[1] = full;
        let out = e.step(s);
        assert!(out.flags.any(ImuFlags::ACC_SATURATED), "{k}");
        assert!(out.flags.any(ImuFlags::ACC_UNUSED), "{k}");
        assert!(out.is_valid(), "{k}");
        assert!(
            (out.thigh_deg - 10.0).abs() <= 0.05,
            "{k}: {}",
            out.thigh_deg
        );
    }
    assert_eq!(e.counters().acc_saturated, 20);
}

#[test]
fn a_saturated_gyro_holds_the_rate_for_a_gap_then_the_estimate_is_invalid() {
    let mut e = settled(-5.0, 400);
    let cfg = ImuConfig::default();
    let full = cfg.sensor.gyro_full_scale_rad_s;
    let held = (cfg.estimator.max_gap_s / DT).floor() as u64;
    let mut last = f64::NAN;
    for k in 400..400 + held + 3 {
        let mut s = still(k, -5.0);
        s.gyro_rad_s[0] = -full;
        let out = e.step(s);
        assert!(
            out.flags
                .any(ImuFlags::GYRO_SATURATED | ImuFlags::GYRO_HELD),
            "{k}"
        );
        assert!(out.thigh_deg.is_finite());
        // The rule: held while the last good gyro reading (row 399) is at
        // most max_gap_s old.
        if k as f64 * DT - 399.0 * DT <= cfg.estimator.max_gap_s {
            assert!(out.is_valid(), "{k}: held within max_gap_s");
            assert!(
                (out.thigh_deg + 5.0).abs() <= 0.05,
                "{k}: {}",
                out.thigh_deg
            );
            last = out.thigh_deg;
        } else {
            assert!(!out.is_valid(), "{k}: lost after max_gap_s");
            assert_eq!(out.thigh_deg, last, "{k}: the last estimate held");
        }
    }
    // Back: a restart from the accelerometer.
    let out = e.step(still(400 + held + 3, -5.0));
    assert!(out.is_valid() && out.flags.any(ImuFlags::RESTART));
    assert!((out.thigh_deg + 5.0).abs() <= 0.05);
}

#[test]
fn a_stuck_axis_is_dead_after_the_configured_repeats() {
    let limit = u64::from(ImuConfig::default().sensor.dead_axis_samples);
    let mut e = settled(0.0, 400);
    for k in 400..400 + limit + 10 {
        let mut s = still(k, 0.0);
        s.acc_m_s2[2] = 9.5; // the z axis stuck at one code
        let out = e.step(s);
        let dead = out.flags.any(ImuFlags::ACC_DEAD_AXIS);
        // The limit-th equal reading is the first dead one.
        assert_eq!(dead, k + 1 >= 400 + limit, "{k}");
        assert!(out.is_valid() && out.thigh_deg.is_finite());
    }
    assert_eq!(e.counters().acc_dead_axis, 11);
}

#[test]
fn a_gap_restarts_from_the_accelerometer() {
    let mut e = settled(0.0, 400);
    // One second later, the thigh now at 30 deg.
    let mut s = still(600, 30.0);
    s.t_s = 399.0 * DT + 1.0;
    let out = e.step(s);
    assert!(out.flags.any(ImuFlags::GAP) && out.flags.any(ImuFlags::RESTART));
    assert!((out.thigh_deg - 30.0).abs() <= 0.05, "{}", out.thigh_deg);
    assert_eq!(e.counters().gaps, 1);
}

#[test]
fn nan_and_bad_time_are_flagged_never_passed_on() {
    let mut e = settled(12.0, 400);
    let mut s = still(400, 12.0);
    s.gyro_rad_s[2] = f64::NAN;
    let out = e.step(s);
    assert!(out.flags.any(ImuFlags::NON_FINITE) && out.flags.any(ImuFlags::GYRO_HELD));
    assert!((out.thigh_deg - 12.0).abs() <= 0.05);
    let mut s = still(401, 12.0);
    s.acc_m_s2[0] = f64::INFINITY;
    let out = e.step(s);
    assert!(out.flags.any(ImuFlags::NON_FINITE) && out.flags.any(ImuFlags::ACC_UNUSED));
    assert!((out.thigh_deg - 12.0).abs() <= 0.05);
    let before = e.step(still(402, 12.0));
    for t in [f64::NAN, f64::NEG_INFINITY, 402.0 * DT, 0.0] {
        let mut s = still(403, 12.0);
        s.t_s = t;
        let out = e.step(s);
        assert!(out.flags.any(ImuFlags::TIME_REFUSED), "{t}");
        assert_eq!(
            out.thigh_deg, before.thigh_deg,
            "{t}: the last output repeats"
        );
    }
    assert_eq!(e.counters().time_refused, 4);
    assert_eq!(e.counters().non_finite, 2);
}

#[test]
fn no_estimate_before_a_usable_sample() {
    let mut e = Estimator::new(&ImuConfig::default()).unwrap();
    let mut s = still(0, 0.0);
    s.acc_m_s2 = [f64::NAN; 3];
    let out = e.step(s);
    assert!(!out.is_valid());
    assert_eq!(out.thigh_deg, 0.0);
    let out = e.step(still(1, 7.0));
    assert!(out.is_valid() && out.flags.any(ImuFlags::RESTART));
    assert!((out.thigh_deg - 7.0).abs() <= 0.05);
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(1e300),
    ]
}

fn any_sample() -> impl Strategy<Value = (f64, [f64; 3], [f64; 3])> {
    (
        prop_oneof![4 => 0.0..0.05f64, 1 => any_f64()],
        [any_f64(), any_f64(), any_f64()],
        [any_f64(), any_f64(), any_f64()],
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn the_step_never_yields_a_non_finite_value(steps in prop::collection::vec(any_sample(), 1..300)) {
        let mut e = Estimator::new(&ImuConfig::default()).unwrap();
        let mut t = 0.0;
        for (dt_or_t, acc, gyro) in steps {
            // Mostly increasing time; sometimes any value at all.
            t = if (0.0..0.05).contains(&dt_or_t) { t + dt_or_t } else { dt_or_t };
            let out = e.step(ImuSample { t_s: t, acc_m_s2: acc, gyro_rad_s: gyro });
            prop_assert!(out.thigh_deg.is_finite());
            prop_assert!(out.thigh_rate_deg_s.is_finite());
            prop_assert!(out.gyro_bias_deg_s.is_finite());
            prop_assert!(out.thigh_deg.abs() <= 180.0);
        }
    }
}
