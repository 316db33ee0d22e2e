//! The bridge's added latency, measured (not a test; `cargo bench -p bk-g1-bridge`).
//!
//! In one process, on loopback (domain 77, interface `lo`):
//! 1. **raw DDS**: a robot-side rustdds writer to a controller-side reader,
//!    one LowState_ frame at a time, the reader busy-polling — the floor;
//! 2. **LowState_ in → iceoryx2 out**: the same writer into the running
//!    bridge ([`bk_g1_bridge::process::run`] in a thread), timed until an
//!    iceoryx2 subscriber sees the mapped `LowState`; the bridge's own share is
//!    this minus (1);
//! 3. **JointCommand in → LowCmd_ out**: an iceoryx2 `JointCommand` into the
//!    bridge, timed until a robot-side reader gets the `LowCmd_` carrying it
//!    (the bridge sends on its 500 Hz schedule: up to one period by design);
//! 4. the translation alone (decode, CRC, map; map, CRC, encode), per frame.
//!
//! `BK_BENCH_N` sets the message count (default 100 000 for 4, 20 000 for 1–3).

use bk_firmware_config::DeploymentConfig;
use bk_g1_bridge::dds::{ControllerSide, Frame, RobotSide, participant, wait_until};
use bk_g1_bridge::process::{Overrides, bridge_config, run};
use bk_g1_bridge::translate::{Bridge, Settings};
use bk_runtime::clock::monotonic_ns;
use bk_runtime::ipc::{create_node, publisher, subscriber_with_buffer};
use bk_shared::ipc::{CommandMode, JointCommand, LowState};
use bk_shared::unitree::{self, LowCmd};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

fn percentiles(name: &str, mut ns: Vec<u64>) {
    ns.sort_unstable();
    let p = |q: f64| ns[((ns.len() - 1) as f64 * q) as usize] as f64 / 1000.0;
    println!(
        "{name:<44} n {:>6}  p50 {:>8.1} µs  p99 {:>8.1} µs  max {:>8.1} µs",
        ns.len(),
        p(0.5),
        p(0.99),
        p(1.0)
    );
}

fn state_frame(stamp_ns: u64) -> Frame {
    let mut s = unitree::LowState {
        mode_machine: 5,
        ..unitree::LowState::default()
    };
    s.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0];
    s.reserve[0] = stamp_ns as u32;
    s.reserve[1] = (stamp_ns >> 32) as u32;
    // The stamp travels in the joint angles too (what the iceoryx2 side sees).
    s.motor_state[0].q = f32::from_bits(stamp_ns as u32);
    s.motor_state[1].q = f32::from_bits((stamp_ns >> 32) as u32);
    Frame(s.with_crc().to_cdr().to_vec())
}

fn stamp_of(s: &LowState) -> u64 {
    s.joint_pos[0].to_bits() as u64 | (s.joint_pos[1].to_bits() as u64) << 32
}

fn main() {
    let n: usize = std::env::var("BK_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let n_dds = (n / 5).max(100);
    let domain = 77;

    // 4. Translation alone.
    let cfg = DeploymentConfig::embedded_g1();
    let settings = Settings::from_config(cfg.g1_bridge.as_ref().unwrap());
    let mut b = Bridge::new(settings);
    let frame = state_frame(1);
    let mut t_state = Vec::with_capacity(n);
    let mut t_cmd = Vec::with_capacity(n);
    let mut c = JointCommand::new();
    c.mode = CommandMode::DriverPd as u32;
    for k in 0..n as u64 {
        let t = monotonic_ns();
        let f = b.on_low_state(&frame.0, k).expect("valid");
        std::hint::black_box(f);
        t_state.push(monotonic_ns() - t);
        c.sequence = k;
        let t = monotonic_ns();
        b.on_joint_command(&c, k);
        let out = b.tick(k).expect("state fresh").to_cdr();
        std::hint::black_box(out);
        t_cmd.push(monotonic_ns() - t);
    }
    percentiles("translate LowState_ (decode, CRC, map)", t_state);
    percentiles("translate JointCommand (map, CRC, encode)", t_cmd);

    // 1. Raw DDS one way, robot → controller.
    let robot_dp = participant(domain, Some("lo")).expect("participant");
    let mut robot = RobotSide::new(robot_dp, "bench/lowstate", "bench/lowcmd").expect("robot");
    let ctl_dp = participant(domain, Some("lo")).expect("participant");
    let mut ctl = ControllerSide::new(ctl_dp, "bench/lowstate", "bench/lowcmd").expect("ctl");
    assert!(
        wait_until(Duration::from_secs(10), || robot.matched().0 > 0
            && ctl.matched().0 > 0),
        "raw DDS endpoints did not match"
    );
    std::thread::sleep(Duration::from_millis(300));
    let mut raw = Vec::with_capacity(n_dds);
    let mut got: Vec<(bk_g1_bridge::dds::Frame, u64)> = Vec::new();
    for _ in 0..n_dds {
        let t = monotonic_ns();
        robot.send(state_frame(t)).expect("write");
        loop {
            got.clear();
            ctl.take_states(&mut got);
            if !got.is_empty() {
                raw.push(monotonic_ns() - t);
                break;
            }
            if monotonic_ns() - t > 100_000_000 {
                break; // lost (best effort): not counted
            }
            std::hint::spin_loop();
        }
    }
    percentiles("raw DDS one way (rustdds, loopback)", raw);
    drop(ctl);

    // 2 and 3: through the running bridge.
    let prefix = format!("bk_bench_{}", std::process::id());
    let text = bk_firmware_config::G1_TOML
        .replace("bk/g1/", &format!("{prefix}/g1/"))
        .replace("bk/runtime/", &format!("{prefix}/runtime/"))
        .replace("rt/lowstate", "bench/lowstate")
        .replace("rt/lowcmd", "bench/lowcmd");
    let cfg = DeploymentConfig::parse(&text, "bench.toml").expect("config");
    let bc = bridge_config(
        &cfg,
        &Overrides {
            domain: Some(domain),
            interface: Some("lo".into()),
            robot_address: None,
        },
    )
    .expect("bridge section");
    let stop = Arc::new(AtomicBool::new(false));
    let bridge = {
        let (cfg, bc, stop) = (cfg.clone(), bc.clone(), stop.clone());
        std::thread::spawn(move || run(&cfg, &bc, &stop).expect("bridge runs"))
    };
    let node = create_node(&format!("{prefix}_bench")).expect("node");
    let states =
        subscriber_with_buffer::<LowState>(&node, &cfg.services.low_state, 16).expect("sub");
    let commands = publisher::<JointCommand>(&node, &cfg.services.joint_command).expect("pub");
    assert!(
        wait_until(Duration::from_secs(10), || {
            let m = robot.matched();
            m.0 >= 1 && m.1 >= 1
        }),
        "the bridge did not match"
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut through = Vec::with_capacity(n_dds);
    for _ in 0..n_dds {
        let t = monotonic_ns();
        robot.send(state_frame(t)).expect("write");
        loop {
            if let Ok(Some(s)) = states.receive() {
                if stamp_of(s.payload()) == t {
                    through.push(monotonic_ns() - t);
                    break;
                }
                continue;
            }
            if monotonic_ns() - t > 100_000_000 {
                break;
            }
            std::hint::spin_loop();
        }
    }
    percentiles("LowState_ in -> iceoryx2 LowState out", through);

    let mut cmd_lat = Vec::with_capacity(n_dds / 10);
    let mut frames = Vec::new();
    let mut c = JointCommand::new();
    c.mode = CommandMode::DriverPd as u32;
    let mut jitter = 0x9E37_79B9u32;
    for k in 0..(n_dds / 10).max(100) as u64 {
        // Keep the state fresh, then, at a random moment of the bridge's 2 ms
        // send period (the runtime's ticks are not aligned with it), a new
        // command carrying its number in q.
        robot.send(state_frame(0)).expect("write");
        jitter = jitter.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        std::thread::sleep(Duration::from_micros((jitter >> 16) as u64 % 2000));
        c.sequence = k + 1;
        c.q[0] = (k + 1) as f32;
        let t = monotonic_ns();
        let _ = commands.send_copy(c);
        loop {
            frames.clear();
            robot.take_commands(&mut frames);
            let hit = frames
                .iter()
                .any(|f| LowCmd::from_cdr(&f.0).is_ok_and(|m| m.motor_cmd[0].q == (k + 1) as f32));
            if hit {
                cmd_lat.push(monotonic_ns() - t);
                break;
            }
            if monotonic_ns() - t > 100_000_000 {
                break;
            }
            std::thread::sleep(Duration::from_micros(20));
        }
    }
    percentiles("JointCommand in -> LowCmd_ out (next 500 Hz slot)", cmd_lat);
    stop.store(true, Ordering::Relaxed);
    let report = bridge.join().expect("bridge thread");
    println!(
        "bridge: {}",
        serde_json::to_string(&report).unwrap_or_default()
    );
}
