//! Reading recordings back: the MCAP channels of every segment as typed
//! rows ([`Recording`]), tolerating a file whose end was never written
//! (crash, `kill -9`): what could be read is kept and the damage reported.

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::digest::DigestMsg;
use crate::messages::{CommandMsg, ParamsMsg, SensorMsg, StatusMsg, TimingMsg, topic};
use crate::plant::PlantMsg;

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not MCAP at all.
    #[error("{path}: not an MCAP file: {detail}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// The MCAP reader's error.
        detail: String,
    },
    /// A message does not parse as its channel's type.
    #[error("{path}: bad {topic} message: {source}")]
    BadMessage {
        /// The file.
        path: PathBuf,
        /// The channel.
        topic: &'static str,
        /// The JSON error.
        source: serde_json::Error,
    },
    /// Malformed MCAP data: a chunk whose lengths do not hold together
    /// ([`sound_prefix`], checked before the `mcap` crate, whose 0.26
    /// reader would panic on them), or, should the reader still panic, its
    /// caught panic: a bad file is an error, never a crash.
    #[error("{path}: malformed MCAP data (the reader gave up: {detail})")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is malformed, and where.
        detail: String,
    },
    /// No `config` metadata: not written by `rorag run`.
    #[error("{}: no `config` metadata (not written by rorag run?){}", path.display(), damage.as_ref().map(|d| format!("; reading stopped: {d}")).unwrap_or_default())]
    NoConfig {
        /// The first file.
        path: PathBuf,
        /// Why reading stopped early, if it did.
        damage: Option<String>,
    },
    /// The files given are segments of different runs.
    #[error(
        "{}: segment of run `{other_run}`, but {} is of run `{first_run}`: give the segments of one run",
        other.display(),
        first.display()
    )]
    MixedRuns {
        /// The first file.
        first: PathBuf,
        /// Its run id (`none`: a file without one).
        first_run: String,
        /// The file of another run.
        other: PathBuf,
        /// Its run id.
        other_run: String,
    },
    /// The segments of one run are not consecutive in the order given.
    #[error(
        "{}: segment {segment} follows segment {previous_segment} ({}): give every segment of the run, in order",
        path.display(),
        previous.display()
    )]
    SegmentOrder {
        /// The file out of place.
        path: PathBuf,
        /// Its segment number.
        segment: u64,
        /// The file before it.
        previous: PathBuf,
        /// That file's segment number.
        previous_segment: u64,
    },
}

/// What a file of a [`Recording`] said about itself (its `rorag` metadata).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FileInfo {
    /// The file.
    pub path: PathBuf,
    /// The run it belongs to (`None`: written before runs had ids).
    pub run_id: Option<String>,
    /// Its segment number in the run.
    pub segment: Option<u64>,
    /// Its `gap` metadata, when the daemon could not record before it
    /// (a resumed recording): records and sensor samples lost, in that order.
    pub gap: Option<(u64, u64)>,
}

/// A recording read back (all segments concatenated).
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Core configuration at start (TOML).
    pub core_toml: String,
    /// Config file text at start.
    pub file_toml: String,
    /// `/rorag/sensor`.
    pub sensor: Vec<SensorMsg>,
    /// `/rorag/command`.
    pub command: Vec<CommandMsg>,
    /// `/rorag/timing`.
    pub timing: Vec<TimingMsg>,
    /// `/rorag/status`.
    pub status: Vec<StatusMsg>,
    /// `/rorag/params`.
    pub params: Vec<ParamsMsg>,
    /// `/rorag/sim/plant` (only in the simulator's file, [`crate::plant`]).
    pub plant: Vec<PlantMsg>,
    /// `/rorag/command/digest`: digests of every command (absent in
    /// recordings made before digests).
    pub digests: Vec<DigestMsg>,
    /// One command of how many steps is on `/rorag/command` (timeouts
    /// always are): 1 for a full-rate recording, and for one that predates
    /// the `command_decimation` metadata; 0 when not read yet.
    pub command_decimation: u64,
    /// The payload layout the daemon wrote (`rorag` metadata; 0 when absent):
    /// the `layout_version` its commands carried, which their digests cover.
    pub layout_version: u32,
    /// Why reading stopped early (an unfinished file), if it did.
    pub damage: Option<String>,
    /// The files read, in order.
    pub files: Vec<FileInfo>,
}

impl Recording {
    /// One command in how many steps was recorded ([`Self::command_decimation`],
    /// at least 1).
    pub fn decimation(&self) -> u64 {
        self.command_decimation.max(1)
    }

    /// Whether a sample's command at `step` was recorded (timeouts always are).
    pub fn records_command_of(&self, step: u64) -> bool {
        step.is_multiple_of(self.decimation())
    }
}

/// The 8 bytes every MCAP file starts with.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Opcode of an MCAP Chunk record.
const OP_CHUNK: u8 = op::CHUNK;
/// Opcode of an MCAP Attachment record.
const OP_ATTACHMENT: u8 = op::ATTACHMENT;
/// Opcode of an MCAP Footer record (the last record, before the end magic).
const OP_FOOTER: u8 = op::FOOTER;
/// Opcode byte and `u64` length that start every MCAP record.
const RECORD_HEADER: usize = 9;
/// The largest chunk (uncompressed) accepted, bytes: twice the writer's
/// largest `recorder.chunk_size_bytes` (8 MiB; a chunk closes once it
/// reaches it, so it exceeds it by at most the message that filled it).
/// What bounds a reader's memory on any input: one chunk decompressed plus
/// one record read.
pub const MAX_CHUNK_BYTES: u64 = 16 << 20;

/// How much of an MCAP file is structurally sound, checked before the bytes
/// reach the `mcap` crate: its 0.26 linear reader trusts the lengths in the
/// file and panics on some (`fuzz/io/known/`: a record in an uncompressed
/// chunk longer than what is left of the chunk underflows
/// `compressed_remaining`; a top-level length near `u64::MAX` overflows
/// `9 + len`; in release builds the wrapped sum then indexes out of range;
/// an Attachment without room for its CRC after its data length slices
/// `body[header..len - 4]` with the start past the end).
///
/// Walks the records after the magic, up to the Footer: every record must
/// fit in the file, every Attachment (here or in a chunk) must hold its
/// fields, its data and its CRC, and every Chunk must hold its fields
/// (times, sizes, CRC, compression name, records length within the record)
/// and records that exactly tile its records area (uncompressed, or
/// zstd-decompressed to exactly its `uncompressed_size`, at most
/// [`MAX_CHUNK_BYTES`]; no other compression: RORAG writes zstd and the
/// `mcap` build here reads nothing else).
///
/// `Ok(len)`: the first `len` bytes are sound; `len < bytes.len()` when a
/// record runs past the end of the file (a file cut short, as `kill -9`
/// leaves it; the readers stop there and report the damage). `Err`: a
/// malformed chunk, with its byte offset: corrupt, not merely cut short.
pub fn sound_prefix(bytes: &[u8]) -> Result<usize, String> {
    let mut pos = MCAP_MAGIC.len().min(bytes.len());
    while bytes.len() - pos >= RECORD_HEADER {
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(
            bytes[pos + 1..pos + RECORD_HEADER]
                .try_into()
                .unwrap_or_default(),
        );
        let left = (bytes.len() - pos - RECORD_HEADER) as u64;
        if len > left {
            return Ok(pos);
        }
        let body = &bytes[pos + RECORD_HEADER..pos + RECORD_HEADER + len as usize];
        if opcode == OP_CHUNK {
            check_chunk(body).map_err(|why| format!("chunk at byte {pos}: {why}"))?;
        }
        if opcode == OP_ATTACHMENT {
            check_attachment(body).map_err(|why| format!("attachment at byte {pos}: {why}"))?;
        }
        pos += RECORD_HEADER + body.len();
        if opcode == OP_FOOTER {
            return Ok(bytes.len());
        }
    }
    // Fewer than 9 bytes left: the end magic (8 bytes) or a cut-off header.
    Ok(bytes.len())
}

/// Little-endian `u64` at `at` of `b`, if it is there.
fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(
        b.get(at..at.checked_add(8)?)?.try_into().ok()?,
    ))
}

/// A Chunk record's body: `message_start_time u64, message_end_time u64,
/// uncompressed_size u64, uncompressed_crc u32, compression (u32 length +
/// text), records_length u64, records`.
fn check_chunk(body: &[u8]) -> Result<(), String> {
    chunk_records(body, &mut Vec::new(), &mut None)
}

/// [`check_chunk`], leaving the chunk's records (decompressed) in `out`
/// (reused: at most [`MAX_CHUNK_BYTES`]); `decompressor` is made once.
fn chunk_records(
    body: &[u8],
    out: &mut Vec<u8>,
    decompressor: &mut Option<zstd::bulk::Decompressor<'static>>,
) -> Result<(), String> {
    let short = || format!("{} bytes, too short for its fields", body.len());
    let uncompressed_size = u64_at(body, 16).ok_or_else(short)?;
    let name_len = body
        .get(28..32)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        .ok_or_else(short)?;
    let name_end = 32usize.checked_add(name_len).ok_or_else(short)?;
    let compression = body.get(32..name_end).ok_or_else(short)?;
    let records_len = u64_at(body, name_end).ok_or_else(short)?;
    let records_at = name_end + 8;
    let available = (body.len() - records_at) as u64;
    if records_len > available {
        return Err(format!(
            "records length {records_len} exceeds the {available} bytes of the chunk"
        ));
    }
    let records = &body[records_at..records_at + records_len as usize];
    out.clear();
    match compression {
        b"" => {
            tile(records)?;
            out.extend_from_slice(records);
            Ok(())
        }
        b"zstd" => {
            if uncompressed_size > MAX_CHUNK_BYTES {
                return Err(format!(
                    "uncompressed size {uncompressed_size} exceeds {MAX_CHUNK_BYTES}"
                ));
            }
            let d = match decompressor {
                Some(d) => d,
                None => decompressor
                    .insert(zstd::bulk::Decompressor::new().map_err(|e| format!("zstd: {e}"))?),
            };
            // Room for one byte more than the header says, so that a frame
            // that decompresses to more is caught by the size check, not
            // taken for a full buffer.
            out.reserve_exact(uncompressed_size as usize + 1);
            d.decompress_to_buffer(records, out)
                .map_err(|e| format!("zstd: {e}"))?;
            if out.len() as u64 != uncompressed_size {
                return Err(format!(
                    "decompresses to {} bytes, its header says {uncompressed_size}",
                    out.len()
                ));
            }
            tile(out)
        }
        other => Err(format!(
            "compression `{}` (only zstd or none)",
            String::from_utf8_lossy(other)
        )),
    }
}

/// An Attachment record's body: `log_time u64, create_time u64, name (u32
/// length + text), media_type (u32 length + text), data_len u64, data,
/// crc u32`; the data and the CRC must fit in the record.
fn check_attachment(body: &[u8]) -> Result<(), String> {
    let short = || format!("{} bytes, too short for its fields", body.len());
    // The end of the length-prefixed string at `at`, if it fits.
    let string_end = |at: usize| -> Option<usize> {
        let n = u32::from_le_bytes(body.get(at..at.checked_add(4)?)?.try_into().ok()?);
        (at + 4)
            .checked_add(usize::try_from(n).ok()?)
            .filter(|&end| end <= body.len())
    };
    let name_end = string_end(16).ok_or_else(short)?;
    let media_end = string_end(name_end).ok_or_else(short)?;
    let data_len = u64_at(body, media_end).ok_or_else(short)?;
    // The data, then the 4-byte CRC.
    let available = body
        .len()
        .checked_sub(media_end + 8 + 4)
        .ok_or_else(short)? as u64;
    if data_len > available {
        return Err(format!(
            "data length {data_len} exceeds the {available} bytes before its CRC"
        ));
    }
    Ok(())
}

/// Whether `records` is exactly a sequence of whole records (the
/// Attachments among them holding their fields).
fn tile(records: &[u8]) -> Result<(), String> {
    let mut pos = 0usize;
    while pos < records.len() {
        let len = u64_at(records, pos + 1)
            .filter(|_| records.len() - pos >= RECORD_HEADER)
            .ok_or_else(|| {
                format!(
                    "{} bytes left at offset {pos}, no record header",
                    records.len() - pos
                )
            })?;
        let left = (records.len() - pos - RECORD_HEADER) as u64;
        if len > left {
            return Err(format!(
                "record at offset {pos} of length {len} runs past the chunk ({left} bytes left)"
            ));
        }
        let body = &records[pos + RECORD_HEADER..pos + RECORD_HEADER + len as usize];
        if records[pos] == OP_ATTACHMENT {
            check_attachment(body).map_err(|why| format!("attachment at offset {pos}: {why}"))?;
        }
        pos += RECORD_HEADER + body.len();
    }
    Ok(())
}

/// Refuses input that does not start with the MCAP magic: the readers skip
/// what they cannot parse, so random bytes would read as an empty recording.
pub fn check_magic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < MCAP_MAGIC.len() || &bytes[..MCAP_MAGIC.len()] != MCAP_MAGIC {
        let what = if bytes.is_empty() {
            "empty file"
        } else {
            "no MCAP magic at the start"
        };
        return Err(format!(
            "{what} ({} bytes): {}",
            bytes.len(),
            path.display()
        ));
    }
    Ok(())
}

fn parse<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &'static str,
    data: &[u8],
) -> Result<T, RecordingError> {
    serde_json::from_slice(data).map_err(|source| RecordingError::BadMessage {
        path: path.to_path_buf(),
        topic,
        source,
    })
}

/// Opens `path` for a streaming read: the buffered file and its length
/// when it is a regular file (a device or a pipe has none: then only the
/// record-size limits bound what is read).
pub(crate) fn open_stream(
    path: &Path,
) -> std::io::Result<(std::io::BufReader<std::fs::File>, Option<u64>)> {
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    let len = meta.is_file().then_some(meta.len());
    Ok((std::io::BufReader::with_capacity(64 * 1024, file), len))
}

/// Reads one file into `rec`, tolerating a missing end (crash). Streams the
/// file, one record at a time: memory stays within [`MAX_RECORD_BYTES`] plus
/// [`MAX_CHUNK_BYTES`] (and the rows read) whatever the file holds.
pub fn read_into(path: &Path, rec: &mut Recording, first: bool) -> Result<(), RecordingError> {
    let (src, len) = open_stream(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_from(path, src, len, rec, first)
}

/// [`read_into`] on the contents of a file already in memory (`path` names
/// it in errors): the same checks and parsing, no file I/O.
pub fn read_bytes(
    path: &Path,
    bytes: &[u8],
    rec: &mut Recording,
    first: bool,
) -> Result<(), RecordingError> {
    read_from(path, bytes, Some(bytes.len() as u64), rec, first)
}

/// [`read_into`] from any byte source of length `len` (if known), with a
/// panic of the `mcap` crate caught: a bad file is an error, never a crash.
fn read_from<R: std::io::Read>(
    path: &Path,
    src: R,
    len: Option<u64>,
    rec: &mut Recording,
    first: bool,
) -> Result<(), RecordingError> {
    let mut scratch = std::mem::take(rec);
    let kept = scratch.clone_light();
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_unguarded(path, src, len, &mut scratch, first)
    })) {
        Ok(Ok(())) => {
            *rec = scratch;
            Ok(())
        }
        Ok(Err(e)) => {
            *rec = kept.restore(scratch);
            Err(e)
        }
        Err(panic) => {
            *rec = kept.restore(scratch);
            Err(RecordingError::Corrupt {
                path: path.to_path_buf(),
                detail: panic_text(&panic),
            })
        }
    }
}

/// The text of a caught panic.
pub(crate) fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// How many rows of each channel a [`Recording`] held, to put it back as it
/// was when a file fails half-way (without copying every row).
struct Lengths {
    core_toml: String,
    file_toml: String,
    rows: [usize; 7],
    files: usize,
    damage: Option<String>,
}

impl Recording {
    fn clone_light(&self) -> Lengths {
        Lengths {
            core_toml: self.core_toml.clone(),
            file_toml: self.file_toml.clone(),
            rows: [
                self.sensor.len(),
                self.command.len(),
                self.timing.len(),
                self.status.len(),
                self.params.len(),
                self.plant.len(),
                self.digests.len(),
            ],
            files: self.files.len(),
            damage: self.damage.clone(),
        }
    }
}

impl Lengths {
    fn restore(self, mut rec: Recording) -> Recording {
        let [a, b, c, d, e, f, g] = self.rows;
        rec.digests.truncate(g);
        rec.sensor.truncate(a);
        rec.command.truncate(b);
        rec.timing.truncate(c);
        rec.status.truncate(d);
        rec.params.truncate(e);
        rec.plant.truncate(f);
        rec.files.truncate(self.files);
        rec.core_toml = self.core_toml;
        rec.file_toml = self.file_toml;
        rec.damage = self.damage;
        rec
    }
}

/// Where a read puts what it finds, record by record in file order: a
/// [`Recording`] keeps every row; a streaming consumer ([`stream`]) uses
/// each and lets it go. An `Err` from a sink stops the read (the file is
/// not as the recorder writes it).
pub trait RecordSink {
    /// The first file's `config` metadata (core and file TOML).
    fn config(&mut self, core_toml: String, file_toml: String);
    /// The first file's `rorag` metadata: payload layout and command
    /// decimation (1 when absent).
    fn layout(&mut self, layout_version: u32, command_decimation: u64);
    /// The buffer a sensor batch is decoded into (appended to).
    fn sensor_rows(&mut self) -> &mut Vec<SensorMsg>;
    /// The rows appended to [`RecordSink::sensor_rows`] since the last call
    /// are complete (one batch, or one full-rate sample).
    fn sensor_done(&mut self) -> Result<(), String>;
    /// A `/rorag/command` message.
    fn command(&mut self, c: CommandMsg) -> Result<(), String>;
    /// A `/rorag/params` message.
    fn params(&mut self, p: ParamsMsg) -> Result<(), String>;
    /// A `/rorag/command/digest` message.
    fn digest(&mut self, d: DigestMsg) -> Result<(), String>;
    /// A `/rorag/timing` message.
    fn timing(&mut self, t: TimingMsg);
    /// A `/rorag/status` message.
    fn status(&mut self, s: StatusMsg);
    /// A `/rorag/sim/plant` message.
    fn plant(&mut self, p: PlantMsg);
}

impl RecordSink for Recording {
    fn config(&mut self, core_toml: String, file_toml: String) {
        self.core_toml = core_toml;
        self.file_toml = file_toml;
    }
    fn layout(&mut self, layout_version: u32, command_decimation: u64) {
        self.layout_version = layout_version;
        self.command_decimation = command_decimation;
    }
    fn sensor_rows(&mut self) -> &mut Vec<SensorMsg> {
        &mut self.sensor
    }
    fn sensor_done(&mut self) -> Result<(), String> {
        Ok(())
    }
    fn command(&mut self, c: CommandMsg) -> Result<(), String> {
        self.command.push(c);
        Ok(())
    }
    fn params(&mut self, p: ParamsMsg) -> Result<(), String> {
        self.params.push(p);
        Ok(())
    }
    fn digest(&mut self, d: DigestMsg) -> Result<(), String> {
        self.digests.push(d);
        Ok(())
    }
    fn timing(&mut self, t: TimingMsg) {
        self.timing.push(t);
    }
    fn status(&mut self, s: StatusMsg) {
        self.status.push(s);
    }
    fn plant(&mut self, p: PlantMsg) {
        self.plant.push(p);
    }
}

/// What one file read said of itself, and how far it could be read.
struct FileRead {
    info: FileInfo,
    damage: Option<String>,
    /// A non-empty `config` was among the records (first file only).
    config: bool,
}

fn read_unguarded<R: std::io::Read>(
    path: &Path,
    src: R,
    len: Option<u64>,
    rec: &mut Recording,
    first: bool,
) -> Result<(), RecordingError> {
    let read = read_into_sink(path, src, len, rec, first)?;
    if rec.damage.is_none() {
        rec.damage = read.damage;
    }
    rec.files.push(read.info);
    Ok(())
}

fn read_into_sink<R: std::io::Read, S: RecordSink + ?Sized>(
    path: &Path,
    src: R,
    len: Option<u64>,
    rec: &mut S,
    first: bool,
) -> Result<FileRead, RecordingError> {
    let mut walker = Walker::start(path, src, len).map_err(|e| e.into_recording_error(path))?;
    let mut info = FileInfo {
        path: path.to_path_buf(),
        run_id: None,
        segment: None,
        gap: None,
    };
    let corrupt = |detail: String| RecordingError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    let mut config_seen = !first;
    let mut config = false;
    loop {
        let event = match walker.next_event() {
            Ok(Some(e)) => e,
            Ok(None) => break,
            Err(e) => return Err(e.into_recording_error(path)),
        };
        match event {
            Event::Metadata(m) if m.name == "config" && !config_seen => {
                config_seen = true;
                let core_toml = m.metadata.get("core_toml").cloned().unwrap_or_default();
                config = !core_toml.is_empty();
                rec.config(
                    core_toml,
                    m.metadata.get("file_toml").cloned().unwrap_or_default(),
                );
            }
            Event::Metadata(m) if m.name == "rorag" => {
                info.run_id = m.metadata.get("run_id").cloned();
                info.segment = m.metadata.get("segment").and_then(|s| s.parse().ok());
                if first {
                    rec.layout(
                        m.metadata
                            .get("layout_version")
                            .and_then(|s| s.parse().ok())
                            .unwrap_or(0),
                        m.metadata
                            .get("command_decimation")
                            .and_then(|s| s.parse().ok())
                            .unwrap_or(1),
                    );
                }
            }
            Event::Metadata(m) if m.name == "gap" => {
                let n = |k: &str| m.metadata.get(k).and_then(|s| s.parse().ok()).unwrap_or(0);
                info.gap = Some((n("lost_records"), n("lost_samples")));
            }
            Event::Metadata(_) => {}
            Event::Message { channel, data, .. } => match channel.topic.as_str() {
                topic::SENSOR => {
                    let sample = parse(path, topic::SENSOR, data)?;
                    rec.sensor_rows().push(sample);
                    rec.sensor_done().map_err(corrupt)?;
                }
                topic::COMMAND if channel.message_encoding == "cdr" => {
                    let c = crate::messages::command_cdr::decode(data)
                        .map_err(|why| corrupt(format!("{} message: {why}", topic::COMMAND)))?;
                    rec.command(c).map_err(corrupt)?;
                }
                topic::COMMAND => rec
                    .command(parse(path, topic::COMMAND, data)?)
                    .map_err(corrupt)?,
                topic::TIMING => rec.timing(parse(path, topic::TIMING, data)?),
                topic::STATUS => rec.status(parse(path, topic::STATUS, data)?),
                topic::PARAMS => rec
                    .params(parse(path, topic::PARAMS, data)?)
                    .map_err(corrupt)?,
                topic::PLANT => rec.plant(parse(path, topic::PLANT, data)?),
                topic::COMMAND_DIGEST => rec
                    .digest(parse(path, topic::COMMAND_DIGEST, data)?)
                    .map_err(corrupt)?,
                topic::SENSOR_BATCH => {
                    crate::batch::decode(data, rec.sensor_rows()).map_err(|why| {
                        corrupt(format!("{} message: {why}", topic::SENSOR_BATCH))
                    })?;
                    rec.sensor_done().map_err(corrupt)?;
                }
                _ => {}
            },
        }
    }
    let damage = walker
        .damage
        .take()
        .map(|d| format!("{}: {d}", path.display()));
    Ok(FileRead {
        info,
        damage,
        config,
    })
}

/// What [`stream`] read: the files (their run and segment) and why reading
/// stopped early, if it did.
#[derive(Debug, Clone, Default)]
pub struct Streamed {
    /// The files read, in order.
    pub files: Vec<FileInfo>,
    /// Why reading stopped before the end of a file (cut short), if it did.
    pub damage: Option<String>,
}

/// Reads the segments of one recording, in order, into `sink`, record by
/// record: memory stays within what [`read_into`] needs for one file (one
/// record and one chunk) plus what the sink keeps, however long the
/// recording. The same checks as [`read`]: one run, consecutive segments,
/// a `config` in the first file; a panic of the `mcap` crate is an error.
/// What the sink was given before an error stays given.
pub fn stream(paths: &[PathBuf], sink: &mut dyn RecordSink) -> Result<Streamed, RecordingError> {
    let mut out = Streamed::default();
    for (i, path) in paths.iter().enumerate() {
        let (src, len) = open_stream(path).map_err(|source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            read_into_sink(path, src, len, sink, i == 0)
        }))
        .unwrap_or_else(|panic| {
            Err(RecordingError::Corrupt {
                path: path.to_path_buf(),
                detail: panic_text(&panic),
            })
        })?;
        let config = read.config;
        out.files.push(read.info);
        check_one_run(&out.files)?;
        if out.damage.is_none() {
            out.damage = read.damage;
        }
        if i == 0 && !config {
            return Err(RecordingError::NoConfig {
                path: path.clone(),
                damage: out.damage.clone(),
            });
        }
    }
    Ok(out)
}

/// What a finished file's summary says of it: message count and the first
/// and last log times, ns (the Statistics record); `None` for a file
/// without a summary (unfinished) or without statistics. Reads the footer
/// and the summary section only (at most 16 MiB of it).
pub fn summary_statistics(path: &Path) -> Option<(u64, u64, u64)> {
    use std::io::{Seek, SeekFrom};
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    let mut tail = [0u8; 37];
    f.seek(SeekFrom::Start(len.checked_sub(37)?)).ok()?;
    f.read_exact(&mut tail).ok()?;
    if tail[0] != OP_FOOTER || &tail[29..] != MCAP_MAGIC.as_slice() {
        return None;
    }
    let start = u64_at(&tail, 9)?;
    let end = len - 37;
    if start == 0 || start >= end || end - start > MAX_CHUNK_BYTES {
        return None;
    }
    let mut summary = vec![0u8; (end - start) as usize];
    f.seek(SeekFrom::Start(start)).ok()?;
    f.read_exact(&mut summary).ok()?;
    let mut at = 0usize;
    while at + RECORD_HEADER <= summary.len() {
        let len = usize::try_from(u64_at(&summary, at + 1)?).ok()?;
        let body = summary.get(at + RECORD_HEADER..at + RECORD_HEADER + len)?;
        if summary[at] == op::STATISTICS {
            return Some((u64_at(body, 0)?, u64_at(body, 26)?, u64_at(body, 34)?));
        }
        at += RECORD_HEADER + len;
    }
    None
}

/// Reads the segments of one recording, in order. Refuses a set whose
/// files come from different runs (their `run_id` metadata differ), or
/// whose segments are not consecutive in the order given: concatenated,
/// their steps would read as one run with records dropped.
pub fn read(paths: &[PathBuf]) -> Result<Recording, RecordingError> {
    read_with_progress(paths, |_, _| {})
}

/// [`read`], calling `progress(i, path)` before reading the `i`-th file
/// (a day's run of many segments takes a while).
pub fn read_with_progress(
    paths: &[PathBuf],
    mut progress: impl FnMut(usize, &Path),
) -> Result<Recording, RecordingError> {
    let mut rec = Recording::default();
    for (i, p) in paths.iter().enumerate() {
        progress(i, p);
        read_into(p, &mut rec, i == 0)?;
    }
    check_one_run(&rec.files)?;
    if rec.core_toml.is_empty() {
        let path = paths.first().cloned().unwrap_or_default();
        return Err(RecordingError::NoConfig {
            path,
            damage: rec.damage.clone(),
        });
    }
    Ok(rec)
}

/// [`read_bytes`] without the panic guard (the tests see a panic).
#[cfg(test)]
fn read_bytes_unguarded(
    path: &Path,
    bytes: &[u8],
    rec: &mut Recording,
    first: bool,
) -> Result<(), RecordingError> {
    read_unguarded(path, bytes, Some(bytes.len() as u64), rec, first)
}

/// The files of one run, segments consecutive in the order given.
fn check_one_run(files: &[FileInfo]) -> Result<(), RecordingError> {
    let Some(first) = files.first() else {
        return Ok(());
    };
    for (prev, f) in files.iter().zip(files.iter().skip(1)) {
        if f.run_id != first.run_id {
            let name = |r: &Option<String>| r.clone().unwrap_or_else(|| "none".into());
            return Err(RecordingError::MixedRuns {
                first: first.path.clone(),
                first_run: name(&first.run_id),
                other: f.path.clone(),
                other_run: name(&f.run_id),
            });
        }
        if let (Some(a), Some(b)) = (prev.segment, f.segment)
            && b != a + 1
        {
            return Err(RecordingError::SegmentOrder {
                path: f.path.clone(),
                segment: b,
                previous: prev.path.clone(),
                previous_segment: a,
            });
        }
    }
    Ok(())
}

/// The largest record accepted outside a chunk, bytes (a chunk record holds
/// at most [`MAX_CHUNK_BYTES`] compressed, plus its fields): a length above
/// it in a file that is long enough to hold it is corrupt, not data.
pub const MAX_RECORD_BYTES: u64 = MAX_CHUNK_BYTES + 4096;

/// The most bytes of schemas and channels one file may declare: RORAG's six
/// channels take a few kB; garbage that declares more is refused.
const MAX_CHANNEL_BYTES: usize = 4 << 20;

/// Opcodes of the MCAP records the walker reads.
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const ATTACHMENT: u8 = 0x09;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;
}

/// One thing the [`Walker`] found.
pub(crate) enum Event<'a> {
    /// A Metadata record.
    Metadata(mcap::records::Metadata),
    /// A message, its channel known.
    Message {
        /// Its channel (with its schema).
        channel: std::sync::Arc<mcap::Channel<'static>>,
        /// Sequence, log and publish times.
        header: mcap::records::MessageHeader,
        /// The payload.
        data: &'a [u8],
    },
}

/// Why the [`Walker`] cannot go on.
pub(crate) enum WalkError {
    /// Reading the source failed.
    Io(std::io::Error),
    /// Not MCAP at all (no magic, no Header record first).
    NotMcap(String),
    /// Malformed, with its byte offset.
    Corrupt(String),
}

impl WalkError {
    fn into_recording_error(self, path: &Path) -> RecordingError {
        let path = path.to_path_buf();
        match self {
            WalkError::Io(source) => RecordingError::Io { path, source },
            WalkError::NotMcap(detail) => RecordingError::NotMcap { path, detail },
            WalkError::Corrupt(detail) => RecordingError::Corrupt { path, detail },
        }
    }
}

/// A streaming walk over the records of an MCAP file: one top-level record
/// in memory at a time (at most [`MAX_RECORD_BYTES`]) and one decompressed
/// chunk (at most [`MAX_CHUNK_BYTES`]), both buffers reused; every length is
/// checked before it is trusted, and every record body is checked to hold
/// its fields before the `mcap` crate parses it (its parsers trust the
/// lengths inside: [`sound_prefix`]). Stops at the Data End or Footer
/// record; a file that ends before one is unfinished and says so in
/// `damage`, and so is one whose rest is not MCAP (a cut record, zeros).
pub(crate) struct Walker<R> {
    src: R,
    /// File length, when known.
    len: Option<u64>,
    /// Byte offset of the next top-level record.
    pos: u64,
    body: Vec<u8>,
    chunk: Vec<u8>,
    /// Offset of the next record in `chunk`, and the chunk's own offset.
    chunk_pos: usize,
    chunk_at: u64,
    decompressor: Option<zstd::bulk::Decompressor<'static>>,
    schemas: std::collections::BTreeMap<u16, std::sync::Arc<mcap::Schema<'static>>>,
    channels: std::collections::BTreeMap<u16, std::sync::Arc<mcap::Channel<'static>>>,
    channel_bytes: usize,
    done: bool,
    /// Why the walk stopped before the end of the data, if it did.
    pub(crate) damage: Option<String>,
}

/// The fields of a record body, as far as their lengths go.
#[derive(Clone, Copy)]
enum Field {
    U16,
    U32,
    U64,
    /// `u32` length, then that many bytes (a string, a schema's data).
    Bytes,
    /// `u32` byte length, then string pairs filling exactly that many.
    Map,
}

/// Whether `body` holds `fields` (each length within what is left).
fn holds(body: &[u8], fields: &[Field]) -> Result<(), String> {
    let mut at = 0usize;
    let short = |at: usize| format!("{} bytes, too short for its fields (at {at})", body.len());
    let len32 = |at: usize| -> Option<usize> {
        let b = body.get(at..at.checked_add(4)?)?;
        usize::try_from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])).ok()
    };
    for f in fields {
        at = match f {
            Field::U16 => at + 2,
            Field::U32 => at + 4,
            Field::U64 => at + 8,
            Field::Bytes => {
                let n = len32(at).ok_or_else(|| short(at))?;
                (at + 4).checked_add(n).ok_or_else(|| short(at))?
            }
            Field::Map => {
                let n = len32(at).ok_or_else(|| short(at))?;
                let end = (at + 4).checked_add(n).ok_or_else(|| short(at))?;
                if end > body.len() {
                    return Err(short(at));
                }
                let mut p = at + 4;
                while p < end {
                    for _ in 0..2 {
                        let k = len32(p).ok_or_else(|| short(p))?;
                        p = (p + 4).checked_add(k).ok_or_else(|| short(p))?;
                    }
                }
                if p != end {
                    return Err(format!("a map at {at} does not fill its {n} bytes"));
                }
                end
            }
        };
        if at > body.len() {
            return Err(short(at));
        }
    }
    Ok(())
}

const SCHEMA_FIELDS: &[Field] = &[Field::U16, Field::Bytes, Field::Bytes, Field::Bytes];
const CHANNEL_FIELDS: &[Field] = &[
    Field::U16,
    Field::U16,
    Field::Bytes,
    Field::Bytes,
    Field::Map,
];
const METADATA_FIELDS: &[Field] = &[Field::Bytes, Field::Map];
const MESSAGE_FIELDS: &[Field] = &[Field::U16, Field::U32, Field::U64, Field::U64];

impl<R: std::io::Read> Walker<R> {
    /// Checks the magic and the Header record that must follow it.
    pub(crate) fn start(path: &Path, mut src: R, len: Option<u64>) -> Result<Self, WalkError> {
        let mut magic = Vec::with_capacity(8);
        (&mut src)
            .take(8)
            .read_to_end(&mut magic)
            .map_err(WalkError::Io)?;
        check_magic(path, &magic).map_err(WalkError::NotMcap)?;
        let mut w = Self {
            src,
            len,
            pos: 8,
            body: Vec::new(),
            chunk: Vec::new(),
            chunk_pos: 0,
            chunk_at: 0,
            decompressor: None,
            schemas: Default::default(),
            channels: Default::default(),
            channel_bytes: 0,
            done: false,
            damage: None,
        };
        match w.read_record()? {
            Some(op::HEADER) => Ok(w),
            Some(other) => Err(WalkError::NotMcap(format!(
                "byte 8: opcode 0x{other:02x}, not the MCAP Header record every file starts with"
            ))),
            None => Err(WalkError::NotMcap(format!(
                "byte 8: no MCAP Header record ({})",
                w.damage.take().unwrap_or_else(|| "the file ends".into())
            ))),
        }
    }

    /// Reads the next top-level record into `body`; its opcode, or `None`
    /// at the end of what can be read (`damage` says why when early).
    fn read_record(&mut self) -> Result<Option<u8>, WalkError> {
        let at = self.pos;
        let mut header = [0u8; RECORD_HEADER];
        let mut got = 0;
        while got < RECORD_HEADER {
            match self.src.read(&mut header[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(WalkError::Io(e)),
            }
        }
        if got < RECORD_HEADER {
            self.damage = Some(if got == 0 {
                format!("the file ends at byte {at} without its summary (unfinished)")
            } else {
                format!("the record header at byte {at} is cut short ({got} of 9 bytes)")
            });
            return Ok(None);
        }
        let opcode = header[0];
        let len = u64::from_le_bytes(header[1..].try_into().unwrap_or_default());
        if opcode == 0 {
            self.damage = Some(format!(
                "byte {at}: opcode 0x00 is no MCAP record: the rest of the file is unreadable"
            ));
            return Ok(None);
        }
        let left = self
            .len
            .map(|l| l.saturating_sub(at + RECORD_HEADER as u64));
        if left.is_some_and(|left| len > left) {
            self.damage = Some(format!(
                "the record at byte {at} runs past the end of the file ({} bytes)",
                self.len.unwrap_or(0)
            ));
            return Ok(None);
        }
        if len > MAX_RECORD_BYTES {
            return Err(WalkError::Corrupt(format!(
                "record at byte {at}: length {len} exceeds the limit of {MAX_RECORD_BYTES} bytes"
            )));
        }
        self.body.clear();
        let n = (&mut self.src)
            .take(len)
            .read_to_end(&mut self.body)
            .map_err(WalkError::Io)?;
        if (n as u64) < len {
            self.damage = Some(format!(
                "the record at byte {at} runs past the end of the file ({} bytes)",
                at + RECORD_HEADER as u64 + n as u64
            ));
            return Ok(None);
        }
        self.pos = at + RECORD_HEADER as u64 + len;
        Ok(Some(opcode))
    }

    /// Adds a Schema or Channel record (`body` of `opcode`).
    fn declare(&mut self, opcode: u8, body_of: BodyOf, at: String) -> Result<(), WalkError> {
        let body = match body_of {
            BodyOf::Top => &self.body[..],
            BodyOf::Chunk(a, b) => &self.chunk[a..b],
        };
        let fields = if opcode == op::SCHEMA {
            SCHEMA_FIELDS
        } else {
            CHANNEL_FIELDS
        };
        holds(body, fields).map_err(|why| WalkError::Corrupt(format!("{at}: {why}")))?;
        self.channel_bytes += body.len();
        if self.channel_bytes > MAX_CHANNEL_BYTES {
            return Err(WalkError::Corrupt(format!(
                "{at}: schemas and channels exceed {MAX_CHANNEL_BYTES} bytes"
            )));
        }
        let bad = |e: mcap::McapError| WalkError::Corrupt(format!("{at}: {e}"));
        match mcap::parse_record(opcode, body).map_err(bad)? {
            mcap::records::Record::Schema { header, data } => {
                let schema = mcap::Schema {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: std::borrow::Cow::Owned(data.into_owned()),
                };
                self.schemas.insert(schema.id, std::sync::Arc::new(schema));
            }
            mcap::records::Record::Channel(c) => {
                let schema = match c.schema_id {
                    0 => None,
                    id => Some(self.schemas.get(&id).cloned().ok_or_else(|| {
                        WalkError::Corrupt(format!(
                            "{at}: channel {} names unknown schema {id}",
                            c.id
                        ))
                    })?),
                };
                let channel = mcap::Channel {
                    id: c.id,
                    topic: c.topic,
                    schema,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                };
                self.channels
                    .insert(channel.id, std::sync::Arc::new(channel));
            }
            _ => {}
        }
        Ok(())
    }

    /// The next metadata record or message; `None` at the end.
    pub(crate) fn next_event(&mut self) -> Result<Option<Event<'_>>, WalkError> {
        loop {
            // The records of the open chunk first.
            if self.chunk_pos < self.chunk.len() {
                let p = self.chunk_pos;
                let opcode = self.chunk[p];
                // `tile` checked that every record fits.
                let len = u64_at(&self.chunk, p + 1).unwrap_or(0) as usize;
                let (a, b) = (p + RECORD_HEADER, p + RECORD_HEADER + len);
                self.chunk_pos = b;
                let at = format!("chunk at byte {}, record at offset {p}", self.chunk_at);
                match opcode {
                    op::SCHEMA | op::CHANNEL => self.declare(opcode, BodyOf::Chunk(a, b), at)?,
                    op::MESSAGE => return self.message(BodyOf::Chunk(a, b), at).map(Some),
                    _ => {}
                }
                continue;
            }
            if self.done {
                return Ok(None);
            }
            let at = self.pos;
            let Some(opcode) = self.read_record()? else {
                self.done = true;
                return Ok(None);
            };
            let here = format!("record at byte {at}");
            match opcode {
                op::FOOTER | op::DATA_END => {
                    self.done = true;
                    return Ok(None);
                }
                op::SCHEMA | op::CHANNEL => self.declare(opcode, BodyOf::Top, here)?,
                op::MESSAGE => return self.message(BodyOf::Top, here).map(Some),
                op::CHUNK => {
                    let Self {
                        body,
                        chunk,
                        decompressor,
                        ..
                    } = self;
                    chunk_records(body, chunk, decompressor)
                        .map_err(|why| WalkError::Corrupt(format!("chunk at byte {at}: {why}")))?;
                    self.chunk_pos = 0;
                    self.chunk_at = at;
                }
                op::ATTACHMENT => check_attachment(&self.body)
                    .map_err(|why| WalkError::Corrupt(format!("attachment at byte {at}: {why}")))?,
                op::METADATA => {
                    holds(&self.body, METADATA_FIELDS)
                        .map_err(|why| WalkError::Corrupt(format!("{here}: {why}")))?;
                    match mcap::parse_record(opcode, &self.body)
                        .map_err(|e| WalkError::Corrupt(format!("{here}: {e}")))?
                    {
                        mcap::records::Record::Metadata(m) => {
                            return Ok(Some(Event::Metadata(m)));
                        }
                        _ => continue,
                    }
                }
                _ => {}
            }
        }
    }

    /// A Message record in `body_of`.
    fn message(&self, body_of: BodyOf, at: String) -> Result<Event<'_>, WalkError> {
        let body = match body_of {
            BodyOf::Top => &self.body[..],
            BodyOf::Chunk(a, b) => &self.chunk[a..b],
        };
        holds(body, MESSAGE_FIELDS).map_err(|why| WalkError::Corrupt(format!("{at}: {why}")))?;
        let channel_id = u16::from_le_bytes([body[0], body[1]]);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: u32::from_le_bytes([body[2], body[3], body[4], body[5]]),
            log_time: u64_at(body, 6).unwrap_or(0),
            publish_time: u64_at(body, 14).unwrap_or(0),
        };
        let channel = self.channels.get(&channel_id).cloned().ok_or_else(|| {
            WalkError::Corrupt(format!("{at}: a message on unknown channel {channel_id}"))
        })?;
        Ok(Event::Message {
            channel,
            header,
            data: &body[22..],
        })
    }
}

/// Where a record body lies: the top-level buffer, or a range of the chunk.
#[derive(Clone, Copy)]
enum BodyOf {
    Top,
    Chunk(usize, usize),
}

#[cfg(test)]
#[path = "reader_tests.rs"]
mod tests;
