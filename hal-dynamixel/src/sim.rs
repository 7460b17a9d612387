//! An in-memory half-duplex wire: [`SimPort`] owns a [`DeviceBus`] and a
//! shared simulated clock, so `Bus<SimPort, SimClock>` runs synchronously in
//! one thread. Writes reach the devices at once; their replies become
//! readable after the wire time (10 bits per byte) plus Return Delay Time.
//! No heap: the clock is a `Cell<u64>` the caller owns, passed as
//! `&Cell<u64>`. Any [`TimeSource`] works: with `std`, `Rc<Cell<u64>>` or
//! `Arc<AtomicU64>` let a port and its clock be stored without lifetimes.

use core::cell::Cell;
use core::convert::Infallible;
use core::marker::PhantomData;

use crate::clock::{wire_time_us, Clock};
use crate::device::DeviceBus;

/// Receive buffer of the simulated port.
pub const SIM_RX: usize = 4096;
const CHUNKS: usize = 512;

/// Shared simulated time in microseconds.
pub trait TimeSource: Clone {
    /// Current time.
    fn get(&self) -> u64;
    /// Set the time.
    fn set(&self, t: u64);
}

impl TimeSource for &Cell<u64> {
    fn get(&self) -> u64 {
        Cell::get(self)
    }
    fn set(&self, t: u64) {
        Cell::set(self, t)
    }
}

#[cfg(target_has_atomic = "64")]
impl TimeSource for &core::sync::atomic::AtomicU64 {
    fn get(&self) -> u64 {
        self.load(core::sync::atomic::Ordering::Relaxed)
    }
    fn set(&self, t: u64) {
        self.store(t, core::sync::atomic::Ordering::Relaxed)
    }
}

#[cfg(feature = "std")]
impl TimeSource for std::rc::Rc<Cell<u64>> {
    fn get(&self) -> u64 {
        Cell::get(self)
    }
    fn set(&self, t: u64) {
        Cell::set(self, t)
    }
}

#[cfg(feature = "std")]
impl TimeSource for std::sync::Arc<std::sync::atomic::AtomicU64> {
    fn get(&self) -> u64 {
        self.load(std::sync::atomic::Ordering::Relaxed)
    }
    fn set(&self, t: u64) {
        self.store(t, std::sync::atomic::Ordering::Relaxed)
    }
}

/// Simulated clock reading shared time (by default a `&Cell<u64>`).
#[derive(Debug, Clone, Copy)]
pub struct SimClock<'a, S: TimeSource = &'a Cell<u64>> {
    now: S,
    _a: PhantomData<&'a ()>,
}

impl<'a, S: TimeSource> SimClock<'a, S> {
    /// A clock over `now`.
    pub fn new(now: S) -> Self {
        SimClock {
            now,
            _a: PhantomData,
        }
    }

    /// Advance by `us`.
    pub fn advance(&self, us: u64) {
        self.now.set(self.now.get() + us);
    }
}

impl<S: TimeSource> Clock for SimClock<'_, S> {
    fn now_us(&self) -> u64 {
        self.now.get()
    }
}

/// A simulated half-duplex UART with `N` devices on it.
#[derive(Debug)]
pub struct SimPort<'a, const N: usize, S: TimeSource = &'a Cell<u64>> {
    devices: DeviceBus<N>,
    now: S,
    _a: PhantomData<&'a ()>,
    baud: u32,
    rx: heapless::Deque<u8, SIM_RX>,
    // (time the chunk is complete on the wire, bytes in it)
    chunks: heapless::Deque<(u64, usize), CHUNKS>,
    line_free_at: u64,
    corrupt: Option<usize>,
    echo: bool,
    idle_step_us: u64,
    bytes_to_devices: u64,
    bytes_from_devices: u64,
}

impl<'a, const N: usize, S: TimeSource> SimPort<'a, N, S> {
    /// A port at `baud` over `devices`, with time in `now` (microseconds).
    pub fn new(devices: DeviceBus<N>, now: S, baud: u32) -> Self {
        SimPort {
            devices,
            now,
            _a: PhantomData,
            baud,
            rx: heapless::Deque::new(),
            chunks: heapless::Deque::new(),
            line_free_at: 0,
            corrupt: None,
            echo: false,
            idle_step_us: 50,
            bytes_to_devices: 0,
            bytes_from_devices: 0,
        }
    }

    /// A clock sharing this port's time.
    pub fn clock(&self) -> SimClock<'a, S> {
        SimClock::new(self.now.clone())
    }

    /// Current simulated time.
    pub fn now_us(&self) -> u64 {
        self.now.get()
    }

    /// The devices.
    pub fn devices(&self) -> &DeviceBus<N> {
        &self.devices
    }

    /// The devices, mutable (simulation side).
    pub fn devices_mut(&mut self) -> &mut DeviceBus<N> {
        &mut self.devices
    }

    /// Line baud rate.
    pub fn baud(&self) -> u32 {
        self.baud
    }

    /// Change the line baud rate.
    pub fn set_baud(&mut self, baud: u32) {
        self.baud = baud;
    }

    /// Flip bits of byte `index` of the next reply chunk (clamped to its
    /// length), once. `None` cancels.
    pub fn corrupt_next_reply(&mut self, index: Option<usize>) {
        self.corrupt = index;
    }

    /// Make a device silent (unplugged) or bring it back.
    pub fn set_silent(&mut self, id: u8, silent: bool) -> bool {
        self.devices.set_silent(id, silent)
    }

    /// Echo written bytes back to the reader, like an adapter without
    /// echo cancellation.
    pub fn set_echo(&mut self, echo: bool) {
        self.echo = echo;
    }

    /// How far a read with nothing due advances time.
    pub fn set_idle_step_us(&mut self, us: u64) {
        self.idle_step_us = us.max(1);
    }

    /// Bytes written to / read from the devices so far.
    pub fn traffic(&self) -> (u64, u64) {
        (self.bytes_to_devices, self.bytes_from_devices)
    }

    /// Bytes waiting to be read (due or not).
    pub fn pending(&self) -> usize {
        self.rx.len()
    }

    fn schedule(&mut self, bytes: &[u8], delay_us: u32) {
        let start = self.now.get().max(self.line_free_at) + u64::from(delay_us);
        let done = start + wire_time_us(bytes.len(), self.baud);
        self.line_free_at = done;
        let mut n = 0;
        let corrupt = self
            .corrupt
            .take()
            .map(|i| i.min(bytes.len().saturating_sub(1)));
        for (i, &b) in bytes.iter().enumerate() {
            let b = if corrupt == Some(i) { b ^ 0x5A } else { b };
            if self.rx.push_back(b).is_ok() {
                n += 1;
            }
        }
        self.bytes_from_devices += n as u64;
        if self.chunks.push_back((done, n)).is_err() {
            // Too many chunks: merge into the last one.
            if let Some(last) = self.chunks.back_mut() {
                last.0 = last.0.max(done);
                last.1 += n;
            }
        }
    }
}

impl<const N: usize, S: TimeSource> embedded_io::ErrorType for SimPort<'_, N, S> {
    type Error = Infallible;
}

impl<const N: usize, S: TimeSource> embedded_io::Write for SimPort<'_, N, S> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        // Our own transmission occupies the line first.
        let start = self.now.get().max(self.line_free_at);
        let end = start + wire_time_us(buf.len(), self.baud);
        self.now.set(end);
        self.line_free_at = end;
        self.bytes_to_devices += buf.len() as u64;
        if self.echo {
            for &b in buf {
                let _ = self.rx.push_back(b);
            }
            let _ = self.chunks.push_back((end, buf.len()));
        }
        let mut replies: heapless::Vec<(usize, usize, u32), 256> = heapless::Vec::new();
        let mut store = [0u8; SIM_RX];
        let mut used = 0;
        self.devices.receive(buf, &mut |r| {
            if let Some(d) = store.get_mut(used..used + r.bytes.len()) {
                d.copy_from_slice(r.bytes);
                if replies.push((used, r.bytes.len(), r.delay_us)).is_ok() {
                    used += r.bytes.len();
                }
            }
        });
        for &(off, len, delay) in &replies {
            self.schedule(&store[off..off + len], delay);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

impl<const N: usize, S: TimeSource> embedded_io::Read for SimPort<'_, N, S> {
    /// Returns `Ok(0)` when nothing is due yet, after advancing time a
    /// little; the Bus treats that as "no data yet".
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        let now = self.now.get();
        match self.chunks.front().copied() {
            None => {
                self.now.set(now + self.idle_step_us);
                Ok(0)
            }
            Some((due, _)) if due > now => {
                self.now.set(now + self.idle_step_us.min(due - now));
                Ok(0)
            }
            Some((_, count)) => {
                let n = count.min(buf.len());
                for slot in buf.iter_mut().take(n) {
                    *slot = self.rx.pop_front().unwrap_or(0);
                }
                if n == count {
                    self.chunks.pop_front();
                } else if let Some(front) = self.chunks.front_mut() {
                    front.1 -= n;
                }
                Ok(n)
            }
        }
    }
}
