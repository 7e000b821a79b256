//! placeholder
pub mod daemon_config;
pub mod ipc;
pub mod latency;
pub mod notify;
pub mod protocol;
pub mod realtime;
pub mod recorder;
pub mod recording;
pub mod run;
