//! The boards a cell image runs on under QEMU: the machine, the image's
//! crate and build, where it reads its config block and how its serial
//! ports map to the host's four lines.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::QemuError;

/// The boards a cell image runs on under QEMU, named by QEMU's machine
/// (strum's; a test pins them to the image's own wiring).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, strum::EnumString, strum::IntoStaticStr, strum::VariantArray,
)]
pub enum QemuBoard {
    /// `crates/cell-m4f` on QEMU's `mps2-an386` (Cortex-M4F, CMSDK UARTs).
    #[strum(serialize = "mps2-an386")]
    Mps2An386,
    /// `crates/cell-stm32f4` (stm32f4xx-hal, `qemu` feature) on QEMU's
    /// `netduinoplus2` (STM32F405).
    #[strum(serialize = "netduinoplus2")]
    Netduinoplus2,
}

pub(super) use cell_firmware::config::qemu::SerialLine as Line;
use cell_firmware::config::qemu::{QemuMachine, MPS2_AN386, NETDUINOPLUS2};

impl QemuBoard {
    /// The image's QEMU wiring, as the image itself reads it.
    pub(super) fn wiring(self) -> &'static QemuMachine {
        match self {
            QemuBoard::Mps2An386 => &MPS2_AN386,
            QemuBoard::Netduinoplus2 => &NETDUINOPLUS2,
        }
    }

    /// QEMU's machine name (`-M`), also the board's name on the command line.
    pub fn machine(self) -> &'static str {
        self.into()
    }

    /// The image's crate, relative to the repository.
    pub(crate) fn crate_dir(self) -> &'static str {
        match self {
            QemuBoard::Mps2An386 => "crates/cell-m4f",
            QemuBoard::Netduinoplus2 => "crates/cell-stm32f4",
        }
    }

    /// Features of the QEMU build of the image.
    fn features(self) -> &'static [&'static str] {
        match self {
            QemuBoard::Mps2An386 => &[],
            QemuBoard::Netduinoplus2 => &["--features", "qemu"],
        }
    }

    /// The release ELF, relative to the image's crate.
    fn elf(self) -> &'static str {
        match self {
            QemuBoard::Mps2An386 => "target/thumbv7em-none-eabihf/release/cell-m4f",
            QemuBoard::Netduinoplus2 => "target/thumbv7em-none-eabihf/release/cell-stm32f4",
        }
    }

    /// Where the image reads its config block (the boards' `memory.x`).
    pub(crate) fn config_addr(self) -> u32 {
        self.wiring().config_addr
    }

    /// What each `-serial` option carries, in QEMU's order.
    pub(super) fn serial_lines(self) -> &'static [Line] {
        self.wiring().serials
    }
}

/// Checks that `qemu-system-arm` runs and knows `board`; its version line.
pub fn qemu_version(board: QemuBoard) -> Result<String, QemuError> {
    let out = Command::new("qemu-system-arm")
        .args(["-M", "help"])
        .output()
        .map_err(|e| QemuError::NoQemu(e.to_string()))?;
    let machines = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || !machines.contains(board.machine()) {
        return Err(QemuError::NoQemu(format!("no {} machine", board.machine())));
    }
    let v = Command::new("qemu-system-arm")
        .arg("--version")
        .output()
        .map_err(|e| QemuError::NoQemu(e.to_string()))?;
    Ok(String::from_utf8_lossy(&v.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .to_string())
}

/// Builds `board`'s release image for QEMU in the repository at `repo` and
/// returns its path. The build runs in the crate's own workspace and target
/// directory; the caller's `CARGO_TARGET_DIR` and flags are not passed on.
pub fn build_firmware(repo: &Path, board: QemuBoard) -> Result<PathBuf, QemuError> {
    let crate_dir = repo.join(board.crate_dir());
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["build", "--release", "--locked", "--quiet"])
        .args(board.features())
        .current_dir(&crate_dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("CARGO_BUILD_TARGET_DIR")
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_RUSTFLAGS")
        .output()
        .map_err(|e| QemuError::Build(e.to_string()))?;
    if !out.status.success() {
        return Err(QemuError::Build(
            String::from_utf8_lossy(&out.stderr).into_owned(),
        ));
    }
    let elf = crate_dir.join(board.elf());
    if !elf.exists() {
        return Err(QemuError::Build(format!("{} not built", elf.display())));
    }
    Ok(elf)
}
