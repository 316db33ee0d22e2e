//! # bk-g1-bridge
//!
//! The process between the runtime's iceoryx2 services and the Unitree G1's
//! DDS topics: `rt/lowstate` (`unitree_hg::msg::dds_::LowState_`) in, CRC
//! checked and mapped to the runtime's [`bk_shared::ipc::LowState`], the
//! wireless remote to [`bk_shared::ipc::OperatorCommand`]s; the runtime's
//! [`bk_shared::ipc::JointCommand`] out as `rt/lowcmd` (`LowCmd_`) at the
//! robot's rate, with the wrists held, the CRC unitree_sdk2 computes and
//! `mode_machine` echoed. It protects the robot by itself: a silent runtime
//! gets damping until commands resume and an operator resets; a silent robot
//! gets nothing.
//!
//! - [`translate`]: what to forward and what to send, without I/O (tested);
//! - [`dds`]: the rustdds endpoints, frames carried as raw CDR;
//! - [`motion_switcher`]: releasing the robot's own motion control over DDS;
//! - [`process`]: the loop.
#![deny(missing_docs)]

pub mod dds;
pub mod motion_switcher;
pub mod process;
pub mod translate;
