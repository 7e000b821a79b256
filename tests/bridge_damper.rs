//! `rorag bridge damper` as a real process over real iceoryx2, on a fake
//! Linux PWM sysfs tree: the daemon's commands reach the duty cycle through
//! the calibration table, and whenever the bridge cannot follow them (its
//! start, a stopped or killed daemon, SIGTERM, a driver that fails) the
//! duty is the one of `i_safe_a` (1.0 A: the daemon's default
//! `damper.i_safe_a`, taken from its file), never 0 A. The test itself
//! plays the daemon where it needs commands of its choosing.

use std::time::{Duration, Instant};

use rorag_protocol::{
    BRIDGE_FOLLOWING, BRIDGE_STARTING, BRIDGE_STOPPED, BRIDGE_TIMED_OUT, Command, LAYOUT_VERSION,
};
use rorag_suite::bridge::{
    BridgeClient, FakePwm, PERIOD_NS, command, expected_duty_ns, start_bridge, write_bridge_config,
};
use rorag_suite::daemon::{
    Client, Proc, instance, root_arg, send_walk, start_daemon, systemd_analyze_verify, write_config,
};
use rorag_suite::temp_dir;

/// The daemon's default `damper.i_safe_a`, A.
const I_SAFE_A: f64 = 1.0;
/// The default timeout: the daemon's 20 ms deadline + two 200 Hz periods.
const TIMEOUT_MS: f64 = 30.0;

/// One test's world: a temp dir, the daemon's config (not necessarily a
/// running daemon), the fake PWM tree, the bridge's config and a client.
struct World {
    dir: std::path::PathBuf,
    inst: String,
    daemon_config: std::path::PathBuf,
    pwm: FakePwm,
    bridge_config: std::path::PathBuf,
    client: BridgeClient,
}

impl World {
    fn new(name: &str, extra_bridge: &str) -> World {
        let dir = temp_dir(&format!("bridge-{name}"));
        let inst = instance(name);
        let daemon_config = write_config(&dir, &inst, "");
        let pwm = FakePwm::new(&dir);
        let bridge_config = write_bridge_config(&dir, &inst, &daemon_config, &pwm, extra_bridge);
        let client = BridgeClient::new(&inst);
        World {
            dir,
            inst,
            daemon_config,
            pwm,
            bridge_config,
            client,
        }
    }

    fn bridge(&self) -> Proc {
        start_bridge(
            &self.bridge_config,
            self.dir.join("bridge.log"),
            &self.client,
        )
    }

    /// Publishes `current_a` as the daemon would at 200 Hz (steps from
    /// `*step`) until the duty reads `duty_ns` or 2 s pass; the duty last
    /// read.
    fn drive(&mut self, step: &mut u64, current_a: f64, duty_ns: u64) -> Option<u64> {
        let until = Instant::now() + Duration::from_secs(2);
        loop {
            *step += 1;
            self.client.publish(command(*step, current_a));
            let seen = self.pwm.wait_for_duty(duty_ns, Duration::from_millis(5));
            if seen == Some(duty_ns) || Instant::now() > until {
                return seen;
            }
        }
    }
}

impl Drop for World {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

fn safe_duty() -> u64 {
    expected_duty_ns(I_SAFE_A)
}

#[test]
fn before_any_command_the_driver_holds_i_safe_a_and_the_channel_is_enabled() {
    let w = World::new("start", "");
    assert_eq!(w.pwm.duty_ns(), Some(0), "a fresh channel: 0 A, released");
    let mut bridge = w.bridge();
    let status = w.client.status(Duration::from_secs(2)).expect("status");
    assert_eq!(w.pwm.duty_ns(), Some(safe_duty()), "{}", bridge.log_text());
    assert_eq!(w.pwm.read("period"), Some(PERIOD_NS));
    assert_eq!(w.pwm.read("enable"), Some(1));
    assert_eq!(status.state, BRIDGE_STARTING);
    assert_eq!(status.current_a, I_SAFE_A);
    assert_eq!(status.output, safe_duty());
    assert_eq!(status.driver_ok, 1);
    // Silent for several timeouts: still starting, still held, no timeout counted.
    std::thread::sleep(Duration::from_millis(200));
    let status = w.client.status(Duration::from_secs(1)).expect("status");
    assert_eq!((status.state, status.timeouts), (BRIDGE_STARTING, 0));
    assert_eq!(w.pwm.duty_ns(), Some(safe_duty()));
    bridge.terminate();
}

#[test]
fn commands_reach_the_duty_cycle_through_the_calibration_table() {
    let mut w = World::new("table", "");
    let mut bridge = w.bridge();
    let mut step = 0;
    for current_a in [0.0, 0.25, 0.5, 0.8, 1.25, 1.9, 2.0, 0.1] {
        let want = expected_duty_ns(current_a);
        let seen = w.drive(&mut step, current_a, want);
        assert_eq!(
            seen,
            Some(want),
            "{current_a} A; log:\n{}",
            bridge.log_text()
        );
    }
    // The table's knee: 0.8 A is 18 us of duty, not 20 us (linear 0-2 A).
    assert_eq!(expected_duty_ns(0.8), 18_000);
    let status = w
        .client
        .status_until(Duration::from_secs(1), |s| s.last_step == step)
        .expect("status");
    assert_eq!(status.state, BRIDGE_FOLLOWING);
    assert_eq!(
        (status.current_a, status.output),
        (0.1, expected_duty_ns(0.1))
    );
    assert_eq!(
        status.refused_sequence + status.refused_layout + status.refused_current,
        0
    );
    bridge.terminate();
}

#[test]
fn the_daemons_commands_flow_to_the_duty_cycle() {
    let w = World::new("chain", "");
    let mut daemon = start_daemon(
        &w.daemon_config,
        &[],
        &[],
        w.dir.join("daemon.log"),
        &w.inst,
    );
    let mut bridge = w.bridge();
    // The sensor (and a command reader) in a thread of its own: iceoryx2
    // ports stay on the thread that made them.
    let inst = w.inst.clone();
    let sensor = std::thread::spawn(move || {
        let mut sensor = Client::new(&inst);
        let mut commands = Vec::new();
        // In parts, reading the commands between them (its buffer holds 1024).
        for part in 0..6 {
            send_walk(&mut sensor, part * 500, 500);
            commands.extend(sensor.commands());
        }
        std::thread::sleep(Duration::from_millis(50));
        commands.extend(sensor.commands());
        commands
    });
    let mut statuses = Vec::new();
    while !sensor.is_finished() {
        if let Some(st) = w.client.status(Duration::from_millis(5))
            && st.state == BRIDGE_FOLLOWING
        {
            statuses.push(st);
        }
    }
    let commands = sensor.join().expect("sensor thread");
    assert!(commands.len() >= 2900, "{} commands", commands.len());
    // Every status while following: the current the daemon sent at that
    // step, and the duty the table gives it.
    let by_step: std::collections::HashMap<u64, f64> = commands
        .iter()
        .map(|c| (c.step, c.damper_current_a))
        .collect();
    assert!(statuses.len() > 100, "{} statuses", statuses.len());
    let mut distinct = std::collections::BTreeSet::new();
    for st in &statuses {
        let Some(&current) = by_step.get(&st.last_step) else {
            continue;
        };
        assert_eq!(st.current_a, current, "step {}", st.last_step);
        assert_eq!(
            st.output,
            expected_duty_ns(current),
            "step {}",
            st.last_step
        );
        distinct.insert(st.output);
    }
    assert!(distinct.len() > 5, "the current varied: {distinct:?}");
    let last = w.client.status(Duration::from_secs(1)).expect("status");
    // Most were written (a bridge held up skips to the newest, and beyond
    // its buffer of 16 the oldest are overwritten).
    assert!(last.applied + last.superseded >= 2000, "{last:?}");
    assert_eq!(
        last.refused_sequence + last.refused_layout + last.refused_current,
        0,
        "{last:?}"
    );
    // The sensor stopped: the daemon's own safe command (i_safe_a) is followed.
    assert_eq!(
        w.pwm.wait_for_duty(safe_duty(), Duration::from_secs(1)),
        Some(safe_duty())
    );
    bridge.terminate();
    daemon.terminate();
}

/// `rorag sim` walking into a daemon, the bridge following; the daemon is
/// stopped (SIGSTOP), resumed, then killed (SIGKILL). Each time the duty is
/// `i_safe_a`'s, stamped by the bridge one timeout after the last valid
/// command (its `timeout_after_ns`, printed: the figure of the report).
#[test]
fn a_stopped_or_killed_daemon_leaves_the_knee_at_i_safe_a_after_the_timeout() {
    let w = World::new("silent", "");
    let mut daemon = start_daemon(
        &w.daemon_config,
        &[],
        &[],
        w.dir.join("daemon.log"),
        &w.inst,
    );
    let mut bridge = w.bridge();
    let mut sim = Proc::start(
        &[
            "sim",
            "--root-dir",
            &root_arg(),
            "--instance",
            &w.inst,
            "--duration-s",
            "60",
        ],
        &[],
        w.dir.join("sim.log"),
    );
    let timeout_ns = (TIMEOUT_MS * 1e6) as u64;
    for (round, signal) in [libc::SIGSTOP, libc::SIGKILL].into_iter().enumerate() {
        // Walking: the daemon's current moves away from i_safe_a.
        let walking = w.client.status_until(Duration::from_secs(10), |s| {
            s.state == BRIDGE_FOLLOWING && s.current_a != I_SAFE_A
        });
        assert!(
            walking.is_some_and(|s| s.state == BRIDGE_FOLLOWING && s.current_a != I_SAFE_A),
            "round {round}: following a walking daemon: {walking:?}\nbridge:\n{}\ndaemon:\n{}",
            bridge.log_text(),
            daemon.log_text()
        );
        let before = w.client.status(Duration::from_secs(1)).expect("status");
        daemon.signal(signal);
        // A loaded machine can delay even a healthy daemon past the timeout
        // (the bridge then holds i_safe_a until its next command); the last
        // timeout of a daemon that cannot send is the one after its last
        // command, and it lasts.
        std::thread::sleep(Duration::from_millis(300));
        let held = w.client.status(Duration::from_secs(1)).expect("status");
        assert!(held.timeouts > before.timeouts, "round {round}: {held:?}");
        assert_eq!(held.state, BRIDGE_TIMED_OUT, "round {round}: {held:?}");
        assert_eq!(held.current_a, I_SAFE_A, "round {round}");
        assert_eq!(w.pwm.duty_ns(), Some(safe_duty()), "round {round}");
        let after_ns = held.timeout_after_ns;
        eprintln!(
            "{}: i_safe_a written {:.3} ms after the last command (timeout {TIMEOUT_MS} ms)",
            if signal == libc::SIGSTOP {
                "SIGSTOP"
            } else {
                "SIGKILL"
            },
            after_ns as f64 / 1e6
        );
        assert!(
            after_ns >= timeout_ns,
            "never before the timeout: {after_ns} ns"
        );
        // Timing goal (timeout + 2 ms) is the benchmark's; here: on the
        // timeout, not at some later tick.
        assert!(after_ns <= timeout_ns + 25_000_000, "{after_ns} ns");
        assert_eq!(held.safe_since_ns, held.last_command_ns + after_ns);
        if signal == libc::SIGSTOP {
            // Held while stopped (re-asserted every timeout), followed again after SIGCONT.
            std::thread::sleep(Duration::from_millis(300));
            assert_eq!(w.pwm.duty_ns(), Some(safe_duty()));
            let st = w.client.status(Duration::from_secs(1)).expect("status");
            assert_eq!((st.state, st.timeouts), (BRIDGE_TIMED_OUT, held.timeouts));
            daemon.signal(libc::SIGCONT);
        } else {
            daemon.kill9();
        }
    }
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        w.pwm.duty_ns(),
        Some(safe_duty()),
        "still held with the daemon gone"
    );
    bridge.terminate();
    let _ = sim.stop();
}

#[test]
fn sigterm_leaves_the_knee_at_i_safe_a() {
    let mut w = World::new("sigterm", "");
    let mut bridge = w.bridge();
    let mut step = 0;
    assert_eq!(w.drive(&mut step, 2.0, PERIOD_NS), Some(PERIOD_NS));
    bridge.terminate();
    assert_eq!(w.pwm.duty_ns(), Some(safe_duty()));
    assert_eq!(
        w.pwm.read("enable"),
        Some(1),
        "never disabled: 0 A would release the knee"
    );
    let last = w
        .client
        .status_until(Duration::from_secs(1), |s| s.state == BRIDGE_STOPPED)
        .expect("status");
    assert_eq!((last.state, last.current_a), (BRIDGE_STOPPED, I_SAFE_A));
}

#[test]
fn a_driver_that_cannot_write_is_retried_and_reported_until_it_writes_again() {
    let mut w = World::new("driver", "");
    let mut bridge = w.bridge();
    let mut step = 0;
    assert_eq!(w.drive(&mut step, 0.5, 10_000), Some(10_000));
    // The attribute replaced by a directory: every open for writing fails
    // (EISDIR), for root too.
    let duty = w.pwm.attribute("duty_cycle");
    std::fs::remove_file(&duty).unwrap();
    std::fs::create_dir(&duty).unwrap();
    for _ in 0..20 {
        step += 1;
        w.client.publish(command(step, 1.5));
        std::thread::sleep(Duration::from_millis(5));
    }
    let failing = w
        .client
        .status_until(Duration::from_secs(1), |s| s.driver_errors >= 20)
        .expect("status");
    assert_eq!(failing.driver_ok, 0, "{failing:?}");
    assert_eq!(failing.driver_last_errno, libc::EISDIR);
    assert!(
        failing.driver_errors >= 20,
        "each command retried: {failing:?}"
    );
    assert_eq!(failing.current_a, 0.5, "the last current the driver took");
    assert!(
        bridge.log_text().contains("driver write failed"),
        "{}",
        bridge.log_text()
    );
    assert!(bridge.running());
    // The attribute back (0 A in it): the next command writes again.
    std::fs::remove_dir(&duty).unwrap();
    std::fs::write(&duty, "0\n").unwrap();
    let want = expected_duty_ns(1.5);
    assert_eq!(w.drive(&mut step, 1.5, want), Some(want));
    let ok = w
        .client
        .status_until(Duration::from_secs(1), |s| {
            s.driver_ok == 1 && s.current_a == 1.5
        })
        .expect("status");
    assert_eq!((ok.driver_ok, ok.output), (1, want));
    // Silent now: the timeout's i_safe_a is written too.
    assert_eq!(
        w.pwm.wait_for_duty(safe_duty(), Duration::from_secs(1)),
        Some(safe_duty())
    );
    bridge.terminate();
}

#[test]
fn a_failing_driver_at_start_is_retried_every_timeout_until_it_holds_i_safe_a() {
    let w = World::new("driver-start", "");
    let duty = w.pwm.attribute("duty_cycle");
    std::fs::remove_file(&duty).unwrap();
    std::fs::create_dir(&duty).unwrap();
    let mut bridge = w.bridge();
    std::thread::sleep(Duration::from_millis(200));
    let st = w.client.status(Duration::from_secs(1)).expect("status");
    assert_eq!((st.state, st.driver_ok), (BRIDGE_STARTING, 0), "{st:?}");
    assert!(st.driver_errors >= 3, "retried every 30 ms: {st:?}");
    std::fs::remove_dir(&duty).unwrap();
    std::fs::write(&duty, "0\n").unwrap();
    assert_eq!(
        w.pwm.wait_for_duty(safe_duty(), Duration::from_secs(1)),
        Some(safe_duty())
    );
    bridge.terminate();
}

#[test]
fn refused_commands_are_counted_not_applied_and_do_not_hold_off_the_timeout() {
    let mut w = World::new("refused", "");
    let mut bridge = w.bridge();
    let mut step = 100;
    assert_eq!(w.drive(&mut step, 0.5, 10_000), Some(10_000));
    let before = w
        .client
        .status_until(Duration::from_secs(1), |s| s.last_step == step)
        .expect("status");
    let foreign = Command {
        layout_version: LAYOUT_VERSION + 1,
        ..command(step + 1, 2.0)
    };
    let bad: Vec<(Command, &str)> = vec![
        (command(step, 2.0), "sequence"),     // repeats
        (command(step - 5, 2.0), "sequence"), // goes back
        (foreign, "layout"),
        (command(step + 1, 2.5), "current"),
        (command(step + 1, -0.1), "current"),
        (command(step + 1, f64::NAN), "current"),
    ];
    // Refused commands only, for 100 ms (over three timeouts), a round at a
    // time (each taken before the next, so none is lost to a full buffer).
    let refused = |s: &rorag_protocol::DamperBridgeStatus| {
        s.refused_sequence + s.refused_layout + s.refused_current
    };
    let t0 = Instant::now();
    let mut rounds = 0u64;
    while t0.elapsed() < Duration::from_millis(100) {
        for (c, _) in &bad {
            w.client.publish(*c);
        }
        rounds += 1;
        let want = refused(&before) + 6 * rounds;
        let st = w
            .client
            .status_until(Duration::from_secs(2), |s| refused(s) >= want)
            .expect("status");
        assert_eq!(refused(&st), want, "round {rounds}: {st:?}");
        assert_ne!(w.pwm.duty_ns(), Some(PERIOD_NS), "2 A never applied");
        std::thread::sleep(Duration::from_millis(5));
    }
    // The timeout ran from the last valid command through the refusals.
    let st = w
        .client
        .status_until(Duration::from_secs(1), |s| s.state == BRIDGE_TIMED_OUT)
        .expect("status");
    assert_eq!(
        st.refused_sequence - before.refused_sequence,
        2 * rounds,
        "{st:?}"
    );
    assert_eq!(st.refused_layout - before.refused_layout, rounds, "{st:?}");
    assert_eq!(
        st.refused_current - before.refused_current,
        3 * rounds,
        "{st:?}"
    );
    assert_eq!(
        st.last_step, step,
        "the last valid command is still the last"
    );
    assert_eq!(st.state, BRIDGE_TIMED_OUT, "{st:?}");
    assert_eq!(st.timeouts, before.timeouts + 1, "{st:?}");
    assert!(st.timeout_after_ns >= (TIMEOUT_MS * 1e6) as u64, "{st:?}");
    assert_eq!(st.current_a, I_SAFE_A);
    assert_eq!(w.pwm.duty_ns(), Some(safe_duty()));
    assert!(
        bridge.log_text().contains("command refused"),
        "{}",
        bridge.log_text()
    );
    bridge.terminate();
}

#[test]
fn a_refused_config_names_file_line_and_key_and_exits_2_before_touching_the_driver() {
    let w = World::new("badconfig", "");
    let text = std::fs::read_to_string(&w.bridge_config).unwrap();
    // `status_interval_ms` is line 4 of the written file.
    std::fs::write(
        &w.bridge_config,
        text.replace("status_interval_ms = 5.0", "status_interval_ms = 0.0"),
    )
    .unwrap();
    let mut p = Proc::start(
        &[
            "bridge",
            "damper",
            "--config",
            w.bridge_config.to_str().unwrap(),
        ],
        &[],
        w.dir.join("bad.log"),
    );
    let status = p.wait(Duration::from_secs(10));
    assert_eq!(status.code(), Some(2), "{}", p.log_text());
    let shown = format!(
        "{}:4:1: invalid `bridge.status_interval_ms`",
        w.bridge_config.display()
    );
    assert!(p.log_text().contains(&shown), "{}", p.log_text());
    assert_eq!(w.pwm.duty_ns(), Some(0), "nothing written");
}

#[test]
fn prepare_for_hands_the_channel_to_the_user_and_writes_no_value() {
    use std::os::unix::fs::MetadataExt;
    // SAFETY: geteuid(2) cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIP: giving files to another user needs root");
        return;
    }
    let w = World::new("prepare", "");
    let cfg = w.bridge_config.to_str().unwrap();
    let mut p = Proc::start(
        &[
            "bridge",
            "damper",
            "--config",
            cfg,
            "--prepare-for",
            "nobody",
        ],
        &[],
        w.dir.join("prepare.log"),
    );
    assert!(
        p.wait(Duration::from_secs(10)).success(),
        "{}",
        p.log_text()
    );
    for f in ["period", "duty_cycle", "enable"] {
        let m = std::fs::metadata(w.pwm.attribute(f)).unwrap();
        assert_eq!(m.uid(), 65534, "{f} belongs to nobody");
    }
    assert_eq!(w.pwm.read("enable"), Some(0), "prepared, not driven");
    let mut p = Proc::start(
        &[
            "bridge",
            "damper",
            "--config",
            cfg,
            "--prepare-for",
            "no-such-user-x",
        ],
        &[],
        w.dir.join("prepare2.log"),
    );
    assert_eq!(
        p.wait(Duration::from_secs(10)).code(),
        Some(2),
        "{}",
        p.log_text()
    );
}

#[test]
fn the_shipped_unit_runs_as_the_daemons_user_before_it_and_passes_systemd_analyze() {
    let root = rorag_suite::repo_root();
    let text = std::fs::read_to_string(root.join("packaging/systemd/rorag-bridge-damper.service"))
        .unwrap();
    let daemon = std::fs::read_to_string(root.join("packaging/systemd/rorag.service")).unwrap();
    for needle in [
        "User=rorag",
        "Group=rorag",
        "RemoveIPC=no",
        "UMask=0077",
        "PrivateTmp=yes",
        "RuntimeDirectory=rorag",
        "RuntimeDirectoryMode=0700",
        "RuntimeDirectoryPreserve=yes",
    ] {
        assert!(text.contains(needle), "bridge unit has {needle}");
        assert!(
            daemon.contains(needle),
            "daemon unit has {needle}: the same user and IPC"
        );
    }
    assert!(
        text.contains("Before=rorag.service"),
        "up before the daemon, down after it"
    );
    let directive = |d: &str| text.lines().any(|l| l.starts_with(d));
    for d in ["PartOf=", "BindsTo=", "Requires="] {
        assert!(
            !directive(d),
            "{d}: a daemon restart must leave the bridge running"
        );
    }
    assert!(
        !directive("ProtectKernelTunables=yes"),
        "/sys stays writable for the PWM"
    );
    let Some((passed, stderr)) = systemd_analyze_verify(&text, "rorag-bridge-damper.service")
    else {
        return;
    };
    // The unit it is ordered before is not installed here.
    let problems: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.contains("rorag.service") && !l.trim().is_empty())
        .collect();
    assert!(
        passed && problems.is_empty(),
        "systemd-analyze verify: {stderr}"
    );
}
