//! Closed-loop acceptance: the response-frontier advance (`eq:frontier`), the
//! acceptance test (`eq:acceptance`) and the trust-region radius update
//! (Sec. `sec:continuation`).

use super::objective::{Eta, FixedTerms};
use super::response::{CHANNELS, Channel, MeanResponse};
use serde::{Deserialize, Serialize};

/// `S_y = diag(b_1, …, b_m)`: the unit scale of each response coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnitScales {
    /// `b_k`, [`CHANNELS`] order.
    pub b: [f64; 4],
}

impl Default for UnitScales {
    /// The scales of the fixed evaluation score (Table `tab:exp-config`):
    /// s_p = 0.06 m, s_t = 5 m/s, s_ω = 18 rad/s, s_v = 15 m/s.
    fn default() -> Self {
        UnitScales {
            b: [0.06, 5.0, 18.0, 15.0],
        }
    }
}

/// The unit vector `u_j` of the coordinates a candidate targets and their
/// desired directions.
///
/// A channel is targeted when the candidate changes one of its parameters
/// (patch: σ_patch; tangential speed: w_tan or σ_tan; spin: w_spin or σ_spin;
/// ball speed: w_speed). Directions: patch error down (towards its target 0),
/// tangential speed towards its target from the incumbent mean, spin and ball
/// speed up. All zero if the candidate changes nothing.
pub fn targeted_direction(
    current: &Eta,
    candidate: &Eta,
    fixed: &FixedTerms,
    mean: &MeanResponse,
) -> [f64; 4] {
    let changed = |a: f64, b: f64| a != b;
    let mut u = [0.0; 4];
    if changed(current.sigma_patch, candidate.sigma_patch) {
        u[Channel::Patch.index()] = if mean.y[Channel::Patch.index()] >= fixed.t_patch {
            -1.0
        } else {
            1.0
        };
    }
    if changed(current.w_tan, candidate.w_tan) || changed(current.sigma_tan, candidate.sigma_tan) {
        u[Channel::Tan.index()] = if mean.y[Channel::Tan.index()] <= fixed.t_tan {
            1.0
        } else {
            -1.0
        };
    }
    if changed(current.w_spin, candidate.w_spin)
        || changed(current.sigma_spin, candidate.sigma_spin)
    {
        u[Channel::Spin.index()] = 1.0;
    }
    if changed(current.w_speed, candidate.w_speed) {
        u[Channel::Speed.index()] = 1.0;
    }
    let norm = u.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 0.0 { u.map(|v| v / norm) } else { u }
}

/// `eq:frontier`: `Δ_j = ⟨S_y⁻¹ [μ(θ̃) − μ(θ_j)], u_j⟩`.
pub fn frontier_advance(
    candidate: &MeanResponse,
    incumbent: &MeanResponse,
    u: &[f64; 4],
    scales: &UnitScales,
) -> f64 {
    CHANNELS
        .iter()
        .map(|&k| {
            let i = k.index();
            (candidate.y[i] - incumbent.y[i]) / scales.b[i] * u[i]
        })
        .sum()
}

/// `eq:acceptance`: accept when `Δ_j ≥ κ` and `q(θ̃) ≥ q_min`.
pub fn accepts(advance: f64, correct_foot_rate: f64, kappa: f64, q_min: f64) -> bool {
    advance >= kappa && correct_foot_rate >= q_min
}

/// The objective trust-region radius and its update rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RadiusRule {
    /// `δ_0`.
    pub initial: f64,
    /// `δ_min`: the loop stops below it.
    pub min: f64,
    /// `δ_max`.
    pub max: f64,
    /// `γ↑ > 1`, expansion on accept.
    pub expand: f64,
    /// `0 < γ↓ < 1`, contraction on reject.
    pub contract: f64,
}

impl Default for RadiusRule {
    /// Table `tab:exp-config`: δ0 = .35, δ ∈ [.02, .60], γ↑/γ↓ = 1.5/.5.
    fn default() -> Self {
        RadiusRule {
            initial: 0.35,
            min: 0.02,
            max: 0.60,
            expand: 1.5,
            contract: 0.5,
        }
    }
}

impl RadiusRule {
    /// The radius after a decision: `min(γ↑ δ, δ_max)` on accept, `γ↓ δ` on reject.
    pub fn next(&self, delta: f64, accepted: bool) -> f64 {
        if accepted {
            (self.expand * delta).min(self.max)
        } else {
            self.contract * delta
        }
    }

    /// True when the loop must stop: `δ < δ_min`.
    pub fn exhausted(&self, delta: f64) -> bool {
        delta < self.min
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mean(y: [f64; 4], q: f64) -> MeanResponse {
        MeanResponse {
            y,
            alignment: 0.9,
            correct_foot_rate: q,
            n: 4096,
            spin_total: None,
        }
    }

    #[test]
    fn paper_first_update_is_accepted() {
        // The first accepted patch-scale update: patch error 15.78 → 4.45 cm.
        let before = mean([0.1578, 4.988, 0.0, 8.296], 0.95);
        let after = mean([0.0445, 6.0, 12.671, 8.5], 0.93);
        let cur = Eta::initial();
        let cand = Eta {
            sigma_patch: 0.10,
            ..cur
        };
        let f = FixedTerms::default();
        let u = targeted_direction(&cur, &cand, &f, &before);
        assert_eq!(u, [-1.0, 0.0, 0.0, 0.0]);
        let adv = frontier_advance(&after, &before, &u, &UnitScales::default());
        // (0.1578 − 0.0445) / 0.06 = 1.888333
        assert!((adv - 1.888_333).abs() < 1e-6, "{adv}");
        assert!(accepts(adv, after.correct_foot_rate, 0.15, 0.85));
        assert!(!accepts(adv, 0.80, 0.15, 0.85), "reliability below q_min");
        assert!(!accepts(0.149, 0.99, 0.15, 0.85), "advance below κ");
    }

    #[test]
    fn two_targeted_coordinates_share_the_unit_vector() {
        let before = mean([0.05, 6.0, 5.0, 8.0], 0.9);
        let after = mean([0.05, 7.0, 8.6, 8.0], 0.9);
        let cur = Eta::initial();
        let cand = Eta {
            sigma_tan: 5.0,
            w_spin: 1.5,
            ..cur
        };
        let u = targeted_direction(&cur, &cand, &FixedTerms::default(), &before);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((u[1] - h).abs() < 1e-15 && (u[2] - h).abs() < 1e-15 && u[0] == 0.0 && u[3] == 0.0);
        // Δ = (1/5 + 3.6/18) / √2 = 0.4 / √2 = 0.282843
        let adv = frontier_advance(&after, &before, &u, &UnitScales::default());
        assert!((adv - 0.282_843).abs() < 1e-6, "{adv}");
        // Tangential speed above its target: the desired direction is down.
        let fast = mean([0.05, 14.0, 5.0, 8.0], 0.9);
        assert!(targeted_direction(&cur, &cand, &FixedTerms::default(), &fast)[1] < 0.0);
    }

    #[test]
    fn radius_rule() {
        let r = RadiusRule::default();
        assert!((r.next(0.35, true) - 0.525).abs() < 1e-15);
        assert_eq!(r.next(0.525, true), 0.60);
        assert_eq!(r.next(0.35, false), 0.175);
        // 0.35 → 0.175 → 0.0875 → 0.04375 → 0.021875 → 0.0109375: four rejections stay
        // above δ_min, the fifth stops the loop.
        let mut d = 0.35;
        for _ in 0..4 {
            d = r.next(d, false);
            assert!(!r.exhausted(d));
        }
        assert!(r.exhausted(r.next(d, false)));
    }
}
