use super::payload::{crc_by_position, crc_by_table, CRC32, CRC_AT};
use super::*;
use crate::rng::SplitMix64;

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

/// The same bytes pushed one at a time.
fn push_all(bytes: &[u8]) -> (std::vec::Vec<Frame>, WireStats) {
    let mut d = FrameDecoder::new();
    let v = bytes
        .iter()
        .filter_map(|&b| d.push(b).and_then(Result::ok))
        .collect();
    (v, d.stats())
}

/// A frame's wire bytes with a payload re-sealed (CRC and parity) after
/// `edit`, so only what `edit` did is wrong.
fn sealed(edit: impl FnOnce(&mut [u8; PAYLOAD_LEN])) -> [u8; MAX_WIRE_LEN] {
    frame().resealed(edit)
}

#[test]
fn resealed_without_an_edit_is_the_frames_own_wire() {
    assert_eq!(sealed(|_| {}), frame().to_wire());
}

#[test]
fn frame_crc_matches_the_crc_crate() {
    let mut g = SplitMix64::new(7);
    for _ in 0..2000 {
        let p = [g.next_u64(), g.next_u64(), g.next_u64() & 0xFFFF];
        let want = CRC32.checksum(&payload::bytes_of(&p)[..CRC_AT]);
        assert_eq!(crc_by_position(&p), want);
        assert_eq!(crc_by_table(&p), want);
    }
    // The catalogue's check value: the reference is CRC-32/ISO-HDLC.
    assert_eq!(CRC32.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn round_trip_and_layout() {
    let mut out = [0u8; MAX_WIRE_LEN];
    let n = frame().encode(&mut out);
    assert_eq!(n, 36);
    assert_eq!(out[field::SYNC], SYNC);
    let mut payload = [0u8; PAYLOAD_LEN];
    frame().emit(&mut payload);
    assert_eq!(out[field::PAYLOAD], payload);
    assert_eq!(payload[0], VERSION);
    assert_eq!(out[field::PARITY], fec::parity(&payload));
    let (v, s) = decode_all(&out);
    assert_eq!(v, [frame()]);
    assert_eq!(s.frames_ok, 1);
}

#[test]
fn up_to_six_corrupted_bytes_are_repaired_and_counted() {
    let clean = frame().to_wire();
    let mut g = SplitMix64::new(1);
    for errors in 1..=fec::MAX_CORRECTABLE {
        let mut w = clean;
        let mut hit = [false; MAX_WIRE_LEN];
        // One in the payload (so the CRC fails), the rest anywhere in the
        // codeword; the sync is tested apart.
        hit[5] = true;
        w[5] ^= 0x04;
        let mut placed = 1;
        while placed < errors {
            let k = 2 + (g.next_u64() % fec::CODEWORD_LEN as u64) as usize;
            if !hit[k] {
                hit[k] = true;
                w[k] ^= 1 << (g.next_u64() % 8);
                placed += 1;
            }
        }
        let (v, s) = decode_all(&w);
        assert_eq!(v, [frame()], "{errors} errors");
        assert_eq!((s.frames_ok, s.corrected), (1, 1));
    }
    // Seven bytes are beyond repair: the frame is dropped and counted.
    let mut w = clean;
    for k in [3, 7, 11, 15, 19, 23, 27] {
        w[k] ^= 0x40;
    }
    let (v, s) = decode_all(&w);
    assert!(v.is_empty());
    assert_eq!(s.crc_errors, 1);
}

#[test]
fn a_sync_with_two_flipped_bits_still_starts_a_frame() {
    let mut w = frame().to_wire();
    w[0] ^= 0x01;
    w[1] ^= 0x80;
    assert_eq!(decode_all(&w).0, [frame()]);
    w[1] ^= 0x02;
    let (v, s) = decode_all(&w);
    assert!(v.is_empty());
    assert_eq!(s.framing_errors, 1);
}

#[test]
fn garbage_and_a_false_sync_do_not_hide_the_frame_behind_them() {
    let mut wire = std::vec::Vec::new();
    wire.extend_from_slice(&[7u8; 40]);
    // A false start: a sync, then the real frame 10 bytes in.
    wire.extend_from_slice(&SYNC);
    wire.extend_from_slice(&[0x11; 8]);
    wire.extend_from_slice(&frame().to_wire());
    let (v, s) = decode_all(&wire);
    assert_eq!(v, [frame()]);
    assert_eq!(s.crc_errors, 1, "the false start");
    assert_eq!(push_all(&wire), (v, s));
}

#[test]
fn a_dropped_byte_costs_that_frame_only() {
    let w = frame().to_wire();
    let mut wire = std::vec::Vec::new();
    wire.extend_from_slice(&w[..10]);
    wire.extend_from_slice(&w[11..]);
    wire.extend_from_slice(&w);
    let (v, _) = decode_all(&wire);
    assert_eq!(v, [frame()]);
}

#[test]
fn a_copy_is_counted_not_reported_again() {
    let w = frame().to_wire();
    let (v, s) = decode_all(&[w, w].concat());
    assert_eq!(v, [frame()]);
    assert_eq!((s.frames_ok, s.copies), (1, 1));
    assert_eq!(push_all(&[w, w].concat()), (v, s));
}

#[test]
fn counters_count() {
    let mut wire = std::vec::Vec::new();
    // Wrong version with a good CRC.
    wire.extend_from_slice(&sealed(|p| p[0] = 9));
    // NaN with a good CRC.
    let mut f = frame();
    f.state.inh = f32::NAN;
    wire.extend_from_slice(&f.to_wire());
    // A bad CRC with parity that matches it: sent that way, not repairable.
    wire.extend_from_slice(&{
        let mut w = sealed(|_| {});
        w[field::PAYLOAD.start + 19] ^= 1;
        let mut payload = [0u8; PAYLOAD_LEN];
        payload.copy_from_slice(&w[field::PAYLOAD]);
        w[field::PARITY].copy_from_slice(&fec::parity(&payload));
        w
    });
    // Garbage right before a good frame.
    wire.extend_from_slice(&[7u8; 40]);
    wire.extend_from_slice(&frame().to_wire());
    let (v, s) = decode_all(&wire);
    assert_eq!(v, [frame()]);
    assert_eq!(
        s,
        WireStats {
            frames_ok: 1,
            copies: 0,
            corrected: 0,
            crc_errors: 1,
            framing_errors: 1,
            bad_values: 1,
            version_errors: 1
        }
    );
    assert_eq!(push_all(&wire).1, s);
    assert_eq!(
        WireError::Version(9).to_string(),
        "unknown frame version 9 (expected 2)"
    );
}
