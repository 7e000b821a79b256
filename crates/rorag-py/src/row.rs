//! One output row of `Generator.step` (and of `process` on one sample's
//! numbers, and of `sensor_timeout`): a read-only mapping of the row's
//! columns, in `rorag_formats::replay::REPLAY_COLUMN_NAMES` order.
//!
//! Why not a dict: a dict of 12 Python scalars costs about 3,800
//! instructions a row to build (a float or bool object and a hash-table
//! insert per column), more than the core's own step at 200 Hz. This holds
//! the row's numbers as they came out of the core and makes a Python
//! object of a column only when it is read; `rorag/__init__.py` registers
//! it as a `collections.abc.Mapping`, so `row["knee_ref_deg"]`, `dict(row)`,
//! `row.items()`, `==` against a dict and `pd.DataFrame(rows)` work as on a
//! dict.

use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use rorag_core::Output;
use rorag_formats::replay::REPLAY_COLUMN_NAMES;

/// One row: the sample's time and thigh, and what the core made of it.
#[pyclass(frozen, module = "rorag._rorag", name = "Row")]
pub struct Row {
    t_s: f64,
    thigh_deg: f64,
    thigh_ref_deg: f64,
    knee_ref_deg: f64,
    damper_current_a: f64,
    omega_rad_s: f64,
    thigh_filtered_deg: f64,
    phase_a: bool,
    phase_b: bool,
    status: u32,
    gait_state: u8,
    gait_phase: f64,
}

impl Row {
    /// The row of output `o` for the sample at `t_s` with thigh `thigh_deg`.
    pub fn new(t_s: f64, thigh_deg: f64, o: &Output) -> Self {
        Self {
            t_s,
            thigh_deg,
            thigh_ref_deg: o.thigh_ref_deg,
            knee_ref_deg: o.knee_ref_deg,
            damper_current_a: o.damper_current_a,
            omega_rad_s: o.omega_rad_s,
            thigh_filtered_deg: o.thigh_filtered_deg,
            phase_a: o.phase_a,
            phase_b: o.phase_b,
            status: o.status.0,
            gait_state: o.gait_state.code(),
            gait_phase: o.gait_phase,
        }
    }

    /// Column `k` (an index into [`REPLAY_COLUMN_NAMES`]) as a Python object.
    fn column<'py>(&self, py: Python<'py>, k: usize) -> Bound<'py, PyAny> {
        let f = |v: f64| v.into_pyobject(py).map(|o| o.into_any());
        match k {
            0 => f(self.t_s),
            1 => f(self.thigh_deg),
            2 => f(self.thigh_ref_deg),
            3 => f(self.knee_ref_deg),
            4 => f(self.damper_current_a),
            5 => f(self.omega_rad_s),
            6 => f(self.thigh_filtered_deg),
            7 => Ok(pyo3::types::PyBool::new(py, self.phase_a)
                .to_owned()
                .into_any()),
            8 => Ok(pyo3::types::PyBool::new(py, self.phase_b)
                .to_owned()
                .into_any()),
            9 => self.status.into_pyobject(py).map(|o| o.into_any()),
            10 => self.gait_state.into_pyobject(py).map(|o| o.into_any()),
            _ => f(self.gait_phase),
        }
        .unwrap_or_else(|never| match never {})
    }

    /// The column `key` names, if it is a str naming one.
    fn key_index(key: &Bound<'_, PyAny>) -> Option<usize> {
        let name = key.cast::<PyString>().ok()?.to_cow().ok()?;
        REPLAY_COLUMN_NAMES.iter().position(|&n| n == name)
    }

    fn to_py_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, name) in REPLAY_COLUMN_NAMES.iter().enumerate() {
            d.set_item(PyString::intern(py, name), self.column(py, k))?;
        }
        Ok(d)
    }
}

#[pymethods]
impl Row {
    fn __getitem__<'py>(
        &self,
        py: Python<'py>,
        key: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        match Self::key_index(key) {
            Some(k) => Ok(self.column(py, k)),
            None => Err(PyKeyError::new_err(key.clone().unbind())),
        }
    }

    fn __contains__(&self, key: &Bound<'_, PyAny>) -> bool {
        Self::key_index(key).is_some()
    }

    fn __len__(&self) -> usize {
        REPLAY_COLUMN_NAMES.len()
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.keys(py)?.into_any().try_iter().map(|i| i.into_any())
    }

    /// The column names, in file order.
    fn keys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            REPLAY_COLUMN_NAMES.iter().map(|n| PyString::intern(py, n)),
        )
    }

    /// The values, in column order.
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            (0..REPLAY_COLUMN_NAMES.len()).map(|k| self.column(py, k)),
        )
    }

    /// `(name, value)` pairs, in column order.
    fn items<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let pairs = REPLAY_COLUMN_NAMES
            .iter()
            .enumerate()
            .map(|(k, n)| {
                PyTuple::new(py, [PyString::intern(py, n).into_any(), self.column(py, k)])
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, pairs)
    }

    /// The value of column `key`, or `default` when there is no such column.
    #[pyo3(signature = (key, default = None))]
    fn get<'py>(
        &self,
        py: Python<'py>,
        key: &Bound<'py, PyAny>,
        default: Option<Bound<'py, PyAny>>,
    ) -> Bound<'py, PyAny> {
        match Self::key_index(key) {
            Some(k) => self.column(py, k),
            None => default.unwrap_or_else(|| py.None().into_bound(py)),
        }
    }

    /// The row as a plain dict (for `json.dumps`, or to add keys).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.to_py_dict(py)
    }

    /// Equal to another row or mapping with the same keys and values (as
    /// dicts compare).
    fn __eq__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let mine = self.to_py_dict(py)?;
        if let Ok(row) = other.cast::<Row>() {
            return mine.eq(row.get().to_py_dict(py)?);
        }
        match other.cast::<PyDict>() {
            Ok(d) => mine.eq(d),
            Err(_) => {
                let abc = py.import("collections.abc")?.getattr("Mapping")?;
                if other.is_instance(&abc)? {
                    mine.eq(PyDict::from_sequence(&other.call_method0("items")?)?)
                } else {
                    Ok(false)
                }
            }
        }
    }

    /// Pickles as the dict it reads as.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let dict_type = py.get_type::<PyDict>();
        PyTuple::new(
            py,
            [
                dict_type.into_any(),
                PyTuple::new(py, [self.to_py_dict(py)?])?.into_any(),
            ],
        )
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("Row({})", self.to_py_dict(py)?.repr()?))
    }
}
