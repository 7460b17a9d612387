//! Host-side check of the `qemu` image in QEMU netduinoplus2 (runs on the
//! host, not the board):
//!
//! ```sh
//! cargo build --release --features qemu
//! cargo run --example smoke --target x86_64-unknown-linux-gnu -- \
//!     target/thumbv7em-none-eabihf/release/cell-stm32f4
//! ```
//!
//! Cell 5 of a 36-cell lockstep ring runs in QEMU, the other 35 are host
//! `Cell`s, next to a pure-host ring of 36. The image's lines reach the
//! host through sockets on 127.0.0.1 in the order of
//! `cell_stm32f4::QEMU.serials`, the config block goes in with
//! `-device loader` at `CONFIG_ADDR_F405`, the host waits for the image's
//! `READY` line before it sends anything, then clocks one tick per round
//! with the 4-byte token on the clock line (as `ring-emulator/src/qemu.rs`
//! does). Checks, for every round: the QEMU cell's frames are byte for byte
//! those of cell 5 of the pure-host ring, and its servo line carries one
//! Dynamixel WRITE of GOAL_POSITION with the host cell's goal (accepted by
//! a `hal_dynamixel::Device`, XM430-W210); at the end, the state the image
//! prints is bit for bit the host's.
//!
//! Exits non-zero with a message on any failure, also when QEMU is missing.

// Ring code indexes neighbours (i - 1, i + 1), so index loops read best.
#![allow(clippy::needless_range_loop)]

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use cell_firmware::config::{Block, Board};
use cell_firmware::{Cell, CellConfig, Preset, Side, MAX_WIRE_LEN};
use cell_stm32f4::{Line, CONFIG_ADDR_F405, QEMU, READY};
use hal_dynamixel::table::XM430_W210;
use hal_dynamixel::{Decoder, Device};

const N: usize = 36;
const Q: usize = 5;
const SERVO_ID: u8 = 6;
const TICKS: u32 = 400;
const SEED: u64 = 42;
const TIMEOUT: Duration = Duration::from_secs(20);

fn main() -> ExitCode {
    let elf = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/thumbv7em-none-eabihf/release/cell-stm32f4".into());
    let dir = std::env::temp_dir().join(format!("cell-stm32f4-smoke-{}", std::process::id()));
    let r = std::fs::create_dir_all(&dir)
        .map_err(|e| e.to_string())
        .and_then(|()| run(Path::new(&elf), &dir));
    let _ = std::fs::remove_dir_all(&dir);
    match r {
        Ok(()) => {
            println!("smoke: OK");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("smoke: FAILED: {e}");
            ExitCode::FAILURE
        }
    }
}

fn config(i: usize) -> CellConfig {
    let mut c = CellConfig::new(i as u32, Preset::Calibrated.params(N as u32));
    c.seed = SEED;
    c
}

/// QEMU, killed and reaped on drop.
struct Qemu(Child);

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The image's sockets by line.
struct Lines {
    left: TcpStream,
    right: TcpStream,
    servo: TcpStream,
    clock: TcpStream,
}

fn run(elf: &Path, dir: &Path) -> Result<(), String> {
    if !elf.exists() {
        return Err(format!(
            "{} not found: cargo build --release --features qemu first",
            elf.display()
        ));
    }
    let mut board = Board::host_clocked(SERVO_ID, 30_000);
    board.max_ticks = TICKS;
    let block = Block {
        cell: config(Q),
        board,
    };
    let cfg = dir.join("cfg.bin");
    let log = dir.join("qemu.log");
    std::fs::write(&cfg, block.emit()).map_err(|e| e.to_string())?;

    // One listener per used line; QEMU connects as the client.
    let mut cmd = Command::new("qemu-system-arm");
    cmd.args(["-M", QEMU.name, "-nographic", "-monitor", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-kernel")
        .arg(elf)
        .arg("-device")
        .arg(format!(
            "loader,file={},addr={CONFIG_ADDR_F405:#x}",
            cfg.display()
        ));
    let mut listeners = Vec::new();
    for (i, line) in QEMU.serials.iter().enumerate() {
        if *line == Line::Unused {
            cmd.args(["-serial", "null"]);
            continue;
        }
        let l = TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
        let port = l.local_addr().map_err(|e| e.to_string())?.port();
        cmd.arg("-chardev")
            .arg(format!(
                "socket,id=s{i},host=127.0.0.1,port={port},server=off,nodelay=on"
            ))
            .arg("-serial")
            .arg(format!("chardev:s{i}"));
        listeners.push((*line, l));
    }
    let out = std::fs::File::create(&log).map_err(|e| e.to_string())?;
    let err = out.try_clone().map_err(|e| e.to_string())?;
    let child = cmd
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .map_err(|e| {
            format!("cannot start qemu-system-arm (apt-get install qemu-system-arm): {e}")
        })?;
    let mut qemu = Qemu(child);
    let mut streams = Vec::new();
    for (line, l) in listeners {
        let (s, _) = l.accept().map_err(|e| e.to_string())?;
        s.set_nonblocking(true).map_err(|e| e.to_string())?;
        let _ = s.set_nodelay(true);
        streams.push((line, s));
    }
    let mut take = |want: Line| {
        let i = streams.iter().position(|(l, _)| *l == want).expect("line");
        streams.swap_remove(i).1
    };
    let mut lines = Lines {
        left: take(Line::Left),
        right: take(Line::Right),
        servo: take(Line::Servo),
        clock: take(Line::Clock),
    };
    let text = |log: &Path| std::fs::read_to_string(log).unwrap_or_default();

    // QEMU drops bytes that reach a USART before it is enabled: wait for
    // the image's ready line before sending anything.
    let deadline = Instant::now() + TIMEOUT;
    while !text(&log).contains(READY) {
        if let Ok(Some(st)) = qemu.0.try_wait() {
            return Err(format!("QEMU exited ({st}) before ready: {}", text(&log)));
        }
        if Instant::now() > deadline {
            return Err(format!("no ready line: {}", text(&log)));
        }
        std::thread::sleep(Duration::from_millis(5));
    }

    let mut pure: Vec<Cell> = (0..N).map(|i| Cell::new(config(i)).unwrap()).collect();
    let mut hybrid: Vec<Cell> = (0..N).map(|i| Cell::new(config(i)).unwrap()).collect();
    let mut servo_rx = Vec::new();
    let mut dec = Decoder::<256>::new();
    let mut servo = Device::new(SERVO_ID, &XM430_W210);
    let mut torque_seen = false;
    // Round 0: every cell's boot tick; the QEMU cell ticks at boot by itself.
    let mut pure_out: Vec<(Vec<u8>, Vec<u8>)> = Vec::new();
    let mut hyb_out: Vec<(Vec<u8>, Vec<u8>)> = Vec::new();
    let mut goals = 0u32;
    let mut pure_goal = 0i32;
    for round in 0..TICKS {
        let prev_pure = std::mem::take(&mut pure_out);
        let prev_hyb = std::mem::take(&mut hyb_out);
        for i in 0..N {
            if round > 0 {
                let (l, r) = ((i + N - 1) % N, (i + 1) % N);
                pure[i].receive(Side::Left, &prev_pure[l].1);
                pure[i].receive(Side::Right, &prev_pure[r].0);
            }
            let t = pure[i].tick();
            if i == Q {
                pure_goal = t.command.ticks as i32;
            }
            pure_out.push((
                t.to_left.as_bytes().to_vec(),
                t.to_right.as_bytes().to_vec(),
            ));
        }
        if round > 0 {
            let from_left = &prev_hyb[Q - 1].1;
            let from_right = &prev_hyb[Q + 1].0;
            write_all(&mut lines.left, from_left)?;
            write_all(&mut lines.right, from_right)?;
            let n = |b: &[u8]| (b.len() as u16).to_le_bytes();
            let (l, r) = (n(from_left), n(from_right));
            write_all(&mut lines.clock, &[l[0], l[1], r[0], r[1]])?;
        }
        for i in 0..N {
            if i == Q {
                hyb_out.push((Vec::new(), Vec::new()));
                continue;
            }
            if round > 0 {
                let (l, r) = ((i + N - 1) % N, (i + 1) % N);
                hybrid[i].receive(Side::Left, &prev_hyb[l].1);
                hybrid[i].receive(Side::Right, &prev_hyb[r].0);
            }
            let t = hybrid[i].tick();
            hyb_out.push((
                t.to_left.as_bytes().to_vec(),
                t.to_right.as_bytes().to_vec(),
            ));
        }
        // The QEMU cell's tick: the goal write is the last thing it sends.
        let deadline = Instant::now() + TIMEOUT;
        let (mut to_left, mut to_right) = (Vec::new(), Vec::new());
        let mut goal = None;
        loop {
            drain(&mut lines.left, &mut to_left)?;
            drain(&mut lines.right, &mut to_right)?;
            let before = servo_rx.len();
            drain(&mut lines.servo, &mut servo_rx)?;
            if servo_rx.len() > before {
                servo.receive(&servo_rx[before..], &mut |_| {});
                dec.feed(&servo_rx[before..], |f| {
                    if let Ok(f) = f {
                        let addr = f.params.first().map_or(0, |&a| u16::from(a))
                            | f.params.get(1).map_or(0, |&a| u16::from(a) << 8);
                        if f.id == SERVO_ID && f.instruction == 0x03 && addr == 64 {
                            torque_seen = true;
                        }
                        if f.id == SERVO_ID && f.instruction == 0x03 && addr == 116 {
                            let p = &f.params;
                            goal = Some(i32::from_le_bytes([p[2], p[3], p[4], p[5]]));
                        }
                    }
                });
            }
            if goal.is_some() {
                // Every frame of the tick went out before the goal.
                drain(&mut lines.left, &mut to_left)?;
                drain(&mut lines.right, &mut to_right)?;
            }
            // Frames are fixed-length: whole ones fill a multiple of it.
            let whole =
                |v: &[u8]| !v.is_empty() && v.chunks_exact(MAX_WIRE_LEN).remainder().is_empty();
            if goal.is_some() && whole(&to_left) && whole(&to_right) {
                break;
            }
            if Instant::now() > deadline {
                return Err(format!(
                    "round {round}: no tick output (left {} B, right {} B, goal {goal:?}): {}",
                    to_left.len(),
                    to_right.len(),
                    text(&log)
                ));
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        goals += 1;
        let want_goal = pure_goal;
        if (to_left.as_slice(), to_right.as_slice())
            != (pure_out[Q].0.as_slice(), pure_out[Q].1.as_slice())
        {
            return Err(format!(
                "round {round}: QEMU frames differ from the host's\n qemu {to_left:02x?} {to_right:02x?}\n host {:02x?} {:02x?}",
                pure_out[Q].0, pure_out[Q].1
            ));
        }
        if goal != Some(want_goal) {
            return Err(format!("round {round}: goal {goal:?}, host {want_goal}"));
        }
        hyb_out[Q] = (to_left, to_right);
    }
    let deadline = Instant::now() + TIMEOUT;
    let status = loop {
        if let Some(st) = qemu.0.try_wait().map_err(|e| e.to_string())? {
            break st;
        }
        if Instant::now() > deadline {
            return Err("QEMU did not exit after the last tick".into());
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let log_text = text(&log);
    print!("{log_text}");
    if !status.success() {
        return Err(format!("QEMU exited with {status}"));
    }
    if !log_text.contains(&format!("config: block at {CONFIG_ADDR_F405:#010x}")) {
        return Err("the banner does not show the config block".into());
    }
    let m = pure[Q].state();
    let want = format!(
        "step {}, goal {}, state {:08x} {:08x} {:08x}",
        pure[Q].step_number(),
        pure_goal,
        m.act.to_bits(),
        m.inh.to_bits(),
        m.pas.to_bits()
    );
    println!("host: {want}");
    println!(
        "servo: {goals} goal writes, torque write {torque_seen}, device torque {}, goal {}",
        servo.torque_enabled(),
        servo.goal_position()
    );
    if !log_text.contains(&want) {
        return Err("QEMU's final state differs from the host's".into());
    }
    if !torque_seen || !servo.torque_enabled() || goals != TICKS {
        return Err("servo line: expected TORQUE_ENABLE = 1 and one goal write per tick".into());
    }
    Ok(())
}

fn drain(s: &mut TcpStream, out: &mut Vec<u8>) -> Result<(), String> {
    let mut buf = [0u8; 512];
    loop {
        match s.read(&mut buf) {
            Ok(0) => return Ok(()),
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e.to_string()),
        }
    }
}

fn write_all(s: &mut TcpStream, mut b: &[u8]) -> Result<(), String> {
    let deadline = Instant::now() + TIMEOUT;
    while !b.is_empty() {
        match s.write(b) {
            Ok(n) => b = &b[n..],
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if Instant::now() > deadline {
                    return Err("socket full".into());
                }
                std::thread::sleep(Duration::from_micros(50));
            }
            Err(e) => return Err(e.to_string()),
        }
    }
    Ok(())
}
