//! Fitting the contact parameters ψ_c ([`ContactParams`]) to kick measurements
//! by least squares: `bk-train calibrate --data FILE.csv`.
//!
//! Each measurement is one kick of a ball at rest: the foot's speed at impact,
//! the angle between the foot's velocity and the contact normal, the offset of
//! the foot's line of motion from the ball's centre, the foot's effective mass,
//! and the ball's speed and spin after contact. The model reproduces the kick
//! with [`crate::ball::contact::resolve`]: a point-mass foot on a hollow-shell ball,
//! the contact normal tilted by the angle plus `asin(offset / (R + R_f))` for a
//! striking surface of curvature radius `R_f`.
//!
//! ```text
//! impact_speed_mps,impact_angle_deg,offset_m,foot_mass_kg,ball_speed_mps,ball_spin_radps,source
//! ```

use crate::ball::BallParams;
use crate::ball::contact::{ContactParams, ImpactBody, resolve};
use crate::files::csv::{self, CsvError};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The header, exactly.
pub const COLUMNS: [&str; 7] = [
    "impact_speed_mps",
    "impact_angle_deg",
    "offset_m",
    "foot_mass_kg",
    "ball_speed_mps",
    "ball_spin_radps",
    "source",
];

/// One measured kick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Foot speed at impact, m/s.
    pub impact_speed: f64,
    /// Angle between the foot's velocity and the contact normal, degrees.
    pub impact_angle_deg: f64,
    /// Offset of the foot's line of motion from the ball's centre, m.
    pub offset: f64,
    /// Effective foot mass at impact, kg.
    pub foot_mass: f64,
    /// Ball speed after contact, m/s.
    pub ball_speed: f64,
    /// Ball spin after contact, rad/s.
    pub ball_spin: f64,
    /// Where the numbers come from.
    pub source: String,
}

/// The fixed geometry of the model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Setup {
    /// The ball.
    pub ball: BallParams,
    /// Curvature radius of the foot's striking surface, m.
    pub foot_radius: f64,
    /// Residual scale of ball speed, m/s.
    pub speed_scale: f64,
    /// Residual scale of spin, rad/s.
    pub spin_scale: f64,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            ball: BallParams::default(),
            foot_radius: 0.05,
            speed_scale: 1.0,
            spin_scale: 5.0,
        }
    }
}

/// Reads a calibration CSV.
pub fn read(path: &std::path::Path) -> Result<Vec<Measurement>, CsvError> {
    parse(&csv::read(path)?, &path.display().to_string())
}

/// Parses calibration CSV text.
pub fn parse(text: &str, path: &str) -> Result<Vec<Measurement>, CsvError> {
    let mut out = Vec::new();
    for r in csv::records(text, path, &COLUMNS)? {
        let m = Measurement {
            impact_speed: r.number(0)?,
            impact_angle_deg: r.number(1)?,
            offset: r.number(2)?,
            foot_mass: r.number(3)?,
            ball_speed: r.number(4)?,
            ball_spin: r.number(5)?,
            source: r.text(6).to_string(),
        };
        if !(m.impact_speed > 0.0 && m.foot_mass > 0.0 && m.ball_speed >= 0.0 && m.ball_spin >= 0.0)
        {
            return Err(r.error(
                "impact speed and foot mass must be positive, ball speed and spin non-negative",
            ));
        }
        if m.impact_angle_deg.abs() >= 80.0 {
            return Err(r.error(format!(
                "impact_angle_deg = {} must be within ±80",
                m.impact_angle_deg
            )));
        }
        out.push(m);
    }
    Ok(out)
}

/// The model's ball speed and spin for one measurement's inputs.
pub fn predict(params: &ContactParams, setup: &Setup, m: &Measurement) -> (f64, f64) {
    let r = setup.ball.radius;
    let tilt = (m.offset / (r + setup.foot_radius)).clamp(-1.0, 1.0).asin();
    let theta = m.impact_angle_deg.to_radians() + tilt;
    let mut ball = ImpactBody::sphere(
        setup.ball.mass,
        r,
        setup.ball.inertia_factor,
        [0.0; 3],
        [0.0; 3],
        [0.0; 3],
    );
    let mut foot = ImpactBody {
        inv_mass: 1.0 / m.foot_mass,
        inv_inertia: Matrix3::zeros(),
        com: Vector3::new(-r - 0.05, 0.0, 0.0),
        velocity: Vector3::new(
            m.impact_speed * theta.cos(),
            m.impact_speed * theta.sin(),
            0.0,
        ),
        angular_velocity: Vector3::zeros(),
    };
    let contact = Vector3::new(-r, 0.0, 0.0);
    let _ = resolve(params, &mut ball, &mut foot, &contact, &Vector3::x());
    (ball.velocity.norm(), ball.angular_velocity.norm())
}

/// Weighted sum of squared residuals.
pub fn cost(params: &ContactParams, setup: &Setup, data: &[Measurement]) -> f64 {
    data.iter()
        .map(|m| {
            let (v, w) = predict(params, setup, m);
            ((v - m.ball_speed) / setup.speed_scale).powi(2)
                + ((w - m.ball_spin) / setup.spin_scale).powi(2)
        })
        .sum()
}

/// The fitted parameters and how well they fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// ψ̂_c.
    pub params: ContactParams,
    /// RMS ball-speed residual, m/s.
    pub rms_speed: f64,
    /// RMS spin residual, rad/s.
    pub rms_spin: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
    /// Measurements used.
    pub n: usize,
}

/// The fitted coordinates and their bounds: e_0, e_slope, μ, e_t.
const BOUNDS: [(f64, f64); 4] = [(0.2, 1.0), (0.0, 0.03), (0.0, 2.0), (-1.0, 1.0)];

fn to_params(x: &[f64; 4], base: &ContactParams) -> ContactParams {
    let c = |i: usize| x[i].clamp(BOUNDS[i].0, BOUNDS[i].1);
    ContactParams {
        restitution: c(0),
        restitution_slope: c(1),
        friction: c(2),
        tangential_restitution: c(3),
        ..*base
    }
}

/// Least-squares fit of (e_0, e_slope, μ, e_t) by Nelder–Mead from `initial`
/// (`restitution_min` is kept), within fixed bounds. Deterministic.
pub fn fit(data: &[Measurement], setup: &Setup, initial: &ContactParams) -> FitReport {
    let f = |x: &[f64; 4]| {
        // A quadratic wall outside the bounds keeps the simplex inside.
        let wall: f64 = (0..4)
            .map(|i| (x[i] - x[i].clamp(BOUNDS[i].0, BOUNDS[i].1)).powi(2) * 1e6)
            .sum();
        cost(&to_params(x, initial), setup, data) + wall
    };
    let x0 = [
        initial.restitution,
        initial.restitution_slope,
        initial.friction,
        initial.tangential_restitution,
    ];
    let steps = [0.1, 0.005, 0.2, 0.2];
    let mut simplex: Vec<([f64; 4], f64)> = Vec::with_capacity(5);
    simplex.push((x0, f(&x0)));
    for i in 0..4 {
        let mut x = x0;
        x[i] += steps[i];
        simplex.push((x, f(&x)));
    }
    let mut evaluations = 5;
    for _ in 0..4000 {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[4].1 - simplex[0].1).abs() <= 1e-14 * (1.0 + simplex[0].1.abs()) {
            break;
        }
        let centroid: [f64; 4] =
            std::array::from_fn(|k| simplex[..4].iter().map(|s| s.0[k]).sum::<f64>() / 4.0);
        let along = |t: f64| -> [f64; 4] {
            std::array::from_fn(|k| centroid[k] + t * (simplex[4].0[k] - centroid[k]))
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        evaluations += 1;
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            evaluations += 1;
            simplex[4] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[3].1 {
            simplex[4] = (xr, fr);
        } else {
            let xc = along(0.5);
            let fc = f(&xc);
            evaluations += 1;
            if fc < simplex[4].1 {
                simplex[4] = (xc, fc);
            } else {
                let best = simplex[0].0;
                for s in simplex.iter_mut().skip(1) {
                    s.0 = std::array::from_fn(|k| best[k] + 0.5 * (s.0[k] - best[k]));
                    s.1 = f(&s.0);
                    evaluations += 1;
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let params = to_params(&simplex[0].0, initial);
    let n = data.len().max(1) as f64;
    let (mut sv, mut sw) = (0.0, 0.0);
    for m in data {
        let (v, w) = predict(&params, setup, m);
        sv += (v - m.ball_speed).powi(2);
        sw += (w - m.ball_spin).powi(2);
    }
    FitReport {
        params,
        rms_speed: (sv / n).sqrt(),
        rms_spin: (sw / n).sqrt(),
        evaluations,
        n: data.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn synthetic(truth: &ContactParams, setup: &Setup) -> Vec<Measurement> {
        let mut out = Vec::new();
        for (k, &(u, angle, offset)) in [
            (12.0, 0.0, 0.0),
            (18.0, 0.0, 0.0),
            (24.0, 0.0, 0.0),
            (15.0, 10.0, 0.0),
            (15.0, 25.0, 0.0),
            (20.0, 5.0, 0.03),
            (20.0, 0.0, 0.06),
            (22.0, 15.0, 0.02),
            (10.0, 40.0, 0.0),
            // Glancing kicks that slide: they make μ identifiable.
            (10.0, 60.0, 0.0),
            (14.0, 70.0, 0.0),
        ]
        .iter()
        .enumerate()
        {
            let mut m = Measurement {
                impact_speed: u,
                impact_angle_deg: angle,
                offset,
                foot_mass: 1.2 + 0.1 * k as f64,
                ball_speed: 0.0,
                ball_spin: 0.0,
                source: "synthetic".into(),
            };
            let (v, w) = predict(truth, setup, &m);
            m.ball_speed = v;
            m.ball_spin = w;
            out.push(m);
        }
        out
    }

    #[test]
    fn recovers_the_parameters_that_made_the_data() {
        let setup = Setup::default();
        let truth = ContactParams {
            restitution: 0.62,
            restitution_slope: 0.004,
            restitution_min: 0.3,
            friction: 0.45,
            tangential_restitution: 0.25,
        };
        let data = synthetic(&truth, &setup);
        let start = ContactParams {
            restitution_min: 0.3,
            ..ContactParams::default()
        };
        let fit = fit(&data, &setup, &start);
        assert!(fit.rms_speed < 1e-4 && fit.rms_spin < 1e-3, "{fit:?}");
        assert!((fit.params.restitution - 0.62).abs() < 1e-3, "{fit:?}");
        assert!(
            (fit.params.restitution_slope - 0.004).abs() < 1e-4,
            "{fit:?}"
        );
        assert!((fit.params.friction - 0.45).abs() < 1e-2, "{fit:?}");
        assert!(
            (fit.params.tangential_restitution - 0.25).abs() < 1e-2,
            "{fit:?}"
        );
        // Deterministic.
        assert_eq!(fit, super::fit(&data, &setup, &start));
    }

    #[test]
    fn csv_errors_name_the_line() {
        let head = COLUMNS.join(",");
        let e = parse(
            &format!("{head}\n20,0,0,1.5,28,0,x\n20,95,0,1.5,28,0,x\n"),
            "c.csv",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "c.csv:3: impact_angle_deg = 95 must be within ±80"
        );
        let e = parse(&format!("{head}\n20,0,0,-1,28,0,x\n"), "c.csv").unwrap_err();
        assert_eq!(e.line, 2);
        let ok = parse(
            &format!("{head}\n20,0,0,1.5,28,0,Nunome et al. 2006\n"),
            "c.csv",
        )
        .unwrap();
        assert_eq!(ok[0].source, "Nunome et al. 2006");
    }

    #[test]
    fn head_on_prediction_hand_computed() {
        // 1.5 kg foot at 20 m/s, head-on: e = 0.7 − 0.1 = 0.6,
        // v = m_f (1 + e) u / (m_f + m_b) = 1.5 · 1.6 · 20 / 1.93 = 24.870466
        let m = Measurement {
            impact_speed: 20.0,
            impact_angle_deg: 0.0,
            offset: 0.0,
            foot_mass: 1.5,
            ball_speed: 0.0,
            ball_spin: 0.0,
            source: String::new(),
        };
        let (v, w) = predict(&ContactParams::default(), &Setup::default(), &m);
        assert!((v - 24.870_466).abs() < 1e-5, "{v}");
        assert!(w.abs() < 1e-12);
    }
}
