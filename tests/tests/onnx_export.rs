//! `bk-train export --onnx`: the shipped policies as ONNX models, run by
//! onnxruntime (where it is installed: `.ci/run` installs it), give the
//! runtime's own actions (`FrozenPolicy::act`, normalisation included) to 1e-5,
//! and the model passes ONNX's full checker.

use bk_runtime::FrozenPolicy;
use bk_shared::action::ACTION_DIM;
use bk_shared::observation::OBS_DIM;
use bk_tests::{python_module_available, workspace_bin};
use std::path::Path;
use std::process::Command;

const CHECK: &str = r#"
import sys, numpy as np, onnx, onnxruntime as ort
model_path, obs_path, out_path, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
onnx.checker.check_model(onnx.load(model_path), full_check=True)
opts = ort.SessionOptions()
opts.intra_op_num_threads = 1
s = ort.InferenceSession(model_path, opts, providers=["CPUExecutionProvider"])
obs = np.fromfile(obs_path, dtype="<f4").reshape(n, 105)
batched = s.run(None, {"obs": obs})[0]
single = np.concatenate([s.run(None, {"obs": obs[i:i + 1]})[0] for i in range(n)])
np.stack([batched, single]).astype("<f4").tofile(out_path)
"#;

fn observations(n: usize) -> Vec<[f32; OBS_DIM]> {
    // Deterministic, spread over a few units around the normaliser's mean.
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    (0..n)
        .map(|_| {
            std::array::from_fn(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 4.0
            })
        })
        .collect()
}

fn check_policy(policy: &Path, dir: &Path) {
    let onnx = dir.join("policy.onnx");
    let out = Command::new(workspace_bin("bk-train"))
        .args(["export", "--policy"])
        .arg(policy)
        .arg("--onnx")
        .arg(&onnx)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let n = 64;
    let obs = observations(n);
    let bytes: Vec<u8> = obs.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let (obs_path, out_path) = (dir.join("obs.f32"), dir.join("out.f32"));
    std::fs::write(&obs_path, bytes).unwrap();
    let run = Command::new("python3")
        .args(["-c", CHECK])
        .arg(&onnx)
        .arg(&obs_path)
        .arg(&out_path)
        .arg(n.to_string())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "onnxruntime: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let got: Vec<f32> = std::fs::read(&out_path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(got.len(), 2 * n * ACTION_DIM);
    let mut ours = FrozenPolicy::load(policy).unwrap();
    let mut worst = 0.0f32;
    for (i, o) in obs.iter().enumerate() {
        let mut a = [0.0f32; ACTION_DIM];
        ours.act(o, &mut a);
        for pass in 0..2 {
            let theirs = &got[(pass * n + i) * ACTION_DIM..(pass * n + i + 1) * ACTION_DIM];
            for (x, y) in a.iter().zip(theirs) {
                worst = worst.max((x - y).abs());
            }
        }
    }
    println!(
        "{}: onnxruntime vs the runtime's forward, {n} observations, batched and one by one: max |Δ| = {worst:e}",
        policy.display()
    );
    assert!(worst < 1e-5, "{}: max |Δ| {worst}", policy.display());
}

#[test]
fn the_shipped_policies_as_onnx_give_the_runtimes_actions() {
    if !python_module_available("onnxruntime", "pip install onnxruntime onnx") {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::temp_dir().join(format!("bk-onnx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for p in ["policies/banana_kick.bkp", "policies/prior.bkp"] {
        check_policy(&root.join(p), &dir);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
