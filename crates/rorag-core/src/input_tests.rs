//! Unit tests of `input.rs`: the input check and the time model.

use super::*;

const MS: u64 = 1_000_000;

fn s(t_ns: u64, thigh_deg: f64) -> Sample {
    Sample {
        t_ns,
        thigh_deg,
        knee_deg: f64::NAN,
        axial_load_n: f64::NAN,
    }
}

/// A model whose last accepted stamp is `last`.
fn after(last: u64) -> TimeModel {
    let mut m = TimeModel::new();
    m.admit(&s(last, 0.0), &FilterConfig::default()).unwrap();
    m
}

#[test]
fn refuses_time_not_after_last() {
    let cfg = FilterConfig::default();
    assert!(TimeModel::new().check(&s(5, 0.0), &cfg).is_ok());
    assert_eq!(
        after(5).check(&s(5, 0.0), &cfg),
        Err(Rejection::TimeNotIncreasing {
            last_accepted_ns: 5
        })
    );
    assert!(after(5).check(&s(6, 0.0), &cfg).is_ok());
}

#[test]
fn refuses_bad_thigh_in_order_time_first() {
    let cfg = FilterConfig::default();
    assert_eq!(
        TimeModel::new().check(&s(1, f64::NAN), &cfg),
        Err(Rejection::ThighNotFinite)
    );
    assert_eq!(
        TimeModel::new().check(&s(1, 181.0), &cfg),
        Err(Rejection::ThighOutOfRange { limit_deg: 180.0 })
    );
    assert!(matches!(
        after(1).check(&s(1, f64::NAN), &cfg),
        Err(Rejection::TimeNotIncreasing { .. })
    ));
}

#[test]
fn knee_usable_limits() {
    assert!(knee_usable(10.0, 180.0));
    assert!(!knee_usable(f64::NAN, 180.0));
    assert!(!knee_usable(181.0, 180.0));
}

/// Feeds `stamps` and returns which were accepted (and as a restart).
fn run(stamps: &[u64]) -> (TimeModel, [Option<bool>; 32]) {
    let cfg = FilterConfig::default();
    let mut m = TimeModel::new();
    let mut out = [None; 32];
    for (i, &t) in stamps.iter().enumerate() {
        out[i] = m.admit(&s(t, 0.0), &cfg).ok().map(|a| a.clock_restart);
    }
    (m, out)
}

#[test]
fn the_k_th_agreeing_old_sample_restarts_the_clock() {
    let k = FilterConfig::default().clock_restart_samples as usize;
    let mut stamps = [0u64; 12];
    stamps[0] = 10_000 * MS;
    for (i, t) in stamps.iter_mut().enumerate().skip(1) {
        *t = i as u64 * MS;
    }
    let (m, out) = run(&stamps);
    assert_eq!(out[0], Some(false));
    for o in &out[1..k] {
        assert_eq!(*o, None, "refused until the run is K long");
    }
    assert_eq!(out[k], Some(true), "the K-th restarts");
    for o in &out[k + 1..12] {
        assert_eq!(*o, Some(false), "then a normal stream");
    }
    // Model time: restart advances by the run's span, (K - 1) ms.
    assert_eq!(m.model_ns(), (k as u64 - 1) * MS + (11 - k as u64) * MS);
}

#[test]
fn duplicates_spacing_and_bad_angles_break_the_run() {
    let cfg = FilterConfig::default();
    let k = cfg.clock_restart_samples;
    let mut m = TimeModel::new();
    m.admit(&s(u64::MAX, 0.0), &cfg).unwrap();
    // Duplicate stamps never build a run.
    for _ in 0..3 * k {
        assert!(m.admit(&s(5 * MS, 0.0), &cfg).is_err());
        assert!(m.restart_run_len() <= 1);
    }
    // Spacing beyond max_gap_s restarts the run at 1.
    let gap = (cfg.max_gap_s * 1e9) as u64 + 1;
    for i in 1..=3 * u64::from(k) {
        assert!(m.admit(&s(5 * MS + i * gap, 0.0), &cfg).is_err());
        assert_eq!(m.restart_run_len(), 1);
    }
    // A bad angle ends a run.
    let base = 10_000 * MS;
    for i in 0..u64::from(k) - 1 {
        assert!(m.admit(&s(base + i * MS, 0.0), &cfg).is_err());
    }
    assert!(m.admit(&s(base + 10 * MS, f64::NAN), &cfg).is_err());
    assert_eq!(m.restart_run_len(), 0);
    assert!(m.admit(&s(base + 11 * MS, 0.0), &cfg).is_err());
    assert_eq!(m.restart_run_len(), 1);
}

#[test]
fn check_is_pure_and_agrees_with_admit() {
    let cfg = FilterConfig::default();
    let mut m = TimeModel::new();
    m.admit(&s(u64::MAX, 0.0), &cfg).unwrap();
    for i in 0..10u64 {
        let x = s(i * MS, 0.0);
        let before = m;
        let c = m.check(&x, &cfg);
        assert_eq!(m, before);
        assert_eq!(m.admit(&x, &cfg), c);
    }
}

#[test]
fn an_axial_load_is_usable_within_the_limit_only() {
    assert_eq!(axial_load_usable(700.0), Some(700.0));
    assert_eq!(axial_load_usable(-250.0), Some(-250.0));
    assert_eq!(axial_load_usable(0.0), Some(0.0));
    assert_eq!(
        axial_load_usable(AXIAL_LOAD_LIMIT_N),
        Some(AXIAL_LOAD_LIMIT_N)
    );
    assert_eq!(
        axial_load_usable(-AXIAL_LOAD_LIMIT_N),
        Some(-AXIAL_LOAD_LIMIT_N)
    );
    for bad in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        AXIAL_LOAD_LIMIT_N.next_up(),
        -2.0e4,
    ] {
        assert_eq!(axial_load_usable(bad), None, "{bad}");
    }
}

#[test]
fn a_thigh_at_exactly_the_angle_limit_is_accepted() {
    let cfg = FilterConfig::default();
    let limit = cfg.angle_limit_deg;
    assert!(TimeModel::new().check(&s(1, limit), &cfg).is_ok());
    assert!(TimeModel::new().check(&s(1, -limit), &cfg).is_ok());
    assert_eq!(
        TimeModel::new().check(&s(1, limit.next_up()), &cfg),
        Err(Rejection::ThighOutOfRange { limit_deg: limit })
    );
}

/// An interval of exactly `max_gap_s` is still a sample period: the
/// filters go on; a nanosecond more is a gap.
#[test]
fn an_interval_of_exactly_max_gap_is_no_gap() {
    let cfg = FilterConfig::default();
    let gap_ns = max_gap_ns(&cfg);
    assert_eq!(gap_ns as f64 * 1e-9, cfg.max_gap_s);
    let a = after(MS).check(&s(MS + gap_ns, 0.0), &cfg).unwrap();
    assert!(!a.gap);
    assert_eq!((a.dt_s, a.model_ns), (cfg.max_gap_s, gap_ns));
    let a = after(MS).check(&s(MS + gap_ns + 1, 0.0), &cfg).unwrap();
    assert!(a.gap);
    assert_eq!((a.dt_s, a.model_ns), (cfg.max_gap_s, gap_ns));
}

/// A restart run longer than `max_gap_s` (each spacing within it)
/// advances the model by `max_gap_s`, no more.
#[test]
fn a_restart_advances_by_at_most_max_gap() {
    let cfg = FilterConfig::default();
    let k = u64::from(cfg.clock_restart_samples);
    let mut m = after(10_000 * MS);
    let before = m.model_ns();
    let mut last = None;
    for i in 0..k {
        last = Some(m.admit(&s(i * 90 * MS, 0.0), &cfg));
    }
    let a = last.unwrap().unwrap();
    assert!(a.clock_restart);
    assert_eq!(a.dt_s, cfg.max_gap_s);
    assert_eq!(m.model_ns() - before, max_gap_ns(&cfg));
}
