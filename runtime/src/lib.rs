//! # bk-runtime
//!
//! The on-robot side of Banana Kick. Start-up may allocate; the control tick may
//! not. The pieces, each preallocated at start-up:
//!
//! - [`policy`]: the frozen actor loaded from a policy file, verified against the
//!   shared layout, evaluated without allocation;
//! - [`controller`]: the 200 Hz tick — inputs, safety checks, mode machine,
//!   50 Hz policy, PD, joint command and status — pure logic;
//! - [`clock`]: absolute-deadline timing (live) behind a trait, so a replay can
//!   drive the same loop;
//! - [`ipc`]: the iceoryx2 services (low state, ball state, operator in; joint
//!   command and status out, published off the RT thread);
//! - [`realtime`]: memory locking, SCHED_FIFO and CPU pinning;
//! - [`run`]: the loop that ties them together, and start-up;
//! - [`replay`]: a recording drives that same loop (replay clock, inputs, and a
//!   command check), bit-exact.
#![deny(missing_docs)]

pub mod alloc_watch;
pub mod clock;
pub mod controller;
pub mod ipc;
pub mod policy;
pub mod realtime;
pub mod replay;
pub mod run;
pub mod tick_record;

pub use controller::{Controller, ControllerConfig, RejectedStates, TickInputs};
pub use policy::{FrozenPolicy, PolicyLoadError};
