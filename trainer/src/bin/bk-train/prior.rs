//! `bk-train prior`: Train the ordinary-kick prior (PPO on the imitation task) in a run folder:

use super::common::*;
use anyhow::Result;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train prior`.
#[derive(clap::Args)]
pub struct Args {
    /// Run folder.
    #[arg(long, default_value = "runs/prior")]
    pub out: PathBuf,
    /// Settings: `cpu` (64 envs × 24 steps, for 2 cores) or `paper` (4,096 × 24).
    #[arg(long, value_enum, default_value_t = Preset::Cpu)]
    pub preset: Preset,
    /// The reference motion to imitate: a G1 kick reference (`*.robot.csv`,
    /// as `bk-train retarget --output` writes it); default: the embedded
    /// `kick_level2` (data/motions/g1_kick/kick_level2.robot.csv).
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// Iterations to reach.
    #[arg(long, default_value_t = 3000)]
    pub iterations: u64,
    /// Checkpoint every this many iterations.
    #[arg(long, default_value_t = 25)]
    pub checkpoint_every: u64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Continue the run in --out from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Start a new run from this PPO checkpoint's networks, normaliser and
    /// optimiser state (fine-tuning an earlier prior) instead of from scratch.
    #[arg(
        long = "checkpoint",
        value_name = "FILE",
        alias = "init",
        conflicts_with = "resume"
    )]
    pub init: Option<PathBuf>,
    /// With --checkpoint: set the policy's action std (exploration noise, every
    /// joint) to this instead of the checkpoint's; a smaller one trains
    /// the mean action the runtime runs more directly.
    #[arg(long, requires = "init")]
    pub init_action_std: Option<f32>,
    /// Domain randomisation: `on`, `off`, or a JSON file of ranges (the
    /// `randomisation` object of a run's config.json).
    #[arg(long, default_value = "on", value_parser = parse_randomisation)]
    pub randomisation: RandomisationSource,
    /// Parallel environments (the preset's by default: 64 for `cpu`).
    #[arg(long)]
    pub envs: Option<usize>,
    /// Entropy bonus coefficient (the preset's by default: 0.01); lower
    /// lets the action noise shrink when fine-tuning. Give it again with
    /// --resume (the run's settings must match).
    #[arg(long)]
    pub entropy_coef: Option<f32>,
    /// The KL divergence per update the adaptive learning rate aims at (the
    /// preset's by default: 0.01, rsl_rl's); larger lets each update move the
    /// policy further when fine-tuning. Give it again with --resume.
    #[arg(long)]
    pub desired_kl: Option<f32>,
    /// Steps each environment collects per iteration (the preset's by
    /// default: 24); with --envs, the batch size.
    #[arg(long)]
    pub steps_per_env: Option<usize>,
    /// Minibatches per epoch (the preset's by default: 4); fewer gives
    /// larger, less noisy minibatches.
    #[arg(long)]
    pub minibatches: Option<usize>,
    /// The reward's weights and scales: a JSON file of the fields to change
    /// (the `weights` object of a run's config.json; the others keep their
    /// defaults). Give it again with --resume.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    #[command(flatten)]
    pub contact: bk_trainer::ball::calibration::ContactArg,
    #[command(flatten)]
    pub feet: bk_trainer::motion::planting::FeetArg,
}

/// `--preset`: the PPO settings a run starts from.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Preset {
    /// 64 environments × 24 steps (2 cores).
    Cpu,
    /// 4,096 environments × 24 steps (the paper's).
    Paper,
}

/// Runs `bk-train prior`.
pub fn run(args: Args, fmt: Format) -> Result<()> {
    let Args {
        out,
        preset,
        reference,
        iterations,
        checkpoint_every,
        seed,
        resume,
        init,
        init_action_std,
        randomisation: r,
        envs,
        entropy_coef,
        desired_kl,
        steps_per_env,
        minibatches,
        weights,
        contact,
        feet,
    } = args;
    let (out, weights, contact, feet) = (out.as_path(), weights.as_deref(), contact.set, feet.set);
    use bk_trainer::experiment::prior::{PriorConfig, train};
    use bk_trainer::learning::ppo::PpoConfig;
    let ppo = match preset {
        Preset::Cpu => PpoConfig::cpu(),
        Preset::Paper => PpoConfig::paper(),
    };
    anyhow::ensure!(
        checkpoint_every > 0,
        "--checkpoint-every must be at least 1"
    );
    anyhow::ensure!(envs != Some(0), "--envs must be at least 1");
    let num_envs = envs.unwrap_or(ppo.num_envs);
    let entropy_coef = entropy_coef.unwrap_or(ppo.entropy_coef);
    anyhow::ensure!(
        entropy_coef.is_finite() && entropy_coef >= 0.0,
        "--entropy-coef {entropy_coef}: expected a finite value ≥ 0"
    );
    let desired_kl = desired_kl.unwrap_or(ppo.desired_kl);
    anyhow::ensure!(
        desired_kl.is_finite() && desired_kl > 0.0,
        "--desired-kl {desired_kl}: expected a finite value > 0"
    );
    if let Some(std) = init_action_std {
        anyhow::ensure!(
            std.is_finite() && std > 0.0,
            "--init-action-std {std}: expected a finite value > 0"
        );
    }
    let steps_per_env = steps_per_env.unwrap_or(ppo.steps_per_env);
    let minibatches = minibatches.unwrap_or(ppo.minibatches);
    anyhow::ensure!(steps_per_env > 0, "--steps-per-env must be at least 1");
    anyhow::ensure!(
        minibatches > 0 && minibatches <= num_envs * steps_per_env,
        "--minibatches {minibatches}: expected 1 ..= {} (environments × steps)",
        num_envs * steps_per_env
    );
    let cfg = PriorConfig {
        ppo: PpoConfig {
            seed,
            num_envs,
            entropy_coef,
            desired_kl,
            steps_per_env,
            minibatches,
            ..ppo
        },
        iterations,
        checkpoint_every,
        context_range: 0.05,
        randomisation: r.load()?,
        init: init.map(|p| p.display().to_string()),
        init_action_std,
        weights: match weights {
            Some(path) => imitation_weights(path)?,
            None => Default::default(),
        },
        contact,
        reference: reference.map(|p| p.display().to_string()),
        feet,
    };
    let stop = stop_flag()?;
    let bar = bar(iterations);
    let samples = (cfg.ppo.num_envs * cfg.ppo.steps_per_env) as f64;
    let ppo = train(
        out,
        &cfg,
        resume,
        |s, t| {
            bar.set_position(s.iteration);
            let pct = |n: u64| 100.0 * n as f64 / t.episodes.max(1) as f64;
            bar.set_message(format!(
                "reward {:.3}, episode {:.1} steps, right foot {:.0} %, falls {:.0} %, KL {:.4}, {:.0} samples/s",
                s.mean_reward,
                s.mean_episode_length,
                pct(t.right),
                pct(t.falls),
                s.kl,
                samples / (s.collect_s + s.update_s)
            ));
        },
        || stop.load(std::sync::atomic::Ordering::Relaxed),
    )?;
    bar.finish();
    let png = out.join(format!("curve.{}", fmt.extension()));
    bk_trainer::experiment::prior::plot_curve(out, &png)?;
    let report = bk_trainer::report::run_page::write(out)?;
    use bk_trainer::experiment::prior::CURVE_WINDOW;
    println!(
        "{} iterations; checkpoint {}; curve {} (per {CURVE_WINDOW} iterations: mean reward, right-foot-first %, fall % of the episodes that ended); report {}",
        ppo.iteration,
        out.join("checkpoint.bkppo").display(),
        png.display(),
        report.display()
    );
    Ok(())
}
