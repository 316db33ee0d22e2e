//! The comparison grid through a real Slurm: a one-node cluster (Debian's
//! `slurmctld`, `slurmd` and `munge`, started by this test in a folder of its
//! own, on loopback ports) runs the job array `bk-train compare --emit-slurm`
//! writes, and `--collect` tabulates it. Needs root and those packages
//! (`.ci/run` installs them); elsewhere it says SKIPPED.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// `bk-train args` run in the folder `cwd`.
fn bk_train_in(cwd: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_bk-train"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "bk-train {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// munged, slurmctld and slurmd for one node, stopped when dropped.
struct OneNodeCluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl OneNodeCluster {
    fn start(dir: &Path) -> OneNodeCluster {
        for d in ["munge", "spool", "state", "log"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        let key = dir.join("munge/munge.key");
        let mut bytes = vec![0u8; 1024];
        use std::io::Read;
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut bytes)
            .unwrap();
        std::fs::write(&key, &bytes).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
        let p = |s: &str| dir.join(s).display().to_string();
        let ok = Command::new("munged")
            .args([
                "--force",
                "-S",
                &p("munge/sock"),
                "--key-file",
                &p("munge/munge.key"),
            ])
            .args([
                "--log-file",
                &p("log/munged.log"),
                "--pid-file",
                &p("munge/pid"),
            ])
            .args(["--seed-file", &p("munge/seed")])
            .status()
            .unwrap();
        assert!(ok.success(), "munged did not start");
        let host = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        // Two free loopback ports (taken and let go: a small race, fine here).
        let port = || {
            std::net::TcpListener::bind("127.0.0.1:0")
                .unwrap()
                .local_addr()
                .unwrap()
                .port()
        };
        let (ctld, slurmd) = (port(), port());
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=bktest\nSlurmctldHost={host}(127.0.0.1)\nSlurmUser=root\nSlurmdUser=root\n\
                 AuthType=auth/munge\nAuthInfo=socket={sock}\nCredType=cred/munge\n\
                 SlurmctldPort={ctld}\nSlurmdPort={slurmd}\n\
                 StateSaveLocation={state}\nSlurmdSpoolDir={spool}\n\
                 SlurmctldPidFile={ctldpid}\nSlurmdPidFile={dpid}\n\
                 SlurmctldLogFile={ctldlog}\nSlurmdLogFile={dlog}\n\
                 ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
                 SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nSchedulerType=sched/builtin\n\
                 ReturnToService=2\nMpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n\
                 AccountingStorageType=accounting_storage/none\n\
                 NodeName={host} NodeAddr=127.0.0.1 CPUs=2 RealMemory=4000 State=UNKNOWN\n\
                 PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
                sock = p("munge/sock"),
                state = p("state"),
                spool = p("spool"),
                ctldpid = p("slurmctld.pid"),
                dpid = p("slurmd.pid"),
                ctldlog = p("log/slurmctld.log"),
                dlog = p("log/slurmd.log"),
            ),
        )
        .unwrap();
        let cluster = OneNodeCluster {
            dir: dir.to_path_buf(),
            conf,
        };
        for daemon in ["slurmctld", "slurmd"] {
            let ok = Command::new(daemon)
                .arg("-f")
                .arg(&cluster.conf)
                .status()
                .unwrap();
            assert!(ok.success(), "{daemon} did not start: {}", cluster.logs());
        }
        let t0 = Instant::now();
        loop {
            let state = cluster.run("sinfo", &["-h", "-o", "%T"]);
            if state.trim() == "idle" {
                break;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the node is {state:?}, not idle: {}",
                cluster.logs()
            );
            std::thread::sleep(Duration::from_millis(300));
        }
        cluster
    }

    /// A Slurm client command against this cluster; its stdout.
    fn run(&self, program: &str, args: &[&str]) -> String {
        let out = Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn logs(&self) -> String {
        ["log/slurmctld.log", "log/slurmd.log", "log/munged.log"]
            .iter()
            .map(|f| std::fs::read_to_string(self.dir.join(f)).unwrap_or_default())
            .collect::<Vec<_>>()
            .join("\n")
    }
}

impl Drop for OneNodeCluster {
    fn drop(&mut self) {
        let _ = Command::new("scancel")
            .args(["--user", "root"])
            .env("SLURM_CONF", &self.conf)
            .status();
        for pid in ["slurmd.pid", "slurmctld.pid", "munge/pid"] {
            if let Ok(p) = std::fs::read_to_string(self.dir.join(pid)) {
                let _ = Command::new("kill").arg(p.trim()).status();
            }
        }
    }
}

#[test]
fn a_tiny_grid_runs_as_a_real_slurm_job_array_and_is_collected() {
    let have = ["slurmctld", "slurmd", "sbatch", "munged"].iter().all(|p| {
        Command::new("which")
            .arg(p)
            .output()
            .is_ok_and(|o| o.status.success())
    });
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    if !(have && root) {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run as root with slurmctld, slurmd, slurm-client and munge installed (.ci/run)"
        );
        println!(
            "SKIPPED: a one-node Slurm needs root and Debian's slurmctld, slurmd, slurm-client, munge"
        );
        return;
    }
    let dir = std::env::temp_dir().join(format!("bk-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cluster = OneNodeCluster::start(&dir.join("cluster"));
    // A prior of one PPO iteration, then a grid of two one-iteration runs,
    // written with paths relative to the folder it ran in, which is then moved:
    // the grid's files name nothing absolute, so they run from the new place.
    let made = dir.join("made-here");
    std::fs::create_dir_all(&made).unwrap();
    bk_train_in(&made, &["prior", "--out", "prior", "--iterations", "1"]);
    bk_train_in(
        &made,
        &[
            "compare",
            "--out",
            "grid",
            "--methods",
            "rise,direct",
            "--seeds",
            "1",
            "--budget",
            "1",
            "--inner",
            "1",
            "--bank",
            "4",
            "--contexts",
            "3",
            "--checkpoint",
            "prior/checkpoint.bkppo",
            "--emit-slurm",
            "slurm",
            "--cpus",
            "1",
            "--mem-gib",
            "1",
            "--hours",
            "1",
        ],
    );
    let here = dir.join("moved");
    std::fs::rename(&made, &here).unwrap();
    for f in ["grid/compare-config.json", "slurm/compare.sbatch"] {
        let text = std::fs::read_to_string(here.join(f)).unwrap();
        assert!(
            !text.contains(made.to_str().unwrap()),
            "{f} names the folder it was made in:\n{text}"
        );
    }
    let (grid, slurm) = (here.join("grid"), here.join("slurm"));
    let script = slurm.join("compare.sbatch");
    let submitted = Command::new("sbatch")
        .arg("--wait")
        .arg(&script)
        .current_dir(&here)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    let logs: String = std::fs::read_dir(&grid)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("slurm-"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
        .collect();
    assert!(
        submitted.status.success(),
        "sbatch: {}{}\ntasks' logs:\n{logs}\n{}",
        String::from_utf8_lossy(&submitted.stdout),
        String::from_utf8_lossy(&submitted.stderr),
        cluster.logs()
    );
    assert!(
        logs.contains("task 0 finished") && logs.contains("task 1 finished"),
        "{logs}"
    );
    println!("{logs}");
    let text = bk_train_in(&here, &["compare", "--out", "grid", "--collect"]);
    assert!(
        !text.contains("Not finished") && text.contains("RISE") && text.contains("Direct PPO"),
        "{text}"
    );
    drop(cluster);
    let _ = std::fs::remove_dir_all(&dir);
}
