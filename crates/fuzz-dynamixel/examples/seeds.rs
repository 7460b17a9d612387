//! Writes the seed corpora in seeds/<target>/: real instruction packets,
//! and the status packets and fast replies three virtual servos answer
//! them with, laid out as each target reads its input. The bus seeds are
//! run through their checks first and must get their answers.
//!
//! cargo run --example seeds              (writes them)
//! cargo run --example seeds -- --check   (CI: they match this file)

use fuzz_seeds::Seeds;
use hal_dynamixel::instruction::Instruction;
use hal_dynamixel::invariants::run_bus;
use hal_dynamixel::table::{addr, XL330_M288, XL430_W250, XM430_W210};
use hal_dynamixel::{Device, DeviceBus, BROADCAST_ID};

const IDS: [u8; 3] = [1, 2, 3];
/// 2048 ticks, the WRITE's data.
const GOAL: [u8; 4] = [0, 8, 0, 0];

fn servos() -> DeviceBus<3> {
    let mut bus = DeviceBus::new();
    for (id, model) in IDS.into_iter().zip([&XM430_W210, &XL430_W250, &XL330_M288]) {
        bus.push(Device::new(id, model)).expect("room for 3");
    }
    bus
}

fn packet(id: u8, inst: Instruction<'_>) -> Vec<u8> {
    let mut buf = [0u8; 256];
    let n = inst.emit(id, &mut buf).expect("a valid instruction");
    buf[..n].to_vec()
}

/// The reply chunks the servos put on the wire for `request`.
fn answers(servos: &mut DeviceBus<3>, request: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    servos.receive(request, &mut |r| out.push(r.bytes.to_vec()));
    out
}

/// `invariants::reply`'s layout for raw chunks: a count, then each chunk
/// as 0 (raw, whole), its length n (below 64) and its n bytes.
fn raw_reply(chunks: &[Vec<u8>]) -> Vec<u8> {
    assert!(chunks.len() < 8);
    let mut r = vec![chunks.len() as u8];
    for c in chunks {
        assert!(c.len() < 64);
        r.extend_from_slice(&[0, c.len() as u8]);
        r.extend_from_slice(c);
    }
    r
}

fn main() {
    let out = Seeds::from_args(env!("CARGO_MANIFEST_DIR"));
    let mut s = servos();
    let pos = addr::PRESENT_POSITION;
    let bulk: Vec<u8> = [(1u8, pos, 4u16), (2, addr::GOAL_POSITION, 4), (3, 0, 2)]
        .iter()
        .flat_map(|&(id, a, l)| {
            let (a, l) = (a.to_le_bytes(), l.to_le_bytes());
            [id, a[0], a[1], l[0], l[1]]
        })
        .collect();
    // The requests run_bus makes for the bus seed below, in its order.
    let requests = [
        packet(1, Instruction::Ping),
        packet(
            1,
            Instruction::Read {
                address: pos,
                length: 4,
            },
        ),
        packet(
            1,
            Instruction::Write {
                address: addr::GOAL_POSITION,
                data: &GOAL,
            },
        ),
        packet(
            BROADCAST_ID,
            Instruction::SyncRead {
                address: pos,
                length: 4,
                ids: &IDS,
            },
        ),
        packet(
            BROADCAST_ID,
            Instruction::FastSyncRead {
                address: pos,
                length: 4,
                ids: &IDS,
            },
        ),
        packet(BROADCAST_ID, Instruction::BulkRead { entries: &bulk }),
        packet(BROADCAST_ID, Instruction::FastBulkRead { entries: &bulk }),
        packet(BROADCAST_ID, Instruction::Ping),
    ];
    let replies: Vec<Vec<Vec<u8>>> = requests.iter().map(|p| answers(&mut s, p)).collect();

    // decoder: a chunk length byte, then the wire both ways.
    let wire: Vec<u8> = requests
        .iter()
        .zip(&replies)
        .flat_map(|(q, a)| [q.clone(), a.concat()].concat())
        .collect();
    out.write("decoder", "session", &[&[7][..], &wire].concat());

    // device: mode 0 (raw bytes), the requests as they come.
    out.write(
        "device",
        "requests",
        &[&[0][..], &requests.concat()].concat(),
    );

    // bus: 1 Mbaud, 500 us return delay, level 2, 1 ms margin, reads of up
    // to 16 bytes, always ready, 280 us idle polls; then each request
    // (op and arguments as run_bus reads them) with the servos' answer.
    let mut script = vec![1, 250, 2, 50, 16, 0xFF, 10];
    let p = pos.to_le_bytes();
    let g = addr::GOAL_POSITION.to_le_bytes();
    let sync: Vec<u8> = IDS.iter().flat_map(|&id| [id, p[0], p[1], 4]).collect();
    let entries = [&[1, p[0], p[1], 4][..], &[2, g[0], g[1], 4], &[3, 0, 0, 2]].concat();
    let ops: [Vec<u8>; 8] = [
        vec![0, 1],
        vec![2, 1, p[0], p[1], 4],
        [&[3, 1, g[0], g[1], 4][..], &GOAL].concat(),
        [&[4, 2][..], &sync].concat(),
        [&[4 | 8, 2][..], &sync].concat(),
        [&[6, 2][..], &entries].concat(),
        [&[6 | 8, 2][..], &entries].concat(),
        vec![7 | 3 << 3],
    ];
    for (op, answer) in ops.iter().zip(&replies) {
        script.extend_from_slice(op);
        script.extend(raw_reply(answer));
    }
    let run = run_bus(&script);
    // 1 + 1 + 1 + 3 + 3 + 3 + 3 + 3 found by the scan.
    assert_eq!(run.answered, 18, "{run:?}");
    out.write("bus", "session", &script);

    // bus, replies built by run_bus: a PING answered by a status packet
    // (piece kind 1, of the ID asked, 3 parameters), a FAST_SYNC_READ by a
    // fast reply (kind 3, no slot skipped, 4 data bytes per slot), then
    // the same with one bit flipped (bit 6: at byte 20, bit 3).
    let mut script = vec![1, 250, 2, 50, 16, 0xFF, 10];
    script.extend_from_slice(&[0, 1, 1, 1, 0, 0x06, 0x04, 0x2A]);
    for flip in [false, true] {
        script.extend_from_slice(&[4 | 8, 2]);
        script.extend_from_slice(&sync);
        script.extend_from_slice(&[1, if flip { 3 | 0x40 } else { 3 }, 0]);
        for v in [1000u32, 2000, 3000] {
            script.extend_from_slice(&v.to_le_bytes());
        }
        if flip {
            script.extend_from_slice(&[20, 3]);
        }
    }
    let run = run_bus(&script);
    assert!((5..=6).contains(&run.answered), "{run:?}");
    out.write("bus", "built", &script);
}
