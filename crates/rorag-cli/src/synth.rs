//! The built-in synthetic walker: a human-like walk generated from a stride
//! template, with an optional speed profile, stride-to-stride variability and
//! sensor noise. It is what the project ships as example data (the real
//! recordings in `shared/data` are third-party and stay there).
//!
//! The template is a 6-harmonic Fourier series of the thigh and knee angles
//! over stride phase (0 at heel strike), the mean of the two NONAN GaitPrint
//! walks in `shared/data` (Wiles et al. 2023), stride-phase-normalized at
//! their heel-strike events. `tests/synth.rs` recomputes it from the walks
//! and checks these coefficients against it.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use rorag_analysis::warp::SpeedProfile;

use rorag_formats::walk::Walk;

/// Thigh template: `(a_h, b_h)` of `a_0 + sum a_h cos(h p) + b_h sin(h p)`,
/// `p = 2 pi phase`, degrees.
pub const THIGH_TEMPLATE: [(f64, f64); 7] = [
    (8.826, 0.0),
    (20.673, -7.438),
    (-4.360, -1.328),
    (0.445, 0.962),
    (-0.356, -0.218),
    (0.120, 0.249),
    (0.095, -0.177),
];

/// Knee template, degrees (same form).
pub const KNEE_TEMPLATE: [(f64, f64); 7] = [
    (18.436, 0.0),
    (-3.420, -25.742),
    (-14.945, 6.152),
    (0.224, 3.667),
    (-0.824, 0.646),
    (0.391, 0.874),
    (0.374, -0.010),
];

/// Evaluates a template at stride phase `phase` (cycles, any real).
pub fn template(coefficients: &[(f64, f64)], phase: f64) -> f64 {
    let p = 2.0 * std::f64::consts::PI * phase;
    coefficients
        .iter()
        .enumerate()
        .map(|(h, (a, b))| a * (h as f64 * p).cos() + b * (h as f64 * p).sin())
        .sum()
}

/// Settings of the synthetic walker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthSettings {
    /// Length of the walk, seconds.
    pub duration_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Stride time at speed 1, seconds.
    pub cycle_time_s: f64,
    /// Cadence multiplier over time (1 = `cycle_time_s`).
    pub profile: SpeedProfile,
    /// Standard deviation of each stride's time, relative (0.015 = 1.5 %).
    pub stride_jitter: f64,
    /// Standard deviation of white sensor noise on both angles, degrees.
    pub noise_deg: f64,
    /// Random seed: the same settings give the same walk.
    pub seed: u64,
}

impl Default for SynthSettings {
    fn default() -> Self {
        Self {
            duration_s: 60.0,
            rate_hz: 200.0,
            cycle_time_s: 1.0,
            profile: SpeedProfile::Constant(1.0),
            stride_jitter: 0.015,
            noise_deg: 0.2,
            seed: 1,
        }
    }
}

/// Why the settings were refused.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A setting is out of range.
    #[error("synth: {0}")]
    Invalid(&'static str),
}

/// Generates a walk.
pub fn synthesize(s: &SynthSettings) -> Result<Walk, SynthError> {
    if !(s.duration_s > 0.0 && s.duration_s <= 24.0 * 3600.0) {
        return Err(SynthError::Invalid("duration must be within (0, 86400] s"));
    }
    if !(s.rate_hz >= 10.0 && s.rate_hz <= 10_000.0) {
        return Err(SynthError::Invalid("rate must be within [10, 10000] Hz"));
    }
    if !(s.cycle_time_s >= 0.4 && s.cycle_time_s <= 4.0) {
        return Err(SynthError::Invalid("cycle time must be within [0.4, 4] s"));
    }
    if !(0.0..=0.2).contains(&s.stride_jitter) || !(0.0..=10.0).contains(&s.noise_deg) {
        return Err(SynthError::Invalid(
            "stride jitter must be within [0, 0.2] and noise within [0, 10] deg",
        ));
    }
    if !s.profile.is_valid() {
        return Err(SynthError::Invalid(
            "speed profile rates must be within [0.2, 5]",
        ));
    }
    let mut rng = StdRng::seed_from_u64(s.seed);
    let jitter =
        Normal::new(0.0, s.stride_jitter).map_err(|_| SynthError::Invalid("bad jitter"))?;
    let noise = Normal::new(0.0, s.noise_deg).map_err(|_| SynthError::Invalid("bad noise"))?;
    let n = (s.duration_s * s.rate_hz).floor() as usize + 1;
    let dt = 1.0 / s.rate_hz;
    let mut walk = Walk {
        knee_deg: Some(Vec::with_capacity(n)),
        ..Walk::default()
    };
    let mut phase = 0.0f64;
    let mut stride_time = s.cycle_time_s;
    for k in 0..n {
        let t = k as f64 * dt;
        walk.t_s.push(t);
        walk.thigh_deg
            .push(template(&THIGH_TEMPLATE, phase) + noise.sample(&mut rng));
        if let Some(knee) = walk.knee_deg.as_mut() {
            knee.push(template(&KNEE_TEMPLATE, phase) + noise.sample(&mut rng));
        }
        let before = phase.floor();
        phase += s.profile.rate(t) * dt / stride_time;
        if phase.floor() > before {
            stride_time = s.cycle_time_s * (1.0 + jitter.sample(&mut rng)).clamp(0.8, 1.2);
        }
    }
    Ok(walk)
}

/// A real-life scenario applied to the synthesized walk by
/// `rorag synth --scenario` (the builders of [`rorag_analysis::scenario`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SynthScenario {
    /// `stop-and-go:AT_S:FOR_S`: `FOR_S` of quiet standing at the first
    /// mid-stance at or after `AT_S`, then the rest of the walk.
    StopAndGo {
        /// Earliest stop, seconds.
        at_s: f64,
        /// Length of the stand, seconds.
        for_s: f64,
    },
    /// `start-standing:S`: `S` of quiet standing, then the walk.
    StartStanding {
        /// Length of the stand, seconds.
        stand_s: f64,
    },
    /// `cadence-sweep`: playback rate 1 -> 0.6 -> 1.5
    /// ([`rorag_analysis::scenario::cadence_sweep_rate`]).
    CadenceSweep,
    /// `drift[:FROM_S[:SWING[:OFFSET_DEG]]]`: from `FROM_S` (default 15, the
    /// calibration window of `rorag evaluate`), the thigh's swing through
    /// `1 +- SWING` (default 0.4) and its offset through `-+OFFSET_DEG`
    /// (default 10) over one slow period
    /// ([`rorag_analysis::scenario::swing_offset_drift`]).
    Drift {
        /// Unchanged before this, seconds.
        from_s: f64,
        /// Relative swing change.
        swing_fraction: f64,
        /// Offset change, degrees.
        offset_deg: f64,
    },
}

impl std::str::FromStr for SynthScenario {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let mut parts = s.split(':');
        let kind = parts.next().unwrap_or_default();
        let nums: Vec<f64> = parts
            .map(|p| {
                p.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("`{p}` is not a number in scenario `{s}`"))
            })
            .collect::<Result<_, _>>()?;
        let positive = |v: f64, what: &str| {
            if v > 0.0 && v <= 3600.0 {
                Ok(v)
            } else {
                Err(format!("{what} must be within (0, 3600] s in `{s}`"))
            }
        };
        match (kind, nums.as_slice()) {
            ("stop-and-go", [at_s, for_s]) if *at_s >= 0.0 => Ok(Self::StopAndGo {
                at_s: *at_s,
                for_s: positive(*for_s, "the stand")?,
            }),
            ("start-standing", [stand_s]) => Ok(Self::StartStanding {
                stand_s: positive(*stand_s, "the stand")?,
            }),
            ("cadence-sweep", []) => Ok(Self::CadenceSweep),
            ("drift", rest) if rest.len() <= 3 => {
                let from_s = rest.first().copied().unwrap_or(15.0);
                let swing_fraction = rest.get(1).copied().unwrap_or(0.4);
                let offset_deg = rest.get(2).copied().unwrap_or(10.0);
                if from_s < 0.0 || !(0.0..1.0).contains(&swing_fraction) || offset_deg.abs() > 45.0
                {
                    return Err(format!(
                        "drift: FROM_S >= 0, SWING within [0, 1), |OFFSET_DEG| <= 45 in `{s}`"
                    ));
                }
                Ok(Self::Drift {
                    from_s,
                    swing_fraction,
                    offset_deg,
                })
            }
            _ => Err(format!(
                "unknown scenario `{s}`: stop-and-go:AT_S:FOR_S, start-standing:S, cadence-sweep, \
                 drift[:FROM_S[:SWING[:OFFSET_DEG]]]"
            )),
        }
    }
}

/// Applies `scenario` to `walk`; the new walk and its ground-truth standing
/// intervals. Error when a stop-and-go walk has no mid-stance after `AT_S`.
pub fn apply_scenario(
    walk: &Walk,
    scenario: &SynthScenario,
) -> Result<(Walk, Vec<rorag_analysis::scenario::StandingInterval>), SynthError> {
    use rorag_analysis::scenario::{self, Sway};
    let (t, thigh) = (&walk.t_s, &walk.thigh_deg);
    let knee: &[f64] = walk.knee_deg.as_deref().unwrap_or(&[]);
    let sway = Sway::default();
    let sc = match *scenario {
        SynthScenario::StopAndGo { at_s, for_s } => {
            scenario::stop_and_go(t, thigh, knee, at_s, for_s, &sway).ok_or(SynthError::Invalid(
                "stop-and-go: the walk has no mid-stance after AT_S",
            ))?
        }
        SynthScenario::StartStanding { stand_s } => {
            scenario::start_from_standing(t, thigh, knee, stand_s, &sway).ok_or(
                SynthError::Invalid("start-standing: the walk has no mid-stance"),
            )?
        }
        SynthScenario::CadenceSweep => scenario::cadence_sweep(t, thigh, knee),
        SynthScenario::Drift {
            from_s,
            swing_fraction,
            offset_deg,
        } => scenario::swing_offset_drift(t, thigh, knee, from_s, swing_fraction, offset_deg),
    };
    let out = Walk {
        knee_deg: walk.knee_deg.as_ref().map(|_| sc.knee_deg),
        t_s: sc.t_s,
        thigh_deg: sc.thigh_deg,
        // The synthetic walker has no load cell.
        axial_load_n: None,
    };
    Ok((out, sc.standing))
}
