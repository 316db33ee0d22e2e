//! Bench: PPO throughput on the prior's task (`bk-train prior`'s settings,
//! the `cpu` preset with 256 environments × 48 steps), collection and update
//! reported separately in samples per second, on both cores.
//!
//! `cargo bench -p bk-trainer --bench ppo [-- --iterations N]` (default 3).

use bk_shared::action::ACTION_DIM;
use bk_shared::observation::OBS_DIM;
use bk_trainer::learning::imitation::{ImitationEnv, default_task};
use bk_trainer::learning::ppo::{Ppo, PpoConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let iterations: usize = args
        .iter()
        .position(|a| a == "--iterations")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let config = PpoConfig {
        num_envs: 256,
        steps_per_env: 48,
        minibatches: 2,
        ..PpoConfig::cpu()
    };
    let samples = (config.num_envs * config.steps_per_env) as f64;
    let epochs = config.epochs as f64;
    let mut env = ImitationEnv::new(default_task(), config.num_envs, 1, 0.05);
    let mut ppo = Ppo::new(config, OBS_DIM, ACTION_DIM);
    let (mut collect, mut update) = (0.0, 0.0);
    for _ in 0..iterations {
        let s = ppo.iterate(&mut env);
        collect += s.collect_s;
        update += s.update_s;
    }
    let n = iterations as f64;
    println!(
        "PPO on the prior's task, 256 envs x 48 steps, {} threads, {iterations} iterations: collection {:.0} samples/s ({:.2} s per iteration), update {:.0} samples/s over {epochs} epochs ({:.2} s per iteration)",
        rayon::current_num_threads(),
        samples * n / collect,
        collect / n,
        samples * n / update,
        update / n
    );
}
