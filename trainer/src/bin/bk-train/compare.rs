//! `bk-train compare`: Run the paper's comparison: RISE, the LP curriculum, RISE w/o ranking, RISE w/o

use super::common::*;
use anyhow::{Context, Result};
use bk_trainer::experiment::adapt::Method;
use bk_trainer::report::plot::Format;
use std::path::{Path, PathBuf};

/// The arguments of `bk-train compare`.
#[derive(clap::Args)]
pub struct Args {
    /// Comparison folder.
    #[arg(long, default_value = "runs/compare")]
    pub out: PathBuf,
    /// Methods, comma-separated: the paper's five (rise, lp, no-ranking,
    /// no-feedback, direct: direct-final PPO) and direct-eval (PPO on the
    /// evaluation score itself, not a method of the paper).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "rise,lp,no-ranking,no-feedback,direct,direct-eval"
    )]
    pub methods: Vec<Method>,
    /// Seeds, comma-separated (the paper: 5; the cpu preset's default: 2).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub seeds: Vec<u64>,
    #[command(flatten)]
    pub run: RunArgs,
    /// Matched evaluation contexts for the terminal policies.
    #[arg(long, default_value_t = 4096)]
    pub contexts: usize,
    /// Cluster runs: write a Slurm job-array script (DIR/compare.sbatch, one
    /// task per method × seed) and the grid's settings (--out's
    /// compare-config.json), then exit.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["task", "collect"])]
    pub emit_slurm: Option<PathBuf>,
    /// Run one task of the grid (method × seed, in the order the script
    /// lists) with --out's compare-config.json, and cache its evaluation.
    #[arg(long, value_name = "K", conflicts_with = "collect")]
    pub task: Option<usize>,
    /// Train nothing: evaluate and tabulate the runs in --out that have
    /// finished (with its compare-config.json when there is one).
    #[arg(long)]
    pub collect: bool,
    /// --emit-slurm: CPU cores per task.
    #[arg(long, default_value_t = 2)]
    pub cpus: u32,
    /// --emit-slurm: memory per task, GiB.
    #[arg(long, default_value_t = 8)]
    pub mem_gib: u32,
    /// --emit-slurm: wall-clock limit per task, hours.
    #[arg(long, default_value_t = 24)]
    pub hours: u32,
}

/// Runs `bk-train compare`.
pub fn run(args: Args, fmt: Format) -> Result<()> {
    let Args {
        out,
        methods,
        seeds,
        run,
        contexts,
        emit_slurm,
        task,
        collect,
        cpus,
        mem_gib,
        hours,
    } = args;
    {
        let grid = Grid {
            emit_slurm,
            task,
            collect,
            resources: bk_trainer::experiment::compare::slurm::SlurmResources {
                cpus,
                mem_gib,
                hours,
            },
        };
        compare_cmd(&out, &methods, &seeds, &run, contexts, &grid, fmt)?
    };
    Ok(())
}

/// How `compare` spreads its grid over a cluster (`--emit-slurm`, `--task`, `--collect`).
struct Grid {
    emit_slurm: Option<PathBuf>,
    task: Option<usize>,
    collect: bool,
    resources: bk_trainer::experiment::compare::slurm::SlurmResources,
}

fn compare_cmd(
    out: &std::path::Path,
    methods: &[bk_trainer::experiment::adapt::Method],
    seeds: &[u64],
    run: &RunArgs,
    contexts: usize,
    grid: &Grid,
    fmt: bk_trainer::report::plot::Format,
) -> Result<()> {
    use bk_trainer::experiment::compare::CompareConfig;
    use bk_trainer::experiment::compare::slurm::GridFile;
    let (methods, seeds) = (methods.to_vec(), seeds.to_vec());
    let mut cfg = CompareConfig {
        template: run.config(Method::Rise, 0)?,
        methods,
        seeds,
        eval_contexts: contexts,
        eval_seed: 2026,
    };
    let mut prior = run.prior.clone();
    // A task or a collection uses the settings the grid was started with.
    if grid.task.is_some() || grid.collect {
        match GridFile::read(out)? {
            Some(g) => {
                println!(
                    "settings from {} (the options given here are not used)",
                    out.join(GridFile::NAME).display()
                );
                (cfg, prior) = (g.config, g.prior);
            }
            None if grid.task.is_some() => anyhow::bail!(
                "--task: no {} in {}: write the grid's settings with --emit-slurm first",
                GridFile::NAME,
                out.display()
            ),
            None => {}
        }
    }
    if let Some(dir) = &grid.emit_slurm {
        return emit_slurm(out, &cfg, &prior, dir, &grid.resources);
    }
    let stop = stop_flag()?;
    if let Some(k) = grid.task {
        return one_task(out, &cfg, &prior, k, &stop);
    }
    whole_grid(out, &cfg, &prior, grid.collect, fmt, &stop)
}

/// `--emit-slurm DIR`: the grid's settings into `out` and its job-array script into `dir`.
fn emit_slurm(
    out: &std::path::Path,
    cfg: &bk_trainer::experiment::compare::CompareConfig,
    prior: &Path,
    dir: &Path,
    resources: &bk_trainer::experiment::compare::slurm::SlurmResources,
) -> Result<()> {
    use bk_trainer::experiment::compare::slurm::{GridFile, slurm_script};
    use bk_trainer::experiment::compare::tasks;
    // Paths as given: relative ones stay relative to the folder this ran
    // in (the script says to submit from there), so a grid committed from
    // a repository's root runs from any clone's root.
    GridFile {
        config: cfg.clone(),
        prior: prior.to_path_buf(),
    }
    .write(out)?;
    std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    let exe = std::env::current_exe().context("locating bk-train")?;
    let exe = std::env::current_dir()
        .ok()
        .and_then(|cwd| {
            exe.strip_prefix(&cwd)
                .ok()
                .map(|rel| Path::new(".").join(rel))
        })
        .unwrap_or(exe);
    let script = dir.join("compare.sbatch");
    std::fs::write(&script, slurm_script(out, cfg, &exe, resources, &script))
        .with_context(|| format!("writing {}", script.display()))?;
    println!(
        "{}: a job array of {} tasks ({} methods × {} seeds), {} cores, {} GiB, {} h each; settings in {}",
        script.display(),
        tasks(cfg).len(),
        cfg.methods.len(),
        cfg.seeds.len(),
        resources.cpus,
        resources.mem_gib,
        resources.hours,
        out.join(GridFile::NAME).display()
    );
    println!(
        "submit: sbatch {}; then: bk-train compare --out {} --collect",
        script.display(),
        out.display()
    );
    Ok(())
}

/// `--task K`: one run of the grid, its evaluation cached.
fn one_task(
    out: &std::path::Path,
    cfg: &bk_trainer::experiment::compare::CompareConfig,
    prior: &Path,
    k: usize,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    use bk_trainer::experiment::adapt::Progress;
    use bk_trainer::experiment::compare::{CompareProgress, run_task, tasks};
    let (budget, contexts) = (cfg.template.budget_iterations, cfg.eval_contexts);
    let (method, seed) = *tasks(cfg).get(k).with_context(|| {
        format!(
            "--task {k}: the grid has {} tasks (0 to {})",
            tasks(cfg).len(),
            tasks(cfg).len().saturating_sub(1)
        )
    })?;
    println!("task {k}: {} seed {seed}", method.label());
    let bar = bar(budget);
    let r = run_task(
        out,
        cfg,
        prior,
        k,
        |p| match p {
            CompareProgress::Run(Progress::Iteration {
                round, stats, used, ..
            }) => {
                bar.set_position(used);
                bar.set_message(format!("round {round}: reward {:.3}", stats.mean_reward));
            }
            CompareProgress::Run(Progress::Round(r)) => bar.suspend(|| println!("  {r}")),
            CompareProgress::Evaluating(..) => {
                bar.set_message(format!("evaluating on {contexts} contexts"))
            }
            CompareProgress::Start(..) => {}
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish_and_clear();
    match r {
        Some(r) => println!(
            "task {k} finished ({}): {} rounds, {} accepted; evaluation cached in {}",
            r.finished,
            r.rounds,
            r.accepted,
            bk_trainer::experiment::compare::run_dir(out, method, seed).display()
        ),
        None => println!("task {k} interrupted; run it again to continue"),
    }
    Ok(())
}

/// The whole grid here (or, with `collect`, the runs that finished):
/// tables, figures, report.
fn whole_grid(
    out: &std::path::Path,
    cfg: &bk_trainer::experiment::compare::CompareConfig,
    prior: &Path,
    collect: bool,
    fmt: bk_trainer::report::plot::Format,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    use bk_trainer::experiment::adapt::Progress;
    use bk_trainer::experiment::compare::slurm::GridFile;
    use bk_trainer::experiment::compare::{CompareProgress, Scope, compare};
    use bk_trainer::report::comparison::{figures, tables};
    let (inner, budget, bank, contexts) = (
        cfg.template.inner_iterations,
        cfg.template.budget_iterations,
        cfg.template.bank_size,
        cfg.eval_contexts,
    );
    if !collect {
        GridFile {
            config: cfg.clone(),
            prior: prior.to_path_buf(),
        }
        .write(out)?;
    }
    println!(
        "{} method(s) × {} seed(s){}, {budget} PPO iterations each in rounds of {inner}, bank {bank}, {contexts} evaluation contexts",
        cfg.methods.len(),
        cfg.seeds.len(),
        if cfg.seeds.len() < 5 {
            " (the paper: 5 seeds)"
        } else {
            ""
        }
    );
    let total = budget * (cfg.methods.len() * cfg.seeds.len()) as u64;
    let bar = bar(total);
    let mut done_runs = 0u64;
    let scope = if collect { Scope::Collect } else { Scope::All };
    let result = compare(
        out,
        cfg,
        prior,
        scope,
        |p| match p {
            CompareProgress::Start(m, s) => {
                bar.set_position(done_runs * budget);
                done_runs += 1;
                bar.suspend(|| println!("{} seed {s}", m.label()));
            }
            CompareProgress::Evaluating(m, s) => bar.set_message(format!(
                "evaluating {} seed {s} on {contexts} contexts",
                m.label()
            )),
            CompareProgress::Run(Progress::Iteration {
                round, stats, used, ..
            }) => {
                bar.set_position((done_runs - 1) * budget + used);
                bar.set_message(format!("round {round}: reward {:.3}", stats.mean_reward));
            }
            CompareProgress::Run(Progress::Round(r)) => bar.suspend(|| println!("  {r}")),
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish_and_clear();
    let Some(c) = result else {
        println!("interrupted; run the same command again to continue");
        return Ok(());
    };
    let text = tables(&c);
    print!("{text}");
    std::fs::write(out.join("tables.txt"), &text)
        .with_context(|| format!("writing {}", out.join("tables.txt").display()))?;
    let flights = bk_trainer::experiment::compare::flight_paths(out, &c)?;
    for (p, what) in figures(out, &c, flights.as_ref(), fmt)? {
        println!("{}: {what}", p.display());
    }
    println!(
        "{}: both tables as JSON; responses-<method>.csv: every (seed, context) row for `bk-train score`",
        out.join("comparison.json").display()
    );
    println!(
        "report: {}",
        bk_trainer::report::run_page::write(out)?.display()
    );
    Ok(())
}
