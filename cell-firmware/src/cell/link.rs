//! What a cell remembers of one neighbour: the frames heard, newest first.

use super::UNPLACED_STEP;
use crate::model::Morphogens;
use crate::wire::Frame;

/// Frames remembered per side (distinct steps, newest first).
const HISTORY: usize = 3;

/// One side's link, as the cell knows it.
#[derive(Clone, Debug)]
pub(super) struct Link {
    history: [Option<(u32, Morphogens)>; HISTORY],
    /// Last frame received, in arrival order (unplaced frames excluded).
    pub(super) last: Option<Frame>,
    /// The last frame said the peer rebooted and is not yet placed.
    pub(super) peer_joining: bool,
    /// Ticks since the last good frame.
    pub(super) silent: u32,
    /// The step heard from this side at the previous tick.
    pub(super) heard_last_tick: Option<u32>,
}

impl Link {
    pub(super) fn new() -> Self {
        Link {
            history: [None; HISTORY],
            last: None,
            peer_joining: false,
            silent: 0,
            heard_last_tick: None,
        }
    }

    pub(super) fn forget(&mut self) {
        *self = Link::new();
    }

    pub(super) fn on_frame(&mut self, f: Frame) {
        self.silent = 0;
        self.peer_joining = f.step == UNPLACED_STEP && f.flags.just_rebooted;
        if self.peer_joining {
            return;
        }
        self.last = Some(f);
        if let Some(slot) = self
            .history
            .iter_mut()
            .find(|h| matches!(h, Some((s, _)) if *s == f.step))
        {
            *slot = Some((f.step, f.state));
            return;
        }
        // Element moves: `rotate_right` would call memmove.
        for k in (1..HISTORY).rev() {
            self.history[k] = self.history[k - 1];
        }
        self.history[0] = Some((f.step, f.state));
    }

    pub(super) fn state_at(&self, step: u32) -> Option<Morphogens> {
        self.history
            .iter()
            .flatten()
            .find(|(s, _)| *s == step)
            .map(|(_, m)| *m)
    }

    pub(super) fn timed_out(&self, timeout: u32) -> bool {
        self.silent > timeout
    }
}
