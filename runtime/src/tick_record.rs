//! The record of one control tick, as the live loop publishes it and as a
//! replay reads it back: everything the tick read ([`record_of`]) and the tick
//! inputs a record holds ([`inputs_of`]), one the inverse of the other.

use crate::controller::TickInputs;
use bk_shared::ipc::{OperatorAction, TickRecord, tick_flags};

/// The record of one tick, as the live loop publishes it.
pub fn record_of(
    tick: u64,
    deadline_ns: u64,
    inputs: &TickInputs,
    prev_work_ns: u64,
    stopping: bool,
    policy_crc: u32,
) -> TickRecord {
    let mut r = TickRecord::new();
    r.sequence = tick;
    r.deadline_ns = deadline_ns;
    r.now_ns = inputs.now_ns;
    r.prev_work_ns = prev_work_ns;
    r.policy_crc = policy_crc;
    if let Some(s) = inputs.low_state {
        r.flags |= tick_flags::LOW_STATE;
        r.low_state = s;
    }
    if let Some(b) = inputs.ball_state {
        r.flags |= tick_flags::BALL_STATE;
        r.ball_state = b;
    }
    if let Some(a) = inputs.operator {
        r.flags |= tick_flags::OPERATOR;
        r.operator_action = a as u32;
    }
    if stopping {
        r.flags |= tick_flags::STOPPING;
    }
    r.flags |= inputs.many_sources & tick_flags::MANY_SOURCES;
    r
}

/// The tick inputs a record holds (the inverse of [`record_of`]).
pub fn inputs_of(r: &TickRecord) -> TickInputs {
    TickInputs {
        now_ns: r.now_ns,
        low_state: (r.flags & tick_flags::LOW_STATE != 0).then_some(r.low_state),
        ball_state: (r.flags & tick_flags::BALL_STATE != 0).then_some(r.ball_state),
        operator: (r.flags & tick_flags::OPERATOR != 0)
            .then(|| OperatorAction::from_code(r.operator_action))
            .flatten(),
        many_sources: r.flags & tick_flags::MANY_SOURCES,
    }
}
