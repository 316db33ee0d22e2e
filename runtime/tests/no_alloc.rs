//! No allocation in the control tick, proven with `assert_no_alloc`'s allocator
//! (it aborts the process on any allocation inside `assert_no_alloc`).
//!
//! - the policy evaluation;
//! - 100,000 controller ticks through the same loop the binary runs, with an
//!   in-memory clock and I/O;
//! - 100,000 ticks of the live path: the poll of the receiver thread, which
//!   `receive`s low and ball state from iceoryx2, the tick, and the push to
//!   the publisher thread (whose `send_copy` allocations happen on that
//!   thread, outside the checked one), with the low-state driver replaced by
//!   a new process's twice mid-run: iceoryx2's `receive` allocates when the
//!   set of publishers changes (connection set-up), on the receiver thread.

use assert_no_alloc::{AllocDisabler, assert_no_alloc};
use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML, ServiceNames};
use bk_runtime::clock::Clock;
use bk_runtime::ipc::{Inputs, LiveInputs, Outputs, create_node, publisher, spawn_publisher};
use bk_runtime::policy::synthetic_policy_bytes;
use bk_runtime::run::{RunLimits, RunReport, run_loop};
use bk_runtime::{Controller, ControllerConfig, FrozenPolicy, TickInputs};
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::ipc::{BallState, JointCommand, LowState, RuntimeMode, RuntimeStatus, TickRecord};
use bk_shared::joints::{DEFAULT_POSE, NUM_JOINTS};
use bk_shared::observation::OBS_DIM;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

#[global_allocator]
static ALLOC: AllocDisabler = AllocDisabler;

const WIDTHS: [usize; 5] = [OBS_DIM, 512, 256, 128, ACTION_DIM];

fn policy(frames: usize) -> FrozenPolicy {
    let r: Vec<[f32; NUM_JOINTS]> = vec![DEFAULT_POSE; frames];
    let bytes = synthetic_policy_bytes(
        &WIDTHS,
        ActionOrigin::ReferencePose,
        Some((50.0, &r[..])),
        3,
        0.02,
    )
    .unwrap();
    FrozenPolicy::from_bytes(&bytes).unwrap()
}

fn controller_config() -> ControllerConfig {
    let mut cfg = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").unwrap();
    cfg.control.soft_start_s = 0.05;
    ControllerConfig::from_deployment(&cfg)
}

#[test]
fn act_does_not_allocate() {
    let mut p = policy(10);
    let mut obs = [0.1f32; OBS_DIM];
    let mut action = [0.0f32; ACTION_DIM];
    let mut checksum = 0.0f32;
    assert_no_alloc(|| {
        for k in 0..200 {
            obs[k % OBS_DIM] = (k as f32) * 0.01;
            p.act(&obs, &mut action);
            checksum += action[k % ACTION_DIM];
        }
    });
    assert!(checksum.is_finite());
    assert!(action.iter().any(|a| *a != 0.0));
}

/// A clock that never sleeps: each reading advances by a fixed step.
struct FakeClock(u64);
impl Clock for FakeClock {
    fn now_ns(&mut self) -> u64 {
        self.0 += 100_000;
        self.0
    }
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        self.0 = self.0.max(deadline_ns);
    }
}

/// A standing robot and a ball, every tick; a long reference so the policy runs throughout.
struct FakeInputs(u64);
impl Inputs for FakeInputs {
    fn poll(&mut self, now_ns: u64) -> TickInputs {
        self.0 += 1;
        let mut low = LowState::new();
        low.sequence = self.0;
        low.joint_pos = DEFAULT_POSE;
        low.joint_vel[(self.0 % 23) as usize] = 0.01 * (self.0 % 7) as f32;
        let ball = BallState {
            valid: 1,
            sequence: self.0,
            position: [0.3, -0.1, -0.6],
            ..BallState::new()
        };
        TickInputs {
            now_ns,
            low_state: Some(low),
            ball_state: Some(ball),
            operator: None,
            many_sources: 0,
        }
    }
}

struct CountingOutputs {
    n: u64,
    running: u64,
}
impl Outputs for CountingOutputs {
    fn publish(&mut self, _record: &TickRecord, _command: &JointCommand, status: &RuntimeStatus) {
        self.n += 1;
        self.running += (status.mode == RuntimeMode::Running as u32) as u64;
    }
}

#[test]
fn one_hundred_thousand_loop_ticks_without_allocation() {
    let mut controller = Controller::new(controller_config(), policy(30_000));
    let mut report = RunReport::new();
    let mut outputs = CountingOutputs { n: 0, running: 0 };
    let stop = AtomicBool::new(false);
    assert_no_alloc(|| {
        run_loop(
            &mut controller,
            &mut FakeClock(0),
            &mut FakeInputs(0),
            &mut outputs,
            &stop,
            RunLimits {
                max_ticks: Some(100_000),
                shutdown_ticks: 0,
            },
            &mut report,
        );
    });
    assert_eq!(report.ticks, 100_000);
    assert_eq!(outputs.n, 100_000);
    // Soft start is 10 ticks; the policy ran for all the rest.
    assert!(outputs.running > 99_000, "{}", outputs.running);
    assert_eq!(report.final_mode, RuntimeMode::Running);
}

#[test]
fn one_hundred_thousand_live_ticks_over_iceoryx2_without_allocation() {
    let tag = format!("bk_test_noalloc_{}", std::process::id());
    let services = ServiceNames::under(&tag);
    let stop = Arc::new(AtomicBool::new(false));
    let (mut outbox, handle, stats) =
        spawn_publisher(&services, &format!("{tag}_pub"), stop.clone()).unwrap();
    let mut inputs = LiveInputs::open(&services, &format!("{tag}_rt")).unwrap();
    // Every poll waits for the receiver's answer here, so that no sample is
    // late however loaded the machine (the runtime waits 1 ms).
    inputs.wait = std::time::Duration::from_secs(5);
    let mut feeder_node = create_node(&format!("{tag}_feed")).unwrap();
    let mut low_pub = publisher::<LowState>(&feeder_node, &services.low_state).unwrap();
    let ball_node = create_node(&format!("{tag}_ball")).unwrap();
    let ball_pub = publisher::<BallState>(&ball_node, &services.ball_state).unwrap();
    let mut controller = Controller::new(controller_config(), policy(30_000));
    let mut received = 0u64;
    for k in 1..=100_000u64 {
        // The low-state driver goes away and a new one (a new process's node
        // and publisher) comes, twice: the connection set-up that brings
        // happens on the receiver thread, never in the tick.
        if k == 30_000 || k == 60_000 {
            drop(low_pub);
            drop(feeder_node);
            feeder_node = create_node(&format!("{tag}_feed{k}")).unwrap();
            low_pub = publisher::<LowState>(&feeder_node, &services.low_state).unwrap();
        }
        // Feeding allocates (iceoryx2's send_copy); it happens outside the check.
        let mut low = LowState::new();
        low.sequence = k;
        low.joint_pos = DEFAULT_POSE;
        low_pub.send_copy(low).unwrap();
        if k % 2 == 0 {
            ball_pub
                .send_copy(BallState {
                    valid: 1,
                    sequence: k,
                    ..BallState::new()
                })
                .unwrap();
        }
        if k == 1 {
            // As the runtime does before its loop (not needed: the first
            // poll's drain would connect too).
            inputs.connect();
        }
        assert_no_alloc(|| {
            let polled = inputs.poll(k * 5_000_000);
            received += polled.low_state.is_some() as u64;
            let (command, status) = controller.tick(&polled);
            let record = bk_runtime::tick_record::record_of(k, k * 5_000_000, &polled, 0, false, 0);
            outbox.publish(&record, command, status);
        });
    }
    stop.store(true, std::sync::atomic::Ordering::Release);
    handle.thread().unpark();
    handle.join().unwrap();
    assert_eq!(received, 100_000, "every low state arrived");
    assert_eq!(
        controller.mode(),
        RuntimeMode::Running,
        "faults {:#x}",
        controller.faults()
    );
    let published = stats.published.load(std::sync::atomic::Ordering::Relaxed);
    let dropped = stats.dropped.load(std::sync::atomic::Ordering::Relaxed);
    assert_eq!(published + dropped, 100_000);
    assert!(published > 0);
}
