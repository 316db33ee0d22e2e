//! The runtime's iceoryx2 services.
//!
//! In: low state, ball state and operator commands, received with
//! `receive()` by a receiver thread when each tick asks for them (no WaitSet:
//! its wait allocates), because `receive()` allocates while it sets up a
//! connection to a new publisher; see [`LiveInputs`]. Out: joint
//! commands, status and tick records (what each tick consumed, for replay). iceoryx2 0.10's `send_copy` / `loan_uninit`
//! allocate once per sample, so the control thread never publishes: it pushes
//! each tick's command and status into a preallocated wait-free ring
//! ([`rtrb`]) and wakes a publisher thread (`unpark`, one futex call), which
//! sends them. Every process opens its services through [`open_service`], so
//! all agree on the service settings.

use bk_firmware_config::ServiceNames;
use bk_shared::ipc::{
    BallState, JointCommand, LowState, Message, OperatorAction, OperatorCommand, RuntimeStatus,
    TickRecord, tick_flags,
};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

use crate::controller::TickInputs;

/// Publishers a service may have (the runtime, a replay, a test feeder, …).
pub const MAX_PUBLISHERS: usize = 4;
/// Subscribers a service may have (driver, recorder, monitors, …).
pub const MAX_SUBSCRIBERS: usize = 8;
/// Samples a subscriber buffers; older ones are overwritten (latest-value use).
pub const SUBSCRIBER_BUFFER: usize = 4;
/// The most samples any subscriber may buffer (a recorder, which must not lose
/// any): 5 s at 200 Hz, so a recorder starved of CPU, or behind a lock-step run
/// going faster than real time, catches up instead of dropping samples.
pub const MAX_SUBSCRIBER_BUFFER: usize = 1024;
/// Ticks the ring between the control and publisher threads holds.
pub const OUTBOX_CAPACITY: usize = 1024;

/// An iceoryx2 failure, with the service it concerns.
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2 {what} {service:?}: {message}")]
pub struct IpcError {
    /// What was attempted.
    pub what: &'static str,
    /// Service (or node) name.
    pub service: String,
    /// The error iceoryx2 reported.
    pub message: String,
}

fn ipc_err(what: &'static str, service: &str, e: impl std::fmt::Debug) -> IpcError {
    IpcError {
        what,
        service: service.to_string(),
        message: format!("{e:?}"),
    }
}

/// The prefix of every file iceoryx2 makes for this project (its default is
/// `iox2_`): our processes share their files with no other iceoryx2
/// application on the machine, so [`create_node`] may narrow them.
pub const FILE_PREFIX: &str = "bk_iox2_";

/// iceoryx2's configuration (its global one, from its config file if there
/// is one) with [`FILE_PREFIX`].
fn config() -> Result<Config, IpcError> {
    let mut c = Config::global_config().clone();
    c.global.prefix = iceoryx2_bb_system_types::file_name::FileName::new(FILE_PREFIX.as_bytes())
        .map_err(|e| ipc_err("file prefix", FILE_PREFIX, e))?;
    Ok(c)
}

/// A node for this process, without iceoryx2's own signal handling (the
/// runtime handles SIGINT/SIGTERM itself), after removing the leftovers of
/// processes that died. Every file iceoryx2 makes is the user's alone
/// (without its `dev_permissions` feature), except one: its global
/// management segment (a node counter, `/dev/shm/…global_mgmt`), which it
/// makes writable by everyone; with [`FILE_PREFIX`] it is this project's, and
/// this narrows it to the user.
pub fn create_node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    let node_name: NodeName = name.try_into().map_err(|e| ipc_err("node name", name, e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config()?)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| ipc_err("create node", name, e))?;
    // SAFETY: geteuid has no preconditions.
    narrow_global_segment(Path::new("/dev/shm"), unsafe { libc::geteuid() })
        .map_err(|e| ipc_err("narrowing the global segment of node", name, e))?;
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

/// Makes every file in `dir` named `FILE_PREFIX….global_mgmt` and owned by
/// `uid` readable and writable by its owner only; returns how many it changed.
fn narrow_global_segment(dir: &Path, uid: u32) -> std::io::Result<usize> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let mut changed = 0;
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with(FILE_PREFIX) && name.ends_with(".global_mgmt")) {
            continue;
        }
        let Ok(m) = e.metadata() else {
            continue; // removed meanwhile
        };
        if m.uid() == uid && m.permissions().mode() & 0o077 != 0 {
            std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o600))?;
            changed += 1;
        }
    }
    Ok(changed)
}

/// Opens (or creates) the publish-subscribe service `name` for message `T` with
/// the project's settings.
pub fn open_service<T: Message + std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
    IpcError,
> {
    let service_name: ServiceName = name
        .try_into()
        .map_err(|e| ipc_err("service name", name, e))?;
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(MAX_SUBSCRIBER_BUFFER)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| ipc_err("open service", name, e))
}

/// A subscriber on `name` (latest-value use: [`SUBSCRIBER_BUFFER`] samples).
pub fn subscriber<T: Message + std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Subscriber<ipc::Service, T, ()>, IpcError> {
    subscriber_with_buffer(node, name, SUBSCRIBER_BUFFER)
}

/// A subscriber on `name` that buffers `buffer` samples (at most
/// [`MAX_SUBSCRIBER_BUFFER`]), for readers that must see every sample.
pub fn subscriber_with_buffer<T: Message + std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
    buffer: usize,
) -> Result<Subscriber<ipc::Service, T, ()>, IpcError> {
    open_service::<T>(node, name)?
        .subscriber_builder()
        .buffer_size(buffer.min(MAX_SUBSCRIBER_BUFFER))
        .create()
        .map_err(|e| ipc_err("create subscriber", name, e))
}

/// A publisher on `name`.
pub fn publisher<T: Message + std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Publisher<ipc::Service, T, ()>, IpcError> {
    open_service::<T>(node, name)?
        .publisher_builder()
        .create()
        .map_err(|e| ipc_err("create publisher", name, e))
}

/// Something that supplies each tick's inputs (live: iceoryx2; replay: a log).
pub trait Inputs {
    /// The newest inputs at `now_ns`.
    fn poll(&mut self, now_ns: u64) -> TickInputs;
}

/// Something that takes each tick's outputs.
pub trait Outputs {
    /// Sends one tick's record, command and status. Must not block or allocate.
    fn publish(&mut self, record: &TickRecord, command: &JointCommand, status: &RuntimeStatus);
}

/// Simulated time for lock-step operation with `bk-sim --lockstep`: the time is
/// the newest low state's timestamp (the simulator's clock), and waiting for a
/// deadline means waiting until the simulator has published the state measured
/// one period before it. The simulator in turn steps once per joint command, so
/// the two run as fast as they can and deterministically. If no state comes for
/// [`LockstepClock::PATIENCE`] of wall time (the simulator stopped) the wait
/// returns and the controller's watchdog takes over.
pub struct LockstepClock {
    _node: Node<ipc::Service>,
    low: Subscriber<ipc::Service, LowState, ()>,
    period_ns: u64,
    latest_ns: Option<u64>,
    stop: Arc<AtomicBool>,
}

impl LockstepClock {
    /// Wall time a wait gives the simulator.
    pub const PATIENCE: std::time::Duration = std::time::Duration::from_secs(2);

    /// Subscribes to the low state (a subscriber of its own, so the inputs still
    /// see every sample) and waits up to [`LockstepClock::PATIENCE`] for the first.
    pub fn open(
        services: &ServiceNames,
        node_name: &str,
        period_ns: u64,
        stop: Arc<AtomicBool>,
    ) -> Result<LockstepClock, IpcError> {
        let node = create_node(node_name)?;
        let low = subscriber::<LowState>(&node, &services.low_state)?;
        let mut c = LockstepClock {
            _node: node,
            low,
            period_ns,
            latest_ns: None,
            stop,
        };
        c.wait_for(0);
        Ok(c)
    }

    fn refresh(&mut self) {
        while let Ok(Some(s)) = self.low.receive() {
            let t = s.payload().timestamp_ns;
            self.latest_ns = Some(self.latest_ns.map_or(t, |l| l.max(t)));
        }
    }

    fn wait_for(&mut self, at_least_ns: u64) {
        let t0 = std::time::Instant::now();
        loop {
            self.refresh();
            if self.latest_ns.is_some_and(|l| l >= at_least_ns) {
                return;
            }
            if self.stop.load(Ordering::Relaxed) || t0.elapsed() > Self::PATIENCE {
                return;
            }
            std::thread::sleep(std::time::Duration::from_micros(20));
        }
    }
}

impl crate::clock::Clock for LockstepClock {
    /// The time of the newest state seen by the last wait (not refreshed here:
    /// a tick's work takes no simulated time).
    fn now_ns(&mut self) -> u64 {
        self.latest_ns.unwrap_or(0)
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        self.wait_for(deadline_ns.saturating_sub(self.period_ns));
    }
}

/// The live inputs, received off the control thread.
///
/// iceoryx2's `receive()` sets up the connection to a publisher that appeared
/// since the last call (a driver, a bridge or a simulator that starts, stops
/// or restarts after the runtime), and that set-up allocates. So the
/// subscribers live on a receiver thread of their own: each tick's
/// [`Inputs::poll`] asks it to drain them (an atomic increment and an
/// `unpark`, one futex call), waits at most [`LiveInputs::wait`] for its
/// answer, spinning, and pops what it pushed into preallocated wait-free
/// rings ([`rtrb`]), keeping the newest sample of each service. A connection
/// set-up then costs the receiver's time, never the tick's memory: if it
/// takes longer than the wait, that tick sees no new sample (the watchdogs
/// count it) and the next one gets it.
pub struct LiveInputs {
    low: rtrb::Consumer<LowState>,
    ball: rtrb::Consumer<BallState>,
    operator: rtrb::Consumer<OperatorCommand>,
    shared: Arc<ReceiverShared>,
    receiver: Option<JoinHandle<()>>,
    /// How long a poll waits for the receiver's answer.
    pub wait: std::time::Duration,
}

/// Samples each input ring holds between two polls (a subscriber buffers
/// [`SUBSCRIBER_BUFFER`]; the rest is slack for a late poll).
pub const INPUT_RING: usize = 64;

/// What the control thread and the receiver share.
#[derive(Debug, Default)]
struct ReceiverShared {
    /// Polls asked for so far.
    asked: AtomicU64,
    /// The last poll the receiver has answered.
    answered: AtomicU64,
    /// The `tick_flags::MANY_*_SOURCES` bits at the last answer.
    many_sources: AtomicU64,
    /// Receive errors.
    receive_errors: AtomicU64,
    /// Samples dropped because a ring was full.
    dropped: AtomicU64,
    /// Set to end the receiver.
    stop: AtomicBool,
}

/// Pushes every sample waiting on `sub` into `ring` (dropping what does not
/// fit, counted); receive errors are counted.
fn drain<T: Message + std::fmt::Debug + ZeroCopySend>(
    sub: &Subscriber<ipc::Service, T, ()>,
    ring: &mut rtrb::Producer<T>,
    shared: &ReceiverShared,
) {
    loop {
        match sub.receive() {
            Ok(Some(sample)) => {
                if ring.push(*sample.payload()).is_err() {
                    shared.dropped.fetch_add(1, Ordering::Relaxed);
                }
            }
            Ok(None) => return,
            Err(_) => {
                shared.receive_errors.fetch_add(1, Ordering::Relaxed);
                return;
            }
        }
    }
}

/// The newest value in `ring`, draining older ones.
fn newest<T>(ring: &mut rtrb::Consumer<T>) -> Option<T> {
    let mut last = None;
    while let Ok(v) = ring.pop() {
        last = Some(v);
    }
    last
}

impl LiveInputs {
    /// How long a poll waits for the receiver by default: a fifth of the
    /// 200 Hz tick; the receiver answers in tens of µs when it is not setting
    /// up a connection.
    pub const WAIT: std::time::Duration = std::time::Duration::from_millis(1);

    /// Starts the receiver thread with the three input subscribers (node
    /// `node_name`); returns once they are open.
    pub fn open(services: &ServiceNames, node_name: &str) -> Result<LiveInputs, IpcError> {
        let (low_tx, low) = rtrb::RingBuffer::<LowState>::new(INPUT_RING);
        let (ball_tx, ball) = rtrb::RingBuffer::<BallState>::new(INPUT_RING);
        let (operator_tx, operator) = rtrb::RingBuffer::<OperatorCommand>::new(INPUT_RING);
        let shared = Arc::new(ReceiverShared::default());
        let services = services.clone();
        let thread_shared = shared.clone();
        let receiver = spawn_port_thread(
            "bk-receiver",
            node_name,
            move |node| {
                let factories = (
                    open_service::<LowState>(node, &services.low_state)?,
                    open_service::<BallState>(node, &services.ball_state)?,
                    open_service::<OperatorCommand>(node, &services.operator)?,
                );
                let subs = (
                    subscriber::<LowState>(node, &services.low_state)?,
                    subscriber::<BallState>(node, &services.ball_state)?,
                    subscriber::<OperatorCommand>(node, &services.operator)?,
                );
                Ok((factories, subs))
            },
            move |(factories, subs)| {
                receive_loop(
                    &thread_shared,
                    &factories,
                    &subs,
                    (low_tx, ball_tx, operator_tx),
                )
            },
        )?;
        Ok(LiveInputs {
            low,
            ball,
            operator,
            shared,
            receiver: Some(receiver),
            wait: Self::WAIT,
        })
    }

    /// Asks the receiver for one drain and waits up to `limit` for it;
    /// whether it answered.
    fn ask(&mut self, limit: std::time::Duration) -> bool {
        let ask = self.shared.asked.fetch_add(1, Ordering::AcqRel) + 1;
        if let Some(r) = &self.receiver {
            r.thread().unpark();
        }
        let t0 = std::time::Instant::now();
        loop {
            if self.shared.answered.load(Ordering::Acquire) >= ask {
                return true;
            }
            if t0.elapsed() >= limit {
                return false;
            }
            std::hint::spin_loop();
        }
    }

    /// Connects to the publishers present now (the receiver's first drain
    /// sets the connections up), waiting up to 2 s; call it before the
    /// control loop. What it received is kept for the first poll.
    pub fn connect(&mut self) {
        if !self.ask(std::time::Duration::from_secs(2)) {
            self.shared.receive_errors.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Receive errors so far: the receiver's, and a [`LiveInputs::connect`]
    /// it did not answer.
    pub fn receive_errors(&self) -> u64 {
        self.shared.receive_errors.load(Ordering::Relaxed)
    }

    /// Samples dropped because an input ring was full (the control thread
    /// polled too rarely).
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }
}

/// The three input subscribers: low state, ball state, operator.
type InputSubscribers = (
    Subscriber<ipc::Service, LowState, ()>,
    Subscriber<ipc::Service, BallState, ()>,
    Subscriber<ipc::Service, OperatorCommand, ()>,
);

/// The receiver thread: drains the subscribers into the rings whenever the
/// control thread asks (and every 5 ms regardless, so connections are set up
/// even while nobody polls), then answers with the publisher counts.
fn receive_loop(
    shared: &ReceiverShared,
    factories: &(
        PubSubFactory<LowState>,
        PubSubFactory<BallState>,
        PubSubFactory<OperatorCommand>,
    ),
    subs: &InputSubscribers,
    mut rings: (
        rtrb::Producer<LowState>,
        rtrb::Producer<BallState>,
        rtrb::Producer<OperatorCommand>,
    ),
) {
    use iceoryx2::service::port_factory::PortFactory;
    while !shared.stop.load(Ordering::Acquire) {
        let asked = shared.asked.load(Ordering::Acquire);
        drain(&subs.0, &mut rings.0, shared);
        drain(&subs.1, &mut rings.1, shared);
        drain(&subs.2, &mut rings.2, shared);
        // Who may move the robot: one process per input service.
        let many = |n: usize, bit: u32| if n > 1 { bit } else { 0 };
        let bits = many(
            factories.0.dynamic_config().number_of_publishers(),
            tick_flags::MANY_LOW_STATE_SOURCES,
        ) | many(
            factories.1.dynamic_config().number_of_publishers(),
            tick_flags::MANY_BALL_STATE_SOURCES,
        ) | many(
            factories.2.dynamic_config().number_of_publishers(),
            tick_flags::MANY_OPERATOR_SOURCES,
        );
        shared.many_sources.store(bits as u64, Ordering::Relaxed);
        shared.answered.store(asked, Ordering::Release);
        if shared.asked.load(Ordering::Acquire) == asked {
            std::thread::park_timeout(std::time::Duration::from_millis(5));
        }
    }
}

impl Drop for LiveInputs {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(r) = self.receiver.take() {
            r.thread().unpark();
            let _ = r.join();
        }
    }
}

impl Inputs for LiveInputs {
    fn poll(&mut self, now_ns: u64) -> TickInputs {
        self.ask(self.wait);
        let low_state = newest(&mut self.low);
        let ball_state = newest(&mut self.ball);
        let operator = newest(&mut self.operator)
            .and_then(|c| OperatorAction::from_code(c.action))
            .filter(|a| *a != OperatorAction::None);
        TickInputs {
            now_ns,
            low_state,
            ball_state,
            operator,
            many_sources: self.shared.many_sources.load(Ordering::Relaxed) as u32,
        }
    }
}

/// A publish-subscribe service of `T` (to count its ports).
type PubSubFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;

/// One tick's outputs, as they travel to the publisher thread.
#[derive(Clone, Copy, Debug)]
pub struct Outgoing {
    /// What the tick consumed.
    pub record: TickRecord,
    /// The joint command.
    pub command: JointCommand,
    /// The status record.
    pub status: RuntimeStatus,
}

/// Counters shared with the publisher thread.
#[derive(Debug, Default)]
pub struct PublisherStats {
    /// Ticks published.
    pub published: AtomicU64,
    /// Send failures.
    pub send_errors: AtomicU64,
    /// Ticks dropped because the ring was full.
    pub dropped: AtomicU64,
}

/// The control thread's end: a wait-free push and a wake-up.
pub struct Outbox {
    producer: rtrb::Producer<Outgoing>,
    publisher: std::thread::Thread,
    stats: Arc<PublisherStats>,
}

impl Outputs for Outbox {
    fn publish(&mut self, record: &TickRecord, command: &JointCommand, status: &RuntimeStatus) {
        let item = Outgoing {
            record: *record,
            command: *command,
            status: *status,
        };
        if self.producer.push(item).is_err() {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
        }
        self.publisher.unpark();
    }
}

/// The operator's one-line live status: mode, tick, overruns, the worst tick's
/// work, the faults in words (`bk_shared::ipc::fault`) and, once damped by a
/// fault, what tripped it: which joint or sensor, its value and the limit.
pub fn status_line(status: &RuntimeStatus) -> String {
    let mode = bk_shared::ipc::ModeName(status.mode).to_string();
    let mut line = format!(
        "bk-runtime: {mode:<16} tick {:>8}  overruns {}  worst tick {:.0} µs  faults {}",
        status.sequence,
        status.overruns,
        status.max_tick_ns as f64 / 1e3,
        bk_shared::ipc::fault::Words::names(status.fault_flags)
    );
    let trip = status.trip();
    if trip.is_some() {
        line += &format!("  damped by {trip}");
    }
    line
}

/// Live status on a terminal: [`status_line`] redrawn in place at most every
/// `every_ns` of the status's time (nothing when stdout is not a terminal).
struct LiveStatus {
    terminal: bool,
    every_ns: u64,
    last_ns: Option<u64>,
}

impl LiveStatus {
    fn new() -> LiveStatus {
        use std::io::IsTerminal;
        LiveStatus {
            terminal: std::io::stdout().is_terminal(),
            every_ns: 250_000_000,
            last_ns: None,
        }
    }

    fn show(&mut self, status: &RuntimeStatus) {
        if !self.terminal
            || self
                .last_ns
                .is_some_and(|t| status.timestamp_ns < t + self.every_ns)
        {
            return;
        }
        self.last_ns = Some(status.timestamp_ns);
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        let _ = write!(out, "\r{}\x1b[K", status_line(status));
        let _ = out.flush();
    }

    fn finish(&self) {
        if self.terminal && self.last_ns.is_some() {
            println!();
        }
    }
}

/// Mode changes the publisher thread saw, for the log (written there, off the
/// control thread).
fn log_mode_change(last: &mut Option<(u32, u32)>, status: &RuntimeStatus) {
    let now = (status.mode, status.fault_flags);
    if *last != Some(now) {
        let mode = bk_shared::ipc::RuntimeMode::from_code(status.mode);
        let trip = status.trip();
        tracing::info!(tick = status.sequence, mode = ?mode, faults = format!("{:#x}", status.fault_flags), damped_by = %trip, "runtime mode");
        *last = Some(now);
    }
}

/// Starts thread `name`, which makes a node `node_name`, opens its ports on
/// it with `open` and then runs `body` with them (ports stay on the thread
/// that made them); returns once they are open, or with `open`'s error.
fn spawn_port_thread<P>(
    name: &str,
    node_name: &str,
    open: impl FnOnce(&Node<ipc::Service>) -> Result<P, IpcError> + Send + 'static,
    body: impl FnOnce(P) + Send + 'static,
) -> Result<JoinHandle<()>, IpcError> {
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), IpcError>>();
    let thread_node_name = node_name.to_string();
    let handle = std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            match create_node(&thread_node_name).and_then(|node| open(&node).map(|p| (node, p))) {
                Ok((_node, ports)) => {
                    let _ = ready_tx.send(Ok(()));
                    body(ports);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            }
        })
        .map_err(|e| ipc_err("spawn the thread of node", node_name, e))?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(handle),
        Ok(Err(e)) => {
            let _ = handle.join();
            Err(e)
        }
        Err(e) => Err(ipc_err("start the thread of node", node_name, e)),
    }
}

/// Starts the publisher thread; returns the control thread's outbox and the
/// thread's handle (it exits once `stop` is set and the ring is empty).
pub fn spawn_publisher(
    services: &ServiceNames,
    node_name: &str,
    stop: Arc<AtomicBool>,
) -> Result<(Outbox, JoinHandle<()>, Arc<PublisherStats>), IpcError> {
    let (producer, mut consumer) = rtrb::RingBuffer::<Outgoing>::new(OUTBOX_CAPACITY);
    let stats = Arc::new(PublisherStats::default());
    let services = services.clone();
    let thread_stats = stats.clone();
    let handle = spawn_port_thread(
        "bk-publisher",
        node_name,
        move |node| {
            Ok((
                publisher::<JointCommand>(node, &services.joint_command)?,
                publisher::<RuntimeStatus>(node, &services.status)?,
                publisher::<TickRecord>(node, &services.tick_record)?,
            ))
        },
        move |(cmd, status_pub, record_pub)| {
            let mut last_mode = None;
            let mut live = LiveStatus::new();
            loop {
                while let Ok(item) = consumer.pop() {
                    // The record first: a recorder that sees a command has its inputs.
                    let r = record_pub.send_copy(item.record);
                    let a = cmd.send_copy(item.command);
                    let b = status_pub.send_copy(item.status);
                    if a.is_err() || b.is_err() || r.is_err() {
                        thread_stats.send_errors.fetch_add(1, Ordering::Relaxed);
                    }
                    thread_stats.published.fetch_add(1, Ordering::Relaxed);
                    log_mode_change(&mut last_mode, &item.status);
                    live.show(&item.status);
                }
                if stop.load(Ordering::Acquire) && consumer.is_empty() {
                    live.finish();
                    break;
                }
                std::thread::park_timeout(std::time::Duration::from_millis(5));
            }
        },
    )?;
    let outbox = Outbox {
        producer,
        publisher: handle.thread().clone(),
        stats: stats.clone(),
    };
    Ok((outbox, handle, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_our_own_global_segment_is_narrowed() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("bk-narrow-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ours = dir.join(format!("{FILE_PREFIX}abc_node.0_10_0.global_mgmt"));
        let other_app = dir.join("iox2_abc_node.0_10_0.global_mgmt");
        let ours_else = dir.join(format!("{FILE_PREFIX}abc.dynamic"));
        for p in [&ours, &other_app, &ours_else] {
            std::fs::write(p, [0u8; 16]).unwrap();
            std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o666)).unwrap();
        }
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        // SAFETY: geteuid has no preconditions.
        let uid = unsafe { libc::geteuid() };
        assert_eq!(narrow_global_segment(&dir, uid + 1).unwrap(), 0, "not ours");
        assert_eq!(narrow_global_segment(&dir, uid).unwrap(), 1);
        assert_eq!(mode(&ours), 0o600);
        assert_eq!(mode(&other_app), 0o666, "another application's");
        assert_eq!(mode(&ours_else), 0o666, "not the global segment");
        assert_eq!(
            narrow_global_segment(&dir, uid).unwrap(),
            0,
            "already narrow"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_status_line_names_the_mode_and_the_faults() {
        let mut s = RuntimeStatus::new();
        s.mode = bk_shared::ipc::RuntimeMode::Damping as u32;
        s.sequence = 1234;
        s.overruns = 2;
        s.max_tick_ns = 180_400;
        s.fault_flags = bk_shared::ipc::fault::JOINT_VELOCITY | bk_shared::ipc::fault::BASE_ANG_VEL;
        let line = status_line(&s);
        assert!(line.contains("Damping"), "{line}");
        assert!(
            line.contains("tick     1234") && line.contains("overruns 2"),
            "{line}"
        );
        assert!(line.contains("worst tick 180 µs"), "{line}");
        assert!(
            line.ends_with("faults JOINT_VELOCITY, BASE_ANG_VEL"),
            "no trip, no words for it: {line}"
        );
        s.set_trip(bk_shared::ipc::fault::Trip::of(
            bk_shared::ipc::fault::JOINT_VELOCITY,
            3,
            21.5,
            20.0,
        ));
        let line = status_line(&s);
        assert!(
            line.ends_with(
                "faults JOINT_VELOCITY, BASE_ANG_VEL  damped by JOINT_VELOCITY: left_knee_joint at 21.50 rad/s, limit ±20.00 rad/s"
            ),
            "{line}"
        );
        s.set_trip(bk_shared::ipc::fault::Trip::NONE);
        s.fault_flags = 0;
        s.mode = 99;
        let line = status_line(&s);
        assert!(
            line.contains("mode 99") && line.ends_with("faults none"),
            "{line}"
        );
    }
}
