//! systemd integration: `READY=1` (after the services exist), `STATUS=`
//! lines, `WATCHDOG=1` from the loop and `STOPPING=1` arrive on a fake
//! `NOTIFY_SOCKET`; the shipped unit passes `systemd-analyze verify`.

use std::time::{Duration, Instant};

use iceoryx2::prelude::PortFactory;
use rorag_suite::daemon::{
    Client, NotifySocket, Proc, instance, send_walk, systemd_analyze_verify, write_config,
};
use rorag_suite::{repo_root, temp_dir};

#[test]
fn notifications_reach_notify_socket() {
    let dir = temp_dir("daemon-notify");
    let inst = instance("notify");
    let cfg = write_config(
        &dir,
        &inst,
        "[loop]\nstatus_interval_ms = 20.0\ndeadline_ms = 100.0\n",
    );
    let socket = NotifySocket::bind(&dir, "notify.sock");
    let mut daemon = Proc::start(
        &["run", "--config", cfg.to_str().unwrap()],
        &[socket.env(), ("WATCHDOG_USEC", "2000000")],
        dir.join("daemon.log"),
    );
    let until = Instant::now() + Duration::from_secs(10);
    let first = socket
        .next_message(until)
        .unwrap_or_else(|| panic!("no notification; log:\n{}", daemon.log_text()));
    assert_eq!(first, "READY=1\n", "READY comes first");
    // READY means the services exist: a client finds the daemon's command publisher.
    let mut client = Client::new(&inst);
    assert!(
        client
            .services
            .command
            .dynamic_config()
            .number_of_publishers()
            >= 1
    );
    assert!(
        client
            .services
            .sensor
            .dynamic_config()
            .number_of_subscribers()
            >= 1
    );

    send_walk(&mut client, 0, 100);
    let mut watchdogs = 0;
    let mut statuses = Vec::new();
    let until = Instant::now() + Duration::from_secs(3);
    while (watchdogs < 5 || !statuses.iter().any(|s: &String| s.contains("100 samples")))
        && Instant::now() < until
    {
        match socket.next_message(until) {
            Some(m) if m == "WATCHDOG=1\n" => watchdogs += 1,
            Some(m) if m.starts_with("STATUS=") => statuses.push(m),
            Some(m) => panic!("unexpected notification {m:?}"),
            None => break,
        }
    }
    assert!(
        watchdogs >= 5,
        "the loop pings the watchdog every status interval: {watchdogs}"
    );
    assert!(
        statuses
            .iter()
            .any(|s| s.contains("100 samples") && s.contains("0 rejected")),
        "STATUS lines report counters: {statuses:?}"
    );
    daemon.signal(libc::SIGTERM);
    let mut stopping = false;
    let until = Instant::now() + Duration::from_secs(5);
    while let Some(m) = socket.next_message(until) {
        if m == "STOPPING=1\n" {
            stopping = true;
            break;
        }
    }
    assert!(stopping, "STOPPING=1 on SIGTERM");
    assert!(daemon.wait(Duration::from_secs(5)).success());
}

#[test]
fn shipped_unit_passes_systemd_analyze_verify() {
    let unit = repo_root().join("packaging/systemd/rorag.service");
    let text = std::fs::read_to_string(&unit).unwrap();
    for needle in [
        "Type=notify",
        "WatchdogSec=",
        "Restart=on-failure",
        "User=rorag",
        "RemoveIPC=no",
        "LimitMEMLOCK=",
        "LimitRTPRIO=",
    ] {
        assert!(text.contains(needle), "unit has {needle}");
    }
    let Some((passed, stderr)) = systemd_analyze_verify(&text, "rorag.service") else {
        return;
    };
    assert!(
        passed && !stderr.contains("rorag.service:"),
        "systemd-analyze verify: {stderr}"
    );
}
