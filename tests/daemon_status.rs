//! `rorag status` against a real daemon: one screen with the daemon's
//! counters while it runs; a clear error, exit 1, within the timeout once
//! it is gone or when nothing serves the instance.

use std::time::{Duration, Instant};

use rorag_suite::daemon::{Client, instance, send_walk, start_daemon, write_config};
use rorag_suite::{rorag_bin, temp_dir};

fn status(args: &[&str]) -> (std::process::Output, Duration) {
    let t0 = Instant::now();
    let out = std::process::Command::new(rorag_bin())
        .arg("status")
        .args(args)
        .output()
        .expect("rorag status runs");
    (out, t0.elapsed())
}

#[test]
fn status_shows_a_running_daemon_and_says_when_none_answers() {
    let dir = temp_dir("daemon-status");
    let inst = instance("status");
    let cfg = write_config(&dir, &inst, "[loop]\nstatus_interval_ms = 50.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 300);
    client
        .status_until(Duration::from_secs(3), |s| s.samples >= 300)
        .expect("the daemon counts the samples");

    let cfg_arg = cfg.to_str().unwrap();
    let (out, _) = status(&["--config", cfg_arg]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains(&format!("`{inst}`")), "{text}");
    assert!(text.contains("samples     300 "), "{text}");
    assert!(text.contains("commands"), "{text}");
    assert!(text.contains("sensor->command p50"), "{text}");

    daemon.terminate();
    // The status service outlives the daemon while our client holds it,
    // but nothing publishes on it any more.
    let (out, took) = status(&["--config", cfg_arg, "--timeout-s", "0.5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no daemon"), "{err}");
    assert!(took <= Duration::from_secs(3), "{took:?}");
    drop(client);

    let (out, took) = status(&[
        "--instance",
        &instance("nobody-here"),
        "--root-dir",
        &rorag_suite::daemon::root_arg(),
        "--timeout-s",
        "0.5",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no daemon serves instance"), "{err}");
    assert!(took <= Duration::from_secs(3), "{took:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
