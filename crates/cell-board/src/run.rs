//! The main loop every board image runs: boot messages, the servo's
//! bring-up, then bytes in, ticks (paced by [`Pacer`] or the host's
//! [`HostClock`]), frames out, and the servo kept by
//! `hal_dynamixel::supervisor` (alert polls, REBOOT with back-off, the goal
//! write).

use cell_firmware::config::{Block, ConfigError};
use cell_firmware::{Cell, LightSensor, ParamError, Side};
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, ReadReady, Write};
use hal_dynamixel::bus::{Bus, BusConfig};
use hal_dynamixel::supervisor::{Event, Routine, ServoSettings, ServoSupervisor, SupervisorConfig};
use hal_dynamixel::table::XM430_W210;
use hal_dynamixel::Clock;

use crate::pacing::{HostClock, Pacer};

/// Bytes taken from one neighbour port per pass of the loop.
pub const RX_CHUNK: usize = 32;
/// Bus buffer: the longest packet the cell sends or receives (a 4-byte
/// WRITE is 16 bytes, its status 11).
pub const BUS_BUF: usize = 64;

/// What the board gives the loop besides its ports.
pub trait Board {
    /// Called once per pass of the loop (feed a watchdog here).
    fn pass(&mut self) {}

    /// A board with a hardware tick timer: whether a tick period ended
    /// since the last call. `None` (the default): the loop counts the
    /// period on the clock.
    fn timer_tick(&mut self) -> Option<bool> {
        None
    }

    /// Stack bytes used so far, if the board can tell.
    fn stack_used(&self) -> Option<usize> {
        None
    }
}

/// Why the loop returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exit {
    /// The configured tick limit was reached.
    Done,
    /// The host clock sent no token within the configured time.
    HostSilent,
    /// The cell rejected its parameters (never for a parsed block).
    Params(ParamError),
}

/// Prints the boot banner and where the configuration came from:
/// `loopy <image> <version>: cell <id> of <n>, servo <id>, tick period <us> us`,
/// then `config: block at <addr>`, `config: no block at <addr> (no magic):
/// using defaults` or `config: block at <addr> rejected (<why>): using
/// defaults`.
pub fn banner(
    out: &mut impl core::fmt::Write,
    image: &str,
    version: &str,
    addr: u32,
    parsed: &Result<Block, ConfigError>,
) -> Block {
    let block = (*parsed).unwrap_or_default();
    let (c, b) = (&block.cell, &block.board);
    let _ = writeln!(
        out,
        "loopy {image} {version}: cell {} of {}, servo {}, tick period {} us",
        c.id, c.params.cells, b.servo_id, b.tick_period_us
    );
    let _ = match parsed {
        Ok(_) => writeln!(out, "config: block at {addr:#010x}"),
        Err(ConfigError::NoMagic) => writeln!(
            out,
            "config: no block at {addr:#010x} (no magic): using defaults"
        ),
        // `what()`, not `Display`: ParamError's text formats f32s, and
        // core's float formatting would add ~15 KiB of flash.
        Err(e) => writeln!(
            out,
            "config: block at {addr:#010x} rejected ({}): using defaults",
            e.what()
        ),
    };
    block
}

/// The Bus settings of the block.
pub fn bus_config(block: &Block) -> BusConfig {
    let b = &block.board;
    BusConfig {
        baud: b.servo_baud,
        return_delay_us: b.return_delay_us,
        status_return_level: b.status_return_level,
        margin_us: b.margin_us,
    }
}

/// The supervisor of the block's servo: an XM430-W210 in position mode at
/// the block's Status Return Level, the goal written every tick, Hardware
/// Error Status read every
/// [`DEFAULT_POLL_EVERY`](hal_dynamixel::supervisor::DEFAULT_POLL_EVERY) ticks (never at level 0,
/// where reads go unanswered).
pub fn servo_supervisor(block: &Block) -> ServoSupervisor {
    let b = &block.board;
    let mut cfg = SupervisorConfig::new(
        &XM430_W210,
        ServoSettings::position_mode(b.status_return_level),
    );
    cfg.routine = Routine::EveryTick;
    if b.status_return_level == 0 {
        cfg.poll_every = 0;
    }
    ServoSupervisor::new(b.servo_id, cfg)
}

/// One line on what happened to the servo.
fn report(out: &mut impl core::fmt::Write, id: u8, event: Event) {
    let _ = match event {
        Event::Up => writeln!(out, "servo {id}: up"),
        Event::Alert(e) => writeln!(out, "servo {id}: hardware alert: {e}"),
        Event::Rebooting => writeln!(out, "servo {id}: reboot"),
        Event::Lost => writeln!(out, "servo {id}: lost (polls unanswered)"),
        Event::NoAnswer => writeln!(
            out,
            "servo {id}: no answer; commanded blind, retried with back-off"
        ),
        Event::WrongModel(m) => writeln!(out, "servo {id}: model {m} is no XM430-W210: left alone"),
    };
}

/// Bytes waiting on `port`, at most `buf.len()`, never blocking; read
/// errors count as nothing received.
pub fn read_available<P: Read + ReadReady>(port: &mut P, buf: &mut [u8]) -> usize {
    match port.read_ready() {
        Ok(true) => port.read(buf).unwrap_or(0),
        _ => 0,
    }
}

/// A line that never has data: the host clock line of a board without one.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoLine;

impl embedded_io::ErrorType for NoLine {
    type Error = core::convert::Infallible;
}

impl ReadReady for NoLine {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(false)
    }
}

impl Read for NoLine {
    fn read(&mut self, _: &mut [u8]) -> Result<usize, Self::Error> {
        Ok(0)
    }
}

/// The neighbour ports and the host clock line.
pub struct Links<L, R, K> {
    /// Port to the left neighbour (cell m-1).
    pub left: L,
    /// Port to the right neighbour (cell m+1).
    pub right: R,
    /// The host's tick clock (co-simulation only; any port otherwise).
    pub clock_line: K,
}

/// Runs the cell until the tick limit or a silent host clock (forever
/// when neither is configured).
///
/// 1. The servo's bring-up by [`servo_supervisor`] with torque per the
///    block: `servo <id>: torque enable = <0/1>`, then what the supervisor
///    reports (a servo that does not answer is commanded blind).
/// 2. Each pass: `board.pass()`; up to [`RX_CHUNK`] bytes per side into the
///    cell; then a tick when due: once at start, then per [`Pacer`] (new
///    frames from both sides, or the tick period) or, with the host clock,
///    per [`HostClock`] token.
/// 3. A tick: the light sensor read into the cell (`Cell::set_light`; a
///    reading out of its bound is refused and the cell keeps its last),
///    `cell.tick()`, its frames written left and right, then the
///    supervisor's tick: poll or recovery when due, then
///    `GOAL_POSITION = goal`, the tick's last packet. Its events are
///    printed (`servo <id>: hardware alert: overload`, `reboot`, `up`);
///    write and bus errors are counted, never fatal.
/// 4. At the tick limit: `done: <ticks> ticks in <us> us, step <s>, goal
///    <g>, state <act> <inh> <pas>` (f32 bits in hex) and the link, bus
///    and servo counters, then [`Exit::Done`].
#[allow(clippy::too_many_arguments)]
pub fn run<L, R, K, S, C, P, O, B, G>(
    block: &Block,
    links: &mut Links<L, R, K>,
    bus: &mut Bus<S, C, P, BUS_BUF>,
    clock: &C,
    out: &mut O,
    board: &mut B,
    light: &mut G,
) -> Exit
where
    L: Read + ReadReady + Write,
    R: Read + ReadReady + Write,
    K: Read + ReadReady,
    S: Read + ReadReady + Write,
    C: Clock,
    P: OutputPin,
    O: core::fmt::Write,
    B: Board,
    G: LightSensor,
{
    let b = &block.board;
    let mut cell = match Cell::new(block.cell) {
        Ok(c) => c,
        Err(e) => return Exit::Params(e),
    };
    let torque = b.torque_at_start;
    let mut keeper = servo_supervisor(block);
    let mut bus_errors: u32 = 0;
    let event = keeper.tick(bus, None, torque, &mut |_| {
        bus_errors = bus_errors.wrapping_add(1)
    });
    let _ = writeln!(
        out,
        "servo {}: torque enable = {}",
        b.servo_id,
        u8::from(torque)
    );
    if let Some(e) = event {
        report(out, b.servo_id, e);
    }
    cell.set_torque(torque);

    let mut pacer = Pacer::new(b.tick_period_us);
    let mut host_clock = b.host_clock.then(HostClock::new);
    if host_clock.is_some() {
        let _ = writeln!(out, "ticks: clocked by the host");
    }
    let mut first = true;
    let mut last_token_us = clock.now_us();
    let mut buf = [0u8; RX_CHUNK];
    let mut ticks: u32 = 0;
    let mut write_errors: u32 = 0;
    let start_us = clock.now_us();
    loop {
        board.pass();
        let n = read_available(&mut links.left, &mut buf);
        cell.receive(Side::Left, &buf[..n]);
        if let Some(h) = host_clock.as_mut() {
            h.on_data(0, n);
        }
        let n = read_available(&mut links.right, &mut buf);
        cell.receive(Side::Right, &buf[..n]);
        if let Some(h) = host_clock.as_mut() {
            h.on_data(1, n);
        }
        let frames = [
            cell.link_stats(Side::Left).frames_ok,
            cell.link_stats(Side::Right).frames_ok,
        ];
        let now = clock.now_us();
        match host_clock.as_mut() {
            Some(h) => {
                let n = read_available(&mut links.clock_line, &mut buf);
                h.on_clock_bytes(&buf[..n]);
                if n > 0 {
                    last_token_us = now;
                } else if b.host_timeout_ms != 0
                    && now.saturating_sub(last_token_us) > u64::from(b.host_timeout_ms) * 1_000
                {
                    // The host is gone: do not keep a QEMU process spinning.
                    let _ = writeln!(
                        out,
                        "host clock silent for {} ms: exiting",
                        b.host_timeout_ms
                    );
                    return Exit::HostSilent;
                }
                if !first && !h.due() {
                    continue;
                }
                if !first {
                    h.ticked();
                }
            }
            None => {
                let due = match board.timer_tick() {
                    Some(over) => pacer.due_on(over, frames),
                    None => pacer.due(now, frames),
                };
                if !due {
                    continue;
                }
                pacer.ticked(now, frames);
            }
        }
        first = false;
        let _ = cell.set_light(light.read());
        let tick = cell.tick();
        if links.left.write_all(tick.to_left.as_bytes()).is_err() {
            write_errors = write_errors.wrapping_add(1);
        }
        if links.right.write_all(tick.to_right.as_bytes()).is_err() {
            write_errors = write_errors.wrapping_add(1);
        }
        let goal = Some(tick.command.ticks as i32);
        let event = keeper.tick(bus, goal, torque, &mut |_| {
            bus_errors = bus_errors.wrapping_add(1)
        });
        if let Some(e) = event {
            report(out, b.servo_id, e);
        }
        ticks = ticks.wrapping_add(1);
        if ticks == b.max_ticks {
            let m = cell.state();
            let (l, r) = (cell.link_stats(Side::Left), cell.link_stats(Side::Right));
            let _ = writeln!(
                out,
                "done: {} ticks in {} us, step {}, goal {}, state {:08x} {:08x} {:08x}",
                ticks,
                clock.now_us() - start_us,
                cell.step_number(),
                tick.command.ticks,
                m.act.to_bits(),
                m.inh.to_bits(),
                m.pas.to_bits()
            );
            let _ = write!(
                out,
                "links: left ok {} bad {}, right ok {} bad {}; write errors {}; bus errors {}; servo alerts {} reboots {}",
                l.frames_ok,
                l.rejected(),
                r.frames_ok,
                r.rejected(),
                write_errors,
                bus_errors,
                keeper.stats().alerts,
                keeper.stats().reboots,
            );
            let _ = match board.stack_used() {
                Some(s) => writeln!(out, "; stack used {s} B"),
                None => writeln!(out),
            };
            return Exit::Done;
        }
    }
}
