//! SPEC 5 and 7: no input makes the generator panic or emit anything out of
//! bounds; rejected samples are counted and never reach the model.

use proptest::prelude::*;
use rorag_core::{Config, Generator, Sample, Status, SyncMode};

fn check(g: &Generator, o: &rorag_core::Output) -> Result<(), TestCaseError> {
    let d = &g.config().damper;
    prop_assert!(o.thigh_ref_deg.is_finite() && o.knee_ref_deg.is_finite());
    prop_assert!(o.omega_rad_s.is_finite() && o.omega_rad_s > 0.0);
    prop_assert!(o.damper_current_a >= d.i_min_a && o.damper_current_a <= d.i_max_a);
    let gait = &g.config().gait;
    prop_assert!(o.thigh_ref_deg >= -gait.thigh_offset_deg - 1.0);
    prop_assert!(o.thigh_ref_deg <= gait.thigh_amplitude_deg - gait.thigh_offset_deg + 1.0);
    prop_assert!(o.knee_ref_deg >= gait.knee_offset_deg - 1.0);
    prop_assert!(o.knee_ref_deg <= gait.knee_offset_deg + gait.knee_swing_extension() + 1.0);
    Ok(())
}

fn sample_strategy() -> impl Strategy<Value = (u64, u64, u64)> {
    (any::<u64>(), any::<u64>(), any::<u64>())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Arbitrary bit patterns for angles and timestamps.
    #[test]
    fn arbitrary_bits_never_panic(samples in prop::collection::vec(sample_strategy(), 1..300), mode in 0u8..3) {
        let mut cfg = Config::default();
        cfg.sync.mode = SyncMode::from_code(mode).unwrap();
        let mut g = Generator::new(&cfg).unwrap();
        for (t, a, b) in samples {
            let o = g.process(Sample { t_ns: t, thigh_deg: f64::from_bits(a), knee_deg: f64::from_bits(b) });
            check(&g, &o)?;
        }
    }

    /// Plausible walking with random glitches, jittered and irregular rates.
    #[test]
    fn glitchy_walk_stays_in_bounds(
        steps in prop::collection::vec((1u64..20_000_000, -100.0..100.0f64, any::<u64>(), 0u8..20), 100..2000),
        mode in 0u8..3,
    ) {
        let mut cfg = Config::default();
        cfg.sync.mode = SyncMode::from_code(mode).unwrap();
        let mut g = Generator::new(&cfg).unwrap();
        let mut t = 0u64;
        let mut rejected = 0;
        for (dt, thigh, bits, glitch) in steps {
            t = t.saturating_add(dt);
            let thigh = match glitch { 0 => f64::from_bits(bits), 1 => f64::NAN, _ => thigh };
            let ts = if glitch == 2 { t / 2 } else { t };
            let o = g.process(Sample { t_ns: ts, thigh_deg: thigh, knee_deg: thigh * 0.5 });
            if o.status.has(Status::REJECTED) { rejected += 1; }
            check(&g, &o)?;
        }
        prop_assert_eq!(g.counters().rejected, rejected);
    }
}

#[test]
fn rejections_are_counted_and_bursts_enter_the_safe_state() {
    let cfg = Config::default();
    let mut g = Generator::new(&cfg).unwrap();
    let ok = |k: u64| Sample {
        t_ns: k * 1_000_000,
        thigh_deg: 10.0,
        knee_deg: 5.0,
    };
    g.process(ok(1));
    let before = *g.cpg_state();
    // NaN, out of range, timestamp not after the last one.
    for s in [
        Sample {
            thigh_deg: f64::NAN,
            ..ok(2)
        },
        Sample {
            thigh_deg: 181.0,
            ..ok(3)
        },
        Sample {
            thigh_deg: f64::INFINITY,
            ..ok(4)
        },
        ok(1),
        ok(0),
    ] {
        let o = g.process(s);
        assert!(o.status.has(Status::REJECTED));
        assert!(!o.status.has(Status::SAFE_STATE));
    }
    assert_eq!(g.counters().rejected, 5);
    assert_eq!(
        *g.cpg_state(),
        before,
        "rejected samples never reach the model"
    );
    for k in 0..cfg.filter.reject_burst_limit {
        let o = g.process(Sample {
            thigh_deg: f64::NAN,
            ..ok(10 + u64::from(k))
        });
        if g.counters().consecutive_rejected >= cfg.filter.reject_burst_limit {
            assert!(o.status.has(Status::SAFE_STATE));
            assert_eq!(o.damper_current_a, cfg.damper.i_safe_a);
        }
    }
    let o = g.process(ok(100));
    assert!(
        !o.status.has(Status::REJECTED) && !o.status.has(Status::SAFE_STATE),
        "recovers"
    );
    assert!(
        !o.status.has(Status::GAP),
        "99 ms since the last accepted sample is within max_gap"
    );
    let o = g.process(ok(300));
    assert!(o.status.has(Status::GAP), "200 ms is a gap");
}

#[test]
fn sensor_timeout_enters_the_safe_state_until_the_next_sample() {
    let cfg = Config::default();
    let mut g = Generator::new(&cfg).unwrap();
    g.process(Sample {
        t_ns: 1_000_000,
        thigh_deg: 10.0,
        knee_deg: 5.0,
    });
    let o = g.sensor_timeout();
    assert!(o.status.has(Status::SAFE_STATE | Status::SENSOR_STALE));
    assert_eq!(o.damper_current_a, cfg.damper.i_safe_a);
    let o = g.process(Sample {
        t_ns: 2_000_000,
        thigh_deg: 10.0,
        knee_deg: 5.0,
    });
    assert!(!o.status.has(Status::SAFE_STATE));
}

#[test]
fn missing_knee_gives_the_safe_current_and_a_flag() {
    let cfg = Config::default();
    let mut g = Generator::new(&cfg).unwrap();
    let o = g.process(Sample {
        t_ns: 1,
        thigh_deg: 10.0,
        knee_deg: f64::NAN,
    });
    assert!(o.status.has(Status::KNEE_MISSING) && !o.status.has(Status::REJECTED));
    assert_eq!(o.damper_current_a, cfg.damper.i_safe_a);
}
