//! Property tests: round trip of every instruction, no panic on arbitrary
//! input for the decoder, Device and DeviceBus, and the Bus's invariants on
//! arbitrary replies.

use hal_dynamixel::decoder::Decoder;
use hal_dynamixel::instruction::Instruction;
use hal_dynamixel::packet::code;
use hal_dynamixel::status::Status;
use hal_dynamixel::{ErrorByte, Frame};
use proptest::prelude::*;

/// Bytes rich in FF and FD so stuffing is hit often.
fn byte() -> impl Strategy<Value = u8> {
    prop_oneof![3 => Just(0xFF), 2 => Just(0xFD), 1 => Just(0x00), 3 => any::<u8>()]
}

fn bytes(max: usize) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(byte(), 0..max)
}

fn id() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..=252, Just(0xFE)]
}

#[derive(Debug, Clone)]
struct Owned {
    code: u8,
    address: u16,
    length: u16,
    option: u8,
    data: Vec<u8>,
}

impl Owned {
    fn inst(&self) -> Instruction<'_> {
        let (address, length, data) = (self.address, self.length, &self.data[..]);
        match self.code {
            code::PING => Instruction::Ping,
            code::READ => Instruction::Read { address, length },
            code::WRITE => Instruction::Write { address, data },
            code::REG_WRITE => Instruction::RegWrite { address, data },
            code::ACTION => Instruction::Action,
            code::FACTORY_RESET => Instruction::FactoryReset {
                option: self.option,
            },
            code::REBOOT => Instruction::Reboot,
            code::CLEAR => Instruction::Clear {
                option: self.option,
                data,
            },
            code::CONTROL_TABLE_BACKUP => Instruction::ControlTableBackup {
                option: self.option,
            },
            code::SYNC_READ => Instruction::SyncRead {
                address,
                length,
                ids: data,
            },
            code::FAST_SYNC_READ => Instruction::FastSyncRead {
                address,
                length,
                ids: data,
            },
            code::SYNC_WRITE => Instruction::SyncWrite {
                address,
                length,
                data,
            },
            code::BULK_READ => Instruction::BulkRead { entries: data },
            code::FAST_BULK_READ => Instruction::FastBulkRead { entries: data },
            _ => Instruction::BulkWrite { data },
        }
    }
}

fn instruction() -> impl Strategy<Value = Owned> {
    let codes = prop::sample::select(vec![
        code::PING,
        code::READ,
        code::WRITE,
        code::REG_WRITE,
        code::ACTION,
        code::FACTORY_RESET,
        code::REBOOT,
        code::CLEAR,
        code::CONTROL_TABLE_BACKUP,
        code::SYNC_READ,
        code::FAST_SYNC_READ,
        code::SYNC_WRITE,
        code::BULK_READ,
        code::FAST_BULK_READ,
        code::BULK_WRITE,
    ]);
    (
        codes,
        any::<u16>(),
        1u16..8,
        any::<u8>(),
        bytes(60),
        1usize..6,
    )
        .prop_map(|(code, address, length, option, mut data, n)| {
            // Shape the data so the packet is well formed for its instruction.
            match code {
                code::SYNC_READ | code::FAST_SYNC_READ => data.push(1),
                code::SYNC_WRITE => {
                    data.resize(n * (usize::from(length) + 1), 0xFF);
                }
                code::BULK_READ | code::FAST_BULK_READ => data.resize(n * 5, 0xFD),
                code::BULK_WRITE => {
                    let mut d = Vec::new();
                    for chunk in data.chunks(7).take(n).chain(std::iter::once(&[0xFFu8][..])) {
                        d.push(chunk.first().copied().unwrap_or(1));
                        d.extend_from_slice(&[0x74, 0x00]);
                        d.extend_from_slice(&(chunk.len() as u16).to_le_bytes());
                        d.extend_from_slice(chunk);
                    }
                    data = d;
                }
                _ => {}
            }
            Owned {
                code,
                address,
                length,
                option,
                data,
            }
        })
}

fn decode_all(bytes: &[u8], chunk: usize) -> Vec<(u8, u8, Vec<u8>)> {
    let mut d = Decoder::<1024>::new();
    let mut out = Vec::new();
    for c in bytes.chunks(chunk.max(1)) {
        d.feed(c, |r| {
            if let Ok(f) = r {
                out.push((f.id, f.instruction, f.params.to_vec()))
            }
        });
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn instruction_round_trip(o in instruction(), id in id(), chunk in 1usize..20, junk in bytes(8)) {
        let inst = o.inst();
        let mut buf = [0u8; 512];
        let n = inst.emit(id, &mut buf).unwrap();
        // Garbage in front must be skipped.
        let mut stream = junk.clone();
        stream.extend_from_slice(&buf[..n]);
        let got = decode_all(&stream, chunk);
        let last = got.last().expect("packet decoded");
        prop_assert_eq!(last.0, id);
        let parsed = Instruction::parse(last.1, &last.2).unwrap();
        prop_assert_eq!(parsed, inst);
        // Re-emitting gives the same bytes.
        let mut again = [0u8; 512];
        let m = parsed.emit(id, &mut again).unwrap();
        prop_assert_eq!(&again[..m], &buf[..n]);
    }

    #[test]
    fn status_round_trip(id in 0u8..=252, err in any::<u8>(), params in bytes(80), chunk in 1usize..16) {
        let s = Status { id, error: ErrorByte(err), params: &params };
        let mut buf = [0u8; 256];
        let n = s.emit(&mut buf).unwrap();
        let got = decode_all(&buf[..n], chunk);
        prop_assert_eq!(got.len(), 1);
        let f = Frame { id: got[0].0, instruction: got[0].1, params: &got[0].2 };
        prop_assert_eq!(Status::from_frame(&f).unwrap(), s);
        prop_assert_eq!(s.error.alert(), err & 0x80 != 0);
    }

    /// Any bytes, any chunking: the chunked and the byte-by-byte decoder
    /// agree, the counters match, packets round-trip
    /// (`hal_dynamixel::invariants::run_decoder`, shared with the fuzz target).
    #[test]
    fn decoder_never_panics(data in proptest::collection::vec(byte(), 0..600)) {
        hal_dynamixel::invariants::run_decoder(&data);
    }

    #[test]
    fn decoder_never_panics_on_near_packets(parts in proptest::collection::vec((bytes(12), any::<u8>(), any::<u16>()), 0..20)) {
        // Headers followed by random IDs, lengths and bytes.
        let mut s = Vec::new();
        for (b, id, len) in parts {
            s.extend_from_slice(&[0xFF, 0xFF, 0xFD, 0x00, id]);
            s.extend_from_slice(&(len % 40).to_le_bytes());
            s.extend_from_slice(&b);
        }
        decode_all(&s, 5);
    }

    /// Raw bytes, or packets with valid CRCs so that random instructions
    /// reach the handlers: every reply is a whole packet, every writable
    /// item stays in range (`hal_dynamixel::invariants::run_device`).
    #[test]
    fn device_never_panics(data in proptest::collection::vec(byte(), 0..800)) {
        hal_dynamixel::invariants::run_device(&data);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// The Bus reading arbitrary replies (raw, or status packets and fast
    /// replies with any IDs, errors and lengths) to PING, READ, WRITE, the
    /// four multi-device reads and a scan: it always returns, with typed
    /// errors, and every value it returns was carried by a packet of the ID
    /// asked (`hal_dynamixel::invariants`, shared with the fuzz target).
    #[test]
    fn bus_keeps_its_invariants_on_arbitrary_replies(script in proptest::collection::vec(byte(), 0..1500)) {
        hal_dynamixel::invariants::run_bus(&script);
    }
}
