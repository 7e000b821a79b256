//! Reading recordings back: the MCAP channels of every segment as typed
//! rows ([`Recording`]), tolerating a file whose end was never written
//! (crash, `kill -9`): what could be read is kept and the damage reported.

use std::path::{Path, PathBuf};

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
    #[error("the recording has no `config` metadata (not written by rorag run?)")]
    NoConfig,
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
    /// Why reading stopped early (an unfinished file), if it did.
    pub damage: Option<String>,
}

/// The 8 bytes every MCAP file starts with.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Opcode of an MCAP Chunk record.
const OP_CHUNK: u8 = 0x06;
/// Opcode of an MCAP Attachment record.
const OP_ATTACHMENT: u8 = 0x09;
/// Opcode of an MCAP Footer record (the last record, before the end magic).
const OP_FOOTER: u8 = 0x02;
/// Opcode byte and `u64` length that start every MCAP record.
const RECORD_HEADER: usize = 9;
/// The largest chunk (uncompressed) accepted: above the writer's largest
/// `recorder.chunk_size_bytes` (1 GiB) plus the record that filled it.
pub const MAX_CHUNK_BYTES: u64 = 2 << 30;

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
    match compression {
        b"" => tile(records),
        b"zstd" => {
            if uncompressed_size > MAX_CHUNK_BYTES {
                return Err(format!(
                    "uncompressed size {uncompressed_size} exceeds {MAX_CHUNK_BYTES}"
                ));
            }
            use std::io::Read;
            let mut out = Vec::new();
            zstd::stream::read::Decoder::with_buffer(records)
                .and_then(|d| d.take(uncompressed_size + 1).read_to_end(&mut out))
                .map_err(|e| format!("zstd: {e}"))?;
            if out.len() as u64 != uncompressed_size {
                return Err(format!(
                    "decompresses to {} bytes, its header says {uncompressed_size}",
                    out.len()
                ));
            }
            tile(&out)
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

/// Reads one file into `rec`, tolerating a missing end (crash).
pub fn read_into(path: &Path, rec: &mut Recording, first: bool) -> Result<(), RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_bytes(path, &bytes, rec, first)
}

/// [`read_into`] on the contents of a file already in memory (`path` names
/// it in errors): the same checks and parsing, no file I/O.
pub fn read_bytes(
    path: &Path,
    bytes: &[u8],
    rec: &mut Recording,
    first: bool,
) -> Result<(), RecordingError> {
    let mut scratch = rec.clone();
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_bytes_unguarded(path, bytes, &mut scratch, first)
    })) {
        Ok(result) => {
            result?;
            *rec = scratch;
            Ok(())
        }
        Err(panic) => Err(RecordingError::Corrupt {
            path: path.to_path_buf(),
            detail: panic_text(&panic),
        }),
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

fn read_bytes_unguarded(
    path: &Path,
    bytes: &[u8],
    rec: &mut Recording,
    first: bool,
) -> Result<(), RecordingError> {
    check_magic(path, bytes).map_err(|detail| RecordingError::NotMcap {
        path: path.to_path_buf(),
        detail,
    })?;
    let sound = sound_prefix(bytes).map_err(|detail| RecordingError::Corrupt {
        path: path.to_path_buf(),
        detail,
    })?;
    let cut = (sound < bytes.len()).then(|| {
        format!(
            "{}: the record at byte {sound} runs past the end of the file ({} bytes): cut short",
            path.display(),
            bytes.len()
        )
    });
    let bytes = &bytes[..sound];
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    // Metadata records sit outside chunks: a linear scan finds them.
    if first && let Ok(reader) = mcap::read::LinearReader::new_with_options(bytes, opts) {
        for record in reader {
            match record {
                Ok(mcap::records::Record::Metadata(m)) if m.name == "config" => {
                    rec.core_toml = m.metadata.get("core_toml").cloned().unwrap_or_default();
                    rec.file_toml = m.metadata.get("file_toml").cloned().unwrap_or_default();
                    break;
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    let stream = mcap::MessageStream::new_with_options(bytes, opts).map_err(|e| {
        RecordingError::NotMcap {
            path: path.to_path_buf(),
            detail: e.to_string(),
        }
    })?;
    for message in stream {
        let m = match message {
            Ok(m) => m,
            Err(e) => {
                rec.damage = Some(format!("{}: {e}", path.display()));
                break;
            }
        };
        match m.channel.topic.as_str() {
            topic::SENSOR => rec.sensor.push(parse(path, topic::SENSOR, &m.data)?),
            topic::COMMAND => rec.command.push(parse(path, topic::COMMAND, &m.data)?),
            topic::TIMING => rec.timing.push(parse(path, topic::TIMING, &m.data)?),
            topic::STATUS => rec.status.push(parse(path, topic::STATUS, &m.data)?),
            topic::PARAMS => rec.params.push(parse(path, topic::PARAMS, &m.data)?),
            topic::PLANT => rec.plant.push(parse(path, topic::PLANT, &m.data)?),
            _ => {}
        }
    }
    if rec.damage.is_none() {
        rec.damage = cut;
    }
    Ok(())
}

/// Reads the segments of one recording, in order.
pub fn read(paths: &[PathBuf]) -> Result<Recording, RecordingError> {
    let mut rec = Recording::default();
    for (i, p) in paths.iter().enumerate() {
        read_into(p, &mut rec, i == 0)?;
    }
    if rec.core_toml.is_empty() {
        return Err(RecordingError::NoConfig);
    }
    Ok(rec)
}

#[cfg(test)]
#[path = "reader_tests.rs"]
mod tests;
