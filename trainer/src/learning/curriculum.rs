//! The learning-progress curriculum baseline: an automatic teacher over the
//! objective parameters η that picks, each round, the objective whose competence
//! is changing fastest (absolute learning progress, after Portelas et al. 2020,
//! "Teacher algorithms for curriculum learning of Deep RL in continuously
//! parameterized environments").
//!
//! The teacher's tasks ("arms") are a seeded sample of the same discrete candidate
//! set RISE draws from (Table `tab:exp-config`), plus the starting objective.
//! Competence on arm `i` is the mean response objective `r_{η_i}(y)` of the
//! current policy on the matched bank; since every arm is a rescoring of the same
//! cached responses, each round updates every arm's progress:
//! `ALP_i ← (1 − s) ALP_i + s |c_i(now) − c_i(before)|`. With probability ε (and
//! in the first round) the teacher explores uniformly. It accepts every trained
//! policy: a curriculum does not roll back.

use crate::rise::proposal::{Admissible, CandidateGrid};
use crate::rise::{Eta, FixedTerms, Response};
use crate::rng::SplitMix64;
use serde::{Deserialize, Serialize};

/// The teacher's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LpConfig {
    /// Number of arms (the starting objective and `arms − 1` samples of the grid).
    pub arms: usize,
    /// Probability of a uniformly random arm.
    pub epsilon: f64,
    /// Smoothing `s` of the progress estimate.
    pub smoothing: f64,
}

impl Default for LpConfig {
    /// 16 arms, ε = 0.2 (ALP-GMM's random-task fraction), s = 0.5.
    fn default() -> Self {
        LpConfig {
            arms: 16,
            epsilon: 0.2,
            smoothing: 0.5,
        }
    }
}

/// The teacher's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LpTeacher {
    /// Settings.
    pub config: LpConfig,
    /// The arms.
    pub arms: Vec<Eta>,
    /// Competence of each arm on the latest responses.
    pub competence: Vec<f64>,
    /// Absolute learning progress of each arm.
    pub progress: Vec<f64>,
    /// Arms picked, in order.
    pub picks: Vec<usize>,
    fixed: FixedTerms,
    rng: SplitMix64,
}

/// Mean `r_η(y)` over `responses` (the competence on objective η).
pub fn competence(fixed: &FixedTerms, eta: &Eta, responses: &[Response]) -> f64 {
    if responses.is_empty() {
        return 0.0;
    }
    responses.iter().map(|y| fixed.reward(eta, y)).sum::<f64>() / responses.len() as f64
}

impl LpTeacher {
    /// A teacher starting at `eta0`, whose policy gave `responses`.
    pub fn new(
        config: LpConfig,
        eta0: Eta,
        grid: &CandidateGrid,
        admissible: &Admissible,
        fixed: FixedTerms,
        responses: &[Response],
        seed: u64,
    ) -> LpTeacher {
        let mut rng = SplitMix64::new(seed);
        let mut arms = vec![eta0];
        let pick = |rng: &mut SplitMix64, v: &[f64]| v[rng.below(v.len())];
        let mut tries = 0;
        while arms.len() < config.arms.max(1) && tries < 100 * config.arms.max(1) {
            tries += 1;
            let w = &grid.weight_multipliers;
            let eta = Eta {
                w_tan: eta0.w_tan * pick(&mut rng, w),
                w_spin: eta0.w_spin * pick(&mut rng, w),
                w_speed: eta0.w_speed * pick(&mut rng, w),
                sigma_patch: pick(&mut rng, &grid.s_patch),
                sigma_tan: pick(&mut rng, &grid.s_tan),
                sigma_spin: pick(&mut rng, &grid.s_spin),
            };
            if admissible.contains(&eta) && !arms.contains(&eta) {
                arms.push(eta);
            }
        }
        let competence = arms
            .iter()
            .map(|e| competence(&fixed, e, responses))
            .collect();
        let n = arms.len();
        LpTeacher {
            config,
            arms,
            competence,
            progress: vec![0.0; n],
            picks: Vec::new(),
            fixed,
            rng,
        }
    }

    /// The arm to train next.
    pub fn propose(&mut self) -> usize {
        let explore = self.rng.uniform() < self.config.epsilon;
        let best = self
            .progress
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
            .map(|(i, &p)| (i, p));
        let arm = match best {
            Some((i, p)) if !explore && p > 0.0 => i,
            _ => self.rng.below(self.arms.len()),
        };
        self.picks.push(arm);
        arm
    }

    /// Updates every arm's progress from the trained policy's responses.
    pub fn observe(&mut self, responses: &[Response]) {
        let s = self.config.smoothing;
        for i in 0..self.arms.len() {
            let c = competence(&self.fixed, &self.arms[i], responses);
            self.progress[i] = (1.0 - s) * self.progress[i] + s * (c - self.competence[i]).abs();
            self.competence[i] = c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bank(spin: f64, e: f64) -> Vec<Response> {
        (0..8)
            .map(|i| Response::new(e, 1.0, spin + i as f64 * 0.1, 5.0, 0.9, true))
            .collect()
    }

    #[test]
    fn competence_hand_computed() {
        // Eta::initial on y = (0.02, 12, 15, 15): bell(0.02; 0, 0.02) = e^-1,
        // bell(12; 12, 3) = 1, sat(15; 15) = 1 − e^-1, sat(15; 15) = 1 − e^-1.
        let f = FixedTerms::default();
        let y = [Response::new(0.02, 12.0, 15.0, 15.0, 1.0, true)];
        let e1 = (-1.0f64).exp();
        let want = e1 + 1.0 + 2.0 * (1.0 - e1);
        assert!((competence(&f, &Eta::initial(), &y) - want).abs() < 1e-12);
        assert_eq!(competence(&f, &Eta::initial(), &[]), 0.0);
    }

    #[test]
    fn picks_the_arm_whose_competence_moves_most() {
        let f = FixedTerms::default();
        let cfg = LpConfig {
            epsilon: 0.0,
            ..LpConfig::default()
        };
        let grid = CandidateGrid::default();
        let adm = Admissible::default();
        let mut t = LpTeacher::new(cfg, Eta::initial(), &grid, &adm, f, &bank(2.0, 0.1), 5);
        assert_eq!(t.arms.len(), 16);
        assert_eq!(t.arms[0], Eta::initial());
        assert!(t.arms.iter().all(|e| adm.contains(e)));
        // First round: no progress yet, a random arm.
        let first = t.propose();
        assert!(first < 16);
        // Spin rises and the patch error falls: progress is largest on the arm
        // whose objective changes most between the two response sets.
        let after = bank(12.0, 0.03);
        let want = (0..16)
            .max_by(|&a, &b| {
                let d = |i: usize| {
                    (competence(&f, &t.arms[i], &after)
                        - competence(&f, &t.arms[i], &bank(2.0, 0.1)))
                    .abs()
                };
                d(a).total_cmp(&d(b)).then(b.cmp(&a))
            })
            .unwrap();
        t.observe(&after);
        assert_eq!(t.propose(), want);
        assert_eq!(t.picks.len(), 2);
        // Seeded: the same arms and picks again.
        let mut u = LpTeacher::new(
            t.config.clone(),
            Eta::initial(),
            &grid,
            &adm,
            f,
            &bank(2.0, 0.1),
            5,
        );
        assert_eq!(u.arms, t.arms);
        assert_eq!(u.propose(), first);
    }
}
