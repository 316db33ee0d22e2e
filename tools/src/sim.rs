//! `bk-sim`: the trainer's rapier simulation of the G1 and the ball behind the
//! robot's services — low state, ball state (and ground truth) out, joint
//! commands in — so the unchanged `bk-runtime` drives a simulated robot.
//!
//! The simulated motor driver is the trainer's actuator
//! ([`bk_trainer::sim::actuator`]): every physics step, the explicit PD torque of
//! the newest command, `τ = kp (q* − q) + kd (q̇* − q̇) + τ_ff`, clipped to the
//! motor's torque–speed envelope (`DriverPd`: all fields; `Damping`: `kd` only;
//! `Torque`: `τ_ff` only; `Passive`: nothing). The simulated deployment uses
//! `control.mode = "driver_pd"` (`configs/g1-sim.toml`), as the robot does; a
//! torque-mode runtime works too.
//!
//! Two clocks: real time (a step every 5 ms on absolute deadlines, messages
//! stamped with `CLOCK_MONOTONIC`) and lock-step (messages stamped with simulated
//! time, one step per new command; with `bk-runtime --lockstep`, whose clock is
//! the simulator's, the pair runs as fast as it can and the run is a function of
//! the configuration and the policy alone: deterministic).

use bk_firmware_config::ServiceNames;
use bk_runtime::clock::{Clock, MonotonicClock, Schedule, monotonic_ns};
use bk_runtime::ipc::{IpcError, create_node, publisher, subscriber_with_buffer};
use bk_shared::ipc::{
    BallState, CommandMode, JointCommand, LowState, RuntimeMode, RuntimeStatus, SimTruth,
    truth_flags,
};
use bk_shared::joints::{DEFAULT_POSE, NUM_JOINTS};
use bk_shared::rotation::{Quat, point_in_base, velocity_in_base};
use bk_trainer::model::Model;
use bk_trainer::motion::Motion;
use bk_trainer::sim::env::pinned_strike;
use bk_trainer::sim::{BallSetup, Foot, G1World, MotorCommand, WorldConfig};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::sync::atomic::{AtomicBool, Ordering};

/// Physics step, s (200 Hz, as training).
pub const DT: f64 = 0.005;

/// How far the gantry lifts the pelvis above where the default pose stands, m:
/// the feet hang free through the soft start and the hold (as a hoisted robot's
/// do), so the joints reach the pose the runtime holds instead of bending
/// against the ground; on release the robot is set down on both feet.
pub const GANTRY_HOIST_M: f32 = 0.10;

/// How the simulated robot is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSetup {
    /// Hold the pelvis where it starts (no balance needed: for playing a
    /// reference without a trained policy, as the trainer's playback test does).
    pub pin_pelvis: bool,
    /// Ball centre (world, m); `None`: where the embedded kick reference strikes
    /// it with the pelvis where it starts; no ball with `place_ball` false.
    pub ball: Option<[f32; 3]>,
    /// Put a ball in the world.
    pub place_ball: bool,
    /// Hold the pelvis on a gantry until the runtime reports `Running`, then let
    /// go, and catch it again when the runtime leaves `Running` (as a humanoid is
    /// started on a hoist: the soft start and hold need no balance).
    pub gantry: bool,
    /// With the gantry: put the ball at this (x, y) offset from the pelvis when
    /// the robot is let go (where a kick-window policy expects it), instead of
    /// at `ball`.
    pub ball_from_pelvis: Option<[f32; 2]>,
    /// The ground contact's natural frequency, Hz (`None`: the world's default).
    pub ground_contact_hz: Option<f32>,
    /// rapier's solver iterations per step (`None`: the world's default).
    pub solver_iterations: Option<usize>,
    /// The foot–ball contact set.
    pub contact: bk_trainer::ball::calibration::ContactPreset,
}

impl Default for SimSetup {
    fn default() -> Self {
        SimSetup {
            pin_pelvis: false,
            ball: None,
            place_ball: true,
            gantry: false,
            ball_from_pelvis: None,
            ground_contact_hz: None,
            solver_iterations: None,
            contact: bk_trainer::ball::calibration::ContactPreset::Legacy,
        }
    }
}

/// The simulated robot, its ball and the motor driver.
pub struct SimG1 {
    /// The rapier world.
    pub world: G1World,
    /// The last command applied.
    pub command: JointCommand,
    /// Torque-mode commands applied.
    pub torque_commands: u64,
    prev_base_vel: [f32; 3],
    accel: [f32; 3],
    fall_height: f32,
    model: Model,
    cfg: WorldConfig,
    /// The ball to place when released from the gantry.
    pending_ball: Option<[f32; 3]>,
    ball_from_pelvis: Option<[f32; 2]>,
    /// The ball's setup (its contact set).
    ball: BallSetup,
}

fn v3(v: rapier3d::glamx::Vec3) -> [f32; 3] {
    [v.x, v.y, v.z]
}

impl SimG1 {
    /// The G1 standing in its default pose, the ball placed as `setup` says.
    /// Until the first command the motors hold the pose with the stiff
    /// standing gains.
    pub fn new(setup: &SimSetup) -> SimG1 {
        let model = Model::builtin_g1();
        let default = WorldConfig::default();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ground_contact_hz: setup.ground_contact_hz.unwrap_or(default.ground_contact_hz),
            solver_iterations: setup.solver_iterations.unwrap_or(default.solver_iterations),
            ..default
        };
        let mut world = G1World::new(&model, &cfg, &G1World::default_pose());
        if setup.gantry && !setup.pin_pelvis {
            let mut base = world.base_pose();
            base.translation.z += GANTRY_HOIST_M;
            world = G1World::with_base(
                &model,
                &cfg,
                &G1World::default_pose(),
                &bk_trainer::sim::world::isometry(&base),
                None,
            );
        }
        world.set_targets(&DEFAULT_POSE);
        let mut pending_ball = None;
        let ball = setup.contact.ball_setup();
        if setup.place_ball {
            let center = setup.ball.unwrap_or_else(|| {
                let b = world.base_pose().translation;
                let base = Isometry3::from_parts(
                    Translation3::new(b.x as f64, b.y as f64, b.z as f64),
                    UnitQuaternion::identity(),
                );
                let (_, p) = pinned_strike(
                    &model,
                    &Motion::embedded_kick().resampled(50.0),
                    ball.ball.radius,
                    &base,
                );
                [p.x as f32, p.y as f32, p.z as f32]
            });
            let center = match setup.ball_from_pelvis {
                Some([dx, dy]) => {
                    let b = world.base_pose().translation;
                    [b.x + dx, b.y + dy, ball.ball.radius as f32]
                }
                None => center,
            };
            world.place_ball(ball, center);
            if setup.gantry && !setup.pin_pelvis {
                // Put down again, relative to the pelvis, when the robot is let go.
                pending_ball = Some(center);
            }
        }
        if setup.pin_pelvis || setup.gantry {
            world.set_root_pinned(true);
        }
        SimG1 {
            world,
            command: JointCommand::new(),
            torque_commands: 0,
            prev_base_vel: [0.0; 3],
            accel: [0.0, 0.0, 9.81],
            fall_height: 0.45,
            model,
            cfg,
            pending_ball,
            ball_from_pelvis: setup.ball_from_pelvis,
            ball,
        }
    }

    /// Where the ball goes, relative to the pelvis, when the gantry lets go.
    pub fn set_ball_from_pelvis(&mut self, offset: [f32; 2]) {
        self.ball_from_pelvis = Some(offset);
    }

    /// Lets go of the gantry: the robot, at rest in its current joint angles, is
    /// set down on both feet ([`G1World::set_down_on_both_feet`]) with the
    /// current motor commands, and the ball is put down.
    pub fn release(&mut self) {
        let q: [f64; NUM_JOINTS] = self.world.joint_positions().map(f64::from);
        let steps = self.world.steps;
        let mut world = set_down(&self.model, &self.cfg, &q);
        world.steps = steps;
        if let Some(mut c) = self.pending_ball.take() {
            if let Some([dx, dy]) = self.ball_from_pelvis {
                let b = world.base_pose().translation;
                c = [b.x + dx, b.y + dy, self.ball.ball.radius as f32];
            }
            world.place_ball(self.ball, c);
        }
        let c = self.command;
        self.world = world;
        self.apply(&c);
    }

    /// Applies a joint command to the motors (the simulated driver).
    pub fn apply(&mut self, c: &JointCommand) {
        self.command = *c;
        let q = self.world.joint_positions();
        let cmd = |q: f32, dq: f32, kp: f32, kd: f32, tau_ff: f32| MotorCommand {
            q,
            dq,
            kp,
            kd,
            tau_ff: if tau_ff.is_finite() { tau_ff } else { 0.0 },
        };
        let commands: [MotorCommand; NUM_JOINTS] = match CommandMode::from_code(c.mode) {
            Some(CommandMode::DriverPd) => {
                std::array::from_fn(|t| cmd(c.q[t], c.dq[t], c.kp[t], c.kd[t], c.tau_ff[t]))
            }
            Some(CommandMode::Damping) => {
                std::array::from_fn(|t| cmd(q[t], 0.0, 0.0, c.kd[t], 0.0))
            }
            Some(CommandMode::Torque) => {
                self.torque_commands += 1;
                std::array::from_fn(|t| cmd(q[t], 0.0, 0.0, 0.0, c.tau_ff[t]))
            }
            Some(CommandMode::Passive) | None => {
                std::array::from_fn(|t| cmd(q[t], 0.0, 0.0, 0.0, 0.0))
            }
        };
        self.world.set_commands(&commands);
    }

    /// One physics step (5 ms).
    pub fn step(&mut self) {
        self.world.step();
        let (v, _) = self.world.base_velocity();
        let v = v3(v);
        let rot = self.base_rot();
        // Specific force (what an accelerometer reads): a − g, in the base frame.
        let a = [
            (v[0] - self.prev_base_vel[0]) / DT as f32,
            (v[1] - self.prev_base_vel[1]) / DT as f32,
            (v[2] - self.prev_base_vel[2]) / DT as f32 + 9.81,
        ];
        self.accel = rot.rotate_inverse(a);
        self.prev_base_vel = v;
    }

    fn base_rot(&self) -> Quat {
        let r = self.world.base_pose().rotation;
        Quat {
            w: r.w,
            x: r.x,
            y: r.y,
            z: r.z,
        }
    }

    /// The sensors: joints, IMU (pelvis), the driver's torque estimate.
    pub fn low_state(&self, sequence: u64, now_ns: u64) -> LowState {
        let mut s = LowState::new();
        s.sequence = sequence;
        s.timestamp_ns = now_ns;
        s.joint_pos = self.world.joint_positions();
        s.joint_vel = self.world.joint_velocities();
        // The driver's torque estimate: what the actuator applied last step.
        s.joint_torque = *self.world.applied_torques();
        let rot = self.base_rot();
        s.imu_quat = [rot.w, rot.x, rot.y, rot.z];
        let (_, w) = self.world.base_velocity();
        s.imu_ang_vel = rot.rotate_inverse(v3(w));
        s.imu_accel = self.accel;
        s
    }

    /// The ball as perception reports it: centre and velocity in the base frame.
    pub fn ball_state(&self, sequence: u64, now_ns: u64) -> BallState {
        let mut b = BallState::new();
        b.sequence = sequence;
        b.timestamp_ns = now_ns;
        let Some(ball) = self.world.ball.as_ref() else {
            return b;
        };
        let body = &self.world.world.bodies[ball.handle];
        let base = self.world.base_pose();
        let (bv, bw) = self.world.base_velocity();
        let p = v3(body.translation());
        let rot = self.base_rot();
        b.valid = 1;
        b.position = point_in_base(v3(base.translation), rot, p);
        b.velocity = velocity_in_base(
            v3(base.translation),
            rot,
            v3(bv),
            v3(bw),
            p,
            v3(body.linvel()),
        );
        b
    }

    /// Ground truth in the world frame.
    pub fn truth(&self, now_ns: u64) -> SimTruth {
        let mut t = SimTruth::new();
        t.sequence = self.world.steps;
        t.timestamp_ns = now_ns;
        t.sim_time_us = (self.world.steps as f64 * DT * 1e6) as u32;
        let base = self.world.base_pose();
        t.base_position = v3(base.translation);
        let r = self.base_rot();
        t.base_quat = [r.w, r.x, r.y, r.z];
        if base.translation.z < self.fall_height {
            t.flags |= truth_flags::FALLEN;
        }
        if let Some(ball) = self.world.ball.as_ref() {
            let body = &self.world.world.bodies[ball.handle];
            t.ball_position = v3(body.translation());
            t.ball_velocity = v3(body.linvel());
            t.ball_spin = v3(body.angvel());
            for i in &ball.impacts {
                t.flags |= match i.foot {
                    Foot::Right => truth_flags::RIGHT_FOOT_TOUCHED,
                    Foot::Left => truth_flags::LEFT_FOOT_TOUCHED,
                };
            }
        }
        t
    }
}

/// The robot at rest in joint angles `q`, set down on both feet
/// ([`G1World::set_down_on_both_feet`]).
pub fn set_down(model: &Model, cfg: &WorldConfig, q: &[f64; NUM_JOINTS]) -> G1World {
    G1World::set_down_on_both_feet(model, cfg, q, None)
}

/// How the simulator keeps time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// A step every 5 ms of `CLOCK_MONOTONIC`.
    RealTime,
    /// A step per new joint command.
    LockStep,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct SimReport {
    /// Physics steps.
    pub steps: u64,
    /// Commands applied.
    pub commands: u64,
    /// Deadlines missed (real time).
    pub overruns: u64,
    /// The last ground truth.
    pub truth: SimTruth,
    /// Torque-mode commands applied.
    pub torque_commands: u64,
    /// Times the commands stopped for longer than the driver's timeout and
    /// it fell back to damping by itself.
    pub command_timeouts: u64,
}

/// The simulated drivers' own watchdog, as the robot's: no new joint command
/// for `after` (real time only) and every motor falls back to damping with
/// `kd` until commands resume (a runtime killed, or hung).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandTimeout {
    /// How long without a new command, ns.
    pub after_ns: u64,
    /// The damping gain then, N·m·s/rad.
    pub kd: f32,
}

impl Default for CommandTimeout {
    /// 50 ms (the G1 bridge's default) and kd 8 (unitree_rl_gym's damping exit).
    fn default() -> CommandTimeout {
        CommandTimeout {
            after_ns: 50_000_000,
            kd: 8.0,
        }
    }
}

impl CommandTimeout {
    /// The command the drivers apply when it has run out.
    pub fn damping(&self) -> JointCommand {
        let mut c = JointCommand::new();
        c.mode = CommandMode::Damping as u32;
        c.kd = [self.kd; NUM_JOINTS];
        c
    }
}

/// The gantry follows the runtime's status: it lets the robot go when the
/// runtime runs, and catches it where it is when the runtime stops running.
fn follow_the_runtime(
    status: &iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        RuntimeStatus,
        (),
    >,
    sim: &mut SimG1,
    on_gantry: &mut bool,
    caught: &mut bool,
) {
    while let Ok(Some(s)) = status.receive() {
        let running = s.payload().mode == RuntimeMode::Running as u32;
        if !*on_gantry && !running && !*caught {
            // The runtime is done (or stopped): the gantry catches the
            // robot where it is, as on a hoist.
            *caught = true;
            sim.world.set_root_pinned(true);
            tracing::info!(
                "runtime left Running: caught by the gantry at step {}",
                sim.world.steps
            );
        }
        if *on_gantry && running {
            *on_gantry = false;
            sim.release();
            tracing::info!(
                "runtime running: released from the gantry at step {}",
                sim.world.steps
            );
        }
    }
}

/// Runs the simulator behind `services` until `stop` or `max_steps`; in real
/// time the drivers damp by themselves after `timeout` without a command; in
/// lock-step at most `lockstep_hz` steps a second when given (a recorder that
/// must keep up: long soaks).
pub fn run(
    services: &ServiceNames,
    setup: &SimSetup,
    pace: Pace,
    max_steps: Option<u64>,
    timeout: CommandTimeout,
    lockstep_hz: Option<f64>,
    stop: &AtomicBool,
) -> Result<SimReport, IpcError> {
    let node = create_node(&format!("bk_sim_{}", std::process::id()))?;
    let low_pub = publisher::<LowState>(&node, &services.low_state)?;
    let ball_pub = publisher::<BallState>(&node, &services.ball_state)?;
    let truth_pub = publisher::<SimTruth>(&node, &services.sim_truth)?;
    let commands = subscriber_with_buffer::<JointCommand>(&node, &services.joint_command, 16)?;
    let status = subscriber_with_buffer::<RuntimeStatus>(&node, &services.status, 16)?;
    let mut on_gantry = setup.gantry && !setup.pin_pelvis;
    let mut caught = false;
    let mut sim = SimG1::new(setup);
    let mut clock = MonotonicClock;
    let period = (DT * 1e9) as u64;
    let mut schedule = Schedule::new(clock.now_ns() + period, period);
    let mut applied = 0u64;
    let mut last_seq = 0u64;
    let mut warned = false;
    let mut last_command_ns = None;
    let mut timed_out = false;
    let mut command_timeouts = 0;
    let paced_from = monotonic_ns();
    // Real time: stamp with CLOCK_MONOTONIC; lock-step: with simulated time.
    let publish = |sim: &SimG1, k: u64| {
        let now = match pace {
            Pace::RealTime => monotonic_ns(),
            Pace::LockStep => sim.world.steps * period,
        };
        // The low state last: once a reader sees it, the ball state of the same
        // step is there too (the lock-step clock waits on the low state).
        let _ = truth_pub.send_copy(sim.truth(now));
        let _ = ball_pub.send_copy(sim.ball_state(k, now));
        let _ = low_pub.send_copy(sim.low_state(k, now));
    };
    publish(&sim, 0);
    while !stop.load(Ordering::Relaxed) && max_steps.is_none_or(|m| sim.world.steps < m) {
        let mut newest = None;
        match pace {
            Pace::RealTime => {
                clock.sleep_until_ns(schedule.next_deadline());
                while let Ok(Some(c)) = commands.receive() {
                    newest = Some(*c.payload());
                }
            }
            Pace::LockStep => {
                let mut waited = 0u32;
                loop {
                    while let Ok(Some(c)) = commands.receive() {
                        if c.payload().sequence > last_seq {
                            newest = Some(*c.payload());
                        }
                    }
                    if newest.is_some() || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_micros(50));
                    waited += 1;
                    // Until the runtime's first command, say the first state again
                    // now and then (a subscriber that joins later missed it); the
                    // same bytes, so the run stays deterministic.
                    if applied == 0 && waited.is_multiple_of(100) {
                        publish(&sim, 0);
                    }
                }
            }
        }
        if setup.gantry && !setup.pin_pelvis {
            follow_the_runtime(&status, &mut sim, &mut on_gantry, &mut caught);
        }
        if pace == Pace::RealTime {
            let now = monotonic_ns();
            if newest.is_some() {
                last_command_ns = Some(now);
                if timed_out {
                    timed_out = false;
                    tracing::info!("commands resumed at step {}", sim.world.steps);
                }
            } else if !timed_out
                && last_command_ns.is_some_and(|t| now.saturating_sub(t) > timeout.after_ns)
            {
                timed_out = true;
                command_timeouts += 1;
                sim.apply(&timeout.damping());
                tracing::warn!(
                    "no command for {} ms: the drivers damp by themselves (step {})",
                    timeout.after_ns / 1_000_000,
                    sim.world.steps
                );
            }
        }
        if let Some(c) = newest {
            last_seq = c.sequence;
            sim.apply(&c);
            applied += 1;
            if sim.torque_commands > 0 && !warned {
                warned = true;
                tracing::warn!(
                    "torque-mode commands are applied as damping: run the runtime with control.mode = \"driver_pd\""
                );
            }
        } else if pace == Pace::LockStep {
            break; // stopped while waiting
        }
        sim.step();
        let k = sim.world.steps;
        if let (Pace::LockStep, Some(hz)) = (pace, lockstep_hz) {
            // No faster than `hz`: each step waits for its slot.
            let due = paced_from + (k as f64 / hz * 1e9) as u64;
            let now = monotonic_ns();
            if due > now {
                std::thread::sleep(std::time::Duration::from_nanos(due - now));
            }
        }
        publish(&sim, k);
        if pace == Pace::RealTime {
            schedule.complete(monotonic_ns());
        }
    }
    Ok(SimReport {
        steps: sim.world.steps,
        commands: applied,
        overruns: schedule.overruns(),
        truth: sim.truth(monotonic_ns()),
        torque_commands: sim.torque_commands,
        command_timeouts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bk_shared::joints::JOINTS;

    #[test]
    fn sensors_report_the_standing_robot_and_the_ball_ahead() {
        let mut sim = SimG1::new(&SimSetup::default());
        for _ in 0..100 {
            sim.step();
        }
        let s = sim.low_state(1, 42);
        for (t, (q, q0)) in s.joint_pos.iter().zip(DEFAULT_POSE).enumerate() {
            assert!((q - q0).abs() < 0.1, "joint {t}");
        }
        // standing still: the accelerometer reads +g up
        assert!((s.imu_accel[2] - 9.81).abs() < 1.0, "{:?}", s.imu_accel);
        let b = sim.ball_state(1, 42);
        assert_eq!(b.valid, 1);
        // ahead of the pelvis, to the right (the right foot kicks), on the ground
        assert!(
            b.position[0] > 0.0 && b.position[0] < 0.6,
            "{:?}",
            b.position
        );
        assert!(b.position[2] < -0.4, "{:?}", b.position);
        let t = sim.truth(42);
        assert_eq!(t.flags & truth_flags::FALLEN, 0);
        assert!((t.ball_position[2] - 0.11).abs() < 0.01);
    }

    #[test]
    fn the_gantry_sets_the_robot_down_on_its_left_foot_with_the_ball_placed() {
        let mut sim = SimG1::new(&SimSetup {
            gantry: true,
            ball_from_pelvis: Some([0.25, -0.2]),
            ..SimSetup::default()
        });
        // on the gantry: pinned, the ball already on the field (valid ball state)
        assert_eq!(sim.ball_state(0, 0).valid, 1);
        let z0 = sim.world.base_pose().translation.z;
        for _ in 0..50 {
            sim.step();
        }
        // (a fixed impulse joint: held to within millimetres)
        let sag = (sim.world.base_pose().translation.z - z0).abs();
        assert!(sag < 0.003, "pinned: moved {sag} m");
        // hoisted: both feet hang free (ankle-roll links well above the
        // ~4 cm they stand at), so the joints hold the commanded pose
        for link in [5, 11] {
            let z = sim.world.link_pose(link).translation.z;
            assert!(z > 0.1, "link {link} at {z} m on the gantry");
        }
        sim.release();
        let base = sim.world.base_pose().translation;
        // set down: lowered by the hoist (the same joint angles)
        let drop = z0 - base.z;
        assert!((drop - GANTRY_HOIST_M).abs() < 0.03, "lowered {drop} m");
        let t = sim.truth(0);
        assert!((t.ball_position[0] - (base.x + 0.25)).abs() < 1e-4);
        assert!((t.ball_position[1] - (base.y - 0.2)).abs() < 1e-4);
        // both soles level on average: their z axes tilt equally (and little)
        let up = |t| sim.world.link_pose(t).rotation * rapier3d::glamx::Vec3::Z;
        let (l, r) = (up(5), up(11));
        assert!(l.z > 0.98 && r.z > 0.98, "{l:?} {r:?}");
        // and free: the robot settles under gravity (the pelvis moves)
        for _ in 0..20 {
            sim.step();
        }
        assert!(sim.world.base_pose().translation.z != base.z);
    }

    #[test]
    fn driver_commands_move_the_joints_and_damping_holds_still() {
        let mut sim = SimG1::new(&SimSetup {
            pin_pelvis: true,
            place_ball: false,
            ..SimSetup::default()
        });
        let mut c = JointCommand::new();
        c.mode = CommandMode::DriverPd as u32;
        c.q = DEFAULT_POSE;
        c.q[22] += 0.4;
        c.kp = std::array::from_fn(|t| JOINTS[t].kp * 3.0);
        c.kd = std::array::from_fn(|t| JOINTS[t].kd * 2.0);
        for _ in 0..200 {
            sim.apply(&c);
            sim.step();
        }
        let q = sim.world.joint_positions();
        assert!((q[22] - c.q[22]).abs() < 0.05, "{} vs {}", q[22], c.q[22]);
        let s = sim.low_state(0, 0);
        assert!(s.joint_torque.iter().all(|t| t.is_finite()));
    }

    #[test]
    fn torque_commands_drive_the_motors_and_the_torque_estimate_reports_them() {
        let mut sim = SimG1::new(&SimSetup {
            pin_pelvis: true,
            place_ball: false,
            ..SimSetup::default()
        });
        let before = sim.world.joint_positions()[22];
        let mut c = JointCommand::new();
        c.mode = CommandMode::Torque as u32;
        c.tau_ff[22] = 3.0;
        for _ in 0..20 {
            sim.apply(&c);
            sim.step();
        }
        let q = sim.world.joint_positions()[22];
        assert!(
            q > before + 0.05,
            "the elbow turned with the torque: {before} -> {q}"
        );
        assert_eq!(sim.torque_commands, 20);
        // The driver's torque estimate is what the actuator applied.
        let s = sim.low_state(0, 0);
        assert!(
            (s.joint_torque[22] - 3.0).abs() < 1e-6,
            "{}",
            s.joint_torque[22]
        );
        // A non-finite feed-forward torque applies nothing.
        c.tau_ff[22] = f32::NAN;
        sim.apply(&c);
        sim.step();
        assert_eq!(sim.low_state(0, 0).joint_torque[22], 0.0);
    }
}
