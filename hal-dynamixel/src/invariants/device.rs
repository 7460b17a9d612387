//! The Device target, [`run_device`], and [`check_device`].

use crate::packet::BROADCAST_ID;

/// Every read-write item of `d`'s table holds a value in its range: no
/// value from the wire got in unchecked.
pub fn check_device(d: &crate::Device) {
    let table = d.table();
    for item in d.model().items {
        if item.access == crate::table::Access::RW {
            let v = table.item_value(item);
            assert!(
                (item.min..=item.max).contains(&v),
                "{} = {v}, outside {}..={} (device {})",
                item.name,
                item.min,
                item.max,
                d.id()
            );
        }
    }
}

/// A device's reply: one whole status packet, or a fast reply's header (a
/// fast reply's later slots come alone).
fn check_device_reply(bytes: &[u8]) {
    let header = bytes.starts_with(&crate::packet::HEADER);
    if header && bytes.get(4) == Some(&BROADCAST_ID) {
        assert!(
            crate::status::FastReplyReader::new(bytes).is_some(),
            "a broadcast reply that is no fast reply: {bytes:?}"
        );
        return;
    }
    if header {
        let mut copy = [0u8; 2048];
        let Some(buf) = copy.get_mut(..bytes.len()) else {
            panic!("a {}-byte reply", bytes.len());
        };
        buf.copy_from_slice(bytes);
        let back = crate::packet::decode_in_place(buf);
        assert!(
            back.is_ok_and(|(f, len, _)| len == bytes.len()
                && f.instruction == crate::packet::code::STATUS
                && !f.params.is_empty()),
            "a reply that is no single status packet: {bytes:?}"
        );
    } else {
        // A slot: error byte, ID, data, CRC.
        assert!(bytes.len() >= 4, "a {}-byte fast-reply slot", bytes.len());
    }
}

/// The Device and a DeviceBus of three models on arbitrary input. Byte 0
/// picks raw bytes, or records (ID, instruction, n, n parameter bytes) sent
/// as packets with valid CRCs so that any instruction reaches the
/// handlers. Every reply is a whole status packet or fast-reply piece, and
/// every device's writable items stay in range ([`check_device`]).
pub fn run_device(data: &[u8]) -> u32 {
    use crate::packet::PacketWriter;
    use crate::table::{XL330_M288, XL430_W250, XM430_W210};
    use crate::{Device, DeviceBus};

    let Some((&mode, rest)) = data.split_first() else {
        return 0;
    };
    let mut one = Device::new(1, &XM430_W210);
    let mut bus = DeviceBus::<3>::new();
    for (id, model) in [(1, &XM430_W210), (2, &XL430_W250), (3, &XL330_M288)] {
        assert!(bus.push(Device::new(id, model)).is_ok(), "room for three");
    }
    let mut replies = 0u32;
    let mut feed = |bytes: &[u8]| {
        one.receive(bytes, &mut |b| {
            check_device_reply(b);
            replies += 1;
        });
        bus.receive(bytes, &mut |r| {
            check_device_reply(r.bytes);
            replies += 1;
        });
        check_device(&one);
        for d in bus.devices() {
            check_device(d);
        }
    };
    if mode & 1 == 0 {
        feed(rest);
    } else {
        let mut r = rest;
        while let [id, inst, n, tail @ ..] = r {
            let n = usize::from(*n).min(tail.len());
            let (params, next) = tail.split_at(n);
            r = next;
            let mut buf = [0u8; 512];
            let Ok(mut w) = PacketWriter::new(&mut buf, *id, *inst) else {
                continue;
            };
            w.extend(params);
            let Ok(len) = w.finish() else { continue };
            feed(&buf[..len]);
        }
    }
    replies
}
