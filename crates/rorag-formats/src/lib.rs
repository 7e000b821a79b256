//! RORAG's file formats, one implementation shared by the `rorag` command
//! and the Python package:
//!
//! - [`walk`]: walk CSV (`t_s,thigh_deg[,knee_deg]`), read and written;
//! - [`events`]: gait-event CSV (`t_s,event`);
//! - [`table`]: the CSV rules both follow;
//! - [`config_file`]: the config TOML, every table typed ([`daemon`] for the
//!   daemon's), unknown tables and keys refused with `file:line`;
//! - [`commented`]: the commented writer `rorag calibrate` and
//!   `rorag.save_config` use (on the core's and [`daemon`]'s types; the
//!   file type [`config_file::ConfigFile`] calls it, not the other way);
//! - [`deprecated`]: retired keys, read, dropped and reported;
//! - [`imu`]: the raw IMU log CSV, the IMU config TOML (its commented
//!   writer and reader) and the thigh CSV `rorag imu` writes;
//! - [`data`]: where the real walks are, and the data-or-skip rule;
//! - [`replay`]: the columns of `rorag replay` output and their writer.
//!
//! No I/O beyond reading and writing these files; no IPC, no clock.

pub mod commented;
pub mod config_file;
pub mod daemon;
pub mod data;
pub mod deprecated;
pub mod events;
pub mod imu;
pub mod replay;
pub mod table;
pub mod walk;

pub use config_file::{ConfigFile, ConfigFileError};
pub use table::CsvError;
pub use walk::{Walk, WalkError};
