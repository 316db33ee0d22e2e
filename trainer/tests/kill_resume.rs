//! `bk-train prior`, `adapt` and `compare` killed with a real SIGKILL at
//! seeded random points of their progress (inside a file's write, at a
//! write's end, and at a random moment between two writes), resumed until they
//! finish: every file a run produces is the same as an uninterrupted run's,
//! byte for byte, but for the seconds it measured (issues 18 and 38).
//!
//! The kills are placed by progress, not by the clock: the runs are started
//! with [`bk_trainer::files::durable::STOP_AT_WRITES_ENV`], so each durable write
//! stops the process twice (its `.part` written, and renamed into place) and
//! this test, waiting for the stops, decides at each one whether to let the
//! run go on or to kill it. How many kills land, and where, is fixed by the
//! seed and by the run's own writes, whatever the machine's speed.

mod common;

use common::assert_same;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A small seeded generator (SplitMix64) for the kill points.
struct Draws(u64);

impl Draws {
    /// A number in `lo..=hi`.
    fn between(&mut self, lo: u64, hi: u64) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        lo + (z ^ (z >> 31)) % (hi - lo + 1)
    }
}

fn bk_train(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bk-train"));
    c.args(args)
        .env("RUST_BACKTRACE", "0")
        .env_remove(bk_trainer::files::durable::STOP_AT_WRITES_ENV)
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

fn out_dir(args: &[&str]) -> PathBuf {
    args.windows(2)
        .find(|w| w[0] == "--out")
        .map(|w| PathBuf::from(w[1]))
        .expect("--out")
}

/// A run started with its durable writes as stop points; its standard error
/// goes to a file beside the run folder (a pipe nobody reads could block it).
struct Stopping {
    pid: libc::pid_t,
    err: PathBuf,
}

/// What `waitpid` said of a [`Stopping`] run.
enum Event {
    /// Stopped at its next stop point.
    Stopped,
    /// Gone, with its raw wait status.
    Ended(libc::c_int),
    /// Still running (only when not waiting).
    Running,
}

impl Stopping {
    fn start(args: &[&str]) -> Stopping {
        let out = out_dir(args);
        let err = out.with_extension("stderr");
        let child = bk_train(args)
            .env(bk_trainer::files::durable::STOP_AT_WRITES_ENV, "1")
            .stderr(std::fs::File::create(&err).unwrap())
            .spawn()
            .unwrap();
        // Reaped through waitpid below, never through `child`.
        let pid = child.id() as libc::pid_t;
        std::mem::forget(child);
        Stopping { pid, err }
    }

    fn event(&self, wait: bool) -> Event {
        let flags = libc::WUNTRACED | if wait { 0 } else { libc::WNOHANG };
        let mut status = 0;
        loop {
            // SAFETY: waitpid on our own child, into a local.
            let r = unsafe { libc::waitpid(self.pid, &mut status, flags) };
            if r == -1 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted
            {
                continue;
            }
            assert!(r != -1, "waitpid: {}", std::io::Error::last_os_error());
            return if r == 0 {
                Event::Running
            } else if libc::WIFSTOPPED(status) {
                Event::Stopped
            } else {
                Event::Ended(status)
            };
        }
    }

    fn signal(&self, sig: libc::c_int) {
        // SAFETY: kill(2) on our own child, not yet reaped.
        assert_eq!(unsafe { libc::kill(self.pid, sig) }, 0, "kill {sig}");
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// SIGKILL now, and reap it: it must die of that signal. (A stop it
    /// reached just before the kill, not yet reported, is reported first.)
    fn kill(self) {
        self.signal(libc::SIGKILL);
        loop {
            match self.event(true) {
                Event::Ended(s) => {
                    assert!(
                        libc::WIFSIGNALED(s) && libc::WTERMSIG(s) == libc::SIGKILL,
                        "not killed: status {s}\n{}",
                        self.stderr()
                    );
                    return;
                }
                Event::Stopped => continue,
                Event::Running => unreachable!("waited"),
            }
        }
    }

    /// A run that ended on its own: it must have succeeded.
    fn ended(&self, status: libc::c_int, what: &str) {
        assert!(
            libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
            "{what}: status {status}\n{}",
            self.stderr()
        );
    }
}

/// Runs `args` uninterrupted through its stop points (each continued at
/// once); returns how many it passed: twice the run's durable writes.
fn count_stops(args: &[&str]) -> u64 {
    let run = Stopping::start(args);
    let mut stops = 0;
    loop {
        match run.event(true) {
            Event::Stopped => {
                stops += 1;
                run.signal(libc::SIGCONT);
            }
            Event::Ended(s) => {
                run.ended(s, "an uncut run");
                return stops;
            }
            Event::Running => unreachable!("waited"),
        }
    }
}

/// Where one kill lands.
#[derive(Clone, Copy, Debug)]
enum Cut {
    /// At stop `k` itself: inside a write when `k` is odd (its `.part` is
    /// there, the rename not done), at a write's end when it is even.
    AtStop(u64),
    /// Continued from stop `k`, then killed after the given time or at the
    /// next stop, whichever comes first: somewhere between two writes.
    After(u64, Duration),
}

/// Starts `args` once for each cut, killing it (SIGKILL) where the cut says,
/// then lets it run to the end without stop points. Every kill lands before
/// the run could finish, by construction (see [`cuts`]). Returns, for each
/// kill, the `.part` files in the folder after it (the write it cut, and any
/// an earlier kill left that no run has rewritten since).
fn kill_at(args: &[&str], cuts: &[Cut]) -> Vec<Vec<String>> {
    let out = out_dir(args);
    let mut cut_writes = Vec::new();
    for (i, &cut) in cuts.iter().enumerate() {
        let run = Stopping::start(args);
        let k = match cut {
            Cut::AtStop(k) | Cut::After(k, _) => k,
        };
        for stop in 1..=k {
            match run.event(true) {
                Event::Stopped => {}
                Event::Ended(s) => {
                    run.ended(s, "a run to be cut");
                    panic!(
                        "{}: cut {i} ({cut:?}): the run finished at stop {stop}",
                        args[0]
                    );
                }
                Event::Running => unreachable!("waited"),
            }
            if stop < k {
                run.signal(libc::SIGCONT);
            }
        }
        match cut {
            Cut::AtStop(_) => run.kill(),
            Cut::After(_, after) => {
                run.signal(libc::SIGCONT);
                let t0 = Instant::now();
                loop {
                    match run.event(false) {
                        Event::Stopped => break,
                        Event::Ended(s) => {
                            run.ended(s, "a run to be cut");
                            panic!("{}: cut {i} ({cut:?}): the run finished", args[0]);
                        }
                        Event::Running if t0.elapsed() >= after => break,
                        Event::Running => std::thread::sleep(Duration::from_millis(1)),
                    }
                }
                run.kill();
            }
        }
        let parts = after_kill(&out);
        if let Cut::AtStop(k) = cut
            && k % 2 == 1
        {
            assert!(
                !parts.is_empty(),
                "{}: a kill inside a write left no .part",
                args[0]
            );
        }
        cut_writes.push(parts);
    }
    run_to_end(args);
    cut_writes
}

/// The two cut sequences of one command, drawn from `seed` for a command whose
/// uncut run passes `stops` stop points: four kills inside writes (odd stops),
/// and `n` mixed ones (inside a write, at a write's end, between two writes).
///
/// Why every kill lands before its run finishes: a resumed run still does
/// every write the killed run had not done, so a run killed at stop `k` (or
/// just before `k + 1`) leaves a next run of at least `left − k − 1` stops,
/// where `left` bounds the killed run's from below (`stops` for the first).
/// Each cut is drawn from what that bound leaves, keeping one stop for each
/// kill still to come: the kills spread over the whole run, later ones
/// nearer its end.
fn cuts(seed: u64, stops: u64, n: u64) -> (Vec<Cut>, Vec<Cut>) {
    let mut d = Draws(seed);
    // Odd stops: inside a write.
    let in_writes = spread(stops, 4, &mut |_, room| {
        Cut::AtStop(2 * d.between(1, room.div_ceil(2)) - 1)
    });
    let mixed = spread(stops, n, &mut |i, room| {
        let k = d.between(1, room);
        match i % 3 {
            0 => Cut::AtStop(k | 1),
            1 => Cut::AtStop(k + k % 2),
            _ => Cut::After(k, Duration::from_millis(d.between(0, 300))),
        }
    });
    (in_writes, mixed)
}

/// `count` cuts from `make(i, room)`, each at most at stop `room + 1` of what
/// the bound of [`cuts`] leaves for it.
fn spread(stops: u64, count: u64, make: &mut dyn FnMut(u64, u64) -> Cut) -> Vec<Cut> {
    let mut left = stops;
    (0..count)
        .map(|i| {
            let room = left.saturating_sub(3 + 2 * (count - i)).max(1);
            let cut = make(i, room);
            let k = match cut {
                Cut::AtStop(k) | Cut::After(k, _) => k,
            };
            assert!(k < left, "stop {k} of at least {left}");
            left -= k + 1;
            cut
        })
        .collect()
}

/// The whole check for one command: an uncut run through its stop points
/// (`<name>-a`), four kills inside writes (`<name>-w`) and `n` mixed kills
/// (`<name>-k`), each in a folder of its own, resumed to the end and compared
/// byte for byte with the uncut run.
fn check(name: &str, dir: &Path, args: impl Fn(&str) -> Vec<String>, seed: u64, n: u64) {
    let path = |s: &str| {
        dir.join(format!("{name}-{s}"))
            .to_str()
            .unwrap()
            .to_string()
    };
    let (a, w, k) = (path("a"), path("w"), path("k"));
    let argv = |out: &str| args(out);
    let stops = count_stops(&argv(&a).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(stops >= 6 + 4 * n, "{name}: only {stops} stop points");
    let (in_writes, mixed) = cuts(seed, stops, n);
    let cut = kill_at(
        &argv(&w).iter().map(String::as_str).collect::<Vec<_>>(),
        &in_writes,
    );
    println!(
        "{name}: {stops} stop points uncut; 4 kills inside writes at {in_writes:?} left {cut:?}"
    );
    assert_same(Path::new(&a), Path::new(&w));
    let cut = kill_at(
        &argv(&k).iter().map(String::as_str).collect::<Vec<_>>(),
        &mixed,
    );
    println!("{name}: {n} mixed kills at {mixed:?} left {cut:?}");
    assert_eq!(cut.len() as u64, n);
    assert_same(Path::new(&a), Path::new(&k));
}

/// Every file a resume reads is whole after a kill: each checkpoint loads and
/// each JSON file parses. Returns the `.part` files left beside them (a file
/// whose write a kill cut), relative to `dir`.
fn after_kill(dir: &Path) -> Vec<String> {
    let mut parts = Vec::new();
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
                parts.push(p.strip_prefix(dir).unwrap().display().to_string());
            } else if name.ends_with(".bkppo") {
                bk_trainer::learning::ppo::Ppo::load(&p)
                    .unwrap_or_else(|e| panic!("after a kill, {}: {e}", p.display()));
            } else if name.ends_with(".json") {
                let text = std::fs::read(&p).unwrap();
                serde_json::from_slice::<serde_json::Value>(&text)
                    .unwrap_or_else(|e| panic!("after a kill, {}: {e}", p.display()));
            }
        }
    }
    parts.sort();
    parts
}

#[test]
fn prior_adapt_and_compare_killed_at_random_resume_to_the_same_bytes() {
    let dir = std::env::temp_dir().join(format!("bk-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Prior: 12 iterations, a checkpoint after each.
    let prior = |out: &str| {
        [
            "prior",
            "--out",
            out,
            "--iterations",
            "12",
            "--checkpoint-every",
            "1",
            "--envs",
            "8",
            "--steps-per-env",
            "12",
            "--minibatches",
            "2",
            "--resume",
        ]
        .map(String::from)
        .to_vec()
    };
    check("prior", &dir, prior, 1, 4);

    // Adapt (RISE) from that prior: 4 rounds of one iteration.
    let ck = dir
        .join("prior-a/checkpoint.bkppo")
        .to_str()
        .unwrap()
        .to_string();
    let small = ["--checkpoint", ck.as_str(), "--inner", "1", "--bank", "4"].map(String::from);
    let adapt = |out: &str| {
        let mut a = ["adapt", "--out", out, "--budget", "4", "--resume"]
            .map(String::from)
            .to_vec();
        a.extend(small.iter().cloned());
        a
    };
    check("adapt", &dir, adapt, 2, 4);

    // Compare: RISE and direct, one seed, terminal evaluation on 3 contexts.
    let compare = |out: &str| {
        let mut a = [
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
        ]
        .map(String::from)
        .to_vec();
        a.extend(small.iter().cloned());
        a
    };
    check("compare", &dir, compare, 3, 4);
    let _ = std::fs::remove_dir_all(&dir);
}
