//! `bk-demo`: simulator, runtime and recorder as separate processes, one kick.
use anyhow::{Context, Result};
use bk_tools::demo::{DemoOptions, run};
use clap::Parser;
use std::path::PathBuf;

/// Starts bk-record, bk-sim and bk-runtime (over iceoryx2) with a policy, kicks,
/// stops them, then prints the kick (ball speed, spin, bow, heading change),
/// writes the MCAP and a top-view figure, and replays the recording bit-exactly.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Output folder.
    #[arg(long, default_value = "demo-out")]
    out: PathBuf,
    /// Policy file (default: the shipped banana kick `policies/banana_kick.bkp`,
    /// else the straight prior `policies/prior.bkp`, if present, run with the
    /// robot on a gantry until the runtime runs; otherwise the embedded kick
    /// reference without residuals, pelvis held).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Control ticks to run (200 Hz).
    #[arg(long, default_value_t = 1000)]
    ticks: u64,
    /// With the embedded reference: do not hold the pelvis (it will fall).
    #[arg(long)]
    free_pelvis: bool,
    /// The top view as `png` or `svg`.
    #[arg(long, default_value = "png", value_parser = ["png", "svg"])]
    format: String,
    /// Embed the robot's meshes in the recording for Foxglove's 3D panel: a
    /// folder of `<link>.STL` files, e.g. `../shared/robots/g1/mjcf/meshes`.
    #[arg(long, value_name = "DIR")]
    meshes: Option<PathBuf>,
    #[command(flatten)]
    contact: bk_trainer::ball::calibration::ContactArg,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    let exe = std::env::current_exe().context("locating bk-demo")?;
    let bin_dir = exe.parent().context("bk-demo's folder")?.to_path_buf();
    println!(
        "bk-demo: running sim, runtime and recorder for {} ticks …",
        cli.ticks
    );
    let shipped = ["policies/banana_kick.bkp", "policies/prior.bkp"]
        .map(PathBuf::from)
        .into_iter()
        .find(|p| p.exists());
    let policy = cli.policy.or(shipped);
    match &policy {
        Some(p) => println!(
            "policy {} (robot on a gantry until the runtime runs)",
            p.display()
        ),
        None => println!("policy: the embedded kick reference without residuals (pelvis held)"),
    }
    let report = run(&DemoOptions {
        out: cli.out,
        pin_pelvis: policy.is_none() && !cli.free_pelvis,
        ball: None,
        policy,
        ticks: cli.ticks,
        bin_dir,
        format: bk_trainer::report::plot::Format::parse(&cli.format)
            .context("--format: png or svg")?,
        meshes: cli.meshes,
        contact: cli.contact.set,
    })?;
    println!("{report}");
    Ok(())
}
