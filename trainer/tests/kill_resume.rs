//! `bk-train prior`, `adapt` and `compare` killed with a real SIGKILL at
//! seeded random moments (a checkpoint being written among them), resumed
//! until they finish: every file a run produces is the same as an
//! uninterrupted run's, byte for byte, but for the seconds it measured
//! (issue 18).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A small seeded generator (SplitMix64) for the kill times.
struct Times(u64);

impl Times {
    fn next_ms(&mut self, lo: u64, hi: u64) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        lo + (z ^ (z >> 31)) % (hi - lo)
    }
}

fn bk_train(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bk-train"));
    c.args(args)
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn run_to_end(args: &[&str]) {
    let out = bk_train(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Starts `args` over and over, each time killing it (SIGKILL) after a random
/// `lo..hi` ms unless it finished first, `max_kills` times at most (then it
/// runs to the end: drawing the figures takes longer than `hi`); returns how
/// many times it was killed.
fn kill_until_done(args: &[&str], seed: u64, lo: u64, hi: u64, max_kills: u32) -> u32 {
    let out = args
        .windows(2)
        .find(|w| w[0] == "--out")
        .map(|w| PathBuf::from(w[1]))
        .expect("--out");
    let mut times = Times(seed);
    let mut kills = 0;
    let mut in_writes = 0;
    loop {
        let mut child = bk_train(args).spawn().unwrap();
        let after = if kills < max_kills {
            Duration::from_millis(times.next_ms(lo, hi))
        } else {
            Duration::from_secs(600)
        };
        let t0 = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                let mut err = String::new();
                if let Some(mut e) = child.stderr.take() {
                    std::io::Read::read_to_string(&mut e, &mut err).unwrap();
                }
                assert!(status.success(), "after {kills} kills: {status}\n{err}");
                println!(
                    "{}: {in_writes} of {kills} kills during a file's write",
                    args[0]
                );
                return kills;
            }
            if t0.elapsed() >= after {
                // SIGKILL: nothing of the process runs after it.
                child.kill().unwrap();
                child.wait().unwrap();
                kills += 1;
                in_writes += after_kill(&out);
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Starts `args` `n` times, each time killing it (SIGKILL) the moment a file
/// of `--out` is being written (its `.part` is there); returns the kills that
/// caught one.
fn kill_during_writes(args: &[&str], n: u32) -> u32 {
    let out = args
        .windows(2)
        .find(|w| w[0] == "--out")
        .map(|w| PathBuf::from(w[1]))
        .expect("--out");
    let mut caught = 0;
    for _ in 0..n {
        let mut child = bk_train(args).spawn().unwrap();
        let t0 = Instant::now();
        loop {
            let writing = std::fs::read_dir(&out).is_ok_and(|d| {
                d.flatten()
                    .any(|e| e.file_name().to_string_lossy().ends_with(".part"))
            });
            if writing || t0.elapsed() > Duration::from_secs(60) {
                child.kill().unwrap();
                child.wait().unwrap();
                caught += after_kill(&out);
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
        }
    }
    caught
}

/// Every file a resume reads is whole after a kill: each checkpoint loads and
/// each JSON file parses. Returns 1 if the kill caught a file being written
/// (its `.part` was left beside it), else 0.
fn after_kill(dir: &Path) -> u32 {
    let mut caught = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                stack.push(p);
            } else if name.ends_with(".part") {
                caught = 1;
            } else if name.ends_with(".bkppo") {
                bk_trainer::ppo::Ppo::load(&p)
                    .unwrap_or_else(|e| panic!("after a kill, {}: {e}", p.display()));
            } else if name.ends_with(".json") {
                let text = std::fs::read(&p).unwrap();
                serde_json::from_slice::<serde_json::Value>(&text)
                    .unwrap_or_else(|e| panic!("after a kill, {}: {e}", p.display()));
            }
        }
    }
    caught
}

/// Every file under `dir` (relative path → bytes), with what measures seconds
/// taken out: JSON keys ending in `_s` (and `seconds`), the CSV logs'
/// `collect_s` / `update_s` columns, and the wall-clock lines of the
/// comparison's tables (`seed 1: 1 s + 0 s; …`, `cached` when resumed).
/// Figures and reports are drawn from these files, so they are left out.
fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
                continue;
            }
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if name.ends_with(".png") || name.ends_with(".svg") || name == "report.html" {
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            let bytes = if name.ends_with(".json") {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                strip_seconds(&mut v);
                serde_json::to_vec_pretty(&v).unwrap()
            } else if name == "log.csv" {
                let text = String::from_utf8(bytes).unwrap();
                let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
                let keep: Vec<usize> = (0..header.len())
                    .filter(|&i| !header[i].ends_with("_s"))
                    .collect();
                text.lines()
                    .map(|l| {
                        let f: Vec<&str> = l.split(',').collect();
                        keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",")
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes()
            } else if name == "eval.seconds" {
                // Wall-clock: compared for being there and being a number.
                let text = String::from_utf8(bytes).unwrap();
                assert!(
                    text.trim().parse::<f64>().is_ok(),
                    "{}: {text}",
                    p.display()
                );
                Vec::new()
            } else if name == "tables.txt" {
                let text = String::from_utf8(bytes).unwrap();
                text.lines()
                    .filter(|l| !(l.contains(" seed ") && l.contains(" s + ")))
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes()
            } else {
                bytes
            };
            out.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
        }
    }
    fn strip_seconds(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !(k.ends_with("_s") || k == "seconds"));
                m.values_mut().for_each(strip_seconds);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip_seconds),
            _ => {}
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn assert_same(a: &Path, b: &Path) {
    let (x, y) = (contents(a), contents(b));
    assert_eq!(
        x.keys().collect::<Vec<_>>(),
        y.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (k, v) in &x {
        assert!(
            v == &y[k],
            "{} differs between {} and {}",
            k.display(),
            a.display(),
            b.display()
        );
    }
}

#[test]
fn prior_adapt_and_compare_killed_at_random_resume_to_the_same_bytes() {
    let dir = std::env::temp_dir().join(format!("bk-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = |p: &str| dir.join(p).to_str().unwrap().to_string();
    // Prior: 12 iterations, a checkpoint after each.
    let prior = |out: &str, resume: bool| {
        let mut a = vec![
            "prior".to_string(),
            "--out".into(),
            out.to_string(),
            "--iterations".into(),
            "12".into(),
            "--checkpoint-every".into(),
            "1".into(),
            "--envs".into(),
            "8".into(),
            "--steps-per-env".into(),
            "12".into(),
            "--minibatches".into(),
            "2".into(),
        ];
        if resume {
            a.push("--resume".into());
        }
        a
    };
    let (pa, pb) = (path("prior-a"), path("prior-b"));
    let args = prior(&pa, false);
    run_to_end(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let args = prior(&pb, true);
    let caught = kill_during_writes(&args.iter().map(String::as_str).collect::<Vec<_>>(), 4);
    println!("prior: {caught} of 4 kills aimed at a write caught one");
    assert!(caught >= 1, "no kill caught a write");
    let kills = kill_until_done(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        1,
        50,
        900,
        10,
    );
    println!("prior: killed {kills} times");
    assert!(kills >= 3, "{kills} kills");
    assert_same(Path::new(&pa), Path::new(&pb));

    // Adapt (RISE) from that prior: 4 rounds of one iteration.
    let ck = format!("{pa}/checkpoint.bkppo");
    let small = ["--prior", &ck, "--inner", "1", "--bank", "4"];
    let adapt = |out: &str| {
        let mut a = vec!["adapt", "--out", out, "--budget", "4", "--resume"];
        a.extend(small);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let (aa, ab) = (path("adapt-a"), path("adapt-b"));
    run_to_end(&adapt(&aa).iter().map(String::as_str).collect::<Vec<_>>());
    let caught = kill_during_writes(
        &adapt(&ab).iter().map(String::as_str).collect::<Vec<_>>(),
        4,
    );
    println!("adapt: {caught} of 4 kills aimed at a write caught one");
    assert!(caught >= 1, "no kill caught a write");
    let kills = kill_until_done(
        &adapt(&ab).iter().map(String::as_str).collect::<Vec<_>>(),
        2,
        50,
        1500,
        8,
    );
    println!("adapt: killed {kills} times");
    assert!(kills >= 2, "{kills} kills");
    assert_same(Path::new(&aa), Path::new(&ab));

    // Compare: RISE and direct, one seed, terminal evaluation on 3 contexts.
    let compare = |out: &str| {
        let mut a = vec![
            "compare",
            "--out",
            out,
            "--methods",
            "rise,direct",
            "--seeds",
            "1",
            "--budget",
            "2",
            "--contexts",
            "3",
        ];
        a.extend(small);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let (ca, cb) = (path("compare-a"), path("compare-b"));
    run_to_end(&compare(&ca).iter().map(String::as_str).collect::<Vec<_>>());
    let kills = kill_until_done(
        &compare(&cb).iter().map(String::as_str).collect::<Vec<_>>(),
        3,
        50,
        1500,
        8,
    );
    println!("compare: killed {kills} times");
    assert!(kills >= 2, "{kills} kills");
    assert_same(Path::new(&ca), Path::new(&cb));
    let _ = std::fs::remove_dir_all(&dir);
}
