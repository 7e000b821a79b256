//! Names of the daemon's recordings: every run writes new files, so a
//! restart (after a crash, under `Restart=on-failure`) never meets the
//! files of an earlier run.
//!
//! A run is `<stem>-<UTC start YYYYmmddTHHMMSSZ>-<boot id, 8 hex>-<NNN>`
//! (its run id, also in every segment's `rorag` metadata as `run_id`); its
//! segments are `<run id>-<SSSS>.mcap`, `SSSS` from `0000`. The fixed-width
//! fields make a plain sort of the names sort the runs by start time, then
//! the segments of a run in order. The boot id (`/proc/sys/kernel/random/
//! boot_id`) keeps two boots apart when the clock is not yet set (a device
//! without a real-time clock starts every boot at the same date); `NNN`
//! counts up from `001` when a name is taken (two runs in one second): the
//! first segment is created with `create_new`, so an existing file is never
//! opened for writing.
//!
//! A segment left without its summary by a crash is completed by
//! [`crate::recover`] into `<run id>-<SSSS>.recovered.mcap` next to it;
//! the original stays as it was. [`runs_in`] lists the runs of a directory
//! and takes the recovered file in place of the unfinished one.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Suffix of a segment completed by [`crate::recover`] after a crash.
pub const RECOVERED_SUFFIX: &str = ".recovered.mcap";

/// `YYYYmmddTHHMMSSZ` of `unix_s` (UTC, proleptic Gregorian).
pub fn utc_stamp(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    // Howard Hinnant's days-from-civil, inverted.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// The first 8 hex digits of this boot's id, or `00000000` where the
/// kernel does not say.
pub fn boot_id8() -> String {
    std::fs::read_to_string("/proc/sys/kernel/random/boot_id")
        .ok()
        .map(|s| {
            s.chars()
                .filter(char::is_ascii_hexdigit)
                .take(8)
                .collect::<String>()
        })
        .filter(|s| s.len() == 8)
        .unwrap_or_else(|| "00000000".into())
}

/// The stem of a configured path (`/var/lib/rorag/rorag.mcap` -> `rorag`).
pub fn stem_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "rorag".into())
}

/// The directory of a configured path (`.` for a bare file name).
pub fn dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Run id of the `counter`-th run named at `unix_s` on boot `boot`.
pub fn run_id(stem: &str, unix_s: u64, boot: &str, counter: u32) -> String {
    format!("{stem}-{}-{boot}-{counter:03}", utc_stamp(unix_s))
}

/// File of segment `segment` of run `run_id` in `dir`.
pub fn segment_file(dir: &Path, run_id: &str, segment: usize) -> PathBuf {
    dir.join(format!("{run_id}-{segment:04}.mcap"))
}

/// A segment file's name taken apart: `(run id, segment, recovered)`, or
/// `None` for a name that is not a segment of a run of `stem`.
pub fn parse_segment(name: &str, stem: &str) -> Option<(String, usize, bool)> {
    let (base, recovered) = match name.strip_suffix(RECOVERED_SUFFIX) {
        Some(b) => (b, true),
        None => (name.strip_suffix(".mcap")?, false),
    };
    let rest = base.strip_prefix(stem)?.strip_prefix('-')?;
    // <stamp 16>-<boot 8>-<NNN>-<SSSS>
    let (run_rest, seg) = rest.rsplit_once('-')?;
    let fields: Vec<&str> = run_rest.split('-').collect();
    let [stamp, boot, counter] = fields.as_slice() else {
        return None;
    };
    let ok = stamp.len() == 16
        && stamp.as_bytes()[8] == b'T'
        && stamp.ends_with('Z')
        && boot.len() == 8
        && boot.chars().all(|c| c.is_ascii_hexdigit())
        && counter.len() >= 3
        && counter.chars().all(|c| c.is_ascii_digit())
        && seg.len() >= 4
        && seg.chars().all(|c| c.is_ascii_digit());
    if !ok {
        return None;
    }
    Some((format!("{stem}-{run_rest}"), seg.parse().ok()?, recovered))
}

/// A segment file's name taken apart whatever its stem: `(stem, run id,
/// segment, recovered)`, or `None` for a name that is no run segment.
pub fn parse_any_segment(name: &str) -> Option<(String, String, usize, bool)> {
    let base = name
        .strip_suffix(RECOVERED_SUFFIX)
        .or_else(|| name.strip_suffix(".mcap"))?;
    // <stem>-<stamp>-<boot>-<NNN>-<SSSS>: the stem is what precedes the
    // last four fields (it may hold `-` itself).
    let mut fields = base.rsplitn(5, '-');
    let _segment = fields.next()?;
    let _counter = fields.next()?;
    let _boot = fields.next()?;
    let _stamp = fields.next()?;
    let stem = fields.next()?;
    let (run, segment, recovered) = parse_segment(name, stem)?;
    Some((stem.to_string(), run, segment, recovered))
}

/// The stem of a run id (`rorag-20250314T091502Z-3f9a1c2e-001` -> `rorag`),
/// or `None` for text that is no run id.
pub fn stem_of_run(run_id: &str) -> Option<String> {
    parse_any_segment(&format!("{run_id}-0000.mcap")).map(|(stem, ..)| stem)
}

/// The stems of the runs in `dir`, sorted (an unreadable directory has none).
pub fn stems_in(dir: &Path) -> Vec<String> {
    let mut stems: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| parse_any_segment(&e.file_name().to_string_lossy()).map(|(s, ..)| s))
        .collect();
    stems.sort();
    stems.dedup();
    stems
}

/// The segments of one run, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Run {
    /// The run id (`<stem>-<stamp>-<boot>-<NNN>`).
    pub id: String,
    /// Its segment files, segment 0 first; a segment completed by
    /// [`crate::recover`] is its `.recovered.mcap` file.
    pub segments: Vec<PathBuf>,
    /// Segments with no finished file (no summary and no recovered copy).
    pub unfinished: Vec<PathBuf>,
}

/// The runs of `stem` in `dir`, oldest first (by name: start time, boot,
/// counter). An unreadable directory is an empty list.
pub fn runs_in(dir: &Path, stem: &str) -> Vec<Run> {
    let mut found: Vec<(String, usize, bool, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let (run, seg, recovered) = parse_segment(&name, stem)?;
            Some((run, seg, recovered, e.path()))
        })
        .collect();
    found.sort();
    let mut runs: Vec<Run> = Vec::new();
    for (id, seg, recovered, path) in found {
        if runs.last().is_none_or(|r| r.id != id) {
            runs.push(Run {
                id: id.clone(),
                segments: Vec::new(),
                unfinished: Vec::new(),
            });
        }
        let Some(run) = runs.last_mut() else { continue };
        let same_segment = run.segments.len() == seg + 1;
        if recovered && same_segment {
            // The recovered copy stands in for the unfinished original.
            run.unfinished.retain(|p| p != &run.segments[seg]);
            run.segments[seg] = path;
        } else if !recovered {
            if !has_footer(&path) {
                run.unfinished.push(path.clone());
            }
            run.segments.push(path);
        } else {
            run.segments.push(path);
        }
    }
    runs
}

/// Where [`crate::recover`] writes the completed copy of `unfinished`.
pub fn recovered_path(unfinished: &Path) -> PathBuf {
    let name = unfinished
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let base = name.strip_suffix(".mcap").unwrap_or(&name);
    unfinished.with_file_name(format!("{base}{RECOVERED_SUFFIX}"))
}

/// Whether `path` ends as a finished MCAP file does: a Footer record (opcode
/// 0x02, 20 bytes) and the end magic, in its last 37 bytes. Reads 37 bytes.
pub fn has_footer(path: &Path) -> bool {
    let tail = || -> std::io::Result<[u8; 37]> {
        let mut f = std::fs::File::open(path)?;
        f.seek(SeekFrom::End(-37))?;
        let mut b = [0u8; 37];
        f.read_exact(&mut b)?;
        Ok(b)
    };
    tail().is_ok_and(|b| {
        b[0] == 0x02
            && b[1..9] == 20u64.to_le_bytes()
            && &b[29..] == crate::reader::MCAP_MAGIC.as_slice()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_are_utc_and_sort_as_time() {
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(951_782_400), "20000229T000000Z");
        assert_eq!(utc_stamp(1_735_689_599), "20241231T235959Z");
        let a = utc_stamp(1_700_000_000);
        let b = utc_stamp(1_700_000_001);
        assert!(a < b);
    }

    #[test]
    fn segment_names_round_trip_and_foreign_names_are_not_segments() {
        let id = run_id("rorag", 1_700_000_000, "0a1b2c3d", 7);
        assert_eq!(id, "rorag-20231114T221320Z-0a1b2c3d-007");
        let f = segment_file(Path::new("/d"), &id, 12);
        let name = f.file_name().unwrap().to_str().unwrap();
        assert_eq!(name, "rorag-20231114T221320Z-0a1b2c3d-007-0012.mcap");
        assert_eq!(parse_segment(name, "rorag"), Some((id.clone(), 12, false)));
        let rec = recovered_path(&f);
        let rname = rec.file_name().unwrap().to_str().unwrap();
        assert_eq!(parse_segment(rname, "rorag"), Some((id.clone(), 12, true)));
        assert_eq!(
            parse_any_segment(name),
            Some(("rorag".into(), id.clone(), 12, false))
        );
        assert_eq!(
            parse_any_segment("knee-left-20231114T221320Z-0a1b2c3d-007-0001.mcap"),
            Some((
                "knee-left".into(),
                "knee-left-20231114T221320Z-0a1b2c3d-007".into(),
                1,
                false
            ))
        );
        assert_eq!(stem_of_run(&id).as_deref(), Some("rorag"));
        assert_eq!(stem_of_run("rorag-x"), None);
        for other in [
            "rorag.mcap",
            "rorag.1.mcap",
            "rorag-x.mcap",
            "other-20231114T221320Z-0a1b2c3d-007-0012.mcap",
            "rorag-20231114T221320Z-0a1b2c3d-007-0012.mcap.part",
        ] {
            assert_eq!(parse_segment(other, "rorag"), None, "{other}");
            assert!(
                parse_any_segment(other).is_none_or(|(stem, ..)| stem != "rorag"),
                "{other}"
            );
        }
    }
}
