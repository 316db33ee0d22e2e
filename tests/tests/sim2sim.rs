//! Sim-to-sim through the runtime's controller (`bk_tools::sim2sim`): the
//! shipped policy in lock-step with our rapier G1 and with MuJoCo's, started
//! from the gantry as `bk-demo` starts it. MuJoCo needs `python3` with the
//! `mujoco` package (CI installs it); skipped with the reason elsewhere.

use bk_shared::joints::NUM_JOINTS;
use bk_tools::sim2sim::{Mujoco, Rapier, Sim2SimReport, run, run_traced, trace_header};
use bk_trainer::ball::calibration::ContactPreset;

fn policy() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/banana_kick.bkp")
}

fn sane(r: &Sim2SimReport, ticks: u64) {
    assert_eq!(r.ticks, ticks);
    // The soft start (1 s) and hold ran on the gantry, then the policy ran.
    assert!(
        r.running_ticks > 0 && r.running_ticks < ticks - 150,
        "{r:?}"
    );
    assert_eq!(r.peak_joint_speed.len(), NUM_JOINTS);
    // A fault is said in words: the one that damped is among the flags.
    assert_eq!(r.faults != 0, r.damped_by.is_some(), "{r:?}");
    if let Some(words) = &r.damped_by {
        let named = bk_shared::ipc::fault::set(r.faults).any(|(n, _)| words.starts_with(n));
        assert!(named && words.contains("limit"), "{words}");
    }
    assert!(r.min_pelvis_height.is_finite() && r.tracking_rms.is_finite());
    // The kick reached the ball in both engines, with one foot or the other.
    assert!(r.first_foot == "right" || r.first_foot == "left", "{r:?}");
    // The hoisted gantry hands the policy the pose it was trained to start
    // from (on the ground the feet bent the ankles by 0.2 rad): only the
    // legs' sag under gravity against the drivers' gains is left.
    assert!(r.hold_gap < 0.1, "hold gap {} rad", r.hold_gap);
}

#[test]
fn the_shipped_kick_runs_through_the_runtime_against_rapier_deterministically() {
    let a = run(&mut Rapier::new(), &policy(), 500).unwrap();
    sane(&a, 500);
    // Lock-step: the same run twice gives the same figures.
    let b = run(&mut Rapier::new(), &policy(), 500).unwrap();
    assert_eq!(a, b);
}

#[test]
fn the_shipped_kick_runs_through_the_runtime_against_mujoco() {
    let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml") else {
        return;
    };
    if !bk_tests::mujoco_available() {
        return;
    }
    let cfg =
        bk_firmware_config::DeploymentConfig::parse(bk_firmware_config::G1_SIM_TOML, "g1-sim.toml")
            .unwrap();
    let mut m = Mujoco::new(&mjcf).unwrap();
    let mut out = Vec::new();
    let path = std::path::Path::new("mujoco.csv");
    let r = run_traced(&mut m, &policy(), 500, &cfg, Some((path, &mut out))).unwrap();
    sane(&r, 500);
    println!("{r}");
    // On the gantry MuJoCo's pelvis hangs where rapier's does: the MJCF's
    // standing height lifted by the hoist (the weld once held it 10 cm lower,
    // at the compiled standing height, the feet just off the ground).
    let text = String::from_utf8(out).unwrap();
    let hoisted = 0.793 + bk_tools::sim::GANTRY_HOIST_M as f64;
    for row in text.lines().take(150) {
        let z: f64 = row.split(',').nth(4).unwrap().parse().unwrap();
        assert!(
            (z - hoisted).abs() < 0.01,
            "pelvis at {z} m on the gantry: {row}"
        );
    }
}

/// Issue 14's bar for the prior, in our engine: through the runtime's own
/// controller and the gantry start, the shipped prior kicks with its right
/// foot, no runtime fault, and stands on its own to the end (6 s: 1 s soft
/// start and hold, then 5 s of policy).
#[test]
fn the_shipped_prior_kicks_and_stays_up_through_the_runtime_against_rapier() {
    let prior = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/prior.bkp");
    let r = run(&mut Rapier::new(), &prior, 1200).unwrap();
    sane(&r, 1200);
    assert_eq!(r.faults, 0, "{r}");
    assert_eq!(r.first_foot, "right", "{r}");
    assert!(r.foot_speed > 3.0, "{r}");
    assert!(r.standing && r.final_pelvis.0 > 0.7, "{r}");
    assert!(r.min_pelvis_height > 0.6, "{r}");
    // the pelvis series behind `--plot`: one sample per tick after the release
    assert_eq!(r.pelvis.len() as u64, r.running_ticks, "{r}");
    assert!(r.pelvis.iter().all(|p| p[1] > 0.6 && p[2] < 0.5));
    let png = std::env::temp_dir().join(format!("bk-sim2sim-{}.png", std::process::id()));
    bk_tools::sim2sim::plot_pelvis(std::slice::from_ref(&r), &prior, &png).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let _ = std::fs::remove_file(&png);
}

/// Issue 14's bar for the prior in the other engine: the same run against
/// MuJoCo (its soft contacts, its integrator, the actuator law at 1 kHz): the
/// prior trained on the planted reference kicks with its right foot, no
/// runtime fault, and stands on its own to the end.
#[test]
fn the_shipped_prior_kicks_and_stays_up_through_the_runtime_against_mujoco() {
    let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml") else {
        return;
    };
    if !bk_tests::mujoco_available() {
        return;
    }
    let prior = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/prior.bkp");
    let r = run(&mut Mujoco::new(&mjcf).unwrap(), &prior, 1200).unwrap();
    sane(&r, 1200);
    println!("{r}");
    assert_eq!(r.faults, 0, "{r}");
    assert_eq!(r.first_foot, "right", "{r}");
    assert!(r.foot_speed > 3.0, "{r}");
    assert!(r.standing && r.final_pelvis.0 > 0.7, "{r}");
    assert!(r.min_pelvis_height > 0.6, "{r}");
}

/// Issue 14's bar for the banana kick, in both engines: through the runtime's
/// own controller and the gantry start, the shipped kick strikes with the
/// right foot, no runtime fault, stands on its own to the end, and its ball
/// bends over the path to 20 m by more than 5° (measured −12.3° in rapier,
/// −7.8° in MuJoCo, whose ball leaves slower: 4.9 m/s against 7.1).
#[test]
fn the_shipped_kick_curves_and_stays_up_through_the_runtime_in_both_engines() {
    let mut plants: Vec<Box<dyn bk_tools::sim2sim::Plant>> = vec![Box::new(Rapier::new())];
    if let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml")
        && bk_tests::mujoco_available()
    {
        plants.push(Box::new(Mujoco::new(&mjcf).unwrap()));
    }
    for mut p in plants {
        let r = run(p.as_mut(), &policy(), 1200).unwrap();
        sane(&r, 1200);
        println!("{r}");
        assert_eq!(r.faults, 0, "{r}");
        assert_eq!(r.first_foot, "right", "{r}");
        assert!(r.standing && r.final_pelvis.0 > 0.7, "{r}");
        assert!(r.min_pelvis_height > 0.6, "{r}");
        assert!(r.heading_change_deg.abs() > 5.0, "{r}");
    }
}

/// `bk-sim2sim --mujoco-sweep`'s settings reach MuJoCo, and the shipped kick's
/// stand is not one setting's luck: it stays up, no fault, in at least five
/// of the seven (measured six: all but the softest contact, 0.03 s, where it
/// faults 2.1 s after the release). A setting MuJoCo does not have is a clear
/// error, not a silent default.
#[test]
fn the_shipped_kick_stays_up_across_mujocos_settings() {
    let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml") else {
        return;
    };
    if !bk_tests::mujoco_available() {
        return;
    }
    let cfg =
        bk_firmware_config::DeploymentConfig::parse(bk_firmware_config::G1_SIM_TOML, "g1-sim.toml")
            .unwrap();
    let runs = bk_tools::sim2sim::mujoco_sweep(&mjcf, ContactPreset::Legacy, &policy(), 1200, &cfg)
        .unwrap();
    assert_eq!(runs.len(), bk_tools::sim2sim::MUJOCO_SWEEP.len());
    for (name, r) in &runs {
        println!("{}", bk_tools::sim2sim::sweep_line(name, r));
    }
    let up: Vec<_> = runs
        .iter()
        .filter(|(_, r)| r.stays_up())
        .map(|(n, _)| n)
        .collect();
    assert!(up.len() >= 5, "stays up only in {up:?}");
    let bad = Mujoco::with_options(
        &mjcf,
        ContactPreset::Legacy,
        Some(r#"{"no_such_field": 1}"#),
    )
    .and_then(|mut m| run(&mut m, &policy(), 10).map(|_| ()));
    assert!(bad.is_err(), "an unknown MuJoCo option was accepted");
}

/// `bk-sim2sim --trace`: one row per tick, as many fields as the header names,
/// and the same report as the untraced run.
#[test]
fn a_traced_run_writes_a_row_per_tick_and_reports_the_same() {
    let cfg =
        bk_firmware_config::DeploymentConfig::parse(bk_firmware_config::G1_SIM_TOML, "g1-sim.toml")
            .unwrap();
    let mut out = Vec::new();
    let path = std::path::Path::new("trace.csv");
    let traced = run_traced(
        &mut Rapier::new(),
        &policy(),
        300,
        &cfg,
        Some((path, &mut out)),
    )
    .unwrap();
    assert_eq!(traced, run(&mut Rapier::new(), &policy(), 300).unwrap());
    let text = String::from_utf8(out).unwrap();
    let header = trace_header();
    let columns = header.split(',').count();
    // tick, time, mode, faults, pelvis z, tilt, velocity (3), pelvis x, y; each
    // foot's position, pitch and roll; then the joints
    assert_eq!(columns, 11 + 2 * 5 + 4 * NUM_JOINTS);
    let col = |name: &str| header.split(',').position(|c| c == name).unwrap();
    let (lz, rz) = (col("left_foot_z_m"), col("right_foot_z_m"));
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 300);
    for (i, row) in rows.iter().enumerate() {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), columns, "row {i}");
        assert_eq!(fields[0], (i + 1).to_string());
        assert!(
            fields[1..].iter().all(|f| f.parse::<f64>().is_ok()),
            "row {i}"
        );
    }
    // the soft start on the gantry, then the policy running (mode 3)
    let modes: Vec<&str> = rows.iter().map(|r| r.split(',').nth(2).unwrap()).collect();
    assert_ne!(modes[0], "3");
    let running = modes.iter().filter(|m| **m == "3").count();
    assert!(running > 0);
    assert_eq!(running as u64, traced.running_ticks, "{traced}");
    // the feet by forward kinematics: hanging on the gantry, on the ground once let go
    let z = |row: &str, c: usize| row.split(',').nth(c).unwrap().parse::<f64>().unwrap();
    assert!(
        z(rows[0], lz) > 0.08 && z(rows[0], rz) > 0.08,
        "{}",
        rows[0]
    );
    let last = rows[rows.len() - 1];
    assert!(z(last, lz) < 0.06 || z(last, rz) < 0.06, "{last}");
}

/// The held-out plant (`bk-sim2sim --held-out`): MuJoCo sets the robot down
/// by its own kinematics, at rest, the ball where the setting and the seed's
/// draw put it relative to the pelvis; on the support sole the left sole is
/// flat; the lowest foot geom (ASAP's spheres hang 5 mm below our box soles)
/// is the draw's drop height above the floor, so the robot lands and stands on
/// the published geometry. A run is deterministic: the same seed, the same
/// report; and the table counts what the runs did.
#[test]
fn the_held_out_set_up_sets_the_robot_down_by_mujocos_kinematics() {
    use bk_tools::sim2sim::Plant;
    use bk_tools::sim2sim::held_out::{Draw, Row, SETTINGS, run_one, table};
    let Some(mjcf) = bk_tests::shared_file("robots/g1/mjcf/g1_29dof_anneal_23dof.xml") else {
        return;
    };
    if !bk_tests::mujoco_available() {
        return;
    }
    let model = bk_trainer::model::Model::builtin_g1();
    let left_foot = model.frame("left_ankle_roll_link").unwrap();
    for name in ["nominal", "on the support sole", "ball 5 cm left"] {
        let s = SETTINGS.iter().find(|s| s.name == name).unwrap();
        let draw = Draw::of(7);
        let mut m = Mujoco::held_out(&mjcf, ContactPreset::Legacy, s, draw.clone()).unwrap();
        m.release([0.3, -0.1]).unwrap();
        let st = m.state();
        assert!(st.dq.iter().chain(&st.base_velocity).all(|v| *v == 0.0));
        let rel = [
            st.ball_position[0] - st.base_position[0],
            st.ball_position[1] - st.base_position[1],
        ];
        for k in 0..2 {
            let want = [0.3, -0.1][k] + s.ball_offset_m[k] + draw.ball_jitter_m[k];
            assert!((rel[k] - want).abs() < 1e-9, "{name}: ball {rel:?}");
        }
        let base = bk_trainer::model::isometry_wxyz(st.base_position, st.base_quat);
        let table: [f64; NUM_JOINTS] = std::array::from_fn(|j| st.q[j]);
        let poses = model.body_poses(&base, &model.q_from_table(&table).unwrap());
        let foot = model.frame_pose(&poses, left_foot);
        let up = foot.rotation * nalgebra::Vector3::z();
        if name == "on the support sole" {
            assert!(up.z > 0.99999, "{name}: left sole tilted {up:?}");
        }
        // The ankle roll link 3 cm above its sole's bottom, the spheres'
        // 5 mm below that, then the drop: 3.5 cm + 1–2 cm, within a mm of
        // the two models' difference.
        let lowest_expected = 0.035 + draw.drop_m;
        if name != "on the support sole" {
            assert!(
                (foot.translation.z - lowest_expected).abs() < 0.002,
                "{name}: left ankle at {:.4} m, expected {lowest_expected:.4}",
                foot.translation.z
            );
        }
        // At rest under the hold, it lands and stands on the spheres.
        let mut hold = bk_shared::ipc::JointCommand::new();
        hold.mode = bk_shared::ipc::CommandMode::DriverPd as u32;
        for j in 0..NUM_JOINTS {
            hold.q[j] = st.q[j] as f32;
            hold.kp[j] = 150.0;
            hold.kd[j] = 4.0;
        }
        for _ in 0..100 {
            m.step(&hold).unwrap();
        }
        let after = m.state();
        assert!(
            after.base_position[2] < st.base_position[2] && after.base_position[2] > 0.6,
            "{name}: pelvis {} → {}",
            st.base_position[2],
            after.base_position[2]
        );
    }
    let cfg =
        bk_firmware_config::DeploymentConfig::parse(bk_firmware_config::G1_SIM_TOML, "g1-sim.toml")
            .unwrap();
    let nominal = &SETTINGS[0];
    let run = |trace: Option<&std::path::Path>| {
        run_one(
            &mjcf,
            ContactPreset::Legacy,
            &policy(),
            700,
            &cfg,
            nominal,
            2,
            trace,
        )
        .unwrap()
    };
    let a = run(None);
    let csv = std::env::temp_dir().join(format!("bk-held-out-{}.csv", std::process::id()));
    let b = run(Some(&csv));
    assert_eq!(a, b, "the same seed, the same run, traced or not");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 701, "a header and a row per tick");
    std::fs::remove_file(&csv).unwrap();
    sane(&a, 700);
    let t = table(&[Row {
        setting: *nominal,
        runs: vec![a.clone()],
    }]);
    let stands = usize::from(a.stays_up());
    assert!(t.contains(&format!("| nominal | {stands}/1 |")), "{t}");
}
