//! The helpers that let a caller without full thigh kinematics or gait
//! events drive the plant: the differentiator and the contact detector.

mod support;

use core::f64::consts::PI;

use rorag_plant::{
    Contact, ContactDetector, ContactDetectorConfig, DetectedPhase, ThighDifferentiator,
    ThighDifferentiatorState, ThighKinematics,
};
use support::sine_thigh;

/// Causal use on a 1 Hz, 20 deg sine sampled at 1 kHz: rate and
/// acceleration have the right amplitude (within 1 %) and lag the truth by
/// the documented `2 z / w` (37.5 ms at 6 Hz), within 2 ms.
#[test]
fn causal_differentiator_amplitude_and_lag() {
    let d = ThighDifferentiator::default();
    let mut s = ThighDifferentiatorState::default();
    let dt = 0.001;
    let (amp, f) = (20.0, 1.0);
    let w = 2.0 * PI * f;
    let out: Vec<ThighKinematics> = (0..6000)
        .map(|k| d.update(&mut s, amp * (w * k as f64 * dt).sin(), dt))
        .collect();
    let tail = &out[3000..];
    let peak = |g: fn(&ThighKinematics) -> f64| tail.iter().map(g).fold(f64::MIN, f64::max);
    let rate_amp = peak(|k| k.rate_deg_s);
    let accel_amp = peak(|k| k.accel_deg_s2);
    println!(
        "rate amplitude {rate_amp:.3} (true {:.3}), accel {accel_amp:.2} (true {:.2})",
        amp * w,
        amp * w * w
    );
    assert!((rate_amp / (amp * w) - 1.0).abs() < 0.01);
    assert!((accel_amp / (amp * w * w) - 1.0).abs() < 0.01);
    // Lag: the delay that best aligns the filtered angle with the input.
    let best = (0..80)
        .min_by(|&a, &b| {
            let err = |lag: usize| -> f64 {
                (3000..6000)
                    .map(|k| {
                        let truth = amp * (w * (k - lag) as f64 * dt).sin();
                        (out[k].angle_deg - truth).powi(2)
                    })
                    .sum()
            };
            err(a).total_cmp(&err(b))
        })
        .unwrap();
    let lag_s = best as f64 * dt;
    println!("lag {lag_s:.4} s, documented {:.4} s", d.lag_s());
    assert!((lag_s - d.lag_s()).abs() <= 0.002);
}

/// Offline use: no lag, rate and acceleration within 1 % of the truth away
/// from the recording's ends; a non-finite sample is bridged.
#[test]
fn offline_differentiator_has_no_lag() {
    let d = ThighDifferentiator::default();
    let dt = 0.002;
    let mut angles: Vec<f64> = (0..3000)
        .map(|k| sine_thigh(k as f64 * dt, 7.5, 17.5, 1.0).angle_deg)
        .collect();
    angles[1500] = f64::NAN;
    let mut out = vec![ThighKinematics::default(); angles.len()];
    assert_eq!(d.offline(&angles, dt, &mut out).unwrap(), 3000);
    let w = 2.0 * PI;
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for (k, o) in out.iter().enumerate().take(2500).skip(500) {
        if (1490..1510).contains(&k) {
            continue;
        }
        let truth = sine_thigh(k as f64 * dt, 7.5, 17.5, 1.0);
        worst.0 = worst.0.max((o.angle_deg - truth.angle_deg).abs() / 17.5);
        worst.1 = worst
            .1
            .max((o.rate_deg_s - truth.rate_deg_s).abs() / (17.5 * w));
        worst.2 = worst
            .2
            .max((o.accel_deg_s2 - truth.accel_deg_s2).abs() / (17.5 * w * w));
    }
    println!(
        "offline worst relative errors: angle {:.2e}, rate {:.2e}, accel {:.2e}",
        worst.0, worst.1, worst.2
    );
    assert!(
        worst.0 < 0.01 && worst.1 < 0.01 && worst.2 < 0.01,
        "{worst:?}"
    );
    assert!(out.iter().all(|o| o.is_finite()));
    assert!(d.offline(&angles, 0.0, &mut out).is_err());
}

#[test]
fn differentiator_refuses_bad_settings_and_ignores_bad_samples() {
    assert_eq!(
        ThighDifferentiator::new(f64::NAN, 0.7).unwrap_err().field,
        "differentiator.cutoff_hz"
    );
    assert_eq!(
        ThighDifferentiator::new(6.0, 0.0).unwrap_err().field,
        "differentiator.damping"
    );
    let d = ThighDifferentiator::default();
    let mut s = ThighDifferentiatorState::default();
    // Nothing valid yet: stays at rest at 0.
    assert_eq!(d.update(&mut s, f64::NAN, 0.01), ThighKinematics::default());
    d.update(&mut s, 10.0, 0.01);
    let a = d.update(&mut s, 11.0, 0.01);
    let b = d.update(&mut s, f64::NAN, f64::NAN);
    assert_eq!(a, b);
}

/// On the thigh of a 1 Hz sine walk (peak flexion at t = 0.25 s, peak
/// extension at 0.75 s), heel strike is detected ~22 ms after peak flexion
/// (15 deg/s at 691 deg/s^2), unloading starts ~22 ms after peak extension,
/// toe-off 0.1 s later: stance ~60 % of the stride.
#[test]
fn contact_detector_finds_events_from_thigh_motion() {
    let mut det =
        ContactDetector::new(&ContactDetectorConfig::default(), DetectedPhase::Swing).unwrap();
    let dt = 0.001;
    let mut events: Vec<(f64, DetectedPhase)> = Vec::new();
    let mut last = det.phase();
    let mut loaded_steps = 0;
    let mut max_fraction = 0.0_f64;
    for k in 1..=5000 {
        let t = k as f64 * dt;
        let c = det.update(&sine_thigh(t, 7.5, 17.5, 1.0), dt);
        if det.phase() != last {
            last = det.phase();
            events.push((t, last));
        }
        // The unloading ramp is pre-swing, on the forefoot.
        assert_eq!(
            matches!(c, Contact::PreSwing { .. }),
            det.phase() == DetectedPhase::PreSwing
        );
        let fraction = c.fraction();
        if (1.0..4.0).contains(&t) && fraction > 0.0 {
            loaded_steps += 1;
        }
        max_fraction = max_fraction.max(fraction);
    }
    println!("events {events:?}");
    let strikes: Vec<f64> = events
        .iter()
        .filter(|e| e.1 == DetectedPhase::Stance)
        .map(|e| e.0)
        .collect();
    let unload: Vec<f64> = events
        .iter()
        .filter(|e| e.1 == DetectedPhase::PreSwing)
        .map(|e| e.0)
        .collect();
    let toe_off: Vec<f64> = events
        .iter()
        .filter(|e| e.1 == DetectedPhase::Swing)
        .map(|e| e.0)
        .collect();
    assert_eq!(strikes.len(), 5);
    for (i, t) in strikes.iter().enumerate() {
        let after_peak = t - (0.25 + i as f64);
        assert!(
            (0.015..0.03).contains(&after_peak),
            "heel strike {after_peak} s after peak"
        );
    }
    for (i, t) in unload.iter().enumerate() {
        let after_peak = t - (0.75 + i as f64);
        assert!(
            (0.015..0.03).contains(&after_peak),
            "unloading {after_peak} s after peak"
        );
    }
    for (u, o) in unload.iter().zip(&toe_off) {
        assert!((o - u - 0.1).abs() < 0.002);
    }
    let stance_share = loaded_steps as f64 / 3000.0;
    println!("stance share {stance_share:.3}");
    assert!((stance_share - 0.6).abs() < 0.02);
    assert_eq!(max_fraction, 1.0);
}

/// A thigh held still keeps the phase: standing stays loaded.
#[test]
fn contact_detector_standing_stays_loaded() {
    let mut det =
        ContactDetector::new(&ContactDetectorConfig::default(), DetectedPhase::Stance).unwrap();
    for _ in 0..1000 {
        let c = det.update(&ThighKinematics::still(3.0), 0.01);
        assert_eq!(c, Contact::Load { fraction: 1.0 });
    }
    let bad = ContactDetectorConfig {
        rate_threshold_deg_s: -1.0,
        ..ContactDetectorConfig::default()
    };
    assert_eq!(
        ContactDetector::new(&bad, DetectedPhase::Swing)
            .unwrap_err()
            .field,
        "contact.rate_threshold_deg_s"
    );
}
