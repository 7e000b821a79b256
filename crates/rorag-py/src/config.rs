//! `Config`: a validated RORAG configuration file
//! ([`rorag_formats::ConfigFile`]: the core tables and the daemon tables,
//! typed). Parsing and writing are `rorag-formats`', the same code as
//! `rorag calibrate`, `rorag replay` and the daemon; this module only maps
//! names and errors to Python.
//!
//! Over ~400 lines because pyo3 needs one getter and one setter written out
//! per gait field (the paper's parameters as Python attributes); they are
//! one-line delegations to `set_gait_field`.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};
use rorag_core::{Config as CoreConfig, SyncMode};
use rorag_formats::ConfigFile;
use serde_json::Value;

use crate::convert::{float_value, to_py, to_value};
use crate::errors::{from_core, from_file, parse_error, unknown_field};

/// Gait-parameter names accepted without the `gait.` prefix, and the paper's
/// symbols for them (MODEL.md §1).
const GAIT_ALIASES: [(&str, &str); 8] = [
    ("At", "thigh_amplitude_deg"),
    ("ht", "thigh_offset_deg"),
    ("Ak1", "knee_stance_flexion_deg"),
    ("Ak2", "knee_stance_extension_deg"),
    ("Ak3", "knee_swing_flexion_deg"),
    ("Ak4", "knee_swing_extension_deg"),
    ("T", "cycle_time_s"),
    ("T2", "stance_time_s"),
];

/// Gait fields (the names settable without a prefix).
const GAIT_FIELDS: [&str; 9] = [
    "thigh_amplitude_deg",
    "thigh_offset_deg",
    "knee_stance_flexion_deg",
    "knee_stance_extension_deg",
    "knee_swing_flexion_deg",
    "knee_swing_extension_deg",
    "cycle_time_s",
    "stance_time_s",
    "knee_offset_deg",
];

/// The opening comment of the files Python writes.
fn python_header() -> String {
    format!(
        "RORAG configuration written by the Python package `rorag` {} (rorag.save_config).\n\
         Every core table below is complete; `rorag replay --config` and `rorag run --config` accept it unchanged.",
        env!("CARGO_PKG_VERSION")
    )
}

/// A complete, validated RORAG configuration (MODEL.md §1-6), with the
/// daemon's tables `[ipc] [loop] [recorder] [realtime]` (their defaults when
/// the file has none), so `to_toml()` writes a file the daemon reads the same.
#[pyclass(module = "rorag._rorag", name = "Config")]
#[derive(Clone)]
pub struct Config {
    /// The whole file (always valid).
    pub file: ConfigFile,
}

impl Config {
    /// A config of a core configuration, daemon tables at their defaults.
    pub fn from_core(core: &CoreConfig) -> Self {
        Self {
            file: ConfigFile::from_core(core),
        }
    }

    /// The core part.
    pub fn core(&self) -> CoreConfig {
        self.file.core()
    }

    /// Validated construction.
    fn checked(py: Python<'_>, file: ConfigFile) -> PyResult<Self> {
        file.core().validate().map_err(|e| from_core(py, &e))?;
        file.validate(Path::new("<config>"))
            .map_err(|e| from_file(py, &e, false))?;
        Ok(Self { file })
    }

    /// A dict of tables (unknown tables and keys refused), validated.
    fn from_value(py: Python<'_>, value: Value) -> PyResult<Self> {
        if !value.is_object() {
            return Err(parse_error(
                py,
                "a configuration must be a dict of tables".into(),
            ));
        }
        let file: ConfigFile = serde_json::from_value(value)
            .map_err(|e| parse_error(py, format!("invalid configuration: {e}")))?;
        Self::checked(py, file)
    }

    /// The whole configuration as a JSON object.
    fn value(&self, py: Python<'_>) -> PyResult<Value> {
        serde_json::to_value(&self.file).map_err(|e| parse_error(py, e.to_string()))
    }

    /// The commented TOML text `save_config` writes.
    pub fn commented_toml(&self) -> String {
        self.file.to_commented_toml(&python_header())
    }

    /// Resolves a name (`"cycle_time_s"`, `"T2"`, `"sync.kp_per_deg"`) to a
    /// dotted path.
    fn resolve(name: &str) -> String {
        if let Some((_, field)) = GAIT_ALIASES.iter().find(|(sym, _)| *sym == name) {
            return format!("gait.{field}");
        }
        if GAIT_FIELDS.contains(&name) {
            return format!("gait.{name}");
        }
        if name == "mode" {
            return "sync.mode".into();
        }
        name.to_owned()
    }

    /// Reads one value by name.
    fn get_path(&self, py: Python<'_>, name: &str) -> PyResult<Value> {
        let path = Self::resolve(name);
        if path == "gait.knee_swing_extension_deg" {
            // Ak4 is derived: report the value in force, given or not.
            return Ok(serde_json::json!(self.file.gait.knee_swing_extension()));
        }
        let mut v = &self.value(py)?;
        for part in path.split('.') {
            v = v.get(part).ok_or_else(|| unknown_field(py, &path))?;
        }
        Ok(v.clone())
    }

    /// Returns a validated copy with the given `(name, value)` changes applied
    /// together (so `T` and `T2` can move at once).
    fn with_changes(&self, py: Python<'_>, changes: &[(String, Value)]) -> PyResult<Self> {
        let mut root = self.value(py)?;
        for (name, new) in changes {
            let path = Self::resolve(name);
            let parts: Vec<&str> = path.split('.').collect();
            let (last, parents) = parts.split_last().ok_or_else(|| unknown_field(py, &path))?;
            let mut table = &mut root;
            for part in parents {
                table = table
                    .get_mut(*part)
                    .ok_or_else(|| unknown_field(py, &path))?;
            }
            let Value::Object(map) = table else {
                return Err(unknown_field(py, &path));
            };
            let is_ak4 = path == "gait.knee_swing_extension_deg";
            if !map.contains_key(*last) && !is_ak4 {
                return Err(unknown_field(py, &path));
            }
            map.insert((*last).to_owned(), new.clone());
            // A knee amplitude set by name moves the derived Ak4 with it: a
            // stale Ak4 from the file must not veto the change.
            let knee = [
                "gait.knee_stance_flexion_deg",
                "gait.knee_stance_extension_deg",
                "gait.knee_swing_flexion_deg",
            ];
            if knee.contains(&path.as_str())
                && !changes
                    .iter()
                    .any(|(n, _)| Self::resolve(n).ends_with("swing_extension_deg"))
            {
                map.remove("knee_swing_extension_deg");
            }
        }
        Self::from_value(py, root)
    }

    /// Sets one gait field by name, validated.
    fn set_gait_field(&mut self, py: Python<'_>, field: &str, value: f64) -> PyResult<()> {
        let path = format!("gait.{field}");
        let changed = self.with_changes(py, &[(path.clone(), float_value(py, value, &path)?)])?;
        *self = changed;
        Ok(())
    }
}

#[pymethods]
impl Config {
    /// A configuration from a dict of tables (as `to_dict()` returns), or the
    /// documented defaults when `data` is None.
    #[new]
    #[pyo3(signature = (data = None))]
    fn py_new(py: Python<'_>, data: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        match data {
            None => Self::checked(py, ConfigFile::from_core(&CoreConfig::default())),
            Some(d) => Self::from_value(py, to_value(d.as_any(), "")?),
        }
    }

    /// Same as `Config(data)`.
    #[classmethod]
    fn from_dict(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        data: &Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        Self::from_value(py, to_value(data.as_any(), "")?)
    }

    /// Parses a TOML document (the format of `rorag calibrate` and the
    /// daemon); unknown tables and keys are refused with their line.
    #[classmethod]
    fn from_toml(_cls: &Bound<'_, PyType>, py: Python<'_>, text: &str) -> PyResult<Self> {
        let file =
            ConfigFile::parse(text, Path::new("<string>")).map_err(|e| from_file(py, &e, false))?;
        warn_retired(py, &file.retired_warnings(Path::new("<string>")))?;
        Ok(Self { file })
    }

    /// Every table as nested dicts (core tables, then the daemon's).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.value(py)?)
    }

    /// The configuration as the commented TOML document `rorag calibrate`
    /// writes (daemon tables that differ from their defaults follow), which
    /// `load_config`, `rorag replay` and the daemon read back unchanged.
    fn to_toml(&self) -> String {
        self.commented_toml()
    }

    /// The daemon tables (`ipc`, `loop`, `recorder`, `realtime`), as a dict.
    #[getter]
    fn extra<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v =
            serde_json::to_value(self.file.daemon()).map_err(|e| parse_error(py, e.to_string()))?;
        to_py(py, &v)
    }

    /// The gait parameters (MODEL.md §1) as a dict, `knee_swing_extension_deg`
    /// (`Ak4`) always filled with the derived value.
    fn gait_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut g = self.file.gait;
        g.knee_swing_extension_deg = Some(g.knee_swing_extension());
        to_py(
            py,
            &serde_json::to_value(g).map_err(|e| parse_error(py, e.to_string()))?,
        )
    }

    /// Value of a field by name: a gait field (`"cycle_time_s"`), a paper
    /// symbol (`"T"`, `"T2"`, `"At"`, `"ht"`, `"Ak1"`..`"Ak4"`), `"mode"`, or
    /// a dotted path (`"sync.kp_per_deg"`).
    fn get<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.get_path(py, name)?)
    }

    /// `config[name]`: see `get`.
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, name)
    }

    /// `config[name] = value`: validated; on error nothing changes.
    fn __setitem__(
        &mut self,
        py: Python<'_>,
        name: &str,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let changed = self.with_changes(
            py,
            &[(name.to_owned(), to_value(value, &Self::resolve(name))?)],
        )?;
        *self = changed;
        Ok(())
    }

    /// A validated copy with several fields changed at once (names as for
    /// `get`, e.g. `cfg.replace(T=1.2, T2=0.7)`); `self` is unchanged.
    #[pyo3(signature = (**changes))]
    fn replace(&self, py: Python<'_>, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut list = Vec::new();
        if let Some(d) = changes {
            for (k, v) in d.iter() {
                let name: String = k.extract()?;
                let value = to_value(&v, &Self::resolve(&name))?;
                list.push((name, value));
            }
        }
        self.with_changes(py, &list)
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// Synchronization mode: `"phase-lock"` (the default: continuous phase
    /// lock to the wearer's thigh), `"paper"` (the paper's frequency control,
    /// eqs. 8-10), `"previous-cycle"` (the last measured gait's `T, T2`) or
    /// `"open-loop"` (nominal `T, T2`).
    #[getter]
    fn mode(&self) -> &'static str {
        self.file.sync.mode.name()
    }

    #[setter]
    fn set_mode(&mut self, mode: &str) -> PyResult<()> {
        self.file.sync.mode = parse_mode(mode)?;
        Ok(())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        match other.cast::<Config>() {
            Ok(o) => {
                let o = o.borrow();
                o.file == self.file
            }
            Err(_) => false,
        }
    }

    fn __repr__(&self) -> String {
        let g = &self.file.gait;
        format!(
            "Config(mode={:?}, T={}, T2={}, At={}, ht={}, Ak1={}, Ak2={}, Ak3={})",
            self.file.sync.mode.name(),
            g.cycle_time_s,
            g.stance_time_s,
            g.thigh_amplitude_deg,
            g.thigh_offset_deg,
            g.knee_stance_flexion_deg,
            g.knee_stance_extension_deg,
            g.knee_swing_flexion_deg,
        )
    }

    /// `At`: thigh peak-to-peak swing, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn thigh_amplitude_deg(&self) -> f64 {
        self.file.gait.thigh_amplitude_deg
    }

    #[setter]
    fn set_thigh_amplitude_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "thigh_amplitude_deg", value)
    }

    /// `ht`: thigh extension offset (the minimum thigh angle is `-ht`), degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn thigh_offset_deg(&self) -> f64 {
        self.file.gait.thigh_offset_deg
    }

    #[setter]
    fn set_thigh_offset_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "thigh_offset_deg", value)
    }

    /// `Ak1`: knee flexion during stance, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_stance_flexion_deg(&self) -> f64 {
        self.file.gait.knee_stance_flexion_deg
    }

    #[setter]
    fn set_knee_stance_flexion_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_stance_flexion_deg", value)
    }

    /// `Ak2`: knee extension during late stance, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_stance_extension_deg(&self) -> f64 {
        self.file.gait.knee_stance_extension_deg
    }

    #[setter]
    fn set_knee_stance_extension_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_stance_extension_deg", value)
    }

    /// `Ak3`: knee flexion during swing, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_swing_flexion_deg(&self) -> f64 {
        self.file.gait.knee_swing_flexion_deg
    }

    #[setter]
    fn set_knee_swing_flexion_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_swing_flexion_deg", value)
    }

    /// `T`: gait cycle time, seconds. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn cycle_time_s(&self) -> f64 {
        self.file.gait.cycle_time_s
    }

    #[setter]
    fn set_cycle_time_s(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "cycle_time_s", value)
    }

    /// `T2`: stance-half time (peak flexion -> peak extension), seconds. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn stance_time_s(&self) -> f64 {
        self.file.gait.stance_time_s
    }

    #[setter]
    fn set_stance_time_s(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "stance_time_s", value)
    }

    /// Knee angle that the reference's zero corresponds to, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_offset_deg(&self) -> f64 {
        self.file.gait.knee_offset_deg
    }

    #[setter]
    fn set_knee_offset_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_offset_deg", value)
    }

    /// `Ak4 = Ak3 + Ak1 - Ak2`: knee extension during swing, degrees (derived, read-only).
    #[getter]
    fn knee_swing_extension_deg(&self) -> f64 {
        self.file.gait.knee_swing_extension()
    }

    /// Pickle support: rebuilt from `to_dict()` (so it validates again).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyAny>,))> {
        let py = slf.py();
        let data = slf.borrow().to_dict(py)?;
        Ok((slf.get_type().into_any(), (data,)))
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }
}

/// Parses a mode name (`ValueError` listing the valid ones otherwise).
pub fn parse_mode(name: &str) -> PyResult<SyncMode> {
    let normalized = name.replace('_', "-");
    SyncMode::from_name(&normalized).ok_or_else(|| {
        let valid: Vec<&str> = SyncMode::ALL.iter().map(|m| m.name()).collect();
        pyo3::exceptions::PyValueError::new_err(format!(
            "unknown mode '{name}'; valid modes: {}",
            valid.join(", ")
        ))
    })
}

/// `rorag.load_config(path)`: reads a config file with the one parser of
/// `rorag-formats`. `OSError` if it cannot be read, `ConfigError` (naming
/// `file:line` or the field) if it is refused.
#[pyfunction]
pub fn load_config(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Config> {
    let file = ConfigFile::load(&path).map_err(|e| from_file(py, &e, true))?;
    warn_retired(py, &file.retired_warnings(&path))?;
    Ok(Config { file })
}

/// `rorag.save_config(config, path)`: writes the commented file of
/// `Config.to_toml()`.
#[pyfunction]
pub fn save_config(config: PyRef<'_, Config>, path: std::path::PathBuf) -> PyResult<()> {
    std::fs::write(&path, config.commented_toml()).map_err(PyErr::from)
}

/// A `DeprecationWarning` per retired key a config carried
/// (`rorag_formats::deprecated`): the file loads, its owner learns to
/// delete the line.
fn warn_retired(py: Python<'_>, warnings: &[String]) -> PyResult<()> {
    for w in warnings {
        let msg = std::ffi::CString::new(w.as_str()).unwrap_or_default();
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyDeprecationWarning>(),
            &msg,
            1,
        )?;
    }
    Ok(())
}
