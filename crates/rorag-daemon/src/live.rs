//! The live view: a Foxglove WebSocket server (the Foxglove SDK's,
//! subprotocol `foxglove.websocket.v1`) serving the decimated channels of a
//! recording while the daemon runs, so that one Foxglove layout
//! (`docs/foxglove/rorag-layout.json`) plots the live run and its file.
//!
//! Channels (the recording's own messages and schemas, docs/PROTOCOL.md
//! "Recording" and "Live view"):
//!
//! | topic | encoding, schema | one message per |
//! |---|---|---|
//! | `/rorag/command` | CDR, `ros2msg` `rorag/msg/Command` ([`rorag_record::messages::command_cdr`]) | every timeout, and every [`DECIMATION_STEPS`]-th step |
//! | `/rorag/sensor` | JSON, `rorag.SensorSample` (the full-rate recordings' sensor message) | the sample of the same steps |
//! | `/rorag/status` | JSON, `rorag.DaemonStatus` | status period |
//!
//! **Never on the control thread.** The recorder thread, which already
//! sees every record, offers the ones above to [`LiveFeed::offer`]: a
//! bounded SPSC queue (`rtrb`) that never blocks; a full queue (the server
//! slow to take them) drops the record and counts it. The server thread
//! takes them, encodes and hands them to the SDK, whose tokio runtime
//! (threads of its own, started from the server thread, so with the
//! default scheduler and no pinning) keeps a bounded backlog per client
//! and drops its oldest messages for a client that reads too slowly.
//! Neither a slow nor a hostile client can make the recorder, let alone
//! the loop, wait.
//!
//! **Never fatal.** A server that cannot start (the port in use, no
//! thread) is logged (`live_failed`) and shown as `live_state` failed in
//! `P/status` and on the `STATUS=` line; the daemon controls on.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::thread::JoinHandle;

use foxglove::{ChannelBuilder, Context, RawChannel, Schema, WebSocketServer};
use rorag_protocol::{LIVE_FAILED, LIVE_OFF, LIVE_SERVING};
use rorag_record::Record;
use rorag_record::messages::{SensorMsg, StatusMsg, schema_of, topic};

/// The live view serves the command (and sample) of every
/// `DECIMATION_STEPS`-th step: 50 Hz at 1 kHz, twice the recording's
/// [`rorag_record::writer::DECIMATION_STEPS`], since it costs no storage and
/// a live plot is read at full screen resolution (50 points per stride).
pub const DECIMATION_STEPS: u64 = 20;

use crate::daemon_config::LiveConfig;

/// Records the hand-off queue holds: 1024 at 50 Hz of commands and
/// samples (plus 10 Hz of status) are 10 s of a server that takes nothing,
/// far beyond any pause of a healthy one, and 1024 x 256 bytes of memory.
pub const QUEUE_CAPACITY_RECORDS: usize = 1024;

/// The server's state and count, shared with the recorder (into
/// `P/status`) and the log (atomics only).
#[derive(Debug, Default)]
pub struct LiveHealth {
    state: AtomicU32,
    drops: AtomicU64,
}

impl LiveHealth {
    /// `LIVE_*` state.
    pub fn state(&self) -> u32 {
        self.state.load(Ordering::Relaxed)
    }

    /// Records the hand-off queue could not take (the server was slow).
    pub fn drops(&self) -> u64 {
        self.drops.load(Ordering::Relaxed)
    }
}

/// The recorder's end of the hand-off.
pub struct LiveFeed {
    producer: rtrb::Producer<Record>,
    health: Arc<LiveHealth>,
}

impl LiveFeed {
    /// Offers one record the recorder took: the ones the live view serves
    /// go into the queue, a full queue drops and counts. Never blocks,
    /// never allocates.
    pub fn offer(&mut self, record: &Record) {
        let wanted = match record {
            Record::Step { command, .. } => command.step.is_multiple_of(DECIMATION_STEPS),
            Record::Timeout { .. } | Record::Status(_) => true,
            Record::Dropped { .. } | Record::Params { .. } => false,
        };
        if !wanted || self.health.state() != LIVE_SERVING {
            return;
        }
        if self.producer.push(*record).is_err() {
            self.health.drops.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The shared state and count.
    pub fn health(&self) -> &Arc<LiveHealth> {
        &self.health
    }
}

/// The server thread; [`LiveServer::finish`] stops it.
pub struct LiveServer {
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
}

impl LiveServer {
    /// Stops the server and waits for its thread.
    pub fn finish(mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// Starts the live view when `config.enabled`: the server thread binds
/// `config.bind` and serves. Returns the feed for the recorder (`None`
/// when disabled) and the thread. Never fails the daemon: a bind failure
/// is logged and the state set to failed, asynchronously.
pub fn spawn(config: &LiveConfig) -> (Option<LiveFeed>, Option<LiveServer>) {
    if !config.enabled {
        return (None, None);
    }
    let health = Arc::new(LiveHealth::default());
    // The address was checked when the configuration was built.
    let addr = match config.address() {
        Ok(a) => a,
        Err(reason) => {
            fail(&health, &reason);
            return (None, None);
        }
    };
    // Serving until the bind says otherwise: records offered before it
    // are kept for the first client, not dropped.
    health.state.store(LIVE_SERVING, Ordering::Relaxed);
    let (producer, consumer) = rtrb::RingBuffer::new(QUEUE_CAPACITY_RECORDS);
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let health2 = health.clone();
    let spawned = std::thread::Builder::new()
        .name("rorag-live".into())
        .spawn(move || serve(addr, consumer, &stop2, &health2));
    let join = match spawned {
        Ok(j) => Some(j),
        Err(e) => {
            fail(
                &health,
                &format!("cannot start the live view's thread: {e}"),
            );
            None
        }
    };
    (
        Some(LiveFeed { producer, health }),
        Some(LiveServer { stop, join }),
    )
}

fn fail(health: &LiveHealth, reason: &str) {
    health.state.store(LIVE_FAILED, Ordering::Relaxed);
    tracing::error!(
        event = "live_failed",
        error = %reason,
        "no live view; the control loop continues"
    );
}

/// The live view's channels in its own SDK context (nothing else of the
/// process logs into it).
struct Channels {
    command: Arc<RawChannel>,
    sensor: Arc<RawChannel>,
    status: Arc<RawChannel>,
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Result<Self, foxglove::FoxgloveError> {
        let channel = |name: &str, encoding: &str, schema: Schema| {
            ChannelBuilder::new(name)
                .context(ctx)
                .message_encoding(encoding)
                .schema(schema)
                .build_raw()
        };
        Ok(Self {
            command: channel(
                topic::COMMAND,
                "cdr",
                Schema::new(
                    rorag_record::messages::command_cdr::SCHEMA_NAME,
                    "ros2msg",
                    rorag_record::messages::COMMAND_CDR_SCHEMA.as_bytes(),
                ),
            )?,
            sensor: channel(
                topic::SENSOR,
                "json",
                Schema::new(
                    "rorag.SensorSample",
                    "jsonschema",
                    schema_of::<SensorMsg>("rorag.SensorSample"),
                ),
            )?,
            status: channel(
                topic::STATUS,
                "json",
                Schema::new(
                    "rorag.DaemonStatus",
                    "jsonschema",
                    schema_of::<StatusMsg>("rorag.DaemonStatus"),
                ),
            )?,
        })
    }

    /// Hands one record to the server (encoded as the recording encodes it).
    fn log(&self, record: &Record, json: &mut Vec<u8>) {
        match record {
            Record::Step {
                sample, command, ..
            } => {
                self.command
                    .log(&rorag_record::messages::command_cdr::encode(command));
                json.clear();
                if serde_json::to_writer(&mut *json, &SensorMsg::of(sample, command.step, false))
                    .is_ok()
                {
                    self.sensor.log(json);
                }
            }
            Record::Timeout { command, .. } => {
                self.command
                    .log(&rorag_record::messages::command_cdr::encode(command));
            }
            Record::Status(s) => {
                json.clear();
                if serde_json::to_writer(&mut *json, s).is_ok() {
                    self.status.log(json);
                }
            }
            Record::Dropped { .. } | Record::Params { .. } => {}
        }
    }
}

/// The server thread: binds, then moves records from the queue to the
/// server until stopped.
fn serve(
    addr: std::net::SocketAddr,
    mut consumer: rtrb::Consumer<Record>,
    stop: &AtomicBool,
    health: &LiveHealth,
) {
    let ctx = Context::new();
    let channels = match Channels::new(&ctx) {
        Ok(c) => c,
        Err(e) => return fail(health, &e.to_string()),
    };
    let server = WebSocketServer::new()
        .name(format!("rorag {}", env!("CARGO_PKG_VERSION")))
        .bind(addr.ip().to_string(), addr.port())
        .context(&ctx)
        .start_blocking();
    let server = match server {
        Ok(s) => s,
        Err(e) => return fail(health, &format!("cannot serve on {addr}: {e}")),
    };
    tracing::info!(
        event = "live_serving",
        url = %format!("ws://{addr}"),
        "live view: open this address in Foxglove (docs/foxglove/rorag-layout.json)"
    );
    let mut json = Vec::with_capacity(1024);
    while !stop.load(Ordering::Acquire) {
        let mut n = 0;
        while let Ok(record) = consumer.pop() {
            channels.log(&record, &mut json);
            n += 1;
        }
        if n == 0 {
            // 5 ms: a 50 Hz stream is 20 ms a message; nobody sees 5 ms.
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
    health.state.store(LIVE_OFF, Ordering::Relaxed);
    server.stop().detach_all();
}
