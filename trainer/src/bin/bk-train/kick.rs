//! `bk-train kick`: Play a kick reference through PD in the simulated world (pelvis pinned: no

use super::common::*;
use anyhow::Result;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train kick`.
#[derive(clap::Args)]
pub struct Args {
    /// Reference motion (`*.robot.csv`: pelvis pose and 23 joint angles).
    #[arg(long)]
    pub motion: PathBuf,
    /// Ball offset from its nominal place, x,y in metres (a matched context).
    #[arg(long, default_value = "0,0", allow_hyphen_values = true)]
    pub offset: String,
    /// Distance of the target plane for the flight, m.
    #[arg(long, default_value_t = 10.0)]
    pub distance: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub contact: bk_trainer::ball::calibration::ContactArg,
}

/// Runs `bk-train kick`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        motion,
        offset,
        distance,
        json,
        contact,
    } = args;
    kick(&motion, &offset, distance, json, contact.set)?;
    Ok(())
}

fn kick(
    motion: &std::path::Path,
    offset: &str,
    distance: f64,
    json: bool,
    contact: bk_trainer::ball::calibration::ContactPreset,
) -> Result<()> {
    use bk_trainer::motion::Motion;
    let o: [f64; 2] = numbers(offset, "two numbers x,y")
        .map_err(|e| anyhow::anyhow!("--offset {offset:?}: {e}"))?;
    anyhow::ensure!(
        o.iter().all(|v| v.is_finite() && v.abs() <= 0.5),
        "--offset must be within ±0.5 m"
    );
    anyhow::ensure!(
        distance.is_finite() && distance > 0.0 && distance <= 100.0,
        "--distance: allowed 0 < d <= 100 m"
    );
    let reference = Motion::read_robot_csv(motion)?;
    let bk_trainer::sim::playback::Playback {
        task,
        response,
        flight,
    } = bk_trainer::sim::playback::play_reference(&reference, contact, o, distance);
    if json {
        let v = serde_json::json!({
            "motion": motion.display().to_string(),
            "strike_frame": task.strike_frame,
            "window": [task.window.0, task.window.1],
            "ball_offset_m": o,
            "response": response,
            "flight": flight.as_ref().map(|f| serde_json::json!({
                "bow_m": f.bow_m,
                "heading_change_deg": f.heading_change_deg,
                "lateral_m": f.lateral_m,
                "flight_time_s": f.flight_time_s,
                "reached_target": f.reached_target,
            })),
        });
        println!("{v:#}");
        return Ok(());
    }
    println!(
        "{}: reference strike at frame {} (50 Hz), episode frames {}..{}, ball offset ({:+.3}, {:+.3}) m, contact {contact}",
        motion.display(),
        task.strike_frame,
        task.window.0,
        task.window.1,
        o[0],
        o[1]
    );
    match (response, flight) {
        (Some(r), Some(f)) => {
            println!(
                "response: patch error {:.3} m, tangential speed {:.2} m/s, sidespin {:.2} rad/s (|ω| {:.2}), ball speed {:.2} m/s, alignment {:.3}, correct foot {}",
                r.e_patch, r.v_tan, r.spin, r.spin_total, r.v_ball, r.alignment, r.correct_foot
            );
            println!(
                "flight: {} after {:.3} s, bow {:.3} m, heading change {:+.2} deg, lateral {:+.3} m",
                if f.reached_target {
                    format!("reached {distance} m")
                } else {
                    "landed".to_string()
                },
                f.flight_time_s,
                f.bow_m,
                f.heading_change_deg,
                f.lateral_m
            );
        }
        _ => println!("no foot touched the ball in the kick window"),
    }
    Ok(())
}
