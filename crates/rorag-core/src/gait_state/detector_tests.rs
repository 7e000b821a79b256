//! Unit tests of `detector.rs`: the thresholds, the stepping motion and
//! the stillness that means standing.

use super::*;

#[test]
fn thresholds_follow_the_gait() {
    let g = GaitParams::default();
    let th = GaitThresholds::new(&g);
    assert_eq!(th.excursion_deg, 10.0);
    let small = GaitParams {
        thigh_amplitude_deg: 20.0,
        ..g
    };
    assert_eq!(GaitThresholds::new(&small).excursion_deg, 8.0);
    assert!(th.max_step_ns > 0);
}

/// The wearer's stride is the interval between the last two stance
/// onsets, when it lies in the stride band; the stillness that means
/// standing near a turning point is half of it.
#[test]
fn the_wearers_stride_sets_the_stillness_near_a_turning_point() {
    let th = GaitThresholds::new(&GaitParams::default());
    let mut d = GaitStateDetector::new();
    assert_eq!(d.stride_s(), None);
    d.update(&th, 0, 0.0, None);
    d.update(&th, 1_000_000, 0.0, Some(0));
    assert_eq!(d.stride_s(), None, "one onset: no stride yet");
    d.update(&th, 2_000_000, 0.0, Some(1_200_000_000));
    let stride = d.stride_s().unwrap();
    assert!((stride - 1.2).abs() < 1e-12, "{stride}");
    // 0.1 s is outside the band: not a stride, the last one stays.
    d.update(&th, 3_000_000, 0.0, Some(1_300_000_000));
    assert_eq!(d.stride_s(), Some(stride));
    assert_eq!(d.still_time_s(&th, 20.0), 0.5 * stride);
}

/// Before any reversal the calibrated range `[-ht, At - ht]` (-15 to
/// 25 deg by default) decides: in its middle half (-5 to 15 deg, ends
/// included) a stop is told in `mid_still_s`, outside it in half the
/// calibrated stride.
#[test]
fn the_stillness_that_means_standing_depends_on_where_the_thigh_is() {
    let th = GaitThresholds::new(&GaitParams::default());
    let d = GaitStateDetector::new();
    let near_turn = 0.5 * th.cycle_time_s;
    assert!(th.mid_still_s < near_turn);
    for at in [5.0, -5.0, 15.0] {
        assert_eq!(d.still_time_s(&th, at), th.mid_still_s, "{at} deg");
    }
    for at in [-10.0, 20.0, 15.5, -5.5] {
        assert_eq!(d.still_time_s(&th, at), near_turn, "{at} deg");
    }
    // Reversal extremes that span nothing have no middle half.
    let flat = GaitStateDetector {
        last_min_deg: Some(5.0),
        last_max_deg: Some(5.0),
        ..GaitStateDetector::new()
    };
    assert_eq!(flat.still_time_s(&th, 5.0), near_turn);
}

const MS: u64 = 1_000_000;

/// Feeds `thigh(k)` at 1 kHz (sample `k` at `k` ms) from sample 0, which
/// primes the detector, to sample `n - 1`; returns the first sample that
/// took `wanted`, if any.
fn first(
    d: &mut GaitStateDetector,
    th: &GaitThresholds,
    n: u64,
    wanted: Transition,
    thigh: impl Fn(u64) -> f64,
) -> Option<u64> {
    (0..n).find(|&k| d.update(th, k * MS, thigh(k), None) == wanted)
}

/// When a walking wearer who stands still at `thigh(k)` is told standing,
/// s (`None` within 2 s).
fn stop_after_s(th: &GaitThresholds, thigh: impl Fn(u64) -> f64) -> Option<f64> {
    let mut d = GaitStateDetector::new();
    d.force(GaitState::Walking);
    first(&mut d, th, 2000, Transition::Stop, thigh).map(|k| k as f64 * 1e-3)
}

/// Standing is told after `D` of a thigh within the sway band `B`: a sway
/// of exactly `B` is still within it; `D` is `mid_still_s` where the
/// thigh stands in the middle half of the range (its centre is that of
/// the band's extremes), half the stride near a turning point.
#[test]
fn a_still_thigh_is_standing_after_the_stillness_of_where_it_stands() {
    let th = GaitThresholds::new(&GaitParams::default());
    let (mid, near) = (th.mid_still_s, 0.5 * th.cycle_time_s);
    let within = |t: Option<f64>, d: f64| t.is_some_and(|t| t >= d && t <= d + 0.002);
    let sway = |k: u64| if k & 1 == 0 { 0.0 } else { th.band_deg };
    let t = stop_after_s(&th, sway);
    assert!(within(t, mid), "a sway of exactly B: {t:?}");
    let t = stop_after_s(&th, |k| if k & 1 == 0 { 12.0 } else { 14.0 });
    assert!(within(t, mid), "in the middle half (-5 to 15 deg): {t:?}");
    let t = stop_after_s(&th, |_| 20.0);
    assert!(within(t, near), "near a turning point: {t:?}");
}

/// A thigh that drifts down slowly (1 deg/s: no step) and then rises `E`
/// fast (100 deg/s) from where it got to starts the walk: the rise is
/// counted from the lowest point of the drift, and its first `E` counts
/// (the feed stops 0.5 deg past it).
#[test]
fn a_fast_rise_after_a_slow_drift_down_starts_the_walk() {
    let th = GaitThresholds::new(&GaitParams::default());
    let mut d = GaitStateDetector::new();
    let drift = |k: u64| -(k as f64) * 1e-3;
    assert_eq!(first(&mut d, &th, 15_000, Transition::Start, drift), None);
    let low = drift(14_999);
    let rise = |k: u64| low + (k as f64 - 14_999.0) * 0.1;
    let start =
        (15_000..15_105).find(|&k| d.update(&th, k * MS, rise(k), None) == Transition::Start);
    assert_eq!(d.state(), GaitState::Starting, "{start:?}");
}

/// The same falling: a slow drift up, then a fast fall of `E`.
#[test]
fn a_fast_fall_after_a_slow_drift_up_starts_the_walk() {
    let th = GaitThresholds::new(&GaitParams::default());
    let mut d = GaitStateDetector::new();
    let drift = |k: u64| k as f64 * 1e-3;
    assert_eq!(first(&mut d, &th, 15_000, Transition::Start, drift), None);
    let high = drift(14_999);
    let fall = |k: u64| high - (k as f64 - 14_999.0) * 0.1;
    let start =
        (15_000..15_105).find(|&k| d.update(&th, k * MS, fall(k), None) == Transition::Start);
    assert_eq!(d.state(), GaitState::Starting, "{start:?}");
}

/// A thigh leaning back at 8 deg/s, slower than the slowest step (11.4
/// deg/s on the `B -> E` part with the default gait), is no step, however
/// fast its last few degrees come.
#[test]
fn a_slow_lean_back_is_not_a_step() {
    let th = GaitThresholds::new(&GaitParams::default());
    let mut d = GaitStateDetector::new();
    let lean = |k: u64| (10.0 - k as f64 * 8e-3).max(-20.0);
    assert_eq!(first(&mut d, &th, 4000, Transition::Start, lean), None);
    assert_eq!(d.state(), GaitState::Standing);
}

/// The middle half of the range comes from the last reversal extremes,
/// each updated once per reversal: after a swing from -20 to 40 deg and
/// a shorter one from 20 to 40 deg, 30 deg is the middle of the range.
#[test]
fn the_middle_half_follows_the_last_reversals() {
    let th = GaitThresholds::new(&GaitParams::default());
    let mut d = GaitStateDetector::new();
    // 0 -> -20 -> 40 -> 20 -> 40 deg at 100 deg/s (0.1 deg a sample).
    let legs = [(0.0, -20.0), (-20.0, 40.0), (40.0, 20.0), (20.0, 40.0)];
    let mut k = 0;
    for (from, to) in legs {
        let n = (10.0 * f64::abs(to - from)) as u64;
        for j in 0..n {
            let x = from + (to - from) * j as f64 / n as f64;
            d.update(&th, k * MS, x, None);
            k += 1;
        }
    }
    d.update(&th, k * MS, 40.0, None);
    let near = 0.5 * th.cycle_time_s;
    assert_eq!(d.still_time_s(&th, 30.0), th.mid_still_s.min(near));
    assert_eq!(
        d.still_time_s(&th, 10.0),
        near,
        "below the last swing's range"
    );
}
