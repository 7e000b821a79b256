//! `kill -9` of the simulator and of the daemon, then restart: works with no
//! manual clean-up of iceoryx2's shared memory (dead nodes are removed at
//! start-up).

use std::time::Duration;

use rorag_protocol::STATUS_TIMEOUT_COMMAND;
use rorag_suite::daemon::{Client, Proc, instance, start_daemon, write_config};
use rorag_suite::temp_dir;

fn sim(inst: &str, first: u64, log: std::path::PathBuf) -> Proc {
    Proc::start(
        &[
            "sim",
            "--root-dir",
            &rorag_suite::daemon::root_arg(),
            "--instance",
            inst,
            "--duration-s",
            "30",
            "--first-sequence",
            &first.to_string(),
        ],
        &[],
        log,
    )
}

fn answered(client: &Client, from: u64, timeout: Duration) -> bool {
    let cmds = client.commands_until(timeout, |c| {
        c.iter()
            .any(|c| c.sequence >= from + 50 && c.status & STATUS_TIMEOUT_COMMAND == 0)
    });
    cmds.iter()
        .any(|c| c.sequence >= from + 50 && c.status & STATUS_TIMEOUT_COMMAND == 0)
}

#[test]
fn kill_9_of_simulator_and_daemon_then_restart_needs_no_cleanup() {
    let dir = temp_dir("daemon-restart");
    let inst = instance("restart");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 50.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon1.log"), &inst);
    let client = Client::new(&inst);

    // Simulator killed hard, restarted: samples flow again.
    let mut s1 = sim(&inst, 0, dir.join("sim1.log"));
    assert!(
        answered(&client, 0, Duration::from_secs(5)),
        "first sim answered; {}",
        daemon.log_text()
    );
    s1.kill9();
    for round in 1..=3u64 {
        let mut s = sim(
            &inst,
            round * 1_000_000,
            dir.join(format!("sim{}.log", round + 1)),
        );
        assert!(
            answered(&client, round * 1_000_000, Duration::from_secs(5)),
            "sim restart {round} after kill -9 answered; sim log:\n{}\ndaemon log:\n{}",
            s.log_text(),
            daemon.log_text()
        );
        s.kill9();
    }

    // Daemon killed hard while the simulator runs; a new daemon takes over.
    let mut s = sim(&inst, 10_000_000, dir.join("sim-last.log"));
    assert!(answered(&client, 10_000_000, Duration::from_secs(5)));
    daemon.signal(libc::SIGKILL);
    let _ = daemon.wait(Duration::from_secs(5));
    for round in 0..2 {
        let mut d = start_daemon(
            &cfg,
            &[],
            &[],
            dir.join(format!("daemon{}.log", round + 2)),
            &inst,
        );
        let stale_ok = d.log_text();
        let now = client
            .commands()
            .iter()
            .map(|c| c.sequence)
            .max()
            .unwrap_or(10_000_000);
        assert!(
            answered(&client, now, Duration::from_secs(5)),
            "daemon restart {round} after kill -9 answers the running sim; log:\n{stale_ok}\n{}",
            d.log_text()
        );
        if round == 0 {
            d.kill9();
        } else {
            d.terminate();
        }
    }
    s.kill9();
}
