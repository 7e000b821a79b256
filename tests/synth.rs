//! The synthetic walker's stride template is derived from the real walks:
//! recompute the Fourier coefficients of the two NONAN walks' mean stride
//! (heel strike to heel strike) and compare with the shipped constants.

use rorag_daemon::synth::{KNEE_TEMPLATE, SynthSettings, THIGH_TEMPLATE, synthesize, template};
use rorag_suite::{data_dir, load_csv};

fn heel_strikes(path: &std::path::Path) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| l.ends_with("heel_strike"))
        .filter_map(|l| l.split(',').next()?.parse().ok())
        .collect()
}

/// Mean over strides of the Fourier coefficients (rectangle rule over samples).
fn coefficients(t: &[f64], x: &[f64], hs: &[f64], harmonics: usize) -> Vec<(f64, f64)> {
    let mut acc = vec![(0.0, 0.0); harmonics + 1];
    let mut n = 0.0;
    for w in hs.windows(2) {
        let (a, b) = (w[0], w[1]);
        let period = b - a;
        if period > 2.5 {
            continue;
        }
        for i in 0..t.len().saturating_sub(1) {
            if t[i] < a || t[i] >= b {
                continue;
            }
            let p = 2.0 * std::f64::consts::PI * (t[i] - a) / period;
            let dt = (t[i + 1] - t[i]) / period;
            for (h, c) in acc.iter_mut().enumerate() {
                let scale = if h == 0 { 1.0 } else { 2.0 };
                c.0 += scale * x[i] * (h as f64 * p).cos() * dt;
                c.1 += 2.0 * x[i] * (h as f64 * p).sin() * dt;
            }
        }
        n += 1.0;
    }
    acc.iter().map(|(a, b)| (a / n, b / n)).collect()
}

#[test]
fn template_is_the_mean_nonan_stride() {
    let Some(dir) = data_dir() else { return };
    let mut thigh = vec![(0.0, 0.0); 7];
    let mut knee = vec![(0.0, 0.0); 7];
    let names = [
        "nonan_gaitprint_middle_right",
        "nonan_gaitprint_young_right",
    ];
    for name in names {
        let walk = load_csv(&dir.join(format!("{name}.csv"))).unwrap();
        let hs = heel_strikes(&dir.join(format!("{name}_events.csv")));
        for (acc, x) in [
            (&mut thigh, &walk.thigh_deg),
            (&mut knee, walk.knee_deg.as_ref().unwrap()),
        ] {
            for (a, c) in acc.iter_mut().zip(coefficients(&walk.t_s, x, &hs, 6)) {
                a.0 += c.0 / names.len() as f64;
                a.1 += c.1 / names.len() as f64;
            }
        }
    }
    for (name, shipped, derived) in [
        ("thigh", &THIGH_TEMPLATE, &thigh),
        ("knee", &KNEE_TEMPLATE, &knee),
    ] {
        for (h, (s, d)) in shipped.iter().zip(derived.iter()).enumerate() {
            assert!(
                (s.0 - d.0).abs() < 0.01 && (s.1 - d.1).abs() < 0.01,
                "{name} harmonic {h}: shipped {s:?}, walks {d:?}"
            );
        }
    }
}

#[test]
fn synthetic_walk_is_deterministic_and_follows_its_speed_profile() {
    let s = SynthSettings {
        profile: rorag_core::warp::SpeedProfile::Ramp {
            from: 1.0,
            to: 1.25,
            start_s: 20.0,
            end_s: 40.0,
        },
        ..SynthSettings::default()
    };
    let a = synthesize(&s).unwrap();
    assert_eq!(a, synthesize(&s).unwrap());
    assert_ne!(a, synthesize(&SynthSettings { seed: 2, ..s }).unwrap());
    let events = rorag_core::metrics::cycle_events(&a.t_s, &a.thigh_deg);
    let cycles: Vec<(f64, f64)> = events.windows(2).map(|w| (w[0], w[1] - w[0])).collect();
    let mean = |lo: f64, hi: f64| {
        let v: Vec<f64> = cycles
            .iter()
            .filter(|(t, _)| *t >= lo && *t < hi)
            .map(|c| c.1)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    assert!((mean(2.0, 20.0) - 1.0).abs() < 0.02, "{}", mean(2.0, 20.0));
    assert!(
        (mean(42.0, 60.0) - 0.8).abs() < 0.02,
        "{}",
        mean(42.0, 60.0)
    );
    let knee: Vec<f64> = (0..100)
        .map(|i| template(&KNEE_TEMPLATE, f64::from(i) / 100.0))
        .collect();
    let peak = knee.iter().copied().fold(f64::MIN, f64::max);
    assert!(
        (55.0..70.0).contains(&peak),
        "human swing knee peak: {peak}"
    );
}
