//! The sample the .deb installs, `packaging/etc/rorag/bridge-damper.toml`,
//! is the commented writer's output for its own values
//! ([`rorag_bridge::BridgeFile::to_commented_toml`]), and it resolves
//! against the packaged daemon file it names. To change a value, edit it
//! in the file and regenerate:
//!
//! `RORAG_REGENERATE=1 cargo test -p rorag-bridge --test sample_config`

use std::path::Path;

use rorag_bridge::{BridgeFile, DaemonSide};

const SAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../packaging/etc/rorag/bridge-damper.toml"
);
const DAEMON_SAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../packaging/etc/rorag/rorag.toml"
);

/// The sample's opening comment.
const HEADER: &str = "\
Sample /etc/rorag/bridge-damper.toml: `rorag bridge damper`, the actuator
bridge (the unit rorag-bridge-damper.service). The calibration below is an
EXAMPLE: measure the assembled knee's coil current at each duty and
replace it before the bridge drives a knee. Every key carries its unit;
unknown keys are errors.";

#[test]
fn the_sample_is_the_writers_output_and_resolves_against_the_daemon_sample() {
    let path = Path::new(SAMPLE);
    let committed = std::fs::read_to_string(path).expect("read the sample");
    let file = BridgeFile::parse(&committed, path).expect("the sample parses");
    let written = file.to_commented_toml(HEADER);
    assert_eq!(
        BridgeFile::parse(&written, path).expect("the written sample parses"),
        file,
        "the written sample has the sample's values"
    );
    let daemon_path = Path::new(DAEMON_SAMPLE);
    let d = rorag_formats::ConfigFile::load(daemon_path).expect("the daemon sample");
    assert_eq!(
        file.daemon_config_path(path).as_deref(),
        Some(Path::new("/etc/rorag/rorag.toml")),
        "the sample names the installed daemon file"
    );
    let side = DaemonSide {
        path: daemon_path.into(),
        instance: d.ipc.instance.clone(),
        root_dir: d.ipc.root_dir.clone(),
        i_safe_a: d.damper.i_safe_a,
        i_max_a: d.damper.i_max_a,
        deadline_ms: d.control_loop.deadline_ms,
    };
    let cfg = file
        .resolve(Some(&side), &committed, path)
        .expect("the sample resolves against the daemon sample");
    assert_eq!(cfg.i_safe_a, d.damper.i_safe_a);
    assert_eq!(
        cfg.root_dir,
        Path::new(&d.ipc.root_dir),
        "the daemon's domain"
    );
    assert_eq!(cfg.command_timeout_ms, d.control_loop.deadline_ms + 10.0);
    if std::env::var_os("RORAG_REGENERATE").is_some() {
        std::fs::write(path, &written).expect("write the sample");
        return;
    }
    assert!(
        committed == written,
        "{} differs from what the commented writer makes of its values; regenerate it with\n  \
         RORAG_REGENERATE=1 cargo test -p rorag-bridge --test sample_config\n--- written:\n{written}",
        path.display()
    );
}
