//! The iceoryx2 variants: this process is the sensor, a real `rorag run`
//! (started through the test support's [`Proc`]) answers.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rorag_daemon::daemon_config::RunConfig;
use rorag_protocol::Services;
use rorag_protocol::services::{self as ipc, Ipc};
use rorag_protocol::{Command, DaemonStatus, EVENT_SAMPLE, STATUS_TIMEOUT_COMMAND, SensorSample};
use rorag_suite::daemon::Proc;

use crate::{Link, Settings, Stats, Variant, measure};

/// The config file of the answering side (daemon and UDP child alike).
pub(crate) fn write_config(
    dir: &Path,
    instance: &str,
    wait: &str,
    settings: &Settings,
) -> Result<PathBuf, String> {
    let mut text = format!(
        "{}\n{}[loop]\nwait = \"{wait}\"\n",
        rorag_suite::daemon::GAIT_TOML,
        rorag_suite::daemon::ipc_table(instance)
    );
    text.push_str("[realtime]\n");
    if let Some(cpu) = settings.answer_cpu {
        text.push_str(&format!("cpu_affinity = [{cpu}]\n"));
    }
    if settings.fifo_priority > 0 {
        text.push_str(&format!(
            "lock_memory = true\nfifo_priority = {}\n",
            settings.fifo_priority
        ));
    }
    RunConfig::from_toml(&text).map_err(|e| format!("bench config: {e}"))?;
    let path = dir.join("rorag.toml");
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// The sensor's iceoryx2 ports. Fields drop in order: ports, services, node.
pub(crate) struct IceoryxLink {
    sensor: Publisher<Ipc, SensorSample, ()>,
    wake: Notifier<Ipc>,
    pub(crate) commands: Subscriber<Ipc, Command, ()>,
    command_event: Listener<Ipc>,
    status: Subscriber<Ipc, DaemonStatus, ()>,
    services: Services,
    _node: Node<Ipc>,
    busy: bool,
}

impl IceoryxLink {
    pub(crate) fn open(instance: &str, busy: bool) -> Result<Self, String> {
        let e = |e: ipc::IpcError| e.to_string();
        let (node, _) =
            ipc::create_node_in("rorag-loop-latency", &rorag_suite::daemon::domain()).map_err(e)?;
        let services = Services::open(&node, instance).map_err(e)?;
        Ok(Self {
            sensor: ipc::publisher(&services.sensor).map_err(e)?,
            wake: ipc::notifier(&services.wake).map_err(e)?,
            commands: ipc::subscriber(&services.command, 64).map_err(e)?,
            command_event: ipc::listener(&services.command_event).map_err(e)?,
            status: ipc::subscriber(&services.status, 16).map_err(e)?,
            services,
            _node: node,
            busy,
        })
    }

    /// Publishers of `P/command` (1 once the daemon is up).
    pub(crate) fn command_publishers(&self) -> usize {
        self.services
            .command
            .dynamic_config()
            .number_of_publishers()
    }

    /// Sleeps on `P/command/event` for at most `timeout`.
    pub(crate) fn wait_command(&self, timeout: Duration) {
        ipc::wait(&self.command_event, timeout);
    }

    /// The newest `P/status` received.
    pub(crate) fn last_status(&self) -> Option<DaemonStatus> {
        let mut last = None;
        while let Ok(Some(s)) = self.status.receive() {
            last = Some(*s.payload());
        }
        last
    }

    /// Whether `command` answers `sequence` (not a deadline command).
    fn matches(command: &Command, sequence: u64) -> bool {
        command.sequence == sequence && command.status & STATUS_TIMEOUT_COMMAND == 0
    }
}

impl Link for IceoryxLink {
    fn publish(&mut self, sample: &SensorSample) {
        ipc::send(&self.sensor, *sample);
        if !self.busy {
            ipc::notify(&self.wake, EVENT_SAMPLE);
        }
    }

    fn answer(&mut self, sequence: u64, until_ns: u64) -> Option<u64> {
        loop {
            while let Ok(Some(c)) = self.commands.receive() {
                if Self::matches(c.payload(), sequence) {
                    return Some(rorag_protocol::clock::monotonic_ns());
                }
            }
            let now = rorag_protocol::clock::monotonic_ns();
            if now >= until_ns {
                return None;
            }
            if self.busy {
                core::hint::spin_loop();
            } else {
                ipc::wait(&self.command_event, Duration::from_nanos(until_ns - now));
            }
        }
    }

    fn idle(&mut self) {
        if self.busy {
            // The daemon notifies after every command; nobody waits here.
            ipc::drain(&self.command_event);
        }
    }
}

/// Starts `rorag run --config CONFIG` (log in `tmp`) and waits until it
/// publishes on `P/command` (10 s at most).
pub(crate) fn start_daemon(link: &IceoryxLink, config: &Path, tmp: &Path) -> Result<Proc, String> {
    let config = config.to_string_lossy().into_owned();
    let mut daemon = Proc::start(
        &["run", "--config", &config],
        &[("RORAG_LOG", "warn")],
        tmp.join("rorag.log"),
    );
    let until = Instant::now() + Duration::from_secs(10);
    while link.command_publishers() == 0 {
        if !daemon.running() || Instant::now() > until {
            daemon.stop();
            return Err(format!(
                "rorag run did not come up; log:\n{}",
                daemon.log_text()
            ));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(daemon)
}

/// Measures the real daemon in `wait` mode (`"busy"` or `"event"`).
pub(crate) fn run_iceoryx2(
    variant: Variant,
    walk: &[(f64, f64)],
    settings: &Settings,
) -> Result<Stats, String> {
    let tmp = rorag_suite::temp_dir(&format!("loop-latency-{}", variant.key()));
    let instance = rorag_suite::daemon::instance(variant.key());
    let wait = if variant.busy() { "busy" } else { "event" };
    let config = write_config(&tmp, &instance, wait, settings)?;
    // Ports first, so the daemon's first commands already find a subscriber.
    let mut link = IceoryxLink::open(&instance, variant.busy())?;
    let mut daemon = start_daemon(&link, &config, &tmp)?;
    let stats = measure(&mut link, walk, settings);
    // The daemon's view, from a status published after the last sample
    // (every 100 ms; read before it stops: its samples go with it).
    std::thread::sleep(Duration::from_millis(250));
    let status = link.last_status();
    let alive = daemon.running();
    let clean = daemon.stop();
    let mut stats = stats?;
    stats.daemon = status;
    if !alive || !clean {
        return Err(format!(
            "rorag run {}; log:\n{}",
            if alive {
                "did not stop cleanly"
            } else {
                "died during the run"
            },
            daemon.log_text()
        ));
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(stats)
}
