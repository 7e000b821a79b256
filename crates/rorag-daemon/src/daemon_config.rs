//! The config file as the daemon reads it: the core tables plus the daemon
//! tables, parsed by the one parser of [`rorag_formats::config_file`]
//! (unknown tables and keys are errors with `file:line`), and the IPC
//! layer's instance-name rule on top (it belongs to [`rorag_protocol`],
//! not to the file format).

use std::ops::{Deref, DerefMut};
use std::path::Path;

use rorag_formats::config_file::{ConfigFile, ConfigFileError};
pub use rorag_formats::daemon::{
    DAEMON_TABLES, DaemonConfigError, IpcConfig, LiveConfig, LoopConfig, RealtimeConfig,
    RecorderConfig, RecorderNaming, WaitMode,
};

/// The daemon tables as `rorag run` takes them
/// ([`rorag_formats::daemon::DaemonTables`]) with the daemon's full check
/// ([`RunTables::check`]): the file's range rules plus the IPC layer's
/// [`rorag_protocol::validate_instance`].
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct RunTables(pub rorag_formats::daemon::DaemonTables);

impl Deref for RunTables {
    type Target = rorag_formats::daemon::DaemonTables;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl DerefMut for RunTables {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.0
    }
}

impl RunTables {
    /// Checks every value: the file's range rules
    /// ([`rorag_formats::daemon::DaemonTables::validate`]), then the
    /// instance name; the error names the key.
    pub fn check(&self) -> Result<(), DaemonConfigError> {
        self.0.validate()?;
        rorag_protocol::validate_instance(&self.ipc.instance).map_err(|e| DaemonConfigError {
            field: "ipc.instance",
            reason: e.to_string(),
        })
    }
}

/// A whole RORAG file as the daemon reads it: the core sections plus the
/// daemon sections. Unknown tables or keys are errors.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// `[gait] [cpg] [sync] [filter] [damper] [knee]`.
    pub core: rorag_core::Config,
    /// `[ipc] [loop] [recorder] [realtime]`.
    pub daemon: RunTables,
    /// `file:line` warnings of the retired keys the file carried
    /// (`rorag_formats::deprecated`), for the daemon to log at start.
    pub retired: Vec<String>,
}

impl RunConfig {
    /// Parses and validates a whole file's text; errors name `path`, and the
    /// line or the field.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigFileError> {
        let file = ConfigFile::parse(text, path)?;
        let daemon = RunTables(file.daemon());
        daemon.check().map_err(|source| ConfigFileError::Daemon {
            path: path.into(),
            location: rorag_formats::config_file::locate_key(text, source.field),
            source,
        })?;
        Ok(Self {
            core: file.core(),
            daemon,
            retired: file.retired_warnings(path),
        })
    }

    /// [`RunConfig::parse`] of text without a file name.
    pub fn from_toml(text: &str) -> Result<Self, ConfigFileError> {
        Self::parse(text, Path::new("<config>"))
    }

    /// Reads, parses and validates a file.
    pub fn load(path: &Path) -> Result<Self, ConfigFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
            path: path.into(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// The whole file.
    pub fn file(&self) -> ConfigFile {
        ConfigFile::from_parts(&self.core, &self.daemon)
    }

    /// The file's text (core sections then daemon sections).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.file()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAIT: &str = "[gait]\nthigh_amplitude_deg = 40.0\nthigh_offset_deg = 10.0\nknee_stance_flexion_deg = 10.5\nknee_stance_extension_deg = 2.5\nknee_swing_flexion_deg = 36.0\ncycle_time_s = 1.1\nstance_time_s = 0.62\n";

    #[test]
    fn the_file_format_and_the_ipc_layer_agree() {
        assert_eq!(
            rorag_formats::daemon::DEFAULT_INSTANCE,
            rorag_protocol::DEFAULT_INSTANCE
        );
        assert_eq!(
            rorag_formats::daemon::MAX_SENSOR_BUFFER_SAMPLES,
            rorag_protocol::services::MAX_BUFFER
        );
        assert_eq!(
            rorag_formats::daemon::DEFAULT_ROOT_DIR,
            rorag_protocol::DEFAULT_ROOT_DIR
        );
        assert_eq!(
            rorag_formats::daemon::MAX_ROOT_DIR_BYTES,
            rorag_protocol::domain::MAX_ROOT_DIR_BYTES
        );
    }

    #[test]
    fn defaults_fill_missing_daemon_sections() {
        let c = RunConfig::from_toml(GAIT).unwrap();
        assert_eq!(c.daemon, RunTables::default());
        assert_eq!(c.daemon.ipc.instance, "rorag");
    }

    #[test]
    fn daemon_sections_parse_and_round_trip() {
        let text = format!(
            "{GAIT}[ipc]\ninstance = \"left\"\n[loop]\ndeadline_ms = 50.0\nwait = \"busy\"\n[recorder]\nenabled = true\npath = \"x.mcap\"\n[realtime]\nfifo_priority = 40\ncpu_affinity = [1]\n"
        );
        let c = RunConfig::from_toml(&text).unwrap();
        assert_eq!(c.daemon.ipc.instance, "left");
        assert_eq!(c.daemon.control_loop.wait, WaitMode::Busy);
        assert_eq!(c.daemon.control_loop.deadline_ms, 50.0);
        assert!(c.daemon.recorder.enabled);
        assert_eq!(c.daemon.realtime.cpu_affinity, vec![1]);
        let again = RunConfig::from_toml(&c.to_toml()).unwrap();
        assert_eq!(again, c);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = RunConfig::from_toml(&format!("{GAIT}[loop]\ndeadline = 5\n")).unwrap_err();
        assert!(e.to_string().starts_with("<config>:10:"), "{e}");
        assert!(e.to_string().contains("deadline"), "{e}");
        let e = RunConfig::from_toml(&format!("{GAIT}[loop]\ndeadline_ms = -1.0\n")).unwrap_err();
        assert!(e.to_string().contains("loop.deadline_ms"), "{e}");
        let e = RunConfig::from_toml(&format!("{GAIT}[ipc]\ninstance = \"a b\"\n")).unwrap_err();
        assert!(
            matches!(&e, ConfigFileError::Daemon { source, .. } if source.field == "ipc.instance"),
            "{e}"
        );
        let e = RunConfig::from_toml(&GAIT.replace("0.62", "2.0")).unwrap_err();
        assert!(e.to_string().contains("stance_time_s"), "{e}");
    }

    /// Currents beyond the physical bound of an MR knee damper's coil
    /// (`rorag_core::mr_damper::MAX_COIL_CURRENT_A`, 5 A) are refused at
    /// load with the file, line and column and the valid range.
    #[test]
    fn currents_beyond_the_coil_bound_are_refused_with_the_place_and_range() {
        let text = format!("{GAIT}[damper]\ni_max_a = 1e9\ni_safe_a = 1e9\n");
        let e = RunConfig::parse(&text, Path::new("rorag.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("rorag.toml:10:"), "{msg}");
        assert!(msg.contains("damper.i_max_a"), "{msg}");
        assert!(msg.contains("[0, 5]"), "{msg}");
        let ok = format!("{GAIT}[damper]\ni_max_a = 5.0\ni_safe_a = 1.0\n");
        assert!(RunConfig::from_toml(&ok).is_ok());
        let e = RunConfig::from_toml(&format!("{GAIT}[damper]\ni_min_a = 6.0\n")).unwrap_err();
        assert!(e.to_string().contains("damper.i_min_a"), "{e}");
        let e = RunConfig::from_toml(&format!("{GAIT}[loop]\nstatus_interval_ms = 1500.0\n"))
            .unwrap_err();
        assert!(e.to_string().contains("WatchdogSec"), "{e}");
    }
}
