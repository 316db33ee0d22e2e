//! One policy from rest (as on the robot) under each of training's
//! randomisations on its own, then all together: which one it is not robust
//! to; and both with training's exploration noise on the actions (PPO samples
//! them; the runtime runs the mean).
//! `cargo run --release -p bk-trainer --example rest_starts -- POLICY.bkp [CONTEXTS] [ACTION_STD]`
//! (ACTION_STD: the training log's `action_std`, 0.6 if not given).
use bk_trainer::experiment::prior::{evaluate_policy_varied, summary};
use bk_trainer::sim::{Context, Randomisation, Termination};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or("policies/prior.bkp".into());
    let n: usize = match args.next() {
        Some(s) => s.parse()?,
        None => 32,
    };
    let action_std: f32 = match args.next() {
        Some(s) => s.parse()?,
        None => 0.6,
    };
    let bytes = std::fs::read(&path)?;
    let task = bk_trainer::learning::imitation::default_task();
    let bank = Context::bank(n, 1, 0.05);
    let all = Randomisation::default();
    let off = Randomisation::off;
    let cases = [
        ("nominal", off()),
        (
            "latency 0 ms",
            Randomisation {
                action_delay_steps: Some((0, 0)),
                ..off()
            },
        ),
        (
            "latency 5 ms",
            Randomisation {
                action_delay_steps: Some((1, 1)),
                ..off()
            },
        ),
        (
            "latency 20 ms",
            Randomisation {
                action_delay_steps: Some((4, 4)),
                ..off()
            },
        ),
        (
            "observation noise",
            Randomisation {
                observation_noise: all.observation_noise,
                ..off()
            },
        ),
        (
            "friction",
            Randomisation {
                ground_friction: all.ground_friction,
                ..off()
            },
        ),
        (
            "masses, CoM",
            Randomisation {
                link_mass_scale: all.link_mass_scale,
                com_offset: all.com_offset,
                ..off()
            },
        ),
        (
            "gains, strength",
            Randomisation {
                kp_scale: all.kp_scale,
                kd_scale: all.kd_scale,
                motor_strength: all.motor_strength,
                ..off()
            },
        ),
        (
            "pushes",
            Randomisation {
                push: all.push,
                ..off()
            },
        ),
        (
            "start pose",
            Randomisation {
                start_pose_noise: all.start_pose_noise,
                ..off()
            },
        ),
        ("all (training)", all.clone()),
    ];
    let explored = [
        ("nominal, exploration noise", off(), action_std),
        ("all (training), exploration noise", all.clone(), action_std),
    ];
    let cases = cases.into_iter().map(|(n, r)| (n, r, 0.0)).chain(explored);
    for (name, r, std) in cases {
        let episodes = evaluate_policy_varied(&bytes, &task, &bank, 0.0, &r, 7, std)?;
        let falls: Vec<usize> = episodes
            .iter()
            .filter(|e| e.end == Termination::Fall)
            .map(|e| e.steps)
            .collect();
        let when = match (falls.iter().min(), falls.iter().max()) {
            (Some(a), Some(b)) => format!(", falls at policy steps {a}–{b}"),
            _ => String::new(),
        };
        println!(
            "{name}: {}{when}",
            summary(&episodes).lines().next().unwrap_or("")
        );
    }
    Ok(())
}
