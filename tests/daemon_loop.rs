//! `rorag run` as a real process over real iceoryx2: sample in -> command
//! out, stale sensor -> safe state -> recovery, live parameter changes, the
//! status service, invalid configuration. Each test has its own instance.

use std::time::Duration;

use rorag_core::{Status, SyncMode};
use rorag_protocol::{
    ACK_APPLIED, ACK_INVALID, LAYOUT_VERSION, ParamsRequest, STATUS_SEQUENCE_GAP,
    STATUS_TIMEOUT_COMMAND, SensorSample,
};
use rorag_suite::daemon::{
    Client, GAIT_TOML, Proc, instance, send_walk, start_daemon, write_config,
};
use rorag_suite::temp_dir;

#[test]
fn every_sample_is_answered_with_its_sequence_number() {
    let dir = temp_dir("daemon-roundtrip");
    let inst = instance("roundtrip");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 100.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 1000, 300);
    let cmds = client.commands_until(Duration::from_secs(3), |c| {
        c.iter()
            .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
            .count()
            >= 300
    });
    let answers: Vec<_> = cmds
        .iter()
        .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
        .collect();
    let seqs: Vec<u64> = answers.iter().map(|c| c.sequence).collect();
    assert_eq!(
        seqs,
        (1000..1300).collect::<Vec<_>>(),
        "one command per sample, in order"
    );
    for c in &answers {
        assert_eq!(c.layout_version, LAYOUT_VERSION);
        assert!(
            c.knee_ref_deg.is_finite()
                && c.thigh_ref_deg.is_finite()
                && c.damper_current_a.is_finite()
        );
        assert_eq!(
            c.status & (Status::REJECTED | Status::SAFE_STATE),
            0,
            "status {:#x}",
            c.status
        );
        assert_eq!(c.status & STATUS_SEQUENCE_GAP, 0);
    }
    // Steps strictly increase; the timestamp is the sample's.
    assert!(
        answers
            .windows(2)
            .all(|w| w[1].step > w[0].step && w[1].t_ns > w[0].t_ns)
    );

    // The status service counts them.
    let until = std::time::Instant::now() + Duration::from_secs(2);
    let status = loop {
        let s = client
            .status(Duration::from_millis(200))
            .expect("status published");
        if s.samples >= 300 || std::time::Instant::now() > until {
            break s;
        }
    };
    assert_eq!(status.samples, 300);
    assert_eq!(status.rejected, 0);
    assert_eq!(status.sequence_lost, 0);
    assert_eq!(status.last_sequence, 1299);
    assert!(status.loop_p50_ns > 0 && status.loop_p50_ns <= status.loop_max_ns);
    daemon.terminate();
    let log = daemon.log_text();
    assert!(
        log.contains("rorag daemon stopped"),
        "clean shutdown is logged:\n{log}"
    );
}

#[test]
fn stale_sensor_gives_safe_state_then_recovers() {
    let dir = temp_dir("daemon-stale");
    let inst = instance("stale");
    let cfg = write_config(
        &dir,
        &inst,
        "[loop]\ndeadline_ms = 30.0\nstatus_interval_ms = 20.0\n[damper]\ni_safe_a = 0.7\n",
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 200);
    let before = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 199)
    });
    let last_live = before
        .iter()
        .rev()
        .find(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
        .expect("answers");
    assert_eq!(last_live.status & Status::SAFE_STATE, 0);

    // Silence: within a few deadlines, safe-state commands arrive.
    let stale = client.commands_until(Duration::from_millis(500), |c| {
        c.iter()
            .filter(|c| c.status & STATUS_TIMEOUT_COMMAND != 0)
            .count()
            >= 3
    });
    let timeouts: Vec<_> = stale
        .iter()
        .filter(|c| c.status & STATUS_TIMEOUT_COMMAND != 0)
        .collect();
    assert!(
        timeouts.len() >= 3,
        "safe-state commands repeat while the sensor is silent: {}",
        timeouts.len()
    );
    for t in &timeouts {
        assert!(
            Status(t.status).has(Status::SAFE_STATE | Status::SENSOR_STALE),
            "{:#x}",
            t.status
        );
        assert_eq!(t.damper_current_a, 0.7, "safe current is i_safe");
        assert_eq!(t.sequence, 199, "answers the last sample");
    }
    let s = client
        .status_until(Duration::from_secs(1), |s| s.sensor_stale == 1)
        .expect("status");
    assert_eq!(s.sensor_stale, 1);
    assert!(s.deadline_misses >= 1, "the transition to stale is counted");

    // Samples return: the first accepted one leaves the safe state.
    send_walk(&mut client, 5000, 50);
    let after = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 5049)
    });
    let back: Vec<_> = after
        .iter()
        .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
        .collect();
    assert!(!back.is_empty());
    assert!(
        back.iter().all(|c| c.status & Status::SAFE_STATE == 0),
        "recovered: no safe state"
    );
    assert!(
        back[0].status & STATUS_SEQUENCE_GAP != 0,
        "the jump in sequence numbers is flagged"
    );
    let s = loop {
        let s = client.status(Duration::from_millis(300)).expect("status");
        if s.last_sequence == 5049 {
            break s;
        }
    };
    assert_eq!(s.sensor_stale, 0);
    assert_eq!(s.sequence_lost, 5000 - 200);
    daemon.terminate();
}

#[test]
fn rejected_samples_are_counted_and_never_reach_the_model() {
    let dir = temp_dir("daemon-reject");
    let inst = instance("reject");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 100.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 50);
    let t = rorag_protocol::clock::monotonic_ns();
    client.send(SensorSample::new(50, t, f64::NAN, 1.0, 0));
    client.send(SensorSample::new(51, t + 1000, 500.0, 1.0, 0));
    let mut old = SensorSample::new(52, t - 1_000_000_000, 1.0, 1.0, 0);
    client.send(old);
    old.layout_version = 99;
    old.sequence = 53;
    client.send(old);
    let cmds = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 52)
    });
    for seq in 50..=52 {
        let c = cmds
            .iter()
            .find(|c| c.sequence == seq)
            .expect("rejected samples are answered");
        assert!(
            Status(c.status).has(Status::REJECTED),
            "sequence {seq}: {:#x}",
            c.status
        );
    }
    assert!(
        cmds.iter().all(|c| c.sequence != 53),
        "a foreign layout is not answered"
    );
    let s = loop {
        let s = client.status(Duration::from_millis(300)).expect("status");
        if s.samples == 54 {
            break s;
        }
    };
    assert_eq!((s.rejected, s.malformed), (3, 1));
    daemon.terminate();
}

#[test]
fn live_parameter_change_is_validated_applied_and_acknowledged() {
    let dir = temp_dir("daemon-params");
    let inst = instance("params");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 100.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 20);
    let first = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 19)
    });
    assert!(first.iter().all(|c| c.params_revision == 0));

    // Invalid: T2 > T. Refused, named, nothing changes.
    let mut gait = rorag_daemon::daemon_config::RunConfig::from_toml(GAIT_TOML)
        .unwrap()
        .core
        .gait;
    gait.stance_time_s = 3.0;
    client.request(ParamsRequest::new(7, Some(&gait), Some(SyncMode::OpenLoop)));
    let ack = client
        .ack(7, Duration::from_secs(2))
        .expect("ack of the invalid request");
    assert_eq!(ack.result, ACK_INVALID);
    assert!(
        ack.message_str().contains("stance_time_s"),
        "{}",
        ack.message_str()
    );
    assert_eq!(ack.params_revision, 0);

    // Valid: a slower gait in open-loop mode.
    gait.cycle_time_s = 1.4;
    gait.stance_time_s = 0.8;
    client.request(ParamsRequest::new(8, Some(&gait), Some(SyncMode::OpenLoop)));
    let ack = client.ack(8, Duration::from_secs(2)).expect("ack");
    assert_eq!(ack.result, ACK_APPLIED, "{}", ack.message_str());
    assert_eq!(ack.params_revision, 1);
    send_walk(&mut client, 20, 20);
    let after = client.commands_until(Duration::from_secs(2), |c| {
        c.iter().any(|c| c.sequence == 39)
    });
    let answers: Vec<_> = after
        .iter()
        .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
        .collect();
    assert!(!answers.is_empty());
    for c in answers {
        assert_eq!(c.params_revision, 1);
        assert_eq!(c.mode, SyncMode::OpenLoop.code());
        assert!(
            c.step > ack.step,
            "applied between steps, before the next sample"
        );
    }
    let s = client
        .status_until(Duration::from_secs(2), |s| {
            s.params_applied + s.params_refused == 2
        })
        .expect("status");
    assert_eq!(
        (s.params_applied, s.params_refused, s.params_revision),
        (1, 1, 1)
    );
    daemon.terminate();
}

#[test]
fn invalid_config_is_a_clear_error_with_exit_code_2() {
    let dir = temp_dir("daemon-badcfg");
    let cases = [
        (
            GAIT_TOML.replace("stance_time_s = 0.62", "stance_time_s = 1.5"),
            "stance_time_s",
        ),
        (format!("{GAIT_TOML}[loop]\ndeadline = 5\n"), "deadline"),
        (
            format!("{GAIT_TOML}[loop]\ndeadline_ms = 0.0\n"),
            "loop.deadline_ms",
        ),
        (
            format!("{GAIT_TOML}[ipc]\ninstance = \"no spaces\"\n"),
            "ipc.instance",
        ),
        ("[gait\n".to_string(), "rorag.toml"),
    ];
    for (text, needle) in cases {
        let path = dir.join("rorag.toml");
        std::fs::write(&path, &text).unwrap();
        let mut p = Proc::start(
            &["run", "--config", path.to_str().unwrap()],
            &[],
            dir.join("bad.log"),
        );
        let status = p.wait(Duration::from_secs(10));
        let log = p.log_text();
        assert_eq!(status.code(), Some(2), "config {text:?}: {log}");
        assert!(log.contains(needle), "message names `{needle}`: {log}");
    }
    let mut p = Proc::start(
        &[
            "run",
            "--config",
            dir.join("missing.toml").to_str().unwrap(),
        ],
        &[],
        dir.join("m.log"),
    );
    assert_eq!(p.wait(Duration::from_secs(10)).code(), Some(2));
}

#[test]
fn a_second_daemon_on_the_same_instance_is_refused() {
    let dir = temp_dir("daemon-second");
    let inst = instance("second");
    let cfg = write_config(&dir, &inst, "");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut second = Proc::start(
        &["run", "--config", cfg.to_str().unwrap()],
        &[],
        dir.join("second.log"),
    );
    let status = second.wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(1));
    assert!(
        second.log_text().contains("another daemon"),
        "{}",
        second.log_text()
    );
    // SIGINT (Ctrl-C) stops it as cleanly as SIGTERM.
    daemon.signal(libc::SIGINT);
    let status = daemon.wait(Duration::from_secs(5));
    assert!(status.success(), "exit after SIGINT: {status}");
    assert!(daemon.log_text().contains("rorag daemon stopped"));
}

#[test]
fn busy_poll_mode_answers_every_sample_too() {
    let dir = temp_dir("daemon-busy");
    let inst = instance("busy");
    let cfg = write_config(
        &dir,
        &inst,
        "[loop]\nwait = \"busy\"\ndeadline_ms = 100.0\n",
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 200);
    let cmds = client.commands_until(Duration::from_secs(3), |c| {
        c.iter().any(|c| c.sequence == 199)
    });
    let seqs: Vec<u64> = cmds
        .iter()
        .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
        .map(|c| c.sequence)
        .collect();
    assert_eq!(seqs, (0..200).collect::<Vec<_>>());
    // SIGTERM stops a spinning loop as well.
    daemon.terminate();
}

/// Regression: a wait of less than 1 us became SO_RCVTIMEO = 0, which means
/// "block forever"; the loop then hung in `recv` (no safe-state commands, no
/// watchdog, SIGTERM restarted the call and was lost). With a 1 ms deadline
/// and status interval such short waits happen within a second.
#[test]
fn sub_microsecond_waits_do_not_hang_the_loop() {
    let dir = temp_dir("daemon-subus");
    let inst = instance("subus");
    let cfg = write_config(
        &dir,
        &inst,
        "[loop]\ndeadline_ms = 1.0\nstatus_interval_ms = 1.0\n",
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let client = Client::new(&inst);
    let mut last_t = 0;
    for _ in 0..6 {
        std::thread::sleep(Duration::from_millis(400));
        let s = client
            .status_until(Duration::from_millis(200), |s| s.t_ns > last_t)
            .expect("status");
        assert!(
            s.t_ns > last_t,
            "the loop stopped publishing its status: hung"
        );
        last_t = s.t_ns;
    }
    daemon.terminate();
}

/// A client flooding refused parameter requests (as fast as it can) does
/// not take the samples' turn: every sample of a 1 kHz walk sent meanwhile
/// is answered, once; and two requests sent back to back (each with its
/// notification) are both acknowledged, in order.
#[test]
fn a_flood_of_refused_requests_leaves_every_sample_answered() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let dir = temp_dir("daemon-params-flood");
    let inst = instance("pflood");
    let cfg = write_config(&dir, &inst, "[loop]\ndeadline_ms = 100.0\n");
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    let stop = Arc::new(AtomicBool::new(false));
    let flooder = {
        let (stop, inst) = (stop.clone(), inst.clone());
        std::thread::spawn(move || {
            use rorag_protocol::services as ipc;
            let domain = rorag_suite::daemon::domain();
            let (node, _) = ipc::create_node_in("rorag-flood", &domain).expect("node");
            let services = rorag_protocol::Services::open(&node, &inst).expect("services");
            let publisher = ipc::publisher(&services.params).expect("publisher");
            let wake = ipc::notifier(&services.wake).expect("notifier");
            let bad = rorag_core::GaitParams {
                cycle_time_s: -1.0,
                ..Default::default()
            };
            let mut id = 1_000_000;
            while !stop.load(Ordering::Relaxed) {
                id += 1;
                ipc::send(&publisher, ParamsRequest::new(id, Some(&bad), None));
                ipc::notify(&wake, rorag_protocol::EVENT_PARAMS);
            }
        })
    };
    send_walk(&mut client, 0, 1000);
    let commands = client.commands_until(Duration::from_secs(5), |c| {
        c.iter()
            .any(|c| c.sequence == 999 && c.status & STATUS_TIMEOUT_COMMAND == 0)
    });
    stop.store(true, Ordering::Relaxed);
    flooder.join().unwrap();
    let mut answered: Vec<u64> = commands
        .iter()
        .filter(|c| c.status & STATUS_TIMEOUT_COMMAND == 0)
        .map(|c| c.sequence)
        .collect();
    let n = answered.len();
    answered.sort_unstable();
    answered.dedup();
    assert_eq!(answered.len(), n, "each sample answered once");
    assert_eq!(
        answered,
        (0..1000).collect::<Vec<_>>(),
        "every sample answered"
    );

    let gait = rorag_daemon::daemon_config::RunConfig::from_toml(GAIT_TOML)
        .unwrap()
        .core
        .gait;
    client.request(ParamsRequest::new(1, Some(&gait), None));
    client.request(ParamsRequest::new(2, Some(&gait), None));
    let first = client.ack(1, Duration::from_secs(2)).expect("ack of 1");
    let second = client.ack(2, Duration::from_secs(2)).expect("ack of 2");
    assert_eq!((first.result, second.result), (ACK_APPLIED, ACK_APPLIED));
    assert!(first.step < second.step);
    daemon.terminate();
    let _ = std::fs::remove_dir_all(&dir);
}
