//! `bk-train model`: Print the G1 model, the joint table, the observation/action layouts and their hash.

use anyhow::{Context, Result};
use bk_trainer::model::{Model, RobotDescription};
use bk_trainer::report::model;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train model`.
#[derive(clap::Args)]
pub struct Args {
    /// Load this URDF instead of the built-in model; its joints must match the
    /// joint table exactly, otherwise every difference is listed and the command fails.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Write the URDF's description as Rust source (the built-in data format) to this file.
    #[arg(long, requires = "urdf")]
    pub emit_rust: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Instead: the right foot's speed envelope over the kick (every joint at
    /// most at its velocity limit), printed per frame of the window and drawn
    /// to this figure, beside the paper's 7 m/s tangential target.
    #[arg(long, value_name = "FIG", conflicts_with_all = ["urdf", "json"])]
    pub reach: Option<PathBuf>,
    /// With --reach: responses files (`bk-train play --responses`, a grid's
    /// `responses-<method>.csv[.gz]`) whose best tangential speed and sidespin
    /// to mark; give it once per file.
    #[arg(long, value_name = "CSV", requires = "reach")]
    pub responses: Vec<PathBuf>,
    #[command(flatten)]
    pub feet: bk_trainer::motion::planting::FeetArg,
}

/// Runs `bk-train model`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        urdf,
        emit_rust,
        json,
        reach,
        responses,
        feet,
    } = args;
    if let Some(fig) = reach {
        return reach_envelope(&fig, &responses, feet);
    }
    {
        let model = match &urdf {
            None => Model::builtin_g1(),
            Some(path) => {
                let desc = RobotDescription::from_urdf_file(path)?;
                if let Some(out) = &emit_rust {
                    std::fs::write(out, desc.to_rust(&path.display().to_string()))
                        .with_context(|| format!("writing {}", out.display()))?;
                    eprintln!("wrote {}", out.display());
                }
                Model::g1_from_description(&desc)?
            }
        };
        if json {
            println!("{:#}", model::model_json(&model));
        } else {
            print!("{}", model::model_report(&model));
        }
    };
    Ok(())
}

/// `--reach`: the envelope's table and figure.
fn reach_envelope(
    fig: &std::path::Path,
    responses: &[PathBuf],
    feet: bk_trainer::motion::planting::FeetArg,
) -> Result<()> {
    use bk_trainer::report::model::{Reached, reach_figure};
    let task = bk_trainer::learning::imitation::task_at(
        bk_trainer::ball::calibration::ContactPreset::Legacy,
        feet.set,
        bk_trainer::sim::Strike::Ours,
    );
    println!("frame  t_s     reference_mps  along_m  side_m  max_mps  foot_yaw_deg");
    let frames = task.strike_reach();
    for r in &frames {
        println!(
            "{:>5}  {:+.2}  {:>13.2}  {:>7.3}  {:>6.3}  {:>7.2}  {:>+12.1}",
            r.frame,
            (r.frame as f64 - task.strike_frame as f64) / task.motion.rate_hz,
            r.reference_speed,
            r.reference_offset.0,
            r.reference_offset.1,
            r.max_speed,
            r.foot_yaw.to_degrees()
        );
    }
    let mut reached = Vec::new();
    for path in responses {
        let table = bk_trainer::evaluation::responses::ResponseTable::read(path)?;
        let r = Reached::of(&table);
        println!(
            "{}: best kick v_tan {:.2} m/s, best seed mean v_tan {:.2} m/s, best kick sidespin {:.1} rad/s",
            path.display(),
            r.best_v_tan,
            r.best_mean_v_tan,
            r.best_spin
        );
        reached.push(r);
    }
    let swing = bk_trainer::sim::swing::full_torque_swing(&task, 200);
    println!(
        "full-torque swing from frame {} (pelvis pinned, kicking leg at its torque–speed envelope): instep speed along the kick {} at the ball, peak {:.2} m/s, after {:.3} s",
        swing.start_frame,
        swing
            .at_ball
            .map_or("never reaches the ball".to_string(), |v| format!(
                "{v:.2} m/s"
            )),
        swing.peak,
        swing.samples.last().map_or(0.0, |s| s.t)
    );
    reach_figure(&task, &frames, &swing, &reached, fig)
        .with_context(|| format!("drawing {}", fig.display()))?;
    println!("reach: {}", fig.display());
    Ok(())
}
