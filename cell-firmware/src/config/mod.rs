//! The board config block: cell ID, model parameters and board settings in
//! 96 bytes, written by the host (or a flashing tool) next to the image and
//! read by the board at boot. One layout for every board image and for the
//! host; [`Block::emit`] writes it, [`Block::parse`] reads it.
//!
//! Layout version 1, little-endian (offsets in [`field`]):
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | `[u8; 4]` | magic `b"LPCF"` |
//! | 4 | `u16` | layout version, 1 |
//! | 6 | `u16` | block length, 96 |
//! | 8 | `u16` | cell ID (position in the ring) |
//! | 10 | `u16` | cells in the ring N (a board's ring is a bus's, far below 65,536; [`Block::emit`] writes a larger N or ID as 0, which [`Block::parse`] refuses) |
//! | 12 | `u8` | mode: 0 lockstep, 1 free-running |
//! | 13 | `u8` | servo ID on the Dynamixel bus |
//! | 14 | `u8` | servo Status Return Level (0, 1, 2) |
//! | 15 | `u8` | flags ([`flag`]): bit 0 torque on at start, bit 1 bench, bit 2 host clock; bits 3-7 are 0 |
//! | 16..48 | `f32` x 8 | gamma_act, gamma_inh, gamma_pas, alpha, beta, v, s, dt |
//! | 48 | `u64` | noise seed (ring-wide) |
//! | 56 | `f32` | noise amplitude |
//! | 60 | `u32` | neighbour timeout, ticks |
//! | 64 | `u32` | tick period, us (0: tick only when both sides sent a new frame) |
//! | 68 | `u32` | servo baud rate |
//! | 72 | `u32` | servo Return Delay Time, us |
//! | 76 | `u32` | Bus reply margin, us |
//! | 80 | `u32` | neighbour baud rate |
//! | 84 | `u32` | stop after this many ticks (0: never) |
//! | 88 | `u32` | host clock: stop when no token came for this many ms (0: never) |
//! | 92 | `u32` | CRC-32/ISO-HDLC (zlib's `crc32`) of bytes 0..92 |
//!
//! ```
//! use cell_firmware::config::{Block, Board, ConfigError, LEN};
//! use cell_firmware::{CellConfig, Preset};
//!
//! let block = Block {
//!     cell: CellConfig::new(12, Preset::Calibrated.params(36)),
//!     board: Board::host_clocked(13, 30_000),
//! };
//! let bytes: [u8; LEN] = block.emit();
//! assert_eq!(Block::parse(&bytes).unwrap().board, block.board);
//! assert_eq!(Block::parse(&[0xFF; LEN]).unwrap_err(), ConfigError::NoMagic);
//! ```

use core::fmt;

use crate::cell::{frames_per_tick, CellConfig, SyncMode};
use crate::params::{ParamError, Params, Preset};

pub mod qemu;

/// Size of the block in bytes.
pub const LEN: usize = 96;
/// The magic at offset 0.
pub const MAGIC: [u8; 4] = *b"LPCF";
/// The layout version this module reads and writes.
pub const VERSION: u16 = 1;

/// Byte offsets of the fields (ranges for multi-byte fields).
pub mod field {
    use core::ops::Range;

    /// Type of a multi-byte field's position.
    pub type Field = Range<usize>;

    /// Magic `b"LPCF"`.
    pub const MAGIC: Field = 0..4;
    /// Layout version, `u16`.
    pub const VERSION: Field = 4..6;
    /// Block length, `u16`.
    pub const LENGTH: Field = 6..8;
    /// Cell ID, `u16`.
    pub const CELL_ID: Field = 8..10;
    /// Cells in the ring, `u16`.
    pub const CELLS: Field = 10..12;
    /// Sync mode, `u8`.
    pub const MODE: usize = 12;
    /// Servo ID, `u8`.
    pub const SERVO_ID: usize = 13;
    /// Servo Status Return Level, `u8`.
    pub const STATUS_RETURN_LEVEL: usize = 14;
    /// Flags, `u8` (see [`super::flag`]).
    pub const FLAGS: usize = 15;
    /// gamma_act, `f32`.
    pub const GAMMA_ACT: Field = 16..20;
    /// gamma_inh, `f32`.
    pub const GAMMA_INH: Field = 20..24;
    /// gamma_pas, `f32`.
    pub const GAMMA_PAS: Field = 24..28;
    /// alpha, `f32`.
    pub const ALPHA: Field = 28..32;
    /// beta, `f32`.
    pub const BETA: Field = 32..36;
    /// v, `f32`.
    pub const V: Field = 36..40;
    /// s, `f32`.
    pub const S: Field = 40..44;
    /// dt, `f32`.
    pub const DT: Field = 44..48;
    /// Noise seed, `u64`.
    pub const SEED: Field = 48..56;
    /// Noise amplitude, `f32`.
    pub const NOISE: Field = 56..60;
    /// Neighbour timeout in ticks, `u32`.
    pub const NEIGHBOUR_TIMEOUT: Field = 60..64;
    /// Tick period in us, `u32`.
    pub const TICK_PERIOD: Field = 64..68;
    /// Servo baud rate, `u32`.
    pub const SERVO_BAUD: Field = 68..72;
    /// Servo Return Delay Time in us, `u32`.
    pub const RETURN_DELAY: Field = 72..76;
    /// Bus reply margin in us, `u32`.
    pub const MARGIN: Field = 76..80;
    /// Neighbour baud rate, `u32`.
    pub const NEIGHBOUR_BAUD: Field = 80..84;
    /// Tick limit, `u32`.
    pub const MAX_TICKS: Field = 84..88;
    /// Host-clock timeout in ms, `u32`.
    pub const HOST_TIMEOUT: Field = 88..92;
    /// CRC-32 of bytes `0..CRC.start`, `u32`.
    pub const CRC: Field = 92..96;
}

/// Bits of the flags byte.
pub mod flag {
    /// Enable torque at start.
    pub const TORQUE: u8 = 1 << 0;
    /// Run the cycle benchmark instead of the cell.
    pub const BENCH: u8 = 1 << 1;
    /// Ticks clocked by the host over the clock line (co-simulation); the
    /// tick period is ignored.
    pub const HOST_CLOCK: u8 = 1 << 2;
    /// Every defined bit.
    pub const ALL: u8 = TORQUE | BENCH | HOST_CLOCK;
}

const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// The board settings next to the cell's own configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Board {
    /// Dynamixel ID of this cell's servo.
    pub servo_id: u8,
    /// The servo's Status Return Level (0, 1, 2).
    pub status_return_level: u8,
    /// Enable torque at start.
    pub torque_at_start: bool,
    /// Run the benchmark instead of the cell.
    pub bench: bool,
    /// Ticks clocked by the host over the clock line.
    pub host_clock: bool,
    /// Tick period, us; 0: tick only on new frames from both sides.
    pub tick_period_us: u32,
    /// Servo line baud rate.
    pub servo_baud: u32,
    /// Servo Return Delay Time, us.
    pub return_delay_us: u32,
    /// Bus reply margin, us.
    pub margin_us: u32,
    /// Neighbour line baud rate.
    pub neighbour_baud: u32,
    /// Stop after this many ticks (0: run forever).
    pub max_ticks: u32,
    /// With the host clock: stop when the host sent no token for this many
    /// milliseconds (0: never), so a QEMU cell whose host died stops.
    pub host_timeout_ms: u32,
}

impl Default for Board {
    /// Servo ID 1 at 1 Mbaud with the factory return delay (500 us) and
    /// level 2, torque on, a 1 ms tick period, no host clock, no limits.
    fn default() -> Self {
        Board {
            servo_id: 1,
            status_return_level: 2,
            torque_at_start: true,
            bench: false,
            host_clock: false,
            tick_period_us: 1_000,
            servo_baud: 1_000_000,
            return_delay_us: 500,
            margin_us: 200,
            neighbour_baud: 1_000_000,
            max_ticks: 0,
            host_timeout_ms: 0,
        }
    }
}

impl Board {
    /// A cell clocked by the host (co-simulation, e.g. in QEMU): servo
    /// `servo_id` at Status Return Level 1 (writes are not answered),
    /// return delay 0, 1 Mbaud on every line, 200 us margin, torque on, no
    /// tick period, no tick limit, stop after `host_timeout_ms` without a
    /// token.
    pub fn host_clocked(servo_id: u8, host_timeout_ms: u32) -> Self {
        Board {
            servo_id,
            status_return_level: 1,
            torque_at_start: true,
            bench: false,
            host_clock: true,
            tick_period_us: 0,
            servo_baud: 1_000_000,
            return_delay_us: 0,
            margin_us: 200,
            neighbour_baud: 1_000_000,
            max_ticks: 0,
            host_timeout_ms,
        }
    }

    fn flags(&self) -> u8 {
        let bit = |on: bool, b: u8| if on { b } else { 0 };
        bit(self.torque_at_start, flag::TORQUE)
            | bit(self.bench, flag::BENCH)
            | bit(self.host_clock, flag::HOST_CLOCK)
    }
}

/// Everything a board needs at start: the cell and the board settings.
#[derive(Clone, Copy, Debug)]
pub struct Block {
    /// The cell (its joint limits are not in the block: defaults; its
    /// `link_frames_per_tick` follows from `neighbour_baud` and dt).
    pub cell: CellConfig,
    /// The board.
    pub board: Board,
}

impl Default for Block {
    /// Cell 0 of 36, the `calibrated` preset, lockstep, seed 0, noise 0.01,
    /// timeout 50 ticks, and [`Board::default`].
    fn default() -> Self {
        Block {
            cell: CellConfig::new(0, Preset::Calibrated.params(36)),
            board: Board::default(),
        }
    }
}

/// Why bytes are not a usable block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// Fewer than [`LEN`] bytes.
    Truncated(usize),
    /// No magic at offset 0: no block was written (erased flash reads
    /// `0xFF`, zeroed RAM `0x00`).
    NoMagic,
    /// Unknown layout version.
    Version(u16),
    /// The length field is not [`LEN`].
    Length(u16),
    /// The stored CRC does not match the bytes.
    Crc {
        /// The CRC in the block.
        stored: u32,
        /// The CRC of the bytes.
        computed: u32,
    },
    /// The mode byte is neither 0 (lockstep) nor 1 (free-running).
    Mode(u8),
    /// Status Return Level above 2.
    StatusReturnLevel(u8),
    /// Flag bits 3-7 are set.
    Flags(u8),
    /// The model parameters fail [`Params::validate`].
    Params(ParamError),
    /// The cell ID is not below the number of cells.
    CellId {
        /// The cell ID.
        id: u32,
        /// The number of cells.
        cells: u32,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Truncated(n) => write!(f, "{n} bytes, a block has {LEN}"),
            ConfigError::NoMagic => write!(f, "no magic (no block written)"),
            ConfigError::Version(v) => write!(f, "layout version {v}, expected {VERSION}"),
            ConfigError::Length(n) => write!(f, "length field {n}, expected {LEN}"),
            ConfigError::Crc { stored, computed } => {
                write!(f, "CRC {stored:#010x} stored, {computed:#010x} computed")
            }
            ConfigError::Mode(m) => write!(f, "mode {m} (0 lockstep, 1 free-running)"),
            ConfigError::StatusReturnLevel(l) => write!(f, "Status Return Level {l} (0..=2)"),
            ConfigError::Flags(b) => write!(f, "reserved flag bits set: {b:#04x}"),
            ConfigError::Params(e) => write!(f, "parameters: {e}"),
            ConfigError::CellId { id, cells } => write!(f, "cell ID {id} not below N = {cells}"),
        }
    }
}

impl core::error::Error for ConfigError {}

impl ConfigError {
    /// What is wrong, in a few words without numbers: for images that keep
    /// `core`'s float formatting out of flash (the `Display` of
    /// [`ConfigError::Params`] formats `f32`s).
    pub fn what(&self) -> &'static str {
        match self {
            ConfigError::Truncated(_) => "block too short",
            ConfigError::NoMagic => "no magic",
            ConfigError::Version(_) => "unknown layout version",
            ConfigError::Length(_) => "wrong length field",
            ConfigError::Crc { .. } => "CRC mismatch",
            ConfigError::Mode(_) => "unknown mode",
            ConfigError::StatusReturnLevel(_) => "Status Return Level above 2",
            ConfigError::Flags(_) => "reserved flag bits set",
            ConfigError::Params(_) => "parameters fail Params::validate",
            ConfigError::CellId { .. } => "cell ID not below N",
        }
    }
}

fn u16_at(b: &[u8], f: field::Field) -> u16 {
    let mut w = [0; 2];
    w.copy_from_slice(&b[f]);
    u16::from_le_bytes(w)
}

fn u32_at(b: &[u8], f: field::Field) -> u32 {
    let mut w = [0; 4];
    w.copy_from_slice(&b[f]);
    u32::from_le_bytes(w)
}

fn u64_at(b: &[u8], f: field::Field) -> u64 {
    let mut w = [0; 8];
    w.copy_from_slice(&b[f]);
    u64::from_le_bytes(w)
}

fn f32_at(b: &[u8], f: field::Field) -> f32 {
    f32::from_bits(u32_at(b, f))
}

impl Block {
    /// Reads a block from the first [`LEN`] bytes of `b`; every field is
    /// checked (version, length, CRC, enums, flags, parameters, ID < N).
    pub fn parse(b: &[u8]) -> Result<Block, ConfigError> {
        let b = b.get(..LEN).ok_or(ConfigError::Truncated(b.len()))?;
        if b[field::MAGIC] != MAGIC {
            return Err(ConfigError::NoMagic);
        }
        let version = u16_at(b, field::VERSION);
        if version != VERSION {
            return Err(ConfigError::Version(version));
        }
        let len = u16_at(b, field::LENGTH);
        if usize::from(len) != LEN {
            return Err(ConfigError::Length(len));
        }
        let stored = u32_at(b, field::CRC);
        let computed = CRC.checksum(&b[..field::CRC.start]);
        if stored != computed {
            return Err(ConfigError::Crc { stored, computed });
        }
        let mode = match b[field::MODE] {
            0 => SyncMode::Lockstep,
            1 => SyncMode::FreeRunning,
            m => return Err(ConfigError::Mode(m)),
        };
        let level = b[field::STATUS_RETURN_LEVEL];
        if level > 2 {
            return Err(ConfigError::StatusReturnLevel(level));
        }
        let flags = b[field::FLAGS];
        if flags & !flag::ALL != 0 {
            return Err(ConfigError::Flags(flags & !flag::ALL));
        }
        let params = Params {
            gamma_act: f32_at(b, field::GAMMA_ACT),
            gamma_inh: f32_at(b, field::GAMMA_INH),
            gamma_pas: f32_at(b, field::GAMMA_PAS),
            alpha: f32_at(b, field::ALPHA),
            beta: f32_at(b, field::BETA),
            v: f32_at(b, field::V),
            s: f32_at(b, field::S),
            dt: f32_at(b, field::DT),
            cells: u32::from(u16_at(b, field::CELLS)),
        };
        params.validate().map_err(ConfigError::Params)?;
        let id = u32::from(u16_at(b, field::CELL_ID));
        if id >= params.cells {
            return Err(ConfigError::CellId {
                id,
                cells: params.cells,
            });
        }
        let mut cell = CellConfig::new(id, params);
        cell.mode = mode;
        cell.seed = u64_at(b, field::SEED);
        cell.noise = f32_at(b, field::NOISE);
        cell.neighbour_timeout_ticks = u32_at(b, field::NEIGHBOUR_TIMEOUT);
        let neighbour_baud = u32_at(b, field::NEIGHBOUR_BAUD);
        // Not stored: how many frames fit a tick follows from the line and dt.
        cell.link_frames_per_tick = frames_per_tick(neighbour_baud, params.dt);
        Ok(Block {
            cell,
            board: Board {
                servo_id: b[field::SERVO_ID],
                status_return_level: level,
                torque_at_start: flags & flag::TORQUE != 0,
                bench: flags & flag::BENCH != 0,
                host_clock: flags & flag::HOST_CLOCK != 0,
                tick_period_us: u32_at(b, field::TICK_PERIOD),
                servo_baud: u32_at(b, field::SERVO_BAUD),
                return_delay_us: u32_at(b, field::RETURN_DELAY),
                margin_us: u32_at(b, field::MARGIN),
                neighbour_baud,
                max_ticks: u32_at(b, field::MAX_TICKS),
                host_timeout_ms: u32_at(b, field::HOST_TIMEOUT),
            },
        })
    }

    /// The block's bytes, CRC included. Writes what it is given: a block
    /// [`Block::parse`] would reject (e.g. invalid parameters) is emitted
    /// as is.
    pub fn emit(&self) -> [u8; LEN] {
        let mut b = [0u8; LEN];
        let mut put = |f: field::Field, bytes: &[u8]| b[f].copy_from_slice(bytes);
        let c = &self.cell;
        let d = &self.board;
        let p = &c.params;
        put(field::MAGIC, &MAGIC);
        put(field::VERSION, &VERSION.to_le_bytes());
        put(field::LENGTH, &(LEN as u16).to_le_bytes());
        // N = 0 (and then ID 0) stands for a ring the layout cannot hold.
        let narrow = |x: u32| u16::try_from(x).unwrap_or(0);
        let (id, cells) = match narrow(p.cells) {
            0 => (0, 0),
            cells => (narrow(c.id), cells),
        };
        put(field::CELL_ID, &id.to_le_bytes());
        put(field::CELLS, &cells.to_le_bytes());
        put(field::GAMMA_ACT, &p.gamma_act.to_le_bytes());
        put(field::GAMMA_INH, &p.gamma_inh.to_le_bytes());
        put(field::GAMMA_PAS, &p.gamma_pas.to_le_bytes());
        put(field::ALPHA, &p.alpha.to_le_bytes());
        put(field::BETA, &p.beta.to_le_bytes());
        put(field::V, &p.v.to_le_bytes());
        put(field::S, &p.s.to_le_bytes());
        put(field::DT, &p.dt.to_le_bytes());
        put(field::SEED, &c.seed.to_le_bytes());
        put(field::NOISE, &c.noise.to_le_bytes());
        put(
            field::NEIGHBOUR_TIMEOUT,
            &c.neighbour_timeout_ticks.to_le_bytes(),
        );
        put(field::TICK_PERIOD, &d.tick_period_us.to_le_bytes());
        put(field::SERVO_BAUD, &d.servo_baud.to_le_bytes());
        put(field::RETURN_DELAY, &d.return_delay_us.to_le_bytes());
        put(field::MARGIN, &d.margin_us.to_le_bytes());
        put(field::NEIGHBOUR_BAUD, &d.neighbour_baud.to_le_bytes());
        put(field::MAX_TICKS, &d.max_ticks.to_le_bytes());
        put(field::HOST_TIMEOUT, &d.host_timeout_ms.to_le_bytes());
        b[field::MODE] = match c.mode {
            SyncMode::Lockstep => 0,
            SyncMode::FreeRunning => 1,
        };
        b[field::SERVO_ID] = d.servo_id;
        b[field::STATUS_RETURN_LEVEL] = d.status_return_level;
        b[field::FLAGS] = d.flags();
        let crc = CRC.checksum(&b[..field::CRC.start]);
        b[field::CRC].copy_from_slice(&crc.to_le_bytes());
        b
    }
}

#[cfg(test)]
mod tests;
