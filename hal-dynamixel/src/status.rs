//! Status packets (instruction 0x55) and Fast Sync/Bulk Read replies.

use crate::error::{EncodeError, ErrorByte, ParseError};
use crate::packet::{self, code, Frame, PacketWriter, BROADCAST_ID, PREFIX_LEN};

/// A status packet: `55 ERR params`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status<'a> {
    /// Replying ID.
    pub id: u8,
    /// Error number and alert bit.
    pub error: ErrorByte,
    /// Parameters after the error byte (unstuffed).
    pub params: &'a [u8],
}

impl<'a> Status<'a> {
    /// Parse a decoded frame.
    pub fn from_frame(frame: &Frame<'a>) -> Result<Self, ParseError> {
        if frame.instruction != code::STATUS {
            return Err(ParseError::Instruction(frame.instruction));
        }
        let (&e, params) = frame.params.split_first().ok_or(ParseError::Length)?;
        Ok(Status {
            id: frame.id,
            error: ErrorByte(e),
            params,
        })
    }

    /// Emit into `buf` (stuffed); returns the length.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mut w = PacketWriter::new(buf, self.id, code::STATUS)?;
        w.push(self.error.0);
        w.extend(self.params);
        w.finish()
    }
}

/// Bytes of the fast-reply header: packet prefix plus the 0x55.
pub const FAST_HEADER_LEN: usize = PREFIX_LEN + 1;

/// The header of a fast reply whose slots hold `data_total` data bytes in
/// `slots` slots. Returns the 8 header bytes.
pub fn fast_reply_header(
    slots: usize,
    data_total: usize,
) -> Result<[u8; FAST_HEADER_LEN], EncodeError> {
    // LEN = 0x55 + per slot (ERR, ID, CRC) + data.
    let len = 1 + slots * 4 + data_total;
    let len = u16::try_from(len).map_err(|_| EncodeError::TooLong)?;
    let l = len.to_le_bytes();
    Ok([
        0xFF,
        0xFF,
        0xFD,
        0x00,
        BROADCAST_ID,
        l[0],
        l[1],
        code::STATUS,
    ])
}

/// Emit one fast-reply slot `ERR ID data CRC` after bytes whose running
/// CRC is `crc`. Returns bytes written and the new running CRC (which is
/// also the slot's CRC field).
pub fn emit_fast_slot(
    crc: u16,
    error: ErrorByte,
    id: u8,
    data: &[u8],
    out: &mut [u8],
) -> Result<(usize, u16), EncodeError> {
    let n = 2 + data.len() + 2;
    let o = out.get_mut(..n).ok_or(EncodeError::BufferTooSmall)?;
    o[0] = error.0;
    o[1] = id;
    o[2..2 + data.len()].copy_from_slice(data);
    let c = packet::crc16_update(crc, &o[..2 + data.len()]);
    o[2 + data.len()..].copy_from_slice(&c.to_le_bytes());
    Ok((n, c))
}

/// One slot of a fast reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FastSlot<'a> {
    /// Error byte of this device.
    pub error: ErrorByte,
    /// Device ID.
    pub id: u8,
    /// Its data.
    pub data: &'a [u8],
    /// Whether the slot's running CRC matched.
    pub crc_ok: bool,
}

/// Walk the slots of a complete fast reply `packet` (header included).
/// `len_of(id)` gives each ID's data length (`None` stops the walk). Each
/// slot's CRC is checked against the running CRC resumed from the previous
/// slot's received CRC, so one damaged slot does not condemn the rest.
/// Returns the number of slots walked.
pub fn parse_fast_reply(
    packet: &[u8],
    mut len_of: impl FnMut(u8) -> Option<usize>,
    mut f: impl FnMut(FastSlot<'_>),
) -> usize {
    let Some(head) = packet.get(..FAST_HEADER_LEN) else {
        return 0;
    };
    let mut crc = packet::crc16(head);
    let mut pos = FAST_HEADER_LEN;
    let mut count = 0;
    // Bytes since `crc` was last valid as a running state.
    let mut pending: &[u8] = &[];
    loop {
        let (Some(&e), Some(&id)) = (packet.get(pos), packet.get(pos + 1)) else {
            return count;
        };
        let Some(n) = len_of(id) else { return count };
        let Some(data) = packet.get(pos + 2..pos + 2 + n) else {
            return count;
        };
        let Some(cb) = packet.get(pos + 2 + n..pos + 4 + n) else {
            return count;
        };
        let got = u16::from_le_bytes([cb[0], cb[1]]);
        let mut want = packet::crc16_update(crc, pending);
        want = packet::crc16_update(want, &packet[pos..pos + 2 + n]);
        f(FastSlot {
            error: ErrorByte(e),
            id,
            data,
            crc_ok: want == got,
        });
        count += 1;
        crc = got;
        pending = cb;
        pos += 4 + n;
    }
}
