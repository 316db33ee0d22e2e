//! Our G1 in rapier ([`crate::sim::SimG1`]) as a [`Plant`].

use super::plant::*;
use crate::sim::{SimG1, SimSetup};
use bk_shared::ipc::JointCommand;
use bk_trainer::ball::calibration::ContactPreset;
use bk_trainer::sim::Foot;

/// Our rapier G1 ([`SimG1`], as `bk-sim --gantry` runs it).
pub struct Rapier {
    sim: SimG1,
}

impl Rapier {
    /// On the gantry, the ball in front of it.
    pub fn new() -> Rapier {
        Rapier::with_physics(None, None, ContactPreset::Legacy)
    }

    /// As [`Rapier::new`], with the ground contact's natural frequency (Hz)
    /// and the solver's iterations set where given (to compare rapier's soft
    /// contacts with MuJoCo's), and the foot–ball contact set `contact`.
    pub fn with_physics(
        ground_contact_hz: Option<f32>,
        solver_iterations: Option<usize>,
        contact: ContactPreset,
    ) -> Rapier {
        // The ball where training puts it relative to the pelvis (as bk-demo
        // starts bk-sim), from the start: not under the robot.
        let n = bk_trainer::learning::imitation::default_task().ball_nominal;
        Rapier {
            sim: SimG1::new(&SimSetup {
                gantry: true,
                ball_from_pelvis: Some([n.x as f32, n.y as f32]),
                ground_contact_hz,
                solver_iterations,
                contact,
                ..SimSetup::default()
            }),
        }
    }
}

impl Default for Rapier {
    fn default() -> Self {
        Self::new()
    }
}

fn v3(v: rapier3d::glamx::Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

impl Plant for Rapier {
    fn name(&self) -> String {
        "rapier3d 0.36".into()
    }

    fn state(&self) -> PlantState {
        let w = &self.sim.world;
        let b = w.base_pose();
        let (v, _) = w.base_velocity();
        let low = self.sim.low_state(0, 0);
        let mut s = PlantState {
            t: w.steps as f64 * crate::sim::DT,
            q: w.joint_positions().iter().map(|x| *x as f64).collect(),
            dq: w.joint_velocities().iter().map(|x| *x as f64).collect(),
            tau: w.applied_torques().iter().map(|x| *x as f64).collect(),
            base_position: v3(b.translation),
            base_quat: [
                b.rotation.w as f64,
                b.rotation.x as f64,
                b.rotation.y as f64,
                b.rotation.z as f64,
            ],
            base_velocity: v3(v),
            gyro: low.imu_ang_vel.map(f64::from),
            accel: low.imu_accel.map(f64::from),
            ..PlantState::default()
        };
        if let Some(ball) = w.ball.as_ref() {
            let body = &w.world.bodies[ball.handle];
            s.ball_position = v3(body.translation());
            s.ball_velocity = v3(body.linvel());
            s.ball_spin = v3(body.angvel());
            s.first_contact = ball.impacts.first().map(|i| FirstContact {
                foot: if i.foot == Foot::Right {
                    "right"
                } else {
                    "left"
                }
                .into(),
                foot_velocity: i.foot_velocity.into(),
            });
        }
        s
    }

    fn step(&mut self, c: &JointCommand) -> Result<(), Sim2SimError> {
        self.sim.apply(c);
        self.sim.step();
        Ok(())
    }

    fn release(&mut self, ball_from_pelvis: [f64; 2]) -> Result<(), Sim2SimError> {
        self.sim
            .set_ball_from_pelvis([ball_from_pelvis[0] as f32, ball_from_pelvis[1] as f32]);
        self.sim.release();
        Ok(())
    }
}
