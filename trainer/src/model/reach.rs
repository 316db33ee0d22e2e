//! The kicking foot's speed envelope: how fast a point of the right foot can
//! move, in each direction, at a pose of the robot, with every joint at most
//! at its velocity limit.
//!
//! The point's velocity is `v = J(q) q̇` with `J`'s columns `∂p/∂q_i`; over the
//! box `|q̇_i| ≤ q̇_i,max` the largest speed along a unit direction `u` is
//! `max uᵀ J q̇ = Σ_i |uᵀ J_i| q̇_i,max` (each joint at its limit, in the
//! direction that helps). It is an upper bound on what a policy can reach:
//! the motors' torque–speed envelope reaches zero torque at the velocity limit
//! ([`crate::sim::actuator`]), the training ends an episode past it, and the
//! swing must accelerate the leg there within the motors' peak torques; none
//! of that is counted here.
//!
//! The pelvis is held still: only the kicking leg's joints move the point. (A
//! bound that also counts the stance leg's joints swinging the pelvis at their
//! limits is no bound worth drawing: over 50 m/s.)

use super::Model;
use nalgebra::{Isometry3, Point3, Vector3};

/// `J`'s columns for the point `local` of body `body` at the pose (`base`,
/// `q`), world frame, the pelvis (the root) held still, by central
/// differences (step 1e-6 rad): one column per movable joint in
/// [`Model::joints`] order (zero for the joints that do not move it).
pub fn point_jacobian(
    model: &Model,
    base: &Isometry3<f64>,
    q: &[f64],
    body: usize,
    local: &Point3<f64>,
) -> Vec<Vector3<f64>> {
    const H: f64 = 1e-6;
    let poses0 = model.body_poses(base, q);
    // The point in the pelvis's frame, and that frame's rotation at q.
    let point = |poses: &[Isometry3<f64>]| (poses[0].inverse() * (poses[body] * local)).coords;
    let still = poses0[0].rotation;
    let mut qh = q.to_vec();
    (0..q.len())
        .map(|i| {
            qh[i] = q[i] + H;
            let a = point(&model.body_poses(base, &qh));
            qh[i] = q[i] - H;
            let b = point(&model.body_poses(base, &qh));
            qh[i] = q[i];
            still * ((a - b) / (2.0 * H))
        })
        .collect()
}

/// The largest speed along the unit direction `u` with `|q̇_i| ≤ limits[i]`:
/// `Σ_i |uᵀ J_i| limits[i]`, m/s.
pub fn max_speed_along(jacobian: &[Vector3<f64>], limits: &[f64], u: &Vector3<f64>) -> f64 {
    jacobian
        .iter()
        .zip(limits)
        .map(|(j, l)| u.dot(j).abs() * l)
        .sum()
}

/// The joints' velocity limits, rad/s, [`Model::joints`] order.
pub fn velocity_limits(model: &Model) -> Vec<f64> {
    model.joints().map(|j| j.limit.velocity).collect()
}

/// The envelope in the horizontal plane: for `n` directions at angles
/// `2πk/n` from `forward` (flattened; counter-clockwise seen from above),
/// `(angle in degrees in (−180, 180], the largest speed)`.
pub fn horizontal_envelope(
    jacobian: &[Vector3<f64>],
    limits: &[f64],
    forward: &Vector3<f64>,
    n: usize,
) -> Vec<(f64, f64)> {
    let f = Vector3::new(forward.x, forward.y, 0.0)
        .try_normalize(1e-12)
        .unwrap_or(Vector3::x());
    let left = Vector3::z().cross(&f);
    (0..n)
        .map(|k| {
            let mut a = 360.0 * k as f64 / n as f64;
            if a > 180.0 {
                a -= 360.0;
            }
            let r = a.to_radians();
            let u = f * r.cos() + left * r.sin();
            (a, max_speed_along(jacobian, limits, &u))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_speed_bound_hand_computed() {
        // Two joints moving the point (1, 0, 0) and (0.3, 0.4, 0) m/rad, limits
        // 10 and 20 rad/s: along x, 10 · 1 + 20 · 0.3 = 16; along y, 0 + 20 · 0.4
        // = 8; along −x the same as along x.
        let j = [Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.3, 0.4, 0.0)];
        let l = [10.0, 20.0];
        assert!((max_speed_along(&j, &l, &Vector3::x()) - 16.0).abs() < 1e-12);
        assert!((max_speed_along(&j, &l, &Vector3::y()) - 8.0).abs() < 1e-12);
        assert!((max_speed_along(&j, &l, &-Vector3::x()) - 16.0).abs() < 1e-12);
        let e = horizontal_envelope(&j, &l, &Vector3::x(), 4);
        let a: Vec<f64> = e.iter().map(|p| p.0).collect();
        assert_eq!(a, vec![0.0, 90.0, 180.0, -90.0]);
        assert!((e[1].1 - 8.0).abs() < 1e-12 && (e[2].1 - 16.0).abs() < 1e-12);
    }

    #[test]
    fn the_g1_foot_jacobian_against_a_lever_arm() {
        let model = Model::builtin_g1();
        let q = vec![0.0; model.dof()];
        let base = Isometry3::translation(0.0, 0.0, 0.8);
        let foot = model.frame("right_ankle_roll_link").unwrap();
        let local = foot.offset * Point3::new(0.1, 0.0, -0.02);
        let jac = point_jacobian(&model, &base, &q, foot.body, &local);
        let names: Vec<&str> = model.joints().map(|j| j.name.as_str()).collect();
        let at = |n: &str| names.iter().position(|m| *m == n).unwrap();
        // A joint of the other leg or the arms does not move the right foot
        // with the pelvis still; the right hip pitch does, by ω × r: its
        // column is (axis × (p − joint origin)).
        assert!(jac[at("left_knee_joint")].norm() < 1e-9);
        assert!(jac[at("waist_yaw_joint")].norm() < 1e-9);
        let i = at("right_hip_pitch_joint");
        let poses = model.body_poses(&base, &q);
        let b = &model.bodies[i + 1];
        let joint = b.joint.as_ref().unwrap();
        let frame = poses[b.parent.unwrap()] * joint.origin;
        let axis = frame.rotation * joint.axis.into_inner();
        let p = poses[foot.body] * local;
        let expected = axis.cross(&(p - Point3::from(frame.translation.vector)));
        assert!(
            (jac[i] - expected).norm() < 1e-6,
            "{} vs {}",
            jac[i],
            expected
        );
    }
}
