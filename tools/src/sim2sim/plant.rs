//! What the runtime sees of a simulated G1: the plant's state each tick, its
//! first foot–ball contact, the [`Plant`] both engines implement, the
//! runtime's messages made from a state, and the errors of a run.

use bk_shared::ipc::{BallState, JointCommand, LowState};
use bk_shared::joints::NUM_JOINTS;
use bk_shared::rotation::{Quat, point_in_base, velocity_in_base};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum Sim2SimError {
    /// The policy file.
    #[error(transparent)]
    Policy(#[from] bk_runtime::policy::PolicyLoadError),
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The MuJoCo process.
    #[error("MuJoCo (python3 with the `mujoco` package, `pip install mujoco==4.0.1`): {0}")]
    Mujoco(String),
    /// The MuJoCo model of the G1 is not at the path given.
    #[error("--mjcf {path}: {source} ({})", bk_trainer::sim::mujoco::MJCF_SOURCES)]
    Mjcf {
        /// The path given.
        path: PathBuf,
        /// Why it cannot be read.
        source: std::io::Error,
    },
}

/// The MuJoCo model `mjcf` made absolute, or [`Sim2SimError::Mjcf`] naming it
/// and where to get one; checked before any other process starts.
pub fn find_mjcf(mjcf: &Path) -> Result<PathBuf, Sim2SimError> {
    std::fs::canonicalize(mjcf)
        .and_then(|p| std::fs::File::open(&p).map(|_| p))
        .map_err(|source| Sim2SimError::Mjcf {
            path: mjcf.to_path_buf(),
            source,
        })
}

/// The two engines a plant runs on (`--engine`, `--only`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Engine {
    /// Our G1 in rapier.
    Rapier,
    /// MuJoCo on the G1's MJCF (python3 with `mujoco`).
    Mujoco,
}

/// What a plant reports after each tick.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Simulated time, s.
    #[serde(default)]
    pub t: f64,
    /// Joint angles (joint-table order), rad.
    pub q: Vec<f64>,
    /// Joint speeds, rad/s.
    pub dq: Vec<f64>,
    /// Torques applied, N·m.
    pub tau: Vec<f64>,
    /// Pelvis position, m.
    pub base_position: [f64; 3],
    /// Pelvis orientation (w, x, y, z).
    pub base_quat: [f64; 4],
    /// Pelvis velocity (world), m/s.
    pub base_velocity: [f64; 3],
    /// Pelvis angular velocity in the pelvis frame (the IMU's gyro), rad/s.
    pub gyro: [f64; 3],
    /// Specific force in the pelvis frame (the IMU's accelerometer), m/s².
    pub accel: [f64; 3],
    /// Ball centre (world), m.
    pub ball_position: [f64; 3],
    /// Ball velocity (world), m/s.
    pub ball_velocity: [f64; 3],
    /// Ball angular velocity (world), rad/s.
    pub ball_spin: [f64; 3],
    /// The first foot–ball contact, if any.
    pub first_contact: Option<FirstContact>,
}

/// The first foot–ball contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstContact {
    /// `left` or `right`.
    pub foot: String,
    /// The foot's velocity then (world), m/s.
    pub foot_velocity: [f64; 3],
}

/// A simulated G1 one tick at a time.
pub trait Plant {
    /// Its name.
    fn name(&self) -> String;
    /// The state now.
    fn state(&self) -> PlantState;
    /// Applies `c` for one 5 ms tick.
    fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError>;
    /// Lets go of the gantry: the robot, at rest in its joint angles, set down
    /// on both feet, the ball at `ball_from_pelvis` (x, y) from the pelvis.
    fn release(&mut self, ball_from_pelvis: [f64; 2]) -> Result<(), Sim2SimError>;
}

/// The state as the robot's sensors report it.
pub fn low_state(s: &PlantState, tick: u64, now_ns: u64) -> LowState {
    let mut l = LowState::new();
    l.sequence = tick;
    l.timestamp_ns = now_ns;
    for t in 0..NUM_JOINTS {
        l.joint_pos[t] = s.q[t] as f32;
        l.joint_vel[t] = s.dq[t] as f32;
        l.joint_torque[t] = s.tau.get(t).copied().unwrap_or(0.0) as f32;
    }
    l.imu_quat = s.base_quat.map(|x| x as f32);
    l.imu_ang_vel = s.gyro.map(|x| x as f32);
    l.imu_accel = s.accel.map(|x| x as f32);
    l
}

/// The ball as perception reports it: in the base frame.
pub fn ball_state(s: &PlantState, tick: u64, now_ns: u64) -> BallState {
    let mut b = BallState::new();
    b.sequence = tick;
    b.timestamp_ns = now_ns;
    b.valid = 1;
    let [w, x, y, z] = s.base_quat.map(|v| v as f32);
    let rot = Quat { w, x, y, z };
    let bp = s.base_position.map(|v| v as f32);
    let p = s.ball_position.map(|v| v as f32);
    // The base's angular velocity in the world frame.
    let omega = rot.rotate(s.gyro.map(|v| v as f32));
    b.position = point_in_base(bp, rot, p);
    b.velocity = velocity_in_base(
        bp,
        rot,
        s.base_velocity.map(|v| v as f32),
        omega,
        p,
        s.ball_velocity.map(|v| v as f32),
    );
    b
}
