//! Unitree's MotionSwitcher service, the DDS alternative to the remote's
//! L2+R2: before `rt/lowcmd` is obeyed the robot's own motion controller must
//! be released. Requests go out on `rt/api/motion_switcher/request`
//! (`unitree_api::msg::dds_::Request_`), answers come back on
//! `…/response` (`Response_`), matched by the request's identity (its id and
//! API id). The procedure is Unitree's G1 low-level examples': `CheckMode`;
//! while it names a mode, `ReleaseMode` and check again
//! (`../shared/notes/g1-lowlevel-dds.md`, section 4.1).
//!
//! Both messages are final, keyless XCDR1 (little-endian here): 8-byte
//! integers aligned to 8, strings as a `u32` length counting the NUL, the
//! bytes and the NUL, sequences as a `u32` count and the items.

use crate::dds::{DdsError, Endpoints, Frame, endpoints, wait_until};
use rustdds::DomainParticipant;
use std::time::{Duration, Instant};

/// Requests' topic.
pub const REQUEST_TOPIC: &str = "rt/api/motion_switcher/request";
/// Responses' topic.
pub const RESPONSE_TOPIC: &str = "rt/api/motion_switcher/response";
/// Requests' type name.
pub const REQUEST_TYPE: &str = "unitree_api::msg::dds_::Request_";
/// Responses' type name.
pub const RESPONSE_TYPE: &str = "unitree_api::msg::dds_::Response_";
/// API id: which mode is active (answer `{"name": …, "form": …}`).
pub const CHECK_MODE: i64 = 1001;
/// API id: activate a mode (`{"name": …}`).
pub const SELECT_MODE: i64 = 1002;
/// API id: release the active mode (the robot goes limp: debug mode).
pub const RELEASE_MODE: i64 = 1003;

/// A service request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Request {
    /// Identity: unique per request (Unitree uses the monotonic clock, ns).
    pub id: i64,
    /// The API called.
    pub api_id: i64,
    /// Its parameter, JSON.
    pub parameter: String,
}

/// A service response.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Response {
    /// The request's identity.
    pub id: i64,
    /// The request's API id.
    pub api_id: i64,
    /// Status code (0: success; 7001–7009 MotionSwitcher errors).
    pub code: i32,
    /// Data, JSON.
    pub data: String,
}

/// Why a message could not be read.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// It ends early.
    #[error("message ends at byte {0}")]
    Short(usize),
    /// Not little- or big-endian plain CDR.
    #[error("encapsulation {0:#06x} is not CDR")]
    Encapsulation(u16),
    /// A string without its NUL, or not UTF-8.
    #[error("malformed string at byte {0}")]
    String(usize),
}

/// Why releasing the robot's motion control failed.
#[derive(Debug, thiserror::Error)]
pub enum SwitchError {
    /// The DDS side.
    #[error(transparent)]
    Dds(#[from] DdsError),
    /// No answer in time (no MotionSwitcher on this domain and interface?).
    #[error(
        "MotionSwitcher: no answer to API {api_id} within {timeout:?} (is the robot on this domain and interface?)"
    )]
    Timeout {
        /// The API called.
        api_id: i64,
        /// How long it waited.
        timeout: Duration,
    },
    /// The service answered with an error.
    #[error("MotionSwitcher: API {api_id} answered status {code}")]
    Status {
        /// The API called.
        api_id: i64,
        /// Its status code.
        code: i32,
    },
    /// An answer that does not parse.
    #[error("MotionSwitcher: unreadable answer: {0}")]
    Answer(String),
    /// The mode stayed active.
    #[error("MotionSwitcher: mode {0:?} still active after {1} ReleaseMode calls")]
    StillActive(String, u32),
}

struct Writer(Vec<u8>);

impl Writer {
    fn new() -> Writer {
        Writer(vec![0, 1, 0, 0]) // CDR_LE, no options
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn i64(&mut self, v: i64) {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.i32(s.len() as i32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    le: bool,
}

impl Reader<'_> {
    fn new(b: &[u8]) -> Result<Reader<'_>, CdrError> {
        let head = b.get(..4).ok_or(CdrError::Short(b.len()))?;
        let le = match u16::from_be_bytes([head[0], head[1]]) {
            1 => true,
            0 => false,
            other => return Err(CdrError::Encapsulation(other)),
        };
        Ok(Reader { b, at: 4, le })
    }
    fn take(&mut self, n: usize, align: usize) -> Result<&[u8], CdrError> {
        while !(self.at - 4).is_multiple_of(align) {
            self.at += 1;
        }
        let s = self
            .b
            .get(self.at..self.at + n)
            .ok_or(CdrError::Short(self.b.len()))?;
        self.at += n;
        Ok(s)
    }
    fn i64(&mut self) -> Result<i64, CdrError> {
        let a: [u8; 8] = self.take(8, 8)?.try_into().expect("8 bytes");
        Ok(if self.le {
            i64::from_le_bytes(a)
        } else {
            i64::from_be_bytes(a)
        })
    }
    fn i32(&mut self) -> Result<i32, CdrError> {
        let a: [u8; 4] = self.take(4, 4)?.try_into().expect("4 bytes");
        Ok(if self.le {
            i32::from_le_bytes(a)
        } else {
            i32::from_be_bytes(a)
        })
    }
    fn string(&mut self) -> Result<String, CdrError> {
        let n = self.i32()?;
        let at = self.at;
        let n = usize::try_from(n).map_err(|_| CdrError::String(at))?;
        let s = self.take(n, 1)?;
        match s.split_last() {
            Some((0, text)) => String::from_utf8(text.to_vec()).map_err(|_| CdrError::String(at)),
            _ => Err(CdrError::String(at)),
        }
    }
}

impl Request {
    /// The XCDR1 sample (encapsulation header included): lease 0, priority 0,
    /// a reply wanted, no binary part — as Unitree's clients send.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::new();
        w.i64(self.id);
        w.i64(self.api_id);
        w.i64(0); // lease id
        w.i32(0); // priority
        w.0.push(0); // noreply: false
        w.string(&self.parameter);
        w.i32(0); // binary: empty
        w.0
    }

    /// Reads a sample (what a service peer sees).
    pub fn from_cdr(b: &[u8]) -> Result<Request, CdrError> {
        let mut r = Reader::new(b)?;
        let id = r.i64()?;
        let api_id = r.i64()?;
        let _lease = r.i64()?;
        let _priority = r.i32()?;
        let _noreply = r.take(1, 1)?;
        let parameter = r.string()?;
        Ok(Request {
            id,
            api_id,
            parameter,
        })
    }
}

impl Response {
    /// Reads a sample.
    pub fn from_cdr(b: &[u8]) -> Result<Response, CdrError> {
        let mut r = Reader::new(b)?;
        let id = r.i64()?;
        let api_id = r.i64()?;
        let code = r.i32()?;
        let data = r.string()?;
        Ok(Response {
            id,
            api_id,
            code,
            data,
        })
    }

    /// The XCDR1 sample (what a service peer sends), no binary part.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::new();
        w.i64(self.id);
        w.i64(self.api_id);
        w.i32(self.code);
        w.string(&self.data);
        w.i32(0);
        w.0
    }
}

/// A MotionSwitcher client on one participant.
pub struct MotionSwitcher {
    endpoints: Endpoints,
    next_id: i64,
    /// How long to wait for each answer.
    pub timeout: Duration,
}

impl MotionSwitcher {
    /// The client's endpoints on `dp`; waits up to `timeout` for the service to
    /// be discovered before the first call.
    pub fn new(dp: &DomainParticipant, timeout: Duration) -> Result<MotionSwitcher, SwitchError> {
        let endpoints = endpoints(
            dp,
            (RESPONSE_TOPIC, RESPONSE_TYPE, "Response_ reader"),
            (REQUEST_TOPIC, REQUEST_TYPE, "Request_ writer"),
        )?;
        let next_id = bk_runtime::clock::monotonic_ns() as i64;
        Ok(MotionSwitcher {
            endpoints,
            next_id,
            timeout,
        })
    }

    /// Calls `api_id` with `parameter` and waits for its answer (resending
    /// every 200 ms until it comes: the first request may precede discovery).
    pub fn call(&mut self, api_id: i64, parameter: &str) -> Result<Response, SwitchError> {
        self.next_id += 1;
        let req = Request {
            id: self.next_id,
            api_id,
            parameter: parameter.to_string(),
        };
        let frame = Frame(req.to_cdr());
        let end = Instant::now() + self.timeout;
        let mut answer = None;
        while answer.is_none() && Instant::now() < end {
            self.endpoints
                .1
                .write(frame.clone(), None)
                .map_err(|e| DdsError::Write {
                    topic: REQUEST_TOPIC.into(),
                    message: format!("{e:?}"),
                })?;
            let reader = &mut self.endpoints.0;
            wait_until(Duration::from_millis(200), || {
                while let Ok(Some(s)) = reader.take_next_sample() {
                    if let Ok(r) = Response::from_cdr(&s.into_value().0)
                        && r.id == req.id
                        && r.api_id == api_id
                    {
                        answer = Some(r);
                        return true;
                    }
                }
                false
            });
        }
        let r = answer.ok_or(SwitchError::Timeout {
            api_id,
            timeout: self.timeout,
        })?;
        if r.code != 0 {
            return Err(SwitchError::Status {
                api_id,
                code: r.code,
            });
        }
        Ok(r)
    }

    /// The active mode's name ("" when released).
    pub fn check_mode(&mut self) -> Result<String, SwitchError> {
        let r = self.call(CHECK_MODE, "{}")?;
        let v: serde_json::Value = serde_json::from_str(&r.data)
            .map_err(|e| SwitchError::Answer(format!("{e}: {}", r.data)))?;
        v.get("name")
            .and_then(|n| n.as_str())
            .map(str::to_string)
            .ok_or_else(|| SwitchError::Answer(format!("no \"name\" in {}", r.data)))
    }

    /// Unitree's procedure: while a mode is active, `ReleaseMode`, wait
    /// `settle`, check again (at most `attempts` releases). Returns the mode
    /// that was active ("" if none was).
    pub fn release(&mut self, settle: Duration, attempts: u32) -> Result<String, SwitchError> {
        let was = self.check_mode()?;
        let mut now = was.clone();
        let mut calls = 0;
        while !now.is_empty() {
            if calls == attempts {
                return Err(SwitchError::StillActive(now, calls));
            }
            self.call(RELEASE_MODE, "{}")?;
            calls += 1;
            std::thread::sleep(settle);
            now = self.check_mode()?;
        }
        Ok(was)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_lays_out_as_xcdr1_final() {
        let r = Request {
            id: 0x0102030405060708,
            api_id: CHECK_MODE,
            parameter: "{}".into(),
        };
        let b = r.to_cdr();
        // header, identity at 0 and 8, lease at 16, priority at 24, noreply
        // at 28, the string's length at 32 (aligned to 4), "{}\0", then the
        // empty sequence's count aligned to 4 (40).
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4..12], &0x0102030405060708i64.to_le_bytes());
        assert_eq!(&b[12..20], &1001i64.to_le_bytes());
        assert_eq!(&b[20..28], &[0; 8]);
        assert_eq!(&b[28..33], &[0; 5]);
        assert_eq!(&b[36..40], &3u32.to_le_bytes());
        assert_eq!(&b[40..43], b"{}\0");
        assert_eq!(&b[44..48], &[0; 4]);
        assert_eq!(b.len(), 48);
        assert_eq!(Request::from_cdr(&b), Ok(r));
    }

    #[test]
    fn a_response_round_trips_and_bad_ones_are_refused() {
        let r = Response {
            id: -5,
            api_id: RELEASE_MODE,
            code: 7003,
            data: "{\"name\":\"ai\"}".into(),
        };
        let b = r.to_cdr();
        // the string's length right after the status code (20, aligned)
        assert_eq!(&b[24..28], &14u32.to_le_bytes());
        assert_eq!(Response::from_cdr(&b), Ok(r));
        assert_eq!(Response::from_cdr(&b[..20]), Err(CdrError::Short(20)));
        let mut no_nul = b.clone();
        no_nul[28 + 13] = b'x';
        assert_eq!(Response::from_cdr(&no_nul), Err(CdrError::String(28)));
        assert!(matches!(
            Response::from_cdr(&[0, 9, 0, 0]),
            Err(CdrError::Encapsulation(9))
        ));
    }
}
