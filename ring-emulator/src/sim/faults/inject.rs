//! Applies a fault schedule to a running ring, each fault at its time.

use cell_firmware::{Flags, Frame, Morphogens};
use hal_dynamixel::HardwareErrors;

use super::ticks::{nanos, run_ticks, RunTicks};
use super::{Fault, FaultError, FaultKind, FaultSchedule};
use crate::sim::link::Nanos;
use crate::sim::ring::Ring;

/// The values a poisoned frame carries: finite, CRC-valid, and far outside
/// any state band (as from a neighbour with a memory fault).
pub const POISON: Morphogens = Morphogens {
    act: 1.0e6,
    inh: -1.0e6,
    pas: 1.0e6,
};

/// Walks a schedule along a ring's clock.
#[derive(Debug)]
pub struct FaultInjector {
    schedule: FaultSchedule,
    /// The tick each fault acts before.
    start_ticks: Vec<u64>,
    next: usize,
    /// Servos made silent, and when they answer again.
    servo_wakes: Vec<(Nanos, usize)>,
}

/// When a lasting fault ends, ns (past what a `Nanos` holds: never).
fn end_ns(fault: &Fault) -> Nanos {
    nanos(fault.end_s()).unwrap_or(Nanos::MAX)
}

impl FaultInjector {
    /// Checks `schedule` against `ring` (fidelity mode, targets in the
    /// ring, a tick to act in for every fault in a run of `seconds`).
    pub fn new(schedule: FaultSchedule, ring: &mut Ring, seconds: f64) -> Result<Self, FaultError> {
        if !schedule.is_empty() && ring.fidelity_mut().is_none() {
            return Err(FaultError::NeedsFidelity);
        }
        let cfg = ring.config();
        let run = RunTicks {
            ticks: run_ticks(seconds, cfg.params.dt).unwrap_or(0),
            tick_ns: cfg.tick_ns(),
        };
        let start_ticks = schedule.check(ring.len(), &run)?;
        if let Some(f) = ring.fidelity_mut() {
            let firmware = |i: usize| f.nodes().get(i).is_some_and(|n| n.is_qemu());
            if let Some(&fault) = schedule
                .faults()
                .iter()
                .find(|x| x.kind == FaultKind::Reboot && firmware(x.target))
            {
                return Err(FaultError::QemuReboot { fault });
            }
        }
        Ok(FaultInjector {
            schedule,
            start_ticks,
            next: 0,
            servo_wakes: Vec::new(),
        })
    }

    /// Applies every fault due before the ring's next tick; returns those
    /// that started now.
    pub fn apply_due(&mut self, ring: &mut Ring) -> Result<Vec<Fault>, FaultError> {
        let now = ring.cell_clock_ns();
        self.wake_servos(ring, now);
        let mut started = Vec::new();
        while let Some(&fault) = self.schedule.faults().get(self.next) {
            let start = self.start_ticks.get(self.next);
            if start.is_none_or(|&tick| tick > ring.ticks()) {
                break;
            }
            self.next += 1;
            self.apply(ring, fault, now)?;
            started.push(fault);
        }
        Ok(started)
    }

    fn apply(&mut self, ring: &mut Ring, fault: Fault, now: Nanos) -> Result<(), FaultError> {
        let i = fault.target;
        if fault.kind == FaultKind::Reboot {
            ring.reboot_cell(i);
            return Ok(());
        }
        if fault.kind == FaultKind::Cut {
            return ring
                .cut_link(i, fault.at_s, fault.end_s())
                .map_err(|_| FaultError::NeedsFidelity);
        }
        let step = ring.step_number(i);
        let end = ring.cell_clock_at(end_ns(&fault));
        let f = ring.fidelity_mut().ok_or(FaultError::NeedsFidelity)?;
        let Some(node) = f.node_mut(i) else {
            return Ok(());
        };
        match fault.kind {
            FaultKind::Silent => node.mute_until(end),
            FaultKind::Dead => node.mute_until(Nanos::MAX),
            FaultKind::ServoSilent => {
                node.servo_mut().set_silent(true);
                self.servo_wakes.push((end, i));
            }
            FaultKind::ServoAlert => node.servo_mut().raise_alert(HardwareErrors::OVERLOAD),
            FaultKind::Poison => {
                let wire = Frame {
                    step,
                    state: POISON,
                    flags: Flags::default(),
                }
                .to_wire();
                f.send_both(now, i, &wire, &wire);
            }
            FaultKind::Reboot | FaultKind::Cut => {}
        }
        Ok(())
    }

    fn wake_servos(&mut self, ring: &mut Ring, now: Nanos) {
        let Some(f) = ring.fidelity_mut() else {
            return;
        };
        self.servo_wakes.retain(|&(at, i)| {
            if at > now {
                return true;
            }
            if let Some(node) = f.node_mut(i) {
                node.servo_mut().set_silent(false);
            }
            false
        });
    }
}
