//! Writes the seed corpora in seeds/<target>/: real frames of a running
//! ring, and scripts in the layout `cell_firmware::invariants` reads. Each
//! seed is run through its target's checks first, and must reach what it
//! was written for (frames decoded, steps taken).
//!
//! cargo run --example seeds              (writes them)
//! cargo run --example seeds -- --check   (CI: they match this file)

use cell_firmware::invariants::{run_cell, run_decoder};
use cell_firmware::{Cell, CellConfig, Preset, Side, SyncMode, TickOutput};
use fuzz_seeds::Seeds;

/// The ring the seeds come from: 3 cells of the 3-lobe preset, as
/// `cell_config` reads the header below.
const PRESET: u8 = 2; // Preset::ALL[2], Calibrated3Lobes
const NOISE: u8 = 3; // 3 / 255
const TIMEOUT: u32 = 8;

fn ring_config(id: u16) -> CellConfig {
    let mut c = CellConfig::new(u32::from(id), Preset::ALL[usize::from(PRESET)].params(3));
    c.mode = SyncMode::Lockstep;
    c.neighbour_timeout_ticks = TIMEOUT;
    c.link_frames_per_tick = 2;
    c.seed = 0;
    c.noise = f32::from(NOISE) / 255.0;
    c
}

/// `cell_config`'s bytes for cell `id` of that ring: preset, cells - 3,
/// no tweak (3 bytes), id, flags (lockstep, 2 frames per tick, timeout),
/// seed (4 bytes), noise, joint limits -2 and +2 rad (about).
fn header(id: u8) -> Vec<u8> {
    let flags = (2 << 1) | (TIMEOUT as u8) << 3;
    let mut h = vec![PRESET, 0, 0, 0, 0, id, flags];
    h.extend_from_slice(&0u32.to_le_bytes());
    h.extend_from_slice(&[NOISE, (-64i8) as u8, 64]);
    h
}

/// What cell 1 hears in `ticks` rounds of the ring: per round, the bytes
/// from its left and its right neighbour.
fn ring_traffic(ticks: usize) -> Vec<(Vec<u8>, Vec<u8>)> {
    let mut cells: Vec<Cell> = (0..3)
        .map(|id| Cell::new(ring_config(id)).expect("a preset"))
        .collect();
    let mut heard = Vec::new();
    for _ in 0..ticks {
        let outs: Vec<TickOutput> = cells.iter_mut().map(Cell::tick).collect();
        for (i, o) in outs.iter().enumerate() {
            cells[(i + 2) % 3].receive(Side::Right, o.to_left.as_bytes());
            cells[(i + 1) % 3].receive(Side::Left, o.to_right.as_bytes());
        }
        heard.push((
            outs[0].to_right.as_bytes().to_vec(),
            outs[2].to_left.as_bytes().to_vec(),
        ));
    }
    heard
}

/// A cell script: cell 1 of the ring hears what it would in the ring (op
/// 0: raw bytes on a side, length below 80) and ticks once a round (op 7).
fn cell_script(rounds: &[(Vec<u8>, Vec<u8>)], every: impl Fn(usize, &mut Vec<u8>)) -> Vec<u8> {
    let mut s = header(1);
    for (k, (left, right)) in rounds.iter().enumerate() {
        s.push(7);
        for (op, bytes) in [(0u8, left), (8, right)] {
            s.extend_from_slice(&[op, bytes.len() as u8]);
            s.extend_from_slice(bytes);
        }
        every(k, &mut s);
    }
    s
}

fn main() {
    let out = Seeds::from_args(env!("CARGO_MANIFEST_DIR"));
    let rounds = ring_traffic(24);

    // frame_decoder: byte 0 even = raw bytes (chunks up to 1 + byte0/2),
    // byte 1 seeds the chunk lengths.
    let dir = "frame_decoder";
    let frames: Vec<u8> = rounds.iter().flat_map(|(l, _)| l.clone()).collect();
    let raw = [&[0x20, 7][..], &frames].concat();
    assert!(run_decoder(&raw).frames_ok > 20);
    out.write(dir, "ring", &raw);
    let mut noisy = frames[..6 * 72].to_vec();
    for k in (5..noisy.len()).step_by(29) {
        noisy[k] ^= 0x10;
    }
    noisy.splice(100..100, [0xA5, 0x5A, 0x00, 0x13]);
    let noisy = [&[0x08, 1][..], &noisy].concat();
    let s = run_decoder(&noisy);
    assert!(s.corrected > 0 && s.crc_errors > 0, "{s:?}");
    out.write(dir, "noisy", &noisy);
    // Byte 0 odd = a built stream: op 1 a frame from fields (step, act,
    // inh, pas as bits, flags), 3 repeats it, 2 | n << 3 corrupts n bytes
    // (position, xor), 0 | n << 3 is n bytes of garbage, 5 a valid payload
    // of another version (then version, reserved flags).
    let mut built = vec![0x41, 9];
    let fields = |step: u32, act: f32, flags: u8| {
        let mut f = step.to_le_bytes().to_vec();
        for x in [act, 0.25, 0.17] {
            f.extend_from_slice(&x.to_bits().to_le_bytes());
        }
        f.push(flags);
        f
    };
    built.push(1);
    built.extend(fields(7, 0.5, 1));
    built.push(3);
    built.push(2 | 3 << 3);
    built.extend(fields(8, 0.5, 1));
    built.extend_from_slice(&[4, 0xFF, 20, 0x01, 30, 0x80]);
    built.push(4 << 3);
    built.extend_from_slice(&[0xA5, 0x5A, 2, 0]);
    built.push(1);
    built.extend(fields(9, f32::NAN, 0));
    built.push(5);
    built.extend(fields(10, 0.5, 0));
    built.extend_from_slice(&[3, 0]);
    let s = run_decoder(&built);
    assert!(
        s.frames_ok == 2 && s.copies == 1 && s.bad_values == 1 && s.version_errors == 1,
        "{s:?}"
    );
    out.write(dir, "built", &built);

    // cell: cell 1 of the ring, hearing what it hears there: it steps on
    // every round but the first.
    let dir = "cell";
    let script = cell_script(&rounds, |_, _| {});
    let run = run_cell(&script);
    assert!(run.advanced >= 23, "{run:?}");
    out.write(dir, "ring", &script);
    // The same with a reboot half way, a torque change and silences.
    let script = cell_script(&rounds, |k, s| match k {
        8 => s.push(4),
        12 => s.push(5 | 16),
        16 => s.push(7 | 3 << 4),
        _ => {}
    });
    let run = run_cell(&script);
    assert!(run.advanced > 10, "{run:?}");
    out.write(dir, "faults", &script);
    // A poisoned frame (op 1; its step the cell's own, the state's bits
    // given: act 1e6; whole), a frame of its own state with 2 bytes
    // corrupted (op 2) cut after 18 bytes, then the ring.
    let mut script = header(1);
    script.extend_from_slice(&[1, 3 << 2, 0]);
    script.extend_from_slice(&1e6f32.to_bits().to_le_bytes());
    script.extend_from_slice(&0.1f32.to_bits().to_le_bytes());
    script.extend_from_slice(&0.1f32.to_bits().to_le_bytes());
    script.push(36);
    script.extend_from_slice(&[2 | 8 | 2 << 4, 1 << 2, 0, 5, 0x40, 30, 0x02, 18]);
    script.extend_from_slice(&cell_script(&rounds[..8], |_, _| {})[header(1).len()..]);
    let run = run_cell(&script);
    assert!(run.advanced > 0, "{run:?}");
    out.write(dir, "poison", &script);
}
