//! When the main loop runs a tick.
//!
//! A tick runs
//! - once at start (the cell announces itself),
//! - whenever at least one new good frame arrived from *both* sides since
//!   the last tick (in lockstep this is exactly when the cell may be able to
//!   advance, so a ring runs as fast as its links allow), or
//! - when the tick period has elapsed since the last tick (if it is not 0):
//!   this keeps the neighbour timeouts counting and the frames flowing when a
//!   side is silent or a frame was lost.
//!
//! With period 0 the cell ticks only on frames from both sides: a host that
//! drives the cell in lockstep (the QEMU ring) then gets exactly one tick per
//! pair of frames it sends, however slow the host is. A silent neighbour
//! then stops the cell, so real boards use a period (the default is 1 ms,
//! dt = 1e-3 of robot time per tick).

/// Tick pacing state.
#[derive(Clone, Copy, Debug)]
pub struct Pacer {
    period_us: u32,
    last_us: u64,
    seen: [u32; 2],
    started: bool,
}

impl Pacer {
    /// A pacer with the given period (0: frames only).
    pub const fn new(period_us: u32) -> Self {
        Pacer {
            period_us,
            last_us: 0,
            seen: [0; 2],
            started: false,
        }
    }

    /// Whether to tick now, given the time and the good-frame counters of
    /// the left and right links.
    pub fn due(&self, now_us: u64, frames_ok: [u32; 2]) -> bool {
        if !self.started {
            return true;
        }
        let both_new = frames_ok[0] != self.seen[0] && frames_ok[1] != self.seen[1];
        let period_over =
            self.period_us != 0 && now_us.saturating_sub(self.last_us) >= u64::from(self.period_us);
        both_new || period_over
    }

    /// Records a tick, taken at `now_us` with these counters.
    pub fn ticked(&mut self, now_us: u64, frames_ok: [u32; 2]) {
        self.started = true;
        self.last_us = now_us;
        self.seen = frames_ok;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_from_both_sides_or_period() {
        let mut p = Pacer::new(1000);
        assert!(p.due(0, [0, 0]));
        p.ticked(0, [0, 0]);
        assert!(!p.due(10, [0, 0]));
        assert!(!p.due(10, [1, 0]));
        assert!(p.due(10, [1, 1]));
        p.ticked(10, [1, 1]);
        assert!(!p.due(1009, [2, 1]));
        assert!(p.due(1010, [2, 1]));
    }

    #[test]
    fn period_zero_waits_for_frames() {
        let mut p = Pacer::new(0);
        p.ticked(0, [0, 0]);
        assert!(!p.due(u64::MAX, [5, 0]));
        assert!(p.due(1, [5, 1]));
    }
}
