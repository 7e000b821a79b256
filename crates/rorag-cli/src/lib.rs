//! The `rorag` command as a library: one [`clap`] command tree
//! ([`commands`]) and the tools behind it: the offline commands on the
//! file formats of `rorag-formats` ([`offline`]), the IMU commands
//! ([`imu`]), the synthetic walker ([`synth`]), the simulated sensor
//! ([`sim`]), the daemon's one-screen status ([`status`]), the actuator
//! bridge ([`bridge`]), the demo ([`demo`]), the
//! accuracy benchmark ([`evaluate`]) and recording verification
//! ([`verify`]). The daemon itself is `rorag-daemon`'s; `main.rs` only
//! parses arguments, sets up logging ([`init_logging`]) and maps errors to
//! exit codes.

pub mod bridge;
pub mod closed_loop;
pub mod commands;
pub mod demo;
pub mod error;
pub mod evaluate;
pub mod imu;
pub mod offline;
pub mod recordings;
pub mod replay;
pub mod report;
pub mod sim;
pub mod status;
pub mod synth;
pub mod verify;
pub mod verify_stream;

/// Log to stderr (`RORAG_LOG` filters, default `info`; colours only on a
/// terminal), as every subcommand does.
pub fn init_logging() {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("RORAG_LOG")
                .unwrap_or_else(|_| "info".into()),
        )
        .init();
}
