//! The columns of `rorag replay` output, defined once: the CSV header the
//! CLI writes, the keys of Python `Generator.process` (`rorag.COLUMNS`) and
//! the row writer. The first five columns are a contract; new columns are
//! appended (`gait_state` as its code: 0 standing, 1 starting, 2 walking;
//! `gait_phase` in `[0, 1)`, 0 at heel strike).

use std::io::Write;

use rorag_core::Output;

/// Defines [`REPLAY_COLUMN_NAMES`] and [`REPLAY_COLUMNS`] from one list.
macro_rules! replay_columns {
    ($first:literal $(, $rest:literal)* $(,)?) => {
        /// The replay output columns, in file order.
        pub const REPLAY_COLUMN_NAMES: &[&str] = &[$first $(, $rest)*];
        /// The header line of `rorag replay` output (the names joined by `,`).
        pub const REPLAY_COLUMNS: &str = concat!($first $(, ",", $rest)*);
    };
}

replay_columns!(
    "t_s",
    "thigh_deg",
    "thigh_ref_deg",
    "knee_ref_deg",
    "damper_current_a",
    "omega_rad_s",
    "thigh_filtered_deg",
    "phase_a",
    "phase_b",
    "status",
    "gait_state",
    "gait_phase",
);

/// What a replay wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReplaySummary {
    /// Rows written.
    pub rows: usize,
    /// Rows whose sample the core rejected (flagged in `status`).
    pub rejected: usize,
}

/// The columns `rorag replay --plant` appends: the simulated knee
/// (`rorag_analysis::closed_loop`) at each row, and its rate.
pub const PLANT_COLUMN_NAMES: &[&str] = &["knee_plant_deg", "knee_plant_rate_deg_s"];

/// One row's output columns after `t_s,thigh_deg`.
fn write_output<W: Write>(out: &mut W, t: f64, x: f64, o: &Output) -> std::io::Result<()> {
    write!(
        out,
        "{t:?},{x:?},{:?},{:?},{:?},{:?},{:?},{},{},{},{},{:?}",
        o.thigh_ref_deg,
        o.knee_ref_deg,
        o.damper_current_a,
        o.omega_rad_s,
        o.thigh_filtered_deg,
        u8::from(o.phase_a),
        u8::from(o.phase_b),
        o.status.0,
        o.gait_state.code(),
        o.gait_phase
    )
}

/// Writes the header and one row per output: `t_s` and `thigh_deg` as read,
/// then the outputs, every number in shortest round-trip form (`phase_a`,
/// `phase_b` as 0/1, `status` as an integer). Rows stop at the shortest of
/// the three inputs. `out` is written as is (wrap a file in a `BufWriter`).
pub fn write_replay_rows<W: Write>(
    out: &mut W,
    t_s: &[f64],
    thigh_deg: &[f64],
    outputs: &[Output],
) -> std::io::Result<ReplaySummary> {
    let mut rejected = 0;
    let mut rows = 0;
    writeln!(out, "{REPLAY_COLUMNS}")?;
    for ((t, x), o) in t_s.iter().zip(thigh_deg).zip(outputs) {
        if o.status.has(rorag_core::Status::REJECTED) {
            rejected += 1;
        }
        rows += 1;
        write_replay_row(out, *t, *x, o)?;
    }
    Ok(ReplaySummary { rows, rejected })
}

/// One row of [`write_replay_rows`] (after its header), line end included:
/// for a writer that has the rows one at a time.
pub fn write_replay_row<W: Write>(
    out: &mut W,
    t_s: f64,
    thigh_deg: f64,
    o: &Output,
) -> std::io::Result<()> {
    write_output(out, t_s, thigh_deg, o)?;
    writeln!(out)
}

/// [`write_replay_rows`] of a closed-loop run, with the
/// [`PLANT_COLUMN_NAMES`] after the replay columns.
pub fn write_closed_loop_rows<W: Write>(
    out: &mut W,
    rows: &[rorag_analysis::closed_loop::ClosedLoopRow],
) -> std::io::Result<ReplaySummary> {
    let mut rejected = 0;
    writeln!(out, "{REPLAY_COLUMNS},{}", PLANT_COLUMN_NAMES.join(","))?;
    for r in rows {
        if r.output.status.has(rorag_core::Status::REJECTED) {
            rejected += 1;
        }
        write_output(out, r.t_s, r.thigh_deg, &r.output)?;
        writeln!(out, ",{:?},{:?}", r.knee_plant_deg, r.knee_plant_rate_deg_s)?;
    }
    Ok(ReplaySummary {
        rows: rows.len(),
        rejected,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_the_names_joined() {
        assert_eq!(REPLAY_COLUMN_NAMES.join(","), REPLAY_COLUMNS);
        assert_eq!(REPLAY_COLUMN_NAMES.len(), 12);
        assert_eq!(
            REPLAY_COLUMN_NAMES[..5],
            [
                "t_s",
                "thigh_deg",
                "thigh_ref_deg",
                "knee_ref_deg",
                "damper_current_a"
            ]
        );
    }

    #[test]
    fn rows_have_one_cell_per_column_and_count_rejections() {
        let cfg = rorag_core::Config::default();
        let mut g = rorag_core::Generator::new(&cfg).unwrap();
        let t = [0.0, 0.0, 0.01];
        let x = [1.0, 2.0, f64::NAN];
        let outputs = rorag_analysis::replay::process_rows(&mut g, &t, &x, None);
        let mut buf = Vec::new();
        let summary = write_replay_rows(&mut buf, &t, &x, &outputs).unwrap();
        assert_eq!(
            summary,
            ReplaySummary {
                rows: 3,
                rejected: 2
            }
        );
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(
            lines[1..].iter().all(|l| l.split(',').count() == 12),
            "{text}"
        );
        assert!(lines[3].starts_with("0.01,NaN,"), "{text}");
    }
}
