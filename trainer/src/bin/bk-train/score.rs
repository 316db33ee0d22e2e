//! `bk-train score`: Score kick responses with the paper's fixed evaluation protocol (Table II columns).

use anyhow::Result;
use bk_trainer::evaluation::bootstrap::BootstrapConfig;
use bk_trainer::evaluation::responses::ResponseTable;
use bk_trainer::evaluation::summary::{Summary, table_header, table_row};
use bk_trainer::evaluation::{EvalConstants, Thresholds, summarize};
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train score`.
#[derive(clap::Args)]
pub struct Args {
    /// Responses to score.
    #[arg(long)]
    pub responses: PathBuf,
    /// A comparator's responses on the same (seed, context) rows: adds the win rate.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Bootstrap resamples for the 95 % interval.
    #[arg(long, default_value_t = 10_000)]
    pub resamples: usize,
    /// Bootstrap seed (same seed, same interval).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs `bk-train score`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        responses,
        against,
        json,
        resamples,
        seed,
    } = args;
    {
        anyhow::ensure!(resamples > 0, "--resamples must be at least 1");
        let bootstrap = BootstrapConfig {
            resamples,
            seed,
            ..BootstrapConfig::default()
        };
        score(&responses, against.as_deref(), json, bootstrap)?;
    };
    Ok(())
}

fn score(
    responses: &std::path::Path,
    against: Option<&std::path::Path>,
    json: bool,
    bootstrap: BootstrapConfig,
) -> Result<()> {
    let table = ResponseTable::read(responses)?;
    let mine = table.responses();
    let other = match against {
        None => None,
        Some(path) => {
            let other = ResponseTable::read(path)?;
            let pairs = table.match_with(&other)?;
            let theirs: Vec<_> = pairs.iter().map(|&j| other.rows[j].response).collect();
            Some((other, theirs))
        }
    };
    let (c, th) = (EvalConstants::default(), Thresholds::default());
    let s = summarize(
        &mine,
        other.as_ref().map(|(_, t)| t.as_slice()),
        &c,
        &th,
        &bootstrap,
    );
    if json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    let name = |p: &std::path::Path| {
        p.file_stem()
            .map_or("responses".into(), |s| s.to_string_lossy().into_owned())
    };
    // As in Table II, the win rate of the first method stands in the comparator's row.
    let mut rows = vec![(name(responses), Summary { win_pct: None, ..s })];
    if let Some((_, theirs)) = &other {
        let o = summarize(theirs, None, &c, &th, &bootstrap);
        rows.push((
            name(against.expect("comparator given")),
            Summary {
                win_pct: s.win_pct,
                ..o
            },
        ));
    }
    let width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(6).max(6);
    println!(
        "fixed evaluation score (eq:common-score), J_max = {}; {} rows; 95% bootstrap CI, {} resamples, seed {}",
        c.j_max(),
        s.n,
        bootstrap.resamples,
        bootstrap.seed
    );
    println!("{}", table_header(width, "1st win (%)"));
    for (n, r) in &rows {
        println!("{}", table_row(n, r, width));
    }
    if let Some(w) = s.win_pct {
        println!(
            "{} beats {} on {w:.2}% of matched contexts",
            rows[0].0, rows[1].0
        );
    }
    Ok(())
}
