//! A robot description: links with their inertia and the joints between them,
//! exactly as a URDF states them (nothing collapsed, nothing derived).
//!
//! Two sources: any URDF through `urdf-rs` ([`RobotDescription::from_urdf_file`]),
//! and the project's built-in G1 ([`RobotDescription::builtin_g1`]), so that a
//! fresh clone needs no outside file. The built-in data is produced from a URDF
//! by [`RobotDescription::to_rust`] (`bk-train model --urdf FILE --emit-rust OUT`).

use std::path::Path;

/// A pose as URDF writes it: translation and fixed-axis roll-pitch-yaw,
/// `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct UrdfPose {
    /// Translation, m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f64; 3],
}

/// Mass properties of a link, in its inertial frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertialDesc {
    /// Inertial frame (centre of mass and principal-axes rotation) in the link frame.
    pub origin: UrdfPose,
    /// Mass, kg.
    pub mass: f64,
    /// Inertia about the centre of mass in the inertial frame:
    /// `[ixx, ixy, ixz, iyy, iyz, izz]`, kg·m².
    pub inertia: [f64; 6],
}

/// One link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkDesc {
    /// Link name.
    pub name: String,
    /// Mass properties; `None` for a massless frame (no `<inertial>` or zero mass).
    pub inertial: Option<InertialDesc>,
}

/// The joint types a kinematic tree here may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Revolute with position limits.
    Revolute,
    /// Revolute without position limits.
    Continuous,
    /// Rigid.
    Fixed,
    /// Six-DoF (only as the root's connection to a `world` link; dropped).
    Floating,
    /// Not supported by the G1 model (prismatic, planar, spherical).
    Unsupported,
}

/// Joint limits (zero where the URDF gives none).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LimitDesc {
    /// Lower position limit, rad.
    pub lower: f64,
    /// Upper position limit, rad.
    pub upper: f64,
    /// Effort limit, N·m.
    pub effort: f64,
    /// Velocity limit, rad/s.
    pub velocity: f64,
}

/// One joint.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDesc {
    /// Joint name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Joint frame in the parent link frame.
    pub origin: UrdfPose,
    /// Axis in the joint frame.
    pub axis: [f64; 3],
    /// Limits.
    pub limit: LimitDesc,
}

/// Links and joints of a robot, in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotDescription {
    /// Robot name.
    pub name: String,
    /// Links, in file order.
    pub links: Vec<LinkDesc>,
    /// Joints, in file order.
    pub joints: Vec<JointDesc>,
}

/// Errors reading a URDF.
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// The file could not be read.
    #[error("cannot read URDF {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The XML is not a valid URDF.
    #[error("{path}: not a valid URDF: {message}")]
    Parse {
        /// File (or `<string>`).
        path: String,
        /// What urdf-rs reported.
        message: String,
    },
}

impl RobotDescription {
    /// Reads a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self, DescriptionError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| DescriptionError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parses URDF text; `origin` names it in errors.
    pub fn from_urdf_str(text: &str, origin: &str) -> Result<Self, DescriptionError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| DescriptionError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        Ok(Self::from_urdf(&robot))
    }

    /// Converts a parsed `urdf-rs` robot.
    pub fn from_urdf(robot: &urdf_rs::Robot) -> Self {
        let links = robot
            .links
            .iter()
            .map(|l| {
                let i = &l.inertial;
                let inertial = (i.mass.value > 0.0).then_some(InertialDesc {
                    origin: UrdfPose {
                        xyz: i.origin.xyz.0,
                        rpy: i.origin.rpy.0,
                    },
                    mass: i.mass.value,
                    inertia: [
                        i.inertia.ixx,
                        i.inertia.ixy,
                        i.inertia.ixz,
                        i.inertia.iyy,
                        i.inertia.iyz,
                        i.inertia.izz,
                    ],
                });
                LinkDesc {
                    name: l.name.clone(),
                    inertial,
                }
            })
            .collect();
        let joints = robot
            .joints
            .iter()
            .map(|j| JointDesc {
                name: j.name.clone(),
                kind: match j.joint_type {
                    urdf_rs::JointType::Revolute => JointKind::Revolute,
                    urdf_rs::JointType::Continuous => JointKind::Continuous,
                    urdf_rs::JointType::Fixed => JointKind::Fixed,
                    urdf_rs::JointType::Floating => JointKind::Floating,
                    _ => JointKind::Unsupported,
                },
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                origin: UrdfPose {
                    xyz: j.origin.xyz.0,
                    rpy: j.origin.rpy.0,
                },
                axis: j.axis.xyz.0,
                limit: LimitDesc {
                    lower: j.limit.lower,
                    upper: j.limit.upper,
                    effort: j.limit.effort,
                    velocity: j.limit.velocity,
                },
            })
            .collect();
        RobotDescription {
            name: robot.name.clone(),
            links,
            joints,
        }
    }

    /// Rust source of this description in the layout of [`super::g1_data`];
    /// `source` is recorded in the header comment.
    pub fn to_rust(&self, source: &str) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let v3 = |v: [f64; 3]| format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2]);
        let pose = |p: &UrdfPose| format!("[{}, {}]", v3(p.xyz), v3(p.rpy));
        let _ = writeln!(
            s,
            "//! Built-in robot description, generated by `bk-train model --urdf {source} --emit-rust`.\n\
             //! Do not edit: regenerate, and the test `builtin_matches_urdf` checks it.\n\
             //! Data derived from LeCAR-Lab/ASAP's `g1_29dof_anneal_23dof.urdf` (MIT licence,\n\
             //! Copyright (c) 2025 ASAP Team; licence text in `THIRD_PARTY.md`).\n\n\
             // The URDF's numbers as written (0.5236 is its value, not π/6).\n\
             #![allow(clippy::approx_constant)]\n"
        );
        let _ = writeln!(s, "use super::description::JointKind::{{self, *}};\n");
        let _ = writeln!(
            s,
            "/// Robot name.\npub const NAME: &str = {:?};\n",
            self.name
        );
        let _ = writeln!(
            s,
            "/// Mass properties: inertial frame `[xyz, rpy]`, mass, `[ixx, ixy, ixz, iyy, iyz, izz]`.\n\
             pub type Inertial = ([[f64; 3]; 2], f64, [f64; 6]);\n"
        );
        let _ = writeln!(
            s,
            "/// Links, in file order.\n#[rustfmt::skip]\npub const LINKS: &[(&str, Option<Inertial>)] = &["
        );
        for l in &self.links {
            match &l.inertial {
                Some(i) => {
                    let _ = writeln!(
                        s,
                        "    ({:?}, Some(({}, {:?}, [{:?}, {:?}, {:?}, {:?}, {:?}, {:?}]))),",
                        l.name,
                        pose(&i.origin),
                        i.mass,
                        i.inertia[0],
                        i.inertia[1],
                        i.inertia[2],
                        i.inertia[3],
                        i.inertia[4],
                        i.inertia[5]
                    );
                }
                None => {
                    let _ = writeln!(s, "    ({:?}, None),", l.name);
                }
            }
        }
        let _ = writeln!(s, "];\n");
        let _ = writeln!(
            s,
            "/// One joint: name, type, parent, child, origin `[xyz, rpy]`, axis, `[lower, upper, effort, velocity]`.\n\
             pub type Joint = (&'static str, JointKind, &'static str, &'static str, [[f64; 3]; 2], [f64; 3], [f64; 4]);\n"
        );
        let _ = writeln!(
            s,
            "/// Joints, in file order.\n#[rustfmt::skip]\npub const JOINTS: &[Joint] = &["
        );
        for j in &self.joints {
            let _ = writeln!(
                s,
                "    ({:?}, {:?}, {:?}, {:?}, {}, {}, [{:?}, {:?}, {:?}, {:?}]),",
                j.name,
                j.kind,
                j.parent,
                j.child,
                pose(&j.origin),
                v3(j.axis),
                j.limit.lower,
                j.limit.upper,
                j.limit.effort,
                j.limit.velocity
            );
        }
        let _ = writeln!(s, "];");
        s
    }
}
