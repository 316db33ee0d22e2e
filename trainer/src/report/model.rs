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

/// The best tangential foot speed and sidespin some policies reached, to
/// draw beside the envelope ([`reach_figure`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Reached {
    /// Where they come from (a responses file).
    pub source: String,
    /// The largest tangential foot speed of any one kick, m/s.
    pub best_v_tan: f64,
    /// The largest mean tangential foot speed of one seed's kicks, m/s.
    pub best_mean_v_tan: f64,
    /// The largest sidespin of any one kick, rad/s.
    pub best_spin: f64,
}

impl Reached {
    /// The figures of a responses table (right-foot kicks only).
    pub fn of(table: &crate::evaluation::responses::ResponseTable) -> Reached {
        use std::collections::BTreeMap;
        let right = || table.rows.iter().filter(|r| r.response.correct_foot);
        let mut by_seed: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
        for r in right() {
            let e = by_seed.entry(r.seed).or_default();
            e.0 += r.response.v_tan;
            e.1 += 1;
        }
        Reached {
            source: table.path.clone(),
            best_v_tan: right().map(|r| r.response.v_tan).fold(0.0, f64::max),
            best_mean_v_tan: by_seed
                .values()
                .map(|(s, n)| s / *n as f64)
                .fold(0.0, f64::max),
            best_spin: right().map(|r| r.response.spin).fold(0.0, f64::max),
        }
    }
}

/// The kicking foot's speed envelope (`bk-train model --reach`): over the
/// kick window (`frames`, [`crate::sim::KickTask::strike_reach`]), the largest instep speed along the kick direction the
/// joints' velocity limits allow (the pelvis still) beside
/// the reference's own instep speed; and at the strike frame, the envelope
/// over every horizontal direction. The paper's tangential-speed target
/// (`tab:exp-config`: v̄ = 7 m/s) and the best tangential speed any policy in
/// `reached` produced are marked; and the full-torque `swing`
/// ([`crate::sim::swing`]), the torque–speed side of the envelope.
pub fn reach_figure(
    task: &crate::sim::KickTask,
    frames: &[crate::sim::env::ReachFrame],
    swing: &crate::sim::swing::Swing,
    reached: &[Reached],
    path: &std::path::Path,
) -> Result<(), crate::report::plot::PlotError> {
    use crate::report::plot::{Figure, Series, Style, write_panels};
    let t = |k: usize| (k as f64 - task.strike_frame as f64) / task.motion.rate_hz;
    let series = |f: &dyn Fn(&crate::sim::env::ReachFrame) -> f64| -> Vec<(f64, f64)> {
        frames.iter().map(|r| (t(r.frame), f(r))).collect()
    };
    let best = reached.iter().map(|r| r.best_v_tan).fold(0.0, f64::max);
    let mut over_time = Figure::new(
        "Instep speed along the kick direction over the kick window",
        "time from the reference's strike, s",
        "speed, m/s",
    )
    .with(Series::new(
        "largest the joints' velocity limits allow (pelvis still)",
        series(&|r| r.max_speed),
        Style::Line,
        0,
    ))
    .with(Series::new(
        "the reference's instep speed",
        series(&|r| r.reference_speed),
        Style::LineDots,
        2,
    ))
    .mark(7.0, "paper's tangential target v̄ = 7 m/s");
    if best > 0.0 {
        over_time = over_time.mark(
            best,
            format!("best tangential speed of any kick of ours: {best:.2} m/s"),
        );
    }
    let mut around = task.strike_envelope(72);
    around.sort_by(|a, b| a.0.total_cmp(&b.0));
    let around = Figure::new(
        "At the strike frame: the largest instep speed in each horizontal direction (pelvis still)",
        "direction from the kick direction, degrees (positive: to the left)",
        "speed, m/s",
    )
    .with(Series::new("velocity-limit bound", around, Style::Line, 0))
    .mark(7.0, "v̄ = 7 m/s");
    let r = task.ball.ball.radius;
    let mut swung = Figure::new(
        format!(
            "Full-torque swing of the kicking leg from the backswing (frame {}), pelvis pinned",
            swing.start_frame
        ),
        "instep's distance to the ball's back along the kick direction, m",
        "speed, m/s",
    )
    .with(Series::new(
        "instep speed along the kick direction",
        swing.samples.iter().map(|s| (s.s + r, s.along)).collect(),
        Style::Line,
        0,
    ))
    .with(Series::new(
        "instep speed",
        swing.samples.iter().map(|s| (s.s + r, s.speed)).collect(),
        Style::Line,
        1,
    ))
    .mark(7.0, "v̄ = 7 m/s");
    if let Some(v) = swing.at_ball {
        swung = swung.mark(v, format!("at the ball: {v:.2} m/s"));
    }
    let sources: Vec<String> = reached
        .iter()
        .map(|r| {
            format!(
                "{}: best kick v_tan {:.2} m/s (best seed mean {:.2}), sidespin {:.1} rad/s",
                crate::report::plot::shown(std::path::Path::new(&r.source)),
                r.best_v_tan,
                r.best_mean_v_tan,
                r.best_spin
            )
        })
        .collect();
    let mut caption = String::from(
        "Every joint at most at its URDF velocity limit, in the direction that helps (an upper bound: torque limits and the swing's acceleration not counted); reference kick_level2, feet planted",
    );
    for s in sources.iter().take(6) {
        caption.push('\n');
        caption.push_str(s);
    }
    write_panels(
        "The G1 right foot's speed envelope over the strike",
        &caption,
        &[over_time, around, swung],
        1000,
        340,
        path,
    )
}
