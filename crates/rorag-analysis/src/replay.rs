//! Offline re-run of the core over a recorded walk, exactly as the daemon
//! runs it: one [`Generator::process`] per row, in row order.

use std::vec::Vec;

use rorag_core::generator::{Generator, Output, Sample};
use rorag_core::time::seconds_to_ns;

/// Builds the sample for one recording row (`knee_deg` NaN when the walk has
/// no knee column). A time with no wire representation (negative, NaN)
/// becomes a sample with a NaN thigh angle, which the input check rejects.
pub fn row_sample(t_s: f64, thigh_deg: f64, knee_deg: f64) -> Sample {
    match seconds_to_ns(t_s) {
        Some(t_ns) => Sample {
            t_ns,
            thigh_deg,
            knee_deg,
            axial_load_n: f64::NAN,
        },
        // Not representable: make it a sample the input check refuses.
        None => Sample {
            t_ns: 0,
            thigh_deg: f64::NAN,
            knee_deg,
            axial_load_n: f64::NAN,
        },
    }
}

/// Runs `generator` over every row; `knee_deg` may be `None` (thigh only);
/// no load cell. Returns exactly one output per row. Lengths must match (the
/// caller checks; extra entries of longer slices are ignored).
pub fn process_rows(
    generator: &mut Generator,
    t_s: &[f64],
    thigh_deg: &[f64],
    knee_deg: Option<&[f64]>,
) -> Vec<Output> {
    let mut out = Vec::with_capacity(t_s.len().min(thigh_deg.len()));
    process_rows_each(generator, t_s, thigh_deg, knee_deg, None, |o| out.push(*o));
    out
}

/// [`process_rows`] with an optional axial-load column (`axial_load_n`,
/// N; `None` or NaN entries: no load cell), handing each output to `f`
/// instead of collecting them (the same row loop; lets a caller write
/// columns directly).
pub fn process_rows_each(
    generator: &mut Generator,
    t_s: &[f64],
    thigh_deg: &[f64],
    knee_deg: Option<&[f64]>,
    axial_load_n: Option<&[f64]>,
    mut f: impl FnMut(&Output),
) {
    let n = t_s.len().min(thigh_deg.len());
    for i in 0..n {
        let knee = knee_deg.and_then(|k| k.get(i).copied()).unwrap_or(f64::NAN);
        let mut sample = row_sample(t_s[i], thigh_deg[i], knee);
        sample.axial_load_n = axial_load_n
            .and_then(|l| l.get(i).copied())
            .unwrap_or(f64::NAN);
        f(&generator.process(sample));
    }
}
