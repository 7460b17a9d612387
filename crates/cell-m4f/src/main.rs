//! Loopy cell firmware image for QEMU `mps2-an386` (Cortex-M4F).
//!
//! UART0 is the left neighbour, UART1 the right neighbour, UART2 the
//! Dynamixel bus, UART3 the host's tick clock. The cell ID and parameters
//! come from the config block (`cell_firmware::config`); the loop is
//! `cell_board::run`.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

mod stack;
mod uart;

use core::fmt::Write as _;
use core::panic::PanicInfo;

use cell_board::run::{self, Exit, Links, BUS_BUF};
use cell_board::systick::{self, SysTickClock};
use cell_firmware::config::Block;
use cell_m4f::CONFIG_ADDR;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use hal_dynamixel::bus::{Bus, NoPin};

use crate::uart::Uart;

/// Processor and peripheral clock of the MPS2 FPGA images (QEMU: 25 MHz).
const CPU_HZ: u32 = 25_000_000;

/// The stack high-water mark for the report.
struct M4f;

impl run::Board for M4f {
    fn stack_used(&self) -> Option<usize> {
        Some(stack::used_bytes())
    }
}

/// Semihosting stdout; lines are dropped if the host does not take them.
struct Console(Option<hio::HostStream>);

impl core::fmt::Write for Console {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        match self.0.as_mut() {
            Some(h) => h.write_str(s),
            None => Ok(()),
        }
    }
}

#[entry]
fn main() -> ! {
    let cp = cortex_m::Peripherals::take().expect("core peripherals");
    let clk = systick::start(cp.SYST, CPU_HZ);
    let mut out = Console(hio::hstdout().ok());
    let parsed = Block::parse(&uart::config_block());
    let block = run::banner(
        &mut out,
        "cell-m4f",
        env!("CARGO_PKG_VERSION"),
        CONFIG_ADDR,
        &parsed,
    );
    if uart::config_block_addr() != CONFIG_ADDR as usize {
        panic!("config block linked at {:#x}", uart::config_block_addr());
    }
    let b = &block.board;
    let nb = b.neighbour_baud;
    let [left, right, servo, clock_line] =
        uart::take(CPU_HZ, [nb, nb, b.servo_baud, nb]).expect("UARTs taken twice");

    if b.bench {
        #[cfg(feature = "bench")]
        cell_board::bench::run(&block, &clk, &mut out);
        #[cfg(not(feature = "bench"))]
        let _ = writeln!(
            out,
            "bench: not in this image (build with --features bench)"
        );
        debug::exit(debug::EXIT_SUCCESS);
    }

    // The port is an embedded-io Read + ReadReady + Write, as the Bus wants.
    let mut bus: Bus<Uart, SysTickClock, NoPin, BUS_BUF> =
        Bus::with_pin(servo, clk, NoPin, run::bus_config(&block));
    let mut links = Links {
        left,
        right,
        clock_line,
    };
    // The MPS2 board has no light sensor: the cell reads dark.
    let mut light = cell_firmware::light::Dark;
    match run::run(
        &block, &mut links, &mut bus, &clk, &mut out, &mut M4f, &mut light,
    ) {
        Exit::Done => debug::exit(debug::EXIT_SUCCESS),
        Exit::HostSilent => debug::exit(debug::EXIT_FAILURE),
        // Block::parse validated them (the defaults are a valid preset).
        Exit::Params(_) => panic!("invalid cell parameters"),
    }
    loop {
        cortex_m::asm::wfi();
    }
}

/// Reports the panic over semihosting (stderr), then stops: QEMU exits with
/// status 1; on a board without a debugger the semihosting call faults and
/// the core locks up, which halts it too.
#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    if let Ok(mut err) = hio::hstderr() {
        let _ = writeln!(err, "cell-m4f panic: {info}");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
