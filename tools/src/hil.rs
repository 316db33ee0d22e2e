//! Hardware-in-the-loop replay: a recording's inputs fed into a *running*
//! `bk-runtime` (on the board) over iceoryx2 at the recorded timing, and its
//! answers checked two ways.
//!
//! 1. Self-consistency, exact: the runtime's own tick records of this session,
//!    replayed in process through the same loop with the same configuration and
//!    policy, must give its commands bit for bit (the board computes what the
//!    reference build computes).
//! 2. Against the recording, approximate: the board's wake-ups differ from the
//!    field run's, so which state each tick sees differs; the commands are aligned
//!    at the first tick that received a low state and their largest difference is
//!    reported.

use crate::log::Recording;
use bk_firmware_config::ServiceNames;
use bk_runtime::Controller;
use bk_runtime::clock::{Clock, MonotonicClock, monotonic_ns};
use bk_runtime::ipc::{IpcError, create_node, publisher, subscriber_with_buffer};
use bk_runtime::replay::{self, ReplayError, ReplayReport, compare_commands};
use bk_shared::ipc::{JointCommand, OperatorCommand, TickRecord, tick_flags};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Why a HIL session failed.
#[derive(Debug, thiserror::Error)]
pub enum HilError {
    /// The services.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No runtime answered.
    #[error(
        "no tick record from a runtime on {service} within {waited:?}: start bk-runtime with the same configuration"
    )]
    NoRuntime {
        /// The tick-record service.
        service: String,
        /// How long we waited.
        waited: Duration,
    },
    /// The self-consistency replay.
    #[error("replaying the runtime's own ticks: {0}")]
    Replay(#[from] ReplayError),
}

/// The outcome.
#[derive(Clone, Debug)]
pub struct HilReport {
    /// Ticks of the recording fed.
    pub fed: u64,
    /// Tick records received from the runtime.
    pub runtime_ticks: u64,
    /// The runtime's commands against an in-process replay of its own ticks.
    pub self_check: ReplayReport,
    /// Commands compared with the recording (aligned at the first low state).
    pub compared: u64,
    /// Of those, identical.
    pub identical: u64,
    /// Largest absolute difference from the recording's commands.
    pub max_abs_diff: f32,
}

/// What `bk-replay --hil` prints on stderr once its subscribers exist: a
/// runtime started from then on has every tick heard (a test waits for it
/// before starting the runtime).
pub const HIL_READY_LINE: &str = "bk-replay --hil: waiting for bk-runtime on";

/// Feeds `recording` into the runtime behind `services`; `check` is a fresh
/// controller with the runtime's configuration and policy. `ready` is called
/// once the tick-record and command subscribers exist, before any waiting.
pub fn run(
    services: &ServiceNames,
    recording: &Recording,
    mut check: Controller,
    wait_for_runtime: Duration,
    stop: &AtomicBool,
    ready: impl FnOnce(),
) -> Result<HilReport, HilError> {
    let node = create_node(&format!("bk_replay_hil_{}", std::process::id()))?;
    let low = publisher(&node, &services.low_state)?;
    let ball = publisher(&node, &services.ball_state)?;
    let operator = publisher::<OperatorCommand>(&node, &services.operator)?;
    let records_in = subscriber_with_buffer::<TickRecord>(&node, &services.tick_record, 256)?;
    let commands_in = subscriber_with_buffer::<JointCommand>(&node, &services.joint_command, 256)?;
    ready();
    let mut records: Vec<TickRecord> = Vec::new();
    let mut commands: Vec<JointCommand> = Vec::new();
    let drain = |records: &mut Vec<TickRecord>, commands: &mut Vec<JointCommand>| {
        while let Ok(Some(r)) = records_in.receive() {
            records.push(*r.payload());
        }
        while let Ok(Some(c)) = commands_in.receive() {
            commands.push(*c.payload());
        }
    };
    let t0 = Instant::now();
    while records.is_empty() {
        drain(&mut records, &mut commands);
        if t0.elapsed() > wait_for_runtime || stop.load(Ordering::Relaxed) {
            return Err(HilError::NoRuntime {
                service: services.tick_record.clone(),
                waited: wait_for_runtime,
            });
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // Feed at the recorded timing.
    let mut clock = MonotonicClock;
    let start = monotonic_ns();
    let first = recording.records.first().map_or(0, |r| r.now_ns);
    let mut fed = 0;
    for r in &recording.records {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        clock.sleep_until_ns(start + r.now_ns.saturating_sub(first));
        if r.flags & tick_flags::BALL_STATE != 0 {
            let _ = ball.send_copy(r.ball_state);
        }
        if r.flags & tick_flags::LOW_STATE != 0 {
            let _ = low.send_copy(r.low_state);
        }
        if r.flags & tick_flags::OPERATOR != 0 {
            let mut op = OperatorCommand::new(bk_shared::ipc::OperatorAction::None);
            op.action = r.operator_action;
            op.timestamp_ns = monotonic_ns();
            let _ = operator.send_copy(op);
        }
        fed += 1;
        drain(&mut records, &mut commands);
    }
    // Let the runtime answer the last inputs.
    let settle = Instant::now();
    while settle.elapsed() < Duration::from_millis(300) {
        drain(&mut records, &mut commands);
        std::thread::sleep(Duration::from_millis(1));
    }
    records.sort_by_key(|r| r.sequence);
    commands.sort_by_key(|c| c.sequence);
    // Only the consecutive ticks from the runtime's first.
    let n = records
        .iter()
        .enumerate()
        .take_while(|(i, r)| r.sequence == *i as u64 + 1)
        .count();
    records.truncate(n);
    let self_check = replay::replay(&mut check, &records, &commands, 0.0)?;

    let first_low =
        |rs: &[TickRecord]| rs.iter().position(|r| r.flags & tick_flags::LOW_STATE != 0);
    let mut compared = 0;
    let mut identical = 0;
    let mut max_abs_diff = 0.0f32;
    if let (Some(a), Some(b)) = (first_low(&recording.records), first_low(&records)) {
        let (ta, tb) = (recording.records[a].sequence, records[b].sequence);
        let find = |cs: &[JointCommand], seq: u64| {
            cs.binary_search_by_key(&seq, |c| c.sequence)
                .ok()
                .map(|i| cs[i])
        };
        let mut recorded = recording.commands.clone();
        recorded.sort_by_key(|c| c.sequence);
        for k in 0.. {
            let (Some(x), Some(y)) = (find(&recorded, ta + k), find(&commands, tb + k)) else {
                break;
            };
            compared += 1;
            let mut y_aligned = y;
            y_aligned.sequence = x.sequence;
            y_aligned.timestamp_ns = x.timestamp_ns;
            if compare_commands(&x, &y_aligned, 0.0).is_none() {
                identical += 1;
            }
            for (p, q) in [
                (&x.q, &y.q),
                (&x.kp, &y.kp),
                (&x.kd, &y.kd),
                (&x.tau_ff, &y.tau_ff),
            ] {
                for j in 0..p.len() {
                    max_abs_diff = max_abs_diff.max((p[j] - q[j]).abs());
                }
            }
        }
    }
    Ok(HilReport {
        fed,
        runtime_ticks: records.len() as u64,
        self_check,
        compared,
        identical,
        max_abs_diff,
    })
}
