//! The frontier advance of a run's rounds against its prior over the PPO
//! iterations spent: how long a round must train before a candidate's advance
//! `Δ` (`eq:frontier`) can pass κ (`eq:acceptance`).
//!
//! RISE trains each candidate for a fixed number of iterations and then tests
//! `Δ ≥ κ` once; too few and a candidate that would pass is rejected. A
//! `direct` run at a candidate's objective (`bk-train adapt --method direct
//! --eta0 η′ --inner K`) evaluates the bank every `K` iterations, so its
//! rounds trace `Δ` against iterations for that candidate: each round's mean
//! responses against the prior's, in the direction of the candidate's change
//! from the task's `η_0` ([`targeted_direction`]), scaled by `S_y`.

use super::adapt::AdaptState;
use crate::report::plot::{Figure, PlotError, Series, Style, write_panels};
use crate::rise::acceptance::{frontier_advance, targeted_direction};
use crate::rise::{Eta, MeanResponse};
use std::path::Path;

/// One round's advance.
#[derive(Clone, Debug, PartialEq)]
pub struct AdvancePoint {
    /// The round.
    pub round: usize,
    /// PPO iterations the run had spent when the round was evaluated.
    pub iterations: u64,
    /// The objective it trained on.
    pub eta: Eta,
    /// `Δ` against the prior (`eq:frontier`).
    pub advance: f64,
    /// Its mean responses on the bank.
    pub mean: MeanResponse,
}

/// The advance of every round of `state` against its prior's bank means, in
/// the direction of the round's objective's change from the task's own `η_0`
/// ([`Eta::initial`], `1,1,1,0.02,3,15`: the direction RISE's first round
/// would test that objective in; a `direct` run given `--eta0 η′` records
/// η′ as its own `eta0`).
pub fn advance_curve(state: &AdaptState) -> Vec<AdvancePoint> {
    let c = &state.config;
    let from = Eta::initial();
    state
        .rounds
        .iter()
        .map(|r| {
            let u = targeted_direction(&from, &r.eta, &c.rise.fixed, &state.prior_mean);
            AdvancePoint {
                round: r.round,
                iterations: r.iterations_used,
                eta: r.eta,
                advance: frontier_advance(&r.mean, &state.prior_mean, &u, &c.rise.unit_scales),
                mean: r.mean,
            }
        })
        .collect()
}

/// The curve as a table: one row per round (iterations, Δ, the four mean
/// responses, q), the prior's row first.
pub fn advance_table(state: &AdaptState, points: &[AdvancePoint]) -> String {
    let mut out = String::from(
        "iterations  advance  patch_cm  v_tan_mps  sidespin_radps  ball_mps  right_foot_pct\n",
    );
    let row = |out: &mut String, it: u64, d: f64, m: &MeanResponse| {
        out.push_str(&format!(
            "{it:>10}  {d:>7.3}  {:>8.2}  {:>9.2}  {:>14.2}  {:>8.2}  {:>14.1}\n",
            100.0 * m.y[0],
            m.y[1],
            m.y[2],
            m.y[3],
            100.0 * m.correct_foot_rate
        ));
    };
    row(&mut out, 0, 0.0, &state.prior_mean);
    for p in points {
        row(&mut out, p.iterations, p.advance, &p.mean);
    }
    out
}

/// Draws the curve: `Δ` with κ marked, and the patch error and sidespin
/// beside it, against the iterations spent (the prior at 0).
pub fn plot_advance(
    state: &AdaptState,
    points: &[AdvancePoint],
    caption: &str,
    path: &Path,
) -> Result<(), PlotError> {
    let c = &state.config;
    let with_prior = |f: &dyn Fn(&MeanResponse) -> f64| -> Vec<(f64, f64)> {
        std::iter::once((0.0, f(&state.prior_mean)))
            .chain(points.iter().map(|p| (p.iterations as f64, f(&p.mean))))
            .collect()
    };
    let eta = points.last().map(|p| p.eta).unwrap_or(c.eta0);
    let from = Eta::initial();
    let advance: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
        .chain(points.iter().map(|p| (p.iterations as f64, p.advance)))
        .collect();
    let panels = [
        Figure::new(
            "Frontier advance Δ against the prior (eq:frontier)",
            "PPO iterations",
            "Δ (unit-scaled)",
        )
        .with(Series::new("Δ", advance, Style::LineDots, 0))
        .mark(c.rise.kappa, format!("κ = {}", c.rise.kappa)),
        Figure::new("Mean patch error", "PPO iterations", "patch error, cm")
            .with(Series::new(
                "patch error",
                with_prior(&|m| 100.0 * m.y[0]),
                Style::LineDots,
                1,
            ))
            .mark(6.0, "target ē = 6 cm"),
        Figure::new("Mean sidespin", "PPO iterations", "sidespin, rad/s")
            .with(Series::new(
                "sidespin",
                with_prior(&|m| m.y[2]),
                Style::LineDots,
                2,
            ))
            .mark(10.0, "target ω̄ = 10 rad/s"),
    ];
    let list = |e: &Eta| {
        e.to_array()
            .iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    write_panels(
        &format!("Δ against PPO iterations at η′ = ({})", list(&eta)),
        &format!(
            "{caption}\nη′ = (w_tan, w_spin, w_speed, σ_patch, σ_tan, σ_spin), trained from the prior; Δ in the direction of its change from η₀ = ({})",
            list(&from)
        ),
        &panels,
        900,
        320,
        path,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::adapt::{AdaptConfig, Method, RoundRecord, Teacher};

    fn mean(patch: f64, tan: f64, spin: f64, speed: f64) -> MeanResponse {
        MeanResponse {
            y: [patch, tan, spin, speed],
            alignment: 0.9,
            correct_foot_rate: 1.0,
            n: 4,
            spin_total: None,
        }
    }

    #[test]
    fn the_advance_of_a_widened_patch_scale_hand_computed() {
        let mut config = AdaptConfig::cpu(Method::DirectFinal, 1);
        let mut eta = config.eta0;
        eta.sigma_patch = 0.10;
        // As `adapt --method direct --eta0 η′` records it.
        config.eta0 = eta;
        let round = |k: usize, it: u64, m: MeanResponse| RoundRecord {
            round: k,
            eta,
            checkpoint: format!("round-{k:03}.bkppo"),
            accepted: true,
            mean: m,
            score: 0.0,
            iterations_used: it,
            train_s: 0.0,
            eval_s: 0.0,
        };
        let state = AdaptState {
            teacher: Teacher::Direct(eta),
            incumbent_eta: eta,
            incumbent: "round-001.bkppo".into(),
            incumbent_responses: Vec::new(),
            prior_mean: mean(0.158, 1.0, 0.5, 7.0),
            prior_score: 0.0,
            // The spin and speed move too, but only the patch is targeted.
            rounds: vec![
                round(0, 20, mean(0.152, 1.2, 3.0, 7.5)),
                round(1, 40, mean(0.140, 1.4, 6.0, 7.0)),
            ],
            iterations_used: 40,
            log_rows: 40,
            finished: None,
            config,
        };
        let c = advance_curve(&state);
        // Only σ_patch changed: u = (−1, 0, 0, 0) (the patch error is above
        // its target 0); Δ = (0.158 − e) / 0.06: 0.6 cm → 0.1, 1.8 cm → 0.3.
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].iterations, c[1].iterations), (20, 40));
        assert!((c[0].advance - 0.1).abs() < 1e-9, "{}", c[0].advance);
        assert!((c[1].advance - 0.3).abs() < 1e-9, "{}", c[1].advance);
        let t = advance_table(&state, &c);
        assert_eq!(t.lines().count(), 4);
        assert!(
            t.lines().nth(3).unwrap().contains("  0.300     14.00"),
            "{t}"
        );
        let dir = std::env::temp_dir().join(format!("bk-advance-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        plot_advance(&state, &c, "test", &dir.join("a.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("a.svg")).unwrap();
        assert!(svg.contains("κ = 0.15"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
