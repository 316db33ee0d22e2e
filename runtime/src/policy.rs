//! The frozen actor: loaded once at start-up from a policy file
//! ([`bk_shared::policy`]), then evaluated every policy tick without allocation.

use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::joints::NUM_JOINTS;
use bk_shared::mlp::packed::{self, Kernel};
use bk_shared::mlp::{self, Activation};
use bk_shared::observation::OBS_DIM;
use bk_shared::policy::{PolicyError, PolicyView};
use std::path::{Path, PathBuf};

/// Why a policy could not be loaded; the runtime refuses to start on any of them.
#[derive(Debug, thiserror::Error)]
pub enum PolicyLoadError {
    /// The file could not be read.
    #[error("cannot read policy file {path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not a valid policy for this build's layout.
    #[error("policy file {path}: {source}")]
    Invalid {
        /// File.
        path: PathBuf,
        /// What was wrong.
        source: PolicyError,
    },
}

/// A verified policy with every buffer its evaluation needs.
#[derive(Clone, Debug)]
pub struct FrozenPolicy {
    widths: Vec<usize>,
    activation: Activation,
    action_origin: ActionOrigin,
    action_scale: f32,
    obs_mean: Vec<f32>,
    obs_std: Vec<f32>,
    /// The file's parameters in the panel layout ([`packed`]) at
    /// `packed_range` (64-byte aligned).
    packed: Vec<f32>,
    packed_range: std::ops::Range<usize>,
    kernel: Kernel,
    normalized: Vec<f32>,
    scratch: Vec<f32>,
    reference: Vec<[f32; NUM_JOINTS]>,
    reference_rate_hz: f32,
    checksum: u32,
}

impl FrozenPolicy {
    /// Reads and verifies a policy file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PolicyLoadError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| PolicyLoadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes).map_err(|source| PolicyLoadError::Invalid {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Verifies policy bytes and copies them into owned, preallocated buffers.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, PolicyError> {
        let view = PolicyView::parse(bytes)?;
        let widths = view.widths().to_vec();
        let mut obs_mean = vec![0.0; OBS_DIM];
        let mut obs_std = vec![0.0; OBS_DIM];
        let mut params = vec![0.0; view.params.len()];
        view.obs_mean.copy_to(&mut obs_mean)?;
        view.obs_std.copy_to(&mut obs_std)?;
        view.params.copy_to(&mut params)?;
        let scratch = vec![0.0; packed::packed_scratch_len(&widths)];
        // Aligned to a cache line, so no vector load of a panel row splits one.
        let n_packed = packed::packed_len(&widths);
        let mut packed_buf = vec![0.0f32; n_packed + 16];
        let packed_at = packed_buf.as_ptr().align_offset(64).min(16);
        packed::pack(
            &widths,
            &params,
            &mut packed_buf[packed_at..packed_at + n_packed],
        )
        .map_err(|e| PolicyError::SizeMismatch {
            what: e.what,
            found: e.found,
            expected: e.expected,
        })?;
        let (reference_rate_hz, reference) = match &view.reference {
            None => (0.0, Vec::new()),
            Some((rate, frames)) => {
                let values: Vec<f32> = frames.iter().collect();
                let frames = values
                    .chunks_exact(NUM_JOINTS)
                    .map(|c| std::array::from_fn(|i| c[i]))
                    .collect();
                (*rate, frames)
            }
        };
        Ok(FrozenPolicy {
            widths,
            activation: view.activation,
            action_origin: view.action_origin,
            action_scale: view.action_scale,
            obs_mean,
            obs_std,
            packed: packed_buf,
            packed_range: packed_at..packed_at + n_packed,
            kernel: Kernel::detect(),
            normalized: vec![0.0; OBS_DIM],
            scratch,
            reference,
            reference_rate_hz,
            checksum: u32::from_le_bytes(
                bytes[bytes.len() - 4..]
                    .try_into()
                    .expect("a parsed policy file ends with its 4-byte checksum"),
            ),
        })
    }

    /// The file's own CRC-32 (its last four bytes): identifies the policy in a
    /// recording ([`bk_shared::ipc::TickRecord::policy_crc`]).
    pub fn checksum(&self) -> u32 {
        self.checksum
    }

    /// Layer widths.
    pub fn widths(&self) -> &[usize] {
        &self.widths
    }

    /// What an action of zero means.
    pub fn action_origin(&self) -> ActionOrigin {
        self.action_origin
    }

    /// Radians per unit action.
    pub fn action_scale(&self) -> f32 {
        self.action_scale
    }

    /// The reference motion the policy tracks (empty if the file has none).
    pub fn reference(&self) -> &[[f32; NUM_JOINTS]] {
        &self.reference
    }

    /// Frame rate of [`FrozenPolicy::reference`], Hz (0 if none).
    pub fn reference_rate_hz(&self) -> f32 {
        self.reference_rate_hz
    }

    /// The forward kernel chosen at load for this CPU ([`Kernel::detect`]).
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Uses `kernel` instead (benchmarks and tests compare kernels; every
    /// kernel gives the same bits).
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel;
        self
    }

    /// The actor mean for one observation: normalise with the file's mean and
    /// std, then the MLP on the packed weights. Allocation-free.
    pub fn act(&mut self, obs: &[f32; OBS_DIM], action: &mut [f32; ACTION_DIM]) {
        mlp::normalize(obs, &self.obs_mean, &self.obs_std, &mut self.normalized);
        // Sizes were verified at load; a mismatch here is impossible by construction.
        let shapes_ok = packed::forward_packed(
            self.kernel,
            &self.widths,
            self.activation,
            &self.packed[self.packed_range.clone()],
            &self.normalized,
            &mut self.scratch,
            action,
        );
        debug_assert!(shapes_ok.is_ok());
    }
}

/// A policy file with deterministic pseudo-random weights (scale `weight_scale`),
/// unit normalisation and the given reference motion: for tests, benchmarks and
/// dry runs of the plumbing before a trained policy exists. Not a controller.
pub fn synthetic_policy_bytes(
    widths: &[usize],
    origin: ActionOrigin,
    reference: Option<(f32, &[[f32; NUM_JOINTS]])>,
    seed: u64,
    weight_scale: f32,
) -> Result<Vec<u8>, PolicyError> {
    use bk_shared::policy::{PolicyMeta, ReferenceMotion, encode, encoded_len};
    let n = mlp::param_count(widths);
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    let params: Vec<f32> = (0..n)
        .map(|_| {
            // xorshift64*: enough to make distinct, reproducible weights.
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32;
            (2.0 * u - 1.0) * weight_scale
        })
        .collect();
    let meta = PolicyMeta {
        widths,
        activation: Activation::Elu,
        action_origin: origin,
        action_scale: bk_shared::action::DEFAULT_ACTION_SCALE,
        reference: reference.map(|(rate_hz, frames)| ReferenceMotion { rate_hz, frames }),
    };
    let mut bytes = vec![0u8; encoded_len(widths, reference.map(|(_, f)| f.len()))];
    encode(&meta, &[0.0; OBS_DIM], &[1.0; OBS_DIM], &params, &mut bytes)?;
    Ok(bytes)
}
