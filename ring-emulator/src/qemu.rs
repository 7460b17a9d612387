//! Cells run as firmware in QEMU: one `qemu-system-arm -M mps2-an386`
//! process per cell, running the `crates/cell-m4f` image, its three UARTs
//! reached through TCP sockets on 127.0.0.1.
//!
//! - [`build_firmware`] builds the image (`cargo build --release` in
//!   `crates/cell-m4f`, its own workspace and target directory).
//! - [`QemuCell::spawn`] writes the cell's config block, listens on four
//!   ephemeral ports of 127.0.0.1 (UART0 left, UART1 right, UART2 servo,
//!   UART3 tick clock), starts QEMU as the client of all four and accepts
//!   them.
//! - [`QemuCell::tick`] is one lockstep tick: the bytes that reached the
//!   cell's UART0/UART1 since its last tick go in; the frames it sent each
//!   way and the Dynamixel packets it put on UART2 come out. The image runs
//!   with its host clock on ([`BoardSettings::lockstep`]): after the bytes,
//!   a 4-byte token on UART3 (bytes written left and right, `u16` LE each)
//!   makes it tick once those bytes are in, so it ticks exactly once per
//!   host round, however slow the host is and however QEMU paces the bytes
//!   (frames alone cannot tell: a tick may send a catch-up frame first, and
//!   a cell ticking on the first frame would miss the second). Its first
//!   tick happens at boot and is collected by [`QemuCell::first_tick`].
//! - Dropping a [`QemuCell`] kills QEMU, reaps it and removes its files, also
//!   when the run fails or panics.
//!
//! The servo is configured with Status Return Level 1 and the cell writes
//! only (TORQUE_ENABLE at boot, GOAL_POSITION every tick), so nothing has to
//! answer on UART2; the packets are returned as they came off the wire, for
//! a virtual servo (`hal_dynamixel::Device::receive`) to consume.
//!
//! This module uses only `std` and `cell-firmware`, so system tests can
//! include it by path.

use std::fmt;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use cell_firmware::{CellConfig, SyncMode};

/// Where the image expects its config block (crates/cell-m4f/memory.x).
pub const CONFIG_ADDR: u32 = 0x003F_F000;
/// Size of the config block (crates/cell-m4f/src/config.rs).
pub const CONFIG_LEN: usize = 96;
/// A QEMU cell exits when its host sent no tick token for this long, so a
/// host killed before it could reap QEMU leaves nothing spinning.
pub const HOST_TIMEOUT_MS: u32 = 30_000;
/// Dynamixel GOAL_POSITION address.
const GOAL_POSITION: u16 = 116;
/// Dynamixel WRITE instruction.
const WRITE: u8 = 0x03;

/// What went wrong with a QEMU cell.
#[derive(Debug)]
pub enum QemuError {
    /// `qemu-system-arm` could not be run.
    NoQemu(String),
    /// Building the firmware failed.
    Build(String),
    /// An I/O error, with what was being done.
    Io(&'static str, std::io::Error),
    /// QEMU exited; its exit status and log.
    Exited(String),
    /// Nothing came within the time allowed; what was awaited, and the log.
    Timeout(String),
    /// The cell sent something that is not a Dynamixel packet.
    BadPacket(Vec<u8>),
}

impl fmt::Display for QemuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QemuError::NoQemu(e) => write!(
                f,
                "qemu-system-arm cannot be run ({e}); install it (apt-get install qemu-system-arm)"
            ),
            QemuError::Build(e) => write!(f, "building the cell-m4f firmware failed: {e}"),
            QemuError::Io(what, e) => write!(f, "{what}: {e}"),
            QemuError::Exited(s) => write!(f, "QEMU exited: {s}"),
            QemuError::Timeout(s) => write!(f, "QEMU cell timed out: {s}"),
            QemuError::BadPacket(p) => write!(f, "not a Dynamixel packet on UART2: {p:02x?}"),
        }
    }
}

impl std::error::Error for QemuError {}

/// Checks that `qemu-system-arm` runs and knows `mps2-an386`; its version line.
pub fn qemu_version() -> Result<String, QemuError> {
    let out = Command::new("qemu-system-arm")
        .args(["-M", "help"])
        .output()
        .map_err(|e| QemuError::NoQemu(e.to_string()))?;
    let machines = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || !machines.contains("mps2-an386") {
        return Err(QemuError::NoQemu("no mps2-an386 machine".into()));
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

/// Builds the release image in `crate_dir` (`crates/cell-m4f`) and returns
/// its path. The build runs in the crate's own workspace and target
/// directory; the caller's `CARGO_TARGET_DIR` and flags are not passed on.
pub fn build_firmware(crate_dir: &Path) -> Result<PathBuf, QemuError> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["build", "--release", "--locked", "--quiet"])
        .current_dir(crate_dir)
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
    let elf = crate_dir.join("target/thumbv7em-none-eabihf/release/cell-m4f");
    if !elf.exists() {
        return Err(QemuError::Build(format!("{} not built", elf.display())));
    }
    Ok(elf)
}

/// CRC-32/ISO-HDLC (zlib's crc32), bitwise: the config block's checksum.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// The board settings of a QEMU cell that are not in its [`CellConfig`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoardSettings {
    /// Dynamixel ID of the cell's servo.
    pub servo_id: u8,
    /// Torque on at start.
    pub torque_on: bool,
    /// Tick period in microseconds of QEMU time; 0: tick only on frames
    /// from both sides. Ignored with `host_clock`.
    pub tick_period_us: u32,
    /// Ticks clocked by the host through UART3 (see [`QemuCell::send`]).
    pub host_clock: bool,
}

impl BoardSettings {
    /// Servo `servo_id`, torque on, ticks clocked by the host.
    pub fn lockstep(servo_id: u8) -> Self {
        BoardSettings {
            servo_id,
            torque_on: true,
            tick_period_us: 0,
            host_clock: true,
        }
    }
}

/// The 96-byte config block of `crates/cell-m4f` (layout in its README).
/// The servo is set to Status Return Level 1 (writes are not answered),
/// return delay 0, 1 Mbaud; neighbours 1 Mbaud; no tick limit; host timeout
/// [`HOST_TIMEOUT_MS`].
pub fn config_block(cell: &CellConfig, board: &BoardSettings) -> [u8; CONFIG_LEN] {
    let mut b = [0u8; CONFIG_LEN];
    let mut put = |o: usize, bytes: &[u8]| b[o..o + bytes.len()].copy_from_slice(bytes);
    put(0, b"LPCF");
    put(4, &1u16.to_le_bytes());
    put(6, &(CONFIG_LEN as u16).to_le_bytes());
    put(8, &cell.id.to_le_bytes());
    put(10, &cell.params.cells.to_le_bytes());
    let mode = match cell.mode {
        SyncMode::Lockstep => 0u8,
        SyncMode::FreeRunning => 1,
    };
    let flags = u8::from(board.torque_on) | u8::from(board.host_clock) << 2;
    put(12, &[mode, board.servo_id, 1, flags]);
    let p = &cell.params;
    for (i, v) in [
        p.gamma_act,
        p.gamma_inh,
        p.gamma_pas,
        p.alpha,
        p.beta,
        p.v,
        p.s,
        p.dt,
    ]
    .into_iter()
    .enumerate()
    {
        put(16 + 4 * i, &v.to_le_bytes());
    }
    put(48, &cell.seed.to_le_bytes());
    put(56, &cell.noise.to_le_bytes());
    let words = [
        cell.neighbour_timeout_ticks,
        board.tick_period_us,
        1_000_000, // servo baud
        0,         // return delay, us
        200,       // Bus margin, us
        1_000_000, // neighbour baud
        0,         // no tick limit
        HOST_TIMEOUT_MS,
    ];
    for (i, w) in words.into_iter().enumerate() {
        put(60 + 4 * i, &w.to_le_bytes());
    }
    let crc = crc32(&b[..CONFIG_LEN - 4]);
    b[CONFIG_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
    b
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

/// CRC-16 of Dynamixel Protocol 2.0 (CRC-16/UMTS: polynomial 0x8005, not
/// reflected, initial value 0), bitwise.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut c = 0u16;
    for &b in bytes {
        c ^= u16::from(b) << 8;
        for _ in 0..8 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ 0x8005
            } else {
                c << 1
            };
        }
    }
    c
}

/// A Dynamixel Protocol 2.0 packet's total length from its first 7 bytes.
fn packet_len(buf: &[u8]) -> Option<usize> {
    if buf.len() < 7 {
        return None;
    }
    Some(7 + usize::from(u16::from_le_bytes([buf[5], buf[6]])))
}

/// Removes byte stuffing (`FF FF FD FD` -> `FF FF FD`) from a packet body.
fn unstuff(body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        out.push(body[i]);
        let n = out.len();
        if n >= 3 && out[n - 3..] == [0xFF, 0xFF, 0xFD] && body.get(i + 1) == Some(&0xFD) {
            i += 1;
        }
        i += 1;
    }
    out
}

/// If `packet` is a WRITE of 4 bytes to GOAL_POSITION: the goal.
fn goal_of(packet: &[u8]) -> Option<i32> {
    // FF FF FD 00 | ID | LEN_L LEN_H | INST | params | CRC_L CRC_H
    if packet.len() < 10 || packet[7] != WRITE {
        return None;
    }
    let params = unstuff(&packet[8..packet.len() - 2]);
    if params.len() != 6 || u16::from_le_bytes([params[0], params[1]]) != GOAL_POSITION {
        return None;
    }
    Some(i32::from_le_bytes([
        params[2], params[3], params[4], params[5],
    ]))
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
    /// Packets seen on UART2 before the current tick's goal.
    pending_packets: Vec<Vec<u8>>,
    timeout: Duration,
    id: u16,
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

impl QemuCell {
    /// Starts the image `elf` as cell `cell` with `board` settings. Each
    /// blocking wait gives up after `timeout`.
    pub fn spawn(
        elf: &Path,
        cell: &CellConfig,
        board: &BoardSettings,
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
        // From here on the directory is removed on every path: `Pending`
        // cleans up unless the cell is handed over.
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
        let mut pending = Pending(Some(dir.clone()), None);
        let cfg = dir.join("config.bin");
        std::fs::write(&cfg, config_block(cell, board))
            .map_err(|e| QemuError::Io("write config block", e))?;
        let log = std::fs::File::create(dir.join("qemu.log"))
            .map_err(|e| QemuError::Io("create qemu.log", e))?;
        let log2 = log
            .try_clone()
            .map_err(|e| QemuError::Io("clone qemu.log", e))?;
        let listeners = [listen()?, listen()?, listen()?, listen()?];
        let mut cmd = Command::new("qemu-system-arm");
        cmd.args(["-M", "mps2-an386", "-nographic", "-monitor", "none"])
            .args(["-semihosting-config", "enable=on,target=native"])
            .arg("-kernel")
            .arg(elf)
            .arg("-device")
            .arg(format!(
                "loader,file={},addr={CONFIG_ADDR:#x}",
                cfg.display()
            ));
        for (i, (_, port)) in listeners.iter().enumerate() {
            cmd.arg("-chardev")
                .arg(format!(
                    "socket,id=uart{i},host=127.0.0.1,port={port},server=off,nodelay=on"
                ))
                .arg("-serial")
                .arg(format!("chardev:uart{i}"));
        }
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::from(log))
            .stderr(Stdio::from(log2))
            .spawn()
            .map_err(|e| QemuError::NoQemu(e.to_string()))?;
        pending.1 = Some(child);
        let deadline = Instant::now() + timeout;
        let mut streams = Vec::with_capacity(4);
        for (l, _) in &listeners {
            loop {
                match l.accept() {
                    Ok((s, peer)) => {
                        if !peer.ip().is_loopback() {
                            continue;
                        }
                        s.set_nonblocking(true)
                            .map_err(|e| QemuError::Io("set_nonblocking", e))?;
                        let _ = s.set_nodelay(true);
                        streams.push(s);
                        break;
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        if let Some(c) = pending.1.as_mut() {
                            if let Ok(Some(st)) = c.try_wait() {
                                return Err(QemuError::Exited(format!("{st}: {}", read_log(&dir))));
                            }
                        }
                        if Instant::now() > deadline {
                            return Err(QemuError::Timeout(format!(
                                "QEMU did not connect its UARTs: {}",
                                read_log(&dir)
                            )));
                        }
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    Err(e) => return Err(QemuError::Io("accept", e)),
                }
            }
        }
        let clock = streams.pop().expect("four streams");
        let servo = streams.pop().expect("four streams");
        let right = streams.pop().expect("four streams");
        let left = streams.pop().expect("four streams");
        let child = pending.1.take();
        pending.0 = None;
        Ok(QemuCell {
            child,
            dir,
            left,
            right,
            servo,
            clock,
            host_clock: board.host_clock,
            servo_rx: Vec::new(),
            pending_packets: Vec::new(),
            timeout,
            id: cell.id,
        })
    }

    /// The cell's ring position.
    pub fn id(&self) -> u16 {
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
    pub fn send(&mut self, from_left: &[u8], from_right: &[u8]) -> Result<(), QemuError> {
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
    /// last thing a tick sends), then whole frames on UART0 and UART1.
    pub fn collect(&mut self) -> Result<QemuTick, QemuError> {
        let deadline = Instant::now() + self.timeout;
        let mut t = QemuTick::default();
        let mut buf = [0u8; 512];
        let mut goal = None;
        loop {
            let mut idle = true;
            idle &= !drain(&mut self.left, &mut t.to_left, &mut buf)?;
            idle &= !drain(&mut self.right, &mut t.to_right, &mut buf)?;
            if goal.is_none() {
                let mut rx = core::mem::take(&mut self.servo_rx);
                idle &= !drain(&mut self.servo, &mut rx, &mut buf)?;
                self.servo_rx = rx;
                goal = self.take_packets(&mut t.servo_packets)?;
            }
            let whole = |v: &[u8]| !v.is_empty() && v.last() == Some(&0);
            if let Some(g) = goal {
                if whole(&t.to_left) && whole(&t.to_right) {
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

    /// Moves complete packets from `servo_rx` to `out`; the goal when the
    /// GOAL_POSITION write was among them.
    fn take_packets(&mut self, out: &mut Vec<Vec<u8>>) -> Result<Option<i32>, QemuError> {
        loop {
            // Resync on the header.
            let start = self
                .servo_rx
                .windows(4)
                .position(|w| w == [0xFF, 0xFF, 0xFD, 0x00]);
            match start {
                Some(0) => {}
                Some(n) => {
                    let junk: Vec<u8> = self.servo_rx.drain(..n).collect();
                    return Err(QemuError::BadPacket(junk));
                }
                None => return Ok(None),
            }
            let Some(len) = packet_len(&self.servo_rx) else {
                return Ok(None);
            };
            if self.servo_rx.len() < len {
                return Ok(None);
            }
            let p: Vec<u8> = self.servo_rx.drain(..len).collect();
            let crc = u16::from_le_bytes([p[len - 2], p[len - 1]]);
            if len < 10 || crc16(&p[..len - 2]) != crc {
                return Err(QemuError::BadPacket(p));
            }
            let goal = goal_of(&p);
            self.pending_packets.push(p);
            if let Some(g) = goal {
                out.append(&mut self.pending_packets);
                return Ok(Some(g));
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
        elf: &Path,
        ids: &[usize],
        config: impl Fn(usize) -> CellConfig,
        servo_id: impl Fn(usize) -> u8,
        timeout: Duration,
    ) -> Result<QemuCells, QemuError> {
        let mut cells = Vec::with_capacity(ids.len());
        for &i in ids {
            let board = BoardSettings::lockstep(servo_id(i));
            cells.push(QemuCell::spawn(elf, &config(i), &board, timeout)?);
        }
        Ok(QemuCells { cells })
    }

    /// The ring positions, in the order of [`QemuCells::round`]'s results.
    pub fn ids(&self) -> Vec<usize> {
        self.cells.iter().map(|c| usize::from(c.id())).collect()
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
    use cell_firmware::Preset;

    #[test]
    fn crc32_is_zlib() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn config_block_layout() {
        let mut c = CellConfig::new(12, Preset::Calibrated.params(36));
        c.seed = 7;
        let b = config_block(&c, &BoardSettings::lockstep(13));
        assert_eq!(&b[0..4], b"LPCF");
        assert_eq!(u16::from_le_bytes([b[8], b[9]]), 12);
        assert_eq!(u16::from_le_bytes([b[10], b[11]]), 36);
        assert_eq!(b[13], 13);
        assert_eq!(b[14], 1);
        assert_eq!(&b[48..56], &7u64.to_le_bytes());
        assert_eq!(&b[64..68], &0u32.to_le_bytes());
        assert_eq!(b[15], 0b101, "torque on, host clock");
        assert_eq!(&b[88..92], &HOST_TIMEOUT_MS.to_le_bytes());
        let crc = u32::from_le_bytes([b[92], b[93], b[94], b[95]]);
        assert_eq!(crc, crc32(&b[..92]));
    }

    #[test]
    fn crc16_is_dynamixels() {
        // The PING example of the Protocol 2.0 manual: ID 1, CRC 0x4E19.
        let ping = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01];
        assert_eq!(crc16(&ping), 0x4E19);
    }

    #[test]
    fn goal_packets() {
        // WRITE id 6, GOAL_POSITION = 2221 (0x08AD); CRC not checked here.
        let p = [
            0xFF, 0xFF, 0xFD, 0x00, 6, 9, 0, WRITE, 116, 0, 0xAD, 0x08, 0, 0, 0x12, 0x34,
        ];
        assert_eq!(packet_len(&p), Some(p.len()));
        assert_eq!(goal_of(&p), Some(2221));
        assert_eq!(unstuff(&[0xFF, 0xFF, 0xFD, 0xFD, 1]), [0xFF, 0xFF, 0xFD, 1]);
    }
}
