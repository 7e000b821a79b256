//! Writing recordings: MCAP files (JSON messages, one derived JSON Schema
//! per channel, zstd chunks), rotated by size or duration into segments
//! named per run ([`crate::naming`]: `<run id>-0000.mcap`, `-0001` ...) or,
//! [`Naming::Exact`], `run.mcap`, `run.1.mcap`, ...
//!
//! No file is ever opened for writing that existed before: every segment is
//! created with `create_new` (a taken run name moves on to the next run
//! counter), and holds an exclusive `flock` while it is written, so that a
//! daemon starting next to it does not take it for a crash's leftover.
//!
//! Crash bound: a zstd chunk is written when it reaches `chunk_size_bytes`
//! (uncompressed); a crash loses at most the open chunk (the recorder thread
//! also flushes every `flush_interval_ms`). [`SegmentWriter::finish`] writes
//! the summary and index and syncs the file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use rorag_protocol::LAYOUT_VERSION;

use crate::messages::{CommandMsg, ParamsMsg, SensorMsg, StatusMsg, TimingMsg, schema_of, topic};
use crate::record::Record;

/// How [`WriterOptions::path`] names the files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Naming {
    /// `path` gives the directory and the stem of new run files
    /// ([`crate::naming`]).
    #[default]
    Run,
    /// `path` is the first segment itself; later ones [`segment_path`].
    Exact,
}

/// Where and how to write (the daemon's `[recorder]` table maps onto it).
#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    /// The directory and stem of the run's files, or the first segment
    /// ([`Naming`]).
    pub path: PathBuf,
    /// How `path` names the files.
    pub naming: Naming,
    /// Uncompressed bytes per zstd chunk.
    pub chunk_size_bytes: u64,
    /// Start a new segment past this file size, bytes (0: never).
    pub rotate_size_bytes: u64,
    /// Start a new segment after this much log time, s (0: never).
    pub rotate_duration_s: f64,
}

/// Why writing a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A file or directory could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// A message could not be serialised (cannot happen for these types).
    #[error("cannot serialise a message: {0}")]
    Json(#[from] serde_json::Error),
    /// The file is already there: recordings are never overwritten.
    #[error("{path}: already exists; a recording is never overwritten")]
    Exists {
        /// The file.
        path: PathBuf,
    },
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
pub struct SegmentWriter {
    config: WriterOptions,
    info: RecordingInfo,
    /// This run's id (in every segment's metadata).
    run_id: String,
    current: Option<Segment>,
    files: Vec<PathBuf>,
    buf: Vec<u8>,
    closed_bytes: u64,
}

/// How many runs may start in one second of one boot before the writer
/// gives up on finding a free name (`NNN` of [`crate::naming`]).
const MAX_RUN_COUNTER: u32 = 999;

/// Path of rotation segment `index` in [`Naming::Exact`] (0 = `base` itself, then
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

impl SegmentWriter {
    /// Creates the first segment of a new run: a run name not taken yet
    /// ([`Naming::Run`]: the next run counter when one is), or exactly
    /// `path` ([`Naming::Exact`]: [`WriteError::Exists`] when it is there).
    pub fn open(config: &WriterOptions, info: &RecordingInfo) -> Result<Self, WriteError> {
        let now_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let boot = crate::naming::boot_id8();
        let stem = crate::naming::stem_of(&config.path);
        let mut s = Self {
            config: config.clone(),
            info: info.clone(),
            run_id: String::new(),
            current: None,
            files: Vec::new(),
            closed_bytes: 0,
            buf: Vec::with_capacity(1024),
        };
        let dir = crate::naming::dir_of(&config.path);
        std::fs::create_dir_all(&dir).map_err(|source| WriteError::Io {
            path: dir.clone(),
            source,
        })?;
        match config.naming {
            Naming::Exact => {
                s.run_id = format!(
                    "{stem}-{}-{boot}-p{}",
                    crate::naming::utc_stamp(now_s),
                    std::process::id()
                );
                s.start_segment()?;
            }
            Naming::Run => {
                // A name is taken only by a file of a run that started in
                // the same second of the same boot: the next counter.
                for counter in 1..=MAX_RUN_COUNTER {
                    s.run_id = crate::naming::run_id(&stem, now_s, &boot, counter);
                    match s.start_segment() {
                        Err(WriteError::Exists { .. }) if counter < MAX_RUN_COUNTER => continue,
                        other => return other.map(|()| s),
                    }
                }
            }
        }
        Ok(s)
    }

    /// This run's id (`run_id` in the `rorag` metadata of every segment).
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// The file of segment `index` of this run.
    fn segment_file(&self, index: usize) -> PathBuf {
        match self.config.naming {
            Naming::Exact => segment_path(&self.config.path, index),
            Naming::Run => crate::naming::segment_file(
                &crate::naming::dir_of(&self.config.path),
                &self.run_id,
                index,
            ),
        }
    }

    fn start_segment(&mut self) -> Result<(), WriteError> {
        let index = self.files.len();
        let path = self.segment_file(index);
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|source| match source.kind() {
                std::io::ErrorKind::AlreadyExists => WriteError::Exists { path: path.clone() },
                _ => WriteError::Io {
                    path: path.clone(),
                    source,
                },
            })?;
        // Held while the file is written (released when it is closed): a
        // daemon starting meanwhile leaves a locked file alone.
        if let Err(e) = file.try_lock() {
            tracing::warn!(file = %path.display(), error = %e, "cannot lock the new segment");
        }
        let size = Arc::new(AtomicU64::new(0));
        let counting = Counting {
            inner: BufWriter::with_capacity(256 * 1024, file),
            pos: 0,
            size: size.clone(),
        };
        let e = |source: mcap::McapError| WriteError::Mcap {
            path: path.clone(),
            source,
        };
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
        meta.insert("run_id".to_string(), self.run_id.clone());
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
        let mut add = |name: &str, title: &str, schema: Vec<u8>| -> Result<u16, WriteError> {
            let sid = writer.add_schema(title, "jsonschema", &schema).map_err(e)?;
            writer
                .add_channel(sid, name, "json", &BTreeMap::new())
                .map_err(e)
        };
        let channels = Channels {
            sensor: add(
                topic::SENSOR,
                "rorag.SensorSample",
                schema_of::<SensorMsg>("rorag.SensorSample"),
            )?,
            command: add(
                topic::COMMAND,
                "rorag.Command",
                schema_of::<CommandMsg>("rorag.Command"),
            )?,
            timing: add(
                topic::TIMING,
                "rorag.Timing",
                schema_of::<TimingMsg>("rorag.Timing"),
            )?,
            status: add(
                topic::STATUS,
                "rorag.DaemonStatus",
                schema_of::<StatusMsg>("rorag.DaemonStatus"),
            )?,
            params: add(
                topic::PARAMS,
                "rorag.ParamsChange",
                schema_of::<ParamsMsg>("rorag.ParamsChange"),
            )?,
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

    fn rotate(&mut self) -> Result<(), WriteError> {
        if let Some(seg) = self.current.take() {
            let size = seg.writer_size();
            finish_segment(seg, self.files.last())?;
            self.closed_bytes += size;
        }
        self.start_segment()
    }

    /// Writes one record; returns the number of messages written.
    pub fn write(&mut self, record: &Record) -> Result<u64, WriteError> {
        let log_ns = match record {
            Record::Step { sample, .. } | Record::Dropped { sample, .. } => sample.t_ns,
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
        let Some(seg) = current.as_mut() else {
            // Only after a failed rotation, which already returned its error.
            return Ok(0);
        };
        seg.first_log_ns.get_or_insert(log_ns);
        let path = files.last().cloned().unwrap_or_default();
        let mut put =
            |seg: &mut Segment, channel: u16, value: &dyn erased::Json| -> Result<(), WriteError> {
                buf.clear();
                value.to_json(buf)?;
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: seg.sequence,
                    log_time: log_ns,
                    publish_time: log_ns,
                };
                seg.sequence = seg.sequence.wrapping_add(1);
                seg.writer
                    .write_to_known_channel(&header, buf)
                    .map_err(|source| WriteError::Mcap {
                        path: path.clone(),
                        source,
                    })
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
                put(seg, c_sensor, &SensorMsg::of(sample, command.step, false))?;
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
            Record::Dropped { sample, step, .. } => {
                put(seg, c_sensor, &SensorMsg::of(sample, *step, true))?;
                1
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
                put(seg, c_status, s)?;
                1
            }
        })
    }

    /// Writes the open chunk out (bounds what a crash loses).
    pub fn flush(&mut self) -> Result<(), WriteError> {
        let path = self.files.last().cloned().unwrap_or_default();
        match self.current.as_mut() {
            Some(seg) => seg
                .writer
                .flush()
                .map_err(|source| WriteError::Mcap { path, source }),
            None => Ok(()),
        }
    }

    /// Bytes written to every segment so far (reached the OS; what the
    /// writer still buffers is not counted).
    pub fn bytes_written(&self) -> u64 {
        self.closed_bytes + self.current.as_ref().map_or(0, Segment::writer_size)
    }

    /// Files written so far (first one first).
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Finishes the open file (summary, index, sync).
    pub fn finish(mut self) -> Result<(), WriteError> {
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

fn finish_segment(mut seg: Segment, path: Option<&PathBuf>) -> Result<(), WriteError> {
    let path = path.cloned().unwrap_or_default();
    seg.writer.finish().map_err(|source| WriteError::Mcap {
        path: path.clone(),
        source,
    })?;
    let mut sink = seg.writer.into_inner();
    let io = |source| WriteError::Io {
        path: path.clone(),
        source,
    };
    sink.flush().map_err(io)?;
    sink.inner.get_ref().sync_data().map_err(io)?;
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
    fn segment_names() {
        let base = Path::new("/var/lib/rorag/run.mcap");
        assert_eq!(segment_path(base, 0), base);
        assert_eq!(
            segment_path(base, 2),
            Path::new("/var/lib/rorag/run.2.mcap")
        );
    }
}
