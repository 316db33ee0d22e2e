//! End to end: `bk-record`, `bk-sim` and `bk-runtime` as separate processes over
//! iceoryx2; the runtime plays the embedded kick reference (a frozen policy
//! whose actions are zero) on the simulated G1 for a few seconds; then the
//! recording's summary and counts are checked with the mcap crate's readers and
//! the recording is replayed through the runtime's loop: every command bit-exact.

use bk_shared::ipc::{Message, truth_flags};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use bk_tests::workspace_bin as bin;

fn interrupt(child: &Child) {
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
}

fn wait(mut child: Child, what: &str, limit: Duration) -> String {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let (mut out, mut err) = (String::new(), String::new());
            if let Some(mut o) = child.stdout.take() {
                std::io::Read::read_to_string(&mut o, &mut out).unwrap();
            }
            if let Some(mut e) = child.stderr.take() {
                std::io::Read::read_to_string(&mut e, &mut err).unwrap();
            }
            assert!(status.success(), "{what} failed: {status}\n{out}\n{err}");
            return out;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("{what} did not stop within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

struct Run {
    dir: PathBuf,
    config: PathBuf,
    mcap: PathBuf,
    /// Physics steps bk-sim reported (each published one low state).
    sim_steps: u64,
}

/// Records a run of `ticks` control ticks of sim + runtime (+ recorder), in real
/// time or in lock-step.
fn run_stack(tag: &str, lockstep: bool, ticks: u64, recorder_args: &[&str]) -> Run {
    let (dir, config) = bk_tests::sim_run_folder(&format!("e2e-{tag}"));
    let mcap_path = dir.join("run.mcap");
    let cfg = config.to_str().unwrap();

    // The recorder first, so the runtime's first tick is on file.
    let mut recorder = Command::new(bin("bk-record"))
        .args(["--config", cfg, "--output", mcap_path.to_str().unwrap()])
        .args(recorder_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    bk_tools::record::await_recording(recorder.stderr.take().unwrap(), Duration::from_secs(30))
        .unwrap();
    let mut sim_args = vec!["--config", cfg, "--pin-pelvis"];
    let ticks_arg = ticks.to_string();
    let mut rt_args = vec!["--config", cfg, "--max-ticks", &ticks_arg, "--log", "warn"];
    if lockstep {
        sim_args.push("--lockstep");
        rt_args.push("--lockstep");
    }
    let sim = Command::new(bin("bk-sim"))
        .args(&sim_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The runtime starts once the simulator publishes the robot's state.
    bk_tests::await_low_state(&config);
    let t0 = Instant::now();
    let runtime = Command::new(bin("bk-runtime"))
        .args(&rt_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let runtime_out = wait(runtime, "bk-runtime", Duration::from_secs(60));
    let took = t0.elapsed();
    assert!(
        runtime_out.contains(&format!("stopped after {ticks} ticks")),
        "{runtime_out}"
    );
    std::thread::sleep(Duration::from_millis(200));
    interrupt(&sim);
    let sim_out = wait(sim, "bk-sim", Duration::from_secs(20));
    interrupt(&recorder);
    let rec_out = wait(recorder, "bk-record", Duration::from_secs(20));
    println!("[{tag}] runtime took {took:?}\n{runtime_out}{sim_out}{rec_out}");
    let sim_steps = sim_out
        .split("bk-sim: ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no step count in {sim_out:?}"));
    Run {
        dir,
        config,
        mcap: mcap_path,
        sim_steps,
    }
}

#[test]
fn sim_runtime_and_recorder_then_a_bit_exact_replay() {
    // With the G1's meshes embedded (../shared has them; the product does not need them).
    let meshes = bk_tests::shared_file("robots/g1/mjcf/meshes").filter(|d| d.is_dir());
    let mesh_args = meshes
        .as_ref()
        .map_or(vec![], |d| vec!["--meshes", d.to_str().unwrap()]);
    let run = run_stack("rt", false, 1000, &mesh_args);
    let (config, mcap_path) = (run.config.clone(), run.mcap.clone());
    let cfg = config.to_str().unwrap();
    let dir = run.dir.clone();
    // The file: indexed, with a summary whose statistics agree with a full read.
    let bytes = std::fs::read(&mcap_path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats = summary.stats.as_ref().expect("statistics");
    assert!(!summary.chunk_indexes.is_empty());
    let topics: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
    for t in [
        "/bk/tick_record/raw",
        "/bk/joint_command",
        "/bk/low_state",
        "/viz/ball",
    ] {
        assert!(topics.iter().any(|x| x == t), "{t} missing from {topics:?}");
    }
    let recording = bk_tools::log::read(std::slice::from_ref(&mcap_path)).unwrap();
    let total: u64 = recording.counts.values().sum();
    assert_eq!(stats.message_count, total);
    assert_eq!(recording.records.len(), 1000, "every tick recorded");
    assert_eq!(recording.commands.len(), 1000);
    assert_eq!(recording.counts["/bk/joint_command"], 1000);
    // Every state the simulator published is on file (one per step and the
    // first); how many steps it managed in the runtime's 5 s depends on the
    // machine, so that is not asserted.
    assert!(
        recording.counts["/bk/low_state/raw"] > run.sim_steps,
        "{} low states recorded, {} steps",
        recording.counts["/bk/low_state/raw"],
        run.sim_steps
    );
    // The indexed reader agrees on one channel's count.
    let cmd_channel = summary
        .channels
        .values()
        .find(|c| c.topic == "/bk/joint_command/raw")
        .unwrap()
        .id;
    assert_eq!(stats.channel_message_counts[&cmd_channel], 1000);
    // The robot's frames: a FrameTransforms with every link for each ground-truth
    // sample once joint angles have arrived, each naming every model body.
    let tf = summary
        .channels
        .values()
        .find(|c| c.topic == "/tf")
        .expect("a /tf channel");
    let frames = stats.channel_message_counts[&tf.id];
    assert!(frames > 100, "{frames} frame messages");
    let mut seen = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/tf" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let children: Vec<&str> = v["transforms"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t["child_frame_id"].as_str().unwrap())
                .collect();
            let model = bk_trainer::model::Model::builtin_g1();
            assert_eq!(children.len(), model.bodies.len());
            assert!(
                model
                    .bodies
                    .iter()
                    .all(|b| children.contains(&b.name.as_str()))
            );
            seen += 1;
            if seen == 3 {
                break;
            }
        }
    }
    assert_eq!(seen, 3);
    // and the robot's primitives, frame-locked to those frames
    let robot = summary
        .channels
        .values()
        .find(|c| c.topic == "/viz/robot")
        .expect("a /viz/robot channel");
    assert!(stats.channel_message_counts[&robot.id] >= 1);
    // The meshes: one message, an entity per body on its /tf frame, every
    // link's STL embedded byte for byte.
    if let Some(dir) = &meshes {
        let channel = summary
            .channels
            .values()
            .find(|c| c.topic == bk_tools::meshes::ROBOT_MESHES_TOPIC)
            .expect("a mesh channel");
        assert_eq!(stats.channel_message_counts[&channel.id], 1);
        let m = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .find(|m| m.channel.topic == bk_tools::meshes::ROBOT_MESHES_TOPIC)
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let model = bk_trainer::model::Model::builtin_g1();
        let entities = v["entities"].as_array().unwrap();
        let mut models = 0;
        use base64::Engine;
        for e in entities {
            let body = e["frame_id"].as_str().unwrap();
            assert!(model.bodies.iter().any(|b| b.name == body), "{body}");
            assert_eq!(e["frame_locked"], true);
            models += e["models"].as_array().unwrap().len();
        }
        let stl_files = std::fs::read_dir(dir)
            .unwrap()
            .filter(|f| {
                let name = f
                    .as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .into_owned();
                model
                    .frames
                    .iter()
                    .any(|fr| name == format!("{}.STL", fr.name))
            })
            .count();
        assert_eq!(models, stl_files, "every link mesh in the folder");
        let pelvis = entities.iter().find(|e| e["frame_id"] == "pelvis").unwrap();
        let data = pelvis["models"][0]["data"].as_str().unwrap();
        let decoded = base64::engine::general_purpose::STANDARD
            .decode(data)
            .unwrap();
        assert_eq!(decoded, std::fs::read(dir.join("pelvis.STL")).unwrap());
        println!("meshes: {} entities, {models} models", entities.len());
    }
    // An independent reader (the reference `mcap` Python package) reads the
    // file and every JSON message validates against its channel's schema.
    if let Some(text) = bk_tests::validate_mcap(&mcap_path) {
        for topic in [
            "/tf ",
            "/viz/robot ",
            "/viz/ball ",
            "/bk/joint_command 1000",
        ] {
            assert!(text.contains(topic), "{topic} in {text}");
        }
        assert!(text.contains("valid: "), "{text}");
        if meshes.is_some() {
            assert!(text.contains("/viz/robot_meshes 1"), "{text}");
        }
        // Every 3-D, transform and log message is valid by Foxglove's own
        // schemas, not only by the ones this file carries.
        if bk_tests::foxglove_schemas().is_some() {
            let line = text.lines().find(|l| l.starts_with("foxglove: ")).unwrap();
            for t in [
                "foxglove.FrameTransforms",
                "foxglove.SceneUpdate",
                "foxglove.PoseInFrame",
                "foxglove.Log",
            ] {
                assert!(line.contains(t), "{t}: {line}");
            }
            println!("{line}");
        }
    }

    // The runtime ran the reference: soft start, running, and the kick reached the ball.
    let modes: Vec<u32> = recording.status.iter().map(|s| s.mode).collect();
    assert!(modes.contains(&(bk_shared::ipc::RuntimeMode::Running as u32)));
    let last = recording.truth.last().expect("ground truth recorded");
    println!(
        "ball after the run: at {:?}, flags {:#x}",
        last.ball_position, last.flags
    );
    assert_ne!(
        last.flags & truth_flags::RIGHT_FOOT_TOUCHED,
        0,
        "the right foot reached the ball"
    );

    // Replay: the same commands, bit for bit.
    let r = bk_tools::log::replay(&config, None, &recording, 0.0).unwrap();
    assert!(r.is_exact(), "{r:?}");
    assert_eq!((r.compared, r.matched), (1000, 1000));

    // bk-replay says the same.
    let out = Command::new(bin("bk-replay"))
        .args([mcap_path.to_str().unwrap(), "--config", cfg])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("1000 identical (bit-exact)"), "{text}");

    // HIL: the recorded inputs into a fresh runtime at the recorded timing.
    let mut hil = Command::new(bin("bk-replay"))
        .args([
            mcap_path.to_str().unwrap(),
            "--config",
            cfg,
            "--hil",
            "--wait-s",
            "60",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The runtime starts once bk-replay listens (it must hear tick 1).
    let hil_err = bk_tools::record::await_line(
        hil.stderr.take().unwrap(),
        bk_tools::hil::HIL_READY_LINE,
        "bk-replay --hil",
        Duration::from_secs(60),
    )
    .unwrap();
    let runtime = Command::new(bin("bk-runtime"))
        .args(["--config", cfg, "--max-ticks", "1100", "--log", "warn"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (status, hil_out, _) =
        bk_tests::wait_output(hil, "bk-replay --hil", Duration::from_secs(120));
    let said = hil_err.join().unwrap();
    assert!(
        status.success(),
        "bk-replay --hil failed: {status}\n{hil_out}\n{said}"
    );
    wait(runtime, "bk-runtime (HIL)", Duration::from_secs(60));
    println!("{hil_out}");
    assert!(
        hil_out.contains("HIL: fed 1000 recorded ticks"),
        "{hil_out}"
    );
    assert!(hil_out.contains("(bit-exact)"), "{hil_out}");

    // A copy cut half-way through its ticks (after the meshes' chunk, when
    // they are embedded) reads up to the cut, which it names; one cut
    // inside its first chunk is a clear error, not a panic.
    let mesh_channel = summary
        .channels
        .values()
        .find(|c| c.topic == bk_tools::meshes::ROBOT_MESHES_TOPIC)
        .map(|c| c.id);
    let after_meshes = summary
        .chunk_indexes
        .iter()
        .filter(|c| mesh_channel.is_some_and(|id| c.message_index_offsets.contains_key(&id)))
        .map(|c| (c.chunk_start_offset + c.chunk_length) as usize)
        .max()
        .unwrap_or(0);
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..(after_meshes + bytes.len()) / 2]).unwrap();
    let r = bk_tools::log::read(std::slice::from_ref(&cut)).unwrap();
    let c = r.cut.expect("cut");
    assert!(c.path.ends_with("cut.mcap") && c.messages > 0, "{c}");
    assert!(r.records.len() < 1000, "{}", r.records.len());
    std::fs::write(&cut, &bytes[..200]).unwrap();
    let e = bk_tools::log::read(&[cut]).unwrap_err().to_string();
    assert!(
        e.contains("cut.mcap") && e.contains("unreadable after 0 messages"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn lockstep_runs_are_deterministic_and_replay_bit_exactly() {
    let a = run_stack("lsa", true, 600, &[]);
    let b = run_stack("lsb", true, 600, &[]);
    let ra = bk_tools::log::read(std::slice::from_ref(&a.mcap)).unwrap();
    let rb = bk_tools::log::read(std::slice::from_ref(&b.mcap)).unwrap();
    assert_eq!(ra.records.len(), 600);
    assert_eq!(ra.commands.len(), 600);
    // Two runs, the same bytes: every tick's inputs and every command.
    for (x, y) in ra.records.iter().zip(&rb.records) {
        assert_eq!(x.as_bytes(), y.as_bytes(), "tick {}", x.sequence);
    }
    for (x, y) in ra.commands.iter().zip(&rb.commands) {
        assert_eq!(x.as_bytes(), y.as_bytes(), "command {}", x.sequence);
    }
    // simulated time: tick k runs on the state of (k - 1) periods
    assert_eq!(ra.records[10].now_ns, 10 * 5_000_000);
    let r = bk_tools::log::replay(&a.config, None, &ra, 0.0).unwrap();
    assert!(r.is_exact(), "{r:?}");
    assert_eq!(r.matched, 600);
    let _ = std::fs::remove_dir_all(&a.dir);
    let _ = std::fs::remove_dir_all(&b.dir);
}
