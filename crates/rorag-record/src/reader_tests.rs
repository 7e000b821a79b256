//! Unit tests of `reader.rs`.

use super::*;
use crate::record::Record;
use crate::writer::{RecordingInfo, SegmentWriter, WriterOptions, segment_path};
use rorag_protocol::{Command, SensorSample};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rorag-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn rotation_by_duration_starts_a_segment_per_period() {
    let dir = temp_dir("rotate-unit");
    let path = dir.join("dur.mcap");
    let options = WriterOptions {
        naming: crate::writer::Naming::Exact,
        path: path.clone(),
        chunk_size_bytes: 64 * 1024,
        rotate_size_bytes: 0,
        rotate_duration_s: 1.0,
        full_rate_commands: true,
    };
    let info = RecordingInfo {
        core_toml: "x".into(),
        file_toml: String::new(),
        instance: "unit".into(),
    };
    let mut w = SegmentWriter::open(&options, &info).unwrap();
    for k in 0..3500u64 {
        let t_ns = k * 1_000_000;
        let command = Command {
            t_ns,
            sequence: k,
            step: k + 1,
            ..Default::default()
        };
        let record = Record::Step {
            sample: SensorSample::new(k, t_ns, 1.0, 2.0, 0),
            command,
            recv_ns: t_ns,
            sent_ns: t_ns,
        };
        // Sensor, command and timing; and a digest every 1000 steps.
        let n = w.write(&record).unwrap();
        assert!(n == 3 || (n == 4 && (k + 1) % 1000 == 0), "{k}: {n}");
    }
    let files = w.files().to_vec();
    w.finish().unwrap();
    assert_eq!(files.len(), 4, "3.5 s in 1 s segments: {files:?}");
    assert_eq!(files[1], segment_path(&path, 1));
    let mut total = 0;
    for f in &files {
        let mut rec = Recording::default();
        read_into(f, &mut rec, true).unwrap();
        assert!(
            rec.sensor.len() <= 1001,
            "{} in {}",
            rec.sensor.len(),
            f.display()
        );
        assert_eq!(rec.core_toml, "x", "every segment carries the metadata");
        assert_eq!(rec.damage, None);
        total += rec.sensor.len();
    }
    assert_eq!(total, 3500);
    let all = read(&files).unwrap();
    assert_eq!(all.sensor.len(), 3500);
    assert_eq!(all.timing.len(), 3500);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The default recording: the samples full rate in batches, the commands
/// of every `DECIMATION_STEPS`-th step and every timeout, and digests that
/// cover every command, each segment its own (rotation by duration).
#[test]
fn a_default_recording_batches_the_samples_decimates_the_commands_and_digests_all() {
    use crate::writer::DECIMATION_STEPS;
    let dir = temp_dir("default-unit");
    let path = dir.join("dec.mcap");
    let options = WriterOptions {
        naming: crate::writer::Naming::Exact,
        path: path.clone(),
        chunk_size_bytes: 64 * 1024,
        rotate_size_bytes: 0,
        rotate_duration_s: 1.0,
        full_rate_commands: false,
    };
    let info = RecordingInfo {
        core_toml: "x".into(),
        file_toml: String::new(),
        instance: "unit".into(),
    };
    let mut w = SegmentWriter::open(&options, &info).unwrap();
    let mut sent = Vec::new();
    let mut step = 0;
    for k in 0..2500u64 {
        let t_ns = k * 1_000_000;
        step += 1;
        let command = Command {
            t_ns,
            sequence: k,
            step,
            knee_ref_deg: (k as f64 * 1e-3).sin(),
            ..Default::default()
        };
        sent.push(command);
        let record = Record::Step {
            sample: SensorSample::new(k, t_ns, 1.0 + k as f64 * 1e-9, 2.0, 0),
            command,
            recv_ns: t_ns,
            sent_ns: t_ns,
        };
        w.write(&record).unwrap();
        if k == 1234 {
            step += 1;
            let timeout = Command {
                step,
                status: rorag_protocol::STATUS_TIMEOUT_COMMAND,
                ..command
            };
            sent.push(timeout);
            w.write(&Record::Timeout {
                command: timeout,
                at_ns: t_ns + 1,
            })
            .unwrap();
        }
    }
    let files = w.files().to_vec();
    w.finish().unwrap();
    assert_eq!(files.len(), 3);
    let (messages, first_ns, last_ns) = summary_statistics(&files[0]).unwrap();
    assert!(messages > 0);
    assert_eq!(first_ns, 0, "the first sample's time");
    assert!(
        (999_000_000..=1_000_000_000).contains(&last_ns),
        "{last_ns}"
    );
    let rec = read(&files).unwrap();
    assert_eq!(rec.command_decimation, DECIMATION_STEPS);
    assert_eq!(rec.sensor.len(), 2500, "every sample, from the batches");
    for (k, s) in rec.sensor.iter().enumerate() {
        assert_eq!(s.sequence, k as u64);
        assert_eq!(s.thigh_deg.to_bits(), (1.0 + k as f64 * 1e-9).to_bits());
    }
    let timeouts: Vec<u64> = rec
        .command
        .iter()
        .filter(|c| c.timeout)
        .map(|c| c.step)
        .collect();
    assert_eq!(timeouts, [1236]);
    let decimated: Vec<u64> = rec
        .command
        .iter()
        .filter(|c| !c.timeout)
        .map(|c| c.step)
        .collect();
    let expected: Vec<u64> = sent
        .iter()
        .filter(|c| c.status == 0 && c.step % DECIMATION_STEPS == 0)
        .map(|c| c.step)
        .collect();
    assert_eq!(decimated, expected);
    let timed: Vec<u64> = rec.timing.iter().map(|t| t.step).collect();
    let expected_timing: Vec<u64> = sent
        .iter()
        .filter(|c| c.status == 0 && c.step % crate::writer::TIMING_DECIMATION_STEPS == 0)
        .map(|c| c.step)
        .collect();
    assert_eq!(timed, expected_timing);
    // The digests tile every command sent, in order, across the segments.
    let mut next = 0usize;
    for d in &rec.digests {
        let block: Vec<Command> = sent
            .iter()
            .filter(|c| (d.first_step..=d.last_step).contains(&c.step))
            .copied()
            .collect();
        assert_eq!(block.first().map(|c| c.step), Some(sent[next].step));
        next += block.len();
        assert_eq!(crate::digest::digest_of(&block).as_ref(), Some(d));
    }
    assert_eq!(next, sent.len(), "every command is in a digest");
    assert!(rec.digests.len() >= 4, "{}", rec.digests.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// An MCAP record: opcode, length, body.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

/// `bytes` (magic first) with an empty Header record after the magic, as
/// every MCAP file has, unless it starts with one: what reaches the
/// structure checks of the record walk (a file without it is not MCAP).
fn with_header(bytes: &[u8]) -> Vec<u8> {
    if bytes.get(8) == Some(&0x01) || bytes.len() < 8 {
        return bytes.to_vec();
    }
    [&bytes[..8], &record(0x01, &[0u8; 8]), &bytes[8..]].concat()
}

/// A Chunk body with `compression` and `records`.
fn chunk(compression: &str, uncompressed_size: u64, records: &[u8]) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&uncompressed_size.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&(compression.len() as u32).to_le_bytes());
    b.extend_from_slice(compression.as_bytes());
    b.extend_from_slice(&(records.len() as u64).to_le_bytes());
    b.extend_from_slice(records);
    b
}

/// Found by `fuzz/io/fuzz_targets/mcap_recording.rs`: the
/// lengths that made the mcap 0.26 reader panic are answered by the
/// structure check before the crate sees them; the reader itself (not
/// its panic guard) then never panics on them.
#[test]
fn crafted_lengths_are_errors_before_the_mcap_crate_sees_them() {
    let with_magic = |parts: &[Vec<u8>]| {
        let mut f = MCAP_MAGIC.to_vec();
        parts.iter().for_each(|p| f.extend_from_slice(p));
        f
    };
    // A record inside an uncompressed chunk longer than the chunk.
    let mut inner = record(0x05, b"12345678");
    inner[1..9].copy_from_slice(&1000u64.to_le_bytes());
    let bad_chunk = with_magic(&[record(OP_CHUNK, &chunk("", 17, &inner))]);
    let err = sound_prefix(&bad_chunk).unwrap_err();
    assert!(
        err.starts_with("chunk at byte 8: record at offset 0 of length 1000"),
        "{err}"
    );
    // Fewer bytes than a record header left in a chunk.
    let tail = with_magic(&[record(OP_CHUNK, &chunk("", 4, b"\x05\0\0\0"))]);
    assert!(
        sound_prefix(&tail)
            .unwrap_err()
            .contains("no record header")
    );
    // Records length beyond the chunk record; an unknown compression;
    // zstd that does not decompress to the size the header gives.
    let mut long = chunk("", 0, b"");
    let at = long.len() - 8;
    long[at..].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(
        sound_prefix(&with_magic(&[record(OP_CHUNK, &long)]))
            .unwrap_err()
            .contains("exceeds")
    );
    let lz4 = with_magic(&[record(OP_CHUNK, &chunk("lz4", 0, b""))]);
    assert!(sound_prefix(&lz4).unwrap_err().contains("lz4"));
    let zstd = with_magic(&[record(OP_CHUNK, &chunk("zstd", 5, b"not zstd"))]);
    assert!(sound_prefix(&zstd).unwrap_err().contains("zstd"));
    let truncated = with_magic(&[record(OP_CHUNK, &chunk("", 0, b""))[..20].to_vec()]);
    // A top-level length near u64::MAX: where a cut-short file ends.
    let mut huge = with_magic(&[record(0x01, b"")]);
    huge[9..17].copy_from_slice(&(u64::MAX - 3).to_le_bytes());
    huge.extend_from_slice(&[0; 16]);
    assert_eq!(sound_prefix(&huge), Ok(8));
    assert_eq!(sound_prefix(&truncated), Ok(8));

    let dir = PathBuf::from("in-memory");
    let mut inputs = vec![bad_chunk, tail, lz4, zstd, huge, truncated];
    let known = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/io/known");
    for entry in std::fs::read_dir(&known).unwrap() {
        inputs.push(std::fs::read(entry.unwrap().path()).unwrap());
    }
    for (i, bytes) in inputs.iter().enumerate() {
        let path = dir.join(format!("crafted-{i}.mcap"));
        // Unguarded: a panic here fails the test.
        let mut rec = Recording::default();
        let bytes = &with_header(bytes);
        match read_bytes_unguarded(&path, bytes, &mut rec, true) {
            Err(RecordingError::Corrupt { detail, .. }) => assert!(
                detail.starts_with("chunk at byte") || detail.starts_with("attachment at byte"),
                "{i}: {detail}"
            ),
            Err(e) => assert!(e.to_string().contains("crafted-"), "{i}: {e}"),
            Ok(()) => assert!(rec.damage.is_some(), "{i}: a crafted file reads as damaged"),
        }
    }
}

/// Found by the long `mcap_recording` run
/// (`fuzz/io/known/mcap-0.26-attachment-without-crc.mcap`): an
/// Attachment whose data length leaves no room for its CRC made the
/// mcap 0.26 parser slice `body[32..29]`; at the top level or in a
/// chunk, it is now a Corrupt error before the crate sees it.
#[test]
fn an_attachment_without_room_for_its_crc_is_an_error_before_the_mcap_crate_sees_it() {
    // log_time, create_time, name "", media_type "", data_len, data, crc.
    let attachment = |data_len: u64, data: &[u8], crc: &[u8]| {
        let mut b = vec![0u8; 16];
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&data_len.to_le_bytes());
        b.extend_from_slice(data);
        b.extend_from_slice(crc);
        record(OP_ATTACHMENT, &b)
    };
    let file = |r: &[u8]| [MCAP_MAGIC.as_slice(), r].concat();
    let whole = file(&attachment(2, b"ab", &[0; 4]));
    assert_eq!(sound_prefix(&whole), Ok(whole.len()));
    let mut inputs = Vec::new();
    for (bad, why) in [
        (attachment(0, b"", b"\0"), "too short"),
        (
            attachment(3, b"ab", &[0; 4]),
            "data length 3 exceeds the 2 bytes",
        ),
        (attachment(u64::MAX, b"", &[0; 4]), "exceeds"),
    ] {
        let top = file(&bad);
        let err = sound_prefix(&top).unwrap_err();
        assert!(err.starts_with("attachment at byte 8: "), "{err}");
        assert!(err.contains(why), "{err}");
        let in_chunk = file(&record(OP_CHUNK, &chunk("", bad.len() as u64, &bad)));
        let err = sound_prefix(&in_chunk).unwrap_err();
        assert!(
            err.starts_with("chunk at byte 8: attachment at offset 0: "),
            "{err}"
        );
        inputs.extend([top, in_chunk]);
    }
    inputs.push(
        std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../fuzz/io/known/mcap-0.26-attachment-without-crc.mcap"),
        )
        .unwrap(),
    );
    for (i, bytes) in inputs.iter().enumerate() {
        // Unguarded: a panic here fails the test.
        let mut rec = Recording::default();
        let bytes = &with_header(bytes);
        let err = read_bytes_unguarded(Path::new("a.mcap"), bytes, &mut rec, true);
        assert!(
            matches!(&err, Err(RecordingError::Corrupt { detail, .. })
                if detail.contains("attachment at")),
            "{i}: {err:?}"
        );
    }
}

#[test]
fn a_finished_recording_is_sound_to_its_last_byte() {
    let dir = temp_dir("sound-unit");
    let path = dir.join("ok.mcap");
    let options = WriterOptions {
        naming: crate::writer::Naming::Exact,
        path: path.clone(),
        chunk_size_bytes: 4 * 1024,
        rotate_size_bytes: 0,
        rotate_duration_s: 0.0,
        full_rate_commands: false,
    };
    let info = RecordingInfo {
        core_toml: "x".into(),
        file_toml: String::new(),
        instance: "unit".into(),
    };
    let mut w = SegmentWriter::open(&options, &info).unwrap();
    // Three full sensor batches and a half one.
    let n = 3 * crate::batch::SENSOR_BATCH_SAMPLES as u64 + 500;
    for k in 0..n {
        let record = Record::Step {
            sample: SensorSample::new(k, k * 1_000_000, 1.0, 2.0, 0),
            command: Command {
                t_ns: k * 1_000_000,
                sequence: k,
                ..Default::default()
            },
            recv_ns: k,
            sent_ns: k,
        };
        w.write(&record).unwrap();
    }
    w.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(sound_prefix(&bytes), Ok(bytes.len()));
    // Cut inside its last chunk: sound up to that chunk, read as damaged.
    let cut = &bytes[..bytes.len() / 2];
    let sound = sound_prefix(cut).unwrap();
    assert!(sound < cut.len() && sound > 8, "{sound}");
    std::fs::write(&path, cut).unwrap();
    let mut rec = Recording::default();
    read_into(&path, &mut rec, true).unwrap();
    assert!(rec.damage.is_some());
    assert!(!rec.sensor.is_empty() && (rec.sensor.len() as u64) < n);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn random_bytes_are_not_a_recording() {
    let dir = temp_dir("notmcap-unit");
    let path = dir.join("junk.mcap");
    std::fs::write(&path, b"definitely not mcap").unwrap();
    assert!(matches!(
        read(std::slice::from_ref(&path)),
        Err(RecordingError::NotMcap { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_axial_load_round_trips_through_a_file_and_none_reads_as_nan() {
    let dir = temp_dir("load-round-trip");
    let path = dir.join("load.mcap");
    let options = WriterOptions {
        naming: crate::writer::Naming::Exact,
        path: path.clone(),
        chunk_size_bytes: 64 * 1024,
        rotate_size_bytes: 0,
        rotate_duration_s: 0.0,
        full_rate_commands: false,
    };
    let info = RecordingInfo {
        core_toml: "x".into(),
        file_toml: String::new(),
        instance: "unit".into(),
    };
    let loads = [712.25, f64::NAN, -3.5, f64::INFINITY];
    let mut w = SegmentWriter::open(&options, &info).unwrap();
    for (k, &load) in loads.iter().enumerate() {
        let k = k as u64;
        let t_ns = (k + 1) * 1_000_000;
        let record = Record::Step {
            sample: SensorSample::new(k, t_ns, 1.0, 2.0, 0).with_axial_load_n(load),
            command: Command {
                t_ns,
                sequence: k,
                step: k + 1,
                ..Default::default()
            },
            recv_ns: t_ns,
            sent_ns: t_ns,
        };
        w.write(&record).unwrap();
    }
    w.finish().unwrap();
    let rec = read(&[path]).unwrap();
    let back: Vec<f64> = rec.sensor.iter().map(|s| s.sample().axial_load_n).collect();
    assert_eq!(back[0].to_bits(), 712.25f64.to_bits());
    assert!(back[1].is_nan(), "no load cell: NaN");
    assert_eq!(back[2], -3.5);
    // Not finite: the batches keep the bit pattern (a JSON sensor message
    // of a full-rate recording writes null, read as NaN); the core treats
    // both as "no load" (`rorag_core::input::axial_load_usable`).
    assert_eq!(back[3], f64::INFINITY);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file as the layout-2 recorder wrote it: sensor messages without
/// `axial_load_n`.
#[test]
fn a_layout_2_recording_reads_with_no_load_cell() {
    let dir = temp_dir("layout-2");
    let path = dir.join("old.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let mut w = mcap::Writer::new(file).unwrap();
        let mut meta = std::collections::BTreeMap::new();
        meta.insert("layout_version".to_string(), "2".to_string());
        w.write_metadata(&mcap::records::Metadata {
            name: "rorag".into(),
            metadata: meta,
        })
        .unwrap();
        let mut cfg = std::collections::BTreeMap::new();
        cfg.insert("core_toml".to_string(), "x".to_string());
        cfg.insert("file_toml".to_string(), String::new());
        w.write_metadata(&mcap::records::Metadata {
            name: "config".into(),
            metadata: cfg,
        })
        .unwrap();
        let sid = w
            .add_schema("rorag.SensorSample", "jsonschema", b"{}")
            .unwrap();
        let ch = w
            .add_channel(
                sid,
                crate::messages::topic::SENSOR,
                "json",
                &Default::default(),
            )
            .unwrap();
        for k in 0..3u32 {
            let text = format!(
                r#"{{"step":{},"sequence":{k},"t_ns":{},"thigh_deg":1.5,"knee_deg":2.5,"flags":0}}"#,
                k + 1,
                (u64::from(k) + 1) * 1_000_000
            );
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k,
                log_time: u64::from(k),
                publish_time: u64::from(k),
            };
            w.write_to_known_channel(&header, text.as_bytes()).unwrap();
        }
        w.finish().unwrap();
    }
    let rec = read(&[path]).unwrap();
    assert_eq!(rec.sensor.len(), 3);
    for s in &rec.sensor {
        let sample = s.sample();
        assert!(sample.axial_load_n.is_nan(), "{s:?}");
        assert_eq!((sample.thigh_deg, sample.knee_deg), (1.5, 2.5));
        assert!(sample.to_core().axial_load_n.is_nan());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
