//! Stance/swing phase of the wearer's thigh and the Figure-6 time difference
//! (SPEC section 4, paper eq. 9 and Figure 6).
//!
//! **Flag `A` (wearer).** Eq. 9 sets `A = 1` while `th_a' <= 0`. A raw sign
//! test chatters at the turning points under sensor noise, and a slow walk's
//! double-peaked flexion plateau would start two gaits per stride. Choice
//! made here (the paper is silent): a hysteresis turning-point detector on the
//! filtered thigh. While `A = 0` it tracks the running maximum; when the thigh
//! has fallen `hysteresis_deg` below it, `A` becomes 1 and the **stance onset
//! is dated at the maximum** (the true turning point, not the later detection).
//! Symmetrically for the swing onset at the running minimum. So `A` can change
//! at most once per `hysteresis_deg` of travel, and event times are not biased
//! by the detection delay.
//!
//! **Flag `B` (reference)** is `th1' <= 0` of the oscillator; it is noise-free
//! and needs no debouncing.
//!
//! **Time difference `dt`** ([`Figure6Timer`]): `C = {A, B}`;
//! `{0,0} -> {1,0}` starts the timer and `{1,0} -> {1,1}` stops it with
//! `dt > 0` (wearer ahead); `{0,0} -> {0,1}` starts it and `{0,1} -> {1,1}`
//! stops it with `dt < 0` (reference ahead); `{0,0} -> {1,1}` in one step is
//! `dt = 0`. Because `A`'s onsets are dated at the turning point, the timer
//! runs on event *times*: an `A` onset reported after `B`'s but dated before
//! it still counts as "`A` first".

/// A turning point of the wearer's thigh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThighEvent {
    /// Peak flexion: `A` turned 0 -> 1 (a new gait starts), dated at the peak.
    StanceOnset {
        /// Time of the peak, ns.
        t_ns: u64,
    },
    /// Peak extension: `A` turned 1 -> 0, dated at the minimum.
    SwingOnset {
        /// Time of the minimum, ns.
        t_ns: u64,
    },
}

/// Hysteresis turning-point detector giving the debounced flag `A`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseDetector {
    stance: bool,
    extreme_deg: f64,
    extreme_t_ns: u64,
    primed: bool,
}

impl Default for PhaseDetector {
    fn default() -> Self {
        Self::new()
    }
}

impl PhaseDetector {
    /// A detector that has not seen a sample; it starts in swing (`A = 0`),
    /// looking for the first peak flexion.
    pub const fn new() -> Self {
        Self {
            stance: false,
            extreme_deg: 0.0,
            extreme_t_ns: 0,
            primed: false,
        }
    }

    /// Flag `A`: `true` in the wearer's stance half.
    pub fn a(&self) -> bool {
        self.stance
    }

    /// Feeds one filtered thigh angle; returns the turning point it confirms.
    pub fn update(&mut self, t_ns: u64, thigh_deg: f64, hysteresis_deg: f64) -> Option<ThighEvent> {
        if !self.primed {
            self.primed = true;
            self.extreme_deg = thigh_deg;
            self.extreme_t_ns = t_ns;
            return None;
        }
        if self.stance {
            if thigh_deg < self.extreme_deg {
                self.extreme_deg = thigh_deg;
                self.extreme_t_ns = t_ns;
            } else if thigh_deg > self.extreme_deg + hysteresis_deg {
                let event = ThighEvent::SwingOnset {
                    t_ns: self.extreme_t_ns,
                };
                self.stance = false;
                self.extreme_deg = thigh_deg;
                self.extreme_t_ns = t_ns;
                return Some(event);
            }
        } else if thigh_deg > self.extreme_deg {
            self.extreme_deg = thigh_deg;
            self.extreme_t_ns = t_ns;
        } else if thigh_deg < self.extreme_deg - hysteresis_deg {
            let event = ThighEvent::StanceOnset {
                t_ns: self.extreme_t_ns,
            };
            self.stance = true;
            self.extreme_deg = thigh_deg;
            self.extreme_t_ns = t_ns;
            return Some(event);
        }
        None
    }
}

/// Which flag turned to stance first in the current pairing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pending {
    None,
    /// `{0,0} -> {1,0}` happened at this time: wearer first.
    Wearer(u64),
    /// `{0,0} -> {0,1}` happened at this time: reference first.
    Reference(u64),
}

/// Figure-6 timer: pairs each wearer stance onset with the reference's.
///
/// A pending onset that finds no partner within `max_pair_ns` (half the
/// nominal cycle, set by the caller) is dropped: the two signals are then
/// more than half a cycle apart and no meaningful `dt` exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Figure6Timer {
    pending: Pending,
}

impl Default for Figure6Timer {
    fn default() -> Self {
        Self {
            pending: Pending::None,
        }
    }
}

impl Figure6Timer {
    /// Records the wearer's stance onset (`A: 0 -> 1`) dated `t_ns`; returns
    /// `dt` in seconds when it completes a pair.
    pub fn wearer_stance_onset(&mut self, t_ns: u64, max_pair_ns: u64) -> Option<f64> {
        match self.pending {
            Pending::Reference(t_b) if t_ns.abs_diff(t_b) <= max_pair_ns => {
                self.pending = Pending::None;
                Some(signed_s(t_b, t_ns))
            }
            _ => {
                self.pending = Pending::Wearer(t_ns);
                None
            }
        }
    }

    /// Records the reference's stance onset (`B: 0 -> 1`) at `t_ns`.
    pub fn reference_stance_onset(&mut self, t_ns: u64, max_pair_ns: u64) -> Option<f64> {
        match self.pending {
            Pending::Wearer(t_a) if t_ns.abs_diff(t_a) <= max_pair_ns => {
                self.pending = Pending::None;
                Some(signed_s(t_ns, t_a))
            }
            _ => {
                self.pending = Pending::Reference(t_ns);
                None
            }
        }
    }

    /// Whether an onset is waiting for its partner (the timer runs).
    pub fn is_running(&self) -> bool {
        self.pending != Pending::None
    }
}

/// `dt = t_b - t_a` in seconds: positive when the wearer (`A`) was first.
fn signed_s(t_b_ns: u64, t_a_ns: u64) -> f64 {
    if t_b_ns >= t_a_ns {
        (t_b_ns - t_a_ns) as f64 * 1e-9
    } else {
        -((t_a_ns - t_b_ns) as f64 * 1e-9)
    }
}

/// Phase of the wearer's thigh from its phase portrait, rad in `(-pi, pi]`
/// (phase-lock mode; beyond the paper).
///
/// The thigh is read as the model's `th1 = cos(phi)`: `x = (th - c) / h` with
/// the gait's centre `c = At/2 - ht` and half swing `h = At/2`, and
/// `sin(phi) = -th' / (h W)` with `W` the frequency of the half the thigh is
/// in (`th' <= 0`: stance). So `phi = atan2(-th' / (h W), x)`: 0 at peak
/// flexion, `pi` at peak extension, advancing `pi` per half like `th1`.
/// `lag_rad` (the low-pass filter's phase lag at the gait frequency) is added
/// back.
pub fn thigh_phase_rad(
    thigh_deg: f64,
    rate_deg_per_s: f64,
    gait: &crate::params::GaitParams,
    w: &crate::oscillator::HalfFrequencies,
    lag_rad: f64,
) -> f64 {
    let h = 0.5 * gait.thigh_amplitude_deg;
    let c = h - gait.thigh_offset_deg;
    let w_half = w.for_half(rate_deg_per_s <= 0.0);
    let phi = libm::atan2(-rate_deg_per_s / (h * w_half), (thigh_deg - c) / h);
    crate::frequency::wrap_pi(phi + lag_rad)
}

/// Phase of the oscillator, rad in `(-pi, pi]`: `atan2(-th1' / W1, th1)`.
pub fn oscillator_phase_rad(
    state: &crate::oscillator::CpgState,
    w: &crate::oscillator::HalfFrequencies,
) -> f64 {
    let w1 = w.for_half(state.in_stance());
    libm::atan2(-state.th1_dot() / w1, state.th1())
}
