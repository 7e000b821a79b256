//! The CSV rules shared by every table RORAG reads (walks, events): one
//! header line naming the columns, then one row per line.
//!
//! - Cells are trimmed of surrounding spaces; quoting follows RFC 4180.
//! - Blank lines are skipped.
//! - Every row has exactly as many cells as the header ("ragged" rows are an
//!   error with `file:line`: a row that lost a cell would silently shift a
//!   column otherwise).
//! - Column names must be distinct; columns the reader does not know are
//!   ignored (the files carry other columns, e.g. a second leg).
//! - A file with no header, or a header but no data row, is an error: no
//!   command can do anything with it, so both front ends refuse it alike.

use std::path::{Path, PathBuf};

/// Why a CSV file (walk or events) could not be read. Displayed as one line
/// naming the file, and the line where that applies (`file:line: ...`).
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// No header, or a header but no data row.
    #[error("{}: no data rows (a header `{header}` and rows are needed)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// The header the format needs.
        header: &'static str,
    },
    /// A required column is missing from the header.
    #[error("{}:1: missing column `{column}` in the header", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: &'static str,
    },
    /// A column name appears twice in the header.
    #[error("{}:1: column `{column}` appears twice in the header", path.display())]
    DuplicateColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
    },
    /// A row has another number of cells than the header.
    #[error("{}:{line}: {cells} cells, the header has {expected}", path.display())]
    Ragged {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Cells in the row.
        cells: usize,
        /// Cells in the header.
        expected: usize,
    },
    /// A required cell is empty.
    #[error("{}:{line}: column `{column}` is empty", path.display())]
    EmptyCell {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Column name.
        column: &'static str,
    },
    /// A cell is not a number (or, for `event`, not a known event name).
    #[error("{}:{line}: column `{column}`: `{text}` is not {expected}", path.display())]
    BadCell {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Column name.
        column: &'static str,
        /// The cell's text.
        text: String,
        /// What was expected (`a number`, `heel_strike or toe_off` ...).
        expected: &'static str,
    },
    /// A row breaks an ordering rule of the format (events out of time order).
    #[error("{}:{line}: {message}", path.display())]
    Order {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// Malformed CSV (an unterminated quote, text that is not UTF-8).
    #[error("{}:{line}: {message}", path.display())]
    BadRow {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        message: String,
    },
}

/// A CSV file being read: its header, then its rows with line numbers.
pub(crate) struct Table<R: std::io::Read> {
    reader: csv::Reader<R>,
    path: PathBuf,
    header: Vec<String>,
    /// The header the format needs, for [`CsvError::Empty`].
    expected_header: &'static str,
    record: csv::ByteRecord,
}

/// One data row: its cells and line number.
pub(crate) struct Row<'a> {
    record: &'a csv::ByteRecord,
    path: &'a Path,
    /// 1-based line number of the row.
    pub line: u64,
}

impl<R: std::io::Read> Table<R> {
    /// Reads the header of `input` (`path` names it in errors).
    pub fn new(input: R, path: &Path, expected_header: &'static str) -> Result<Self, CsvError> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            // Cells are trimmed where they are read ([`Row::text`]): the
            // csv crate's own trimming rebuilds every record (slower).
            // Ragged rows are refused below with their line (the csv
            // crate's own error is less readable).
            .flexible(true)
            .from_reader(input);
        let header: Vec<String> = match reader.headers() {
            Ok(h) if !(h.is_empty() || (h.len() == 1 && h[0].trim().is_empty())) => {
                h.iter().map(|c| c.trim().to_owned()).collect()
            }
            Ok(_) => {
                return Err(CsvError::Empty {
                    path: path.into(),
                    header: expected_header,
                });
            }
            Err(e) => return Err(csv_error(path, e)),
        };
        // A set, not a scan of the names before each one: a header of many
        // distinct columns (hostile input) is checked in linear time.
        let mut seen = std::collections::HashSet::with_capacity(header.len());
        if let Some(name) = header.iter().find(|name| !seen.insert(name.as_str())) {
            return Err(CsvError::DuplicateColumn {
                path: path.into(),
                column: name.clone(),
            });
        }
        Ok(Self {
            reader,
            path: path.into(),
            header,
            expected_header,
            record: csv::ByteRecord::new(),
        })
    }

    /// Index of a column, if the header has it.
    pub fn find(&self, column: &str) -> Option<usize> {
        self.header.iter().position(|h| h == column)
    }

    /// Index of a column the format requires.
    pub fn require(&self, column: &'static str) -> Result<usize, CsvError> {
        self.find(column).ok_or_else(|| CsvError::MissingColumn {
            path: self.path.clone(),
            column,
        })
    }

    /// The next data row (blank lines skipped), or `None` at the end.
    pub fn next_row(&mut self) -> Result<Option<Row<'_>>, CsvError> {
        loop {
            match self.reader.read_byte_record(&mut self.record) {
                Ok(false) => return Ok(None),
                Ok(true) => {}
                Err(e) => return Err(csv_error(&self.path, e)),
            }
            let line = self.record.position().map_or(0, |p| p.line());
            if self.record.len() == 1 && self.record[0].trim_ascii().is_empty() {
                continue; // a line of spaces
            }
            if self.record.len() != self.header.len() {
                return Err(CsvError::Ragged {
                    path: self.path.clone(),
                    line,
                    cells: self.record.len(),
                    expected: self.header.len(),
                });
            }
            return Ok(Some(Row {
                record: &self.record,
                path: &self.path,
                line,
            }));
        }
    }

    /// The error for a file without data rows.
    pub fn empty(&self) -> CsvError {
        CsvError::Empty {
            path: self.path.clone(),
            header: self.expected_header,
        }
    }
}

impl Row<'_> {
    /// The trimmed text of cell `col` (a valid index: rows have as many
    /// cells as the header).
    pub fn text(&self, col: usize, column: &'static str) -> Result<&str, CsvError> {
        let bytes = self.record.get(col).unwrap_or_default().trim_ascii();
        std::str::from_utf8(bytes).map_err(|_| CsvError::BadCell {
            path: self.path.into(),
            line: self.line,
            column,
            text: String::from_utf8_lossy(bytes).into_owned(),
            expected: "UTF-8 text",
        })
    }

    /// Cell `col` as a number; an empty cell is an error.
    pub fn number(&self, col: usize, column: &'static str) -> Result<f64, CsvError> {
        self.number_or(col, column, None)
    }

    /// Cell `col` as a number; an empty cell gives `missing` if that is
    /// `Some`, else is an error. `NaN`/`inf` spelled out parse as such.
    pub fn number_or(
        &self,
        col: usize,
        column: &'static str,
        missing: Option<f64>,
    ) -> Result<f64, CsvError> {
        let text = self.text(col, column)?;
        if text.is_empty() {
            return missing.ok_or_else(|| CsvError::EmptyCell {
                path: self.path.into(),
                line: self.line,
                column,
            });
        }
        text.parse::<f64>().map_err(|_| CsvError::BadCell {
            path: self.path.into(),
            line: self.line,
            column,
            text: text.into(),
            expected: "a number",
        })
    }

    /// An error at this row.
    pub fn order_error(&self, message: String) -> CsvError {
        CsvError::Order {
            path: self.path.into(),
            line: self.line,
            message,
        }
    }

    /// An error for a cell whose text is not one of the allowed words.
    pub fn bad_word(&self, column: &'static str, text: &str, expected: &'static str) -> CsvError {
        CsvError::BadCell {
            path: self.path.into(),
            line: self.line,
            column,
            text: text.into(),
            expected,
        }
    }
}

/// Opens a file for [`Table::new`].
pub(crate) fn open(path: &Path) -> Result<std::fs::File, CsvError> {
    std::fs::File::open(path).map_err(|source| CsvError::Io {
        path: path.into(),
        source,
    })
}

fn csv_error(path: &Path, e: csv::Error) -> CsvError {
    let line = e.position().map_or(0, |p| p.line());
    match e.into_kind() {
        csv::ErrorKind::Io(source) => CsvError::Io {
            path: path.into(),
            source,
        },
        csv::ErrorKind::Utf8 { err, .. } => CsvError::BadRow {
            path: path.into(),
            line,
            message: format!("not UTF-8 text: {err}"),
        },
        other => CsvError::BadRow {
            path: path.into(),
            line,
            message: format!("{other:?}"),
        },
    }
}
