//! `rorag demo`: the daemon (`rorag run`) and the simulator (`rorag sim`)
//! as two real processes started by this one, talking over real iceoryx2
//! services under a private instance prefix (`rorag-demo-<pid>`); about 20 s
//! of walking with a speed change and a stop (~4 s of quiet standing, then a
//! restart), recorded to `demo.mcap`, then a report: synchronization
//! metrics (MODEL.md §8) of the walking periods against the previous-cycle
//! baseline re-run on the same recorded input, knee RMSE, the standing
//! figures (knee_ref deviation, thigh_ref range, share at `i_safe_a`, time
//! from the first motion to lock), loop latency, rejected samples, recorder
//! drops, and the bit-identical replay check.
//!
//! Closed loop by default (`--plant bench`): the simulator's knee is
//! `rorag-plant`'s, moved by the daemon's commands, with the pylon's load
//! cell (`--no-load-cell`: without); the sensor's knee is the plant's. The
//! default is the bench (the paper's thigh simulator), not `walk`: with the
//! damper law as it is, the `walk` plant's knee hardly leaves full
//! extension in swing (offline too: `rorag replay --plant walk`, and
//! BENCHMARKS.md "Closed loop"), which shows the law's limit but not the
//! loop; `--plant walk` runs it. The
//! simulator records the wearer's knee and the plant's state beside the
//! daemon's recording (`<output stem>.sim.mcap`, [`rorag_record::plant`]),
//! and the report adds the closed-loop figures of `rorag evaluate --plant`
//! ([`closed_loop`]). `--plant none`: open loop, the walk's own knee is the
//! sensor's.
//!
//! `--chain` ([`chain`]): the sensor side too, without hardware: the
//! played walk as a raw IMU log played into a fake IIO device, read by
//! `rorag bridge imu`, the daemon's commands written by `rorag bridge
//! damper` to a fake PWM tree; all real processes, the report as above
//! (open loop on the knee: the IMU bridge has no knee sensor) plus the
//! chain's figures.
//!
//! The played walk is made here: the walk resampled at the sample rate
//! through the speed profile, then [`rorag_analysis::scenario::stop_and_go`]
//! at [`DEMO_STOP_FRACTION`] of the walking time; the simulator plays it
//! as is (constant speed), for the walking time plus the stand.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use rorag_analysis::warp::SpeedProfile;

use crate::error::CliError;
use crate::error::stop_on_signals;
use rorag_daemon::daemon_config::{RunConfig, RunTables};

mod chain;
mod closed_loop;
mod processes;
mod report;

pub use chain::{ChainReport, print_chain};

use processes::{Daemon, Launch, SimPlant, start_sim, stop_both, watch};
pub use report::{DemoReport, Latency, analyse, print_report};

/// Seconds at the start used for calibration (constant speed there).
pub const DEMO_CALIBRATION_S: f64 = 8.0;
/// `SCHED_FIFO` priority of the demo's control loop (the simulator gets one more).
pub const DEMO_LOOP_PRIORITY: i32 = 50;
/// Largest knee delay searched, s.
pub const DEMO_MAX_LAG_S: f64 = 0.3;
/// Length of the demo's stop, s: a stop of about 4 s of standing, then a
/// restart, shows both the standing figures and the return to walking.
pub const DEMO_STAND_S: f64 = 4.0;
/// The stop starts at the first mid-stance after this share of the walking
/// time: after the default speed ramp (8-12 s of 20 s), leaving 40 % of the
/// walk (8 s, about 8 strides at the demo's cadence) for the restart.
pub const DEMO_STOP_FRACTION: f64 = 0.6;

/// `rorag demo` settings: the subcommand's arguments (the field docs are
/// its help, the defaults its defaults).
#[derive(Debug, Clone, clap::Args)]
pub struct DemoOptions {
    /// Recording to write (refused if it exists). Default: `demo.mcap`, or
    /// the first of `demo-2.mcap`, `demo-3.mcap`, ... whose files are free
    /// (a recording is never overwritten).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Replay this real walk (CSV) instead of the synthetic walker.
    #[arg(long, alias = "walk")]
    pub input: Option<PathBuf>,
    /// Walking time, s.
    #[arg(long, default_value_t = 20.0)]
    pub duration_s: f64,
    /// Speed profile (default: a ramp from 1.0 to 1.25 between 8 s and 12 s).
    #[arg(long)]
    pub speed: Option<SpeedProfile>,
    /// Sample rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Length of the stop (quiet standing at the first mid-stance after 60 % of the walking time), s; 0: no stop.
    #[arg(long, default_value_t = DEMO_STAND_S)]
    pub stand_s: f64,
    /// The knee the daemon's current moves: `bench` (simulated, a fixed
    /// hip: the paper's thigh simulator), `walk` (simulated, the hip moving
    /// and body weight on the foot) or `none` (open loop: the walk's
    /// recorded knee is the sensor's).
    #[arg(long, value_enum, default_value_t = DemoPlant::Bench)]
    pub plant: DemoPlant,
    /// The simulated knee has no load cell: the samples carry no axial load.
    #[arg(long)]
    pub no_load_cell: bool,
    /// Serve the live view while the demo runs: open `ws://127.0.0.1:8765`
    /// in Foxglove (layout: docs/foxglove/rorag-layout.json).
    #[arg(long)]
    pub live: bool,
    /// The whole chain without hardware: the walk as raw IMU samples into
    /// a fake IIO device, `rorag bridge imu`, the daemon, `rorag bridge
    /// damper` on a fake PWM tree (open loop on the knee).
    #[arg(long)]
    pub chain: bool,
}

/// `rorag demo --plant`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DemoPlant {
    /// `rorag-plant`'s `bench` variant: a fixed hip (the paper's thigh simulator).
    Bench,
    /// `rorag-plant`'s `walk` variant: the hip moving, body weight on the foot.
    Walk,
    /// No simulated knee: open loop on the walk's recorded knee.
    None,
}

impl DemoPlant {
    /// The plant variant, None for open loop.
    pub fn variant(self) -> Option<rorag_plant::PlantVariant> {
        match self {
            Self::Walk => Some(rorag_plant::PlantVariant::Walk),
            Self::Bench => Some(rorag_plant::PlantVariant::Bench),
            Self::None => None,
        }
    }
}

/// The first default recording name (`demo.mcap`, `demo-2.mcap`, ...)
/// whose file and simulated knee's file are both free; `--output` as
/// given.
fn output_path(options: &DemoOptions) -> PathBuf {
    if let Some(p) = &options.output {
        return p.clone();
    }
    let free = |p: &PathBuf| !p.exists() && !sim_recording_path(p).exists();
    std::iter::once(PathBuf::from("demo.mcap"))
        .chain((2..10_000).map(|k| PathBuf::from(format!("demo-{k}.mcap"))))
        .find(free)
        .unwrap_or_else(|| PathBuf::from("demo.mcap"))
}

impl DemoOptions {
    /// The recording this run writes (resolved by [`demo`]: `output` is set
    /// there).
    fn recording(&self) -> &std::path::Path {
        self.output
            .as_deref()
            .unwrap_or(std::path::Path::new("demo.mcap"))
    }
}

/// Where the simulator records the simulated knee: `<output stem>.sim.mcap`
/// beside the daemon's recording.
pub fn sim_recording_path(output: &std::path::Path) -> PathBuf {
    output.with_extension("sim.mcap")
}

/// Default demo speed profile: constant, a ramp to 25 % faster, constant.
pub const DEFAULT_SPEED: SpeedProfile = SpeedProfile::Ramp {
    from: 1.0,
    to: 1.25,
    start_s: 8.0,
    end_s: 12.0,
};

fn failed(e: impl std::fmt::Display) -> CliError {
    CliError::Failed(e.to_string())
}

/// Runs the demo and prints its report; `Ok` also when metrics are poor
/// (they are reported, not judged).
///
/// The walk to play and the daemon's configuration (calibrated on the
/// walk), the daemon and the simulator as real processes watched until the
/// walk is played, then the report on the recording they made.
pub fn demo(options: &DemoOptions) -> Result<DemoReport, CliError> {
    let resolved = DemoOptions {
        output: Some(output_path(options)),
        // The chain's sensor has no knee: open loop.
        plant: if options.chain {
            DemoPlant::None
        } else {
            options.plant
        },
        ..options.clone()
    };
    let options = &resolved;
    let profile = check_options(options)?;
    let source = load_walk(options, &profile)?;
    let core = calibrate_start(&source.walk)?;
    let instance = format!("rorag-demo-{}", std::process::id());
    // The demo's own iceoryx2 domain, in its private working directory
    // (or a short directory of its own beside it): the daemon and the
    // simulator name it, nothing of the service's is touched.
    let work_dir = std::env::temp_dir().join(format!("rorag-demo-{}", std::process::id()));
    let root_dir = demo_root_dir(&work_dir)?;
    // Real-time scheduling when permitted (root, CAP_SYS_NICE, LimitRTPRIO):
    // the simulator (the "sensor") above the control loop, as on the knee.
    let fifo = rorag_daemon::realtime::fifo_permitted();
    let config = run_config(options, &core, &instance, &root_dir, fifo);
    let played = play(&source.walk, options, &profile);
    print_intro(
        options,
        &source.name,
        &profile,
        &instance,
        &played,
        fifo,
        &core,
    );
    let work = write_work_files(&work_dir, &core, &config, &played.walk)?;

    let interrupted = Arc::new(AtomicBool::new(false));
    stop_on_signals(&interrupted)?;
    let launch = Launch {
        exe: std::env::current_exe().map_err(failed)?,
        log_level: std::env::var("RORAG_LOG").unwrap_or_else(|_| "warn".into()),
        instance,
        root_dir,
        fifo,
    };
    let sim_plant = options.plant.variant().map(|variant| SimPlant {
        variant,
        load_cell: !options.no_load_cell,
        record: sim_recording_path(options.recording()),
    });
    if options.chain {
        let report = demo_chain(
            options,
            &core,
            &config,
            &played,
            &profile,
            &work,
            &launch,
            &interrupted,
        );
        // Its processes are stopped (dropped) by now, whatever happened.
        if report.is_err() {
            clean_up(&work, &launch.root_dir);
        }
        return report;
    }
    let mut daemon = Daemon::start(&launch, &work.config)?;
    let mut sim = start_sim(
        &launch,
        &work,
        options.rate_hz,
        played.play_s,
        sim_plant.as_ref(),
    )?;
    watch(&mut sim, &daemon, &interrupted, &played, &profile);
    let sim_text = stop_both(sim, &mut daemon, &work.sim_log, &interrupted)?;
    // The demo's own node last: then no process of its domain is left.
    drop(daemon);

    let report = read_back(
        options,
        &core,
        &played.standing,
        &sim_text,
        sim_plant.as_ref(),
    )?;
    // Both processes are gone: the demo's domain leaves nothing behind.
    clean_up(&work, &launch.root_dir);
    print_report(&report);
    if report.deadline_misses > 0 {
        println!(
            "note: deadline misses ({}) are pauses of the sample stream longer than {} ms (a late simulator \
             on a loaded machine); each time the daemon went to the safe state and back",
            report.deadline_misses, config.daemon.control_loop.deadline_ms
        );
    }
    Ok(report)
}

/// The demo's iceoryx2 domain: `ipc` inside its working directory when
/// that path is short enough for iceoryx2's socket paths
/// ([`rorag_protocol::domain::MAX_ROOT_DIR_BYTES`]: a long `TMPDIR` makes
/// it too long), else a fresh directory of its own (mode 0700, created
/// here, never one that was there before) under `$XDG_RUNTIME_DIR` or
/// `/tmp`, whichever gives a path that fits.
fn demo_root_dir(work_dir: &std::path::Path) -> Result<PathBuf, CliError> {
    use std::os::unix::fs::DirBuilderExt;
    let max = rorag_protocol::domain::MAX_ROOT_DIR_BYTES;
    let inside = work_dir.join("ipc");
    if inside.as_os_str().len() <= max {
        return Ok(inside);
    }
    let pid = std::process::id();
    let bases: Vec<PathBuf> = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .filter(|d| d.is_absolute())
        .into_iter()
        .chain([PathBuf::from("/tmp")])
        .collect();
    for base in &bases {
        for n in 0..100u32 {
            let dir = base.join(format!("rorag-demo-{pid}-{n}"));
            if dir.as_os_str().len() > max {
                break;
            }
            match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
                Ok(()) => return Ok(dir),
                // Someone else's (or a leftover): never reused.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(_) => break,
            }
        }
    }
    Err(CliError::Failed(format!(
        "no directory for the demo's iceoryx2 domain: {} is longer than the {max} bytes \
         iceoryx2's socket paths allow below it, and none could be created under {} \
         (set TMPDIR to a shorter directory)",
        inside.display(),
        bases
            .iter()
            .map(|b| b.display().to_string())
            .collect::<Vec<_>>()
            .join(" or ")
    )))
}

/// The demo's domain (`root_dir`, [`demo_root_dir`]) and working directory
/// removed (every process gone).
fn clean_up(work: &WorkFiles, root_dir: &std::path::Path) {
    if let Ok(domain) = rorag_protocol::Domain::new(root_dir) {
        domain.remove_leftovers(std::path::Path::new(rorag_protocol::domain::SHM_DIR));
    }
    let _ = std::fs::remove_dir_all(root_dir);
    let _ = std::fs::remove_dir_all(&work.dir);
}

/// `--chain`: the IMU log of the played walk into the fake IIO device, the
/// damper bridge first (holding `i_safe_a` before the daemon's first
/// command, as its unit is ordered), the daemon, the IMU bridge and the
/// writer; stopped sensor first, then the daemon, then the damper bridge;
/// the report and the chain's figures.
#[allow(clippy::too_many_arguments)]
fn demo_chain(
    options: &DemoOptions,
    core: &rorag_core::Config,
    config: &RunConfig,
    played: &Played,
    profile: &SpeedProfile,
    work: &WorkFiles,
    launch: &processes::Launch,
    interrupted: &Arc<AtomicBool>,
) -> Result<DemoReport, CliError> {
    let (source, imu) = chain::make_log(played, 1)?;
    let log = source.log;
    let files = chain::write_files(work, &imu, options.rate_hz, launch.fifo)?;
    println!(
        "chain: {} raw IMU samples ({:.1} s standing still and {:.1} s of ramp first, for the mounting's \
         calibration) into a fake IIO device (BMI160 layout, a FIFO for /dev/iio:device0); rorag bridge imu \
         -> rorag run -> rorag bridge damper on a fake PWM tree",
        log.t_s.len(),
        chain::CHAIN_STAND_S,
        log.walk_offset_s - chain::CHAIN_STAND_S,
    );
    let damper = chain::start_damper(launch, &files)?;
    let mut daemon = Daemon::start(launch, &work.config)?;
    let mut ch = chain::start(launch, files, damper, log.clone(), interrupted.clone())?;
    println!("chain: device {}", ch.device_dir().display());
    // The walk is played after the still pose and the ramp.
    let shifted = |ivs: &[rorag_analysis::scenario::StandingInterval]| -> Vec<_> {
        ivs.iter()
            .map(|iv| rorag_analysis::scenario::StandingInterval {
                last_motion_s: iv.last_motion_s + log.walk_offset_s,
                next_motion_s: iv.next_motion_s + log.walk_offset_s,
            })
            .collect()
    };
    let watched = Played {
        walk: played.walk.clone(),
        standing: shifted(&played.standing),
        play_s: played.play_s + log.walk_offset_s,
    };
    watch(&mut ch, &daemon, interrupted, &watched, profile);
    let wrote = ch.join_writer();
    let sensor = ch.stop_sensor();
    std::thread::sleep(std::time::Duration::from_millis(100));
    let daemon_exit = daemon.stop();
    let duty = ch.stop_actuator();
    wrote?;
    sensor?;
    let duty = duty?;
    if daemon_exit != "exit status: 0" {
        return Err(failed(format!(
            "the daemon did not stop cleanly ({daemon_exit})"
        )));
    }
    drop(daemon);
    let text = format!(
        "published {} samples (rorag bridge imu)",
        ch.last_imu.published
    );
    let report = read_back(options, core, &watched.standing, &text, None)?;
    let files = vec![options.recording().to_path_buf()];
    let rec = rorag_record::read(&files).map_err(failed)?;
    let chain_report = chain::figures(
        &rec,
        core,
        &ch,
        &log,
        played,
        &report.standing_intervals,
        duty,
    )?;
    drop(ch);
    clean_up(work, &launch.root_dir);
    print_report(&report);
    print_chain(&chain_report);
    if report.deadline_misses > 0 {
        println!(
            "note: deadline misses ({}) are pauses of the sample stream longer than {} ms",
            report.deadline_misses, config.daemon.control_loop.deadline_ms
        );
    }
    Ok(report)
}

/// Refuses settings out of range before anything starts; returns the speed
/// profile in force.
fn check_options(options: &DemoOptions) -> Result<SpeedProfile, CliError> {
    if !(options.duration_s.is_finite() && (5.0..=3600.0).contains(&options.duration_s)) {
        return Err(CliError::Usage(
            "demo duration must be within [5, 3600] s".into(),
        ));
    }
    let profile = options.speed.unwrap_or(DEFAULT_SPEED);
    if !profile.is_valid() {
        return Err(CliError::Usage(
            "speed profile rates must be within [0.2, 5]".into(),
        ));
    }
    if !(options.stand_s.is_finite() && (0.0..=600.0).contains(&options.stand_s)) {
        return Err(CliError::Usage(
            "demo stand must be within [0, 600] s".into(),
        ));
    }
    if !(options.rate_hz.is_finite() && (10.0..=10_000.0).contains(&options.rate_hz)) {
        return Err(CliError::Usage(
            "demo rate must be within [10, 10000] Hz".into(),
        ));
    }
    // The daemon never overwrites a recording (it would run unrecorded):
    // say so before anything starts.
    let sim = options
        .plant
        .variant()
        .map(|_| sim_recording_path(options.recording()));
    for file in std::iter::once(options.recording().to_path_buf()).chain(sim) {
        if file.exists() {
            return Err(CliError::Usage(format!(
                "{} exists: a recording is never overwritten (remove it or choose another --output)",
                file.display()
            )));
        }
    }
    Ok(profile)
}

/// The walk the demo starts from, and how the intro names it.
struct Source {
    walk: rorag_formats::walk::Walk,
    name: String,
}

/// The `--input` walk, or the synthetic walker long enough for the walking
/// time at the profile's fastest rate (with a margin).
fn load_walk(options: &DemoOptions, profile: &SpeedProfile) -> Result<Source, CliError> {
    let max_rate = [0.0, 1.0, 2.0, 5.0]
        .iter()
        .map(|f| profile.rate(f * options.duration_s / 5.0))
        .fold(1.0f64, f64::max)
        .max(profile.rate(options.duration_s));
    Ok(match &options.input {
        Some(p) => Source {
            walk: rorag_formats::walk::load_csv(p).map_err(|e| CliError::Usage(e.to_string()))?,
            name: p.display().to_string(),
        },
        None => {
            let s = crate::synth::SynthSettings {
                duration_s: options.duration_s * max_rate.max(1.0) * 1.3 + 2.0,
                rate_hz: 1000.0,
                cycle_time_s: 1.1,
                noise_deg: 0.3,
                ..Default::default()
            };
            Source {
                walk: crate::synth::synthesize(&s).map_err(failed)?,
                name: "the synthetic walker".to_string(),
            }
        }
    })
}

/// The core configuration calibrated on the walk's first
/// [`DEMO_CALIBRATION_S`] (constant speed there, whatever the profile).
fn calibrate_start(walk: &rorag_formats::walk::Walk) -> Result<rorag_core::Config, CliError> {
    let cal_window = walk.window(0.0, DEMO_CALIBRATION_S);
    let cal = rorag_analysis::calibrate::calibrate(&cal_window.as_core(), None).map_err(|e| {
        failed(format!(
            "calibration on the first {DEMO_CALIBRATION_S} s failed: {e}"
        ))
    })?;
    Ok(cal.config())
}

/// The daemon's configuration: `core`, the demo's private instance, the
/// recording to `--output`, and FIFO scheduling when `fifo`.
fn run_config(
    options: &DemoOptions,
    core: &rorag_core::Config,
    instance: &str,
    root_dir: &std::path::Path,
    fifo: bool,
) -> RunConfig {
    let mut daemon = RunTables::default();
    daemon.ipc.instance = instance.to_string();
    daemon.ipc.root_dir = root_dir.to_string_lossy().into_owned();
    daemon.recorder.enabled = true;
    daemon.recorder.path = options.recording().to_string_lossy().into_owned();
    // A one-shot run: `--output` is the file itself, not a run's stem.
    daemon.recorder.naming = rorag_daemon::daemon_config::RecorderNaming::Exact;
    if fifo {
        daemon.realtime.fifo_priority = DEMO_LOOP_PRIORITY;
    }
    daemon.live.enabled = options.live;
    RunConfig {
        core: core.clone(),
        daemon,
        retired: Vec::new(),
    }
}

/// The walk as the simulator plays it, its stands, and how long it plays.
struct Played {
    walk: rorag_formats::walk::Walk,
    standing: Vec<rorag_analysis::scenario::StandingInterval>,
    /// Walking time plus the stands, s.
    play_s: f64,
}

/// The played walk: through the speed profile at the sample rate, then the
/// stop (the simulator plays it at constant speed).
fn play(walk: &rorag_formats::walk::Walk, options: &DemoOptions, profile: &SpeedProfile) -> Played {
    let stream = crate::sim::resample(walk, options.rate_hz, profile, None);
    let played = rorag_formats::walk::Walk {
        t_s: stream.t_s,
        thigh_deg: stream.thigh_deg,
        knee_deg: walk.knee_deg.as_ref().map(|_| stream.knee_deg),
        axial_load_n: walk.axial_load_n.as_ref().map(|_| stream.axial_load_n),
    };
    let (played, standing) = if options.stand_s > 0.0 {
        let knee: &[f64] = played.knee_deg.as_deref().unwrap_or(&[]);
        match rorag_analysis::scenario::stop_and_go(
            &played.t_s,
            &played.thigh_deg,
            knee,
            DEMO_STOP_FRACTION * options.duration_s,
            options.stand_s,
            &rorag_analysis::scenario::Sway::default(),
        ) {
            Some(sc) => (
                rorag_formats::walk::Walk {
                    knee_deg: played.knee_deg.as_ref().map(|_| sc.knee_deg),
                    t_s: sc.t_s,
                    thigh_deg: sc.thigh_deg,
                    // A recorded load has no standing counterpart to splice
                    // in; with a simulated knee the load is the plant's anyway.
                    axial_load_n: None,
                },
                sc.standing,
            ),
            None => {
                println!("note: no mid-stance to stop at in the walk: no stop");
                (played, Vec::new())
            }
        }
    } else {
        (played, Vec::new())
    };
    let stand_total: f64 = standing
        .iter()
        .map(|iv| iv.next_motion_s - iv.last_motion_s)
        .sum();
    Played {
        walk: played,
        standing,
        play_s: options.duration_s + stand_total,
    }
}

/// What is about to run: the walk, the stop, the scheduling and the
/// calibrated gait.
fn print_intro(
    options: &DemoOptions,
    source: &str,
    profile: &SpeedProfile,
    instance: &str,
    played: &Played,
    fifo: bool,
    core: &rorag_core::Config,
) {
    println!(
        "RORAG demo: {:.0} s of walking from {source} at {:.0} Hz, speed {}, over iceoryx2 (instance `{instance}`)",
        options.duration_s,
        options.rate_hz,
        describe(profile)
    );
    if options.live {
        println!(
            "live view: open ws://{} in Foxglove (Open connection -> Foxglove WebSocket; layout: \
             docs/foxglove/rorag-layout.json)",
            rorag_formats::daemon::DEFAULT_LIVE_BIND
        );
    }
    for iv in &played.standing {
        println!(
            "stop: quiet standing from {:.2} s to {:.2} s of the walk, then walking again",
            iv.last_motion_s, iv.next_motion_s
        );
    }
    println!(
        "knee: {}",
        match options.plant.variant() {
            _ if options.chain =>
                "open loop, not measured (the IMU bridge has no knee sensor): knee_ref is \
                                   scored against the walk's knee"
                    .to_string(),
            Some(v) => format!(
                "closed loop on the simulated `{}` knee (rorag-plant) {} a load cell: the daemon's current moves it, \
                 its angle{} is the sensor's",
                crate::closed_loop::variant_name(v),
                if options.no_load_cell {
                    "without"
                } else {
                    "with"
                },
                if options.no_load_cell {
                    ""
                } else {
                    " and axial load"
                },
            ),
            None => "open loop: the walk's recorded knee is the sensor's".to_string(),
        }
    );
    println!(
        "scheduling: {}",
        if fifo {
            "SCHED_FIFO for the simulator and the control loop"
        } else {
            "default (SCHED_FIFO not permitted: latency includes scheduler noise)"
        }
    );
    println!(
        "calibrated on the first {:.0} s of the walk: T = {:.3} s, T2 = {:.3} s, At = {:.1} deg, mode {}",
        DEMO_CALIBRATION_S,
        core.gait.cycle_time_s,
        core.gait.stance_time_s,
        core.gait.thigh_amplitude_deg,
        core.sync.mode.name()
    );
}

/// The demo's working directory: the config the daemon reads, the walk the
/// simulator plays, and the simulator's log.
struct WorkFiles {
    dir: PathBuf,
    config: PathBuf,
    walk: PathBuf,
    sim_log: PathBuf,
}

/// Writes the daemon's config (commented core sections plus the daemon
/// tables) and the played walk where the two processes read them.
fn write_work_files(
    work: &std::path::Path,
    core: &rorag_core::Config,
    config: &RunConfig,
    played: &rorag_formats::walk::Walk,
) -> Result<WorkFiles, CliError> {
    use std::os::unix::fs::PermissionsExt;
    let work = work.to_path_buf();
    std::fs::create_dir_all(&work)
        .map_err(|e| failed(format!("cannot create {}: {e}", work.display())))?;
    // Ours alone: the demo's iceoryx2 domain lives in it.
    std::fs::set_permissions(&work, std::fs::Permissions::from_mode(0o700))
        .map_err(|e| failed(format!("cannot make {} private: {e}", work.display())))?;
    rorag_protocol::domain::check_private_dir(&work).map_err(failed)?;
    let config_path = work.join("demo.toml");
    let mut text = rorag_formats::commented::to_commented_toml(
        core,
        "Written by `rorag demo` (calibrated on the walk's first 8 s).",
    );
    text.push_str("\n# Daemon tables.\n");
    text.push_str(&toml::to_string(&config.daemon).map_err(failed)?);
    std::fs::write(&config_path, &text)
        .map_err(|e| failed(format!("cannot write {}: {e}", config_path.display())))?;
    let walk_path = work.join("walk.csv");
    rorag_formats::walk::write_csv(&walk_path, played)
        .map_err(|e| failed(format!("cannot write {}: {e}", walk_path.display())))?;
    Ok(WorkFiles {
        sim_log: work.join("sim.log"),
        dir: work,
        config: config_path,
        walk: walk_path,
    })
}

/// Reads the recording back, prints what it holds, and computes the report
/// (not yet printed).
fn read_back(
    options: &DemoOptions,
    core: &rorag_core::Config,
    standing: &[rorag_analysis::scenario::StandingInterval],
    sim_text: &str,
    sim_plant: Option<&SimPlant>,
) -> Result<DemoReport, CliError> {
    let files = vec![options.recording().to_path_buf()];
    let mut rec = rorag_record::read(&files).map_err(failed)?;
    if let Some(p) = sim_plant {
        // The simulated knee's own file: its rows join the recording's.
        rorag_record::reader::read_into(&p.record, &mut rec, false).map_err(failed)?;
    }
    let final_status = rec.status.last().copied();
    let report = analyse(
        &rec,
        core,
        final_status.map_or(0, |s| s.recorder_drops),
        standing,
        options.rate_hz,
    )?;
    let bytes = std::fs::metadata(options.recording()).map_or(0, |m| m.len());
    let messages = rec.sensor.len()
        + rec.command.len()
        + rec.timing.len()
        + rec.status.len()
        + rec.params.len();
    if let Some(p) = sim_plant {
        let bytes = std::fs::metadata(&p.record).map_or(0, |m| m.len());
        println!(
            "simulated knee: {} ({} rows, {:.1} MB: the wearer's knee, the plant's knee and state)",
            p.record.display(),
            rec.plant.len(),
            bytes as f64 / 1e6
        );
    }
    println!(
        "recording: {} ({} messages, {:.1} MB); simulator: {}",
        options.recording().display(),
        messages,
        bytes as f64 / 1e6,
        sim_text
            .lines()
            .rev()
            .find(|l| l.starts_with("published"))
            .unwrap_or("?")
    );
    Ok(report)
}

/// The `--speed` argument for `profile` (the format `SpeedProfile` parses).
pub fn profile_arg(p: &SpeedProfile) -> String {
    match *p {
        SpeedProfile::Constant(r) => format!("constant:{r}"),
        SpeedProfile::Ramp {
            from,
            to,
            start_s,
            end_s,
        } => format!("ramp:{from}:{to}:{start_s}:{end_s}"),
        SpeedProfile::Step {
            before,
            after,
            at_s,
        } => format!("step:{before}:{after}:{at_s}"),
    }
}

fn describe(p: &SpeedProfile) -> String {
    match *p {
        SpeedProfile::Constant(r) => format!("constant x{r}"),
        SpeedProfile::Ramp {
            from,
            to,
            start_s,
            end_s,
        } => {
            format!("x{from} ramping to x{to} between {start_s} s and {end_s} s")
        }
        SpeedProfile::Step {
            before,
            after,
            at_s,
        } => format!("x{before} stepping to x{after} at {at_s} s"),
    }
}
