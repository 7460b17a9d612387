//! The config block: cell ID, model parameters and board settings, set by
//! the host at load time.
//!
//! The firmware reserves [`BLOCK_LEN`] bytes at [`BLOCK_ADDR`] (a `NOLOAD`
//! section at the top of SSRAM1, see `memory.x`). The ELF puts no bytes
//! there, so QEMU's generic loader can fill it without overlapping the image:
//!
//! ```text
//! qemu-system-arm -M mps2-an386 ... -kernel cell-m4f \
//!     -device loader,file=cfg.bin,addr=0x003FF000
//! ```
//!
//! On a board with flash, the block is one flash page written separately
//! (e.g. by the flashing tool at that address).
//!
//! Layout, little-endian, 96 bytes:
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | `[u8; 4]` | magic `b"LPCF"` |
//! | 4 | `u16` | layout version, 1 |
//! | 6 | `u16` | block length, 96 |
//! | 8 | `u16` | cell ID (position in the ring) |
//! | 10 | `u16` | cells in the ring N |
//! | 12 | `u8` | mode: 0 lockstep, 1 free-running |
//! | 13 | `u8` | servo ID on the Dynamixel bus |
//! | 14 | `u8` | servo Status Return Level (0, 1, 2) |
//! | 15 | `u8` | flags: bit 0 enable torque at start, bit 1 bench mode, bit 2 ticks clocked by the host on UART3 |
//! | 16..48 | `f32` x 8 | gamma_act, gamma_inh, gamma_pas, alpha, beta, v, s, dt |
//! | 48 | `u64` | noise seed (ring-wide) |
//! | 56 | `f32` | noise amplitude |
//! | 60 | `u32` | neighbour timeout, ticks |
//! | 64 | `u32` | tick period, us (0: tick only when both sides sent a new frame) |
//! | 68 | `u32` | servo baud rate |
//! | 72 | `u32` | servo Return Delay Time, us |
//! | 76 | `u32` | Bus reply margin, us |
//! | 80 | `u32` | neighbour baud rate |
//! | 84 | `u32` | stop after this many ticks and exit over semihosting (0: never) |
//! | 88 | `u32` | host clock: exit when no token came for this many ms (0: never) |
//! | 92 | `u32` | CRC-32 (ISO-HDLC, as zlib's `crc32`) of bytes 0..92 |
//!
//! A block with the wrong magic is "absent" (defaults are used); one with
//! the magic but a wrong version, length, CRC or invalid parameters is
//! "invalid" (defaults are used too, and the banner says why).

use cell_firmware::{CellConfig, Params, Preset, SyncMode};

/// Address of the block on QEMU mps2-an386 (see `memory.x`).
pub const BLOCK_ADDR: u32 = 0x003F_F000;
/// Size of the block.
pub const BLOCK_LEN: usize = 96;
/// The magic at offset 0.
pub const MAGIC: [u8; 4] = *b"LPCF";
/// The layout version at offset 4.
pub const VERSION: u16 = 1;

/// Flag bit 0: enable torque at start.
pub const FLAG_TORQUE: u8 = 1 << 0;
/// Flag bit 1: run the cycle benchmark instead of the cell, then exit.
pub const FLAG_BENCH: u8 = 1 << 1;
/// Flag bit 2: ticks are clocked by the host over UART3 (co-simulation,
/// see `pacing::HostClock`); the tick period is ignored.
pub const FLAG_HOST_CLOCK: u8 = 1 << 2;

const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Board settings next to the cell's own configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Board {
    /// Dynamixel ID of this cell's servo.
    pub servo_id: u8,
    /// The servo's Status Return Level.
    pub status_return_level: u8,
    /// Enable torque at start.
    pub torque_at_start: bool,
    /// Run the benchmark instead of the cell.
    pub bench: bool,
    /// Ticks clocked by the host over UART3.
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
    /// Exit after this many ticks (0: run forever).
    pub max_ticks: u32,
    /// With the host clock: exit when the host sent no token for this many
    /// milliseconds (0: never), so a QEMU cell whose host died stops.
    pub host_timeout_ms: u32,
}

/// Everything the firmware needs at start.
#[derive(Clone, Copy, Debug)]
pub struct Config {
    /// The cell.
    pub cell: CellConfig,
    /// The board.
    pub board: Board,
}

/// Where the configuration came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A valid block.
    Block,
    /// No magic at [`BLOCK_ADDR`]: defaults.
    Absent,
    /// Magic present but the block is unusable: defaults.
    Invalid(Invalid),
}

/// Why a block with the magic was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Invalid {
    /// Unknown layout version.
    Version(u16),
    /// Wrong length field.
    Length(u16),
    /// CRC mismatch.
    Crc,
    /// Mode byte not 0 or 1, or Status Return Level above 2.
    Field,
    /// The parameters fail `Params::validate`, or the cell ID is not below N.
    Params,
}

impl Default for Config {
    /// Cell 0 of 36, the `calibrated` preset, lockstep, servo ID 1 at
    /// 1 Mbaud with factory return delay (500 us) and level 2, torque on,
    /// a 1 ms tick period.
    fn default() -> Self {
        Config {
            cell: CellConfig::new(0, Preset::Calibrated.params(36)),
            board: Board {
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
            },
        }
    }
}

fn u16_at(b: &[u8; BLOCK_LEN], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}

fn u32_at(b: &[u8; BLOCK_LEN], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

fn f32_at(b: &[u8; BLOCK_LEN], o: usize) -> f32 {
    f32::from_bits(u32_at(b, o))
}

impl Config {
    /// Parses a block; defaults with the reason when it is absent or invalid.
    pub fn parse(b: &[u8; BLOCK_LEN]) -> (Config, Source) {
        match Self::try_parse(b) {
            Ok(c) => (c, Source::Block),
            Err(s) => (Config::default(), s),
        }
    }

    fn try_parse(b: &[u8; BLOCK_LEN]) -> Result<Config, Source> {
        if b[0..4] != MAGIC {
            return Err(Source::Absent);
        }
        let bad = |i| Err(Source::Invalid(i));
        let version = u16_at(b, 4);
        if version != VERSION {
            return bad(Invalid::Version(version));
        }
        let len = u16_at(b, 6);
        if usize::from(len) != BLOCK_LEN {
            return bad(Invalid::Length(len));
        }
        if CRC.checksum(&b[..BLOCK_LEN - 4]) != u32_at(b, BLOCK_LEN - 4) {
            return bad(Invalid::Crc);
        }
        let mode = match b[12] {
            0 => SyncMode::Lockstep,
            1 => SyncMode::FreeRunning,
            _ => return bad(Invalid::Field),
        };
        if b[14] > 2 {
            return bad(Invalid::Field);
        }
        let params = Params {
            gamma_act: f32_at(b, 16),
            gamma_inh: f32_at(b, 20),
            gamma_pas: f32_at(b, 24),
            alpha: f32_at(b, 28),
            beta: f32_at(b, 32),
            v: f32_at(b, 36),
            s: f32_at(b, 40),
            dt: f32_at(b, 44),
            cells: u16_at(b, 10),
        };
        let id = u16_at(b, 8);
        if params.validate().is_err() || id >= params.cells {
            return bad(Invalid::Params);
        }
        let mut cell = CellConfig::new(id, params);
        cell.mode = mode;
        cell.seed = u64::from(u32_at(b, 48)) | (u64::from(u32_at(b, 52)) << 32);
        cell.noise = f32_at(b, 56);
        cell.neighbour_timeout_ticks = u32_at(b, 60);
        let flags = b[15];
        Ok(Config {
            cell,
            board: Board {
                servo_id: b[13],
                status_return_level: b[14],
                torque_at_start: flags & FLAG_TORQUE != 0,
                bench: flags & FLAG_BENCH != 0,
                host_clock: flags & FLAG_HOST_CLOCK != 0,
                tick_period_us: u32_at(b, 64),
                servo_baud: u32_at(b, 68),
                return_delay_us: u32_at(b, 72),
                margin_us: u32_at(b, 76),
                neighbour_baud: u32_at(b, 80),
                max_ticks: u32_at(b, 84),
                host_timeout_ms: u32_at(b, 88),
            },
        })
    }

    /// The block for this configuration (what the host writes).
    pub fn encode(&self) -> [u8; BLOCK_LEN] {
        let mut b = [0u8; BLOCK_LEN];
        let c = &self.cell;
        let d = &self.board;
        b[0..4].copy_from_slice(&MAGIC);
        b[4..6].copy_from_slice(&VERSION.to_le_bytes());
        b[6..8].copy_from_slice(&(BLOCK_LEN as u16).to_le_bytes());
        b[8..10].copy_from_slice(&c.id.to_le_bytes());
        b[10..12].copy_from_slice(&c.params.cells.to_le_bytes());
        b[12] = match c.mode {
            SyncMode::Lockstep => 0,
            SyncMode::FreeRunning => 1,
        };
        b[13] = d.servo_id;
        b[14] = d.status_return_level;
        let flag = |on: bool, bit: u8| if on { bit } else { 0 };
        b[15] = flag(d.torque_at_start, FLAG_TORQUE)
            | flag(d.bench, FLAG_BENCH)
            | flag(d.host_clock, FLAG_HOST_CLOCK);
        let p = &c.params;
        for (i, v) in [
            p.gamma_act,
            p.gamma_inh,
            p.gamma_pas,
            p.alpha,
            p.beta,
            p.v,
            p.s,
            p.dt,
        ]
        .into_iter()
        .enumerate()
        {
            b[16 + 4 * i..20 + 4 * i].copy_from_slice(&v.to_le_bytes());
        }
        b[48..56].copy_from_slice(&c.seed.to_le_bytes());
        b[56..60].copy_from_slice(&c.noise.to_le_bytes());
        let words = [
            c.neighbour_timeout_ticks,
            d.tick_period_us,
            d.servo_baud,
            d.return_delay_us,
            d.margin_us,
            d.neighbour_baud,
            d.max_ticks,
            d.host_timeout_ms,
        ];
        for (i, w) in words.into_iter().enumerate() {
            b[60 + 4 * i..64 + 4 * i].copy_from_slice(&w.to_le_bytes());
        }
        let crc = CRC.checksum(&b[..BLOCK_LEN - 4]);
        b[BLOCK_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip() {
        let mut c = Config::default();
        c.cell.id = 12;
        c.cell.seed = 0x0123_4567_89ab_cdef;
        c.cell.mode = SyncMode::FreeRunning;
        c.board.servo_id = 13;
        c.board.tick_period_us = 0;
        c.board.max_ticks = 2000;
        c.board.host_clock = true;
        c.board.host_timeout_ms = 30_000;
        let b = c.encode();
        let (d, src) = Config::parse(&b);
        assert_eq!(src, Source::Block);
        assert_eq!(d.board, c.board);
        assert_eq!(d.cell.id, 12);
        assert_eq!(d.cell.seed, c.cell.seed);
        assert_eq!(d.cell.mode, SyncMode::FreeRunning);
        assert_eq!(d.cell.params, c.cell.params);
        assert_eq!(d.encode(), b);
    }

    #[test]
    fn absent_and_invalid_give_defaults() {
        let (c, s) = Config::parse(&[0; BLOCK_LEN]);
        assert_eq!(s, Source::Absent);
        assert_eq!(c.board, Config::default().board);
        let good = Config::default().encode();
        let mut b = good;
        b[30] ^= 1;
        assert_eq!(Config::parse(&b).1, Source::Invalid(Invalid::Crc));
        let mut b = good;
        b[4] = 2;
        assert_eq!(Config::parse(&b).1, Source::Invalid(Invalid::Version(2)));
        let mut c = Config::default();
        c.cell.id = 36;
        assert_eq!(
            Config::parse(&c.encode()).1,
            Source::Invalid(Invalid::Params)
        );
    }

    #[test]
    fn crc_is_zlib_crc32() {
        // The host tools compute the CRC with zlib's crc32.
        assert_eq!(CRC.checksum(b"123456789"), 0xCBF4_3926);
    }
}
