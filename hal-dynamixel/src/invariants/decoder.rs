//! The streaming decoder target, [`run_decoder`].

use crate::decoder::Decoder;
use crate::packet::BROADCAST_ID;
use crate::status::Status;

/// A running digest of decoder results, to compare two decoders' results
/// without keeping them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Digest {
    results: u32,
    crc: u16,
}

impl Digest {
    fn add(&mut self, r: &Result<crate::packet::Frame<'_>, crate::error::DecodeError>) {
        self.results += 1;
        let mut head = [0u8; 4];
        match r {
            Ok(f) => {
                let n = (f.params.len() as u16).to_le_bytes();
                head = [f.id, f.instruction, n[0], n[1]];
                self.crc = crate::packet::crc16_update(self.crc, &head);
                self.crc = crate::packet::crc16_update(self.crc, f.params);
            }
            Err(e) => {
                head[0] = 0xEE;
                if let crate::error::DecodeError::Crc { id } = e {
                    head[1] = *id;
                }
                head[2] = matches!(e, crate::error::DecodeError::Length) as u8;
                self.crc = crate::packet::crc16_update(self.crc, &head);
            }
        }
    }
}

/// The streaming decoder on arbitrary bytes: byte 0 gives the chunk length
/// of one decoder (1 to 32), which another fed byte by byte must agree
/// with after every chunk (results and counters); the counters match the
/// results; an instruction or status packet it hands out parses, and
/// emitted again decodes to itself. Fast replies are walked.
pub fn run_decoder(data: &[u8]) -> crate::decoder::RxStats {
    let Some((&chunk, rest)) = data.split_first() else {
        return crate::decoder::RxStats::ZERO;
    };
    let mut chunked = Decoder::<256>::new();
    let mut by_byte = Decoder::<256>::new();
    let (mut a, mut b) = (Digest::default(), Digest::default());
    let (mut ok, mut errors) = (0u32, 0u32);
    for c in rest.chunks(usize::from(chunk % 32) + 1) {
        chunked.feed(c, |r| {
            a.add(&r);
            match r {
                Ok(f) => {
                    ok += 1;
                    check_round_trip(&f);
                }
                Err(_) => errors += 1,
            }
        });
        for byte in c {
            by_byte.feed(core::slice::from_ref(byte), |r| b.add(&r));
        }
        assert_eq!(
            a, b,
            "chunked and byte-by-byte decoders gave different results"
        );
        assert_eq!(
            chunked.stats(),
            by_byte.stats(),
            "chunked and byte-by-byte counted apart"
        );
        let s = chunked.stats();
        assert_eq!(
            (s.packets, s.crc_errors + s.length_errors),
            (ok, errors),
            "{s:?}"
        );
        assert!(chunked.buffered() <= 256);
    }
    let _ = crate::packet::Packet::new_checked(rest).map(|p| (p.params_raw().len(), p.crc()));
    crate::status::parse_fast_reply(rest, |id| Some(usize::from(id % 8)), |_| {});
    chunked.stats()
}

/// A decoded frame that parses as an instruction or a status packet comes
/// back as itself when emitted and decoded again (fast replies, which are
/// not stuffed, excepted).
fn check_round_trip(f: &crate::packet::Frame<'_>) {
    let mut buf = [0u8; 1024];
    let n = if f.id == BROADCAST_ID && f.instruction == crate::packet::code::STATUS {
        return;
    } else if let Ok(s) = Status::from_frame(f) {
        s.emit(&mut buf)
    } else if let Ok(i) = crate::instruction::Instruction::parse(f.instruction, f.params) {
        i.emit(f.id, &mut buf)
    } else {
        return;
    };
    let Ok(n) = n else { return };
    let back = crate::packet::decode_in_place(&mut buf[..n]);
    assert!(
        back.is_ok_and(|(g, len, _)| len == n && g == *f),
        "{f:?} emitted again decodes as {back:?}"
    );
}
