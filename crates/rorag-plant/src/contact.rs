//! Foot contact: what the caller tells the plant, and a detector that infers
//! it from the thigh's motion when no gait events are at hand.

use crate::error::{PlantConfigError, above_within, within};
use crate::thigh::ThighKinematics;

/// Foot contact for one step ([`crate::PlantVariant::Walk`]; the bench has no
/// ground and ignores it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Contact {
    /// Foot in the air: no ground reaction.
    #[default]
    Swing,
    /// Foot on the ground carrying full body weight (load fraction 1).
    Stance,
    /// Foot on the ground carrying `fraction` of body weight, clamped to
    /// `[0, 3]`; 0 counts as swing. A non-finite fraction keeps the last
    /// valid one.
    Load {
        /// Ground reaction / body weight.
        fraction: f64,
    },
    /// Pre-swing: the foot on its forefoot carrying `fraction` of body
    /// weight (as [`Contact::Load`]); the forefoot holds its place on the
    /// ground as far as friction lets it ([`crate::ForefootConfig`]).
    PreSwing {
        /// Ground reaction / body weight.
        fraction: f64,
    },
}

impl Contact {
    /// The load fraction this contact gives (1 for [`Contact::Stance`], 0
    /// in swing), before the plant's sanitation.
    pub fn fraction(&self) -> f64 {
        match *self {
            Contact::Swing => 0.0,
            Contact::Stance => 1.0,
            Contact::Load { fraction } | Contact::PreSwing { fraction } => fraction,
        }
    }
}

/// Settings of [`ContactDetector`].
///
/// Defaults, from the phases of normal gait (Perry & Burnfield 2010, "Gait
/// Analysis: Normal and Pathological Function", 2nd ed.: loading response
/// 0-10 % of the cycle, pre-swing 50-60 %, swing 60-100 %, at ~1 s per
/// cycle):
/// - `rate_threshold_deg_s` 15: well above sensor noise through the
///   differentiator (~1 deg/s), small against the thigh's ~150 deg/s peak
///   rate; the threshold delays each event by `threshold / |thigh accel|`,
///   ~15-40 ms.
/// - `min_stance_s` and `min_swing_s` 0.25: no phase of a walking stride is
///   shorter (swing ~0.4 s, stance ~0.6 s); a wobble of the thigh inside a
///   phase cannot end it.
/// - `loading_time_s` 0.1: the loading response.
/// - `unloading_time_s` 0.1: pre-swing, from the thigh's peak extension to
///   toe-off.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ContactDetectorConfig {
    /// Thigh rate beyond which a reversal counts, deg/s.
    pub rate_threshold_deg_s: f64,
    /// Shortest stance (heel strike to start of unloading), s.
    pub min_stance_s: f64,
    /// Shortest swing (toe-off to heel strike), s.
    pub min_swing_s: f64,
    /// Load ramp 0 -> 1 after heel strike, s (0 = a step).
    pub loading_time_s: f64,
    /// Load ramp -> 0 before toe-off, s (0 = a step).
    pub unloading_time_s: f64,
}

impl Default for ContactDetectorConfig {
    fn default() -> Self {
        Self {
            rate_threshold_deg_s: 15.0,
            min_stance_s: 0.25,
            min_swing_s: 0.25,
            loading_time_s: 0.1,
            unloading_time_s: 0.1,
        }
    }
}

/// Phase of a [`ContactDetector`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectedPhase {
    /// Heel strike to the thigh's reversal at peak extension.
    Stance,
    /// The thigh flexes again; weight passes to the other leg.
    PreSwing,
    /// Toe-off to heel strike.
    Swing,
}

/// Infers contact and a load profile from the thigh's motion alone.
///
/// The thigh flexes through swing and extends through stance, so its
/// reversals mark the events (the MODEL.md's convention: the thigh's peak
/// flexion is the stance onset):
///
/// ```text
/// Swing    -> Stance   : thigh rate < -threshold  (just past peak flexion:
///                        terminal swing ends at heel strike), after min_swing_s
/// Stance   -> PreSwing : thigh rate > +threshold  (just past peak extension),
///                        after min_stance_s
/// PreSwing -> Swing    : the load has ramped to 0 (toe-off)
///
/// load fraction: Stance    min(1, t_stance / loading_time_s)
///                PreSwing  f0 (1 - t_preswing / unloading_time_s), f0 = load at its start
///                Swing     0
/// ```
///
/// Events lag the thigh's peaks by the threshold crossing (see
/// [`ContactDetectorConfig`]) plus any lag of the thigh rate itself (the
/// causal [`crate::ThighDifferentiator`]: 37.5 ms at 6 Hz). A thigh held
/// still keeps the current phase: standing stays loaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactDetector {
    cfg: ContactDetectorConfig,
    phase: DetectedPhase,
    time_in_phase_s: f64,
    unload_from: f64,
}

impl ContactDetector {
    /// A detector starting in `initial` (stance: standing on the leg, fully
    /// loaded; swing: foot in the air).
    ///
    /// ```
    /// use rorag_plant::{ContactDetector, ContactDetectorConfig, DetectedPhase};
    /// let d = ContactDetector::new(&ContactDetectorConfig::default(), DetectedPhase::Stance).unwrap();
    /// assert_eq!(d.phase(), DetectedPhase::Stance);
    /// ```
    pub fn new(
        cfg: &ContactDetectorConfig,
        initial: DetectedPhase,
    ) -> Result<Self, PlantConfigError> {
        above_within(
            "contact.rate_threshold_deg_s",
            cfg.rate_threshold_deg_s,
            0.0,
            1000.0,
        )?;
        within("contact.min_stance_s", cfg.min_stance_s, 0.0, 10.0)?;
        within("contact.min_swing_s", cfg.min_swing_s, 0.0, 10.0)?;
        within("contact.loading_time_s", cfg.loading_time_s, 0.0, 10.0)?;
        within("contact.unloading_time_s", cfg.unloading_time_s, 0.0, 10.0)?;
        Ok(Self {
            cfg: *cfg,
            phase: initial,
            // A detector that starts in stance is already fully loaded.
            time_in_phase_s: if initial == DetectedPhase::Stance {
                cfg.loading_time_s
            } else {
                0.0
            },
            unload_from: 1.0,
        })
    }

    /// The current phase.
    pub fn phase(&self) -> DetectedPhase {
        self.phase
    }

    /// Load fraction of the current phase (0 in swing).
    pub fn load_fraction(&self) -> f64 {
        match self.phase {
            DetectedPhase::Swing => 0.0,
            DetectedPhase::Stance => ramp_up(self.time_in_phase_s, self.cfg.loading_time_s),
            DetectedPhase::PreSwing => {
                self.unload_from * ramp_down(self.time_in_phase_s, self.cfg.unloading_time_s)
            }
        }
    }

    /// Advances by `dt_s` with the thigh's kinematics now; returns the
    /// contact to give the plant. A non-finite thigh rate or `dt_s` (or a
    /// negative `dt_s`) changes nothing.
    pub fn update(&mut self, thigh: &ThighKinematics, dt_s: f64) -> Contact {
        if dt_s.is_finite() && dt_s >= 0.0 && thigh.rate_deg_s.is_finite() {
            self.time_in_phase_s = (self.time_in_phase_s + dt_s).min(1.0e6);
            let rate = thigh.rate_deg_s;
            let threshold = self.cfg.rate_threshold_deg_s;
            match self.phase {
                DetectedPhase::Swing => {
                    if rate < -threshold && self.time_in_phase_s >= self.cfg.min_swing_s {
                        self.enter(DetectedPhase::Stance);
                    }
                }
                DetectedPhase::Stance => {
                    if rate > threshold && self.time_in_phase_s >= self.cfg.min_stance_s {
                        self.unload_from = self.load_fraction();
                        self.enter(DetectedPhase::PreSwing);
                    }
                }
                DetectedPhase::PreSwing => {
                    if self.time_in_phase_s >= self.cfg.unloading_time_s {
                        self.enter(DetectedPhase::Swing);
                    }
                }
            }
        }
        match self.phase {
            DetectedPhase::Swing => Contact::Swing,
            DetectedPhase::Stance => Contact::Load {
                fraction: self.load_fraction(),
            },
            DetectedPhase::PreSwing => Contact::PreSwing {
                fraction: self.load_fraction(),
            },
        }
    }

    fn enter(&mut self, phase: DetectedPhase) {
        self.phase = phase;
        self.time_in_phase_s = 0.0;
    }
}

fn ramp_up(t_s: f64, ramp_s: f64) -> f64 {
    if ramp_s > 0.0 {
        (t_s / ramp_s).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

fn ramp_down(t_s: f64, ramp_s: f64) -> f64 {
    if ramp_s > 0.0 {
        (1.0 - t_s / ramp_s).clamp(0.0, 1.0)
    } else {
        0.0
    }
}
