//! Reading daemon recordings back: the MCAP channels as typed rows, replay
//! of the core over the recorded inputs (bit-identical check), and recovery
//! of files that were never finished.
//!
//! Replay order: every recorded input is one daemon *step* (a sample, a
//! sensor timeout, or a parameter request); replay applies them in step
//! order to a generator built from the recording's `config/core_toml`
//! metadata and compares each output with the command recorded at that step,
//! field by field on the bit patterns (NaN equals NaN).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rorag_core::{Generator, Output};

use crate::protocol::ACK_APPLIED;
use crate::recorder::{CommandMsg, ParamsMsg, SensorMsg, StatusMsg, TimingMsg, topic};
use crate::run::apply_params;

/// A recording read back (all segments concatenated).
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Core configuration at start (TOML).
    pub core_toml: String,
    /// Config file text at start.
    pub file_toml: String,
    /// `/rorag/sensor`.
    pub sensor: Vec<SensorMsg>,
    /// `/rorag/command`.
    pub command: Vec<CommandMsg>,
    /// `/rorag/timing`.
    pub timing: Vec<TimingMsg>,
    /// `/rorag/status`.
    pub status: Vec<StatusMsg>,
    /// `/rorag/params`.
    pub params: Vec<ParamsMsg>,
    /// Why reading stopped early (an unfinished file), if it did.
    pub damage: Option<String>,
}

fn parse<T: serde::de::DeserializeOwned>(topic: &str, data: &[u8]) -> Result<T, String> {
    serde_json::from_slice(data).map_err(|e| format!("bad {topic} message: {e}"))
}

/// Reads one file into `rec`, tolerating a missing end (crash).
fn read_into(path: &Path, rec: &mut Recording, first: bool) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    // Metadata records sit outside chunks: a linear scan finds them.
    if first && let Ok(reader) = mcap::read::LinearReader::new_with_options(&bytes, opts) {
        for record in reader {
            match record {
                Ok(mcap::records::Record::Metadata(m)) if m.name == "config" => {
                    rec.core_toml = m.metadata.get("core_toml").cloned().unwrap_or_default();
                    rec.file_toml = m.metadata.get("file_toml").cloned().unwrap_or_default();
                    break;
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    let stream = mcap::MessageStream::new_with_options(&bytes, opts)
        .map_err(|e| format!("{}: not an MCAP file: {e}", path.display()))?;
    for message in stream {
        let m = match message {
            Ok(m) => m,
            Err(e) => {
                rec.damage = Some(format!("{}: {e}", path.display()));
                break;
            }
        };
        match m.channel.topic.as_str() {
            topic::SENSOR => rec.sensor.push(parse(topic::SENSOR, &m.data)?),
            topic::COMMAND => rec.command.push(parse(topic::COMMAND, &m.data)?),
            topic::TIMING => rec.timing.push(parse(topic::TIMING, &m.data)?),
            topic::STATUS => rec.status.push(parse(topic::STATUS, &m.data)?),
            topic::PARAMS => rec.params.push(parse(topic::PARAMS, &m.data)?),
            _ => {}
        }
    }
    Ok(())
}

/// Reads the segments of one recording, in order.
pub fn read(paths: &[PathBuf]) -> Result<Recording, String> {
    let mut rec = Recording::default();
    for (i, p) in paths.iter().enumerate() {
        read_into(p, &mut rec, i == 0)?;
    }
    if rec.core_toml.is_empty() {
        return Err("the recording has no `config` metadata (not written by rorag run?)".into());
    }
    Ok(rec)
}

/// One replayed input.
enum Input<'a> {
    Sample(&'a SensorMsg),
    Timeout,
    Params(&'a ParamsMsg),
}

/// Replays the recording; returns `(step, output)` for every sample and
/// timeout step, in step order.
pub fn replay(rec: &Recording) -> Result<Vec<(u64, Output)>, String> {
    let core: rorag_core::Config = toml::from_str(&rec.core_toml)
        .map_err(|e| format!("recorded core config does not parse: {e}"))?;
    let mut generator =
        Generator::new(&core).map_err(|e| format!("recorded core config is invalid: {e}"))?;
    let mut inputs: BTreeMap<u64, Input<'_>> = BTreeMap::new();
    for s in &rec.sensor {
        inputs.insert(s.step, Input::Sample(s));
    }
    for c in rec.command.iter().filter(|c| c.timeout) {
        inputs.insert(c.step, Input::Timeout);
    }
    for p in &rec.params {
        inputs.insert(p.step, Input::Params(p));
    }
    let mut out = Vec::with_capacity(rec.sensor.len());
    for (&step, input) in &inputs {
        match input {
            Input::Sample(s) => {
                let sample = crate::protocol::SensorSample::new(
                    s.sequence,
                    s.t_ns,
                    s.thigh_deg,
                    s.knee_deg,
                    s.flags,
                );
                out.push((step, generator.process(sample.to_core())));
            }
            Input::Timeout => out.push((step, generator.sensor_timeout())),
            Input::Params(p) => {
                let (result, _) = apply_params(&mut generator, &p.request());
                if (result == ACK_APPLIED) != (p.result == ACK_APPLIED) {
                    return Err(format!(
                        "parameter request {} at step {step}: recorded result {}, replay result {result}",
                        p.request_id, p.result
                    ));
                }
            }
        }
    }
    Ok(out)
}

/// Result of [`verify`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Verification {
    /// Steps replayed (samples and timeouts).
    pub steps: usize,
    /// Commands compared.
    pub compared: usize,
    /// Commands whose replayed output differs in any bit.
    pub mismatches: usize,
    /// Replayed steps with no recorded command (recorder drops, lost tail).
    pub missing: usize,
    /// First differing step.
    pub first_mismatch_step: Option<u64>,
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Whether a replayed output equals a recorded command in every field.
pub fn output_matches(o: &Output, c: &CommandMsg) -> bool {
    let core_status = c.status & 0xFFFF;
    o.t_ns == c.t_ns
        && same(o.knee_ref_deg, c.knee_ref_deg)
        && same(o.thigh_ref_deg, c.thigh_ref_deg)
        && same(o.damper_current_a, c.damper_current_a)
        && same(o.omega_rad_s, c.omega_rad_s)
        && same(o.thigh_filtered_deg, c.thigh_filtered_deg)
        && o.mode.code() == c.mode
        && u8::from(o.phase_a) == c.phase_a
        && u8::from(o.phase_b) == c.phase_b
        && o.status.0 == core_status
}

/// Replays and compares every recorded command.
pub fn verify(rec: &Recording) -> Result<Verification, String> {
    let outputs = replay(rec)?;
    let by_step: BTreeMap<u64, &CommandMsg> = rec.command.iter().map(|c| (c.step, c)).collect();
    let mut v = Verification {
        steps: outputs.len(),
        ..Default::default()
    };
    for (step, o) in &outputs {
        match by_step.get(step) {
            Some(c) => {
                v.compared += 1;
                if !output_matches(o, c) {
                    v.mismatches += 1;
                    v.first_mismatch_step.get_or_insert(*step);
                }
            }
            None => v.missing += 1,
        }
    }
    Ok(v)
}

/// Result of [`recover`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recovered {
    /// Messages copied.
    pub messages: u64,
    /// What could not be read (the unfinished tail), if anything.
    pub damage: Option<String>,
}

/// Copies every readable message (and the metadata) of an unfinished MCAP
/// file into a new, finished one (summary, indexes), so that every MCAP
/// reader opens it.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, String> {
    let bytes =
        std::fs::read(input).map_err(|e| format!("cannot read {}: {e}", input.display()))?;
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let file = std::fs::File::create(output)
        .map_err(|e| format!("cannot create {}: {e}", output.display()))?;
    let werr = |e: mcap::McapError| format!("{}: {e}", output.display());
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .library(format!("rorag {} (recover)", env!("CARGO_PKG_VERSION")))
        .create(std::io::BufWriter::new(file))
        .map_err(werr)?;
    if let Ok(reader) = mcap::read::LinearReader::new_with_options(&bytes, opts) {
        for record in reader {
            match record {
                Ok(mcap::records::Record::Metadata(m)) => {
                    writer.write_metadata(&m).map_err(werr)?
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    let mut r = Recovered::default();
    let stream = mcap::MessageStream::new_with_options(&bytes, opts)
        .map_err(|e| format!("{}: not an MCAP file: {e}", input.display()))?;
    for message in stream {
        match message {
            Ok(m) => {
                writer.write(&m).map_err(werr)?;
                r.messages += 1;
            }
            Err(e) => {
                r.damage = Some(e.to_string());
                break;
            }
        }
    }
    writer.finish().map_err(werr)?;
    Ok(r)
}

/// `(t_s, thigh_deg, outputs)`, one row per recorded sample.
pub type ReplayRows = (Vec<f64>, Vec<f64>, Vec<Output>);

/// Per-sample rows of a replay, for `rorag replay --input run.mcap`: the
/// sample times (s, the recorded `CLOCK_MONOTONIC` stamps), the recorded
/// thigh angles and the replayed outputs, one row per recorded sample (the
/// timeouts and parameter changes between them are applied, not listed).
pub fn replay_rows(rec: &Recording) -> Result<ReplayRows, String> {
    let outputs: BTreeMap<u64, Output> = replay(rec)?.into_iter().collect();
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

/// `rorag replay --input run.mcap --output out.csv`: re-runs the core over a
/// recording (its own configuration, its timeouts and parameter changes)
/// and writes the same CSV as a walk replay, one row per recorded sample.
/// Checks on the way that the replay equals the recorded commands bit for
/// bit, and fails if not.
pub fn replay_to_csv(
    inputs: &[PathBuf],
    output: &Path,
) -> Result<crate::offline::ReplaySummary, String> {
    let rec = read(inputs)?;
    let v = verify(&rec)?;
    if v.mismatches > 0 {
        return Err(format!(
            "replay differs from the recorded commands at {} of {} steps (first: step {:?})",
            v.mismatches, v.compared, v.first_mismatch_step
        ));
    }
    let (t_s, thigh, outputs) = replay_rows(&rec)?;
    crate::offline::write_replay_csv(output, &t_s, &thigh, &outputs).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon_config::RecorderConfig;
    use crate::protocol::{Command, SensorSample};
    use crate::recorder::{Record, RecorderSetup, RecordingInfo, spawn};

    #[test]
    fn a_recording_written_in_process_replays_bit_identically() {
        let dir = std::env::temp_dir().join(format!("rorag-recording-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("unit.mcap");
        let core = rorag_core::Config {
            gait: rorag_core::GaitParams {
                thigh_amplitude_deg: 40.0,
                thigh_offset_deg: 10.0,
                knee_stance_flexion_deg: 10.5,
                knee_stance_extension_deg: 2.5,
                knee_swing_flexion_deg: 36.0,
                knee_swing_extension_deg: None,
                cycle_time_s: 1.1,
                stance_time_s: 0.62,
                knee_offset_deg: 0.0,
            },
            ..Default::default()
        };
        let setup = RecorderSetup {
            config: RecorderConfig {
                enabled: true,
                path: path.to_string_lossy().into_owned(),
                ..Default::default()
            },
            info: RecordingInfo {
                core_toml: toml::to_string(&core).unwrap(),
                file_toml: String::new(),
                instance: "unit".into(),
            },
        };
        let (mut handle, thread) = spawn(setup, crate::notify::Notifier::default()).unwrap();
        let mut g = Generator::new(&core).unwrap();
        let mut step = 0;
        for k in 0..3000u64 {
            step += 1;
            let t_ns = 1_000_000_000 + k * 1_000_000;
            let phase = k as f64 * 1e-3 * 2.0 * core::f64::consts::PI / 1.1;
            // Irrational-looking values exercise the float round trip.
            let thigh = if k == 1500 {
                f64::NAN
            } else {
                10.0 + 20.0 * phase.cos() + 1e-7 * (k as f64).sqrt()
            };
            let sample = SensorSample::new(k, t_ns, thigh, 30.0 - 30.0 * phase.cos(), 0);
            let out = g.process(sample.to_core());
            let command = Command::from_output(&out, k, step, 0, 0);
            assert!(handle.push(Record::Step {
                sample,
                command,
                recv_ns: t_ns + 10,
                sent_ns: t_ns + 20
            }));
            if k == 2000 {
                step += 1;
                let out = g.sensor_timeout();
                let command =
                    Command::from_output(&out, k, step, 0, crate::protocol::STATUS_TIMEOUT_COMMAND);
                assert!(handle.push(Record::Timeout {
                    command,
                    at_ns: t_ns + 30
                }));
            }
        }
        let summary = thread.finish();
        assert_eq!(summary.error, None);
        let rec = read(&summary.files).unwrap();
        assert_eq!(rec.sensor.len(), 3000);
        let v = verify(&rec).unwrap();
        assert_eq!((v.compared, v.mismatches, v.missing), (3001, 0, 0));
        let (t, thigh, outs) = replay_rows(&rec).unwrap();
        assert_eq!((t.len(), thigh.len(), outs.len()), (3000, 3000, 3000));
        assert!(thigh[1500].is_nan());
        let csv = dir.join("unit.csv");
        let summary = replay_to_csv(std::slice::from_ref(&path), &csv).unwrap();
        assert_eq!(summary.rows, 3000);
        assert_eq!(summary.rejected, 1, "the NaN sample");
        let text = std::fs::read_to_string(&csv).unwrap();
        assert_eq!(text.lines().count(), 3001, "header + one row per sample");
        assert!(text.starts_with(crate::offline::REPLAY_COLUMNS));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn rotation_by_duration_starts_a_segment_per_period() {
        let dir = std::env::temp_dir().join(format!("rorag-rotate-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("dur.mcap");
        let setup = RecorderSetup {
            config: RecorderConfig {
                enabled: true,
                path: path.to_string_lossy().into_owned(),
                rotate_duration_s: 1.0,
                ..Default::default()
            },
            info: RecordingInfo {
                core_toml: "x".into(),
                file_toml: String::new(),
                instance: "unit".into(),
            },
        };
        let (mut handle, thread) = spawn(setup, crate::notify::Notifier::default()).unwrap();
        for k in 0..3500u64 {
            let t_ns = k * 1_000_000;
            let sample = SensorSample::new(k, t_ns, 1.0, 2.0, 0);
            let command = Command::from_output(
                &rorag_core::Output {
                    t_ns,
                    thigh_ref_deg: 0.0,
                    knee_ref_deg: 0.0,
                    damper_current_a: 0.0,
                    omega_rad_s: 0.0,
                    thigh_filtered_deg: 0.0,
                    phase_a: false,
                    phase_b: false,
                    mode: rorag_core::SyncMode::default(),
                    status: rorag_core::Status(0),
                },
                k,
                k + 1,
                0,
                0,
            );
            while !handle.push(Record::Step {
                sample,
                command,
                recv_ns: t_ns,
                sent_ns: t_ns,
            }) {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        let summary = thread.finish();
        assert_eq!(summary.error, None);
        assert_eq!(
            summary.files.len(),
            4,
            "3.5 s in 1 s segments: {:?}",
            summary.files
        );
        assert_eq!(summary.files[1], crate::recorder::segment_path(&path, 1));
        let mut total = 0;
        for f in &summary.files {
            let mut rec = Recording::default();
            read_into(f, &mut rec, true).unwrap();
            assert!(
                rec.sensor.len() <= 1001,
                "{} in {}",
                rec.sensor.len(),
                f.display()
            );
            assert_eq!(rec.core_toml, "x", "every segment carries the metadata");
            total += rec.sensor.len();
        }
        assert_eq!(total, 3500);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
