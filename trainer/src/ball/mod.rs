//! The ball: its parameters (below), the foot–ball impact ([`contact`]), drag and
//! Magnus in flight ([`aero`], [`flight`]), and the contact parameters fitted to
//! published kicks ([`calibration`], least squares in [`fit`]).
//!
//! The ball's physical parameters (a size-5 football by default).

pub mod aero;
pub mod calibration;
pub mod contact;
pub mod fit;
pub mod flight;

use serde::{Deserialize, Serialize};

/// Mass, size and inertia of the ball, and its rolling resistance on the ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallParams {
    /// Mass, kg (Law 2 of the IFAB Laws of the Game: 410–450 g; default 0.43).
    pub mass: f64,
    /// Radius, m (Law 2: circumference 68–70 cm, r 0.108–0.111 m; default 0.11).
    pub radius: f64,
    /// Moment of inertia as a fraction of `m r²`: 2/3 for a thin hollow shell
    /// (an inflated ball), 2/5 for a solid sphere (what rapier's ball collider assumes).
    pub inertia_factor: f64,
    /// Rolling-resistance coefficient on the ground (force `c_rr m g` opposing
    /// rolling); ≈ 0.03 on short grass is an assumption, set it per surface.
    pub rolling_resistance: f64,
}

impl Default for BallParams {
    fn default() -> Self {
        BallParams {
            mass: 0.43,
            radius: 0.11,
            inertia_factor: 2.0 / 3.0,
            rolling_resistance: 0.03,
        }
    }
}

impl BallParams {
    /// Moment of inertia about any diameter, kg·m².
    pub fn inertia(&self) -> f64 {
        self.inertia_factor * self.mass * self.radius * self.radius
    }

    /// Cross-sectional area `π r²`, m².
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.radius * self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_five_hand_computed() {
        let b = BallParams::default();
        // 2/3 · 0.43 · 0.11² = 0.0034687 kg·m²
        assert!((b.inertia() - 0.003_468_7).abs() < 1e-7);
        // π · 0.11² = 0.0380133 m² (Goff & Carré use A ≈ 0.0375 for r = 0.109)
        assert!((b.area() - 0.038_013_3).abs() < 1e-7);
    }
}
