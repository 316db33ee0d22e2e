//! The built-in G1 model against ASAP's URDF in the project data folder, and
//! Unitree's differently structured 23-DoF G1 reported joint by joint.

use bk_shared::JOINTS;
use bk_tests::shared_file;
use bk_trainer::model::{JointDifference, Model, ModelError, RobotDescription};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ASAP_URDF: &str = "robots/g1/g1_29dof_anneal_23dof.urdf";

#[test]
fn builtin_matches_urdf() {
    let Some(path) = shared_file(ASAP_URDF) else {
        return;
    };
    let from_urdf = RobotDescription::from_urdf_file(&path).unwrap();
    let builtin = RobotDescription::builtin_g1();
    // The built-in data is the URDF's, number for number.
    assert_eq!(builtin, from_urdf);
    // And it is what the generator writes today (nobody edited it by hand).
    let generated = from_urdf.to_rust("../shared/robots/g1/g1_29dof_anneal_23dof.urdf");
    let committed = include_str!("../../trainer/src/model/g1_data.rs");
    assert_eq!(
        generated, committed,
        "regenerate with `bk-train model --urdf ... --emit-rust`"
    );
}

#[test]
fn forward_kinematics_matches_urdf_at_random_poses() {
    let Some(path) = shared_file(ASAP_URDF) else {
        return;
    };
    let urdf = Model::g1_from_urdf_file(&path).unwrap();
    let builtin = Model::builtin_g1();
    // Same joint order, axes and limits as the table (and as each other).
    assert_eq!(urdf.joints().count(), 23);
    for ((a, b), spec) in urdf.joints().zip(builtin.joints()).zip(JOINTS.iter()) {
        assert_eq!(a.name, spec.name);
        assert_eq!(a, b);
        assert_eq!(
            a.axis.into_inner(),
            nalgebra::Vector3::from(spec.axis.unit().map(f64::from))
        );
        assert!((a.limit.lower - spec.lower as f64).abs() < 1e-6);
        assert!((a.limit.upper - spec.upper as f64).abs() < 1e-6);
    }
    // Same merged inertias.
    for (a, b) in urdf.bodies.iter().zip(&builtin.bodies) {
        assert_eq!(a.name, b.name);
        assert!((a.mass.mass - b.mass.mass).abs() < 1e-12);
        assert!((a.mass.com - b.mass.com).norm() < 1e-12);
        assert!((a.mass.inertia - b.mass.inertia).norm() < 1e-12);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let ends = [
        "left_ankle_roll_link",
        "right_ankle_roll_link",
        "left_rubber_hand",
        "right_rubber_hand",
    ];
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let q_table: [f64; 23] = std::array::from_fn(|i| {
            rng.random_range(JOINTS[i].lower as f64..JOINTS[i].upper as f64)
        });
        let base = Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.8,
            ),
            UnitQuaternion::from_euler_angles(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-3.0..3.0),
            ),
        );
        let pa = urdf.body_poses(&base, &urdf.q_from_table(&q_table).unwrap());
        let pb = builtin.body_poses(&base, &builtin.q_from_table(&q_table).unwrap());
        for name in ends {
            let a = urdf.frame_pose(&pa, urdf.frame(name).unwrap());
            let b = builtin.frame_pose(&pb, builtin.frame(name).unwrap());
            worst = worst.max((a.translation.vector - b.translation.vector).norm());
        }
    }
    assert!(worst < 1e-3, "worst foot/hand distance {worst} m");
}

#[test]
fn forward_kinematics_hand_computed_knee() {
    // Only the left knee bent by 90°. In the knee body frame the ankle pitch
    // joint sits at its URDF origin (0, -9.4445e-5, -0.30001); in the knee joint
    // frame before the rotation it is Ry(90°) of that: x' = z, z' = -x, i.e.
    // (-0.30001, -9.4445e-5, 0).
    let m = Model::builtin_g1();
    let mut q = [0.0; 23];
    q[3] = std::f64::consts::FRAC_PI_2;
    let p = m.body_poses(&Isometry3::identity(), &q);
    let knee = p[4];
    let ankle = p[5];
    let rel = knee.inverse() * ankle;
    let t = rel.translation.vector;
    assert!(
        (t - nalgebra::Vector3::new(0.0, -9.4445e-5, -0.30001)).norm() < 1e-12,
        "{t}"
    );
    let r0 = knee.rotation * UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), -q[3]);
    let t_parent = r0.inverse() * (ankle.translation.vector - knee.translation.vector);
    assert!(
        (t_parent - nalgebra::Vector3::new(-0.30001, -9.4445e-5, 0.0)).norm() < 1e-9,
        "{t_parent}"
    );
}

#[test]
fn unitree_23dof_reports_exactly_which_joints_differ() {
    let Some(path) = shared_file("robots/g1/g1_23dof.urdf") else {
        return;
    };
    let err = Model::g1_from_urdf_file(&path).unwrap_err();
    let ModelError::TableMismatch { differences, .. } = &err else {
        panic!("{err}")
    };
    let missing: Vec<_> = differences
        .iter()
        .filter_map(|d| match d {
            JointDifference::Missing { name, .. } => Some(name.as_str()),
            _ => None,
        })
        .collect();
    let extra: Vec<_> = differences
        .iter()
        .filter_map(|d| match d {
            JointDifference::Extra { name, .. } => Some(name.as_str()),
            _ => None,
        })
        .collect();
    let moved: Vec<_> = differences
        .iter()
        .filter_map(|d| match d {
            JointDifference::Order {
                name,
                model_index,
                table_index,
            } => Some((name.as_str(), *model_index, *table_index)),
            _ => None,
        })
        .collect();
    assert_eq!(missing, ["waist_roll_joint", "waist_pitch_joint"]);
    assert_eq!(extra, ["left_wrist_roll_joint", "right_wrist_roll_joint"]);
    // The legs and waist yaw keep their places; every arm joint is shifted.
    assert_eq!(
        moved,
        [
            ("left_shoulder_pitch_joint", 13, 15),
            ("left_shoulder_roll_joint", 14, 16),
            ("left_shoulder_yaw_joint", 15, 17),
            ("left_elbow_joint", 16, 18),
            ("right_shoulder_pitch_joint", 18, 19),
            ("right_shoulder_roll_joint", 19, 20),
            ("right_shoulder_yaw_joint", 20, 21),
            ("right_elbow_joint", 21, 22),
        ]
    );
    // Nothing else differs (the shared joints' axes and limits agree).
    assert_eq!(
        differences.len(),
        missing.len() + extra.len() + moved.len(),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("waist_roll_joint (table index 13) is missing"),
        "{text}"
    );
}

#[test]
fn motion_csv_columns_follow_the_joint_table() {
    for level in 1..=3 {
        let path = bk_tests::carried_file(&format!("motions/g1_kick/kick_level{level}.robot.csv"));
        let text = std::fs::read_to_string(&path).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        assert_eq!(header.len(), 9 + 23, "{}", path.display());
        for (i, spec) in JOINTS.iter().enumerate() {
            assert_eq!(header[9 + i], spec.name, "{}", path.display());
        }
    }
}
