//! The gait-state detector: stepping motion and stillness of the filtered
//! thigh, with the constants and thresholds derived in the `gait_state`
//! module documentation.

use super::config::GaitState;
use crate::params::GaitParams;

/// Width of the quiet-standing sway band `B`, degrees (see module docs).
pub const STANDING_SWAY_BAND_DEG: f64 = 4.0;
/// `E / At`: stepping excursion as a fraction of the calibrated thigh swing.
pub const STEP_EXCURSION_FRACTION: f64 = 0.25;
/// `v_min / (pi At / T)`: slowest stepping rate counted, as a fraction of
/// the calibrated walk's peak thigh rate.
pub const MIN_STEP_RATE_FRACTION: f64 = 0.1;
/// `D / T_w`: stillness that means standing, as a fraction of the stride.
pub const STILL_STRIDE_FRACTION: f64 = 0.5;
/// `v_mid / (pi At / T)`: slowest walking rate in the middle half of the
/// thigh's range, as a fraction of the calibrated peak rate (module docs).
pub const MID_RANGE_RATE_FRACTION: f64 = 0.2;
/// Wearer stance onsets after a restart that end [`GaitState::Starting`].
pub const STARTING_STANCE_ONSETS: u32 = 2;

/// Thresholds derived from the calibrated gait (see module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitThresholds {
    /// Sway band `B`, degrees.
    pub band_deg: f64,
    /// Stepping excursion `E`, degrees.
    pub excursion_deg: f64,
    /// Longest time for the `B -> E` part of a stepping excursion, ns.
    pub max_step_ns: u64,
    /// Calibrated stride `T`, s.
    pub cycle_time_s: f64,
    /// Stillness that means standing in the middle half of the range, s.
    pub mid_still_s: f64,
    /// Slowest walking thigh rate in the middle half of the range `v_mid`,
    /// degrees per second.
    pub mid_rate_deg_per_s: f64,
    /// Calibrated thigh range `[-ht, At - ht]`, degrees (before a stride).
    pub range_deg: (f64, f64),
}

impl GaitThresholds {
    /// The thresholds for `gait` (validated parameters).
    pub fn new(gait: &GaitParams) -> Self {
        let at = gait.thigh_amplitude_deg;
        let t = gait.cycle_time_s;
        let band = STANDING_SWAY_BAND_DEG;
        let excursion = (STEP_EXCURSION_FRACTION * at).max(2.0 * band);
        let v_min = MIN_STEP_RATE_FRACTION * core::f64::consts::PI * at / t;
        let max_step_s = (excursion - band) / v_min;
        let v_mid = MID_RANGE_RATE_FRACTION * core::f64::consts::PI * at / t;
        Self {
            band_deg: band,
            excursion_deg: excursion,
            max_step_ns: (max_step_s * 1e9) as u64,
            cycle_time_s: t,
            mid_still_s: 2.0 * band / v_mid,
            mid_rate_deg_per_s: v_mid,
            range_deg: (-gait.thigh_offset_deg, at - gait.thigh_offset_deg),
        }
    }
}

/// One side of the stepping detector: an extreme and the last time the
/// thigh was within the band of it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Excursion {
    extreme_deg: f64,
    near_ns: u64,
}

/// What the detector decided on one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// No change of state.
    None,
    /// Standing -> Starting: restart the CPG at the wearer's phase now.
    Start,
    /// Starting -> Walking.
    Walk,
    /// Starting/Walking -> Standing: hold the references now.
    Stop,
}

/// The gait-state machine (state only; thresholds passed in).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitStateDetector {
    state: GaitState,
    primed: bool,
    rise: Excursion,
    fall: Excursion,
    still_start_ns: u64,
    still_min_deg: f64,
    still_max_deg: f64,
    last_onset_ns: Option<u64>,
    stride_s: Option<f64>,
    onsets_since_start: u32,
    /// Direction of the last stepping excursion: 1 rise, -1 fall, 0 none.
    last_dir: i8,
    /// Extremes at the last reversals (`None` before them).
    last_min_deg: Option<f64>,
    last_max_deg: Option<f64>,
}

impl Default for GaitStateDetector {
    fn default() -> Self {
        Self::new()
    }
}

impl GaitStateDetector {
    /// A detector in [`GaitState::Standing`] that has seen no sample.
    pub const fn new() -> Self {
        let e = Excursion {
            extreme_deg: 0.0,
            near_ns: 0,
        };
        Self {
            state: GaitState::Standing,
            primed: false,
            rise: e,
            fall: e,
            still_start_ns: 0,
            still_min_deg: 0.0,
            still_max_deg: 0.0,
            last_onset_ns: None,
            stride_s: None,
            onsets_since_start: 0,
            last_dir: 0,
            last_min_deg: None,
            last_max_deg: None,
        }
    }

    /// The current state.
    pub fn state(&self) -> GaitState {
        self.state
    }

    /// Puts the detector in `state` (e.g. [`GaitState::Walking`] when the
    /// gait state is disabled: it then never leaves it unless fed).
    pub fn force(&mut self, state: GaitState) {
        self.state = state;
    }

    /// The wearer's last accepted stride time `T_w`, s (`None` before one).
    pub fn stride_s(&self) -> Option<f64> {
        self.stride_s
    }

    /// Stillness `D` that means standing for a thigh still at `at_deg`, s
    /// (module docs).
    pub fn still_time_s(&self, th: &GaitThresholds, at_deg: f64) -> f64 {
        let lo = self.last_min_deg.unwrap_or(th.range_deg.0);
        let hi = self.last_max_deg.unwrap_or(th.range_deg.1);
        let near_turn = STILL_STRIDE_FRACTION * self.stride_s.unwrap_or(th.cycle_time_s);
        if hi > lo && (at_deg - 0.5 * (lo + hi)).abs() <= 0.25 * (hi - lo) {
            th.mid_still_s.min(near_turn)
        } else {
            near_turn
        }
    }

    /// Feeds one filtered thigh angle at `t_ns`; `stance_onset_ns` is the
    /// wearer's stance onset confirmed by this sample (from the phase
    /// detector), if any. Returns the transition taken.
    pub fn update(
        &mut self,
        th: &GaitThresholds,
        t_ns: u64,
        thigh_deg: f64,
        stance_onset_ns: Option<u64>,
    ) -> Transition {
        if !self.primed {
            self.primed = true;
            let e = Excursion {
                extreme_deg: thigh_deg,
                near_ns: t_ns,
            };
            self.rise = e;
            self.fall = e;
            self.restart_still(t_ns, thigh_deg);
            return Transition::None;
        }
        if let Some(onset) = stance_onset_ns {
            self.stance_onset(th, onset);
        }
        let stepping = self.stepping(th, t_ns, thigh_deg);
        // Stillness window.
        if thigh_deg < self.still_min_deg {
            self.still_min_deg = thigh_deg;
        }
        if thigh_deg > self.still_max_deg {
            self.still_max_deg = thigh_deg;
        }
        if self.still_max_deg - self.still_min_deg > th.band_deg {
            self.restart_still(t_ns, thigh_deg);
        }
        let still_ns = t_ns.saturating_sub(self.still_start_ns);
        let centre = 0.5 * (self.still_min_deg + self.still_max_deg);
        let still = still_ns as f64 * 1e-9 >= self.still_time_s(th, centre);
        match self.state {
            GaitState::Standing if stepping => {
                self.state = GaitState::Starting;
                self.onsets_since_start = 0;
                Transition::Start
            }
            GaitState::Starting | GaitState::Walking if still => {
                self.state = GaitState::Standing;
                Transition::Stop
            }
            GaitState::Starting if self.onsets_since_start >= STARTING_STANCE_ONSETS => {
                self.state = GaitState::Walking;
                Transition::Walk
            }
            _ => Transition::None,
        }
    }

    fn restart_still(&mut self, t_ns: u64, thigh_deg: f64) {
        self.still_start_ns = t_ns;
        self.still_min_deg = thigh_deg;
        self.still_max_deg = thigh_deg;
    }

    fn stance_onset(&mut self, th: &GaitThresholds, onset_ns: u64) {
        if self.state.is_moving() {
            self.onsets_since_start = self.onsets_since_start.saturating_add(1);
        }
        if let Some(last) = self.last_onset_ns
            && onset_ns > last
        {
            let stride = (onset_ns - last) as f64 * 1e-9;
            let (t_min, t_max) = crate::stride::stride_time_band_s(th.cycle_time_s);
            if stride >= t_min && stride <= t_max {
                self.stride_s = Some(stride);
            }
        }
        self.last_onset_ns = Some(onset_ns);
    }

    /// Both excursion trackers; `true` when one completes a stepping motion.
    fn stepping(&mut self, th: &GaitThresholds, t_ns: u64, x: f64) -> bool {
        let mut step = false;
        // Rise from a minimum.
        let r = &mut self.rise;
        if x < r.extreme_deg {
            r.extreme_deg = x;
        }
        if x <= r.extreme_deg + th.band_deg {
            r.near_ns = t_ns;
        }
        if x - r.extreme_deg >= th.excursion_deg {
            if self.last_dir != 1 {
                self.last_min_deg = Some(r.extreme_deg);
                self.last_dir = 1;
            }
            step |= t_ns.saturating_sub(r.near_ns) <= th.max_step_ns;
            *r = Excursion {
                extreme_deg: x,
                near_ns: t_ns,
            };
        }
        // Fall from a maximum.
        let f = &mut self.fall;
        if x > f.extreme_deg {
            f.extreme_deg = x;
        }
        if x >= f.extreme_deg - th.band_deg {
            f.near_ns = t_ns;
        }
        if f.extreme_deg - x >= th.excursion_deg {
            if self.last_dir != -1 {
                self.last_max_deg = Some(f.extreme_deg);
                self.last_dir = -1;
            }
            step |= t_ns.saturating_sub(f.near_ns) <= th.max_step_ns;
            *f = Excursion {
                extreme_deg: x,
                near_ns: t_ns,
            };
        }
        step
    }
}

#[cfg(test)]
#[path = "detector_tests.rs"]
mod tests;
