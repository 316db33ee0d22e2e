//! The G1 as a kinematic tree of rigid bodies: built from a
//! [`RobotDescription`] (a URDF or the built-in data) by merging every fixed
//! joint into its parent body, with forward kinematics in `nalgebra`.
//!
//! The result has one body per movable joint plus the root (24 for the G1), each
//! with its merged mass properties, and every URDF link kept as a named
//! [`Frame`] on its body (feet, hands, head, IMU, …).

pub mod description;
#[rustfmt::skip] // generated (see `description::RobotDescription::to_rust`)
pub mod g1_data;
pub mod joint;
pub mod reach;
pub mod table;

pub use description::{DescriptionError, JointKind, RobotDescription};
pub use joint::Joint;
pub use table::JointDifference;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// URDF pose as an isometry: translation `xyz`, rotation `Rz(y) Ry(p) Rx(r)`.
pub fn urdf_isometry(p: &description::UrdfPose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// The pose at `position` turned by the quaternion `wxyz` (w first, as MuJoCo,
/// the IPC messages and the plants write it; normalised here).
pub fn isometry_wxyz(position: [f64; 3], wxyz: [f64; 4]) -> Isometry3<f64> {
    let [w, x, y, z] = wxyz;
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
    )
}

/// Mass properties about the centre of mass, in body axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, body axes, kg·m².
    pub inertia: Matrix3<f64>,
}

impl MassProperties {
    /// No mass.
    pub fn zero() -> Self {
        MassProperties {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// `self` plus a part with `mass`, centre `com` and inertia `inertia` (about
    /// its own centre, in body axes): combined centre of mass and the parallel-axis
    /// theorem `I = Σ Iᵢ + mᵢ (|dᵢ|² E − dᵢ dᵢᵀ)`, `dᵢ = comᵢ − com`.
    pub fn add(&self, other: &MassProperties) -> MassProperties {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return MassProperties::zero();
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |m: f64, c: &Vector3<f64>| {
            let d = c - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
        };
        MassProperties {
            mass,
            com,
            inertia: self.inertia
                + other.inertia
                + shift(self.mass, &self.com)
                + shift(other.mass, &other.com),
        }
    }
}

/// The feet's links (left, right).
pub const FEET: [&str; 2] = ["left_ankle_roll_link", "right_ankle_roll_link"];

impl RobotDescription {
    /// The project's built-in G1 (ASAP's `g1_29dof_anneal_23dof`, see
    /// [`g1_data`]).
    pub fn builtin_g1() -> Self {
        use g1_data::{JOINTS, LINKS, NAME};
        let pose = |p: [[f64; 3]; 2]| description::UrdfPose {
            xyz: p[0],
            rpy: p[1],
        };
        let links = LINKS
            .iter()
            .map(|(name, inertial)| description::LinkDesc {
                name: name.to_string(),
                inertial: inertial.map(|(origin, mass, inertia)| description::InertialDesc {
                    origin: pose(origin),
                    mass,
                    inertia,
                }),
            })
            .collect();
        let joints = JOINTS
            .iter()
            .map(
                |&(name, kind, parent, child, origin, axis, l)| description::JointDesc {
                    name: name.to_string(),
                    kind,
                    parent: parent.to_string(),
                    child: child.to_string(),
                    origin: pose(origin),
                    axis,
                    limit: description::LimitDesc {
                        lower: l[0],
                        upper: l[1],
                        effort: l[2],
                        velocity: l[3],
                    },
                },
            )
            .collect();
        RobotDescription {
            name: NAME.to_string(),
            links,
            joints,
        }
    }
}

/// A rigid body of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name of the URDF link that defines the body frame.
    pub name: String,
    /// Parent body index; `None` for the root.
    pub parent: Option<usize>,
    /// The joint to the parent; `None` for the root.
    pub joint: Option<Joint>,
    /// Merged mass properties of the link and its fixed children.
    pub mass: MassProperties,
}

/// A named frame rigidly attached to a body (every URDF link is one).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Link name.
    pub name: String,
    /// Body it is attached to.
    pub body: usize,
    /// Frame pose in the body frame.
    pub offset: Isometry3<f64>,
}

/// Errors building a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// Reading the description failed.
    #[error(transparent)]
    Description(#[from] DescriptionError),
    /// The links do not form one tree.
    #[error("{0}")]
    Structure(String),
    /// The movable joints differ from the shared joint table.
    #[error("{robot}: the joints differ from the G1 joint table:\n{}", list(.differences))]
    TableMismatch {
        /// Robot name.
        robot: String,
        /// Every difference found.
        differences: Vec<JointDifference>,
    },
}

fn list(d: &[JointDifference]) -> String {
    d.iter()
        .map(|x| format!("  - {x}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The kinematic tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Robot name.
    pub name: String,
    /// Bodies; index 0 is the root, every parent precedes its children.
    pub bodies: Vec<Body>,
    /// All named frames.
    pub frames: Vec<Frame>,
    /// Body indices with every parent before its children.
    fk_order: Vec<usize>,
}

impl Model {
    /// The built-in G1, checked against the joint table.
    pub fn builtin_g1() -> Model {
        // The built-in data is generated from, and tested against, the URDF the
        // table describes; failing here is a build defect, not an input error.
        Model::g1_from_description(&RobotDescription::builtin_g1())
            .expect("built-in G1 description matches the joint table")
    }

    /// Loads a URDF and requires its movable joints to be exactly the joint table
    /// (names, order, axes, limits); otherwise lists every difference.
    pub fn g1_from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        Model::g1_from_description(&RobotDescription::from_urdf_file(path)?)
    }

    /// Builds from a description and requires it to match the joint table.
    pub fn g1_from_description(desc: &RobotDescription) -> Result<Model, ModelError> {
        let model = Model::from_description(desc)?;
        let differences = table::compare(model.joints());
        if differences.is_empty() {
            Ok(model)
        } else {
            Err(ModelError::TableMismatch {
                robot: desc.name.clone(),
                differences,
            })
        }
    }

    /// Builds the tree of any description, merging fixed joints into their parents.
    pub fn from_description(desc: &RobotDescription) -> Result<Model, ModelError> {
        let err = |m: String| ModelError::Structure(format!("{}: {m}", desc.name));
        let (link_index, children, root) = tree(desc)?;
        let link_mass = |li: usize| -> MassProperties {
            match &desc.links[li].inertial {
                None => MassProperties::zero(),
                Some(i) => {
                    let frame = urdf_isometry(&i.origin);
                    let r = frame.rotation.to_rotation_matrix();
                    let [ixx, ixy, ixz, iyy, iyz, izz] = i.inertia;
                    let local = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
                    MassProperties {
                        mass: i.mass,
                        com: frame.translation.vector,
                        inertia: r.matrix() * local * r.matrix().transpose(),
                    }
                }
            }
        };
        let transformed = |m: &MassProperties, t: &Isometry3<f64>| {
            let r = t.rotation.to_rotation_matrix();
            MassProperties {
                mass: m.mass,
                com: t.transform_point(&m.com.into()).coords,
                inertia: r.matrix() * m.inertia * r.matrix().transpose(),
            }
        };

        // Depth-first from the root: (link, body, offset of the link in its body).
        // Bodies get their joint's file index, to be sorted into file order after.
        let mut bodies: Vec<(usize, Body)> = vec![(
            0,
            Body {
                name: desc.links[root].name.clone(),
                parent: None,
                joint: None,
                mass: link_mass(root),
            },
        )];
        let mut frames = Vec::new();
        let mut stack: Vec<(usize, usize, Isometry3<f64>)> = vec![(root, 0, Isometry3::identity())];
        while let Some((li, body, offset)) = stack.pop() {
            frames.push(Frame {
                name: desc.links[li].name.clone(),
                body,
                offset,
            });
            for &ji in children[li].iter().rev() {
                let j = &desc.joints[ji];
                let child = link_index[j.child.as_str()];
                let origin = offset * urdf_isometry(&j.origin);
                match j.kind {
                    JointKind::Fixed => {
                        let m = transformed(&link_mass(child), &origin);
                        let b = &mut bodies[body].1;
                        b.mass = b.mass.add(&m);
                        stack.push((child, body, origin));
                    }
                    JointKind::Revolute | JointKind::Continuous => {
                        let axis = Vector3::from(j.axis);
                        let axis = Unit::try_new(axis, 1e-9)
                            .ok_or_else(|| err(format!("joint {} has a zero axis", j.name)))?;
                        let mut limit = j.limit;
                        if j.kind == JointKind::Continuous {
                            limit.lower = f64::NEG_INFINITY;
                            limit.upper = f64::INFINITY;
                        }
                        bodies.push((
                            ji + 1,
                            Body {
                                name: j.child.clone(),
                                parent: Some(body),
                                joint: Some(Joint {
                                    name: j.name.clone(),
                                    origin,
                                    axis,
                                    limit,
                                }),
                                mass: link_mass(child),
                            },
                        ));
                        stack.push((child, bodies.len() - 1, Isometry3::identity()));
                    }
                    JointKind::Floating | JointKind::Unsupported => {
                        return Err(err(format!(
                            "joint {} is of a type the model does not support ({:?})",
                            j.name, j.kind
                        )));
                    }
                }
            }
        }
        let (bodies, frames) = in_file_order(bodies, frames);
        // Parents before children, for forward kinematics.
        let mut fk_order = Vec::with_capacity(bodies.len());
        let mut visit = vec![0usize];
        while let Some(b) = visit.pop() {
            fk_order.push(b);
            visit.extend(
                (0..bodies.len())
                    .rev()
                    .filter(|&c| bodies[c].parent == Some(b)),
            );
        }
        let model = Model {
            name: desc.name.clone(),
            bodies,
            frames,
            fk_order,
        };
        Ok(model)
    }

    /// Movable joints, in body order (= the URDF's order of movable joints).
    pub fn joints(&self) -> impl Iterator<Item = &Joint> {
        self.bodies.iter().filter_map(|b| b.joint.as_ref())
    }

    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.bodies.len() - 1
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass.mass).sum()
    }

    /// The frame called `name`.
    pub fn frame(&self, name: &str) -> Option<&Frame> {
        self.frames.iter().find(|f| f.name == name)
    }

    /// World poses of all bodies for the base pose `base` and joint angles `q`
    /// (one per movable joint, in [`Model::joints`] order).
    ///
    /// # Panics
    /// If `q.len() != self.dof()`.
    pub fn body_poses(&self, base: &Isometry3<f64>, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.dof(), "one angle per movable joint");
        let mut poses = vec![*base; self.bodies.len()];
        for &i in &self.fk_order[1..] {
            let b = &self.bodies[i];
            let (Some(p), Some(j)) = (b.parent, &b.joint) else {
                unreachable!("every non-root body has a parent joint")
            };
            let rot = UnitQuaternion::from_axis_angle(&j.axis, q[i - 1]);
            poses[i] = poses[p] * j.origin * rot;
        }
        poses
    }

    /// World pose of a frame given the body poses of [`Model::body_poses`].
    pub fn frame_pose(&self, body_poses: &[Isometry3<f64>], frame: &Frame) -> Isometry3<f64> {
        body_poses[frame.body] * frame.offset
    }

    /// For each joint-table index, the index of that joint in [`Model::joints`]
    /// order (identity for a model that passed the table check).
    pub fn table_to_model(&self) -> Option<[usize; bk_shared::NUM_JOINTS]> {
        let names: Vec<&str> = self.joints().map(|j| j.name.as_str()).collect();
        let mut map = [0; bk_shared::NUM_JOINTS];
        for (t, spec) in bk_shared::JOINTS.iter().enumerate() {
            map[t] = names.iter().position(|n| *n == spec.name)?;
        }
        Some(map)
    }

    /// Joint angles in model order from angles in joint-table order.
    pub fn q_from_table(&self, q_table: &[f64; bk_shared::NUM_JOINTS]) -> Option<Vec<f64>> {
        let map = self.table_to_model()?;
        let mut q = vec![0.0; self.dof()];
        for (t, &m) in map.iter().enumerate() {
            q[m] = q_table[t];
        }
        Some(q)
    }
}

/// The description's tree: each link's index by name, each link's child
/// joints, and the root link (past a `world` link on a floating joint).
#[allow(clippy::type_complexity)]
fn tree(
    desc: &RobotDescription,
) -> Result<(HashMap<&str, usize>, Vec<Vec<usize>>, usize), ModelError> {
    let err = |m: String| ModelError::Structure(format!("{}: {m}", desc.name));
    let link_index: HashMap<&str, usize> = desc
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    if link_index.len() != desc.links.len() {
        return Err(err("duplicate link names".into()));
    }
    // child link -> joint
    let mut parent_joint: Vec<Option<usize>> = vec![None; desc.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); desc.links.len()];
    for (ji, j) in desc.joints.iter().enumerate() {
        let p = *link_index.get(j.parent.as_str()).ok_or_else(|| {
            err(format!(
                "joint {} names unknown parent link {}",
                j.name, j.parent
            ))
        })?;
        let c = *link_index.get(j.child.as_str()).ok_or_else(|| {
            err(format!(
                "joint {} names unknown child link {}",
                j.name, j.child
            ))
        })?;
        if parent_joint[c].replace(ji).is_some() {
            return Err(err(format!("link {} has two parent joints", j.child)));
        }
        children[p].push(ji);
    }
    let roots: Vec<usize> = (0..desc.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    let mut root = match roots.as_slice() {
        [r] => *r,
        [] => return Err(err("no root link (the joints form a loop)".into())),
        many => {
            let names: Vec<_> = many.iter().map(|&i| desc.links[i].name.as_str()).collect();
            return Err(err(format!("several root links: {}", names.join(", "))));
        }
    };
    // A `world` link joined by a floating joint is the free base: drop it.
    if desc.links[root].inertial.is_none()
        && children[root].len() == 1
        && desc.joints[children[root][0]].kind == JointKind::Floating
    {
        root = link_index[desc.joints[children[root][0]].child.as_str()];
    }
    Ok((link_index, children, root))
}

/// The bodies (keyed by their joint's file index) sorted into file order —
/// the root, key 0, first — with the parents and frames renumbered.
fn in_file_order(bodies: Vec<(usize, Body)>, mut frames: Vec<Frame>) -> (Vec<Body>, Vec<Frame>) {
    // Movable joints in file order (the root, key 0, stays first).
    let mut order: Vec<usize> = (0..bodies.len()).collect();
    order.sort_by_key(|&i| bodies[i].0);
    let mut new_index = vec![0; bodies.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    let mut sorted: Vec<Option<Body>> = vec![None; bodies.len()];
    for (old, (_, mut b)) in bodies.into_iter().enumerate() {
        b.parent = b.parent.map(|p| new_index[p]);
        sorted[new_index[old]] = Some(b);
    }
    let bodies: Vec<Body> = sorted.into_iter().flatten().collect();
    for f in &mut frames {
        f.body = new_index[f.body];
    }
    (bodies, frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_axis_hand_computed() {
        // Two 1 kg points at x = ±1: com 0, I = diag(0, 2, 2).
        let p = |x: f64| MassProperties {
            mass: 1.0,
            com: Vector3::new(x, 0.0, 0.0),
            inertia: Matrix3::zeros(),
        };
        let m = p(1.0).add(&p(-1.0));
        assert_eq!(m.mass, 2.0);
        assert!(m.com.norm() < 1e-15);
        assert!((m.inertia - Matrix3::from_diagonal(&Vector3::new(0.0, 2.0, 2.0))).norm() < 1e-12);
    }

    #[test]
    fn rpy_is_fixed_axis_zyx() {
        // roll 90° then yaw 90° (fixed axes): body y -> world z after roll, stays z.
        let p = description::UrdfPose {
            xyz: [0.0; 3],
            rpy: [
                std::f64::consts::FRAC_PI_2,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ],
        };
        let iso = urdf_isometry(&p);
        let y = iso.rotation * Vector3::y();
        assert!((y - Vector3::z()).norm() < 1e-12, "{y}");
        let x = iso.rotation * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12, "{x}");
    }

    #[test]
    fn builtin_is_the_23_dof_g1() {
        let m = Model::builtin_g1();
        assert_eq!(m.bodies.len(), 24);
        assert_eq!(m.dof(), 23);
        assert_eq!(m.table_to_model(), Some(std::array::from_fn(|i| i)));
        // Link masses of the ASAP file sum to 35.115 kg (notes, `g1-and-training.md`).
        assert!((m.total_mass() - 35.115).abs() < 1e-3, "{}", m.total_mass());
        for name in [
            "left_ankle_roll_link",
            "right_ankle_roll_link",
            "left_rubber_hand",
            "right_rubber_hand",
            "head_link",
        ] {
            assert!(m.frame(name).is_some(), "{name}");
        }
    }

    #[test]
    fn zero_pose_geometry() {
        // At q = 0 the hip pitch joint sits at (0, ±0.064452, -0.1027) in the pelvis.
        let m = Model::builtin_g1();
        let poses = m.body_poses(&Isometry3::identity(), &[0.0; 23]);
        let l = poses[1].translation.vector;
        assert!(
            (l - Vector3::new(0.0, 0.064452, -0.1027)).norm() < 1e-12,
            "{l}"
        );
        // The feet are symmetric about the sagittal plane and below the pelvis.
        let lf = poses[6].translation.vector;
        let rf = poses[12].translation.vector;
        assert!(
            (lf.y + rf.y).abs() < 1e-9 && (lf.x - rf.x).abs() < 1e-9 && (lf.z - rf.z).abs() < 1e-9
        );
        assert!(lf.z < -0.6 && lf.z > -0.8, "{lf}");
    }

    #[test]
    fn structure_errors_are_reported() {
        let mut d = RobotDescription::builtin_g1();
        d.joints[3].parent = "nowhere".into();
        let e = Model::from_description(&d).unwrap_err().to_string();
        assert!(e.contains("unknown parent link nowhere"), "{e}");
        let mut d = RobotDescription::builtin_g1();
        d.joints[0].kind = JointKind::Unsupported;
        let e = Model::from_description(&d).unwrap_err().to_string();
        assert!(e.contains("does not support"), "{e}");
    }
}
