//! Helpers of the daemon integration tests (`tests/daemon_*.rs`): real
//! `rorag` processes, a real iceoryx2 client, one private instance prefix
//! per test so tests run in parallel without meeting.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rorag_protocol::Services;
use rorag_protocol::services::{self as ipc, Ipc};
use rorag_protocol::{
    Command, DaemonStatus, EVENT_PARAMS, EVENT_SAMPLE, ParamsAck, ParamsRequest, SensorSample,
};

/// The gait section every daemon test uses (a plausible wearer).
pub const GAIT_TOML: &str = "[gait]\nthigh_amplitude_deg = 40.0\nthigh_offset_deg = 10.0\nknee_stance_flexion_deg = 10.5\nknee_stance_extension_deg = 2.5\nknee_swing_flexion_deg = 36.0\ncycle_time_s = 1.1\nstance_time_s = 0.62\n";

/// The number right after the first `prefix` in a process's log (a summary
/// line such as `rorag sim`'s "published N samples"); panics, showing the
/// log, when there is none.
pub fn number_after(log: &str, prefix: &str) -> u64 {
    log.split(prefix)
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no `{prefix}N` in the log:\n{log}"))
}

/// A unique instance prefix for one test.
pub fn instance(test: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("t{}-{test}-{nanos:x}", std::process::id())
}

/// The iceoryx2 domain of the tests (`[ipc] root_dir`, `--root-dir`): one
/// directory of the test user's (0700), not the service's `/run/rorag`;
/// tests keep apart by their instance prefixes.
pub fn root_dir() -> PathBuf {
    std::env::temp_dir().join("rorag-test-ipc")
}

/// [`root_dir`] as a command-line argument (`--root-dir`).
pub fn root_arg() -> String {
    root_dir().display().to_string()
}

/// The tests' domain ([`root_dir`]).
pub fn domain() -> rorag_protocol::Domain {
    rorag_protocol::Domain::new(&root_dir()).expect("test root dir")
}

/// The `[ipc]` table of `instance` in the tests' domain (the start of a
/// config's daemon tables; `[ipc]` keys may follow).
pub fn ipc_table(instance: &str) -> String {
    format!(
        "[ipc]\ninstance = \"{instance}\"\nroot_dir = \"{}\"\n",
        root_dir().display()
    )
}

/// Writes a config with `extra` daemon sections (e.g. `[loop]\ndeadline_ms = 30.0\n`).
pub fn write_config(dir: &Path, instance: &str, extra: &str) -> PathBuf {
    let path = dir.join("rorag.toml");
    let text = format!("{GAIT_TOML}\n{}{extra}", ipc_table(instance));
    std::fs::write(&path, text).expect("write config");
    path
}

/// Makes a spawned child receive `signal` when the spawning thread dies, so
/// a killed test or benchmark leaves no process behind.
pub fn die_with_parent(cmd: &mut Process, signal: libc::c_int) {
    use std::os::unix::process::CommandExt;
    let hook = move || {
        // SAFETY: plain prctl with an integer argument.
        unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, signal as libc::c_ulong) };
        Ok(())
    };
    // SAFETY: the hook only calls prctl(2), which is async-signal-safe.
    unsafe { cmd.pre_exec(hook) };
}

/// A `rorag` child process whose stderr goes to a file (SIGTERM when the
/// thread that started it dies).
pub struct Proc {
    /// The child.
    pub child: Child,
    /// Its stderr.
    pub log: PathBuf,
}

impl Proc {
    /// Starts `rorag ARGS` with `env`.
    pub fn start(args: &[&str], env: &[(&str, &str)], log: PathBuf) -> Proc {
        let err = std::fs::File::create(&log).expect("log file");
        let mut cmd = Process::new(crate::rorag_bin());
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(err)
            .env("RORAG_LOG", "info");
        for (k, v) in env {
            cmd.env(k, v);
        }
        die_with_parent(&mut cmd, libc::SIGTERM);
        let child = cmd.spawn().expect("spawn rorag");
        Proc { child, log }
    }

    /// Whether it still runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGTERM, wait up to 5 s (SIGKILL after that); whether it exited 0.
    /// Never panics (benchmarks report instead).
    pub fn stop(&mut self) -> bool {
        if !self.running() {
            return self
                .child
                .try_wait()
                .ok()
                .flatten()
                .is_some_and(|s| s.success());
        }
        self.signal(libc::SIGTERM);
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status.success();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        false
    }

    /// Sends `signal` (e.g. `libc::SIGTERM`).
    pub fn signal(&self, signal: i32) {
        // SAFETY: plain kill(2) of our own child.
        unsafe { libc::kill(self.child.id() as i32, signal) };
    }

    /// Waits up to `timeout` for the exit; kills it after that and panics.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let until = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                return status;
            }
            if Instant::now() > until {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "rorag did not exit within {timeout:?}; log:\n{}",
                    self.log_text()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// SIGTERM, then wait for a clean exit (status 0).
    pub fn terminate(&mut self) {
        self.signal(libc::SIGTERM);
        let status = self.wait(Duration::from_secs(5));
        assert!(
            status.success(),
            "rorag exited with {status} after SIGTERM; log:\n{}",
            self.log_text()
        );
    }

    /// `kill -9`, reaped.
    pub fn kill9(&mut self) {
        self.signal(libc::SIGKILL);
        let _ = self.child.wait();
    }

    /// The stderr so far.
    pub fn log_text(&self) -> String {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(&self.log) {
            let _ = f.read_to_string(&mut s);
        }
        s
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Starts `rorag run --config CONFIG EXTRA...` and waits until it publishes
/// commands (its services exist).
pub fn start_daemon(
    config: &Path,
    extra: &[&str],
    env: &[(&str, &str)],
    log: PathBuf,
    instance: &str,
) -> Proc {
    start_daemon_in(config, extra, env, log, instance, &domain())
}

/// [`start_daemon`] of a daemon in `domain` (its config names that
/// domain's root directory).
pub fn start_daemon_in(
    config: &Path,
    extra: &[&str],
    env: &[(&str, &str)],
    log: PathBuf,
    instance: &str,
    domain: &rorag_protocol::Domain,
) -> Proc {
    let mut args = vec!["run", "--config", config.to_str().expect("utf-8 path")];
    args.extend_from_slice(extra);
    let mut p = Proc::start(&args, env, log);
    let client = Client::new_in(instance, domain);
    let until = Instant::now() + Duration::from_secs(10);
    while client
        .services
        .command
        .dynamic_config()
        .number_of_publishers()
        == 0
    {
        if let Ok(Some(status)) = p.child.try_wait() {
            panic!(
                "rorag run exited early with {status}; log:\n{}",
                p.log_text()
            );
        }
        assert!(
            Instant::now() < until,
            "daemon not ready after 10 s; log:\n{}",
            p.log_text()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    p
}

/// A client of one instance: plays the sensor, reads commands, changes parameters.
pub struct Client {
    /// The node (keep alive).
    pub node: Node<Ipc>,
    /// The services.
    pub services: Services,
    sensor: Option<(Publisher<Ipc, SensorSample, ()>, Notifier<Ipc>)>,
    commands: Subscriber<Ipc, Command, ()>,
    command_event: Listener<Ipc>,
    params: Publisher<Ipc, ParamsRequest, ()>,
    acks: Subscriber<Ipc, ParamsAck, ()>,
    status: Subscriber<Ipc, DaemonStatus, ()>,
}

impl Client {
    /// Opens every service of `instance` (creating them if the daemon is not up yet).
    pub fn new(instance: &str) -> Client {
        Self::new_in(instance, &domain())
    }

    /// [`Client::new`] in `domain`.
    pub fn new_in(instance: &str, domain: &rorag_protocol::Domain) -> Client {
        let (node, _) = ipc::create_node_in("rorag-test-client", domain).expect("node");
        let services = Services::open(&node, instance).expect("services");
        let commands = ipc::subscriber(&services.command, 4096).expect("command subscriber");
        let command_event = ipc::listener(&services.command_event).expect("listener");
        let params = ipc::publisher(&services.params).expect("params publisher");
        let acks = ipc::subscriber(&services.params_ack, 64).expect("ack subscriber");
        let status = ipc::subscriber(&services.status, 16).expect("status subscriber");
        Client {
            node,
            services,
            sensor: None,
            commands,
            command_event,
            params,
            acks,
            status,
        }
    }

    /// Sends one sensor sample (creating the sensor publisher on first use).
    pub fn send(&mut self, sample: SensorSample) {
        if self.sensor.is_none() {
            let p = ipc::publisher(&self.services.sensor).expect("sensor publisher");
            let n = ipc::notifier(&self.services.wake).expect("wake notifier");
            self.sensor = Some((p, n));
        }
        let (p, n) = self.sensor.as_ref().expect("sensor publisher");
        assert!(ipc::send(p, sample), "sample not sent");
        ipc::notify(n, EVENT_SAMPLE);
    }

    /// Sends a parameter request.
    pub fn request(&self, request: ParamsRequest) {
        assert!(ipc::send(&self.params, request), "request not sent");
        let n = ipc::notifier(&self.services.wake).expect("wake notifier");
        ipc::notify(&n, EVENT_PARAMS);
    }

    /// Every command received so far.
    pub fn commands(&self) -> Vec<Command> {
        let mut out = Vec::new();
        ipc::drain(&self.command_event);
        while let Ok(Some(s)) = self.commands.receive() {
            out.push(*s.payload());
        }
        out
    }

    /// Collects commands until `done(all)` or `timeout`.
    pub fn commands_until(
        &self,
        timeout: Duration,
        mut done: impl FnMut(&[Command]) -> bool,
    ) -> Vec<Command> {
        let until = Instant::now() + timeout;
        let mut all = Vec::new();
        loop {
            all.extend(self.commands());
            if done(&all) || Instant::now() > until {
                return all;
            }
            ipc::wait(&self.command_event, Duration::from_millis(5));
        }
    }

    /// Waits for the ack of `request_id`.
    pub fn ack(&self, request_id: u64, timeout: Duration) -> Option<ParamsAck> {
        let until = Instant::now() + timeout;
        while Instant::now() < until {
            while let Ok(Some(s)) = self.acks.receive() {
                if s.payload().request_id == request_id {
                    return Some(*s.payload());
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        None
    }

    /// The first status (newest first within each poll) for which `pred`
    /// holds, within `timeout`; else the last one seen.
    pub fn status_until(
        &self,
        timeout: Duration,
        mut pred: impl FnMut(&DaemonStatus) -> bool,
    ) -> Option<DaemonStatus> {
        let until = Instant::now() + timeout;
        let mut last = None;
        while Instant::now() < until {
            while let Ok(Some(s)) = self.status.receive() {
                last = Some(*s.payload());
            }
            if last.as_ref().is_some_and(&mut pred) {
                return last;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        last
    }

    /// The newest status received within `timeout`.
    pub fn status(&self, timeout: Duration) -> Option<DaemonStatus> {
        let until = Instant::now() + timeout;
        let mut last = None;
        while Instant::now() < until {
            while let Ok(Some(s)) = self.status.receive() {
                last = Some(*s.payload());
            }
            if last.is_some() {
                return last;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        last
    }
}

/// Sends `n` samples of a slow sine walk starting at `first_sequence`, at
/// about 1 kHz, stamped with `CLOCK_MONOTONIC`, from a sensor without a load
/// cell.
pub fn send_walk(client: &mut Client, first_sequence: u64, n: u64) {
    send_walk_with_load(client, first_sequence, n, f64::NAN);
}

/// [`send_walk`] from a sensor whose load cell reads `axial_load_n` (N) on
/// every sample.
pub fn send_walk_with_load(client: &mut Client, first_sequence: u64, n: u64, axial_load_n: f64) {
    let t0 = rorag_protocol::clock::monotonic_ns();
    for k in 0..n {
        rorag_protocol::clock::sleep_until_ns(t0 + k * 1_000_000);
        let t_s = (first_sequence + k) as f64 * 1e-3;
        let phase = 2.0 * std::f64::consts::PI * t_s / 1.1;
        let thigh = 10.0 + 20.0 * phase.cos();
        let knee = 30.0 - 30.0 * phase.cos();
        client.send(
            SensorSample::new(
                first_sequence + k,
                rorag_protocol::clock::monotonic_ns(),
                thigh,
                knee,
                0,
            )
            .with_axial_load_n(axial_load_n),
        );
    }
}

/// The Python interpreter for read-back checks: `$RORAG_PYTHON`, else `python3`.
pub fn python() -> String {
    std::env::var("RORAG_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Whether Python's `mcap` package is importable.
pub fn python_mcap() -> bool {
    Process::new(python())
        .args(["-c", "import mcap.reader"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The segment files of the one run of `stem` that `dir` holds (the
/// daemon's run naming, `rorag_record::naming`); panics, listing the
/// directory, when there is not exactly one run.
pub fn the_run(dir: &Path, stem: &str) -> Vec<PathBuf> {
    let runs = rorag_record::naming::runs_in(dir, stem);
    assert_eq!(
        runs.len(),
        1,
        "one run of `{stem}` in {}: {runs:?}",
        dir.display()
    );
    runs[0].segments.clone()
}

/// A recording's size per hour of samples, without what a file holds once
/// (header, metadata with the config, schemas: the bytes before its first
/// chunk; a few kB a file): the rate a day of recording grows at. The
/// hour is the span of `rec`'s sensor stamps.
pub fn steady_mb_per_hour(path: &Path, rec: &rorag_record::Recording) -> f64 {
    let bytes = std::fs::read(path).expect("read the recording");
    let mut at = 8;
    while at + 9 <= bytes.len() && bytes[at] != 0x06 {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes")) as usize;
    }
    let span_s = match (rec.sensor.first(), rec.sensor.last()) {
        (Some(first), Some(last)) => last.t_ns.saturating_sub(first.t_ns) as f64 * 1e-9,
        _ => 0.0,
    };
    (bytes.len().saturating_sub(at)) as f64 / span_s * 3600.0 / 1e6
}

/// A fake systemd notification socket (`$NOTIFY_SOCKET`): a non-blocking
/// datagram socket bound in a test's directory, which a daemon started
/// with [`NotifySocket::env`] sends `READY=1`, `STATUS=` ... to.
pub struct NotifySocket {
    path: PathBuf,
    socket: std::os::unix::net::UnixDatagram,
}

impl NotifySocket {
    /// Binds `dir/name`.
    pub fn bind(dir: &Path, name: &str) -> NotifySocket {
        let path = dir.join(name);
        let socket = std::os::unix::net::UnixDatagram::bind(&path).expect("bind the notify socket");
        socket
            .set_nonblocking(true)
            .expect("non-blocking notify socket");
        NotifySocket { path, socket }
    }

    /// The socket's path, as the daemon's environment gives it.
    pub fn path_str(&self) -> &str {
        self.path.to_str().expect("utf-8 socket path")
    }

    /// The environment entry that points a daemon at it.
    pub fn env(&self) -> (&'static str, &str) {
        ("NOTIFY_SOCKET", self.path_str())
    }

    /// The next notification, or `None` once `until` passes.
    pub fn next_message(&self, until: Instant) -> Option<String> {
        let mut buf = [0u8; 4096];
        while Instant::now() < until {
            match self.socket.recv(&mut buf) {
                Ok(n) => return Some(String::from_utf8_lossy(&buf[..n]).into_owned()),
                Err(_) => std::thread::sleep(Duration::from_micros(200)),
            }
        }
        None
    }

    /// Waits (at most 10 s after `spawned`) for `READY=1` from `daemon`;
    /// how long after `spawned` it came. Panics with the daemon's log when
    /// it does not.
    pub fn ready_after(&self, spawned: Instant, daemon: &Proc) -> Duration {
        let until = spawned + Duration::from_secs(10);
        while let Some(m) = self.next_message(until) {
            if m.starts_with("READY=1") {
                return spawned.elapsed();
            }
        }
        panic!("no READY=1 within 10 s; log:\n{}", daemon.log_text());
    }
}

/// Starts `rorag run --config CONFIG` with `env` and `NOTIFY_SOCKET` set to
/// `notify` (the log in `log`), and waits for its `READY=1`; the daemon
/// and how long after the spawn READY came.
pub fn start_notified(
    config: &Path,
    env: &[(&str, &str)],
    log: PathBuf,
    notify: &NotifySocket,
) -> (Proc, Duration) {
    // Built (or found current) before the spawn is timed.
    let _ = crate::rorag_bin();
    let mut all = env.to_vec();
    all.push(notify.env());
    let spawned = Instant::now();
    let daemon = Proc::start(
        &["run", "--config", config.to_str().expect("utf-8 path")],
        &all,
        log,
    );
    let ready = notify.ready_after(spawned, &daemon);
    (daemon, ready)
}

/// Pairs of daemons started together on one instance each: asserts that
/// exactly one of every pair runs and the other exits 1 naming "another
/// daemon" (within 3 s of the starts), then stops the survivors cleanly.
pub fn assert_one_of_each_pair_runs(mut pairs: Vec<(Proc, Proc)>) {
    // Let every loser fail (it exits within a second of its start).
    std::thread::sleep(Duration::from_secs(3));
    for (k, (a, b)) in pairs.iter_mut().enumerate() {
        let (ra, rb) = (a.running(), b.running());
        assert!(
            ra ^ rb,
            "pair {k}: exactly one daemon must run (a {ra}, b {rb});\na: {}\nb: {}",
            a.log_text(),
            b.log_text()
        );
        let loser = if ra { &mut *b } else { &mut *a };
        assert_eq!(loser.wait(Duration::from_secs(5)).code(), Some(1));
        assert!(
            loser.log_text().contains("another daemon"),
            "{}",
            loser.log_text()
        );
    }
    for (mut a, mut b) in pairs {
        for p in [&mut a, &mut b] {
            if p.running() {
                assert!(p.stop(), "clean stop: {}", p.log_text());
            }
        }
    }
}

/// `systemd-analyze verify` of a shipped unit's `text`, its `ExecStart`
/// pointed at the built binary (verify checks that it is executable),
/// written to a temp dir as `file_name`: whether it passed and its stderr,
/// or `None` (after a `SKIP` line) where `systemd-analyze` is not installed.
pub fn systemd_analyze_verify(text: &str, file_name: &str) -> Option<(bool, String)> {
    let available = Process::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !available {
        eprintln!("SKIP: systemd-analyze not installed; {file_name} not verified");
        return None;
    }
    let dir = crate::temp_dir(&format!("verify-{file_name}"));
    let local = dir.join(file_name);
    std::fs::write(
        &local,
        text.replace(
            "/usr/bin/rorag",
            crate::rorag_bin().to_str().expect("utf-8"),
        ),
    )
    .expect("write the unit");
    let out = Process::new("systemd-analyze")
        .arg("verify")
        .arg(&local)
        .output()
        .expect("systemd-analyze verify");
    let _ = std::fs::remove_dir_all(&dir);
    Some((
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    ))
}

/// Starts `rorag sim --root-dir <the tests' domain> --instance INSTANCE
/// ARGS...`, its log in `log`.
pub fn start_sim(instance: &str, args: &[&str], log: PathBuf) -> Proc {
    let root = root_arg();
    let mut all = vec!["sim", "--root-dir", root.as_str(), "--instance", instance];
    all.extend_from_slice(args);
    Proc::start(&all, &[], log)
}

/// Writes a config of `instance` with `extra` daemon sections into `dir`
/// and starts a daemon recording to `file` (`--record FILE`), waiting until
/// its services exist; its log in `dir/daemon.log`.
pub fn start_recording_daemon(dir: &Path, instance: &str, extra: &str, file: &Path) -> Proc {
    let cfg = write_config(dir, instance, extra);
    start_daemon(
        &cfg,
        &["--record", file.to_str().expect("utf-8 path")],
        &[],
        dir.join("daemon.log"),
        instance,
    )
}
