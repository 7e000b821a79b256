//! The IMU bridge's configuration file (TOML), by the damper bridge's
//! conventions ([`crate::config`]: typed tables, unknown keys refused,
//! `file:line:column` errors, validated once, the daemon's file for the
//! instance and the iceoryx2 domain):
//!
//! ```toml
//! [bridge]
//! daemon_config = "/etc/rorag/rorag.toml"   # instance and root_dir from there
//! [imu]
//! config = "/etc/rorag/imu.toml"            # rorag calibrate-imu's file
//! [iio]
//! device = "iio:device0"
//! source = "auto"                           # the buffer if there is one, else sysfs
//! sampling_frequency_hz = 200.0
//! ```
//!
//! The IMU file itself (`[mounting]`, `[estimator]`, `[sensor]`) is read by
//! the caller (`rorag_formats::imu`), so that its one parser stays the one
//! `rorag imu` uses; [`ImuBridgeFile::imu_config_path`] says where it is.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::{
    ConfigError, DaemonSide, RealtimeTable, beside, check_realtime, check_status_interval, locate,
    parse_toml, realtime_toml, resolve_domain, toml_string,
};

/// `[bridge]`: the daemon it feeds and its status period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuBridgeTable {
    /// The daemon's configuration file (relative: to this file's
    /// directory); `instance` and `root_dir` default to its `[ipc]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub daemon_config: Option<PathBuf>,
    /// The daemon's instance prefix `P` (`P/sensor` ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instance: Option<String>,
    /// The iceoryx2 domain the daemon's services live in.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub root_dir: Option<String>,
    /// `P/bridge/imu/status` period, ms.
    pub status_interval_ms: f64,
}

impl Default for ImuBridgeTable {
    fn default() -> Self {
        Self {
            daemon_config: None,
            instance: None,
            root_dir: None,
            status_interval_ms: 100.0,
        }
    }
}

/// `[imu]`: the estimator's file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuTable {
    /// The IMU config written by `rorag calibrate-imu` (relative: to this
    /// file's directory).
    pub config: PathBuf,
}

/// Where the samples come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// The buffer when the device has one (`scan_elements/` and the
    /// character device), else sysfs polling (said at start).
    Auto,
    /// The buffered character device, `<dev_root>/<device>`.
    Buffer,
    /// sysfs `in_*_raw` polled at `sampling_frequency_hz` (a device without
    /// a buffer, or one the bridge may not enable).
    Sysfs,
}

/// `[iio]`: the device and how it is read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IioTable {
    /// The IIO bus's device directory.
    pub sysfs_root: PathBuf,
    /// Where the character device is.
    pub dev_root: PathBuf,
    /// The device's name in both (`iio:deviceN`).
    pub device: String,
    /// `auto`, `buffer` or `sysfs`.
    pub source: SourceKind,
    /// The sampling rate to set (and, for `sysfs`, the poll rate), Hz;
    /// absent: the device's own (`sampling_frequency`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampling_frequency_hz: Option<f64>,
    /// `buffer/length`, scans: the kernel's FIFO for a bridge that is held
    /// up.
    pub buffer_length: u32,
    /// Set the device up (timestamp clock, rate, buffer); off: read it as
    /// it is (another process or udev sets it up).
    pub set_up: bool,
}

impl Default for IioTable {
    fn default() -> Self {
        Self {
            sysfs_root: PathBuf::from("/sys/bus/iio/devices"),
            dev_root: PathBuf::from("/dev"),
            device: "iio:device0".into(),
            source: SourceKind::Auto,
            sampling_frequency_hz: None,
            buffer_length: 128,
            set_up: true,
        }
    }
}

/// Where the knee angle of each sample comes from.
///
/// Only `none` exists: the samples carry `SENSOR_FLAG_NO_KNEE` (NaN). A
/// knee encoder is another variant here and another reader beside the IIO
/// source in [`crate::iio::run`] ([`crate::iio::run::KneeSource`]), sampled
/// when each IMU sample is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KneeKind {
    /// No knee sensor.
    #[default]
    None,
}

/// `[knee]`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KneeTable {
    /// The knee's source.
    pub source: KneeKind,
}

/// The whole file, as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuBridgeFile {
    /// `[bridge]`.
    #[serde(default)]
    pub bridge: ImuBridgeTable,
    /// `[imu]` (required: the mounting is this sensor on this socket).
    pub imu: ImuTable,
    /// `[iio]`.
    #[serde(default)]
    pub iio: IioTable,
    /// `[knee]`.
    #[serde(default)]
    pub knee: KneeTable,
    /// `[realtime]`.
    #[serde(default)]
    pub realtime: RealtimeTable,
}

/// The validated configuration the IMU bridge runs with.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuBridgeConfig {
    /// The instance prefix.
    pub instance: String,
    /// The iceoryx2 domain's directory.
    pub root_dir: PathBuf,
    /// The status period, ms.
    pub status_interval_ms: f64,
    /// The estimator's configuration (validated by the caller's reader
    /// and again by `rorag_imu::Estimator::new`).
    pub imu: rorag_imu::ImuConfig,
    /// `[iio]`.
    pub iio: IioTable,
    /// `[knee]`.
    pub knee: KneeKind,
    /// `[realtime]`, for the caller.
    pub realtime: RealtimeTable,
}

/// Largest sampling rate, Hz (IMUs of this class run at most 6.4 kHz;
/// the daemon's sensor buffer of 256 covers 40 ms of it).
pub const MAX_SAMPLING_HZ: f64 = 8000.0;

/// Largest `buffer_length`, scans.
pub const MAX_BUFFER_LENGTH: u32 = 65_536;

impl ImuBridgeFile {
    /// Parses TOML text (types and keys only); `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        parse_toml(text, path)
    }

    /// The daemon file named by `bridge.daemon_config` (relative: beside
    /// `path`, this file).
    pub fn daemon_config_path(&self, path: &Path) -> Option<PathBuf> {
        Some(beside(path, self.bridge.daemon_config.as_ref()?))
    }

    /// The IMU file named by `imu.config` (relative: beside `path`).
    pub fn imu_config_path(&self, path: &Path) -> PathBuf {
        beside(path, &self.imu.config)
    }

    /// The configuration to run with: `imu` is the IMU file's (read by the
    /// caller from [`Self::imu_config_path`]), `daemon` the daemon file's
    /// side; `text` and `path` this file's, for errors.
    pub fn resolve(
        &self,
        imu: rorag_imu::ImuConfig,
        daemon: Option<&DaemonSide>,
        text: &str,
        path: &Path,
    ) -> Result<ImuBridgeConfig, ConfigError> {
        let invalid = |field: &'static str, reason: String| {
            let (table, key) = field.split_once('.').unwrap_or(("", field));
            ConfigError::Invalid {
                path: path.into(),
                location: locate(text, table, key),
                field,
                reason,
            }
        };
        let b = &self.bridge;
        let (instance, root_dir) = resolve_domain(
            b.instance.as_deref(),
            b.root_dir.as_deref(),
            daemon,
            &invalid,
        )?;
        check_status_interval(b.status_interval_ms, &invalid)?;
        check_realtime(&self.realtime, &invalid)?;
        let i = &self.iio;
        let plain =
            !i.device.is_empty() && !i.device.contains('/') && i.device != "." && i.device != "..";
        if !plain {
            return Err(invalid(
                "iio.device",
                format!("{:?} must be a file name (iio:deviceN)", i.device),
            ));
        }
        let max_gap_s = imu.estimator.max_gap_s;
        if let Some(r) = i.sampling_frequency_hz {
            // Every interval must stay within the estimator's max_gap_s, or
            // each sample would restart it (docs/IMU.md §4).
            if !(r.is_finite() && r > 0.0 && r <= MAX_SAMPLING_HZ && 1.0 / r <= max_gap_s) {
                return Err(invalid(
                    "iio.sampling_frequency_hz",
                    format!(
                        "{r} must be within [{}, {MAX_SAMPLING_HZ}] Hz (one sample within the \
                         IMU file's estimator.max_gap_s = {max_gap_s} s)",
                        1.0 / max_gap_s
                    ),
                ));
            }
        }
        if !(1..=MAX_BUFFER_LENGTH).contains(&i.buffer_length) {
            return Err(invalid(
                "iio.buffer_length",
                format!(
                    "{} must be within [1, {MAX_BUFFER_LENGTH}]",
                    i.buffer_length
                ),
            ));
        }
        Ok(ImuBridgeConfig {
            instance,
            root_dir,
            status_interval_ms: b.status_interval_ms,
            imu,
            iio: i.clone(),
            knee: self.knee.source,
            realtime: self.realtime.clone(),
        })
    }

    /// The file as commented TOML (the packaged sample); parses back to
    /// `self`.
    pub fn to_commented_toml(&self, header: &str) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        for line in header.lines() {
            let _ = writeln!(s, "{}", format!("# {line}").trim_end());
        }
        let b = &self.bridge;
        s.push_str(
            "\n# The bridge: the IMU's samples (Linux IIO) -> the thigh angle (rorag-imu) ->\n\
             # P/sensor, the daemon's one sensor. docs/PROTOCOL.md, \"The IMU bridge\".\n[bridge]\n",
        );
        let opt =
            |s: &mut String, key: &str, value: Option<String>, doc: &str, absent: &str| match value
            {
                Some(v) => {
                    let _ = writeln!(s, "{key} = {v}  # {doc}");
                }
                None => {
                    let _ = writeln!(s, "# {key}: {doc} (absent: {absent}).");
                }
            };
        opt(
            &mut s,
            "daemon_config",
            b.daemon_config
                .as_ref()
                .map(|p| toml_string(&p.to_string_lossy())),
            "the daemon's config file; instance and root_dir come from it",
            "none",
        );
        opt(
            &mut s,
            "instance",
            b.instance.as_deref().map(toml_string),
            "the daemon's service prefix P",
            "the daemon's ipc.instance, else \"rorag\"",
        );
        opt(
            &mut s,
            "root_dir",
            b.root_dir.as_deref().map(toml_string),
            "the iceoryx2 domain's directory",
            "the daemon's ipc.root_dir, else \"/run/rorag\"",
        );
        let _ = writeln!(
            s,
            "status_interval_ms = {:?}  # P/bridge/imu/status period, ms",
            b.status_interval_ms
        );
        s.push_str(
            "\n# The estimator's file: the mounting from `rorag calibrate-imu` (docs/IMU.md).\n[imu]\n",
        );
        let _ = writeln!(
            s,
            "config = {}  # relative: beside this file",
            toml_string(&self.imu.config.to_string_lossy())
        );
        let i = &self.iio;
        s.push_str(
            "\n# The IIO device: <sysfs_root>/<device> (scan_elements/, in_*_scale) and\n\
             # <dev_root>/<device> (the buffer). Documentation/ABI/testing/sysfs-bus-iio.\n[iio]\n",
        );
        let _ = writeln!(
            s,
            "sysfs_root = {}  # the IIO bus's devices",
            toml_string(&i.sysfs_root.to_string_lossy())
        );
        let _ = writeln!(
            s,
            "dev_root = {}  # where the character device is",
            toml_string(&i.dev_root.to_string_lossy())
        );
        let _ = writeln!(s, "device = {}  # iio:deviceN", toml_string(&i.device));
        let _ = writeln!(
            s,
            "source = \"{}\"  # auto: the buffer if the device has one, else sysfs; buffer: the character device; sysfs: in_*_raw polled",
            match i.source {
                SourceKind::Auto => "auto",
                SourceKind::Buffer => "buffer",
                SourceKind::Sysfs => "sysfs",
            }
        );
        opt(
            &mut s,
            "sampling_frequency_hz",
            i.sampling_frequency_hz.map(|v| format!("{v:?}")),
            "sampling rate to set (sysfs: the poll rate), Hz; one sample within estimator.max_gap_s",
            "the device's own sampling_frequency",
        );
        let _ = writeln!(
            s,
            "buffer_length = {}  # buffer/length, scans",
            i.buffer_length
        );
        let _ = writeln!(
            s,
            "set_up = {}  # set the timestamp clock, the rate and the buffer; each refusal is logged",
            i.set_up
        );
        s.push_str("\n# The knee angle: none (NaN, SENSOR_FLAG_NO_KNEE); an encoder is not built yet.\n[knee]\nsource = \"none\"\n");
        realtime_toml(&mut s, &self.realtime);
        s
    }
}

/// Reads the file at `path`: its text and its typed tables.
pub fn load(path: &Path) -> Result<(String, ImuBridgeFile), ConfigError> {
    let text = crate::config::read(path)?;
    let file = ImuBridgeFile::parse(&text, path)?;
    Ok((text, file))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "[imu]\nconfig = \"imu.toml\"\n";

    fn resolve(text: &str) -> Result<ImuBridgeConfig, ConfigError> {
        let path = Path::new("/etc/rorag/bridge-imu.toml");
        ImuBridgeFile::parse(text, path)?.resolve(rorag_imu::ImuConfig::default(), None, text, path)
    }

    #[test]
    fn defaults_and_paths() {
        let c = resolve(MIN).unwrap();
        assert_eq!(c.instance, "rorag");
        assert_eq!(c.root_dir, Path::new("/run/rorag"));
        assert_eq!(c.iio.source, SourceKind::Auto);
        assert_eq!(c.iio.device, "iio:device0");
        assert_eq!(c.knee, KneeKind::None);
        let f = ImuBridgeFile::parse(MIN, Path::new("x")).unwrap();
        assert_eq!(
            f.imu_config_path(Path::new("/etc/rorag/bridge-imu.toml")),
            Path::new("/etc/rorag/imu.toml")
        );
    }

    #[test]
    fn broken_rules_name_the_key_and_line() {
        for (extra, field, line) in [
            (
                "[iio]\nsampling_frequency_hz = 20.0\n",
                "iio.sampling_frequency_hz",
                4,
            ),
            (
                "[iio]\nsampling_frequency_hz = -1.0\n",
                "iio.sampling_frequency_hz",
                4,
            ),
            ("[iio]\ndevice = \"../x\"\n", "iio.device", 4),
            ("[iio]\nbuffer_length = 0\n", "iio.buffer_length", 4),
            (
                "[bridge]\nstatus_interval_ms = 0.0\n",
                "bridge.status_interval_ms",
                4,
            ),
            ("[bridge]\ninstance = \"a b\"\n", "bridge.instance", 4),
            (
                "[realtime]\nfifo_priority = 100\n",
                "realtime.fifo_priority",
                4,
            ),
        ] {
            let text = format!("{MIN}{extra}");
            let e = resolve(&text).unwrap_err();
            assert!(
                matches!(&e, ConfigError::Invalid { field: f, .. } if *f == field),
                "{extra}: {e}"
            );
            assert!(
                e.to_string()
                    .starts_with(&format!("/etc/rorag/bridge-imu.toml:{line}:")),
                "{e}"
            );
        }
        let e = resolve("[iio]\nsource = \"spi\"\n").unwrap_err();
        assert!(e.to_string().contains(":2:"), "{e}");
        let e = resolve("[iio]\ndevice = \"iio:device0\"\n").unwrap_err();
        assert!(e.to_string().contains("imu"), "[imu] is required: {e}");
        let e = resolve(&format!("{MIN}[knee]\nsource = \"encoder\"\n")).unwrap_err();
        assert!(e.to_string().contains(":4:"), "{e}");
    }

    #[test]
    fn the_commented_file_parses_back_to_itself() {
        let mut f = ImuBridgeFile::parse(MIN, Path::new("b.toml")).unwrap();
        let text = f.to_commented_toml("header");
        assert_eq!(
            ImuBridgeFile::parse(&text, Path::new("b.toml")).unwrap(),
            f,
            "{text}"
        );
        f.bridge.daemon_config = Some("/etc/rorag/rorag.toml".into());
        f.iio.sampling_frequency_hz = Some(200.0);
        f.iio.source = SourceKind::Sysfs;
        f.realtime.fifo_priority = 60;
        let text = f.to_commented_toml("header");
        assert_eq!(
            ImuBridgeFile::parse(&text, Path::new("b.toml")).unwrap(),
            f,
            "{text}"
        );
    }
}
