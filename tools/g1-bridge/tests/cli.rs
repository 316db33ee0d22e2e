//! `bk-g1-bridge` as a process: its help, and the clear errors it gives for a
//! bad configuration and a missing network interface before touching DDS.
//!
//! (This integration test is also what makes `cargo test --workspace` build the
//! binary that the multi-process DDS tests in `tests/tests/g1_dds.rs` start.)

use bk_firmware_config::G1_TOML;
use std::process::Command;

fn bridge(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bk-g1-bridge"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("bk-g1-bridge starts")
}

fn dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("bk-g1-bridge-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn help_names_every_option() {
    let out = bridge(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for opt in ["--config", "--interface", "--domain", "--log"] {
        assert!(text.contains(opt), "--help lacks {opt}:\n{text}");
    }
}

#[test]
fn a_bad_bridge_section_is_refused_with_file_and_line() {
    let d = dir("bad");
    let file = d.join("g1.toml");
    assert!(
        G1_TOML.contains("send_hz = 500"),
        "fixture edit needs send_hz"
    );
    std::fs::write(
        &file,
        G1_TOML.replace("send_hz = 500", "send_hz = \"fast\""),
    )
    .unwrap();
    let out = bridge(&["--config", file.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let line = G1_TOML
        .lines()
        .position(|l| l.starts_with("send_hz"))
        .unwrap()
        + 1;
    assert!(err.contains("g1.toml"), "error names the file:\n{err}");
    assert!(
        err.contains(&format!(":{line}")) || err.contains(&format!("line {line}")),
        "error names line {line}:\n{err}"
    );
    std::fs::remove_dir_all(d).ok();
}

#[test]
fn a_missing_interface_is_refused_by_name() {
    let d = dir("iface");
    let file = d.join("g1.toml");
    std::fs::write(&file, G1_TOML).unwrap();
    let out = bridge(&[
        "--config",
        file.to_str().unwrap(),
        "--interface",
        "bk-no-such-if0",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bk-no-such-if0"),
        "error names the interface:\n{err}"
    );
    std::fs::remove_dir_all(d).ok();
}
