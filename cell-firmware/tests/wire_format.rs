//! The neighbour wire format: round trip, repair, resync, counters.
use cell_firmware::invariants::{check_decoders, same_frame as same};
use cell_firmware::wire::{fec, PAYLOAD_LEN};
use cell_firmware::{Flags, Frame, FrameDecoder, Morphogens, WireError, MAX_WIRE_LEN};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f32> {
    any::<u32>()
        .prop_map(f32::from_bits)
        .prop_filter("finite", |x| x.is_finite())
}

fn frame() -> impl Strategy<Value = Frame> {
    (
        any::<u32>(),
        finite(),
        finite(),
        finite(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(step, act, inh, pas, torque_on, just_rebooted)| Frame {
            step,
            state: Morphogens { act, inh, pas },
            flags: Flags {
                torque_on,
                just_rebooted,
            },
        })
}

fn encode(f: &Frame) -> Vec<u8> {
    let mut out = [0u8; MAX_WIRE_LEN];
    let n = f.encode(&mut out);
    out[..n].to_vec()
}

fn decode(bytes: &[u8]) -> (Vec<Frame>, FrameDecoder) {
    let mut d = FrameDecoder::new();
    let mut v = Vec::new();
    d.feed(bytes, |f| v.push(f));
    (v, d)
}

#[test]
fn sizes() {
    assert_eq!(PAYLOAD_LEN, 22);
    assert_eq!(fec::CODEWORD_LEN, 34);
    assert_eq!(MAX_WIRE_LEN, 36);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Up to six corrupted bytes anywhere after the sync are repaired, in
    /// any chunking, and the repair is counted.
    #[test]
    fn six_corrupted_bytes_are_repaired(
        f in frame(),
        errors in prop::collection::btree_map(2usize..MAX_WIRE_LEN, 1u8..=255, 1..=fec::MAX_CORRECTABLE),
        cut in any::<usize>(),
    ) {
        let mut wire = encode(&f);
        for (&k, &x) in &errors {
            wire[k] ^= x;
        }
        let at = cut % (wire.len() + 1);
        let mut d = FrameDecoder::new();
        let mut got = Vec::new();
        d.feed(&wire[..at], |f| got.push(f));
        d.feed(&wire[at..], |f| got.push(f));
        prop_assert_eq!(got.len(), 1);
        prop_assert!(same(&got[0], &f));
        // Every corrupted frame counts, whichever bytes were hit.
        prop_assert_eq!(d.stats().corrected, 1);
    }

    /// The run-copying `feed` decides exactly as `push` byte by byte, for
    /// garbage mixed with frames cut into random chunks.
    #[test]
    fn feed_matches_push_byte_by_byte(
        parts in prop::collection::vec(
            prop_oneof![
                frame().prop_map(|f| encode(&f)),
                prop::collection::vec(any::<u8>(), 0..60),
            ],
            0..8,
        ),
        cuts in prop::collection::vec(0usize..=96, 0..12),
    ) {
        check_decoders(&parts.concat(), cuts);
    }

    #[test]
    fn round_trip_in_any_chunking(frames in prop::collection::vec(frame(), 1..6), cuts in prop::collection::vec(any::<usize>(), 0..10)) {
        let wire: Vec<u8> = frames.iter().flat_map(encode).collect();
        prop_assert_eq!(wire.len(), frames.len() * MAX_WIRE_LEN);
        let mut points: Vec<usize> = cuts.iter().map(|c| c % (wire.len() + 1)).collect();
        points.push(0);
        points.push(wire.len());
        points.sort_unstable();
        let mut d = FrameDecoder::new();
        let mut got = Vec::new();
        for w in points.windows(2) {
            d.feed(&wire[w[0]..w[1]], |f| got.push(f));
        }
        prop_assert_eq!(got.len(), frames.len());
        for (a, b) in got.iter().zip(&frames) {
            prop_assert!(same(a, b));
        }
        prop_assert_eq!(d.stats().frames_ok as usize, frames.len());
        prop_assert_eq!(d.stats().crc_errors + d.stats().framing_errors, 0);
    }

    /// Every single-bit flip of an encoded frame (sync included) still
    /// gives the frame, bit for bit.
    #[test]
    fn every_single_bit_flip_is_repaired(f in frame()) {
        let wire = encode(&f);
        for bit in 0..wire.len() * 8 {
            let mut bad = wire.clone();
            bad[bit / 8] ^= 1 << (bit % 8);
            let (got, _) = decode(&bad);
            prop_assert_eq!(got.len(), 1, "flip of bit {}", bit);
            prop_assert!(same(&got[0], &f), "flip of bit {}", bit);
        }
    }

    /// Garbage between frames is skipped and the next good frame decodes.
    #[test]
    fn garbage_is_skipped(a in frame(), b in frame(), garbage in prop::collection::vec(any::<u8>(), 0..100)) {
        let mut wire = encode(&a);
        wire.extend_from_slice(&garbage);
        wire.extend(encode(&b));
        let (got, _) = decode(&wire);
        prop_assert!(got.len() >= 2);
        prop_assert!(same(&got[0], &a));
        prop_assert!(same(got.last().unwrap(), &b));
    }
}

#[test]
fn non_finite_values_are_rejected_and_counted() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for field in 0..3 {
            let mut s = Morphogens {
                act: 0.1,
                inh: 0.1,
                pas: 0.17,
            };
            match field {
                0 => s.act = bad,
                1 => s.inh = bad,
                _ => s.pas = bad,
            }
            let f = Frame {
                step: 7,
                state: s,
                flags: Flags::default(),
            };
            let mut d = FrameDecoder::new();
            let mut results = Vec::new();
            for b in encode(&f) {
                if let Some(r) = d.push(b) {
                    results.push(r);
                }
            }
            assert_eq!(results, vec![Err(WireError::BadValue)]);
            assert_eq!(d.stats().bad_values, 1);
            assert_eq!(d.stats().frames_ok, 0);
        }
    }
}

#[test]
fn counters_count_crc_and_framing_errors() {
    let f = Frame {
        step: 1,
        state: Morphogens {
            act: 0.5,
            inh: 0.25,
            pas: 0.125,
        },
        flags: Flags::default(),
    };
    let good = encode(&f);
    let mut wire = Vec::new();
    // Seven bytes of the payload flipped: beyond repair.
    let mut bad = good.clone();
    for k in [4, 6, 8, 10, 12, 14, 16] {
        bad[k] ^= 0x40;
    }
    wire.extend_from_slice(&bad);
    // A truncated frame, then garbage with no sync in it.
    wire.extend_from_slice(&good[..10]);
    wire.extend_from_slice(&[0x07; 30]);
    wire.extend_from_slice(&good);
    let (got, d) = decode(&wire);
    assert_eq!(got, vec![f]);
    let s = d.stats();
    assert_eq!(s.frames_ok, 1);
    assert!(s.crc_errors >= 1, "{s:?}");
    assert!(s.framing_errors >= 1, "{s:?}");
}
