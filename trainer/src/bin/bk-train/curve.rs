//! `bk-train curve`: Draw a prior run's training curve again from its log.csv and config.json

use anyhow::Result;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train curve`.
#[derive(clap::Args)]
pub struct Args {
    /// The run folder (`bk-train prior --out`).
    pub run: PathBuf,
    /// Figure to write (default: RUN/curve.png, or .svg with --format svg).
    #[arg(long = "output", value_name = "FILE", alias = "out")]
    pub out: Option<PathBuf>,
}

/// Runs `bk-train curve`.
pub fn run(args: Args, fmt: Format) -> Result<()> {
    let Args { run, out } = args;
    {
        let path = out.unwrap_or_else(|| run.join(format!("curve.{}", fmt.extension())));
        bk_trainer::experiment::prior::plot_curve(&run, &path)?;
        println!("curve: {}", path.display());
    };
    Ok(())
}
