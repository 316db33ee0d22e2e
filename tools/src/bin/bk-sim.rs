//! `bk-sim`: the simulated G1 and ball behind the robot's iceoryx2 services.
use anyhow::{Context, Result};
use bk_tools::sim::{CommandTimeout, Pace, SimSetup, run};
use clap::Parser;
use std::path::PathBuf;

/// Simulated G1 (rapier) behind the runtime's services: publishes low state, ball
/// state and ground truth at 200 Hz, applies joint commands as the motor driver.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration whose `[services]` to serve. Every binary defaults to the robot's
    /// `g1.toml`, so bare ones pair up; `g1-sim.toml` holds the simulation's
    /// settings (auto start, looser timeouts, its own services).
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
    config: PathBuf,
    /// One step per new joint command instead of every 5 ms.
    #[arg(long)]
    lockstep: bool,
    /// Hold the pelvis where it starts (play a reference without a balancing policy).
    #[arg(long)]
    pin_pelvis: bool,
    /// Hold the pelvis on a gantry until the runtime reports Running, then let go.
    #[arg(long)]
    gantry: bool,
    /// Ball centre x,y,z in the world (m); default: where the embedded kick strikes.
    #[arg(long, value_parser = parse_floats::<3>, allow_hyphen_values = true)]
    ball: Option<[f32; 3]>,
    /// With --gantry: put the ball at dx,dy from the pelvis when the robot is let go.
    #[arg(long, value_parser = parse_floats::<2>, allow_hyphen_values = true)]
    ball_from_pelvis: Option<[f32; 2]>,
    /// No ball.
    #[arg(long)]
    no_ball: bool,
    /// Stop after this many physics steps.
    #[arg(long)]
    max_steps: Option<u64>,
    /// The drivers' watchdog (real time): no new command for this long and
    /// every motor damps by itself until commands resume, ms.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(5..=60_000))]
    command_timeout_ms: u64,
    /// With --lockstep: at most this many steps a second (a recorder beside a
    /// long soak must keep up; default: as fast as the runtime answers).
    #[arg(long, requires = "lockstep")]
    lockstep_hz: Option<f64>,
    #[command(flatten)]
    contact: bk_trainer::ball::calibration::ContactArg,
}

/// `N` comma-separated numbers.
fn parse_floats<const N: usize>(s: &str) -> Result<[f32; N], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>().map_err(|e| format!("{x:?}: {e}")))
        .collect::<Result<_, _>>()?;
    <[f32; N]>::try_from(v)
        .map_err(|v| format!("expected {N} comma-separated numbers, got {}", v.len()))
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    bk_cli::log_to_stderr("info").context("log filter")?;
    let config = bk_firmware_config::DeploymentConfig::load(&cli.config)?;
    let stop = bk_cli::stop_on_signals().context("signal handler")?;
    let setup = SimSetup {
        pin_pelvis: cli.pin_pelvis,
        ball: cli.ball,
        place_ball: !cli.no_ball,
        gantry: cli.gantry,
        ball_from_pelvis: cli.ball_from_pelvis,
        contact: cli.contact.set,
        ..SimSetup::default()
    };
    let pace = if cli.lockstep {
        Pace::LockStep
    } else {
        Pace::RealTime
    };
    let timeout = CommandTimeout {
        after_ns: cli.command_timeout_ms * 1_000_000,
        ..CommandTimeout::default()
    };
    if let Some(hz) = cli.lockstep_hz {
        anyhow::ensure!(
            hz.is_finite() && hz > 0.0,
            "--lockstep-hz {hz}: expected a rate > 0"
        );
    }
    let r = run(
        &config.services,
        &setup,
        pace,
        cli.max_steps,
        timeout,
        cli.lockstep_hz,
        &stop,
    )?;
    println!(
        "bk-sim: {} steps, {} commands, {} overruns, {} command timeouts; ball at {:?}, {:?} m/s",
        r.steps,
        r.commands,
        r.overruns,
        r.command_timeouts,
        r.truth.ball_position,
        r.truth.ball_velocity
    );
    Ok(())
}
