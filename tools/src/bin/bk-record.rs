//! `bk-record`: every service of a deployment into an MCAP file.
use anyhow::{Context, Result};
use bk_tools::record::{Durability, Event, RECORDING_LINE, Rotation, record};
use clap::Parser;
use std::path::PathBuf;

/// Records every service (low state, ball, commands, status, operator, tick
/// records, simulator truth) into MCAP: JSON for Foxglove, raw bytes for bk-replay.
///
/// Killed without warning (SIGKILL, a crash), a recording loses at most its
/// open chunk: the last --flush-ms of messages, and at most --chunk-kib of them.
/// The cut file still replays (bk-replay reads up to the cut) and
/// `bk-record --recover CUT OUT` rewrites it as a complete, indexed MCAP file.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration whose `[services]` to record. Every binary defaults to the robot's
    /// `g1.toml`, so bare ones pair up; `g1-sim.toml` holds the simulation's
    /// settings (auto start, looser timeouts, its own services).
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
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
    /// Write the open chunk out at least this often, ms: what a kill can lose.
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(10..=60_000))]
    flush_ms: u64,
    /// Close a chunk at this size (uncompressed), KiB (readers refuse records
    /// over 128 MiB).
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u64).range(16..=65_536))]
    chunk_kib: u64,
    /// Rewrite a cut recording IN (a recorder killed before it finished) as a
    /// complete MCAP file OUT with summary and indexes, then exit.
    #[arg(long, num_args = 2, value_names = ["IN", "OUT"])]
    recover: Option<Vec<PathBuf>>,
    /// Embed the robot's meshes for Foxglove's 3D panel: a folder of
    /// `<link>.STL` files (Unitree's G1 `meshes/`), written once at the start
    /// of every file on /viz/robot_meshes (about 19 MB for the G1's 36).
    #[arg(long, value_name = "DIR")]
    meshes: Option<PathBuf>,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    bk_cli::log_to_stderr("info").context("log filter")?;
    if let Some([input, output]) = cli.recover.as_deref() {
        let r = bk_tools::log::recover(input, output)?;
        match &r.cut {
            Some(cut) => println!("{cut}"),
            None => println!("{}: complete, nothing was cut", input.display()),
        }
        println!(
            "{}: {} messages on {} channels ({} schemas, {} metadata records), last log time {} ns, with summary and indexes",
            output.display(),
            r.messages,
            r.channels,
            r.schemas,
            r.metadata,
            r.last_log_time_ns
        );
        return Ok(());
    }
    let config = bk_firmware_config::DeploymentConfig::load(&cli.config)?;
    let durability = Durability {
        flush_every: std::time::Duration::from_millis(cli.flush_ms),
        chunk_bytes: cli.chunk_kib << 10,
    };
    let stop = bk_cli::stop_on_signals().context("signal handler")?;
    let rotation = Rotation {
        bytes: cli.rotate_mib.map(|m| m << 20),
        seconds: cli.rotate_s,
    };
    let meshes = match &cli.meshes {
        Some(dir) => {
            let m = bk_tools::meshes::load(&bk_trainer::model::Model::builtin_g1(), dir)?;
            eprintln!(
                "bk-record: {} meshes ({:.1} MB) from {}{}",
                m.meshes.len(),
                m.bytes() as f64 / 1e6,
                dir.display(),
                if m.missing.is_empty() {
                    String::new()
                } else {
                    format!("; links without a mesh: {}", m.missing.join(", "))
                }
            );
            Some(m)
        }
        None => None,
    };
    let files = record(
        &config.services,
        &cli.output,
        rotation,
        durability,
        meshes.as_ref(),
        &stop,
        |e| {
            // Printed once subscribed: a caller waiting for this line misses nothing.
            if e == Event::Subscribed {
                eprintln!("{RECORDING_LINE} {} (Ctrl-C to stop)", cli.output.display());
            }
        },
    )?;
    for f in files {
        let total: u64 = f.messages.values().sum();
        println!("{}: {total} messages", f.path.display());
        for (topic, n) in &f.messages {
            println!("  {topic}: {n}");
        }
    }
    Ok(())
}
