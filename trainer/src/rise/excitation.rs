//! Normalised excitation (`eq:excitation`), its cached-bank estimate
//! (`eq:empirical-excitation`) and the response-matched reference scale of
//! Proposition `prop:sigmastar` (`eq:sigmastar`).
//!
//! `Î_j(η') = (1/N) Σ_n Σ_k (w'_k / Z_{j,k}) g_k(y_{j,k}^{(n)}; η')`, with
//! `g_k = |∂φ_k/∂y_k|` and the normalisers `Z_{j,k}` computed once per accepted
//! iterate `j` ([`Normalizers::from_bank`]) and held fixed while candidates are
//! scored.

use super::objective::{Eta, FixedTerms};
use super::response::{CHANNELS, Channel, Response};
use serde::{Deserialize, Serialize};

/// The normalisers `Z_{j,k} > 0` of `eq:excitation`, one per channel.
///
/// The paper leaves their form open ("normalizes derivative units across
/// channels"). Here `Z_{j,k} = 1 / max(E_bank|y_k − t_k|, floor_k)`: a sensitivity
/// (units 1/[y_k]) times the bank's typical distance from the target is
/// dimensionless, so channels in metres and in rad/s weigh alike. The floor keeps
/// `Z` finite for a channel whose responses sit exactly on the target (for spin
/// identically 0 the sensitivity is 0 anyway, Corollary `cor:sat`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalizers {
    /// `Z_k`, [`CHANNELS`] order.
    pub z: [f64; 4],
}

/// Default floors of the typical distance: 10⁻³ of the evaluation unit scales
/// (0.06 m, 5 m/s, 18 rad/s, 15 m/s).
pub const DEFAULT_DISTANCE_FLOORS: [f64; 4] = [6e-5, 5e-3, 1.8e-2, 1.5e-2];

impl Normalizers {
    /// `Z_{j,k}` from the cached bank of iterate `j`.
    pub fn from_bank(bank: &[Response], fixed: &FixedTerms, floors: [f64; 4]) -> Normalizers {
        Normalizers {
            z: CHANNELS.map(|k| 1.0 / sigma_star(bank, fixed, k).max(floors[k.index()])),
        }
    }

    /// All ones: raw (unnormalised) excitation.
    pub fn unit() -> Normalizers {
        Normalizers { z: [1.0; 4] }
    }
}

/// `eq:sigmastar`: `σ*_k = E[|y_k − t_k|]` over `samples` (for a saturating
/// channel, whose target is unbounded, `E|y_k|`).
pub fn sigma_star(samples: &[Response], fixed: &FixedTerms, k: Channel) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    let kernel = fixed.kernel(k);
    samples
        .iter()
        .map(|r| kernel.offset(r.channel(k)))
        .sum::<f64>()
        / samples.len() as f64
}

/// `(1/N) Σ_n g_k(y_k^{(n)}; σ)`: channel `k`'s mean sensitivity at scale `σ`.
pub fn mean_sensitivity(samples: &[Response], fixed: &FixedTerms, k: Channel, sigma: f64) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    let kernel = fixed.kernel(k);
    samples
        .iter()
        .map(|r| kernel.sensitivity(r.channel(k), sigma))
        .sum::<f64>()
        / samples.len() as f64
}

/// The per-channel terms `(w_k / Z_k) · mean g_k` of `eq:empirical-excitation`.
pub fn channel_excitation(
    samples: &[Response],
    fixed: &FixedTerms,
    eta: &Eta,
    z: &Normalizers,
) -> [f64; 4] {
    CHANNELS.map(|k| {
        let (w, s) = fixed.weight_and_scale(eta, k);
        w / z.z[k.index()] * mean_sensitivity(samples, fixed, k, s)
    })
}

/// `eq:excitation` estimated on `samples`, i.e. `eq:empirical-excitation` when
/// `samples` is the cached bank `B_j` and `z` its normalisers.
pub fn excitation(samples: &[Response], fixed: &FixedTerms, eta: &Eta, z: &Normalizers) -> f64 {
    channel_excitation(samples, fixed, eta, z).iter().sum()
}

/// The paper's starvation diagnostics of a starting policy (`sec:mechanism`,
/// `fig:starvation`), over its responses on a bank: at the paper's start the
/// mean patch error is 15.78 cm against a 2 cm patch-kernel scale, the raw
/// patch excitation 2.07×10⁻¹⁶, and the spin zero in every context.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Starvation {
    /// Responses it was computed on.
    pub n: usize,
    /// Mean patch error, m.
    pub mean_patch_m: f64,
    /// Mean |sidespin| (the spin channel), rad/s.
    pub mean_abs_sidespin: f64,
    /// The patch channel's raw excitation (unit normaliser): `w_patch · mean g_patch(e; σ)`.
    pub raw_patch_excitation: f64,
    /// The scale it was computed at, m.
    pub sigma_patch: f64,
    /// Share of kicks with the right foot first.
    pub correct_foot_rate: f64,
}

/// The paper's values at initialization (`sec:mechanism`).
pub const PAPER_START_PATCH_M: f64 = 0.1578;
/// The paper's raw patch excitation at initialization.
pub const PAPER_START_EXCITATION: f64 = 2.07e-16;

impl Starvation {
    /// The diagnostics of `samples` with the patch kernel at scale `sigma_patch`.
    pub fn of(samples: &[Response], fixed: &FixedTerms, sigma_patch: f64) -> Starvation {
        let n = samples.len();
        let mean = |f: &dyn Fn(&Response) -> f64| {
            if n == 0 {
                0.0
            } else {
                samples.iter().map(f).sum::<f64>() / n as f64
            }
        };
        Starvation {
            n,
            mean_patch_m: mean(&|r| r.e_patch),
            mean_abs_sidespin: mean(&|r| r.spin.abs()),
            raw_patch_excitation: fixed.w_patch
                * mean_sensitivity(samples, fixed, Channel::Patch, sigma_patch),
            sigma_patch,
            correct_foot_rate: mean(&|r| if r.correct_foot { 1.0 } else { 0.0 }),
        }
    }

    /// Whether this is the paper's start, by the bounds of issue 41: mean
    /// patch error 15.8 ± 1.5 cm, mean |sidespin| under 1 rad/s, raw patch
    /// excitation under 1e-10, right foot first in at least 85 %; each bound's
    /// verdict in that order.
    pub fn paper_start(&self) -> [bool; 4] {
        [
            (self.mean_patch_m - 0.158).abs() <= 0.015,
            self.mean_abs_sidespin < 1.0,
            self.raw_patch_excitation < 1e-10,
            self.correct_foot_rate >= 0.85,
        ]
    }
}

impl std::fmt::Display for Starvation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ok = self.paper_start();
        let mark = |b: bool| if b { "ok" } else { "not the paper's start" };
        write!(
            f,
            "start diagnostics (fig:starvation, {} responses): mean patch error {:.2} cm (paper {:.2}; 15.8 ± 1.5: {}), \
             mean |sidespin| {:.2} rad/s (paper 0; < 1: {}), raw patch excitation at σ_patch {} m {:.3e} (paper {:.2e}; < 1e-10: {}), \
             right foot first {:.1} % (≥ 85: {})",
            self.n,
            self.mean_patch_m * 100.0,
            PAPER_START_PATCH_M * 100.0,
            mark(ok[0]),
            self.mean_abs_sidespin,
            mark(ok[1]),
            self.sigma_patch,
            self.raw_patch_excitation,
            PAPER_START_EXCITATION,
            mark(ok[2]),
            self.correct_foot_rate * 100.0,
            mark(ok[3]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rise::kernels::{bell_dy, sat_dy};

    #[test]
    fn starvation_diagnostics_match_a_hand_computation() {
        // two kicks, patch errors 10 and 12 cm, sidespin ±2 and 0, one wrong foot
        let a = Response::new(0.10, 1.0, 2.0, 7.0, 0.9, true);
        let mut b = Response::new(0.12, 1.0, 0.0, 7.0, 0.9, false);
        b.spin = -2.0;
        let d = Starvation::of(&[a, b], &FixedTerms::default(), 0.02);
        assert!((d.mean_patch_m - 0.11).abs() < 1e-12);
        assert!((d.mean_abs_sidespin - 2.0).abs() < 1e-12);
        assert_eq!(d.correct_foot_rate, 0.5);
        // g(e; σ) = 2 e / σ² · exp(−e²/σ²): 500 e^−25 and 600 e^−36, averaged
        let want = (500.0 * (-25f64).exp() + 600.0 * (-36f64).exp()) / 2.0;
        assert!(
            (d.raw_patch_excitation - want).abs() < 1e-12 * want,
            "{d:?}"
        );
        assert!((d.raw_patch_excitation - 3.472_0e-9).abs() < 1e-12);
        assert_eq!(d.paper_start(), [false, false, false, false]);
        // a centred straight kick measured against the paper's point: √2·r
        let r = 0.11;
        let c = Response::new(2f64.sqrt() * r, 0.5, 0.0, 7.0, 0.9, true);
        let d = Starvation::of(&[c; 8], &FixedTerms::default(), 0.02);
        assert_eq!(d.paper_start(), [true, true, true, true], "{d}");
        assert!(d.raw_patch_excitation < 1e-20);
    }

    fn y(e: f64, t: f64, w: f64, v: f64) -> Response {
        Response::new(e, t, w, v, 0.9, true)
    }

    #[test]
    fn empirical_excitation_hand_computed() {
        let bank = [y(0.10, 6.0, 0.0, 8.0), y(0.20, 4.0, 2.0, 10.0)];
        let f = FixedTerms::default();
        let eta = Eta::initial(); // σ_patch 0.02, σ_tan 3, σ_spin 15, w = 1
        let z = Normalizers::unit();
        let want_patch = (bell_dy(0.10, 0.0, 0.02).abs() + bell_dy(0.20, 0.0, 0.02).abs()) / 2.0;
        let want_tan = (bell_dy(6.0, 12.0, 3.0).abs() + bell_dy(4.0, 12.0, 3.0).abs()) / 2.0;
        let want_spin = sat_dy(2.0, 15.0) / 2.0;
        let want_speed = (sat_dy(8.0, 15.0) + sat_dy(10.0, 15.0)) / 2.0;
        let got = channel_excitation(&bank, &f, &eta, &z);
        let want = [want_patch, want_tan, want_spin, want_speed];
        for k in 0..4 {
            assert!(
                (got[k] - want[k]).abs() < 1e-15,
                "{k}: {} vs {}",
                got[k],
                want[k]
            );
        }
        // a concrete number: tan at 6 m/s, σ 3: 2·6/9·e^-4 = 0.024420; at 4: 2·8/9·e^{-64/9} = 0.0014509
        assert!(
            (want_tan - (0.024_420_5 + 0.001_450_9) / 2.0).abs() < 1e-6,
            "{want_tan}"
        );
        assert!((excitation(&bank, &f, &eta, &z) - want.iter().sum::<f64>()).abs() < 1e-15);
    }

    #[test]
    fn normalisers_use_the_typical_distance() {
        let bank = [y(0.10, 6.0, 0.0, 8.0), y(0.20, 4.0, 0.0, 10.0)];
        let f = FixedTerms::default();
        let z = Normalizers::from_bank(&bank, &f, DEFAULT_DISTANCE_FLOORS);
        assert!((z.z[0] - 1.0 / 0.15).abs() < 1e-12);
        assert!((z.z[1] - 1.0 / 7.0).abs() < 1e-12);
        assert!(
            (z.z[2] - 1.0 / 1.8e-2).abs() < 1e-9,
            "spin identically 0 falls back to the floor"
        );
        assert!((z.z[3] - 1.0 / 9.0).abs() < 1e-12);
        assert!((sigma_star(&bank, &f, Channel::Tan) - 7.0).abs() < 1e-12);
    }

    #[test]
    fn corollary_zero_spin_has_zero_excitation_whatever_the_weight() {
        // cor:sat: with spin identically 0, no weight or scale of the spin channel
        // creates excitation.
        let bank: Vec<Response> = (0..50)
            .map(|i| y(0.15, 5.0, 0.0, 8.0 + i as f64 * 0.01))
            .collect();
        let f = FixedTerms::default();
        let z = Normalizers::from_bank(&bank, &f, DEFAULT_DISTANCE_FLOORS);
        for w_spin in [1e-3, 1.0, 2.0, 1e3] {
            for sigma_spin in [15.0, 18.0, 20.0, 25.0, 30.0, 1e-2, 1e4] {
                let eta = Eta {
                    w_spin,
                    sigma_spin,
                    ..Eta::initial()
                };
                assert_eq!(
                    channel_excitation(&bank, &f, &eta, &z)[Channel::Spin.index()],
                    0.0
                );
            }
        }
    }

    #[test]
    fn paper_starved_patch_channel() {
        // At initialization the patch error is 15.78 cm with a 2 cm scale: the
        // patch sensitivity is astronomically small (the paper reports raw
        // excitation 2.07e-16 over its distribution); widening to 0.10 m opens it.
        let f = FixedTerms::default();
        let bank = [y(0.1578, 5.0, 0.0, 8.3)];
        let narrow = mean_sensitivity(&bank, &f, Channel::Patch, 0.02);
        let wide = mean_sensitivity(&bank, &f, Channel::Patch, 0.10);
        // 2·0.1578/0.0004 · e^-62.2521 = 789 · 9.2e-28
        assert!(narrow < 1e-24 && narrow > 0.0, "{narrow}");
        assert!((wide - 2.616_419).abs() < 1e-5, "{wide}");
    }
}
