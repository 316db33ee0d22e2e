//! Synthetic articulated trees as rapier multibodies: chains, binary trees and
//! random branchings of box links on revolute, prismatic and spherical joints,
//! on a free or a fixed base. What the mass-matrix tests check the
//! composite-rigid-body algorithm on beside the G1, and what the scaling
//! benchmark times (`cargo bench -p bk-trainer --bench sim_step -- --scaling`).

use crate::rng::SplitMix64;
use rapier3d::glamx::{Pose3, Vec3};
use rapier3d::prelude::*;

/// The shape of a tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Each link the child of the one before (depth = links).
    Chain,
    /// Link `i`'s parent is `(i − 1) / 2` (depth ≈ log₂ links).
    Binary,
    /// Each link's parent drawn uniformly among the links before it.
    Random,
}

/// One synthetic tree in its own world (gravity −z, no colliders).
pub struct Articulation {
    /// The world.
    pub world: PhysicsWorld,
    /// Each link's rigid body, parent before child.
    pub links: Vec<RigidBodyHandle>,
    /// The multibody joint of each non-root link (`joints[i − 1]` for link `i`).
    pub joints: Vec<MultibodyJointHandle>,
}

impl Articulation {
    /// A tree of `links` box links (1 or more) shaped `shape`, its base free
    /// (`free_base`) or fixed, joint kinds, axes, masses and sizes drawn from
    /// `seed`; the joints start at random coordinates and velocities.
    pub fn new(shape: Shape, links: usize, free_base: bool, seed: u64) -> Articulation {
        assert!(links >= 1, "a tree has a link");
        let mut rng = SplitMix64::new(seed);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * rng.uniform() as f32;
        let mut world = PhysicsWorld::new();
        world.gravity = Vec3::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = 0.005;
        world.integration_parameters.num_solver_iterations = 1;
        let mut handles = Vec::with_capacity(links);
        let mut joints = Vec::with_capacity(links.saturating_sub(1));
        let mut parents = Vec::with_capacity(links);
        for i in 0..links {
            let parent = match (i, shape) {
                (0, _) => None,
                (_, Shape::Chain) => Some(i - 1),
                (_, Shape::Binary) => Some((i - 1) / 2),
                (_, Shape::Random) => Some((u(0.0, 1.0) * i as f32) as usize % i),
            };
            parents.push(parent);
            let half = Vec3::new(u(0.02, 0.1), u(0.02, 0.1), u(0.05, 0.2));
            let mass = u(0.2, 3.0);
            let body = if i == 0 && !free_base {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic().can_sleep(false)
            };
            let inertia = Vec3::new(
                mass * (half.y * half.y + half.z * half.z) / 3.0,
                mass * (half.x * half.x + half.z * half.z) / 3.0,
                mass * (half.x * half.x + half.y * half.y) / 3.0,
            );
            // An off-centre centre of mass, so that the lever arms matter.
            let com = Vec3::new(u(-0.03, 0.03), u(-0.03, 0.03), u(-0.05, 0.05));
            let h = world.insert_body(
                body.translation(Vec3::new(0.0, 0.0, 0.3 * i as f32))
                    .additional_mass_properties(MassProperties::new(com, mass, inertia)),
            );
            handles.push(h);
            if let Some(p) = parent {
                let axis =
                    Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize_or(Vec3::X);
                let anchor1 = Vec3::new(u(-0.1, 0.1), u(-0.1, 0.1), u(0.1, 0.3));
                let anchor2 = Vec3::new(u(-0.05, 0.05), u(-0.05, 0.05), u(-0.1, 0.0));
                let kind = (u(0.0, 1.0) * 10.0) as usize;
                let data: GenericJoint = match kind {
                    0 => PrismaticJointBuilder::new(axis)
                        .local_anchor1(anchor1)
                        .local_anchor2(anchor2)
                        .into(),
                    1 => SphericalJointBuilder::new()
                        .local_anchor1(anchor1)
                        .local_anchor2(anchor2)
                        .into(),
                    _ => RevoluteJointBuilder::new(axis)
                        .local_anchor1(anchor1)
                        .local_anchor2(anchor2)
                        .into(),
                };
                let j = world
                    .multibody_joints
                    .insert(handles[p], h, data, true)
                    .expect("a tree has no loops");
                joints.push(j);
            }
        }
        let mut a = Articulation {
            world,
            links: handles,
            joints,
        };
        a.scramble(&mut rng);
        a
    }

    /// Moves every joint to random coordinates and gives it a random velocity.
    fn scramble(&mut self, rng: &mut SplitMix64) {
        let Some(first) = self.joints.first().copied() else {
            return;
        };
        let bodies = &self.world.bodies;
        if let Some((mb, _)) = self.world.multibody_joints.get_mut(first) {
            let n = mb.ndofs();
            let disp: Vec<f32> = (0..n).map(|_| (rng.uniform() as f32 - 0.5) * 1.2).collect();
            mb.apply_displacements(&disp);
            for k in 0..n {
                mb.generalized_velocity_mut()[k] = (rng.uniform() as f32 - 0.5) * 4.0;
            }
            mb.forward_kinematics(bodies, true);
            mb.update_rigid_bodies(&mut self.world.bodies, true);
        }
    }

    /// The tree's multibody (a lone fixed link has none).
    pub fn multibody_mut(&mut self) -> Option<(&mut Multibody, &RigidBodySet)> {
        let h = *self.joints.first()?;
        let (mb, _) = self.world.multibody_joints.get_mut(h)?;
        Some((mb, &self.world.bodies))
    }

    /// Sets how the multibody builds its mass matrix.
    pub fn set_mass_matrix_algorithm(&mut self, algorithm: MassMatrixAlgorithm) {
        if let Some((mb, _)) = self.multibody_mut() {
            mb.set_mass_matrix_algorithm(algorithm);
        }
    }

    /// One 5 ms step.
    pub fn step(&mut self) {
        self.world.step();
    }

    /// Each link body's pose (translation, then quaternion x, y, z, w),
    /// flattened: for comparing two runs.
    pub fn poses(&self) -> Vec<f32> {
        self.links
            .iter()
            .flat_map(|h| {
                let p: Pose3 = *self.world.bodies[*h].position();
                [
                    p.translation.x,
                    p.translation.y,
                    p.translation.z,
                    p.rotation.x,
                    p.rotation.y,
                    p.rotation.z,
                    p.rotation.w,
                ]
            })
            .collect()
    }
}
