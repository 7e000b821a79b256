//! `rorag verify-recording` and `rorag replay --input run.mcap`: the
//! recording's steps ([`rorag_record::steps::inputs`]) are fed, in step
//! order, to a fresh [`ControlLoop`] built from the recording's
//! `config/core_toml` metadata — the same methods the live loop calls — and
//! every command it computes is compared with the one recorded at that
//! step, field by field on the bit patterns (NaN equals NaN).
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
    let core: rorag_core::Config = toml::from_str(&rec.core_toml)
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
            None => v.missing += 1,
        }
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

/// Reads a recording and checks that replay equals it bit for bit; the
/// rows for `rorag replay --input run.mcap`.
pub fn verified_rows(inputs: &[PathBuf]) -> Result<ReplayRows, VerifyError> {
    let rec = rorag_record::read(inputs)?;
    let v = verify(&rec)?;
    if v.mismatches > 0 {
        return Err(VerifyError::Mismatch {
            mismatches: v.mismatches,
            compared: v.compared,
            first: v.first_mismatch_step,
        });
    }
    recomputed_rows(&rec)
}

/// `rorag replay --input run.mcap --output out.csv`: re-runs the loop over
/// a recording (its own configuration, its timeouts and parameter changes),
/// checks on the way that the replay equals the recorded commands bit for
/// bit, and writes the same CSV as a walk replay, one row per recorded
/// sample.
pub fn recording_to_replay_csv(
    inputs: &[PathBuf],
    output: &std::path::Path,
) -> Result<crate::offline::ReplaySummary, String> {
    let (t_s, thigh, outputs) = verified_rows(inputs).map_err(|e| e.to_string())?;
    crate::offline::write_replay_csv(output, &t_s, &thigh, &outputs).map_err(|e| e.to_string())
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
    let differs_before = v.first_mismatch_step.is_some_and(before);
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
    if !differs_before && (v.missing == 0 || explained) {
        eprintln!(
            "replay of {} steps: all {checked} checked commands bit-identical{}",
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
             recorded command; first difference at step {:?}",
            v.steps, v.mismatches, v.compared, v.missing, v.first_mismatch_step
        )))
    }
}

#[cfg(test)]
#[path = "verify_tests.rs"]
mod tests;
