//! Digests of the commands: what lets a recording keep the sensor stream at
//! full rate and the commands only decimated, and still prove that every
//! command the daemon sent is the one a replay computes.
//!
//! The core is deterministic (it computes every step from the sample's own
//! `t_ns`), so a command is a function of the recorded inputs; what cannot
//! be recomputed is whether the live run really sent that. The recorder
//! hashes every command it is given (sample answers and safe-state
//! timeouts, in step order) with SHA-256 over its wire bytes
//! ([`command_bytes`]: all 96 bytes of the `#[repr(C)]` [`Command`], every
//! field an actuator bridge reads, floats as their bit patterns) and writes
//! one [`DigestMsg`] per block of [`DIGEST_STEPS`] steps on
//! `/rorag/command/digest`. A verifier recomputes the commands of the
//! block's step range and compares the hash; a mismatch names the range.
//!
//! SHA-256 (`sha2`, RustCrypto): the workspace already locks it, it is
//! standard (Python's `hashlib` has it, so a digest can be checked without
//! this crate), and at 96 bytes per step it costs a few microseconds per
//! second of recording on the recorder thread (never on the control loop).
//! The digest guards against a replay that differs (a changed core, a
//! recorder fault), not against forgery: whoever can rewrite the file can
//! rewrite its digests too.

use serde::{Deserialize, Serialize};
use sha2::{Digest as _, Sha256};

use rorag_protocol::Command;

/// Steps per digest block: 1000 = 1 s at 1 kHz (a mismatch is located to
/// within a second; 32 bytes of digest per second cost nothing). A block
/// holds the commands of steps `[k * 1000, (k + 1) * 1000)`; it is also
/// closed at the end of a segment, so every segment carries the digests of
/// its own commands.
pub const DIGEST_STEPS: u64 = 1000;

/// Bytes of [`command_bytes`]: the `Command` payload's size.
pub const COMMAND_BYTES: usize = 96;

/// The wire bytes of a command: its `#[repr(C)]` layout (docs/PROTOCOL.md,
/// `Command`), field by field, little-endian, floats as their IEEE-754 bit
/// patterns (so `-0.0` differs from `0.0` and every NaN payload counts).
/// The destructuring makes a field added to the payload fail to compile
/// until it is hashed.
pub fn command_bytes(c: &Command) -> [u8; COMMAND_BYTES] {
    let Command {
        layout_version,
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
        reserved,
        params_revision,
        gait_phase,
    } = *c;
    let mut b = [0u8; COMMAND_BYTES];
    b[0..4].copy_from_slice(&layout_version.to_le_bytes());
    b[4..8].copy_from_slice(&status.to_le_bytes());
    b[8..16].copy_from_slice(&sequence.to_le_bytes());
    b[16..24].copy_from_slice(&t_ns.to_le_bytes());
    b[24..32].copy_from_slice(&step.to_le_bytes());
    b[32..40].copy_from_slice(&knee_ref_deg.to_bits().to_le_bytes());
    b[40..48].copy_from_slice(&thigh_ref_deg.to_bits().to_le_bytes());
    b[48..56].copy_from_slice(&damper_current_a.to_bits().to_le_bytes());
    b[56..64].copy_from_slice(&omega_rad_s.to_bits().to_le_bytes());
    b[64..72].copy_from_slice(&thigh_filtered_deg.to_bits().to_le_bytes());
    b[72] = mode;
    b[73] = phase_a;
    b[74] = phase_b;
    b[75] = gait_state;
    b[76..80].copy_from_slice(&reserved);
    b[80..88].copy_from_slice(&params_revision.to_le_bytes());
    b[88..96].copy_from_slice(&gait_phase.to_bits().to_le_bytes());
    b
}

/// `/rorag/command/digest` message: the SHA-256 of the wire bytes of every
/// command of steps `first_step..=last_step`, in step order.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DigestMsg {
    /// Step of the first command hashed.
    pub first_step: u64,
    /// Step of the last command hashed.
    pub last_step: u64,
    /// Commands hashed (sample answers and timeouts; fewer than the steps
    /// when parameter changes, dropped samples or recorder drops took some).
    pub commands: u64,
    /// SHA-256, lower-case hex (64 characters).
    pub sha256: String,
}

/// Hashes a block of commands as they come.
#[derive(Debug, Clone, Default)]
pub struct Digester {
    hasher: Sha256,
    first_step: u64,
    last_step: u64,
    commands: u64,
}

impl Digester {
    /// Adds a command (in step order).
    pub fn add(&mut self, c: &Command) {
        if self.commands == 0 {
            self.first_step = c.step;
        }
        self.last_step = c.step;
        self.commands += 1;
        self.hasher.update(command_bytes(c));
    }

    /// Whether `step` falls outside the open block (the block must be
    /// closed before a command of that step is added).
    pub fn ends_before(&self, step: u64) -> bool {
        self.commands > 0 && step / DIGEST_STEPS != self.first_step / DIGEST_STEPS
    }

    /// Closes the open block: its message, or `None` when it is empty.
    pub fn take(&mut self) -> Option<DigestMsg> {
        if self.commands == 0 {
            return None;
        }
        let done = std::mem::take(self);
        Some(DigestMsg {
            first_step: done.first_step,
            last_step: done.last_step,
            commands: done.commands,
            sha256: hex(&done.hasher.finalize()),
        })
    }
}

/// The digest message of `commands` (in step order): what a verifier
/// compares with a recorded [`DigestMsg`].
pub fn digest_of<'a>(commands: impl IntoIterator<Item = &'a Command>) -> Option<DigestMsg> {
    let mut d = Digester::default();
    for c in commands {
        d.add(c);
    }
    d.take()
}

fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(step: u64) -> Command {
        Command {
            layout_version: rorag_protocol::LAYOUT_VERSION,
            step,
            sequence: step - 1,
            t_ns: step * 1_000_000,
            knee_ref_deg: 10.0 + step as f64 * 1e-3,
            damper_current_a: 0.25,
            ..Default::default()
        }
    }

    #[test]
    fn the_bytes_are_the_payload_layout() {
        let c = command(7);
        let b = command_bytes(&c);
        assert_eq!(b.len(), core::mem::size_of::<Command>());
        assert_eq!(&b[24..32], &7u64.to_le_bytes());
        assert_eq!(&b[32..40], &c.knee_ref_deg.to_bits().to_le_bytes());
        assert_eq!(&b[48..56], &0.25f64.to_bits().to_le_bytes());
    }

    #[test]
    fn a_flipped_bit_in_any_command_changes_the_digest() {
        let cs: Vec<Command> = (1..=50).map(command).collect();
        let d = digest_of(&cs).unwrap();
        assert_eq!((d.first_step, d.last_step, d.commands), (1, 50, 50));
        assert_eq!(d.sha256.len(), 64);
        assert_eq!(digest_of(&cs), Some(d.clone()));
        let mut flipped = cs.clone();
        flipped[30].damper_current_a = f64::from_bits(flipped[30].damper_current_a.to_bits() ^ 1);
        assert_ne!(digest_of(&flipped).unwrap().sha256, d.sha256);
        let mut negative_zero = cs.clone();
        negative_zero[3].thigh_ref_deg = -0.0;
        assert_ne!(digest_of(&negative_zero).unwrap().sha256, d.sha256);
    }

    #[test]
    fn blocks_end_at_multiples_of_the_block_length() {
        let mut d = Digester::default();
        assert!(!d.ends_before(5), "an empty block ends nowhere");
        d.add(&command(998));
        assert!(!d.ends_before(999));
        assert!(d.ends_before(1000));
        let m = d.take().unwrap();
        assert_eq!((m.first_step, m.last_step, m.commands), (998, 998, 1));
        assert_eq!(d.take(), None);
    }
}
