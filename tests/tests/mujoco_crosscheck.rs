//! The simulated actuators against MuJoCo (an independent engine) on ASAP's G1
//! MJCF: every joint's step response with the pelvis pinned, and the robot on
//! one foot and squatting under load (`bk_trainer::mujoco`). Needs `python3`
//! with the `mujoco` package (CI installs it); skipped, with the reason, where
//! the project data or MuJoCo is missing outside CI.

use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_trainer::mujoco::{cross_check, tilt};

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
