//! `bk-runtime` as a separate process: it refuses a bad start with a clear
//! message, prints its plan on `--dry-run`, and, fed low state over iceoryx2 by
//! this test process, sends joint commands back at 200 Hz.

use bk_firmware_config::G1_SIM_TOML;
use bk_runtime::ipc::{MAX_SUBSCRIBER_BUFFER, create_node, publisher, subscriber_with_buffer};
use bk_runtime::policy::synthetic_policy_bytes;
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::ipc::{BallState, CommandMode, JointCommand, LowState};
use bk_shared::joints::{DEFAULT_POSE, NUM_JOINTS};
use bk_shared::observation::OBS_DIM;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long a run of a few seconds may take before it counts as a hang.
const HANG_GUARD: Duration = Duration::from_secs(120);

struct Setup {
    dir: PathBuf,
    config: PathBuf,
    prefix: String,
}

fn setup(tag: &str) -> Setup {
    let dir = std::env::temp_dir().join(format!("bk-runtime-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let frames: Vec<[f32; NUM_JOINTS]> = vec![DEFAULT_POSE; 400];
    let widths = [OBS_DIM, 64, 64, ACTION_DIM];
    let bytes = synthetic_policy_bytes(
        &widths,
        ActionOrigin::ReferencePose,
        Some((50.0, &frames[..])),
        5,
        0.01,
    )
    .unwrap();
    std::fs::write(dir.join("policy.bkp"), bytes).unwrap();
    let prefix = format!("bk_test_{tag}_{}", std::process::id());
    let text = G1_SIM_TOML
        .replace("bk/sim/", &format!("{prefix}/"))
        .replace("../../policies/banana_kick.bkp", "policy.bkp");
    let config = dir.join("sim.toml");
    std::fs::write(&config, text).unwrap();
    Setup {
        dir,
        config,
        prefix,
    }
}

fn bk_runtime(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bk-runtime"));
    c.args(args).env("RUST_BACKTRACE", "0");
    c
}

/// A subscriber to the runtime's commands that buffers every one of a run:
/// none is lost while this test's thread waits for the CPU on a busy machine.
fn commands_of(
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    s: &Setup,
) -> iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, JointCommand, ()> {
    subscriber_with_buffer::<JointCommand>(
        node,
        &format!("{}/joint_command", s.prefix),
        MAX_SUBSCRIBER_BUFFER,
    )
    .unwrap()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn the_robot_plan_includes_the_g1_bridge() {
    let s = setup("dry_g1");
    let config = s.dir.join("g1.toml");
    std::fs::write(
        &config,
        bk_firmware_config::G1_TOML.replace("../../policies/banana_kick.bkp", "policy.bkp"),
    )
    .unwrap();
    let out = bk_runtime(&["--config", path(&config), "--dry-run"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("g1 bridge (bk-g1-bridge): DDS domain 0, interface eth0; rt/lowstate (LowState_, CRC checked) -> bk/g1/low_state; bk/g1/joint_command -> rt/lowcmd"),
        "{text}"
    );
    assert!(
        text.contains("no joint command for 50 ms -> damping kd 8"),
        "{text}"
    );
    assert!(
        text.contains("g1 bridge realtime: mlockall true, SCHED_FIFO 80, cpu 2"),
        "{text}"
    );
    assert!(
        text.contains("reset [\"start\"], start [\"a\"], stop [\"select\"]"),
        "{text}"
    );
    assert!(text.contains("start order:"), "{text}");
}

#[test]
fn dry_run_prints_the_plan_and_bad_policies_are_refused() {
    let s = setup("dry");
    let out = bk_runtime(&["--config", path(&s.config), "--dry-run"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("rates: PD 200 Hz (period 5000000 ns), policy every 4 ticks"),
        "{text}"
    );
    assert!(text.contains("reference 400 frames at 50 Hz"), "{text}");
    assert!(text.contains(&format!("{}/low_state", s.prefix)), "{text}");
    assert!(
        text.contains("dry run: configuration and policy verified"),
        "{text}"
    );

    // A corrupted policy: refused, naming the file and the reason.
    let mut bytes = std::fs::read(s.dir.join("policy.bkp")).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(s.dir.join("corrupt.bkp"), &bytes).unwrap();
    let corrupt = s.dir.join("corrupt.bkp");
    let out = bk_runtime(&[
        "--config",
        path(&s.config),
        "--policy",
        path(&corrupt),
        "--dry-run",
    ])
    .output()
    .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("refusing to start"), "{err}");
    assert!(
        err.contains("corrupt.bkp") && err.contains("checksum mismatch"),
        "{err}"
    );
    // A policy for another layout: the header's layout hash differs.
    let mut other = std::fs::read(s.dir.join("policy.bkp")).unwrap();
    other[16] ^= 1;
    let n = other.len();
    let crc = bk_shared::crc::crc32(&other[..n - 4]);
    other[n - 4..].copy_from_slice(&crc.to_le_bytes());
    std::fs::write(s.dir.join("other.bkp"), &other).unwrap();
    let out = bk_runtime(&[
        "--config",
        path(&s.config),
        "--policy",
        path(&s.dir.join("other.bkp")),
        "--dry-run",
    ])
    .output()
    .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        !out.status.success() && err.contains("layout hash"),
        "{err}"
    );
    // A bad configuration: file, line, field, range.
    let bad = s.dir.join("bad.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(&s.config)
            .unwrap()
            .replace("pd_hz = 200", "pd_hz = 5"),
    )
    .unwrap();
    let out = bk_runtime(&["--config", path(&bad), "--dry-run"])
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        !out.status.success() && err.contains("bad.toml:") && err.contains("rates.pd_hz = 5"),
        "{err}"
    );
    std::fs::remove_dir_all(&s.dir).unwrap();
}

#[test]
fn commands_come_back_at_200_hz_over_iceoryx2() {
    let s = setup("live");
    let mut child = bk_runtime(&[
        "--config",
        path(&s.config),
        "--max-ticks",
        "600",
        "--log",
        "warn",
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let node = create_node(&format!("{}_feeder", s.prefix)).unwrap();
    let low_pub = publisher::<LowState>(&node, &format!("{}/low_state", s.prefix)).unwrap();
    let ball_pub = publisher::<BallState>(&node, &format!("{}/ball_state", s.prefix)).unwrap();
    let cmd_sub = commands_of(&node, &s);
    let mut commands: Vec<JointCommand> = Vec::new();
    let start = Instant::now();
    let mut seq = 0u64;
    loop {
        seq += 1;
        let mut low = LowState::new();
        low.sequence = seq;
        low.joint_pos = DEFAULT_POSE;
        low_pub.send_copy(low).unwrap();
        ball_pub
            .send_copy(BallState {
                valid: 1,
                sequence: seq,
                position: [0.3, -0.1, -0.6],
                ..BallState::new()
            })
            .unwrap();
        while let Some(sample) = cmd_sub.receive().unwrap() {
            commands.push(*sample.payload());
        }
        if child.try_wait().unwrap().is_some() || start.elapsed() > HANG_GUARD {
            break;
        }
        std::thread::sleep(Duration::from_micros(2500));
    }
    while let Some(sample) = cmd_sub.receive().unwrap() {
        commands.push(*sample.payload());
    }
    let status = child.wait().unwrap();
    let mut stdout = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    assert!(status.success(), "bk-runtime failed: {stdout}");
    assert!(stdout.contains("stopped after 600 ticks"), "{stdout}");
    // Commands came back for (nearly) every tick, in order.
    assert!(commands.len() >= 500, "{} commands", commands.len());
    assert!(commands.windows(2).all(|w| w[1].sequence > w[0].sequence));
    // Their own timestamps are 5 ms apart (median: robust to a noisy machine).
    let mut dt: Vec<u64> = commands
        .windows(2)
        .map(|w| w[1].timestamp_ns - w[0].timestamp_ns)
        .collect();
    dt.sort();
    let median = dt[dt.len() / 2];
    assert!(
        (4_500_000..=5_500_000).contains(&median),
        "median period {median} ns"
    );
    // The runtime soft-started and ran the policy: driver-PD commands (the
    // simulated deployment's `control.mode`).
    assert!(
        commands
            .iter()
            .any(|c| c.mode == CommandMode::DriverPd as u32)
    );
    assert!(
        commands
            .iter()
            .all(|c| c.tau_ff.iter().chain(&c.q).all(|v| v.is_finite()))
    );
    std::fs::remove_dir_all(&s.dir).unwrap();
}

#[test]
fn sigint_shuts_down_through_damping() {
    let s = setup("sigint");
    let mut child = bk_runtime(&["--config", path(&s.config), "--log", "warn"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let node = create_node(&format!("{}_feeder", s.prefix)).unwrap();
    let low_pub = publisher::<LowState>(&node, &format!("{}/low_state", s.prefix)).unwrap();
    let cmd_sub = commands_of(&node, &s);
    let mut commands: Vec<JointCommand> = Vec::new();
    let start = Instant::now();
    let mut signalled = false;
    let mut seq = 0;
    while child.try_wait().unwrap().is_none() && start.elapsed() < HANG_GUARD {
        seq += 1;
        let mut low = LowState::new();
        low.sequence = seq;
        low.joint_pos = DEFAULT_POSE;
        low_pub.send_copy(low).unwrap();
        while let Some(sample) = cmd_sub.receive().unwrap() {
            commands.push(*sample.payload());
        }
        if !signalled && commands.len() > 300 {
            // SAFETY: sending a signal to our own child process.
            unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
            signalled = true;
        }
        std::thread::sleep(Duration::from_micros(2500));
    }
    while let Some(sample) = cmd_sub.receive().unwrap() {
        commands.push(*sample.payload());
    }
    let status = child.wait().unwrap();
    assert!(signalled, "the runtime never answered");
    assert!(status.success(), "{status:?}");
    // The last commands are damping: kp 0, kd from the configuration.
    let last = commands.last().unwrap();
    assert_eq!(last.mode, CommandMode::Damping as u32);
    assert!(last.kp.iter().all(|k| *k == 0.0) && last.kd.iter().all(|k| *k == 8.0));
    let damping = commands
        .iter()
        .rev()
        .take_while(|c| c.mode == CommandMode::Damping as u32)
        .count();
    assert!(damping >= 50, "only {damping} damping commands before exit");
    std::fs::remove_dir_all(&s.dir).unwrap();
}
