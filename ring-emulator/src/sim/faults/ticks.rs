//! Fault times as tick indices, in integers.
//!
//! A run of `ticks` ticks applies the faults due before each tick k = 0 to
//! `ticks - 1`, at robot time k * `tick_ns`: a fault at T acts before tick
//! ceil(T / tick), and a T past the start of the last tick would never
//! act, so the schedule check refuses it. Seconds become nanoseconds and
//! ticks by checked conversion ([`whole`]), never by a float comparison
//! or a cast that saturates.

use crate::sim::link::Nanos;

/// The ticks a run really has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunTicks {
    /// Ticks in the run.
    pub ticks: u64,
    /// Length of one tick, ns.
    pub tick_ns: Nanos,
}

impl RunTicks {
    /// The tick a fault at `at_s` acts before, if the run has it.
    pub fn start_tick(&self, at_s: f64) -> Option<u64> {
        if self.tick_ns == 0 {
            return None;
        }
        let tick = nanos(at_s)?.div_ceil(self.tick_ns);
        (tick < self.ticks).then_some(tick)
    }

    /// When the last tick starts, s (`None`: the run has no tick).
    pub fn last_tick_s(&self) -> Option<f64> {
        let last = self.ticks.checked_sub(1)?.checked_mul(self.tick_ns)?;
        Some(last as f64 * 1e-9)
    }
}

/// Ticks of a run of `seconds` at step `dt` (`None` when the count is not
/// a whole number a `u64` holds).
pub fn run_ticks(seconds: f64, dt: f32) -> Option<u64> {
    whole(seconds / f64::from(dt))
}

/// `s` seconds in whole nanoseconds.
pub fn nanos(s: f64) -> Option<Nanos> {
    whole(s * 1e9)
}

/// `x` rounded, if it is finite, at least 0 and below 2^64.
pub fn whole(x: f64) -> Option<u64> {
    /// 2^64, exactly as an f64.
    const LIMIT: f64 = 18_446_744_073_709_551_616.0;
    let r = x.round();
    (r.is_finite() && (0.0..LIMIT).contains(&r)).then_some(r as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_acts_before_the_first_tick_at_or_after_its_time() {
        let run = RunTicks {
            ticks: run_ticks(2.0, 1e-3).unwrap(),
            tick_ns: 1_000_000,
        };
        assert_eq!(run.ticks, 2000);
        assert_eq!(run.start_tick(0.0), Some(0));
        assert_eq!(run.start_tick(1.0), Some(1000));
        assert_eq!(run.start_tick(1.0005), Some(1001));
        assert_eq!(run.start_tick(1.999), Some(1999));
        // The run's end: no tick left to act in.
        assert_eq!(run.start_tick(1.9995), None);
        assert_eq!(run.start_tick(2.0), None);
        assert_eq!(run.start_tick(1e17), None);
        assert_eq!(run.last_tick_s(), Some(1.999));
    }

    #[test]
    fn conversions_refuse_what_a_u64_does_not_hold() {
        assert_eq!(whole(1e20), None);
        assert_eq!(whole(-1.0), None);
        assert_eq!(whole(f64::NAN), None);
        assert_eq!(whole(f64::INFINITY), None);
        assert_eq!(nanos(1e17), None);
        assert_eq!(nanos(1e5), Some(100_000_000_000_000));
        let none = RunTicks {
            ticks: 0,
            tick_ns: 1_000_000,
        };
        assert_eq!(none.start_tick(0.0), None);
        assert_eq!(none.last_tick_s(), None);
    }
}
