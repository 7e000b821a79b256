//! `Config`: a validated [`rorag_core::Config`] plus the daemon-only tables
//! of the same TOML file, kept verbatim.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};
use rorag_core::{Config as CoreConfig, SyncMode};
use serde_json::{Map, Value};

use crate::convert::{float_value, to_py, to_value};
use crate::errors::{from_core, parse_error, unknown_field};

/// The order `to_toml` writes the core tables in (that of the file `rorag
/// calibrate` writes); core tables not listed follow in name order.
const TABLE_ORDER: [&str; 5] = ["gait", "cpg", "sync", "filter", "damper"];

/// Top-level tables that belong to the core: the fields of
/// [`rorag_core::Config`] as serde writes them (read off the type, so a table
/// the core adds is never mistaken for a daemon table). Everything else in a
/// file (`[ipc]`, `[loop]`, `[recorder]`, `[realtime]`, ...) is the daemon's.
fn core_tables() -> &'static [String] {
    static TABLES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let mut names: Vec<String> = match serde_json::to_value(CoreConfig::default()) {
            Ok(Value::Object(map)) => map.keys().cloned().collect(),
            _ => TABLE_ORDER.iter().map(|s| (*s).to_owned()).collect(),
        };
        let rank = |n: &String| {
            TABLE_ORDER
                .iter()
                .position(|t| t == n)
                .unwrap_or(TABLE_ORDER.len())
        };
        names.sort_by(|a, b| rank(a).cmp(&rank(b)).then_with(|| a.cmp(b)));
        names
    })
}

/// Whether `name` is a core table.
fn is_core_table(name: &str) -> bool {
    core_tables().iter().any(|t| t == name)
}

/// Gait-parameter names accepted without the `gait.` prefix, and the paper's
/// symbols for them (SPEC section 1).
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

/// A complete, validated RORAG configuration (SPEC sections 1-6).
///
/// Holds the core tables `[gait] [cpg] [sync] [filter] [damper]` and keeps any
/// other top-level table of the file (the daemon's `[ipc] [loop] [recorder]
/// [realtime]`) unchanged in `extra`, so `to_toml()` writes a file the daemon
/// still accepts.
#[pyclass(module = "rorag._rorag", name = "Config")]
#[derive(Clone)]
pub struct Config {
    /// The core configuration (always valid).
    pub core: CoreConfig,
    /// Top-level entries that are not core tables, verbatim.
    pub extra: toml::Table,
}

impl Config {
    /// Validated construction from the parts.
    fn checked(py: Python<'_>, core: CoreConfig, extra: toml::Table) -> PyResult<Self> {
        core.validate().map_err(|e| from_core(py, &e))?;
        Ok(Self { core, extra })
    }

    /// Splits a JSON object into core and extra parts and validates.
    fn from_value(py: Python<'_>, value: Value) -> PyResult<Self> {
        let Value::Object(map) = value else {
            return Err(parse_error(
                py,
                "a configuration must be a dict of tables".into(),
            ));
        };
        let (mut core, mut extra) = (Map::new(), Map::new());
        for (k, v) in map {
            if is_core_table(&k) {
                core.insert(k, v)
            } else {
                extra.insert(k, v)
            };
        }
        let core: CoreConfig = serde_json::from_value(Value::Object(core))
            .map_err(|e| parse_error(py, format!("invalid configuration: {e}")))?;
        let extra: toml::Table = serde_json::from_value(Value::Object(extra))
            .map_err(|e| parse_error(py, format!("invalid non-core table: {e}")))?;
        Self::checked(py, core, extra)
    }

    /// The whole configuration as a JSON object (core tables, then extras).
    fn value(&self, py: Python<'_>) -> PyResult<Value> {
        let mut v = serde_json::to_value(&self.core).map_err(|e| parse_error(py, e.to_string()))?;
        if let Value::Object(map) = &mut v {
            for (k, item) in &self.extra {
                let item =
                    serde_json::to_value(item).map_err(|e| parse_error(py, e.to_string()))?;
                map.insert(k.clone(), item);
            }
        }
        Ok(v)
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
            return Ok(serde_json::json!(self.core.gait.knee_swing_extension()));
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

    /// Parses a TOML document.
    pub fn parse_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| parse_error(py, format!("invalid TOML: {e}")))?;
        let (mut core, mut extra) = (toml::Table::new(), toml::Table::new());
        for (k, v) in table {
            if is_core_table(&k) {
                core.insert(k, v)
            } else {
                extra.insert(k, v)
            };
        }
        let core: CoreConfig = toml::Value::Table(core)
            .try_into()
            .map_err(|e| parse_error(py, format!("invalid configuration: {e}")))?;
        Self::checked(py, core, extra)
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
            None => Self::checked(py, CoreConfig::default(), toml::Table::new()),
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

    /// Parses a TOML document (the format of `rorag calibrate` and the daemon).
    #[classmethod]
    fn from_toml(_cls: &Bound<'_, PyType>, py: Python<'_>, text: &str) -> PyResult<Self> {
        Self::parse_toml(py, text)
    }

    /// Every table as nested dicts (core tables and the daemon's extras).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.value(py)?)
    }

    /// The configuration as a TOML document that `load_config`, `rorag replay`
    /// and the daemon read back unchanged.
    fn to_toml(&self, py: Python<'_>) -> PyResult<String> {
        // One table at a time, in the order of the file `rorag calibrate`
        // writes (a toml::Table would sort them alphabetically).
        let core = toml::Table::try_from(&self.core).map_err(|e| parse_error(py, e.to_string()))?;
        let ordered = core_tables()
            .iter()
            .filter_map(|name| core.get(name).map(|v| (name.as_str(), v)));
        let mut text = String::new();
        for (name, value) in ordered.chain(self.extra.iter().map(|(k, v)| (k.as_str(), v))) {
            let mut one = toml::Table::new();
            one.insert(name.to_owned(), value.clone());
            let part = toml::to_string(&one).map_err(|e| parse_error(py, e.to_string()))?;
            if !text.is_empty() {
                text.push('\n');
            }
            text.push_str(&part);
        }
        Ok(text)
    }

    /// The non-core top-level tables (daemon settings), as a dict.
    #[getter]
    fn extra<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.extra).map_err(|e| parse_error(py, e.to_string()))?;
        to_py(py, &v)
    }

    /// The gait parameters (SPEC section 1) as a dict, `knee_swing_extension_deg`
    /// (`Ak4`) always filled with the derived value.
    fn gait_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut g = self.core.gait;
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

    /// Synchronization mode (`"paper"`, `"previous-cycle"`, `"open-loop"`).
    #[getter]
    fn mode(&self) -> &'static str {
        self.core.sync.mode.name()
    }

    #[setter]
    fn set_mode(&mut self, mode: &str) -> PyResult<()> {
        self.core.sync.mode = parse_mode(mode)?;
        Ok(())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        match other.cast::<Config>() {
            Ok(o) => {
                let o = o.borrow();
                o.core == self.core && o.extra == self.extra
            }
            Err(_) => false,
        }
    }

    fn __repr__(&self) -> String {
        let g = &self.core.gait;
        format!(
            "Config(mode={:?}, T={}, T2={}, At={}, ht={}, Ak1={}, Ak2={}, Ak3={})",
            self.core.sync.mode.name(),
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
        self.core.gait.thigh_amplitude_deg
    }

    #[setter]
    fn set_thigh_amplitude_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "thigh_amplitude_deg", value)
    }

    /// `ht`: thigh extension offset (the minimum thigh angle is `-ht`), degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn thigh_offset_deg(&self) -> f64 {
        self.core.gait.thigh_offset_deg
    }

    #[setter]
    fn set_thigh_offset_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "thigh_offset_deg", value)
    }

    /// `Ak1`: knee flexion during stance, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_stance_flexion_deg(&self) -> f64 {
        self.core.gait.knee_stance_flexion_deg
    }

    #[setter]
    fn set_knee_stance_flexion_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_stance_flexion_deg", value)
    }

    /// `Ak2`: knee extension during late stance, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_stance_extension_deg(&self) -> f64 {
        self.core.gait.knee_stance_extension_deg
    }

    #[setter]
    fn set_knee_stance_extension_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_stance_extension_deg", value)
    }

    /// `Ak3`: knee flexion during swing, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_swing_flexion_deg(&self) -> f64 {
        self.core.gait.knee_swing_flexion_deg
    }

    #[setter]
    fn set_knee_swing_flexion_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_swing_flexion_deg", value)
    }

    /// `T`: gait cycle time, seconds. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn cycle_time_s(&self) -> f64 {
        self.core.gait.cycle_time_s
    }

    #[setter]
    fn set_cycle_time_s(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "cycle_time_s", value)
    }

    /// `T2`: stance-half time (peak flexion -> peak extension), seconds. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn stance_time_s(&self) -> f64 {
        self.core.gait.stance_time_s
    }

    #[setter]
    fn set_stance_time_s(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "stance_time_s", value)
    }

    /// Knee angle that the reference's zero corresponds to, degrees. Setting validates the whole configuration; on error nothing changes.
    #[getter]
    fn knee_offset_deg(&self) -> f64 {
        self.core.gait.knee_offset_deg
    }

    #[setter]
    fn set_knee_offset_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_gait_field(py, "knee_offset_deg", value)
    }

    /// `Ak4 = Ak3 + Ak1 - Ak2`: knee extension during swing, degrees (derived, read-only).
    #[getter]
    fn knee_swing_extension_deg(&self) -> f64 {
        self.core.gait.knee_swing_extension()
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
            "unknown mode {name:?}; valid modes: {}",
            valid.join(", ")
        ))
    })
}
