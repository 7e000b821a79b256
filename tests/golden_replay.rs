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
//! phase lock as a type-3 loop); by the thigh portrait taking the last
//! peak extension as it is (not averaged); and by the step-cost work
//! (issue 11): the knee template read from its cubic Hermite table
//! (`TemplateTable`), within 4.2e-6 deg of the series on these walks, which
//! moved `knee_ref_deg` by at most 3.7e-6 deg and, through the tracking
//! law, `damper_current_a` by at most 8.5e-5 A, every other column
//! unchanged. Both re-recorded at the merge.
//! The core is libm-only, so the figures are the same on every host.

use std::process::Command;

use sha2::{Digest, Sha256};

/// `(walk stem, mode, sha256 of the replay CSV)`.
const GOLDEN: &[(&str, &str, &str)] = &[
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "open-loop",
        "892f8dc2c14be8fca343a66098d54b6d9bbd30542f680907611ec3c915aa0d5b",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "925d0198b17256a6376d6d3d4a82bb37af5983ecacca675e0208b9e54c683113",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "f7b74cbd5f62b35da3eedd248e85b9b932e6bacf586d22c95051d764ad8d03b6",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "b28a27cddbc2fa1817800c7aee87562a5fe415135d327ac7e1e768e1f6ee76be",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "9da3a0c00224f312e519623bbfd977c0199cd1e04948dbe7568bf636cbaef4f8",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "0ad034d7da9b298ab59cfd9a9490d48cc9d061d46f9f777c8e402f926e016ab7",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "5c6c16343297dca031f2387cdb332e6b9347384c89977bfee68c036ef2f92ec1",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "89a83bf013c860732aa6c08fb39638aecd4ddd7bfaf9ac7e60dc00bda0a554c8",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "e7ddfebf52a758b3339344112115d1313c5fed2cf723c924f9e3ddbcfca47879",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "098fa943d1aa8f4ecd2e270f965ebeeca85b2e9dd3369ffe037b318ce0b0b67a",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "ea748d643be933537be520076458c8778be4acb884de288faeb315a7e1247db1",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "d03b5060ac43ae31e1f76d3a8d4118297a6c6de820e50e2084d8a804bdd536d8",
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
