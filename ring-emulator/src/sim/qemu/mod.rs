//! Cells run as firmware in QEMU: one `qemu-system-arm` process per cell,
//! running a board image ([`QemuBoard`]: `crates/cell-m4f` on `mps2-an386`,
//! `crates/cell-stm32f4` on `netduinoplus2`), its UARTs reached through TCP
//! sockets on 127.0.0.1.
//!
//! - [`build_firmware`] builds the image (`cargo build --release` in the
//!   board's crate, its own workspace and target directory).
//! - [`QemuCell::spawn`] writes the cell's config block
//!   (`cell_firmware::config`, the same code the image reads it with),
//!   listens on four ephemeral ports of 127.0.0.1 (left neighbour, right
//!   neighbour, servo, tick clock), starts QEMU as the client of all four,
//!   mapped to the board's serial ports, and accepts them.
//! - [`QemuCell::tick`] is one lockstep tick: the bytes that reached the
//!   cell's neighbour UARTs since its last tick go in; the frames it sent
//!   each way and the Dynamixel packets it put on the servo line come out.
//!   The image runs with its host clock on (`Board::host_clocked`): after the
//!   bytes, a 4-byte token on the clock line (bytes written left and right,
//!   `u16` LE each) makes it tick once those bytes are in, so it ticks
//!   exactly once per host round, however slow the host is and however QEMU
//!   paces the bytes. Its first tick happens at boot and is collected by
//!   [`QemuCell::first_tick`]; nothing is sent to a cell before that, which
//!   also covers a board that drops bytes arriving before its UARTs are
//!   enabled (the STM32 image prints "ready" first, then ticks).
//! - Dropping a [`QemuCell`] kills QEMU, reaps it and removes its files, also
//!   when the run fails or panics.
//!
//! The servo line is one-way in a co-simulation: the packets the cell
//! sends, decoded with hal-dynamixel's own decoder, are returned as they
//! came off the wire, for a virtual servo to consume, and nothing answers.
//! The image's servo supervisor (`cell_board::run`, the same
//! `hal_dynamixel::supervisor` the host runs) then sees a servo that never
//! answers, which it handles as on a robot whose servo replies are lost:
//! it commands it blind (TORQUE_ENABLE at boot, GOAL_POSITION every tick,
//! the last packet of a tick) and retries its PING with back-off (10 ms
//! doubling to 1 s), without polls. The host keeps the servo instead
//! ([`crate::sim::servo::VirtualServo::set_torque`]: alert polls, REBOOT,
//! bring-up), from its own side of the bus.

use std::fmt;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

mod board;

use board::Line;
pub use board::{build_firmware, qemu_version, QemuBoard};
use cell_firmware::config::{Block, Board};
use cell_firmware::{frames_per_tick, CellConfig, FrameDecoder, MAX_WIRE_LEN, UNPLACED_STEP};
use hal_dynamixel::decoder::{decode, Scan};
use hal_dynamixel::instruction::Instruction;
use hal_dynamixel::packet::decode_in_place;
use hal_dynamixel::table::addr;

/// A QEMU cell exits when its host sent no tick token for this long, so a
/// host killed before it could reap QEMU leaves nothing spinning.
pub const HOST_TIMEOUT_MS: u32 = 30_000;

/// What went wrong with a QEMU cell.
#[derive(Debug, thiserror::Error)]
pub enum QemuError {
    /// `qemu-system-arm` could not be run, or lacks the board.
    #[error("qemu-system-arm cannot be run ({0}); install it (apt-get install qemu-system-arm)")]
    NoQemu(String),
    /// Building the firmware failed; cargo's output.
    #[error("building the cell firmware failed: {0}")]
    Build(String),
    /// An I/O error, with what was being done.
    #[error("{0}")]
    Io(&'static str, #[source] std::io::Error),
    /// QEMU exited; its exit status and log.
    #[error("QEMU exited: {0}")]
    Exited(String),
    /// Nothing came within the time allowed; what was awaited, and the log.
    #[error("QEMU cell timed out: {0}")]
    Timeout(String),
    /// The cell sent something that is not a Dynamixel packet.
    #[error("not a Dynamixel packet on the servo line: {0:02x?}")]
    BadPacket(Vec<u8>),
}

/// What a QEMU cell sent during one tick.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct QemuTick {
    /// Bytes written to UART0 (for the left neighbour).
    pub to_left: Vec<u8>,
    /// Bytes written to UART1 (for the right neighbour).
    pub to_right: Vec<u8>,
    /// Dynamixel packets written to UART2, as on the wire (stuffed), the
    /// GOAL_POSITION write last.
    pub servo_packets: Vec<Vec<u8>>,
    /// The goal position of that write.
    pub goal: i32,
}

/// If `frame` is a WRITE of 4 bytes to GOAL_POSITION: the goal.
fn goal_of(frame: &hal_dynamixel::Frame<'_>) -> Option<i32> {
    match Instruction::parse(frame.instruction, frame.params) {
        Ok(Instruction::Write { address, data }) if address == addr::GOAL_POSITION => {
            Some(i32::from_le_bytes(data.try_into().ok()?))
        }
        _ => None,
    }
}

/// One cell's firmware running in QEMU.
pub struct QemuCell {
    child: Option<Child>,
    dir: PathBuf,
    left: TcpStream,
    right: TcpStream,
    servo: TcpStream,
    clock: TcpStream,
    host_clock: bool,
    servo_rx: Vec<u8>,
    /// Packets seen on the servo line before the current tick's goal.
    pending_packets: Vec<Vec<u8>>,
    /// Frames each way that make a tick's output whole ([`tick_frames`]).
    tick_frames: usize,
    timeout: Duration,
    id: u32,
}

/// Frames a tick of a cell whose link takes `per_tick` frames sends each
/// way, joining aside: a catch-up frame or none, the current frame, and its
/// copy while fewer than `per_tick` have gone. With `per_tick` 2 (1 Mbaud)
/// that is always 2; counted at most 2, as the first two frames cannot say
/// whether a third follows.
fn tick_frames(per_tick: u8) -> usize {
    usize::from(per_tick).clamp(1, 2)
}

/// Whether `bytes`, whole frames, are a whole tick's output on one side:
/// `frames` frames, or the one unplaced frame of a joining cell. The goal
/// is the last thing a tick sends, but each UART is its own stream, and a
/// frame's bytes have reached the host after the goal (once in about 2,000
/// ticks of a loaded machine), so the count says when they are all in.
fn whole_tick(bytes: &[u8], frames: usize) -> bool {
    if bytes.is_empty() || !bytes.len().is_multiple_of(MAX_WIRE_LEN) {
        return false;
    }
    let mut joining = false;
    FrameDecoder::new().feed(&bytes[..MAX_WIRE_LEN], |f| {
        joining = f.step == UNPLACED_STEP;
    });
    joining || bytes.len() / MAX_WIRE_LEN >= frames
}

impl fmt::Debug for QemuCell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("QemuCell")
            .field("id", &self.id)
            .field("pid", &self.child.as_ref().map(|c| c.id()))
            .finish()
    }
}

fn listen() -> Result<(TcpListener, u16), QemuError> {
    let l = TcpListener::bind("127.0.0.1:0").map_err(|e| QemuError::Io("bind 127.0.0.1", e))?;
    let port = l
        .local_addr()
        .map_err(|e| QemuError::Io("local_addr", e))?
        .port();
    l.set_nonblocking(true)
        .map_err(|e| QemuError::Io("set_nonblocking", e))?;
    Ok((l, port))
}

/// A cell's temporary directory and QEMU process until the cell owns them:
/// removed and killed on every error path.
struct Pending(Option<PathBuf>, Option<Child>);

impl Drop for Pending {
    fn drop(&mut self) {
        if let Some(mut c) = self.1.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        if let Some(d) = self.0.take() {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// The QEMU command line of `board` running `elf` with the config block
/// `cfg`, its serial ports connected to the listening `ports` (by line).
fn qemu_command(board: QemuBoard, elf: &Path, cfg: &Path, ports: &[(Line, u16)]) -> Command {
    let mut cmd = Command::new("qemu-system-arm");
    cmd.args(["-M", board.machine(), "-nographic", "-monitor", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-kernel")
        .arg(elf)
        .arg("-device")
        .arg(format!(
            "loader,file={},addr={:#x}",
            cfg.display(),
            board.config_addr()
        ));
    for (i, line) in board.serial_lines().iter().enumerate() {
        let port = ports.iter().find(|(l, _)| l == line).map(|(_, p)| *p);
        match port {
            Some(port) => cmd
                .arg("-chardev")
                .arg(format!(
                    "socket,id=uart{i},host=127.0.0.1,port={port},server=off,nodelay=on"
                ))
                .arg("-serial")
                .arg(format!("chardev:uart{i}")),
            None => cmd.args(["-serial", "null"]),
        };
    }
    cmd
}

/// Waits for QEMU to connect to `l`; fails if it exits or `deadline` passes.
fn accept(
    l: &TcpListener,
    pending: &mut Pending,
    deadline: Instant,
) -> Result<TcpStream, QemuError> {
    let log = |p: &Pending| p.0.as_deref().map(read_log).unwrap_or_default();
    loop {
        match l.accept() {
            Ok((s, peer)) => {
                if !peer.ip().is_loopback() {
                    continue;
                }
                s.set_nonblocking(true)
                    .map_err(|e| QemuError::Io("set_nonblocking", e))?;
                let _ = s.set_nodelay(true);
                return Ok(s);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if let Some(c) = pending.1.as_mut() {
                    if let Ok(Some(st)) = c.try_wait() {
                        return Err(QemuError::Exited(format!("{st}: {}", log(pending))));
                    }
                }
                if Instant::now() > deadline {
                    return Err(QemuError::Timeout(format!(
                        "QEMU did not connect its UARTs: {}",
                        log(pending)
                    )));
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => return Err(QemuError::Io("accept", e)),
        }
    }
}

impl QemuCell {
    /// Starts `board`'s image `elf` as cell `cell` with `settings`. Each
    /// blocking wait gives up after `timeout`.
    pub fn spawn(
        board: QemuBoard,
        elf: &Path,
        cell: &CellConfig,
        settings: &Board,
        timeout: Duration,
    ) -> Result<QemuCell, QemuError> {
        static SERIAL: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "loopy-qemu-{}-{}-cell{}",
            std::process::id(),
            SERIAL.fetch_add(1, Ordering::Relaxed),
            cell.id
        ));
        std::fs::create_dir_all(&dir).map_err(|e| QemuError::Io("create temp dir", e))?;
        let mut pending = Pending(Some(dir.clone()), None);
        let cfg = dir.join("config.bin");
        let block = Block {
            cell: *cell,
            board: *settings,
        };
        std::fs::write(&cfg, block.emit()).map_err(|e| QemuError::Io("write config block", e))?;
        let log = std::fs::File::create(dir.join("qemu.log"))
            .map_err(|e| QemuError::Io("create qemu.log", e))?;
        let log2 = log
            .try_clone()
            .map_err(|e| QemuError::Io("clone qemu.log", e))?;
        let lines = [Line::Left, Line::Right, Line::Servo, Line::Clock];
        let listeners = [listen()?, listen()?, listen()?, listen()?];
        let ports: Vec<(Line, u16)> = lines
            .iter()
            .zip(&listeners)
            .map(|(l, (_, p))| (*l, *p))
            .collect();
        let child = qemu_command(board, elf, &cfg, &ports)
            .stdin(Stdio::null())
            .stdout(Stdio::from(log))
            .stderr(Stdio::from(log2))
            .spawn()
            .map_err(|e| QemuError::NoQemu(e.to_string()))?;
        pending.1 = Some(child);
        // QEMU connects its serial ports in order; accept in that order.
        let deadline = Instant::now() + timeout;
        let mut streams: Vec<(Line, TcpStream)> = Vec::with_capacity(4);
        for line in board.serial_lines().iter().filter(|l| **l != Line::Unused) {
            let k = lines.iter().position(|l| l == line).unwrap_or(0);
            streams.push((*line, accept(&listeners[k].0, &mut pending, deadline)?));
        }
        let mut take = |line: Line| -> Result<TcpStream, QemuError> {
            let k = streams
                .iter()
                .position(|(l, _)| *l == line)
                .ok_or_else(|| QemuError::Exited(format!("no {line:?} line")))?;
            Ok(streams.swap_remove(k).1)
        };
        let (left, right, servo, clock) = (
            take(Line::Left)?,
            take(Line::Right)?,
            take(Line::Servo)?,
            take(Line::Clock)?,
        );
        let child = pending.1.take();
        pending.0 = None;
        Ok(QemuCell {
            child,
            dir,
            left,
            right,
            servo,
            clock,
            host_clock: settings.host_clock,
            servo_rx: Vec::new(),
            pending_packets: Vec::new(),
            // As the image derives it from its board (`cell_firmware::config`).
            tick_frames: tick_frames(frames_per_tick(settings.neighbour_baud, cell.params.dt)),
            timeout,
            id: cell.id,
        })
    }

    /// The cell's ring position.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// QEMU's process ID.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }

    /// What QEMU printed so far (the firmware's semihosting output).
    pub fn log(&self) -> String {
        read_log(&self.dir)
    }

    /// The tick the cell runs at boot, before it has heard anything.
    pub fn first_tick(&mut self) -> Result<QemuTick, QemuError> {
        self.collect()
    }

    /// Hands the cell the bytes that reached its UART0 (`from_left`) and
    /// UART1 (`from_right`) and collects what its next tick sends. Both
    /// must hold at least one whole frame, or the cell does not tick.
    pub fn tick(&mut self, from_left: &[u8], from_right: &[u8]) -> Result<QemuTick, QemuError> {
        self.send(from_left, from_right)?;
        self.collect()
    }

    /// Writes bytes to UART0 and UART1 and, with the host clock, the token
    /// that makes the cell tick once they are in; does not wait for the tick.
    pub(crate) fn send(&mut self, from_left: &[u8], from_right: &[u8]) -> Result<(), QemuError> {
        write_all(&mut self.left, from_left, self.timeout)?;
        write_all(&mut self.right, from_right, self.timeout)?;
        if self.host_clock {
            let len = |b: &[u8]| u16::try_from(b.len()).unwrap_or(u16::MAX).to_le_bytes();
            let (l, r) = (len(from_left), len(from_right));
            write_all(&mut self.clock, &[l[0], l[1], r[0], r[1]], self.timeout)?;
        }
        Ok(())
    }

    /// Waits for the next tick's output: a GOAL_POSITION write on UART2 (the
    /// last thing a tick sends), then a whole tick's frames on UART0 and
    /// UART1 ([`whole_tick`]).
    pub fn collect(&mut self) -> Result<QemuTick, QemuError> {
        let deadline = Instant::now() + self.timeout;
        let mut t = QemuTick::default();
        let mut buf = [0u8; 512];
        let mut goal = None;
        loop {
            let mut idle = true;
            if goal.is_none() {
                let mut rx = core::mem::take(&mut self.servo_rx);
                idle &= !drain(&mut self.servo, &mut rx, &mut buf)?;
                self.servo_rx = rx;
                goal = self.take_packets(&mut t.servo_packets)?;
            }
            idle &= !drain(&mut self.left, &mut t.to_left, &mut buf)?;
            idle &= !drain(&mut self.right, &mut t.to_right, &mut buf)?;
            if let Some(g) = goal {
                let frames = self.tick_frames;
                if whole_tick(&t.to_left, frames) && whole_tick(&t.to_right, frames) {
                    t.goal = g;
                    return Ok(t);
                }
            }
            if idle {
                if let Some(c) = self.child.as_mut() {
                    if let Ok(Some(st)) = c.try_wait() {
                        return Err(QemuError::Exited(format!("{st}: {}", self.log())));
                    }
                }
                if Instant::now() > deadline {
                    return Err(QemuError::Timeout(format!(
                        "cell {}: no tick output within {:?} (left {} B, right {} B, goal {:?}): {}",
                        self.id,
                        self.timeout,
                        t.to_left.len(),
                        t.to_right.len(),
                        goal,
                        self.log()
                    )));
                }
                std::thread::sleep(Duration::from_micros(50));
            }
        }
    }

    /// Moves the complete packets of `servo_rx` (checked by hal-dynamixel's
    /// scanner: header, length, CRC) to `out`, as they came off the wire;
    /// the goal once the GOAL_POSITION write is among them. Anything else
    /// on the line is an error: the cell sends only packets.
    fn take_packets(&mut self, out: &mut Vec<Vec<u8>>) -> Result<Option<i32>, QemuError> {
        loop {
            match decode(&self.servo_rx, 1024) {
                Scan::NeedMore { keep_from: 0 } => return Ok(None),
                Scan::Packet { start: 0, len } => {
                    let p: Vec<u8> = self.servo_rx.drain(..len).collect();
                    let mut copy = p.clone();
                    let (frame, _, _) =
                        decode_in_place(&mut copy).map_err(|_| QemuError::BadPacket(p.clone()))?;
                    let goal = goal_of(&frame);
                    self.pending_packets.push(p);
                    if let Some(g) = goal {
                        out.append(&mut self.pending_packets);
                        return Ok(Some(g));
                    }
                }
                Scan::NeedMore { keep_from: n } | Scan::Packet { start: n, .. } => {
                    let junk: Vec<u8> = self.servo_rx.drain(..n).collect();
                    return Err(QemuError::BadPacket(junk));
                }
                Scan::Error { skip, .. } => {
                    let junk: Vec<u8> = self.servo_rx.drain(..skip).collect();
                    return Err(QemuError::BadPacket(junk));
                }
            }
        }
    }
}

/// The QEMU cells of one ring, stepped together: what a ring engine calls
/// in place of `Cell::tick` for those cells. All cells get their round's
/// input before any is waited for, so they compute in parallel.
#[derive(Debug)]
pub struct QemuCells {
    cells: Vec<QemuCell>,
}

impl QemuCells {
    /// Spawns one QEMU per ID in `ids` (ring positions), cell `i`
    /// configured by `config(i)` and driving servo ID `servo_id(i)`, clocked
    /// by the host. On an error the cells already started are reaped.
    pub fn spawn(
        board: QemuBoard,
        elf: &Path,
        ids: &[usize],
        config: impl Fn(usize) -> CellConfig,
        servo_id: impl Fn(usize) -> u8,
        timeout: Duration,
    ) -> Result<QemuCells, QemuError> {
        let mut cells = Vec::with_capacity(ids.len());
        for &i in ids {
            let settings = Board::host_clocked(servo_id(i), HOST_TIMEOUT_MS);
            cells.push(QemuCell::spawn(board, elf, &config(i), &settings, timeout)?);
        }
        Ok(QemuCells { cells })
    }

    /// The ring positions, in the order of [`QemuCells::round`]'s results.
    pub fn ids(&self) -> Vec<usize> {
        self.cells.iter().map(|c| c.id() as usize).collect()
    }

    /// The cells.
    pub fn cells(&self) -> &[QemuCell] {
        &self.cells
    }

    /// The boot tick of every cell (the ring's round 0).
    pub fn boot(&mut self) -> Result<Vec<QemuTick>, QemuError> {
        self.cells.iter_mut().map(QemuCell::first_tick).collect()
    }

    /// One round: `inputs[k]` = (bytes from the left, bytes from the right)
    /// for the k-th cell of [`QemuCells::ids`]; each cell ticks once.
    pub fn round(&mut self, inputs: &[(&[u8], &[u8])]) -> Result<Vec<QemuTick>, QemuError> {
        assert_eq!(inputs.len(), self.cells.len(), "one input per QEMU cell");
        for (c, (l, r)) in self.cells.iter_mut().zip(inputs) {
            c.send(l, r)?;
        }
        self.cells.iter_mut().map(QemuCell::collect).collect()
    }
}

impl Drop for QemuCell {
    /// Kills and reaps QEMU and removes the cell's files.
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn read_log(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("qemu.log")).unwrap_or_default()
}

/// Reads what is there; true if anything came.
fn drain(s: &mut TcpStream, out: &mut Vec<u8>, buf: &mut [u8]) -> Result<bool, QemuError> {
    let mut any = false;
    loop {
        match s.read(buf) {
            Ok(0) => return Err(QemuError::Exited("UART socket closed".into())),
            Ok(n) => {
                out.extend_from_slice(&buf[..n]);
                any = true;
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(any),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(QemuError::Io("read UART socket", e)),
        }
    }
}

fn write_all(s: &mut TcpStream, mut bytes: &[u8], timeout: Duration) -> Result<(), QemuError> {
    let deadline = Instant::now() + timeout;
    while !bytes.is_empty() {
        match s.write(bytes) {
            Ok(0) => return Err(QemuError::Exited("UART socket closed".into())),
            Ok(n) => bytes = &bytes[n..],
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if Instant::now() > deadline {
                    return Err(QemuError::Timeout("UART socket full".into()));
                }
                std::thread::sleep(Duration::from_micros(50));
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(QemuError::Io("write UART socket", e)),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_is_whole_with_its_frames_or_one_unplaced_frame() {
        use cell_firmware::{Flags, Frame, Morphogens};
        let wire = |step| {
            Frame {
                step,
                state: Morphogens::default(),
                flags: Flags::default(),
            }
            .to_wire()
            .to_vec()
        };
        let one = wire(7);
        assert_eq!(one.len(), MAX_WIRE_LEN);
        let two = [one.clone(), one.clone()].concat();
        // At 1 Mbaud a tick sends two frames each way: one is not all.
        assert_eq!(tick_frames(frames_per_tick(1_000_000, 0.001)), 2);
        assert!(!whole_tick(&one, 2));
        assert!(!whole_tick(&two[..50], 2));
        assert!(whole_tick(&two, 2));
        assert!(whole_tick(&one, 1));
        assert!(!whole_tick(&[], 1));
        // A joining cell sends one unplaced frame.
        assert!(whole_tick(&wire(UNPLACED_STEP), 2));
        assert_eq!(tick_frames(0), 1);
        assert_eq!(tick_frames(5), 2);
    }

    #[test]
    fn goal_writes_are_recognised() {
        use hal_dynamixel::Decoder;
        let mut buf = [0u8; 32];
        let goal = 2221i32.to_le_bytes();
        let n = Instruction::Write {
            address: addr::GOAL_POSITION,
            data: &goal,
        }
        .emit(6, &mut buf)
        .unwrap();
        let mut d = Decoder::<64>::new();
        let mut got = Vec::new();
        d.feed(&buf[..n], |f| got.push(f.ok().and_then(|f| goal_of(&f))));
        assert_eq!(got, vec![Some(2221)]);
        let n = Instruction::Write {
            address: addr::TORQUE_ENABLE,
            data: &[1],
        }
        .emit(6, &mut buf)
        .unwrap();
        let mut got = Vec::new();
        d.feed(&buf[..n], |f| got.push(f.ok().and_then(|f| goal_of(&f))));
        assert_eq!(got, vec![None]);
    }

    #[test]
    fn every_board_maps_the_four_lines() {
        for &b in <QemuBoard as strum::VariantArray>::VARIANTS {
            let lines = b.serial_lines();
            for l in [Line::Left, Line::Right, Line::Servo, Line::Clock] {
                assert_eq!(lines.iter().filter(|x| **x == l).count(), 1, "{b:?} {l:?}");
            }
            assert_eq!(b.machine(), b.wiring().name);
            assert_eq!(b.machine().parse(), Ok(b));
        }
    }
}
