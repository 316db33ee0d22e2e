//! The messages exchanged over shared memory (iceoryx2) between the sensor and
//! motor-driver processes, the runtime, the simulator and the recorder.
//!
//! Every message is `#[repr(C)]`, fixed size, made only of integers and floats
//! with **no implicit padding** (checked at compile time), so its bytes are fully
//! defined: a recording of the raw bytes replays bit-exactly. Each starts with a
//! `version` field and has a stable type name ([`Message::TYPE_NAME`]), which is
//! also its iceoryx2 type name when the `iceoryx2` feature is on.
//!
//! [`Message::as_bytes`] is the in-memory (native, little-endian on every
//! supported target: x86-64 and the G1's aarch64 computer) representation.
//!
//! Times are `u64` nanoseconds of the sender's monotonic clock; sequence numbers
//! count from 0 per publisher.

use crate::joints::NUM_JOINTS;

/// What every IPC message type provides.
pub trait Message: Copy + Sized + 'static {
    /// Stable type name (iceoryx2 `type_name`, MCAP schema name).
    const TYPE_NAME: &'static str;
    /// Layout version; bump on any change to the fields.
    const VERSION: u32;
    /// The message's `version` field.
    fn version(&self) -> u32;

    /// The message's bytes (no padding: every byte is a field byte).
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: the implementors are `repr(C)` plain-old-data without padding
        // (asserted at compile time in this module), so all bytes are initialised.
        unsafe {
            core::slice::from_raw_parts((self as *const Self).cast::<u8>(), size_of::<Self>())
        }
    }

    /// Decodes a message from exactly `size_of::<Self>()` bytes and checks its version.
    fn from_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        if bytes.len() != size_of::<Self>() {
            return Err(DecodeError::Size {
                type_name: Self::TYPE_NAME,
                found: bytes.len(),
                expected: size_of::<Self>(),
            });
        }
        // SAFETY: the length matches, every bit pattern is valid for the integer
        // and float fields of the implementors, and `read_unaligned` has no
        // alignment requirement.
        let msg: Self = unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) };
        if msg.version() != Self::VERSION {
            return Err(DecodeError::Version {
                type_name: Self::TYPE_NAME,
                found: msg.version(),
                expected: Self::VERSION,
            });
        }
        Ok(msg)
    }
}

/// Why bytes are not a valid message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// Wrong number of bytes.
    Size {
        /// Message type.
        type_name: &'static str,
        /// Bytes given.
        found: usize,
        /// Bytes required.
        expected: usize,
    },
    /// Another layout version.
    Version {
        /// Message type.
        type_name: &'static str,
        /// Version found.
        found: u32,
        /// Version of this build.
        expected: u32,
    },
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            DecodeError::Size {
                type_name,
                found,
                expected,
            } => write!(f, "{type_name}: {found} bytes, expected {expected}"),
            DecodeError::Version {
                type_name,
                found,
                expected,
            } => write!(
                f,
                "{type_name}: version {found}, this build reads {expected}"
            ),
        }
    }
}

impl core::error::Error for DecodeError {}

#[cfg(feature = "iceoryx2")]
use iceoryx2_bb_derive_macros::ZeroCopySend;
#[cfg(feature = "iceoryx2")]
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Robot low state: joint sensors and the pelvis IMU, published by the sensor
/// process (or the simulator) at 200 Hz or faster.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.LowState.v1")
)]
#[repr(C)]
pub struct LowState {
    /// [`LowState::VERSION`].
    pub version: u32,
    /// Reserved, 0 (keeps the layout free of padding).
    pub reserved: u32,
    /// Sequence number.
    pub sequence: u64,
    /// Sample time, ns.
    pub timestamp_ns: u64,
    /// Joint positions, rad, joint-table order.
    pub joint_pos: [f32; NUM_JOINTS],
    /// Joint velocities, rad/s.
    pub joint_vel: [f32; NUM_JOINTS],
    /// Measured (estimated) joint torques, N·m.
    pub joint_torque: [f32; NUM_JOINTS],
    /// Pelvis IMU orientation, `(w, x, y, z)`, base → world.
    pub imu_quat: [f32; 4],
    /// IMU angular velocity, base frame, rad/s.
    pub imu_ang_vel: [f32; 3],
    /// IMU linear acceleration (specific force), base frame, m/s².
    pub imu_accel: [f32; 3],
    /// Reserved, 0.
    pub reserved2: u32,
}

/// Ball state from perception (or the simulator), in the robot's base (pelvis)
/// frame, as the observation uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.BallState.v1")
)]
#[repr(C)]
pub struct BallState {
    /// [`BallState::VERSION`].
    pub version: u32,
    /// 1 if the estimate is valid (ball seen), 0 otherwise.
    pub valid: u32,
    /// Sequence number.
    pub sequence: u64,
    /// Sample time, ns.
    pub timestamp_ns: u64,
    /// Ball centre in the base frame, m.
    pub position: [f32; 3],
    /// Ball velocity relative to the base, in the base frame, m/s.
    pub velocity: [f32; 3],
}

/// How the motor driver should use a [`JointCommand`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandMode {
    /// Motors off (zero torque).
    Passive = 0,
    /// Damping only: the driver applies `−kd q̇`.
    Damping = 1,
    /// The driver runs its own PD on `q`, `dq`, `kp`, `kd` plus `tau_ff`.
    DriverPd = 2,
    /// The driver applies `tau_ff` only (PD computed by the runtime).
    Torque = 3,
}

impl CommandMode {
    /// From its stored code.
    pub const fn from_code(c: u32) -> Option<CommandMode> {
        match c {
            0 => Some(CommandMode::Passive),
            1 => Some(CommandMode::Damping),
            2 => Some(CommandMode::DriverPd),
            3 => Some(CommandMode::Torque),
            _ => None,
        }
    }
}

/// Joint command to the motor driver, published by the runtime at 200 Hz.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.JointCommand.v1")
)]
#[repr(C)]
pub struct JointCommand {
    /// [`JointCommand::VERSION`].
    pub version: u32,
    /// [`CommandMode`] code.
    pub mode: u32,
    /// Sequence number.
    pub sequence: u64,
    /// Time the command was computed, ns.
    pub timestamp_ns: u64,
    /// Position targets, rad.
    pub q: [f32; NUM_JOINTS],
    /// Velocity targets, rad/s.
    pub dq: [f32; NUM_JOINTS],
    /// Stiffness, N·m/rad.
    pub kp: [f32; NUM_JOINTS],
    /// Damping, N·m·s/rad.
    pub kd: [f32; NUM_JOINTS],
    /// Feed-forward torque, N·m.
    pub tau_ff: [f32; NUM_JOINTS],
    /// Reserved, 0.
    pub reserved: u32,
}

/// What the runtime is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum RuntimeMode {
    /// Starting up.
    Init = 0,
    /// Waiting for the first fresh low state.
    WaitingForState = 1,
    /// Ramping to the default pose.
    SoftStart = 2,
    /// Running the policy.
    Running = 3,
    /// Damping after a fault or a stop, until an explicit reset.
    Damping = 4,
    /// Holding the default pose under PD, waiting for a start command.
    Hold = 5,
}

impl RuntimeMode {
    /// From its stored code.
    pub const fn from_code(c: u32) -> Option<RuntimeMode> {
        match c {
            0 => Some(RuntimeMode::Init),
            1 => Some(RuntimeMode::WaitingForState),
            2 => Some(RuntimeMode::SoftStart),
            3 => Some(RuntimeMode::Running),
            4 => Some(RuntimeMode::Damping),
            5 => Some(RuntimeMode::Hold),
            _ => None,
        }
    }
}

/// A stored mode code in words: the mode's name (`Running`), or `mode N` for a
/// code no mode has (the status line, the recording's events).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModeName(pub u32);

impl core::fmt::Display for ModeName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match RuntimeMode::from_code(self.0) {
            Some(m) => write!(f, "{m:?}"),
            None => write!(f, "mode {}", self.0),
        }
    }
}

/// What an operator asks of the runtime.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum OperatorAction {
    /// Nothing.
    None = 0,
    /// Start the policy (from `Hold`).
    Start = 1,
    /// Emergency stop: damping until a reset.
    Stop = 2,
    /// Leave damping: wait for state, soft start, hold.
    Reset = 3,
}

impl OperatorAction {
    /// From its stored code.
    pub const fn from_code(c: u32) -> Option<OperatorAction> {
        match c {
            0 => Some(OperatorAction::None),
            1 => Some(OperatorAction::Start),
            2 => Some(OperatorAction::Stop),
            3 => Some(OperatorAction::Reset),
            _ => None,
        }
    }
}

/// An operator command (e-stop, reset, start), e.g. from a remote or a console.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.OperatorCommand.v1")
)]
#[repr(C)]
pub struct OperatorCommand {
    /// [`OperatorCommand::VERSION`].
    pub version: u32,
    /// [`OperatorAction`] code.
    pub action: u32,
    /// Sequence number.
    pub sequence: u64,
    /// Send time, ns.
    pub timestamp_ns: u64,
}

impl OperatorCommand {
    /// A command with the version set.
    pub const fn new(action: OperatorAction) -> OperatorCommand {
        OperatorCommand {
            version: 1,
            action: action as u32,
            sequence: 0,
            timestamp_ns: 0,
        }
    }
}

/// Bits of [`RuntimeStatus::fault_flags`].
pub mod fault {
    /// Low state older than the watchdog allows.
    pub const STALE_LOW_STATE: u32 = 1 << 0;
    /// Ball state older than allowed (policy runs with the last valid one).
    pub const STALE_BALL_STATE: u32 = 1 << 1;
    /// Base tilt beyond the safety limit.
    pub const BAD_ORIENTATION: u32 = 1 << 2;
    /// A joint velocity beyond the safety limit.
    pub const JOINT_VELOCITY: u32 = 1 << 3;
    /// A non-finite input or policy output.
    pub const NON_FINITE: u32 = 1 << 4;
    /// A tick overran its deadline.
    pub const OVERRUN: u32 = 1 << 5;
    /// Base angular velocity beyond the safety limit.
    pub const BASE_ANG_VEL: u32 = 1 << 6;
    /// An operator e-stop.
    pub const ESTOP: u32 = 1 << 7;
    /// A sensor value out of its plausible range (a joint well beyond its limits,
    /// a quaternion far from unit norm).
    pub const OUT_OF_RANGE: u32 = 1 << 8;
    /// More than one process publishes on an input service (low state, ball
    /// state or operator): the runtime does not mix two sources.
    pub const SECOND_SOURCE: u32 = 1 << 9;

    /// Every fault bit with its name and what it means, lowest bit first.
    pub const ALL: [(u32, &str, &str); 10] = [
        (
            STALE_LOW_STATE,
            "STALE_LOW_STATE",
            "no fresh low state within the watchdog (sensor process or bridge gone)",
        ),
        (
            STALE_BALL_STATE,
            "STALE_BALL_STATE",
            "no fresh ball state (the policy runs on the last valid one)",
        ),
        (
            BAD_ORIENTATION,
            "BAD_ORIENTATION",
            "the base tilted past the safety limit",
        ),
        (
            JOINT_VELOCITY,
            "JOINT_VELOCITY",
            "a joint moved faster than its safety limit",
        ),
        (
            NON_FINITE,
            "NON_FINITE",
            "a non-finite sensor value or policy output",
        ),
        (OVERRUN, "OVERRUN", "a control tick overran its deadline"),
        (
            BASE_ANG_VEL,
            "BASE_ANG_VEL",
            "the base turned faster than the safety limit",
        ),
        (ESTOP, "ESTOP", "an operator stop"),
        (
            OUT_OF_RANGE,
            "OUT_OF_RANGE",
            "a sensor value out of its plausible range (a joint far past its limits, a quaternion far from unit norm)",
        ),
        (
            SECOND_SOURCE,
            "SECOND_SOURCE",
            "a second process publishes on an input service (low state, ball state or operator)",
        ),
    ];

    /// The faults set in `flags`: each one's name and meaning (unknown bits are
    /// left out; [`ALL`] lists every known one).
    pub fn set(flags: u32) -> impl Iterator<Item = (&'static str, &'static str)> {
        ALL.into_iter()
            .filter(move |(bit, _, _)| flags & bit != 0)
            .map(|(_, name, what)| (name, what))
    }

    /// The faults in a flag word as text, without allocating: their names
    /// (`JOINT_VELOCITY, BASE_ANG_VEL`), with `described` each followed by its
    /// meaning in brackets; `none` when no known bit is set.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub struct Words {
        /// The flags.
        pub flags: u32,
        /// Each name followed by its meaning.
        pub described: bool,
    }

    impl Words {
        /// The names of the faults in `flags`.
        pub const fn names(flags: u32) -> Words {
            Words {
                flags,
                described: false,
            }
        }

        /// The names and meanings of the faults in `flags`.
        pub const fn described(flags: u32) -> Words {
            Words {
                flags,
                described: true,
            }
        }
    }

    /// [`Trip::subject`] when the fault concerns no joint and no sensor.
    pub const SUBJECT_NONE: u32 = u32::MAX;
    /// [`Trip::subject`]: the IMU's orientation quaternion.
    pub const SUBJECT_IMU_QUAT: u32 = 0x100;
    /// [`Trip::subject`]: the IMU's angular velocity.
    pub const SUBJECT_IMU_ANG_VEL: u32 = 0x101;
    /// [`Trip::subject`]: the policy's output.
    pub const SUBJECT_POLICY: u32 = 0x102;

    /// What tripped a fault: which fault, what it concerns, the value measured
    /// and the limit it crossed. Units, by fault: stale states in ms since the
    /// last fresh one (limit: the watchdog), tilt in rad, joint and base speeds
    /// in rad/s, joint positions in rad (limit: the bound crossed, margin
    /// included), the quaternion as |q|² − 1 (limit: the tolerance), an
    /// overrun's tick work in µs (limit: the period). `subject` is a joint
    /// index (`crate::joints::JOINTS`), one of the `SUBJECT_*` codes, or, for
    /// [`SECOND_SOURCE`], the `tick_flags::MANY_*` bits. Its `Display` says it
    /// in words without allocating.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Trip {
        /// One fault bit; 0 for none.
        pub fault: u32,
        /// What the fault concerns (see the type's docs).
        pub subject: u32,
        /// The value measured.
        pub value: f32,
        /// The limit it crossed.
        pub limit: f32,
    }

    impl Trip {
        /// No fault.
        pub const NONE: Trip = Trip::of(0, SUBJECT_NONE, 0.0, 0.0);

        /// A trip of `fault` about `subject`.
        pub const fn of(fault: u32, subject: u32, value: f32, limit: f32) -> Trip {
            Trip {
                fault,
                subject,
                value,
                limit,
            }
        }

        /// A trip with nothing measured (an operator stop).
        pub const fn bare(fault: u32) -> Trip {
            Trip::of(fault, SUBJECT_NONE, 0.0, 0.0)
        }

        /// Whether a fault tripped.
        pub const fn is_some(&self) -> bool {
            self.fault != 0
        }

        fn joint_name(&self) -> Option<&'static str> {
            crate::joints::JOINTS
                .get(self.subject as usize)
                .map(|j| j.name)
        }
    }

    impl core::fmt::Display for Trip {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            let Some((name, what)) = set(self.fault).next() else {
                return f.write_str("none");
            };
            write!(f, "{name}: ")?;
            let (v, lim) = (self.value, self.limit);
            match (self.fault, self.joint_name()) {
                (STALE_LOW_STATE, _) => {
                    write!(f, "no fresh low state for {v:.0} ms, watchdog {lim:.0} ms")
                }
                (STALE_BALL_STATE, _) => {
                    write!(f, "no fresh ball state for {v:.0} ms, limit {lim:.0} ms")
                }
                (BAD_ORIENTATION, _) => write!(
                    f,
                    "base tilted {:.1}°, limit {:.1}°",
                    v.to_degrees(),
                    lim.to_degrees()
                ),
                (JOINT_VELOCITY, Some(j)) => {
                    write!(f, "{j} at {v:.2} rad/s, limit ±{lim:.2} rad/s")
                }
                (BASE_ANG_VEL, _) => {
                    write!(f, "base turning at {v:.2} rad/s, limit {lim:.2} rad/s")
                }
                (OUT_OF_RANGE, Some(j)) => {
                    write!(
                        f,
                        "{j} at {v:.3} rad, past its plausible bound {lim:.3} rad"
                    )
                }
                (OUT_OF_RANGE, None) if self.subject == SUBJECT_IMU_QUAT => write!(
                    f,
                    "IMU quaternion with |q|² − 1 = {v:.3}, tolerance ±{lim:.3}"
                ),
                (NON_FINITE, Some(j)) => write!(f, "{j} reads {v}"),
                (NON_FINITE, None) if self.subject == SUBJECT_IMU_QUAT => {
                    write!(f, "IMU orientation reads {v}")
                }
                (NON_FINITE, None) if self.subject == SUBJECT_IMU_ANG_VEL => {
                    write!(f, "IMU angular velocity reads {v}")
                }
                (NON_FINITE, None) if self.subject == SUBJECT_POLICY => {
                    f.write_str("the policy's output is not finite")
                }
                (OVERRUN, _) => write!(f, "tick work {v:.0} µs, period {lim:.0} µs"),
                (SECOND_SOURCE, _) => {
                    f.write_str("more than one publisher on")?;
                    let services = [
                        (super::tick_flags::MANY_LOW_STATE_SOURCES, " low state"),
                        (super::tick_flags::MANY_BALL_STATE_SOURCES, " ball state"),
                        (super::tick_flags::MANY_OPERATOR_SOURCES, " operator"),
                    ];
                    let mut first = true;
                    for (bit, service) in services {
                        if self.subject & bit != 0 {
                            if !first {
                                f.write_str(",")?;
                            }
                            first = false;
                            f.write_str(service)?;
                        }
                    }
                    if first {
                        f.write_str(" an input")?;
                    }
                    Ok(())
                }
                _ => f.write_str(what),
            }
        }
    }

    impl core::fmt::Display for Words {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            let mut any = false;
            for (name, what) in set(self.flags) {
                if any {
                    f.write_str(", ")?;
                }
                any = true;
                f.write_str(name)?;
                if self.described {
                    write!(f, " ({what})")?;
                }
            }
            if !any {
                f.write_str("none")?;
            }
            Ok(())
        }
    }
}

/// Runtime status, published every tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.RuntimeStatus.v2")
)]
#[repr(C)]
pub struct RuntimeStatus {
    /// [`RuntimeStatus::VERSION`].
    pub version: u32,
    /// [`RuntimeMode`] code.
    pub mode: u32,
    /// Sequence number (= tick count).
    pub sequence: u64,
    /// Tick time, ns.
    pub timestamp_ns: u64,
    /// Duration of the last tick's work, ns.
    pub last_tick_ns: u32,
    /// Longest tick so far, ns.
    pub max_tick_ns: u32,
    /// Number of ticks that missed their deadline.
    pub overruns: u64,
    /// [`fault`] bits raised so far.
    pub fault_flags: u32,
    /// Low states refused since start (saturating): a sequence
    /// number not newer than the last one taken (duplicated or reordered), or
    /// a timestamp that runs backwards or leaps ahead of the ticks between.
    /// Refused states do not refresh the low-state watchdog.
    pub rejected_low_states: u32,
    /// The fault that put the runtime into damping since the last reset (one
    /// [`fault`] bit, 0 for none): with the three fields after it, a
    /// [`fault::Trip`] ([`RuntimeStatus::trip`]).
    pub trip_fault: u32,
    /// [`fault::Trip::subject`] of the fault that damped.
    pub trip_subject: u32,
    /// [`fault::Trip::value`] of the fault that damped.
    pub trip_value: f32,
    /// [`fault::Trip::limit`] of the fault that damped.
    pub trip_limit: f32,
}

/// Bits of [`TickRecord::flags`].
pub mod tick_flags {
    /// `low_state` holds a low state received this tick.
    pub const LOW_STATE: u32 = 1 << 0;
    /// `ball_state` holds a ball state received this tick.
    pub const BALL_STATE: u32 = 1 << 1;
    /// `operator_action` holds an operator action received this tick.
    pub const OPERATOR: u32 = 1 << 2;
    /// A stop was requested before this tick: shutdown damping runs from here.
    pub const STOPPING: u32 = 1 << 3;
    /// More than one publisher on the low-state service this tick.
    pub const MANY_LOW_STATE_SOURCES: u32 = 1 << 4;
    /// More than one publisher on the ball-state service this tick.
    pub const MANY_BALL_STATE_SOURCES: u32 = 1 << 5;
    /// More than one publisher on the operator service this tick.
    pub const MANY_OPERATOR_SOURCES: u32 = 1 << 6;
    /// Any of the three.
    pub const MANY_SOURCES: u32 =
        MANY_LOW_STATE_SOURCES | MANY_BALL_STATE_SOURCES | MANY_OPERATOR_SOURCES;
}

/// What one control tick consumed: its deadline, wake time, the inputs it
/// received and the previous tick's work time. The runtime publishes one per tick
/// (from its publisher thread, never the control thread); a recording of these
/// plus the runtime's configuration and policy reproduces every command
/// bit-exactly (`bk-replay`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.TickRecord.v1")
)]
#[repr(C)]
pub struct TickRecord {
    /// [`TickRecord::VERSION`].
    pub version: u32,
    /// [`tick_flags`] bits.
    pub flags: u32,
    /// Tick number (the same as the tick's [`RuntimeStatus::sequence`]).
    pub sequence: u64,
    /// When the tick was due, ns.
    pub deadline_ns: u64,
    /// When it woke (the tick's time), ns.
    pub now_ns: u64,
    /// How long the previous tick's work took, ns (0 for the first).
    pub prev_work_ns: u64,
    /// [`OperatorAction`] code received this tick (valid with [`tick_flags::OPERATOR`]).
    pub operator_action: u32,
    /// CRC-32 of the policy file the runtime runs.
    pub policy_crc: u32,
    /// The low state received this tick (valid with [`tick_flags::LOW_STATE`]).
    pub low_state: LowState,
    /// The ball state received this tick (valid with [`tick_flags::BALL_STATE`]).
    pub ball_state: BallState,
}

/// Bits of [`SimTruth::flags`].
pub mod truth_flags {
    /// The right foot has touched the ball.
    pub const RIGHT_FOOT_TOUCHED: u32 = 1 << 0;
    /// The left foot has touched the ball.
    pub const LEFT_FOOT_TOUCHED: u32 = 1 << 1;
    /// The robot has fallen (pelvis below the fall height).
    pub const FALLEN: u32 = 1 << 2;
}

/// Ground truth of the simulator in the world frame (z up), for the recorder's
/// 3-D view and the demo's report. The robot has no such service.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("bk.SimTruth.v1")
)]
#[repr(C)]
pub struct SimTruth {
    /// [`SimTruth::VERSION`].
    pub version: u32,
    /// [`truth_flags`] bits.
    pub flags: u32,
    /// Physics step count.
    pub sequence: u64,
    /// Publish time, ns (the simulator's clock).
    pub timestamp_ns: u64,
    /// Pelvis position, m.
    pub base_position: [f32; 3],
    /// Pelvis orientation, quaternion (w, x, y, z).
    pub base_quat: [f32; 4],
    /// Ball centre, m.
    pub ball_position: [f32; 3],
    /// Ball velocity, m/s.
    pub ball_velocity: [f32; 3],
    /// Ball angular velocity, rad/s.
    pub ball_spin: [f32; 3],
    /// Simulated time, µs.
    pub sim_time_us: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

macro_rules! message {
    ($t:ty, $name:literal, $size:expr, $fields:expr) => {
        message!($t, $name, 1, $size, $fields);
    };
    ($t:ty, $name:literal, $version:literal, $size:expr, $fields:expr) => {
        impl Message for $t {
            const TYPE_NAME: &'static str = $name;
            const VERSION: u32 = $version;
            fn version(&self) -> u32 {
                self.version
            }
        }
        // No implicit padding: the size is the sum of the field sizes.
        const _: () = assert!(size_of::<$t>() == $size && $size == $fields);
        const _: () = assert!(size_of::<$t>() % align_of::<$t>() == 0);
    };
}

const F: usize = 4 * NUM_JOINTS;
message!(
    LowState,
    "bk.LowState.v1",
    344,
    4 + 4 + 8 + 8 + 3 * F + 16 + 12 + 12 + 4
);
message!(BallState, "bk.BallState.v1", 48, 4 + 4 + 8 + 8 + 12 + 12);
message!(
    JointCommand,
    "bk.JointCommand.v1",
    488,
    4 + 4 + 8 + 8 + 5 * F + 4
);
message!(
    RuntimeStatus,
    "bk.RuntimeStatus.v2",
    2,
    64,
    4 + 4 + 8 + 8 + 4 + 4 + 8 + 4 + 4 + 4 + 4 + 4 + 4
);
message!(OperatorCommand, "bk.OperatorCommand.v1", 24, 4 + 4 + 8 + 8);
message!(
    TickRecord,
    "bk.TickRecord.v1",
    440,
    4 + 4 + 8 + 8 + 8 + 8 + 4 + 4 + 344 + 48
);
message!(
    SimTruth,
    "bk.SimTruth.v1",
    96,
    4 + 4 + 8 + 8 + 12 + 16 + 12 + 12 + 12 + 4 + 4
);

impl LowState {
    /// A zeroed state with the version set and an identity orientation.
    pub const fn new() -> LowState {
        LowState {
            version: 1,
            reserved: 0,
            sequence: 0,
            timestamp_ns: 0,
            joint_pos: [0.0; NUM_JOINTS],
            joint_vel: [0.0; NUM_JOINTS],
            joint_torque: [0.0; NUM_JOINTS],
            imu_quat: [1.0, 0.0, 0.0, 0.0],
            imu_ang_vel: [0.0; 3],
            imu_accel: [0.0; 3],
            reserved2: 0,
        }
    }
}

impl BallState {
    /// An invalid (unseen) ball with the version set.
    pub const fn new() -> BallState {
        BallState {
            version: 1,
            valid: 0,
            sequence: 0,
            timestamp_ns: 0,
            position: [0.0; 3],
            velocity: [0.0; 3],
        }
    }
}

impl JointCommand {
    /// A passive (motors off) command with the version set.
    pub const fn new() -> JointCommand {
        JointCommand {
            version: 1,
            mode: CommandMode::Passive as u32,
            sequence: 0,
            timestamp_ns: 0,
            q: [0.0; NUM_JOINTS],
            dq: [0.0; NUM_JOINTS],
            kp: [0.0; NUM_JOINTS],
            kd: [0.0; NUM_JOINTS],
            tau_ff: [0.0; NUM_JOINTS],
            reserved: 0,
        }
    }
}

impl RuntimeStatus {
    /// An `Init` status with the version set.
    pub const fn new() -> RuntimeStatus {
        RuntimeStatus {
            version: 2,
            mode: RuntimeMode::Init as u32,
            sequence: 0,
            timestamp_ns: 0,
            last_tick_ns: 0,
            max_tick_ns: 0,
            overruns: 0,
            fault_flags: 0,
            rejected_low_states: 0,
            trip_fault: 0,
            trip_subject: fault::SUBJECT_NONE,
            trip_value: 0.0,
            trip_limit: 0.0,
        }
    }

    /// What put the runtime into damping ([`fault::Trip::NONE`] if nothing has).
    pub const fn trip(&self) -> fault::Trip {
        fault::Trip::of(
            self.trip_fault,
            self.trip_subject,
            self.trip_value,
            self.trip_limit,
        )
    }

    /// Sets the fields of [`RuntimeStatus::trip`].
    pub fn set_trip(&mut self, trip: fault::Trip) {
        self.trip_fault = trip.fault;
        self.trip_subject = trip.subject;
        self.trip_value = trip.value;
        self.trip_limit = trip.limit;
    }

    /// The size of a version-1 status (before the trip fields).
    pub const V1_SIZE: usize = 48;

    /// Reads a version-1 status (`bk.RuntimeStatus.v1`, recordings made before
    /// the trip fields): its fields, and no trip.
    pub fn from_v1_bytes(bytes: &[u8]) -> Result<RuntimeStatus, DecodeError> {
        const V1: &str = "bk.RuntimeStatus.v1";
        if bytes.len() != Self::V1_SIZE {
            return Err(DecodeError::Size {
                type_name: V1,
                found: bytes.len(),
                expected: Self::V1_SIZE,
            });
        }
        let found = u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
        if found != 1 {
            return Err(DecodeError::Version {
                type_name: V1,
                found,
                expected: 1,
            });
        }
        let mut full = [0u8; size_of::<RuntimeStatus>()];
        full[..Self::V1_SIZE].copy_from_slice(bytes);
        full[..4].copy_from_slice(&Self::VERSION.to_le_bytes());
        let mut s = RuntimeStatus::from_bytes(&full)?;
        s.set_trip(fault::Trip::NONE);
        Ok(s)
    }
}

macro_rules! default_new {
    ($($t:ty),*) => {$(
        impl Default for $t {
            fn default() -> Self {
                Self::new()
            }
        }
    )*};
}
impl TickRecord {
    /// An empty record with the version set.
    pub const fn new() -> TickRecord {
        TickRecord {
            version: 1,
            flags: 0,
            sequence: 0,
            deadline_ns: 0,
            now_ns: 0,
            prev_work_ns: 0,
            operator_action: 0,
            policy_crc: 0,
            low_state: LowState::new(),
            ball_state: BallState::new(),
        }
    }
}

impl SimTruth {
    /// A zeroed record with the version set and an identity orientation.
    pub const fn new() -> SimTruth {
        SimTruth {
            version: 1,
            flags: 0,
            sequence: 0,
            timestamp_ns: 0,
            base_position: [0.0; 3],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            ball_position: [0.0; 3],
            ball_velocity: [0.0; 3],
            ball_spin: [0.0; 3],
            sim_time_us: 0,
            reserved: 0,
        }
    }
}

default_new!(
    LowState,
    BallState,
    JointCommand,
    RuntimeStatus,
    TickRecord,
    SimTruth
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mode_code_in_words() {
        extern crate std;
        use std::string::ToString;
        assert_eq!(ModeName(RuntimeMode::Running as u32).to_string(), "Running");
        assert_eq!(ModeName(RuntimeMode::Damping as u32).to_string(), "Damping");
        assert_eq!(ModeName(9).to_string(), "mode 9");
    }

    #[test]
    fn every_fault_bit_has_one_name() {
        let mut all = 0u32;
        for (bit, name, what) in fault::ALL {
            assert_eq!(bit.count_ones(), 1, "{name}");
            assert_eq!(all & bit, 0, "{name} repeats a bit");
            assert!(!what.is_empty());
            all |= bit;
        }
        assert_eq!(all, (1 << 10) - 1);
        let mut names =
            fault::set(fault::JOINT_VELOCITY | fault::ESTOP | (1 << 20)).map(|(n, _)| n);
        assert_eq!(names.next(), Some("JOINT_VELOCITY"));
        assert_eq!(names.next(), Some("ESTOP"));
        assert_eq!(names.next(), None, "unknown bits are left out");
        extern crate std;
        use std::string::ToString;
        let both = fault::JOINT_VELOCITY | fault::BASE_ANG_VEL;
        assert_eq!(
            fault::Words::names(both).to_string(),
            "JOINT_VELOCITY, BASE_ANG_VEL"
        );
        assert_eq!(
            fault::Words::described(fault::ESTOP).to_string(),
            "ESTOP (an operator stop)"
        );
        assert_eq!(fault::Words::names(1 << 20).to_string(), "none");
    }

    #[test]
    fn a_trip_says_what_tripped_which_joint_and_which_limit() {
        extern crate std;
        use fault::*;
        use std::string::ToString;
        // left_knee_joint's upper limit 2.8798 + the 0.2 margin = 3.0798;
        // 0.6 rad = 34.38°, 0.7 rad = 40.11°; subject 99 is no joint (the
        // fault's meaning stands in).
        let many = tick_flags::MANY_BALL_STATE_SOURCES | tick_flags::MANY_OPERATOR_SOURCES;
        let cases = [
            (
                Trip::of(JOINT_VELOCITY, 9, -25.3, 20.0),
                "JOINT_VELOCITY: right_knee_joint at -25.30 rad/s, limit ±20.00 rad/s",
            ),
            (
                Trip::of(OUT_OF_RANGE, 3, 3.2, 3.0798),
                "OUT_OF_RANGE: left_knee_joint at 3.200 rad, past its plausible bound 3.080 rad",
            ),
            (
                Trip::of(OUT_OF_RANGE, SUBJECT_IMU_QUAT, 0.44, 0.2),
                "OUT_OF_RANGE: IMU quaternion with |q|² − 1 = 0.440, tolerance ±0.200",
            ),
            (
                Trip::of(BAD_ORIENTATION, SUBJECT_NONE, 0.7, 0.6),
                "BAD_ORIENTATION: base tilted 40.1°, limit 34.4°",
            ),
            (
                Trip::of(BASE_ANG_VEL, SUBJECT_IMU_ANG_VEL, 7.25, 6.0),
                "BASE_ANG_VEL: base turning at 7.25 rad/s, limit 6.00 rad/s",
            ),
            (
                Trip::of(STALE_LOW_STATE, SUBJECT_NONE, 55.0, 50.0),
                "STALE_LOW_STATE: no fresh low state for 55 ms, watchdog 50 ms",
            ),
            (
                Trip::of(NON_FINITE, 0, f32::NAN, 0.0),
                "NON_FINITE: left_hip_pitch_joint reads NaN",
            ),
            (
                Trip::of(NON_FINITE, SUBJECT_POLICY, f32::NAN, 0.0),
                "NON_FINITE: the policy's output is not finite",
            ),
            (
                Trip::of(SECOND_SOURCE, many, 0.0, 0.0),
                "SECOND_SOURCE: more than one publisher on ball state, operator",
            ),
            (Trip::bare(ESTOP), "ESTOP: an operator stop"),
            (Trip::NONE, "none"),
            (
                Trip::of(JOINT_VELOCITY, 99, 1.0, 1.0),
                "JOINT_VELOCITY: a joint moved faster than its safety limit",
            ),
        ];
        for (trip, words) in cases {
            assert_eq!(trip.to_string(), words);
        }
    }

    #[test]
    fn a_version_1_status_reads_with_no_trip() {
        let mut v2 = RuntimeStatus::new();
        v2.mode = RuntimeMode::Damping as u32;
        v2.sequence = 77;
        v2.fault_flags = fault::ESTOP;
        v2.rejected_low_states = 3;
        v2.set_trip(fault::Trip::bare(fault::ESTOP));
        let mut v1 = [0u8; RuntimeStatus::V1_SIZE];
        v1.copy_from_slice(&v2.as_bytes()[..RuntimeStatus::V1_SIZE]);
        v1[..4].copy_from_slice(&1u32.to_le_bytes());
        let read = RuntimeStatus::from_v1_bytes(&v1).unwrap();
        assert_eq!(read.version, RuntimeStatus::VERSION);
        assert_eq!((read.mode, read.sequence), (v2.mode, 77));
        assert_eq!(
            (read.fault_flags, read.rejected_low_states),
            (fault::ESTOP, 3)
        );
        assert_eq!(read.trip(), fault::Trip::NONE);
        assert!(matches!(
            RuntimeStatus::from_v1_bytes(&v1[..40]),
            Err(DecodeError::Size { found: 40, .. })
        ));
        v1[0] = 2;
        assert!(matches!(
            RuntimeStatus::from_v1_bytes(&v1),
            Err(DecodeError::Version { found: 2, .. })
        ));
        assert!(
            RuntimeStatus::from_bytes(v2.as_bytes())
                .unwrap()
                .trip()
                .is_some()
        );
    }

    #[test]
    fn versions_and_names() {
        assert_eq!(LowState::new().version(), LowState::VERSION);
        assert_eq!(BallState::new().version(), BallState::VERSION);
        assert_eq!(JointCommand::new().version(), JointCommand::VERSION);
        assert_eq!(RuntimeStatus::new().version(), RuntimeStatus::VERSION);
        extern crate std;
        let names = [
            (LowState::TYPE_NAME, LowState::VERSION),
            (BallState::TYPE_NAME, BallState::VERSION),
            (JointCommand::TYPE_NAME, JointCommand::VERSION),
            (RuntimeStatus::TYPE_NAME, RuntimeStatus::VERSION),
            (OperatorCommand::TYPE_NAME, OperatorCommand::VERSION),
            (TickRecord::TYPE_NAME, TickRecord::VERSION),
            (SimTruth::TYPE_NAME, SimTruth::VERSION),
        ];
        for (i, (a, version)) in names.iter().enumerate() {
            // The layout version is in the name: a reader never mistakes one
            // layout for another.
            assert!(
                a.starts_with("bk.") && a.ends_with(&std::format!(".v{version}")),
                "{a}"
            );
            for (b, _) in &names[i + 1..] {
                assert_ne!(a, b);
            }
        }
        assert_eq!(RuntimeStatus::VERSION, 2, "the trip fields");
    }

    #[test]
    fn byte_round_trip_is_exact() {
        let mut s = LowState::new();
        s.sequence = 42;
        s.timestamp_ns = 1_000_000_007;
        s.joint_pos[22] = -1.25;
        s.imu_accel = [0.0, 0.0, 9.81];
        let bytes = s.as_bytes();
        assert_eq!(bytes.len(), 344);
        // sequence sits at offset 8, little-endian on the supported targets
        assert_eq!(&bytes[8..16], &42u64.to_ne_bytes());
        let back = LowState::from_bytes(bytes).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.as_bytes(), bytes);

        let mut r = TickRecord::new();
        r.flags = tick_flags::LOW_STATE | tick_flags::STOPPING;
        r.low_state = s;
        r.prev_work_ns = 123_456;
        let rb = r.as_bytes();
        assert_eq!(rb.len(), 440);
        // the embedded low state starts after the 48-byte header
        assert_eq!(&rb[48..48 + 344], bytes);
        assert_eq!(TickRecord::from_bytes(rb).unwrap(), r);

        let mut c = JointCommand::new();
        c.mode = CommandMode::Torque as u32;
        c.tau_ff[3] = 12.5;
        assert_eq!(JointCommand::from_bytes(c.as_bytes()).unwrap(), c);
    }

    #[test]
    fn decode_errors() {
        let b = BallState::new();
        let bytes = b.as_bytes();
        assert_eq!(
            BallState::from_bytes(&bytes[..47]).unwrap_err(),
            DecodeError::Size {
                type_name: "bk.BallState.v1",
                found: 47,
                expected: 48
            }
        );
        let mut raw = [0u8; 48];
        raw.copy_from_slice(bytes);
        raw[0] = 9;
        assert_eq!(
            BallState::from_bytes(&raw).unwrap_err(),
            DecodeError::Version {
                type_name: "bk.BallState.v1",
                found: 9,
                expected: 1
            }
        );
    }

    #[test]
    fn mode_codes() {
        for m in [
            CommandMode::Passive,
            CommandMode::Damping,
            CommandMode::DriverPd,
            CommandMode::Torque,
        ] {
            assert_eq!(CommandMode::from_code(m as u32), Some(m));
        }
        for m in [
            RuntimeMode::Init,
            RuntimeMode::WaitingForState,
            RuntimeMode::SoftStart,
            RuntimeMode::Running,
            RuntimeMode::Damping,
            RuntimeMode::Hold,
        ] {
            assert_eq!(RuntimeMode::from_code(m as u32), Some(m));
        }
        assert_eq!(CommandMode::from_code(4), None);
        assert_eq!(RuntimeMode::from_code(6), None);
        for a in [
            OperatorAction::None,
            OperatorAction::Start,
            OperatorAction::Stop,
            OperatorAction::Reset,
        ] {
            assert_eq!(OperatorAction::from_code(a as u32), Some(a));
        }
        assert_eq!(OperatorAction::from_code(4), None);
    }

    #[cfg(feature = "iceoryx2")]
    #[test]
    fn iceoryx2_type_names_match() {
        // SAFETY: `type_name` is an unsafe trait fn only because implementors
        // promise a unique name; calling it is side-effect free.
        unsafe {
            assert_eq!(<LowState as ZeroCopySend>::type_name(), LowState::TYPE_NAME);
            assert_eq!(
                <BallState as ZeroCopySend>::type_name(),
                BallState::TYPE_NAME
            );
            assert_eq!(
                <JointCommand as ZeroCopySend>::type_name(),
                JointCommand::TYPE_NAME
            );
            assert_eq!(
                <RuntimeStatus as ZeroCopySend>::type_name(),
                RuntimeStatus::TYPE_NAME
            );
            assert_eq!(
                <OperatorCommand as ZeroCopySend>::type_name(),
                OperatorCommand::TYPE_NAME
            );
            assert_eq!(
                <TickRecord as ZeroCopySend>::type_name(),
                TickRecord::TYPE_NAME
            );
            assert_eq!(<SimTruth as ZeroCopySend>::type_name(), SimTruth::TYPE_NAME);
        }
    }

    #[cfg(feature = "serde")]
    #[test]
    fn serde_json_round_trip() {
        let mut s = BallState::new();
        s.valid = 1;
        s.position = [1.5, -0.25, 0.11];
        let j = serde_json::to_string(&s).unwrap();
        assert!(j.contains("\"position\":[1.5,-0.25,0.11]"), "{j}");
        let back: BallState = serde_json::from_str(&j).unwrap();
        assert_eq!(back, s);
    }
}
