//! `bk-train` writes the same bytes for the same arguments across a change of
//! the code's layout: a small `prior`, an `adapt` from it and a `compare` of
//! RISE and the direct fine-tune, each file's contents (the seconds measured
//! taken out, as in the kill/resume test) hashed and checked against
//! `tests/golden/bk-train-small.txt`, written before the trainer was laid
//! out by concept (issue 39).
//!
//! The network's products (`gemm`) are summed in an order that depends on the
//! CPU's vector width, so the hashes hold for the CPU features named in the
//! file's first line; on another CPU the test says SKIPPED and why. To write
//! the file anew (only when a change is *meant* to change the bytes):
//! `BK_GOLDEN_WRITE=1 cargo test -p bk-trainer --test same_bytes`.

mod common;

use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

const GOLDEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/golden/bk-train-small.txt"
);

/// The CPU features the hashes depend on.
fn cpu_key() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let f = |on: bool, name: &str| {
            if on {
                name.to_string()
            } else {
                format!("no-{name}")
            }
        };
        format!(
            "x86_64 {} {} {}",
            f(std::is_x86_feature_detected!("avx512f"), "avx512f"),
            f(std::is_x86_feature_detected!("avx2"), "avx2"),
            f(std::is_x86_feature_detected!("fma"), "fma"),
        )
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH.to_string()
    }
}

/// FNV-1a, 64 bits: a fingerprint, not a security property.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn bk_train(cwd: &Path, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_bk-train"))
        .args(args)
        .current_dir(cwd)
        .env("RUST_BACKTRACE", "0")
        .env_remove(bk_trainer::files::durable::STOP_AT_WRITES_ENV)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "bk-train {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_small_prior_adapt_and_compare_write_the_recorded_bytes() {
    let dir = std::env::temp_dir().join(format!("bk-same-bytes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let small = ["--inner", "1", "--bank", "4"];
    bk_train(
        &dir,
        &[
            "prior",
            "--out",
            "prior",
            "--iterations",
            "6",
            "--envs",
            "8",
            "--steps-per-env",
            "12",
            "--minibatches",
            "2",
        ],
    );
    let init = ["--checkpoint", "prior/checkpoint.bkppo"];
    bk_train(
        &dir,
        &[
            &["adapt", "--out", "adapt", "--budget", "3"][..],
            &init,
            &small,
        ]
        .concat(),
    );
    bk_train(
        &dir,
        &[
            &[
                "compare",
                "--out",
                "compare",
                "--methods",
                "rise,direct",
                "--seeds",
                "1",
                "--budget",
                "2",
                "--contexts",
                "3",
            ][..],
            &init,
            &small,
        ]
        .concat(),
    );
    let mut text = format!("# cpu: {}\n", cpu_key());
    for (path, bytes) in common::contents(&dir) {
        writeln!(text, "{} {:016x}", path.display(), fnv1a(&bytes)).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
    if std::env::var_os("BK_GOLDEN_WRITE").is_some() {
        std::fs::write(GOLDEN, &text).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(GOLDEN).unwrap();
    let recorded_cpu = golden.lines().next().unwrap_or("");
    if recorded_cpu != text.lines().next().unwrap() {
        println!(
            "SKIPPED: the hashes were recorded on `{recorded_cpu}`, this CPU is `{}`",
            cpu_key()
        );
        return;
    }
    assert!(
        golden == text,
        "bk-train's bytes changed:\n--- recorded\n{golden}\n--- now\n{text}"
    );
}
