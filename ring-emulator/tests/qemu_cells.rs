//! `Ring` with cells run as firmware in QEMU: the same ring as on the host,
//! bit for bit, and the QEMU cells' goals reach their virtual servos.

use std::path::{Path, PathBuf};
use std::time::Duration;

use cell_firmware::Preset;
use ring_emulator::qemu;
use ring_emulator::ring::{Mode, QemuSetup, Ring, RingConfig};

fn firmware() -> PathBuf {
    if let Some(p) = std::env::var_os("LOOPY_CELL_M4F_ELF") {
        return p.into();
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/cell-m4f");
    qemu::build_firmware(&dir).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_ring_with_qemu_cells_equals_the_host_ring() {
    qemu::qemu_version().unwrap_or_else(|e| {
        panic!("this test needs QEMU and cannot run it: {e} (scripts/test-all.sh installs qemu-system-arm)")
    });
    let base = RingConfig::new(Preset::Calibrated3Lobes.params(36));
    let mut host = Ring::new(base.clone(), Mode::Fidelity).unwrap();
    let mut mixed_cfg = base;
    mixed_cfg.qemu = Some(QemuSetup {
        firmware: firmware(),
        cells: vec![0, 12, 24],
        timeout: Duration::from_secs(30),
    });
    let mut mixed = Ring::new(mixed_cfg, Mode::Fidelity).unwrap();
    for _ in 0..400 {
        host.tick().unwrap();
        mixed.tick().unwrap();
    }
    for i in 0..36 {
        let (a, b) = (host.morphogens(i), mixed.morphogens(i));
        assert_eq!(
            [a.act.to_bits(), a.inh.to_bits(), a.pas.to_bits()],
            [b.act.to_bits(), b.inh.to_bits(), b.pas.to_bits()],
            "cell {i}"
        );
        assert_eq!(host.step_number(i), mixed.step_number(i), "cell {i}");
    }
    assert!(mixed.step_number(0) >= 398);
    // The QEMU cells' goals reached their servos as Dynamixel packets.
    for i in [0, 12, 24] {
        let goal = |r: &Ring| r.servo(i).unwrap().device().goal_position();
        let on = mixed.servo(i).unwrap().device().torque_enabled();
        assert!(on, "cell {i}: torque");
        assert!((goal(&host) - goal(&mixed)).abs() <= 1, "cell {i}");
    }
    assert_eq!(host.body().positions(), mixed.body().positions());
}
