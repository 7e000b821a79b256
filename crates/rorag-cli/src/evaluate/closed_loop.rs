//! `rorag evaluate --plant`: the closed loop on every walk (docs/MODEL.md
//! §8, "Closed loop"): each walk calibrated on its first
//! [`super::CALIBRATION_S`], then run with the controller and the
//! simulated knee together ([`rorag_analysis::closed_loop`]) on both plant
//! variants, every damper law, with and without a load cell, at the
//! recorded cadence and time-warped to 0.6x and 1.5x of it. The baselines'
//! settings are calibrated on the same window in closed loop
//! ([`calibrate_passive`]): the `passive` law's current is the one, of 21 in
//! `[i_min, i_max]`, that follows the wearer's knee best without a buckle;
//! the `fsm` law keeps its defaults (its targets are a typical swing's).

use std::fmt::Write as _;
use std::path::Path;

use rorag_analysis::calibrate::{Walk as CoreWalk, calibrate};
use rorag_analysis::closed_loop::{
    ClosedLoopRow, ContactTiming, LoadCell, contact_of_scenario, plant_config_for_walk, simulate,
};
use rorag_analysis::metrics::{ClosedLoopMetrics, closed_loop_metrics};
use rorag_analysis::warp::{SpeedProfile, warp};
use rorag_core::{Config, DamperLaw, Generator};
use rorag_plant::{Contact, Plant, PlantConfig, PlantVariant};

use super::CALIBRATION_S;
use crate::closed_loop::WalkEvents;
use crate::error::OfflineError;

/// The cadences scored, as playback rates of the recording.
pub const CADENCES: [f64; 3] = [1.0, 0.6, 1.5];

/// One closed-loop case.
#[derive(Clone, Debug)]
pub struct Case {
    /// Walk file stem.
    pub walk: String,
    /// What was played: `1.0x`, `0.6x`, `1.5x` (the recording at that
    /// rate of its cadence) or a scenario's name.
    pub run: String,
    /// Plant variant.
    pub variant: PlantVariant,
    /// Damper law.
    pub law: DamperLaw,
    /// Load cell fitted.
    pub load_cell: bool,
    /// The figures.
    pub metrics: ClosedLoopMetrics,
    /// The swing peak this plant reaches on this run with the knee held
    /// in stance and free in swing, deg ([`free_swing`]): the most a
    /// damper, which only takes energy out, can let it flex.
    pub free_swing_peak_deg: f64,
}

/// The configuration of the free-swing bound: the `fsm` law's support cues
/// (the same as every law's) with its stance current at the loaded one and
/// no swing damping at all, flexing or extending.
fn free_swing(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    c.damper.law = DamperLaw::Fsm;
    c.damper.fsm_stance_current_a = c.damper.loaded_current_a();
    c.damper.fsm_flexion_current_a = c.damper.i_min_a;
    c.damper.fsm_extension_current_a = c.damper.i_min_a;
    c
}

fn plant(variant: PlantVariant, thigh_deg: &[f64]) -> Result<Plant, OfflineError> {
    Plant::new(&plant_config_for_walk(variant, thigh_deg))
        .map_err(|e| OfflineError::Usage(format!("plant: {e}")))
}

/// One thing played to the closed loop: the recording at a cadence, or a
/// scenario, with its contact per row.
struct Run {
    name: String,
    t_s: Vec<f64>,
    thigh_deg: Vec<f64>,
    knee_deg: Vec<f64>,
    contact: Vec<Contact>,
    from_s: f64,
}

/// A walk as the closed loop plays it: `(t, thigh, knee)` and its contact.
#[derive(Clone, Copy)]
struct Played<'a> {
    t_s: &'a [f64],
    thigh_deg: &'a [f64],
    knee_deg: &'a [f64],
    contact: ContactTiming<'a>,
}

/// The closed-loop rows of `cfg` on a walk.
fn rows(
    cfg: &Config,
    variant: PlantVariant,
    load_cell: LoadCell,
    walk: Played<'_>,
) -> Result<Vec<ClosedLoopRow>, OfflineError> {
    let mut g = Generator::new(cfg).map_err(|e| OfflineError::Usage(e.to_string()))?;
    let p = plant(variant, walk.thigh_deg)?;
    simulate(
        &mut g,
        &p,
        walk.t_s,
        walk.thigh_deg,
        walk.knee_deg,
        walk.contact,
        load_cell,
    )
    .map_err(|e| OfflineError::Usage(e.to_string()))
}

/// The closed-loop figures of `rows` from `from_s`.
fn metrics_of(cfg: &Config, rows: &[ClosedLoopRow], from_s: f64) -> ClosedLoopMetrics {
    closed_loop_metrics(
        rows,
        from_s,
        cfg.damper.i_max_a,
        PlantConfig::default().damper.coil_resistance_ohm,
    )
}

/// The closed-loop figures of `cfg` on a walk from `from_s`.
fn score(
    cfg: &Config,
    variant: PlantVariant,
    load_cell: LoadCell,
    walk: Played<'_>,
    from_s: f64,
) -> Result<ClosedLoopMetrics, OfflineError> {
    Ok(metrics_of(
        cfg,
        &rows(cfg, variant, load_cell, walk)?,
        from_s,
    ))
}

/// Writes a closed-loop run as a trace for `benches/plot_closed_loop.py`.
pub fn write_trace(path: &Path, rows: &[ClosedLoopRow]) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "t_s,thigh_deg,wearer_knee_deg,knee_ref_deg,knee_plant_deg,damper_current_a,load_fraction,gait_state"
    )?;
    for r in rows {
        writeln!(
            w,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{}",
            r.t_s,
            r.thigh_deg,
            r.wearer_knee_deg,
            r.output.knee_ref_deg,
            r.knee_plant_deg,
            r.output.damper_current_a,
            r.load_fraction,
            r.output.gait_state as u8
        )?;
    }
    w.flush()
}

/// The `passive` law's current calibrated on a window in closed loop: the
/// one of 21 in `[i_min, i_max]` with the lowest RMSE against the wearer's
/// knee and no buckle (the lowest RMSE if every one buckles).
fn calibrate_passive(
    cfg: &Config,
    variant: PlantVariant,
    walk: Played<'_>,
) -> Result<f64, OfflineError> {
    let d = &cfg.damper;
    let mut best = (true, f64::INFINITY, d.passive_current_a);
    for k in 0..=20 {
        let i = d.i_min_a + (d.i_max_a - d.i_min_a) * f64::from(k) / 20.0;
        let mut c = cfg.clone();
        c.damper.law = DamperLaw::Passive;
        c.damper.passive_current_a = i;
        let m = score(&c, variant, LoadCell::Absent, walk, 0.0)?;
        let key = (m.buckles > 0, m.wearer_rmse_deg, i);
        if m.wearer_rmse_deg.is_finite() && (key.0, key.1) < (best.0, best.1) {
            best = key;
        }
    }
    Ok(best.2)
}

/// Currents the `fsm` calibration tries for its swing-flexion and
/// swing-extension damping, A: from the damper's off state to its top.
const FSM_CURRENTS_A: [f64; 6] = [0.1, 0.25, 0.5, 1.0, 1.5, 2.0];

/// The `fsm` law calibrated on a window in closed loop, as a prosthetist
/// sets a commercial knee on its wearer: the targets from the calibrated
/// knee reference's swing peak `P` (`knee_offset + Ak4`: flexion damping
/// above 0.8 P, extension damping below 0.3 P, where a knee braked at its
/// top speed stops within the rest of its range), and the two currents,
/// each of [`FSM_CURRENTS_A`], the pair with the lowest RMSE against the
/// wearer's knee and no buckle (the lowest RMSE if every pair buckles).
fn calibrate_fsm(
    cfg: &Config,
    variant: PlantVariant,
    walk: Played<'_>,
) -> Result<rorag_core::DamperConfig, OfflineError> {
    let peak = cfg.gait.knee_offset_deg + cfg.gait.knee_swing_extension();
    let mut base = cfg.clone();
    base.damper.law = DamperLaw::Fsm;
    base.damper.fsm_flexion_target_deg = 0.8 * peak;
    base.damper.fsm_extension_target_deg = 0.3 * peak;
    let mut best = (true, f64::INFINITY, base.damper.clone());
    for &flexion in &FSM_CURRENTS_A {
        for &extension in &FSM_CURRENTS_A {
            let mut c = base.clone();
            c.damper.fsm_flexion_current_a = flexion.min(c.damper.i_max_a);
            c.damper.fsm_extension_current_a = extension.min(c.damper.i_max_a);
            let m = score(&c, variant, LoadCell::Absent, walk, 0.0)?;
            if m.wearer_rmse_deg.is_finite()
                && (m.buckles > 0, m.wearer_rmse_deg) < (best.0, best.1)
            {
                best = (m.buckles > 0, m.wearer_rmse_deg, c.damper.clone());
            }
        }
    }
    Ok(best.2)
}

/// Every case on one walk file.
pub fn evaluate_walk(
    path: &Path,
    traces_dir: Option<&Path>,
    mut progress: impl FnMut(&str),
) -> Result<Vec<Case>, OfflineError> {
    let walk = rorag_formats::walk::load_csv(path)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let knee = walk
        .knee_deg
        .clone()
        .unwrap_or_else(|| vec![f64::NAN; walk.len()]);
    let n = walk.t_s.partition_point(|&t| t < CALIBRATION_S);
    let cal = calibrate(
        &CoreWalk {
            t_s: &walk.t_s[..n],
            thigh_deg: &walk.thigh_deg[..n],
            knee_deg: Some(&knee[..n]),
        },
        None,
    )
    .map_err(|source| OfflineError::Calibration {
        path: path.display().to_string(),
        source,
    })?;
    let base = cal.config();
    let dts: Vec<f64> = walk.t_s.windows(2).map(|w| w[1] - w[0]).collect();
    let rate_hz = 1.0 / rorag_analysis::signal::median(&dts).unwrap_or(0.005);
    let events = WalkEvents::beside(path)?;
    let mut cases = Vec::new();
    for variant in [PlantVariant::Bench, PlantVariant::Walk] {
        let mut cfg = base.clone();
        let window = Played {
            t_s: &walk.t_s[..n],
            thigh_deg: &walk.thigh_deg[..n],
            knee_deg: &knee[..n],
            contact: events.contact(),
        };
        cfg.damper.passive_current_a = calibrate_passive(&cfg, variant, window)?;
        let fsm = calibrate_fsm(&cfg, variant, window)?;
        cfg.damper.fsm_flexion_target_deg = fsm.fsm_flexion_target_deg;
        cfg.damper.fsm_extension_target_deg = fsm.fsm_extension_target_deg;
        cfg.damper.fsm_flexion_current_a = fsm.fsm_flexion_current_a;
        cfg.damper.fsm_extension_current_a = fsm.fsm_extension_current_a;
        // The recording at three cadences, then the real-life scenarios,
        // each with its contact from the walk's own events.
        let mut runs: Vec<Run> = Vec::new();
        for &cadence in &CADENCES {
            let w = warp(
                &walk.t_s,
                &walk.thigh_deg,
                &knee,
                &SpeedProfile::Constant(cadence),
                rate_hz,
            );
            let contact =
                contact_of_scenario(&events.heel_strikes_s, &events.toe_offs_s, &w.source_t_s);
            let from_s = CALIBRATION_S / cadence;
            runs.push(Run {
                name: format!("{cadence:.1}x"),
                t_s: w.t_s,
                thigh_deg: w.thigh_deg,
                knee_deg: w.knee_deg,
                contact,
                from_s,
            });
        }
        for b in super::scenarios::build(&walk) {
            let contact =
                contact_of_scenario(&events.heel_strikes_s, &events.toe_offs_s, &b.source_t_s);
            let sc = b.scenario;
            runs.push(Run {
                name: sc.name,
                t_s: sc.t_s,
                thigh_deg: sc.thigh_deg,
                knee_deg: sc.knee_deg,
                contact,
                from_s: b.from_s,
            });
        }
        for Run {
            name: run,
            t_s,
            thigh_deg,
            knee_deg,
            contact,
            from_s,
        } in &runs
        {
            progress(&format!(
                "{name} {} {run}",
                crate::closed_loop::variant_name(variant)
            ));
            let played = Played {
                t_s,
                thigh_deg,
                knee_deg,
                contact: if events.heel_strikes_s.is_empty() {
                    ContactTiming::FromThigh
                } else {
                    ContactTiming::PerRow(contact)
                },
            };
            let free_swing_peak_deg = metrics_of(
                &cfg,
                &rows(&free_swing(&cfg), variant, LoadCell::Fitted, played)?,
                *from_s,
            )
            .sound_stride_peak_flexion_deg;
            for law in DamperLaw::ALL {
                for load_cell in [true, false] {
                    if law != DamperLaw::Rorag && load_cell {
                        continue;
                    }
                    let mut c = cfg.clone();
                    c.damper.law = law;
                    let cell = if load_cell {
                        LoadCell::Fitted
                    } else {
                        LoadCell::Absent
                    };
                    let r = rows(&c, variant, cell, played)?;
                    if let Some(dir) = traces_dir.filter(|_| law == DamperLaw::Rorag && load_cell) {
                        let file = dir.join(format!(
                            "{name}_closed-loop_{}_{run}.csv",
                            crate::closed_loop::variant_name(variant)
                        ));
                        write_trace(&file, &r).map_err(|source| OfflineError::Write {
                            path: file.display().to_string(),
                            source,
                        })?;
                    }
                    cases.push(Case {
                        walk: name.clone(),
                        run: run.clone(),
                        variant,
                        law,
                        load_cell,
                        metrics: metrics_of(&c, &r, *from_s),
                        free_swing_peak_deg,
                    });
                }
            }
        }
    }
    Ok(cases)
}

/// The markdown section of the cases.
pub fn report(cases: &[Case]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Closed loop (docs/MODEL.md §8, §17)\n");
    let _ = writeln!(
        s,
        "Regenerate: `cargo run --release -p rorag-cli -- evaluate --plant --output BENCHMARKS.md`.\n\n\
         The controller and the simulated knee of `rorag-plant` in one process: the knee fed back is \
         the plant's. Every walk calibrated on its first {CALIBRATION_S} s, then played at 1x, 0.6x and 1.5x \
         of its cadence and as the real-life scenarios (`rorag evaluate`'s: a stop of 4 s, a start from standing, \
         cadence 1 -> 0.6 -> 1.5, thigh swing and offset drift; standing on both legs, half the weight on this one); contact from the walk's heel strikes and toe-offs (`<stem>_events.csv`, warped with the walk), else from the thigh's motion. `bench`: a fixed hip (the paper's thigh \
         simulator); `walk`: the hip moving and body weight on the foot in stance. `cell`: the samples \
         carry the plant's axial load. `passive`'s current and `fsm`'s two currents (its targets at 0.8 and 0.3 of the reference's swing peak) calibrated in closed loop on the same window. \
         Delay: `knee_plant` behind `knee_ref` (cross-correlation); RMSE against `knee_ref` (all, swing) \
         and the wearer's knee; swing peak of the plant (the wearer's; free: the plant's with the knee held in stance and no swing damping at all, over the strides that did not buckle: the most a damper can let it flex); impact: knee speed at the \
         extension stop; stance flexion under load and buckles (stance flexion beyond 25 deg, or a \
         loaded knee still flexing 0.3 s after loading); current reversals and coil energy per stride.\n"
    );
    let _ = writeln!(
        s,
        "| walk | run | plant | law | delay ms | RMSE ref deg | swing deg | RMSE wearer deg | swing peak deg (wearer) | free swing peak deg | impact deg/s | stance flex deg | buckles | reversals/stride | coil J/stride |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in cases {
        let m = &c.metrics;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}{} | {:.0} | {:.1} | {:.1} | {:.1} | {:.1} ({:.1}) | {:.1} | {:.0} | {:.1} | {} | {:.1} | {:.1} |",
            c.walk,
            c.run,
            crate::closed_loop::variant_name(c.variant),
            c.law.name(),
            if c.load_cell { " + cell" } else { "" },
            1e3 * m.delay_s,
            m.tracking_rmse_deg,
            m.swing_rmse_deg,
            m.wearer_rmse_deg,
            m.plant_peak_flexion_deg,
            m.wearer_peak_flexion_deg,
            c.free_swing_peak_deg,
            m.max_impact_deg_s,
            m.max_stance_flexion_deg,
            m.buckles,
            m.reversals_per_stride,
            m.coil_energy_per_stride_j,
        );
    }
    s
}
