//! Planted feet in the kick reference.
//!
//! The retargeted kick slides its support foot: over the kick window the left
//! ankle moves 12 cm across the ground while the pelvis follows the human's
//! path, and the return to the stance slides both feet to the default pose's
//! places. A policy that tracks such a reference learns to slide, which a
//! stiff contact (rapier) forgives and a soft one (MuJoCo) does not. Planting
//! keeps each foot that stands where it was put: the support foot at its pose
//! at the window's start, the kicking foot where it lands after the strike,
//! flat on the ground, by solving each standing leg's six joints for that pose
//! (damped least squares) with the pelvis as the reference has it; in the
//! return the pelvis moves over the planted feet as the default pose stands.

use crate::model::FEET;
use crate::model::{Frame as ModelFrame, Model};
use crate::motion::Motion;
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector6};
use serde::{Deserialize, Serialize};

/// The reference's feet in a training task (`--feet`). A run's settings
/// without the field read as `retargeted` (what runs before planting used);
/// the command line's default is `planted`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceFeet {
    /// As retargeted: the support foot slides 17 cm (the task of the policies
    /// trained before planting, the shipped banana kick among them).
    #[default]
    Retargeted,
    /// Planted ([`plant`]): each standing foot stays where it was set down.
    Planted,
}

/// The `--feet` flag, one definition for every command that builds a task.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct FeetArg {
    /// The kick reference's feet: `planted` (each standing foot kept where it
    /// was set down; the shipped prior's task) or `retargeted` (as the mocap
    /// retargeting left them: the support foot slides 17 cm; the task of the
    /// policies trained before planting).
    #[arg(id = "feet", long = "feet", value_name = "FEET", value_enum, default_value_t = ReferenceFeet::Planted)]
    pub set: ReferenceFeet,
}

/// Joint-table index of each leg's first joint (hip pitch): six joints each,
/// hip pitch, roll, yaw, knee, ankle pitch, ankle roll.
pub const LEG_START: [usize; 2] = [0, 6];

/// Height above the ground below which a foot counts as set down, m.
pub const LANDED_M: f64 = 0.02;

/// Frames over which a foot's target blends from the reference's own pose to
/// the planted one when it is planted after the start.
const BLEND_FRAMES: usize = 4;

/// What planting did.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantReport {
    /// Horizontal travel of each foot while it stands, before planting, m (the
    /// largest distance from where it was planted).
    pub skate_before: [f64; 2],
    /// The same after planting, m.
    pub skate_after: [f64; 2],
    /// Largest position error of a planted foot after the solve, m.
    pub residual: f64,
    /// The frame from which the kicking (right) foot stands, if it lands.
    pub right_lands: Option<usize>,
}

/// A leg's pose error: position (world, m) then rotation vector (world, rad).
fn pose_error(target: &Isometry3<f64>, at: &Isometry3<f64>) -> Vector6<f64> {
    let p = target.translation.vector - at.translation.vector;
    let r = (target.rotation * at.rotation.inverse()).scaled_axis();
    Vector6::new(p.x, p.y, p.z, r.x, r.y, r.z)
}

fn foot_pose(
    model: &Model,
    foot: &ModelFrame,
    root: &Isometry3<f64>,
    q: &[f64; NUM_JOINTS],
) -> Isometry3<f64> {
    let poses = model.body_poses(root, &model.q_from_table(q).expect("a G1 model"));
    model.frame_pose(&poses, foot)
}

/// Solves leg `leg` (0 left, 1 right) of `q` so that its foot frame reaches
/// `target` with the pelvis at `root`: damped least squares on a numerical
/// Jacobian, within the joint table's limits, from `q` as given. Returns the
/// remaining position error, m.
pub fn solve_leg(
    model: &Model,
    root: &Isometry3<f64>,
    q: &mut [f64; NUM_JOINTS],
    leg: usize,
    target: &Isometry3<f64>,
) -> f64 {
    let foot = model.frame(FEET[leg]).expect("the G1 has feet");
    let s = LEG_START[leg];
    let h = 1e-6;
    let damping = 1e-4;
    for _ in 0..100 {
        let e = pose_error(target, &foot_pose(model, foot, root, q));
        if e.fixed_rows::<3>(0).norm() < 1e-6 && e.fixed_rows::<3>(3).norm() < 1e-5 {
            break;
        }
        let mut jac = Matrix6::zeros();
        for c in 0..6 {
            let mut qh = *q;
            qh[s + c] += h;
            let eh = pose_error(target, &foot_pose(model, foot, root, &qh));
            // d(at)/dq = -d(error)/dq
            jac.set_column(c, &((e - eh) / h));
        }
        let jt = jac.transpose();
        let step = (jt * jac + Matrix6::identity() * damping)
            .try_inverse()
            .map(|m| m * jt * e)
            .unwrap_or_else(Vector6::zeros);
        for c in 0..6 {
            let spec = &JOINTS[s + c];
            q[s + c] = (q[s + c] + step[c]).clamp(spec.lower as f64, spec.upper as f64);
        }
    }
    let at = foot_pose(model, foot, root, q);
    (target.translation.vector - at.translation.vector).norm()
}

/// `pose` turned flat (its heading kept) at height `z`.
fn flat_at(pose: &Isometry3<f64>, z: f64) -> Isometry3<f64> {
    let (_, _, yaw) = pose.rotation.euler_angles();
    let mut t = pose.translation.vector;
    t.z = z;
    Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn blend(a: &Isometry3<f64>, b: &Isometry3<f64>, w: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(a.translation.vector.lerp(&b.translation.vector, w)),
        a.rotation.slerp(&b.rotation, w),
    )
}

/// Plants the feet of `motion` over frames `start..=end`. The support (left)
/// foot first: each frame's pelvis is moved with the ground-plane motion
/// (position and heading) that takes the left foot back to where `start` has
/// it, so the body keeps its pose relative to the support foot while that foot
/// stays put; the leg is then solved for the foot flat on the ground at the
/// height it has at `start`. The right foot is planted from the first frame
/// after `strike` where it is within [`LANDED_M`] of that ground. From
/// `return_from` on (the return to the stance) the pelvis moves, by the same
/// smoothstep as the return's joints, to where `stance` (a joint-table pose)
/// puts it over its feet. Joint velocities are differentiated anew; the waist
/// and arm joints are left as they are.
pub fn plant(
    model: &Model,
    motion: &mut Motion,
    (start, end): (usize, usize),
    strike: usize,
    return_from: usize,
    stance: &[f64; NUM_JOINTS],
) -> PlantReport {
    let feet = FEET.map(|n| model.frame(n).expect("the G1 has feet"));
    let poses_of = |motion: &Motion, k: usize| {
        let f = &motion.frames[k];
        feet.map(|foot| foot_pose(model, foot, &f.root_pose(), &f.q))
    };
    let before: Vec<[Isometry3<f64>; 2]> = (start..=end).map(|k| poses_of(motion, k)).collect();
    let ground = before[0][0].translation.z;
    let left_at = flat_at(&before[0][0], ground);

    // The support foot: the whole body moves with it back to its start.
    // (`flat_at` z = 0: the ground-plane position and heading.)
    let anchor = flat_at(&before[0][0], 0.0);
    for k in start..=end {
        let shift = anchor * flat_at(&before[k - start][0], 0.0).inverse();
        let f = &mut motion.frames[k];
        let root = shift * f.root_pose();
        f.root_pos = root.translation.vector;
        f.root_rot = root.rotation;
    }
    let anchored: Vec<[Isometry3<f64>; 2]> = (start..=end).map(|k| poses_of(motion, k)).collect();
    let right_lands = (strike.max(start)..=end).find(|&k| {
        let r = &anchored[k - start][1];
        r.translation.z - ground < LANDED_M
    });
    let planted: [Option<(usize, Isometry3<f64>)>; 2] = [
        Some((start, left_at)),
        right_lands.map(|k| (k, flat_at(&anchored[k - start][1], ground))),
    ];
    // How far each standing foot travels over the ground from where it was
    // set down.
    let skate = |poses: &[[Isometry3<f64>; 2]]| -> [f64; 2] {
        std::array::from_fn(|i| match planted[i] {
            Some((from, _)) => {
                let at = poses[from - start][i].translation.vector;
                poses[from - start..]
                    .iter()
                    .map(|p| {
                        let d = p[i].translation.vector - at;
                        (d.x * d.x + d.y * d.y).sqrt()
                    })
                    .fold(0.0, f64::max)
            }
            None => 0.0,
        })
    };
    let skate_before = skate(&before);

    // Where the stance pose puts the pelvis relative to its feet: the offset
    // from the feet's midpoint, in the pelvis heading frame.
    let stance_feet = feet.map(|f| foot_pose(model, f, &Isometry3::identity(), stance));
    let stance_offset =
        -(stance_feet[0].translation.vector + stance_feet[1].translation.vector) / 2.0;

    let f_return = motion.frames[return_from.min(end)];
    let mut residual = 0.0f64;
    for k in start..=end {
        let targets: [Option<Isometry3<f64>>; 2] = std::array::from_fn(|i| {
            let (from, at) = planted[i]?;
            if k < from {
                return None;
            }
            let w = if from == start {
                1.0
            } else {
                ((k - from + 1) as f64 / BLEND_FRAMES as f64).min(1.0)
            };
            Some(blend(&anchored[k - start][i], &at, w))
        });
        let mut f = motion.frames[k];
        if k > return_from
            && let (Some(l), Some(r)) = (targets[0], targets[1])
        {
            let n = (end - return_from).max(1) as f64;
            let u = (k - return_from) as f64 / n;
            let w = u * u * (3.0 - 2.0 * u);
            let mid = (l.translation.vector + r.translation.vector) / 2.0;
            let (_, _, yaw) = f.root_rot.euler_angles();
            let heading = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
            let over = mid + heading * stance_offset;
            f.root_pos = f_return.root_pos.lerp(&over, w);
        }
        let root = f.root_pose();
        for (leg, t) in targets.iter().enumerate() {
            if let Some(t) = t {
                residual = residual.max(solve_leg(model, &root, &mut f.q, leg, t));
            }
        }
        motion.frames[k] = f;
    }
    motion.differentiate();
    let after: Vec<[Isometry3<f64>; 2]> = (start..=end).map(|k| poses_of(motion, k)).collect();
    PlantReport {
        skate_before,
        skate_after: skate(&after),
        residual,
        right_lands,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ball::calibration::ContactPreset;
    use crate::sim::env::KickTask;
    use crate::sim::world::WorldConfig;

    #[test]
    fn solve_leg_reaches_a_pose_the_leg_can_take() {
        // A target made by forward kinematics from known angles is reached
        // from the default pose.
        let model = Model::builtin_g1();
        let root = Isometry3::translation(0.0, 0.0, 0.8);
        let mut known = bk_shared::joints::DEFAULT_POSE.map(f64::from);
        known[0] = -0.4; // hip pitch
        known[1] = 0.1; // hip roll
        known[3] = 0.8; // knee
        known[4] = -0.3; // ankle pitch
        let foot = model.frame(FEET[0]).unwrap();
        let target = foot_pose(&model, foot, &root, &known);
        let mut q = bk_shared::joints::DEFAULT_POSE.map(f64::from);
        let residual = solve_leg(&model, &root, &mut q, 0, &target);
        assert!(residual < 1e-5, "residual {residual}");
        let at = foot_pose(&model, foot, &root, &q);
        assert!(pose_error(&target, &at).norm() < 1e-4);
        // The other leg and the body are left alone.
        assert_eq!(q[6..], bk_shared::joints::DEFAULT_POSE.map(f64::from)[6..]);
    }

    #[test]
    fn planted_reference_keeps_its_standing_feet_still() {
        let pose = bk_shared::joints::DEFAULT_POSE.map(f64::from);
        let task = KickTask::new(
            Model::builtin_g1(),
            WorldConfig::default(),
            ContactPreset::Legacy.ball_setup(),
            &Motion::embedded_kick(),
            0.5,
            0.9,
        )
        .return_to(&pose, 20);
        let raw = task.motion.clone();
        let task = task.plant_feet(20, &pose);
        let r = task.planting.clone().unwrap();
        eprintln!("{r:?}");
        assert!(
            r.skate_before[0] > 0.05,
            "the retargeted support foot slides"
        );
        assert!(r.skate_after[0] < 0.002, "{r:?}");
        // The support heel rises in the follow-through past the ankle's
        // limits: flat on the ground is met within 6 mm there.
        assert!(r.residual < 0.006, "{r:?}");
        let lands = r.right_lands.expect("the kicking foot lands");
        assert!(lands > task.strike_frame && lands <= task.window.1 - 20);
        assert!(r.skate_after[1] < 0.002, "{r:?}");
        // Arms and waist untouched.
        for k in task.window.0..=task.window.1 {
            assert_eq!(task.motion.frames[k].q[12..], raw.frames[k].q[12..]);
        }
        // The swing leg before landing untouched.
        for k in task.window.0..lands {
            assert_eq!(task.motion.frames[k].q[6..12], raw.frames[k].q[6..12]);
        }
    }
}
