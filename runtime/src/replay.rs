//! Replay: a recorded run drives the *same* [`run_loop`](crate::run::run_loop)
//! as live operation, through a [`ReplayClock`] and [`ReplayInputs`] behind the
//! same [`Clock`] and [`Inputs`] traits, and a [`CommandCheck`] behind
//! [`Outputs`] compares every command with the recorded one.
//!
//! What makes it exact: every tick the live loop publishes a [`TickRecord`] —
//! its deadline, wake time, the inputs it received, the previous tick's work time
//! and whether shutdown had begun ([`record_of`](crate::tick_record::record_of)). Those are all the loop's inputs,
//! so the controller, given the same configuration and policy, computes the same
//! bytes ([`crate::tick_record`]).

use crate::clock::Clock;
use crate::controller::{Controller, TickInputs};
use crate::ipc::{Inputs, Outputs};
use crate::run::{RunLimits, RunReport, run_loop};
use crate::tick_record::inputs_of;
use bk_shared::ipc::{JointCommand, RuntimeStatus, TickRecord, tick_flags};
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a sequence of records cannot be replayed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReplayError {
    /// No tick records at all.
    #[error(
        "the recording holds no tick records (was the runtime's tick_record service recorded?)"
    )]
    Empty,
    /// The recording starts after the runtime's first tick.
    #[error(
        "the tick records start at tick {first}: a replay needs every tick from the runtime's first (tick 1); start the recorder before the runtime"
    )]
    LateStart {
        /// First tick recorded.
        first: u64,
    },
    /// A tick is missing.
    #[error("tick {missing} is missing from the tick records (the recorder fell behind)")]
    Gap {
        /// The first tick not recorded.
        missing: u64,
    },
    /// The policy is not the one recorded.
    #[error(
        "the recording was made with policy checksum {recorded:#010x}, the given policy has {given:#010x}"
    )]
    PolicyMismatch {
        /// Checksum in the records.
        recorded: u32,
        /// Checksum of the policy given.
        given: u32,
    },
}

/// Checks that `records` are the consecutive ticks 1, 2, … of one run made with
/// the policy whose checksum is `policy_crc`.
pub fn check_records(records: &[TickRecord], policy_crc: u32) -> Result<(), ReplayError> {
    let first = records.first().ok_or(ReplayError::Empty)?;
    if first.sequence != 1 {
        return Err(ReplayError::LateStart {
            first: first.sequence,
        });
    }
    for (i, r) in records.iter().enumerate() {
        if r.sequence != i as u64 + 1 {
            return Err(ReplayError::Gap {
                missing: i as u64 + 1,
            });
        }
        if r.policy_crc != policy_crc {
            return Err(ReplayError::PolicyMismatch {
                recorded: r.policy_crc,
                given: policy_crc,
            });
        }
    }
    Ok(())
}

/// The recorded time: the start, each tick's wake time, and each tick's end
/// (its wake time plus the work time the next record reports).
pub struct ReplayClock<'a> {
    records: &'a [TickRecord],
    period_ns: u64,
    started: bool,
    tick: usize,
    woke: bool,
    /// The first tick whose deadline differs from the recorded one (tick, recorded, replayed).
    pub schedule_divergence: Option<(u64, u64, u64)>,
}

impl<'a> ReplayClock<'a> {
    /// A clock over checked records ([`check_records`]) of a loop with `period_ns`.
    pub fn new(records: &'a [TickRecord], period_ns: u64) -> ReplayClock<'a> {
        ReplayClock {
            records,
            period_ns,
            started: false,
            tick: 0,
            woke: false,
            schedule_divergence: None,
        }
    }
}

impl Clock for ReplayClock<'_> {
    fn now_ns(&mut self) -> u64 {
        if !self.started {
            // The loop's first deadline is one period after the start.
            self.started = true;
            return self.records.first().map_or(0, |r| r.deadline_ns) - self.period_ns;
        }
        let Some(r) = self.records.get(self.tick) else {
            return self.records.last().map_or(0, |r| r.now_ns);
        };
        if !self.woke {
            self.woke = true;
            r.now_ns
        } else {
            // The end of this tick's work: the next record says how long it took.
            let work = self
                .records
                .get(self.tick + 1)
                .map_or(0, |n| n.prev_work_ns);
            self.tick += 1;
            self.woke = false;
            r.now_ns + work
        }
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        if let Some(r) = self.records.get(self.tick)
            && r.deadline_ns != deadline_ns
            && self.schedule_divergence.is_none()
        {
            self.schedule_divergence = Some((r.sequence, r.deadline_ns, deadline_ns));
        }
    }
}

/// The recorded inputs, one record per tick; raises `stop` where the live run
/// had begun its shutdown.
pub struct ReplayInputs<'a> {
    records: &'a [TickRecord],
    next: usize,
    stop: &'a AtomicBool,
}

impl<'a> ReplayInputs<'a> {
    /// Inputs over checked records; `stop` is the flag passed to the loop.
    pub fn new(records: &'a [TickRecord], stop: &'a AtomicBool) -> ReplayInputs<'a> {
        ReplayInputs {
            records,
            next: 0,
            stop,
        }
    }
}

impl Inputs for ReplayInputs<'_> {
    fn poll(&mut self, now_ns: u64) -> TickInputs {
        let Some(r) = self.records.get(self.next) else {
            return TickInputs {
                now_ns,
                ..TickInputs::default()
            };
        };
        self.next += 1;
        if r.flags & tick_flags::STOPPING != 0 {
            self.stop.store(true, Ordering::Relaxed);
        }
        inputs_of(r)
    }
}

/// The first difference between a replayed and a recorded command.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Tick (command sequence number).
    pub tick: u64,
    /// Field name (`mode`, `timestamp_ns`, `q`, `dq`, `kp`, `kd`, `tau_ff`).
    pub field: &'static str,
    /// Joint, for the per-joint fields.
    pub joint: Option<usize>,
    /// Recorded value.
    pub recorded: f64,
    /// Replayed value.
    pub replayed: f64,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.joint {
            Some(j) => write!(
                f,
                "tick {}: {}[{}] ({}) recorded {:e}, replayed {:e} (diff {:e})",
                self.tick,
                self.field,
                j,
                JOINTS[j].name,
                self.recorded,
                self.replayed,
                self.replayed - self.recorded
            ),
            None => write!(
                f,
                "tick {}: {} recorded {}, replayed {}",
                self.tick, self.field, self.recorded, self.replayed
            ),
        }
    }
}

/// Compares two commands field by field: bit-exact when `tolerance` is 0,
/// otherwise floats within `tolerance` (the integer fields always exactly).
pub fn compare_commands(
    recorded: &JointCommand,
    replayed: &JointCommand,
    tolerance: f32,
) -> Option<Divergence> {
    let d = |field, joint, a: f64, b: f64| Divergence {
        tick: recorded.sequence,
        field,
        joint,
        recorded: a,
        replayed: b,
    };
    if recorded.mode != replayed.mode {
        return Some(d("mode", None, recorded.mode as f64, replayed.mode as f64));
    }
    if recorded.timestamp_ns != replayed.timestamp_ns {
        return Some(d(
            "timestamp_ns",
            None,
            recorded.timestamp_ns as f64,
            replayed.timestamp_ns as f64,
        ));
    }
    let fields: [(&'static str, &[f32; NUM_JOINTS], &[f32; NUM_JOINTS]); 5] = [
        ("q", &recorded.q, &replayed.q),
        ("dq", &recorded.dq, &replayed.dq),
        ("kp", &recorded.kp, &replayed.kp),
        ("kd", &recorded.kd, &replayed.kd),
        ("tau_ff", &recorded.tau_ff, &replayed.tau_ff),
    ];
    for (name, a, b) in fields {
        for j in 0..NUM_JOINTS {
            let same = if tolerance == 0.0 {
                a[j].to_bits() == b[j].to_bits()
            } else {
                (a[j] - b[j]).abs() <= tolerance || a[j].to_bits() == b[j].to_bits()
            };
            if !same {
                return Some(d(name, Some(j), a[j] as f64, b[j] as f64));
            }
        }
    }
    None
}

/// Compares each replayed command with the recorded one of the same tick.
pub struct CommandCheck<'a> {
    recorded: &'a [JointCommand],
    tolerance: f32,
    /// Ticks replayed.
    pub ticks: u64,
    /// Ticks with a recorded command to compare with.
    pub compared: u64,
    /// Ticks whose command matched.
    pub matched: u64,
    /// The first divergence.
    pub first_divergence: Option<Divergence>,
    /// The largest absolute float difference seen over all compared ticks.
    pub max_abs_diff: f32,
}

impl<'a> CommandCheck<'a> {
    /// A check against `recorded`, sorted by sequence number.
    pub fn new(recorded: &'a [JointCommand], tolerance: f32) -> CommandCheck<'a> {
        CommandCheck {
            recorded,
            tolerance,
            ticks: 0,
            compared: 0,
            matched: 0,
            first_divergence: None,
            max_abs_diff: 0.0,
        }
    }
}

impl Outputs for CommandCheck<'_> {
    fn publish(&mut self, _record: &TickRecord, command: &JointCommand, _status: &RuntimeStatus) {
        self.ticks += 1;
        let Ok(i) = self
            .recorded
            .binary_search_by_key(&command.sequence, |c| c.sequence)
        else {
            return;
        };
        let rec = &self.recorded[i];
        self.compared += 1;
        for (a, b) in [
            (&rec.q, &command.q),
            (&rec.dq, &command.dq),
            (&rec.kp, &command.kp),
            (&rec.kd, &command.kd),
            (&rec.tau_ff, &command.tau_ff),
        ] {
            for j in 0..NUM_JOINTS {
                let diff = (a[j] - b[j]).abs();
                if diff > self.max_abs_diff {
                    self.max_abs_diff = diff;
                }
            }
        }
        match compare_commands(rec, command, self.tolerance) {
            None => self.matched += 1,
            Some(d) => {
                if self.first_divergence.is_none() {
                    self.first_divergence = Some(d);
                }
            }
        }
    }
}

/// The outcome of a replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Ticks replayed (= records).
    pub ticks: u64,
    /// Ticks with a recorded command.
    pub compared: u64,
    /// Ticks whose command matched.
    pub matched: u64,
    /// The first command that differs.
    pub first_divergence: Option<Divergence>,
    /// The first tick whose deadline differs (tick, recorded, replayed).
    pub schedule_divergence: Option<(u64, u64, u64)>,
    /// The largest absolute float difference over all compared commands.
    pub max_abs_diff: f32,
}

impl ReplayReport {
    /// Every compared command matched and the schedule agreed.
    pub fn is_exact(&self) -> bool {
        self.first_divergence.is_none() && self.schedule_divergence.is_none()
    }
}

/// Replays `records` (ticks 1, 2, … of one run) through [`run_loop`] on a fresh
/// `controller` made from the recorded run's configuration and policy, and
/// compares every command with `commands` (any order; ticks without one are
/// replayed but not compared).
///
/// [`run_loop`]: crate::run::run_loop
pub fn replay(
    controller: &mut Controller,
    records: &[TickRecord],
    commands: &[JointCommand],
    tolerance: f32,
) -> Result<ReplayReport, ReplayError> {
    check_records(records, controller.policy_checksum())?;
    let mut sorted = commands.to_vec();
    sorted.sort_by_key(|c| c.sequence);
    let stop = AtomicBool::new(false);
    let mut clock = ReplayClock::new(records, controller.config().tick_period_ns);
    let mut inputs = ReplayInputs::new(records, &stop);
    let mut check = CommandCheck::new(&sorted, tolerance);
    let mut report = RunReport::new();
    run_loop(
        controller,
        &mut clock,
        &mut inputs,
        &mut check,
        &stop,
        RunLimits {
            max_ticks: Some(records.len() as u64),
            shutdown_ticks: u32::MAX,
        },
        &mut report,
    );
    Ok(ReplayReport {
        ticks: check.ticks,
        compared: check.compared,
        matched: check.matched,
        first_divergence: check.first_divergence,
        schedule_divergence: clock.schedule_divergence,
        max_abs_diff: check.max_abs_diff,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tick_record::record_of;
    use bk_shared::ipc::{BallState, LowState, OperatorAction};

    fn inputs(k: u64) -> TickInputs {
        let mut low = LowState::new();
        low.sequence = k;
        low.joint_pos[3] = k as f32 * 0.01;
        let mut ball = BallState::new();
        ball.valid = 1;
        ball.position = [0.3, -0.1, -0.6];
        TickInputs {
            now_ns: 5_000_000 * k + 17,
            low_state: Some(low),
            ball_state: k.is_multiple_of(2).then_some(ball),
            operator: (k == 3).then_some(OperatorAction::Start),
            many_sources: if k == 5 {
                tick_flags::MANY_BALL_STATE_SOURCES
            } else {
                0
            },
        }
    }

    #[test]
    fn record_and_inputs_are_inverse() {
        for k in 0..6 {
            let i = inputs(k);
            let r = record_of(k, 5_000_000 * k, &i, 40_000, k == 5, 0xabcd);
            assert_eq!(inputs_of(&r), i);
            assert_eq!(r.flags & tick_flags::STOPPING != 0, k == 5);
            assert_eq!(r.flags & tick_flags::OPERATOR != 0, k == 3);
        }
    }

    #[test]
    fn records_must_start_at_one_without_gaps_and_match_the_policy() {
        let rec = |k| record_of(k, 0, &inputs(k), 0, false, 7);
        assert_eq!(check_records(&[], 7), Err(ReplayError::Empty));
        assert_eq!(
            check_records(&[rec(2), rec(3)], 7),
            Err(ReplayError::LateStart { first: 2 })
        );
        assert_eq!(
            check_records(&[rec(1), rec(2), rec(4)], 7),
            Err(ReplayError::Gap { missing: 3 })
        );
        assert_eq!(
            check_records(&[rec(1), rec(2)], 8),
            Err(ReplayError::PolicyMismatch {
                recorded: 7,
                given: 8
            })
        );
        assert_eq!(check_records(&[rec(1), rec(2)], 7), Ok(()));
    }

    #[test]
    fn clock_replays_start_wake_and_work_times() {
        let mut a = record_of(1, 1_005_000, &inputs(1), 0, false, 0);
        a.now_ns = 1_005_100;
        let mut b = record_of(2, 1_010_000, &inputs(2), 30_000, false, 0);
        b.now_ns = 1_010_200;
        let records = [a, b];
        let mut c = ReplayClock::new(&records, 5_000);
        assert_eq!(c.now_ns(), 1_000_000);
        c.sleep_until_ns(1_005_000);
        assert_eq!(c.now_ns(), 1_005_100);
        assert_eq!(c.now_ns(), 1_035_100); // + the work the next record reports
        c.sleep_until_ns(1_010_001);
        assert_eq!(c.schedule_divergence, Some((2, 1_010_000, 1_010_001)));
        assert_eq!(c.now_ns(), 1_010_200);
        assert_eq!(c.now_ns(), 1_010_200); // last tick: no work known
    }

    #[test]
    fn compare_finds_the_first_differing_field() {
        let mut a = JointCommand::new();
        a.sequence = 9;
        let mut b = a;
        assert_eq!(compare_commands(&a, &b, 0.0), None);
        b.tau_ff[4] = f32::from_bits(a.tau_ff[4].to_bits() + 1);
        let d = compare_commands(&a, &b, 0.0).unwrap();
        assert_eq!((d.tick, d.field, d.joint), (9, "tau_ff", Some(4)));
        assert!(
            d.to_string().contains("tau_ff[4] (left_ankle_pitch_joint)"),
            "{d}"
        );
        assert_eq!(compare_commands(&a, &b, 1e-6), None);
        b.mode = 3;
        assert_eq!(compare_commands(&a, &b, 1e-6).unwrap().field, "mode");
        // NaN with the same bits is the same command
        a.q[0] = f32::NAN;
        let mut c = a;
        c.q[0] = f32::NAN;
        assert_eq!(compare_commands(&a, &c, 0.0), None);
    }
}
