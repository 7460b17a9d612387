//! Flash and static RAM of an image, from its ELF section headers (runs on
//! the host; no binutils needed):
//!
//! ```sh
//! cargo run --example size --target x86_64-unknown-linux-gnu -- \
//!     target/thumbv7em-none-eabihf/release/cell-m4f
//! ```
//!
//! flash = every allocated section with contents (vector table, text,
//! rodata, and data, whose initial values are stored in flash);
//! static RAM = every allocated section in RAM (data, bss, uninit).
//! Exits non-zero above the budget (32 KiB flash, 8 KiB RAM) or when a heap
//! allocator is linked.

use std::process::ExitCode;

const FLASH_BUDGET: u64 = 32 * 1024;
const RAM_BUDGET: u64 = 8 * 1024;
const RAM_START: u64 = 0x2000_0000;
const SHF_ALLOC: u32 = 0x2;
const SHT_NOBITS: u32 = 8;

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

fn main() -> ExitCode {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/thumbv7em-none-eabihf/release/cell-m4f".into());
    let b = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("size: cannot read {path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    // ELF32, little-endian (ELFCLASS32 = 1, ELFDATA2LSB = 1).
    if b.len() < 52 || &b[0..4] != b"\x7fELF" || b[4] != 1 || b[5] != 1 {
        eprintln!("size: {path} is not a 32-bit little-endian ELF");
        return ExitCode::FAILURE;
    }
    let shoff = u32_at(&b, 32) as usize;
    let shentsize = usize::from(u16_at(&b, 46));
    let shnum = usize::from(u16_at(&b, 48));
    let shstrndx = usize::from(u16_at(&b, 50));
    let sh = |i: usize| shoff + i * shentsize;
    let strtab = u32_at(&b, sh(shstrndx) + 16) as usize;
    let name = |i: usize| {
        let start = strtab + u32_at(&b, sh(i)) as usize;
        let end = b[start..]
            .iter()
            .position(|&c| c == 0)
            .map_or(b.len(), |n| start + n);
        String::from_utf8_lossy(&b[start..end]).into_owned()
    };
    let (mut flash, mut ram) = (0u64, 0u64);
    println!(
        "{:<16} {:>10} {:>8}  counted in",
        "section", "address", "size"
    );
    for i in 1..shnum {
        let kind = u32_at(&b, sh(i) + 4);
        let flags = u32_at(&b, sh(i) + 8);
        let addr = u64::from(u32_at(&b, sh(i) + 12));
        let size = u64::from(u32_at(&b, sh(i) + 20));
        if flags & SHF_ALLOC == 0 || size == 0 {
            continue;
        }
        let in_flash = kind != SHT_NOBITS;
        let in_ram = addr >= RAM_START;
        flash += if in_flash { size } else { 0 };
        ram += if in_ram { size } else { 0 };
        let r#where = match (in_flash, in_ram) {
            (true, true) => "flash + RAM",
            (true, false) => "flash",
            (false, true) => "RAM",
            (false, false) => "-",
        };
        println!(
            "{:<16} {addr:#010x} {size:>8}  {where}",
            name(i),
            r#where = r#where
        );
    }
    let heap =
        b.windows(12).any(|w| w == b"__rust_alloc") || b.windows(10).any(|w| w == b"__rg_alloc");
    println!(
        "flash (text + rodata + data, with the vector table): {flash} B = {:.1} KiB (budget {} KiB)",
        flash as f64 / 1024.0,
        FLASH_BUDGET / 1024
    );
    println!(
        "static RAM (data + bss): {ram} B (budget {} KiB); heap: {}",
        RAM_BUDGET / 1024,
        if heap {
            "an allocator is linked"
        } else {
            "none"
        }
    );
    if flash > FLASH_BUDGET || ram > RAM_BUDGET || heap {
        eprintln!("size: over budget");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
