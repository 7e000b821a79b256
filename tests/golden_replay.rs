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
        "8a1f9c0425032f27a1fe7cde2b9c87df9fd07a19c83bd88a2ba90b387b238f08",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "6765b9c92ea91a31098181e210d5b3d0a1cf42656224f7e55aa77f70361a8daa",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "6944f75216280031668b647f744b787dcc0deeca8d42b8bb1a0154baa321e385",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "dc2ff3fd877eea733b92b69933d8880b7631e45142fa2d570641144f635a54c7",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "d10bfa4d50fc7c4f848015b9171ce4436dbd0a79282f4f897c8aecce89245845",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "1477b9ab14f72916e2a08a13f36718d32809b3997c720dda15e53299baf8890c",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "299e594ecc6d1eab451a272a87f5a81f5d99d0cd75c18a3549fde878c8bf8ded",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "580cde4ef77e64468d07cfb165b54a2bf09a370416703bd0ce19aeca9d437644",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "8bf43c635fcbf1af23966a2954058bb3d7c186536167947d3e234db36a409cac",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "6a6211b1da9788d3083865316742b4a94e8a2e9776f8e0ba3767b41dc429ae9b",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "a38a58b354d9538b471e19c57341a24e5d4b4b81bb295e3c5ff13f70536a76f1",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "8834cafb5e8f73e440baa6417f9dbc6fd8d8c6749bc528e5f461a5811ca5e36b",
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
    "2a20e1f0865142aaf3e5d8e3060bdf0f047c425af91fb40d1796c1a4db28c5e2";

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
