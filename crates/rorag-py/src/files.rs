//! Walk and events CSV files for Python: read by `rorag-formats`, the same
//! reader as `rorag calibrate`/`replay`/`evaluate` (one rule set; see
//! [`rorag_formats::walk`] and [`rorag_formats::events`]).

use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rorag_formats::events::{EventKind, load_events};
use rorag_formats::walk::load_csv;

use crate::errors::from_csv;

/// `rorag.read_walk(path)`: `{"t_s", "thigh_deg"[, "knee_deg"][,
/// "axial_load_n"]}` float64 arrays (`knee_deg` and `axial_load_n` only when
/// the file has that column; empty cells are NaN). The file is read with the
/// GIL released.
#[pyfunction]
pub fn read_walk<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let walk = py
        .detach(|| load_csv(&path))
        .map_err(|e| from_csv(py, &e))?;
    let d = PyDict::new(py);
    d.set_item("t_s", walk.t_s.into_pyarray(py))?;
    d.set_item("thigh_deg", walk.thigh_deg.into_pyarray(py))?;
    if let Some(knee) = walk.knee_deg {
        d.set_item("knee_deg", knee.into_pyarray(py))?;
    }
    if let Some(load) = walk.axial_load_n {
        d.set_item("axial_load_n", load.into_pyarray(py))?;
    }
    Ok(d)
}

/// `rorag.read_events(path)`: `{"heel_strike": t_s, "toe_off": t_s}`,
/// float64 arrays of event times, seconds, increasing.
#[pyfunction]
pub fn read_events<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let events = py
        .detach(|| load_events(&path))
        .map_err(|e| from_csv(py, &e))?;
    let d = PyDict::new(py);
    for kind in EventKind::ALL {
        d.set_item(kind.name(), events.times(kind).into_pyarray(py))?;
    }
    Ok(d)
}
