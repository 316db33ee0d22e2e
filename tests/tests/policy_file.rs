//! A policy written with the shared format (as the trainer exports it) loads in
//! the runtime and produces what the shared MLP computes; every corruption is
//! refused with its own error naming the file.

use bk_runtime::{FrozenPolicy, PolicyLoadError};
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::mlp::{self, Activation, param_count};
use bk_shared::observation::OBS_DIM;
use bk_shared::policy::{PolicyError, PolicyMeta, encode, encoded_len};

const WIDTHS: [usize; 5] = [OBS_DIM, 64, 32, 16, ACTION_DIM];

fn write_policy(
    dir: &std::path::Path,
    name: &str,
) -> (std::path::PathBuf, Vec<f32>, Vec<f32>, Vec<f32>) {
    let n = param_count(&WIDTHS);
    let params: Vec<f32> = (0..n)
        .map(|i| (((i * 2654435761usize) % 2001) as f32 - 1000.0) * 2e-4)
        .collect();
    let mean: Vec<f32> = (0..OBS_DIM).map(|i| (i as f32) * 0.01).collect();
    let std: Vec<f32> = (0..OBS_DIM).map(|i| 0.5 + (i % 5) as f32 * 0.25).collect();
    let meta = PolicyMeta {
        widths: &WIDTHS,
        activation: Activation::Elu,
        action_origin: ActionOrigin::ReferencePose,
        action_scale: 0.25,
        reference: None,
    };
    let mut bytes = vec![0u8; encoded_len(&WIDTHS, None)];
    encode(&meta, &mean, &std, &params, &mut bytes).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, &bytes).unwrap();
    (path, params, mean, std)
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("bk-policy-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn runtime_output_equals_shared_forward() {
    let dir = temp_dir("eq");
    let (path, params, mean, std) = write_policy(&dir, "p.bkp");
    let mut policy = FrozenPolicy::load(&path).unwrap();
    assert_eq!(policy.widths(), &WIDTHS);
    assert_eq!(policy.action_origin(), ActionOrigin::ReferencePose);
    assert_eq!(policy.action_scale(), 0.25);
    let obs: [f32; OBS_DIM] = std::array::from_fn(|i| ((i as f32) * 0.37).sin());
    let mut got = [0.0; ACTION_DIM];
    policy.act(&obs, &mut got);
    // Reference: normalise by hand, then the shared forward pass.
    let normalized: Vec<f32> = obs
        .iter()
        .zip(&mean)
        .zip(&std)
        .map(|((o, m), s)| (o - m) / s)
        .collect();
    let mut want = [0.0; ACTION_DIM];
    let mut scratch = vec![0.0; mlp::scratch_len(&WIDTHS)];
    mlp::forward(
        &WIDTHS,
        Activation::Elu,
        &params,
        &normalized,
        &mut scratch,
        &mut want,
    )
    .unwrap();
    // The runtime runs the packed forward (same bits in every kernel, so the
    // portable one here); the dot-product reference sums in another order.
    let mut packed = vec![0.0; mlp::packed::packed_len(&WIDTHS)];
    mlp::packed::pack(&WIDTHS, &params, &mut packed).unwrap();
    let mut exact = [0.0; ACTION_DIM];
    let mut scratch = vec![0.0; mlp::packed::packed_scratch_len(&WIDTHS)];
    mlp::packed::forward_packed(
        mlp::packed::Kernel::PORTABLE,
        &WIDTHS,
        Activation::Elu,
        &packed,
        &normalized,
        &mut scratch,
        &mut exact,
    )
    .unwrap();
    assert_eq!(got, exact);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-5, "{g} vs {w}");
    }
    assert!(got.iter().any(|v| v.abs() > 1e-3));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corrupted_files_are_refused_with_the_path() {
    let dir = temp_dir("bad");
    let (path, ..) = write_policy(&dir, "p.bkp");
    let good = std::fs::read(&path).unwrap();

    let truncated = dir.join("truncated.bkp");
    std::fs::write(&truncated, &good[..good.len() / 2]).unwrap();
    let e = FrozenPolicy::load(&truncated).unwrap_err();
    assert!(
        matches!(
            e,
            PolicyLoadError::Invalid {
                source: PolicyError::Truncated { .. },
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("truncated.bkp"), "{e}");

    let flipped = dir.join("flipped.bkp");
    let mut b = good.clone();
    b[good.len() / 2] ^= 0x01;
    std::fs::write(&flipped, &b).unwrap();
    let e = FrozenPolicy::load(&flipped).unwrap_err();
    assert!(
        matches!(
            e,
            PolicyLoadError::Invalid {
                source: PolicyError::ChecksumMismatch { .. },
                ..
            }
        ),
        "{e}"
    );

    let e = FrozenPolicy::load(dir.join("absent.bkp")).unwrap_err();
    assert!(matches!(e, PolicyLoadError::Io { .. }), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_trained_checkpoint_exported_acts_in_the_runtime_as_in_the_trainer() {
    use bk_trainer::experiment::prior::export;
    use bk_trainer::learning::ppo::{Ppo, PpoConfig};
    // A learner with the paper's networks and a normaliser that has seen data.
    let cfg = PpoConfig {
        num_envs: 4,
        ..PpoConfig::paper()
    };
    let mut ppo = Ppo::new(cfg, OBS_DIM, ACTION_DIM);
    let rows: Vec<f32> = (0..64 * OBS_DIM)
        .map(|i| ((i * 7919) % 1000) as f32 * 0.003 - 1.2)
        .collect();
    ppo.normalizer.update(&rows);
    // perturb the actor so its outputs are not ~0
    for (i, p) in ppo.params.iter_mut().enumerate().take(200_000) {
        *p += ((i % 13) as f32 - 6.0) * 1e-3;
    }
    let task = bk_trainer::learning::imitation::default_task();
    let bytes = export(&ppo, &task).unwrap();
    let mut runtime = FrozenPolicy::from_bytes(&bytes).unwrap();
    assert_eq!(runtime.reference().len(), task.window.1 - task.window.0 + 1);
    let mut worst = 0.0f32;
    for k in 0..16 {
        let obs: Vec<f32> = rows[k * OBS_DIM..(k + 1) * OBS_DIM].to_vec();
        let trainer = ppo.act_mean(&obs);
        let mut a = [0.0f32; ACTION_DIM];
        runtime.act(&obs.clone().try_into().unwrap(), &mut a);
        for j in 0..ACTION_DIM {
            worst = worst.max((a[j] - trainer[j]).abs());
        }
        assert!(a.iter().any(|v| v.abs() > 1e-3));
    }
    assert!(worst < 1e-5, "largest difference {worst}");
}
