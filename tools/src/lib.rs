//! # bk-tools
//!
//! Around the runtime, each binary a thin `main` over a module here:
//!
//! - [`sim`] (`bk-sim`): the trainer's simulated G1 and ball behind the robot's
//!   iceoryx2 services;
//! - [`record`] (`bk-record`): every service into MCAP (JSON + JSON Schema for
//!   Foxglove, raw bytes for replay, 3-D views);
//! - [`log`]: reading a recording back, with clear errors;
//! - [`channels`]: the channel layout both share;
//! - [`demo`] (`bk-demo`): sim, runtime and recorder together, one kick, its figures;
//! - [`hil`]: `bk-replay --hil`, a recording fed into a running runtime;
//! - [`sim2sim`] (`bk-sim2sim`): one kick through the runtime's controller in
//!   lock-step with our rapier G1 or MuJoCo's, the figures side by side;
//! - [`dds_g1`] (`bk-g1-sim`): MuJoCo's (or our) G1 behind the real robot's
//!   DDS topics, for `bk-g1-bridge` + `bk-runtime` sim-to-sim;
//! - [`static_ball`] (`bk-ball`): a ball at rest where the kick expects it, for
//!   runs without perception (bench, HIL, the G1 bridge's tests);
//! - `bk-replay`: a recording through the runtime's own loop
//!   ([`bk_runtime::replay`]), compared bit-exactly.
#![deny(missing_docs)]

pub mod channels;
pub mod dds_g1;
pub mod demo;
pub mod hil;
pub mod log;
pub mod meshes;
pub mod record;
pub mod sim;
pub mod sim2sim;
pub mod static_ball;
