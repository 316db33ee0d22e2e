//! `bk-train`: the trainer's command line.
use anyhow::{Context, Result};
use bk_trainer::evaluation::bootstrap::BootstrapConfig;
use bk_trainer::evaluation::responses::ResponseTable;
use bk_trainer::evaluation::summary::{Summary, table_header, table_row};
use bk_trainer::evaluation::{EvalConstants, Thresholds, summarize};
use bk_trainer::model::{Model, RobotDescription};
use bk_trainer::report::model;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

/// Banana Kick trainer: the G1 model and layouts, the simulated kick, ball flight, contact calibration and the paper's evaluation protocol.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Figures as `png` or `svg` (prior's curve, crosscheck, compare).
    #[arg(long, global = true, default_value = "png", value_parser = ["png", "svg"])]
    format: String,
    #[command(subcommand)]
    command: Command,
}

/// The settings every adaptation run shares (the `cpu` preset's defaults).
#[derive(clap::Args)]
struct RunArgs {
    /// The prior's PPO checkpoint to start from.
    #[arg(long, default_value = "policies/prior.bkppo")]
    prior: PathBuf,
    /// PPO iterations per round (the inner budget).
    #[arg(long, default_value_t = 60)]
    inner: u64,
    /// PPO iterations per run (the environment-interaction budget).
    #[arg(long, default_value_t = 480)]
    budget: u64,
    /// Matched contexts in the bank the methods evaluate candidates on.
    #[arg(long, default_value_t = 512)]
    bank: usize,
    /// Domain randomisation of the training episodes: `on` (the ranges of
    /// `bk_trainer::sim::randomisation`), `off` (the nominal robot), or a JSON
    /// file of ranges (the `randomisation` object of a run's config.json).
    #[arg(long, default_value = "on")]
    randomisation: String,
    #[command(flatten)]
    contact: bk_trainer::ball::calibration::ContactArg,
    #[command(flatten)]
    feet: bk_trainer::motion::planting::FeetArg,
    /// The fixed reward's weights: a JSON file of the fields to change (the
    /// `weights` object of the prior run's config.json); give the prior's.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// The starting objective η_0 as `w_tan,w_spin,w_speed,σ_patch,σ_tan,σ_spin`
    /// (RISE and the curriculum start there; direct-final trains on it):
    /// default the task's own, `1,1,1,0.02,3,15`. To fine-tune an adapted
    /// policy at the objective it was accepted at, give that round's η
    /// (`incumbent_eta` in its state.json) with `--method direct`.
    #[arg(long, value_parser = parse_eta)]
    eta0: Option<bk_trainer::rise::objective::Eta>,
    /// RISE's acceptance threshold κ on the frontier advance Δ
    /// (`eq:acceptance`; Table `tab:exp-config`: 0.15): a candidate is kept
    /// when Δ ≥ κ (and its correct-foot rate ≥ q_min). RISE and RISE w/o
    /// ranking use it; the other methods do not test Δ.
    #[arg(long, value_parser = parse_kappa)]
    kappa: Option<f64>,
}

/// Parses `--kappa`: a finite number ≥ 0.
fn parse_kappa(s: &str) -> std::result::Result<f64, String> {
    let k: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if !(k.is_finite() && k >= 0.0) {
        return Err(format!(
            "κ must be a finite number ≥ 0 (the paper's: 0.15), not {s}"
        ));
    }
    Ok(k)
}

/// `N` comma-separated numbers (`what`, e.g. "three numbers wx,wy,wz", names
/// them in the error).
fn numbers<const N: usize>(s: &str, what: &str) -> std::result::Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!("expected {what}"));
    }
    let mut v = [0.0f64; N];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p.parse().map_err(|_| format!("{p:?} is not a number"))?;
    }
    Ok(v)
}

/// Parses `--eta0`: six positive numbers, comma-separated.
fn parse_eta(s: &str) -> std::result::Result<bk_trainer::rise::objective::Eta, String> {
    let a: [f64; 6] = numbers(
        s,
        "six numbers w_tan,w_spin,w_speed,sigma_patch,sigma_tan,sigma_spin",
    )?;
    if a.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err("every entry of η must be a positive number".into());
    }
    Ok(bk_trainer::rise::objective::Eta::from_array(a))
}

impl RunArgs {
    fn config(
        &self,
        method: bk_trainer::experiment::adapt::Method,
        seed: u64,
    ) -> Result<bk_trainer::experiment::adapt::AdaptConfig> {
        let base = bk_trainer::experiment::adapt::AdaptConfig::cpu(method, seed);
        Ok(bk_trainer::experiment::adapt::AdaptConfig {
            inner_iterations: self.inner,
            budget_iterations: self.budget,
            bank_size: self.bank,
            randomisation: randomisation(&self.randomisation)?,
            contact: self.contact.set,
            feet: self.feet.set,
            weights: match &self.weights {
                Some(path) => imitation_weights(path)?,
                None => Default::default(),
            },
            eta0: self
                .eta0
                .unwrap_or_else(bk_trainer::experiment::adapt::final_objective),
            rise: bk_trainer::rise::continuation::RiseConfig {
                kappa: self.kappa.unwrap_or(base.rise.kappa),
                ..base.rise
            },
            ..base
        })
    }
}

/// A settings object from the JSON file at `path`: `unreadable` says what the
/// flag expected when the file cannot be read; a parse error names the file,
/// line and column, then `expected`.
fn json_file<T: serde::de::DeserializeOwned>(
    path: &str,
    unreadable: impl FnOnce() -> String,
    expected: &str,
) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(unreadable)?;
    serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{path}:{}:{}: {e} (expected {expected})",
            e.line(),
            e.column()
        )
    })
}

/// The reward weights a `--weights FILE` names: the fields given, the
/// defaults for the others; an unknown field is an error (file:line:column).
fn imitation_weights(
    path: &std::path::Path,
) -> Result<bk_trainer::learning::imitation::ImitationWeights> {
    let path = path.display().to_string();
    json_file(
        &path,
        || format!("--weights {path}: expected a readable JSON file"),
        "fields of a run's config.json `weights`",
    )
}

/// The randomisation a `--randomisation on|off|FILE` names: the default
/// ranges, none, or a JSON file of ranges (every field of
/// `bk_trainer::sim::Randomisation`; `null` switches a term off).
fn randomisation(flag: &str) -> Result<bk_trainer::sim::Randomisation> {
    match flag {
        "on" => Ok(bk_trainer::sim::Randomisation::default()),
        "off" => Ok(bk_trainer::sim::Randomisation::off()),
        path => json_file(
            path,
            || format!("--randomisation {path}: expected `on`, `off` or a readable JSON file"),
            "the ranges of a run's config.json `randomisation`",
        ),
    }
}

#[derive(Subcommand)]
enum Command {
    /// Print the G1 model, the joint table, the observation/action layouts and their hash.
    Model {
        /// Load this URDF instead of the built-in model; its joints must match the
        /// joint table exactly, otherwise every difference is listed and the command fails.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Write the URDF's description as Rust source (the built-in data format) to this file.
        #[arg(long, requires = "urdf")]
        emit_rust: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Fly a ball alone (gravity, drag, Magnus lift) from the origin along +x and report
    /// the top-view bow, heading change and lateral error at a target plane.
    Flight {
        /// Launch speed, m/s.
        #[arg(long)]
        speed: f64,
        /// Launch elevation, degrees (rotation about y; positive = upwards).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        elevation_deg: f64,
        /// Spin vector wx,wy,wz in rad/s (+z spin curves the ball towards +y).
        #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
        spin: String,
        /// Distance of the target plane x = distance, m.
        #[arg(long)]
        distance: f64,
        /// Fix the drag coefficient instead of the C_D(Re) model.
        #[arg(long)]
        cd: Option<f64>,
        /// Fix the lift coefficient instead of the C_L(S) model.
        #[arg(long)]
        cl: Option<f64>,
        /// Follow the ball over the pitch after it lands, as the evaluations do: it
        /// bounces on the G1 world's ground (restitution 0.6, friction 0.5) and rolls
        /// on to the target plane, instead of stopping where it first lands.
        #[arg(long)]
        over_the_pitch: bool,
        /// Print JSON (with the [t, x, y, z] samples) instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Fit the foot-ball contact parameters (restitution, its speed slope, friction,
    /// tangential restitution) to measured kicks by least squares (--data), or fit
    /// a named contact set to the published figures and write its residual table
    /// (--preset; the figures are carried in data/kick-calibration/).
    ///
    /// --data CSV: impact_speed_mps,impact_angle_deg,offset_m,foot_mass_kg,ball_speed_mps,ball_spin_radps,source
    Calibrate {
        /// Measurements.
        #[arg(long, required_unless_present = "preset", conflicts_with = "preset")]
        data: Option<PathBuf>,
        /// A named contact set to fit: `literature` (impacts.csv) or `paper`
        /// (g1-paper-responses.csv, with literature's restitution).
        #[arg(long, value_parser = ["literature", "paper"])]
        preset: Option<String>,
        /// The calibration data folder (impacts.csv, g1-paper-responses.csv);
        /// default: the tables carried in the repository and built into this
        /// binary (data/kick-calibration/).
        #[arg(long, value_name = "DIR", requires = "preset")]
        data_dir: Option<PathBuf>,
        /// With --preset: write the residual table (NAME.md) and the fit
        /// (NAME.json) to this folder.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Curvature radius of the foot's striking surface, m.
        #[arg(long, default_value_t = 0.05)]
        foot_radius: f64,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Cross-check the simulated actuators against MuJoCo (python3 with the
    /// `mujoco` package): per-joint step responses with the pelvis pinned and
    /// two scenarios under load, played in both engines; writes table.txt,
    /// crosscheck.json and one PNG per scenario (orange rapier, blue MuJoCo,
    /// dashed: the target) to --out.
    Crosscheck {
        /// The G1's MuJoCo model, its meshes/ beside it (not in this repository:
        /// ASAP's g1_29dof_anneal_23dof.xml from LeCAR-Lab/ASAP, or the G1 of
        /// unitreerobotics/unitree_mujoco).
        #[arg(
            long,
            default_value = "../shared/robots/g1/mjcf/g1_29dof_anneal_23dof.xml"
        )]
        mjcf: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "runs/crosscheck")]
        out: PathBuf,
    },
    /// Train the ordinary-kick prior (PPO on the imitation task) in a run folder:
    /// checkpoints, log.csv, curve.png; --resume continues a run bit-exactly.
    Prior {
        /// Run folder.
        #[arg(long, default_value = "runs/prior")]
        out: PathBuf,
        /// Settings: `cpu` (64 envs × 24 steps, for 2 cores) or `paper` (4,096 × 24).
        #[arg(long, default_value = "cpu")]
        preset: String,
        /// Iterations to reach.
        #[arg(long, default_value_t = 3000)]
        iterations: u64,
        /// Checkpoint every this many iterations.
        #[arg(long, default_value_t = 25)]
        checkpoint_every: u64,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Continue the run in --out from its checkpoint.
        #[arg(long)]
        resume: bool,
        /// Start a new run from this PPO checkpoint's networks, normaliser and
        /// optimiser state (fine-tuning an earlier prior) instead of from scratch.
        #[arg(long, conflicts_with = "resume")]
        init: Option<PathBuf>,
        /// With --init: set the policy's action std (exploration noise, every
        /// joint) to this instead of the checkpoint's; a smaller one trains
        /// the mean action the runtime runs more directly.
        #[arg(long, requires = "init")]
        init_action_std: Option<f32>,
        /// Domain randomisation: `on`, `off`, or a JSON file of ranges (the
        /// `randomisation` object of a run's config.json).
        #[arg(long, default_value = "on")]
        randomisation: String,
        /// Parallel environments (the preset's by default: 64 for `cpu`).
        #[arg(long)]
        envs: Option<usize>,
        /// Entropy bonus coefficient (the preset's by default: 0.01); lower
        /// lets the action noise shrink when fine-tuning. Give it again with
        /// --resume (the run's settings must match).
        #[arg(long)]
        entropy_coef: Option<f32>,
        /// Steps each environment collects per iteration (the preset's by
        /// default: 24); with --envs, the batch size.
        #[arg(long)]
        steps_per_env: Option<usize>,
        /// Minibatches per epoch (the preset's by default: 4); fewer gives
        /// larger, less noisy minibatches.
        #[arg(long)]
        minibatches: Option<usize>,
        /// The reward's weights and scales: a JSON file of the fields to change
        /// (the `weights` object of a run's config.json; the others keep their
        /// defaults). Give it again with --resume.
        #[arg(long)]
        weights: Option<PathBuf>,
        #[command(flatten)]
        contact: bk_trainer::ball::calibration::ContactArg,
        #[command(flatten)]
        feet: bk_trainer::motion::planting::FeetArg,
    },
    /// Write RUN/report.html: a prior, adaptation or comparison run's settings,
    /// tables, every figure inline and the commands that reproduce it (one
    /// self-contained file; `prior`, `adapt` and `compare` write it at their end).
    Report {
        /// The run folder.
        run: PathBuf,
    },
    /// Draw a prior run's training curve again from its log.csv and config.json
    /// (reward, right foot first, falls: three panels).
    Curve {
        /// The run folder (`bk-train prior --out`).
        run: PathBuf,
        /// Figure to write (default: RUN/curve.png, or .svg with --format svg).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Adapt the prior with RISE or one of its baselines (one seed) in a run folder:
    /// every candidate's checkpoint and bank responses, state.json, log.csv, final.bkp;
    /// --resume continues an interrupted run.
    Adapt {
        /// Method: rise, lp, no-ranking, no-feedback, direct (direct-final PPO) or
        /// direct-eval (PPO on the evaluation score).
        #[arg(long, default_value = "rise")]
        method: String,
        /// Run folder.
        #[arg(long, default_value = "runs/rise")]
        out: PathBuf,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        run: RunArgs,
        /// Continue the run in --out.
        #[arg(long)]
        resume: bool,
    },
    /// Run the paper's comparison: RISE, the LP curriculum, RISE w/o ranking, RISE w/o
    /// feedback and direct-final PPO over seeds under one budget; print Table tab:matched
    /// and Table tab:physical-outcomes; write comparison.json, responses-<method>.csv
    /// (for `bk-train score`) and the figures. Rerun to resume an interrupted comparison.
    Compare {
        /// Comparison folder.
        #[arg(long, default_value = "runs/compare")]
        out: PathBuf,
        /// Methods, comma-separated: the paper's five (rise, lp, no-ranking,
        /// no-feedback, direct: direct-final PPO) and direct-eval (PPO on the
        /// evaluation score itself, not a method of the paper).
        #[arg(
            long,
            default_value = "rise,lp,no-ranking,no-feedback,direct,direct-eval"
        )]
        methods: String,
        /// Seeds, comma-separated (the paper: 5; the cpu preset's default: 2).
        #[arg(long, default_value = "1,2")]
        seeds: String,
        #[command(flatten)]
        run: RunArgs,
        /// Matched evaluation contexts for the terminal policies.
        #[arg(long, default_value_t = 4096)]
        contexts: usize,
        /// Cluster runs: write a Slurm job-array script (DIR/compare.sbatch, one
        /// task per method × seed) and the grid's settings (--out's
        /// compare-config.json), then exit.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["task", "collect"])]
        emit_slurm: Option<PathBuf>,
        /// Run one task of the grid (method × seed, in the order the script
        /// lists) with --out's compare-config.json, and cache its evaluation.
        #[arg(long, value_name = "K", conflicts_with = "collect")]
        task: Option<usize>,
        /// Train nothing: evaluate and tabulate the runs in --out that have
        /// finished (with its compare-config.json when there is one).
        #[arg(long)]
        collect: bool,
        /// --emit-slurm: CPU cores per task.
        #[arg(long, default_value_t = 2)]
        cpus: u32,
        /// --emit-slurm: memory per task, GiB.
        #[arg(long, default_value_t = 8)]
        mem_gib: u32,
        /// --emit-slurm: wall-clock limit per task, hours.
        #[arg(long, default_value_t = 24)]
        hours: u32,
    },
    /// Retarget a human motion (`*.human.csv`: 24 SMPL joint positions) to the G1 by
    /// inverse kinematics; compare with the robot reference beside it.
    Retarget {
        /// Human motion CSV.
        #[arg(long)]
        human: PathBuf,
        /// Robot reference CSV to write.
        #[arg(long)]
        output: PathBuf,
        /// Robot reference to compare with (default: `X.robot.csv` beside `X.human.csv`, if present).
        #[arg(long)]
        compare: Option<PathBuf>,
    },
    /// Write a run's checkpoint as a frozen policy file (the runtime's format),
    /// and/or a policy as ONNX (normalisation + MLP, for onnxruntime or Netron).
    #[command(group(clap::ArgGroup::new("source").required(true)))]
    Export {
        /// Checkpoint (`checkpoint.bkppo` of a run) to freeze into --output,
        /// with the reference of the task it was trained on: contact set and
        /// reference feet from `NAME-config.json` beside `NAME.bkppo`, else
        /// the folder's config.json (a prior or an adaptation run's); the
        /// default task, with a note, without either.
        #[arg(long, group = "source")]
        checkpoint: Option<PathBuf>,
        /// Policy file to write from --checkpoint.
        #[arg(long, requires = "checkpoint")]
        output: Option<PathBuf>,
        /// An existing policy file to export as ONNX (instead of --checkpoint).
        #[arg(long, group = "source", requires = "onnx")]
        policy: Option<PathBuf>,
        /// Also write the policy as an ONNX model here.
        #[arg(long)]
        onnx: Option<PathBuf>,
    },
    /// Roll a frozen policy out on matched contexts (actor mean): summary,
    /// responses CSV and a top-view flight PNG.
    Play {
        /// Policy file.
        #[arg(long)]
        policy: PathBuf,
        /// Contexts (ball offsets within ±5 cm).
        #[arg(long, default_value_t = 64)]
        contexts: usize,
        /// Seed of the context bank.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
        /// Responses CSV to write (the format `bk-train score` reads).
        #[arg(long)]
        responses: Option<PathBuf>,
        /// Top-view PNG of up to 20 flights.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Start each episode at rest in the window's first pose (as on the
        /// robot) instead of with the reference's joint velocities.
        #[arg(long)]
        at_rest: bool,
        /// Evaluate on the nominal robot (`off`) or on robots, balls and
        /// sensors drawn as in training (`on`: friction, masses, gains,
        /// 0–20 ms action latency, pushes, noise), seeded by `--seed`.
        /// Or a JSON file of ranges (the `randomisation` object of a run's config.json).
        #[arg(long, default_value = "off")]
        randomisation: String,
        #[command(flatten)]
        contact: bk_trainer::ball::calibration::ContactArg,
        #[command(flatten)]
        feet: bk_trainer::motion::planting::FeetArg,
    },
    /// Play a kick reference through PD in the simulated world (pelvis pinned: no
    /// policy balances the robot yet) and report the kick's response and the
    /// ball's flight.
    Kick {
        /// Reference motion (`*.robot.csv`: pelvis pose and 23 joint angles).
        #[arg(long)]
        motion: PathBuf,
        /// Ball offset from its nominal place, x,y in metres (a matched context).
        #[arg(long, default_value = "0,0", allow_hyphen_values = true)]
        offset: String,
        /// Distance of the target plane for the flight, m.
        #[arg(long, default_value_t = 10.0)]
        distance: f64,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        contact: bk_trainer::ball::calibration::ContactArg,
    },
    /// Score kick responses with the paper's fixed evaluation protocol (Table II columns).
    ///
    /// The CSV has one row per seed and matched context:
    /// seed,context,e_patch_m,v_tan_mps,spin_radps,v_ball_mps,alignment,correct_foot[,spin_total_radps]
    /// (spin_radps: the sidespin; spin_total_radps: |ω|, taken as the sidespin when left out)
    Score {
        /// Responses to score.
        #[arg(long)]
        responses: PathBuf,
        /// A comparator's responses on the same (seed, context) rows: adds the win rate.
        #[arg(long)]
        against: Option<PathBuf>,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Bootstrap resamples for the 95 % interval.
        #[arg(long, default_value_t = 10_000)]
        resamples: usize,
        /// Bootstrap seed (same seed, same interval).
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

#[allow(clippy::too_many_arguments)]
fn flight(
    speed: f64,
    elevation_deg: f64,
    spin: &str,
    distance: f64,
    (cd, cl): (Option<f64>, Option<f64>),
    over_the_pitch: bool,
    json: bool,
) -> Result<()> {
    use bk_trainer::ball::BallParams;
    use bk_trainer::ball::aero::{AeroParams, DragModel, LiftModel};
    use bk_trainer::ball::flight::{FlightSettings, PATH_MAX_TIME_S, fly, launch, path};
    use bk_trainer::sim::BallSetup;
    let w: [f64; 3] = numbers(spin, "three numbers wx,wy,wz")
        .map_err(|e| anyhow::anyhow!("--spin {spin:?}: {e}"))?;
    for (name, v) in [
        ("--speed", speed),
        ("--distance", distance),
        ("--elevation-deg", elevation_deg),
    ] {
        anyhow::ensure!(v.is_finite(), "{name} must be finite");
    }
    anyhow::ensure!(w.iter().all(|x| x.is_finite()), "--spin must be finite");
    anyhow::ensure!(
        speed > 0.0 && speed <= 100.0,
        "--speed {speed}: allowed 0 < speed <= 100 m/s"
    );
    anyhow::ensure!(
        distance > 0.0 && distance <= 200.0,
        "--distance {distance}: allowed 0 < distance <= 200 m"
    );
    anyhow::ensure!(
        elevation_deg.abs() < 90.0,
        "--elevation-deg {elevation_deg}: allowed -90 < elevation < 90"
    );
    let ball = BallParams::default();
    let mut aero = AeroParams::default();
    if let Some(c) = cd {
        anyhow::ensure!(c.is_finite() && c >= 0.0, "--cd {c}: must be >= 0");
        aero.drag = DragModel::Constant(c);
    }
    if let Some(c) = cl {
        anyhow::ensure!(c.is_finite(), "--cl {c}: must be finite");
        aero.lift = LiftModel::Constant(c);
    }
    let settings = FlightSettings {
        target_x: distance,
        ground_z: ball.radius,
        // a ball rolling to a far plane takes longer than it flies
        max_time: if over_the_pitch {
            PATH_MAX_TIME_S
        } else {
            FlightSettings::default().max_time
        },
        ..FlightSettings::default()
    };
    let start = launch(speed, elevation_deg.to_radians(), ball.radius, w);
    let f = if over_the_pitch {
        path(
            &ball,
            &aero,
            &settings,
            &BallSetup::default().ground(),
            start,
        )
    } else {
        fly(&ball, &aero, &settings, start)
    };
    let spin_mag = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let cd0 = aero.drag_coefficient(aero.reynolds(speed, ball.radius));
    let cl0 = aero.lift_coefficient(ball.radius * spin_mag / speed);
    if json {
        let v = serde_json::json!({
            "mass_kg": ball.mass,
            "radius_m": ball.radius,
            "rho": aero.rho,
            "cd": cd0,
            "cl": cl0,
            "cd_model": if cd.is_some() { "constant" } else { "C_D(Re) drag crisis" },
            "cl_model": if cl.is_some() { "constant" } else { "C_L = 0.385 S^0.25" },
            "dt_s": settings.dt,
            "bow_m": f.bow_m,
            "heading_change_deg": f.heading_change_deg,
            "lateral_m": f.lateral_m,
            "flight_time_s": f.flight_time_s,
            "reached_target": f.reached_target,
            "bounces": f.bounces,
            "samples": f.samples,
        });
        println!("{v:#}");
    } else {
        println!(
            "{} after {:.3} s at x = {:.3} m{}: bow {:.4} m, heading change {:+.2} deg, lateral {:+.4} m (C_D {:.3}, C_L {:.3} at launch)",
            match (f.reached_target, over_the_pitch) {
                (true, _) => "reached the target plane",
                (false, false) => "landed",
                (false, true) => "stopped",
            },
            f.flight_time_s,
            f.end.p[0],
            if over_the_pitch {
                format!(", {} bounces", f.bounces)
            } else {
                String::new()
            },
            f.bow_m,
            f.heading_change_deg,
            f.lateral_m,
            cd0,
            cl0
        );
    }
    Ok(())
}

fn calibrate_preset(
    preset: &str,
    dir: Option<&std::path::Path>,
    out: Option<&std::path::Path>,
    json: bool,
) -> Result<()> {
    use bk_trainer::ball::calibration::{
        EMBEDDED_IMPACTS_CSV, EMBEDDED_PAPER_CSV, fit_literature, fit_paper, parse_impacts,
        parse_paper, read_impacts, read_paper, table,
    };
    const CARRIED: &str = "data/kick-calibration";
    let impacts = match dir {
        Some(dir) => read_impacts(&dir.join("impacts.csv"))?,
        None => parse_impacts(EMBEDDED_IMPACTS_CSV, &format!("{CARRIED}/impacts.csv"))?,
    };
    let literature = fit_literature(&impacts);
    let c = if preset == "paper" {
        let rows = match dir {
            Some(dir) => read_paper(&dir.join("g1-paper-responses.csv"))?,
            None => parse_paper(
                EMBEDDED_PAPER_CSV,
                &format!("{CARRIED}/g1-paper-responses.csv"),
            )?,
        };
        fit_paper(&rows, &literature.params)
    } else {
        literature
    };
    if let Some(out) = out {
        std::fs::create_dir_all(out).with_context(|| format!("--out {}", out.display()))?;
        let md = out.join(format!("{preset}.md"));
        std::fs::write(&md, table(&c)).with_context(|| format!("{}", md.display()))?;
        let js = out.join(format!("{preset}.json"));
        std::fs::write(&js, serde_json::to_string_pretty(&c)? + "\n")
            .with_context(|| format!("{}", js.display()))?;
        eprintln!("wrote {} and {}", md.display(), js.display());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        print!("{}", table(&c));
    }
    Ok(())
}

fn calibrate(data: &std::path::Path, foot_radius: f64, json: bool) -> Result<()> {
    use bk_trainer::ball::contact::ContactParams;
    use bk_trainer::ball::fit::{Setup, fit, predict, read};
    anyhow::ensure!(
        foot_radius.is_finite() && foot_radius > 0.0 && foot_radius < 1.0,
        "--foot-radius {foot_radius}: allowed 0 < r < 1 m"
    );
    let rows = read(data)?;
    let setup = Setup {
        foot_radius,
        ..Setup::default()
    };
    let report = fit(&rows, &setup, &ContactParams::default());
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let p = &report.params;
    println!(
        "fitted contact parameters on {} kicks ({} evaluations): restitution {:.4} - {:.5}/(m/s), floor {}, friction {:.3}, tangential restitution {:.3}",
        report.n,
        report.evaluations,
        p.restitution,
        p.restitution_slope,
        p.restitution_min,
        p.friction,
        p.tangential_restitution
    );
    println!(
        "rms residuals: ball speed {:.3} m/s, spin {:.3} rad/s",
        report.rms_speed, report.rms_spin
    );
    println!(
        "{:>8} {:>7} {:>7} {:>6} | {:>8} {:>8} | {:>8} {:>8} | source",
        "u m/s", "angle", "offset", "m_f", "v meas", "v model", "w meas", "w model"
    );
    for m in &rows {
        let (v, w) = predict(p, &setup, m);
        println!(
            "{:>8.2} {:>7.1} {:>7.3} {:>6.2} | {:>8.2} {:>8.2} | {:>8.2} {:>8.2} | {}",
            m.impact_speed,
            m.impact_angle_deg,
            m.offset,
            m.foot_mass,
            m.ball_speed,
            v,
            m.ball_spin,
            w,
            m.source
        );
    }
    Ok(())
}

fn kick(
    motion: &std::path::Path,
    offset: &str,
    distance: f64,
    json: bool,
    contact: bk_trainer::ball::calibration::ContactPreset,
) -> Result<()> {
    use bk_trainer::motion::Motion;
    use bk_trainer::sim::{Context, G1World, KickEnv, KickTask, WorldConfig};
    let o: [f64; 2] = numbers(offset, "two numbers x,y")
        .map_err(|e| anyhow::anyhow!("--offset {offset:?}: {e}"))?;
    anyhow::ensure!(
        o.iter().all(|v| v.is_finite() && v.abs() <= 0.5),
        "--offset must be within ±0.5 m"
    );
    anyhow::ensure!(
        distance.is_finite() && distance > 0.0 && distance <= 100.0,
        "--distance: allowed 0 < d <= 100 m"
    );
    let reference = Motion::read_robot_csv(motion)?;
    let world = WorldConfig {
        gains: G1World::standing_gains(),
        ..WorldConfig::default()
    };
    let task = std::sync::Arc::new(KickTask::new(
        Model::builtin_g1(),
        world,
        contact.ball_setup(),
        &reference,
        0.5,
        0.3,
    ));
    let mut env = KickEnv::reset(task.clone(), Context { ball_offset: o });
    env.world.set_root_pinned(true);
    while env.step(&[0.0; 23]).is_none() {}
    let response = env.response();
    let flight = env.flight(distance);
    if json {
        let v = serde_json::json!({
            "motion": motion.display().to_string(),
            "strike_frame": task.strike_frame,
            "window": [task.window.0, task.window.1],
            "ball_offset_m": o,
            "response": response,
            "flight": flight.as_ref().map(|f| serde_json::json!({
                "bow_m": f.bow_m,
                "heading_change_deg": f.heading_change_deg,
                "lateral_m": f.lateral_m,
                "flight_time_s": f.flight_time_s,
                "reached_target": f.reached_target,
            })),
        });
        println!("{v:#}");
        return Ok(());
    }
    println!(
        "{}: reference strike at frame {} (50 Hz), episode frames {}..{}, ball offset ({:+.3}, {:+.3}) m, contact {contact}",
        motion.display(),
        task.strike_frame,
        task.window.0,
        task.window.1,
        o[0],
        o[1]
    );
    match (response, flight) {
        (Some(r), Some(f)) => {
            println!(
                "response: patch error {:.3} m, tangential speed {:.2} m/s, sidespin {:.2} rad/s (|ω| {:.2}), ball speed {:.2} m/s, alignment {:.3}, correct foot {}",
                r.e_patch, r.v_tan, r.spin, r.spin_total, r.v_ball, r.alignment, r.correct_foot
            );
            println!(
                "flight: {} after {:.3} s, bow {:.3} m, heading change {:+.2} deg, lateral {:+.3} m",
                if f.reached_target {
                    format!("reached {distance} m")
                } else {
                    "landed".to_string()
                },
                f.flight_time_s,
                f.bow_m,
                f.heading_change_deg,
                f.lateral_m
            );
        }
        _ => println!("no foot touched the ball in the kick window"),
    }
    Ok(())
}

fn score(
    responses: &std::path::Path,
    against: Option<&std::path::Path>,
    json: bool,
    bootstrap: BootstrapConfig,
) -> Result<()> {
    let table = ResponseTable::read(responses)?;
    let mine = table.responses();
    let other = match against {
        None => None,
        Some(path) => {
            let other = ResponseTable::read(path)?;
            let pairs = table.match_with(&other)?;
            let theirs: Vec<_> = pairs.iter().map(|&j| other.rows[j].response).collect();
            Some((other, theirs))
        }
    };
    let (c, th) = (EvalConstants::default(), Thresholds::default());
    let s = summarize(
        &mine,
        other.as_ref().map(|(_, t)| t.as_slice()),
        &c,
        &th,
        &bootstrap,
    );
    if json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    let name = |p: &std::path::Path| {
        p.file_stem()
            .map_or("responses".into(), |s| s.to_string_lossy().into_owned())
    };
    // As in Table II, the win rate of the first method stands in the comparator's row.
    let mut rows = vec![(name(responses), Summary { win_pct: None, ..s })];
    if let Some((_, theirs)) = &other {
        let o = summarize(theirs, None, &c, &th, &bootstrap);
        rows.push((
            name(against.expect("comparator given")),
            Summary {
                win_pct: s.win_pct,
                ..o
            },
        ));
    }
    let width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(6).max(6);
    println!(
        "fixed evaluation score (eq:common-score), J_max = {}; {} rows; 95% bootstrap CI, {} resamples, seed {}",
        c.j_max(),
        s.n,
        bootstrap.resamples,
        bootstrap.seed
    );
    println!("{}", table_header(width, "1st win (%)"));
    for (n, r) in &rows {
        println!("{}", table_row(n, r, width));
    }
    if let Some(w) = s.win_pct {
        println!(
            "{} beats {} on {w:.2}% of matched contexts",
            rows[0].0, rows[1].0
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn prior_cmd(
    out: &std::path::Path,
    preset: &str,
    iterations: u64,
    checkpoint_every: u64,
    seed: u64,
    resume: bool,
    init: Option<PathBuf>,
    init_action_std: Option<f32>,
    randomisation_flag: &str,
    envs: Option<usize>,
    entropy_coef: Option<f32>,
    steps_per_env: Option<usize>,
    minibatches: Option<usize>,
    weights: Option<&std::path::Path>,
    contact: bk_trainer::ball::calibration::ContactPreset,
    feet: bk_trainer::motion::planting::ReferenceFeet,
    fmt: bk_trainer::report::plot::Format,
) -> Result<()> {
    use bk_trainer::experiment::prior::{PriorConfig, train};
    use bk_trainer::learning::ppo::PpoConfig;
    let ppo = match preset {
        "cpu" => PpoConfig::cpu(),
        "paper" => PpoConfig::paper(),
        other => anyhow::bail!("--preset {other:?}: expected `cpu` or `paper`"),
    };
    anyhow::ensure!(
        checkpoint_every > 0,
        "--checkpoint-every must be at least 1"
    );
    anyhow::ensure!(envs != Some(0), "--envs must be at least 1");
    let num_envs = envs.unwrap_or(ppo.num_envs);
    let entropy_coef = entropy_coef.unwrap_or(ppo.entropy_coef);
    anyhow::ensure!(
        entropy_coef.is_finite() && entropy_coef >= 0.0,
        "--entropy-coef {entropy_coef}: expected a finite value ≥ 0"
    );
    if let Some(std) = init_action_std {
        anyhow::ensure!(
            std.is_finite() && std > 0.0,
            "--init-action-std {std}: expected a finite value > 0"
        );
    }
    let steps_per_env = steps_per_env.unwrap_or(ppo.steps_per_env);
    let minibatches = minibatches.unwrap_or(ppo.minibatches);
    anyhow::ensure!(steps_per_env > 0, "--steps-per-env must be at least 1");
    anyhow::ensure!(
        minibatches > 0 && minibatches <= num_envs * steps_per_env,
        "--minibatches {minibatches}: expected 1 ..= {} (environments × steps)",
        num_envs * steps_per_env
    );
    let cfg = PriorConfig {
        ppo: PpoConfig {
            seed,
            num_envs,
            entropy_coef,
            steps_per_env,
            minibatches,
            ..ppo
        },
        iterations,
        checkpoint_every,
        context_range: 0.05,
        randomisation: randomisation(randomisation_flag)?,
        init: init.map(|p| p.display().to_string()),
        init_action_std,
        weights: match weights {
            Some(path) => imitation_weights(path)?,
            None => Default::default(),
        },
        contact,
        feet,
    };
    let stop = stop_flag()?;
    let bar = bar(iterations);
    let samples = (cfg.ppo.num_envs * cfg.ppo.steps_per_env) as f64;
    let ppo = train(
        out,
        &cfg,
        resume,
        |s, t| {
            bar.set_position(s.iteration);
            let pct = |n: u64| 100.0 * n as f64 / t.episodes.max(1) as f64;
            bar.set_message(format!(
                "reward {:.3}, episode {:.1} steps, right foot {:.0} %, falls {:.0} %, KL {:.4}, {:.0} samples/s",
                s.mean_reward,
                s.mean_episode_length,
                pct(t.right),
                pct(t.falls),
                s.kl,
                samples / (s.collect_s + s.update_s)
            ));
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish();
    let png = out.join(format!("curve.{}", fmt.extension()));
    bk_trainer::experiment::prior::plot_curve(out, &png)?;
    let report = bk_trainer::report::run_page::write(out)?;
    use bk_trainer::experiment::prior::CURVE_WINDOW;
    println!(
        "{} iterations; checkpoint {}; curve {} (per {CURVE_WINDOW} iterations: mean reward, right-foot-first %, fall % of the episodes that ended); report {}",
        ppo.iteration,
        out.join("checkpoint.bkppo").display(),
        png.display(),
        report.display()
    );
    Ok(())
}

fn crosscheck(
    mjcf: &std::path::Path,
    out: &std::path::Path,
    fmt: bk_trainer::report::plot::Format,
) -> Result<()> {
    use bk_trainer::sim::mujoco::{cross_check, table, tilt};
    anyhow::ensure!(
        mjcf.is_file(),
        "--mjcf {}: no such file ({})",
        mjcf.display(),
        bk_trainer::sim::mujoco::MJCF_SOURCES
    );
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let checks = cross_check(mjcf)?;
    let text = table(&checks);
    print!("{text}");
    std::fs::write(out.join("table.txt"), &text)?;
    std::fs::write(
        out.join("crosscheck.json"),
        serde_json::to_vec(&checks.iter().map(|c| &c.difference).collect::<Vec<_>>())?,
    )?;
    for (i, c) in checks.iter().enumerate() {
        let dt = c.scenario.tick_dt;
        let series = |f: &dyn Fn(usize) -> f64, n: usize| -> Vec<(f64, f64)> {
            (0..n).map(|k| ((k + 1) as f64 * dt, f(k))).collect()
        };
        let n = c.rapier.q.len().min(c.mujoco.q.len());
        use bk_trainer::report::plot::{Figure, Series, Style};
        let gains = if i < bk_shared::joints::NUM_JOINTS {
            "the joint table's gains"
        } else {
            "the standing gains (the table's cannot hold it up)"
        };
        let caption = format!(
            "explicit PD at {gains}, physics {:.1} ms, ticks {:.1} ms; MuJoCo on {}",
            c.scenario.physics_dt * 1e3,
            dt * 1e3,
            mjcf.file_name()
                .map_or(mjcf, std::path::Path::new)
                .display()
        );
        let (name, fig) = if i < bk_shared::joints::NUM_JOINTS {
            let joint = bk_shared::joints::JOINTS[i].name;
            let target = c.scenario.commands[0].q[i] as f64;
            (
                format!("step-{joint}.{}", fmt.extension()),
                Figure::new(
                    format!("Step response, pelvis pinned: {joint}"),
                    "time (s)",
                    "joint angle (rad)",
                )
                .with(Series::new(
                    "rapier",
                    series(&|k| c.rapier.q[k][i], n),
                    Style::Line,
                    0,
                ))
                .with(Series::new(
                    "MuJoCo",
                    series(&|k| c.mujoco.q[k][i], n),
                    Style::Line,
                    1,
                ))
                .mark(target, "target"),
            )
        } else {
            let (tag, what) = if i == bk_shared::joints::NUM_JOINTS {
                ("one-foot", "standing on one foot")
            } else {
                ("squat", "squat on both feet")
            };
            (
                format!("load-{tag}.{}", fmt.extension()),
                Figure::new(
                    format!("Under load, {what}: pelvis height and tilt"),
                    "time (s)",
                    "height (m) / tilt (rad)",
                )
                .with(Series::new(
                    "rapier height",
                    series(&|k| c.rapier.base_position[k][2], n),
                    Style::Line,
                    0,
                ))
                .with(Series::new(
                    "MuJoCo height",
                    series(&|k| c.mujoco.base_position[k][2], n),
                    Style::Line,
                    1,
                ))
                .with(Series::new(
                    "rapier tilt",
                    series(&|k| tilt(&c.rapier.base_quat[k]), n),
                    Style::Line,
                    2,
                ))
                .with(Series::new(
                    "MuJoCo tilt",
                    series(&|k| tilt(&c.mujoco.base_quat[k]), n),
                    Style::Line,
                    3,
                )),
            )
        };
        fig.caption(caption).write(&out.join(&name))?;
    }
    println!(
        "wrote {}: table.txt, crosscheck.json, step-<joint>.png (joint angle over 0.4 s, rapier and MuJoCo, the target), load-*.png (pelvis height and tilt)",
        out.display()
    );
    Ok(())
}

fn stop_flag() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).context("signal handler")?;
    }
    Ok(stop)
}

fn bar(len: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} it ({eta} left) {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

/// Runs one adaptation with a progress bar; prints each round.
fn adapt_run(
    out: &std::path::Path,
    cfg: &bk_trainer::experiment::adapt::AdaptConfig,
    prior: &std::path::Path,
    resume: bool,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<bk_trainer::experiment::adapt::AdaptState> {
    use bk_trainer::experiment::adapt::{Progress, run};
    let bar = bar(cfg.budget_iterations);
    bar.suspend(|| {
        println!(
            "{} (seed {}) in {}: {} rounds of {} PPO iterations, bank {} contexts",
            cfg.method.label(),
            cfg.seed,
            out.display(),
            cfg.budget_iterations / cfg.inner_iterations,
            cfg.inner_iterations,
            cfg.bank_size
        )
    });
    let state = run(
        out,
        cfg,
        prior,
        resume,
        |p| match p {
            Progress::Iteration {
                round,
                stats,
                tally,
                used,
                ..
            } => {
                bar.set_position(used);
                let pct = |n: u64| 100.0 * n as f64 / tally.episodes.max(1) as f64;
                bar.set_message(format!(
                    "round {round}: reward {:.3}, right foot {:.0} %, falls {:.0} %, ball {:.2} m/s",
                    stats.mean_reward,
                    pct(tally.right),
                    pct(tally.falls),
                    tally.right_speed_sum / tally.right.max(1) as f64
                ));
            }
            Progress::Round(r) => bar.suspend(|| println!("{r}")),
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish_and_clear();
    Ok(state)
}

/// How `compare` spreads its grid over a cluster (`--emit-slurm`, `--task`, `--collect`).
struct Grid {
    emit_slurm: Option<PathBuf>,
    task: Option<usize>,
    collect: bool,
    resources: bk_trainer::experiment::compare::slurm::SlurmResources,
}

fn compare_cmd(
    out: &std::path::Path,
    methods: &str,
    seeds: &str,
    run: &RunArgs,
    contexts: usize,
    grid: &Grid,
    fmt: bk_trainer::report::plot::Format,
) -> Result<()> {
    use bk_trainer::experiment::adapt::{Method, Progress};
    use bk_trainer::experiment::compare::slurm::{GridFile, slurm_script};
    use bk_trainer::experiment::compare::{
        CompareConfig, CompareProgress, Scope, compare, run_task, tasks,
    };
    use bk_trainer::report::comparison::{figures, tables};
    let methods = methods
        .split(',')
        .map(|m| {
            Method::from_name(m.trim()).with_context(|| {
                format!("--methods: {m:?} is not one of rise, lp, no-ranking, no-feedback, direct, direct-eval")
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let seeds = seeds
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<u64>()
                .with_context(|| format!("--seeds: {s:?} is not a whole number"))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut cfg = CompareConfig {
        template: run.config(Method::Rise, 0)?,
        methods,
        seeds,
        eval_contexts: contexts,
        eval_seed: 2026,
    };
    let mut prior = run.prior.clone();
    // A task or a collection uses the settings the grid was started with.
    if grid.task.is_some() || grid.collect {
        match GridFile::read(out)? {
            Some(g) => {
                println!(
                    "settings from {} (the options given here are not used)",
                    out.join(GridFile::NAME).display()
                );
                (cfg, prior) = (g.config, g.prior);
            }
            None if grid.task.is_some() => anyhow::bail!(
                "--task: no {} in {}: write the grid's settings with --emit-slurm first",
                GridFile::NAME,
                out.display()
            ),
            None => {}
        }
    }
    let (inner, budget, bank) = (
        cfg.template.inner_iterations,
        cfg.template.budget_iterations,
        cfg.template.bank_size,
    );
    let contexts = cfg.eval_contexts;
    if let Some(dir) = &grid.emit_slurm {
        // Paths as given: relative ones stay relative to the folder this ran
        // in (the script says to submit from there), so a grid committed from
        // a repository's root runs from any clone's root.
        GridFile {
            config: cfg.clone(),
            prior: prior.clone(),
        }
        .write(out)?;
        std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
        let exe = std::env::current_exe().context("locating bk-train")?;
        let exe = std::env::current_dir()
            .ok()
            .and_then(|cwd| {
                exe.strip_prefix(&cwd)
                    .ok()
                    .map(|rel| Path::new(".").join(rel))
            })
            .unwrap_or(exe);
        let script = dir.join("compare.sbatch");
        std::fs::write(
            &script,
            slurm_script(out, &cfg, &exe, &grid.resources, &script),
        )
        .with_context(|| format!("writing {}", script.display()))?;
        println!(
            "{}: a job array of {} tasks ({} methods × {} seeds), {} cores, {} GiB, {} h each; settings in {}",
            script.display(),
            tasks(&cfg).len(),
            cfg.methods.len(),
            cfg.seeds.len(),
            grid.resources.cpus,
            grid.resources.mem_gib,
            grid.resources.hours,
            out.join(GridFile::NAME).display()
        );
        println!(
            "submit: sbatch {}; then: bk-train compare --out {} --collect",
            script.display(),
            out.display()
        );
        return Ok(());
    }
    let stop = stop_flag()?;
    if let Some(k) = grid.task {
        let (method, seed) = *tasks(&cfg).get(k).with_context(|| {
            format!(
                "--task {k}: the grid has {} tasks (0 to {})",
                tasks(&cfg).len(),
                tasks(&cfg).len().saturating_sub(1)
            )
        })?;
        println!("task {k}: {} seed {seed}", method.label());
        let bar = bar(budget);
        let r = run_task(
            out,
            &cfg,
            &prior,
            k,
            |p| match p {
                CompareProgress::Run(Progress::Iteration {
                    round, stats, used, ..
                }) => {
                    bar.set_position(used);
                    bar.set_message(format!("round {round}: reward {:.3}", stats.mean_reward));
                }
                CompareProgress::Run(Progress::Round(r)) => bar.suspend(|| println!("  {r}")),
                CompareProgress::Evaluating(..) => {
                    bar.set_message(format!("evaluating on {contexts} contexts"))
                }
                CompareProgress::Start(..) => {}
            },
            || stop.load(std::sync::atomic::Ordering::Relaxed),
        )?;
        bar.finish_and_clear();
        match r {
            Some(r) => println!(
                "task {k} finished ({}): {} rounds, {} accepted; evaluation cached in {}",
                r.finished,
                r.rounds,
                r.accepted,
                bk_trainer::experiment::compare::run_dir(out, method, seed).display()
            ),
            None => println!("task {k} interrupted; run it again to continue"),
        }
        return Ok(());
    }
    if !grid.collect {
        GridFile {
            config: cfg.clone(),
            prior: prior.clone(),
        }
        .write(out)?;
    }
    println!(
        "{} method(s) × {} seed(s){}, {budget} PPO iterations each in rounds of {inner}, bank {bank}, {contexts} evaluation contexts",
        cfg.methods.len(),
        cfg.seeds.len(),
        if cfg.seeds.len() < 5 {
            " (the paper: 5 seeds)"
        } else {
            ""
        }
    );
    let total = budget * (cfg.methods.len() * cfg.seeds.len()) as u64;
    let bar = bar(total);
    let mut done_runs = 0u64;
    let scope = if grid.collect {
        Scope::Collect
    } else {
        Scope::All
    };
    let result = compare(
        out,
        &cfg,
        &prior,
        scope,
        |p| match p {
            CompareProgress::Start(m, s) => {
                bar.set_position(done_runs * budget);
                done_runs += 1;
                bar.suspend(|| println!("{} seed {s}", m.label()));
            }
            CompareProgress::Evaluating(m, s) => bar.set_message(format!(
                "evaluating {} seed {s} on {contexts} contexts",
                m.label()
            )),
            CompareProgress::Run(Progress::Iteration {
                round, stats, used, ..
            }) => {
                bar.set_position((done_runs - 1) * budget + used);
                bar.set_message(format!("round {round}: reward {:.3}", stats.mean_reward));
            }
            CompareProgress::Run(Progress::Round(r)) => bar.suspend(|| println!("  {r}")),
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish_and_clear();
    let Some(c) = result else {
        println!("interrupted; run the same command again to continue");
        return Ok(());
    };
    let text = tables(&c);
    print!("{text}");
    std::fs::write(out.join("tables.txt"), &text)
        .with_context(|| format!("writing {}", out.join("tables.txt").display()))?;
    for (p, what) in figures(out, &c, fmt)? {
        println!("{}: {what}", p.display());
    }
    println!(
        "{}: both tables as JSON; responses-<method>.csv: every (seed, context) row for `bk-train score`",
        out.join("comparison.json").display()
    );
    println!(
        "report: {}",
        bk_trainer::report::run_page::write(out)?.display()
    );
    Ok(())
}

fn retarget_cmd(
    human: &std::path::Path,
    output: &std::path::Path,
    compare: Option<&std::path::Path>,
) -> Result<()> {
    use bk_trainer::motion::retarget::{HumanMotion, joint_rms, retarget, to_robot_csv};
    let h = HumanMotion::read(human)?;
    let model = Model::builtin_g1();
    let (m, report) = retarget(&model, &h);
    std::fs::write(output, to_robot_csv(&m))
        .with_context(|| format!("writing {}", output.display()))?;
    println!(
        "retargeted {} frames: scale {:.3}, key-point RMS after IK {:.3} m -> {}",
        m.frames.len(),
        report.scale,
        report.keypoint_rms_m,
        output.display()
    );
    let beside = human
        .to_str()
        .filter(|s| s.ends_with(".human.csv"))
        .map(|s| PathBuf::from(s.replace(".human.csv", ".robot.csv")));
    let reference = compare.map(PathBuf::from).or(beside.filter(|p| p.exists()));
    if let Some(r) = reference {
        let other = bk_trainer::motion::Motion::read_robot_csv(&r)?;
        let rms = joint_rms(&m, &other);
        println!("per-joint RMS difference from {} (rad):", r.display());
        for (t, v) in rms.iter().enumerate() {
            println!("  {:<28} {v:.3}", bk_shared::joints::JOINTS[t].name);
        }
        println!(
            "  {:<28} {:.3}",
            "mean",
            rms.iter().sum::<f64>() / rms.len() as f64
        );
    }
    Ok(())
}

fn export_cmd(
    checkpoint: Option<&std::path::Path>,
    output: Option<&std::path::Path>,
    policy: Option<&std::path::Path>,
    onnx: Option<&std::path::Path>,
) -> Result<()> {
    let bytes = match (checkpoint, policy) {
        (Some(checkpoint), _) => {
            let ppo = bk_trainer::learning::ppo::Ppo::load(checkpoint)?;
            // The task the checkpoint was trained on (contact set, reference
            // feet): its run's settings beside it, else the default, said so.
            let task = match bk_trainer::experiment::prior::task_of_checkpoint(checkpoint)? {
                Some((task, from)) => {
                    println!("task from {}", from.display());
                    task
                }
                None => {
                    eprintln!(
                        "note: no run settings beside {} (NAME-config.json or config.json): \
                         the default task (retargeted feet, legacy contact)",
                        checkpoint.display()
                    );
                    bk_trainer::learning::imitation::default_task()
                }
            };
            let bytes = bk_trainer::experiment::prior::export(&ppo, &task)?;
            let Some(output) = output else {
                anyhow::bail!("--checkpoint needs --output (the policy file to write)");
            };
            std::fs::write(output, &bytes)
                .with_context(|| format!("writing {}", output.display()))?;
            println!(
                "wrote {} ({} bytes): actor {:?}, {} reference frames at 50 Hz, iteration {}",
                output.display(),
                bytes.len(),
                ppo.actor.widths,
                task.window.1 - task.window.0 + 1,
                ppo.iteration
            );
            bytes
        }
        (None, Some(policy)) => {
            std::fs::read(policy).with_context(|| format!("reading {}", policy.display()))?
        }
        (None, None) => anyhow::bail!("give --checkpoint or --policy"),
    };
    if let Some(onnx) = onnx {
        let from = policy
            .or(output)
            .unwrap_or(std::path::Path::new("checkpoint"));
        let model = bk_trainer::export::onnx::policy_to_onnx(&bytes)
            .with_context(|| format!("exporting {} as ONNX", from.display()))?;
        std::fs::write(onnx, &model).with_context(|| format!("writing {}", onnx.display()))?;
        println!(
            "wrote {} ({} bytes): ONNX opset {}, input obs [batch, {}], output action [batch, {}]",
            onnx.display(),
            model.len(),
            bk_trainer::export::onnx::OPSET,
            bk_shared::observation::OBS_DIM,
            bk_shared::action::ACTION_DIM
        );
    }
    Ok(())
}

/// Where `play` kicks: the start, the robots and balls drawn, the contact set.
struct PlayConditions {
    at_rest: bool,
    randomisation: bk_trainer::sim::Randomisation,
    contact: bk_trainer::ball::calibration::ContactPreset,
    feet: bk_trainer::motion::planting::ReferenceFeet,
}

fn play_cmd(
    policy: &std::path::Path,
    contexts: usize,
    seed: u64,
    responses: Option<&std::path::Path>,
    png: Option<&std::path::Path>,
    conditions: &PlayConditions,
) -> Result<()> {
    use bk_trainer::experiment::adapt::{responses_csv, scored_response};
    use bk_trainer::rise::Response;
    let PlayConditions {
        at_rest,
        randomisation,
        contact,
        feet,
    } = conditions;
    let at_rest = *at_rest;
    let bytes = std::fs::read(policy).with_context(|| format!("reading {}", policy.display()))?;
    let task = bk_trainer::learning::imitation::task(*contact, *feet);
    let bank = bk_trainer::sim::Context::bank(contexts, seed, 0.05);
    let scale = if at_rest { 0.0 } else { 1.0 };
    let episodes = bk_trainer::experiment::prior::evaluate_policy_varied(
        &bytes,
        &task,
        &bank,
        scale,
        randomisation,
        seed,
        0.0,
    )
    .with_context(|| format!("{}", policy.display()))?;
    println!("{}", bk_trainer::experiment::prior::summary(&episodes));
    if let Some(path) = responses {
        let r = task.ball.ball.radius;
        let rows: Vec<Response> = episodes.iter().map(|e| scored_response(e, r)).collect();
        std::fs::write(path, responses_csv(seed, &rows))
            .with_context(|| format!("writing {}", path.display()))?;
        println!("responses: {}", path.display());
    }
    if let Some(path) = png {
        let flights: Vec<Vec<[f64; 4]>> = episodes
            .iter()
            .filter_map(|e| e.flight.as_ref().map(|f| f.samples.clone()))
            .take(20)
            .collect();
        bk_trainer::report::plot::top_view(
            &format!("Ball paths from above: {}", policy.display()),
            &format!(
                "{} of {} kicks, contexts seed {seed}{}, randomisation {}, contact {contact}",
                flights.len(),
                episodes.len(),
                if at_rest { ", from rest" } else { "" },
                randomisation.label()
            ),
            &[("ball path", 0, &flights[..])],
            path,
        )?;
        println!("top view (kick direction +x): {}", path.display());
    }
    Ok(())
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    let fmt = bk_trainer::report::plot::Format::parse(&cli.format)
        .context("--format: expected png or svg")?;
    match cli.command {
        Command::Prior {
            out,
            preset,
            iterations,
            checkpoint_every,
            seed,
            resume,
            init,
            init_action_std,
            randomisation: r,
            envs,
            entropy_coef,
            steps_per_env,
            minibatches,
            weights,
            contact,
            feet,
        } => prior_cmd(
            &out,
            &preset,
            iterations,
            checkpoint_every,
            seed,
            resume,
            init,
            init_action_std,
            &r,
            envs,
            entropy_coef,
            steps_per_env,
            minibatches,
            weights.as_deref(),
            contact.set,
            feet.set,
            fmt,
        )?,
        Command::Export {
            checkpoint,
            output,
            policy,
            onnx,
        } => export_cmd(
            checkpoint.as_deref(),
            output.as_deref(),
            policy.as_deref(),
            onnx.as_deref(),
        )?,
        Command::Compare {
            out,
            methods,
            seeds,
            run,
            contexts,
            emit_slurm,
            task,
            collect,
            cpus,
            mem_gib,
            hours,
        } => {
            let grid = Grid {
                emit_slurm,
                task,
                collect,
                resources: bk_trainer::experiment::compare::slurm::SlurmResources {
                    cpus,
                    mem_gib,
                    hours,
                },
            };
            compare_cmd(&out, &methods, &seeds, &run, contexts, &grid, fmt)?
        }
        Command::Adapt {
            method,
            out,
            seed,
            run,
            resume,
        } => {
            use bk_trainer::experiment::adapt::Method;
            let m = Method::from_name(&method).with_context(|| {
                format!("--method {method:?}: expected rise, lp, no-ranking, no-feedback, direct or direct-eval")
            })?;
            let cfg = run.config(m, seed)?;
            let stop = stop_flag()?;
            let s = adapt_run(&out, &cfg, &run.prior, resume, &stop)?;
            match &s.finished {
                Some(reason) => println!(
                    "finished ({reason}) after {} rounds, {} accepted; final policy {}",
                    s.rounds.len(),
                    s.accepted().count(),
                    out.join("final.bkp").display()
                ),
                None => println!(
                    "interrupted after {} rounds; --resume continues",
                    s.rounds.len()
                ),
            }
            println!(
                "report: {}",
                bk_trainer::report::run_page::write(&out)?.display()
            );
        }
        Command::Retarget {
            human,
            output,
            compare,
        } => retarget_cmd(&human, &output, compare.as_deref())?,
        Command::Play {
            policy,
            contexts,
            seed,
            responses,
            png,
            at_rest,
            randomisation: r,
            contact,
            feet,
        } => play_cmd(
            &policy,
            contexts,
            seed,
            responses.as_deref(),
            png.as_deref(),
            &PlayConditions {
                at_rest,
                randomisation: randomisation(&r)?,
                contact: contact.set,
                feet: feet.set,
            },
        )?,
        Command::Kick {
            motion,
            offset,
            distance,
            json,
            contact,
        } => kick(&motion, &offset, distance, json, contact.set)?,
        Command::Calibrate {
            data,
            preset,
            data_dir,
            out,
            foot_radius,
            json,
        } => match (data, preset) {
            (Some(data), _) => calibrate(&data, foot_radius, json)?,
            (None, Some(preset)) => {
                calibrate_preset(&preset, data_dir.as_deref(), out.as_deref(), json)?
            }
            (None, None) => anyhow::bail!("calibrate: give --data FILE or --preset NAME"),
        },
        Command::Crosscheck { mjcf, out } => crosscheck(&mjcf, &out, fmt)?,
        Command::Report { run } => {
            println!(
                "report: {}",
                bk_trainer::report::run_page::write(&run)?.display()
            );
        }
        Command::Curve { run, out } => {
            let path = out.unwrap_or_else(|| run.join(format!("curve.{}", fmt.extension())));
            bk_trainer::experiment::prior::plot_curve(&run, &path)?;
            println!("curve: {}", path.display());
        }
        Command::Flight {
            speed,
            elevation_deg,
            spin,
            distance,
            cd,
            cl,
            over_the_pitch,
            json,
        } => flight(
            speed,
            elevation_deg,
            &spin,
            distance,
            (cd, cl),
            over_the_pitch,
            json,
        )?,
        Command::Score {
            responses,
            against,
            json,
            resamples,
            seed,
        } => {
            anyhow::ensure!(resamples > 0, "--resamples must be at least 1");
            let bootstrap = BootstrapConfig {
                resamples,
                seed,
                ..BootstrapConfig::default()
            };
            score(&responses, against.as_deref(), json, bootstrap)?;
        }
        Command::Model {
            urdf,
            emit_rust,
            json,
        } => {
            let model = match &urdf {
                None => Model::builtin_g1(),
                Some(path) => {
                    let desc = RobotDescription::from_urdf_file(path)?;
                    if let Some(out) = &emit_rust {
                        std::fs::write(out, desc.to_rust(&path.display().to_string()))
                            .with_context(|| format!("writing {}", out.display()))?;
                        eprintln!("wrote {}", out.display());
                    }
                    Model::g1_from_description(&desc)?
                }
            };
            if json {
                println!("{:#}", model::model_json(&model));
            } else {
                print!("{}", model::model_report(&model));
            }
        }
    }
    Ok(())
}
