//! Reading a recording back: the raw channels of one or more MCAP files (a
//! rotated recording in order) into typed messages, with a clear error for a
//! file that is not MCAP or is truncated, an unknown schema, a missing channel
//! or a message that does not decode — each naming the file, the channel and
//! where in it.

use crate::channels::{Kind, RAW_ENCODING};
use bk_shared::ipc::{JointCommand, Message, RuntimeStatus, SimTruth, TickRecord};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Why a recording cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Not an MCAP file.
    #[error("{path}: not an MCAP file (no MCAP magic at byte 0)")]
    NotMcap {
        /// File.
        path: PathBuf,
    },
    /// Nothing of the file is readable (a recorder killed before its first
    /// chunk was written, or damage at the start).
    #[error(
        "{path}: unreadable after {messages} messages (of {size} bytes; last good message: {last}): {reason}"
    )]
    Truncated {
        /// File.
        path: PathBuf,
        /// Messages read before the damage.
        messages: u64,
        /// File size, bytes.
        size: u64,
        /// The last message read (channel and log time).
        last: String,
        /// What the reader found.
        reason: String,
    },
    /// A raw channel whose schema this build does not know.
    #[error(
        "{path}: channel {topic} has schema {schema:?}, which this build does not read (known: {known})"
    )]
    UnknownSchema {
        /// File.
        path: PathBuf,
        /// Channel topic.
        topic: String,
        /// Schema name.
        schema: String,
        /// The schemas this build reads.
        known: String,
    },
    /// A channel the replay needs is absent.
    #[error("{path}: no channel {topic} (was {service} recorded?)")]
    MissingChannel {
        /// File (the first of the recording).
        path: PathBuf,
        /// Channel topic.
        topic: String,
        /// What it carries.
        service: &'static str,
    },
    /// A message that does not decode.
    #[error("{path}: channel {topic}, message {index} (log time {log_time_ns} ns): {reason}")]
    BadMessage {
        /// File.
        path: PathBuf,
        /// Channel topic.
        topic: String,
        /// Index of the message within its channel (from 0).
        index: u64,
        /// Its log time.
        log_time_ns: u64,
        /// Why.
        reason: String,
    },
}

/// The messages of a recording that a replay and a report use.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// Tick records, in file order.
    pub records: Vec<TickRecord>,
    /// Joint commands, in file order.
    pub commands: Vec<JointCommand>,
    /// Runtime status records.
    pub status: Vec<RuntimeStatus>,
    /// Simulator ground truth (empty for a robot log).
    pub truth: Vec<SimTruth>,
    /// Messages per topic, every topic of every file.
    pub counts: BTreeMap<String, u64>,
    /// Where the recording stops being readable, when it was cut (a recorder
    /// killed before it finished) or damaged: what is above is the readable
    /// prefix, everything up to that point.
    pub cut: Option<Cut>,
}

/// Where a cut or damaged recording stops being readable.
#[derive(Clone, Debug, PartialEq)]
pub struct Cut {
    /// The file.
    pub path: PathBuf,
    /// Messages of that file read before the cut.
    pub messages: u64,
    /// Its size, bytes.
    pub size: u64,
    /// The last message read (channel and log time).
    pub last: String,
    /// The last message's log time, ns (0: none).
    pub last_log_time_ns: u64,
    /// What the reader found there.
    pub reason: String,
    /// Files of the recording after this one, not read (a replay needs the
    /// ticks in one unbroken run).
    pub files_after: usize,
}

impl std::fmt::Display for Cut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: the file is cut or damaged after {} messages (of {} bytes; last good message: {}): {}",
            self.path.display(),
            self.messages,
            self.size,
            self.last,
            self.reason
        )?;
        if self.files_after > 0 {
            write!(f, "; the {} later file(s) were not read", self.files_after)?;
        }
        Ok(())
    }
}

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayRunError {
    /// The run's configuration or policy.
    #[error(transparent)]
    Startup(#[from] bk_runtime::run::StartupError),
    /// The records.
    #[error(transparent)]
    Replay(#[from] bk_runtime::replay::ReplayError),
}

/// Replays `recording` through the runtime's loop on a fresh controller made
/// from the run's configuration (and policy, if it overrides the configuration's).
pub fn replay(
    config: &Path,
    policy: Option<&Path>,
    recording: &Recording,
    tolerance: f32,
) -> Result<bk_runtime::replay::ReplayReport, ReplayRunError> {
    let prepared = bk_runtime::run::prepare(config, policy)?;
    let mut controller = bk_runtime::Controller::new(prepared.controller, prepared.policy);
    Ok(bk_runtime::replay::replay(
        &mut controller,
        &recording.records,
        &recording.commands,
        tolerance,
    )?)
}

/// The status layout before its trip fields; still read.
const RUNTIME_STATUS_V1: &str = "bk.RuntimeStatus.v1";

fn decode<T: Message>(
    path: &Path,
    topic: &str,
    index: u64,
    log_time_ns: u64,
    data: &[u8],
) -> Result<T, LogError> {
    T::from_bytes(data).map_err(|e| LogError::BadMessage {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        index,
        log_time_ns,
        reason: e.to_string(),
    })
}

/// Reads one or more files (in order) of a recording.
pub fn read(paths: &[PathBuf]) -> Result<Recording, LogError> {
    let mut out = Recording::default();
    for (i, p) in paths.iter().enumerate() {
        let cut = match read_file(p, &mut out) {
            Ok(cut) => cut,
            // A later file of a rotated recording with nothing readable (the
            // recorder killed just after it began it): the recording ends there.
            Err(LogError::Truncated {
                path,
                messages: 0,
                size,
                reason,
                ..
            }) if i > 0 => Some(Cut {
                path,
                messages: 0,
                size,
                last: "none".into(),
                last_log_time_ns: 0,
                reason,
                files_after: 0,
            }),
            Err(e) => return Err(e),
        };
        if let Some(mut cut) = cut {
            cut.files_after = paths.len() - i - 1;
            out.cut = Some(cut);
            break;
        }
    }
    let first = paths.first().cloned().unwrap_or_default();
    for (kind, service) in [
        (Kind::TickRecord, "the runtime's tick_record service"),
        (Kind::JointCommand, "the joint_command service"),
    ] {
        if !out.counts.contains_key(&kind.raw_topic()) {
            return Err(LogError::MissingChannel {
                path: first,
                topic: kind.raw_topic(),
                service,
            });
        }
    }
    Ok(out)
}

/// The largest record a recording may hold, a chunk uncompressed included
/// (128 MiB; `bk-record` closes its chunks at 1 MiB, at most 64 MiB): a
/// damaged or hostile length field is refused instead of allocated.
pub const RECORD_LIMIT: usize = 128 << 20;

/// The records of an MCAP file in memory, in file order, chunks' records in
/// place of the chunks, each record at most [`RECORD_LIMIT`] and every length
/// prefix inside it checked against the record ([`check_lengths`]) before the
/// mcap crate parses it (its string reader allocates what a prefix says).
/// Chunks are opened here, not by the crate: their declared size is checked
/// against the limit and what they hold is walked record by record.
struct Records<'a> {
    reader: mcap::sans_io::LinearReader,
    buf: &'a [u8],
    pending: std::collections::VecDeque<Result<mcap::records::Record<'static>, String>>,
}

impl<'a> Records<'a> {
    fn new(buf: &'a [u8]) -> Records<'a> {
        Records {
            // A record in the file is no longer than the file.
            reader: mcap::sans_io::LinearReader::new_with_options(
                mcap::sans_io::LinearReaderOptions::default()
                    .with_record_length_limit(buf.len().min(RECORD_LIMIT))
                    .with_emit_chunks(true),
            ),
            buf,
            pending: std::collections::VecDeque::new(),
        }
    }
}

/// One record from its opcode and body, lengths checked first.
fn parse(opcode: u8, data: &[u8]) -> Result<mcap::records::Record<'static>, String> {
    check_lengths(opcode, data)?;
    mcap::parse_record(opcode, data)
        .map(|r| r.into_owned())
        .map_err(|e| e.to_string())
}

/// The records a chunk holds: its body decompressed (none or zstd, at most
/// [`RECORD_LIMIT`]) and walked (opcode, 8-byte length, body) to its end.
fn open_chunk(
    header: &mcap::records::ChunkHeader,
    data: &[u8],
) -> Vec<Result<mcap::records::Record<'static>, String>> {
    let size = header.uncompressed_size;
    if size > RECORD_LIMIT as u64 {
        return vec![Err(format!(
            "a chunk declares {size} bytes uncompressed, more than the {RECORD_LIMIT} a record may hold"
        ))];
    }
    let plain = match header.compression.as_str() {
        "" => std::borrow::Cow::Borrowed(data),
        "zstd" => match zstd::bulk::decompress(data, size as usize) {
            Ok(v) if v.len() as u64 == size => std::borrow::Cow::Owned(v),
            Ok(v) => {
                return vec![Err(format!(
                    "a chunk decompresses to {} bytes, its header says {size}",
                    v.len()
                ))];
            }
            Err(e) => return vec![Err(format!("a zstd chunk does not decompress: {e}"))],
        },
        other => {
            return vec![Err(format!(
                "chunk compression {other:?} is not read here (none, zstd)"
            ))];
        }
    };
    let mut out = Vec::new();
    let mut b: &[u8] = &plain;
    while !b.is_empty() {
        if b.len() < 9 {
            out.push(Err(
                "a chunk ends inside a record's opcode and length".into()
            ));
            break;
        }
        let opcode = b[0];
        let len = u64::from_le_bytes(b[1..9].try_into().expect("8 bytes"));
        if len > (b.len() - 9) as u64 {
            out.push(Err(format!(
                "a record of {len} bytes in a chunk with {} left",
                b.len() - 9
            )));
            break;
        }
        let (body, rest) = b[9..].split_at(len as usize);
        let r = parse(opcode, body);
        let failed = r.is_err();
        out.push(r);
        if failed {
            break;
        }
        b = rest;
    }
    out
}

impl Iterator for Records<'_> {
    type Item = Result<mcap::records::Record<'static>, String>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::sans_io::LinearReadEvent;
        if let Some(r) = self.pending.pop_front() {
            return Some(r);
        }
        loop {
            match self.reader.next_event()? {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(self.buf.len());
                    self.reader.insert(n).copy_from_slice(&self.buf[..n]);
                    self.reader.notify_read(n);
                    self.buf = &self.buf[n..];
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    return Some(match parse(opcode, data) {
                        Ok(mcap::records::Record::Chunk { header, data }) => {
                            self.pending.extend(open_chunk(&header, &data));
                            match self.pending.pop_front() {
                                Some(r) => r,
                                None => continue,
                            }
                        }
                        other => other,
                    });
                }
                Err(e) => return Some(Err(e.to_string())),
            }
        }
    }
}

/// A cursor over one record's body for [`check_lengths`].
struct Cur<'a> {
    b: &'a [u8],
    at: usize,
    what: &'static str,
}
impl Cur<'_> {
    fn skip(&mut self, n: u64) -> Result<(), String> {
        let left = (self.b.len() - self.at) as u64;
        if n > left {
            return Err(format!(
                "{} record: a field of {n} bytes where {left} are left",
                self.what
            ));
        }
        self.at += n as usize;
        Ok(())
    }
    fn int(&mut self, n: usize) -> Result<u64, String> {
        let mut v = [0u8; 8];
        let end = self.at + n;
        let Some(b) = self.b.get(self.at..end) else {
            return Err(format!("{} record ends inside a field", self.what));
        };
        v[..n].copy_from_slice(b);
        self.at = end;
        Ok(u64::from_le_bytes(v))
    }
    fn fixed(&mut self, n: usize) -> Result<(), String> {
        self.int(n.min(8)).map(|_| ())
    }
    fn prefixed32(&mut self) -> Result<(), String> {
        let n = self.int(4)?;
        self.skip(n)
    }
    /// An array or integer map of fixed-size entries: the crate reads
    /// whole entries while it is short of the byte length, so a length
    /// that is no whole number of entries would shift every field after it.
    fn entries32(&mut self, entry: u64) -> Result<(), String> {
        let n = self.int(4)?;
        if n % entry != 0 {
            return Err(format!(
                "{} record: an array of {n} bytes is no whole number of {entry}-byte entries",
                self.what
            ));
        }
        self.skip(n)
    }
    fn prefixed64(&mut self) -> Result<(), String> {
        let n = self.int(8)?;
        self.skip(n)
    }
    fn string_map(&mut self) -> Result<(), String> {
        let n = self.int(4)?;
        let end = self.at as u64 + n;
        self.skip(n)?;
        self.at -= n as usize;
        while (self.at as u64) < end {
            self.prefixed32()?;
            self.prefixed32()?;
        }
        if self.at as u64 != end {
            return Err(format!("{} record: a map overruns its length", self.what));
        }
        Ok(())
    }
}

/// Checks that every length prefix of a record (strings, byte arrays, maps
/// and arrays, as the MCAP specification lays each record out) fits inside
/// the record. Fixed-size fields are the parser's to check.
fn check_lengths(opcode: u8, data: &[u8]) -> Result<(), String> {
    let what = match opcode {
        0x01 => "header",
        0x03 => "schema",
        0x04 => "channel",
        0x06 => "chunk",
        0x07 => "message index",
        0x08 => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        0x0C => "metadata",
        0x0D => "metadata index",
        _ => return Ok(()),
    };
    let mut c = Cur {
        b: data,
        at: 0,
        what,
    };
    match opcode {
        0x01 => {
            c.prefixed32()?;
            c.prefixed32()
        }
        0x03 => {
            c.fixed(2)?;
            c.prefixed32()?;
            c.prefixed32()?;
            c.prefixed32()
        }
        0x04 => {
            c.fixed(2)?;
            c.fixed(2)?;
            c.prefixed32()?;
            c.prefixed32()?;
            c.string_map()
        }
        0x06 => {
            for _ in 0..3 {
                c.fixed(8)?;
            }
            c.fixed(4)?;
            c.prefixed32()?;
            c.prefixed64()
        }
        0x07 => {
            c.fixed(2)?;
            // (log time, offset) entries
            c.entries32(16)
        }
        0x08 => {
            for _ in 0..4 {
                c.fixed(8)?;
            }
            // channel id → message index offset
            c.entries32(10)?;
            c.fixed(8)?;
            c.prefixed32()
        }
        0x09 => {
            c.fixed(8)?;
            c.fixed(8)?;
            c.prefixed32()?;
            c.prefixed32()?;
            c.prefixed64()?;
            // the CRC after the data (the mcap crate slices up to it unchecked)
            c.fixed(4)
        }
        0x0A => {
            for _ in 0..5 {
                c.fixed(8)?;
            }
            c.prefixed32()?;
            c.prefixed32()
        }
        0x0B => {
            c.fixed(8)?;
            c.fixed(2)?;
            for _ in 0..4 {
                c.fixed(4)?;
            }
            c.fixed(8)?;
            c.fixed(8)?;
            // channel id → message count
            c.entries32(10)
        }
        0x0C => {
            c.prefixed32()?;
            c.string_map()
        }
        _ => {
            c.fixed(8)?;
            c.fixed(8)?;
            c.prefixed32()
        }
    }
}

/// One message of a recording, with its channel's topic, encoding and schema name.
struct Msg {
    topic: std::rc::Rc<str>,
    encoding: std::rc::Rc<str>,
    schema: std::rc::Rc<str>,
    log_time: u64,
    data: Vec<u8>,
}

/// A channel's topic, message encoding and schema name.
type ChannelNames = (std::rc::Rc<str>, std::rc::Rc<str>, std::rc::Rc<str>);

/// The messages of an MCAP file in memory, in file order, up to its data
/// section's end (what follows repeats the schemas and channels).
struct Messages<'a> {
    records: Records<'a>,
    schemas: HashMap<u16, std::rc::Rc<str>>,
    /// Channel id → (topic, message encoding, schema name).
    channels: HashMap<u16, ChannelNames>,
}

impl<'a> Messages<'a> {
    fn new(buf: &'a [u8]) -> Messages<'a> {
        Messages {
            records: Records::new(buf),
            schemas: HashMap::new(),
            channels: HashMap::new(),
        }
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<Msg, String>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::records::Record;
        loop {
            let r = match self.records.next()? {
                Ok(r) => r,
                Err(e) => return Some(Err(e)),
            };
            match r {
                Record::Schema { header, .. } => {
                    self.schemas.insert(header.id, header.name.into());
                }
                Record::Channel(c) => {
                    let schema = if c.schema_id == 0 {
                        "".into()
                    } else {
                        match self.schemas.get(&c.schema_id) {
                            Some(s) => s.clone(),
                            None => {
                                return Some(Err(format!(
                                    "channel {} ({}) names schema {}, which is not in the file before it",
                                    c.id, c.topic, c.schema_id
                                )));
                            }
                        }
                    };
                    self.channels
                        .insert(c.id, (c.topic.into(), c.message_encoding.into(), schema));
                }
                Record::Message { header, data } => {
                    let Some((topic, encoding, schema)) = self.channels.get(&header.channel_id)
                    else {
                        return Some(Err(format!(
                            "message {} on channel {}, which is not in the file before it",
                            header.sequence, header.channel_id
                        )));
                    };
                    return Some(Ok(Msg {
                        topic: topic.clone(),
                        encoding: encoding.clone(),
                        schema: schema.clone(),
                        log_time: header.log_time,
                        data: data.into_owned(),
                    }));
                }
                Record::DataEnd(_) => return None,
                _ => {}
            }
        }
    }
}

/// The bytes of a recording's file, checked to start as MCAP.
fn read_bytes(path: &Path) -> Result<Vec<u8>, LogError> {
    let bytes = std::fs::read(path).map_err(|source| LogError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(LogError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    Ok(bytes)
}

/// Reads one file into `out`; where it is cut or damaged, what was read stays
/// in `out` and the place is returned. Nothing readable at all is an error.
fn read_file(path: &Path, out: &mut Recording) -> Result<Option<Cut>, LogError> {
    let bytes = read_bytes(path)?;
    read_file_bytes(path, &bytes, out)
}

/// Reads one recording file already in memory (`path` names it in errors),
/// as [`read`] reads each file: up to a cut, or an error.
pub fn read_from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, LogError> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(LogError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut out = Recording::default();
    out.cut = read_file_bytes(path, bytes, &mut out)?;
    Ok(out)
}

fn read_file_bytes(
    path: &Path,
    bytes: &[u8],
    out: &mut Recording,
) -> Result<Option<Cut>, LogError> {
    let cut = |messages: u64, last: &str, last_log_time_ns: u64, reason: String| Cut {
        path: path.to_path_buf(),
        messages,
        size: bytes.len() as u64,
        last: last.to_string(),
        last_log_time_ns,
        reason,
        files_after: 0,
    };
    let unreadable = |c: Cut| LogError::Truncated {
        path: c.path,
        messages: c.messages,
        size: c.size,
        last: c.last,
        reason: c.reason,
    };
    let stream = Messages::new(bytes);
    let mut last = String::from("none");
    let mut last_log_time = 0;
    let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();
    let known: Vec<&str> = Kind::ALL.iter().map(|k| k.type_name()).collect();
    for (n, m) in stream.enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(e) if n == 0 => return Err(unreadable(cut(0, &last, 0, e))),
            Err(e) => return Ok(Some(cut(n as u64, &last, last_log_time, e))),
        };
        let topic = &*m.topic;
        let index = {
            let c = per_topic.entry(topic.to_string()).or_default();
            *c += 1;
            *c - 1
        };
        *out.counts.entry(topic.to_string()).or_default() += 1;
        last = format!("{topic} at {} ns", m.log_time);
        last_log_time = m.log_time;
        if &*m.encoding != RAW_ENCODING {
            continue;
        }
        let schema = &*m.schema;
        if schema == RUNTIME_STATUS_V1 {
            // Recorded before the trip fields: read with no trip.
            let s = RuntimeStatus::from_v1_bytes(&m.data).map_err(|e| LogError::BadMessage {
                path: path.to_path_buf(),
                topic: topic.to_string(),
                index,
                log_time_ns: m.log_time,
                reason: e.to_string(),
            })?;
            out.status.push(s);
            continue;
        }
        let Some(kind) = Kind::from_type_name(schema) else {
            return Err(LogError::UnknownSchema {
                path: path.to_path_buf(),
                topic: topic.to_string(),
                schema: schema.to_string(),
                known: known.join(", "),
            });
        };
        let d = &m.data[..];
        match kind {
            Kind::TickRecord => out.records.push(decode(path, topic, index, m.log_time, d)?),
            Kind::JointCommand => out
                .commands
                .push(decode(path, topic, index, m.log_time, d)?),
            Kind::RuntimeStatus => out.status.push(decode(path, topic, index, m.log_time, d)?),
            Kind::SimTruth => out.truth.push(decode(path, topic, index, m.log_time, d)?),
            Kind::LowState => {
                decode::<bk_shared::ipc::LowState>(path, topic, index, m.log_time, d)?;
            }
            Kind::BallState => {
                decode::<bk_shared::ipc::BallState>(path, topic, index, m.log_time, d)?;
            }
            Kind::Operator => {
                decode::<bk_shared::ipc::OperatorCommand>(path, topic, index, m.log_time, d)?;
            }
        }
    }
    Ok(None)
}

/// What [`recover`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovered {
    /// Messages written.
    pub messages: u64,
    /// Schemas written.
    pub schemas: usize,
    /// Channels written.
    pub channels: usize,
    /// Metadata records written.
    pub metadata: usize,
    /// The last message's log time, ns (0: none).
    pub last_log_time_ns: u64,
    /// Where the input stopped being readable (`None`: it was complete).
    pub cut: Option<Cut>,
}

/// Why a recovery failed.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    /// The input.
    #[error(transparent)]
    Input(#[from] LogError),
    /// The output and the input are the same file.
    #[error("{0}: the recovered file must not replace its input")]
    SameFile(PathBuf),
    /// Creating or writing the output.
    #[error(transparent)]
    Write(#[from] crate::record::McapWriteError),
}

/// Rewrites the readable prefix of a cut or damaged MCAP file `input` (a
/// recorder killed before it finished) as a complete MCAP file `output`, with
/// chunk and message indexes, statistics and summary, that any reader opens:
/// every schema, channel (same ids), metadata record and message (same
/// headers) up to the cut. The output appears whole or not at all (written
/// beside it, then renamed).
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, RecoverError> {
    if input == output
        || std::fs::canonicalize(input)
            .ok()
            .is_some_and(|a| std::fs::canonicalize(output).ok().is_some_and(|b| a == b))
    {
        return Err(RecoverError::SameFile(output.to_path_buf()));
    }
    let bytes = read_bytes(input)?;
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    let part = output.with_file_name(name);
    use crate::record::McapWriteError;
    let io = |source| McapWriteError::Io {
        path: part.clone(),
        source,
    };
    let mcap_e = |source| McapWriteError::Mcap {
        path: part.clone(),
        source,
    };
    let mut w = crate::record::create_mcap(
        &part,
        None,
        concat!("bk-record --recover ", env!("CARGO_PKG_VERSION")),
    )?;
    let mut r = Recovered {
        messages: 0,
        schemas: 0,
        channels: 0,
        metadata: 0,
        last_log_time_ns: 0,
        cut: None,
    };
    let (mut schemas, mut channels) = (std::collections::BTreeSet::new(), BTreeMap::new());
    let mut last = String::from("none");
    let damage = |r: &Recovered, last: &str, reason: String| Cut {
        path: input.to_path_buf(),
        messages: r.messages,
        size: bytes.len() as u64,
        last: last.to_string(),
        last_log_time_ns: r.last_log_time_ns,
        reason,
        files_after: 0,
    };
    for rec in Records::new(&bytes) {
        use mcap::records::Record;
        let rec = match rec {
            Ok(rec) => rec,
            Err(e) => {
                r.cut = Some(damage(&r, &last, e));
                break;
            }
        };
        let written = match rec {
            // Counted once written: a record the writer refuses (a channel
            // of an unknown schema) is the cut, not part of what was recovered.
            Record::Schema { header, data } => {
                if schemas.contains(&header.id) {
                    Ok(())
                } else {
                    w.add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                        .map(|_| {
                            schemas.insert(header.id);
                            r.schemas += 1;
                        })
                }
            }
            Record::Channel(c) => match channels.entry(c.id) {
                std::collections::btree_map::Entry::Occupied(_) => Ok(()),
                std::collections::btree_map::Entry::Vacant(e) => w
                    .add_channel_with_id(
                        c.id,
                        c.schema_id,
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .map(|_| {
                        e.insert(c.topic.clone());
                        r.channels += 1;
                    }),
            },
            Record::Message { header, data } => {
                let topic = channels.get(&header.channel_id).cloned();
                match topic {
                    Some(topic) => {
                        let done = w.write_to_known_channel(&header, &data);
                        if done.is_ok() {
                            r.messages += 1;
                            r.last_log_time_ns = header.log_time;
                            last = format!("{topic} at {} ns", header.log_time);
                        }
                        done
                    }
                    None => Err(mcap::McapError::UnknownChannel(
                        header.sequence,
                        header.channel_id,
                    )),
                }
            }
            Record::Metadata(m) => w.write_metadata(&m).map(|_| r.metadata += 1),
            // The summary section repeats what was read; a complete input ends here.
            Record::DataEnd(_) | Record::Footer(_) => break,
            _ => Ok(()),
        };
        if let Err(e) = written {
            r.cut = Some(damage(&r, &last, e.to_string()));
            break;
        }
    }
    w.finish().map_err(mcap_e)?;
    let mut buf = w.into_inner();
    std::io::Write::flush(&mut buf).map_err(io)?;
    let file = buf.into_inner().map_err(|e| io(e.into_error()))?;
    file.sync_all().map_err(io)?;
    drop(file);
    std::fs::rename(&part, output).map_err(|source| McapWriteError::Io {
        path: output.to_path_buf(),
        source,
    })?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn a_recording_made_before_the_trip_fields_still_reads() {
        // Recorded with bk.RuntimeStatus.v1 (48 bytes, no trip).
        let old = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fuzz/corpus/recording/status-v1.mcap");
        let r = read(&[old]).unwrap();
        assert!(!r.status.is_empty());
        assert!(r.status.iter().all(|s| s.version == RuntimeStatus::VERSION
            && s.trip() == bk_shared::ipc::fault::Trip::NONE));
        assert!(r.status.windows(2).all(|w| w[1].sequence > w[0].sequence));
        // A v1 status of the wrong size names the message.
        let bad = file(
            "v1-short.mcap",
            &[(
                "/bk/status/raw",
                RUNTIME_STATUS_V1,
                vec![vec![1, 0, 0, 0, 9]],
            )],
        );
        let e = read(&[bad]).unwrap_err().to_string();
        assert!(e.contains("/bk/status/raw") && e.contains("48"), "{e}");
    }

    /// An MCAP file with raw channels `(topic, schema name, messages)`.
    fn file(name: &str, channels: &[(&str, &str, Vec<Vec<u8>>)]) -> PathBuf {
        let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
        for (topic, schema, messages) in channels {
            let sid = w.add_schema(schema, RAW_ENCODING, b"").unwrap();
            let cid = w
                .add_channel(sid, topic, RAW_ENCODING, &BTreeMap::new())
                .unwrap();
            for (i, m) in messages.iter().enumerate() {
                let h = mcap::records::MessageHeader {
                    channel_id: cid,
                    sequence: i as u32,
                    log_time: 1000 + i as u64,
                    publish_time: 0,
                };
                w.write_to_known_channel(&h, m).unwrap();
            }
        }
        w.finish().unwrap();
        let bytes = w.into_inner().into_inner();
        let p = std::env::temp_dir().join(format!("bk-log-{}-{name}.mcap", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn cmd() -> Vec<u8> {
        JointCommand::new().as_bytes().to_vec()
    }

    fn rec() -> Vec<u8> {
        TickRecord::new().as_bytes().to_vec()
    }

    #[test]
    fn a_good_file_reads_back() {
        let p = file(
            "good",
            &[
                (
                    "/bk/tick_record/raw",
                    TickRecord::TYPE_NAME,
                    vec![rec(), rec()],
                ),
                (
                    "/bk/joint_command/raw",
                    JointCommand::TYPE_NAME,
                    vec![cmd(), cmd()],
                ),
            ],
        );
        let r = read(std::slice::from_ref(&p)).unwrap();
        assert_eq!((r.records.len(), r.commands.len()), (2, 2));
        // two files of one recording are read in order
        let r = read(&[p.clone(), p]).unwrap();
        assert_eq!(r.records.len(), 4);
    }

    /// A chunked file of `n` tick records and commands, chunks closed every 16.
    fn chunked(n: usize) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .create(Cursor::new(Vec::new()))
            .unwrap();
        let mut ids = Vec::new();
        for (topic, schema) in [
            ("/bk/tick_record/raw", TickRecord::TYPE_NAME),
            ("/bk/joint_command/raw", JointCommand::TYPE_NAME),
        ] {
            let sid = w.add_schema(schema, RAW_ENCODING, b"").unwrap();
            ids.push(
                w.add_channel(sid, topic, RAW_ENCODING, &BTreeMap::new())
                    .unwrap(),
            );
        }
        let mut meta = BTreeMap::new();
        meta.insert("k".to_string(), "v".to_string());
        w.write_metadata(&mcap::records::Metadata {
            name: "bk.clock".into(),
            metadata: meta,
        })
        .unwrap();
        for i in 0..n {
            let mut r = TickRecord::new();
            r.sequence = i as u64 + 1;
            let mut c = JointCommand::new();
            c.sequence = i as u64 + 1;
            for (id, data) in [(ids[0], r.as_bytes()), (ids[1], c.as_bytes())] {
                let h = mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: i as u32,
                    log_time: 1000 + i as u64,
                    publish_time: 7,
                };
                w.write_to_known_channel(&h, data).unwrap();
            }
            if i % 16 == 15 {
                w.flush().unwrap();
            }
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn a_cut_file_reads_to_the_cut_and_recovers_complete() {
        let whole = chunked(100);
        let dir = std::env::temp_dir().join(format!("bk-recover-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (input, output) = (dir.join("in.mcap"), dir.join("out.mcap"));
        let mut seen = 0;
        // Cut everywhere from inside the first chunk to just before the end.
        for len in (300..whole.len()).step_by(97) {
            std::fs::write(&input, &whole[..len]).unwrap();
            let Ok(read) = read(std::slice::from_ref(&input)) else {
                continue; // nothing readable yet: a clear error (tested below)
            };
            // Whole chunks only: ticks 1..=k in order, each with its command
            // (all 100 when the cut is in the summary section).
            let k = read.records.len();
            assert!(k % 16 == 0 || k == 100, "at {len}: {k} records");
            assert_eq!(read.commands.len(), k);
            assert!(
                read.records
                    .iter()
                    .enumerate()
                    .all(|(i, r)| r.sequence == i as u64 + 1)
            );
            let r = recover(&input, &output).unwrap();
            assert_eq!(r.messages, 2 * k as u64);
            assert_eq!((r.schemas, r.channels, r.metadata), (2, 2, 1));
            assert_eq!(r.last_log_time_ns, 1000 + k as u64 - 1);
            if k < 100 {
                let cut = read.cut.clone().expect("a cut file says so");
                assert_eq!(cut.messages, 2 * k as u64);
                assert!(r.cut.is_some());
            }
            let bytes = std::fs::read(&output).unwrap();
            let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
            assert_eq!(summary.stats.unwrap().message_count, 2 * k as u64);
            assert!(!summary.chunk_indexes.is_empty() || k == 0);
            let again = super::read(std::slice::from_ref(&output)).unwrap();
            assert!(again.cut.is_none());
            assert_eq!(again.records, read.records);
            assert_eq!(again.commands, read.commands);
            seen += 1;
        }
        assert!(seen > 10, "{seen} cuts read");
        // A complete file recovers to the same messages, with no cut.
        std::fs::write(&input, &whole).unwrap();
        let r = recover(&input, &output).unwrap();
        assert_eq!((r.messages, r.cut), (200, None));
        // A rotated recording cut in its first file: the later ones are not read.
        std::fs::write(&input, &whole[..whole.len() / 2]).unwrap();
        let full = dir.join("full.mcap");
        std::fs::write(&full, &whole).unwrap();
        let read = read(&[input.clone(), full.clone()]).unwrap();
        assert_eq!(read.cut.unwrap().files_after, 1);
        // …and one whose second file was begun but holds nothing readable yet.
        let begun = dir.join("begun.mcap");
        std::fs::write(&begun, &whole[..200]).unwrap();
        let r = super::read(&[full, begun.clone()]).unwrap();
        assert_eq!(r.records.len(), 100);
        assert!(r.cut.unwrap().path.ends_with("begun.mcap"));
        // Its own input is refused.
        let e = recover(&input, &input).unwrap_err().to_string();
        assert!(e.contains("must not replace its input"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_input_is_a_clear_error() {
        let unknown = file(
            "unknown",
            &[("/bk/low_state/raw", "bk.LowState.v9", vec![vec![0u8; 344]])],
        );
        let e = read(&[unknown]).unwrap_err().to_string();
        assert!(
            e.contains("channel /bk/low_state/raw has schema \"bk.LowState.v9\""),
            "{e}"
        );

        let missing = file(
            "missing",
            &[(
                "/bk/joint_command/raw",
                JointCommand::TYPE_NAME,
                vec![cmd()],
            )],
        );
        let e = read(&[missing]).unwrap_err().to_string();
        assert!(e.contains("no channel /bk/tick_record/raw"), "{e}");

        let short = file(
            "short",
            &[
                ("/bk/tick_record/raw", TickRecord::TYPE_NAME, vec![rec()]),
                (
                    "/bk/joint_command/raw",
                    JointCommand::TYPE_NAME,
                    vec![cmd(), vec![1, 2, 3]],
                ),
            ],
        );
        let e = read(&[short]).unwrap_err().to_string();
        assert!(
            e.contains("channel /bk/joint_command/raw, message 1 (log time 1001 ns)")
                && e.contains("3 bytes, expected 488"),
            "{e}"
        );

        let text = std::env::temp_dir().join(format!("bk-log-{}-text.mcap", std::process::id()));
        std::fs::write(&text, "not a recording").unwrap();
        let e = read(&[text]).unwrap_err().to_string();
        assert!(e.contains("not an MCAP file"), "{e}");

        let e = read(&[PathBuf::from("/nonexistent/run.mcap")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/run.mcap"), "{e}");
    }
}
