//! The Loopy cell on a Cortex-M0 (QEMU `microbit`, no FPU: `f32` is
//! compiler-builtins soft-float). Reads `vectors.bin` from QEMU's working
//! directory over semihosting and prints, on semihosting stdout:
//!
//! - `step <i> <act> <inh> <pas>`: `cell_firmware::step` of each step
//!   vector (f32 bits in hex);
//! - `tick <t> <goal> <to_left> <to_right>`: the cell of the config block
//!   fed each tick's neighbour bytes, then ticked (frames in hex);
//! - `state <step> <act> <inh> <pas>` after the last tick;
//! - with the bench flag, `cell_board::bench`'s two lines;
//! - `end`, then QEMU exits with status 0 (1 on any error).
#![no_std]
#![no_main]
#![forbid(unsafe_code)]

use core::fmt::Write as _;

use cell_firmware::config::Block;
use cell_firmware::{step, Cell, Side};
use cell_m0::{Header, StepVector, HEADER_LEN, STEP_LEN};
use cortex_m_rt::entry;
use semihosting::io::{self, Read as _, Write as _};
use semihosting::{fs, process};

/// Core clock of the nRF51 (QEMU's SysTick runs at it).
const CPU_HZ: u32 = 16_000_000;

/// Semihosting stdout as `core::fmt::Write`.
struct Out(io::Stdout);

impl core::fmt::Write for Out {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        self.0.write_all(s.as_bytes()).map_err(|_| core::fmt::Error)
    }
}

fn hex(out: &mut Out, bytes: &[u8]) -> core::fmt::Result {
    if bytes.is_empty() {
        return out.write_str("-");
    }
    for b in bytes {
        write!(out, "{b:02x}")?;
    }
    Ok(())
}

/// Reads one length-prefixed chunk (at most 255 bytes) into `buf`.
fn chunk<'a>(f: &mut fs::File, buf: &'a mut [u8; 255]) -> io::Result<&'a [u8]> {
    let mut n = [0u8; 1];
    f.read_exact(&mut n)?;
    let n = usize::from(n[0]);
    f.read_exact(&mut buf[..n])?;
    Ok(&buf[..n])
}

enum Error {
    Io(io::Error),
    Fmt,
    Format(&'static str),
}

impl From<io::Error> for Error {
    fn from(e: io::Error) -> Self {
        Error::Io(e)
    }
}

impl From<core::fmt::Error> for Error {
    fn from(_: core::fmt::Error) -> Self {
        Error::Fmt
    }
}

fn run(out: &mut Out, clk: &cell_board::systick::SysTickClock) -> Result<(), Error> {
    let mut f = fs::File::open(c"vectors.bin")?;
    let mut h = [0u8; HEADER_LEN];
    f.read_exact(&mut h)?;
    let header = Header::parse(&h).ok_or(Error::Format("no LPTV magic"))?;
    let mut v = [0u8; STEP_LEN];
    for i in 0..header.steps {
        f.read_exact(&mut v)?;
        let s = StepVector::parse(&v);
        let m = step(s.own, s.left, s.right, 0.0, &s.params);
        writeln!(
            out,
            "step {i} {:08x} {:08x} {:08x}",
            m.act.to_bits(),
            m.inh.to_bits(),
            m.pas.to_bits()
        )?;
    }
    let mut b = [0u8; cell_firmware::config::LEN];
    f.read_exact(&mut b)?;
    let block = Block::parse(&b).map_err(|e| Error::Format(e.what()))?;
    let mut cell = Cell::new(block.cell).map_err(|_| Error::Format("cell parameters"))?;
    let mut buf = [0u8; 255];
    for t in 0..header.ticks {
        cell.receive(Side::Left, chunk(&mut f, &mut buf)?);
        cell.receive(Side::Right, chunk(&mut f, &mut buf)?);
        let tick = cell.tick();
        write!(out, "tick {t} {} ", tick.command.ticks)?;
        hex(out, tick.to_left.as_bytes())?;
        out.write_str(" ")?;
        hex(out, tick.to_right.as_bytes())?;
        out.write_str("\n")?;
    }
    let m = cell.state();
    writeln!(
        out,
        "state {} {:08x} {:08x} {:08x}",
        cell.step_number(),
        m.act.to_bits(),
        m.inh.to_bits(),
        m.pas.to_bits()
    )?;
    if header.bench {
        cell_board::bench::run(&block, clk, out);
    }
    writeln!(out, "end")?;
    Ok(())
}

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        process::exit(1)
    };
    let clk = cell_board::systick::start(cp.SYST, CPU_HZ);
    let Ok(stdout) = io::stdout() else {
        process::exit(1)
    };
    let mut out = Out(stdout);
    match run(&mut out, &clk) {
        Ok(()) => process::exit(0),
        Err(e) => {
            let _ = match e {
                Error::Io(e) => writeln!(out, "error: vectors.bin: {e:?}"),
                Error::Fmt => writeln!(out, "error: stdout"),
                Error::Format(what) => writeln!(out, "error: vectors.bin: {what}"),
            };
            process::exit(1)
        }
    }
}
