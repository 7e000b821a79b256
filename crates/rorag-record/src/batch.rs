//! `/rorag/sensor/batch`: the full-rate sensor stream of a default
//! recording, [`SENSOR_BATCH_SAMPLES`] samples per message, column by
//! column and byte-shuffled, so that zstd finds what repeats.
//!
//! Why not one JSON (or CDR) message per sample: measured on the demo's
//! 1 kHz closed loop, a sample costs 59 bytes as JSON and 45 as CDR after
//! zstd (the record header, the message index and the field names do not
//! vanish), 150-210 MB an hour for the sensor alone. Batched, each
//! integer column delta-coded and each column stored byte plane by byte
//! plane (byte 0 of every row, then byte 1, ...), the sign, exponent and
//! leading mantissa bytes of the angles and the deltas of steps, sequence
//! numbers and stamps compress to almost nothing and what is left is the
//! sensor's own noise in the low mantissa bytes: about 14.5 bytes a sample,
//! 52 MB an hour (`docs/PROTOCOL.md`, *Recording*).
//!
//! The message is CDR (`ros2msg` schema [`SCHEMA`]: `uint32 count`,
//! `uint8[] columns`), so Foxglove and any ROS 2 tool decode it; the
//! columns are this crate's layout ([`encode`]). Foxglove plots the
//! decimated `/rorag/command` stream; the batches are what replay reads.

use crate::messages::SensorMsg;

/// Samples per batch message at most: 1 s at 1 kHz. The recorder also
/// writes the open batch at every flush (`recorder.flush_interval_ms`, 1 s
/// by default), so a crash loses no more than the open chunk either way.
/// Measured on a noisy 1 kHz sensor (`rorag sim --noise-deg 0.3`, the whole
/// file re-chunked as the recorder writes it): 1000 rather than 100 saves
/// 3 MB an hour (zstd sees one long run of each byte plane, and the file
/// has a tenth of the batches' record headers and message-index entries,
/// 16 uncompressed bytes each).
pub const SENSOR_BATCH_SAMPLES: usize = 1000;

/// The schema's name.
pub const SCHEMA_NAME: &str = "rorag/msg/SensorBatch";

/// The `ros2msg` schema of a batch message.
pub const SCHEMA: &str = "# rorag full-rate sensor samples (rorag_record::batch, docs/PROTOCOL.md).\n\
# columns: count rows of each column in turn, each column stored byte plane by byte plane\n\
# (byte 0 of every row, then byte 1, ...), little-endian: step, sequence, t_ns as u64\n\
# differences to the previous row (the first row's to 0); thigh_deg, knee_deg,\n\
# axial_load_n as f64 bit patterns; flags u32; dropped u8.\n\
uint32 count\n\
uint8[] columns\n";

/// Bytes per row: six 8-byte columns, `flags` (4) and `dropped` (1).
pub const ROW_BYTES: usize = 6 * 8 + 4 + 1;

/// The most samples a batch message may declare when read back (a chunk
/// holds at most 16 MiB, so more cannot be real).
const MAX_BATCH_SAMPLES: usize = 1 << 20;

/// The CDR encapsulation header of a little-endian plain CDR message.
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Appends the byte planes of one column (rows of `width` bytes given by
/// `row`) to `out`.
fn put_column(out: &mut Vec<u8>, rows: &[SensorMsg], width: usize, row: impl Fn(usize) -> u64) {
    for plane in 0..width {
        out.extend((0..rows.len()).map(|i| (row(i) >> (8 * plane)) as u8));
    }
}

/// The CDR message of `rows` (at most `u32::MAX` of them), appended to `out`.
pub fn encode(rows: &[SensorMsg], out: &mut Vec<u8>) {
    let n = rows.len();
    out.extend_from_slice(&CDR_LE);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&((n * ROW_BYTES) as u32).to_le_bytes());
    let delta = |f: fn(&SensorMsg) -> u64| {
        move |i: usize| f(&rows[i]).wrapping_sub(if i == 0 { 0 } else { f(&rows[i - 1]) })
    };
    put_column(out, rows, 8, delta(|r| r.step));
    put_column(out, rows, 8, delta(|r| r.sequence));
    put_column(out, rows, 8, delta(|r| r.t_ns));
    put_column(out, rows, 8, |i| rows[i].thigh_deg.to_bits());
    put_column(out, rows, 8, |i| rows[i].knee_deg.to_bits());
    put_column(out, rows, 8, |i| rows[i].axial_load_n.to_bits());
    put_column(out, rows, 4, |i| u64::from(rows[i].flags));
    put_column(out, rows, 1, |i| u64::from(rows[i].dropped));
}

/// The samples of a batch message, appended to `out`; an error says what
/// does not hold together.
pub fn decode(data: &[u8], out: &mut Vec<SensorMsg>) -> Result<(), String> {
    let word = |at: usize| -> Option<usize> {
        Some(u32::from_le_bytes(data.get(at..at + 4)?.try_into().ok()?) as usize)
    };
    if data.get(..4) != Some(&CDR_LE[..]) {
        return Err("not a little-endian CDR message".into());
    }
    let (Some(n), Some(len)) = (word(4), word(8)) else {
        return Err(format!("{} bytes, too short for its header", data.len()));
    };
    let columns = &data[12.min(data.len())..];
    if n > MAX_BATCH_SAMPLES || n.checked_mul(ROW_BYTES) != Some(len) || columns.len() != len {
        return Err(format!(
            "{n} samples need {} bytes of columns; the message declares {len} and holds {}",
            n.saturating_mul(ROW_BYTES),
            columns.len()
        ));
    }
    // Filled in place, column by column: no memory beyond the rows read.
    let first = out.len();
    out.resize(first + n, SensorMsg::default());
    let rows = &mut out[first..];
    let mut at = 0usize;
    let mut column = |width: usize, put: &mut dyn FnMut(&mut SensorMsg, u64)| {
        for (i, row) in rows.iter_mut().enumerate() {
            let mut x = 0u64;
            for plane in 0..width {
                x |= u64::from(columns[at + plane * n + i]) << (8 * plane);
            }
            put(row, x);
        }
        at += width * n;
    };
    // The integer columns are differences to the previous row.
    let mut prev = 0u64;
    column(8, &mut |r, x| {
        prev = prev.wrapping_add(x);
        r.step = prev;
    });
    let mut prev = 0u64;
    column(8, &mut |r, x| {
        prev = prev.wrapping_add(x);
        r.sequence = prev;
    });
    let mut prev = 0u64;
    column(8, &mut |r, x| {
        prev = prev.wrapping_add(x);
        r.t_ns = prev;
    });
    column(8, &mut |r, x| r.thigh_deg = f64::from_bits(x));
    column(8, &mut |r, x| r.knee_deg = f64::from_bits(x));
    column(8, &mut |r, x| r.axial_load_n = f64::from_bits(x));
    column(4, &mut |r, x| r.flags = x as u32);
    column(1, &mut |r, x| r.dropped = x != 0);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_round_trip_bit_for_bit() {
        let rows: Vec<SensorMsg> = (0..257u64)
            .map(|k| SensorMsg {
                step: 10 + k + k / 7,
                sequence: (u64::MAX - 3).wrapping_add(k),
                t_ns: 1_000_000_000 + k * 999_937,
                thigh_deg: if k == 5 {
                    f64::NAN
                } else {
                    (k as f64 * 0.01).sin() * 30.0
                },
                knee_deg: if k == 6 { -0.0 } else { k as f64 / 3.0 },
                axial_load_n: f64::from_bits(0x7ff8_0000_0000_0001),
                flags: (k % 3) as u32,
                dropped: k == 100,
            })
            .collect();
        let mut bytes = Vec::new();
        encode(&rows, &mut bytes);
        assert_eq!(bytes.len(), 12 + rows.len() * ROW_BYTES);
        let mut back = Vec::new();
        decode(&bytes, &mut back).unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!((a.step, a.sequence, a.t_ns), (b.step, b.sequence, b.t_ns));
            assert_eq!(a.thigh_deg.to_bits(), b.thigh_deg.to_bits());
            assert_eq!(a.knee_deg.to_bits(), b.knee_deg.to_bits());
            assert_eq!(a.axial_load_n.to_bits(), b.axial_load_n.to_bits());
            assert_eq!((a.flags, a.dropped), (b.flags, b.dropped));
        }
    }

    #[test]
    fn a_message_that_does_not_hold_together_is_an_error() {
        let mut bytes = Vec::new();
        encode(&[SensorMsg::default(); 3], &mut bytes);
        let mut out = Vec::new();
        assert!(decode(&bytes[..bytes.len() - 1], &mut out).is_err());
        let mut lying = bytes.clone();
        lying[4] = 200;
        assert!(decode(&lying, &mut out).is_err());
        assert!(decode(b"{}", &mut out).is_err());
        assert!(out.is_empty());
    }
}
