//! `rorag recordings list|verify|prune|export`: the runs of a recordings
//! directory (`[recorder] path`'s directory) as the daemon names them
//! (`rorag_record::naming`): what is there, whether a run replays bit for
//! bit, deleting the oldest to a budget (the daemon's own retention pass,
//! `rorag_record::retention`), and a run or part of it as CSV for a
//! clinician (the walk columns and the regenerated commands).
//!
//! A run is named by its id (`rorag-20250314T091502Z-3f9a1c2e-001`, the
//! first column of `list`) or by `latest`.

use std::io::Write;
use std::path::{Path, PathBuf};

use rorag_record::naming;
use rorag_record::retention::{self, Budget};

use crate::error::CliError;

/// `rorag recordings`' arguments.
#[derive(clap::Args, Debug)]
pub struct RecordingsArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: Action,
}

/// The `rorag recordings` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// List the runs of a directory: start (UTC), segments, size, duration, state.
    List(DirArgs),
    /// Replay a run and check every recorded command and digest bit for bit.
    Verify(RunArgs),
    /// Delete the oldest closed runs until the budget holds (never a run being written).
    Prune(PruneArgs),
    /// Write a run (or a time range of it) as CSV: the walk columns and the regenerated commands.
    Export(ExportArgs),
}

/// A recordings directory.
#[derive(clap::Args, Debug)]
pub struct DirArgs {
    /// The directory (`[recorder] path`'s, e.g. /var/lib/rorag).
    #[arg(long)]
    pub dir: PathBuf,
    /// Only the runs of this stem (`[recorder] path`'s file stem; default: every stem).
    #[arg(long)]
    pub stem: Option<String>,
}

/// One run of a directory.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The directory.
    #[arg(long)]
    pub dir: PathBuf,
    /// The run id (`list`'s first column) or `latest`.
    pub run: String,
}

/// `prune`'s arguments.
#[derive(clap::Args, Debug)]
pub struct PruneArgs {
    /// The directory and stem.
    #[command(flatten)]
    pub dir: DirArgs,
    /// The most bytes the runs of a stem may take together (0: no limit).
    #[arg(long, default_value_t = 0)]
    pub max_total_bytes: u64,
    /// The least free space to keep on the file system, bytes (0: none).
    #[arg(long, default_value_t = 0)]
    pub min_free_bytes: u64,
    /// Say what would be deleted; delete nothing.
    #[arg(long)]
    pub dry_run: bool,
}

/// `export`'s arguments.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The directory and run.
    #[command(flatten)]
    pub run: RunArgs,
    /// The CSV to write (refused if it exists).
    #[arg(long)]
    pub output: PathBuf,
    /// From this many seconds after the run's first sample.
    #[arg(long)]
    pub from_s: Option<f64>,
    /// Up to this many seconds after the run's first sample.
    #[arg(long)]
    pub to_s: Option<f64>,
}

/// `rorag recordings ...`.
pub fn recordings_command(args: RecordingsArgs) -> Result<(), CliError> {
    match args.action {
        Action::List(a) => list(&a),
        Action::Verify(a) => verify(&a),
        Action::Prune(a) => prune(&a),
        Action::Export(a) => export(&a),
    }
}

fn readable_dir(dir: &Path) -> Result<(), CliError> {
    match std::fs::read_dir(dir) {
        Ok(_) => Ok(()),
        Err(e) => Err(CliError::Failed(format!(
            "cannot read the directory {}: {e}",
            dir.display()
        ))),
    }
}

/// The stems to look at.
fn stems(dir: &Path, stem: Option<&str>) -> Vec<String> {
    match stem {
        Some(s) => vec![s.to_string()],
        None => naming::stems_in(dir),
    }
}

/// `YYYY-mm-dd HH:MM:SS` of a run id's UTC stamp.
fn start_of(run_id: &str) -> String {
    let stamp = run_id.rsplit('-').nth(2).unwrap_or("");
    if stamp.len() != 16 {
        return "?".into();
    }
    format!(
        "{}-{}-{} {}:{}:{}",
        &stamp[0..4],
        &stamp[4..6],
        &stamp[6..8],
        &stamp[9..11],
        &stamp[11..13],
        &stamp[13..15]
    )
}

/// Whether another process holds one of `files` locked (being written).
fn being_written(files: &[PathBuf]) -> bool {
    files.iter().any(|f| {
        std::fs::File::open(f)
            .map(|file| file.try_lock_shared().is_err())
            .unwrap_or(false)
    })
}

/// `list`: one line per run.
fn list(a: &DirArgs) -> Result<(), CliError> {
    readable_dir(&a.dir)?;
    let mut out = std::io::stdout().lock();
    let mut any = false;
    let w = |e: std::io::Error| CliError::Failed(format!("cannot write the list: {e}"));
    writeln!(
        out,
        "{:<44} {:<19} {:>8} {:>10} {:>10}  state",
        "run", "start (UTC)", "segments", "MB", "duration"
    )
    .map_err(w)?;
    for stem in stems(&a.dir, a.stem.as_deref()) {
        let files = retention::run_files(&a.dir, &stem);
        for run in naming::runs_in(&a.dir, &stem) {
            any = true;
            let all = files
                .iter()
                .find(|r| r.id == run.id)
                .map(|r| (r.bytes, r.files.clone()))
                .unwrap_or_default();
            let span = run
                .segments
                .iter()
                .map(|f| rorag_record::reader::summary_statistics(f))
                .collect::<Option<Vec<_>>>()
                .and_then(|stats| {
                    let first = stats.iter().map(|s| s.1).min()?;
                    let last = stats.iter().map(|s| s.2).max()?;
                    Some(last.saturating_sub(first) as f64 * 1e-9)
                });
            let recovered = run
                .segments
                .iter()
                .any(|f| f.to_string_lossy().ends_with(naming::RECOVERED_SUFFIX));
            let state = if being_written(&all.1) {
                "being written"
            } else if !run.unfinished.is_empty() {
                "unfinished (the daemon completes it at its next start; or `rorag recover`)"
            } else if recovered {
                "recovered (after a crash)"
            } else {
                "complete"
            };
            writeln!(
                out,
                "{:<44} {:<19} {:>8} {:>10.1} {:>10}  {state}",
                run.id,
                start_of(&run.id),
                run.segments.len(),
                all.0 as f64 / 1e6,
                span.map_or("?".to_string(), |s| format!("{s:.0} s")),
            )
            .map_err(w)?;
        }
    }
    if !any {
        eprintln!("no recordings in {}", a.dir.display());
    }
    Ok(())
}

/// The segments of run `run` of `dir` (`latest`: the newest run of any stem).
pub fn run_segments(dir: &Path, run: &str) -> Result<Vec<PathBuf>, CliError> {
    readable_dir(dir)?;
    let found = if run == "latest" {
        naming::stems_in(dir)
            .iter()
            .flat_map(|stem| naming::runs_in(dir, stem))
            .max_by(|a, b| start_key(&a.id).cmp(&start_key(&b.id)))
    } else {
        let stem = naming::stem_of_run(run).ok_or_else(|| {
            CliError::Usage(format!(
                "`{run}` is not a run id (`<stem>-<YYYYmmddTHHMMSSZ>-<boot>-<NNN>`, the first \
                 column of `rorag recordings list`) nor `latest`"
            ))
        })?;
        naming::runs_in(dir, &stem)
            .into_iter()
            .find(|r| r.id == run)
    };
    let run_found =
        found.ok_or_else(|| CliError::Failed(format!("no run `{run}` in {}", dir.display())))?;
    if let Some(f) = run_found.unfinished.first() {
        eprintln!(
            "warning: {} was never finished (a crash); reading what it holds",
            f.display()
        );
    }
    Ok(run_found.segments)
}

/// A run id's start, boot and counter: what orders runs of different stems.
fn start_key(run_id: &str) -> String {
    run_id
        .rsplitn(4, '-')
        .take(3)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect()
}

/// `verify`: as `rorag verify-recording` on every segment of the run.
fn verify(a: &RunArgs) -> Result<(), CliError> {
    let files = run_segments(&a.dir, &a.run)?;
    eprintln!("verifying {} segment(s) of {}", files.len(), a.run);
    crate::verify::verify_recording_command(crate::verify::VerifyRecordingArgs { input: files })
}

/// `prune`: the retention pass, by hand.
fn prune(a: &PruneArgs) -> Result<(), CliError> {
    readable_dir(&a.dir.dir)?;
    let budget = Budget {
        max_total_bytes: a.max_total_bytes,
        min_free_bytes: a.min_free_bytes,
    };
    if !budget.is_set() {
        return Err(CliError::Usage(
            "give --max-total-bytes and/or --min-free-bytes (a budget of no limits deletes nothing)"
                .into(),
        ));
    }
    let mut unmet = false;
    for stem in stems(&a.dir.dir, a.dir.stem.as_deref()) {
        let pass = retention::enforce(&a.dir.dir, &stem, &budget, &[], a.dry_run)
            .map_err(|e| CliError::Failed(e.to_string()))?;
        for d in &pass.deleted {
            println!(
                "{} {} ({} files, {:.1} MB)",
                if a.dry_run { "would delete" } else { "deleted" },
                d.run_id,
                d.files.len(),
                d.bytes as f64 / 1e6
            );
        }
        for (f, e) in &pass.failures {
            eprintln!("cannot delete {}: {e}", f.display());
        }
        eprintln!(
            "{stem}: {:.1} MB of runs left{}{}",
            pass.total_bytes as f64 / 1e6,
            if budget.min_free_bytes > 0 {
                format!(", {:.1} MB free", pass.free_bytes as f64 / 1e6)
            } else {
                String::new()
            },
            if pass.met {
                ""
            } else {
                "; the budget still does not hold: only runs being written are left"
            }
        );
        unmet |= !pass.met;
    }
    if unmet && !a.dry_run {
        return Err(CliError::Failed("the budget does not hold".into()));
    }
    Ok(())
}

/// The CSV columns of `export`: the walk CSV's, then the replayed outputs.
pub const EXPORT_COLUMNS: &str = "t_s,thigh_deg,knee_deg,axial_load_n,thigh_ref_deg,knee_ref_deg,\
damper_current_a,omega_rad_s,thigh_filtered_deg,phase_a,phase_b,status,gait_state,gait_phase";

/// A cell of a measured value: empty when not finite (the walk CSV's "not
/// measured" / "no load cell").
fn measured(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else {
        String::new()
    }
}

/// `export`: the run replayed and proved (every recorded command and
/// digest), then one row per answered sample in the range.
fn export(a: &ExportArgs) -> Result<(), CliError> {
    if a.output.exists() {
        return Err(CliError::Usage(format!(
            "{} exists; give a new file",
            a.output.display()
        )));
    }
    if let (Some(f), Some(t)) = (a.from_s, a.to_s)
        && !(f <= t)
    {
        return Err(CliError::Usage(format!("--from-s {f} is after --to-s {t}")));
    }
    let files = run_segments(&a.run.dir, &a.run.run)?;
    let bytes: u64 = files
        .iter()
        .map(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
        .sum();
    eprintln!(
        "reading and replaying {} segment(s), {:.1} MB ...",
        files.len(),
        bytes as f64 / 1e6
    );
    // Written beside the output as the run is replayed (bounded memory),
    // and put in place only once every command and digest is proved.
    let partial = crate::verify::partial_path(&a.output);
    // A hard link never replaces a file that appeared meanwhile; where the
    // file system has none (FAT on a USB stick), a rename once it is
    // still absent.
    let result = export_into(a, &files, &partial).and_then(|(rows, v)| {
        std::fs::hard_link(&partial, &a.output)
            .or_else(|e| {
                if a.output.exists() {
                    Err(e)
                } else {
                    std::fs::rename(&partial, &a.output)
                }
            })
            .map(|()| (rows, v))
            .map_err(|e| CliError::Failed(format!("{}: {e}", a.output.display())))
    });
    let _ = std::fs::remove_file(&partial);
    let (rows, v) = result?;
    eprintln!(
        "exported {rows} rows of {} -> {} (every command regenerated and proved: {} recorded \
         commands, {} digests)",
        a.run.run,
        a.output.display(),
        v.compared,
        v.digests
    );
    Ok(())
}

/// The export's rows into `path` as the run replays; the rows written and
/// the verification (an error when the replay differs).
fn export_into(
    a: &ExportArgs,
    files: &[PathBuf],
    path: &Path,
) -> Result<(usize, crate::verify::Verification), CliError> {
    let werr = |e: std::io::Error| format!("{}: {e}", path.display());
    let file = std::fs::File::create_new(path).map_err(|e| CliError::Failed(werr(e)))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "{EXPORT_COLUMNS}").map_err(|e| CliError::Failed(werr(e)))?;
    let mut rows = 0usize;
    let mut t0 = None;
    let (v, _) = crate::verify_stream::replay_stream(files, &mut |r, sample| {
        let Some(s) = sample else {
            return Ok(());
        };
        // The first sample with a command: the first not dropped (the
        // loop answers every sample of its own layout).
        let t0 = *t0.get_or_insert(s.t_ns);
        let t_s = rorag_core::time::ns_to_seconds(s.t_ns.saturating_sub(t0));
        if a.from_s.is_some_and(|f| t_s < f) || a.to_s.is_some_and(|t| t_s > t) {
            return Ok(());
        }
        export_row(&mut out, t_s, s, &r.command).map_err(werr)?;
        rows += 1;
        if rows.is_multiple_of(1_000_000) {
            eprintln!("  {rows} rows ...");
        }
        Ok(())
    })
    .map_err(|e| CliError::Failed(e.to_string()))?;
    if !v.identical() {
        return Err(CliError::Failed(format!(
            "{}: the replay differs from the recording ({} commands, {} digests differ; \
             `rorag recordings verify` says where); nothing exported",
            a.run.run, v.mismatches, v.digest_mismatches
        )));
    }
    out.flush().map_err(|e| CliError::Failed(werr(e)))?;
    Ok((rows, v))
}

/// One exported row: the sample as measured, the command it got.
fn export_row(
    out: &mut impl Write,
    t_s: f64,
    s: &rorag_record::messages::SensorMsg,
    c: &rorag_protocol::Command,
) -> std::io::Result<()> {
    let knee = if s.flags & rorag_protocol::SENSOR_FLAG_NO_KNEE != 0 {
        f64::NAN
    } else {
        s.knee_deg
    };
    writeln!(
        out,
        "{t_s:?},{},{},{},{:?},{:?},{:?},{:?},{:?},{},{},{},{},{:?}",
        measured(s.thigh_deg),
        measured(knee),
        measured(s.axial_load_n),
        c.thigh_ref_deg,
        c.knee_ref_deg,
        c.damper_current_a,
        c.omega_rad_s,
        c.thigh_filtered_deg,
        c.phase_a,
        c.phase_b,
        c.status,
        c.gait_state,
        c.gait_phase
    )
}
