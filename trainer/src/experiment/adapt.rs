//! Adapting the straight prior into a banana kick (Sec. `sec:continuation`):
//! the RISE loop and its baselines, all driving the same PPO on the same
//! imitation task, changing only the terminal response objective `λ r_η(y)`
//! (`eq:objective`) between rounds.
//!
//! One round, whatever the method:
//!
//! ```text
//! η'  = teacher.propose()                 // RISE: eq:proposal on the cached bank
//! θ̃   = PPO warm-started from the incumbent θ_j, `inner_iterations` on r_η'
//! y   = responses of θ̃ (actor mean) on the fixed bank of matched contexts
//! accepted = teacher.evaluate(y)          // RISE: eq:acceptance; baselines: always
//! ```
//!
//! Methods ([`Method`]): RISE; RISE without ranking (a random admissible
//! candidate); RISE without feedback (every candidate accepted); the
//! learning-progress curriculum ([`crate::learning::curriculum`]); direct-final PPO (the
//! final objective, [`final_objective`], every round). All spend the same budget
//! of PPO iterations (environment interaction); bank evaluations are not counted.
//!
//! A run lives in one folder: `config.json`, `state.json` (rewritten atomically
//! after every round: the teacher's whole state, every round's η, checkpoint,
//! decision and mean responses), `prior.bkppo` (the starting checkpoint, copied),
//! `round-NNN.bkppo` and `round-NNN.responses.csv` for every candidate,
//! `log.csv` (one row per PPO iteration) and `final.bkp`, the last accepted
//! policy in the frozen format. An interrupted run resumes at its last completed
//! round; the interrupted round is trained again from its start with the same
//! seeds, so the result has the same bytes as an uninterrupted run.

use crate::evaluation::EvalConstants;
use crate::evaluation::responses::ResponseTable;
use crate::experiment::prior::{PriorError, export, first_impacts};
use crate::learning::curriculum::{LpConfig, LpTeacher};
use crate::learning::imitation::{ImitationEnv, KickObjective, Tally};
use crate::learning::ppo::{IterationStats, Ppo};
use crate::rise::{Eta, MeanResponse, Response, Rise, RiseConfig, Step};
use crate::rise::{Feedback, Selection};
use crate::rng::SplitMix64;
use crate::sim::{Context, KickTask, Randomisation};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The five methods of Table `tab:matched`, and the score-trained direct PPO.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
pub enum Method {
    /// RISE.
    #[value(name = "rise")]
    Rise,
    /// The learning-progress curriculum.
    #[value(name = "lp")]
    LpCurriculum,
    /// RISE without ranking.
    #[value(name = "no-ranking")]
    RiseNoRanking,
    /// RISE without feedback.
    #[value(name = "no-feedback")]
    RiseNoFeedback,
    /// Direct-final PPO, the paper's baseline: PPO from the prior on the final
    /// objective ([`final_objective`]) throughout.
    #[value(name = "direct")]
    DirectFinal,
    /// Direct PPO on the fixed evaluation score itself ([`score_objective`]):
    /// not a method of the paper. Runs before direct-final existed were this
    /// one (their state says `DirectPpo`).
    #[serde(alias = "DirectPpo")]
    #[value(name = "direct-eval")]
    DirectEval,
}

impl Method {
    /// The paper's five, in its row order.
    pub const PAPER: [Method; 5] = [
        Method::Rise,
        Method::LpCurriculum,
        Method::RiseNoRanking,
        Method::RiseNoFeedback,
        Method::DirectFinal,
    ];

    /// The paper's five, then direct-eval.
    pub const ALL: [Method; 6] = [
        Method::Rise,
        Method::LpCurriculum,
        Method::RiseNoRanking,
        Method::RiseNoFeedback,
        Method::DirectFinal,
        Method::DirectEval,
    ];

    /// Command-line and file name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rise => "rise",
            Method::LpCurriculum => "lp",
            Method::RiseNoRanking => "no-ranking",
            Method::RiseNoFeedback => "no-feedback",
            Method::DirectFinal => "direct",
            Method::DirectEval => "direct-eval",
        }
    }

    /// The row label of Table `tab:matched`.
    pub fn label(self) -> &'static str {
        match self {
            Method::Rise => "RISE",
            Method::LpCurriculum => "LP curriculum",
            Method::RiseNoRanking => "RISE w/o ranking",
            Method::RiseNoFeedback => "RISE w/o feedback",
            Method::DirectFinal => "Direct PPO",
            Method::DirectEval => "Direct PPO on J_eval",
        }
    }

    /// From [`Method::name`].
    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// The final objective, which direct-final PPO trains on from the start: the
/// task's own response objective, the one RISE starts from and continues away
/// from ([`Eta::initial`]: unit weights, the sharpest scales of Table
/// `tab:exp-config`, σ_patch 0.02 m, σ_tan 3 m/s, σ_spin 15 rad/s). The paper
/// does not write it out; this reading makes the baseline the one its
/// starvation argument is about (Sec. `sec:theory`): at the prior's responses
/// (15.8 cm patch error, no spin) the patch bell is flat (`eq:bell`:
/// exp(−(0.158/0.02)²) ≈ 10⁻²⁷) and the spin kernel has zero slope at zero
/// (`eq:sat`), so PPO on it keeps the prior's contact, as the paper's Direct row
/// does (Table `tab:physical-outcomes`: no spin, 15.78 cm).
pub fn final_objective() -> Eta {
    Eta::initial()
}

/// The fixed evaluation score `eq:common-score` itself, as an `r_η` with the
/// patch weight 1 (weights λ_t/λ_p = 0.3, λ_ω/λ_p = 0.125, λ_v/λ_p = 0.1;
/// scales s_p = 0.06, s_t = 5, s_ω = 18 of Table `tab:exp-config`; the
/// ball-speed scale 15 and the targets are the fixed terms'): what
/// direct-eval trains on.
pub fn score_objective() -> Eta {
    let c = EvalConstants::default();
    Eta {
        w_tan: c.lambda_t / c.lambda_p,
        w_spin: c.lambda_w / c.lambda_p,
        w_speed: c.lambda_v / c.lambda_p,
        sigma_patch: c.s_p,
        sigma_tan: c.s_t,
        sigma_spin: c.s_w,
    }
}

/// One adaptation run's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptConfig {
    /// The method.
    pub method: Method,
    /// Seed of the run (PPO sampling, environments, random choices).
    pub seed: u64,
    /// PPO iterations per round (the inner budget).
    pub inner_iterations: u64,
    /// PPO iterations in all (the environment-interaction budget).
    pub budget_iterations: u64,
    /// Matched contexts in the bank.
    pub bank_size: usize,
    /// Seed of the bank.
    pub bank_seed: u64,
    /// Ball offsets within ± this, m.
    pub context_range: f64,
    /// `λ`: the response objective's weight against the fixed per-step terms.
    pub response_scale: f32,
    /// The starting objective `η_0` ([`final_objective`] unless set): RISE
    /// and the curriculum start from it, direct-final PPO trains on it.
    pub eta0: Eta,
    /// RISE's settings (selection and feedback follow the method).
    pub rise: RiseConfig,
    /// The curriculum's settings.
    pub lp: LpConfig,
    /// Domain randomisation of the training episodes (the bank is evaluated
    /// on the nominal robot).
    #[serde(default)]
    pub randomisation: Randomisation,
    /// The foot–ball contact set (`legacy` for runs before the calibration).
    #[serde(default)]
    pub contact: crate::ball::calibration::ContactPreset,
    /// The reference's feet, as the prior was trained (`retargeted` for runs
    /// before planting).
    #[serde(default)]
    pub feet: crate::motion::planting::ReferenceFeet,
    /// The fixed per-step reward's weights, as the prior was trained (the
    /// defaults for runs before this field).
    #[serde(default)]
    pub weights: crate::learning::imitation::ImitationWeights,
    /// Where the kicks are asked to strike: ours (runs before this field), or
    /// the paper's starting point (`--strike paper`).
    #[serde(default, skip_serializing_if = "crate::sim::Strike::is_ours")]
    pub strike: crate::sim::Strike,
}

impl AdaptConfig {
    /// The task this run trains and evaluates on: its contact set, the
    /// reference's feet and the strike point.
    pub fn task(&self) -> std::sync::Arc<crate::sim::KickTask> {
        crate::learning::imitation::task_at(self.contact, self.feet, self.strike)
    }

    /// The CPU preset for `method`: 60 iterations a round, 480 in all, a bank of
    /// 512 contexts (the paper: 4,096), λ = 10 (the prior's kick bonus).
    pub fn cpu(method: Method, seed: u64) -> AdaptConfig {
        AdaptConfig {
            method,
            seed,
            inner_iterations: 60,
            budget_iterations: 480,
            bank_size: 512,
            bank_seed: 7,
            context_range: 0.05,
            response_scale: 10.0,
            eta0: Eta::initial(),
            rise: RiseConfig::default(),
            lp: LpConfig::default(),
            randomisation: Randomisation::default(),
            contact: crate::ball::calibration::ContactPreset::Legacy,
            feet: crate::motion::planting::ReferenceFeet::Retargeted,
            weights: crate::learning::imitation::ImitationWeights::default(),
            strike: crate::sim::Strike::Ours,
        }
    }
}

/// The objective chooser of each method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Teacher {
    /// RISE or one of its ablations.
    Rise(Box<Rise>),
    /// The learning-progress curriculum.
    Lp(Box<LpTeacher>),
    /// Direct-final PPO: one objective.
    Direct(Eta),
}

/// One trained candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoundRecord {
    /// Round number, from 0.
    pub round: usize,
    /// The objective it was trained on.
    pub eta: Eta,
    /// Its checkpoint (file name in the run folder).
    pub checkpoint: String,
    /// Accepted as the new incumbent.
    pub accepted: bool,
    /// Its mean responses on the bank.
    pub mean: MeanResponse,
    /// Its mean fixed evaluation score on the bank.
    pub score: f64,
    /// PPO iterations spent so far, this round included.
    pub iterations_used: u64,
    /// Seconds of training.
    pub train_s: f64,
    /// Seconds of bank evaluation.
    pub eval_s: f64,
}

impl std::fmt::Display for RoundRecord {
    /// `round N: accepted|rejected, η = […]; bank q …, patch …, …, score …`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = &self.mean;
        write!(
            f,
            "round {}: {}, η = {:?}; bank q {:.3}, patch {:.3} m, v_tan {:.2} m/s, spin {:.2} rad/s, ball {:.2} m/s, score {:.1}",
            self.round,
            if self.accepted {
                "accepted"
            } else {
                "rejected"
            },
            self.eta.to_array(),
            m.correct_foot_rate,
            m.y[0],
            m.y[1],
            m.y[2],
            m.y[3],
            self.score
        )
    }
}

/// A run's state, as `state.json` holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptState {
    /// Settings.
    pub config: AdaptConfig,
    /// The objective chooser.
    pub teacher: Teacher,
    /// The incumbent's objective.
    pub incumbent_eta: Eta,
    /// The incumbent's checkpoint (file name in the run folder).
    pub incumbent: String,
    /// The incumbent's responses on the bank.
    pub incumbent_responses: Vec<Response>,
    /// The prior's mean responses and score on the bank.
    pub prior_mean: MeanResponse,
    /// The prior's mean score on the bank.
    pub prior_score: f64,
    /// Every trained candidate.
    pub rounds: Vec<RoundRecord>,
    /// PPO iterations spent.
    pub iterations_used: u64,
    /// Rows of `log.csv` that belong to completed rounds.
    pub log_rows: u64,
    /// Why the run ended, once it has.
    pub finished: Option<String>,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum AdaptError {
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Checkpoint, export or evaluation.
    #[error(transparent)]
    Prior(#[from] PriorError),
    /// A checkpoint.
    #[error(transparent)]
    Checkpoint(#[from] crate::learning::ppo::CheckpointError),
    /// RISE refused a call.
    #[error("RISE: {0}")]
    Rise(#[from] crate::rise::continuation::RiseError),
    /// `state.json` could not be read, or belongs to other settings.
    #[error("{path}: {what}")]
    State {
        /// File.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Bad settings.
    #[error("{0}")]
    Config(String),
}

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> AdaptError + '_ {
    move |source| AdaptError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What a progress callback sees.
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// A PPO iteration of round `round` on objective `eta`.
    Iteration {
        /// Round.
        round: usize,
        /// Objective.
        eta: &'a Eta,
        /// PPO statistics.
        stats: &'a IterationStats,
        /// Episode counts.
        tally: &'a Tally,
        /// PPO iterations spent, this one included.
        used: u64,
    },
    /// A round's candidate was evaluated.
    Round(&'a RoundRecord),
}

/// The response of an episode for scoring: an untouched ball is a miss (patch
/// error two radii, nothing else, wrong foot).
pub fn scored_response(episode: &crate::experiment::prior::Episode, radius: f64) -> Response {
    episode
        .response
        .unwrap_or(Response::new(2.0 * radius, 0.0, 0.0, 0.0, 0.0, false))
}

/// The responses of the policy file `bytes` on `contexts` (actor mean, starting
/// with the reference's velocities), untouched balls scored as misses.
pub fn bank_responses(
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[Context],
) -> Result<Vec<Response>, PriorError> {
    let r = task.ball.ball.radius;
    Ok(first_impacts(bytes, task, contexts)?
        .iter()
        .map(|e| scored_response(e, r))
        .collect())
}

fn mix(seed: u64, round: usize, salt: u64) -> u64 {
    let mut g = SplitMix64::new(seed ^ (round as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ salt);
    g.next_u64()
}

fn mean_score(responses: &[Response]) -> f64 {
    let c = EvalConstants::default();
    responses.iter().map(|r| c.j_eval(r)).sum::<f64>() / responses.len().max(1) as f64
}

/// The log's header.
pub const LOG_HEADER: &str = "round,ppo_iteration,used,mean_reward,episode_length,right_foot_pct,left_foot_pct,fall_pct,right_ball_speed_mps,kl,learning_rate,action_std,collect_s,update_s";

fn log_row(round: usize, used: u64, s: &IterationStats, t: &Tally) -> String {
    let pct = |n: u64| 100.0 * n as f64 / t.episodes.max(1) as f64;
    format!(
        "{round},{},{used},{:.5},{:.2},{:.2},{:.2},{:.2},{:.3},{:.5},{:.3e},{:.4},{:.3},{:.3}",
        s.iteration,
        s.mean_reward,
        s.mean_episode_length,
        pct(t.right),
        pct(t.left),
        pct(t.falls),
        t.right_speed_sum / t.right.max(1) as f64,
        s.kl,
        s.learning_rate,
        s.action_std,
        s.collect_s,
        s.update_s
    )
}

impl AdaptState {
    fn teacher_propose(&mut self) -> Result<Result<Eta, String>, AdaptError> {
        Ok(match &mut self.teacher {
            Teacher::Rise(r) => match r.propose()? {
                Step::Train(p) => Ok(p.eta),
                Step::Stop(reason) => Err(format!("{reason:?}")),
            },
            Teacher::Lp(t) => {
                let arm = t.propose();
                Ok(t.arms[arm])
            }
            Teacher::Direct(eta) => Ok(*eta),
        })
    }

    fn teacher_evaluate(
        &mut self,
        responses: &[Response],
        checkpoint: &str,
    ) -> Result<bool, AdaptError> {
        Ok(match &mut self.teacher {
            Teacher::Rise(r) => {
                r.evaluate(responses.to_vec(), Some(checkpoint.to_string()))?
                    .accepted
            }
            Teacher::Lp(t) => {
                t.observe(responses);
                true
            }
            Teacher::Direct(_) => true,
        })
    }

    /// The accepted rounds, in order.
    pub fn accepted(&self) -> impl Iterator<Item = &RoundRecord> {
        self.rounds.iter().filter(|r| r.accepted)
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AdaptError> {
    crate::files::durable::write_atomic(path, bytes).map_err(io(path))
}

/// `responses` as the responses CSV (`bk-train score`'s input): one row per
/// context, in order, all under `seed`.
pub fn responses_csv(seed: u64, responses: &[Response]) -> String {
    let rows: Vec<(u64, u64, Response)> = responses
        .iter()
        .enumerate()
        .map(|(i, r)| (seed, i as u64, *r))
        .collect();
    ResponseTable::to_csv(&rows)
}

fn initial_state(
    dir: &Path,
    cfg: &AdaptConfig,
    task: &Arc<KickTask>,
    bank: &[Context],
    prior: &Path,
) -> Result<AdaptState, AdaptError> {
    let ppo = Ppo::load(prior)?;
    let start = dir.join("prior.bkppo");
    ppo.save(&start).map_err(io(&start))?;
    let responses = bank_responses(&export(&ppo, task)?, task, bank)?;
    let p = dir.join("prior.responses.csv");
    write_atomic(&p, responses_csv(cfg.seed, &responses).as_bytes())?;
    let fixed = cfg.rise.fixed;
    let teacher = match cfg.method {
        Method::Rise | Method::RiseNoRanking | Method::RiseNoFeedback => {
            let mut rc = cfg.rise.clone();
            if cfg.method == Method::RiseNoRanking {
                rc.selection = Selection::Random {
                    seed: mix(cfg.seed, 0, 0x5E1E),
                };
            }
            if cfg.method == Method::RiseNoFeedback {
                rc.feedback = Feedback::AcceptAll;
            }
            Teacher::Rise(Box::new(Rise::new(rc, cfg.eta0, responses.clone())?))
        }
        Method::LpCurriculum => Teacher::Lp(Box::new(LpTeacher::new(
            cfg.lp.clone(),
            cfg.eta0,
            &cfg.rise.grid,
            &cfg.rise.admissible,
            fixed,
            &responses,
            mix(cfg.seed, 0, 0x1EA4),
        ))),
        Method::DirectFinal => Teacher::Direct(cfg.eta0),
        Method::DirectEval => Teacher::Direct(score_objective()),
    };
    Ok(AdaptState {
        config: cfg.clone(),
        teacher,
        incumbent_eta: cfg.eta0,
        incumbent: "prior.bkppo".into(),
        prior_mean: MeanResponse::of(&responses),
        prior_score: mean_score(&responses),
        incumbent_responses: responses,
        rounds: Vec::new(),
        iterations_used: 0,
        log_rows: 0,
        finished: None,
    })
}

fn save_state(dir: &Path, state: &AdaptState) -> Result<(), AdaptError> {
    let json = serde_json::to_vec_pretty(state).expect("the state is plain data");
    write_atomic(&dir.join("state.json"), &json)
}

/// `run.lock` in a run folder while a process trains in it: a second process on
/// the same folder would interleave its log and checkpoints. A lock left by a
/// process that no longer exists (killed) is taken over.
struct RunLock(PathBuf);

impl RunLock {
    fn take(dir: &Path) -> Result<RunLock, AdaptError> {
        let path = dir.join("run.lock");
        if let Ok(text) = std::fs::read_to_string(&path) {
            let pid = text.trim();
            let alive = pid.parse::<u32>().is_ok_and(|p| {
                p != std::process::id() && Path::new(&format!("/proc/{p}")).exists()
            });
            if alive {
                return Err(AdaptError::State {
                    path,
                    what: format!(
                        "process {pid} is training in this folder; wait for it or stop it"
                    ),
                });
            }
        }
        std::fs::write(&path, std::process::id().to_string()).map_err(io(&path))?;
        Ok(RunLock(path))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Reads a run's `state.json`.
pub fn load_state(dir: &Path) -> Result<AdaptState, AdaptError> {
    let path = dir.join("state.json");
    let bytes = crate::files::durable::read_maybe_compressed(&path).map_err(io(&path))?;
    serde_json::from_slice(&bytes).map_err(|e| AdaptError::State {
        path,
        what: e.to_string(),
    })
}

/// Runs (or resumes) one adaptation in `dir` from the PPO checkpoint `prior`.
/// `stop` is polled after every PPO iteration; when it returns true the run
/// returns its state at the last completed round (resume continues from there).
pub fn run(
    dir: &Path,
    cfg: &AdaptConfig,
    prior: &Path,
    resume: bool,
    mut progress: impl FnMut(Progress<'_>),
    stop: impl Fn() -> bool,
) -> Result<AdaptState, AdaptError> {
    check(cfg)?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let _lock = RunLock::take(dir)?;
    let task = cfg.task();
    let bank = Context::bank(cfg.bank_size, cfg.bank_seed, cfg.context_range);
    let log_path = dir.join("log.csv");
    let mut state = start_or_resume(dir, cfg, &task, &bank, prior, resume)?;
    if state.finished.is_some() && dir.join("final.bkp").exists() {
        // Finished and frozen: nothing to train, and nothing is rewritten
        // (a run kept as a record may have its state compressed and its
        // checkpoints gone).
        return Ok(state);
    }
    keep_completed_rows(&log_path, state.log_rows)?;
    let mut log = std::fs::OpenOptions::new()
        .append(true)
        .open(&log_path)
        .map_err(io(&log_path))?;
    while state.finished.is_none() {
        if state.iterations_used + cfg.inner_iterations > cfg.budget_iterations {
            state.finished = Some("Budget".into());
            if let Teacher::Rise(r) = &mut state.teacher {
                r.finish_budget();
            }
            break;
        }
        let round = state.rounds.len();
        let saved = state.clone();
        let eta = match state.teacher_propose()? {
            Ok(eta) => eta,
            Err(reason) => {
                state.finished = Some(reason);
                break;
            }
        };
        // Train: PPO warm-started from the incumbent on r_η'.
        let t0 = std::time::Instant::now();
        let mut ppo = Ppo::load(&dir.join(&state.incumbent))?;
        ppo.rng = SplitMix64::new(mix(cfg.seed, round, 0x9905));
        let mut env = ImitationEnv::with_settings(
            task.clone(),
            ppo.config.num_envs,
            mix(cfg.seed, round, 0xE4F),
            cfg.context_range,
            cfg.randomisation.clone(),
            cfg.weights.clone(),
        );
        env.set_objective(KickObjective::Response {
            eta,
            fixed: cfg.rise.fixed,
            scale: cfg.response_scale,
        });
        for k in 0..cfg.inner_iterations {
            env.tally = Tally::default();
            let stats = ppo.iterate(&mut env);
            let used = state.iterations_used + k + 1;
            writeln!(log, "{}", log_row(round, used, &stats, &env.tally)).map_err(io(&log_path))?;
            progress(Progress::Iteration {
                round,
                eta: &eta,
                stats: &stats,
                tally: &env.tally,
                used,
            });
            if stop() {
                log.flush().map_err(io(&log_path))?;
                return Ok(saved);
            }
        }
        log.flush().map_err(io(&log_path))?;
        let train_s = t0.elapsed().as_secs_f64();
        let name = format!("round-{round:03}.bkppo");
        let path = dir.join(&name);
        ppo.save(&path).map_err(io(&path))?;
        // Evaluate on the bank, then accept or reject.
        let t1 = std::time::Instant::now();
        let responses = bank_responses(&export(&ppo, &task)?, &task, &bank)?;
        let eval_s = t1.elapsed().as_secs_f64();
        let rpath = dir.join(format!("round-{round:03}.responses.csv"));
        write_atomic(&rpath, responses_csv(cfg.seed, &responses).as_bytes())?;
        let accepted = state.teacher_evaluate(&responses, &name)?;
        state.iterations_used += cfg.inner_iterations;
        state.log_rows += cfg.inner_iterations;
        let record = RoundRecord {
            round,
            eta,
            checkpoint: name.clone(),
            accepted,
            mean: MeanResponse::of(&responses),
            score: mean_score(&responses),
            iterations_used: state.iterations_used,
            train_s,
            eval_s,
        };
        if accepted {
            state.incumbent = name;
            state.incumbent_eta = eta;
            state.incumbent_responses = responses;
        }
        progress(Progress::Round(&record));
        state.rounds.push(record);
        save_state(dir, &state)?;
    }
    let ppo = Ppo::load(&dir.join(&state.incumbent))?;
    write_atomic(&dir.join("final.bkp"), &export(&ppo, &task)?)?;
    save_state(dir, &state)?;
    Ok(state)
}

/// A run's settings that cannot make a run: no round in the budget, an empty bank.
fn check(cfg: &AdaptConfig) -> Result<(), AdaptError> {
    if cfg.inner_iterations == 0 || cfg.budget_iterations < cfg.inner_iterations {
        return Err(AdaptError::Config(format!(
            "the budget ({} iterations) must hold at least one round of {} (> 0) iterations",
            cfg.budget_iterations, cfg.inner_iterations
        )));
    }
    if cfg.bank_size == 0 {
        return Err(AdaptError::Config(
            "the bank needs at least one context".into(),
        ));
    }
    Ok(())
}

/// The run's state: resumed from `dir` (with the same settings, and its
/// incumbent there), else a fresh run's, its settings and log written first.
fn start_or_resume(
    dir: &Path,
    cfg: &AdaptConfig,
    task: &Arc<KickTask>,
    bank: &[Context],
    prior: &Path,
    resume: bool,
) -> Result<AdaptState, AdaptError> {
    let state_path = dir.join("state.json");
    let log_path = dir.join("log.csv");
    let loaded = if resume && crate::files::durable::is_file_maybe_compressed(&state_path) {
        Some(load_state(dir)?)
    } else {
        None
    };
    // An unfinished run whose incumbent checkpoint is gone (a clone of a
    // repository that keeps results but not checkpoints) cannot continue: it
    // starts again from the prior, as a fresh run would.
    let loaded = loaded.filter(|s| s.finished.is_some() || dir.join(&s.incumbent).exists());
    Ok(if let Some(s) = loaded {
        if &s.config != cfg {
            let (a, b) = (
                serde_json::to_value(&s.config).expect("plain data"),
                serde_json::to_value(cfg).expect("plain data"),
            );
            let differ: Vec<String> = a
                .as_object()
                .into_iter()
                .flatten()
                .filter(|(k, v)| b.get(k.as_str()) != Some(v))
                .map(|(k, v)| format!("{k}: run {v}, asked {}", b[k.as_str()]))
                .collect();
            return Err(AdaptError::State {
                path: state_path,
                what: format!(
                    "the run was started with other settings ({}); use a new folder or the same settings",
                    differ.join("; ")
                ),
            });
        }
        s
    } else {
        let cfg_path = dir.join("config.json");
        write_atomic(
            &cfg_path,
            &serde_json::to_vec_pretty(cfg).expect("plain data"),
        )?;
        write_atomic(&log_path, format!("{LOG_HEADER}\n").as_bytes())?;
        let s = initial_state(dir, cfg, task, bank, prior)?;
        save_state(dir, &s)?;
        s
    })
}

/// The log with only the rows of completed rounds (a killed round's are cut).
fn keep_completed_rows(log_path: &Path, rows: u64) -> Result<(), AdaptError> {
    let text = std::fs::read_to_string(log_path).unwrap_or_default();
    let keep: Vec<&str> = std::iter::once(LOG_HEADER)
        .chain(text.lines().skip(1).take(rows as usize))
        .collect();
    write_atomic(log_path, (keep.join("\n") + "\n").as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_names_the_methods_as_the_files_do() {
        use clap::ValueEnum;
        for m in Method::ALL {
            let v = m.to_possible_value().unwrap();
            assert_eq!(v.get_name(), m.name());
            assert_eq!(Method::from_name(v.get_name()), Some(m));
        }
    }
    use crate::experiment::prior::tiny_prior;
    use crate::rise::FixedTerms;

    #[test]
    fn score_objective_is_the_evaluation_score() {
        // J_eval / λ_p equals r_η with η = score_objective() for any response.
        let f = FixedTerms::default();
        let c = EvalConstants::default();
        let eta = score_objective();
        for y in [
            Response::new(0.03, 7.0, 11.0, 8.0, 0.9, true),
            Response::new(0.15, 2.0, 0.0, 4.0, 0.5, false),
        ] {
            assert!((f.reward(&eta, &y) - c.j_eval(&y) / c.lambda_p).abs() < 1e-12);
        }
        // 300/1000, 125/1000, 100/1000
        assert_eq!((eta.w_tan, eta.w_spin, eta.w_speed), (0.3, 0.125, 0.1));
        for m in Method::ALL {
            assert_eq!(Method::from_name(m.name()), Some(m));
        }
    }

    #[test]
    fn final_objective_is_flat_at_the_papers_prior() {
        use crate::rise::kernels::{bell_dy, sat_dy};
        // Sec. sec:theory at the paper's prior response (Table
        // tab:physical-outcomes, Direct row: 15.776 cm, no spin): eq:bell's
        // slope -2y/σ² exp(-y²/σ²) at y = 0.15776, σ = 0.02 is 788.8 ×
        // exp(-62.22) ≈ 7.7e-25 per m, and eq:sat's slope at zero spin is 0.
        let eta = final_objective();
        assert_eq!(eta, Eta::initial());
        let patch = bell_dy(0.15776, 0.0, eta.sigma_patch).abs();
        assert!(patch < 1e-23 && patch > 1e-26, "{patch}");
        assert_eq!(sat_dy(0.0, eta.sigma_spin), 0.0);
        // The score's patch bell (s_p = 0.06) still has a slope there:
        // 2·0.15776/0.0036 · exp(-6.913) = 87.64 × 9.94e-4 ≈ 0.0871 per m.
        let score = bell_dy(0.15776, 0.0, score_objective().sigma_patch).abs();
        assert!((score - 0.0871).abs() < 1e-3, "{score}");
        // Old runs' `DirectPpo` reads as direct-eval (what they trained on).
        let m: Method = serde_json::from_str("\"DirectPpo\"").unwrap();
        assert_eq!(m, Method::DirectEval);
        assert_eq!(Method::PAPER.map(Method::name)[4], "direct");
    }

    fn tiny(method: Method) -> AdaptConfig {
        AdaptConfig {
            inner_iterations: 1,
            budget_iterations: 3,
            bank_size: 6,
            ..AdaptConfig::cpu(method, 3)
        }
    }

    #[test]
    fn a_finished_run_kept_compressed_without_checkpoints_resumes_as_finished_untouched() {
        let base = std::env::temp_dir().join(format!("bk-adapt-kept-{}", std::process::id()));
        let prior = tiny_prior(&base.join("prior"));
        let dir = base.join("run");
        let cfg = tiny(Method::Rise);
        let done = run(&dir, &cfg, &prior, false, |_| {}, || false).unwrap();
        assert!(done.finished.is_some());
        // Kept as the grids in docs/ keep a run: state gzipped, checkpoints gone.
        let state = std::fs::read(dir.join("state.json")).unwrap();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        std::io::Write::write_all(&mut gz, &state).unwrap();
        std::fs::write(dir.join("state.json.gz"), gz.finish().unwrap()).unwrap();
        std::fs::remove_file(dir.join("state.json")).unwrap();
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "bkppo") {
                std::fs::remove_file(p).unwrap();
            }
        }
        let log = std::fs::read(dir.join("log.csv")).unwrap();
        let mut trained = false;
        let again = run(&dir, &cfg, &prior, true, |_| trained = true, || false).unwrap();
        assert_eq!(again, done);
        assert!(!trained, "a finished run trains nothing");
        assert!(!dir.join("state.json").exists(), "nothing rewritten");
        assert_eq!(std::fs::read(dir.join("log.csv")).unwrap(), log);
        std::fs::remove_dir_all(&base).ok();
    }

    #[test]
    fn direct_final_trains_on_the_configured_eta0() {
        // A fine-tune of an adapted policy at the objective it was accepted at.
        let base = std::env::temp_dir().join(format!("bk-adapt-eta0-{}", std::process::id()));
        let prior = tiny_prior(&base.join("prior"));
        let eta = Eta::from_array([4.0, 3.0, 4.0, 0.06, 8.0, 15.0]);
        let cfg = AdaptConfig {
            eta0: eta,
            ..tiny(Method::DirectFinal)
        };
        let s = run(&base.join("run"), &cfg, &prior, false, |_| {}, || false).unwrap();
        assert_eq!(s.teacher, Teacher::Direct(eta));
        assert!(s.rounds.iter().all(|r| r.eta == eta));
        assert_ne!(eta, final_objective());
        std::fs::remove_dir_all(&base).ok();
    }

    #[test]
    fn every_method_runs_its_rounds_and_a_resumed_run_has_the_same_bytes() {
        let base = std::env::temp_dir().join(format!("bk-adapt-{}", std::process::id()));
        let prior = tiny_prior(&base.join("prior"));
        for m in Method::ALL {
            let dir = base.join(m.name());
            let s = run(&dir, &tiny(m), &prior, false, |_| {}, || false).unwrap();
            assert_eq!(s.iterations_used, 3, "{m:?}");
            assert_eq!(s.finished.as_deref(), Some("Budget"), "{m:?}");
            assert!(dir.join("final.bkp").exists());
            assert_eq!(s.rounds.len(), 3);
            let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
            assert_eq!(log.lines().count(), 4);
            match (m, &s.teacher) {
                (Method::DirectFinal | Method::DirectEval, Teacher::Direct(e)) => {
                    assert!(s.rounds.iter().all(|r| r.eta == *e && r.accepted));
                    let want = if m == Method::DirectFinal {
                        final_objective()
                    } else {
                        score_objective()
                    };
                    assert_eq!(*e, want, "{m:?}");
                }
                (Method::LpCurriculum, Teacher::Lp(t)) => {
                    assert_eq!(t.picks.len(), 3);
                    assert!(s.rounds.iter().all(|r| r.accepted));
                }
                (Method::RiseNoFeedback, Teacher::Rise(r)) => {
                    assert!(s.rounds.iter().all(|r| r.accepted));
                    assert_eq!(r.history().len(), 3);
                }
                (Method::Rise | Method::RiseNoRanking, Teacher::Rise(r)) => {
                    assert_eq!(r.history().len(), 3);
                    // The incumbent is the last accepted candidate (or the prior).
                    let last = s.accepted().last().map_or("prior.bkppo", |r| &r.checkpoint);
                    assert_eq!(s.incumbent, last);
                }
                other => panic!("wrong teacher {other:?}"),
            }
        }
        // Interrupted during round 1, then resumed: same state, same final policy.
        let dir = base.join("interrupted");
        let stopped_in_round_1 = |dir: &Path| {
            let calls = std::cell::Cell::new(0);
            run(
                dir,
                &tiny(Method::Rise),
                &prior,
                false,
                |_| {},
                || {
                    calls.set(calls.get() + 1);
                    calls.get() == 2
                },
            )
            .unwrap()
        };
        let s = stopped_in_round_1(&dir);
        assert_eq!(s.rounds.len(), 1, "stopped in the second round");
        let resumed = run(&dir, &tiny(Method::Rise), &prior, true, |_| {}, || false).unwrap();
        let straight = load_state(&base.join("rise")).unwrap();
        let strip = |mut s: AdaptState| {
            for r in &mut s.rounds {
                r.train_s = 0.0;
                r.eval_s = 0.0;
            }
            serde_json::to_string(&s).unwrap()
        };
        assert_eq!(strip(resumed), strip(straight));
        assert_eq!(
            std::fs::read(dir.join("final.bkp")).unwrap(),
            std::fs::read(base.join("rise").join("final.bkp")).unwrap()
        );
        let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
        assert_eq!(
            log.lines().count(),
            4,
            "the interrupted round's rows were dropped"
        );
        // An unfinished run without its incumbent checkpoint starts again from
        // the prior: the same bytes as a run from scratch.
        let bare = base.join("bare");
        stopped_in_round_1(&bare);
        for f in std::fs::read_dir(&bare).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "bkppo") {
                std::fs::remove_file(p).unwrap();
            }
        }
        let again = run(&bare, &tiny(Method::Rise), &prior, true, |_| {}, || false).unwrap();
        assert_eq!(strip(again), strip(load_state(&base.join("rise")).unwrap()));
        assert_eq!(
            std::fs::read(bare.join("final.bkp")).unwrap(),
            std::fs::read(base.join("rise").join("final.bkp")).unwrap()
        );
        // A folder another live process trains in is refused (pid 1 is alive).
        std::fs::write(dir.join("run.lock"), "1").unwrap();
        assert!(matches!(
            run(&dir, &tiny(Method::Rise), &prior, true, |_| {}, || false),
            Err(AdaptError::State { .. })
        ));
        std::fs::remove_file(dir.join("run.lock")).unwrap();
        // Other settings are refused on resume; a budget below one round is an error.
        let other = AdaptConfig {
            seed: 4,
            ..tiny(Method::Rise)
        };
        assert!(matches!(
            run(&dir, &other, &prior, true, |_| {}, || false),
            Err(AdaptError::State { .. })
        ));
        let bad = AdaptConfig {
            budget_iterations: 0,
            ..tiny(Method::Rise)
        };
        assert!(matches!(
            run(&base.join("bad"), &bad, &prior, false, |_| {}, || false),
            Err(AdaptError::Config(_))
        ));
        let _ = std::fs::remove_dir_all(&base);
    }
}
