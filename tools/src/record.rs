//! `bk-record`: every service into MCAP, from an ordinary (non-RT) process.
//!
//! Each message is written twice ([`crate::channels`]): JSON with a JSON Schema
//! for Foxglove and the raw bytes for bit-exact replay. Log time is the receive
//! time and publish time the message's own timestamp, both `CLOCK_MONOTONIC`
//! (the clock every process on the machine stamps with); the metadata record
//! `bk.clock` gives the wall-clock time of one monotonic instant. Files are
//! chunked (zstd), indexed and end with a summary; rotation by size or time
//! starts `<stem>-001.mcap`, `<stem>-002.mcap`, ….

use crate::channels::{self, Kind, RAW_ENCODING};
use bk_firmware_config::ServiceNames;
use bk_runtime::clock::monotonic_ns;
use bk_runtime::ipc::{IpcError, create_node, subscriber_with_buffer};
use bk_shared::ipc::{
    BallState, JointCommand, LowState, Message, OperatorCommand, RuntimeStatus, SimTruth,
    TickRecord,
};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Creating or writing the output file.
    #[error(transparent)]
    Write(#[from] McapWriteError),
    /// A service could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Creating or writing an MCAP file (the recorder's, `--recover`'s), naming it.
#[derive(Debug, thiserror::Error)]
pub enum McapWriteError {
    /// The file could not be created, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Writing MCAP failed.
    #[error("{path}: writing MCAP: {source}")]
    Mcap {
        /// File.
        path: PathBuf,
        /// Cause.
        source: mcap::McapError,
    },
}

/// An MCAP writer on a new file `path`: zstd chunks of `chunk_bytes` (the
/// crate's default if `None`), no profile, `library` named in the header.
pub fn create_mcap(
    path: &Path,
    chunk_bytes: Option<u64>,
    library: &str,
) -> Result<mcap::Writer<BufWriter<File>>, McapWriteError> {
    let file = File::create(path).map_err(|source| McapWriteError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(library);
    if let Some(b) = chunk_bytes {
        options = options.chunk_size(Some(b));
    }
    options
        .create(BufWriter::new(file))
        .map_err(|source| McapWriteError::Mcap {
            path: path.to_path_buf(),
            source,
        })
}

/// Samples the recorder's subscribers buffer (at 200 Hz, 5.1 s of slack).
pub const RECORDER_BUFFER: usize = bk_runtime::ipc::MAX_SUBSCRIBER_BUFFER;
/// Points of the ball's path drawn in the 3-D view.
const BALL_PATH: usize = 400;
/// Ball radius drawn, m.
const BALL_RADIUS: f32 = 0.11;

/// When to start a new file.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rotation {
    /// After this many bytes of messages.
    pub bytes: Option<u64>,
    /// After this many seconds.
    pub seconds: Option<f64>,
}

/// How much a recorder killed without warning (SIGKILL, power cut of the
/// process) may lose: MCAP keeps the messages of the open chunk in memory, so
/// the chunk is closed and written out every `flush_every` and whenever it
/// reaches `chunk_bytes` (uncompressed). What a kill loses is the open
/// chunk: at most `flush_every` of messages, and at most `chunk_bytes` of them.
/// The file so far is then a cut MCAP file: `bk-replay` replays its readable
/// prefix, and [`crate::log::recover`] (`bk-record --recover`) rewrites it
/// complete.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Durability {
    /// Close and write out the open chunk at least this often.
    pub flush_every: Duration,
    /// Close a chunk once it holds this many bytes (uncompressed).
    pub chunk_bytes: u64,
}

impl Default for Durability {
    /// 0.5 s, 1 MiB (mcap's default chunk size).
    fn default() -> Durability {
        Durability {
            flush_every: Duration::from_millis(500),
            chunk_bytes: mcap::WriteOptions::DEFAULT_CHUNK_SIZE,
        }
    }
}

/// What one file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct FileSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
}

/// One open MCAP file.
pub struct McapFile {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    ids: HashMap<&'static str, (u16, u16)>,
    viz: (u16, u16),
    /// The `/tf` channel and the robot's primitives' channel.
    frames: (u16, u16),
    /// Frame-transform messages written (the primitives go with the first and
    /// every 200th, so that a player that seeks finds them).
    frames_written: u64,
    /// The `foxglove.Log` channel of the runtime's events.
    events: u16,
    /// The `foxglove.SceneUpdate` schema.
    scene_schema: u16,
    /// The last status event written ([`channels::status_event_key`]).
    last_event: Option<(u32, u32, u32, u32)>,
    /// The robot whose frames it writes.
    model: bk_trainer::model::Model,
    sequence: u32,
    bytes: u64,
    opened_ns: u64,
    flushed_ns: u64,
    durability: Durability,
    messages: BTreeMap<String, u64>,
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> RecordError + '_ {
    move |source| {
        RecordError::Write(McapWriteError::Mcap {
            path: path.to_path_buf(),
            source,
        })
    }
}

impl McapFile {
    /// Creates `path` with every channel declared.
    pub fn create(
        path: &Path,
        services: &ServiceNames,
        durability: Durability,
    ) -> Result<McapFile, RecordError> {
        let e = mcap_err(path);
        let mut writer = create_mcap(
            path,
            Some(durability.chunk_bytes),
            concat!("bk-record ", env!("CARGO_PKG_VERSION")),
        )?;
        let mut ids = HashMap::new();
        for k in Kind::ALL {
            let schema = serde_json::to_vec(&k.json_schema()).expect("serialises");
            let sid = writer
                .add_schema(k.type_name(), "jsonschema", &schema)
                .map_err(&e)?;
            let mut meta = BTreeMap::new();
            meta.insert("service".to_string(), k.service(services).to_string());
            let json = writer
                .add_channel(sid, &k.json_topic(), "json", &meta)
                .map_err(&e)?;
            // The raw channel's schema: the type name, the layout given by its size.
            let rid = writer
                .add_schema(
                    k.type_name(),
                    RAW_ENCODING,
                    format!("repr(C) little-endian, {} bytes", k.size()).as_bytes(),
                )
                .map_err(&e)?;
            meta.insert("size".to_string(), k.size().to_string());
            let raw = writer
                .add_channel(rid, &k.raw_topic(), RAW_ENCODING, &meta)
                .map_err(&e)?;
            ids.insert(k.type_name(), (json, raw));
        }
        let pose = writer
            .add_schema(
                "foxglove.PoseInFrame",
                "jsonschema",
                &serde_json::to_vec(&channels::pose_in_frame_schema()).expect("serialises"),
            )
            .map_err(&e)?;
        let scene = writer
            .add_schema(
                "foxglove.SceneUpdate",
                "jsonschema",
                &serde_json::to_vec(&channels::scene_update_schema()).expect("serialises"),
            )
            .map_err(&e)?;
        let none = BTreeMap::new();
        let tf = writer
            .add_schema(
                "foxglove.FrameTransforms",
                "jsonschema",
                &serde_json::to_vec(&channels::frame_transforms_schema()).expect("serialises"),
            )
            .map_err(&e)?;
        let frames = (
            writer
                .add_channel(tf, channels::FRAMES_TOPIC, "json", &none)
                .map_err(&e)?,
            writer
                .add_channel(scene, channels::ROBOT_SCENE_TOPIC, "json", &none)
                .map_err(&e)?,
        );
        let viz = (
            writer
                .add_channel(pose, channels::BASE_POSE_TOPIC, "json", &none)
                .map_err(&e)?,
            writer
                .add_channel(scene, channels::BALL_SCENE_TOPIC, "json", &none)
                .map_err(&e)?,
        );
        let log = writer
            .add_schema(
                "foxglove.Log",
                "jsonschema",
                &serde_json::to_vec(&channels::log_schema()).expect("serialises"),
            )
            .map_err(&e)?;
        let events = writer
            .add_channel(log, channels::EVENTS_TOPIC, "json", &none)
            .map_err(&e)?;
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let mono = monotonic_ns();
        let mut clock = BTreeMap::new();
        clock.insert("monotonic_ns".to_string(), mono.to_string());
        clock.insert("unix_ns".to_string(), wall.to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "bk.clock".into(),
                metadata: clock,
            })
            .map_err(&e)?;
        Ok(McapFile {
            path: path.to_path_buf(),
            writer,
            ids,
            viz,
            frames,
            frames_written: 0,
            events,
            scene_schema: scene,
            last_event: None,
            model: bk_trainer::model::Model::builtin_g1(),
            sequence: 0,
            bytes: 0,
            opened_ns: mono,
            flushed_ns: mono,
            durability,
            messages: BTreeMap::new(),
        })
    }

    /// Closes the open chunk and writes it out if [`Durability::flush_every`]
    /// has passed since the last time (`now_ns` monotonic): what a kill would
    /// lose is bounded from here on.
    pub fn flush_if_due(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let every = self.durability.flush_every.as_nanos() as u64;
        if now_ns.saturating_sub(self.flushed_ns) >= every {
            self.writer.flush().map_err(mcap_err(&self.path))?;
            self.flushed_ns = now_ns;
        }
        Ok(())
    }

    fn put(
        &mut self,
        channel: u16,
        topic: &str,
        log: u64,
        publish: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: self.sequence,
                    log_time: log,
                    publish_time: publish,
                },
                data,
            )
            .map_err(mcap_err(&self.path))?;
        self.bytes += data.len() as u64;
        *self.messages.entry(topic.to_string()).or_default() += 1;
        Ok(())
    }

    /// Writes one message of `kind` (its raw bytes) received at `log_time_ns`.
    /// Bytes that do not decode are still kept on the raw channel.
    pub fn write(&mut self, kind: Kind, raw: &[u8], log_time_ns: u64) -> Result<(), RecordError> {
        let publish = publish_time(kind, raw);
        let (json_id, raw_id) = self.ids[kind.type_name()];
        self.put(raw_id, &kind.raw_topic(), log_time_ns, publish, raw)?;
        if let Ok(json) = kind.to_json(raw) {
            self.put(json_id, &kind.json_topic(), log_time_ns, publish, &json)?;
        }
        if kind == Kind::RuntimeStatus
            && let Ok(s) = RuntimeStatus::from_bytes(raw)
        {
            let key = channels::status_event_key(&s);
            if self.last_event != Some(key) {
                self.last_event = Some(key);
                let event = channels::status_event_json(&s);
                self.put(
                    self.events,
                    channels::EVENTS_TOPIC,
                    log_time_ns,
                    publish,
                    &event,
                )?;
            }
        }
        Ok(())
    }

    /// Writes the 3-D views of a ground-truth sample: the pelvis pose, the
    /// ball and its path, and with the newest measured joint angles `q` every
    /// link's frame (`/tf`).
    pub fn write_views(
        &mut self,
        truth: &SimTruth,
        path: &[[f32; 3]],
        q: Option<&[f32; bk_shared::joints::NUM_JOINTS]>,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let t = truth.timestamp_ns;
        if let Some(q) = q {
            self.write_robot(truth.base_position, truth.base_quat, q, t, log_time_ns)?;
        }
        self.put(
            self.viz.0,
            channels::BASE_POSE_TOPIC,
            log_time_ns,
            t,
            &channels::base_pose_json(t, truth.base_position, truth.base_quat),
        )?;
        let scene = channels::ball_scene_json(truth, BALL_RADIUS, path);
        self.put(
            self.viz.1,
            channels::BALL_SCENE_TOPIC,
            log_time_ns,
            t,
            &scene,
        )
    }

    /// Writes the robot's views from a low state alone, as on the robot, where
    /// no ground truth exists: the base at [`channels::IMU_BASE_HEIGHT_M`]
    /// above the world origin, turned as the IMU says, every link's frame from
    /// the measured joint angles, and the pelvis pose.
    pub fn write_views_from_imu(
        &mut self,
        low: &LowState,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let (t, base) = (low.timestamp_ns, [0.0, 0.0, channels::IMU_BASE_HEIGHT_M]);
        self.write_robot(base, low.imu_quat, &low.joint_pos, t, log_time_ns)?;
        self.put(
            self.viz.0,
            channels::BASE_POSE_TOPIC,
            log_time_ns,
            t,
            &channels::base_pose_json(t, base, low.imu_quat),
        )
    }

    /// The ball as the robot's estimator sees it, in the pelvis frame (on the
    /// robot, where no ground truth draws it).
    pub fn write_estimated_ball(
        &mut self,
        ball: &BallState,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let scene = channels::estimated_ball_scene_json(ball, BALL_RADIUS);
        let t = ball.timestamp_ns;
        self.put(
            self.viz.1,
            channels::BALL_SCENE_TOPIC,
            log_time_ns,
            t,
            &scene,
        )
    }

    /// `/tf` for a base pose and joint angles, and the link primitives with
    /// the first and every 200th.
    fn write_robot(
        &mut self,
        base_position: [f32; 3],
        base_quat: [f32; 4],
        q: &[f32; bk_shared::joints::NUM_JOINTS],
        t: u64,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let tf = channels::frame_transforms_json(&self.model, base_position, base_quat, q, t);
        self.put(self.frames.0, channels::FRAMES_TOPIC, log_time_ns, t, &tf)?;
        if self.frames_written.is_multiple_of(200) {
            let robot = channels::robot_scene_json(&self.model, t);
            self.put(
                self.frames.1,
                channels::ROBOT_SCENE_TOPIC,
                log_time_ns,
                t,
                &robot,
            )?;
        }
        self.frames_written += 1;
        Ok(())
    }

    /// Embeds the robot's meshes ([`crate::meshes`]) on
    /// [`crate::meshes::ROBOT_MESHES_TOPIC`], one message logged at `log_time_ns`.
    pub fn write_meshes(
        &mut self,
        meshes: &crate::meshes::RobotMeshes,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        use crate::meshes::ROBOT_MESHES_TOPIC;
        let id = self
            .writer
            .add_channel(
                self.scene_schema,
                ROBOT_MESHES_TOPIC,
                "json",
                &BTreeMap::new(),
            )
            .map_err(mcap_err(&self.path))?;
        let scene = meshes.scene_json(log_time_ns);
        self.put(id, ROBOT_MESHES_TOPIC, log_time_ns, log_time_ns, &scene)?;
        // A chunk of its own: the meshes are on disk before the first tick.
        self.writer.flush().map_err(mcap_err(&self.path))
    }

    /// Finishes the file: last chunk, indexes, summary, footer.
    pub fn finish(mut self) -> Result<FileSummary, RecordError> {
        self.writer.finish().map_err(mcap_err(&self.path))?;
        Ok(FileSummary {
            path: self.path,
            messages: self.messages,
        })
    }
}

/// The message's own timestamp (offset 16 in every message but the tick
/// record, whose wake time is at 24).
pub fn publish_time(kind: Kind, raw: &[u8]) -> u64 {
    let at = if kind == Kind::TickRecord { 24 } else { 16 };
    raw.get(at..at + 8)
        .and_then(|b| b.try_into().ok())
        .map_or(0, u64::from_le_bytes)
}

/// The `n`-th file of a rotated recording: `out.mcap`, `out-001.mcap`, ….
pub fn rotated_path(base: &Path, n: u32) -> PathBuf {
    if n == 0 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map_or("recording".into(), |s| s.to_string_lossy());
    base.with_file_name(format!("{stem}-{n:03}.mcap"))
}

trait Drain {
    fn drain(&mut self, f: &mut dyn FnMut(&[u8]));
}

impl<T: Message + std::fmt::Debug + ZeroCopySend> Drain for Subscriber<ipc::Service, T, ()> {
    fn drain(&mut self, f: &mut dyn FnMut(&[u8])) {
        while let Ok(Some(sample)) = self.receive() {
            f(sample.payload().as_bytes());
        }
    }
}

/// What [`record`] reports while it runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// Every subscriber exists: from now on nothing published is missed
    /// (iceoryx2 keeps no history, so a producer started earlier loses samples).
    Subscribed,
    /// One message of this kind was written.
    Message(Kind),
}

/// Low states without any ground truth after which the 3-D views are drawn
/// from the robot's IMU and joint angles ([`McapFile::write_views_from_imu`]):
/// a simulator publishes its truth from its first step, the robot never.
pub const IMU_GRACE: u32 = 100;

/// A subscriber on every service the recording holds, each with the
/// recorder's buffer.
#[allow(clippy::type_complexity)]
fn subscribers(
    node: &Node<ipc::Service>,
    services: &ServiceNames,
) -> Result<Vec<(Kind, Box<dyn Drain>)>, RecordError> {
    let b = RECORDER_BUFFER;
    Ok(vec![
        (
            Kind::TickRecord,
            Box::new(subscriber_with_buffer::<TickRecord>(
                node,
                &services.tick_record,
                b,
            )?),
        ),
        (
            Kind::LowState,
            Box::new(subscriber_with_buffer::<LowState>(
                node,
                &services.low_state,
                b,
            )?),
        ),
        (
            Kind::BallState,
            Box::new(subscriber_with_buffer::<BallState>(
                node,
                &services.ball_state,
                b,
            )?),
        ),
        (
            Kind::Operator,
            Box::new(subscriber_with_buffer::<OperatorCommand>(
                node,
                &services.operator,
                b,
            )?),
        ),
        (
            Kind::JointCommand,
            Box::new(subscriber_with_buffer::<JointCommand>(
                node,
                &services.joint_command,
                b,
            )?),
        ),
        (
            Kind::RuntimeStatus,
            Box::new(subscriber_with_buffer::<RuntimeStatus>(
                node,
                &services.status,
                b,
            )?),
        ),
        (
            Kind::SimTruth,
            Box::new(subscriber_with_buffer::<SimTruth>(
                node,
                &services.sim_truth,
                b,
            )?),
        ),
    ])
}

/// Subscribes to every service and records until `stop`; returns each file's
/// summary. The 3-D views come from the simulator's ground truth, or, where
/// none arrives (the robot), from the IMU's orientation at a fixed height.
pub fn record(
    services: &ServiceNames,
    output: &Path,
    rotation: Rotation,
    durability: Durability,
    meshes: Option<&crate::meshes::RobotMeshes>,
    stop: &AtomicBool,
    mut on_event: impl FnMut(Event),
) -> Result<Vec<FileSummary>, RecordError> {
    let node = create_node(&format!("bk_record_{}", std::process::id()))?;
    let mut subs = subscribers(&node, services)?;
    on_event(Event::Subscribed);
    let mut done = Vec::new();
    let mut index = 0;
    let open = |index: u32| {
        let mut f = McapFile::create(&rotated_path(output, index), services, durability)?;
        if let Some(m) = meshes {
            f.write_meshes(m, monotonic_ns())?;
        }
        Ok::<_, RecordError>(f)
    };
    let mut file = open(index)?;
    let mut path: Vec<[f32; 3]> = Vec::with_capacity(BALL_PATH);
    let mut joints: Option<[f32; bk_shared::joints::NUM_JOINTS]> = None;
    // Where the 3-D views come from: the simulator's ground truth while there
    // is one; on the robot (no truth after IMU_GRACE low states) the IMU.
    let (mut truth_seen, mut lows_without_truth) = (false, 0u32);
    let mut failed: Option<RecordError> = None;
    loop {
        // Drain everything that arrived, then look at the stop flag: what was
        // published before the stop is on file.
        let stopping = stop.load(Ordering::Acquire);
        let now = monotonic_ns();
        for (kind, sub) in subs.iter_mut() {
            let kind = *kind;
            sub.drain(&mut |raw| {
                if failed.is_some() {
                    return;
                }
                let r = file.write(kind, raw, now).and_then(|()| {
                    if kind == Kind::LowState
                        && let Ok(s) = LowState::from_bytes(raw)
                    {
                        joints = Some(s.joint_pos);
                        if !truth_seen {
                            lows_without_truth = lows_without_truth.saturating_add(1);
                            if lows_without_truth > IMU_GRACE {
                                file.write_views_from_imu(&s, now)?;
                            }
                        }
                    }
                    if kind == Kind::BallState
                        && !truth_seen
                        && lows_without_truth > IMU_GRACE
                        && let Ok(b) = BallState::from_bytes(raw)
                        && b.valid == 1
                    {
                        file.write_estimated_ball(&b, now)?;
                    }
                    if kind == Kind::SimTruth
                        && let Ok(t) = SimTruth::from_bytes(raw)
                    {
                        truth_seen = true;
                        if path.len() == BALL_PATH {
                            path.remove(0);
                        }
                        path.push(t.ball_position);
                        file.write_views(&t, &path, joints.as_ref(), now)?;
                    }
                    Ok(())
                });
                if let Err(e) = r {
                    failed = Some(e);
                }
                on_event(Event::Message(kind));
            });
        }
        if let Some(e) = failed {
            return Err(e);
        }
        if stopping {
            break;
        }
        file.flush_if_due(now)?;
        let by_size = rotation.bytes.is_some_and(|b| file.bytes >= b);
        let by_time = rotation
            .seconds
            .is_some_and(|s| (now.saturating_sub(file.opened_ns)) as f64 * 1e-9 >= s);
        if by_size || by_time {
            index += 1;
            let next = open(index)?;
            done.push(std::mem::replace(&mut file, next).finish()?);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    done.push(file.finish()?);
    Ok(done)
}

/// The line `bk-record` prints on stderr once [`Event::Subscribed`]: from then
/// on nothing published is missed.
pub const RECORDING_LINE: &str = "bk-record: recording to";

/// Waits (at most `limit`) until a `bk-record` child's `stderr` has printed
/// [`RECORDING_LINE`]; see [`await_line`].
pub fn await_recording(
    stderr: impl std::io::Read + Send + 'static,
    limit: Duration,
) -> Result<std::thread::JoinHandle<String>, String> {
    await_line(stderr, RECORDING_LINE, "bk-record", limit)
}

/// Waits (at most `limit`, a guard against a hang) until a child's `stderr`
/// has printed a line containing `line` (the child `what` saying it is ready),
/// then keeps draining it in a thread (so the child never blocks on, or dies
/// of, a closed pipe); the thread returns everything read. `Err` says what
/// came instead: the output so far, or that it timed out.
pub fn await_line(
    stderr: impl std::io::Read + Send + 'static,
    line: &'static str,
    what: &str,
    limit: Duration,
) -> Result<std::thread::JoinHandle<String>, String> {
    use std::io::BufRead;
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        let mut told = false;
        for l in std::io::BufReader::new(stderr).lines() {
            let Ok(l) = l else { break };
            all.push_str(&l);
            all.push('\n');
            if !told && l.contains(line) {
                told = true;
                let _ = tx.send(Ok(()));
            }
        }
        if !told {
            let _ = tx.send(Err(all.clone()));
        }
        all
    });
    match rx.recv_timeout(limit) {
        Ok(Ok(())) => Ok(reader),
        Ok(Err(said)) => Err(format!("{what} ended without saying {line:?}: {said}")),
        Err(_) => Err(format!("{what} did not say {line:?} within {limit:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_names_and_publish_times() {
        let p = Path::new("/tmp/run.mcap");
        assert_eq!(rotated_path(p, 0), PathBuf::from("/tmp/run.mcap"));
        assert_eq!(rotated_path(p, 2), PathBuf::from("/tmp/run-002.mcap"));
        let mut c = JointCommand::new();
        c.timestamp_ns = 123_456_789;
        assert_eq!(publish_time(Kind::JointCommand, c.as_bytes()), 123_456_789);
        let mut r = TickRecord::new();
        r.deadline_ns = 5;
        r.now_ns = 7;
        assert_eq!(publish_time(Kind::TickRecord, r.as_bytes()), 7);
        assert_eq!(publish_time(Kind::TickRecord, &[0u8; 3]), 0);
    }
}
