//! The runtime's fast forward pass: the same MLP as [`super::forward`], with the
//! weights repacked once at load into a SIMD-friendly layout and evaluated by a
//! kernel chosen once at start-up for the CPU it runs on.
//!
//! **Layout** (built by [`pack`] from the policy file's `[out][in]` rows, which
//! stay the file format): each layer's outputs are padded to a multiple of
//! [`PANEL`] and split into panels of [`PANEL`] outputs; a panel is stored
//! input-major (`n_in` rows of [`PANEL`] weights), then the layer's padded bias
//! follows. A panel is one contiguous stream, and each input broadcast meets
//! [`PANEL`] consecutive weights: fused multiply-adds 16 (AVX-512), 8 (AVX2) or
//! 4 (NEON) lanes wide, no horizontal sums.
//!
//! **Arithmetic** (identical in every kernel, so a log recorded on the robot's
//! ARM board replays bit for bit on an x86 workstation): for output `o` of a
//! layer with `n_in` inputs and `h = n_in / 2`,
//! `s₀ = fma(x[h−1], w[h−1][o], … fma(x[0], w[0][o], 0))`,
//! `s₁` the same over `h..n_in`, `y = (s₀ + s₁) + b[o]`, then the activation on
//! hidden layers. Two chains keep enough independent fused multiply-adds in
//! flight; each lane is one output, so the vector width never changes a sum.
//! [`Kernel::Portable`] computes the same with a correctly rounded software
//! `fma`, and every kernel is tested bit-equal to it.

use super::{Activation, ShapeError, check, check_io, check_widths, param_count};

/// Outputs per panel (a multiple of every kernel's lane count).
pub const PANEL: usize = 64;

/// `n` rounded up to whole panels.
pub const fn padded(n: usize) -> usize {
    n.div_ceil(PANEL) * PANEL
}

/// Values [`pack`] writes for these widths.
pub const fn packed_len(widths: &[usize]) -> usize {
    let mut n = 0;
    let mut l = 0;
    while l + 1 < widths.len() {
        n += widths[l] * padded(widths[l + 1]) + padded(widths[l + 1]);
        l += 1;
    }
    n
}

/// [`super::elu`] of every value in place, bit for bit the same as the scalar
/// function, written without branches so that it vectorises; on x86-64 the
/// AVX-512 or AVX2 build of the loop is chosen once per process
/// ([`Kernel::detect`]). The trainer's batched forward spends most of
/// its non-GEMM time here.
pub fn elu_in_place(v: &mut [f32]) {
    Kernel::detect().elu_in_place(v);
}

/// Scratch values [`forward_packed`] needs: two buffers of the widest padded layer.
pub fn packed_scratch_len(widths: &[usize]) -> usize {
    2 * widths.iter().skip(1).map(|&w| padded(w)).max().unwrap_or(0)
}

/// A forward kernel. [`Kernel::detect`] picks the widest the CPU runs; a kernel
/// the CPU lacks can only be had from [`Kernel::available`], so none is ever
/// run where it would fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Kernel(KernelKind);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum KernelKind {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
    #[cfg(target_arch = "aarch64")]
    Neon,
}

impl Kernel {
    /// Scalar, with a software fused multiply-add: runs everywhere; the reference.
    pub const PORTABLE: Kernel = Kernel(KernelKind::Portable);

    /// The widest kernel this CPU (and its operating system) supports; found
    /// once per process (CPUID is slow under a hypervisor), then cached.
    pub fn detect() -> Kernel {
        use core::sync::atomic::{AtomicU8, Ordering};
        static DETECTED: AtomicU8 = AtomicU8::new(0);
        let code = DETECTED.load(Ordering::Relaxed);
        if let Some(k) = Kernel::from_code(code) {
            return k;
        }
        let all = Kernel::available();
        let mut best = Kernel::PORTABLE;
        for k in all.into_iter().flatten() {
            best = k;
        }
        DETECTED.store(best.code(), Ordering::Relaxed);
        best
    }

    fn code(self) -> u8 {
        match self.0 {
            KernelKind::Portable => 1,
            #[cfg(target_arch = "x86_64")]
            KernelKind::Avx2 => 2,
            #[cfg(target_arch = "x86_64")]
            KernelKind::Avx512 => 3,
            #[cfg(target_arch = "aarch64")]
            KernelKind::Neon => 4,
        }
    }

    /// The kernel `detect` stored (only codes of kernels it found here are ever
    /// stored, so no CPUID again); `None` before the first detection.
    fn from_code(code: u8) -> Option<Kernel> {
        let kind = match code {
            1 => KernelKind::Portable,
            #[cfg(target_arch = "x86_64")]
            2 => KernelKind::Avx2,
            #[cfg(target_arch = "x86_64")]
            3 => KernelKind::Avx512,
            #[cfg(target_arch = "aarch64")]
            4 => KernelKind::Neon,
            _ => return None,
        };
        Some(Kernel(kind))
    }

    /// [`super::elu`] of every value in place, bit-identical in every kernel
    /// (the loop is the same; the kernel's build vectorises it).
    pub fn elu_in_place(self, v: &mut [f32]) {
        match self.0 {
            // SAFETY: these kernels exist only where the CPU has the features.
            #[cfg(target_arch = "x86_64")]
            KernelKind::Avx512 => unsafe { x86::elu_avx512(v) },
            #[cfg(target_arch = "x86_64")]
            KernelKind::Avx2 => unsafe { x86::elu_avx2(v) },
            _ => elu_generic(v),
        }
    }

    /// Every kernel this CPU runs, narrowest first (for tests and benchmarks).
    pub fn available() -> [Option<Kernel>; 3] {
        #[cfg(target_arch = "x86_64")]
        {
            let f = x86::features();
            [
                Some(Kernel::PORTABLE),
                f.avx2_fma.then_some(Kernel(KernelKind::Avx2)),
                f.avx512f.then_some(Kernel(KernelKind::Avx512)),
            ]
        }
        #[cfg(target_arch = "aarch64")]
        {
            // NEON (Advanced SIMD with fused multiply-add) is part of AArch64.
            [Some(Kernel::PORTABLE), Some(Kernel(KernelKind::Neon)), None]
        }
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        {
            [Some(Kernel::PORTABLE), None, None]
        }
    }

    /// Its name: `portable`, `avx2-fma`, `avx512f` (with DQ) or `neon`.
    pub fn name(self) -> &'static str {
        match self.0 {
            KernelKind::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            KernelKind::Avx2 => "avx2-fma",
            #[cfg(target_arch = "x86_64")]
            KernelKind::Avx512 => "avx512f",
            #[cfg(target_arch = "aarch64")]
            KernelKind::Neon => "neon",
        }
    }
}

/// Repacks `params` (the file's layout, [`super`]) into `out` ([`packed_len`]
/// values) in the panel layout above; padding is zero.
pub fn pack(widths: &[usize], params: &[f32], out: &mut [f32]) -> Result<(), ShapeError> {
    check_widths(widths)?;
    check("parameters", params.len(), param_count(widths))?;
    check("packed parameters", out.len(), packed_len(widths))?;
    let (mut src, mut dst) = (0, 0);
    for l in 0..widths.len() - 1 {
        let (n_in, n_out) = (widths[l], widths[l + 1]);
        let n_pad = padded(n_out);
        let w = &params[src..src + n_in * n_out];
        let b = &params[src + n_in * n_out..src + n_in * n_out + n_out];
        for p in 0..n_pad / PANEL {
            for i in 0..n_in {
                for j in 0..PANEL {
                    let o = p * PANEL + j;
                    out[dst + (p * n_in + i) * PANEL + j] =
                        if o < n_out { w[o * n_in + i] } else { 0.0 };
                }
            }
        }
        let bias = &mut out[dst + n_in * n_pad..dst + n_in * n_pad + n_pad];
        for (o, v) in bias.iter_mut().enumerate() {
            *v = if o < n_out { b[o] } else { 0.0 };
        }
        src += n_in * n_out + n_out;
        dst += n_in * n_pad + n_pad;
    }
    Ok(())
}

/// Runs the MLP on packed parameters with `kernel`: `input` (`widths[0]`) →
/// `out` (`widths[last]`), using `scratch` (at least [`packed_scratch_len`]).
/// Never allocates; checks every size first and fails without touching `out`.
/// Every kernel gives the same bits (module docs).
pub fn forward_packed(
    kernel: Kernel,
    widths: &[usize],
    activation: Activation,
    packed: &[f32],
    input: &[f32],
    scratch: &mut [f32],
    out: &mut [f32],
) -> Result<(), ShapeError> {
    check_widths(widths)?;
    check("packed parameters", packed.len(), packed_len(widths))?;
    let need = packed_scratch_len(widths);
    check_io(widths, input, scratch, need, out)?;
    let (buf_a, rest) = scratch.split_at_mut(need / 2);
    let buf_b = &mut rest[..need / 2];
    let n_layers = widths.len() - 1;
    let mut offset = 0;
    for l in 0..n_layers {
        let (n_in, n_out) = (widths[l], widths[l + 1]);
        let n_pad = padded(n_out);
        let w = &packed[offset..offset + n_in * n_pad];
        let b = &packed[offset + n_in * n_pad..offset + n_in * n_pad + n_pad];
        offset += n_in * n_pad + n_pad;
        // Layer l reads the input (l = 0), else the buffer layer l − 1 wrote:
        // A for even l − 1, B for odd; it writes A for even l, B for odd.
        let (src, dst): (&[f32], &mut [f32]) = if l == 0 {
            (input, &mut buf_a[..n_pad])
        } else if l % 2 == 1 {
            (&buf_a[..n_in], &mut buf_b[..n_pad])
        } else {
            (&buf_b[..n_in], &mut buf_a[..n_pad])
        };
        layer(kernel, n_in, w, b, src, dst);
        if l + 1 < n_layers {
            match activation {
                Activation::Elu => kernel.elu_in_place(&mut dst[..n_out]),
            }
        } else {
            out.copy_from_slice(&dst[..n_out]);
        }
    }
    Ok(())
}

/// `y = W x + b` over whole panels (`y.len()` = padded outputs).
fn layer(kernel: Kernel, n_in: usize, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    debug_assert!(w.len() == n_in * y.len() && b.len() == y.len() && x.len() == n_in);
    match kernel.0 {
        KernelKind::Portable => layer_portable(n_in, w, b, x, y),
        // SAFETY: a non-portable kernel exists only where `available` found the
        // CPU and OS support it; the slices' sizes are checked by the caller.
        #[cfg(target_arch = "x86_64")]
        KernelKind::Avx2 => unsafe { x86::layer_avx2(n_in, w, b, x, y) },
        #[cfg(target_arch = "x86_64")]
        KernelKind::Avx512 => unsafe { x86::layer_avx512(n_in, w, b, x, y) },
        #[cfg(target_arch = "aarch64")]
        KernelKind::Neon => unsafe { arm::layer_neon(n_in, w, b, x, y) },
    }
}

#[inline(always)]
fn elu_generic(v: &mut [f32]) {
    for x in v.iter_mut() {
        *x = super::elu_lane(*x);
    }
}

fn layer_portable(n_in: usize, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    let h = n_in / 2;
    for (p, (y, b)) in y
        .chunks_exact_mut(PANEL)
        .zip(b.chunks_exact(PANEL))
        .enumerate()
    {
        let panel = &w[p * n_in * PANEL..(p + 1) * n_in * PANEL];
        for j in 0..PANEL {
            let (mut s0, mut s1) = (0.0f32, 0.0f32);
            for (i, &xi) in x.iter().enumerate() {
                let wij = panel[i * PANEL + j];
                if i < h {
                    s0 = libm::fmaf(xi, wij, s0);
                } else {
                    s1 = libm::fmaf(xi, wij, s1);
                }
            }
            y[j] = (s0 + s1) + b[j];
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::PANEL;
    use core::arch::x86_64::*;

    pub struct Features {
        pub avx2_fma: bool,
        pub avx512f: bool,
    }

    #[target_feature(enable = "xsave")]
    unsafe fn xcr0() -> u64 {
        // SAFETY: the caller checked OSXSAVE.
        unsafe { _xgetbv(0) }
    }

    /// CPUID and XCR0: the instructions exist and the OS saves their registers.
    pub fn features() -> Features {
        let none = Features {
            avx2_fma: false,
            avx512f: false,
        };
        let max_leaf = __cpuid(0).eax;
        let l1 = __cpuid(1);
        let osxsave = l1.ecx & (1 << 27) != 0;
        let avx = l1.ecx & (1 << 28) != 0;
        let fma = l1.ecx & (1 << 12) != 0;
        if max_leaf < 7 || !(osxsave && avx) {
            return none;
        }
        // SAFETY: OSXSAVE is set, so XGETBV is available and enabled.
        let xcr0 = unsafe { xcr0() };
        let ymm = xcr0 & 0b110 == 0b110; // SSE and AVX state
        let zmm = xcr0 & 0b1110_0110 == 0b1110_0110; // + opmask, ZMM_Hi256, Hi16_ZMM
        let l7 = __cpuid_count(7, 0);
        let avx2 = l7.ebx & (1 << 5) != 0;
        let avx512f = l7.ebx & (1 << 16) != 0;
        let avx512dq = l7.ebx & (1 << 17) != 0;
        Features {
            avx2_fma: ymm && avx2 && fma,
            avx512f: zmm && avx512f && avx512dq && fma,
        }
    }

    /// The ELU loop built for AVX-512 (F and DQ: 8 doubles, f64 ↔ i64).
    #[target_feature(enable = "avx512f,avx512dq")]
    pub unsafe fn elu_avx512(v: &mut [f32]) {
        super::elu_generic(v)
    }

    /// The ELU loop built for AVX2.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn elu_avx2(v: &mut [f32]) {
        super::elu_generic(v)
    }

    /// 64 outputs per panel as 4 × 16 lanes, two chains each (8 accumulators).
    #[target_feature(enable = "avx512f")]
    pub unsafe fn layer_avx512(n_in: usize, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
        let h = n_in / 2;
        for p in 0..y.len() / PANEL {
            // SAFETY: panel p holds n_in rows of PANEL values inside `w`; the
            // bias and output offsets p·PANEL + 16k + 15 are inside `b` and `y`.
            unsafe {
                let panel = w.as_ptr().add(p * n_in * PANEL);
                let mut s0 = [_mm512_setzero_ps(); 4];
                let mut s1 = [_mm512_setzero_ps(); 4];
                for (i, &xi) in x.iter().enumerate().take(h) {
                    let xv = _mm512_set1_ps(xi);
                    let row = panel.add(i * PANEL);
                    for (k, s) in s0.iter_mut().enumerate() {
                        *s = _mm512_fmadd_ps(xv, _mm512_loadu_ps(row.add(16 * k)), *s);
                    }
                }
                for (i, &xi) in x.iter().enumerate().skip(h) {
                    let xv = _mm512_set1_ps(xi);
                    let row = panel.add(i * PANEL);
                    for (k, s) in s1.iter_mut().enumerate() {
                        *s = _mm512_fmadd_ps(xv, _mm512_loadu_ps(row.add(16 * k)), *s);
                    }
                }
                for k in 0..4 {
                    let at = p * PANEL + 16 * k;
                    let v = _mm512_add_ps(
                        _mm512_add_ps(s0[k], s1[k]),
                        _mm512_loadu_ps(b.as_ptr().add(at)),
                    );
                    _mm512_storeu_ps(y.as_mut_ptr().add(at), v);
                }
            }
        }
    }

    /// Half a panel (32 outputs) at a time as 4 × 8 lanes, two chains each.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn layer_avx2(n_in: usize, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
        let h = n_in / 2;
        for p in 0..y.len() / PANEL {
            for half in 0..2 {
                // SAFETY: as in `layer_avx512`, with column offset 32·half.
                unsafe {
                    let panel = w.as_ptr().add(p * n_in * PANEL + 32 * half);
                    let mut s0 = [_mm256_setzero_ps(); 4];
                    let mut s1 = [_mm256_setzero_ps(); 4];
                    for (i, &xi) in x.iter().enumerate().take(h) {
                        let xv = _mm256_set1_ps(xi);
                        let row = panel.add(i * PANEL);
                        for (k, s) in s0.iter_mut().enumerate() {
                            *s = _mm256_fmadd_ps(xv, _mm256_loadu_ps(row.add(8 * k)), *s);
                        }
                    }
                    for (i, &xi) in x.iter().enumerate().skip(h) {
                        let xv = _mm256_set1_ps(xi);
                        let row = panel.add(i * PANEL);
                        for (k, s) in s1.iter_mut().enumerate() {
                            *s = _mm256_fmadd_ps(xv, _mm256_loadu_ps(row.add(8 * k)), *s);
                        }
                    }
                    for k in 0..4 {
                        let at = p * PANEL + 32 * half + 8 * k;
                        let v = _mm256_add_ps(
                            _mm256_add_ps(s0[k], s1[k]),
                            _mm256_loadu_ps(b.as_ptr().add(at)),
                        );
                        _mm256_storeu_ps(y.as_mut_ptr().add(at), v);
                    }
                }
            }
        }
    }
}

#[cfg(target_arch = "aarch64")]
mod arm {
    use super::PANEL;
    use core::arch::aarch64::*;

    /// A quarter panel (16 outputs) at a time as 4 × 4 lanes, two chains each.
    #[target_feature(enable = "neon")]
    pub unsafe fn layer_neon(n_in: usize, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
        let h = n_in / 2;
        for p in 0..y.len() / PANEL {
            for quarter in 0..4 {
                // SAFETY: as in the x86 kernels, with column offset 16·quarter.
                unsafe {
                    let panel = w.as_ptr().add(p * n_in * PANEL + 16 * quarter);
                    let mut s0 = [vdupq_n_f32(0.0); 4];
                    let mut s1 = [vdupq_n_f32(0.0); 4];
                    for (i, &xi) in x.iter().enumerate().take(h) {
                        let xv = vdupq_n_f32(xi);
                        let row = panel.add(i * PANEL);
                        for (k, s) in s0.iter_mut().enumerate() {
                            *s = vfmaq_f32(*s, xv, vld1q_f32(row.add(4 * k)));
                        }
                    }
                    for (i, &xi) in x.iter().enumerate().skip(h) {
                        let xv = vdupq_n_f32(xi);
                        let row = panel.add(i * PANEL);
                        for (k, s) in s1.iter_mut().enumerate() {
                            *s = vfmaq_f32(*s, xv, vld1q_f32(row.add(4 * k)));
                        }
                    }
                    for k in 0..4 {
                        let at = p * PANEL + 16 * quarter + 4 * k;
                        let v = vaddq_f32(vaddq_f32(s0[k], s1[k]), vld1q_f32(b.as_ptr().add(at)));
                        vst1q_f32(y.as_mut_ptr().add(at), v);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::forward;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    fn weights(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.4
            })
            .collect()
    }

    fn run(kernel: Kernel, widths: &[usize], params: &[f32], x: &[f32]) -> Vec<f32> {
        let mut packed = vec![0.0; packed_len(widths)];
        pack(widths, params, &mut packed).unwrap();
        let mut scratch = vec![0.0; packed_scratch_len(widths)];
        let mut out = vec![0.0; widths[widths.len() - 1]];
        forward_packed(
            kernel,
            widths,
            Activation::Elu,
            &packed,
            x,
            &mut scratch,
            &mut out,
        )
        .unwrap();
        out
    }

    #[test]
    fn hand_computed_and_the_arithmetic_as_documented() {
        // 3 → 2 (ELU) → 1. Layer 0: W = [[1, -1, 2], [0.5, 2, -1]], b = [0, -3];
        // x = (1, 2, 0.5): h = 1, s₀ = x₀w₀, s₁ = x₁w₁ + x₂w₂.
        // o0: (1) + (-2 + 1) + 0 = 0 → ELU 0; o1: (0.5) + (4 − 0.5) − 3 = 1.
        // Layer 1: W = [[2, 1]], b = [0.25]: 2·0 + 1·1 + 0.25 = 1.25.
        let widths = [3, 2, 1];
        let params = [1.0, -1.0, 2.0, 0.5, 2.0, -1.0, 0.0, -3.0, 2.0, 1.0, 0.25];
        for k in Kernel::available().into_iter().flatten() {
            assert_eq!(
                run(k, &widths, &params, &[1.0, 2.0, 0.5]),
                [1.25],
                "{}",
                k.name()
            );
        }
    }

    #[test]
    fn pack_places_each_weight_in_its_panel() {
        // 2 → 3: panel 0 row i holds W[0..3][i], then zeros to 64; bias padded.
        let widths = [2, 3];
        let params = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
        let mut out = vec![-1.0; packed_len(&widths)];
        pack(&widths, &params, &mut out).unwrap();
        assert_eq!(out.len(), 2 * 64 + 64);
        assert_eq!(&out[..3], &[1.0, 3.0, 5.0]);
        assert_eq!(&out[64..67], &[2.0, 4.0, 6.0]);
        assert_eq!(&out[128..131], &[7.0, 8.0, 9.0]);
        let zeros = out
            .iter()
            .enumerate()
            .filter(|&(i, _)| ![0, 1, 2, 64, 65, 66, 128, 129, 130].contains(&i));
        assert!(zeros.clone().all(|(_, &v)| v == 0.0));
    }

    #[test]
    fn every_kernel_gives_the_same_bits_and_matches_the_reference_forward() {
        let kernels: Vec<Kernel> = Kernel::available().into_iter().flatten().collect();
        std::println!(
            "kernels here: {:?}",
            kernels.iter().map(|k| k.name()).collect::<Vec<_>>()
        );
        for (case, widths) in [
            &[105usize, 512, 256, 128, 23][..],
            &[1, 1][..],
            &[7, 65, 130, 3][..],
            &[64, 64][..],
        ]
        .into_iter()
        .enumerate()
        {
            let params = weights(param_count(widths), 11 + case as u64);
            let x = weights(widths[0], 99 + case as u64);
            let want = run(Kernel::PORTABLE, widths, &params, &x);
            for &k in &kernels {
                let got = run(k, widths, &params, &x);
                let same = got
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{} differs on {widths:?}", k.name());
            }
            let mut reference = vec![0.0; widths[widths.len() - 1]];
            let mut scratch = vec![0.0; super::super::scratch_len(widths)];
            forward(
                widths,
                Activation::Elu,
                &params,
                &x,
                &mut scratch,
                &mut reference,
            )
            .unwrap();
            for (a, b) in want.iter().zip(&reference) {
                assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn vector_elu_is_the_scalar_elu_bit_for_bit() {
        let mut xs: Vec<f32> = vec![
            0.0,
            -0.0,
            1e-6,
            -1e-6,
            -9.99e-6,
            -1.001e-5,
            1e-5,
            -1e-30,
            -1e-40, // subnormal
            -0.5,
            -1.0,
            -0.346_573_6, // −ln 2 / 2: k's tie
            -103.9,
            -104.0,
            -104.1,
            -1e30,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NAN,
            3.5,
            f32::MAX,
        ];
        xs.extend(weights(10_000, 5).iter().map(|w| w * 60.0));
        let want: Vec<u32> = xs.iter().map(|&x| super::super::elu(x).to_bits()).collect();
        for k in Kernel::available().into_iter().flatten() {
            let mut v = xs.clone();
            k.elu_in_place(&mut v);
            for (i, (a, b)) in v.iter().zip(&want).enumerate() {
                assert!(
                    a.to_bits() == *b || (a.is_nan() && f32::from_bits(*b).is_nan()),
                    "{}: elu({}) = {a}, scalar {}",
                    k.name(),
                    xs[i],
                    f32::from_bits(*b)
                );
            }
        }
    }

    /// The paper actor's outputs on fixed weights, as bits: the same on every
    /// architecture (checked on x86-64 with AVX-512 and on AArch64 NEON under
    /// qemu-user), so a log recorded on the robot replays bit for bit elsewhere.
    #[test]
    fn the_same_bits_on_every_architecture() {
        let widths = [105usize, 512, 256, 128, 23];
        let params = weights(param_count(&widths), 3);
        let x = weights(105, 4);
        for k in Kernel::available().into_iter().flatten() {
            let out = run(k, &widths, &params, &x);
            let h = out.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
                (h ^ v.to_bits() as u64).wrapping_mul(0x0000_0100_0000_01b3)
            });
            assert_eq!(h, GOLDEN, "{}: {out:?}", k.name());
        }
    }
    const GOLDEN: u64 = 13_735_440_120_963_404_941;

    #[test]
    fn detect_picks_the_widest_available() {
        let widest = Kernel::available().into_iter().flatten().last().unwrap();
        assert_eq!(Kernel::detect(), widest);
    }

    #[test]
    fn shapes_are_checked_before_anything_is_written() {
        let widths = [2, 2, 1];
        let params = [0.0; 9];
        let mut packed = vec![0.0; packed_len(&widths)];
        assert_eq!(
            pack(&widths, &params[..8], &mut packed).unwrap_err().what,
            "parameters"
        );
        assert_eq!(
            pack(&widths, &params, &mut packed[1..]).unwrap_err().what,
            "packed parameters"
        );
        pack(&widths, &params, &mut packed).unwrap();
        let mut scratch = vec![0.0; packed_scratch_len(&widths)];
        let mut out = [7.0];
        let k = Kernel::detect();
        let e = forward_packed(
            k,
            &widths,
            Activation::Elu,
            &packed,
            &[1.0],
            &mut scratch,
            &mut out,
        );
        assert_eq!(e.unwrap_err().what, "input");
        let e = forward_packed(
            k,
            &widths,
            Activation::Elu,
            &packed,
            &[1.0, 2.0],
            &mut scratch[..10],
            &mut out,
        );
        assert_eq!(e.unwrap_err().what, "scratch");
        assert_eq!(out, [7.0]);
    }
}
