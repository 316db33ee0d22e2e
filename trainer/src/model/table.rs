//! Comparison of a model's movable joints with the shared G1 joint table
//! ([`bk_shared::JOINTS`]): names, order, axes and URDF-given limits.
//!
//! A model is only used as the G1 when this finds nothing; otherwise every
//! difference is reported, so a differently structured robot (such as Unitree's
//! own 23-DoF G1, with one waist joint and a wrist roll per arm) is never
//! mis-mapped silently.

use super::joint::Joint;
use bk_shared::joints::{Axis, JOINTS, joint_index};
use std::fmt;

/// Relative tolerance for limits (the table stores `f32`).
const LIMIT_TOL: f64 = 1e-6;

/// One way a model's joints differ from the table.
#[derive(Clone, Debug, PartialEq)]
pub enum JointDifference {
    /// A table joint the model does not have (as a movable joint).
    Missing {
        /// Joint name.
        name: String,
        /// Its index in the table.
        table_index: usize,
    },
    /// A movable joint of the model that is not in the table.
    Extra {
        /// Joint name.
        name: String,
        /// Its position among the model's movable joints.
        model_index: usize,
    },
    /// A joint at another position than in the table.
    Order {
        /// Joint name.
        name: String,
        /// Its position among the model's movable joints.
        model_index: usize,
        /// Its index in the table.
        table_index: usize,
    },
    /// A joint rotating about another axis.
    Axis {
        /// Joint name.
        name: String,
        /// Axis in the model.
        model: [f64; 3],
        /// Axis in the table.
        table: Axis,
    },
    /// A limit that differs.
    Limit {
        /// Joint name.
        name: String,
        /// `lower`, `upper`, `effort` or `velocity`.
        field: &'static str,
        /// Value in the model.
        model: f64,
        /// Value in the table.
        table: f64,
    },
}

impl fmt::Display for JointDifference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JointDifference::Missing { name, table_index } => {
                write!(f, "{name} (table index {table_index}) is missing")
            }
            JointDifference::Extra { name, model_index } => {
                write!(
                    f,
                    "{name} (movable joint {model_index}) is not in the table"
                )
            }
            JointDifference::Order {
                name,
                model_index,
                table_index,
            } => write!(
                f,
                "{name} is movable joint {model_index}, the table has it at index {table_index}"
            ),
            JointDifference::Axis { name, model, table } => {
                write!(f, "{name} turns about {model:?}, the table says {table:?}")
            }
            JointDifference::Limit {
                name,
                field,
                model,
                table,
            } => write!(f, "{name} {field} limit is {model}, the table has {table}"),
        }
    }
}

fn axis_matches(v: &[f64; 3], a: Axis) -> bool {
    let u = a.unit();
    (0..3).all(|i| (v[i] - u[i] as f64).abs() < 1e-9)
}

/// Every difference between the model's movable joints and the table; empty if
/// the model is the table's G1.
pub fn compare<'a>(joints: impl IntoIterator<Item = &'a Joint>) -> Vec<JointDifference> {
    let mut out = Vec::new();
    let joints: Vec<_> = joints.into_iter().collect();
    for (t, spec) in JOINTS.iter().enumerate() {
        if !joints.iter().any(|j| j.name == spec.name) {
            out.push(JointDifference::Missing {
                name: spec.name.to_string(),
                table_index: t,
            });
        }
    }
    for (m, j) in joints.iter().enumerate() {
        let Some(t) = joint_index(&j.name) else {
            out.push(JointDifference::Extra {
                name: j.name.clone(),
                model_index: m,
            });
            continue;
        };
        let spec = &JOINTS[t];
        if m != t {
            out.push(JointDifference::Order {
                name: j.name.clone(),
                model_index: m,
                table_index: t,
            });
        }
        let axis: [f64; 3] = j.axis.into_inner().into();
        if !axis_matches(&axis, spec.axis) {
            out.push(JointDifference::Axis {
                name: j.name.clone(),
                model: axis,
                table: spec.axis,
            });
        }
        let fields = [
            ("lower", j.limit.lower, spec.lower),
            ("upper", j.limit.upper, spec.upper),
            ("effort", j.limit.effort, spec.effort_limit),
            ("velocity", j.limit.velocity, spec.velocity_limit),
        ];
        for (field, model_v, table_v) in fields {
            let table_v = table_v as f64;
            if (model_v - table_v).abs() > LIMIT_TOL * table_v.abs().max(1.0) {
                out.push(JointDifference::Limit {
                    name: j.name.clone(),
                    field,
                    model: model_v,
                    table: table_v,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Model, RobotDescription};

    #[test]
    fn builtin_has_no_differences() {
        let m = Model::from_description(&RobotDescription::builtin_g1()).unwrap();
        assert_eq!(compare(m.joints()), vec![]);
    }

    #[test]
    fn edits_are_each_reported() {
        let mut d = RobotDescription::builtin_g1();
        let knee = d
            .joints
            .iter_mut()
            .find(|j| j.name == "left_knee_joint")
            .unwrap();
        knee.limit.effort = 120.0;
        knee.axis = [1.0, 0.0, 0.0];
        let m = Model::from_description(&d).unwrap();
        let diffs = compare(m.joints());
        assert_eq!(
            diffs,
            vec![
                JointDifference::Axis {
                    name: "left_knee_joint".into(),
                    model: [1.0, 0.0, 0.0],
                    table: Axis::Y
                },
                JointDifference::Limit {
                    name: "left_knee_joint".into(),
                    field: "effort",
                    model: 120.0,
                    table: 139.0
                },
            ]
        );
        let e = Model::g1_from_description(&d).unwrap_err().to_string();
        assert!(
            e.contains("left_knee_joint effort limit is 120, the table has 139"),
            "{e}"
        );
    }
}
