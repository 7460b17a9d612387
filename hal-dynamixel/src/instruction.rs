//! Instruction packets as typed values (smoltcp `Repr` style): parse from a
//! decoded [`Frame`], emit into a caller buffer with stuffing and CRC.

use crate::error::{EncodeError, ParseError};
use crate::packet::{code, Frame, PacketWriter};

/// Magic bytes of CLEAR option 0x01 (reset multi-turn).
pub const CLEAR_MAGIC: [u8; 4] = [0x44, 0x58, 0x4C, 0x22];
/// Magic bytes of CONTROL_TABLE_BACKUP ("CTRL").
pub const BACKUP_MAGIC: [u8; 4] = *b"CTRL";

/// One instruction with its parameters. Slices borrow the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instruction<'a> {
    /// PING.
    Ping,
    /// READ `length` bytes at `address`.
    Read {
        /// Start address.
        address: u16,
        /// Byte count.
        length: u16,
    },
    /// WRITE `data` at `address`.
    Write {
        /// Start address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// REG_WRITE: like WRITE, applied on ACTION.
    RegWrite {
        /// Start address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// ACTION.
    Action,
    /// FACTORY_RESET with option 0xFF (all), 0x01 (keep ID), 0x02 (keep ID
    /// and baud).
    FactoryReset {
        /// Reset option.
        option: u8,
    },
    /// REBOOT.
    Reboot,
    /// CLEAR with option and its extra bytes (`01 44 58 4C 22` resets the
    /// multi-turn count).
    Clear {
        /// Option byte.
        option: u8,
        /// Remaining parameter bytes.
        data: &'a [u8],
    },
    /// CONTROL_TABLE_BACKUP: option 0x01 store, 0x02 restore; magic "CTRL".
    ControlTableBackup {
        /// Option byte.
        option: u8,
    },
    /// SYNC_READ.
    SyncRead {
        /// Start address.
        address: u16,
        /// Bytes per device.
        length: u16,
        /// IDs in reply order.
        ids: &'a [u8],
    },
    /// SYNC_WRITE: `data` is `(ID, length bytes)` repeated.
    SyncWrite {
        /// Start address.
        address: u16,
        /// Bytes per device.
        length: u16,
        /// Packed `ID data...` records.
        data: &'a [u8],
    },
    /// FAST_SYNC_READ.
    FastSyncRead {
        /// Start address.
        address: u16,
        /// Bytes per device.
        length: u16,
        /// IDs in slot order.
        ids: &'a [u8],
    },
    /// BULK_READ: `entries` is `(ID, ADDR_L, ADDR_H, LEN_L, LEN_H)` repeated.
    BulkRead {
        /// Packed 5-byte entries.
        entries: &'a [u8],
    },
    /// BULK_WRITE: `(ID, ADDR, LEN, data...)` repeated.
    BulkWrite {
        /// Packed records.
        data: &'a [u8],
    },
    /// FAST_BULK_READ: like BULK_READ, one combined reply.
    FastBulkRead {
        /// Packed 5-byte entries.
        entries: &'a [u8],
    },
}

fn le16(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes([*b.get(at)?, *b.get(at + 1)?]))
}

/// One entry of a bulk read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkReadEntry {
    /// Device ID.
    pub id: u8,
    /// Start address.
    pub address: u16,
    /// Byte count.
    pub length: u16,
}

/// Iterates the 5-byte entries of BULK_READ / FAST_BULK_READ.
#[derive(Debug, Clone)]
pub struct BulkReadEntries<'a>(core::slice::ChunksExact<'a, u8>);

impl<'a> BulkReadEntries<'a> {
    /// Entries of a packed parameter slice (trailing partial entry ignored).
    pub fn new(entries: &'a [u8]) -> Self {
        BulkReadEntries(entries.chunks_exact(5))
    }
}

impl Iterator for BulkReadEntries<'_> {
    type Item = BulkReadEntry;
    fn next(&mut self) -> Option<BulkReadEntry> {
        let c = self.0.next()?;
        Some(BulkReadEntry {
            id: c[0],
            address: u16::from_le_bytes([c[1], c[2]]),
            length: u16::from_le_bytes([c[3], c[4]]),
        })
    }
}

/// Iterates `(ID, data)` records of SYNC_WRITE.
#[derive(Debug, Clone)]
pub struct SyncWriteRecords<'a>(core::slice::ChunksExact<'a, u8>);

impl<'a> SyncWriteRecords<'a> {
    /// Records of `data` with `length` data bytes each.
    pub fn new(data: &'a [u8], length: u16) -> Self {
        SyncWriteRecords(data.chunks_exact(usize::from(length) + 1))
    }
}

impl<'a> Iterator for SyncWriteRecords<'a> {
    type Item = (u8, &'a [u8]);
    fn next(&mut self) -> Option<(u8, &'a [u8])> {
        let c = self.0.next()?;
        Some((c[0], &c[1..]))
    }
}

/// Iterates `(ID, address, data)` records of BULK_WRITE. Stops at the
/// first truncated record.
#[derive(Debug, Clone)]
pub struct BulkWriteRecords<'a>(&'a [u8]);

impl<'a> BulkWriteRecords<'a> {
    /// Records of packed BULK_WRITE parameters.
    pub fn new(data: &'a [u8]) -> Self {
        BulkWriteRecords(data)
    }
}

impl<'a> Iterator for BulkWriteRecords<'a> {
    type Item = (u8, u16, &'a [u8]);
    fn next(&mut self) -> Option<Self::Item> {
        let d = self.0;
        let id = *d.first()?;
        let addr = le16(d, 1)?;
        let len = usize::from(le16(d, 3)?);
        let data = d.get(5..5 + len)?;
        self.0 = d.get(5 + len..).unwrap_or(&[]);
        Some((id, addr, data))
    }
}

/// Check that BULK_WRITE parameters split exactly into records.
fn bulk_write_well_formed(mut d: &[u8]) -> bool {
    while !d.is_empty() {
        let Some(len) = le16(d, 3) else { return false };
        match d.get(5 + usize::from(len)..) {
            Some(rest) => d = rest,
            None => return false,
        }
    }
    true
}

impl<'a> Instruction<'a> {
    /// The instruction code.
    pub const fn code(&self) -> u8 {
        match self {
            Instruction::Ping => code::PING,
            Instruction::Read { .. } => code::READ,
            Instruction::Write { .. } => code::WRITE,
            Instruction::RegWrite { .. } => code::REG_WRITE,
            Instruction::Action => code::ACTION,
            Instruction::FactoryReset { .. } => code::FACTORY_RESET,
            Instruction::Reboot => code::REBOOT,
            Instruction::Clear { .. } => code::CLEAR,
            Instruction::ControlTableBackup { .. } => code::CONTROL_TABLE_BACKUP,
            Instruction::SyncRead { .. } => code::SYNC_READ,
            Instruction::SyncWrite { .. } => code::SYNC_WRITE,
            Instruction::FastSyncRead { .. } => code::FAST_SYNC_READ,
            Instruction::BulkRead { .. } => code::BULK_READ,
            Instruction::BulkWrite { .. } => code::BULK_WRITE,
            Instruction::FastBulkRead { .. } => code::FAST_BULK_READ,
        }
    }

    /// Parse an instruction code and its unstuffed parameters.
    pub fn parse(inst: u8, p: &'a [u8]) -> Result<Self, ParseError> {
        let exact = |n: usize| {
            if p.len() == n {
                Ok(())
            } else {
                Err(ParseError::Length)
            }
        };
        let addr = || le16(p, 0).ok_or(ParseError::Length);
        let tail = || p.get(2..).ok_or(ParseError::Length);
        Ok(match inst {
            code::PING => {
                exact(0)?;
                Instruction::Ping
            }
            code::READ => {
                exact(4)?;
                Instruction::Read {
                    address: addr()?,
                    length: le16(p, 2).ok_or(ParseError::Length)?,
                }
            }
            code::WRITE => Instruction::Write {
                address: addr()?,
                data: tail()?,
            },
            code::REG_WRITE => Instruction::RegWrite {
                address: addr()?,
                data: tail()?,
            },
            code::ACTION => {
                exact(0)?;
                Instruction::Action
            }
            code::FACTORY_RESET => {
                exact(1)?;
                Instruction::FactoryReset { option: p[0] }
            }
            code::REBOOT => {
                exact(0)?;
                Instruction::Reboot
            }
            code::CLEAR => {
                let (&option, data) = p.split_first().ok_or(ParseError::Length)?;
                Instruction::Clear { option, data }
            }
            code::CONTROL_TABLE_BACKUP => {
                exact(5)?;
                if p[1..] != BACKUP_MAGIC {
                    return Err(ParseError::Value);
                }
                Instruction::ControlTableBackup { option: p[0] }
            }
            code::SYNC_READ | code::FAST_SYNC_READ => {
                let address = addr()?;
                let length = le16(p, 2).ok_or(ParseError::Length)?;
                let ids = p.get(4..).ok_or(ParseError::Length)?;
                if ids.is_empty() {
                    return Err(ParseError::Length);
                }
                if inst == code::SYNC_READ {
                    Instruction::SyncRead {
                        address,
                        length,
                        ids,
                    }
                } else {
                    Instruction::FastSyncRead {
                        address,
                        length,
                        ids,
                    }
                }
            }
            code::SYNC_WRITE => {
                let address = addr()?;
                let length = le16(p, 2).ok_or(ParseError::Length)?;
                let data = p.get(4..).ok_or(ParseError::Length)?;
                if length == 0 || data.is_empty() || data.len() % (usize::from(length) + 1) != 0 {
                    return Err(ParseError::Length);
                }
                Instruction::SyncWrite {
                    address,
                    length,
                    data,
                }
            }
            code::BULK_READ | code::FAST_BULK_READ => {
                if p.is_empty() || p.len() / 5 * 5 != p.len() {
                    return Err(ParseError::Length);
                }
                if inst == code::BULK_READ {
                    Instruction::BulkRead { entries: p }
                } else {
                    Instruction::FastBulkRead { entries: p }
                }
            }
            code::BULK_WRITE => {
                if p.is_empty() || !bulk_write_well_formed(p) {
                    return Err(ParseError::Length);
                }
                Instruction::BulkWrite { data: p }
            }
            other => return Err(ParseError::Instruction(other)),
        })
    }

    /// Parse a decoded frame. Returns the target ID too.
    pub fn from_frame(frame: &Frame<'a>) -> Result<(u8, Self), ParseError> {
        Ok((frame.id, Self::parse(frame.instruction, frame.params)?))
    }

    /// Write the unstuffed parameters into a packet writer.
    pub fn write_params(&self, w: &mut PacketWriter<'_>) {
        match *self {
            Instruction::Ping | Instruction::Action | Instruction::Reboot => {}
            Instruction::Read { address, length } => {
                w.push_u16(address);
                w.push_u16(length);
            }
            Instruction::Write { address, data } | Instruction::RegWrite { address, data } => {
                w.push_u16(address);
                w.extend(data);
            }
            Instruction::FactoryReset { option } => w.push(option),
            Instruction::Clear { option, data } => {
                w.push(option);
                w.extend(data);
            }
            Instruction::ControlTableBackup { option } => {
                w.push(option);
                w.extend(&BACKUP_MAGIC);
            }
            Instruction::SyncRead {
                address,
                length,
                ids,
            }
            | Instruction::FastSyncRead {
                address,
                length,
                ids,
            } => {
                w.push_u16(address);
                w.push_u16(length);
                w.extend(ids);
            }
            Instruction::SyncWrite {
                address,
                length,
                data,
            } => {
                w.push_u16(address);
                w.push_u16(length);
                w.extend(data);
            }
            Instruction::BulkRead { entries } | Instruction::FastBulkRead { entries } => {
                w.extend(entries)
            }
            Instruction::BulkWrite { data } => w.extend(data),
        }
    }

    /// Emit a complete packet for `id` into `buf`; returns its length.
    pub fn emit(&self, id: u8, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mut w = PacketWriter::new(buf, id, self.code())?;
        self.write_params(&mut w);
        w.finish()
    }
}
