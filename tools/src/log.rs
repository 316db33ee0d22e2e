//! Reading a recording back: the raw channels of one or more MCAP files (a
//! rotated recording in order) into typed messages, with a clear error for a
//! file that is not MCAP or is truncated, an unknown schema, a missing channel
//! or a message that does not decode — each naming the file, the channel and
//! where in it.

use crate::channels::{Kind, RAW_ENCODING};
use bk_shared::ipc::{JointCommand, Message, RuntimeStatus, SimTruth, TickRecord};
use std::collections::BTreeMap;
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
        if let Some(mut cut) = read_file(p, &mut out)? {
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
    let stream = mcap::MessageStream::new(&bytes)
        .map_err(|e| unreadable(cut(0, "none", 0, e.to_string())))?;
    let mut last = String::from("none");
    let mut last_log_time = 0;
    let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();
    let known: Vec<&str> = Kind::ALL.iter().map(|k| k.type_name()).collect();
    for (n, m) in stream.enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(e) if n == 0 => return Err(unreadable(cut(0, &last, 0, e.to_string()))),
            Err(e) => return Ok(Some(cut(n as u64, &last, last_log_time, e.to_string()))),
        };
        let topic = m.channel.topic.as_str();
        let index = {
            let c = per_topic.entry(topic.to_string()).or_default();
            *c += 1;
            *c - 1
        };
        *out.counts.entry(topic.to_string()).or_default() += 1;
        last = format!("{topic} at {} ns", m.log_time);
        last_log_time = m.log_time;
        if m.channel.message_encoding != RAW_ENCODING {
            continue;
        }
        let schema = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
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
    /// Writing the output.
    #[error("{path}: {source}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Writing MCAP to the output.
    #[error("{path}: writing MCAP: {source}")]
    Mcap {
        /// The output file.
        path: PathBuf,
        /// Cause.
        source: mcap::McapError,
    },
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
    let io = |source| RecoverError::Write {
        path: part.clone(),
        source,
    };
    let mcap_e = |source| RecoverError::Mcap {
        path: part.clone(),
        source,
    };
    let file = std::fs::File::create(&part).map_err(io)?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(concat!("bk-record --recover ", env!("CARGO_PKG_VERSION")))
        .create(std::io::BufWriter::new(file))
        .map_err(mcap_e)?;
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
    let records = mcap::read::ChunkFlattener::new(&bytes).map_err(mcap_e)?;
    for rec in records {
        use mcap::records::Record;
        let rec = match rec {
            Ok(rec) => rec,
            Err(e) => {
                r.cut = Some(damage(&r, &last, e.to_string()));
                break;
            }
        };
        let written = match rec {
            Record::Schema { header, data } => {
                if schemas.insert(header.id) {
                    r.schemas += 1;
                    w.add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                        .map(|_| ())
                } else {
                    Ok(())
                }
            }
            Record::Channel(c) => {
                if let std::collections::btree_map::Entry::Vacant(e) = channels.entry(c.id) {
                    e.insert(c.topic.clone());
                    r.channels += 1;
                    w.add_channel_with_id(
                        c.id,
                        c.schema_id,
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .map(|_| ())
                } else {
                    Ok(())
                }
            }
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
            Record::Metadata(m) => {
                r.metadata += 1;
                w.write_metadata(&m)
            }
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
    std::fs::rename(&part, output).map_err(|source| RecoverError::Write {
        path: output.to_path_buf(),
        source,
    })?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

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
        let read = read(&[input.clone(), full]).unwrap();
        assert_eq!(read.cut.unwrap().files_after, 1);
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
