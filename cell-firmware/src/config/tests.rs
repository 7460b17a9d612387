use super::*;

fn sample() -> Block {
    let mut c = Block::default();
    c.cell.id = 12;
    c.cell.seed = 0x0123_4567_89ab_cdef;
    c.cell.mode = SyncMode::FreeRunning;
    c.cell.noise = 0.02;
    c.cell.neighbour_timeout_ticks = 77;
    c.board = Board {
        servo_id: 13,
        status_return_level: 1,
        torque_at_start: false,
        bench: true,
        host_clock: true,
        tick_period_us: 0,
        servo_baud: 4_000_000,
        return_delay_us: 0,
        margin_us: 100,
        neighbour_baud: 2_000_000,
        max_ticks: 2_000,
        host_timeout_ms: 30_000,
    };
    c
}

#[test]
fn emit_parse_roundtrip() {
    let c = sample();
    let b = c.emit();
    let d = Block::parse(&b).unwrap();
    assert_eq!(d.board, c.board);
    assert_eq!(d.cell.id, 12);
    assert_eq!(d.cell.seed, c.cell.seed);
    assert_eq!(d.cell.mode, SyncMode::FreeRunning);
    assert_eq!(d.cell.params, c.cell.params);
    assert_eq!(d.cell.noise.to_bits(), c.cell.noise.to_bits());
    assert_eq!(d.cell.neighbour_timeout_ticks, 77);
    assert_eq!(d.emit(), b);
    // Longer input: the block is its first LEN bytes.
    let mut long = [0u8; 128];
    long[..LEN].copy_from_slice(&b);
    assert_eq!(Block::parse(&long).unwrap().emit(), b);
}

#[test]
fn a_ring_the_layout_cannot_hold_is_written_as_none() {
    let mut c = sample();
    c.cell.params.cells = 70_000;
    c.cell.id = 69_999;
    let b = c.emit();
    assert_eq!(
        (u16_at(&b, field::CELL_ID), u16_at(&b, field::CELLS)),
        (0, 0)
    );
    assert!(matches!(Block::parse(&b), Err(ConfigError::Params(_))));
}

#[test]
fn every_field_lands_at_its_offset() {
    let c = sample();
    let b = c.emit();
    assert_eq!(&b[field::MAGIC], b"LPCF");
    assert_eq!(u16_at(&b, field::VERSION), 1);
    assert_eq!(u16_at(&b, field::LENGTH), 96);
    assert_eq!(u16_at(&b, field::CELL_ID), 12);
    assert_eq!(u16_at(&b, field::CELLS), 36);
    assert_eq!(b[field::MODE], 1);
    assert_eq!(b[field::SERVO_ID], 13);
    assert_eq!(b[field::STATUS_RETURN_LEVEL], 1);
    assert_eq!(b[field::FLAGS], flag::BENCH | flag::HOST_CLOCK);
    assert_eq!(f32_at(&b, field::GAMMA_INH), c.cell.params.gamma_inh);
    assert_eq!(f32_at(&b, field::DT), c.cell.params.dt);
    assert_eq!(u64_at(&b, field::SEED), 0x0123_4567_89ab_cdef);
    assert_eq!(u32_at(&b, field::NEIGHBOUR_TIMEOUT), 77);
    assert_eq!(u32_at(&b, field::SERVO_BAUD), 4_000_000);
    assert_eq!(u32_at(&b, field::NEIGHBOUR_BAUD), 2_000_000);
    assert_eq!(u32_at(&b, field::MAX_TICKS), 2_000);
    assert_eq!(u32_at(&b, field::HOST_TIMEOUT), 30_000);
    assert_eq!(u32_at(&b, field::CRC), CRC.checksum(&b[..92]));
    // The fields tile the block with no gap and no overlap.
    let ranges = [
        field::MAGIC,
        field::VERSION,
        field::LENGTH,
        field::CELL_ID,
        field::CELLS,
        12..13,
        13..14,
        14..15,
        15..16,
        field::GAMMA_ACT,
        field::GAMMA_INH,
        field::GAMMA_PAS,
        field::ALPHA,
        field::BETA,
        field::V,
        field::S,
        field::DT,
        field::SEED,
        field::NOISE,
        field::NEIGHBOUR_TIMEOUT,
        field::TICK_PERIOD,
        field::SERVO_BAUD,
        field::RETURN_DELAY,
        field::MARGIN,
        field::NEIGHBOUR_BAUD,
        field::MAX_TICKS,
        field::HOST_TIMEOUT,
        field::CRC,
    ];
    assert!(ranges.windows(2).all(|w| w[0].end == w[1].start));
    assert_eq!(ranges[ranges.len() - 1].end, LEN);
}

/// The bytes the cell-m4f image and `ring-emulator/src/qemu.rs`
/// (`config_block(cell 12 of 36, calibrated, seed 7,
/// BoardSettings::lockstep(13))`) wrote before this module existed.
#[test]
fn layout_is_version_1_as_before() {
    let mut cell = CellConfig::new(12, Preset::Calibrated.params(36));
    cell.seed = 7;
    let b = Block {
        cell,
        board: Board::host_clocked(13, 30_000),
    }
    .emit();
    assert_eq!(b, GOLDEN);
}

const GOLDEN: [u8; LEN] = [
    0x4c, 0x50, 0x43, 0x46, 0x01, 0x00, 0x60, 0x00, 0x0c, 0x00, 0x24, 0x00, 0x00, 0x0d, 0x01, 0x05,
    0x00, 0x00, 0x80, 0x3f, 0x00, 0x00, 0xfa, 0x43, 0x00, 0x00, 0x80, 0x3f, 0x6f, 0x12, 0x83, 0x3a,
    0x00, 0x00, 0x61, 0x43, 0x00, 0x00, 0x80, 0x3f, 0x00, 0x00, 0x40, 0x3f, 0x6f, 0x12, 0x83, 0x3a,
    0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0a, 0xd7, 0x23, 0x3c, 0x32, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x40, 0x42, 0x0f, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc8, 0x00, 0x00, 0x00,
    0x40, 0x42, 0x0f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x30, 0x75, 0x00, 0x00, 0x00, 0x9b, 0xd1, 0x9c,
];

#[test]
fn rejects_name_the_fault() {
    let good = Block::default().emit();
    assert_eq!(
        Block::parse(&good[..95]).unwrap_err(),
        ConfigError::Truncated(95)
    );
    assert_eq!(Block::parse(&[0; LEN]).unwrap_err(), ConfigError::NoMagic);
    assert_eq!(
        Block::parse(&[0xFF; LEN]).unwrap_err(),
        ConfigError::NoMagic
    );
    let mut b = good;
    b[30] ^= 1;
    assert!(matches!(
        Block::parse(&b).unwrap_err(),
        ConfigError::Crc { .. }
    ));
    // Re-sign a modified block.
    let resign = |mut b: [u8; LEN]| {
        let crc = CRC.checksum(&b[..92]);
        b[92..].copy_from_slice(&crc.to_le_bytes());
        b
    };
    let with = |o: usize, v: u8| {
        let mut b = good;
        b[o] = v;
        resign(b)
    };
    assert_eq!(
        Block::parse(&with(4, 2)).unwrap_err(),
        ConfigError::Version(2)
    );
    assert_eq!(
        Block::parse(&with(6, 95)).unwrap_err(),
        ConfigError::Length(95)
    );
    assert_eq!(
        Block::parse(&with(12, 2)).unwrap_err(),
        ConfigError::Mode(2)
    );
    assert_eq!(
        Block::parse(&with(14, 3)).unwrap_err(),
        ConfigError::StatusReturnLevel(3)
    );
    assert_eq!(
        Block::parse(&with(15, 0x09)).unwrap_err(),
        ConfigError::Flags(0x08)
    );
    let mut c = Block::default();
    c.cell.id = 36;
    assert_eq!(
        Block::parse(&c.emit()).unwrap_err(),
        ConfigError::CellId { id: 36, cells: 36 }
    );
    let mut c = Block::default();
    c.cell.params.dt = 1.0;
    assert!(matches!(
        Block::parse(&c.emit()).unwrap_err(),
        ConfigError::Params(ParamError::DtTooLarge { .. })
    ));
}

#[test]
fn what_names_the_fault() {
    assert_eq!(
        ConfigError::Crc {
            stored: 1,
            computed: 2
        }
        .what(),
        "CRC mismatch"
    );
    assert_eq!(ConfigError::NoMagic.what(), "no magic");
}

#[test]
fn crc_is_zlib_crc32() {
    // Host tools compute the CRC with zlib's crc32.
    assert_eq!(CRC.checksum(b"123456789"), 0xCBF4_3926);
}

proptest::proptest! {
    #[test]
    fn any_bytes_parse_without_panic(
        noise in proptest::collection::vec(0u8.., LEN),
        len in 0..=LEN,
        resign: bool,
    ) {
        // A valid block with bytes flipped, cut short, its CRC fixed or not.
        let mut b = Block::default().emit();
        for (x, n) in b.iter_mut().zip(&noise).skip(4) {
            *x ^= n;
        }
        if resign {
            let crc = CRC.checksum(&b[..field::CRC.start]);
            b[field::CRC].copy_from_slice(&crc.to_le_bytes());
        }
        let _ = Block::parse(&b[..len]);
    }

    #[test]
    fn any_valid_block_roundtrips(id in 0u32..36, seed: u64, servo: u8, words: [u32; 8]) {
        let mut c = Block::default();
        c.cell.id = id;
        c.cell.seed = seed;
        c.board.servo_id = servo;
        let d = &mut c.board;
        [d.tick_period_us, d.servo_baud, d.return_delay_us, d.margin_us] = [words[0], words[1], words[2], words[3]];
        [d.neighbour_baud, d.max_ticks, d.host_timeout_ms, c.cell.neighbour_timeout_ticks] = [words[4], words[5], words[6], words[7]];
        let b = c.emit();
        let p = Block::parse(&b).unwrap();
        proptest::prop_assert_eq!(p.board, c.board);
        proptest::prop_assert_eq!(p.emit(), b);
    }
}
