//! What a script's requests are answered with: a [`ScriptedPort`] on a
//! [`ScriptedClock`], and the [`reply`] it reads from the script.

use core::cell::Cell;

use arbitrary::{Result, Unstructured};

use crate::bus::Bus;
use crate::clock::Clock;
use crate::error::ErrorByte;
use crate::packet::MAX_ID;
use crate::status::{FastReplyWriter, Status};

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
    pub(super) len: usize,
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

/// Builds a reply from the script into `out` and returns it: raw bytes, or
/// status packets (an ID from `ids` or any, any error byte, the length
/// `len_of` gives or any) and fast replies over `ids`, with noise,
/// truncation and copies. Missing bytes read as zero.
pub fn reply<'b>(
    u: &mut Unstructured<'_>,
    ids: &[u8],
    len_of: impl Fn(usize) -> usize,
    out: &'b mut [u8],
) -> Result<&'b [u8]> {
    let mut len = 0;
    let pieces = u.arbitrary::<u8>()? % 8;
    for _ in 0..pieces {
        // Bits 0-1: raw bytes, a status packet or a fast reply; 2-3: whole,
        // cut short or twice; 4: any length; 5: any error byte, else 7
        // gives the alert bit; 6: one bit flipped in a fast reply.
        let op: u8 = u.arbitrary()?;
        let mut buf = [0u8; 600];
        let n = match op & 3 {
            0 => {
                let n = usize::from(u.arbitrary::<u8>()? % 64);
                let raw = u.bytes(n.min(u.len()))?;
                buf[..raw.len()].copy_from_slice(raw);
                raw.len()
            }
            1 | 2 => {
                let pick = usize::from(u.arbitrary::<u8>()?);
                let id = match ids.get(pick % (ids.len() + 1)) {
                    Some(&id) => id,
                    None => u.arbitrary()?,
                };
                let want = len_of(pick % ids.len().max(1));
                let n = if op & 16 == 0 {
                    want
                } else {
                    usize::from(u.arbitrary::<u8>()? % 16)
                };
                let error = ErrorByte(if op & 32 == 0 {
                    op & 0x80
                } else {
                    u.arbitrary()?
                });
                let mut params = [0u8; 300];
                let params = &mut params[..n.min(300)];
                u.fill_buffer(params)?;
                let s = Status {
                    id: id.min(MAX_ID),
                    error,
                    params,
                };
                s.emit(&mut buf).unwrap_or(0)
            }
            _ => fast_reply(u, ids, &len_of, op, &mut buf)?,
        };
        let n = match (op >> 2) & 3 {
            1 => n.saturating_sub(1 + usize::from(u.arbitrary::<u8>()?) % 8),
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
    Ok(&out[..len])
}

/// A fast reply over `ids` (in order, some left out), each slot's error
/// byte and data from the script; the CRCs right unless the script flips
/// one.
fn fast_reply(
    u: &mut Unstructured<'_>,
    ids: &[u8],
    len_of: &impl Fn(usize) -> usize,
    op: u8,
    buf: &mut [u8; 600],
) -> Result<usize> {
    let skip: u8 = u.arbitrary()?;
    let slots = || {
        ids.iter()
            .enumerate()
            .filter(move |(i, _)| skip & (1 << (i % 8)) == 0)
    };
    let total: usize = slots().map(|(i, _)| len_of(i)).sum();
    let Ok((mut w, head)) = FastReplyWriter::start(slots().count(), total) else {
        return Ok(0);
    };
    buf[..head.len()].copy_from_slice(&head);
    let mut n = head.len();
    for (i, &id) in slots() {
        let mut data = [0u8; 64];
        let data = &mut data[..len_of(i).min(64)];
        u.fill_buffer(data)?;
        let error = ErrorByte(if op & 32 == 0 {
            op & 0x80
        } else {
            u.arbitrary()?
        });
        match w.slot(error, id, data, &mut buf[n..]) {
            Ok(m) => n += m,
            Err(_) => break,
        }
    }
    if op & 0x40 != 0 && n > 0 {
        let at = usize::from(u.arbitrary::<u8>()?) % n;
        buf[at] ^= 1 << (u.arbitrary::<u8>()? % 8);
    }
    Ok(n)
}
