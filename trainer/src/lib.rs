//! # bk-trainer
//!
//! The offline side of Banana Kick: the G1 model ([`model`]) — loaded from any
//! URDF through `urdf-rs` or from the built-in data, with forward kinematics in
//! `nalgebra` and a strict check against the shared joint table — RISE as a
//! library of pure functions on kick responses ([`rise`]), the paper's fixed
//! evaluation protocol ([`evaluation`]), and the `bk-train` command line. The
//! simulation, PPO and the imitation prior are built on them.
#![warn(missing_docs)]

pub mod ball;
pub mod evaluation;
pub mod experiment;
pub mod export;
pub mod files;
pub mod learning;
pub mod model;
pub mod motion;
pub mod report;
pub mod rise;
pub mod rng;
pub mod sim;
