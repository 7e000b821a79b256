//! Recovering a recording that was never finished (crash, `kill -9`): every
//! readable message and the metadata are copied into a new, finished file
//! (summary, indexes) that every MCAP reader opens.

use std::path::{Path, PathBuf};

/// Why a recording could not be recovered.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    /// A file could not be read or created.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The input is not MCAP at all.
    #[error("{path}: not an MCAP file: {detail}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// The MCAP reader's error.
        detail: String,
    },
    /// Malformed MCAP data (see [`crate::RecordingError::Corrupt`]) where
    /// nothing could be saved; no output is left behind.
    #[error("{path}: malformed MCAP data (the reader gave up: {detail})")]
    Corrupt {
        /// The input file.
        path: PathBuf,
        /// What is malformed, and where.
        detail: String,
    },
    /// Writing the recovered file failed.
    #[error("{path}: {source}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// The MCAP error.
        source: mcap::McapError,
    },
}

/// Result of [`recover`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recovered {
    /// Messages copied.
    pub messages: u64,
    /// What could not be read (the unfinished tail), if anything.
    pub damage: Option<String>,
}

/// Copies every readable message (and the metadata) of an unfinished MCAP
/// file into a new, finished one (summary, indexes), so that every MCAP
/// reader opens it.
/// Refuses input that is not MCAP (random bytes, an empty file) before
/// writing anything, and an `output` that exists (a recording is never
/// overwritten). Streams the input ([`crate::reader`]'s record walk): memory
/// stays bounded whatever the input holds; malformed data found after the
/// output was created removes it again.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, RecoverError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        recover_unguarded(input, output)
    })) {
        Ok(result) => result,
        Err(panic) => {
            let _ = std::fs::remove_file(output);
            Err(RecoverError::Corrupt {
                path: input.to_path_buf(),
                detail: crate::reader::panic_text(&panic),
            })
        }
    }
}

/// [`recover`] from bytes already in memory into `sink` (`input` and
/// `output` name them in errors): the same checks and copying, no file
/// I/O. Returns what was copied and the finished sink.
pub fn recover_bytes<W: std::io::Write + std::io::Seek>(
    input: &Path,
    bytes: &[u8],
    output: &Path,
    sink: W,
) -> Result<(Recovered, W), RecoverError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let walker = start(input, bytes, Some(bytes.len() as u64))?;
        copy(input, walker, output, sink)
    })) {
        Ok(result) => result,
        Err(panic) => Err(RecoverError::Corrupt {
            path: input.to_path_buf(),
            detail: crate::reader::panic_text(&panic),
        }),
    }
}

fn walk_error(input: &Path, e: crate::reader::WalkError) -> RecoverError {
    use crate::reader::WalkError;
    let path = input.to_path_buf();
    match e {
        WalkError::Io(source) => RecoverError::Io { path, source },
        WalkError::NotMcap(detail) => RecoverError::NotMcap { path, detail },
        WalkError::Corrupt(detail) => RecoverError::Corrupt { path, detail },
    }
}

/// The magic and the Header record, checked before anything is written.
fn start<R: std::io::Read>(
    input: &Path,
    src: R,
    len: Option<u64>,
) -> Result<crate::reader::Walker<R>, RecoverError> {
    crate::reader::Walker::start(input, src, len).map_err(|e| walk_error(input, e))
}

fn recover_unguarded(input: &Path, output: &Path) -> Result<Recovered, RecoverError> {
    let (src, len) = crate::reader::open_stream(input).map_err(|source| RecoverError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    // Checked before the output exists: nothing is written for bad input.
    let walker = start(input, src, len)?;
    let file = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(output)
        .map_err(|source| RecoverError::Io {
            path: output.to_path_buf(),
            source,
        })?;
    let result =
        copy(input, walker, output, std::io::BufWriter::new(file)).and_then(|(r, sink)| {
            let file = sink.into_inner().map_err(|e| RecoverError::Io {
                path: output.to_path_buf(),
                source: e.into_error(),
            })?;
            file.sync_all().map_err(|source| RecoverError::Io {
                path: output.to_path_buf(),
                source,
            })?;
            Ok(r)
        });
    if result.is_err() {
        // Ours, just created: no half-written file is left for a recording.
        let _ = std::fs::remove_file(output);
    }
    result
}

/// The writer's options, made once: `mcap::WriteOptions::new` reads
/// `/proc/cpuinfo` (zstd's thread count); one compression thread is plenty
/// for a recovery.
fn write_options() -> mcap::WriteOptions {
    static OPTIONS: std::sync::OnceLock<mcap::WriteOptions> = std::sync::OnceLock::new();
    OPTIONS
        .get_or_init(|| {
            mcap::WriteOptions::new()
                .compression(Some(mcap::Compression::Zstd))
                .compression_threads(0)
                .library(format!("rorag {} (recover)", env!("CARGO_PKG_VERSION")))
        })
        .clone()
}

/// Copies the metadata and every readable message the walk finds into a
/// finished MCAP file written to `sink`.
fn copy<R: std::io::Read, W: std::io::Write + std::io::Seek>(
    input: &Path,
    mut walker: crate::reader::Walker<R>,
    output: &Path,
    sink: W,
) -> Result<(Recovered, W), RecoverError> {
    let werr = |source: mcap::McapError| RecoverError::Write {
        path: output.to_path_buf(),
        source,
    };
    let mut writer = write_options().create(sink).map_err(werr)?;
    let mut r = Recovered::default();
    let mut metadata = 0u64;
    loop {
        match walker.next_event() {
            Ok(Some(crate::reader::Event::Metadata(m))) => {
                metadata += 1;
                writer.write_metadata(&m).map_err(werr)?
            }
            Ok(Some(crate::reader::Event::Message {
                channel,
                header,
                data,
            })) => {
                let m = mcap::Message {
                    channel,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: std::borrow::Cow::Borrowed(data),
                };
                writer.write(&m).map_err(werr)?;
                r.messages += 1;
            }
            Ok(None) => break,
            // A corrupt record ends what can be saved; an unreadable input
            // is an error.
            Err(crate::reader::WalkError::Corrupt(detail)) => {
                r.damage = Some(detail);
                break;
            }
            Err(e) => return Err(walk_error(input, e)),
        }
    }
    if r.damage.is_none() {
        r.damage = walker.damage.take();
    }
    if r.messages == 0 && metadata == 0 {
        // A file that starts as MCAP and holds nothing after it (garbage
        // behind a header, a crash before the first flush): no recording
        // to save, and no empty file that would pass for one.
        return Err(RecoverError::Corrupt {
            path: input.to_path_buf(),
            detail: format!(
                "nothing to recover: {}",
                r.damage.as_deref().unwrap_or("no metadata and no messages")
            ),
        });
    }
    writer.finish().map_err(werr)?;
    Ok((r, writer.into_inner()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_bytes_or_an_empty_file_are_refused_and_nothing_is_written() {
        let dir = std::env::temp_dir().join(format!("rorag-recover-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, bytes) in [
            ("empty.mcap", &b""[..]),
            ("junk.mcap", &b"\x01\x02junk bytes"[..]),
        ] {
            let input = dir.join(name);
            let output = dir.join(format!("fixed-{name}"));
            std::fs::write(&input, bytes).unwrap();
            let err = recover(&input, &output).unwrap_err();
            assert!(matches!(err, RecoverError::NotMcap { .. }), "{err}");
            assert!(!output.exists(), "no output for {name}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[cfg(test)]
mod crafted_tests {
    use super::*;

    /// Inputs the fuzzer found that make the mcap 0.26 reader panic
    /// (`fuzz/io/known/`): read and recover answer with an error, never a
    /// crash, and leave no output behind.
    #[test]
    fn crafted_chunks_that_crash_the_mcap_reader_are_errors() {
        let known = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/io/known");
        let dir = std::env::temp_dir().join(format!("rorag-crafted-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut seen = 0;
        for entry in std::fs::read_dir(&known).unwrap() {
            let input = entry.unwrap().path();
            seen += 1;
            let output = dir.join("out.mcap");
            if let Err(e) = recover(&input, &output) {
                assert!(!output.exists(), "{e}");
            }
            let _ = std::fs::remove_file(&output);
            // Reading either fails with a message or reads what it can.
            let _ = crate::read(std::slice::from_ref(&input));
        }
        assert!(seen >= 2, "the known crashers are in {}", known.display());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
