//! The chemistry's parameters, one entry each: the one place to edit to add
//! one. Everything else by name (the struct, [`Params::KEYS`],
//! [`Params::LIMITS`], `get`/`set`, the messages, the `paper` preset, the
//! emulator's `--param` and summaries) is derived from these entries.

use super::declare::parameters;
use super::Limit;
use crate::bound::Bound;

/// Fewest cells: three make the smallest closed ring.
pub const CELLS_MIN: u32 = 3;
/// Most cells in a ring: 2^24 - 1. Every whole number up to 2^24 is exact
/// in `f32` (`get`/`set` carry N as an `f32`, and `2 pi / N` is formed
/// from it), and any larger value rounds to 2^24 or more, outside the
/// bound. A Dynamixel bus holds far fewer ([`DYNAMIXEL_IDS`]); a ring
/// without a bus (fast mode) is bounded by this and by memory.
pub const CELLS_MAX: u32 = (1 << 24) - 1;
/// Servo IDs on one Dynamixel bus: IDs run 0..=252 (253 is reserved, 254
/// is broadcast), so a bus drives at most 253 cells.
pub const DYNAMIXEL_IDS: u32 = 253;
/// Largest stimulation. At rest every joint turns by
/// `2 pi / N + alpha^(1/3)` rad; `alpha <= 1` keeps that inside the cells'
/// default +-2 rad joint limits for every ring of 7 or more cells
/// (2 pi / 7 = 0.90 rad) and leaves 0.83 rad for the lobes at N = 36.
/// Far above it every joint sits at its limit and no lobe can show.
pub const ALPHA_MAX: f32 = 1.0;
/// Largest transport speed |v|, cells of spacing `s` per time unit: 50
/// times the paper's largest (2). Inside it the explicit-Euler transport
/// bound `dt <= gamma s / v^2` is the tighter one (|v| <= 31 for the
/// calibrated 3-lobe preset).
pub const V_MAX: f32 = 100.0;
/// Smallest time step, s. Below it an `f32` state of order 1 (spacing
/// 1.2e-7) no longer moves for rates of order 0.1, and no cell's UART
/// carries a 24-byte frame per tick (240 us at 1 Mbaud).
pub const DT_MIN: f32 = 1e-6;

parameters! {
    /// The parameters of equations Qad, Qid, Qpd and time_update, plus the
    /// ring size. Rates are positive except gamma_pas, which may be 0.
    pub struct Params {
        /// Activator diffusion rate.
        gamma_act: f32 {
            unit: "1/s",
            bound: Bound::<f32>::POSITIVE,
            paper: 1.0,
            why: "activator diffusion; without it nothing damps the activator's transport and the fastest mode is the grid's own",
        },
        /// Inhibitor diffusion rate.
        gamma_inh: f32 {
            unit: "1/s",
            bound: Bound::<f32>::POSITIVE,
            paper: 100.0,
            why: "inhibitor diffusion, the lateral inhibition that makes lobes",
        },
        /// Passive morphogen diffusion rate (not stated in the paper; default 1.0).
        gamma_pas: f32 {
            unit: "1/s",
            bound: Bound::closed(0.0, f32::INFINITY),
            paper: 1.0,
            why: "passive diffusion; at 0 q_pas is only carried, which a uniform q_pas does not notice",
        },
        /// Stimulation rate.
        alpha: f32 {
            unit: "1/s",
            bound: Bound::closed(0.0, ALPHA_MAX),
            paper: 0.001,
            why: "stimulation; at rest every joint turns by 2 pi/N + alpha^(1/3) rad, which alpha <= 1 keeps inside the +-2 rad joint limits for 7 or more cells",
        },
        /// Inhibition rate.
        beta: f32 {
            unit: "1/s",
            bound: Bound::<f32>::POSITIVE,
            paper: 225.0,
            why: "inhibition rate; at 0 the inhibitor stops following the activator",
        },
        /// Active transport rate (wave speed), cells of spacing `s` per time unit.
        v: f32 {
            unit: "cells/s",
            bound: Bound::closed(-V_MAX, V_MAX),
            paper: 1.0,
            why: "transport, cells of spacing s per time unit; 50 times the paper's largest",
        },
        /// Morphogen grid spacing (the paper's cell size `s`, default 1).
        s: f32 {
            unit: "1",
            bound: Bound::<f32>::POSITIVE,
            paper: 1.0,
            why: "grid spacing",
        },
        /// Time step of the explicit Euler update.
        dt: f32 {
            unit: "s",
            bound: Bound::closed(DT_MIN, f32::INFINITY),
            paper: 5e-4,
            why: "time step in s; below 1 us an f32 state hardly moves, and the explicit-Euler bound caps it from above",
        },
        /// Number of cells in the ring.
        cells: u32 {
            unit: "cells",
            bound: Bound::whole(CELLS_MIN as f32, CELLS_MAX as f32),
            paper: 36,
            why: "3 cells make the smallest closed ring, and below 2^24 every N is exact in f32; a Dynamixel bus holds at most 253 of them",
        },
    }
}

/// The bound of `cells`, also the command line's `--cells`.
pub const CELLS_LIMIT: Limit = match Params::limit("cells") {
    Some(limit) => *limit,
    None => panic!("cells is a parameter"),
};
