//! The bridge process: one loop that polls the DDS reader and the runtime's
//! services every [`POLL`] and sends a `LowCmd_` at the configured rate.
//!
//! `LowState_` → check, map → the runtime's low-state service (each frame as
//! it arrives, so the added latency is at most one poll); the remote's button
//! combinations → the operator service; the runtime's newest joint command →
//! `LowCmd_` at `send_hz` from an absolute schedule ([`crate::translate`]
//! decides what, including its own damping).

use crate::dds::{ControllerSide, DdsError, Frame, participant};
use crate::translate::{Bridge, Counters, Settings};
use bk_firmware_config::{DeploymentConfig, G1BridgeConfig};
use bk_runtime::clock::monotonic_ns;
use bk_runtime::ipc::{IpcError, create_node, publisher, subscriber_with_buffer};
use bk_shared::ipc::{JointCommand, LowState, OperatorAction, OperatorCommand};
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How often the loop looks for new input.
pub const POLL: Duration = Duration::from_micros(100);

/// Why the bridge stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The configuration has no `[g1_bridge]` section.
    #[error("the configuration has no [g1_bridge] section (see firmware-config/configs/g1.toml)")]
    NoSection,
    /// `robot_address` is not an IP address.
    #[error("robot address {0:?}: expected an IP address such as 192.168.123.161")]
    RobotAddress(String),
    /// DDS.
    #[error(transparent)]
    Dds(#[from] DdsError),
    /// iceoryx2.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// What a run did, printed as JSON at exit.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// The bridge's counters.
    pub counters: Counters,
    /// `LowCmd_` write errors.
    pub write_errors: u64,
    /// Most remote endpoints matched at once: (state writers, command readers).
    pub matched: (usize, usize),
    /// Seconds run.
    pub seconds: f64,
    /// What each real-time step did (`[g1_bridge.realtime]`; empty without it).
    pub realtime: Vec<String>,
}

/// Overrides of the configuration from the command line.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Another domain.
    pub domain: Option<u32>,
    /// Another interface (`""`: every interface).
    pub interface: Option<String>,
    /// Another robot address (`""`: the first participant heard).
    pub robot_address: Option<String>,
}

/// The bridge section with the overrides applied.
pub fn bridge_config(cfg: &DeploymentConfig, o: &Overrides) -> Result<G1BridgeConfig, BridgeError> {
    let mut b = cfg.g1_bridge.clone().ok_or(BridgeError::NoSection)?;
    if let Some(d) = o.domain {
        b.domain = d;
    }
    if let Some(i) = &o.interface {
        b.interface = (!i.is_empty()).then(|| i.clone());
    }
    if let Some(a) = &o.robot_address {
        b.robot_address = (!a.is_empty()).then(|| a.clone());
    }
    robot_ip(&b)?; // an override is checked before anything starts
    Ok(b)
}

/// `robot_address` as an IP address (`None`: the first participant heard).
fn robot_ip(b: &G1BridgeConfig) -> Result<Option<IpAddr>, BridgeError> {
    b.robot_address
        .as_deref()
        .map(|a| a.parse().map_err(|_| BridgeError::RobotAddress(a.into())))
        .transpose()
}

/// Which `rt/lowstate` writers advertise the robot's address, judged once
/// each from discovery.
struct Admission {
    address: Option<IpAddr>,
    judged: Vec<(u64, bool)>,
}

impl Admission {
    /// Whether `writer` may be the robot; `None` while discovery has not told
    /// where it is (its next frame asks again).
    fn admissible(&mut self, writer: u64, dds: &ControllerSide) -> Option<bool> {
        let Some(a) = self.address else {
            return Some(true);
        };
        if let Some(&(_, ok)) = self.judged.iter().find(|(w, _)| *w == writer) {
            return Some(ok);
        }
        let seen = dds.state_writer_addresses(writer);
        if seen.is_empty() {
            return None;
        }
        let ok = seen.contains(&a);
        if !ok {
            tracing::warn!("rt/lowstate from {seen:?}, not the robot's address {a}: refused");
        }
        self.judged.push((writer, ok));
        Some(ok)
    }
}

/// What the bridge would do with `b` (`bk-g1-bridge --dry-run`): its DDS
/// side, the runtime's services it bridges, its rates and timeouts, and the
/// real-time settings of its loop.
pub fn plan(cfg: &DeploymentConfig, b: &G1BridgeConfig) -> String {
    let s = &cfg.services;
    let rt = match &b.realtime {
        Some(r) => r.to_string(),
        None => "none ([g1_bridge.realtime] absent: default scheduler, unpinned)".into(),
    };
    format!(
        "DDS: domain {}, interface {}, robot {}\n\
         in:  {} → {} (CRC-checked, 29 motors → 23 joints); remote → {}\n\
         out: {} → {} at {} Hz\n\
         timeouts: no command for {} ms → the bridge damps (kd {}); no state for {} ms → silent\n\
         realtime (the bridge's loop and the DDS threads it starts): {rt}\n",
        b.domain,
        b.interface.as_deref().unwrap_or("(all)"),
        b.robot_address
            .as_deref()
            .unwrap_or("(the first participant heard)"),
        b.low_state_topic,
        s.low_state,
        s.operator,
        s.joint_command,
        b.low_cmd_topic,
        b.send_hz,
        b.command_timeout_ms,
        b.damping_kd,
        b.state_timeout_ms,
    )
}

/// Applies `[g1_bridge.realtime]` to the calling thread (and `mlockall` to
/// the process), logging each step's outcome; without the privilege it
/// warns and goes on, as the runtime does.
pub fn apply_realtime(b: &G1BridgeConfig) -> Vec<String> {
    let Some(rt) = &b.realtime else {
        return Vec::new();
    };
    let lines = bk_runtime::realtime::apply(rt).lines(rt);
    for line in &lines {
        if line.contains("failed") {
            tracing::warn!("{line}");
        } else {
            tracing::info!("{line}");
        }
    }
    lines
}

/// Runs the bridge until `stop`. The real-time settings are applied first,
/// on this thread, so the DDS participant's threads, started after, inherit
/// them.
pub fn run(
    cfg: &DeploymentConfig,
    b: &G1BridgeConfig,
    stop: &AtomicBool,
) -> Result<Report, BridgeError> {
    let realtime = apply_realtime(b);
    let dp = participant(b.domain, b.interface.as_deref())?;
    let mut dds = ControllerSide::new(dp, &b.low_state_topic, &b.low_cmd_topic)?;
    let node = create_node(&format!("bk_g1_bridge_{}", std::process::id()))?;
    let states = publisher::<LowState>(&node, &cfg.services.low_state)?;
    let operator = publisher::<OperatorCommand>(&node, &cfg.services.operator)?;
    let commands = subscriber_with_buffer::<JointCommand>(&node, &cfg.services.joint_command, 16)?;
    let console = subscriber_with_buffer::<OperatorCommand>(&node, &cfg.services.operator, 16)?;
    let mut bridge = Bridge::new(Settings::from_config(b));
    let period = 1_000_000_000 / b.send_hz as u64;
    let start = monotonic_ns();
    let mut next = start + period;
    let mut frames: Vec<(Frame, u64)> = Vec::with_capacity(64);
    let mut operator_seq = 0u64;
    let mut write_errors = 0u64;
    let mut was = None;
    let mut matched = (0, 0);
    let mut next_discovery = start;
    let mut admission = Admission {
        address: robot_ip(b)?,
        judged: Vec::new(),
    };
    while !stop.load(Ordering::Relaxed) {
        frames.clear();
        dds.take_states(&mut frames);
        for (f, writer) in &frames {
            let now = monotonic_ns();
            let admissible = admission.admissible(*writer, &dds);
            if !bridge.from_robot(*writer, admissible) {
                if bridge.counters().foreign_states == 1 {
                    tracing::warn!(
                        "rt/lowstate from a second participant: dropped; damping until an operator reset"
                    );
                }
                continue;
            }
            match bridge.on_low_state(&f.0, now) {
                Ok(fw) => {
                    let _ = states.send_copy(fw.state);
                    if let Some(a) = fw.operator {
                        let mut c = OperatorCommand::new(a);
                        c.sequence = operator_seq;
                        c.timestamp_ns = now;
                        operator_seq += 1;
                        let _ = operator.send_copy(c);
                        tracing::info!("remote: {a:?}");
                    }
                }
                Err(why) => tracing::debug!("LowState_ dropped: {why:?}"),
            }
        }
        while let Ok(Some(c)) = commands.receive() {
            bridge.on_joint_command(c.payload(), monotonic_ns());
        }
        while let Ok(Some(c)) = console.receive() {
            if let Some(a) = OperatorAction::from_code(c.payload().action) {
                bridge.on_operator(a);
            }
        }
        let now = monotonic_ns();
        if now >= next {
            // Skip missed slots rather than bursting.
            next += period * ((now - next) / period + 1);
            let sending = bridge.sending(now);
            if was != Some(sending) {
                tracing::info!("sending: {sending:?}");
                was = Some(sending);
            }
            if let Some(cmd) = bridge.tick(now)
                && dds.send(Frame(cmd.to_cdr().to_vec())).is_err()
            {
                write_errors += 1;
            }
        }
        if now >= next_discovery {
            next_discovery = now + 500_000_000;
            let m = dds.matched();
            if m != matched {
                tracing::info!(
                    "matched: {} LowState_ writers, {} LowCmd_ readers",
                    m.0,
                    m.1
                );
            }
            matched = (matched.0.max(m.0), matched.1.max(m.1));
        }
        let wait = next
            .saturating_sub(monotonic_ns())
            .min(POLL.as_nanos() as u64);
        std::thread::sleep(Duration::from_nanos(wait));
    }
    Ok(Report {
        counters: bridge.counters(),
        write_errors,
        matched,
        seconds: (monotonic_ns() - start) as f64 * 1e-9,
        realtime,
    })
}
