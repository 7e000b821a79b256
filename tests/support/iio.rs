//! Helpers of the IMU bridge's tests (`tests/bridge_imu.rs`), its
//! benchmark and the chain: a fake Linux IIO device (the sysfs tree of
//! Documentation/ABI/testing/sysfs-bus-iio in a temporary directory, a FIFO
//! standing in for `/dev/iio:deviceN`), a writer that plays a synthetic
//! IMU log into it as the device would, the bridge's config and a real
//! `rorag bridge imu` process with a client of its status.
//!
//! The writer encodes every scan itself, by the kernel's rules written out
//! here (element offsets per layout, not computed by the bridge's code):
//! what the bridge decodes is checked against an independent encoder.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rorag_protocol::services::{self as ipc, Ipc};
use rorag_protocol::{ImuBridgeServices, ImuBridgeStatus};

use crate::daemon::Proc;

/// Standard gravity, m/s^2 (CGPM 1901).
const G: f64 = 9.80665;

/// One of the layouts the fake device can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FakeLayout {
    /// BMI160-like: `le:s16/16>>0` for the six channels at indices 0-5
    /// (gyro first, as the bmi160 driver orders them), offsets 0-10; the
    /// timestamp `le:s64/64>>0` at index 6, offset 16 (aligned to 8);
    /// scans of 24 bytes (12 without the timestamp).
    S16Le {
        /// With the timestamp channel enabled.
        timestamp: bool,
    },
    /// 24 bits in a big-endian 32-bit word, shifted left by 8
    /// (`be:s24/32>>8`), accel first: offsets 0-20; the timestamp at 24;
    /// scans of 32 bytes (24 without).
    S32BeShift {
        /// With the timestamp channel enabled.
        timestamp: bool,
    },
}

impl FakeLayout {
    fn type_text(self) -> &'static str {
        match self {
            Self::S16Le { .. } => "le:s16/16>>0",
            Self::S32BeShift { .. } => "be:s24/32>>8",
        }
    }

    fn timestamp(self) -> bool {
        match self {
            Self::S16Le { timestamp } | Self::S32BeShift { timestamp } => timestamp,
        }
    }

    /// `(channel, index, byte offset)` of the six channels.
    fn channels(self) -> [(&'static str, u32, usize); 6] {
        match self {
            Self::S16Le { .. } => [
                ("anglvel_x", 0, 0),
                ("anglvel_y", 1, 2),
                ("anglvel_z", 2, 4),
                ("accel_x", 3, 6),
                ("accel_y", 4, 8),
                ("accel_z", 5, 10),
            ],
            Self::S32BeShift { .. } => [
                ("accel_x", 0, 0),
                ("accel_y", 1, 4),
                ("accel_z", 2, 8),
                ("anglvel_x", 3, 12),
                ("anglvel_y", 4, 16),
                ("anglvel_z", 5, 20),
            ],
        }
    }

    /// Byte offset of the timestamp and the scan's size.
    fn timestamp_offset_and_size(self) -> (usize, usize) {
        match (self, self.timestamp()) {
            (Self::S16Le { .. }, true) => (16, 24),
            (Self::S16Le { .. }, false) => (0, 12),
            (Self::S32BeShift { .. }, true) => (24, 32),
            (Self::S32BeShift { .. }, false) => (0, 24),
        }
    }

    /// Bits of the value.
    fn bits(self) -> u32 {
        match self {
            Self::S16Le { .. } => 16,
            Self::S32BeShift { .. } => 24,
        }
    }

    /// `(accel, anglvel)` scale per LSB: 8 g and 2000 deg/s full scale
    /// (BMI160's ranges, BST-BMI160-DS000 Table 1/2) over the value's
    /// positive range.
    pub fn scales(self) -> (f64, f64) {
        let half = f64::from(1u32 << (self.bits() - 1));
        (8.0 * G / half, 2000f64.to_radians() / half)
    }

    /// One scan of `acc`, `gyro` (physical units) and `t_ns`, quantised
    /// (`raw = round(value / scale - offset)`, clamped to the value's range).
    pub fn encode(self, acc: [f64; 3], gyro: [f64; 3], t_ns: u64, offsets: (f64, f64)) -> Vec<u8> {
        let (ts_at, size) = self.timestamp_offset_and_size();
        let mut scan = vec![0u8; size];
        let (sa, sg) = self.scales();
        let half = i64::from(1u32 << (self.bits() - 1));
        for (name, _, at) in self.channels() {
            let axis = match &name[name.len() - 1..] {
                "x" => 0,
                "y" => 1,
                _ => 2,
            };
            let (v, scale, offset) = if name.starts_with("accel") {
                (acc[axis], sa, offsets.0)
            } else {
                (gyro[axis], sg, offsets.1)
            };
            let raw = ((v / scale - offset).round() as i64).clamp(-half, half - 1);
            match self {
                Self::S16Le { .. } => {
                    scan[at..at + 2].copy_from_slice(&(raw as i16).to_le_bytes());
                }
                Self::S32BeShift { .. } => {
                    // The 24 bits above 8 bits of noise the bridge must drop.
                    let word = ((raw as i32) << 8) | 0x5a;
                    scan[at..at + 4].copy_from_slice(&word.to_be_bytes());
                }
            }
        }
        if self.timestamp() {
            scan[ts_at..ts_at + 8].copy_from_slice(&(t_ns as i64).to_le_bytes());
        }
        scan
    }
}

/// A fake IIO device `iio:device0`: `<dir>/sys/iio:device0/` and the FIFO
/// `<dir>/dev/iio:device0`.
pub struct FakeIio {
    /// `sysfs_root`.
    pub sysfs_root: PathBuf,
    /// `dev_root`.
    pub dev_root: PathBuf,
    /// The layout.
    pub layout: FakeLayout,
    /// `(accel, anglvel)` offsets in LSB (`in_accel_offset`, ...).
    pub offsets: (f64, f64),
}

impl FakeIio {
    /// The tree under `dir` with `layout`, sampling at `rate_hz`, its
    /// timestamp clock `monotonic`, and offsets of 0.
    pub fn new(dir: &Path, layout: FakeLayout, rate_hz: f64) -> FakeIio {
        let sysfs_root = dir.join("sys");
        let dev_root = dir.join("dev");
        let d = sysfs_root.join("iio:device0");
        let se = d.join("scan_elements");
        std::fs::create_dir_all(&se).expect("fake iio tree");
        std::fs::create_dir_all(d.join("buffer")).expect("fake buffer dir");
        std::fs::create_dir_all(&dev_root).expect("fake dev dir");
        let (sa, sg) = layout.scales();
        let write = |p: PathBuf, v: &str| std::fs::write(p, v).expect("fake attribute");
        write(d.join("name"), "bmi160\n");
        write(d.join("sampling_frequency"), &format!("{rate_hz}\n"));
        write(d.join("current_timestamp_clock"), "monotonic\n");
        write(d.join("in_accel_scale"), &format!("{sa:.9}\n"));
        write(d.join("in_anglvel_scale"), &format!("{sg:.9}\n"));
        write(d.join("buffer/enable"), "0\n");
        write(d.join("buffer/length"), "0\n");
        for (name, index, _) in layout.channels() {
            write(se.join(format!("in_{name}_en")), "1\n");
            write(se.join(format!("in_{name}_index")), &format!("{index}\n"));
            write(
                se.join(format!("in_{name}_type")),
                &format!("{}\n", layout.type_text()),
            );
            write(d.join(format!("in_{name}_raw")), &format!("{:<12}\n", 0));
        }
        write(
            se.join("in_timestamp_en"),
            if layout.timestamp() { "1\n" } else { "0\n" },
        );
        write(se.join("in_timestamp_index"), "6\n");
        write(se.join("in_timestamp_type"), "le:s64/64>>0\n");
        let fifo = dev_root.join("iio:device0");
        let c = std::ffi::CString::new(fifo.to_str().expect("utf-8 path")).expect("path");
        // SAFETY: a valid C string.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
        FakeIio {
            sysfs_root,
            dev_root,
            layout,
            offsets: (0.0, 0.0),
        }
    }

    /// The device's sysfs directory.
    pub fn device_dir(&self) -> PathBuf {
        self.sysfs_root.join("iio:device0")
    }

    /// Gives both types an offset (LSB): the bridge must add it back.
    pub fn set_offsets(&mut self, accel: f64, anglvel: f64) {
        let d = self.device_dir();
        std::fs::write(d.join("in_accel_offset"), format!("{accel}\n")).expect("offset");
        std::fs::write(d.join("in_anglvel_offset"), format!("{anglvel}\n")).expect("offset");
        self.offsets = (accel, anglvel);
    }

    /// The buffer's FIFO.
    pub fn fifo(&self) -> PathBuf {
        self.dev_root.join("iio:device0")
    }

    /// Opens the FIFO for writing (blocks until the bridge has it open for
    /// reading, at most `timeout`).
    pub fn open_writer(&self, timeout: Duration) -> std::fs::File {
        use std::os::unix::fs::OpenOptionsExt as _;
        let until = Instant::now() + timeout;
        loop {
            // O_NONBLOCK: ENXIO until a reader has it open.
            match std::fs::OpenOptions::new()
                .write(true)
                .custom_flags(libc::O_NONBLOCK)
                .open(self.fifo())
            {
                Ok(f) => {
                    // Blocking writes from here on.
                    use std::os::fd::AsRawFd as _;
                    // SAFETY: fcntl on an open descriptor of ours.
                    unsafe { libc::fcntl(f.as_raw_fd(), libc::F_SETFL, 0) };
                    return f;
                }
                Err(e) if Instant::now() < until => {
                    let _ = e;
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(e) => panic!(
                    "no reader opened {} in {timeout:?}: {e}",
                    self.fifo().display()
                ),
            }
        }
    }

    /// Sets the sysfs `in_*_raw` values to one reading (fixed-width text
    /// written at offset 0, as a sysfs attribute reads).
    pub fn set_raw(&self, acc: [f64; 3], gyro: [f64; 3]) {
        use std::os::unix::fs::FileExt as _;
        let (sa, sg) = self.layout.scales();
        let d = self.device_dir();
        for (name, _, _) in self.layout.channels() {
            let axis = match &name[name.len() - 1..] {
                "x" => 0,
                "y" => 1,
                _ => 2,
            };
            let (v, s, o) = if name.starts_with("accel") {
                (acc[axis], sa, self.offsets.0)
            } else {
                (gyro[axis], sg, self.offsets.1)
            };
            let raw = (v / s - o).round() as i64;
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(d.join(format!("in_{name}_raw")))
                .expect("raw attribute");
            f.write_at(format!("{raw:<12}\n").as_bytes(), 0)
                .expect("write raw");
        }
    }
}

/// Plays `log` into `fifo` as the device would: one scan per sample, at
/// `speed` times the log's own rate, each stamped `t0 + (t_s - t_s[0])`
/// with `t0` the monotonic time of the first write. Returns the stamps.
pub fn play_log(
    writer: &mut std::fs::File,
    layout: FakeLayout,
    offsets: (f64, f64),
    log: &rorag_imu::synth::SynthImu,
    speed: f64,
) -> Vec<u64> {
    let t0 = rorag_protocol::clock::monotonic_ns();
    let mut stamps = Vec::with_capacity(log.t_s.len());
    for i in 0..log.t_s.len() {
        let dt_ns = ((log.t_s[i] - log.t_s[0]) * 1e9).round() as u64;
        let wall = t0 + (dt_ns as f64 / speed) as u64;
        rorag_protocol::clock::sleep_until_ns(wall);
        let t_ns = t0 + dt_ns;
        let scan = layout.encode(log.acc_m_s2[i], log.gyro_rad_s[i], t_ns, offsets);
        writer.write_all(&scan).expect("write scan");
        stamps.push(t_ns);
    }
    stamps
}

/// Plays `log` into `fifo` in real time, each scan stamped with
/// `CLOCK_MONOTONIC` just before its write (what a latency measurement
/// starts from: the sample reaching the buffer). Returns the stamps.
pub fn play_log_live(
    writer: &mut std::fs::File,
    layout: FakeLayout,
    log: &rorag_imu::synth::SynthImu,
) -> Vec<u64> {
    let t0 = rorag_protocol::clock::monotonic_ns();
    let mut stamps = Vec::with_capacity(log.t_s.len());
    for i in 0..log.t_s.len() {
        let dt_ns = ((log.t_s[i] - log.t_s[0]) * 1e9).round() as u64;
        rorag_protocol::clock::sleep_until_ns(t0 + dt_ns);
        let t_ns = rorag_protocol::clock::monotonic_ns();
        let scan = layout.encode(log.acc_m_s2[i], log.gyro_rad_s[i], t_ns, (0.0, 0.0));
        writer.write_all(&scan).expect("write scan");
        stamps.push(t_ns);
    }
    stamps
}

/// A synthetic IMU log of a thigh swinging 25 deg at a 1.1 s stride after
/// 1 s of standing, `n` samples at `rate_hz`, and the estimator config of
/// its true mounting (for benches and the tests that need no calibration).
pub fn swing_log(n: usize, rate_hz: f64) -> (rorag_imu::synth::SynthImu, rorag_imu::ImuConfig) {
    let s = rorag_imu::synth::SynthImuSettings {
        stand_s: 1.0,
        ramp_s: 0.5,
        ..Default::default()
    };
    let walk_n = n.saturating_sub((1.5 * rate_hz) as usize).max(2);
    let t: Vec<f64> = (0..walk_n).map(|i| i as f64 / rate_hz).collect();
    let thigh: Vec<f64> = t
        .iter()
        .map(|t| 10.0 + 25.0 * (2.0 * std::f64::consts::PI * t / 1.1).sin())
        .collect();
    let log = rorag_imu::synth::synthesize_imu(&t, &thigh, &s).expect("synthetic log");
    let mut c = rorag_imu::ImuConfig::default();
    c.mounting.thigh_x_in_sensor = s.mounting_rows[0];
    c.mounting.thigh_y_in_sensor = s.mounting_rows[1];
    c.mounting.thigh_z_in_sensor = s.mounting_rows[2];
    c.mounting.sensor_position_m = s.sensor_position_m;
    (log, c)
}

/// Writes `c` as the IMU file `dir/imu.toml` (the commented writer of
/// `rorag calibrate-imu`).
pub fn write_imu_config(dir: &Path, c: &rorag_imu::ImuConfig) -> PathBuf {
    let p = dir.join("imu.toml");
    std::fs::write(
        &p,
        rorag_formats::imu::imu_config_to_commented_toml(c, "test"),
    )
    .expect("imu config");
    p
}

/// Writes the IMU bridge's config for `instance` on `iio` (the daemon's
/// file named for the domain), with `imu_config` and `extra` lines in
/// `[iio]`.
pub fn write_imu_bridge_config(
    dir: &Path,
    instance: &str,
    daemon_config: &Path,
    imu_config: &Path,
    iio: &FakeIio,
    extra_iio: &str,
) -> PathBuf {
    let path = dir.join("bridge-imu.toml");
    let text = format!(
        "[bridge]\ndaemon_config = {:?}\ninstance = {instance:?}\nstatus_interval_ms = 20.0\n\n\
         [imu]\nconfig = {:?}\n\n[iio]\nsysfs_root = {:?}\ndev_root = {:?}\ndevice = \"iio:device0\"\n{extra_iio}",
        daemon_config.display().to_string(),
        imu_config.display().to_string(),
        iio.sysfs_root.display().to_string(),
        iio.dev_root.display().to_string(),
    );
    std::fs::write(&path, text).expect("write imu bridge config");
    path
}

/// A client of the IMU bridge's status.
pub struct ImuBridgeClient {
    /// The node (keep alive).
    pub node: Node<Ipc>,
    /// The services.
    pub services: ImuBridgeServices,
    status: Subscriber<Ipc, ImuBridgeStatus, ()>,
}

impl ImuBridgeClient {
    /// Opens the IMU bridge's services of `instance` in the tests' domain.
    pub fn new(instance: &str) -> ImuBridgeClient {
        let (node, _) =
            ipc::create_node_in("rorag-test-imu-client", &super::daemon::domain()).expect("node");
        let services = ImuBridgeServices::open(&node, instance).expect("services");
        let status = ipc::subscriber(&services.status, 1024).expect("status subscriber");
        ImuBridgeClient {
            node,
            services,
            status,
        }
    }

    /// The first status for which `pred` holds within `timeout`, else the
    /// last one seen.
    pub fn status_until(
        &self,
        timeout: Duration,
        mut pred: impl FnMut(&ImuBridgeStatus) -> bool,
    ) -> Option<ImuBridgeStatus> {
        let until = Instant::now() + timeout;
        let mut last = None;
        loop {
            while let Ok(Some(s)) = self.status.receive() {
                let s = *s.payload();
                if pred(&s) {
                    return Some(s);
                }
                last = Some(s);
            }
            if Instant::now() > until {
                return last;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Starts `rorag bridge imu --config CONFIG` and waits until its first
/// status (the device opened and set up).
pub fn start_imu_bridge(config: &Path, log: PathBuf, monitor: &ImuBridgeClient) -> Proc {
    let mut p = Proc::start(
        &[
            "bridge",
            "imu",
            "--config",
            config.to_str().expect("utf-8 path"),
        ],
        &[],
        log,
    );
    let until = Instant::now() + Duration::from_secs(10);
    while monitor
        .status_until(Duration::from_millis(10), |_| true)
        .is_none()
    {
        if let Ok(Some(status)) = p.child.try_wait() {
            panic!(
                "the IMU bridge exited early with {status}; log:\n{}",
                p.log_text()
            );
        }
        assert!(
            Instant::now() < until,
            "the IMU bridge published no status in 10 s; log:\n{}",
            p.log_text()
        );
    }
    p
}
