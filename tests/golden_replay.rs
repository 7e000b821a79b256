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
//! phase lock as a type-3 loop).
//! The core is libm-only, so the figures are the same on every host.

use std::process::Command;

use sha2::{Digest, Sha256};

/// `(walk stem, mode, sha256 of the replay CSV)`.
const GOLDEN: &[(&str, &str, &str)] = &[
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "open-loop",
        "cfa5b7c9a72a7baab8cda0b4e9c0f91a7c936b793b1a58cc663ff8cc90cf45e8",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "e8407d90838f55682c0a177ea39c51909536510e0e45301659a4aacbe67e4eeb",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "9cee747490614b25794d4f10ee657d5485803f666265cd36cada12cfe0118198",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "03fbc29f97fc4290dead9831acd15e2d06614dc77b9db74eaf7aea31a148acbe",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "56a36b66716071dc859c1690e62d80b2164d046e3940d07f4e0c388fe1d13bbf",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "6600871d785d9cfeb9e0e847c7ad21f6dfc342b6f5802bed3c3b12a9ea938b7e",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "eeded0e76886972189798bee2557aa85ffe827d9ccb70557368c4db6af16ae2c",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "c8508938ba61d0bf723da9527fcb9f46ff08b09e98b732da2b7d1c3fcf663ab6",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "5c3a3ef8ceac493b860625455ff9cbe4472a46dd7697721bafc53d5783091f24",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "3c4630f5d883bdac46bece23378728ac5ddab087fa84e28d65b73372fa54ae9f",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "d3de51a5c34cff81df41f26bd5626c373c0115fbc57c84fdcae6859fb31d3b10",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "fdc59cff7e497bf4a68f4dd6d3e391d35c89798c206f3c27823bc03d09a58f58",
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
