//! Running observation normalisation, saved with the policy: the mean and the
//! standard deviation `√(var + ε)` the trainer divides by are exactly what the
//! policy file stores and the runtime applies ([`bk_shared::mlp::normalize`]).

use serde::{Deserialize, Serialize};

/// Running mean and variance (Chan et al.'s parallel update, in `f64`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Samples seen.
    pub count: f64,
    /// Mean.
    pub mean: Vec<f64>,
    /// Sum of squared deviations.
    pub m2: Vec<f64>,
    /// ε added to the variance.
    pub eps: f64,
    /// Dimensions not normalised (mean 0, std 1): e.g. a phase already in [0, 1].
    pub frozen: Vec<bool>,
}

impl Normalizer {
    /// A normaliser for `dim` values.
    pub fn new(dim: usize) -> Normalizer {
        Normalizer {
            count: 0.0,
            mean: vec![0.0; dim],
            m2: vec![0.0; dim],
            eps: 1e-2,
            frozen: vec![false; dim],
        }
    }

    /// Adds a batch of rows (`rows × dim`).
    pub fn update(&mut self, rows: &[f32]) {
        let dim = self.mean.len();
        let n = (rows.len() / dim) as f64;
        if n == 0.0 {
            return;
        }
        let mut bmean = vec![0.0f64; dim];
        for r in rows.chunks_exact(dim) {
            for (m, x) in bmean.iter_mut().zip(r) {
                *m += *x as f64;
            }
        }
        bmean.iter_mut().for_each(|m| *m /= n);
        let mut bm2 = vec![0.0f64; dim];
        for r in rows.chunks_exact(dim) {
            for ((s, x), m) in bm2.iter_mut().zip(r).zip(&bmean) {
                *s += (*x as f64 - m).powi(2);
            }
        }
        let total = self.count + n;
        for i in 0..dim {
            let d = bmean[i] - self.mean[i];
            self.mean[i] += d * n / total;
            self.m2[i] += bm2[i] + d * d * self.count * n / total;
        }
        self.count = total;
    }

    /// The mean and std the policy file stores (`f32`).
    pub fn mean_std(&self) -> (Vec<f32>, Vec<f32>) {
        let var = |i: usize| {
            if self.count > 1.0 {
                self.m2[i] / self.count
            } else {
                1.0
            }
        };
        let mean = (0..self.mean.len())
            .map(|i| {
                if self.frozen[i] {
                    0.0
                } else {
                    self.mean[i] as f32
                }
            })
            .collect();
        let std = (0..self.mean.len())
            .map(|i| {
                if self.frozen[i] {
                    1.0
                } else {
                    ((var(i) + self.eps).sqrt()) as f32
                }
            })
            .collect();
        (mean, std)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_give_the_moments_of_the_whole() {
        let mut n = Normalizer::new(2);
        n.eps = 0.0;
        n.update(&[1.0, 10.0, 3.0, 10.0]);
        n.update(&[5.0, 10.0]);
        let (mean, std) = n.mean_std();
        // x = 1, 3, 5: mean 3, population variance 8/3
        assert!((mean[0] - 3.0).abs() < 1e-6);
        assert!((std[0] - (8.0f32 / 3.0).sqrt()).abs() < 1e-6);
        assert!((mean[1] - 10.0).abs() < 1e-6 && std[1] == 0.0);
        n.frozen[1] = true;
        let (mean, std) = n.mean_std();
        assert_eq!((mean[1], std[1]), (0.0, 1.0));
    }
}
