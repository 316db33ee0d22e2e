//! Every tool's `--help` describes that tool (its own summary, not the crate's
//! description shared by all of them) and lists its options.

use std::process::Command;

const CRATE_DESCRIPTION: &str = env!("CARGO_PKG_DESCRIPTION");

fn help(exe: &str) -> String {
    let out = Command::new(exe)
        .arg("--help")
        .output()
        .expect("tool starts");
    assert!(out.status.success(), "{exe} --help failed");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn each_tool_has_its_own_help() {
    let tools = [
        (env!("CARGO_BIN_EXE_bk-sim"), "Simulated G1", "--lockstep"),
        (
            env!("CARGO_BIN_EXE_bk-record"),
            "Records every service",
            "--rotate-mib",
        ),
        (
            env!("CARGO_BIN_EXE_bk-demo"),
            "Starts bk-record",
            "--policy",
        ),
        (env!("CARGO_BIN_EXE_bk-sim2sim"), "Sim-to-sim", "--mjcf"),
        (env!("CARGO_BIN_EXE_bk-g1-sim"), "simulated G1", "--engine"),
        (
            env!("CARGO_BIN_EXE_bk-ball"),
            "fixed ball state",
            "--config",
        ),
        (
            env!("CARGO_BIN_EXE_bk-replay"),
            "Replays a recording",
            "--tolerance",
        ),
    ];
    for (exe, summary, option) in tools {
        let text = help(exe);
        let first = text.lines().next().unwrap_or_default();
        assert!(
            !CRATE_DESCRIPTION.starts_with(first),
            "{exe}: --help shows the crate description"
        );
        assert!(text.contains(summary), "{exe}: no {summary:?} in\n{text}");
        assert!(text.contains(option), "{exe}: no {option} in\n{text}");
    }
}
