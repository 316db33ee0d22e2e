//! A simulated G1 behind the real robot's DDS interface: `rt/lowstate` out
//! (`LowState_` with Unitree's CRC, every 5 ms tick), `rt/lowcmd` in (each
//! `LowCmd_` CRC-checked, its 23 joints' PD fields applied by the plant's
//! explicit driver PD), ball perception on the runtime's iceoryx2 service — so
//! the unchanged `bk-runtime` and `bk-g1-bridge` run a kick against MuJoCo
//! (or our rapier G1) exactly as they would against the robot. Like
//! Unitree's unitree_mujoco, headless.
//!
//! The start is `bk-demo`'s: the robot on a gantry while the runtime soft-starts
//! and holds; at `start_at_s` the peer's wireless remote presses A (the runtime
//! runs the kick) and the gantry lets go, setting the robot down on both feet
//! with the ball where training puts it. The kick's figures come from the same
//! [`KickObserver`] as `bk-sim2sim`'s, fed with the runtime's status.

use crate::sim2sim::{KickObserver, Plant, PlantState, Sim2SimError, Sim2SimReport, ball_state};
use bk_firmware_config::DeploymentConfig;
use bk_g1_bridge::dds::{DdsError, Frame, RobotSide, participant};
use bk_runtime::clock::monotonic_ns;
use bk_runtime::ipc::{IpcError, create_node, publisher, subscriber_with_buffer};
use bk_shared::ipc::{BallState, CommandMode, JointCommand, RuntimeMode, RuntimeStatus};
use bk_shared::unitree::{Button, G1_MOTORS, LowCmd, LowState, MOTOR_OF_JOINT, Remote};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How the simulated robot runs.
#[derive(Clone, Debug)]
pub struct DdsG1Options {
    /// DDS domain.
    pub domain: u32,
    /// Network interface (`None`: all).
    pub interface: Option<String>,
    /// Seconds until the remote's A and the gantry's release.
    pub start_at_s: f64,
    /// Seconds in all.
    pub seconds: f64,
}

/// Why the run failed.
#[derive(Debug, thiserror::Error)]
pub enum DdsG1Error {
    /// DDS.
    #[error(transparent)]
    Dds(#[from] DdsError),
    /// iceoryx2.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The plant.
    #[error(transparent)]
    Plant(#[from] Sim2SimError),
}

/// What the run saw besides the kick.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct DdsCounters {
    /// `LowState_` published.
    pub states_sent: u64,
    /// `LowCmd_` received.
    pub commands_received: u64,
    /// Of which with a bad CRC (ignored).
    pub crc_failures: u64,
    /// Of which with another `mode_machine` than this robot's (5).
    pub mode_machine_mismatches: u64,
    /// Ticks later than 1 ms past their deadline (the plant too slow).
    pub late_ticks: u64,
}

/// The robot's machine type as a 29-DoF G1 reports it.
const MODE_MACHINE: u8 = 5;

/// The plant's state as the robot's `LowState_`.
fn low_state(s: &PlantState, tick: u64, keys: u16) -> LowState {
    let mut l = LowState {
        mode_machine: MODE_MACHINE,
        tick: (tick * 5) as u32,
        ..LowState::default()
    };
    for (j, &m) in MOTOR_OF_JOINT.iter().enumerate() {
        let ms = &mut l.motor_state[m];
        ms.q = s.q[j] as f32;
        ms.dq = s.dq[j] as f32;
        ms.tau_est = s.tau.get(j).copied().unwrap_or(0.0) as f32;
    }
    for m in &mut l.motor_state[..G1_MOTORS] {
        m.mode = 1;
    }
    l.imu_state.quaternion = s.base_quat.map(|v| v as f32);
    l.imu_state.gyroscope = s.gyro.map(|v| v as f32);
    l.imu_state.accelerometer = s.accel.map(|v| v as f32);
    l.wireless_remote = Remote {
        keys,
        ..Remote::default()
    }
    .encode();
    l.with_crc()
}

/// A `LowCmd_`'s 23 joints as the driver fields the plant applies.
fn joint_command(c: &LowCmd, sequence: u64) -> JointCommand {
    let mut j = JointCommand::new();
    j.mode = CommandMode::DriverPd as u32;
    j.sequence = sequence;
    for (t, &m) in MOTOR_OF_JOINT.iter().enumerate() {
        let mc = &c.motor_cmd[m];
        let on = mc.mode == 1;
        j.q[t] = mc.q;
        j.dq[t] = if on { mc.dq } else { 0.0 };
        j.kp[t] = if on { mc.kp } else { 0.0 };
        j.kd[t] = if on { mc.kd } else { 0.0 };
        j.tau_ff[t] = if on { mc.tau } else { 0.0 };
    }
    j
}

/// Runs `plant` behind the robot's DDS topics (those of `cfg`'s `[g1_bridge]`)
/// and the ball service of `cfg` until `o.seconds` or `stop`.
pub fn run(
    cfg: &DeploymentConfig,
    plant: &mut dyn Plant,
    o: &DdsG1Options,
    stop: &AtomicBool,
) -> Result<(Sim2SimReport, DdsCounters), DdsG1Error> {
    let (state_topic, cmd_topic) = cfg
        .g1_bridge
        .as_ref()
        .map_or(("rt/lowstate".to_string(), "rt/lowcmd".to_string()), |b| {
            (b.low_state_topic.clone(), b.low_cmd_topic.clone())
        });
    let dp = participant(o.domain, o.interface.as_deref())?;
    let mut dds = RobotSide::new(dp, &state_topic, &cmd_topic)?;
    let node = create_node(&format!("bk_dds_g1_{}", std::process::id()))?;
    let ball = publisher::<BallState>(&node, &cfg.services.ball_state)?;
    let status = subscriber_with_buffer::<RuntimeStatus>(&node, &cfg.services.status, 16)?;
    let ticks = (o.seconds / 0.005).round() as u64;
    let start_tick = (o.start_at_s / 0.005).round() as u64;
    let mut obs = KickObserver::new(format!("{} over DDS", plant.name()), ticks);
    let mut counters = DdsCounters::default();
    let mut cmd = JointCommand::new(); // passive until the runtime speaks
    let (mut mode, mut flags) = (RuntimeMode::Init as u32, 0u32);
    let mut frames: Vec<Frame> = Vec::new();
    let period = 5_000_000u64;
    let t0 = monotonic_ns();
    let mut tick = 0;
    while tick < ticks && !stop.load(Ordering::Relaxed) {
        tick += 1;
        let deadline = t0 + tick * period;
        let now = monotonic_ns();
        if now < deadline {
            std::thread::sleep(Duration::from_nanos(deadline - now));
        } else if now > deadline + 1_000_000 {
            counters.late_ticks += 1;
        }
        frames.clear();
        dds.take_commands(&mut frames);
        for f in &frames {
            counters.commands_received += 1;
            match LowCmd::from_cdr(&f.0) {
                Ok(c) if c.crc_ok() => {
                    if c.mode_machine != MODE_MACHINE {
                        counters.mode_machine_mismatches += 1;
                    }
                    cmd = joint_command(&c, counters.commands_received);
                }
                _ => counters.crc_failures += 1,
            }
        }
        while let Ok(Some(s)) = status.receive() {
            mode = s.payload().mode;
            flags = s.payload().fault_flags;
        }
        if tick == start_tick {
            plant.release(obs.ball_from_pelvis())?;
            obs.release(tick);
        }
        obs.command(tick, mode, flags, &cmd, &plant.state());
        plant.step(&cmd)?;
        let s = plant.state();
        obs.stepped(tick, &s);
        let keys = if tick >= start_tick && tick < start_tick + 40 {
            Button::A.mask()
        } else {
            0
        };
        if dds
            .send(Frame(low_state(&s, tick, keys).to_cdr().to_vec()))
            .is_ok()
        {
            counters.states_sent += 1;
        }
        let _ = ball.send_copy(ball_state(&s, tick, monotonic_ns()));
    }
    Ok((obs.finish(&plant.state(), tick), counters))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bk_shared::joints::NUM_JOINTS;

    #[test]
    fn state_and_command_map_through_the_motor_slots() {
        let s = PlantState {
            q: (0..NUM_JOINTS).map(|j| j as f64 * 0.01).collect(),
            dq: vec![0.5; NUM_JOINTS],
            tau: vec![1.0; NUM_JOINTS],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            ..PlantState::default()
        };
        let l = low_state(&s, 3, Button::A.mask());
        assert!(l.crc_ok());
        assert_eq!(l.tick, 15, "ms");
        assert_eq!(l.motor_state[22].q, 0.19, "joint 19 at slot 22");
        assert!(Remote::decode(&l.wireless_remote).held(Button::A.mask()));
        let mut c = LowCmd::default();
        c.motor_cmd[22].mode = 1;
        c.motor_cmd[22].kp = 40.0;
        c.motor_cmd[22].q = 0.3;
        c.motor_cmd[9].kp = 99.0; // disabled motor: no gains applied
        let j = joint_command(&c, 1);
        assert_eq!((j.q[19], j.kp[19]), (0.3, 40.0));
        assert_eq!(j.kp[9], 0.0);
    }
}
