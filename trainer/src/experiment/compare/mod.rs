//! The paper's comparison (Sec. `sec:comparison`): the five methods of
//! [`crate::experiment::adapt`] over seeds under one budget, each terminal policy
//! evaluated with the actor mean on the same matched contexts, tabulated as
//! Table `tab:matched` and Table `tab:physical-outcomes`, with the figures
//! `fig:response-evolution`, `fig:geom` and `fig:flight`.
//!
//! Layout under the comparison folder: `<method>-s<seed>/` (an adaptation run,
//! resumed if present), `<method>-s<seed>/eval.responses.csv` and
//! `eval.flights.csv` (the terminal policy on the evaluation contexts),
//! `responses-<method>.csv` (all seeds, the format `bk-train score` reads),
//! `comparison.json`, and the PNGs.

pub mod cache;
pub mod slurm;

use crate::evaluation::bootstrap::BootstrapConfig;
use crate::evaluation::responses::ResponseTable;
use crate::evaluation::score::win_rate;
use crate::evaluation::summary::{OverRuns, Summary, nan_if_null, over_runs};
use crate::evaluation::{EvalConstants, Thresholds, summarize};
use crate::experiment::adapt::{AdaptConfig, AdaptError, AdaptState, Method, Progress, run};
use crate::rise::{MeanResponse, Response};
use crate::sim::{Context, KickTask};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::evaluation::statistics::{median, median_of_some};
use crate::experiment::adapt::io;
use cache::{FlightFigures, cached_evaluation};
/// A comparison's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareConfig {
    /// Methods, in table order.
    pub methods: Vec<Method>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Every run's settings (method and seed are set per run).
    pub template: AdaptConfig,
    /// Matched evaluation contexts (the paper: 4,096).
    pub eval_contexts: usize,
    /// Seed of the evaluation contexts.
    pub eval_seed: u64,
}

/// The terminal evaluation of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Method.
    pub method: Method,
    /// Seed.
    pub seed: u64,
    /// Rounds trained.
    pub rounds: usize,
    /// Rounds accepted.
    pub accepted: usize,
    /// Why the run ended.
    pub finished: String,
    /// Seconds of training and bank evaluation (from the run's rounds).
    pub adapt_s: f64,
    /// Seconds of the terminal evaluation (`None`: its cache was written
    /// before the seconds were kept beside it).
    pub eval_s: Option<f64>,
    /// The terminal objective.
    pub final_eta: crate::rise::Eta,
    /// The first accepted objective edit and what followed (`None`: no round
    /// was accepted, or a result written before it was kept).
    #[serde(default)]
    pub first_edit: Option<FirstEdit>,
}

/// A run's first accepted objective edit on its bank (`sec:mechanism`: the
/// paper's first accepted RISE edit widens σ_patch from 0.02 to 0.10 m, after
/// which patch error falls from 15.78 to 4.45 cm and spin rises from 0 to
/// 12.671 rad/s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstEdit {
    /// Its round, from 0.
    pub round: usize,
    /// The objective before it (the run's η₀).
    pub eta_before: crate::rise::Eta,
    /// The objective it accepted.
    pub eta_after: crate::rise::Eta,
    /// The prior's mean bank response.
    pub before: MeanResponse,
    /// The mean bank response of the edit's checkpoint.
    pub after: MeanResponse,
    /// The mean bank response of the run's last accepted checkpoint.
    pub last: MeanResponse,
}

impl FirstEdit {
    /// The first accepted round of `state`, if any.
    pub fn of(state: &AdaptState) -> Option<FirstEdit> {
        let mut accepted = state.accepted();
        let first = accepted.next()?;
        let last = accepted.last().unwrap_or(first);
        Some(FirstEdit {
            round: first.round,
            eta_before: state.config.eta0,
            eta_after: first.eta,
            before: state.prior_mean,
            after: first.mean,
            last: last.mean,
        })
    }

    /// The η components it changed, `name a → b`, comma-separated.
    pub fn changes(&self) -> String {
        let (a, b) = (self.eta_before.to_array(), self.eta_after.to_array());
        let parts: Vec<String> = crate::rise::Eta::NAMES
            .iter()
            .zip(a.iter().zip(b))
            .filter(|(_, (x, y))| (*x - y).abs() > 1e-12)
            .map(|(name, (x, y))| format!("{name} {x:.3} → {y:.3}"))
            .collect();
        if parts.is_empty() {
            "η unchanged".to_string()
        } else {
            parts.join(", ")
        }
    }
}

/// Table `tab:matched`'s mean scores in the paper; its row order is the
/// paper's ordering, RISE > LP > No-Rank > No-FB > Direct.
pub const PAPER_SCORES: [(Method, f64); 5] = [
    (Method::Rise, 1093.7),
    (Method::LpCurriculum, 912.8),
    (Method::RiseNoRanking, 729.6),
    (Method::RiseNoFeedback, 163.2),
    (Method::DirectFinal, 71.7),
];

/// `sec:physical`: the paper's simulated flights' median top-view bow (m) and
/// median heading change (degrees).
pub const PAPER_FLIGHT: (f64, f64) = (0.381, 33.1);

/// One step of the paper's ordering ([`PAPER_SCORES`]): the upper method's mean
/// score minus the lower's, paired by seed over the seeds both ran.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrderStep {
    /// The method the paper ranks higher.
    pub upper: Method,
    /// The method the paper ranks next.
    pub lower: Method,
    /// Per-seed differences of mean `J_eval` (upper − lower), over the common
    /// seeds: mean and 95 % Student-t interval.
    pub diff: OverRuns,
    /// The paper's difference.
    pub paper_diff: f64,
}

impl OrderStep {
    /// `holds` (the interval over seeds is above 0), `reversed` (below),
    /// `not resolved` (it spans 0); with one common seed, the sign alone.
    pub fn reading(&self) -> &'static str {
        let d = &self.diff;
        match (d.k, d.low.is_nan()) {
            (0, _) => "no common seed",
            (_, true) if d.mean > 0.0 => "holds on one seed",
            (_, true) if d.mean < 0.0 => "reversed on one seed",
            (_, true) => "tied on one seed",
            _ if d.low > 0.0 => "holds",
            _ if d.high < 0.0 => "reversed",
            _ => "not resolved",
        }
    }
}

/// Each seed's mean of `f` over its `n` matched contexts, seed after seed.
pub(crate) fn per_seed_means(
    responses: &[Response],
    n: usize,
    f: &dyn Fn(&Response) -> f64,
) -> Vec<f64> {
    responses
        .chunks(n.max(1))
        .map(|b| b.iter().map(f).sum::<f64>() / b.len().max(1) as f64)
        .collect()
}

/// The paper's ordering step by step (`tab:matched`): [`PAPER_SCORES`]
/// restricted to the methods that have runs, and for each pair of neighbours
/// in it the per-seed differences of mean `J_eval` over the seeds both ran.
/// `runs`: each method's responses, `n` matched contexts per seed, in the
/// order of its seeds.
pub fn ordering(
    runs: &[(Method, &[Response], Vec<u64>)],
    n: usize,
    c: &EvalConstants,
) -> Vec<OrderStep> {
    let seed_scores = |m: Method| {
        runs.iter().find(|r| r.0 == m).map(|(_, r, seeds)| {
            seeds
                .iter()
                .copied()
                .zip(per_seed_means(r, n, &|x| c.j_eval(x)))
                .collect::<Vec<(u64, f64)>>()
        })
    };
    // (method, the paper's score, (seed, mean score) per seed)
    type Present = ((Method, f64), Vec<(u64, f64)>);
    let present: Vec<Present> = PAPER_SCORES
        .iter()
        .filter_map(|&(m, paper)| Some(((m, paper), seed_scores(m)?)))
        .collect();
    present
        .windows(2)
        .map(|w| {
            let ((hi, hi_paper), upper) = &w[0];
            let ((lo, lo_paper), lower) = &w[1];
            let diffs: Vec<f64> = upper
                .iter()
                .filter_map(|(s, a)| lower.iter().find(|(t, _)| t == s).map(|(_, b)| a - b))
                .collect();
            OrderStep {
                upper: *hi,
                lower: *lo,
                diff: over_runs(&diffs),
                paper_diff: hi_paper - lo_paper,
            }
        })
        .collect()
}

/// One method's aggregate over seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodRow {
    /// Method (`None`: the prior, the common start).
    pub method: Option<Method>,
    /// Table `tab:matched` columns (win rate: RISE's over this method).
    pub summary: Summary,
    /// Table `tab:physical-outcomes` columns: mean response over all rows.
    pub mean: MeanResponse,
    /// Median top-view bow of the flights, m (NaN without flights: `null` in
    /// the JSON, read back as NaN).
    #[serde(deserialize_with = "nan_if_null")]
    pub median_bow_m: f64,
    /// Median heading change, degrees (as the bow).
    #[serde(deserialize_with = "nan_if_null")]
    pub median_heading_deg: f64,
    /// Median bow of the flight before the first landing
    /// ([`FlightFigures::carry_bow_m`]), m, over the kicks that fly (`None`:
    /// none does, or none was recorded).
    #[serde(default)]
    pub median_carry_bow_m: Option<f64>,
    /// Median heading change of that flight, degrees.
    #[serde(default)]
    pub median_carry_heading_deg: Option<f64>,
    /// Per seed.
    pub runs: Vec<RunResult>,
    /// The main columns over seeds (`None` for the prior, evaluated once).
    #[serde(default)]
    pub over_seeds: Option<SeedSpread>,
}

/// A method's main columns over its seeds: each seed's mean over its matched
/// contexts, then the mean and 95 % Student-t interval of those per-seed
/// values ([`over_runs`]), beside the tables' intervals over all contexts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedSpread {
    /// Mean `J_eval` (`eq:common-score`).
    pub score: OverRuns,
    /// Joint coverage, %.
    pub coverage_pct: OverRuns,
    /// Mean response regret (`eq:regret`).
    pub regret: OverRuns,
    /// Mean sidespin |ω·z|, rad/s.
    pub sidespin: OverRuns,
    /// Mean |ω|, rad/s.
    pub spin_total: OverRuns,
    /// Mean patch error, cm.
    pub patch_cm: OverRuns,
    /// Mean tangential foot speed, m/s.
    pub v_tan: OverRuns,
    /// Mean ball speed, m/s.
    pub v_ball: OverRuns,
}

impl SeedSpread {
    /// The spread of `responses`, `n` matched contexts per seed, seed after seed.
    pub fn of(responses: &[Response], n: usize, c: &EvalConstants, th: &Thresholds) -> SeedSpread {
        let over = |f: &dyn Fn(&Response) -> f64| over_runs(&per_seed_means(responses, n, f));
        SeedSpread {
            score: over(&|r| c.j_eval(r)),
            coverage_pct: over(&|r| if th.covered(r) { 100.0 } else { 0.0 }),
            regret: over(&|r| th.regret(r)),
            sidespin: over(&|r| r.spin),
            spin_total: over(&|r| r.spin_total),
            patch_cm: over(&|r| 100.0 * r.e_patch),
            v_tan: over(&|r| r.v_tan),
            v_ball: over(&|r| r.v_ball),
        }
    }
}

/// The comparison's result (`comparison.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Settings.
    pub config: CompareConfig,
    /// The prior on the same contexts (a reference row).
    pub prior: MethodRow,
    /// The methods (with [`Scope::Collect`], those with a finished run).
    pub rows: Vec<MethodRow>,
    /// Runs of the grid left out because they had not finished
    /// ([`Scope::Collect`]): `(method, seed)`.
    #[serde(default)]
    pub missing: Vec<(Method, u64)>,
    /// The paper's ordering, step by step ([`ordering`]).
    #[serde(default)]
    pub ordering: Vec<OrderStep>,
}

/// Which runs [`compare`] trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// Every method × seed: run (or resume) each, then tabulate.
    All,
    /// Train nothing: evaluate and tabulate the runs that have finished
    /// (a cluster's job array wrote them); the others are listed as missing.
    Collect,
}

/// The grid's runs in task order, method by method, seed by seed: task `k`
/// of a job array is `tasks(cfg)[k]` ([`run_task`]).
pub fn tasks(cfg: &CompareConfig) -> Vec<(Method, u64)> {
    cfg.methods
        .iter()
        .flat_map(|&m| cfg.seeds.iter().map(move |&s| (m, s)))
        .collect()
}

/// One task of the grid (`tasks(cfg)[k]`), as a job-array task runs it: the
/// run (resumed if its folder has one) and its terminal evaluation, cached in
/// the run folder for [`Scope::Collect`]. `None` if `stop` interrupted it.
pub fn run_task(
    dir: &Path,
    cfg: &CompareConfig,
    prior: &Path,
    k: usize,
    mut progress: impl FnMut(CompareProgress<'_>),
    stop: impl Fn() -> bool,
) -> Result<Option<RunResult>, AdaptError> {
    let all = tasks(cfg);
    let &(method, seed) = all.get(k).ok_or_else(|| {
        AdaptError::Config(format!(
            "task {k}: the grid has {} tasks (0 to {}: {} methods × {} seeds)",
            all.len(),
            all.len().saturating_sub(1),
            cfg.methods.len(),
            cfg.seeds.len()
        ))
    })?;
    let task = cfg.template.task();
    let contexts = Context::bank(cfg.eval_contexts, cfg.eval_seed, cfg.template.context_range);
    let state = train(dir, cfg, prior, (method, seed), &mut progress, &stop)?;
    let evaluated = evaluate_run(dir, &state, &task, &contexts, &mut progress)?;
    Ok(evaluated.map(|(run, _, _)| run))
}

/// A run's result with its terminal responses and flights.
pub(crate) type EvaluatedRun = (RunResult, Vec<Response>, Vec<FlightFigures>);

/// A finished run's terminal policy on the matched contexts (cached in its
/// folder): its result, responses and flights; `None` if it has not finished.
pub(crate) fn evaluate_run(
    dir: &Path,
    state: &AdaptState,
    task: &Arc<KickTask>,
    contexts: &[Context],
    progress: &mut dyn FnMut(CompareProgress<'_>),
) -> Result<Option<EvaluatedRun>, AdaptError> {
    let Some(finished) = state.finished.clone() else {
        return Ok(None);
    };
    let (method, seed) = (state.config.method, state.config.seed);
    let rd = run_dir(dir, method, seed);
    progress(CompareProgress::Evaluating(method, seed));
    let bytes = std::fs::read(rd.join("final.bkp")).map_err(io(&rd))?;
    let (r, f, eval_s) = cached_evaluation(&rd, seed, &bytes, task, contexts)?;
    Ok(Some((run_result(state, finished, eval_s), r, f)))
}

/// Runs (or resumes) one method × seed of the grid in its run folder.
pub(crate) fn train(
    dir: &Path,
    cfg: &CompareConfig,
    prior: &Path,
    (method, seed): (Method, u64),
    progress: &mut dyn FnMut(CompareProgress<'_>),
    stop: &dyn Fn() -> bool,
) -> Result<AdaptState, AdaptError> {
    let rc = AdaptConfig {
        method,
        seed,
        ..cfg.template.clone()
    };
    progress(CompareProgress::Start(method, seed));
    run(
        &run_dir(dir, method, seed),
        &rc,
        prior,
        true,
        |p| progress(CompareProgress::Run(p)),
        stop,
    )
}

/// The pairs of responses on the same (seed, context) rows of two runs'
/// tables (`n` contexts a seed, seeds in the order given): the seeds both have.
pub fn matched_rows<'a>(
    a: &'a [Response],
    a_seeds: &[u64],
    b: &'a [Response],
    b_seeds: &[u64],
    n: usize,
) -> Vec<(&'a Response, &'a Response)> {
    b_seeds
        .iter()
        .enumerate()
        .filter_map(|(j, s)| Some((a_seeds.iter().position(|x| x == s)?, j)))
        .flat_map(|(i, j)| {
            let (x, y) = (a.get(i * n..(i + 1) * n), b.get(j * n..(j + 1) * n));
            x.zip(y).into_iter().flat_map(|(x, y)| x.iter().zip(y))
        })
        .collect()
}

/// The comparison's frozen prior, `<dir>/prior/policy.bkp` (written by [`compare`]).
pub fn prior_policy(dir: &Path) -> PathBuf {
    dir.join("prior").join("policy.bkp")
}

/// A run folder's state if that run has finished and left its policy.
pub(crate) fn finished_run(rd: &Path) -> Result<Option<AdaptState>, AdaptError> {
    if !crate::files::durable::is_file_maybe_compressed(&rd.join("state.json"))
        || !rd.join("final.bkp").exists()
    {
        return Ok(None);
    }
    let state = crate::experiment::adapt::load_state(rd)?;
    Ok(state.finished.is_some().then_some(state))
}

/// The run folder of `method` and `seed`.
pub fn run_dir(dir: &Path, method: Method, seed: u64) -> PathBuf {
    dir.join(format!("{}-s{seed}", method.name()))
}

/// One method's terminal responses and flights over its seeds, and its runs.
pub(crate) type MethodRuns = (Method, Vec<Response>, Vec<FlightFigures>, Vec<RunResult>);

/// What the comparison reports while it runs.
#[derive(Clone, Copy, Debug)]
pub enum CompareProgress<'a> {
    /// A run starts.
    Start(Method, u64),
    /// Inside a run.
    Run(Progress<'a>),
    /// A terminal evaluation starts.
    Evaluating(Method, u64),
}

/// Runs (or resumes) every method × seed in `dir` from the checkpoint `prior`,
/// evaluates each terminal policy on the matched contexts and tabulates.
/// Returns `None` if `stop` interrupted it (run it again to continue).
pub fn compare(
    dir: &Path,
    cfg: &CompareConfig,
    prior: &Path,
    scope: Scope,
    mut progress: impl FnMut(CompareProgress<'_>),
    stop: impl Fn() -> bool,
) -> Result<Option<Comparison>, AdaptError> {
    if cfg.methods.is_empty() || cfg.seeds.is_empty() || cfg.eval_contexts == 0 {
        return Err(AdaptError::Config(
            "a comparison needs a method, a seed and an evaluation context".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let task = cfg.template.task();
    let contexts = Context::bank(cfg.eval_contexts, cfg.eval_seed, cfg.template.context_range);
    let prior_bytes =
        crate::experiment::prior::export(&crate::learning::ppo::Ppo::load(prior)?, &task)?;
    let (prior_resp, prior_flights, _) =
        cached_evaluation(&dir.join("prior"), 0, &prior_bytes, &task, &contexts)?;
    // The frozen prior beside its evaluation: the figures read it from here, so
    // a folder without the runs' checkpoints (a clone) still plots.
    let p = prior_policy(dir);
    if std::fs::read(&p).ok().as_deref() != Some(&prior_bytes[..]) {
        crate::files::durable::write_atomic(&p, &prior_bytes).map_err(io(&p))?;
    }
    let mut per_method: Vec<MethodRuns> = Vec::new();
    let mut missing = Vec::new();
    for &method in &cfg.methods {
        let (mut responses, mut flights, mut runs) = (Vec::new(), Vec::new(), Vec::new());
        for &seed in &cfg.seeds {
            let state = match scope {
                Scope::All => train(dir, cfg, prior, (method, seed), &mut progress, &stop)?,
                Scope::Collect => match finished_run(&run_dir(dir, method, seed))? {
                    Some(state) => state,
                    None => {
                        missing.push((method, seed));
                        continue;
                    }
                },
            };
            let Some((run, r, f)) = evaluate_run(dir, &state, &task, &contexts, &mut progress)?
            else {
                return Ok(None);
            };
            responses.extend(r);
            flights.extend(f);
            runs.push(run);
        }
        if runs.is_empty() {
            continue; // Scope::Collect: nothing of this method has finished
        }
        let rows: Vec<(u64, u64, Response)> = runs
            .iter()
            .map(|r: &RunResult| r.seed)
            .flat_map(|s| (0..cfg.eval_contexts as u64).map(move |c| (s, c)))
            .zip(&responses)
            .map(|((s, c), r)| (s, c, *r))
            .collect();
        let p = dir.join(format!("responses-{}.csv", method.name()));
        crate::files::durable::write_atomic(&p, ResponseTable::to_csv(&rows).as_bytes())
            .map_err(io(&p))?;
        per_method.push((method, responses, flights, runs));
    }
    let (c, th, boot) = (
        EvalConstants::default(),
        Thresholds::default(),
        BootstrapConfig::default(),
    );
    // RISE's win rate over a row: the share of matched (seed, context) rows where
    // RISE scores higher, over the seeds both ran. The prior is evaluated once
    // (seed-independent), so it is matched with RISE's first seed.
    let n = cfg.eval_contexts;
    let score = |r: &Response| c.j_eval(r);
    let rise = per_method.iter().find(|m| m.0 == Method::Rise).map(|m| {
        (
            m.1.clone(),
            m.3.iter().map(|r| r.seed).collect::<Vec<u64>>(),
        )
    });
    let row = |method: Option<Method>,
               r: &[Response],
               f: &[FlightFigures],
               runs: Vec<RunResult>| {
        let mut summary = summarize(r, None, &c, &th, &boot);
        summary.win_pct = rise
            .as_ref()
            .filter(|_| method != Some(Method::Rise))
            .and_then(|(rs, rise_seeds)| {
                let seeds: Vec<u64> = match method {
                    None => rise_seeds.iter().take(1).copied().collect(),
                    Some(_) => runs.iter().map(|x| x.seed).collect(),
                };
                let pairs = matched_rows(rs, rise_seeds, r, &seeds, n);
                let (a, b): (Vec<f64>, Vec<f64>) =
                    pairs.iter().map(|(x, y)| (score(x), score(y))).unzip();
                (!a.is_empty()).then(|| 100.0 * win_rate(&a, &b))
            });
        MethodRow {
            method,
            summary,
            mean: MeanResponse::of(r),
            median_bow_m: median(&f.iter().map(|x| x.bow_m).collect::<Vec<_>>()),
            median_heading_deg: median(&f.iter().map(|x| x.heading_change_deg).collect::<Vec<_>>()),
            median_carry_bow_m: median_of_some(f.iter().map(|x| x.carry_bow_m)),
            median_carry_heading_deg: median_of_some(f.iter().map(|x| x.carry_heading_deg)),
            over_seeds: method.map(|_| SeedSpread::of(r, n, &c, &th)),
            runs,
        }
    };
    let order = ordering(
        &per_method
            .iter()
            .map(|(m, r, _, runs)| (*m, r.as_slice(), runs.iter().map(|x| x.seed).collect()))
            .collect::<Vec<_>>(),
        n,
        &c,
    );
    let prior_row = row(None, &prior_resp, &prior_flights, Vec::new());
    let rows = per_method
        .into_iter()
        .map(|(m, r, f, runs)| row(Some(m), &r, &f, runs))
        .collect();
    let out = Comparison {
        config: cfg.clone(),
        prior: prior_row,
        rows,
        missing,
        ordering: order,
    };
    let p = dir.join("comparison.json");
    crate::files::durable::write_atomic(&p, &serde_json::to_vec_pretty(&out).expect("plain data"))
        .map_err(io(&p))?;
    Ok(Some(out))
}

pub(crate) fn run_result(state: &AdaptState, finished: String, eval_s: Option<f64>) -> RunResult {
    RunResult {
        method: state.config.method,
        seed: state.config.seed,
        rounds: state.rounds.len(),
        accepted: state.accepted().count(),
        finished,
        adapt_s: state.rounds.iter().map(|r| r.train_s + r.eval_s).sum(),
        eval_s,
        final_eta: state.incumbent_eta,
        first_edit: FirstEdit::of(state),
    }
}

/// The ball paths `fig:flight` draws: 20 kicks of the prior and of the
/// terminal policy of the run [`flight_run`] picks, on the same matched
/// contexts (each path `[t, x, y, z]` samples).
#[derive(Clone, Debug, PartialEq)]
pub struct FlightPaths {
    /// The run's method.
    pub method: Method,
    /// The run's seed.
    pub seed: u64,
    /// The prior's paths.
    pub prior: Vec<Vec<[f64; 4]>>,
    /// The run's terminal policy's paths.
    pub adapted: Vec<Vec<[f64; 4]>>,
}

/// Simulates [`FlightPaths`] for the comparison in `dir` (`None` until a run
/// has finished).
pub fn flight_paths(dir: &Path, c: &Comparison) -> Result<Option<FlightPaths>, AdaptError> {
    let finished = c.rows.iter().flat_map(|r| r.runs.iter());
    let Some((method, seed)) = flight_run(finished.map(|r| (r.method, r.seed, r.accepted))) else {
        return Ok(None);
    };
    let task = c.config.template.task();
    let contexts = Context::bank(20, c.config.eval_seed, c.config.template.context_range);
    let flights = |bytes: &[u8]| -> Result<Vec<Vec<[f64; 4]>>, AdaptError> {
        Ok(
            crate::experiment::prior::first_impacts(bytes, &task, &contexts)?
                .into_iter()
                .filter_map(|e| e.flight.map(|f| f.samples))
                .collect(),
        )
    };
    let pp = prior_policy(dir);
    let prior = flights(&std::fs::read(&pp).map_err(io(&pp))?)?;
    let fp = run_dir(dir, method, seed).join("final.bkp");
    let adapted = flights(&std::fs::read(&fp).map_err(io(&fp))?)?;
    Ok(Some(FlightPaths {
        method,
        seed,
        prior,
        adapted,
    }))
}

/// The run `fig:flight` draws beside the prior: the first run, in table order,
/// that accepted a round (its terminal policy differs from the prior), or the
/// first finished run when none did.
/// Each run is (method, seed, rounds accepted).
pub(crate) fn flight_run(
    runs: impl Iterator<Item = (Method, u64, usize)>,
) -> Option<(Method, u64)> {
    let mut first = None;
    for (method, seed, accepted) in runs {
        if accepted > 0 {
            return Some((method, seed));
        }
        first = first.or(Some((method, seed)));
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::compare::cache::*;
    use crate::report::comparison::*;
    use slurm::*;

    #[test]
    fn flights_files_keep_their_carries_and_old_ones_still_read() {
        let dir = std::env::temp_dir().join(format!("bk-flights-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = [
            FlightFigures {
                bow_m: 0.5,
                heading_change_deg: -14.0,
                lateral_m: 1.25,
                carry_bow_m: Some(0.0625),
                carry_heading_deg: Some(-3.5),
            },
            FlightFigures {
                bow_m: 0.25,
                heading_change_deg: -2.0,
                lateral_m: 0.5,
                carry_bow_m: None,
                carry_heading_deg: None,
            },
        ];
        let p = dir.join("new.csv");
        std::fs::write(&p, flights_csv(&f)).unwrap();
        assert_eq!(read_flights_table(&p).unwrap(), (f.to_vec(), true));
        // the medians of the carries skip the ground passes
        assert_eq!(
            median_of_some(f.iter().map(|x| x.carry_heading_deg)),
            Some(-3.5)
        );
        assert_eq!(median_of_some(std::iter::once(None)), None);
        // a file from before the carries: read, and marked for a new evaluation
        let old = dir.join("old.csv");
        std::fs::write(&old, "bow_m,heading_change_deg,lateral_m\n0.5,-14,1.25\n").unwrap();
        let (rows, has_carry) = read_flights_table(&old).unwrap();
        assert!(!has_carry && rows[0].carry_bow_m.is_none() && rows[0].bow_m == 0.5);
        // a broken row names its line
        std::fs::write(
            &old,
            format!("{FLIGHTS_HEADER}\n0.5,-14,1.25,,\n0.5,x,1,2,3\n"),
        )
        .unwrap();
        let e = read_flights_table(&old).unwrap_err().to_string();
        assert!(e.contains("line 3"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_caption_names_the_histograms_drawn_over_each_other() {
        let g = |name: &str, v: &[f64]| (name.to_string(), v.to_vec());
        let s = crate::report::plot::histogram_series(
            &[
                g("prior", &[1.0, 2.0, 2.0]),
                g("RISE", &[2.0, 1.0, 2.0, 2.0, 1.0, 2.0]),
                g("LP", &[1.0, 1.0, 2.0]),
            ],
            4,
        );
        assert_eq!(
            coinciding(&s, "histogram"),
            "\nRISE is drawn over prior (the same histogram)"
        );
        assert_eq!(coinciding(&s[1..], "histogram"), "");
        // fig:geom (a): a rejected round keeps its incumbent, so the next
        // round's line is the same.
        let line = |name: &str, y: f64| {
            crate::report::plot::Series::new(
                name,
                vec![(0.02, 0.0), (0.06, y)],
                crate::report::plot::Style::LineDots,
                0,
            )
        };
        assert_eq!(
            coinciding(&[line("round 0", 0.7), line("round 1", 0.7)], "line"),
            "\nround 1 is drawn over round 0 (the same line)"
        );
    }

    #[test]
    fn the_flight_figure_skips_runs_that_ended_on_the_prior() {
        use Method::*;
        let runs = [
            (Rise, 1, 0),
            (Rise, 2, 0),
            (LpCurriculum, 1, 2),
            (DirectFinal, 1, 1),
        ];
        assert_eq!(flight_run(runs.into_iter()), Some((LpCurriculum, 1)));
        assert_eq!(flight_run(runs[..2].iter().copied()), Some((Rise, 1)));
        assert_eq!(flight_run(std::iter::empty()), None);
    }

    #[test]
    fn rows_are_matched_by_seed_not_by_position() {
        let r = |x: f64| Response {
            e_patch: x,
            v_tan: 0.0,
            spin: 0.0,
            spin_total: 0.0,
            v_ball: 0.0,
            alignment: 1.0,
            correct_foot: true,
        };
        // a: seeds 1, 2, 3; b: seeds 3, 1 (2 contexts each).
        let a = [r(1.0), r(1.1), r(2.0), r(2.1), r(3.0), r(3.1)];
        let b = [r(30.0), r(30.1), r(10.0), r(10.1)];
        let got: Vec<(f64, f64)> = matched_rows(&a, &[1, 2, 3], &b, &[3, 1], 2)
            .into_iter()
            .map(|(x, y)| (x.e_patch, y.e_patch))
            .collect();
        assert_eq!(got, [(3.0, 30.0), (3.1, 30.1), (1.0, 10.0), (1.1, 10.1)]);
        assert!(matched_rows(&a, &[1, 2, 3], &b, &[7, 8], 2).is_empty());
        // a table shorter than its seeds say is not read past its end
        assert_eq!(matched_rows(&a[..3], &[1, 2], &b, &[3, 1], 2).len(), 2);
    }

    #[test]
    fn the_grid_is_method_by_method_and_the_slurm_script_maps_tasks_to_it() {
        let cfg = CompareConfig {
            methods: vec![Method::Rise, Method::LpCurriculum, Method::DirectFinal],
            seeds: vec![4, 5],
            template: AdaptConfig::cpu(Method::Rise, 0),
            eval_contexts: 8,
            eval_seed: 1,
        };
        let t = tasks(&cfg);
        assert_eq!(t.len(), 6);
        assert_eq!(
            (t[0], t[1], t[5]),
            (
                (Method::Rise, 4),
                (Method::Rise, 5),
                (Method::DirectFinal, 5)
            )
        );
        let res = SlurmResources {
            cpus: 4,
            mem_gib: 16,
            hours: 12,
        };
        let s = slurm_script(
            Path::new("/shared/grid"),
            &cfg,
            Path::new("/opt/bk/bk-train"),
            &res,
            Path::new("/shared/grid/slurm/compare.sbatch"),
        );
        assert!(s.starts_with("#!/bin/bash\n"));
        for want in [
            "#SBATCH --array=0-5\n",
            "#SBATCH --cpus-per-task=4\n",
            "#SBATCH --mem=16G\n",
            "#SBATCH --time=12:00:00\n",
            "#SBATCH --output=/shared/grid/slurm-%A_%a.log\n",
            "#     2  lp seed 4\n",
            "# Submit:   sbatch /shared/grid/slurm/compare.sbatch\n",
            "(sbatch --array=K /shared/grid/slurm/compare.sbatch)",
            "BK_TRAIN=\"${BK_TRAIN:-/opt/bk/bk-train}\"",
            "exec \"$BK_TRAIN\" compare --out '/shared/grid' --task \"$SLURM_ARRAY_TASK_ID\"",
        ] {
            assert!(s.contains(want), "{want:?} in\n{s}");
        }
        // every #SBATCH line before the first command (sbatch stops reading at it)
        let first_cmd = s.lines().position(|l| l.starts_with("set ")).unwrap();
        assert!(s.lines().skip(first_cmd).all(|l| !l.starts_with("#SBATCH")));
        // a quote in the path stays inside the quoting
        let odd = slurm_script(
            Path::new("/a'b"),
            &cfg,
            Path::new("x"),
            &res,
            Path::new("/a'b/compare.sbatch"),
        );
        assert!(odd.contains("--out '/a'\\''b'"), "{odd}");
    }

    #[test]
    fn the_spread_over_seeds_is_over_per_seed_means_hand_computed() {
        let (c, th) = (EvalConstants::default(), Thresholds::default());
        let r = |patch: f64, spin: f64| Response::new(patch, 8.0, spin, 9.0, 0.95, true);
        // seed 1: sidespin 2 and 4 (mean 3); seed 2: 6 and 8 (mean 7).
        let rows = [r(0.02, 2.0), r(0.04, 4.0), r(0.01, 6.0), r(0.01, 8.0)];
        let o = SeedSpread::of(&rows, 2, &c, &th);
        assert_eq!((o.sidespin.k, o.sidespin.mean), (2, 5.0));
        // s = √8, s/√2 = 2, t(1) = 12.706
        assert!(
            (o.sidespin.high - (5.0 + 2.0 * 12.706)).abs() < 1e-9,
            "{o:?}"
        );
        // patch: seed means 3 and 1 cm
        assert!((o.patch_cm.mean - 2.0).abs() < 1e-12, "{o:?}");
        let score = |x: &[Response]| x.iter().map(|r| c.j_eval(r)).sum::<f64>() / 2.0;
        let want = (score(&rows[..2]) + score(&rows[2..])) / 2.0;
        assert!((o.score.mean - want).abs() < 1e-9);
        // covered: patch ≤ 6 cm, spin ≥ 10, … — only seed 2's kicks are near; whatever
        // they are, the mean of the per-seed shares is the share over both seeds here
        let share = rows.iter().filter(|r| th.covered(r)).count() as f64 / 4.0 * 100.0;
        assert!((o.coverage_pct.mean - share).abs() < 1e-9);
    }

    #[test]
    fn a_cached_terminal_evaluation_keeps_the_whole_spin_and_an_old_one_is_redone() {
        use crate::ball::calibration::ContactPreset;
        use crate::motion::planting::ReferenceFeet;
        let dir = std::env::temp_dir().join(format!("bk-eval-cache-{}", std::process::id()));
        let bytes = std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/banana_kick.bkp"),
        )
        .unwrap();
        let task = crate::learning::imitation::task(ContactPreset::Paper, ReferenceFeet::Planted);
        let contexts = Context::bank(3, 5, 0.05);
        let (fresh, flights, secs) = cached_evaluation(&dir, 1, &bytes, &task, &contexts).unwrap();
        assert!(secs.is_some(), "evaluated");
        assert!(
            fresh.iter().all(|r| r.spin_total > r.spin + 0.1),
            "{fresh:?}"
        );
        // The cache is read, with the seconds kept beside it.
        std::fs::write(dir.join(EVAL_SECONDS), "1234.5\n").unwrap();
        let (cached, again, secs) = cached_evaluation(&dir, 1, &bytes, &task, &contexts).unwrap();
        assert_eq!(secs, Some(1234.5), "read from the folder");
        assert_eq!((cached, again), (fresh.clone(), flights));
        // A file from before the |ω| column is evaluated again, not read.
        let old: String =
            ResponseTable::to_csv(&[(1, 0, fresh[0]), (1, 1, fresh[1]), (1, 2, fresh[2])])
                .lines()
                .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
                .collect();
        std::fs::write(dir.join("eval.responses.csv"), old).unwrap();
        let (redone, _, secs) = cached_evaluation(&dir, 1, &bytes, &task, &contexts).unwrap();
        assert!(secs.is_some_and(|s| s != 1234.5), "evaluated again");
        assert_eq!(redone, fresh);
        // A cache without its seconds file is still read.
        std::fs::remove_file(dir.join(EVAL_SECONDS)).unwrap();
        let (_, _, secs) = cached_evaluation(&dir, 1, &bytes, &task, &contexts).unwrap();
        assert_eq!(secs, None);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_small_comparison_tabulates_resumes_and_plots() {
        let base = std::env::temp_dir().join(format!("bk-compare-{}", std::process::id()));
        let prior = crate::experiment::prior::tiny_prior(&base.join("prior"));
        let cfg = CompareConfig {
            methods: vec![Method::Rise, Method::DirectFinal],
            seeds: vec![1, 2],
            template: AdaptConfig {
                inner_iterations: 1,
                budget_iterations: 2,
                bank_size: 4,
                ..AdaptConfig::cpu(Method::Rise, 0)
            },
            eval_contexts: 5,
            eval_seed: 9,
        };
        let dir = base.join("cmp");
        let c = compare(&dir, &cfg, &prior, Scope::All, |_| {}, || false)
            .unwrap()
            .unwrap();
        assert_eq!(c.rows.len(), 2);
        assert_eq!(c.rows[0].summary.n, 10, "2 seeds × 5 contexts");
        assert_eq!(c.rows[0].summary.win_pct, None);
        assert!(
            c.rows[1].summary.win_pct.is_some(),
            "RISE's win over direct"
        );
        assert_eq!(c.prior.summary.n, 5);
        assert_eq!(c.rows[1].runs.len(), 2);
        let csv = ResponseTable::read(dir.join("responses-rise.csv")).unwrap();
        assert_eq!(csv.rows.len(), 10);
        let text = tables(&c);
        for want in [
            "tab:matched",
            "tab:physical-outcomes",
            "RISE",
            "Direct PPO",
            "(prior, start)",
            "2 seed(s) × 5",
            "contact set `legacy`; RISE's κ 0.15\n",
        ] {
            assert!(text.contains(want), "{want} missing from\n{text}");
        }
        // A grid run at another acceptance threshold says so in its header.
        let mut other = c.clone();
        other.config.template.rise.kappa = 0.02;
        assert!(
            tables(&other).contains("RISE's κ 0.02 (not the paper's 0.15)\n"),
            "{}",
            tables(&other)
        );
        // Sidespin and |ω| side by side, |ω| from the responses (never below the sidespin).
        assert!(text.contains("Sidespin") && text.contains("|ω|"), "{text}");
        for r in c.rows.iter().chain([&c.prior]) {
            let total = r.mean.spin_total.expect("kept");
            assert!(total + 1e-9 >= r.mean.y[2], "{:?}", r.mean);
            assert!(text.contains(&format!("{total:.3}")), "{total} in\n{text}");
        }
        // Over seeds: both seeds of each method, no row for the prior.
        assert!(text.contains("Over seeds"), "{text}");
        for r in &c.rows {
            assert_eq!(r.over_seeds.map(|o| o.score.k), Some(2));
        }
        assert_eq!(c.prior.over_seeds, None);
        // The paper's ordering among the two present: RISE > Direct, both seeds.
        assert_eq!(c.ordering.len(), 1, "{:?}", c.ordering);
        assert_eq!(
            (
                c.ordering[0].upper,
                c.ordering[0].lower,
                c.ordering[0].diff.k
            ),
            (Method::Rise, Method::DirectFinal, 2)
        );
        let (rise, direct) = (
            &c.rows[0].over_seeds.unwrap(),
            &c.rows[1].over_seeds.unwrap(),
        );
        assert!((c.ordering[0].diff.mean - (rise.score.mean - direct.score.mean)).abs() < 1e-9);
        assert!(
            text.contains("The paper's ordering") && text.contains("Observed"),
            "{text}"
        );
        // Direct accepts every round without editing η: its first edit is round 0.
        for run in &c.rows[1].runs {
            let e = run.first_edit.expect("direct accepts its rounds");
            assert_eq!((e.round, e.changes().as_str()), (0, "η unchanged"));
        }
        assert!(
            text.contains("sec:mechanism") && text.contains("η unchanged"),
            "{text}"
        );
        // A second call reuses every run and evaluation: the same tables.
        let again = compare(&dir, &cfg, &prior, Scope::All, |_| {}, || false)
            .unwrap()
            .unwrap();
        assert_eq!(again.rows[0].summary, c.rows[0].summary);
        // |ω| included: the cached evaluations keep it.
        for (a, b) in again.rows.iter().zip(&c.rows) {
            assert_eq!(a.mean, b.mean);
        }
        // A clone has no checkpoints (`*.bkppo` are not committed): the figures
        // need none.
        for m in &cfg.methods {
            for s in &cfg.seeds {
                for e in std::fs::read_dir(run_dir(&dir, *m, *s)).unwrap() {
                    let p = e.unwrap().path();
                    if p.extension().is_some_and(|x| x == "bkppo") {
                        std::fs::remove_file(p).unwrap();
                    }
                }
            }
        }
        let figs = figures(
            &dir,
            &c,
            flight_paths(&dir, &c).unwrap().as_ref(),
            crate::report::plot::Format::Png,
        )
        .unwrap();
        assert_eq!(figs.len(), 13);
        for (p, _) in &figs {
            // a 900 × 560 PNG with text in the title band, the y label's band
            // and the x axis's band (not a blank canvas)
            let img = image::open(p).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (900, 560), "{}", p.display());
            let ink = |x: std::ops::Range<u32>, y: std::ops::Range<u32>| {
                y.flat_map(|j| x.clone().map(move |i| (i, j)))
                    .filter(|&(i, j)| img.get_pixel(i, j).0 != [255, 255, 255])
                    .count()
            };
            assert!(ink(150..750, 0..30) > 150, "title: {}", p.display());
            assert!(ink(0..40, 150..400) > 60, "y label: {}", p.display());
            assert!(ink(200..700, 490..530) > 100, "x label: {}", p.display());
            assert!(ink(0..400, 536..560) > 100, "caption: {}", p.display());
        }
        // and as SVG, titled
        let svgs = figures(
            &dir,
            &c,
            flight_paths(&dir, &c).unwrap().as_ref(),
            crate::report::plot::Format::Svg,
        )
        .unwrap();
        assert_eq!(svgs.len(), 13);
        for (p, _) in &svgs {
            let text = std::fs::read_to_string(p).unwrap();
            assert!(
                text.starts_with("<svg") && text.contains("font-family"),
                "{}",
                p.display()
            );
        }
        assert!(
            svgs.iter()
                .any(|(p, _)| p.ends_with("geom-mismatch-change.svg"))
        );
        // RISE alone: no baseline to pair with, so no fig:five-paired charts.
        let mut solo = c.clone();
        solo.rows.retain(|r| r.method == Some(Method::Rise));
        solo.config.methods = vec![Method::Rise];
        let names: Vec<String> = figures(
            &dir,
            &solo,
            flight_paths(&dir, &solo).unwrap().as_ref(),
            crate::report::plot::Format::Svg,
        )
        .unwrap()
        .iter()
        .map(|(p, _)| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
        assert_eq!(names.len(), 11, "{names:?}");
        assert!(
            !names.iter().any(|n| n.starts_with("five-paired")),
            "{names:?}"
        );
        // fig:flight draws a RISE run; when none accepted a round its paths
        // are the prior's, and the caption says that one hides the other.
        let accepted = solo.rows[0].runs.iter().any(|r| r.accepted > 0);
        let flight = std::fs::read_to_string(dir.join("flight.svg")).unwrap();
        let note = flight.contains("drawn over the prior&apos;s")
            || flight.contains("drawn over the prior's");
        assert_eq!(note, !accepted, "accepted {accepted}");
        assert!(matches!(
            compare(
                &dir,
                &CompareConfig {
                    seeds: vec![],
                    ..cfg
                },
                &prior,
                Scope::All,
                |_| {},
                || false
            ),
            Err(AdaptError::Config(_))
        ));
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn the_paper_ordering_pairs_neighbours_by_seed() {
        let c = EvalConstants::default();
        let r = |patch: f64, spin: f64| Response {
            e_patch: patch,
            v_tan: 3.0,
            spin,
            spin_total: spin,
            v_ball: 8.0,
            alignment: 1.0,
            correct_foot: true,
        };
        // 2 contexts a seed. RISE: seeds 1, 2; LP: seeds 2, 3; No-FB: seed 9 only
        // (No-Rank left out: LP's neighbour is No-FB).
        let rise = [r(0.02, 12.0), r(0.03, 11.0), r(0.04, 10.0), r(0.05, 9.0)];
        let lp = [r(0.06, 2.0), r(0.05, 3.0), r(0.01, 1.0), r(0.01, 1.0)];
        let nofb = [r(0.1, 0.0), r(0.1, 0.0)];
        let runs = [
            (Method::Rise, &rise[..], vec![1, 2]),
            (Method::LpCurriculum, &lp[..], vec![2, 3]),
            (Method::RiseNoFeedback, &nofb[..], vec![9]),
        ];
        let steps = ordering(&runs, 2, &c);
        assert_eq!(steps.len(), 2, "{steps:?}");
        // RISE > LP on seed 2 alone: RISE's second block minus LP's first.
        let mean = |x: &[Response]| x.iter().map(|y| c.j_eval(y)).sum::<f64>() / 2.0;
        let (s0, s1) = (&steps[0], &steps[1]);
        assert_eq!(
            (s0.upper, s0.lower, s0.diff.k),
            (Method::Rise, Method::LpCurriculum, 1)
        );
        assert!((s0.diff.mean - (mean(&rise[2..]) - mean(&lp[..2]))).abs() < 1e-9);
        assert!((s0.paper_diff - 180.9).abs() < 1e-9, "1093.7 − 912.8");
        assert_eq!(s0.reading(), "holds on one seed", "{s0:?}");
        // LP > No-FB: no seed in common; the paper's step is 912.8 − 163.2.
        assert_eq!((s1.lower, s1.diff.k), (Method::RiseNoFeedback, 0));
        assert!((s1.paper_diff - 749.6).abs() < 1e-9);
        assert_eq!(s1.reading(), "no common seed");
        // Readings over several seeds: the interval's side of zero.
        let step = |low: f64, high: f64| OrderStep {
            diff: OverRuns {
                k: 3,
                mean: (low + high) / 2.0,
                low,
                high,
            },
            ..*s0
        };
        assert_eq!(step(1.0, 5.0).reading(), "holds");
        assert_eq!(step(-5.0, -1.0).reading(), "reversed");
        assert_eq!(step(-1.0, 5.0).reading(), "not resolved");
        let one = |mean: f64| OrderStep {
            diff: OverRuns {
                k: 1,
                mean,
                low: f64::NAN,
                high: f64::NAN,
            },
            ..*s0
        };
        assert_eq!(one(-2.0).reading(), "reversed on one seed");
        assert_eq!(one(0.0).reading(), "tied on one seed");
    }

    #[test]
    fn a_first_edit_names_what_it_changed() {
        let m = MeanResponse::of(&[]);
        let e = FirstEdit {
            round: 0,
            eta_before: crate::rise::Eta::initial(),
            eta_after: crate::rise::Eta {
                sigma_patch: 0.10,
                w_spin: 1.5,
                ..crate::rise::Eta::initial()
            },
            before: m,
            after: m,
            last: m,
        };
        assert_eq!(
            e.changes(),
            "w_spin 1.000 → 1.500, sigma_patch 0.020 → 0.100"
        );
        let same = FirstEdit {
            eta_after: e.eta_before,
            ..e
        };
        assert_eq!(same.changes(), "η unchanged");
    }

    #[test]
    fn median_hand_computed() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        assert_eq!(median(&[f64::NAN, 1.0]), 1.0);
    }
}
