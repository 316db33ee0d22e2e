//! A movable joint of the model's tree.

use nalgebra::{Isometry3, Unit, Vector3};

/// A movable joint connecting a body to its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Joint frame in the parent body's frame (fixed links in between folded in).
    pub origin: Isometry3<f64>,
    /// Rotation axis, joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Limits (position limits ±∞ for a continuous joint).
    pub limit: super::description::LimitDesc,
}
