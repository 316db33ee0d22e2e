//! The shipped deployment configurations against the shared layout and the model.

use bk_firmware_config::DeploymentConfig;
use bk_shared::JOINTS;
use bk_trainer::model::Model;

#[test]
fn every_shipped_config_loads_and_matches_the_table() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware-config/configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let cfg = DeploymentConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let table = cfg.joint_table();
            // Overrides may narrow limits, never widen them.
            for (t, s) in table.iter().zip(JOINTS.iter()) {
                assert_eq!(t.name, s.name);
                assert!(
                    t.lower >= s.lower && t.upper <= s.upper && t.effort_limit <= s.effort_limit
                );
            }
            assert_eq!(cfg.rates.pd_hz, 200, "{}", path.display());
            assert_eq!(cfg.rates.decimation(), 4, "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 2, "found {n} configuration files in {}", dir.display());
}

#[test]
fn model_limits_equal_the_table() {
    let m = Model::builtin_g1();
    for (j, s) in m.joints().zip(JOINTS.iter()) {
        assert_eq!(j.name, s.name);
        assert!((j.limit.effort - s.effort_limit as f64).abs() < 1e-9);
        assert!((j.limit.velocity - s.velocity_limit as f64).abs() < 1e-9);
    }
}

/// The shipped banana kick (`policies/banana_kick.bkp`, RISE from the prior) and
/// the prior on 16 matched contexts through the trainer's simulation, exactly
/// as the runtime evaluates the files: their mean responses and the medians of
/// the balls' bow and heading change.
fn shipped_kicks() -> (
    (bk_trainer::rise::MeanResponse, f64, f64),
    (bk_trainer::rise::MeanResponse, f64, f64),
) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let contexts = bk_trainer::sim::Context::bank(16, 2026, 0.05);
    let eval = |file: &str| {
        let bytes = std::fs::read(root.join("policies").join(file)).unwrap();
        // the task each was trained on (the reference it carries)
        let task = bk_trainer::learning::imitation::task_for_policy(
            &bytes,
            bk_trainer::ball::calibration::ContactPreset::Legacy,
        );
        let (r, f) =
            bk_trainer::experiment::compare::cache::terminal_evaluation(&bytes, &task, &contexts)
                .unwrap();
        let m = bk_trainer::rise::MeanResponse::of(&r);
        let median = |g: &dyn Fn(&bk_trainer::experiment::compare::cache::FlightFigures) -> f64| {
            bk_trainer::evaluation::statistics::median(&f.iter().map(g).collect::<Vec<_>>())
        };
        (m, median(&|x| x.bow_m), median(&|x| x.heading_change_deg))
    };
    (eval("banana_kick.bkp"), eval("prior.bkp"))
}

/// Right foot first, sidespin (the spin channel, about the vertical) ≥ 10
/// rad/s (issue 6's bar) for the banana kick; the prior under 10. The kick
/// shipped now has 17.0 rad/s of sidespin on this bank, the prior 4.1.
#[test]
fn the_shipped_banana_kick_spins_and_the_prior_does_not() {
    let ((banana, _, _), (prior, _, _)) = shipped_kicks();
    assert!(banana.correct_foot_rate >= 0.85, "{banana:?}");
    assert!(prior.correct_foot_rate >= 0.85, "{prior:?}");
    assert!(banana.y[2] >= 10.0, "spin {:?}", banana.y);
    assert!(prior.y[2] < 10.0, "the prior is straight: {:?}", prior.y);
}

/// The ball's path bends: over its whole path to the 20 m plane (flight,
/// bounces, roll: `flight::path`) the median heading change is over 5° and
/// three times the prior's, either way round (a right foot's sidespin may
/// turn the ball left or right; the paper asks that it bend consistently one
/// way), and the bow twice the prior's. Issue 6's criterion. The kick shipped
/// now bends −14.8° (median bow 0.57 m) and the prior −4.7° (0.17 m): the
/// prior's 4 rad/s of sidespin bends the ball too, which is why the bar is
/// relative.
#[test]
fn the_shipped_banana_kick_curves_and_the_prior_does_not() {
    let ((_, banana_bow, banana_heading), (_, prior_bow, prior_heading)) = shipped_kicks();
    assert!(
        banana_heading.abs() > 5.0 && banana_heading.abs() > 3.0 * prior_heading.abs(),
        "heading change {banana_heading} vs prior {prior_heading} degrees"
    );
    assert!(
        banana_bow > 2.0 * prior_bow,
        "bow {banana_bow} vs prior {prior_bow}"
    );
}

#[test]
fn the_simulated_deployment_loads_the_shipped_banana_kick() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cfg = bk_firmware_config::DeploymentConfig::load(
        root.join("firmware-config/configs/g1-sim.toml"),
    )
    .unwrap();
    let policy = bk_runtime::FrozenPolicy::load(&cfg.policy.path).unwrap();
    assert_eq!(policy.widths(), &[105, 512, 256, 128, 23]);
    // the kick window of the embedded reference as the trainer's task plays it
    // (retargeted or with its feet planted, whichever the policy was trained on)
    let bytes = std::fs::read(&cfg.policy.path).unwrap();
    let task = bk_trainer::learning::imitation::task_for_policy(
        &bytes,
        bk_trainer::ball::calibration::ContactPreset::Legacy,
    );
    assert_eq!(policy.reference(), &task.window_reference()[..]);
}
