//! The simulated actuators against MuJoCo (an independent engine) on ASAP's G1
//! MJCF: every joint's step response with the pelvis pinned, and the robot on
//! one foot and squatting under load (`bk_trainer::sim::mujoco`). Needs `python3`
//! with the `mujoco` package (CI installs it); skipped, with the reason, where
//! the project data or MuJoCo is missing outside CI.

use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_trainer::sim::mujoco::{cross_check, tilt};

#[test]
fn the_actuators_match_mujoco_within_the_stated_tolerances() {
    let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml") else {
        return;
    };
    if !bk_tests::mujoco_available() {
        return;
    }
    let checks = cross_check(&mjcf).expect("both engines play every scenario");
    assert_eq!(checks.len(), NUM_JOINTS + 2);
    // Pinned pelvis, a 0.3 rad step on each joint in turn (rapier's explicit
    // PD at 200 Hz against MuJoCo's at 1 kHz): the stepped joint within
    // 0.04 rad RMS over 0.4 s, every joint within 0.1 rad at every tick.
    // (Measured: 0.003-0.026 rad RMS, largest 0.062 rad, the ankle rolls.)
    for (t, c) in checks.iter().take(NUM_JOINTS).enumerate() {
        let d = &c.difference;
        assert!(
            d.joint_rms[t] < 0.04 && d.max_abs < 0.1,
            "{}: RMS {:.4} rad, max {:.4} rad",
            JOINTS[t].name,
            d.joint_rms[t],
            d.max_abs
        );
        // and both reach the target's neighbourhood: this is a step response
        let target = c.scenario.commands[0].q[t] as f64;
        let q0 = c.scenario.q0[t];
        for q in [&c.rapier.q, &c.mujoco.q] {
            let moved = q.last().unwrap()[t] - q0;
            assert!(
                moved * (target - q0) > 0.0 && moved.abs() > 0.5 * (target - q0).abs(),
                "{}: moved {moved:.3} towards {:.3}",
                JOINTS[t].name,
                target - q0
            );
        }
    }
    // Under load (free pelvis, stiff standing gains, soles on the ground):
    // the pelvis height within 2 cm RMS, the knee within 0.03 rad RMS.
    // (Measured: 0.7 cm and 0.4 cm; 0.014 and 0.004 rad. The tilt is reported,
    // not bounded: the engines' contacts differ, see the README.)
    for c in &checks[NUM_JOINTS..] {
        let d = &c.difference;
        println!(
            "{}: pelvis height RMS {:.4} m, knee RMS {:.4} rad, final tilt rapier {:.3} / MuJoCo {:.3} rad",
            c.scenario.name,
            d.base_height_rms,
            d.joint_rms[3],
            tilt(c.rapier.base_quat.last().unwrap()),
            tilt(c.mujoco.base_quat.last().unwrap())
        );
        assert!(d.base_height_rms < 0.02, "{}: {d:?}", c.scenario.name);
        assert!(d.joint_rms[3] < 0.03, "{}: {d:?}", c.scenario.name);
    }
}

/// MuJoCo keeps a free joint's angular velocity in the body's own frame (its
/// linear velocity in the world's): the MuJoCo plant reports the ball's spin in
/// the world frame, as rapier's is, by rotating it with the ball's orientation.
/// Checked against MuJoCo's own world-frame velocity and a hand value: a ball
/// turned 90° about x, spinning at 5 rad/s about its own z, spins about −y.
#[test]
fn the_mujoco_plant_reports_the_balls_spin_in_the_world_frame() {
    if !bk_tests::mujoco_available() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("bk-spin-frame-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("g1_mujoco.py");
    std::fs::write(&script, bk_trainer::sim::mujoco::SCRIPT).unwrap();
    let probe = r#"
import importlib.util, json, sys
import mujoco, numpy as np
spec = importlib.util.spec_from_file_location("g1m", sys.argv[1])
g1m = importlib.util.module_from_spec(spec)
spec.loader.exec_module(g1m)
m = mujoco.MjModel.from_xml_string('<mujoco><option gravity="0 0 0"/><worldbody>'
    '<body name="ball"><freejoint/><geom type="sphere" size="0.11" mass="0.43"/></body>'
    '</worldbody></mujoco>')
d = mujoco.MjData(m)
h = 0.5 ** 0.5
d.qpos[3:7] = [h, h, 0.0, 0.0]
d.qvel[3:6] = [0.0, 0.0, 5.0]
mujoco.mj_forward(m, d)
v = np.zeros(6)
mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, 1, v, 0)
w = g1m.world_angular_velocity(d.qpos[3:7], d.qvel[3:6])
print(json.dumps({"plant": [float(x) for x in w], "mujoco": [float(x) for x in v[:3]]}))
"#;
    let out = std::process::Command::new("python3")
        .args(["-c", probe])
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let get = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (plant, mujoco) = (get("plant"), get("mujoco"));
    for (i, want) in [0.0, -5.0, 0.0].into_iter().enumerate() {
        assert!((plant[i] - want).abs() < 1e-9, "plant {plant:?}");
        assert!((mujoco[i] - want).abs() < 1e-9, "MuJoCo {mujoco:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
