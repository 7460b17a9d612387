//! Bit-identity of the Cortex-M0 build with the host (runs on the host):
//!
//! ```sh
//! cargo build --release
//! cargo run --example check --target x86_64-unknown-linux-gnu -- \
//!     target/thumbv6m-none-eabi/release/cell-m0
//! ```
//!
//! Writes `vectors.bin` (`cell_m0` format) into a temporary directory:
//! 4,000 step vectors (2,000 with parameters and states around the
//! calibrated preset, 2,000 with any finite `f32` bit patterns, so every
//! rounding path of the soft-float routines is hit), then cell 5 of a
//! 36-cell lockstep ring: its config block and, for 300 ticks, the bytes
//! its neighbours sent it in a host ring. Runs the image in QEMU `microbit`
//! (`-icount shift=0`) in that directory and checks that every `step` result
//! and every frame the M0 cell sends are bit for bit the host's (a NaN
//! result counts as equal to a NaN result: their payloads are not part of
//! the model), and the final state. Prints the benchmark in instructions.
//!
//! Exits non-zero with a message on any difference, also when QEMU is
//! missing.

// Ring code indexes neighbours (i - 1, i + 1), so index loops read best.
#![allow(clippy::needless_range_loop)]

use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, ExitCode};

use cell_firmware::config::Block;
use cell_firmware::rng::SplitMix64;
use cell_firmware::{step, Cell, CellConfig, Morphogens, Params, Preset, Side};
use cell_m0::{Header, StepVector};

const STEPS: u32 = 4_000;
const TICKS: u32 = 300;
const N: usize = 36;
const Q: usize = 5;
const SEED: u64 = 42;

fn main() -> ExitCode {
    let elf = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/thumbv6m-none-eabi/release/cell-m0".into());
    let dir = std::env::temp_dir().join(format!("cell-m0-check-{}", std::process::id()));
    let r = std::fs::create_dir_all(&dir)
        .map_err(|e| e.to_string())
        .and_then(|()| run(Path::new(&elf), &dir));
    let _ = std::fs::remove_dir_all(&dir);
    match r {
        Ok(()) => {
            println!("check: OK");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("check: FAILED: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Uniform in [lo, hi).
fn uniform(r: &mut SplitMix64, lo: f32, hi: f32) -> f32 {
    let u = (r.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
    lo + (hi - lo) * u
}

/// Any finite f32.
fn finite(r: &mut SplitMix64) -> f32 {
    loop {
        let x = f32::from_bits(r.next_u64() as u32);
        if x.is_finite() {
            return x;
        }
    }
}

fn step_vectors() -> Vec<StepVector> {
    let mut r = SplitMix64::new(7);
    let base = Preset::Calibrated.params(N as u32);
    (0..STEPS)
        .map(|i| {
            if i < STEPS / 2 {
                let m = |r: &mut SplitMix64| Morphogens {
                    act: uniform(r, -0.5, 1.5),
                    inh: uniform(r, -0.5, 1.5),
                    pas: uniform(r, -1.0, 1.0),
                };
                let params = Params {
                    gamma_act: base.gamma_act * uniform(&mut r, 0.0, 2.0),
                    gamma_inh: base.gamma_inh * uniform(&mut r, 0.0, 2.0),
                    gamma_pas: base.gamma_pas * uniform(&mut r, 0.0, 2.0),
                    alpha: base.alpha * uniform(&mut r, 0.0, 2.0),
                    k_light: 0.0,
                    beta: base.beta * uniform(&mut r, 0.0, 2.0),
                    v: uniform(&mut r, -2.0, 2.0),
                    s: uniform(&mut r, 0.5, 1.5),
                    dt: uniform(&mut r, 1e-4, 2e-3),
                    cells: N as u32,
                };
                StepVector {
                    params,
                    own: m(&mut r),
                    left: m(&mut r),
                    right: m(&mut r),
                }
            } else {
                let m = |r: &mut SplitMix64| Morphogens {
                    act: finite(r),
                    inh: finite(r),
                    pas: finite(r),
                };
                let params = Params {
                    gamma_act: finite(&mut r),
                    gamma_inh: finite(&mut r),
                    gamma_pas: finite(&mut r),
                    alpha: finite(&mut r),
                    k_light: 0.0,
                    beta: finite(&mut r),
                    v: finite(&mut r),
                    s: finite(&mut r),
                    dt: finite(&mut r),
                    cells: N as u32,
                };
                StepVector {
                    params,
                    own: m(&mut r),
                    left: m(&mut r),
                    right: m(&mut r),
                }
            }
        })
        .collect()
}

fn config(i: usize) -> CellConfig {
    let mut c = CellConfig::new(i as u32, Preset::Calibrated.params(N as u32));
    c.seed = SEED;
    c
}

/// What cell Q of a host ring received and sent each tick, and its end.
struct Scenario {
    inputs: Vec<(Vec<u8>, Vec<u8>)>,
    lines: Vec<String>,
    state: String,
}

fn hex(b: &[u8]) -> String {
    if b.is_empty() {
        return "-".into();
    }
    b.iter().fold(String::new(), |mut s, x| {
        let _ = write!(s, "{x:02x}");
        s
    })
}

fn scenario() -> Scenario {
    let mut cells: Vec<Cell> = (0..N).map(|i| Cell::new(config(i)).unwrap()).collect();
    let mut prev: Vec<(Vec<u8>, Vec<u8>)> = Vec::new();
    let mut s = Scenario {
        inputs: Vec::new(),
        lines: Vec::new(),
        state: String::new(),
    };
    for t in 0..TICKS {
        let mut out = Vec::with_capacity(N);
        for i in 0..N {
            if t > 0 {
                let (l, r) = ((i + N - 1) % N, (i + 1) % N);
                cells[i].receive(Side::Left, &prev[l].1);
                cells[i].receive(Side::Right, &prev[r].0);
                if i == Q {
                    s.inputs.push((prev[l].1.clone(), prev[r].0.clone()));
                }
            } else if i == Q {
                s.inputs.push((Vec::new(), Vec::new()));
            }
            let tick = cells[i].tick();
            let (tl, tr) = (tick.to_left.as_bytes(), tick.to_right.as_bytes());
            if i == Q {
                s.lines.push(format!(
                    "tick {t} {} {} {}",
                    tick.command.ticks,
                    hex(tl),
                    hex(tr)
                ));
            }
            out.push((tl.to_vec(), tr.to_vec()));
        }
        prev = out;
    }
    let m = cells[Q].state();
    s.state = format!(
        "state {} {:08x} {:08x} {:08x}",
        cells[Q].step_number(),
        m.act.to_bits(),
        m.inh.to_bits(),
        m.pas.to_bits()
    );
    s
}

fn same(a: u32, b: u32) -> bool {
    a == b || (f32::from_bits(a).is_nan() && f32::from_bits(b).is_nan())
}

fn run(elf: &Path, dir: &Path) -> Result<(), String> {
    if !elf.exists() {
        return Err(format!(
            "{} not found: cargo build --release first",
            elf.display()
        ));
    }
    let vectors = step_vectors();
    let sc = scenario();
    let block = Block {
        cell: config(Q),
        ..Block::default()
    };
    let mut file = Header {
        steps: STEPS,
        ticks: TICKS,
        bench: true,
    }
    .emit()
    .to_vec();
    for v in &vectors {
        file.extend_from_slice(&v.emit());
    }
    file.extend_from_slice(&block.emit());
    for (l, r) in &sc.inputs {
        for side in [l, r] {
            file.push(u8::try_from(side.len()).map_err(|_| "input chunk over 255 bytes")?);
            file.extend_from_slice(side);
        }
    }
    std::fs::write(dir.join("vectors.bin"), &file).map_err(|e| e.to_string())?;

    let abs = std::fs::canonicalize(elf).map_err(|e| e.to_string())?;
    let out = Command::new("qemu-system-arm")
        .args(["-M", "microbit", "-nographic", "-monitor", "none"])
        .args(["-icount", "shift=0"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-kernel")
        .arg(&abs)
        .current_dir(dir)
        .output()
        .map_err(|e| {
            format!("cannot start qemu-system-arm (apt-get install qemu-system-arm): {e}")
        })?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!(
            "QEMU exited with {}: {}{}",
            out.status,
            text.lines().last().unwrap_or(""),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let lines: Vec<&str> = text.lines().collect();

    // Step vectors.
    let (mut equal, mut nans) = (0u32, 0u32);
    for (i, v) in vectors.iter().enumerate() {
        let m = step(v.own, v.left, v.right, 0.0, &v.params);
        let want = [m.act.to_bits(), m.inh.to_bits(), m.pas.to_bits()];
        let line = lines
            .iter()
            .find(|l| l.starts_with(&format!("step {i} ")))
            .ok_or(format!("no result for step vector {i}"))?;
        let got: Vec<u32> = line
            .split(' ')
            .skip(2)
            .map(|h| u32::from_str_radix(h, 16).map_err(|e| format!("{line}: {e}")))
            .collect::<Result<_, _>>()?;
        if got.len() != 3 || !got.iter().zip(&want).all(|(&a, &b)| same(a, b)) {
            return Err(format!(
                "step vector {i} ({v:?}): M0 {got:08x?}, host {want:08x?}"
            ));
        }
        if got.iter().zip(&want).any(|(&a, &b)| a != b) {
            if nans == 0 {
                println!("first NaN-only difference, vector {i}: M0 {got:08x?}, host {want:08x?}");
            }
            nans += 1;
        } else {
            equal += 1;
        }
    }
    println!("steps: {equal} of {STEPS} bit-identical, {nans} with NaN results on both sides (payloads differ)");

    // The cell in the ring.
    let ticks: Vec<&&str> = lines.iter().filter(|l| l.starts_with("tick ")).collect();
    if ticks.len() != TICKS as usize {
        return Err(format!("{} tick lines, expected {TICKS}", ticks.len()));
    }
    for (got, want) in ticks.iter().zip(&sc.lines) {
        if **got != want {
            return Err(format!("M0 {got}\nhost {want}"));
        }
    }
    if !lines.contains(&sc.state.as_str()) {
        return Err(format!("final state: host {}", sc.state));
    }
    println!(
        "cell {Q} of {N}: {TICKS} ticks, every frame and goal bit-identical; {}",
        sc.state
    );
    for l in lines.iter().filter(|l| l.starts_with("bench:")) {
        println!("{l}");
    }
    if lines.last() != Some(&"end") {
        return Err("no end line".into());
    }
    Ok(())
}
