//! `bk-runtime`: the on-robot control loop.
use anyhow::{Context, Result};
use clap::Parser;
use std::path::PathBuf;

/// Counts the control thread's allocations inside ticks (the stop line's
/// `tick_allocations`; the tests prove 0, this measures a real run).
#[global_allocator]
static ALLOC: bk_runtime::alloc_watch::WatchingAlloc = bk_runtime::alloc_watch::WatchingAlloc;

/// Banana Kick runtime: 200 Hz PD / 50 Hz frozen policy over iceoryx2, with a safety layer.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration (TOML, see firmware-config/configs/).
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
    config: PathBuf,
    /// Policy file, instead of the configuration's `policy.path`.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Verify the configuration and the policy, print the plan, and exit.
    #[arg(long)]
    dry_run: bool,
    /// Stop after this many ticks (tests, measurements).
    #[arg(long)]
    max_ticks: Option<u64>,
    /// Keep the simulator's time, in lock-step with `bk-sim --lockstep`
    /// (deterministic, as fast as both can go).
    #[arg(long)]
    lockstep: bool,
    /// Log filter (tracing `EnvFilter` syntax), e.g. `info` or `bk_runtime=debug`.
    #[arg(long, default_value = "info")]
    log: String,
    /// Print every fault flag (bit, name, meaning) and exit; with a value
    /// (e.g. `0x48`), name the faults set in it.
    #[arg(long, value_name = "FLAGS", num_args = 0..=1, default_missing_value = "all")]
    explain_faults: Option<String>,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    if let Some(v) = &cli.explain_faults {
        return explain_faults(v, &cli.config);
    }
    bk_cli::log_to_stderr(&cli.log).context("--log")?;
    let prepared = bk_runtime::run::prepare(&cli.config, cli.policy.as_deref())
        .context("refusing to start")?;
    if cli.dry_run {
        print!("{}", bk_runtime::run::plan(&prepared));
        println!("dry run: configuration and policy verified; not starting");
        return Ok(());
    }
    let stop = bk_cli::stop_on_signals().context("installing the signal handler")?;
    let clock = if cli.lockstep {
        bk_runtime::run::LiveClock::Lockstep
    } else {
        bk_runtime::run::LiveClock::Monotonic
    };
    let report = bk_runtime::run::run_live_with(prepared, stop, cli.max_ticks, clock)?;
    println!(
        "stopped after {} ticks in {:?} ({} overruns; faults {:#x}: {}{}); wake latency {}; tick work {}; {} allocations in ticks; low states refused: {}",
        report.ticks,
        report.final_mode,
        report.overruns,
        report.faults,
        bk_shared::ipc::fault::Words::described(report.faults),
        if report.trip.is_some() {
            format!("; damped by {}", report.trip)
        } else {
            String::new()
        },
        report.wake_latency.summary(),
        report.tick_work.summary(),
        bk_runtime::alloc_watch::tick_allocations(),
        {
            let r = report.rejected;
            format!(
                "{} ({} duplicated, {} reordered, {} backwards in time, {} leaps ahead)",
                r.total(),
                r.duplicated,
                r.reordered,
                r.time_backwards,
                r.time_leaps
            )
        }
    );
    Ok(())
}

/// `--explain-faults [FLAGS]`: every fault (or those set in FLAGS) in words,
/// each with the limit the configuration sets for it, when there is one.
fn explain_faults(v: &str, config: &std::path::Path) -> Result<()> {
    use bk_shared::ipc::fault;
    let flags = if v == "all" {
        u32::MAX
    } else {
        let hex = v.trim_start_matches("0x").trim_start_matches("0X");
        let flags = u32::from_str_radix(hex, if hex.len() < v.len() { 16 } else { 10 })
            .with_context(|| {
                format!("--explain-faults {v:?}: expected a number such as 0x48 or 72")
            })?;
        println!("{flags:#x}: {}", fault::Words::names(flags));
        flags
    };
    // The limits come from the configuration when there is one (a missing
    // default is no error: the meanings alone are still worth printing).
    let cfg = if config.exists() {
        Some(bk_firmware_config::DeploymentConfig::load(config)?)
    } else {
        println!(
            "(no configuration at {}: limits not shown)",
            config.display()
        );
        None
    };
    for (bit, name, what) in fault::ALL.into_iter().filter(|(b, _, _)| flags & b != 0) {
        println!("{bit:#06x}  {name:<17} {what}");
        if let Some(limit) = cfg
            .as_ref()
            .and_then(|c| bk_runtime::controller::configured_limit(c, bit))
        {
            println!("        limit: {limit}");
        }
    }
    if cfg.is_some() {
        println!("limits from {}", config.display());
    }
    Ok(())
}
