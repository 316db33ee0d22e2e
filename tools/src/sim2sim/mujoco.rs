//! MuJoCo's G1 (ASAP's MJCF, the trainer's MuJoCo script in its `live` mode
//! over a pipe) as a [`Plant`].

use super::held_out::{Draw, Setting, plant_request, set_down_request};
use super::plant::*;
use crate::sim::set_down;
use bk_shared::ipc::{CommandMode, JointCommand};
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_trainer::ball::calibration::ContactPreset;
use bk_trainer::model::Model;
use bk_trainer::sim::{BallSetup, WorldConfig};
use serde::Serialize;
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// MuJoCo on ASAP's G1 MJCF, as a child process.
pub struct Mujoco {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    state: PlantState,
    dir: PathBuf,
    model: Model,
    cfg: WorldConfig,
    /// A held-out setting and its seed's draw: the set-down is MuJoCo's own.
    held_out: Option<(Setting, Draw)>,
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
    /// The held-out plant (`G1.__init__`'s `plant`); absent: ours.
    #[serde(skip_serializing_if = "Option::is_none")]
    plant: Option<serde_json::Value>,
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
        Mujoco::start(mjcf, contact, options, None)
    }

    /// MuJoCo under a held-out setting ([`super::held_out`]): the MJCF's own
    /// contact geometry, the setting's joint terms and friction, no torque–
    /// speed envelope; at the release the robot is set down by MuJoCo's own
    /// kinematics as the setting and `draw` say.
    pub fn held_out(
        mjcf: &Path,
        contact: ContactPreset,
        setting: &Setting,
        draw: Draw,
    ) -> Result<Mujoco, Sim2SimError> {
        Mujoco::start(mjcf, contact, None, Some((*setting, draw)))
    }

    fn start(
        mjcf: &Path,
        contact: ContactPreset,
        options: Option<&str>,
        held_out: Option<(Setting, Draw)>,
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
            plant: held_out.as_ref().map(|(s, _)| plant_request(s)),
        };
        let mut m = Mujoco {
            child,
            stdin,
            stdout,
            state: PlantState::default(),
            dir,
            model: Model::builtin_g1(),
            cfg,
            held_out,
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
        if let Some((setting, draw)) = &self.held_out {
            let s = set_down_request(setting, draw, &self.state.q, ball_from_pelvis);
            return self.request(&serde_json::json!({ "release": { "set_down": s } }));
        }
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
