//! The DDS side, on rustdds (pure Rust RTPS; chosen over a C CycloneDDS
//! binding because it needs no C build and was seen to interoperate with the
//! robot's CycloneDDS 0.10.2 for these types — our own interop test,
//! `tests/tests/g1_dds.rs`, checks it against Debian's libddsc 0.10.2).
//!
//! Samples travel as [`Frame`]s, the CDR bytes with their encapsulation
//! header: the codec and the CRC are ours ([`bk_shared::unitree`]), so a
//! frame with a bad CRC is seen, counted and dropped by the bridge rather
//! than hidden inside a deserialiser. Topics are keyless, the writer says
//! `CDR_LE` (XCDR1), the reader takes plain CDR of either byte order.

use bk_shared::unitree::{LOW_CMD_TYPE, LOW_STATE_TYPE};
use bytes::Bytes;
use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{History, Reliability};
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, RTPSEntity,
    RepresentationIdentifier, TopicKind,
};
use std::net::IpAddr;
use std::time::Duration;

/// One sample's bytes: the 4-byte encapsulation header, then the payload.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame(pub Vec<u8>);

/// Why the DDS side failed.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    /// Creating the participant or an endpoint.
    #[error("DDS {what}: {message}")]
    Create {
        /// What was being created.
        what: &'static str,
        /// rustdds' message.
        message: String,
    },
    /// The interface has no IPv4 address (or does not exist).
    #[error(
        "network interface {0:?} not found or without an IPv4 address (see `ip addr`; g1_bridge.interface in the config)"
    )]
    Interface(String),
    /// Writing a sample.
    #[error("DDS write on {topic}: {message}")]
    Write {
        /// Topic.
        topic: String,
        /// rustdds' message.
        message: String,
    },
}

/// (De)serialises [`Frame`]s unchanged.
pub struct FrameAdapter;

/// The decoder of [`FrameAdapter`].
#[derive(Clone, Copy)]
pub struct FrameDecoder;

/// A decoding error (never produced: every byte string is a frame).
#[derive(Debug, thiserror::Error)]
#[error("frame")]
pub struct FrameError;

const ENCODINGS: [RepresentationIdentifier; 2] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
];

impl rustdds::no_key::DeserializerAdapter<Frame> for FrameAdapter {
    type Error = FrameError;
    type Decoded = Frame;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }

    fn transform_decoded(decoded: Frame) -> Frame {
        decoded
    }
}

impl rustdds::no_key::DefaultDecoder<Frame> for FrameAdapter {
    type Decoder = FrameDecoder;
    const DECODER: FrameDecoder = FrameDecoder;
}

impl<'de> rustdds::no_key::Decode<'de, Frame> for FrameDecoder {
    type Error = FrameError;

    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<Frame, FrameError> {
        let mut v = Vec::with_capacity(input.len() + 4);
        let kind = if encoding == RepresentationIdentifier::CDR_LE {
            1
        } else {
            0
        };
        v.extend_from_slice(&[0, kind, 0, 0]);
        v.extend_from_slice(input);
        Ok(Frame(v))
    }
}

impl rustdds::no_key::SerializerAdapter<Frame> for FrameAdapter {
    type Error = FrameError;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &Frame) -> Result<Bytes, FrameError> {
        Ok(Bytes::copy_from_slice(value.0.get(4..).unwrap_or(&[])))
    }
}

/// The IPv4 addresses of interface `name`.
pub fn interface_addresses(name: &str) -> Result<Vec<IpAddr>, DdsError> {
    let mut out = Vec::new();
    // SAFETY: getifaddrs fills a linked list we walk read-only and free once.
    unsafe {
        let mut head: *mut libc::ifaddrs = std::ptr::null_mut();
        if libc::getifaddrs(&mut head) != 0 {
            return Err(DdsError::Interface(name.to_string()));
        }
        let mut p = head;
        while !p.is_null() {
            let ifa = &*p;
            if !ifa.ifa_addr.is_null()
                && (*ifa.ifa_addr).sa_family as i32 == libc::AF_INET
                && std::ffi::CStr::from_ptr(ifa.ifa_name).to_bytes() == name.as_bytes()
            {
                let sin = &*(ifa.ifa_addr as *const libc::sockaddr_in);
                out.push(IpAddr::from(
                    u32::from_be(sin.sin_addr.s_addr).to_be_bytes(),
                ));
            }
            p = ifa.ifa_next;
        }
        libc::freeifaddrs(head);
    }
    if out.is_empty() {
        Err(DdsError::Interface(name.to_string()))
    } else {
        Ok(out)
    }
}

fn create(what: &'static str, e: impl std::fmt::Debug) -> DdsError {
    DdsError::Create {
        what,
        message: format!("{e:?}"),
    }
}

/// A participant on `domain`, limited to `interface`'s addresses if given.
pub fn participant(domain: u32, interface: Option<&str>) -> Result<DomainParticipant, DdsError> {
    let mut b = DomainParticipantBuilder::new(domain as u16);
    if let Some(name) = interface {
        b = b.with_only_networks(interface_addresses(name)?);
    }
    b.build().map_err(|e| create("participant", e))
}

/// The readers' QoS: best effort, the newest 64 samples (nothing is lost
/// between two polls; the robot's writers are reliable or best effort).
fn reader_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 64 })
        .build()
}

/// The writers' QoS: reliable (matches a reliable or best-effort reader),
/// keep last 1 (a newer command replaces an unsent one).
fn writer_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(0),
        })
        .history(History::KeepLast { depth: 1 })
        .build()
}

/// A keyless topic of one of the two types.
fn topic(dp: &DomainParticipant, name: &str, type_name: &str) -> Result<rustdds::Topic, DdsError> {
    dp.create_topic(
        name.to_string(),
        type_name.to_string(),
        &reader_qos(),
        TopicKind::NoKey,
    )
    .map_err(|e| create("topic", e))
}

/// A reader of `read` and a writer of `write`, each (topic, type name, what
/// to call it in errors), with the readers' and writers' QoS.
pub(crate) type Endpoints = (
    DataReader<Frame, FrameAdapter>,
    DataWriter<Frame, FrameAdapter>,
);

pub(crate) fn endpoints(
    dp: &DomainParticipant,
    read: (&str, &str, &'static str),
    write: (&str, &str, &'static str),
) -> Result<Endpoints, DdsError> {
    let rt = topic(dp, read.0, read.1)?;
    let wt = topic(dp, write.0, write.1)?;
    let sub = dp
        .create_subscriber(&reader_qos())
        .map_err(|e| create("subscriber", e))?;
    let publ = dp
        .create_publisher(&writer_qos())
        .map_err(|e| create("publisher", e))?;
    let reader = sub
        .create_datareader_no_key::<Frame, FrameAdapter>(&rt, Some(reader_qos()))
        .map_err(|e| create(read.2, e))?;
    let writer = publ
        .create_datawriter_no_key::<Frame, FrameAdapter>(&wt, Some(writer_qos()))
        .map_err(|e| create(write.2, e))?;
    Ok((reader, writer))
}

/// The controller's endpoints (the bridge): read the state, write commands.
pub struct ControllerSide {
    /// The participant (kept alive; discovery counts).
    pub participant: DomainParticipant,
    /// `rt/lowstate` reader.
    pub state: DataReader<Frame, FrameAdapter>,
    /// `rt/lowcmd` writer.
    pub command: DataWriter<Frame, FrameAdapter>,
    state_topic: String,
    command_topic: String,
}

/// The robot's endpoints (a simulated robot): write the state, read commands.
pub struct RobotSide {
    /// The participant.
    pub participant: DomainParticipant,
    /// `rt/lowstate` writer.
    pub state: DataWriter<Frame, FrameAdapter>,
    /// `rt/lowcmd` reader.
    pub command: DataReader<Frame, FrameAdapter>,
    state_topic: String,
    command_topic: String,
}

impl ControllerSide {
    /// The bridge's endpoints on `dp`.
    pub fn new(
        dp: DomainParticipant,
        state_topic: &str,
        command_topic: &str,
    ) -> Result<ControllerSide, DdsError> {
        let (state, command) = endpoints(
            &dp,
            (state_topic, LOW_STATE_TYPE, "LowState_ reader"),
            (command_topic, LOW_CMD_TYPE, "LowCmd_ writer"),
        )?;
        Ok(ControllerSide {
            participant: dp,
            state,
            command,
            state_topic: state_topic.to_string(),
            command_topic: command_topic.to_string(),
        })
    }

    /// Every state frame waiting, each with its writer's participant
    /// ([`writer_id`]).
    pub fn take_states(&mut self, out: &mut Vec<(Frame, u64)>) {
        while let Ok(Some(s)) = self.state.take_next_sample() {
            let w = writer_id(&s.sample_info().writer_guid());
            out.push((s.into_value(), w));
        }
    }

    /// The unicast addresses that participant `writer` ([`writer_id`])
    /// advertises for its state writer, from discovery (its own locators, or
    /// its participant's); empty while discovery has not told.
    pub fn state_writer_addresses(&self, writer: u64) -> Vec<IpAddr> {
        let mut out = Vec::new();
        for w in self.participant.discovered_writers() {
            if w.publication_topic_data.topic_name == self.state_topic
                && writer_id(&w.writer_proxy.remote_writer_guid) == writer
            {
                for l in &w.writer_proxy.unicast_locator_list {
                    if !l.is_udp() {
                        continue;
                    }
                    let a = std::net::SocketAddr::from(*l).ip();
                    if !out.contains(&a) {
                        out.push(a);
                    }
                }
            }
        }
        out
    }

    /// Sends one command frame.
    pub fn send(&self, frame: Frame) -> Result<(), DdsError> {
        self.command
            .write(frame, None)
            .map_err(|e| DdsError::Write {
                topic: self.command_topic.clone(),
                message: format!("{e:?}"),
            })
    }

    /// Remote endpoints matched so far: (state writers, command readers).
    pub fn matched(&self) -> (usize, usize) {
        matched(&self.participant, &self.state_topic, &self.command_topic)
    }
}

impl RobotSide {
    /// A simulated robot's endpoints on `dp`.
    pub fn new(
        dp: DomainParticipant,
        state_topic: &str,
        command_topic: &str,
    ) -> Result<RobotSide, DdsError> {
        let (command, state) = endpoints(
            &dp,
            (command_topic, LOW_CMD_TYPE, "LowCmd_ reader"),
            (state_topic, LOW_STATE_TYPE, "LowState_ writer"),
        )?;
        Ok(RobotSide {
            participant: dp,
            state,
            command,
            state_topic: state_topic.to_string(),
            command_topic: command_topic.to_string(),
        })
    }

    /// Every command frame waiting.
    pub fn take_commands(&mut self, out: &mut Vec<Frame>) {
        while let Ok(Some(s)) = self.command.take_next_sample() {
            out.push(s.into_value());
        }
    }

    /// Publishes one state frame.
    pub fn send(&self, frame: Frame) -> Result<(), DdsError> {
        self.state.write(frame, None).map_err(|e| DdsError::Write {
            topic: self.state_topic.clone(),
            message: format!("{e:?}"),
        })
    }

    /// Remote endpoints matched so far: (state readers, command writers).
    pub fn matched(&self) -> (usize, usize) {
        let (w, r) = matched(&self.participant, &self.command_topic, &self.state_topic);
        (r, w)
    }
}

/// The participant a sample's writer belongs to, as a number (the hash of its
/// GUID prefix: one robot, one number).
pub fn writer_id(guid: &rustdds::GUID) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    guid.prefix.hash(&mut h);
    h.finish()
}

/// (writers of `read_topic`, readers of `write_topic`) discovered on other participants.
fn matched(dp: &DomainParticipant, read_topic: &str, write_topic: &str) -> (usize, usize) {
    let own = dp.guid().prefix;
    let writers = dp
        .discovered_writers()
        .iter()
        .filter(|w| {
            w.publication_topic_data.topic_name == read_topic
                && w.writer_proxy.remote_writer_guid.prefix != own
        })
        .count();
    let readers = dp
        .discovered_readers()
        .iter()
        .filter(|r| {
            r.subscription_topic_data.topic_name == write_topic
                && r.reader_proxy.remote_reader_guid.prefix != own
        })
        .count();
    (writers, readers)
}

/// Waits up to `timeout` until `f` holds, polling every millisecond.
pub fn wait_until(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let end = std::time::Instant::now() + timeout;
    while std::time::Instant::now() < end {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    f()
}
