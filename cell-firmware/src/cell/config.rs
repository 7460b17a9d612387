//! A cell's configuration and its initial state.

use super::SyncMode;
use crate::angle::JointLimits;
use crate::model::{rest_state, Morphogens};
use crate::params::Params;
use crate::rng::SplitMix64;
use crate::wire::MAX_WIRE_LEN;

/// Configuration of one cell.
#[derive(Clone, Copy, Debug)]
pub struct CellConfig {
    /// The cell's position in the ring (mixed into the noise seed).
    pub id: u32,
    /// Model parameters.
    pub params: Params,
    /// Lockstep or free-running.
    pub mode: SyncMode,
    /// Ticks without a frame from a side after which that side is mirrored.
    pub neighbour_timeout_ticks: u32,
    /// Ring-wide noise seed.
    pub seed: u64,
    /// Amplitude of the uniform initial noise on q_act and q_inh.
    pub noise: f32,
    /// Joint limits of the angle command.
    pub limits: JointLimits,
    /// Frames each neighbour link carries in one tick ([`frames_per_tick`]);
    /// from 2 on, the current frame is sent twice.
    pub link_frames_per_tick: u8,
}

/// Neighbour links run at 1 Mbaud unless the board says otherwise.
pub const DEFAULT_NEIGHBOUR_BAUD: u32 = 1_000_000;

/// Most frames a cell sends one way in one tick: the current frame and a
/// copy of it, or a catch-up frame and the current one.
pub const MAX_FRAMES_PER_TICK: usize = 2;

/// How many whole frames a link at `baud` (10 bits per byte) carries in one
/// tick of `dt` robot seconds (one morphogen time unit per second), at
/// least 1 and at most [`MAX_FRAMES_PER_TICK`]. 1 Mbaud and 1 ms: 2, that
/// is 72 of the 100 bytes a tick holds (a catch-up frame takes the copy's
/// place).
pub fn frames_per_tick(baud: u32, dt: f32) -> u8 {
    let bytes_per_tick = f64::from(baud) / 10.0 * f64::from(dt);
    let frames = bytes_per_tick / MAX_WIRE_LEN as f64;
    // `as` saturates, and NaN gives 0.
    (frames as u8).clamp(1, MAX_FRAMES_PER_TICK as u8)
}

/// Default amplitude of the initial noise.
pub const DEFAULT_NOISE: f32 = 0.01;
/// Default neighbour timeout in ticks.
pub const DEFAULT_TIMEOUT_TICKS: u32 = 50;

impl CellConfig {
    /// Lockstep, a 50-tick timeout, seed 0, noise 0.01, default joint limits.
    pub fn new(id: u32, params: Params) -> Self {
        CellConfig {
            id,
            params,
            mode: SyncMode::Lockstep,
            neighbour_timeout_ticks: DEFAULT_TIMEOUT_TICKS,
            seed: 0,
            noise: DEFAULT_NOISE,
            limits: JointLimits::default(),
            link_frames_per_tick: frames_per_tick(DEFAULT_NEIGHBOUR_BAUD, params.dt),
        }
    }

    /// The initial state of this cell: rest plus seeded noise on q_act and
    /// q_inh, q_pas = 2 pi / N.
    pub fn initial_state(&self) -> Morphogens {
        let mut r = rest_state(&self.params);
        let mut g = SplitMix64::for_cell(self.seed, self.id);
        r.act += self.noise * g.next_signed_unit();
        r.inh += self.noise * g.next_signed_unit();
        r
    }
}
