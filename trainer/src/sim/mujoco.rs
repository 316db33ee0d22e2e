//! The actuator cross-check against an independent engine: the same scenario
//! — pose, base, the drivers' commands every 5 ms tick — played in our rapier
//! world (explicit PD at the 5 ms physics step) and in MuJoCo on ASAP's G1 MJCF
//! (box soles like ours, the same explicit PD and envelope at 1 kHz, as the
//! robot's drivers run it; the same armature and friction), and the two
//! trajectories compared joint by joint.
//!
//! MuJoCo runs as a Python subprocess (`python3` with the `mujoco` package) on
//! the embedded script `mujoco/g1_mujoco.py` (its `scenario` mode; its `live`
//! mode serves `bk_tools::sim2sim`); the MJCF comes from the caller
//! (`../shared/robots/g1/mjcf/g1_29dof_anneal_23dof.xml` in this repository's
//! layout). Nothing here is needed to train or run a policy.

use crate::model::Model;
use crate::motion::Motion;
use crate::sim::actuator::MotorCommand;
use crate::sim::world::{G1World, WorldConfig};
use bk_shared::joints::{DEFAULT_POSE, JOINTS, NUM_JOINTS};
use nalgebra::{Isometry3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The MuJoCo side (both modes), embedded so the product carries it.
pub const SCRIPT: &str = include_str!("../../mujoco/g1_mujoco.py");

/// Where a user gets the G1's MuJoCo model, which this repository does not
/// carry: said by every command that takes `--mjcf` when the path is missing.
pub const MJCF_SOURCES: &str = "the G1's MuJoCo model with its meshes/ beside it is not part of \
     this repository: take ASAP's g1_29dof_anneal_23dof.xml (LeCAR-Lab/ASAP) or unitree_mujoco's \
     G1 model (unitreerobotics/unitree_mujoco) and pass its path with --mjcf";

/// One joint's drive as the MuJoCo script needs it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriveSpec {
    /// URDF / MJCF joint name.
    pub name: String,
    /// Reflected rotor inertia, kg·m².
    pub armature: f32,
    /// Viscous friction, N·m·s/rad.
    pub damping: f32,
    /// Dry friction, N·m.
    pub frictionloss: f32,
    /// Effort limit, N·m.
    pub effort: f32,
    /// Envelope: knee speed, no-load speed, peak torques, motors.
    pub x1: f32,
    /// No-load speed, rad/s.
    pub x2: f32,
    /// Peak torque, same direction, N·m.
    pub y1: f32,
    /// Peak torque, opposite direction, N·m.
    pub y2: f32,
    /// Motors on the joint.
    pub count: f32,
    /// URDF velocity limit, rad/s.
    pub velocity_limit: f32,
}

/// The drivers' commands for one 5 ms tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TickCommand {
    /// Target angles, rad.
    pub q: Vec<f32>,
    /// Target speeds, rad/s.
    pub dq: Vec<f32>,
    /// Stiffness, N·m/rad.
    pub kp: Vec<f32>,
    /// Damping, N·m·s/rad.
    pub kd: Vec<f32>,
    /// Feed-forward torque, N·m.
    pub tau_ff: Vec<f32>,
}

/// A scenario both engines play.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// What it is.
    pub name: String,
    /// Pelvis fixed in the world.
    pub pinned: bool,
    /// Pelvis position, m.
    pub base_position: [f64; 3],
    /// Pelvis orientation (w, x, y, z).
    pub base_quat: [f64; 4],
    /// Initial joint angles (joint-table order), rad.
    pub q0: Vec<f64>,
    /// Initial joint speeds, rad/s.
    pub dq0: Vec<f64>,
    /// Command period, s.
    pub tick_dt: f64,
    /// MuJoCo's physics step, s.
    pub physics_dt: f64,
    /// The joints' drives.
    pub drives: Vec<DriveSpec>,
    /// Model armature and friction.
    pub motor_inertia_and_friction: bool,
    /// Sole box half extents, m.
    pub sole_half_extents: [f32; 3],
    /// Sole centre in the ankle-roll frame, m.
    pub sole_center: [f32; 3],
    /// Ground friction.
    pub ground_friction: f32,
    /// One command per tick.
    pub commands: Vec<TickCommand>,
}

/// What an engine did with a scenario, one row per tick (after the tick).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The engine and its version.
    pub engine: String,
    /// Joint angles, rad.
    pub q: Vec<Vec<f64>>,
    /// Torques applied in the tick's last physics step, N·m.
    pub tau: Vec<Vec<f64>>,
    /// Pelvis position, m.
    pub base_position: Vec<[f64; 3]>,
    /// Pelvis orientation (w, x, y, z).
    pub base_quat: Vec<[f64; 4]>,
    /// Median wall time of one physics step with the drivers' PD, µs (the
    /// engine's step alone in `engine_step_us`), on the machine that played it.
    #[serde(default)]
    pub step_us: Option<f64>,
    /// Median wall time of the engine's step alone (`mj_step`), µs, where the
    /// engine reports it separately.
    #[serde(default)]
    pub engine_step_us: Option<f64>,
}

/// Why the cross-check failed.
#[derive(Debug, thiserror::Error)]
pub enum MujocoError {
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// `python3` could not be started or the script failed.
    #[error(
        "MuJoCo (python3 with the `mujoco` package) failed: {0}\n(install it with `pip install mujoco==4.0.1`)"
    )]
    Python(String),
    /// Its output did not parse.
    #[error("MuJoCo's output: {0}")]
    Output(String),
}

/// The drives of `cfg` as the MuJoCo scripts take them.
pub fn drive_specs(cfg: &WorldConfig) -> Vec<DriveSpec> {
    cfg.drives
        .iter()
        .zip(&JOINTS)
        .map(|(d, j)| DriveSpec {
            name: j.name.to_string(),
            armature: d.armature(),
            damping: d.viscous_friction(),
            frictionloss: d.static_friction(),
            effort: d.effort_limit,
            x1: d.motor.x1,
            x2: d.motor.x2,
            y1: d.motor.y1,
            y2: d.motor.y2,
            count: d.count,
            velocity_limit: d.velocity_limit,
        })
        .collect()
}

fn hold(q: &[f32; NUM_JOINTS], gains: &[(f32, f32); NUM_JOINTS]) -> TickCommand {
    TickCommand {
        q: q.to_vec(),
        dq: vec![0.0; NUM_JOINTS],
        kp: gains.iter().map(|g| g.0).collect(),
        kd: gains.iter().map(|g| g.1).collect(),
        tau_ff: vec![0.0; NUM_JOINTS],
    }
}

fn scenario_at(
    name: String,
    world: &G1World,
    cfg: &WorldConfig,
    pinned: bool,
    q0: &[f64; NUM_JOINTS],
    commands: Vec<TickCommand>,
) -> Scenario {
    let b = world.base_pose();
    Scenario {
        name,
        pinned,
        base_position: [
            b.translation.x as f64,
            b.translation.y as f64,
            b.translation.z as f64,
        ],
        base_quat: [
            b.rotation.w as f64,
            b.rotation.x as f64,
            b.rotation.y as f64,
            b.rotation.z as f64,
        ],
        q0: q0.to_vec(),
        dq0: vec![0.0; NUM_JOINTS],
        tick_dt: cfg.dt as f64,
        physics_dt: 0.001,
        drives: drive_specs(cfg),
        motor_inertia_and_friction: cfg.motor_inertia_and_friction,
        sole_half_extents: cfg.sole_half_extents,
        sole_center: cfg.sole_center,
        ground_friction: cfg.ground_friction,
        commands,
    }
}

/// Per-joint step responses with the pelvis pinned 0.3 m above its standing
/// height (feet in the air): from the default pose at rest, joint `t`'s target
/// steps by 0.3 rad (towards the farther limit) while every joint holds with
/// the joint table's gains; 0.4 s (80 ticks).
pub fn pinned_step(t: usize) -> Scenario {
    let model = Model::builtin_g1();
    let cfg = WorldConfig::default();
    let q0 = DEFAULT_POSE.map(f64::from);
    let standing = G1World::new(&model, &cfg, &q0);
    let mut base = iso(&standing);
    base.translation.vector.z += 0.3;
    let world = G1World::with_base(&model, &cfg, &q0, &base, None);
    let spec = &JOINTS[t];
    let d = if spec.upper - DEFAULT_POSE[t] > DEFAULT_POSE[t] - spec.lower {
        0.3
    } else {
        -0.3
    };
    let mut target = DEFAULT_POSE;
    target[t] += d;
    let commands = vec![hold(&target, &cfg.gains); 80];
    scenario_at(
        format!("pinned step {} {:+.1} rad", spec.name, d),
        &world,
        &cfg,
        true,
        &q0,
        commands,
    )
}

/// The G1 on both feet in the default pose, free, with the standing gains.
fn on_both_feet() -> (WorldConfig, [f64; NUM_JOINTS], G1World) {
    let model = Model::builtin_g1();
    let cfg = WorldConfig {
        gains: G1World::standing_gains(),
        ..WorldConfig::default()
    };
    let q0 = DEFAULT_POSE.map(f64::from);
    let world = G1World::new(&model, &cfg, &q0);
    (cfg, q0, world)
}

/// The robot standing on both feet under load, free, every joint holding with
/// [`G1World::standing_gains`] (the table's cannot hold it): after 0.3 s both
/// knees bend by 0.2 rad, hips and ankles by −0.1 (a squat carried by the
/// support legs and the soles' ground contact); 1.5 s (300 ticks).
pub fn squat_under_load() -> Scenario {
    let (cfg, q0, world) = on_both_feet();
    let mut squat = DEFAULT_POSE;
    for (t, d) in [
        (0, -0.1),
        (3, 0.2),
        (4, -0.1),
        (6, -0.1),
        (9, 0.2),
        (10, -0.1),
    ] {
        squat[t] += d;
    }
    let mut commands = vec![hold(&DEFAULT_POSE, &cfg.gains); 60];
    commands.extend(vec![hold(&squat, &cfg.gains); 240]);
    scenario_at(
        "both feet under load: squat at 0.3 s".into(),
        &world,
        &cfg,
        false,
        &q0,
        commands,
    )
}

/// The robot on its left foot under load: the kick reference's pose at its
/// frame 60 of 50 Hz (the right foot lifting, the pelvis moving over the left
/// foot), set down with that sole flat, free, every joint holding with
/// [`G1World::standing_gains`]; after 0.1 s the left knee's target bends by
/// 0.1 rad; 0.4 s (80 ticks). Without a policy it topples: the scenario
/// compares how it starts to.
pub fn one_foot_under_load() -> Scenario {
    let model = Model::builtin_g1();
    let cfg = WorldConfig {
        gains: G1World::standing_gains(),
        ..WorldConfig::default()
    };
    let motion = Motion::embedded_kick().resampled(50.0);
    let q0 = motion.frames[60].q;
    // The left sole flat: the pelvis rotated by the inverse of the foot's
    // orientation, yaw removed.
    let qm = model.q_from_table(&q0).expect("G1");
    let poses = model.body_poses(&Isometry3::identity(), &qm);
    let left = model.frame("left_ankle_roll_link").expect("G1");
    let r = model.frame_pose(&poses, left).rotation.inverse();
    let (_, _, yaw) = r.euler_angles();
    let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw) * r;
    let world = G1World::with_base_rotation(&model, &cfg, &q0, rot);
    let q0f = q0.map(|v| v as f32);
    let mut bent = q0f;
    bent[3] += 0.1;
    let mut commands = vec![hold(&q0f, &cfg.gains); 20];
    commands.extend(vec![hold(&bent, &cfg.gains); 60]);
    scenario_at(
        "left foot under load, left knee +0.1 rad at 0.1 s".into(),
        &world,
        &cfg,
        false,
        &q0,
        commands,
    )
}

fn iso(w: &G1World) -> Isometry3<f64> {
    crate::sim::world::isometry(&w.base_pose())
}

/// Plays `s` in our rapier world.
pub fn run_rapier(s: &Scenario) -> Trajectory {
    run_rapier_with(s, &WorldConfig::default())
}

/// [`run_rapier`] on a world with other settings (`cfg`; the scenario's motor
/// terms and ground friction still apply): e.g. another ground contact.
pub fn run_rapier_with(s: &Scenario, cfg: &WorldConfig) -> Trajectory {
    let model = Model::builtin_g1();
    let cfg = WorldConfig {
        motor_inertia_and_friction: s.motor_inertia_and_friction,
        ground_friction: s.ground_friction,
        ..*cfg
    };
    let base = crate::model::isometry_wxyz(s.base_position, s.base_quat);
    let q0: [f64; NUM_JOINTS] = std::array::from_fn(|t| s.q0[t]);
    let mut world = G1World::with_base(&model, &cfg, &q0, &base, None);
    world.set_joint_velocities(&std::array::from_fn(|t| s.dq0[t] as f32));
    if s.pinned {
        world.set_root_pinned(true);
    }
    let steps = ((s.tick_dt / cfg.dt as f64).round() as usize).max(1);
    let mut out = Trajectory {
        engine: "rapier3d 0.36".into(),
        q: Vec::new(),
        tau: Vec::new(),
        base_position: Vec::new(),
        base_quat: Vec::new(),
        step_us: None,
        engine_step_us: None,
    };
    let mut times = Vec::with_capacity(s.commands.len() * steps);
    for c in &s.commands {
        world.set_commands(&std::array::from_fn(|t| MotorCommand {
            q: c.q[t],
            dq: c.dq[t],
            kp: c.kp[t],
            kd: c.kd[t],
            tau_ff: c.tau_ff[t],
        }));
        for _ in 0..steps {
            let t0 = std::time::Instant::now();
            world.step();
            times.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        out.q
            .push(world.joint_positions().iter().map(|v| *v as f64).collect());
        out.tau
            .push(world.applied_torques().iter().map(|v| *v as f64).collect());
        let b = iso(&world);
        out.base_position.push(b.translation.vector.into());
        let r = b.rotation;
        out.base_quat.push([r.w, r.i, r.j, r.k]);
    }
    times.sort_by(f64::total_cmp);
    out.step_us = times.get(times.len() / 2).copied();
    out
}

/// Standing on both feet in the default pose with the standing gains, `ticks`
/// ticks of 5 ms, MuJoCo stepping every `physics_dt` s (rapier: one 5 ms step
/// per tick) — the physics benchmark: the same robot and PD in both engines.
pub fn standing(ticks: usize, physics_dt: f64) -> Scenario {
    let (cfg, q0, world) = on_both_feet();
    let mut s = scenario_at(
        format!("standing, {ticks} ticks"),
        &world,
        &cfg,
        false,
        &q0,
        vec![hold(&DEFAULT_POSE, &cfg.gains); ticks],
    );
    s.physics_dt = physics_dt;
    s
}

/// A temporary folder of its own for one MuJoCo process's files, named
/// `PREFIX-PID-N`: MuJoCo runs in one process (tests run in parallel) must
/// not remove each other's script when they end.
pub fn private_dir(prefix: &str) -> PathBuf {
    static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    std::env::temp_dir().join(format!("{prefix}-{}-{n}", std::process::id()))
}

/// Plays `scenarios` in MuJoCo on `mjcf` (one Python process for all).
pub fn run_mujoco(scenarios: &[Scenario], mjcf: &Path) -> Result<Vec<Trajectory>, MujocoError> {
    let dir = private_dir("bk-mujoco");
    std::fs::create_dir_all(&dir).map_err(|source| MujocoError::Io {
        path: dir.clone(),
        source,
    })?;
    let write = |name: &str, bytes: &[u8]| -> Result<PathBuf, MujocoError> {
        let p = dir.join(name);
        std::fs::write(&p, bytes).map_err(|source| MujocoError::Io {
            path: p.clone(),
            source,
        })?;
        Ok(p)
    };
    let script = write("g1_mujoco.py", SCRIPT.as_bytes())?;
    let input = write(
        "scenarios.json",
        &serde_json::to_vec(scenarios).expect("serialises"),
    )?;
    let output = dir.join("trajectories.json");
    let run = std::process::Command::new("python3")
        .arg(&script)
        .arg("scenario")
        .arg(mjcf)
        .arg(&input)
        .arg(&output)
        .output()
        .map_err(|e| MujocoError::Python(format!("python3: {e}")))?;
    if !run.status.success() {
        return Err(MujocoError::Python(
            String::from_utf8_lossy(&run.stderr).trim().to_string(),
        ));
    }
    let text = std::fs::read(&output).map_err(|source| MujocoError::Io {
        path: output.clone(),
        source,
    })?;
    let _ = std::fs::remove_dir_all(&dir);
    serde_json::from_slice(&text).map_err(|e| MujocoError::Output(e.to_string()))
}

/// How two trajectories of one scenario differ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Difference {
    /// The scenario.
    pub name: String,
    /// RMS over ticks of each joint's angle difference, rad.
    pub joint_rms: Vec<f64>,
    /// The largest angle difference of any joint at any tick, rad.
    pub max_abs: f64,
    /// RMS of the pelvis-height difference, m.
    pub base_height_rms: f64,
    /// Final pelvis heights (ours, theirs), m.
    pub final_height: (f64, f64),
}

/// Compares `ours` with `theirs` on scenario `s`.
pub fn compare(s: &Scenario, ours: &Trajectory, theirs: &Trajectory) -> Difference {
    let n = ours.q.len().min(theirs.q.len()).max(1);
    let joint_rms = (0..NUM_JOINTS)
        .map(|t| {
            let ss: f64 = (0..n)
                .map(|k| (ours.q[k][t] - theirs.q[k][t]).powi(2))
                .sum();
            (ss / n as f64).sqrt()
        })
        .collect();
    let max_abs = (0..n)
        .flat_map(|k| (0..NUM_JOINTS).map(move |t| (k, t)))
        .map(|(k, t)| (ours.q[k][t] - theirs.q[k][t]).abs())
        .fold(0.0, f64::max);
    let hs: f64 = (0..n)
        .map(|k| (ours.base_position[k][2] - theirs.base_position[k][2]).powi(2))
        .sum();
    Difference {
        name: s.name.clone(),
        joint_rms,
        max_abs,
        base_height_rms: (hs / n as f64).sqrt(),
        final_height: (ours.base_position[n - 1][2], theirs.base_position[n - 1][2]),
    }
}

/// Every scenario of the cross-check: the 23 pinned step responses, the
/// one-foot and the squat scenarios under load.
pub fn all_scenarios() -> Vec<Scenario> {
    let mut v: Vec<Scenario> = (0..NUM_JOINTS).map(pinned_step).collect();
    v.push(one_foot_under_load());
    v.push(squat_under_load());
    v
}

/// The pelvis tilt from upright of an orientation (w, x, y, z), rad.
pub fn tilt(q: &[f64; 4]) -> f64 {
    2.0 * (q[1] * q[1] + q[2] * q[2]).sqrt().min(1.0).asin()
}

/// One scenario's result in both engines.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrossCheck {
    /// The scenario.
    pub scenario: Scenario,
    /// Ours.
    pub rapier: Trajectory,
    /// MuJoCo's.
    pub mujoco: Trajectory,
    /// How they differ.
    pub difference: Difference,
}

/// Plays every scenario of [`all_scenarios`] in both engines.
pub fn cross_check(mjcf: &Path) -> Result<Vec<CrossCheck>, MujocoError> {
    let scenarios = all_scenarios();
    let theirs = run_mujoco(&scenarios, mjcf)?;
    if theirs.len() != scenarios.len() {
        return Err(MujocoError::Output(format!(
            "{} trajectories for {} scenarios",
            theirs.len(),
            scenarios.len()
        )));
    }
    Ok(scenarios
        .into_iter()
        .zip(theirs)
        .map(|(s, mujoco)| {
            let rapier = run_rapier(&s);
            let difference = compare(&s, &rapier, &mujoco);
            CrossCheck {
                scenario: s,
                rapier,
                mujoco,
                difference,
            }
        })
        .collect())
}

/// The cross-check as a text table: per scenario, the moved joint's RMS and
/// largest difference, the final angles, the pelvis height and tilt.
pub fn table(checks: &[CrossCheck]) -> String {
    let mut out = String::from(
        "scenario                                              joint RMS (rad)  max any joint  final q rapier / mujoco / target   pelvis h RMS (m)  final tilt rapier / mujoco (rad)\n",
    );
    for (i, c) in checks.iter().enumerate() {
        let t = if i < NUM_JOINTS { i } else { 3 };
        let d = &c.difference;
        let last = |tr: &Trajectory| tr.q.last().map_or(f64::NAN, |q| q[t]);
        let tl = |tr: &Trajectory| tr.base_quat.last().map_or(f64::NAN, tilt);
        out += &format!(
            "{:53} {:>10.4}  {:>13.4}  {:>8.3} / {:>6.3} / {:>6.3}   {:>16.4}  {:>8.3} / {:.3}\n",
            c.scenario.name,
            d.joint_rms[t],
            d.max_abs,
            last(&c.rapier),
            last(&c.mujoco),
            c.scenario
                .commands
                .last()
                .map_or(f64::NAN, |k| k.q[t] as f64),
            d.base_height_rms,
            tl(&c.rapier),
            tl(&c.mujoco)
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pinned_step_moves_its_joint_towards_the_target_in_rapier() {
        let s = pinned_step(22);
        assert!(s.pinned && s.commands.len() == 80);
        let t = run_rapier(&s);
        let target = s.commands[0].q[22] as f64;
        let last = t.q.last().unwrap()[22];
        assert!(
            (last - target).abs() < 0.1,
            "elbow at {last}, target {target}"
        );
        // pinned: the base stays put (a fixed joint: within a millimetre)
        let (a, b) = (t.base_position[0], t.base_position[79]);
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-3), "{a:?} {b:?}");
        // a trajectory compared with itself differs by nothing
        let d = compare(&s, &t, &t);
        assert_eq!(d.max_abs, 0.0);
    }
}
