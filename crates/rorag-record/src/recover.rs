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
    /// Malformed MCAP data (see [`crate::RecordingError::Corrupt`]); no
    /// output is left behind.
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
/// writing anything.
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
        let (sound, cut) = sound_part(input, bytes)?;
        copy(input, sound, cut, output, sink)
    })) {
        Ok(result) => result,
        Err(panic) => Err(RecoverError::Corrupt {
            path: input.to_path_buf(),
            detail: crate::reader::panic_text(&panic),
        }),
    }
}

fn recover_unguarded(input: &Path, output: &Path) -> Result<Recovered, RecoverError> {
    let bytes = std::fs::read(input).map_err(|source| RecoverError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    // Checked before the output exists: nothing is written for bad input.
    let (sound, cut) = sound_part(input, &bytes)?;
    let file = std::fs::File::create(output).map_err(|source| RecoverError::Io {
        path: output.to_path_buf(),
        source,
    })?;
    let (r, sink) = copy(input, sound, cut, output, std::io::BufWriter::new(file))?;
    sink.into_inner().map_err(|e| RecoverError::Io {
        path: output.to_path_buf(),
        source: e.into_error(),
    })?;
    Ok(r)
}

/// The MCAP magic, then the structure ([`crate::reader::sound_prefix`]):
/// the sound bytes, and why the rest was cut off, if it was (a record
/// running past the end: where recovery stops).
fn sound_part<'a>(
    input: &Path,
    bytes: &'a [u8],
) -> Result<(&'a [u8], Option<String>), RecoverError> {
    crate::reader::check_magic(input, bytes).map_err(|detail| RecoverError::NotMcap {
        path: input.to_path_buf(),
        detail,
    })?;
    let sound = crate::reader::sound_prefix(bytes).map_err(|detail| RecoverError::Corrupt {
        path: input.to_path_buf(),
        detail,
    })?;
    let cut = (sound < bytes.len()).then(|| {
        format!(
            "the record at byte {sound} runs past the end of the file ({} bytes)",
            bytes.len()
        )
    });
    Ok((&bytes[..sound], cut))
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

/// Copies the metadata and every readable message of `bytes` into a
/// finished MCAP file written to `sink`.
fn copy<W: std::io::Write + std::io::Seek>(
    input: &Path,
    bytes: &[u8],
    cut: Option<String>,
    output: &Path,
    sink: W,
) -> Result<(Recovered, W), RecoverError> {
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let werr = |source: mcap::McapError| RecoverError::Write {
        path: output.to_path_buf(),
        source,
    };
    let mut writer = write_options().create(sink).map_err(werr)?;
    if let Ok(reader) = mcap::read::LinearReader::new_with_options(bytes, opts) {
        for record in reader {
            match record {
                Ok(mcap::records::Record::Metadata(m)) => {
                    writer.write_metadata(&m).map_err(werr)?
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    let mut r = Recovered::default();
    let stream =
        mcap::MessageStream::new_with_options(bytes, opts).map_err(|e| RecoverError::NotMcap {
            path: input.to_path_buf(),
            detail: e.to_string(),
        })?;
    for message in stream {
        match message {
            Ok(m) => {
                writer.write(&m).map_err(werr)?;
                r.messages += 1;
            }
            Err(e) => {
                r.damage = Some(e.to_string());
                break;
            }
        }
    }
    if r.damage.is_none() {
        r.damage = cut;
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
            // Reading either fails with a message or reads what it can.
            let _ = crate::read(std::slice::from_ref(&input));
        }
        assert!(seen >= 2, "the known crashers are in {}", known.display());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
