//! One daemon per instance, under a race and whatever the environment: an
//! exclusive `flock(2)` on `<root_dir>/<instance>.lock`, in the iceoryx2
//! domain's own directory ([`rorag_protocol::Domain`]), taken before any
//! iceoryx2 service is opened and held (by the open file) until the
//! process exits — also by `kill -9`, since the kernel drops the lock with
//! the last descriptor.
//!
//! The lock lives where the services live: two daemons that could serve
//! the same services (the same `ipc.root_dir` and so the same iceoryx2
//! domain, the same instance) always meet at the same lock file, whatever
//! their `RUNTIME_DIRECTORY`, `TMPDIR` or user; daemons of different
//! domains cannot exchange a sample, so they do not conflict (a lock in
//! `$RUNTIME_DIRECTORY` or `<temp>` would let two daemons of one domain
//! run whenever those differ). The directory belongs to this user and is
//! writable by nobody else ([`rorag_protocol::domain::check_private_dir`]),
//! so nobody else can hold, remove or replace the lock file.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

use rorag_protocol::Domain;

/// Why the lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it: a daemon already serves this instance.
    #[error("another daemon already serves instance `{instance}` (lock {path} is held)")]
    Held {
        /// The instance prefix.
        instance: String,
        /// The lock file.
        path: PathBuf,
    },
    /// The lock directory is unsafe (owner or mode).
    #[error("{path}: {reason}; refusing to use it")]
    Unsafe {
        /// The directory.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The directory or file could not be created or locked.
    #[error("{path}: {source}")]
    Io {
        /// The directory or file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// The held lock; dropping it (or exiting) releases it.
#[derive(Debug)]
pub struct InstanceLock {
    _file: File,
    path: PathBuf,
}

impl InstanceLock {
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Checks that `dir` belongs to this user and is not writable by others.
pub fn check_private_dir(dir: &Path) -> Result<(), LockError> {
    rorag_protocol::domain::check_private_dir(dir).map_err(|e| LockError::Unsafe {
        path: dir.to_path_buf(),
        reason: match e {
            rorag_protocol::DomainError::Unsafe { reason, .. } => reason,
            other => other.to_string(),
        },
    })
}

/// Takes the exclusive lock of `instance` in `domain`'s root directory.
pub fn lock(domain: &Domain, instance: &str) -> Result<InstanceLock, LockError> {
    lock_in(domain.root_dir(), instance)
}

/// Takes the exclusive lock of `instance` in `dir` (created 0700 if absent).
pub fn lock_in(dir: &Path, instance: &str) -> Result<InstanceLock, LockError> {
    if !dir.exists() {
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(dir)
            .map_err(|source| LockError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
    }
    check_private_dir(dir)?;
    // Instance prefixes may contain '/': one flat file name per instance.
    let path = dir.join(format!("{}.lock", instance.replace('/', "%")));
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(&path)
        .map_err(|source| LockError::Io {
            path: path.clone(),
            source,
        })?;
    // SAFETY: a valid, open descriptor owned by `file`.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if rc != 0 {
        let err = std::io::Error::last_os_error();
        return Err(if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
            LockError::Held {
                instance: instance.to_string(),
                path,
            }
        } else {
            LockError::Io { path, source: err }
        });
    }
    Ok(InstanceLock { _file: file, path })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rorag-lock-unit-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_second_lock_on_the_same_instance_is_refused_until_the_first_is_dropped() {
        let d = dir("twice");
        let first = lock_in(&d, "a/b").unwrap();
        assert!(first.path().ends_with("a%b.lock"));
        assert!(matches!(lock_in(&d, "a/b"), Err(LockError::Held { .. })));
        assert!(
            lock_in(&d, "other").is_ok(),
            "other instances are independent"
        );
        drop(first);
        assert!(lock_in(&d, "a/b").is_ok());
        let mode = std::fs::metadata(&d).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_directory_writable_by_others_is_refused() {
        let d = dir("open");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o777)).unwrap();
        let err = lock_in(&d, "x").unwrap_err();
        assert!(matches!(err, LockError::Unsafe { .. }), "{err}");
        assert!(err.to_string().contains("777"), "{err}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
