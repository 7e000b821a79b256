//! iceoryx2 plumbing shared by the daemon, the simulator and clients: one
//! place that opens (or creates) every service with the same settings, so
//! whichever process comes first, the others can open it.
//!
//! Service capacities are fixed constants (not configuration): iceoryx2
//! refuses to open an existing service whose capacities are smaller than the
//! opener asks for, so every party must ask for the same.

use core::time::Duration;

/// The iceoryx2 crate this contract is built on (pinned 0.10), for clients
/// and tests that need more than the helpers here.
pub use ::iceoryx2;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

pub use crate::domain::{Domain, SHM_DIR};
use crate::names::ServiceNames;
use crate::payload::{
    Command, DaemonStatus, DamperBridgeStatus, ImuBridgeStatus, ParamsAck, ParamsRequest,
    SensorSample,
};

/// Publishers a sensor service admits: one. A second sensor's samples
/// would interleave with the first's (two walks in one stream, only the
/// sequence-gap flags showing it), so iceoryx2 refuses its publisher
/// (`ExceedsMaxSupportedPublishers`). A sensor restarting after `kill -9`
/// is not a second one: [`create_node_in`] removes the dead node's
/// publisher before the new one is created.
pub const SENSOR_MAX_PUBLISHERS: usize = 1;
/// Subscribers of every publish-subscribe service (daemon, recorders, tests, tools).
pub const MAX_SUBSCRIBERS: usize = 8;
/// Largest subscriber buffer any party may ask for, samples.
pub const MAX_BUFFER: usize = 1024;
/// Notifiers of an event service.
pub const MAX_NOTIFIERS: usize = 16;
/// Listeners of an event service.
pub const MAX_LISTENERS: usize = 16;
/// Nodes that may use one service.
pub const MAX_NODES: usize = 32;

/// An IPC failure: what was being done, on which service or port, and
/// iceoryx2's own error.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what}{}: {detail}", name_part(.name))]
pub struct IpcError {
    /// The step that failed (`"cannot create subscriber"`, ...).
    pub what: &'static str,
    /// The service or node name involved, if any.
    pub name: Option<String>,
    /// iceoryx2's error, as it prints it.
    pub detail: String,
}

fn name_part(name: &Option<String>) -> String {
    name.as_ref().map(|n| format!(" `{n}`")).unwrap_or_default()
}

impl IpcError {
    /// An error of step `what` on `name`.
    pub fn new(what: &'static str, name: Option<&str>, detail: impl core::fmt::Debug) -> Self {
        Self {
            what,
            name: name.map(str::to_string),
            detail: format!("{detail:?}"),
        }
    }
}

fn ipc_err<E: core::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> IpcError {
    move |e| IpcError::new(what, None, e)
}

/// The iceoryx2 service flavour used throughout (inter-process, single-threaded ports).
pub type Ipc = ipc::Service;

/// A publish-subscribe service of `T`.
pub type PubSub<T> = PubSubFactory<Ipc, T, ()>;
/// An event service.
pub type Event = EventFactory<Ipc>;

/// Creates a node named `name` in the service's domain
/// ([`crate::domain::DEFAULT_ROOT_DIR`]); see [`create_node_in`].
pub fn create_node(name: &str) -> Result<(Node<Ipc>, u64), IpcError> {
    create_node_in(name, &Domain::service_default())
}

/// Creates a node named `name` in `domain`, after checking the domain
/// ([`Domain::prepare`]: the root directory ours alone, no planted
/// shared memory), with iceoryx2's own signal handling off (the caller
/// installs its own SIGTERM/SIGINT handling), then removes the stale
/// resources of dead nodes (left behind by `kill -9`) and makes the
/// domain's global management segment owner-only
/// ([`secure_global_segment`]). Returns the node and the number of dead
/// nodes cleaned.
pub fn create_node_in(name: &str, domain: &Domain) -> Result<(Node<Ipc>, u64), IpcError> {
    quiet_iceoryx2();
    let shm = std::path::Path::new(SHM_DIR);
    domain.prepare(shm).map_err(|e| IpcError {
        what: "iceoryx2 domain refused",
        name: None,
        detail: e.to_string(),
    })?;
    let node_name = NodeName::new(name).map_err(ipc_err("invalid node name"))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(domain.config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| {
            let mut error = IpcError::new(
                "cannot create iceoryx2 node",
                Some(&domain.root_dir().display().to_string()),
                e,
            );
            // The node counter lives in the domain's management segment: a
            // damaged one (a creator that died before it finished it)
            // fails every node after iceoryx2's creation timeout. Name it.
            let segments = global_segment_files(shm, domain.shm_prefix());
            if !segments.is_empty() {
                let names: Vec<String> = segments.iter().map(|p| p.display().to_string()).collect();
                error.detail = format!(
                    "{}; the domain's management segment {} may be damaged: remove it while no \
                     process of the domain runs",
                    error.detail,
                    names.join(", ")
                );
            }
            error
        })?;
    secure_global_segment(shm, domain.shm_prefix())?;
    let cleaned = node.try_cleanup_dead_nodes();
    if cleaned.failed_cleanups > 0 {
        tracing::warn!(
            failed = cleaned.failed_cleanups,
            "some dead iceoryx2 nodes could not be cleaned up"
        );
    }
    Ok((node, cleaned.cleanups))
}

/// The files of the global management segment of the domain whose
/// shared-memory prefix is `prefix`, in `shm_dir`:
/// `<prefix><hash>_node.<version><global.node.global_mgmt_suffix>`
/// (`/dev/shm/rorag_…_9204dd…_node.0_10_0.global_mgmt`), one per
/// iceoryx2 version.
pub fn global_segment_files(shm_dir: &std::path::Path, prefix: &str) -> Vec<std::path::PathBuf> {
    let end = iceoryx2::config::Config::default()
        .global
        .node
        .global_mgmt_suffix
        .to_string();
    let Ok(entries) = std::fs::read_dir(shm_dir) else {
        return Vec::new();
    };
    let mut files: Vec<_> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(prefix) && n.contains("node.") && n.ends_with(&end))
        })
        .collect();
    files.sort();
    files
}

/// Makes iceoryx2's global management segment owner-only.
///
/// iceoryx2 0.10 creates it (`node/global_management_segment.rs`:
/// `enable_global_access(true)`) and then `fchmod`s it to 0666, whatever
/// the umask, so that every user's nodes can take their id from its node
/// counter: any local user could write that counter. Called once the node
/// exists (the segment is created with the first node, kept after the
/// last), this `fchmod`s each such file that belongs to the calling user
/// to 0600 (opened with `O_NOFOLLOW`, checked through the open descriptor,
/// so a link planted in the sticky `/dev/shm` is refused, never followed),
/// and refuses one that belongs to another user or is no regular file
/// (that user chose the counter this daemon's node took its id from).
/// The price: another user's iceoryx2 nodes (same prefix) can no longer
/// be created on this machine while the file exists; the daemon's own
/// clients run as its user. Returns the files now owner-only.
pub fn secure_global_segment(
    shm_dir: &std::path::Path,
    prefix: &str,
) -> Result<Vec<std::path::PathBuf>, IpcError> {
    use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
    let refuse = |path: &std::path::Path, detail: String| IpcError {
        what: "iceoryx2's global management segment is not ours alone",
        name: Some(path.display().to_string()),
        detail,
    };
    // SAFETY: plain getter.
    let uid = unsafe { libc::geteuid() };
    let mut secured = Vec::new();
    for path in global_segment_files(shm_dir, prefix) {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(&path)
            .map_err(|e| refuse(&path, format!("cannot open it: {e}")))?;
        let meta = file
            .metadata()
            .map_err(|e| refuse(&path, format!("cannot stat it: {e}")))?;
        if !meta.is_file() {
            return Err(refuse(&path, "not a regular file".into()));
        }
        if meta.uid() != uid {
            return Err(refuse(
                &path,
                format!(
                    "it belongs to uid {}, this daemon runs as uid {uid}; remove it (no iceoryx2 \
                     process running) and start again",
                    meta.uid()
                ),
            ));
        }
        if meta.mode() & 0o077 != 0 {
            file.set_permissions(std::fs::Permissions::from_mode(0o600))
                .map_err(|e| refuse(&path, format!("cannot make it owner-only: {e}")))?;
        }
        secured.push(path);
    }
    Ok(secured)
}

/// iceoryx2 logs (through `tracing`) at warning level about routine
/// things: no config file found (its defaults are what we want), a
/// connection to a just-killed peer. Only its errors are shown, unless
/// `RORAG_IOX_LOG` names a level (`trace`, `debug`, `info`, `warn`, `error`).
fn quiet_iceoryx2() {
    use iceoryx2::prelude::{LogLevel, set_log_level};
    let level = match std::env::var("RORAG_IOX_LOG").unwrap_or_default().as_str() {
        "trace" => LogLevel::Trace,
        "debug" => LogLevel::Debug,
        "info" => LogLevel::Info,
        "warn" => LogLevel::Warn,
        _ => LogLevel::Error,
    };
    set_log_level(level);
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(ipc_err("invalid service name"))
}

/// Opens or creates the publish-subscribe service `name` of payload `T`,
/// history `history`.
pub fn pubsub<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
    max_publishers: usize,
    history: usize,
) -> Result<PubSub<T>, IpcError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .max_publishers(max_publishers)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(MAX_BUFFER)
        .history_size(history)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| IpcError::new("cannot open or create service", Some(name), e))
}

/// Opens or creates the event service `name`.
pub fn event(node: &Node<Ipc>, name: &str) -> Result<Event, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(MAX_NOTIFIERS)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| IpcError::new("cannot open or create event service", Some(name), e))
}

/// All services of one instance.
pub struct Services {
    /// The names.
    pub names: ServiceNames,
    /// `P/sensor`.
    pub sensor: PubSub<SensorSample>,
    /// `P/wake`.
    pub wake: Event,
    /// `P/command`.
    pub command: PubSub<Command>,
    /// `P/command/event`.
    pub command_event: Event,
    /// `P/params`.
    pub params: PubSub<ParamsRequest>,
    /// `P/params/ack`.
    pub params_ack: PubSub<ParamsAck>,
    /// `P/status`.
    pub status: PubSub<DaemonStatus>,
}

impl Services {
    /// Opens or creates every service of `instance`.
    pub fn open(node: &Node<Ipc>, instance: &str) -> Result<Self, IpcError> {
        let names = ServiceNames::new(instance);
        let sensor = sensor_service(node, &names)?;
        Ok(Self {
            sensor,
            wake: event(node, &names.wake)?,
            command: pubsub(node, &names.command, DAEMON_MAX_PUBLISHERS, 0)?,
            command_event: event(node, &names.command_event)?,
            params: pubsub(node, &names.params, 8, 0)?,
            params_ack: pubsub(node, &names.params_ack, DAEMON_MAX_PUBLISHERS, 16)?,
            status: pubsub(node, &names.status, DAEMON_MAX_PUBLISHERS, STATUS_HISTORY)?,
            names,
        })
    }
}

/// Opens or creates `P/sensor` with the settings of [`Services::open`]:
/// one publisher. iceoryx2 opens a service whose capacities exceed the
/// request, so a sensor service created by a party of an older protocol
/// (4 publishers), which would admit a second sensor, is refused here.
pub fn sensor_service(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSub<SensorSample>, IpcError> {
    let sensor = pubsub::<SensorSample>(node, &names.sensor, SENSOR_MAX_PUBLISHERS, 0)?;
    let admits = sensor.static_config().max_publishers();
    if admits > SENSOR_MAX_PUBLISHERS {
        return Err(IpcError {
            what: "the sensor service admits more than one publisher",
            name: Some(names.sensor.clone()),
            detail: format!(
                "created for {admits} publishers by a client of an older protocol; stop every \
                 process of the instance and start again"
            ),
        });
    }
    Ok(sensor)
}

/// The services of the IMU bridge: the sensor's samples out (the one
/// publisher of `P/sensor`), the daemon woken on `P/wake`, its own status
/// out.
pub struct ImuBridgeServices {
    /// The names.
    pub names: ServiceNames,
    /// `P/sensor`.
    pub sensor: PubSub<SensorSample>,
    /// `P/wake`.
    pub wake: Event,
    /// `P/bridge/imu/status`.
    pub status: PubSub<ImuBridgeStatus>,
}

impl ImuBridgeServices {
    /// Opens or creates the IMU bridge's services of `instance` with the
    /// settings every party uses (a test pins them to [`Services::open`]'s).
    pub fn open(node: &Node<Ipc>, instance: &str) -> Result<Self, IpcError> {
        let names = ServiceNames::new(instance);
        Ok(Self {
            sensor: sensor_service(node, &names)?,
            wake: event(node, &names.wake)?,
            status: pubsub(
                node,
                &names.imu_bridge_status,
                DAEMON_MAX_PUBLISHERS,
                STATUS_HISTORY,
            )?,
            names,
        })
    }
}

/// Opens or creates `P/command` with the settings of [`Services::open`]
/// (for a party that needs it without the other services).
pub fn command_service(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSub<Command>, IpcError> {
    pubsub(node, &names.command, DAEMON_MAX_PUBLISHERS, 0)
}

/// The services of the damper bridge: the daemon's commands in, its own
/// status out.
pub struct DamperBridgeServices {
    /// The names.
    pub names: ServiceNames,
    /// `P/command`.
    pub command: PubSub<Command>,
    /// `P/command/event`.
    pub command_event: Event,
    /// `P/bridge/damper/status`.
    pub status: PubSub<DamperBridgeStatus>,
}

impl DamperBridgeServices {
    /// Opens or creates the damper bridge's services of `instance` with
    /// the settings every party uses (whichever of the daemon, the bridge
    /// and a monitor comes first creates them; a test pins them to
    /// [`Services::open`]'s).
    pub fn open(node: &Node<Ipc>, instance: &str) -> Result<Self, IpcError> {
        let names = ServiceNames::new(instance);
        Ok(Self {
            command: command_service(node, &names)?,
            command_event: event(node, &names.command_event)?,
            status: pubsub(
                node,
                &names.damper_bridge_status,
                DAEMON_MAX_PUBLISHERS,
                STATUS_HISTORY,
            )?,
            names,
        })
    }
}

/// Creates a subscriber with a buffer of `buffer` samples.
pub fn subscriber<T: core::fmt::Debug + ZeroCopySend + 'static>(
    service: &PubSub<T>,
    buffer: usize,
) -> Result<Subscriber<Ipc, T, ()>, IpcError> {
    service
        .subscriber_builder()
        .buffer_size(buffer.clamp(1, MAX_BUFFER))
        .create()
        .map_err(ipc_err("cannot create subscriber"))
}

/// Opens the existing publish-subscribe service `name` of payload `T`
/// (never creates it: a monitor must not bring up services nobody serves);
/// `Ok(None)` when it does not exist.
pub fn pubsub_existing<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
    max_publishers: usize,
    history: usize,
) -> Result<Option<PubSub<T>>, IpcError> {
    use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
    match node
        .service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .max_publishers(max_publishers)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(MAX_BUFFER)
        .history_size(history)
        .enable_safe_overflow(true)
        .open()
    {
        Ok(s) => Ok(Some(s)),
        Err(PublishSubscribeOpenError::DoesNotExist) => Ok(None),
        Err(e) => Err(IpcError::new("cannot open service", Some(name), e)),
    }
}

/// History of `P/status` (the newest status, for a monitor that joins late).
pub const STATUS_HISTORY: usize = 1;
/// Publishers of `P/status`, `P/command`, `P/params/ack` (the daemon, plus
/// one restarting before the dead one is cleaned up).
pub const DAEMON_MAX_PUBLISHERS: usize = 2;

/// Creates a publisher (one preallocated loan is plenty: samples are sent at once).
pub fn publisher<T: core::fmt::Debug + ZeroCopySend + 'static>(
    service: &PubSub<T>,
) -> Result<Publisher<Ipc, T, ()>, IpcError> {
    service
        .publisher_builder()
        .max_loaned_samples(2)
        .create()
        .map_err(ipc_err("cannot create publisher"))
}

/// Creates a notifier.
pub fn notifier(service: &Event) -> Result<Notifier<Ipc>, IpcError> {
    service
        .notifier_builder()
        .create()
        .map_err(ipc_err("cannot create notifier"))
}

/// Creates a listener.
pub fn listener(service: &Event) -> Result<Listener<Ipc>, IpcError> {
    service
        .listener_builder()
        .create()
        .map_err(ipc_err("cannot create listener"))
}

thread_local! {
    static IN_ICEORYX2_SEND: core::cell::Cell<bool> = const { core::cell::Cell::new(false) };
}

/// Whether the calling thread is inside [`send`] (iceoryx2's loan and
/// send). The allocation test uses it to tell iceoryx2's one allocation
/// per loan (an `Rc` of the loan's shared state, iceoryx2 0.10
/// `ChunkMutSharedState::new`) from allocations of our own.
#[inline]
pub fn in_iceoryx2_send() -> bool {
    IN_ICEORYX2_SEND
        .try_with(core::cell::Cell::get)
        .unwrap_or(false)
}

/// Sends `value`; `false` when no sample could be loaned or sent. The
/// payload is written straight into shared memory; iceoryx2 0.10 itself
/// allocates one small `Rc` per loan (freed by the send), nothing else.
#[inline]
pub fn send<T: core::fmt::Debug + ZeroCopySend + 'static>(
    publisher: &Publisher<Ipc, T, ()>,
    value: T,
) -> bool {
    let _ = IN_ICEORYX2_SEND.try_with(|f| f.set(true));
    let ok = match publisher.loan_uninit() {
        Ok(sample) => sample.write_payload(value).send().is_ok(),
        Err(_) => false,
    };
    let _ = IN_ICEORYX2_SEND.try_with(|f| f.set(false));
    ok
}

/// Notifies with event id `id`; errors (no listener) are ignored.
#[inline]
pub fn notify(notifier: &Notifier<Ipc>, id: usize) {
    let _ = notifier.notify_with_custom_event_id(EventId::new(id));
}

/// Drains every pending notification of `listener` without blocking.
#[inline]
pub fn drain(listener: &Listener<Ipc>) {
    let _ = listener.try_wait(|_| {});
}

/// The timeout handed to iceoryx2's listener: `timeout` rounded **up** to
/// whole microseconds, at least 1 us. The listener waits on a datagram
/// socket with `SO_RCVTIMEO`, which has microsecond resolution and reads a
/// zero timeout as "block forever": a wait of less than 1 us would hang the
/// loop (no deadline, no watchdog, and SIGTERM restarts the `recv`).
pub fn socket_timeout(timeout: Duration) -> Duration {
    let us = timeout.as_nanos().div_ceil(1000).clamp(1, u64::MAX as u128) as u64;
    Duration::from_micros(us)
}

/// Blocks on `listener` until a notification arrives or `CLOCK_MONOTONIC`
/// reaches `deadline_ns` (absolute), draining what arrived.
///
/// Waits with `ppoll(2)` on the listener's socket: its timeout is a
/// high-resolution timer (nanoseconds, plus the thread's timer slack, 50 us
/// by default, 1 ns in the daemon, which sets it, and 0 under
/// `SCHED_FIFO`), computed from the clock read just before the call, where the socket's own receive
/// timeout (`SO_RCVTIMEO`, what [`wait`] uses) is rounded up to kernel ticks
/// and woke the daemon 2.8-6.6 ms after a 20 ms deadline.
pub fn wait_until(listener: &Listener<Ipc>, deadline_ns: u64) {
    let now = crate::clock::monotonic_ns();
    if deadline_ns > now {
        let left = deadline_ns - now;
        let timeout = libc::timespec {
            tv_sec: (left / 1_000_000_000) as libc::time_t,
            tv_nsec: (left % 1_000_000_000) as _,
        };
        // SAFETY: the descriptor belongs to `listener`, which outlives the call.
        let fd = unsafe { listener.file_descriptor().native_handle() };
        let mut pfd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
        if unsafe { libc::ppoll(&mut pfd, 1, &timeout, core::ptr::null()) } == 0 {
            // Woken by the deadline: nothing to drain; the caller's
            // deadline work comes first.
            return;
        }
    }
    drain(listener);
}

/// Blocks on `listener` for at most `timeout` (see [`socket_timeout`]),
/// draining what arrived.
#[inline]
pub fn wait(listener: &Listener<Ipc>, timeout: Duration) {
    let _ = listener.timed_wait(|_| {}, socket_timeout(timeout));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_global_segment_is_made_owner_only_and_a_foreign_or_linked_one_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("rorag-gmgmt-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let prefix = "rorag_0123456789abcdef_";
        let name = "rorag_0123456789abcdef_9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt";
        let file = dir.join(name);
        std::fs::write(&file, [0u8; 8]).unwrap();
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o666)).unwrap();
        std::fs::write(dir.join("rorag_0123456789abcdef_other.service"), b"").unwrap();
        assert_eq!(
            global_segment_files(&dir, prefix),
            std::slice::from_ref(&file)
        );
        assert_eq!(
            secure_global_segment(&dir, prefix).unwrap(),
            std::slice::from_ref(&file)
        );
        let mode = std::fs::metadata(&file).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);

        // A link planted under the segment's name is refused, not followed.
        std::fs::remove_file(&file).unwrap();
        let target = dir.join("target");
        std::fs::write(&target, b"").unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o666)).unwrap();
        std::os::unix::fs::symlink(&target, &file).unwrap();
        let err = secure_global_segment(&dir, prefix).unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
        let mode = std::fs::metadata(&target).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o666, "the link's target is untouched");

        // Another user's segment (needs root to make one).
        // SAFETY: plain getter.
        if unsafe { libc::geteuid() } == 0 {
            std::fs::remove_file(&file).unwrap();
            std::fs::write(&file, [0u8; 8]).unwrap();
            std::os::unix::fs::chown(&file, Some(65534), None).unwrap();
            let err = secure_global_segment(&dir, prefix).unwrap_err();
            assert!(err.to_string().contains("belongs to uid 65534"), "{err}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_bridge_opens_the_command_services_as_the_daemon_does() {
        let (node, _) = create_node("rorag-unit-bridge-services").unwrap();
        let instance = format!("unit-bridge-{}", std::process::id());
        // Either order: the bridge first, then the daemon's set.
        let bridge = DamperBridgeServices::open(&node, &instance).unwrap();
        let all = Services::open(&node, &instance).unwrap();
        let (a, b) = (bridge.command.static_config(), all.command.static_config());
        assert_eq!(a.max_publishers(), b.max_publishers());
        assert_eq!(a.max_subscribers(), b.max_subscribers());
        assert_eq!(a.history_size(), b.history_size());
        assert_eq!(
            a.subscriber_max_buffer_size(),
            b.subscriber_max_buffer_size()
        );
        let status = bridge.status.static_config();
        assert_eq!(status.history_size(), STATUS_HISTORY);
        assert_eq!(status.max_publishers(), DAEMON_MAX_PUBLISHERS);
    }

    #[test]
    fn the_imu_bridge_opens_the_sensor_service_as_the_daemon_does() {
        let (node, _) = create_node("rorag-unit-imu-bridge-services").unwrap();
        let instance = format!("unit-imu-bridge-{}", std::process::id());
        let bridge = ImuBridgeServices::open(&node, &instance).unwrap();
        let all = Services::open(&node, &instance).unwrap();
        let (a, b) = (bridge.sensor.static_config(), all.sensor.static_config());
        assert_eq!(a.max_publishers(), SENSOR_MAX_PUBLISHERS);
        assert_eq!(a.max_publishers(), b.max_publishers());
        assert_eq!(a.max_subscribers(), b.max_subscribers());
        assert_eq!(a.history_size(), b.history_size());
        let status = bridge.status.static_config();
        assert_eq!(status.history_size(), STATUS_HISTORY);
        // The one sensor: a second publisher is refused.
        let _first = publisher(&bridge.sensor).unwrap();
        assert!(publisher(&all.sensor).is_err());
    }

    #[test]
    fn socket_timeouts_never_round_to_zero() {
        // SO_RCVTIMEO = 0 would block forever.
        assert_eq!(socket_timeout(Duration::ZERO), Duration::from_micros(1));
        assert_eq!(
            socket_timeout(Duration::from_nanos(1)),
            Duration::from_micros(1)
        );
        assert_eq!(
            socket_timeout(Duration::from_nanos(999)),
            Duration::from_micros(1)
        );
        assert_eq!(
            socket_timeout(Duration::from_nanos(1001)),
            Duration::from_micros(2)
        );
        assert_eq!(
            socket_timeout(Duration::from_millis(20)),
            Duration::from_millis(20)
        );
        assert!(socket_timeout(Duration::MAX) >= Duration::from_secs(1 << 40));
    }
}
