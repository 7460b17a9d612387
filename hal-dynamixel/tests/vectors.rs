//! Every vector of docs/protocol.md, byte-exact in both directions.

use hal_dynamixel::decoder::Decoder;
use hal_dynamixel::instruction::{BulkReadEntries, Instruction, SyncWriteRecords, CLEAR_MAGIC};
use hal_dynamixel::packet::{self, code, Packet};
use hal_dynamixel::status::{self, Status};
use hal_dynamixel::table::XM430_W210;
use hal_dynamixel::{Device, ErrorByte, Frame};

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn decode_one(bytes: &[u8]) -> (u8, u8, Vec<u8>) {
    // Byte by byte, to exercise the streaming path too.
    let mut d = Decoder::<1024>::new();
    let mut out = Vec::new();
    for &b in bytes {
        d.feed(&[b], |r| {
            let f = r.unwrap();
            out.push((f.id, f.instruction, f.params.to_vec()));
        });
    }
    assert_eq!(out.len(), 1);
    out.pop().unwrap()
}

fn check_inst(vector: &str, id: u8, inst: Instruction<'_>) {
    let want = hex(vector);
    let mut buf = [0u8; 256];
    let n = inst.emit(id, &mut buf).unwrap();
    assert_eq!(&buf[..n], &want[..], "encode {inst:?}");
    let (rid, code, params) = decode_one(&want);
    assert_eq!(rid, id);
    let parsed = Instruction::parse(code, &params).unwrap();
    assert_eq!(parsed, inst, "decode");
    let p = Packet::new_checked(&want[..]).unwrap();
    assert_eq!(p.total_len(), want.len());
    assert_eq!(p.id(), id);
}

fn check_status(vector: &str, id: u8, err: u8, params: &[u8]) {
    let want = hex(vector);
    let s = Status {
        id,
        error: ErrorByte(err),
        params,
    };
    let mut buf = [0u8; 256];
    let n = s.emit(&mut buf).unwrap();
    assert_eq!(&buf[..n], &want[..]);
    let (rid, c, p) = decode_one(&want);
    let f = Frame {
        id: rid,
        instruction: c,
        params: &p,
    };
    assert_eq!(Status::from_frame(&f).unwrap(), s);
}

#[test]
fn crc_check_value() {
    assert_eq!(packet::crc16(b"123456789"), 0xFEE8);
}

#[test]
fn ping_and_reply() {
    check_inst("FF FF FD 00 01 03 00 01 19 4E", 1, Instruction::Ping);
    check_status(
        "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D",
        1,
        0,
        &[0x06, 0x04, 0x26],
    );
    check_inst("FF FF FD 00 FE 03 00 01 31 42", 0xFE, Instruction::Ping);
}

#[test]
fn read_write() {
    check_inst(
        "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15",
        1,
        Instruction::Read {
            address: 132,
            length: 4,
        },
    );
    check_status(
        "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0",
        1,
        0,
        &166u32.to_le_bytes(),
    );
    check_inst(
        "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89",
        1,
        Instruction::Write {
            address: 116,
            data: &512u32.to_le_bytes(),
        },
    );
    check_status("FF FF FD 00 01 04 00 55 00 A1 0C", 1, 0, &[]);
}

#[test]
fn control_instructions() {
    check_inst("FF FF FD 00 01 03 00 08 2F 4E", 1, Instruction::Reboot);
    check_inst("FF FF FD 00 01 03 00 05 02 CE", 1, Instruction::Action);
    check_inst(
        "FF FF FD 00 01 04 00 06 01 A1 E6",
        1,
        Instruction::FactoryReset { option: 1 },
    );
    check_inst(
        "FF FF FD 00 01 08 00 10 01 44 58 4C 22 B1 DC",
        1,
        Instruction::Clear {
            option: 1,
            data: &CLEAR_MAGIC,
        },
    );
}

#[test]
fn sync_and_bulk() {
    check_inst(
        "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA",
        0xFE,
        Instruction::SyncRead {
            address: 132,
            length: 4,
            ids: &[1, 2],
        },
    );
    let data = [1, 0x96, 0, 0, 0, 2, 0xAA, 0, 0, 0];
    check_inst(
        "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87",
        0xFE,
        Instruction::SyncWrite {
            address: 116,
            length: 4,
            data: &data,
        },
    );
    let recs: Vec<_> = SyncWriteRecords::new(&data, 4).collect();
    assert_eq!(recs, vec![(1, &data[1..5]), (2, &data[6..10])]);
    let entries = [1, 0x90, 0, 2, 0, 2, 0x92, 0, 1, 0];
    check_inst(
        "FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00 1A 05",
        0xFE,
        Instruction::BulkRead { entries: &entries },
    );
    let e: Vec<_> = BulkReadEntries::new(&entries)
        .map(|e| (e.id, e.address, e.length))
        .collect();
    assert_eq!(e, vec![(1, 144, 2), (2, 146, 1)]);
    check_inst(
        "FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2",
        0xFE,
        Instruction::FastSyncRead {
            address: 132,
            length: 4,
            ids: &[3, 7, 4],
        },
    );
}

const FAST_REPLY: &str =
    "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E";

#[test]
fn fast_sync_read_reply_encode() {
    let want = hex(FAST_REPLY);
    let mut buf = [0u8; 64];
    let (mut w, head) = status::FastReplyWriter::start(3, 12).unwrap();
    buf[..8].copy_from_slice(&head);
    let mut pos = 8;
    let mut fields = Vec::new();
    for (id, v) in [(3u8, 166u32), (7, 2079), (4, 1023)] {
        let n = w
            .slot(ErrorByte(0), id, &v.to_le_bytes(), &mut buf[pos..])
            .unwrap();
        fields.push(u16::from_le_bytes([buf[pos + n - 2], buf[pos + n - 1]]));
        pos += n;
        // The running CRC covers everything written, CRC fields included.
        assert_eq!(w.crc(), packet::crc16(&buf[..pos]));
    }
    assert_eq!(&buf[..pos], &want[..]);
    // Each slot's CRC field is the running CRC of the packet before it
    // (84 08, 16 CA, and D1 9E, the packet CRC).
    assert_eq!(fields, [0x0884, 0xCA16, 0x9ED1]);
    for (i, end) in [16usize, 24, 32].into_iter().enumerate() {
        assert_eq!(packet::crc16(&want[..end - 2]), fields[i]);
    }
}

#[test]
fn fast_sync_read_reply_decode() {
    let want = hex(FAST_REPLY);
    // A plain decoder accepts it as one status packet from 0xFE, unstuffed.
    let (id, c, params) = decode_one(&want);
    assert_eq!((id, c), (0xFE, code::STATUS));
    assert_eq!(params.len(), 22); // last slot CRC is the packet CRC
    let mut slots = Vec::new();
    let n = status::parse_fast_reply(
        &want,
        |_| Some(4),
        |s| {
            slots.push((
                s.id,
                u32::from_le_bytes(s.data.try_into().unwrap()),
                s.crc_ok,
                s.error,
            ))
        },
    );
    assert_eq!(n, 3);
    assert_eq!(
        slots,
        vec![
            (3, 166, true, ErrorByte(0)),
            (7, 2079, true, ErrorByte(0)),
            (4, 1023, true, ErrorByte(0))
        ]
    );
    // A damaged middle slot fails alone.
    let mut bad = want.clone();
    bad[19] ^= 1;
    let mut oks = Vec::new();
    status::parse_fast_reply(&bad, |_| Some(4), |s| oks.push(s.crc_ok));
    assert_eq!(oks, vec![true, false, true]);
}

#[test]
fn stuffed_write() {
    let v = "FF FF FD 00 01 0A 00 03 74 00 FF FF FD FD 00 21 E7";
    check_inst(
        v,
        1,
        Instruction::Write {
            address: 116,
            data: &[0xFF, 0xFF, 0xFD, 0x00],
        },
    );
    let p = Packet::new_checked(hex(v)).unwrap();
    assert_eq!(p.params_raw(), &[0x74, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x00]);
}

#[test]
fn stuffing_after_three_ff() {
    // Velocity -1 then a byte 0xFD: FF FF FF FF FD -> the last FF FF FD
    // must be followed by a stuffing FD.
    let data = [0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0x01];
    let mut buf = [0u8; 64];
    let n = Instruction::Write {
        address: 128,
        data: &data,
    }
    .emit(1, &mut buf)
    .unwrap();
    assert_eq!(
        &buf[8..n - 2],
        &[0x80, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0xFD, 0x01]
    );
    let (_, c, params) = decode_one(&buf[..n]);
    assert_eq!(
        Instruction::parse(c, &params).unwrap(),
        Instruction::Write {
            address: 128,
            data: &data
        }
    );
    let mut out = [0u8; 16];
    let k = packet::stuff(&[0xFF, 0xFF, 0xFF, 0xFD], &mut out).unwrap();
    assert_eq!(&out[..k], &[0xFF, 0xFF, 0xFF, 0xFD, 0xFD]);
    let mut back = out;
    let u = packet::unstuff_in_place(&mut back[..k]);
    assert_eq!((u.len, u.unstuffed_runs), (4, 0));
    assert_eq!(&back[..4], &[0xFF, 0xFF, 0xFF, 0xFD]);
    // FD after stuffing: FF FF FD FD -> FF FF FD FD FD.
    let k = packet::stuff(&[0xFF, 0xFF, 0xFD, 0xFD], &mut out).unwrap();
    assert_eq!(&out[..k], &[0xFF, 0xFF, 0xFD, 0xFD, 0xFD]);
}

#[test]
fn control_table_backup_restore_crc() {
    // The e-manual's restore example has a CRC typo; the real CRC is 9E F5.
    let mut buf = [0u8; 32];
    let n = Instruction::ControlTableBackup { option: 2 }
        .emit(1, &mut buf)
        .unwrap();
    assert_eq!(&buf[n - 2..n], &[0x9E, 0xF5]);
}

#[test]
fn decoder_resyncs_after_garbage_and_crc_error() {
    let mut stream = hex("00 FF 12 FF FF FD");
    let mut bad = hex("FF FF FD 00 01 03 00 01 19 4F");
    stream.append(&mut bad);
    stream.extend(hex("FF FF FD 00 01 03 00 01 19 4E"));
    stream.extend(hex("FF FF"));
    let mut d = Decoder::<64>::new();
    let mut got = Vec::new();
    for chunk in stream.chunks(3) {
        d.feed(chunk, |r| got.push(r.map(|f| (f.id, f.instruction))));
    }
    assert_eq!(
        got,
        vec![Err(hal_dynamixel::DecodeError::Crc { id: 1 }), Ok((1, 1))]
    );
    assert_eq!(d.buffered(), 2);
}

fn device_replies(dev: &mut hal_dynamixel::Device, req: &str) -> Vec<u8> {
    let mut out = Vec::new();
    for &b in &hex(req) {
        dev.receive(&[b], &mut |r| out.extend_from_slice(r));
    }
    out
}

#[test]
fn device_answers_the_vectors() {
    use hal_dynamixel::table::XM430_W210;
    let mut dev = hal_dynamixel::Device::new(1, &XM430_W210);
    dev.set_present_position(166);
    assert_eq!(
        device_replies(&mut dev, "FF FF FD 00 01 03 00 01 19 4E"),
        hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    );
    assert_eq!(
        device_replies(&mut dev, "FF FF FD 00 FE 03 00 01 31 42"),
        hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    );
    assert_eq!(
        device_replies(&mut dev, "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
        hex("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0")
    );
    assert_eq!(
        device_replies(&mut dev, "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
        hex("FF FF FD 00 01 04 00 55 00 A1 0C")
    );
    assert_eq!(dev.goal_position(), 512);
    // Status Return Level 0: READ unanswered, PING still answered.
    dev.table_mut().set_item_at(68, 0);
    assert!(device_replies(&mut dev, "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15").is_empty());
    assert!(!device_replies(&mut dev, "FF FF FD 00 01 03 00 01 19 4E").is_empty());
}

#[test]
fn device_bus_builds_the_fast_reply_vector() {
    use hal_dynamixel::table::XM430_W210;
    let mut bus = hal_dynamixel::DeviceBus::<3>::new();
    for (id, p) in [(4u8, 1023), (3, 166), (7, 2079)] {
        let mut d = hal_dynamixel::Device::new(id, &XM430_W210);
        d.set_present_position(p);
        bus.push(d).unwrap();
    }
    let mut out = Vec::new();
    let mut chunks = Vec::new();
    bus.receive(
        &hex("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2"),
        &mut |r| {
            out.extend_from_slice(r.bytes);
            chunks.push((r.id, r.bytes.len()));
        },
    );
    assert_eq!(out, hex(FAST_REPLY));
    // First device sends the header with its slot, then one slot each.
    assert_eq!(chunks, vec![(3, 16), (7, 8), (4, 8)]);
    // Sync read: one status per device in list order.
    let mut ids = Vec::new();
    bus.receive(
        &hex("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
        &mut |r| ids.push(r.id),
    );
    assert!(ids.is_empty(), "IDs 1 and 2 are not on this bus");
    let mut w = [0u8; 32];
    let n = Instruction::SyncRead {
        address: 132,
        length: 4,
        ids: &[7, 4, 3],
    }
    .emit(0xFE, &mut w)
    .unwrap();
    bus.receive(&w[..n], &mut |r| ids.push(r.id));
    assert_eq!(ids, vec![7, 4, 3]);
}

#[test]
fn lone_devices_listening_to_the_wire_build_the_fast_reply() {
    use hal_dynamixel::table::XM430_W210;
    // Three separate devices on one wire: everyone hears every byte.
    let mut devs: Vec<_> = [(3u8, 166), (7, 2079), (4, 1023)]
        .iter()
        .map(|&(id, p)| {
            let mut d = hal_dynamixel::Device::new(id, &XM430_W210);
            d.set_present_position(p);
            d
        })
        .collect();
    for chunk in [1usize, 3, 64] {
        let mut wire = hex("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2");
        let mut pos = 0;
        let mut reply = Vec::new();
        // Deliver wire bytes in chunks until nobody has anything to add.
        while pos < wire.len() {
            let end = (pos + chunk).min(wire.len());
            let piece = wire[pos..end].to_vec();
            pos = end;
            let mut out = Vec::new();
            for d in devs.iter_mut() {
                d.receive(&piece, &mut |b| out.push(b.to_vec()));
            }
            for o in out {
                reply.extend_from_slice(&o);
                wire.extend_from_slice(&o);
            }
        }
        assert_eq!(reply, hex(FAST_REPLY), "chunk {chunk}");
        assert!(devs.iter().all(|d| !d.fast_wait_pending()));
    }
    // An instruction instead of the expected reply ends the wait and is served.
    let mut d = hal_dynamixel::Device::new(7, &XM430_W210);
    let mut out = Vec::new();
    d.receive(
        &hex("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2"),
        &mut |b| out.push(b.to_vec()),
    );
    assert!(d.fast_wait_pending() && out.is_empty());
    let ping = hex("FF FF FD 00 FE 03 00 01 31 42");
    d.receive(&ping, &mut |b| out.push(b.to_vec()));
    assert!(!d.fast_wait_pending());
    assert_eq!(out.len(), 1);
}

#[test]
fn unstuffing_follows_the_e_manuals_order_of_reception() {
    // Stuffed runs lose their FD; an unstuffed run is kept and counted.
    let cases: [(&str, &str, u16); 6] = [
        ("FF FF FD FD 01", "FF FF FD 01", 0),
        ("FF FF FD FD FD", "FF FF FD FD", 0),
        ("14 00 FF FF FD FF", "14 00 FF FF FD FF", 1),
        ("FF FF FD", "FF FF FD", 1),
        ("FF FF FD 00 FF FF FD FD", "FF FF FD 00 FF FF FD", 1),
        ("FF FF FF FD FD 7F", "FF FF FF FD 7F", 0),
    ];
    for (wire, want, runs) in cases {
        let mut b = hex(wire);
        let u = packet::unstuff_in_place(&mut b);
        assert_eq!(&b[..u.len], &hex(want)[..], "{wire}");
        assert_eq!(u.unstuffed_runs, runs, "{wire}");
    }
}

/// What the official SDK's `write4ByteTxRx(port, 4, 20, (-131073) & 0xFFFFFFFF)`
/// puts on the wire: its `addStuffing` result never reaches `txPacket`, so
/// `FF FF FD` goes out unstuffed with the unstuffed LEN and CRC.
const SDK_UNSTUFFED_WRITE: &str = "FF FF FD 00 04 09 00 03 14 00 FF FF FD FF EC 65";

#[test]
fn a_device_executes_an_unstuffed_write_as_the_e_manual_reads_it_and_counts_it() {
    let mut d = Device::new(4, &XM430_W210);
    let mut replies = Vec::new();
    for b in hex(SDK_UNSTUFFED_WRITE) {
        d.receive(&[b], &mut |r: &[u8]| replies.push(r.to_vec()));
    }
    let mut ok = [0u8; 16];
    let n = Status {
        id: 4,
        error: ErrorByte(0),
        params: &[],
    }
    .emit(&mut ok)
    .unwrap();
    assert_eq!(replies, vec![ok[..n].to_vec()]);
    // Homing Offset (20) holds the value the SDK meant.
    assert_eq!(d.table().value_at(20), -131_073);
    let s = d.rx_stats();
    assert_eq!((s.packets, s.unstuffed_packets, s.crc_errors), (1, 1, 0));
    // The correctly stuffed packet of the same write is not counted.
    let mut buf = [0u8; 32];
    let n = Instruction::Write {
        address: 20,
        data: &(-131_073i32).to_le_bytes(),
    }
    .emit(4, &mut buf)
    .unwrap();
    assert_eq!(
        &buf[..15],
        &hex("FF FF FD 00 04 0A 00 03 14 00 FF FF FD FD FF")[..]
    );
    d.receive(&buf[..n], &mut |_: &[u8]| {});
    assert_eq!(d.rx_stats().unstuffed_packets, 1);
    assert_eq!(d.rx_stats().packets, 2);
    assert_eq!(d.table().value_at(20), -131_073);
}
