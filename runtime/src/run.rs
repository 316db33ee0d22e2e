//! Start-up (load and verify everything, preallocate) and the control loop that
//! drives the [`Controller`] on absolute deadlines through the [`Inputs`] /
//! [`Outputs`] / [`Clock`] traits — the same loop for live operation and replay.

use crate::clock::{Clock, MonotonicClock, Schedule};
use crate::controller::{Controller, ControllerConfig};
use crate::ipc::{Inputs, IpcError, LiveInputs, LockstepClock, Outputs, spawn_publisher};
use crate::policy::{FrozenPolicy, PolicyLoadError};
use crate::realtime;
use crate::tick_record;
use bk_firmware_config::{ConfigError, DeploymentConfig};
use bk_shared::ipc::RuntimeMode;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Why the runtime would not start.
#[derive(Debug, thiserror::Error)]
pub enum StartupError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The policy file is missing, corrupt or for another layout.
    #[error(transparent)]
    Policy(#[from] PolicyLoadError),
    /// A service could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Everything verified and allocated before the first tick.
#[derive(Debug)]
pub struct Prepared {
    /// The deployment configuration.
    pub config: DeploymentConfig,
    /// Where it came from.
    pub config_path: PathBuf,
    /// The policy file used.
    pub policy_path: PathBuf,
    /// The verified policy.
    pub policy: FrozenPolicy,
    /// The controller's settings.
    pub controller: ControllerConfig,
}

/// Loads and verifies the configuration and the policy (`policy_override`
/// replaces the configuration's policy path).
pub fn prepare(
    config_path: &Path,
    policy_override: Option<&Path>,
) -> Result<Prepared, StartupError> {
    let config = DeploymentConfig::load(config_path)?;
    let policy_path = policy_override.map_or_else(|| config.policy.path.clone(), Path::to_path_buf);
    let policy = FrozenPolicy::load(&policy_path)?;
    let controller = ControllerConfig::from_deployment(&config);
    Ok(Prepared {
        config,
        config_path: config_path.to_path_buf(),
        policy_path,
        policy,
        controller,
    })
}

/// The plan `--dry-run` prints.
pub fn plan(p: &Prepared) -> String {
    let c = &p.controller;
    let s = &p.config.services;
    let rt = &p.config.realtime;
    let reference = p.policy.reference();
    format!(
        "config: {}\npolicy: {} (widths {:?}, action origin {:?}, scale {}, reference {} frames at {} Hz, layout hash {:#018x})\n\
         rates: PD {} Hz (period {} ns), policy every {} ticks\n\
         control: {:?}; soft start {} ticks; damping kd {}; target step <= {} rad/tick; torque scale {}; auto start {}\n\
         watchdog: low state stale after {} ticks, ball state after {} ticks\n\
         safety: tilt <= {} rad, |qd| over {} rad/s for at most {} ticks in a row and never over {} rad/s, |w| <= {} rad/s\n\
         services: in {} {} {}; out {} {}\n\
         realtime: {}\n",
        p.config_path.display(),
        p.policy_path.display(),
        p.policy.widths(),
        p.policy.action_origin(),
        p.policy.action_scale(),
        reference.len(),
        p.policy.reference_rate_hz(),
        bk_shared::LAYOUT_HASH,
        p.config.rates.pd_hz,
        c.tick_period_ns,
        c.decimation,
        c.mode,
        c.soft_start_ticks,
        c.damping_kd,
        c.max_target_step,
        c.torque_scale,
        c.auto_start,
        c.low_state_stale_ticks,
        c.ball_state_stale_ticks,
        c.max_tilt_rad,
        c.max_joint_velocity,
        c.joint_velocity_grace_ticks,
        c.hard_joint_velocity,
        c.max_base_ang_vel,
        s.low_state,
        s.ball_state,
        s.operator,
        s.joint_command,
        s.status,
        rt,
    ) + &bridge_plan(&p.config)
}

/// The bridge's part of the plan, when the configuration has a `[g1_bridge]`.
fn bridge_plan(cfg: &bk_firmware_config::DeploymentConfig) -> String {
    let Some(b) = &cfg.g1_bridge else {
        return "g1 bridge: none configured (simulator: bk-sim serves the services)\n".into();
    };
    let s = &cfg.services;
    let r = &b.remote;
    format!(
        "g1 bridge (bk-g1-bridge): DDS domain {}, interface {}; {} (LowState_, CRC checked) -> {}; {} -> {} (LowCmd_, CRC, mode_machine echoed) at {} Hz; \
         wrists held at 0 rad kp {:?} kd {:?}\n\
         g1 bridge watchdog: no joint command for {} ms -> damping kd {} until commands resume and a reset; no LowState for {} ms -> sends nothing\n\
         g1 remote -> {}: reset {:?}, start {:?}, stop {:?}\n\
         g1 bridge realtime: {}\n\
         start order: robot in debug mode (L2+R2), bk-g1-bridge, ball perception (or bk-ball), bk-runtime; remote reset = soft start, start = kick, stop = damping\n",
        b.domain,
        b.interface.as_deref().unwrap_or("(all)"),
        b.low_state_topic,
        s.low_state,
        s.joint_command,
        b.low_cmd_topic,
        b.send_hz,
        b.wrist_kp,
        b.wrist_kd,
        b.command_timeout_ms,
        b.damping_kd,
        b.state_timeout_ms,
        s.operator,
        r.reset,
        r.start,
        r.stop,
        b.realtime.map_or(
            "none ([g1_bridge.realtime] absent: default scheduler, unpinned)".to_string(),
            |rt| rt.to_string()
        ),
    )
}

/// A histogram of durations with 1 µs bins up to 50 ms (preallocated; recording
/// does not allocate).
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    bins: Vec<u32>,
    overflow: u64,
    count: u64,
    max_ns: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            bins: vec![0; 50_000],
            overflow: 0,
            count: 0,
            max_ns: 0,
        }
    }
}

impl LatencyHistogram {
    /// Records one duration.
    pub fn record(&mut self, ns: u64) {
        let us = (ns / 1000) as usize;
        match self.bins.get_mut(us) {
            Some(b) => *b = b.saturating_add(1),
            None => self.overflow += 1,
        }
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Largest duration, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// Upper edge (µs) of the bin holding quantile `q`.
    pub fn quantile_us(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let target = ((q * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, b) in self.bins.iter().enumerate() {
            seen += *b as u64;
            if seen >= target {
                return i as u64 + 1;
            }
        }
        self.max_ns.div_ceil(1000)
    }

    /// `p50 … max` in µs.
    pub fn summary(&self) -> String {
        format!(
            "p50 {} us, p99 {} us, p99.9 {} us, max {:.1} us ({} samples)",
            self.quantile_us(0.50),
            self.quantile_us(0.99),
            self.quantile_us(0.999),
            self.max_ns as f64 / 1e3,
            self.count
        )
    }
}

/// How the loop ended, with its timing.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that missed their deadline.
    pub overruns: u64,
    /// How late each tick woke after its deadline.
    pub wake_latency: LatencyHistogram,
    /// How long each tick's work took (poll, tick, publish).
    pub tick_work: LatencyHistogram,
    /// Mode at the end.
    pub final_mode: RuntimeMode,
    /// Fault bits at the end.
    pub faults: u32,
    /// What put the controller into damping, if a fault did.
    pub trip: bk_shared::ipc::fault::Trip,
    /// Low states the controller refused, by reason.
    pub rejected: crate::controller::RejectedStates,
}

/// When the loop stops.
#[derive(Clone, Copy, Debug)]
pub struct RunLimits {
    /// Stop after this many ticks (tests, benchmarks).
    pub max_ticks: Option<u64>,
    /// Ticks of damping after a stop request before returning.
    pub shutdown_ticks: u32,
}

/// Runs the controller on absolute deadlines until `stop` (then `shutdown_ticks`
/// of damping) or `max_ticks`. Allocation-free per tick. Each tick's
/// [`TickRecord`](bk_shared::ipc::TickRecord) goes to `outputs` with its
/// command, so a recording replays through this same loop ([`crate::replay`]).
pub fn run_loop(
    controller: &mut Controller,
    clock: &mut impl Clock,
    inputs: &mut impl Inputs,
    outputs: &mut impl Outputs,
    stop: &AtomicBool,
    limits: RunLimits,
    report: &mut RunReport,
) {
    let period = controller.config().tick_period_ns;
    let policy_crc = controller.policy_checksum();
    let mut schedule = Schedule::new(clock.now_ns() + period, period);
    let mut shutdown_left: Option<u32> = None;
    let mut prev_work = 0;
    loop {
        let deadline = schedule.next_deadline();
        clock.sleep_until_ns(deadline);
        let tick_scope = crate::alloc_watch::TickScope::enter();
        let woke = clock.now_ns();
        report.wake_latency.record(woke.saturating_sub(deadline));
        let polled = inputs.poll(woke);
        if shutdown_left.is_none() && stop.load(Ordering::Relaxed) {
            controller.enter_damping(0);
            shutdown_left = Some(limits.shutdown_ticks);
        }
        let (command, status) = controller.tick(&polled);
        let record = tick_record::record_of(
            status.sequence,
            deadline,
            &polled,
            prev_work,
            shutdown_left.is_some(),
            policy_crc,
        );
        outputs.publish(&record, command, status);
        let done = clock.now_ns();
        let work = done.saturating_sub(woke);
        prev_work = work;
        drop(tick_scope);
        report.tick_work.record(work);
        schedule.complete(done);
        controller.record_timing(work.min(u32::MAX as u64) as u32, schedule.overruns());
        report.ticks += 1;
        if let Some(left) = shutdown_left.as_mut() {
            if *left == 0 {
                break;
            }
            *left -= 1;
        }
        if limits.max_ticks.is_some_and(|m| report.ticks >= m) {
            break;
        }
    }
    report.overruns = schedule.overruns();
    report.final_mode = controller.mode();
    report.faults = controller.faults();
    report.trip = controller.trip();
    report.rejected = controller.rejected_states();
}

impl RunReport {
    /// An empty report with its histograms allocated.
    pub fn new() -> RunReport {
        RunReport {
            ticks: 0,
            overruns: 0,
            wake_latency: LatencyHistogram::default(),
            tick_work: LatencyHistogram::default(),
            final_mode: RuntimeMode::Init,
            faults: 0,
            trip: bk_shared::ipc::fault::Trip::NONE,
            rejected: crate::controller::RejectedStates::default(),
        }
    }
}

impl Default for RunReport {
    fn default() -> Self {
        RunReport::new()
    }
}

/// Opens the services, applies the real-time settings and runs live until
/// `stop` is set (SIGINT/SIGTERM in the binary) or `max_ticks`.
pub fn run_live(
    prepared: Prepared,
    stop: Arc<AtomicBool>,
    max_ticks: Option<u64>,
) -> Result<RunReport, StartupError> {
    run_live_with(prepared, stop, max_ticks, LiveClock::Monotonic)
}

/// Which clock a live run keeps time by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LiveClock {
    /// `CLOCK_MONOTONIC` (the robot).
    Monotonic,
    /// The simulator's time, in lock-step with `bk-sim --lockstep` ([`LockstepClock`]).
    Lockstep,
}

/// [`run_live`] on a chosen clock.
pub fn run_live_with(
    prepared: Prepared,
    stop: Arc<AtomicBool>,
    max_ticks: Option<u64>,
    clock: LiveClock,
) -> Result<RunReport, StartupError> {
    let services = &prepared.config.services;
    let pid = std::process::id();
    let publisher_stop = Arc::new(AtomicBool::new(false));
    let (mut outbox, publisher, stats) = spawn_publisher(
        services,
        &format!("bk_runtime_pub_{pid}"),
        publisher_stop.clone(),
    )?;
    // The receiver thread starts before the real-time settings, so it runs
    // at the ordinary priority on any core (not pinned beside the control
    // thread, which spins while it waits for its answer).
    let mut inputs = LiveInputs::open(services, &format!("bk_runtime_{pid}"))?;
    if clock == LiveClock::Lockstep {
        // The simulator waits for this tick's command: every tick must see
        // the state it published, however long the receiver takes.
        inputs.wait = LockstepClock::PATIENCE;
    }
    inputs.connect();
    let rt = realtime::apply(&prepared.config.realtime);
    for line in rt.lines(&prepared.config.realtime) {
        if line.contains("failed") {
            tracing::warn!("{line}");
        } else {
            tracing::info!("{line}");
        }
    }
    let period = prepared.controller.tick_period_ns;
    let mut controller = Controller::new(prepared.controller, prepared.policy);
    let mut report = RunReport::new();
    let limits = RunLimits {
        max_ticks,
        shutdown_ticks: 100,
    };
    tracing::info!("control loop starting ({clock:?} clock)");
    match clock {
        LiveClock::Monotonic => run_loop(
            &mut controller,
            &mut MonotonicClock,
            &mut inputs,
            &mut outbox,
            &stop,
            limits,
            &mut report,
        ),
        LiveClock::Lockstep => {
            let mut c = LockstepClock::open(
                services,
                &format!("bk_runtime_clock_{pid}"),
                period,
                stop.clone(),
            )?;
            inputs.connect();
            run_loop(
                &mut controller,
                &mut c,
                &mut inputs,
                &mut outbox,
                &stop,
                limits,
                &mut report,
            )
        }
    }
    publisher_stop.store(true, Ordering::Release);
    publisher.thread().unpark();
    let _ = publisher.join();
    tracing::info!(
        ticks = report.ticks,
        overruns = report.overruns,
        published = stats.published.load(Ordering::Relaxed),
        dropped = stats.dropped.load(Ordering::Relaxed),
        send_errors = stats.send_errors.load(Ordering::Relaxed),
        receive_errors = inputs.receive_errors(),
        rejected_low_states = ?report.rejected,
        tick_allocations = crate::alloc_watch::tick_allocations(),
        "control loop stopped; wake latency {}; tick work {}",
        report.wake_latency.summary(),
        report.tick_work.summary()
    );
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles() {
        let mut h = LatencyHistogram::default();
        for us in 0..1000u64 {
            h.record(us * 1000 + 500);
        }
        assert_eq!(h.count(), 1000);
        assert_eq!(h.quantile_us(0.5), 500);
        assert_eq!(h.quantile_us(0.99), 990);
        assert_eq!(h.quantile_us(1.0), 1000);
        h.record(80_000_000);
        assert_eq!(h.max_ns(), 80_000_000);
        assert_eq!(h.quantile_us(1.0), 80_000);
    }
}
