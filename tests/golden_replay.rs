//! Golden check: `rorag calibrate` then `rorag replay` in every mode on the
//! bundled walks give the outputs recorded here, byte for byte (SHA-256 of
//! the replay CSV). A restructure must leave these unchanged; a deliberate
//! change of the model's behaviour updates them in the same commit, with
//! the reason in its message (the history of each change is the commit
//! log's). The core is libm-only, so the figures are the same on every host.
//!
//! A second check hashes a real walk made to take the status paths the
//! plain walks never take (a stop, standing, the stance hold, a sensor gap,
//! a reject burst and its safe state, a missing knee while walking), each
//! asserted present in the output it hashes.

use std::process::Command;

use sha2::{Digest, Sha256};

/// `(walk stem, mode, sha256 of the replay CSV)`.
const GOLDEN: &[(&str, &str, &str)] = &[
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "open-loop",
        "c20050924505bbf3feab05468dc0c541c6ee57d9cc9681f82bd4e83f4c21b8cb",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "9ed0af32a3424dd5be750813eacbb88e861757b616970ed48ef66302ae8f7f81",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "76bca7c675a3f5ebcc7955edaa67eb12a688db4b5cdc845e819e92b7dcbc97e1",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "9b89f77beb0ac004eba93f0814a804432b44cbb032f1886a80238bb6a615fd77",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "4a9fe7a5095c9bb433bc978c3a32fbf24982538c4ff53258f7771782d903a4cb",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "7148efaea7874e7582fdd0c61ad4190c806475299bc0444283d2db2ea17b3f6d",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "26e805a50b6035dec6d3f0e15129dbd332be76429b2574e85610fea3afa2906f",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "7f18fc932b26b6bdf7394ffeb5974f31ea2cb559f4fcfda757214bad1faba501",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "54623b57624247367df8abe0dc70b8f4405a039bd49d5fc221c07c13e2ae7d03",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "04c2703c11f8f4b357b837f16d7942914541b6a9241889cd3014f2555c792e0d",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "ec522ac8ba622732ece3f37173aa1b69a36f3a91ed5b93ba613c70c2e8612db0",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "8995b9ca5de6adec919b5c828d58a5117bcd1a51a694f3f3fa01b26197204d3c",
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
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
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

/// The status paths the plain walks never take, hashed: the NONAN middle
/// walk (calibrated on it as recorded) with 6 s of quiet standing at the
/// first mid-stance after 20 s (a stop, standing, a restart, the stance
/// hold), a sensor gap of 150 ms (`GAP`, longer than `max_gap_s`), a burst of
/// 25 NaN thigh samples (`REJECTED`, then the safe state at the burst
/// limit) and 50 samples without a knee angle while walking
/// (`KNEE_MISSING`), replayed in the default mode. Each path is asserted
/// present in the output it hashes, so the hash guards it.
const STATUS_PATHS_SHA256: &str =
    "f838a14d66fa3220df64177042e197f870337d5a42f9812c1952e30c7cdd63d2";

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn every_status_path_is_hashed() {
    use rorag_core::Status;
    let Some(data) = rorag_suite::data_dir() else {
        return;
    };
    let dir = rorag_suite::temp_dir("golden-status");
    let source = data.join("nonan_gaitprint_middle_right.csv");
    let w = rorag_suite::load_csv(&source).expect("walk");
    let knee = w.knee_deg.clone().expect("knee column");
    let stop = rorag_analysis::scenario::stop_and_go(
        &w.t_s,
        &w.thigh_deg,
        &knee,
        20.0,
        6.0,
        &rorag_analysis::scenario::Sway::default(),
    )
    .expect("a mid-stance after 20 s");
    let mut walk = rorag_formats::walk::Walk {
        t_s: Vec::new(),
        thigh_deg: Vec::new(),
        knee_deg: Some(Vec::new()),
        axial_load_n: None,
    };
    for (k, &t) in stop.t_s.iter().enumerate() {
        if (36.0..36.15).contains(&t) {
            continue; // the sensor gap
        }
        let burst = (40.0..40.125).contains(&t); // 25 samples at 200 Hz
        let no_knee = (44.0..44.25).contains(&t);
        walk.t_s.push(t);
        walk.thigh_deg
            .push(if burst { f64::NAN } else { stop.thigh_deg[k] });
        walk.knee_deg
            .as_mut()
            .unwrap()
            .push(if no_knee { f64::NAN } else { stop.knee_deg[k] });
    }
    let input = dir.join("status_paths.csv");
    rorag_formats::walk::write_csv(&input, &walk).expect("write the walk");
    let config = dir.join("middle.toml");
    let out = dir.join("status_paths.replay.csv");
    run(&[
        "calibrate".as_ref(),
        "--input".as_ref(),
        source.as_os_str(),
        "--output".as_ref(),
        config.as_os_str(),
    ]);
    run(&[
        "replay".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
        "--input".as_ref(),
        input.as_os_str(),
        "--output".as_ref(),
        out.as_os_str(),
    ]);
    let text = std::fs::read_to_string(&out).unwrap();
    let status_col = rorag_formats::replay::REPLAY_COLUMN_NAMES
        .iter()
        .position(|&c| c == "status")
        .unwrap();
    let seen = text.lines().skip(1).fold(0u32, |acc, l| {
        acc | l
            .split(',')
            .nth(status_col)
            .unwrap()
            .parse::<u32>()
            .unwrap()
    });
    for (bit, name) in [
        (Status::STANDING, "STANDING"),
        (Status::STANCE_HOLD, "STANCE_HOLD"),
        (Status::GAP, "GAP"),
        (Status::REJECTED, "REJECTED"),
        (Status::SAFE_STATE, "SAFE_STATE"),
        (Status::KNEE_MISSING, "KNEE_MISSING"),
    ] {
        assert!(seen & bit != 0, "the status path {name} is not taken");
    }
    let got = format!("{:x}", Sha256::digest(text.as_bytes()));
    assert_eq!(got, STATUS_PATHS_SHA256, "the status-path replay changed");
    let _ = std::fs::remove_dir_all(&dir);
}
