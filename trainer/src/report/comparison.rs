//! The comparison's tables (`tab:matched`, `tab:physical-outcomes`, the
//! ordering and the mechanism) and its figures (`fig:response-evolution`,
//! `fig:geom`, `fig:flight`, the paired and outcome plots).

use crate::evaluation::bootstrap::BootstrapConfig;
use crate::evaluation::responses::ResponseTable;
use crate::evaluation::summary::{OverRuns, table_header, table_row};
use crate::evaluation::{EvalConstants, Thresholds};
use crate::experiment::adapt::{AdaptError, AdaptState, Method};
use crate::rise::{MeanResponse, Response, RiseConfig};
use std::path::{Path, PathBuf};

use crate::experiment::compare::cache::*;
use crate::experiment::compare::*;

/// The tables' main columns over seeds ([`SeedSpread`]): mean [95 % interval].
/// `mean [low,high]`, or `mean [-]` without an interval (one run).
pub(crate) fn interval_cell(o: &OverRuns, digits: usize) -> String {
    if o.low.is_nan() {
        format!("{:.digits$} [-]", o.mean)
    } else {
        format!(
            "{:.digits$} [{:.digits$},{:.digits$}]",
            o.mean, o.low, o.high
        )
    }
}

pub(crate) fn seed_table(c: &Comparison, w: usize) -> String {
    let mut s = String::from(
        "Over seeds (each seed's mean over its matched contexts; mean [95% Student-t interval] over the seeds)\n",
    );
    s.push_str(&format!(
        "{:<w$}  {:>5}  {:>24}  {:>22}  {:>22}  {:>20}  {:>20}  {:>20}\n",
        "Method",
        "Seeds",
        "Score",
        "Coverage (%)",
        "Regret ↓",
        "Sidespin",
        "Patch (cm) ↓",
        "Tangential"
    ));
    for r in &c.rows {
        let Some(o) = &r.over_seeds else { continue };
        s.push_str(&format!(
            "{:<w$}  {:>5}  {:>24}  {:>22}  {:>22}  {:>20}  {:>20}  {:>20}\n",
            label(r),
            o.score.k,
            interval_cell(&o.score, 1),
            interval_cell(&o.coverage_pct, 2),
            interval_cell(&o.regret, 4),
            interval_cell(&o.sidespin, 2),
            interval_cell(&o.patch_cm, 2),
            interval_cell(&o.v_tan, 2)
        ));
    }
    s
}

/// The paper's ordering step by step ([`Comparison::ordering`]), then the
/// order the rows' mean scores give.
pub(crate) fn ordering_table(c: &Comparison) -> String {
    let mut s = String::from(
        "\nThe paper's ordering (tab:matched: RISE > LP > No-Rank > No-FB > Direct): upper − lower mean score, paired by seed; mean [95% Student-t interval] over the common seeds\n",
    );
    s.push_str(&format!(
        "{:<42} {:>5} {:>24} {:>8}  Reading\n",
        "Step", "Seeds", "Difference", "Paper"
    ));
    for o in &c.ordering {
        s.push_str(&format!(
            "{:<42} {:>5} {:>24} {:>8.1}  {}\n",
            format!("{} > {}", o.upper.label(), o.lower.label()),
            o.diff.k,
            interval_cell(&o.diff, 1),
            o.paper_diff,
            o.reading()
        ));
    }
    let mut by_score: Vec<&MethodRow> = c.rows.iter().collect();
    by_score.sort_by(|a, b| b.summary.score.total_cmp(&a.summary.score));
    let order: Vec<String> = by_score
        .iter()
        .map(|r| format!("{} {:.1}", label(r), r.summary.score))
        .collect();
    s.push_str(&format!(
        "Observed, by mean score over all rows: {}\n",
        order.join(" > ")
    ));
    s
}

/// Each run's first accepted objective edit ([`FirstEdit`], `sec:mechanism`):
/// what it changed, and the bank's patch error and sidespin before it, after
/// it and at the run's last accepted checkpoint.
pub(crate) fn mechanism_table(c: &Comparison, w: usize) -> String {
    let mut s = String::from(
        "\nsec:mechanism: each run's first accepted objective edit, on its bank (the paper's RISE: σ_patch 0.020 → 0.100, then patch 15.78 → 4.45 cm and spin 0 → 12.671 rad/s)\n",
    );
    s.push_str(&format!(
        "{:<w$} {:>4} {:>5}  {:<26} {:<26}  η changed\n",
        "Method", "Seed", "Round", "Patch (cm): prior→edit→last", "Sidespin: prior→edit→last"
    ));
    for r in &c.rows {
        for run in &r.runs {
            let Some(e) = &run.first_edit else {
                s.push_str(&format!(
                    "{:<w$} {:>4} {:>5}  no round accepted\n",
                    label(r),
                    run.seed,
                    "-"
                ));
                continue;
            };
            let three = |f: &dyn Fn(&MeanResponse) -> f64| {
                format!(
                    "{:.2} → {:.2} → {:.2}",
                    f(&e.before),
                    f(&e.after),
                    f(&e.last)
                )
            };
            s.push_str(&format!(
                "{:<w$} {:>4} {:>5}  {:<26} {:<26}  {}\n",
                label(r),
                run.seed,
                e.round,
                three(&|m| 100.0 * m.y[0]),
                three(&|m| m.y[2]),
                e.changes()
            ));
        }
    }
    s
}

pub(crate) fn label(r: &MethodRow) -> &'static str {
    r.method.map_or("(prior, start)", Method::label)
}

/// `fig:response-evolution`'s series for one adaptation run: the bank's mean
/// patch error, tangential speed, sidespin and ball speed, each over its
/// evaluation scale (`eq:common-score`'s s_p, s_t, s_ω, s_v), and the mean score
/// over J_max, at the prior (x = 0) and each accepted checkpoint.
pub fn response_evolution(state: &AdaptState) -> Vec<crate::report::plot::Series> {
    use crate::report::plot::{Series, Style};
    let k = EvalConstants::default();
    let mut means = vec![(state.prior_mean, state.prior_score)];
    means.extend(state.accepted().map(|r| (r.mean, r.score)));
    let names = [
        "patch error / 0.06 m",
        "tangential speed / 5 m/s",
        "sidespin / 18 rad/s",
        "ball speed / 15 m/s",
        "score / J_max",
    ];
    names
        .iter()
        .enumerate()
        .map(|(ch, name)| {
            let pts = means
                .iter()
                .enumerate()
                .map(|(j, (m, score))| {
                    let v = match ch {
                        0 => m.y[0] / k.s_p,
                        1 => m.y[1] / k.s_t,
                        2 => m.y[2] / k.s_w,
                        3 => m.y[3] / k.s_v,
                        _ => score / k.j_max(),
                    };
                    (j as f64, v)
                })
                .collect();
            Series::new(*name, pts, Style::LineDots, ch)
        })
        .collect()
}

/// The figures being written into a comparison folder: where, in which
/// format, under which conditions (the caption's common part), and the list
/// of files written with what each shows.
struct Drawing<'a> {
    dir: &'a Path,
    c: &'a Comparison,
    format: crate::report::plot::Format,
    conditions: String,
    out: Vec<(PathBuf, String)>,
}

impl Drawing<'_> {
    fn file(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.{}", self.format.extension()))
    }
}

/// The finished runs' seeds of method `m` (all of the grid, unless collected
/// part-way): figures show what is there.
fn seeds_of(c: &Comparison, m: Method) -> Vec<u64> {
    c.rows
        .iter()
        .filter(|r| r.method == Some(m))
        .flat_map(|r| r.runs.iter().map(|x| x.seed))
        .collect()
}

fn plot_error(e: crate::report::plot::PlotError) -> AdaptError {
    AdaptError::Config(e.to_string())
}

/// The caption's common part: the grid, what of it has finished, the bank,
/// the evaluation contexts and a κ that is not the paper's.
fn conditions(c: &Comparison) -> String {
    let finished: usize = c.rows.iter().map(|r| r.runs.len()).sum();
    let grid = c.config.methods.len() * c.config.seeds.len();
    let kappa = c.config.template.rise.kappa;
    format!(
        "{} method(s) x {} seed(s){}, bank {}, {} evaluation contexts (seed {}){}",
        c.config.methods.len(),
        c.config.seeds.len(),
        if finished < grid {
            format!(" ({finished} of {grid} runs finished)")
        } else {
            String::new()
        },
        c.config.template.bank_size,
        c.config.eval_contexts,
        c.config.eval_seed,
        if kappa == RiseConfig::default().kappa {
            String::new()
        } else {
            format!(", {}", kappa_text(kappa))
        }
    )
}

/// Writes the comparison's figures into `dir` (each with its title, axes,
/// legend and a caption naming the run); returns each file with a line saying
/// what it shows. `flights` are the paths `fig:flight` draws
/// ([`flight_paths`], simulated by the experiment, not here).
pub fn figures(
    dir: &Path,
    c: &Comparison,
    flights: Option<&FlightPaths>,
    format: crate::report::plot::Format,
) -> Result<Vec<(PathBuf, String)>, AdaptError> {
    let mut d = Drawing {
        dir,
        c,
        format,
        conditions: conditions(c),
        out: Vec::new(),
    };
    let seed = c.config.seeds[0];
    if seeds_of(c, Method::Rise).contains(&seed) {
        let state = crate::experiment::adapt::load_state(&run_dir(dir, Method::Rise, seed))?;
        rise_figures(&mut d, &state, seed)?;
    }
    if let Some(f) = flights {
        flight_figure(&mut d, f)?;
    }
    if c.rows.iter().any(|r| !r.runs.is_empty()) {
        flight_histograms(&mut d)?;
        outcome_figures(&mut d)?;
    }
    Ok(d.out)
}

/// `fig:response-evolution` and `fig:geom` (a)–(d): RISE seed `seed`'s rounds.
fn rise_figures(d: &mut Drawing, state: &AdaptState, seed: u64) -> Result<(), AdaptError> {
    use crate::report::plot::Figure;
    let conditions = d.conditions.clone();
    // fig:response-evolution: normalised mean responses over accepted checkpoints.
    let fig = Figure::new(
        "Response evolution across accepted RISE checkpoints (fig:response-evolution)",
        "accepted checkpoint (0 = prior)",
        "normalised mean response",
    )
    .caption(format!("RISE seed {seed}; {conditions}"))
    .mark(0.0, "")
    .mark(1.0, "scale (1)");
    let fig = response_evolution(state)
        .into_iter()
        .fold(fig, |f, s| f.with(s));
    let p = d.file("response-evolution");
    fig.write(&p).map_err(plot_error)?;
    d.out.push((p, format!("fig:response-evolution, RISE seed {seed}: normalised mean responses and score over accepted checkpoints")));
    if let crate::experiment::adapt::Teacher::Rise(r) = &state.teacher {
        geom_figures(d, r, seed)?;
    }
    Ok(())
}

/// `fig:geom` (a)–(d): every candidate's excitation gain over its
/// deformation, the incumbent's scales against the response-matched ones,
/// the mismatch against each round's change, and the patch channel's
/// excitation over the admissible scales.
fn geom_figures(d: &mut Drawing, r: &crate::rise::Rise, seed: u64) -> Result<(), AdaptError> {
    use crate::report::plot::{Figure, Series, Style};
    let (c, conditions) = (d.c, d.conditions.clone());
    let (mut acc, mut rej) = (Vec::new(), Vec::new());
    for h in r.history() {
        if let Some(d) = h.decision {
            let p = (h.proposal.deformation, h.proposal.gain);
            if d.accepted { acc.push(p) } else { rej.push(p) }
        }
    }
    let p = d.file("geom-candidates");
    Figure::new(
        "RISE candidates: excitation gain over deformation (fig:geom d)",
        "deformation D(eta', eta_j)",
        "excitation gain I(eta') - I(eta_j)",
    )
    .caption(format!("RISE seed {seed}; {conditions}"))
    .with(Series::new("accepted", acc, Style::Dots, 2))
    .with(Series::new("rejected", rej, Style::Dots, 3))
    .write(&p)
    .map_err(plot_error)?;
    d.out.push((
        p,
        "fig:geom (d): each RISE candidate's deformation and excitation gain, accepted or rejected"
            .into(),
    ));
    // The incumbent's scale over the response-matched scale σ*
    // (eq:sigmastar, = 1/Z) of bell channel k at a round.
    use crate::rise::Channel::{Patch, Tan};
    let matched = |h: &crate::rise::continuation::Round, k: crate::rise::Channel| {
        let (_, sigma) = c
            .config
            .template
            .rise
            .fixed
            .weight_and_scale(&h.incumbent, k);
        sigma * h.normalizers.z[k.index()]
    };
    // Both bell channels' series from `f` (per channel), as `style`.
    let bells = |fig: Figure,
                 f: &dyn Fn(crate::rise::Channel) -> Vec<(f64, f64)>,
                 style,
                 names: [&str; 2]| {
        fig.with(Series::new(names[0], f(Patch), style, 0))
            .with(Series::new(names[1], f(Tan), style, 1))
    };
    // fig:geom (b): that ratio per round.
    let p = d.file("geom-matched-scales");
    let fig = Figure::new(
        "Incumbent vs response-matched kernel scales (fig:geom b)",
        "RISE round",
        "incumbent scale / matched scale sigma*",
    )
    .caption(format!("RISE seed {seed}; eq:sigmastar; {conditions}"))
    .mark(1.0, "matched (1)");
    let per_round = |k| {
        r.history()
            .iter()
            .map(|h| (h.round as f64, matched(h, k)))
            .collect()
    };
    bells(
        fig,
        &per_round,
        Style::LineDots,
        ["sigma_patch", "sigma_tan"],
    )
    .write(&p)
    .map_err(plot_error)?;
    d.out.push((
        p,
        "fig:geom (b): incumbent scale over the response-matched scale per round".into(),
    ));
    // fig:geom (c): each round's mismatch ln(σ/σ*) against that
    // channel's change over the round (the candidate's mean response
    // minus the incumbent's, in unit scales b).
    let b = c.config.template.rise.unit_scales.b;
    let change = |k: crate::rise::Channel| -> Vec<(f64, f64)> {
        r.history()
            .iter()
            .filter_map(|h| {
                let cand = h.candidate_mean.as_ref()?;
                let i = k.index();
                let x = matched(h, k).ln();
                let y = (cand.y[i] - h.incumbent_mean.y[i]) / b[i];
                (x.is_finite() && y.is_finite()).then_some((x, y))
            })
            .collect()
    };
    let p = d.file("geom-mismatch-change");
    let fig = Figure::new(
        "Scale mismatch vs the channel's change over the round (fig:geom c)",
        "scale mismatch ln(sigma / sigma*)",
        "channel change (candidate - incumbent) / b",
    )
    .caption(format!(
        "RISE seed {seed}, every evaluated round; {conditions}"
    ))
    .mark(0.0, "");
    bells(
        fig,
        &change,
        Style::Dots,
        ["patch error", "tangential speed"],
    )
    .write(&p)
    .map_err(plot_error)?;
    d.out.push((p, "fig:geom (c): each round's scale mismatch of the bell channels against their change over the round".into()));
    let lines: Vec<Series> = r
        .history()
        .iter()
        .map(|h| {
            let pts = h
                .scales
                .iter()
                .filter(|s| s.channel == crate::rise::Channel::Patch)
                .map(|s| (s.sigma, s.excitation))
                .collect();
            Series::new(format!("round {}", h.round), pts, Style::LineDots, h.round)
        })
        .collect();
    // A rejected round keeps the incumbent: the next line is the
    // same, and the caption says which one hides which.
    let mut fig = Figure::new(
        "Patch-channel excitation over the admissible scales (fig:geom a)",
        "sigma_patch (m)",
        "excitation (w/Z) mean g",
    )
    .caption(format!(
        "RISE seed {seed}, at each round's incumbent; {conditions}{}",
        coinciding(&lines, "line")
    ))
    .mark(0.0, "");
    for s in lines {
        fig = fig.with(s);
    }
    let p = d.file("geom-patch-scales");
    fig.write(&p).map_err(plot_error)?;
    d.out.push((p, "fig:geom (a): patch-channel excitation over sigma_patch in {0.02, 0.06, 0.10} m, one line per round".into()));
    Ok(())
}

fn flight_figure(d: &mut Drawing, f: &FlightPaths) -> Result<(), AdaptError> {
    let (c, conditions) = (d.c, d.conditions.clone());
    let (a, b, seed) = (&f.prior, &f.adapted, f.seed);
    let p = d.file("flight");
    let final_name = format!("{} seed {seed}", f.method.label());
    crate::report::plot::top_view(
        "Straight vs adapted kick: ball paths from above (fig:flight)",
        &format!(
            "20 kicks each, matched contexts (seed {}); {conditions}{}",
            c.config.eval_seed,
            if a == b {
                // Only until a run accepts a round (`flight_run`).
                format!("\n{final_name}'s paths are drawn over the prior's (the same kicks: no run has accepted a round yet)")
            } else {
                String::new()
            }
        ),
        &[("prior", 1, &a[..]), (final_name.as_str(), 0, &b[..])],
        &p,
    )
    .map_err(plot_error)?;
    d.out.push((
        p,
        format!(
            "fig:flight: top view of 20 kicks, the prior and {} seed {seed}",
            f.method.label()
        ),
    ));
    Ok(())
}

/// Histograms of bow and heading change: the prior, then each method.
fn flight_histograms(d: &mut Drawing) -> Result<(), AdaptError> {
    let (c, dir, conditions) = (d.c, d.dir, d.conditions.clone());
    let groups =
        |f: &dyn Fn(&FlightFigures) -> f64| -> Result<Vec<(String, Vec<f64>)>, AdaptError> {
            let mut g = vec![(
                "prior".to_string(),
                read_flights(&dir.join("prior").join("eval.flights.csv"))?
                    .iter()
                    .map(f)
                    .collect(),
            )];
            for m in c.rows.iter().filter_map(|r| r.method) {
                let mut all = Vec::new();
                for s in seeds_of(c, m) {
                    all.extend(
                        read_flights(&run_dir(dir, m, s).join("eval.flights.csv"))?
                            .iter()
                            .map(f),
                    );
                }
                g.push((m.label().to_string(), all));
            }
            Ok(g)
        };
    for (name, title, what, f) in [
        (
            "bow-histogram",
            "Top-view bow of the ball's path",
            "bow (m)",
            &(|x: &FlightFigures| x.bow_m) as &dyn Fn(&FlightFigures) -> f64,
        ),
        (
            "heading-histogram",
            "Heading change of the ball's path",
            "heading change (degrees)",
            &|x: &FlightFigures| x.heading_change_deg,
        ),
    ] {
        let p = d.file(name);
        histogram_figure(
            title,
            what,
            "fraction of kicks per bin",
            format!("every evaluated kick; {conditions}"),
            &groups(f)?,
        )
        .write(&p)
        .map_err(plot_error)?;
        d.out.push((
            p,
            format!("histogram of {what} over all evaluated kicks, per method"),
        ));
    }
    Ok(())
}

/// `fig:five-outcomes`, `fig:five-paired` and `fig:concept`, from the
/// methods' and the prior's evaluated responses.
fn outcome_figures(d: &mut Drawing) -> Result<(), AdaptError> {
    use crate::report::plot::{Figure, Series, Style, histogram_series};
    let (c, dir, conditions) = (d.c, d.dir, d.conditions.clone());
    let k = EvalConstants::default();
    // Every method's per-context responses (all seeds, matched rows) and the prior's.
    let th = Thresholds::default();
    let table = |p: PathBuf| -> Result<Vec<Response>, AdaptError> {
        Ok(ResponseTable::read(&p)
            .map_err(|e| AdaptError::Config(e.to_string()))?
            .responses())
    };
    let mut by_method: Vec<(Method, Vec<Response>)> = Vec::new();
    for m in c.rows.iter().filter_map(|r| r.method) {
        by_method.push((m, table(dir.join(format!("responses-{}.csv", m.name())))?));
    }
    let n = c.config.eval_contexts;
    // fig:five-outcomes: the score and regret distributions of each method.
    for (name, title, what, f) in [
        (
            "five-outcomes-score",
            "Evaluation score per matched context (fig:five-outcomes a)",
            "evaluation score J_eval (eq:common-score)",
            &(|r: &Response| k.j_eval(r)) as &dyn Fn(&Response) -> f64,
        ),
        (
            "five-outcomes-regret",
            "Response regret per matched context (fig:five-outcomes b)",
            "response regret R (eq:regret)",
            &|r: &Response| th.regret(r),
        ),
    ] {
        let groups: Vec<(String, Vec<f64>)> = by_method
            .iter()
            .map(|(m, rs)| (m.label().to_string(), rs.iter().map(f).collect()))
            .collect();
        let p = d.file(name);
        histogram_figure(
            title,
            what,
            "fraction of contexts per bin",
            format!("all seeds' terminal policies; {conditions}"),
            &groups,
        )
        .write(&p)
        .map_err(plot_error)?;
        d.out.push((
            p,
            format!("fig:five-outcomes: {what}, distribution per method"),
        ));
    }
    // fig:five-paired: RISE against each baseline on the same (seed, context) rows.
    // A RISE-only grid (`docs/grid-kappa`) has nothing to pair: no empty charts.
    let baselines = by_method.iter().any(|(m, _)| *m != Method::Rise);
    if let Some((_, rise)) = by_method
        .iter()
        .find(|(m, _)| *m == Method::Rise)
        .filter(|_| baselines)
    {
        let others: Vec<&(Method, Vec<Response>)> = by_method
            .iter()
            .filter(|(m, _)| *m != Method::Rise)
            .collect();
        let groups: Vec<(String, Vec<f64>)> = others
            .iter()
            .map(|(m, rs)| {
                let d = matched_rows(rise, &seeds_of(c, Method::Rise), rs, &seeds_of(c, *m), n)
                    .into_iter()
                    .map(|(a, b)| k.j_eval(a) - k.j_eval(b))
                    .collect();
                (format!("RISE - {}", m.label()), d)
            })
            .collect();
        let mut fig = Figure::new(
            "Paired score differences, RISE minus each baseline (fig:five-paired a)",
            "score difference on the same context",
            "fraction of contexts per bin",
        )
        .caption(format!("matched (seed, context) rows; {conditions}"));
        for s in histogram_series(&groups, 30) {
            fig = fig.with(s);
        }
        let p = d.file("five-paired-score");
        fig.write(&p).map_err(plot_error)?;
        d.out.push((
            p,
            "fig:five-paired (a): RISE's score minus each baseline's on the same contexts".into(),
        ));
        let mut fig = Figure::new(
            "Patch-precision improvement vs sidespin change, RISE vs each baseline (fig:five-paired b)",
            "patch error, baseline - RISE (cm)",
            "sidespin, RISE - baseline (rad/s)",
        )
        .caption(format!("matched (seed, context) rows; {conditions}"))
        .mark(0.0, "");
        for (i, (m, rs)) in others.iter().enumerate() {
            let pts = matched_rows(rise, &seeds_of(c, Method::Rise), rs, &seeds_of(c, *m), n)
                .into_iter()
                .map(|(a, b)| (100.0 * (b.e_patch - a.e_patch), a.spin - b.spin))
                .collect();
            fig = fig.with(Series::new(m.label(), pts, Style::Dots, i));
        }
        let p = d.file("five-paired-patch-spin");
        fig.write(&p).map_err(plot_error)?;
        d.out.push((p, "fig:five-paired (b): per context, the patch error RISE saves against the sidespin it adds".into()));
    }
    // fig:concept: starvation and repair — the patch bell at the initial and a
    // widened scale, and where the prior's kicks fall under it.
    let prior = table(dir.join("prior").join("eval.responses.csv"))?;
    let errors: Vec<f64> = prior.iter().map(|r| 100.0 * r.e_patch).collect();
    let curve = |sigma: f64| -> Vec<(f64, f64)> {
        (0..=250)
            .map(|i| {
                let e = i as f64 * 0.1;
                (e, crate::rise::kernels::bell(e / 100.0, 0.0, sigma))
            })
            .collect()
    };
    let mut fig = Figure::new(
        "Starvation and repair: the patch kernel over the prior's kicks (fig:concept)",
        "patch error (cm)",
        "kernel value / fraction of the prior's kicks",
    )
    .caption(format!(
        "eq:bell at sigma_patch 0.02 m (initial) and 0.10 m (widened); the prior on {} contexts",
        prior.len()
    ))
    .with(Series::new(
        "bell, sigma 0.02 m",
        curve(0.02),
        Style::Line,
        0,
    ))
    .with(Series::new(
        "bell, sigma 0.10 m",
        curve(0.10),
        Style::Line,
        1,
    ));
    for mut s in histogram_series(&[("prior's patch errors".to_string(), errors)], 25) {
        s.colour = 5;
        fig = fig.with(s);
    }
    let p = d.file("concept");
    fig.write(&p).map_err(plot_error)?;
    d.out.push((p, "fig:concept: where the prior's patch errors sit under the narrow and the widened patch kernel".into()));
    Ok(())
}

/// `"RISE's κ K"`, RISE's acceptance threshold (`eq:acceptance`), followed by
/// `" (not the paper's 0.15)"` when it is not Table `tab:exp-config`'s: the
/// tables always say it, and the figures of such a grid say so too.
pub(crate) fn kappa_text(kappa: f64) -> String {
    if kappa == RiseConfig::default().kappa {
        format!("RISE's κ {kappa}")
    } else {
        format!("RISE's κ {kappa} (not the paper's 0.15)")
    }
}

/// Table `tab:matched` and Table `tab:physical-outcomes` as text, with the
/// prior as a reference row and a line on seeds and contexts.
pub fn tables(c: &Comparison) -> String {
    let w = c
        .rows
        .iter()
        .map(|r| label(r).chars().count())
        .chain([18])
        .max()
        .unwrap_or(18);
    let mut s = format!(
        "{} seed(s) × {} matched contexts per method (the paper: 5 × 4,096); actor mean; 95% bootstrap CI ({} resamples); budget {} PPO iterations per run ({} per round); contact set `{}`; {}\n\n",
        c.config.seeds.len(),
        c.config.eval_contexts,
        BootstrapConfig::default().resamples,
        c.config.template.budget_iterations,
        c.config.template.inner_iterations,
        c.config.template.contact.name(),
        kappa_text(c.config.template.rise.kappa)
    );
    if !c.missing.is_empty() {
        let runs: Vec<String> = c
            .missing
            .iter()
            .map(|(m, seed)| format!("{} seed {seed}", m.label()))
            .collect();
        s.push_str(&format!(
            "Not finished, left out of the tables: {}\n\n",
            runs.join(", ")
        ));
    }
    s.push_str(
        "Table tab:matched (fixed evaluation score eq:common-score; win: RISE over the row)\n",
    );
    s.push_str(&table_header(w, "RISE win (%)"));
    s.push('\n');
    for r in &c.rows {
        s.push_str(&table_row(label(r), &r.summary, w));
        s.push('\n');
    }
    s.push_str(&table_row("(prior, start)", &c.prior.summary, w));
    s.push_str("\n\nTable tab:physical-outcomes (means over all rows; sidespin |ω·z| (the paper's spin channel) and |ω| in rad/s, patch error cm, speeds m/s)\n");
    s.push_str(&format!(
        "{:<w$} {:>8} {:>8} {:>14} {:>17} {:>11} {:>10} {:>10} {:>12} {:>15} {:>16}\n",
        "Method",
        "Sidespin",
        "|ω|",
        "Patch error ↓",
        "Tangential speed",
        "Ball speed",
        "Alignment",
        "Bow (m)",
        "Heading (°)",
        "Air: bow (m)",
        "Air: heading (°)"
    ));
    let line = |label: &str, r: &MethodRow| {
        format!(
            "{:<w$} {:>8.3} {:>8} {:>14.3} {:>17.3} {:>11.3} {:>10.3} {:>10.3} {:>12.1} {:>15} {:>16}\n",
            label,
            r.mean.y[2],
            r.mean
                .spin_total
                .map_or("-".to_string(), |v| format!("{v:.3}")),
            100.0 * r.mean.y[0],
            r.mean.y[1],
            r.mean.y[3],
            r.mean.alignment,
            r.median_bow_m,
            r.median_heading_deg,
            r.median_carry_bow_m
                .map_or("-".to_string(), |v| format!("{v:.3}")),
            r.median_carry_heading_deg
                .map_or("-".to_string(), |v| format!("{v:.1}"))
        )
    };
    for r in &c.rows {
        s.push_str(&line(label(r), r));
    }
    s.push_str(&line("(prior, start)", &c.prior));
    s.push_str(&format!(
        "(bow and heading: medians over the kicked balls' paths to 20 m, flights, bounces and roll; air: the flight before the first landing alone, the part the paper's \"simulated flights\" name; the paper, sec:physical: bow {:.3} m, heading change {:.1}°)\n\n",
        PAPER_FLIGHT.0, PAPER_FLIGHT.1
    ));
    s.push_str(&seed_table(c, w));
    s.push_str(&ordering_table(c));
    s.push_str(&mechanism_table(c, w));
    s.push_str("\nWall-clock per run (adaptation incl. bank evaluations + terminal evaluation, `not recorded` for a cache written before its seconds were kept):\n");
    for r in &c.rows {
        for run in &r.runs {
            s.push_str(&format!(
                "  {:<w$} seed {}: {:.0} s + {}; {} rounds, {} accepted, ended: {}\n",
                label(r),
                run.seed,
                run.adapt_s,
                run.eval_s
                    .map_or("not recorded".to_string(), |e| format!("{e:.0} s")),
                run.rounds,
                run.accepted,
                run.finished
            ));
        }
    }
    s
}

/// A 30-bin histogram figure of each group, its caption followed by the
/// series drawn exactly over an earlier one (`coinciding`).
pub(crate) fn histogram_figure(
    title: &str,
    x_label: &str,
    y_label: &str,
    caption: String,
    groups: &[(String, Vec<f64>)],
) -> crate::report::plot::Figure {
    let series = crate::report::plot::histogram_series(groups, 30);
    let mut fig = crate::report::plot::Figure::new(title, x_label, y_label)
        .caption(format!("{caption}{}", coinciding(&series, "histogram")));
    for s in series {
        fig = fig.with(s);
    }
    fig
}

/// The series drawn exactly over an earlier one (the same points), as a
/// second caption line: "\nRISE is drawn over prior (the same histogram)",
/// `what` naming what a series is; empty when none coincide.
pub(crate) fn coinciding(series: &[crate::report::plot::Series], what: &str) -> String {
    let mut out = String::new();
    for (j, b) in series.iter().enumerate() {
        if let Some(a) = series[..j].iter().find(|a| a.points == b.points) {
            let sep = if out.is_empty() { "\n" } else { "; " };
            out.push_str(&format!("{sep}{} is drawn over {}", b.name, a.name));
        }
    }
    if !out.is_empty() {
        out.push_str(&format!(" (the same {what})"));
    }
    out
}
