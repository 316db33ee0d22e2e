//! Bench: µs per physics step of one G1 world (rapier multibody, 24 links,
//! PD motors, box soles on a ground plane), one thread, release.
//! Then policy steps per second of a batch of kick environments on 1 and 2
//! threads (rayon).
//! `cargo bench -p bk-trainer --bench sim_step [-- --iterations N]`;
//! `-- --vs-mujoco MJCF`: the same standing G1 in rapier (patched and unpatched)
//! and MuJoCo, side by side; `-- --scaling [FIGURE]`: step cost against tree
//! size, dense against composite-rigid-body (default figure `docs/physics-scaling.svg`).

use bk_trainer::model::Model;
use bk_trainer::motion::Motion;
use bk_trainer::sim::{BallSetup, Context, G1World, KickEnv, KickTask, WorldConfig, step_all};
use std::sync::Arc;
use std::time::Instant;

/// `--vs-mujoco MJCF`: the standing scenario in rapier and in MuJoCo (the same
/// robot, drivers' PD, 5 ms step), µs per physics step side by side.
fn vs_mujoco(mjcf: &str) {
    use bk_trainer::sim::mujoco::{Trajectory, run_mujoco, run_rapier_with, standing, tilt};
    use rapier3d::prelude::MassMatrixAlgorithm;
    if !std::path::Path::new(mjcf).is_file() {
        eprintln!(
            "--vs-mujoco: no MJCF file at {mjcf} (a relative path is taken from the trainer's folder, where cargo runs benches)"
        );
        std::process::exit(2);
    }
    let ticks = 2000;
    let end = |t: &Trajectory| {
        let h = t.base_position[t.base_position.len() - 1][2];
        (h, tilt(&t.base_quat[t.base_quat.len() - 1]))
    };
    // rapier patched (CRBA + tree LᵀDL) and unpatched (0.36.1's dense path:
    // bit-identical to the published crate, tested), at 5 ms and 1 ms × 5.
    let mut rapier_5ms = f64::NAN;
    for (name, algorithm) in [
        ("patched (CRBA)", MassMatrixAlgorithm::CompositeRigidBody),
        ("unpatched (dense)", MassMatrixAlgorithm::Dense),
    ] {
        for dt in [0.005f32, 0.001] {
            let cfg = WorldConfig {
                dt,
                mass_matrix: algorithm,
                ..WorldConfig::default()
            };
            let t = run_rapier_with(&standing(ticks, 0.005), &cfg);
            let per_tick = (0.005 / dt).round() as f64;
            let us = t.step_us.unwrap_or(f64::NAN);
            if dt == 0.005 && algorithm == MassMatrixAlgorithm::CompositeRigidBody {
                rapier_5ms = us;
            }
            let (h, a) = end(&t);
            println!(
                "physics, standing G1, {ticks} ticks of 5 ms: rapier {name} step {:.0} ms p50 {us:.1} us; per 5 ms simulated {:.1} us (after: pelvis {h:.3} m, tilt {a:.3} rad)",
                dt * 1e3,
                us * per_tick
            );
        }
    }
    let scenarios = [standing(ticks, 0.005), standing(ticks, 0.001)];
    let theirs = match run_mujoco(&scenarios, std::path::Path::new(mjcf)) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("MuJoCo: {e}");
            std::process::exit(1);
        }
    };
    for (s, t) in scenarios.iter().zip(&theirs) {
        let per_tick = (s.tick_dt / s.physics_dt).round();
        let bare = t.engine_step_us.unwrap_or(f64::NAN);
        let (h, a) = end(t);
        println!(
            "  {} step {:.0} ms: mj_step p50 {bare:.1} us, with the drivers' PD (numpy) {:.1} us; per 5 ms simulated {:.1} us (after: pelvis {h:.3} m, tilt {a:.3} rad); rapier patched at 5 ms / MuJoCo per 5 ms simulated: {:.2}",
            t.engine,
            s.physics_dt * 1e3,
            t.step_us.unwrap_or(f64::NAN),
            bare * per_tick,
            rapier_5ms / (bare * per_tick)
        );
    }
}

/// `--scaling FIGURE`: µs per step of synthetic chains and binary trees of
/// 5–60 links (revolute, prismatic and spherical joints on a free base, no
/// contacts), rapier's dense mass matrix against the composite-rigid-body one;
/// a table, and a log–log figure with each series' fitted slope.
fn scaling(figure: &str) {
    use bk_trainer::report::plot::{Figure, Series, Style};
    use bk_trainer::sim::articulation::{Articulation, Shape};
    use rapier3d::prelude::MassMatrixAlgorithm;
    let sizes = [5usize, 8, 12, 16, 24, 32, 45, 60];
    let mut fig = Figure::new(
        "rapier multibody step cost against tree size",
        "log10 links",
        "log10 us per 5 ms step",
    )
    .caption("synthetic trees, 1 solver iteration, 1 thread, p50 of 300 steps after 20 (cargo bench -p bk-trainer --bench sim_step -- --scaling)");
    let mut colour = 0;
    println!("links | shape | dense us/step | CRBA us/step | ratio");
    for shape in [Shape::Chain, Shape::Binary] {
        let mut series: Vec<(MassMatrixAlgorithm, Vec<(f64, f64)>)> = Vec::new();
        for algorithm in [
            MassMatrixAlgorithm::Dense,
            MassMatrixAlgorithm::CompositeRigidBody,
        ] {
            let mut points = Vec::new();
            for &n in &sizes {
                let mut a = Articulation::new(shape, n, true, 7);
                a.set_mass_matrix_algorithm(algorithm);
                // no gravity-driven blow-up: damp the joints a little
                if let Some((mb, _)) = a.multibody_mut() {
                    mb.damping_mut().fill(0.5);
                }
                for _ in 0..20 {
                    a.step();
                }
                let mut t = Vec::with_capacity(300);
                for _ in 0..300 {
                    let s = Instant::now();
                    a.step();
                    t.push(s.elapsed().as_secs_f64() * 1e6);
                }
                t.sort_by(f64::total_cmp);
                points.push((n as f64, t[t.len() / 2]));
            }
            series.push((algorithm, points));
        }
        for (k, &n) in sizes.iter().enumerate() {
            let (d, c) = (series[0].1[k].1, series[1].1[k].1);
            println!("{n} | {shape:?} | {d:.1} | {c:.1} | {:.2}", d / c);
        }
        for (algorithm, points) in series {
            let logs: Vec<(f64, f64)> =
                points.iter().map(|(x, y)| (x.log10(), y.log10())).collect();
            let slope = fitted_slope(&logs);
            let name = match algorithm {
                MassMatrixAlgorithm::Dense => "dense (rapier 0.36.1)",
                MassMatrixAlgorithm::CompositeRigidBody => "CRBA + tree LDL (patched)",
            };
            println!("{shape:?}, {name}: log-log slope {slope:.2}");
            fig = fig.with(Series::new(
                format!("{shape:?}, {name}: slope {slope:.2}"),
                logs,
                Style::LineDots,
                colour,
            ));
            colour += 1;
        }
    }
    match fig.write(std::path::Path::new(figure)) {
        Ok(()) => println!("figure: {figure}"),
        Err(e) => {
            eprintln!("--scaling: {e}");
            std::process::exit(1);
        }
    }
}

/// Least-squares slope of `points`.
fn fitted_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--scaling") {
        let out = args
            .get(i + 1)
            .map(String::as_str)
            .unwrap_or("../docs/physics-scaling.svg");
        return scaling(out);
    }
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
    for (iters, algorithm) in [4usize, 2, 1].into_iter().flat_map(|i| {
        [
            (
                i,
                rapier3d::prelude::MassMatrixAlgorithm::CompositeRigidBody,
            ),
            (i, rapier3d::prelude::MassMatrixAlgorithm::Dense),
        ]
    }) {
        let cfg = WorldConfig {
            solver_iterations: iters,
            gains: G1World::standing_gains(),
            mass_matrix: algorithm,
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
            "G1 world, {iters} solver iterations, {algorithm:?}: mean {mean:.0} us/step, p50 {:.0}, p99 {:.0} ({n} steps); pelvis height {:.3} m, tilt {:.3} rad",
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
