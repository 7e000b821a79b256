//! The stance hold (beyond the paper): the CPG waits while its stance runs
//! ahead of a wearer who stopped in stance, until the gait-state detector
//! recognises the stop.

use super::detector::GaitThresholds;

/// How far the reference's stance may run ahead of the wearer's thigh,
/// in the oscillator's `th1` (which spans 2 over a half):
/// `2 HYSTERESIS_FRACTION` = 0.5, a quarter of the swing, the travel the
/// turning-point detector itself needs before it trusts the thigh's
/// direction ([`crate::phase::HYSTERESIS_FRACTION`]). See [`holds_stance`].
pub const STANCE_LEAD_LIMIT: f64 = 2.0 * crate::phase::HYSTERESIS_FRACTION;

/// Whether the CPG must not be integrated on this sample because its
/// stance has run ahead of a wearer who is not going on (beyond the paper:
/// a knee released while its wearer stands is a fall).
///
/// A stop takes up to [`STILL_STRIDE_FRACTION`](super::detector::STILL_STRIDE_FRACTION)
/// of a stride to be told from a walking thigh's dwell (module docs). Without a hold the
/// reference walks on meanwhile: from a stop in mid-stance it goes through
/// late stance into swing, and the knee reference flexes to the swing peak
/// while the wearer stands on the knee, which the damper law then releases.
/// In stance the thigh is itself a monotonic phase variable (it falls from
/// peak flexion to peak extension), so the reference's stance progress is
/// held to the wearer's: with the wearer's thigh normalised by the stride
/// portrait, `x_a = (thigh - c) / h` (`c`, `h` the portrait's centre and half
/// swing, [`crate::phase::ThighPortrait`]), and the reference's `th1 =
/// cos(phi)` (1 at peak flexion, -1 at peak extension, docs/MODEL.md §2):
///
/// ```text
/// hold  <=>  reference in stance  and  wearer in stance (flag A)
///            and  |thigh'| < v_mid  and  th1 < x_a - STANCE_LEAD_LIMIT
/// ```
///
/// A walking wearer's normalised thigh falls with the reference's, so a
/// locked reference is never a quarter swing ahead of it; where the
/// portrait's centre lags a fast offset drift it may seem to be, so the
/// hold also needs the thigh slower than `v_mid`
/// ([`GaitThresholds::mid_rate_deg_per_s`], the slowest rate of a walking
/// thigh in the middle of its range, module docs). A wearer who
/// stopped holds the reference within a quarter swing of the posture
/// (from mid-stance, `th1 >= -0.5`: two thirds of the stance half, before
/// the knee's pre-swing flexion) until the stop is recognised or the thigh
/// moves on. Flag `A` switches to swing only on the detector's confirmed
/// peak extension, so the hold ends when the wearer really steps through.
/// In the first stride after a start the portrait may still have the
/// calibrated swing: the slowest walk followed (2x stride, 0.6x swing) is
/// then held for 64 ms once, a delay the lock makes up; once walking it is
/// never held (test `a_slow_small_walk_never_stands`).
/// Not held: a stop at peak extension (the reference goes into its swing
/// as it would in walking; the leg then trails and carries little
/// weight), and a non-finite or zero swing (no portrait yet).
pub fn holds_stance(
    reference_th1: f64,
    reference_in_stance: bool,
    wearer: &WearerThigh,
    th: &GaitThresholds,
) -> bool {
    let h = 0.5 * wearer.swing_deg;
    if !(h > 0.0) {
        return false;
    }
    let x_a = (wearer.thigh_deg - wearer.centre_deg) / h;
    reference_in_stance
        && wearer.in_stance
        && wearer.rate_deg_per_s.abs() < th.mid_rate_deg_per_s
        && reference_th1 < x_a - STANCE_LEAD_LIMIT
}

/// What [`holds_stance`] reads of the wearer's thigh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WearerThigh {
    /// Flag `A` of the turning-point detector: the wearer's stance half.
    pub in_stance: bool,
    /// Filtered thigh angle, degrees.
    pub thigh_deg: f64,
    /// Its rate, degrees per second.
    pub rate_deg_per_s: f64,
    /// The portrait's swing centre `c`, degrees.
    pub centre_deg: f64,
    /// The portrait's peak-to-peak swing `2 h`, degrees.
    pub swing_deg: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::GaitParams;

    /// The stance hold: a reference more than a quarter swing ahead of a
    /// slow thigh in stance is held; a moving thigh, a wearer in swing, a
    /// reference in swing, a small lead or no portrait are not.
    #[test]
    fn stance_hold_needs_a_slow_thigh_behind_a_leading_reference_in_stance() {
        let th = GaitThresholds::new(&GaitParams::default());
        let slow = 0.5 * th.mid_rate_deg_per_s;
        // Centre 5 deg, half swing 20 deg: the thigh at 5 deg is x_a = 0.
        let hold = |th1: f64, ref_stance: bool, in_stance: bool, rate: f64, swing: f64| {
            let wearer = WearerThigh {
                in_stance,
                thigh_deg: 5.0,
                rate_deg_per_s: rate,
                centre_deg: 5.0,
                swing_deg: swing,
            };
            holds_stance(th1, ref_stance, &wearer, &th)
        };
        assert!(hold(-0.6, true, true, slow, 40.0));
        assert!(hold(-0.6, true, true, -slow, 40.0));
        assert!(!hold(-0.4, true, true, slow, 40.0), "lead within the limit");
        assert!(!hold(-0.6, true, true, 2.0 * th.mid_rate_deg_per_s, 40.0));
        assert!(!hold(-0.6, true, false, slow, 40.0), "wearer in swing");
        assert!(!hold(-0.6, false, true, slow, 40.0), "reference in swing");
        assert!(!hold(-0.6, true, true, slow, 0.0), "no swing");
        assert!(!hold(-0.6, true, true, slow, f64::NAN));
        assert!(!hold(f64::NAN, true, true, slow, 40.0));
    }

    /// The lead is measured against the wearer's normalised thigh
    /// `(thigh - c) / h`, and both limits are strict: a lead of exactly a
    /// quarter swing, or a thigh at exactly `v_mid`, is not held. A zero
    /// swing is no portrait, wherever the thigh is.
    #[test]
    fn the_stance_hold_reads_the_normalised_thigh_with_strict_limits() {
        let th = GaitThresholds::new(&GaitParams::default());
        let slow = 0.5 * th.mid_rate_deg_per_s;
        let held = |th1: f64, thigh_deg: f64, rate: f64, swing: f64| {
            let wearer = WearerThigh {
                in_stance: true,
                thigh_deg,
                rate_deg_per_s: rate,
                centre_deg: 5.0,
                swing_deg: swing,
            };
            holds_stance(th1, true, &wearer, &th)
        };
        // 15 deg, centre 5, half swing 20: x_a = 0.5, held below th1 = 0.
        assert!(held(-0.1, 15.0, slow, 40.0));
        assert!(!held(0.1, 15.0, slow, 40.0));
        assert!(
            !held(-STANCE_LEAD_LIMIT, 5.0, slow, 40.0),
            "exactly the lead"
        );
        let v_mid = th.mid_rate_deg_per_s;
        assert!(!held(-0.6, 5.0, v_mid, 40.0), "exactly v_mid");
        assert!(!held(-0.6, 5.0, -v_mid, 40.0), "exactly -v_mid");
        assert!(
            !held(-0.6, 15.0, slow, 0.0),
            "no swing, the thigh off centre"
        );
    }
}
