//! The controller's mode machine and safety layer, each a tested transition.
#![allow(clippy::needless_range_loop, clippy::type_complexity)] // index-parallel joint arrays read best with indices

use bk_firmware_config::{ControlMode, DeploymentConfig, G1_SIM_TOML};
use bk_runtime::policy::synthetic_policy_bytes;
use bk_runtime::{Controller, ControllerConfig, FrozenPolicy, TickInputs};
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::ipc::{
    BallState, CommandMode, JointCommand, LowState, OperatorAction, RuntimeMode, fault, fault::Trip,
};
use bk_shared::joints::{DEFAULT_POSE, JOINTS, NUM_JOINTS};
use bk_shared::observation::{OBS_DIM, ObservationInput, REF_JOINT_POS, REF_PHASE, assemble};
use bk_shared::rotation::Quat;

const WIDTHS: [usize; 4] = [OBS_DIM, 32, 32, ACTION_DIM];

fn reference(frames: usize) -> Vec<[f32; NUM_JOINTS]> {
    (0..frames)
        .map(|f| {
            let mut q = DEFAULT_POSE;
            q[9] += 0.005 * f as f32; // right knee bends along the motion
            q
        })
        .collect()
}

fn config(auto_start: bool) -> ControllerConfig {
    let mut cfg = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").unwrap();
    cfg.control.auto_start = auto_start;
    cfg.control.soft_start_s = 0.1; // 20 ticks
    ControllerConfig::from_deployment(&cfg)
}

fn controller(auto_start: bool, frames: usize) -> Controller {
    let r = reference(frames);
    let bytes = synthetic_policy_bytes(
        &WIDTHS,
        ActionOrigin::ReferencePose,
        (frames > 0).then_some((50.0, &r[..])),
        1,
        0.05,
    )
    .unwrap();
    Controller::new(
        config(auto_start),
        FrozenPolicy::from_bytes(&bytes).unwrap(),
    )
}

fn standing(seq: u64) -> LowState {
    let mut s = LowState::new();
    s.sequence = seq;
    s.joint_pos = DEFAULT_POSE;
    s
}

fn ball(seq: u64) -> BallState {
    BallState {
        valid: 1,
        sequence: seq,
        position: [0.35, -0.1, -0.6],
        ..BallState::new()
    }
}

fn inputs(k: u64) -> TickInputs {
    TickInputs {
        now_ns: k * 5_000_000,
        low_state: Some(standing(k)),
        ball_state: Some(ball(k)),
        operator: None,
        many_sources: 0,
    }
}

fn assert_sane(c: &JointCommand) {
    for i in 0..NUM_JOINTS {
        let j = &JOINTS[i];
        assert!(
            c.q[i].is_finite() && c.q[i] >= j.lower && c.q[i] <= j.upper,
            "q[{i}] = {}",
            c.q[i]
        );
        assert!(
            c.tau_ff[i].is_finite() && c.tau_ff[i].abs() <= j.effort_limit,
            "tau[{i}] = {}",
            c.tau_ff[i]
        );
        assert!(c.kp[i].is_finite() && c.kd[i].is_finite() && c.dq[i].is_finite());
    }
}

#[test]
fn waits_then_soft_starts_from_the_measured_pose_then_holds() {
    let mut c = controller(false, 40);
    // No state yet: waiting, damping command.
    let (cmd, st) = c.tick(&TickInputs::default());
    assert_eq!(st.mode, RuntimeMode::WaitingForState as u32);
    assert_eq!(cmd.mode, CommandMode::Damping as u32);
    assert!(cmd.kp.iter().all(|k| *k == 0.0) && cmd.kd.iter().all(|k| *k == 8.0));
    // First state, measured with the left knee at 0.8 rad: the ramp starts there.
    let mut s = standing(1);
    s.joint_pos[3] = 0.8;
    let mut seen = Vec::new();
    for k in 0..30u64 {
        let mut i = inputs(k + 1);
        let mut st = s;
        st.sequence = k + 1;
        i.low_state = Some(st);
        let (cmd, status) = c.tick(&i);
        assert_sane(cmd);
        seen.push((status.mode, cmd.q[3]));
    }
    assert_eq!(seen[0].0, RuntimeMode::SoftStart as u32);
    // q*_knee goes linearly from 0.8 to the hold pose 0.3 over 20 ticks (the
    // per-tick limit of 0.25 rad does not bind: 0.025 rad per tick).
    assert!((seen[0].1 - 0.8).abs() < 1e-6, "{:?}", seen[0]);
    assert!(
        (seen[10].1 - (0.8 - 0.5 * 10.0 / 20.0)).abs() < 1e-5,
        "{:?}",
        seen[10]
    );
    assert_eq!(seen[25].0, RuntimeMode::Hold as u32, "no auto start: holds");
    assert!((seen[25].1 - 0.3).abs() < 1e-6);
    // A start command runs the policy.
    let mut i = inputs(40);
    i.operator = Some(OperatorAction::Start);
    let (_, st) = c.tick(&i);
    assert_eq!(st.mode, RuntimeMode::Running as u32);
}

#[test]
fn runs_the_policy_every_fourth_tick_then_stands_on_the_last_frame() {
    let mut c = controller(true, 12);
    let mut obs_changes = Vec::new();
    let mut last_obs = *c.observation();
    let mut modes = Vec::new();
    for k in 1..=120u64 {
        let (cmd, st) = c.tick(&inputs(k));
        assert_sane(cmd);
        modes.push(st.mode);
        if *c.observation() != last_obs {
            obs_changes.push(k);
            last_obs = *c.observation();
        }
    }
    let first_run = modes
        .iter()
        .position(|m| *m == RuntimeMode::Running as u32)
        .unwrap() as u64
        + 1;
    // The observation is rebuilt on the first running tick and every 4 ticks after.
    assert_eq!(obs_changes[0], first_run);
    assert!(
        obs_changes.windows(2).all(|w| w[1] - w[0] == 4),
        "{obs_changes:?}"
    );
    // 12 reference frames, then the policy keeps running on the last one
    // (phase 1): the stand after the kick.
    assert!(obs_changes.len() > 12, "{obs_changes:?}");
    assert_eq!(*modes.last().unwrap(), RuntimeMode::Running as u32);
    let o = c.observation();
    assert_eq!(o[REF_PHASE.start], 1.0);
    let last = reference(12)[11];
    for (j, x) in o[REF_JOINT_POS].iter().enumerate() {
        assert!((x - (last[j] - DEFAULT_POSE[j])).abs() < 1e-6);
    }
}

#[test]
fn the_observation_is_the_shared_function_of_the_inputs() {
    let mut c = controller(true, 30);
    let mut k = 0;
    while c.mode() != RuntimeMode::Running {
        k += 1;
        c.tick(&inputs(k));
    }
    // The first policy step: reference frame 1 as the next-step cue, phase 1/29.
    let r = reference(30);
    let s = standing(k);
    let b = ball(k);
    let mut want = [0.0; OBS_DIM];
    assemble(
        &ObservationInput {
            joint_pos: &s.joint_pos,
            joint_vel: &s.joint_vel,
            base_ang_vel: s.imu_ang_vel,
            base_orientation: Quat::from_wxyz(s.imu_quat),
            ref_joint_pos: &r[1],
            ref_phase: 1.0 / 29.0,
            ball_pos: b.position,
            ball_vel: b.velocity,
            prev_action: &[0.0; ACTION_DIM],
        },
        &mut want,
    );
    assert_eq!(c.observation(), &want);
}

fn run_until_running(c: &mut Controller) -> u64 {
    let mut k = 0;
    while c.mode() != RuntimeMode::Running {
        k += 1;
        c.tick(&inputs(k));
        assert!(k < 100);
    }
    k
}

#[test]
fn stale_low_state_faults_into_damping() {
    let mut c = controller(true, 200);
    let k = run_until_running(&mut c);
    let stale = c.config().low_state_stale_ticks; // 50 ms at 200 Hz = 10 ticks
    assert_eq!(stale, 10);
    for j in 1..=stale {
        let i = TickInputs {
            now_ns: (k + j) * 5_000_000,
            low_state: None,
            ball_state: Some(ball(k + j)),
            operator: None,
            many_sources: 0,
        };
        let (_, st) = c.tick(&i);
        assert_eq!(
            st.mode,
            RuntimeMode::Running as u32,
            "tick {j} is still fresh enough"
        );
    }
    let (cmd, st) = c.tick(&TickInputs::default());
    assert_eq!(st.mode, RuntimeMode::Damping as u32);
    assert_ne!(st.fault_flags & fault::STALE_LOW_STATE, 0);
    let (trip, watchdog) = (st.trip(), config(true).low_state_stale_ticks);
    assert_eq!(trip.fault, fault::STALE_LOW_STATE);
    assert!(
        (trip.limit - 5.0 * watchdog as f32).abs() < 1e-3,
        "{trip:?}"
    );
    assert!(trip.value > trip.limit, "{trip:?}");
    assert_eq!(cmd.mode, CommandMode::Damping as u32);
    assert!(cmd.kp.iter().all(|v| *v == 0.0) && cmd.kd.iter().all(|v| *v == 8.0));
    assert_sane(cmd);
    // Fresh data does not leave damping by itself.
    let (_, st) = c.tick(&inputs(k + 100));
    assert_eq!(st.mode, RuntimeMode::Damping as u32);
}

/// Tick `k`'s inputs with a low state of sequence `seq` stamped `ts_ns`.
fn stamped(k: u64, seq: u64, ts_ns: u64) -> TickInputs {
    let mut i = inputs(k);
    let mut s = standing(seq);
    s.timestamp_ns = ts_ns;
    i.low_state = Some(s);
    i
}

#[test]
fn clock_and_sequence_trouble_is_refused_counted_and_never_unsafe() {
    const MS: u64 = 1_000_000;
    let mut c = controller(true, 400);
    let mut k = 0;
    while c.mode() != RuntimeMode::Running {
        k += 1;
        let (cmd, _) = c.tick(&stamped(k, k, k * 5 * MS));
        assert_sane(cmd);
        assert!(k < 100);
    }
    assert_eq!(
        c.rejected_states().total(),
        0,
        "a clean stream refuses nothing"
    );
    // One of each glitch between good states: each refused and counted, and
    // the run goes on (the next good state is taken).
    let mut last = k; // the last sequence number taken
    for n in 0..4u32 {
        k += 1;
        let now = k * 5 * MS;
        let (seq, ts) = match n {
            0 => (last, now),                   // duplicated sequence number
            1 => (last - 3, now),               // reordered (an older one)
            2 => (last + 1, now - 50 * MS),     // newer number, time backwards
            _ => (last + 1, now + 10_000 * MS), // a 10 s leap ahead
        };
        let (cmd, st) = c.tick(&stamped(k, seq, ts));
        assert_sane(cmd);
        assert_eq!(st.rejected_low_states, n + 1);
        assert_eq!(st.mode, RuntimeMode::Running as u32, "glitch {n}");
        k += 1;
        last += 2;
        let (cmd, st) = c.tick(&stamped(k, last, k * 5 * MS));
        assert_sane(cmd);
        assert_eq!(
            (st.fault_flags, st.rejected_low_states),
            (0, n + 1),
            "after glitch {n}"
        );
    }
    let r = c.rejected_states();
    assert_eq!(
        (r.duplicated, r.reordered, r.time_backwards, r.time_leaps),
        (1, 1, 1, 1)
    );
    // A late sample and a prompt one (a timestamp 90 ms ahead of the tick
    // clock's advance) is within the slack.
    k += 1;
    let (_, st) = c.tick(&stamped(k, last + 1, k * 5 * MS + 90 * MS));
    assert_eq!(st.rejected_low_states, 4);
    // A producer restarted behind the runtime's back: its numbers and clock
    // begin again. Every state refused, the watchdog goes stale, damping.
    let restarted = k;
    let mut damped_at = None;
    for j in 1..=20 {
        k += 1;
        let (cmd, st) = c.tick(&stamped(k, j, j * 5 * MS));
        assert_sane(cmd);
        if st.mode == RuntimeMode::Damping as u32 && damped_at.is_none() {
            damped_at = Some(k - restarted);
            assert_ne!(st.fault_flags & fault::STALE_LOW_STATE, 0);
        }
    }
    let ticks = damped_at.expect("damped");
    assert_eq!(
        ticks,
        c.config().low_state_stale_ticks + 1,
        "within the watchdog"
    );
    // An operator reset takes the new producer as the reference: soft start
    // from its state, hold, run again (auto start), without a restart.
    k += 1;
    let mut i = stamped(k, 21, 21 * 5 * MS);
    i.operator = Some(OperatorAction::Reset);
    c.tick(&i);
    let mut seq = 21;
    while c.mode() != RuntimeMode::Running {
        k += 1;
        seq += 1;
        let (cmd, _) = c.tick(&stamped(k, seq, seq * 5 * MS));
        assert_sane(cmd);
        assert!(seq < 200, "{:?}", c.mode());
    }
    assert_eq!(c.faults(), 0);
}

#[test]
fn a_second_source_on_an_input_service_damps() {
    use bk_shared::ipc::tick_flags;
    for bit in [
        tick_flags::MANY_LOW_STATE_SOURCES,
        tick_flags::MANY_BALL_STATE_SOURCES,
        tick_flags::MANY_OPERATOR_SOURCES,
    ] {
        let mut c = controller(true, 200);
        let k = run_until_running(&mut c);
        let mut i = inputs(k + 1);
        i.many_sources = bit;
        let (cmd, st) = c.tick(&i);
        assert_sane(cmd);
        assert_eq!(st.mode, RuntimeMode::Damping as u32);
        assert_eq!(st.fault_flags, fault::SECOND_SOURCE);
        assert_eq!(st.trip(), Trip::of(fault::SECOND_SOURCE, bit, 0.0, 0.0));
        // One source again: still damping until a reset.
        let (_, st) = c.tick(&inputs(k + 2));
        assert_eq!(st.mode, RuntimeMode::Damping as u32);
    }
}

#[test]
fn stale_ball_while_running_faults() {
    let mut c = controller(true, 200);
    let k = run_until_running(&mut c);
    let limit = c.config().ball_state_stale_ticks;
    let mut mode = RuntimeMode::Running;
    for j in 1..=limit + 1 {
        let mut i = inputs(k + j);
        i.ball_state = Some(BallState {
            valid: 0,
            ..ball(k + j)
        }); // ball not seen
        c.tick(&i);
        mode = c.mode();
    }
    assert_eq!(mode, RuntimeMode::Damping);
    assert_ne!(c.faults() & fault::STALE_BALL_STATE, 0);
    // The ball was last seen `limit + 1` ticks of 5 ms ago.
    let t = c.trip();
    assert_eq!(t.fault, fault::STALE_BALL_STATE);
    assert!((t.value - 5.0 * (limit + 1) as f32).abs() < 1e-3, "{t:?}");
    assert!((t.limit - 5.0 * limit as f32).abs() < 1e-3, "{t:?}");
}

#[test]
fn non_finite_and_implausible_sensors_fault_and_say_which_joint_and_limit() {
    let cfg = config(true);
    let (hard_dq, max_w) = (cfg.hard_joint_velocity, cfg.max_base_ang_vel);
    assert_eq!(hard_dq, 45.0, "1.5 x g1-sim.toml's 30 rad/s");
    // left_knee_joint's upper limit plus the plausibility margin.
    let knee_bound = JOINTS[3].upper + bk_runtime::controller::JOINT_RANGE_MARGIN;
    let tol = 2.0 * bk_runtime::controller::QUAT_NORM_TOLERANCE;
    let cases: [(fn(&mut LowState), u32, Trip); 7] = [
        (
            |s| s.joint_vel[4] = f32::NAN,
            fault::NON_FINITE,
            Trip::of(fault::NON_FINITE, 4, f32::NAN, 0.0),
        ),
        (
            |s| s.imu_quat[0] = f32::INFINITY,
            fault::NON_FINITE,
            Trip::of(
                fault::NON_FINITE,
                fault::SUBJECT_IMU_QUAT,
                f32::INFINITY,
                0.0,
            ),
        ),
        (
            |s| s.joint_pos[3] = 4.0,
            fault::OUT_OF_RANGE,
            Trip::of(fault::OUT_OF_RANGE, 3, 4.0, knee_bound),
        ),
        (
            |s| s.imu_quat = [1.5, 0.0, 0.0, 0.0],
            fault::OUT_OF_RANGE,
            Trip::of(fault::OUT_OF_RANGE, fault::SUBJECT_IMU_QUAT, 1.25, tol),
        ),
        (
            // Over the hard limit: at once, within the grace.
            |s| s.joint_vel[0] = 50.0,
            fault::JOINT_VELOCITY,
            Trip::of(fault::JOINT_VELOCITY, 0, 50.0, hard_dq),
        ),
        (
            // The first one checked is the one named; both are flagged.
            |s| {
                s.joint_vel[10] = -50.0;
                s.joint_vel[2] = 51.0;
            },
            fault::JOINT_VELOCITY,
            Trip::of(fault::JOINT_VELOCITY, 2, 51.0, hard_dq),
        ),
        (
            // 3-4-12: |ω| = 13 rad/s.
            |s| s.imu_ang_vel = [3.0, 4.0, 12.0],
            fault::BASE_ANG_VEL,
            Trip::of(fault::BASE_ANG_VEL, fault::SUBJECT_IMU_ANG_VEL, 13.0, max_w),
        ),
    ];
    for (edit, bit, trip) in cases {
        let mut c = controller(true, 200);
        let k = run_until_running(&mut c);
        let mut s = standing(k + 1);
        edit(&mut s);
        let i = TickInputs {
            low_state: Some(s),
            ..inputs(k + 1)
        };
        let (cmd, st) = c.tick(&i);
        assert_eq!(st.mode, RuntimeMode::Damping as u32, "bit {bit:#x}");
        assert_ne!(
            st.fault_flags & bit,
            0,
            "bit {bit:#x}: flags {:#x}",
            st.fault_flags
        );
        let got = st.trip();
        assert_eq!(
            (got.fault, got.subject),
            (trip.fault, trip.subject),
            "{got}"
        );
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || (a - b).abs() < 1e-5;
        assert!(
            same(got.value, trip.value) && same(got.limit, trip.limit),
            "{got:?} vs {trip:?}"
        );
        assert_sane(cmd);
        assert_eq!(got.to_string(), c.trip().to_string());
    }
}

#[test]
fn a_fall_is_detected_from_projected_gravity() {
    let mut c = controller(true, 200);
    let k = run_until_running(&mut c);
    // Tilted 0.9 rad about x: within the 1.0 rad limit.
    let tilt = |a: f32| [(a / 2.0).cos(), (a / 2.0).sin(), 0.0, 0.0];
    let mut s = standing(k + 1);
    s.imu_quat = tilt(0.9);
    c.tick(&TickInputs {
        low_state: Some(s),
        ..inputs(k + 1)
    });
    assert_eq!(c.mode(), RuntimeMode::Running);
    s.imu_quat = tilt(1.1);
    s.sequence += 1;
    c.tick(&TickInputs {
        low_state: Some(s),
        ..inputs(k + 2)
    });
    assert_eq!(c.mode(), RuntimeMode::Damping);
    assert_ne!(c.faults() & fault::BAD_ORIENTATION, 0);
    let t = c.trip();
    assert_eq!(t.fault, fault::BAD_ORIENTATION);
    assert!((t.value - 1.1).abs() < 1e-4, "{t:?}");
    assert!((t.limit - c.config().max_tilt_rad).abs() < 1e-6);
    assert_eq!(
        t.to_string(),
        "BAD_ORIENTATION: base tilted 63.0°, limit 57.3°"
    );
}

#[test]
fn estop_damps_until_an_explicit_reset() {
    let mut c = controller(true, 200);
    let k = run_until_running(&mut c);
    let mut i = inputs(k + 1);
    i.operator = Some(OperatorAction::Stop);
    let (_, st) = c.tick(&i);
    assert_eq!(st.mode, RuntimeMode::Damping as u32);
    assert_ne!(st.fault_flags & fault::ESTOP, 0);
    assert_eq!(st.trip(), Trip::bare(fault::ESTOP));
    // A later fault does not replace what damped.
    let mut fast = standing(k + 2);
    fast.joint_vel[5] = 99.0;
    c.tick(&TickInputs {
        low_state: Some(fast),
        ..inputs(k + 2)
    });
    assert_eq!(c.trip(), Trip::bare(fault::ESTOP));
    // Start does nothing in damping; good data does nothing.
    let mut i = inputs(k + 2);
    i.operator = Some(OperatorAction::Start);
    c.tick(&i);
    for j in 3..50 {
        c.tick(&inputs(k + j));
    }
    assert_eq!(c.mode(), RuntimeMode::Damping);
    // Reset: faults cleared, state → soft start.
    let mut i = inputs(k + 50);
    i.operator = Some(OperatorAction::Reset);
    let (_, st) = c.tick(&i);
    assert_eq!(st.mode, RuntimeMode::SoftStart as u32);
    assert_eq!(st.fault_flags, 0);
    assert_eq!(st.trip(), Trip::NONE, "a reset clears the trip");
}

#[test]
fn target_changes_are_rate_limited() {
    let mut cfg = config(true);
    cfg.max_target_step = 0.01;
    let r = reference(200);
    // Large weights: the policy's raw targets jump by large fractions of the joint ranges.
    let bytes = synthetic_policy_bytes(
        &WIDTHS,
        ActionOrigin::DefaultPose,
        Some((50.0, &r[..])),
        9,
        0.3,
    )
    .unwrap();
    let mut c = Controller::new(cfg, FrozenPolicy::from_bytes(&bytes).unwrap());
    let mut prev: Option<[f32; NUM_JOINTS]> = None;
    let mut moved = 0.0f32;
    for k in 1..200 {
        let (cmd, _) = c.tick(&inputs(k));
        assert_sane(cmd);
        if let Some(p) = prev {
            for i in 0..NUM_JOINTS {
                let d = (cmd.q[i] - p[i]).abs();
                assert!(
                    d <= 0.01 + 1e-6,
                    "joint {i} moved {d} in one tick at {k}, mode {:?}, faults {:#x}",
                    c.mode(),
                    c.faults()
                );
                moved = moved.max(d);
            }
        }
        prev = Some(cmd.q);
    }
    assert_eq!(c.mode(), RuntimeMode::Running, "faults {:#x}", c.faults());
    assert!(moved > 0.009, "the limit binds: {moved}");
}

#[test]
fn driver_pd_mode_sends_gains_instead_of_torques() {
    let mut cfg = config(true);
    cfg.mode = ControlMode::DriverPd;
    let r = reference(50);
    let bytes = synthetic_policy_bytes(
        &WIDTHS,
        ActionOrigin::ReferencePose,
        Some((50.0, &r[..])),
        1,
        0.05,
    )
    .unwrap();
    let mut c = Controller::new(cfg, FrozenPolicy::from_bytes(&bytes).unwrap());
    for k in 1..60 {
        let (cmd, st) = c.tick(&inputs(k));
        if st.mode == RuntimeMode::Running as u32 {
            assert_eq!(cmd.mode, CommandMode::DriverPd as u32);
            assert!(cmd.tau_ff.iter().all(|t| *t == 0.0));
            assert_eq!(cmd.kp[3], JOINTS[3].kp);
            assert_eq!(cmd.kd[3], JOINTS[3].kd);
        }
    }
    assert_eq!(c.mode(), RuntimeMode::Running);
}

#[test]
fn commands_stay_finite_and_in_limits_whatever_the_inputs() {
    // A seeded storm of garbage: NaN, infinities, huge values, random modes.
    let mut c = controller(true, 100);
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let specials = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e30,
        0.0,
        0.3,
        -2.0,
    ];
    for k in 1..20_000u64 {
        let mut s = standing(k);
        if next() % 4 == 0 {
            let r = next();
            let i = (r % 23) as usize;
            let v = specials[(r >> 8) as usize % specials.len()];
            match (r >> 16) % 4 {
                0 => s.joint_pos[i] = v,
                1 => s.joint_vel[i] = v,
                2 => s.imu_quat[i % 4] = v,
                _ => s.imu_ang_vel[i % 3] = v,
            }
        }
        let operator = match next() % 500 {
            0 => Some(OperatorAction::Stop),
            1 | 2 => Some(OperatorAction::Reset),
            3 => Some(OperatorAction::Start),
            _ => None,
        };
        // Sequence numbers and timestamps in trouble too: repeated, older,
        // from a restarted producer, leaping ahead.
        match next() % 16 {
            0 => s.sequence = k.saturating_sub(next() % 5),
            1 => s.sequence = next() % 50,
            2 => s.timestamp_ns = next() % (k * 5_000_000 + 1),
            3 => s.timestamp_ns = k * 5_000_000 + next() % 100_000_000_000,
            _ => s.timestamp_ns = k * 5_000_000,
        }
        let i = TickInputs {
            now_ns: k * 5_000_000,
            low_state: (next() % 10 != 0).then_some(s),
            ball_state: Some(ball(k)),
            operator,
            many_sources: 0,
        };
        let (cmd, _) = c.tick(&i);
        assert_sane(cmd);
    }
}

/// A joint over `max_joint_velocity` for the grace (g1-sim.toml's 15 ms: 3
/// ticks at 200 Hz) is an impact transient and passes; a fourth tick in a row
/// is a runaway joint and faults, naming it, its speed and the limit. Ticks
/// under the limit start the count anew, and a reset clears it.
#[test]
fn joint_speed_over_the_limit_faults_only_past_the_grace() {
    let cfg = config(true);
    assert_eq!(cfg.joint_velocity_grace_ticks, 3);
    let max_dq = cfg.max_joint_velocity;
    // (speeds of right_ankle_roll_joint, tick after tick; the tick that
    // faults, if any)
    let cases: [(&[f32], Option<usize>); 5] = [
        (&[40.0, -40.0, 44.0], None),
        (&[40.0, 40.0, 40.0, 40.0], Some(3)),
        (&[40.0, 40.0, 40.0, 0.0, 40.0, 40.0, 40.0, 0.0], None),
        (&[40.0, 40.0, 29.0, 40.0, 40.0, 40.0, -31.0], Some(6)),
        (&[30.0, 30.0, 30.0, 30.0, 30.0], None),
    ];
    for (speeds, faults_at) in cases {
        let mut c = controller(true, 200);
        let k = run_until_running(&mut c);
        let mut tripped = None;
        for (n, &dq) in speeds.iter().enumerate() {
            let mut s = standing(k + 1 + n as u64);
            s.joint_vel[11] = dq;
            let i = TickInputs {
                low_state: Some(s),
                ..inputs(k + 1 + n as u64)
            };
            let (_, st) = c.tick(&i);
            if st.mode == RuntimeMode::Damping as u32 {
                tripped = Some((n, st.trip()));
                break;
            }
        }
        match faults_at {
            None => assert!(tripped.is_none(), "{speeds:?}: {tripped:?}"),
            Some(at) => {
                let (n, t) = tripped.unwrap_or_else(|| panic!("{speeds:?}: no fault"));
                assert_eq!(n, at, "{speeds:?}");
                assert_eq!(
                    (t.fault, t.subject, t.value, t.limit),
                    (fault::JOINT_VELOCITY, 11, speeds[at], max_dq),
                    "{speeds:?}"
                );
            }
        }
    }
}
