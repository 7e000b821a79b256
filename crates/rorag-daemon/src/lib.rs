//! The RORAG daemon behind `rorag run`: the control loop as a value with no
//! I/O ([`control`]), its adapter to iceoryx2 and the process ([`run`]),
//! the recorder thread ([`recorder`]), the live view it feeds ([`live`]), systemd notification ([`notify`]),
//! real-time set-up ([`realtime`]), the one-daemon-per-instance lock
//! ([`instance_lock`]), the rate-limited warnings ([`warnings`]) and its
//! configuration tables ([`daemon_config`]).
//! The tools around it (demo, sim, evaluate, offline commands) are in the
//! `rorag-cli` crate, which builds the `rorag` binary.

pub mod control;
pub mod daemon_config;
pub mod instance_lock;
/// The loop's latency histogram (one implementation, shared with the
/// bridges' status: [`rorag_protocol::latency`]).
pub use rorag_protocol::latency;
pub mod live;
pub mod notify;
pub mod realtime;
pub mod recorder;
pub mod run;
pub mod signals;
#[doc(hidden)]
pub mod testing;
pub mod warnings;
