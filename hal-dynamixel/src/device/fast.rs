//! Fast Sync/Bulk Read: one reply packet for many devices, each slot
//! carrying the running CRC of every byte before it. Built on the
//! [`State`] (which owns the [`FastList`] and [`FastWait`] types): the
//! arrow points from here to state.rs only.

use super::state::{FastList, FastWait, State};
use super::DEVICE_TX;
use crate::packet::{code, BROADCAST_ID};
use crate::status::{FastReplyWriter, FAST_HEADER_LEN};
use crate::table::TABLE_SIZE;

/// Expected header of a fast reply (LEN bytes not checked).
const FAST_HEAD: [u8; 5] = [0xFF, 0xFF, 0xFD, 0x00, BROADCAST_ID];

/// The fast reply of `states` to `list`, one chunk per answering device,
/// the first with the packet header in front: `chunk(device, bytes)`. A
/// silent device's slot is simply absent. Used by a lone
/// [`Device`](super::Device) (which only knows itself) and by
/// [`DeviceBus`](super::DeviceBus).
pub(super) fn emit_fast_reply<'s>(
    states: impl Iterator<Item = &'s State> + Clone,
    list: &FastList<'_>,
    chunk: &mut impl FnMut(&State, &[u8]),
) {
    let (slots, data) = list
        .iter()
        .fold((0usize, 0usize), |(s, d), e| (s + 1, d + usize::from(e.2)));
    let Ok((mut w, head)) = FastReplyWriter::start(slots, data) else {
        return;
    };
    let mut buf = [0u8; FAST_HEADER_LEN + DEVICE_TX];
    let mut first = true;
    for (id, a, l) in list.iter() {
        let Some(s) = states.clone().find(|s| s.id() == id && s.answers_reads()) else {
            continue;
        };
        let start = if first {
            buf[..FAST_HEADER_LEN].copy_from_slice(&head);
            FAST_HEADER_LEN
        } else {
            0
        };
        let Some(n) = s.fast_slot(&mut w, a, l, &mut buf[start..]) else {
            return;
        };
        chunk(s, &buf[..start + n]);
        first = false;
    }
}

impl State {
    /// Fast read: the first listed device answers the header and its slot
    /// at once; a later one waits for the bytes before its slot.
    pub(super) fn fast_read(&mut self, list: &FastList<'_>, reply: &mut impl FnMut(&[u8])) {
        let my = self.id();
        if list.first() == Some(my) {
            emit_fast_reply(core::iter::once(&*self), list, &mut |_, b| reply(b));
            return;
        }
        let mut before = FAST_HEADER_LEN;
        for (id, address, length) in list.iter() {
            if id == my {
                self.fast = Some(FastWait {
                    before,
                    seen: 0,
                    crc: 0,
                    address,
                    length,
                });
                return;
            }
            before += 4 + usize::from(length);
        }
    }

    /// This device's fast-read slot, written by `w` into `out`.
    pub(super) fn fast_slot(
        &self,
        w: &mut FastReplyWriter,
        address: u16,
        len: u16,
        out: &mut [u8],
    ) -> Option<usize> {
        let zero = [0u8; TABLE_SIZE];
        let n = usize::from(len).min(TABLE_SIZE);
        // A failed read still fills its slot so the others stay aligned.
        let (e, data) = match self.table.read(address, len) {
            Ok(d) => (None, d),
            Err(e) => (Some(e), &zero[..n]),
        };
        w.slot(self.error_byte(e), self.id(), data, out).ok()
    }

    /// Watch reply bytes for a pending fast slot; returns bytes used. On a
    /// header mismatch the wait ends and this call's bytes go to the decoder.
    pub(super) fn snoop(&mut self, bytes: &[u8], reply: &mut impl FnMut(&[u8])) -> usize {
        let Some(mut w) = self.fast else { return 0 };
        let mut used = 0;
        for &b in bytes {
            if w.seen < FAST_HEAD.len() && b != FAST_HEAD[w.seen]
                || w.seen == FAST_HEADER_LEN - 1 && b != code::STATUS
            {
                // Everything so far is header: hand this call's bytes back.
                // (Header bytes from earlier calls are lost.)
                self.fast = None;
                return 0;
            }
            w.crc = crate::packet::crc16_update(w.crc, &[b]);
            w.seen += 1;
            used += 1;
            if w.seen == w.before {
                self.fast = None;
                let mut buf = [0u8; DEVICE_TX];
                let mut fw = FastReplyWriter::resume(w.crc);
                if let Some(n) = self.fast_slot(&mut fw, w.address, w.length, &mut buf) {
                    reply(&buf[..n]);
                }
                return used;
            }
        }
        self.fast = Some(w);
        used
    }
}
