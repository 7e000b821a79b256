//! Accuracy evaluation (MODEL.md §8) of every synchronization mode on a
//! set of walks and their time-warped (speed-changing) versions: what
//! `rorag evaluate` prints and `BENCHMARKS.md` records; the real-life
//! scenarios (stops, starts, cadence sweep, drift) are in [`scenarios`].

pub mod closed_loop;
mod scenario_report;
pub mod scenarios;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rorag_analysis::calibrate::calibrate;
use rorag_analysis::metrics::{
    CycleMetrics, KneeMetrics, WARMUP_CYCLES, cycle_metrics, knee_metrics,
};
use rorag_analysis::warp::{SpeedProfile, warp};
use rorag_core::{Generator, SyncMode};

use crate::offline::OfflineError;
use rorag_formats::walk::{Walk, load_csv};

/// `rorag evaluate`'s arguments.
#[derive(clap::Args, Debug)]
pub struct EvaluateArgs {
    /// Directory of walk CSVs (default: $RORAG_DATA_DIR, else ../shared/data);
    /// `<stem>_events.csv` beside a walk gives its heel strikes (gait phase).
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
    /// Also write the report into this markdown file (its `accuracy` and
    /// `scenarios` sections).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Write the default mode's run on every walk variant and scenario as
    /// CSV here (`benches/plot_accuracy.py` turns them into PNGs).
    #[arg(long)]
    pub traces_dir: Option<PathBuf>,
    /// Skip the real-life scenarios (speed variants only).
    #[arg(long)]
    pub no_scenarios: bool,
    /// Also close the loop on the simulated knee (every walk, both plant
    /// variants, every damper law, 1x, 0.6x and 1.5x cadence): the
    /// `closed_loop` section.
    #[arg(long)]
    pub plant: bool,
}

/// `rorag evaluate`: every mode on every walk of the data directory and its
/// speed variants ([`evaluate_dir`], [`report`]), then the real-life
/// scenarios ([`scenarios`]), printed, and with `output` written into those
/// two sections of the markdown file; progress on stderr.
pub fn evaluate_command(args: EvaluateArgs) -> Result<(), OfflineError> {
    let EvaluateArgs {
        data_dir,
        output,
        traces_dir,
        no_scenarios,
        plant,
    } = args;
    let dir = data_dir.unwrap_or_else(|| {
        std::env::var_os("RORAG_DATA_DIR")
            .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from)
    });
    if let Some(d) = &traces_dir {
        std::fs::create_dir_all(d).map_err(|source| OfflineError::Write {
            path: d.display().to_string(),
            source,
        })?;
    }
    let results = evaluate_dir(&dir, &SyncMode::ALL, traces_dir.as_deref(), |step| {
        eprintln!("evaluating {step}")
    })?;
    let table = report(&results);
    print!("{table}");
    let mut sections = vec![("accuracy", table)];
    if !no_scenarios {
        let results = scenarios::evaluate_scenarios_dir(
            &dir,
            &SyncMode::ALL,
            traces_dir.as_deref(),
            |step| eprintln!("evaluating scenario {step}"),
        )?;
        let text = scenarios::report(&results);
        print!("\n{text}");
        sections.push(("scenarios", text));
    }
    if plant {
        let mut cases = Vec::new();
        for path in walk_files(&dir).map_err(|e| OfflineError::Replay(e.to_string()))? {
            cases.extend(closed_loop::evaluate_walk(
                &path,
                traces_dir.as_deref(),
                |step| eprintln!("closing the loop on {step}"),
            )?);
        }
        let text = closed_loop::report(&cases);
        print!("\n{text}");
        sections.push(("closed_loop", text));
    }
    if let Some(path) = output {
        // Only our sections: the latency benches own theirs.
        for (name, body) in &sections {
            crate::report::update_section(&path, name, body).map_err(|source| {
                OfflineError::Write {
                    path: path.display().to_string(),
                    source,
                }
            })?;
        }
    }
    Ok(())
}

/// Seconds of each walk used for calibration; metrics use the rest.
pub const CALIBRATION_S: f64 = 15.0;
/// Largest delay searched when removing the knee lag, seconds.
pub const MAX_LAG_S: f64 = 0.3;
/// Target of the default mode's cycle ratio (cycle RMSE / previous-cycle
/// baseline) on a speed-changing walk (`docs/MODEL.md` §8): at most half
/// the error of repeating the last stride.
pub const RATIO_TARGET_SPEED_CHANGING: f64 = 0.5;
/// Target of the default mode's cycle ratio at constant speed (`docs/MODEL.md`
/// §8), where repeating the last stride is already a good guess.
pub const RATIO_TARGET_CONSTANT: f64 = 0.7;

/// One speed variant of a walk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    /// Short name in tables.
    pub name: &'static str,
    /// The playback profile.
    pub profile: SpeedProfile,
}

/// The variants every walk is evaluated on: as recorded, slowing down,
/// speeding up, and a step. Changes start after the calibration window.
pub fn variants() -> [Variant; 4] {
    [
        Variant {
            name: "constant",
            profile: SpeedProfile::Constant(1.0),
        },
        Variant {
            name: "slow-down",
            profile: SpeedProfile::Ramp {
                from: 1.0,
                to: 0.8,
                start_s: 20.0,
                end_s: 40.0,
            },
        },
        Variant {
            name: "speed-up",
            profile: SpeedProfile::Ramp {
                from: 1.0,
                to: 1.25,
                start_s: 20.0,
                end_s: 40.0,
            },
        },
        Variant {
            name: "step",
            profile: SpeedProfile::Step {
                before: 1.0,
                after: 1.15,
                at_s: 25.0,
            },
        },
    ]
}

/// Result of one mode on one walk variant.
#[derive(Clone, Debug)]
pub struct ModeResult {
    /// The mode.
    pub mode: SyncMode,
    /// Cycle-time metrics.
    pub cycles: CycleMetrics,
    /// Knee metrics of the configured shape (None without a knee column).
    pub knee: Option<KneeMetrics>,
    /// Knee metrics of the paper's shape (eq. 7) with the same timing.
    pub knee_paper: Option<KneeMetrics>,
    /// Thigh reference per sample, degrees.
    pub thigh_ref_deg: Vec<f64>,
    /// Knee reference per sample (configured shape), degrees.
    pub knee_ref_deg: Vec<f64>,
    /// Knee reference per sample (paper shape), degrees.
    pub knee_ref_paper_deg: Vec<f64>,
}

/// Results on one walk variant.
#[derive(Clone, Debug)]
pub struct WalkResult {
    /// Walk file stem.
    pub walk: String,
    /// Variant name.
    pub variant: &'static str,
    /// Per mode.
    pub modes: Vec<ModeResult>,
}

/// Evaluates `modes` on a walk (already warped): calibrate on the first
/// [`CALIBRATION_S`], run each mode over the whole walk, score the rest.
pub fn evaluate_walk(
    walk: &Walk,
    modes: &[SyncMode],
) -> Result<Vec<ModeResult>, rorag_analysis::calibrate::CalibrationError> {
    let cal = calibrate(&walk.window(0.0, CALIBRATION_S).as_core(), None)?;
    let base = cal.config();
    let mut out = Vec::new();
    for &mode in modes {
        let mut cfg = base.clone();
        cfg.sync.mode = mode;
        let Ok(mut g) = Generator::new(&cfg) else {
            continue;
        };
        let outputs = rorag_analysis::replay::process_rows(
            &mut g,
            &walk.t_s,
            &walk.thigh_deg,
            walk.knee_deg.as_deref(),
        );
        let thigh_ref: Vec<f64> = outputs.iter().map(|o| o.thigh_ref_deg).collect();
        let cycles = cycle_metrics(
            &walk.t_s,
            &walk.thigh_deg,
            &thigh_ref,
            CALIBRATION_S,
            WARMUP_CYCLES,
        );
        let knee_of = |outputs: &[rorag_core::Output]| {
            let knee_ref: Vec<f64> = outputs.iter().map(|o| o.knee_ref_deg).collect();
            walk.knee_deg
                .as_ref()
                .and_then(|k| knee_metrics(&walk.t_s, k, &knee_ref, CALIBRATION_S, MAX_LAG_S))
        };
        let knee = knee_of(&outputs);
        let paper_outputs = if cfg.knee.shape == rorag_core::KneeShapeKind::Paper {
            outputs.clone()
        } else {
            cfg.knee.shape = rorag_core::KneeShapeKind::Paper;
            Generator::new(&cfg).map_or_else(
                |_| Vec::new(),
                |mut g| {
                    rorag_analysis::replay::process_rows(
                        &mut g,
                        &walk.t_s,
                        &walk.thigh_deg,
                        walk.knee_deg.as_deref(),
                    )
                },
            )
        };
        out.push(ModeResult {
            mode,
            cycles,
            knee,
            knee_paper: knee_of(&paper_outputs),
            thigh_ref_deg: thigh_ref,
            knee_ref_deg: outputs.iter().map(|o| o.knee_ref_deg).collect(),
            knee_ref_paper_deg: paper_outputs.iter().map(|o| o.knee_ref_deg).collect(),
        });
    }
    Ok(out)
}

/// Applies a speed variant, resampling at the walk's own median rate.
pub fn apply_variant(walk: &Walk, v: &Variant) -> Walk {
    if v.profile == SpeedProfile::Constant(1.0) {
        return walk.clone();
    }
    let dts: Vec<f64> = walk.t_s.windows(2).map(|w| w[1] - w[0]).collect();
    let dt = rorag_analysis::signal::median(&dts).unwrap_or(0.005);
    let w = warp(
        &walk.t_s,
        &walk.thigh_deg,
        walk.knee_deg.as_deref().unwrap_or(&[]),
        &v.profile,
        1.0 / dt,
    );
    Walk {
        t_s: w.t_s,
        thigh_deg: w.thigh_deg,
        knee_deg: walk.knee_deg.as_ref().map(|_| w.knee_deg),
        axial_load_n: walk.axial_load_at_times(&w.source_t_s),
    }
}

/// The walks of a data directory (`*_right.csv`, sorted).
pub fn walk_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "csv")
                && !p.to_string_lossy().ends_with("_events.csv")
        })
        .collect();
    files.sort();
    Ok(files)
}

/// Evaluates every walk of `dir` in every variant; `progress` is told each step.
pub fn evaluate_dir(
    dir: &Path,
    modes: &[SyncMode],
    traces_dir: Option<&Path>,
    mut progress: impl FnMut(&str),
) -> Result<Vec<WalkResult>, OfflineError> {
    let files = walk_files(dir).map_err(|source| {
        OfflineError::Walk(rorag_formats::walk::WalkError::Io {
            path: dir.into(),
            source,
        })
    })?;
    if files.is_empty() {
        return Err(OfflineError::Usage(format!(
            "{}: no walk CSV files",
            dir.display()
        )));
    }
    let mut results = Vec::new();
    for f in &files {
        let walk = load_csv(f)?;
        let stem = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        for v in variants() {
            progress(&format!("{stem} / {}", v.name));
            let warped = apply_variant(&walk, &v);
            let modes =
                evaluate_walk(&warped, modes).map_err(|source| OfflineError::Calibration {
                    path: f.display().to_string(),
                    source,
                })?;
            if let (Some(dir), Some(m)) = (
                traces_dir,
                modes.iter().find(|m| m.mode == SyncMode::default()),
            ) {
                let path = dir.join(format!("{stem}_{}.csv", v.name));
                write_trace(&path, &warped, m).map_err(|source| OfflineError::Write {
                    path: path.display().to_string(),
                    source,
                })?;
            }
            results.push(WalkResult {
                walk: stem.clone(),
                variant: v.name,
                modes,
            });
        }
    }
    Ok(results)
}

/// Writes one evaluated run as CSV for plotting:
/// `t_s,thigh_deg,knee_deg,thigh_ref_deg,knee_ref_deg,knee_ref_paper_deg`.
pub fn write_trace(path: &Path, walk: &Walk, m: &ModeResult) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "t_s,thigh_deg,knee_deg,thigh_ref_deg,knee_ref_deg,knee_ref_paper_deg"
    )?;
    let nan = f64::NAN;
    for i in 0..walk.len() {
        let knee = walk.knee_deg.as_ref().map_or(nan, |k| k[i]);
        let at = |v: &[f64]| v.get(i).copied().unwrap_or(nan);
        writeln!(
            w,
            "{:?},{:?},{:?},{:?},{:?},{:?}",
            walk.t_s[i],
            walk.thigh_deg[i],
            knee,
            at(&m.thigh_ref_deg),
            at(&m.knee_ref_deg),
            at(&m.knee_ref_paper_deg)
        )?;
    }
    w.flush()
}

/// The accuracy section of `BENCHMARKS.md`: how it was made, a summary of
/// the default mode against its targets, and the full table.
pub fn report(results: &[WalkResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Synchronization accuracy (MODEL.md §8)\n");
    let _ = writeln!(
        s,
        "Regenerate: `cargo run --release -p rorag-cli -- evaluate --output BENCHMARKS.md`.\n\n\
         Every walk of `$RORAG_DATA_DIR` as recorded and time-warped (slow-down: rate 1 -> 0.8 over 20-40 s; \
         speed-up: 1 -> 1.25 over 20-40 s; step: 1 -> 1.15 at 25 s). Calibration on the first {CALIBRATION_S} s, \
         every mode run on the whole walk, metrics on the rest after {WARMUP_CYCLES} warm-up cycles. \
         Cycle errors: reference cycle time minus wearer cycle time at the robust mid-level events; \
         baseline: the wearer's previous cycle time (`T[i-1] - T[i]`); ratio = RMSE / baseline RMSE; \
         lost: wearer cycles with no reference cycle within half a cycle. Knee errors after removing the \
         constant delay (lag, positive = reference late) found by cross-correlation within +-{MAX_LAG_S} s.\n\n\
         Data: NONAN GaitPrint (Wiles et al., Sci Data 10:867, 2023) and Fukuchi, Fukuchi & Duarte \
         (PeerJ 6:e4640, 2018), subject WBDS01.\n"
    );
    let default = SyncMode::default();
    let _ = writeln!(
        s,
        "### Default mode (`{}`) against the targets\n",
        default.name()
    );
    let _ = writeln!(
        s,
        "| walk | speed | ratio | target | lost | lag ms (<= 40) | knee RMSE deg (<= 3) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in results {
        if let Some(m) = r.modes.iter().find(|m| m.mode == default) {
            let c = &m.cycles;
            let ratio = c.reference.rmse / c.baseline.rmse;
            let target = if r.variant == "constant" {
                RATIO_TARGET_CONSTANT
            } else {
                RATIO_TARGET_SPEED_CHANGING
            };
            let (lag, knee) = m
                .knee
                .map_or((f64::NAN, f64::NAN), |k| (1e3 * k.lag_s, k.rmse_deg));
            let mark = |ok: bool| if ok { "" } else { " (missed)" };
            let _ = writeln!(
                s,
                "| {} | {} | {:.2}{} | <= {:.1} | {}{} | {:.0}{} | {:.1}{} |",
                r.walk,
                r.variant,
                ratio,
                mark(ratio <= target),
                target,
                c.lost_cycles,
                mark(c.lost_cycles == 0),
                lag,
                mark(lag.abs() <= 40.0),
                knee,
                mark(knee <= 3.0)
            );
        }
    }
    let _ = writeln!(s, "\n### Every mode\n");
    s.push_str(&markdown(results));
    s
}

/// A markdown table of the results.
pub fn markdown(results: &[WalkResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| walk | speed | mode | cycle RMSE s | cycle max s | cycle cum. s | baseline RMSE s | ratio | lost | knee RMSE deg | knee max deg | knee rel % | lag ms | paper-shape knee RMSE deg | lag ms |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        for m in &r.modes {
            let c = &m.cycles;
            let ratio = if c.baseline.rmse > 0.0 {
                c.reference.rmse / c.baseline.rmse
            } else {
                f64::NAN
            };
            let (kr, km, kp, lag) = m
                .knee
                .map_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN), |k| {
                    (k.rmse_deg, k.max_abs_deg, k.max_relative_pct, 1e3 * k.lag_s)
                });
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} | {:.3} | {:.3} | {:.4} | {:.2} | {}/{} | {:.2} | {:.2} | {:.1} | {:.0} | {:.2} | {:.0} |",
                r.walk,
                r.variant,
                m.mode.name(),
                c.reference.rmse,
                c.reference.max_abs,
                c.reference.cumulative,
                c.baseline.rmse,
                ratio,
                c.lost_cycles,
                c.wearer_cycles,
                kr,
                km,
                kp,
                lag,
                m.knee_paper.map_or(f64::NAN, |k| k.rmse_deg),
                m.knee_paper.map_or(f64::NAN, |k| 1e3 * k.lag_s)
            );
        }
    }
    s
}
