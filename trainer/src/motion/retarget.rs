//! Retargeting human motion (24 SMPL joint positions per frame, `*.human.csv`)
//! to the G1 by inverse kinematics on the G1 model.
//!
//! Per frame: (1) scale — the human's positions about the pelvis are scaled by
//! the ratio of the G1's leg length (thigh + shank) to the human's (mean over
//! the motion); (2) root — the pelvis position is the scaled human
//! pelvis, its orientation from the hip line (y) and the pelvis → spine
//! direction (z); (3) IK — the 23 joint angles minimise the squared distances of
//! fourteen G1 key points (hips, knees, ankles, toes, shoulders, elbows,
//! hands) to their targets, plus a small pull towards the previous frame's
//! angles, by damped Gauss–Newton (Levenberg–Marquardt) with the joint limits
//! enforced after every step; (4) foot placement — the root is lowered or raised
//! so the lowest sole point touches the ground. The result is a `*.robot.csv`.

use crate::files::csv::{self, CsvError};
use crate::model::Model;
use crate::motion::{Frame, Motion};
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// The SMPL joints, in the order of the `*.human.csv` columns.
pub const SMPL_JOINTS: [&str; 24] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// Key points: SMPL joint, G1 frame, offset in that frame, weight.
/// (No head: the G1's head frame sits at the top of its short torso, 0.4 m from
/// where a scaled human head is; the shoulders set the torso.)
const KEYS: [(&str, &str, [f64; 3], f64); 12] = [
    ("left_hip", "left_hip_roll_link", [0.0; 3], 1.0),
    ("right_hip", "right_hip_roll_link", [0.0; 3], 1.0),
    ("left_knee", "left_knee_link", [0.0; 3], 1.0),
    ("right_knee", "right_knee_link", [0.0; 3], 1.0),
    ("left_ankle", "left_ankle_roll_link", [0.0; 3], 2.0),
    ("right_ankle", "right_ankle_roll_link", [0.0; 3], 2.0),
    ("left_foot", "left_ankle_roll_link", [0.12, 0.0, -0.03], 1.0),
    (
        "right_foot",
        "right_ankle_roll_link",
        [0.12, 0.0, -0.03],
        1.0,
    ),
    ("left_shoulder", "left_shoulder_roll_link", [0.0; 3], 0.5),
    ("right_shoulder", "right_shoulder_roll_link", [0.0; 3], 0.5),
    ("left_elbow", "left_elbow_link", [0.0; 3], 0.5),
    ("right_elbow", "right_elbow_link", [0.0; 3], 0.5),
];

/// The wrists follow the elbows' forearm direction (the 23-joint G1 has no wrist
/// joints): targets for the hand frames, lightly weighted.
const HANDS: [(&str, &str, f64); 2] = [
    ("left_wrist", "left_rubber_hand", 0.3),
    ("right_wrist", "right_rubber_hand", 0.3),
];

/// A human motion: per frame, time and the 24 joint positions (world, z up).
#[derive(Clone, Debug, PartialEq)]
pub struct HumanMotion {
    /// Times, s.
    pub times: Vec<f64>,
    /// Joint positions per frame.
    pub joints: Vec<[Vector3<f64>; 24]>,
}

/// The columns of a `*.human.csv` file.
pub fn human_csv_columns() -> Vec<String> {
    let mut c = vec!["frame".to_string(), "time_s".to_string()];
    for j in SMPL_JOINTS {
        for a in ["x", "y", "z"] {
            c.push(format!("{j}_{a}"));
        }
    }
    c
}

impl HumanMotion {
    /// Parses `*.human.csv` text.
    pub fn parse(text: &str, path: &str) -> Result<HumanMotion, CsvError> {
        let owned = human_csv_columns();
        let columns: Vec<&str> = owned.iter().map(String::as_str).collect();
        let mut m = HumanMotion {
            times: Vec::new(),
            joints: Vec::new(),
        };
        for r in csv::records(text, path, &columns)? {
            let t = r.number(1)?;
            if m.times.last().is_some_and(|p| t <= *p) {
                return Err(r.error(format!("time_s = {t} does not increase")));
            }
            let mut j = [Vector3::zeros(); 24];
            for (k, v) in j.iter_mut().enumerate() {
                *v = Vector3::new(
                    r.number(2 + 3 * k)?,
                    r.number(3 + 3 * k)?,
                    r.number(4 + 3 * k)?,
                );
            }
            m.times.push(t);
            m.joints.push(j);
        }
        if m.times.len() < 2 {
            return Err(CsvError {
                path: path.to_string(),
                line: 2,
                reason: "a motion needs at least two frames".into(),
            });
        }
        Ok(m)
    }

    /// Reads a `*.human.csv` file.
    pub fn read(path: &std::path::Path) -> Result<HumanMotion, CsvError> {
        Self::parse(&csv::read(path)?, &path.display().to_string())
    }
}

fn smpl(name: &str) -> usize {
    SMPL_JOINTS
        .iter()
        .position(|j| *j == name)
        .expect("a SMPL joint name")
}

/// How the retargeting went.
#[derive(Clone, Debug, PartialEq)]
pub struct RetargetReport {
    /// The human-to-G1 scale.
    pub scale: f64,
    /// RMS key-point distance after IK, m (over all frames and key points).
    pub keypoint_rms_m: f64,
}

/// The human's mean leg length (hip → knee → ankle), both legs, every frame.
fn mean_human_leg(human: &HumanMotion) -> f64 {
    let mut sum = 0.0;
    for j in &human.joints {
        for side in ["left", "right"] {
            let p = |n: &str| j[smpl(&format!("{side}_{n}"))];
            sum += ((p("hip") - p("knee")).norm() + (p("knee") - p("ankle")).norm()) / 2.0;
        }
    }
    sum / human.joints.len() as f64
}

/// Retargets `human` to the G1 `model`.
pub fn retarget(model: &Model, human: &HumanMotion) -> (Motion, RetargetReport) {
    let frame = |n: &str| model.frame(n).unwrap_or_else(|| panic!("the G1 has {n}"));
    let keys: Vec<(usize, &crate::model::Frame, Vector3<f64>, f64)> = KEYS
        .iter()
        .map(|(h, g, off, w)| (smpl(h), frame(g), Vector3::from(*off), *w))
        .chain(
            HANDS
                .iter()
                .map(|(h, g, w)| (smpl(h), frame(g), Vector3::zeros(), *w)),
        )
        .collect();
    // Scale: leg lengths (hip → ankle), G1 in its default pose.
    let q0 = model
        .q_from_table(&bk_shared::joints::DEFAULT_POSE.map(f64::from))
        .expect("G1");
    let poses0 = model.body_poses(&Isometry3::identity(), &q0);
    let at = |n: &str, poses: &[Isometry3<f64>]| {
        (model.frame_pose(poses, frame(n)) * Point3::origin()).coords
    };
    // thigh + shank, which bending does not change
    let g1_leg = (at("left_hip_roll_link", &poses0) - at("left_knee_link", &poses0)).norm()
        + (at("left_knee_link", &poses0) - at("left_ankle_roll_link", &poses0)).norm();
    let scale = g1_leg / mean_human_leg(human);
    // The G1's pelvis frame sits above its hips; SMPL's pelvis joint is between
    // them: place the root so the hip midpoints coincide.
    let g1_hips = (at("left_hip_roll_link", &poses0) + at("right_hip_roll_link", &poses0)) / 2.0;
    let map = model.table_to_model().expect("G1");
    let mut q = [0.0f64; NUM_JOINTS];
    for (t, v) in q.iter_mut().enumerate() {
        *v = bk_shared::joints::DEFAULT_POSE[t] as f64;
    }
    let sole = [
        (frame("left_ankle_roll_link"), [-0.05, 0.12]),
        (frame("right_ankle_roll_link"), [-0.05, 0.12]),
    ];
    let mut frames = Vec::with_capacity(human.joints.len());
    let (mut err2, mut n_err) = (0.0f64, 0usize);
    for (k, j) in human.joints.iter().enumerate() {
        let pelvis = j[smpl("pelvis")];
        let y = (j[smpl("left_hip")] - j[smpl("right_hip")]).normalize();
        let up = j[smpl("spine1")] - pelvis;
        let z = (up - y * up.dot(&y)).normalize();
        let x = y.cross(&z);
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[x, y, z]),
        ));
        let origin = pelvis * scale;
        let hips = origin + ((j[smpl("left_hip")] + j[smpl("right_hip")]) / 2.0 - pelvis) * scale;
        let root = hips - rot * g1_hips;
        let base = Isometry3::from_parts(Translation3::from(root), rot);
        let targets: Vec<Vector3<f64>> = keys
            .iter()
            .map(|(h, ..)| origin + (j[*h] - pelvis) * scale)
            .collect();
        let prev = q;
        let residual = |qt: &[f64; NUM_JOINTS]| -> DVector<f64> {
            let mut qt_model = vec![0.0; model.dof()];
            for (t, &m) in map.iter().enumerate() {
                qt_model[m] = qt[t];
            }
            let poses = model.body_poses(&base, &qt_model);
            let mut r = DVector::zeros(3 * keys.len() + NUM_JOINTS);
            for (i, (_, f, off, w)) in keys.iter().enumerate() {
                let p = model.frame_pose(&poses, f) * Point3::from(*off);
                let d = (p.coords - targets[i]) * w.sqrt();
                r.fixed_rows_mut::<3>(3 * i).copy_from(&d);
            }
            for t in 0..NUM_JOINTS {
                r[3 * keys.len() + t] = 0.1 * (qt[t] - prev[t]);
            }
            r
        };
        let mut mu = 1e-3;
        let mut r = residual(&q);
        for _ in 0..30 {
            let h = 1e-6;
            let mut jac = DMatrix::zeros(r.len(), NUM_JOINTS);
            for t in 0..NUM_JOINTS {
                let mut qp = q;
                qp[t] += h;
                let col = (residual(&qp) - &r) / h;
                jac.set_column(t, &col);
            }
            let jtj = jac.transpose() * &jac + DMatrix::identity(NUM_JOINTS, NUM_JOINTS) * mu;
            let g = jac.transpose() * &r;
            let Some(step) = jtj.cholesky().map(|c| c.solve(&(-g))) else {
                break;
            };
            let mut qn = q;
            for t in 0..NUM_JOINTS {
                qn[t] = JOINTS[t].clamp_position((q[t] + step[t]) as f32) as f64;
            }
            let rn = residual(&qn);
            if rn.norm_squared() < r.norm_squared() {
                let done = r.norm_squared() - rn.norm_squared() < 1e-10;
                q = qn;
                r = rn;
                mu = (mu * 0.3).max(1e-7);
                if done {
                    break;
                }
            } else {
                mu *= 10.0;
                if mu > 1e3 {
                    break;
                }
            }
        }
        for (i, (.., w)) in keys.iter().enumerate() {
            err2 += r.fixed_rows::<3>(3 * i).norm_squared() / w;
            n_err += 1;
        }
        // Foot placement: the lowest sole point on the ground.
        let mut qm = vec![0.0; model.dof()];
        for (t, &m) in map.iter().enumerate() {
            qm[m] = q[t];
        }
        let poses = model.body_poses(&base, &qm);
        let mut lowest = f64::INFINITY;
        for (f, [xb, xf]) in &sole {
            for sx in [*xb, *xf] {
                for sy in [-0.03, 0.03] {
                    lowest =
                        lowest.min((model.frame_pose(&poses, f) * Point3::new(sx, sy, -0.03)).z);
                }
            }
        }
        let mut root_pos = root;
        root_pos.z -= lowest;
        frames.push(Frame {
            time: human.times[k],
            root_pos,
            root_rot: rot,
            q,
            dq: [0.0; NUM_JOINTS],
        });
    }
    let rate_hz = (frames.len() - 1) as f64 / (frames[frames.len() - 1].time - frames[0].time);
    let mut m = Motion { frames, rate_hz };
    m.differentiate();
    (
        m,
        RetargetReport {
            scale,
            keypoint_rms_m: (err2 / n_err.max(1) as f64).sqrt(),
        },
    )
}

/// A motion as `*.robot.csv` text.
pub fn to_robot_csv(m: &Motion) -> String {
    let mut s = crate::motion::robot_csv_columns().join(",");
    s.push('\n');
    for (i, f) in m.frames.iter().enumerate() {
        let q = f.root_rot.quaternion();
        s.push_str(&format!(
            "{i},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            f.time, f.root_pos.x, f.root_pos.y, f.root_pos.z, q.i, q.j, q.k, q.w
        ));
        for v in f.q {
            s.push_str(&format!(",{v:.6}"));
        }
        s.push('\n');
    }
    s
}

/// Per-joint RMS difference between two motions frame by frame (the shorter
/// length), radians, joint-table order.
pub fn joint_rms(a: &Motion, b: &Motion) -> [f64; NUM_JOINTS] {
    let n = a.frames.len().min(b.frames.len()).max(1);
    let mut out = [0.0; NUM_JOINTS];
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        for (o, (x, y)) in out.iter_mut().zip(fa.q.iter().zip(&fb.q)) {
            *o += (x - y).powi(2);
        }
    }
    out.map(|s| (s / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A "human" made from the G1 itself: its key points at a known pose; the
    /// retargeting must find a pose that puts the key points back (scale 1).
    #[test]
    fn retargeting_the_robots_own_key_points_recovers_them() {
        let model = Model::builtin_g1();
        let mut pose = bk_shared::joints::DEFAULT_POSE.map(f64::from);
        pose[9] = 0.8; // right knee
        pose[6] = -0.6; // right hip pitch
        pose[18] = 0.5; // left elbow
        let base = Isometry3::translation(0.0, 0.0, 0.78);
        let qm = model.q_from_table(&pose).unwrap();
        let poses = model.body_poses(&base, &qm);
        let at = |n: &str, off: [f64; 3]| {
            (model.frame_pose(&poses, model.frame(n).unwrap()) * Point3::from(off)).coords
        };
        let mut j = [Vector3::zeros(); 24];
        j[smpl("pelvis")] = base.translation.vector;
        j[smpl("spine1")] = base.translation.vector + Vector3::new(0.0, 0.0, 0.1);
        for (h, g, off, _) in KEYS {
            j[smpl(h)] = at(g, off);
        }
        for (h, g, _) in HANDS {
            j[smpl(h)] = at(g, [0.0; 3]);
        }
        let human = HumanMotion {
            times: vec![0.0, 1.0 / 30.0],
            joints: vec![j, j],
        };
        let (m, report) = retarget(&model, &human);
        assert!((report.scale - 1.0).abs() < 1e-6, "{}", report.scale);
        assert!(report.keypoint_rms_m < 0.02, "{report:?}");
        let f = &m.frames[1];
        assert!((f.q[9] - 0.8).abs() < 0.1, "knee {}", f.q[9]);
        assert!((f.q[6] + 0.6).abs() < 0.1, "hip {}", f.q[6]);
        // written and read back as a robot reference
        let back = Motion::parse_robot_csv(&to_robot_csv(&m), "x").unwrap();
        assert_eq!(back.frames.len(), 2);
        assert!(joint_rms(&back, &m).iter().all(|r| *r < 1e-5));
    }
}
