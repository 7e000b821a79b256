//! The coil driver behind the bridge: anything that turns a current into
//! an output. [`crate::pwm::SysfsPwm`] (Linux PWM through sysfs) is the one
//! implementation; an SPI DAC (`spidev`) or a CAN motor driver would be
//! another, each with its own calibration from current to its output unit.

/// What a driver was doing when it failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverOp {
    /// Making the output exist (PWM: writing the channel to `export`).
    Export,
    /// Setting up the output (PWM: `period`).
    Configure,
    /// Switching the output on (PWM: `enable`).
    Enable,
    /// Setting the output value (PWM: `duty_cycle`).
    Write,
}

impl DriverOp {
    /// A word for the log and the error message.
    pub fn name(self) -> &'static str {
        match self {
            Self::Export => "export",
            Self::Configure => "configure",
            Self::Enable => "enable",
            Self::Write => "write",
        }
    }
}

/// A driver failure: the step and the OS error number. No allocation, so
/// the per-command path stays allocation-free even when it fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{} failed: {}", op.name(), std::io::Error::from_raw_os_error(*errno))]
pub struct DriverError {
    /// The step.
    pub op: DriverOp,
    /// `errno` (`EIO`, `ENOENT` ...; `ETIMEDOUT` for an export whose
    /// channel never appeared).
    pub errno: i32,
}

impl DriverError {
    /// `op` failed with the OS error of `e` (`EIO` when it has none).
    pub fn io(op: DriverOp, e: &std::io::Error) -> Self {
        Self {
            op,
            errno: e.raw_os_error().unwrap_or(libc::EIO),
        }
    }
}

/// A coil driver. `set_current` is called once per command (and for every
/// safe-state assertion); it must not allocate and must return in bounded
/// time. After an error the next call starts again from scratch (the
/// output may have been removed or reset under the driver), so a call is
/// also the retry.
pub trait Driver {
    /// What the driver drives, for the log (`pwm /sys/class/pwm/pwmchip0/pwm0`).
    fn describe(&self) -> String;

    /// Sets the coil current `current_a` (A, within `[0, i_max_a]`);
    /// returns the output value written (PWM: duty cycle, ns).
    fn set_current(&mut self, current_a: f64) -> Result<u64, DriverError>;
}
