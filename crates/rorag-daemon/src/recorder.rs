//! The recorder: everything the control loop does goes, as fixed-size
//! [`Record`]s, through a bounded lock-free SPSC queue (`rtrb`) to an
//! auxiliary thread that writes MCAP (JSON messages, one JSON Schema per
//! channel, zstd chunks), sends systemd `STATUS=` lines and logs state
//! changes. The loop's side, [`RecorderHandle::push`], never blocks and
//! never allocates; a full queue drops the record and counts it.
//!
//! Channels (all `json`, log time = the sample's timestamp, or the daemon's
//! `CLOCK_MONOTONIC` for records that answer no sample):
//!
//! | topic | one message per | fields |
//! |---|---|---|
//! | `/rorag/sensor` | received sample | `step, sequence, t_ns, thigh_deg, knee_deg, flags` |
//! | `/rorag/command` | published command (samples and timeouts) | all of [`Command`] + `timeout`, `mode_name` |
//! | `/rorag/timing` | processed sample | `step, sequence, recv_ns, sent_ns, loop_ns, e2e_ns` |
//! | `/rorag/status` | status period | all of [`DaemonStatus`] |
//! | `/rorag/params` | parameter request | the request, the ack's result, message, revision, step |
//!
//! Non-finite angles are written as JSON `null` and read back as NaN (the
//! core treats every non-finite value alike, so replay stays bit-identical).
//!
//! Crash bound: a zstd chunk is written when it reaches
//! `recorder.chunk_size_bytes` (uncompressed) or `recorder.flush_interval_ms`
//! has passed; a crash loses at most the open chunk plus what is still in
//! the queue. SIGTERM drains the queue and finishes the file (summary and
//! index), so a clean stop loses nothing.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

use serde::{Deserialize, Deserializer, Serialize};

use crate::daemon_config::RecorderConfig;
use crate::notify::Notifier;
use crate::protocol::{
    ACK_APPLIED, Command, DaemonStatus, LAYOUT_VERSION, ParamsAck, ParamsRequest,
    STATUS_TIMEOUT_COMMAND, SensorSample,
};

/// One thing the control loop did.
#[derive(Debug, Clone, Copy)]
pub enum Record {
    /// A sample was processed and its command published.
    Step {
        /// The sample as received.
        sample: SensorSample,
        /// The command sent.
        command: Command,
        /// `CLOCK_MONOTONIC` when the sample was taken from the subscriber, ns.
        recv_ns: u64,
        /// `CLOCK_MONOTONIC` after the command was sent, ns.
        sent_ns: u64,
    },
    /// The sensor deadline passed; a safe-state command was published.
    Timeout {
        /// The command sent.
        command: Command,
        /// `CLOCK_MONOTONIC` then, ns.
        at_ns: u64,
    },
    /// A parameter request was handled.
    Params {
        /// The request.
        request: ParamsRequest,
        /// The answer sent.
        ack: ParamsAck,
        /// `CLOCK_MONOTONIC` then, ns.
        at_ns: u64,
    },
    /// Periodic status.
    Status(DaemonStatus),
}

/// Topic names.
pub mod topic {
    /// Sensor samples.
    pub const SENSOR: &str = "/rorag/sensor";
    /// Commands.
    pub const COMMAND: &str = "/rorag/command";
    /// Loop timing.
    pub const TIMING: &str = "/rorag/timing";
    /// Daemon status.
    pub const STATUS: &str = "/rorag/status";
    /// Parameter changes.
    pub const PARAMS: &str = "/rorag/params";
}

/// The loop's end of the queue.
pub struct RecorderHandle {
    producer: rtrb::Producer<Record>,
    drops: u64,
}

impl RecorderHandle {
    /// Queues `record`; `false` (and counted) when the queue is full.
    /// Never blocks, never allocates.
    #[inline]
    pub fn push(&mut self, record: Record) -> bool {
        match self.producer.push(record) {
            Ok(()) => true,
            Err(_) => {
                self.drops += 1;
                false
            }
        }
    }

    /// Records dropped so far.
    pub fn drops(&self) -> u64 {
        self.drops
    }
}

/// What goes into every file's metadata.
#[derive(Debug, Clone, Default)]
pub struct RecordingInfo {
    /// The core configuration in force at start, as TOML (what replay uses).
    pub core_toml: String,
    /// The whole configuration file text as loaded (may be empty).
    pub file_toml: String,
    /// Instance prefix.
    pub instance: String,
}

/// What the recorder thread did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecorderSummary {
    /// Records taken from the queue.
    pub records: u64,
    /// MCAP messages written.
    pub messages: u64,
    /// Files written (first one first).
    pub files: Vec<PathBuf>,
    /// Write errors (recording stops at the first one; the loop goes on).
    pub error: Option<String>,
}

/// The auxiliary thread.
pub struct RecorderThread {
    stop: Arc<AtomicBool>,
    join: JoinHandle<RecorderSummary>,
}

impl RecorderThread {
    /// Asks the thread to drain the queue, finish the file and stop; waits.
    pub fn finish(self) -> RecorderSummary {
        self.stop.store(true, Ordering::Release);
        self.join.join().unwrap_or_else(|_| RecorderSummary {
            error: Some("recorder thread panicked".into()),
            ..Default::default()
        })
    }
}

/// Where to write, or nothing (status lines and logs only).
#[derive(Debug, Clone)]
pub struct RecorderSetup {
    /// Recorder settings; `enabled` decides whether a file is written.
    pub config: RecorderConfig,
    /// Metadata.
    pub info: RecordingInfo,
}

/// Opens the first file (so a bad path fails at start-up) and starts the
/// thread. Returns the loop's handle and the thread.
pub fn spawn(
    setup: RecorderSetup,
    notifier: Notifier,
) -> Result<(RecorderHandle, RecorderThread), String> {
    let (producer, consumer) = rtrb::RingBuffer::new(setup.config.queue_capacity_records);
    let writer = if setup.config.enabled {
        Some(Segments::open(&setup.config, &setup.info)?)
    } else {
        None
    };
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let join = std::thread::Builder::new()
        .name("rorag-recorder".into())
        .spawn(move || {
            recorder_main(
                consumer,
                writer,
                notifier,
                stop2,
                setup.config.flush_interval_ms,
            )
        })
        .map_err(|e| format!("cannot start recorder thread: {e}"))?;
    Ok((
        RecorderHandle { producer, drops: 0 },
        RecorderThread { stop, join },
    ))
}

fn recorder_main(
    mut consumer: rtrb::Consumer<Record>,
    mut writer: Option<Segments>,
    notifier: Notifier,
    stop: Arc<AtomicBool>,
    flush_interval_ms: u64,
) -> RecorderSummary {
    let mut summary = RecorderSummary::default();
    let mut last_flush = std::time::Instant::now();
    // `stale` starts true: the timeouts before the first sample are no news.
    let mut stale = true;
    let mut seen_sample = false;
    loop {
        let stopping = stop.load(Ordering::Acquire);
        let mut n = 0;
        while let Ok(record) = consumer.pop() {
            n += 1;
            summary.records += 1;
            observe(&record, &mut stale, &mut seen_sample, &notifier);
            if let Some(w) = writer.as_mut() {
                match w.write(&record) {
                    Ok(k) => summary.messages += k,
                    Err(e) => {
                        tracing::error!(error = %e, "recording failed; the control loop continues unrecorded");
                        summary.error = Some(e);
                        summary.files = w.files.clone();
                        writer = None;
                    }
                }
            }
            if n >= 4096 {
                break;
            }
        }
        if let Some(w) = writer.as_mut()
            && flush_interval_ms > 0
            && last_flush.elapsed().as_millis() as u64 >= flush_interval_ms
        {
            last_flush = std::time::Instant::now();
            if let Err(e) = w.flush() {
                tracing::error!(error = %e, "recording flush failed");
                summary.error = Some(e);
                summary.files = w.files.clone();
                writer = None;
            }
        }
        if stopping && consumer.is_empty() {
            break;
        }
        if n == 0 {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }
    if let Some(w) = writer {
        summary.files = w.files.clone();
        if let Err(e) = w.finish() {
            summary.error = Some(e);
        }
    }
    summary
}

/// Logs stale/recovered transitions and sends `STATUS=` lines (off the loop).
fn observe(record: &Record, stale: &mut bool, seen_sample: &mut bool, notifier: &Notifier) {
    match record {
        Record::Timeout { command, .. } => {
            if !*stale && *seen_sample {
                *stale = true;
                tracing::warn!(last_sequence = command.sequence, "sensor stale: safe state");
            }
        }
        Record::Step {
            sample, command, ..
        } => {
            let accepted = command.status & rorag_core::Status::REJECTED == 0;
            if !*seen_sample {
                *seen_sample = true;
                tracing::info!(sequence = sample.sequence, "first sensor sample");
            } else if *stale && accepted {
                tracing::info!(
                    sequence = sample.sequence,
                    "sensor back: leaving safe state"
                );
            }
            if accepted {
                *stale = false;
            }
        }
        Record::Params { request, ack, .. } => {
            if ack.result == ACK_APPLIED {
                tracing::info!(
                    request_id = request.request_id,
                    revision = ack.params_revision,
                    step = ack.step,
                    "parameters applied"
                );
            } else {
                tracing::warn!(
                    request_id = request.request_id,
                    result = ack.result,
                    reason = ack.message_str(),
                    "parameters refused"
                );
            }
        }
        Record::Status(s) => {
            if notifier.is_active() {
                notifier.status(&format!(
                    "{} samples, {} rejected, {} deadline misses, {} recorder drops, loop p99 {} us{}",
                    s.samples,
                    s.rejected,
                    s.deadline_misses,
                    s.recorder_drops,
                    s.loop_p99_ns / 1000,
                    if s.sensor_stale != 0 { ", SENSOR STALE (safe state)" } else { "" }
                ));
            }
        }
    }
}

// ---------------------------------------------------------------- JSON forms

fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `/rorag/sensor` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorMsg {
    /// Daemon step.
    pub step: u64,
    /// Sensor sequence number.
    pub sequence: u64,
    /// Sample time, ns.
    pub t_ns: u64,
    /// Thigh angle, degrees (null if non-finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_deg: f64,
    /// Knee angle, degrees (null if non-finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub knee_deg: f64,
    /// Sensor flags.
    pub flags: u32,
}

/// `/rorag/command` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandMsg {
    /// Daemon step.
    pub step: u64,
    /// Sequence number of the sample answered.
    pub sequence: u64,
    /// Timestamp of the sample answered, ns.
    pub t_ns: u64,
    /// Knee reference, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub knee_ref_deg: f64,
    /// Thigh reference, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_ref_deg: f64,
    /// Damper current, A.
    #[serde(deserialize_with = "nan_if_null")]
    pub damper_current_a: f64,
    /// `W1`, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega_rad_s: f64,
    /// Filtered thigh, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_filtered_deg: f64,
    /// Mode code.
    pub mode: u8,
    /// Mode name.
    pub mode_name: String,
    /// Flag A.
    pub phase_a: u8,
    /// Flag B.
    pub phase_b: u8,
    /// Status bits.
    pub status: u32,
    /// True for a deadline (safe-state) command.
    pub timeout: bool,
    /// Parameter revision.
    pub params_revision: u64,
}

impl CommandMsg {
    fn of(c: &Command) -> Self {
        Self {
            step: c.step,
            sequence: c.sequence,
            t_ns: c.t_ns,
            knee_ref_deg: c.knee_ref_deg,
            thigh_ref_deg: c.thigh_ref_deg,
            damper_current_a: c.damper_current_a,
            omega_rad_s: c.omega_rad_s,
            thigh_filtered_deg: c.thigh_filtered_deg,
            mode: c.mode,
            mode_name: rorag_core::SyncMode::from_code(c.mode)
                .map_or("?", |m| m.name())
                .to_string(),
            phase_a: c.phase_a,
            phase_b: c.phase_b,
            status: c.status,
            timeout: c.status & STATUS_TIMEOUT_COMMAND != 0,
            params_revision: c.params_revision,
        }
    }
}

/// `/rorag/timing` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimingMsg {
    /// Daemon step.
    pub step: u64,
    /// Sequence number.
    pub sequence: u64,
    /// Sample taken from the subscriber, ns (monotonic).
    pub recv_ns: u64,
    /// Command sent, ns (monotonic).
    pub sent_ns: u64,
    /// `sent_ns - recv_ns`.
    pub loop_ns: u64,
    /// `sent_ns - t_ns` (sensor stamp to command; includes the IPC hop).
    pub e2e_ns: u64,
}

/// `/rorag/params` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamsMsg {
    /// Daemon step the change took effect at.
    pub step: u64,
    /// Request id.
    pub request_id: u64,
    /// `PARAMS_SET_*` bits.
    pub fields: u32,
    /// `At`.
    pub thigh_amplitude_deg: f64,
    /// `ht`.
    pub thigh_offset_deg: f64,
    /// `Ak1`.
    pub knee_stance_flexion_deg: f64,
    /// `Ak2`.
    pub knee_stance_extension_deg: f64,
    /// `Ak3`.
    pub knee_swing_flexion_deg: f64,
    /// `T`.
    pub cycle_time_s: f64,
    /// `T2`.
    pub stance_time_s: f64,
    /// Knee offset.
    pub knee_offset_deg: f64,
    /// Mode code.
    pub mode: u8,
    /// `ACK_*` result.
    pub result: u32,
    /// Refusal reason.
    pub message: String,
    /// Revision after the request.
    pub params_revision: u64,
}

impl ParamsMsg {
    fn of(r: &ParamsRequest, a: &ParamsAck) -> Self {
        Self {
            step: a.step,
            request_id: r.request_id,
            fields: r.fields,
            thigh_amplitude_deg: r.thigh_amplitude_deg,
            thigh_offset_deg: r.thigh_offset_deg,
            knee_stance_flexion_deg: r.knee_stance_flexion_deg,
            knee_stance_extension_deg: r.knee_stance_extension_deg,
            knee_swing_flexion_deg: r.knee_swing_flexion_deg,
            cycle_time_s: r.cycle_time_s,
            stance_time_s: r.stance_time_s,
            knee_offset_deg: r.knee_offset_deg,
            mode: r.mode,
            result: a.result,
            message: a.message_str().to_string(),
            params_revision: a.params_revision,
        }
    }

    /// The request this message records.
    pub fn request(&self) -> ParamsRequest {
        ParamsRequest {
            layout_version: LAYOUT_VERSION,
            fields: self.fields,
            request_id: self.request_id,
            thigh_amplitude_deg: self.thigh_amplitude_deg,
            thigh_offset_deg: self.thigh_offset_deg,
            knee_stance_flexion_deg: self.knee_stance_flexion_deg,
            knee_stance_extension_deg: self.knee_stance_extension_deg,
            knee_swing_flexion_deg: self.knee_swing_flexion_deg,
            cycle_time_s: self.cycle_time_s,
            stance_time_s: self.stance_time_s,
            knee_offset_deg: self.knee_offset_deg,
            mode: self.mode,
            reserved: [0; 7],
        }
    }
}

/// `/rorag/status` message: [`DaemonStatus`] as is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StatusMsg {
    /// Daemon monotonic time, ns.
    pub t_ns: u64,
    /// 1 while stale.
    pub sensor_stale: u32,
    /// Samples received.
    pub samples: u64,
    /// Rejected.
    pub rejected: u64,
    /// Foreign layout.
    pub malformed: u64,
    /// Lost sequence numbers.
    pub sequence_lost: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Commands sent.
    pub commands: u64,
    /// Commands not sent.
    pub command_failures: u64,
    /// Recorder drops.
    pub recorder_drops: u64,
    /// Parameter requests applied.
    pub params_applied: u64,
    /// Parameter requests refused.
    pub params_refused: u64,
    /// Revision.
    pub params_revision: u64,
    /// Loop p50, ns.
    pub loop_p50_ns: u64,
    /// Loop p99, ns.
    pub loop_p99_ns: u64,
    /// Loop max, ns.
    pub loop_max_ns: u64,
    /// End-to-end p50, ns.
    pub e2e_p50_ns: u64,
    /// End-to-end p99, ns.
    pub e2e_p99_ns: u64,
    /// End-to-end max, ns.
    pub e2e_max_ns: u64,
    /// Last sequence.
    pub last_sequence: u64,
}

impl StatusMsg {
    fn of(s: &DaemonStatus) -> Self {
        Self {
            t_ns: s.t_ns,
            sensor_stale: s.sensor_stale,
            samples: s.samples,
            rejected: s.rejected,
            malformed: s.malformed,
            sequence_lost: s.sequence_lost,
            deadline_misses: s.deadline_misses,
            commands: s.commands,
            command_failures: s.command_failures,
            recorder_drops: s.recorder_drops,
            params_applied: s.params_applied,
            params_refused: s.params_refused,
            params_revision: s.params_revision,
            loop_p50_ns: s.loop_p50_ns,
            loop_p99_ns: s.loop_p99_ns,
            loop_max_ns: s.loop_max_ns,
            e2e_p50_ns: s.e2e_p50_ns,
            e2e_p99_ns: s.e2e_p99_ns,
            e2e_max_ns: s.e2e_max_ns,
            last_sequence: s.last_sequence,
        }
    }
}

fn schema(title: &str, fields: &[(&str, &str)]) -> Vec<u8> {
    let mut props = serde_json::Map::new();
    for (name, ty) in fields {
        let t = match *ty {
            "number?" => serde_json::json!({ "type": ["number", "null"] }),
            other => serde_json::json!({ "type": other }),
        };
        props.insert((*name).to_string(), t);
    }
    let names: Vec<&str> = fields.iter().map(|(n, _)| *n).collect();
    serde_json::to_vec(&serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": props,
        "required": names,
    }))
    .unwrap_or_default()
}

const SENSOR_FIELDS: &[(&str, &str)] = &[
    ("step", "integer"),
    ("sequence", "integer"),
    ("t_ns", "integer"),
    ("thigh_deg", "number?"),
    ("knee_deg", "number?"),
    ("flags", "integer"),
];
const COMMAND_FIELDS: &[(&str, &str)] = &[
    ("step", "integer"),
    ("sequence", "integer"),
    ("t_ns", "integer"),
    ("knee_ref_deg", "number?"),
    ("thigh_ref_deg", "number?"),
    ("damper_current_a", "number?"),
    ("omega_rad_s", "number?"),
    ("thigh_filtered_deg", "number?"),
    ("mode", "integer"),
    ("mode_name", "string"),
    ("phase_a", "integer"),
    ("phase_b", "integer"),
    ("status", "integer"),
    ("timeout", "boolean"),
    ("params_revision", "integer"),
];
const TIMING_FIELDS: &[(&str, &str)] = &[
    ("step", "integer"),
    ("sequence", "integer"),
    ("recv_ns", "integer"),
    ("sent_ns", "integer"),
    ("loop_ns", "integer"),
    ("e2e_ns", "integer"),
];
const STATUS_FIELDS: &[(&str, &str)] = &[
    ("t_ns", "integer"),
    ("sensor_stale", "integer"),
    ("samples", "integer"),
    ("rejected", "integer"),
    ("malformed", "integer"),
    ("sequence_lost", "integer"),
    ("deadline_misses", "integer"),
    ("commands", "integer"),
    ("command_failures", "integer"),
    ("recorder_drops", "integer"),
    ("params_applied", "integer"),
    ("params_refused", "integer"),
    ("params_revision", "integer"),
    ("loop_p50_ns", "integer"),
    ("loop_p99_ns", "integer"),
    ("loop_max_ns", "integer"),
    ("e2e_p50_ns", "integer"),
    ("e2e_p99_ns", "integer"),
    ("e2e_max_ns", "integer"),
    ("last_sequence", "integer"),
];
const PARAMS_FIELDS: &[(&str, &str)] = &[
    ("step", "integer"),
    ("request_id", "integer"),
    ("fields", "integer"),
    ("thigh_amplitude_deg", "number?"),
    ("thigh_offset_deg", "number?"),
    ("knee_stance_flexion_deg", "number?"),
    ("knee_stance_extension_deg", "number?"),
    ("knee_swing_flexion_deg", "number?"),
    ("cycle_time_s", "number?"),
    ("stance_time_s", "number?"),
    ("knee_offset_deg", "number?"),
    ("mode", "integer"),
    ("result", "integer"),
    ("message", "string"),
    ("params_revision", "integer"),
];

// ------------------------------------------------------------------ writing

/// `Write + Seek` that remembers the file size reached.
struct Counting {
    inner: BufWriter<File>,
    pos: u64,
    size: Arc<AtomicU64>,
}

impl Write for Counting {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.size.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for Counting {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(pos)?;
        Ok(self.pos)
    }
}

struct Channels {
    sensor: u16,
    command: u16,
    timing: u16,
    status: u16,
    params: u16,
}

struct Segment {
    writer: mcap::Writer<Counting>,
    channels: Channels,
    sequence: u32,
    first_log_ns: Option<u64>,
    size: Arc<AtomicU64>,
}

/// The current file and the rotation rule.
struct Segments {
    config: RecorderConfig,
    info: RecordingInfo,
    current: Option<Segment>,
    files: Vec<PathBuf>,
    buf: Vec<u8>,
}

/// Path of rotation segment `index` (0 = `base` itself, then
/// `stem.1.mcap`, `stem.2.mcap`, ...).
pub fn segment_path(base: &Path, index: usize) -> PathBuf {
    if index == 0 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "rorag".into());
    let ext = base
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mcap".into());
    base.with_file_name(format!("{stem}.{index}.{ext}"))
}

impl Segments {
    fn open(config: &RecorderConfig, info: &RecordingInfo) -> Result<Self, String> {
        let mut s = Self {
            config: config.clone(),
            info: info.clone(),
            current: None,
            files: Vec::new(),
            buf: Vec::with_capacity(1024),
        };
        s.start_segment()?;
        Ok(s)
    }

    fn start_segment(&mut self) -> Result<(), String> {
        let index = self.files.len();
        let path = segment_path(Path::new(&self.config.path), index);
        if let Some(dir) = path.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        let file =
            File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let size = Arc::new(AtomicU64::new(0));
        let counting = Counting {
            inner: BufWriter::with_capacity(256 * 1024, file),
            pos: 0,
            size: size.clone(),
        };
        let e = |e: mcap::McapError| format!("{}: {e}", path.display());
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(self.config.chunk_size_bytes))
            .library(format!("rorag {}", env!("CARGO_PKG_VERSION")))
            .create(counting)
            .map_err(e)?;
        let mut meta = BTreeMap::new();
        meta.insert("version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        meta.insert("layout_version".to_string(), LAYOUT_VERSION.to_string());
        meta.insert("instance".to_string(), self.info.instance.clone());
        meta.insert("segment".to_string(), index.to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "rorag".into(),
                metadata: meta,
            })
            .map_err(e)?;
        let mut cfg = BTreeMap::new();
        cfg.insert("core_toml".to_string(), self.info.core_toml.clone());
        cfg.insert("file_toml".to_string(), self.info.file_toml.clone());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "config".into(),
                metadata: cfg,
            })
            .map_err(e)?;
        let mut add = |name: &str, title: &str, fields: &[(&str, &str)]| -> Result<u16, String> {
            let sid = writer
                .add_schema(title, "jsonschema", &schema(title, fields))
                .map_err(e)?;
            writer
                .add_channel(sid, name, "json", &BTreeMap::new())
                .map_err(e)
        };
        let channels = Channels {
            sensor: add(topic::SENSOR, "rorag.SensorSample", SENSOR_FIELDS)?,
            command: add(topic::COMMAND, "rorag.Command", COMMAND_FIELDS)?,
            timing: add(topic::TIMING, "rorag.Timing", TIMING_FIELDS)?,
            status: add(topic::STATUS, "rorag.DaemonStatus", STATUS_FIELDS)?,
            params: add(topic::PARAMS, "rorag.ParamsChange", PARAMS_FIELDS)?,
        };
        tracing::info!(file = %path.display(), "recording");
        self.files.push(path);
        self.current = Some(Segment {
            writer,
            channels,
            sequence: 0,
            first_log_ns: None,
            size,
        });
        Ok(())
    }

    fn should_rotate(&self, log_ns: u64) -> bool {
        let Some(seg) = &self.current else {
            return false;
        };
        let c = &self.config;
        let by_size = c.rotate_size_bytes > 0 && seg.writer_size() >= c.rotate_size_bytes;
        let by_time = c.rotate_duration_s > 0.0
            && seg
                .first_log_ns
                .is_some_and(|t0| log_ns.saturating_sub(t0) as f64 * 1e-9 >= c.rotate_duration_s);
        by_size || by_time
    }

    fn rotate(&mut self) -> Result<(), String> {
        if let Some(seg) = self.current.take() {
            finish_segment(seg, self.files.last())?;
        }
        self.start_segment()
    }

    /// Writes one record; returns the number of messages written.
    fn write(&mut self, record: &Record) -> Result<u64, String> {
        let log_ns = match record {
            Record::Step { sample, .. } => sample.t_ns,
            Record::Timeout { at_ns, .. } | Record::Params { at_ns, .. } => *at_ns,
            Record::Status(s) => s.t_ns,
        };
        if self.should_rotate(log_ns) {
            self.rotate()?;
        }
        let Self {
            current,
            buf,
            files,
            ..
        } = self;
        let seg = current.as_mut().ok_or("recorder has no open file")?;
        seg.first_log_ns.get_or_insert(log_ns);
        let path = files
            .last()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        let mut put =
            |seg: &mut Segment, channel: u16, value: &dyn erased::Json| -> Result<(), String> {
                buf.clear();
                value.to_json(buf).map_err(|e| e.to_string())?;
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: seg.sequence,
                    log_time: log_ns,
                    publish_time: log_ns,
                };
                seg.sequence = seg.sequence.wrapping_add(1);
                seg.writer
                    .write_to_known_channel(&header, buf)
                    .map_err(|e| format!("{path}: {e}"))
            };
        let ch = |seg: &Segment| {
            (
                seg.channels.sensor,
                seg.channels.command,
                seg.channels.timing,
                seg.channels.status,
                seg.channels.params,
            )
        };
        let (c_sensor, c_command, c_timing, c_status, c_params) = ch(seg);
        Ok(match record {
            Record::Step {
                sample,
                command,
                recv_ns,
                sent_ns,
            } => {
                let s = SensorMsg {
                    step: command.step,
                    sequence: sample.sequence,
                    t_ns: sample.t_ns,
                    thigh_deg: sample.thigh_deg,
                    knee_deg: sample.knee_deg,
                    flags: sample.flags,
                };
                put(seg, c_sensor, &s)?;
                put(seg, c_command, &CommandMsg::of(command))?;
                let t = TimingMsg {
                    step: command.step,
                    sequence: sample.sequence,
                    recv_ns: *recv_ns,
                    sent_ns: *sent_ns,
                    loop_ns: sent_ns.saturating_sub(*recv_ns),
                    e2e_ns: sent_ns.saturating_sub(sample.t_ns),
                };
                put(seg, c_timing, &t)?;
                3
            }
            Record::Timeout { command, .. } => {
                put(seg, c_command, &CommandMsg::of(command))?;
                1
            }
            Record::Params { request, ack, .. } => {
                put(seg, c_params, &ParamsMsg::of(request, ack))?;
                1
            }
            Record::Status(s) => {
                put(seg, c_status, &StatusMsg::of(s))?;
                1
            }
        })
    }

    fn flush(&mut self) -> Result<(), String> {
        match self.current.as_mut() {
            Some(seg) => seg.writer.flush().map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    fn finish(mut self) -> Result<(), String> {
        match self.current.take() {
            Some(seg) => finish_segment(seg, self.files.last()),
            None => Ok(()),
        }
    }
}

impl Segment {
    /// Bytes written to the file so far (the sink's high-water mark; the
    /// writer owns the sink, so the count is shared).
    fn writer_size(&self) -> u64 {
        self.size.load(Ordering::Relaxed)
    }
}

fn finish_segment(mut seg: Segment, path: Option<&PathBuf>) -> Result<(), String> {
    let name = path.map(|p| p.display().to_string()).unwrap_or_default();
    seg.writer.finish().map_err(|e| format!("{name}: {e}"))?;
    let mut sink = seg.writer.into_inner();
    sink.flush().map_err(|e| format!("{name}: {e}"))?;
    sink.inner
        .get_ref()
        .sync_data()
        .map_err(|e| format!("{name}: {e}"))?;
    Ok(())
}

mod erased {
    /// Object-safe JSON serialization.
    pub trait Json {
        fn to_json(&self, out: &mut Vec<u8>) -> serde_json::Result<()>;
    }
    impl<T: serde::Serialize> Json for T {
        fn to_json(&self, out: &mut Vec<u8>) -> serde_json::Result<()> {
            serde_json::to_writer(out, self)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_small_and_fixed_size() {
        // The queue is pre-allocated: capacity x this many bytes (documented
        // in the sample config: 65536 records, about 15 MB, locked).
        assert!(
            core::mem::size_of::<Record>() <= 256,
            "{}",
            core::mem::size_of::<Record>()
        );
    }

    #[test]
    fn segment_names() {
        let base = Path::new("/var/lib/rorag/run.mcap");
        assert_eq!(segment_path(base, 0), base);
        assert_eq!(
            segment_path(base, 2),
            Path::new("/var/lib/rorag/run.2.mcap")
        );
    }

    #[test]
    fn a_full_queue_drops_and_counts_without_blocking() {
        let (producer, _consumer) = rtrb::RingBuffer::new(2);
        let mut h = RecorderHandle { producer, drops: 0 };
        let r = Record::Status(DaemonStatus::default());
        assert!(h.push(r) && h.push(r));
        assert!(!h.push(r));
        assert_eq!(h.drops(), 1);
    }
}
