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
    /// else the straight prior `policies/prior.bkp`, looked for in this folder
    /// and then in the repository bk-demo was built in; the robot is on a
    /// gantry until the runtime runs. Where neither is found it says so and
    /// runs the embedded kick reference without residuals, pelvis held).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Control ticks to run (200 Hz).
    #[arg(long, default_value_t = 1000)]
    ticks: u64,
    /// With the embedded reference: do not hold the pelvis (it will fall).
    #[arg(long)]
    free_pelvis: bool,
    /// The top view as `png` or `svg`.
    #[arg(long, value_enum, default_value_t = bk_trainer::report::plot::Format::Png)]
    format: bk_trainer::report::plot::Format,
    /// Embed the robot's meshes in the recording for Foxglove's 3D panel: a
    /// folder of `<link>.STL` files, e.g. `../shared/robots/g1/mjcf/meshes`.
    #[arg(long, value_name = "DIR")]
    meshes: Option<PathBuf>,
    #[command(flatten)]
    contact: bk_trainer::ball::calibration::ContactArg,
}

/// The shipped policy: in `./policies/`, else in the repository whose
/// `target/<profile>/` holds this binary.
fn shipped_policy(bin_dir: &std::path::Path) -> Option<PathBuf> {
    let repo = bin_dir.parent().and_then(|target| target.parent());
    [Some(std::path::Path::new(".")), repo]
        .into_iter()
        .flatten()
        .flat_map(|root| ["banana_kick.bkp", "prior.bkp"].map(|f| root.join("policies").join(f)))
        .find(|p| p.is_file())
        .map(|p| p.strip_prefix(".").map(PathBuf::from).unwrap_or(p))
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
    let policy = match cli.policy {
        Some(p) => Some(p),
        None => {
            let found = shipped_policy(&bin_dir);
            if found.is_none() {
                eprintln!(
                    "bk-demo: no shipped policy (policies/banana_kick.bkp or policies/prior.bkp) in this \
                     folder or in the repository bk-demo was built in; running the embedded kick \
                     reference instead (pass --policy FILE to run a policy)"
                );
            }
            found
        }
    };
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
        format: cli.format,
        meshes: cli.meshes,
        contact: cli.contact.set,
    })?;
    println!("{report}");
    Ok(())
}
