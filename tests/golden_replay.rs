//! Golden check: `rorag calibrate` then `rorag replay` in every mode on the
//! bundled walks give the outputs recorded here, byte for byte (SHA-256 of
//! the replay CSV). A restructure must leave these unchanged; a deliberate
//! change of the model's behaviour updates them in the same commit, with
//! the reason in its message.
//!
//! History: recorded on the commit before the crate split (issue 10), which
//! left them unchanged; changed once since, by issue 9 (gait state, the
//! wide-range phase lock, the continuous gait phase and two new replay
//! columns, `gait_state` and `gait_phase`) and issue 13 (the time model and
//! the internal-fault check), re-recorded at the merge of those branches; and again by issue 9's
//! second part (the gait phase's learned shape map and half-stride loop,
//! the phase lock's thigh reference about the wearer's swing centre, the
//! phase lock as a type-3 loop); and by the thigh portrait taking the
//! last peak extension as it is (not averaged).
//! The core is libm-only, so the figures are the same on every host.

use std::process::Command;

use sha2::{Digest, Sha256};

/// `(walk stem, mode, sha256 of the replay CSV)`.
const GOLDEN: &[(&str, &str, &str)] = &[
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "open-loop",
        "d3e71a860fdf0bde8725a266b7c52ef882da18b4e41ebf388bee96d876506d9e",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "01958f42fbf9c67b41dc63ec62755ba879d8a4cfc5ebeb1ffb7c99ec3a699ddb",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "48c85970e3affb1decb6844e8c1cf418f6eb755f5ad832b1003e43e6c49c9851",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "00c239dcb076f91da943cd7354bf6d4fac17ca03a5a008cc57076f32efc0843d",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "4bf09b97e4f0163bcda1e5bcd27652e8780318390608b0f1845e09270119abd4",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "b800dd19cba9edc3050bf1c8baa06d598ce3c83a32576fa65cde0a2b26895e46",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "172feac4cab9fcdeb4c427c33181107a9c8791ffe43b47d862e773a3e0b85c46",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "56b5ad74b0c66e1e9547c4285a1e23ff85adfdecdf34e82a81719c1c12904735",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "e6c0a1ea2b7b16e978c9af08ca888bba45b0163355d32d136bdd51a1dab1b3b1",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "602607ca63f9061058e390efa085716a8779fa10b52f95605308326b8f43ac41",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "68e9bf9468dd35fec8d12a30b6f85af2ad80c12123927a2d23abc4157ad159e1",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "dea73f3fd74c2970708c188d9e57c962548c695a7d6747b5459c2502af110126",
    ),
];

fn run(args: &[&std::ffi::OsStr]) {
    let out = Command::new(rorag_suite::rorag_bin())
        .args(args)
        .output()
        .expect("start rorag");
    assert!(
        out.status.success(),
        "rorag {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn replay_outputs_of_the_bundled_walks_are_unchanged_in_every_mode() {
    let Some(data) = rorag_suite::data_dir() else {
        return;
    };
    let dir = rorag_suite::temp_dir("golden");
    let mut differ = Vec::new();
    for (stem, mode, want) in GOLDEN {
        let walk = data.join(format!("{stem}.csv"));
        let config = dir.join(format!("{stem}.toml"));
        if !config.exists() {
            run(&[
                "calibrate".as_ref(),
                "--input".as_ref(),
                walk.as_os_str(),
                "--output".as_ref(),
                config.as_os_str(),
            ]);
        }
        let out = dir.join(format!("{stem}.{mode}.csv"));
        run(&[
            "replay".as_ref(),
            "--config".as_ref(),
            config.as_os_str(),
            "--input".as_ref(),
            walk.as_os_str(),
            "--output".as_ref(),
            out.as_os_str(),
            "--mode".as_ref(),
            mode.as_ref(),
        ]);
        let got = format!("{:x}", Sha256::digest(std::fs::read(&out).unwrap()));
        if got != *want {
            differ.push(format!("{stem} {mode}: {got}"));
        }
    }
    assert!(
        differ.is_empty(),
        "replay outputs changed:\n{}",
        differ.join("\n")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
