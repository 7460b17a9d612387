//! One serial port and the servos on it: the bus part of a control cycle
//! (goals out, present positions in, retries, the fast-read fallback), and
//! every port's cycle at once.

use hal_dynamixel::clock::StdClock;
use hal_dynamixel::serial::SerialTransport;
use hal_dynamixel::supervisor::{Event, ServoSupervisor};
use hal_dynamixel::table::regs;
use hal_dynamixel::{Bus, BusConfig, BusError};

use super::config::DriveConfig;
use super::error::DriveError;
use super::fallback::{Next, ReadFallback, Switch};
use crate::output::BusErrors;

type PortBus = Bus<SerialTransport, StdClock>;

/// One serial port and the servos on it.
pub(super) struct Port {
    pub(super) name: String,
    pub(super) bus: PortBus,
    /// The ring position of ID 0 on this port: 0 on one ID space, the
    /// bus's first cell with `--cells-per-bus` (see [`cell`](Self::cell)).
    pub(super) base: usize,
    /// The servo IDs on this port.
    pub(super) ids: Vec<u8>,
    /// The IDs whose goals are written (not failed).
    pub(super) driven: Vec<u8>,
    pub(super) reads: ReadFallback,
    /// One supervisor per servo, in the order of `ids` (set up by
    /// `bringup::take_over`): it sees the alert bit of each present-position
    /// slot and REBOOTs with back-off.
    pub(super) keepers: Vec<ServoSupervisor>,
}

/// The result of one port's cycle.
#[derive(Default)]
pub(super) struct PortCycle {
    pub(super) errors: BusErrors,
    /// The cells whose reading failed.
    pub(super) failed_cells: Vec<u16>,
    pub(super) retries: u64,
    pub(super) retry_ok: u64,
    pub(super) write_error: bool,
    pub(super) fell_back: bool,
    pub(super) back_to_fast: bool,
    /// What the supervisors reported, by cell.
    pub(super) events: Vec<(u16, Event)>,
}

impl Port {
    /// The ring position of servo `id` on this port.
    pub(super) fn cell(&self, id: u8) -> usize {
        self.base + usize::from(id)
    }

    /// [`cell`](Self::cell) as the `u16` that lists of servos hold.
    pub(super) fn cell_u16(&self, id: u8) -> u16 {
        cell_u16(self.base, id)
    }

    pub(super) fn open(name: &str, base: usize, cfg: &DriveConfig) -> Result<Port, DriveError> {
        let t = SerialTransport::open(name, cfg.baud).map_err(|error| DriveError::Open {
            port: name.to_string(),
            error,
        })?;
        let bc = BusConfig {
            margin_us: cfg.margin_us,
            ..BusConfig::with_baud(cfg.baud)
        };
        Ok(Port {
            name: name.to_string(),
            bus: Bus::new(t, StdClock::new(), bc),
            base,
            ids: Vec::new(),
            driven: Vec::new(),
            reads: ReadFallback::new(cfg.read),
            keepers: Vec::new(),
        })
    }

    /// Reads present positions of `ids` into `present` (indexed by cell);
    /// returns how many answered, and each failure in `errors`.
    pub(super) fn read_present(
        &mut self,
        ids: &[u8],
        fast: bool,
        present: &mut [Option<i32>],
        errors: &mut Vec<(u8, BusError)>,
    ) -> usize {
        if ids.is_empty() {
            return 0;
        }
        // A reply that came late (after its read timed out, e.g. on a stalled
        // host) would otherwise be taken for this read's, and every later
        // read would then get the previous cycle's reply.
        let _ = self.bus.discard_input();
        let mut out = vec![Err(BusError::Timeout); ids.len()];
        let r = if fast {
            self.bus
                .fast_sync_read(regs::PRESENT_POSITION, ids, &mut out)
        } else {
            self.bus.sync_read(regs::PRESENT_POSITION, ids, &mut out)
        };
        if let Err(e) = r {
            for o in out.iter_mut() {
                *o = Err(e);
            }
        }
        let mut ok = 0;
        for (&id, o) in ids.iter().zip(out) {
            match o {
                Ok(v) => {
                    present[self.cell(id)] = Some(v);
                    ok += 1;
                }
                Err(e) => errors.push((id, e)),
            }
        }
        ok
    }

    /// Runs the probes the fallback asks for after a read of `ids`.
    fn probe(
        &mut self,
        mut next: Next,
        ids: &[u8],
        present: &mut [Option<i32>],
        errors: &mut Vec<(u8, BusError)>,
    ) -> Switch {
        loop {
            next = match next {
                Next::Done => return Switch::Stay,
                Next::ProbeSyncOne | Next::ProbeSyncAll => {
                    let probed = if next == Next::ProbeSyncOne {
                        &ids[..1]
                    } else {
                        ids
                    };
                    let mut e = Vec::new();
                    let answered = self.read_present(probed, false, present, &mut e) > 0;
                    if answered {
                        errors
                            .retain(|(id, _)| !probed.contains(id) || e.iter().any(|x| x.0 == *id));
                    }
                    self.reads.after_sync_probe(answered)
                }
                Next::ProbeFast => {
                    let mut e = Vec::new();
                    let mut scratch = present.to_vec();
                    let answered = self.read_present(ids, true, &mut scratch, &mut e);
                    return self.reads.after_fast_probe(answered, ids.len());
                }
            };
        }
    }

    /// The first read of the present shape at bring-up (falling back to
    /// SYNC_READ if the servos never answer fast reads); `true` on a fallback.
    pub(super) fn first_read(&mut self, ids: &[u8], present: &mut [Option<i32>]) -> bool {
        let mut e = Vec::new();
        let ok = self.read_present(ids, self.reads.fast(), present, &mut e);
        let next = self.reads.after_first_read(ok);
        self.probe(next, ids, present, &mut e) == Switch::FellBack
    }

    /// Goals out, present positions in, with retries and the fast-read
    /// fallback, then each servo's supervisor. A servo its supervisor is
    /// rebooting or bringing up is not read: it would only time out.
    pub(super) fn cycle(
        &mut self,
        goals: &[(u8, i32)],
        present: &mut [Option<i32>],
        retries: u32,
    ) -> PortCycle {
        let mut pc = PortCycle::default();
        if !goals.is_empty() && self.bus.sync_write(regs::GOAL_POSITION, goals).is_err() {
            pc.write_error = true;
        }
        let ids: Vec<u8> = match self.keepers.is_empty() {
            true => self.ids.clone(),
            false => self
                .keepers
                .iter()
                .filter(|k| k.answers())
                .map(|k| k.id())
                .collect(),
        };
        if ids.is_empty() {
            self.keep(goals, &mut pc);
            return pc;
        }
        let mut errors = Vec::new();
        let ok = self.read_present(&ids, self.reads.fast(), present, &mut errors);
        let next = self.reads.after_read(ok, ids.len());
        match self.probe(next, &ids, present, &mut errors) {
            Switch::FellBack => pc.fell_back = true,
            Switch::BackToFast => pc.back_to_fast = true,
            Switch::Stay => {}
        }
        for _ in 0..retries {
            if errors.is_empty() {
                break;
            }
            let again: Vec<u8> = errors.iter().map(|(id, _)| *id).collect();
            for (_, e) in errors.drain(..) {
                pc.errors.count(&e);
            }
            pc.retries += again.len() as u64;
            let mut e2 = Vec::new();
            pc.retry_ok += self.read_present(&again, self.reads.fast(), present, &mut e2) as u64;
            errors = e2;
        }
        for (id, e) in errors {
            pc.errors.count(&e);
            pc.failed_cells.push(self.cell_u16(id));
        }
        self.keep(goals, &mut pc);
        pc
    }

    /// Each supervisor's tick. Their own bus operations (the Hardware Error
    /// Status read, REBOOT, bring-up) are recovery, not readings: their
    /// failures are not counted as bus errors.
    fn keep(&mut self, goals: &[(u8, i32)], pc: &mut PortCycle) {
        for k in self.keepers.iter_mut() {
            let id = k.id();
            let goal = goals.iter().find(|g| g.0 == id).map(|g| g.1);
            let torque = self.driven.contains(&id);
            if let Some(e) = k.tick(&mut self.bus, goal, torque, &mut |_| {}) {
                pc.events.push((cell_u16(self.base, id), e));
            }
        }
    }
}

/// The bus part of one control cycle over all ports, in parallel.
pub(super) fn bus_cycle(
    ports: &mut [Port],
    goals: &[u32],
    present: &mut [Option<i32>],
    retries: u32,
) -> Vec<PortCycle> {
    let mut parts: Vec<Vec<Option<i32>>> = ports.iter().map(|_| present.to_vec()).collect();
    let records = |p: &Port| -> Vec<(u8, i32)> {
        p.driven
            .iter()
            .map(|&id| (id, goals[p.cell(id)] as i32))
            .collect()
    };
    let results: Vec<PortCycle> = if ports.len() == 1 {
        let recs = records(&ports[0]);
        vec![ports[0].cycle(&recs, &mut parts[0], retries)]
    } else {
        let joined: Vec<Option<PortCycle>> = std::thread::scope(|sc| {
            let hs: Vec<_> = ports
                .iter_mut()
                .zip(parts.iter_mut())
                .map(|(p, part)| {
                    let recs = records(p);
                    sc.spawn(move || p.cycle(&recs, part, retries))
                })
                .collect();
            hs.into_iter().map(|h| h.join().ok()).collect()
        });
        joined
            .into_iter()
            .zip(ports.iter())
            .zip(parts.iter_mut())
            .map(|((r, p), part)| r.unwrap_or_else(|| panicked_cycle(p, part)))
            .collect()
    };
    for (p, part) in ports.iter().zip(parts) {
        for &id in &p.ids {
            present[p.cell(id)] = part[p.cell(id)];
        }
    }
    results
}

/// The cycle of a port whose thread panicked: none of its servos counts as
/// read (whatever the thread wrote is dropped), each a failed reading of
/// kind "other", so the cycle shows up as one with missing readings.
fn panicked_cycle(p: &Port, part: &mut [Option<i32>]) -> PortCycle {
    cycle_of_lost(p.base, &p.ids, part)
}

/// [`panicked_cycle`] of the servos `ids` from cell `base` on.
fn cycle_of_lost(base: usize, ids: &[u8], part: &mut [Option<i32>]) -> PortCycle {
    let mut pc = PortCycle::default();
    for &id in ids {
        part[base + usize::from(id)] = None;
        pc.errors.other += 1;
        pc.failed_cells.push(cell_u16(base, id));
    }
    pc
}

/// The cell of servo `id` on a port whose ID 0 is cell `base`, as the
/// `u16` that lists of servos hold (a hardware ring has at most
/// `HARDWARE_CELLS_MAX` cells, so it fits).
fn cell_u16(base: usize, id: u8) -> u16 {
    u16::try_from(base + usize::from(id)).unwrap_or(u16::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicked_port_counts_its_servos_as_missing() {
        let mut part = vec![Some(1), Some(2), Some(3), Some(4)];
        let pc = cycle_of_lost(0, &[2, 3], &mut part);
        assert_eq!(part, vec![Some(1), Some(2), None, None]);
        assert_eq!(pc.failed_cells, vec![2, 3]);
        // On the second bus of two, ID 0 is the first cell after the first bus.
        let mut part = vec![Some(1); 6];
        let pc = cycle_of_lost(3, &[0, 2], &mut part);
        assert_eq!(part, [Some(1), Some(1), Some(1), None, Some(1), None]);
        assert_eq!(pc.failed_cells, vec![3, 5]);
        assert_eq!(pc.errors.other, 2);
        assert_eq!(pc.errors.total(), 2);
    }
}
