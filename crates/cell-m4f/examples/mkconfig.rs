//! Writes a config block for `-device loader,file=...,addr=0x003FF000`
//! (runs on the host):
//!
//! ```sh
//! cargo run --example mkconfig --target x86_64-unknown-linux-gnu -- \
//!     cfg.bin id=12 servo=13 period=0 preset=calibrated-4-lobes
//! ```
//!
//! Keys (all optional; defaults as `Config::default()`): `id`, `cells`,
//! `preset` (a `cell_firmware::Preset` name), `seed`, `noise`, `timeout`
//! (ticks), `mode` (lockstep|free), `servo`, `level`, `torque` (0|1),
//! `period` (us, 0: frames only), `servo-baud`, `return-delay`, `margin`,
//! `neighbour-baud`, `max-ticks`, `bench` (0|1), `host-clock` (0|1),
//! `host-timeout` (ms).

use std::process::ExitCode;

use cell_firmware::{Preset, SyncMode};
use cell_m4f::config::Config;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next() else {
        eprintln!("usage: mkconfig OUT.bin [key=value ...]");
        return ExitCode::FAILURE;
    };
    let mut c = Config::default();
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
                "id" => c.cell.id = num(v)? as u16,
                "cells" => cells = num(v)? as u16,
                "preset" => {
                    preset = Preset::ALL
                        .iter()
                        .copied()
                        .find(|p| p.name() == v)
                        .ok_or(format!("unknown preset {v}"))?
                }
                "seed" => c.cell.seed = num(v)?,
                "noise" => c.cell.noise = v.parse().map_err(|e| format!("{k}: {e}"))?,
                "timeout" => c.cell.neighbour_timeout_ticks = num(v)? as u32,
                "mode" => {
                    c.cell.mode = match v {
                        "lockstep" => SyncMode::Lockstep,
                        "free" => SyncMode::FreeRunning,
                        _ => return Err(format!("mode: {v}")),
                    }
                }
                "servo" => c.board.servo_id = num(v)? as u8,
                "level" => c.board.status_return_level = num(v)? as u8,
                "torque" => c.board.torque_at_start = num(v)? != 0,
                "period" => c.board.tick_period_us = num(v)? as u32,
                "servo-baud" => c.board.servo_baud = num(v)? as u32,
                "return-delay" => c.board.return_delay_us = num(v)? as u32,
                "margin" => c.board.margin_us = num(v)? as u32,
                "neighbour-baud" => c.board.neighbour_baud = num(v)? as u32,
                "max-ticks" => c.board.max_ticks = num(v)? as u32,
                "bench" => c.board.bench = num(v)? != 0,
                "host-clock" => c.board.host_clock = num(v)? != 0,
                "host-timeout" => c.board.host_timeout_ms = num(v)? as u32,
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
    if let Err(e) = std::fs::write(&out, c.encode()) {
        eprintln!("mkconfig: {out}: {e}");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
