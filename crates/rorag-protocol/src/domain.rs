//! The iceoryx2 domain of a daemon and its clients: one directory that only
//! the service user owns (`[ipc] root_dir`, default [`DEFAULT_ROOT_DIR`],
//! the systemd unit's `RuntimeDirectory=`), and everything iceoryx2 needs
//! derived from it, so that every party that names the same directory meets
//! in the same iceoryx2 domain and nobody else can get in its way:
//!
//! ```text
//! <root_dir>/                    0700, ours: refused when another user's or group/other-writable
//! <root_dir>/<instance>.lock     flock(2): one daemon per instance of this domain
//! <root_dir>/iceoryx2/           iceoryx2's root_path (node, service and event-socket files)
//! /dev/shm/<prefix>...           iceoryx2's shared memory, prefix = "rorag_" + FNV-1a-64(root_dir) in hex + "_"
//! ```
//!
//! iceoryx2 0.10 names its POSIX shared memory by `global.prefix` alone
//! (`shm_open` ignores the root path), and `/dev/shm` is writable by
//! every user (mode 1777): the prefix is derived from the root directory,
//! so that two domains never share a segment name, and [`Domain::prepare`]
//! checks every `/dev/shm` entry of the prefix before iceoryx2 opens any:
//! one that another user created (a planted name: iceoryx2 would wait on
//! it or use it) or that is not a regular file is refused by name at once,
//! and a zero-length one of ours (a creator that died between `shm_open`
//! and `ftruncate`; iceoryx2 0.10 waits on such a segment without a
//! timeout) is removed.

use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The root directory of the service: systemd's `RuntimeDirectory=rorag`.
pub const DEFAULT_ROOT_DIR: &str = "/run/rorag";

/// Where POSIX shared memory lives on Linux (`shm_open` names).
pub const SHM_DIR: &str = "/dev/shm";

/// The longest iceoryx2 waits for a segment or service that another
/// process is still creating (`global.creation_timeout`). A live creator
/// initializes one within microseconds when it runs, but under the
/// default scheduler on a loaded machine a process can be kept off the
/// CPU for hundreds of milliseconds (29-386 ms measured, docs/REALTIME.md):
/// 500 ms does not fail a start beside a preempted creator, and still names
/// a creator that died half-way (never finishes) within 1 s. iceoryx2's
/// own default is 1 s.
pub const CREATION_TIMEOUT: Duration = Duration::from_millis(500);

/// Longest root directory, bytes. iceoryx2 0.10 puts an event's Unix
/// datagram socket at `<root_dir>/iceoryx2/<prefix><id>.event`, and a
/// socket path holds at most 107 bytes and a NUL (`sockaddr_un.sun_path`,
/// 108 on Linux): 107 - 10 (`/iceoryx2/`) - 23 (the prefix) - 39 (a
/// `u128` id in decimal) - 6 (`.event`) = 29.
pub const MAX_ROOT_DIR_BYTES: usize = 29;

/// Why a domain cannot be used; every variant names the path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DomainError {
    /// `root_dir` is not an absolute path, or too long for iceoryx2.
    #[error(
        "ipc.root_dir `{0}` must be an absolute path of at most {MAX_ROOT_DIR_BYTES} bytes (iceoryx2's socket paths below it)"
    )]
    NotAbsolute(String),
    /// A directory or file is not ours alone.
    #[error("{path}: {reason}; refusing to use it")]
    Unsafe {
        /// The path.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The directory could not be created or read.
    #[error("{path}: {detail}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        detail: String,
    },
}

/// FNV-1a, 64 bit (Fowler, Noll, Vo; IETF draft-eastlake-fnv): a stable
/// hash of the root directory's bytes for the shared-memory prefix. It
/// need not be secret or collision-proof against an adversary (the names
/// are checked, [`Domain::prepare`]); it keeps two domains apart.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The effective uid of this process.
pub fn euid() -> u32 {
    // SAFETY: geteuid(2) cannot fail.
    unsafe { libc::geteuid() }
}

/// Checks that `dir` is a directory (not a link), belongs to this process's
/// user and is not writable by group or others.
pub fn check_private_dir(dir: &Path) -> Result<(), DomainError> {
    let meta = std::fs::symlink_metadata(dir).map_err(|e| DomainError::Io {
        path: dir.to_path_buf(),
        detail: e.to_string(),
    })?;
    let unsafe_dir = |reason: String| DomainError::Unsafe {
        path: dir.to_path_buf(),
        reason,
    };
    if !meta.is_dir() {
        return Err(unsafe_dir("not a directory (a symlink?)".into()));
    }
    let uid = euid();
    if meta.uid() != uid {
        return Err(unsafe_dir(format!(
            "owned by uid {}, not by this process's uid {uid} (run as the service user, or \
             choose another ipc.root_dir)",
            meta.uid()
        )));
    }
    let mode = meta.permissions().mode() & 0o7777;
    if mode & 0o022 != 0 {
        return Err(unsafe_dir(format!(
            "mode {mode:o} lets group or others write"
        )));
    }
    Ok(())
}

/// One iceoryx2 domain: the root directory and the iceoryx2 configuration
/// derived from it (module docs).
#[derive(Debug, Clone)]
pub struct Domain {
    root_dir: PathBuf,
    prefix: String,
    config: iceoryx2::config::Config,
}

impl Domain {
    /// The domain of `root_dir` (absolute). Touches nothing:
    /// [`Domain::prepare`] creates and checks.
    pub fn new(root_dir: &Path) -> Result<Self, DomainError> {
        use iceoryx2::prelude::{FileName, SemanticString};
        let text = root_dir.to_string_lossy();
        let not_absolute = || DomainError::NotAbsolute(text.to_string());
        if !root_dir.is_absolute() || text.len() > MAX_ROOT_DIR_BYTES || text.contains('\0') {
            return Err(not_absolute());
        }
        let prefix = format!("rorag_{:016x}_", fnv1a64(text.as_bytes()));
        let mut root = root_dir.join("iceoryx2").to_string_lossy().into_owned();
        root.push('/');
        let mut config = iceoryx2::config::Config::default();
        config.global.set_root_path(
            &iceoryx2::prelude::Path::new(root.as_bytes()).map_err(|_| not_absolute())?,
        );
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|_| not_absolute())?;
        config.global.creation_timeout = CREATION_TIMEOUT;
        Ok(Self {
            root_dir: root_dir.to_path_buf(),
            prefix,
            config,
        })
    }

    /// The domain of [`DEFAULT_ROOT_DIR`].
    pub fn service_default() -> Self {
        Self::new(Path::new(DEFAULT_ROOT_DIR)).expect("the default root is absolute")
    }

    /// The root directory.
    pub fn root_dir(&self) -> &Path {
        &self.root_dir
    }

    /// iceoryx2's root path, `<root_dir>/iceoryx2`.
    pub fn iceoryx2_dir(&self) -> PathBuf {
        self.root_dir.join("iceoryx2")
    }

    /// The prefix of every shared-memory name of this domain.
    pub fn shm_prefix(&self) -> &str {
        &self.prefix
    }

    /// The iceoryx2 configuration (root path, prefix, creation timeout);
    /// pass it to `NodeBuilder::config`.
    pub fn config(&self) -> &iceoryx2::config::Config {
        &self.config
    }

    /// The instance lock file of `instance` (`/` in a prefix becomes `%`).
    pub fn lock_path(&self, instance: &str) -> PathBuf {
        self.root_dir
            .join(format!("{}.lock", instance.replace('/', "%")))
    }

    /// Creates the root directory (0700, if absent; its parent must exist)
    /// and checks the domain before iceoryx2 touches it: the root and
    /// iceoryx2's directories ours alone ([`check_private_dir`]), every
    /// shared-memory entry of the prefix in `shm_dir` ours and a regular
    /// file ([`check_shm`]). Errors name the path.
    pub fn prepare(&self, shm_dir: &Path) -> Result<(), DomainError> {
        let dir = &self.root_dir;
        if std::fs::symlink_metadata(dir).is_err() {
            match std::fs::DirBuilder::new().mode(0o700).create(dir) {
                Ok(()) => {}
                // Another party of the domain created it first: checked below.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => {
                    return Err(DomainError::Io {
                        path: dir.clone(),
                        detail: format!(
                            "cannot create it: {e} (the service's root is created by systemd, \
                             RuntimeDirectory=; tools run as the service user, or set \
                             ipc.root_dir / --root-dir to a directory of yours)"
                        ),
                    });
                }
            }
        }
        check_private_dir(dir)?;
        let iox = self.iceoryx2_dir();
        for d in [iox.clone(), iox.join("nodes"), iox.join("services")] {
            if std::fs::symlink_metadata(&d).is_ok() {
                check_private_dir(&d)?;
            }
        }
        check_shm(shm_dir, &self.prefix)
    }
}

impl Domain {
    /// Removes what the domain leaves behind once no process uses it: its
    /// shared-memory entries of this user in `shm_dir` (iceoryx2 keeps the
    /// global management segment after the last node) and the root
    /// directory's iceoryx2 files. For a domain of one run (`rorag demo`,
    /// a test): call it only when every process of the domain has exited.
    pub fn remove_leftovers(&self, shm_dir: &Path) {
        if let Ok(entries) = std::fs::read_dir(shm_dir) {
            for entry in entries.filter_map(Result::ok) {
                let ours = std::fs::symlink_metadata(entry.path())
                    .is_ok_and(|m| m.file_type().is_file() && m.uid() == euid());
                if ours
                    && entry
                        .file_name()
                        .to_string_lossy()
                        .starts_with(&self.prefix)
                {
                    let _ = std::fs::remove_file(entry.path());
                }
            }
        }
        let _ = std::fs::remove_dir_all(self.iceoryx2_dir());
    }
}

/// Checks every entry of `shm_dir` whose name starts with `prefix`: a
/// regular file of this user (else refused by name: another user planted
/// it, and `/dev/shm` is sticky, so we cannot remove it). A zero-length one
/// of ours that stays so for 100 ms (a creator killed between `shm_open`
/// and `ftruncate`; a live one sizes it within microseconds) is removed,
/// since iceoryx2 0.10 would wait on it forever.
pub fn check_shm(shm_dir: &Path, prefix: &str) -> Result<(), DomainError> {
    let entries = std::fs::read_dir(shm_dir).map_err(|e| DomainError::Io {
        path: shm_dir.to_path_buf(),
        detail: e.to_string(),
    })?;
    let uid = euid();
    let mut empty = Vec::new();
    for entry in entries.filter_map(Result::ok) {
        if !entry.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        let path = entry.path();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue; // removed meanwhile
        };
        let refuse = |reason: String| DomainError::Unsafe {
            path: path.clone(),
            reason,
        };
        if !meta.file_type().is_file() {
            return Err(refuse(
                "not a regular file (a link?) with this domain's shared-memory name".into(),
            ));
        }
        if meta.uid() != uid {
            return Err(refuse(format!(
                "shared memory of this domain created by uid {}, not by uid {uid}: another user \
                 planted it; root must remove it (no process of this domain running)",
                meta.uid()
            )));
        }
        if meta.len() == 0 {
            empty.push(path);
        }
    }
    if !empty.is_empty() {
        std::thread::sleep(Duration::from_millis(100));
        for path in empty {
            if std::fs::symlink_metadata(&path).is_ok_and(|m| m.len() == 0) {
                tracing::warn!(file = %path.display(), "removing an empty shared-memory segment of this domain (its creator died)");
                std::fs::remove_file(&path).map_err(|e| DomainError::Io {
                    path: path.clone(),
                    detail: format!("cannot remove the empty segment: {e}"),
                })?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        // Short: a root directory holds at most MAX_ROOT_DIR_BYTES.
        let d = PathBuf::from(format!("/tmp/rdu{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn the_prefix_and_root_follow_from_the_root_dir() {
        let a = Domain::new(Path::new("/run/rorag")).unwrap();
        let b = Domain::new(Path::new("/run/rorag2")).unwrap();
        assert_ne!(a.shm_prefix(), b.shm_prefix());
        assert_eq!(a.shm_prefix(), Domain::service_default().shm_prefix());
        assert!(a.shm_prefix().starts_with("rorag_") && a.shm_prefix().ends_with('_'));
        assert_eq!(
            a.config().global.root_path().to_string(),
            "/run/rorag/iceoryx2/"
        );
        assert_eq!(a.lock_path("a/b"), Path::new("/run/rorag/a%b.lock"));
        assert!(matches!(
            Domain::new(Path::new("run/rorag")),
            Err(DomainError::NotAbsolute(_))
        ));
    }

    #[test]
    fn prepare_creates_a_private_root_and_refuses_one_open_to_others() {
        let d = dir("root");
        let shm = dir("shm");
        std::fs::create_dir_all(&shm).unwrap();
        let domain = Domain::new(&d).unwrap();
        domain.prepare(&shm).unwrap();
        let mode = std::fs::metadata(&d).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700);
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o777)).unwrap();
        let err = domain.prepare(&shm).unwrap_err();
        assert!(err.to_string().contains("777"), "{err}");
        assert!(err.to_string().contains(&*d.to_string_lossy()), "{err}");
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o700)).unwrap();
        std::fs::create_dir_all(d.join("iceoryx2/services")).unwrap();
        std::fs::set_permissions(
            d.join("iceoryx2/services"),
            std::fs::Permissions::from_mode(0o777),
        )
        .unwrap();
        let err = domain.prepare(&shm).unwrap_err();
        assert!(err.to_string().contains("services"), "{err}");
        let _ = std::fs::remove_dir_all(&d);
        let _ = std::fs::remove_dir_all(&shm);
    }

    #[test]
    fn planted_links_are_refused_and_our_empty_segments_removed() {
        let shm = dir("shm-planted");
        std::fs::create_dir_all(&shm).unwrap();
        let prefix = "rorag_0123456789abcdef_";
        let empty = shm.join(format!("{prefix}x_node.0_10_0.global_mgmt"));
        std::fs::write(&empty, b"").unwrap();
        std::fs::write(shm.join("iox2_other"), b"").unwrap();
        check_shm(&shm, prefix).unwrap();
        assert!(!empty.exists(), "our empty segment is removed");
        assert!(
            shm.join("iox2_other").exists(),
            "other names are left alone"
        );
        std::os::unix::fs::symlink("/etc/passwd", shm.join(format!("{prefix}link"))).unwrap();
        let err = check_shm(&shm, prefix).unwrap_err();
        assert!(err.to_string().contains("link"), "{err}");
        let _ = std::fs::remove_dir_all(&shm);
    }
}
