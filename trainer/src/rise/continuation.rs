//! RISE as a state machine that a training loop drives (Sec. `sec:continuation`):
//!
//! ```text
//! loop {
//!     match rise.propose()? {                       // eq:proposal on the cached bank
//!         Step::Stop(reason) => break,
//!         Step::Train(p) => {
//!             let policy = ppo_warm_start(best_checkpoint, p.eta);   // inner budget
//!             let responses = evaluate(policy, matched_contexts);    // same bank
//!             rise.evaluate(responses, Some(checkpoint_name))?;      // eq:acceptance
//!         }
//!     }
//! }
//! ```
//!
//! The whole state — incumbent, radius, cached bank, every round with its
//! candidate, excitation, Δ, q and decision — serialises to JSON
//! ([`Rise::to_json`] / [`Rise::from_json`]), so an interrupted run resumes where
//! it stopped and the history can be plotted. The ablations of the paper are
//! settings of the same machine: [`Selection::Random`] (RISE without ranking) and
//! [`Feedback::AcceptAll`] (RISE without feedback).

use super::acceptance::{RadiusRule, UnitScales, accepts, frontier_advance, targeted_direction};
use super::excitation::{DEFAULT_DISTANCE_FLOORS, Normalizers, excitation};
use super::objective::{Eta, FixedTerms};
use super::proposal::{
    Admissible, CandidateGrid, Proposal, RankInputs, excitation_over_scales, rank,
};
use super::response::{Channel, MeanResponse, Response};
use crate::rng::SplitMix64;
use serde::{Deserialize, Serialize};

/// How a candidate is picked from the ranked list.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Selection {
    /// The best-ranked (RISE).
    Ranked,
    /// Uniformly at random (the No-Rank ablation), from a seeded generator.
    Random {
        /// Seed.
        seed: u64,
    },
}

/// Whether `eq:acceptance` is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feedback {
    /// Accept only on response progress and reliability (RISE).
    Verified,
    /// Accept every candidate (the No-Feedback ablation); the radius still follows
    /// the accept rule.
    AcceptAll,
}

/// Every setting of the RISE loop, in one typed config (defaults: Table
/// `tab:exp-config`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RiseConfig {
    /// Trust-region radius: δ0, bounds and γ↑/γ↓.
    pub radius: RadiusRule,
    /// Deformation penalty β of `eq:proposal`.
    pub beta: f64,
    /// Frontier threshold κ of `eq:acceptance`.
    pub kappa: f64,
    /// Reliability threshold q_min of `eq:acceptance`.
    pub q_min: f64,
    /// Stop when no ranked candidate raises the excitation by more than this.
    pub min_gain: f64,
    /// The discrete candidate set.
    pub grid: CandidateGrid,
    /// The admissible domain.
    pub admissible: Admissible,
    /// Fixed parts of the response objective.
    pub fixed: FixedTerms,
    /// `S_y` of `eq:frontier`.
    pub unit_scales: UnitScales,
    /// Floors of the normalisers' typical distances.
    pub distance_floors: [f64; 4],
    /// Most candidates to train (the budget; `None`: until another stop).
    pub max_rounds: Option<usize>,
    /// Candidate selection.
    pub selection: Selection,
    /// Acceptance.
    pub feedback: Feedback,
}

impl Default for RiseConfig {
    fn default() -> Self {
        RiseConfig {
            radius: RadiusRule::default(),
            beta: 1.0,
            kappa: 0.15,
            q_min: 0.85,
            min_gain: 0.0,
            grid: CandidateGrid::default(),
            admissible: Admissible::default(),
            fixed: FixedTerms::default(),
            unit_scales: UnitScales::default(),
            distance_floors: DEFAULT_DISTANCE_FLOORS,
            max_rounds: None,
            selection: Selection::Ranked,
            feedback: Feedback::Verified,
        }
    }
}

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// The radius fell below δ_min.
    RadiusBelowMin,
    /// No admissible proposal gains excitation.
    NoExcitationGain,
    /// The training budget is spent.
    Budget,
}

/// What the training loop should do next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// Warm-start PPO from the last accepted checkpoint with this objective, then
    /// call [`Rise::evaluate`].
    Train(Proposal),
    /// Done.
    Stop(StopReason),
}

/// The outcome of one evaluated candidate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// Accepted.
    pub accepted: bool,
    /// Δ of `eq:frontier`.
    pub advance: f64,
    /// q of the candidate.
    pub correct_foot_rate: f64,
    /// The radius from now on.
    pub delta: f64,
}

/// One channel's excitation at one admissible scale (for `fig:geom`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaleExcitation {
    /// Channel.
    pub channel: Channel,
    /// Scale σ.
    pub sigma: f64,
    /// `(w_k / Z_k) · mean g_k(σ)` under the incumbent weights.
    pub excitation: f64,
}

/// One round of the loop: a proposal and, once evaluated, its decision.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Round {
    /// Round number, from 0.
    pub round: usize,
    /// Accepted iterate `j` the proposal was made at.
    pub iterate: usize,
    /// Radius `δ_j` at proposal time.
    pub delta: f64,
    /// Incumbent `η_j`.
    pub incumbent: Eta,
    /// `Î_j(η_j)`.
    pub incumbent_excitation: f64,
    /// `Z_{j,k}`.
    pub normalizers: Normalizers,
    /// The proposal trained.
    pub proposal: Proposal,
    /// How many candidates were ranked.
    pub candidates_ranked: usize,
    /// Excitation over the admissible scales at this iterate.
    pub scales: Vec<ScaleExcitation>,
    /// `μ(θ_j)`, the incumbent's mean response on the bank.
    pub incumbent_mean: MeanResponse,
    /// `u_j`.
    pub direction: [f64; 4],
    /// `μ(θ̃)`, once evaluated.
    pub candidate_mean: Option<MeanResponse>,
    /// The decision, once evaluated.
    pub decision: Option<Decision>,
    /// The training loop's name for the candidate checkpoint.
    pub checkpoint: Option<String>,
}

/// Misuse of the state machine or bad responses.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RiseError {
    /// The response bank is empty.
    #[error("the response bank is empty")]
    EmptyBank,
    /// A response holds a NaN or infinity.
    #[error("response {index} is not finite")]
    NonFinite {
        /// Index in the bank.
        index: usize,
    },
    /// The candidate was evaluated on another number of contexts.
    #[error("the candidate was evaluated on {found} contexts, the bank has {expected}")]
    BankSize {
        /// Responses given.
        found: usize,
        /// Bank size.
        expected: usize,
    },
    /// `propose` while a candidate awaits evaluation, or `evaluate` without one.
    #[error("{0}")]
    OutOfOrder(&'static str),
    /// The incumbent is outside the admissible domain.
    #[error("the initial objective is not admissible")]
    Inadmissible,
    /// The state could not be (de)serialised.
    #[error("RISE state JSON: {0}")]
    Json(String),
}

/// The RISE loop's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rise {
    /// Settings.
    pub config: RiseConfig,
    eta: Eta,
    delta: f64,
    iterate: usize,
    bank: Vec<Response>,
    normalizers: Normalizers,
    rejected_here: Vec<Eta>,
    pending: bool,
    history: Vec<Round>,
    stopped: Option<StopReason>,
    rng: SplitMix64,
}

fn check_bank(bank: &[Response]) -> Result<(), RiseError> {
    if bank.is_empty() {
        return Err(RiseError::EmptyBank);
    }
    match bank.iter().position(|r| !r.is_finite()) {
        Some(index) => Err(RiseError::NonFinite { index }),
        None => Ok(()),
    }
}

impl Rise {
    /// Starts from the prior's objective `eta0` and its cached responses on the
    /// fixed bank of matched contexts.
    pub fn new(config: RiseConfig, eta0: Eta, bank: Vec<Response>) -> Result<Rise, RiseError> {
        check_bank(&bank)?;
        if !config.admissible.contains(&eta0) {
            return Err(RiseError::Inadmissible);
        }
        let normalizers = Normalizers::from_bank(&bank, &config.fixed, config.distance_floors);
        let seed = match config.selection {
            Selection::Random { seed } => seed,
            Selection::Ranked => 0,
        };
        Ok(Rise {
            delta: config.radius.initial,
            eta: eta0,
            iterate: 0,
            bank,
            normalizers,
            rejected_here: Vec::new(),
            pending: false,
            history: Vec::new(),
            stopped: None,
            rng: SplitMix64::new(seed),
            config,
        })
    }

    /// The incumbent objective `η_j`.
    pub fn eta(&self) -> &Eta {
        &self.eta
    }

    /// The radius `δ_j`.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// The accepted iterate `j`.
    pub fn iterate(&self) -> usize {
        self.iterate
    }

    /// The cached responses of the incumbent policy.
    pub fn bank(&self) -> &[Response] {
        &self.bank
    }

    /// Every round so far.
    pub fn history(&self) -> &[Round] {
        &self.history
    }

    /// Why the loop stopped, if it did.
    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }

    /// Proposes the next objective (`eq:proposal`), or says why the loop ends.
    pub fn propose(&mut self) -> Result<Step, RiseError> {
        if self.pending {
            return Err(RiseError::OutOfOrder(
                "propose: the last proposal has not been evaluated",
            ));
        }
        if let Some(r) = self.stopped {
            return Ok(Step::Stop(r));
        }
        if self.config.radius.exhausted(self.delta) {
            return Ok(self.stop(StopReason::RadiusBelowMin));
        }
        if self
            .config
            .max_rounds
            .is_some_and(|m| self.history.len() >= m)
        {
            return Ok(self.stop(StopReason::Budget));
        }
        let c = &self.config;
        let ranked = rank(
            &self.bank,
            &RankInputs {
                current: &self.eta,
                delta: self.delta,
                beta: c.beta,
                fixed: &c.fixed,
                normalizers: &self.normalizers,
                grid: &c.grid,
                admissible: &c.admissible,
                exclude: &self.rejected_here,
            },
        );
        let best_gain = ranked
            .iter()
            .map(|p| p.gain)
            .fold(f64::NEG_INFINITY, f64::max);
        if ranked.is_empty() || best_gain <= c.min_gain {
            return Ok(self.stop(StopReason::NoExcitationGain));
        }
        let proposal = match c.selection {
            Selection::Ranked => ranked[0],
            Selection::Random { .. } => ranked[self.rng.below(ranked.len())],
        };
        let incumbent_mean = MeanResponse::of(&self.bank);
        let round = Round {
            round: self.history.len(),
            iterate: self.iterate,
            delta: self.delta,
            incumbent: self.eta,
            incumbent_excitation: excitation(&self.bank, &c.fixed, &self.eta, &self.normalizers),
            normalizers: self.normalizers,
            proposal,
            candidates_ranked: ranked.len(),
            scales: excitation_over_scales(
                &self.bank,
                &c.fixed,
                &self.eta,
                &self.normalizers,
                &c.grid,
            )
            .into_iter()
            .map(|(channel, sigma, excitation)| ScaleExcitation {
                channel,
                sigma,
                excitation,
            })
            .collect(),
            direction: targeted_direction(&self.eta, &proposal.eta, &c.fixed, &incumbent_mean),
            incumbent_mean,
            candidate_mean: None,
            decision: None,
            checkpoint: None,
        };
        self.history.push(round);
        self.pending = true;
        Ok(Step::Train(proposal))
    }

    /// Takes the trained candidate's responses on the same bank of contexts and
    /// accepts or rejects it (`eq:frontier`, `eq:acceptance`), updating the radius.
    pub fn evaluate(
        &mut self,
        responses: Vec<Response>,
        checkpoint: Option<String>,
    ) -> Result<Decision, RiseError> {
        if !self.pending {
            return Err(RiseError::OutOfOrder("evaluate: no proposal is waiting"));
        }
        check_bank(&responses)?;
        if responses.len() != self.bank.len() {
            return Err(RiseError::BankSize {
                found: responses.len(),
                expected: self.bank.len(),
            });
        }
        let c = &self.config;
        let round = self
            .history
            .last_mut()
            .expect("a pending proposal has its round");
        let mean = MeanResponse::of(&responses);
        let advance = frontier_advance(
            &mean,
            &round.incumbent_mean,
            &round.direction,
            &c.unit_scales,
        );
        let accepted = match c.feedback {
            Feedback::Verified => accepts(advance, mean.correct_foot_rate, c.kappa, c.q_min),
            Feedback::AcceptAll => true,
        };
        self.delta = c.radius.next(self.delta, accepted);
        let decision = Decision {
            accepted,
            advance,
            correct_foot_rate: mean.correct_foot_rate,
            delta: self.delta,
        };
        round.candidate_mean = Some(mean);
        round.decision = Some(decision);
        round.checkpoint = checkpoint;
        let candidate = round.proposal.eta;
        if accepted {
            self.eta = candidate;
            self.bank = responses;
            self.normalizers = Normalizers::from_bank(&self.bank, &c.fixed, c.distance_floors);
            self.iterate += 1;
            self.rejected_here.clear();
        } else {
            self.rejected_here.push(candidate);
        }
        self.pending = false;
        Ok(decision)
    }

    /// Ends the loop because the outer budget (environment steps) is spent.
    pub fn finish_budget(&mut self) {
        if self.stopped.is_none() {
            self.stopped = Some(StopReason::Budget);
        }
    }

    fn stop(&mut self, reason: StopReason) -> Step {
        self.stopped = Some(reason);
        Step::Stop(reason)
    }

    /// The rounds whose candidate was accepted.
    pub fn accepted(&self) -> impl Iterator<Item = &Round> {
        self.history
            .iter()
            .filter(|r| r.decision.is_some_and(|d| d.accepted))
    }

    /// The full state as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("RISE state is plain data")
    }

    /// Restores a state written by [`Rise::to_json`].
    pub fn from_json(text: &str) -> Result<Rise, RiseError> {
        serde_json::from_str(text).map_err(|e| RiseError::Json(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rise::acceptance::RadiusRule;
    use proptest::prelude::*;

    fn bank(e: f64, spin: f64, q: f64, n: usize) -> Vec<Response> {
        (0..n)
            .map(|i| {
                let u = i as f64 / n as f64;
                Response {
                    e_patch: e * (0.8 + 0.4 * u),
                    v_tan: 5.0 + u,
                    spin: spin * (0.5 + u),
                    spin_total: spin * (0.5 + u),
                    v_ball: 8.3 + 0.2 * u,
                    alignment: 0.88,
                    correct_foot: u < q,
                }
            })
            .collect()
    }

    /// Responses better than the prior's on every channel: less patch error, more
    /// tangential speed (below its 12 m/s target), spin and ball speed.
    fn improved(q: f64, n: usize) -> Vec<Response> {
        bank(0.0445, 12.0, q, n)
            .into_iter()
            .map(|r| Response {
                v_tan: r.v_tan + 2.5,
                v_ball: r.v_ball + 0.5,
                ..r
            })
            .collect()
    }

    #[test]
    fn propose_train_evaluate_accept_reject_stop() {
        let mut rise = Rise::new(
            RiseConfig::default(),
            Eta::initial(),
            bank(0.1578, 0.0, 0.95, 512),
        )
        .unwrap();
        let Step::Train(p) = rise.propose().unwrap() else {
            panic!("stopped")
        };
        assert!(p.deformation <= 0.35 && p.gain > 0.0);
        assert!(rise.propose().is_err(), "must evaluate first");
        // A candidate that improves every channel and stays reliable: accepted.
        let d = rise
            .evaluate(improved(0.93, 512), Some("cand-0".into()))
            .unwrap();
        assert!(d.accepted, "{d:?}");
        assert!(d.advance >= 0.15);
        assert!((d.delta - 0.525).abs() < 1e-12);
        assert_eq!(rise.iterate(), 1);
        assert_eq!(rise.eta(), &p.eta);
        // Round 1: a candidate that improves as much but kicks with the wrong foot
        // half the time is rejected (q < q_min).
        let Step::Train(p1) = rise.propose().unwrap() else {
            panic!("stopped")
        };
        let better_but_unreliable: Vec<Response> = improved(0.5, 512)
            .into_iter()
            .map(|r| Response {
                spin: r.spin * 1.5,
                e_patch: r.e_patch * 0.5,
                ..r
            })
            .collect();
        let d1 = rise.evaluate(better_but_unreliable, None).unwrap();
        assert!(!d1.accepted);
        assert!((d1.delta - 0.2625).abs() < 1e-12);
        assert_eq!(rise.eta(), &p.eta, "rejection keeps the incumbent");
        // The rejected candidate is not proposed again at this iterate.
        let Step::Train(p2) = rise.propose().unwrap() else {
            panic!("stopped")
        };
        assert_ne!(p2.eta, p1.eta);
        assert!(p2.deformation <= 0.2625);
        assert!(
            rise.evaluate(bank(0.05, 12.0, 0.9, 10), None).is_err(),
            "wrong bank size"
        );
        // The history has every round, serialises and resumes to the same state.
        let json = rise.to_json();
        let back = Rise::from_json(&json).unwrap();
        assert!(back == rise, "the state survives JSON bit for bit");
        assert_eq!(back.to_json(), json);
        assert_eq!(rise.history().len(), 3);
        assert_eq!(rise.accepted().count(), 1);
        assert_eq!(rise.history()[0].checkpoint.as_deref(), Some("cand-0"));
        assert!(json.contains("\"incumbent_excitation\""));
    }

    #[test]
    fn rejections_halve_the_radius_until_a_stop() {
        let mut rise = Rise::new(
            RiseConfig::default(),
            Eta::initial(),
            bank(0.1578, 0.0, 0.95, 256),
        )
        .unwrap();
        let mut deltas = vec![rise.delta()];
        let reason = loop {
            match rise.propose().unwrap() {
                Step::Stop(reason) => break reason,
                Step::Train(p) => {
                    assert!(p.deformation <= rise.delta());
                    // Nothing ever improves.
                    let same = rise.bank().to_vec();
                    assert!(!rise.evaluate(same, None).unwrap().accepted);
                    deltas.push(rise.delta());
                }
            }
        };
        assert!(matches!(
            reason,
            StopReason::RadiusBelowMin | StopReason::NoExcitationGain
        ));
        assert!(
            deltas.windows(2).all(|w| (w[1] - 0.5 * w[0]).abs() < 1e-15),
            "{deltas:?}"
        );
        // 0.35 halves below δ_min = 0.02 after five rejections at most.
        assert!(deltas.len() <= 6);
        assert_eq!(
            rise.propose().unwrap(),
            Step::Stop(reason),
            "a stopped loop stays stopped"
        );
    }

    #[test]
    fn stops_when_the_radius_falls_below_min() {
        // δ0 = 0.03 admits a ×1.5 weight edit (D = 0.0274); one rejection gives
        // 0.015 < δ_min = 0.02.
        let cfg = RiseConfig {
            radius: RadiusRule {
                initial: 0.03,
                ..RadiusRule::default()
            },
            ..RiseConfig::default()
        };
        let mut rise = Rise::new(cfg, Eta::initial(), bank(0.1578, 0.0, 0.95, 64)).unwrap();
        let Step::Train(p) = rise.propose().unwrap() else {
            panic!("stopped")
        };
        assert!(p.deformation <= 0.03);
        let same = rise.bank().to_vec();
        rise.evaluate(same, None).unwrap();
        assert_eq!(
            rise.propose().unwrap(),
            Step::Stop(StopReason::RadiusBelowMin)
        );
        assert_eq!(rise.stopped(), Some(StopReason::RadiusBelowMin));
    }

    #[test]
    fn stops_without_excitation_gain_and_on_budget() {
        // Responses at every bell's target and zero spin/speed: nothing can gain.
        let flat: Vec<Response> = (0..64)
            .map(|_| Response {
                e_patch: 0.0,
                v_tan: 12.0,
                spin: 0.0,
                spin_total: 0.0,
                v_ball: 0.0,
                alignment: 1.0,
                correct_foot: true,
            })
            .collect();
        let mut rise = Rise::new(RiseConfig::default(), Eta::initial(), flat).unwrap();
        assert_eq!(
            rise.propose().unwrap(),
            Step::Stop(StopReason::NoExcitationGain)
        );

        let cfg = RiseConfig {
            max_rounds: Some(1),
            ..RiseConfig::default()
        };
        let mut rise = Rise::new(cfg, Eta::initial(), bank(0.15, 0.0, 0.95, 64)).unwrap();
        assert!(matches!(rise.propose().unwrap(), Step::Train(_)));
        let b = rise.bank().to_vec();
        rise.evaluate(b, None).unwrap();
        assert_eq!(rise.propose().unwrap(), Step::Stop(StopReason::Budget));
    }

    #[test]
    fn ablations_random_and_accept_all() {
        let cfg = RiseConfig {
            selection: Selection::Random { seed: 3 },
            feedback: Feedback::AcceptAll,
            ..RiseConfig::default()
        };
        let run = || {
            let mut rise =
                Rise::new(cfg.clone(), Eta::initial(), bank(0.1578, 0.0, 0.95, 128)).unwrap();
            let mut picked = Vec::new();
            for _ in 0..3 {
                let Step::Train(p) = rise.propose().unwrap() else {
                    break;
                };
                picked.push(p.eta);
                let b = rise.bank().to_vec();
                assert!(
                    rise.evaluate(b, None).unwrap().accepted,
                    "no feedback: accept all"
                );
            }
            picked
        };
        let a = run();
        assert_eq!(a.len(), 3);
        assert_eq!(a, run(), "seeded: same picks");
    }

    proptest! {
        #[test]
        fn radius_stays_in_bounds(decisions in prop::collection::vec(any::<bool>(), 1..40)) {
            let r = RadiusRule::default();
            let mut d = r.initial;
            for acc in decisions {
                if r.exhausted(d) { break; }
                d = r.next(d, acc);
                prop_assert!(d > 0.0 && d <= r.max);
                if acc { prop_assert!(d >= r.min); }
            }
        }
    }
}
