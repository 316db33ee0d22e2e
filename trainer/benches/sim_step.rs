//! Bench: µs per physics step of one G1 world (rapier multibody, 24 links,
//! PD motors, box soles on a ground plane), one thread, release.
//! Then policy steps per second of a batch of kick environments on 1 and 2
//! threads (rayon).
//! `cargo bench -p bk-trainer --bench sim_step [-- --iterations N]`;
//! `-- --vs-mujoco MJCF`: the same standing G1 in rapier and MuJoCo, side by side.

use bk_trainer::model::Model;
use bk_trainer::motion::Motion;
use bk_trainer::sim::{BallSetup, Context, G1World, KickEnv, KickTask, WorldConfig, step_all};
use std::sync::Arc;
use std::time::Instant;

/// `--vs-mujoco MJCF`: the standing scenario in rapier and in MuJoCo (the same
/// robot, drivers' PD, 5 ms step), µs per physics step side by side.
fn vs_mujoco(mjcf: &str) {
    use bk_trainer::sim::mujoco::{Trajectory, run_mujoco, run_rapier, standing, tilt};
    if !std::path::Path::new(mjcf).is_file() {
        eprintln!(
            "--vs-mujoco: no MJCF file at {mjcf} (a relative path is taken from the trainer's folder, where cargo runs benches)"
        );
        std::process::exit(2);
    }
    let ticks = 2000;
    let ours = run_rapier(&standing(ticks, 0.005));
    let scenarios = [standing(ticks, 0.005), standing(ticks, 0.001)];
    let theirs = match run_mujoco(&scenarios, std::path::Path::new(mjcf)) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("MuJoCo: {e}");
            std::process::exit(1);
        }
    };
    let end = |t: &Trajectory| {
        let h = t.base_position[t.base_position.len() - 1][2];
        (h, tilt(&t.base_quat[t.base_quat.len() - 1]))
    };
    let (h, a) = end(&ours);
    let o = ours.step_us.unwrap_or(f64::NAN);
    println!(
        "physics, standing G1, standing gains, {ticks} ticks of 5 ms: {} one 5 ms step p50 {o:.1} us (after: pelvis {h:.3} m, tilt {a:.3} rad)",
        ours.engine
    );
    for (s, t) in scenarios.iter().zip(&theirs) {
        let per_tick = (s.tick_dt / s.physics_dt).round();
        let bare = t.engine_step_us.unwrap_or(f64::NAN);
        let (h, a) = end(t);
        println!(
            "  {} step {:.0} ms: mj_step p50 {bare:.1} us, with the drivers' PD (numpy) {:.1} us; per 5 ms simulated {:.1} us (after: pelvis {h:.3} m, tilt {a:.3} rad); rapier / MuJoCo per 5 ms simulated: {:.2}",
            t.engine,
            s.physics_dt * 1e3,
            t.step_us.unwrap_or(f64::NAN),
            bare * per_tick,
            o / (bare * per_tick)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--vs-mujoco") {
        match args.get(i + 1) {
            Some(mjcf) => return vs_mujoco(mjcf),
            None => {
                eprintln!("--vs-mujoco needs the MJCF path");
                std::process::exit(2);
            }
        }
    }
    let model = Model::builtin_g1();
    for iters in [4usize, 2, 1] {
        let cfg = WorldConfig {
            solver_iterations: iters,
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        for _ in 0..100 {
            w.step();
        }
        let n: usize = args
            .iter()
            .position(|a| a == "--iterations")
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(2000);
        let mut t = Vec::with_capacity(n);
        for _ in 0..n {
            let s = Instant::now();
            w.step();
            t.push(s.elapsed().as_secs_f64() * 1e6);
        }
        t.sort_by(f64::total_cmp);
        let mean = t.iter().sum::<f64>() / n as f64;
        let h = bk_trainer::sim::world::base_height_and_tilt(&w.base_pose());
        println!(
            "G1 world, {iters} solver iterations: mean {mean:.0} us/step, p50 {:.0}, p99 {:.0} ({n} steps); pelvis height {:.3} m, tilt {:.3} rad",
            t[n / 2],
            t[n * 99 / 100],
            h.0,
            h.1
        );
    }

    // Batched kick environments (4 physics steps per policy step).
    let task = Arc::new(KickTask::new(
        model.clone(),
        WorldConfig {
            solver_iterations: 1,
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        },
        BallSetup::default(),
        &Motion::synthetic_swing(),
        0.5,
        0.3,
    ));
    let contexts = Context::bank(32, 1, 0.05);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (steps, secs) = pool.install(|| {
            let mut envs: Vec<KickEnv> = contexts
                .iter()
                .map(|c| KickEnv::reset(task.clone(), *c))
                .collect();
            let actions = vec![[0.0f32; 23]; envs.len()];
            let s = Instant::now();
            let mut steps = 0usize;
            for _ in 0..(task.window.1 - task.window.0) {
                let live = envs.iter().filter(|e| e.done.is_none()).count();
                step_all(&mut envs, &actions);
                steps += live;
            }
            (steps, s.elapsed().as_secs_f64())
        });
        println!(
            "{} kick envs, 1 solver iteration, {threads} thread(s): {:.0} policy steps/s ({steps} steps in {:.2} s)",
            contexts.len(),
            steps as f64 / secs,
            secs
        );
    }
}
