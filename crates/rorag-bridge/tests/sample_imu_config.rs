//! The sample the .deb installs, `packaging/etc/rorag/bridge-imu.toml`, is
//! the commented writer's output for its own values
//! ([`rorag_bridge::iio::ImuBridgeFile::to_commented_toml`]), and it
//! resolves against the packaged daemon file it names. To change a value,
//! edit it in the file and regenerate:
//!
//! `RORAG_REGENERATE=1 cargo test -p rorag-bridge --test sample_imu_config`

use std::path::Path;

use rorag_bridge::DaemonSide;
use rorag_bridge::iio::ImuBridgeFile;

const SAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../packaging/etc/rorag/bridge-imu.toml"
);
const DAEMON_SAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../packaging/etc/rorag/rorag.toml"
);

/// The sample's opening comment.
const HEADER: &str = "\
Sample /etc/rorag/bridge-imu.toml: `rorag bridge imu`, the sensor bridge
(the unit rorag-bridge-imu.service). /etc/rorag/imu.toml is this wearer's
IMU mounting: write it with `rorag calibrate-imu` before the bridge runs
(docs/IMU.md). Every key carries its unit; unknown keys are errors.";

#[test]
fn the_sample_is_the_writers_output_and_resolves_against_the_daemon_sample() {
    let path = Path::new(SAMPLE);
    let committed = std::fs::read_to_string(path).expect("read the sample");
    let file = ImuBridgeFile::parse(&committed, path).expect("the sample parses");
    let written = file.to_commented_toml(HEADER);
    assert_eq!(
        ImuBridgeFile::parse(&written, path).expect("the written sample parses"),
        file,
        "the written sample has the sample's values"
    );
    assert_eq!(
        file.daemon_config_path(path).as_deref(),
        Some(Path::new("/etc/rorag/rorag.toml")),
        "the sample names the installed daemon file"
    );
    assert_eq!(file.imu_config_path(path), Path::new("/etc/rorag/imu.toml"));
    let daemon_path = Path::new(DAEMON_SAMPLE);
    let d = rorag_formats::ConfigFile::load(daemon_path).expect("the daemon sample");
    let side = DaemonSide {
        path: daemon_path.into(),
        instance: d.ipc.instance.clone(),
        root_dir: d.ipc.root_dir.clone(),
        i_safe_a: d.damper.i_safe_a,
        i_max_a: d.damper.i_max_a,
        deadline_ms: d.control_loop.deadline_ms,
    };
    let cfg = file
        .resolve(rorag_imu::ImuConfig::default(), Some(&side), &written, path)
        .expect("the sample resolves against the daemon sample");
    assert_eq!(
        cfg.root_dir,
        Path::new(&d.ipc.root_dir),
        "the daemon's domain"
    );
    assert_eq!(cfg.instance, d.ipc.instance);
    if std::env::var_os("RORAG_REGENERATE").is_some() {
        std::fs::write(path, &written).expect("write the sample");
        return;
    }
    assert!(
        committed == written,
        "{} differs from what the commented writer makes of its values; regenerate it with\n  \
         RORAG_REGENERATE=1 cargo test -p rorag-bridge --test sample_imu_config\n--- written:\n{written}",
        path.display()
    );
}
