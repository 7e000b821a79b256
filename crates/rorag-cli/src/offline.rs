//! Offline commands: `calibrate` and `synth`, their arguments
//! ([`CalibrateArgs`], [`SynthArgs`]) and what each does
//! ([`calibrate_command`], [`synth_command`]), and the file-to-file steps
//! `rorag replay` ([`crate::replay`]) is made of.

use std::io::Write;
use std::path::{Path, PathBuf};

use rorag_analysis::calibrate::{Calibration, KneeSource, calibrate};
use rorag_analysis::warp::SpeedProfile;
use rorag_core::{Generator, Output, SyncMode};

use rorag_formats::commented::to_commented_toml;
use rorag_formats::config_file::ConfigFile;
pub use rorag_formats::replay::{REPLAY_COLUMNS, ReplaySummary};
use rorag_formats::walk::{Walk, load_csv, write_csv};

pub use crate::error::OfflineError;

/// What `rorag calibrate` did.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The calibration (strides used, skipped, knee source).
    pub calibration: Calibration,
    /// The configuration written.
    pub config: rorag_core::Config,
    /// The events file the heel-strike phase came from (else the
    /// population default stays).
    pub events: Option<std::path::PathBuf>,
}

/// The events file of a walk: `events` if given, else `<stem>_events.csv`
/// beside it when that exists (the layout of `RORAG_DATA_DIR`,
/// [`rorag_formats::data::events_file`]).
pub fn events_file(input: &Path, events: Option<&Path>) -> Option<std::path::PathBuf> {
    events
        .map(Path::to_path_buf)
        .or_else(|| rorag_formats::data::events_file(input))
}

/// `rorag calibrate`: the walk (optionally only `[from_s, until_s)`) -> a
/// complete commented config file. The walking parts are found and used
/// (standing, starting and stopping strides skipped); with heel-strike
/// events (`events`, or `<stem>_events.csv` beside the walk) the gait
/// phase's heel-strike offset is calibrated too.
pub fn calibrate_file(
    input: &Path,
    output: &Path,
    knee_from: Option<&Path>,
    events: Option<&Path>,
    from_s: f64,
    until_s: f64,
) -> Result<Calibrated, OfflineError> {
    let walk = load_csv(input)?.window(from_s, until_s);
    let other = knee_from.map(load_csv).transpose()?;
    let cal = calibrate(&walk.as_core(), other.as_ref().map(Walk::as_core).as_ref()).map_err(
        |source| OfflineError::Calibration {
            path: input.display().to_string(),
            source,
        },
    )?;
    let knee_note = match cal.knee_source {
        KneeSource::Walk => "knee shape from the walk's own knee column".to_string(),
        KneeSource::OtherWalk => format!(
            "knee shape from {}",
            knee_from
                .map(|p| p.display().to_string())
                .unwrap_or_default()
        ),
        KneeSource::Population => {
            "knee shape from the population defaults (thigh-only walk)".to_string()
        }
    };
    let mut config = cal.config();
    let events = events_file(input, events);
    let mut phase_note = "heel-strike phase: population default (no events file)".to_string();
    let mut events_used = None;
    if let Some(path) = &events {
        let strikes = rorag_formats::events::load_events(path)?
            .times(rorag_formats::events::EventKind::HeelStrike);
        let strikes: Vec<f64> = strikes
            .into_iter()
            .filter(|t| *t >= from_s && *t < until_s)
            .collect();
        match rorag_analysis::calibrate::heel_strike_phase(&walk.as_core(), &config, &strikes) {
            Some(p) => {
                config.sync.heel_strike_phase = p;
                phase_note = format!(
                    "heel-strike phase {p:.3} from {} heel strikes in {}",
                    strikes.len(),
                    path.display()
                );
                events_used = Some(path.clone());
            }
            None => {
                phase_note = format!(
                    "heel-strike phase: population default ({} has too few heel strikes)",
                    path.display()
                )
            }
        }
    }
    let header = format!(
        "RORAG configuration written by `rorag calibrate` {}\nfrom {} ({} walking strides used, {} dropped, {} starting/stopping strides and {:.1} s of standing skipped); {knee_note};\n{phase_note}.\nEvery table below is complete; `rorag replay --config` and `rorag run --config` accept it unchanged.",
        env!("CARGO_PKG_VERSION"),
        input.display(),
        cal.strides_used(),
        cal.dropped_strides,
        cal.start_stop_strides,
        cal.standing_s,
    );
    let text = to_commented_toml(&config, &header);
    std::fs::write(output, text).map_err(|source| OfflineError::Write {
        path: output.display().to_string(),
        source,
    })?;
    Ok(Calibrated {
        calibration: cal,
        config,
        events: events_used,
    })
}

/// Runs `cfg` (with `mode`, if given) over `walk`: one output per row, the
/// walk's `axial_load_n` column (when it has one) fed to the core.
pub fn process_walk(
    cfg: &ConfigFile,
    mode: Option<SyncMode>,
    walk: &Walk,
) -> Result<Vec<Output>, OfflineError> {
    let mut core = cfg.core();
    if let Some(m) = mode {
        core.sync.mode = m;
    }
    let mut generator = Generator::new(&core).map_err(|e| OfflineError::Usage(e.to_string()))?;
    let mut outputs = Vec::with_capacity(walk.len());
    rorag_analysis::replay::process_rows_each(
        &mut generator,
        &walk.t_s,
        &walk.thigh_deg,
        walk.knee_deg.as_deref(),
        walk.axial_load_n.as_deref(),
        |o| outputs.push(*o),
    );
    Ok(outputs)
}

/// Writes `rorag replay` output to `path`
/// ([`rorag_formats::replay::write_replay_rows`]).
pub fn write_replay_csv(
    path: &Path,
    t_s: &[f64],
    thigh_deg: &[f64],
    outputs: &[Output],
) -> Result<ReplaySummary, OfflineError> {
    let werr = |source| OfflineError::Write {
        path: path.display().to_string(),
        source,
    };
    let file = std::fs::File::create(path).map_err(werr)?;
    let mut w = std::io::BufWriter::new(file);
    let summary =
        rorag_formats::replay::write_replay_rows(&mut w, t_s, thigh_deg, outputs).map_err(werr)?;
    w.flush().map_err(werr)?;
    Ok(summary)
}

/// `rorag replay` on a CSV walk.
pub fn walk_to_replay_csv(
    config: &Path,
    input: &Path,
    output: &Path,
    mode: Option<SyncMode>,
) -> Result<ReplaySummary, OfflineError> {
    let cfg = ConfigFile::load(config)?;
    for w in cfg.retired_warnings(config) {
        eprintln!("warning: {w}");
    }
    let walk = load_csv(input)?;
    let outputs = process_walk(&cfg, mode, &walk)?;
    write_replay_csv(output, &walk.t_s, &walk.thigh_deg, &outputs)
}

/// `rorag synth`.
pub fn synth_file(
    output: &Path,
    settings: &crate::synth::SynthSettings,
) -> Result<usize, OfflineError> {
    let walk =
        crate::synth::synthesize(settings).map_err(|e| OfflineError::Usage(e.to_string()))?;
    write_csv(output, &walk).map_err(|source| OfflineError::Write {
        path: output.display().to_string(),
        source,
    })?;
    Ok(walk.len())
}

/// `rorag calibrate`'s arguments.
#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// Walk CSV (`t_s`, `thigh_deg`, optional `knee_deg`).
    #[arg(long)]
    pub input: PathBuf,
    /// Config TOML to write.
    #[arg(long)]
    pub output: PathBuf,
    /// A walk whose knee shape to use when INPUT has no knee column
    /// (the sound leg, or another person).
    #[arg(long)]
    pub knee_from: Option<PathBuf>,
    /// Heel-strike events CSV (`t_s,event`) for the gait-phase offset
    /// (default: `<stem>_events.csv` beside INPUT when it exists).
    #[arg(long)]
    pub events: Option<PathBuf>,
    /// Use only rows from this time on, seconds.
    #[arg(long, default_value_t = 0.0)]
    pub from_s: f64,
    /// Use only rows before this time, seconds.
    #[arg(long, default_value_t = f64::INFINITY)]
    pub until_s: f64,
}

/// `rorag calibrate`: [`calibrate_file`], then what it found on stderr.
pub fn calibrate_command(args: CalibrateArgs) -> Result<(), OfflineError> {
    let CalibrateArgs {
        input,
        output,
        knee_from,
        events,
        from_s,
        until_s,
    } = args;
    let done = calibrate_file(
        &input,
        &output,
        knee_from.as_deref(),
        events.as_deref(),
        from_s,
        until_s,
    )?;
    let cal = &done.calibration;
    let g = &cal.gait;
    eprintln!(
        "calibrated on {} walking strides ({} dropped, {} starting/stopping and {:.1} s standing skipped): \
         T = {:.3} s, T2 = {:.3} s, At = {:.1} deg, ht = {:.1} deg, \
         Ak1..3 = {:.1}/{:.1}/{:.1} deg, knee from {:?}, heel-strike phase {:.3} ({}) -> {}",
        cal.strides_used(),
        cal.dropped_strides,
        cal.start_stop_strides,
        cal.standing_s,
        g.cycle_time_s,
        g.stance_time_s,
        g.thigh_amplitude_deg,
        g.thigh_offset_deg,
        g.knee_stance_flexion_deg,
        g.knee_stance_extension_deg,
        g.knee_swing_flexion_deg,
        cal.knee_source,
        done.config.sync.heel_strike_phase,
        done.events
            .as_ref()
            .map_or("population default".to_string(), |p| p
                .display()
                .to_string()),
        output.display()
    );
    Ok(())
}

/// `rorag synth`'s arguments.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Output CSV.
    #[arg(long)]
    pub output: PathBuf,
    /// Length, seconds.
    #[arg(long, default_value_t = 60.0)]
    pub duration_s: f64,
    /// Sample rate, Hz.
    #[arg(long, default_value_t = 200.0)]
    pub rate_hz: f64,
    /// Stride time at speed 1, seconds.
    #[arg(long, default_value_t = 1.0)]
    pub cycle_time_s: f64,
    /// Cadence profile: `constant:R`, `ramp:FROM:TO:START_S:END_S`, `step:BEFORE:AFTER:AT_S`.
    #[arg(long, default_value = "constant:1")]
    pub speed: SpeedProfile,
    /// Relative standard deviation of stride time.
    #[arg(long, default_value_t = 0.015)]
    pub stride_jitter: f64,
    /// Sensor noise standard deviation, degrees.
    #[arg(long, default_value_t = 0.2)]
    pub noise_deg: f64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Apply a real-life scenario to the walk (times in the
    /// walk's own time, after `--speed`):
    /// `stop-and-go:AT_S:FOR_S` (FOR_S of quiet standing at the first
    /// mid-stance at or after AT_S, then the rest of the walk, so the file
    /// is FOR_S longer); `start-standing:S` (S of quiet standing, then the
    /// walk); `cadence-sweep` (playback rate 1 -> 0.6 -> 1.5: 1 until 8 s,
    /// to 0.6 at 14 s, 0.6 until 20 s, to 1.5 at 26 s); `drift[:FROM_S[:SWING[:OFFSET_DEG]]]`
    /// (from FROM_S, default 15, the thigh's swing through 1 +- SWING,
    /// default 0.4, and its offset through -+OFFSET_DEG, default 10, over
    /// one slow period). Standing is held posture plus postural sway
    /// (0.5 deg thigh, 0.3 deg knee, below 0.5 Hz) and 0.1 deg sensor
    /// noise; the standing intervals are printed on stderr.
    #[arg(long, value_parser = parse_scenario)]
    pub scenario: Option<crate::synth::SynthScenario>,
}

fn parse_scenario(s: &str) -> Result<crate::synth::SynthScenario, String> {
    s.parse()
}

/// `rorag synth`: the synthetic walk ([`synth_file`]), or, with a
/// scenario, the walk with it applied and its standing intervals on stderr.
pub fn synth_command(args: SynthArgs) -> Result<(), OfflineError> {
    let SynthArgs {
        output,
        duration_s,
        rate_hz,
        cycle_time_s,
        speed,
        stride_jitter,
        noise_deg,
        seed,
        scenario,
    } = args;
    let settings = crate::synth::SynthSettings {
        duration_s,
        rate_hz,
        cycle_time_s,
        profile: speed,
        stride_jitter,
        noise_deg,
        seed,
    };
    let Some(scenario) = scenario else {
        let rows = synth_file(&output, &settings)?;
        eprintln!("wrote {rows} rows -> {}", output.display());
        return Ok(());
    };
    let usage = |e: crate::synth::SynthError| OfflineError::Usage(e.to_string());
    let walk = crate::synth::synthesize(&settings).map_err(usage)?;
    let (walk, standing) = crate::synth::apply_scenario(&walk, &scenario).map_err(usage)?;
    write_csv(&output, &walk).map_err(|source| OfflineError::Write {
        path: output.display().to_string(),
        source,
    })?;
    for iv in &standing {
        eprintln!(
            "standing from {:.3} s (last motion) to {:.3} s (next motion)",
            iv.last_motion_s, iv.next_motion_s
        );
    }
    eprintln!("wrote {} rows -> {}", walk.len(), output.display());
    Ok(())
}
