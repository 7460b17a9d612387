//! Safe start and stop: find every servo, set it up, take over its present
//! shape, switch torque on and ramp to the chemistry's shape; torque changes
//! during the run.

use std::time::{Duration, Instant};

use hal_dynamixel::clock::Clock;
use hal_dynamixel::supervisor::{Routine, ServoSettings, ServoSupervisor, SupervisorConfig};
use hal_dynamixel::table::{regs, XM430_W210};
use hal_dynamixel::{BusError, PingInfo};

use super::config::DriveConfig;
use super::error::DriveError;
use super::port::{bus_cycle, Port};
use super::stats::{note_events, DriveStats};
use crate::jobs::Stop;
use crate::sim::servo::rad_to_ticks_f64;

/// Scans all ports; every cell 0..N-1 must answer exactly once as an
/// XM430-W210: on one ID space the ID is the cell, on any port; with
/// `--cells-per-bus` port k holds bus k, its IDs `0..` the cells from its
/// `base` on (`cfg.port_cells`). Fills in each port's IDs.
pub(super) fn scan(
    ports: &mut [Port],
    cfg: &DriveConfig,
    log: &dyn Fn(&str),
) -> Result<(), DriveError> {
    let n = cfg.params.cells as usize;
    let mut owner: Vec<Option<usize>> = vec![None; n];
    let spans = cfg.port_cells();
    for pi in 0..ports.len() {
        let p = &mut ports[pi];
        let count = spans[pi].len();
        let mut found = [PingInfo::default(); 253];
        let k = p.bus.scan(&mut found).unwrap_or(0);
        let mut infos: Vec<PingInfo> = found[..k].to_vec();
        // Single PINGs for whoever the broadcast missed (collisions on a
        // real bus, a slow adapter). `count` <= 253: the IDs fit a u8.
        for id in (0..count).map(|i| i as u8) {
            if !infos.iter().any(|i| i.id == id) && owner[p.cell(id)].is_none() {
                if let Ok(i) = p.bus.ping(id) {
                    infos.push(i);
                }
            }
        }
        let _ = p.bus.discard_input();
        for i in infos {
            if usize::from(i.id) >= count {
                log(&format!(
                    "{}: ignoring servo ID {} (outside 0..{})",
                    p.name,
                    i.id,
                    count - 1
                ));
                continue;
            }
            if i.model_number != XM430_W210.model_number {
                return Err(DriveError::WrongModel {
                    port: p.name.clone(),
                    id: i.id,
                    model: i.model_number,
                });
            }
            let cell = p.cell(i.id);
            match owner[cell] {
                Some(o) if o != pi => {
                    return Err(DriveError::SharedId {
                        id: i.id,
                        first: ports[o].name.clone(),
                        second: ports[pi].name.clone(),
                    })
                }
                Some(_) => {}
                None => owner[cell] = Some(pi),
            }
        }
    }
    let missing: Vec<usize> = (0..n).filter(|&i| owner[i].is_none()).collect();
    if !missing.is_empty() {
        return Err(DriveError::Missing {
            ids: missing,
            ports: ports
                .iter()
                .map(|p| p.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    for (cell, o) in owner.iter().enumerate() {
        if let Some(pi) = o {
            let id = cell - ports[*pi].base;
            // The cells of a port are its base plus an ID below `count`.
            ports[*pi].ids.push(id as u8);
        }
    }
    Ok(())
}

fn with_retry<T>(mut f: impl FnMut() -> Result<T, BusError>) -> Result<T, BusError> {
    f().or_else(|_| f()).or_else(|_| f())
}

/// The goal range of the joint limits, in ticks.
pub(super) fn limit_ticks(cfg: &DriveConfig) -> (i32, i32) {
    let lo = rad_to_ticks_f64(f64::from(cfg.limits.min_rad)).clamp(0, 4095);
    let hi = rad_to_ticks_f64(f64::from(cfg.limits.max_rad)).clamp(0, 4095);
    (lo, hi)
}

/// Position mode, limits, profile velocity; reads the Status Return Level
/// and Return Delay the servos have and sets the buses up for them.
pub(super) fn setup(
    ports: &mut [Port],
    cfg: &DriveConfig,
    stats: &mut DriveStats,
) -> Result<(), DriveError> {
    let (lo, hi) = limit_ticks(cfg);
    let (lo, hi) = (lo as u32, hi as u32);
    for p in ports.iter_mut() {
        let mut delay = 0u32;
        let mut level = 2u8;
        for &id in &p.ids.clone() {
            let name = p.name.clone();
            let e = |what: &'static str| {
                let port = name.clone();
                move |error| DriveError::Servo {
                    port,
                    id,
                    what,
                    error,
                }
            };
            let mode = with_retry(|| p.bus.get(id, regs::OPERATING_MODE))
                .map_err(e("reading Operating Mode"))?;
            let max = with_retry(|| p.bus.get(id, regs::MAX_POSITION_LIMIT))
                .map_err(e("reading Max Position Limit"))?;
            let min = with_retry(|| p.bus.get(id, regs::MIN_POSITION_LIMIT))
                .map_err(e("reading Min Position Limit"))?;
            if mode != 3 || max != hi || min != lo {
                // EEPROM items need torque off.
                with_retry(|| p.bus.set(id, regs::TORQUE_ENABLE, 0)).map_err(e("torque off"))?;
                if mode != 3 {
                    with_retry(|| p.bus.set(id, regs::OPERATING_MODE, 3))
                        .map_err(e("position mode"))?;
                }
                with_retry(|| p.bus.set(id, regs::MAX_POSITION_LIMIT, hi))
                    .map_err(e("Max Position Limit"))?;
                with_retry(|| p.bus.set(id, regs::MIN_POSITION_LIMIT, lo))
                    .map_err(e("Min Position Limit"))?;
            }
            with_retry(|| p.bus.set(id, regs::PROFILE_VELOCITY, cfg.profile_velocity))
                .map_err(e("Profile Velocity"))?;
            let d = with_retry(|| p.bus.get(id, regs::RETURN_DELAY_TIME))
                .map_err(e("reading Return Delay Time"))?;
            let l = with_retry(|| p.bus.get(id, regs::STATUS_RETURN_LEVEL))
                .map_err(e("reading Status Return Level"))?;
            delay = delay.max(u32::from(d) * 2);
            level = level.min(l);
        }
        if level == 0 {
            return Err(DriveError::NoReplies {
                port: p.name.clone(),
            });
        }
        let c = p.bus.config_mut();
        c.return_delay_us = delay;
        c.status_return_level = level;
        stats.return_delay_us.push(delay);
        p.driven = p
            .ids
            .iter()
            .copied()
            .filter(|&id| !cfg.fail.contains(&p.cell_u16(id)))
            .collect();
    }
    Ok(())
}

/// The present shape, read with retries (fast reads, falling back).
pub(super) fn read_start(
    ports: &mut [Port],
    n: usize,
    stats: &mut DriveStats,
    log: &dyn Fn(&str),
) -> Result<Vec<i32>, DriveError> {
    let mut present: Vec<Option<i32>> = vec![None; n];
    for _ in 0..5 {
        for port in ports.iter_mut() {
            let ids: Vec<u8> = port
                .ids
                .iter()
                .copied()
                .filter(|&id| present[port.cell(id)].is_none())
                .collect();
            if port.first_read(&ids, &mut present) {
                stats.fast_read_fallback = true;
                log(&format!(
                    "{}: no answer to FAST_SYNC_READ, using SYNC_READ",
                    port.name
                ));
            }
        }
        if present.iter().all(|p| p.is_some()) {
            break;
        }
    }
    present
        .iter()
        .copied()
        .collect::<Option<Vec<i32>>>()
        .ok_or_else(|| DriveError::NoPresent((0..n).filter(|&i| present[i].is_none()).collect()))
}

/// Goal = present (inside the position limits, else the servo would refuse
/// it and keep an old goal), then torque on (failed servos off); from then
/// on each servo is kept by its supervisor.
pub(super) fn take_over(
    ports: &mut [Port],
    cfg: &DriveConfig,
    start: &[i32],
) -> Result<(), DriveError> {
    let (lo, hi) = limit_ticks(cfg);
    for port in ports.iter_mut() {
        let keeping = supervisor_config(cfg, port.bus.config().status_return_level);
        let now = port.bus.clock().now_us();
        port.keepers = port
            .ids
            .iter()
            .map(|&id| {
                let mut k = ServoSupervisor::new(id, keeping);
                let goal = start[port.cell(id)].clamp(lo, hi);
                k.assume_up(now, Some(goal), !cfg.fail.contains(&port.cell_u16(id)));
                k
            })
            .collect();
        let rec: Vec<(u8, i32)> = port
            .driven
            .iter()
            .map(|&id| (id, start[port.cell(id)].clamp(lo, hi)))
            .collect();
        if !rec.is_empty() {
            port.bus
                .sync_write(regs::GOAL_POSITION, &rec)
                .map_err(|error| DriveError::Port {
                    port: port.name.clone(),
                    what: "goals",
                    error,
                })?;
        }
    }
    sync_torque(ports, |cell| !cfg.fail.contains(&cell))
}

/// How drive's supervisors keep a servo: the settings of [`setup`] (position
/// mode, the Status Return Level the port found, the profile velocity), no
/// polls (every cycle's present-position read carries each servo's alert
/// bit), goals and torque left to drive's SYNC_WRITEs except at bring-up.
pub(super) fn supervisor_config(cfg: &DriveConfig, status_return_level: u8) -> SupervisorConfig {
    let settings = ServoSettings {
        operating_mode: Some(3),
        status_return_level,
        profile_velocity: Some(cfg.profile_velocity),
    };
    let mut c = SupervisorConfig::new(&XM430_W210, settings);
    c.routine = Routine::RecoveryOnly;
    c.poll_every = 0;
    c
}

/// Ramps the goals from the present shape `start` to `goals` over
/// `cfg.ramp_s` robot seconds (smoothstep), cycling the buses.
pub(super) fn ramp(
    ports: &mut [Port],
    cfg: &DriveConfig,
    start: &[i32],
    goals: &[u32],
    present: &mut [Option<i32>],
    stop: &Stop,
    stats: &mut DriveStats,
) {
    let (lo, hi) = limit_ticks(cfg);
    let cycle_wall = Duration::from_secs_f64(cfg.cycle_ms / 1000.0);
    let t0 = Instant::now();
    let mut ramp_goals = vec![0u32; goals.len()];
    loop {
        let r = t0.elapsed().as_secs_f64() * cfg.time_scale;
        if r >= cfg.ramp_s || stop.requested().is_some() {
            return;
        }
        let f = (r / cfg.ramp_s.max(1e-9)).clamp(0.0, 1.0);
        let f = f * f * (3.0 - 2.0 * f);
        for i in 0..goals.len() {
            let a = f64::from(start[i].clamp(lo, hi));
            let b = f64::from(goals[i]);
            ramp_goals[i] = (a + (b - a) * f).round().clamp(0.0, 4095.0) as u32;
        }
        let c0 = Instant::now();
        let res = bus_cycle(ports, &ramp_goals, present, cfg.retries);
        note_events(stats, &res);
        if let Some(w) = cycle_wall.checked_sub(c0.elapsed()) {
            std::thread::sleep(w);
        }
    }
}

/// Torque on or off for the servos of some `cells` during the run (and
/// their goals written or not from then on).
pub(super) fn set_torque(ports: &mut [Port], cells: &[u16], on: bool, stats: &mut DriveStats) {
    for port in ports.iter_mut() {
        let here: Vec<u8> = port
            .ids
            .iter()
            .copied()
            .filter(|&id| cells.contains(&port.cell_u16(id)))
            .collect();
        if here.is_empty() {
            continue;
        }
        let rec: Vec<(u8, u8)> = here.iter().map(|&id| (id, u8::from(on))).collect();
        if port.bus.sync_write(regs::TORQUE_ENABLE, &rec).is_err() {
            stats.write_errors += 1;
        }
        if on {
            for id in here {
                if !port.driven.contains(&id) {
                    port.driven.push(id);
                }
            }
            port.driven.sort_unstable();
        } else {
            port.driven.retain(|id| !here.contains(id));
        }
    }
    for &cell in cells {
        if on {
            stats.failed_servos.retain(|&x| x != cell);
        } else if !stats.failed_servos.contains(&cell) {
            stats.failed_servos.push(cell);
        }
    }
}

/// Torque of every servo on every port: on where `on(cell)`.
pub(super) fn sync_torque(ports: &mut [Port], on: impl Fn(u16) -> bool) -> Result<(), DriveError> {
    for p in ports.iter_mut() {
        let ids = p.ids.clone();
        write_torque(p, &ids, &on)?;
    }
    Ok(())
}

/// One SYNC_WRITE of Torque Enable to `ids` on `p`: on where `on(cell)`.
fn write_torque(p: &mut Port, ids: &[u8], on: impl Fn(u16) -> bool) -> Result<(), DriveError> {
    if ids.is_empty() {
        return Ok(());
    }
    let rec: Vec<(u8, u8)> = ids
        .iter()
        .map(|&id| (id, u8::from(on(p.cell_u16(id)))))
        .collect();
    p.bus
        .sync_write(regs::TORQUE_ENABLE, &rec)
        .map_err(|error| DriveError::Port {
            port: p.name.clone(),
            what: "torque",
            error,
        })
}

/// Torque off at the stop, confirmed: after the SYNC_WRITE each servo's
/// Torque Enable is read back, and the write is sent again (at most three
/// times in all) to whoever still reads on or did not answer. A servo
/// processes its packets in order, so a read-back also proves the write
/// arrived. Returns the cells whose torque-off was never confirmed.
pub(super) fn torque_off_confirmed(ports: &mut [Port]) -> Result<Vec<u16>, DriveError> {
    const ATTEMPTS: usize = 3;
    let mut unconfirmed = Vec::new();
    for p in ports.iter_mut() {
        let mut pending = p.ids.clone();
        for _ in 0..ATTEMPTS {
            if pending.is_empty() {
                break;
            }
            let _ = p.bus.discard_input();
            write_torque(p, &pending, |_| false)?;
            pending.retain(|&id| !matches!(p.bus.get(id, regs::TORQUE_ENABLE), Ok(0)));
        }
        unconfirmed.extend(pending.iter().map(|&id| p.cell_u16(id)));
    }
    Ok(unconfirmed)
}
