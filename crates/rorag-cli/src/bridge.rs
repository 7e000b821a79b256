//! `rorag bridge damper` and `rorag bridge imu`: the thin adapters around
//! [`rorag_bridge`]. Each reads the bridge's file (and the daemon's, when
//! the bridge's names it; the IMU bridge also its IMU file through
//! `rorag_formats::imu`), installs the SIGTERM/SIGINT handlers, applies
//! `[realtime]` to the bridge's thread with the daemon's own set-up code,
//! and runs the loop: on a Linux PWM channel, or on a Linux IIO device.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Subcommand;
use rorag_bridge::config::{self, DaemonSide};
use rorag_bridge::{BridgeError, SysfsPwm};

use crate::error::{CliError, stop_on_signals};

/// `rorag bridge`'s arguments: which bridge.
#[derive(clap::Args, Debug)]
pub struct BridgeArgs {
    /// The bridge.
    #[command(subcommand)]
    pub kind: BridgeKind,
}

/// The bridges.
#[derive(Subcommand, Debug)]
pub enum BridgeKind {
    /// The actuator bridge: the daemon's commands to the MR damper's coil
    /// driver (Linux PWM through sysfs); holds i_safe_a by itself at its
    /// start, when commands stop for command_timeout_ms, on a driver error
    /// and at SIGTERM/SIGINT.
    Damper(DamperArgs),
    /// The sensor bridge: a Linux IIO IMU (buffered /dev/iio:deviceN, or
    /// sysfs in_*_raw polled) through the rorag-imu estimator to the
    /// daemon's sensor service (thigh angle, the device's timestamps).
    Imu(ImuArgs),
}

/// `rorag bridge imu`'s arguments.
#[derive(clap::Args, Debug)]
pub struct ImuArgs {
    /// The bridge's config TOML ([bridge] [imu] [iio] [knee] [realtime];
    /// sample: packaging/etc/rorag/bridge-imu.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Service-name prefix (overrides bridge.instance).
    #[arg(long)]
    pub instance: Option<String>,
    /// Only give the device's files to USER and exit: the character device
    /// and the set-up attributes (timestamp clock, sampling frequency,
    /// buffer, scan_elements/*_en), as root before the bridge runs as USER
    /// (the unit's ExecStartPre=+).
    #[arg(long, value_name = "USER")]
    pub prepare_for: Option<String>,
}

/// `rorag bridge damper`'s arguments.
#[derive(clap::Args, Debug)]
pub struct DamperArgs {
    /// The bridge's config TOML ([bridge] [pwm] [realtime]; sample:
    /// packaging/etc/rorag/bridge-damper.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Service-name prefix (overrides bridge.instance).
    #[arg(long)]
    pub instance: Option<String>,
    /// Only prepare the PWM channel for USER and exit: export it if needed
    /// and give its period, duty_cycle and enable to USER (run as root,
    /// before the bridge runs as USER: the unit's ExecStartPre=+).
    #[arg(long, value_name = "USER")]
    pub prepare_for: Option<String>,
}

/// Runs one bridge.
pub fn bridge_command(args: BridgeArgs) -> Result<(), CliError> {
    match args.kind {
        BridgeKind::Damper(a) => damper(a),
        BridgeKind::Imu(a) => imu(a),
    }
}

/// What the daemon's file at `path` gives a bridge.
fn daemon_side(path: PathBuf) -> Result<DaemonSide, CliError> {
    let d = rorag_formats::ConfigFile::load(&path).map_err(|e| CliError::Usage(e.to_string()))?;
    Ok(DaemonSide {
        instance: d.ipc.instance.clone(),
        root_dir: d.ipc.root_dir.clone(),
        i_safe_a: d.damper.i_safe_a,
        i_max_a: d.damper.i_max_a,
        deadline_ms: d.control_loop.deadline_ms,
        path,
    })
}

/// `[realtime]` of a bridge applied to this thread, and a 1 ns timer
/// slack (each refused step warns).
fn apply_realtime(rt: &rorag_bridge::config::RealtimeTable) {
    rorag_daemon::realtime::apply(&rorag_formats::daemon::RealtimeConfig {
        lock_memory: rt.lock_memory,
        fifo_priority: rt.fifo_priority,
        cpu_affinity: rt.cpu_affinity.clone(),
    });
    // Deadlines and ticks to the nanosecond: no 50 us default slack.
    if let Err(error) = rorag_daemon::realtime::set_timer_slack_ns(1) {
        tracing::warn!(%error, "PR_SET_TIMERSLACK refused; timers may wake up to 50 us late");
    }
}

/// `rorag bridge imu`: the configuration (exit code 2 when refused), then
/// the loop until SIGTERM/SIGINT (exit code 0) or until the device is lost
/// or cannot be used (exit code 1, the reason naming the file).
fn imu(args: ImuArgs) -> Result<(), CliError> {
    use rorag_bridge::iio::{ImuBridgeError, config as imu_config};
    let usage = |e: &dyn std::fmt::Display| CliError::Usage(e.to_string());
    let (text, file) = imu_config::load(&args.config).map_err(|e| usage(&e))?;
    let daemon = file
        .daemon_config_path(&args.config)
        .map(daemon_side)
        .transpose()?;
    let imu = rorag_formats::imu::load_imu_config(&file.imu_config_path(&args.config))
        .map_err(|e| usage(&e))?;
    let mut cfg = file
        .resolve(imu, daemon.as_ref(), &text, &args.config)
        .map_err(|e| usage(&e))?;
    if let Some(instance) = args.instance {
        rorag_protocol::validate_instance(&instance).map_err(|e| usage(&e))?;
        cfg.instance = instance;
    }
    if let Some(user) = &args.prepare_for {
        let (uid, gid) =
            user_ids(user).ok_or_else(|| CliError::Usage(format!("no user `{user}`")))?;
        let i = &cfg.iio;
        let device =
            rorag_bridge::iio::device::IioDevice::new(&i.sysfs_root, &i.dev_root, &i.device);
        let changed = device
            .prepare(uid, gid)
            .map_err(|e| CliError::Failed(e.to_string()))?;
        tracing::info!(device = %device.sysfs_dir.display(), files = changed.len(), user, uid, gid, "IIO device prepared");
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_signals(&stop)?;
    apply_realtime(&cfg.realtime);
    match rorag_bridge::iio::run_imu_bridge(&cfg, &stop) {
        Ok(_) => Ok(()),
        Err(e @ ImuBridgeError::Config(_)) => Err(CliError::Usage(e.to_string())),
        Err(e) => Err(CliError::Failed(e.to_string())),
    }
}

/// `rorag bridge damper`: the configuration (exit code 2 when refused),
/// then the loop until SIGTERM/SIGINT (exit code 0; 1 when iceoryx2 cannot
/// be set up).
fn damper(args: DamperArgs) -> Result<(), CliError> {
    let usage = |e: &dyn std::fmt::Display| CliError::Usage(e.to_string());
    let (text, file) = config::load(&args.config).map_err(|e| usage(&e))?;
    let daemon = file
        .daemon_config_path(&args.config)
        .map(daemon_side)
        .transpose()?;
    let mut cfg = file
        .resolve(daemon.as_ref(), &text, &args.config)
        .map_err(|e| usage(&e))?;
    if let Some(instance) = args.instance {
        rorag_protocol::validate_instance(&instance).map_err(|e| usage(&e))?;
        cfg.instance = instance;
    }
    if let Some(user) = &args.prepare_for {
        let (uid, gid) =
            user_ids(user).ok_or_else(|| CliError::Usage(format!("no user `{user}`")))?;
        let driver = SysfsPwm::new(cfg.pwm.clone());
        driver
            .prepare(uid, gid)
            .map_err(|e| CliError::Failed(format!("{}: {e}", driver.channel_dir().display())))?;
        tracing::info!(channel = %driver.channel_dir().display(), user, uid, gid, "PWM channel prepared");
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_signals(&stop)?;
    apply_realtime(&cfg.realtime);
    let mut driver = SysfsPwm::new(cfg.pwm.clone());
    match rorag_bridge::run_damper_bridge(&cfg, &mut driver, &stop) {
        Ok(_) => Ok(()),
        Err(e @ BridgeError::Config(_)) => Err(CliError::Usage(e.to_string())),
        Err(e) => Err(CliError::Failed(e.to_string())),
    }
}

/// The uid and gid of `user` (`getpwnam(3)`), if there is one.
fn user_ids(user: &str) -> Option<(u32, u32)> {
    let name = std::ffi::CString::new(user).ok()?;
    // SAFETY: a valid C string; the result is read at once, before any
    // other call could reuse getpwnam's static buffer (one thread here).
    let pw = unsafe { libc::getpwnam(name.as_ptr()) };
    if pw.is_null() {
        return None;
    }
    // SAFETY: non-null, points to getpwnam's passwd record.
    let pw = unsafe { &*pw };
    Some((pw.pw_uid, pw.pw_gid))
}
