//! `rorag replay --plant`: the controller and a simulated prosthetic knee
//! in one process, deterministically ([`rorag_analysis::closed_loop`]): the
//! knee fed back to the controller is the plant's. The output is `rorag
//! replay`'s columns plus `knee_plant_deg` and `knee_plant_rate_deg_s`, and
//! the closed-loop figures go to stderr.

use std::io::{BufWriter, Write};
use std::path::Path;

use rorag_analysis::closed_loop::{
    ClosedLoopRow, ContactTiming, LoadCell, plant_config_for_walk, simulate,
};
use rorag_analysis::metrics::{ClosedLoopMetrics, closed_loop_metrics};
use rorag_core::{Generator, SyncMode};
use rorag_formats::ConfigFile;
use rorag_formats::events::{EventKind, load_events};
use rorag_formats::replay::{ReplaySummary, write_closed_loop_rows};
use rorag_formats::walk::load_csv;
use rorag_plant::{Plant, PlantConfig, PlantVariant};

use crate::error::OfflineError;

/// `--plant`'s values.
pub fn parse_variant(s: &str) -> Result<PlantVariant, String> {
    match s {
        "bench" => Ok(PlantVariant::Bench),
        "walk" => Ok(PlantVariant::Walk),
        _ => Err(format!("unknown plant `{s}`; one of: bench, walk")),
    }
}

/// The name of a variant, as `--plant` takes it.
pub fn variant_name(v: PlantVariant) -> &'static str {
    match v {
        PlantVariant::Bench => "bench",
        PlantVariant::Walk => "walk",
    }
}

/// Heel strikes and toe-offs of a walk, s (both empty without events).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WalkEvents {
    /// Heel strikes, s.
    pub heel_strikes_s: Vec<f64>,
    /// Toe-offs, s.
    pub toe_offs_s: Vec<f64>,
}

impl WalkEvents {
    /// The events file beside a walk (`<stem>_events.csv`); none without
    /// one, or when it lacks either kind (contact then comes from the
    /// thigh's motion).
    pub fn beside(input: &Path) -> Result<Self, OfflineError> {
        let Some(p) = rorag_formats::data::events_file(input) else {
            return Ok(Self::default());
        };
        let e = load_events(&p).map_err(|e| OfflineError::Replay(e.to_string()))?;
        let (hs, to) = (e.times(EventKind::HeelStrike), e.times(EventKind::ToeOff));
        if hs.is_empty() || to.is_empty() {
            return Ok(Self::default());
        }
        Ok(Self {
            heel_strikes_s: hs,
            toe_offs_s: to,
        })
    }

    /// Contact from these events, or from the thigh without any.
    pub fn contact(&self) -> ContactTiming<'_> {
        if self.heel_strikes_s.is_empty() {
            ContactTiming::FromThigh
        } else {
            ContactTiming::Events {
                heel_strikes_s: &self.heel_strikes_s,
                toe_offs_s: &self.toe_offs_s,
            }
        }
    }
}

/// A closed-loop run of a walk file with a config, contact from the events
/// file beside the walk (`<stem>_events.csv`) when there is one, else from
/// the thigh. Returns the rows and the events' source.
pub fn run_walk(
    cfg: &ConfigFile,
    mode: Option<SyncMode>,
    variant: PlantVariant,
    load_cell: LoadCell,
    input: &Path,
) -> Result<(Vec<ClosedLoopRow>, &'static str), OfflineError> {
    let walk = load_csv(input)?;
    let mut core = cfg.core();
    if let Some(m) = mode {
        core.sync.mode = m;
    }
    let mut generator = Generator::new(&core).map_err(|e| OfflineError::Usage(e.to_string()))?;
    let plant = Plant::new(&plant_config_for_walk(variant, &walk.thigh_deg))
        .map_err(|e| OfflineError::Usage(format!("plant: {e}")))?;
    let events = WalkEvents::beside(input)?;
    let contact = events.contact();
    let source = match contact {
        ContactTiming::Events { .. } => "the events file",
        _ => "the thigh's motion",
    };
    let knee = walk
        .knee_deg
        .clone()
        .unwrap_or_else(|| vec![f64::NAN; walk.len()]);
    let rows = simulate(
        &mut generator,
        &plant,
        &walk.t_s,
        &walk.thigh_deg,
        &knee,
        contact,
        load_cell,
    )
    .map_err(|e| OfflineError::Usage(format!("{}: {e}", input.display())))?;
    Ok((rows, source))
}

/// `rorag replay --plant`: writes the rows to `output` and returns what was
/// written and the closed-loop figures of the whole run.
pub fn walk_to_closed_loop_csv(
    config: &Path,
    input: &Path,
    output: &Path,
    mode: Option<SyncMode>,
    variant: PlantVariant,
    load_cell: LoadCell,
) -> Result<(ReplaySummary, ClosedLoopMetrics, &'static str), OfflineError> {
    let cfg = ConfigFile::load(config)?;
    for w in cfg.retired_warnings(config) {
        eprintln!("warning: {w}");
    }
    let (rows, source) = run_walk(&cfg, mode, variant, load_cell, input)?;
    let werr = |source| OfflineError::Write {
        path: output.display().to_string(),
        source,
    };
    let file = std::fs::File::create(output).map_err(werr)?;
    let mut w = BufWriter::new(file);
    let summary = write_closed_loop_rows(&mut w, &rows).map_err(werr)?;
    w.flush().map_err(werr)?;
    let core = cfg.core();
    let metrics = closed_loop_metrics(
        &rows,
        f64::NEG_INFINITY,
        core.damper.i_max_a,
        PlantConfig::default().damper.coil_resistance_ohm,
    );
    Ok((summary, metrics, source))
}

/// The closed-loop figures as the CLI prints them.
pub fn describe(m: &ClosedLoopMetrics) -> String {
    format!(
        "closed loop over {} strides: knee_plant {:+.0} ms behind knee_ref, RMSE {:.1} deg ({:.1} in swing); \
         {:.1} deg from the wearer's knee; swing peak {:.1} deg (wearer {:.1}); \
         terminal impact up to {:.0} deg/s; stance flexion under load up to {:.1} deg, {} buckles; \
         {:.1} current reversals and {:.1} J of coil energy a stride, {:.0} % of the time at i_max",
        m.strides,
        1e3 * m.delay_s,
        m.tracking_rmse_deg,
        m.swing_rmse_deg,
        m.wearer_rmse_deg,
        m.plant_peak_flexion_deg,
        m.wearer_peak_flexion_deg,
        m.max_impact_deg_s,
        m.max_stance_flexion_deg,
        m.buckles,
        m.reversals_per_stride,
        m.coil_energy_per_stride_j,
        100.0 * m.share_at_i_max
    )
}
