//! `bk-train report`: Write RUN/report.html: a prior, adaptation or comparison run's settings,

use anyhow::Result;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train report`.
#[derive(clap::Args)]
pub struct Args {
    /// The run folder.
    pub run: PathBuf,
}

/// Runs `bk-train report`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args { run } = args;
    {
        println!(
            "report: {}",
            bk_trainer::report::run_page::write(&run)?.display()
        );
    };
    Ok(())
}
