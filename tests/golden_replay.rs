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
//! phase lock as a type-3 loop); and by the step-cost work (issue 11): the
//! knee template read from its cubic Hermite table (`TemplateTable`), within
//! 4.2e-6 deg of the series on these walks, which moves `knee_ref_deg` by at
//! most 3.7e-6 deg and, through the tracking law, `damper_current_a` by at
//! most 8.5e-5 A; every other column is unchanged.
//! The core is libm-only, so the figures are the same on every host.

use std::process::Command;

use sha2::{Digest, Sha256};

/// `(walk stem, mode, sha256 of the replay CSV)`.
const GOLDEN: &[(&str, &str, &str)] = &[
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "open-loop",
        "1fd2109bf226ad9ff032fa4a2f165fb43518081dbce9aca3b06f72a1f69dbe05",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "715253e48deab2064b5333dc4d2b0011a8fccfae395e76154c740ea4897aa87d",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "13d938e5435fee9d4521d415f9f483bfac7cef4db0c5d54c29ade86055b4a9e9",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "84720ecd281bf0bed6c2064cf91294ba59376d5d9a0fe265db35b6349f5434b6",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "668f99536b6d85b69b8ea38bcf6cab3ff2a00ea9bec9aa8ad17c34806e60c99d",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "762b0b31027a27aed4f86da240b320bef991b2f2d3a6322c2c71e6170c82ba24",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "c2cc5c9df96a67b8cc4e26606f0fe997579bf72e1ea7ea4a9a6d9f825082bba6",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "a3cb5d757815156f5f40acb77877e11dceb270fa7812d3f97b61d4975284b853",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "901d70e4c1b0e257aca66bbf1d058b35de88d321a107f715a98197f7c2702c61",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "60a5a973e050d752f0bbef03a25b27f5a9eea31fd20d6ab3202eca7c06a6ee93",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "2f574333ba3e908da11eb17af5dbd8080f1237eebb6676a1e54c611332dd8958",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "592f2e61dfdaf3df9f4b66f76d6747b27e313a6220cff9c79fc38aef1eefc4c0",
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
