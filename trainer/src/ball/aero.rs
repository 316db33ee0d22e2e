//! Ball aerodynamics, the `F_a` of `eq:ball-dynamics`: drag
//! `−½ ρ A C_D |v| v` and Magnus lift `½ ρ A C_L |v|² (ω̂ × v̂)`, with `C_D(Re)`
//! and `C_L(S)`, `S = r ω / v`, and the decay of spin in flight.
//!
//! Sources of the default values:
//! - ρ = 1.2 kg/m³: Goff & Carré, "Soccer ball lift coefficients via trajectory
//!   analysis", Eur. J. Phys. 31:775 (2010).
//! - Drag crisis at Re ≈ 2.2–3.0·10⁵ for soccer balls: Asai, Seo, Kobayashi &
//!   Sakashita, "Fundamental aerodynamics of the soccer ball", Sports Eng.
//!   10:101 (2007); the transition here is centred at 2.5·10⁵.
//! - Supercritical C_D = 0.2 (no-spin trajectory fit): Goff & Carré,
//!   "Trajectory analysis of a soccer ball", Am. J. Phys. 77:1020 (2009).
//! - Subcritical C_D = 0.47: the classic sphere value below the crisis
//!   (Achenbach, J. Fluid Mech. 54:565, 1972); an assumption for a ball.
//! - `C_L = 0.385 S^0.25`: the fit to the University of Sheffield spinning-ball
//!   wind-tunnel data at 18 m/s given in Bourg & Bywalec, *Physics for Game
//!   Developers* (2nd ed., O'Reilly 2013), Eq. 7.56; C_L ≈ 0.24 at S = 0.15.
//! - Spin decay 5 %/s: an assumption; free-flight measurements of curve kicks
//!   over > 20 m show only a small loss of spin (Proceedings 49(1):88, 2020).

use serde::{Deserialize, Serialize};

/// Vectors in the world frame.
pub type V3 = [f64; 3];

/// Drag-coefficient model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DragModel {
    /// A fixed `C_D`.
    Constant(f64),
    /// `C_D(Re)`: a logistic step from `subcritical` to `supercritical` centred
    /// at `re_crit` with width `re_width`.
    Crisis {
        /// C_D below the crisis.
        subcritical: f64,
        /// C_D above it.
        supercritical: f64,
        /// Centre of the crisis.
        re_crit: f64,
        /// Width of the transition.
        re_width: f64,
    },
}

/// Lift-coefficient model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LiftModel {
    /// A fixed `C_L`.
    Constant(f64),
    /// `C_L = coefficient · S^exponent`, capped at `max`.
    Power {
        /// Multiplier.
        coefficient: f64,
        /// Exponent of the spin parameter.
        exponent: f64,
        /// Largest C_L.
        max: f64,
    },
}

/// Air and the coefficient models.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AeroParams {
    /// Air density, kg/m³.
    pub rho: f64,
    /// Kinematic viscosity of air, m²/s (1.5·10⁻⁵ at 20 °C).
    pub kinematic_viscosity: f64,
    /// `C_D(Re)`.
    pub drag: DragModel,
    /// `C_L(S)`.
    pub lift: LiftModel,
    /// Relative spin loss per second in flight.
    pub spin_decay_per_s: f64,
}

impl Default for AeroParams {
    fn default() -> Self {
        AeroParams {
            rho: 1.2,
            kinematic_viscosity: 1.5e-5,
            drag: DragModel::Crisis {
                subcritical: 0.47,
                supercritical: 0.2,
                re_crit: 2.5e5,
                re_width: 2.0e4,
            },
            lift: LiftModel::Power {
                coefficient: 0.385,
                exponent: 0.25,
                max: 0.6,
            },
            spin_decay_per_s: 0.05,
        }
    }
}

fn norm(v: V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl AeroParams {
    /// Reynolds number `Re = v D / ν`.
    pub fn reynolds(&self, speed: f64, radius: f64) -> f64 {
        speed * 2.0 * radius / self.kinematic_viscosity
    }

    /// `C_D(Re)`.
    pub fn drag_coefficient(&self, re: f64) -> f64 {
        match self.drag {
            DragModel::Constant(c) => c,
            DragModel::Crisis {
                subcritical,
                supercritical,
                re_crit,
                re_width,
            } => {
                supercritical
                    + (subcritical - supercritical) / (1.0 + ((re - re_crit) / re_width).exp())
            }
        }
    }

    /// `C_L(S)`, `S = r ω / v` (0 for S ≤ 0).
    pub fn lift_coefficient(&self, s: f64) -> f64 {
        match self.lift {
            LiftModel::Constant(c) => c,
            LiftModel::Power {
                coefficient,
                exponent,
                max,
            } => {
                if s <= 0.0 {
                    0.0
                } else {
                    (coefficient * s.powf(exponent)).min(max)
                }
            }
        }
    }

    /// The aerodynamic force on a ball of radius `radius` (area `π r²`) moving at
    /// `v` with spin `w`, in still air: drag plus Magnus lift (`eq:ball-dynamics`).
    pub fn force(&self, radius: f64, v: V3, w: V3) -> V3 {
        let speed = norm(v);
        if speed < 1e-9 {
            return [0.0; 3];
        }
        let area = std::f64::consts::PI * radius * radius;
        let q = 0.5 * self.rho * area;
        let cd = self.drag_coefficient(self.reynolds(speed, radius));
        let mut f = [
            -q * cd * speed * v[0],
            -q * cd * speed * v[1],
            -q * cd * speed * v[2],
        ];
        let spin = norm(w);
        if spin > 1e-12 {
            let cl = self.lift_coefficient(radius * spin / speed);
            // ½ρA C_L |v|² (ω̂ × v̂) = ½ρA C_L |v| (ω × v) / |ω|
            let wv = cross(w, v);
            for k in 0..3 {
                f[k] += q * cl * speed * wv[k] / spin;
            }
        }
        f
    }

    /// `dω/dt` in flight: exponential decay.
    pub fn spin_rate(&self, w: V3) -> V3 {
        w.map(|c| -self.spin_decay_per_s * c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_hand_computed() {
        let a = AeroParams::default();
        // Re at 8.7 m/s, r 0.11: 8.7 · 0.22 / 1.5e-5 = 127,600 (subcritical)
        assert!((a.reynolds(8.7, 0.11) - 127_600.0).abs() < 1e-6);
        assert!((a.drag_coefficient(127_600.0) - 0.47).abs() < 1e-2);
        assert!(
            (a.drag_coefficient(2.5e5) - 0.335).abs() < 1e-12,
            "midpoint of the crisis"
        );
        assert!((a.drag_coefficient(4e5) - 0.2).abs() < 1e-3);
        // C_L at S = 0.146: 0.385 · 0.146^0.25 = 0.385 · 0.618143 = 0.237985
        assert!((a.lift_coefficient(0.146) - 0.237_985).abs() < 1e-5);
        assert_eq!(a.lift_coefficient(0.0), 0.0);
    }

    #[test]
    fn magnus_force_direction_and_size() {
        // Ball moving +x, spinning +z (counter-clockwise seen from above): the
        // force ω × v points to +y (the ball curves left).
        let a = AeroParams {
            drag: DragModel::Constant(0.0),
            lift: LiftModel::Constant(0.2),
            ..AeroParams::default()
        };
        let f = a.force(0.11, [10.0, 0.0, 0.0], [0.0, 0.0, 20.0]);
        // ½ · 1.2 · π 0.11² · 0.2 · 100 = 0.456159 N
        assert!(f[0].abs() < 1e-12 && f[2].abs() < 1e-12);
        assert!((f[1] - 0.456_159).abs() < 1e-6, "{f:?}");
        // Drag opposes velocity with ½ρA C_D v².
        let d = AeroParams {
            drag: DragModel::Constant(0.25),
            lift: LiftModel::Constant(0.0),
            ..AeroParams::default()
        };
        let f = d.force(0.11, [0.0, -8.0, 0.0], [0.0; 3]);
        // ½ · 1.2 · 0.0380133 · 0.25 · 64 = 0.364928 N along +y
        assert!((f[1] - 0.364_928).abs() < 1e-6 && f[0] == 0.0, "{f:?}");
    }
}
