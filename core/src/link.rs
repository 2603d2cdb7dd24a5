//! The serial link between a controller and its plant: framed, sequenced, checksummed
//! messages (what the processor-in-the-loop run exchanges over a UART; a motor bus would carry
//! the same).
//!
//! A frame on the wire:
//!
//! | bytes | field |
//! | --- | --- |
//! | 2 | sync `0xA5 0x5A` |
//! | 1 | kind ([`Kind`]) |
//! | 1 | payload length `n` (≤ [`MAX_PAYLOAD`]) |
//! | 2 | sequence number (little-endian; the sender counts its frames, wrapping) |
//! | `n` | payload (numbers little-endian, reals as `f32`) |
//! | 2 | CRC-16/IBM-3740 (CCITT-FALSE) of kind, length, sequence number and payload |
//!
//! [`Decoder`] takes bytes one at a time and returns whole frames; it skips garbage up to the
//! next sync and reports a bad checksum, length or kind as a [`LinkError`], then hunts for the
//! next sync from the byte after the bad frame (a frame that began inside a bad one is lost with
//! it: lock-step traffic, one frame and then its answer, loses nothing more). Whether a frame came in order (its sequence number the one expected) is the
//! receiver's check ([`Sequence`]). Nothing here allocates or panics.

use crc::{Crc, CRC_16_IBM_3740};

/// The two sync bytes that start every frame.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// Largest payload, bytes.
pub const MAX_PAYLOAD: usize = 128;
/// Bytes of a frame around its payload (sync, kind, length, sequence number, CRC).
pub const OVERHEAD: usize = 8;
/// Largest frame, bytes.
pub const MAX_FRAME: usize = MAX_PAYLOAD + OVERHEAD;

const CRC: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// What a frame carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Kind {
    /// Plant → controller: the measured state of one control period ([`StateMsg`]).
    State = 1,
    /// Controller → plant: the torque for that period and the controller's status
    /// ([`CommandMsg`]).
    Command = 2,
    /// Plant → controller: the run is over; answer with a [`Kind::Report`].
    End = 3,
    /// Controller → plant: the controller's totals over the run ([`ReportMsg`]).
    Report = 4,
}

impl Kind {
    fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(Kind::State),
            2 => Some(Kind::Command),
            3 => Some(Kind::End),
            4 => Some(Kind::Report),
            _ => None,
        }
    }
}

/// One received frame (its payload copied out of the decoder).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// What it carries.
    pub kind: Kind,
    /// The sender's sequence number.
    pub seq: u16,
    len: usize,
    payload: [u8; MAX_PAYLOAD],
}

impl Frame {
    /// The payload bytes.
    pub fn payload(&self) -> &[u8] {
        &self.payload[..self.len.min(MAX_PAYLOAD)]
    }
}

/// A frame the decoder refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LinkError {
    /// The checksum did not match (a corrupted frame).
    Crc,
    /// The length byte is larger than [`MAX_PAYLOAD`].
    Length,
    /// The kind byte is none of [`Kind`].
    Kind,
    /// Bytes that are not part of a frame were skipped before a sync.
    Garbage,
    /// A payload of the wrong size for its kind.
    Payload,
    /// A frame out of order: its sequence number is not the one expected.
    Sequence,
    /// No frame in the time allowed.
    Timeout,
}

/// Writes a frame of `kind` with sequence number `seq` and `payload` into `out`; returns its
/// length, or `None` if the payload is too long or `out` too short.
pub fn encode(kind: Kind, seq: u16, payload: &[u8], out: &mut [u8]) -> Option<usize> {
    let n = payload.len();
    let total = n.checked_add(OVERHEAD)?;
    if n > MAX_PAYLOAD || out.len() < total {
        return None;
    }
    out[0] = SYNC[0];
    out[1] = SYNC[1];
    out[2] = kind as u8;
    out[3] = n as u8;
    out[4..6].copy_from_slice(&seq.to_le_bytes());
    out[6..6 + n].copy_from_slice(payload);
    let crc = CRC.checksum(&out[2..6 + n]);
    out[6 + n..total].copy_from_slice(&crc.to_le_bytes());
    Some(total)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Hunt {
    /// Waiting for the first sync byte (`skipped` bytes before it so far).
    Sync0 { skipped: bool },
    /// The first sync byte seen.
    Sync1 { skipped: bool },
    /// Reading the header and body; `have` bytes after the sync so far.
    Body { have: usize },
}

/// Frames out of a byte stream (see the module documentation).
#[derive(Clone, Debug)]
pub struct Decoder {
    state: Hunt,
    /// Header, payload and CRC of the frame being read (no sync).
    buf: [u8; MAX_FRAME],
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// Hunting for a sync.
    pub fn new() -> Self {
        Self {
            state: Hunt::Sync0 { skipped: false },
            buf: [0; MAX_FRAME],
        }
    }

    /// Drops a half-read frame and hunts for the next sync.
    pub fn reset(&mut self) {
        self.state = Hunt::Sync0 { skipped: false };
    }

    /// Takes the next byte: a whole frame, an error (garbage skipped before a sync, a bad
    /// frame), or `None` while a frame is incomplete.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, LinkError>> {
        match self.state {
            Hunt::Sync0 { skipped } => {
                if byte == SYNC[0] {
                    self.state = Hunt::Sync1 { skipped };
                } else {
                    self.state = Hunt::Sync0 { skipped: true };
                }
                None
            }
            Hunt::Sync1 { skipped } => {
                if byte == SYNC[1] {
                    self.state = Hunt::Body { have: 0 };
                    if skipped {
                        return Some(Err(LinkError::Garbage));
                    }
                } else if byte == SYNC[0] {
                    self.state = Hunt::Sync1 { skipped: true };
                } else {
                    self.state = Hunt::Sync0 { skipped: true };
                }
                None
            }
            Hunt::Body { have } => {
                if let Some(slot) = self.buf.get_mut(have) {
                    *slot = byte;
                }
                let have = have + 1;
                self.state = Hunt::Body { have };
                if have == 2 && usize::from(self.buf[1]) > MAX_PAYLOAD {
                    self.reset();
                    return Some(Err(LinkError::Length));
                }
                let n = usize::from(self.buf[1]);
                // kind, length, sequence (2), payload, CRC (2)
                if have < n + 6 {
                    return None;
                }
                self.reset();
                Some(self.finish(n))
            }
        }
    }

    fn finish(&self, n: usize) -> Result<Frame, LinkError> {
        let body = &self.buf[..4 + n];
        let crc = u16::from_le_bytes([self.buf[4 + n], self.buf[5 + n]]);
        if CRC.checksum(body) != crc {
            return Err(LinkError::Crc);
        }
        let kind = Kind::from_byte(self.buf[0]).ok_or(LinkError::Kind)?;
        let mut payload = [0; MAX_PAYLOAD];
        payload[..n].copy_from_slice(&self.buf[4..4 + n]);
        Ok(Frame {
            kind,
            seq: u16::from_le_bytes([self.buf[2], self.buf[3]]),
            len: n,
            payload,
        })
    }
}

/// The receiver's check of sequence numbers: each frame must carry the one after the last
/// accepted (any number is accepted first).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sequence {
    last: Option<u16>,
}

impl Sequence {
    /// Whether `seq` is the next number; an accepted one becomes the last.
    pub fn accept(&mut self, seq: u16) -> Result<(), LinkError> {
        match self.last {
            Some(last) if seq != last.wrapping_add(1) => Err(LinkError::Sequence),
            _ => {
                self.last = Some(seq);
                Ok(())
            }
        }
    }

    /// Takes `seq` as the last number without a check (after a detected gap, resynchronise).
    pub fn resync(&mut self, seq: u16) {
        self.last = Some(seq);
    }

    /// A frame was lost or unreadable (bad checksum, timeout): its number is unknown, so the
    /// next frame's is accepted whatever it is. One lost frame is then one error, not also an
    /// out-of-order one after it.
    pub fn lost(&mut self) {
        self.last = None;
    }
}

/// Little-endian writer over a payload buffer.
struct Writer<'a> {
    out: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn bytes(&mut self, b: &[u8]) {
        if let Some(dst) = self.out.get_mut(self.at..self.at + b.len()) {
            dst.copy_from_slice(b);
        }
        self.at += b.len();
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.bytes(&v.to_le_bytes());
    }
    /// Bytes written, or `None` if `out` was too short.
    fn done(self) -> Option<usize> {
        (self.at <= self.out.len()).then_some(self.at)
    }
}

/// Little-endian reader over a payload.
struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], LinkError> {
        let mut b = [0; N];
        let src = self
            .data
            .get(self.at..self.at + N)
            .ok_or(LinkError::Payload)?;
        b.copy_from_slice(src);
        self.at += N;
        Ok(b)
    }
    fn u8(&mut self) -> Result<u8, LinkError> {
        Ok(self.take::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, LinkError> {
        Ok(u16::from_le_bytes(self.take()?))
    }
    fn u32(&mut self) -> Result<u32, LinkError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn f32(&mut self) -> Result<f32, LinkError> {
        Ok(f32::from_le_bytes(self.take()?))
    }
    /// The payload had exactly the fields read.
    fn done(self) -> Result<(), LinkError> {
        if self.at == self.data.len() {
            Ok(())
        } else {
            Err(LinkError::Payload)
        }
    }
}

/// The measured state of control period `index` (plant → controller).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateMsg<const NX: usize> {
    /// Control period.
    pub index: u32,
    /// `[q; q̇]`.
    pub state: [f32; NX],
}

impl<const NX: usize> StateMsg<NX> {
    /// Payload bytes.
    pub const LEN: usize = 4 + 4 * NX;

    /// Writes the payload; its length, or `None` if `out` is too short.
    pub fn write(&self, out: &mut [u8]) -> Option<usize> {
        let mut w = Writer { out, at: 0 };
        w.u32(self.index);
        for v in self.state {
            w.f32(v);
        }
        w.done()
    }

    /// Reads a payload.
    pub fn read(payload: &[u8]) -> Result<Self, LinkError> {
        let mut r = Reader {
            data: payload,
            at: 0,
        };
        let index = r.u32()?;
        let mut state = [0.0; NX];
        for v in state.iter_mut() {
            *v = r.f32()?;
        }
        r.done()?;
        Ok(Self { index, state })
    }
}

/// Where a command's torque came from (the controller's view of the period).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CommandSource {
    /// The first sample of a plan.
    Replanned = 0,
    /// A later sample of the plan in force.
    Planned = 1,
    /// The WBC (no solved plan covered the sample).
    Fallback = 2,
    /// The sample was rejected by the safety layer: the safe output.
    Rejected = 3,
    /// No usable frame this period (missing, corrupted, out of order): the safe output.
    LinkFault = 4,
    /// The controller stopped on a fault: the safe output, for good.
    Fault = 5,
}

impl CommandSource {
    /// From its byte.
    pub fn from_byte(b: u8) -> Option<Self> {
        match b {
            0 => Some(Self::Replanned),
            1 => Some(Self::Planned),
            2 => Some(Self::Fallback),
            3 => Some(Self::Rejected),
            4 => Some(Self::LinkFault),
            5 => Some(Self::Fault),
            _ => None,
        }
    }

    /// Lower-case name (reports).
    pub fn name(self) -> &'static str {
        match self {
            Self::Replanned => "replanned",
            Self::Planned => "planned",
            Self::Fallback => "fallback",
            Self::Rejected => "rejected",
            Self::LinkFault => "link_fault",
            Self::Fault => "fault",
        }
    }
}

/// The torque of control period `index` and what the controller measured (controller → plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandMsg<const NA: usize> {
    /// Control period.
    pub index: u32,
    /// Where the torque came from.
    pub source: CommandSource,
    /// `Γ`, N·m.
    pub torque: [f32; NA],
    /// Instructions (or cycles) of this period's control work (the I/O excluded).
    pub control_count: u32,
    /// Instructions (or cycles) of the re-plan handed over this period (0: none).
    pub replan_count: u32,
    /// Busy share of the previous period: its instructions not spent idle.
    pub busy_count: u32,
    /// Plans due and not handed over, so far.
    pub deadline_misses: u16,
    /// Link errors the controller detected, so far.
    pub protocol_errors: u16,
}

impl<const NA: usize> CommandMsg<NA> {
    /// Payload bytes.
    pub const LEN: usize = 4 + 1 + 4 * NA + 12 + 4;

    /// Writes the payload; its length, or `None` if `out` is too short.
    pub fn write(&self, out: &mut [u8]) -> Option<usize> {
        let mut w = Writer { out, at: 0 };
        w.u32(self.index);
        w.u8(self.source as u8);
        for v in self.torque {
            w.f32(v);
        }
        w.u32(self.control_count);
        w.u32(self.replan_count);
        w.u32(self.busy_count);
        w.u16(self.deadline_misses);
        w.u16(self.protocol_errors);
        w.done()
    }

    /// Reads a payload.
    pub fn read(payload: &[u8]) -> Result<Self, LinkError> {
        let mut r = Reader {
            data: payload,
            at: 0,
        };
        let index = r.u32()?;
        let source = CommandSource::from_byte(r.u8()?).ok_or(LinkError::Payload)?;
        let mut torque = [0.0; NA];
        for v in torque.iter_mut() {
            *v = r.f32()?;
        }
        let msg = Self {
            index,
            source,
            torque,
            control_count: r.u32()?,
            replan_count: r.u32()?,
            busy_count: r.u32()?,
            deadline_misses: r.u16()?,
            protocol_errors: r.u16()?,
        };
        r.done()?;
        Ok(msg)
    }
}

/// The controller's totals over a run (controller → plant, after [`Kind::End`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReportMsg {
    /// Control periods run.
    pub control_periods: u32,
    /// Plans due and not handed over.
    pub deadline_misses: u32,
    /// Periods whose torque came from the WBC.
    pub fallback_steps: u32,
    /// Link errors detected by the controller.
    pub protocol_errors: u32,
    /// Samples the safety layer rejected (missing ones included).
    pub rejected_samples: u32,
    /// Plans whose solve did not end `solved`.
    pub plans_failed: u32,
    /// Instructions (or cycles) of the preparation before the first sample
    /// ([`crate::mpc::controller::Mpc::prepare`]: the first horizon's stages and matrices).
    pub prepare_count: u32,
    /// Instructions (or cycles) of the first plan (after the preparation), made before the
    /// loop started.
    pub first_plan_count: u32,
    /// Instructions (or cycles) per period at the modelled CPU speed.
    pub period_budget: u32,
}

impl ReportMsg {
    /// Payload bytes.
    pub const LEN: usize = 9 * 4;

    /// Writes the payload; its length, or `None` if `out` is too short.
    pub fn write(&self, out: &mut [u8]) -> Option<usize> {
        let mut w = Writer { out, at: 0 };
        for v in self.fields() {
            w.u32(v);
        }
        w.done()
    }

    fn fields(&self) -> [u32; 9] {
        [
            self.control_periods,
            self.deadline_misses,
            self.fallback_steps,
            self.protocol_errors,
            self.rejected_samples,
            self.plans_failed,
            self.prepare_count,
            self.first_plan_count,
            self.period_budget,
        ]
    }

    /// Reads a payload.
    pub fn read(payload: &[u8]) -> Result<Self, LinkError> {
        let mut r = Reader {
            data: payload,
            at: 0,
        };
        let msg = Self {
            control_periods: r.u32()?,
            deadline_misses: r.u32()?,
            fallback_steps: r.u32()?,
            protocol_errors: r.u32()?,
            rejected_samples: r.u32()?,
            plans_failed: r.u32()?,
            prepare_count: r.u32()?,
            first_plan_count: r.u32()?,
            period_budget: r.u32()?,
        };
        r.done()?;
        Ok(msg)
    }
}
