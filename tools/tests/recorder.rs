//! `record()` over iceoryx2: every published message lands in the file, rotation
//! by size splits the recording into complete files (each with a summary), and a
//! rotated recording reads back in order.

use bk_firmware_config::ServiceNames;
use bk_runtime::ipc::{create_node, publisher};
use bk_shared::ipc::{BallState, JointCommand, LowState, TickRecord};
use bk_tools::record::{Durability, Event, Rotation, record, rotated_path};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

#[test]
fn every_message_is_recorded_and_rotation_splits_files() {
    let services = ServiceNames::under(&format!("bk_rec_test_{}", std::process::id()));
    let dir = std::env::temp_dir().join(format!("bk-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("r.mcap");
    let stop = Arc::new(AtomicBool::new(false));
    let (s2, o2, stop2) = (services.clone(), out.clone(), stop.clone());
    let (ready, ready_rx) = std::sync::mpsc::channel();
    let recorder = std::thread::spawn(move || {
        record(
            &s2,
            &o2,
            Rotation {
                bytes: Some(64 * 1024),
                seconds: None,
            },
            Durability::default(),
            None,
            &stop2,
            |e| {
                if e == Event::Subscribed {
                    let _ = ready.send(());
                }
            },
        )
        .unwrap()
    });
    // The recorder's subscribers first (iceoryx2 keeps no history): on a slow
    // machine a fixed 200 ms sleep was not always enough.
    ready_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("the recorder subscribed");
    let node = create_node("bk_rec_test_pub").unwrap();
    let low = publisher::<LowState>(&node, &services.low_state).unwrap();
    let rec = publisher::<TickRecord>(&node, &services.tick_record).unwrap();
    let cmd = publisher::<JointCommand>(&node, &services.joint_command).unwrap();
    let ball = publisher::<BallState>(&node, &services.ball_state).unwrap();
    // A robot's low state: tilted 0.2 rad about x, the left knee bent.
    let tilt = [0.1f32.cos(), 0.1f32.sin(), 0.0, 0.0];
    for k in 1..=600u64 {
        let mut l = LowState::new();
        l.sequence = k;
        l.timestamp_ns = k * 5_000_000;
        l.imu_quat = tilt;
        l.joint_pos = bk_shared::joints::DEFAULT_POSE;
        l.joint_pos[3] = 0.8;
        low.send_copy(l).unwrap();
        let mut r = TickRecord::new();
        r.sequence = k;
        rec.send_copy(r).unwrap();
        let mut c = JointCommand::new();
        c.sequence = k;
        cmd.send_copy(c).unwrap();
        // The estimator's ball, 0.4 m ahead of the pelvis, every other tick.
        if k % 2 == 0 {
            let mut b = BallState::new();
            (b.valid, b.sequence, b.timestamp_ns) = (1, k, l.timestamp_ns);
            b.position = [0.4, -0.1, -0.68];
            ball.send_copy(b).unwrap();
        }
        if k.is_multiple_of(50) {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    std::thread::sleep(Duration::from_millis(100));
    stop.store(true, Ordering::Release);
    let files = recorder.join().unwrap();
    assert!(files.len() >= 3, "{} files", files.len());
    for (i, f) in files.iter().enumerate() {
        assert_eq!(f.path, rotated_path(&out, i as u32));
        let bytes = std::fs::read(&f.path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
        let stats = summary.stats.unwrap();
        assert_eq!(stats.message_count, f.messages.values().sum::<u64>());
    }
    let paths: Vec<_> = files.iter().map(|f| f.path.clone()).collect();
    let r = bk_tools::log::read(&paths).unwrap();
    assert_eq!(r.records.len(), 600);
    assert_eq!(r.commands.len(), 600);
    let seqs: Vec<u64> = r.records.iter().map(|x| x.sequence).collect();
    assert_eq!(seqs, (1..=600).collect::<Vec<_>>(), "in order, none lost");
    assert_eq!(r.counts["/bk/low_state"], 600);
    // No ground truth (as on the robot): after IMU_GRACE low states the views
    // come from the IMU at a fixed height and the measured joint angles.
    let imu_views = 600 - bk_tools::record::IMU_GRACE as u64;
    assert_eq!(r.counts["/tf"], imu_views);
    assert_eq!(r.counts["/viz/base_pose"], imu_views);
    // The estimator's ball, drawn in the pelvis frame once the IMU draws the robot.
    // (every ball after the 100th low state: 250 of 300, a few more when the
    // recorder took a burst of low states before the balls beside them)
    let balls = r.counts["/viz/ball"];
    assert!((250..=300).contains(&balls), "{balls}");
    let scene = first_message(&paths, "/viz/ball");
    let e = &scene["entities"][0];
    assert_eq!(e["frame_id"], "pelvis");
    assert_eq!(
        e["spheres"][0]["pose"]["position"]["x"].as_f64().unwrap() as f32,
        0.4
    );
    let v = first_message(&paths, "/tf");
    let base = v["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["parent_frame_id"] == "world")
        .unwrap();
    let near = |a: &serde_json::Value, b: f32| (a.as_f64().unwrap() - b as f64).abs() < 1e-6;
    assert!(near(
        &base["translation"]["z"],
        bk_tools::channels::IMU_BASE_HEIGHT_M
    ));
    assert!(near(&base["translation"]["x"], 0.0) && near(&base["translation"]["y"], 0.0));
    let rot = &base["rotation"];
    assert!(
        near(&rot["w"], tilt[0]) && near(&rot["x"], tilt[1]),
        "{rot}"
    );
    assert_eq!(base["child_frame_id"], "pelvis");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The first JSON message on `topic` in a recording's files.
fn first_message(paths: &[std::path::PathBuf], topic: &str) -> serde_json::Value {
    paths
        .iter()
        .find_map(|p| {
            let bytes = std::fs::read(p).unwrap();
            mcap::MessageStream::new(&bytes)
                .unwrap()
                .map(|m| m.unwrap())
                .find(|m| m.channel.topic == topic)
                .map(|m| serde_json::from_slice(&m.data).unwrap())
        })
        .unwrap_or_else(|| panic!("no {topic} message"))
}
