//! The same policy from rest two ways: the runtime's controller with bk-sim's
//! gantry (soft start, hold, release, as `bk-sim2sim` runs it) and the
//! training environment's rest start (`bk-train play --at-rest`, nominal
//! robot, ball offset 0). Prints, per policy step after the release, the pelvis
//! height and tilt of each and the largest joint-angle gap between them:
//! `cargo run --release --example release_vs_training -- POLICY.bkp`.
use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML};
use bk_runtime::controller::{Controller, ControllerConfig, TickInputs};
use bk_runtime::policy::FrozenPolicy;
use bk_shared::action::ACTION_DIM;
use bk_shared::ipc::RuntimeMode;
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_shared::mlp::{forward, normalize, scratch_len};
use bk_shared::observation::OBS_DIM;
use bk_tools::sim2sim::{Plant, Rapier, ball_state, low_state};
use bk_trainer::sim::{Context, KickEnv};

/// The angle between the pelvis's z axis and the vertical, rad.
fn tilt(q: [f64; 4]) -> f64 {
    bk_trainer::sim::mujoco::tilt(&q)
}

fn main() -> anyhow::Result<()> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or("policies/prior.bkp".into());
    let bytes = std::fs::read(&path)?;
    // Deployed path.
    let cfg = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml")?;
    let mut c = Controller::new(
        ControllerConfig::from_deployment(&cfg),
        FrozenPolicy::load(&path)?,
    );
    let mut plant = Rapier::new();
    let mut deployed = Vec::new();
    let mut released = false;
    let mut first_fault = None;
    for tick in 1..=1400u64 {
        let s = plant.state();
        let now = tick * 5_000_000;
        let (cmd, st) = c.tick(&TickInputs {
            now_ns: now,
            low_state: Some(low_state(&s, tick, now)),
            ball_state: Some(ball_state(&s, tick, now)),
            operator: None,
            many_sources: 0,
        });
        let cmd = *cmd;
        let (mode, flags) = (st.mode, st.fault_flags);
        if !released && mode == RuntimeMode::Running as u32 {
            plant.release([0.0, 0.0])?;
            released = true;
            let hold = c.hold_pose();
            let gaps: Vec<String> = (0..NUM_JOINTS)
                .filter(|&j| (s.q[j] - hold[j] as f64).abs() > 0.02)
                .map(|j| format!("{} {:+.3}", JOINTS[j].name, s.q[j] - hold[j] as f64))
                .collect();
            println!("release at tick {tick}: q - hold_pose over 0.02 rad: {gaps:?}");
        }
        plant.step(&cmd)?;
        if released {
            deployed.push(plant.state());
        }
        if flags != 0 && released && first_fault.is_none() {
            first_fault = Some((deployed.len(), flags));
        }
    }
    println!("deployed: first fault {first_fault:?} (ticks after release, flags)");
    // Training path.
    let task = bk_trainer::learning::imitation::default_task();
    let view = bk_shared::policy::PolicyView::parse(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let widths = view.widths().to_vec();
    let mut params = vec![0.0; view.params.len()];
    let mut mean = vec![0.0; OBS_DIM];
    let mut std = vec![0.0; OBS_DIM];
    view.params
        .copy_to(&mut params)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    view.obs_mean
        .copy_to(&mut mean)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    view.obs_std
        .copy_to(&mut std)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut env = KickEnv::reset_with(
        task.clone(),
        Context {
            ball_offset: [0.0, 0.0],
        },
        0.0,
    );
    let mut scratch = vec![0.0; scratch_len(&widths)];
    let mut norm = vec![0.0; OBS_DIM];
    println!("step   t     deployed h, tilt     training h, tilt    max |q gap| (joint)");
    for k in 0..220usize {
        let o = env.observation();
        normalize(&o, &mean, &std, &mut norm);
        let mut a = [0.0f32; ACTION_DIM];
        forward(
            &widths,
            view.activation,
            &params,
            &norm,
            &mut scratch,
            &mut a,
        )
        .ok();
        let end = env.step(&a);
        let b = env.world.base_pose();
        let th = {
            let r = b.rotation;
            tilt([r.w as f64, r.x as f64, r.y as f64, r.z as f64])
        };
        let q = env.world.joint_positions();
        let d = deployed.get(4 * k + 3);
        if k % 5 == 0 || end.is_some() {
            match d {
                Some(d) => {
                    let (j, g) = (0..NUM_JOINTS)
                        .map(|j| (j, (d.q[j] - q[j] as f64).abs()))
                        .fold((0, 0.0), |m, x| if x.1 > m.1 { x } else { m });
                    println!(
                        "{k:4} {:5.2}   {:6.3} {:6.3}      {:6.3} {:6.3}      {:.3} ({})",
                        k as f64 * 0.02,
                        d.base_position[2],
                        tilt(d.base_quat),
                        b.translation.z,
                        th,
                        g,
                        JOINTS[j].name
                    );
                }
                None => println!("{k:4} training h {:.3} tilt {th:.3}", b.translation.z),
            }
        }
        if let Some(t) = end {
            println!("training episode ends at step {k}: {t:?}");
            break;
        }
    }
    Ok(())
}
