//! `Ring` with cells run as firmware in QEMU, on each board image: the same
//! ring as on the host, bit for bit, and the QEMU cells' goals reach their
//! virtual servos.
//!
//! QEMU is required: without `qemu-system-arm` these tests fail, they never
//! pass silently (`scripts/test-all.sh` installs it). The images are built
//! here unless `LOOPY_CELL_M4F_ELF` / `LOOPY_CELL_STM32F4_ELF` name one.

use std::path::{Path, PathBuf};
use std::time::Duration;

use cell_firmware::Preset;
use ring_emulator::sim::qemu::{self, QemuBoard};
use ring_emulator::sim::{Mode, QemuSetup, Ring, RingConfig};

fn firmware(board: QemuBoard) -> PathBuf {
    let var = match board {
        QemuBoard::Mps2An386 => "LOOPY_CELL_M4F_ELF",
        QemuBoard::Netduinoplus2 => "LOOPY_CELL_STM32F4_ELF",
    };
    if let Some(p) = std::env::var_os(var) {
        return p.into();
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    qemu::build_firmware(&repo, board).unwrap_or_else(|e| panic!("{e}"))
}

fn mixed_ring_equals_the_host_ring(board: QemuBoard, ticks: usize) {
    qemu::qemu_version(board).unwrap_or_else(|e| {
        panic!("this test needs QEMU and cannot run it: {e} (scripts/test-all.sh installs qemu-system-arm)")
    });
    let base = RingConfig::new(Preset::Calibrated3Lobes.params(36));
    let mut host = Ring::new(base.clone(), Mode::Fidelity).unwrap();
    let mut mixed_cfg = base;
    mixed_cfg.qemu = Some(QemuSetup {
        board,
        firmware: firmware(board),
        cells: vec![0, 12, 24],
        timeout: Duration::from_secs(30),
    });
    let mut mixed = Ring::new(mixed_cfg, Mode::Fidelity).unwrap();
    for _ in 0..ticks {
        host.tick().unwrap();
        mixed.tick().unwrap();
    }
    for i in 0..36 {
        let (a, b) = (host.morphogens(i), mixed.morphogens(i));
        assert_eq!(
            [a.act.to_bits(), a.inh.to_bits(), a.pas.to_bits()],
            [b.act.to_bits(), b.inh.to_bits(), b.pas.to_bits()],
            "{board:?} cell {i}"
        );
        assert_eq!(host.step_number(i), mixed.step_number(i), "cell {i}");
    }
    assert!(mixed.step_number(0) as usize >= ticks - 2);
    // The QEMU cells' goals reached their servos as Dynamixel packets.
    for i in [0, 12, 24] {
        let goal = |r: &Ring| r.servo(i).unwrap().device().goal_position();
        let on = mixed.servo(i).unwrap().device().torque_enabled();
        assert!(on, "cell {i}: torque");
        assert!((goal(&host) - goal(&mixed)).abs() <= 1, "cell {i}");
    }
    assert_eq!(host.body().positions(), mixed.body().positions());
}

#[test]
fn a_ring_with_mps2_an386_cells_equals_the_host_ring() {
    mixed_ring_equals_the_host_ring(QemuBoard::Mps2An386, 400);
}

#[test]
fn a_ring_with_netduinoplus2_cells_equals_the_host_ring() {
    mixed_ring_equals_the_host_ring(QemuBoard::Netduinoplus2, 400);
}

#[test]
fn a_reboot_of_a_qemu_cell_is_refused_before_the_run() {
    use ring_emulator::sim::faults::{FaultError, FaultInjector, FaultSchedule};
    qemu::qemu_version(QemuBoard::Mps2An386).unwrap_or_else(|e| {
        panic!("this test needs QEMU and cannot run it: {e} (scripts/test-all.sh installs qemu-system-arm)")
    });
    let mut cfg = RingConfig::new(Preset::Calibrated3Lobes.params(12));
    cfg.qemu = Some(QemuSetup {
        board: QemuBoard::Mps2An386,
        firmware: firmware(QemuBoard::Mps2An386),
        cells: vec![4],
        timeout: Duration::from_secs(30),
    });
    let mut ring = Ring::new(cfg, Mode::Fidelity).unwrap();
    let schedule = |text: &str| FaultSchedule::new(vec![text.parse().unwrap()]);
    let refused = FaultInjector::new(schedule("reboot:4@1"), &mut ring, 2.0).unwrap_err();
    assert!(
        matches!(refused, FaultError::QemuReboot { .. }),
        "{refused}"
    );
    assert!(refused.to_string().contains("runs as firmware in QEMU"));
    // Faults the host applies on the cell's wires still work.
    FaultInjector::new(schedule("silent:4@1+0.5"), &mut ring, 2.0).unwrap();
    FaultInjector::new(schedule("reboot:5@1"), &mut ring, 2.0).unwrap();
}
