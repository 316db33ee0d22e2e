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

pub mod held_out;
mod mujoco;
mod observer;
mod plant;
mod rapier;

use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML};
use bk_runtime::{Controller, ControllerConfig, FrozenPolicy, TickInputs};
use bk_shared::ipc::RuntimeMode;
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_trainer::ball::calibration::ContactPreset;
use bk_trainer::model::Model;
pub use mujoco::Mujoco;
use nalgebra::Vector3;
pub use observer::{KickObserver, Sim2SimReport};
pub use plant::{
    Engine, FirstContact, Plant, PlantState, Sim2SimError, ball_state, find_mjcf, low_state,
};
pub use rapier::Rapier;
use std::io::Write;
use std::path::Path;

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
            bk_trainer::report::plot::shown(policy)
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
/// commanded angle, the measured angle, the measured speed (what the runtime's
/// joint-speed check reads the next tick) and the applied torque.
pub fn trace_header() -> String {
    let mut h = String::from(
        "tick,t_s,mode,faults,pelvis_z_m,tilt_rad,vx_mps,vy_mps,vz_mps,pelvis_x_m,pelvis_y_m",
    );
    for foot in ["left", "right"] {
        for c in ["x_m", "y_m", "z_m", "pitch_rad", "roll_rad"] {
            h.push_str(&format!(",{foot}_foot_{c}"));
        }
    }
    for prefix in ["cmd_q", "q", "dq", "tau"] {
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
            for x in after.q.iter().chain(&after.dq).chain(&after.tau) {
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
