//! `bk-train crosscheck`: Cross-check the simulated actuators against MuJoCo (python3 with the

use anyhow::{Context, Result};
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train crosscheck`.
#[derive(clap::Args)]
pub struct Args {
    /// The G1's MuJoCo model, its meshes/ beside it (not in this repository:
    /// ASAP's g1_29dof_anneal_23dof.xml from LeCAR-Lab/ASAP, or the G1 of
    /// unitreerobotics/unitree_mujoco).
    #[arg(
        long,
        default_value = "../shared/robots/g1/mjcf/g1_29dof_anneal_23dof.xml"
    )]
    pub mjcf: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "runs/crosscheck")]
    pub out: PathBuf,
}

/// Runs `bk-train crosscheck`.
pub fn run(args: Args, fmt: Format) -> Result<()> {
    let Args { mjcf, out } = args;
    crosscheck(&mjcf, &out, fmt)?;
    Ok(())
}

fn crosscheck(
    mjcf: &std::path::Path,
    out: &std::path::Path,
    fmt: bk_trainer::report::plot::Format,
) -> Result<()> {
    use bk_trainer::sim::mujoco::{cross_check, table, tilt};
    anyhow::ensure!(
        mjcf.is_file(),
        "--mjcf {}: no such file ({})",
        mjcf.display(),
        bk_trainer::sim::mujoco::MJCF_SOURCES
    );
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let checks = cross_check(mjcf)?;
    let text = table(&checks);
    print!("{text}");
    std::fs::write(out.join("table.txt"), &text)?;
    std::fs::write(
        out.join("crosscheck.json"),
        serde_json::to_vec(&checks.iter().map(|c| &c.difference).collect::<Vec<_>>())?,
    )?;
    for (i, c) in checks.iter().enumerate() {
        let dt = c.scenario.tick_dt;
        let series = |f: &dyn Fn(usize) -> f64, n: usize| -> Vec<(f64, f64)> {
            (0..n).map(|k| ((k + 1) as f64 * dt, f(k))).collect()
        };
        let n = c.rapier.q.len().min(c.mujoco.q.len());
        use bk_trainer::report::plot::{Figure, Series, Style};
        let gains = if i < bk_shared::joints::NUM_JOINTS {
            "the joint table's gains"
        } else {
            "the standing gains (the table's cannot hold it up)"
        };
        let caption = format!(
            "explicit PD at {gains}, physics {:.1} ms, ticks {:.1} ms; MuJoCo on {}",
            c.scenario.physics_dt * 1e3,
            dt * 1e3,
            mjcf.file_name()
                .map_or(mjcf, std::path::Path::new)
                .display()
        );
        let (name, fig) = if i < bk_shared::joints::NUM_JOINTS {
            let joint = bk_shared::joints::JOINTS[i].name;
            let target = c.scenario.commands[0].q[i] as f64;
            (
                format!("step-{joint}.{}", fmt.extension()),
                Figure::new(
                    format!("Step response, pelvis pinned: {joint}"),
                    "time (s)",
                    "joint angle (rad)",
                )
                .with(Series::new(
                    "rapier",
                    series(&|k| c.rapier.q[k][i], n),
                    Style::Line,
                    0,
                ))
                .with(Series::new(
                    "MuJoCo",
                    series(&|k| c.mujoco.q[k][i], n),
                    Style::Line,
                    1,
                ))
                .mark(target, "target"),
            )
        } else {
            let (tag, what) = if i == bk_shared::joints::NUM_JOINTS {
                ("one-foot", "standing on one foot")
            } else {
                ("squat", "squat on both feet")
            };
            (
                format!("load-{tag}.{}", fmt.extension()),
                Figure::new(
                    format!("Under load, {what}: pelvis height and tilt"),
                    "time (s)",
                    "height (m) / tilt (rad)",
                )
                .with(Series::new(
                    "rapier height",
                    series(&|k| c.rapier.base_position[k][2], n),
                    Style::Line,
                    0,
                ))
                .with(Series::new(
                    "MuJoCo height",
                    series(&|k| c.mujoco.base_position[k][2], n),
                    Style::Line,
                    1,
                ))
                .with(Series::new(
                    "rapier tilt",
                    series(&|k| tilt(&c.rapier.base_quat[k]), n),
                    Style::Line,
                    2,
                ))
                .with(Series::new(
                    "MuJoCo tilt",
                    series(&|k| tilt(&c.mujoco.base_quat[k]), n),
                    Style::Line,
                    3,
                )),
            )
        };
        fig.caption(caption).write(&out.join(&name))?;
    }
    println!(
        "wrote {}: table.txt, crosscheck.json, step-<joint>.png (joint angle over 0.4 s, rapier and MuJoCo, the target), load-*.png (pelvis height and tilt)",
        out.display()
    );
    Ok(())
}
