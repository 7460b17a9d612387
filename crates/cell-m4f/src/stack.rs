//! Stack high-water mark: cortex-m-rt's `paint-stack` fills the stack with
//! a pattern at reset; the used part is what no longer holds it.
#![allow(unsafe_code)]

use core::ptr::{addr_of, read_volatile};

/// The pattern `paint-stack` writes.
const PAINT: u32 = 0xCCCC_CCCC;

extern "C" {
    /// Lowest address of the stack (end of static RAM), from link.x.
    static _stack_end: u32;
    /// Initial stack pointer (top of RAM), from link.x.
    static _stack_start: u32;
}

/// Bytes of stack used so far (deepest point reached).
pub fn used_bytes() -> usize {
    let bottom = addr_of!(_stack_end) as usize;
    let top = addr_of!(_stack_start) as usize;
    let mut p = bottom;
    while p < top {
        // SAFETY: `p` is word-aligned (link.x asserts `_stack_end % 4 == 0`)
        // and lies in the stack region [_stack_end, _stack_start), which is
        // RAM; reading stack words, live or not, is a plain memory read.
        if unsafe { read_volatile(p as *const u32) } != PAINT {
            break;
        }
        p += 4;
    }
    top - p
}
