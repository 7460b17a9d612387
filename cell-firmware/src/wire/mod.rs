//! The neighbour wire format: one frame per state, found by a sync word,
//! checked by CRC-32 and repaired by Reed-Solomon.
//!
//! On the wire ([`MAX_WIRE_LEN`] = 36 bytes, offsets in [`field`]):
//!
//! | bytes | field |
//! |---|---|
//! | 0..2 | sync `A5 5A` ([`SYNC`]) |
//! | 2..24 | payload, 22 bytes (below) |
//! | 24..36 | Reed-Solomon parity of the payload ([`fec`]: RS(34, 22), repairs any 6 bytes) |
//!
//! Payload (little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 0 | format version ([`VERSION`]) |
//! | 1..5 | step number, `u32` |
//! | 5..9 | q_act, `f32` |
//! | 9..13 | q_inh, `f32` |
//! | 13..17 | q_pas, `f32` |
//! | 17 | flags: bit 0 torque on, bit 1 just rebooted, others zero |
//! | 18..22 | CRC-32 (ISO-HDLC) of bytes 0..18 |
//!
//! A receiver takes a frame wherever the two sync bytes arrive with at most
//! [`SYNC_TOLERANCE`] flipped bits; a frame whose CRC fails is repaired from
//! its parity, and one beyond repair is dropped and the search for the next
//! sync goes on from the byte after its start. Format 1 (COBS framing, no
//! parity, 24 bytes) is gone: a bit flip in a COBS code byte scrambles the
//! whole frame, which no parity after it can undo.

use crate::model::Morphogens;
use core::fmt;

mod decoder;
pub mod fec;
mod payload;

pub use decoder::FrameDecoder;
use payload::{crc_of, load_payload, store_payload, Words};

/// The format version this crate writes and accepts.
pub const VERSION: u8 = 2;
/// Payload length.
pub const PAYLOAD_LEN: usize = 22;
/// The two bytes that start every frame. `A5` and `5A` differ in all eight
/// bits, so the sync shifted by one byte never passes for itself.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// Bit errors the sync may carry and still start a frame: at a bit-error
/// rate of 1e-2 a 16-bit sync then fails once in 2,000 frames, and random
/// bytes look like a sync at 0.2 % of positions (each such false start
/// costs one repair attempt, which the parity and CRC refuse).
pub const SYNC_TOLERANCE: u32 = 2;
/// Bytes on the wire for one frame: sync, payload, parity.
pub const MAX_WIRE_LEN: usize = SYNC.len() + fec::CODEWORD_LEN;

/// Byte ranges of a frame on the wire.
pub mod field {
    use core::ops::Range;

    /// The sync word.
    pub const SYNC: Range<usize> = 0..2;
    /// The payload (version, step, morphogens, flags, CRC).
    pub const PAYLOAD: Range<usize> = 2..24;
    /// The Reed-Solomon parity.
    pub const PARITY: Range<usize> = 24..36;
    /// Payload and parity, the Reed-Solomon codeword.
    pub const CODEWORD: Range<usize> = 2..36;

    /// Within the payload: the version byte.
    pub const PAYLOAD_VERSION: usize = 0;
    /// Within the payload: the flags byte.
    pub const PAYLOAD_FLAGS: usize = 17;
    /// Within the payload: the CRC-32 of the bytes before it.
    pub const PAYLOAD_CRC: Range<usize> = 18..22;
}

const _: () = assert!(
    field::PAYLOAD.end - field::PAYLOAD.start == PAYLOAD_LEN
        && field::PARITY.end == MAX_WIRE_LEN
        && field::CODEWORD.end - field::CODEWORD.start == fec::CODEWORD_LEN
);

const FLAG_TORQUE: u8 = 1;
const FLAG_REBOOTED: u8 = 2;
/// The flag bits a frame may carry; any other is refused.
pub const KNOWN_FLAGS: u8 = FLAG_TORQUE | FLAG_REBOOTED;

/// Frame flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Flags {
    /// The sender's actuator has torque enabled.
    pub torque_on: bool,
    /// The sender lost its state (rebooted) and has not advanced since.
    pub just_rebooted: bool,
}

/// One neighbour message: the sender's state at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The step number `state` belongs to.
    pub step: u32,
    /// The morphogens at that step.
    pub state: Morphogens,
    /// Sender flags.
    pub flags: Flags,
}

/// Why received bytes gave no frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// Bytes that never formed a frame: no sync, or a wrong length.
    Framing,
    /// The CRC does not match, and Reed-Solomon could not repair the frame.
    Crc,
    /// An unknown format version (carried).
    Version(u8),
    /// A non-finite morphogen or reserved flag bits set.
    BadValue,
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WireError::Framing => write!(f, "framing error"),
            WireError::Crc => write!(f, "CRC mismatch, not repairable"),
            WireError::Version(v) => write!(f, "unknown frame version {v} (expected {VERSION})"),
            WireError::BadValue => write!(f, "frame holds a non-finite value or reserved flags"),
        }
    }
}

impl core::error::Error for WireError {}

/// Counters of a decoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct WireStats {
    /// Frames decoded and accepted (repaired ones included).
    pub frames_ok: u32,
    /// Copies of the frame just accepted (sent twice when the link has
    /// room): counted, not reported again.
    pub copies: u32,
    /// Frames that arrived with corrupted bytes (payload, parity or sync)
    /// and were accepted, repaired by the parity where the payload was hit.
    pub corrected: u32,
    /// Frames whose CRC did not match and that could not be repaired.
    pub crc_errors: u32,
    /// Runs of bytes skipped while looking for a frame's sync (a frame lost
    /// to a corrupted sync, garbage, or a dropped byte).
    pub framing_errors: u32,
    /// Frames with non-finite values or reserved flags (and, counted by the
    /// cell, values outside the state band).
    pub bad_values: u32,
    /// Frames of another format version.
    pub version_errors: u32,
}

impl WireStats {
    /// Frames rejected for any reason: CRC, framing, bad value and version
    /// errors together. Wraps like the counters it adds.
    pub fn rejected(&self) -> u32 {
        self.crc_errors
            .wrapping_add(self.framing_errors)
            .wrapping_add(self.bad_values)
            .wrapping_add(self.version_errors)
    }
}

impl Frame {
    /// Writes the 22-byte payload (version, fields, CRC).
    pub fn emit(&self, payload: &mut [u8; PAYLOAD_LEN]) {
        *payload = store_payload(&self.words());
    }

    #[cfg_attr(feature = "host-speed", inline(always))]
    fn words(&self) -> Words {
        let mut flags = 0;
        if self.flags.torque_on {
            flags |= FLAG_TORQUE;
        }
        if self.flags.just_rebooted {
            flags |= FLAG_REBOOTED;
        }
        let (act, inh, pas) = (
            u64::from(self.state.act.to_bits()),
            u64::from(self.state.inh.to_bits()),
            u64::from(self.state.pas.to_bits()),
        );
        // Bytes: 0 version, 1..5 step, 5..9 act, 9..13 inh, 13..17 pas,
        // 17 flags, 18..22 CRC.
        let mut p = [
            u64::from(VERSION) | (u64::from(self.step) << 8) | (act << 40),
            (act >> 24) | (inh << 8) | (pas << 40),
            (pas >> 24) | (u64::from(flags) << 8),
        ];
        p[2] |= u64::from(crc_of(&p)) << 16;
        p
    }

    /// The frame's wire bytes with its payload edited by `edit` and sealed
    /// again (CRC and parity recomputed), so that only what `edit` did is
    /// wrong: what a newer or broken sender puts on the wire. For tests and
    /// the fuzz targets.
    #[cfg(any(test, feature = "invariants"))]
    pub fn resealed(&self, edit: impl FnOnce(&mut [u8; PAYLOAD_LEN])) -> [u8; MAX_WIRE_LEN] {
        let mut payload = [0u8; PAYLOAD_LEN];
        self.emit(&mut payload);
        edit(&mut payload);
        let crc = crc_of(&load_payload(&payload));
        payload[field::PAYLOAD_CRC].copy_from_slice(&crc.to_le_bytes());
        let mut wire = [0u8; MAX_WIRE_LEN];
        wire[field::SYNC].copy_from_slice(&SYNC);
        wire[field::PAYLOAD].copy_from_slice(&payload);
        wire[field::PARITY].copy_from_slice(&fec::parity(&payload));
        wire
    }

    /// Checks and reads a decoded payload.
    pub fn parse(payload: &[u8]) -> Result<Frame, WireError> {
        let payload: &[u8; PAYLOAD_LEN] = payload.try_into().map_err(|_| WireError::Framing)?;
        Self::from_words(&load_payload(payload))
    }

    #[cfg_attr(feature = "host-speed", inline(always))]
    pub(super) fn from_words(p: &Words) -> Result<Frame, WireError> {
        if crc_of(p) != (p[2] >> 16) as u32 {
            return Err(WireError::Crc);
        }
        let version = p[0] as u8;
        if version != VERSION {
            return Err(WireError::Version(version));
        }
        let state = Morphogens {
            act: f32::from_bits(((p[0] >> 40) | (p[1] << 24)) as u32),
            inh: f32::from_bits((p[1] >> 8) as u32),
            pas: f32::from_bits(((p[1] >> 40) | (p[2] << 24)) as u32),
        };
        let flags = (p[2] >> 8) as u8;
        if !(state.act.is_finite() && state.inh.is_finite() && state.pas.is_finite())
            || flags & !KNOWN_FLAGS != 0
        {
            return Err(WireError::BadValue);
        }
        Ok(Frame {
            step: (p[0] >> 8) as u32,
            state,
            flags: Flags {
                torque_on: flags & FLAG_TORQUE != 0,
                just_rebooted: flags & FLAG_REBOOTED != 0,
            },
        })
    }

    /// Encodes the frame for the wire (sync, payload, parity) and returns
    /// the number of bytes used: always [`MAX_WIRE_LEN`].
    pub fn encode(&self, out: &mut [u8; MAX_WIRE_LEN]) -> usize {
        *out = self.to_wire();
        MAX_WIRE_LEN
    }

    /// The frame as it goes on the wire: [`SYNC`], the payload, its
    /// Reed-Solomon parity; always [`MAX_WIRE_LEN`] bytes.
    #[cfg_attr(feature = "host-speed", inline(always))]
    pub fn to_wire(&self) -> [u8; MAX_WIRE_LEN] {
        let w = self.words();
        let parity = fec::parity_of_words(&w);
        // Assembled in registers and stored as whole words: the sync and
        // payload shifted up two bytes, the parity at byte 24.
        let sync = u64::from(u16::from_le_bytes(SYNC));
        let words = [
            sync | (w[0] << 16),
            (w[0] >> 48) | (w[1] << 16),
            (w[1] >> 48) | (w[2] << 16),
            parity as u64,
        ];
        let mut out = [0u8; MAX_WIRE_LEN];
        for (chunk, word) in out.chunks_exact_mut(8).zip(words) {
            chunk.copy_from_slice(&word.to_le_bytes());
        }
        out[32..].copy_from_slice(&((parity >> 64) as u32).to_le_bytes());
        out
    }
}

#[cfg(test)]
mod tests;
