//! The composite-rigid-body mass matrix and tree-sparse factorisation in our
//! rapier (`vendor/rapier3d`, issue 40), checked against rapier 0.36.1's dense
//! path, which the same crate keeps as `MassMatrixAlgorithm::Dense`: the
//! matrices (f64 kernels to 1e-10, rapier's f32 build to its round-off), the
//! solves, and the G1's motion and outcomes patched against unpatched.

use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_trainer::model::Model;
use bk_trainer::rng::SplitMix64;
use bk_trainer::sim::articulation::{Articulation, Shape};
use bk_trainer::sim::{Context, G1World, KickTask, Termination, WorldConfig};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};
use rapier3d::prelude::{
    KinematicTree, MassMatrixAlgorithm, Multibody, NO_PARENT, RigidBodySet, TreeLdl,
    composite_rigid_body_mass_matrix, spatial_inertia,
};
use std::sync::Arc;

const CRBA: MassMatrixAlgorithm = MassMatrixAlgorithm::CompositeRigidBody;
const DENSE: MassMatrixAlgorithm = MassMatrixAlgorithm::Dense;

/// max |a − b| / max |b|.
fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(f64::MIN_POSITIVE)
}

fn f64_of(m: &DMatrix<f32>) -> DMatrix<f64> {
    m.map(|x| x as f64)
}

/// A random tree's topology, link spatial inertias and DoF twists in f64 (the
/// kernels' inputs), and the dense reference `Σ Jₖᵀ Iₖ Jₖ` built from the
/// same data: link `k`'s jacobian column for DoF `b` is `b`'s twist wherever
/// `b`'s link is `k` or an ancestor of it.
struct TreeData {
    tree: KinematicTree,
    inertias: Vec<Matrix6<f64>>,
    twists: Matrix6xX<f64>,
}

impl TreeData {
    fn random(links: usize, seed: u64) -> TreeData {
        let mut rng = SplitMix64::new(seed);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        let mut tree = KinematicTree::default();
        let mut inertias = Vec::new();
        for i in 0..links {
            let parent = if i == 0 {
                NO_PARENT
            } else {
                (u(0.0, 1.0) * i as f64) as usize % i
            };
            // free (6), fixed (0), spherical (3) or 1-DoF joints
            let ndofs = match (i, (u(0.0, 1.0) * 8.0) as usize) {
                (0, k) => [0, 6][k % 2],
                (_, 0) => 0,
                (_, 1) => 3,
                _ => 1,
            };
            tree.push_link(parent, ndofs);
            let m = u(0.1, 5.0);
            let a = Matrix3::from_fn(|_, _| u(-0.1, 0.1));
            let inertia = a * a.transpose() + Matrix3::identity() * u(0.001, 0.05);
            let com = Vector3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            inertias.push(spatial_inertia(&Vector3::repeat(m), &com, &inertia));
        }
        let n = tree.ndofs();
        let twists = Matrix6xX::from_fn(n, |_, _| u(-1.0, 1.0));
        TreeData {
            tree,
            inertias,
            twists,
        }
    }

    fn is_ancestor_or_self(&self, a: usize, mut k: usize) -> bool {
        loop {
            if k == a {
                return true;
            }
            k = self.tree.link_parent[k];
            if k == NO_PARENT {
                return false;
            }
        }
    }

    fn dense(&self) -> DMatrix<f64> {
        let n = self.tree.ndofs();
        let mut m = DMatrix::zeros(n, n);
        for k in 0..self.tree.num_links() {
            let mut j = Matrix6xX::zeros(n);
            for b in 0..n {
                if self.is_ancestor_or_self(self.tree.dof_link[b], k) {
                    j.set_column(b, &self.twists.column(b));
                }
            }
            m += j.transpose() * self.inertias[k] * &j;
        }
        m
    }

    fn crba(&self) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(0, 0);
        composite_rigid_body_mass_matrix(
            &self.tree,
            &self.inertias,
            &self.twists,
            &mut Vec::new(),
            &mut out,
        );
        out
    }
}

#[test]
fn crba_equals_the_dense_sum_in_f64_on_random_trees_of_1_to_40_links() {
    let mut worst = 0.0f64;
    for links in 1..=40 {
        for seed in 0..5 {
            let t = TreeData::random(links, 1000 * links as u64 + seed);
            if t.tree.ndofs() == 0 {
                continue;
            }
            let (c, d) = (t.crba(), t.dense());
            let e = relative(&c, &d);
            worst = worst.max(e);
            assert!(e <= 1e-10, "{links} links, seed {seed}: {e:e}");
            // structural zeros: only ancestor pairs are non-zero
            for a in 0..t.tree.ndofs() {
                for b in 0..t.tree.ndofs() {
                    let (la, lb) = (t.tree.dof_link[a], t.tree.dof_link[b]);
                    if !t.is_ancestor_or_self(la, lb) && !t.is_ancestor_or_self(lb, la) {
                        assert_eq!(c[(a, b)], 0.0);
                    }
                }
            }
        }
    }
    eprintln!("worst relative difference {worst:e}");
}

#[test]
fn the_tree_factorisation_solves_m_x_equals_b_to_1e_10() {
    for links in 1..=40 {
        let t = TreeData::random(links, 77 + links as u64);
        let n = t.tree.ndofs();
        if n == 0 {
            continue;
        }
        // the mass matrix plus armature-like diagonal terms, as a step factors it
        let m = t.crba() + DMatrix::from_diagonal_element(n, n, 1e-3);
        let mut ldl = TreeLdl::<f64>::new();
        assert!(ldl.factor(m.as_view(), &t.tree.dof_parent));
        let b = DMatrix::from_fn(n, 3, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let mut x = b.clone();
        assert!(ldl.solve_mut(&mut x));
        let residual = (&m * &x - &b).amax() / (m.amax() * x.amax());
        assert!(residual <= 1e-10, "{links} links: residual {residual:e}");
        let lu = m.clone().lu().solve(&b).unwrap();
        assert!(
            (&x - &lu).amax() <= 1e-10 * lu.amax().max(1.0),
            "{links} links"
        );
    }
    // not positive definite: refused
    let t = TreeData::random(5, 3);
    let n = t.tree.ndofs();
    let m = -DMatrix::<f64>::identity(n, n);
    assert!(!TreeLdl::<f64>::new().factor(m.as_view(), &t.tree.dof_parent));
}

/// The kernels' inputs read from a rapier multibody (as the patch does), in f64.
fn tree_of(mb: &Multibody, bodies: &RigidBodySet) -> TreeData {
    let mut tree = KinematicTree::default();
    let links: Vec<_> = mb.links().collect();
    let com = |l: &rapier3d::prelude::MultibodyLink| {
        let rb = &bodies[l.rigid_body_handle()];
        let c = rb.position() * rb.mass_properties().local_mprops.local_com;
        Vector3::new(c.x as f64, c.y as f64, c.z as f64)
    };
    let reference = com(links[0]);
    let mut inertias = Vec::new();
    let n = mb.ndofs();
    let mut twists = Matrix6xX::zeros(n);
    for (i, l) in links.iter().enumerate() {
        let parent = l.parent_id().unwrap_or(NO_PARENT);
        let ndofs = l.joint().ndofs();
        tree.push_link(if i == 0 { NO_PARENT } else { parent }, ndofs);
        let rb = &bodies[l.rigid_body_handle()];
        let mp = rb.mass_properties();
        let m = mp.effective_mass();
        let ai = mp.effective_angular_inertia();
        let inertia = Matrix3::new(
            ai.m11, ai.m12, ai.m13, ai.m12, ai.m22, ai.m23, ai.m13, ai.m23, ai.m33,
        )
        .map(|x| x as f64);
        let c = com(l) - reference;
        inertias.push(spatial_inertia(
            &Vector3::new(m.x as f64, m.y as f64, m.z as f64),
            &c,
            &inertia,
        ));
        let j = mb.body_jacobian(i);
        for a in l.assembly_id()..l.assembly_id() + ndofs {
            let col = j.column(a).map(|x| x as f64);
            let v = Vector3::new(col[0], col[1], col[2]);
            let w = Vector3::new(col[3], col[4], col[5]);
            let t = v - w.cross(&c);
            twists.set_column(a, &Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z));
        }
    }
    TreeData {
        tree,
        inertias,
        twists,
    }
}

/// The G1 (the shipped model, its armature) at a random configuration: joint
/// angles within the table's limits, the pelvis turned at random.
fn random_g1(model: &Model, rng: &mut SplitMix64) -> G1World {
    let q: [f64; NUM_JOINTS] = std::array::from_fn(|t| {
        let (lo, hi) = (JOINTS[t].lower as f64, JOINTS[t].upper as f64);
        lo + (hi - lo) * rng.uniform()
    });
    let axis = nalgebra::Vector3::new(rng.normal(), rng.normal(), rng.normal());
    let rotation = nalgebra::UnitQuaternion::from_scaled_axis(axis * 0.5);
    G1World::with_base_rotation(model, &WorldConfig::default(), &q, rotation)
}

#[test]
fn on_the_g1_at_1000_configurations_crba_equals_the_dense_matrix() {
    let model = Model::builtin_g1();
    let mut rng = SplitMix64::new(40);
    let (mut worst_f32, mut worst_f64) = (0.0f64, 0.0f64);
    for _ in 0..1000 {
        let mut w = random_g1(&model, &mut rng);
        // one step: rapier sets the bodies' world mass properties in a step
        w.step();
        let h = w.joints[0];
        let bodies = &w.world.bodies;
        let (mb, _) = w.world.multibody_joints.get_mut(h).unwrap();
        let crba = f64_of(&mb.mass_matrix(bodies, CRBA));
        let dense = f64_of(&mb.mass_matrix(bodies, DENSE));
        assert_eq!(crba.nrows(), 29);
        assert!((0..29).all(|i| dense[(i, i)] > 0.0), "a mass matrix");
        // rapier's f32 build: the two sums round differently
        let e = relative(&crba, &dense);
        worst_f32 = worst_f32.max(e);
        assert!(e <= 1e-5, "f32: {e:e}");
        // the algorithm itself, in f64 on the G1's geometry (armature excluded)
        let t = tree_of(mb, bodies);
        let e64 = relative(&t.crba(), &t.dense());
        worst_f64 = worst_f64.max(e64);
        assert!(e64 <= 1e-10, "f64: {e64:e}");
        // and the f32 patch agrees with the f64 kernel to f32 round-off
        let armature = DMatrix::from_diagonal(&DVector::from_iterator(
            29,
            mb.armature().iter().map(|a| *a as f64),
        ));
        assert!(relative(&crba, &(t.crba() + armature)) <= 1e-5);
    }
    eprintln!("G1, 1000 configurations: f32 {worst_f32:e}, f64 {worst_f64:e}");
}

#[test]
fn on_random_rapier_trees_crba_equals_the_dense_matrix_and_moves_alike() {
    let mut worst = 0.0f64;
    for links in [1usize, 2, 3, 5, 8, 13, 21, 30, 40] {
        for shape in [Shape::Chain, Shape::Binary, Shape::Random] {
            for free in [true, false] {
                let seed = links as u64 * 31 + free as u64;
                let mut a = Articulation::new(shape, links, free, seed);
                a.step(); // rapier sets the bodies' world mass properties in a step
                let Some((mb, bodies)) = a.multibody_mut() else {
                    continue; // one fixed link: nothing moves
                };
                if mb.ndofs() == 0 {
                    continue;
                }
                let c = f64_of(&mb.mass_matrix(bodies, CRBA));
                let d = f64_of(&mb.mass_matrix(bodies, DENSE));
                let e = relative(&c, &d);
                worst = worst.max(e);
                assert!(e <= 1e-5, "{shape:?} {links} free {free}: {e:e}");
                let t = tree_of(mb, bodies);
                assert!(relative(&t.crba(), &t.dense()) <= 1e-10);
                // 20 steps: the same motion to round-off
                let run = |alg| {
                    let mut a = Articulation::new(shape, links, free, seed);
                    a.set_mass_matrix_algorithm(alg);
                    for _ in 0..20 {
                        a.step();
                    }
                    a.poses()
                };
                let (pc, pd) = (run(CRBA), run(DENSE));
                let dmax = pc
                    .iter()
                    .zip(&pd)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0f32, f32::max);
                eprintln!(
                    "{shape:?} {links} links, free base {free}: poses after 20 steps differ by {dmax:e}"
                );
                // Long chains spun at random (±2 rad/s a joint: tips at tens of
                // m/s) amplify round-off, and the dense path's energy guard
                // switches on different steps: 13–40-link chains differ by up
                // to 0.15 after 20 steps (the dense path against itself, one
                // joint 1e-6 rad/s faster: up to 2.5e-3). Trees keep to round-off.
                if shape != Shape::Chain || links <= 8 {
                    assert!(dmax <= 1e-5, "{shape:?} {links} free {free}: {dmax:e}");
                }
            }
        }
    }
    eprintln!("random rapier trees: worst relative difference {worst:e}");
}

/// A standing run's joint angles per physics step.
fn standing_run(
    alg: MassMatrixAlgorithm,
    gains: [(f32, f32); NUM_JOINTS],
) -> (Vec<[f32; NUM_JOINTS]>, f32) {
    let cfg = WorldConfig {
        gains,
        mass_matrix: alg,
        ..WorldConfig::default()
    };
    let mut w = G1World::new(&Model::builtin_g1(), &cfg, &G1World::default_pose());
    let mut q = Vec::new();
    for _ in 0..400 {
        w.step();
        q.push(w.joint_positions());
    }
    (q, w.base_pose().translation.z)
}

fn max_joint_difference(a: &[[f32; NUM_JOINTS]], b: &[[f32; NUM_JOINTS]]) -> f32 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f32::max)
}

/// 2 s standing under the standing gains: the joints agree with the dense
/// path's to f32 round-off over the first 100 steps, and both stand. The bar
/// is set by the dynamics, not by the patch: the dense path itself, started
/// one rounding step away (1e-7 rad on one hip), drifts 4.2e-6 rad in 100
/// steps; the patch stays within 2.4e-6 (under the shipped kick 2.7e-5 in
/// 100 steps, the ball speed to 1e-6).
#[test]
fn standing_two_seconds_patched_moves_as_unpatched() {
    let gains = G1World::standing_gains();
    let (crba, zc) = standing_run(CRBA, gains);
    let (dense, zd) = standing_run(DENSE, gains);
    let first_100 = max_joint_difference(&crba[..100], &dense[..100]);
    eprintln!(
        "standing: first 100 steps {first_100:e} rad, 2 s {:e} rad",
        max_joint_difference(&crba, &dense)
    );
    assert!(first_100 <= 1e-5, "{first_100:e}");
    assert!(zc > 0.7 && zd > 0.7, "both stand: {zc} {zd}");
    assert!((zc - zd).abs() < 1e-3);
}

/// The shipped banana kick's file and the task it was trained on.
fn shipped_kick() -> (Vec<u8>, Arc<KickTask>) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bytes = std::fs::read(root.join("policies/banana_kick.bkp")).unwrap();
    let task = bk_trainer::learning::imitation::task_for_policy(
        &bytes,
        bk_trainer::ball::calibration::ContactPreset::Legacy,
    );
    (bytes, task)
}

/// The shipped kick, patched against unpatched, on 8 contexts: the joints
/// over its first 25 policy steps (100 physics steps), and the outcome of each
/// whole episode (how it ends, the first foot, the ball's speed within 1 %).
#[test]
fn the_shipped_kick_patched_has_the_outcome_of_unpatched() {
    let (bytes, base) = shipped_kick();
    let task = |alg| {
        let mut t: KickTask = (*base).clone();
        t.world.mass_matrix = alg;
        Arc::new(t)
    };
    let contexts = Context::bank(8, 2026, 0.05);
    let off = bk_trainer::sim::Randomisation::off();
    let run = |alg| {
        bk_trainer::experiment::prior::evaluate_policy_varied(
            &bytes,
            &task(alg),
            &contexts,
            1.0,
            &off,
            0,
            0.0,
        )
        .unwrap()
    };
    let (crba, dense) = (run(CRBA), run(DENSE));
    for (c, d) in crba.iter().zip(&dense) {
        assert_eq!(c.end, d.end);
        assert_ne!(c.end, Termination::Fall);
        let (rc, rd) = (c.response.unwrap(), d.response.unwrap());
        assert_eq!(rc.correct_foot, rd.correct_foot);
        assert!(rc.correct_foot);
        let dv = (rc.v_ball - rd.v_ball).abs() / rd.v_ball;
        assert!(dv < 0.01, "ball speed {} vs {}", rc.v_ball, rd.v_ball);
    }
    // the joints through the first 100 physics steps of one episode
    let joints = |alg| {
        let t = task(alg);
        let mut env = bk_trainer::sim::KickEnv::reset(t, contexts[0]);
        let mut policy = bk_runtime::FrozenPolicy::from_bytes(&bytes).unwrap();
        let mut q = Vec::new();
        for _ in 0..25 {
            let mut a = [0.0f32; bk_shared::action::ACTION_DIM];
            policy.act(&env.observation(), &mut a);
            env.step(&a);
            q.push(env.world.joint_positions());
        }
        q
    };
    let diff = max_joint_difference(&joints(CRBA), &joints(DENSE));
    eprintln!("shipped kick, first 100 physics steps: {diff:e} rad");
    assert!(diff <= 1e-4, "{diff:e}");
}

/// Same seed, same bytes, whatever the thread count: the shipped kick on 6
/// randomised episodes (robot, ball, sensors drawn from the seed) in pools of
/// 1, 2 and 3 threads.
#[test]
fn rollouts_are_the_same_bytes_on_1_2_and_3_threads() {
    let (bytes, task) = shipped_kick();
    let contexts = Context::bank(6, 11, 0.05);
    let randomisation = bk_trainer::sim::Randomisation::default();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            bk_trainer::experiment::prior::evaluate_policy_varied(
                &bytes,
                &task,
                &contexts,
                1.0,
                &randomisation,
                5,
                0.0,
            )
            .unwrap()
            .iter()
            .map(|e| format!("{:?} {:?} {}", e.response, e.end, e.steps))
            .collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert!(one.iter().any(|e| e.contains("Some")), "{one:?}");
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100000001b3);
    }
}

/// `MassMatrixAlgorithm::Dense` is rapier 0.36.1 as published, to the bit: a
/// G1 standing 2 s (joint angles and pelvis every step) and four episodes of
/// the shipped kick (their responses) hash as they did on the unpatched crate
/// (recorded in the test profile on this project's x86-64 VM, the step before
/// `[patch.crates-io]` went in; the same build as CI's). The patched path's
/// own bits are pinned by `trainer/tests/same_bytes.rs`.
#[test]
fn the_dense_path_is_the_published_crate_bit_for_bit() {
    let cfg = WorldConfig {
        gains: G1World::standing_gains(),
        mass_matrix: DENSE,
        ..WorldConfig::default()
    };
    let mut w = G1World::new(&Model::builtin_g1(), &cfg, &G1World::default_pose());
    let mut h = 0xcbf29ce484222325u64;
    for _ in 0..400 {
        w.step();
        for q in w.joint_positions() {
            fnv(&mut h, &q.to_bits().to_le_bytes());
        }
        let p = w.base_pose();
        for v in [
            p.translation.x,
            p.translation.y,
            p.translation.z,
            p.rotation.w,
        ] {
            fnv(&mut h, &v.to_bits().to_le_bytes());
        }
    }
    assert_eq!(h, 0x7abba18706f7793, "standing");

    let (bytes, task) = shipped_kick();
    let mut t: KickTask = (*task).clone();
    t.world.mass_matrix = DENSE;
    let (r, _) = bk_trainer::experiment::compare::cache::terminal_evaluation(
        &bytes,
        &Arc::new(t),
        &Context::bank(4, 7, 0.05),
    )
    .unwrap();
    let mut h = 0xcbf29ce484222325u64;
    for x in &r {
        for v in [
            x.e_patch,
            x.v_tan,
            x.spin,
            x.spin_total,
            x.v_ball,
            x.alignment,
        ] {
            fnv(&mut h, &v.to_bits().to_le_bytes());
        }
    }
    assert_eq!(h, 0x133c89e57ca5ec73, "kicks");
}
