//! Daemon-only tables of the RORAG TOML file: `[ipc]`, `[loop]`,
//! `[recorder]`, `[realtime]`, `[live]`, typed so that the one parser of
//! [`crate::config_file`] reads the whole file and refuses unknown keys.
//! The core tables (`[gait]` ...) are [`rorag_core::Config`]. Every key
//! carries its unit. What the written file says of each key is in the
//! writer's key table ([`crate::commented::DAEMON_TABLES`]); the field
//! docs here say what the daemon does with it.
//!
//! [`DaemonTables::validate`] checks every range that is a property of
//! the file. The instance-name rule belongs to the IPC layer (the daemon
//! crate checks `ipc.instance` with it when it loads a file); the two
//! IPC numbers used here ([`DEFAULT_INSTANCE`], [`MAX_SENSOR_BUFFER_SAMPLES`])
//! are pinned to the IPC layer's by a test in the daemon crate.

use serde::{Deserialize, Serialize};

/// Default prefix of every iceoryx2 service name (`rorag/sensor` ...).
pub const DEFAULT_INSTANCE: &str = "rorag";

/// Largest subscriber buffer the IPC layer opens, samples.
pub const MAX_SENSOR_BUFFER_SAMPLES: usize = 1024;

/// Longest time the last current may be repeated after the last valid
/// sample, ms: a knee must not go on with a stale command for long.
///
/// In the daemon a rejected sample is answered with the last output (the
/// core's hold, MODEL.md §5) but does not re-arm the sensor deadline, and after
/// the deadline every answer is the safe state until a sample is accepted.
/// So whatever `[filter] reject_burst_limit` is, the last current is
/// repeated for at most `loop.deadline_ms` (plus the wake-up lateness,
/// `DaemonStatus.deadline_late_max_ns`) after the last accepted sample;
/// bounding `loop.deadline_ms` by this limit bounds the repetition.
///
/// 100 ms: the core's own default
/// `filter.max_gap_s` (0.1 s), the longest silence the core still
/// integrates as one interval of continuous walking: the daemon does not
/// hold a current for longer than the model trusts its own state. It is 5x
/// the 20 ms default deadline and 7 % of the fastest stride we support
/// (1.4 s).
pub const MAX_LAST_CURRENT_REPEAT_MS: f64 = 100.0;

/// Longest `loop.status_interval_ms`, ms. The status period is also the
/// systemd watchdog's ping period, and the unit's `WatchdogSec=2s`
/// restarts a daemon that misses one: a ping at most every half of it
/// leaves one ping of margin. 1 ms is the shortest (a status is ~200 bytes
/// of shared memory and a `STATUS=` line).
pub const MAX_STATUS_INTERVAL_MS: f64 = 1000.0;

/// A daemon table value that breaks a rule; `field` is the dotted key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid `{field}`: {reason}")]
pub struct DaemonConfigError {
    /// The key, as a dotted TOML path (`loop.deadline_ms`).
    pub field: &'static str,
    /// The rule it breaks, with the value.
    pub reason: String,
}

fn refuse(field: &'static str, reason: String) -> Result<(), DaemonConfigError> {
    Err(DaemonConfigError { field, reason })
}

/// `[ipc]`: iceoryx2 service names and sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpcConfig {
    /// Prefix of every service name (`<instance>/sensor` ...). Two knees or
    /// parallel tests use different prefixes.
    pub instance: String,
    /// Sensor samples the daemon's subscriber buffers; when it falls behind
    /// (the thread was preempted) it works the backlog off in order, and
    /// only beyond this many the oldest are overwritten (counted as lost
    /// sequence numbers). 256 = a quarter second at 1 kHz.
    pub sensor_buffer_samples: usize,
    /// The iceoryx2 domain's directory: absolute, owned by the daemon's
    /// user and writable by nobody else (checked at start): iceoryx2's
    /// node, service and socket files live under `<root_dir>/iceoryx2`,
    /// the instance locks in it, and the shared-memory names derive from
    /// it. The sensor and actuator bridges, `rorag sim` and every tool
    /// name the same directory (docs/PROTOCOL.md). Default
    /// [`DEFAULT_ROOT_DIR`], the unit's `RuntimeDirectory=`.
    pub root_dir: String,
}

/// Default `ipc.root_dir`: the systemd unit's `RuntimeDirectory=rorag`.
pub const DEFAULT_ROOT_DIR: &str = "/run/rorag";

/// Longest `ipc.root_dir`, bytes: the IPC layer's limit (iceoryx2's
/// socket paths below it must fit `sockaddr_un`; pinned by a test in the
/// daemon crate).
pub const MAX_ROOT_DIR_BYTES: usize = 29;

impl Default for IpcConfig {
    fn default() -> Self {
        Self {
            instance: DEFAULT_INSTANCE.to_string(),
            sensor_buffer_samples: 256,
            root_dir: DEFAULT_ROOT_DIR.to_string(),
        }
    }
}

/// How the control loop waits for samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaitMode {
    /// Sleep on the `P/wake` event (default; no CPU while idle).
    Event,
    /// Spin on the subscriber (lowest latency; needs a core of its own).
    Busy,
}

/// `[loop]`: the control loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoopConfig {
    /// No valid sample for this long -> safe state (MODEL.md §6), ms. Within
    /// `[0.1, MAX_LAST_CURRENT_REPEAT_MS]` (100 ms): it is the longest the
    /// last current is repeated (rejected samples do not re-arm it).
    pub deadline_ms: f64,
    /// `event` or `busy`.
    pub wait: WaitMode,
    /// Period of the `P/status` publication, the recorder status record and
    /// the systemd watchdog ping, ms.
    pub status_interval_ms: f64,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            deadline_ms: 20.0,
            wait: WaitMode::Event,
            status_interval_ms: 100.0,
        }
    }
}

/// How `[recorder] path` names the files of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecorderNaming {
    /// `path` gives the directory and the stem; every run writes new files
    /// `<stem>-<UTC start>-<boot id>-<run counter>-<segment>.mcap`, so a
    /// restart never meets the files of an earlier run (default).
    #[default]
    Run,
    /// `path` is the first segment's file itself (tools and one-shot runs:
    /// `rorag demo --output`); later segments are `<stem>.1.mcap` ...
    /// Refused, never overwritten, when a file is already there.
    Exact,
}

/// The largest `recorder.chunk_size_bytes`: a chunk is read back whole, and
/// the readers accept at most twice this (`rorag_record::reader`), which
/// keeps a reader of any file within a few tens of MB.
pub const MAX_CHUNK_SIZE_BYTES: u64 = 8 << 20;

/// `[recorder]`: MCAP recording off the real-time thread.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderConfig {
    /// Record at all. `rorag run --record FILE` switches it on too.
    pub enabled: bool,
    /// Directory and stem of the run's files ([`RecorderNaming::Run`]), or
    /// the file itself ([`RecorderNaming::Exact`]).
    pub path: String,
    /// How `path` names the files.
    pub naming: RecorderNaming,
    /// Capacity of the lock-free queue between loop and recorder, records
    /// (one record per step). A full queue drops the record (counted).
    pub queue_capacity_records: usize,
    /// Uncompressed size at which a zstd chunk is closed and written, bytes.
    /// A crash loses at most the open chunk (and what is still queued).
    pub chunk_size_bytes: u64,
    /// Close the open chunk and flush the file at least this often, ms, so a
    /// crash loses at most this much time even at low rates. 0 = only by size.
    pub flush_interval_ms: u64,
    /// Start a new file after this many bytes. 0 = never.
    pub rotate_size_bytes: u64,
    /// Start a new file after this much recorded time, s. 0 = never.
    pub rotate_duration_s: f64,
    /// Record every command, sample and timing as its own JSON message
    /// (lab use, about 650 MB an hour at 1 kHz). Off (the default): the
    /// samples at full rate in batches, the commands of every 40th step
    /// (the timing of every 100th), and a SHA-256 digest of every command, from which replay
    /// proves every command bit for bit (`docs/PROTOCOL.md`, *Recording*;
    /// about 73 MB an hour at 1 kHz with a noisy sensor).
    pub full_rate_commands: bool,
    /// The most bytes the runs of the recording stem may take together,
    /// the open run included; the oldest closed runs are deleted, whole,
    /// beyond it. 0 = no limit (the default: the file does not know the
    /// card; `min_free_bytes` keeps it from filling). Else >= 65536.
    pub max_total_bytes: u64,
    /// The least free space to keep on the recordings' file system, bytes;
    /// the oldest closed runs are deleted below it, and with none left to
    /// delete the recording stops (and resumes when space is back). 0 =
    /// no minimum. Default 1 GiB, ROS 1 `rosbag record --min-space`'s
    /// default: room for the system's own logs and updates.
    pub min_free_bytes: u64,
}

/// Default `recorder.min_free_bytes`: 1 GiB (`rosbag record --min-space`).
pub const DEFAULT_MIN_FREE_BYTES: u64 = 1 << 30;

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            path: "rorag.mcap".to_string(),
            naming: RecorderNaming::Run,
            queue_capacity_records: 16384,
            chunk_size_bytes: 256 * 1024,
            flush_interval_ms: 1000,
            rotate_size_bytes: 0,
            rotate_duration_s: 0.0,
            full_rate_commands: false,
            max_total_bytes: 0,
            min_free_bytes: DEFAULT_MIN_FREE_BYTES,
        }
    }
}

/// `[realtime]`: optional real-time set-up of the control thread. Each step
/// that the system refuses logs a warning and the daemon continues.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealtimeConfig {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` at start-up.
    pub lock_memory: bool,
    /// `SCHED_FIFO` priority of the control thread (1..=99); 0 = leave the
    /// default scheduler.
    pub fifo_priority: i32,
    /// CPUs the control thread may run on; empty = any.
    pub cpu_affinity: Vec<usize>,
}

/// `[live]`: the live view, a Foxglove WebSocket server fed by the
/// recorder thread (docs/PROTOCOL.md "Live view"). Off by default: the
/// stream shows the wearer's gait to whoever connects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiveConfig {
    /// Serve the live view.
    pub enabled: bool,
    /// `IP:port` the server listens on; 8765 is Foxglove's default port.
    pub bind: String,
    /// Allow a bind address other than loopback (the stream reveals the
    /// wearer's gait to anyone on that network).
    pub allow_remote: bool,
}

/// Foxglove's default WebSocket address, on loopback only.
pub const DEFAULT_LIVE_BIND: &str = "127.0.0.1:8765";

impl Default for LiveConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            bind: DEFAULT_LIVE_BIND.to_string(),
            allow_remote: false,
        }
    }
}

impl LiveConfig {
    /// The bind address, checked: an IP address and a port, on loopback
    /// unless `allow_remote`. The error is the reason, for `live.bind`.
    pub fn address(&self) -> Result<std::net::SocketAddr, String> {
        let addr: std::net::SocketAddr = self.bind.parse().map_err(|_| {
            format!(
                "`{}` is not an IP address and port (e.g. {DEFAULT_LIVE_BIND})",
                self.bind
            )
        })?;
        if !addr.ip().is_loopback() && !self.allow_remote {
            return Err(format!(
                "`{}` is not a loopback address: the live stream reveals the wearer's gait to \
                 anyone who can connect (set live.allow_remote = true to serve it anyway)",
                self.bind
            ));
        }
        Ok(addr)
    }
}

/// The five daemon-only tables of the file, `[ipc] [loop] [recorder]
/// [realtime] [live]`, with the file's range rules ([`DaemonTables::validate`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaemonTables {
    /// `[ipc]`.
    pub ipc: IpcConfig,
    /// `[loop]`.
    #[serde(rename = "loop")]
    pub control_loop: LoopConfig,
    /// `[recorder]`.
    pub recorder: RecorderConfig,
    /// `[realtime]`.
    pub realtime: RealtimeConfig,
    /// `[live]`.
    pub live: LiveConfig,
}

impl DaemonTables {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), DaemonConfigError> {
        let i = &self.ipc;
        if i.instance.is_empty() {
            return refuse("ipc.instance", "must not be empty".into());
        }
        if !(1..=MAX_SENSOR_BUFFER_SAMPLES).contains(&i.sensor_buffer_samples) {
            return refuse(
                "ipc.sensor_buffer_samples",
                format!(
                    "{} must be within [1, {MAX_SENSOR_BUFFER_SAMPLES}]",
                    i.sensor_buffer_samples
                ),
            );
        }
        if !i.root_dir.starts_with('/') || i.root_dir.len() > MAX_ROOT_DIR_BYTES {
            return refuse(
                "ipc.root_dir",
                format!(
                    "`{}` must be an absolute path of at most {MAX_ROOT_DIR_BYTES} bytes",
                    i.root_dir
                ),
            );
        }
        let l = &self.control_loop;
        if !(l.deadline_ms.is_finite()
            && l.deadline_ms >= 0.1
            && l.deadline_ms <= MAX_LAST_CURRENT_REPEAT_MS)
        {
            return refuse(
                "loop.deadline_ms",
                format!(
                    "{} must be within [0.1, {MAX_LAST_CURRENT_REPEAT_MS}] (the longest the last \
                     current may be repeated without a valid sample)",
                    l.deadline_ms
                ),
            );
        }
        if !(l.status_interval_ms.is_finite()
            && l.status_interval_ms >= 1.0
            && l.status_interval_ms <= MAX_STATUS_INTERVAL_MS)
        {
            return refuse(
                "loop.status_interval_ms",
                format!(
                    "{} must be within [1, {MAX_STATUS_INTERVAL_MS}] (the systemd watchdog is \
                     pinged once per status and gives up after WatchdogSec=2s)",
                    l.status_interval_ms
                ),
            );
        }
        let r = &self.recorder;
        if !(16..=1 << 24).contains(&r.queue_capacity_records) {
            return refuse(
                "recorder.queue_capacity_records",
                format!("{} must be within [16, 16777216]", r.queue_capacity_records),
            );
        }
        if !(1024..=MAX_CHUNK_SIZE_BYTES).contains(&r.chunk_size_bytes) {
            return refuse(
                "recorder.chunk_size_bytes",
                format!(
                    "{} must be within [1024, {MAX_CHUNK_SIZE_BYTES}]",
                    r.chunk_size_bytes
                ),
            );
        }
        if r.rotate_size_bytes != 0 && r.rotate_size_bytes < 64 * 1024 {
            return refuse(
                "recorder.rotate_size_bytes",
                format!("{} must be 0 (off) or >= 65536", r.rotate_size_bytes),
            );
        }
        if !(r.rotate_duration_s.is_finite() && r.rotate_duration_s >= 0.0) {
            return refuse(
                "recorder.rotate_duration_s",
                format!("{} must be >= 0", r.rotate_duration_s),
            );
        }
        if r.path.is_empty() {
            return refuse("recorder.path", "must not be empty".into());
        }
        if r.max_total_bytes != 0 && r.max_total_bytes < 64 * 1024 {
            return refuse(
                "recorder.max_total_bytes",
                format!("{} must be 0 (no limit) or >= 65536", r.max_total_bytes),
            );
        }
        let rt = &self.realtime;
        if !(0..=99).contains(&rt.fifo_priority) {
            return refuse(
                "realtime.fifo_priority",
                format!("{} must be within [0, 99]", rt.fifo_priority),
            );
        }
        if let Some(&c) = rt.cpu_affinity.iter().find(|&&c| c >= 1024) {
            return refuse("realtime.cpu_affinity", format!("CPU {c} out of range"));
        }
        if let Err(reason) = self.live.address() {
            return refuse("live.bind", reason);
        }
        Ok(())
    }
}

/// Names of the daemon-only tables, in file order.
pub const DAEMON_TABLES: [&str; 5] = ["ipc", "loop", "recorder", "realtime", "live"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(DaemonTables::default().validate(), Ok(()));
        assert_eq!(DaemonTables::default().ipc.instance, DEFAULT_INSTANCE);
    }

    #[test]
    fn bad_values_name_the_key() {
        let mut d = DaemonTables::default();
        d.control_loop.deadline_ms = -1.0;
        assert_eq!(d.validate().unwrap_err().field, "loop.deadline_ms");
        let mut d = DaemonTables::default();
        d.ipc.sensor_buffer_samples = MAX_SENSOR_BUFFER_SAMPLES + 1;
        assert_eq!(d.validate().unwrap_err().field, "ipc.sensor_buffer_samples");
        let mut d = DaemonTables::default();
        d.realtime.fifo_priority = 100;
        let e = d.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid `realtime.fifo_priority`: 100 must be within [0, 99]"
        );
    }

    /// The live view's address: an IP and a port, loopback unless remote
    /// clients are allowed, with the reason.
    #[test]
    fn a_remote_live_bind_needs_allow_remote() {
        let mut d = DaemonTables::default();
        assert_eq!(d.live.address().unwrap().port(), 8765);
        d.live.bind = "0.0.0.0:8765".into();
        let e = d.validate().unwrap_err();
        assert_eq!(e.field, "live.bind");
        assert!(e.to_string().contains("gait"), "{e}");
        d.live.allow_remote = true;
        assert_eq!(d.validate(), Ok(()));
        d.live.bind = "localhost".into();
        assert_eq!(d.validate().unwrap_err().field, "live.bind");
        d.live.bind = "[::1]:9000".into();
        d.live.allow_remote = false;
        assert_eq!(d.validate(), Ok(()));
    }

    /// `deadline_ms` is bounded: at 60000 the last current could repeat
    /// for a minute.
    #[test]
    fn deadline_beyond_the_repeat_limit_is_refused() {
        let mut d = DaemonTables::default();
        d.control_loop.deadline_ms = 60_000.0;
        let e = d.validate().unwrap_err();
        assert_eq!(e.field, "loop.deadline_ms");
        assert!(e.to_string().contains("60000"), "{e}");
        d.control_loop.deadline_ms = MAX_LAST_CURRENT_REPEAT_MS;
        assert_eq!(d.validate(), Ok(()));
        d.control_loop.deadline_ms = MAX_LAST_CURRENT_REPEAT_MS + 0.001;
        assert_eq!(d.validate().unwrap_err().field, "loop.deadline_ms");
    }
}
