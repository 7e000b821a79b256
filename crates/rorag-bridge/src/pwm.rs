//! Linux PWM through sysfs (the kernel's `Documentation/ABI/testing/sysfs-class-pwm`
//! and `Documentation/driver-api/pwm.rst`): a chip is
//! `<root>/pwmchipN/`; writing channel `M` to its `export` creates
//! `pwmM/` with `period`, `duty_cycle` (both ns, decimal text) and
//! `enable` (`0`/`1`). The kernel refuses a `duty_cycle` above `period`,
//! and a `period` below the `duty_cycle` in force (`EINVAL`).
//!
//! Set-up (at the first write, and again after any failed write: the
//! channel may have been unexported, or its chip rebound): export the
//! channel unless `pwmM/` exists, wait for it to appear (at most
//! [`EXPORT_WAIT_MS`]), set `period` and the wanted `duty_cycle` in the
//! order the kernel accepts (the duty first when the period in force is at
//! least the new duty, else the period first), then `enable` = 1. Each
//! later command writes `duty_cycle` only.
//!
//! Every write opens the attribute, writes the decimal value with a
//! newline at offset 0 in one `write(2)` and closes it, so a write goes to
//! the attribute that is there now (an unexported and re-exported channel
//! is not a stale descriptor) and a failure is seen at once. (A fake tree of
//! regular files, as the tests use, then holds the value on its first
//! line.) The kernel skips a write of the state in force
//! (`pwm_apply_might_sleep` compares states), so an unchanged duty costs a
//! system call and no hardware access. The channel is never disabled or
//! unexported by the bridge: a disabled PWM drives 0 A, which releases the
//! knee.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::calibration::CalibrationTable;
use crate::driver::{Driver, DriverError, DriverOp};

/// Longest wait for `pwmM/` to appear after the export, ms. The kernel
/// creates it before the write to `export` returns; the wait covers udev
/// setting its permissions for a non-root user. Short, since the bridge's
/// loop waits with it (a channel that does not appear is an error, retried
/// at the next command or re-assertion).
pub const EXPORT_WAIT_MS: u64 = 100;

/// The PWM channel and its calibration (validated by the configuration).
#[derive(Debug, Clone, PartialEq)]
pub struct PwmSettings {
    /// The class directory, `/sys/class/pwm` on a board (tests: a fake tree).
    pub sysfs_root: PathBuf,
    /// Chip number `N` of `pwmchipN`.
    pub chip: u32,
    /// Channel number `M` of `pwmM`.
    pub channel: u32,
    /// PWM period, ns.
    pub period_ns: u64,
    /// Current -> duty cycle (ns), duties within `[0, period_ns]`.
    pub calibration: CalibrationTable,
}

/// A PWM channel driven through sysfs (module docs).
#[derive(Debug)]
pub struct SysfsPwm {
    settings: PwmSettings,
    channel_dir: PathBuf,
    export: PathBuf,
    period: PathBuf,
    duty_cycle: PathBuf,
    enable: PathBuf,
    needs_setup: bool,
}

impl SysfsPwm {
    /// The driver of `settings` (no I/O: the first [`Driver::set_current`]
    /// sets the channel up).
    pub fn new(settings: PwmSettings) -> Self {
        let chip_dir = settings
            .sysfs_root
            .join(format!("pwmchip{}", settings.chip));
        let channel_dir = chip_dir.join(format!("pwm{}", settings.channel));
        Self {
            export: chip_dir.join("export"),
            period: channel_dir.join("period"),
            duty_cycle: channel_dir.join("duty_cycle"),
            enable: channel_dir.join("enable"),
            channel_dir,
            settings,
            needs_setup: true,
        }
    }

    /// The channel's directory (`<root>/pwmchipN/pwmM`).
    pub fn channel_dir(&self) -> &Path {
        &self.channel_dir
    }

    /// Exports the channel unless `pwmM/` exists, and waits for it (at
    /// most [`EXPORT_WAIT_MS`]).
    fn export_if_missing(&self) -> Result<(), DriverError> {
        if self.channel_dir.is_dir() {
            return Ok(());
        }
        // EBUSY: exported meanwhile (by another process); the wait below
        // decides.
        if let Err(e) = write_value(&self.export, u64::from(self.settings.channel))
            && e.raw_os_error() != Some(libc::EBUSY)
        {
            return Err(DriverError::io(DriverOp::Export, &e));
        }
        let until = rorag_protocol::clock::monotonic_ns() + EXPORT_WAIT_MS * 1_000_000;
        while !self.duty_cycle.exists() {
            if rorag_protocol::clock::monotonic_ns() > until {
                return Err(DriverError {
                    op: DriverOp::Export,
                    errno: libc::ETIMEDOUT,
                });
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        Ok(())
    }

    /// Exports the channel (if needed) and gives its `period`,
    /// `duty_cycle` and `enable` to `uid`:`gid`, so that the bridge can run
    /// as the daemon's unprivileged user: `export` and the attributes the
    /// kernel creates belong to root. Run as root before the bridge starts
    /// (the unit's `ExecStartPre=+`); writes no value.
    pub fn prepare(&self, uid: u32, gid: u32) -> Result<(), DriverError> {
        self.export_if_missing()?;
        for path in [&self.period, &self.duty_cycle, &self.enable] {
            std::os::unix::fs::chown(path, Some(uid), Some(gid))
                .map_err(|e| DriverError::io(DriverOp::Configure, &e))?;
        }
        Ok(())
    }

    /// Export (if needed), period, `duty_ns`, enable (module docs).
    fn setup(&mut self, duty_ns: u64) -> Result<(), DriverError> {
        self.export_if_missing()?;
        // The period in force (0 when unreadable: then the period first).
        let period_now = std::fs::read_to_string(&self.period)
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
            .unwrap_or(0);
        let write =
            |path: &Path, v: u64, op| write_value(path, v).map_err(|e| DriverError::io(op, &e));
        if duty_ns <= period_now {
            write(&self.duty_cycle, duty_ns, DriverOp::Write)?;
            write(&self.period, self.settings.period_ns, DriverOp::Configure)?;
        } else {
            write(&self.period, self.settings.period_ns, DriverOp::Configure)?;
            write(&self.duty_cycle, duty_ns, DriverOp::Write)?;
        }
        write(&self.enable, 1, DriverOp::Enable)
    }
}

impl Driver for SysfsPwm {
    fn describe(&self) -> String {
        format!(
            "pwm {} (period {} ns)",
            self.channel_dir.display(),
            self.settings.period_ns
        )
    }

    fn set_current(&mut self, current_a: f64) -> Result<u64, DriverError> {
        let duty_ns = self.settings.calibration.output(current_a);
        let result = if self.needs_setup {
            self.setup(duty_ns)
        } else {
            write_value(&self.duty_cycle, duty_ns).map_err(|e| DriverError::io(DriverOp::Write, &e))
        };
        self.needs_setup = result.is_err();
        result.map(|()| duty_ns)
    }
}

/// Writes `value` as decimal text and a newline to `path` in one
/// `write(2)` at offset 0. No allocation: the text is formatted on the
/// stack, and the standard library converts a path this short to a C
/// string on the stack too.
fn write_value(path: &Path, value: u64) -> std::io::Result<()> {
    let mut buf = [0u8; 24];
    let mut cursor = &mut buf[..];
    // u64::MAX has 20 digits: it always fits.
    let _ = writeln!(cursor, "{value}");
    let len = 24 - cursor.len();
    let file = std::fs::OpenOptions::new().write(true).open(path)?;
    let written = std::os::unix::fs::FileExt::write_at(&file, &buf[..len], 0)?;
    if written != len {
        return Err(std::io::Error::from_raw_os_error(libc::EIO));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::CalibrationPoint as P;

    /// A fake sysfs class directory with chip 0 exported or not.
    fn fake(name: &str, exported: bool) -> PathBuf {
        let root =
            std::env::temp_dir().join(format!("rorag-pwm-unit-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let chip = root.join("pwmchip0");
        std::fs::create_dir_all(&chip).unwrap();
        std::fs::write(chip.join("export"), "").unwrap();
        std::fs::write(chip.join("npwm"), "2\n").unwrap();
        if exported {
            make_channel(&chip.join("pwm1"));
        }
        root
    }

    fn make_channel(dir: &Path) {
        std::fs::create_dir_all(dir).unwrap();
        for (f, v) in [
            ("period", "0\n"),
            ("duty_cycle", "0\n"),
            ("enable", "0\n"),
            ("polarity", "normal\n"),
        ] {
            std::fs::write(dir.join(f), v).unwrap();
        }
    }

    fn settings(root: &Path) -> PwmSettings {
        PwmSettings {
            sysfs_root: root.to_path_buf(),
            chip: 0,
            channel: 1,
            period_ns: 50_000,
            calibration: CalibrationTable::new(
                vec![
                    P {
                        current_a: 0.0,
                        duty_ns: 0,
                    },
                    P {
                        current_a: 2.0,
                        duty_ns: 50_000,
                    },
                ],
                50_000,
                2.0,
            )
            .unwrap(),
        }
    }

    fn first_line(path: &Path) -> String {
        std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .next()
            .unwrap_or("")
            .to_string()
    }

    #[test]
    fn set_up_then_duty_through_the_table() {
        let root = fake("setup", true);
        let mut pwm = SysfsPwm::new(settings(&root));
        assert_eq!(pwm.set_current(1.0), Ok(25_000));
        let ch = root.join("pwmchip0/pwm1");
        assert_eq!(first_line(&ch.join("period")), "50000");
        assert_eq!(first_line(&ch.join("duty_cycle")), "25000");
        assert_eq!(first_line(&ch.join("enable")), "1");
        std::fs::write(ch.join("enable"), "0\n").unwrap();
        assert_eq!(pwm.set_current(0.5), Ok(12_500));
        assert_eq!(first_line(&ch.join("duty_cycle")), "12500");
        assert_eq!(
            first_line(&ch.join("enable")),
            "0",
            "after set-up only the duty is written"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn an_unexported_channel_is_exported_and_waited_for() {
        let root = fake("export", false);
        let ch = root.join("pwmchip0/pwm1");
        // Plays the kernel: the channel appears after the export.
        let export = root.join("pwmchip0/export");
        let kernel = {
            let (export, ch) = (export.clone(), ch.clone());
            std::thread::spawn(move || {
                for _ in 0..200 {
                    if first_line(&export) == "1" {
                        make_channel(&ch);
                        return true;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
                false
            })
        };
        let mut pwm = SysfsPwm::new(settings(&root));
        assert_eq!(pwm.set_current(2.0), Ok(50_000));
        assert!(kernel.join().unwrap(), "the channel was exported");
        assert_eq!(first_line(&ch.join("duty_cycle")), "50000");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_channel_that_never_appears_is_an_export_error_and_the_next_call_retries() {
        let root = fake("noexport", false);
        let mut pwm = SysfsPwm::new(settings(&root));
        assert_eq!(
            pwm.set_current(1.0),
            Err(DriverError {
                op: DriverOp::Export,
                errno: libc::ETIMEDOUT
            })
        );
        make_channel(&root.join("pwmchip0/pwm1"));
        assert_eq!(pwm.set_current(1.0), Ok(25_000));
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_failed_write_is_reported_and_the_next_call_sets_up_again() {
        let root = fake("fail", true);
        let ch = root.join("pwmchip0/pwm1");
        let mut pwm = SysfsPwm::new(settings(&root));
        assert_eq!(pwm.set_current(1.0), Ok(25_000));
        // The attribute replaced by a directory: open(O_WRONLY) fails with
        // EISDIR, for root too.
        std::fs::remove_file(ch.join("duty_cycle")).unwrap();
        std::fs::create_dir(ch.join("duty_cycle")).unwrap();
        assert_eq!(
            pwm.set_current(1.0),
            Err(DriverError {
                op: DriverOp::Write,
                errno: libc::EISDIR
            })
        );
        std::fs::remove_dir(ch.join("duty_cycle")).unwrap();
        std::fs::write(ch.join("duty_cycle"), "0\n").unwrap();
        std::fs::write(ch.join("enable"), "0\n").unwrap();
        assert_eq!(pwm.set_current(0.4), Ok(10_000));
        assert_eq!(first_line(&ch.join("duty_cycle")), "10000");
        assert_eq!(
            first_line(&ch.join("enable")),
            "1",
            "set up again after the failure"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn prepare_exports_and_hands_the_attributes_to_the_user() {
        use std::os::unix::fs::MetadataExt;
        let root = fake("prepare", true);
        let pwm = SysfsPwm::new(settings(&root));
        // To the owner it has (a non-root test cannot give files away).
        let meta = std::fs::metadata(root.join("pwmchip0/pwm1/duty_cycle")).unwrap();
        let (uid, gid) = if meta.uid() == 0 {
            (65534, 65534)
        } else {
            (meta.uid(), meta.gid())
        };
        assert_eq!(pwm.prepare(uid, gid), Ok(()));
        for f in ["period", "duty_cycle", "enable"] {
            let m = std::fs::metadata(root.join("pwmchip0/pwm1").join(f)).unwrap();
            assert_eq!((m.uid(), m.gid()), (uid, gid), "{f}");
        }
        assert_eq!(
            first_line(&root.join("pwmchip0/pwm1/duty_cycle")),
            "0",
            "no value written"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn values_are_written_as_one_decimal_line() {
        let root = fake("value", true);
        let f = root.join("v");
        std::fs::write(&f, "").unwrap();
        write_value(&f, u64::MAX).unwrap();
        assert_eq!(
            std::fs::read_to_string(&f).unwrap(),
            "18446744073709551615\n"
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
