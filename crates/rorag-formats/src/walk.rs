//! Walk files: the format of `shared/data` and of `rorag synth`, read by
//! `rorag calibrate`/`replay`/`evaluate`/`sim`, the tests, the benches and
//! Python `rorag.read_walk` alike.
//!
//! Rules (beyond the CSV rules of [`crate::table`]: header required, ragged
//! rows and duplicate columns refused with `file:line`, blank lines
//! skipped, a header-only file refused):
//!
//! - Header `t_s,thigh_deg[,knee_deg][,axial_load_n]`, in any order;
//!   other columns are ignored.
//! - `t_s` (seconds) and `thigh_deg` (degrees) must be numbers in every row;
//!   an empty cell is an error with `file:line`.
//! - `knee_deg` is optional; an empty cell means "not measured" and reads as
//!   NaN (the core then flags `KNEE_MISSING`, MODEL.md §5).
//! - `axial_load_n` is optional: the pylon's load cell, N, compression
//!   positive; an empty cell (or no column) means no load cell and reads as
//!   NaN (the damper law then decides stance from the thigh, MODEL.md §6).
//!   A cell that is not a number is an error with `file:line`.
//! - `NaN`, `inf` spelled out read as such: rows are kept as written, since
//!   replay re-runs every row and the core rejects the bad ones exactly as
//!   the daemon would.

use std::path::Path;

use crate::table::{CsvError, Table, open};

/// Why a walk file was refused.
pub type WalkError = CsvError;

/// The header a walk file needs (for messages).
pub const WALK_HEADER: &str = "t_s,thigh_deg[,knee_deg][,axial_load_n]";

/// A loaded walk. Rows are kept as written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Walk {
    /// Time, seconds.
    pub t_s: Vec<f64>,
    /// Thigh angle, degrees.
    pub thigh_deg: Vec<f64>,
    /// Knee angle, degrees, when the file has a `knee_deg` column (empty
    /// cells are NaN).
    pub knee_deg: Option<Vec<f64>>,
    /// Axial load, N, when the file has an `axial_load_n` column (empty
    /// cells are NaN: not measured).
    pub axial_load_n: Option<Vec<f64>>,
}

impl Walk {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the walk has no rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The axial load of row `i`, N (NaN without a load cell column).
    pub fn axial_load_at(&self, i: usize) -> f64 {
        self.axial_load_n
            .as_ref()
            .and_then(|l| l.get(i).copied())
            .unwrap_or(f64::NAN)
    }

    /// The axial load at each of `source_t_s` (times of this walk, s), by
    /// linear interpolation, as [`rorag_analysis::warp::warp`] resamples the
    /// angles (its `source_t_s`); None without a load column.
    pub fn axial_load_at_times(&self, source_t_s: &[f64]) -> Option<Vec<f64>> {
        let load = self.axial_load_n.as_deref()?;
        let n = load.len().min(self.t_s.len());
        let (t, load) = (&self.t_s[..n], &load[..n]);
        Some(
            source_t_s
                .iter()
                .map(|&s| rorag_analysis::signal::interpolate(t, load, s))
                .collect(),
        )
    }

    /// The core's view of it.
    pub fn as_core(&self) -> rorag_analysis::calibrate::Walk<'_> {
        rorag_analysis::calibrate::Walk {
            t_s: &self.t_s,
            thigh_deg: &self.thigh_deg,
            knee_deg: self.knee_deg.as_deref(),
        }
    }

    /// The rows with `from_s <= t < until_s`.
    pub fn window(&self, from_s: f64, until_s: f64) -> Walk {
        let keep: Vec<usize> = (0..self.len())
            .filter(|&i| self.t_s[i] >= from_s && self.t_s[i] < until_s)
            .collect();
        Walk {
            t_s: keep.iter().map(|&i| self.t_s[i]).collect(),
            thigh_deg: keep.iter().map(|&i| self.thigh_deg[i]).collect(),
            knee_deg: self
                .knee_deg
                .as_ref()
                .map(|k| keep.iter().map(|&i| k[i]).collect()),
            axial_load_n: self
                .axial_load_n
                .as_ref()
                .map(|l| keep.iter().map(|&i| l[i]).collect()),
        }
    }
}

/// Reads a walk CSV file.
pub fn load_csv(path: &Path) -> Result<Walk, WalkError> {
    let file = open(path)?;
    read_csv(std::io::BufReader::with_capacity(1 << 16, file), path)
}

/// Reads a walk CSV from `input`; `path` names it in errors.
pub fn read_csv<R: std::io::Read>(input: R, path: &Path) -> Result<Walk, WalkError> {
    let mut table = Table::new(input, path, WALK_HEADER)?;
    let t_col = table.require("t_s")?;
    let thigh_col = table.require("thigh_deg")?;
    let knee_col = table.find("knee_deg");
    let load_col = table.find("axial_load_n");
    let mut walk = Walk {
        knee_deg: knee_col.map(|_| Vec::new()),
        axial_load_n: load_col.map(|_| Vec::new()),
        ..Walk::default()
    };
    while let Some(row) = table.next_row()? {
        walk.t_s.push(row.number(t_col, "t_s")?);
        walk.thigh_deg.push(row.number(thigh_col, "thigh_deg")?);
        if let (Some(col), Some(knee)) = (knee_col, walk.knee_deg.as_mut()) {
            knee.push(row.number_or(col, "knee_deg", Some(f64::NAN))?);
        }
        if let (Some(col), Some(load)) = (load_col, walk.axial_load_n.as_mut()) {
            load.push(row.number_or(col, "axial_load_n", Some(f64::NAN))?);
        }
    }
    if walk.is_empty() {
        return Err(table.empty());
    }
    Ok(walk)
}

/// Writes a walk as CSV (`t_s,thigh_deg[,knee_deg][,axial_load_n]`),
/// numbers in shortest round-trip form (a NaN knee angle or load as `NaN`,
/// which [`load_csv`] reads back as NaN).
pub fn write_csv(path: &Path, walk: &Walk) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    let knee = walk.knee_deg.as_deref();
    let load = walk.axial_load_n.as_deref();
    write!(out, "t_s,thigh_deg")?;
    if knee.is_some() {
        write!(out, ",knee_deg")?;
    }
    if load.is_some() {
        write!(out, ",axial_load_n")?;
    }
    writeln!(out)?;
    for i in 0..walk.len() {
        write!(out, "{:?},{:?}", walk.t_s[i], walk.thigh_deg[i])?;
        if let Some(k) = knee {
            write!(out, ",{:?}", k.get(i).copied().unwrap_or(f64::NAN))?;
        }
        if let Some(l) = load {
            write!(out, ",{:?}", l.get(i).copied().unwrap_or(f64::NAN))?;
        }
        writeln!(out)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Walk, WalkError> {
        read_csv(text.as_bytes(), Path::new("w.csv"))
    }

    #[test]
    fn reads_columns_in_any_order_and_ignores_others() {
        let w = read("knee_deg, side ,thigh_deg,t_s\n3, L ,2,0\n\n, R ,5,0.01\n").unwrap();
        assert_eq!(w.t_s, [0.0, 0.01]);
        assert_eq!(w.thigh_deg, [2.0, 5.0]);
        let knee = w.knee_deg.unwrap();
        assert_eq!(knee[0], 3.0);
        assert!(knee[1].is_nan(), "an empty knee cell is missing");
        assert_eq!(read("t_s,thigh_deg\n0,1\n").unwrap().knee_deg, None);
    }

    #[test]
    fn ragged_row_is_an_error_with_file_and_line() {
        let e = read("t_s,thigh_deg,knee_deg\n0,1,2\n0.1,2\n").unwrap_err();
        assert!(matches!(
            e,
            CsvError::Ragged {
                line: 3,
                cells: 2,
                expected: 3,
                ..
            }
        ));
        assert_eq!(e.to_string(), "w.csv:3: 2 cells, the header has 3");
        let e = read("t_s,thigh_deg\n0,1,9\n").unwrap_err();
        assert!(e.to_string().starts_with("w.csv:2: "), "{e}");
    }

    #[test]
    fn empty_required_cells_are_errors_with_line() {
        let e = read("t_s,thigh_deg,knee_deg\n0,1,2\n,2,3\n").unwrap_err();
        assert_eq!(e.to_string(), "w.csv:3: column `t_s` is empty");
        let e = read("t_s,thigh_deg\n0,1\n0.1,\n").unwrap_err();
        assert_eq!(e.to_string(), "w.csv:3: column `thigh_deg` is empty");
    }

    #[test]
    fn bad_cells_header_problems_and_empty_files() {
        let e = read("t_s,thigh_deg\n0,1\n0.1,abc\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "w.csv:3: column `thigh_deg`: `abc` is not a number"
        );
        let e = read("t_s,knee_deg\n0,1\n").unwrap_err();
        assert!(matches!(
            e,
            CsvError::MissingColumn {
                column: "thigh_deg",
                ..
            }
        ));
        let e = read("t_s,thigh_deg,t_s\n0,1,2\n").unwrap_err();
        assert!(matches!(e, CsvError::DuplicateColumn { .. }), "{e}");
        // A wide header: extra columns are ignored, a repeat among them is
        // named (the set check; a scan per name was quadratic in the width).
        let wide: String = (0..100_000).map(|i| format!(",x{i}")).collect();
        let w = read(&format!(
            "t_s,thigh_deg{wide}\n0,1{}\n",
            ",0".repeat(100_000)
        ))
        .unwrap();
        assert_eq!(w.thigh_deg, [1.0]);
        let e = read(&format!("t_s,thigh_deg{wide},x99999\n0,1\n")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "w.csv:1: column `x99999` appears twice in the header"
        );
        for text in ["", "t_s,thigh_deg\n", "t_s,thigh_deg\n\n"] {
            assert!(
                matches!(read(text), Err(CsvError::Empty { .. })),
                "{text:?}"
            );
        }
    }

    #[test]
    fn the_axial_load_column_is_optional_and_checked() {
        let w = read("t_s,thigh_deg,axial_load_n,knee_deg\n0,1,700.5,2\n0.01,2,,3\n").unwrap();
        let load = w.axial_load_n.as_deref().unwrap();
        assert_eq!(load[0], 700.5);
        assert!(load[1].is_nan(), "an empty load cell is no load");
        assert_eq!(w.axial_load_at(0), 700.5);
        assert!(w.axial_load_at(5).is_nan());
        let none = read("t_s,thigh_deg\n0,1\n").unwrap();
        assert_eq!(none.axial_load_n, None);
        assert!(none.axial_load_at(0).is_nan(), "no column: NaN");
        let e = read("t_s,thigh_deg,axial_load_n\n0,1,700\n0.01,2,heavy\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "w.csv:3: column `axial_load_n`: `heavy` is not a number"
        );
        let v = w.window(0.005, 1.0);
        assert!(v.axial_load_n.unwrap()[0].is_nan());
    }

    #[test]
    fn nan_spelled_out_is_kept() {
        let w = read("t_s,thigh_deg\n0,NaN\n").unwrap();
        assert!(w.thigh_deg[0].is_nan());
    }

    #[test]
    fn write_then_read_is_exact() {
        let dir = std::env::temp_dir().join(format!("rorag-formats-walk-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("w.csv");
        let walk = Walk {
            t_s: vec![0.0, 0.1 + 0.2, 1e-9],
            thigh_deg: vec![-12.5, 1.0 / 3.0, 7.0],
            knee_deg: Some(vec![f64::NAN, 2.0, 1e300]),
            axial_load_n: Some(vec![650.25, f64::NAN, -1.5]),
        };
        write_csv(&path, &walk).unwrap();
        let back = load_csv(&path).unwrap();
        assert_eq!(back.t_s, walk.t_s);
        assert_eq!(back.thigh_deg, walk.thigh_deg);
        let (a, b) = (back.knee_deg.unwrap(), walk.knee_deg.unwrap());
        assert!(a[0].is_nan() && a[1..] == b[1..]);
        let load = back.axial_load_n.unwrap();
        assert!(load[0] == 650.25 && load[1].is_nan() && load[2] == -1.5);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn window_keeps_rows_in_range() {
        let w = read("t_s,thigh_deg,knee_deg\n0,1,2\n1,2,3\n2,3,4\n").unwrap();
        let v = w.window(0.5, 2.0);
        assert_eq!((v.t_s, v.knee_deg), (vec![1.0], Some(vec![3.0])));
    }
}
