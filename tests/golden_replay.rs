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
        "4c63b5d1c73123fb4649e733d7116f6dbf2938e5613afc454d55f4c70899f903",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "paper",
        "ece7536f4bce9e840a573bc8129c1963576e4a08f2e8f54484e79ea6b78a7d1c",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "phase-lock",
        "0295be6ba41cf8279de27b914814961d77213626d69fc51c86134e6b7cdbc4f2",
    ),
    (
        "fukuchi2018_WBDS01_walkT01_right",
        "previous-cycle",
        "7f4b89771d5fda44260ed9376826d7b6525426531de33c613e8361cba5b171eb",
    ),
    (
        "nonan_gaitprint_middle_right",
        "open-loop",
        "6cf29e0290a0c2eed27a7a54e0254292d21673519c72a5f9942dec41f96f1b39",
    ),
    (
        "nonan_gaitprint_middle_right",
        "paper",
        "58c7ed7a45601051bb4727e5ae083546ab5f26eb994c2eb147b431dd1e050d30",
    ),
    (
        "nonan_gaitprint_middle_right",
        "phase-lock",
        "c72f43251ef3dcc099fb29be60e8e4800b367b24a6419178d417ef608278afe8",
    ),
    (
        "nonan_gaitprint_middle_right",
        "previous-cycle",
        "15d9cf5f142af781f96682b3bbef8e9ad00ac7ea49573b49ff9bfe8ade5c9e96",
    ),
    (
        "nonan_gaitprint_young_right",
        "open-loop",
        "32ec9928dc797c77cc2681985ed43ffa705fb6007bf6eac724135bc43ec69410",
    ),
    (
        "nonan_gaitprint_young_right",
        "paper",
        "b5cf5102446f851683ff974ea8631e8080e7f718cfee88314490e8a48d40f9c1",
    ),
    (
        "nonan_gaitprint_young_right",
        "phase-lock",
        "56d236542dc3bd050a96d6009f10c5ce2955c30cc5f892afea93491b721213c7",
    ),
    (
        "nonan_gaitprint_young_right",
        "previous-cycle",
        "448fe4e002605fcc09f4748053e55e1499241c9b350e16223f0c5de4e7204236",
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
    "0d8b3de99fce65c571664cf384dbc39b205265b093238a7c50ed5eb48da657b2";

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
