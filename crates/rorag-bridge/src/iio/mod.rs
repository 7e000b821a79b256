//! `rorag bridge imu`: the sensor side. A Linux IIO IMU (BMI160/BMI270,
//! ICM-42688, LSM6DSx ...) read through its buffered character device or
//! sysfs, the thigh angle estimated by `rorag-imu`, published on the
//! daemon's sensor service as `SensorSample`s.
//!
//! | module | what |
//! |---|---|
//! | `layout` | `scan_elements/` -> the scan's layout (order, alignment, size) and the decoder of one channel (byte order, sign, shift, realbits) |
//! | `device` | the device's directories, its set-up (timestamp clock, rate, buffer), scales and offsets, the buffer and sysfs sources |
//! | `config` | the bridge's TOML file, by the damper bridge's conventions |
//! | `run` | the loop: read, stamp, estimate, publish, status `P/bridge/imu/status` |

pub mod config;
pub mod device;
pub mod layout;
pub mod run;

pub use config::{ImuBridgeConfig, ImuBridgeFile, SourceKind};
pub use run::{ImuBridgeError, ImuBridgeSummary, run_imu_bridge};
