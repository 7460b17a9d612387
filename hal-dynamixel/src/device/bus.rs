//! Several devices on one wire, answering in wire order.

use super::fast::emit_fast_reply;
use super::state::FastList;
use super::{Device, DEVICE_RX};
use crate::decoder::{Decoder, RxStats};
use crate::error::DecodeError;
use crate::instruction::{BulkReadEntries, Instruction};
use crate::packet::{Frame, BROADCAST_ID};

/// One chunk of bytes a [`DeviceBus`] puts on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reply<'a> {
    /// Device that sends it.
    pub id: u8,
    /// The bytes: a status packet, or a fast-reply slot (the first one
    /// with the packet header in front).
    pub bytes: &'a [u8],
    /// Wait this long after the previous bytes on the wire.
    pub delay_us: u32,
}

/// Up to `N` devices sharing one half-duplex wire.
///
/// Replies come out in wire order: sync and bulk reads in the order of the
/// instruction's ID list, broadcast PING in ID order, and Fast Sync/Bulk
/// Read as one packet: the first present device sends the header with its
/// slot, each further device appends its slot with the running CRC of all
/// bytes before it. A silent device's slot is simply absent (the next
/// device still answers, as a device listening to the wire would).
#[derive(Debug, Clone)]
pub struct DeviceBus<const N: usize> {
    rx: Decoder<DEVICE_RX>,
    devices: heapless::Vec<Device, N>,
}

impl<const N: usize> Default for DeviceBus<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> DeviceBus<N> {
    /// An empty bus.
    pub fn new() -> Self {
        DeviceBus {
            rx: Decoder::new(),
            devices: heapless::Vec::new(),
        }
    }

    /// Add a device; gives it back when full (heapless style).
    #[allow(clippy::result_large_err)]
    pub fn push(&mut self, device: Device) -> Result<(), Device> {
        self.devices.push(device)
    }

    /// Number of devices.
    pub fn len(&self) -> usize {
        self.devices.len()
    }

    /// Whether there are no devices.
    pub fn is_empty(&self) -> bool {
        self.devices.is_empty()
    }

    /// All devices, in insertion order.
    pub fn devices(&self) -> &[Device] {
        &self.devices
    }

    /// All devices, mutable.
    pub fn devices_mut(&mut self) -> &mut [Device] {
        &mut self.devices
    }

    /// The device with this ID.
    pub fn device(&self, id: u8) -> Option<&Device> {
        self.devices.iter().find(|d| d.id() == id)
    }

    /// The device with this ID, mutable.
    pub fn device_mut(&mut self, id: u8) -> Option<&mut Device> {
        self.devices.iter_mut().find(|d| d.id() == id)
    }

    /// Make a device silent (or not); false if no such ID.
    pub fn set_silent(&mut self, id: u8, silent: bool) -> bool {
        match self.device_mut(id) {
            Some(d) => {
                d.set_silent(silent);
                true
            }
            None => false,
        }
    }

    /// Feed bytes from the wire in any chunking; replies come out in wire
    /// order through `reply`. Without a time, a partial packet never times
    /// out and a REBOOT takes no time: see [`DeviceBus::receive_at`].
    pub fn receive(&mut self, bytes: &[u8], reply: &mut impl FnMut(Reply<'_>)) {
        self.run(None, bytes, reply);
    }

    /// [`DeviceBus::receive`] for bytes that came at `now_us`: a partial
    /// packet whose rest does not come within its packet timeout (at the
    /// first device's Baud Rate; all share the wire) is dropped and counted
    /// in [`RxStats::timed_out`], and a device booting after a REBOOT hears
    /// nothing (as [`Device::receive_at`]).
    pub fn receive_at(&mut self, now_us: u64, bytes: &[u8], reply: &mut impl FnMut(Reply<'_>)) {
        let baud = self.devices.first().map_or(57_600, Device::baud);
        self.rx.expire(now_us, baud);
        self.run(Some(now_us), bytes, reply);
    }

    fn run(&mut self, now_us: Option<u64>, bytes: &[u8], reply: &mut impl FnMut(Reply<'_>)) {
        for d in self.devices.iter_mut() {
            d.st.now_us = now_us;
        }
        let devs = &mut self.devices;
        let mut each = |r: Result<Frame<'_>, DecodeError>| match r {
            Ok(frame) => Self::dispatch(devs, &frame, reply),
            Err(DecodeError::Crc { id }) => {
                // Only the first device with that ID answers.
                for s in devs.iter().map(|d| &d.st) {
                    let d = s.delay_us();
                    let answered = s.ack_crc_error(id, &mut |b| {
                        reply(Reply {
                            id,
                            bytes: b,
                            delay_us: d,
                        })
                    });
                    if answered {
                        break;
                    }
                }
            }
            Err(_) => {}
        };
        match now_us {
            Some(t) => self.rx.feed_at(t, bytes, &mut each),
            None => self.rx.feed(bytes, &mut each),
        }
    }

    /// Handle one decoded packet.
    pub fn handle_frame(&mut self, frame: &Frame<'_>, reply: &mut impl FnMut(Reply<'_>)) {
        Self::dispatch(&mut self.devices, frame, reply);
    }

    fn dispatch(devs: &mut [Device], frame: &Frame<'_>, reply: &mut impl FnMut(Reply<'_>)) {
        // Parsed once for all devices.
        let inst = Instruction::parse(frame.instruction, frame.params);
        let one = |d: &mut Device, reply: &mut dyn FnMut(Reply<'_>)| {
            let s = &mut d.st;
            let id = s.id();
            let delay_us = s.delay_us();
            s.handle(frame.id, frame.instruction, &inst, &mut |b: &[u8]| {
                reply(Reply {
                    id,
                    bytes: b,
                    delay_us,
                })
            });
        };
        match inst {
            Ok(Instruction::SyncRead { ids, .. }) => {
                for &id in ids {
                    if let Some(s) = devs.iter_mut().find(|s| s.id() == id) {
                        one(s, reply);
                    }
                }
            }
            Ok(Instruction::BulkRead { entries }) => {
                for e in BulkReadEntries::new(entries) {
                    if let Some(s) = devs.iter_mut().find(|s| s.id() == e.id) {
                        one(s, reply);
                    }
                }
            }
            Ok(ref i @ (Instruction::FastSyncRead { .. } | Instruction::FastBulkRead { .. })) => {
                let mut first = true;
                emit_fast_reply(
                    devs.iter().map(|d| &d.st),
                    &FastList::new(i),
                    &mut |s, b| {
                        // Later slots follow the first on the wire at once.
                        let delay_us = if first { s.delay_us() } else { 0 };
                        first = false;
                        reply(Reply {
                            id: s.id(),
                            bytes: b,
                            delay_us,
                        })
                    },
                );
            }
            Ok(Instruction::Ping) if frame.id == BROADCAST_ID => {
                // Broadcast PING answers come in ID order.
                for id in 0..=crate::packet::MAX_ID {
                    for s in devs.iter_mut().filter(|s| s.id() == id) {
                        one(s, reply);
                    }
                }
            }
            _ => {
                for s in devs.iter_mut() {
                    one(s, reply);
                }
            }
        }
    }

    /// What the bus's receiver has seen (one decoder serves every device).
    pub fn rx_stats(&self) -> RxStats {
        self.rx.stats()
    }
}
