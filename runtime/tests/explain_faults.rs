//! `bk-runtime --explain-faults [FLAGS]`: the fault bits in words, each with
//! the limit the configuration sets for it.

fn run(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_bk-runtime"))
        .args(args)
        .output()
        .unwrap()
}

const CONFIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../firmware-config/configs/g1.toml"
);

#[test]
fn every_fault_is_named_with_its_limit_and_a_mask_is_read_in_words() {
    let out = run(&["--explain-faults", "--config", CONFIG]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let faults = text.lines().filter(|l| l.starts_with("0x")).count();
    assert_eq!(faults, bk_shared::ipc::fault::ALL.len(), "{text}");
    assert!(text.contains("0x0008  JOINT_VELOCITY"), "{text}");
    // The limits are the configuration's (g1.toml).
    let cfg = bk_firmware_config::DeploymentConfig::load(std::path::Path::new(CONFIG)).unwrap();
    let want = format!(
        "limit: [safety] max_joint_velocity = {} rad/s",
        cfg.safety.max_joint_velocity
    );
    assert!(text.contains(&want), "{text}");
    let want = format!(
        "for longer than joint_velocity_grace_ms = {} ms; {} rad/s at once",
        cfg.safety.joint_velocity_grace_ms,
        cfg.safety.max_joint_velocity * bk_firmware_config::JOINT_VELOCITY_HARD_FACTOR
    );
    assert!(text.contains(&want), "{text}");
    let want = format!(
        "limit: [watchdog] low_state_timeout_ms = {} ms",
        cfg.watchdog.low_state_timeout_ms
    );
    assert!(text.contains(&want), "{text}");
    assert_eq!(text.matches("limit: ").count(), 7, "{text}");

    let out = run(&["--explain-faults", "0x44", "--config", CONFIG]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("0x44: BAD_ORIENTATION, BASE_ANG_VEL\n"),
        "{text}"
    );
    assert!(text.contains("limit: [safety] max_tilt_rad"), "{text}");
    assert!(text.contains("limit: [safety] max_base_ang_vel"), "{text}");
    assert!(!text.contains("JOINT_VELOCITY"), "{text}");
    let out = run(&["--explain-faults", "72", "--config", "/nonexistent/g1.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        text.contains("JOINT_VELOCITY") && text.contains("limits not shown"),
        "{text}"
    );
    let out = run(&["--explain-faults", "zz"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected a number such as 0x48"));
}
