//! # bk-firmware-config
//!
//! The G1 deployment configuration: a TOML file (see `configs/` in this crate)
//! parsed into [`DeploymentConfig`] with serde and validated at load. Every error
//! names the file, the line, the field and what is allowed:
//!
//! ```text
//! configs/g1.toml:34: safety.max_tilt_rad = 2.5 is out of range: allowed 0.1 ..= 1.57 rad
//! ```
//!
//! Joint overrides apply on top of the shared joint table ([`bk_shared::JOINTS`]):
//! gains within a range, limits only narrower than the table's
//! ([`DeploymentConfig::joint_table`]).
#![deny(missing_docs)]

use bk_shared::joints::{JOINTS, JointSpec, NUM_JOINTS, joint_index};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The configuration shipped for the real G1 (`configs/g1.toml`).
pub const G1_TOML: &str = include_str!("../configs/g1.toml");
/// The configuration shipped for the simulated G1 (`configs/g1-sim.toml`).
pub const G1_SIM_TOML: &str = include_str!("../configs/g1-sim.toml");
/// The robot model name the joint table describes.
pub const MODEL_NAME: &str = "g1_29dof_anneal_23dof";

/// A configuration error; `Display` gives `file:line: field = value: what is allowed`.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown or missing field, or a value of the wrong type.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// File.
        path: String,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// What the parser reported.
        message: String,
    },
    /// A well-formed value that is not allowed.
    #[error("{path}:{line}: {field} = {value}: {allowed}")]
    Invalid {
        /// File.
        path: String,
        /// Line (1-based) of the value, or of its table when the field is absent.
        line: usize,
        /// Dotted field path, e.g. `joints[1].kp`.
        field: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

/// Which side runs the PD law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlMode {
    /// The runtime computes `τ = kp (q* − q) − kd q̇` and sends torques.
    Torque,
    /// The runtime sends `q*`, `kp`, `kd` for the motor driver's own PD.
    DriverPd,
}

/// `[robot]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Must be [`MODEL_NAME`].
    pub model: String,
}

/// `[rates]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// PD loop rate, Hz (50..=1000).
    pub pd_hz: u32,
    /// Policy rate, Hz; divides `pd_hz`.
    pub policy_hz: u32,
}

impl Rates {
    /// PD ticks per policy step (4 in the paper's setup).
    pub fn decimation(&self) -> u32 {
        self.pd_hz / self.policy_hz
    }
}

/// `[policy]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyConfig {
    /// Frozen policy file; after [`DeploymentConfig::load`], resolved against the
    /// configuration file's folder.
    pub path: PathBuf,
}

/// `[control]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// Who runs PD.
    pub mode: ControlMode,
    /// Soft-start ramp to the default pose, s (0..=10).
    pub soft_start_s: f64,
    /// Damping gain in the fault/stop mode, N·m·s/rad (0..=50).
    pub damping_kd: f64,
    /// Largest joint-target change per PD tick, rad (0.001..=1).
    pub max_target_step_rad: f64,
    /// Start the policy as soon as the soft start ends (simulation, demos);
    /// otherwise wait in `Hold` for an operator start command.
    #[serde(default)]
    pub auto_start: bool,
}

/// `[watchdog]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WatchdogConfig {
    /// Low-state freshness limit, ms (1..=1000).
    pub low_state_timeout_ms: f64,
    /// Ball-state freshness limit, ms (1..=5000).
    pub ball_state_timeout_ms: f64,
    /// Wait for the first low state, s (0.1..=600).
    pub startup_timeout_s: f64,
}

/// A joint speed this many times `[safety] max_joint_velocity` faults at
/// once, within `joint_velocity_grace_ms` too: past every G1 joint's rated
/// speed (37 rad/s at most) by a fifth at the configured 30 rad/s, no
/// transient of a working joint.
pub const JOINT_VELOCITY_HARD_FACTOR: f64 = 1.5;

/// `[safety]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Tilt that faults, rad (0.1..=1.57).
    pub max_tilt_rad: f64,
    /// Joint speed that faults, rad/s (1..=40).
    pub max_joint_velocity: f64,
    /// How long a joint may stay over `max_joint_velocity` before it faults,
    /// ms (0..=50; 0, the default: at once). A foot–ball or foot–ground
    /// impact is a transient of one contact's length (9–15 ms in the
    /// published kick figures) that a runaway joint outlasts. A speed over
    /// [`JOINT_VELOCITY_HARD_FACTOR`] × `max_joint_velocity` faults at once
    /// whatever the grace.
    #[serde(default)]
    pub joint_velocity_grace_ms: f64,
    /// Base angular speed that faults, rad/s (0.5..=30).
    pub max_base_ang_vel: f64,
    /// Fraction of the effort limits the runtime may command (0.05..=1).
    pub torque_limit_scale: f64,
}

impl SafetyConfig {
    /// The joint speed that faults at once, grace or not, rad/s:
    /// [`JOINT_VELOCITY_HARD_FACTOR`] × `max_joint_velocity`.
    pub fn hard_joint_velocity(&self) -> f64 {
        self.max_joint_velocity * JOINT_VELOCITY_HARD_FACTOR
    }
}

/// `[services]`: iceoryx2 service names (1..=255 bytes, printable, no spaces).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceNames {
    /// Robot low state (in).
    pub low_state: String,
    /// Ball state (in).
    pub ball_state: String,
    /// Joint command (out).
    pub joint_command: String,
    /// Runtime status (out).
    pub status: String,
    /// Operator commands: start, e-stop, reset (in).
    pub operator: String,
    /// What each tick consumed, for recording and bit-exact replay (out).
    pub tick_record: String,
    /// The simulator's ground truth (bk-sim only; the robot has none).
    pub sim_truth: String,
}

impl ServiceNames {
    /// The five services under one prefix: `{prefix}/low_state`, … (tests,
    /// benchmarks and parallel simulated robots that must not share services).
    pub fn under(prefix: &str) -> ServiceNames {
        ServiceNames {
            low_state: format!("{prefix}/low_state"),
            ball_state: format!("{prefix}/ball_state"),
            joint_command: format!("{prefix}/joint_command"),
            status: format!("{prefix}/status"),
            operator: format!("{prefix}/operator"),
            tick_record: format!("{prefix}/tick_record"),
            sim_truth: format!("{prefix}/sim_truth"),
        }
    }
}

/// `[realtime]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeConfig {
    /// Lock all memory at start-up.
    pub lock_memory: bool,
    /// SCHED_FIFO priority, 1..=99; 0 = default scheduler.
    pub sched_fifo_priority: u32,
    /// CPU to pin the control thread to.
    #[serde(default)]
    pub cpu: Option<u32>,
}

impl std::fmt::Display for RealtimeConfig {
    /// `mlockall true, SCHED_FIFO 80, cpu 2`; a priority of 0 reads `SCHED_FIFO
    /// off (default scheduler)`, no CPU `cpu unpinned`: the one way the
    /// runtime's and the bridge's plans and start-up lines name it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "mlockall {}, SCHED_FIFO ", self.lock_memory)?;
        match self.sched_fifo_priority {
            0 => write!(f, "off (default scheduler)")?,
            p => write!(f, "{p}")?,
        }
        write!(f, ", cpu {}", self.cpu_label())
    }
}

impl RealtimeConfig {
    /// The CPU it pins to, or `unpinned`.
    pub fn cpu_label(&self) -> String {
        self.cpu.map_or("unpinned".into(), |c| c.to_string())
    }
}

/// One `[[joints]]` override.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointOverride {
    /// Joint name (one of the 23).
    pub name: String,
    /// Stiffness, N·m/rad (0..=1000).
    pub kp: Option<f64>,
    /// Damping, N·m·s/rad (0..=100).
    pub kd: Option<f64>,
    /// Effort limit, N·m (0 < · ≤ the table's).
    pub effort_limit: Option<f64>,
    /// Lower position limit, rad (≥ the table's).
    pub lower: Option<f64>,
    /// Upper position limit, rad (≤ the table's).
    pub upper: Option<f64>,
}

/// `[g1_bridge]`: `bk-g1-bridge`, between the runtime's services and the
/// G1's DDS topics.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct G1BridgeConfig {
    /// DDS domain (0 on the robot; Unitree's simulator uses 1).
    pub domain: u32,
    /// Network interface towards the robot (its IPv4 addresses are the only
    /// ones DDS uses); absent: every interface.
    #[serde(default)]
    pub interface: Option<String>,
    /// The robot's IP address: `rt/lowstate` is accepted only from a DDS
    /// participant that advertises it (and, of those, only the first heard);
    /// absent: the first participant heard is the robot. A G1's locomotion
    /// computer is 192.168.123.161.
    #[serde(default)]
    pub robot_address: Option<String>,
    /// The robot's state topic.
    pub low_state_topic: String,
    /// The robot's command topic.
    pub low_cmd_topic: String,
    /// LowCmd send rate, Hz (Unitree's examples send at 500).
    pub send_hz: u32,
    /// No fresh joint command for this long: the bridge sends damping until
    /// commands resume and an operator reset, ms.
    pub command_timeout_ms: f64,
    /// No low state for this long: the bridge sends nothing, ms.
    pub state_timeout_ms: f64,
    /// Damping gain of the bridge's own damping, N·m·s/rad.
    pub damping_kd: f64,
    /// Stiffness holding the six wrist motors at 0 rad (left roll, pitch, yaw,
    /// right roll, pitch, yaw), N·m/rad.
    pub wrist_kp: [f64; 6],
    /// Their damping, N·m·s/rad.
    pub wrist_kd: [f64; 6],
    /// `[g1_bridge.remote]`.
    pub remote: RemoteMapping,
    /// `[g1_bridge.realtime]`: the bridge's loop thread, as `[realtime]` is
    /// the runtime's control thread (absent: the default scheduler, no
    /// locking, unpinned). On the robot it belongs beside the runtime's: the
    /// runtime's watchdog damps when the bridge's low state comes late.
    #[serde(default)]
    pub realtime: Option<RealtimeConfig>,
}

/// `[g1_bridge.remote]`: the wireless remote's button combinations (names:
/// r1 l1 start select r2 l2 f1 f2 a b x y up right down left) for the
/// operator's commands; a command fires when its whole combination becomes held.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteMapping {
    /// Leave damping: soft start, hold (unitree_rl_gym's deploy: start).
    pub reset: Vec<String>,
    /// Start the kick from the hold (the deploy's A).
    pub start: Vec<String>,
    /// Stop: damping (the deploy's select).
    pub stop: Vec<String>,
}

impl RemoteMapping {
    /// The key-word mask of a combination (validated names).
    pub fn mask(combo: &[String]) -> u16 {
        combo
            .iter()
            .filter_map(|n| bk_shared::unitree::Button::from_name(n))
            .fold(0, |m, b| m | b.mask())
    }
}

/// The whole deployment configuration.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeploymentConfig {
    /// `[robot]`.
    pub robot: RobotConfig,
    /// `[rates]`.
    pub rates: Rates,
    /// `[policy]`.
    pub policy: PolicyConfig,
    /// `[control]`.
    pub control: ControlConfig,
    /// `[watchdog]`.
    pub watchdog: WatchdogConfig,
    /// `[safety]`.
    pub safety: SafetyConfig,
    /// `[services]`.
    pub services: ServiceNames,
    /// `[realtime]`.
    pub realtime: RealtimeConfig,
    /// `[g1_bridge]` (the real robot's configuration has it; the simulator's need not).
    #[serde(default)]
    pub g1_bridge: Option<G1BridgeConfig>,
    /// `[[joints]]` overrides.
    #[serde(default)]
    pub joints: Vec<JointOverride>,
}

/// A path segment of a field, for locating it in the document.
#[derive(Clone, Copy)]
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// Validation context: the source text (for line numbers) and the first error.
struct Check<'a> {
    path: &'a str,
    doc: Option<toml_edit::Document<&'a str>>,
    text: &'a str,
}

impl<'a> Check<'a> {
    fn line_of(&self, segs: &[Seg<'_>]) -> usize {
        let Some(doc) = &self.doc else { return 1 };
        let mut item = doc.as_item();
        let mut best = 0;
        for s in segs {
            let next = match *s {
                Seg::Key(k) => item.get(k),
                Seg::Index(i) => item.get(i),
            };
            match next {
                Some(n) => {
                    item = n;
                    if let Some(sp) = n.span() {
                        best = sp.start;
                    }
                }
                None => break,
            }
        }
        line_at(self.text, best)
    }

    fn invalid(&self, segs: &[Seg<'_>], value: String, allowed: String) -> ConfigError {
        let field = segs
            .iter()
            .map(|s| match s {
                Seg::Key(k) => format!(".{k}"),
                Seg::Index(i) => format!("[{i}]"),
            })
            .collect::<String>()
            .trim_start_matches('.')
            .to_string();
        ConfigError::Invalid {
            path: self.path.to_string(),
            line: self.line_of(segs),
            field,
            value,
            allowed,
        }
    }

    fn range(
        &self,
        segs: &[Seg<'_>],
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<(), ConfigError> {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.invalid(
                segs,
                v.to_string(),
                format!("is out of range: allowed {lo} ..= {hi} {unit}"),
            ))
        }
    }
}

fn line_at(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// `message`, then the offending line of `text` so the field is named even when
/// the parser's message does not name it.
fn with_source_line(message: &str, text: &str, offset: usize) -> String {
    let start = text[..offset.min(text.len())]
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("").trim_end();
    if line.is_empty() {
        message.to_string()
    } else {
        format!("{message}\n  | {line}")
    }
}

fn column_at(text: &str, offset: usize) -> usize {
    let before = &text[..offset.min(text.len())];
    before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1
}

/// A `[realtime]` table at `at` (the runtime's, or the bridge's
/// `[g1_bridge.realtime]`): a SCHED_FIFO priority within 0..=99, a CPU
/// within 0..=1023.
fn validate_realtime(
    rt: &RealtimeConfig,
    at: &[Seg<'_>],
    c: &Check<'_>,
) -> Result<(), ConfigError> {
    let key = |k| {
        let mut p = at.to_vec();
        p.push(Seg::Key(k));
        p
    };
    c.range(
        &key("sched_fifo_priority"),
        rt.sched_fifo_priority as f64,
        0.0,
        99.0,
        "",
    )?;
    if let Some(cpu) = rt.cpu {
        c.range(&key("cpu"), cpu as f64, 0.0, 1023.0, "")?;
    }
    Ok(())
}

impl DeploymentConfig {
    /// Reads, parses and validates a configuration file; a relative policy path
    /// is resolved against the file's folder.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut cfg = Self::parse(&text, &path.display().to_string())?;
        if cfg.policy.path.is_relative() {
            let dir = path.parent().unwrap_or(Path::new("."));
            cfg.policy.path = dir.join(&cfg.policy.path);
        }
        Ok(cfg)
    }

    /// The shipped configuration for the real G1.
    pub fn embedded_g1() -> Self {
        Self::parse(G1_TOML, "configs/g1.toml")
            .expect("the shipped configs/g1.toml is valid (tested)")
    }

    /// Parses and validates TOML text; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, ConfigError> {
        let cfg: DeploymentConfig = toml::from_str(text).map_err(|e| {
            let at = e.span().map_or(0, |s| s.start);
            ConfigError::Parse {
                path: path.to_string(),
                line: line_at(text, at),
                column: column_at(text, at),
                message: with_source_line(e.message().trim(), text, at),
            }
        })?;
        let check = Check {
            path,
            doc: toml_edit::Document::parse(text).ok(),
            text,
        };
        cfg.validate(&check)?;
        Ok(cfg)
    }

    fn validate(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        use Seg::Key as K;
        self.validate_rates(c)?;
        self.validate_limits(c)?;
        self.validate_services(c)?;
        validate_realtime(&self.realtime, &[K("realtime")], c)?;
        if let Some(b) = &self.g1_bridge {
            self.validate_bridge(b, c)?;
        }
        self.validate_joints(c)
    }

    /// `[robot]`, `[rates]` and `[policy]`.
    fn validate_rates(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        use Seg::Key as K;
        if self.robot.model != MODEL_NAME {
            return Err(c.invalid(
                &[K("robot"), K("model")],
                format!("{:?}", self.robot.model),
                format!("must be {MODEL_NAME:?}, the joint table this build knows"),
            ));
        }
        let r = &self.rates;
        c.range(
            &[K("rates"), K("pd_hz")],
            r.pd_hz as f64,
            50.0,
            1000.0,
            "Hz",
        )?;
        c.range(
            &[K("rates"), K("policy_hz")],
            r.policy_hz as f64,
            1.0,
            r.pd_hz as f64,
            "Hz",
        )?;
        if !r.pd_hz.is_multiple_of(r.policy_hz) {
            return Err(c.invalid(
                &[K("rates"), K("policy_hz")],
                r.policy_hz.to_string(),
                format!("must divide rates.pd_hz = {}", r.pd_hz),
            ));
        }
        if self.policy.path.as_os_str().is_empty() {
            return Err(c.invalid(
                &[K("policy"), K("path")],
                "\"\"".into(),
                "must name a policy file".into(),
            ));
        }
        Ok(())
    }

    /// `[control]`, `[watchdog]` and `[safety]`: each value in its range.
    fn validate_limits(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let k = &self.control;
        c.range(
            &[K("control"), K("soft_start_s")],
            k.soft_start_s,
            0.0,
            10.0,
            "s",
        )?;
        c.range(
            &[K("control"), K("damping_kd")],
            k.damping_kd,
            0.0,
            50.0,
            "N·m·s/rad",
        )?;
        c.range(
            &[K("control"), K("max_target_step_rad")],
            k.max_target_step_rad,
            0.001,
            1.0,
            "rad",
        )?;
        let w = &self.watchdog;
        c.range(
            &[K("watchdog"), K("low_state_timeout_ms")],
            w.low_state_timeout_ms,
            1.0,
            1000.0,
            "ms",
        )?;
        c.range(
            &[K("watchdog"), K("ball_state_timeout_ms")],
            w.ball_state_timeout_ms,
            1.0,
            5000.0,
            "ms",
        )?;
        c.range(
            &[K("watchdog"), K("startup_timeout_s")],
            w.startup_timeout_s,
            0.1,
            600.0,
            "s",
        )?;
        let s = &self.safety;
        c.range(
            &[K("safety"), K("max_tilt_rad")],
            s.max_tilt_rad,
            0.1,
            1.57,
            "rad",
        )?;
        c.range(
            &[K("safety"), K("max_joint_velocity")],
            s.max_joint_velocity,
            1.0,
            40.0,
            "rad/s",
        )?;
        c.range(
            &[K("safety"), K("joint_velocity_grace_ms")],
            s.joint_velocity_grace_ms,
            0.0,
            50.0,
            "ms",
        )?;
        c.range(
            &[K("safety"), K("max_base_ang_vel")],
            s.max_base_ang_vel,
            0.5,
            30.0,
            "rad/s",
        )?;
        c.range(
            &[K("safety"), K("torque_limit_scale")],
            s.torque_limit_scale,
            0.05,
            1.0,
            "",
        )?;
        Ok(())
    }

    /// `[services]`: printable names, each different.
    fn validate_services(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let names = [
            ("low_state", &self.services.low_state),
            ("ball_state", &self.services.ball_state),
            ("joint_command", &self.services.joint_command),
            ("status", &self.services.status),
            ("operator", &self.services.operator),
            ("tick_record", &self.services.tick_record),
            ("sim_truth", &self.services.sim_truth),
        ];
        for (i, (key, name)) in names.iter().enumerate() {
            let ok = !name.is_empty()
                && name.len() <= 255
                && name.chars().all(|ch| ch.is_ascii_graphic());
            if !ok {
                return Err(c.invalid(
                    &[K("services"), K(key)],
                    format!("{name:?}"),
                    "must be 1..=255 printable ASCII characters without spaces".into(),
                ));
            }
            if let Some((other, _)) = names[..i].iter().find(|(_, n)| n == name) {
                return Err(c.invalid(
                    &[K("services"), K(key)],
                    format!("{name:?}"),
                    format!("must differ from services.{other}"),
                ));
            }
        }
        Ok(())
    }

    /// `[[joints]]`: G1 joints, each once, gains and limits within the table's.
    fn validate_joints(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        use Seg::{Index as I, Key as K};
        let mut seen = [false; NUM_JOINTS];
        for (i, o) in self.joints.iter().enumerate() {
            let at = |f: &'static str| [K("joints"), I(i), K(f)];
            let Some(t) = joint_index(&o.name) else {
                return Err(c.invalid(
                    &at("name"),
                    format!("{:?}", o.name),
                    format!(
                        "is not a G1 joint; allowed: {}",
                        JOINTS.iter().map(|j| j.name).collect::<Vec<_>>().join(", ")
                    ),
                ));
            };
            if std::mem::replace(&mut seen[t], true) {
                return Err(c.invalid(
                    &at("name"),
                    format!("{:?}", o.name),
                    "is overridden twice".into(),
                ));
            }
            let spec = &JOINTS[t];
            if let Some(v) = o.kp {
                c.range(&at("kp"), v, 0.0, 1000.0, "N·m/rad")?;
            }
            if let Some(v) = o.kd {
                c.range(&at("kd"), v, 0.0, 100.0, "N·m·s/rad")?;
            }
            if let Some(v) = o.effort_limit {
                let hi = spec.effort_limit as f64;
                if !(v > 0.0 && v <= hi) {
                    return Err(c.invalid(
                        &at("effort_limit"),
                        v.to_string(),
                        format!("is out of range: allowed 0 < effort_limit <= {hi} N·m ({}'s table limit)", spec.name),
                    ));
                }
            }
            let lower = o.lower.unwrap_or(spec.lower as f64);
            let upper = o.upper.unwrap_or(spec.upper as f64);
            if o.lower.is_some() {
                c.range(
                    &at("lower"),
                    lower,
                    spec.lower as f64,
                    spec.upper as f64,
                    "rad (within the table's limits)",
                )?;
            }
            if o.upper.is_some() {
                c.range(
                    &at("upper"),
                    upper,
                    spec.lower as f64,
                    spec.upper as f64,
                    "rad (within the table's limits)",
                )?;
            }
            if lower >= upper {
                let f = if o.upper.is_some() { "upper" } else { "lower" };
                return Err(c.invalid(
                    &at(f),
                    format!("{lower} ..= {upper}"),
                    "lower must be below upper".into(),
                ));
            }
            let q0 = spec.default_angle as f64;
            if !(lower..=upper).contains(&q0) {
                return Err(c.invalid(
                    &at(if o.lower.is_some() { "lower" } else { "upper" }),
                    format!("{lower} ..= {upper}"),
                    format!("must contain the default angle {q0} rad"),
                ));
            }
        }
        Ok(())
    }

    fn validate_bridge(&self, b: &G1BridgeConfig, c: &Check<'_>) -> Result<(), ConfigError> {
        use Seg::{Index as I, Key as K};
        let g = K("g1_bridge");
        if let Some(rt) = &b.realtime {
            validate_realtime(rt, &[g, K("realtime")], c)?;
        }
        c.range(&[g, K("domain")], b.domain as f64, 0.0, 232.0, "")?;
        if let Some(name) = &b.interface {
            let ok = !name.is_empty()
                && name.len() < 16
                && name.chars().all(|ch| ch.is_ascii_graphic() && ch != '/');
            if !ok {
                return Err(c.invalid(
                    &[g, K("interface")],
                    format!("{name:?}"),
                    "must be a network interface name (1..=15 printable characters, no '/')".into(),
                ));
            }
        }
        if let Some(a) = &b.robot_address
            && a.parse::<std::net::IpAddr>().is_err()
        {
            return Err(c.invalid(
                &[g, K("robot_address")],
                format!("{a:?}"),
                "must be an IP address such as \"192.168.123.161\"".into(),
            ));
        }
        for (key, topic) in [
            ("low_state_topic", &b.low_state_topic),
            ("low_cmd_topic", &b.low_cmd_topic),
        ] {
            if topic.is_empty() || !topic.chars().all(|ch| ch.is_ascii_graphic()) {
                return Err(c.invalid(
                    &[g, K(key)],
                    format!("{topic:?}"),
                    "must be a DDS topic name (printable ASCII, no spaces)".into(),
                ));
            }
        }
        if b.low_state_topic == b.low_cmd_topic {
            return Err(c.invalid(
                &[g, K("low_cmd_topic")],
                format!("{:?}", b.low_cmd_topic),
                "must differ from g1_bridge.low_state_topic".into(),
            ));
        }
        c.range(&[g, K("send_hz")], b.send_hz as f64, 50.0, 1000.0, "Hz")?;
        c.range(
            &[g, K("command_timeout_ms")],
            b.command_timeout_ms,
            5.0,
            1000.0,
            "ms",
        )?;
        c.range(
            &[g, K("state_timeout_ms")],
            b.state_timeout_ms,
            2.0,
            1000.0,
            "ms",
        )?;
        c.range(&[g, K("damping_kd")], b.damping_kd, 0.0, 50.0, "N·m·s/rad")?;
        for i in 0..6 {
            c.range(
                &[g, K("wrist_kp"), I(i)],
                b.wrist_kp[i],
                0.0,
                100.0,
                "N·m/rad",
            )?;
            c.range(
                &[g, K("wrist_kd"), I(i)],
                b.wrist_kd[i],
                0.0,
                10.0,
                "N·m·s/rad",
            )?;
        }
        let r = &b.remote;
        let combos = [("reset", &r.reset), ("start", &r.start), ("stop", &r.stop)];
        for (key, combo) in combos {
            let at = [g, K("remote"), K(key)];
            if combo.is_empty() {
                return Err(c.invalid(&at, "[]".into(), "must name at least one button".into()));
            }
            for name in combo {
                if bk_shared::unitree::Button::from_name(name).is_none() {
                    return Err(c.invalid(
                        &at,
                        format!("{name:?}"),
                        "is not a remote button; allowed: r1 l1 start select r2 l2 f1 f2 a b x y up right down left".into(),
                    ));
                }
            }
        }
        for (i, (ka, a)) in combos.iter().enumerate() {
            for (kb, b2) in &combos[..i] {
                if RemoteMapping::mask(a) == RemoteMapping::mask(b2) {
                    return Err(c.invalid(
                        &[g, K("remote"), K(ka)],
                        format!("{a:?}"),
                        format!("must differ from g1_bridge.remote.{kb}"),
                    ));
                }
            }
        }
        // The bridge's command watchdog must not fire before the runtime could
        // have sent a command: one PD period, with margin.
        let pd_ms = 1000.0 / self.rates.pd_hz as f64;
        if b.command_timeout_ms < 3.0 * pd_ms {
            return Err(c.invalid(
                &[g, K("command_timeout_ms")],
                b.command_timeout_ms.to_string(),
                format!(
                    "must be at least 3 PD periods ({} ms at rates.pd_hz = {})",
                    3.0 * pd_ms,
                    self.rates.pd_hz
                ),
            ));
        }
        Ok(())
    }

    /// The joint table with this configuration's overrides applied.
    pub fn joint_table(&self) -> [JointSpec; NUM_JOINTS] {
        let mut table = JOINTS;
        for o in &self.joints {
            // Validation guarantees the name is known.
            if let Some(t) = joint_index(&o.name) {
                let j = &mut table[t];
                if let Some(v) = o.kp {
                    j.kp = v as f32;
                }
                if let Some(v) = o.kd {
                    j.kd = v as f32;
                }
                if let Some(v) = o.effort_limit {
                    j.effort_limit = v as f32;
                }
                if let Some(v) = o.lower {
                    j.lower = v as f32;
                }
                if let Some(v) = o.upper {
                    j.upper = v as f32;
                }
            }
        }
        table
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(replace: &str, by: &str) -> String {
        assert!(G1_TOML.contains(replace), "{replace}");
        G1_TOML.replacen(replace, by, 1)
    }

    fn line_of(text: &str, needle: &str) -> usize {
        line_at(text, text.find(needle).unwrap())
    }

    fn err(text: &str) -> String {
        DeploymentConfig::parse(text, "test.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn shipped_files_load() {
        let g1 = DeploymentConfig::embedded_g1();
        assert_eq!(g1.rates.decimation(), 4);
        assert_eq!(g1.control.mode, ControlMode::DriverPd);
        assert_eq!(g1.realtime.cpu, Some(3));
        let sim = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").unwrap();
        assert_eq!(sim.realtime.sched_fifo_priority, 0);
        assert_ne!(sim.services.low_state, g1.services.low_state);
        assert_eq!(g1.joint_table(), JOINTS);
    }

    #[test]
    fn out_of_range_names_file_line_field_and_range() {
        let t = with("max_tilt_rad = 1.0", "max_tilt_rad = 2.5");
        let e = err(&t);
        let line = line_of(&t, "max_tilt_rad = 2.5");
        assert_eq!(
            e,
            format!(
                "test.toml:{line}: safety.max_tilt_rad = 2.5: is out of range: allowed 0.1 ..= 1.57 rad"
            )
        );
    }

    #[test]
    fn the_joint_speed_grace_is_checked_and_defaults_to_none() {
        let t = with(
            "joint_velocity_grace_ms = 15.0",
            "joint_velocity_grace_ms = 80.0",
        );
        let line = line_of(&t, "joint_velocity_grace_ms = 80");
        assert_eq!(
            err(&t),
            format!(
                "test.toml:{line}: safety.joint_velocity_grace_ms = 80: is out of range: allowed 0 ..= 50 ms"
            )
        );
        let none = with("joint_velocity_grace_ms = 15.0\n", "");
        let cfg = DeploymentConfig::parse(&none, "test.toml").unwrap();
        assert_eq!(cfg.safety.joint_velocity_grace_ms, 0.0);
        assert_eq!(
            DeploymentConfig::embedded_g1()
                .safety
                .joint_velocity_grace_ms,
            15.0
        );
    }

    #[test]
    fn the_bridge_section_is_checked() {
        let g1 = DeploymentConfig::embedded_g1();
        let b = g1
            .g1_bridge
            .as_ref()
            .expect("g1.toml configures the bridge");
        assert_eq!(b.domain, 0);
        assert_eq!(b.low_cmd_topic, "rt/lowcmd");
        assert_eq!(RemoteMapping::mask(&b.remote.start), 1 << 8, "A");
        assert_eq!(RemoteMapping::mask(&b.remote.reset), 1 << 2, "start");
        let t = with("command_timeout_ms = 50.0", "command_timeout_ms = 10.0");
        let e = err(&t);
        assert!(
            e.starts_with(&format!(
                "test.toml:{}: g1_bridge.command_timeout_ms = 10: must be at least 3 PD periods",
                line_of(&t, "command_timeout_ms = 10.0")
            )),
            "{e}"
        );
        let t = with(
            "# robot_address = \"192.168.123.161\"",
            "robot_address = \"192.168.123.1611\"",
        );
        assert_eq!(
            err(&t),
            format!(
                "test.toml:{}: g1_bridge.robot_address = \"192.168.123.1611\": must be an IP address such as \"192.168.123.161\"",
                line_of(&t, "robot_address = \"192.168.123.1611\"")
            )
        );
        let t = with("# robot_address = ", "robot_address = ");
        assert_eq!(
            DeploymentConfig::parse(&t, "test.toml")
                .unwrap()
                .g1_bridge
                .unwrap()
                .robot_address
                .as_deref(),
            Some("192.168.123.161")
        );
        // The bridge's loop at the runtime's priority, on a core of its own.
        let rt = b
            .realtime
            .expect("g1.toml sets the bridge's real-time settings");
        assert_eq!((rt.sched_fifo_priority, rt.cpu), (80, Some(2)));
        assert!(rt.lock_memory);
        assert_eq!(rt.to_string(), "mlockall true, SCHED_FIFO 80, cpu 2");
        let plain = RealtimeConfig {
            lock_memory: false,
            sched_fifo_priority: 0,
            cpu: None,
        };
        assert_eq!(
            plain.to_string(),
            "mlockall false, SCHED_FIFO off (default scheduler), cpu unpinned"
        );
        let t = with(
            "sched_fifo_priority = 80\ncpu = 2",
            "sched_fifo_priority = 120\ncpu = 2",
        );
        let e = err(&t);
        assert!(
            e.starts_with(&format!(
                "test.toml:{}: g1_bridge.realtime.sched_fifo_priority = 120: is out of range",
                line_of(&t, "sched_fifo_priority = 120")
            )),
            "{e}"
        );
        let t = with("stop = [\"select\"]", "stop = [\"selekt\"]");
        let e = err(&t);
        assert!(
            e.contains("g1_bridge.remote.stop = \"selekt\": is not a remote button"),
            "{e}"
        );
        let t = with("stop = [\"select\"]", "stop = [\"a\"]");
        assert!(err(&t).contains("must differ from g1_bridge.remote.start"));
        let t = with("wrist_kd = [0.2, 0.2,", "wrist_kd = [0.2, 20.0,");
        assert!(
            err(&t).contains("g1_bridge.wrist_kd[1] = 20: is out of range"),
            "{}",
            err(&t)
        );
        let t = with(
            "low_cmd_topic = \"rt/lowcmd\"",
            "low_cmd_topic = \"rt/lowstate\"",
        );
        assert!(err(&t).contains("must differ from g1_bridge.low_state_topic"));
        let t = with("interface = \"eth0\"", "interface = \"a/b\"");
        assert!(err(&t).contains("g1_bridge.interface"));
        // Optional: the simulator's file has none.
        let sim = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").unwrap();
        assert!(sim.g1_bridge.is_none());
    }

    #[test]
    fn rates_must_divide() {
        let t = with("policy_hz = 50", "policy_hz = 60");
        let e = err(&t);
        assert!(
            e.ends_with("rates.policy_hz = 60: must divide rates.pd_hz = 200"),
            "{e}"
        );
        assert!(
            e.starts_with(&format!("test.toml:{}:", line_of(&t, "policy_hz = 60"))),
            "{e}"
        );
    }

    #[test]
    fn unknown_field_and_wrong_type_are_parse_errors_with_line() {
        let t = with(
            "max_tilt_rad = 1.0",
            "max_tilt_rad = 1.0\nmax_tilt_deg = 50.0",
        );
        let e = err(&t);
        let line = line_of(&t, "max_tilt_deg");
        assert!(e.starts_with(&format!("test.toml:{line}:")), "{e}");
        assert!(e.contains("max_tilt_deg"), "{e}");
        let t = with("pd_hz = 200", "pd_hz = \"fast\"");
        let e = err(&t);
        assert!(
            e.starts_with(&format!("test.toml:{}:9:", line_of(&t, "\"fast\""))),
            "{e}"
        );
        assert!(e.contains("expected u32\n  | pd_hz = \"fast\""), "{e}");
        let t = with("[watchdog]\n", "[watchdog]\nlow_state_timeout = 1\n");
        assert!(err(&t).contains("low_state_timeout"));
        // a missing section
        let t = G1_TOML.replace("[robot]\n", "[robot_]\n");
        assert!(err(&t).contains("robot"), "{}", err(&t));
    }

    #[test]
    fn joint_overrides_are_checked_and_applied() {
        let base = G1_TOML.to_string();
        let ok = format!(
            "{base}\n[[joints]]\nname = \"left_knee_joint\"\nkp = 180.0\neffort_limit = 120.0\nupper = 2.0\n"
        );
        let cfg = DeploymentConfig::parse(&ok, "t.toml").unwrap();
        let t = cfg.joint_table();
        assert_eq!(
            (t[3].kp, t[3].effort_limit, t[3].upper, t[3].kd),
            (180.0, 120.0, 2.0, 5.0)
        );
        assert_eq!(t[9], JOINTS[9]);

        let bad = format!(
            "{base}\n[[joints]]\nname = \"left_knee_joint\"\n\n[[joints]]\nname = \"left_wrist_roll_joint\"\nkp = 1.0\n"
        );
        let e = err(&bad);
        assert!(
            e.starts_with(&format!(
                "test.toml:{}: joints[1].name = \"left_wrist_roll_joint\": is not a G1 joint",
                line_of(&bad, "\"left_wrist_roll_joint\"")
            )),
            "{e}"
        );
        let wider =
            format!("{base}\n[[joints]]\nname = \"left_knee_joint\"\neffort_limit = 150.0\n");
        let e = err(&wider);
        assert!(
            e.contains(
                "joints[0].effort_limit = 150: is out of range: allowed 0 < effort_limit <= 139"
            ),
            "{e}"
        );
        let inverted =
            format!("{base}\n[[joints]]\nname = \"waist_roll_joint\"\nlower = 0.3\nupper = 0.2\n");
        assert!(err(&inverted).contains("lower must be below upper"));
        let twice = format!(
            "{base}\n[[joints]]\nname = \"waist_roll_joint\"\n[[joints]]\nname = \"waist_roll_joint\"\n"
        );
        assert!(err(&twice).contains("joints[1].name = \"waist_roll_joint\": is overridden twice"));
        let excludes_default =
            format!("{base}\n[[joints]]\nname = \"left_knee_joint\"\nlower = 0.5\n");
        assert!(err(&excludes_default).contains("must contain the default angle 0.3"));
    }

    #[test]
    fn services_must_be_distinct_and_valid() {
        let t = with(
            "ball_state = \"bk/g1/ball_state\"",
            "ball_state = \"bk/g1/low_state\"",
        );
        assert!(err(&t).contains(
            "services.ball_state = \"bk/g1/low_state\": must differ from services.low_state"
        ));
        let t = with("status = \"bk/runtime/status\"", "status = \"has space\"");
        assert!(err(&t).contains("services.status"));
    }

    #[test]
    fn services_under_a_prefix_are_distinct() {
        let s = ServiceNames::under("bk/test");
        assert_eq!(s.low_state, "bk/test/low_state");
        let all = [
            &s.low_state,
            &s.ball_state,
            &s.joint_command,
            &s.status,
            &s.operator,
        ];
        for (i, a) in all.iter().enumerate() {
            assert!(all[i + 1..].iter().all(|b| a != b));
        }
    }

    #[test]
    fn wrong_model_is_refused() {
        let t = with("model = \"g1_29dof_anneal_23dof\"", "model = \"g1_23dof\"");
        let e = err(&t);
        assert!(
            e.contains("robot.model = \"g1_23dof\": must be \"g1_29dof_anneal_23dof\""),
            "{e}"
        );
    }

    #[test]
    fn load_resolves_policy_path_and_reports_io() {
        let dir = std::env::temp_dir().join(format!("bk-config-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("g1.toml");
        std::fs::write(&p, G1_TOML).unwrap();
        let cfg = DeploymentConfig::load(&p).unwrap();
        assert_eq!(cfg.policy.path, dir.join("../../policies/banana_kick.bkp"));
        let e = DeploymentConfig::load(dir.join("absent.toml")).unwrap_err();
        assert!(matches!(e, ConfigError::Io { .. }));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
