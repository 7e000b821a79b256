//! A Python iceoryx2 client written from docs/PROTOCOL.md alone
//! (`docs/protocol_client.py`) talks to a real `rorag run`: samples in,
//! commands out with their sequence numbers, a live parameter change
//! acknowledged and in force, the status counters. Needs Python's
//! `iceoryx2==0.10.0`; skipped (loudly) without it unless
//! `RORAG_REQUIRE_PYTHON_IOX2` is set.

use std::time::Duration;

use rorag_suite::daemon::{instance, python, start_daemon, write_config};
use rorag_suite::{repo_root, temp_dir};

#[test]
fn python_client_from_the_protocol_document_works() {
    let has_iox2 = std::process::Command::new(python())
        .args(["-c", "import iceoryx2"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_iox2 {
        if std::env::var_os("RORAG_REQUIRE_PYTHON_IOX2").is_some() {
            panic!(
                "Python iceoryx2 required (RORAG_REQUIRE_PYTHON_IOX2) but not importable by {}",
                python()
            );
        }
        eprintln!(
            "SKIP: Python iceoryx2 not importable by {} (pip install iceoryx2==0.10.0)",
            python()
        );
        return;
    }
    let dir = temp_dir("daemon-python");
    let inst = instance("python");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 100.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let script = repo_root().join("docs/protocol_client.py");
    let mut child = std::process::Command::new(python())
        .arg(&script)
        .args([inst.as_str(), "300"])
        .arg(rorag_suite::daemon::root_arg())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let until = std::time::Instant::now() + Duration::from_secs(30);
    while child.try_wait().unwrap().is_none() {
        assert!(std::time::Instant::now() < until, "python client hangs");
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "python client failed:\n{stdout}\n{}\ndaemon:\n{}",
        String::from_utf8_lossy(&out.stderr),
        daemon.log_text()
    );
    assert_eq!(stdout.matches(": ok").count(), 4, "{stdout}");
    daemon.terminate();
}
