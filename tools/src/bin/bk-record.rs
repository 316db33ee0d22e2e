//! `bk-record`: every service of a deployment into an MCAP file.
use anyhow::{Context, Result};
use bk_tools::record::{Event, RECORDING_LINE, Rotation, record};
use clap::Parser;
use std::path::PathBuf;

/// Records every service (low state, ball, commands, status, operator, tick
/// records, simulator truth) into MCAP: JSON for Foxglove, raw bytes for bk-replay.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration whose `[services]` to record.
    #[arg(long, default_value = "firmware-config/configs/g1-sim.toml")]
    config: PathBuf,
    /// Output file (rotated files get -001, -002, … before .mcap).
    #[arg(long, short, default_value = "recording.mcap")]
    output: PathBuf,
    /// Start a new file after this many MiB.
    #[arg(long)]
    rotate_mib: Option<u64>,
    /// Start a new file after this many seconds.
    #[arg(long)]
    rotate_s: Option<f64>,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .init();
    let config = bk_firmware_config::DeploymentConfig::load(&cli.config)?;
    let stop = bk_tools::stop_on_signals().context("signal handler")?;
    let rotation = Rotation {
        bytes: cli.rotate_mib.map(|m| m << 20),
        seconds: cli.rotate_s,
    };
    let files = record(&config.services, &cli.output, rotation, &stop, |e| {
        // Printed once subscribed: a caller waiting for this line misses nothing.
        if e == Event::Subscribed {
            eprintln!("{RECORDING_LINE} {} (Ctrl-C to stop)", cli.output.display());
        }
    })?;
    for f in files {
        let total: u64 = f.messages.values().sum();
        println!("{}: {total} messages", f.path.display());
        for (topic, n) in &f.messages {
            println!("  {topic}: {n}");
        }
    }
    Ok(())
}
