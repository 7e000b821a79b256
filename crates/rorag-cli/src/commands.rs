//! The `rorag` command line: one clap tree ([`Cli`], [`Command`]) and one
//! dispatcher ([`dispatch`]). Each subcommand's arguments are a struct of
//! the module that does the work (`offline`, `imu`, `sim`, `demo`, `verify`,
//! `evaluate`); `run` and `recover`, thin wrappers around the daemon and
//! the recording crates, have theirs here.

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use rorag_daemon::daemon_config::RunConfig;

use crate::error::CliError;

/// RORAG: real-time reference angles and MR-damper commands for smart
/// prosthetic knees, from the residual-thigh angle.
#[derive(Parser, Debug)]
#[command(name = "rorag", version, about, propagate_version = true)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Every subcommand of `rorag`, in the order `rorag --help` lists them.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Calibrate gait parameters from a recorded walk; write a complete config file.
    Calibrate(crate::offline::CalibrateArgs),
    /// Re-run the core on every row of a walk, exactly as the daemon would.
    Replay(crate::replay::ReplayArgs),
    /// Write a synthetic human-like walk (CSV) from the built-in stride template.
    Synth(crate::offline::SynthArgs),
    /// Find how a raw 6-axis IMU sits on the thigh from a log that starts still, then walks;
    /// write the IMU config file (docs/IMU.md).
    CalibrateImu(crate::imu::CalibrateImuArgs),
    /// Turn a raw 6-axis IMU log into the thigh angle (a walk CSV the other commands read).
    Imu(crate::imu::ImuArgs),
    /// Write a synthetic raw IMU log from a walk's thigh angle (BMI160 noise, bias, any mounting).
    SynthImu(crate::imu::SynthImuArgs),
    /// The real-time daemon: sensor samples in over iceoryx2, commands out (systemd `Type=notify`).
    Run(RunArgs),
    /// Publish a walk as sensor samples over iceoryx2 in real time.
    Sim(crate::sim::SimArgs),
    /// One screen of a running daemon (state, rates, misses, rejects, recorder, latency) from its status service.
    Status(crate::status::StatusArgs),
    /// A bridge between the daemon and the hardware (`rorag bridge damper`: the coil driver; `rorag bridge imu`: the IIO IMU).
    Bridge(crate::bridge::BridgeArgs),
    /// Daemon + simulator over real iceoryx2 for ~20 s of walking with a speed change and a stop
    /// (~4 s of quiet standing, then a restart); records and reports (walking and standing figures).
    Demo(crate::demo::DemoOptions),
    /// Rewrite an MCAP recording that was not finished (crash, kill -9) into a complete file.
    Recover(RecoverArgs),
    /// Re-run the core on a recording's sensor stream and check every recorded command bit for bit.
    VerifyRecording(crate::verify::VerifyRecordingArgs),
    /// The runs of a recordings directory: list, verify, prune to a budget, export to CSV.
    Recordings(crate::recordings::RecordingsArgs),
    /// Accuracy benchmark (MODEL.md §8): every mode on every walk of a
    /// directory, on speed-changing versions of it, and on the
    /// real-life scenarios (stop-and-go, start from standing, cadence
    /// 1 -> 0.6 -> 1.5, thigh swing and offset drift). Progress on stderr.
    Evaluate(crate::evaluate::EvaluateArgs),
}

/// Runs one subcommand. Its error carries the one-line message and the
/// exit code ([`CliError::exit_code`]).
pub fn dispatch(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Calibrate(args) => Ok(crate::offline::calibrate_command(args)?),
        Command::Replay(args) => Ok(crate::replay::replay_command(args)?),
        Command::Synth(args) => Ok(crate::offline::synth_command(args)?),
        Command::CalibrateImu(args) => Ok(crate::imu::calibrate_imu_command(args)?),
        Command::Imu(args) => Ok(crate::imu::imu_command(args)?),
        Command::SynthImu(args) => Ok(crate::imu::synth_imu_command(args)?),
        Command::Run(args) => run_command(args),
        Command::Sim(args) => crate::sim::sim_command(args),
        Command::Status(args) => crate::status::status_command(args),
        Command::Bridge(args) => crate::bridge::bridge_command(args),
        Command::Demo(options) => crate::demo::demo(&options).map(|_| ()),
        Command::Recover(args) => recover_command(args),
        Command::VerifyRecording(args) => crate::verify::verify_recording_command(args),
        Command::Recordings(args) => crate::recordings::recordings_command(args),
        Command::Evaluate(args) => Ok(crate::evaluate::evaluate_command(args)?),
    }
}

/// `rorag run`'s arguments.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Config TOML (core tables plus optional [ipc] [loop] [recorder] [realtime]).
    #[arg(long)]
    pub config: PathBuf,
    /// Record, with this path (switches [recorder] on and overrides its
    /// path): the directory and stem of the run's new files, or with
    /// `naming = "exact"` the file itself (refused if it exists).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Service-name prefix (overrides ipc.instance).
    #[arg(long)]
    pub instance: Option<String>,
}

/// `rorag run`: the daemon on the config file until SIGTERM/SIGINT; a
/// recording that failed on the way is its own error (exit code 3).
fn run_command(args: RunArgs) -> Result<(), CliError> {
    let RunArgs {
        config,
        record,
        instance,
    } = args;
    let text = std::fs::read_to_string(&config)
        .map_err(|e| CliError::Usage(format!("cannot read {}: {e}", config.display())))?;
    let cfg = RunConfig::parse(&text, &config).map_err(|e| CliError::Usage(e.to_string()))?;
    for w in &cfg.retired {
        tracing::warn!("{w}");
    }
    let mut options = rorag_daemon::run::RunOptions::new(cfg);
    options.file_text = text;
    options.record = record;
    options.instance = instance;
    let summary = rorag_daemon::run::run_daemon(options)?;
    match summary.recorder.error {
        Some(e) => Err(CliError::RecorderFailed(e)),
        None => Ok(()),
    }
}

/// `rorag recover`'s arguments.
#[derive(clap::Args, Debug)]
pub struct RecoverArgs {
    /// The damaged recording.
    #[arg(long)]
    pub input: PathBuf,
    /// The complete file to write.
    #[arg(long)]
    pub output: PathBuf,
}

/// `rorag recover`: [`rorag_record::recover`], and what it saved on stderr.
fn recover_command(args: RecoverArgs) -> Result<(), CliError> {
    let RecoverArgs { input, output } = args;
    let r = rorag_record::recover(&input, &output).map_err(|e| CliError::Failed(e.to_string()))?;
    eprintln!(
        "recovered {} messages -> {}{}",
        r.messages,
        output.display(),
        r.damage
            .map(|d| format!(" (the rest was lost: {d})"))
            .unwrap_or_default()
    );
    Ok(())
}
