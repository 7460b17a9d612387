//! The 22-byte payload held in three little-endian words, and its CRC-32.
//!
//! Frames are built and checked in registers and stored with whole-word
//! moves: assembling them byte by byte in memory and reading them back
//! wider stalls store forwarding, which was most of an emulated ring's
//! time. On hosts these helpers are inlined so that words never leave
//! registers; the microcontroller keeps them as calls, for flash.

use super::PAYLOAD_LEN;
#[cfg(any(test, not(feature = "host-speed")))]
use crc::{Crc, Table, CRC_32_ISO_HDLC};

/// On a microcontroller the crate's 1 KiB byte table keeps flash small.
#[cfg(any(test, not(feature = "host-speed")))]
pub(super) const CRC32: Crc<u32, Table<1>> = Crc::<u32, Table<1>>::new(&CRC_32_ISO_HDLC);

/// On a host (feature `host-speed`) the CRC of the 18 fixed bytes is one table per byte
/// position: 18 independent lookups (18 KiB of tables) instead of a
/// dependent chain, for an emulated ring that checks millions of frames a
/// second. A test checks it against the `crc` crate.
#[cfg(any(test, feature = "host-speed"))]
static CRC_BY_POSITION: [[u32; 256]; CRC_AT] = crc_position_tables();

#[cfg(any(test, feature = "host-speed"))]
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

/// A payload as three little-endian words (bytes 0..8, 8..16, 16..24;
/// bytes past the end are zero).
pub(super) type Words = [u64; 3];

/// The little-endian word at `bytes[at..at + 8]`.
#[cfg_attr(feature = "host-speed", inline(always))]
pub(super) fn le_word(bytes: &[u8], at: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(w)
}

/// The words' 24 bytes, each word stored whole.
#[cfg_attr(feature = "host-speed", inline(always))]
pub(super) fn bytes_of(w: &Words) -> [u8; 24] {
    let mut out = [0u8; 24];
    for (chunk, w) in out.chunks_exact_mut(8).zip(w) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    out
}

#[cfg_attr(feature = "host-speed", inline(always))]
pub(super) fn load_payload(payload: &[u8; PAYLOAD_LEN]) -> Words {
    // The last word overlaps the middle one: load bytes 14..22, shift down.
    [
        le_word(payload, 0),
        le_word(payload, 8),
        le_word(payload, PAYLOAD_LEN - 8) >> 16,
    ]
}

pub(super) fn store_payload(w: &Words) -> [u8; PAYLOAD_LEN] {
    let mut out = [0u8; PAYLOAD_LEN];
    out.copy_from_slice(&bytes_of(w)[..PAYLOAD_LEN]);
    out
}

/// CRC-32 (ISO-HDLC) of payload bytes 0..18 held in words.
#[cfg_attr(feature = "host-speed", inline(always))]
pub(super) fn crc_of(p: &Words) -> u32 {
    #[cfg(feature = "host-speed")]
    return crc_by_position(p);
    #[cfg(not(feature = "host-speed"))]
    return crc_by_table(p);
}

#[cfg(any(test, not(feature = "host-speed")))]
pub(super) fn crc_by_table(p: &Words) -> u32 {
    CRC32.checksum(&bytes_of(p)[..CRC_AT])
}

#[cfg(any(test, feature = "host-speed"))]
#[cfg_attr(feature = "host-speed", inline(always))]
pub(super) fn crc_by_position(p: &Words) -> u32 {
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
pub(super) const CRC_AT: usize = super::field::PAYLOAD_CRC.start;
