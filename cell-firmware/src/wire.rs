//! The neighbour wire format: one frame per state, COBS-framed, CRC-checked.
//!
//! Payload (22 bytes, little-endian):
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
//! On the wire the payload is COBS-encoded (23 bytes, as it is shorter than
//! 254) and followed by a `0x00` delimiter: [`MAX_WIRE_LEN`] = 24 bytes. A
//! receiver resyncs at the next `0x00` after any garbage.

use crate::model::Morphogens;
use core::fmt;
#[cfg(any(test, not(feature = "std")))]
use crc::{Crc, Table, CRC_32_ISO_HDLC};

/// The format version this crate writes and accepts.
pub const VERSION: u8 = 1;
/// Payload length before COBS encoding.
pub const PAYLOAD_LEN: usize = 22;
/// Bytes on the wire for one frame, COBS overhead and the `0x00` delimiter included.
pub const MAX_WIRE_LEN: usize = ENCODED_LEN + 1;

// The fixed-length COBS below holds for payloads shorter than 254 bytes.
// A frame on the wire is exactly three words.
const _: () = assert!(PAYLOAD_LEN < 254 && MAX_WIRE_LEN == 24);

/// On a microcontroller the crate's 1 KiB byte table keeps flash small.
#[cfg(any(test, not(feature = "std")))]
const CRC32: Crc<u32, Table<1>> = Crc::<u32, Table<1>>::new(&CRC_32_ISO_HDLC);

/// On a host (`std`) the CRC of the 18 fixed bytes is one table per byte
/// position: 18 independent lookups (18 KiB of tables) instead of a
/// dependent chain, for an emulated ring that checks millions of frames a
/// second. A test checks it against the `crc` crate.
#[cfg(any(test, feature = "std"))]
static CRC_BY_POSITION: [[u32; 256]; CRC_AT] = crc_position_tables();

#[cfg(any(test, feature = "std"))]
const fn crc_position_tables() -> [[u32; 256]; CRC_AT] {
    // Reflected CRC-32 (ISO-HDLC) polynomial.
    const POLY: u32 = 0xEDB8_8320;
    let mut t = [[0u32; 256]; CRC_AT];
    let mut b = 0;
    while b < 256 {
        let mut c = b as u32;
        let mut bit = 0;
        while bit < 8 {
            c = if c & 1 == 1 { (c >> 1) ^ POLY } else { c >> 1 };
            bit += 1;
        }
        t[0][b] = c;
        b += 1;
    }
    // t[k][b]: byte b followed by k zero bytes.
    let mut k = 1;
    while k < CRC_AT {
        let mut b = 0;
        while b < 256 {
            let prev = t[k - 1][b];
            t[k][b] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            b += 1;
        }
        k += 1;
    }
    t
}

const FLAG_TORQUE: u8 = 1;
const FLAG_REBOOTED: u8 = 2;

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
    /// Bad COBS, a frame of the wrong length, or too many bytes before a delimiter.
    Framing,
    /// The CRC does not match.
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
            WireError::Crc => write!(f, "CRC mismatch"),
            WireError::Version(v) => write!(f, "unknown frame version {v} (expected {VERSION})"),
            WireError::BadValue => write!(f, "frame holds a non-finite value or reserved flags"),
        }
    }
}

impl core::error::Error for WireError {}

/// Counters of a decoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct WireStats {
    /// Frames decoded and accepted.
    pub frames_ok: u32,
    /// Frames whose CRC did not match.
    pub crc_errors: u32,
    /// Bad COBS, wrong length or overlong runs without delimiter.
    pub framing_errors: u32,
    /// Frames with non-finite values or reserved flags.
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

/// A payload or an encoded frame as three little-endian words (bytes 0..8,
/// 8..16, 16..24; bytes past the end are zero).
///
/// Frames are built, checked and COBS-coded in registers and stored with
/// whole-word moves: assembling them byte by byte in memory and reading them
/// back wider stalls store forwarding, which was most of an emulated ring's
/// time. On hosts these helpers are inlined so that words never leave
/// registers; the microcontroller keeps them as calls, for flash.
type Words = [u64; 3];

/// The little-endian word at `bytes[at..at + 8]`.
#[cfg_attr(feature = "std", inline(always))]
fn le_word(bytes: &[u8], at: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(w)
}

/// The words' 24 bytes, each word stored whole.
#[cfg_attr(feature = "std", inline(always))]
fn bytes_of(w: &Words) -> [u8; 24] {
    let mut out = [0u8; 24];
    for (chunk, w) in out.chunks_exact_mut(8).zip(w) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    out
}

#[cfg_attr(feature = "std", inline(always))]
fn load_payload(payload: &[u8; PAYLOAD_LEN]) -> Words {
    // The last word overlaps the middle one: load bytes 14..22, shift down.
    [
        le_word(payload, 0),
        le_word(payload, 8),
        le_word(payload, PAYLOAD_LEN - 8) >> 16,
    ]
}

fn store_payload(w: &Words) -> [u8; PAYLOAD_LEN] {
    let mut out = [0u8; PAYLOAD_LEN];
    out.copy_from_slice(&bytes_of(w)[..PAYLOAD_LEN]);
    out
}

/// COBS-decodes one frame: exactly [`ENCODED_LEN`] bytes to exactly
/// [`PAYLOAD_LEN`]. Frames have one length, so this fixed-size decoder
/// replaces the `cobs` crate's general state machine on the hot path;
/// a test checks that both decide alike on arbitrary input.
pub fn cobs_decode_frame(encoded: &[u8]) -> Option<[u8; PAYLOAD_LEN]> {
    cobs_decode_words(encoded.try_into().ok()?).map(|w| store_payload(&w))
}

/// Below 254 bytes COBS moves every data byte up by one and turns each zero
/// into a code byte, so decoding is a shift plus clearing the code
/// positions.
#[cfg_attr(feature = "std", inline(always))]
fn cobs_decode_words(encoded: &[u8; ENCODED_LEN]) -> Option<Words> {
    // Branch-free scan: a zero anywhere is a broken frame.
    if encoded.iter().fold(false, |z, &b| z | (b == 0)) {
        return None;
    }
    // Encoded bytes 1..23 are the payload.
    let (e0, e1, e2) = (
        le_word(encoded, 0),
        le_word(encoded, 8),
        le_word(encoded, ENCODED_LEN - 8),
    );
    let p = [
        (e0 >> 8) | (e1 << 56),
        (e1 >> 8) | ((e2 >> 8) << 56),
        e2 >> 16,
    ];
    // Payload bytes that were code bytes, as bits. Codes are non-zero, so
    // `pos` strictly increases.
    let mut zeros = 0u32;
    let mut pos = 0usize;
    loop {
        let next = pos + usize::from(encoded[pos]);
        if next >= ENCODED_LEN {
            break;
        }
        // The code at `next` stands for a zero at payload byte next - 1.
        zeros |= 1 << (next - 1);
        pos = next;
    }
    (pos + usize::from(encoded[pos]) == ENCODED_LEN).then(|| {
        [
            p[0] & !byte_mask(zeros as u8),
            p[1] & !byte_mask((zeros >> 8) as u8),
            p[2] & !byte_mask((zeros >> 16) as u8),
        ]
    })
}

/// 0xFF in each byte whose bit is set in `bits`, 0 elsewhere.
#[cfg_attr(feature = "std", inline(always))]
fn byte_mask(bits: u8) -> u64 {
    // Byte b keeps bit b of `bits` (at most 0x80), so adding 0x7F sets its
    // high bit exactly when that bit was set, with no carry between bytes.
    let t = u64::from(bits).wrapping_mul(0x0101_0101_0101_0101) & 0x8040_2010_0804_0201;
    (((t + 0x7F7F_7F7F_7F7F_7F7F) & 0x8080_8080_8080_8080) >> 7) * 0xFF
}

/// One bit per zero byte of `x` (bit b for byte b).
#[cfg_attr(feature = "std", inline(always))]
fn zero_bytes(x: u64) -> u8 {
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    // The high bit of each byte of `t` is set exactly when the byte is non-zero.
    let t = ((x & LOW7) + LOW7) | x;
    let zero_high_bits = !t & !LOW7;
    // Gathers the eight high bits into the top byte.
    ((zero_high_bits >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8
}

/// COBS-encodes one payload and appends the `0x00` delimiter: the inverse of
/// [`cobs_decode_frame`], equal to the `cobs` crate's output (tested).
pub fn cobs_encode_frame(payload: &[u8; PAYLOAD_LEN]) -> [u8; MAX_WIRE_LEN] {
    bytes_of(&cobs_encode_words(&load_payload(payload)))
}

#[cfg_attr(feature = "std", inline(always))]
fn cobs_encode_words(p: &Words) -> Words {
    // Shift up one byte: encoded byte 0 is the first code, byte 23 the
    // delimiter (zero, as p's bytes 22 and 23 are).
    let (mut e0, mut e1, mut e2) = (
        p[0] << 8,
        (p[1] << 8) | (p[0] >> 56),
        (p[2] << 8) | (p[1] >> 56),
    );
    let mut zeros = (u32::from(zero_bytes(p[0]))
        | u32::from(zero_bytes(p[1])) << 8
        | u32::from(zero_bytes(p[2])) << 16)
        & ((1 << PAYLOAD_LEN) - 1);
    // From the last zero back, each becomes the distance to the next code
    // byte (or the end).
    let mut next_code = ENCODED_LEN as u32;
    while zeros != 0 {
        let j = 31 - zeros.leading_zeros();
        zeros &= !(1 << j);
        let k = j + 1;
        let code = u64::from(next_code - k) << (8 * (k % 8));
        match k / 8 {
            0 => e0 |= code,
            1 => e1 |= code,
            _ => e2 |= code,
        }
        next_code = k;
    }
    [e0 | u64::from(next_code), e1, e2]
}

/// CRC-32 (ISO-HDLC) of payload bytes 0..18 held in words.
#[cfg_attr(feature = "std", inline(always))]
fn crc_of(p: &Words) -> u32 {
    #[cfg(feature = "std")]
    return crc_by_position(p);
    #[cfg(not(feature = "std"))]
    return crc_by_table(p);
}

#[cfg(any(test, not(feature = "std")))]
fn crc_by_table(p: &Words) -> u32 {
    CRC32.checksum(&bytes_of(p)[..CRC_AT])
}

#[cfg(any(test, feature = "std"))]
#[cfg_attr(feature = "std", inline(always))]
fn crc_by_position(p: &Words) -> u32 {
    // The initial value 0xFFFF_FFFF folds into the first four bytes.
    let w = [p[0] ^ 0xFFFF_FFFF, p[1], p[2]];
    let mut crc = 0;
    for i in 0..CRC_AT {
        let byte = (w[i / 8] >> (8 * (i % 8))) as u8;
        crc ^= CRC_BY_POSITION[CRC_AT - 1 - i][usize::from(byte)];
    }
    !crc
}

/// Offset of the CRC in the payload (and length of what it covers).
const CRC_AT: usize = 18;

impl Frame {
    /// Writes the 22-byte payload (version, fields, CRC).
    pub fn emit(&self, payload: &mut [u8; PAYLOAD_LEN]) {
        *payload = store_payload(&self.words());
    }

    #[cfg_attr(feature = "std", inline(always))]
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

    /// Checks and reads a decoded payload.
    pub fn parse(payload: &[u8]) -> Result<Frame, WireError> {
        let payload: &[u8; PAYLOAD_LEN] = payload.try_into().map_err(|_| WireError::Framing)?;
        Self::from_words(&load_payload(payload))
    }

    #[cfg_attr(feature = "std", inline(always))]
    fn from_words(p: &Words) -> Result<Frame, WireError> {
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
            || flags & !(FLAG_TORQUE | FLAG_REBOOTED) != 0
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

    /// Encodes the frame for the wire (COBS plus the `0x00` delimiter) and
    /// returns the number of bytes used (at most [`MAX_WIRE_LEN`]).
    pub fn encode(&self, out: &mut [u8; MAX_WIRE_LEN]) -> usize {
        *out = self.to_wire();
        MAX_WIRE_LEN
    }

    /// The frame as it goes on the wire: always [`MAX_WIRE_LEN`] bytes, the
    /// last one the `0x00` delimiter.
    #[cfg_attr(feature = "std", inline(always))]
    pub fn to_wire(&self) -> [u8; MAX_WIRE_LEN] {
        bytes_of(&cobs_encode_words(&self.words()))
    }
}

/// Length of one COBS-encoded payload, delimiter excluded. COBS adds exactly
/// one byte to any input shorter than 254 bytes, so every frame is this long.
pub const ENCODED_LEN: usize = PAYLOAD_LEN + 1;

/// Streaming decoder: bytes in (any chunking), frames out. Never panics and
/// counts what it rejects.
///
/// Every good frame is exactly [`ENCODED_LEN`] bytes followed by `0x00`, so
/// the decoder keeps a window of the last [`ENCODED_LEN`] non-zero bytes and
/// decodes it at each `0x00`. Garbage before a frame, even garbage with no
/// delimiter of its own, is then skipped and the frame still decodes.
#[derive(Clone, Debug)]
pub struct FrameDecoder {
    window: [u8; ENCODED_LEN],
    /// Non-zero bytes since the last delimiter (saturating).
    run: usize,
    stats: WireStats,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        FrameDecoder {
            window: [0; ENCODED_LEN],
            run: 0,
            stats: WireStats {
                frames_ok: 0,
                crc_errors: 0,
                framing_errors: 0,
                bad_values: 0,
                version_errors: 0,
            },
        }
    }

    /// Drops any partial frame (the counters stay).
    pub fn reset(&mut self) {
        self.run = 0;
    }

    /// Feeds one byte; returns a result when the byte is a delimiter that
    /// ends a non-empty run. Two delimiters in a row yield nothing.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, WireError>> {
        if byte != 0 {
            if self.run < ENCODED_LEN {
                self.window[self.run] = byte;
            } else {
                self.window.copy_within(1.., 0);
                self.window[ENCODED_LEN - 1] = byte;
            }
            self.run = self.run.saturating_add(1);
            return None;
        }
        let run = core::mem::replace(&mut self.run, 0);
        let held = run.min(ENCODED_LEN);
        Self::finish(&mut self.stats, run, &self.window[..held])
    }

    /// Ends a run of `run` non-zero bytes whose last ones are `tail` (all of
    /// them when the run is short): decodes it or counts why not.
    fn finish(s: &mut WireStats, run: usize, tail: &[u8]) -> Option<Result<Frame, WireError>> {
        if run == 0 {
            return None;
        }
        if run != ENCODED_LEN {
            // Too short is a broken frame; too long is garbage before one.
            s.framing_errors = s.framing_errors.wrapping_add(1);
            if run < ENCODED_LEN {
                return Some(Err(WireError::Framing));
            }
        }
        let result = match tail.try_into().ok().and_then(cobs_decode_words) {
            Some(payload) => Frame::from_words(&payload),
            None => Err(WireError::Framing),
        };
        Self::count(s, result)
    }

    /// Counts a decoded run's result and passes it on.
    fn count(
        s: &mut WireStats,
        result: Result<Frame, WireError>,
    ) -> Option<Result<Frame, WireError>> {
        let counter = match result {
            Ok(_) => &mut s.frames_ok,
            Err(WireError::Framing) => &mut s.framing_errors,
            Err(WireError::Crc) => &mut s.crc_errors,
            Err(WireError::Version(_)) => &mut s.version_errors,
            Err(WireError::BadValue) => &mut s.bad_values,
        };
        *counter = counter.wrapping_add(1);
        Some(result)
    }

    /// Feeds a chunk of bytes and calls `on_frame` for each good frame
    /// (errors are counted in [`FrameDecoder::stats`]). Same result as
    /// [`FrameDecoder::push`] byte by byte, but copies whole runs between
    /// delimiters.
    pub fn feed(&mut self, mut bytes: &[u8], mut on_frame: impl FnMut(Frame)) {
        // Fast path for the usual chunk: whole frames, nothing pending.
        while self.run == 0 {
            let Some((wire, rest)) = bytes.split_first_chunk::<MAX_WIRE_LEN>() else {
                break;
            };
            let Some((encoded, [0])) = wire.split_first_chunk::<ENCODED_LEN>() else {
                break;
            };
            let Some(payload) = cobs_decode_words(encoded) else {
                // Not a whole frame: the general path below decides.
                break;
            };
            if let Some(Ok(frame)) = Self::count(&mut self.stats, Frame::from_words(&payload)) {
                on_frame(frame);
            }
            bytes = rest;
        }
        while let Some(z) = bytes.iter().position(|&b| b == 0) {
            let result = if self.run == 0 {
                // The whole run is in this chunk: decode it where it lies.
                let start = z.saturating_sub(ENCODED_LEN);
                Self::finish(&mut self.stats, z, &bytes[start..z])
            } else {
                self.extend(&bytes[..z]);
                self.push(0)
            };
            if let Some(Ok(frame)) = result {
                on_frame(frame);
            }
            bytes = &bytes[z + 1..];
        }
        self.extend(bytes);
    }

    /// Appends a run of non-zero bytes, keeping the last [`ENCODED_LEN`].
    fn extend(&mut self, run: &[u8]) {
        let total = self.run.saturating_add(run.len());
        if total <= ENCODED_LEN {
            self.window[self.run..total].copy_from_slice(run);
        } else if run.len() >= ENCODED_LEN {
            self.window.copy_from_slice(&run[run.len() - ENCODED_LEN..]);
        } else {
            // Keep the newest `keep` bytes already held, then the run.
            let keep = ENCODED_LEN - run.len();
            let held = self.run.min(ENCODED_LEN);
            self.window.copy_within(held - keep..held, 0);
            self.window[keep..].copy_from_slice(run);
        }
        self.run = total;
    }

    /// The counters so far.
    pub fn stats(&self) -> WireStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> Frame {
        Frame {
            step: 0x0102_0304,
            state: Morphogens {
                act: 0.1,
                inh: -2.5,
                pas: 0.0,
            },
            flags: Flags {
                torque_on: true,
                just_rebooted: false,
            },
        }
    }

    fn decode_all(bytes: &[u8]) -> (std::vec::Vec<Frame>, WireStats) {
        let mut d = FrameDecoder::new();
        let mut v = std::vec::Vec::new();
        d.feed(bytes, |f| v.push(f));
        (v, d.stats())
    }

    fn reference_crc(bytes: &[u8]) -> u32 {
        CRC32.checksum(bytes)
    }

    #[test]
    fn frame_crc_matches_the_crc_crate() {
        let mut g = crate::rng::SplitMix64::new(7);
        for _ in 0..2000 {
            let p = [g.next_u64(), g.next_u64(), g.next_u64() & 0xFFFF];
            let want = reference_crc(&bytes_of(&p)[..CRC_AT]);
            assert_eq!(crc_by_position(&p), want);
            assert_eq!(crc_by_table(&p), want);
        }
        // The catalogue's check value: the reference is CRC-32/ISO-HDLC.
        assert_eq!(reference_crc(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn byte_masks_and_zero_bytes_for_every_pattern() {
        for bits in 0..=255u8 {
            let mask = byte_mask(bits);
            let x = !mask & 0x0102_0304_0506_0708;
            for b in 0..8 {
                let set = bits >> b & 1 == 1;
                assert_eq!((mask >> (8 * b)) as u8, if set { 0xFF } else { 0 });
            }
            assert_eq!(zero_bytes(x), bits);
            // A byte with only its high bit set is not zero.
            assert_eq!(zero_bytes(x | 0x8080_8080_8080_8080), 0);
        }
    }

    #[test]
    fn round_trip_and_length() {
        let mut out = [0u8; MAX_WIRE_LEN];
        let n = frame().encode(&mut out);
        assert_eq!(n, 24);
        assert_eq!(out[n - 1], 0);
        assert!(out[..n - 1].iter().all(|&b| b != 0));
        let (v, s) = decode_all(&out[..n]);
        assert_eq!(v, [frame()]);
        assert_eq!(s.frames_ok, 1);
    }

    #[test]
    fn counters_count() {
        let mut out = [0u8; MAX_WIRE_LEN];
        // Bad CRC: change a data byte in the payload and re-encode.
        let mut payload = [0u8; PAYLOAD_LEN];
        frame().emit(&mut payload);
        payload[6] ^= 0x10;
        let mut wire = std::vec::Vec::new();
        let mut enc = [0u8; 32];
        let n = cobs::encode(&payload, &mut enc);
        wire.extend_from_slice(&enc[..n]);
        wire.push(0);
        // Wrong version with a good CRC.
        frame().emit(&mut payload);
        payload[0] = 9;
        let crc = reference_crc(&payload[..18]);
        payload[18..22].copy_from_slice(&crc.to_le_bytes());
        let n = cobs::encode(&payload, &mut enc);
        wire.extend_from_slice(&enc[..n]);
        wire.push(0);
        // NaN with a good CRC.
        let mut f = frame();
        f.state.inh = f32::NAN;
        let n = f.encode(&mut out);
        wire.extend_from_slice(&out[..n]);
        // Short frame; then garbage with no delimiter right before a good frame.
        wire.extend_from_slice(&[3, 1, 2, 0]);
        wire.extend_from_slice(&[7u8; 40]);
        let n = frame().encode(&mut out);
        wire.extend_from_slice(&out[..n]);
        let (v, s) = decode_all(&wire);
        assert_eq!(v, [frame()]);
        assert_eq!(
            s,
            WireStats {
                frames_ok: 1,
                crc_errors: 1,
                framing_errors: 2,
                bad_values: 1,
                version_errors: 1
            }
        );
        assert_eq!(
            WireError::Version(9).to_string(),
            "unknown frame version 9 (expected 1)"
        );
    }
}
