//! Hostile input, fuzzed on the stable toolchain (issue 18): every reader of a
//! file or a frame that comes from outside — the policy file, the PPO
//! checkpoint, the deployment TOML, an MCAP recording, the responses and
//! motion CSVs, the URDF loader, the G1's DDS frames — fed seeded mutations of
//! real inputs.
//!
//! A structured mutation fuzzer, not coverage-guided: each input is the
//! `iteration`-th mutation of a seed under a seed number, so any finding is
//! reproduced from `(target, seed, iteration)` alone (`bk-fuzz --reproduce`).
//! Mutations: bit flips, random bytes, insertions, deletions, duplicated and
//! spliced ranges, truncation, interesting integers written over 1–8 bytes
//! (0, −1, 2³¹, 4 GiB, 2⁶⁴−1: length fields) and, for text, numbers replaced by
//! extreme ones (`NaN`, `1e999`, 20-digit integers) and lines dropped,
//! repeated or swapped. A finding is a panic, an input that takes more CPU time than
//! [`SLOW`], one whose transient allocation exceeds [`ALLOCATION_CAP`], or a
//! rejection whose message does not name the file.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The allocator the fuzzing binaries install: counts what is outstanding and
/// the peak since [`CountingAlloc::reset_peak`].
pub struct CountingAlloc;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static LARGEST: AtomicUsize = AtomicUsize::new(0);

/// Requests larger than this are refused (null: the process aborts, which
/// the parent reports); smaller ones over [`ALLOCATION_CAP`] are findings.
const REFUSE: usize = 8 << 30;

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > REFUSE {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded to the system allocator with the caller's layout.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = CURRENT.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
            LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) };
        CURRENT.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

impl CountingAlloc {
    /// Starts measuring one input: the peak restarts at what is outstanding.
    pub fn reset_peak() -> usize {
        let now = CURRENT.load(Ordering::Relaxed);
        PEAK.store(now, Ordering::Relaxed);
        LARGEST.store(0, Ordering::Relaxed);
        now
    }

    /// The peak outstanding bytes and the largest single request since the reset.
    pub fn peak() -> (usize, usize) {
        (
            PEAK.load(Ordering::Relaxed),
            LARGEST.load(Ordering::Relaxed),
        )
    }
}

/// Transient allocation per input above which it is a finding (the seeds
/// need a few MiB at most; a 4 GiB length field must not become 4 GiB).
pub const ALLOCATION_CAP: usize = 256 << 20;

/// An input that takes more than this of its thread's CPU time is a finding
/// (a loop that does not end, or work out of proportion) in the long
/// campaigns (`bk-fuzz`, libFuzzer). CPU time, not wall-clock: a fuzzer
/// paused or preempted on a busy machine is no finding. The test suite's
/// short campaign does not judge time at all (a test's result must not
/// depend on the machine's speed): it prints the slowest input.
pub const SLOW: Duration = Duration::from_secs(2);

/// The calling thread's CPU time so far.
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given, nothing else.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return Duration::ZERO;
    }
    Duration::new(
        ts.tv_sec.max(0) as u64,
        ts.tv_nsec.clamp(0, 999_999_999) as u32,
    )
}

/// How a target's inputs are mutated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Bytes.
    Binary,
    /// UTF-8 text (mutated as bytes and as text; fed lossily as UTF-8).
    Text,
}

/// One reader under test.
pub struct Target {
    /// Its name (`bk-fuzz --target NAME`).
    pub name: &'static str,
    /// What it reads.
    pub what: &'static str,
    /// How its inputs are mutated.
    pub shape: Shape,
    /// The path errors must name (the reader is told the input came from it).
    pub path: &'static str,
    /// Reads one input: `Ok` when accepted, `Err(message)` when rejected.
    pub run: fn(&[u8], &Path) -> Result<(), String>,
    /// Applied to every mutated input before it is read (a checksum made to
    /// match again, so that the reader's checks behind it are reached).
    pub fixup: fn(&mut Vec<u8>),
    /// The folder of `tests/fuzz/corpus/` that holds its seed inputs (its
    /// own folder, named after it, holds what coverage-guided fuzzing added).
    pub seeds: &'static str,
}

fn as_is(_: &mut Vec<u8>) {}

/// The policy file's trailing CRC-32, recomputed over what precedes it.
#[allow(clippy::ptr_arg)] // the fixup signature: some may grow the input
fn fix_policy_crc(b: &mut Vec<u8>) {
    if b.len() >= 4 {
        let n = b.len();
        let crc = bk_shared::crc::crc32(&b[..n - 4]);
        b[n - 4..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// The `LowState_` frame's trailing CRC (its last field, in the frame's byte
/// order) made to match the rest, when the frame decodes at all.
#[allow(clippy::ptr_arg)] // the fixup signature
fn fix_low_state_crc(b: &mut Vec<u8>) {
    if let Ok(frame) = bk_shared::unitree::LowState::from_cdr(b) {
        let crc = frame.compute_crc();
        let n = b.len();
        let big_endian = b[1] == 0;
        b[n - 4..].copy_from_slice(&if big_endian {
            crc.to_be_bytes()
        } else {
            crc.to_le_bytes()
        });
    }
}

/// `bk-g1-bridge`'s ingest of one `rt/lowstate` frame: decode, CRC,
/// finiteness, the remote's buttons.
fn bridge_low_state(b: &[u8], _: &Path) -> Result<(), String> {
    use bk_g1_bridge::translate::{Bridge, Settings};
    static SETTINGS: std::sync::OnceLock<Settings> = std::sync::OnceLock::new();
    let settings = SETTINGS.get_or_init(|| {
        let c = bk_firmware_config::DeploymentConfig::parse(bk_firmware_config::G1_TOML, "g1.toml")
            .expect("the embedded g1.toml parses");
        Settings::from_config(c.g1_bridge.as_ref().expect("g1.toml has [g1_bridge]"))
    });
    Bridge::new(settings.clone())
        .on_low_state(b, 1)
        .map(|_| ())
        .map_err(|e| format!("{e:?}"))
}

/// A scratch folder of this process for the targets that read files (tmpfs
/// where there is one: a write per input).
fn scratch() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let shm = Path::new("/dev/shm");
        let base = if shm.is_dir() {
            shm.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        let d = base.join(format!("bk-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(d.join("fuzz")).expect("a scratch folder");
        d
    })
}

/// `bk-record --recover`: the input as a file, rewritten complete; the
/// recovered file must itself recover with no damage and the same messages
/// (a panic otherwise: that is a finding, not a rejection).
fn recover_recording(b: &[u8], p: &Path) -> Result<(), String> {
    let input = scratch().join(p);
    std::fs::write(&input, b).map_err(|e| format!("{}: {e}", input.display()))?;
    let out = scratch().join("fuzz/recovered.mcap");
    let r = bk_tools::log::recover(&input, &out).map_err(|e| e.to_string())?;
    let again = bk_tools::log::recover(&out, &scratch().join("fuzz/again.mcap"))
        .unwrap_or_else(|e| panic!("the recovered file does not recover: {e}"));
    assert!(
        again.cut.is_none() && again.messages == r.messages && again.channels == r.channels,
        "recovering the recovered file changed it: {r:?} then {again:?}"
    );
    Ok(())
}

fn read_policy(b: &[u8], _: &Path) -> Result<(), String> {
    bk_runtime::FrozenPolicy::from_bytes(b)
        .map(|_| ())
        .map_err(|e| format!("fuzz/policy.bkp: {e}"))
}

fn text(b: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(b)
}

/// Every target.
pub fn targets() -> Vec<Target> {
    vec![
        Target {
            name: "policy",
            what: "frozen policy file (bk-runtime's loader)",
            shape: Shape::Binary,
            path: "fuzz/policy.bkp",
            run: read_policy,
            seeds: "policy",
            fixup: as_is,
        },
        Target {
            name: "policy-body",
            what: "frozen policy file, checksum made to match",
            shape: Shape::Binary,
            path: "fuzz/policy.bkp",
            run: read_policy,
            seeds: "policy",
            fixup: fix_policy_crc,
        },
        Target {
            name: "checkpoint",
            what: "PPO checkpoint (bk-train --resume / --init)",
            shape: Shape::Binary,
            path: "fuzz/checkpoint.bkppo",
            run: |b, p| {
                bk_trainer::learning::ppo::Ppo::from_bytes(b, p)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            },
            seeds: "checkpoint",
            fixup: as_is,
        },
        Target {
            name: "config",
            what: "deployment TOML (bk-firmware-config)",
            shape: Shape::Text,
            path: "fuzz/g1.toml",
            run: |b, p| {
                bk_firmware_config::DeploymentConfig::parse(&text(b), &p.display().to_string())
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            },
            seeds: "config",
            fixup: as_is,
        },
        Target {
            name: "recording",
            what: "MCAP recording (bk-replay's reader)",
            shape: Shape::Binary,
            path: "fuzz/run.mcap",
            run: |b, p| {
                bk_tools::log::read_from_bytes(p, b)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            },
            seeds: "recording",
            fixup: as_is,
        },
        Target {
            name: "responses",
            what: "responses CSV (bk-train score)",
            shape: Shape::Text,
            path: "fuzz/responses.csv",
            run: |b, p| {
                bk_trainer::evaluation::responses::ResponseTable::parse(
                    &text(b),
                    &p.display().to_string(),
                )
                .map(|_| ())
                .map_err(|e| e.to_string())
            },
            seeds: "responses",
            fixup: as_is,
        },
        Target {
            name: "motion",
            what: "robot motion CSV (bk-train kick --motion)",
            shape: Shape::Text,
            path: "fuzz/kick.csv",
            run: |b, p| {
                bk_trainer::motion::Motion::parse_robot_csv(&text(b), &p.display().to_string())
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            },
            seeds: "motion",
            fixup: as_is,
        },
        Target {
            name: "urdf",
            what: "URDF loader (bk-train's --urdf)",
            shape: Shape::Text,
            path: "fuzz/g1.urdf",
            run: |b, p| {
                let d = bk_trainer::model::description::RobotDescription::from_urdf_str(
                    &text(b),
                    &p.display().to_string(),
                )
                .map_err(|e| e.to_string())?;
                bk_trainer::model::Model::from_description(&d)
                    .map(|_| ())
                    .map_err(|e| format!("{}: {e}", p.display()))
            },
            seeds: "urdf",
            fixup: as_is,
        },
        Target {
            name: "lowstate",
            what: "the G1's LowState_ frame (bk-g1-bridge's ingest)",
            shape: Shape::Binary,
            path: "",
            run: bridge_low_state,
            seeds: "lowstate",
            fixup: as_is,
        },
        Target {
            name: "lowstate-crc",
            what: "the same, each mutant's CRC made to match",
            shape: Shape::Binary,
            path: "",
            run: bridge_low_state,
            seeds: "lowstate",
            fixup: fix_low_state_crc,
        },
        Target {
            name: "recover",
            what: "MCAP recovery (bk-record --recover), then its output's",
            shape: Shape::Binary,
            path: "fuzz/run.mcap",
            run: recover_recording,
            seeds: "recording",
            fixup: as_is,
        },
        Target {
            name: "lowcmd",
            what: "a LowCmd_ frame (bk-g1-sim's robot side)",
            shape: Shape::Binary,
            path: "",
            run: |b, _| {
                bk_shared::unitree::LowCmd::from_cdr(b)
                    .map(|_| ())
                    .map_err(|e| format!("{e:?}"))
            },
            seeds: "lowcmd",
            fixup: as_is,
        },
    ]
}

/// The committed corpus of target `name`: its seeds folder
/// `tests/fuzz/corpus/<seeds>/` (inputs made by our writers, findings kept as
/// regressions) and its own `tests/fuzz/corpus/<name>/` (what coverage-guided
/// fuzzing added, `tests/fuzz/README.md`), plus the URDFs of the project data
/// folder for `urdf` (third-party files, not committed).
pub fn corpus(name: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let seeds = targets()
        .into_iter()
        .find(|t| t.name == name)
        .map_or(name, |t| t.seeds);
    let mut folders = vec![root.join(seeds)];
    if seeds != name {
        folders.push(root.join(name));
    }
    let mut files: Vec<PathBuf> = folders
        .iter()
        .flat_map(|dir| {
            std::fs::read_dir(dir)
                .map(|d| d.flatten().map(|e| e.path()).collect::<Vec<_>>())
                .unwrap_or_default()
        })
        .collect();
    if name == "urdf"
        && let Some(g1) = crate::shared_file("robots/g1")
    {
        files.extend(
            std::fs::read_dir(g1)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "urdf")),
        );
    }
    files.sort();
    files
        .into_iter()
        .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
        .collect()
}

/// SplitMix64: the fuzzer's only source of chance.
#[derive(Clone, Debug)]
pub struct Chance(u64);

impl Chance {
    /// The stream of `(seed, iteration)`.
    pub fn new(seed: u64, iteration: u64) -> Chance {
        let mut c = Chance(seed ^ iteration.wrapping_mul(0xD1B5_4A32_D192_ED03));
        c.bits();
        c
    }

    /// The next 64 bits.
    pub fn bits(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.bits() % n.max(1) as u64) as usize
    }
}

const INTERESTING: [u64; 12] = [
    0,
    1,
    0x7f,
    0x80,
    0xff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    1 << 32,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
];

const EXTREME_NUMBERS: [&str; 10] = [
    "NaN",
    "inf",
    "-inf",
    "1e999",
    "-1e309",
    "0",
    "-0",
    "99999999999999999999",
    "-9223372036854775809",
    "1e-400",
];

/// The `iteration`-th input of `seed` for a target of `shape` with `seeds`:
/// one seed picked, 1–8 mutations stacked on it.
pub fn input(shape: Shape, seeds: &[Vec<u8>], seed: u64, iteration: u64) -> Vec<u8> {
    let mut c = Chance::new(seed, iteration);
    let mut b = seeds[c.below(seeds.len())].clone();
    let n = 1 + c.below(8);
    for _ in 0..n {
        if shape == Shape::Text && c.below(2) == 0 {
            mutate_text(&mut b, &mut c);
        } else {
            mutate_bytes(&mut b, seeds, &mut c);
        }
    }
    b
}

fn mutate_bytes(b: &mut Vec<u8>, seeds: &[Vec<u8>], c: &mut Chance) {
    let len = b.len();
    match c.below(9) {
        0 if len > 0 => {
            let i = c.below(len);
            b[i] ^= 1 << c.below(8);
        }
        1 if len > 0 => {
            let i = c.below(len);
            b[i] = c.bits() as u8;
        }
        2 => {
            let i = c.below(len + 1);
            let k = 1 + c.below(16);
            let bytes: Vec<u8> = (0..k).map(|_| c.bits() as u8).collect();
            b.splice(i..i, bytes);
        }
        3 if len > 0 => {
            let i = c.below(len);
            let k = 1 + c.below((len - i).min(64));
            b.drain(i..i + k);
        }
        4 if len > 0 => {
            // a range repeated in place
            let i = c.below(len);
            let k = 1 + c.below((len - i).min(256));
            let r: Vec<u8> = b[i..i + k].to_vec();
            let at = c.below(len + 1);
            b.splice(at..at, r);
        }
        5 => {
            // spliced from another seed
            let o = &seeds[c.below(seeds.len())];
            if !o.is_empty() {
                let i = c.below(o.len());
                let k = 1 + c.below((o.len() - i).min(512));
                let at = c.below(len + 1);
                b.splice(at..at, o[i..i + k].iter().copied());
            }
        }
        6 if len > 0 => b.truncate(c.below(len)),
        _ if len > 0 => {
            // an interesting integer over 1, 2, 4 or 8 bytes, either endianness
            let w = [1usize, 2, 4, 8][c.below(4)];
            if len >= w {
                let i = c.below(len - w + 1);
                let v = INTERESTING[c.below(INTERESTING.len())];
                // now and then one or two off it (a length just past the end)
                let v = v.wrapping_sub(c.bits() % 3);
                let bytes = if c.below(2) == 0 {
                    v.to_le_bytes()
                } else {
                    v.to_be_bytes()
                };
                b[i..i + w].copy_from_slice(&bytes[..w]);
            }
        }
        _ => b.push(c.bits() as u8),
    }
}

fn mutate_text(b: &mut Vec<u8>, c: &mut Chance) {
    let s = String::from_utf8_lossy(b).into_owned();
    let mut lines: Vec<String> = s.split('\n').map(str::to_string).collect();
    if lines.is_empty() {
        return;
    }
    let l = c.below(lines.len());
    match c.below(5) {
        0 => {
            lines.remove(l);
        }
        1 => {
            let dup = lines[l].clone();
            let k = 1 + c.below(3);
            for _ in 0..k {
                lines.insert(l, dup.clone());
            }
        }
        2 => {
            let m = c.below(lines.len());
            lines.swap(l, m);
        }
        _ => {
            // a number in the line replaced by an extreme one
            let line = &lines[l];
            let starts: Vec<usize> = line
                .char_indices()
                .filter(|&(i, ch)| {
                    (ch.is_ascii_digit() || ch == '-')
                        && line[..i]
                            .chars()
                            .last()
                            .is_none_or(|p| !p.is_ascii_alphanumeric() && p != '.')
                })
                .map(|(i, _)| i)
                .collect();
            if !starts.is_empty() {
                let i = starts[c.below(starts.len())];
                let end = line[i + 1..]
                    .find(|ch: char| {
                        !(ch.is_ascii_digit() || ch == '.' || ch == 'e' || ch == '-' || ch == '+')
                    })
                    .map_or(line.len(), |k| i + 1 + k);
                let repl = EXTREME_NUMBERS[c.below(EXTREME_NUMBERS.len())];
                lines[l] = format!("{}{}{}", &line[..i], repl, &line[end..]);
            }
        }
    }
    *b = lines.join("\n").into_bytes();
}

/// What went wrong with one input.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// Target.
    pub target: &'static str,
    /// Seed and iteration that reproduce it.
    pub seed: u64,
    /// Iteration.
    pub iteration: u64,
    /// What happened.
    pub what: String,
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} (reproduce: bk-fuzz --target {} --seed {} --reproduce {} OUT)",
            self.target, self.what, self.target, self.seed, self.iteration
        )
    }
}

/// A campaign's figures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Campaign {
    /// Inputs run.
    pub executions: u64,
    /// Accepted by the reader.
    pub accepted: u64,
    /// Rejected with an error.
    pub rejected: u64,
    /// The slowest input.
    pub slowest: Duration,
    /// The largest transient allocation of one input, bytes.
    pub peak_bytes: usize,
    /// The findings.
    pub findings: Vec<Finding>,
    /// Wall-clock of the campaign.
    pub elapsed: Duration,
}

/// What a reader made of one input.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome<'a> {
    /// Read.
    Accepted,
    /// Refused, with this message.
    Rejected(&'a str),
    /// Panicked, with this message.
    Panicked(String),
}

/// The findings of one input (empty: none): a panic, a rejection that does not
/// name the file or says nothing, a transient allocation over
/// [`ALLOCATION_CAP`], a run over `slow` of CPU time. The one judgement of the
/// stable campaigns and of coverage-guided fuzzing ([`fuzz_one`]).
pub fn judge(
    target: &Target,
    outcome: &Outcome<'_>,
    took: Duration,
    slow: Option<Duration>,
    transient: usize,
    largest: usize,
) -> Vec<String> {
    let mut found = Vec::new();
    match outcome {
        Outcome::Accepted => {}
        Outcome::Rejected(msg) => {
            if !target.path.is_empty() && !msg.contains(target.path) {
                found.push(format!("the rejection does not name the file: {msg}"));
            } else if msg.trim().is_empty() {
                found.push("an empty error message".into());
            }
        }
        Outcome::Panicked(msg) => found.push(format!("panicked: {msg}")),
    }
    if transient > ALLOCATION_CAP || largest > ALLOCATION_CAP {
        found.push(format!(
            "allocated {transient} bytes (largest request {largest})"
        ));
    }
    if slow.is_some_and(|slow| took > slow) {
        found.push(format!("took {took:?} of CPU time"));
    }
    found
}

/// One input of coverage-guided fuzzing (`tests/fuzz/`, libFuzzer): target
/// `name`'s fixup, its reader, then [`judge`]; any finding panics, which
/// libFuzzer keeps as a crash. The binary must install [`CountingAlloc`].
pub fn fuzz_one(name: &str, data: &[u8]) {
    static TARGETS: std::sync::OnceLock<Vec<Target>> = std::sync::OnceLock::new();
    let t = TARGETS
        .get_or_init(targets)
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no fuzz target {name}"));
    let mut b = data.to_vec();
    (t.fixup)(&mut b);
    let base = CountingAlloc::reset_peak();
    let t0 = thread_cpu_time();
    let r = (t.run)(&b, Path::new(t.path));
    let took = thread_cpu_time().saturating_sub(t0);
    let (peak, largest) = CountingAlloc::peak();
    let outcome = match &r {
        Ok(()) => Outcome::Accepted,
        Err(msg) => Outcome::Rejected(msg),
    };
    let found = judge(
        t,
        &outcome,
        took,
        Some(SLOW),
        peak.saturating_sub(base),
        largest,
    );
    assert!(found.is_empty(), "{name}: {}", found.join("; "));
}

/// Runs `iterations` inputs of `target` from `first` on, under `seed`;
/// an input over `slow` of CPU time is a finding (`None`: time is not
/// judged). `seeds` must not be empty. Panics are caught (and silenced) per
/// input.
pub fn campaign(
    target: &Target,
    seeds: &[Vec<u8>],
    seed: u64,
    first: u64,
    iterations: u64,
    slow: Option<Duration>,
    mut progress: impl FnMut(u64),
) -> Campaign {
    let path = Path::new(target.path);
    let mut out = Campaign::default();
    let t0 = Instant::now();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for it in first..first + iterations {
        let mut b = input(target.shape, seeds, seed, it);
        (target.fixup)(&mut b);
        let base = CountingAlloc::reset_peak();
        let t = thread_cpu_time();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (target.run)(&b, path)));
        let took = thread_cpu_time().saturating_sub(t);
        let (peak, largest) = CountingAlloc::peak();
        let transient = peak.saturating_sub(base);
        out.executions += 1;
        out.slowest = out.slowest.max(took);
        out.peak_bytes = out.peak_bytes.max(transient);
        let outcome = match &r {
            Ok(Ok(())) => {
                out.accepted += 1;
                Outcome::Accepted
            }
            Ok(Err(msg)) => {
                out.rejected += 1;
                Outcome::Rejected(msg)
            }
            Err(p) => Outcome::Panicked(
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default(),
            ),
        };
        let found = judge(target, &outcome, took, slow, transient, largest);
        out.findings.extend(found.into_iter().map(|what| Finding {
            target: target.name,
            seed,
            iteration: it,
            what,
        }));
        if it % 1000 == 0 {
            progress(it - first);
        }
    }
    std::panic::set_hook(hook);
    out.elapsed = t0.elapsed();
    out
}

/// Writes the seed corpus into `dir/<target>/`: real inputs made by the
/// project's own writers (a small policy file and checkpoint, the deployment
/// configurations, a short recording by the recorder's file writer, responses
/// and motion CSVs, LowState_ and LowCmd_ frames). The URDFs are read from
/// the project data folder at run time instead (not ours to commit).
pub fn write_seed_corpus(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    use bk_shared::ipc::{JointCommand, LowState, Message, RuntimeStatus, SimTruth, TickRecord};
    let mut written = Vec::new();
    let mut put = |target: &str, name: &str, bytes: &[u8]| -> std::io::Result<()> {
        let d = dir.join(target);
        std::fs::create_dir_all(&d)?;
        let p = d.join(name);
        std::fs::write(&p, bytes)?;
        written.push(p);
        Ok(())
    };
    let reference = [bk_shared::joints::DEFAULT_POSE; 4];
    let policy = bk_runtime::policy::synthetic_policy_bytes(
        &[bk_shared::observation::OBS_DIM, 16, bk_shared::ACTION_DIM],
        bk_shared::ActionOrigin::ReferencePose,
        Some((50.0, &reference)),
        7,
        0.1,
    )
    .map_err(std::io::Error::other)?;
    put("policy", "small.bkp", &policy)?;
    let cfg = bk_trainer::learning::ppo::PpoConfig {
        actor_hidden: vec![8],
        critic_hidden: vec![8],
        ..bk_trainer::learning::ppo::PpoConfig::cpu()
    };
    let ppo = bk_trainer::learning::ppo::Ppo::new(
        cfg,
        bk_shared::observation::OBS_DIM,
        bk_shared::ACTION_DIM,
    );
    let tmp = std::env::temp_dir().join(format!("bk-fuzz-ck-{}.bkppo", std::process::id()));
    ppo.save(&tmp)?;
    put("checkpoint", "small.bkppo", &std::fs::read(&tmp)?)?;
    let _ = std::fs::remove_file(&tmp);
    put("config", "g1.toml", bk_firmware_config::G1_TOML.as_bytes())?;
    put(
        "config",
        "g1-sim.toml",
        bk_firmware_config::G1_SIM_TOML.as_bytes(),
    )?;
    // A short recording: every raw and JSON channel, the 3-D views.
    let rec = std::env::temp_dir().join(format!("bk-fuzz-rec-{}.mcap", std::process::id()));
    let services = bk_firmware_config::ServiceNames::under("bk_fuzz");
    let mut f = bk_tools::record::McapFile::create(
        &rec,
        &services,
        bk_tools::record::Durability {
            flush_every: Duration::from_secs(3600),
            chunk_bytes: 8 << 10,
        },
    )
    .map_err(std::io::Error::other)?;
    for k in 1..=12u64 {
        let t = k * 5_000_000;
        let mut r = TickRecord::new();
        (r.sequence, r.deadline_ns, r.now_ns) = (k, t, t + 1000);
        let mut c = JointCommand::new();
        (c.sequence, c.timestamp_ns) = (k, t);
        let mut l = LowState::new();
        (l.sequence, l.timestamp_ns) = (k, t);
        let mut s = RuntimeStatus::new();
        (s.sequence, s.timestamp_ns) = (k, t);
        let mut truth = SimTruth::new();
        truth.timestamp_ns = t;
        use crate::fuzz::record_kind as kind;
        for (kd, bytes) in [
            (kind::TICK, r.as_bytes()),
            (kind::COMMAND, c.as_bytes()),
            (kind::LOW, l.as_bytes()),
            (kind::STATUS, s.as_bytes()),
            (kind::TRUTH, truth.as_bytes()),
        ] {
            f.write(kd, bytes, t).map_err(std::io::Error::other)?;
        }
        f.write_views(&truth, &[[0.0; 3]], Some(&l.joint_pos), t)
            .map_err(std::io::Error::other)?;
    }
    f.finish().map_err(std::io::Error::other)?;
    put("recording", "short.mcap", &std::fs::read(&rec)?)?;
    let _ = std::fs::remove_file(&rec);
    use bk_trainer::rise::response::Response;
    let rows: Vec<(u64, u64, Response)> = (0..6)
        .map(|i| {
            let x = i as f64;
            (
                1,
                i,
                Response::new(0.05 + 0.01 * x, 7.5 - x, 11.0 + x, 8.7, 0.9, i % 5 != 4),
            )
        })
        .collect();
    put(
        "responses",
        "six.csv",
        bk_trainer::evaluation::responses::ResponseTable::to_csv(&rows).as_bytes(),
    )?;
    let kick = bk_trainer::motion::Motion::embedded_kick();
    put(
        "motion",
        "kick.robot.csv",
        bk_trainer::motion::retarget::to_robot_csv(&kick).as_bytes(),
    )?;
    let mut low = bk_shared::unitree::LowState {
        tick: 5,
        ..Default::default()
    };
    low.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0];
    put("lowstate", "standing.cdr", &low.with_crc().to_cdr())?;
    let mut cmd = bk_shared::unitree::LowCmd::default();
    cmd.motor_cmd[0].mode = 1;
    cmd.motor_cmd[0].kp = 40.0;
    put("lowcmd", "one-motor.cdr", &cmd.with_crc().to_cdr())?;
    Ok(written)
}

/// The recorder's message kinds the corpus writes.
mod record_kind {
    use bk_tools::channels::Kind;
    pub const TICK: Kind = Kind::TickRecord;
    pub const COMMAND: Kind = Kind::JointCommand;
    pub const LOW: Kind = Kind::LowState;
    pub const STATUS: Kind = Kind::RuntimeStatus;
    pub const TRUTH: Kind = Kind::SimTruth;
}
