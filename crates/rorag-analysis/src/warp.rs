//! Time warping: a recorded walk replayed with a slowly varying playback rate,
//! so the stride shapes stay real while the cadence changes (how speed
//! changes are tested; the real recordings are at constant speed).
//!
//! Output time `tau`, source time `s(tau) = s0 + integral of rate(u) du`.
//! A rate of 1.2 walks 20 % faster (cycle times / 1.2).

use std::vec::Vec;

use crate::signal::interpolate;

/// Playback rate as a function of output time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedProfile {
    /// A constant rate.
    Constant(f64),
    /// `from` until `start_s`, linear to `to` at `end_s`, `to` after.
    Ramp {
        /// Rate before the ramp.
        from: f64,
        /// Rate after the ramp.
        to: f64,
        /// Output time the ramp starts, seconds.
        start_s: f64,
        /// Output time the ramp ends, seconds.
        end_s: f64,
    },
    /// `before` until `at_s`, then `after`.
    Step {
        /// Rate before the step.
        before: f64,
        /// Rate after the step.
        after: f64,
        /// Output time of the step, seconds.
        at_s: f64,
    },
}

impl SpeedProfile {
    /// Rate at output time `tau_s`.
    pub fn rate(&self, tau_s: f64) -> f64 {
        match *self {
            SpeedProfile::Constant(r) => r,
            SpeedProfile::Ramp {
                from,
                to,
                start_s,
                end_s,
            } => {
                if tau_s <= start_s {
                    from
                } else if tau_s >= end_s || end_s <= start_s {
                    to
                } else {
                    from + (to - from) * (tau_s - start_s) / (end_s - start_s)
                }
            }
            SpeedProfile::Step {
                before,
                after,
                at_s,
            } => {
                if tau_s < at_s {
                    before
                } else {
                    after
                }
            }
        }
    }

    /// Whether every rate is finite and within `[0.2, 5]`.
    pub fn is_valid(&self) -> bool {
        let ok = |r: f64| r.is_finite() && (0.2..=5.0).contains(&r);
        match *self {
            SpeedProfile::Constant(r) => ok(r),
            SpeedProfile::Ramp {
                from,
                to,
                start_s,
                end_s,
            } => ok(from) && ok(to) && start_s.is_finite() && end_s.is_finite(),
            SpeedProfile::Step {
                before,
                after,
                at_s,
            } => ok(before) && ok(after) && at_s.is_finite(),
        }
    }
}

/// A walk sampled on a uniform output grid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WarpedWalk {
    /// Output times, seconds from 0.
    pub t_s: Vec<f64>,
    /// Thigh angle, degrees.
    pub thigh_deg: Vec<f64>,
    /// Knee angle, degrees (NaN where the source had none).
    pub knee_deg: Vec<f64>,
    /// Source time of every output sample, seconds.
    pub source_t_s: Vec<f64>,
}

impl WarpedWalk {
    /// The output times of events at source times `source_s` (e.g. a
    /// walk's heel strikes), interpolated on the warp's own time map; events
    /// outside the warped span are dropped.
    pub fn output_times(&self, source_s: &[f64]) -> Vec<f64> {
        let (Some(&first), Some(&last)) = (self.source_t_s.first(), self.source_t_s.last()) else {
            return Vec::new();
        };
        source_s
            .iter()
            .copied()
            .filter(|&s| s >= first && s <= last)
            .map(|s| interpolate(&self.source_t_s, &self.t_s, s))
            .collect()
    }
}

/// Resamples `(t_s, thigh, knee)` at `rate_hz` with the playback `profile`,
/// until the source runs out. The integral uses the trapezoid rule per
/// output step. `t_s` strictly increasing; `knee` may be empty.
pub fn warp(
    t_s: &[f64],
    thigh: &[f64],
    knee: &[f64],
    profile: &SpeedProfile,
    rate_hz: f64,
) -> WarpedWalk {
    if !profile.is_valid() {
        return WarpedWalk::default();
    }
    warp_with(t_s, thigh, knee, |tau| profile.rate(tau), rate_hz)
}

/// [`warp`] with any playback rate `rate(tau)` (e.g. several ramps, as the
/// cadence scenario of [`crate::scenario`] needs). Rates are clamped to
/// `[0.2, 5]`, the range [`SpeedProfile::is_valid`] accepts.
pub fn warp_with(
    t_s: &[f64],
    thigh: &[f64],
    knee: &[f64],
    rate: impl Fn(f64) -> f64,
    rate_hz: f64,
) -> WarpedWalk {
    let mut out = WarpedWalk::default();
    let n = t_s.len().min(thigh.len());
    if n < 2 || !(rate_hz > 0.0) {
        return out;
    }
    let rate = |tau: f64| {
        let r = rate(tau);
        if r.is_finite() {
            r.clamp(0.2, 5.0)
        } else {
            1.0
        }
    };
    let dt = 1.0 / rate_hz;
    let end = t_s[n - 1];
    let mut s = t_s[0];
    let mut k = 0u64;
    while s <= end {
        let tau = k as f64 * dt;
        out.t_s.push(tau);
        out.source_t_s.push(s);
        out.thigh_deg.push(interpolate(&t_s[..n], &thigh[..n], s));
        out.knee_deg.push(if knee.len() >= n {
            interpolate(&t_s[..n], &knee[..n], s)
        } else {
            f64::NAN
        });
        s += 0.5 * (rate(tau) + rate(tau + dt)) * dt;
        k += 1;
    }
    out
}

/// A profile string that could not be parsed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProfileParseError;

impl core::fmt::Display for ProfileParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(
            "speed profile must be `constant:RATE`, `ramp:FROM:TO:START_S:END_S` or `step:BEFORE:AFTER:AT_S` \
             (rates 0.2..5, 1 = as recorded)",
        )
    }
}

impl core::error::Error for ProfileParseError {}

impl core::str::FromStr for SpeedProfile {
    type Err = ProfileParseError;

    /// `constant:1.1`, `ramp:1.0:1.25:20:40`, `step:1.0:0.8:30`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut parts = s.split(':');
        let kind = parts.next().ok_or(ProfileParseError)?;
        let mut nums = [0.0f64; 4];
        let mut count = 0;
        for p in parts {
            if count == 4 {
                return Err(ProfileParseError);
            }
            nums[count] = p.trim().parse().map_err(|_| ProfileParseError)?;
            count += 1;
        }
        let profile = match (kind, count) {
            ("constant", 1) => SpeedProfile::Constant(nums[0]),
            ("ramp", 4) => SpeedProfile::Ramp {
                from: nums[0],
                to: nums[1],
                start_s: nums[2],
                end_s: nums[3],
            },
            ("step", 3) => SpeedProfile::Step {
                before: nums[0],
                after: nums[1],
                at_s: nums[2],
            },
            _ => return Err(ProfileParseError),
        };
        if profile.is_valid() {
            Ok(profile)
        } else {
            Err(ProfileParseError)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_follow_the_warp() {
        let t: Vec<f64> = (0..=1000).map(|k| f64::from(k) * 0.01).collect();
        let x: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let w = warp(&t, &x, &[], &SpeedProfile::Constant(2.0), 100.0);
        let out = w.output_times(&[-1.0, 1.0, 3.0, 11.0]);
        assert_eq!(out.len(), 2, "events outside the source are dropped");
        assert!(
            (out[0] - 0.5).abs() < 1e-9 && (out[1] - 1.5).abs() < 1e-9,
            "{out:?}"
        );
        assert!(WarpedWalk::default().output_times(&[1.0]).is_empty());
    }
}
