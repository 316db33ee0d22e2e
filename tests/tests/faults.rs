//! Faults end to end, with the real processes over iceoryx2 (issue 18): a
//! recorder killed mid-run, a simulator (the driver) killed and restarted, a
//! runtime killed and restarted. Each prints the figures the README quotes.

use bk_runtime::clock::monotonic_ns;
use bk_tests::{signal, wait_output, workspace_bin as bin};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A run folder with the simulator's configuration under this test's own
/// service names, the runtime playing the embedded kick reference.
fn setup(tag: &str) -> (PathBuf, PathBuf) {
    bk_tests::sim_run_folder(&format!("faults-{tag}"))
}

/// The kernel kills (SIGKILL) the process `c` starts when the thread that
/// started it ends: a test that panics leaves no simulator, runtime or
/// recorder running to disturb the next (they had).
fn die_with_test(c: &mut Command) -> &mut Command {
    use std::os::unix::process::CommandExt;
    // SAFETY: between fork and exec the closure calls only prctl, which is
    // async-signal-safe, and allocates nothing.
    unsafe {
        c.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        })
    }
}

fn spawn(program: &str, args: &[&str]) -> Child {
    die_with_test(&mut Command::new(bin(program)))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{program}: {e}"))
}

/// `bk-sim --pin-pelvis` on `cfg`, returned once it publishes the robot's
/// state.
fn sim(cfg: &str) -> Child {
    let sim = spawn("bk-sim", &["--config", cfg, "--pin-pelvis"]);
    bk_tests::await_low_state(Path::new(cfg));
    sim
}

/// [`sim`], and once it is up `bk-runtime --log warn EXTRA…`, both on `cfg`.
fn sim_and_runtime(cfg: &str, extra: &[&str]) -> (Child, Child) {
    let sim = sim(cfg);
    let mut args = vec!["--config", cfg, "--log", "warn"];
    args.extend_from_slice(extra);
    (sim, spawn("bk-runtime", &args))
}

/// SIGINT, then waits (at most 30 s), whatever the exit.
fn interrupt(child: Child, what: &str) {
    signal(&child, "-INT");
    let _ = wait_output(child, what, Duration::from_secs(30));
}

fn ok(child: Child, what: &str, limit_s: u64) -> (String, String) {
    let (status, out, err) = wait_output(child, what, Duration::from_secs(limit_s));
    assert!(status.success(), "{what} failed: {status}\n{out}\n{err}");
    (out, err)
}

fn replay(files: &[&Path], config: &Path) -> (bool, String, String) {
    let out = Command::new(bin("bk-replay"))
        .args(files)
        .arg("--config")
        .arg(config)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `N` of "… N identical …" in bk-replay's line.
fn identical(text: &str) -> u64 {
    text.split(" identical")
        .next()
        .and_then(|t| t.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of identical commands in {text:?}"))
}

/// bk-record killed with SIGKILL while sim + runtime run in real time: the cut
/// file replays up to the cut, bit-exact; `bk-record --recover` makes it a
/// complete MCAP file (summary, indexes) that our reader, the mcap crate's
/// indexed reader and the reference Python reader open, and that replays the
/// same; at most the last --flush-ms of messages was lost.
#[test]
fn a_recorder_killed_mid_run_leaves_a_recording_that_replays_and_recovers() {
    let (dir, config) = setup("reckill");
    let cfg = config.to_str().unwrap();
    let cut = dir.join("cut.mcap");
    let flush_ms = 200;
    let mut recorder = die_with_test(&mut Command::new(bin("bk-record")))
        .args(["--config", cfg, "--output", cut.to_str().unwrap()])
        .args(["--flush-ms", &flush_ms.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rec_err =
        bk_tools::record::await_recording(recorder.stderr.take().unwrap(), Duration::from_secs(30))
            .unwrap();
    let (sim, runtime) = sim_and_runtime(cfg, &["--max-ticks", "1400"]);
    // Killed once the runtime has ticked 3 s (600 ticks), mid-run.
    let services = bk_firmware_config::DeploymentConfig::load(&config)
        .unwrap()
        .services;
    bk_tests::await_sample::<bk_shared::ipc::TickRecord>(
        &services.tick_record,
        bk_tests::HANG_GUARD,
        |r| r.sequence >= 600,
    );
    let killed_ns = monotonic_ns();
    signal(&recorder, "-KILL");
    let status = recorder.wait().unwrap();
    let _ = rec_err.join();
    assert!(!status.success(), "killed: {status}");
    ok(runtime, "bk-runtime", 60);
    signal(&sim, "-INT");
    ok(sim, "bk-sim", 20);

    // The cut file: our reader reads up to the cut and says where it is.
    let r = bk_tools::log::read(std::slice::from_ref(&cut)).unwrap();
    let c = r.cut.as_ref().expect("the file is cut");
    println!(
        "cut after {} messages of {} bytes: {} tick records, last log time {:.3} s before the kill; {}",
        c.messages,
        c.size,
        r.records.len(),
        (killed_ns as f64 - c.last_log_time_ns as f64) * 1e-9,
        c.reason
    );
    assert!(r.records.len() > 100, "{} records", r.records.len());
    // Loss bound: the last message on file is at most --flush-ms (plus the
    // recorder's 1 ms poll and a loaded host's scheduling) older than the kill.
    let lost_s = (killed_ns.saturating_sub(c.last_log_time_ns)) as f64 * 1e-9;
    assert!(
        lost_s < flush_ms as f64 * 1e-3 + 1.0,
        "{lost_s} s lost (flush every {flush_ms} ms)"
    );
    // bk-replay replays that prefix bit-exactly and says the file was cut.
    let (done, out, err) = replay(&[&cut], &config);
    assert!(done, "{out}{err}");
    assert!(err.contains("cut or damaged after"), "{err}");
    assert!(err.contains("replaying the readable prefix"), "{err}");
    let n = identical(&out);
    assert!(n > 100, "{out}");
    assert!(out.contains("(bit-exact)"), "{out}");

    // --recover: a complete file with summary and indexes.
    let fixed = dir.join("recovered.mcap");
    let (out, _) = ok(
        spawn(
            "bk-record",
            &["--recover", cut.to_str().unwrap(), fixed.to_str().unwrap()],
        ),
        "bk-record --recover",
        60,
    );
    println!("{out}");
    assert!(out.contains("with summary and indexes"), "{out}");
    let bytes = std::fs::read(&fixed).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats = summary.stats.expect("statistics");
    assert_eq!(stats.message_count, c.messages, "every readable message");
    assert!(!summary.chunk_indexes.is_empty());
    let again = bk_tools::log::read(std::slice::from_ref(&fixed)).unwrap();
    assert!(again.cut.is_none(), "{:?}", again.cut);
    assert_eq!(again.records.len(), r.records.len());
    assert_eq!(again.counts, r.counts);
    let (done, out, err) = replay(&[&fixed], &config);
    assert!(done && !err.contains("cut"), "{out}{err}");
    assert_eq!(identical(&out), n);
    // The reference reader opens it too, every JSON message valid.
    if let Some(text) = bk_tests::validate_mcap(&fixed) {
        assert!(text.contains("valid: "), "{text}");
    }
    // Recovering onto its own input is refused.
    let (status, _, err) = wait_output(
        spawn(
            "bk-record",
            &["--recover", cut.to_str().unwrap(), cut.to_str().unwrap()],
        ),
        "bk-record --recover (same file)",
        Duration::from_secs(20),
    );
    assert!(
        !status.success() && err.contains("must not replace its input"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `script` (sh) in a private mount namespace with a `size_kib` tmpfs
/// mounted at `mount` (a full disk on demand); `None`, printed, where this
/// user may not make one (unshare -m needs root; CI runs as root).
fn on_a_small_disk(mount: &Path, size_kib: u64, script: &str) -> Option<std::process::Output> {
    std::fs::create_dir_all(mount).unwrap();
    let probe = Command::new("unshare")
        .args(["-m", "true"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !probe {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must allow unshare -m (it runs as root)"
        );
        println!("SKIPPED: unshare -m is not allowed here (needs root)");
        return None;
    }
    let full = format!(
        "mount -t tmpfs -o size={size_kib}k tmpfs '{}' && {script}",
        mount.display()
    );
    Some(
        Command::new("unshare")
            .args(["-m", "--propagation", "private", "sh", "-c", &full])
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap(),
    )
}

/// `bk-train prior` on a disk that fills after its first checkpoint: a clear
/// error naming the file and the device's complaint, the good checkpoint
/// left in place (no partial one beside or over it), and the run resumes to
/// the end once there is room.
#[test]
fn a_trainer_on_a_full_disk_stops_clearly_and_keeps_its_good_checkpoint() {
    let dir = std::env::temp_dir().join(format!("bk-faults-trainfull-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let disk = dir.join("disk");
    let kept = dir.join("kept");
    std::fs::create_dir_all(&kept).unwrap();
    // A checkpoint of the default networks is 5.3 MB: room for one and a half.
    let script = format!(
        "'{train}' prior --out '{disk}/run' --iterations 6 --checkpoint-every 1 --envs 8 \
         --steps-per-env 12 --minibatches 2 2>'{kept}/stderr.txt'; echo $? > '{kept}/rc'; \
         cp -r '{disk}/run' '{kept}/'",
        train = bin("bk-train").display(),
        disk = disk.display(),
        kept = kept.display()
    );
    let Some(out) = on_a_small_disk(&disk, 8 * 1024, &script) else {
        return;
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rc = std::fs::read_to_string(kept.join("rc")).unwrap();
    let err = std::fs::read_to_string(kept.join("stderr.txt")).unwrap();
    println!("exit {rc}{err}");
    assert_ne!(rc.trim(), "0", "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(err.contains("/run/"), "names the file: {err}");
    assert!(!err.to_lowercase().contains("backtrace"), "{err}");
    let run = kept.join("run");
    let files: Vec<String> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !files.iter().any(|f| f.ends_with(".part")),
        "no partial file left: {files:?}"
    );
    let ck = bk_trainer::learning::ppo::Ppo::load(&run.join("checkpoint.bkppo")).unwrap();
    assert!(ck.iteration >= 1, "the good checkpoint: {}", ck.iteration);
    println!("kept checkpoint at iteration {}", ck.iteration);
    // With room again it resumes to the end.
    let out = Command::new(bin("bk-train"))
        .args(["prior", "--out", run.to_str().unwrap(), "--iterations", "6"])
        .args([
            "--checkpoint-every",
            "1",
            "--envs",
            "8",
            "--steps-per-env",
            "12",
        ])
        .args(["--minibatches", "2", "--resume"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(run.join("log.csv")).unwrap();
    assert_eq!(log.lines().count(), 7, "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bk-record` writing onto a disk that fills while sim + runtime run: it
/// stops with a clear error naming the file and the device's complaint, and
/// what it wrote until then reads back and replays bit-exactly.
#[test]
fn a_recorder_on_a_full_disk_stops_clearly_and_its_recording_so_far_replays() {
    let (dir, config) = setup("recfull");
    let disk = dir.join("disk");
    let kept = dir.join("kept");
    std::fs::create_dir_all(&kept).unwrap();
    let cfg = config.to_str().unwrap();
    // The recorder (on a 1 MiB disk) first; the stack starts once it is up.
    let script = format!(
        "'{rec}' --config '{cfg}' --output '{disk}/run.mcap' --flush-ms 100 \
         >'{kept}/stdout.txt' 2>'{kept}/stderr.txt'; echo $? > '{kept}/rc'; \
         cp '{disk}/run.mcap' '{kept}/'",
        rec = bin("bk-record").display(),
        disk = disk.display(),
        kept = kept.display()
    );
    let recorder = std::thread::spawn({
        let disk = disk.clone();
        move || on_a_small_disk(&disk, 1024, &script)
    });
    let started = (0..300).any(|_| {
        std::thread::sleep(Duration::from_millis(100));
        std::fs::read_to_string(kept.join("stderr.txt"))
            .is_ok_and(|t| t.contains(bk_tools::record::RECORDING_LINE))
            || recorder.is_finished()
    });
    assert!(started, "bk-record did not start");
    if recorder.is_finished() && !kept.join("rc").exists() {
        assert!(recorder.join().unwrap().is_none(), "the namespace failed");
        return; // skipped (printed)
    }
    let (sim, runtime) = sim_and_runtime(cfg, &["--max-ticks", "2400"]);
    let out = recorder.join().unwrap().expect("ran");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    interrupt(runtime, "bk-runtime");
    interrupt(sim, "bk-sim");
    let rc = std::fs::read_to_string(kept.join("rc")).unwrap();
    let err = std::fs::read_to_string(kept.join("stderr.txt")).unwrap();
    println!("bk-record exit {rc}{err}");
    assert_ne!(rc.trim(), "0");
    assert!(
        err.contains("run.mcap") && err.contains("No space left on device"),
        "{err}"
    );
    assert!(!err.to_lowercase().contains("backtrace"), "{err}");
    let file = kept.join("run.mcap");
    let r = bk_tools::log::read(std::slice::from_ref(&file)).unwrap();
    println!(
        "on file: {} tick records, {} commands; cut: {}",
        r.records.len(),
        r.commands.len(),
        r.cut.as_ref().map_or("none".into(), |c| c.to_string())
    );
    assert!(
        r.cut.is_some() && r.records.len() > 50,
        "{}",
        r.records.len()
    );
    let (done, out, err) = replay(&[&file], &config);
    assert!(done, "{out}{err}");
    assert!(identical(&out) > 50 && out.contains("(bit-exact)"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The runtime's status, as a live operator console sees it.
struct Console {
    _node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    status: iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        bk_shared::ipc::RuntimeStatus,
        (),
    >,
    operator: iceoryx2::port::publisher::Publisher<
        iceoryx2::prelude::ipc::Service,
        bk_shared::ipc::OperatorCommand,
        (),
    >,
    last: bk_shared::ipc::RuntimeStatus,
}

impl Console {
    fn open(config: &Path) -> Console {
        let cfg = bk_firmware_config::DeploymentConfig::load(config).unwrap();
        let node =
            bk_runtime::ipc::create_node(&format!("bk_faults_console_{}", std::process::id()))
                .unwrap();
        let status = bk_runtime::ipc::subscriber_with_buffer::<bk_shared::ipc::RuntimeStatus>(
            &node,
            &cfg.services.status,
            64,
        )
        .unwrap();
        let operator = bk_runtime::ipc::publisher(&node, &cfg.services.operator).unwrap();
        Console {
            _node: node,
            status,
            operator,
            last: bk_shared::ipc::RuntimeStatus::new(),
        }
    }

    /// Waits (at most `limit_s`) until the runtime reports `mode`.
    fn wait_for(
        &mut self,
        mode: bk_shared::ipc::RuntimeMode,
        limit_s: u64,
    ) -> bk_shared::ipc::RuntimeStatus {
        let got = self.try_wait_for(mode, limit_s);
        got.unwrap_or_else(|| {
            panic!(
                "no {mode:?} within {limit_s} s (last: mode {}, faults {:#x})",
                self.last.mode, self.last.fault_flags
            )
        })
    }

    /// As [`Console::wait_for`], `None` when `limit_s` passes first.
    fn try_wait_for(
        &mut self,
        mode: bk_shared::ipc::RuntimeMode,
        limit_s: u64,
    ) -> Option<bk_shared::ipc::RuntimeStatus> {
        let t0 = std::time::Instant::now();
        loop {
            while let Ok(Some(s)) = self.status.receive() {
                self.last = *s.payload();
                if self.last.mode == mode as u32 {
                    return Some(self.last);
                }
            }
            if t0.elapsed() >= Duration::from_secs(limit_s) {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Presses reset and waits for Running, as an operator would: if the
    /// runtime damps again first (on a loaded host the real-time simulator can
    /// stall past the watchdog during the soft start), they press again — at
    /// most `presses` times, `limit_s` each; every extra press is printed.
    fn reset_until_running(
        &mut self,
        presses: usize,
        limit_s: u64,
    ) -> bk_shared::ipc::RuntimeStatus {
        use bk_shared::ipc::{OperatorAction, RuntimeMode};
        for k in 1..=presses {
            self.press(OperatorAction::Reset);
            if let Some(s) = self.try_wait_for(RuntimeMode::Running, limit_s) {
                return s;
            }
            println!(
                "reset {k}: no Running within {limit_s} s (mode {}, faults {:#x}); pressing again",
                self.last.mode, self.last.fault_flags
            );
        }
        panic!(
            "no Running after {presses} resets (last: mode {}, faults {:#x})",
            self.last.mode, self.last.fault_flags
        )
    }

    fn press(&self, action: bk_shared::ipc::OperatorAction) {
        let mut c = bk_shared::ipc::OperatorCommand::new(action);
        c.timestamp_ns = monotonic_ns();
        self.operator.send_copy(c).unwrap();
    }
}

/// Every recorded command is finite and inside the joint table's limits.
fn every_command_in_limits(r: &bk_tools::log::Recording) {
    for c in &r.commands {
        for (j, spec) in bk_shared::joints::JOINTS.iter().enumerate() {
            assert!(
                c.q[j].is_finite() && c.q[j] >= spec.lower && c.q[j] <= spec.upper,
                "tick {}: q[{j}] = {}",
                c.sequence,
                c.q[j]
            );
            assert!(
                c.tau_ff[j].is_finite() && c.tau_ff[j].abs() <= spec.effort_limit,
                "tick {}: tau[{j}] = {}",
                c.sequence,
                c.tau_ff[j]
            );
            assert!(c.kp[j].is_finite() && c.kd[j].is_finite() && c.dq[j].is_finite());
        }
    }
}

/// The simulator (the robot's driver side) killed with SIGKILL while the
/// runtime runs the kick reference, and restarted: the runtime damps within
/// its low-state watchdog and says the low state went stale; the restarted
/// producer's states (numbered from anew) are refused until an operator
/// reset, after which it soft-starts and runs again without a restart. Every
/// command in limits throughout, and the whole run, faults included, replays
/// bit-exactly.
#[test]
fn a_simulator_killed_and_restarted_damps_the_runtime_which_runs_again_after_a_reset() {
    use bk_shared::ipc::{OperatorAction, RuntimeMode, fault, tick_flags};
    let (dir, config) = setup("simkill");
    let cfg = config.to_str().unwrap();
    let mcap = dir.join("run.mcap");
    let mut recorder = die_with_test(&mut Command::new(bin("bk-record")))
        .args(["--config", cfg, "--output", mcap.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rec_err =
        bk_tools::record::await_recording(recorder.stderr.take().unwrap(), Duration::from_secs(30))
            .unwrap();
    let mut console = Console::open(&config);
    let (sim, runtime) = sim_and_runtime(cfg, &[]);
    console.wait_for(RuntimeMode::Running, 30);
    std::thread::sleep(Duration::from_millis(200));
    signal(&sim, "-KILL");
    let _ = wait_output(sim, "bk-sim (killed)", Duration::from_secs(10));
    let damped = console.wait_for(RuntimeMode::Damping, 10);
    assert_ne!(
        damped.fault_flags & fault::STALE_LOW_STATE,
        0,
        "{:#x}",
        damped.fault_flags
    );
    // The status says what tripped, in numbers and in words.
    let trip = damped.trip();
    assert_eq!(trip.fault, fault::STALE_LOW_STATE, "{trip}");
    assert!(trip.value > trip.limit && trip.limit > 0.0, "{trip:?}");
    let line = bk_runtime::ipc::status_line(&damped);
    assert!(
        line.contains("damped by STALE_LOW_STATE: no fresh low state for"),
        "{line}"
    );
    // The producer returns: its states are refused, the runtime stays damped.
    let sim = self::sim(cfg);
    // The runtime's status once it has refused some of the new states: still
    // damping.
    let status = bk_tests::await_sample::<bk_shared::ipc::RuntimeStatus>(
        &bk_firmware_config::DeploymentConfig::load(&config)
            .unwrap()
            .services
            .status,
        bk_tests::HANG_GUARD,
        |s| s.rejected_low_states > 0,
    );
    assert_eq!(
        status.mode,
        RuntimeMode::Damping as u32,
        "the new producer's states refused"
    );
    // An operator reset: soft start from the new producer, hold, run.
    let running = console.reset_until_running(3, 20);
    // Nothing latched (an overrun on a busy host is counted, never damps).
    assert_eq!(running.fault_flags & !fault::OVERRUN, 0);
    assert!(!running.trip().is_some(), "a reset clears the trip");
    std::thread::sleep(Duration::from_millis(300));
    signal(&runtime, "-INT");
    let (_, rt_out, rt_err) = wait_output(runtime, "bk-runtime", Duration::from_secs(30));
    signal(&sim, "-INT");
    let _ = wait_output(sim, "bk-sim", Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(200));
    signal(&recorder, "-INT");
    ok_child(recorder);
    let _ = rec_err.join();
    println!("{rt_err}\n{rt_out}");
    // The simulator going away, its successor connecting, the fault and the
    // reset: no allocation in any tick, by the binary's own count (86 when
    // the control thread received from iceoryx2 itself).
    assert!(rt_out.contains("; 0 allocations in ticks;"), "{rt_out}");

    let r = bk_tools::log::read(std::slice::from_ref(&mcap)).unwrap();
    assert!(r.cut.is_none());
    every_command_in_limits(&r);
    // Ticks from the last state of the killed simulator to damping, and from
    // the reset to running again.
    let mode_at = |tick: u64| r.status.iter().find(|s| s.sequence == tick).map(|s| s.mode);
    let first_damping = r
        .status
        .iter()
        .find(|s| s.mode == RuntimeMode::Damping as u32)
        .unwrap()
        .sequence;
    let last_state = r
        .records
        .iter()
        .filter(|x| x.sequence < first_damping && x.flags & tick_flags::LOW_STATE != 0)
        .map(|x| x.sequence)
        .max()
        .unwrap();
    // The recorded status carries the trip: the time since that last state.
    let period_ms = 1e3
        / bk_firmware_config::DeploymentConfig::load(&config)
            .unwrap()
            .rates
            .pd_hz as f32;
    let recorded = r
        .status
        .iter()
        .find(|s| s.sequence == first_damping)
        .unwrap()
        .trip();
    assert_eq!(recorded.fault, fault::STALE_LOW_STATE);
    let expected_ms = (first_damping - last_state) as f32 * period_ms;
    assert!(
        (recorded.value - expected_ms).abs() < 1e-3,
        "{recorded:?}, {expected_ms} ms"
    );
    let reset = r
        .records
        .iter()
        .find(|x| {
            x.flags & tick_flags::OPERATOR != 0 && x.operator_action == OperatorAction::Reset as u32
        })
        .unwrap()
        .sequence;
    let running_again = r
        .status
        .iter()
        .find(|s| s.sequence > reset && s.mode == RuntimeMode::Running as u32)
        .unwrap()
        .sequence;
    let stale = bk_runtime::ControllerConfig::from_deployment(
        &bk_firmware_config::DeploymentConfig::load(&config).unwrap(),
    )
    .low_state_stale_ticks;
    println!(
        "simulator killed: damping {} ticks after its last state (watchdog {stale} ticks); reset to running {} ticks; {} commands, all in limits",
        first_damping - last_state,
        running_again - reset,
        r.commands.len()
    );
    assert_eq!(first_damping - last_state, stale + 1, "within the watchdog");
    assert_eq!(
        mode_at(first_damping - 1),
        Some(RuntimeMode::Running as u32)
    );
    // The whole run, the fault and the reset included, replays bit-exactly.
    let (done, out, err) = replay(&[&mcap], &config);
    assert!(done && out.contains("(bit-exact)"), "{out}{err}");
    assert_eq!(identical(&out), r.commands.len() as u64, "{out}");
    // The recording's event log (`foxglove.Log`, Foxglove's Log panel) says
    // it in words: damped by the stale state at level ERROR, then running again.
    let bytes = std::fs::read(&mcap).unwrap();
    let events: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == bk_tools::channels::EVENTS_TOPIC)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    let text = |e: &serde_json::Value| e["message"].as_str().unwrap().to_string();
    let damped = events
        .iter()
        .position(|e| text(e).starts_with("Damping") && e["level"] == 4)
        .unwrap_or_else(|| panic!("{events:?}"));
    assert!(
        text(&events[damped]).contains("damped by STALE_LOW_STATE: no fresh low state for"),
        "{}",
        text(&events[damped])
    );
    assert!(
        events[damped..]
            .iter()
            .any(|e| text(e).starts_with("Running") && e["level"] != 4),
        "{events:?}"
    );
    println!("events: {:?}", events.iter().map(text).collect::<Vec<_>>());
    if let Some(v) = bk_tests::validate_mcap(&mcap) {
        assert!(v.contains("/bk/events "), "{v}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn ok_child(child: Child) -> (String, String) {
    ok(child, "child", 30)
}

/// The runtime killed with SIGKILL, five times: each time the simulated
/// drivers fall back to damping by themselves within their 50 ms timeout,
/// and a new runtime starts cleanly and drives them again (the killed one's
/// iceoryx2 node and ports are cleaned up as dead, or the fifth would find
/// every publisher slot taken).
#[test]
fn a_runtime_killed_leaves_the_drivers_damping_and_a_new_one_starts_cleanly() {
    use bk_shared::ipc::RuntimeMode;
    let (dir, config) = setup("rtkill");
    let cfg = config.to_str().unwrap();
    let mut console = Console::open(&config);
    let mut sim = sim(cfg);
    // The simulator's stderr, line by line as it comes: each kill is followed
    // by the drivers' own timeout before the next runtime starts.
    let (lines_tx, lines) = std::sync::mpsc::channel::<String>();
    let sim_err = {
        let e = sim.stderr.take().unwrap();
        std::thread::spawn(move || {
            use std::io::BufRead;
            let mut all = String::new();
            for l in std::io::BufReader::new(e).lines().map_while(Result::ok) {
                all.push_str(&l);
                all.push('\n');
                let _ = lines_tx.send(l);
            }
            all
        })
    };
    let kills = 5;
    for k in 0..=kills {
        let runtime = spawn("bk-runtime", &["--config", cfg, "--log", "warn"]);
        console.wait_for(RuntimeMode::SoftStart, 30);
        std::thread::sleep(Duration::from_millis(200));
        if k == kills {
            console.wait_for(RuntimeMode::Running, 30);
            signal(&runtime, "-INT");
            ok(runtime, "bk-runtime (last)", 30);
            break;
        }
        signal(&runtime, "-KILL");
        let (status, _, _) = wait_output(runtime, "bk-runtime (killed)", Duration::from_secs(10));
        assert!(!status.success());
        while !lines
            .recv_timeout(bk_tests::HANG_GUARD)
            .expect("the drivers damp by themselves after a kill")
            .contains("the drivers damp by themselves")
        {}
    }
    signal(&sim, "-INT");
    let (out, _) = ok(sim, "bk-sim", 30);
    let err = sim_err.join().unwrap();
    println!("{out}");
    let timeouts = err.matches("the drivers damp by themselves").count();
    let resumed = err.matches("commands resumed").count();
    // One timeout per kill at least (the last runtime's clean stop, or a
    // runtime stalled past 50 ms on a loaded host, can add one).
    assert!(timeouts >= kills, "{timeouts} timeouts:\n{err}");
    assert!(resumed >= kills, "{resumed} resumptions:\n{err}");
    assert!(
        out.contains(&format!("{timeouts} command timeouts")),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Who may move the robot: a second process publishing on an input service
/// (here `bk-ball` beside the simulator's ball state) damps the runtime with
/// SECOND_SOURCE instead of mixing two sources; the fault replays.
#[test]
fn a_second_publisher_on_an_input_damps_the_runtime() {
    use bk_shared::ipc::{RuntimeMode, fault};
    let (dir, config) = setup("second");
    let cfg = config.to_str().unwrap();
    let mut console = Console::open(&config);
    let (sim, runtime) = sim_and_runtime(cfg, &[]);
    console.wait_for(RuntimeMode::Running, 30);
    let intruder = spawn("bk-ball", &["--config", cfg]);
    let damped = console.wait_for(RuntimeMode::Damping, 20);
    // The second source and nothing else (an overrun on a busy host is
    // counted too, but it does not damp).
    assert_eq!(
        damped.fault_flags & !fault::OVERRUN,
        fault::SECOND_SOURCE,
        "{:#x}",
        damped.fault_flags
    );
    interrupt(intruder, "bk-ball");
    signal(&runtime, "-INT");
    let (out, _) = ok(runtime, "bk-runtime", 30);
    assert!(out.contains("SECOND_SOURCE"), "{out}");
    // The intruder's connection and the fault it tripped cost the tick no
    // allocation (the connection is set up on the receiver thread).
    assert!(out.contains("; 0 allocations in ticks;"), "{out}");
    interrupt(sim, "bk-sim");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The operator's view in a terminal (a pseudo-terminal made by util-linux's
/// `script`): the runtime redraws one status line in place, and once the
/// simulator is killed that line says it damps and what tripped it, with the
/// time since the last state and the watchdog. On a pipe it draws nothing.
#[test]
fn in_a_terminal_the_live_status_line_says_what_damped_the_runtime() {
    use bk_shared::ipc::RuntimeMode;
    if Command::new("script").arg("--version").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install util-linux"
        );
        println!("SKIPPED: util-linux's script not found");
        return;
    }
    let (dir, config) = setup("tty");
    let cfg = config.to_str().unwrap();
    let mut console = Console::open(&config);
    let sim = sim(cfg);
    let runtime = format!(
        "{} --config {cfg} --max-ticks 1400 --log warn",
        bin("bk-runtime").display()
    );
    let tty = Command::new("script")
        .args(["-qec", &runtime, "/dev/null"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    console.wait_for(RuntimeMode::SoftStart, 30);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&sim, "-KILL");
    let _ = wait_output(sim, "bk-sim (killed)", Duration::from_secs(10));
    let (out, _) = ok(tty, "bk-runtime in a terminal", 60);
    let lines: Vec<&str> = out
        .split(['\r', '\n'])
        .filter(|l| l.starts_with("bk-runtime: "))
        .collect();
    assert!(lines.len() >= 3, "redrawn in place: {out:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("SoftStart") || l.contains("Hold")),
        "{lines:?}"
    );
    let damped = lines
        .iter()
        .find(|l| l.contains("Damping"))
        .unwrap_or_else(|| panic!("{lines:?}"));
    assert!(
        damped.contains("faults STALE_LOW_STATE")
            && damped.contains("damped by STALE_LOW_STATE: no fresh low state for")
            && damped.contains("ms, watchdog"),
        "{damped}"
    );
    println!("{damped}");
    // The stop line says it too.
    assert!(out.contains("; damped by STALE_LOW_STATE: "), "{out}");
    // Not on a pipe: the stop line only.
    let (_, piped, _) = wait_output(
        spawn(
            "bk-runtime",
            &["--config", cfg, "--max-ticks", "100", "--log", "warn"],
        ),
        "bk-runtime on a pipe",
        Duration::from_secs(30),
    );
    assert!(
        !piped.contains('\r') && piped.starts_with("stopped after 100 ticks"),
        "{piped:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every fault the runtime trips on its inputs, tripped in turn on the real
/// binary, with this test as its sensor processes (a low-state and a
/// ball-state publisher at 200 Hz from a thread, each sample as the step
/// asks): a NaN joint position, a tilted base, a joint over its speed limit,
/// a base turning too fast, a joint far past its range, the low state gone
/// quiet, an operator stop, and a second low-state publisher (another
/// process's node); each damps the runtime with its bit, and an operator
/// reset brings it back to Running. Then the binary's own count of
/// allocations inside its ticks, on its stop line: none.
#[test]
fn every_input_fault_tripped_in_turn_and_reset_costs_the_tick_no_allocation() {
    use bk_shared::ipc::{BallState, LowState, OperatorAction, RuntimeMode, fault};
    use bk_shared::joints::{DEFAULT_POSE, JOINTS};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
    let (dir, config) = setup("every-fault");
    let cfg = config.to_str().unwrap();
    let services = bk_firmware_config::DeploymentConfig::load(&config)
        .unwrap()
        .services;
    // What the low state says: 0 a robot standing still, else the fault's.
    const NAN: u32 = 1;
    const TILT: u32 = 2;
    const JOINT_SPEED: u32 = 3;
    const TURNING: u32 = 4;
    const OUT_OF_RANGE: u32 = 5;
    const QUIET: u32 = 6;
    let condition = Arc::new(AtomicU32::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let driver = {
        let (condition, stop, services) = (condition.clone(), stop.clone(), services.clone());
        let node_name = format!("bk_faults_driver_{}", std::process::id());
        std::thread::spawn(move || {
            let node = bk_runtime::ipc::create_node(&node_name).unwrap();
            let low = bk_runtime::ipc::publisher::<LowState>(&node, &services.low_state).unwrap();
            let ball =
                bk_runtime::ipc::publisher::<BallState>(&node, &services.ball_state).unwrap();
            let mut k = 0u64;
            while !stop.load(Ordering::Relaxed) {
                k += 1;
                let mut s = LowState::new();
                s.sequence = k;
                s.timestamp_ns = monotonic_ns();
                s.joint_pos = DEFAULT_POSE;
                s.imu_accel = [0.0, 0.0, 9.81];
                match condition.load(Ordering::Relaxed) {
                    NAN => s.joint_pos[0] = f32::NAN,
                    // 1.2 rad about x: past the 1 rad tilt limit
                    TILT => s.imu_quat = [0.6f32.cos(), 0.6f32.sin(), 0.0, 0.0],
                    JOINT_SPEED => s.joint_vel[3] = 40.0,
                    TURNING => s.imu_ang_vel = [10.0, 0.0, 0.0],
                    OUT_OF_RANGE => s.joint_pos[3] = JOINTS[3].upper + 1.0,
                    _ => {}
                }
                if condition.load(Ordering::Relaxed) != QUIET {
                    low.send_copy(s).unwrap();
                }
                let mut b = BallState::new();
                b.valid = 1;
                b.sequence = k;
                b.timestamp_ns = s.timestamp_ns;
                b.position = [0.3, -0.1, -0.6];
                ball.send_copy(b).unwrap();
                std::thread::sleep(Duration::from_millis(5));
            }
        })
    };
    let mut console = Console::open(&config);
    let runtime = spawn("bk-runtime", &["--config", cfg, "--log", "warn"]);
    console.wait_for(RuntimeMode::Running, 30);
    let mut tripped = Vec::new();
    let mut trip = |console: &mut Console, bit: u32, undo: &dyn Fn()| {
        let damped = console.wait_for(RuntimeMode::Damping, 20);
        assert_ne!(damped.fault_flags & bit, 0, "{:#x}", damped.fault_flags);
        tripped.push(format!("{}", damped.trip()));
        undo();
        console.reset_until_running(3, 20);
    };
    for (c, bit) in [
        (NAN, fault::NON_FINITE),
        (TILT, fault::BAD_ORIENTATION),
        (JOINT_SPEED, fault::JOINT_VELOCITY),
        (TURNING, fault::BASE_ANG_VEL),
        (OUT_OF_RANGE, fault::OUT_OF_RANGE),
        (QUIET, fault::STALE_LOW_STATE),
    ] {
        condition.store(c, Ordering::Relaxed);
        trip(&mut console, bit, &|| condition.store(0, Ordering::Relaxed));
    }
    console.press(OperatorAction::Stop);
    trip(&mut console, fault::ESTOP, &|| {});
    // A second process publishing low states: it connects, trips the fault,
    // goes away.
    let intruder =
        bk_runtime::ipc::create_node(&format!("bk_faults_second_{}", std::process::id())).unwrap();
    let second = bk_runtime::ipc::publisher::<LowState>(&intruder, &services.low_state).unwrap();
    let second = std::cell::RefCell::new(Some(second));
    trip(&mut console, fault::SECOND_SOURCE, &|| {
        second.borrow_mut().take();
    });
    drop(intruder);
    println!("tripped in turn, each reset: {tripped:?}");
    signal(&runtime, "-INT");
    let (out, _) = ok(runtime, "bk-runtime", 30);
    stop.store(true, Ordering::Relaxed);
    driver.join().unwrap();
    println!("{out}");
    assert!(out.contains("; 0 allocations in ticks;"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}
