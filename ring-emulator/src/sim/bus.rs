//! How a ring's servos sit on Dynamixel buses.
//!
//! A Dynamixel Protocol 2.0 bus addresses IDs 0..=252 (253 is reserved, 254
//! is broadcast), so one bus holds at most 253 servos. A larger ring spreads
//! its servos over several buses, as the lab robot splits its 36 servos over
//! two adapters: cell i sits on bus `i / per_bus` with ID `i % per_bus`
//! (`loopy run --cells-per-bus`, fidelity and QEMU cells). Each bus is its
//! own packet stream: every servo keeps its own line time at the servo
//! baud, and [`crate::sim::Ring::bus_traffic`] counts each bus's bytes.
//!
//! `loopy drive` and `loopy serve-bus` take the same layout with
//! `--cells-per-bus K`: one port (an adapter, a pseudo-terminal) per bus,
//! up to [`MAX_HARDWARE_BUSES`], bus b's IDs `0..K` being cells `b K ..`.
//! Without it they take one ID space of at most `DYNAMIXEL_IDS` cells, cell
//! i the servo with ID i, which may be wired over several adapters: `drive`
//! takes a `--port` per adapter and finds each ID on whichever port answers
//! it (an ID on two ports is refused), and `serve-bus --split` serves IDs
//! `0..ceil(N/2)` on its first PTY and the rest on the second.

use std::ops::Range;

use cell_firmware::params::DYNAMIXEL_IDS;
use cell_firmware::Bound;

/// The bound of `--cells-per-bus`: 1 to the `DYNAMIXEL_IDS` of a bus.
pub const CELLS_PER_BUS: Bound<i128> = Bound::whole(1, DYNAMIXEL_IDS as i128);

/// Most buses `serve-bus` and `drive` open: each is a pseudo-terminal or a
/// USB adapter, and a thread.
pub const MAX_HARDWARE_BUSES: usize = 16;

/// Most servos of a hardware ring: [`MAX_HARDWARE_BUSES`] full buses.
pub const HARDWARE_CELLS_MAX: u32 = MAX_HARDWARE_BUSES as u32 * DYNAMIXEL_IDS;

/// Why the cells do not fit on buses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "--cells-per-bus must be {CELLS_PER_BUS}, got {0} (a Dynamixel bus has the servo IDs 0..252)"
)]
pub struct CellsPerBusError(pub u64);

/// Cells spread over buses of at most `per_bus` servos each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BusLayout {
    cells: usize,
    per_bus: usize,
}

impl BusLayout {
    /// `cells` over buses of `per_bus` servos (the last bus may hold fewer);
    /// `per_bus` must be in [`CELLS_PER_BUS`]. The one check of how many
    /// servos a bus may hold.
    pub fn new(cells: usize, per_bus: u16) -> Result<BusLayout, CellsPerBusError> {
        if !CELLS_PER_BUS.contains(i128::from(per_bus)) {
            return Err(CellsPerBusError(u64::from(per_bus)));
        }
        Ok(BusLayout {
            cells,
            per_bus: usize::from(per_bus),
        })
    }

    /// Number of buses.
    pub fn buses(&self) -> usize {
        self.cells.div_ceil(self.per_bus)
    }

    /// Servos per bus (the last bus may hold fewer).
    pub fn per_bus(&self) -> usize {
        self.per_bus
    }

    /// Cell `i`'s bus and its servo ID on it.
    pub fn place(&self, cell: usize) -> (usize, u8) {
        // per_bus <= 253, so the remainder fits an ID.
        (cell / self.per_bus, (cell % self.per_bus) as u8)
    }

    /// The cells on `bus`, in ring order.
    pub fn cells_on(&self, bus: usize) -> Range<usize> {
        let start = (bus * self.per_bus).min(self.cells);
        start..(start + self.per_bus).min(self.cells)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_fill_buses_in_ring_order_with_ids_from_zero() {
        let l = BusLayout::new(36, 18).unwrap();
        assert_eq!(l.buses(), 2);
        assert_eq!(l.place(0), (0, 0));
        assert_eq!(l.place(17), (0, 17));
        assert_eq!(l.place(18), (1, 0));
        assert_eq!(l.place(35), (1, 17));
        assert_eq!(l.cells_on(1), 18..36);
        let l = BusLayout::new(506, 253).unwrap();
        assert_eq!((l.buses(), l.place(505)), (2, (1, 252)));
        let l = BusLayout::new(13, 6).unwrap();
        assert_eq!((l.buses(), l.cells_on(2)), (3, 12..13));
        assert_eq!(BusLayout::new(36, 253).unwrap().buses(), 1);
    }

    #[test]
    fn a_bus_holds_1_to_253_servos() {
        for bad in [0, 254, 300] {
            let e = BusLayout::new(36, bad).unwrap_err().to_string();
            assert!(e.contains("a whole number from 1 to 253"), "{e}");
            assert!(e.contains("Dynamixel") && e.contains("0..252"), "{e}");
        }
        assert!(BusLayout::new(36, 1).is_ok());
    }
}
