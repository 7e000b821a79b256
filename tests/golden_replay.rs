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
//! the phase lock's thigh reference about the wearer's swing centre).
//! The core is libm-only, so the figures are the same on every host.

use std::process::Command;

use sha2::{Digest, Sha256};

/// `(walk stem, mode, sha256 of the replay CSV)`.
const GOLDEN: &[(&str, &str, &str)] = &[
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "open-loop",
        "0faa5178ed6bc31a0b863f440c5d828c5afe9ddc71104d414e7f77d685d28cb6",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "eef6683f590af995c4a4560722160dc817c713096bf2a5e52ac06eb5947b27d7",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "38d7c699ac8ef9f9329271c8104d49473e1525648ef1bbc2181bfd50b2f48cb8",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "9a2f77a18fd37c5b8bf8f8b27fca702878736beabb1131ef73c13bb5d21e0bba",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "cdbb4e6062304103d0adb5d9ff4707ac1e6993307e98a4cc13af029afba17264",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "4c76d166581db6e9ef995796e3b0e979143dafbff2791e4313fa0e2032747012",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "e45a66215215d9b5f8a3f4e475fb65cf16430a321ab849e3ef858d63495222df",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "3b7138c7718b7b9d1d546c013d1da119188d18c216dd8b91062099e54d296b64",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "cac0893579a748737b09160408b8585aebb12dfb90451f4ee4cceabcbcc591d9",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "21ac098d42c440f15e3f24bfb523720ffd0ef47ed2a07293a58aef29f84d668b",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "485dee496aafbd8bc1147504d8c3be67b6edf2fe329b0b7ee39bb8aa5644c02d",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "5dc8382e55de0d240cae3140262e72d4c6f9473e12bf7c52afa5afff19eaa286",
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
