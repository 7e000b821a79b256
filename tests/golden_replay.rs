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
        "c225ad0afc7e263633b5cd35d6bc5e25f644ec5a6f0fc242dc356321e62af99a",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "ff7590cb8a5d2efa8d3a7b54735d0c00c15cd994127cade8a64670228214d3c7",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "d4df706fa88a578ab144bfcfd6149a730a3445ea2fe62111a3b2ff5cce0da5de",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "964d385a2fbb8c04ffe32bfe93e0cb2e6f2ad40dc6953a253290c26530136257",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "d9b6af3f72c5ace413917e7c312fdd6e4c46aee89b83d08e378638a8b0f8527e",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "5344a023c4648ddb4c92da1a04a971a1c18ef0115a38a591153d2ae2c1d14f11",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "5789abe0e931ca78be8a2ae27bd718e1aaa06a317f645309b3d011ed064eb418",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "aa112f3b9d11e837bf9fc2b4104b697358baa8fd2884f33c53f4b80a7f833228",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "5ce4efe2d4290b9f0566e89ae2678d8dc03be3d0878a7716a2e6d72584bfb5f6",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "a53aa2e5d6724ff57c77df16d0461af4058d100fca8332d661132360f4704e1d",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "9d90f2a44aa6ddfd02e2f02d3ff65b9808d9296e14398a7bef00b9c489e047d4",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "dcf7ec04b0bc14030b10acdb7bcba77f0281673aadbe58e3f14f95d2fe50d6a4",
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
    "e6239d9ba1bc51a4bd11ec4c974582ce53f3fb2648d89cf63242b9e69b5c5878";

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
