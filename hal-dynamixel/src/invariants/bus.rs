//! The Bus target, [`run_bus`], and its checks.

use arbitrary::{Result, Unstructured};

use super::script::{reply, ScriptedBus, ScriptedClock, ScriptedPort, Time, REPLY_MAX};
use crate::bus::{Bus, BusConfig, PingInfo, SlotResult};
use crate::decoder::Decoder;
use crate::error::{BusError, ErrorByte};
use crate::instruction::BulkReadEntry;
use crate::packet::{BROADCAST_ID, MAX_ID};
use crate::status::Status;

/// Whether `reply`, decoded as the Bus decodes it, holds a status packet
/// from `id` for which `ok(error byte, parameters)` holds.
pub fn has_status(reply: &[u8], id: u8, mut ok: impl FnMut(ErrorByte, &[u8]) -> bool) -> bool {
    let mut d = Decoder::<1024>::new();
    let mut found = false;
    d.feed(reply, |r| {
        if let Ok(f) = r {
            if let Ok(s) = Status::from_frame(&f) {
                found |= s.id == id && ok(s.error, s.params);
            }
        }
    });
    found
}

/// Whether `reply` holds a fast-reply slot of `id` with `data` and no
/// error number, whose alert bit is `alert` where given (CRCs are the
/// Bus's to check).
fn has_fast_slot(reply: &[u8], id: u8, data: &[u8], alert: Option<bool>) -> bool {
    reply.windows(data.len() + 2).any(|w| {
        let e = ErrorByte(w[0]);
        w[1] == id && &w[2..] == data && e.error().is_none() && alert.is_none_or(|a| e.alert() == a)
    })
}

/// An error one reply (or a slot) may end in, the ID asked being `id`.
fn reply_error(e: BusError, id: u8) -> bool {
    match e {
        BusError::Timeout | BusError::Decode(_) | BusError::WrongLength => true,
        BusError::Status { id: from, .. } => from == id,
        _ => false,
    }
}

/// What [`run_bus`] did, for tests that want the script to have reached
/// somewhere.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusRun {
    /// Requests made.
    pub requests: u32,
    /// Answers taken: PINGs, READs and WRITEs that succeeded, sync and
    /// bulk slots filled, servos a scan found.
    pub answered: u32,
}

/// The Bus target: see the module documentation.
pub fn run_bus(data: &[u8]) -> BusRun {
    let mut u = Unstructured::new(data);
    let run = bus_script(&mut u);
    // Integers past the end read as zero and byte runs are cut to what is
    // left, so no script runs out.
    run.unwrap_or_else(|e| panic!("a script that ran out: {e}"))
}

fn bus_script(u: &mut Unstructured<'_>) -> Result<BusRun> {
    let time = Time::new(0);
    let bauds = [57_600, 1_000_000, 4_000_000];
    let cfg = BusConfig {
        baud: bauds[usize::from(u.arbitrary::<u8>()?) % bauds.len()],
        return_delay_us: 2 * u32::from(u.arbitrary::<u8>()?),
        status_return_level: u.arbitrary::<u8>()? % 3,
        margin_us: 20 * u32::from(u.arbitrary::<u8>()?),
    };
    let (chunk, ready, idle): (u8, u8, u8) = (u.arbitrary()?, u.arbitrary()?, u.arbitrary()?);
    let port = ScriptedPort::new(
        &time,
        usize::from(chunk % 64),
        ready,
        200 + 8 * u64::from(idle),
    );
    let mut bus: ScriptedBus = Bus::new(port, ScriptedClock(&time), cfg);
    let mut buf = [0u8; REPLY_MAX];
    let mut run = BusRun::default();
    while !u.is_empty() {
        let op: u8 = u.arbitrary()?;
        let level = bus.config().status_return_level;
        run.requests += 1;
        run.answered += match op % 8 {
            0 | 1 => {
                let id = u.arbitrary()?;
                let r = reply(u, &[id], |_| 3, &mut buf)?;
                bus.port_mut().answer(r);
                check_ping(&mut bus, id, r)
            }
            2 | 3 => {
                let (id, address): (u8, u16) = (u.arbitrary()?, u.arbitrary()?);
                let n = usize::from(u.arbitrary::<u8>()? % 40);
                // A WRITE's data (fewer bytes at the end), then the reply (a
                // READ's has n bytes).
                let data = if op % 8 == 3 {
                    u.bytes(n.min(u.len()))?
                } else {
                    &[]
                };
                let r = reply(u, &[id], |_| n, &mut buf)?;
                bus.port_mut().answer(r);
                if op % 8 == 2 {
                    check_read(&mut bus, id, address, n, r)
                } else {
                    let result = bus.write_raw(id, address, data);
                    let answers = id != BROADCAST_ID && level >= 2;
                    assert!(
                        match result {
                            Ok(()) => !answers || has_status(r, id, |e, _| e.error().is_none()),
                            Err(BusError::InvalidArgument) => !crate::packet::valid_id(id),
                            Err(e) => answers && reply_error(e, id),
                        },
                        "WRITE to {id}: {result:?}"
                    );
                    u32::from(result.is_ok() && answers)
                }
            }
            4..=6 => {
                let count = 1 + usize::from(u.arbitrary::<u8>()? % 8);
                let mut entries = [BulkReadEntry {
                    id: 0,
                    address: 0,
                    length: 0,
                }; 8];
                for e in &mut entries[..count] {
                    *e = BulkReadEntry {
                        id: u.arbitrary()?,
                        address: u.arbitrary()?,
                        length: u16::from(u.arbitrary::<u8>()? % 12),
                    };
                }
                let entries = &entries[..count];
                let mut ids = [0u8; 8];
                for (id, e) in ids.iter_mut().zip(entries) {
                    *id = e.id;
                }
                let how = ReadMany::from(op);
                let len_of = |i: usize| usize::from(how.length(entries, i));
                let r = reply(u, &ids[..count], len_of, &mut buf)?;
                bus.port_mut().answer(r);
                check_read_many(&mut bus, how, entries, r)
            }
            _ => {
                let r = reply(u, &[], |_| 3, &mut buf)?;
                bus.port_mut().answer(r);
                check_scan(&mut bus, usize::from(op >> 3) % 8, r)
            }
        };
        let port = bus.port();
        assert!(port.read <= port.len, "read past the reply");
    }
    Ok(run)
}

fn check_ping(bus: &mut ScriptedBus, id: u8, r: &[u8]) -> u32 {
    let result = bus.ping(id);
    let ok = match result {
        Ok(info) => {
            let alert = bus.alert(id);
            info.id == id
                && has_status(r, id, |e, p| {
                    e.error().is_none() && e.alert() == alert && p == ping_params(&info)
                })
        }
        Err(BusError::InvalidArgument) => id == BROADCAST_ID || !crate::packet::valid_id(id),
        Err(e) => reply_error(e, id),
    };
    assert!(ok, "PING {id}: {result:?}");
    u32::from(result.is_ok())
}

fn ping_params(info: &PingInfo) -> [u8; 3] {
    let m = info.model_number.to_le_bytes();
    [m[0], m[1], info.firmware]
}

fn check_read(bus: &mut ScriptedBus, id: u8, address: u16, n: usize, r: &[u8]) -> u32 {
    let mut out = [0u8; 40];
    let out = &mut out[..n];
    let result = bus.read_raw(id, address, out);
    let level = bus.config().status_return_level;
    let ok = match result {
        Ok(()) => {
            let alert = bus.alert(id);
            has_status(r, id, |e, p| {
                e.error().is_none() && e.alert() == alert && p == &out[..]
            })
        }
        Err(BusError::InvalidArgument) => id == BROADCAST_ID || !crate::packet::valid_id(id),
        Err(BusError::ReplyDisabled) => level < 1,
        Err(e) => reply_error(e, id),
    };
    assert!(ok, "READ {n} bytes from {id}: {result:?}");
    u32::from(result.is_ok())
}

/// Which of the four read-many instructions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ReadMany {
    Sync { fast: bool },
    Bulk { fast: bool },
}

impl ReadMany {
    fn from(op: u8) -> Self {
        let fast = op & 8 != 0;
        match op % 8 {
            4 | 5 => ReadMany::Sync { fast },
            _ => ReadMany::Bulk { fast },
        }
    }

    /// Bytes asked of entry `i` (a sync read asks the first one's length
    /// of every ID, at least 1).
    fn length(self, entries: &[BulkReadEntry], i: usize) -> u16 {
        match self {
            ReadMany::Sync { .. } => entries[0].length.max(1),
            ReadMany::Bulk { .. } => entries.get(i).map_or(0, |e| e.length),
        }
    }

    fn fast(self) -> bool {
        matches!(
            self,
            ReadMany::Sync { fast: true } | ReadMany::Bulk { fast: true }
        )
    }
}

fn check_read_many(
    bus: &mut ScriptedBus,
    how: ReadMany,
    entries: &[BulkReadEntry],
    r: &[u8],
) -> u32 {
    let mut data = [0u8; 8 * 12];
    let mut results: [SlotResult; 8] = [Err(BusError::Timeout); 8];
    let n = entries.len();
    let mut ids = [0u8; 8];
    for (id, e) in ids.iter_mut().zip(entries) {
        *id = e.id;
    }
    let (ids, results) = (&ids[..n], &mut results[..n]);
    let length = how.length(entries, 0);
    let result = match how {
        ReadMany::Sync { fast: false } => {
            bus.sync_read_raw(entries[0].address, length, ids, &mut data, results)
        }
        ReadMany::Sync { fast: true } => {
            bus.fast_sync_read_raw(entries[0].address, length, ids, &mut data, results)
        }
        ReadMany::Bulk { fast: false } => bus.bulk_read_raw(entries, &mut data, results),
        ReadMany::Bulk { fast: true } => bus.fast_bulk_read_raw(entries, &mut data, results),
    };
    let level = bus.config().status_return_level;
    let answered = match result {
        Ok(count) => count,
        Err(BusError::ReplyDisabled) => {
            assert!(level < 1, "{how:?}: ReplyDisabled at level {level}");
            return 0;
        }
        Err(BusError::InvalidArgument) => {
            // Only bad IDs or, in a bulk read, a zero length. (A repeated ID
            // is for the servos to refuse, not the Bus.)
            let bad = ids
                .iter()
                .any(|&id| !crate::packet::valid_id(id) || id == BROADCAST_ID)
                || entries.iter().any(|e| e.length == 0);
            assert!(bad, "{how:?} {entries:?}: InvalidArgument");
            return 0;
        }
        Err(e) => panic!("{how:?} {entries:?}: {e:?}"),
    };
    let mut off = 0;
    let mut ok = 0;
    for (i, slot) in results.iter().enumerate() {
        let id = ids[i];
        let len = usize::from(how.length(entries, i));
        let got = &data[off..off + len];
        off += len;
        match slot {
            Ok(()) => {
                ok += 1;
                // An ID listed twice keeps the alert of its later slot.
                let once = ids.iter().filter(|&&x| x == id).count() == 1;
                let alert = once.then(|| bus.alert(id));
                let carried = if how.fast() {
                    has_fast_slot(r, id, got, alert)
                } else {
                    has_status(r, id, |e, p| {
                        e.error().is_none() && alert.is_none_or(|a| e.alert() == a) && p == got
                    })
                };
                assert!(
                    carried,
                    "{how:?} slot {i} (ID {id}): {got:?} not in the reply"
                );
            }
            Err(e) => assert!(reply_error(*e, id), "{how:?} slot {i} (ID {id}): {e:?}"),
        }
    }
    assert_eq!(answered, ok, "{how:?}: {answered} answered, {ok} slots Ok");
    ok as u32
}

fn check_scan(bus: &mut ScriptedBus, room: usize, r: &[u8]) -> u32 {
    let mut found = [PingInfo::default(); 8];
    let result = bus.scan(&mut found[..room]);
    let Ok(count) = result else {
        panic!("scan: {result:?}");
    };
    assert!(count <= room, "scan: {count} answers in {room} places");
    for info in &found[..count] {
        assert!(
            info.id <= MAX_ID && has_status(r, info.id, |_, p| p == ping_params(info)),
            "scan found {info:?}, not in the reply"
        );
    }
    count as u32
}
