//! IPC payload decoding into the control loop: arbitrary bytes
//! read as the `repr(C)` payloads a client may publish (`SensorSample`,
//! 48 bytes; `ParamsRequest`, 88 bytes; native byte order, as iceoryx2
//! shares them), fed to `ControlLoop::on_sample` / `on_params`, interleaved
//! with receive-clock advances and sensor deadlines (`on_deadline`).
//!
//! Every bit pattern of these payloads is a value of the type (integers and
//! floats only), so decoding cannot fail; what must hold is the loop's
//! answer. Asserts: no panic; a sample of another layout is refused (`None`,
//! counted malformed), any other gets a command of the current layout with
//! finite values, `omega > 0`, the current within `[i_min_a, i_max_a]` and
//! `i_safe_a` under SAFE_STATE; a parameter request gets an ack with its id,
//! a known result code, a message when refused, and the parameter revision
//! advances exactly when it is applied; a timeout command is the safe state.

#![no_main]

use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use rorag_core::{Config, Generator, Status, SyncMode};
use rorag_daemon::control::ControlLoop;
use rorag_protocol::{
    ACK_APPLIED, ACK_MALFORMED, Command, LAYOUT_VERSION, ParamsRequest, STATUS_TIMEOUT_COMMAND,
    SensorSample,
};

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_ne_bytes(b[at..at + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_ne_bytes(b[at..at + 8].try_into().unwrap())
}
fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_bits(u64_at(b, at))
}

/// `SensorSample` from its 48 `repr(C)` bytes.
fn sensor(b: &[u8; 48]) -> SensorSample {
    SensorSample {
        layout_version: u32_at(b, 0),
        flags: u32_at(b, 4),
        sequence: u64_at(b, 8),
        t_ns: u64_at(b, 16),
        thigh_deg: f64_at(b, 24),
        knee_deg: f64_at(b, 32),
        axial_load_n: f64_at(b, 40),
    }
}

/// `ParamsRequest` from its 88 `repr(C)` bytes.
fn params(b: &[u8; 88]) -> ParamsRequest {
    ParamsRequest {
        layout_version: u32_at(b, 0),
        fields: u32_at(b, 4),
        request_id: u64_at(b, 8),
        thigh_amplitude_deg: f64_at(b, 16),
        thigh_offset_deg: f64_at(b, 24),
        knee_stance_flexion_deg: f64_at(b, 32),
        knee_stance_extension_deg: f64_at(b, 40),
        knee_swing_flexion_deg: f64_at(b, 48),
        cycle_time_s: f64_at(b, 56),
        stance_time_s: f64_at(b, 64),
        knee_offset_deg: f64_at(b, 72),
        mode: b[80],
        reserved: b[81..88].try_into().unwrap(),
    }
}

fn check_command(lp: &ControlLoop, c: &Command) {
    let cfg = lp.generator().config();
    let d = &cfg.damper;
    assert_eq!(c.layout_version, LAYOUT_VERSION);
    for v in [
        c.knee_ref_deg,
        c.thigh_ref_deg,
        c.damper_current_a,
        c.omega_rad_s,
        c.thigh_filtered_deg,
        c.gait_phase,
    ] {
        assert!(v.is_finite(), "non-finite command value {c:?}");
    }
    assert!(c.omega_rad_s > 0.0, "{c:?}");
    assert!(
        (d.i_min_a..=d.i_max_a).contains(&c.damper_current_a),
        "current outside [i_min_a, i_max_a]: {c:?}"
    );
    if Status(c.status).has(Status::SAFE_STATE) {
        assert_eq!(c.damper_current_a, d.i_safe_a, "{c:?}");
    }
    assert!(SyncMode::from_code(c.mode).is_some());
}

fn run(u: &mut Unstructured) -> Result<()> {
    let mut cfg = Config::default();
    cfg.sync.mode = SyncMode::ALL[u.int_in_range(0..=SyncMode::ALL.len() - 1)?];
    let generator = Generator::new(&cfg).expect("the default config is valid");
    let deadline_ns = 20_000_000;
    let mut now_ns: u64 = u.arbitrary::<u32>()? as u64;
    let mut lp = ControlLoop::new(generator, deadline_ns, now_ns);
    let mut t_ns: u64 = now_ns;
    let mut sequence: u64 = 0;
    while !u.is_empty() {
        match u.int_in_range(0u8..=9)? {
            // A sample of plausible shape: the current layout, stamps
            // following the receive clock, angles raw from the bytes.
            0..=4 => {
                let mut b = [0u8; 48];
                u.fill_buffer(&mut b)?;
                let mut s = sensor(&b);
                s.layout_version = LAYOUT_VERSION;
                let step_ns = u64::from(u.arbitrary::<u16>()?) * 100;
                now_ns = now_ns.saturating_add(step_ns);
                t_ns = t_ns.saturating_add(step_ns);
                sequence += 1;
                s.t_ns = t_ns;
                s.sequence = sequence;
                s.flags &= 0b11;
                if u.arbitrary::<bool>()? {
                    s.thigh_deg = f64::from(u.arbitrary::<i16>()?) / 200.0;
                    s.knee_deg = f64::from(u.arbitrary::<u16>()?) / 1000.0;
                    s.axial_load_n = if u.arbitrary::<bool>()? {
                        f64::from(u.arbitrary::<i16>()?) / 10.0
                    } else {
                        f64::NAN
                    };
                }
                let c = lp.on_sample(&s, now_ns).expect("current layout is answered");
                check_command(&lp, &c);
                assert_eq!(c.sequence, s.sequence);
            }
            // Any 48 bytes at all as a sample.
            5 => {
                let mut b = [0u8; 48];
                u.fill_buffer(&mut b)?;
                let s = sensor(&b);
                now_ns = now_ns.saturating_add(u64::from(u.arbitrary::<u16>()?));
                let malformed = lp.counters().malformed;
                match lp.on_sample(&s, now_ns) {
                    Some(c) => {
                        assert_eq!(s.layout_version, LAYOUT_VERSION);
                        check_command(&lp, &c);
                    }
                    None => {
                        assert_ne!(s.layout_version, LAYOUT_VERSION);
                        assert_eq!(lp.counters().malformed, malformed + 1);
                    }
                }
            }
            // A parameter request, raw or with a valid header.
            6 | 7 => {
                let mut b = [0u8; 88];
                u.fill_buffer(&mut b)?;
                let mut r = params(&b);
                if u.arbitrary::<bool>()? {
                    r.layout_version = LAYOUT_VERSION;
                    r.fields &= 0b11;
                    r.mode %= 5;
                }
                let revision = lp.params_revision();
                let before = lp.generator().config().clone();
                let ack = lp.on_params(&r);
                assert_eq!(ack.request_id, r.request_id);
                assert!(ack.result <= ACK_MALFORMED, "{}", ack.result);
                if ack.result == ACK_APPLIED {
                    assert_eq!(lp.params_revision(), revision + 1);
                } else {
                    assert_eq!(lp.params_revision(), revision);
                    assert!(!ack.message_str().is_empty(), "a refusal says why");
                    assert!(lp.generator().config() == &before, "refused = unchanged");
                }
                lp.generator().config().validate().expect("config in force is valid");
            }
            // The receive clock advances; the deadline fires when due.
            _ => {
                now_ns = now_ns.saturating_add(u64::from(u.arbitrary::<u32>()?) * 10);
                if lp.deadline_due(now_ns) {
                    let c = lp.on_deadline(now_ns);
                    check_command(&lp, &c);
                    assert!(Status(c.status).has(Status::SAFE_STATE));
                    assert_ne!(c.status & STATUS_TIMEOUT_COMMAND, 0);
                }
            }
        }
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(&mut Unstructured::new(data));
});
