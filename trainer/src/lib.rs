//! # bk-trainer
//!
//! The offline side of Banana Kick: the G1 model ([`model`]) — loaded from any
//! URDF through `urdf-rs` or from the built-in data, with forward kinematics in
//! `nalgebra` and a strict check against the shared joint table — RISE as a
//! library of pure functions on kick responses ([`rise`]), the paper's fixed
//! evaluation protocol ([`evaluation`]), and the `bk-train` command line. The
//! simulation, PPO and the imitation prior are built on them.
#![warn(missing_docs)]

pub mod adaptation;
pub mod aero;
pub mod ball;
pub mod calibrate;
pub mod calibration;
pub mod comparison;
pub mod contact;
pub mod csv;
pub mod curriculum;
pub mod durable;
pub mod evaluation;
pub mod flight;
pub mod imitation;
pub mod model;
pub mod motion;
pub mod mujoco;
pub mod nn;
pub mod onnx;
pub mod planting;
pub mod plot;
pub mod ppo;
pub mod prior;
pub mod report;
pub mod retarget;
pub mod rise;
pub mod rng;
pub mod run_report;
pub mod sim;
