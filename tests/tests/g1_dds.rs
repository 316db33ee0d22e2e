//! The G1 bridge against the DDS the robot runs: a peer written in C on
//! Debian's CycloneDDS 0.10.2 (`tests/peers/g1/fake_g1.c`, types compiled by
//! its `idlc` from `tests/peers/g1/unitree_hg.idl`) plays the robot —
//! LowState_ at 500 Hz with a valid CRC — and checks every LowCmd_ it gets;
//! `bk-g1-bridge` (rustdds) in between, and `bk-runtime` behind it over
//! iceoryx2. Everything runs in a private network namespace (`unshare -n`,
//! loopback up with multicast on): no other address is used.
//!
//! Needs root (namespaces), `idlc`, `gcc` and `libddsc` (CI installs
//! `cyclonedds-dev` and `cyclonedds-tools`); skipped with the reason elsewhere.

use bk_firmware_config::G1_TOML;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use bk_tests::workspace_bin as bin;

/// One of these tests at a time: each runs real-time processes (a robot at
/// 500 Hz, the bridge, the runtime at 200 Hz) that two of them side by side on
/// two cores would make late.
fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Whether the real components are here; in CI they must be.
fn available() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let tools = ["idlc", "gcc", "unshare", "nsenter", "ip"].iter().all(|t| {
        Command::new("sh")
            .args(["-c", &format!("command -v {t}")])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    let lib = Path::new("/usr/include/dds/dds.h").exists();
    let ok = root && tools && lib;
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install cyclonedds-dev and cyclonedds-tools and run as root (.ci/run)"
        );
        println!(
            "SKIPPED: needs root, idlc, gcc, unshare, nsenter and libddsc (apt-get install cyclonedds-dev cyclonedds-tools)"
        );
    }
    ok
}

/// Builds the C peer that plays the robot.
fn peer() -> PathBuf {
    build_peer("fake_g1", "unitree_hg")
}

/// Builds the C peer that plays the MotionSwitcher service.
fn switcher_peer() -> PathBuf {
    build_peer("motion_switcher", "unitree_api")
}

/// Compiles `peers/g1/NAME.c` with the types idlc makes of `peers/g1/IDL.idl`.
fn build_peer(name: &str, idl: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("peers/g1");
    let exe = dir.join(name);
    let run = |cmd: &mut Command| {
        let o = cmd.output().unwrap();
        assert!(
            o.status.success(),
            "{cmd:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(Command::new("idlc")
        .current_dir(&dir)
        .arg(src.join(format!("{idl}.idl"))));
    run(Command::new("gcc")
        .current_dir(&dir)
        .args(["-O2", "-Wall", "-Werror", "-o"])
        .arg(&exe)
        .arg(src.join(format!("{name}.c")))
        .args([&format!("{idl}.c"), "-I.", "-lddsc", "-lm"]));
    exe
}

/// A private network namespace held open by a sleeping process.
struct Netns {
    holder: Child,
}

impl Netns {
    fn new() -> Netns {
        let holder = Command::new("unshare")
            .args([
                "-n",
                "sh",
                "-c",
                "ip link set lo up && ip link set lo multicast on && exec sleep 600",
            ])
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
        Netns { holder }
    }

    /// `program args` inside the namespace.
    fn command(&self, program: &Path) -> Command {
        let mut c = Command::new("nsenter");
        c.arg(format!("--net=/proc/{}/ns/net", self.holder.id()))
            .arg("--")
            .arg(program);
        c.env(
            "CYCLONEDDS_URI",
            "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\" multicast=\"true\"/></Interfaces></General></Domain></CycloneDDS>",
        );
        c
    }
}

/// `bk-g1-bridge --config CFG EXTRA…` inside `ns`.
fn spawn_bridge(ns: &Netns, cfg: &Path, extra: &[&str]) -> Child {
    let mut c = ns.command(&bin("bk-g1-bridge"));
    c.arg("--config").arg(cfg).args(extra);
    spawn(c, "bk-g1-bridge")
}

/// `NAME --config CFG EXTRA…` (bk-runtime, bk-ball, bk-record) outside the
/// namespace: iceoryx2 only.
fn spawn_local(name: &str, cfg: &Path, extra: &[&str]) -> Child {
    let mut c = Command::new(bin(name));
    c.arg("--config").arg(cfg).args(extra);
    spawn(c, name)
}

/// SIGINT, then what the child wrote on stderr.
fn interrupt(child: Child) -> String {
    signal(&child, "-INT");
    stderr_of(child)
}

impl Drop for Netns {
    fn drop(&mut self) {
        let _ = self.holder.kill();
        let _ = self.holder.wait();
    }
}

fn signal(child: &Child, sig: &str) {
    let _ = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status();
}

fn finish(child: Child, what: &str, limit: Duration) -> String {
    finish_both(child, what, limit).0
}

/// [`finish`], with what the child wrote on stderr as well.
fn finish_both(child: Child, what: &str, limit: Duration) -> (String, String) {
    let (status, out, err) = bk_tests::wait_output(child, what, limit);
    assert!(status.success(), "{what} failed: {status}\n{out}\n{err}");
    (out, err)
}

/// The robot's configuration with this test's own services and domain.
fn config(dir: &Path, tag: &str, domain: u32) -> PathBuf {
    let prefix = format!("bk_dds_{tag}_{}", std::process::id());
    let policy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/banana_kick.bkp");
    let text = G1_TOML
        .replace("bk/g1/", &format!("{prefix}/g1/"))
        .replace("bk/runtime/", &format!("{prefix}/runtime/"))
        .replace("../../policies/banana_kick.bkp", policy.to_str().unwrap())
        .replace("domain = 0", &format!("domain = {domain}"))
        .replace("interface = \"eth0\"", "interface = \"lo\"")
        .replace("lock_memory = true", "lock_memory = false")
        .replace("sched_fifo_priority = 80", "sched_fifo_priority = 0")
        .replace("cpu = 3\n", "");
    let p = dir.join(format!("{tag}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// What every test here starts from: the real components checked (else
/// `None`: skipped), then (the other tests waited for — hold it to the end —,
/// a folder, the robot's configuration on `domain` with this test's
/// services, a private network namespace).
type World = (std::sync::MutexGuard<'static, ()>, PathBuf, PathBuf, Netns);

fn world(tag: &str, domain: u32) -> Option<World> {
    if !available() {
        return None;
    }
    let serial = one_at_a_time();
    let dir = std::env::temp_dir().join(format!("bk-dds-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = config(&dir, tag, domain);
    Some((serial, dir, cfg, Netns::new()))
}

fn report(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}: {text}", path.display()))
}

#[test]
fn the_bridge_interoperates_with_cyclonedds_0_10_2() {
    let Some((_serial, dir, cfg, ns)) = world("interop", 7) else {
        return;
    };
    let peer = peer();
    let peer_report = dir.join("peer.json");
    // 4 s of robot; every 100th LowState_ with a corrupted CRC.
    let robot = ns
        .command(&peer)
        .args([
            "--domain",
            "7",
            "--duration",
            "4",
            "--bad-crc-every",
            "100",
            "--report",
        ])
        .arg(&peer_report)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let bridge = ns
        .command(&bin("bk-g1-bridge"))
        .arg("--config")
        .arg(&cfg)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    finish(robot, "fake_g1", Duration::from_secs(30));
    signal(&bridge, "-INT");
    let out = finish(bridge, "bk-g1-bridge", Duration::from_secs(20));
    let b: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    let p = report(&peer_report);
    println!("peer: {p}\nbridge: {b}");
    // Both directions matched and flowing.
    assert_eq!(
        p["matched_readers"], 1,
        "Cyclone's LowState_ writer matched the bridge's reader"
    );
    assert_eq!(
        p["matched_writers"], 1,
        "Cyclone's LowCmd_ reader matched the bridge's writer"
    );
    let sent = p["lowstate_sent"].as_u64().unwrap();
    assert!(sent > 1500, "500 Hz for 4 s: {sent}");
    let c = &b["counters"];
    let states_in = c["states_in"].as_u64().unwrap();
    assert!(
        states_in as f64 > 0.9 * sent as f64,
        "the bridge received {states_in} of {sent}"
    );
    // Every corrupted frame seen is dropped; every good one forwarded.
    let bad = p["bad_crc_sent"].as_u64().unwrap();
    assert!(bad >= 15);
    let crc_failures = c["crc_failures"].as_u64().unwrap();
    assert!(
        crc_failures <= bad && crc_failures as f64 >= 0.9 * bad as f64,
        "{crc_failures} of {bad}"
    );
    assert_eq!(c["malformed"], 0);
    assert_eq!(
        c["states_forwarded"].as_u64().unwrap() + crc_failures,
        states_in
    );
    // The commands: no runtime, so the bridge's own damping, at ~500 Hz, every
    // frame's CRC, mode_machine and motor modes right.
    let got = p["lowcmd_received"].as_u64().unwrap();
    assert!(got > 1200, "{got} LowCmd_ in ~3.5 s");
    assert_eq!(p["crc_failures"], 0);
    assert_eq!(p["mode_machine_mismatches"], 0);
    assert_eq!(p["mode_pr_mismatches"], 0);
    assert_eq!(p["motor_mode_errors"], 0);
    assert_eq!(p["non_finite"], 0);
    assert_eq!(
        p["damping_frames"].as_u64().unwrap(),
        got,
        "no runtime: damping only"
    );
}

/// The 29 motor slots' limits for the peer's hard stops: our joints' from the
/// joint table, the wrists ±1 rad.
fn limits(dir: &Path) -> PathBuf {
    let mut lines = vec!["-1 1".to_string(); bk_shared::unitree::G1_MOTORS];
    for (j, &m) in bk_shared::unitree::MOTOR_OF_JOINT.iter().enumerate() {
        let spec = &bk_shared::JOINTS[j];
        lines[m] = format!("{} {}", spec.lower, spec.upper);
    }
    let p = dir.join("limits.txt");
    std::fs::write(&p, lines.join("\n")).unwrap();
    p
}

/// CLOCK_MONOTONIC in seconds (the peer reports its start on this clock).
fn monotonic_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// The peer's LowCmd_ kind changes, as (monotonic s, kind).
fn events(p: &Value) -> Vec<(f64, String)> {
    let t0 = p["t0_monotonic_s"].as_f64().unwrap();
    p["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                t0 + e["t"].as_f64().unwrap(),
                e["kind"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn spawn(mut c: Command, what: &str) -> Child {
    c.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: {e}"))
}

/// What a child wrote on stderr, without terminal colours.
fn stderr_of(mut child: Child) -> String {
    let _ = child.wait();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        std::io::Read::read_to_string(&mut e, &mut err).unwrap();
    }
    strip_colours(&err)
}

/// `err` without its terminal colour codes.
fn strip_colours(err: &str) -> String {
    let mut out = String::with_capacity(err.len());
    let mut chars = err.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d == 'm' {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Peer + bridge + ball + runtime as processes, with the faults of the issue in
/// one timeline: the remote starts the kick, a NaN state, the remote resets,
/// the runtime is killed (the bridge damps by itself) and restarted (the
/// bridge keeps damping until a reset), the bridge is killed (the runtime
/// damps on stale state) and restarted; every LowCmd_ the robot got is checked.
#[test]
fn runtime_and_bridge_faults_end_to_end_against_cyclonedds() {
    let Some((_serial, dir, cfg, ns)) = world("e2e", 8) else {
        return;
    };
    let peer = peer();
    let peer_report = dir.join("peer.json");
    const A: u32 = 8;
    const START: u32 = 2;
    let mut c = ns.command(&peer);
    c.args([
        "--domain",
        "8",
        "--duration",
        "16",
        "--bad-crc-every",
        "200",
    ])
    .args(["--press", &format!("{A}@3.5"), "--nan", "5.0:5.3"])
    .args(["--press", &format!("{START}@6.0")])
    .args(["--press", &format!("{START}@11.0")])
    .args(["--press", &format!("{START}@14.0")])
    .arg("--limits")
    .arg(limits(&dir))
    .arg("--report")
    .arg(&peer_report);
    let t0 = monotonic_s();
    let robot = spawn(c, "fake_g1");
    let ball = spawn_local("bk-ball", &cfg, &[]);
    let bridge1 = spawn_bridge(&ns, &cfg, &[]);
    let at = |s: f64| {
        let wait = t0 + s - monotonic_s();
        if wait > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(wait));
        }
        monotonic_s()
    };
    at(0.3);
    let runtime1 = spawn_local("bk-runtime", &cfg, &[]);
    let kill_runtime = at(8.5);
    signal(&runtime1, "-KILL");
    let rt1 = stderr_of(runtime1);
    at(9.5);
    let runtime2 = spawn_local("bk-runtime", &cfg, &[]);
    let kill_bridge = at(12.5);
    signal(&bridge1, "-KILL");
    let _ = stderr_of(bridge1);
    at(13.0);
    let bridge2 = spawn_bridge(&ns, &cfg, &[]);
    finish(robot, "fake_g1", Duration::from_secs(30));
    signal(&bridge2, "-INT");
    let b2 = finish(bridge2, "bk-g1-bridge (restarted)", Duration::from_secs(20));
    let rt2 = interrupt(runtime2);
    interrupt(ball);
    let p = report(&peer_report);
    let ev = events(&p);
    // The peer's schedule (NaN, presses) runs on its own start.
    let t_peer = p["t0_monotonic_s"].as_f64().unwrap();
    println!(
        "peer started {:.1} ms after the test's clock",
        (t_peer - t0) * 1e3
    );
    println!("peer: {p}\nbridge (restarted): {b2}\nevents: {ev:?}");
    println!("runtime 1:\n{rt1}\nruntime 2:\n{rt2}");

    // Every frame the robot got was valid, and within the motors' limits.
    assert_eq!(p["crc_failures"], 0);
    assert_eq!(p["mode_machine_mismatches"], 0);
    assert_eq!(p["motor_mode_errors"], 0);
    assert_eq!(p["non_finite"], 0);
    let max_effort = bk_shared::JOINTS
        .iter()
        .map(|j| j.effort_limit)
        .fold(0.0f32, f32::max) as f64;
    assert!(p["max_abs_tau"].as_f64().unwrap() <= max_effort);
    // The runtime ran: its commands reached the robot, soft start and hold,
    // and the remote's A started the policy.
    assert!(rt1.contains("Hold"), "{rt1}");
    assert!(
        rt1.contains("Running"),
        "the remote's A started the kick:\n{rt1}"
    );
    assert!(p["command_frames"].as_u64().unwrap() > 1000);
    // NaN states from 5.0 s: dropped by the bridge, which damps once no valid
    // state has come for its 20 ms; the running runtime's low state goes stale
    // and it damps too.
    let nan = t_peer + 5.0;
    let on_nan = ev
        .iter()
        .find(|(t, k)| *t > nan && k == "damping")
        .map(|(t, _)| t - nan)
        .expect("damping after the NaN states");
    println!("NaN states → damping after {:.1} ms", on_nan * 1e3);
    assert!(on_nan < 0.1, "{on_nan} s");
    assert!(
        rt1.contains("mode=Some(Damping) faults=\"0x1\"") || rt1.contains("faults=\"0x21\""),
        "{rt1}"
    );
    // Killed runtime: the bridge damps by itself after its 50 ms timeout.
    let damped = ev
        .iter()
        .find(|(t, k)| *t > kill_runtime && k == "damping")
        .map(|(t, _)| t - kill_runtime)
        .expect("the bridge damped the robot after the runtime died");
    println!(
        "runtime killed → bridge damping after {:.1} ms",
        damped * 1e3
    );
    assert!(damped > 0.03 && damped < 0.25, "{damped} s");
    // The restarted runtime's commands do not pass until the operator resets
    // (remote start at 11 s); then they do.
    let reset = t_peer + 11.0;
    assert!(
        !ev.iter()
            .any(|(t, k)| *t > kill_runtime + 0.01 && *t < reset && k == "commands"),
        "commands passed before the reset: {ev:?}"
    );
    let resumed = ev
        .iter()
        .find(|(t, k)| *t >= reset && k == "commands")
        .map(|(t, _)| t - reset)
        .expect("commands resumed after the reset");
    println!("reset → commands after {:.1} ms", resumed * 1e3);
    assert!(resumed < 0.5, "{resumed} s");
    // Killed bridge: the runtime faults on stale low state and damps.
    assert!(
        rt2.contains("mode=Some(Damping) faults=\"0x1\"")
            || rt2.contains("mode=Some(Damping) faults=\"0x21\""),
        "the runtime saw its low state go stale:\n{rt2}"
    );
    // The restarted bridge and a reset bring the robot back under control.
    let back = ev
        .iter()
        .find(|(t, k)| *t > t_peer + 14.0 && k == "commands")
        .expect("commands after the bridge restarted and a reset");
    assert!(back.0 - (t_peer + 14.0) < 0.5);
    let b: Value = serde_json::from_str(b2.trim()).unwrap();
    assert!(
        b["counters"]["crc_failures"].as_u64().unwrap() > 0,
        "corrupt frames seen"
    );
    assert_eq!(
        b["counters"]["non_finite_states"], 0,
        "the NaNs were before its time"
    );
    assert_eq!(b["counters"]["malformed"], 0);
    let _ = kill_bridge;
}

/// Peer + bridge + ball + recorder + runtime: the run on the robot's
/// interfaces is recorded, and the recording replays bit-exactly.
#[test]
fn a_run_through_the_bridge_records_and_replays_bit_exactly() {
    let Some((_serial, dir, cfg, ns)) = world("replay", 9) else {
        return;
    };
    let peer = peer();
    let mut c = ns.command(&peer);
    c.args([
        "--domain",
        "9",
        "--duration",
        "12",
        "--press",
        "8@3.0",
        "--report",
    ])
    .arg(dir.join("peer.json"));
    let robot = spawn(c, "fake_g1");
    let mcap = dir.join("run.mcap");
    let recorder = spawn_local("bk-record", &cfg, &["--output", mcap.to_str().unwrap()]);
    let ball = spawn_local("bk-ball", &cfg, &[]);
    let bridge = spawn_bridge(&ns, &cfg, &[]);
    std::thread::sleep(Duration::from_millis(500));
    let runtime = spawn_local(
        "bk-runtime",
        &cfg,
        &["--max-ticks", "1000", "--log", "warn"],
    );
    let out = finish(runtime, "bk-runtime", Duration::from_secs(60));
    assert!(out.contains("stopped after 1000 ticks"), "{out}");
    std::thread::sleep(Duration::from_millis(200));
    signal(&recorder, "-INT");
    finish(recorder, "bk-record", Duration::from_secs(20));
    signal(&bridge, "-INT");
    finish(bridge, "bk-g1-bridge", Duration::from_secs(20));
    interrupt(ball);
    finish(robot, "fake_g1", Duration::from_secs(30));
    let replay = Command::new(bin("bk-replay"))
        .arg(&mcap)
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&replay.stdout);
    println!("{text}");
    assert!(
        replay.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    assert!(text.contains("1000 identical (bit-exact)"), "{text}");
}

/// Sim-to-sim through the robot's own interfaces: a simulated G1 behind the
/// DDS topics (`bk-g1-sim --engine ENGINE`), `bk-g1-bridge` and `bk-runtime`
/// with the shipped kick, gantry start. Returns the simulator's JSON (the
/// kick's report and the DDS counters) after checking the chain itself: no
/// CRC failure, `mode_machine` echoed, commands flowing, and (`must_run`) the
/// runtime running the policy.
fn dds_sim_to_sim(w: &World, engine: &str, domain: u32, must_run: bool) -> Value {
    let (_serial, dir, cfg, ns) = w;
    let mut g = ns.command(&bin("bk-g1-sim"));
    g.arg("--config")
        .arg(cfg)
        .args(["--engine", engine, "--domain", &domain.to_string()])
        .args([
            "--interface",
            "lo",
            "--start-at",
            "3.0",
            "--after-release",
            "3.0",
            "--seconds",
            "25.0",
            "--json",
        ]);
    if let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml") {
        g.arg("--mjcf").arg(mjcf);
    }
    let robot = spawn(g, "bk-g1-sim");
    let bridge = spawn_bridge(ns, cfg, &[]);
    std::thread::sleep(Duration::from_millis(300));
    let runtime = spawn_local("bk-runtime", cfg, &[]);
    let out = finish(robot, "bk-g1-sim", Duration::from_secs(90));
    signal(&bridge, "-INT");
    let (bridge_out, bridge_err) = finish_both(bridge, "bk-g1-bridge", Duration::from_secs(20));
    let rt = interrupt(runtime);
    let v: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    println!("{engine}: {v}\nbk-g1-bridge: {bridge_out}{bridge_err}\nbk-runtime: {rt}");
    let (r, c) = (&v["report"], &v["counters"]);
    assert_eq!(c["crc_failures"], 0);
    assert_eq!(c["mode_machine_mismatches"], 0);
    assert!(c["commands_received"].as_u64().unwrap() > 1500, "{c}");
    if must_run {
        assert!(rt.contains("mode=Some(Running)"), "{rt}");
        assert!(r["running_ticks"].as_u64().unwrap() > 50, "{r}");
    }
    std::fs::remove_dir_all(dir).ok();
    v
}

fn speed(v: &Value) -> f64 {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Our rapier G1 behind the DDS topics: the kick happens as in `bk-demo`.
#[test]
fn the_shipped_kick_runs_through_the_bridge_against_a_simulated_g1() {
    let Some(w) = world("s2s", 10) else {
        return;
    };
    let v = dds_sim_to_sim(&w, "rapier", 10, true);
    let r = &v["report"];
    // The right foot reaches the ball. (Alone on this VM: foot 3.0–3.4 m/s,
    // BASE_ANG_VEL 0.42 s after the release; on a loaded host the chain runs
    // late: stale low states before the kick, the simulated operator's resets
    // (`operator_resets`) and a foot at 3.4–3.8 m/s seen with two cores
    // busy beside it.)
    assert_eq!(r["first_foot"], "right");
    assert!(r["foot_speed"].as_f64().unwrap() > 2.0, "{r}");
    let ball = speed(&r["ball_velocity"]);
    assert!(ball > 2.0, "ball {ball} m/s");
}

/// MuJoCo (ASAP's MJCF, the drivers' PD at 1 kHz) behind the DDS topics, in
/// real time: every 5 ms tick sends its LowState_ with the CRC and applies
/// the LowCmd_ the bridge sends for the runtime. Whether the runtime gets to
/// run the kick depends on the plant keeping its tick (the Python plant needs
/// 2–3 ms of the 5 here, more when the host is slow): the late ticks and the
/// runtime's mode are printed, not asserted (wall-clock on a shared machine;
/// the README gives measured figures), and how the kick fares in MuJoCo is
/// the README's table: issue 14's criterion, not this test's.
#[test]
fn the_shipped_kick_runs_through_the_bridge_against_mujoco() {
    if bk_tests::shared_data_dir().is_none() || !bk_tests::mujoco_available() {
        return;
    }
    let Some(w) = world("s2s-mj", 11) else {
        return;
    };
    let v = dds_sim_to_sim(&w, "mujoco", 11, false);
    let c = &v["counters"];
    assert!(c["states_sent"].as_u64().unwrap() >= 1190, "{c}");
    assert_eq!(v["report"]["engine"], "MuJoCo 4.0.1 over DDS");
    println!(
        "MuJoCo plant: {} late ticks of {}",
        c["late_ticks"], c["states_sent"]
    );
}

/// `bk-g1-bridge --release-motion-control` against a MotionSwitcher played by
/// a C peer on CycloneDDS 0.10.2 (`tests/peers/g1/motion_switcher.c`, types
/// from `unitree_api.idl`): CheckMode, ReleaseMode, CheckMode until no mode
/// is active, then it bridges; with no service it refuses to start.
#[test]
fn the_bridge_releases_motion_control_over_dds() {
    let Some((_serial, dir, cfg, ns)) = world("msw", 12) else {
        return;
    };
    let switcher = switcher_peer();
    let rep = dir.join("switcher.json");
    let service = spawn(
        {
            let mut c = ns.command(&switcher);
            c.args([
                "--domain",
                "12",
                "--duration",
                "9",
                "--mode",
                "ai",
                "--report",
            ])
            .arg(&rep);
            c
        },
        "motion_switcher",
    );
    let mut bridge = spawn(
        {
            let mut c = ns.command(&bin("bk-g1-bridge"));
            c.arg("--config").arg(&cfg).arg("--release-motion-control");
            c
        },
        "bk-g1-bridge",
    );
    // Stopped once it says the switcher has released (it checks again until
    // no mode is active before it says so).
    let said = bk_tools::record::await_line(
        bridge.stderr.take().unwrap(),
        "motion control released",
        "bk-g1-bridge",
        bk_tests::HANG_GUARD,
    );
    signal(&bridge, "-INT");
    let _ = bk_tests::wait_output(bridge, "bk-g1-bridge", bk_tests::HANG_GUARD);
    let err = match said {
        Ok(reader) => strip_colours(&reader.join().unwrap()),
        Err(e) => strip_colours(&e),
    };
    assert!(
        err.contains("motion control released (was \"ai\")"),
        "{err}"
    );
    finish(service, "motion_switcher", Duration::from_secs(20));
    let r = report(&rep);
    println!("{r}");
    assert_eq!(r["release_mode"], 1, "{r}");
    assert!(r["check_mode"].as_u64().unwrap() >= 2, "{r}");
    assert_eq!(r["final_mode"], "", "{r}");
    assert_eq!(r["other"], 0, "{r}");
    // No service on the domain: the bridge refuses to start.
    let out = ns
        .command(&bin("bk-g1-bridge"))
        .arg("--config")
        .arg(&cfg)
        .args(["--domain", "13", "--release-motion-control"])
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("no answer to API 1001"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Who may move the robot over DDS: a second participant writing
/// `rt/lowstate` (a second C peer on the domain, as any host on the robot's
/// network could) is not the robot: `bk-g1-bridge` drops its frames, counts
/// them and sends damping to the robot until an operator reset.
#[test]
fn a_second_lowstate_writer_is_refused_and_the_bridge_damps() {
    let Some((_serial, dir, cfg, ns)) = world("intruder", 12) else {
        return;
    };
    let peer = peer();
    let robot_report = dir.join("robot.json");
    let robot = spawn(
        {
            let mut c = ns.command(&peer);
            c.args(["--domain", "12", "--duration", "7"])
                .arg("--limits")
                .arg(limits(&dir))
                .arg("--report")
                .arg(&robot_report);
            c
        },
        "fake_g1 (robot)",
    );
    let ball = spawn_local("bk-ball", &cfg, &[]);
    // The robot named by its address (as on the robot's network); the
    // intruder below writes from the same host, so it is the first-heard rule
    // that refuses it.
    let bridge = spawn_bridge(&ns, &cfg, &["--robot-address", "127.0.0.1"]);
    std::thread::sleep(Duration::from_millis(300));
    let runtime = spawn_local("bk-runtime", &cfg, &[]);
    std::thread::sleep(Duration::from_secs(4));
    let intruded = monotonic_s();
    let intruder = spawn(
        {
            let mut c = ns.command(&peer);
            c.args(["--domain", "12", "--duration", "1.5"])
                .arg("--report")
                .arg(dir.join("intruder.json"));
            c
        },
        "fake_g1 (intruder)",
    );
    finish(intruder, "fake_g1 (intruder)", Duration::from_secs(30));
    finish(robot, "fake_g1 (robot)", Duration::from_secs(30));
    signal(&bridge, "-INT");
    let (out, err) = finish_both(bridge, "bk-g1-bridge", Duration::from_secs(20));
    interrupt(runtime);
    interrupt(ball);
    let p = report(&robot_report);
    let ev = events(&p);
    println!("bridge: {out}\nrobot: {p}\nevents: {ev:?}");
    let b: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert!(
        b["counters"]["foreign_states"].as_u64().unwrap() > 10,
        "{b}"
    );
    assert!(err.contains("second participant"), "{err}");
    // The robot got commands before, and damping from the intrusion on.
    assert!(
        ev.iter().any(|(t, k)| *t < intruded && k == "commands"),
        "{ev:?}"
    );
    let damped = ev
        .iter()
        .find(|(t, k)| *t > intruded && k == "damping")
        .map(|(t, _)| t - intruded)
        .expect("damping after the second writer");
    println!("second writer → damping after {:.1} ms", damped * 1e3);
    assert!(
        !ev.iter()
            .any(|(t, k)| *t > intruded + damped && k == "commands"),
        "no command after it without a reset: {ev:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Who may move the robot, by address: a bridge told that the robot is at an
/// address no participant advertises (`--robot-address`, as
/// `g1_bridge.robot_address`) refuses the only `rt/lowstate` writer there is
/// and sends it nothing.
#[test]
fn a_lowstate_writer_at_another_address_than_the_robots_is_refused() {
    let Some((_serial, dir, cfg, ns)) = world("address", 13) else {
        return;
    };
    let peer = peer();
    let robot_report = dir.join("robot.json");
    let robot = spawn(
        {
            let mut c = ns.command(&peer);
            c.args(["--domain", "13", "--duration", "3"])
                .arg("--report")
                .arg(&robot_report);
            c
        },
        "fake_g1 (elsewhere)",
    );
    // 192.0.2.0/24 is reserved for documentation: only a name here.
    let bridge = spawn_bridge(&ns, &cfg, &["--robot-address", "192.0.2.7"]);
    finish(robot, "fake_g1 (elsewhere)", Duration::from_secs(30));
    signal(&bridge, "-INT");
    let (out, err) = finish_both(bridge, "bk-g1-bridge", Duration::from_secs(20));
    let p = report(&robot_report);
    println!("bridge: {out}\nrobot: {p}");
    let b: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert!(
        b["counters"]["foreign_states"].as_u64().unwrap() > 10,
        "{b}"
    );
    assert!(err.contains("not the robot's address 192.0.2.7"), "{err}");
    assert!(
        events(&p).iter().all(|(_, k)| k != "commands"),
        "no command to a robot at another address: {p}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
