//! `bk-train` as a user runs it.

use std::process::Command;

fn bk_train(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bk-train"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("bk-train runs")
}

/// Runs bk-train, asserts it succeeded (showing its stderr otherwise) and
/// returns its stdout.
fn succeeds(args: &[&str]) -> String {
    let out = bk_train(args);
    assert!(
        out.status.success(),
        "bk-train {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

#[test]
fn model_prints_the_model_layout_and_hash() {
    let out = bk_train(&["model"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("robot g1_29dof: 24 bodies, 23 movable joints"),
        "{text}"
    );
    assert!(
        text.contains(&format!("layout hash: {:#018x}", bk_shared::LAYOUT_HASH)),
        "{text}"
    );
    assert!(
        text.contains("observation (eq:obs-action), 105 values"),
        "{text}"
    );
}

#[test]
fn model_reach_draws_the_foot_speed_envelope() {
    let dir = std::env::temp_dir().join(format!("bk-train-reach-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fig = dir.join("reach.png");
    let responses = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../docs/grid-paper/responses-direct-eval.csv.gz");
    let text = succeeds(&[
        "model",
        "--reach",
        fig.to_str().unwrap(),
        "--responses",
        responses.to_str().unwrap(),
    ]);
    assert!(text.starts_with("frame  t_s"), "{text}");
    // one row per frame of the window, the strike among them at t = 0
    assert!(text.lines().any(|l| l.contains("+0.00")), "{text}");
    // the grid's best kick, read from the compressed file
    assert!(text.contains("best kick v_tan 3.74 m/s"), "{text}");
    assert!(text.contains("full-torque swing from frame"), "{text}");
    assert!(text.contains("m/s at the ball"), "{text}");
    assert_eq!(&std::fs::read(&fig).unwrap()[1..4], b"PNG");
    // a responses file that is not there: named, and nothing drawn
    let absent = dir.join("absent.csv");
    let out = bk_train(&[
        "model",
        "--reach",
        dir.join("other.png").to_str().unwrap(),
        "--responses",
        absent.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("absent.csv"));
    assert!(!dir.join("other.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn model_json_is_valid_json() {
    let out = bk_train(&["model", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["observation"]["dim"], 105);
    assert_eq!(v["action"]["dim"], 23);
    assert_eq!(v["joints"][3]["name"], "left_knee_joint");
}

#[test]
fn help_lists_the_subcommands() {
    let out = bk_train(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("model"), "{text}");
    let out = bk_train(&["model", "--help"]);
    assert!(String::from_utf8(out.stdout).unwrap().contains("--urdf"));
}

#[test]
fn a_foreign_urdf_fails_with_every_difference() {
    let dir = std::env::temp_dir().join(format!("bk-train-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="arm">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="left_knee_joint" type="revolute">
    <origin xyz="0 0 0.2"/><parent link="base"/><child link="upper"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/>
  </joint>
</robot>"#,
    )
    .unwrap();
    let out = bk_train(&["model", "--urdf", urdf.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("arm: the joints differ from the G1 joint table"),
        "{err}"
    );
    assert!(
        err.contains("left_hip_pitch_joint (table index 0) is missing"),
        "{err}"
    );
    assert!(
        err.contains("left_knee_joint is movable joint 0, the table has it at index 3"),
        "{err}"
    );
    assert!(
        err.contains("left_knee_joint turns about [1.0, 0.0, 0.0], the table says Y"),
        "{err}"
    );
    assert!(
        err.contains("left_knee_joint effort limit is 10, the table has 139"),
        "{err}"
    );

    let out = bk_train(&["model", "--urdf", dir.join("absent.urdf").to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("cannot read URDF") && err.contains("absent.urdf"),
        "{err}"
    );

    std::fs::write(dir.join("broken.urdf"), "<robot name=\"x\"><link name=").unwrap();
    let out = bk_train(&["model", "--urdf", dir.join("broken.urdf").to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("broken.urdf: not a valid URDF"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

use bk_trainer::evaluation::responses::ResponseTable;
use bk_trainer::rise::Response;

#[allow(clippy::too_many_arguments)]
fn row(
    seed: u64,
    context: u64,
    e: f64,
    t: f64,
    w: f64,
    v: f64,
    a: f64,
    ok: u8,
) -> (u64, u64, Response) {
    let response = Response::new(e, t, w, v, a, ok == 1);
    (seed, context, response)
}

fn responses_csv(rows: &[(u64, u64, Response)]) -> String {
    ResponseTable::to_csv(rows)
}

#[test]
fn score_prints_table_ii_columns_and_json() {
    let dir = std::env::temp_dir().join(format!("bk-train-score-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a = dir.join("rise.csv");
    let b = dir.join("direct.csv");
    // Two seeds × two contexts; RISE hits every target on three of four rows.
    std::fs::write(
        &a,
        responses_csv(&[
            row(0, 0, 0.02, 8.0, 12.0, 8.7, 0.95, 1),
            row(0, 1, 0.03, 8.5, 11.0, 8.9, 0.92, 1),
            row(1, 0, 0.02, 7.5, 12.5, 8.6, 0.91, 1),
            row(1, 1, 0.09, 6.0, 4.0, 9.0, 0.80, 0),
        ]),
    )
    .unwrap();
    // The comparator lists the same rows in another order.
    std::fs::write(
        &b,
        responses_csv(&[
            row(1, 1, 0.15, 5.0, 0.0, 8.3, 0.85, 1),
            row(0, 0, 0.16, 5.0, 0.0, 8.3, 0.84, 1),
            row(0, 1, 0.15, 4.9, 0.0, 8.2, 0.85, 1),
            row(1, 0, 0.17, 5.1, 0.0, 8.3, 0.86, 1),
        ]),
    )
    .unwrap();
    let out = bk_train(&["score", "--responses", a.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "n",
        "score",
        "score_ci_low",
        "score_ci_high",
        "gap",
        "coverage_pct",
        "cvar10",
        "regret",
        "correct_foot_pct",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert!(v.get("win_pct").is_none());
    assert_eq!(v["n"], 4);
    assert_eq!(v["coverage_pct"], 75.0);
    assert_eq!(v["correct_foot_pct"], 75.0);
    let score = v["score"].as_f64().unwrap();
    assert!((v["gap"].as_f64().unwrap() - (1525.0 - score)).abs() < 1e-9);

    let out = bk_train(&[
        "score",
        "--responses",
        a.to_str().unwrap(),
        "--against",
        b.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["win_pct"], 100.0);

    let out = bk_train(&[
        "score",
        "--responses",
        a.to_str().unwrap(),
        "--against",
        b.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("Score [95% CI]") && text.contains("Coverage (%)") && text.contains("CVaR10"),
        "{text}"
    );
    assert!(text.contains("rise") && text.contains("direct"), "{text}");
    assert!(
        text.contains("rise beats direct on 100.00% of matched contexts"),
        "{text}"
    );

    // The same seed gives the same bytes.
    let one = bk_train(&[
        "score",
        "--responses",
        a.to_str().unwrap(),
        "--json",
        "--seed",
        "7",
    ]);
    let two = bk_train(&[
        "score",
        "--responses",
        a.to_str().unwrap(),
        "--json",
        "--seed",
        "7",
    ]);
    assert_eq!(one.stdout, two.stdout);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn score_refuses_bad_csv_with_line_and_reason() {
    let dir = std::env::temp_dir().join(format!("bk-train-score-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |name: &str, text: &str, extra: &[&str]| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let mut args = vec!["score", "--responses", p.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = bk_train(&args);
        assert!(!out.status.success(), "{name} should fail");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(!err.contains("panicked"), "{err}");
        err
    };
    let good = responses_csv(&[row(0, 0, 0.02, 8.0, 12.0, 8.7, 0.95, 1)]);
    let e = run(
        "missing.csv",
        "seed,context,e_patch_m,v_tan_mps,spin_radps,v_ball_mps,alignment\n0,0,1,1,1,1,1\n",
        &[],
    );
    assert!(e.contains("missing.csv:1: header must be exactly"), "{e}");
    let e = run("nan.csv", &format!("{good}0,1,0.02,nan,1,1,1,1,1\n"), &[]);
    assert!(
        e.contains("nan.csv:3: v_tan_mps = nan is not finite"),
        "{e}"
    );
    let e = run("text.csv", &format!("{good}0,1,0.02,fast,1,1,1,1,1\n"), &[]);
    assert!(
        e.contains("text.csv:3: v_tan_mps = \"fast\" is not a number"),
        "{e}"
    );
    let e = run("empty.csv", "", &[]);
    assert!(e.contains("empty.csv:1: empty file"), "{e}");
    let other = dir.join("other.csv");
    std::fs::write(
        &other,
        responses_csv(&[row(0, 5, 0.02, 8.0, 12.0, 8.7, 0.95, 1)]),
    )
    .unwrap();
    let e = run("a.csv", &good, &["--against", other.to_str().unwrap()]);
    assert!(
        e.contains("a.csv:2: seed 0, context 0 has no match in"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn flight_json_has_the_documented_keys_and_curves_left_for_positive_z_spin() {
    let out = bk_train(&[
        "flight",
        "--speed",
        "12",
        "--elevation-deg",
        "15",
        "--spin",
        "0,0,11.55",
        "--distance",
        "5",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "mass_kg",
        "radius_m",
        "rho",
        "cd",
        "cl",
        "dt_s",
        "bow_m",
        "heading_change_deg",
        "lateral_m",
        "flight_time_s",
        "samples",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["mass_kg"], 0.43);
    assert!(v["lateral_m"].as_f64().unwrap() > 0.0);
    assert!(v["heading_change_deg"].as_f64().unwrap() > 0.0);
    let samples = v["samples"].as_array().unwrap();
    assert!(samples.len() > 10);
    assert_eq!(samples[0].as_array().unwrap().len(), 4);
    let last = samples.last().unwrap().as_array().unwrap();
    assert!(
        (last[1].as_f64().unwrap() - 5.0).abs() < 1e-9,
        "ends on the target plane"
    );
    // Fixed coefficients are reported as given; bad input is refused.
    let out = bk_train(&[
        "flight",
        "--speed",
        "10",
        "--distance",
        "3",
        "--cd",
        "0.3",
        "--cl",
        "0.2",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["cd"], 0.3);
    let out = bk_train(&[
        "flight",
        "--speed",
        "10",
        "--distance",
        "3",
        "--spin",
        "1,2",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected three numbers"));
    let out = bk_train(&["flight", "--speed", "-3", "--distance", "3"]);
    assert!(!out.status.success());
}

#[test]
fn flight_over_the_pitch_bounces_and_rolls_on_past_the_landing() {
    // A low kick that lands after about 2.5 m: alone it stops there; over the
    // pitch it bounces, rolls on to the 20 m plane and bends further.
    let args = [
        "flight",
        "--speed",
        "8",
        "--elevation-deg",
        "12",
        "--spin",
        "0,0,-6",
        "--distance",
        "20",
        "--json",
    ];
    let alone: serde_json::Value = serde_json::from_slice(&bk_train(&args).stdout).unwrap();
    let out = bk_train(&[&args[..], &["--over-the-pitch"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pitch: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(alone["reached_target"], false);
    assert_eq!(alone["bounces"], 0);
    assert_eq!(pitch["reached_target"], true);
    assert!(
        pitch["bounces"].as_u64().unwrap() >= 1,
        "{}",
        pitch["bounces"]
    );
    let (h0, h1) = (
        alone["heading_change_deg"].as_f64().unwrap(),
        pitch["heading_change_deg"].as_f64().unwrap(),
    );
    // clockwise spin (−z) turns it right, and the longer path turns it more
    assert!(h0 < 0.0 && h1 < 3.0 * h0, "{h0} then {h1}");
    let text =
        String::from_utf8_lossy(&bk_train(&[&args[..9], &["--over-the-pitch"]].concat()).stdout)
            .to_string();
    assert!(
        text.starts_with("reached the target plane") && text.contains("bounces"),
        "{text}"
    );
}

#[test]
fn calibrate_fits_and_reports_bad_rows() {
    let dir = std::env::temp_dir().join(format!("bk-train-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let header = "impact_speed_mps,impact_angle_deg,offset_m,foot_mass_kg,ball_speed_mps,ball_spin_radps,source";
    let good = dir.join("kicks.csv");
    std::fs::write(
        &good,
        format!("{header}\n20,0,0,1.5,24.9,0,a\n15,20,0,1.5,17.5,25,b\n18,10,0.04,1.5,21.0,20,c\n12,60,0,1.5,7.0,30,d\n"),
    )
    .unwrap();
    let out = bk_train(&["calibrate", "--data", good.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["n"], 4);
    let e0 = v["params"]["restitution"].as_f64().unwrap();
    assert!((0.2..=1.0).contains(&e0));
    let out = bk_train(&["calibrate", "--data", good.to_str().unwrap()]);
    assert!(
        String::from_utf8(out.stdout)
            .unwrap()
            .contains("fitted contact parameters on 4 kicks")
    );
    let bad = dir.join("bad.csv");
    std::fs::write(
        &bad,
        format!("{header}\n20,0,0,1.5,24.9,0,a\n20,0,0,1.5,nan,0,a\n"),
    )
    .unwrap();
    let out = bk_train(&["calibrate", "--data", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("bad.csv:3: ball_speed_mps = nan is not finite"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn kick_plays_a_reference_and_reports_the_response() {
    // The reference carried in the repository (data/motions/g1_kick).
    let motion = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/motions/g1_kick/kick_level2.robot.csv");
    let out = bk_train(&["kick", "--motion", motion.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["response"]["correct_foot"], true, "{v}");
    assert!(v["response"]["v_ball"].as_f64().unwrap() > 0.1, "{v}");
    // The contact set reaches the simulator's ball: the same strike, another
    // restitution and friction, another ball.
    let out = bk_train(&[
        "kick",
        "--motion",
        motion.to_str().unwrap(),
        "--json",
        "--contact",
        "literature",
    ]);
    let lit: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let speed = |v: &serde_json::Value| v["response"]["v_ball"].as_f64().unwrap();
    assert!((speed(&lit) - speed(&v)).abs() > 0.05, "{v} vs {lit}");
    let out = bk_train(&[
        "kick",
        "--motion",
        motion.to_str().unwrap(),
        "--contact",
        "soft",
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("possible values: legacy, literature, paper")
    );
    let out = bk_train(&["kick", "--motion", "/nonexistent/kick.csv"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

#[test]
fn prior_export_and_play_end_to_end() {
    let dir = std::env::temp_dir().join(format!("bk-train-prior-{}", std::process::id()));
    let run = dir.join("run");
    let out = bk_train(&[
        "prior",
        "--out",
        run.to_str().unwrap(),
        "--iterations",
        "2",
        "--checkpoint-every",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("2 iterations"));
    for f in ["config.json", "checkpoint.bkppo", "log.csv", "curve.png"] {
        assert!(run.join(f).exists(), "{f}");
    }
    // resume to 3 iterations
    let out = bk_train(&[
        "prior",
        "--out",
        run.to_str().unwrap(),
        "--iterations",
        "3",
        "--resume",
        "--format",
        "svg",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(run.join("log.csv")).unwrap();
    assert_eq!(log.lines().count(), 4, "{log}");
    // --format svg: the curve as SVG, titled
    let svg = std::fs::read_to_string(run.join("curve.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("Prior training"),
        "{svg}"
    );
    // drawn again from the run's log alone
    let again = dir.join("again.png");
    let text = succeeds(&[
        "curve",
        run.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(text.contains("curve:"), "{text}");
    assert_eq!(&std::fs::read(&again).unwrap()[1..4], b"PNG");
    let out = bk_train(&["curve", dir.join("nothing").to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("log.csv"));
    // fine-tune from that checkpoint with other settings: more environments,
    // no randomisation; the config records both
    let tuned = dir.join("tuned");
    let weights = dir.join("weights.json");
    std::fs::write(&weights, "{\"root\": [0.5, 40.0, 20.0], \"fall\": 12.0}").unwrap();
    let out = bk_train(&[
        "prior",
        "--weights",
        weights.to_str().unwrap(),
        "--out",
        tuned.to_str().unwrap(),
        "--iterations",
        "1",
        "--checkpoint",
        run.join("checkpoint.bkppo").to_str().unwrap(),
        "--envs",
        "8",
        "--randomisation",
        "off",
        "--entropy-coef",
        "0.002",
        "--desired-kl",
        "0.03",
        "--steps-per-env",
        "12",
        "--minibatches",
        "2",
        "--init-action-std",
        "0.3",
        "--contact",
        "paper",
        "--feet",
        "retargeted",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cfg = std::fs::read_to_string(tuned.join("config.json")).unwrap();
    assert!(cfg.contains("\"init_action_std\": 0.3"), "{cfg}");
    assert!(
        cfg.contains("\"num_envs\": 8")
            && cfg.contains("\"ground_friction\": null")
            && cfg.contains("\"entropy_coef\": 0.002")
            && cfg.contains("\"desired_kl\": 0.03")
            && cfg.contains("\"steps_per_env\": 12")
            && cfg.contains("\"minibatches\": 2"),
        "{cfg}"
    );
    assert!(cfg.contains("checkpoint.bkppo"), "{cfg}");
    // the reward weights given, the defaults for the others
    let saved: serde_json::Value = serde_json::from_str(&cfg).unwrap();
    assert_eq!(
        saved["weights"]["root"],
        serde_json::json!([0.5, 40.0, 20.0])
    );
    assert_eq!(saved["weights"]["fall"], serde_json::json!(12.0));
    assert_eq!(saved["weights"]["pose"], serde_json::json!([0.5, 2.0]));
    // the contact set is recorded, and a run before the field reads as legacy
    assert_eq!(saved["contact"], serde_json::json!("paper"));
    let base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(base["contact"], serde_json::json!("legacy"));
    // so are the reference's feet (planted unless said); the checkpoint
    // exports with its run's reference
    assert_eq!(saved["feet"], serde_json::json!("retargeted"));
    assert_eq!(base["feet"], serde_json::json!("planted"));
    for (run, feet) in [
        (
            &tuned,
            bk_trainer::motion::planting::ReferenceFeet::Retargeted,
        ),
        (&run, bk_trainer::motion::planting::ReferenceFeet::Planted),
    ] {
        let file = run.join("exported.bkp");
        succeeds(&[
            "export",
            "--checkpoint",
            run.join("checkpoint.bkppo").to_str().unwrap(),
            "--output",
            file.to_str().unwrap(),
        ]);
        let bytes = std::fs::read(&file).unwrap();
        let view = bk_shared::policy::PolicyView::parse(&bytes).unwrap();
        let (_, frames) = view.reference.expect("a reference");
        let contact = if feet == bk_trainer::motion::planting::ReferenceFeet::Planted {
            bk_trainer::ball::calibration::ContactPreset::Legacy
        } else {
            bk_trainer::ball::calibration::ContactPreset::Paper
        };
        let want: Vec<f32> = bk_trainer::learning::imitation::task(contact, feet)
            .window_reference()
            .concat();
        assert_eq!(frames.iter().collect::<Vec<f32>>(), want, "{feet:?}");
        // and a plant finds the ball's place from the file's reference
        let found = bk_trainer::learning::imitation::task_for_policy(&bytes, contact);
        assert_eq!(
            found.planting.is_some(),
            feet == bk_trainer::motion::planting::ReferenceFeet::Planted
        );
    }
    // a misspelt field is refused with its file, line and column
    std::fs::write(&weights, "{\n  \"rooot\": [0.5, 40.0, 20.0]\n}").unwrap();
    let out = bk_train(&[
        "prior",
        "--out",
        dir.join("misspelt").to_str().unwrap(),
        "--weights",
        weights.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("{}:2:", weights.display())) && err.contains("rooot"),
        "{err}"
    );
    let out = bk_train(&["prior", "--out", tuned.to_str().unwrap(), "--envs", "0"]);
    assert!(!out.status.success());
    // the std is for warm starts only, and must be positive
    let out = bk_train(&[
        "prior",
        "--out",
        tuned.to_str().unwrap(),
        "--init-action-std",
        "0.3",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--checkpoint"));
    let out = bk_train(&[
        "prior",
        "--out",
        dir.join("neg").to_str().unwrap(),
        "--checkpoint",
        run.join("checkpoint.bkppo").to_str().unwrap(),
        "--init-action-std=-1",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected a finite value > 0"));
    let out = bk_train(&[
        "prior",
        "--out",
        tuned.to_str().unwrap(),
        "--entropy-coef=-1",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--entropy-coef"));
    let out = bk_train(&[
        "prior",
        "--out",
        tuned.to_str().unwrap(),
        "--desired-kl",
        "0",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--desired-kl 0: expected"));
    let out = bk_train(&[
        "prior",
        "--out",
        tuned.to_str().unwrap(),
        "--minibatches",
        "0",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--minibatches 0"));
    let policy = dir.join("prior.bkp");
    let out = bk_train(&[
        "export",
        "--checkpoint",
        run.join("checkpoint.bkppo").to_str().unwrap(),
        "--output",
        policy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = dir.join("responses.csv");
    let png = dir.join("flights.png");
    let out = bk_train(&[
        "play",
        "--policy",
        policy.to_str().unwrap(),
        "--contexts",
        "4",
        "--responses",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("4 episodes: right foot first"), "{text}");
    assert!(
        text.contains("strike ours: start diagnostics (fig:starvation, 4 responses)"),
        "{text}"
    );
    // the paper's strike point, and its starvation diagnostics
    let paper = succeeds(&[
        "play",
        "--policy",
        policy.to_str().unwrap(),
        "--contexts",
        "4",
        "--strike",
        "paper",
    ]);
    assert!(
        paper.contains(
            "strike paper: start diagnostics (fig:starvation, 4 responses): mean patch error"
        ),
        "{paper}"
    );
    // on training's randomisation, from rest: seeded, so the same twice
    let varied = [
        "play",
        "--policy",
        policy.to_str().unwrap(),
        "--contexts",
        "2",
        "--at-rest",
        "--randomisation",
        "on",
        "--seed",
        "5",
    ];
    let first = succeeds(&varied);
    assert!(first.contains("2 episodes: right foot first"), "{first}");
    assert_eq!(first, succeeds(&varied));
    let out = bk_train(&["play", "--policy", "x.bkp", "--randomisation", "some"]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("--randomisation some: expected `on`, `off` or a readable JSON file")
    );
    // or a file of ranges: the run's own config.json `randomisation`, here with
    // only the solver's iterations drawn
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    let mut ranges = config["randomisation"].clone();
    for (_, v) in ranges.as_object_mut().unwrap().iter_mut() {
        *v = serde_json::Value::Null;
    }
    ranges["solver_iterations"] = serde_json::json!([2, 3]);
    let file = dir.join("ranges.json");
    std::fs::write(&file, serde_json::to_string_pretty(&ranges).unwrap()).unwrap();
    let mut from_file = varied;
    from_file[7] = file.to_str().unwrap();
    let text = succeeds(&from_file);
    assert!(text.contains("2 episodes: right foot first"), "{text}");
    std::fs::write(&file, "{\n  \"push\": [0.5,\n").unwrap();
    let out = bk_train(&from_file);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{}:3:", file.display())), "{err}");
    // the responses file is what `score` reads
    let out = bk_train(&["score", "--responses", csv.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // adapt and compare from this checkpoint, one PPO iteration a round
    let ck = run.join("checkpoint.bkppo");
    let small = [
        "--checkpoint",
        ck.to_str().unwrap(),
        "--inner",
        "1",
        "--bank",
        "4",
    ];
    let adapt = dir.join("adapt");
    let mut args = vec!["adapt", "--out", adapt.to_str().unwrap(), "--budget", "2"];
    args.extend(small);
    let text = succeeds(&args);
    assert!(text.contains("round 1: "), "{text}");
    assert!(text.contains("finished ("), "{text}");
    assert!(adapt.join("final.bkp").exists() && adapt.join("state.json").exists());
    // its advance against the prior over the iterations: a row a round, the
    // prior's first, and the figure
    let text = succeeds(&["curve", adapt.to_str().unwrap(), "--format", "svg"]);
    assert!(text.starts_with("iterations  advance"), "{text}");
    assert_eq!(
        text.lines().filter(|l| l.starts_with("         ")).count(),
        3,
        "{text}"
    );
    let svg = std::fs::read_to_string(adapt.join("advance.svg")).unwrap();
    assert!(
        svg.contains("Frontier advance") && svg.contains("κ = 0.15"),
        "{svg}"
    );
    let cmp = dir.join("compare");
    // the grid: two methods, one seed, one iteration each
    let grid_args = |out: &std::path::Path| -> Vec<String> {
        let mut a: Vec<String> = ["compare", "--out", out.to_str().unwrap()]
            .into_iter()
            .chain(["--methods", "rise,direct", "--seeds", "1"])
            .chain(["--budget", "1", "--contexts", "3"])
            .map(String::from)
            .collect();
        a.extend(small.iter().map(|s| s.to_string()));
        a
    };
    let args = grid_args(&cmp);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let text = succeeds(&args);
    for want in [
        "Table tab:matched",
        "Table tab:physical-outcomes",
        "Direct PPO",
        "flight.png",
    ] {
        assert!(text.contains(want), "{want}: {text}");
    }
    assert!(cmp.join("comparison.json").exists() && cmp.join("responses-direct.csv").exists());
    // The same grid on a cluster: a Slurm job array whose two tasks run here by
    // hand (SLURM_ARRAY_TASK_ID set as Slurm sets it), collected as they finish.
    let (grid, slurm) = (dir.join("grid"), dir.join("slurm"));
    let mut args = grid_args(&grid);
    args.extend(["--emit-slurm", slurm.to_str().unwrap(), "--hours", "2"].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let text = succeeds(&args);
    assert!(
        text.contains("a job array of 2 tasks (2 methods × 1 seeds)"),
        "{text}"
    );
    let script_path = slurm.join("compare.sbatch");
    let script = std::fs::read_to_string(&script_path).unwrap();
    for want in [
        "#SBATCH --array=0-1",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=2:00:00",
        "#     0  rise seed 1",
        "#     1  direct seed 1",
        "--task \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(script.contains(want), "{want}: {script}");
    }
    let array_task = |k: Option<&str>| {
        let mut c = std::process::Command::new("bash");
        c.arg(&script_path)
            .env("BK_TRAIN", env!("CARGO_BIN_EXE_bk-train"))
            .env_remove("SLURM_ARRAY_TASK_ID");
        if let Some(k) = k {
            c.env("SLURM_ARRAY_TASK_ID", k);
        }
        c.output().unwrap()
    };
    let collect = || succeeds(&["compare", "--out", grid.to_str().unwrap(), "--collect"]);
    let out = array_task(Some("1"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("task 1: Direct PPO seed 1") && text.contains("task 1 finished"),
        "{text}"
    );
    let text = succeeds(&[
        "compare",
        "--out",
        grid.to_str().unwrap(),
        "--collect",
        "--format",
        "svg",
    ]);
    assert!(
        text.contains("Not finished, left out of the tables: RISE seed 1")
            && text.contains("Direct PPO"),
        "{text}"
    );
    // the figures say how much of the grid they show
    let svg = std::fs::read_to_string(grid.join("five-outcomes-score.svg")).unwrap();
    assert!(
        svg.contains("(1 of 2 runs finished)"),
        "caption of a part-finished grid"
    );
    let out = array_task(Some("0"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = collect();
    assert!(
        !text.contains("Not finished") && text.contains("RISE") && text.contains("Direct PPO"),
        "{text}"
    );
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(grid.join("comparison.json")).unwrap())
            .unwrap();
    assert_eq!(c["rows"].as_array().unwrap().len(), 2);
    // the tasks' runs are the grid's: the same as the local comparison's
    for m in ["rise", "direct"] {
        let a = std::fs::read(grid.join(format!("{m}-s1/final.bkp"))).unwrap();
        let b = std::fs::read(cmp.join(format!("{m}-s1/final.bkp"))).unwrap();
        assert!(
            a == b,
            "{m}: the array task trained another policy than the local run"
        );
    }
    // a task past the grid, and a script run outside Slurm, say so
    let out = array_task(Some("2"));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("the grid has 2 tasks"));
    let out = array_task(None);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("SLURM_ARRAY_TASK_ID"));
    let out = bk_train(&[
        "score",
        "--responses",
        cmp.join("responses-rise.csv").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    // one report.html per run, its figures linked from inside the run folder,
    // which a real browser loads with every figure decoded and no script error
    for (folder, figures) in [(&run, 1), (&adapt, 1), (&cmp, 13)] {
        let page = folder.join("report.html");
        let html = std::fs::read_to_string(&page).unwrap();
        assert!(
            html.contains("<h2>Reproduce</h2>") && html.contains("bk-train "),
            "{}",
            page.display()
        );
        let srcs: Vec<&str> = html
            .split("<img ")
            .skip(1)
            .filter_map(|t| t.split("src=\"").nth(1)?.split('"').next())
            .collect();
        assert_eq!(srcs.len(), figures, "{}", page.display());
        for src in &srcs {
            assert!(
                !src.starts_with('/') && !src.contains(':') && !src.contains(".."),
                "{}: {src} is not a path inside the run folder",
                page.display()
            );
            assert!(
                folder.join(src).is_file(),
                "{}: {src} is missing",
                page.display()
            );
        }
        assert!(
            html.len() < 2_000_000,
            "{}: {} bytes",
            page.display(),
            html.len()
        );
        if figures == 13 {
            assert!(
                html.contains("<table><caption>Table tab:matched"),
                "the comparison's tables are HTML tables"
            );
        }
        browser_loads(&page, figures);
    }
    // bad input: unknown method, seeds that are not numbers
    let out = bk_train(&["adapt", "--method", "magic", "--out", "/tmp/none"]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("[possible values: rise, lp, no-ranking")
    );
    let out = bk_train(&["compare", "--seeds", "1,x", "--out", "/tmp/none"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("invalid value 'x' for '--seeds"));
    // bad input: a file that is not a checkpoint
    let out = bk_train(&[
        "export",
        "--checkpoint",
        csv.to_str().unwrap(),
        "--output",
        "/tmp/x.bkp",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad magic"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Opens `page` in headless Chromium (Debian's `chromium`; skipped with a
/// message where it is not installed): the page's own script must report every
/// one of `figures` images decoded and no error, and a screenshot must not be
/// blank.
fn browser_loads(page: &std::path::Path, figures: usize) {
    let Some(chromium) = ["chromium", "chromium-browser"].into_iter().find(|c| {
        std::process::Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    }) else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (.ci/run)"
        );
        println!(
            "SKIPPED: the browser check of {} (no chromium installed: apt-get install chromium)",
            page.display()
        );
        return;
    };
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    // its own profile folder: no HOME needed, nothing left behind
    let profile = page.with_extension("chromium-profile");
    let profile_arg = format!("--user-data-dir={}", profile.display());
    let base = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--virtual-time-budget=5000",
        profile_arg.as_str(),
    ];
    let out = std::process::Command::new(chromium)
        .args(base)
        .args(["--dump-dom", &url])
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let body = dom
        .split("<body")
        .nth(1)
        .and_then(|b| b.split('>').next())
        .unwrap_or("");
    assert!(
        body.contains(&format!("data-images=\"{figures}/{figures}\"")),
        "{}: <body{body}>",
        page.display()
    );
    assert!(
        !body.contains("data-errors"),
        "{}: <body{body}>",
        page.display()
    );
    let shot = page.with_extension("png");
    let out = std::process::Command::new(chromium)
        .args(base)
        .args([
            "--window-size=1000,1400",
            &format!("--screenshot={}", shot.display()),
            &url,
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        inked > 20_000,
        "{}: a blank screenshot ({inked} pixels)",
        page.display()
    );
}

#[test]
fn export_needs_a_checkpoint_or_a_policy_and_names_a_bad_file() {
    let out = bk_train(&["export"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--checkpoint") && err.contains("--policy"),
        "{err}"
    );
    let dir = std::env::temp_dir().join(format!("bk-export-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.bkp");
    std::fs::write(&bad, b"BKPOLICY but not really").unwrap();
    let onnx = dir.join("out.onnx");
    let out = bk_train(&[
        "export",
        "--policy",
        bad.to_str().unwrap(),
        "--onnx",
        onnx.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.bkp") && err.contains("ONNX"), "{err}");
    assert!(!onnx.exists(), "nothing written for a bad policy");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn calibrate_writes_a_named_sets_residual_table() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/kick-calibration");
    let out = std::env::temp_dir().join(format!("bk-calibrate-{}", std::process::id()));
    // With no --data-dir: the tables built into the binary, which are the
    // repository's: the same table as from the folder.
    let embedded = succeeds(&["calibrate", "--preset", "paper"]);
    let text = succeeds(&[
        "calibrate",
        "--preset",
        "paper",
        "--data-dir",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(text.starts_with("# Contact set `paper`"), "{text}");
    assert_eq!(embedded, text);
    let md = std::fs::read_to_string(out.join("paper.md")).unwrap();
    assert_eq!(md, text);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("paper.json")).unwrap()).unwrap();
    assert_eq!(json["preset"], "paper");
    assert_eq!(json["params"]["friction"], 0.104);
    // A data folder without the files: the file named, nothing written.
    let out2 = bk_train(&[
        "calibrate",
        "--preset",
        "literature",
        "--data-dir",
        out.to_str().unwrap(),
    ]);
    assert!(!out2.status.success());
    assert!(String::from_utf8_lossy(&out2.stderr).contains("impacts.csv"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn kappa_sets_rise_acceptance_threshold_and_a_bad_one_is_refused() {
    let dir = std::env::temp_dir().join(format!("bk-kappa-cli-{}", std::process::id()));
    let (grid, slurm) = (dir.join("grid"), dir.join("slurm"));
    let emit = |kappa: Option<&str>| {
        let mut a = vec![
            "compare",
            "--out",
            grid.to_str().unwrap(),
            "--methods",
            "rise",
            "--seeds",
            "1",
            "--emit-slurm",
            slurm.to_str().unwrap(),
        ];
        let flag = kappa.map(|k| format!("--kappa={k}"));
        a.extend(flag.as_deref());
        bk_train(&a)
    };
    let kappa_written = || -> f64 {
        let text = std::fs::read_to_string(grid.join("compare-config.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["config"]["template"]["rise"]["kappa"].as_f64().unwrap()
    };
    assert!(emit(None).status.success());
    assert_eq!(kappa_written(), 0.15, "Table tab:exp-config's κ by default");
    assert!(emit(Some("0.02")).status.success());
    assert_eq!(kappa_written(), 0.02);
    for (bad, says) in [
        ("-1", "κ must be a finite number ≥ 0"),
        ("inf", "κ must be a finite number ≥ 0"),
        ("x", "\"x\" is not a number"),
    ] {
        let out = emit(Some(bad));
        assert!(!out.status.success(), "--kappa {bad} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--kappa") && err.contains(says), "{err}");
    }
    assert_eq!(kappa_written(), 0.02, "a refused flag writes nothing");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The mocap → prior path on the command line: `retarget --output` writes a
/// reference that `prior --reference` trains on; the run records it, a resume
/// with another reference is refused, and a broken reference is reported with
/// its file and line.
#[test]
fn prior_trains_on_the_reference_retarget_writes() {
    let dir = std::env::temp_dir().join(format!("bk-reference-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/motions/g1_kick");
    let reference = dir.join("kick.robot.csv");
    succeeds(&[
        "retarget",
        "--human",
        &format!("{data}/kick_level1.human.csv"),
        "--output",
        reference.to_str().unwrap(),
    ]);
    let small = [
        "--iterations",
        "1",
        "--envs",
        "4",
        "--steps-per-env",
        "8",
        "--minibatches",
        "1",
    ];
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut a = vec!["prior", "--out", out.to_str().unwrap()];
        a.extend_from_slice(&small);
        a.extend_from_slice(extra);
        (bk_train(&a), out)
    };
    let (ok, own) = run("own", &["--reference", reference.to_str().unwrap()]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let cfg = std::fs::read_to_string(own.join("config.json")).unwrap();
    assert!(cfg.contains("\"reference\""), "{cfg}");
    let (ok, embedded) = run("embedded", &[]);
    assert!(ok.status.success());
    assert!(
        !std::fs::read_to_string(embedded.join("config.json"))
            .unwrap()
            .contains("\"reference\"")
    );
    // The frozen policies carry their references' frames: they differ.
    let policy = |d: &std::path::Path| {
        let p = d.join("policy.bkp");
        succeeds(&[
            "export",
            "--checkpoint",
            d.join("checkpoint.bkppo").to_str().unwrap(),
            "--output",
            p.to_str().unwrap(),
        ]);
        let bytes = std::fs::read(&p).unwrap();
        bk_shared::policy::PolicyView::parse(&bytes)
            .unwrap()
            .reference
            .map(|(_, f)| (0..f.len()).filter_map(|i| f.get(i)).collect::<Vec<f32>>())
    };
    let (a, b) = (policy(&own), policy(&embedded));
    assert!(
        a.is_some() && b.is_some() && a != b,
        "the reference frames follow --reference"
    );
    // Resuming with another reference is refused.
    let (resumed, _) = run("own", &["--resume"]);
    assert!(!resumed.status.success());
    assert!(String::from_utf8_lossy(&resumed.stderr).contains("other settings"));
    // A broken reference: its file and line.
    let bad = dir.join("bad.robot.csv");
    let text = std::fs::read_to_string(&reference).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[3] = "1,2,x";
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let (failed, _) = run("bad", &["--reference", bad.to_str().unwrap()]);
    assert!(!failed.status.success());
    let e = String::from_utf8_lossy(&failed.stderr);
    assert!(e.contains("bad.robot.csv:4: 3 fields, expected 32"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
