//! The `rorag` binary's daemon subcommands exist and refuse bad arguments
//! with exit code 2. (Also: an integration test in this package makes
//! `cargo test --workspace` build `target/<profile>/rorag`, which the
//! workspace-level tests in `tests/` start as a real process.)

use std::process::Command;

fn rorag(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rorag"))
        .args(args)
        .output()
        .expect("run rorag")
}

#[test]
fn daemon_subcommands_are_listed() {
    let out = rorag(&["--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for sub in [
        "run",
        "sim",
        "status",
        "demo",
        "recover",
        "verify-recording",
    ] {
        assert!(help.contains(sub), "`rorag --help` lists `{sub}`:\n{help}");
    }
}

#[test]
fn bad_daemon_arguments_exit_with_code_2() {
    let cases: [&[&str]; 4] = [
        &["run"],
        &["run", "--config", "/nonexistent/rorag.toml"],
        &["sim", "--nan", "not-a-fault"],
        &["sim", "--rate-hz", "0", "--duration-s", "1"],
    ];
    for args in cases {
        let out = rorag(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "rorag {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stderr.is_empty(), "rorag {args:?} says why");
    }
}
