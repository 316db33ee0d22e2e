//! A simulated G1 behind the real robot's DDS interface: `rt/lowstate` out
//! (`LowState_` with Unitree's CRC, every 5 ms tick), `rt/lowcmd` in (each
//! `LowCmd_` CRC-checked, its 23 joints' PD fields applied by the plant's
//! explicit driver PD), ball perception on the runtime's iceoryx2 service — so
//! the unchanged `bk-runtime` and `bk-g1-bridge` run a kick against MuJoCo
//! (or our rapier G1) exactly as they would against the robot. Like
//! Unitree's unitree_mujoco, headless.
//!
//! The start is `bk-demo`'s, played by an [`Operator`] on the wireless
//! remote: the robot on a gantry while the runtime soft-starts and holds; from
//! `start_at_s` on, once the runtime holds, the remote's start combination
//! (A) is pressed, and when the runtime reports `Running` the gantry lets go,
//! setting the robot down on both feet with the ball where training puts it.
//! A runtime that damped before that (a stale input while the host was busy)
//! gets the remote's reset, as an operator would do, a few times at most. The
//! kick's figures come from the same [`KickObserver`] as `bk-sim2sim`'s, fed
//! with the runtime's status.

use crate::sim2sim::{KickObserver, Plant, PlantState, Sim2SimError, Sim2SimReport, ball_state};
use bk_firmware_config::{DeploymentConfig, RemoteMapping};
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
    /// Seconds before the operator presses start (once the runtime holds).
    pub start_at_s: f64,
    /// Seconds the run goes on after the gantry's release.
    pub after_release_s: f64,
    /// Seconds in all, at most.
    pub seconds: f64,
}

/// How long the operator holds a button combination, ticks (0.2 s).
const PRESS_TICKS: u64 = 40;

/// Resets the operator gives a runtime that damped before the kick.
const MAX_RESETS: u32 = 3;

/// What the operator does this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OperatorStep {
    /// The remote's key word.
    pub keys: u16,
    /// Let go of the gantry now.
    pub release: bool,
}

/// The operator at the remote, as `bk-demo`'s gantry start: waits for the
/// runtime to hold, presses start, lets the robot go when the runtime runs;
/// resets a runtime that damped before the release (at most [`MAX_RESETS`]
/// times), then waits for it to hold again.
#[derive(Clone, Debug)]
pub struct Operator {
    start_tick: u64,
    start_keys: u16,
    reset_keys: u16,
    pressing: Option<(u16, u64)>,
    released: Option<u64>,
    resets: u32,
}

impl Operator {
    /// Presses `start_keys` from `start_tick` on; `reset_keys` resets.
    pub fn new(start_tick: u64, start_keys: u16, reset_keys: u16) -> Operator {
        Operator {
            start_tick,
            start_keys,
            reset_keys,
            pressing: None,
            released: None,
            resets: 0,
        }
    }

    /// The tick the gantry let go at.
    pub fn released(&self) -> Option<u64> {
        self.released
    }

    /// Resets given so far.
    pub fn resets(&self) -> u32 {
        self.resets
    }

    /// This tick's keys and whether to release, from the runtime's newest mode.
    pub fn step(&mut self, tick: u64, mode: u32) -> OperatorStep {
        let mut release = false;
        if self.released.is_none() && tick >= self.start_tick {
            if mode == RuntimeMode::Running as u32 {
                self.released = Some(tick);
                self.pressing = None;
                release = true;
            } else if self
                .pressing
                .is_none_or(|(_, until)| tick >= until + PRESS_TICKS)
            {
                // A press, then as long with nothing pressed: the bridge
                // acts when a combination becomes held.
                self.pressing = None;
                if mode == RuntimeMode::Hold as u32 {
                    self.pressing = Some((self.start_keys, tick + PRESS_TICKS));
                } else if mode == RuntimeMode::Damping as u32 && self.resets < MAX_RESETS {
                    self.resets += 1;
                    self.pressing = Some((self.reset_keys, tick + PRESS_TICKS));
                }
            }
        }
        let keys = match self.pressing {
            Some((k, until)) if tick < until => k,
            _ => 0,
        };
        OperatorStep { keys, release }
    }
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
    /// Operator resets of a runtime that damped before the kick.
    pub operator_resets: u32,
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
    let after_release = (o.after_release_s / 0.005).round() as u64;
    let remote = cfg.g1_bridge.as_ref().map(|b| &b.remote);
    let mut operator = Operator::new(
        (o.start_at_s / 0.005).round() as u64,
        remote.map_or(Button::A.mask(), |r| RemoteMapping::mask(&r.start)),
        remote.map_or(Button::Start.mask(), |r| RemoteMapping::mask(&r.reset)),
    );
    // The ball where the runtime's policy was trained to find it.
    let task = bk_trainer::learning::imitation::task_for_policy(
        &std::fs::read(&cfg.policy.path).unwrap_or_default(),
        bk_trainer::ball::calibration::ContactPreset::Legacy,
    );
    let mut obs = KickObserver::new(format!("{} over DDS", plant.name()), ticks, task);
    let mut counters = DdsCounters::default();
    let mut cmd = JointCommand::new(); // passive until the runtime speaks
    let (mut mode, mut flags) = (RuntimeMode::Init as u32, 0u32);
    let mut frames: Vec<Frame> = Vec::new();
    let period = 5_000_000u64;
    let t0 = monotonic_ns();
    let mut tick = 0;
    while tick < ticks
        && operator.released().is_none_or(|r| tick < r + after_release)
        && !stop.load(Ordering::Relaxed)
    {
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
        let op = operator.step(tick, mode);
        if op.release {
            plant.release(obs.ball_from_pelvis())?;
            obs.release(tick);
        }
        obs.command(tick, mode, flags, &cmd, &plant.state());
        plant.step(&cmd)?;
        let s = plant.state();
        obs.stepped(tick, &s);
        if dds
            .send(Frame(low_state(&s, tick, op.keys).to_cdr().to_vec()))
            .is_ok()
        {
            counters.states_sent += 1;
        }
        let _ = ball.send_copy(ball_state(&s, tick, monotonic_ns()));
    }
    counters.operator_resets = operator.resets();
    Ok((obs.finish(&plant.state(), tick), counters))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bk_shared::joints::NUM_JOINTS;

    #[test]
    fn the_operator_starts_a_holding_runtime_and_releases_it_running() {
        let (a, reset) = (Button::A.mask(), Button::Start.mask());
        let hold = RuntimeMode::Hold as u32;
        let mut op = Operator::new(10, a, reset);
        // Before start_at nothing, even while holding.
        assert_eq!(
            op.step(5, hold),
            OperatorStep {
                keys: 0,
                release: false
            }
        );
        // Holding at start_at: A for 0.2 s, then again while it still holds.
        assert_eq!(op.step(10, hold).keys, a);
        assert_eq!(op.step(49, hold).keys, a);
        assert_eq!(op.step(50, hold).keys, 0, "let go before pressing again");
        assert_eq!(op.step(89, hold).keys, 0);
        assert_eq!(op.step(90, hold).keys, a, "pressed again: still holding");
        // Running: released once, no keys; nothing more afterwards.
        let s = op.step(100, RuntimeMode::Running as u32);
        assert!(s.release);
        assert_eq!(op.released(), Some(100));
        assert!(!op.step(101, RuntimeMode::Running as u32).release);
        assert_eq!(
            op.step(102, RuntimeMode::Damping as u32).keys,
            0,
            "no reset after the kick"
        );
        assert_eq!(op.resets(), 0);
    }

    #[test]
    fn the_operator_resets_a_runtime_that_damped_before_the_kick_a_few_times() {
        let (a, reset) = (Button::A.mask(), Button::Start.mask());
        let damping = RuntimeMode::Damping as u32;
        let mut op = Operator::new(0, a, reset);
        assert_eq!(op.step(1, damping).keys, reset);
        assert_eq!(op.step(40, damping).keys, reset, "held 0.2 s");
        // Soft start again: nothing pressed until it holds.
        assert_eq!(op.step(41, RuntimeMode::SoftStart as u32).keys, 0);
        assert_eq!(op.step(100, RuntimeMode::Hold as u32).keys, a);
        // Each reset takes a press of its own; after MAX_RESETS none.
        for t in [200, 300] {
            assert_eq!(op.step(t, damping).keys, reset);
        }
        assert_eq!(op.resets(), MAX_RESETS);
        assert_eq!(op.step(400, damping).keys, 0);
        assert_eq!(op.released(), None);
    }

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
