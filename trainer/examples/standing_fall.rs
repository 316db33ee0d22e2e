//! Why the standing G1 (default pose, standing gains, no policy) stays up in
//! rapier and tips over in MuJoCo: pelvis height and tilt, the left sole's
//! pitch, and where the whole-body centre of mass is over the sole (its
//! ground projection ahead of the ankle, against the sole's toe edge), every
//! 0.125 s, from each engine's own trajectory and the model's kinematics.
//!
//! `cargo run --release --example standing_fall -- MJCF [SECONDS] [PNG]`
//! (PNG: the sole's pitch and the centre of mass over time, both engines).
use bk_trainer::model::Model;
use bk_trainer::sim::WorldConfig;
use bk_trainer::sim::mujoco::{Trajectory, run_mujoco, run_rapier_with, standing, tilt};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// (sole pitch rad, COM ahead of the ankle m, toe edge ahead of the ankle m) at tick k.
fn over_the_sole(model: &Model, t: &Trajectory, k: usize) -> (f64, f64, f64) {
    let [w, x, y, z] = t.base_quat[k];
    let base = Isometry3::from_parts(
        Translation3::from(Vector3::from(t.base_position[k])),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    );
    let q_table: [f64; bk_shared::NUM_JOINTS] = std::array::from_fn(|j| t.q[k][j]);
    let q = model.q_from_table(&q_table).expect("the G1's joints");
    let poses = model.body_poses(&base, &q);
    let mut com = Vector3::zeros();
    for (b, p) in model.bodies.iter().zip(&poses) {
        com += b.mass.mass * (p * Point3::from(b.mass.com)).coords;
    }
    com /= model.total_mass();
    let foot = model
        .bodies
        .iter()
        .position(|b| b.name == "left_ankle_roll_link")
        .expect("left foot");
    let p = poses[foot];
    let cfg = WorldConfig::default();
    let [hx, _, hz] = cfg.sole_half_extents.map(f64::from);
    let [cx, cy, cz] = cfg.sole_center.map(f64::from);
    let toe = p * Point3::new(cx + hx, cy, cz - hz);
    let ankle = p.translation.vector;
    let forward = p.rotation * Vector3::x();
    let pitch = (-forward.z).atan2((forward.x.powi(2) + forward.y.powi(2)).sqrt());
    (pitch, com.x - ankle.x, toe.x - ankle.x)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(mjcf) = args.get(1) else {
        eprintln!("usage: standing_fall MJCF [SECONDS] [PNG]");
        std::process::exit(2);
    };
    let secs: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2.5);
    let ticks = (secs / 0.005) as usize;
    let model = Model::builtin_g1();
    // rapier with its ground contact at 240 Hz (ours), and softer.
    let hz = [240.0f32, 100.0, 60.0, 30.0];
    let rapier: Vec<Trajectory> = hz
        .iter()
        .map(|&h| {
            let cfg = WorldConfig {
                ground_contact_hz: h,
                ..WorldConfig::default()
            };
            run_rapier_with(&standing(ticks, 0.005), &cfg)
        })
        .collect();
    let ours = &rapier[0];
    let theirs = match run_mujoco(&[standing(ticks, 0.001)], std::path::Path::new(mjcf)) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("MuJoCo: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "standing G1, standing gains; MuJoCo at 1 ms. h: pelvis height (m), tilt (rad), sole pitch (rad, + toe down), COM / toe: ahead of the left ankle (m)"
    );
    println!(
        "  t (s) | rapier h    tilt   sole    COM    toe  | mujoco h    tilt   sole    COM    toe"
    );
    for k in (0..ticks).step_by(25) {
        let row = |t: &Trajectory| {
            let (pitch, com, toe) = over_the_sole(&model, t, k);
            format!(
                "{:.3}  {:6.3} {:6.3} {:6.3} {:6.3}",
                t.base_position[k][2],
                tilt(&t.base_quat[k]),
                pitch,
                com,
                toe
            )
        };
        println!(
            "  {:5.2} | {} | {}",
            (k + 1) as f64 * 0.005,
            row(ours),
            row(&theirs[0])
        );
    }
    println!(
        "\nthe same in rapier with a softer ground contact: sole pitch (rad) / COM ahead of the ankle (m)"
    );
    println!(
        "  t (s) | {}",
        hz.map(|h| format!("{h:>4.0} Hz      ")).join(" | ")
    );
    for k in (0..ticks).step_by(25) {
        let cells: Vec<String> = rapier
            .iter()
            .map(|t| {
                let (pitch, com, _) = over_the_sole(&model, t, k);
                format!("{pitch:6.3} {com:6.3}")
            })
            .collect();
        println!("  {:5.2} | {}", (k + 1) as f64 * 0.005, cells.join(" | "));
    }
    if let Some(png) = args.get(3) {
        use bk_trainer::report::plot::{Figure, Series, Style, write_panels};
        let curve = |t: &Trajectory, which: usize| -> Vec<(f64, f64)> {
            (0..ticks)
                .map(|k| {
                    let (pitch, com, _) = over_the_sole(&model, t, k);
                    ((k + 1) as f64 * 0.005, if which == 0 { pitch } else { com })
                })
                .collect()
        };
        let mut panels = [
            Figure::new(
                "left sole pitch (toe down +)",
                "time (s)",
                "sole pitch (rad)",
            ),
            Figure::new(
                "whole-body centre of mass ahead of the left ankle",
                "time (s)",
                "COM ahead of the ankle (m)",
            )
            .mark(over_the_sole(&model, ours, 0).2, "sole's toe edge"),
        ];
        for (i, panel) in panels.iter_mut().enumerate() {
            *panel = panel.clone().with(Series::new(
                "MuJoCo 4.0.1 (1 ms)",
                curve(&theirs[0], i),
                Style::Line,
                0,
            ));
            for (c, (t, h)) in rapier.iter().zip(hz).enumerate() {
                *panel = panel.clone().with(Series::new(
                    format!("rapier, ground contact {h:.0} Hz"),
                    curve(t, i),
                    Style::Line,
                    c + 1,
                ));
            }
        }
        if let Err(e) = write_panels(
            "The standing G1 under PD alone (standing gains, default pose): where it tips",
            "rapier at 240 / 100 Hz: sole flat, COM turns back inside the toe edge. At 60 / 30 Hz, as in MuJoCo: the sole rolls onto its toe, the robot tips",
            &panels,
            1100,
            380,
            std::path::Path::new(png),
        ) {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
