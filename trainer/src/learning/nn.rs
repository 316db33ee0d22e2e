//! The networks PPO trains: multilayer perceptrons in the shared parameter
//! layout ([`bk_shared::mlp`]: per layer `W` as `[out][in]` row-major, then `b`),
//! a batched forward pass that keeps what the backward pass needs, manual
//! backpropagation on the `gemm` crate's SGEMM (AVX-512 / AVX2 / NEON
//! kernels chosen at run time, both cores through rayon), and Adam with a global
//! gradient-norm clip.
//!
//! Why hand-written (measured, `cargo bench -p bk-trainer --bench nn`, and the
//! notes of issue 5): on this 2-core machine a manual MLP over an SGEMM
//! (then `matrixmultiply`) trained a 4,096-sample minibatch 2–3× faster than burn or candle, builds in
//! seconds, and its parameters *are* the policy file's weight section — no
//! conversion. The hidden activation is the shared [`bk_shared::mlp::elu`], so the
//! trainer's forward pass equals the runtime's to rounding (tested to 1e-5).

use bk_shared::mlp::{elu_in_place, param_count};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Rows of a batch per parallel block: the forward and backward passes split
/// a batch into blocks of this many rows, one task each (fixed, so results do
/// not depend on the number of threads).
const BLOCK_ROWS: usize = 512;

/// `C = A·B` (`beta` 0) or `C += A·B` (`beta` 1) with explicit strides: `A` is
/// `m × k`, `B` is `k × n`, `C` is `m × n`.
#[allow(clippy::too_many_arguments)]
fn gemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    (rsa, csa): (isize, isize),
    b: &[f32],
    (rsb, csb): (isize, isize),
    beta: f32,
    c: &mut [f32],
    (rsc, csc): (isize, isize),
) {
    debug_assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    // SAFETY: the slices hold at least the m×k, k×n and m×n elements the strides
    // address (checked above in debug builds; every caller passes exact sizes).
    // gemm computes dst = alpha·dst + beta·lhs·rhs, its strides column first; it
    // splits the work over output blocks only (never over k), so every output's
    // sum has one order whatever the threads: same inputs, same bits.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            csc,
            rsc,
            beta != 0.0,
            a.as_ptr(),
            csa,
            rsa,
            b.as_ptr(),
            csb,
            rsb,
            beta,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::Rayon(0),
        );
    }
}

/// An MLP's shape: `widths[0]` inputs, ELU hidden layers, a linear output.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Mlp {
    /// Layer widths.
    pub widths: Vec<usize>,
}

/// What a batched forward pass keeps for the backward pass, and the backward
/// pass's scratch: keep one per network and pass it to every minibatch, so the
/// buffers are allocated once (fresh multi-megabyte buffers per call cost page
/// faults and zeroing: 6 % of an update in the profile).
#[derive(Clone, Debug, Default)]
pub struct Tape {
    /// Batch size.
    pub batch: usize,
    /// Each layer's input (`batch × widths[l]`), the network input first.
    inputs: Vec<Vec<f32>>,
    /// The output (`batch × widths[last]`).
    pub output: Vec<f32>,
    /// The backward pass's gradient at a layer's output, then at its input.
    dz: Vec<f32>,
    dx: Vec<f32>,
}

impl Mlp {
    /// An MLP with these widths.
    pub fn new(widths: &[usize]) -> Mlp {
        Mlp {
            widths: widths.to_vec(),
        }
    }

    /// Number of parameters.
    pub fn param_count(&self) -> usize {
        param_count(&self.widths)
    }

    /// Inputs.
    pub fn n_in(&self) -> usize {
        self.widths[0]
    }

    /// Outputs.
    pub fn n_out(&self) -> usize {
        self.widths[self.widths.len() - 1]
    }

    /// Parameters initialised as PyTorch's `Linear` does (weights and biases
    /// uniform in ±1/√fan_in), the last layer's weights scaled by `last_gain`
    /// (small for a policy head, so the first actions stay near the origin).
    pub fn init(&self, rng: &mut crate::rng::SplitMix64, last_gain: f32) -> Vec<f32> {
        let mut p = Vec::with_capacity(self.param_count());
        let layers = self.widths.len() - 1;
        for l in 0..layers {
            let (n_in, n_out) = (self.widths[l], self.widths[l + 1]);
            let bound = 1.0 / (n_in as f32).sqrt();
            let gain = if l + 1 == layers { last_gain } else { 1.0 };
            for _ in 0..n_in * n_out {
                p.push(gain * bound * (2.0 * rng.uniform() as f32 - 1.0));
            }
            for _ in 0..n_out {
                p.push(if l + 1 == layers {
                    0.0
                } else {
                    bound * (2.0 * rng.uniform() as f32 - 1.0)
                });
            }
        }
        p
    }

    /// Batched forward pass of `x` (`batch × n_in`, row-major) into `tape`
    /// (its buffers reused).
    pub fn forward(&self, params: &[f32], x: &[f32], batch: usize, tape: &mut Tape) {
        let layers = self.widths.len() - 1;
        tape.batch = batch;
        tape.inputs.resize(layers, Vec::new());
        tape.inputs[0].clear();
        tape.inputs[0].extend_from_slice(&x[..batch * self.n_in()]);
        let mut off = 0;
        for l in 0..layers {
            let (n_in, n_out) = (self.widths[l], self.widths[l + 1]);
            let w = &params[off..off + n_in * n_out];
            let b = &params[off + n_in * n_out..off + n_in * n_out + n_out];
            off += n_in * n_out + n_out;
            let last = l + 1 == layers;
            let (before, after) = tape.inputs.split_at_mut(l + 1);
            let x = &before[l];
            let y = if last {
                &mut tape.output
            } else {
                &mut after[0]
            };
            y.resize(batch * n_out, 0.0);
            // Row blocks on both cores: each row's value is independent of the split.
            y.par_chunks_mut(BLOCK_ROWS * n_out)
                .zip(x.par_chunks(BLOCK_ROWS * n_in))
                .for_each(|(y, x)| {
                    let rows = y.len() / n_out;
                    for row in y.chunks_exact_mut(n_out) {
                        row.copy_from_slice(b);
                    }
                    // Y (rows × out) += X (rows × in) · Wᵀ (in × out)
                    gemm(
                        rows,
                        n_in,
                        n_out,
                        x,
                        (n_in as isize, 1),
                        w,
                        (1, n_in as isize),
                        1.0,
                        y,
                        (n_out as isize, 1),
                    );
                    if !last {
                        elu_in_place(y);
                    }
                });
        }
    }

    /// Backward pass: given `d_out` (`batch × n_out`, the loss gradient at the
    /// output of the forward pass recorded in `tape`), adds the parameter
    /// gradient into `grad` (same layout as the parameters). Uses the tape's
    /// scratch buffers.
    pub fn backward(&self, params: &[f32], tape: &mut Tape, d_out: &[f32], grad: &mut [f32]) {
        let layers = self.widths.len() - 1;
        let batch = tape.batch;
        let mut off = self.param_count();
        let Tape { inputs, dz, dx, .. } = tape;
        dz.clear();
        dz.extend_from_slice(&d_out[..batch * self.n_out()]);
        for l in (0..layers).rev() {
            let (n_in, n_out) = (self.widths[l], self.widths[l + 1]);
            let n_layer = n_in * n_out + n_out;
            off -= n_layer;
            let x = &inputs[l];
            let (dw, db) = grad[off..off + n_layer].split_at_mut(n_in * n_out);
            // dW (out × in) += dZᵀ · X over the whole batch: one GEMM, split over
            // its outputs only, so every sum has one order whatever the threads.
            gemm(
                n_out,
                batch,
                n_in,
                dz,
                (1, n_out as isize),
                x,
                (n_in as isize, 1),
                1.0,
                dw,
                (n_in as isize, 1),
            );
            // db += 1ᵀ · dZ, rows in order.
            for row in dz.chunks_exact(n_out) {
                for (g, d) in db.iter_mut().zip(row) {
                    *g += d;
                }
            }
            if l == 0 {
                break;
            }
            // dX (batch × in) = dZ (batch × out) · W (out × in), then through ELU:
            // for y = elu(z), dy/dz = 1 (z > 0) or y + 1.
            let w = &params[off..off + n_in * n_out];
            dx.resize(batch * n_in, 0.0);
            dx.par_chunks_mut(BLOCK_ROWS * n_in)
                .zip(dz.par_chunks(BLOCK_ROWS * n_out))
                .zip(x.par_chunks(BLOCK_ROWS * n_in))
                .for_each(|((dx, dz), x)| {
                    let rows = dz.len() / n_out;
                    gemm(
                        rows,
                        n_out,
                        n_in,
                        dz,
                        (n_out as isize, 1),
                        w,
                        (n_in as isize, 1),
                        0.0,
                        dx,
                        (n_in as isize, 1),
                    );
                    for (d, y) in dx.iter_mut().zip(x) {
                        *d *= if *y <= 0.0 { y + 1.0 } else { 1.0 };
                    }
                });
            std::mem::swap(dz, dx);
        }
    }
}

/// Adam (Kingma and Ba 2015) over one flat parameter vector, with the gradient
/// first scaled to a global L2 norm of at most `max_norm`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// First-moment estimates.
    pub m: Vec<f32>,
    /// Second-moment estimates.
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
    /// β₁.
    pub beta1: f32,
    /// β₂.
    pub beta2: f32,
    /// ε.
    pub eps: f32,
}

impl Adam {
    /// Zeroed moments for `n` parameters, the usual β₁ 0.9, β₂ 0.999, ε 1e-8.
    pub fn new(n: usize) -> Adam {
        Adam {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }

    /// Clips `grad` to global norm `max_norm` (returns the norm before) and takes
    /// one step of size `lr`.
    pub fn step(&mut self, params: &mut [f32], grad: &mut [f32], lr: f32, max_norm: f32) -> f32 {
        let norm = grad.iter().map(|g| (*g as f64).powi(2)).sum::<f64>().sqrt() as f32;
        if norm > max_norm && norm.is_finite() {
            let s = max_norm / (norm + 1e-6);
            for g in grad.iter_mut() {
                *g *= s;
            }
        }
        self.t += 1;
        let b1t = 1.0 - self.beta1.powi(self.t as i32);
        let b2t = 1.0 - self.beta2.powi(self.t as i32);
        for i in 0..params.len() {
            let g = grad[i];
            self.m[i] = self.beta1 * self.m[i] + (1.0 - self.beta1) * g;
            self.v[i] = self.beta2 * self.v[i] + (1.0 - self.beta2) * g * g;
            let mh = self.m[i] / b1t;
            let vh = self.v[i] / b2t;
            params[i] -= lr * mh / (vh.sqrt() + self.eps);
        }
        norm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use bk_shared::mlp::{Activation, forward, scratch_len};

    fn loss(net: &Mlp, p: &[f32], x: &[f32], target: &[f32], batch: usize) -> f64 {
        let mut tape = Tape::default();
        net.forward(p, x, batch, &mut tape);
        tape.output
            .iter()
            .zip(target)
            .map(|(y, t)| 0.5 * ((y - t) as f64).powi(2))
            .sum()
    }

    #[test]
    fn batched_forward_equals_the_runtime_forward() {
        let net = Mlp::new(&[7, 16, 9, 3]);
        let mut rng = SplitMix64::new(3);
        let p = net.init(&mut rng, 1.0);
        let x: Vec<f32> = (0..5 * 7)
            .map(|_| rng.uniform() as f32 * 4.0 - 2.0)
            .collect();
        let mut tape = Tape::default();
        net.forward(&p, &x, 5, &mut tape);
        let mut scratch = vec![0.0; scratch_len(&net.widths)];
        for b in 0..5 {
            let mut out = [0.0f32; 3];
            forward(
                &net.widths,
                Activation::Elu,
                &p,
                &x[b * 7..b * 7 + 7],
                &mut scratch,
                &mut out,
            )
            .unwrap();
            for (o, y) in out.iter().enumerate() {
                assert!((y - tape.output[b * 3 + o]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn backward_matches_finite_differences() {
        let net = Mlp::new(&[5, 8, 6, 2]);
        let mut rng = SplitMix64::new(11);
        let p = net.init(&mut rng, 1.0);
        let batch = 4;
        let x: Vec<f32> = (0..batch * 5)
            .map(|_| rng.uniform() as f32 * 2.0 - 1.0)
            .collect();
        let target: Vec<f32> = (0..batch * 2).map(|_| rng.uniform() as f32).collect();
        let mut tape = Tape::default();
        net.forward(&p, &x, batch, &mut tape);
        let d_out: Vec<f32> = tape
            .output
            .iter()
            .zip(&target)
            .map(|(y, t)| y - t)
            .collect();
        let mut grad = vec![0.0; p.len()];
        net.backward(&p, &mut tape, &d_out, &mut grad);
        let eps = 1e-3f32;
        let mut worst = 0.0f64;
        for i in (0..p.len()).step_by(3) {
            let mut a = p.clone();
            a[i] += eps;
            let mut b = p.clone();
            b[i] -= eps;
            let fd = (loss(&net, &a, &x, &target, batch) - loss(&net, &b, &x, &target, batch))
                / (2.0 * eps as f64);
            let err = (fd - grad[i] as f64).abs() / (fd.abs() + grad[i].abs() as f64 + 1e-2);
            worst = worst.max(err);
        }
        assert!(worst < 2e-2, "worst relative error {worst}");
    }

    #[test]
    fn gradients_have_the_same_bits_on_any_number_of_threads_and_with_a_reused_tape() {
        // More rows than one block and layers wide enough for the GEMMs to split.
        let net = Mlp::new(&[40, 256, 96, 5]);
        let mut rng = SplitMix64::new(5);
        let p = net.init(&mut rng, 1.0);
        let batch = 1100;
        let x: Vec<f32> = (0..batch * 40).map(|_| rng.normal() as f32).collect();
        let d: Vec<f32> = (0..batch * 5).map(|_| rng.normal() as f32).collect();
        let run = |threads: usize, tape: &mut Tape| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                net.forward(&p, &x, batch, tape);
                let mut grad = vec![0.0f32; p.len()];
                net.backward(&p, tape, &d, &mut grad);
                (tape.output.clone(), grad)
            })
        };
        let mut tape = Tape::default();
        let one = run(1, &mut tape);
        assert!(one.1.iter().any(|g| *g != 0.0));
        for threads in [2, 3] {
            let mut fresh = Tape::default();
            let other = run(threads, &mut fresh);
            assert_eq!(bits(&one.0), bits(&other.0), "outputs on {threads} threads");
            assert_eq!(
                bits(&one.1),
                bits(&other.1),
                "gradients on {threads} threads"
            );
        }
        // The same tape again, after a smaller batch used it: same bits.
        net.forward(&p, &x, 7, &mut tape);
        let again = run(2, &mut tape);
        assert_eq!(bits(&one.1), bits(&again.1));
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn adam_clips_and_descends() {
        // One parameter, gradient 10 clipped to norm 1: the first Adam step moves
        // it by lr (bias-corrected m/√v = 1).
        let mut adam = Adam::new(1);
        let mut p = [2.0f32];
        let mut g = [10.0f32];
        let norm = adam.step(&mut p, &mut g, 0.1, 1.0);
        assert!((norm - 10.0).abs() < 1e-6);
        assert!((p[0] - 1.9).abs() < 1e-5, "{}", p[0]);
        // minimises a quadratic
        let mut p = [3.0f32, -2.0];
        let mut adam = Adam::new(2);
        for _ in 0..2000 {
            let mut g = [2.0 * p[0], 2.0 * p[1]];
            adam.step(&mut p, &mut g, 0.01, 100.0);
        }
        assert!(p[0].abs() < 1e-2 && p[1].abs() < 1e-2, "{p:?}");
    }
}
