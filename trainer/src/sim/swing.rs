//! The full-torque swing: the dynamic side of the kicking foot's speed
//! envelope ([`crate::model::reach`] is the kinematic side).
//!
//! The pelvis is pinned where the reference has it at its backswing (the
//! window's frame whose instep lies furthest behind the ball along the kick
//! direction `d`), the robot at rest in that frame's pose. Each physics step,
//! every joint of the kicking leg is pushed, through the Jacobian's
//! transpose, to speed the instep along `d` (`τ_i ∝ dᵀ J_i`, `J` the instep's
//! Jacobian with the pelvis still, [`PUSH_N`]), clipped to the largest torque
//! its motors give at its speed ([`crate::sim::actuator::JointDrive::torque_limit`]:
//! the torque–speed envelope we train on); the other joints hold the pose. The instep's speed along
//! `d` as it reaches the ball is what that greedy swing gets: not a proof of
//! the best any controller could do (a swing through a longer backswing, or
//! one that uses the stance leg and the pelvis, may get more), but measured
//! on the same motors and joint limits as the policies.

use super::env::{INSTEP, KickTask, reference_strike};
use super::world::{G1World, isometry};
use super::{Foot, MotorCommand};
use bk_shared::joints::NUM_JOINTS;
use nalgebra::Point3;

/// The force along `d` the swing asks of the instep, N: each kicking-leg
/// joint is commanded `Jᵢᵀ d` times this (a Jacobian-transpose push), which
/// its drive clips to its torque–speed envelope; at this size every joint
/// with a lever of 5 cm or more along `d` is at its envelope.
pub const PUSH_N: f64 = 3000.0;

/// The kicking leg's joints, joint-table order (right hip pitch to ankle roll).
pub const KICKING_LEG: std::ops::RangeInclusive<usize> = 6..=11;

/// One physics step of the swing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingSample {
    /// Time from the start, s.
    pub t: f64,
    /// The instep's position along `d` from the ball's centre, m (the ball is
    /// reached at `−r`).
    pub s: f64,
    /// The instep's speed along `d`, m/s.
    pub along: f64,
    /// The instep's speed, m/s.
    pub speed: f64,
}

/// A swing ([`full_torque_swing`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Swing {
    /// The reference frame it started from (the backswing).
    pub start_frame: usize,
    /// Every physics step.
    pub samples: Vec<SwingSample>,
    /// The instep's speed along `d` when it first reached the ball's back
    /// (`s ≥ −r`), m/s; `None` if it never did.
    pub at_ball: Option<f64>,
    /// The largest speed along `d` before then (or over the whole swing), m/s.
    pub peak: f64,
}

/// The full-torque swing of `task`'s kicking leg from its backswing, for at
/// most `max_steps` physics steps (5 ms each) or until the instep reaches the
/// ball.
pub fn full_torque_swing(task: &KickTask, max_steps: usize) -> Swing {
    let model = &task.model;
    let d = task.world_kick_direction();
    let r = task.ball.ball.radius;
    let ball = task.ball_centre_in_reference();
    let (_, instep) = reference_strike(model, &task.motion, r);
    let along = |k: usize| (instep[k].coords - ball).dot(&d);
    let start_frame = (task.window.0..task.strike_frame.max(task.window.0 + 1))
        .min_by(|&a, &b| along(a).total_cmp(&along(b)))
        .unwrap_or(task.window.0);
    let f = &task.motion.frames[start_frame];
    let mut world = G1World::with_base(model, &task.world, &f.q, &f.root_pose(), None);
    world.set_root_pinned(true);
    let gains = G1World::standing_gains();
    let map = model.table_to_model().expect("a G1 model");
    let dt = world.world.integration_parameters.dt as f64;
    let mut samples = Vec::with_capacity(max_steps);
    let (mut at_ball, mut peak) = (None, 0.0f64);
    for step in 0..max_steps {
        let qt = world.joint_positions();
        let q = model.q_from_table(&qt.map(f64::from)).expect("a G1 model");
        let jac = task.instep_jacobian_at(&isometry(&world.base_pose()), &q);
        let commands: [MotorCommand; NUM_JOINTS] = std::array::from_fn(|t| {
            if KICKING_LEG.contains(&t) {
                MotorCommand {
                    tau_ff: (PUSH_N * d.dot(&jac[map[t]])) as f32,
                    ..MotorCommand::default()
                }
            } else {
                MotorCommand {
                    q: f.q[t] as f32,
                    kp: gains[t].0,
                    kd: gains[t].1,
                    ..MotorCommand::default()
                }
            }
        });
        world.set_commands(&commands);
        world.step();
        let (p, v) = world.foot_point(Foot::Right, &Point3::from(INSTEP));
        let sample = SwingSample {
            t: (step + 1) as f64 * dt,
            s: (p.coords - ball).dot(&d),
            along: v.dot(&d),
            speed: v.norm(),
        };
        samples.push(sample);
        peak = peak.max(sample.along);
        if sample.s >= -r {
            at_ball = Some(sample.along);
            break;
        }
    }
    Swing {
        start_frame,
        samples,
        at_ball,
        peak,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_torque_swing_is_faster_than_the_reference_and_within_the_kinematic_bound() {
        let task = crate::learning::imitation::default_task();
        let swing = full_torque_swing(&task, 200);
        assert!(swing.start_frame < task.strike_frame);
        // The instep moves forward, speeding up from rest.
        let first = swing.samples[0];
        assert!(first.along.abs() < 1.0, "{first:?}");
        assert!(swing.peak > 1.0, "{swing:?}");
        // It never beats the joints' velocity limits: the kinematic bound
        // with the pelvis still is over 20 m/s throughout the window.
        let reach = task.strike_reach();
        let bound = reach.iter().map(|r| r.max_speed).fold(0.0, f64::max);
        assert!(swing.peak <= bound, "{} vs {bound}", swing.peak);
        // And the reference kick's own instep is slower (2 m/s at the strike).
        let reference = reach.iter().map(|r| r.reference_speed).fold(0.0, f64::max);
        assert!(swing.peak > reference, "{} vs {reference}", swing.peak);
    }
}
