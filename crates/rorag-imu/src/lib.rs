#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

pub mod calibrate;
pub mod config;
pub mod estimator;
#[cfg(feature = "synth")]
pub mod synth;

pub use calibrate::{CalibrationError, CalibrationReport, CalibrationSettings, calibrate};
pub use config::{EstimatorConfig, ImuConfig, ImuConfigError, MountingConfig, SensorConfig};
pub use estimator::{Estimator, ImuCounters, ImuFlags, ImuOutput, ImuSample};
