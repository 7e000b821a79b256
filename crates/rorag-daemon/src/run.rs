//! `rorag run`: the adapter around the [`ControlLoop`] value. It only waits,
//! receives, sends and records; what to send is decided by the loop value.
//!
//! One thread owns the loop. Per sample:
//! receive (iceoryx2 zero-copy) -> [`ControlLoop::on_sample`] -> publish
//! the [`rorag_protocol::Command`] -> notify `P/command/event` -> push a
//! [`Record`] to the recorder queue. No allocation, no formatting, no lock
//! of ours, no file I/O on that path (the histogram is a fixed array, the
//! queue is a pre-allocated SPSC ring).
//!
//! **Deadline** (`loop.deadline_ms`, kept by [`ControlLoop::deadline_due`]
//! and [`ControlLoop::on_deadline`]): when no *valid* sample has arrived
//! for that long, the safe-state command goes out, again every deadline
//! while the sensor stays silent. (The
//! deadline is kept by the loop, not by an iceoryx2 WaitSet deadline
//! attachment: a WaitSet deadline is reset by *any* event, also by samples
//! the core rejects, and `WaitSet::wait_and_process_once` allocates a
//! vector per wake-up in iceoryx2 0.10.)
//!
//! **Parameters** (`P/params`) are applied between two samples, after the
//! wake-up's samples and at most one per millisecond (a flood of requests
//! must not take the samples' turn), validated by the core (nothing
//! changes on error), acknowledged on `P/params/ack` and recorded, each as
//! one step, so replay applies them at the same point.
//!
//! **Shutdown**: SIGTERM/SIGINT set a flag; the loop ends within one
//! `status_interval_ms` (waits are bounded by it), the recorder drains and
//! finishes its file.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::node::Node;
use iceoryx2::prelude::PortFactory;
use rorag_core::Generator;
use rorag_protocol::DaemonStatus;
use rorag_protocol::clock::monotonic_ns;
use rorag_protocol::services::{self as ipc, Ipc, IpcError, Services};

use crate::control::ControlLoop;
use crate::daemon_config::{RunConfig, RunTables};
use crate::notify::Notifier;
use crate::recorder::{
    self, Record, RecorderHandle, RecorderSetup, RecorderSummary, RecorderThread, RecordingInfo,
};

mod serve;

use serve::{Ports, serve};

/// Why `rorag run` could not run (or stopped).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The configuration is invalid (exit code 2).
    #[error("invalid configuration: {0}")]
    Config(String),
    /// iceoryx2 could not be set up (exit code 1).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Another daemon already serves this instance (exit code 1).
    #[error(
        "another daemon already publishes `{0}`: one daemon per instance (choose another ipc.instance)"
    )]
    InstanceTaken(String),
    /// The instance lock could not be taken (another daemon holds it, or
    /// its directory is unsafe) (exit code 1).
    #[error(transparent)]
    Lock(#[from] crate::instance_lock::LockError),
    /// The iceoryx2 domain's directory or shared memory is not ours alone
    /// (exit code 1); the message names the path.
    #[error("{0}")]
    Domain(rorag_protocol::DomainError),
    /// SIGTERM/SIGINT handlers could not be installed (exit code 1).
    #[error("cannot install signal handler: {0}")]
    Signals(std::io::Error),
}

/// Everything `rorag run` needs.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The validated configuration.
    pub config: RunConfig,
    /// The configuration file's text (goes into the recording's metadata).
    pub file_text: String,
    /// Record to this file (overrides `[recorder] enabled/path`).
    pub record: Option<PathBuf>,
    /// Override of `ipc.instance`.
    pub instance: Option<String>,
    /// External stop request (the demo); SIGTERM/SIGINT also set it when
    /// `handle_signals`.
    pub stop: Arc<AtomicBool>,
    /// Install SIGTERM/SIGINT handlers that set `stop`.
    pub handle_signals: bool,
    /// Set once every service exists and the loop is about to start.
    pub ready: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    /// Options for `config`, signals handled, no overrides.
    pub fn new(config: RunConfig) -> Self {
        Self {
            config,
            file_text: String::new(),
            record: None,
            instance: None,
            stop: Arc::new(AtomicBool::new(false)),
            handle_signals: true,
            ready: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// The last status (counters and latency).
    pub status: DaemonStatus,
    /// Dead iceoryx2 nodes cleaned up at start-up.
    pub dead_nodes_cleaned: u64,
    /// The recorder's account.
    pub recorder: RecorderSummary,
}

/// Runs the daemon until `options.stop` is set (or a signal arrives).
///
/// Set-up (configuration, signals, the instance and its ports, the
/// recorder, real-time scheduling, readiness), the loop, the shutdown.
pub fn run_daemon(options: RunOptions) -> Result<RunSummary, RunError> {
    let RunOptions {
        config,
        file_text,
        record,
        instance,
        stop,
        handle_signals,
        ready,
    } = options;
    let (config, generator) = configure(config, instance, record)?;
    if handle_signals {
        crate::signals::register(&stop).map_err(RunError::Signals)?;
    }
    let d = &config.daemon;
    let claim = claim_instance(d)?;
    let mut reporting = start_recorder(&config, file_text);
    let applied = go_realtime(d);
    announce(
        &config,
        &claim.services,
        &reporting.notifier,
        &applied,
        ready.as_deref(),
    );
    let lp = serve(
        generator,
        d,
        &claim.ports,
        &mut reporting.recorder,
        &reporting.notifier,
        &stop,
    );
    Ok(shutdown(&lp, claim, reporting))
}

/// Applies the command line's overrides (`--instance`, `--record`) to the
/// file's configuration and checks the result, so that nothing is claimed
/// or created for a configuration the daemon would refuse.
fn configure(
    mut config: RunConfig,
    instance: Option<String>,
    record: Option<PathBuf>,
) -> Result<(RunConfig, Generator), RunError> {
    if let Some(i) = instance {
        config.daemon.ipc.instance = i;
    }
    if let Some(p) = record {
        config.daemon.recorder.enabled = true;
        config.daemon.recorder.path = p.to_string_lossy().into_owned();
    }
    config
        .daemon
        .check()
        .map_err(|e| RunError::Config(e.to_string()))?;
    let generator = Generator::new(&config.core).map_err(|e| RunError::Config(e.to_string()))?;
    Ok((config, generator))
}

/// The daemon's hold on its instance. The fields are in the order a failed
/// start-up drops them: the ports, the services, the node, the lock last.
struct Claim {
    ports: Ports,
    services: Services,
    node: Node<Ipc>,
    dead_nodes_cleaned: u64,
    lock: crate::instance_lock::InstanceLock,
}

/// The longest the daemon's start-up may take from the domain's check to
/// its last port, after which it gives up with the step it hangs in
/// (exit 1). The known causes of a hang are checked before iceoryx2 sees
/// them ([`rorag_protocol::Domain::prepare`]: planted or empty shared
/// memory) or bounded by iceoryx2 itself
/// ([`rorag_protocol::domain::CREATION_TIMEOUT`] for a service another
/// process never finished creating); this bounds whatever else could make
/// iceoryx2 wait. A start-up takes a few milliseconds; 2 s leaves room
/// for a machine under load.
pub const STARTUP_BOUND: std::time::Duration = std::time::Duration::from_secs(2);

/// Gives up the process (exit 1, naming the step) when start-up has not
/// finished within [`STARTUP_BOUND`]; dropping the guard ends the watch.
struct StartupWatch {
    state: Arc<(std::sync::Mutex<&'static str>, AtomicBool)>,
}

impl StartupWatch {
    fn start() -> Self {
        let state = Arc::new((
            std::sync::Mutex::new("checking the iceoryx2 domain"),
            AtomicBool::new(false),
        ));
        let watched = Arc::clone(&state);
        let spawned = std::thread::Builder::new()
            .name("rorag-startup-watch".into())
            .spawn(move || {
                let until = std::time::Instant::now() + STARTUP_BOUND;
                while std::time::Instant::now() < until {
                    if watched.1.load(Ordering::Acquire) {
                        return;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                if !watched.1.load(Ordering::Acquire) {
                    let step = *watched.0.lock().unwrap_or_else(|p| p.into_inner());
                    tracing::error!(
                        step,
                        bound_s = STARTUP_BOUND.as_secs_f64(),
                        "start-up hangs while {step}: giving up (a resource of another process in the way?)"
                    );
                    std::process::exit(1);
                }
            });
        if let Err(error) = spawned {
            tracing::warn!(%error, "cannot start the start-up watch; start-up is not bounded");
        }
        Self { state }
    }

    fn step(&self, step: &'static str) {
        *self.state.0.lock().unwrap_or_else(|p| p.into_inner()) = step;
    }
}

impl Drop for StartupWatch {
    fn drop(&mut self) {
        self.state.1.store(true, Ordering::Release);
    }
}

/// Takes the instance (the domain's check, its lock, then iceoryx2's node
/// and services) and creates the loop's ports; refuses an instance another
/// daemon serves. Everything that checks who else could touch the
/// instance's files is done here, before the first service exists, and
/// the whole of it is bounded by [`STARTUP_BOUND`].
fn claim_instance(d: &RunTables) -> Result<Claim, RunError> {
    let watch = StartupWatch::start();
    let instance = &d.ipc.instance;
    let domain = rorag_protocol::Domain::new(std::path::Path::new(&d.ipc.root_dir))
        .map_err(|e| RunError::Config(e.to_string()))?;
    // The domain's directory must be ours alone before the lock file in it
    // means anything (created 0700 if absent).
    domain
        .prepare(std::path::Path::new(ipc::SHM_DIR))
        .map_err(RunError::Domain)?;
    // One daemon per instance: the lock first, before any service exists.
    watch.step("taking the instance lock");
    let lock = crate::instance_lock::lock(&domain, instance)?;
    tracing::debug!(lock = %lock.path().display(), "instance lock held");

    // iceoryx2: node (after dead-node cleanup; its global management
    // segment made owner-only), services, ports.
    watch.step("creating the iceoryx2 node");
    let (node, dead_nodes_cleaned) = ipc::create_node_in("rorag-daemon", &domain)?;
    if dead_nodes_cleaned > 0 {
        tracing::info!(
            count = dead_nodes_cleaned,
            "removed stale resources of dead iceoryx2 nodes"
        );
    }
    watch.step("opening the services");
    let services = Services::open(&node, instance)?;
    if services.command.dynamic_config().number_of_publishers() > 0 {
        return Err(RunError::InstanceTaken(services.names.command.clone()));
    }
    watch.step("creating the ports");
    let ports = Ports {
        sensor: ipc::subscriber(&services.sensor, d.ipc.sensor_buffer_samples)?,
        wake: ipc::listener(&services.wake)?,
        command: ipc::publisher(&services.command)?,
        command_event: ipc::notifier(&services.command_event)?,
        params: ipc::subscriber(&services.params, 64)?,
        ack: ipc::publisher(&services.params_ack)?,
        status: ipc::publisher(&services.status)?,
    };
    drop(watch);
    Ok(Claim {
        ports,
        services,
        node,
        dead_nodes_cleaned,
        lock,
    })
}

/// The loop's company off the hot path: systemd notification, the
/// recorder thread with the loop's end of its queue, and the live view the
/// recorder feeds.
struct Reporting {
    notifier: Notifier,
    recorder: RecorderHandle,
    recorder_thread: RecorderThread,
    live: Option<crate::live::LiveServer>,
    live_health: Option<Arc<crate::live::LiveHealth>>,
}

/// Starts the recorder / status thread and the live view's server thread.
/// They are started before the real-time set-up ([`go_realtime`]) so that
/// they inherit neither the FIFO priority nor the pinning. Neither can fail
/// the start: a recording that cannot be written is the recorder's failed
/// state, a port in use the live view's, not the daemon's.
fn start_recorder(config: &RunConfig, file_text: String) -> Reporting {
    let notifier = Notifier::from_env();
    let core_toml = toml::to_string(&config.core).unwrap_or_default();
    let setup = RecorderSetup {
        config: config.daemon.recorder.clone(),
        info: RecordingInfo {
            core_toml,
            file_toml: file_text,
            instance: config.daemon.ipc.instance.clone(),
        },
    };
    let (feed, live) = crate::live::spawn(&config.daemon.live);
    let live_health = feed.as_ref().map(|f| f.health().clone());
    let (recorder, recorder_thread) = recorder::spawn_with_live(setup, notifier.try_clone(), feed);
    Reporting {
        notifier,
        recorder,
        recorder_thread,
        live,
        live_health,
    }
}

/// Applies `[realtime]` to the calling (control) thread and tightens its
/// timer slack, so that the deadline wakes up on time.
fn go_realtime(d: &RunTables) -> crate::realtime::Applied {
    let applied = crate::realtime::apply(&d.realtime);
    // The deadline's timer to the nanosecond: no 50 us default slack.
    if let Err(error) = crate::realtime::set_timer_slack_ns(1) {
        tracing::warn!(%error, "PR_SET_TIMERSLACK refused; the deadline may wake up to 50 us late");
    }
    applied
}

/// Tells the log, systemd and the in-process caller (`ready`) that the
/// daemon serves; warns when the status interval is too long for the
/// systemd watchdog, which is pinged once per status.
fn announce(
    config: &RunConfig,
    services: &Services,
    notifier: &Notifier,
    applied: &crate::realtime::Applied,
    ready: Option<&AtomicBool>,
) {
    let d = &config.daemon;
    let instance = &d.ipc.instance;
    tracing::info!(
        instance = %instance,
        sensor = %services.names.sensor,
        command = %services.names.command,
        deadline_ms = d.control_loop.deadline_ms,
        wait = ?d.control_loop.wait,
        mode = config.core.sync.mode.name(),
        memory_locked = applied.memory_locked,
        fifo_priority = ?applied.fifo_priority,
        "rorag daemon ready"
    );
    if let Some(usec) = notifier.watchdog_usec()
        && d.control_loop.status_interval_ms * 1e3 * 2.0 > usec as f64
    {
        tracing::warn!(
            watchdog_usec = usec,
            status_interval_ms = d.control_loop.status_interval_ms,
            "the watchdog is pinged every status interval, which is more than half of WatchdogSec: \
             systemd may restart a healthy daemon (lower loop.status_interval_ms)"
        );
    }
    notifier.ready();
    if let Some(r) = ready {
        r.store(true, Ordering::Release);
    }
    notifier.status(&format!(
        "running on `{instance}`, waiting for samples on `{}`",
        services.names.sensor
    ));
}

/// One last status, then the recorder drains and finishes its file; the
/// node and the instance lock go last.
fn shutdown(lp: &ControlLoop, claim: Claim, reporting: Reporting) -> RunSummary {
    let Reporting {
        notifier,
        recorder: mut rec,
        recorder_thread,
        live,
        live_health,
    } = reporting;
    notifier.stopping();
    let status = lp.status(monotonic_ns(), rec.report());
    ipc::send(&claim.ports.status, status);
    rec.push(Record::Status(status));
    let recorder = recorder_thread.finish();
    if let Some(live) = live {
        live.finish();
    }
    tracing::info!(
        samples = status.samples,
        rejected = status.rejected,
        deadline_misses = status.deadline_misses,
        recorder_drops = status.recorder_drops,
        loop_p50_us = status.loop_p50_ns as f64 / 1e3,
        loop_p99_us = status.loop_p99_ns as f64 / 1e3,
        loop_max_us = status.loop_max_ns as f64 / 1e3,
        files = ?recorder.files,
        live_drops = live_health.as_ref().map_or(0, |l| l.drops()),
        "rorag daemon stopped"
    );
    let Claim {
        ports,
        services,
        node,
        dead_nodes_cleaned,
        lock,
    } = claim;
    drop(node);
    drop(lock);
    drop(rec);
    drop(notifier);
    drop(ports);
    drop(services);
    RunSummary {
        status,
        dead_nodes_cleaned,
        recorder,
    }
}
