//! The demo's closed-loop figures: the daemon's recording (the samples it
//! answered, with the plant's knee and load, and its commands) joined by
//! sequence number with the simulator's recording of the simulated knee
//! ([`rorag_record::plant`]: the wearer's knee and the plant step after each
//! sample), as the rows of [`rorag_analysis::closed_loop::ClosedLoopRow`],
//! then scored by the one implementation `rorag evaluate --plant` uses,
//! [`rorag_analysis::metrics::closed_loop_metrics`].

use std::collections::HashMap;

use rorag_analysis::closed_loop::ClosedLoopRow;
use rorag_analysis::metrics::{ClosedLoopMetrics, closed_loop_metrics};
use rorag_plant::{PlantConfig, PlantOutput};
use rorag_record::Recording;
use rorag_record::messages::CommandMsg;
use rorag_record::plant::PlantMsg;

/// The closed-loop rows of a demo run: one per sample the daemon answered
/// (not a timeout, not a dropped backlog sample) whose tick the simulator
/// recorded together with the plant step that followed it. Time is seconds
/// from the recording's first sample.
pub fn rows(rec: &Recording, by_step: &HashMap<u64, &CommandMsg>) -> Vec<ClosedLoopRow> {
    let plant: HashMap<u64, &PlantMsg> = rec.plant.iter().map(|p| (p.sequence, p)).collect();
    let t_first = rec.sensor.first().map_or(0, |s| s.t_ns);
    let mut rows = Vec::with_capacity(rec.sensor.len());
    for s in rec.sensor.iter().filter(|s| !s.dropped) {
        let (Some(c), Some(p)) = (by_step.get(&s.step), plant.get(&s.sequence)) else {
            continue;
        };
        // The last tick has no step after it.
        if !p.load_fraction.is_finite() {
            continue;
        }
        rows.push(ClosedLoopRow {
            t_s: s.t_ns.saturating_sub(t_first) as f64 * 1e-9,
            thigh_deg: s.thigh_deg,
            wearer_knee_deg: p.wearer_knee_deg,
            knee_plant_deg: s.knee_deg,
            knee_plant_rate_deg_s: p.knee_plant_rate_deg_s,
            axial_load_n: p.axial_load_n,
            load_fraction: p.load_fraction,
            pre_swing: p.pre_swing,
            output: c.output(),
            plant: PlantOutput {
                knee_deg: p.knee_plant_deg,
                knee_rate_deg_s: p.knee_plant_rate_deg_s,
                axial_load_n: p.axial_load_n,
                contact: p.contact,
                damper_torque_nm: p.damper_torque_nm,
                stuck: p.stuck,
                effective_current_a: p.effective_current_a,
                extension_impact_deg_s: p.extension_impact_deg_s,
                ..PlantOutput::default()
            },
        });
    }
    rows
}

/// The closed-loop figures of `rows` from their start (only walking strides
/// count), with the run's `i_max_a` and the simulated coil's resistance.
pub fn metrics(rows: &[ClosedLoopRow], i_max_a: f64) -> ClosedLoopMetrics {
    closed_loop_metrics(
        rows,
        f64::NEG_INFINITY,
        i_max_a,
        PlantConfig::default().damper.coil_resistance_ohm,
    )
}
