//! The simulated G1 and ball in rapier: the world ([`world`]), the ball with
//! its aerodynamics and calibrated foot–ball impact ([`kick`]), and batched
//! kick environments with responses ([`env`]).

pub mod actuator;
pub mod articulation;
pub mod env;
pub mod kick;
pub mod mujoco;
pub mod playback;
pub mod randomisation;
pub mod swing;
pub mod world;

/// Physics steps per policy step (200 Hz / 50 Hz).
pub const DECIMATION: usize = 4;

pub use actuator::{JointDrive, MotorCommand};
pub use env::{Context, KickEnv, KickTask, Strike, StrikeArg, Termination, step_all};
pub use kick::{BallSetup, Foot, Impact};
pub use randomisation::{Randomisation, Variation};
pub use world::{ActuatorScales, G1World, WorldConfig};
