//! Helpers of the damper bridge's integration tests (`tests/bridge_*.rs`)
//! and its benchmark: a fake Linux PWM sysfs tree, the bridge's config, a
//! real `rorag bridge damper` process ([`crate::daemon::Proc`]) and a
//! client that reads its status and can play the daemon on `P/command`.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rorag_protocol::services::{self as ipc, Ipc};
use rorag_protocol::{
    Command, DamperBridgeServices, DamperBridgeStatus, EVENT_COMMAND, LAYOUT_VERSION,
};

use crate::daemon::Proc;

/// The PWM period of the test configs, ns (20 kHz).
pub const PERIOD_NS: u64 = 50_000;

/// The calibration of the test configs, `(current_a, duty_ns)`: a driver
/// with a knee in its curve, so that a value that went through the table
/// differs from one scaled linearly.
pub const CALIBRATION: [(f64, u64); 3] = [(0.0, 0), (0.5, 10_000), (2.0, 50_000)];

/// The duty the calibration gives `current_a`, computed here (linear
/// between the points, rounded to the nearest ns), not by the bridge.
pub fn expected_duty_ns(current_a: f64) -> u64 {
    let k = CALIBRATION
        .windows(2)
        .position(|w| current_a <= w[1].0)
        .unwrap_or(CALIBRATION.len() - 2);
    let ((i0, d0), (i1, d1)) = (CALIBRATION[k], CALIBRATION[k + 1]);
    let duty = d0 as f64 + (current_a - i0) / (i1 - i0) * (d1 as f64 - d0 as f64);
    duty.round() as u64
}

/// A fake `/sys/class/pwm` with `pwmchip0/pwm0` exported: the files the
/// kernel creates, holding what a freshly exported channel holds (period,
/// duty 0, disabled).
pub struct FakePwm {
    /// The class directory (`sysfs_root`).
    pub root: PathBuf,
}

impl FakePwm {
    /// Creates the tree under `dir`.
    pub fn new(dir: &Path) -> FakePwm {
        let root = dir.join("sys-class-pwm");
        let chip = root.join("pwmchip0");
        let ch = chip.join("pwm0");
        std::fs::create_dir_all(&ch).expect("fake pwm tree");
        for (f, v) in [("export", ""), ("unexport", ""), ("npwm", "1\n")] {
            std::fs::write(chip.join(f), v).expect("fake chip file");
        }
        for (f, v) in [
            ("period", "0\n"),
            ("duty_cycle", "0\n"),
            ("enable", "0\n"),
            ("polarity", "normal\n"),
        ] {
            std::fs::write(ch.join(f), v).expect("fake channel file");
        }
        FakePwm { root }
    }

    /// A channel attribute's path.
    pub fn attribute(&self, name: &str) -> PathBuf {
        self.root.join("pwmchip0/pwm0").join(name)
    }

    /// The value on an attribute's first line (the bridge writes
    /// `value\n` at offset 0), if it is a number.
    pub fn read(&self, name: &str) -> Option<u64> {
        std::fs::read_to_string(self.attribute(name))
            .ok()?
            .lines()
            .next()?
            .trim()
            .parse()
            .ok()
    }

    /// The duty cycle, ns.
    pub fn duty_ns(&self) -> Option<u64> {
        self.read("duty_cycle")
    }

    /// Waits up to `timeout` for the duty cycle to read `duty_ns`; the last
    /// value read.
    pub fn wait_for_duty(&self, duty_ns: u64, timeout: Duration) -> Option<u64> {
        let until = Instant::now() + timeout;
        loop {
            let now = self.duty_ns();
            if now == Some(duty_ns) || Instant::now() > until {
                return now;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Writes the bridge's config for `instance` on `pwm`, taking `i_safe_a`,
/// `i_max_a` and the deadline from the daemon's file `daemon_config`, with
/// `extra` lines in `[bridge]` (e.g. `command_timeout_ms = 40.0\n`).
pub fn write_bridge_config(
    dir: &Path,
    instance: &str,
    daemon_config: &Path,
    pwm: &FakePwm,
    extra: &str,
) -> PathBuf {
    let path = dir.join("bridge-damper.toml");
    let points: Vec<String> = CALIBRATION
        .iter()
        .map(|(i, d)| format!("{{ current_a = {i:?}, duty_ns = {d} }}"))
        .collect();
    let text = format!(
        "[bridge]\ndaemon_config = {:?}\ninstance = {instance:?}\nstatus_interval_ms = 5.0\n{extra}\n\
         [pwm]\nsysfs_root = {:?}\nchip = 0\nchannel = 0\nperiod_ns = {PERIOD_NS}\ncalibration = [{}]\n",
        daemon_config.display().to_string(),
        pwm.root.display().to_string(),
        points.join(", ")
    );
    std::fs::write(&path, text).expect("write bridge config");
    path
}

/// Starts `rorag bridge damper --config CONFIG` and waits until its first
/// status is there (the driver was set at start, before the status).
pub fn start_bridge(config: &Path, log: PathBuf, monitor: &BridgeClient) -> Proc {
    let mut p = Proc::start(
        &[
            "bridge",
            "damper",
            "--config",
            config.to_str().expect("utf-8 path"),
        ],
        &[],
        log,
    );
    let until = Instant::now() + Duration::from_secs(10);
    while monitor.status(Duration::from_millis(10)).is_none() {
        if let Ok(Some(status)) = p.child.try_wait() {
            panic!(
                "the bridge exited early with {status}; log:\n{}",
                p.log_text()
            );
        }
        assert!(
            Instant::now() < until,
            "the bridge published no status in 10 s; log:\n{}",
            p.log_text()
        );
    }
    p
}

/// A client of the bridge's services: reads its status, and plays the
/// daemon (publishes commands and notifies `P/command/event`).
pub struct BridgeClient {
    /// The node (keep alive).
    pub node: Node<Ipc>,
    /// The services.
    pub services: DamperBridgeServices,
    status: Subscriber<Ipc, DamperBridgeStatus, ()>,
    daemon: Option<(Publisher<Ipc, Command, ()>, Notifier<Ipc>)>,
}

impl BridgeClient {
    /// Opens the bridge's services of `instance`.
    pub fn new(instance: &str) -> BridgeClient {
        let (node, _) = ipc::create_node_in("rorag-test-bridge-client", &super::daemon::domain())
            .expect("node");
        let services = DamperBridgeServices::open(&node, instance).expect("services");
        let status = ipc::subscriber(&services.status, 1024).expect("status subscriber");
        BridgeClient {
            node,
            services,
            status,
            daemon: None,
        }
    }

    /// Publishes `command` as the daemon would (creating the publisher on
    /// first use).
    pub fn publish(&mut self, command: Command) {
        if self.daemon.is_none() {
            let p = ipc::publisher(&self.services.command).expect("command publisher");
            let n = ipc::notifier(&self.services.command_event).expect("command notifier");
            self.daemon = Some((p, n));
        }
        let (p, n) = self.daemon.as_ref().expect("command publisher");
        assert!(ipc::send(p, command), "command not sent");
        ipc::notify(n, EVENT_COMMAND);
    }

    /// The newest status: every one queued is taken; waits up to `timeout`
    /// for one when none is.
    pub fn status(&self, timeout: Duration) -> Option<DamperBridgeStatus> {
        let until = Instant::now() + timeout;
        loop {
            let mut last = None;
            while let Ok(Some(s)) = self.status.receive() {
                last = Some(*s.payload());
            }
            if last.is_some() || Instant::now() > until {
                return last;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// The first status for which `pred` holds within `timeout`, else the
    /// last one seen. Every status received is looked at, in order.
    pub fn status_until(
        &self,
        timeout: Duration,
        mut pred: impl FnMut(&DamperBridgeStatus) -> bool,
    ) -> Option<DamperBridgeStatus> {
        let until = Instant::now() + timeout;
        let mut last = None;
        loop {
            while let Ok(Some(s)) = self.status.receive() {
                let s = *s.payload();
                if pred(&s) {
                    return Some(s);
                }
                last = Some(s);
            }
            if Instant::now() > until {
                return last;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// A command of the current layout at `step` asking for `current_a`.
pub fn command(step: u64, current_a: f64) -> Command {
    Command {
        layout_version: LAYOUT_VERSION,
        sequence: step,
        step,
        t_ns: rorag_protocol::clock::monotonic_ns(),
        damper_current_a: current_a,
        ..Command::default()
    }
}
