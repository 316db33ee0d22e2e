//! `bk-fuzz`: hostile input for every reader of outside files and frames.
use anyhow::{Context, Result, bail};
use bk_tests::fuzz::{self, CountingAlloc, Shape};
use clap::Parser;
use std::path::PathBuf;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// Fuzzes the readers of outside input (policy file, PPO checkpoint,
/// deployment TOML, MCAP recording, responses and motion CSVs, URDF, the G1's
/// DDS frames) with seeded mutations of the committed corpus
/// (tests/fuzz/corpus): no panic, no hang, no unbounded allocation, every
/// rejection naming the file. Deterministic: a finding is reproduced from
/// --target, --seed and its iteration.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Targets, comma-separated (default: all): policy, policy-body, checkpoint, config,
    /// recording, recover, responses, motion, urdf, lowstate, lowstate-crc, lowcmd.
    #[arg(long, value_delimiter = ',')]
    target: Vec<String>,
    /// Inputs per target.
    #[arg(long, default_value_t = 1_000_000)]
    iterations: u64,
    /// Seed of the mutations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write iteration N's input of the (one) target to OUT, then exit.
    #[arg(long, num_args = 2, value_names = ["N", "OUT"])]
    reproduce: Option<Vec<String>>,
    /// List the targets and their corpus, then exit.
    #[arg(long)]
    list: bool,
    /// Write the seed corpus (made by the project's own writers) into DIR
    /// (tests/fuzz/corpus), then exit.
    #[arg(long)]
    write_corpus: Option<PathBuf>,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    let all = fuzz::targets();
    let chosen: Vec<&fuzz::Target> = if cli.target.is_empty() {
        all.iter().collect()
    } else {
        cli.target
            .iter()
            .map(|n| {
                all.iter().find(|t| t.name == n).with_context(|| {
                    let names: Vec<&str> = all.iter().map(|t| t.name).collect();
                    format!("--target {n}: expected one of {}", names.join(", "))
                })
            })
            .collect::<Result<_>>()?
    };
    if let Some(dir) = &cli.write_corpus {
        for p in
            fuzz::write_seed_corpus(dir).with_context(|| format!("writing {}", dir.display()))?
        {
            println!("{}", p.display());
        }
        return Ok(());
    }
    if cli.list {
        for t in &chosen {
            let c = fuzz::corpus(t.name);
            println!("{:<10} {:<48} {} seed file(s)", t.name, t.what, c.len());
            for (p, b) in c {
                println!("           {} ({} bytes)", p.display(), b.len());
            }
        }
        return Ok(());
    }
    if let Some(r) = &cli.reproduce {
        let [n, out] = r.as_slice() else {
            unreachable!("two values")
        };
        let [t] = chosen.as_slice() else {
            bail!("--reproduce needs exactly one --target");
        };
        let n: u64 = n
            .parse()
            .with_context(|| format!("--reproduce {n}: not an iteration"))?;
        let seeds: Vec<Vec<u8>> = fuzz::corpus(t.name).into_iter().map(|(_, b)| b).collect();
        anyhow::ensure!(!seeds.is_empty(), "{}: no seed files", t.name);
        let mut input = fuzz::input(t.shape, &seeds, cli.seed, n);
        (t.fixup)(&mut input);
        std::fs::write(out, &input).with_context(|| format!("writing {out}"))?;
        println!(
            "{out}: iteration {n} of {} under seed {} ({} bytes)",
            t.name,
            cli.seed,
            input.len()
        );
        return Ok(());
    }
    let mut findings = 0;
    for t in chosen {
        let seeds: Vec<Vec<u8>> = fuzz::corpus(t.name).into_iter().map(|(_, b)| b).collect();
        if seeds.is_empty() {
            println!(
                "{}: no seed files (for urdf: the project data folder ../shared)",
                t.name
            );
            continue;
        }
        let bar = indicatif::ProgressBar::new(cli.iterations).with_message(t.name);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg:>10} {bar:40} {pos}/{len} {per_sec} eta {eta}",
            )
            .expect("a valid template"),
        );
        let c = fuzz::campaign(
            t,
            &seeds,
            cli.seed,
            0,
            cli.iterations,
            Some(fuzz::SLOW),
            |done| bar.set_position(done),
        );
        bar.finish_and_clear();
        let shape = if t.shape == Shape::Text {
            "text"
        } else {
            "binary"
        };
        println!(
            "{:<10} {} executions in {:.1} s ({:.0}/s), {} accepted, {} rejected, slowest {:.2} ms, largest transient allocation {:.1} MiB, {} findings ({shape}, {} seed files)",
            t.name,
            c.executions,
            c.elapsed.as_secs_f64(),
            c.executions as f64 / c.elapsed.as_secs_f64(),
            c.accepted,
            c.rejected,
            c.slowest.as_secs_f64() * 1e3,
            c.peak_bytes as f64 / (1 << 20) as f64,
            c.findings.len(),
            seeds.len()
        );
        for f in c.findings.iter().take(20) {
            println!("  {f}");
        }
        findings += c.findings.len();
    }
    if findings > 0 {
        bail!("{findings} findings");
    }
    Ok(())
}
