//! `bk-g1-bridge`: the runtime's iceoryx2 services ↔ the G1's DDS topics.
use anyhow::{Context, Result};
use bk_g1_bridge::process::{Overrides, bridge_config, plan, run};
use clap::Parser;
use std::path::PathBuf;

/// Bridge between bk-runtime (iceoryx2) and the Unitree G1 (DDS: rt/lowstate in,
/// rt/lowcmd out). Checks every LowState_'s CRC, maps the 29 motor slots to the
/// policy's 23 joints, turns the remote's buttons into operator commands, sends
/// the runtime's commands at the configured rate and damps by itself when the
/// runtime goes silent. Prints a JSON report on SIGINT/SIGTERM.
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// Deployment configuration (its [services] and [g1_bridge] sections).
    #[arg(long, default_value = "firmware-config/configs/g1.toml")]
    config: PathBuf,
    /// Network interface towards the robot (overrides g1_bridge.interface;
    /// "" for every interface).
    #[arg(long)]
    interface: Option<String>,
    /// DDS domain (overrides g1_bridge.domain; 0 on the robot).
    #[arg(long)]
    domain: Option<u32>,
    /// Accept rt/lowstate only from the participant advertising this IP
    /// address (overrides g1_bridge.robot_address; "" for the first heard).
    #[arg(long)]
    robot_address: Option<String>,
    /// Log filter (tracing `EnvFilter` syntax). rustdds' own messages are off by
    /// default (it reports its socket teardown at exit as errors); add
    /// `rustdds=info` to see them.
    #[arg(long, default_value = "info,rustdds=off")]
    log: String,
    /// Before bridging, release the robot's own motion controller over DDS
    /// (Unitree's MotionSwitcher: CheckMode, ReleaseMode until no mode is
    /// active) instead of the remote's L2+R2. Exits with an error, sending
    /// nothing, if the service does not answer or the mode stays active.
    #[arg(long)]
    release_motion_control: bool,
    /// Check the configuration and print what the bridge would do (its DDS
    /// side, services, rates, timeouts and real-time settings), then exit
    /// without opening anything.
    #[arg(long)]
    dry_run: bool,
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    bk_cli::log_to_stderr(&cli.log).context("--log")?;
    let config = bk_firmware_config::DeploymentConfig::load(&cli.config)?;
    let b = bridge_config(
        &config,
        &Overrides {
            domain: cli.domain,
            interface: cli.interface,
            robot_address: cli.robot_address,
        },
    )?;
    if cli.dry_run {
        print!("{}", plan(&config, &b));
        println!("dry run: configuration verified; not starting");
        return Ok(());
    }
    // The handlers first: a SIGINT or SIGTERM at any moment from here on is a
    // clean stop (one that came during the release, before them, was lost
    // where the parent had SIGINT ignored, as a shell's background job does).
    let stop = bk_cli::stop_on_signals().context("signal handler")?;
    if cli.release_motion_control {
        use bk_g1_bridge::motion_switcher::MotionSwitcher;
        let dp = bk_g1_bridge::dds::participant(b.domain, b.interface.as_deref())?;
        let mut ms = MotionSwitcher::new(&dp, std::time::Duration::from_secs(5))?;
        let was = ms
            .release(std::time::Duration::from_secs(1), 5)
            .context("releasing the robot's motion control")?;
        if was.is_empty() {
            tracing::info!("motion control: no mode was active");
        } else {
            tracing::info!("motion control released (was {was:?})");
        }
    }
    for line in plan(&config, &b).lines() {
        tracing::info!("{line}");
    }
    let report = run(&config, &b, &stop)?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
