//! `rorag sim` on the command line: its arguments, the walk (a file or the
//! synthetic walker) and the faults they ask for, then [`super::run_sim`].

use std::path::PathBuf;

use rorag_analysis::warp::SpeedProfile;

use super::{Fault, FaultKind, SimOptions, run_sim};
use crate::error::{CliError, stop_on_signals};

/// `rorag sim`'s arguments.
#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Walk CSV (`t_s,thigh_deg[,knee_deg][,axial_load_n]`); default: the built-in synthetic walker.
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Service-name prefix.
    #[arg(long, default_value = rorag_protocol::DEFAULT_INSTANCE)]
    pub instance: String,
    /// The daemon's `[ipc] root_dir` (the iceoryx2 domain; run as its owner).
    #[arg(long, default_value = rorag_protocol::DEFAULT_ROOT_DIR)]
    pub root_dir: PathBuf,
    /// Publication rate, Hz (the walk is resampled).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Playback speed profile: `constant:R`, `ramp:FROM:TO:START_S:END_S`, `step:BEFORE:AFTER:AT_S`.
    #[arg(long, default_value = "constant:1")]
    pub speed: SpeedProfile,
    /// Stop after this many seconds (default: the walk's end; the synthetic walker: 60 s).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Stride time of the synthetic walker, s.
    #[arg(long, default_value_t = 1.1)]
    pub cycle_time_s: f64,
    /// White noise on both angles, standard deviation, degrees.
    #[arg(long, default_value_t = 0.0)]
    pub noise_deg: f64,
    /// Probability of dropping any one sample.
    #[arg(long, default_value_t = 0.0)]
    pub drop_probability: f64,
    /// A sensor silence `START_S:DURATION_S` (repeatable).
    #[arg(long)]
    pub silence: Vec<String>,
    /// A NaN burst `START_S:DURATION_S` (repeatable).
    #[arg(long)]
    pub nan: Vec<String>,
    /// Sequence number of the first sample.
    #[arg(long, default_value_t = 0)]
    pub first_sequence: u64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Wait this long for the daemon to subscribe before publishing, s.
    #[arg(long, default_value_t = 5.0)]
    pub wait_for_daemon_s: f64,
    /// Run the publishing loop at this SCHED_FIFO priority (0: default scheduler; warns if refused).
    #[arg(long, default_value_t = 0)]
    pub fifo_priority: i32,
    /// Close the loop on a simulated prosthetic knee (`bench`: a fixed hip;
    /// `walk`: the hip moving and body weight on the foot): the daemon's
    /// commands move it, and its knee is the knee angle published.
    #[arg(long, value_parser = crate::closed_loop::parse_variant)]
    pub plant: Option<rorag_plant::PlantVariant>,
    /// The sensor has no load cell: publish no axial load (NaN), neither
    /// the plant's nor the walk's `axial_load_n` column.
    #[arg(long)]
    pub no_load_cell: bool,
    /// With `--plant`: write the simulated knee's recording (MCAP: the
    /// wearer's knee, the plant's knee and state per tick) to this file
    /// when the walk ends.
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// `rorag sim`: the walk (or the synthetic walker) published at the rate,
/// with the faults asked for, until its end, `--duration-s` or a signal.
pub fn sim_command(args: SimArgs) -> Result<(), CliError> {
    let SimArgs {
        input,
        instance,
        root_dir,
        rate_hz,
        speed,
        duration_s,
        cycle_time_s,
        noise_deg,
        drop_probability,
        silence,
        nan,
        first_sequence,
        seed,
        wait_for_daemon_s,
        fifo_priority,
        plant,
        no_load_cell,
        record,
    } = args;
    if !(0..=99).contains(&fifo_priority) {
        return Err(CliError::Usage(
            "--fifo-priority must be within [0, 99]".into(),
        ));
    }
    let mut faults = Vec::new();
    for s in &silence {
        faults.push(Fault::parse(FaultKind::Silence, s).map_err(CliError::Usage)?);
    }
    for s in &nan {
        faults.push(Fault::parse(FaultKind::Nan, s).map_err(CliError::Usage)?);
    }
    let walk = match &input {
        Some(path) => {
            rorag_formats::walk::load_csv(path).map_err(|e| CliError::Usage(e.to_string()))?
        }
        None => {
            let settings = crate::synth::SynthSettings {
                duration_s: duration_s.unwrap_or(60.0) + 1.0,
                rate_hz: 1000.0,
                cycle_time_s,
                noise_deg: 0.0,
                ..Default::default()
            };
            crate::synth::synthesize(&settings).map_err(|e| CliError::Usage(e.to_string()))?
        }
    };
    let mut options = SimOptions::new(&instance);
    options.root_dir = root_dir;
    options.rate_hz = rate_hz;
    options.profile = speed;
    options.duration_s = duration_s;
    options.noise_deg = noise_deg;
    options.drop_probability = drop_probability;
    options.faults = faults;
    options.first_sequence = first_sequence;
    options.seed = seed;
    options.wait_for_subscriber_s = wait_for_daemon_s;
    options.plant = plant;
    options.load_cell = !no_load_cell;
    options.record = record;
    options.validate().map_err(CliError::Usage)?;
    stop_on_signals(&options.stop)?;
    if fifo_priority > 0 {
        rorag_daemon::realtime::apply(&rorag_daemon::daemon_config::RealtimeConfig {
            fifo_priority,
            ..Default::default()
        });
    }
    let summary = run_sim(&walk, &options).map_err(|e| CliError::Failed(e.to_string()))?;
    eprintln!(
        "published {} samples ({} skipped, {} NaN, {} ticks more than a period late), last sequence {}",
        summary.published, summary.skipped, summary.nan, summary.late_ticks, summary.last_sequence
    );
    if plant.is_some() {
        eprintln!("the simulated knee took {} commands", summary.commands);
    }
    Ok(())
}
