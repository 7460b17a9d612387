//! The streaming frame decoder: bytes in (any chunking), frames out.

use super::payload::load_payload;
use super::SYNC_TOLERANCE;
use super::{fec, field, Frame, WireError, WireStats, MAX_WIRE_LEN, PAYLOAD_LEN, SYNC};

/// Streaming decoder: bytes in (any chunking), frames out. Never panics and
/// counts what it rejects.
///
/// A candidate frame starts wherever the two sync bytes arrive with at most
/// [`SYNC_TOLERANCE`] flipped bits. When [`MAX_WIRE_LEN`] bytes are in, the
/// payload's CRC decides; if it fails, Reed-Solomon repairs the codeword
/// (up to [`fec::MAX_CORRECTABLE`] bytes); if that fails too, the
/// candidate is dropped and the search resumes at its second byte, so a
/// false start inside garbage never hides a real frame behind it.
#[derive(Clone, Debug)]
pub struct FrameDecoder {
    /// The candidate: bytes from a plausible sync on.
    buf: [u8; MAX_WIRE_LEN],
    len: usize,
    /// The last accepted frame as it came off the wire ([`window_words`]):
    /// a copy of it (sent again in the same tick when the link has room) is
    /// counted, not decoded or reported again.
    last: Option<[u64; 5]>,
    /// Bytes are being skipped outside any candidate (counted once per run).
    skipping: bool,
    stats: WireStats,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

/// A window as little-endian words: bytes 0..8, 8..16, 16..24, 24..32 and
/// 32..36 (loaded whole, compared and shifted in registers).
#[cfg_attr(feature = "host-speed", inline(always))]
fn window_words(w: &[u8; MAX_WIRE_LEN]) -> [u64; 5] {
    let word = |at: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&w[at..at + 8]);
        u64::from_le_bytes(b)
    };
    let mut tail = [0u8; 4];
    tail.copy_from_slice(&w[32..]);
    [
        word(0),
        word(8),
        word(16),
        word(24),
        u64::from(u32::from_le_bytes(tail)),
    ]
}

/// Bits in which `a` differs from `b`.
fn distance(a: u8, b: u8) -> u32 {
    (a ^ b).count_ones()
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        FrameDecoder {
            buf: [0; MAX_WIRE_LEN],
            len: 0,
            last: None,
            skipping: false,
            stats: WireStats {
                frames_ok: 0,
                copies: 0,
                corrected: 0,
                crc_errors: 0,
                framing_errors: 0,
                bad_values: 0,
                version_errors: 0,
            },
        }
    }

    /// Drops any partial frame and the remembered last frame (the counters
    /// stay).
    pub fn reset(&mut self) {
        self.len = 0;
        self.last = None;
        self.skipping = false;
    }

    /// The counters so far.
    pub fn stats(&self) -> WireStats {
        self.stats
    }

    /// Feeds one byte; returns a result when the byte completes a candidate
    /// frame that is not a copy of the last one.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, WireError>> {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = byte;
            self.len += 1;
        }
        if self.len <= SYNC.len() {
            self.drop_until_sync(true);
            return None;
        }
        if self.len < MAX_WIRE_LEN {
            return None;
        }
        let window = self.buf;
        self.decode_candidate(&window).transpose()
    }

    /// Decodes a full candidate; on failure the search resumes at its
    /// second byte.
    #[cfg_attr(feature = "host-speed", inline(always))]
    fn decode_candidate(
        &mut self,
        window: &[u8; MAX_WIRE_LEN],
    ) -> Result<Option<Frame>, WireError> {
        let result = self.decode(window);
        if result.is_ok() {
            self.len = 0;
        } else {
            self.buf = *window;
            self.len = MAX_WIRE_LEN;
            self.drop_front();
            self.drop_until_sync(false);
        }
        result
    }

    /// Feeds a chunk of bytes and calls `on_frame` for each good frame, a
    /// copy of the last one excepted (copies and errors are counted in
    /// [`FrameDecoder::stats`]). Same result as
    /// [`FrameDecoder::push`] byte by byte; whole frames that start the
    /// chunk with an exact sync are decoded where they lie.
    pub fn feed(&mut self, mut bytes: &[u8], mut on_frame: impl FnMut(Frame)) {
        loop {
            while self.len == 0 {
                let Some((window, rest)) = bytes.split_first_chunk::<MAX_WIRE_LEN>() else {
                    break;
                };
                // Byte by byte: a slice comparison would call memcmp.
                if window[0] != SYNC[0] || window[1] != SYNC[1] {
                    break;
                }
                self.skipping = false;
                if let Ok(Some(frame)) = self.decode_candidate(window) {
                    on_frame(frame);
                }
                bytes = rest;
            }
            if bytes.is_empty() {
                return;
            }
            if self.len >= SYNC.len() {
                // A candidate is open: take the rest of it in one piece.
                let take = (MAX_WIRE_LEN - self.len - 1).min(bytes.len() - 1);
                self.buf[self.len..self.len + take].copy_from_slice(&bytes[..take]);
                self.len += take;
                bytes = &bytes[take..];
            }
            let Some((&byte, rest)) = bytes.split_first() else {
                return;
            };
            bytes = rest;
            if let Some(Ok(frame)) = self.push(byte) {
                on_frame(frame);
            }
        }
    }

    /// Checks, repairs if needed, and counts one candidate: `Ok(None)` for
    /// a copy of the last accepted frame.
    #[cfg_attr(feature = "host-speed", inline(always))]
    fn decode(&mut self, window: &[u8; MAX_WIRE_LEN]) -> Result<Option<Frame>, WireError> {
        let words = window_words(window);
        if let Some(seen) = &self.last {
            // Folded by hand: `==` on arrays would call memcmp.
            let differ = seen.iter().zip(&words).fold(0, |d, (a, b)| d | (a ^ b));
            if differ == 0 {
                self.stats.copies = self.stats.copies.wrapping_add(1);
                return Ok(None);
            }
        }
        // The payload is window bytes 2..24: shift the words down two bytes.
        let payload = [
            (words[0] >> 16) | (words[1] << 48),
            (words[1] >> 16) | (words[2] << 48),
            (words[2] >> 16) & 0xFFFF_FFFF_FFFF,
        ];
        let (result, repaired) = match Frame::from_words(&payload) {
            Err(WireError::Crc) => match Self::repair(window) {
                Some(fixed) => (Frame::from_words(&load_payload(&fixed)), true),
                None => (Err(WireError::Crc), false),
            },
            // An intact payload still counts as repaired when its parity or
            // sync arrived corrupted: every corrupted frame shows.
            Ok(frame) => {
                let parity = fec::parity_of_words(&payload);
                let intact = parity as u64 == words[3]
                    && (parity >> 64) as u64 == words[4]
                    && window[0] == SYNC[0]
                    && window[1] == SYNC[1];
                (Ok(frame), !intact)
            }
            other => (other, false),
        };
        if result.is_ok() {
            self.last = Some(words);
        }
        self.count(result, repaired).map(Some)
    }

    /// The payload after Reed-Solomon repair, if the codeword had errors and
    /// they could be repaired.
    fn repair(window: &[u8; MAX_WIRE_LEN]) -> Option<[u8; PAYLOAD_LEN]> {
        let mut word = [0u8; fec::CODEWORD_LEN];
        word.copy_from_slice(&window[field::CODEWORD]);
        match fec::correct(&mut word) {
            Ok(n) if n > 0 => {
                let mut payload = [0u8; PAYLOAD_LEN];
                payload.copy_from_slice(&word[..PAYLOAD_LEN]);
                Some(payload)
            }
            // An intact codeword with a bad CRC was sent that way.
            _ => None,
        }
    }

    fn count(
        &mut self,
        result: Result<Frame, WireError>,
        repaired: bool,
    ) -> Result<Frame, WireError> {
        let s = &mut self.stats;
        let counter = match result {
            Ok(_) => &mut s.frames_ok,
            Err(WireError::Framing) => &mut s.framing_errors,
            Err(WireError::Crc) => &mut s.crc_errors,
            Err(WireError::Version(_)) => &mut s.version_errors,
            Err(WireError::BadValue) => &mut s.bad_values,
        };
        *counter = counter.wrapping_add(1);
        if repaired && result.is_ok() {
            s.corrected = s.corrected.wrapping_add(1);
        }
        result
    }

    /// Whether the held bytes can still begin a frame.
    fn sync_plausible(&self) -> bool {
        let errors: u32 = self.buf[..self.len.min(SYNC.len())]
            .iter()
            .zip(SYNC)
            .map(|(&b, s)| distance(b, s))
            .sum();
        errors <= SYNC_TOLERANCE
    }

    fn drop_front(&mut self) {
        if self.len > 0 {
            self.buf.copy_within(1..self.len, 0);
            self.len -= 1;
        }
    }

    /// Drops leading bytes until what is held could start a frame. Bytes
    /// skipped outside a candidate count as one framing error per run.
    fn drop_until_sync(&mut self, outside_candidate: bool) {
        while self.len > 0 && !self.sync_plausible() {
            self.drop_front();
            if outside_candidate && !self.skipping {
                self.skipping = true;
                self.stats.framing_errors = self.stats.framing_errors.wrapping_add(1);
            }
        }
        // A run ends at a whole plausible sync, not at one byte that might
        // begin one.
        if self.len >= SYNC.len() {
            self.skipping = false;
        }
    }
}
