//! One device's state, with the fast read it may wait in, and how it
//! answers each instruction (fast reads: fast.rs, an `impl State` there).

use super::DEVICE_TX;
use crate::error::{ErrorByte, ParseError, StatusError};
use crate::instruction::{
    BulkReadEntries, BulkWriteRecords, Instruction, SyncWriteRecords, CLEAR_MAGIC,
};
use crate::packet::{code, BROADCAST_ID};
use crate::status::Status;
use crate::table::{addr, Access, ControlTable, TABLE_SIZE};

#[derive(Debug, Clone)]
pub(super) struct State {
    pub(super) table: ControlTable,
    pub(super) reg: Option<(u16, heapless::Vec<u8, TABLE_SIZE>)>,
    pub(super) backup: Option<[u8; TABLE_SIZE]>,
    pub(super) silent: bool,
    pub(super) fast: Option<FastWait>,
    /// How long a REBOOT keeps the device deaf, us (0: back at once).
    pub(super) boot_us: u32,
    /// Until when it boots, in the time of the receiver that rebooted it.
    pub(super) booting_until: Option<u64>,
    /// The time of the bytes being handled (`None`: a caller without time,
    /// for whom a reboot takes no time).
    pub(super) now_us: Option<u64>,
}

/// A lone device that is not first in a fast read listens to the reply on
/// the wire until its slot is due, keeping the running CRC.
#[derive(Debug, Clone, Copy)]
pub(super) struct FastWait {
    // Bytes before our slot: header plus earlier slots.
    pub(super) before: usize,
    pub(super) seen: usize,
    pub(super) crc: u16,
    pub(super) address: u16,
    pub(super) length: u16,
}

/// The ID list of a fast read with each ID's address and length.
#[derive(Debug, Clone, Copy)]
pub(super) enum FastList<'a> {
    Sync {
        address: u16,
        length: u16,
        ids: &'a [u8],
    },
    Bulk(&'a [u8]),
    None,
}

impl<'a> FastList<'a> {
    pub(super) fn new(inst: &Instruction<'a>) -> Self {
        match *inst {
            Instruction::FastSyncRead {
                address,
                length,
                ids,
            } => FastList::Sync {
                address,
                length,
                ids,
            },
            Instruction::FastBulkRead { entries } => FastList::Bulk(entries),
            _ => FastList::None,
        }
    }

    pub(super) fn iter(&self) -> impl Iterator<Item = (u8, u16, u16)> + 'a {
        let (sync, bulk) = match *self {
            FastList::Sync {
                address,
                length,
                ids,
            } => (Some(ids.iter().map(move |&id| (id, address, length))), None),
            FastList::Bulk(e) => (
                None,
                Some(BulkReadEntries::new(e).map(|e| (e.id, e.address, e.length))),
            ),
            FastList::None => (None, None),
        };
        sync.into_iter().flatten().chain(bulk.into_iter().flatten())
    }

    pub(super) fn first(&self) -> Option<u8> {
        self.iter().next().map(|e| e.0)
    }
}

fn status_error(e: ParseError) -> StatusError {
    match e {
        ParseError::Instruction(_) => StatusError::Instruction,
        ParseError::Length => StatusError::DataLength,
        ParseError::Value => StatusError::DataRange,
    }
}

impl State {
    // Hot 1-byte items are read directly, without the item lookup.
    pub(super) fn id(&self) -> u8 {
        self.table.byte(addr::ID)
    }

    pub(super) fn srl(&self) -> u8 {
        self.table.byte(addr::STATUS_RETURN_LEVEL)
    }

    pub(super) fn delay_us(&self) -> u32 {
        u32::from(self.table.byte(addr::RETURN_DELAY_TIME)) * 2
    }

    pub(super) fn error_byte(&self, e: Option<StatusError>) -> ErrorByte {
        ErrorByte::new(e, self.table.byte(addr::HARDWARE_ERROR_STATUS) != 0)
    }

    pub(super) fn send(
        &self,
        id: u8,
        e: Option<StatusError>,
        params: &[u8],
        reply: &mut impl FnMut(&[u8]),
    ) {
        let mut buf = [0u8; DEVICE_TX];
        let s = Status {
            id,
            error: self.error_byte(e),
            params,
        };
        if let Ok(n) = s.emit(&mut buf) {
            reply(&buf[..n]);
        }
    }

    /// Reply to a non-read instruction if the level allows it.
    pub(super) fn ack(
        &self,
        id: u8,
        ours: bool,
        r: Result<(), StatusError>,
        reply: &mut impl FnMut(&[u8]),
    ) {
        if ours && self.srl() >= 2 {
            self.send(id, r.err(), &[], reply);
        }
    }

    /// A packet for `id` failed its CRC: if it was for this device and the
    /// device is not silent, answer with the CRC error. Whether it was this
    /// device's to answer (even if its status return level keeps it quiet).
    pub(super) fn ack_crc_error(&self, id: u8, reply: &mut impl FnMut(&[u8])) -> bool {
        if id != self.id() || !self.listening() {
            return false;
        }
        self.ack(id, true, Err(StatusError::Crc), reply);
        true
    }

    fn read_reply(&self, id: u8, address: u16, len: u16, reply: &mut impl FnMut(&[u8])) {
        if self.srl() < 1 {
            return;
        }
        match self.table.read(address, len) {
            Ok(d) => self.send(id, None, d, reply),
            Err(e) => self.send(id, Some(e), &[], reply),
        }
    }

    /// REBOOT (or power-up): RAM items back to their defaults, so torque
    /// off, Hardware Error Status cleared and Status Return Level 2, and a
    /// pending REG_WRITE dropped; EEPROM is kept. The servo measures its
    /// position again at once, and holds it: Goal Position = Present
    /// Position, so that torque on does not make it jump.
    pub(super) fn reboot(&mut self) {
        let present = self.table.value_at(addr::PRESENT_POSITION);
        self.table.reset_ram();
        self.table.set_item_at(addr::PRESENT_POSITION, present);
        self.table.set_item_at(addr::GOAL_POSITION, present);
        self.reg = None;
        self.fast = None;
        self.booting_until = match self.now_us {
            Some(now) if self.boot_us > 0 => Some(now + u64::from(self.boot_us)),
            _ => None,
        };
    }

    /// Whether a REBOOT keeps the device deaf at the time of these bytes.
    pub(super) fn booting(&self) -> bool {
        matches!((self.booting_until, self.now_us), (Some(until), Some(now)) if now < until)
    }

    /// Whether this device hears the wire at all (not unplugged, not
    /// booting).
    pub(super) fn listening(&self) -> bool {
        !self.silent && !self.booting()
    }

    /// Whether this device answers reads at all (listening, level >= 1).
    pub(super) fn answers_reads(&self) -> bool {
        self.listening() && self.srl() >= 1
    }

    /// Handle a packet for `target` (its ID byte) with instruction byte
    /// `code`, parsed once by the caller into `inst`.
    pub(super) fn handle(
        &mut self,
        target: u8,
        code: u8,
        inst: &Result<Instruction<'_>, ParseError>,
        reply: &mut impl FnMut(&[u8]),
    ) {
        if !self.listening() || code == code::STATUS {
            return;
        }
        let my = self.id();
        let ours = target == my;
        if !ours && target != BROADCAST_ID {
            return;
        }
        let inst = match *inst {
            Ok(i) => i,
            Err(e) => {
                self.ack(my, ours, Err(status_error(e)), reply);
                return;
            }
        };
        match inst {
            Instruction::Ping => self.send(my, None, &self.ping_data(), reply),
            Instruction::Read { address, length } => {
                if ours {
                    self.read_reply(my, address, length, reply);
                }
            }
            Instruction::Write { address, data } => {
                let r = self.table.write(address, data);
                self.ack(my, ours, r, reply);
            }
            Instruction::RegWrite { address, data } => {
                let r = self.reg_write(address, data);
                self.ack(my, ours, r, reply);
            }
            Instruction::Action => {
                let r = self.action();
                self.ack(my, ours, r, reply);
            }
            Instruction::FactoryReset { option } => {
                let r = self.check_factory_reset(option, ours);
                self.ack(my, ours, r, reply);
                if r.is_ok() {
                    self.table.factory_reset(option);
                    self.reg = None;
                }
            }
            Instruction::Reboot => {
                self.ack(my, ours, Ok(()), reply);
                self.reboot();
            }
            Instruction::Clear { option, data } => {
                let r = self.clear(option, data);
                self.ack(my, ours, r, reply);
            }
            Instruction::ControlTableBackup { option } => {
                let r = self.control_table_backup(option);
                self.ack(my, ours, r, reply);
            }
            Instruction::SyncRead {
                address,
                length,
                ids,
            } => {
                if ids.contains(&my) {
                    self.read_reply(my, address, length, reply);
                }
            }
            Instruction::SyncWrite {
                address,
                length,
                data,
            } => {
                if let Some((_, d)) = SyncWriteRecords::new(data, length).find(|(id, _)| *id == my)
                {
                    let _ = self.table.write(address, d);
                }
            }
            Instruction::BulkRead { entries } => {
                if let Some(e) = BulkReadEntries::new(entries).find(|e| e.id == my) {
                    self.read_reply(my, e.address, e.length, reply);
                }
            }
            Instruction::BulkWrite { data } => {
                if let Some((_, a, d)) = BulkWriteRecords::new(data).find(|(id, _, _)| *id == my) {
                    let _ = self.table.write(a, d);
                }
            }
            Instruction::FastSyncRead { .. } | Instruction::FastBulkRead { .. } => {
                if self.srl() >= 1 {
                    self.fast_read(&FastList::new(&inst), reply);
                }
            }
        }
    }

    /// REG_WRITE: check the write now, keep it for ACTION.
    fn reg_write(&mut self, address: u16, data: &[u8]) -> Result<(), StatusError> {
        self.table.check_write(address, data)?;
        let v = heapless::Vec::from_slice(data).map_err(|_| StatusError::DataLength)?;
        self.reg = Some((address, v));
        self.table.set_item_at(addr::REGISTERED_INSTRUCTION, 1);
        Ok(())
    }

    /// ACTION: apply the registered write, if there is one.
    fn action(&mut self) -> Result<(), StatusError> {
        match self.reg.take() {
            Some((a, d)) => {
                self.table.set_item_at(addr::REGISTERED_INSTRUCTION, 0);
                self.table.write(a, &d)
            }
            None => Err(StatusError::Instruction),
        }
    }

    /// FACTORY_RESET is refused with torque on and for unknown options.
    fn check_factory_reset(&self, option: u8, ours: bool) -> Result<(), StatusError> {
        if self.table.torque_enabled() {
            Err(StatusError::Access)
        } else if !matches!(option, 0x01 | 0x02 | 0xFF) || (!ours && option == 0xFF) {
            // Broadcast "reset everything" would give every servo ID 1.
            Err(StatusError::DataRange)
        } else {
            Ok(())
        }
    }

    /// CLEAR option 1: Present Position back into one turn, when still.
    fn clear(&mut self, option: u8, data: &[u8]) -> Result<(), StatusError> {
        if option != 0x01 || data != CLEAR_MAGIC {
            Err(StatusError::DataRange)
        } else if self.table.value_at(addr::MOVING) != 0 {
            Err(StatusError::ResultFail)
        } else {
            let p = self.table.value_at(addr::PRESENT_POSITION);
            self.table
                .set_item_at(addr::PRESENT_POSITION, p.rem_euclid(4096));
            Ok(())
        }
    }

    /// CONTROL_TABLE_BACKUP: 1 stores the table, 2 restores its settings.
    fn control_table_backup(&mut self, option: u8) -> Result<(), StatusError> {
        if self.table.torque_enabled() {
            return Err(StatusError::Access);
        }
        match option {
            0x01 => {
                let mut b = [0u8; TABLE_SIZE];
                let src = self.table.bytes();
                b[..src.len()].copy_from_slice(src);
                self.backup = Some(b);
                self.table.set_item_at(addr::BACKUP_READY, 1);
                Ok(())
            }
            0x02 => {
                let b = self.backup.ok_or(StatusError::ResultFail)?;
                // Restore the settings (EEPROM and RAM items).
                let model = self.table.model();
                for item in model.items.iter().filter(|i| i.access == Access::RW) {
                    let a = usize::from(item.address);
                    let v = item.decode(b.get(a..).unwrap_or(&[]));
                    self.table.set_item(item, v);
                }
                Ok(())
            }
            _ => Err(StatusError::DataRange),
        }
    }

    fn ping_data(&self) -> [u8; 3] {
        let m = self.table.model().model_number.to_le_bytes();
        [
            m[0],
            m[1],
            self.table.value_at(addr::FIRMWARE_VERSION) as u8,
        ]
    }
}
