//! One G1 on a ground plane in rapier3d, built from the [`crate::model::Model`]:
//! one rigid body per merged link (24), revolute multibody joints (reduced
//! coordinates, a floating base), the robot's actuators ([`super::actuator`]:
//! the drivers' explicit PD torque every physics step from the newest command,
//! clipped to the motors' torque–speed envelope, applied as equal and opposite
//! torques about the joint axis on the child and parent links; the motors'
//! armature and friction as rapier's per-DoF terms), and a box sole under each
//! foot in place of the URDF's four 5 mm spheres.
//!
//! Why a multibody, and one solver iteration (`cargo bench -p bk-trainer --bench
//! sim_step`, 2-core VM): an impulse-joint chain costs ≈ 59 µs per step but its
//! joints drift and the humanoid fell over at these gains (project notes);
//! reduced coordinates keep the joints exact. Merging fixed links into their
//! parents leaves 24 bodies, and only the soles collide (with the ground; the
//! ball is handled by [`super::kick`]). The multibody's cost scales with the
//! solver iterations, which rebuild the mass matrix. rapier 0.36.1 built it
//! dense (4 iterations 620–830 µs per step, 2 iterations 290–340 µs, 1
//! iteration p50 140–178 µs); our patched rapier (`vendor/rapier3d`, the
//! composite-rigid-body algorithm, [`WorldConfig::mass_matrix`]) takes p50 228,
//! 111 and 55–72 µs. One iteration is the default. With rapier's default 60 Hz static contact the
//! standing robot rocked on its soles and leaned or fell depending on the
//! iteration count; ground contact at 240 Hz ([`WorldConfig::ground_contact_hz`])
//! stands 10.5 s at 1, 2 and 4 iterations (tilt ≤ 0.06 rad).

use crate::model::Model;
use bk_shared::joints::{DEFAULT_POSE, JOINTS, NUM_JOINTS};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::glamx::{Mat3, Pose3, Quat, Vec3};
use rapier3d::prelude::*;

use super::actuator::{JointDrive, MotorCommand, g1_drives};
use super::kick::{BallBody, BallSetup, FEET, Foot, GROUND};

/// World settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// Physics step, s (200 Hz).
    pub dt: f32,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// Ground friction.
    pub ground_friction: f32,
    /// Sole half extents (x, y, z), m.
    pub sole_half_extents: [f32; 3],
    /// Sole centre in the ankle-roll link frame, m.
    pub sole_center: [f32; 3],
    /// PD gains `(kp, kd)` per joint (joint-table order); the table's by default.
    pub gains: [(f32, f32); NUM_JOINTS],
    /// Natural frequency of contacts with the (static) ground, Hz. rapier's
    /// default 60 Hz lets the soles rock: the standing robot then leaned or fell
    /// depending on the solver iterations; 240 Hz stood at 1, 2 and 4.
    pub ground_contact_hz: f32,
    /// The joints' drives (motor envelope, armature, friction), joint-table order.
    pub drives: [JointDrive; NUM_JOINTS],
    /// Model the motors' armature and friction (per-DoF engine terms).
    pub motor_inertia_and_friction: bool,
    /// Give rapier a joint's limit constraint only in the steps where the joint
    /// is within reach of a limit ([`LIMIT_REACH_RAD`] plus twice this step's
    /// travel). rapier builds one per limited joint and step, each with a solve
    /// against the multibody's mass matrix, and one whose joint is inside its
    /// range has impulse bounds [0, 0]: it does nothing. The same motion, 7 % of a
    /// step less (the profile, issue 16); `false` builds all 23, as rapier would.
    pub limits_near_only: bool,
    /// How rapier's multibody builds and factors the G1's mass matrix: the
    /// composite-rigid-body algorithm and a tree-sparse factorisation (our
    /// patch to rapier, `vendor/rapier3d/PATCHES.md`), or rapier 0.36.1's
    /// dense path, kept for the side-by-side benchmark and the tests that
    /// compare the two.
    pub mass_matrix: MassMatrixAlgorithm,
}

/// How close to a limit (rad), beyond twice the step's travel at the current
/// speed, a joint gets its limit constraint (see [`WorldConfig::limits_near_only`]).
pub const LIMIT_REACH_RAD: f32 = 0.05;

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 0.005,
            solver_iterations: 1,
            ground_friction: 1.0,
            // The URDF's contact spheres span x −0.05..0.12, y ±0.025..0.03, 0.03 m
            // below the ankle-roll axis: a 0.17 × 0.07 × 0.03 m sole box.
            sole_half_extents: [0.085, 0.035, 0.015],
            sole_center: [0.035, 0.0, -0.015],
            gains: std::array::from_fn(|t| (JOINTS[t].kp, JOINTS[t].kd)),
            ground_contact_hz: 240.0,
            drives: g1_drives(),
            motor_inertia_and_friction: true,
            limits_near_only: true,
            mass_matrix: MassMatrixAlgorithm::CompositeRigidBody,
        }
    }
}

impl WorldConfig {
    /// The four bottom corners of a sole box in its ankle-roll link frame, m
    /// ([`WorldConfig::sole_half_extents`] about [`WorldConfig::sole_center`]).
    pub fn sole_corners(&self) -> [Point3<f64>; 4] {
        let [hx, hy, hz] = self.sole_half_extents.map(f64::from);
        let [cx, cy, cz] = self.sole_center.map(f64::from);
        [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
            .map(|(sx, sy)| Point3::new(cx + sx * hx, cy + sy * hy, cz - hz))
    }
}

/// Per-joint scales on the drivers' gains and the motors' strength, joint-table order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorScales {
    /// Factor on each command's kp.
    pub kp: [f32; NUM_JOINTS],
    /// Factor on each command's kd.
    pub kd: [f32; NUM_JOINTS],
    /// Factor on the torque the motor gives (after the envelope).
    pub strength: [f32; NUM_JOINTS],
}

impl Default for ActuatorScales {
    fn default() -> Self {
        ActuatorScales {
            kp: [1.0; NUM_JOINTS],
            kd: [1.0; NUM_JOINTS],
            strength: [1.0; NUM_JOINTS],
        }
    }
}

/// The G1 world.
pub struct G1World {
    /// The rapier world.
    pub world: PhysicsWorld,
    /// One rigid body per model body.
    pub links: Vec<RigidBodyHandle>,
    /// One multibody joint per actuated joint, joint-table order.
    pub joints: Vec<MultibodyJointHandle>,
    /// Model body index of each joint-table joint.
    table_to_body: [usize; NUM_JOINTS],
    /// The parent link of each joint-table joint.
    parent_link: [RigidBodyHandle; NUM_JOINTS],
    /// Generalised-coordinate index of each joint-table joint in the multibody.
    assembly: Vec<usize>,
    gains: [(f32, f32); NUM_JOINTS],
    /// Each joint's axis in its child link's frame.
    axes: [Vec3; NUM_JOINTS],
    drives: [JointDrive; NUM_JOINTS],
    /// The drivers' current commands.
    commands: [MotorCommand; NUM_JOINTS],
    /// Per-joint scales of kp, kd and of the torque the motor gives (domain
    /// randomisation; 1 by default).
    pub actuator_scales: ActuatorScales,
    /// The torques applied in the last physics step, N·m.
    torques: [f32; NUM_JOINTS],
    /// The fixed ground body.
    ground: RigidBodyHandle,
    /// The gantry's pin, while pinned.
    pin: Option<ImpulseJointHandle>,
    sole: ([f32; 3], [f32; 3]),
    /// The ball, once placed.
    pub ball: Option<BallBody>,
    /// Physics steps taken.
    pub steps: u64,
    /// See [`WorldConfig::limits_near_only`].
    limits_near_only: bool,
}

fn pose(iso: &Isometry3<f64>) -> Pose3 {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose3::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32),
    )
}

impl G1World {
    /// Builds the world with the robot standing in `q` (joint-table order) with its
    /// soles on the ground and an upright pelvis.
    pub fn new(model: &Model, cfg: &WorldConfig, q: &[f64; NUM_JOINTS]) -> G1World {
        Self::with_base_rotation(model, cfg, q, UnitQuaternion::identity())
    }

    /// As [`G1World::new`] with the pelvis rotated by `rotation` (e.g. a
    /// reference frame's pitch and roll), the lowest sole corner on the ground.
    pub fn with_base_rotation(
        model: &Model,
        cfg: &WorldConfig,
        q: &[f64; NUM_JOINTS],
        rotation: UnitQuaternion<f64>,
    ) -> G1World {
        Self::with_variation(model, cfg, q, rotation, None)
    }

    /// As [`G1World::with_base_rotation`] with one episode's domain
    /// randomisation: ground friction, link masses (inertia scaled alike), the
    /// pelvis's and torso's centres of mass, the actuators' scales. (Pushes,
    /// latency, noise and the ball are the environment's.)
    pub fn with_variation(
        model: &Model,
        cfg: &WorldConfig,
        q: &[f64; NUM_JOINTS],
        rotation: UnitQuaternion<f64>,
        variation: Option<&super::randomisation::Variation>,
    ) -> G1World {
        Self::lifted(model, cfg, q, rotation, variation, 0.0)
    }

    /// As [`G1World::with_variation`], the robot `lift` m higher.
    fn lifted(
        model: &Model,
        cfg: &WorldConfig,
        q: &[f64; NUM_JOINTS],
        rotation: UnitQuaternion<f64>,
        variation: Option<&super::randomisation::Variation>,
        lift: f64,
    ) -> G1World {
        let q_model = model
            .q_from_table(q)
            .expect("a G1 model has every table joint");
        // Feet on the ground: lowest sole corner at z = 0.
        let poses0 = model.body_poses(
            &Isometry3::from_parts(Translation3::identity(), rotation),
            &q_model,
        );
        let sole_bottom = |foot: &str| -> f64 {
            let f = model.frame(foot).expect("the G1 has ankle-roll links");
            let p = model.frame_pose(&poses0, f);
            let mut lowest = f64::INFINITY;
            for c in cfg.sole_corners() {
                lowest = lowest.min((p * c).z);
            }
            if variation.is_some_and(|v| v.point_feet) {
                for [x, y, z] in POINT_FEET.map(|c| c.map(f64::from)) {
                    let c = p * Point3::new(x, y, z);
                    lowest = lowest.min(c.z - POINT_FOOT_RADIUS as f64);
                }
            }
            lowest
        };
        let lowest = sole_bottom("left_ankle_roll_link").min(sole_bottom("right_ankle_roll_link"));
        let base =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, -lowest + 1e-3 + lift), rotation);
        Self::with_base(model, cfg, q, &base, variation)
    }

    /// The robot at rest in joint angles `q`, set down on its support (left)
    /// sole alone: the pelvis turned so that sole is flat (yaw kept), the
    /// lowest sole corner on the ground, lifted by the variation's drop — a
    /// gantry that lowers the robot onto its support foot.
    pub fn set_down_on_left_sole(
        model: &Model,
        cfg: &WorldConfig,
        q: &[f64; NUM_JOINTS],
        variation: Option<&super::randomisation::Variation>,
    ) -> G1World {
        let qm = model
            .q_from_table(q)
            .expect("a G1 model has every table joint");
        let poses = model.body_poses(&Isometry3::identity(), &qm);
        let f = model
            .frame("left_ankle_roll_link")
            .expect("the G1 has a left foot");
        let undo = model.frame_pose(&poses, f).rotation.inverse();
        let (_, _, yaw) = undo.euler_angles();
        let base_rot = UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw) * undo;
        let lift = variation.map_or(0.0, |v| v.drop_m as f64);
        Self::lifted(model, cfg, q, base_rot, variation, lift)
    }

    /// The robot at rest in joint angles `q`, set down on both feet: the pelvis
    /// tilted so that the soles are level on average (the rotation halfway
    /// between the two soles' orientations, undone, yaw kept), the lowest sole
    /// corner on the ground — how the gantry lets go on the robot and in
    /// `bk-sim`, and how training starts the episodes that start at rest. (For
    /// the kick window's first pose this is within a few degrees of the
    /// reference's own pelvis tilt; setting it down on the left sole alone
    /// left it standing on one foot, and the policy fell.)
    pub fn set_down_on_both_feet(
        model: &Model,
        cfg: &WorldConfig,
        q: &[f64; NUM_JOINTS],
        variation: Option<&super::randomisation::Variation>,
    ) -> G1World {
        let qm = model
            .q_from_table(q)
            .expect("a G1 model has every table joint");
        let poses = model.body_poses(&Isometry3::identity(), &qm);
        let sole = |name: &str| {
            let f = model.frame(name).expect("the G1 has two feet");
            model.frame_pose(&poses, f).rotation
        };
        let (l, r) = (sole("left_ankle_roll_link"), sole("right_ankle_roll_link"));
        let mean = l.slerp(&r, 0.5);
        let undo = mean.inverse();
        let (_, _, yaw) = undo.euler_angles();
        let base_rot = UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw) * undo;
        let lift = variation.map_or(0.0, |v| v.drop_m as f64);
        Self::lifted(model, cfg, q, base_rot, variation, lift)
    }

    /// The world with the pelvis at `base` (world frame), joints at `q`
    /// (joint-table order), at rest; otherwise as [`G1World::with_variation`].
    pub fn with_base(
        model: &Model,
        cfg: &WorldConfig,
        q: &[f64; NUM_JOINTS],
        base: &Isometry3<f64>,
        variation: Option<&super::randomisation::Variation>,
    ) -> G1World {
        let mut cfg = *cfg;
        if let Some(v) = variation {
            cfg.ground_friction = v.ground_friction;
            if let Some(hz) = v.ground_contact_hz {
                cfg.ground_contact_hz = hz;
            }
            if let Some(n) = v.solver_iterations {
                cfg.solver_iterations = n;
            }
        }
        let cfg = &cfg;
        let (mut world, ground) = physics_world(cfg);
        let table_to_body: [usize; NUM_JOINTS] = {
            let map = model
                .table_to_model()
                .expect("a G1 model has every table joint");
            std::array::from_fn(|t| map[t] + 1)
        };
        let q_model = model
            .q_from_table(q)
            .expect("a G1 model has every table joint");
        let poses = model.body_poses(base, &q_model);

        let links = insert_links(&mut world, model, cfg, &poses, variation);
        let joints = insert_joints(&mut world, model, &table_to_body, &links);
        let armature = variation.map_or([1.0; NUM_JOINTS], |v| v.armature);
        let slots_ids = place_at(&mut world, &joints, q, cfg, &armature);
        let assembly = slots_ids;
        let axes: [Vec3; NUM_JOINTS] = std::array::from_fn(|t| {
            let j = model.bodies[table_to_body[t]]
                .joint
                .as_ref()
                .expect("non-root bodies have joints");
            let a = j.axis.into_inner();
            Vec3::new(a.x as f32, a.y as f32, a.z as f32)
        });
        let parent_link: [RigidBodyHandle; NUM_JOINTS] = std::array::from_fn(|t| {
            links[model.bodies[table_to_body[t]]
                .parent
                .expect("non-root bodies have parents")]
        });
        let commands: [MotorCommand; NUM_JOINTS] = std::array::from_fn(|t| MotorCommand {
            q: q[t] as f32,
            dq: 0.0,
            kp: cfg.gains[t].0,
            kd: cfg.gains[t].1,
            tau_ff: 0.0,
        });
        G1World {
            world,
            links,
            joints,
            table_to_body,
            parent_link,
            assembly,
            gains: cfg.gains,
            axes,
            drives: cfg.drives,
            commands,
            actuator_scales: variation.map_or_else(ActuatorScales::default, |v| ActuatorScales {
                kp: v.kp,
                kd: v.kd,
                strength: v.strength,
            }),
            torques: [0.0; NUM_JOINTS],
            ground,
            pin: None,
            sole: (cfg.sole_half_extents, cfg.sole_center),
            ball: None,
            steps: 0,
            limits_near_only: cfg.limits_near_only,
        }
    }

    /// Sets the PD targets (joint-table order), clamped to the joint limits,
    /// with the world's gains and zero target velocity.
    pub fn set_targets(&mut self, q: &[f32; NUM_JOINTS]) {
        let kp = self.gains.map(|g| g.0);
        let kd = self.gains.map(|g| g.1);
        self.set_joint_motors(q, &[0.0; NUM_JOINTS], &kp, &kd);
    }

    /// Sets each joint's driver to the PD of a joint command: target angle `q`
    /// (clamped to the limits), target velocity `dq`, gains `kp`, `kd`
    /// (joint-table order), no feed-forward torque.
    pub fn set_joint_motors(
        &mut self,
        q: &[f32; NUM_JOINTS],
        dq: &[f32; NUM_JOINTS],
        kp: &[f32; NUM_JOINTS],
        kd: &[f32; NUM_JOINTS],
    ) {
        self.set_commands(&std::array::from_fn(|t| MotorCommand {
            q: q[t],
            dq: dq[t],
            kp: kp[t],
            kd: kd[t],
            tau_ff: 0.0,
        }));
    }

    /// Sets each joint's driver command (joint-table order): target angle
    /// (clamped to the limits), speed, gains (negative ones taken as 0) and
    /// feed-forward torque. The torque follows every physics step.
    pub fn set_commands(&mut self, c: &[MotorCommand; NUM_JOINTS]) {
        for t in 0..NUM_JOINTS {
            self.commands[t] = MotorCommand {
                q: JOINTS[t].clamp_position(c[t].q),
                dq: c[t].dq,
                kp: c[t].kp.max(0.0),
                kd: c[t].kd.max(0.0),
                tau_ff: c[t].tau_ff,
            };
        }
    }

    /// The drivers' current commands.
    pub fn commands(&self) -> &[MotorCommand; NUM_JOINTS] {
        &self.commands
    }

    /// The torques the actuators applied in the last physics step, N·m.
    pub fn applied_torques(&self) -> &[f32; NUM_JOINTS] {
        &self.torques
    }

    /// The joints' drives.
    pub fn drives(&self) -> &[JointDrive; NUM_JOINTS] {
        &self.drives
    }

    /// The actuators: each driver's explicit PD torque from the current joint
    /// state, clipped to its envelope, applied as a torque pair about the joint
    /// axis (child +τ a, parent −τ a: a generalised force τ on that joint alone).
    fn apply_actuators(&mut self, q: &[f32; NUM_JOINTS], dq: &[f32; NUM_JOINTS]) {
        for h in &self.links {
            self.world.bodies[*h].reset_torques(false);
        }
        let s = &self.actuator_scales;
        for t in 0..NUM_JOINTS {
            let c = &self.commands[t];
            let scaled = MotorCommand {
                kp: c.kp * s.kp[t],
                kd: c.kd * s.kd[t],
                ..*c
            };
            let tau = if q[t].is_finite() && dq[t].is_finite() {
                self.drives[t].torque(&scaled, q[t], dq[t]) * s.strength[t]
            } else {
                0.0
            };
            self.torques[t] = tau;
            let bi = self.table_to_body[t];
            let child = self.links[bi];
            let axis = self.world.bodies[child].rotation() * self.axes[t];
            self.world.bodies[child].add_torque(axis * tau, true);
            let parent = self.parent_link[t];
            self.world.bodies[parent].add_torque(-axis * tau, true);
        }
    }

    /// Pins the pelvis where it is, at rest, or frees it again: for playing
    /// joint references through PD without a balancing policy, and the gantry.
    /// The pin is a fixed (impulse) joint to the ground; the multibody's root
    /// stays dynamic. (A kinematic root, what this did before, makes rapier
    /// 0.36.1 integrate the joint positions twice per step: the speeds are
    /// right, the angles move twice as far; found against MuJoCo.)
    pub fn set_root_pinned(&mut self, pinned: bool) {
        match (pinned, self.pin) {
            (true, None) => {
                let pelvis = self.links[0];
                let at = *self.world.bodies[pelvis].position();
                let b = &mut self.world.bodies[pelvis];
                b.set_linvel(Vec3::ZERO, true);
                b.set_angvel(Vec3::ZERO, true);
                let joint = FixedJointBuilder::new()
                    .local_frame1(at)
                    .local_frame2(Pose3::IDENTITY);
                self.pin = Some(self.world.insert_impulse_joint(self.ground, pelvis, joint));
            }
            (false, Some(h)) => {
                self.world.remove_impulse_joint(h);
                self.pin = None;
            }
            _ => {}
        }
    }

    /// Places a ball at rest with its centre at `center` (world).
    pub fn place_ball(&mut self, setup: BallSetup, center: [f32; 3]) {
        self.ball = Some(BallBody::insert(&mut self.world, setup, center));
    }

    /// The ankle-roll link of a foot.
    pub fn foot_link(&self, foot: Foot) -> RigidBodyHandle {
        // Table joints 5 and 11 are the ankle rolls; their child links are the feet.
        let t = if foot == Foot::Left { 5 } else { 11 };
        self.links[self.table_to_body[t]]
    }

    /// One physics step: the actuators' torques, the ball's forces, the step,
    /// the foot–ball impact model.
    pub fn step(&mut self) {
        let (q, dq) = (self.joint_positions(), self.joint_velocities());
        self.apply_actuators(&q, &dq);
        if self.limits_near_only {
            self.gate_limits(&q, &dq);
        }
        if let Some(b) = self.ball.as_mut() {
            b.before_step(&mut self.world);
        }
        self.world.step();
        self.steps += 1;
        let (half, center) = self.sole;
        let feet = [
            (Foot::Left, self.foot_link(Foot::Left), half, center),
            (Foot::Right, self.foot_link(Foot::Right), half, center),
        ];
        if let Some(b) = self.ball.as_mut() {
            b.after_step(&mut self.world, feet, self.steps);
        }
    }

    /// Switches each joint's limit constraint on where the joint is within
    /// reach of a limit this step and off elsewhere ([`WorldConfig::limits_near_only`]).
    fn gate_limits(&mut self, q: &[f32; NUM_JOINTS], dq: &[f32; NUM_JOINTS]) {
        let dt = self.world.integration_parameters.dt;
        for t in 0..NUM_JOINTS {
            let reach = LIMIT_REACH_RAD + 2.0 * dq[t].abs() * dt;
            let spec = &JOINTS[t];
            // Not finite: leave the limit on (`<` and `>` are false for NaN).
            let inside = q[t] > spec.lower + reach && q[t] < spec.upper - reach;
            if let Some((mb, link)) = self.world.multibody_joints.get_mut(self.joints[t])
                && let Some(l) = mb.link_mut(link)
            {
                l.joint.data.limit_axes.set(JointAxesMask::ANG_X, !inside);
            }
        }
    }

    /// Joint angles, joint-table order.
    pub fn joint_positions(&self) -> [f32; NUM_JOINTS] {
        std::array::from_fn(|t| {
            self.world
                .multibody_joints
                .get(self.joints[t])
                .and_then(|(mb, link)| mb.link(link).map(|l| l.joint.coords()[3]))
                .unwrap_or(f32::NAN)
        })
    }

    /// Adds `dv` (world frame, m/s) to the pelvis's velocity: a push. (The
    /// multibody's generalised velocity carries it; a link body's own
    /// velocity would be overwritten by the next step.)
    pub fn push_base(&mut self, dv: [f32; 3]) {
        if let Some((mb, _)) = self.world.multibody_joints.get_mut(self.joints[0]) {
            let mut v = mb.generalized_velocity_mut();
            if v.len() >= 3 {
                for (k, d) in dv.iter().enumerate() {
                    v[k] += d;
                }
            }
        }
        if let Some((mb, _)) = self.world.multibody_joints.get_mut(self.joints[0]) {
            mb.forward_kinematics(&self.world.bodies, true);
        }
    }

    /// Base (pelvis) pose.
    pub fn base_pose(&self) -> Pose3 {
        *self.world.bodies[self.links[0]].position()
    }

    /// Whether a foot's sole touched the ground in the last step (an active
    /// contact between its colliders and the ground's).
    pub fn foot_on_ground(&self, foot: Foot) -> bool {
        let w = &self.world;
        let (Some(f), Some(g)) = (
            w.bodies.get(self.foot_link(foot)),
            w.bodies.get(self.ground),
        ) else {
            return false;
        };
        f.colliders().iter().any(|&c| {
            g.colliders().iter().any(|&gc| {
                w.narrow_phase
                    .contact_pair(c, gc)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        })
    }

    /// A foot's (ankle-roll link's) linear velocity at its centre of mass, world frame.
    pub fn foot_velocity(&self, foot: Foot) -> Vec3 {
        self.world.bodies[self.foot_link(foot)].linvel()
    }

    /// A point of a foot given in its ankle-roll frame (`local`, e.g.
    /// [`super::env::INSTEP`]): where it is and how fast it moves, world frame.
    pub fn foot_point(&self, foot: Foot, local: &Point3<f64>) -> (Point3<f64>, Vector3<f64>) {
        let body = &self.world.bodies[self.foot_link(foot)];
        let p = isometry(body.position()) * local;
        let v = body.velocity_at_point(Vec3::new(p.x as f32, p.y as f32, p.z as f32));
        (p, Vector3::new(v.x as f64, v.y as f64, v.z as f64))
    }

    /// The normal a contact of `foot`'s sole with a ball centred at `p`
    /// (world) would have now: from the sole's point closest to `p`
    /// ([`crate::sim::kick::sole_closest`], as the impact takes it) towards
    /// `p`, unit; `None` with `p` inside the sole.
    pub fn sole_normal_towards(&self, foot: Foot, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        let pose = self.world.bodies[self.foot_link(foot)].position();
        let (_, closest) = super::kick::sole_closest(pose, self.sole.0, self.sole.1, p);
        (p - closest).try_normalize(1e-9)
    }

    /// Base linear and angular velocity, world frame.
    pub fn base_velocity(&self) -> (Vec3, Vec3) {
        let b = &self.world.bodies[self.links[0]];
        (b.linvel(), b.angvel())
    }

    /// Sets the joint velocities (joint-table order), e.g. a reference's, for a
    /// reference-state initialisation; the base velocity is left as it is.
    pub fn set_joint_velocities(&mut self, dq: &[f32; NUM_JOINTS]) {
        if let Some((mb, _)) = self.world.multibody_joints.get_mut(self.joints[0]) {
            let mut v = mb.generalized_velocity_mut();
            for (t, &a) in self.assembly.iter().enumerate() {
                if a < v.len() {
                    v[a] = dq[t];
                }
            }
        }
    }

    /// Joint velocities, joint-table order.
    pub fn joint_velocities(&self) -> [f32; NUM_JOINTS] {
        std::array::from_fn(|t| {
            self.world
                .multibody_joints
                .get(self.joints[t])
                .and_then(|(mb, link)| mb.link(link).map(|l| mb.joint_velocity(l)[0]))
                .unwrap_or(f32::NAN)
        })
    }

    /// World pose of the body of joint-table joint `t`'s child link.
    pub fn link_pose(&self, t: usize) -> Pose3 {
        *self.world.bodies[self.links[self.table_to_body[t]]].position()
    }

    /// The default standing pose.
    pub fn default_pose() -> [f64; NUM_JOINTS] {
        DEFAULT_POSE.map(f64::from)
    }

    /// Gains that hold the default pose without a policy: the table's ASAP gains
    /// are too soft for that (ankle kp 20 N·m/rad against a gravity stiffness of
    /// m g h ≈ 110 N·m/rad per ankle; the policy balances). Kp × 5 (kd × √5) and
    /// ankles 300 / 4 — for tests and the simulator's idle stance only. (The
    /// drivers' PD is explicit at the 5 ms step: stiffer ankles, e.g. 2000 / 10,
    /// oscillate and throw the robot over; without the motors' armature these
    /// gains do too.)
    pub fn standing_gains() -> [(f32, f32); NUM_JOINTS] {
        std::array::from_fn(|t| match t {
            4 | 5 | 10 | 11 => (300.0, 4.0),
            _ => (JOINTS[t].kp * 5.0, JOINTS[t].kd * 5f32.sqrt()),
        })
    }
}

/// A rapier pose as a nalgebra isometry (f64), the model's kinematics type.
pub fn isometry(p: &Pose3) -> Isometry3<f64> {
    let (t, r) = (p.translation, p.rotation);
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// Height of the pelvis above the ground and its tilt from upright, rad.
pub fn base_height_and_tilt(p: &Pose3) -> (f32, f32) {
    let up = p.rotation * Vec3::Z;
    (p.translation.z, up.z.clamp(-1.0, 1.0).acos())
}

/// An empty rapier world with the configuration's step, solver and ground
/// contact, and the ground (a 100 m × 100 m slab whose top is z = 0).
fn physics_world(cfg: &WorldConfig) -> (PhysicsWorld, RigidBodyHandle) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vec3::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = cfg.dt;
    world.integration_parameters.num_solver_iterations = cfg.solver_iterations;
    world
        .integration_parameters
        .static_contact_softness
        .natural_frequency = cfg.ground_contact_hz;
    let ground = world.insert_body(RigidBodyBuilder::fixed());
    world.insert_collider(
        ColliderBuilder::cuboid(50.0, 50.0, 0.5)
            .translation(Vec3::new(0.0, 0.0, -0.5))
            .friction(cfg.ground_friction)
            .collision_groups(InteractionGroups::new(
                GROUND,
                Group::ALL,
                InteractionTestMode::And,
            )),
        Some(ground),
    );
    (world, ground)
}

/// The foot contacts of the G1's published MJCF (ASAP's
/// `g1_29dof_anneal_23dof.xml`): four spheres of [`POINT_FOOT_RADIUS`] under
/// each ankle-roll link, centres in its frame (m) — the heel's two and the
/// toe's two, their bottoms 5 mm below the box sole's.
pub const POINT_FEET: [[f32; 3]; 4] = [
    [-0.05, 0.025, -0.03],
    [-0.05, -0.025, -0.03],
    [0.12, 0.03, -0.03],
    [0.12, -0.03, -0.03],
];

/// The radius of each [`POINT_FEET`] sphere, m.
pub const POINT_FOOT_RADIUS: f32 = 0.005;

/// The model's bodies as dynamic rigid bodies at `poses` (masses, centres and
/// inertias scaled and shifted by `variation`), the feet with their soles.
fn insert_links(
    world: &mut PhysicsWorld,
    model: &Model,
    cfg: &WorldConfig,
    poses: &[Isometry3<f64>],
    variation: Option<&super::randomisation::Variation>,
) -> Vec<RigidBodyHandle> {
    let mut links = Vec::with_capacity(model.bodies.len());
    for (i, b) in model.bodies.iter().enumerate() {
        let m = &b.mass;
        let scale = variation
            .and_then(|v| v.link_mass_scale.get(i).copied())
            .unwrap_or(1.0);
        let shift = match variation {
            Some(v) if i == 0 => v.com_offset[0],
            Some(v) if b.name == "torso_link" => v.com_offset[1],
            _ => [0.0; 3],
        };
        let inertia = Mat3::from_cols_array(&std::array::from_fn(|k| {
            m.inertia[(k % 3, k / 3)] as f32 * scale
        }));
        let props = MassProperties::with_inertia_matrix(
            Vec3::new(
                m.com.x as f32 + shift[0],
                m.com.y as f32 + shift[1],
                m.com.z as f32 + shift[2],
            ),
            m.mass as f32 * scale,
            inertia,
        );
        let h = world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(pose(&poses[i]))
                .additional_mass_properties(props)
                .can_sleep(false),
        );
        if b.name.ends_with("ankle_roll_link") {
            let [hx, hy, hz] = cfg.sole_half_extents;
            let [cx, cy, cz] = cfg.sole_center;
            world.insert_collider(
                ColliderBuilder::cuboid(hx, hy, hz)
                    .translation(Vec3::new(cx, cy, cz))
                    .density(0.0)
                    .friction(cfg.ground_friction)
                    .collision_groups(InteractionGroups::new(
                        FEET,
                        GROUND,
                        InteractionTestMode::And,
                    )),
                Some(h),
            );
            if variation.is_some_and(|v| v.point_feet) {
                for [x, y, z] in POINT_FEET {
                    world.insert_collider(
                        ColliderBuilder::ball(POINT_FOOT_RADIUS)
                            .translation(Vec3::new(x, y, z))
                            .density(0.0)
                            .friction(cfg.ground_friction)
                            .collision_groups(InteractionGroups::new(
                                FEET,
                                GROUND,
                                InteractionTestMode::And,
                            )),
                        Some(h),
                    );
                }
            }
        }
        links.push(h);
    }
    links
}

/// The 23 revolute joints (joint-table order) as multibody joints with the
/// table's limits; no rapier motor: the actuator's torque is applied explicitly.
fn insert_joints(
    world: &mut PhysicsWorld,
    model: &Model,
    table_to_body: &[usize; NUM_JOINTS],
    links: &[RigidBodyHandle],
) -> Vec<MultibodyJointHandle> {
    let mut joints = Vec::with_capacity(NUM_JOINTS);
    for t in 0..NUM_JOINTS {
        let bi = table_to_body[t];
        let b = &model.bodies[bi];
        let j = b.joint.as_ref().expect("non-root bodies have joints");
        let axis = j.axis.into_inner();
        let align = Quat::from_rotation_arc(
            Vec3::X,
            Vec3::new(axis.x as f32, axis.y as f32, axis.z as f32),
        );
        let frame1 = pose(&j.origin) * Pose3::from_rotation(align);
        let frame2 = Pose3::from_rotation(align);
        let spec = &JOINTS[t];
        // The joint's mechanical range (the table's limits), enforced by the
        // solver, not only on the targets (softly, at one solver iteration:
        // tested).
        // No rapier motor: the actuator's torque is applied explicitly.
        let data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(frame1)
            .local_frame2(frame2)
            .limits(JointAxis::AngX, [spec.lower, spec.upper])
            .build();
        let parent = links[b.parent.expect("non-root bodies have parents")];
        let h = world
            .multibody_joints
            .insert(parent, links[bi], data, true)
            .expect("a tree has no loops");
        joints.push(h);
    }
    joints
}

/// Moves the multibody from zero joint coordinates to `q` and sets the
/// drives' armature (times `armature_scale`, joint-table order) and friction;
/// returns each table joint's coordinate index.
fn place_at(
    world: &mut PhysicsWorld,
    joints: &[MultibodyJointHandle],
    q: &[f64; NUM_JOINTS],
    cfg: &WorldConfig,
    armature_scale: &[f32; NUM_JOINTS],
) -> Vec<usize> {
    // The multibody starts at zero joint coordinates: move it to q.
    let slots: Vec<(usize, f32)> = joints
        .iter()
        .enumerate()
        .filter_map(|(t, h)| {
            let (mb, link) = world.multibody_joints.get(*h)?;
            Some((mb.link(link)?.assembly_id(), q[t] as f32))
        })
        .collect();
    let slots_ids: Vec<usize> = slots.iter().map(|(a, _)| *a).collect();
    if let Some((mb, _)) = world.multibody_joints.get_mut(joints[0]) {
        let mut disp = vec![0.0f32; mb.ndofs()];
        for &(a, v) in &slots {
            disp[a] = v;
        }
        mb.set_mass_matrix_algorithm(cfg.mass_matrix);
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&world.bodies, true);
        if cfg.motor_inertia_and_friction {
            for (t, &(a, _)) in slots.iter().enumerate() {
                let d = &cfg.drives[t];
                mb.armature_mut()[a] = d.armature() * armature_scale[t];
                mb.damping_mut()[a] = d.viscous_friction();
                mb.frictions_mut()[a] = d.static_friction();
            }
        }
    }
    slots_ids
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_softer_drawn_ground_contact_lets_the_robot_sink_further() {
        // Set down on both feet with holding gains: after 0.25 s the pelvis
        // stands lower on a 60 Hz contact than on the 240 Hz default.
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let ball = crate::sim::BallSetup::default();
        let height = |hz: Option<f32>| {
            let mut v = super::super::randomisation::Variation::nominal(model.bodies.len(), &ball);
            v.ground_contact_hz = hz;
            let q = bk_shared::joints::DEFAULT_POSE.map(|x| x as f64);
            let mut w = G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v));
            for _ in 0..50 {
                w.step();
            }
            w.base_pose().translation.z
        };
        let (stiff, default, soft) = (height(Some(240.0)), height(None), height(Some(60.0)));
        assert_eq!(stiff, default);
        assert!(soft < stiff - 1e-4, "60 Hz {soft} m, 240 Hz {stiff} m");
    }

    #[test]
    fn set_down_on_the_left_sole_lays_it_flat_and_lifts_it_by_the_drop() {
        let model = Model::builtin_g1();
        let cfg = WorldConfig::default();
        let ball = crate::sim::BallSetup::default();
        let mut q = bk_shared::joints::DEFAULT_POSE.map(|x| x as f64);
        // The left leg bent: with the pelvis upright its sole would tilt.
        let hip = bk_shared::joints::JOINTS
            .iter()
            .position(|j| j.name == "left_hip_pitch_joint")
            .unwrap();
        q[hip] -= 0.3;
        let mut v = super::super::randomisation::Variation::nominal(model.bodies.len(), &ball);
        v.drop_m = 0.015;
        let corners = |w: &G1World, foot: Foot| -> Vec<f64> {
            cfg.sole_corners()
                .iter()
                .map(|c| w.foot_point(foot, c).0.z)
                .collect()
        };
        let w = G1World::set_down_on_left_sole(&model, &cfg, &q, Some(&v));
        let left = corners(&w, Foot::Left);
        let right = corners(&w, Foot::Right);
        let spread = left.iter().cloned().fold(f64::MIN, f64::max)
            - left.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread < 1e-5, "left sole corners {left:?}");
        let lowest = left.iter().chain(&right).cloned().fold(f64::MAX, f64::min);
        assert!(
            (lowest - (0.015 + 1e-3)).abs() < 1e-5,
            "lowest corner {lowest}"
        );
        // Upright on both feet the bent leg's sole tilts, and no drop: on the ground.
        v.drop_m = 0.0;
        let both = G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v));
        let l = corners(&both, Foot::Left);
        let tilt =
            l.iter().cloned().fold(f64::MIN, f64::max) - l.iter().cloned().fold(f64::MAX, f64::min);
        assert!(
            tilt > 1e-3,
            "both-feet set-down left the bent sole flat: {l:?}"
        );
    }

    #[test]
    fn on_point_feet_the_robot_stands_on_the_spheres_five_mm_lower_down() {
        // Set down on both feet in the default pose: the spheres' bottoms are
        // the lowest points, 5 mm below the soles, so the pelvis starts 5 mm
        // higher; under the standing gains it stays up on them, and its soles
        // stay off the ground (only the spheres touch it).
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let ball = crate::sim::BallSetup::default();
        let q = bk_shared::joints::DEFAULT_POSE.map(|x| x as f64);
        let mut v = super::super::randomisation::Variation::nominal(model.bodies.len(), &ball);
        let boxes = G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v));
        v.point_feet = true;
        let mut points = G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v));
        let (zb, zp) = (
            boxes.base_pose().translation.z,
            points.base_pose().translation.z,
        );
        assert!((zp - zb - 0.005).abs() < 1e-4, "box {zb} m, points {zp} m");
        for _ in 0..200 {
            points.step();
        }
        assert!(points.base_pose().translation.z > zb - 0.02);
        assert!(points.foot_on_ground(Foot::Left) && points.foot_on_ground(Foot::Right));
        for foot in [Foot::Left, Foot::Right] {
            for c in cfg.sole_corners() {
                let z = points.foot_point(foot, &c).0.z;
                assert!(z > 1e-3, "{foot:?} sole corner at {z} m: the box touches");
            }
        }
    }

    #[test]
    fn a_drawn_armature_scale_scales_each_drives_rotor_inertia() {
        // The multibody's per-DoF armature is the drive's times the drawn
        // scale, joint by joint; the nominal draw leaves the model's.
        let model = Model::builtin_g1();
        let cfg = WorldConfig::default();
        let ball = crate::sim::BallSetup::default();
        let q = bk_shared::joints::DEFAULT_POSE.map(|x| x as f64);
        let mut v = super::super::randomisation::Variation::nominal(model.bodies.len(), &ball);
        let armature = |w: &G1World| -> Vec<f32> {
            let (mb, _) = w.world.multibody_joints.get(w.joints[0]).unwrap();
            w.assembly.iter().map(|&a| mb.armature()[a]).collect()
        };
        let nominal = armature(&G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v)));
        v.armature = std::array::from_fn(|t| 0.5 + 0.0625 * t as f32);
        let scaled = armature(&G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v)));
        for t in 0..NUM_JOINTS {
            let want = cfg.drives[t].armature();
            assert!(want > 0.0, "{t}");
            assert_eq!(nominal[t], want, "{t}");
            let k = 0.5 + 0.0625 * t as f32;
            assert!(
                (scaled[t] - want * k).abs() <= 1e-6 * want,
                "{t}: {} vs {}",
                scaled[t],
                want * k
            );
        }
    }

    #[test]
    fn a_drawn_solver_iteration_count_is_the_worlds() {
        let model = Model::builtin_g1();
        let cfg = WorldConfig::default();
        let ball = crate::sim::BallSetup::default();
        let q = bk_shared::joints::DEFAULT_POSE.map(|x| x as f64);
        let mut v = super::super::randomisation::Variation::nominal(model.bodies.len(), &ball);
        let w = G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v));
        assert_eq!(w.world.integration_parameters.num_solver_iterations, 1);
        v.solver_iterations = Some(3);
        let w = G1World::set_down_on_both_feet(&model, &cfg, &q, Some(&v));
        assert_eq!(w.world.integration_parameters.num_solver_iterations, 3);
    }

    #[test]
    fn the_solver_keeps_joints_within_their_limits() {
        // Pinned pelvis; the right elbow (table 22) pushed towards its upper
        // limit with the drive's full torque (a feed-forward command): the joint
        // stops at the limit.
        let model = Model::builtin_g1();
        let mut w = G1World::new(&model, &WorldConfig::default(), &G1World::default_pose());
        w.set_root_pinned(true);
        let upper = JOINTS[22].upper;
        let mut c = *w.commands();
        c[22] = MotorCommand {
            kp: 0.0,
            kd: 0.0,
            tau_ff: 60.0,
            ..c[22]
        };
        w.set_commands(&c);
        let mut highest = f32::MIN;
        for _ in 0..100 {
            w.step();
            highest = highest.max(w.joint_positions()[22]);
        }
        assert!(
            highest > upper - 0.05,
            "the torque drove it to the limit ({highest})"
        );
        // The envelope caps 60 N·m at the N5020's 24.8 N·m pushing (25, the
        // table's cap on its 31.9 N·m braking peak, while it bounces back).
        let tau = w.applied_torques()[22];
        assert!((24.8 - 1e-3..=25.0 + 1e-3).contains(&tau), "{tau}");
        // With one solver iteration the limit is soft.
        assert!(
            highest < upper + 0.4,
            "elbow reached {highest}, limit {upper}"
        );
    }

    #[test]
    fn limit_constraints_only_near_a_limit_give_the_same_motion_bit_for_bit() {
        // Every joint driven by large alternating feed-forward torques, so that
        // many hit their limits, on a free robot that falls: the world that builds
        // limit constraints only near a limit moves exactly as the one that builds
        // all 23 every step, at one solver iteration and at three.
        let model = Model::builtin_g1();
        for iters in [1usize, 3] {
            let run = |near_only: bool| {
                let cfg = WorldConfig {
                    solver_iterations: iters,
                    limits_near_only: near_only,
                    ..WorldConfig::default()
                };
                let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
                let mut trace = Vec::new();
                let mut at_limit = 0;
                for k in 0..300 {
                    let mut c = *w.commands();
                    for (t, c) in c.iter_mut().enumerate() {
                        let sign = if (k / (20 + 3 * t)) % 2 == 0 {
                            1.0
                        } else {
                            -1.0
                        };
                        *c = MotorCommand {
                            kp: 0.0,
                            kd: 0.0,
                            tau_ff: sign * 40.0,
                            ..*c
                        };
                    }
                    w.set_commands(&c);
                    w.step();
                    let q = w.joint_positions();
                    at_limit += (0..NUM_JOINTS)
                        .filter(|t| q[*t] <= JOINTS[*t].lower || q[*t] >= JOINTS[*t].upper)
                        .count();
                    for l in 0..w.links.len() {
                        let p = *w.world.bodies[w.links[l]].position();
                        trace.extend(p.translation.to_array().map(f32::to_bits));
                        trace.extend(p.rotation.to_array().map(f32::to_bits));
                    }
                }
                (trace, at_limit)
            };
            let (all, hits) = run(false);
            let (near, _) = run(true);
            assert!(
                hits > 300,
                "{iters} iterations: joints at a limit {hits} times"
            );
            let first = all.iter().zip(&near).position(|(a, b)| a != b);
            assert_eq!(first, None, "{iters} iterations: first differing value");
        }
    }

    #[test]
    fn a_torque_pair_turns_its_joint_the_way_it_points() {
        // Pinned pelvis, no gravity: the right elbow (table 22) from rest under
        // a constant ±2 N·m, every other joint free (kp = kd = 0): after one
        // step it turns the way the torque points, at equal and opposite speeds.
        let model = Model::builtin_g1();
        let zero = WorldConfig {
            gains: [(0.0, 0.0); NUM_JOINTS],
            motor_inertia_and_friction: false,
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &zero, &G1World::default_pose());
        w.set_root_pinned(true);
        w.world.gravity = Vec3::ZERO;
        let mut c = *w.commands();
        c[22].tau_ff = 2.0;
        w.set_commands(&c);
        w.step();
        let dq = w.joint_velocities();
        assert!(dq[22] > 0.05, "positive torque, positive speed: {}", dq[22]);
        // Negative torque: negative speed.
        let mut w2 = G1World::new(&model, &zero, &G1World::default_pose());
        w2.set_root_pinned(true);
        w2.world.gravity = Vec3::ZERO;
        c[22].tau_ff = -2.0;
        w2.set_commands(&c);
        w2.step();
        assert!((w2.joint_velocities()[22] + dq[22]).abs() < 1e-3 * dq[22]);
    }

    #[test]
    fn driver_pd_pulls_a_joint_to_its_commanded_angle() {
        let model = Model::builtin_g1();
        let zero = WorldConfig {
            gains: [(0.0, 0.0); NUM_JOINTS],
            ..WorldConfig::default()
        };
        let q0 = G1World::default_pose();
        // The driver PD pulls a joint to its commanded angle.
        let mut w = G1World::new(&model, &zero, &q0);
        w.set_root_pinned(true);
        let mut target = DEFAULT_POSE;
        target[22] += 0.3;
        let kp: [f32; NUM_JOINTS] = std::array::from_fn(|t| JOINTS[t].kp * 3.0);
        let kd: [f32; NUM_JOINTS] = std::array::from_fn(|t| JOINTS[t].kd * 2.0);
        for _ in 0..200 {
            w.set_joint_motors(&target, &[0.0; NUM_JOINTS], &kp, &kd);
            w.step();
        }
        let q = w.joint_positions();
        assert!(
            (q[22] - target[22]).abs() < 0.03,
            "elbow {} vs {}",
            q[22],
            target[22]
        );
    }

    #[test]
    fn rapier_link_poses_equal_the_model_forward_kinematics() {
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        for _ in 0..50 {
            w.step();
        }
        let q = w.joint_positions();
        let base = isometry(&w.base_pose());
        let fk = model.body_poses(&base, &model.q_from_table(&q.map(f64::from)).unwrap());
        for (i, h) in w.links.iter().enumerate() {
            let p = w.world.bodies[*h].position().translation;
            let m = fk[i].translation.vector;
            let d = ((p.x as f64 - m.x).powi(2)
                + (p.y as f64 - m.y).powi(2)
                + (p.z as f64 - m.z).powi(2))
            .sqrt();
            assert!(d < 1e-3, "{}: {d} m apart", model.bodies[i].name);
        }
    }

    #[test]
    fn it_stands_ten_seconds_at_every_solver_iteration_count() {
        let model = Model::builtin_g1();
        for iters in [1usize, 2, 4] {
            let cfg = WorldConfig {
                solver_iterations: iters,
                gains: G1World::standing_gains(),
                ..WorldConfig::default()
            };
            let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
            for _ in 0..2100 {
                w.step();
            }
            let (h, tilt) = base_height_and_tilt(&w.base_pose());
            assert!(
                h > 0.7 && tilt < 0.1,
                "{iters} iterations: height {h}, tilt {tilt}"
            );
        }
    }

    #[test]
    fn on_a_soft_ground_contact_the_pd_standing_robot_rolls_onto_its_toes() {
        // The default pose under the standing gains leans the centre of mass to
        // within ~1.3 cm of the soles' toe edge. At our 240 Hz contact the soles
        // stay flat and the lean turns back; at 30 Hz (softer than MuJoCo's, which
        // falls between 30 and 60: examples/standing_fall.rs) the loaded sole
        // rolls onto its toe and the robot tips over, as MuJoCo's does.
        let model = Model::builtin_g1();
        let tilt_after = |hz: f32| {
            let cfg = WorldConfig {
                gains: G1World::standing_gains(),
                ground_contact_hz: hz,
                ..WorldConfig::default()
            };
            let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
            w.set_targets(&DEFAULT_POSE);
            for _ in 0..400 {
                w.step();
            }
            base_height_and_tilt(&w.base_pose()).1
        };
        let (stiff, soft) = (tilt_after(240.0), tilt_after(30.0));
        assert!(stiff < 0.1, "240 Hz: tilt {stiff}");
        assert!(soft > 0.5, "30 Hz: tilt {soft}");
    }

    #[test]
    fn the_g1_stands_five_seconds_under_pd() {
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        let (h0, _) = base_height_and_tilt(&w.base_pose());
        let targets = DEFAULT_POSE;
        w.set_targets(&targets);
        for _ in 0..1000 {
            w.step();
        }
        let (h, tilt) = base_height_and_tilt(&w.base_pose());
        let q = w.joint_positions();
        assert!(
            h > 0.6 && (h - h0).abs() < 0.05,
            "pelvis height {h0} -> {h}"
        );
        assert!(tilt < 0.15, "tilt {tilt}");
        for t in 0..NUM_JOINTS {
            assert!(
                (q[t] - targets[t]).abs() < 0.1,
                "joint {} at {} vs {}",
                JOINTS[t].name,
                q[t],
                targets[t]
            );
        }
    }

    #[test]
    fn both_feet_touch_the_ground_standing_and_neither_on_the_gantry() {
        let model = Model::builtin_g1();
        let cfg = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let mut w = G1World::new(&model, &cfg, &G1World::default_pose());
        w.set_targets(&DEFAULT_POSE);
        for _ in 0..50 {
            w.step();
        }
        assert!(w.foot_on_ground(Foot::Left) && w.foot_on_ground(Foot::Right));
        // Standing still: the planted feet hardly move.
        for f in [Foot::Left, Foot::Right] {
            let v = w.foot_velocity(f);
            assert!((v.x * v.x + v.y * v.y).sqrt() < 0.05, "{f:?} {v:?}");
        }
        // Lifted 10 cm and pinned: no sole touches.
        let mut base = w.base_pose();
        base.translation.z += 0.1;
        let mut w = G1World::with_base(
            &model,
            &cfg,
            &G1World::default_pose(),
            &isometry(&base),
            None,
        );
        w.set_root_pinned(true);
        w.set_targets(&DEFAULT_POSE);
        for _ in 0..20 {
            w.step();
        }
        assert!(!w.foot_on_ground(Foot::Left) && !w.foot_on_ground(Foot::Right));
    }
}
