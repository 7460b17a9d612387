//! What the controller-side [`Bus`], the streaming decoder and the
//! [`Device`](crate::Device) guarantee on any input, written once for the
//! fuzz targets (`crates/fuzz-dynamixel`: `bus`, `decoder`, `device`) and
//! the property tests (`tests/props.rs`). Feature `invariants`; never in a
//! board image. [`run_decoder`] and [`run_device`] say theirs.
//!
//! [`run_bus`] reads a script from arbitrary bytes (missing bytes read as
//! zero): a bus configuration, then requests (PING, READ, WRITE, SYNC_READ,
//! FAST_SYNC_READ, BULK_READ, FAST_BULK_READ, broadcast PING), each
//! answered by a [`ScriptedPort`] with raw bytes or with status packets
//! and fast replies built from the script (valid CRCs, any IDs, error
//! bytes and lengths, noise and truncation around them). It panics when
//! the Bus
//!
//! - panics, or does not return (the port runs dry; time moves while it
//!   waits, so every deadline comes);
//! - fails a call with an error the call cannot have (a request's own
//!   errors are argument errors and `ReplyDisabled`; each reply's are
//!   `Timeout`, `Decode`, `WrongLength` and `Status` naming the ID asked);
//! - returns a value the reply did not carry: a PING's model and firmware,
//!   READ data and each sync or bulk slot's data come from a packet (or
//!   fast-reply slot) of the ID asked, with the length asked and no error
//!   number, whose alert bit is the one the Bus reports for that ID; a
//!   scan's answers are PING replies of IDs in 0..=252;
//! - counts answers that are not its `Ok` slots.

use core::cell::Cell;

use crate::bus::{Bus, BusConfig, PingInfo, SlotResult};
use crate::clock::Clock;
use crate::decoder::Decoder;
use crate::error::{BusError, ErrorByte};
use crate::instruction::BulkReadEntry;
use crate::packet::{BROADCAST_ID, MAX_ID};
use crate::status::{FastReplyWriter, Status};

/// Arbitrary bytes read as a script; past the end every read is zero.
#[derive(Clone, Debug)]
pub struct Script<'a> {
    data: &'a [u8],
}

impl<'a> Script<'a> {
    /// A script over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Script { data }
    }

    /// Whether every byte was read.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The next byte (0 past the end).
    pub fn u8(&mut self) -> u8 {
        let (&b, rest) = self.data.split_first().unwrap_or((&0, &[]));
        self.data = rest;
        b
    }

    /// The next two bytes, little-endian.
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }

    /// Up to `n` bytes (fewer at the end).
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let (head, rest) = self.data.split_at(n.min(self.data.len()));
        self.data = rest;
        head
    }
}

/// Time shared by a [`ScriptedPort`] and its [`ScriptedClock`], in us.
pub type Time = Cell<u64>;

/// A clock that moves 1 us per reading; the port moves it further while
/// the Bus waits.
#[derive(Debug, Clone, Copy)]
pub struct ScriptedClock<'t>(pub &'t Time);

impl Clock for ScriptedClock<'_> {
    fn now_us(&self) -> u64 {
        let t = self.0.get() + 1;
        self.0.set(t);
        t
    }
}

/// A transport that answers every write with the bytes it was given,
/// in reads of at most `chunk` bytes, ready or not as `ready` (one bit per
/// poll, rotating) says. A poll that finds nothing ready moves time on by
/// `idle_us`, so a Bus waiting for more always reaches its deadline.
#[derive(Debug)]
pub struct ScriptedPort<'t> {
    reply: [u8; REPLY_MAX],
    len: usize,
    /// Bytes of the reply read so far.
    pub read: usize,
    chunk: usize,
    ready: u8,
    idle_us: u64,
    time: &'t Time,
}

impl<'t> ScriptedPort<'t> {
    /// A port over `time`: reads of at most `chunk` (at least 1) bytes,
    /// the `ready` pattern, `idle_us` per empty poll (at least 1).
    pub fn new(time: &'t Time, chunk: usize, ready: u8, idle_us: u64) -> Self {
        ScriptedPort {
            reply: [0; REPLY_MAX],
            len: 0,
            read: 0,
            chunk: chunk.max(1),
            ready,
            idle_us: idle_us.max(1),
            time,
        }
    }

    /// What the next request is answered with (anything unread is lost;
    /// past [`REPLY_MAX`] bytes, cut).
    pub fn answer(&mut self, reply: &[u8]) {
        self.len = reply.len().min(REPLY_MAX);
        self.reply[..self.len].copy_from_slice(&reply[..self.len]);
        self.read = 0;
    }
}

impl embedded_io::ErrorType for ScriptedPort<'_> {
    type Error = core::convert::Infallible;
}

impl embedded_io::ReadReady for ScriptedPort<'_> {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        self.ready = self.ready.rotate_left(1);
        let ready = self.read < self.len && (self.ready & 1 != 0 || self.ready == 0);
        if !ready {
            self.time.set(self.time.get() + self.idle_us);
        }
        Ok(ready)
    }
}

impl embedded_io::Read for ScriptedPort<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let rest = &self.reply[self.read..self.len];
        let n = rest.len().min(buf.len()).min(self.chunk);
        buf[..n].copy_from_slice(&rest[..n]);
        self.read += n;
        Ok(n)
    }
}

impl embedded_io::Write for ScriptedPort<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// The Bus under test.
pub type ScriptedBus<'t> = Bus<ScriptedPort<'t>, ScriptedClock<'t>>;

/// Longest reply a [`ScriptedPort`] holds.
pub const REPLY_MAX: usize = 4096;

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

/// Builds a reply from the script into `out` and returns it: raw bytes, or
/// status packets (an ID from `ids` or any, any error byte, the length
/// `len_of` gives or any) and fast replies over `ids`, with noise,
/// truncation and copies.
pub fn reply<'b>(
    script: &mut Script<'_>,
    ids: &[u8],
    len_of: impl Fn(usize) -> usize,
    out: &'b mut [u8],
) -> &'b [u8] {
    let mut len = 0;
    let pieces = script.u8() % 8;
    for _ in 0..pieces {
        // Bits 0-1: raw bytes, a status packet or a fast reply; 2-3: whole,
        // cut short or twice; 4: any length; 5: any error byte, else 7
        // gives the alert bit; 6: one bit flipped in a fast reply.
        let op = script.u8();
        let mut buf = [0u8; 600];
        let n = match op & 3 {
            0 => {
                let n = script.u8() % 64;
                let raw = script.take(usize::from(n));
                buf[..raw.len()].copy_from_slice(raw);
                raw.len()
            }
            1 | 2 => {
                let pick = usize::from(script.u8());
                let id = match ids.get(pick % (ids.len() + 1)) {
                    Some(&id) => id,
                    None => script.u8(),
                };
                let want = len_of(pick % ids.len().max(1));
                let n = if op & 16 == 0 {
                    want
                } else {
                    usize::from(script.u8() % 16)
                };
                let error = ErrorByte(if op & 32 == 0 { op & 0x80 } else { script.u8() });
                let mut params = [0u8; 300];
                let p = script.take(n.min(params.len()));
                params[..p.len()].copy_from_slice(p);
                let s = Status {
                    id: id.min(MAX_ID),
                    error,
                    params: &params[..n.min(params.len())],
                };
                s.emit(&mut buf).unwrap_or(0)
            }
            _ => fast_reply(script, ids, &len_of, op, &mut buf),
        };
        let n = match (op >> 2) & 3 {
            1 => n.saturating_sub(1 + usize::from(script.u8()) % 8),
            _ => n,
        };
        let copies = if (op >> 2) & 3 == 2 { 2 } else { 1 };
        for _ in 0..copies {
            let room = out.len() - len;
            let k = n.min(room);
            out[len..len + k].copy_from_slice(&buf[..k]);
            len += k;
        }
    }
    &out[..len]
}

/// A fast reply over `ids` (in order, some left out), each slot's error
/// byte and data from the script; the CRCs right unless the script flips
/// one.
fn fast_reply(
    script: &mut Script<'_>,
    ids: &[u8],
    len_of: &impl Fn(usize) -> usize,
    op: u8,
    buf: &mut [u8; 600],
) -> usize {
    let skip = script.u8();
    let slots = || {
        ids.iter()
            .enumerate()
            .filter(move |(i, _)| skip & (1 << (i % 8)) == 0)
    };
    let total: usize = slots().map(|(i, _)| len_of(i)).sum();
    let Ok((mut w, head)) = FastReplyWriter::start(slots().count(), total) else {
        return 0;
    };
    buf[..head.len()].copy_from_slice(&head);
    let mut n = head.len();
    for (i, &id) in slots() {
        let mut data = [0u8; 64];
        let k = len_of(i).min(data.len());
        let given = script.take(k);
        data[..given.len()].copy_from_slice(given);
        let error = ErrorByte(if op & 32 == 0 { op & 0x80 } else { script.u8() });
        match w.slot(error, id, &data[..k], &mut buf[n..]) {
            Ok(m) => n += m,
            Err(_) => break,
        }
    }
    if op & 0x40 != 0 && n > 0 {
        let at = usize::from(script.u8()) % n;
        buf[at] ^= 1 << (script.u8() % 8);
    }
    n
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
    let mut script = Script::new(data);
    let time = Time::new(0);
    let bauds = [57_600, 1_000_000, 4_000_000];
    let cfg = BusConfig {
        baud: bauds[usize::from(script.u8()) % bauds.len()],
        return_delay_us: 2 * u32::from(script.u8()),
        status_return_level: script.u8() % 3,
        margin_us: 20 * u32::from(script.u8()),
    };
    let (chunk, ready, idle) = (script.u8(), script.u8(), script.u8());
    let port = ScriptedPort::new(
        &time,
        usize::from(chunk % 64),
        ready,
        200 + 8 * u64::from(idle),
    );
    let mut bus: ScriptedBus = Bus::new(port, ScriptedClock(&time), cfg);
    let mut buf = [0u8; REPLY_MAX];
    let mut run = BusRun::default();
    while !script.is_empty() {
        let op = script.u8();
        let level = bus.config().status_return_level;
        run.requests += 1;
        run.answered += match op % 8 {
            0 | 1 => {
                let id = script.u8();
                let r = reply(&mut script, &[id], |_| 3, &mut buf);
                bus.port_mut().answer(r);
                check_ping(&mut bus, id, r)
            }
            2 | 3 => {
                let (id, address, n) = (script.u8(), script.u16(), usize::from(script.u8() % 40));
                // A WRITE's data, then the reply (a READ's has n bytes).
                let data = if op % 8 == 3 { script.take(n) } else { &[] };
                let r = reply(&mut script, &[id], |_| n, &mut buf);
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
                let count = 1 + usize::from(script.u8() % 8);
                let mut entries = [BulkReadEntry {
                    id: 0,
                    address: 0,
                    length: 0,
                }; 8];
                for e in &mut entries[..count] {
                    *e = BulkReadEntry {
                        id: script.u8(),
                        address: script.u16(),
                        length: u16::from(script.u8() % 12),
                    };
                }
                let entries = &entries[..count];
                let mut ids = [0u8; 8];
                for (id, e) in ids.iter_mut().zip(entries) {
                    *id = e.id;
                }
                let how = ReadMany::from(op);
                let len_of = |i: usize| usize::from(how.length(entries, i));
                let r = reply(&mut script, &ids[..count], len_of, &mut buf);
                bus.port_mut().answer(r);
                check_read_many(&mut bus, how, entries, r)
            }
            _ => {
                let r = reply(&mut script, &[], |_| 3, &mut buf);
                bus.port_mut().answer(r);
                check_scan(&mut bus, usize::from(op >> 3) % 8, r)
            }
        };
        let port = bus.port();
        assert!(port.read <= port.len, "read past the reply");
    }
    run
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
