//! One IIO device: its sysfs directory (`<sysfs_root>/iio:deviceN`), the
//! set-up the bridge attempts, the scales and offsets of its six channels,
//! and the two sources of samples: the buffered character device
//! (`<dev_root>/iio:deviceN`) or sysfs `in_*_raw` polled.
//!
//! Set-up (Documentation/ABI/testing/sysfs-bus-iio), each step only when
//! `set_up` is on, and each refusal (a read-only file, `EBUSY`, `EACCES`)
//! reported, never fatal: the bridge goes on with what the device has and
//! reads the layout it ends up with.
//!
//! 1. `current_timestamp_clock` = `monotonic` (the kernel stamps scans
//!    with `CLOCK_REALTIME` by default; samples on `P/sensor` are
//!    `CLOCK_MONOTONIC`). When it does not read `monotonic` the
//!    timestamp channel is not used: samples are stamped when read.
//! 2. `sampling_frequency` (the device's, or `in_accel_sampling_frequency`)
//!    to the configured rate; the value read back is the one in force.
//! 3. Buffered source: `buffer/enable` = 0 (the layout cannot change while
//!    it runs), the six channels' and the timestamp's `scan_elements/in_*_en`
//!    = 1, `buffer/length`, then `buffer/enable` = 1.

use std::fs::File;
use std::io::Read as _;
use std::os::unix::fs::FileExt as _;
use std::path::{Path, PathBuf};

use super::layout::{LayoutError, ScanChannel, ScanLayout, read_text};

/// The six channels the estimator needs, in `ImuSample` order: the
/// accelerometer's then the gyroscope's x, y, z.
pub const CHANNELS: [&str; 6] = [
    "accel_x",
    "accel_y",
    "accel_z",
    "anglvel_x",
    "anglvel_y",
    "anglvel_z",
];

/// The timestamp channel's name.
pub const TIMESTAMP: &str = "timestamp";

/// Why the device cannot be read; one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The layout or an attribute is missing or does not parse (at start).
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The device went away or a read failed for good (while running).
    #[error("{}: {what}", path.display())]
    Lost {
        /// The file.
        path: PathBuf,
        /// What happened.
        what: String,
    },
}

fn lost(path: &Path, what: impl Into<String>) -> DeviceError {
    DeviceError::Lost {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// `(raw + offset) * scale` of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversion {
    /// `in_X_scale` (or the type's shared one): m/s^2 or rad/s per LSB.
    pub scale: f64,
    /// `in_X_offset` (or the type's), LSB; 0 when absent.
    pub offset: f64,
}

impl Conversion {
    /// The physical value of `raw`.
    #[inline]
    pub fn apply(&self, raw: i64) -> f64 {
        (raw as f64 + self.offset) * self.scale
    }
}

/// What the set-up did and could not do: one line each, for the log.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SetupReport {
    /// Steps done.
    pub done: Vec<String>,
    /// Steps refused or impossible, with the reason.
    pub refused: Vec<String>,
}

/// An IIO device's directories.
#[derive(Debug, Clone, PartialEq)]
pub struct IioDevice {
    /// `<sysfs_root>/<name>`.
    pub sysfs_dir: PathBuf,
    /// `<dev_root>/<name>`.
    pub dev_path: PathBuf,
}

impl IioDevice {
    /// The device `name` (`iio:device0`) under the two roots.
    pub fn new(sysfs_root: &Path, dev_root: &Path, name: &str) -> Self {
        Self {
            sysfs_dir: sysfs_root.join(name),
            dev_path: dev_root.join(name),
        }
    }

    fn attr(&self, name: &str) -> PathBuf {
        self.sysfs_dir.join(name)
    }

    /// The device's `name` attribute (`bmi160`), if readable.
    pub fn model(&self) -> Option<String> {
        std::fs::read_to_string(self.attr("name"))
            .ok()
            .map(|s| s.trim().to_string())
    }

    /// Writes `value` to attribute `name`; the report says whether it was
    /// taken.
    fn try_write(&self, name: &str, value: &str, report: &mut SetupReport) -> bool {
        let path = self.attr(name);
        match std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .and_then(|f| f.write_at(format!("{value}\n").as_bytes(), 0))
        {
            Ok(_) => {
                report.done.push(format!("{} = {value}", path.display()));
                true
            }
            Err(e) => {
                report
                    .refused
                    .push(format!("{} = {value}: {e}", path.display()));
                false
            }
        }
    }

    /// Step 1: the timestamp clock; whether the device's stamps are
    /// `CLOCK_MONOTONIC` afterwards.
    pub fn set_up_clock(&self, set_up: bool, report: &mut SetupReport) -> bool {
        let name = "current_timestamp_clock";
        if !self.attr(name).exists() {
            report.refused.push(format!(
                "{}: absent (a kernel before 4.10 stamps with CLOCK_REALTIME): samples are \
                 stamped when read",
                self.attr(name).display()
            ));
            return false;
        }
        let reads = |d: &Self| {
            std::fs::read_to_string(d.attr(name))
                .map(|s| s.trim().to_string())
                .unwrap_or_default()
        };
        if reads(self) != "monotonic" && set_up {
            self.try_write(name, "monotonic", report);
        }
        let now = reads(self);
        if now == "monotonic" {
            true
        } else {
            report.refused.push(format!(
                "{}: reads `{now}`, not monotonic: the timestamp channel is not used, samples \
                 are stamped when read",
                self.attr(name).display()
            ));
            false
        }
    }

    /// Step 2: the sampling frequency; the rate in force afterwards, Hz
    /// (None when the device does not say).
    pub fn set_up_rate(
        &self,
        set_up: bool,
        rate_hz: Option<f64>,
        report: &mut SetupReport,
    ) -> Option<f64> {
        let name = ["sampling_frequency", "in_accel_sampling_frequency"]
            .into_iter()
            .find(|n| self.attr(n).exists());
        let Some(name) = name else {
            report.refused.push(format!(
                "{}: no sampling_frequency attribute: the rate is the device's own",
                self.sysfs_dir.display()
            ));
            return None;
        };
        if let (true, Some(r)) = (set_up, rate_hz) {
            self.try_write(name, &format!("{r}"), report);
        }
        let text = std::fs::read_to_string(self.attr(name)).ok()?;
        text.trim().parse::<f64>().ok().filter(|r| *r > 0.0)
    }

    /// Step 3: the buffer, enabled on the six channels and the timestamp.
    pub fn set_up_buffer(&self, set_up: bool, length: u32, report: &mut SetupReport) {
        if !set_up {
            return;
        }
        let buffer = if self.attr("buffer0").is_dir() {
            "buffer0"
        } else {
            "buffer"
        };
        self.try_write(&format!("{buffer}/enable"), "0", report);
        for ch in CHANNELS.iter().chain(&[TIMESTAMP]) {
            let en = format!("scan_elements/in_{ch}_en");
            if self.attr(&en).exists() {
                self.try_write(&en, "1", report);
            }
        }
        self.try_write(&format!("{buffer}/length"), &length.to_string(), report);
        self.try_write(&format!("{buffer}/enable"), "1", report);
    }

    /// Gives the files the bridge reads and sets up to `uid:gid` (run as
    /// root before the bridge runs unprivileged: sysfs and udev create them
    /// root-only): the character device, `current_timestamp_clock`,
    /// `sampling_frequency`, the buffer's `enable` and `length`, and every
    /// `scan_elements/in_*_en`. Those absent are left out; the ones changed
    /// are returned.
    pub fn prepare(&self, uid: u32, gid: u32) -> Result<Vec<PathBuf>, DeviceError> {
        let mut paths = vec![
            self.dev_path.clone(),
            self.attr("current_timestamp_clock"),
            self.attr("sampling_frequency"),
            self.attr("in_accel_sampling_frequency"),
        ];
        for b in ["buffer", "buffer0"] {
            paths.push(self.attr(&format!("{b}/enable")));
            paths.push(self.attr(&format!("{b}/length")));
        }
        if let Ok(entries) = std::fs::read_dir(self.attr("scan_elements")) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().ends_with("_en") {
                    paths.push(e.path());
                }
            }
        }
        let mut changed = Vec::new();
        for p in paths {
            if !p.exists() {
                continue;
            }
            std::os::unix::fs::chown(&p, Some(uid), Some(gid))
                .map_err(|e| lost(&p, format!("cannot give it to {uid}:{gid}: {e}")))?;
            changed.push(p);
        }
        Ok(changed)
    }

    /// The conversion of channel `name` (`accel_x`): its own scale and
    /// offset, else its type's (`in_accel_scale`); a scale is required.
    pub fn conversion(&self, name: &str) -> Result<Conversion, LayoutError> {
        let kind = name.split('_').next().unwrap_or(name);
        let find = |what: &str| {
            [
                self.attr(&format!("in_{name}_{what}")),
                self.attr(&format!("in_{kind}_{what}")),
            ]
            .into_iter()
            .find(|p| p.exists())
        };
        let number = |path: &Path| -> Result<f64, LayoutError> {
            let text = read_text(path)?;
            text.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| LayoutError {
                    path: path.to_path_buf(),
                    what: format!("`{}` is not a finite number", text.trim()),
                })
        };
        let scale_path = find("scale").ok_or_else(|| LayoutError {
            path: self.attr(&format!("in_{name}_scale")),
            what: format!("no scale for `{name}` (nor in_{kind}_scale)"),
        })?;
        let scale = number(&scale_path)?;
        if scale == 0.0 {
            return Err(LayoutError {
                path: scale_path,
                what: "a scale of 0 reads every sample as 0".into(),
            });
        }
        let offset = match find("offset") {
            Some(p) => number(&p)?,
            None => 0.0,
        };
        Ok(Conversion { scale, offset })
    }

    /// The six conversions, in [`CHANNELS`] order.
    pub fn conversions(&self) -> Result<[Conversion; 6], LayoutError> {
        let mut out = [Conversion {
            scale: 1.0,
            offset: 0.0,
        }; 6];
        for (o, name) in out.iter_mut().zip(CHANNELS) {
            *o = self.conversion(name)?;
        }
        Ok(out)
    }
}

/// One decoded sample, physical units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RawSample {
    /// The device's stamp (timestamp channel, `CLOCK_MONOTONIC`), ns; None
    /// without one.
    pub t_ns: Option<u64>,
    /// Specific force, m/s^2, sensor axes.
    pub acc_m_s2: [f64; 3],
    /// Angular rate, rad/s, sensor axes.
    pub gyro_rad_s: [f64; 3],
}

/// The decoder of one scan: the six channels' places and conversions and
/// the timestamp's place.
#[derive(Debug, Clone)]
pub struct ScanDecoder {
    layout: ScanLayout,
    channels: [ScanChannel; 6],
    conversions: [Conversion; 6],
    timestamp: Option<ScanChannel>,
}

impl ScanDecoder {
    /// A decoder of `layout` (read from `scan_elements`, named in errors)
    /// with the six `conversions`; `use_timestamp`: take the timestamp
    /// channel when it is enabled.
    pub fn new(
        layout: ScanLayout,
        scan_elements: &Path,
        conversions: [Conversion; 6],
        use_timestamp: bool,
    ) -> Result<Self, LayoutError> {
        let mut found = Vec::with_capacity(6);
        for name in CHANNELS {
            let c = layout.channel(name).ok_or_else(|| LayoutError {
                path: scan_elements.join(format!("in_{name}_en")),
                what: format!("`{name}` is not enabled (or absent): the estimator needs all six of {CHANNELS:?}"),
            })?;
            if c.ty.repeat != 1 {
                return Err(LayoutError {
                    path: scan_elements.join(format!("in_{name}_type")),
                    what: format!("`{name}` repeats {} words; one expected", c.ty.repeat),
                });
            }
            found.push(c.clone());
        }
        let timestamp = layout.channel(TIMESTAMP).filter(|_| use_timestamp).cloned();
        if let Some(t) = &timestamp
            && t.ty.storagebits != 64
        {
            return Err(LayoutError {
                path: scan_elements.join("in_timestamp_type"),
                what: "the timestamp is not a 64-bit word".into(),
            });
        }
        let channels: [ScanChannel; 6] = found.try_into().map_err(|_| LayoutError {
            path: scan_elements.to_path_buf(),
            what: "six channels expected".into(),
        })?;
        Ok(Self {
            layout,
            channels,
            conversions,
            timestamp,
        })
    }

    /// Bytes of one scan.
    pub fn scan_bytes(&self) -> usize {
        self.layout.scan_bytes
    }

    /// The layout.
    pub fn layout(&self) -> &ScanLayout {
        &self.layout
    }

    /// Whether samples carry the device's stamp.
    pub fn has_timestamp(&self) -> bool {
        self.timestamp.is_some()
    }

    /// Decodes one scan (`scan.len() >= scan_bytes()`).
    #[inline]
    pub fn decode(&self, scan: &[u8]) -> RawSample {
        let mut v = [0.0; 6];
        for ((out, c), conv) in v.iter_mut().zip(&self.channels).zip(&self.conversions) {
            *out = conv.apply(c.ty.decode(&scan[c.offset..]));
        }
        RawSample {
            t_ns: self
                .timestamp
                .as_ref()
                .map(|t| t.ty.decode(&scan[t.offset..]) as u64),
            acc_m_s2: [v[0], v[1], v[2]],
            gyro_rad_s: [v[3], v[4], v[5]],
        }
    }
}

/// What one read of a source gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadOutcome {
    /// Nothing within the timeout (or a signal).
    Idle,
    /// `scans` whole scans decoded into the output; `short`: the read
    /// ended inside a scan (its start is kept for the next).
    Scans {
        /// Scans decoded.
        scans: usize,
        /// Whether a partial scan was left over.
        short: bool,
    },
}

/// The buffered character device, read without blocking after `poll(2)`.
pub struct BufferSource {
    file: File,
    path: PathBuf,
    decoder: ScanDecoder,
    buf: Vec<u8>,
    /// Bytes of a partial scan at the start of `buf`.
    kept: usize,
}

/// Scans one read takes at most.
pub const SCANS_PER_READ: usize = 64;

impl BufferSource {
    /// Opens `path` (non-blocking) for `decoder`'s layout.
    pub fn open(path: &Path, decoder: ScanDecoder) -> Result<Self, DeviceError> {
        use std::os::unix::fs::OpenOptionsExt as _;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(|e| lost(path, format!("cannot open: {e}")))?;
        let buf = vec![0u8; decoder.scan_bytes() * SCANS_PER_READ];
        Ok(Self {
            file,
            path: path.to_path_buf(),
            decoder,
            buf,
            kept: 0,
        })
    }

    /// The decoder.
    pub fn decoder(&self) -> &ScanDecoder {
        &self.decoder
    }

    /// Waits up to `timeout_ns` for data, reads what is there (at most
    /// [`SCANS_PER_READ`] scans) and decodes every whole scan into `out`
    /// (cleared first; its capacity is kept). End of file (the writer of a
    /// FIFO gone) and read errors other than `EAGAIN`/`EINTR` are the
    /// device lost.
    pub fn read(
        &mut self,
        timeout_ns: u64,
        out: &mut Vec<RawSample>,
    ) -> Result<ReadOutcome, DeviceError> {
        use std::os::fd::AsRawFd as _;
        out.clear();
        let mut pfd = libc::pollfd {
            fd: self.file.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ts = libc::timespec {
            tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (timeout_ns % 1_000_000_000) as _,
        };
        // SAFETY: one valid pollfd of an open file, a valid timespec.
        let rc = unsafe { libc::ppoll(&mut pfd, 1, &ts, core::ptr::null()) };
        if rc <= 0 {
            return Ok(ReadOutcome::Idle);
        }
        if pfd.revents & (libc::POLLERR | libc::POLLNVAL) != 0 {
            return Err(lost(
                &self.path,
                "poll reports an error: the device is gone",
            ));
        }
        let n = match self.file.read(&mut self.buf[self.kept..]) {
            Ok(0) => {
                return Err(lost(
                    &self.path,
                    "end of file: the device (or the FIFO's writer) is gone",
                ));
            }
            Ok(n) => n,
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::Interrupted =>
            {
                return Ok(ReadOutcome::Idle);
            }
            Err(e) => return Err(lost(&self.path, format!("read failed: {e}"))),
        };
        let have = self.kept + n;
        let size = self.decoder.scan_bytes();
        let scans = have / size;
        for k in 0..scans {
            out.push(self.decoder.decode(&self.buf[k * size..(k + 1) * size]));
        }
        let rest = have - scans * size;
        self.buf.copy_within(scans * size..have, 0);
        self.kept = rest;
        Ok(ReadOutcome::Scans {
            scans,
            short: rest > 0,
        })
    }
}

/// sysfs `in_*_raw` polled: the six files kept open and re-read at offset 0.
pub struct SysfsSource {
    files: Vec<(File, PathBuf)>,
    conversions: [Conversion; 6],
    text: [u8; 32],
}

impl SysfsSource {
    /// Opens the six `in_X_raw` files of `device`.
    pub fn open(device: &IioDevice, conversions: [Conversion; 6]) -> Result<Self, DeviceError> {
        let mut files = Vec::with_capacity(6);
        for name in CHANNELS {
            let path = device.attr(&format!("in_{name}_raw"));
            let f = File::open(&path).map_err(|e| LayoutError {
                path: path.clone(),
                what: format!("cannot open: {e}"),
            })?;
            files.push((f, path));
        }
        Ok(Self {
            files,
            conversions,
            text: [0; 32],
        })
    }

    /// One reading of the six values (no stamp: the caller stamps it).
    pub fn read(&mut self) -> Result<RawSample, DeviceError> {
        let mut v = [0.0; 6];
        for ((out, (file, path)), conv) in v.iter_mut().zip(&self.files).zip(&self.conversions) {
            let n = file
                .read_at(&mut self.text, 0)
                .map_err(|e| lost(path, format!("read failed: {e}")))?;
            let raw = core::str::from_utf8(&self.text[..n])
                .ok()
                .and_then(|s| s.trim().parse::<i64>().ok())
                .ok_or_else(|| lost(path, "not an integer"))?;
            *out = conv.apply(raw);
        }
        Ok(RawSample {
            t_ns: None,
            acc_m_s2: [v[0], v[1], v[2]],
            gyro_rad_s: [v[3], v[4], v[5]],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A device directory under the temp dir with `files` (relative path,
    /// content).
    fn tree(name: &str, files: &[(&str, &str)]) -> IioDevice {
        let root =
            std::env::temp_dir().join(format!("rorag-iio-unit-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dev = IioDevice::new(&root.join("sys"), &root.join("dev"), "iio:device0");
        for (f, v) in files {
            let p = dev.sysfs_dir.join(f);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, v).unwrap();
        }
        dev
    }

    fn cleanup(dev: &IioDevice) {
        let _ = std::fs::remove_dir_all(dev.sysfs_dir.parent().unwrap().parent().unwrap());
    }

    #[test]
    fn a_channels_own_scale_and_offset_win_over_its_types() {
        let dev = tree(
            "scales",
            &[
                ("in_accel_scale", "0.5\n"),
                ("in_accel_z_scale", "0.25\n"),
                ("in_accel_offset", "-4\n"),
                ("in_anglvel_scale", "0.001\n"),
            ],
        );
        let c = dev.conversion("accel_x").unwrap();
        assert_eq!((c.scale, c.offset), (0.5, -4.0));
        assert_eq!(
            dev.conversion("accel_z").unwrap().apply(8),
            1.0,
            "(8 - 4) * 0.25"
        );
        assert_eq!(dev.conversion("anglvel_y").unwrap().offset, 0.0);
        std::fs::write(dev.sysfs_dir.join("in_anglvel_scale"), "nan\n").unwrap();
        let e = dev.conversion("anglvel_y").unwrap_err();
        assert!(
            e.to_string().contains("in_anglvel_scale") && e.to_string().contains("finite"),
            "{e}"
        );
        std::fs::remove_file(dev.sysfs_dir.join("in_anglvel_scale")).unwrap();
        let e = dev.conversion("anglvel_x").unwrap_err();
        assert!(e.to_string().contains("in_anglvel_x_scale"), "{e}");
        cleanup(&dev);
    }

    #[test]
    fn a_scan_decodes_into_sample_order_with_the_timestamp() {
        // gyro first (bmi160's order), s16 le; the timestamp at 16.
        let mut files = vec![];
        let names = [
            "anglvel_x",
            "anglvel_y",
            "anglvel_z",
            "accel_x",
            "accel_y",
            "accel_z",
        ];
        let owned: Vec<(String, String)> = names
            .iter()
            .enumerate()
            .flat_map(|(i, n)| {
                [
                    (format!("scan_elements/in_{n}_en"), "1\n".to_string()),
                    (format!("scan_elements/in_{n}_index"), format!("{i}\n")),
                    (
                        format!("scan_elements/in_{n}_type"),
                        "le:s16/16>>0\n".to_string(),
                    ),
                ]
            })
            .chain([
                ("scan_elements/in_timestamp_en".into(), "1\n".into()),
                ("scan_elements/in_timestamp_index".into(), "6\n".into()),
                (
                    "scan_elements/in_timestamp_type".into(),
                    "le:s64/64>>0\n".into(),
                ),
                ("in_accel_scale".into(), "0.01\n".into()),
                ("in_anglvel_scale".into(), "0.001\n".into()),
            ])
            .collect();
        for (f, v) in &owned {
            files.push((f.as_str(), v.as_str()));
        }
        let dev = tree("decode", &files);
        let se = dev.sysfs_dir.join("scan_elements");
        let layout = ScanLayout::read(&se).unwrap();
        let d = ScanDecoder::new(layout, &se, dev.conversions().unwrap(), true).unwrap();
        assert_eq!(d.scan_bytes(), 24);
        let mut scan = [0u8; 24];
        for (k, v) in [1i16, -2, 3, 100, -200, 981].iter().enumerate() {
            scan[2 * k..2 * k + 2].copy_from_slice(&v.to_le_bytes());
        }
        scan[16..].copy_from_slice(&123_456_789u64.to_le_bytes());
        let s = d.decode(&scan);
        assert_eq!(s.t_ns, Some(123_456_789));
        assert_eq!(s.gyro_rad_s, [0.001, -0.002, 0.003]);
        assert_eq!(s.acc_m_s2, [1.0, -2.0, 9.81]);
        // Without the timestamp's use (a clock that is not monotonic).
        let layout = ScanLayout::read(&se).unwrap();
        let d = ScanDecoder::new(layout, &se, dev.conversions().unwrap(), false).unwrap();
        assert_eq!(d.decode(&scan).t_ns, None);
        assert_eq!(
            d.scan_bytes(),
            24,
            "the layout is the device's all the same"
        );
        // A channel missing from the scan is named.
        std::fs::write(se.join("in_accel_y_en"), "0\n").unwrap();
        let layout = ScanLayout::read(&se).unwrap();
        let e = ScanDecoder::new(layout, &se, dev.conversions().unwrap(), true).unwrap_err();
        assert!(e.to_string().contains("in_accel_y_en"), "{e}");
        cleanup(&dev);
    }

    #[test]
    fn the_set_up_reports_what_it_did_and_what_it_could_not() {
        let dev = tree(
            "setup",
            &[
                ("current_timestamp_clock", "realtime\n"),
                ("sampling_frequency", "100\n"),
                ("buffer/enable", "0\n"),
                ("buffer/length", "0\n"),
                ("scan_elements/in_accel_x_en", "0\n"),
            ],
        );
        let mut r = SetupReport::default();
        assert!(dev.set_up_clock(true, &mut r), "set to monotonic");
        assert_eq!(dev.set_up_rate(true, Some(200.0), &mut r), Some(200.0));
        dev.set_up_buffer(true, 64, &mut r);
        let read = |f: &str| std::fs::read_to_string(dev.sysfs_dir.join(f)).unwrap();
        assert_eq!(read("buffer/enable"), "1\n");
        assert_eq!(read("buffer/length"), "64\n");
        assert_eq!(read("scan_elements/in_accel_x_en"), "1\n");
        assert!(r.refused.is_empty(), "{r:?}");
        // Set-up off: the device as it is, its clock not used.
        let dev2 = tree("setup-off", &[("current_timestamp_clock", "realtime\n")]);
        let mut r = SetupReport::default();
        assert!(!dev2.set_up_clock(false, &mut r));
        assert!(r.refused.iter().any(|l| l.contains("realtime")), "{r:?}");
        assert_eq!(dev2.set_up_rate(false, Some(200.0), &mut r), None);
        assert!(
            r.refused.iter().any(|l| l.contains("sampling_frequency")),
            "{r:?}"
        );
        cleanup(&dev);
        cleanup(&dev2);
    }
}
