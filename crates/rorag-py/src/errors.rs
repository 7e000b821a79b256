//! Python exception types: one per error kind, carrying the Rust message.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rorag_core::{ConfigError as CoreConfigError, Reason};
use rorag_formats::{ConfigFileError, CsvError};

create_exception!(
    rorag._rorag,
    ConfigError,
    PyValueError,
    "A configuration was refused. `field` names the offending field as a dotted \
     TOML path (`gait.stance_time_s`), or is None for a file that does not parse; \
     `value` is the refused number (None when unknown); `reason` a short keyword."
);
create_exception!(
    rorag._rorag,
    InputError,
    PyValueError,
    "Input arrays were refused: wrong shape, different lengths, or (with \
     on_invalid=\"raise\") a sample the core would reject. `index` is the first \
     offending row (None for shape errors)."
);
create_exception!(
    rorag._rorag,
    CalibrationError,
    PyValueError,
    "A walk could not be calibrated (too few strides, no usable signal)."
);

/// Short keyword of a core [`Reason`].
fn reason_name(reason: &Reason) -> &'static str {
    match reason {
        Reason::NonFinite => "non-finite",
        Reason::NotPositive => "not-positive",
        Reason::Negative => "negative",
        Reason::OutOfRange { .. } => "out-of-range",
        Reason::StanceNotInsideCycle => "stance-not-inside-cycle",
        Reason::Ak4Mismatch { .. } => "ak4-mismatch",
        Reason::CurrentOrder => "current-order",
        Reason::BadTable => "bad-table",
        Reason::Zero => "zero",
    }
}

/// Builds a `ConfigError` with its attributes set.
fn config_error(
    py: Python<'_>,
    message: String,
    field: Option<&str>,
    value: Option<f64>,
    reason: &str,
) -> PyErr {
    let err = ConfigError::new_err(message);
    let value_obj = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail in practice;
    // if it ever did, the message still says everything.
    let _ = value_obj.setattr("field", field);
    let _ = value_obj.setattr("value", value);
    let _ = value_obj.setattr("reason", reason);
    err
}

/// The core's validation error as a Python `ConfigError`.
pub fn from_core(py: Python<'_>, e: &CoreConfigError) -> PyErr {
    config_error(
        py,
        e.to_string(),
        Some(e.field),
        Some(e.value),
        reason_name(&e.reason),
    )
}

/// A file or dict that does not deserialize (syntax, unknown field, wrong type).
pub fn parse_error(py: Python<'_>, message: String) -> PyErr {
    config_error(py, message, None, None, "parse")
}

/// A NaN/inf given for a configuration field.
pub fn non_finite(py: Python<'_>, path: &str, value: f64) -> PyErr {
    let msg = format!("invalid `{path}` = {value}: must be a finite number");
    config_error(py, msg, Some(path), Some(value), "non-finite")
}

/// A config access by a name that does not exist.
pub fn unknown_field(py: Python<'_>, path: &str) -> PyErr {
    config_error(
        py,
        format!("unknown configuration field `{path}`"),
        Some(path),
        None,
        "unknown-field",
    )
}

/// An `InputError` with its `index` attribute.
pub fn input_error(py: Python<'_>, message: String, index: Option<usize>) -> PyErr {
    let err = InputError::new_err(message);
    let _ = err.value(py).setattr("index", index);
    err
}

/// A config file refused by `rorag-formats` as a Python exception:
/// `OSError` when it cannot be read, else `ConfigError` (`field` set for a
/// value that broke a rule, None with reason `"parse"` for syntax, unknown
/// tables or keys and wrong types). `with_path`: the message names the file
/// (a file was read), else it starts after the name (text was parsed).
pub fn from_file(py: Python<'_>, e: &ConfigFileError, with_path: bool) -> PyErr {
    let message = if with_path {
        e.to_string()
    } else {
        let path = e.path().display().to_string();
        let text = e.to_string();
        text.strip_prefix(&path)
            .map(|t| t.trim_start_matches(':').trim_start().to_owned())
            .unwrap_or(text)
    };
    match e {
        ConfigFileError::Io { source, .. } => {
            PyErr::from(std::io::Error::new(source.kind(), message))
        }
        ConfigFileError::Syntax { .. } | ConfigFileError::Refused { .. } => {
            config_error(py, message, None, None, "parse")
        }
        ConfigFileError::Invalid { source, .. } => config_error(
            py,
            message,
            Some(source.field),
            Some(source.value),
            reason_name(&source.reason),
        ),
        ConfigFileError::Daemon { source, .. } => {
            config_error(py, message, Some(source.field), None, "invalid")
        }
        ConfigFileError::Imu { source, .. } => {
            config_error(py, message, Some(source.field()), None, "invalid")
        }
    }
}

/// A walk or events file refused by `rorag-formats`: `OSError` when it
/// cannot be read, else `InputError` naming `file:line` (`index` None).
pub fn from_csv(py: Python<'_>, e: &CsvError) -> PyErr {
    match e {
        CsvError::Io { source, .. } => {
            PyErr::from(std::io::Error::new(source.kind(), e.to_string()))
        }
        _ => input_error(py, e.to_string(), None),
    }
}
