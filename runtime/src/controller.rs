//! The control tick: one call per 200 Hz period, pure logic over preallocated
//! state — no allocation, no lock, no system call. The same code runs live (fed
//! by iceoryx2, see [`crate::ipc`]) and in replay (fed from a log), so a replay
//! is a test of the live path.
//!
//! Per tick: take the newest low state, ball state and operator command (if
//! any arrived), check them (freshness in ticks, finiteness, plausible ranges,
//! joint and base speeds, tilt from projected gravity), advance the mode
//! machine, on every `decimation`-th tick of `Running` assemble the observation
//! with the shared [`bk_shared::observation::assemble`] and run the policy, then
//! rate-limit the joint targets, clamp them to the joint limits and emit either
//! torques (`τ = kp (q* − q) − kd q̇` clamped to the effort limits) or `q*, kp,
//! kd` for the driver's PD.
//!
//! Modes ([`RuntimeMode`]):
//!
//! ```text
//! WaitingForState ──fresh low state──▶ SoftStart ──ramp done──▶ Hold ──Start (or auto)──▶ Running
//!        ▲
//!        │ Reset
//!     Damping ◀── any fault or an operator Stop, from every mode
//! ```
//!
//! The policy's reference timing: at policy step `k` (from 0 when `Running`
//! starts) the observation carries reference frame `k + 1` (the next step) and
//! the phase `(k + 1) / (F − 1)`; with [`ActionOrigin::ReferencePose`] the action
//! is an offset from frame `k`. Once the reference is over the policy keeps
//! running on its last frame (phase 1): the robot stands after the kick, as
//! the policy was trained to (the table's PD alone cannot hold a G1 up), until
//! the operator stops it. Soft start ramps to, and `Hold` holds, reference
//! frame 0 (the default pose when the policy has no reference).

use crate::policy::FrozenPolicy;
use bk_firmware_config::{ControlMode, DeploymentConfig};
use bk_shared::action::{ACTION_DIM, ActionOrigin, joint_targets, pd_torque};
use bk_shared::ipc::{
    BallState, CommandMode, JointCommand, LowState, Message, OperatorAction, RuntimeMode,
    RuntimeStatus, fault, fault::Trip,
};
use bk_shared::joints::{DEFAULT_POSE, JointSpec, NUM_JOINTS};
use bk_shared::observation::{OBS_DIM, ObservationInput, assemble};
use bk_shared::rotation::Quat;

/// How far (rad) a measured joint may be beyond its limits before the reading is
/// taken as implausible.
pub const JOINT_RANGE_MARGIN: f32 = 0.2;
/// How far from 1 the IMU quaternion's norm may be.
pub const QUAT_NORM_TOLERANCE: f32 = 0.1;

/// The controller's settings, derived once from the deployment configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Joint table with the configuration's overrides.
    pub table: [JointSpec; NUM_JOINTS],
    /// Tick period, ns.
    pub tick_period_ns: u64,
    /// PD ticks per policy step.
    pub decimation: u32,
    /// Who runs PD.
    pub mode: ControlMode,
    /// Soft-start duration, ticks.
    pub soft_start_ticks: u32,
    /// Damping gain, N·m·s/rad.
    pub damping_kd: f32,
    /// Largest target change per tick, rad.
    pub max_target_step: f32,
    /// Fraction of the effort limits that may be commanded.
    pub torque_scale: f32,
    /// Low state older than this many ticks faults.
    pub low_state_stale_ticks: u64,
    /// Ball state older than this many ticks faults while running.
    pub ball_state_stale_ticks: u64,
    /// Tilt limit, rad.
    pub max_tilt_rad: f32,
    /// Joint speed limit, rad/s.
    pub max_joint_velocity: f32,
    /// Consecutive ticks a joint may be over `max_joint_velocity` without a
    /// fault (the configuration's grace in ticks, rounded down): the next one
    /// faults.
    pub joint_velocity_grace_ticks: u32,
    /// Joint speed that faults at once, grace or not, rad/s.
    pub hard_joint_velocity: f32,
    /// Base angular speed limit, rad/s.
    pub max_base_ang_vel: f32,
    /// Start the policy without an operator command, once after each (re)start.
    pub auto_start: bool,
}

impl ControllerConfig {
    /// From a validated deployment configuration.
    pub fn from_deployment(cfg: &DeploymentConfig) -> ControllerConfig {
        let hz = cfg.rates.pd_hz as f64;
        let ticks = |ms: f64| ((ms * 1e-3 * hz).ceil() as u64).max(1);
        ControllerConfig {
            table: cfg.joint_table(),
            tick_period_ns: (1e9 / hz).round() as u64,
            decimation: cfg.rates.decimation(),
            mode: cfg.control.mode,
            soft_start_ticks: (cfg.control.soft_start_s * hz).round() as u32,
            damping_kd: cfg.control.damping_kd as f32,
            max_target_step: cfg.control.max_target_step_rad as f32,
            torque_scale: cfg.safety.torque_limit_scale as f32,
            low_state_stale_ticks: ticks(cfg.watchdog.low_state_timeout_ms),
            ball_state_stale_ticks: ticks(cfg.watchdog.ball_state_timeout_ms),
            max_tilt_rad: cfg.safety.max_tilt_rad as f32,
            max_joint_velocity: cfg.safety.max_joint_velocity as f32,
            joint_velocity_grace_ticks: (cfg.safety.joint_velocity_grace_ms * 1e-3 * hz + 1e-9)
                .floor() as u32,
            hard_joint_velocity: cfg.safety.hard_joint_velocity() as f32,
            max_base_ang_vel: cfg.safety.max_base_ang_vel as f32,
            auto_start: cfg.control.auto_start,
        }
    }
}

/// The configured limit behind a fault bit, named as the deployment
/// configuration names it (`bk-runtime --explain-faults`); `None` for a fault
/// that no setting bounds (an e-stop, a non-finite value, a second source).
pub fn configured_limit(cfg: &DeploymentConfig, bit: u32) -> Option<String> {
    let (w, s) = (&cfg.watchdog, &cfg.safety);
    Some(match bit {
        fault::STALE_LOW_STATE => {
            format!(
                "[watchdog] low_state_timeout_ms = {} ms",
                w.low_state_timeout_ms
            )
        }
        fault::STALE_BALL_STATE => format!(
            "[watchdog] ball_state_timeout_ms = {} ms, while the policy runs",
            w.ball_state_timeout_ms
        ),
        fault::BAD_ORIENTATION => format!(
            "[safety] max_tilt_rad = {} rad ({:.1}°)",
            s.max_tilt_rad,
            s.max_tilt_rad.to_degrees()
        ),
        fault::JOINT_VELOCITY if s.joint_velocity_grace_ms > 0.0 => format!(
            "[safety] max_joint_velocity = {} rad/s, every joint, for longer than \
             joint_velocity_grace_ms = {} ms; {} rad/s at once",
            s.max_joint_velocity,
            s.joint_velocity_grace_ms,
            s.hard_joint_velocity()
        ),
        fault::JOINT_VELOCITY => format!(
            "[safety] max_joint_velocity = {} rad/s, every joint",
            s.max_joint_velocity
        ),
        fault::BASE_ANG_VEL => format!(
            "[safety] max_base_ang_vel = {} rad/s, the IMU's |ω|",
            s.max_base_ang_vel
        ),
        fault::OVERRUN => format!(
            "the tick period, {:.0} µs ([rates] pd_hz = {})",
            1e6 / cfg.rates.pd_hz as f64,
            cfg.rates.pd_hz
        ),
        fault::OUT_OF_RANGE => format!(
            "each joint's limits (the joint table) ± {JOINT_RANGE_MARGIN} rad; |q|² of the IMU quaternion within 1 ± {}",
            2.0 * QUAT_NORM_TOLERANCE
        ),
        _ => return None,
    })
}

/// How far a low state's timestamp may run ahead of the tick clock between
/// two states taken (100 ms: a producer's late sample followed by a prompt one
/// is far less); more is a clock leap and the state is refused.
pub const TIME_LEAP_SLACK_NS: u64 = 100_000_000;

/// Low states the controller refused, by reason (each count saturates).
/// Refused states never reach the policy or the safety checks and do not
/// refresh the low-state watchdog: a producer that keeps sending them goes
/// stale and the runtime damps (`STALE_LOW_STATE`); an operator reset then
/// takes the next state as the new reference (a restarted producer).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectedStates {
    /// The same sequence number as the last state taken.
    pub duplicated: u32,
    /// An older sequence number than the last state taken.
    pub reordered: u32,
    /// A newer sequence number with an older timestamp.
    pub time_backwards: u32,
    /// A timestamp ahead of the last one by more than the tick clock advanced
    /// plus [`TIME_LEAP_SLACK_NS`].
    pub time_leaps: u32,
}

impl RejectedStates {
    /// All refused states (saturating).
    pub fn total(&self) -> u32 {
        self.duplicated
            .saturating_add(self.reordered)
            .saturating_add(self.time_backwards)
            .saturating_add(self.time_leaps)
    }
}

/// What arrived since the last tick (each the newest of its kind, if any).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickInputs {
    /// Tick time, ns (monotonic).
    pub now_ns: u64,
    /// Newest low state.
    pub low_state: Option<LowState>,
    /// Newest ball state.
    pub ball_state: Option<BallState>,
    /// Newest operator action.
    pub operator: Option<OperatorAction>,
    /// Input services with more than one publisher now
    /// (`tick_flags::MANY_*_SOURCES` bits; 0: one source each, as it must be).
    pub many_sources: u32,
}

/// The controller: policy, mode machine, safety checks and every buffer.
#[derive(Debug)]
pub struct Controller {
    cfg: ControllerConfig,
    policy: FrozenPolicy,
    hold_pose: [f32; NUM_JOINTS],
    mode: RuntimeMode,
    tick: u64,
    low: LowState,
    low_tick: Option<u64>,
    /// Sequence number and timestamp of the last low state taken, and the
    /// tick time it was taken at (cleared by a reset: a restarted producer
    /// counts from anew).
    low_last: Option<(u64, u64, u64)>,
    rejected: RejectedStates,
    ball: BallState,
    ball_tick: Option<u64>,
    ramp_from: [f32; NUM_JOINTS],
    ramp_start: u64,
    run_start: u64,
    policy_step: usize,
    obs: [f32; OBS_DIM],
    action: [f32; ACTION_DIM],
    prev_action: [f32; ACTION_DIM],
    q_target: [f32; NUM_JOINTS],
    q_cmd: [f32; NUM_JOINTS],
    faults: u32,
    trip: Trip,
    /// Consecutive ticks each joint has been over the speed limit.
    over_speed: [u32; NUM_JOINTS],
    auto_started: bool,
    command: JointCommand,
    status: RuntimeStatus,
}

impl Controller {
    /// A controller waiting for its first low state. Allocates nothing.
    pub fn new(cfg: ControllerConfig, policy: FrozenPolicy) -> Controller {
        let hold_pose = policy.reference().first().copied().unwrap_or(DEFAULT_POSE);
        let mut status = RuntimeStatus::new();
        status.mode = RuntimeMode::WaitingForState as u32;
        Controller {
            cfg,
            policy,
            hold_pose,
            mode: RuntimeMode::WaitingForState,
            tick: 0,
            low: LowState::new(),
            low_tick: None,
            low_last: None,
            rejected: RejectedStates::default(),
            ball: BallState::new(),
            ball_tick: None,
            ramp_from: DEFAULT_POSE,
            ramp_start: 0,
            run_start: 0,
            policy_step: 0,
            obs: [0.0; OBS_DIM],
            action: [0.0; ACTION_DIM],
            prev_action: [0.0; ACTION_DIM],
            q_target: DEFAULT_POSE,
            q_cmd: DEFAULT_POSE,
            faults: 0,
            trip: Trip::NONE,
            over_speed: [0; NUM_JOINTS],
            auto_started: false,
            command: JointCommand::new(),
            status,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> RuntimeMode {
        self.mode
    }

    /// Fault bits raised since the last reset.
    pub fn faults(&self) -> u32 {
        self.faults
    }

    /// What put the controller into damping since the last reset: the fault,
    /// the joint or sensor, the value and the limit ([`Trip::NONE`] while none
    /// has, and after a stop request, which is no fault).
    pub fn trip(&self) -> Trip {
        self.trip
    }

    /// Ticks run so far.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// The last observation given to the policy.
    pub fn observation(&self) -> &[f32; OBS_DIM] {
        &self.obs
    }

    /// The settings.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The pose soft start ramps to and `Hold` holds.
    pub fn hold_pose(&self) -> &[f32; NUM_JOINTS] {
        &self.hold_pose
    }

    /// The running policy's file checksum.
    pub fn policy_checksum(&self) -> u32 {
        self.policy.checksum()
    }

    /// Records the loop's timing of the last tick into the status record.
    pub fn record_timing(&mut self, last_tick_ns: u32, overruns: u64) {
        self.status.last_tick_ns = last_tick_ns;
        self.status.max_tick_ns = self.status.max_tick_ns.max(last_tick_ns);
        if overruns > self.status.overruns {
            self.faults |= fault::OVERRUN;
        }
        self.status.overruns = overruns;
    }

    /// Forces damping (shutdown with no bits, or a fault found outside the
    /// tick: the lowest bit becomes the trip, with nothing measured).
    pub fn enter_damping(&mut self, fault_bits: u32) {
        let lowest = fault_bits & fault_bits.wrapping_neg();
        self.damp(fault_bits, Trip::bare(lowest));
    }

    /// Damping for `fault_bits`; `trip` says what tripped, kept if it is the
    /// first since the last reset.
    fn damp(&mut self, fault_bits: u32, trip: Trip) {
        self.faults |= fault_bits;
        if self.mode != RuntimeMode::Damping && !self.trip.is_some() && trip.is_some() {
            self.trip = trip;
        }
        self.mode = RuntimeMode::Damping;
    }

    /// One control tick. Allocation-free.
    pub fn tick(&mut self, inputs: &TickInputs) -> (&JointCommand, &RuntimeStatus) {
        self.tick += 1;
        // The operator first: a reset makes this tick's low state the new
        // reference (a restarted producer numbers its states from anew).
        self.operator(inputs.operator);
        self.ingest(inputs);
        if self.mode != RuntimeMode::Damping {
            self.count_over_speed();
            let (mut found, mut trip) = self.check_inputs();
            if inputs.many_sources != 0 {
                found |= fault::SECOND_SOURCE;
                if !trip.is_some() {
                    trip = Trip::of(fault::SECOND_SOURCE, inputs.many_sources, 0.0, 0.0);
                }
            }
            if found != 0 {
                self.damp(found, trip);
            }
        }
        self.advance();
        self.emit(inputs.now_ns);
        (&self.command, &self.status)
    }

    fn ingest(&mut self, inputs: &TickInputs) {
        if let Some(s) = inputs.low_state.filter(|s| s.version == LowState::VERSION)
            && self.take_low_state(&s, inputs.now_ns)
        {
            self.low = s;
            self.low_tick = Some(self.tick);
            self.low_last = Some((s.sequence, s.timestamp_ns, inputs.now_ns));
        }
        if let Some(b) = inputs
            .ball_state
            .filter(|b| b.version == BallState::VERSION && b.valid == 1)
        {
            self.ball = b;
            self.ball_tick = Some(self.tick);
        }
    }

    /// Whether a low state is newer than the last one taken, by its sequence
    /// number and its timestamp; counts the ones it refuses. A timestamp may
    /// run ahead of the tick clock by [`TIME_LEAP_SLACK_NS`] between two
    /// states (a producer's late sample, then a prompt one), no more.
    fn take_low_state(&mut self, s: &LowState, now_ns: u64) -> bool {
        let Some((seq, ts, at)) = self.low_last else {
            return true;
        };
        let r = &mut self.rejected;
        let count = |c: &mut u32| *c = c.saturating_add(1);
        if s.sequence == seq {
            count(&mut r.duplicated);
        } else if s.sequence < seq {
            count(&mut r.reordered);
        } else if s.timestamp_ns < ts {
            count(&mut r.time_backwards);
        } else if s.timestamp_ns - ts > now_ns.saturating_sub(at) + TIME_LEAP_SLACK_NS {
            count(&mut r.time_leaps);
        } else {
            return true;
        }
        self.status.rejected_low_states = r.total();
        false
    }

    /// Low states refused so far, by reason.
    pub fn rejected_states(&self) -> RejectedStates {
        self.rejected
    }

    fn operator(&mut self, action: Option<OperatorAction>) {
        match action {
            Some(OperatorAction::Stop) => self.enter_damping(fault::ESTOP),
            Some(OperatorAction::Reset) if self.mode == RuntimeMode::Damping => {
                self.faults = 0;
                self.trip = Trip::NONE;
                self.over_speed = [0; NUM_JOINTS];
                self.auto_started = false;
                self.low_last = None;
                self.mode = RuntimeMode::WaitingForState;
            }
            Some(OperatorAction::Start) if self.mode == RuntimeMode::Hold => self.start_running(),
            _ => {}
        }
    }

    /// Counts, for each joint, the ticks in a row its newest measured speed
    /// has been over `max_joint_velocity` (0 once it is not).
    fn count_over_speed(&mut self) {
        if self.low_tick.is_none() {
            return;
        }
        for (n, dq) in self.over_speed.iter_mut().zip(&self.low.joint_vel) {
            *n = if dq.abs() > self.cfg.max_joint_velocity {
                n.saturating_add(1)
            } else {
                0
            };
        }
    }

    /// Fault bits for the current inputs (0 if all is well), and what tripped
    /// the first of them in the order checked.
    fn check_inputs(&self) -> (u32, Trip) {
        let mut f = 0;
        let mut trip = Trip::NONE;
        let mut found = |f: &mut u32, t: Trip| {
            *f |= t.fault;
            if !trip.is_some() {
                trip = t;
            }
        };
        let Some(low_tick) = self.low_tick else {
            return (0, trip); // nothing to check until the first state arrives
        };
        let ms = |ticks: u64| (ticks * self.cfg.tick_period_ns) as f32 * 1e-6;
        let since = self.tick - low_tick;
        if since > self.cfg.low_state_stale_ticks {
            let watchdog = ms(self.cfg.low_state_stale_ticks);
            found(
                &mut f,
                Trip::of(
                    fault::STALE_LOW_STATE,
                    fault::SUBJECT_NONE,
                    ms(since),
                    watchdog,
                ),
            );
        }
        let s = &self.low;
        let joint_values = s.joint_pos.iter().chain(&s.joint_vel).enumerate();
        let non_finite = joint_values
            .map(|(k, v)| ((k % NUM_JOINTS) as u32, *v))
            .chain(s.imu_quat.iter().map(|v| (fault::SUBJECT_IMU_QUAT, *v)))
            .chain(
                s.imu_ang_vel
                    .iter()
                    .map(|v| (fault::SUBJECT_IMU_ANG_VEL, *v)),
            )
            .find(|(_, v)| !v.is_finite());
        if let Some((subject, v)) = non_finite {
            found(&mut f, Trip::of(fault::NON_FINITE, subject, v, 0.0));
            return (f, trip);
        }
        for (i, spec) in self.cfg.table.iter().enumerate() {
            let q = s.joint_pos[i];
            let (lower, upper) = (
                spec.lower - JOINT_RANGE_MARGIN,
                spec.upper + JOINT_RANGE_MARGIN,
            );
            if q < lower || q > upper {
                let bound = if q < lower { lower } else { upper };
                found(&mut f, Trip::of(fault::OUT_OF_RANGE, i as u32, q, bound));
            }
            let dq = s.joint_vel[i];
            if dq.abs() > self.cfg.hard_joint_velocity {
                let limit = self.cfg.hard_joint_velocity;
                found(&mut f, Trip::of(fault::JOINT_VELOCITY, i as u32, dq, limit));
            } else if self.over_speed[i] > self.cfg.joint_velocity_grace_ticks {
                let limit = self.cfg.max_joint_velocity;
                found(&mut f, Trip::of(fault::JOINT_VELOCITY, i as u32, dq, limit));
            }
        }
        let [w, x, y, z] = s.imu_quat;
        let norm2 = w * w + x * x + y * y + z * z;
        if (norm2 - 1.0).abs() > 2.0 * QUAT_NORM_TOLERANCE {
            let t = Trip::of(
                fault::OUT_OF_RANGE,
                fault::SUBJECT_IMU_QUAT,
                norm2 - 1.0,
                2.0 * QUAT_NORM_TOLERANCE,
            );
            found(&mut f, t);
        } else {
            // Tilt: the angle between body z and world z is acos(−g_z).
            let g = Quat::from_wxyz(s.imu_quat).projected_gravity();
            if -g[2] < self.cfg.max_tilt_rad.cos() {
                let tilt = (-g[2]).clamp(-1.0, 1.0).acos();
                let t = Trip::of(
                    fault::BAD_ORIENTATION,
                    fault::SUBJECT_IMU_QUAT,
                    tilt,
                    self.cfg.max_tilt_rad,
                );
                found(&mut f, t);
            }
        }
        let [gx, gy, gz] = s.imu_ang_vel;
        let w2 = gx * gx + gy * gy + gz * gz;
        if w2 > self.cfg.max_base_ang_vel * self.cfg.max_base_ang_vel {
            let t = Trip::of(
                fault::BASE_ANG_VEL,
                fault::SUBJECT_IMU_ANG_VEL,
                w2.sqrt(),
                self.cfg.max_base_ang_vel,
            );
            found(&mut f, t);
        }
        if self.mode == RuntimeMode::Running {
            let last = self.ball_tick.unwrap_or(self.run_start);
            let since = self.tick - last;
            if self.ball_tick.is_none() || since > self.cfg.ball_state_stale_ticks {
                let limit = ms(self.cfg.ball_state_stale_ticks);
                let t = Trip::of(
                    fault::STALE_BALL_STATE,
                    fault::SUBJECT_NONE,
                    ms(since),
                    limit,
                );
                found(&mut f, t);
            }
        }
        (f, trip)
    }

    fn start_soft_start(&mut self) {
        self.ramp_from = self.low.joint_pos;
        self.q_cmd = self.low.joint_pos;
        self.ramp_start = self.tick;
        self.mode = RuntimeMode::SoftStart;
    }

    fn start_running(&mut self) {
        self.run_start = self.tick;
        self.policy_step = 0;
        self.prev_action = [0.0; ACTION_DIM];
        self.mode = RuntimeMode::Running;
    }

    fn advance(&mut self) {
        match self.mode {
            RuntimeMode::Init | RuntimeMode::WaitingForState => {
                self.mode = RuntimeMode::WaitingForState;
                if self.low_tick == Some(self.tick) {
                    self.start_soft_start();
                    self.advance();
                }
            }
            RuntimeMode::SoftStart => {
                let n = self.cfg.soft_start_ticks.max(1) as f32;
                let alpha = ((self.tick - self.ramp_start) as f32 / n).min(1.0);
                for i in 0..NUM_JOINTS {
                    self.q_target[i] =
                        self.ramp_from[i] + alpha * (self.hold_pose[i] - self.ramp_from[i]);
                }
                if alpha >= 1.0 {
                    self.mode = RuntimeMode::Hold;
                    if self.cfg.auto_start && !self.auto_started {
                        // Once per reset; the first policy step runs in this same tick.
                        self.auto_started = true;
                        self.start_running();
                        self.advance();
                    }
                }
            }
            RuntimeMode::Hold => self.q_target = self.hold_pose,
            RuntimeMode::Running => {
                if (self.tick - self.run_start).is_multiple_of(self.cfg.decimation as u64) {
                    self.policy_tick();
                }
            }
            RuntimeMode::Damping => {}
        }
    }

    /// One policy step: observation, MLP, joint targets.
    fn policy_tick(&mut self) {
        let reference = self.policy.reference();
        let frames = reference.len();
        let (ref_now, ref_next, phase) = if frames == 0 {
            (DEFAULT_POSE, DEFAULT_POSE, 0.0)
        } else {
            // Past the reference's end: its last frame, held (the stand).
            let k = self.policy_step.min(frames - 1);
            let next = (k + 1).min(frames - 1);
            let phase = if frames > 1 {
                next as f32 / (frames - 1) as f32
            } else {
                1.0
            };
            (reference[k], reference[next], phase)
        };
        let s = &self.low;
        let input = ObservationInput {
            joint_pos: &s.joint_pos,
            joint_vel: &s.joint_vel,
            base_ang_vel: s.imu_ang_vel,
            base_orientation: Quat::from_wxyz(s.imu_quat),
            ref_joint_pos: &ref_next,
            ref_phase: phase,
            ball_pos: self.ball.position,
            ball_vel: self.ball.velocity,
            prev_action: &self.prev_action,
        };
        assemble(&input, &mut self.obs);
        self.policy.act(&self.obs, &mut self.action);
        if !self.action.iter().all(|a| a.is_finite()) {
            let t = Trip::of(fault::NON_FINITE, fault::SUBJECT_POLICY, f32::NAN, 0.0);
            self.damp(fault::NON_FINITE, t);
            return;
        }
        let origin = match self.policy.action_origin() {
            ActionOrigin::DefaultPose => DEFAULT_POSE,
            ActionOrigin::ReferencePose => ref_now,
        };
        joint_targets(
            &self.action,
            &origin,
            self.policy.action_scale(),
            &mut self.q_target,
        );
        self.prev_action = self.action;
        self.policy_step = self.policy_step.saturating_add(1);
    }

    /// Writes the joint command and the status record for this tick.
    fn emit(&mut self, now_ns: u64) {
        let c = &mut self.command;
        c.sequence = self.tick;
        c.timestamp_ns = now_ns;
        c.dq = [0.0; NUM_JOINTS];
        let s = &self.low;
        if self.mode == RuntimeMode::Damping || self.mode == RuntimeMode::WaitingForState {
            // kp = 0, kd from config, no feed-forward; targets = the measured pose
            // where it is finite (it is only informative at kp = 0).
            c.mode = CommandMode::Damping as u32;
            for i in 0..NUM_JOINTS {
                let q = s.joint_pos[i];
                c.q[i] = if q.is_finite() {
                    self.cfg.table[i].clamp_position(q)
                } else {
                    self.hold_pose[i]
                };
                c.kp[i] = 0.0;
                c.kd[i] = self.cfg.damping_kd;
                c.tau_ff[i] = 0.0;
            }
            self.q_cmd = c.q;
        } else {
            for i in 0..NUM_JOINTS {
                let spec = &self.cfg.table[i];
                let step = (self.q_target[i] - self.q_cmd[i])
                    .clamp(-self.cfg.max_target_step, self.cfg.max_target_step);
                let q_star = spec.clamp_position(self.q_cmd[i] + step);
                self.q_cmd[i] = q_star;
                c.q[i] = q_star;
                match self.cfg.mode {
                    ControlMode::Torque => {
                        let limit = spec.effort_limit * self.cfg.torque_scale;
                        c.tau_ff[i] = pd_torque(
                            q_star,
                            0.0,
                            s.joint_pos[i],
                            s.joint_vel[i],
                            spec.kp,
                            spec.kd,
                            limit,
                        );
                        c.kp[i] = 0.0;
                        c.kd[i] = 0.0;
                    }
                    ControlMode::DriverPd => {
                        c.tau_ff[i] = 0.0;
                        c.kp[i] = spec.kp;
                        c.kd[i] = spec.kd;
                    }
                }
            }
            c.mode = match self.cfg.mode {
                ControlMode::Torque => CommandMode::Torque as u32,
                ControlMode::DriverPd => CommandMode::DriverPd as u32,
            };
        }
        let st = &mut self.status;
        st.mode = self.mode as u32;
        st.sequence = self.tick;
        st.timestamp_ns = now_ns;
        st.fault_flags = self.faults;
        st.set_trip(self.trip);
    }
}
