//! The network costs that decided the hand-written MLP (issue 5): one training
//! step (forward, backward, Adam) of the paper's actor and critic on a 4,096-sample
//! minibatch, the batched forward alone, and batch-1 inference through the
//! shared allocation-free forward the runtime uses.
//!
//! `cargo bench -p bk-trainer --bench nn` (set RAYON_NUM_THREADS to pin threads).

use bk_shared::action::ACTION_DIM;
use bk_shared::mlp::{Activation, forward, scratch_len};
use bk_shared::observation::OBS_DIM;
use bk_trainer::learning::nn::{Adam, Mlp, Tape};
use bk_trainer::rng::SplitMix64;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut rng = SplitMix64::new(1);
    let actor = Mlp::new(&[OBS_DIM, 512, 256, 128, ACTION_DIM]);
    let critic = Mlp::new(&[OBS_DIM, 512, 256, 128, 1]);
    let mut pa = actor.init(&mut rng, 0.01);
    let mut pc = critic.init(&mut rng, 1.0);
    let (mut adam_a, mut adam_c) = (Adam::new(pa.len()), Adam::new(pc.len()));
    let batch = 4096;
    let x: Vec<f32> = (0..batch * OBS_DIM).map(|_| rng.normal() as f32).collect();
    let mut step_ms = Vec::new();
    let mut fwd_ms = Vec::new();
    // One tape per network, reused across minibatches (as the PPO update does).
    let (mut ta, mut tc) = (Tape::default(), Tape::default());
    for _ in 0..12 {
        let t = Instant::now();
        actor.forward(&pa, &x, batch, &mut ta);
        fwd_ms.push(t.elapsed().as_secs_f64() * 1e3);
        critic.forward(&pc, &x, batch, &mut tc);
        let d_a: Vec<f32> = ta.output.iter().map(|y| y / batch as f32).collect();
        let d_c: Vec<f32> = tc.output.iter().map(|y| y / batch as f32).collect();
        let mut ga = vec![0.0; pa.len()];
        let mut gc = vec![0.0; pc.len()];
        actor.backward(&pa, &mut ta, &d_a, &mut ga);
        critic.backward(&pc, &mut tc, &d_c, &mut gc);
        adam_a.step(&mut pa, &mut ga, 1e-4, 1.0);
        adam_c.step(&mut pc, &mut gc, 1e-4, 1.0);
        step_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "train step, actor + critic [512, 256, 128] ELU, minibatch {batch}: median {:.1} ms (actor forward alone {:.1} ms)",
        median(step_ms[2..].to_vec()),
        median(fwd_ms[2..].to_vec())
    );
    let mut scratch = vec![0.0; scratch_len(&actor.widths)];
    let mut out = [0.0f32; ACTION_DIM];
    let obs = &x[..OBS_DIM];
    let mut us = Vec::new();
    for _ in 0..2000 {
        let t = Instant::now();
        forward(
            &actor.widths,
            Activation::Elu,
            &pa,
            obs,
            &mut scratch,
            &mut out,
        )
        .unwrap();
        us.push(t.elapsed().as_secs_f64() * 1e6);
    }
    println!(
        "batch-1 inference (shared allocation-free forward, the runtime's): median {:.1} µs",
        median(us)
    );
}
