//! `bk-demo`: the whole loop once — `bk-record`, `bk-sim` and `bk-runtime` as
//! separate processes over iceoryx2, a kick, a clean stop, then the kick's
//! figures from the recording (ball speed and spin after the first foot contact,
//! the ball's top-view path with its bow and heading change), a top-view PNG,
//! and a bit-exact replay check of the recording.
//!
//! Policy: a trained kick-window policy (the shipped prior by default) runs
//! with the robot on a gantry that lets go when the runtime starts running and
//! catches it when it stops, the ball put where training puts it relative to
//! the pelvis; without one, the embedded kick reference is played by a frozen
//! policy whose actions are zero, the pelvis held (as in the trainer's playback
//! test), the ball where that playback strikes it.

use crate::log::{self, Recording};
use bk_firmware_config::G1_SIM_TOML;
use bk_runtime::policy::synthetic_policy_bytes;
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::ipc::fault::Trip;
use bk_shared::ipc::{SimTruth, truth_flags};
use bk_shared::joints::NUM_JOINTS;
use bk_shared::observation::OBS_DIM;
use bk_trainer::ball::flight::bow_and_heading;
use bk_trainer::motion::Motion;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Why the demo failed.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// A file operation.
    #[error("{path}: {source}")]
    Io {
        /// File or folder.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A process failed.
    #[error("{0}")]
    Process(String),
    /// The recording.
    #[error(transparent)]
    Log(#[from] log::LogError),
    /// The replay (configuration, policy or records).
    #[error(transparent)]
    Replay(#[from] log::ReplayRunError),
    /// The plot.
    #[error("plot {path}: {reason}")]
    Plot {
        /// File.
        path: PathBuf,
        /// Cause.
        reason: String,
    },
}

/// What to run.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// Output folder (configuration, policy, MCAP, PNG).
    pub out: PathBuf,
    /// A policy file; `None`: the embedded reference played without residuals.
    pub policy: Option<PathBuf>,
    /// Control ticks to run (200 Hz).
    pub ticks: u64,
    /// Hold the pelvis (needed without a balancing policy).
    pub pin_pelvis: bool,
    /// Ball centre (world); `None`: where the embedded reference strikes it.
    pub ball: Option<[f32; 3]>,
    /// Where the workspace binaries are.
    pub bin_dir: PathBuf,
    /// The top view's format.
    pub format: bk_trainer::report::plot::Format,
    /// A folder of the robot's `<link>.STL` meshes to embed in the recording
    /// (`bk-record --meshes`), for Foxglove's 3D panel.
    pub meshes: Option<PathBuf>,
    /// The foot–ball contact set of the simulated ball (`bk-sim --contact`).
    pub contact: bk_trainer::ball::calibration::ContactPreset,
}

/// The kick's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoReport {
    /// The recording.
    pub mcap: PathBuf,
    /// The top-view plot.
    pub png: PathBuf,
    /// Which foot touched the ball first (`right`, `left`, or `none`).
    pub first_foot: &'static str,
    /// Ball speed just after the first contact, m/s.
    pub ball_speed: f64,
    /// Ball spin just after the first contact |ω|, rad/s.
    pub ball_spin: f64,
    /// Its sidespin, the component about the vertical (what curves the
    /// ball), rad/s, signed: + curves the ball to the left.
    pub ball_sidespin: f64,
    /// Top-view bow of the ball's path after contact, m.
    pub bow_m: f64,
    /// Heading change of the ball over its path, degrees.
    pub heading_change_deg: f64,
    /// Distance the ball travelled (top view, chord), m.
    pub distance_m: f64,
    /// Ticks replayed and commands identical.
    pub replay: (u64, u64),
    /// Fault flags the runtime raised after it started running (0: none).
    pub faults: u32,
    /// What damped the runtime after it started running: the fault, the joint
    /// or sensor, the value and the limit ([`Trip::NONE`] if nothing did).
    pub trip: Trip,
    /// The runtime's mode at the end.
    pub final_mode: String,
    /// Pelvis height (m) and tilt (rad) at the end, from the ground truth.
    pub final_pelvis: (f64, f64),
    /// Lowest pelvis height after the runtime started running, m.
    pub min_pelvis_height: f64,
    /// Each joint's peak |q̇| while running (joint-table order), rad/s.
    pub peak_joint_speed: Vec<f64>,
}

impl DemoReport {
    /// Standing on its own at the end: the policy still running (once the
    /// runtime leaves `Running` the simulator's gantry catches the robot) and
    /// the pelvis above 0.6 m, tilted under 0.5 rad.
    pub fn standing(&self) -> bool {
        self.final_mode == "Running" && self.final_pelvis.0 > 0.6 && self.final_pelvis.1 < 0.5
    }
}

impl std::fmt::Display for DemoReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "first foot on the ball: {}", self.first_foot)?;
        writeln!(
            f,
            "ball after contact: {:.2} m/s, spin {:.1} rad/s (sidespin {:+.1})",
            self.ball_speed, self.ball_spin, self.ball_sidespin
        )?;
        writeln!(
            f,
            "path: {:.2} m, bow {:.3} m, heading change {:.1} deg",
            self.distance_m, self.bow_m, self.heading_change_deg
        )?;
        write!(f, "runtime: faults {:#x}", self.faults)?;
        if bk_shared::ipc::fault::set(self.faults).next().is_some() {
            write!(f, " ({})", bk_shared::ipc::fault::Words::names(self.faults))?;
        }
        write!(
            f,
            " after it started running, {} at the end",
            self.final_mode
        )?;
        if self.trip.is_some() {
            write!(f, "; damped by {}", self.trip)?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "robot: pelvis {:.3} m, tilt {:.3} rad at the end ({}), lowest {:.3} m",
            self.final_pelvis.0,
            self.final_pelvis.1,
            if self.standing() {
                "standing on its own"
            } else if self.final_mode != "Running" {
                "caught by the gantry when the runtime stopped running"
            } else {
                "down"
            },
            self.min_pelvis_height
        )?;
        let joints = bk_shared::joints::JOINTS;
        let worst = (0..self.peak_joint_speed.len())
            .max_by(|&a, &b| {
                (self.peak_joint_speed[a] / joints[a].velocity_limit as f64)
                    .total_cmp(&(self.peak_joint_speed[b] / joints[b].velocity_limit as f64))
            })
            .unwrap_or(0);
        if let Some(v) = self.peak_joint_speed.get(worst) {
            writeln!(
                f,
                "fastest joint (of its limit): {} {:.1} of {:.0} rad/s",
                joints[worst].name, v, joints[worst].velocity_limit
            )?;
            write!(f, "peak joint speed, % of the limit:")?;
            for (k, (v, j)) in self.peak_joint_speed.iter().zip(joints.iter()).enumerate() {
                let sep = if k % 6 == 0 { "\n " } else { "," };
                let name = j.name.trim_end_matches("_joint");
                write!(f, "{sep} {name} {:.0}", 100.0 * v / j.velocity_limit as f64)?;
            }
            writeln!(f)?;
        }
        writeln!(
            f,
            "replay: {} ticks, {} commands bit-identical",
            self.replay.0, self.replay.1
        )?;
        writeln!(f, "recording: {}", self.mcap.display())?;
        write!(f, "top view: {}", self.png.display())
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> DemoError + '_ {
    move |source| DemoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The embedded kick reference as a frozen policy with zero actions.
pub fn reference_policy_bytes() -> Vec<u8> {
    let reference: Vec<[f32; NUM_JOINTS]> = Motion::embedded_kick()
        .resampled(50.0)
        .frames
        .iter()
        .map(|f| f.q.map(|v| v as f32))
        .collect();
    synthetic_policy_bytes(
        &[OBS_DIM, 32, ACTION_DIM],
        ActionOrigin::ReferencePose,
        Some((50.0, &reference[..])),
        1,
        0.0,
    )
    .expect("the embedded reference encodes")
}

fn spawn(bin: &Path, args: &[&str]) -> Result<Child, DemoError> {
    Command::new(bin)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| DemoError::Process(format!("starting {}: {e}", bin.display())))
}

fn interrupt(child: &Child) {
    // SAFETY: kill(2) on our own child's pid has no memory effects.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
}

fn finish(mut child: Child, what: &str, limit: Duration) -> Result<String, DemoError> {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child
            .try_wait()
            .map_err(|e| DemoError::Process(format!("{what}: {e}")))?
        {
            let mut out = String::new();
            let mut err = String::new();
            if let Some(mut o) = child.stdout.take() {
                let _ = std::io::Read::read_to_string(&mut o, &mut out);
            }
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut err);
            }
            if !status.success() {
                return Err(DemoError::Process(format!(
                    "{what} failed ({status}): {err}"
                )));
            }
            return Ok(out);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            return Err(DemoError::Process(format!(
                "{what} did not stop within {limit:?}"
            )));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs the demo.
pub fn run(o: &DemoOptions) -> Result<DemoReport, DemoError> {
    std::fs::create_dir_all(&o.out).map_err(io(&o.out))?;
    let policy = match &o.policy {
        Some(p) => std::fs::canonicalize(p).map_err(io(p))?,
        None => {
            let p = o.out.join("reference_kick.bkp");
            std::fs::write(&p, reference_policy_bytes()).map_err(io(&p))?;
            std::fs::canonicalize(&p).map_err(io(&p))?
        }
    };
    let prefix = format!("bk_demo_{}", std::process::id());
    let config = o.out.join("demo.toml");
    let text = G1_SIM_TOML
        .replace("bk/sim/", &format!("{prefix}/"))
        .replace(
            "../../policies/banana_kick.bkp",
            &policy.display().to_string(),
        );
    std::fs::write(&config, text).map_err(io(&config))?;
    let mcap = o.out.join("demo.mcap");
    let cfg = config.display().to_string();
    let bin = |n: &str| o.bin_dir.join(n);

    let mut rec_args = vec![
        "--config".to_string(),
        cfg.clone(),
        "--output".into(),
        mcap.display().to_string(),
    ];
    if let Some(dir) = &o.meshes {
        rec_args.extend(["--meshes".into(), dir.display().to_string()]);
    }
    let rec_args: Vec<&str> = rec_args.iter().map(String::as_str).collect();
    let mut recorder = spawn(&bin("bk-record"), &rec_args)?;
    // Wait until the recorder has subscribed, so the first tick is on file.
    if let Some(err) = recorder.stderr.take()
        && let Err(e) = crate::record::await_recording(err, Duration::from_secs(30))
    {
        let _ = recorder.kill();
        return Err(DemoError::Process(e));
    }
    let mut sim_args = vec!["--config".to_string(), cfg.clone()];
    sim_args.push(
        if o.pin_pelvis {
            "--pin-pelvis"
        } else {
            "--gantry"
        }
        .into(),
    );
    if let Some([x, y, z]) = o.ball {
        sim_args.push(format!("--ball={x},{y},{z}"));
    }
    sim_args.push(format!("--contact={}", o.contact));
    if !o.pin_pelvis {
        // Where training put the ball for this policy's reference.
        let task = bk_trainer::learning::imitation::task_for_policy(
            &std::fs::read(&policy).unwrap_or_default(),
            o.contact,
        );
        let (dx, dy) = (task.ball_nominal.x, task.ball_nominal.y);
        sim_args.push(format!("--ball-from-pelvis={dx},{dy}"));
    }
    let sim_args: Vec<&str> = sim_args.iter().map(String::as_str).collect();
    let sim = spawn(&bin("bk-sim"), &sim_args)?;
    std::thread::sleep(Duration::from_millis(300));
    let ticks = o.ticks.to_string();
    let runtime = spawn(
        &bin("bk-runtime"),
        &["--config", &cfg, "--max-ticks", &ticks, "--log", "warn"],
    )?;
    let ran = finish(
        runtime,
        "bk-runtime",
        Duration::from_secs(o.ticks / 100 + 60),
    );
    std::thread::sleep(Duration::from_millis(200));
    interrupt(&sim);
    let sim_done = finish(sim, "bk-sim", Duration::from_secs(20));
    interrupt(&recorder);
    let rec_done = finish(recorder, "bk-record", Duration::from_secs(20));
    ran?;
    sim_done?;
    rec_done?;

    let recording = log::read(std::slice::from_ref(&mcap))?;
    let r = log::replay(&config, None, &recording, 0.0)?;
    let png = o
        .out
        .join(format!("demo_top_view.{}", o.format.extension()));
    let mut report = figures(&recording, mcap, png.clone());
    report.replay = (r.ticks, r.matched);
    let path = ball_path(&recording);
    let caption = format!(
        "policy {}, {} ticks at 200 Hz, bk-sim (rapier) + bk-runtime + bk-record; first foot {}, ball {:.1} m/s",
        bk_trainer::report::plot::shown(
            o.policy
                .as_deref()
                .unwrap_or(Path::new("the embedded kick reference"))
        ),
        o.ticks,
        report.first_foot,
        report.ball_speed
    );
    plot_top_view(&path, &caption, &png)?;
    Ok(report)
}

/// Ground-truth samples from the first foot contact on.
fn after_contact(rec: &Recording) -> &[SimTruth] {
    let touched = truth_flags::RIGHT_FOOT_TOUCHED | truth_flags::LEFT_FOOT_TOUCHED;
    let i = rec
        .truth
        .iter()
        .position(|t| t.flags & touched != 0)
        .unwrap_or(rec.truth.len());
    &rec.truth[i..]
}

fn ball_path(rec: &Recording) -> Vec<[f64; 4]> {
    after_contact(rec)
        .iter()
        .map(|t| {
            let p = t.ball_position.map(f64::from);
            [t.sim_time_us as f64 * 1e-6, p[0], p[1], p[2]]
        })
        .collect()
}

/// The kick's figures from a recording's ground truth.
pub fn figures(rec: &Recording, mcap: PathBuf, png: PathBuf) -> DemoReport {
    let after = after_contact(rec);
    let first_foot = match after.first().map(|t| t.flags) {
        Some(f) if f & truth_flags::RIGHT_FOOT_TOUCHED != 0 => "right",
        Some(_) => "left",
        None => "none",
    };
    let norm = |v: [f32; 3]| v.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    // Just after contact: the first sample after it (the impact is resolved in one step).
    let launch = after.get(1).or(after.first());
    let path = ball_path(rec);
    let (bow_m, heading_change_deg, distance_m) = match (launch, after.last()) {
        (Some(a), Some(b)) => {
            let (bow, turn) = bow_and_heading(
                &path,
                a.ball_velocity.map(f64::from),
                b.ball_velocity.map(f64::from),
            );
            let d = ((b.ball_position[0] - a.ball_position[0]) as f64)
                .hypot((b.ball_position[1] - a.ball_position[1]) as f64);
            (bow, turn, d)
        }
        _ => (0.0, 0.0, 0.0),
    };
    // The runtime's own view: faults once running, peak joint speeds.
    let running = bk_shared::ipc::RuntimeMode::Running as u32;
    let start = rec.status.iter().position(|s| s.mode == running);
    let faults = start.map_or(0, |i| {
        rec.status[i..].iter().fold(0, |a, s| a | s.fault_flags)
    });
    let trip = start
        .and_then(|i| rec.status[i..].iter().map(|s| s.trip()).find(Trip::is_some))
        .unwrap_or(Trip::NONE);
    let final_mode = rec
        .status
        .last()
        .and_then(|s| bk_shared::ipc::RuntimeMode::from_code(s.mode))
        .map_or("unknown".to_string(), |m| format!("{m:?}"));
    let run_start_ns = start.map(|i| rec.status[i].timestamp_ns);
    let mut peak = vec![0.0f64; NUM_JOINTS];
    if let Some(t0) = run_start_ns {
        for r in rec
            .records
            .iter()
            .filter(|r| r.low_state.timestamp_ns >= t0)
        {
            for (p, v) in peak.iter_mut().zip(r.low_state.joint_vel) {
                *p = p.max((v as f64).abs());
            }
        }
    }
    let tilt = |t: &SimTruth| {
        let q = t.base_quat.map(f64::from);
        bk_trainer::sim::mujoco::tilt(&q)
    };
    let final_pelvis = rec
        .truth
        .last()
        .map_or((0.0, 0.0), |t| (t.base_position[2] as f64, tilt(t)));
    let min_pelvis_height = run_start_ns.map_or(f64::NAN, |t0| {
        rec.truth
            .iter()
            .filter(|t| t.timestamp_ns >= t0)
            .map(|t| t.base_position[2] as f64)
            .fold(f64::INFINITY, f64::min)
    });
    DemoReport {
        mcap,
        png,
        first_foot,
        ball_speed: launch.map_or(0.0, |t| norm(t.ball_velocity)),
        ball_spin: launch.map_or(0.0, |t| norm(t.ball_spin)),
        ball_sidespin: launch.map_or(0.0, |t| t.ball_spin[2] as f64),
        bow_m,
        heading_change_deg,
        distance_m,
        replay: (0, 0),
        faults,
        trip,
        final_mode,
        final_pelvis,
        min_pelvis_height,
        peak_joint_speed: peak,
    }
}

/// A top-view plot of a ball path (`[t, x, y, z]`, world frame) under
/// `caption` (the policy and what the run was).
pub fn plot_top_view(path: &[[f64; 4]], caption: &str, png: &Path) -> Result<(), DemoError> {
    bk_trainer::report::plot::top_view(
        "bk-demo: the ball's path from above",
        caption,
        &[("ball after the kick", 0, &[path.to_vec()][..])],
        png,
    )
    .map_err(|e| DemoError::Plot {
        path: png.to_path_buf(),
        reason: e.reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_of_a_curving_path_and_its_plot() {
        let mut rec = Recording::default();
        for k in 0..50 {
            let mut t = SimTruth::new();
            t.sim_time_us = k * 5000;
            let s = k as f32 * 0.1;
            t.ball_position = [s, 0.05 * s * (5.0 - s), 0.11];
            t.ball_velocity = [2.0, 0.05 * (5.0 - 2.0 * s) * 2.0, 0.0];
            t.ball_spin = [0.0, 0.0, 8.0];
            if k >= 10 {
                t.flags = truth_flags::RIGHT_FOOT_TOUCHED;
            }
            rec.truth.push(t);
        }
        let dir = std::env::temp_dir().join(format!("bk-demo-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("top.png");
        let mut r = figures(&rec, dir.join("x.mcap"), png.clone());
        assert_eq!(r.first_foot, "right");
        // Upright at the end counts as standing only while the policy runs:
        // after the runtime stops, the gantry holds the robot up.
        r.final_pelvis = (0.77, 0.08);
        r.final_mode = "Running".into();
        assert!(r.standing());
        r.final_mode = "Damping".into();
        assert!(!r.standing());
        assert!(r.to_string().contains("caught by the gantry"), "{r}");
        r.faults = bk_shared::ipc::fault::JOINT_VELOCITY;
        assert!(
            r.to_string().contains("faults 0x8 (JOINT_VELOCITY) after"),
            "{r}"
        );
        r.peak_joint_speed = vec![1.0; bk_shared::joints::NUM_JOINTS];
        let text = r.to_string();
        assert!(text.contains("peak joint speed, % of the limit:"), "{text}");
        assert!(
            text.contains("left_knee 5,") && text.contains("left_hip_pitch 3,"),
            "{text}"
        );
        assert!((r.ball_spin - 8.0).abs() < 1e-9);
        assert!((r.ball_sidespin - 8.0).abs() < 1e-9);
        assert!(r.bow_m > 0.1, "{r:?}");
        assert!(r.heading_change_deg < -10.0, "{r:?}");
        plot_top_view(&ball_path(&rec), "fixture", &png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
