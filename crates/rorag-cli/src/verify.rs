//! `rorag verify-recording` and `rorag replay --input run.mcap`: the
//! recording's steps ([`rorag_record::steps::inputs`]) are fed, in step
//! order, to a fresh [`ControlLoop`] built from the recording's
//! `config/core_toml` metadata — the same methods the live loop calls — and
//! every command it computes is compared with the one recorded at that
//! step, field by field on the bit patterns (NaN equals NaN).
//!
//! A default recording holds the commands of every 40th step only (and
//! every timeout) and SHA-256 digests of every command per block of 1000
//! steps ([`rorag_record::digest`]): the replay computes every command, so
//! the recorded ones are compared bit for bit and every block's commands
//! are hashed and compared with its digest; a differing block names its
//! step range. A full-rate recording is compared command by command (and
//! against its digests too).
//!
//! Step numbers missing from the recording are records the recorder
//! dropped: the loop skips them too and they are counted (`dropped_steps`);
//! a dropped *sample* changes the generator's history, so the commands
//! after it may differ, and that is reported as it is.

use std::collections::BTreeMap;
use std::path::PathBuf;

use rorag_core::{Generator, Output};
use rorag_protocol::{ACK_APPLIED, Command};
use rorag_record::steps::{self, StepInput};
use rorag_record::{Recording, RecordingError};

use rorag_daemon::control::ControlLoop;

use crate::error::CliError;

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// The recording could not be read.
    #[error(transparent)]
    Read(#[from] RecordingError),
    /// The recorded core configuration does not parse or is invalid.
    #[error("recorded core config: {0}")]
    Config(String),
    /// A parameter request had another outcome in replay.
    #[error(
        "parameter request {request_id} at step {step}: recorded result {recorded}, replay result {replayed}"
    )]
    ParamsDiffer {
        /// The request id.
        request_id: u64,
        /// Its step.
        step: u64,
        /// Recorded `ACK_*` result.
        recorded: u32,
        /// Replayed `ACK_*` result.
        replayed: u32,
    },
    /// The replayed commands of a digest block hash otherwise.
    #[error(
        "replay differs from the recorded command digests in {mismatches} of {digests} blocks \
         (first: the commands of steps {first_step}..={last_step})"
    )]
    DigestMismatch {
        /// Blocks whose digest differs.
        mismatches: usize,
        /// Blocks compared.
        digests: usize,
        /// The first differing block's first step.
        first_step: u64,
        /// Its last step.
        last_step: u64,
    },
    /// The replay differs from the recorded commands.
    #[error(
        "replay differs from the recorded commands at {mismatches} of {compared} steps (first: step {first:?})"
    )]
    Mismatch {
        /// Differing commands.
        mismatches: usize,
        /// Commands compared.
        compared: usize,
        /// First differing step.
        first: Option<u64>,
    },
}

/// Result of [`verify`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Verification {
    /// Steps replayed (samples and timeouts).
    pub steps: usize,
    /// Commands compared.
    pub compared: usize,
    /// Commands whose replayed value differs in any bit.
    pub mismatches: usize,
    /// Replayed steps with no recorded command (recorder drops, lost tail).
    pub missing: usize,
    /// Step numbers absent from the recording (records the recorder dropped).
    pub dropped_steps: u64,
    /// First differing step.
    pub first_mismatch_step: Option<u64>,
    /// Digest blocks compared.
    pub digests: usize,
    /// Commands the compared digests cover.
    pub digested_commands: usize,
    /// Digest blocks whose replayed commands hash otherwise (or are fewer
    /// or more).
    pub digest_mismatches: usize,
    /// The first such block's step range.
    pub first_digest_mismatch: Option<(u64, u64)>,
    /// Replayed commands that no digest covers (a file cut short loses the
    /// open block; a recording made before digests has none).
    pub undigested: usize,
}

impl Verification {
    /// Whether every check passed: no recorded command and no digest differs.
    pub fn identical(&self) -> bool {
        self.mismatches == 0 && self.digest_mismatches == 0
    }
}

/// One replayed step: its number, the command, and the core output behind it.
#[derive(Debug, Clone, Copy)]
pub struct ReplayedStep {
    /// Step number.
    pub step: u64,
    /// The command the loop computed.
    pub command: Command,
    /// Whether the step answered a sample (else a timeout).
    pub sample: bool,
}

fn control_loop(rec: &Recording) -> Result<ControlLoop, VerifyError> {
    control_loop_of(&rec.core_toml)
}

/// A fresh control loop of a recording's `core_toml`, as the replay runs it.
pub(crate) fn control_loop_of(core_toml: &str) -> Result<ControlLoop, VerifyError> {
    let core: rorag_core::Config = toml::from_str(core_toml)
        .map_err(|e| VerifyError::Config(format!("does not parse: {e}")))?;
    let generator = Generator::new(&core).map_err(|e| VerifyError::Config(e.to_string()))?;
    // Timeouts are replayed where they were recorded, not re-timed: the
    // deadline itself plays no part.
    Ok(ControlLoop::new(generator, u64::MAX, 0))
}

/// Replays the recording through a control loop: every sample and timeout
/// step with the command computed for it, in step order.
pub fn recompute_commands(rec: &Recording) -> Result<(Vec<ReplayedStep>, u64), VerifyError> {
    let mut lp = control_loop(rec)?;
    let mut out = Vec::with_capacity(rec.sensor.len());
    let mut dropped = 0;
    for (step, input) in steps::inputs(rec) {
        let expected = lp.step() + 1;
        if step > expected {
            dropped += step - expected;
            lp.skip_steps(step - expected);
        }
        match input {
            StepInput::Sample(s) => {
                let sample = s.sample();
                if let Some(command) = lp.on_sample(&sample, s.t_ns) {
                    out.push(ReplayedStep {
                        step,
                        command,
                        sample: true,
                    });
                }
            }
            StepInput::Dropped(s) => {
                let sample = s.sample();
                lp.on_dropped(&sample);
            }
            StepInput::Timeout(_) => out.push(ReplayedStep {
                step,
                command: lp.on_deadline(0),
                sample: false,
            }),
            StepInput::Params(p) => {
                let ack = lp.on_params(&p.request());
                if (ack.result == ACK_APPLIED) != (p.result == ACK_APPLIED) {
                    return Err(VerifyError::ParamsDiffer {
                        request_id: p.request_id,
                        step,
                        recorded: p.result,
                        replayed: ack.result,
                    });
                }
            }
        }
    }
    Ok((out, dropped))
}

/// Replays and compares every recorded command.
pub fn verify(rec: &Recording) -> Result<Verification, VerifyError> {
    let (replayed, dropped_steps) = recompute_commands(rec)?;
    let by_step = steps::commands_by_step(rec);
    let mut v = Verification {
        steps: replayed.len(),
        dropped_steps,
        ..Default::default()
    };
    for r in &replayed {
        match by_step.get(&r.step) {
            Some(c) => {
                v.compared += 1;
                if !steps::command_matches(&r.command, c) {
                    v.mismatches += 1;
                    v.first_mismatch_step.get_or_insert(r.step);
                }
            }
            // A decimated recording holds only some sample commands.
            None if !r.sample || rec.records_command_of(r.step) => v.missing += 1,
            None => {}
        }
    }
    check_digests(rec, &replayed, &mut v);
    Ok(v)
}

/// Compares every recorded digest with the hash of the replayed commands
/// of its step range (the commands as the daemon sent them: with the
/// recording's payload layout version).
fn check_digests(rec: &Recording, replayed: &[ReplayedStep], v: &mut Verification) {
    let layout = rec.layout_version;
    let mut covered = 0;
    for d in &rec.digests {
        let from = replayed.partition_point(|r| r.step < d.first_step);
        let to = replayed.partition_point(|r| r.step <= d.last_step);
        let block: Vec<Command> = replayed[from..to]
            .iter()
            .map(|r| Command {
                layout_version: if layout == 0 {
                    r.command.layout_version
                } else {
                    layout
                },
                ..r.command
            })
            .collect();
        covered += block.len();
        v.digests += 1;
        v.digested_commands += d.commands as usize;
        if rorag_record::digest::digest_of(&block).as_ref() != Some(d) {
            v.digest_mismatches += 1;
            v.first_digest_mismatch
                .get_or_insert((d.first_step, d.last_step));
        }
    }
    v.undigested = replayed.len().saturating_sub(covered);
}

/// Replaces a decimated recording's commands with the replayed ones, every
/// step's, when the replay equals every recorded command and digest (what
/// an analysis of the live run, such as the demo's, reads); the
/// verification either way. A full-rate recording is left as it is.
pub fn fill_commands(rec: &mut Recording) -> Result<Verification, VerifyError> {
    let v = verify(rec)?;
    if rec.decimation() > 1 && v.identical() {
        let (replayed, _) = recompute_commands(rec)?;
        rec.command = replayed
            .iter()
            .map(|r| rorag_record::messages::CommandMsg::of(&r.command))
            .collect();
        rec.command_decimation = 1;
    }
    Ok(v)
}

/// `(t_s, thigh_deg, outputs)`, one row per recorded sample.
pub type ReplayRows = (Vec<f64>, Vec<f64>, Vec<Output>);

/// The core output a command carries.
fn output_of(c: &Command) -> Output {
    Output {
        t_ns: c.t_ns,
        thigh_ref_deg: c.thigh_ref_deg,
        knee_ref_deg: c.knee_ref_deg,
        damper_current_a: c.damper_current_a,
        omega_rad_s: c.omega_rad_s,
        thigh_filtered_deg: c.thigh_filtered_deg,
        phase_a: c.phase_a != 0,
        phase_b: c.phase_b != 0,
        mode: rorag_core::SyncMode::from_code(c.mode).unwrap_or_default(),
        status: rorag_core::Status(c.status & rorag_core::Status::CORE_MASK),
        gait_state: rorag_core::gait_state::GaitState::from_code(c.gait_state).unwrap_or_default(),
        gait_phase: c.gait_phase,
    }
}

/// Per-sample rows of a replay, for `rorag replay --input run.mcap`: the
/// sample times (s, the recorded `CLOCK_MONOTONIC` stamps), the recorded
/// thigh angles and the replayed outputs, one row per recorded sample (the
/// timeouts and parameter changes between them are applied, not listed).
pub fn recomputed_rows(rec: &Recording) -> Result<ReplayRows, VerifyError> {
    let (replayed, _) = recompute_commands(rec)?;
    let outputs: BTreeMap<u64, Output> = replayed
        .iter()
        .filter(|r| r.sample)
        .map(|r| (r.step, output_of(&r.command)))
        .collect();
    let mut t_s = Vec::with_capacity(rec.sensor.len());
    let mut thigh = Vec::with_capacity(rec.sensor.len());
    let mut out = Vec::with_capacity(rec.sensor.len());
    for s in &rec.sensor {
        if let Some(o) = outputs.get(&s.step) {
            t_s.push(rorag_core::time::ns_to_seconds(s.t_ns));
            thigh.push(s.thigh_deg);
            out.push(*o);
        }
    }
    Ok((t_s, thigh, out))
}

/// The error of a replay that differs from the recording, if it does.
pub fn differs(v: &Verification) -> Result<(), VerifyError> {
    if v.mismatches > 0 {
        return Err(VerifyError::Mismatch {
            mismatches: v.mismatches,
            compared: v.compared,
            first: v.first_mismatch_step,
        });
    }
    if let Some((first_step, last_step)) = v.first_digest_mismatch {
        return Err(VerifyError::DigestMismatch {
            mismatches: v.digest_mismatches,
            digests: v.digests,
            first_step,
            last_step,
        });
    }
    Ok(())
}

/// A file beside `output` to write into before it is known good
/// (renamed to `output` then): a replay that fails leaves nothing.
pub(crate) fn partial_path(output: &std::path::Path) -> PathBuf {
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".partial-{}", std::process::id()));
    output.with_file_name(name)
}

/// `rorag replay --input run.mcap --output out.csv`: re-runs the loop over
/// a recording (its own configuration, its timeouts and parameter changes)
/// as it is read ([`crate::verify_stream::replay_stream`]: bounded memory
/// however long the run), checks on the way that the replay equals the
/// recorded commands and digests bit for bit, and writes the same CSV as a
/// walk replay, one row per recorded sample. A recording that does not
/// replay, or one cut short (a crash) unless `accept_cut_short`, leaves no
/// output. The summary, and the damage of a cut-short run accepted.
pub fn recording_to_replay_csv(
    inputs: &[PathBuf],
    output: &std::path::Path,
    accept_cut_short: bool,
) -> Result<(crate::offline::ReplaySummary, Option<String>), String> {
    let partial = partial_path(output);
    let result = replay_csv_into(inputs, &partial, accept_cut_short).and_then(|done| {
        std::fs::rename(&partial, output)
            .map(|()| done)
            .map_err(|e| format!("{}: {e}", output.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    result
}

fn replay_csv_into(
    inputs: &[PathBuf],
    path: &std::path::Path,
    accept_cut_short: bool,
) -> Result<(crate::offline::ReplaySummary, Option<String>), String> {
    use std::io::Write;
    let werr = |e: std::io::Error| format!("{}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(werr)?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "{}", crate::offline::REPLAY_COLUMNS).map_err(werr)?;
    let mut summary = crate::offline::ReplaySummary {
        rows: 0,
        rejected: 0,
    };
    let (v, streamed) = crate::verify_stream::replay_stream(inputs, &mut |r, sample| {
        let Some(s) = sample else {
            return Ok(());
        };
        let o = output_of(&r.command);
        if o.status.has(rorag_core::Status::REJECTED) {
            summary.rejected += 1;
        }
        summary.rows += 1;
        let t_s = rorag_core::time::ns_to_seconds(s.t_ns);
        rorag_formats::replay::write_replay_row(&mut w, t_s, s.thigh_deg, &o)
            .map_err(|e| format!("{}: {e}", path.display()))
    })
    .map_err(|e| e.to_string())?;
    differs(&v).map_err(|e| e.to_string())?;
    let damage = streamed.streamed.damage;
    if let Some(damage) = &damage
        && !accept_cut_short
    {
        return Err(format!(
            "the recording was cut short ({damage}); `rorag recover` finishes it, or pass \
             --accept-cut-short to replay the {} samples before the cut",
            streamed.samples
        ));
    }
    w.flush().map_err(werr)?;
    Ok((summary, damage))
}

/// `rorag verify-recording`'s arguments.
#[derive(clap::Args, Debug)]
pub struct VerifyRecordingArgs {
    /// Recording segments, in order (one file unless rotated).
    #[arg(long, required = true, num_args = 1..)]
    pub input: Vec<PathBuf>,
}

/// `rorag verify-recording`: the recording replayed ([`verify`]), its
/// figures on stderr, the verdict (`verify_report`).
pub fn verify_recording_command(args: VerifyRecordingArgs) -> Result<(), CliError> {
    let VerifyRecordingArgs { input } = args;
    let rec = rorag_record::read(&input).map_err(|e| CliError::Failed(e.to_string()))?;
    let v = verify(&rec).map_err(|e| CliError::Failed(e.to_string()))?;
    let loop_ns = crate::demo::Latency::of(rec.timing.iter().map(|t| t.loop_ns).collect());
    let e2e_ns = crate::demo::Latency::of(rec.timing.iter().map(|t| t.e2e_ns).collect());
    eprintln!(
        "{} samples, {} commands ({} timeouts), {} parameter changes; loop p50/p99/max {:.1}/{:.1}/{:.1} us, \
         sensor->command {:.1}/{:.1}/{:.1} us{}",
        rec.sensor.len(),
        rec.command.len(),
        rec.command.iter().filter(|c| c.timeout).count(),
        rec.params.len(),
        loop_ns.p50_ns as f64 / 1e3,
        loop_ns.p99_ns as f64 / 1e3,
        loop_ns.max_ns as f64 / 1e3,
        e2e_ns.p50_ns as f64 / 1e3,
        e2e_ns.p99_ns as f64 / 1e3,
        e2e_ns.max_ns as f64 / 1e3,
        rec.damage
            .as_ref()
            .map(|d| format!(" (file cut short: {d})"))
            .unwrap_or_default()
    );
    verify_report(&rec, &v)
}

/// The verdict of `verify-recording` on a replayed recording.
///
/// Records the recorder dropped (a full queue, a failed disk: the step
/// numbers missing from the file, and `recorder_drops + recorder_lost` of
/// the last status record) are named as such. The commands before the
/// first dropped step are checked bit for bit and decide the verdict; the
/// commands after it cannot be checked, because the core processed samples
/// the file does not hold (its state moved on without the replay), so they
/// are counted, not judged. Replayed steps with no recorded command are a
/// fault unless the recorder dropped records or the file was cut short.
fn verify_report(rec: &rorag_record::Recording, v: &Verification) -> Result<(), CliError> {
    let (drops, lost) = rec
        .status
        .last()
        .map_or((0, 0), |s| (s.recorder_drops, s.recorder_lost));
    let dropped = v.dropped_steps.max(drops.saturating_add(lost));
    // First step number absent from the file (steps count from 1).
    let mut expected = 1;
    let mut first_drop = None;
    for (step, _) in rorag_record::steps::inputs(rec) {
        if step > expected {
            first_drop = Some(expected);
            break;
        }
        expected = step + 1;
    }
    let before = |step: u64| first_drop.is_none_or(|d| step < d);
    let checked = rec.command.iter().filter(|c| before(c.step)).count();
    let unchecked = rec.command.len() - checked;
    let digest_differs_before = v
        .first_digest_mismatch
        .is_some_and(|(_, last)| before(last));
    let differs_before = v.first_mismatch_step.is_some_and(before) || digest_differs_before;
    if dropped > 0 {
        eprintln!(
            "{dropped} records dropped by the recorder ({} steps absent from the file{}; \
             last status: recorder_drops {drops}, recorder_lost {lost}); verifying the rest",
            v.dropped_steps,
            first_drop
                .map(|d| format!(", the first at step {d}"))
                .unwrap_or_default()
        );
    }
    if unchecked > 0 && !differs_before {
        eprintln!(
            "{unchecked} commands from step {} on not checked: the core processed the dropped \
             samples, the replay cannot ({} of them differ from the replay)",
            first_drop.unwrap_or(0),
            v.mismatches
        );
    }
    let explained = dropped > 0 || rec.damage.is_some();
    let digests = if v.digests > 0 {
        format!(
            "; {} digests of {} commands {}{}",
            v.digests,
            v.digested_commands,
            if v.digest_mismatches == 0 {
                "match"
            } else {
                "checked"
            },
            if v.undigested > 0 {
                format!(
                    " ({} replayed commands after the last digest: not covered)",
                    v.undigested
                )
            } else {
                String::new()
            }
        )
    } else {
        String::new()
    };
    let kind = if rec.decimation() > 1 {
        format!(
            "recorded commands (1 in {} steps, and every timeout)",
            rec.decimation()
        )
    } else {
        "checked commands".to_string()
    };
    if !differs_before && (v.missing == 0 || explained) {
        eprintln!(
            "replay of {} steps: all {checked} {kind} bit-identical{digests}{}",
            v.steps,
            if v.missing > 0 {
                format!(" ({} replayed steps have no recorded command)", v.missing)
            } else {
                String::new()
            }
        );
        Ok(())
    } else {
        Err(CliError::Failed(format!(
            "replay of {} steps: {} of {} recorded commands differ, {} replayed steps have no \
             recorded command; first difference at step {:?}{}",
            v.steps,
            v.mismatches,
            v.compared,
            v.missing,
            v.first_mismatch_step,
            v.first_digest_mismatch
                .map(|(a, b)| format!(
                    "; {} of {} digests differ, the first over the commands of steps {a}..={b}",
                    v.digest_mismatches, v.digests
                ))
                .unwrap_or_default()
        )))
    }
}

#[cfg(test)]
#[path = "verify_tests.rs"]
mod tests;
