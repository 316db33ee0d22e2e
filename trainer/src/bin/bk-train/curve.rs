//! `bk-train curve`: Draw a run's curve again from its folder: a prior run's
//! training curve (log.csv, config.json), or an adaptation run's frontier
//! advance against its prior over the iterations spent (state.json).

use anyhow::{Context, Result};
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train curve`.
#[derive(clap::Args)]
pub struct Args {
    /// The run folder: `bk-train prior --out` (the training curve) or
    /// `bk-train adapt --out` (Δ against iterations: run `adapt --method
    /// direct --eta0 η′ --inner K` to trace one candidate every K iterations).
    pub run: PathBuf,
    /// Figure to write (default: RUN/curve.png, or RUN/advance.png for an
    /// adaptation run; .svg with --format svg).
    #[arg(long = "output", value_name = "FILE", alias = "out")]
    pub out: Option<PathBuf>,
}

/// Runs `bk-train curve`.
pub fn run(args: Args, fmt: Format) -> Result<()> {
    let Args { run, out } = args;
    if run.join("state.json").exists() || run.join("state.json.gz").exists() {
        use bk_trainer::experiment::advance::{advance_curve, advance_table, plot_advance};
        let state = bk_trainer::experiment::adapt::load_state(&run)?;
        let points = advance_curve(&state);
        print!("{}", advance_table(&state, &points));
        let path = out.unwrap_or_else(|| run.join(format!("advance.{}", fmt.extension())));
        let c = &state.config;
        let caption = format!(
            "{}: {}, seed {}, {} iterations a round, bank {} contexts; each round against the prior's bank means",
            bk_trainer::report::plot::shown(&run),
            c.method.name(),
            c.seed,
            c.inner_iterations,
            c.bank_size
        );
        plot_advance(&state, &points, &caption, &path)
            .with_context(|| format!("drawing {}", path.display()))?;
        println!("advance: {}", path.display());
        return Ok(());
    }
    let path = out.unwrap_or_else(|| run.join(format!("curve.{}", fmt.extension())));
    bk_trainer::experiment::prior::plot_curve(&run, &path)?;
    println!("curve: {}", path.display());
    Ok(())
}
