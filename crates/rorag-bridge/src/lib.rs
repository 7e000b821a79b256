#![doc = include_str!("../README.md")]

pub mod calibration;
pub mod config;
pub mod driver;
pub mod iio;
pub mod pwm;
pub mod run;
pub mod supervisor;

pub use config::{BridgeConfig, BridgeFile, ConfigError, DaemonSide};
pub use driver::{Driver, DriverError, DriverOp};
pub use pwm::{PwmSettings, SysfsPwm};
pub use run::{BridgeError, BridgeSummary, run_damper_bridge};
pub use supervisor::{Mode, Refusal, Supervisor, SupervisorState};
