//! Helpers for the cross-crate tests in `tests/tests/`.
#![deny(missing_docs)]

use std::path::PathBuf;

pub mod fuzz;

/// The project data folder `shared/` beside the repository (robots, motions,
/// paper), or `$BK_SHARED_DIR` if set. `None`, with the reason printed, when it
/// is absent: tests that need it then skip (in CI, where it is present, its
/// absence fails).
pub fn shared_data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("BK_SHARED_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
    };
    if dir.join("robots/g1").is_dir() {
        Some(dir)
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI has the project data folder beside the repository: {} is missing",
            dir.display()
        );
        println!(
            "SKIPPED: project data folder {} not found (set BK_SHARED_DIR to run this test)",
            dir.display()
        );
        None
    }
}

/// A file of the data carried in the repository (`data/RELATIVE`: the
/// calibration tables and the mocap kicks), always there.
pub fn carried_file(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(relative)
}

/// A file inside [`shared_data_dir`], if the folder is present.
pub fn shared_file(relative: &str) -> Option<PathBuf> {
    shared_data_dir().map(|d| d.join(relative))
}

/// A workspace binary next to the calling test's executable
/// (`target/<profile>/NAME`). `cargo test --workspace` builds every binary of a
/// package that has an integration test of its own (Cargo builds a package's
/// binaries only for its own integration tests), so each binary these tests
/// start belongs to a package with one. Panics, naming the path, when missing.
pub fn workspace_bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(std::path::Path::parent)
        .expect("test executable lies in target/<profile>/deps");
    let p = dir.join(name);
    assert!(
        p.exists(),
        "{} not built: run `cargo test --workspace` (or `cargo build --workspace --bins`) first",
        p.display()
    );
    p
}

/// Whether `python3` with the `mujoco` package is here (the MuJoCo
/// cross-checks need it). In CI it must be (`.ci/run` installs it); elsewhere
/// `false`, with the reason printed, and those tests skip.
pub fn mujoco_available() -> bool {
    python_module_available("mujoco", "pip install mujoco==4.0.1")
}

/// Whether `python3` can import `module`. In CI it must (`.ci/run` installs
/// what the tests use); elsewhere `false`, with `install` printed, and the
/// test skips.
pub fn python_module_available(module: &str, install: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install the {module} Python package (.ci/run)"
        );
        println!("SKIPPED: python3 with the {module} package not found ({install})");
    }
    ok
}

/// Sends `signal` (`"-INT"`, `"-KILL"`, …) to a child process with kill(1).
pub fn signal(child: &std::process::Child, signal: &str) {
    let _ = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
}

/// Waits (at most `limit`, then kills it and panics) for a child whose stdout
/// and stderr are piped; returns its exit status, stdout and stderr. Both
/// pipes are drained while it runs, so a chatty child never blocks.
pub fn wait_output(
    mut child: std::process::Child,
    what: &str,
    limit: std::time::Duration,
) -> (std::process::ExitStatus, String, String) {
    use std::io::Read;
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            if let Some(mut r) = r {
                let _ = r.read_to_string(&mut s);
            }
            s
        })
    };
    let out = drain(
        child
            .stdout
            .take()
            .map(|o| Box::new(o) as Box<dyn Read + Send>),
    );
    let err = drain(
        child
            .stderr
            .take()
            .map(|e| Box::new(e) as Box<dyn Read + Send>),
    );
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("child status") {
            break s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("{what} did not stop within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    (
        status,
        out.join().unwrap_or_default(),
        err.join().unwrap_or_default(),
    )
}

/// A run folder (`$TMP/bk-<tag>-<pid>/`) with the simulator's deployment
/// configuration `sim.toml` under services of this run's own
/// (`bk_<tag>_<pid>/…`), the runtime playing the embedded kick reference
/// (`reference.bkp`, a frozen policy whose actions are zero). Returns the
/// folder and the configuration's path.
pub fn sim_run_folder(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("bk-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    std::fs::write(
        dir.join("reference.bkp"),
        bk_tools::demo::reference_policy_bytes(),
    )
    .expect("the reference policy written");
    let prefix = format!("bk_{tag}_{}", std::process::id());
    let config = dir.join("sim.toml");
    std::fs::write(
        &config,
        bk_firmware_config::G1_SIM_TOML
            .replace("bk/sim/", &format!("{prefix}/"))
            .replace("../../policies/banana_kick.bkp", "reference.bkp"),
    )
    .expect("the configuration written");
    (dir, config)
}

/// Foxglove's own JSON Schemas (`foxglove.NAME.json` each), dumped once per
/// test process from the `@foxglove/schemas` npm package by `node`: the
/// package under `$BK_FOXGLOVE_NODE_MODULES` (default
/// `/opt/bk-foxglove/node_modules`, where `.ci/run` installs it). `None`, with
/// a printed reason, where node or the package is missing (an error under CI).
pub fn foxglove_schemas() -> Option<&'static std::path::Path> {
    static DIR: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let modules = std::env::var_os("BK_FOXGLOVE_NODE_MODULES")
            .map_or_else(|| PathBuf::from("/opt/bk-foxglove/node_modules"), PathBuf::from);
        let package = modules.join("@foxglove/schemas/jsonschema");
        let out = std::env::temp_dir().join(format!("bk-foxglove-schemas-{}", std::process::id()));
        std::fs::create_dir_all(&out).ok()?;
        let dump = "const s = require(process.argv[1]); const fs = require('fs'); \
                    for (const v of Object.values(s)) \
                    fs.writeFileSync(process.argv[2] + '/' + v.title + '.json', JSON.stringify(v));";
        let ok = std::process::Command::new("node")
            .args(["-e", dump])
            .arg(&package)
            .arg(&out)
            .output()
            .is_ok_and(|o| o.status.success())
            && out.join("foxglove.SceneUpdate.json").exists();
        if !ok {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI must install @foxglove/schemas (.ci/run: npm install --prefix /opt/bk-foxglove)"
            );
            println!(
                "SKIPPED: Foxglove's schemas not found ({}: npm install --prefix /opt/bk-foxglove @foxglove/schemas@2.1.0)",
                package.display()
            );
            return None;
        }
        Some(out)
    })
    .as_deref()
}

/// Reads `mcap` with the reference Python reader (`tests/python/validate_mcap.py`:
/// the `mcap` package, every JSON message validated with `jsonschema`) and
/// returns what it printed, after asserting it succeeded; `None` (printed)
/// where python3 lacks either package. Messages of Foxglove's types are also
/// validated against Foxglove's own schemas ([`foxglove_schemas`]) where found.
pub fn validate_mcap(mcap: &std::path::Path) -> Option<String> {
    if !(python_module_available("mcap", "pip install mcap==1.2.2")
        && python_module_available("jsonschema", "pip install jsonschema==4.26.0"))
    {
        return None;
    }
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("python/validate_mcap.py");
    let mut cmd = std::process::Command::new("python3");
    cmd.arg(&script).arg(mcap);
    if let Some(dir) = foxglove_schemas() {
        cmd.arg("--foxglove-schemas").arg(dir);
    }
    let out = cmd.output().expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(text)
}

/// Waits until a sample on the iceoryx2 service `service` satisfies `done`,
/// and returns it: how a test knows that another process is up and has got
/// so far (a simulator publishing the robot's state, a runtime past its first
/// ticks) instead of sleeping and hoping. `limit` only guards against a hang:
/// it panics, naming the service, when it passes first.
pub fn await_sample<T>(
    service: &str,
    limit: std::time::Duration,
    mut done: impl FnMut(&T) -> bool,
) -> T
where
    T: bk_shared::ipc::Message + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy,
{
    use std::sync::atomic::{AtomicU64, Ordering};
    static NODES: AtomicU64 = AtomicU64::new(0);
    let name = format!(
        "bk_tests_await_{}_{}",
        std::process::id(),
        NODES.fetch_add(1, Ordering::Relaxed)
    );
    let node = bk_runtime::ipc::create_node(&name).expect("iceoryx2 node");
    let sub = bk_runtime::ipc::subscriber_with_buffer::<T>(&node, service, 64)
        .unwrap_or_else(|e| panic!("subscribing to {service}: {e}"));
    let t0 = std::time::Instant::now();
    loop {
        while let Ok(Some(s)) = sub.receive() {
            if done(s.payload()) {
                return *s.payload();
            }
        }
        assert!(
            t0.elapsed() < limit,
            "no sample on {service} as awaited within {limit:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// Waits until the producer behind `config`'s `low_state` service (the
/// simulator) publishes the robot's state; see [`await_sample`].
pub fn await_low_state(config: &std::path::Path) -> bk_shared::ipc::LowState {
    let cfg = bk_firmware_config::DeploymentConfig::load(config)
        .unwrap_or_else(|e| panic!("{}: {e}", config.display()));
    await_sample(&cfg.services.low_state, HANG_GUARD, |_| true)
}

/// How long a multi-process test waits for an event before calling it a hang:
/// far beyond what any of them takes on a loaded 2-core machine (seconds).
pub const HANG_GUARD: std::time::Duration = std::time::Duration::from_secs(120);
