//! Access control (docs/PROTOCOL.md, threat model): iceoryx2 creates the
//! daemon's shared memory, sockets and service files owner-only, so a
//! process of another user cannot publish sensor samples or parameter
//! requests to it. Runs when the test runs as root (it starts the
//! intruder as `nobody` with `setpriv`); skipped otherwise.

use std::process::Command as Process;
use std::time::Duration;

use rorag_suite::daemon::{Client, instance, start_daemon, write_config};
use rorag_suite::{rorag_bin, temp_dir};

fn as_nobody(args: &[&str]) -> Option<std::process::Output> {
    Process::new("setpriv")
        .args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"])
        .arg(rorag_bin())
        .args(args)
        .output()
        .ok()
}

#[test]
fn another_user_cannot_publish_samples_to_the_daemon() {
    // SAFETY: plain getter.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIP: needs root to start a process as another user");
        return;
    }
    match as_nobody(&["--version"]) {
        Some(o) if o.status.success() => {}
        _ => {
            eprintln!(
                "SKIP: setpriv missing or `nobody` cannot execute {}",
                rorag_bin().display()
            );
            return;
        }
    }
    let dir = temp_dir("daemon-access");
    let inst = instance("access");
    let cfg = write_config(
        &dir,
        &inst,
        "[loop]\ndeadline_ms = 100.0\nstatus_interval_ms = 20.0\n",
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let client = Client::new(&inst);

    let out = as_nobody(&[
        "sim",
        "--root-dir",
        &rorag_suite::daemon::root_arg(),
        "--instance",
        &inst,
        "--duration-s",
        "0.5",
        "--wait-for-daemon-s",
        "0.2",
    ])
    .expect("setpriv runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "a foreign user's simulator must fail: {stderr}"
    );
    assert_eq!(out.status.code(), Some(1), "{stderr}");

    std::thread::sleep(Duration::from_millis(100));
    let status = client.status(Duration::from_secs(1)).expect("status");
    assert_eq!(
        status.samples, 0,
        "no sample of the foreign user reached the daemon"
    );
    assert!(
        client
            .commands()
            .iter()
            .all(|c| c.status & rorag_protocol::STATUS_TIMEOUT_COMMAND != 0)
    );
    daemon.terminate();
}

/// The entries under `dir` (recursively) whose inode changed at or after
/// `since_s` (ctime, seconds) and whose name starts with `prefix`.
fn changed_since(
    dir: &std::path::Path,
    since_s: i64,
    prefix: &str,
    out: &mut Vec<std::path::PathBuf>,
) {
    use std::os::unix::fs::MetadataExt;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.filter_map(Result::ok) {
        let path = e.path();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        let named = e.file_name().to_string_lossy().starts_with(prefix);
        if named && meta.ctime() >= since_s {
            out.push(path.clone());
        }
        if meta.is_dir() {
            changed_since(&path, since_s, "", out);
        }
    }
}

/// Iceoryx2 0.10 `fchmod`s its global management segment
/// (`/dev/shm/<prefix><hash>_node.<version>.global_mgmt`, the node counter) to 0666
/// whatever the umask; the daemon makes it owner-only at start-up. Every
/// entry the daemon created or changed in `/dev/shm` (its domain's prefix)
/// and under its root directory, and the global segment itself, is
/// then not writable by group or others.
#[test]
fn the_daemons_shared_memory_and_iceoryx2_files_are_not_writable_by_group_or_others() {
    use std::os::unix::fs::MetadataExt;
    let since_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("clock")
        .as_secs() as i64
        - 1;
    let dir = temp_dir("daemon-shm-modes");
    let inst = instance("shmmodes");
    let cfg = write_config(&dir, &inst, "[loop]\nstatus_interval_ms = 20.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let client = Client::new(&inst);
    client
        .status(Duration::from_secs(2))
        .expect("the daemon runs");

    let shm = std::path::Path::new(rorag_protocol::services::SHM_DIR);
    let prefix = rorag_suite::daemon::domain().shm_prefix().to_string();
    let global = rorag_protocol::services::global_segment_files(shm, &prefix);
    assert!(
        !global.is_empty(),
        "iceoryx2's global segment is in {}",
        shm.display()
    );
    let mut entries = global.clone();
    changed_since(shm, since_s, &prefix, &mut entries);
    let root = rorag_suite::daemon::root_dir();
    changed_since(&root, since_s, "", &mut entries);
    assert!(
        entries.len() > global.len(),
        "the daemon's own entries: {entries:?}"
    );
    let open: Vec<String> = entries
        .iter()
        .filter_map(|p| {
            let mode = std::fs::symlink_metadata(p).ok()?.mode();
            (mode & 0o022 != 0).then(|| format!("{} {:o}", p.display(), mode & 0o7777))
        })
        .collect();
    daemon.terminate();
    assert!(open.is_empty(), "group/other-writable: {open:#?}");
}
