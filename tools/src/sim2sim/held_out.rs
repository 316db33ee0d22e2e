//! The held-out evaluation (issue 42): MuJoCo set-ups that no selection sees.
//!
//! Written once and then only reported: nothing in the trainer, RISE, the
//! grids or early stopping calls it (`bk-train` does not link it), and a note
//! that reports it says which check its policy was chosen on. What differs
//! from the training set-up and from `--mujoco-sweep` (which copies our
//! actuator model, lets only our box soles collide and starts from rapier's
//! state at the release):
//!
//! - the MJCF's own contact geometry as published (ASAP's four spheres under
//!   each foot), the box soles of our size beside it;
//! - no copied actuator terms: the joints as published (no armature, no
//!   friction) or with unitree_mujoco's G1 joint settings (armature 0.01,
//!   damping 0.05, friction loss 0.2 on every joint); the PD torque clipped to
//!   the effort limit only (not our torque–speed envelope), at MuJoCo's 1 kHz
//!   from each 5 ms `JointCommand`;
//! - the set-down by MuJoCo's own kinematics, not rapier's state: the default
//!   pose on both feet, or the pose the runtime holds when it starts the policy
//!   flat on the support (left) sole, dropped from 1–2 cm;
//! - ball offsets of ±5 cm, command latency 0–20 ms, ground friction 0.5–1.
//!
//! Each setting runs under several seeds; a seed draws the drop height
//! (1–2 cm), a ±5 mm jitter of the ball and a ±0.02 rad perturbation of every
//! joint at the set-down.

use super::plant::{Plant, PlantState, Sim2SimError};
use super::{Mujoco, Sim2SimReport, run_traced, run_with, trace_header};
use bk_firmware_config::DeploymentConfig;
use bk_shared::ipc::JointCommand;
use bk_shared::joints::NUM_JOINTS;
use bk_trainer::ball::calibration::ContactPreset;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::collections::VecDeque;
use std::io::Write;
use std::path::Path;

/// How the robot is put down when the runtime starts the policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SetDown {
    /// The default pose, the base upright: both feet.
    DefaultPose,
    /// The pose the runtime holds at the start of the policy, the base turned
    /// so the left (support) sole is flat.
    SupportSole,
}

/// One held-out setting: the plant and the conditions of one row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Setting {
    /// Its name in the table.
    pub name: &'static str,
    /// The joints' terms: `published` (none) or `unitree` (unitree_mujoco's).
    pub joints: &'static str,
    /// The set-down.
    pub set_down: SetDown,
    /// The ball's offset from the nominal spot (forward, left), m.
    pub ball_offset_m: [f64; 2],
    /// Command latency, ms (a multiple of the 5 ms tick).
    pub latency_ms: u32,
    /// Ground (and foot) friction coefficient.
    pub friction: f64,
}

const NOMINAL: Setting = Setting {
    name: "nominal",
    joints: "unitree",
    set_down: SetDown::DefaultPose,
    ball_offset_m: [0.0, 0.0],
    latency_ms: 0,
    friction: 1.0,
};

/// The held-out settings: the nominal row (unitree_mujoco's joint settings on
/// ASAP's MJCF, its contact geometry, the default pose set down on both feet,
/// the ball at the nominal spot, no latency, friction 1), then one change
/// each.
pub const SETTINGS: [Setting; 11] = [
    NOMINAL,
    Setting {
        name: "joints as published",
        joints: "published",
        ..NOMINAL
    },
    Setting {
        name: "on the support sole",
        set_down: SetDown::SupportSole,
        ..NOMINAL
    },
    Setting {
        name: "ball 5 cm forward",
        ball_offset_m: [0.05, 0.0],
        ..NOMINAL
    },
    Setting {
        name: "ball 5 cm back",
        ball_offset_m: [-0.05, 0.0],
        ..NOMINAL
    },
    Setting {
        name: "ball 5 cm left",
        ball_offset_m: [0.0, 0.05],
        ..NOMINAL
    },
    Setting {
        name: "ball 5 cm right",
        ball_offset_m: [0.0, -0.05],
        ..NOMINAL
    },
    Setting {
        name: "latency 10 ms",
        latency_ms: 10,
        ..NOMINAL
    },
    Setting {
        name: "latency 20 ms",
        latency_ms: 20,
        ..NOMINAL
    },
    Setting {
        name: "friction 0.75",
        friction: 0.75,
        ..NOMINAL
    },
    Setting {
        name: "friction 0.5",
        friction: 0.5,
        ..NOMINAL
    },
];

/// What one seed draws for a run (see the module's text).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Draw {
    /// The lowest foot geom's height above the floor at the set-down, m.
    pub drop_m: f64,
    /// Added to the ball's spot (forward, left), m.
    pub ball_jitter_m: [f64; 2],
    /// Added to every joint angle at the set-down, rad.
    pub joint_jitter: [f64; NUM_JOINTS],
}

impl Draw {
    /// The draw of `seed` (ChaCha8: the same seed, the same numbers).
    pub fn of(seed: u64) -> Draw {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Draw {
            drop_m: r.random_range(0.01..=0.02),
            ball_jitter_m: [
                r.random_range(-0.005..=0.005),
                r.random_range(-0.005..=0.005),
            ],
            joint_jitter: std::array::from_fn(|_| r.random_range(-0.02..=0.02)),
        }
    }
}

/// The set-down request for MuJoCo's script (`G1.set_down`): `q_held` is the
/// pose the runtime holds at the release.
pub fn set_down_request(
    s: &Setting,
    draw: &Draw,
    q_held: &[f64],
    ball_from_pelvis: [f64; 2],
) -> serde_json::Value {
    let q: Vec<f64> = (0..NUM_JOINTS)
        .map(|j| {
            let base = match s.set_down {
                SetDown::DefaultPose => bk_shared::joints::DEFAULT_POSE[j] as f64,
                SetDown::SupportSole => q_held.get(j).copied().unwrap_or(0.0),
            };
            base + draw.joint_jitter[j]
        })
        .collect();
    serde_json::json!({
        "q": q,
        "support": match s.set_down {
            SetDown::DefaultPose => "both",
            SetDown::SupportSole => "left",
        },
        "drop_m": draw.drop_m,
        "ball_from_pelvis": [
            ball_from_pelvis[0] + s.ball_offset_m[0] + draw.ball_jitter_m[0],
            ball_from_pelvis[1] + s.ball_offset_m[1] + draw.ball_jitter_m[1],
        ],
    })
}

/// The plant section of MuJoCo's `init` for a setting (`G1.__init__`).
pub fn plant_request(s: &Setting) -> serde_json::Value {
    serde_json::json!({
        "geometry": "published",
        "joints": s.joints,
        "envelope": false,
        "friction": s.friction,
    })
}

/// A plant whose commands arrive `ticks` ticks late (the first command
/// stands in for the ones before it).
pub struct Delayed<'a> {
    inner: &'a mut dyn Plant,
    ticks: usize,
    queue: VecDeque<JointCommand>,
}

impl<'a> Delayed<'a> {
    /// `inner` with commands `ticks` ticks late.
    pub fn new(inner: &'a mut dyn Plant, ticks: usize) -> Delayed<'a> {
        Delayed {
            inner,
            ticks,
            queue: VecDeque::with_capacity(ticks + 1),
        }
    }
}

impl Plant for Delayed<'_> {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn state(&self) -> PlantState {
        self.inner.state()
    }

    fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError> {
        self.queue.push_back(*c);
        let applied = if self.queue.len() > self.ticks {
            self.queue.pop_front()
        } else {
            self.queue.front().copied()
        };
        self.inner.step(&applied.unwrap_or(*c))
    }

    fn release(&mut self, ball_from_pelvis: [f64; 2]) -> Result<(), Sim2SimError> {
        self.inner.release(ball_from_pelvis)
    }
}

/// One setting under one seed: `policy` through the runtime's controller
/// (`cfg`) against MuJoCo on `mjcf`, `ticks` ticks; with `trace`, one CSV
/// row per tick written there (`bk-sim2sim --trace`'s columns).
#[allow(clippy::too_many_arguments)]
pub fn run_one(
    mjcf: &Path,
    contact: ContactPreset,
    policy: &Path,
    ticks: u64,
    cfg: &DeploymentConfig,
    setting: &Setting,
    seed: u64,
    trace: Option<&Path>,
) -> Result<Sim2SimReport, Sim2SimError> {
    let mut plant = Mujoco::held_out(mjcf, contact, setting, Draw::of(seed))?;
    let mut late = Delayed::new(&mut plant, (setting.latency_ms / 5) as usize);
    let Some(path) = trace else {
        return run_with(&mut late, policy, ticks, cfg);
    };
    let io = |source| Sim2SimError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(w, "{}", trace_header()).map_err(io)?;
    let r = run_traced(&mut late, policy, ticks, cfg, Some((path, &mut w)))?;
    w.flush().map_err(io)?;
    Ok(r)
}

/// The trace file of a setting's seed in `dir`: `nominal-1.csv`,
/// `ball-5-cm-left-2.csv`.
pub fn trace_path(dir: &Path, setting: &Setting, seed: u64) -> std::path::PathBuf {
    let name: String = setting
        .name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    dir.join(format!("{name}-{seed}.csv"))
}

/// One row of the table: a setting's runs.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The setting.
    pub setting: Setting,
    /// Its seeds' reports, in seed order.
    pub runs: Vec<Sim2SimReport>,
}

impl Row {
    /// Runs that stand at the end with no runtime fault.
    pub fn stands(&self) -> usize {
        self.runs.iter().filter(|r| r.stays_up()).count()
    }

    /// Runs whose first foot on the ball is the right.
    pub fn right_first(&self) -> usize {
        self.runs.iter().filter(|r| r.first_foot == "right").count()
    }

    /// Runs that stand with a right-footed strike (the goal's count).
    pub fn good(&self) -> usize {
        self.runs
            .iter()
            .filter(|r| r.stays_up() && r.first_foot == "right")
            .count()
    }
}

/// The mean of `f` over the runs whose first foot is the right (NaN: none).
fn mean_struck(runs: &[Sim2SimReport], f: impl Fn(&Sim2SimReport) -> f64) -> f64 {
    let v: Vec<f64> = runs
        .iter()
        .filter(|r| r.first_foot == "right")
        .map(f)
        .collect();
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The faults of the runs that tripped one, by name, with counts
/// (`JOINT_VELOCITY ×3`), or `none`.
fn faults(runs: &[Sim2SimReport]) -> String {
    let mut seen: Vec<(String, usize)> = Vec::new();
    for r in runs {
        if r.faults == 0 {
            continue;
        }
        // "JOINT_VELOCITY: right_ankle_roll_joint at …" → its name and joint.
        let words: Vec<&str> = r
            .damped_by
            .as_deref()
            .unwrap_or("")
            .split_whitespace()
            .collect();
        let name = match words.as_slice() {
            [] => format!("0x{:x}", r.faults),
            [fault, joint, ..] if joint.ends_with("_joint") => {
                format!("{} {joint}", fault.trim_end_matches(':'))
            }
            [fault, ..] => fault.trim_end_matches(':').to_string(),
        };
        match seen.iter_mut().find(|(n, _)| *n == name) {
            Some((_, k)) => *k += 1,
            None => seen.push((name, 1)),
        }
    }
    if seen.is_empty() {
        "none".into()
    } else {
        seen.iter()
            .map(|(n, k)| format!("{n} ×{k}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The table (Markdown): per setting, stands with no fault, right foot first,
/// and over the right-footed strikes the mean ball speed, |sidespin| (the
/// spin's vertical component) and heading change; the faults; then the total.
pub fn table(rows: &[Row]) -> String {
    let mut t = String::from(
        "| setting | stands | right foot first | stands, right foot | ball (m/s) | sidespin (rad/s) | heading change (°) | faults |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let n = r.runs.len();
        let speed = mean_struck(&r.runs, |k| nalgebra::Vector3::from(k.ball_velocity).norm());
        let spin = mean_struck(&r.runs, |k| k.ball_spin[2].abs());
        let heading = mean_struck(&r.runs, |k| k.heading_change_deg);
        t.push_str(&format!(
            "| {} | {}/{n} | {}/{n} | {}/{n} | {speed:.2} | {spin:.1} | {heading:.1} | {} |\n",
            r.setting.name,
            r.stands(),
            r.right_first(),
            r.good(),
            faults(&r.runs)
        ));
    }
    let all: usize = rows.iter().map(|r| r.runs.len()).sum();
    let good: usize = rows.iter().map(Row::good).sum();
    t.push_str(&format!(
        "\nStands with a right-footed strike in {good} of {all} held-out runs ({:.0} %).\n",
        100.0 * good as f64 / all.max(1) as f64
    ));
    t
}

/// Every setting of [`SETTINGS`] (or those whose names are in `only`) under
/// seeds `1..=seeds`; with `trace`, each run's per-tick CSV in that folder
/// ([`trace_path`]); `progress` is told each finished run.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    mjcf: &Path,
    contact: ContactPreset,
    policy: &Path,
    ticks: u64,
    cfg: &DeploymentConfig,
    seeds: u64,
    only: &[String],
    trace: Option<&Path>,
    mut progress: impl FnMut(&Setting, u64),
) -> Result<Vec<Row>, Sim2SimError> {
    SETTINGS
        .iter()
        .filter(|s| only.is_empty() || only.iter().any(|o| o == s.name))
        .map(|s| {
            let runs = (1..=seeds)
                .map(|seed| {
                    let path = trace.map(|d| trace_path(d, s, seed));
                    let r = run_one(mjcf, contact, policy, ticks, cfg, s, seed, path.as_deref())?;
                    progress(s, seed);
                    Ok(r)
                })
                .collect::<Result<Vec<_>, Sim2SimError>>()?;
            Ok(Row { setting: *s, runs })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plant that records the commands it is given.
    struct Recorder(Vec<u64>, PlantState);

    impl Plant for Recorder {
        fn name(&self) -> String {
            "recorder".into()
        }
        fn state(&self) -> PlantState {
            self.1.clone()
        }
        fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError> {
            self.0.push(c.sequence);
            Ok(())
        }
        fn release(&mut self, _: [f64; 2]) -> Result<(), Sim2SimError> {
            Ok(())
        }
    }

    fn command(k: u64) -> JointCommand {
        let mut c = JointCommand::new();
        c.sequence = k;
        c
    }

    #[test]
    fn a_delayed_plant_applies_each_command_that_many_ticks_late() {
        for (ticks, expected) in [
            (0, vec![1, 2, 3, 4, 5]),
            (2, vec![1, 1, 1, 2, 3]),
            (4, vec![1, 1, 1, 1, 1]),
        ] {
            let mut r = Recorder(Vec::new(), PlantState::default());
            let mut d = Delayed::new(&mut r, ticks);
            for k in 1..=5 {
                d.step(&command(k)).unwrap();
            }
            assert_eq!(r.0, expected, "{ticks} ticks");
        }
    }

    #[test]
    fn a_seed_draws_the_same_set_down_and_the_draws_stay_in_range() {
        assert_eq!(Draw::of(3), Draw::of(3));
        assert_ne!(Draw::of(3), Draw::of(4));
        for seed in 1..50 {
            let d = Draw::of(seed);
            assert!((0.01..=0.02).contains(&d.drop_m));
            assert!(d.ball_jitter_m.iter().all(|x| x.abs() <= 0.005));
            assert!(d.joint_jitter.iter().all(|x| x.abs() <= 0.02));
        }
    }

    #[test]
    fn the_set_down_request_puts_the_offsets_and_the_pose_of_the_setting() {
        let d = Draw {
            drop_m: 0.015,
            ball_jitter_m: [0.001, -0.002],
            joint_jitter: [0.01; NUM_JOINTS],
        };
        let held = vec![0.5; NUM_JOINTS];
        let s = SETTINGS
            .iter()
            .find(|s| s.name == "ball 5 cm left")
            .unwrap();
        let r = set_down_request(s, &d, &held, [0.3, -0.1]);
        assert_eq!(r["support"], "both");
        let b = r["ball_from_pelvis"].as_array().unwrap();
        assert!((b[0].as_f64().unwrap() - 0.301).abs() < 1e-12);
        assert!((b[1].as_f64().unwrap() - (-0.1 + 0.05 - 0.002)).abs() < 1e-12);
        let q0 = r["q"][0].as_f64().unwrap();
        assert!((q0 - (bk_shared::joints::DEFAULT_POSE[0] as f64 + 0.01)).abs() < 1e-6);
        let sole = SETTINGS
            .iter()
            .find(|s| s.name == "on the support sole")
            .unwrap();
        let r = set_down_request(sole, &d, &held, [0.3, -0.1]);
        assert_eq!(r["support"], "left");
        assert!((r["q"][5].as_f64().unwrap() - 0.51).abs() < 1e-12);
    }

    #[test]
    fn every_setting_but_the_nominal_changes_one_thing_from_it() {
        assert_eq!(SETTINGS[0], NOMINAL);
        for s in &SETTINGS[1..] {
            let changes = [
                s.joints != NOMINAL.joints,
                s.set_down != NOMINAL.set_down,
                s.ball_offset_m != NOMINAL.ball_offset_m,
                s.latency_ms != NOMINAL.latency_ms,
                s.friction != NOMINAL.friction,
            ];
            assert_eq!(changes.iter().filter(|c| **c).count(), 1, "{}", s.name);
            assert_eq!(s.latency_ms % 5, 0, "{}", s.name);
        }
        let names: std::collections::BTreeSet<_> = SETTINGS.iter().map(|s| s.name).collect();
        assert_eq!(names.len(), SETTINGS.len());
    }

    fn report(foot: &str, up: bool, faults: u32, damped: Option<&str>) -> Sim2SimReport {
        Sim2SimReport {
            engine: "MuJoCo".into(),
            ticks: 10,
            running_ticks: 5,
            faults,
            fault_after_s: (faults != 0).then_some(0.3),
            damped_by: damped.map(String::from),
            min_pelvis_height: 0.7,
            final_pelvis: (0.78, 0.1),
            standing: up,
            first_foot: foot.into(),
            foot_speed: 6.0,
            ball_velocity: [3.0, 4.0, 0.0],
            ball_spin: [0.0, 1.0, -12.0],
            bow_m: 0.2,
            heading_change_deg: 11.0,
            carry: None,
            peak_joint_speed: vec![0.0; NUM_JOINTS],
            tracking_rms: 0.0,
            tracking_max: 0.0,
            hold_gap: 0.0,
            pelvis: Vec::new(),
            support: Vec::new(),
        }
    }

    #[test]
    fn the_table_counts_stands_and_strikes_and_averages_the_right_footed_ones() {
        let rows = vec![Row {
            setting: NOMINAL,
            runs: vec![
                report("right", true, 0, None),
                report(
                    "right",
                    false,
                    0x10,
                    Some(
                        "JOINT_VELOCITY: right_ankle_roll_joint at 31.00 rad/s, limit ±30.00 rad/s",
                    ),
                ),
                report("left", true, 0, None),
                report("none", false, 0x40, None),
            ],
        }];
        let t = table(&rows);
        assert!(
            t.contains("| nominal | 2/4 | 2/4 | 1/4 | 5.00 | 12.0 | 11.0 | JOINT_VELOCITY right_ankle_roll_joint ×1, 0x40 ×1 |"),
            "{t}"
        );
        assert!(t.contains("in 1 of 4 held-out runs (25 %)"), "{t}");
    }
}
