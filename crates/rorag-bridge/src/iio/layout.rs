//! The layout of one scan of an IIO buffer, from the device's
//! `scan_elements/` directory, and the decoder of a channel's value.
//!
//! The kernel's rules (Documentation/ABI/testing/sysfs-bus-iio,
//! Documentation/iio/iio_devbuf.rst, `iio_compute_scan_bytes` in
//! drivers/iio/industrialio-buffer.c, `size_from_channelarray` in
//! tools/iio/iio_generic_buffer.c):
//!
//! - a scan holds the **enabled** channels (`in_X_en` = 1) in increasing
//!   `in_X_index` order;
//! - each element is aligned to its own storage size, `storagebits / 8`
//!   bytes times `repeat`, counted from the scan's start; the timestamp
//!   (`in_timestamp`, highest index) too;
//! - the scan's size is rounded up to a multiple of its largest element;
//! - `in_X_type` is `[be|le]:[s|u]bits/storagebits[Xrepeat]>>shift`: the
//!   stored word's byte order, the value's sign, its `realbits` and the
//!   right `shift` that brings them to bit 0; the value is the `realbits`
//!   bits above `shift`, sign-extended when `s`;
//! - the physical value is `(raw + offset) * scale` with `in_X_scale` /
//!   `in_X_offset` (per channel, or shared by type: `in_accel_scale`);
//!   acceleration in m/s^2, angular rate in rad/s, the timestamp in ns.

use std::path::{Path, PathBuf};

/// A layout the bridge cannot use: one line naming the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {what}", path.display())]
pub struct LayoutError {
    /// The file (or directory) at fault.
    pub path: PathBuf,
    /// What is wrong with it.
    pub what: String,
}

fn layout_error(path: &Path, what: impl Into<String>) -> LayoutError {
    LayoutError {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// One `in_X_type` value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanType {
    /// `be`: the stored word is big-endian.
    pub big_endian: bool,
    /// `s`: two's complement; `u`: unsigned.
    pub signed: bool,
    /// Bits of the value.
    pub realbits: u32,
    /// Bits of the stored word: 8, 16, 32 or 64.
    pub storagebits: u32,
    /// Right shift that brings the value to bit 0.
    pub shift: u32,
    /// Consecutive words of this type (1 for a plain channel).
    pub repeat: u32,
}

impl ScanType {
    /// Parses `le:s16/16>>0`, `be:u12/16>>4`, `le:s16/16X4>>0`; `None` with
    /// the reason when it is not a type the kernel writes.
    pub fn parse(text: &str) -> Result<Self, String> {
        let t = text.trim();
        let bad = |why: &str| format!("`{t}` is not an IIO scan type ({why})");
        let (endian, rest) = t.split_once(':').ok_or_else(|| bad("no `:`"))?;
        let big_endian = match endian {
            "be" => true,
            "le" => false,
            _ => return Err(bad("byte order not `be` or `le`")),
        };
        let mut chars = rest.chars();
        let signed = match chars.next() {
            Some('s') => true,
            Some('u') => false,
            _ => return Err(bad("sign not `s` or `u`")),
        };
        let rest = chars.as_str();
        let (bits, rest) = rest.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let (storage, shift) = rest.split_once(">>").ok_or_else(|| bad("no `>>`"))?;
        let (storage, repeat) = match storage.split_once('X') {
            Some((s, r)) => (s, r),
            None => (storage, "1"),
        };
        let num = |s: &str, what: &str| -> Result<u32, String> {
            s.parse::<u32>().map_err(|_| bad(&format!("{what} `{s}`")))
        };
        let ty = Self {
            big_endian,
            signed,
            realbits: num(bits, "bits")?,
            storagebits: num(storage, "storage bits")?,
            shift: num(shift, "shift")?,
            repeat: num(repeat, "repeat")?,
        };
        if ![8, 16, 32, 64].contains(&ty.storagebits) {
            return Err(bad("storage bits not 8, 16, 32 or 64"));
        }
        if ty.realbits == 0 || ty.realbits + ty.shift > ty.storagebits {
            return Err(bad("bits + shift beyond the storage"));
        }
        if ty.repeat == 0 || ty.repeat > 64 {
            return Err(bad("repeat not within 1..=64"));
        }
        Ok(ty)
    }

    /// Bytes of one stored word.
    pub const fn word_bytes(&self) -> usize {
        (self.storagebits / 8) as usize
    }

    /// Bytes of the element (all its repeats): its size and its alignment.
    pub const fn element_bytes(&self) -> usize {
        self.word_bytes() * self.repeat as usize
    }

    /// The value of the first word at the start of `bytes` (at least
    /// [`Self::word_bytes`] long): the `realbits` above `shift`,
    /// sign-extended when signed.
    #[inline]
    pub fn decode(&self, bytes: &[u8]) -> i64 {
        let n = self.word_bytes();
        let mut word: u64 = 0;
        for k in 0..n {
            let b = u64::from(bytes[if self.big_endian { k } else { n - 1 - k }]);
            word = (word << 8) | b;
        }
        let v = word >> self.shift;
        let bits = self.realbits;
        if bits >= 64 {
            return v as i64;
        }
        let masked = v & ((1u64 << bits) - 1);
        if self.signed && masked & (1u64 << (bits - 1)) != 0 {
            (masked | !((1u64 << bits) - 1)) as i64
        } else {
            masked as i64
        }
    }
}

/// One channel of the scan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanChannel {
    /// The name between `in_` and `_en` (`accel_x`, `anglvel_z`,
    /// `timestamp`).
    pub name: String,
    /// `in_X_index`.
    pub index: u32,
    /// `in_X_type`.
    pub ty: ScanType,
    /// Byte offset in the scan.
    pub offset: usize,
}

/// What one enabled channel's files say (before the offsets are laid out).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    /// The name between `in_` and `_en`.
    pub name: String,
    /// `in_X_index`.
    pub index: u32,
    /// `in_X_type`.
    pub ty: ScanType,
}

/// The enabled channels laid out as the kernel lays them out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanLayout {
    /// By increasing index, with their offsets.
    pub channels: Vec<ScanChannel>,
    /// Bytes of one scan.
    pub scan_bytes: usize,
}

impl ScanLayout {
    /// Lays out `specs` (any order): sorted by index, each aligned to its
    /// element size, the scan rounded up to its largest element. Two
    /// channels with one index are refused (the order would be undefined).
    pub fn new(mut specs: Vec<ChannelSpec>) -> Result<Self, String> {
        specs.sort_by_key(|c| c.index);
        if let Some(w) = specs.windows(2).find(|w| w[0].index == w[1].index) {
            return Err(format!(
                "channels `{}` and `{}` share scan index {}",
                w[0].name, w[1].name, w[0].index
            ));
        }
        let mut bytes = 0usize;
        let mut largest = 1usize;
        let mut channels = Vec::with_capacity(specs.len());
        for c in specs {
            let size = c.ty.element_bytes();
            let offset = bytes.next_multiple_of(size);
            bytes = offset + size;
            largest = largest.max(size);
            channels.push(ScanChannel {
                name: c.name,
                index: c.index,
                ty: c.ty,
                offset,
            });
        }
        Ok(Self {
            channels,
            scan_bytes: bytes.next_multiple_of(largest),
        })
    }

    /// The channel named `name`, if enabled.
    pub fn channel(&self, name: &str) -> Option<&ScanChannel> {
        self.channels.iter().find(|c| c.name == name)
    }

    /// Reads the enabled channels of `scan_elements` (a device's
    /// `scan_elements/` directory): every `in_X_en` reading 1 with its
    /// `in_X_index` and `in_X_type`. Any file that is missing or does not
    /// parse is an error naming it.
    pub fn read(scan_elements: &Path) -> Result<Self, LayoutError> {
        let entries = std::fs::read_dir(scan_elements)
            .map_err(|e| layout_error(scan_elements, format!("cannot list: {e}")))?;
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().into_string().ok())
            .filter_map(|f| {
                f.strip_prefix("in_")
                    .and_then(|s| s.strip_suffix("_en"))
                    .map(str::to_string)
            })
            .collect();
        names.sort();
        let mut specs = Vec::new();
        for name in names {
            let en_path = scan_elements.join(format!("in_{name}_en"));
            let en = read_text(&en_path)?;
            match en.trim() {
                "1" => {}
                "0" => continue,
                other => return Err(layout_error(&en_path, format!("`{other}` is not 0 or 1"))),
            }
            let index_path = scan_elements.join(format!("in_{name}_index"));
            let index_text = read_text(&index_path)?;
            let index = index_text.trim().parse::<u32>().map_err(|_| {
                layout_error(
                    &index_path,
                    format!("`{}` is not a scan index", index_text.trim()),
                )
            })?;
            let type_path = scan_elements.join(format!("in_{name}_type"));
            let ty = ScanType::parse(&read_text(&type_path)?)
                .map_err(|what| layout_error(&type_path, what))?;
            specs.push(ChannelSpec { name, index, ty });
        }
        if specs.is_empty() {
            return Err(layout_error(
                scan_elements,
                "no channel enabled (every in_*_en reads 0)",
            ));
        }
        Self::new(specs).map_err(|what| layout_error(scan_elements, what))
    }
}

/// A sysfs file's text.
pub(crate) fn read_text(path: &Path) -> Result<String, LayoutError> {
    std::fs::read_to_string(path).map_err(|e| layout_error(path, format!("cannot read: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn spec(name: &str, index: u32, ty: &str) -> ChannelSpec {
        ChannelSpec {
            name: name.into(),
            index,
            ty: ScanType::parse(ty).unwrap(),
        }
    }

    #[test]
    fn types_parse_as_the_kernel_writes_them() {
        let t = ScanType::parse("le:s16/16>>0\n").unwrap();
        assert_eq!(
            (t.big_endian, t.signed, t.realbits, t.storagebits, t.shift),
            (false, true, 16, 16, 0)
        );
        let t = ScanType::parse("be:u12/16>>4").unwrap();
        assert_eq!(
            (t.big_endian, t.signed, t.realbits, t.shift),
            (true, false, 12, 4)
        );
        let t = ScanType::parse("le:s16/16X4>>0").unwrap();
        assert_eq!((t.repeat, t.element_bytes()), (4, 8));
        for bad in [
            "",
            "le",
            "xe:s16/16>>0",
            "le:q16/16>>0",
            "le:s16/12>>0",
            "le:s16/16>>1",
            "le:s0/16>>0",
            "le:s16/16",
            "le:sx/16>>0",
            "le:s16/16X0>>0",
        ] {
            assert!(ScanType::parse(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn decoding_follows_order_sign_and_shift() {
        let s16 = ScanType::parse("le:s16/16>>0").unwrap();
        assert_eq!(s16.decode(&[0xff, 0x7f]), 32767);
        assert_eq!(s16.decode(&[0x00, 0x80]), -32768);
        assert_eq!(s16.decode(&[0xfe, 0xff]), -2);
        let be = ScanType::parse("be:s16/16>>0").unwrap();
        assert_eq!(be.decode(&[0xff, 0xfe]), -2);
        // 12 bits above a 4-bit shift, signed: 0x800 is -2048.
        let s12 = ScanType::parse("be:s12/16>>4").unwrap();
        assert_eq!(s12.decode(&[0x80, 0x0f]), -2048);
        assert_eq!(s12.decode(&[0x7f, 0xf0]), 2047);
        let u12 = ScanType::parse("be:u12/16>>4").unwrap();
        assert_eq!(u12.decode(&[0x80, 0x0f]), 2048);
        let s32 = ScanType::parse("be:s24/32>>8").unwrap();
        assert_eq!(s32.decode(&[0xff, 0xff, 0xff, 0x12]), -1);
        let ts = ScanType::parse("le:s64/64>>0").unwrap();
        assert_eq!(
            ts.decode(&1_234_567_890_123u64.to_le_bytes()),
            1_234_567_890_123
        );
    }

    #[test]
    fn a_bmi160_scan_is_laid_out_as_the_kernel_does() {
        // Six s16 channels then the s64 timestamp at index 6: 12 bytes of
        // data, the timestamp aligned to 8 (offset 16), 24 bytes in all.
        let mut specs: Vec<ChannelSpec> = [
            "anglvel_x",
            "anglvel_y",
            "anglvel_z",
            "accel_x",
            "accel_y",
            "accel_z",
        ]
        .iter()
        .enumerate()
        .map(|(i, n)| spec(n, i as u32, "le:s16/16>>0"))
        .collect();
        specs.push(spec("timestamp", 6, "le:s64/64>>0"));
        specs.reverse();
        let l = ScanLayout::new(specs.clone()).unwrap();
        assert_eq!(l.channel("anglvel_x").unwrap().offset, 0);
        assert_eq!(l.channel("accel_z").unwrap().offset, 10);
        assert_eq!(l.channel("timestamp").unwrap().offset, 16);
        assert_eq!(l.scan_bytes, 24);
        // Without the timestamp: 12 bytes, already a multiple of 2.
        specs.retain(|c| c.name != "timestamp");
        assert_eq!(ScanLayout::new(specs).unwrap().scan_bytes, 12);
    }

    #[test]
    fn mixed_sizes_align_each_element_and_round_the_scan() {
        // u8 at 0, s32 at 4, s16 at 8: 10 bytes, rounded to 12.
        let l = ScanLayout::new(vec![
            spec("a", 0, "le:u8/8>>0"),
            spec("b", 1, "be:s32/32>>0"),
            spec("c", 2, "le:s16/16>>0"),
        ])
        .unwrap();
        let offsets: Vec<usize> = l.channels.iter().map(|c| c.offset).collect();
        assert_eq!(offsets, [0, 4, 8]);
        assert_eq!(l.scan_bytes, 12);
        let e = ScanLayout::new(vec![spec("a", 0, "le:u8/8>>0"), spec("b", 0, "le:u8/8>>0")])
            .unwrap_err();
        assert!(e.contains("share scan index 0"), "{e}");
    }

    /// A word of `ty` holding `value` (in range), as the device stores it.
    fn encode(ty: &ScanType, value: i64) -> Vec<u8> {
        let mask = if ty.realbits >= 64 {
            u64::MAX
        } else {
            (1u64 << ty.realbits) - 1
        };
        let word = ((value as u64) & mask) << ty.shift;
        let n = ty.word_bytes();
        let le = word.to_le_bytes();
        let mut out: Vec<u8> = le[..n].to_vec();
        if ty.big_endian {
            out.reverse();
        }
        out
    }

    fn any_type() -> impl Strategy<Value = ScanType> {
        (
            any::<bool>(),
            any::<bool>(),
            prop::sample::select(vec![8u32, 16, 32, 64]),
        )
            .prop_flat_map(|(be, signed, storage)| {
                (1..=storage).prop_flat_map(move |bits| {
                    (0..=storage - bits).prop_map(move |shift| ScanType {
                        big_endian: be,
                        signed,
                        realbits: bits,
                        storagebits: storage,
                        shift,
                        repeat: 1,
                    })
                })
            })
    }

    proptest! {
        #[test]
        fn every_value_of_every_type_decodes_back(ty in any_type(), seed in any::<u64>()) {
            let bits = ty.realbits;
            // Any value the type holds: the seed's top `bits` bits,
            // sign-extended when signed.
            let value = if ty.signed {
                (seed as i64) >> (64 - bits)
            } else {
                (seed >> (64 - bits)) as i64
            };
            let mut bytes = encode(&ty, value);
            // Noise below the shift and above the value must not leak in.
            let text = format!(
                "{}:{}{}/{}>>{}",
                if ty.big_endian { "be" } else { "le" },
                if ty.signed { 's' } else { 'u' },
                ty.realbits, ty.storagebits, ty.shift
            );
            prop_assert_eq!(ScanType::parse(&text).unwrap(), ty);
            prop_assert_eq!(ty.decode(&bytes), value);
            if ty.shift > 0 || bits < ty.storagebits {
                let n = bytes.len();
                let lsb = if ty.big_endian { n - 1 } else { 0 };
                let msb = if ty.big_endian { 0 } else { n - 1 };
                if ty.shift > 0 { bytes[lsb] |= 1; }
                if bits + ty.shift < ty.storagebits { bytes[msb] |= 0x80; }
                prop_assert_eq!(ty.decode(&bytes), value);
            }
        }

        #[test]
        fn layouts_are_aligned_and_never_overlap(
            sizes in prop::collection::vec(prop::sample::select(vec![8u32, 16, 32, 64]), 1..12)
        ) {
            let specs = sizes.iter().enumerate().map(|(i, &s)| ChannelSpec {
                name: format!("c{i}"),
                index: (sizes.len() - i) as u32,
                ty: ScanType { big_endian: false, signed: true, realbits: s, storagebits: s, shift: 0, repeat: 1 },
            }).collect();
            let l = ScanLayout::new(specs).unwrap();
            let mut end = 0;
            let mut largest = 1;
            for c in &l.channels {
                let size = c.ty.element_bytes();
                prop_assert_eq!(c.offset % size, 0);
                prop_assert!(c.offset >= end);
                prop_assert!(c.offset < end + size, "no more padding than alignment needs");
                end = c.offset + size;
                largest = largest.max(size);
            }
            prop_assert!(l.scan_bytes >= end);
            prop_assert_eq!(l.scan_bytes % largest, 0);
            prop_assert!(l.scan_bytes < end + largest);
        }
    }
}
