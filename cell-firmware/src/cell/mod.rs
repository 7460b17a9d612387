//! The per-tick state machine of one cell.
//!
//! The caller feeds the bytes that arrived on each neighbour UART
//! ([`Cell::receive`]) and calls [`Cell::tick`] at its control rate; each tick
//! yields the bytes to send each way and the joint's goal.
//!
//! # Lockstep (default)
//!
//! A cell advances from step t to t+1 only once it holds both neighbours'
//! step-t states, so a ring of cells computes exactly what a centralized
//! loop of [`step`] computes. A neighbour is then at most one step ahead or
//! behind. Each tick the cell sends its current state both ways, so a lost
//! frame is replaced a tick later. It keeps its previous state too: when a
//! neighbour was last heard one step behind, the cell first sends that
//! neighbour its previous-step frame, which the neighbour needs to catch up.
//!
//! A neighbour silent for more than `neighbour_timeout_ticks` ticks is taken
//! as a zero-flux mirror (its state is the cell's own), so a dead neighbour
//! never deadlocks the ring. A neighbour that keeps talking but never sends
//! the step this cell needs cannot hold it either: after the same number of
//! ticks without a step, the cell advances with each missing side mirrored.
//!
//! # Noisy links and bad values
//!
//! Each frame carries Reed-Solomon parity ([`crate::wire`]), so a frame with
//! up to six corrupted bytes still arrives in its tick. When the link has
//! room (`link_frames_per_tick` of at least 2), the current frame goes out
//! twice, so a frame lost whole (a dropped byte, a corrupted sync) is still
//! replaced within the tick. Copies change nothing the cell computes.
//!
//! A frame whose values lie outside the state band ([`Band`]) is refused
//! and counted under `bad_values`. A cell whose own state leaves the band,
//! or turns non-finite, reboots itself and rejoins as after a power cycle.
//!
//! A neighbour heard more than one step ahead (after a cut link heals, or
//! when this cell rebooted) cannot be caught up with: the cell adopts that
//! step number, keeping its state, and can answer older requests with the
//! state it held when it jumped. A rebooted cell (step 0, fresh initial
//! state, `just_rebooted` set) first waits until it has heard both sides (or
//! a side timed out), then adopts a step within one of both neighbours, so
//! neither of them stalls. While it waits it sends its state with step
//! [`UNPLACED_STEP`] and `just_rebooted`, so that two adjacent rebooted
//! cells do not wait on each other.
//!
//! # Free-running
//!
//! The cell advances every tick with the latest state heard from each side,
//! held until the timeout, then mirrored.

mod config;
mod link;
mod output;
#[cfg(test)]
mod tests;

pub use config::{
    frames_per_tick, CellConfig, DEFAULT_NEIGHBOUR_BAUD, DEFAULT_NOISE, DEFAULT_TIMEOUT_TICKS,
    MAX_FRAMES_PER_TICK,
};
pub use output::{NeighbourStatus, TickOutput, WireBuf};

use crate::angle::{command, joint_angle};
use crate::band::Band;
use crate::light::{self, ReadingError};
use crate::model::{step, Morphogens};
use crate::params::{ParamError, Params};
use crate::wire::{Flags, Frame, FrameDecoder, WireStats};
use link::Link;

/// How a cell paces its steps, named `"lockstep"` or `"free-running"`
/// (strum's).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum SyncMode {
    /// Advance only with both neighbours' states of the same step.
    #[strum(message = "A cell steps when it holds both neighbours' previous step.")]
    Lockstep,
    /// Advance every tick with the latest neighbour states.
    #[strum(message = "A cell steps every tick with the latest it heard.")]
    FreeRunning,
}

/// A neighbour link: left is cell m-1, right is cell m+1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Towards cell m-1.
    Left,
    /// Towards cell m+1.
    Right,
}

impl Side {
    fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

/// The step a rebooted cell sends (with `just_rebooted`) before it knows
/// its step: it tells the neighbours it is alive and waiting to be placed.
pub const UNPLACED_STEP: u32 = u32::MAX;

/// One Loopy cell.
#[derive(Clone, Debug)]
pub struct Cell {
    config: CellConfig,
    cur: Morphogens,
    prev: Morphogens,
    step: u32,
    torque_on: bool,
    just_rebooted: bool,
    /// Rebooted and not yet placed: waiting to hear both sides.
    joining: bool,
    /// The step and state at the last jump: requests for any step up to it
    /// are answered with that state.
    jump: Option<(u32, Morphogens)>,
    links: [Link; 2],
    /// Kept apart from `links` so that a decoder can feed its link.
    decoders: [FrameDecoder; 2],
    band: Band,
    /// Ticks since the last step (lockstep, placed).
    stalled: u32,
    /// The light reading the next step takes ([`Cell::set_light`]).
    light: f32,
    stats: CellStats,
}

/// What a cell did to stay healthy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CellStats {
    /// Frames refused per side (left, right) for values outside the band.
    pub band_rejects: [u32; 2],
    /// Reboots because the cell's own state left the band (or new
    /// parameters gave a band that refuses it).
    pub self_resets: u32,
    /// Steps taken with a live but unhelpful side mirrored, after
    /// `neighbour_timeout_ticks` ticks without a step.
    pub forced_steps: u32,
}

impl Cell {
    /// A cell at step 0 in its initial state, torque on.
    pub fn new(config: CellConfig) -> Result<Cell, ParamError> {
        config.params.validate()?;
        let s = config.initial_state();
        Ok(Cell {
            config,
            cur: s,
            prev: s,
            step: 0,
            torque_on: true,
            just_rebooted: false,
            joining: false,
            jump: None,
            links: [Link::new(), Link::new()],
            decoders: [FrameDecoder::new(), FrameDecoder::new()],
            band: Band::of(&config.params),
            stalled: 0,
            light: 0.0,
            stats: CellStats::default(),
        })
    }

    /// Feeds the bytes that arrived on one side's UART, in any chunking.
    /// Frames with values outside the band are refused and counted.
    pub fn receive(&mut self, side: Side, bytes: &[u8]) {
        let i = side.index();
        let (band, link, rejects) = (
            self.band,
            &mut self.links[i],
            &mut self.stats.band_rejects[i],
        );
        self.decoders[i].feed(bytes, |f| {
            if band.contains(&f.state) {
                link.on_frame(f);
            } else {
                *rejects = rejects.wrapping_add(1);
            }
        });
    }

    /// One control tick: maybe advance, then produce frames and the goal.
    pub fn tick(&mut self) -> TickOutput {
        let timeout = self.config.neighbour_timeout_ticks;
        let live = [
            !self.links[0].timed_out(timeout),
            !self.links[1].timed_out(timeout),
        ];
        let heard: [Option<u32>; 2] = core::array::from_fn(|i| {
            if live[i] && !self.links[i].peer_joining {
                self.links[i].last.map(|f| f.step)
            } else {
                None
            }
        });
        let [hl, hr] = heard;
        let mut advanced = false;
        match self.config.mode {
            SyncMode::Lockstep => {
                if self.joining {
                    // Place the cell once each side is heard, is itself
                    // waiting to be placed, or is given up on.
                    let ready = |i: usize, h: Option<u32>| {
                        h.is_some() || self.links[i].peer_joining || !live[i]
                    };
                    if ready(0, hl) && ready(1, hr) {
                        self.joining = false;
                        if let Some(to) = Self::choose_step(hl, hr) {
                            self.jump_to(to);
                        }
                    }
                } else if hl.max(hr).is_some_and(|h| h > self.step.saturating_add(1)) {
                    if let Some(to) = Self::choose_step(hl, hr) {
                        self.jump_to(to);
                    }
                }
                if !self.joining {
                    let t = self.step;
                    // Past the timeout without a step, a side that talks
                    // but does not help is mirrored like a silent one.
                    let forced = self.stalled > timeout;
                    let side = |i: usize| match (live[i], self.links[i].state_at(t)) {
                        (true, Some(s)) => Some(s),
                        (true, None) if !forced => None,
                        _ => Some(self.cur),
                    };
                    if let (Some(l), Some(r)) = (side(0), side(1)) {
                        if forced {
                            self.stats.forced_steps = self.stats.forced_steps.wrapping_add(1);
                        }
                        self.advance(l, r);
                        advanced = true;
                    }
                    self.stalled = if advanced {
                        0
                    } else {
                        self.stalled.saturating_add(1)
                    };
                }
            }
            SyncMode::FreeRunning => {
                self.joining = false;
                let side = |i: usize| match self.links[i].last {
                    Some(f) if live[i] => f.state,
                    _ => self.cur,
                };
                let (l, r) = (side(0), side(1));
                self.advance(l, r);
                advanced = true;
            }
        }
        if advanced && !self.band.contains(&self.cur) {
            // A state outside the band never heals by itself: start over.
            self.stats.self_resets = self.stats.self_resets.wrapping_add(1);
            self.reboot();
        }
        let mut out = [WireBuf::new(), WireBuf::new()];
        if self.joining {
            // The same frame on both sides: encode it once.
            out[0].push(&self.frame(UNPLACED_STEP, self.cur));
            out[1] = out[0];
        } else {
            let cur_frame = self.frame(self.step, self.cur).to_wire();
            for (i, buf) in out.iter_mut().enumerate() {
                if self.config.mode == SyncMode::Lockstep {
                    // A neighbour one step behind that moved on by exactly one
                    // since the last tick is normal: our frame is in flight.
                    // One that stalled, jumped or just came back may be
                    // missing a frame of ours.
                    let stalled = heard[i].filter(|h| {
                        *h < self.step && self.links[i].heard_last_tick != Some(h.wrapping_sub(1))
                    });
                    if let Some(h) = stalled {
                        if let Some(state) = self.state_at(h) {
                            buf.push(&self.frame(h, state));
                        }
                    }
                }
                buf.push_encoded(&cur_frame);
                // A copy, where the link has room for it this tick.
                if buf.frames() < usize::from(self.config.link_frames_per_tick) {
                    buf.push_encoded(&cur_frame);
                }
            }
        }
        for (link, h) in self.links.iter_mut().zip(heard) {
            link.silent = link.silent.saturating_add(1);
            link.heard_last_tick = h;
        }
        let [to_left, to_right] = out;
        let status = |l: bool| {
            if l {
                NeighbourStatus::Live
            } else {
                NeighbourStatus::Mirrored
            }
        };
        TickOutput {
            to_left,
            to_right,
            advanced,
            step: self.step,
            command: command(joint_angle(self.cur), &self.config.limits),
            left: status(live[0]),
            right: status(live[1]),
        }
    }

    /// A step within one of both heard neighbours where possible, else the
    /// newest heard.
    fn choose_step(l: Option<u32>, r: Option<u32>) -> Option<u32> {
        match (l, r) {
            (Some(a), Some(b)) => {
                let (lo, hi) = (a.min(b), a.max(b));
                Some(if hi - lo == 2 { lo + 1 } else { hi })
            }
            (a, b) => a.or(b),
        }
    }

    fn jump_to(&mut self, to: u32) {
        self.step = to;
        self.prev = self.cur;
        self.jump = Some((to, self.cur));
    }

    fn advance(&mut self, left: Morphogens, right: Morphogens) {
        let next = step(self.cur, left, right, self.light, &self.config.params);
        self.prev = self.cur;
        self.cur = next;
        self.step = self.step.wrapping_add(1);
        self.just_rebooted = false;
        if let Some((j, _)) = self.jump {
            if self.step > j.saturating_add(1) {
                self.jump = None;
            }
        }
    }

    /// This cell's state at step `q`, if it still has it.
    fn state_at(&self, q: u32) -> Option<Morphogens> {
        if q == self.step {
            Some(self.cur)
        } else if q.wrapping_add(1) == self.step {
            Some(self.prev)
        } else {
            match self.jump {
                Some((j, s)) if q <= j => Some(s),
                _ => None,
            }
        }
    }

    fn frame(&self, step: u32, state: Morphogens) -> Frame {
        Frame {
            step,
            state,
            flags: Flags {
                torque_on: self.torque_on,
                just_rebooted: self.just_rebooted,
            },
        }
    }

    /// The current morphogens.
    pub fn state(&self) -> Morphogens {
        self.cur
    }

    /// The current step number.
    pub fn step_number(&self) -> u32 {
        self.step
    }

    /// The configuration.
    pub fn config(&self) -> &CellConfig {
        &self.config
    }

    /// Replaces the parameters (a live step change in an experiment). The
    /// state is kept, unless the new band refuses a state the cell holds
    /// (its current, previous or jump state): then it reboots, as when its
    /// state leaves the band. Invalid parameters are rejected and nothing
    /// changes.
    pub fn set_params(&mut self, p: Params) -> Result<(), ParamError> {
        p.validate()?;
        self.config.params = p;
        self.band = Band::of(&p);
        // Kept, such a state would go out in frames the neighbours refuse
        // until the next step; a stalled cell takes no step for a while.
        let held = [Some(self.cur), Some(self.prev), self.jump.map(|(_, s)| s)];
        if held.iter().flatten().any(|s| !self.band.contains(s)) {
            self.stats.self_resets = self.stats.self_resets.wrapping_add(1);
            self.reboot();
        }
        Ok(())
    }

    /// The light reading the cell's next steps take, from its own sensor
    /// (a board's [`crate::light::LightSensor`], the host's emulated one),
    /// checked against [`crate::light::READING`]; a reading outside it is
    /// refused and the cell keeps its last one. A cell starts dark (0) and
    /// keeps its reading over a reboot: the light is the world's.
    pub fn set_light(&mut self, reading: f32) -> Result<(), ReadingError> {
        self.light = light::check(reading)?;
        Ok(())
    }

    /// The light reading the next step takes.
    pub fn light(&self) -> f32 {
        self.light
    }

    /// Sets the actuator's torque state, reported in the frame flags.
    pub fn set_torque(&mut self, on: bool) {
        self.torque_on = on;
    }

    /// The torque state last set.
    pub fn torque_on(&self) -> bool {
        self.torque_on
    }

    /// True from a reboot until the cell's first step after it.
    pub fn just_rebooted(&self) -> bool {
        self.just_rebooted
    }

    /// Loses all state, as a power cycle: step 0, fresh initial state,
    /// partial frames and neighbour history dropped, `just_rebooted` set. In
    /// lockstep the cell then waits to hear its neighbours and adopts their
    /// step. The torque state is the experiment's and is kept.
    pub fn reboot(&mut self) {
        let s = self.config.initial_state();
        self.cur = s;
        self.prev = s;
        self.step = 0;
        self.jump = None;
        self.just_rebooted = true;
        self.joining = self.config.mode == SyncMode::Lockstep;
        self.stalled = 0;
        for link in &mut self.links {
            link.forget();
        }
        for decoder in &mut self.decoders {
            decoder.reset();
        }
    }

    /// Decoder counters of one side, with the frames refused for values
    /// outside the band counted under `bad_values`.
    pub fn link_stats(&self, side: Side) -> WireStats {
        let mut s = self.decoders[side.index()].stats();
        s.bad_values = s
            .bad_values
            .wrapping_add(self.stats.band_rejects[side.index()]);
        s
    }

    /// What the cell did to stay healthy.
    pub fn stats(&self) -> CellStats {
        self.stats
    }

    /// The band the cell's state and its neighbours' values must stay in.
    pub fn band(&self) -> Band {
        self.band
    }

    /// The last frame heard from one side, if any since the last reboot.
    pub fn last_heard(&self, side: Side) -> Option<Frame> {
        self.links[side.index()].last
    }
}
