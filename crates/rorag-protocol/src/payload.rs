//! The IPC contract of the daemon (iceoryx2 0.10): the payload types
//! (service names are in [`crate::names`]). `docs/PROTOCOL.md` is the human-readable form of this file; a C,
//! C++ or Python client reproduces these `#[repr(C)]` layouts field by field.
//!
//! Every payload starts with `layout_version: u32` ([`LAYOUT_VERSION`]); a
//! receiver drops (and counts) payloads of another version. iceoryx2 also
//! checks the type name, size and alignment when a port opens a service, so a
//! client with a different layout cannot even connect.
//!
//! Services, all under a configurable instance prefix `P` (default `rorag`):
//!
//! | service | pattern | payload | who writes |
//! |---|---|---|---|
//! | `P/sensor` | publish-subscribe | [`SensorSample`] | the sensor (or `rorag sim`) |
//! | `P/wake` | event | — | sensor ([`EVENT_SAMPLE`]) and parameter clients ([`EVENT_PARAMS`]) |
//! | `P/command` | publish-subscribe | [`Command`] | the daemon |
//! | `P/command/event` | event | — | the daemon, after each command |
//! | `P/params` | publish-subscribe | [`ParamsRequest`] | a parameter client |
//! | `P/params/ack` | publish-subscribe | [`ParamsAck`] | the daemon |
//! | `P/status` | publish-subscribe | [`DaemonStatus`] | the daemon, periodically |
//! | `P/bridge/damper/status` | publish-subscribe | [`DamperBridgeStatus`] | the damper bridge, periodically |
//! | `P/bridge/imu/status` | publish-subscribe | [`ImuBridgeStatus`] | the IMU bridge, periodically |

use iceoryx2::prelude::ZeroCopySend;
use rorag_core::{GaitParams, Output, SyncMode};

/// Version of every payload layout in this file. Bumped on any change.
pub const LAYOUT_VERSION: u32 = 4;

/// Event id the sensor sends on `P/wake` after publishing a sample.
pub const EVENT_SAMPLE: usize = 1;
/// Event id a parameter client sends on `P/wake` after publishing a request.
pub const EVENT_PARAMS: usize = 2;
/// Event id the daemon sends on `P/command/event` after each command.
pub const EVENT_COMMAND: usize = 1;
/// Event id the daemon sends on `P/command/event` after a parameter ack.
pub const EVENT_ACK: usize = 2;

/// Sensor flag: the knee angle was not measured (the daemon passes NaN).
pub const SENSOR_FLAG_NO_KNEE: u32 = 1 << 0;
/// Sensor flag: the simulator injected a fault into this sample (test runs).
pub const SENSOR_FLAG_INJECTED_FAULT: u32 = 1 << 1;

/// Daemon status bit in [`Command::status`] (above the core's bits; the
/// one definition is [`rorag_core::Status::TIMEOUT_COMMAND`]).
pub const STATUS_TIMEOUT_COMMAND: u32 = rorag_core::Status::TIMEOUT_COMMAND;
/// Daemon status bit: sequence numbers were skipped before this sample
/// ([`rorag_core::Status::SEQUENCE_GAP`]).
pub const STATUS_SEQUENCE_GAP: u32 = rorag_core::Status::SEQUENCE_GAP;

/// One sensor sample (`P/sensor`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rorag::SensorSample")]
#[repr(C)]
pub struct SensorSample {
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `SENSOR_FLAG_*` bits.
    pub flags: u32,
    /// Sequence number, +1 per sample, chosen by the sensor.
    pub sequence: u64,
    /// Sample time, ns of the sensor's `CLOCK_MONOTONIC`.
    pub t_ns: u64,
    /// Residual-thigh angle, degrees, flexion positive.
    pub thigh_deg: f64,
    /// Prosthetic knee angle, degrees, flexion positive (NaN if absent).
    pub knee_deg: f64,
    /// Axial load on the pylon, N, compression positive; NaN when the
    /// sensor has no load cell. The core uses it only when finite and within
    /// [`rorag_core::input::AXIAL_LOAD_LIMIT_N`] (docs/MODEL.md §6: the
    /// damper law's stance detection). (Layout 3.)
    pub axial_load_n: f64,
}

impl SensorSample {
    /// A sample of the current layout from a sensor without a load cell
    /// (`axial_load_n` NaN); [`Self::with_axial_load_n`] adds one.
    ///
    /// ```
    /// let s = rorag_protocol::SensorSample::new(1, 10, 5.0, 3.0, 0);
    /// assert!(s.axial_load_n.is_nan());
    /// assert_eq!(s.with_axial_load_n(600.0).to_core().axial_load_n, 600.0);
    /// ```
    pub fn new(sequence: u64, t_ns: u64, thigh_deg: f64, knee_deg: f64, flags: u32) -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            flags,
            sequence,
            t_ns,
            thigh_deg,
            knee_deg,
            axial_load_n: f64::NAN,
        }
    }

    /// This sample with the load cell's reading `axial_load_n` (N,
    /// compression positive; NaN: none).
    #[must_use]
    pub fn with_axial_load_n(mut self, axial_load_n: f64) -> Self {
        self.axial_load_n = axial_load_n;
        self
    }

    /// The core's view of this sample (a flagged-absent knee becomes NaN;
    /// the axial load is passed as it is: the core decides whether it is
    /// usable).
    pub fn to_core(&self) -> rorag_core::Sample {
        let knee_deg = if self.flags & SENSOR_FLAG_NO_KNEE != 0 {
            f64::NAN
        } else {
            self.knee_deg
        };
        rorag_core::Sample {
            t_ns: self.t_ns,
            thigh_deg: self.thigh_deg,
            knee_deg,
            axial_load_n: self.axial_load_n,
        }
    }
}

/// One command (`P/command`): the answer to one sensor sample, or a
/// safe-state command when the sensor deadline passes
/// ([`STATUS_TIMEOUT_COMMAND`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("rorag::Command")]
#[repr(C)]
pub struct Command {
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// Core [`rorag_core::Status`] bits (bits 0..16) | daemon `STATUS_*` bits.
    pub status: u32,
    /// Sequence number of the sample answered.
    pub sequence: u64,
    /// Timestamp of the sample answered, ns.
    pub t_ns: u64,
    /// Daemon step counter (one per generator call or parameter change;
    /// orders the recording for replay).
    pub step: u64,
    /// Knee reference, degrees.
    pub knee_ref_deg: f64,
    /// Thigh reference, degrees.
    pub thigh_ref_deg: f64,
    /// MR-damper coil current, A.
    pub damper_current_a: f64,
    /// Oscillator frequency `W1` in use, rad/s.
    pub omega_rad_s: f64,
    /// Filtered wearer thigh angle, degrees.
    pub thigh_filtered_deg: f64,
    /// Synchronization mode ([`SyncMode::code`]).
    pub mode: u8,
    /// Flag `A` (wearer in stance), 0 or 1.
    pub phase_a: u8,
    /// Flag `B` (reference in stance), 0 or 1.
    pub phase_b: u8,
    /// Gait state ([`rorag_core::gait_state::GaitState::code`]): 0 standing,
    /// 1 starting, 2 walking. (Layout 2.)
    pub gait_state: u8,
    /// Zero.
    pub reserved: [u8; 4],
    /// Revision of the parameters in force (0 = from the config file, +1 per
    /// applied [`ParamsRequest`]).
    pub params_revision: u64,
    /// Continuous gait phase of the wearer, `[0, 1)`, 0 at heel strike as
    /// estimated from the thigh. (Layout 2.)
    pub gait_phase: f64,
}

impl Command {
    /// Builds the command for a core output.
    pub fn from_output(
        out: &Output,
        sequence: u64,
        step: u64,
        params_revision: u64,
        daemon_status: u32,
    ) -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            status: out.status.0 | daemon_status,
            sequence,
            t_ns: out.t_ns,
            step,
            knee_ref_deg: out.knee_ref_deg,
            thigh_ref_deg: out.thigh_ref_deg,
            damper_current_a: out.damper_current_a,
            omega_rad_s: out.omega_rad_s,
            thigh_filtered_deg: out.thigh_filtered_deg,
            mode: out.mode.code(),
            phase_a: u8::from(out.phase_a),
            phase_b: u8::from(out.phase_b),
            gait_state: out.gait_state.code(),
            reserved: [0; 4],
            params_revision,
            gait_phase: out.gait_phase,
        }
    }
}

/// [`ParamsRequest::fields`] bit: the gait parameters are to be replaced.
pub const PARAMS_SET_GAIT: u32 = 1 << 0;
/// [`ParamsRequest::fields`] bit: the synchronization mode is to be changed.
pub const PARAMS_SET_MODE: u32 = 1 << 1;

/// A live parameter change (`P/params`). Validated by the daemon, applied
/// atomically between two steps, answered by a [`ParamsAck`] with the same
/// `request_id`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rorag::ParamsRequest")]
#[repr(C)]
pub struct ParamsRequest {
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `PARAMS_SET_*` bits: which parts apply.
    pub fields: u32,
    /// Chosen by the client, echoed in the ack.
    pub request_id: u64,
    /// `At`, degrees.
    pub thigh_amplitude_deg: f64,
    /// `ht`, degrees.
    pub thigh_offset_deg: f64,
    /// `Ak1`, degrees.
    pub knee_stance_flexion_deg: f64,
    /// `Ak2`, degrees.
    pub knee_stance_extension_deg: f64,
    /// `Ak3`, degrees.
    pub knee_swing_flexion_deg: f64,
    /// `T`, seconds.
    pub cycle_time_s: f64,
    /// `T2`, seconds.
    pub stance_time_s: f64,
    /// Knee offset, degrees.
    pub knee_offset_deg: f64,
    /// New mode ([`SyncMode::code`]) when [`PARAMS_SET_MODE`] is set.
    pub mode: u8,
    /// Zero.
    pub reserved: [u8; 7],
}

impl ParamsRequest {
    /// A request that replaces the gait parameters and/or the mode.
    pub fn new(request_id: u64, gait: Option<&GaitParams>, mode: Option<SyncMode>) -> Self {
        let mut r = Self {
            layout_version: LAYOUT_VERSION,
            fields: 0,
            request_id,
            thigh_amplitude_deg: 0.0,
            thigh_offset_deg: 0.0,
            knee_stance_flexion_deg: 0.0,
            knee_stance_extension_deg: 0.0,
            knee_swing_flexion_deg: 0.0,
            cycle_time_s: 0.0,
            stance_time_s: 0.0,
            knee_offset_deg: 0.0,
            mode: 0,
            reserved: [0; 7],
        };
        if let Some(g) = gait {
            r.fields |= PARAMS_SET_GAIT;
            r.thigh_amplitude_deg = g.thigh_amplitude_deg;
            r.thigh_offset_deg = g.thigh_offset_deg;
            r.knee_stance_flexion_deg = g.knee_stance_flexion_deg;
            r.knee_stance_extension_deg = g.knee_stance_extension_deg;
            r.knee_swing_flexion_deg = g.knee_swing_flexion_deg;
            r.cycle_time_s = g.cycle_time_s;
            r.stance_time_s = g.stance_time_s;
            r.knee_offset_deg = g.knee_offset_deg;
        }
        if let Some(m) = mode {
            r.fields |= PARAMS_SET_MODE;
            r.mode = m.code();
        }
        r
    }

    /// The gait parameters carried (meaningful only with [`PARAMS_SET_GAIT`]).
    pub fn gait(&self) -> GaitParams {
        GaitParams {
            thigh_amplitude_deg: self.thigh_amplitude_deg,
            thigh_offset_deg: self.thigh_offset_deg,
            knee_stance_flexion_deg: self.knee_stance_flexion_deg,
            knee_stance_extension_deg: self.knee_stance_extension_deg,
            knee_swing_flexion_deg: self.knee_swing_flexion_deg,
            knee_swing_extension_deg: None,
            cycle_time_s: self.cycle_time_s,
            stance_time_s: self.stance_time_s,
            knee_offset_deg: self.knee_offset_deg,
        }
    }
}

/// [`ParamsAck::result`]: applied.
pub const ACK_APPLIED: u32 = 0;
/// [`ParamsAck::result`]: refused by validation; nothing changed.
pub const ACK_INVALID: u32 = 1;
/// [`ParamsAck::result`]: unknown mode code; nothing changed.
pub const ACK_BAD_MODE: u32 = 2;
/// [`ParamsAck::result`]: wrong layout version or no field selected.
pub const ACK_MALFORMED: u32 = 3;

/// Maximum length of [`ParamsAck::message`] (NUL-padded UTF-8).
pub const ACK_MESSAGE_LEN: usize = 96;

/// The daemon's answer to a [`ParamsRequest`] (`P/params/ack`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rorag::ParamsAck")]
#[repr(C)]
pub struct ParamsAck {
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `ACK_*` code.
    pub result: u32,
    /// The request's id.
    pub request_id: u64,
    /// Parameter revision in force after this request.
    pub params_revision: u64,
    /// Daemon step at which the change took effect (the next sample's step
    /// is `step + 1`).
    pub step: u64,
    /// Why a request was refused (NUL-padded UTF-8, empty when applied).
    pub message: [u8; ACK_MESSAGE_LEN],
}

impl ParamsAck {
    /// The message as text (up to the first NUL).
    pub fn message_str(&self) -> &str {
        let end = self
            .message
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(ACK_MESSAGE_LEN);
        core::str::from_utf8(&self.message[..end]).unwrap_or("")
    }
}

/// Daemon counters and loop timing (`P/status`, published every
/// `loop.status_interval_ms`; history 1, so a late subscriber gets the last).
///
/// The one definition of the daemon's status: the control loop keeps its
/// counters in one of these, and the recording's `/rorag/status` message is
/// this struct serialized (feature `serde`: every field but the layout
/// version and the padding, under the field's name; the fields layout 2
/// added default to 0 when a layout-1 recording lacks them).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("rorag::DaemonStatus")]
#[repr(C)]
pub struct DaemonStatus {
    /// [`LAYOUT_VERSION`] (not recorded: a status read back from a
    /// recording is of the current layout).
    #[cfg_attr(feature = "serde", serde(skip, default = "current_layout"))]
    pub layout_version: u32,
    /// 1 while in the sensor-stale safe state.
    pub sensor_stale: u32,
    /// Daemon `CLOCK_MONOTONIC` when published, ns.
    pub t_ns: u64,
    /// Samples received (any content).
    pub samples: u64,
    /// Samples the core rejected.
    pub rejected: u64,
    /// Samples of a foreign layout version, dropped unprocessed.
    pub malformed: u64,
    /// Sequence numbers missing between received samples.
    pub sequence_lost: u64,
    /// Times the sensor deadline passed without a valid sample.
    pub deadline_misses: u64,
    /// Commands published.
    pub commands: u64,
    /// Commands that could not be published (no loan available).
    pub command_failures: u64,
    /// Records the recorder queue could not take.
    pub recorder_drops: u64,
    /// Parameter requests applied.
    pub params_applied: u64,
    /// Parameter requests refused.
    pub params_refused: u64,
    /// Parameter revision in force.
    pub params_revision: u64,
    /// Loop latency (sample received -> command sent), median, ns, since start.
    pub loop_p50_ns: u64,
    /// Loop latency, 99th percentile, ns.
    pub loop_p99_ns: u64,
    /// Loop latency, maximum, ns.
    pub loop_max_ns: u64,
    /// Sensor stamp -> command sent (includes IPC), median, ns.
    pub e2e_p50_ns: u64,
    /// Sensor stamp -> command sent, 99th percentile, ns.
    pub e2e_p99_ns: u64,
    /// Sensor stamp -> command sent, maximum, ns.
    pub e2e_max_ns: u64,
    /// Last sequence number received.
    pub last_sequence: u64,
    /// Samples dropped unanswered after a stall: more than one deadline
    /// older than a sample received after them. (Layout 2.)
    #[cfg_attr(feature = "serde", serde(default))]
    pub backlog_dropped: u64,
    /// Largest lateness of a deadline command (handled at `now`, due at
    /// the deadline), ns, since start: the wake-up error of the loop.
    #[cfg_attr(feature = "serde", serde(default))]
    pub deadline_late_max_ns: u64,
    /// Recorder state ([`RECORDER_OFF`], [`RECORDER_RECORDING`],
    /// [`RECORDER_FAILED`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub recorder_state: u32,
    /// Live view state ([`LIVE_OFF`], [`LIVE_SERVING`], [`LIVE_FAILED`]);
    /// the word was reserved (zero, so off) before the live view existed,
    /// so the layout is unchanged.
    #[cfg_attr(feature = "serde", serde(default))]
    pub live_state: u32,
    /// Bytes the recorder has written (all segments).
    #[cfg_attr(feature = "serde", serde(default))]
    pub recorder_bytes: u64,
    /// Records the recorder took from its queue but could not write (after
    /// a failure); with `recorder_drops` (queue full) what the recording lacks.
    #[cfg_attr(feature = "serde", serde(default))]
    pub recorder_lost: u64,
    /// Recording files the retention budget deleted since start
    /// (`[recorder] max_total_bytes`, `min_free_bytes`). (Layout 4.)
    #[cfg_attr(feature = "serde", serde(default))]
    pub recorder_deleted_files: u64,
}

#[cfg(feature = "serde")]
fn current_layout() -> u32 {
    LAYOUT_VERSION
}

/// [`DaemonStatus::recorder_state`]: recording disabled.
pub const RECORDER_OFF: u32 = 0;
/// [`DaemonStatus::recorder_state`]: writing.
pub const RECORDER_RECORDING: u32 = 1;
/// [`DaemonStatus::recorder_state`]: writing failed (disk full, I/O
/// error); the loop runs on unrecorded and the exit code says so.
pub const RECORDER_FAILED: u32 = 2;

/// [`DamperBridgeStatus::state`]: started, no valid command yet; the
/// driver holds `i_safe_a`.
pub const BRIDGE_STARTING: u32 = 0;
/// [`DamperBridgeStatus::state`]: following the daemon's commands.
pub const BRIDGE_FOLLOWING: u32 = 1;
/// [`DamperBridgeStatus::state`]: no valid command for
/// `command_timeout_ms`; the driver holds `i_safe_a` until one arrives.
pub const BRIDGE_TIMED_OUT: u32 = 2;
/// [`DamperBridgeStatus::state`]: stopped (SIGTERM/SIGINT or exit); the
/// driver was left at `i_safe_a`. The last status a bridge publishes.
pub const BRIDGE_STOPPED: u32 = 3;

/// The damper bridge's account (`P/bridge/damper/status`, history 1,
/// published every `status_interval_ms` and on every change of state): what
/// it was told, what it refused and what the driver holds.
///
/// Times are the bridge's `CLOCK_MONOTONIC`, ns (the clock of
/// [`crate::clock`]). Latency quantiles come from a
/// [`crate::latency::Histogram`] (at most 3.1 % above the true value; the
/// maximum is exact), since start.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("rorag::DamperBridgeStatus")]
#[repr(C)]
pub struct DamperBridgeStatus {
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `BRIDGE_*` state.
    pub state: u32,
    /// Bridge monotonic time when published, ns.
    pub t_ns: u64,
    /// The current the driver was last set to (a successful write), A; NaN
    /// before the first.
    pub current_a: f64,
    /// The driver's output value for it (PWM: duty cycle, ns).
    pub output: u64,
    /// Commands received (any content).
    pub commands: u64,
    /// Commands written to the driver.
    pub applied: u64,
    /// Valid commands not written because a newer one arrived in the same
    /// wake-up (only the newest is written).
    pub superseded: u64,
    /// Commands refused: `step` not above the last valid one of the same
    /// publisher.
    pub refused_sequence: u64,
    /// Commands refused: `layout_version` not [`LAYOUT_VERSION`].
    pub refused_layout: u64,
    /// Commands refused: current non-finite or outside `[0, i_max_a]`.
    pub refused_current: u64,
    /// Times the command timeout passed (transitions into
    /// [`BRIDGE_TIMED_OUT`]).
    pub timeouts: u64,
    /// Driver writes that failed (each is retried: at the next command, and
    /// every `command_timeout_ms` while none comes).
    pub driver_errors: u64,
    /// `errno` of the last failed write (0: none yet).
    pub driver_last_errno: i32,
    /// 1 when the last driver write succeeded.
    pub driver_ok: u32,
    /// `step` of the last valid command.
    pub last_step: u64,
    /// When the last valid command was taken, ns (0: none yet).
    pub last_command_ns: u64,
    /// When the driver last reached `i_safe_a` on the bridge's own decision
    /// (start, timeout, error, stop), ns (0: never).
    pub safe_since_ns: u64,
    /// The last timeout: from taking the last valid command to the driver
    /// holding `i_safe_a`, ns (0: no timeout yet). `command_timeout_ms` plus
    /// the bridge's wake-up and write time.
    pub timeout_after_ns: u64,
    /// Command taken -> driver written, median, ns.
    pub apply_p50_ns: u64,
    /// Command taken -> driver written, 99th percentile, ns.
    pub apply_p99_ns: u64,
    /// Command taken -> driver written, maximum, ns.
    pub apply_max_ns: u64,
    /// The command's sample stamp (`Command::t_ns`) -> driver written,
    /// median, ns: the whole chain, sensor to coil driver (meaningful when
    /// the sensor stamps with this machine's `CLOCK_MONOTONIC`; commands
    /// answering a sample only, not the daemon's deadline commands).
    pub e2e_p50_ns: u64,
    /// Sample stamp -> driver written, 99th percentile, ns.
    pub e2e_p99_ns: u64,
    /// Sample stamp -> driver written, maximum, ns.
    pub e2e_max_ns: u64,
}
/// [`ImuBridgeStatus::state`]: started, the device set up, no sample
/// published yet.
pub const IMU_BRIDGE_STARTING: u32 = 0;
/// [`ImuBridgeStatus::state`]: reading the device and publishing samples.
pub const IMU_BRIDGE_STREAMING: u32 = 1;
/// [`ImuBridgeStatus::state`]: the device disappeared or failed to read
/// (the last status before the bridge exits with an error; the daemon's
/// deadline takes over).
pub const IMU_BRIDGE_DEVICE_LOST: u32 = 2;
/// [`ImuBridgeStatus::state`]: stopped (SIGTERM/SIGINT). The last status.
pub const IMU_BRIDGE_STOPPED: u32 = 3;

/// [`ImuBridgeStatus::source`]: the buffered character device
/// (`/dev/iio:deviceN`, `scan_elements` layout).
pub const IMU_SOURCE_BUFFER: u32 = 0;
/// [`ImuBridgeStatus::source`]: sysfs `in_*_raw` values polled at the
/// sampling period (a device without a buffer).
pub const IMU_SOURCE_SYSFS: u32 = 1;

/// The IMU bridge's account (`P/bridge/imu/status`, history 1, published
/// every `status_interval_ms` and on every change of state): what it read
/// from the IIO device, what it published on `P/sensor`, and what it
/// counted as bad. Appended in layout 4; no existing payload changed.
///
/// Counts are since start; each sample counts once per kind that applies
/// (the `rorag-imu` flags, docs/IMU.md §4). Times are the bridge's
/// `CLOCK_MONOTONIC`, ns; quantiles from a [`crate::latency::Histogram`].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("rorag::ImuBridgeStatus")]
#[repr(C)]
pub struct ImuBridgeStatus {
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `IMU_BRIDGE_*` state.
    pub state: u32,
    /// Bridge monotonic time when published, ns.
    pub t_ns: u64,
    /// `IMU_SOURCE_*`.
    pub source: u32,
    /// `rorag_imu::ImuFlags` bits of the last sample.
    pub last_flags: u32,
    /// Samples read from the device (scans decoded, or sysfs polls).
    pub scans: u64,
    /// Samples published on `P/sensor`.
    pub published: u64,
    /// Samples read but not published: no estimate (`INVALID`) or a time
    /// that did not increase (`TIME_REFUSED`). Their sequence numbers are
    /// skipped, so the daemon counts them as lost.
    pub not_published: u64,
    /// Reads that ended inside a scan (the rest is kept for the next read;
    /// a real IIO buffer returns whole scans).
    pub short_reads: u64,
    /// Failed reads (each logged, rate-limited).
    pub read_errors: u64,
    /// `TIME_REFUSED` samples.
    pub time_refused: u64,
    /// `GAP` samples: the interval exceeded the estimator's `max_gap_s`.
    pub gaps: u64,
    /// `ACC_SATURATED` or `GYRO_SATURATED` samples.
    pub saturated: u64,
    /// `ACC_DEAD_AXIS` or `GYRO_DEAD_AXIS` samples.
    pub dead_axis: u64,
    /// `NON_FINITE` samples.
    pub non_finite: u64,
    /// `ACC_UNUSED` samples (the gyro alone propagated the angle).
    pub acc_unused: u64,
    /// Sequence number of the last published sample.
    pub last_sequence: u64,
    /// Stamp (`t_ns`) of the last published sample.
    pub last_t_ns: u64,
    /// `thigh_deg` of the last published sample (NaN before the first).
    pub thigh_deg: f64,
    /// The estimator's gyro bias about the flexion axis, deg/s.
    pub gyro_bias_deg_s: f64,
    /// Samples read per second over the last status interval, Hz.
    pub rate_hz: f64,
    /// Sample read -> published, median, ns.
    pub publish_p50_ns: u64,
    /// Sample read -> published, 99th percentile, ns.
    pub publish_p99_ns: u64,
    /// Sample read -> published, maximum, ns.
    pub publish_max_ns: u64,
}

/// [`DaemonStatus::live_state`]: no live view (`[live] enabled = false`).
pub const LIVE_OFF: u32 = 0;
/// [`DaemonStatus::live_state`]: the Foxglove WebSocket server listens.
pub const LIVE_SERVING: u32 = 1;
/// [`DaemonStatus::live_state`]: the server could not start (the port in
/// use, no thread); the loop runs on without it.
pub const LIVE_FAILED: u32 = 2;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_fixed() {
        // The sizes docs/PROTOCOL.md states; a change here is a layout change.
        assert_eq!(core::mem::size_of::<SensorSample>(), 48);
        assert_eq!(core::mem::align_of::<SensorSample>(), 8);
        assert_eq!(core::mem::offset_of!(SensorSample, t_ns), 16);
        assert_eq!(core::mem::offset_of!(SensorSample, knee_deg), 32);
        assert_eq!(core::mem::offset_of!(SensorSample, axial_load_n), 40);
        assert_eq!(core::mem::size_of::<Command>(), 96);
        assert_eq!(core::mem::offset_of!(Command, gait_phase), 88);
        assert_eq!(core::mem::offset_of!(Command, gait_state), 75);
        assert_eq!(core::mem::size_of::<ParamsRequest>(), 88);
        assert_eq!(core::mem::size_of::<ParamsAck>(), 128);
        assert_eq!(core::mem::size_of::<DaemonStatus>(), 208);
        assert_eq!(
            core::mem::offset_of!(DaemonStatus, recorder_deleted_files),
            200
        );
        assert_eq!(core::mem::offset_of!(DaemonStatus, backlog_dropped), 160);
        assert_eq!(core::mem::offset_of!(DaemonStatus, recorder_state), 176);
        assert_eq!(core::mem::offset_of!(DaemonStatus, recorder_lost), 192);
        assert_eq!(core::mem::offset_of!(Command, knee_ref_deg), 32);
        assert_eq!(core::mem::offset_of!(Command, mode), 72);
        assert_eq!(core::mem::offset_of!(Command, params_revision), 80);
        assert_eq!(core::mem::size_of::<DamperBridgeStatus>(), 184);
        assert_eq!(core::mem::align_of::<DamperBridgeStatus>(), 8);
        assert_eq!(core::mem::offset_of!(DamperBridgeStatus, current_a), 16);
        assert_eq!(
            core::mem::offset_of!(DamperBridgeStatus, driver_last_errno),
            96
        );
        assert_eq!(core::mem::offset_of!(DamperBridgeStatus, last_step), 104);
        assert_eq!(
            core::mem::offset_of!(DamperBridgeStatus, timeout_after_ns),
            128
        );
        assert_eq!(core::mem::offset_of!(DamperBridgeStatus, e2e_max_ns), 176);
        assert_eq!(core::mem::size_of::<ImuBridgeStatus>(), 176);
        assert_eq!(core::mem::align_of::<ImuBridgeStatus>(), 8);
        assert_eq!(core::mem::offset_of!(ImuBridgeStatus, source), 16);
        assert_eq!(core::mem::offset_of!(ImuBridgeStatus, scans), 24);
        assert_eq!(core::mem::offset_of!(ImuBridgeStatus, last_sequence), 112);
        assert_eq!(core::mem::offset_of!(ImuBridgeStatus, thigh_deg), 128);
        assert_eq!(core::mem::offset_of!(ImuBridgeStatus, publish_max_ns), 168);
    }

    #[test]
    fn absent_knee_flag_becomes_nan() {
        let s = SensorSample::new(1, 10, 5.0, 3.0, SENSOR_FLAG_NO_KNEE);
        assert!(s.to_core().knee_deg.is_nan());
        let s = SensorSample::new(1, 10, 5.0, 3.0, 0);
        assert_eq!(s.to_core().knee_deg, 3.0);
    }

    #[test]
    fn the_axial_load_reaches_the_core_as_sent() {
        let s = SensorSample::new(1, 10, 5.0, 3.0, 0);
        assert!(s.to_core().axial_load_n.is_nan(), "no load cell: NaN");
        let loaded = s.with_axial_load_n(712.5);
        assert_eq!(loaded.layout_version, LAYOUT_VERSION);
        assert_eq!(loaded.to_core().axial_load_n, 712.5);
        // The knee flag does not touch the load.
        let mut no_knee = loaded;
        no_knee.flags = SENSOR_FLAG_NO_KNEE;
        assert_eq!(no_knee.to_core().axial_load_n, 712.5);
        assert!(no_knee.to_core().knee_deg.is_nan());
    }

    #[test]
    fn params_request_round_trips_gait() {
        let g = GaitParams {
            thigh_amplitude_deg: 40.0,
            thigh_offset_deg: 10.0,
            knee_stance_flexion_deg: 10.5,
            knee_stance_extension_deg: 2.5,
            knee_swing_flexion_deg: 36.0,
            knee_swing_extension_deg: None,
            cycle_time_s: 1.1,
            stance_time_s: 0.6,
            knee_offset_deg: 1.0,
        };
        let r = ParamsRequest::new(7, Some(&g), Some(SyncMode::OpenLoop));
        assert_eq!(r.fields, PARAMS_SET_GAIT | PARAMS_SET_MODE);
        assert_eq!(r.gait(), g);
        assert_eq!(SyncMode::from_code(r.mode), Some(SyncMode::OpenLoop));
    }
}
