//! The IMU commands as a user runs them (docs/IMU.md §7): `rorag synth-imu`
//! -> `rorag calibrate-imu` -> `rorag imu` -> `rorag calibrate` on its
//! output, and one-line errors naming `file:line` for broken input.

use std::path::Path;
use std::process::{Command, Output};

use rorag_suite::{load_csv, rorag_bin, temp_dir};

fn rorag(args: &[&str]) -> Output {
    Command::new(rorag_bin())
        .args(args)
        .output()
        .expect("run rorag")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn p(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

#[test]
fn synth_calibrate_and_convert_give_back_a_walk_the_other_commands_read() {
    let dir = temp_dir("imu-cli");
    let walk = p(&dir, "walk.csv");
    let o = rorag(&["synth", "--output", &walk, "--duration-s", "40"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (imu, truth, cfg, thigh) = (
        p(&dir, "imu.csv"),
        p(&dir, "truth.csv"),
        p(&dir, "imu.toml"),
        p(&dir, "thigh.csv"),
    );
    let o = rorag(&[
        "synth-imu",
        "--input",
        &walk,
        "--output",
        &imu,
        "--truth",
        &truth,
        "--mounting",
        "-30:75:160",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = rorag(&["calibrate-imu", "--input", &imu, "--output", &cfg]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = rorag(&["imu", "--config", &cfg, "--input", &imu, "--output", &thigh]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("0 invalid"), "{}", stderr(&o));

    let (got, want) = (
        load_csv(Path::new(&thigh)).unwrap(),
        load_csv(Path::new(&truth)).unwrap(),
    );
    assert_eq!(got.t_s, want.t_s, "one row per input row");
    // After the still pose and ramp (the walk starts 6.5 s in).
    let walking: Vec<f64> = (0..got.len())
        .filter(|&i| got.t_s[i] >= 6.5)
        .map(|i| got.thigh_deg[i] - want.thigh_deg[i])
        .collect();
    let rms = (walking.iter().map(|e| e * e).sum::<f64>() / walking.len() as f64).sqrt();
    assert!(rms <= 1.0, "RMS {rms} deg");

    // The output is a walk: `rorag calibrate` takes it as it is.
    let params = p(&dir, "params.toml");
    let o = rorag(&["calibrate", "--input", &thigh, "--output", &params]);
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn broken_imu_files_give_one_line_errors_with_file_and_line() {
    let dir = temp_dir("imu-cli-errors");
    let log = p(&dir, "bad.csv");
    std::fs::write(
        &log,
        "t_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s\n0,0,0,9.8,0,0,0\n0.005,0,0,9.8,0,abc,0\n",
    )
    .unwrap();
    let o = rorag(&[
        "calibrate-imu",
        "--input",
        &log,
        "--output",
        &p(&dir, "x.toml"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let msg = stderr(&o);
    assert!(
        msg.contains(&format!(
            "{log}:3: column `gyro_y_rad_s`: `abc` is not a number"
        )),
        "{msg}"
    );
    let cfg = p(&dir, "bad.toml");
    std::fs::write(
        &cfg,
        "[mounting]\nthigh_x_in_sensor = [1.0, 0.0, 0.0]\nthigh_y = 1\n",
    )
    .unwrap();
    let o = rorag(&[
        "imu",
        "--config",
        &cfg,
        "--input",
        &log,
        "--output",
        &p(&dir, "o.csv"),
    ]);
    assert_eq!(o.status.code(), Some(2), "a bad config is a usage error");
    assert!(stderr(&o).contains(&format!("{cfg}:")), "{}", stderr(&o));
    // A log without a still pose cannot be calibrated; it says why.
    std::fs::write(
        &log,
        "t_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s\n0,0,0,9.8,0,0,0\n0.005,0,0,9.8,0,1,0\n",
    )
    .unwrap();
    let o = rorag(&[
        "calibrate-imu",
        "--input",
        &log,
        "--output",
        &p(&dir, "x.toml"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no still pose"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
