//! The damper bridge's configuration file (TOML), by the conventions of
//! the daemon's (`rorag-formats`): every table typed, unknown tables and
//! keys refused, units in every key name, validated once when loaded, and
//! every error one line naming `file:line:column` (the key's line for a
//! value that breaks a rule).
//!
//! ```toml
//! [bridge]
//! daemon_config = "/etc/rorag/rorag.toml"   # i_safe_a, i_max_a, instance, deadline from there
//! command_timeout_ms = 30.0
//! [pwm]
//! chip = 0
//! channel = 0
//! period_ns = 50000
//! calibration = [{ current_a = 0.0, duty_ns = 0 }, { current_a = 2.0, duty_ns = 50000 }]
//! ```
//!
//! Some keys default to the daemon's configuration when `daemon_config`
//! names it ([`DaemonSide`]; the caller reads that file, so that this
//! crate depends on the protocol alone): `instance` (its `ipc.instance`),
//! `i_safe_a` (its `damper.i_safe_a`; without a daemon file it is
//! required), `i_max_a` (its `damper.i_max_a`; without: the calibration's
//! last current) and `command_timeout_ms` (its `loop.deadline_ms` plus
//! [`TIMEOUT_MARGIN_MS`]). A key stated in both files must agree.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::calibration::{CalibrationPoint, CalibrationTable};
use crate::pwm::PwmSettings;

/// The daemon's default sensor deadline, `loop.deadline_ms`, ms (used for
/// the default timeout when no daemon file is named).
pub const DAEMON_DEFAULT_DEADLINE_MS: f64 = 20.0;

/// The slowest real-time sensor rate the daemon supports is 200 Hz
/// (`docs/PROTOCOL.md`, the bounds on "last current repeated"): a sample,
/// and so a command, at least every 5 ms while the sensor runs.
pub const SLOWEST_SENSOR_PERIOD_MS: f64 = 5.0;

/// The default timeout's margin over the daemon's deadline, ms: two periods
/// of the slowest sensor.
///
/// A healthy daemon sends a command at least every sensor period while
/// samples come, and when they stop it sends its own safe-state command
/// `loop.deadline_ms` after the last valid sample, then every deadline. The
/// longest gap between two commands of a healthy daemon is therefore the
/// deadline plus the daemon's wake-up lateness (`deadline_ms` + 3 ms under
/// `SCHED_FIFO`, measured, `docs/PROTOCOL.md`); two sensor periods (10 ms)
/// cover that lateness with room, so the bridge's own timeout fires only
/// when the daemon itself is silent.
pub const TIMEOUT_MARGIN_MS: f64 = 2.0 * SLOWEST_SENSOR_PERIOD_MS;

/// The daemon's largest `loop.deadline_ms`, ms
/// (`rorag_formats::daemon::MAX_LAST_CURRENT_REPEAT_MS`).
pub const DAEMON_MAX_DEADLINE_MS: f64 = 100.0;

/// Largest `command_timeout_ms`: the daemon's largest deadline plus the
/// margin. It is the longest the knee keeps the last current of a daemon
/// that died; the daemon bounds its own repetition to 100 ms the same way.
pub const MAX_COMMAND_TIMEOUT_MS: f64 = DAEMON_MAX_DEADLINE_MS + TIMEOUT_MARGIN_MS;

/// Largest PWM period, ns (1 s; coil drivers run at kHz).
pub const MAX_PERIOD_NS: u64 = 1_000_000_000;

/// What the daemon's configuration file says that the bridge takes as
/// defaults (read by the caller from `bridge.daemon_config`).
#[derive(Debug, Clone, PartialEq)]
pub struct DaemonSide {
    /// The file (for messages).
    pub path: PathBuf,
    /// `ipc.instance`.
    pub instance: String,
    /// `ipc.root_dir`: the iceoryx2 domain the daemon's services live in.
    pub root_dir: String,
    /// `damper.i_safe_a`, A.
    pub i_safe_a: f64,
    /// `damper.i_max_a`, A.
    pub i_max_a: f64,
    /// `loop.deadline_ms`, ms.
    pub deadline_ms: f64,
}

/// `[bridge]`: what the bridge listens to and its rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeTable {
    /// The daemon's configuration file (relative: to this file's
    /// directory); the defaults of the keys below come from it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub daemon_config: Option<PathBuf>,
    /// The daemon's instance prefix `P` (`P/command` ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instance: Option<String>,
    /// The iceoryx2 domain the daemon's services live in (its `[ipc]
    /// root_dir`, default `/run/rorag`; `rorag_protocol::domain`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub root_dir: Option<String>,
    /// The safe current, A: set by the bridge itself whenever it cannot
    /// follow the daemon. Within `(0, i_max_a]`: 0 A releases the knee.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub i_safe_a: Option<f64>,
    /// The largest current a command may carry, A (larger ones are refused).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub i_max_a: Option<f64>,
    /// No valid command for this long -> `i_safe_a`, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_timeout_ms: Option<f64>,
    /// `P/bridge/damper/status` period, ms.
    pub status_interval_ms: f64,
}

impl Default for BridgeTable {
    fn default() -> Self {
        Self {
            daemon_config: None,
            instance: None,
            root_dir: None,
            i_safe_a: None,
            i_max_a: None,
            command_timeout_ms: None,
            status_interval_ms: 100.0,
        }
    }
}

/// `[pwm]`: the Linux PWM channel and its calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PwmTable {
    /// The PWM class directory.
    pub sysfs_root: PathBuf,
    /// `pwmchipN`.
    pub chip: u32,
    /// `pwmM`.
    pub channel: u32,
    /// PWM period, ns.
    pub period_ns: u64,
    /// Measured `(current_a, duty_ns)` points (crate `calibration`).
    pub calibration: Vec<CalibrationPoint>,
}

impl Default for PwmTable {
    fn default() -> Self {
        Self {
            sysfs_root: PathBuf::from("/sys/class/pwm"),
            chip: 0,
            channel: 0,
            period_ns: 50_000,
            calibration: Vec::new(),
        }
    }
}

/// `[realtime]`: the bridge thread's real-time set-up, as the daemon's
/// table of the same name (applied by the caller; each refused step warns).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealtimeTable {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
    pub lock_memory: bool,
    /// `SCHED_FIFO` priority (1..=99); 0 = the default scheduler.
    pub fifo_priority: i32,
    /// CPUs the bridge may run on; empty = any.
    pub cpu_affinity: Vec<usize>,
}

/// The whole file, as written (optional keys unresolved).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeFile {
    /// `[bridge]`.
    #[serde(default)]
    pub bridge: BridgeTable,
    /// `[pwm]` (required: its calibration has no default).
    pub pwm: PwmTable,
    /// `[realtime]`.
    #[serde(default)]
    pub realtime: RealtimeTable,
}

/// The validated configuration the bridge runs with.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// The instance prefix.
    pub instance: String,
    /// The iceoryx2 domain's directory (`rorag_protocol::Domain::new`).
    pub root_dir: PathBuf,
    /// The safe current, A.
    pub i_safe_a: f64,
    /// The largest current, A.
    pub i_max_a: f64,
    /// The command timeout, ms.
    pub command_timeout_ms: f64,
    /// The status period, ms.
    pub status_interval_ms: f64,
    /// The PWM channel.
    pub pwm: PwmSettings,
    /// `[realtime]`, for the caller.
    pub realtime: RealtimeTable,
}

/// Why the file was refused; one line naming the file (and the line and
/// column when known).
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not TOML, an unknown table or key, a wrong type, a missing table.
    #[error("{}{}: {message}", path.display(), at(*location))]
    Refused {
        /// The file.
        path: PathBuf,
        /// 1-based `(line, column)` when known.
        location: Option<(usize, usize)>,
        /// What is wrong.
        message: String,
    },
    /// A value that breaks a rule.
    #[error("{}{}: invalid `{field}`: {reason}", path.display(), at(*location))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key's line and column, when it is in the file.
        location: Option<(usize, usize)>,
        /// The dotted key (`bridge.i_safe_a`).
        field: &'static str,
        /// The rule, with the value.
        reason: String,
    },
}

pub(crate) fn at(location: Option<(usize, usize)>) -> String {
    location.map_or(String::new(), |(l, c)| format!(":{l}:{c}"))
}

impl BridgeFile {
    /// Parses TOML text (types and keys only; [`Self::resolve`] checks the
    /// values); `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        parse_toml(text, path)
    }

    /// The daemon file named by `bridge.daemon_config`, relative to the
    /// directory of `path` (this file) when relative.
    pub fn daemon_config_path(&self, path: &Path) -> Option<PathBuf> {
        Some(beside(path, self.bridge.daemon_config.as_ref()?))
    }

    /// The configuration to run with: defaults filled in (from `daemon`
    /// when given) and every rule checked. `text` is the file's text (for
    /// the key's line in errors), `path` its name.
    pub fn resolve(
        &self,
        daemon: Option<&DaemonSide>,
        text: &str,
        path: &Path,
    ) -> Result<BridgeConfig, ConfigError> {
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
        // A key in both files must agree: the daemon's safe command and the
        // bridge's own safe state are the same current.
        let agree = |field: &'static str, own: Option<f64>, theirs: Option<(f64, &str)>| match (
            own, theirs,
        ) {
            (Some(v), Some((d, key))) if v != d => Err(invalid(
                field,
                format!(
                    "{v} differs from {key} = {d} in {}; state it in one file only",
                    daemon.map_or(String::new(), |d| d.path.display().to_string())
                ),
            )),
            (Some(v), _) => Ok(Some(v)),
            (None, d) => Ok(d.map(|(d, _)| d)),
        };
        let (instance, root_dir) = resolve_domain(
            b.instance.as_deref(),
            b.root_dir.as_deref(),
            daemon,
            &invalid,
        )?;
        let p = &self.pwm;
        if !(1..=MAX_PERIOD_NS).contains(&p.period_ns) {
            return Err(invalid(
                "pwm.period_ns",
                format!("{} must be within [1, {MAX_PERIOD_NS}]", p.period_ns),
            ));
        }
        let table_max = p.calibration.last().map_or(f64::NAN, |q| q.current_a);
        let i_max_a = agree(
            "bridge.i_max_a",
            b.i_max_a,
            daemon.map(|d| (d.i_max_a, "damper.i_max_a")),
        )?
        .unwrap_or(table_max);
        if !(i_max_a.is_finite() && i_max_a > 0.0) {
            return Err(invalid(
                "bridge.i_max_a",
                format!("{i_max_a} must be finite and above 0"),
            ));
        }
        let calibration = CalibrationTable::new(p.calibration.clone(), p.period_ns, i_max_a)
            .map_err(|e| invalid("pwm.calibration", e.to_string()))?;
        let i_safe_a = agree(
            "bridge.i_safe_a",
            b.i_safe_a,
            daemon.map(|d| (d.i_safe_a, "damper.i_safe_a")),
        )?
        .ok_or_else(|| {
            invalid(
                "bridge.i_safe_a",
                "is required (the current that holds the knee), or name the daemon's file in \
                 bridge.daemon_config to take its damper.i_safe_a"
                    .into(),
            )
        })?;
        if !(i_safe_a > 0.0 && i_safe_a <= i_max_a) {
            return Err(invalid(
                "bridge.i_safe_a",
                format!("{i_safe_a} must be within (0, {i_max_a}] (0 A releases the knee)"),
            ));
        }
        let deadline_ms = daemon.map_or(DAEMON_DEFAULT_DEADLINE_MS, |d| d.deadline_ms);
        let command_timeout_ms = b
            .command_timeout_ms
            .unwrap_or(deadline_ms + TIMEOUT_MARGIN_MS);
        if !(command_timeout_ms.is_finite()
            && command_timeout_ms > deadline_ms
            && command_timeout_ms <= MAX_COMMAND_TIMEOUT_MS)
        {
            return Err(invalid(
                "bridge.command_timeout_ms",
                format!(
                    "{command_timeout_ms} must be above the daemon's loop.deadline_ms \
                     ({deadline_ms}: the daemon's own safe command must have time to come) and at \
                     most {MAX_COMMAND_TIMEOUT_MS} (the longest a dead daemon's last current may \
                     stay)"
                ),
            ));
        }
        check_status_interval(b.status_interval_ms, &invalid)?;
        check_realtime(&self.realtime, &invalid)?;
        Ok(BridgeConfig {
            instance,
            root_dir,
            i_safe_a,
            i_max_a,
            command_timeout_ms,
            status_interval_ms: b.status_interval_ms,
            pwm: PwmSettings {
                sysfs_root: p.sysfs_root.clone(),
                chip: p.chip,
                channel: p.channel,
                period_ns: p.period_ns,
                calibration,
            },
            realtime: self.realtime.clone(),
        })
    }

    /// The file as commented TOML: every key with its unit and meaning, an
    /// optional key left out as a comment saying what applies instead.
    /// Parses back to `self`.
    pub fn to_commented_toml(&self, header: &str) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        for line in header.lines() {
            let _ = writeln!(s, "{}", format!("# {line}").trim_end());
        }
        let b = &self.bridge;
        s.push_str(
            "\n# The bridge: the daemon's commands (P/command) to the coil driver. Whenever it\n\
             # cannot follow them (its start, no valid command for command_timeout_ms, a\n\
             # failed write, its stop) it sets i_safe_a itself; never 0 A, which releases\n\
             # the knee. docs/PROTOCOL.md, \"The damper bridge\".\n[bridge]\n",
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
            "the daemon's config file; the defaults below come from it",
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
            "i_safe_a",
            b.i_safe_a.map(|v| format!("{v:?}")),
            "safe current, A: holds the knee; within (0, i_max_a]",
            "the daemon's damper.i_safe_a; required without daemon_config",
        );
        opt(
            &mut s,
            "i_max_a",
            b.i_max_a.map(|v| format!("{v:?}")),
            "largest current a command may carry, A; larger ones are refused",
            "the daemon's damper.i_max_a, else the calibration's last current",
        );
        opt(
            &mut s,
            "command_timeout_ms",
            b.command_timeout_ms.map(|v| format!("{v:?}")),
            "no valid command for this long -> i_safe_a, ms; above the daemon's deadline, <= 110",
            "the daemon's loop.deadline_ms + 10, two periods of a 200 Hz sensor; 30 with its default",
        );
        let _ = writeln!(
            s,
            "status_interval_ms = {:?}  # P/bridge/damper/status period, ms",
            b.status_interval_ms
        );
        let p = &self.pwm;
        s.push_str(
            "\n# Linux PWM through sysfs: <sysfs_root>/pwmchip<chip>/pwm<channel>/{period,duty_cycle,enable}.\n\
             # The channel is exported if needed and never disabled by the bridge.\n[pwm]\n",
        );
        let _ = writeln!(
            s,
            "sysfs_root = {}  # the PWM class directory",
            toml_string(&p.sysfs_root.to_string_lossy())
        );
        let _ = writeln!(s, "chip = {}  # N of pwmchipN", p.chip);
        let _ = writeln!(s, "channel = {}  # M of pwmM", p.channel);
        let _ = writeln!(s, "period_ns = {}  # PWM period, ns", p.period_ns);
        s.push_str(
            "# Measured on the assembled knee: the coil current (A, settled) at each duty (ns).\n\
             # Linear between points; currents strictly increasing from 0 A to at least\n\
             # i_max_a; duties within [0, period_ns], all rising (or all falling).\n\
             calibration = [\n",
        );
        for q in &p.calibration {
            let _ = writeln!(
                s,
                "    {{ current_a = {:?}, duty_ns = {} }},",
                q.current_a, q.duty_ns
            );
        }
        s.push_str("]\n");
        realtime_toml(&mut s, &self.realtime);
        s
    }
}

/// Reads the file at `path`: its text and its typed tables.
pub fn load(path: &Path) -> Result<(String, BridgeFile), ConfigError> {
    let text = read(path)?;
    let file = BridgeFile::parse(&text, path)?;
    Ok((text, file))
}

/// The text of a bridge's file.
pub(crate) fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.into(),
        source,
    })
}

/// Parses a bridge's file of type `T` (types and keys only): every error
/// one line with `file:line:column`.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Refused {
        path: path.into(),
        location: e.span().map(|s| line_column(text, s.start)),
        message: e.message().trim().to_owned(),
    })
}

/// `p` relative to the directory of the file `path` when relative.
pub(crate) fn beside(path: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        path.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// A value that breaks a rule, as `(dotted key, reason) -> error`.
pub(crate) type Invalid<'a> = dyn Fn(&'static str, String) -> ConfigError + 'a;

/// The instance and the iceoryx2 domain of a bridge: its own keys, else
/// the daemon file's, else the defaults; checked (`bridge.instance`,
/// `bridge.root_dir`).
pub(crate) fn resolve_domain(
    instance: Option<&str>,
    root_dir: Option<&str>,
    daemon: Option<&DaemonSide>,
    invalid: &Invalid<'_>,
) -> Result<(String, PathBuf), ConfigError> {
    let instance = instance
        .map(str::to_string)
        .or_else(|| daemon.map(|d| d.instance.clone()))
        .unwrap_or_else(|| rorag_protocol::DEFAULT_INSTANCE.to_string());
    if let Err(e) = rorag_protocol::validate_instance(&instance) {
        return Err(invalid("bridge.instance", e.to_string()));
    }
    let root_dir = root_dir
        .map(str::to_string)
        .or_else(|| daemon.map(|d| d.root_dir.clone()))
        .unwrap_or_else(|| rorag_protocol::DEFAULT_ROOT_DIR.to_string());
    if !Path::new(&root_dir).is_absolute() {
        return Err(invalid(
            "bridge.root_dir",
            format!("{root_dir:?} must be an absolute path"),
        ));
    }
    Ok((instance, PathBuf::from(root_dir)))
}

/// `bridge.status_interval_ms` within [1, 60000].
pub(crate) fn check_status_interval(ms: f64, invalid: &Invalid<'_>) -> Result<(), ConfigError> {
    if !(ms.is_finite() && (1.0..=60_000.0).contains(&ms)) {
        return Err(invalid(
            "bridge.status_interval_ms",
            format!("{ms} must be within [1, 60000]"),
        ));
    }
    Ok(())
}

/// `[realtime]`: a priority within [0, 99], CPUs below 1024.
pub(crate) fn check_realtime(rt: &RealtimeTable, invalid: &Invalid<'_>) -> Result<(), ConfigError> {
    if !(0..=99).contains(&rt.fifo_priority) {
        return Err(invalid(
            "realtime.fifo_priority",
            format!("{} must be within [0, 99]", rt.fifo_priority),
        ));
    }
    if let Some(&c) = rt.cpu_affinity.iter().find(|&&c| c >= 1024) {
        return Err(invalid(
            "realtime.cpu_affinity",
            format!("CPU {c} out of range"),
        ));
    }
    Ok(())
}

/// The commented `[realtime]` table of a bridge's file.
pub(crate) fn realtime_toml(s: &mut String, r: &RealtimeTable) {
    use std::fmt::Write as _;
    s.push_str(
        "\n# Real-time set-up of the bridge (as the daemon's [realtime]); each refused\n\
         # step logs a warning and the bridge goes on.\n[realtime]\n",
    );
    let _ = writeln!(s, "lock_memory = {}  # mlockall", r.lock_memory);
    let _ = writeln!(
        s,
        "fifo_priority = {}  # SCHED_FIFO priority 1..99; 0 = default scheduler",
        r.fifo_priority
    );
    let _ = writeln!(
        s,
        "cpu_affinity = {:?}  # CPUs the bridge may run on; [] = any",
        r.cpu_affinity
    );
}

/// A TOML basic string.
pub(crate) fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Line and column (1-based) of `key = ` under `[table]` in `text`.
pub(crate) fn locate(text: &str, table: &str, key: &str) -> Option<(usize, usize)> {
    let mut in_table = false;
    for (n, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix('[') {
            in_table = rest.split(']').next().map(str::trim) == Some(table);
            continue;
        }
        if in_table
            && let Some((k, _)) = t.split_once('=')
            && k.trim() == key
        {
            return Some((n + 1, line.len() - t.len() + 1));
        }
    }
    None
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

    const PWM: &str = "[pwm]\nchip = 1\nchannel = 0\nperiod_ns = 50000\ncalibration = [\n  { current_a = 0.0, duty_ns = 0 },\n  { current_a = 2.0, duty_ns = 50000 },\n]\n";

    fn resolve(text: &str, daemon: Option<&DaemonSide>) -> Result<BridgeConfig, ConfigError> {
        let path = Path::new("b.toml");
        BridgeFile::parse(text, path)?.resolve(daemon, text, path)
    }

    fn daemon() -> DaemonSide {
        DaemonSide {
            path: "rorag.toml".into(),
            instance: "knee_left".into(),
            root_dir: "/run/rorag".into(),
            i_safe_a: 1.2,
            i_max_a: 2.0,
            deadline_ms: 25.0,
        }
    }

    #[test]
    fn defaults_come_from_the_daemon_file_or_are_derived() {
        let c = resolve(PWM, Some(&daemon())).unwrap();
        assert_eq!(c.instance, "knee_left");
        assert_eq!((c.i_safe_a, c.i_max_a), (1.2, 2.0));
        assert_eq!(c.command_timeout_ms, 35.0, "deadline + two 200 Hz periods");
        assert_eq!(c.pwm.calibration.output(1.0), 25_000);
        let text = format!("[bridge]\ni_safe_a = 0.8\n{PWM}");
        let c = resolve(&text, None).unwrap();
        assert_eq!(c.instance, "rorag");
        assert_eq!(c.i_max_a, 2.0, "the table's last current");
        assert_eq!(c.command_timeout_ms, 30.0);
        assert_eq!(c.pwm.sysfs_root, Path::new("/sys/class/pwm"));
    }

    #[test]
    fn without_a_daemon_file_the_safe_current_is_required() {
        let e = resolve(PWM, None).unwrap_err();
        assert!(
            matches!(
                &e,
                ConfigError::Invalid {
                    field: "bridge.i_safe_a",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("required"), "{e}");
    }

    #[test]
    fn a_key_in_both_files_must_agree() {
        let text = format!("[bridge]\ni_safe_a = 1.0\n{PWM}");
        let e = resolve(&text, Some(&daemon())).unwrap_err();
        let shown = e.to_string();
        assert!(
            shown.starts_with("b.toml:2:1: invalid `bridge.i_safe_a`"),
            "{shown}"
        );
        assert!(shown.contains("damper.i_safe_a = 1.2"), "{shown}");
        let text = format!("[bridge]\ni_safe_a = 1.2\n{PWM}");
        assert!(resolve(&text, Some(&daemon())).is_ok());
    }

    #[test]
    fn values_that_break_a_rule_name_the_key_and_its_line() {
        for (extra, field, line) in [
            ("i_safe_a = 0.0\n", "bridge.i_safe_a", 2),
            ("i_safe_a = 2.5\n", "bridge.i_safe_a", 2),
            (
                "i_safe_a = 1.0\ncommand_timeout_ms = 20.0\n",
                "bridge.command_timeout_ms",
                3,
            ),
            (
                "i_safe_a = 1.0\ncommand_timeout_ms = 111.0\n",
                "bridge.command_timeout_ms",
                3,
            ),
            ("i_safe_a = 1.0\ni_max_a = 2.5\n", "pwm.calibration", 8),
            ("i_safe_a = 1.0\ninstance = \"a b\"\n", "bridge.instance", 3),
            (
                "i_safe_a = 1.0\nstatus_interval_ms = 0.0\n",
                "bridge.status_interval_ms",
                3,
            ),
        ] {
            let text = format!("[bridge]\n{extra}{PWM}");
            let e = resolve(&text, None).unwrap_err();
            let shown = e.to_string();
            assert!(
                matches!(&e, ConfigError::Invalid { field: f, .. } if *f == field),
                "{extra}: {shown}"
            );
            assert!(
                shown.starts_with(&format!("b.toml:{line}:")),
                "{extra}: {shown}"
            );
        }
        let text = format!(
            "[bridge]\ni_safe_a = 1.0\n{}",
            PWM.replace("50000\n", "40000\n")
        );
        let e = resolve(&text, None).unwrap_err();
        assert!(
            e.to_string().contains("invalid `pwm.calibration`: point 1"),
            "{e}"
        );
    }

    #[test]
    fn unknown_keys_tables_and_types_are_refused_with_line_and_column() {
        let e = resolve(&format!("[bridge]\ni_safe = 1.0\n{PWM}"), None).unwrap_err();
        assert!(e.to_string().starts_with("b.toml:2:1:"), "{e}");
        assert!(e.to_string().contains("i_safe"), "{e}");
        let e = resolve(&format!("{PWM}[pwn]\nchip = 1\n"), None).unwrap_err();
        assert!(e.to_string().starts_with("b.toml:9:"), "{e}");
        let e = resolve(&PWM.replace("chip = 1", "chip = \"one\""), None).unwrap_err();
        assert!(e.to_string().starts_with("b.toml:2:"), "{e}");
        let e = resolve("[bridge]\ni_safe_a = 1.0\n", None).unwrap_err();
        assert!(e.to_string().contains("pwm"), "{e}");
        let e = resolve("[bridge\n", None).unwrap_err();
        assert!(e.to_string().starts_with("b.toml:1:"), "{e}");
    }

    #[test]
    fn the_commented_file_parses_back_to_itself() {
        let mut f = BridgeFile::parse(PWM, Path::new("b.toml")).unwrap();
        let text = f.to_commented_toml("header");
        assert_eq!(BridgeFile::parse(&text, Path::new("b.toml")).unwrap(), f);
        f.bridge.daemon_config = Some("/etc/rorag/rorag.toml".into());
        f.bridge.i_safe_a = Some(1.25);
        f.bridge.command_timeout_ms = Some(1.0 / 3.0 + 30.0);
        f.realtime.cpu_affinity = vec![1];
        let text = f.to_commented_toml("header");
        assert_eq!(
            BridgeFile::parse(&text, Path::new("b.toml")).unwrap(),
            f,
            "{text}"
        );
    }

    #[test]
    fn a_relative_daemon_file_is_beside_this_one() {
        let mut f = BridgeFile::parse(PWM, Path::new("b.toml")).unwrap();
        assert_eq!(f.daemon_config_path(Path::new("/etc/rorag/b.toml")), None);
        f.bridge.daemon_config = Some("rorag.toml".into());
        assert_eq!(
            f.daemon_config_path(Path::new("/etc/rorag/b.toml")),
            Some(PathBuf::from("/etc/rorag/rorag.toml"))
        );
    }
}
