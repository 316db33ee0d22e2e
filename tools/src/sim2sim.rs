//! Sim-to-sim: one kick through the runtime's own controller
//! ([`bk_runtime::Controller`], the code `bk-runtime` runs every tick), in
//! lock-step with a simulated G1 — ours (rapier, [`crate::sim::SimG1`]) or
//! MuJoCo (ASAP's G1 MJCF, the trainer's embedded MuJoCo script in its `live`
//! mode over a pipe) —
//! started as `bk-demo` starts it: the robot on a gantry through the soft start
//! and hold, set down on both feet when the runtime runs the policy, the
//! ball put where training puts it relative to the pelvis. Both engines get the
//! same driver commands every 5 ms and apply the same actuator law (explicit PD,
//! the motors' envelope, armature and friction); they differ in their
//! integrators and contacts (rapier: stiff soles, our calibrated foot–ball
//! impact model; MuJoCo: its soft contacts, the ball a free sphere).

use crate::sim::{SimG1, SimSetup, set_down};
use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML};
use bk_runtime::{Controller, ControllerConfig, FrozenPolicy, TickInputs};
use bk_shared::ipc::{BallState, CommandMode, JointCommand, LowState, RuntimeMode};
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_shared::rotation::{Quat, point_in_base, velocity_in_base};
use bk_trainer::ball::calibration::ContactPreset;
use bk_trainer::model::Model;
use bk_trainer::sim::{BallSetup, Foot, WorldConfig, env::flight_of};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum Sim2SimError {
    /// The policy file.
    #[error(transparent)]
    Policy(#[from] bk_runtime::policy::PolicyLoadError),
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The MuJoCo process.
    #[error("MuJoCo (python3 with the `mujoco` package, `pip install mujoco==4.0.1`): {0}")]
    Mujoco(String),
    /// The MuJoCo model of the G1 is not at the path given.
    #[error("--mjcf {path}: {source} ({})", bk_trainer::sim::mujoco::MJCF_SOURCES)]
    Mjcf {
        /// The path given.
        path: PathBuf,
        /// Why it cannot be read.
        source: std::io::Error,
    },
}

/// The MuJoCo model `mjcf` made absolute, or [`Sim2SimError::Mjcf`] naming it
/// and where to get one; checked before any other process starts.
pub fn find_mjcf(mjcf: &Path) -> Result<PathBuf, Sim2SimError> {
    std::fs::canonicalize(mjcf)
        .and_then(|p| std::fs::File::open(&p).map(|_| p))
        .map_err(|source| Sim2SimError::Mjcf {
            path: mjcf.to_path_buf(),
            source,
        })
}

/// What a plant reports after each tick.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Simulated time, s.
    #[serde(default)]
    pub t: f64,
    /// Joint angles (joint-table order), rad.
    pub q: Vec<f64>,
    /// Joint speeds, rad/s.
    pub dq: Vec<f64>,
    /// Torques applied, N·m.
    pub tau: Vec<f64>,
    /// Pelvis position, m.
    pub base_position: [f64; 3],
    /// Pelvis orientation (w, x, y, z).
    pub base_quat: [f64; 4],
    /// Pelvis velocity (world), m/s.
    pub base_velocity: [f64; 3],
    /// Pelvis angular velocity in the pelvis frame (the IMU's gyro), rad/s.
    pub gyro: [f64; 3],
    /// Specific force in the pelvis frame (the IMU's accelerometer), m/s².
    pub accel: [f64; 3],
    /// Ball centre (world), m.
    pub ball_position: [f64; 3],
    /// Ball velocity (world), m/s.
    pub ball_velocity: [f64; 3],
    /// Ball angular velocity (world), rad/s.
    pub ball_spin: [f64; 3],
    /// The first foot–ball contact, if any.
    pub first_contact: Option<FirstContact>,
}

/// The first foot–ball contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstContact {
    /// `left` or `right`.
    pub foot: String,
    /// The foot's velocity then (world), m/s.
    pub foot_velocity: [f64; 3],
}

/// A simulated G1 one tick at a time.
pub trait Plant {
    /// Its name.
    fn name(&self) -> String;
    /// The state now.
    fn state(&self) -> PlantState;
    /// Applies `c` for one 5 ms tick.
    fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError>;
    /// Lets go of the gantry: the robot, at rest in its joint angles, set down
    /// on both feet, the ball at `ball_from_pelvis` (x, y) from the pelvis.
    fn release(&mut self, ball_from_pelvis: [f64; 2]) -> Result<(), Sim2SimError>;
}

/// Our rapier G1 ([`SimG1`], as `bk-sim --gantry` runs it).
pub struct Rapier {
    sim: SimG1,
}

impl Rapier {
    /// On the gantry, the ball in front of it.
    pub fn new() -> Rapier {
        Rapier::with_physics(None, None, ContactPreset::Legacy)
    }

    /// As [`Rapier::new`], with the ground contact's natural frequency (Hz)
    /// and the solver's iterations set where given (to compare rapier's soft
    /// contacts with MuJoCo's), and the foot–ball contact set `contact`.
    pub fn with_physics(
        ground_contact_hz: Option<f32>,
        solver_iterations: Option<usize>,
        contact: ContactPreset,
    ) -> Rapier {
        // The ball where training puts it relative to the pelvis (as bk-demo
        // starts bk-sim), from the start: not under the robot.
        let n = bk_trainer::learning::imitation::default_task().ball_nominal;
        Rapier {
            sim: SimG1::new(&SimSetup {
                gantry: true,
                ball_from_pelvis: Some([n.x as f32, n.y as f32]),
                ground_contact_hz,
                solver_iterations,
                contact,
                ..SimSetup::default()
            }),
        }
    }
}

impl Default for Rapier {
    fn default() -> Self {
        Self::new()
    }
}

fn v3(v: rapier3d::glamx::Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

impl Plant for Rapier {
    fn name(&self) -> String {
        "rapier3d 0.36".into()
    }

    fn state(&self) -> PlantState {
        let w = &self.sim.world;
        let b = w.base_pose();
        let (v, _) = w.base_velocity();
        let low = self.sim.low_state(0, 0);
        let mut s = PlantState {
            t: w.steps as f64 * crate::sim::DT,
            q: w.joint_positions().iter().map(|x| *x as f64).collect(),
            dq: w.joint_velocities().iter().map(|x| *x as f64).collect(),
            tau: w.applied_torques().iter().map(|x| *x as f64).collect(),
            base_position: v3(b.translation),
            base_quat: [
                b.rotation.w as f64,
                b.rotation.x as f64,
                b.rotation.y as f64,
                b.rotation.z as f64,
            ],
            base_velocity: v3(v),
            gyro: low.imu_ang_vel.map(f64::from),
            accel: low.imu_accel.map(f64::from),
            ..PlantState::default()
        };
        if let Some(ball) = w.ball.as_ref() {
            let body = &w.world.bodies[ball.handle];
            s.ball_position = v3(body.translation());
            s.ball_velocity = v3(body.linvel());
            s.ball_spin = v3(body.angvel());
            s.first_contact = ball.impacts.first().map(|i| FirstContact {
                foot: if i.foot == Foot::Right {
                    "right"
                } else {
                    "left"
                }
                .into(),
                foot_velocity: i.foot_velocity.into(),
            });
        }
        s
    }

    fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError> {
        self.sim.apply(c);
        self.sim.step();
        Ok(())
    }

    fn release(&mut self, ball_from_pelvis: [f64; 2]) -> Result<(), Sim2SimError> {
        self.sim
            .set_ball_from_pelvis([ball_from_pelvis[0] as f32, ball_from_pelvis[1] as f32]);
        self.sim.release();
        Ok(())
    }
}

/// MuJoCo on ASAP's G1 MJCF, as a child process.
pub struct Mujoco {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    state: PlantState,
    dir: PathBuf,
    model: Model,
    cfg: WorldConfig,
}

#[derive(Serialize)]
struct Init<'a> {
    mjcf: &'a Path,
    drives: Vec<bk_trainer::sim::mujoco::DriveSpec>,
    sole_half_extents: [f32; 3],
    sole_center: [f32; 3],
    ground_friction: f32,
    physics_dt: f64,
    tick_dt: f64,
    base_position: [f64; 3],
    base_quat: [f64; 4],
    q0: Vec<f64>,
    ball: InitBall,
}

#[derive(Serialize)]
struct InitBall {
    radius: f64,
    mass: f64,
    inertia_factor: f64,
    friction: f64,
    solref: [f64; 2],
}

impl Mujoco {
    /// Starts MuJoCo on `mjcf` with the robot on the gantry in the default pose.
    pub fn new(mjcf: &Path) -> Result<Mujoco, Sim2SimError> {
        Mujoco::with_contact(mjcf, ContactPreset::Legacy)
    }

    /// As [`Mujoco::new`], the ball's friction from the contact set `contact`
    /// (MuJoCo resolves the foot–ball contact itself).
    pub fn with_contact(mjcf: &Path, contact: ContactPreset) -> Result<Mujoco, Sim2SimError> {
        Mujoco::with_options(mjcf, contact, None)
    }

    /// As [`Mujoco::with_contact`], with fields of MuJoCo's `mjOption` set
    /// from the JSON object `options` (e.g. `{"noslip_iterations": 10}`;
    /// `None`: those of the environment's `BK_MUJOCO_OPT`, if any).
    pub fn with_options(
        mjcf: &Path,
        contact: ContactPreset,
        options: Option<&str>,
    ) -> Result<Mujoco, Sim2SimError> {
        let mjcf = find_mjcf(mjcf)?;
        let dir = bk_trainer::sim::mujoco::private_dir("bk-sim2sim");
        std::fs::create_dir_all(&dir).map_err(|source| Sim2SimError::Io {
            path: dir.clone(),
            source,
        })?;
        let script = dir.join("g1_mujoco.py");
        std::fs::write(&script, bk_trainer::sim::mujoco::SCRIPT).map_err(|source| {
            Sim2SimError::Io {
                path: script.clone(),
                source,
            }
        })?;
        let mut command = Command::new("python3");
        if let Some(o) = options {
            command.env("BK_MUJOCO_OPT", o);
        }
        let mut child = command
            .arg(&script)
            .arg("live")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| Sim2SimError::Mujoco(format!("python3: {e}")))?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = BufReader::new(child.stdout.take().expect("piped"));
        let cfg = WorldConfig::default();
        let ball = contact.ball_setup();
        let init = Init {
            mjcf: &mjcf,
            drives: bk_trainer::sim::mujoco::drive_specs(&cfg),
            sole_half_extents: cfg.sole_half_extents,
            sole_center: cfg.sole_center,
            ground_friction: cfg.ground_friction,
            physics_dt: 0.001,
            tick_dt: crate::sim::DT,
            // Where the gantry weld holds the pelvis: the MJCF's standing
            // height lifted as bk-sim's gantry lifts it (feet hanging free).
            base_position: [0.0, 0.0, 0.793 + crate::sim::GANTRY_HOIST_M as f64],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            q0: bk_shared::joints::DEFAULT_POSE
                .iter()
                .map(|x| *x as f64)
                .collect(),
            ball: InitBall {
                radius: ball.ball.radius,
                mass: ball.ball.mass,
                inertia_factor: ball.ball.inertia_factor,
                friction: ball.contact.friction,
                // A lively ball: 5 ms time constant, damping ratio 0.1 (MuJoCo's
                // default 0.02 / 1 makes it a bean bag).
                solref: [0.005, 0.1],
            },
        };
        let mut m = Mujoco {
            child,
            stdin,
            stdout,
            state: PlantState::default(),
            dir,
            model: Model::builtin_g1(),
            cfg,
        };
        m.request(&serde_json::json!({ "init": init }))?;
        Ok(m)
    }

    /// Sends a JSON request line and reads the state it answers.
    fn request(&mut self, req: &serde_json::Value) -> Result<(), Sim2SimError> {
        let e = |e: std::io::Error| Sim2SimError::Mujoco(e.to_string());
        writeln!(self.stdin, "{req}").map_err(e)?;
        self.read_state()
    }

    /// Reads the binary state the script answers (its `G1.state`).
    fn read_state(&mut self) -> Result<(), Sim2SimError> {
        let e = |e: std::io::Error| {
            Sim2SimError::Mujoco(if e.kind() == std::io::ErrorKind::UnexpectedEof {
                "the MuJoCo process ended (its error is above)".into()
            } else {
                e.to_string()
            })
        };
        self.stdin.flush().map_err(e)?;
        let mut raw = [0u8; STATE_LEN * 8];
        std::io::Read::read_exact(&mut self.stdout, &mut raw).map_err(e)?;
        let v: [f64; STATE_LEN] = std::array::from_fn(|k| {
            f64::from_le_bytes(raw[8 * k..8 * k + 8].try_into().expect("8 bytes"))
        });
        self.state = PlantState::from_mujoco(&v);
        Ok(())
    }
}

/// The MuJoCo script's state record, f64s (its `G1.state` gives the layout).
const STATE_LEN: usize = 100;

impl PlantState {
    fn from_mujoco(v: &[f64; STATE_LEN]) -> PlantState {
        let n = NUM_JOINTS;
        let v3 = |k: usize| [v[k], v[k + 1], v[k + 2]];
        let b = 1 + 3 * n;
        let c = b + 25;
        PlantState {
            t: v[0],
            q: v[1..1 + n].to_vec(),
            dq: v[1 + n..1 + 2 * n].to_vec(),
            tau: v[1 + 2 * n..b].to_vec(),
            base_position: v3(b),
            base_quat: [v[b + 3], v[b + 4], v[b + 5], v[b + 6]],
            base_velocity: v3(b + 7),
            gyro: v3(b + 10),
            accel: v3(b + 13),
            ball_position: v3(b + 16),
            ball_velocity: v3(b + 19),
            ball_spin: v3(b + 22),
            first_contact: (v[c] != 0.0).then(|| FirstContact {
                foot: if v[c] == 1.0 { "left" } else { "right" }.into(),
                foot_velocity: v3(c + 2),
            }),
        }
    }
}

impl Drop for Mujoco {
    fn drop(&mut self) {
        let _ = writeln!(self.stdin, "{{\"quit\": {{}}}}");
        let _ = self.stdin.flush();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

impl Plant for Mujoco {
    fn name(&self) -> String {
        "MuJoCo 4.0.1".into()
    }

    fn state(&self) -> PlantState {
        self.state.clone()
    }

    fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError> {
        let zero = [0.0f32; NUM_JOINTS];
        let q = self.state.q.iter().map(|x| *x as f32).collect::<Vec<_>>();
        // The driver modes, as the rapier driver applies them.
        let (tq, dq, kp, kd, tau): DriverFields = match CommandMode::from_code(c.mode) {
            Some(CommandMode::DriverPd) => (c.q.to_vec(), c.dq, c.kp, c.kd, c.tau_ff),
            Some(CommandMode::Damping) => (q, zero, zero, c.kd, zero),
            Some(CommandMode::Torque) => (q, zero, zero, zero, c.tau_ff),
            Some(CommandMode::Passive) | None => (q, zero, zero, zero, zero),
        };
        let tq: Vec<f32> = tq
            .iter()
            .enumerate()
            .map(|(t, v)| JOINTS[t].clamp_position(*v))
            .collect();
        // `step`, then q, dq, kp, kd, τ_ff as little-endian f64 (the script's `live`).
        let mut msg = Vec::with_capacity(5 + 5 * NUM_JOINTS * 8);
        msg.extend_from_slice(b"step\n");
        for field in [&tq[..], &dq[..], &kp[..], &kd[..], &tau[..]] {
            for x in field {
                msg.extend_from_slice(&(*x as f64).to_le_bytes());
            }
        }
        self.stdin
            .write_all(&msg)
            .map_err(|e| Sim2SimError::Mujoco(e.to_string()))?;
        self.read_state()
    }

    fn release(&mut self, ball_from_pelvis: [f64; 2]) -> Result<(), Sim2SimError> {
        let q: [f64; NUM_JOINTS] = std::array::from_fn(|t| self.state.q[t]);
        let w = set_down(&self.model, &self.cfg, &q);
        let b = w.base_pose();
        let r = BallSetup::default().ball.radius;
        let ball = [
            b.translation.x as f64 + ball_from_pelvis[0],
            b.translation.y as f64 + ball_from_pelvis[1],
            r,
        ];
        self.request(&serde_json::json!({ "release": {
            "base_position": [b.translation.x, b.translation.y, b.translation.z],
            "base_quat": [b.rotation.w, b.rotation.x, b.rotation.y, b.rotation.z],
            "q": q.to_vec(),
            "ball": ball,
        }}))
    }
}

/// A command's fields as the driver applies them: q, dq, kp, kd, τ_ff.
type DriverFields = (
    Vec<f32>,
    [f32; NUM_JOINTS],
    [f32; NUM_JOINTS],
    [f32; NUM_JOINTS],
    [f32; NUM_JOINTS],
);

/// One kick's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sim2SimReport {
    /// The engine.
    pub engine: String,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks in `Running` (the policy).
    pub running_ticks: u64,
    /// Whether the runtime faulted (entered `Damping`), and its fault flags.
    pub faults: u32,
    /// Seconds after release of the first fault, if any.
    pub fault_after_s: Option<f64>,
    /// What damped the runtime, in words (`bk_shared::ipc::fault::Trip`):
    /// the fault, the joint or sensor, the value and the limit.
    pub damped_by: Option<String>,
    /// Lowest pelvis height after release, m.
    pub min_pelvis_height: f64,
    /// Pelvis height and tilt (rad) at the end.
    pub final_pelvis: (f64, f64),
    /// Standing at the end (pelvis above 0.6 m, tilt under 0.5 rad).
    pub standing: bool,
    /// The first foot on the ball (`right`, `left`, `none`).
    pub first_foot: String,
    /// The kicking foot's speed at the first contact, m/s.
    pub foot_speed: f64,
    /// The ball's velocity after the contact (world), m/s.
    pub ball_velocity: [f64; 3],
    /// Its spin then (world), rad/s.
    pub ball_spin: [f64; 3],
    /// Bow and heading change of its flight (our flight model), m and degrees.
    pub bow_m: f64,
    /// Heading change, degrees.
    pub heading_change_deg: f64,
    /// The flight before the first landing alone (our flight model; `None`:
    /// launched along the ground, or no kick).
    #[serde(default)]
    pub carry: Option<bk_trainer::ball::flight::Carry>,
    /// Per joint (joint-table order): peak |q̇| after release, rad/s.
    pub peak_joint_speed: Vec<f64>,
    /// RMS of command − measured angle while running, rad.
    pub tracking_rms: f64,
    /// The largest |command − measured| while running, rad.
    pub tracking_max: f64,
    /// The largest |command − measured| on the last tick of the soft start or
    /// hold, rad: how
    /// far the pose handed to the policy at the release is from the reference
    /// pose it was trained to start from.
    pub hold_gap: f64,
    /// Per tick after the release: seconds since the release, pelvis height
    /// (m) and tilt (rad), for [`plot_pelvis`] (not in the JSON).
    #[serde(skip)]
    pub pelvis: Vec<[f64; 3]>,
    /// Per tick after the release: seconds since the release, the support
    /// (left) ankle's pitch torque (N·m) and how far the pelvis is ahead of
    /// that foot (m, world x): what holds the robot up on one leg, for
    /// [`plot_pelvis`] (not in the JSON).
    #[serde(skip)]
    pub support: Vec<[f64; 3]>,
}

/// The state as the robot's sensors report it.
pub fn low_state(s: &PlantState, tick: u64, now_ns: u64) -> LowState {
    let mut l = LowState::new();
    l.sequence = tick;
    l.timestamp_ns = now_ns;
    for t in 0..NUM_JOINTS {
        l.joint_pos[t] = s.q[t] as f32;
        l.joint_vel[t] = s.dq[t] as f32;
        l.joint_torque[t] = s.tau.get(t).copied().unwrap_or(0.0) as f32;
    }
    l.imu_quat = s.base_quat.map(|x| x as f32);
    l.imu_ang_vel = s.gyro.map(|x| x as f32);
    l.imu_accel = s.accel.map(|x| x as f32);
    l
}

/// The ball as perception reports it: in the base frame.
pub fn ball_state(s: &PlantState, tick: u64, now_ns: u64) -> BallState {
    let mut b = BallState::new();
    b.sequence = tick;
    b.timestamp_ns = now_ns;
    b.valid = 1;
    let [w, x, y, z] = s.base_quat.map(|v| v as f32);
    let rot = Quat { w, x, y, z };
    let bp = s.base_position.map(|v| v as f32);
    let p = s.ball_position.map(|v| v as f32);
    // The base's angular velocity in the world frame.
    let omega = rot.rotate(s.gyro.map(|v| v as f32));
    b.position = point_in_base(bp, rot, p);
    b.velocity = velocity_in_base(
        bp,
        rot,
        s.base_velocity.map(|v| v as f32),
        omega,
        p,
        s.ball_velocity.map(|v| v as f32),
    );
    b
}

/// A kick's figures, accumulated tick by tick from the runtime's mode, its
/// command and the plant's state: one way for the in-process run ([`run`])
/// and for a plant behind the robot's DDS interface ([`crate::dds_g1`]).
pub struct KickObserver {
    report: Sim2SimReport,
    released: Option<u64>,
    sq: f64,
    n: u64,
    contact_tick: Option<u64>,
    task: std::sync::Arc<bk_trainer::sim::KickTask>,
}

impl KickObserver {
    /// Nothing observed yet, for a run of `ticks` ticks on `engine` of a
    /// policy trained on `task` (where the ball goes, which way the kick aims:
    /// [`bk_trainer::learning::imitation::task_for_policy`]).
    pub fn new(
        engine: String,
        ticks: u64,
        task: std::sync::Arc<bk_trainer::sim::KickTask>,
    ) -> KickObserver {
        KickObserver {
            report: Sim2SimReport {
                engine,
                ticks,
                running_ticks: 0,
                faults: 0,
                fault_after_s: None,
                damped_by: None,
                min_pelvis_height: f64::INFINITY,
                final_pelvis: (0.0, 0.0),
                standing: false,
                first_foot: "none".into(),
                foot_speed: 0.0,
                ball_velocity: [0.0; 3],
                ball_spin: [0.0; 3],
                bow_m: 0.0,
                heading_change_deg: 0.0,
                carry: None,
                peak_joint_speed: vec![0.0; NUM_JOINTS],
                tracking_rms: 0.0,
                tracking_max: 0.0,
                hold_gap: 0.0,
                pelvis: Vec::new(),
                support: Vec::new(),
            },
            released: None,
            sq: 0.0,
            n: 0,
            contact_tick: None,
            task,
        }
    }

    /// Where training puts the ball relative to the pelvis (x, y), m.
    pub fn ball_from_pelvis(&self) -> [f64; 2] {
        [self.task.ball_nominal.x, self.task.ball_nominal.y]
    }

    /// The gantry let go at `tick`.
    pub fn release(&mut self, tick: u64) {
        self.released = Some(tick);
    }

    /// Whether the gantry has let go.
    pub fn released(&self) -> bool {
        self.released.is_some()
    }

    /// The tick at which the gantry let go, once it has.
    pub fn released_at(&self) -> Option<u64> {
        self.released
    }

    /// The runtime's mode and faults and the command it sent at `tick`, with
    /// the plant's state before the step.
    pub fn command(
        &mut self,
        tick: u64,
        mode: u32,
        flags: u32,
        cmd: &JointCommand,
        s: &PlantState,
    ) {
        let r = &mut self.report;
        if mode == RuntimeMode::Hold as u32 || mode == RuntimeMode::SoftStart as u32 {
            r.hold_gap = (0..NUM_JOINTS)
                .map(|t| (cmd.q[t] as f64 - s.q[t]).abs())
                .fold(0.0, f64::max);
        }
        if mode == RuntimeMode::Running as u32 {
            r.running_ticks += 1;
            for t in 0..NUM_JOINTS {
                let e = (cmd.q[t] as f64 - s.q[t]).abs();
                self.sq += e * e;
                self.n += 1;
                r.tracking_max = r.tracking_max.max(e);
            }
        }
        if let Some(rel) = self.released {
            if flags != 0 && r.faults == 0 {
                r.fault_after_s = Some(tick.saturating_sub(rel) as f64 * 0.005);
            }
            r.faults |= flags;
        }
    }

    /// The plant's state after the step of `tick`.
    pub fn stepped(&mut self, tick: u64, s: &PlantState) {
        let r = &mut self.report;
        if let Some(at) = self.released {
            r.pelvis.push([
                (tick - at) as f64 * crate::sim::DT,
                s.base_position[2],
                bk_trainer::sim::mujoco::tilt(&s.base_quat),
            ]);
            r.min_pelvis_height = r.min_pelvis_height.min(s.base_position[2]);
            for t in 0..NUM_JOINTS {
                r.peak_joint_speed[t] = r.peak_joint_speed[t].max(s.dq[t].abs());
            }
        }
        if let Some(fc) = &s.first_contact
            && self.contact_tick.is_none()
        {
            self.contact_tick = Some(tick);
            r.first_foot = fc.foot.clone();
            r.foot_speed = Vector3::from(fc.foot_velocity).norm();
        }
        // The ball's launch: 20 ms after the first contact (past MuJoCo's
        // soft contact; our impact model resolves in one step).
        if self.contact_tick.is_some_and(|k| tick == k + 4) {
            r.ball_velocity = s.ball_velocity;
            r.ball_spin = s.ball_spin;
            let f = flight_of(
                &BallSetup::default(),
                &self.task.kick_direction,
                s.ball_position[2],
                &Vector3::from(s.ball_velocity),
                &Vector3::from(s.ball_spin),
                20.0,
            );
            r.bow_m = f.bow_m;
            r.heading_change_deg = f.heading_change_deg;
            r.carry = f.carry;
        }
    }

    /// The figures, with the plant's last state.
    pub fn finish(mut self, s: &PlantState, ticks: u64) -> Sim2SimReport {
        let tilt = bk_trainer::sim::mujoco::tilt(&s.base_quat);
        self.report.ticks = ticks;
        self.report.final_pelvis = (s.base_position[2], tilt);
        self.report.standing = s.base_position[2] > 0.6 && tilt < 0.5;
        if self.n > 0 {
            self.report.tracking_rms = (self.sq / self.n as f64).sqrt();
        }
        self.report
    }
}

/// MuJoCo settings a policy's stand is checked under (`bk-sim2sim
/// --mujoco-sweep`): the default, then one change each to the friction
/// solver, the cone, the contacts' stiffness and the integrator. Fields of
/// `mjOption` as JSON (`BK_MUJOCO_OPT`); `o_solref` applies to every contact
/// with the override flag (`enableflags` 1), MuJoCo's default time constant
/// being 0.02 s.
pub const MUJOCO_SWEEP: [(&str, &str); 7] = [
    ("default", "{}"),
    ("no-slip 10", r#"{"noslip_iterations": 10}"#),
    ("elliptic, impratio 10", r#"{"cone": 1, "impratio": 10}"#),
    (
        "contacts 0.005 s",
        r#"{"o_solref": [0.005, 1.0], "enableflags": 1}"#,
    ),
    (
        "contacts 0.01 s",
        r#"{"o_solref": [0.01, 1.0], "enableflags": 1}"#,
    ),
    (
        "contacts 0.03 s",
        r#"{"o_solref": [0.03, 1.0], "enableflags": 1}"#,
    ),
    ("implicitfast", r#"{"integrator": 3}"#),
];

impl Sim2SimReport {
    /// Standing at the end with no runtime fault on the way.
    pub fn stays_up(&self) -> bool {
        self.standing && self.faults == 0
    }
}

/// Runs `policy` in MuJoCo once per setting of [`MUJOCO_SWEEP`] (`cfg`'s
/// controller, `ticks` ticks): each setting's name and report.
pub fn mujoco_sweep(
    mjcf: &Path,
    contact: ContactPreset,
    policy: &Path,
    ticks: u64,
    cfg: &DeploymentConfig,
) -> Result<Vec<(&'static str, Sim2SimReport)>, Sim2SimError> {
    MUJOCO_SWEEP
        .iter()
        .map(|&(name, options)| {
            let mut plant = Mujoco::with_options(mjcf, contact, Some(options))?;
            Ok((name, run_with(&mut plant, policy, ticks, cfg)?))
        })
        .collect()
}

/// One `--mujoco-sweep` line: the setting, whether the robot stays up with
/// no fault (else the first fault and when), the first foot, bow and heading.
pub fn sweep_line(setting: &str, r: &Sim2SimReport) -> String {
    let up = if r.stays_up() {
        "stays up".to_string()
    } else {
        match r.fault_after_s {
            Some(t) => format!("down: fault 0x{:x} at {t:.2} s", r.faults),
            None => "down".to_string(),
        }
    };
    format!(
        "  {setting:<22} {up:<28} first foot {}, bow {:.3} m, heading change {:.1} deg",
        if r.first_foot.is_empty() {
            "none"
        } else {
            &r.first_foot
        },
        r.bow_m,
        r.heading_change_deg
    )
}

/// Where the engines part, after the release, one line per engine (its first
/// fault named in the legend), three panels: the pelvis's height and tilt;
/// the support (left) ankle's pitch torque; how far the pelvis is ahead of
/// that foot.
pub fn plot_pelvis(
    reports: &[Sim2SimReport],
    policy: &Path,
    png: &Path,
) -> Result<(), bk_trainer::report::plot::PlotError> {
    use bk_trainer::report::plot::{Figure, Series, Style, write_panels};
    let mut pelvis = Figure::new(
        "Pelvis height and tilt",
        "time after release (s)",
        "pelvis height (m) / tilt (rad)",
    )
    .mark(0.6, "standing: height > 0.6 m")
    .mark(0.5, "standing: tilt < 0.5 rad");
    let mut ankle = Figure::new(
        "Support (left) ankle pitch torque: what holds the lean",
        "time after release (s)",
        "torque (N·m)",
    );
    let mut ahead = Figure::new(
        "Pelvis ahead of the support (left) foot, world x",
        "time after release (s)",
        "pelvis x − left foot x (m)",
    );
    for (i, r) in reports.iter().enumerate() {
        let fault = match r.fault_after_s {
            Some(t) => format!(", fault 0x{:x} at {t:.2} s", r.faults),
            None => String::new(),
        };
        let height = r.pelvis.iter().map(|p| (p[0], p[1])).collect();
        let tilt = r.pelvis.iter().map(|p| (p[0], p[2].min(1.5))).collect();
        pelvis = pelvis
            .with(Series::new(
                format!("{} height{fault}", r.engine),
                height,
                Style::Line,
                2 * i,
            ))
            .with(Series::new(
                format!("{} tilt (capped at 1.5)", r.engine),
                tilt,
                Style::Line,
                2 * i + 1,
            ));
        // Until the first fault: past it the runtime damps and the robot falls.
        let until = r.fault_after_s.unwrap_or(f64::INFINITY);
        let upright = |k: usize| {
            r.support
                .iter()
                .filter(|p| p[0] <= until && p[k].is_finite())
                .map(|p| (p[0], p[k]))
                .collect()
        };
        ankle = ankle.with(Series::new(
            format!("{}{fault}", r.engine),
            upright(1),
            Style::Line,
            2 * i,
        ));
        ahead = ahead.with(Series::new(
            format!("{}{fault}", r.engine),
            upright(2),
            Style::Line,
            2 * i,
        ));
    }
    write_panels(
        &format!(
            "Sim-to-sim after the gantry's release: {}",
            policy.display()
        ),
        "bk-sim2sim: the runtime's controller in lock-step with each engine; gantry start, 200 Hz ticks; lower panels to the first fault",
        &[pelvis, ankle, ahead],
        1000,
        330,
        png,
    )
}

/// Runs `policy` through the runtime's controller (the simulated deployment's
/// configuration, `g1-sim.toml`) against `plant` for `ticks` ticks.
pub fn run(
    plant: &mut dyn Plant,
    policy: &Path,
    ticks: u64,
) -> Result<Sim2SimReport, Sim2SimError> {
    let cfg =
        DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").expect("the embedded config is valid");
    run_with(plant, policy, ticks, &cfg)
}

/// As [`run`] with the controller set up from `cfg` (its `[control]` and
/// `[safety]` sections: rates, soft start, target slew limit, limits).
pub fn run_with(
    plant: &mut dyn Plant,
    policy: &Path,
    ticks: u64,
    cfg: &DeploymentConfig,
) -> Result<Sim2SimReport, Sim2SimError> {
    run_traced(plant, policy, ticks, cfg, None)
}

/// The header of [`run_traced`]'s CSV: per tick the runtime's mode and fault
/// flags, the pelvis (height, tilt from upright, velocity), then per joint the
/// commanded angle, the measured angle and the applied torque.
pub fn trace_header() -> String {
    let mut h = String::from(
        "tick,t_s,mode,faults,pelvis_z_m,tilt_rad,vx_mps,vy_mps,vz_mps,pelvis_x_m,pelvis_y_m",
    );
    for foot in ["left", "right"] {
        for c in ["x_m", "y_m", "z_m", "pitch_rad", "roll_rad"] {
            h.push_str(&format!(",{foot}_foot_{c}"));
        }
    }
    for prefix in ["cmd_q", "q", "tau"] {
        for j in bk_shared::joints::JOINTS.iter() {
            h.push_str(&format!(",{prefix}_{}", j.name));
        }
    }
    h
}

/// As [`run_with`], writing one CSV row per tick to `trace` (header
/// [`trace_header`]): where two engines part, tick by tick.
pub fn run_traced(
    plant: &mut dyn Plant,
    policy_path: &Path,
    ticks: u64,
    cfg: &DeploymentConfig,
    mut trace: Option<(&Path, &mut dyn std::io::Write)>,
) -> Result<Sim2SimReport, Sim2SimError> {
    let policy = FrozenPolicy::load(policy_path)?;
    let task = bk_trainer::learning::imitation::task_for_policy(
        &std::fs::read(policy_path).unwrap_or_default(),
        ContactPreset::Legacy,
    );
    let mut c = Controller::new(ControllerConfig::from_deployment(cfg), policy);
    let mut obs = KickObserver::new(plant.name(), ticks, task);
    let dt_ns = 5_000_000u64;
    let model = Model::builtin_g1();
    let mut support = Vec::new();
    let left_ankle_pitch = JOINTS
        .iter()
        .position(|j| j.name == "left_ankle_pitch_joint")
        .expect("the G1 has a left ankle");
    for tick in 1..=ticks {
        let s = plant.state();
        let now = tick * dt_ns;
        let (cmd, st) = c.tick(&TickInputs {
            now_ns: now,
            low_state: Some(low_state(&s, tick, now)),
            ball_state: Some(ball_state(&s, tick, now)),
            operator: None,
            many_sources: 0,
        });
        let cmd = *cmd;
        let (mode, flags) = (st.mode, st.fault_flags);
        if !obs.released() && mode == RuntimeMode::Running as u32 {
            plant.release(obs.ball_from_pelvis())?;
            obs.release(tick);
        }
        obs.command(tick, mode, flags, &cmd, &plant.state());
        plant.step(&cmd)?;
        let after = plant.state();
        obs.stepped(tick, &after);
        let released_at = obs.released_at();
        let foot_poses = (released_at.is_some() || trace.is_some()).then(|| feet(&model, &after));
        if let (Some(at), Some(f)) = (released_at, &foot_poses) {
            support.push([
                (tick - at) as f64 * crate::sim::DT,
                after.tau.get(left_ankle_pitch).copied().unwrap_or(f64::NAN),
                after.base_position[0] - f[0][0],
            ]);
        }
        if let Some((path, w)) = trace.as_mut() {
            let mut row = format!(
                "{tick},{:.4},{mode},{flags},{:.4},{:.4},{:.4},{:.4},{:.4}",
                after.t,
                after.base_position[2],
                bk_trainer::sim::mujoco::tilt(&after.base_quat),
                after.base_velocity[0],
                after.base_velocity[1],
                after.base_velocity[2]
            );
            row.push_str(&format!(
                ",{:.4},{:.4}",
                after.base_position[0], after.base_position[1]
            ));
            for foot in foot_poses.unwrap_or_else(|| feet(&model, &after)) {
                for x in foot {
                    row.push_str(&format!(",{x:.4}"));
                }
            }
            for q in &cmd.q {
                row.push_str(&format!(",{q:.4}"));
            }
            for x in after.q.iter().chain(&after.tau) {
                row.push_str(&format!(",{x:.4}"));
            }
            writeln!(w, "{row}").map_err(|source| Sim2SimError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        }
    }
    let mut report = obs.finish(&plant.state(), ticks);
    report.support = support;
    report.damped_by = c.trip().is_some().then(|| c.trip().to_string());
    Ok(report)
}

/// Each foot's (ankle roll link's) world position and its pitch and roll
/// (rad), by forward kinematics of the built-in model from a plant's base
/// pose and joint angles: left, then right.
fn feet(model: &Model, s: &PlantState) -> [[f64; 5]; 2] {
    let base = bk_trainer::model::isometry_wxyz(s.base_position, s.base_quat);
    let Some(qm) = <[f64; NUM_JOINTS]>::try_from(s.q.as_slice())
        .ok()
        .and_then(|table| model.q_from_table(&table))
    else {
        return [[f64::NAN; 5]; 2];
    };
    let poses = model.body_poses(&base, &qm);
    bk_trainer::model::FEET.map(|name| {
        let Some(frame) = model.frame(name) else {
            return [f64::NAN; 5];
        };
        let p = model.frame_pose(&poses, frame);
        let (roll, pitch, _) = p.rotation.euler_angles();
        let t = p.translation.vector;
        [t.x, t.y, t.z, pitch, roll]
    })
}

impl std::fmt::Display for Sim2SimReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = Vector3::from(self.ball_velocity);
        let w = Vector3::from(self.ball_spin);
        writeln!(
            f,
            "{}: {} ticks, {} running",
            self.engine, self.ticks, self.running_ticks
        )?;
        writeln!(
            f,
            "  faults: {:#x}{}",
            self.faults,
            self.fault_after_s.map_or(String::new(), |s| format!(
                " (first {s:.3} s after release)"
            ))
        )?;
        if let Some(words) = &self.damped_by {
            writeln!(f, "  damped by {words}")?;
        }
        writeln!(
            f,
            "  pelvis: lowest {:.3} m after release, final {:.3} m, tilt {:.3} rad: {}",
            self.min_pelvis_height,
            self.final_pelvis.0,
            self.final_pelvis.1,
            if self.standing { "standing" } else { "down" }
        )?;
        writeln!(
            f,
            "  first foot: {}, foot speed {:.2} m/s; ball {:.2} m/s ({:.2}, {:.2}, {:.2}), spin {:.1} rad/s ({:.1}, {:.1}, {:.1})",
            self.first_foot,
            self.foot_speed,
            b.norm(),
            b.x,
            b.y,
            b.z,
            w.norm(),
            w.x,
            w.y,
            w.z
        )?;
        writeln!(
            f,
            "  flight: bow {:.3} m, heading change {:.1} deg",
            self.bow_m, self.heading_change_deg
        )?;
        if let Some(c) = &self.carry {
            writeln!(
                f,
                "  in the air (to the first landing): {:.2} m in {:.2} s, apex {:.2} m, bow {:.3} m, heading change {:.1} deg",
                c.distance_m, c.time_s, c.apex_m, c.bow_m, c.heading_change_deg
            )?;
        }
        writeln!(
            f,
            "  tracking (command - measured): RMS {:.3} rad, max {:.3} rad; at the end of the hold {:.3} rad",
            self.tracking_rms, self.tracking_max, self.hold_gap
        )?;
        let worst = (0..NUM_JOINTS)
            .max_by(|&a, &b| {
                (self.peak_joint_speed[a] / JOINTS[a].velocity_limit as f64)
                    .total_cmp(&(self.peak_joint_speed[b] / JOINTS[b].velocity_limit as f64))
            })
            .unwrap_or(0);
        write!(
            f,
            "  peak joint speed: {} {:.1} of {:.0} rad/s ({:.0} % of its limit)",
            JOINTS[worst].name,
            self.peak_joint_speed[worst],
            JOINTS[worst].velocity_limit,
            100.0 * self.peak_joint_speed[worst] / JOINTS[worst].velocity_limit as f64
        )
    }
}
