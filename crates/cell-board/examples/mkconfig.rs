//! Writes a config block (`cell_firmware::config`, 96 bytes) for any board
//! image: QEMU loads it with `-device loader,file=cfg.bin,addr=...`, a real
//! board gets it flashed at its config address. Runs on the host:
//!
//! ```sh
//! cd crates/cell-board
//! cargo run --example mkconfig -- cfg.bin id=12 servo=13 period=0 preset=calibrated-4-lobes
//! ```
//!
//! Keys (all optional; defaults as `Block::default()`): `id`, `cells`,
//! `preset` (a `cell_firmware::Preset` name), `seed`, `noise`, `timeout`
//! (ticks), `mode` (lockstep|free), `servo`, `level`, `torque` (0|1),
//! `period` (us, 0: frames only), `servo-baud`, `return-delay`, `margin`,
//! `neighbour-baud`, `max-ticks`, `bench` (0|1), `host-clock` (0|1),
//! `host-timeout` (ms).

use std::process::ExitCode;

use cell_firmware::config::Block;
use cell_firmware::{Preset, SyncMode};

/// An unsigned field of the config block.
trait Field: TryFrom<u64> + Into<u64> {
    const MAX: Self;
}

impl Field for u8 {
    const MAX: u8 = u8::MAX;
}

impl Field for u16 {
    const MAX: u16 = u16::MAX;
}

impl Field for u32 {
    const MAX: u32 = u32::MAX;
}

/// `value` as the integer type of `key`'s field; a value that does not fit
/// is an error naming the key and the allowed range, never truncated.
fn int<T: Field>(key: &str, value: &str) -> Result<T, String> {
    let n = value.parse::<u64>().map_err(|e| format!("{key}: {e}"))?;
    T::try_from(n).map_err(|_| format!("{key}: {n} is out of range 0..={}", T::MAX.into()))
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next() else {
        eprintln!("usage: mkconfig OUT.bin [key=value ...]");
        return ExitCode::FAILURE;
    };
    let mut c = Block::default();
    let mut preset = Preset::Calibrated;
    let mut cells = c.cell.params.cells;
    for a in args {
        let Some((k, v)) = a.split_once('=') else {
            eprintln!("mkconfig: expected key=value, got {a}");
            return ExitCode::FAILURE;
        };
        let num = |v: &str| v.parse::<u64>().map_err(|e| format!("{k}: {e}"));
        let r: Result<(), String> = (|| {
            match k {
                "id" => c.cell.id = int(k, v)?,
                "cells" => cells = int(k, v)?,
                "preset" => preset = v.parse().map_err(|_| format!("unknown preset {v}"))?,
                "seed" => c.cell.seed = num(v)?,
                "noise" => c.cell.noise = v.parse().map_err(|e| format!("{k}: {e}"))?,
                "timeout" => c.cell.neighbour_timeout_ticks = int(k, v)?,
                "mode" => {
                    c.cell.mode = match v {
                        "lockstep" => SyncMode::Lockstep,
                        "free" => SyncMode::FreeRunning,
                        _ => return Err(format!("mode: {v}")),
                    }
                }
                "servo" => c.board.servo_id = int(k, v)?,
                "level" => c.board.status_return_level = int(k, v)?,
                "torque" => c.board.torque_at_start = num(v)? != 0,
                "period" => c.board.tick_period_us = int(k, v)?,
                "servo-baud" => c.board.servo_baud = int(k, v)?,
                "return-delay" => c.board.return_delay_us = int(k, v)?,
                "margin" => c.board.margin_us = int(k, v)?,
                "neighbour-baud" => c.board.neighbour_baud = int(k, v)?,
                "max-ticks" => c.board.max_ticks = int(k, v)?,
                "bench" => c.board.bench = num(v)? != 0,
                "host-clock" => c.board.host_clock = num(v)? != 0,
                "host-timeout" => c.board.host_timeout_ms = int(k, v)?,
                _ => return Err(format!("unknown key {k}")),
            }
            Ok(())
        })();
        if let Err(e) = r {
            eprintln!("mkconfig: {e}");
            return ExitCode::FAILURE;
        }
    }
    c.cell.params = preset.params(cells);
    if let Err(e) = c.cell.params.validate() {
        eprintln!("mkconfig: invalid parameters: {e:?}");
        return ExitCode::FAILURE;
    }
    if let Err(e) = std::fs::write(&out, c.emit()) {
        eprintln!("mkconfig: {out}: {e}");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
