//! `bk-train adapt`: Adapt the prior with RISE or one of its baselines (one seed) in a run folder:

use super::common::*;
use anyhow::Result;
use bk_trainer::experiment::adapt::Method;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train adapt`.
#[derive(clap::Args)]
pub struct Args {
    /// Method: rise, lp, no-ranking, no-feedback, direct (direct-final PPO) or
    /// direct-eval (PPO on the evaluation score).
    #[arg(long, value_enum, default_value_t = Method::Rise)]
    pub method: Method,
    /// Run folder.
    #[arg(long, default_value = "runs/rise")]
    pub out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub run: RunArgs,
    /// Continue the run in --out.
    #[arg(long)]
    pub resume: bool,
}

/// Runs `bk-train adapt`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        method,
        out,
        seed,
        run,
        resume,
    } = args;
    {
        let cfg = run.config(method, seed)?;
        let stop = stop_flag()?;
        let s = adapt_run(&out, &cfg, &run.prior, resume, &stop)?;
        match &s.finished {
            Some(reason) => println!(
                "finished ({reason}) after {} rounds, {} accepted; final policy {}",
                s.rounds.len(),
                s.accepted().count(),
                out.join("final.bkp").display()
            ),
            None => println!(
                "interrupted after {} rounds; --resume continues",
                s.rounds.len()
            ),
        }
        println!(
            "report: {}",
            bk_trainer::report::run_page::write(&out)?.display()
        );
    };
    Ok(())
}

/// Runs one adaptation with a progress bar; prints each round.
fn adapt_run(
    out: &std::path::Path,
    cfg: &bk_trainer::experiment::adapt::AdaptConfig,
    prior: &std::path::Path,
    resume: bool,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<bk_trainer::experiment::adapt::AdaptState> {
    use bk_trainer::experiment::adapt::{Progress, run};
    let bar = bar(cfg.budget_iterations);
    bar.suspend(|| {
        println!(
            "{} (seed {}) in {}: {} rounds of {} PPO iterations, bank {} contexts",
            cfg.method.label(),
            cfg.seed,
            out.display(),
            cfg.budget_iterations / cfg.inner_iterations,
            cfg.inner_iterations,
            cfg.bank_size
        )
    });
    let state = run(
        out,
        cfg,
        prior,
        resume,
        |p| match p {
            Progress::Iteration {
                round,
                stats,
                tally,
                used,
                ..
            } => {
                bar.set_position(used);
                let pct = |n: u64| 100.0 * n as f64 / tally.episodes.max(1) as f64;
                bar.set_message(format!(
                    "round {round}: reward {:.3}, right foot {:.0} %, falls {:.0} %, ball {:.2} m/s",
                    stats.mean_reward,
                    pct(tally.right),
                    pct(tally.falls),
                    tally.right_speed_sum / tally.right.max(1) as f64
                ));
            }
            Progress::Round(r) => bar.suspend(|| println!("{r}")),
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish_and_clear();
    Ok(state)
}
