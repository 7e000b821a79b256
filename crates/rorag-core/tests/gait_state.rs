//! The gait state's transitions on synthetic thighs (standing with
//! postural sway, cosine walks): starts standing, no flicker under sway,
//! standing -> walking restarts the CPG at the wearer's phase, walking ->
//! standing within about one stride, a slow walk never stands; and the
//! damper's standing current and slew limit.

use core::f64::consts::PI;

use rorag_core::frequency::wrap_pi;
use rorag_core::{Config, GaitState, Generator, Output, Sample, Status, SyncMode};

const DT_NS: u64 = 1_000_000; // 1 kHz

/// Deterministic noise: xorshift uniform in [-1, 1].
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Postural sway: a first-order low-pass (0.5 Hz) of uniform noise scaled to
/// about `sd` degrees, plus white sensor noise of `sensor` degrees.
struct SwayGen {
    rng: Rng,
    y: f64,
    sd: f64,
    sensor: f64,
}
impl SwayGen {
    fn new(seed: u64, sd: f64, sensor: f64) -> Self {
        Self {
            rng: Rng(seed),
            y: 0.0,
            sd,
            sensor,
        }
    }
    fn next(&mut self) -> f64 {
        let a = (-2.0 * PI * 0.5 * 1e-3f64).exp();
        // Uniform [-1, 1] has SD 1/sqrt(3); the low-pass keeps (1-a)/(1+a)
        // of the variance.
        let gain = ((1.0 + a) / (1.0 - a)).sqrt() * 3f64.sqrt();
        self.y = a * self.y + (1.0 - a) * gain * self.rng.next();
        self.sd * self.y + self.sensor * 3f64.sqrt() * self.rng.next()
    }
}

fn cfg(mode: SyncMode) -> Config {
    let mut c = Config::default();
    c.sync.mode = mode;
    c
}

/// Centre and half swing of the default gait's thigh reference.
fn centre_half(c: &Config) -> (f64, f64) {
    let h = 0.5 * c.gait.thigh_amplitude_deg;
    (h - c.gait.thigh_offset_deg, h)
}

fn step(g: &mut Generator, k: u64, thigh: f64, knee: f64) -> Output {
    g.process(Sample {
        t_ns: k * DT_NS,
        thigh_deg: thigh,
        knee_deg: knee,
        axial_load_n: f64::NAN,
    })
}

#[test]
fn generator_starts_standing_and_holds_the_knee() {
    for mode in SyncMode::ALL {
        let c = cfg(mode);
        let mut g = Generator::new(&c).unwrap();
        assert_eq!(g.gait_state(), GaitState::Standing, "{mode:?}");
        assert_eq!(g.last_output().gait_state, GaitState::Standing);
        let o = step(&mut g, 1, 3.0, 4.0);
        assert_eq!(o.gait_state, GaitState::Standing);
        assert!(o.status.has(Status::STANDING));
        assert!(o.damper_current_a >= c.damper.i_safe_a);
    }
}

#[test]
fn gait_state_off_walks_from_the_first_sample() {
    let mut c = cfg(SyncMode::PhaseLock);
    c.gait_state.enabled = false;
    let mut g = Generator::new(&c).unwrap();
    let o = step(&mut g, 1, 3.0, 4.0);
    assert_eq!(o.gait_state, GaitState::Walking);
    assert!(!o.status.has(Status::STANDING));
}

#[test]
fn postural_sway_never_starts_a_walk() {
    // 60 s of quiet standing with sway twice the scenario model's
    // (SD 1 deg, i.e. about 4 deg peak to peak) and 0.2 deg sensor noise.
    for mode in SyncMode::ALL {
        let c = cfg(mode);
        let mut g = Generator::new(&c).unwrap();
        let (mut thigh_sway, mut knee_sway) =
            (SwayGen::new(7, 1.0, 0.2), SwayGen::new(11, 0.5, 0.2));
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        let (mut in_lo, mut in_hi) = (f64::MAX, f64::MIN);
        for k in 1..60_000u64 {
            let thigh = 2.0 + thigh_sway.next();
            let knee = 5.0 + knee_sway.next();
            let o = step(&mut g, k, thigh, knee);
            assert_eq!(
                o.gait_state,
                GaitState::Standing,
                "{mode:?} flickered at {k} ms"
            );
            assert_eq!(o.damper_current_a, c.damper.stand_current_a());
            assert!(
                (o.knee_ref_deg - knee).abs() < 2.0,
                "knee_ref holds the knee"
            );
            if k > 1000 {
                lo = lo.min(o.thigh_ref_deg);
                hi = hi.max(o.thigh_ref_deg);
                in_lo = in_lo.min(thigh);
                in_hi = in_hi.max(thigh);
            }
        }
        // thigh_ref follows the (filtered) thigh: no wider than the sway.
        assert!(
            hi - lo <= in_hi - in_lo + 1e-9 && hi - lo < 10.0,
            "{mode:?}: {}",
            hi - lo
        );
        assert_eq!(g.counters().gaits, 0, "no gait counted while standing");
    }
}

/// The wearer's thigh phase of a cosine walk started from the standing
/// posture (mid-range, flexing) at `t0`: `phi = w (t - t0) - pi/2`.
fn walk_from_standing(c: &Config, t0_s: f64, t_s: f64, stride_s: f64, swing: f64) -> (f64, f64) {
    let (centre, h) = centre_half(c);
    let w = 2.0 * PI / stride_s;
    if t_s < t0_s {
        return (centre, -PI / 2.0);
    }
    let phi = w * (t_s - t0_s) - PI / 2.0;
    (centre + swing * h * phi.cos(), wrap_pi(phi))
}

#[test]
fn first_step_restarts_the_cpg_at_the_wearers_phase() {
    for mode in SyncMode::ALL {
        let c = cfg(mode);
        let stride = c.gait.cycle_time_s;
        let mut g = Generator::new(&c).unwrap();
        let t0 = 3.0;
        let mut started_at = None;
        let mut walking_at = None;
        for k in 1..(((t0 + 6.0 * stride) * 1000.0) as u64) {
            let t = k as f64 * 1e-3;
            let (thigh, phi) = walk_from_standing(&c, t0, t, stride, 1.0);
            let o = step(&mut g, k, thigh, f64::NAN);
            if t < t0 {
                assert_eq!(o.gait_state, GaitState::Standing, "{mode:?}");
            }
            if started_at.is_none() && o.gait_state == GaitState::Starting {
                started_at = Some(t);
                // On the limit cycle at the wearer's phase (the filter's lag
                // is added back by the estimate; a cosine walk matches the
                // phase portrait's model, so the error is small).
                let e = wrap_pi(g.reference_phase_rad() - phi);
                assert!(e.abs() < 0.35, "{mode:?}: restart phase error {e:.3} rad");
                let x = g.cpg_state();
                let r = (x.th1() * x.th1() + (x.th1_dot() / x.w1_rad_s).powi(2)).sqrt();
                assert!((r - 1.0).abs() < 1e-3, "on the limit cycle: {r}");
            }
            if walking_at.is_none() && o.gait_state == GaitState::Walking {
                walking_at = Some(t);
            }
        }
        let s = started_at.expect("the walk starts");
        // The first motion is detected within a fraction of a stride.
        assert!(
            s > t0 && s - t0 < 0.3 * stride,
            "{mode:?}: start after {:.3} s",
            s - t0
        );
        let w = walking_at.expect("walking after one gait");
        assert!(
            w - t0 < 3.0 * stride,
            "{mode:?}: walking after {:.3} s",
            w - t0
        );
    }
}

#[test]
fn in_sync_from_the_third_stride_after_a_start() {
    // Default mode: from the 3rd stride on the reference's phase stays
    // within 10 % of a cycle of the wearer's.
    let c = cfg(SyncMode::PhaseLock);
    let stride = c.gait.cycle_time_s * 1.15; // not the calibrated cadence
    let mut g = Generator::new(&c).unwrap();
    let t0 = 2.0;
    let mut worst: f64 = 0.0;
    for k in 1..(((t0 + 8.0 * stride) * 1000.0) as u64) {
        let t = k as f64 * 1e-3;
        let (thigh, phi) = walk_from_standing(&c, t0, t, stride, 1.0);
        step(&mut g, k, thigh, f64::NAN);
        if t > t0 + 2.0 * stride {
            worst = worst.max(wrap_pi(g.reference_phase_rad() - phi).abs());
        }
    }
    assert!(worst < 0.1 * 2.0 * PI, "worst phase error {worst:.3} rad");
}

#[test]
fn a_stop_is_standing_within_one_stride_and_holds() {
    for mode in SyncMode::ALL {
        for knee_missing in [false, true] {
            let c = cfg(mode);
            let stride = c.gait.cycle_time_s;
            let (centre, h) = centre_half(&c);
            let mut g = Generator::new(&c).unwrap();
            let w = 2.0 * PI / stride;
            // Walk 10 strides, stop at mid-range (phase -pi/2 + 2 pi n:
            // the standing posture), stand 5 s with sway.
            let stop_s = 1.0 + 10.0 * stride + 0.75 * stride;
            let mut sway = SwayGen::new(3, 0.5, 0.1);
            let mut standing_at = None;
            let mut stand_knee = Vec::new();
            for k in 1..(((stop_s + 5.0) * 1000.0) as u64) {
                let t = k as f64 * 1e-3;
                let thigh = if t < stop_s {
                    centre + h * (w * (t - 1.0)).cos()
                } else {
                    centre + h * (w * (stop_s - 1.0)).cos() + sway.next()
                };
                let walking_knee = |t: f64| 10.0 + 20.0 * (w * t).sin().abs();
                let knee = if knee_missing {
                    f64::NAN
                } else if t < stop_s {
                    walking_knee(t)
                } else {
                    walking_knee(stop_s) + 0.5 * sway.next()
                };
                let o = step(&mut g, k, thigh, knee);
                if t > 1.0 + 3.0 * stride && t < stop_s {
                    assert_ne!(
                        o.gait_state,
                        GaitState::Standing,
                        "{mode:?}: stood while walking at {t:.3}"
                    );
                }
                if standing_at.is_none() && o.gait_state == GaitState::Standing && t >= stop_s {
                    standing_at = Some(t);
                }
                if t > stop_s + 1.0 {
                    assert_eq!(o.gait_state, GaitState::Standing, "{mode:?} at {t:.3}");
                    assert!(o.damper_current_a >= c.damper.i_safe_a);
                    stand_knee.push(o.knee_ref_deg);
                    if knee_missing {
                        // The standing knee, once the stop's blend has
                        // decayed (a tenth of a stride's time constant).
                        assert!(
                            (o.knee_ref_deg - c.gait.knee_offset_deg).abs() < 0.05,
                            "{mode:?} at {t:.3}: knee_ref {}",
                            o.knee_ref_deg
                        );
                        assert!(o.status.has(Status::KNEE_MISSING));
                    }
                }
            }
            let s = standing_at.expect("stands");
            assert!(
                s - stop_s <= stride,
                "{mode:?}: standing {:.3} s after the stop",
                s - stop_s
            );
            let (lo, hi) = stand_knee
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
            assert!(hi - lo < 5.0, "{mode:?}: knee_ref held ({lo}..{hi})");
        }
    }
}

#[test]
fn a_slow_small_walk_never_stands() {
    // Strides 2x the calibrated one and 0.6x its swing: the slowest walk the
    // thresholds are derived for. Once walking it must never stand.
    for mode in SyncMode::ALL {
        let c = cfg(mode);
        let stride = 2.0 * c.gait.cycle_time_s;
        let mut g = Generator::new(&c).unwrap();
        let mut walked = false;
        for k in 1..(((1.0 + 12.0 * stride) * 1000.0) as u64) {
            let t = k as f64 * 1e-3;
            let (thigh, _) = walk_from_standing(&c, 1.0, t, stride, 0.6);
            let holds_before = g.counters().stance_holds;
            let o = step(&mut g, k, thigh, f64::NAN);
            walked |= o.gait_state == GaitState::Walking;
            if walked {
                // Nor is the reference held for a stop once walking
                // (gait_state::holds_stance; in the first, starting stride
                // the portrait still has the calibrated swing and it may).
                assert_eq!(
                    g.counters().stance_holds,
                    holds_before,
                    "{mode:?}: held at {t:.3}"
                );
            }
            if walked {
                assert_ne!(
                    o.gait_state,
                    GaitState::Standing,
                    "{mode:?}: stood at {t:.3}"
                );
            }
        }
        assert!(walked, "{mode:?}");
    }
}

#[test]
fn a_slow_lean_is_not_a_step() {
    // The thigh drifts 20 deg over 10 s (leaning, sensor drift): standing.
    let c = cfg(SyncMode::PhaseLock);
    let mut g = Generator::new(&c).unwrap();
    for k in 1..10_000u64 {
        let o = step(&mut g, k, 2.0 + 20.0 * k as f64 / 10_000.0, 5.0);
        assert_eq!(o.gait_state, GaitState::Standing, "at {k} ms");
    }
}

#[test]
fn standing_current_is_validated_and_defaults_to_the_safe_one() {
    let mut c = Config::default();
    assert_eq!(c.damper.stand_current_a(), c.damper.i_safe_a);
    c.damper.i_stand_a = Some(c.damper.i_safe_a - 0.1);
    assert_eq!(c.validate().unwrap_err().field, "damper.i_stand_a");
    c.damper.i_stand_a = Some(c.damper.i_max_a + 0.1);
    assert_eq!(c.validate().unwrap_err().field, "damper.i_stand_a");
    c.damper.i_stand_a = Some(1.5);
    c.validate().unwrap();
    let mut g = Generator::new(&c).unwrap();
    assert_eq!(step(&mut g, 1, 0.0, 0.0).damper_current_a, 1.5);
    c.damper.coil_time_constant_s = -0.01;
    assert_eq!(
        c.validate().unwrap_err().field,
        "damper.coil_time_constant_s"
    );
}

#[test]
fn slew_limit_follows_the_coil_time_constant() {
    let d = rorag_core::DamperConfig::default();
    let slew = (d.i_max_a - d.i_min_a) / d.coil_time_constant_s;
    assert_eq!(d.slew_a_per_s(), slew);
    // A rise is at once (the knee held as fast as the coil can), a fall by
    // at most the slew.
    assert_eq!(d.slew_limited(0.0, 2.0, 1e-3), 2.0);
    assert_eq!(d.slew_limited(1.0, 0.95, 1e-3), 0.95);
    assert!((d.slew_limited(1.0, 0.0, 1e-3) - (1.0 - slew * 1e-3)).abs() < 1e-12);
    let off = rorag_core::DamperConfig {
        coil_time_constant_s: 0.0,
        ..d
    };
    assert_eq!(off.slew_limited(0.0, 2.0, 1e-3), 2.0);
}

#[test]
fn walking_current_falls_no_faster_than_the_slew_but_rises_and_the_safe_state_are_immediate() {
    let c = cfg(SyncMode::PhaseLock);
    let slew_step = c.damper.slew_a_per_s() * 1e-3 + 1e-12;
    let stride = c.gait.cycle_time_s;
    let mut g = Generator::new(&c).unwrap();
    let mut last: Option<(Output, bool)> = None;
    let mut moved = 0;
    for k in 1..(((1.0 + 6.0 * stride) * 1000.0) as u64) {
        let t = k as f64 * 1e-3;
        let (thigh, phi) = walk_from_standing(&c, 1.0, t, stride, 1.0);
        // The knee goes missing for a moment in the 4th stride.
        let missing = (t - (1.0 + 3.5 * stride)).abs() < 0.01;
        let knee = if missing {
            f64::NAN
        } else {
            30.0 * (1.0 + phi.sin())
        };
        let o = step(&mut g, k, thigh, knee);
        if let Some((prev, _)) = last
            && o.gait_state != GaitState::Standing
            && prev.gait_state != GaitState::Standing
            && !missing
            && !prev.status.has(Status::KNEE_MISSING)
        {
            assert!(
                prev.damper_current_a - o.damper_current_a <= slew_step,
                "a fall faster than the coil at {t:.3}"
            );
            moved += 1;
        }
        if missing {
            assert_eq!(o.damper_current_a, c.damper.i_safe_a, "safe state at once");
        }
        last = Some((o, missing));
    }
    assert!(moved > 1000);
}
