//! A user's error — a missing file, a bad flag, a file that is not what it
//! should be, a cut recording — ends every binary with one clear message
//! naming the file, a non-zero exit status and no backtrace, even with
//! `RUST_BACKTRACE=1` in the environment (issue 18); `RUST_LIB_BACKTRACE=1`
//! brings the backtrace back for debugging.

use bk_tests::workspace_bin as bin;
use std::path::Path;
use std::process::Command;

/// Runs `program args` with RUST_BACKTRACE=1; asserts the failure is clean and
/// names `expect`; returns stderr.
fn fails_cleanly(program: &str, args: &[&str], expect: &str) -> String {
    // From the repository root, where the tools' default paths point.
    let out = Command::new(bin(program))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .env("RUST_BACKTRACE", "1")
        .env_remove("RUST_LIB_BACKTRACE")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let what = format!("{program} {}", args.join(" "));
    assert!(!out.status.success(), "{what}: succeeded\n{err}");
    assert!(
        out.status.code().is_some(),
        "{what}: killed by a signal: {}",
        out.status
    );
    assert!(err.contains(expect), "{what}: no {expect:?} in\n{err}");
    for bad in ["backtrace", "panicked", "RUST_BACKTRACE"] {
        assert!(
            !err.to_lowercase().contains(&bad.to_lowercase()),
            "{what}: {bad:?} in\n{err}"
        );
    }
    err
}

#[test]
fn user_errors_end_with_one_clear_message_and_no_backtrace() {
    let dir = std::env::temp_dir().join(format!("bk-user-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = dir.join("notes.txt");
    std::fs::write(&text, "not what any tool reads\n").unwrap();
    let t = text.to_str().unwrap();
    let gone = "/nonexistent/bk/file";
    let bad_toml = dir.join("bad.toml");
    std::fs::write(&bad_toml, "[robot]\nmodel = 3\n").unwrap();
    let b = bad_toml.to_str().unwrap();
    // A recording with nothing readable (cut inside its first chunk).
    let cut = dir.join("cut.mcap");
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend_from_slice(&[0x01, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0]);
    std::fs::write(&cut, &bytes).unwrap();
    let c = cut.to_str().unwrap();
    let out = dir.join("out.mcap");
    let o = out.to_str().unwrap();
    // A randomisation file with a misspelt range: refused, not left off.
    let typo = dir.join("typo.json");
    std::fs::write(
        &typo,
        "{\n  \"push\": [0.5, 0.3],\n  \"point_feat\": 0.5\n}\n",
    )
    .unwrap();
    let ty = typo.to_str().unwrap();

    for (program, args, expect) in [
        ("bk-runtime", vec!["--config", gone], gone),
        ("bk-runtime", vec!["--config", b, "--dry-run"], "bad.toml"),
        (
            "bk-runtime",
            vec![
                "--config",
                "firmware-config/configs/g1-sim.toml",
                "--policy",
                t,
                "--dry-run",
            ],
            "notes.txt",
        ),
        ("bk-runtime", vec!["--no-such-flag"], "--no-such-flag"),
        ("bk-g1-bridge", vec!["--config", gone], gone),
        ("bk-sim", vec!["--config", gone], gone),
        ("bk-ball", vec!["--config", gone], gone),
        ("bk-g1-sim", vec!["--config", gone], gone),
        ("bk-record", vec!["--config", gone], gone),
        ("bk-record", vec!["--recover", gone, o], gone),
        ("bk-record", vec!["--recover", t, o], "not an MCAP file"),
        ("bk-replay", vec![gone], gone),
        ("bk-replay", vec![t], "not an MCAP file"),
        ("bk-replay", vec![c], "unreadable after 0 messages"),
        ("bk-sim2sim", vec!["--policy", gone], gone),
        ("bk-demo", vec!["--policy", gone], gone),
        ("bk-train", vec!["play", "--policy", gone], gone),
        ("bk-train", vec!["play", "--policy", t], "notes.txt"),
        ("bk-train", vec!["report", gone], gone),
        (
            "bk-train",
            vec!["adapt", "--eta0", "4,3,4,0.06,8"],
            "expected six numbers",
        ),
        (
            "bk-train",
            vec!["adapt", "--eta0", "4,3,4,0.06,8,-15"],
            "positive",
        ),
        (
            "bk-train",
            vec!["adapt", "--eta0", "4,3,x,0.06,8,15"],
            "\"x\"",
        ),
        ("bk-train", vec!["no-such-command"], "no-such-command"),
        (
            "bk-train",
            vec![
                "play",
                "--policy",
                "policies/prior.bkp",
                "--randomisation",
                ty,
            ],
            "typo.json:3: unknown range `point_feat`",
        ),
    ] {
        fails_cleanly(program, &args, expect);
    }
    assert!(!out.exists(), "a failed recovery left {o}");

    // The opt-in for debugging still works.
    let out = Command::new(bin("bk-replay"))
        .arg(gone)
        .env("RUST_LIB_BACKTRACE", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("backtrace"), "{err}");
    let _ = std::fs::remove_dir_all(Path::new(&dir));
}

/// `bk-g1-bridge --dry-run` checks the configuration and says what the bridge
/// would do, its real-time settings among it, without opening anything; a
/// bad `[g1_bridge.realtime]` is refused with its file and line.
#[test]
fn the_bridge_dry_run_prints_its_plan_and_refuses_a_bad_priority() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(bin("bk-g1-bridge"))
        .args(["--dry-run"])
        .current_dir(&root)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for want in [
        "DDS: domain 0, interface eth0",
        "rt/lowstate → bk/g1/low_state",
        "at 500 Hz",
        "realtime (the bridge's loop and the DDS threads it starts): mlockall true, SCHED_FIFO 80, cpu 2",
        "dry run: configuration verified; not starting",
    ] {
        assert!(text.contains(want), "{want}: {text}");
    }
    let dir = std::env::temp_dir().join(format!("bk-bridge-dry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let g1 = std::fs::read_to_string(root.join("firmware-config/configs/g1.toml")).unwrap();
    let text = g1.replacen(
        "sched_fifo_priority = 80\ncpu = 2",
        "sched_fifo_priority = 120\ncpu = 2",
        1,
    );
    assert_ne!(text, g1);
    std::fs::write(&bad, &text).unwrap();
    let line = text
        .lines()
        .position(|l| l == "sched_fifo_priority = 120")
        .unwrap()
        + 1;
    fails_cleanly(
        "bk-g1-bridge",
        &["--config", bad.to_str().unwrap(), "--dry-run"],
        &format!("bad.toml:{line}: g1_bridge.realtime.sched_fifo_priority = 120: is out of range"),
    );
    let _ = std::fs::remove_dir_all(&dir);
}
