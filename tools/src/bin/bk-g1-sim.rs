//! `bk-g1-sim`: a simulated G1 behind the real robot's DDS topics.
use anyhow::{Context, Result};
use bk_tools::dds_g1::{DdsG1Options, run};
use bk_tools::sim2sim::Engine;
use bk_tools::sim2sim::{Mujoco, Plant, Rapier};
use clap::Parser;
use std::path::PathBuf;

/// Headless simulated G1 speaking the robot's DDS interface (rt/lowstate with
/// Unitree's CRC, rt/lowcmd checked) and publishing ball perception on the
/// runtime's iceoryx2 service, for `bk-g1-bridge` + `bk-runtime` sim-to-sim.
/// Gantry start: from --start-at on, once the runtime holds, the remote presses
/// the configuration's start button (`g1_bridge.remote.start`: A in g1.toml)
/// and the robot is let go when the runtime runs; a runtime that damped before
/// that gets the remote's reset button (start in g1.toml; up to 3 times).
/// Prints the kick's figures (JSON with --json).
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration (its [services] and [g1_bridge] topics).
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
    config: PathBuf,
    /// `mujoco` (ASAP's MJCF; python3 with `mujoco`) or `rapier` (ours).
    #[arg(long, value_enum, default_value_t = Engine::Mujoco)]
    engine: Engine,
    /// The G1's MuJoCo model, its meshes/ beside it (not in this repository:
    /// ASAP's g1_29dof_anneal_23dof.xml from LeCAR-Lab/ASAP, or the G1 of
    /// unitreerobotics/unitree_mujoco).
    #[arg(
        long,
        default_value = "../shared/robots/g1/mjcf/g1_29dof_anneal_23dof.xml"
    )]
    mjcf: PathBuf,
    /// DDS domain (default: the configuration's `g1_bridge.domain`, the one
    /// the bridge reads: 0 in g1.toml; Unitree's own simulators use 1).
    #[arg(long)]
    domain: Option<u32>,
    /// Network interface (default: all).
    #[arg(long)]
    interface: Option<String>,
    /// Seconds before the remote presses start (once the runtime holds).
    #[arg(long, default_value_t = 3.0)]
    start_at: f64,
    /// Seconds the run goes on after the gantry's release.
    #[arg(long, default_value_t = 6.0)]
    after_release: f64,
    /// Seconds in all, at most.
    #[arg(long, default_value_t = 30.0)]
    seconds: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Log filter (tracing `EnvFilter` syntax); rustdds' own messages are off by default.
    #[arg(long, default_value = "info,rustdds=off")]
    log: String,
    #[command(flatten)]
    contact: bk_trainer::ball::calibration::ContactArg,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    bk_cli::log_to_stderr(&cli.log).context("--log")?;
    let config = bk_firmware_config::DeploymentConfig::load(&cli.config)?;
    anyhow::ensure!(
        cli.start_at > 0.0 && cli.seconds > cli.start_at && cli.after_release > 0.0,
        "need 0 < --start-at < --seconds and --after-release > 0"
    );
    let mut plant: Box<dyn Plant> = match cli.engine {
        Engine::Rapier => Box::new(Rapier::with_physics(None, None, cli.contact.set)),
        Engine::Mujoco => Box::new(Mujoco::with_contact(&cli.mjcf, cli.contact.set)?),
    };
    let stop = bk_cli::stop_on_signals().context("signal handler")?;
    let o = DdsG1Options {
        domain: cli
            .domain
            .or(config.g1_bridge.as_ref().map(|b| b.domain))
            .unwrap_or(0),
        interface: cli.interface,
        start_at_s: cli.start_at,
        after_release_s: cli.after_release,
        seconds: cli.seconds,
    };
    let (report, counters) = run(&config, plant.as_mut(), &o, &stop)?;
    if cli.json {
        println!(
            "{}",
            serde_json::json!({ "report": report, "counters": counters })
        );
    } else {
        println!("{report}\n  DDS: {}", serde_json::to_string(&counters)?);
    }
    Ok(())
}
