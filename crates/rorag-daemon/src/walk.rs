//! Walk files: CSV with a header, `t_s`, `thigh_deg` required, `knee_deg`
//! optional, other columns ignored (the format of `shared/data` and of
//! `rorag synth`). The one loader used by the CLI, the tests and the benches.

use std::fmt;
use std::path::{Path, PathBuf};

/// A loaded walk. Rows are kept as written (replay re-runs every row; the
/// core rejects the bad ones exactly as the daemon would).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Walk {
    /// Time, seconds.
    pub t_s: Vec<f64>,
    /// Thigh angle, degrees.
    pub thigh_deg: Vec<f64>,
    /// Knee angle, degrees, when the file has a `knee_deg` column (empty
    /// cells are NaN).
    pub knee_deg: Option<Vec<f64>>,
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

    /// The core's view of it.
    pub fn as_core(&self) -> rorag_core::calibrate::Walk<'_> {
        rorag_core::calibrate::Walk {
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
        }
    }
}

/// Why a walk file could not be read. Displayed as one line naming the file,
/// and the line and column where that applies.
#[derive(Debug)]
pub enum WalkError {
    /// The file could not be opened or read.
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// No header, or a header but no data row.
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A required column is missing from the header.
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: &'static str,
    },
    /// A cell is not a number.
    BadCell {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Column name.
        column: &'static str,
        /// The cell's text.
        text: String,
    },
    /// A row has fewer cells than the header needs, or is malformed CSV.
    BadRow {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for WalkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{}: cannot read: {source}", path.display()),
            Self::Empty { path } => write!(
                f,
                "{}: no data rows (a header `t_s,thigh_deg[,knee_deg]` and rows are needed)",
                path.display()
            ),
            Self::MissingColumn { path, column } => {
                write!(
                    f,
                    "{}:1: missing column `{column}` in the header",
                    path.display()
                )
            }
            Self::BadCell {
                path,
                line,
                column,
                text,
            } => {
                write!(
                    f,
                    "{}:{line}: column `{column}`: `{text}` is not a number",
                    path.display()
                )
            }
            Self::BadRow {
                path,
                line,
                message,
            } => write!(f, "{}:{line}: {message}", path.display()),
        }
    }
}

impl std::error::Error for WalkError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Reads a walk CSV.
pub fn load_csv(path: &Path) -> Result<Walk, WalkError> {
    let file = std::fs::File::open(path).map_err(|source| WalkError::Io {
        path: path.into(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(file);
    let headers = match reader.headers() {
        Ok(h) if !(h.is_empty() || (h.len() == 1 && h[0].is_empty())) => h.clone(),
        Ok(_) => return Err(WalkError::Empty { path: path.into() }),
        Err(e) => return Err(csv_error(path, e)),
    };
    let find = |name: &str| headers.iter().position(|h| h == name);
    let t_col = find("t_s").ok_or(WalkError::MissingColumn {
        path: path.into(),
        column: "t_s",
    })?;
    let thigh_col = find("thigh_deg").ok_or(WalkError::MissingColumn {
        path: path.into(),
        column: "thigh_deg",
    })?;
    let knee_col = find("knee_deg");
    let mut walk = Walk {
        knee_deg: knee_col.map(|_| Vec::new()),
        ..Walk::default()
    };
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(path, e))?;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() == 1 && record[0].is_empty() {
            continue; // blank line
        }
        let cell = |col: usize, name: &'static str, empty_is_nan: bool| -> Result<f64, WalkError> {
            let text = record.get(col).ok_or_else(|| WalkError::BadRow {
                path: path.into(),
                line,
                message: format!(
                    "{} cells, column `{name}` is number {}",
                    record.len(),
                    col + 1
                ),
            })?;
            if text.is_empty() && empty_is_nan {
                return Ok(f64::NAN);
            }
            text.parse::<f64>().map_err(|_| WalkError::BadCell {
                path: path.into(),
                line,
                column: name,
                text: text.into(),
            })
        };
        walk.t_s.push(cell(t_col, "t_s", false)?);
        walk.thigh_deg.push(cell(thigh_col, "thigh_deg", false)?);
        if let (Some(col), Some(knee)) = (knee_col, walk.knee_deg.as_mut()) {
            knee.push(cell(col, "knee_deg", true)?);
        }
    }
    if walk.is_empty() {
        return Err(WalkError::Empty { path: path.into() });
    }
    Ok(walk)
}

fn csv_error(path: &Path, e: csv::Error) -> WalkError {
    let line = e.position().map_or(0, |p| p.line());
    match e.into_kind() {
        csv::ErrorKind::Io(source) => WalkError::Io {
            path: path.into(),
            source,
        },
        csv::ErrorKind::Utf8 { err, .. } => WalkError::BadRow {
            path: path.into(),
            line,
            message: format!("not UTF-8 text: {err}"),
        },
        other => WalkError::BadRow {
            path: path.into(),
            line,
            message: format!("{other:?}"),
        },
    }
}

/// Writes a walk as CSV (`t_s,thigh_deg[,knee_deg]`), numbers in shortest
/// round-trip form.
pub fn write_csv(path: &Path, walk: &Walk) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    let knee = walk.knee_deg.as_deref();
    writeln!(
        out,
        "{}",
        if knee.is_some() {
            "t_s,thigh_deg,knee_deg"
        } else {
            "t_s,thigh_deg"
        }
    )?;
    for i in 0..walk.len() {
        write!(out, "{:?},{:?}", walk.t_s[i], walk.thigh_deg[i])?;
        if let Some(k) = knee {
            write!(out, ",{:?}", k[i])?;
        }
        writeln!(out)?;
    }
    out.flush()
}
