//! `bk-ball`: a ball at rest where the kick expects it, for runs without perception.
use anyhow::{Context, Result};
use bk_tools::static_ball::{nominal_position, run};
use clap::Parser;
use std::path::PathBuf;

/// Publishes a fixed ball state (valid, at rest, in the robot's base frame) on
/// the configuration's ball-state service: a stand-in for perception on a
/// bench, in hardware-in-the-loop runs and in the bridge's end-to-end tests.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration whose `[services]` to use.
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
    config: PathBuf,
    /// Ball centre x,y,z in the base frame, m (default: the kick's nominal ball).
    #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true)]
    at: Option<Vec<f32>>,
    /// Publication rate, Hz.
    #[arg(long, default_value_t = 50.0)]
    rate: f64,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    bk_cli::log_to_stderr("info").context("log filter")?;
    let config = bk_firmware_config::DeploymentConfig::load(&cli.config)?;
    anyhow::ensure!(
        cli.rate.is_finite() && (1.0..=1000.0).contains(&cli.rate),
        "--rate {}: allowed 1 ..= 1000 Hz",
        cli.rate
    );
    let at = match cli.at {
        Some(v) => [v[0], v[1], v[2]],
        None => nominal_position(),
    };
    let stop = bk_cli::stop_on_signals().context("signal handler")?;
    tracing::info!(
        "ball at {at:?} (base frame) on {}",
        config.services.ball_state
    );
    let n = run(&config.services, at, cli.rate, &stop)?;
    println!("bk-ball: {n} ball states");
    Ok(())
}
