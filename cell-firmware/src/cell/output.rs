//! What one tick yields: the bytes for each link, the joint's goal and the
//! neighbours' status.

use super::MAX_FRAMES_PER_TICK;
use crate::angle::AngleCommand;
use crate::wire::{Frame, MAX_WIRE_LEN};

/// Bytes to send on one link this tick (up to [`MAX_FRAMES_PER_TICK`]
/// frames).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WireBuf {
    buf: [u8; MAX_FRAMES_PER_TICK * MAX_WIRE_LEN],
    len: usize,
}

impl WireBuf {
    pub(super) const fn new() -> Self {
        WireBuf {
            buf: [0; MAX_FRAMES_PER_TICK * MAX_WIRE_LEN],
            len: 0,
        }
    }

    /// Frames held.
    pub fn frames(&self) -> usize {
        self.len / MAX_WIRE_LEN
    }

    pub(super) fn push(&mut self, frame: &Frame) {
        self.push_encoded(&frame.to_wire());
    }

    pub(super) fn push_encoded(&mut self, wire: &[u8; MAX_WIRE_LEN]) {
        if let Some(dst) = self.buf.get_mut(self.len..self.len + MAX_WIRE_LEN) {
            dst.copy_from_slice(wire);
            self.len += MAX_WIRE_LEN;
        }
    }

    /// The bytes, ready for the UART.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// Number of bytes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there is nothing to send.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// What a cell knows of one neighbour at a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NeighbourStatus {
    /// Heard within the timeout.
    Live,
    /// Silent past the timeout: mirrored (its state taken as the cell's own).
    Mirrored,
}

/// The result of one tick.
#[derive(Clone, Copy, Debug)]
pub struct TickOutput {
    /// Bytes for the left UART.
    pub to_left: WireBuf,
    /// Bytes for the right UART.
    pub to_right: WireBuf,
    /// True when the cell advanced one step this tick.
    pub advanced: bool,
    /// The step number after this tick.
    pub step: u32,
    /// The joint goal for the current state.
    pub command: AngleCommand,
    /// Left neighbour status.
    pub left: NeighbourStatus,
    /// Right neighbour status.
    pub right: NeighbourStatus,
}
