//! The calibration table of a coil driver: measured pairs (coil current,
//! driver output), monotone and piecewise linear between them.
//!
//! For the PWM driver the output is the duty cycle in ns of `period_ns`;
//! the pairs are measured on the assembled knee (set a duty, read the coil
//! current once it has settled, several coil time constants later), since
//! the current that a duty gives depends on the supply voltage, the coil's
//! resistance and the driver stage, none of which this program knows.
//!
//! Between two points `(i0, d0)` and `(i1, d1)` the output for a current
//! `i` is `d0 + (i - i0) * (d1 - d0) / (i1 - i0)`, rounded to the nearest
//! unit; a current beyond the table's ends takes the end's output (the
//! bridge refuses such commands before they get here; the clamp keeps the
//! conversion total).

/// One measured point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationPoint {
    /// Coil current, A.
    pub current_a: f64,
    /// The driver's output that gives it (PWM: duty cycle, ns).
    pub duty_ns: u64,
}

/// Why a calibration table is refused; names the point (0-based).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// Fewer than two points, or more than [`MAX_POINTS`].
    #[error("needs 2 to {MAX_POINTS} points, has {0}")]
    Points(usize),
    /// A current that is not finite or is negative (a coil driver for an MR
    /// damper drives one direction).
    #[error("point {index}: current {current_a} A must be finite and >= 0")]
    Current {
        /// The point.
        index: usize,
        /// Its current.
        current_a: f64,
    },
    /// Currents must increase strictly from point to point.
    #[error(
        "point {index}: current {current_a} A must be above the previous point's {previous_a} A"
    )]
    NotIncreasing {
        /// The point.
        index: usize,
        /// Its current.
        current_a: f64,
        /// The previous point's.
        previous_a: f64,
    },
    /// An output beyond the driver's range (PWM: the period).
    #[error("point {index}: duty {duty_ns} ns must be within [0, {max}] (the period)")]
    Output {
        /// The point.
        index: usize,
        /// Its output.
        duty_ns: u64,
        /// The largest output (the PWM period).
        max: u64,
    },
    /// The outputs must move one way only (rising, or falling for an
    /// inverting stage), and not stay the same throughout.
    #[error(
        "point {index}: the duty must be monotone (all rising or all falling) and not constant"
    )]
    NotMonotone {
        /// The first point that breaks the direction.
        index: usize,
    },
    /// The table does not cover the currents the bridge may be told to set.
    #[error(
        "the table spans [{first_a}, {last_a}] A; it must cover [0, {i_max_a}] (from 0 A to i_max_a)"
    )]
    Coverage {
        /// First point's current.
        first_a: f64,
        /// Last point's current.
        last_a: f64,
        /// The largest current a command may carry.
        i_max_a: f64,
    },
}

/// Most points a table may have (a calibration measures a handful; the
/// bound keeps the per-command search short).
pub const MAX_POINTS: usize = 64;

/// A validated calibration table (see the module docs for the rule).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationTable {
    points: Vec<CalibrationPoint>,
}

impl CalibrationTable {
    /// Checks `points` (at least two, at most [`MAX_POINTS`]; currents
    /// finite, `>= 0` and strictly increasing, from 0 A to at least
    /// `i_max_a`; outputs within `[0, max_output]` and monotone, not
    /// constant).
    ///
    /// ```
    /// use rorag_bridge::calibration::{CalibrationPoint as P, CalibrationTable};
    /// let t = CalibrationTable::new(
    ///     vec![P { current_a: 0.0, duty_ns: 0 }, P { current_a: 2.0, duty_ns: 40_000 }],
    ///     50_000,
    ///     2.0,
    /// )
    /// .unwrap();
    /// assert_eq!(t.output(1.0), 20_000);
    /// ```
    pub fn new(
        points: Vec<CalibrationPoint>,
        max_output: u64,
        i_max_a: f64,
    ) -> Result<Self, CalibrationError> {
        validate(&points, max_output, i_max_a)?;
        Ok(Self { points })
    }

    /// The output for `current_a` (module docs: linear between the two
    /// points around it, the end's output beyond an end, NaN as 0 A). No
    /// allocation; a binary search over at most [`MAX_POINTS`] points.
    pub fn output(&self, current_a: f64) -> u64 {
        let first = self.points[0];
        let last = self.points[self.points.len() - 1];
        // `!(>)` also takes NaN to the first point (the bridge refuses NaN
        // before it gets here; this keeps the conversion total).
        if !(current_a > first.current_a) {
            return first.duty_ns;
        }
        if current_a >= last.current_a {
            return last.duty_ns;
        }
        // The first point above `current_a`: index 1 at least (the first
        // point is below it) and at most the last (which is above it).
        let k = self.points.partition_point(|p| p.current_a <= current_a);
        let (p0, p1) = (self.points[k - 1], self.points[k]);
        let fraction = (current_a - p0.current_a) / (p1.current_a - p0.current_a);
        let duty = p0.duty_ns as f64 + fraction * (p1.duty_ns as f64 - p0.duty_ns as f64);
        // Within [min(d0, d1), max(d0, d1)] by construction; the clamp guards
        // the rounding.
        let (lo, hi) = (p0.duty_ns.min(p1.duty_ns), p0.duty_ns.max(p1.duty_ns));
        (duty.round() as u64).clamp(lo, hi)
    }
}

/// The rules of [`CalibrationTable::new`].
fn validate(
    points: &[CalibrationPoint],
    max_output: u64,
    i_max_a: f64,
) -> Result<(), CalibrationError> {
    if !(2..=MAX_POINTS).contains(&points.len()) {
        return Err(CalibrationError::Points(points.len()));
    }
    let mut rising = None;
    for (index, p) in points.iter().enumerate() {
        if !(p.current_a.is_finite() && p.current_a >= 0.0) {
            return Err(CalibrationError::Current {
                index,
                current_a: p.current_a,
            });
        }
        if p.duty_ns > max_output {
            return Err(CalibrationError::Output {
                index,
                duty_ns: p.duty_ns,
                max: max_output,
            });
        }
        let Some(prev) = index.checked_sub(1).map(|k| points[k]) else {
            continue;
        };
        if !(p.current_a > prev.current_a) {
            return Err(CalibrationError::NotIncreasing {
                index,
                current_a: p.current_a,
                previous_a: prev.current_a,
            });
        }
        let step = p.duty_ns.cmp(&prev.duty_ns);
        if step != core::cmp::Ordering::Equal {
            let up = step == core::cmp::Ordering::Greater;
            if *rising.get_or_insert(up) != up {
                return Err(CalibrationError::NotMonotone { index });
            }
        }
    }
    if rising.is_none() {
        return Err(CalibrationError::NotMonotone { index: 0 });
    }
    let (first, last) = (points[0], points[points.len() - 1]);
    if !(first.current_a == 0.0 && last.current_a >= i_max_a) {
        return Err(CalibrationError::Coverage {
            first_a: first.current_a,
            last_a: last.current_a,
            i_max_a,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(current_a: f64, duty_ns: u64) -> CalibrationPoint {
        CalibrationPoint { current_a, duty_ns }
    }

    fn table() -> CalibrationTable {
        // A driver with a dead band: no current below 5 us of duty.
        CalibrationTable::new(
            vec![p(0.0, 5_000), p(0.5, 15_000), p(2.0, 45_000)],
            50_000,
            2.0,
        )
        .unwrap()
    }

    #[test]
    fn outputs_are_linear_between_points_and_exact_at_them() {
        let t = table();
        assert_eq!(t.output(0.0), 5_000);
        assert_eq!(t.output(0.25), 10_000);
        assert_eq!(t.output(0.5), 15_000);
        assert_eq!(t.output(1.0), 25_000);
        assert_eq!(t.output(1.25), 30_000);
        assert_eq!(t.output(2.0), 45_000);
        // Rounded to the nearest ns: 0.5 + 1e-9 A is 15_000.02 ns.
        assert_eq!(t.output(0.5 + 1e-9), 15_000);
        assert_eq!(t.output(0.5 + 1e-4), 15_002);
    }

    #[test]
    fn beyond_the_ends_and_nan_take_an_end() {
        let t = table();
        assert_eq!(t.output(-1.0), 5_000);
        assert_eq!(t.output(f64::NAN), 5_000);
        assert_eq!(t.output(3.0), 45_000);
        assert_eq!(t.output(f64::INFINITY), 45_000);
    }

    #[test]
    fn a_falling_table_for_an_inverting_stage() {
        let t = CalibrationTable::new(vec![p(0.0, 50_000), p(2.0, 10_000)], 50_000, 2.0).unwrap();
        assert_eq!(t.output(0.5), 40_000);
        assert_eq!(t.output(2.0), 10_000);
    }

    #[test]
    fn bad_tables_are_refused_naming_the_point() {
        let refuse = |pts: Vec<CalibrationPoint>| CalibrationTable::new(pts, 50_000, 2.0);
        assert_eq!(refuse(vec![p(0.0, 0)]), Err(CalibrationError::Points(1)));
        assert_eq!(
            refuse(vec![p(0.0, 0); MAX_POINTS + 1]),
            Err(CalibrationError::Points(MAX_POINTS + 1))
        );
        assert!(matches!(
            refuse(vec![p(0.0, 0), p(1.0, 10), p(1.0, 20), p(2.0, 30)]),
            Err(CalibrationError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            refuse(vec![p(0.0, 0), p(2.0, 10), p(1.0, 20)]),
            Err(CalibrationError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            refuse(vec![p(0.0, 0), p(f64::NAN, 10), p(2.0, 20)]),
            Err(CalibrationError::Current { index: 1, .. })
        ));
        assert!(matches!(
            refuse(vec![p(-0.5, 0), p(2.0, 20)]),
            Err(CalibrationError::Current { index: 0, .. })
        ));
        assert!(matches!(
            refuse(vec![p(0.0, 0), p(2.0, 50_001)]),
            Err(CalibrationError::Output {
                index: 1,
                duty_ns: 50_001,
                max: 50_000
            })
        ));
        assert!(matches!(
            refuse(vec![p(0.0, 0), p(1.0, 30_000), p(2.0, 20_000)]),
            Err(CalibrationError::NotMonotone { index: 2 })
        ));
        assert!(matches!(
            refuse(vec![p(0.0, 7), p(2.0, 7)]),
            Err(CalibrationError::NotMonotone { index: 0 })
        ));
        assert!(matches!(
            refuse(vec![p(0.1, 0), p(2.0, 20)]),
            Err(CalibrationError::Coverage { .. })
        ));
        assert!(matches!(
            refuse(vec![p(0.0, 0), p(1.9, 20)]),
            Err(CalibrationError::Coverage { .. })
        ));
        // A flat stretch inside a rising table is monotone.
        assert!(refuse(vec![p(0.0, 0), p(0.2, 0), p(2.0, 20)]).is_ok());
        let shown = refuse(vec![p(0.0, 0), p(2.0, 50_001)])
            .unwrap_err()
            .to_string();
        assert!(
            shown.contains("point 1") && shown.contains("50001"),
            "{shown}"
        );
    }

    proptest! {
        /// Monotone between any two currents, within the outputs of the
        /// points around it, exact at every point.
        #[test]
        fn the_output_is_monotone_and_within_its_segment(
            steps in proptest::collection::vec((0.01f64..1.0, 0u64..5_000), 1..10),
            a in -0.5f64..12.0,
            b in -0.5f64..12.0,
        ) {
            let mut pts = vec![p(0.0, 0)];
            for (di, dd) in &steps {
                let last = pts[pts.len() - 1];
                pts.push(p(last.current_a + di, last.duty_ns + dd + 1));
            }
            let max = pts[pts.len() - 1].duty_ns;
            let i_max = pts[pts.len() - 1].current_a;
            let t = CalibrationTable::new(pts.clone(), max, i_max).unwrap();
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            prop_assert!(t.output(lo) <= t.output(hi));
            prop_assert!(t.output(hi) <= max);
            for q in &pts {
                prop_assert_eq!(t.output(q.current_a), q.duty_ns);
            }
        }
    }
}
