//! `bk-sim2sim`: one kick of a policy through the runtime's own controller, in
//! lock-step with our rapier G1 and with MuJoCo's (ASAP's MJCF), gantry start
//! as in `bk-demo`; prints both engines' figures side by side (JSON with --json).

use anyhow::{Context, Result};
use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML};
use bk_tools::sim2sim::Engine;
use bk_tools::sim2sim::{Mujoco, Plant, Rapier, run_traced, trace_header};
use clap::Parser;
use std::io::Write;
use std::path::PathBuf;

/// Sim-to-sim: the same policy and runtime against rapier and MuJoCo.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// The policy file.
    #[arg(long, default_value = "policies/banana_kick.bkp")]
    policy: PathBuf,
    /// The G1's MuJoCo model, its meshes/ beside it (not in this repository:
    /// ASAP's g1_29dof_anneal_23dof.xml from LeCAR-Lab/ASAP, or the G1 of
    /// unitreerobotics/unitree_mujoco); needs python3 with `mujoco`.
    #[arg(
        long,
        default_value = "../shared/robots/g1/mjcf/g1_29dof_anneal_23dof.xml"
    )]
    mjcf: PathBuf,
    /// Control ticks (200 Hz): soft start 1 s, then the kick and the stand.
    #[arg(long, default_value_t = 1000)]
    ticks: u64,
    /// Deployment configuration whose controller settings the runtime uses
    /// (default: the embedded simulated deployment, `g1-sim.toml`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Only this engine: `rapier` or `mujoco`.
    #[arg(long, value_enum)]
    only: Option<Engine>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Write each engine's per-tick trace (mode, faults, pelvis, commanded and
    /// measured joint angles, torques) to DIR/<engine>.csv (with --held-out:
    /// each run's to DIR/<setting>-<seed>.csv).
    #[arg(long, value_name = "DIR")]
    trace: Option<PathBuf>,
    /// Write a figure of both engines' pelvis height and tilt after the
    /// release here (PNG, or SVG for a `.svg` name).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// rapier's ground contact natural frequency, Hz (default: the world's,
    /// 240; MuJoCo's default contact behaves like roughly 40-50).
    #[arg(long, value_name = "HZ")]
    rapier_contact_hz: Option<f32>,
    /// rapier's solver iterations per 5 ms step (default: the world's).
    #[arg(long, value_name = "N")]
    rapier_solver_iterations: Option<usize>,
    #[command(flatten)]
    contact: bk_trainer::ball::calibration::ContactArg,
    /// Run MuJoCo alone under each setting of `MUJOCO_SWEEP` (the default,
    /// no-slip, elliptic cone, contact time constants 0.005 / 0.01 / 0.03 s,
    /// implicitfast) and print whether the robot stays up in each: a stand
    /// that holds in one setting only is luck, not robustness.
    #[arg(long)]
    mujoco_sweep: bool,
    /// Run the held-out evaluation (`bk_tools::sim2sim::held_out`): MuJoCo
    /// with the MJCF's own contact geometry and no copied actuator terms,
    /// MuJoCo's own set-down, ball offsets, latency and friction, each setting
    /// under --seeds seeds; prints the table. Report it; never select on it.
    #[arg(long)]
    held_out: bool,
    /// Seeds per held-out setting.
    #[arg(long, default_value_t = 5, requires = "held_out")]
    seeds: u64,
    /// Only these held-out settings (by name, e.g. "latency 20 ms"); repeatable.
    #[arg(long, requires = "held_out")]
    setting: Vec<String>,
    /// Write the held-out table (table.md) and every run's report (runs.json)
    /// into DIR.
    #[arg(long, value_name = "DIR", requires = "held_out")]
    out: Option<PathBuf>,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let a = Args::parse();
    // Every input is checked before MuJoCo (another process) is started.
    bk_runtime::FrozenPolicy::load(&a.policy)?;
    if a.mujoco_sweep || a.held_out || a.only != Some(Engine::Rapier) {
        bk_tools::sim2sim::find_mjcf(&a.mjcf)?;
    }
    let cfg = match &a.config {
        Some(path) => DeploymentConfig::load(path)?,
        None => DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml")?,
    };
    if a.mujoco_sweep {
        return sweep(&a, &cfg);
    }
    if a.held_out {
        return held_out(&a, &cfg);
    }
    let mut reports = Vec::new();
    let mut plants: Vec<(&str, Box<dyn Plant>)> = Vec::new();
    if a.only != Some(Engine::Mujoco) {
        plants.push((
            "rapier",
            Box::new(Rapier::with_physics(
                a.rapier_contact_hz,
                a.rapier_solver_iterations,
                a.contact.set,
            )),
        ));
    }
    if a.only != Some(Engine::Rapier) {
        plants.push((
            "mujoco",
            Box::new(Mujoco::with_contact(&a.mjcf, a.contact.set)?),
        ));
    }
    if let Some(dir) = &a.trace {
        std::fs::create_dir_all(dir).with_context(|| format!("--trace {}", dir.display()))?;
    }
    for (name, mut p) in plants {
        let report = match &a.trace {
            Some(dir) => {
                let path = dir.join(format!("{name}.csv"));
                let file =
                    std::fs::File::create(&path).with_context(|| format!("{}", path.display()))?;
                let mut w = std::io::BufWriter::new(file);
                writeln!(w, "{}", trace_header())?;
                let r = run_traced(p.as_mut(), &a.policy, a.ticks, &cfg, Some((&path, &mut w)))?;
                w.flush().with_context(|| format!("{}", path.display()))?;
                r
            }
            None => run_traced(p.as_mut(), &a.policy, a.ticks, &cfg, None)?,
        };
        reports.push(report);
    }
    if let Some(png) = &a.plot {
        bk_tools::sim2sim::plot_pelvis(&reports, &a.policy, png)?;
        eprintln!("figure: {}", png.display());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
    } else {
        println!("policy {}", a.policy.display());
        for r in &reports {
            println!("{r}");
        }
    }
    Ok(())
}

/// `--mujoco-sweep`: one MuJoCo run per setting, a line each, then the count.
fn sweep(a: &Args, cfg: &DeploymentConfig) -> Result<()> {
    use bk_tools::sim2sim::{mujoco_sweep, sweep_line};
    println!("policy {} in MuJoCo, {} ticks", a.policy.display(), a.ticks);
    let runs = mujoco_sweep(&a.mjcf, a.contact.set, &a.policy, a.ticks, cfg)?;
    for (name, r) in &runs {
        println!("{}", sweep_line(name, r));
    }
    let up = runs.iter().filter(|(_, r)| r.stays_up()).count();
    println!(
        "stays up, no fault, in {up} of {} MuJoCo settings",
        runs.len()
    );
    Ok(())
}

/// `--held-out`: every held-out setting under `--seeds` seeds, a progress
/// bar, then the table (and with `--out`, table.md and runs.json).
fn held_out(a: &Args, cfg: &DeploymentConfig) -> Result<()> {
    use bk_tools::sim2sim::held_out::{SETTINGS, evaluate, table};
    for s in &a.setting {
        anyhow::ensure!(
            SETTINGS.iter().any(|k| k.name == s),
            "--setting {s:?}: expected one of {}",
            SETTINGS
                .iter()
                .map(|k| format!("{:?}", k.name))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for dir in [&a.out, &a.trace].into_iter().flatten() {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    let settings = if a.setting.is_empty() {
        SETTINGS.len()
    } else {
        a.setting.len()
    };
    let bar = indicatif::ProgressBar::new(settings as u64 * a.seeds);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>24} {bar:40} {pos}/{len} eta {eta}")
            .expect("a valid template"),
    );
    let rows = evaluate(
        &a.mjcf,
        a.contact.set,
        &a.policy,
        a.ticks,
        cfg,
        a.seeds,
        &a.setting,
        a.trace.as_deref(),
        |s, seed| {
            bar.set_message(format!("{} #{seed}", s.name));
            bar.inc(1);
        },
    )?;
    bar.finish_and_clear();
    let text = format!(
        "policy {}, held-out MuJoCo set-ups, {} ticks, {} seeds a setting\n\n{}",
        a.policy.display(),
        a.ticks,
        a.seeds,
        table(&rows)
    );
    print!("{text}");
    if let Some(dir) = &a.out {
        let md = dir.join("table.md");
        std::fs::write(&md, &text).with_context(|| format!("{}", md.display()))?;
        let json = dir.join("runs.json");
        std::fs::write(&json, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("{}", json.display()))?;
        eprintln!("written: {}, {}", md.display(), json.display());
    }
    Ok(())
}
