//! `bk-train flight`: Fly a ball alone (gravity, drag, Magnus lift) from the origin along +x and report

use super::common::*;
use anyhow::Result;
use bk_trainer::report::plot::Format;

/// The arguments of `bk-train flight`.
#[derive(clap::Args)]
pub struct Args {
    /// Launch speed, m/s.
    #[arg(long)]
    pub speed: f64,
    /// Launch elevation, degrees (rotation about y; positive = upwards).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub elevation_deg: f64,
    /// Spin vector wx,wy,wz in rad/s (+z spin curves the ball towards +y).
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub spin: String,
    /// Distance of the target plane x = distance, m.
    #[arg(long)]
    pub distance: f64,
    /// Fix the drag coefficient instead of the C_D(Re) model.
    #[arg(long)]
    pub cd: Option<f64>,
    /// Fix the lift coefficient instead of the C_L(S) model.
    #[arg(long)]
    pub cl: Option<f64>,
    /// Follow the ball over the pitch after it lands, as the evaluations do: it
    /// bounces on the G1 world's ground (restitution 0.6, friction 0.5) and rolls
    /// on to the target plane, instead of stopping where it first lands.
    #[arg(long)]
    pub over_the_pitch: bool,
    /// Print JSON (with the [t, x, y, z] samples) instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// Runs `bk-train flight`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        speed,
        elevation_deg,
        spin,
        distance,
        cd,
        cl,
        over_the_pitch,
        json,
    } = args;
    flight(
        speed,
        elevation_deg,
        &spin,
        distance,
        (cd, cl),
        over_the_pitch,
        json,
    )?;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn flight(
    speed: f64,
    elevation_deg: f64,
    spin: &str,
    distance: f64,
    (cd, cl): (Option<f64>, Option<f64>),
    over_the_pitch: bool,
    json: bool,
) -> Result<()> {
    use bk_trainer::ball::BallParams;
    use bk_trainer::ball::aero::{AeroParams, DragModel, LiftModel};
    use bk_trainer::ball::flight::{FlightSettings, PATH_MAX_TIME_S, fly, launch, path};
    use bk_trainer::sim::BallSetup;
    let w: [f64; 3] = numbers(spin, "three numbers wx,wy,wz")
        .map_err(|e| anyhow::anyhow!("--spin {spin:?}: {e}"))?;
    for (name, v) in [
        ("--speed", speed),
        ("--distance", distance),
        ("--elevation-deg", elevation_deg),
    ] {
        anyhow::ensure!(v.is_finite(), "{name} must be finite");
    }
    anyhow::ensure!(w.iter().all(|x| x.is_finite()), "--spin must be finite");
    anyhow::ensure!(
        speed > 0.0 && speed <= 100.0,
        "--speed {speed}: allowed 0 < speed <= 100 m/s"
    );
    anyhow::ensure!(
        distance > 0.0 && distance <= 200.0,
        "--distance {distance}: allowed 0 < distance <= 200 m"
    );
    anyhow::ensure!(
        elevation_deg.abs() < 90.0,
        "--elevation-deg {elevation_deg}: allowed -90 < elevation < 90"
    );
    let ball = BallParams::default();
    let mut aero = AeroParams::default();
    if let Some(c) = cd {
        anyhow::ensure!(c.is_finite() && c >= 0.0, "--cd {c}: must be >= 0");
        aero.drag = DragModel::Constant(c);
    }
    if let Some(c) = cl {
        anyhow::ensure!(c.is_finite(), "--cl {c}: must be finite");
        aero.lift = LiftModel::Constant(c);
    }
    let settings = FlightSettings {
        target_x: distance,
        ground_z: ball.radius,
        // a ball rolling to a far plane takes longer than it flies
        max_time: if over_the_pitch {
            PATH_MAX_TIME_S
        } else {
            FlightSettings::default().max_time
        },
        ..FlightSettings::default()
    };
    let start = launch(speed, elevation_deg.to_radians(), ball.radius, w);
    let f = if over_the_pitch {
        path(
            &ball,
            &aero,
            &settings,
            &BallSetup::default().ground(),
            start,
        )
    } else {
        fly(&ball, &aero, &settings, start)
    };
    let spin_mag = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let cd0 = aero.drag_coefficient(aero.reynolds(speed, ball.radius));
    let cl0 = aero.lift_coefficient(ball.radius * spin_mag / speed);
    if json {
        let v = serde_json::json!({
            "mass_kg": ball.mass,
            "radius_m": ball.radius,
            "rho": aero.rho,
            "cd": cd0,
            "cl": cl0,
            "cd_model": if cd.is_some() { "constant" } else { "C_D(Re) drag crisis" },
            "cl_model": if cl.is_some() { "constant" } else { "C_L = 0.385 S^0.25" },
            "dt_s": settings.dt,
            "bow_m": f.bow_m,
            "heading_change_deg": f.heading_change_deg,
            "lateral_m": f.lateral_m,
            "flight_time_s": f.flight_time_s,
            "reached_target": f.reached_target,
            "bounces": f.bounces,
            "samples": f.samples,
        });
        println!("{v:#}");
    } else {
        println!(
            "{} after {:.3} s at x = {:.3} m{}: bow {:.4} m, heading change {:+.2} deg, lateral {:+.4} m (C_D {:.3}, C_L {:.3} at launch)",
            match (f.reached_target, over_the_pitch) {
                (true, _) => "reached the target plane",
                (false, false) => "landed",
                (false, true) => "stopped",
            },
            f.flight_time_s,
            f.end.p[0],
            if over_the_pitch {
                format!(", {} bounces", f.bounces)
            } else {
                String::new()
            },
            f.bow_m,
            f.heading_change_deg,
            f.lateral_m,
            cd0,
            cl0
        );
    }
    Ok(())
}
