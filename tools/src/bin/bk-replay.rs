//! `bk-replay`: a recording through the runtime's own control loop, every
//! command compared with the recorded one.
use anyhow::{Context, Result, bail};
use bk_runtime::Controller;
use clap::Parser;
use std::path::PathBuf;

/// Replays a recording (one or more MCAP files of one run, in order) through the
/// runtime's control loop with the run's configuration and policy, and compares
/// every command with the recorded one: bit-exact unless --tolerance is given.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// The recording's files, in order.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The configuration the runtime ran with. Every binary defaults to the robot's
    /// `g1.toml`, so bare ones pair up; `g1-sim.toml` holds the simulation's
    /// settings (auto start, looser timeouts, its own services).
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
    config: PathBuf,
    /// The policy the runtime ran with (default: the configuration's).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Largest float difference accepted (0: bit-exact).
    #[arg(long, default_value_t = 0.0)]
    tolerance: f32,
    /// Hardware in the loop: feed the recorded inputs at the recorded timing into
    /// a bk-runtime started (after this) with the same configuration and policy,
    /// check its commands against a replay of its own ticks (exact) and report
    /// how far they are from the recorded ones.
    #[arg(long)]
    hil: bool,
    /// Seconds to wait for the runtime in --hil mode.
    #[arg(long, default_value_t = 30.0)]
    wait_s: f64,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    let recording = bk_tools::log::read(&cli.files)?;
    if let Some(cut) = &recording.cut {
        eprintln!("bk-replay: {cut}");
        eprintln!(
            "bk-replay: replaying the readable prefix: {} tick records, {} commands, up to log time {} ns",
            recording.records.len(),
            recording.commands.len(),
            cut.last_log_time_ns
        );
    }
    if cli.hil {
        let prepared = bk_runtime::run::prepare(&cli.config, cli.policy.as_deref())
            .context("loading the run's configuration and policy")?;
        let controller = Controller::new(prepared.controller, prepared.policy);
        let stop = bk_cli::stop_on_signals().context("signal handler")?;
        let tick_record = prepared.config.services.tick_record.clone();
        let r = bk_tools::hil::run(
            &prepared.config.services,
            &recording,
            controller,
            std::time::Duration::from_secs_f64(cli.wait_s),
            &stop,
            || eprintln!("{} {tick_record} …", bk_tools::hil::HIL_READY_LINE),
        )?;
        println!(
            "HIL: fed {} recorded ticks; the runtime ran {} ticks; its commands against a replay of its own ticks: {} of {} identical (bit-exact){}",
            r.fed,
            r.runtime_ticks,
            r.self_check.matched,
            r.self_check.compared,
            r.self_check
                .first_divergence
                .as_ref()
                .map_or(String::new(), |d| format!(", first divergence: {d}"))
        );
        println!(
            "HIL: against the recording (aligned at the first low state): {} commands compared, {} identical, largest difference {:e}",
            r.compared, r.identical, r.max_abs_diff
        );
        if !r.self_check.is_exact() {
            bail!("the runtime's commands differ from a replay of its own ticks");
        }
        return Ok(());
    }
    let report = bk_tools::log::replay(
        &cli.config,
        cli.policy.as_deref(),
        &recording,
        cli.tolerance,
    )
    .context("replaying with the run's configuration and policy")?;
    println!(
        "replayed {} ticks: {} commands compared, {} identical{}; largest difference {:e}",
        report.ticks,
        report.compared,
        report.matched,
        if cli.tolerance == 0.0 {
            " (bit-exact)"
        } else {
            ""
        },
        report.max_abs_diff
    );
    if let Some((tick, rec, got)) = report.schedule_divergence {
        bail!("schedule diverged at tick {tick}: deadline recorded {rec} ns, replayed {got} ns");
    }
    if let Some(d) = report.first_divergence {
        bail!("first divergence: {d}");
    }
    Ok(())
}
