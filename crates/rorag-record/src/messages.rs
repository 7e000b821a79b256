//! The MCAP channels of a recording: one JSON message type per channel, with
//! its JSON Schema derived from the type's serde keys ([`schema_of`]), so the
//! schema a file carries and the messages in it cannot disagree.
//!
//! Channels (`json` but for the CDR batches, log time = the sample's timestamp, or the daemon's
//! `CLOCK_MONOTONIC` for records that answer no sample):
//!
//! | topic | one message per | fields |
//! |---|---|---|
//! | `/rorag/sensor/batch` (default; CDR) | 100 received samples | [`crate::batch`]: the fields of `/rorag/sensor` |
//! | `/rorag/sensor` (`full_rate_commands`) | received sample | `step, sequence, t_ns, thigh_deg, knee_deg, axial_load_n, flags, dropped` |
//! | `/rorag/command` | published command: every timeout, and every sample's (`full_rate_commands`) or every 40th step's (default, [`crate::writer::DECIMATION_STEPS`]) | all of [`Command`] + `timeout`, `mode_name` |
//! | `/rorag/command/digest` | 1000 steps | [`crate::digest::DigestMsg`]: SHA-256 of every command |
//! | `/rorag/timing` | processed sample (decimated as the commands) | `step, sequence, recv_ns, sent_ns, loop_ns, e2e_ns` |
//! | `/rorag/status` | status period | all of [`DaemonStatus`] |
//! | `/rorag/params` | parameter request | the request, the ack's result, message, revision, step |
//!
//! Non-finite angles and loads are written as JSON `null` and read back as
//! NaN (the core treats every non-finite value alike, so replay stays
//! bit-identical). A sensor message of a layout-2 recording has no
//! `axial_load_n`: it reads as NaN, the sensor had no load cell, which is
//! what the daemon of that layout fed the core.
//! The status message is the protocol's [`DaemonStatus`] itself, so a field
//! added to the payload is recorded with it. [`CommandMsg::of`] destructures
//! [`Command`] field by field (the message adds `timeout` and `mode_name`):
//! a field added to the protocol does not compile until the message has it.

use serde::{Deserialize, Deserializer, Serialize};

use rorag_protocol::{
    Command, DaemonStatus, LAYOUT_VERSION, ParamsAck, ParamsRequest, STATUS_TIMEOUT_COMMAND,
    SensorSample,
};

/// Topic names.
pub mod topic {
    /// Sensor samples, one JSON message each (recordings with
    /// `full_rate_commands`).
    pub const SENSOR: &str = "/rorag/sensor";
    /// Sensor samples, full rate, in batches ([`crate::batch`]; default
    /// recordings).
    pub const SENSOR_BATCH: &str = "/rorag/sensor/batch";
    /// Digests of every command ([`crate::digest`]).
    pub const COMMAND_DIGEST: &str = "/rorag/command/digest";
    /// Commands.
    pub const COMMAND: &str = "/rorag/command";
    /// Loop timing.
    pub const TIMING: &str = "/rorag/timing";
    /// Daemon status.
    pub const STATUS: &str = "/rorag/status";
    /// Parameter changes.
    pub const PARAMS: &str = "/rorag/params";
    /// The simulated knee (`rorag sim --plant --record`; its own file,
    /// [`crate::plant`]).
    pub const PLANT: &str = "/rorag/sim/plant";
}

fn nan() -> f64 {
    f64::NAN
}

pub(crate) fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `/rorag/sensor` message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorMsg {
    /// Daemon step.
    pub step: u64,
    /// Sensor sequence number.
    pub sequence: u64,
    /// Sample time, ns.
    pub t_ns: u64,
    /// Thigh angle, degrees (null if non-finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_deg: f64,
    /// Knee angle, degrees (null if non-finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub knee_deg: f64,
    /// Axial load on the pylon, N, compression positive (null if non-finite:
    /// no load cell; absent, so NaN, in recordings of layout 2).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub axial_load_n: f64,
    /// Sensor flags.
    pub flags: u32,
    /// Dropped unanswered: part of a backlog older than one deadline behind
    /// the newest sample (the loop was stalled). Absent in older recordings.
    #[serde(default)]
    pub dropped: bool,
}

impl SensorMsg {
    /// The message of a received sample at daemon step `step` (`dropped`:
    /// part of a stale backlog, not answered).
    pub fn of(sample: &SensorSample, step: u64, dropped: bool) -> Self {
        let SensorSample {
            layout_version: _,
            flags,
            sequence,
            t_ns,
            thigh_deg,
            knee_deg,
            axial_load_n,
        } = *sample;
        Self {
            step,
            sequence,
            t_ns,
            thigh_deg,
            knee_deg,
            axial_load_n,
            flags,
            dropped,
        }
    }

    /// The sample as the daemon received it (of the current layout): what
    /// replay feeds the control loop, so the core sees the same values.
    pub fn sample(&self) -> SensorSample {
        SensorSample::new(
            self.sequence,
            self.t_ns,
            self.thigh_deg,
            self.knee_deg,
            self.flags,
        )
        .with_axial_load_n(self.axial_load_n)
    }
}

/// `/rorag/command` message.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CommandMsg {
    /// Daemon step.
    pub step: u64,
    /// Sequence number of the sample answered.
    pub sequence: u64,
    /// Timestamp of the sample answered, ns.
    pub t_ns: u64,
    /// Knee reference, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub knee_ref_deg: f64,
    /// Thigh reference, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_ref_deg: f64,
    /// Damper current, A.
    #[serde(deserialize_with = "nan_if_null")]
    pub damper_current_a: f64,
    /// `W1`, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega_rad_s: f64,
    /// Filtered thigh, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_filtered_deg: f64,
    /// Mode code.
    pub mode: u8,
    /// Mode name.
    pub mode_name: String,
    /// Flag A.
    pub phase_a: u8,
    /// Flag B.
    pub phase_b: u8,
    /// Status bits.
    pub status: u32,
    /// Gait state code (0 standing, 1 starting, 2 walking); absent (0) in
    /// recordings of layout 1.
    #[serde(default)]
    pub gait_state: u8,
    /// Gait phase, `[0, 1)` (null if non-finite; NaN in layout-1 files).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub gait_phase: f64,
    /// True for a deadline (safe-state) command.
    pub timeout: bool,
    /// Parameter revision.
    pub params_revision: u64,
}

impl CommandMsg {
    /// The message of a published command (every field of [`Command`] but
    /// its layout version and padding; the destructuring keeps the two in step).
    pub fn of(c: &Command) -> Self {
        let Command {
            layout_version: _,
            status,
            sequence,
            t_ns,
            step,
            knee_ref_deg,
            thigh_ref_deg,
            damper_current_a,
            omega_rad_s,
            thigh_filtered_deg,
            mode,
            phase_a,
            phase_b,
            gait_state,
            reserved: _,
            params_revision,
            gait_phase,
        } = *c;
        Self {
            step,
            sequence,
            t_ns,
            knee_ref_deg,
            thigh_ref_deg,
            damper_current_a,
            omega_rad_s,
            thigh_filtered_deg,
            mode,
            mode_name: rorag_core::SyncMode::from_code(mode)
                .map_or("?", |m| m.name())
                .to_string(),
            phase_a,
            phase_b,
            status,
            gait_state,
            gait_phase,
            timeout: status & STATUS_TIMEOUT_COMMAND != 0,
            params_revision,
        }
    }

    /// The core output this command carried (the daemon's own bits above
    /// the core's are left in `status`; an unknown mode or gait-state code
    /// reads as the default one). What an offline figure of a live run, such
    /// as the demo's closed-loop metrics, is computed on.
    pub fn output(&self) -> rorag_core::Output {
        rorag_core::Output {
            t_ns: self.t_ns,
            thigh_ref_deg: self.thigh_ref_deg,
            knee_ref_deg: self.knee_ref_deg,
            damper_current_a: self.damper_current_a,
            omega_rad_s: self.omega_rad_s,
            thigh_filtered_deg: self.thigh_filtered_deg,
            phase_a: self.phase_a != 0,
            phase_b: self.phase_b != 0,
            mode: rorag_core::SyncMode::from_code(self.mode).unwrap_or_default(),
            status: rorag_core::Status(self.status),
            gait_state: rorag_core::GaitState::from_code(self.gait_state).unwrap_or_default(),
            gait_phase: self.gait_phase,
        }
    }
}

/// `/rorag/command` in a default (decimated) recording: CDR, `ros2msg`
/// schema [`COMMAND_CDR_SCHEMA`], the fields of [`CommandMsg`] but
/// `mode_name` (the `mode` code is there), in an order that needs no
/// padding. Foxglove plots it by the same paths as the JSON form
/// (`/rorag/command.knee_ref_deg`); measured on the demo's 1 kHz run, one
/// message in 20 steps costs 30 % less than as JSON (no keys, binary
/// floats), what keeps a default recording within 80 MB an hour.
pub mod command_cdr {
    use super::CommandMsg;
    use rorag_protocol::Command;

    /// The schema's name.
    pub const SCHEMA_NAME: &str = "rorag/msg/Command";

    /// Bytes of a message: the CDR encapsulation header and the fields.
    pub const BYTES: usize = 4 + 89;

    /// The CDR encapsulation header of a little-endian plain CDR message.
    const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

    /// The message of a command.
    pub fn encode(c: &Command) -> [u8; BYTES] {
        let m = CommandMsg::of(c);
        let mut b = [0u8; BYTES];
        b[..4].copy_from_slice(&CDR_LE);
        let body = &mut b[4..];
        let mut put = |at: usize, bytes: &[u8]| body[at..at + bytes.len()].copy_from_slice(bytes);
        put(0, &m.step.to_le_bytes());
        put(8, &m.sequence.to_le_bytes());
        put(16, &m.t_ns.to_le_bytes());
        put(24, &m.knee_ref_deg.to_bits().to_le_bytes());
        put(32, &m.thigh_ref_deg.to_bits().to_le_bytes());
        put(40, &m.damper_current_a.to_bits().to_le_bytes());
        put(48, &m.omega_rad_s.to_bits().to_le_bytes());
        put(56, &m.thigh_filtered_deg.to_bits().to_le_bytes());
        put(64, &[m.mode, m.phase_a, m.phase_b, m.gait_state]);
        put(68, &m.status.to_le_bytes());
        put(72, &m.gait_phase.to_bits().to_le_bytes());
        put(80, &m.params_revision.to_le_bytes());
        put(88, &[u8::from(m.timeout)]);
        b
    }

    /// The command message of a CDR message; an error says what is wrong.
    pub fn decode(data: &[u8]) -> Result<CommandMsg, String> {
        if data.len() != BYTES || data[..4] != CDR_LE {
            return Err(format!(
                "{} bytes, not a {BYTES}-byte little-endian CDR command",
                data.len()
            ));
        }
        let body = &data[4..];
        let u64_at = |at: usize| {
            let mut w = [0u8; 8];
            w.copy_from_slice(&body[at..at + 8]);
            u64::from_le_bytes(w)
        };
        let f64_at = |at: usize| f64::from_bits(u64_at(at));
        let mode = body[64];
        Ok(CommandMsg {
            step: u64_at(0),
            sequence: u64_at(8),
            t_ns: u64_at(16),
            knee_ref_deg: f64_at(24),
            thigh_ref_deg: f64_at(32),
            damper_current_a: f64_at(40),
            omega_rad_s: f64_at(48),
            thigh_filtered_deg: f64_at(56),
            mode,
            mode_name: rorag_core::SyncMode::from_code(mode)
                .map_or("?", |m| m.name())
                .to_string(),
            phase_a: body[65],
            phase_b: body[66],
            gait_state: body[67],
            status: u32::from_le_bytes([body[68], body[69], body[70], body[71]]),
            gait_phase: f64_at(72),
            params_revision: u64_at(80),
            timeout: body[88] != 0,
        })
    }
}

/// The `ros2msg` schema of [`command_cdr`].
pub const COMMAND_CDR_SCHEMA: &str = "# rorag command (rorag_record::messages::command_cdr, docs/PROTOCOL.md)\n\
uint64 step\n\
uint64 sequence\n\
uint64 t_ns\n\
float64 knee_ref_deg\n\
float64 thigh_ref_deg\n\
float64 damper_current_a\n\
float64 omega_rad_s\n\
float64 thigh_filtered_deg\n\
uint8 mode\n\
uint8 phase_a\n\
uint8 phase_b\n\
uint8 gait_state\n\
uint32 status\n\
float64 gait_phase\n\
uint64 params_revision\n\
bool timeout\n";

/// `/rorag/timing` message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingMsg {
    /// Daemon step.
    pub step: u64,
    /// Sequence number.
    pub sequence: u64,
    /// Sample taken from the subscriber, ns (monotonic).
    pub recv_ns: u64,
    /// Command sent, ns (monotonic).
    pub sent_ns: u64,
    /// `sent_ns - recv_ns`.
    pub loop_ns: u64,
    /// `sent_ns - t_ns` (sensor stamp to command; includes the IPC hop).
    pub e2e_ns: u64,
}

/// `/rorag/params` message.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParamsMsg {
    /// Daemon step the change took effect at.
    pub step: u64,
    /// Request id.
    pub request_id: u64,
    /// `PARAMS_SET_*` bits.
    pub fields: u32,
    /// `At`.
    pub thigh_amplitude_deg: f64,
    /// `ht`.
    pub thigh_offset_deg: f64,
    /// `Ak1`.
    pub knee_stance_flexion_deg: f64,
    /// `Ak2`.
    pub knee_stance_extension_deg: f64,
    /// `Ak3`.
    pub knee_swing_flexion_deg: f64,
    /// `T`.
    pub cycle_time_s: f64,
    /// `T2`.
    pub stance_time_s: f64,
    /// Knee offset.
    pub knee_offset_deg: f64,
    /// Mode code.
    pub mode: u8,
    /// `ACK_*` result.
    pub result: u32,
    /// Refusal reason.
    pub message: String,
    /// Revision after the request.
    pub params_revision: u64,
}

impl ParamsMsg {
    /// The message of a handled parameter request.
    pub fn of(r: &ParamsRequest, a: &ParamsAck) -> Self {
        Self {
            step: a.step,
            request_id: r.request_id,
            fields: r.fields,
            thigh_amplitude_deg: r.thigh_amplitude_deg,
            thigh_offset_deg: r.thigh_offset_deg,
            knee_stance_flexion_deg: r.knee_stance_flexion_deg,
            knee_stance_extension_deg: r.knee_stance_extension_deg,
            knee_swing_flexion_deg: r.knee_swing_flexion_deg,
            cycle_time_s: r.cycle_time_s,
            stance_time_s: r.stance_time_s,
            knee_offset_deg: r.knee_offset_deg,
            mode: r.mode,
            result: a.result,
            message: a.message_str().to_string(),
            params_revision: a.params_revision,
        }
    }

    /// The request this message records.
    pub fn request(&self) -> ParamsRequest {
        ParamsRequest {
            layout_version: LAYOUT_VERSION,
            fields: self.fields,
            request_id: self.request_id,
            thigh_amplitude_deg: self.thigh_amplitude_deg,
            thigh_offset_deg: self.thigh_offset_deg,
            knee_stance_flexion_deg: self.knee_stance_flexion_deg,
            knee_stance_extension_deg: self.knee_stance_extension_deg,
            knee_swing_flexion_deg: self.knee_swing_flexion_deg,
            cycle_time_s: self.cycle_time_s,
            stance_time_s: self.stance_time_s,
            knee_offset_deg: self.knee_offset_deg,
            mode: self.mode,
            reserved: [0; 7],
        }
    }
}

/// `/rorag/status` message: the [`DaemonStatus`] payload itself (its
/// `serde` form: every field but the layout version and the padding).
pub type StatusMsg = DaemonStatus;

/// JSON Schema (draft 2020-12) of message type `T`, derived from the keys
/// and value kinds of `T::default()` as serde writes it: integers are
/// `integer`, floats `number` or `null` (non-finite), strings `string`,
/// booleans `boolean`; every key is required.
pub fn schema_of<T: Serialize + Default>(title: &str) -> Vec<u8> {
    let value = serde_json::to_value(T::default()).unwrap_or_default();
    let mut props = serde_json::Map::new();
    let mut names = Vec::new();
    if let serde_json::Value::Object(fields) = value {
        for (name, v) in fields {
            let t = match v {
                serde_json::Value::Number(n) if n.is_f64() => {
                    serde_json::json!({ "type": ["number", "null"] })
                }
                serde_json::Value::Number(_) => serde_json::json!({ "type": "integer" }),
                serde_json::Value::Bool(_) => serde_json::json!({ "type": "boolean" }),
                serde_json::Value::String(_) => serde_json::json!({ "type": "string" }),
                _ => serde_json::json!({}),
            };
            props.insert(name.clone(), t);
            names.push(name);
        }
    }
    serde_json::to_vec(&serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": props,
        "required": names,
    }))
    .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema_props(bytes: &[u8]) -> (Vec<String>, serde_json::Value) {
        let v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
        let required = v["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect();
        (required, v["properties"].clone())
    }

    fn keys_of<T: Serialize>(value: &T) -> Vec<String> {
        let serde_json::Value::Object(m) = serde_json::to_value(value).unwrap() else {
            panic!("not an object")
        };
        m.keys().cloned().collect()
    }

    #[test]
    fn every_schema_names_exactly_the_serde_keys_of_a_real_message() {
        let command = Command {
            status: STATUS_TIMEOUT_COMMAND,
            knee_ref_deg: f64::NAN,
            ..Default::default()
        };
        let status = DaemonStatus {
            samples: 3,
            ..Default::default()
        };
        let cases: [(Vec<u8>, Vec<String>); 3] = [
            (
                schema_of::<CommandMsg>("c"),
                keys_of(&CommandMsg::of(&command)),
            ),
            (schema_of::<StatusMsg>("s"), keys_of(&status)),
            (
                schema_of::<SensorMsg>("x"),
                keys_of(&SensorMsg {
                    thigh_deg: 1.5,
                    ..Default::default()
                }),
            ),
        ];
        for (schema, keys) in cases {
            let (mut required, props) = schema_props(&schema);
            required.sort();
            let mut keys = keys;
            keys.sort();
            assert_eq!(required, keys);
            assert_eq!(props.as_object().unwrap().len(), keys.len());
        }
    }

    /// The `/rorag/status` keys recordings, `docs/PROTOCOL.md` and the
    /// Python reader know: every [`DaemonStatus`] field but the layout
    /// version and the padding.
    #[test]
    fn status_message_keys_are_the_payload_fields() {
        let mut keys = keys_of(&DaemonStatus::default());
        keys.sort();
        let mut expected = [
            "sensor_stale",
            "t_ns",
            "samples",
            "rejected",
            "malformed",
            "sequence_lost",
            "deadline_misses",
            "commands",
            "command_failures",
            "recorder_drops",
            "params_applied",
            "params_refused",
            "params_revision",
            "loop_p50_ns",
            "loop_p99_ns",
            "loop_max_ns",
            "e2e_p50_ns",
            "e2e_p99_ns",
            "e2e_max_ns",
            "last_sequence",
            "backlog_dropped",
            "deadline_late_max_ns",
            "recorder_state",
            "live_state",
            "recorder_bytes",
            "recorder_lost",
            "recorder_deleted_files",
        ];
        expected.sort();
        assert_eq!(keys, expected);
    }

    #[test]
    fn status_round_trips_and_layout_1_statuses_read() {
        let status = DaemonStatus {
            layout_version: LAYOUT_VERSION,
            samples: 7,
            recorder_lost: 2,
            t_ns: 11,
            ..Default::default()
        };
        let text = serde_json::to_string(&status).unwrap();
        let back: StatusMsg = serde_json::from_str(&text).unwrap();
        assert_eq!(back, status);
        // Layout 1 lacked the last five fields.
        let mut old: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&text).unwrap();
        for k in [
            "backlog_dropped",
            "deadline_late_max_ns",
            "recorder_state",
            "recorder_bytes",
            "recorder_lost",
        ] {
            old.remove(k);
        }
        let back: StatusMsg = serde_json::from_value(serde_json::Value::Object(old)).unwrap();
        assert_eq!((back.samples, back.recorder_lost), (7, 0));
    }

    #[test]
    fn angles_are_nullable_numbers_and_counters_integers() {
        let (_, props) = schema_props(&schema_of::<CommandMsg>("c"));
        assert_eq!(
            props["knee_ref_deg"]["type"],
            serde_json::json!(["number", "null"])
        );
        assert_eq!(props["step"]["type"], "integer");
        assert_eq!(props["timeout"]["type"], "boolean");
        assert_eq!(props["mode_name"]["type"], "string");
    }

    #[test]
    fn sensor_messages_carry_the_load_and_layout_2_ones_read_as_no_load_cell() {
        let sample = SensorSample::new(4, 1_000, 12.5, 3.25, 0).with_axial_load_n(640.5);
        let msg = SensorMsg::of(&sample, 9, false);
        let text = serde_json::to_string(&msg).unwrap();
        assert!(text.contains("\"axial_load_n\":640.5"), "{text}");
        let back: SensorMsg = serde_json::from_str(&text).unwrap();
        assert_eq!(back.sample(), sample);
        assert_eq!(back.step, 9);
        // No load cell: null on the wire, NaN back.
        let none = SensorMsg::of(&SensorSample::new(5, 2_000, 1.0, 2.0, 0), 10, false);
        let text = serde_json::to_string(&none).unwrap();
        assert!(text.contains("\"axial_load_n\":null"), "{text}");
        let back: SensorMsg = serde_json::from_str(&text).unwrap();
        assert!(back.sample().axial_load_n.is_nan());
        // A layout-2 message, as those files hold it.
        let old =
            r#"{"step":3,"sequence":2,"t_ns":5000,"thigh_deg":1.5,"knee_deg":null,"flags":1}"#;
        let back: SensorMsg = serde_json::from_str(old).unwrap();
        assert!(back.axial_load_n.is_nan());
        assert!(back.knee_deg.is_nan() && !back.dropped);
        assert_eq!(back.sample().layout_version, LAYOUT_VERSION);
    }

    #[test]
    fn a_command_message_gives_back_the_core_output_it_carried() {
        let mut g = rorag_core::Generator::new(&rorag_core::Config::default()).unwrap();
        let mut out = g.process(rorag_core::Sample {
            t_ns: 1_000_000,
            thigh_deg: 12.0,
            knee_deg: 4.0,
            axial_load_n: f64::NAN,
        });
        for k in 2..1500u64 {
            let t = k as f64 * 1e-3;
            out = g.process(rorag_core::Sample {
                t_ns: k * 1_000_000,
                thigh_deg: 10.0 + 20.0 * (2.0 * core::f64::consts::PI * t / 1.1).cos(),
                knee_deg: 4.0,
                axial_load_n: 500.0,
            });
        }
        let c = Command::from_output(&out, 7, 8, 0, 0);
        assert_eq!(CommandMsg::of(&c).output(), out);
    }

    #[test]
    fn a_cdr_command_reads_back_as_the_json_one_bit_for_bit() {
        let c = Command {
            step: 40,
            sequence: 39,
            t_ns: 123_456_789,
            knee_ref_deg: f64::from_bits(0x7ff8_0000_0000_0003),
            thigh_ref_deg: -0.0,
            damper_current_a: 0.1 + 0.2,
            omega_rad_s: 5.7,
            thigh_filtered_deg: 12.0,
            mode: 3,
            phase_a: 1,
            gait_state: 2,
            status: STATUS_TIMEOUT_COMMAND | 5,
            gait_phase: 0.25,
            params_revision: 7,
            ..Default::default()
        };
        let bytes = command_cdr::encode(&c);
        let back = command_cdr::decode(&bytes).unwrap();
        let json = CommandMsg::of(&c);
        assert_eq!(back.knee_ref_deg.to_bits(), c.knee_ref_deg.to_bits());
        assert_eq!(back.thigh_ref_deg.to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            (back.step, back.status, back.timeout, &back.mode_name),
            (json.step, json.status, true, &json.mode_name)
        );
        assert!(crate::steps::command_matches(&c, &back));
        assert!(command_cdr::decode(&bytes[..50]).is_err());
    }

    #[test]
    fn non_finite_angles_round_trip_as_nan() {
        let c = Command {
            knee_ref_deg: f64::INFINITY,
            ..Default::default()
        };
        let text = serde_json::to_string(&CommandMsg::of(&c)).unwrap();
        assert!(text.contains("\"knee_ref_deg\":null"), "{text}");
        let back: CommandMsg = serde_json::from_str(&text).unwrap();
        assert!(back.knee_ref_deg.is_nan());
    }
}
