//! `bk-sim2sim`: one kick of a policy through the runtime's own controller, in
//! lock-step with our rapier G1 and with MuJoCo's (ASAP's MJCF), gantry start
//! as in `bk-demo`; prints both engines' figures side by side (JSON with --json).

use anyhow::Result;
use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML};
use bk_tools::sim2sim::{Mujoco, Plant, Rapier, run_with};
use clap::Parser;
use std::path::PathBuf;

/// Sim-to-sim: the same policy and runtime against rapier and MuJoCo.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// The policy file.
    #[arg(long, default_value = "policies/banana_kick.bkp")]
    policy: PathBuf,
    /// ASAP's G1 MJCF (its meshes/ beside it); needs python3 with `mujoco`.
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
    #[arg(long, value_parser = ["rapier", "mujoco"])]
    only: Option<String>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let cfg = match &a.config {
        Some(path) => DeploymentConfig::load(path)?,
        None => DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml")?,
    };
    let mut reports = Vec::new();
    if a.only.as_deref() != Some("mujoco") {
        let mut p: Box<dyn Plant> = Box::new(Rapier::new());
        reports.push(run_with(p.as_mut(), &a.policy, a.ticks, &cfg)?);
    }
    if a.only.as_deref() != Some("rapier") {
        let mut p: Box<dyn Plant> = Box::new(Mujoco::new(&a.mjcf)?);
        reports.push(run_with(p.as_mut(), &a.policy, a.ticks, &cfg)?);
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
