//! `rorag.simulate`: the closed loop of `rorag replay --plant`
//! ([`rorag_analysis::closed_loop`]) on numpy arrays: the same plant and
//! runner, so the columns are bit-identical to the CLI's.

use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rorag_analysis::closed_loop::{
    ContactTiming, LoadCell, plant_config_for_walk, simulate as run,
};
use rorag_analysis::metrics::closed_loop_metrics;
use rorag_core::Generator;
use rorag_plant::{Plant, PlantConfig, PlantVariant};

use crate::config::Config;
use crate::errors::{from_core, input_error, parse_error};

/// Runs `config`'s generator and the `plant` variant together over the walk
/// `(t, thigh, knee)`; contact from `heel_strikes_s`/`toe_offs_s` when both
/// are given, else from the thigh. Returns the columns and the figures.
#[pyfunction]
#[pyo3(signature = (config, t, thigh, knee = None, plant = "bench", load_cell = true, heel_strikes_s = None, toe_offs_s = None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    config: PyRef<'py, Config>,
    t: PyReadonlyArray1<'py, f64>,
    thigh: PyReadonlyArray1<'py, f64>,
    knee: Option<PyReadonlyArray1<'py, f64>>,
    plant: &str,
    load_cell: bool,
    heel_strikes_s: Option<PyReadonlyArray1<'py, f64>>,
    toe_offs_s: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let variant = match plant {
        "bench" => PlantVariant::Bench,
        "walk" => PlantVariant::Walk,
        _ => {
            return Err(input_error(
                py,
                format!("plant must be \"bench\" or \"walk\", not {plant:?}"),
                None,
            ));
        }
    };
    let arr = |name: &str, a: &PyReadonlyArray1<'py, f64>| -> PyResult<Vec<f64>> {
        a.as_slice()
            .map(<[f64]>::to_vec)
            .map_err(|_| input_error(py, format!("{name} must be a C-contiguous array"), None))
    };
    let t = arr("t", &t)?;
    let thigh = arr("thigh", &thigh)?;
    let knee = match &knee {
        Some(k) => arr("knee", k)?,
        None => vec![f64::NAN; t.len()],
    };
    let hs = heel_strikes_s
        .as_ref()
        .map(|a| arr("heel_strikes_s", a))
        .transpose()?;
    let to = toe_offs_s
        .as_ref()
        .map(|a| arr("toe_offs_s", a))
        .transpose()?;
    let core = config.file.core();
    let mut generator = Generator::new(&core).map_err(|e| from_core(py, &e))?;
    let plant = Plant::new(&plant_config_for_walk(variant, &thigh))
        .map_err(|e| parse_error(py, format!("plant: {e}")))?;
    let cell = if load_cell {
        LoadCell::Fitted
    } else {
        LoadCell::Absent
    };
    let rows = py
        .detach(|| {
            let contact = match (&hs, &to) {
                (Some(h), Some(o)) => ContactTiming::Events {
                    heel_strikes_s: h,
                    toe_offs_s: o,
                },
                _ => ContactTiming::FromThigh,
            };
            run(&mut generator, &plant, &t, &thigh, &knee, contact, cell)
        })
        .map_err(|e| input_error(py, e.to_string(), None))?;
    let m = closed_loop_metrics(
        &rows,
        f64::NEG_INFINITY,
        core.damper.i_max_a,
        PlantConfig::default().damper.coil_resistance_ohm,
    );
    let d = PyDict::new(py);
    let col = |f: fn(&rorag_analysis::closed_loop::ClosedLoopRow) -> f64| -> Vec<f64> {
        rows.iter().map(f).collect()
    };
    d.set_item("t_s", col(|r| r.t_s).into_pyarray(py))?;
    d.set_item("thigh_deg", col(|r| r.thigh_deg).into_pyarray(py))?;
    d.set_item(
        "thigh_ref_deg",
        col(|r| r.output.thigh_ref_deg).into_pyarray(py),
    )?;
    d.set_item(
        "knee_ref_deg",
        col(|r| r.output.knee_ref_deg).into_pyarray(py),
    )?;
    d.set_item(
        "damper_current_a",
        col(|r| r.output.damper_current_a).into_pyarray(py),
    )?;
    d.set_item("knee_plant_deg", col(|r| r.knee_plant_deg).into_pyarray(py))?;
    d.set_item(
        "knee_plant_rate_deg_s",
        col(|r| r.knee_plant_rate_deg_s).into_pyarray(py),
    )?;
    d.set_item("axial_load_n", col(|r| r.axial_load_n).into_pyarray(py))?;
    d.set_item("gait_phase", col(|r| r.output.gait_phase).into_pyarray(py))?;
    let status: Vec<u32> = rows.iter().map(|r| r.output.status.0).collect();
    d.set_item("status", status.into_pyarray(py))?;
    let fig = PyDict::new(py);
    fig.set_item("strides", m.strides)?;
    fig.set_item("delay_s", m.delay_s)?;
    fig.set_item("tracking_rmse_deg", m.tracking_rmse_deg)?;
    fig.set_item("swing_rmse_deg", m.swing_rmse_deg)?;
    fig.set_item("wearer_rmse_deg", m.wearer_rmse_deg)?;
    fig.set_item("peak_flexion_error_deg", m.peak_flexion_error_deg)?;
    fig.set_item("plant_peak_flexion_deg", m.plant_peak_flexion_deg)?;
    fig.set_item("wearer_peak_flexion_deg", m.wearer_peak_flexion_deg)?;
    fig.set_item("max_impact_deg_s", m.max_impact_deg_s)?;
    fig.set_item("max_stance_flexion_deg", m.max_stance_flexion_deg)?;
    fig.set_item("buckles", m.buckles)?;
    fig.set_item("reversals_per_stride", m.reversals_per_stride)?;
    fig.set_item("coil_energy_per_stride_j", m.coil_energy_per_stride_j)?;
    fig.set_item("share_at_i_max", m.share_at_i_max)?;
    d.set_item("metrics", fig)?;
    Ok(d)
}
