//! `bk-train retarget`: Retarget a human motion (`*.human.csv`: 24 SMPL joint positions) to the G1 by

use anyhow::{Context, Result};
use bk_trainer::model::Model;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train retarget`.
#[derive(clap::Args)]
pub struct Args {
    /// Human motion CSV.
    #[arg(long)]
    pub human: PathBuf,
    /// Robot reference CSV to write.
    #[arg(long)]
    pub output: PathBuf,
    /// Robot reference to compare with (default: `X.robot.csv` beside `X.human.csv`, if present).
    #[arg(long)]
    pub compare: Option<PathBuf>,
}

/// Runs `bk-train retarget`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        human,
        output,
        compare,
    } = args;
    retarget_cmd(&human, &output, compare.as_deref())?;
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
