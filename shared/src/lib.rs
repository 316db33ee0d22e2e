//! # bk-shared
//!
//! The single source of truth that the trainer (offline) and the runtime (on the
//! robot) both depend on, and nothing else:
//!
//! - [`joints`]: the Unitree G1's 23 actuated joints — order, axes, limits,
//!   default pose and PD gains;
//! - [`observation`]: the actor observation of the paper's `eq:obs-action`, with
//!   named index ranges and the one function that assembles it;
//! - [`action`]: the 23 joint-target offsets and how they become joint targets;
//! - [`rotation`]: the small quaternion algebra the observation needs;
//! - [`ipc`]: the fixed-size `#[repr(C)]` messages exchanged over shared memory;
//! - [`layout`]: a hash of the joint order and the observation/action layout;
//! - [`mlp`]: the allocation-free forward pass of the frozen actor;
//! - [`policy`]: the frozen-policy file format (writer and validating reader);
//! - [`crc`]: the CRC-32 used by the policy file;
//! - [`unitree`]: the G1's low-level DDS messages (XCDR1, Unitree's CRC, the
//!   29-slot motor map).
//!
//! The crate is `#![no_std]` and never allocates. Optional features add
//! `serde` derives (`serde`) and iceoryx2's `ZeroCopySend` derives (`iceoryx2`).
#![no_std]
#![deny(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod action;
pub mod crc;
pub mod ipc;
pub mod joints;
pub mod layout;
pub mod mlp;
pub mod observation;
pub mod policy;
pub mod rotation;
pub mod unitree;

pub use action::{ACTION_DIM, ActionOrigin};
pub use joints::{JOINTS, JointSpec, NUM_JOINTS};
pub use layout::LAYOUT_HASH;
pub use observation::{OBS_DIM, ObservationInput};
