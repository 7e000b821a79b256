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
        "9cb8eb6e60011294776505d2fa801a611f342022d9eeec7ed75095f4a1fa3f66",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "9f80baf3ba9a4f94398d5795d0f8b4a248521fd139c08227c22d24d6ab486752",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "b3d3955d0ce2ff2f33ab08fa1d98311ba92b7bad7b5d603dd6c505a68b26490f",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "86f58eb42cdda5baf5190216998a91a754f2c50278c46bba658b300e4f07f5a9",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "9a8dcb4fd08055072fdfa73ec92e1d544c109774845f90d78eb42df8cd2ffbe7",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "ef43ef3fac8a0f518666a2b9bebfaaacf2c2ab5a7774d58460167795f6fbb0cd",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "dece2200bbb4340691770845600eee2c4b638ddf91c33ac1e8455bae6eefe0b8",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "85cc2a5a7203be948dfc4f528886e9021f302d60ba861c3ff58e68e7d838402d",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "16a51dee8fe5277a93e9207c6990102d49f0c31b8b47aea7916df795aa26d856",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "09072881a733b1ae0c927ad2b06f1a13b3d5524004a214e484f88bbe5f6feaf9",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "96266d1fa5e0b880a994d1cee4b73de6ff02461cd1039af0f492ecaa2fd9216e",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "38c8865f5be3e2d39037e3dfcaab910a35b8e8a62bb5267ff4b23b8cffca4591",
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
    "44cb0885915e041d167a9c85e07e2e833f2354754347109077d2cd5c7741b27e";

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
