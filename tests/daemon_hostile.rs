//! Every way an unprivileged local user can try to stop the daemon's start
//! (docs/FAULTS.md, "Start-up against another local user"): the daemon
//! still starts, or exits 1 at once with an error that names what is in
//! the way. Steps that need a second user run as `nobody` (`setpriv`)
//! when the test runs as root, and are skipped visibly otherwise. Each
//! test that plants something uses a private iceoryx2 domain (its own
//! short root directory), so the tests running beside it never meet it.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command as Process;
use std::time::{Duration, Instant};

use rorag_protocol::Domain;
use rorag_suite::daemon::{
    Client, GAIT_TOML, Proc, assert_one_of_each_pair_runs, instance, root_arg, send_walk,
    start_daemon, start_daemon_in, write_config,
};
use rorag_suite::{rorag_bin, temp_dir};

const NOBODY: u32 = 65534;

fn is_root() -> bool {
    // SAFETY: plain getter.
    unsafe { libc::geteuid() == 0 }
}

/// `rorag ARGS` as `nobody`, if this test may and can start one.
fn as_nobody(args: &[&str]) -> Option<std::process::Output> {
    if !is_root() {
        return None;
    }
    Process::new("setpriv")
        .args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"])
        .arg(rorag_bin())
        .args(args)
        .output()
        .ok()
}

/// Whether steps as another user can run here; says why not.
fn second_user_available() -> bool {
    match as_nobody(&["--version"]) {
        Some(o) if o.status.success() => true,
        _ => {
            eprintln!(
                "SKIP (second-user steps): needs root, setpriv and `nobody` able to execute {}",
                rorag_bin().display()
            );
            false
        }
    }
}

/// A fresh, short root directory for a private domain (not created).
fn private_root(tag: &str) -> PathBuf {
    let p = PathBuf::from(format!("/tmp/rh{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    p
}

/// Removes a private domain: its root directory and its shared memory
/// (every process of it has exited).
fn remove_domain(root: &Path) {
    if let Ok(d) = Domain::new(root) {
        d.remove_leftovers(Path::new("/dev/shm"));
        // Those of `nobody` too (the test runs as root then).
        for e in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            if e.file_name().to_string_lossy().starts_with(d.shm_prefix()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(root);
}

/// A config of `instance` in the domain of `root`.
fn config_in(dir: &Path, instance: &str, root: &Path) -> PathBuf {
    let path = dir.join("rorag.toml");
    let text = format!(
        "{GAIT_TOML}\n[ipc]\ninstance = \"{instance}\"\nroot_dir = \"{}\"\n",
        root.display()
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// Starts `rorag run --config CONFIG` and waits for its exit (at most
/// 10 s); the exit code, its log and how long it took.
fn run_expecting_exit(config: &Path, log: PathBuf) -> (Option<i32>, String, Duration) {
    rorag_bin(); // built (if need be) before the clock starts
    let t0 = Instant::now();
    let mut p = Proc::start(&["run", "--config", config.to_str().unwrap()], &[], log);
    let status = p.wait(Duration::from_secs(10));
    (status.code(), p.log_text(), t0.elapsed())
}

/// The file iceoryx2 0.10 keeps its node counter in, for `domain`.
fn global_segment(domain: &Domain) -> PathBuf {
    // <prefix><sha1 of the storage type, base64url>_node.<version>.global_mgmt,
    // as `rorag_protocol::services::global_segment_files` reads it.
    Path::new("/dev/shm").join(format!(
        "{}9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt",
        domain.shm_prefix()
    ))
}

/// Regression: another user's `/tmp/iceoryx2` or `/tmp/rorag-0` made the
/// daemon exit 1. It reads neither `/tmp` nor `$RUNTIME_DIRECTORY` now:
/// both (here under `TMPDIR`, where a temp-dir lookup would find them),
/// and a `RUNTIME_DIRECTORY` open to everyone, are not in its way.
#[test]
fn foreign_tmp_directories_and_runtime_directory_do_not_stop_the_start() {
    let dir = temp_dir("hostile-tmp");
    let tmp = dir.join("tmp");
    // SAFETY: plain getter.
    let uid = unsafe { libc::geteuid() };
    for d in [
        tmp.join("iceoryx2/services"),
        tmp.join(format!("rorag-{uid}")),
        dir.join("runtime"),
    ] {
        std::fs::create_dir_all(&d).unwrap();
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o777)).unwrap();
        if is_root() {
            std::os::unix::fs::chown(&d, Some(NOBODY), Some(NOBODY)).unwrap();
        }
    }
    let inst = instance("foreigntmp");
    let cfg = write_config(&dir, &inst, "[loop]\nstatus_interval_ms = 20.0\n");
    let runtime = dir.join("runtime");
    let env = [
        ("TMPDIR", tmp.to_str().unwrap()),
        ("RUNTIME_DIRECTORY", runtime.to_str().unwrap()),
    ];
    let mut daemon = start_daemon(&cfg, &[], &env, dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 50);
    let status = client
        .status_until(Duration::from_secs(3), |s| s.samples >= 50)
        .expect("a status");
    assert_eq!(status.samples, 50, "{}", daemon.log_text());
    daemon.terminate();
    let _ = std::fs::remove_dir_all(&dir);
}

/// A root directory open to others, or another user's, is refused by
/// name before anything is created in it.
#[test]
fn a_root_dir_open_to_others_or_of_another_user_is_refused_by_name_at_once() {
    let dir = temp_dir("hostile-root");
    let root = private_root("open");
    std::fs::create_dir_all(&root).unwrap();
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
    let cfg = config_in(&dir, &instance("openroot"), &root);
    let (code, log, took) = run_expecting_exit(&cfg, dir.join("open.log"));
    eprintln!("open root dir refused after {took:?}");
    assert_eq!(code, Some(1), "{log}");
    assert!(
        log.contains(&*root.to_string_lossy()) && log.contains("777"),
        "{log}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert!(!root.join("iceoryx2").exists(), "nothing created in it");
    if is_root() {
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o700)).unwrap();
        std::os::unix::fs::chown(&root, Some(NOBODY), Some(NOBODY)).unwrap();
        let (code, log, _) = run_expecting_exit(&cfg, dir.join("foreign.log"));
        assert_eq!(code, Some(1), "{log}");
        assert!(log.contains("owned by uid 65534"), "{log}");
    } else {
        eprintln!("SKIP (another user's root dir): needs root to chown");
    }
    remove_domain(&root);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The tester's hang: an empty, world-writable file under the name of the
/// domain's iceoryx2 management segment in `/dev/shm` (iceoryx2 0.10
/// waits on a zero-length segment forever). Another user's (as root:
/// chowned to `nobody`; otherwise a planted link, which any user can make)
/// is refused at once, naming the file; it is never opened.
#[test]
fn planted_shared_memory_is_refused_by_name_at_once() {
    let dir = temp_dir("hostile-shm");
    let root = private_root("shm");
    let domain = Domain::new(&root).unwrap();
    let planted = global_segment(&domain);
    let _ = std::fs::remove_file(&planted);
    if is_root() {
        std::fs::write(&planted, b"").unwrap();
        std::fs::set_permissions(&planted, std::fs::Permissions::from_mode(0o666)).unwrap();
        std::os::unix::fs::chown(&planted, Some(NOBODY), Some(NOBODY)).unwrap();
    } else {
        std::os::unix::fs::symlink("/dev/null", &planted).unwrap();
    }
    let cfg = config_in(&dir, &instance("planted"), &root);
    let (code, log, took) = run_expecting_exit(&cfg, dir.join("daemon.log"));
    let _ = std::fs::remove_file(&planted);
    eprintln!("planted segment refused after {took:?}");
    assert_eq!(code, Some(1), "{log}");
    assert!(
        log.contains(&*planted.to_string_lossy()),
        "names the file: {log}"
    );
    assert!(
        !log.contains("start-up hangs"),
        "refused by the check: {log}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    remove_domain(&root);
    let _ = std::fs::remove_dir_all(&dir);
}

/// An empty segment of the daemon's own user under that name (its creator
/// was killed between `shm_open` and `ftruncate`) is removed, and the
/// daemon starts.
#[test]
fn an_empty_segment_of_our_own_is_removed_and_the_daemon_starts() {
    let dir = temp_dir("hostile-empty");
    let root = private_root("empty");
    let domain = Domain::new(&root).unwrap();
    let empty = global_segment(&domain);
    let _ = std::fs::remove_file(&empty);
    std::fs::write(&empty, b"").unwrap();
    let inst = instance("emptyseg");
    let cfg = config_in(&dir, &inst, &root);
    let mut daemon = start_daemon_in(&cfg, &[], &[], dir.join("daemon.log"), &inst, &domain);
    let len = std::fs::metadata(&empty).map_or(0, |m| m.len());
    assert!(len > 0, "a live segment replaced the empty one");
    daemon.terminate();
    remove_domain(&root);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A management segment of our own that its creator never finished (the
/// right size, its version still 0) fails the node after iceoryx2's
/// creation timeout (500 ms): the error names the segment, exit 1.
#[test]
fn a_damaged_segment_of_our_own_is_named_after_the_creation_timeout() {
    let dir = temp_dir("hostile-damaged");
    let root = private_root("damaged");
    let domain = Domain::new(&root).unwrap();
    let damaged = global_segment(&domain);
    let _ = std::fs::remove_file(&damaged);
    std::fs::write(&damaged, [0u8; 64]).unwrap();
    std::fs::set_permissions(&damaged, std::fs::Permissions::from_mode(0o600)).unwrap();
    let cfg = config_in(&dir, &instance("damaged"), &root);
    let (code, log, took) = run_expecting_exit(&cfg, dir.join("daemon.log"));
    eprintln!("damaged segment named after {took:?}");
    let _ = std::fs::remove_file(&damaged);
    assert_eq!(code, Some(1), "{log}");
    assert!(
        log.contains(&*damaged.to_string_lossy()),
        "names the file: {log}"
    );
    assert!(
        !log.contains("start-up hangs"),
        "iceoryx2's timeout, not the bound: {log}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    remove_domain(&root);
    let _ = std::fs::remove_dir_all(&dir);
}

/// An iceoryx2 program started first by another user, or by root, leaves
/// nothing in the service's way: a tool refuses a root directory that is
/// not its user's and creates nothing; in a directory of its own it makes
/// a domain of its own.
#[test]
fn iceoryx2_programs_run_first_by_another_user_or_root_do_not_stop_the_start() {
    if !second_user_available() {
        return;
    }
    let dir = temp_dir("hostile-first");
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();

    // Another user first: in our domain (refused) and in one of its own.
    let ours = private_root("ours");
    let theirs = private_root("theirs");
    std::fs::create_dir_all(&theirs).unwrap();
    std::os::unix::fs::chown(&theirs, Some(NOBODY), Some(NOBODY)).unwrap();
    let ours_domain = Domain::new(&ours).unwrap();
    std::fs::create_dir_all(&ours).unwrap();
    std::fs::set_permissions(&ours, std::fs::Permissions::from_mode(0o700)).unwrap();
    let inst = instance("first");
    for root in [&ours, &theirs] {
        let out = as_nobody(&[
            "sim",
            "--root-dir",
            root.to_str().unwrap(),
            "--instance",
            &inst,
            "--duration-s",
            "0.3",
            "--wait-for-daemon-s",
            "0.1",
        ])
        .expect("setpriv runs");
        if root == &ours {
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{err}");
        }
    }
    let cfg = config_in(&dir, &inst, &ours);
    let mut daemon = start_daemon_in(&cfg, &[], &[], dir.join("daemon.log"), &inst, &ours_domain);
    daemon.terminate();

    // Root first, in the domain of the service user (here `nobody`).
    let service = private_root("svc");
    std::fs::create_dir_all(&service).unwrap();
    std::fs::set_permissions(&service, std::fs::Permissions::from_mode(0o700)).unwrap();
    std::os::unix::fs::chown(&service, Some(NOBODY), Some(NOBODY)).unwrap();
    let svc_domain = Domain::new(&service).unwrap();
    let out = Process::new(rorag_bin())
        .args(["sim", "--root-dir", service.to_str().unwrap()])
        .args(["--instance", &inst, "--duration-s", "0.3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "root's tool refuses: {err}");
    assert!(err.contains("owned by uid 65534"), "{err}");
    assert!(!service.join("iceoryx2").exists(), "root created nothing");
    let root_made_shm = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(Result::ok)
        .any(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(svc_domain.shm_prefix())
        });
    assert!(
        !root_made_shm,
        "root created no shared memory of the domain"
    );
    let cfg = config_in(&dir, &inst, &service);
    let log = dir.join("nobody-daemon.log");
    let err_file = std::fs::File::create(&log).unwrap();
    let mut nobody_daemon = Process::new("setpriv")
        .args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"])
        .arg(rorag_bin())
        .args(["run", "--config", cfg.to_str().unwrap()])
        .env("RORAG_LOG", "info")
        .stderr(err_file)
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(10);
    let mut ready = false;
    while Instant::now() < until && !ready {
        ready = std::fs::read_to_string(&log).is_ok_and(|t| t.contains("rorag daemon ready"));
        assert!(
            nobody_daemon.try_wait().unwrap().is_none(),
            "the service user's daemon exited: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: plain kill(2) of our own child.
    unsafe { libc::kill(nobody_daemon.id() as i32, libc::SIGTERM) };
    let status = nobody_daemon.wait().unwrap();
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(ready, "the service user's daemon starts: {text}");
    assert!(status.success(), "{text}");
    for d in [&ours, &theirs, &service] {
        remove_domain(d);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two daemons on one instance whose `RUNTIME_DIRECTORY` (and `TMPDIR`)
/// differ, started together: the lock is in the domain's root, so
/// exactly one of each of 10 pairs runs.
#[test]
fn two_daemons_with_different_runtime_directories_on_one_instance_one_runs() {
    let dir = temp_dir("hostile-pairs");
    let mut pairs = Vec::new();
    for k in 0..10 {
        let inst = instance(&format!("rtpair{k}"));
        let pair_dir = dir.join(format!("pair{k}"));
        let mut env_dirs = Vec::new();
        for side in ["a", "b"] {
            let d = pair_dir.join(side);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o700)).unwrap();
            env_dirs.push(d.to_string_lossy().into_owned());
        }
        let cfg = write_config(&pair_dir, &inst, "");
        let cfg_s = cfg.to_string_lossy().into_owned();
        let start = |side: usize| {
            Proc::start(
                &["run", "--config", &cfg_s],
                &[
                    ("RUNTIME_DIRECTORY", env_dirs[side].as_str()),
                    ("TMPDIR", env_dirs[side].as_str()),
                ],
                dir.join(format!("{k}{side}.log")),
            )
        };
        pairs.push((start(0), start(1)));
    }
    assert_one_of_each_pair_runs(pairs);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A second sensor on a running instance is refused (the sensor service
/// admits one publisher) and says so; every sample is answered once.
#[test]
fn a_second_sensor_is_refused_and_reported() {
    let dir = temp_dir("hostile-second-sensor");
    let inst = instance("twosensors");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 50.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let client = Client::new(&inst);
    let root = root_arg();
    let sim = |first: &str, seconds: &str, log: &str| {
        Proc::start(
            &[
                "sim",
                "--root-dir",
                &root,
                "--instance",
                &inst,
                "--duration-s",
                seconds,
                "--first-sequence",
                first,
            ],
            &[],
            dir.join(log),
        )
    };
    let mut first = sim("0", "2", "sim1.log");
    let answered = client.commands_until(Duration::from_secs(5), |c| {
        c.iter()
            .any(|c| c.status & rorag_protocol::STATUS_TIMEOUT_COMMAND == 0)
    });
    assert!(!answered.is_empty(), "{}", first.log_text());
    let mut second = sim("1000000", "1", "sim2.log");
    let status = second.wait(Duration::from_secs(10));
    let text = second.log_text();
    assert_eq!(status.code(), Some(1), "{text}");
    assert!(text.contains("another sensor already publishes"), "{text}");
    let _ = first.wait(Duration::from_secs(10));
    let mut all = answered;
    all.extend(client.commands());
    let answers: Vec<u64> = all
        .iter()
        .filter(|c| c.status & rorag_protocol::STATUS_TIMEOUT_COMMAND == 0)
        .map(|c| c.sequence)
        .collect();
    assert!(
        answers.iter().all(|&s| s < 1_000_000),
        "no sample of the second sensor answered"
    );
    let mut unique = answers.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), answers.len(), "every sample answered once");
    daemon.terminate();
    let _ = std::fs::remove_dir_all(&dir);
}
