//! `bk-runtime --explain-faults [FLAGS]`: the fault bits in words.

fn run(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_bk-runtime"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn every_fault_is_named_and_a_mask_is_read_in_words() {
    let out = run(&["--explain-faults"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        text.lines().count(),
        bk_shared::ipc::fault::ALL.len(),
        "{text}"
    );
    assert!(text.contains("0x0008  JOINT_VELOCITY"), "{text}");
    let out = run(&["--explain-faults", "0x44"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("0x44: BAD_ORIENTATION (") && text.contains("BASE_ANG_VEL ("),
        "{text}"
    );
    let out = run(&["--explain-faults", "72"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("JOINT_VELOCITY"));
    let out = run(&["--explain-faults", "zz"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected a number such as 0x48"));
}
