//! The RORAG configuration file: one TOML file written by `rorag calibrate`
//! (and Python `rorag.save_config`), read by `rorag replay`, `rorag run` and
//! Python `rorag.load_config`, all through [`ConfigFile::parse`].
//!
//! Tables `[gait]`, `[cpg]`, `[sync]`, `[filter]`, `[damper]`, `[knee]` are
//! the core's [`rorag_core::Config`]; `[ipc]`, `[loop]`, `[recorder]`,
//! `[realtime]` are the daemon's ([`crate::daemon`]), typed here and ignored
//! offline. `[gait]` is required; every other table and key has a default.
//!
//! Errors: a file that is not TOML ([`ConfigFileError::Syntax`]) and an
//! unknown table or key, a value of the wrong type or a missing required key
//! ([`ConfigFileError::Refused`]) name `file:line:column`; a value that
//! breaks a rule names the field ([`ConfigFileError::Invalid`] for MODEL.md §1-6,
//! [`ConfigFileError::Daemon`] for the daemon tables).

use std::path::{Path, PathBuf};

use rorag_core::Config;

use crate::daemon::{
    DaemonConfigError, DaemonTables, IpcConfig, LiveConfig, LoopConfig, RealtimeConfig,
    RecorderConfig,
};

/// Why a config file was refused; displayed as one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigFileError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not valid TOML.
    #[error("{}{}: not valid TOML: {message}", path.display(), at(*location))]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based `(line, column)` when the parser gave one.
        location: Option<(usize, usize)>,
        /// What the parser said.
        message: String,
    },
    /// Valid TOML the format refuses: an unknown table or key, a value of the
    /// wrong type, a missing required table or key.
    #[error("{}{}: {message}", path.display(), at(*location))]
    Refused {
        /// The file.
        path: PathBuf,
        /// 1-based `(line, column)` when known.
        location: Option<(usize, usize)>,
        /// What is wrong (names the table or key).
        message: String,
    },
    /// A core value broke a rule (MODEL.md §1-6).
    #[error("{}{}: {source}", path.display(), at(*location))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based `(line, column)` of the key, when the file sets it.
        location: Option<(usize, usize)>,
        /// The rule, naming the field.
        source: rorag_core::ConfigError,
    },
    /// A daemon-table value broke a rule.
    #[error("{}{}: {source}", path.display(), at(*location))]
    Daemon {
        /// The file.
        path: PathBuf,
        /// 1-based `(line, column)` of the key, when the file sets it.
        location: Option<(usize, usize)>,
        /// The rule, naming the field.
        source: DaemonConfigError,
    },
    /// An IMU config value broke a rule (docs/IMU.md).
    #[error("{}: {source}", path.display())]
    Imu {
        /// The file.
        path: PathBuf,
        /// The rule, naming the field.
        source: rorag_imu::ImuConfigError,
    },
}

/// The one-line message, for callers that report errors as text
/// (`Result<_, String>` with `?`).
impl From<ConfigFileError> for String {
    fn from(e: ConfigFileError) -> String {
        e.to_string()
    }
}

/// `:line:column`, or nothing.
fn at(location: Option<(usize, usize)>) -> String {
    location.map_or(String::new(), |(l, c)| format!(":{l}:{c}"))
}

impl ConfigFileError {
    /// A value error ([`Self::Invalid`], [`Self::Daemon`]) with the line
    /// and column of its key in `text`, the file's text, when the file
    /// sets the key (a default that breaks a rule has no place).
    pub fn located_in(self, text: &str) -> Self {
        match self {
            Self::Invalid { path, source, .. } => Self::Invalid {
                location: locate_key(text, source.field),
                path,
                source,
            },
            Self::Daemon { path, source, .. } => Self::Daemon {
                location: locate_key(text, source.field),
                path,
                source,
            },
            other => other,
        }
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::Syntax { path, .. }
            | Self::Refused { path, .. }
            | Self::Invalid { path, .. }
            | Self::Daemon { path, .. }
            | Self::Imu { path, .. } => path,
        }
    }
}

/// A whole config file: every table, typed.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    /// MODEL.md §1.
    pub gait: rorag_core::GaitParams,
    /// MODEL.md §2.
    #[serde(default)]
    pub cpg: rorag_core::CpgConfig,
    /// MODEL.md §4.
    #[serde(default)]
    pub sync: rorag_core::SyncConfig,
    /// MODEL.md §5.
    #[serde(default)]
    pub filter: rorag_core::FilterConfig,
    /// MODEL.md §6.
    #[serde(default)]
    pub damper: rorag_core::DamperConfig,
    /// Knee shape (MODEL.md §3 or the calibrated template).
    #[serde(default)]
    pub knee: rorag_core::KneeShapeConfig,
    /// Standing / walking detection (beyond the paper).
    #[serde(default)]
    pub gait_state: rorag_core::gait_state::GaitStateConfig,
    /// Daemon: IPC service names.
    #[serde(default)]
    pub ipc: IpcConfig,
    /// Daemon: control loop.
    #[serde(default, rename = "loop")]
    pub control_loop: LoopConfig,
    /// Daemon: MCAP recorder.
    #[serde(default)]
    pub recorder: RecorderConfig,
    /// Daemon: real-time set-up.
    #[serde(default)]
    pub realtime: RealtimeConfig,
    /// Daemon: the live view.
    #[serde(default)]
    pub live: LiveConfig,
    /// Retired keys the file still carried (dropped; the caller reports
    /// them, [`crate::deprecated`]).
    #[serde(skip)]
    pub retired: Vec<crate::deprecated::Retired>,
}

impl ConfigFile {
    /// The core part.
    pub fn core(&self) -> Config {
        Config {
            gait: self.gait,
            cpg: self.cpg,
            sync: self.sync,
            filter: self.filter,
            damper: self.damper.clone(),
            knee: self.knee.clone(),
            gait_state: self.gait_state,
        }
    }

    /// The daemon part.
    pub fn daemon(&self) -> DaemonTables {
        DaemonTables {
            ipc: self.ipc.clone(),
            control_loop: self.control_loop.clone(),
            recorder: self.recorder.clone(),
            realtime: self.realtime.clone(),
            live: self.live.clone(),
        }
    }

    /// One line per retired key the file carried, `path:line: ...`, for the
    /// caller to show as a warning ([`crate::deprecated`]).
    pub fn retired_warnings(&self, path: &Path) -> Vec<String> {
        self.retired
            .iter()
            .map(|r| {
                format!(
                    "{}:{}: `{}` is no longer used ({}); delete the line",
                    path.display(),
                    r.line,
                    r.key,
                    r.why
                )
            })
            .collect()
    }

    /// A file of the two parts.
    pub fn from_parts(cfg: &Config, daemon: &DaemonTables) -> Self {
        Self {
            gait: cfg.gait,
            cpg: cfg.cpg,
            sync: cfg.sync,
            filter: cfg.filter,
            damper: cfg.damper.clone(),
            knee: cfg.knee.clone(),
            gait_state: cfg.gait_state,
            ipc: daemon.ipc.clone(),
            control_loop: daemon.control_loop.clone(),
            recorder: daemon.recorder.clone(),
            realtime: daemon.realtime.clone(),
            live: daemon.live.clone(),
            retired: Vec::new(),
        }
    }

    /// A file around a core config, daemon tables at their defaults.
    pub fn from_core(cfg: &Config) -> Self {
        Self::from_parts(cfg, &DaemonTables::default())
    }

    /// Replaces the core part.
    pub fn set_core(&mut self, cfg: &Config) {
        *self = Self::from_parts(cfg, &self.daemon());
    }

    /// Checks every value (core MODEL.md §1-6 rules, then the daemon tables');
    /// `path` names the file in errors.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigFileError> {
        self.core()
            .validate()
            .map_err(|source| ConfigFileError::Invalid {
                path: path.into(),
                location: None,
                source,
            })?;
        self.daemon()
            .validate()
            .map_err(|source| ConfigFileError::Daemon {
                path: path.into(),
                location: None,
                source,
            })
    }

    /// Parses and validates TOML text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigFileError> {
        // Syntax first, so "not TOML" and "TOML the format refuses" are told
        // apart.
        if let Err(e) = text.parse::<toml::Table>() {
            return Err(ConfigFileError::Syntax {
                path: path.into(),
                location: e.span().map(|s| line_column(text, s.start)),
                message: e.message().trim().to_owned(),
            });
        }
        // Retired keys are dropped with their line blanked (spans kept).
        let (stripped, retired) = crate::deprecated::strip_retired(text);
        let mut file: ConfigFile = toml::from_str(&stripped).map_err(|e| {
            let location = e.span().map(|s| line_column(text, s.start));
            let mut message = e.message().trim().to_owned();
            // serde's type errors do not name the key; the line does.
            if let Some(key) = location.and_then(|(line, _)| key_at(text, line))
                && !message.contains(&format!("`{}`", key.rsplit('.').next().unwrap_or(&key)))
            {
                message = format!("`{key}`: {message}");
            }
            ConfigFileError::Refused {
                path: path.into(),
                location,
                message,
            }
        })?;
        file.retired = retired;
        file.validate(path).map_err(|e| e.located_in(text))?;
        Ok(file)
    }

    /// Reads, parses and validates a file.
    pub fn load(path: &Path) -> Result<Self, ConfigFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
            path: path.into(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// The whole file as commented TOML (see
    /// [`crate::commented::file_to_commented_toml`]); `header` becomes the
    /// opening comment.
    pub fn to_commented_toml(&self, header: &str) -> String {
        crate::commented::file_to_commented_toml(
            &self.core(),
            &self.daemon(),
            crate::commented::DaemonTablesWritten::Changed,
            header,
        )
    }
}

/// 1-based line and column of the line of `text` that sets the dotted key
/// `field` (`damper.i_max_a`), if one does.
pub fn locate_key(text: &str, field: &str) -> Option<(usize, usize)> {
    let count = text.lines().count();
    (1..=count).find_map(|line| {
        (key_at(text, line).as_deref() == Some(field)).then(|| {
            let l = text.lines().nth(line - 1).unwrap_or("");
            (line, l.len() - l.trim_start().len() + 1)
        })
    })
}

/// The dotted key (`gait.cycle_time_s`) that line `line` (1-based) of
/// `text` sets, if it is a plain `key = value` line under a `[table]`.
pub(crate) fn key_at(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let this = lines.get(line.checked_sub(1)?)?.trim();
    let (key, _) = this.split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = lines[..line - 1].iter().rev().find_map(|l| {
        let l = l.trim();
        l.strip_prefix('[')
            .and_then(|t| t.split(']').next())
            .map(str::trim)
    })?;
    Some(format!("{table}.{key}"))
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAIT: &str = "[gait]\nthigh_amplitude_deg = 40.0\nthigh_offset_deg = 10.0\nknee_stance_flexion_deg = 10.5\nknee_stance_extension_deg = 2.5\nknee_swing_flexion_deg = 36.0\ncycle_time_s = 1.1\nstance_time_s = 0.62\n";

    fn parse(text: &str) -> Result<ConfigFile, ConfigFileError> {
        ConfigFile::parse(text, Path::new("c.toml"))
    }

    #[test]
    fn a_retired_key_loads_with_a_warning_naming_its_line() {
        let text = format!("{GAIT}\n[sync]\nlock_bandwidth_hz = 0.2\nkt_rad_per_s2 = 3.0\n");
        let f = parse(&text).expect("an older file still loads");
        assert_eq!(f.sync.kt_rad_per_s2, 3.0, "its other keys are read");
        let w = f.retired_warnings(Path::new("c.toml"));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("c.toml:11: `sync.lock_bandwidth_hz` is no longer used"),
            "{w:?}"
        );
        // An error after the blanked line still names the right line.
        let e = parse(&format!("{text}max_gap_s = 1.0\n")).unwrap_err();
        assert!(e.to_string().contains(":13:"), "{e}");
    }

    #[test]
    fn unknown_table_is_an_error_with_file_and_line() {
        let e = parse(&format!("{GAIT}\n[dampr]\nkp_nm_per_deg = 1.0\n")).unwrap_err();
        let ConfigFileError::Refused { location, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!(location.map(|l| l.0), Some(10), "{e}");
        let text = e.to_string();
        assert!(text.starts_with("c.toml:10:"), "{text}");
        assert!(text.contains("dampr"), "{text}");
    }

    #[test]
    fn unknown_key_is_an_error_with_file_and_line_in_every_table() {
        for (table, key) in [
            ("gait", "knee_height_deg"),
            ("sync", "kp_per_degree"),
            ("damper", "i_safe"),
            ("loop", "deadline"),
            ("ipc", "busy_poll"),
            ("recorder", "rotate_mb"),
            ("realtime", "priority"),
        ] {
            let text = if table == "gait" {
                GAIT.replace("[gait]\n", &format!("[gait]\n{key} = 1\n"))
            } else {
                format!("{GAIT}[{table}]\n{key} = 1\n")
            };
            let line = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
            let e = parse(&text).unwrap_err();
            let shown = e.to_string();
            assert!(matches!(e, ConfigFileError::Refused { .. }), "{shown}");
            assert!(shown.contains(key), "{shown}");
            assert!(
                shown.starts_with(&format!("c.toml:{line}:")),
                "[{table}] {key} at line {line}: {shown}"
            );
        }
    }

    #[test]
    fn syntax_and_type_errors_have_locations() {
        let e = parse("[gait\n").unwrap_err();
        assert!(
            matches!(
                e,
                ConfigFileError::Syntax {
                    location: Some((1, _)),
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("not valid TOML"), "{e}");
        let e = parse(&GAIT.replace("1.1", "\"slow\"")).unwrap_err();
        assert!(e.to_string().starts_with("c.toml:7:"), "{e}");
        assert!(e.to_string().contains("`gait.cycle_time_s`"), "{e}");
        let e = parse("[sync]\nmode = \"paper\"\n").unwrap_err();
        assert!(e.to_string().contains("gait"), "{e}");
    }

    #[test]
    fn daemon_tables_parse_typed_and_bad_values_name_the_field() {
        let text = format!(
            "{GAIT}[ipc]\ninstance = \"left\"\n[loop]\ndeadline_ms = 50.0\nwait = \"busy\"\n[recorder]\nenabled = true\npath = \"x.mcap\"\n[realtime]\nfifo_priority = 40\ncpu_affinity = [1]\n"
        );
        let f = parse(&text).unwrap();
        assert_eq!(f.ipc.instance, "left");
        assert_eq!(f.control_loop.wait, crate::daemon::WaitMode::Busy);
        assert!(f.recorder.enabled);
        assert_eq!(f.realtime.cpu_affinity, vec![1]);
        assert_eq!(parse(GAIT).unwrap().daemon(), DaemonTables::default());
        let e = parse(&format!("{GAIT}[loop]\ndeadline_ms = -1.0\n")).unwrap_err();
        assert!(
            matches!(&e, ConfigFileError::Daemon { source, .. } if source.field == "loop.deadline_ms"),
            "{e}"
        );
        let e = parse(&GAIT.replace("0.62", "2.0")).unwrap_err();
        assert!(
            matches!(&e, ConfigFileError::Invalid { source, .. } if source.field == "gait.stance_time_s"),
            "{e}"
        );
    }

    #[test]
    fn commented_file_with_daemon_tables_round_trips() {
        let mut f = parse(GAIT).unwrap();
        f.control_loop.deadline_ms = 35.0;
        f.realtime.cpu_affinity = vec![2, 3];
        let text = f.to_commented_toml("test");
        assert!(
            text.contains("[loop]") && text.contains("[realtime]"),
            "{text}"
        );
        assert!(
            !text.contains("[recorder]"),
            "defaults are not written: {text}"
        );
        assert_eq!(parse(&text).unwrap(), f);
        let plain = ConfigFile::from_core(&f.core()).to_commented_toml("test");
        assert_eq!(
            plain,
            crate::commented::to_commented_toml(&f.core(), "test")
        );
    }

    /// What `rorag calibrate` writes parses back to exactly the same config,
    /// and states every key (nothing is left to defaults).
    #[test]
    fn commented_toml_round_trips_and_is_complete() {
        use crate::commented::to_commented_toml;
        let mut cfg = Config::default();
        cfg.gait.cycle_time_s = 1.0 / 3.0;
        cfg.gait.stance_time_s = 0.2;
        cfg.knee.shape = rorag_core::KneeShapeKind::Template;
        cfg.knee
            .template_cos_deg
            .extend_from_slice(&[20.0, 0.1 + 0.2, -3.5])
            .unwrap();
        cfg.knee
            .template_sin_deg
            .extend_from_slice(&[0.0, 1e-17, 2.25])
            .unwrap();
        let text = to_commented_toml(&cfg, "header");
        let file = parse(&text).unwrap();
        assert_eq!(file.core(), cfg);
        assert!(
            !text.contains("\nknee_swing_extension_deg"),
            "derived Ak4 is a comment"
        );
        let mut stated = cfg.clone();
        stated.gait.knee_swing_extension_deg = Some(stated.gait.knee_swing_extension());
        let text = to_commented_toml(&stated, "header");
        let file = parse(&text).unwrap();
        assert_eq!(file.core(), stated, "a stated Ak4 is kept");
        let value: toml::Table = toml::from_str(&text).unwrap();
        let written: toml::Table = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
        for (table, keys) in &written {
            for key in keys.as_table().unwrap().keys() {
                if key == "knee_swing_extension_deg" {
                    continue;
                }
                assert!(
                    value[table].as_table().unwrap().contains_key(key),
                    "[{table}] {key} missing"
                );
            }
        }
    }

    #[test]
    fn line_column_counts_characters() {
        assert_eq!(line_column("ab\ncé\nx", 6), (2, 3));
        assert_eq!(line_column("", 0), (1, 1));
    }
}
