//! How each fault went: the steps it cost and how long until the ring was
//! back.
//!
//! # Back in the pattern
//!
//! A clean run with the same seed is stepped alongside (the ring kernel:
//! bit-identical to a clean lockstep fidelity ring at equal step numbers).
//! After a chemistry fault (reboot, silent, cut, dead, poison) has ended, the
//! ring is back from the moment it stays back to the end of the run (and
//! at least [`RECOVERY_SETTLE_S`]); back means: its cells are within
//! one step of each other and its activator pattern, at the cells' median
//! step, has the clean run's dominant mode and lies within
//! [`RECOVERY_TOLERANCE`] of the clean run's at that step: the L2 distance
//! of their Fourier amplitude spectra relative to the clean one
//! ([`spectral_distance`]; one cell reset from a 3-lobe pattern is about
//! 0.2 away). The comparison ignores where the pattern sits along the
//! ring: a fault may shift it for good, and the ring still turns the same
//! way.
//!
//! After a servo fault the ring is back when that servo has torque again,
//! no hardware error, and the cell's goal, in the same sense.
//!
//! # Steps lost
//!
//! A clean lockstep ring advances every cell every tick. Steps lost are the
//! cell-steps the ring did not take from the fault's start to its recovery
//! (to the end of the run when it did not recover); for a servo fault, the
//! ticks the servo did not follow its cell. Overlapping faults share steps.

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

use cell_firmware::{joint_angle, Params};

use super::{dominant_mode, ring_mode};
use crate::sim::chemistry::RingChemistry;
use crate::sim::faults::ticks::whole;
use crate::sim::faults::{Fault, FaultKind};
use crate::sim::ring::Ring;

/// Largest [`spectral_distance`] from the clean run for the ring to count
/// as back in its pattern.
pub const RECOVERY_TOLERANCE: f64 = 0.05;
/// How long the ring must stay back, at the least, before the run ends, s.
pub const RECOVERY_SETTLE_S: f64 = 2.0;
/// Ticks between two looks.
const CHECK_EVERY: u64 = 10;
/// Clean-run activator snapshots kept, in steps: how far the faulty ring
/// may lag behind the clean one and still be compared.
const HISTORY_STEPS: usize = 120_000;

#[derive(Debug)]
struct Track {
    fault: Fault,
    start_tick: u64,
    end_tick: u64,
    /// Ring advances (servo faults: ticks followed) when it started.
    start_count: u64,
    /// Back since this tick, and the count then.
    back_since: Option<(u64, u64)>,
}

/// Measures every fault of a run against a clean run with the same seed.
#[derive(Debug)]
pub struct Recovery {
    reference: RingChemistry,
    params: Params,
    /// Clean activator patterns by step: `history[k]` is step `first + k`.
    history: VecDeque<Vec<f64>>,
    first: u64,
    tracks: Vec<Track>,
    /// Per cell, ticks its servo followed its cell.
    followed: Vec<u64>,
    settle_ticks: u64,
    tick_s: f64,
}

impl Recovery {
    /// A clean twin of `ring` (same cells, parameters and seed).
    pub fn new(ring: &Ring) -> Self {
        let cfg = ring.config();
        let reference = RingChemistry::new(&cfg.cell_configs());
        let tick_s = cfg.tick_ns() as f64 * 1e-9;
        // Both within the longest run: a whole number of ticks.
        let settle_ticks = whole(RECOVERY_SETTLE_S / tick_s).unwrap_or(u64::MAX);
        let mut r = Recovery {
            reference,
            params: cfg.params,
            history: VecDeque::new(),
            first: 0,
            tracks: Vec::new(),
            followed: vec![0; ring.len()],
            settle_ticks,
            tick_s,
        };
        r.remember();
        r
    }

    fn remember(&mut self) {
        let n = self.reference.len();
        self.history.push_back(
            (0..n)
                .map(|i| f64::from(self.reference.state(i).act))
                .collect(),
        );
        if self.history.len() > HISTORY_STEPS {
            self.history.pop_front();
            self.first += 1;
        }
    }

    /// A fault started now.
    pub fn started(&mut self, fault: Fault, ring: &Ring) {
        let tick = ring.ticks();
        let count = self.count(&fault, ring);
        // A duration past what a u64 of ticks holds never ends.
        let lasts = whole(fault.duration_s / self.tick_s).unwrap_or(u64::MAX);
        self.tracks.push(Track {
            fault,
            start_tick: tick,
            end_tick: tick.saturating_add(lasts),
            start_count: count,
            back_since: None,
        });
    }

    fn count(&self, fault: &Fault, ring: &Ring) -> u64 {
        if is_servo(fault.kind) {
            self.followed.get(fault.target).copied().unwrap_or(0)
        } else {
            ring.advances()
        }
    }

    /// After each tick of `ring`: steps the clean twin, looks every few
    /// ticks.
    pub fn observe(&mut self, ring: &Ring) {
        if self.reference.step(&self.params, ring.light()).is_ok() {
            self.remember();
        }
        for (i, f) in self.followed.iter_mut().enumerate() {
            *f += u64::from(servo_follows(ring, i));
        }
        let tick = ring.ticks();
        if self.tracks.is_empty() || !tick.is_multiple_of(CHECK_EVERY) {
            return;
        }
        let pattern_back = self.pattern_back(ring);
        for k in 0..self.tracks.len() {
            let t = &self.tracks[k];
            if tick < t.end_tick {
                continue;
            }
            let back = if is_servo(t.fault.kind) {
                servo_follows(ring, t.fault.target)
            } else {
                pattern_back
            };
            let count = self.count(&t.fault, ring);
            let t = &mut self.tracks[k];
            match (back, t.back_since) {
                (false, _) => t.back_since = None,
                (true, None) => t.back_since = Some((tick, count)),
                (true, Some(_)) => {}
            }
        }
    }

    /// Whether the ring is in the clean run's pattern (see the module).
    fn pattern_back(&self, ring: &Ring) -> bool {
        let n = ring.len();
        let mut steps: Vec<u64> = (0..n).map(|i| u64::from(ring.step_number(i))).collect();
        steps.sort_unstable();
        if steps[n - 1] - steps[0] > 1 {
            return false;
        }
        let median = steps[n / 2];
        let Some(clean) = median
            .checked_sub(self.first)
            .and_then(|k| self.history.get(k as usize))
        else {
            return false;
        };
        let ours: Vec<f64> = (0..n).map(|i| f64::from(ring.morphogens(i).act)).collect();
        if dominant_mode(&ours) != dominant_mode(clean) {
            return false;
        }
        spectral_distance(&ours, clean) <= RECOVERY_TOLERANCE
    }

    /// The outcome of every fault, in start order.
    pub fn finish(&self, ring: &Ring) -> Vec<FaultOutcome> {
        let end_tick = ring.ticks();
        self.tracks
            .iter()
            .map(|t| {
                // Back for good: from the start of the last stretch back,
                // if it lasted the settle time to the end of the run.
                let recovered = t
                    .back_since
                    .filter(|(since, _)| end_tick - since >= self.settle_ticks);
                let (until, count) = recovered.unwrap_or((end_tick, self.count(&t.fault, ring)));
                let expected = if is_servo(t.fault.kind) {
                    until - t.start_tick
                } else {
                    (until - t.start_tick) * ring.len() as u64
                };
                let done = count.saturating_sub(t.start_count);
                FaultOutcome {
                    fault: t.fault.to_string(),
                    kind: t.fault.kind.name().to_string(),
                    target: t.fault.target,
                    at_s: t.fault.at_s,
                    duration_s: t.fault.duration_s,
                    steps_lost: expected.saturating_sub(done),
                    recovered_after_s: recovered.map_or(f64::NAN, |(since, _)| {
                        since.saturating_sub(t.end_tick) as f64 * self.tick_s
                    }),
                }
            })
            .collect()
    }
}

/// The distance of two ring profiles whatever their position along the
/// ring: the L2 distance of their Fourier amplitude spectra (modes 0 to
/// N/2), relative to the second's.
pub fn spectral_distance(a: &[f64], b: &[f64]) -> f64 {
    let spectrum = |x: &[f64]| -> Vec<f64> {
        (0..=x.len() / 2)
            .map(|m| {
                let (re, im) = ring_mode(x, m);
                re.hypot(im)
            })
            .collect()
    };
    let (sa, sb) = (spectrum(a), spectrum(b));
    let diff: f64 = sa.iter().zip(&sb).map(|(x, y)| (x - y).powi(2)).sum();
    let norm: f64 = sb.iter().map(|y| y * y).sum();
    (diff / norm.max(f64::MIN_POSITIVE)).sqrt()
}

fn is_servo(kind: FaultKind) -> bool {
    matches!(kind, FaultKind::ServoSilent | FaultKind::ServoAlert)
}

/// Whether cell `i`'s servo follows its cell: torque on, no hardware
/// error, and the cell's goal.
fn servo_follows(ring: &Ring, i: usize) -> bool {
    let Some(servo) = ring.servo(i) else {
        return true;
    };
    let d = servo.device();
    let limits = ring.config().limits;
    let goal = cell_firmware::command(joint_angle(ring.morphogens(i)), &limits).ticks;
    d.torque_enabled() == ring.torque_on(i)
        && d.hardware_errors().is_empty()
        && d.goal_position() == goal as i32
}

/// What one fault of a `--fault` schedule cost (this module measures
/// it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultOutcome {
    /// The fault as written (`reboot:5@100`).
    pub fault: String,
    /// Its kind (`reboot`, `silent`, ...).
    pub kind: String,
    /// The cell, or for `cut` the link.
    pub target: usize,
    /// When it started, s.
    pub at_s: f64,
    /// How long it lasted, s (0 for one-off faults).
    pub duration_s: f64,
    /// Cell-steps lost (servo faults: ticks the servo did not follow).
    pub steps_lost: u64,
    /// Seconds from the fault's end until the ring was back; `null` when it
    /// was not back by the end of the run.
    #[serde(with = "crate::nullable")]
    pub recovered_after_s: f64,
}
