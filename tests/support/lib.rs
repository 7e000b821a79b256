//! Shared helpers of the workspace's integration tests and benchmarks:
//! where the real walks are, how to load them, and the `rorag` binary.
//! Walk loading, time warping and the metrics themselves live in the
//! product crates (`rorag_formats::data`, `rorag_analysis::warp`,
//! `rorag_analysis::metrics`); this only locates things.

use std::path::{Path, PathBuf};

pub use rorag_formats::walk::{Walk, load_csv};

pub mod alloc_count;
pub mod bridge;
pub mod daemon;
pub mod iio;

/// The real walks' directory, by the one rule of [`rorag_formats::data`]:
/// `None` (after a `SKIP` line) when it is missing outside CI, a panic under
/// CI. A test that needs it also carries
/// `#[cfg_attr(rorag_no_data, ignore = "...")]` (set by this package's build
/// script), so that the runner reports it ignored.
pub fn data_dir() -> Option<PathBuf> {
    rorag_formats::data::walks_or_skip()
}

/// The walk files of the data directory, sorted (`*_right.csv`).
pub fn real_walks() -> Vec<PathBuf> {
    let Some(dir) = data_dir() else {
        return Vec::new();
    };
    let files = rorag_formats::data::walk_files(&dir).expect("data dir readable");
    assert!(!files.is_empty(), "no walks in {}", dir.display());
    files
}

/// The repository root (this package's manifest directory).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rorag-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Path of the `rorag` binary, up to date with this checkout.
///
/// Integration tests of this package do not get `CARGO_BIN_EXE_rorag` (the
/// binary belongs to rorag-cli, which has no integration tests of its
/// own, so `cargo test` does not build it): the first call runs
/// `cargo build -p rorag-cli --bin rorag` for the test's own profile and
/// target directory (a no-op when it is current), then every call returns it.
/// Benchmarks (profile directory `release`) build `--release`. `RORAG_BIN`
/// names a binary to use instead (e.g. one built for the target board).
pub fn rorag_bin() -> PathBuf {
    static BIN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(bin) = std::env::var_os("RORAG_BIN") {
            return PathBuf::from(bin);
        }
        let exe = std::env::current_exe().expect("test exe");
        // target/<profile>/deps/<test> -> target/<profile>
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target profile dir");
        let target_dir = profile_dir.parent().expect("target dir");
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let mut cmd = std::process::Command::new(cargo);
        cmd.args(["build", "--quiet", "-p", "rorag-cli", "--bin", "rorag"])
            .arg("--target-dir")
            .arg(target_dir)
            .current_dir(repo_root());
        if release {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("run cargo build for the rorag binary");
        assert!(status.success(), "cargo build -p rorag-daemon failed");
        let bin = profile_dir.join(format!("rorag{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.exists(), "{} missing after the build", bin.display());
        bin
    })
    .clone()
}

/// One line on the machine a benchmark ran on, for its report: the name
/// given in `RORAG_MACHINE` (e.g. the VM kind or the board; every figure
/// must name its machine), then the CPU model and the online core count.
pub fn machine() -> String {
    let name = std::env::var("RORAG_MACHINE")
        .ok()
        .filter(|n| !n.trim().is_empty())
        .unwrap_or_else(|| "unnamed machine (set RORAG_MACHINE)".into());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{name}: {cpu}, {cores} cores")
}

/// A benchmark's numeric setting from the environment (`RORAG_BENCH_...`),
/// or `default` when it is unset or does not parse.
pub fn env_setting<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
