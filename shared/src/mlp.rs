//! The frozen actor's forward pass: a multilayer perceptron with ELU hidden
//! activations and a linear output, evaluated without allocation.
//!
//! Parameter layout (also the layout of the policy file's weight section and of
//! the trainer's flat parameter vector): for each linear layer `l` with
//! `n_in = widths[l]`, `n_out = widths[l + 1]`, first `W` as `n_out` rows of `n_in`
//! (row-major, PyTorch's `[out, in]`), then the bias `b` (`n_out`).

pub mod packed;

pub use packed::elu_in_place;

/// Most linear layers a policy may have.
pub const MAX_LAYERS: usize = 8;
/// Widest layer a policy may have.
pub const MAX_WIDTH: usize = 4096;

/// Hidden-layer activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Activation {
    /// `x` for `x > 0`, `e^x − 1` otherwise (α = 1).
    Elu = 1,
}

impl Activation {
    /// From its stored code.
    pub const fn from_code(code: u32) -> Option<Activation> {
        match code {
            1 => Some(Activation::Elu),
            _ => None,
        }
    }

    /// Applies the activation to one value.
    #[inline]
    pub fn apply(self, x: f32) -> f32 {
        match self {
            Activation::Elu => elu(x),
        }
    }
}

/// A shape error: buffers or parameters that do not fit the widths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapeError {
    /// What did not fit.
    pub what: &'static str,
    /// Size found.
    pub found: usize,
    /// Size required.
    pub expected: usize,
}

impl core::fmt::Display for ShapeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{}: found {} values, expected {}",
            self.what, self.found, self.expected
        )
    }
}

impl core::error::Error for ShapeError {}

/// Number of parameters of an MLP with these widths (`widths[0]` inputs,
/// `widths[last]` outputs).
pub const fn param_count(widths: &[usize]) -> usize {
    let mut n = 0;
    let mut l = 0;
    while l + 1 < widths.len() {
        n += widths[l] * widths[l + 1] + widths[l + 1];
        l += 1;
    }
    n
}

/// Scratch values [`forward`] needs: two buffers of the widest hidden layer.
pub fn scratch_len(widths: &[usize]) -> usize {
    let hidden = if widths.len() > 2 {
        &widths[1..widths.len() - 1]
    } else {
        &[][..]
    };
    2 * hidden.iter().copied().max().unwrap_or(0)
}

/// `e^x − 1` in `f32`, accurate to about one ulp (computed in `f64`, no `std`).
#[inline]
pub fn expm1(x: f32) -> f32 {
    if x.is_nan() {
        return x;
    }
    if x < -104.0 {
        return -1.0;
    }
    if x > 89.0 {
        return f32::INFINITY;
    }
    let xd = x as f64;
    if xd.abs() < 1e-5 {
        // Taylor: x + x²/2 + x³/6 is exact to f32 precision here.
        return (xd + 0.5 * xd * xd + xd * xd * xd / 6.0) as f32;
    }
    (exp_f64(xd) - 1.0) as f32
}

/// `e^x` for `|x| ≤ 105` in `f64`: `x = k ln 2 + r`, `|r| ≤ ln 2 / 2`, Taylor to
/// r⁹ in Horner form (truncation below 2·10⁻¹⁰ relative, far under `f32` precision).
#[inline]
fn exp_f64(x: f64) -> f64 {
    const LN2: f64 = core::f64::consts::LN_2;
    let kf = x / LN2;
    let k = if kf >= 0.0 {
        (kf + 0.5) as i64
    } else {
        (kf - 0.5) as i64
    };
    let r = x - k as f64 * LN2;
    let sum = exp_taylor(r);
    // 2^k by building the exponent bits (k is within the normal range here).
    let two_k = f64::from_bits(((k + 1023) as u64) << 52);
    sum * two_k
}

/// `e^r` for `|r| ≤ ln 2 / 2`: Taylor to r⁹ in Horner form.
#[inline(always)]
fn exp_taylor(r: f64) -> f64 {
    1.0 + r
        * (1.0
            + r * (1.0 / 2.0
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0
                            + r * (1.0 / 720.0
                                + r * (1.0 / 5040.0
                                    + r * (1.0 / 40320.0 + r * (1.0 / 362880.0)))))))))
}

/// ELU with α = 1.
#[inline]
pub fn elu(x: f32) -> f32 {
    if x > 0.0 { x } else { expm1(x) }
}

/// One lane of [`elu_in_place`]: the operations of [`elu`] (through
/// [`expm1`] and its `e^x`), in the same order, with selects for branches.
#[inline(always)]
pub(crate) fn elu_lane(x: f32) -> f32 {
    const LN2: f64 = core::f64::consts::LN_2;
    // For x ≤ 0 (the only case that uses it) and above −104 (below, −1).
    let xd = if x > -104.0 { x as f64 } else { -104.0 };
    let xd = if xd < 0.0 { xd } else { 0.0 };
    // k = trunc(kf − 0.5) as `exp_f64` takes it (kf = x / ln 2 ≤ 0), without
    // a float → integer conversion (it does not vectorise): with y = 0.5 − kf
    // (the same rounding, negated), k = −floor(y); floor from round-to-nearest
    // by the 1.5·2⁵² shift (|y| ≤ 151 here).
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let y = -(xd / LN2 - 0.5);
    let nearest = (y + SHIFT) - SHIFT;
    let floor = if nearest > y { nearest - 1.0 } else { nearest };
    let k = -floor;
    let r = xd - k * LN2;
    let sum = exp_taylor(r);
    // 2^k: k + 1023 (in 872..=1023) sits in the low mantissa bits of
    // (k + 1023) + 2⁵², shifted up into the exponent field.
    let two_k = f64::from_bits(((k + 1023.0) + 4_503_599_627_370_496.0).to_bits() << 52);
    let big = (sum * two_k - 1.0) as f32;
    let taylor = (xd + 0.5 * xd * xd + xd * xd * xd / 6.0) as f32;
    let small = if xd.abs() < 1e-5 { taylor } else { big };
    let neg = if x < -104.0 { -1.0 } else { small };
    // x > 0 and NaN pass through, as in `elu`.
    if x > 0.0 || x.is_nan() { x } else { neg }
}

/// Observation normalisation `(o − mean) / std`, element-wise into `out`.
pub fn normalize(obs: &[f32], mean: &[f32], std: &[f32], out: &mut [f32]) {
    for (((o, m), s), y) in obs.iter().zip(mean).zip(std).zip(out.iter_mut()) {
        *y = (o - m) / s;
    }
}

/// `Err` naming `what` unless `found == expected`.
pub(crate) fn check(what: &'static str, found: usize, expected: usize) -> Result<(), ShapeError> {
    if found == expected {
        Ok(())
    } else {
        Err(ShapeError {
            what,
            found,
            expected,
        })
    }
}

/// Between 1 and [`MAX_LAYERS`] linear layers.
pub(crate) fn check_widths(widths: &[usize]) -> Result<(), ShapeError> {
    if widths.len() < 2 || widths.len() > MAX_LAYERS + 1 {
        return Err(ShapeError {
            what: "layer widths",
            found: widths.len(),
            expected: 2,
        });
    }
    Ok(())
}

/// The input, output and scratch sizes a forward pass needs.
pub(crate) fn check_io(
    widths: &[usize],
    input: &[f32],
    scratch: &[f32],
    scratch_needed: usize,
    out: &[f32],
) -> Result<(), ShapeError> {
    check("input", input.len(), widths[0])?;
    check("output", out.len(), widths[widths.len() - 1])?;
    if scratch.len() < scratch_needed {
        return Err(ShapeError {
            what: "scratch",
            found: scratch.len(),
            expected: scratch_needed,
        });
    }
    Ok(())
}

/// Runs the MLP: `input` (`widths[0]`) → `out` (`widths[last]`), hidden layers
/// with `activation`, using `scratch` (at least [`scratch_len`] values). Never
/// allocates; checks every size first and fails without touching `out` on a mismatch.
pub fn forward(
    widths: &[usize],
    activation: Activation,
    params: &[f32],
    input: &[f32],
    scratch: &mut [f32],
    out: &mut [f32],
) -> Result<(), ShapeError> {
    check_widths(widths)?;
    check("parameters", params.len(), param_count(widths))?;
    let need = scratch_len(widths);
    check_io(widths, input, scratch, need, out)?;
    let half = need / 2;
    let (buf_a, rest) = scratch.split_at_mut(half);
    let buf_b = &mut rest[..half];
    let n_layers = widths.len() - 1;
    let mut offset = 0;
    let mut src_is_a = false; // the first layer reads `input`
    for l in 0..n_layers {
        let (n_in, n_out) = (widths[l], widths[l + 1]);
        let w = &params[offset..offset + n_in * n_out];
        let b = &params[offset + n_in * n_out..offset + n_in * n_out + n_out];
        offset += n_in * n_out + n_out;
        let last = l + 1 == n_layers;
        let (src, dst): (&[f32], &mut [f32]) = if l == 0 {
            (input, if last { &mut *out } else { &mut buf_a[..n_out] })
        } else if src_is_a {
            (
                &buf_a[..n_in],
                if last { &mut *out } else { &mut buf_b[..n_out] },
            )
        } else {
            (
                &buf_b[..n_in],
                if last { &mut *out } else { &mut buf_a[..n_out] },
            )
        };
        for o in 0..n_out {
            let y = b[o] + dot(&w[o * n_in..(o + 1) * n_in], src);
            dst[o] = if last { y } else { activation.apply(y) };
        }
        src_is_a = if l == 0 { true } else { !src_is_a };
    }
    Ok(())
}

/// Dot product with eight independent accumulators (vectorises; fixed summation
/// order, so results are reproducible across runs).
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f32; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm1_against_known_values() {
        // e^1 − 1, e^−1 − 1, e^−10 − 1, tiny arguments
        let cases: [(f32, f64); 6] = [
            (1.0, 1.718_281_828_459_045),
            (-1.0, -0.632_120_558_828_557_7),
            (-10.0, -0.999_954_600_070_237_5),
            (1e-7, 1.000_000_05e-7),
            (0.5, 0.648_721_270_700_128_1),
            (20.0, 485_165_194.409_790_3),
        ];
        for (x, want) in cases {
            let got = expm1(x) as f64;
            assert!(
                ((got - want) / want).abs() < 1.2e-7,
                "expm1({x}) = {got}, want {want}"
            );
        }
        assert_eq!(expm1(-200.0), -1.0);
        assert_eq!(elu(2.5), 2.5);
        assert!((elu(-1.0) as f64 + 0.632_120_558_8).abs() < 1e-7);
    }

    #[test]
    fn param_count_of_the_paper_actor() {
        // 105 → 512 → 256 → 128 → 23
        let w = [105, 512, 256, 128, 23];
        let n = 105 * 512 + 512 + 512 * 256 + 256 + 256 * 128 + 128 + 128 * 23 + 23;
        assert_eq!(param_count(&w), n);
        assert_eq!(scratch_len(&w), 1024);
    }

    #[test]
    fn forward_hand_computed() {
        // 2 → 2 (ELU) → 1.
        // layer 0: W = [[1, -1], [0.5, 2]], b = [0, -3]
        // layer 1: W = [[2, 1]], b = [0.25]
        // x = (1, 2): h_pre = (-1, 1.5) → h = (e^-1 − 1, 1.5) = (-0.6321206, 1.5)
        // y = 2·(-0.6321206) + 1.5 + 0.25 = 0.4857588
        let widths = [2, 2, 1];
        let params = [1.0, -1.0, 0.5, 2.0, 0.0, -3.0, 2.0, 1.0, 0.25];
        let mut scratch = [0.0; 4];
        let mut out = [0.0; 1];
        forward(
            &widths,
            Activation::Elu,
            &params,
            &[1.0, 2.0],
            &mut scratch,
            &mut out,
        )
        .unwrap();
        assert!((out[0] - 0.485_758_9).abs() < 1e-6, "{}", out[0]);
    }

    #[test]
    fn forward_deep_alternates_buffers() {
        // Identity-like 3-layer chain on positive values: ELU is the identity there.
        let widths = [3, 3, 3, 3];
        let mut params = [0.0f32; 36];
        for l in 0..3 {
            for i in 0..3 {
                params[l * 12 + i * 3 + i] = 2.0;
            }
        }
        let mut scratch = [0.0; 6];
        let mut out = [0.0; 3];
        forward(
            &widths,
            Activation::Elu,
            &params,
            &[1.0, 2.0, 3.0],
            &mut scratch,
            &mut out,
        )
        .unwrap();
        assert_eq!(out, [8.0, 16.0, 24.0]);
    }

    #[test]
    fn forward_rejects_bad_shapes() {
        let widths = [2, 2, 1];
        let params = [0.0; 9];
        let mut scratch = [0.0; 4];
        let mut out = [7.0; 1];
        let e = forward(
            &widths,
            Activation::Elu,
            &params[..8],
            &[1.0, 2.0],
            &mut scratch,
            &mut out,
        )
        .unwrap_err();
        assert_eq!(e.what, "parameters");
        let e = forward(
            &widths,
            Activation::Elu,
            &params,
            &[1.0],
            &mut scratch,
            &mut out,
        )
        .unwrap_err();
        assert_eq!(e.what, "input");
        let e = forward(
            &widths,
            Activation::Elu,
            &params,
            &[1.0, 2.0],
            &mut scratch[..3],
            &mut out,
        )
        .unwrap_err();
        assert_eq!(e.what, "scratch");
        assert_eq!(out, [7.0]);
    }

    #[test]
    fn normalize_hand_computed() {
        let mut out = [0.0; 2];
        normalize(&[3.0, -1.0], &[1.0, 1.0], &[2.0, 0.5], &mut out);
        assert_eq!(out, [1.0, -4.0]);
    }
}
