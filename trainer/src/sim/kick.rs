//! The ball in the G1 world: a hollow shell under drag, Magnus lift, spin decay
//! and rolling resistance; rapier resolves ball–ground contact, while the
//! foot–ball impact is taken out of rapier's solver (collision groups) and
//! resolved with the calibrated model of [`crate::ball::contact`] at the contact the
//! world detects.

use crate::ball::BallParams;
use crate::ball::aero::AeroParams;
use crate::ball::contact::{ContactParams, ImpactBody, resolve};
use nalgebra::{Matrix3, Vector3};
use rapier3d::glamx::{Pose3, Vec3};
use rapier3d::prelude::*;

/// Which foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Foot {
    /// Left.
    Left,
    /// Right (the kicking foot of the references).
    Right,
}

/// Everything about the ball and its contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallSetup {
    /// Mass, size, inertia, rolling resistance.
    pub ball: BallParams,
    /// Aerodynamics.
    pub aero: AeroParams,
    /// The calibrated foot–ball contact ψ_c.
    pub contact: ContactParams,
    /// Effective mass of the striking leg at the foot, kg (the foot link alone
    /// is 0.6 kg; the leg behind it acts heavier during a 10 ms impact).
    pub foot_effective_mass: f64,
    /// Ball–ground restitution.
    pub ground_restitution: f32,
    /// Ball–ground friction.
    pub ground_friction: f32,
}

impl Default for BallSetup {
    fn default() -> Self {
        BallSetup {
            ball: BallParams::default(),
            aero: AeroParams::default(),
            contact: ContactParams::default(),
            foot_effective_mass: 1.5,
            ground_restitution: 0.6,
            ground_friction: 0.5,
        }
    }
}

impl BallSetup {
    /// Its ball–ground contact as the flight model's ground
    /// ([`crate::ball::flight::path`] bounces the ball on it).
    pub fn ground(&self) -> crate::ball::flight::Ground {
        crate::ball::flight::Ground::on(
            f64::from(self.ground_restitution),
            f64::from(self.ground_friction),
        )
    }
}

/// One foot–ball impact as resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Physics step of the impact.
    pub step: u64,
    /// The foot.
    pub foot: Foot,
    /// Ball centre at impact, world, m.
    pub ball_position: Vector3<f64>,
    /// Contact point on the ball relative to its centre, world frame, m.
    pub contact_offset: Vector3<f64>,
    /// The same contact point on the striking sole, in its foot's link
    /// (ankle-roll) frame, m: where on the foot the ball was struck.
    pub foot_point: Vector3<f64>,
    /// Unit normal from the foot into the ball.
    pub normal: Vector3<f64>,
    /// The foot's contact-point velocity before impact, world, m/s.
    pub foot_velocity: Vector3<f64>,
    /// Ball velocity after impact, m/s.
    pub ball_velocity: Vector3<f64>,
    /// Ball spin after impact, rad/s.
    pub ball_spin: Vector3<f64>,
    /// Normal approach speed, m/s.
    pub approach_speed: f64,
}

/// The point of a sole box (half extents `half` about `center` in the foot
/// link's frame, the link at `foot_pose`) closest to `p` (world): in the link
/// frame and in the world. Where a ball centred at `p` touches the sole.
pub fn sole_closest(
    foot_pose: &Pose3,
    half: [f32; 3],
    center: [f32; 3],
    p: &Vector3<f64>,
) -> (Vec3, Vector3<f64>) {
    let local = foot_pose.inverse() * v32(p);
    let c = Vec3::from_array(center);
    let h = Vec3::from_array(half);
    let closest_local = c + (local - c).clamp(-h, h);
    (closest_local, v64(*foot_pose * closest_local))
}

/// Collision group of the ground.
pub const GROUND: Group = Group::GROUP_1;
/// Collision group of the soles.
pub const FEET: Group = Group::GROUP_2;
/// Collision group of the ball.
pub const BALL: Group = Group::GROUP_3;

/// The ball body and its contact bookkeeping.
#[derive(Clone, Debug)]
pub struct BallBody {
    /// The rigid body.
    pub handle: RigidBodyHandle,
    /// Parameters.
    pub setup: BallSetup,
    /// Impacts so far, in order.
    pub impacts: Vec<Impact>,
    /// The foot link carrying an impact reaction, and whether a step has applied it.
    reaction: Option<(RigidBodyHandle, bool)>,
}

fn v64(v: Vec3) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn v32(v: &Vector3<f64>) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

impl BallBody {
    /// Adds a ball at rest with its centre at `center`.
    pub fn insert(world: &mut PhysicsWorld, setup: BallSetup, center: [f32; 3]) -> BallBody {
        let b = &setup.ball;
        let handle = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vec3::from_array(center))
                .ccd_enabled(true)
                .allow_fast_rotation(true)
                .can_sleep(false),
        );
        let inertia = b.inertia() as f32;
        world.insert_collider(
            ColliderBuilder::ball(b.radius as f32)
                .mass_properties(MassProperties::new(
                    Vec3::ZERO,
                    b.mass as f32,
                    Vec3::splat(inertia),
                ))
                .restitution(setup.ground_restitution)
                .restitution_combine_rule(CoefficientCombineRule::Max)
                .friction(setup.ground_friction)
                .collision_groups(InteractionGroups::new(
                    BALL,
                    GROUND,
                    InteractionTestMode::And,
                )),
            Some(handle),
        );
        BallBody {
            handle,
            setup,
            impacts: Vec::new(),
            reaction: None,
        }
    }

    /// Forces for the coming step: aerodynamics, rolling resistance, and the
    /// reaction of the last impact on the foot (as a force over one step, so it
    /// acts through the multibody's joints).
    pub fn before_step(&mut self, world: &mut PhysicsWorld) {
        self.reaction = match self.reaction {
            Some((link, true)) => {
                world.bodies[link].reset_forces(false);
                None
            }
            Some((link, false)) => Some((link, true)),
            None => None,
        };
        let s = self.setup;
        let rb = &mut world.bodies[self.handle];
        rb.reset_forces(false);
        let v = v64(rb.linvel());
        let w = v64(rb.angvel());
        let f = s.aero.force(s.ball.radius, v.into(), w.into());
        let mut force = Vector3::from(f);
        let height = rb.translation().z as f64;
        let on_ground = height <= s.ball.radius + 2e-3;
        let vh = Vector3::new(v.x, v.y, 0.0);
        if on_ground && vh.norm() > 1e-3 {
            force -= vh.normalize() * (s.ball.rolling_resistance * s.ball.mass * 9.81);
        }
        rb.add_force(v32(&force), false);
    }

    /// After the step: spin decay, then the foot–ball impact if a sole now
    /// touches the ball while approaching it.
    pub fn after_step(
        &mut self,
        world: &mut PhysicsWorld,
        feet: [(Foot, RigidBodyHandle, [f32; 3], [f32; 3]); 2],
        step: u64,
    ) {
        let s = self.setup;
        let dt = world.integration_parameters.dt as f64;
        {
            let rb = &mut world.bodies[self.handle];
            let decay = (1.0 - s.aero.spin_decay_per_s * dt).max(0.0) as f32;
            let w = rb.angvel() * decay;
            rb.set_angvel(w, false);
        }
        let r = s.ball.radius;
        for (foot, link, half, center) in feet {
            let ball_pos = v64(world.bodies[self.handle].translation());
            let foot_pose: Pose3 = *world.bodies[link].position();
            let (closest_local, closest) = sole_closest(&foot_pose, half, center, &ball_pos);
            let gap = ball_pos - closest;
            let dist = gap.norm();
            if dist >= r || dist < 1e-9 {
                continue;
            }
            let normal = gap / dist;
            let contact = closest;
            let ball_rb = &world.bodies[self.handle];
            let mut ball = ImpactBody {
                inv_mass: 1.0 / s.ball.mass,
                inv_inertia: Matrix3::identity() / s.ball.inertia(),
                com: ball_pos,
                velocity: v64(ball_rb.linvel()),
                angular_velocity: v64(ball_rb.angvel()),
            };
            let foot_rb = &world.bodies[link];
            let foot_v = v64(foot_rb.velocity_at_point(v32(&contact)));
            let mut foot_body = ImpactBody {
                inv_mass: 1.0 / s.foot_effective_mass,
                inv_inertia: Matrix3::zeros(),
                com: contact,
                velocity: foot_v,
                angular_velocity: Vector3::zeros(),
            };
            let Some(out) = resolve(&s.contact, &mut ball, &mut foot_body, &contact, &normal)
            else {
                continue;
            };
            let rb = &mut world.bodies[self.handle];
            // Out of the sole, then the new velocities.
            rb.set_translation(v32(&(contact + normal * (r + 1e-4))), false);
            rb.set_linvel(v32(&ball.velocity), true);
            rb.set_angvel(v32(&ball.angular_velocity), true);
            // The reaction on the leg, spread over the next step.
            let reaction = -out.impulse / dt;
            world.bodies[link].add_force_at_point(v32(&reaction), v32(&contact), true);
            self.reaction = Some((link, false));
            self.impacts.push(Impact {
                step,
                foot,
                ball_position: ball_pos,
                contact_offset: contact - ball_pos,
                foot_point: v64(closest_local),
                normal,
                foot_velocity: foot_v,
                ball_velocity: ball.velocity,
                ball_spin: ball.angular_velocity,
                approach_speed: out.approach_speed,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::sim::{G1World, WorldConfig};

    #[test]
    fn the_sole_point_nearest_a_ball_hand_computed() {
        // The G1's sole box: x −0.05..0.12, y ±0.035, z −0.03..0.
        let (half, center) = ([0.085, 0.035, 0.015], [0.035, 0.0, -0.015]);
        // A ball ahead, to the left and above: the top front left corner.
        let p = Vector3::new(0.3, 0.05, 0.1);
        let (local, world) = sole_closest(&Pose3::IDENTITY, half, center, &p);
        for (a, b) in [(local.x, 0.12), (local.y, 0.035), (local.z, 0.0)] {
            assert!((a - b).abs() < 1e-6, "{local:?}");
        }
        assert!((world - Vector3::new(0.12, 0.035, 0.0)).norm() < 1e-6);
        // The foot turned 90° to the left: the same point in its frame.
        let yaw = Pose3::from_rotation(rapier3d::glamx::Quat::from_rotation_z(
            std::f32::consts::FRAC_PI_2,
        ));
        let (local, world) = sole_closest(&yaw, half, center, &Vector3::new(-0.05, 0.3, 0.1));
        assert!(
            (local - Vec3::new(0.12, 0.035, 0.0)).length() < 1e-6,
            "{local:?}"
        );
        assert!(
            (world - Vector3::new(-0.035, 0.12, 0.0)).norm() < 1e-6,
            "{world:?}"
        );
    }

    #[test]
    fn a_drop_returns_the_configured_restitution() {
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        // Aerodynamics off: the bounce alone.
        let setup = BallSetup {
            aero: AeroParams {
                drag: crate::ball::aero::DragModel::Constant(0.0),
                ..AeroParams::default()
            },
            ..BallSetup::default()
        };
        w.place_ball(setup, [2.0, 0.0, 1.11]);
        let h = w.ball.as_ref().unwrap().handle;
        let (mut impact_speed, mut rebound) = (0.0f32, 0.0f32);
        for _ in 0..200 {
            let before = w.world.bodies[h].linvel().z;
            w.step();
            let after = w.world.bodies[h].linvel().z;
            if before < -1.0 && after > 0.0 {
                impact_speed = -before;
                rebound = after;
                break;
            }
        }
        assert!(impact_speed > 4.0, "the ball fell 1 m: {impact_speed}");
        let e = rebound / impact_speed;
        assert!((e - 0.6).abs() < 0.03, "restitution {e}");
    }

    #[test]
    fn the_worlds_rolling_ball_follows_the_trainers_roll() {
        // One ball on the ground, two integrators: rapier's G1 world (contact,
        // friction, the aerodynamics applied at the centre each step) and
        // `flight::roll` from the same start, 2 s of rolling with sidespin.
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        let setup = BallSetup::default();
        let r = setup.ball.radius;
        w.place_ball(setup, [3.0, 0.0, r as f32]);
        let h = w.ball.as_ref().unwrap().handle;
        let (v0, wz) = (7.0f64, 6.0f64);
        w.world.bodies[h].set_linvel(Vec3::new(v0 as f32, 0.0, 0.0), true);
        w.world.bodies[h].set_angvel(Vec3::new(0.0, (v0 / r) as f32, wz as f32), true);
        let steps = 400;
        for _ in 0..steps {
            w.step();
        }
        let t = steps as f64 * w.world.integration_parameters.dt as f64;
        let p = w.world.bodies[h].translation();
        let settings = crate::ball::flight::FlightSettings {
            target_x: 1e3,
            max_time: t,
            ground_z: r,
            ..Default::default()
        };
        let f = crate::ball::flight::roll(
            &setup.ball,
            &setup.aero,
            &settings,
            crate::ball::flight::launch(v0, 0.0, r, [0.0, v0 / r, wz]),
        );
        let (dx, dy) = (p.x as f64 - 3.0, p.y as f64);
        // Measured: the world 11.98 m on and 0.120 m to the left at 5.19 m/s,
        // the roll 11.52 m, 0.140 m at 4.73 m/s. rapier's ball half-slips on
        // its soft one-iteration contact (ω_y r 5.9 m/s over v 5.2 m/s after
        // 2 s) instead of rolling, and slows less; both bend the same way by
        // about as much.
        assert!(
            (dx - f.end.p[0]).abs() < 0.05 * f.end.p[0],
            "x {dx} vs {}",
            f.end.p[0]
        );
        assert!(
            dy > 0.0 && (dy - f.end.p[1]).abs() < 0.25 * f.end.p[1],
            "y {dy} vs {}",
            f.end.p[1]
        );
    }

    #[test]
    fn an_impact_records_where_on_the_sole_it_struck() {
        // A ball dropped onto the right forefoot, above the point (0.08, 0.02)
        // of the sole box's top face (z = -0.015 + 0.015 = 0 in the ankle
        // frame), is struck there. (A ball on the ground, 11 cm up, meets the
        // 3 cm box at its top edge: where the policies strike.)
        let model = Model::builtin_g1();
        let cfg = WorldConfig::default();
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        let foot = w.link_pose(11);
        let r = BallSetup::default().ball.radius as f32;
        let aim = Vec3::new(0.08, 0.02, r + 0.002);
        w.place_ball(BallSetup::default(), (foot * aim).to_array());
        let h = w.ball.as_ref().unwrap().handle;
        let toward = foot.rotation * Vec3::new(0.0, 0.0, -3.0);
        w.world.bodies[h].set_linvel(toward, true);
        for _ in 0..10 {
            w.step();
            if !w.ball.as_ref().unwrap().impacts.is_empty() {
                break;
            }
        }
        let imp = w.ball.as_ref().unwrap().impacts.first().expect("an impact");
        assert_eq!(imp.foot, Foot::Right);
        let p = imp.foot_point;
        assert!(
            (p.x - 0.08).abs() < 2e-3 && (p.y - 0.02).abs() < 2e-3 && p.z.abs() < 1e-4,
            "{p:?}"
        );
    }
}
