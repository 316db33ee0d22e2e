//! The objective proposal (`eq:proposal`): enumerate the discrete candidate set
//! of Table `tab:exp-config`, keep the admissible candidates inside the trust
//! region `D(η', η) ≤ δ` (`eq:deformation`), and rank them by `Î(η') − β D(η', η)`.

use super::excitation::{Normalizers, mean_sensitivity};
use super::objective::{ETA_DIM, Eta, FixedTerms};
use super::response::{CHANNELS, Channel, Response};
use serde::{Deserialize, Serialize};

/// `eq:deformation`: `D(η', η) = (1/d) Σ_i (log η'_i − log η_i)²`.
pub fn deformation(a: &Eta, b: &Eta) -> f64 {
    let (a, b) = (a.to_array(), b.to_array());
    (0..ETA_DIM)
        .map(|i| (a[i].ln() - b[i].ln()).powi(2))
        .sum::<f64>()
        / ETA_DIM as f64
}

/// The discrete candidate set (Table `tab:exp-config`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateGrid {
    /// `S_patch`, m.
    pub s_patch: Vec<f64>,
    /// `S_tan`, m/s.
    pub s_tan: Vec<f64>,
    /// `S_spin`, rad/s.
    pub s_spin: Vec<f64>,
    /// `W`: multipliers applied to each of the three adjustable weights.
    pub weight_multipliers: Vec<f64>,
}

impl Default for CandidateGrid {
    fn default() -> Self {
        CandidateGrid {
            s_patch: vec![0.02, 0.06, 0.10],
            s_tan: vec![3.0, 5.0, 6.0, 8.0],
            s_spin: vec![15.0, 18.0, 20.0, 25.0, 30.0],
            weight_multipliers: vec![2.0 / 3.0, 1.0, 1.5, 2.0],
        }
    }
}

/// The admissible domain `A(η)`: positive parameters with weights in a band.
///
/// The paper names `A(η_j)` without bounds. Since `Î` grows linearly in each
/// weight, every round would otherwise favour doubling the weights of channels
/// that already have sensitivity; weights outside `[weight_min, weight_max]`
/// (default 1/4 ..= 4, two halvings or doublings of the unit start) are refused
/// so that no channel can swamp the fixed control rewards.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Admissible {
    /// Smallest admissible weight.
    pub weight_min: f64,
    /// Largest admissible weight.
    pub weight_max: f64,
}

impl Default for Admissible {
    fn default() -> Self {
        Admissible {
            weight_min: 0.25,
            weight_max: 4.0,
        }
    }
}

impl Admissible {
    /// True if `eta` lies in the domain.
    pub fn contains(&self, eta: &Eta) -> bool {
        let w = [eta.w_tan, eta.w_spin, eta.w_speed];
        let all_positive = eta.to_array().iter().all(|v| v.is_finite() && *v > 0.0);
        all_positive
            && w.iter()
                .all(|v| (self.weight_min..=self.weight_max).contains(v))
    }
}

/// One ranked candidate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    /// The candidate objective `η'`.
    pub eta: Eta,
    /// `Î_j(η')`.
    pub excitation: f64,
    /// `Î_j(η') − Î_j(η_j)`.
    pub gain: f64,
    /// `D(η', η_j)`.
    pub deformation: f64,
    /// `Î_j(η') − β D(η', η_j)`, the ranking key.
    pub score: f64,
}

/// Everything the ranking needs besides the bank.
#[derive(Clone, Copy, Debug)]
pub struct RankInputs<'a> {
    /// The incumbent `η_j`.
    pub current: &'a Eta,
    /// Trust-region radius `δ_j`.
    pub delta: f64,
    /// Penalty `β` on deformation.
    pub beta: f64,
    /// Fixed parts of the objective.
    pub fixed: &'a FixedTerms,
    /// `Z_{j,k}`, fixed while scoring.
    pub normalizers: &'a Normalizers,
    /// Candidate set.
    pub grid: &'a CandidateGrid,
    /// Admissible domain.
    pub admissible: &'a Admissible,
    /// Candidates to leave out (e.g. already rejected at this iterate).
    pub exclude: &'a [Eta],
}

/// Mean sensitivity of each channel at each scale the grid offers, computed once
/// per bank: the excitation of any candidate is then a weighted sum.
struct SensitivityCache {
    patch: Vec<f64>,
    tan: Vec<f64>,
    spin: Vec<f64>,
    speed: f64,
}

impl SensitivityCache {
    fn new(bank: &[Response], fixed: &FixedTerms, grid: &CandidateGrid) -> Self {
        let per = |k: Channel, scales: &[f64]| -> Vec<f64> {
            scales
                .iter()
                .map(|&s| mean_sensitivity(bank, fixed, k, s))
                .collect()
        };
        SensitivityCache {
            patch: per(Channel::Patch, &grid.s_patch),
            tan: per(Channel::Tan, &grid.s_tan),
            spin: per(Channel::Spin, &grid.s_spin),
            speed: mean_sensitivity(bank, fixed, Channel::Speed, fixed.sigma_speed),
        }
    }
}

/// `eq:proposal` over the whole grid: every admissible candidate `η' ≠ η_j` with
/// `D(η', η_j) ≤ δ_j`, best first (ties keep grid order, so the ranking is
/// deterministic). Empty if none qualifies.
pub fn rank(bank: &[Response], inputs: &RankInputs<'_>) -> Vec<Proposal> {
    let RankInputs {
        current,
        delta,
        beta,
        fixed,
        normalizers: z,
        grid,
        admissible,
        exclude,
    } = *inputs;
    let cache = SensitivityCache::new(bank, fixed, grid);
    let current_excitation = super::excitation::excitation(bank, fixed, current, z);
    let zi = |k: Channel| 1.0 / z.z[k.index()];
    let mut out = Vec::new();
    for (ip, &sp) in grid.s_patch.iter().enumerate() {
        for (it, &st) in grid.s_tan.iter().enumerate() {
            for (is, &ss) in grid.s_spin.iter().enumerate() {
                for &mt in &grid.weight_multipliers {
                    for &ms in &grid.weight_multipliers {
                        for &mv in &grid.weight_multipliers {
                            let eta = Eta {
                                w_tan: current.w_tan * mt,
                                w_spin: current.w_spin * ms,
                                w_speed: current.w_speed * mv,
                                sigma_patch: sp,
                                sigma_tan: st,
                                sigma_spin: ss,
                            };
                            if eta == *current
                                || !admissible.contains(&eta)
                                || exclude.contains(&eta)
                            {
                                continue;
                            }
                            let d = deformation(&eta, current);
                            if d > delta {
                                continue;
                            }
                            let excitation = fixed.w_patch * zi(Channel::Patch) * cache.patch[ip]
                                + eta.w_tan * zi(Channel::Tan) * cache.tan[it]
                                + eta.w_spin * zi(Channel::Spin) * cache.spin[is]
                                + eta.w_speed * zi(Channel::Speed) * cache.speed;
                            out.push(Proposal {
                                eta,
                                excitation,
                                gain: excitation - current_excitation,
                                deformation: d,
                                score: excitation - beta * d,
                            });
                        }
                    }
                }
            }
        }
    }
    // Stable sort: equal scores keep the enumeration order.
    out.sort_by(|a, b| b.score.total_cmp(&a.score));
    out
}

/// For `fig:geom`: each channel's normalised excitation `(w_k / Z_k) mean g_k` at
/// every scale the grid offers for it, under the incumbent weights.
pub fn excitation_over_scales(
    bank: &[Response],
    fixed: &FixedTerms,
    eta: &Eta,
    z: &Normalizers,
    grid: &CandidateGrid,
) -> Vec<(Channel, f64, f64)> {
    let mut out = Vec::new();
    for k in CHANNELS {
        let (w, s0) = fixed.weight_and_scale(eta, k);
        let scales: &[f64] = match k {
            Channel::Patch => &grid.s_patch,
            Channel::Tan => &grid.s_tan,
            Channel::Spin => &grid.s_spin,
            Channel::Speed => std::slice::from_ref(&s0),
        };
        for &s in scales {
            out.push((
                k,
                s,
                w / z.z[k.index()] * mean_sensitivity(bank, fixed, k, s),
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rise::excitation::{DEFAULT_DISTANCE_FLOORS, excitation};
    use proptest::prelude::*;

    fn prior_bank() -> Vec<Response> {
        // A straight-kick prior: patch error 12–20 cm, tangential speed ~5 m/s,
        // no spin, ball speed ~8.3 m/s (cf. Direct PPO in tab:physical-outcomes).
        (0..256)
            .map(|i| {
                let u = i as f64 / 255.0;
                Response {
                    e_patch: 0.12 + 0.08 * u,
                    v_tan: 4.5 + u,
                    spin: 0.0,
                    spin_total: 0.0,
                    v_ball: 8.0 + 0.6 * u,
                    alignment: 0.85,
                    correct_foot: true,
                }
            })
            .collect()
    }

    #[test]
    fn deformation_hand_computed() {
        let a = Eta::initial();
        let b = Eta {
            sigma_patch: 0.06,
            ..a
        };
        // (ln 3)² / 6 = 1.206949 / 6 = 0.201158
        assert!((deformation(&b, &a) - 0.201_158).abs() < 1e-6);
        let c = Eta {
            sigma_patch: 0.10,
            ..a
        };
        // (ln 5)² / 6 = 2.590290 / 6 = 0.431715: outside δ0 = 0.35
        assert!((deformation(&c, &a) - 0.431_715).abs() < 1e-6);
        assert_eq!(deformation(&a, &a), 0.0);
    }

    fn inputs<'a>(
        current: &'a Eta,
        delta: f64,
        fixed: &'a FixedTerms,
        z: &'a Normalizers,
        grid: &'a CandidateGrid,
        adm: &'a Admissible,
    ) -> RankInputs<'a> {
        RankInputs {
            current,
            delta,
            beta: 1.0,
            fixed,
            normalizers: z,
            grid,
            admissible: adm,
            exclude: &[],
        }
    }

    #[test]
    fn full_grid_size_and_ranking_matches_direct_excitation() {
        let bank = prior_bank();
        let f = FixedTerms::default();
        let z = Normalizers::from_bank(&bank, &f, DEFAULT_DISTANCE_FLOORS);
        let g = CandidateGrid::default();
        let adm = Admissible::default();
        let cur = Eta::initial();
        // With an unbounded radius every grid point but the incumbent is a candidate.
        let all = rank(&bank, &inputs(&cur, f64::INFINITY, &f, &z, &g, &adm));
        assert_eq!(all.len(), 3 * 4 * 5 * 64 - 1);
        for p in all.iter().step_by(97) {
            let direct = excitation(&bank, &f, &p.eta, &z);
            assert!((p.excitation - direct).abs() <= 1e-12 * direct.abs().max(1.0));
            assert!((p.score - (p.excitation - p.deformation)).abs() < 1e-12);
        }
        assert!(all.windows(2).all(|w| w[0].score >= w[1].score));
    }

    #[test]
    fn the_winner_is_the_argmax_inside_the_trust_region() {
        // eq:proposal by brute force: over the whole grid, the best Î − βD among
        // admissible candidates with D ≤ δ0 = 0.35 is the ranked list's first.
        let bank = prior_bank();
        let f = FixedTerms::default();
        let z = Normalizers::from_bank(&bank, &f, DEFAULT_DISTANCE_FLOORS);
        let g = CandidateGrid::default();
        let adm = Admissible::default();
        let cur = Eta::initial();
        let ranked = rank(&bank, &inputs(&cur, 0.35, &f, &z, &g, &adm));
        let all = rank(&bank, &inputs(&cur, f64::INFINITY, &f, &z, &g, &adm));
        let brute = all
            .iter()
            .filter(|p| deformation(&p.eta, &cur) <= 0.35)
            .map(|p| excitation(&bank, &f, &p.eta, &z) - deformation(&p.eta, &cur))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((ranked[0].score - brute).abs() < 1e-12);
        assert!(ranked.iter().all(|p| p.deformation <= 0.35));
        assert!(ranked.len() < all.len());
        // The 2 cm → 10 cm patch widening is outside δ0 (D = 0.4317), 2 → 6 cm inside.
        assert!(ranked.iter().all(|p| p.eta.sigma_patch != 0.10));
        assert!(ranked.iter().any(|p| p.eta.sigma_patch == 0.06));
        // Widening the starved patch kernel gains excitation; a spin-only edit on a
        // zero-spin prior gains none (cor:sat).
        let only = |f: &dyn Fn(&Eta) -> bool| ranked.iter().find(|p| f(&p.eta)).copied().unwrap();
        let patch = only(&|e| {
            e.sigma_patch == 0.06
                && Eta {
                    sigma_patch: 0.02,
                    ..*e
                } == cur
        });
        assert!(patch.gain > 0.0, "{patch:?}");
        let spin = only(&|e| {
            e.sigma_spin == 18.0
                && Eta {
                    sigma_spin: 15.0,
                    ..*e
                } == cur
        });
        assert!(spin.gain.abs() < 1e-12, "{spin:?}");
        let spin_w = only(&|e| e.w_spin == 2.0 && Eta { w_spin: 1.0, ..*e } == cur);
        assert!(spin_w.gain.abs() < 1e-12, "{spin_w:?}");
    }

    #[test]
    fn exclusion_and_admissibility() {
        let bank = prior_bank();
        let f = FixedTerms::default();
        let z = Normalizers::from_bank(&bank, &f, DEFAULT_DISTANCE_FLOORS);
        let g = CandidateGrid::default();
        let adm = Admissible {
            weight_min: 0.9,
            weight_max: 1.1,
        };
        let cur = Eta::initial();
        let mut inp = inputs(&cur, 0.35, &f, &z, &g, &adm);
        let ranked = rank(&bank, &inp);
        assert!(
            ranked
                .iter()
                .all(|p| p.eta.w_tan == 1.0 && p.eta.w_spin == 1.0 && p.eta.w_speed == 1.0)
        );
        let first = ranked[0].eta;
        let excluded = [first];
        inp.exclude = &excluded;
        let again = rank(&bank, &inp);
        assert_eq!(again.len(), ranked.len() - 1);
        assert!(again.iter().all(|p| p.eta != first));
    }

    fn eta_strategy() -> impl Strategy<Value = Eta> {
        prop::array::uniform6(0.01f64..50.0).prop_map(Eta::from_array)
    }

    proptest! {
        #[test]
        fn deformation_is_nonnegative_and_zero_only_at_equality(a in eta_strategy(), b in eta_strategy()) {
            let d = deformation(&a, &b);
            prop_assert!(d >= 0.0);
            prop_assert_eq!(deformation(&a, &a), 0.0);
            if a != b {
                prop_assert!(d > 0.0);
            }
            prop_assert!((d - deformation(&b, &a)).abs() <= 1e-12 * d.max(1.0));
        }

        #[test]
        fn every_proposal_is_admissible_and_inside_the_trust_region(
            w in prop::array::uniform3(0.2f64..5.0),
            sp in prop::sample::select(vec![0.02, 0.06, 0.10]),
            delta in 0.0f64..0.8,
        ) {
            let bank = prior_bank();
            let f = FixedTerms::default();
            let z = Normalizers::from_bank(&bank, &f, DEFAULT_DISTANCE_FLOORS);
            let g = CandidateGrid::default();
            let adm = Admissible::default();
            let cur = Eta { w_tan: w[0], w_spin: w[1], w_speed: w[2], sigma_patch: sp, sigma_tan: 5.0, sigma_spin: 18.0 };
            for p in rank(&bank, &inputs(&cur, delta, &f, &z, &g, &adm)) {
                prop_assert!(p.deformation <= delta);
                prop_assert!(adm.contains(&p.eta));
                prop_assert!(p.eta != cur);
            }
        }
    }
}
