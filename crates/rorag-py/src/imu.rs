//! The IMU estimator for Python (docs/IMU.md): mounting calibration, the
//! per-sample estimator over whole arrays, the IMU config file and the
//! synthetic logs, each only converting around [`rorag_imu`] and
//! [`rorag_formats::imu`] (the code `rorag calibrate-imu`, `rorag imu` and
//! `rorag synth-imu` run). IMU configs travel as dicts of the file's
//! tables.

use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rorag_imu::synth::{ImuNoise, SynthImuSettings, mounting_from_angles_deg, synthesize_imu};
use rorag_imu::{CalibrationSettings, Estimator, ImuConfig, ImuSample};

use crate::errors::{from_file, input_error, parse_error};

/// `t` (n), `acc` and `gyro` (n, 3) as samples, or an `InputError`.
fn samples(
    py: Python<'_>,
    t: &PyReadonlyArray1<'_, f64>,
    acc: &PyReadonlyArray2<'_, f64>,
    gyro: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<ImuSample>> {
    let t = t
        .as_slice()
        .map_err(|_| input_error(py, "t must be a C-contiguous array".into(), None))?;
    let n = t.len();
    for (name, a) in [("acc", acc), ("gyro", gyro)] {
        let shape = a.shape();
        if shape != [n, 3] {
            return Err(input_error(
                py,
                format!("{name} must have shape ({n}, 3) (one row per time), got {shape:?}"),
                None,
            ));
        }
    }
    let (acc, gyro) = (acc.as_array(), gyro.as_array());
    Ok((0..n)
        .map(|i| ImuSample {
            t_s: t[i],
            acc_m_s2: [acc[[i, 0]], acc[[i, 1]], acc[[i, 2]]],
            gyro_rad_s: [gyro[[i, 0]], gyro[[i, 1]], gyro[[i, 2]]],
        })
        .collect())
}

fn config_to_dict<'py>(py: Python<'py>, cfg: &ImuConfig) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(cfg).map_err(|e| parse_error(py, e.to_string()))?;
    crate::convert::to_py(py, &value)
}

fn config_from_dict(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<ImuConfig> {
    let value = crate::convert::to_value(config, "")?;
    let cfg: ImuConfig =
        serde_json::from_value(value).map_err(|e| parse_error(py, e.to_string()))?;
    cfg.validate().map_err(|e| {
        let err = crate::errors::ConfigError::new_err(e.to_string());
        let v = err.value(py);
        let _ = v.setattr("field", e.field());
        let _ = v.setattr("value", py.None());
        let _ = v.setattr("reason", "invalid");
        err
    })?;
    Ok(cfg)
}

/// `calibrate_imu(t, acc, gyro, standing_thigh_deg)`: `(config, report)`
/// dicts; a log that cannot be calibrated is a `CalibrationError`.
#[pyfunction]
#[pyo3(signature = (t, acc, gyro, standing_thigh_deg = 0.0))]
pub fn calibrate_imu<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    acc: PyReadonlyArray2<'py, f64>,
    gyro: PyReadonlyArray2<'py, f64>,
    standing_thigh_deg: f64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let samples = samples(py, &t, &acc, &gyro)?;
    let settings = CalibrationSettings {
        standing_thigh_deg,
        ..CalibrationSettings::default()
    };
    let (cfg, report) = py
        .detach(|| rorag_imu::calibrate(samples.iter().copied(), &settings))
        .map_err(|e| crate::errors::CalibrationError::new_err(e.to_string()))?;
    let info = PyDict::new(py);
    info.set_item("still_from_s", report.still_from_s)?;
    info.set_item("still_until_s", report.still_until_s)?;
    info.set_item("still_samples", report.still_samples)?;
    info.set_item("walking_samples", report.walking_samples)?;
    info.set_item("planarity", report.planarity)?;
    info.set_item("axis_tilt_deg", report.axis_tilt_deg)?;
    info.set_item("rate_skewness", report.rate_skewness)?;
    Ok((config_to_dict(py, &cfg)?, info))
}

/// `imu_to_thigh(t, acc, gyro, config)`: `{"thigh_deg", "thigh_rate_deg_s",
/// "gyro_bias_deg_s", "flags", "counters"}` (one row per sample).
#[pyfunction]
pub fn imu_to_thigh<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    acc: PyReadonlyArray2<'py, f64>,
    gyro: PyReadonlyArray2<'py, f64>,
    config: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_from_dict(py, config)?;
    let samples = samples(py, &t, &acc, &gyro)?;
    let (thigh, rate, bias, flags, c) = py.detach(|| {
        // Validated just above: `new` cannot fail here.
        let mut e = Estimator::new(&cfg).expect("validated config");
        let n = samples.len();
        let (mut thigh, mut rate, mut bias, mut flags) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for s in &samples {
            let out = e.step(*s);
            thigh.push(out.thigh_deg);
            rate.push(out.thigh_rate_deg_s);
            bias.push(out.gyro_bias_deg_s);
            flags.push(out.flags.0);
        }
        (thigh, rate, bias, flags, e.counters())
    });
    let d = PyDict::new(py);
    d.set_item("thigh_deg", thigh.into_pyarray(py))?;
    d.set_item("thigh_rate_deg_s", rate.into_pyarray(py))?;
    d.set_item("gyro_bias_deg_s", bias.into_pyarray(py))?;
    d.set_item("flags", flags.into_pyarray(py))?;
    let counters = PyDict::new(py);
    for (name, v) in [
        ("samples", c.samples),
        ("invalid", c.invalid),
        ("time_refused", c.time_refused),
        ("gaps", c.gaps),
        ("restarts", c.restarts),
        ("acc_saturated", c.acc_saturated),
        ("gyro_saturated", c.gyro_saturated),
        ("acc_dead_axis", c.acc_dead_axis),
        ("gyro_dead_axis", c.gyro_dead_axis),
        ("non_finite", c.non_finite),
        ("acc_unused", c.acc_unused),
        ("gyro_held", c.gyro_held),
    ] {
        counters.set_item(name, v)?;
    }
    d.set_item("counters", counters)?;
    Ok(d)
}

/// `load_imu_config(path)`: the file's tables as a dict (validated).
#[pyfunction]
pub fn load_imu_config<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = rorag_formats::imu::load_imu_config(&path).map_err(|e| from_file(py, &e, true))?;
    config_to_dict(py, &cfg)
}

/// `save_imu_config(config, path)`: the commented file `rorag
/// calibrate-imu` writes.
#[pyfunction]
pub fn save_imu_config(
    py: Python<'_>,
    config: &Bound<'_, PyAny>,
    path: std::path::PathBuf,
) -> PyResult<()> {
    let cfg = config_from_dict(py, config)?;
    let text = rorag_formats::imu::imu_config_to_commented_toml(
        &cfg,
        "RORAG IMU configuration written by Python rorag.save_imu_config.",
    );
    std::fs::write(&path, text).map_err(|e| {
        PyErr::from(std::io::Error::new(
            e.kind(),
            format!("{}: cannot write: {e}", path.display()),
        ))
    })
}

/// `synth_imu(t, thigh, ...)`: a synthetic raw log of the walk
/// ([`rorag_imu::synth`], BMI160 noise): `{"t_s", "acc", "gyro",
/// "thigh_deg", "walk_from"}`.
#[pyfunction]
#[pyo3(signature = (t, thigh, seed = 1, mounting_deg = (35.0, -60.0, 140.0), sensor_position_m = (0.06, -0.22), gyro_bias_deg_s = 0.5, stand_s = 5.0))]
#[allow(clippy::too_many_arguments)]
pub fn synth_imu<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    thigh: PyReadonlyArray1<'py, f64>,
    seed: u64,
    mounting_deg: (f64, f64, f64),
    sensor_position_m: (f64, f64),
    gyro_bias_deg_s: f64,
    stand_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let contiguous = |name: &str, a: &'_ PyReadonlyArray1<'py, f64>| -> PyResult<Vec<f64>> {
        a.as_slice()
            .map(<[f64]>::to_vec)
            .map_err(|_| input_error(py, format!("{name} must be a C-contiguous array"), None))
    };
    let (t, thigh) = (contiguous("t", &t)?, contiguous("thigh", &thigh)?);
    let bias = gyro_bias_deg_s.to_radians();
    let settings = SynthImuSettings {
        mounting_rows: mounting_from_angles_deg(mounting_deg.0, mounting_deg.1, mounting_deg.2),
        sensor_position_m: [sensor_position_m.0, sensor_position_m.1],
        stand_s,
        noise: ImuNoise::bmi160(),
        gyro_bias_rad_s: [bias, -bias, bias],
        seed,
        ..SynthImuSettings::default()
    };
    let log = py
        .detach(|| synthesize_imu(&t, &thigh, &settings))
        .map_err(|e| input_error(py, e.to_string(), None))?;
    let rows = |v: &[[f64; 3]]| v.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
    let d = PyDict::new(py);
    d.set_item("t_s", log.t_s.into_pyarray(py))?;
    d.set_item("acc", PyArray2::from_vec2(py, &rows(&log.acc_m_s2))?)?;
    d.set_item("gyro", PyArray2::from_vec2(py, &rows(&log.gyro_rad_s))?)?;
    d.set_item("thigh_deg", log.thigh_deg.into_pyarray(py))?;
    d.set_item("walk_from", log.walk_from)?;
    Ok(d)
}
