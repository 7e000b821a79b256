//! The IMU commands (docs/IMU.md): `rorag calibrate-imu` (a raw log that
//! starts still, then walks -> the mounting config), `rorag imu` (a raw log
//! and that config -> the walk CSV the other commands read) and `rorag
//! synth-imu` (a walk -> a synthetic raw log, [`rorag_imu::synth`]). Outputs
//! are overwritten, as `rorag calibrate` and `rorag replay` do.

use std::path::PathBuf;

use rorag_formats::imu::{
    ImuLog, imu_config_to_commented_toml, load_imu_config, load_imu_csv, write_imu_csv,
    write_thigh_csv,
};
use rorag_formats::walk::{Walk, load_csv, write_csv};
use rorag_imu::synth::{HipMotion, ImuNoise, SynthImuSettings, mounting_from_angles_deg};
use rorag_imu::{CalibrationSettings, Estimator, ImuFlags, SensorConfig};

use crate::error::OfflineError;

fn write_error(path: &std::path::Path) -> impl Fn(std::io::Error) -> OfflineError + '_ {
    move |source| OfflineError::Write {
        path: path.display().to_string(),
        source,
    }
}

/// `rorag calibrate-imu`'s arguments.
#[derive(clap::Args, Debug)]
pub struct CalibrateImuArgs {
    /// Raw IMU log CSV (`t_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s`)
    /// that starts with at least 2 s of standing still, then walks.
    #[arg(long)]
    pub input: PathBuf,
    /// IMU config TOML to write.
    #[arg(long)]
    pub output: PathBuf,
    /// The thigh's angle in the still pose, deg (flexion positive); 0 takes
    /// the standing thigh as vertical.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub standing_thigh_deg: f64,
    /// The accelerometer's configured full scale, g.
    #[arg(long, default_value_t = 8.0)]
    pub acc_full_scale_g: f64,
    /// The gyro's configured full scale, deg/s.
    #[arg(long, default_value_t = 2000.0)]
    pub gyro_full_scale_deg_s: f64,
}

/// `rorag calibrate-imu`: [`rorag_imu::calibrate`] on the log, the
/// commented config written, what it saw on stderr.
pub fn calibrate_imu_command(args: CalibrateImuArgs) -> Result<(), OfflineError> {
    let log = load_imu_csv(&args.input)?;
    let settings = CalibrationSettings {
        standing_thigh_deg: args.standing_thigh_deg,
        sensor: SensorConfig {
            acc_full_scale_m_s2: args.acc_full_scale_g * rorag_imu::config::STANDARD_GRAVITY_M_S2,
            gyro_full_scale_rad_s: args.gyro_full_scale_deg_s.to_radians(),
            ..SensorConfig::default()
        },
        ..CalibrationSettings::default()
    };
    let (config, report) = rorag_imu::calibrate(log.samples(), &settings).map_err(|source| {
        OfflineError::ImuCalibration {
            path: args.input.display().to_string(),
            source,
        }
    })?;
    let [rx, rz] = config.mounting.sensor_position_m;
    let header = format!(
        "RORAG IMU configuration written by `rorag calibrate-imu` {}\nfrom {}: still pose {:.2}..{:.2} s ({} samples), {} walking samples\n(planarity {:.0}, flexion axis {:.1} deg from horizontal, rate skewness {:.2}).\nRead by `rorag imu --config` and Python `rorag.imu_to_thigh`.",
        env!("CARGO_PKG_VERSION"),
        args.input.display(),
        report.still_from_s,
        report.still_until_s,
        report.still_samples,
        report.walking_samples,
        report.planarity,
        report.axis_tilt_deg,
        report.rate_skewness,
    );
    std::fs::write(&args.output, imu_config_to_commented_toml(&config, &header))
        .map_err(write_error(&args.output))?;
    let b = config.mounting.gyro_bias_rad_s.map(f64::to_degrees);
    eprintln!(
        "calibrated: still {:.2}..{:.2} s, {} walking samples, gyro bias ({:.3}, {:.3}, {:.3}) deg/s, g = {:.4} m/s^2, \
         sensor at ({rx:.3}, {rz:.3}) m from the hip -> {}",
        report.still_from_s,
        report.still_until_s,
        report.walking_samples,
        b[0],
        b[1],
        b[2],
        config.mounting.gravity_m_s2,
        args.output.display()
    );
    Ok(())
}

/// `rorag imu`'s arguments.
#[derive(clap::Args, Debug)]
pub struct ImuArgs {
    /// IMU config TOML (as `rorag calibrate-imu` writes it).
    #[arg(long)]
    pub config: PathBuf,
    /// Raw IMU log CSV.
    #[arg(long)]
    pub input: PathBuf,
    /// Walk CSV to write: `t_s,thigh_deg,imu_flags`, one row per input row.
    #[arg(long)]
    pub output: PathBuf,
}

/// The estimator over a whole log: thigh angle and flags per row, and the
/// counters.
pub fn estimate_log(
    config: &rorag_imu::ImuConfig,
    log: &ImuLog,
) -> Result<(Vec<f64>, Vec<u16>, rorag_imu::ImuCounters), OfflineError> {
    let mut estimator = Estimator::new(config).map_err(|e| OfflineError::Usage(e.to_string()))?;
    let mut thigh = Vec::with_capacity(log.len());
    let mut flags = Vec::with_capacity(log.len());
    for s in log.samples() {
        let out = estimator.step(s);
        thigh.push(out.thigh_deg);
        flags.push(out.flags.0);
    }
    Ok((thigh, flags, estimator.counters()))
}

/// `rorag imu`: the estimator on every row, the thigh CSV written, the
/// flagged rows counted on stderr.
pub fn imu_command(args: ImuArgs) -> Result<(), OfflineError> {
    let config = load_imu_config(&args.config)?;
    let log = load_imu_csv(&args.input)?;
    let (thigh, flags, c) = estimate_log(&config, &log)?;
    write_thigh_csv(&args.output, &log.t_s, &thigh, &flags).map_err(write_error(&args.output))?;
    eprintln!(
        "wrote {} rows -> {} ({} invalid, {} refused times, {} gaps, {} restarts; saturated acc {} gyro {}, dead axis acc {} gyro {}, non-finite {}, acc unused {}, gyro held {}); imu_flags bits: {}",
        log.len(),
        args.output.display(),
        c.invalid,
        c.time_refused,
        c.gaps,
        c.restarts,
        c.acc_saturated,
        c.gyro_saturated,
        c.acc_dead_axis,
        c.gyro_dead_axis,
        c.non_finite,
        c.acc_unused,
        c.gyro_held,
        ImuFlags::NAMES
            .iter()
            .map(|(n, m)| format!("{m}={n}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    Ok(())
}

/// `rorag synth-imu`'s arguments.
#[derive(clap::Args, Debug)]
pub struct SynthImuArgs {
    /// Walk CSV (`t_s,thigh_deg`): the thigh angle to turn into IMU readings.
    #[arg(long)]
    pub input: PathBuf,
    /// Raw IMU log CSV to write.
    #[arg(long)]
    pub output: PathBuf,
    /// Also write the true thigh angle (the walk low-passed at 6 Hz, after
    /// the still pose and ramp) as a walk CSV on the log's time base.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The sensor's orientation on the thigh: `ROLL:PITCH:YAW`, deg
    /// (`R_TS = Rz(yaw) Ry(pitch) Rx(roll)`).
    #[arg(long, default_value = "35:-60:140", allow_hyphen_values = true)]
    pub mounting: String,
    /// The sensor's position from the hip, `X:Z` m (x forward, z up).
    #[arg(long, default_value = "0.06:-0.22", allow_hyphen_values = true)]
    pub sensor_position: String,
    /// Still pose before the walk, s.
    #[arg(long, default_value_t = 5.0)]
    pub stand_s: f64,
    /// Gyro bias on every axis, deg/s.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub gyro_bias_deg_s: f64,
    /// The hip's vertical excursion, m peak to peak, twice a stride (lowest
    /// at heel strike); needs the walk's `<stem>_events.csv` (else the hip
    /// stays fixed, said on stderr). 0: a fixed hip.
    #[arg(long, default_value_t = 0.05)]
    pub hip_vertical_m: f64,
}

fn numbers<const N: usize>(text: &str, what: &str) -> Result<[f64; N], OfflineError> {
    let parts: Vec<f64> = text
        .split(':')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| OfflineError::Usage(format!("--{what}: `{text}` is not {N} numbers a:b")))?;
    parts
        .try_into()
        .map_err(|_| OfflineError::Usage(format!("--{what}: `{text}` is not {N} numbers a:b")))
}

/// `rorag synth-imu`: [`rorag_imu::synth::synthesize_imu`] on the walk,
/// with a BMI160's noise, the given bias, mounting and position.
pub fn synth_imu_command(args: SynthImuArgs) -> Result<(), OfflineError> {
    let walk = load_csv(&args.input)?;
    let [roll, pitch, yaw] = numbers::<3>(&args.mounting, "mounting")?;
    let position = numbers::<2>(&args.sensor_position, "sensor-position")?;
    let hip = if args.hip_vertical_m > 0.0 {
        let strikes = match rorag_formats::data::events_file(&args.input) {
            Some(p) => rorag_formats::events::load_events(&p)?
                .times(rorag_formats::events::EventKind::HeelStrike),
            None => Vec::new(),
        };
        if strikes.len() >= 2 {
            Some(HipMotion {
                vertical_m: args.hip_vertical_m,
                stride_s: (strikes[strikes.len() - 1] - strikes[0]) / (strikes.len() - 1) as f64,
                lowest_at_s: strikes[0],
            })
        } else {
            eprintln!("no heel-strike events beside the walk: the hip stays fixed");
            None
        }
    } else {
        None
    };
    let bias = args.gyro_bias_deg_s.to_radians();
    let settings = SynthImuSettings {
        mounting_rows: mounting_from_angles_deg(roll, pitch, yaw),
        sensor_position_m: position,
        stand_s: args.stand_s,
        noise: ImuNoise::bmi160(),
        gyro_bias_rad_s: [bias, -bias, bias],
        hip,
        seed: args.seed,
        ..SynthImuSettings::default()
    };
    let log = rorag_imu::synth::synthesize_imu(&walk.t_s, &walk.thigh_deg, &settings)
        .map_err(|e| OfflineError::Usage(format!("{}: {e}", args.input.display())))?;
    let out = ImuLog {
        t_s: log.t_s.clone(),
        acc_m_s2: log.acc_m_s2.clone(),
        gyro_rad_s: log.gyro_rad_s.clone(),
    };
    write_imu_csv(&args.output, &out).map_err(write_error(&args.output))?;
    if let Some(path) = &args.truth {
        let truth = Walk {
            t_s: log.t_s.clone(),
            thigh_deg: log.thigh_deg.clone(),
            knee_deg: None,
            axial_load_n: None,
        };
        write_csv(path, &truth).map_err(write_error(path))?;
    }
    eprintln!(
        "wrote {} rows -> {} (the walk from row {}, {:.2} s later than in {})",
        out.len(),
        args.output.display(),
        log.walk_from,
        log.walk_offset_s,
        args.input.display()
    );
    Ok(())
}
