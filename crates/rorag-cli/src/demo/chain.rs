//! `rorag demo --chain`: the whole chain without hardware. The played walk
//! becomes a raw IMU log (`rorag_imu::synth`, as `rorag synth-imu`: BMI160
//! noise, a gyro bias, an arbitrary mounting, the hip bouncing), the
//! mounting is calibrated from the log (as `rorag calibrate-imu`), and this
//! process plays the log into a fake IIO device (a sysfs tree and a FIFO
//! for `/dev/iio:deviceN`, scans laid out as a BMI160's: six `le:s16/16>>0`
//! channels and the `le:s64/64>>0` timestamp, stamped with
//! `CLOCK_MONOTONIC` at the write). Real processes read it: `rorag bridge
//! imu` (the estimator, `P/sensor`), `rorag run` (the daemon) and `rorag
//! bridge damper` on a fake PWM tree (`duty_cycle` written per command).
//!
//! The chain is open loop on the knee (the IMU bridge has no knee source:
//! the samples carry NaN), so the knee's figures are `knee_ref` against the
//! walk's knee, joined by sequence number (the bridge numbers every scan).
//! Beside the demo's report: the thigh estimate against the walk's (the
//! log's truth), the chain against `rorag replay` of the same walk's true
//! thigh (cycle and knee RMSE), the IMU bridge's and the damper bridge's
//! accounts, and the whole chain's latency, FIFO write -> PWM duty written
//! (the damper bridge's `e2e`: the command's sample stamp is the write's).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use rorag_imu::synth::{HipMotion, SynthImu, SynthImuSettings, mounting_from_angles_deg};
use rorag_protocol::services::{self as ipc, Ipc};
use rorag_protocol::{
    DamperBridgeServices, DamperBridgeStatus, ImuBridgeServices, ImuBridgeStatus,
};

use super::processes::{Child, Launch};
use super::{Played, WorkFiles, failed};
use crate::error::CliError;

/// The fake IMU's mounting on the socket, roll/pitch/yaw deg: far from the
/// thigh's axes, as a socket allows (the calibration finds it).
pub const CHAIN_MOUNTING_DEG: (f64, f64, f64) = (35.0, -60.0, 140.0);

/// Standing still before the walk, s: the calibration needs 2 s
/// (docs/IMU.md §3), with room.
pub const CHAIN_STAND_S: f64 = 3.0;

/// Standard gravity, m/s^2 (CGPM 1901).
const G: f64 = 9.80665;

/// Accelerometer full scale of the fake device: 8 g over 2^15 LSB
/// (BMI160 ranges, BST-BMI160-DS000 Table 1), m/s^2 per LSB.
const ACC_SCALE: f64 = 8.0 * G / 32768.0;

/// Gyroscope full scale: 2000 deg/s over 2^15 LSB (Table 2), rad/s per LSB.
const GYRO_SCALE: f64 = 2000.0 * std::f64::consts::PI / 180.0 / 32768.0;

/// The log and where it was played.
pub(super) struct ChainSource {
    /// The raw IMU log (still pose and ramp, then the played walk).
    pub(super) log: SynthImu,
}

/// The synthetic log of the played walk and its calibration.
pub(super) fn make_log(
    played: &Played,
    seed: u64,
) -> Result<(ChainSource, rorag_imu::ImuConfig), CliError> {
    let (r, p, y) = CHAIN_MOUNTING_DEG;
    let w = &played.walk;
    let stride_s = 1.1;
    let settings = SynthImuSettings {
        mounting_rows: mounting_from_angles_deg(r, p, y),
        sensor_position_m: [0.06, -0.22],
        stand_s: CHAIN_STAND_S,
        ramp_s: 1.5,
        gyro_bias_rad_s: [
            0.5f64.to_radians(),
            -0.5f64.to_radians(),
            0.5f64.to_radians(),
        ],
        hip: Some(HipMotion {
            vertical_m: 0.05,
            stride_s,
            lowest_at_s: w.t_s[0],
        }),
        seed,
        ..SynthImuSettings::default()
    };
    let log = rorag_imu::synth::synthesize_imu(&w.t_s, &w.thigh_deg, &settings).map_err(failed)?;
    let samples = (0..log.t_s.len()).map(|i| rorag_imu::ImuSample {
        t_s: log.t_s[i],
        acc_m_s2: log.acc_m_s2[i],
        gyro_rad_s: log.gyro_rad_s[i],
    });
    let (imu, _) = rorag_imu::calibrate(samples, &rorag_imu::CalibrationSettings::default())
        .map_err(|e| failed(format!("the chain's IMU log does not calibrate: {e}")))?;
    Ok((ChainSource { log }, imu))
}

/// The fake device's and the bridges' files in the work directory.
pub(super) struct ChainFiles {
    sysfs_root: PathBuf,
    fifo: PathBuf,
    pwm_root: PathBuf,
    imu_bridge: PathBuf,
    damper_bridge: PathBuf,
    imu_log: PathBuf,
    damper_log: PathBuf,
}

/// Writes the fake IIO tree (and its FIFO), the fake PWM tree, the IMU
/// file and both bridges' files.
pub(super) fn write_files(
    work: &WorkFiles,
    imu: &rorag_imu::ImuConfig,
    rate_hz: f64,
    fifo: bool,
) -> Result<ChainFiles, CliError> {
    // With SCHED_FIFO the sensor above the control loop (as the simulator
    // is) and the damper bridge at the loop's priority.
    let realtime = |p: i32| {
        if fifo {
            format!("[realtime]\nfifo_priority = {p}\n")
        } else {
            String::new()
        }
    };
    let io = |p: &Path, e: std::io::Error| failed(format!("{}: {e}", p.display()));
    let write = |p: PathBuf, v: &str| std::fs::write(&p, v).map_err(|e| io(&p, e));
    let sysfs_root = work.dir.join("sys-bus-iio");
    let d = sysfs_root.join("iio:device0");
    let se = d.join("scan_elements");
    let dev = work.dir.join("dev");
    for dir in [&se, &d.join("buffer"), &dev] {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    }
    write(d.join("name"), "bmi160\n")?;
    write(d.join("sampling_frequency"), &format!("{rate_hz}\n"))?;
    write(d.join("current_timestamp_clock"), "monotonic\n")?;
    write(d.join("in_accel_scale"), &format!("{ACC_SCALE:.9}\n"))?;
    write(d.join("in_anglvel_scale"), &format!("{GYRO_SCALE:.9}\n"))?;
    write(d.join("buffer/enable"), "0\n")?;
    write(d.join("buffer/length"), "0\n")?;
    for (i, name) in CHANNEL_ORDER.iter().enumerate() {
        write(se.join(format!("in_{name}_en")), "1\n")?;
        write(se.join(format!("in_{name}_index")), &format!("{i}\n"))?;
        write(se.join(format!("in_{name}_type")), "le:s16/16>>0\n")?;
    }
    write(se.join("in_timestamp_en"), "1\n")?;
    write(se.join("in_timestamp_index"), "6\n")?;
    write(se.join("in_timestamp_type"), "le:s64/64>>0\n")?;
    let fifo = dev.join("iio:device0");
    let c = std::ffi::CString::new(fifo.to_string_lossy().as_bytes()).map_err(failed)?;
    // SAFETY: a valid C string.
    if unsafe { libc::mkfifo(c.as_ptr(), 0o600) } != 0 {
        return Err(io(&fifo, std::io::Error::last_os_error()));
    }
    // The PWM tree of an exported channel (period, duty 0, disabled).
    let pwm_root = work.dir.join("sys-class-pwm");
    let ch = pwm_root.join("pwmchip0/pwm0");
    std::fs::create_dir_all(&ch).map_err(|e| io(&ch, e))?;
    for (f, v) in [("export", ""), ("unexport", ""), ("npwm", "1\n")] {
        write(pwm_root.join("pwmchip0").join(f), v)?;
    }
    for (f, v) in [("period", "0\n"), ("duty_cycle", "0\n"), ("enable", "0\n")] {
        write(ch.join(f), v)?;
    }
    let imu_path = work.dir.join("imu.toml");
    write(
        imu_path.clone(),
        &rorag_formats::imu::imu_config_to_commented_toml(
            imu,
            "Written by `rorag demo --chain` (calibrated on its own log).",
        ),
    )?;
    let imu_bridge = work.dir.join("bridge-imu.toml");
    write(
        imu_bridge.clone(),
        &format!(
            "[bridge]\ndaemon_config = {:?}\nstatus_interval_ms = 100.0\n[imu]\nconfig = {:?}\n\
             [iio]\nsysfs_root = {:?}\ndev_root = {:?}\ndevice = \"iio:device0\"\nsampling_frequency_hz = {rate_hz:?}\n{}",
            work.config.display().to_string(),
            imu_path.display().to_string(),
            sysfs_root.display().to_string(),
            dev.display().to_string(),
            realtime(super::DEMO_LOOP_PRIORITY + 1)
        ),
    )?;
    // The damper bridge: i_safe_a, i_max_a and the instance from the
    // daemon's file; a linear example calibration of a 20 kHz PWM up to
    // the daemon's largest current (2 A by default) and beyond.
    let damper_bridge = work.dir.join("bridge-damper.toml");
    write(
        damper_bridge.clone(),
        &format!(
            "[bridge]\ndaemon_config = {:?}\nstatus_interval_ms = 100.0\n[pwm]\nsysfs_root = {:?}\n\
             chip = 0\nchannel = 0\nperiod_ns = 50000\ncalibration = [{{ current_a = 0.0, duty_ns = 0 }}, \
             {{ current_a = 5.0, duty_ns = 50000 }}]\n{}",
            work.config.display().to_string(),
            pwm_root.display().to_string(),
            realtime(super::DEMO_LOOP_PRIORITY)
        ),
    )?;
    Ok(ChainFiles {
        sysfs_root,
        fifo,
        pwm_root,
        imu_log: work.dir.join("bridge-imu.log"),
        damper_log: work.dir.join("bridge-damper.log"),
        imu_bridge,
        damper_bridge,
    })
}

/// The channels in scan order, as the bmi160 driver lists them.
const CHANNEL_ORDER: [&str; 6] = [
    "anglvel_x",
    "anglvel_y",
    "anglvel_z",
    "accel_x",
    "accel_y",
    "accel_z",
];

/// One 24-byte scan: six s16 at 0-10, the s64 stamp at 16.
fn encode(acc: [f64; 3], gyro: [f64; 3], t_ns: u64) -> [u8; 24] {
    let mut scan = [0u8; 24];
    let q = |v: f64, s: f64| (v / s).round().clamp(-32768.0, 32767.0) as i16;
    let values = [
        q(gyro[0], GYRO_SCALE),
        q(gyro[1], GYRO_SCALE),
        q(gyro[2], GYRO_SCALE),
        q(acc[0], ACC_SCALE),
        q(acc[1], ACC_SCALE),
        q(acc[2], ACC_SCALE),
    ];
    for (k, v) in values.iter().enumerate() {
        scan[2 * k..2 * k + 2].copy_from_slice(&v.to_le_bytes());
    }
    scan[16..24].copy_from_slice(&t_ns.to_le_bytes());
    scan
}

/// What the writer played: the stamps of every scan and the FIFO's write
/// end, still open.
type PlayedScans = (Vec<u64>, std::fs::File);

/// The running chain: the device's writer thread and both bridges, and the
/// demo's subscriptions to their statuses.
pub(super) struct Chain {
    imu_status: Subscriber<Ipc, ImuBridgeStatus, ()>,
    damper_status: Subscriber<Ipc, DamperBridgeStatus, ()>,
    _imu_services: ImuBridgeServices,
    _damper_services: DamperBridgeServices,
    _node: Node<Ipc>,
    writer: Option<std::thread::JoinHandle<Result<PlayedScans, String>>>,
    /// The FIFO's write end, open until the IMU bridge stops (its end of
    /// file would be the device lost).
    device: Option<std::fs::File>,
    pub(super) imu_bridge: Child,
    pub(super) damper_bridge: Child,
    pub(super) files: ChainFiles,
    /// The device's stamps of every scan written (when done).
    pub(super) stamps: Vec<u64>,
    pub(super) last_imu: ImuBridgeStatus,
    pub(super) last_damper: DamperBridgeStatus,
}

/// Starts the damper bridge (before the daemon's first command, as its unit
/// is ordered).
pub(super) fn start_damper(launch: &Launch, files: &ChainFiles) -> Result<Child, CliError> {
    Child::spawn(
        std::process::Command::new(&launch.exe)
            .args(["bridge", "damper", "--config"])
            .arg(&files.damper_bridge)
            .env("RORAG_LOG", "info")
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(&files.damper_log).map_err(failed)?),
    )
}

/// Starts the IMU bridge and the writer that plays `log` into the FIFO in
/// real time (stopped early by `interrupted`).
pub(super) fn start(
    launch: &Launch,
    files: ChainFiles,
    damper_bridge: Child,
    log: SynthImu,
    interrupted: std::sync::Arc<AtomicBool>,
) -> Result<Chain, CliError> {
    let domain = rorag_protocol::Domain::new(&launch.root_dir).map_err(failed)?;
    let (node, _) = ipc::create_node_in("rorag-demo-chain", &domain).map_err(failed)?;
    let imu_services = ImuBridgeServices::open(&node, &launch.instance).map_err(failed)?;
    let damper_services = DamperBridgeServices::open(&node, &launch.instance).map_err(failed)?;
    let imu_status = ipc::subscriber(&imu_services.status, 16).map_err(failed)?;
    let damper_status = ipc::subscriber(&damper_services.status, 16).map_err(failed)?;
    let mut cmd = std::process::Command::new(&launch.exe);
    cmd.args(["bridge", "imu", "--config"])
        .arg(&files.imu_bridge)
        .env("RORAG_LOG", "info")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&files.imu_log).map_err(failed)?);
    let imu_bridge = Child::spawn(&mut cmd)?;
    let fifo = files.fifo.clone();
    let realtime = launch.fifo;
    let writer = std::thread::spawn(move || {
        if realtime {
            // The device above everything it feeds (its interrupt would be).
            rorag_daemon::realtime::apply(&rorag_formats::daemon::RealtimeConfig {
                fifo_priority: super::DEMO_LOOP_PRIORITY + 2,
                ..Default::default()
            });
        }
        play(&fifo, &log, &interrupted)
    });
    Ok(Chain {
        imu_status,
        damper_status,
        _imu_services: imu_services,
        _damper_services: damper_services,
        _node: node,
        writer: Some(writer),
        device: None,
        imu_bridge,
        damper_bridge,
        files,
        stamps: Vec::new(),
        last_imu: ImuBridgeStatus::default(),
        last_damper: DamperBridgeStatus::default(),
    })
}

/// Plays `log` into `fifo`: waits (up to 10 s) for the bridge to open it,
/// then one scan per sample at the log's own times from now.
fn play(fifo: &Path, log: &SynthImu, interrupted: &AtomicBool) -> Result<PlayedScans, String> {
    use std::os::fd::AsRawFd as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let until = Instant::now() + Duration::from_secs(10);
    let mut file = loop {
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(fifo)
        {
            Ok(f) => break f,
            Err(_) if Instant::now() < until && !interrupted.load(Ordering::Relaxed) => {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => {
                return Err(format!(
                    "the IMU bridge did not open {}: {e}",
                    fifo.display()
                ));
            }
        }
    };
    // SAFETY: fcntl on our own open descriptor: blocking writes from here.
    unsafe { libc::fcntl(file.as_raw_fd(), libc::F_SETFL, 0) };
    let t0 = rorag_protocol::clock::monotonic_ns();
    let mut stamps = Vec::with_capacity(log.t_s.len());
    for i in 0..log.t_s.len() {
        if interrupted.load(Ordering::Relaxed) {
            break;
        }
        let due = t0 + ((log.t_s[i] - log.t_s[0]) * 1e9).round() as u64;
        rorag_protocol::clock::sleep_until_ns(due);
        let t_ns = rorag_protocol::clock::monotonic_ns();
        file.write_all(&encode(log.acc_m_s2[i], log.gyro_rad_s[i], t_ns))
            .map_err(|e| format!("{}: {e}", fifo.display()))?;
        stamps.push(t_ns);
    }
    Ok((stamps, file))
}

impl super::processes::Player for Chain {
    fn finished(&mut self) -> bool {
        self.take_statuses();
        self.writer.as_ref().is_none_or(|w| w.is_finished())
    }
    // The writer watches the same flag.
    fn interrupt(&mut self) {}
}

impl Chain {
    fn take_statuses(&mut self) {
        while let Ok(Some(s)) = self.imu_status.receive() {
            self.last_imu = *s.payload();
        }
        while let Ok(Some(s)) = self.damper_status.receive() {
            self.last_damper = *s.payload();
        }
    }

    /// The writer's stamps (joined), or its error.
    pub(super) fn join_writer(&mut self) -> Result<(), CliError> {
        if let Some(w) = self.writer.take() {
            let (stamps, file) = w
                .join()
                .map_err(|_| failed("the IIO writer panicked"))?
                .map_err(failed)?;
            self.stamps = stamps;
            self.device = Some(file);
        }
        Ok(())
    }

    /// Stops the IMU bridge (SIGTERM: its last status), after the last
    /// samples went through.
    pub(super) fn stop_sensor(&mut self) -> Result<(), CliError> {
        std::thread::sleep(Duration::from_millis(100));
        self.take_statuses();
        let exit = self.imu_bridge.stop();
        self.device = None;
        std::thread::sleep(Duration::from_millis(20));
        self.take_statuses();
        if exit != "exit status: 0" {
            let text = std::fs::read_to_string(&self.files.imu_log).unwrap_or_default();
            return Err(failed(format!(
                "the IMU bridge did not stop cleanly ({exit}):\n{text}"
            )));
        }
        Ok(())
    }

    /// Stops the damper bridge after the daemon (it holds `i_safe_a` at its
    /// stop); the duty it leaves, ns.
    pub(super) fn stop_actuator(&mut self) -> Result<Option<u64>, CliError> {
        self.take_statuses();
        let exit = self.damper_bridge.stop();
        std::thread::sleep(Duration::from_millis(20));
        self.take_statuses();
        if exit != "exit status: 0" {
            let text = std::fs::read_to_string(&self.files.damper_log).unwrap_or_default();
            return Err(failed(format!(
                "the damper bridge did not stop cleanly ({exit}):\n{text}"
            )));
        }
        let duty = std::fs::read_to_string(self.files.pwm_root.join("pwmchip0/pwm0/duty_cycle"))
            .ok()
            .and_then(|s| s.trim().parse().ok());
        Ok(duty)
    }

    /// The fake device's directory (for the intro).
    pub(super) fn device_dir(&self) -> PathBuf {
        self.files.sysfs_root.join("iio:device0")
    }
}

/// What the chain adds to the demo's report.
#[derive(Debug, Clone)]
pub struct ChainReport {
    /// The IMU bridge's last status.
    pub imu: ImuBridgeStatus,
    /// The damper bridge's last status.
    pub damper: DamperBridgeStatus,
    /// The duty the damper bridge left, ns (its `i_safe_a`).
    pub final_duty_ns: Option<u64>,
    /// The daemon's thigh against the walk's while walking: RMS, max, deg.
    pub thigh_rms_deg: f64,
    /// Largest |error|, deg.
    pub thigh_max_deg: f64,
    /// Cycle RMSE of the chain, s (walking periods).
    pub chain_cycle_rmse_s: f64,
    /// Cycle RMSE of `rorag replay` on the walk's true thigh, same rows, s.
    pub replay_cycle_rmse_s: f64,
    /// Knee RMSE of the chain's `knee_ref` against the walk's knee, deg.
    pub chain_knee_rmse_deg: Option<f64>,
    /// The same of the replay.
    pub replay_knee_rmse_deg: Option<f64>,
    /// Rows compared.
    pub rows: usize,
}

/// The chain's figures from the recording, the log, the played walk and
/// the bridges' accounts; `standing` in recording time (as the report's).
pub(super) fn figures(
    rec: &rorag_record::Recording,
    core: &rorag_core::Config,
    chain: &Chain,
    log: &SynthImu,
    played: &Played,
    standing: &[rorag_analysis::scenario::StandingInterval],
    final_duty_ns: Option<u64>,
) -> Result<ChainReport, CliError> {
    use rorag_analysis::metrics::{knee_metrics, walking_cycle_metrics};
    use std::collections::HashMap;
    let filled;
    let rec = if rec.decimation() > 1 {
        let mut all = rec.clone();
        crate::verify::fill_commands(&mut all).map_err(failed)?;
        filled = all;
        &filled
    } else {
        rec
    };
    let by_step: HashMap<u64, &rorag_record::messages::CommandMsg> = rec
        .command
        .iter()
        .filter(|c| !c.timeout)
        .map(|c| (c.step, c))
        .collect();
    let t_first = rec.sensor.first().map_or(0, |s| s.t_ns);
    // The core on the walk's true thigh, at the device's stamps, on the
    // samples the daemon's core saw (not those it dropped as a stale
    // backlog, docs/FAULTS.md): `rorag replay` of the same input.
    let answered: std::collections::HashSet<u64> = rec
        .sensor
        .iter()
        .filter(|s| !s.dropped && by_step.contains_key(&s.step))
        .map(|s| s.sequence)
        .collect();
    let mut g = rorag_core::Generator::new(core).map_err(failed)?;
    let mut replay_out = HashMap::with_capacity(chain.stamps.len());
    for (i, &t_ns) in chain.stamps.iter().enumerate() {
        if !answered.contains(&(i as u64)) || i >= log.thigh_deg.len() {
            continue;
        }
        let s = rorag_protocol::SensorSample::new(
            i as u64,
            t_ns,
            log.thigh_deg[i],
            f64::NAN,
            rorag_protocol::SENSOR_FLAG_NO_KNEE,
        );
        replay_out.insert(i, g.process(s.to_core()));
    }
    let knee = played.walk.knee_deg.as_deref();
    let (mut t, mut truth, mut c_ref, mut r_ref, mut c_knee, mut r_knee, mut w_knee) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for s in rec.sensor.iter().filter(|s| !s.dropped) {
        let i = s.sequence as usize;
        let (Some(c), Some(r)) = (by_step.get(&s.step), replay_out.get(&i)) else {
            continue;
        };
        if i < log.walk_from || c.status & rorag_core::Status::REJECTED != 0 {
            continue;
        }
        let e = s.thigh_deg - log.thigh_deg[i];
        sum += e * e;
        max = max.max(e.abs());
        n += 1;
        t.push(s.t_ns.saturating_sub(t_first) as f64 * 1e-9);
        truth.push(log.thigh_deg[i]);
        c_ref.push(c.thigh_ref_deg);
        r_ref.push(r.thigh_ref_deg);
        c_knee.push(c.knee_ref_deg);
        r_knee.push(r.knee_ref_deg);
        w_knee.push(
            knee.and_then(|k| k.get(i - log.walk_from).copied())
                .unwrap_or(f64::NAN),
        );
    }
    let chain_cycles = walking_cycle_metrics(&t, &truth, &c_ref, standing, 0.0);
    let replay_cycles = walking_cycle_metrics(&t, &truth, &r_ref, standing, 0.0);
    let walking: Vec<f64> = w_knee
        .iter()
        .zip(&t)
        .map(|(&k, &ts)| {
            let stand = standing.iter().any(|iv| {
                ts >= iv.last_motion_s && ts < iv.next_motion_s + 2.0 * core.gait.cycle_time_s
            });
            if stand { f64::NAN } else { k }
        })
        .collect();
    let has_knee = walking.iter().any(|k| k.is_finite());
    let knee_of = |r: &[f64]| {
        has_knee
            .then(|| knee_metrics(&t, &walking, r, 0.0, super::DEMO_MAX_LAG_S))
            .flatten()
            .map(|m| m.rmse_deg)
    };
    Ok(ChainReport {
        imu: chain.last_imu,
        damper: chain.last_damper,
        final_duty_ns,
        thigh_rms_deg: if n > 0 {
            (sum / n as f64).sqrt()
        } else {
            f64::NAN
        },
        thigh_max_deg: max,
        chain_cycle_rmse_s: chain_cycles.reference.rmse,
        replay_cycle_rmse_s: replay_cycles.reference.rmse,
        chain_knee_rmse_deg: knee_of(&c_knee),
        replay_knee_rmse_deg: knee_of(&r_knee),
        rows: n,
    })
}

/// Prints the chain's figures.
pub fn print_chain(r: &ChainReport) {
    let us = |ns: u64| format!("{:.1} us", ns as f64 / 1e3);
    let i = &r.imu;
    println!(
        "chain: IMU bridge read {} scans, published {} ({} not: no estimate yet or a refused time), \
         {} short reads, {} read errors; bad input: {} gaps, {} saturated, {} dead axis, {} non-finite; \
         read -> published p50 {}, p99 {}",
        i.scans,
        i.published,
        i.not_published,
        i.short_reads,
        i.read_errors,
        i.gaps,
        i.saturated,
        i.dead_axis,
        i.non_finite,
        us(i.publish_p50_ns),
        us(i.publish_p99_ns)
    );
    println!(
        "chain: thigh from the IMU against the walk's while walking ({} samples): RMS {:.3} deg, max {:.3} deg \
         (docs/IMU.md §6: <= 1 deg RMS)",
        r.rows, r.thigh_rms_deg, r.thigh_max_deg
    );
    let pct = |a: f64, b: f64| 100.0 * (a - b) / b;
    println!(
        "chain against `rorag replay` on the walk's true thigh (same samples): cycle RMSE {:.4} s vs {:.4} s ({:+.1} %)",
        r.chain_cycle_rmse_s,
        r.replay_cycle_rmse_s,
        pct(r.chain_cycle_rmse_s, r.replay_cycle_rmse_s)
    );
    match (r.chain_knee_rmse_deg, r.replay_knee_rmse_deg) {
        (Some(c), Some(p)) => println!(
            "chain: knee_ref against the walk's knee (open loop: the IMU bridge has no knee sensor): RMSE {c:.2} deg \
             vs replay {p:.2} deg ({:+.1} %)",
            pct(c, p)
        ),
        _ => println!("chain: no knee in the walk: no knee figures"),
    }
    let d = &r.damper;
    println!(
        "chain: damper bridge wrote {} of {} commands ({} superseded, {} refused, {} timeouts, {} driver errors); \
         FIFO write -> PWM duty written p50 {}, p99 {}, max {}; left at duty {} ns (i_safe_a)",
        d.applied,
        d.commands,
        d.superseded,
        d.refused_sequence + d.refused_layout + d.refused_current,
        d.timeouts,
        d.driver_errors,
        us(d.e2e_p50_ns),
        us(d.e2e_p99_ns),
        us(d.e2e_max_ns),
        r.final_duty_ns
            .map_or_else(|| "?".into(), |v| v.to_string())
    );
}
