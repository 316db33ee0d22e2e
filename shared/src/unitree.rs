//! The Unitree G1's low-level DDS messages, `unitree_hg::msg::dds_::LowCmd_`
//! and `LowState_`, as the robot's CycloneDDS 0.10.2 puts them on the wire and
//! as unitree_sdk2 checksums them; and the map between their 29-DoF motor slots
//! and our 23 joints.
//!
//! Facts (field lists, offsets, sizes, CRC and its test vectors) from
//! `../shared/notes/g1-lowlevel-dds.md`, which cites unitree_sdk2's generated
//! headers. Both types are `@final`, keyless and written as XCDR1 (plain CDR,
//! little endian, encapsulation header `00 01 00 00`): 1004 and 2092 bytes
//! with the header.
//!
//! The CRC is not over the CDR bytes but over the C struct's memory image
//! (natural alignment, zero padding), read as little-endian 32-bit words, all
//! but the last (the `crc` field itself), each fed most-significant bit first
//! into CRC-32/MPEG-2 (polynomial `0x04C11DB7`, init `0xFFFFFFFF`, no final
//! XOR). One serialisation routine per type writes both images: the CDR one
//! aligns each primitive relative to the payload start, the C one also aligns
//! and pads every nested struct to 4 bytes ([`Layout`]).
//!
//! Everything here is `no_std` and allocation-free: frames are fixed arrays.

use crate::joints::NUM_JOINTS;

/// Topic the robot reads commands from.
pub const LOW_CMD_TOPIC: &str = "rt/lowcmd";
/// Topic the robot publishes its state on.
pub const LOW_STATE_TOPIC: &str = "rt/lowstate";
/// DDS type name of [`LowCmd`].
pub const LOW_CMD_TYPE: &str = "unitree_hg::msg::dds_::LowCmd_";
/// DDS type name of [`LowState`].
pub const LOW_STATE_TYPE: &str = "unitree_hg::msg::dds_::LowState_";

/// Motor slots in both messages.
pub const MOTOR_SLOTS: usize = 35;
/// Slots the 29-DoF G1 uses (0–28); 29–34 stay off.
pub const G1_MOTORS: usize = 29;
/// Serialised [`LowCmd`] with its 4-byte encapsulation header.
pub const LOW_CMD_CDR_LEN: usize = 1004;
/// Serialised [`LowState`] with its 4-byte encapsulation header.
pub const LOW_STATE_CDR_LEN: usize = 2092;
/// `sizeof(LowCmd_)` in C, the CRC's input (the last word is the CRC).
pub const LOW_CMD_C_LEN: usize = 1004;
/// `sizeof(LowState_)` in C.
pub const LOW_STATE_C_LEN: usize = 2092;
/// The encapsulation header of little-endian plain CDR (XCDR1), `CDR_LE`.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The encapsulation header of big-endian plain CDR, `CDR_BE` (read, never written).
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// The motor slot of each of our joints (joint-table order): slots 0–18 one to
/// one (legs, waist, left arm to the elbow), our 19–22 (right arm) at slots
/// 22–25; the wrists (19–21, 26–28) are not our joints.
pub const MOTOR_OF_JOINT: [usize; NUM_JOINTS] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 22, 23, 24, 25,
];
/// The G1's wrist motors (left roll/pitch/yaw, right roll/pitch/yaw), held at
/// zero by the bridge.
pub const WRIST_MOTORS: [usize; 6] = [19, 20, 21, 26, 27, 28];

/// `mode_pr` 0: serial pitch/roll control of the ankles and waist (the URDF's joints).
pub const MODE_PR_SERIAL: u8 = 0;
/// `MotorCmd_::mode` that enables a motor.
pub const MOTOR_ENABLE: u8 = 1;

/// One motor's command, `unitree_hg::msg::dds_::MotorCmd_`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorCmd {
    /// 1 enable, 0 disable.
    pub mode: u8,
    /// Position target, rad.
    pub q: f32,
    /// Velocity target, rad/s.
    pub dq: f32,
    /// Feed-forward torque, N·m.
    pub tau: f32,
    /// Stiffness, N·m/rad.
    pub kp: f32,
    /// Damping, N·m·s/rad.
    pub kd: f32,
    /// Reserved.
    pub reserve: u32,
}

/// `unitree_hg::msg::dds_::LowCmd_`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowCmd {
    /// 0: serial pitch/roll ([`MODE_PR_SERIAL`]), 1: parallel A/B.
    pub mode_pr: u8,
    /// Echo of the robot's [`LowState::mode_machine`].
    pub mode_machine: u8,
    /// The 35 motor slots.
    pub motor_cmd: [MotorCmd; MOTOR_SLOTS],
    /// Reserved.
    pub reserve: [u32; 4],
    /// [`LowCmd::compute_crc`] of the rest.
    pub crc: u32,
}

/// `unitree_hg::msg::dds_::IMUState_`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuState {
    /// Orientation `(w, x, y, z)`.
    pub quaternion: [f32; 4],
    /// Angular velocity, rad/s, body frame.
    pub gyroscope: [f32; 3],
    /// Specific force, m/s², body frame.
    pub accelerometer: [f32; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f32; 3],
    /// Temperature.
    pub temperature: i16,
}

/// `unitree_hg::msg::dds_::MotorState_`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorState {
    /// Motor mode.
    pub mode: u8,
    /// Position, rad.
    pub q: f32,
    /// Velocity, rad/s.
    pub dq: f32,
    /// Acceleration, rad/s².
    pub ddq: f32,
    /// Estimated torque, N·m.
    pub tau_est: f32,
    /// Temperatures.
    pub temperature: [i16; 2],
    /// Voltage.
    pub vol: f32,
    /// Sensor words.
    pub sensor: [u32; 2],
    /// Motor state flags.
    pub motorstate: u32,
    /// Reserved.
    pub reserve: [u32; 4],
}

/// `unitree_hg::msg::dds_::LowState_`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowState {
    /// Version words.
    pub version: [u32; 2],
    /// The robot's `mode_pr`.
    pub mode_pr: u8,
    /// The robot's machine type, echoed in every [`LowCmd`].
    pub mode_machine: u8,
    /// Tick counter (ms in Unitree's simulator).
    pub tick: u32,
    /// The pelvis IMU.
    pub imu_state: ImuState,
    /// The 35 motor slots.
    pub motor_state: [MotorState; MOTOR_SLOTS],
    /// The wireless remote's 40 bytes ([`Remote::decode`]).
    pub wireless_remote: [u8; 40],
    /// Reserved.
    pub reserve: [u32; 4],
    /// [`LowState::compute_crc`] of the rest.
    pub crc: u32,
}

impl Default for LowCmd {
    fn default() -> Self {
        LowCmd {
            mode_pr: 0,
            mode_machine: 0,
            motor_cmd: [MotorCmd::default(); MOTOR_SLOTS],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

impl Default for LowState {
    fn default() -> Self {
        LowState {
            version: [0; 2],
            mode_pr: 0,
            mode_machine: 0,
            tick: 0,
            imu_state: ImuState::default(),
            motor_state: [MotorState::default(); MOTOR_SLOTS],
            wireless_remote: [0; 40],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

/// Why bytes are not a valid frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// Not the type's serialised size.
    Size {
        /// The DDS type.
        type_name: &'static str,
        /// Bytes given.
        found: usize,
        /// Bytes expected.
        expected: usize,
    },
    /// An encapsulation other than plain CDR (e.g. XCDR2, `00 07`).
    Encapsulation {
        /// The DDS type.
        type_name: &'static str,
        /// The header's first two bytes.
        found: [u8; 2],
    },
}

impl core::fmt::Display for WireError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            WireError::Size {
                type_name,
                found,
                expected,
            } => write!(f, "{type_name}: {found} bytes, expected {expected} (XCDR1)"),
            WireError::Encapsulation { type_name, found } => write!(
                f,
                "{type_name}: encapsulation {:02x} {:02x}, expected plain CDR (00 01 little endian or 00 00 big endian)",
                found[0], found[1]
            ),
        }
    }
}

impl core::error::Error for WireError {}

/// Which memory image a [`Layout`] writes or reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Image {
    /// XCDR1 payload: primitives aligned to their size from the payload start.
    Cdr,
    /// The C struct: primitives aligned likewise, and every nested struct
    /// aligned and padded to 4 bytes (the members' largest alignment).
    C,
}

/// A cursor over a fixed buffer that writes or reads primitives at their
/// aligned offsets; padding is written as zero.
struct Layout<'a> {
    buf: &'a mut [u8],
    pos: usize,
    image: Image,
    big_endian: bool,
    write: bool,
}

impl Layout<'_> {
    fn align(&mut self, n: usize) {
        let p = self.pos.div_ceil(n) * n;
        if self.write {
            self.buf[self.pos..p].fill(0);
        }
        self.pos = p;
    }

    /// The start or end of a nested struct (C image only).
    fn structure(&mut self) {
        if self.image == Image::C {
            self.align(4);
        }
    }

    fn bytes<const N: usize>(&mut self, v: &mut [u8; N]) {
        self.align(N);
        let s = &mut self.buf[self.pos..self.pos + N];
        if self.write {
            if self.big_endian {
                let mut r = *v;
                r.reverse();
                s.copy_from_slice(&r);
            } else {
                s.copy_from_slice(v);
            }
        } else {
            v.copy_from_slice(s);
            if self.big_endian {
                v.reverse();
            }
        }
        self.pos += N;
    }

    fn u8(&mut self, v: &mut u8) {
        let mut b = [*v];
        self.bytes(&mut b);
        *v = b[0];
    }

    fn i16(&mut self, v: &mut i16) {
        let mut b = v.to_le_bytes();
        self.bytes(&mut b);
        *v = i16::from_le_bytes(b);
    }

    fn u32(&mut self, v: &mut u32) {
        let mut b = v.to_le_bytes();
        self.bytes(&mut b);
        *v = u32::from_le_bytes(b);
    }

    fn f32(&mut self, v: &mut f32) {
        let mut b = v.to_le_bytes();
        self.bytes(&mut b);
        *v = f32::from_le_bytes(b);
    }
}

impl MotorCmd {
    fn visit(&mut self, l: &mut Layout<'_>) {
        l.structure();
        l.u8(&mut self.mode);
        for v in [
            &mut self.q,
            &mut self.dq,
            &mut self.tau,
            &mut self.kp,
            &mut self.kd,
        ] {
            l.f32(v);
        }
        l.u32(&mut self.reserve);
        l.structure();
    }
}

impl ImuState {
    fn visit(&mut self, l: &mut Layout<'_>) {
        l.structure();
        for v in self
            .quaternion
            .iter_mut()
            .chain(&mut self.gyroscope)
            .chain(&mut self.accelerometer)
            .chain(&mut self.rpy)
        {
            l.f32(v);
        }
        l.i16(&mut self.temperature);
        l.structure();
    }
}

impl MotorState {
    fn visit(&mut self, l: &mut Layout<'_>) {
        l.structure();
        l.u8(&mut self.mode);
        for v in [&mut self.q, &mut self.dq, &mut self.ddq, &mut self.tau_est] {
            l.f32(v);
        }
        for t in &mut self.temperature {
            l.i16(t);
        }
        l.f32(&mut self.vol);
        for s in &mut self.sensor {
            l.u32(s);
        }
        l.u32(&mut self.motorstate);
        for r in &mut self.reserve {
            l.u32(r);
        }
        l.structure();
    }
}

/// The CRC-32/MPEG-2 table (polynomial `0x04C11DB7`, not reflected).
const MPEG2: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u32) << 24;
        let mut k = 0;
        while k < 8 {
            c = if c & 0x8000_0000 != 0 {
                (c << 1) ^ 0x04C1_1DB7
            } else {
                c << 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

/// CRC-32/MPEG-2 over `image` read as little-endian words, all but the last:
/// unitree_sdk2's `Crc32Core(ptr, sizeof >> 2 − 1)`, which feeds each word
/// most-significant bit first — the table-driven form over each word's
/// big-endian bytes (the bitwise loop is kept in the tests as the reference).
pub fn crc32_core(image: &[u8]) -> u32 {
    let words = image.len() / 4;
    let mut crc = 0xFFFF_FFFFu32;
    for w in image.chunks_exact(4).take(words.saturating_sub(1)) {
        for &b in [w[3], w[2], w[1], w[0]].iter() {
            crc = (crc << 8) ^ MPEG2[(((crc >> 24) ^ b as u32) & 0xFF) as usize];
        }
    }
    crc
}

/// Checks the encapsulation header and size; returns whether it is big endian.
fn header(type_name: &'static str, bytes: &[u8], expected: usize) -> Result<bool, WireError> {
    if bytes.len() != expected {
        return Err(WireError::Size {
            type_name,
            found: bytes.len(),
            expected,
        });
    }
    match [bytes[0], bytes[1]] {
        [0x00, 0x01] => Ok(false),
        [0x00, 0x00] => Ok(true),
        found => Err(WireError::Encapsulation { type_name, found }),
    }
}

/// What the two frame types share: one visitor that writes both images.
trait Wire: Copy + Default {
    /// The DDS type name (for errors).
    const TYPE_NAME: &'static str;
    /// Visits every field in declaration order.
    fn visit(&mut self, l: &mut Layout<'_>);
}

impl Wire for LowCmd {
    const TYPE_NAME: &'static str = LOW_CMD_TYPE;
    fn visit(&mut self, l: &mut Layout<'_>) {
        LowCmd::visit(self, l)
    }
}

impl Wire for LowState {
    const TYPE_NAME: &'static str = LOW_STATE_TYPE;
    fn visit(&mut self, l: &mut Layout<'_>) {
        LowState::visit(self, l)
    }
}

/// `frame`'s `image` written into `out`.
fn write_image<T: Wire>(frame: &T, image: Image, out: &mut [u8]) {
    let mut copy = *frame;
    copy.visit(&mut Layout {
        buf: out,
        pos: 0,
        image,
        big_endian: false,
        write: true,
    });
}

/// The C struct image (zero padding); `N` is `sizeof` in C.
fn c_image<T: Wire, const N: usize>(frame: &T) -> [u8; N] {
    let mut out = [0u8; N];
    write_image(frame, Image::C, &mut out);
    out
}

/// XCDR1 bytes with the `CDR_LE` header; `N` includes it.
fn to_cdr<T: Wire, const N: usize>(frame: &T) -> [u8; N] {
    let mut out = [0u8; N];
    out[..4].copy_from_slice(&CDR_LE);
    write_image(frame, Image::Cdr, &mut out[4..]);
    out
}

/// From plain-CDR bytes of exactly `N` (header included), either byte order.
fn from_cdr<T: Wire, const N: usize>(bytes: &[u8]) -> Result<T, WireError> {
    let big_endian = header(T::TYPE_NAME, bytes, N)?;
    let mut buf = [0u8; N];
    buf.copy_from_slice(bytes);
    let mut v = T::default();
    v.visit(&mut Layout {
        buf: &mut buf[4..],
        pos: 0,
        image: Image::Cdr,
        big_endian,
        write: false,
    });
    Ok(v)
}

impl LowCmd {
    fn visit(&mut self, l: &mut Layout<'_>) {
        l.u8(&mut self.mode_pr);
        l.u8(&mut self.mode_machine);
        for m in &mut self.motor_cmd {
            m.visit(l);
        }
        for r in &mut self.reserve {
            l.u32(r);
        }
        l.u32(&mut self.crc);
    }

    /// The C struct image unitree_sdk2 checksums (zero padding).
    pub fn c_image(&self) -> [u8; LOW_CMD_C_LEN] {
        c_image(self)
    }

    /// The CRC unitree_sdk2 computes for this frame (the `crc` field ignored).
    pub fn compute_crc(&self) -> u32 {
        crc32_core(&self.c_image())
    }

    /// This frame with its CRC filled in.
    pub fn with_crc(mut self) -> LowCmd {
        self.crc = self.compute_crc();
        self
    }

    /// Whether the `crc` field matches the rest.
    pub fn crc_ok(&self) -> bool {
        self.crc == self.compute_crc()
    }

    /// XCDR1 (`CDR_LE`) bytes, header included.
    pub fn to_cdr(&self) -> [u8; LOW_CMD_CDR_LEN] {
        to_cdr(self)
    }

    /// From plain-CDR bytes, header included (little or big endian).
    pub fn from_cdr(bytes: &[u8]) -> Result<LowCmd, WireError> {
        from_cdr::<LowCmd, LOW_CMD_CDR_LEN>(bytes)
    }
}

impl LowState {
    fn visit(&mut self, l: &mut Layout<'_>) {
        for v in &mut self.version {
            l.u32(v);
        }
        l.u8(&mut self.mode_pr);
        l.u8(&mut self.mode_machine);
        l.u32(&mut self.tick);
        self.imu_state.visit(l);
        for m in &mut self.motor_state {
            m.visit(l);
        }
        for b in &mut self.wireless_remote {
            l.u8(b);
        }
        for r in &mut self.reserve {
            l.u32(r);
        }
        l.u32(&mut self.crc);
    }

    /// The C struct image unitree_sdk2 checksums (zero padding).
    pub fn c_image(&self) -> [u8; LOW_STATE_C_LEN] {
        c_image(self)
    }

    /// The CRC unitree_sdk2 computes for this frame (the `crc` field ignored).
    pub fn compute_crc(&self) -> u32 {
        crc32_core(&self.c_image())
    }

    /// This frame with its CRC filled in.
    pub fn with_crc(mut self) -> LowState {
        self.crc = self.compute_crc();
        self
    }

    /// Whether the `crc` field matches the rest.
    pub fn crc_ok(&self) -> bool {
        self.crc == self.compute_crc()
    }

    /// XCDR1 (`CDR_LE`) bytes, header included.
    pub fn to_cdr(&self) -> [u8; LOW_STATE_CDR_LEN] {
        to_cdr(self)
    }

    /// From plain-CDR bytes, header included (little or big endian).
    pub fn from_cdr(bytes: &[u8]) -> Result<LowState, WireError> {
        from_cdr::<LowState, LOW_STATE_CDR_LEN>(bytes)
    }
}

/// A button of the wireless remote: its bit in the key word (bytes 2–3, little endian).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Button {
    /// R1.
    R1 = 0,
    /// L1.
    L1 = 1,
    /// Start.
    Start = 2,
    /// Select.
    Select = 3,
    /// R2.
    R2 = 4,
    /// L2.
    L2 = 5,
    /// F1.
    F1 = 6,
    /// F2.
    F2 = 7,
    /// A.
    A = 8,
    /// B.
    B = 9,
    /// X.
    X = 10,
    /// Y.
    Y = 11,
    /// Up.
    Up = 12,
    /// Right.
    Right = 13,
    /// Down.
    Down = 14,
    /// Left.
    Left = 15,
}

impl Button {
    /// Every button, in bit order.
    pub const ALL: [Button; 16] = [
        Button::R1,
        Button::L1,
        Button::Start,
        Button::Select,
        Button::R2,
        Button::L2,
        Button::F1,
        Button::F2,
        Button::A,
        Button::B,
        Button::X,
        Button::Y,
        Button::Up,
        Button::Right,
        Button::Down,
        Button::Left,
    ];

    /// Its bit in [`Remote::keys`].
    pub const fn mask(self) -> u16 {
        1 << self as u16
    }

    /// From its name, case-insensitive (`"start"`, `"l2"`, …).
    pub fn from_name(name: &str) -> Option<Button> {
        const NAMES: [&str; 16] = [
            "r1", "l1", "start", "select", "r2", "l2", "f1", "f2", "a", "b", "x", "y", "up",
            "right", "down", "left",
        ];
        NAMES
            .iter()
            .position(|n| n.eq_ignore_ascii_case(name))
            .map(|i| Button::ALL[i])
    }
}

/// The wireless remote as `LowState_::wireless_remote` carries it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Remote {
    /// Button bits ([`Button::mask`]).
    pub keys: u16,
    /// Left stick x.
    pub lx: f32,
    /// Right stick x.
    pub rx: f32,
    /// Right stick y.
    pub ry: f32,
    /// L2 analog.
    pub l2: f32,
    /// Left stick y.
    pub ly: f32,
}

impl Remote {
    /// Decodes the 40 bytes: keys at 2–3, then lx, rx, ry, L2, ly as f32 LE.
    pub fn decode(b: &[u8; 40]) -> Remote {
        let f = |i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        Remote {
            keys: u16::from_le_bytes([b[2], b[3]]),
            lx: f(4),
            rx: f(8),
            ry: f(12),
            l2: f(16),
            ly: f(20),
        }
    }

    /// The 40 bytes of this state (head and idle bytes zero).
    pub fn encode(&self) -> [u8; 40] {
        let mut b = [0u8; 40];
        b[2..4].copy_from_slice(&self.keys.to_le_bytes());
        for (i, v) in [self.lx, self.rx, self.ry, self.l2, self.ly]
            .into_iter()
            .enumerate()
        {
            b[4 + 4 * i..8 + 4 * i].copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// Whether every button of `combo` is held.
    pub fn held(&self, combo: u16) -> bool {
        combo != 0 && self.keys & combo == combo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The note's second vector: mode_machine 5, motors 0–28 enabled with
    /// q = (float)(0.1 i), kp 40, kd 1.
    fn vector_cmd() -> LowCmd {
        let mut c = LowCmd {
            mode_machine: 5,
            ..LowCmd::default()
        };
        for (i, m) in c.motor_cmd.iter_mut().enumerate().take(G1_MOTORS) {
            *m = MotorCmd {
                mode: 1,
                q: (0.1f64 * i as f64) as f32,
                kp: 40.0,
                kd: 1.0,
                ..MotorCmd::default()
            };
        }
        c
    }

    #[test]
    fn crc_test_vectors_from_the_note() {
        assert_eq!(LowCmd::default().compute_crc(), 0xFE17_2F9F);
        assert_eq!(LowState::default().compute_crc(), 0xD64B_B04A);
        assert_eq!(vector_cmd().compute_crc(), 0x2D82_BC79);
    }

    /// unitree_sdk2's loop, bit by bit, as the note transcribes it.
    fn crc32_core_bitwise(image: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for w in image.chunks_exact(4).take(image.len() / 4 - 1) {
            let data = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
            let mut xbit = 1u32 << 31;
            for _ in 0..32 {
                if crc & 0x8000_0000 != 0 {
                    crc <<= 1;
                    crc ^= 0x04C1_1DB7;
                } else {
                    crc <<= 1;
                }
                if data & xbit != 0 {
                    crc ^= 0x04C1_1DB7;
                }
                xbit >>= 1;
            }
        }
        crc
    }

    #[test]
    fn the_table_equals_unitrees_bitwise_loop() {
        let mut x = 0x1234_5678u32;
        for len in [8usize, 12, 64, 1004, 2092] {
            let mut img = std::vec![0u8; len];
            for b in img.iter_mut() {
                x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                *b = (x >> 24) as u8;
            }
            assert_eq!(crc32_core(&img), crc32_core_bitwise(&img), "{len} bytes");
        }
        assert_eq!(
            crc32_core_bitwise(&LowCmd::default().c_image()),
            0xFE17_2F9F
        );
    }

    #[test]
    fn the_crc_is_crc32_mpeg2() {
        // The core reads LE words MSB first: bytes laid out as big-endian
        // words give the bytewise CRC-32/MPEG-2 of the string (the final word
        // is the ignored CRC slot). The bytewise form is pinned by the
        // catalogue's check value "123456789" → 0x0376E6E7.
        let bytes = *b"12345678";
        let mut image = [0u8; 12];
        for (w, c) in image.chunks_exact_mut(4).zip(bytes.chunks_exact(4)) {
            w.copy_from_slice(&[c[3], c[2], c[1], c[0]]);
        }
        assert_eq!(crc32_core(&image), mpeg2(b"12345678"));
        assert_eq!(mpeg2(b"123456789"), 0x0376_E6E7);
    }

    /// Bytewise CRC-32/MPEG-2 (the textbook form), for the check above.
    fn mpeg2(data: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in data {
            crc ^= (b as u32) << 24;
            for _ in 0..8 {
                crc = if crc & 0x8000_0000 != 0 {
                    (crc << 1) ^ 0x04C1_1DB7
                } else {
                    crc << 1
                };
            }
        }
        crc
    }

    #[test]
    fn cdr_offsets_are_the_notes() {
        let mut c = vector_cmd();
        c.motor_cmd[1].mode = 7;
        c.reserve[0] = 0xAABB_CCDD;
        c.crc = 0x1122_3344;
        let b = c.to_cdr();
        let p = &b[4..];
        assert_eq!(b[..4], CDR_LE);
        assert_eq!(p[1], 5, "mode_machine at 1");
        assert_eq!(p[2], 1, "motor 0 mode at 2");
        assert_eq!(
            f32::from_le_bytes(p[16..20].try_into().unwrap()),
            40.0,
            "kp 0 at 16"
        );
        assert_eq!(p[28], 7, "motor 1 mode at 28");
        let q1 = f32::from_le_bytes(p[32..36].try_into().unwrap());
        assert_eq!(q1, 0.1f32, "motor 1 q at 32");
        assert_eq!(&p[980..984], &0xAABB_CCDDu32.to_le_bytes());
        assert_eq!(&p[996..1000], &0x1122_3344u32.to_le_bytes());
        let mut s = LowState {
            mode_machine: 5,
            tick: 77,
            ..LowState::default()
        };
        s.motor_state[0].mode = 3;
        s.motor_state[0].q = 1.5;
        s.motor_state[1].mode = 4;
        s.motor_state[1].q = 2.5;
        s.wireless_remote[0] = 0xEE;
        s.crc = 9;
        let b = s.to_cdr();
        let p = &b[4..];
        assert_eq!(p[9], 5);
        assert_eq!(p[12], 77, "tick at 12");
        assert_eq!(p[70], 3, "motor_state[0].mode at 70");
        assert_eq!(f32::from_le_bytes(p[72..76].try_into().unwrap()), 1.5);
        assert_eq!(p[124], 4, "motor_state[1].mode at 124");
        assert_eq!(f32::from_le_bytes(p[128..132].try_into().unwrap()), 2.5);
        assert_eq!(p[2028], 0xEE, "wireless_remote at 2028");
        assert_eq!(p[2084], 9, "crc at 2084");
    }

    #[test]
    fn c_image_offsets_are_the_notes() {
        let c = vector_cmd();
        let img = c.c_image();
        assert_eq!(img[4], 1, "motor_cmd at offset 4");
        assert_eq!(img[2], 0);
        assert_eq!(img[3], 0);
        assert_eq!(img[4 + 28], 1, "28-byte MotorCmd_");
        let mut s = LowState::default();
        s.motor_state[0].mode = 3;
        s.wireless_remote[0] = 0xEE;
        s.crc = 0xFFFF_FFFF;
        let img = s.c_image();
        assert_eq!(img[72], 3, "motor_state at 72");
        assert_eq!(img[2032], 0xEE, "wireless_remote at 2032");
        assert_eq!(&img[2088..], &[0xFF; 4], "crc last");
    }

    #[test]
    fn cdr_round_trips_and_checks_its_header() {
        let c = vector_cmd().with_crc();
        let back = LowCmd::from_cdr(&c.to_cdr()).unwrap();
        assert_eq!(back, c);
        assert!(back.crc_ok());
        let mut s = LowState {
            mode_machine: 5,
            tick: 1234,
            ..LowState::default()
        };
        s.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0];
        s.imu_state.temperature = -3;
        s.motor_state[25].tau_est = -2.25;
        s.motor_state[3].temperature = [40, -1];
        let s = s.with_crc();
        let back = LowState::from_cdr(&s.to_cdr()).unwrap();
        assert_eq!(back, s);
        assert!(back.crc_ok());
        let mut bad = s;
        bad.motor_state[0].q = 0.5;
        assert!(!bad.crc_ok());

        let mut b = s.to_cdr();
        b[1] = 0x07;
        assert_eq!(
            LowState::from_cdr(&b),
            Err(WireError::Encapsulation {
                type_name: LOW_STATE_TYPE,
                found: [0, 7]
            })
        );
        assert!(matches!(
            LowCmd::from_cdr(&[0u8; 1012]),
            Err(WireError::Size { found: 1012, .. })
        ));
    }

    #[test]
    fn big_endian_cdr_reads() {
        let c = vector_cmd().with_crc();
        let le = c.to_cdr();
        // Re-encode big endian by hand: every primitive byte-swapped at the same offsets.
        let mut be = LowCmd::default().to_cdr();
        be[..4].copy_from_slice(&CDR_BE);
        let mut copy = c;
        let mut l = Layout {
            buf: &mut be[4..],
            pos: 0,
            image: Image::Cdr,
            big_endian: true,
            write: true,
        };
        copy.visit(&mut l);
        assert_ne!(be[36..40], le[36..40], "motor 1 q byte-swapped");
        assert_eq!(LowCmd::from_cdr(&be).unwrap(), c);
    }

    #[test]
    fn the_motor_map_skips_the_wrists() {
        for (j, &m) in MOTOR_OF_JOINT.iter().enumerate() {
            assert!(m < G1_MOTORS);
            assert!(!WRIST_MOTORS.contains(&m), "joint {j}");
        }
        let mut all: std::vec::Vec<usize> = MOTOR_OF_JOINT.to_vec();
        all.extend(WRIST_MOTORS);
        all.sort();
        assert_eq!(all, (0..G1_MOTORS).collect::<std::vec::Vec<_>>());
        // Our joint 19 is the right shoulder pitch, slot 22.
        assert_eq!(crate::joints::JOINTS[19].name, "right_shoulder_pitch_joint");
        assert_eq!(MOTOR_OF_JOINT[19], 22);
    }

    #[test]
    fn the_remote_decodes_the_start_bit() {
        let mut b = [0u8; 40];
        b[2] = 0x04;
        b[20..24].copy_from_slice(&0.5f32.to_le_bytes());
        let r = Remote::decode(&b);
        assert!(r.held(Button::Start.mask()));
        assert!(!r.held(Button::Start.mask() | Button::L2.mask()));
        assert!(!r.held(0));
        assert_eq!(r.ly, 0.5);
        assert_eq!(Remote::decode(&r.encode()), r);
        assert_eq!(Button::from_name("L2"), Some(Button::L2));
        assert_eq!(Button::from_name("select"), Some(Button::Select));
        assert_eq!(Button::from_name("z"), None);
        assert_eq!(Button::A.mask(), 0x0100);
    }
}
