//! A minimal monotonic clock for reply deadlines.

/// Monotonic microseconds. Wrapping is not handled: u64 lasts 584k years.
pub trait Clock {
    /// Microseconds since an arbitrary start.
    fn now_us(&self) -> u64;
}

impl<C: Clock + ?Sized> Clock for &C {
    fn now_us(&self) -> u64 {
        (**self).now_us()
    }
}

/// Wire time of `bytes` at `baud` with 10 bits per byte (8N1), rounded up.
pub const fn wire_time_us(bytes: usize, baud: u32) -> u64 {
    if baud == 0 {
        return 0;
    }
    (bytes as u64 * 10 * 1_000_000).div_ceil(baud as u64)
}

/// The host clock (`std` only).
#[cfg(feature = "std")]
#[derive(Debug, Clone, Copy)]
pub struct StdClock {
    start: std::time::Instant,
}

#[cfg(feature = "std")]
impl Default for StdClock {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(feature = "std")]
impl StdClock {
    /// A clock starting now.
    pub fn new() -> Self {
        StdClock {
            start: std::time::Instant::now(),
        }
    }
}

#[cfg(feature = "std")]
impl Clock for StdClock {
    fn now_us(&self) -> u64 {
        self.start.elapsed().as_micros() as u64
    }
}
