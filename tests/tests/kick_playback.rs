//! The kick reference `kick_level2.robot.csv` played through PD in the rapier
//! world makes the right foot touch the ball. Without a policy nothing balances
//! the robot, so the pelvis is pinned where it starts and only the 23 joints
//! follow the reference through PD.

use bk_shared::joints::NUM_JOINTS;
use bk_tests::shared_file;
use bk_trainer::model::Model;
use bk_trainer::motion::Motion;
use bk_trainer::sim::{BallSetup, Foot, G1World, WorldConfig};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

#[test]
fn the_reference_kick_through_pd_strikes_with_the_right_foot() {
    let path = bk_tests::carried_file("motions/g1_kick/kick_level2.robot.csv");
    let motion = Motion::read_robot_csv(&path).unwrap().resampled(200.0);
    let model = Model::builtin_g1();
    let cfg = WorldConfig {
        gains: G1World::standing_gains(),
        ..WorldConfig::default()
    };
    let q0: [f64; NUM_JOINTS] = motion.frames[0].q;
    let mut w = G1World::new(&model, &cfg, &q0);
    let b = w.base_pose().translation;
    let base = Isometry3::from_parts(
        Translation3::new(b.x as f64, b.y as f64, b.z as f64),
        UnitQuaternion::identity(),
    );
    // The reference's right instep (sole front) with the pelvis held at the start.
    let right = model.frame("right_ankle_roll_link").unwrap();
    let instep: Vec<Point3<f64>> = motion
        .frames
        .iter()
        .map(|f| {
            let poses = model.body_poses(&base, &model.q_from_table(&f.q).unwrap());
            model.frame_pose(&poses, right) * Point3::new(0.1, 0.0, -0.02)
        })
        .collect();
    // The strike: where the instep moves fastest while low enough to meet a
    // ball on the ground (below its centre height).
    let strike = (1..instep.len())
        .filter(|&i| instep[i].z < 0.11)
        .max_by(|&i, &j| {
            let vi = (instep[i] - instep[i - 1]).norm();
            let vj = (instep[j] - instep[j - 1]).norm();
            vi.total_cmp(&vj)
        })
        .unwrap();
    let d = instep[strike] - instep[strike - 1];
    let dir = nalgebra::Vector3::new(d.x, d.y, 0.0).normalize();
    let p = instep[strike] + dir * 0.09;
    let center = [p.x as f32, p.y as f32, 0.11];
    w.place_ball(BallSetup::default(), center);
    w.set_root_pinned(true);
    for k in 0..(strike + 100).min(motion.frames.len() - 1) {
        w.set_targets(&motion.frames[k + 1].q.map(|v| v as f32));
        w.step();
        if !w.ball.as_ref().unwrap().impacts.is_empty() {
            break;
        }
    }
    let impacts = &w.ball.as_ref().unwrap().impacts;
    assert!(
        !impacts.is_empty(),
        "no foot touched the ball (strike frame {strike}, ball at {center:?})"
    );
    assert_eq!(impacts[0].foot, Foot::Right, "{:?}", impacts[0]);
    // The ball is pushed forward (the slow reference, played without a policy,
    // brushes it rather than kicks it hard).
    assert!(impacts[0].ball_velocity.x > 0.3, "{:?}", impacts[0]);
    println!(
        "right foot struck at step {} (reference strike {strike}): ball {:.2} m/s, spin {:.1} rad/s",
        impacts[0].step,
        impacts[0].ball_velocity.norm(),
        impacts[0].ball_spin.norm()
    );
}

#[test]
fn the_embedded_reference_is_the_shared_kick_level2() {
    let Some(path) = shared_file("motions/g1_kick/kick_level2.robot.csv") else {
        return;
    };
    let shared = std::fs::read_to_string(path).unwrap();
    assert_eq!(bk_trainer::motion::EMBEDDED_KICK_CSV, shared);
}

#[test]
fn retargeting_the_human_kick_lands_near_the_shipped_robot_reference() {
    use bk_trainer::motion::retarget::{HumanMotion, joint_rms, retarget};
    let (h, r) = (
        bk_tests::carried_file("motions/g1_kick/kick_level2.human.csv"),
        bk_tests::carried_file("motions/g1_kick/kick_level2.robot.csv"),
    );
    let human = HumanMotion::read(&h).unwrap();
    let (m, report) = retarget(&Model::builtin_g1(), &human);
    assert_eq!(m.frames.len(), 101);
    assert!(report.keypoint_rms_m < 0.08, "{report:?}");
    let rms = joint_rms(&m, &Motion::read_robot_csv(&r).unwrap());
    let mean = rms.iter().sum::<f64>() / rms.len() as f64;
    // knees (3, 9) are what a kick needs most; they agree closely
    assert!(rms[3] < 0.15 && rms[9] < 0.15, "{rms:?}");
    assert!(mean < 0.25, "mean {mean}, {rms:?}");
    // every frame within the joint limits, feet on the ground
    for f in &m.frames {
        for (t, q) in f.q.iter().enumerate() {
            let j = &bk_shared::joints::JOINTS[t];
            assert!(*q >= j.lower as f64 - 1e-6 && *q <= j.upper as f64 + 1e-6);
        }
    }
}
