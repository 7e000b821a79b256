//! Figure 6 of the paper as a table: the six cases of the time difference
//! `dt` between the wearer's (`A`) and the reference's (`B`) stance onsets.
//!
//! (a)-(c): `C: {0,0} -> {1,0} -> {1,1}`, wearer first, `dt > 0`, with the
//! reference's stance as long as, shorter than and longer than the wearer's;
//! (d)-(f): `C: {0,0} -> {0,1} -> {1,1}`, reference first, `dt < 0`, same three.
//! The stance lengths must not change `dt`: only the onsets count.

use rorag_core::phase::Figure6Timer;

const MS: u64 = 1_000_000;
const PAIR: u64 = 500 * MS;

/// Simulates one stride of both flags in 1 ms steps: A in stance during
/// `[a_on, a_on + a_len)`, B during `[b_on, b_on + b_len)`; returns the dt
/// the timer produced and the sequence of `C` states it saw.
fn stride(a_on: u64, a_len: u64, b_on: u64, b_len: u64) -> (Option<f64>, Vec<(bool, bool)>) {
    let mut timer = Figure6Timer::default();
    let mut dt = None;
    let mut seq = vec![(false, false)];
    let (mut a_prev, mut b_prev) = (false, false);
    for ms in 0..3000u64 {
        let a = (a_on..a_on + a_len).contains(&ms);
        let b = (b_on..b_on + b_len).contains(&ms);
        if a && !a_prev {
            dt = dt.or(timer.wearer_stance_onset(ms * MS, PAIR));
        }
        if b && !b_prev {
            dt = dt.or(timer.reference_stance_onset(ms * MS, PAIR));
        }
        if (a, b) != *seq.last().unwrap() {
            seq.push((a, b));
        }
        a_prev = a;
        b_prev = b;
    }
    (dt, seq)
}

#[test]
fn figure6_table() {
    // (case, A onset ms, A stance ms, B onset ms, B stance ms, expected dt s)
    let table = [
        ("a: wearer ahead, equal stance", 100, 600, 180, 600, 0.080),
        (
            "b: wearer ahead, reference stance shorter",
            100,
            600,
            180,
            450,
            0.080,
        ),
        (
            "c: wearer ahead, reference stance longer",
            100,
            600,
            180,
            750,
            0.080,
        ),
        (
            "d: reference ahead, equal stance",
            180,
            600,
            100,
            600,
            -0.080,
        ),
        (
            "e: reference ahead, reference stance shorter",
            180,
            600,
            100,
            450,
            -0.080,
        ),
        (
            "f: reference ahead, reference stance longer",
            180,
            600,
            100,
            750,
            -0.080,
        ),
    ];
    for (case, a_on, a_len, b_on, b_len, expected) in table {
        let (dt, seq) = stride(a_on, a_len, b_on, b_len);
        let dt = dt.unwrap_or_else(|| panic!("{case}: no dt"));
        assert!((dt - expected).abs() < 1e-12, "{case}: dt = {dt}");
        let start = if expected > 0.0 {
            (true, false)
        } else {
            (false, true)
        };
        assert_eq!(
            &seq[..3],
            &[(false, false), start, (true, true)],
            "{case}: C sequence"
        );
    }
}

#[test]
fn simultaneous_onsets_give_zero() {
    let (dt, _) = stride(100, 600, 100, 600);
    assert_eq!(dt, Some(0.0));
}

#[test]
fn onsets_more_than_half_a_cycle_apart_are_not_paired() {
    let mut t = Figure6Timer::default();
    assert_eq!(t.wearer_stance_onset(0, PAIR), None);
    assert_eq!(t.reference_stance_onset(PAIR + MS, PAIR), None);
    assert!(t.is_running(), "the later onset waits for a partner");
    // The wearer's next onset pairs with the pending reference onset.
    let dt = t.wearer_stance_onset(PAIR + 41 * MS, PAIR).unwrap();
    assert!((dt + 0.040).abs() < 1e-12);
}

#[test]
fn a_late_reported_wearer_onset_dated_earlier_still_counts_as_first() {
    // The detector confirms A's onset after B's, but dates it at the peak.
    let mut t = Figure6Timer::default();
    assert_eq!(t.reference_stance_onset(150 * MS, PAIR), None);
    let dt = t.wearer_stance_onset(120 * MS, PAIR).unwrap();
    assert!(
        (dt - 0.030).abs() < 1e-12,
        "wearer was first by 30 ms: {dt}"
    );
}
