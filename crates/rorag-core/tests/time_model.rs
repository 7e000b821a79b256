//! The time model of MODEL.md §5 (`rorag_core::input`): one bad stamp or a sensor
//! clock that steps must not lock the sensor out.
//!
//! Each test reproduces a fault that, before the clock restart, refused every
//! later sample (the knee held at `i_safe` until the daemon restarted): a
//! stamp at `u64::MAX`, a +5 s glitch, a clock step back by 5 s, repeated
//! glitches. The stray-sample test pins the other side: a single old sample
//! (or `K - 1` of them) stays refused.

use rorag_core::{Config, Generator, Output, Sample, Status, SyncMode};

const MS: u64 = 1_000_000;
/// Sample period of the tests: 1 kHz, the daemon's default rate.
const PERIOD_NS: u64 = MS;
/// The daemon's default `deadline_ms`: recovery must fit well within it.
const DEFAULT_DEADLINE_NS: u64 = 20 * MS;

/// A walking thigh (T = 1.1 s, 40 deg swing) and knee at time `t_s`.
fn walk(t_ns: u64, t_s: f64) -> Sample {
    let ph = 2.0 * core::f64::consts::PI * t_s / 1.1;
    Sample {
        t_ns,
        thigh_deg: 10.0 + 20.0 * ph.cos(),
        knee_deg: 30.0 - 30.0 * ph.cos(),
        axial_load_n: f64::NAN,
    }
}

/// Every output is finite and the current within the damper's range.
fn sane(g: &Generator, o: &Output) {
    let d = &g.config().damper;
    assert!(o.thigh_ref_deg.is_finite() && o.knee_ref_deg.is_finite());
    assert!(o.omega_rad_s.is_finite() && o.omega_rad_s > 0.0);
    assert!((d.i_min_a..=d.i_max_a).contains(&o.damper_current_a));
}

/// What happened to a stream after a fault.
#[derive(Debug, Default)]
struct Tally {
    refused: u64,
    safe: u64,
    restarts: u64,
    /// Longest run of refused samples, in samples.
    longest_refusal: u64,
}

/// Feeds `n` samples at 1 kHz on the sensor clock `t0 + k P` (walking time
/// `k P` from `phase_s`), tallying refusals and restarts.
fn feed(g: &mut Generator, t0: u64, phase_s: f64, n: u64, tally: &mut Tally) {
    let mut run = 0;
    for k in 0..n {
        let o = g.process(walk(t0 + k * PERIOD_NS, phase_s + k as f64 * 1e-3));
        sane(g, &o);
        if o.status.has(Status::REJECTED) {
            tally.refused += 1;
            run += 1;
            tally.longest_refusal = tally.longest_refusal.max(run);
        } else {
            run = 0;
        }
        tally.safe += u64::from(o.status.has(Status::SAFE_STATE));
        tally.restarts += u64::from(o.status.has(Status::CLOCK_RESTART));
    }
}

fn generator(mode: SyncMode) -> Generator {
    let mut cfg = Config::default();
    cfg.sync.mode = mode;
    Generator::new(&cfg).unwrap()
}

/// `K - 1` refused samples at most, within the deadline, no safe state.
fn assert_recovered(g: &Generator, t: &Tally, restarts: u64) {
    let k = u64::from(g.config().filter.clock_restart_samples);
    assert_eq!(t.restarts, restarts, "{t:?}");
    assert_eq!(g.counters().clock_restarts, restarts);
    assert!(t.longest_refusal < k, "{t:?}");
    assert!(
        t.longest_refusal * PERIOD_NS < DEFAULT_DEADLINE_NS / 4,
        "{t:?}"
    );
    assert_eq!(
        t.safe, 0,
        "a clock fault never raises the safe state: {t:?}"
    );
}

/// One sample at `t_ns`, then the stream from `resume_ns` on.
fn glitch_then_resume(mode: SyncMode, glitch_ns: impl Fn(u64) -> u64, step_back_ns: u64) {
    let mut g = generator(mode);
    let mut before = Tally::default();
    let start = 10_000 * MS;
    feed(&mut g, start, 0.0, 2000, &mut before);
    assert_eq!(before.refused, 0);
    let last = g.last_accepted_ns().unwrap();
    let gaits = g.counters().gaits;
    let model_before = g.time_model().model_ns();

    let bad = glitch_ns(last);
    let o = g.process(walk(bad, 2.0));
    sane(&g, &o);
    if bad > last {
        // Accepted like a gap: dt clamped to max_gap_s, it cannot poison dt.
        assert!(o.status.has(Status::GAP) && !o.status.has(Status::REJECTED));
        let max_gap_ns = (g.config().filter.max_gap_s * 1e9).round() as u64;
        assert_eq!(g.time_model().model_ns() - model_before, max_gap_ns);
    }

    let mut after = Tally::default();
    feed(
        &mut g,
        last + PERIOD_NS - step_back_ns,
        2.001,
        5000,
        &mut after,
    );
    assert_recovered(&g, &after, 1);
    // The model keeps running on its own time: gaits keep being detected
    // (5 s of a 1.1 s stride) after the restart.
    assert!(
        g.counters().gaits >= gaits + 3,
        "{} -> {}",
        gaits,
        g.counters().gaits
    );
}

#[test]
fn one_stamp_at_u64_max_costs_at_most_k_minus_1_samples() {
    for mode in SyncMode::ALL {
        glitch_then_resume(mode, |_| u64::MAX, 0);
    }
}

#[test]
fn a_5_s_glitch_costs_at_most_k_minus_1_samples() {
    for mode in SyncMode::ALL {
        glitch_then_resume(mode, |last| last + 5_000 * MS, 0);
    }
}

#[test]
fn a_clock_step_back_by_5_s_costs_at_most_k_minus_1_samples() {
    for mode in SyncMode::ALL {
        // No bad sample: the next stamps are simply 5 s earlier.
        let mut g = generator(mode);
        let mut t = Tally::default();
        feed(&mut g, 10_000 * MS, 0.0, 2000, &mut t);
        let last = g.last_accepted_ns().unwrap();
        let mut after = Tally::default();
        feed(&mut g, last + PERIOD_NS - 5_000 * MS, 2.0, 3000, &mut after);
        assert_recovered(&g, &after, 1);
        assert_eq!(
            after.refused,
            u64::from(g.config().filter.clock_restart_samples) - 1
        );
    }
    // The same through the shared helper, with a far-past glitch first.
    glitch_then_resume(SyncMode::Paper, |last| last - 1_000 * MS, 5_000 * MS);
}

#[test]
fn a_stray_old_sample_stays_rejected_unlike_a_clock_step() {
    let mut g = generator(SyncMode::PhaseLock);
    let k = u64::from(g.config().filter.clock_restart_samples);
    let mut t = Tally::default();
    feed(&mut g, 10_000 * MS, 0.0, 1000, &mut t);
    // One stray old sample, then the stream goes on: refused, no restart.
    for strays in 1..k {
        let last = g.last_accepted_ns().unwrap();
        for i in 0..strays {
            let o = g.process(walk(last - 500 * MS + i * PERIOD_NS, 1.0));
            assert!(o.status.has(Status::REJECTED), "stray {i} of {strays}");
            assert!(!o.status.has(Status::CLOCK_RESTART));
        }
        feed(&mut g, last + PERIOD_NS, 1.0, 100, &mut t);
        assert_eq!(g.counters().clock_restarts, 0, "{strays} strays");
    }
    assert_eq!(t.refused, 0, "the stream around the strays is accepted");
    // Contrast: the clock itself stepping back is recovered from.
    let last = g.last_accepted_ns().unwrap();
    let mut after = Tally::default();
    feed(&mut g, last - 500 * MS, 2.0, 100, &mut after);
    assert_recovered(&g, &after, 1);
}

#[test]
fn repeated_glitches_each_cost_at_most_k_minus_1_samples() {
    let mut g = generator(SyncMode::PhaseLock);
    let mut t = Tally::default();
    let mut clock = 10_000 * MS;
    let mut phase_s = 0.0;
    let glitches = 40;
    for i in 0..glitches {
        feed(&mut g, clock, phase_s, 50, &mut t);
        clock += 50 * PERIOD_NS;
        phase_s += 0.05;
        // Alternately far in the future and at the end of time.
        let bad = if i % 2 == 0 {
            clock + 5_000 * MS
        } else {
            u64::MAX
        };
        let o = g.process(walk(bad, phase_s));
        sane(&g, &o);
        assert!(!o.status.has(Status::REJECTED));
    }
    feed(&mut g, clock, phase_s, 50, &mut t);
    assert_recovered(&g, &t, glitches);
}

#[test]
fn clock_restart_samples_is_validated_by_name() {
    for bad in [0, 1, 1001] {
        let mut cfg = Config::default();
        cfg.filter.clock_restart_samples = bad;
        let e = Generator::new(&cfg).unwrap_err();
        assert_eq!(e.field, "filter.clock_restart_samples", "{bad}");
    }
    let mut cfg = Config::default();
    cfg.filter.clock_restart_samples = 2;
    assert!(Generator::new(&cfg).is_ok());
}

#[test]
fn a_refusal_says_why() {
    use rorag_core::Rejection;
    assert_eq!(
        Rejection::ThighNotFinite.to_string(),
        "thigh angle is not finite"
    );
    let late = Rejection::TimeNotIncreasing {
        last_accepted_ns: 5,
    };
    assert!(
        late.to_string().starts_with("time not increasing"),
        "{late}"
    );
    assert!(late.to_string().contains("(5 ns)"), "{late}");
    let far = Rejection::ThighOutOfRange { limit_deg: 180.0 };
    assert!(far.to_string().contains("+-180 deg"), "{far}");
}
