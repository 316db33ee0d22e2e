//! The text `bk-train model` prints: the G1 model, the joint table, the
//! observation and action layouts and their hash.

use crate::model::Model;
use bk_shared::action::{ACTION_DIM, DEFAULT_ACTION_SCALE};
use bk_shared::observation::{OBS_DIM, SEGMENTS};
use bk_shared::{JOINTS, LAYOUT_HASH};
use std::fmt::Write;

/// A human-readable report of `model` and the shared layouts.
pub fn model_report(model: &Model) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "robot {}: {} bodies, {} movable joints, {} frames, total mass {:.3} kg",
        model.name,
        model.bodies.len(),
        model.dof(),
        model.frames.len(),
        model.total_mass()
    );
    let _ = writeln!(s, "\nbodies (fixed links merged):");
    let _ = writeln!(
        s,
        "  {:>2}  {:<28} {:<28} {:>8}  com [m]",
        "#", "body", "parent", "mass kg"
    );
    for (i, b) in model.bodies.iter().enumerate() {
        let parent = b
            .parent
            .map_or("-".to_string(), |p| model.bodies[p].name.clone());
        let c = b.mass.com;
        let _ = writeln!(
            s,
            "  {i:>2}  {:<28} {:<28} {:>8.4}  ({:+.4}, {:+.4}, {:+.4})",
            b.name, parent, b.mass.mass, c.x, c.y, c.z
        );
    }
    let _ = writeln!(s, "\njoint table (shared crate):");
    let _ = writeln!(
        s,
        "  {:>2}  {:<27} {:>4} {:>9} {:>9} {:>6} {:>6} {:>6} {:>6} {:>5}",
        "#", "joint", "axis", "lower", "upper", "vel", "effort", "q0", "kp", "kd"
    );
    for (i, j) in JOINTS.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {i:>2}  {:<27} {:>4} {:>9.4} {:>9.4} {:>6.1} {:>6.1} {:>6.2} {:>6.1} {:>5.2}",
            j.name,
            format!("{:?}", j.axis),
            j.lower,
            j.upper,
            j.velocity_limit,
            j.effort_limit,
            j.default_angle,
            j.kp,
            j.kd
        );
    }
    let _ = writeln!(s, "\nobservation (eq:obs-action), {OBS_DIM} values:");
    for seg in &SEGMENTS {
        let _ = writeln!(
            s,
            "  {:<18} [{:>3}..{:>3})  {:>2} values  scale {}",
            seg.name,
            seg.range.start,
            seg.range.end,
            seg.range.len(),
            seg.scale
        );
    }
    let _ = writeln!(
        s,
        "\naction: {ACTION_DIM} joint-target offsets, q* = origin + scale * a (default scale {DEFAULT_ACTION_SCALE} rad, origin stored per policy)"
    );
    let _ = writeln!(
        s,
        "layout hash: {LAYOUT_HASH:#018x}  (policy format version {})",
        bk_shared::policy::FORMAT_VERSION
    );
    s
}

/// The same content as JSON.
pub fn model_json(model: &Model) -> serde_json::Value {
    let bodies: Vec<_> = model
        .bodies
        .iter()
        .map(|b| {
            serde_json::json!({
                "name": b.name,
                "parent": b.parent,
                "joint": b.joint.as_ref().map(|j| j.name.clone()),
                "mass": b.mass.mass,
                "com": [b.mass.com.x, b.mass.com.y, b.mass.com.z],
            })
        })
        .collect();
    let segments: Vec<_> = SEGMENTS
        .iter()
        .map(|s| serde_json::json!({"name": s.name, "start": s.range.start, "end": s.range.end, "scale": s.scale}))
        .collect();
    serde_json::json!({
        "robot": model.name,
        "total_mass": model.total_mass(),
        "bodies": bodies,
        "joints": JOINTS.to_vec(),
        "observation": {"dim": OBS_DIM, "segments": segments},
        "action": {"dim": ACTION_DIM, "default_scale": DEFAULT_ACTION_SCALE},
        "layout_hash": format!("{LAYOUT_HASH:#018x}"),
        "policy_format_version": bk_shared::policy::FORMAT_VERSION,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_names_every_joint_and_the_hash() {
        let m = Model::builtin_g1();
        let r = model_report(&m);
        for j in &JOINTS {
            assert!(r.contains(j.name), "{}", j.name);
        }
        assert!(r.contains(&format!("{LAYOUT_HASH:#018x}")));
        assert!(r.contains("105 values"));
        let j = model_json(&m);
        assert_eq!(j["observation"]["dim"], 105);
        assert_eq!(j["joints"].as_array().unwrap().len(), 23);
        assert_eq!(j["bodies"].as_array().unwrap().len(), 24);
    }
}
