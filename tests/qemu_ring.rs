//! Cells 0, 12 and 24 of a 36-cell lockstep ring run the `crates/cell-m4f`
//! firmware in QEMU (`mps2-an386`, Cortex-M4F), the other 33 are host
//! `Cell`s; their UARTs meet the host through sockets on 127.0.0.1. For
//! 2,000 steps every frame every cell sends equals, byte for byte, what the
//! same cell sends in a pure-host ring, so the QEMU cells' morphogens are
//! bit-identical to the host's; and each QEMU cell's goal reaches its
//! servo as a real Dynamixel Protocol 2.0 WRITE packet (header, length,
//! CRC-16 checked) carrying the host cell's goal.
//!
//! QEMU is required: without `qemu-system-arm` the test fails, it never
//! passes silently (`scripts/test-all.sh` installs it). The firmware is
//! built here (`cargo build --release` in crates/cell-m4f) unless
//! `LOOPY_CELL_M4F_ELF` names an image.
// Ring code indexes neighbours (i - 1, i + 1), so index loops read best.
#![allow(clippy::needless_range_loop)]

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cell_firmware::config::Board;
use cell_firmware::{Cell, CellConfig, FrameDecoder, Morphogens, Preset, Side, TickOutput};
use common::bits;
use ring_emulator::sim::qemu::{self, QemuBoard, QemuCell, QemuCells, QemuTick, HOST_TIMEOUT_MS};

const N: usize = 36;
const STEPS: u32 = 2_000;
const QEMU_CELLS: [usize; 3] = [0, 12, 24];
const SEED: u64 = 42;

fn config(i: usize) -> CellConfig {
    let mut c = CellConfig::new(i as u32, Preset::Calibrated.params(N as u32));
    c.seed = SEED;
    c
}

fn firmware() -> PathBuf {
    if let Some(p) = std::env::var_os("LOOPY_CELL_M4F_ELF") {
        return p.into();
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    qemu::build_firmware(repo, QemuBoard::Mps2An386).unwrap_or_else(|e| panic!("{e}"))
}

/// What one cell sent in one round.
struct Sent {
    to_left: Vec<u8>,
    to_right: Vec<u8>,
}

/// The step and state in the last whole frame of `bytes`.
fn last_frame(bytes: &[u8]) -> Option<(u32, Morphogens)> {
    let mut d = FrameDecoder::new();
    let mut last = None;
    d.feed(bytes, |f| last = Some((f.step, f.state)));
    last
}

#[test]
fn qemu_cells_in_a_lockstep_ring_are_bit_identical_to_host_cells() {
    let version = qemu::qemu_version(QemuBoard::Mps2An386).unwrap_or_else(|e| {
        panic!("this test needs QEMU and cannot run it: {e} (scripts/test-all.sh installs qemu-system-arm)")
    });
    let elf = firmware();
    let t0 = Instant::now();

    // The pure-host ring.
    let mut reference: Vec<Cell> = (0..N).map(|i| Cell::new(config(i)).unwrap()).collect();
    // The mixed ring: host cells, and QEMU cells that are reaped when
    // `qemu` drops, also on a failed assertion (the panic unwinds through it).
    let mut host: Vec<Option<Cell>> = (0..N)
        .map(|i| (!QEMU_CELLS.contains(&i)).then(|| Cell::new(config(i)).unwrap()))
        .collect();
    let mut qemu = QemuCells::spawn(
        QemuBoard::Mps2An386,
        &elf,
        &QEMU_CELLS,
        config,
        |i| i as u8 + 1,
        Duration::from_secs(30),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(qemu.ids(), QEMU_CELLS);
    let pids: Vec<u32> = qemu.cells().iter().filter_map(QemuCell::pid).collect();
    assert_eq!(pids.len(), 3);

    // Bytes delivered to each cell's left / right UART in the last round.
    let mut from_left: Vec<Vec<u8>> = vec![Vec::new(); N];
    let mut from_right: Vec<Vec<u8>> = vec![Vec::new(); N];
    let mut torque_seen = [false; 3];

    for round in 0..=STEPS {
        let want: Vec<TickOutput> = reference.iter_mut().map(|c| c.tick()).collect();
        for i in 0..N {
            reference[(i + N - 1) % N].receive(Side::Right, want[i].to_left.as_bytes());
            reference[(i + 1) % N].receive(Side::Left, want[i].to_right.as_bytes());
        }

        let ticks: Vec<QemuTick> = if round == 0 {
            qemu.boot()
        } else {
            let inputs: Vec<(&[u8], &[u8])> = QEMU_CELLS
                .iter()
                .map(|&i| (from_left[i].as_slice(), from_right[i].as_slice()))
                .collect();
            qemu.round(&inputs)
        }
        .unwrap_or_else(|e| panic!("round {round}: {e}"));
        let mut ticks = ticks.into_iter();
        let mut sent: Vec<Sent> = Vec::with_capacity(N);
        for i in 0..N {
            let s = match host[i].as_mut() {
                Some(c) => {
                    let o = c.tick();
                    Sent {
                        to_left: o.to_left.as_bytes().to_vec(),
                        to_right: o.to_right.as_bytes().to_vec(),
                    }
                }
                None => {
                    let t = ticks.next().expect("one tick per QEMU cell");
                    let k = QEMU_CELLS.iter().position(|&c| c == i).unwrap();
                    for p in &t.servo_packets {
                        // FF FF FD 00 ID: every packet is for this cell's servo.
                        assert_eq!(p[4], i as u8 + 1, "servo ID of cell {i}");
                        // WRITE (0x03) of TORQUE_ENABLE (64) = 1.
                        if p[7] == 0x03 && p[8] == 64 && p[9] == 0 {
                            assert_eq!(p[10], 1, "cell {i}: torque enable value");
                            torque_seen[k] = true;
                        }
                    }
                    assert_eq!(
                        t.goal, want[i].command.ticks as i32,
                        "round {round}: cell {i}'s goal on the Dynamixel wire"
                    );
                    Sent {
                        to_left: t.to_left,
                        to_right: t.to_right,
                    }
                }
            };
            assert_eq!(
                s.to_left,
                want[i].to_left.as_bytes(),
                "round {round}: cell {i}'s frames to the left differ from the pure-host ring"
            );
            assert_eq!(
                s.to_right,
                want[i].to_right.as_bytes(),
                "round {round}: cell {i}'s frames to the right differ from the pure-host ring"
            );
            sent.push(s);
        }
        for i in 0..N {
            let l = (i + N - 1) % N;
            let r = (i + 1) % N;
            from_right[l] = sent[i].to_left.clone();
            from_left[r] = sent[i].to_right.clone();
            if let Some(c) = host[l].as_mut() {
                c.receive(Side::Right, &sent[i].to_left);
            }
            if let Some(c) = host[r].as_mut() {
                c.receive(Side::Left, &sent[i].to_right);
            }
        }

        if round == STEPS {
            // The QEMU cells' state after STEPS steps, from their last frames.
            for &i in &QEMU_CELLS {
                let (step, state) = last_frame(&sent[i].to_right).expect("a frame");
                assert_eq!(step, STEPS, "cell {i}'s step");
                assert_eq!(reference[i].step_number(), STEPS);
                assert_eq!(
                    bits(state),
                    bits(reference[i].state()),
                    "cell {i}'s morphogens after {STEPS} steps"
                );
            }
        }
    }
    assert_eq!(torque_seen, [true; 3], "TORQUE_ENABLE = 1 written at boot");
    for q in qemu.cells() {
        let log = q.log();
        assert!(
            log.contains(&format!("cell {} of 36", q.id())) && log.contains("config: block at"),
            "cell {}'s banner: {log}",
            q.id()
        );
    }
    println!(
        "{version}: {} steps, cells {QEMU_CELLS:?} in QEMU, {:.1} s",
        STEPS,
        t0.elapsed().as_secs_f64()
    );

    // Dropping the QEMU cells reaps every process.
    drop(qemu);
    for pid in pids {
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists(),
            "QEMU {pid} still running"
        );
    }
}

#[test]
fn a_failed_qemu_cell_run_leaves_no_process() {
    qemu::qemu_version(QemuBoard::Mps2An386).unwrap_or_else(|e| {
        panic!("this test needs QEMU and cannot run it: {e} (scripts/test-all.sh installs qemu-system-arm)")
    });
    let elf = firmware();
    let mut q = QemuCell::spawn(
        QemuBoard::Mps2An386,
        &elf,
        &config(5),
        &Board::host_clocked(6, HOST_TIMEOUT_MS),
        Duration::from_secs(2),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let pid = q.pid().expect("a QEMU process");
    let boot = q.first_tick().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(last_frame(&boot.to_left).map(|f| f.0), Some(0));
    // No bytes and no token: the cell must not tick, and the wait fails.
    let err = q.collect().expect_err("a tick without input");
    assert!(
        matches!(err, qemu::QemuError::Timeout(_)),
        "expected a timeout, got {err}"
    );
    // A panic with the cell alive still reaps QEMU (drop during unwinding).
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
        let _q = q;
        panic!("expected panic (simulated failure: QEMU must still be reaped)");
    }));
    assert!(r.is_err());
    assert!(
        !Path::new(&format!("/proc/{pid}")).exists(),
        "QEMU {pid} still running after the failed run"
    );
}
