//! `rorag bridge imu`: the IIO device's samples through the `rorag-imu`
//! estimator onto `P/sensor`, the daemon's one sensor.
//!
//! Start: the estimator from the IMU file (validated), the device set up
//! as far as it allows ([`super::device`]: each refusal logged), its
//! layout read and checked (an error naming the file), the source opened,
//! and only then the iceoryx2 services (`ImuBridgeServices::open`): a
//! bridge that cannot read its device never becomes the sensor. Then per
//! wake-up:
//!
//! 1. the buffered source waits in `ppoll(2)` on the character device
//!    until data or the next status tick, reads up to 64 scans and decodes
//!    every whole one (a partial scan is kept for the next read, counted as
//!    a short read); the sysfs source sleeps to the next sampling tick
//!    (absolute `CLOCK_MONOTONIC`) and reads the six `in_*_raw`;
//! 2. each sample is stamped (the timestamp channel when the device stamps
//!    with `CLOCK_MONOTONIC`, else the read time, earlier scans of one read
//!    one sampling period apart), numbered (its index since start: a
//!    sample not published leaves a gap the daemon counts), and stepped
//!    through the estimator;
//! 3. a valid estimate (not `INVALID`, not `TIME_REFUSED`) is published as
//!    a `SensorSample` (`thigh_deg`, the knee from the [`KneeSource`],
//!    NaN and `SENSOR_FLAG_NO_KNEE` without one, no axial load) and
//!    `P/wake` notified; the estimator's output is finite by construction,
//!    so no NaN reaches the core;
//! 4. the status (`P/bridge/imu/status`) every `status_interval_ms` and on
//!    every change of state.
//!
//! A device that disappears (end of file, a read error, sysfs files that
//! fail to read for [`SYSFS_LOST_NS`]) ends the bridge with an error after
//! a last status ([`IMU_BRIDGE_DEVICE_LOST`]); the daemon's deadline then
//! puts the knee in its safe state, and systemd restarts the bridge.
//! SIGTERM/SIGINT set the stop flag: a last status
//! ([`IMU_BRIDGE_STOPPED`]) and a clean return.
//!
//! Per sample: no allocation, no lock, no formatting; log lines
//! (bad samples, short reads) are rate-limited to one per kind per
//! [`crate::run::LOG_INTERVAL_NS`].

use std::sync::atomic::{AtomicBool, Ordering};

use rorag_imu::{Estimator, ImuFlags, ImuOutput, ImuSample};
use rorag_protocol::clock::{monotonic_ns, sleep_until_ns};
use rorag_protocol::latency::Histogram;
use rorag_protocol::services::{self as ipc, IpcError};
use rorag_protocol::{
    EVENT_SAMPLE, IMU_BRIDGE_DEVICE_LOST, IMU_BRIDGE_STARTING, IMU_BRIDGE_STOPPED,
    IMU_BRIDGE_STREAMING, IMU_SOURCE_BUFFER, IMU_SOURCE_SYSFS, ImuBridgeServices, ImuBridgeStatus,
    LAYOUT_VERSION, SENSOR_FLAG_NO_KNEE, SensorSample,
};

use super::config::{ImuBridgeConfig, KneeKind, SourceKind};
use super::device::{
    BufferSource, DeviceError, IioDevice, RawSample, ReadOutcome, SCANS_PER_READ, ScanDecoder,
    SetupReport, SysfsSource,
};
use super::layout::{LayoutError, ScanLayout};
use crate::run::RateLimit;

/// sysfs reads failing for this long, ns, are the device lost (one failed
/// read is counted and the next tick tries again).
pub const SYSFS_LOST_NS: u64 = 1_000_000_000;

/// Why the IMU bridge could not run, or stopped.
#[derive(Debug, thiserror::Error)]
pub enum ImuBridgeError {
    /// The IMU file's settings are refused (exit code 2).
    #[error("invalid IMU configuration: {0}")]
    Config(#[from] rorag_imu::ImuConfigError),
    /// The device's layout or attributes cannot be used (at start; exit
    /// code 1).
    #[error("the IIO device cannot be used: {0}")]
    Layout(#[from] LayoutError),
    /// The device went away or failed while running (exit code 1).
    #[error("the IIO device is lost: {0}")]
    Device(DeviceError),
    /// iceoryx2 could not be set up (exit code 1).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The iceoryx2 domain's directory is refused (exit code 1).
    #[error(transparent)]
    Domain(#[from] rorag_protocol::DomainError),
}

impl From<DeviceError> for ImuBridgeError {
    fn from(e: DeviceError) -> Self {
        match e {
            DeviceError::Layout(l) => Self::Layout(l),
            lost => Self::Device(lost),
        }
    }
}

/// Where each sample's knee angle comes from ([`KneeKind`]). Only "none"
/// exists; an encoder reader would be read here, at the IMU sample's read
/// time, and its angle published with the sample.
#[derive(Debug, Clone, Copy)]
pub enum KneeSource {
    /// No knee sensor: NaN, flagged `SENSOR_FLAG_NO_KNEE`.
    None,
}

impl KneeSource {
    /// The source of `kind`.
    pub fn new(kind: KneeKind) -> Self {
        match kind {
            KneeKind::None => Self::None,
        }
    }

    /// The knee angle now, deg, and the sample's flags for it.
    #[inline]
    pub fn read(&mut self) -> (f64, u32) {
        match self {
            Self::None => (f64::NAN, SENSOR_FLAG_NO_KNEE),
        }
    }
}

/// What a run did: the last status.
#[derive(Debug, Clone, Copy)]
pub struct ImuBridgeSummary {
    /// The last status published.
    pub status: ImuBridgeStatus,
}

/// The source in use.
enum Source {
    Buffer(Box<BufferSource>),
    Sysfs {
        source: SysfsSource,
        period_ns: u64,
        next_ns: u64,
        failing_since_ns: Option<u64>,
    },
}

/// The loop's account: status, histogram, rate limits, the estimator.
struct Account {
    status: ImuBridgeStatus,
    publish: Histogram,
    log_bad: RateLimit,
    log_short: RateLimit,
    log_read: RateLimit,
    /// Scans at the last status, for the rate.
    scans_at_status: u64,
    status_at_ns: u64,
}

/// The set-up's steps on the log.
fn log_setup(report: &SetupReport) {
    for d in &report.done {
        tracing::info!(step = %d, "IIO set-up");
    }
    for r in &report.refused {
        tracing::warn!(step = %r, "IIO set-up step not done; the device is used as it is");
    }
}

/// Opens the device as configured: the set-up, the layout, the source.
fn open_source(
    config: &ImuBridgeConfig,
) -> Result<(Source, Option<u64>, IioDevice), ImuBridgeError> {
    let iio = &config.iio;
    let device = IioDevice::new(&iio.sysfs_root, &iio.dev_root, &iio.device);
    if !device.sysfs_dir.is_dir() {
        return Err(LayoutError {
            path: device.sysfs_dir.clone(),
            what: "no such IIO device directory".into(),
        }
        .into());
    }
    let mut report = SetupReport::default();
    let opened = set_up_and_open(config, &device, &mut report);
    // What the set-up did and could not do, also when the device is then
    // refused: a refused step may be why.
    log_setup(&report);
    let (source, period_ns) = opened?;
    Ok((source, period_ns, device))
}

/// The set-up steps (recorded in `report`), the layout and the source.
fn set_up_and_open(
    config: &ImuBridgeConfig,
    device: &IioDevice,
    report: &mut SetupReport,
) -> Result<(Source, Option<u64>), ImuBridgeError> {
    let iio = &config.iio;
    let monotonic = device.set_up_clock(iio.set_up, report);
    let rate_hz = device
        .set_up_rate(iio.set_up, iio.sampling_frequency_hz, report)
        .or(iio.sampling_frequency_hz);
    if let (Some(asked), Some(r)) = (iio.sampling_frequency_hz, rate_hz)
        && (r - asked).abs() > 1e-6 * asked
    {
        report.refused.push(format!(
            "sampling_frequency reads {r} Hz, not the {asked} Hz asked for: {r} Hz is used"
        ));
    }
    let period_ns = rate_hz.map(|r| (1e9 / r).round() as u64);
    let conversions = device.conversions()?;
    let kind = match iio.source {
        SourceKind::Auto => {
            if device.sysfs_dir.join("scan_elements").is_dir() && device.dev_path.exists() {
                SourceKind::Buffer
            } else {
                report.refused.push(format!(
                    "{}: no buffer (no scan_elements/ or no {}): sysfs in_*_raw polled instead",
                    device.sysfs_dir.display(),
                    device.dev_path.display()
                ));
                SourceKind::Sysfs
            }
        }
        k => k,
    };
    let source = match kind {
        SourceKind::Auto | SourceKind::Buffer => {
            device.set_up_buffer(iio.set_up, iio.buffer_length, report);
            let scan_elements = device.sysfs_dir.join("scan_elements");
            let layout = ScanLayout::read(&scan_elements)?;
            let decoder = ScanDecoder::new(layout, &scan_elements, conversions, monotonic)?;
            if !decoder.has_timestamp() && period_ns.is_none() {
                return Err(LayoutError {
                    path: scan_elements,
                    what: "no usable timestamp channel and no sampling rate (the device has no \
                           sampling_frequency and iio.sampling_frequency_hz is absent): the \
                           samples cannot be timed"
                        .into(),
                }
                .into());
            }
            Source::Buffer(Box::new(BufferSource::open(&device.dev_path, decoder)?))
        }
        SourceKind::Sysfs => {
            let Some(period_ns) = period_ns else {
                return Err(LayoutError {
                    path: device.sysfs_dir.join("sampling_frequency"),
                    what: "no sampling rate to poll at: set iio.sampling_frequency_hz".into(),
                }
                .into());
            };
            Source::Sysfs {
                source: SysfsSource::open(device, conversions)?,
                period_ns,
                next_ns: 0,
                failing_since_ns: None,
            }
        }
    };
    Ok((source, period_ns))
}

/// Runs the IMU bridge until `stop` is set or the device is lost.
pub fn run_imu_bridge(
    config: &ImuBridgeConfig,
    stop: &AtomicBool,
) -> Result<ImuBridgeSummary, ImuBridgeError> {
    let mut estimator = Estimator::new(&config.imu)?;
    let (mut source, period_ns, device) = open_source(config)?;
    let mut knee = KneeSource::new(config.knee);
    let status_ns = (config.status_interval_ms * 1e6).round() as u64;
    if let Some(p) = period_ns
        && p as f64 * 1e-9 > config.imu.estimator.max_gap_s
    {
        tracing::warn!(
            period_ms = p as f64 / 1e6,
            max_gap_ms = config.imu.estimator.max_gap_s * 1e3,
            "the sampling period exceeds the estimator's max_gap_s: every sample restarts it"
        );
    }

    let domain = rorag_protocol::Domain::new(&config.root_dir)?;
    let (node, cleaned) = ipc::create_node_in("rorag-bridge-imu", &domain)?;
    if cleaned > 0 {
        tracing::info!(
            count = cleaned,
            "removed stale resources of dead iceoryx2 nodes"
        );
    }
    let services = ImuBridgeServices::open(&node, &config.instance)?;
    let sensor = ipc::publisher(&services.sensor).map_err(|e| IpcError {
        what: "cannot become the sensor (another sensor already publishes?)",
        name: Some(services.names.sensor.clone()),
        detail: e.to_string(),
    })?;
    let wake = ipc::notifier(&services.wake)?;
    let status = ipc::publisher(&services.status)?;
    let now = monotonic_ns();
    let mut acct = Account {
        status: ImuBridgeStatus {
            layout_version: LAYOUT_VERSION,
            state: IMU_BRIDGE_STARTING,
            source: match source {
                Source::Buffer(_) => IMU_SOURCE_BUFFER,
                Source::Sysfs { .. } => IMU_SOURCE_SYSFS,
            },
            thigh_deg: f64::NAN,
            ..ImuBridgeStatus::default()
        },
        publish: Histogram::default(),
        log_bad: RateLimit::default(),
        log_short: RateLimit::default(),
        log_read: RateLimit::default(),
        scans_at_status: 0,
        status_at_ns: now,
    };
    tracing::info!(
        instance = %config.instance,
        sensor = %services.names.sensor,
        status = %services.names.imu_bridge_status,
        device = %device.sysfs_dir.display(),
        model = device.model().unwrap_or_default(),
        source = match &source {
            Source::Buffer(b) => format!(
                "buffer {} ({} bytes per scan, timestamp channel {})",
                device.dev_path.display(),
                b.decoder().scan_bytes(),
                if b.decoder().has_timestamp() { "used" } else { "not used" }
            ),
            Source::Sysfs { period_ns, .. } => format!("sysfs in_*_raw every {} us", period_ns / 1000),
        },
        rate_hz = period_ns.map_or(f64::NAN, |p| 1e9 / p as f64),
        "IMU bridge ready: publishing the thigh angle on the sensor service"
    );
    ipc::send(&status, snapshot(&mut acct, now));
    let mut next_status = now + status_ns;
    let mut batch: Vec<RawSample> = Vec::with_capacity(SCANS_PER_READ);
    let mut t0_ns: Option<u64> = None;
    let mut sequence: u64 = 0;

    let outcome = loop {
        if stop.load(Ordering::Relaxed) {
            break Ok(());
        }
        let now = monotonic_ns();
        let read = read_batch(
            &mut source,
            &mut acct,
            next_status.saturating_sub(now),
            &mut batch,
        );
        let read_ns = monotonic_ns();
        if let Err(e) = read {
            break Err(e);
        }
        let n = batch.len() as u64;
        for (k, raw) in batch.iter().enumerate() {
            let t_ns = raw.t_ns.unwrap_or_else(|| {
                read_ns.saturating_sub((n - 1 - k as u64) * period_ns.unwrap_or(0))
            });
            let t0 = *t0_ns.get_or_insert(t_ns);
            let out = estimator.step(ImuSample {
                t_s: (t_ns as i64).wrapping_sub(t0 as i64) as f64 * 1e-9,
                acc_m_s2: raw.acc_m_s2,
                gyro_rad_s: raw.gyro_rad_s,
            });
            acct.status.scans += 1;
            account_flags(&mut acct, &out, read_ns);
            if out.is_valid() && !out.flags.any(ImuFlags::TIME_REFUSED) {
                let (knee_deg, flags) = knee.read();
                ipc::send(
                    &sensor,
                    SensorSample::new(sequence, t_ns, out.thigh_deg, knee_deg, flags),
                );
                ipc::notify(&wake, EVENT_SAMPLE);
                let sent = monotonic_ns();
                acct.publish.record(sent.saturating_sub(read_ns));
                let s = &mut acct.status;
                s.published += 1;
                s.last_sequence = sequence;
                s.last_t_ns = t_ns;
                s.thigh_deg = out.thigh_deg;
            } else {
                acct.status.not_published += 1;
            }
            sequence += 1;
        }
        let now = monotonic_ns();
        let streaming = acct.status.published > 0;
        let changed = streaming && acct.status.state == IMU_BRIDGE_STARTING;
        if changed {
            acct.status.state = IMU_BRIDGE_STREAMING;
            tracing::info!(
                sequence = acct.status.last_sequence,
                "first sample published"
            );
        }
        if changed || now >= next_status {
            ipc::send(&status, snapshot(&mut acct, now));
            next_status = now + status_ns;
        }
    };

    let mut last = snapshot(&mut acct, monotonic_ns());
    last.state = if outcome.is_ok() {
        IMU_BRIDGE_STOPPED
    } else {
        IMU_BRIDGE_DEVICE_LOST
    };
    ipc::send(&status, last);
    let summary = (
        last.scans,
        last.published,
        last.not_published,
        last.short_reads,
        last.read_errors,
    );
    match &outcome {
        Ok(()) => tracing::info!(
            scans = summary.0,
            published = summary.1,
            not_published = summary.2,
            short_reads = summary.3,
            read_errors = summary.4,
            "IMU bridge stopped"
        ),
        Err(e) => tracing::error!(
            error = %e,
            scans = summary.0,
            published = summary.1,
            "IMU device lost: no more samples (the daemon's deadline takes over)"
        ),
    }
    drop(status);
    drop(wake);
    drop(sensor);
    drop(services);
    drop(node);
    outcome.map_err(ImuBridgeError::Device)?;
    Ok(ImuBridgeSummary { status: last })
}

/// One read of the source into `batch`; short reads and read errors
/// counted and logged (rate-limited).
fn read_batch(
    source: &mut Source,
    acct: &mut Account,
    timeout_ns: u64,
    batch: &mut Vec<RawSample>,
) -> Result<(), DeviceError> {
    batch.clear();
    match source {
        Source::Buffer(b) => match b.read(timeout_ns, batch)? {
            ReadOutcome::Idle => {}
            ReadOutcome::Scans { short, .. } => {
                if short {
                    acct.status.short_reads += 1;
                    if let Some(left_out) = acct.log_short.allow(monotonic_ns()) {
                        tracing::warn!(
                            short_reads = acct.status.short_reads,
                            left_out,
                            "a read ended inside a scan (kept for the next read); a real IIO \
                             buffer returns whole scans: check the layout"
                        );
                    }
                }
            }
        },
        Source::Sysfs {
            source,
            period_ns,
            next_ns,
            failing_since_ns,
        } => {
            let now = monotonic_ns();
            if *next_ns == 0 || now > *next_ns + *period_ns {
                // First tick, or a tick missed: the grid starts again now
                // (no burst of late polls).
                *next_ns = now;
            }
            if *next_ns > now + timeout_ns {
                // The status is due first.
                sleep_until_ns(now + timeout_ns);
                return Ok(());
            }
            sleep_until_ns(*next_ns);
            let stamp = monotonic_ns();
            *next_ns += *period_ns;
            match source.read() {
                Ok(mut raw) => {
                    raw.t_ns = Some(stamp);
                    batch.push(raw);
                    *failing_since_ns = None;
                }
                Err(e) => {
                    acct.status.read_errors += 1;
                    let since = *failing_since_ns.get_or_insert(stamp);
                    if stamp.saturating_sub(since) >= SYSFS_LOST_NS {
                        return Err(e);
                    }
                    if let Some(left_out) = acct.log_read.allow(stamp) {
                        tracing::warn!(error = %e, read_errors = acct.status.read_errors, left_out, "sysfs read failed; polling on");
                    }
                }
            }
        }
    }
    Ok(())
}

/// Counts the kinds of bad input of one output; a line for the first of
/// each second.
fn account_flags(acct: &mut Account, out: &ImuOutput, now_ns: u64) {
    let f = out.flags;
    let s = &mut acct.status;
    s.last_flags = u32::from(f.0);
    s.gyro_bias_deg_s = out.gyro_bias_deg_s;
    let count = |c: &mut u64, mask: u16| {
        if f.any(mask) {
            *c += 1;
        }
    };
    count(&mut s.time_refused, ImuFlags::TIME_REFUSED);
    count(&mut s.gaps, ImuFlags::GAP);
    count(
        &mut s.saturated,
        ImuFlags::ACC_SATURATED | ImuFlags::GYRO_SATURATED,
    );
    count(
        &mut s.dead_axis,
        ImuFlags::ACC_DEAD_AXIS | ImuFlags::GYRO_DEAD_AXIS,
    );
    count(&mut s.non_finite, ImuFlags::NON_FINITE);
    count(&mut s.acc_unused, ImuFlags::ACC_UNUSED);
    let bad = ImuFlags::INVALID
        | ImuFlags::TIME_REFUSED
        | ImuFlags::GAP
        | ImuFlags::ACC_SATURATED
        | ImuFlags::GYRO_SATURATED
        | ImuFlags::ACC_DEAD_AXIS
        | ImuFlags::GYRO_DEAD_AXIS
        | ImuFlags::NON_FINITE;
    // The first sample is INVALID only until the estimate starts: not news.
    if f.any(bad)
        && s.scans > 1
        && let Some(left_out) = acct.log_bad.allow(now_ns)
    {
        let names: Vec<&str> = ImuFlags::NAMES
            .iter()
            .filter(|(_, m)| f.any(*m))
            .map(|(n, _)| *n)
            .collect();
        tracing::warn!(
            flags = %names.join("|"),
            published = out.is_valid() && !f.any(ImuFlags::TIME_REFUSED),
            gaps = s.gaps,
            saturated = s.saturated,
            dead_axis = s.dead_axis,
            non_finite = s.non_finite,
            not_published = s.not_published,
            left_out,
            "bad IMU input"
        );
    }
}

/// The status now.
fn snapshot(acct: &mut Account, now_ns: u64) -> ImuBridgeStatus {
    let interval = now_ns.saturating_sub(acct.status_at_ns);
    if interval > 0 {
        acct.status.rate_hz =
            (acct.status.scans - acct.scans_at_status) as f64 / (interval as f64 * 1e-9);
    }
    acct.scans_at_status = acct.status.scans;
    acct.status_at_ns = now_ns;
    let s = &mut acct.status;
    s.t_ns = now_ns;
    s.publish_p50_ns = acct.publish.quantile(0.5);
    s.publish_p99_ns = acct.publish.quantile(0.99);
    s.publish_max_ns = acct.publish.max();
    *s
}
