//! `rorag replay`: a CSV walk with a config ([`crate::offline::walk_to_replay_csv`]),
//! the same closed on a simulated knee (`--plant`, [`crate::closed_loop`]),
//! or an MCAP recording with its own config
//! ([`crate::verify::recording_to_replay_csv`]).

use std::path::PathBuf;

use rorag_core::SyncMode;

use crate::error::OfflineError;
use crate::offline::walk_to_replay_csv;

/// `rorag replay`'s arguments.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Config TOML (as written by `rorag calibrate`); required for a CSV
    /// walk, refused for an MCAP recording (which carries its own).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Walk CSV, or a `rorag run` recording: then the core re-runs on its
    /// sensor stream, and every command it computes is first checked
    /// bit-identical to the recorded commands and digests. A recording is
    /// one `.mcap` file, the segments of one run in order (`--input` again
    /// for each), or a whole run by its path without a segment
    /// (`/var/lib/rorag/rorag-20250314T091502Z-3f9a1c2e-001`: every segment,
    /// in order; `rorag recordings list` names the runs).
    #[arg(long, required = true, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Output CSV (one row per input row).
    #[arg(long)]
    pub output: PathBuf,
    /// Synchronization mode (default: the config's, which defaults to the best available).
    #[arg(long, value_parser = parse_mode)]
    pub mode: Option<SyncMode>,
    /// Replay an MCAP recording that was cut short (crash, kill -9, full
    /// disk) up to where it stops; without it such a recording is refused
    /// (exit 1), so a partial replay is never taken for the whole run.
    #[arg(long)]
    pub accept_cut_short: bool,
    /// Close the loop on a simulated prosthetic knee (`bench`: a fixed hip,
    /// the paper's thigh simulator; `walk`: the hip moving and body weight
    /// on the foot in stance): the knee fed back is the plant's, and the
    /// output gains `knee_plant_deg,knee_plant_rate_deg_s`. CSV walks only.
    #[arg(long, value_parser = crate::closed_loop::parse_variant)]
    pub plant: Option<rorag_plant::PlantVariant>,
    /// With --plant: give the controller no axial load (thigh and knee
    /// only), as a knee without a load cell; by default the samples carry
    /// the plant's load (0 on the bench).
    #[arg(long, requires = "plant")]
    pub no_load_cell: bool,
}

/// The recording files `input` names: `None` for a CSV walk; else each
/// `.mcap` as given, and a path whose file name is a run id (no
/// `.mcap`) as every segment of that run in its directory.
fn resolve_recording(input: &[PathBuf]) -> Result<Option<Vec<PathBuf>>, OfflineError> {
    let mut files = Vec::new();
    let mut any = false;
    let mut other = None;
    for p in input {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
        if p.extension().is_some_and(|e| e == "mcap") {
            files.push(p.clone());
            any = true;
        } else if let Some(run_id) = name.filter(|n| rorag_record::naming::stem_of_run(n).is_some())
        {
            let dir = rorag_record::naming::dir_of(p);
            let stem = rorag_record::naming::stem_of_run(&run_id).unwrap_or_default();
            let run = rorag_record::naming::runs_in(&dir, &stem)
                .into_iter()
                .find(|r| r.id == run_id)
                .ok_or_else(|| {
                    OfflineError::Replay(format!(
                        "{}: no segment of run `{run_id}` in {}",
                        p.display(),
                        dir.display()
                    ))
                })?;
            files.extend(run.segments);
            any = true;
        } else {
            other.get_or_insert(p);
        }
    }
    match other {
        Some(p) if any => Err(OfflineError::Usage(format!(
            "{}: not a recording; give the segments of one recording, or one CSV walk",
            p.display()
        ))),
        _ => Ok(any.then_some(files)),
    }
}

fn parse_mode(s: &str) -> Result<SyncMode, String> {
    SyncMode::from_name(s).ok_or_else(|| {
        format!(
            "unknown mode `{s}`; one of: {}",
            SyncMode::ALL.map(|m| m.name()).join(", ")
        )
    })
}

/// `rorag replay`: a CSV walk with a config ([`walk_to_replay_csv`]), or
/// an MCAP recording with its own ([`crate::verify::recording_to_replay_csv`],
/// refused when cut short unless `accept_cut_short`).
pub fn replay_command(args: ReplayArgs) -> Result<(), OfflineError> {
    let ReplayArgs {
        config,
        input,
        output,
        mode,
        accept_cut_short,
        plant,
        no_load_cell,
    } = args;
    let inputs = resolve_recording(&input)?;
    let is_mcap = inputs.is_some();
    let csv_input = || -> Result<PathBuf, OfflineError> {
        match input.as_slice() {
            [one] => Ok(one.clone()),
            _ => Err(OfflineError::Usage(
                "a CSV walk is one --input; several are the segments of one recording (.mcap)"
                    .into(),
            )),
        }
    };
    if let Some(variant) = plant {
        let Some(config) = config.filter(|_| !is_mcap) else {
            return Err(OfflineError::Usage(
                "--plant closes the loop on a CSV walk with --config".into(),
            ));
        };
        let (summary, metrics, contact) = crate::closed_loop::walk_to_closed_loop_csv(
            &config,
            &csv_input()?,
            &output,
            mode,
            variant,
            if no_load_cell {
                rorag_analysis::closed_loop::LoadCell::Absent
            } else {
                rorag_analysis::closed_loop::LoadCell::Fitted
            },
        )?;
        eprintln!(
            "replayed {} rows in closed loop on the `{}` plant (contact from {contact}) -> {} ({} rejected samples)",
            summary.rows,
            crate::closed_loop::variant_name(variant),
            output.display(),
            summary.rejected
        );
        eprintln!("{}", crate::closed_loop::describe(&metrics));
        return Ok(());
    }
    let mut cut_short = None;
    let summary = match (is_mcap, config) {
        (true, None) if mode.is_none() => {
            let inputs = inputs.unwrap_or_default();
            let name = inputs
                .first()
                .map(|f| f.display().to_string())
                .unwrap_or_default();
            let fail = |e: String| OfflineError::Replay(format!("{name}: {e}"));
            // The reader stops at the first unreadable record and
            // says so: a file cut short, refused unless accepted.
            if inputs.len() > 1 {
                eprintln!("replaying {} segments: {name} ...", inputs.len());
            }
            let (summary, damage) =
                crate::verify::recording_to_replay_csv(&inputs, &output, accept_cut_short)
                    .map_err(fail)?;
            cut_short = damage;
            summary
        }
        (true, _) => {
            return Err(OfflineError::Usage(
                "an MCAP recording replays with its own recorded config and mode: drop --config/--mode".into(),
            ));
        }
        (false, Some(config)) => walk_to_replay_csv(&config, &csv_input()?, &output, mode)?,
        (false, None) => {
            return Err(OfflineError::Usage(
                "--config is required to replay a CSV walk".into(),
            ));
        }
    };
    eprintln!(
        "replayed {} rows -> {} ({} rejected samples, flagged in `status`)",
        summary.rows,
        output.display(),
        summary.rejected
    );
    if let Some(damage) = cut_short {
        eprintln!("warning: the recording was cut short ({damage}): replayed up to the cut");
    }
    Ok(())
}
