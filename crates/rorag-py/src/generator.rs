//! `Generator`: the core [`rorag_core::Generator`] over numpy columns.
//!
//! Batch work goes through [`rorag_analysis::replay::process_rows_each`], the row loop
//! of `rorag replay`, with the GIL released, so results are bit-identical to
//! the command line. The output columns are allocated once per call, written
//! in place and handed to numpy without a copy (no per-row Python object).

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rorag_analysis::replay::{process_rows_each, row_sample};
use rorag_core::input::{Rejection, knee_usable};
use rorag_core::time::seconds_to_ns;
use rorag_core::{Generator as CoreGenerator, Output, Sample, Status, SyncMode};

use crate::config::{Config, parse_mode};
use crate::errors::{from_core, input_error};
use crate::row::Row;

/// Names of the synchronization modes, in report order.
pub fn mode_names() -> Vec<&'static str> {
    SyncMode::ALL.iter().map(|m| m.name()).collect()
}

/// The status bits, by name: the core's and the daemon's, from the one
/// table [`Status::NAMES`].
pub fn status_bits(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, bit) in Status::NAMES {
        d.set_item(*name, *bit)?;
    }
    Ok(d)
}

/// Why row `index` (`t_s`, `thigh`, `knee`) is refused, as the message
/// Python users see: the core's [`Rejection`] (or, when the time itself is
/// not representable, that), or the knee angle the core cannot use
/// ([`knee_usable`]).
fn refusal(
    index: usize,
    t_s: f64,
    thigh: f64,
    knee: Option<f64>,
    rejection: Option<Rejection>,
    limit: f64,
) -> String {
    if seconds_to_ns(t_s).is_none() {
        return format!("t[{index}] = {t_s} is not a valid time (must be finite and >= 0 s)");
    }
    match rejection {
        Some(Rejection::TimeNotIncreasing { last_accepted_ns }) => format!(
            "t[{index}] = {t_s} s is not after the previous sample ({} s): t must increase strictly \
             (compared in integer nanoseconds, as the core does)",
            rorag_core::time::ns_to_seconds(last_accepted_ns)
        ),
        Some(Rejection::ThighNotFinite) => format!("thigh[{index}] = {thigh} is not finite"),
        Some(Rejection::ThighOutOfRange { limit_deg }) => format!(
            "thigh[{index}] = {thigh} deg is outside +-{limit_deg} deg (filter.angle_limit_deg)"
        ),
        None => format!(
            "knee[{index}] = {} is not a finite angle within +-{limit} deg (pass knee=None for a \
             thigh-only walk, or on_invalid=\"flag\" to process it as the daemon does: knee missing)",
            knee.unwrap_or(f64::NAN)
        ),
    }
}

/// The reference generator of the core, fed from numpy arrays.
#[pyclass(module = "rorag._rorag", name = "Generator")]
pub struct Generator {
    inner: CoreGenerator,
    /// The file it was built from (for `config`: its daemon tables).
    file: rorag_formats::ConfigFile,
}

impl Generator {
    /// Why row `i` of a batch that `generator` (the state before row `i`)
    /// would refuse is refused.
    fn explain(
        generator: &CoreGenerator,
        i: usize,
        t: &[f64],
        thigh: &[f64],
        knee: Option<&[f64]>,
    ) -> String {
        let k = knee.map(|k| k[i]);
        let sample = row_sample(t[i], thigh[i], k.unwrap_or(f64::NAN));
        let limit = generator.config().filter.angle_limit_deg;
        refusal(i, t[i], thigh[i], k, generator.check(&sample).err(), limit)
    }
}

/// Columns up to this many rows are copied into a new numpy array; longer
/// ones are handed over without a copy. Handing over wraps the vector in a
/// Python owner object, which costs more than copying a short one (the
/// streaming case of one row a call).
const COPY_MAX_ROWS: usize = 256;

/// `v` as a numpy array (see [`COPY_MAX_ROWS`]).
fn column<T: numpy::Element>(py: Python<'_>, v: Vec<T>) -> Bound<'_, PyArray1<T>> {
    if v.len() <= COPY_MAX_ROWS {
        PyArray1::from_slice(py, &v)
    } else {
        v.into_pyarray(py)
    }
}

/// The output columns of a batch: vectors allocated once at their final
/// size (not zeroed: zeroing reused heap memory costs more than the pushes,
/// callgrind says), filled while the GIL is released, then handed to numpy
/// without a copy.
struct OutColumns {
    thigh_ref_deg: Vec<f64>,
    knee_ref_deg: Vec<f64>,
    damper_current_a: Vec<f64>,
    omega_rad_s: Vec<f64>,
    thigh_filtered_deg: Vec<f64>,
    phase_a: Vec<bool>,
    phase_b: Vec<bool>,
    status: Vec<u32>,
    gait_state: Vec<u8>,
    gait_phase: Vec<f64>,
}

impl OutColumns {
    fn with_capacity(n: usize) -> Self {
        OutColumns {
            thigh_ref_deg: Vec::with_capacity(n),
            knee_ref_deg: Vec::with_capacity(n),
            damper_current_a: Vec::with_capacity(n),
            omega_rad_s: Vec::with_capacity(n),
            thigh_filtered_deg: Vec::with_capacity(n),
            phase_a: Vec::with_capacity(n),
            phase_b: Vec::with_capacity(n),
            status: Vec::with_capacity(n),
            gait_state: Vec::with_capacity(n),
            gait_phase: Vec::with_capacity(n),
        }
    }

    /// Appends one row.
    #[inline(always)]
    fn push(&mut self, o: &Output) {
        self.thigh_ref_deg.push(o.thigh_ref_deg);
        self.knee_ref_deg.push(o.knee_ref_deg);
        self.damper_current_a.push(o.damper_current_a);
        self.omega_rad_s.push(o.omega_rad_s);
        self.thigh_filtered_deg.push(o.thigh_filtered_deg);
        self.phase_a.push(o.phase_a);
        self.phase_b.push(o.phase_b);
        self.status.push(o.status.0);
        self.gait_state.push(o.gait_state.code());
        self.gait_phase.push(o.gait_phase);
    }

    /// The result dict: `t_s`, `thigh_deg`, then these columns, in the
    /// order of [`rorag_formats::replay::REPLAY_COLUMN_NAMES`].
    fn into_dict<'py>(
        self,
        py: Python<'py>,
        t_s: Bound<'py, PyAny>,
        thigh_deg: Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item(intern!(py, "t_s"), t_s)?;
        d.set_item(intern!(py, "thigh_deg"), thigh_deg)?;
        d.set_item(intern!(py, "thigh_ref_deg"), column(py, self.thigh_ref_deg))?;
        d.set_item(intern!(py, "knee_ref_deg"), column(py, self.knee_ref_deg))?;
        d.set_item(
            intern!(py, "damper_current_a"),
            column(py, self.damper_current_a),
        )?;
        d.set_item(intern!(py, "omega_rad_s"), column(py, self.omega_rad_s))?;
        d.set_item(
            intern!(py, "thigh_filtered_deg"),
            column(py, self.thigh_filtered_deg),
        )?;
        d.set_item(intern!(py, "phase_a"), column(py, self.phase_a))?;
        d.set_item(intern!(py, "phase_b"), column(py, self.phase_b))?;
        d.set_item(intern!(py, "status"), column(py, self.status))?;
        d.set_item(intern!(py, "gait_state"), column(py, self.gait_state))?;
        d.set_item(intern!(py, "gait_phase"), column(py, self.gait_phase))?;
        Ok(d)
    }
}

#[pymethods]
impl Generator {
    /// Validates `config` and builds a generator at stance onset; `mode`
    /// overrides `config.mode`.
    #[new]
    #[pyo3(signature = (config, mode = None))]
    fn py_new(py: Python<'_>, config: PyRef<'_, Config>, mode: Option<&str>) -> PyResult<Self> {
        let mut core = config.core();
        if let Some(m) = mode {
            core.sync.mode = parse_mode(m)?;
        }
        let inner = CoreGenerator::new(&core).map_err(|e| from_core(py, &e))?;
        Ok(Self {
            inner,
            file: config.file.clone(),
        })
    }

    /// Runs every row through the core (`rorag replay`'s loop) with the GIL
    /// released. Arrays must be contiguous float64, 1-D, of equal length;
    /// `axial_load` (N, NaN entries: none) is the optional load cell's.
    /// With `raise_invalid`, nothing runs if any row would be rejected.
    #[pyo3(signature = (t, thigh, knee = None, raise_invalid = true, axial_load = None))]
    fn process<'py>(
        &mut self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
        thigh: PyReadonlyArray1<'py, f64>,
        knee: Option<PyReadonlyArray1<'py, f64>>,
        raise_invalid: bool,
        axial_load: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let contiguous =
            |name: &str| input_error(py, format!("{name} must be a C-contiguous array"), None);
        let t = t.as_slice().map_err(|_| contiguous("t"))?;
        let thigh = thigh.as_slice().map_err(|_| contiguous("thigh"))?;
        let knee = match &knee {
            Some(k) => Some(k.as_slice().map_err(|_| contiguous("knee"))?),
            None => None,
        };
        let load = match &axial_load {
            Some(l) => Some(l.as_slice().map_err(|_| contiguous("axial_load"))?),
            None => None,
        };
        if thigh.len() != t.len()
            || knee.is_some_and(|k| k.len() != t.len())
            || load.is_some_and(|l| l.len() != t.len())
        {
            let knee_len = knee.map_or(String::new(), |k| format!(", knee has {}", k.len()));
            let load_len = load.map_or(String::new(), |l| format!(", axial_load has {}", l.len()));
            return Err(input_error(
                py,
                format!(
                    "arrays differ in length: t has {}, thigh has {}{knee_len}{load_len}",
                    t.len(),
                    thigh.len()
                ),
                None,
            ));
        }
        let inner = &mut self.inner;
        let mut cols = OutColumns::with_capacity(t.len());
        let run = {
            let cols = &mut cols;
            py.detach(|| {
                // One pass: the core's row loop (and so the core's own input
                // check) writes the columns in place. With `raise_invalid` the
                // first refused row (REJECTED, or a knee angle the core cannot
                // use) puts the generator back as it was and is explained.
                let limit = inner.config().filter.angle_limit_deg;
                // One row (streaming): the core's check on the state as it
                // is decides before anything changes, so no copy of the
                // generator is needed to put it back.
                if raise_invalid && t.len() == 1 {
                    let k = knee.map(|k| k[0]);
                    let sample = row_sample(t[0], thigh[0], k.unwrap_or(f64::NAN));
                    let rejection = inner.check(&sample).err();
                    if rejection.is_some()
                        || k.is_some_and(|k| !knee_usable(k, limit))
                        || seconds_to_ns(t[0]).is_none()
                    {
                        return Err((refusal(0, t[0], thigh[0], k, rejection, limit), 0));
                    }
                }
                let before = (raise_invalid && t.len() > 1).then(|| inner.clone());
                let mut first_bad = None;
                let mut i = 0;
                process_rows_each(inner, t, thigh, knee, load, |o| {
                    if raise_invalid
                        && first_bad.is_none()
                        && (o.status.has(Status::REJECTED)
                            || knee.is_some_and(|k| !knee_usable(k[i], limit)))
                    {
                        first_bad = Some(i);
                    }
                    cols.push(o);
                    i += 1;
                });
                match (before, first_bad) {
                    (Some(before), Some(bad)) => {
                        let mut probe = before.clone();
                        process_rows_each(
                            &mut probe,
                            &t[..bad],
                            &thigh[..bad],
                            knee.map(|k| &k[..bad]),
                            load.map(|l| &l[..bad]),
                            |_| {},
                        );
                        *inner = before;
                        Err((Self::explain(&probe, bad, t, thigh, knee), bad))
                    }
                    _ => Ok(()),
                }
            })
        };
        run.map_err(|(m, i)| input_error(py, m, Some(i)))?;
        let t_s = PyArray1::from_slice(py, t).into_any();
        let thigh_deg = PyArray1::from_slice(py, thigh).into_any();
        cols.into_dict(py, t_s, thigh_deg)
    }

    /// Replays recorded control-loop steps in order: `kinds[i]` 0 is the
    /// sample `(t_ns[i], thigh[i], knee[i], axial_load[i])` (integer
    /// nanoseconds, exactly as recorded: no conversion through seconds;
    /// `axial_load` None: no load cell), 1 a sensor timeout (its row of
    /// `t_ns`/`thigh`/`knee` is ignored). Returns the columns of `process`,
    /// one row per step (`t_s` of the output, `thigh_deg` NaN for a
    /// timeout). Nothing is refused: rejected samples are flagged as in the
    /// daemon.
    #[pyo3(signature = (kinds, t_ns, thigh, knee, axial_load = None))]
    fn replay_steps<'py>(
        &mut self,
        py: Python<'py>,
        kinds: PyReadonlyArray1<'py, u8>,
        t_ns: PyReadonlyArray1<'py, u64>,
        thigh: PyReadonlyArray1<'py, f64>,
        knee: PyReadonlyArray1<'py, f64>,
        axial_load: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let contiguous =
            |name: &str| input_error(py, format!("{name} must be a C-contiguous array"), None);
        let kinds = kinds.as_slice().map_err(|_| contiguous("kinds"))?;
        let t_ns = t_ns.as_slice().map_err(|_| contiguous("t_ns"))?;
        let thigh = thigh.as_slice().map_err(|_| contiguous("thigh"))?;
        let knee = knee.as_slice().map_err(|_| contiguous("knee"))?;
        let load = match &axial_load {
            Some(l) => Some(l.as_slice().map_err(|_| contiguous("axial_load"))?),
            None => None,
        };
        let n = kinds.len();
        if [t_ns.len(), thigh.len(), knee.len()]
            .iter()
            .any(|&l| l != n)
            || load.is_some_and(|l| l.len() != n)
        {
            return Err(input_error(
                py,
                "step columns differ in length".into(),
                None,
            ));
        }
        if let Some(i) = kinds.iter().position(|&k| k > 1) {
            return Err(input_error(
                py,
                format!("kinds[{i}] = {} (0 sample, 1 timeout)", kinds[i]),
                Some(i),
            ));
        }
        let mut cols = OutColumns::with_capacity(n);
        let (mut ts, mut th) = (Vec::with_capacity(n), Vec::with_capacity(n));
        {
            let inner = &mut self.inner;
            let (cols, ts, th) = (&mut cols, &mut ts, &mut th);
            {
                py.detach(|| {
                    for i in 0..n {
                        let o = if kinds[i] == 0 {
                            th.push(thigh[i]);
                            ts.push(rorag_core::time::ns_to_seconds(t_ns[i]));
                            inner.process(Sample {
                                t_ns: t_ns[i],
                                thigh_deg: thigh[i],
                                knee_deg: knee[i],
                                axial_load_n: load.map_or(f64::NAN, |l| l[i]),
                            })
                        } else {
                            let o = inner.sensor_timeout();
                            th.push(f64::NAN);
                            ts.push(rorag_core::time::ns_to_seconds(o.t_ns));
                            o
                        };
                        cols.push(&o);
                    }
                })
            }
        }
        cols.into_dict(
            py,
            ts.into_pyarray(py).into_any(),
            th.into_pyarray(py).into_any(),
        )
    }

    /// One sample (`knee_deg` None = not measured; `axial_load_n` None = no
    /// load cell). With `raise_invalid`, a sample the core would reject
    /// raises `InputError` and changes nothing.
    #[pyo3(signature = (t_s, thigh_deg, knee_deg = None, raise_invalid = true, axial_load_n = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t_s: f64,
        thigh_deg: f64,
        knee_deg: Option<f64>,
        raise_invalid: bool,
        axial_load_n: Option<f64>,
    ) -> PyResult<Bound<'py, Row>> {
        let mut sample = row_sample(t_s, thigh_deg, knee_deg.unwrap_or(f64::NAN));
        sample.axial_load_n = axial_load_n.unwrap_or(f64::NAN);
        if raise_invalid {
            let limit = self.inner.config().filter.angle_limit_deg;
            let rejection = self.inner.check(&sample).err();
            let knee_bad = knee_deg.is_some_and(|k| !knee_usable(k, limit));
            if rejection.is_some() || knee_bad || seconds_to_ns(t_s).is_none() {
                let m = refusal(0, t_s, thigh_deg, knee_deg, rejection, limit);
                return Err(input_error(py, m.replace("[0]", ""), Some(0)));
            }
        }
        let out = self.inner.process(sample);
        Bound::new(py, Row::new(t_s, thigh_deg, &out))
    }

    /// Back to the state of a new generator (same configuration and mode).
    fn reset(&mut self, py: Python<'_>) -> PyResult<()> {
        self.inner = CoreGenerator::new(self.inner.config()).map_err(|e| from_core(py, &e))?;
        Ok(())
    }

    /// The sensor went stale: the last references with the safe-state
    /// current (`rorag_core::Generator::sensor_timeout`).
    fn sensor_timeout<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, Row>> {
        let out = self.inner.sensor_timeout();
        Bound::new(
            py,
            Row::new(rorag_core::time::ns_to_seconds(out.t_ns), f64::NAN, &out),
        )
    }

    /// Synchronization mode in force; setting it switches between two steps
    /// (the frequency unit keeps what it learned).
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.config().sync.mode.name()
    }

    #[setter]
    fn set_mode(&mut self, mode: &str) -> PyResult<()> {
        self.inner.set_mode(parse_mode(mode)?);
        Ok(())
    }

    /// A copy of the configuration in force.
    #[getter]
    fn config(&self) -> Config {
        let mut file = self.file.clone();
        file.set_core(self.inner.config());
        Config { file }
    }

    /// Replaces the configuration between two steps (validated; state kept).
    fn set_config(&mut self, py: Python<'_>, config: PyRef<'_, Config>) -> PyResult<()> {
        self.inner
            .set_config(&config.core())
            .map_err(|e| from_core(py, &e))?;
        self.file = config.file.clone();
        Ok(())
    }

    /// Counters since construction: accepted, rejected, consecutive_rejected, gaits.
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.counters();
        let d = PyDict::new(py);
        d.set_item("accepted", c.accepted)?;
        d.set_item("rejected", c.rejected)?;
        d.set_item("consecutive_rejected", c.consecutive_rejected)?;
        d.set_item("gaits", c.gaits)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let c = self.inner.counters();
        format!(
            "Generator(mode={:?}, accepted={}, rejected={})",
            self.mode(),
            c.accepted,
            c.rejected
        )
    }
}
