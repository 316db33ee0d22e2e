//! What the bridge decides, free of I/O: a checked `LowState_` frame becomes
//! the runtime's [`LowState`] (and, on a new button combination, an
//! [`OperatorAction`]); the newest [`JointCommand`] becomes a `LowCmd_`; and
//! the bridge's own watchdog turns a silent runtime into damping.
//!
//! Every method takes the time (`now_ns`, the bridge's monotonic clock), so
//! the whole policy is tested without processes or sleeps.

use bk_firmware_config::{G1BridgeConfig, RemoteMapping};
use bk_shared::ipc::{CommandMode, JointCommand, LowState, Message, OperatorAction};
use bk_shared::unitree::{
    self, G1_MOTORS, LowCmd, MODE_PR_SERIAL, MOTOR_ENABLE, MOTOR_OF_JOINT, MotorCmd, Remote,
    WRIST_MOTORS,
};

/// The bridge's settings in the units it uses.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// No fresh joint command for this long → damping, ns.
    pub command_timeout_ns: u64,
    /// No valid low state for this long → send nothing, ns.
    pub state_timeout_ns: u64,
    /// The bridge's damping gain.
    pub damping_kd: f32,
    /// Wrist stiffness (left roll, pitch, yaw, right roll, pitch, yaw).
    pub wrist_kp: [f32; 6],
    /// Wrist damping.
    pub wrist_kd: [f32; 6],
    /// Button masks of the operator's reset, start and stop.
    pub remote: [(OperatorAction, u16); 3],
}

impl Settings {
    /// From the validated `[g1_bridge]` section.
    pub fn from_config(c: &G1BridgeConfig) -> Settings {
        let ms = |v: f64| (v * 1e6) as u64;
        Settings {
            command_timeout_ns: ms(c.command_timeout_ms),
            state_timeout_ns: ms(c.state_timeout_ms),
            damping_kd: c.damping_kd as f32,
            wrist_kp: c.wrist_kp.map(|v| v as f32),
            wrist_kd: c.wrist_kd.map(|v| v as f32),
            // Stop first: when combinations overlap, the safe one wins.
            remote: [
                (OperatorAction::Stop, RemoteMapping::mask(&c.remote.stop)),
                (OperatorAction::Reset, RemoteMapping::mask(&c.remote.reset)),
                (OperatorAction::Start, RemoteMapping::mask(&c.remote.start)),
            ],
        }
    }
}

/// Why a `LowState_` frame was not forwarded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dropped {
    /// Not a `LowState_` in plain CDR (size or encapsulation).
    Malformed,
    /// The CRC does not match the frame.
    Crc,
    /// A joint or IMU value is not finite (NaN or ∞): never forwarded; if such
    /// frames go on, the runtime's low-state watchdog damps.
    NonFinite,
}

/// What one `LowState_` frame gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forward {
    /// The runtime's low state.
    pub state: LowState,
    /// An operator command, when a button combination became held.
    pub operator: Option<OperatorAction>,
}

/// What the bridge is sending.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sending {
    /// Nothing: no low state at all (robot absent or silent).
    Nothing,
    /// Its own damping: no runtime yet; the runtime went silent (then until
    /// commands resume and an operator reset); or the robot's frames are all
    /// invalid (bad CRC, non-finite).
    Damping,
    /// The runtime's commands.
    Commands,
}

/// Counters for the closing report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    /// `LowState_` frames received.
    pub states_in: u64,
    /// Forwarded to the runtime.
    pub states_forwarded: u64,
    /// Dropped for a bad CRC.
    pub crc_failures: u64,
    /// Dropped as malformed.
    pub malformed: u64,
    /// Dropped for a non-finite joint or IMU value.
    pub non_finite_states: u64,
    /// Joint commands received.
    pub commands_in: u64,
    /// Ticks whose joint command had a non-finite value, a negative gain or an
    /// unknown mode (damped instead).
    pub bad_commands: u64,
    /// `LowCmd_` sent carrying the runtime's command.
    pub commands_sent: u64,
    /// `LowCmd_` sent as the bridge's own damping.
    pub damping_sent: u64,
    /// Ticks that sent nothing (no valid low state).
    pub silent_ticks: u64,
    /// Times the runtime went silent (the watchdog fired).
    pub command_timeouts: u64,
    /// Operator commands from the remote.
    pub operator_commands: u64,
    /// `LowState_` frames from a participant other than the robot's (the
    /// first one heard): dropped, and the bridge damps.
    pub foreign_states: u64,
}

/// The bridge's state.
#[derive(Clone, Debug)]
pub struct Bridge {
    settings: Settings,
    mode_machine: u8,
    last_state_ns: Option<u64>,
    /// Any frame, valid or not: the robot is there.
    last_frame_ns: Option<u64>,
    command: Option<(JointCommand, u64)>,
    /// The watchdog fired; cleared by an operator reset once commands flow.
    latched: bool,
    /// The robot: the participant whose `LowState_` came first.
    robot: Option<u64>,
    /// Another participant wrote `LowState_`; cleared by an operator reset.
    intruded: bool,
    keys: u16,
    sequence: u64,
    counters: Counters,
}

impl Bridge {
    /// A bridge that has seen nothing yet.
    pub fn new(settings: Settings) -> Bridge {
        Bridge {
            settings,
            mode_machine: 0,
            last_state_ns: None,
            last_frame_ns: None,
            command: None,
            latched: false,
            robot: None,
            intruded: false,
            keys: 0,
            sequence: 0,
            counters: Counters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The robot's `mode_machine`, from the newest valid frame.
    pub fn mode_machine(&self) -> u8 {
        self.mode_machine
    }

    /// One received `LowState_` (CDR bytes with their header): checked, mapped
    /// to our joints, stamped `now_ns`.
    pub fn on_low_state(&mut self, cdr: &[u8], now_ns: u64) -> Result<Forward, Dropped> {
        self.counters.states_in += 1;
        self.last_frame_ns = Some(now_ns);
        let Ok(frame) = unitree::LowState::from_cdr(cdr) else {
            self.counters.malformed += 1;
            return Err(Dropped::Malformed);
        };
        if !frame.crc_ok() {
            self.counters.crc_failures += 1;
            return Err(Dropped::Crc);
        }
        let imu = &frame.imu_state;
        let finite = MOTOR_OF_JOINT
            .iter()
            .flat_map(|&m| {
                let ms = &frame.motor_state[m];
                [ms.q, ms.dq, ms.tau_est]
            })
            .chain(imu.quaternion)
            .chain(imu.gyroscope)
            .chain(imu.accelerometer)
            .all(f32::is_finite);
        if !finite {
            self.counters.non_finite_states += 1;
            return Err(Dropped::NonFinite);
        }
        self.mode_machine = frame.mode_machine;
        self.last_state_ns = Some(now_ns);
        let mut s = LowState::new();
        s.sequence = self.sequence;
        self.sequence += 1;
        s.timestamp_ns = now_ns;
        for (j, &m) in MOTOR_OF_JOINT.iter().enumerate() {
            let ms = &frame.motor_state[m];
            s.joint_pos[j] = ms.q;
            s.joint_vel[j] = ms.dq;
            s.joint_torque[j] = ms.tau_est;
        }
        s.imu_quat = imu.quaternion;
        s.imu_ang_vel = imu.gyroscope;
        s.imu_accel = imu.accelerometer;
        self.counters.states_forwarded += 1;
        let remote = Remote::decode(&frame.wireless_remote);
        let before = Remote {
            keys: self.keys,
            ..remote
        };
        self.keys = remote.keys;
        let operator = self
            .settings
            .remote
            .iter()
            .find(|(_, mask)| remote.held(*mask) && !before.held(*mask))
            .map(|(a, _)| *a);
        if let Some(a) = operator {
            self.counters.operator_commands += 1;
            self.on_operator(a);
        }
        Ok(Forward { state: s, operator })
    }

    /// Whether a `LowState_` from participant `writer` is the robot's: the
    /// first `admissible` writer heard is (admissible: it advertises the
    /// configured `robot_address`, or any writer when none is configured;
    /// `None`: not known yet, so it cannot become the robot, and its frame is
    /// dropped uncounted while there is no robot yet); a frame from any other
    /// is counted and dropped, and the bridge damps until an operator reset
    /// (Unitree's DDS has no authentication: a second writer must not steer
    /// the runtime).
    pub fn from_robot(&mut self, writer: u64, admissible: Option<bool>) -> bool {
        match (self.robot, admissible) {
            (None, Some(true)) => {
                self.robot = Some(writer);
                true
            }
            (Some(r), _) if r == writer => true,
            (None, None) => false,
            _ => {
                self.counters.foreign_states += 1;
                self.intruded = true;
                false
            }
        }
    }

    /// An operator command (from the remote or another source): a reset
    /// clears the watchdog's latch if the runtime's commands flow again, and
    /// a second writer's latch (it latches again if it goes on).
    pub fn on_operator(&mut self, action: OperatorAction) {
        if action == OperatorAction::Reset {
            self.latched = false;
            self.intruded = false;
        }
    }

    /// A joint command from the runtime, received at `now_ns`. A command that
    /// repeats the last one's sequence number is not fresh.
    pub fn on_joint_command(&mut self, c: &JointCommand, now_ns: u64) {
        self.counters.commands_in += 1;
        if let Some((last, _)) = &self.command
            && last.sequence == c.sequence
        {
            return;
        }
        self.command = Some((*c, now_ns));
    }

    /// What the bridge is sending at `now_ns`.
    pub fn sending(&mut self, now_ns: u64) -> Sending {
        let fresh = |t: Option<u64>| {
            t.is_some_and(|t| now_ns.saturating_sub(t) <= self.settings.state_timeout_ns)
        };
        if !fresh(self.last_frame_ns) {
            return Sending::Nothing;
        }
        if !fresh(self.last_state_ns) || self.intruded {
            // The robot is there but says nothing usable (bad CRCs, NaNs), or
            // someone else writes its state.
            return Sending::Damping;
        }
        let fresh_command = self
            .command
            .as_ref()
            .is_some_and(|(_, t)| now_ns.saturating_sub(*t) <= self.settings.command_timeout_ns);
        if !fresh_command {
            if self.command.is_some() && !self.latched {
                self.latched = true;
                self.counters.command_timeouts += 1;
            }
            return Sending::Damping;
        }
        if self.latched {
            Sending::Damping
        } else {
            Sending::Commands
        }
    }

    /// The `LowCmd_` to send at `now_ns` (CRC filled in), or `None` to send nothing.
    pub fn tick(&mut self, now_ns: u64) -> Option<LowCmd> {
        let sending = self.sending(now_ns);
        if sending == Sending::Nothing {
            self.counters.silent_ticks += 1;
            return None;
        }
        let motors = match (sending, &self.command) {
            (Sending::Commands, Some((c, _))) => {
                let m = self.motors(c);
                if m.is_none() {
                    self.counters.bad_commands += 1;
                }
                m
            }
            _ => None,
        };
        let cmd = match motors {
            Some(m) => {
                self.counters.commands_sent += 1;
                m
            }
            None => {
                self.counters.damping_sent += 1;
                self.damping()
            }
        };
        Some(cmd.with_crc())
    }

    fn frame(&self) -> LowCmd {
        let mut f = LowCmd {
            mode_pr: MODE_PR_SERIAL,
            mode_machine: self.mode_machine,
            ..LowCmd::default()
        };
        for (k, &m) in WRIST_MOTORS.iter().enumerate() {
            f.motor_cmd[m] = MotorCmd {
                mode: MOTOR_ENABLE,
                kp: self.settings.wrist_kp[k],
                kd: self.settings.wrist_kd[k],
                ..MotorCmd::default()
            };
        }
        f
    }

    /// The bridge's damping: every motor enabled, kp 0, kd the configured one.
    pub fn damping(&self) -> LowCmd {
        let mut f = self.frame();
        for m in &mut f.motor_cmd[..G1_MOTORS] {
            *m = MotorCmd {
                mode: MOTOR_ENABLE,
                kd: self.settings.damping_kd,
                ..MotorCmd::default()
            };
        }
        f
    }

    /// The runtime's command in the motor slots; `None` if it is not finite
    /// or its mode unknown.
    fn motors(&self, c: &JointCommand) -> Option<LowCmd> {
        let mode = CommandMode::from_code(c.mode)?;
        if c.version != JointCommand::VERSION {
            return None;
        }
        // The runtime damping or passive: the wrists too.
        let mut f = match mode {
            CommandMode::Damping => self.damping(),
            CommandMode::Passive => {
                let mut f = self.frame();
                for &m in &WRIST_MOTORS {
                    f.motor_cmd[m].kp = 0.0;
                    f.motor_cmd[m].kd = 0.0;
                }
                f
            }
            CommandMode::DriverPd | CommandMode::Torque => self.frame(),
        };
        for (j, &slot) in MOTOR_OF_JOINT.iter().enumerate() {
            let (q, dq, kp, kd, tau) = match mode {
                CommandMode::DriverPd => (c.q[j], c.dq[j], c.kp[j], c.kd[j], c.tau_ff[j]),
                CommandMode::Torque => (0.0, 0.0, 0.0, 0.0, c.tau_ff[j]),
                CommandMode::Damping => (0.0, 0.0, 0.0, c.kd[j], 0.0),
                CommandMode::Passive => (0.0, 0.0, 0.0, 0.0, 0.0),
            };
            if ![q, dq, kp, kd, tau].iter().all(|v| v.is_finite()) || kp < 0.0 || kd < 0.0 {
                return None;
            }
            f.motor_cmd[slot] = MotorCmd {
                mode: MOTOR_ENABLE,
                q,
                dq,
                tau,
                kp,
                kd,
                reserve: 0,
            };
        }
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bk_shared::joints::NUM_JOINTS;
    use bk_shared::unitree::{Button, LOW_STATE_CDR_LEN};

    const MS: u64 = 1_000_000;

    fn bridge() -> Bridge {
        let cfg = bk_firmware_config::DeploymentConfig::embedded_g1();
        Bridge::new(Settings::from_config(cfg.g1_bridge.as_ref().unwrap()))
    }

    fn state(keys: u16) -> unitree::LowState {
        let mut s = unitree::LowState {
            mode_machine: 5,
            ..unitree::LowState::default()
        };
        s.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0];
        s.imu_state.gyroscope = [0.1, 0.2, 0.3];
        for (i, m) in s.motor_state.iter_mut().enumerate() {
            m.q = i as f32 * 0.01;
            m.dq = -(i as f32);
            m.tau_est = 100.0 + i as f32;
        }
        s.wireless_remote = Remote {
            keys,
            ..Remote::default()
        }
        .encode();
        s.with_crc()
    }

    fn command(seq: u64) -> JointCommand {
        let mut c = JointCommand::new();
        c.mode = CommandMode::DriverPd as u32;
        c.sequence = seq;
        for j in 0..NUM_JOINTS {
            c.q[j] = j as f32 * 0.1;
            c.kp[j] = 50.0;
            c.kd[j] = 2.0;
            c.tau_ff[j] = 0.5;
        }
        c
    }

    #[test]
    fn a_state_maps_slots_to_joints_and_a_bad_crc_is_dropped() {
        let mut b = bridge();
        let f = b.on_low_state(&state(0).to_cdr(), 7 * MS).unwrap();
        assert_eq!(f.state.joint_pos[18], 18.0 * 0.01, "slot 18 → joint 18");
        assert_eq!(
            f.state.joint_pos[19],
            22.0 * 0.01,
            "slot 22 → right shoulder pitch"
        );
        assert_eq!(f.state.joint_vel[22], -25.0);
        assert_eq!(f.state.joint_torque[0], 100.0);
        assert_eq!(f.state.imu_ang_vel, [0.1, 0.2, 0.3]);
        assert_eq!(f.state.timestamp_ns, 7 * MS);
        assert_eq!(b.mode_machine(), 5);
        let mut bad = state(0);
        bad.motor_state[3].q += 1e-3;
        assert_eq!(b.on_low_state(&bad.to_cdr(), 8 * MS), Err(Dropped::Crc));
        assert_eq!(
            b.on_low_state(&[0u8; LOW_STATE_CDR_LEN - 8], 8 * MS),
            Err(Dropped::Malformed)
        );
        let c = b.counters();
        assert_eq!(
            (c.states_in, c.states_forwarded, c.crc_failures, c.malformed),
            (3, 1, 1, 1)
        );
        // A NaN is dropped and counted; a NaN in a wrist (not ours) is not.
        let mut nan = state(0);
        nan.motor_state[0].q = f32::NAN;
        assert_eq!(
            b.on_low_state(&nan.with_crc().to_cdr(), 9 * MS),
            Err(Dropped::NonFinite)
        );
        assert_eq!(b.counters().non_finite_states, 1);
        let mut wrist = state(0);
        wrist.motor_state[20].q = f32::NAN;
        assert!(b.on_low_state(&wrist.with_crc().to_cdr(), 9 * MS).is_ok());
        assert_eq!(b.counters().states_forwarded, 2);
    }

    #[test]
    fn commands_go_to_their_slots_with_the_wrists_held_and_the_crc_set() {
        let mut b = bridge();
        b.on_low_state(&state(0).to_cdr(), 0).unwrap();
        b.on_joint_command(&command(1), MS);
        let cmd = b.tick(2 * MS).expect("state and command are fresh");
        assert!(cmd.crc_ok());
        assert_eq!(cmd.mode_pr, 0);
        assert_eq!(cmd.mode_machine, 5, "echoed");
        assert_eq!(cmd.motor_cmd[22].q, 1.9f32, "joint 19 → slot 22");
        assert_eq!(cmd.motor_cmd[9].kp, 50.0);
        assert_eq!(cmd.motor_cmd[9].tau, 0.5);
        for (k, m) in WRIST_MOTORS.iter().enumerate() {
            assert_eq!(cmd.motor_cmd[*m].q, 0.0);
            assert_eq!(cmd.motor_cmd[*m].mode, 1);
            assert_eq!(cmd.motor_cmd[*m].kp, [4.0, 4.0, 0.0, 4.0, 4.0, 4.0][k]);
        }
        for m in &cmd.motor_cmd[29..] {
            assert_eq!(*m, MotorCmd::default(), "slots 29–34 off");
        }
        // Torque mode: kp and kd zero, the torque through.
        let mut t = command(2);
        t.mode = CommandMode::Torque as u32;
        b.on_joint_command(&t, 3 * MS);
        let cmd = b.tick(3 * MS).unwrap();
        assert_eq!((cmd.motor_cmd[3].kp, cmd.motor_cmd[3].tau), (0.0, 0.5));
        // The runtime's damping damps the wrists too.
        let mut d = command(9);
        d.mode = CommandMode::Damping as u32;
        d.kd = [8.0; NUM_JOINTS];
        b.on_joint_command(&d, 3 * MS);
        let cmd = b.tick(3 * MS).unwrap();
        assert_eq!(cmd, b.damping().with_crc());
        // A NaN command is replaced by damping.
        let mut n = command(3);
        n.q[4] = f32::NAN;
        b.on_joint_command(&n, 4 * MS);
        let cmd = b.tick(4 * MS).unwrap();
        assert_eq!(cmd.motor_cmd[4].kp, 0.0);
        assert_eq!(cmd.motor_cmd[4].kd, 8.0);
        assert_eq!(b.counters().bad_commands, 1);
    }

    #[test]
    fn a_second_lowstate_writer_is_dropped_and_damps_until_a_reset() {
        let mut b = bridge();
        assert!(b.from_robot(7, Some(true)), "the first writer is the robot");
        assert!(b.from_robot(7, Some(true)));
        let t = 10 * MS;
        b.on_low_state(&state(0).to_cdr(), t).unwrap();
        b.on_joint_command(&command(1), t);
        assert_eq!(b.sending(t), Sending::Commands);
        assert!(!b.from_robot(9, Some(true)), "another participant");
        assert_eq!(b.counters().foreign_states, 1);
        assert_eq!(b.sending(t), Sending::Damping);
        b.on_operator(OperatorAction::Reset);
        assert_eq!(b.sending(t), Sending::Commands, "after a reset");
        assert!(b.from_robot(7, Some(true)), "the robot stays the robot");
    }

    #[test]
    fn with_a_named_robot_address_only_a_writer_advertising_it_is_the_robot() {
        let mut b = bridge();
        // Where it is not known yet: no robot, nothing counted.
        assert!(!b.from_robot(9, None));
        assert_eq!(b.counters().foreign_states, 0);
        // Heard first, but not at the robot's address: refused, damping.
        assert!(!b.from_robot(9, Some(false)));
        assert_eq!(b.counters().foreign_states, 1);
        // The robot, heard second, is the robot; the intrusion still latches.
        assert!(b.from_robot(7, Some(true)));
        let t = 10 * MS;
        b.on_low_state(&state(0).to_cdr(), t).unwrap();
        b.on_joint_command(&command(1), t);
        assert_eq!(b.sending(t), Sending::Damping, "latched until a reset");
        b.on_operator(OperatorAction::Reset);
        assert_eq!(b.sending(t), Sending::Commands);
        // A second participant at the same address is still not the robot,
        // nor one whose address is not known yet.
        assert!(!b.from_robot(8, Some(true)));
        assert!(!b.from_robot(6, None));
        assert_eq!(b.counters().foreign_states, 3);
    }

    #[test]
    fn the_watchdog_damps_a_silent_runtime_until_commands_and_a_reset() {
        let mut b = bridge();
        let mut t = 0;
        b.on_low_state(&state(0).to_cdr(), t).unwrap();
        // No runtime yet: damping (no latch).
        assert_eq!(b.sending(t), Sending::Damping);
        b.on_joint_command(&command(1), t);
        assert_eq!(
            b.sending(t),
            Sending::Commands,
            "the first runtime needs no reset"
        );
        // The runtime dies: 50 ms later still commands, then damping.
        for k in 1..=60 {
            t = k * MS;
            b.on_low_state(&state(0).to_cdr(), t).unwrap();
            let s = b.sending(t);
            assert_eq!(
                s,
                if k <= 50 {
                    Sending::Commands
                } else {
                    Sending::Damping
                },
                "{k} ms"
            );
        }
        assert_eq!(b.counters().command_timeouts, 1);
        // A new runtime: commands flow, but the bridge keeps damping until a reset.
        b.on_joint_command(&command(0), t);
        assert_eq!(b.tick(t).unwrap(), b.damping().with_crc());
        // The operator presses the reset button (start) on the remote.
        let f = b
            .on_low_state(&state(Button::Start.mask()).to_cdr(), t)
            .unwrap();
        assert_eq!(f.operator, Some(OperatorAction::Reset));
        assert_eq!(b.sending(t), Sending::Commands);
        // Held, not pressed again: no second command.
        let f = b
            .on_low_state(&state(Button::Start.mask()).to_cdr(), t)
            .unwrap();
        assert_eq!(f.operator, None);
        let f = b
            .on_low_state(&state(Button::Select.mask()).to_cdr(), t)
            .unwrap();
        assert_eq!(f.operator, Some(OperatorAction::Stop));
        let f = b
            .on_low_state(&state(Button::A.mask()).to_cdr(), t)
            .unwrap();
        assert_eq!(f.operator, Some(OperatorAction::Start));
        // A repeated sequence number is not fresh.
        for k in 1..=60 {
            b.on_joint_command(&command(0), t + k * MS);
            b.on_low_state(&state(0).to_cdr(), t + k * MS).unwrap();
        }
        assert_eq!(b.sending(t + 60 * MS), Sending::Damping);
    }

    #[test]
    fn invalid_frames_only_get_damping() {
        let mut b = bridge();
        b.on_low_state(&state(0).to_cdr(), 0).unwrap();
        b.on_joint_command(&command(1), 0);
        let mut nan = state(0);
        nan.motor_state[5].dq = f32::NAN;
        let nan = nan.with_crc().to_cdr();
        for k in 1..=30 {
            b.on_joint_command(&command(1 + k), k * MS);
            assert!(b.on_low_state(&nan, k * MS).is_err());
            let want = if k <= 20 {
                Sending::Commands
            } else {
                Sending::Damping
            };
            assert_eq!(b.sending(k * MS), want, "{k} ms");
        }
        assert_eq!(b.tick(30 * MS).unwrap(), b.damping().with_crc());
        // Valid frames again: the runtime's commands (it damps and needs its own reset).
        b.on_low_state(&state(0).to_cdr(), 31 * MS).unwrap();
        assert_eq!(b.sending(31 * MS), Sending::Commands);
    }

    #[test]
    fn no_state_no_command() {
        let mut b = bridge();
        b.on_joint_command(&command(1), 0);
        assert_eq!(b.tick(0), None, "no robot yet");
        b.on_low_state(&state(0).to_cdr(), 0).unwrap();
        assert!(b.tick(MS).is_some());
        assert!(b.tick(20 * MS).is_some());
        assert_eq!(b.tick(21 * MS), None, "the robot went silent 21 ms ago");
        assert_eq!(b.counters().silent_ticks, 2);
    }
}
