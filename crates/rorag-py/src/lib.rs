//! `rorag._rorag`: the native module of the `rorag` Python package.
//!
//! Thin bindings over [`rorag_core`] and [`rorag_formats`] (every file
//! format): every function here only converts
//! (numpy arrays and Python dicts in, numpy arrays and dicts out) and calls
//! the same core code the `rorag` command runs, so Python results are
//! bit-identical to `rorag replay`. No model logic lives here.
//!
//! The public, documented API is the `rorag` package (`python/rorag`), which
//! coerces user input (lists, other dtypes) before calling into this module.

use pyo3::prelude::*;

mod analysis;
mod closed_loop;
mod config;
mod convert;
mod errors;
mod files;
mod generator;
mod imu;
mod row;

/// The native module. Registered as `rorag._rorag`.
#[pymodule]
fn _rorag(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add(
        "CalibrationError",
        py.get_type::<errors::CalibrationError>(),
    )?;
    m.add_class::<config::Config>()?;
    m.add_class::<generator::Generator>()?;
    m.add_class::<row::Row>()?;
    m.add_function(wrap_pyfunction!(analysis::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::cycle_events, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::cycle_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::cycle_metrics_from_events, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::knee_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::gait_phase_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::time_to_lock_s, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::real_life_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::warp, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(config::load_config, m)?)?;
    m.add_function(wrap_pyfunction!(config::save_config, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_walk, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_events, m)?)?;
    m.add_function(wrap_pyfunction!(imu::calibrate_imu, m)?)?;
    m.add_function(wrap_pyfunction!(imu::imu_to_thigh, m)?)?;
    m.add_function(wrap_pyfunction!(imu::load_imu_config, m)?)?;
    m.add_function(wrap_pyfunction!(imu::save_imu_config, m)?)?;
    m.add_function(wrap_pyfunction!(imu::synth_imu, m)?)?;
    m.add(
        "IMU_FLAG_BITS",
        rorag_imu::ImuFlags::NAMES
            .iter()
            .map(|(n, b)| (*n, *b))
            .collect::<std::collections::BTreeMap<_, _>>(),
    )?;
    m.add("MODES", generator::mode_names())?;
    m.add("STATUS_BITS", generator::status_bits(py)?)?;
    m.add("CORE_STATUS_MASK", rorag_core::Status::CORE_MASK)?;
    m.add(
        "COLUMNS",
        rorag_formats::replay::REPLAY_COLUMN_NAMES.to_vec(),
    )?;
    Ok(())
}
