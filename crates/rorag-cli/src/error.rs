//! The error of a `rorag` subcommand as the process reports it: a one-line
//! message and an exit code (2: configuration or usage, 3: the daemon ran
//! but its recording failed, 1: anything else).

use rorag_formats::config_file::ConfigFileError;
use rorag_formats::walk::WalkError;

/// An offline command's failure; the exit code says which kind.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    /// A bad config file or argument (exit code 2).
    #[error(transparent)]
    Config(#[from] ConfigFileError),
    /// A bad argument value (exit code 2).
    #[error("{0}")]
    Usage(String),
    /// A walk file that cannot be read (exit code 1).
    #[error(transparent)]
    Walk(#[from] WalkError),
    /// Calibration failed (exit code 1).
    #[error("{path}: {source}")]
    Calibration {
        /// The walk.
        path: String,
        /// Why.
        source: rorag_analysis::calibrate::CalibrationError,
    },
    /// An IMU log could not be calibrated (exit code 1).
    #[error("{path}: {source}")]
    ImuCalibration {
        /// The log.
        path: String,
        /// Why.
        source: rorag_imu::CalibrationError,
    },
    /// Replaying a recording failed (exit code 1).
    #[error("{0}")]
    Replay(String),
    /// Writing the output failed (exit code 1).
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The output file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
}

/// A subcommand's failure.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad configuration or arguments (exit code 2).
    #[error("{0}")]
    Usage(String),
    /// Anything else (exit code 1).
    #[error("{0}")]
    Failed(String),
    /// `rorag run` controlled the knee to the end, but the recording failed
    /// on the way (disk full, I/O error) and is incomplete (exit code 3).
    #[error("recording failed: {0}")]
    RecorderFailed(String),
}

/// `rorag run`'s errors: a bad configuration is a usage error.
impl From<rorag_daemon::run::RunError> for CliError {
    fn from(e: rorag_daemon::run::RunError) -> Self {
        match e {
            rorag_daemon::run::RunError::Config(_) => Self::Usage(e.to_string()),
            _ => Self::Failed(e.to_string()),
        }
    }
}

/// The offline commands' errors: a bad config file or argument is a usage
/// error.
impl From<OfflineError> for CliError {
    fn from(e: OfflineError) -> Self {
        match e {
            OfflineError::Config(_) | OfflineError::Usage(_) => Self::Usage(e.to_string()),
            _ => Self::Failed(e.to_string()),
        }
    }
}

impl CliError {
    /// 2 for configuration/usage errors, 3 for a failed recording, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Failed(_) => 1,
            CliError::RecorderFailed(_) => 3,
        }
    }
}

/// SIGTERM/SIGINT set `flag` ([`rorag_daemon::signals::register`]), as a
/// subcommand's error.
pub fn stop_on_signals(
    flag: &std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<(), CliError> {
    rorag_daemon::signals::register(flag)
        .map_err(|e| CliError::Failed(format!("cannot install signal handler: {e}")))
}
