//! The retention budget of a recordings directory: the oldest closed runs
//! are deleted, whole, until the runs of a stem take at most
//! `max_total_bytes` and the file system keeps at least `min_free_bytes`
//! free ([`enforce`]). The daemon's recorder thread runs it at start, at
//! every segment rotation and periodically; `rorag recordings prune` runs
//! it by hand (with a dry run).
//!
//! What is never deleted: a run named in `protect` (the daemon's own, open
//! run: its closed segments too, since a run is replayed whole), a run any
//! of whose files another process holds locked (the writer holds an
//! exclusive `flock` on the segment it writes: a daemon still recording
//! it), and every file that is not a segment of a run of the stem
//! ([`crate::naming::parse_segment`]): `naming = "exact"` files, other
//! stems, anything else in the directory. A run goes whole (every segment,
//! the unfinished originals and their `.recovered.mcap` copies): half a
//! run replays as a run with records dropped.
//!
//! Oldest first is by run id, which sorts by UTC start time (then boot id
//! and counter; [`crate::naming`]). Sizes are the files' lengths; free
//! space is `statvfs(2)`'s blocks available to an unprivileged user
//! (`f_bavail * f_frsize`), re-read after every deletion.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The limits; 0 switches one off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Budget {
    /// The most bytes the runs of the stem may take together (the open run
    /// included), bytes.
    pub max_total_bytes: u64,
    /// The least free space the file system must keep, bytes.
    pub min_free_bytes: u64,
}

impl Budget {
    /// Whether either limit is set.
    pub fn is_set(&self) -> bool {
        self.max_total_bytes > 0 || self.min_free_bytes > 0
    }

    /// Whether `total` bytes of runs and `free` bytes free keep both limits.
    pub fn holds(&self, total: u64, free: u64) -> bool {
        (self.max_total_bytes == 0 || total <= self.max_total_bytes)
            && (self.min_free_bytes == 0 || free >= self.min_free_bytes)
    }
}

/// Every file of one run, and what they take.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunFiles {
    /// The run id.
    pub id: String,
    /// Its files (segments, unfinished originals, recovered copies), by name.
    pub files: Vec<PathBuf>,
    /// Their lengths together, bytes.
    pub bytes: u64,
}

/// The runs of `stem` in `dir` with all their files, oldest first. An
/// unreadable directory has none.
pub fn run_files(dir: &Path, stem: &str) -> Vec<RunFiles> {
    let mut runs: BTreeMap<String, RunFiles> = BTreeMap::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some((id, _, _)) = crate::naming::parse_segment(&name, stem) else {
            continue;
        };
        let Ok(meta) = entry.metadata() else { continue };
        if !meta.is_file() {
            continue;
        }
        let run = runs.entry(id.clone()).or_insert_with(|| RunFiles {
            id,
            files: Vec::new(),
            bytes: 0,
        });
        run.files.push(entry.path());
        run.bytes += meta.len();
    }
    runs.into_values()
        .map(|mut r| {
            r.files.sort();
            r
        })
        .collect()
}

/// Free space of the file system holding `dir` for an unprivileged
/// writer, bytes (`statvfs(2)`: `f_bavail * f_frsize`).
pub fn free_bytes(dir: &Path) -> std::io::Result<u64> {
    let s = rustix::fs::statvfs(dir)?;
    Ok(s.f_bavail.saturating_mul(s.f_frsize))
}

/// Whether another process holds one of `files` locked (a writer at work).
fn in_use(files: &[PathBuf]) -> bool {
    files.iter().any(|f| {
        std::fs::File::open(f)
            .map(|file| file.try_lock_shared().is_err())
            .unwrap_or(false)
    })
}

/// A run [`enforce`] deleted (or would delete, in a dry run).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deleted {
    /// The run id.
    pub run_id: String,
    /// Its files.
    pub files: Vec<PathBuf>,
    /// Their lengths together, bytes.
    pub bytes: u64,
}

/// What a retention pass found and did.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Pass {
    /// The runs deleted, oldest first.
    pub deleted: Vec<Deleted>,
    /// Bytes the runs of the stem take afterwards.
    pub total_bytes: u64,
    /// Free bytes afterwards (estimated in a dry run; `u64::MAX` when
    /// `min_free_bytes` is off and the file system was not asked).
    pub free_bytes: u64,
    /// Whether both limits hold afterwards. When not, only runs that must
    /// not be deleted are left (the open one, others being written) or a
    /// file could not be deleted.
    pub met: bool,
    /// Files that could not be deleted, with the error.
    pub failures: Vec<(PathBuf, String)>,
}

/// Why a retention pass could not run.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot read the free space: {source}", dir.display())]
pub struct RetentionError {
    /// The directory.
    pub dir: PathBuf,
    /// The OS error.
    pub source: std::io::Error,
}

/// Deletes the oldest runs of `stem` in `dir` that are neither in
/// `protect` nor in use, whole, until `budget` holds (module doc). With
/// `dry_run` nothing is deleted and the pass says what would be. Every
/// deletion is logged (`recording_deleted`).
pub fn enforce(
    dir: &Path,
    stem: &str,
    budget: &Budget,
    protect: &[&str],
    dry_run: bool,
) -> Result<Pass, RetentionError> {
    let runs = run_files(dir, stem);
    let mut total: u64 = runs.iter().map(|r| r.bytes).sum();
    let stat = || {
        if budget.min_free_bytes == 0 {
            return Ok(u64::MAX);
        }
        free_bytes(dir).map_err(|source| RetentionError {
            dir: dir.to_path_buf(),
            source,
        })
    };
    let mut free = stat()?;
    let mut pass = Pass::default();
    for run in &runs {
        if budget.holds(total, free) {
            break;
        }
        if protect.contains(&run.id.as_str()) || in_use(&run.files) {
            continue;
        }
        if dry_run {
            total -= run.bytes;
            free = free.saturating_add(run.bytes);
            pass.deleted.push(Deleted {
                run_id: run.id.clone(),
                files: run.files.clone(),
                bytes: run.bytes,
            });
            continue;
        }
        let mut gone = Vec::new();
        let mut bytes = 0;
        for f in &run.files {
            let len = std::fs::metadata(f).map_or(0, |m| m.len());
            match std::fs::remove_file(f) {
                Ok(()) => {
                    gone.push(f.clone());
                    bytes += len;
                }
                Err(e) => pass.failures.push((f.clone(), e.to_string())),
            }
        }
        if gone.is_empty() {
            continue;
        }
        total = total.saturating_sub(bytes);
        tracing::info!(
            event = "recording_deleted",
            run = %run.id,
            files = gone.len(),
            bytes,
            total_bytes = total,
            max_total_bytes = budget.max_total_bytes,
            min_free_bytes = budget.min_free_bytes,
            "deleted the oldest recording to keep the retention budget"
        );
        pass.deleted.push(Deleted {
            run_id: run.id.clone(),
            files: gone,
            bytes,
        });
        free = stat()?;
    }
    pass.total_bytes = total;
    pass.free_bytes = free;
    pass.met = budget.holds(total, free);
    Ok(pass)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("rorag-retention-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Writes run `counter` (started at `unix_s`) with segments of `sizes`
    /// bytes; returns its id.
    fn run(dir: &Path, unix_s: u64, counter: u32, sizes: &[usize]) -> String {
        let id = crate::naming::run_id("r", unix_s, "0a1b2c3d", counter);
        for (i, &n) in sizes.iter().enumerate() {
            std::fs::write(crate::naming::segment_file(dir, &id, i), vec![7u8; n]).unwrap();
        }
        id
    }

    fn ids(dir: &Path) -> Vec<String> {
        run_files(dir, "r").into_iter().map(|r| r.id).collect()
    }

    #[test]
    fn the_oldest_runs_go_first_until_the_total_fits() {
        let dir = temp_dir("total");
        let oldest = run(&dir, 1_700_000_000, 1, &[3000, 2000]);
        let middle = run(&dir, 1_700_000_100, 1, &[4000]);
        let newest = run(&dir, 1_700_000_200, 1, &[1000]);
        // Not runs of the stem: never counted, never deleted.
        std::fs::write(dir.join("r.mcap"), vec![0u8; 50_000]).unwrap();
        std::fs::write(dir.join("notes.txt"), b"keep").unwrap();
        let budget = Budget {
            max_total_bytes: 6000,
            min_free_bytes: 0,
        };
        let dry = enforce(&dir, "r", &budget, &[], true).unwrap();
        let would: Vec<&str> = dry.deleted.iter().map(|d| d.run_id.as_str()).collect();
        assert_eq!(would, [oldest.as_str()]);
        assert_eq!(ids(&dir).len(), 3, "a dry run deletes nothing");
        let pass = enforce(&dir, "r", &budget, &[], false).unwrap();
        assert!(pass.met, "{pass:?}");
        assert_eq!(pass.deleted.len(), 1);
        assert_eq!(pass.deleted[0].bytes, 5000);
        assert_eq!(pass.deleted[0].files.len(), 2, "the run goes whole");
        assert_eq!(pass.total_bytes, 5000);
        assert_eq!(ids(&dir), [middle.clone(), newest.clone()]);
        // A tighter budget takes the next oldest.
        let pass = enforce(
            &dir,
            "r",
            &Budget {
                max_total_bytes: 1000,
                ..budget
            },
            &[],
            false,
        )
        .unwrap();
        assert!(pass.met);
        assert_eq!(ids(&dir), [newest]);
        assert!(dir.join("r.mcap").exists() && dir.join("notes.txt").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_open_run_and_a_locked_run_are_never_deleted() {
        let dir = temp_dir("open");
        let locked = run(&dir, 1_700_000_000, 1, &[4000]);
        let closed = run(&dir, 1_700_000_050, 1, &[4000]);
        let own = run(&dir, 1_700_000_100, 1, &[4000, 4000]);
        // Another process's writer holds its segment locked, as
        // `SegmentWriter` does (a lock of another open file description).
        let holder = std::fs::File::open(crate::naming::segment_file(&dir, &locked, 0)).unwrap();
        holder.lock().unwrap();
        let budget = Budget {
            max_total_bytes: 1,
            min_free_bytes: 0,
        };
        let pass = enforce(&dir, "r", &budget, &[own.as_str()], false).unwrap();
        assert!(!pass.met, "only protected runs are left: {pass:?}");
        assert_eq!(pass.deleted.len(), 1);
        assert_eq!(pass.deleted[0].run_id, closed);
        assert_eq!(ids(&dir), [locked.clone(), own.clone()]);
        assert_eq!(pass.total_bytes, 12_000);
        drop(holder);
        // Unlocked, it is an old closed run like any other.
        let pass = enforce(&dir, "r", &budget, &[own.as_str()], false).unwrap();
        assert_eq!(ids(&dir), [own]);
        assert_eq!(pass.deleted[0].run_id, locked);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn free_space_below_the_minimum_deletes_oldest_first_whatever_the_total() {
        let dir = temp_dir("free");
        assert!(free_bytes(&dir).unwrap() > 0);
        let a = run(&dir, 1_700_000_000, 1, &[2000]);
        let b = run(&dir, 1_700_000_001, 1, &[2000]);
        let own = run(&dir, 1_700_000_002, 1, &[10]);
        // Free space above the minimum, the total within its limit: nothing.
        let roomy = Budget {
            max_total_bytes: 1 << 40,
            min_free_bytes: 1,
        };
        let pass = enforce(&dir, "r", &roomy, &[own.as_str()], false).unwrap();
        assert!(pass.met && pass.deleted.is_empty(), "{pass:?}");
        // A minimum no disk can give: the total holds, the free space does
        // not, so every closed run goes, oldest first, and the pass says
        // that the budget is still not met (only the open run is left).
        let starved = Budget {
            max_total_bytes: 1 << 40,
            min_free_bytes: u64::MAX,
        };
        let pass = enforce(&dir, "r", &starved, &[own.as_str()], false).unwrap();
        let order: Vec<String> = pass.deleted.iter().map(|d| d.run_id.clone()).collect();
        assert_eq!(order, [a, b]);
        assert!(!pass.met);
        assert!(pass.free_bytes < starved.min_free_bytes);
        assert_eq!(ids(&dir), [own]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_budget_that_holds_deletes_nothing() {
        let dir = temp_dir("holds");
        run(&dir, 1_700_000_000, 1, &[100]);
        let pass = enforce(
            &dir,
            "r",
            &Budget {
                max_total_bytes: 100,
                min_free_bytes: 1,
            },
            &[],
            false,
        )
        .unwrap();
        assert!(pass.met && pass.deleted.is_empty());
        assert_eq!(ids(&dir).len(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
