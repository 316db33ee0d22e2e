//! A run recorded through the live loop's outputs replays bit-exactly through
//! the same loop (`replay::replay`), including irregular wake times, an overrun,
//! missing inputs, operator actions and a shutdown; a changed input shows up as a
//! divergence at the tick it first matters.

use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML};
use bk_runtime::clock::Clock;
use bk_runtime::ipc::{Inputs, Outputs};
use bk_runtime::policy::synthetic_policy_bytes;
use bk_runtime::replay::{self, ReplayError};
use bk_runtime::run::{RunLimits, RunReport, run_loop};
use bk_runtime::{Controller, ControllerConfig, FrozenPolicy, TickInputs};
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::ipc::{
    BallState, JointCommand, LowState, OperatorAction, RuntimeMode, RuntimeStatus, TickRecord,
};
use bk_shared::joints::{DEFAULT_POSE, NUM_JOINTS};
use bk_shared::observation::OBS_DIM;
use std::sync::atomic::{AtomicBool, Ordering};

fn policy(seed: u64) -> FrozenPolicy {
    let r: Vec<[f32; NUM_JOINTS]> = vec![DEFAULT_POSE; 400];
    let bytes = synthetic_policy_bytes(
        &[OBS_DIM, 64, 32, ACTION_DIM],
        ActionOrigin::ReferencePose,
        Some((50.0, &r[..])),
        seed,
        0.05,
    )
    .unwrap();
    FrozenPolicy::from_bytes(&bytes).unwrap()
}

fn config() -> ControllerConfig {
    let mut cfg = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").unwrap();
    cfg.control.soft_start_s = 0.1;
    // torque mode: every command depends on the measured state of its tick
    cfg.control.mode = bk_firmware_config::ControlMode::Torque;
    ControllerConfig::from_deployment(&cfg)
}

/// Wakes a little late by a varying amount; tick 300's work runs 12 ms (an overrun).
struct JitterClock {
    t: u64,
    reads: u64,
}
impl Clock for JitterClock {
    fn now_ns(&mut self) -> u64 {
        self.reads += 1;
        if !self.reads.is_multiple_of(2) {
            // the end of a tick's work (and the start)
            self.t += if self.reads == 601 {
                12_000_000
            } else {
                40_000 + (self.reads * 7919) % 90_000
            };
        }
        self.t
    }
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        self.t = self.t.max(deadline_ns) + (deadline_ns * 31) % 250_000;
    }
}

/// A swaying robot with gaps in both streams, a start, and later an e-stop.
struct Scripted(u64);
impl Inputs for Scripted {
    fn poll(&mut self, now_ns: u64) -> TickInputs {
        self.0 += 1;
        let k = self.0;
        let mut low = LowState::new();
        low.sequence = k;
        low.timestamp_ns = now_ns;
        low.joint_pos = DEFAULT_POSE;
        for (i, q) in low.joint_pos.iter_mut().enumerate() {
            *q += 0.02 * ((k as f32) * 0.05 + i as f32).sin();
        }
        let ball = BallState {
            valid: 1,
            sequence: k,
            position: [0.3, -0.1 + 0.0001 * k as f32, -0.6],
            ..BallState::new()
        };
        TickInputs {
            now_ns,
            low_state: (!k.is_multiple_of(17)).then_some(low),
            ball_state: k.is_multiple_of(4).then_some(ball),
            operator: match k {
                150 => Some(OperatorAction::Start),
                700 => Some(OperatorAction::Stop),
                _ => None,
            },
            many_sources: 0,
        }
    }
}

/// What a recorder would keep.
#[derive(Default)]
struct Recording {
    records: Vec<TickRecord>,
    commands: Vec<JointCommand>,
    modes: Vec<u32>,
}
impl Outputs for Recording {
    fn publish(&mut self, record: &TickRecord, command: &JointCommand, status: &RuntimeStatus) {
        self.records.push(*record);
        self.commands.push(*command);
        self.modes.push(status.mode);
    }
}

fn record_run(stop_at: Option<u64>) -> Recording {
    let mut controller = Controller::new(config(), policy(5));
    let mut rec = Recording::default();
    let stop = AtomicBool::new(false);
    struct StopAt<'a>(Scripted, &'a AtomicBool, Option<u64>);
    impl Inputs for StopAt<'_> {
        fn poll(&mut self, now_ns: u64) -> TickInputs {
            if self.2 == Some(self.0.0 + 1) {
                self.1.store(true, Ordering::Relaxed);
            }
            self.0.poll(now_ns)
        }
    }
    let mut inputs = StopAt(Scripted(0), &stop, stop_at);
    run_loop(
        &mut controller,
        &mut JitterClock {
            t: 1_000_000_000,
            reads: 0,
        },
        &mut inputs,
        &mut rec,
        &stop,
        RunLimits {
            max_ticks: Some(900),
            shutdown_ticks: 60,
        },
        &mut RunReport::new(),
    );
    rec
}

#[test]
fn a_recorded_run_replays_bit_exactly() {
    let rec = record_run(None);
    assert_eq!(rec.records.len(), 900);
    // the run went through its modes, so the replay covers them
    for m in [
        RuntimeMode::SoftStart,
        RuntimeMode::Running,
        RuntimeMode::Damping,
    ] {
        assert!(rec.modes.contains(&(m as u32)), "{m:?} never reached");
    }
    let mut fresh = Controller::new(config(), policy(5));
    let r = replay::replay(&mut fresh, &rec.records, &rec.commands, 0.0).unwrap();
    assert_eq!((r.ticks, r.compared, r.matched), (900, 900, 900));
    assert!(r.is_exact(), "{r:?}");
    assert_eq!(r.max_abs_diff, 0.0);
}

#[test]
fn a_shutdown_replays_at_the_same_tick() {
    let rec = record_run(Some(400));
    // shutdown: ticks 400 to 460 (the stop tick, then 60 more)
    assert_eq!(rec.records.len(), 460);
    assert_eq!(rec.modes[399], RuntimeMode::Damping as u32);
    assert_ne!(rec.modes[398], RuntimeMode::Damping as u32);
    let mut fresh = Controller::new(config(), policy(5));
    let r = replay::replay(&mut fresh, &rec.records, &rec.commands, 0.0).unwrap();
    assert!(r.is_exact(), "{r:?}");
    assert_eq!(r.matched, 460);
}

#[test]
fn a_changed_input_diverges_where_it_first_matters() {
    let rec = record_run(None);
    let mut records = rec.records.clone();
    // a different knee angle at tick 500, while the policy runs
    records[499].low_state.joint_pos[3] += 1e-3;
    let mut fresh = Controller::new(config(), policy(5));
    let r = replay::replay(&mut fresh, &records, &rec.commands, 0.0).unwrap();
    let d = r.first_divergence.expect("diverges");
    assert_eq!(d.tick, 500, "{d}");
    assert!(r.matched >= 499 && r.matched < 900);
    // a changed work time changes the schedule (and the overrun bookkeeping)
    let mut records = rec.records.clone();
    records[300].prev_work_ns = 40_000;
    let mut fresh = Controller::new(config(), policy(5));
    let r = replay::replay(&mut fresh, &records, &rec.commands, 0.0).unwrap();
    assert!(!r.is_exact());
    assert_eq!(r.schedule_divergence.map(|s| s.0), Some(301), "{r:?}");
}

#[test]
fn the_wrong_policy_or_a_partial_recording_is_refused() {
    let rec = record_run(None);
    let mut other = Controller::new(config(), policy(6));
    let e = replay::replay(&mut other, &rec.records, &rec.commands, 0.0).unwrap_err();
    assert!(matches!(e, ReplayError::PolicyMismatch { .. }), "{e}");
    let mut fresh = Controller::new(config(), policy(5));
    let e = replay::replay(&mut fresh, &rec.records[10..], &rec.commands, 0.0).unwrap_err();
    assert_eq!(e, ReplayError::LateStart { first: 11 });
    let mut gappy = rec.records.clone();
    gappy.remove(33);
    let e = replay::replay(&mut fresh, &gappy, &rec.commands, 0.0).unwrap_err();
    assert_eq!(e, ReplayError::Gap { missing: 34 });
}
