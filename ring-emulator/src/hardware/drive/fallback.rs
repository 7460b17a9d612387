//! When to stop using FAST_SYNC_READ and when to go back to it, as a small
//! state machine apart from the port, so that it can be tested without one.
//!
//! Servos with firmware older than v45 never answer FAST_SYNC_READ. A host
//! that stalls, or a cable pulled for a while, looks the same for a few
//! cycles. So the fallback needs evidence: after 3 fast reads in a row with
//! no answer at all (and every 50 after), one servo is asked with a
//! SYNC_READ; only if it answers and a fast read right after still gets
//! nothing does the port fall back. After a fallback a fast read is tried
//! every 200 cycles, and if every servo answers it, the port goes back.

use super::config::ReadMode;

/// What the port should do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Next {
    /// Nothing more this cycle.
    Done,
    /// Read one servo with SYNC_READ, then report with
    /// [`ReadFallback::after_sync_probe`].
    ProbeSyncOne,
    /// Read every servo with SYNC_READ (at bring-up), then report with
    /// [`ReadFallback::after_sync_probe`].
    ProbeSyncAll,
    /// Read every servo with FAST_SYNC_READ (the values are not used), then
    /// report with [`ReadFallback::after_fast_probe`].
    ProbeFast,
}

/// What a probe decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Switch {
    /// The port stays as it is.
    Stay,
    /// The port now reads with SYNC_READ.
    FellBack,
    /// The port reads with FAST_SYNC_READ again.
    BackToFast,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Probing {
    Nothing,
    /// A sync read answered: does a fast read still get nothing?
    ConfirmFallback,
    /// After a fallback: does every servo answer a fast read now?
    BackToFast,
}

/// The read mode of one port and the evidence for switching it.
#[derive(Clone, Copy, Debug)]
pub struct ReadFallback {
    auto: bool,
    fast: bool,
    silent_fast_reads: u32,
    sync_cycles: u64,
    probing: Probing,
}

impl ReadFallback {
    /// Silent fast reads in a row before the first sync probe.
    pub(crate) const FIRST_PROBE: u32 = 3;
    /// Silent fast reads between later sync probes.
    pub(crate) const PROBE_EVERY: u32 = 50;
    /// Sync cycles between tries of a fast read after a fallback.
    pub(crate) const RETRY_FAST_EVERY: u64 = 200;

    /// The policy of `mode` (only `Auto` ever switches).
    pub fn new(mode: ReadMode) -> Self {
        ReadFallback {
            auto: mode == ReadMode::Auto,
            fast: mode != ReadMode::Sync,
            silent_fast_reads: 0,
            sync_cycles: 0,
            probing: Probing::Nothing,
        }
    }

    /// Whether reads are FAST_SYNC_READ now.
    pub fn fast(&self) -> bool {
        self.fast
    }

    /// At bring-up, `answered` of `n` servos replied to the first read.
    pub(crate) fn after_first_read(&mut self, answered: usize) -> Next {
        if self.auto && self.fast && answered == 0 {
            Next::ProbeSyncAll
        } else {
            Next::Done
        }
    }

    /// A cycle's read got `answered` of `n` replies.
    pub(crate) fn after_read(&mut self, answered: usize, n: usize) -> Next {
        if !self.auto || n == 0 {
            return Next::Done;
        }
        if !self.fast {
            self.sync_cycles += 1;
            if self.sync_cycles.is_multiple_of(Self::RETRY_FAST_EVERY) {
                self.probing = Probing::BackToFast;
                return Next::ProbeFast;
            }
            return Next::Done;
        }
        self.silent_fast_reads = if answered == 0 {
            self.silent_fast_reads + 1
        } else {
            0
        };
        let s = self.silent_fast_reads;
        if s == Self::FIRST_PROBE
            || (s > Self::FIRST_PROBE && s % Self::PROBE_EVERY == Self::FIRST_PROBE)
        {
            Next::ProbeSyncOne
        } else {
            Next::Done
        }
    }

    /// The sync probe was answered (by at least one servo) or not.
    pub fn after_sync_probe(&mut self, answered: bool) -> Next {
        if answered {
            self.probing = Probing::ConfirmFallback;
            Next::ProbeFast
        } else {
            Next::Done
        }
    }

    /// The fast probe got `answered` of `n` replies.
    pub fn after_fast_probe(&mut self, answered: usize, n: usize) -> Switch {
        let probing = std::mem::replace(&mut self.probing, Probing::Nothing);
        match probing {
            Probing::ConfirmFallback if answered == 0 => {
                self.fast = false;
                Switch::FellBack
            }
            Probing::ConfirmFallback => {
                self.silent_fast_reads = 0;
                Switch::Stay
            }
            Probing::BackToFast if answered == n => {
                self.fast = true;
                self.silent_fast_reads = 0;
                Switch::BackToFast
            }
            Probing::BackToFast | Probing::Nothing => Switch::Stay,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `silent` fast reads in a row that got nothing.
    fn silent_reads(f: &mut ReadFallback, silent: u32) -> Vec<Next> {
        (0..silent).map(|_| f.after_read(0, 36)).collect()
    }

    #[test]
    fn old_firmware_is_found_after_three_silent_fast_reads_and_a_confirmation() {
        let mut f = ReadFallback::new(ReadMode::Auto);
        let n = silent_reads(&mut f, 3);
        assert_eq!(n, vec![Next::Done, Next::Done, Next::ProbeSyncOne]);
        assert_eq!(f.after_sync_probe(true), Next::ProbeFast);
        assert_eq!(f.after_fast_probe(0, 36), Switch::FellBack);
        assert!(!f.fast());
    }

    #[test]
    fn a_stalled_host_or_a_pulled_cable_does_not_fall_back() {
        let mut f = ReadFallback::new(ReadMode::Auto);
        silent_reads(&mut f, 3);
        // Nobody answers the sync probe either: the line is dead, not old.
        assert_eq!(f.after_sync_probe(false), Next::Done);
        assert!(f.fast());
        // The next probes come every 50 silent reads.
        let n = silent_reads(&mut f, 50);
        assert_eq!(n.iter().filter(|x| **x == Next::ProbeSyncOne).count(), 1);
        assert_eq!(n[49], Next::ProbeSyncOne);
        // A sync answer but the fast read answers too: a stall, stay fast.
        assert_eq!(f.after_sync_probe(true), Next::ProbeFast);
        assert_eq!(f.after_fast_probe(36, 36), Switch::Stay);
        assert!(f.fast());
        // An answered read resets the count.
        assert_eq!(f.after_read(36, 36), Next::Done);
        assert_eq!(silent_reads(&mut f, 2), vec![Next::Done, Next::Done]);
    }

    #[test]
    fn after_a_fallback_a_fast_read_is_tried_every_200_cycles() {
        let mut f = ReadFallback::new(ReadMode::Auto);
        silent_reads(&mut f, 3);
        f.after_sync_probe(true);
        f.after_fast_probe(0, 36);
        for _ in 0..199 {
            assert_eq!(f.after_read(36, 36), Next::Done);
        }
        assert_eq!(f.after_read(36, 36), Next::ProbeFast);
        // Only some answer: stay on sync reads.
        assert_eq!(f.after_fast_probe(35, 36), Switch::Stay);
        assert!(!f.fast());
        for _ in 0..199 {
            assert_eq!(f.after_read(36, 36), Next::Done);
        }
        assert_eq!(f.after_read(36, 36), Next::ProbeFast);
        assert_eq!(f.after_fast_probe(36, 36), Switch::BackToFast);
        assert!(f.fast());
    }

    #[test]
    fn fixed_modes_never_switch_and_bring_up_probes_at_once() {
        for mode in [ReadMode::Fast, ReadMode::Sync] {
            let mut f = ReadFallback::new(mode);
            assert!(silent_reads(&mut f, 500).iter().all(|n| *n == Next::Done));
            assert_eq!(f.after_first_read(0), Next::Done);
            assert_eq!(f.fast(), mode == ReadMode::Fast);
        }
        let mut f = ReadFallback::new(ReadMode::Auto);
        assert_eq!(f.after_first_read(5), Next::Done);
        assert_eq!(f.after_first_read(0), Next::ProbeSyncAll);
        assert_eq!(f.after_sync_probe(true), Next::ProbeFast);
        assert_eq!(f.after_fast_probe(0, 36), Switch::FellBack);
    }
}
