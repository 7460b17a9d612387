//! Simulated serial lines between neighbouring cells. (A cell's servo bus
//! is hal-dynamixel's `SimPort`, in [`super::servo`].)
//!
//! A [`Uart`] is one direction of a serial line. It carries exactly the bytes
//! it is given, each arriving at the far end after its wire time (10 bits per
//! byte: start, 8 data, stop) plus a fixed latency. A byte cannot start before
//! the previous one finished, so a sender that outpaces the baud rate builds a
//! queue, as on a real UART, and a full receive FIFO loses bytes.
//!
//! Faults are seeded and reproducible: independent bit flips, byte drops, and
//! a cut between two instants (every byte sent while the line is cut is lost).
//! Flips and drops are drawn as geometric gaps between events, which gives
//! the same independent per-bit and per-byte statistics with one random
//! number per fault; bytes lost to a cut do not advance them.
//!
//! Time is in integer nanoseconds of robot time so that long runs do not
//! drift.

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Nanoseconds of robot time.
pub(crate) type Nanos = u64;

/// Bits on the wire per byte: start bit, 8 data bits, stop bit.
pub(crate) const BITS_PER_BYTE: u64 = 10;

/// Largest burst kept as one record; longer writes are split. One tick's
/// frames fit, so a receiver gets them in one piece.
const BURST_CAPACITY: usize =
    cell_firmware::cell::MAX_FRAMES_PER_TICK * cell_firmware::MAX_WIRE_LEN;

/// How one direction of a serial line behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineConfig {
    /// Baud rate in bits per second.
    pub baud: u32,
    /// Fixed delay added to every byte, in nanoseconds (transceivers, cable).
    pub latency_ns: Nanos,
    /// Probability that any one bit arrives flipped.
    pub bit_flip_rate: f64,
    /// Probability that any one byte is lost.
    pub drop_rate: f64,
    /// The line is cut (everything sent is lost) for `t0 <= t < t1`.
    pub cut: Option<(Nanos, Nanos)>,
    /// Bytes the receiver buffers before it loses new ones.
    pub rx_capacity: usize,
}

impl LineConfig {
    /// A clean line at `baud` with no latency and no faults.
    pub fn clean(baud: u32) -> Self {
        LineConfig {
            baud,
            latency_ns: 0,
            bit_flip_rate: 0.0,
            drop_rate: 0.0,
            cut: None,
            rx_capacity: 4096,
        }
    }

    /// Checks that the numbers describe a real line.
    pub(crate) fn validate(&self) -> Result<(), LinkError> {
        if self.baud == 0 {
            return Err(LinkError::ZeroBaud);
        }
        for (name, rate) in [
            ("bit-flip rate", self.bit_flip_rate),
            ("drop rate", self.drop_rate),
        ] {
            if !(0.0..=1.0).contains(&rate) {
                return Err(LinkError::BadRate { name, rate });
            }
        }
        if let Some((t0, t1)) = self.cut {
            if t1 < t0 {
                return Err(LinkError::BadCut { t0, t1 });
            }
        }
        if self.rx_capacity == 0 {
            return Err(LinkError::ZeroCapacity);
        }
        Ok(())
    }

    /// Wire time of one byte, in nanoseconds (rounded up).
    pub(crate) fn byte_time_ns(&self) -> Nanos {
        (BITS_PER_BYTE * 1_000_000_000).div_ceil(u64::from(self.baud.max(1)))
    }

    fn is_cut(&self, t: Nanos) -> bool {
        self.cut.is_some_and(|(t0, t1)| t0 <= t && t < t1)
    }
}

/// A line configuration that cannot be simulated.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// The baud rate is zero.
    #[error("the baud rate must be positive")]
    ZeroBaud,
    /// A probability outside 0..=1.
    #[error("the {name} must be a probability in 0..=1, got {rate}")]
    BadRate {
        /// Which rate.
        name: &'static str,
        /// The rejected value.
        rate: f64,
    },
    /// A cut that ends before it starts.
    #[error("a link cut must end after it starts (t0 = {t0} ns, t1 = {t1} ns)")]
    BadCut {
        /// Start of the cut, ns.
        t0: Nanos,
        /// End of the cut, ns.
        t1: Nanos,
    },
    /// A receive buffer of zero bytes.
    #[error("the receive buffer must hold at least one byte")]
    ZeroCapacity,
}

/// What a line did to the bytes it was given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LineStats {
    /// Bytes handed to the line.
    pub bytes_sent: u64,
    /// Bytes that reached the receiver.
    pub bytes_delivered: u64,
    /// Bits flipped by noise.
    pub bits_flipped: u64,
    /// Bytes lost to noise.
    pub bytes_dropped: u64,
    /// Bytes lost because the line was cut.
    pub bytes_cut: u64,
    /// Bytes lost because the receive buffer was full.
    pub bytes_overrun: u64,
}

impl LineStats {
    /// Every byte that did not arrive, whatever the cause.
    pub(crate) fn bytes_lost(&self) -> u64 {
        self.bytes_dropped + self.bytes_cut + self.bytes_overrun
    }

    /// Adds another line's counters to these.
    pub(crate) fn add(&mut self, other: &LineStats) {
        self.bytes_sent += other.bytes_sent;
        self.bytes_delivered += other.bytes_delivered;
        self.bits_flipped += other.bits_flipped;
        self.bytes_dropped += other.bytes_dropped;
        self.bytes_cut += other.bytes_cut;
        self.bytes_overrun += other.bytes_overrun;
    }
}

/// Bytes in flight whose arrival times are evenly spaced.
#[derive(Clone, Debug)]
struct Burst {
    /// Arrival time of `bytes[0]` at the receiver.
    first_arrival: Nanos,
    bytes: [u8; BURST_CAPACITY],
    len: usize,
    /// Bytes of this burst already handed to the receiver.
    delivered: usize,
}

impl Burst {
    fn empty(first_arrival: Nanos) -> Self {
        Burst {
            first_arrival,
            bytes: [0; BURST_CAPACITY],
            len: 0,
            delivered: 0,
        }
    }
}

/// One direction of a simulated serial line.
#[derive(Clone, Debug)]
pub struct Uart {
    config: LineConfig,
    byte_ns: Nanos,
    /// When the transmitter finishes the last queued byte.
    line_free_at: Nanos,
    in_flight: VecDeque<Burst>,
    queued: usize,
    rng: fastrand::Rng,
    /// Clean bits before the next flipped one (faults are drawn as
    /// geometric gaps, not one coin per bit).
    bits_to_flip: u64,
    /// Bytes through before the next dropped one.
    bytes_to_drop: u64,
    stats: LineStats,
}

impl Uart {
    /// A line with the given behaviour; `seed` makes its faults reproducible.
    pub fn new(config: LineConfig, seed: u64) -> Result<Self, LinkError> {
        config.validate()?;
        let mut uart = Uart {
            byte_ns: config.byte_time_ns(),
            config,
            line_free_at: 0,
            in_flight: VecDeque::new(),
            queued: 0,
            rng: fastrand::Rng::with_seed(seed),
            bits_to_flip: 0,
            bytes_to_drop: 0,
            stats: LineStats::default(),
        };
        uart.draw_fault_gaps();
        Ok(uart)
    }

    fn draw_fault_gaps(&mut self) {
        self.bits_to_flip = self.gap(self.config.bit_flip_rate);
        self.bytes_to_drop = self.gap(self.config.drop_rate);
    }

    /// Trials before the next event of probability `p`: geometric, so that a
    /// faulty line draws one number per fault instead of one per bit.
    fn gap(&mut self, p: f64) -> u64 {
        if p <= 0.0 {
            return u64::MAX;
        }
        // 1 - U is in (0, 1], so the logarithm is finite; p = 1 gives 0.
        let u = 1.0 - self.rng.f64();
        (u.ln() / (-p).ln_1p()).floor() as u64
    }

    /// The line's configuration.
    pub fn config(&self) -> &LineConfig {
        &self.config
    }

    /// Changes the fault settings (rates and cut) from now on.
    pub(crate) fn set_faults(
        &mut self,
        bit_flip_rate: f64,
        drop_rate: f64,
        cut: Option<(Nanos, Nanos)>,
    ) -> Result<(), LinkError> {
        let next = LineConfig {
            bit_flip_rate,
            drop_rate,
            cut,
            ..self.config
        };
        next.validate()?;
        self.config = next;
        self.draw_fault_gaps();
        Ok(())
    }

    /// Counters since the line was made.
    pub fn stats(&self) -> LineStats {
        self.stats
    }

    /// When the transmitter will have sent everything queued so far.
    pub fn idle_at(&self) -> Nanos {
        self.line_free_at
    }

    /// Bytes queued or in flight, not yet delivered.
    pub fn pending(&self) -> usize {
        self.queued
    }

    /// Hands `bytes` to the transmitter at time `now`.
    pub(crate) fn send(&mut self, now: Nanos, bytes: &[u8]) {
        let mut start = self.line_free_at.max(now);
        for chunk in bytes.chunks(BURST_CAPACITY) {
            self.send_chunk(start, chunk);
            start += self.byte_ns * chunk.len() as u64;
        }
        self.line_free_at = start;
    }

    fn send_chunk(&mut self, start: Nanos, chunk: &[u8]) {
        self.stats.bytes_sent += chunk.len() as u64;
        let end = start + self.byte_ns * chunk.len() as u64;
        let cut_overlaps = self
            .config
            .cut
            .is_some_and(|(t0, t1)| t0 < end && start < t1);
        let bits = 8 * chunk.len() as u64;
        if self.bytes_to_drop >= chunk.len() as u64 && self.bits_to_flip >= bits && !cut_overlaps {
            // No fault falls in this chunk: copied once, straight into the
            // queue (a burst built on the stack and moved costs a
            // store-forwarding stall).
            self.bytes_to_drop = self.bytes_to_drop.saturating_sub(chunk.len() as u64);
            self.bits_to_flip = self.bits_to_flip.saturating_sub(bits);
            let len = self.admit(chunk.len());
            if len > 0 {
                self.in_flight
                    .push_back(Burst::empty(start + self.byte_ns + self.config.latency_ns));
                if let Some(b) = self.in_flight.back_mut() {
                    b.bytes[..len].copy_from_slice(&chunk[..len]);
                    b.len = len;
                }
            }
            return;
        }
        let mut burst: Option<Burst> = None;
        for (i, &byte) in chunk.iter().enumerate() {
            let tx_start = start + self.byte_ns * i as u64;
            let arrival = tx_start + self.byte_ns + self.config.latency_ns;
            let lost = if self.config.is_cut(tx_start) {
                self.stats.bytes_cut += 1;
                true
            } else if self.bytes_to_drop == 0 {
                self.stats.bytes_dropped += 1;
                self.bytes_to_drop = self.gap(self.config.drop_rate);
                true
            } else {
                self.bytes_to_drop = self.bytes_to_drop.saturating_sub(1);
                false
            };
            if lost {
                // A lost byte still used its wire time: close the burst so the
                // bytes after it keep their true arrival times.
                if let Some(b) = burst.take() {
                    self.push_burst(b);
                }
                continue;
            }
            let byte = self.corrupt(byte);
            let b = burst.get_or_insert(Burst::empty(arrival));
            b.bytes[b.len] = byte;
            b.len += 1;
        }
        if let Some(b) = burst {
            self.push_burst(b);
        }
    }

    /// Flips the bits of `byte` that the flip process hits.
    fn corrupt(&mut self, mut byte: u8) -> u8 {
        let mut bit = 0;
        while self.bits_to_flip < 8 - bit {
            bit += self.bits_to_flip;
            byte ^= 1 << bit;
            self.stats.bits_flipped += 1;
            bit += 1;
            self.bits_to_flip = self.gap(self.config.bit_flip_rate);
        }
        self.bits_to_flip = self.bits_to_flip.saturating_sub(8 - bit);
        byte
    }

    fn push_burst(&mut self, mut burst: Burst) {
        burst.len = self.admit(burst.len);
        if burst.len > 0 {
            self.in_flight.push_back(burst);
        }
    }

    /// How many of `len` new bytes the receive buffer takes; counts the
    /// rest as overrun and the taken ones as queued.
    fn admit(&mut self, len: usize) -> usize {
        let room = self.config.rx_capacity.saturating_sub(self.queued);
        let taken = len.min(room);
        self.stats.bytes_overrun += (len - taken) as u64;
        self.queued += taken;
        taken
    }

    /// Hands every byte that has arrived by `now` to `sink`, in order, in as
    /// few slices as possible.
    pub fn deliver(&mut self, now: Nanos, mut sink: impl FnMut(&[u8])) {
        while let Some(front) = self.in_flight.front_mut() {
            if front.first_arrival > now {
                break;
            }
            let arrived = ((now - front.first_arrival) / self.byte_ns + 1) as usize;
            let upto = arrived.min(front.len);
            if upto > front.delivered {
                sink(&front.bytes[front.delivered..upto]);
                let n = upto - front.delivered;
                self.stats.bytes_delivered += n as u64;
                self.queued -= n;
                front.delivered = upto;
            }
            if front.delivered == front.len {
                self.in_flight.pop_front();
            } else {
                break;
            }
        }
    }

    /// Drops everything in flight (the far end lost power).
    pub fn flush(&mut self) {
        self.in_flight.clear();
        self.queued = 0;
    }
}

/// Error counters of the neighbour links, summed over the ring. All are
/// event counts (dimensionless), zero in a clean `fast` run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkErrors {
    /// Frames rejected for a wrong CRC that parity could not repair.
    pub crc: u64,
    /// Runs of bytes that formed no frame (a corrupted sync, a dropped
    /// byte, garbage).
    pub framing: u64,
    /// Frames with a valid CRC but values outside the state band (or
    /// non-finite), or of another format version.
    pub bad_values: u64,
    /// Bytes lost on the wire (injected drops and discarded garbage).
    pub dropped_bytes: u64,
    /// Cell-ticks spent with a neighbour mirrored after its timeout.
    pub timeouts: u64,
    /// Frames whose corrupted bytes the Reed-Solomon parity repaired (they
    /// arrived; counted so that every corrupted frame shows). Schema 3.
    #[serde(default)]
    pub corrected: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collect(uart: &mut Uart, now: Nanos) -> Vec<u8> {
        let mut out = Vec::new();
        uart.deliver(now, |b| out.extend_from_slice(b));
        out
    }

    #[test]
    fn bytes_arrive_after_their_wire_time() {
        let mut u = Uart::new(LineConfig::clean(1_000_000), 1).unwrap();
        assert_eq!(u.config().byte_time_ns(), 10_000);
        u.send(0, &[1, 2, 3]);
        assert!(collect(&mut u, 9_999).is_empty());
        assert_eq!(collect(&mut u, 10_000), vec![1]);
        assert_eq!(collect(&mut u, 29_999), vec![2]);
        assert_eq!(collect(&mut u, 30_000), vec![3]);
        assert_eq!(u.pending(), 0);
        assert_eq!(u.stats().bytes_delivered, 3);
    }

    #[test]
    fn a_fast_sender_queues_behind_the_baud_rate() {
        let mut u = Uart::new(LineConfig::clean(1_000_000), 1).unwrap();
        u.send(0, &[0; 10]);
        u.send(0, &[7; 10]);
        assert_eq!(u.idle_at(), 200_000);
        assert_eq!(collect(&mut u, 100_000).len(), 10);
        let rest = collect(&mut u, 200_000);
        assert_eq!(rest, vec![7; 10]);
    }

    #[test]
    fn latency_delays_every_byte() {
        let cfg = LineConfig {
            latency_ns: 5_000,
            ..LineConfig::clean(1_000_000)
        };
        let mut u = Uart::new(cfg, 1).unwrap();
        u.send(0, &[9]);
        assert!(collect(&mut u, 14_999).is_empty());
        assert_eq!(collect(&mut u, 15_000), vec![9]);
    }

    #[test]
    fn long_writes_are_split_but_kept_in_order() {
        let mut u = Uart::new(LineConfig::clean(4_000_000), 1).unwrap();
        let data: Vec<u8> = (0..=255).collect();
        u.send(0, &data);
        assert_eq!(collect(&mut u, u64::MAX / 2), data);
    }

    #[test]
    fn a_cut_loses_what_is_sent_during_it_only() {
        let cfg = LineConfig {
            cut: Some((100_000, 200_000)),
            ..LineConfig::clean(1_000_000)
        };
        let mut u = Uart::new(cfg, 1).unwrap();
        u.send(0, &[1]);
        u.send(150_000, &[2]);
        u.send(250_000, &[3]);
        assert_eq!(collect(&mut u, 1_000_000), vec![1, 3]);
        assert_eq!(u.stats().bytes_cut, 1);
    }

    #[test]
    fn faults_are_seeded_and_counted() {
        let cfg = LineConfig {
            bit_flip_rate: 0.01,
            drop_rate: 0.01,
            rx_capacity: 1 << 20,
            ..LineConfig::clean(1_000_000)
        };
        let data = vec![0u8; 10_000];
        let run = |seed| {
            let mut u = Uart::new(cfg, seed).unwrap();
            u.send(0, &data);
            (collect(&mut u, u64::MAX / 2), u.stats())
        };
        let (a, sa) = run(7);
        let (b, sb) = run(7);
        assert_eq!(a, b);
        assert_eq!(sa, sb);
        assert!(sa.bytes_dropped > 50 && sa.bytes_dropped < 200, "{sa:?}");
        assert!(sa.bits_flipped > 500 && sa.bits_flipped < 1100, "{sa:?}");
        assert_eq!(a.len() as u64, 10_000 - sa.bytes_dropped);
        let ones: u32 = a.iter().map(|b| b.count_ones()).sum();
        assert_eq!(u64::from(ones), sa.bits_flipped);
    }

    #[test]
    fn fault_gaps_give_the_configured_rates_at_any_rate() {
        for (p, seed) in [(1.0, 1), (0.5, 2), (0.05, 3)] {
            let cfg = LineConfig {
                bit_flip_rate: p,
                drop_rate: p / 10.0,
                rx_capacity: 1 << 20,
                ..LineConfig::clean(1_000_000)
            };
            let mut u = Uart::new(cfg, seed).unwrap();
            u.send(0, &vec![0u8; 20_000]);
            let got = collect(&mut u, u64::MAX / 2);
            let s = u.stats();
            let kept = got.len() as f64;
            // Within five standard deviations of the binomial means.
            let bits = 8.0 * kept;
            let sd = (bits * p * (1.0 - p)).sqrt();
            assert!(
                (s.bits_flipped as f64 - bits * p).abs() <= 5.0 * sd + 1.0,
                "{p}: {s:?}"
            );
            let q = p / 10.0;
            let sd = (20_000.0 * q * (1.0 - q)).sqrt();
            assert!(
                (s.bytes_dropped as f64 - 20_000.0 * q).abs() <= 5.0 * sd + 1.0,
                "{p}: {s:?}"
            );
            // Every bit position is hit about equally often.
            for bit in 0..8 {
                let n = got.iter().filter(|b| *b >> bit & 1 == 1).count() as f64;
                let sd = (kept * p * (1.0 - p)).sqrt();
                assert!(
                    (n - kept * p).abs() <= 5.0 * sd + 1.0,
                    "{p}, bit {bit}: {n}"
                );
            }
        }
    }

    #[test]
    fn a_dropped_byte_keeps_the_timing_of_the_rest() {
        let cfg = LineConfig {
            drop_rate: 1.0,
            ..LineConfig::clean(1_000_000)
        };
        let mut u = Uart::new(cfg, 3).unwrap();
        u.send(0, &[1, 2]);
        u.set_faults(0.0, 0.0, None).unwrap();
        u.send(0, &[3]);
        // Byte 3 waits for the two lost bytes' wire time.
        assert!(collect(&mut u, 29_999).is_empty());
        assert_eq!(collect(&mut u, 30_000), vec![3]);
    }

    #[test]
    fn a_full_receiver_overruns() {
        let cfg = LineConfig {
            rx_capacity: 4,
            ..LineConfig::clean(1_000_000)
        };
        let mut u = Uart::new(cfg, 1).unwrap();
        u.send(0, &[1, 2, 3, 4, 5, 6]);
        assert_eq!(u.stats().bytes_overrun, 2);
        assert_eq!(collect(&mut u, 1_000_000), vec![1, 2, 3, 4]);
    }

    #[test]
    fn bad_configs_explain_themselves() {
        let bad = LineConfig {
            drop_rate: 1.5,
            ..LineConfig::clean(1_000_000)
        };
        let e = Uart::new(bad, 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the drop rate must be a probability in 0..=1, got 1.5"
        );
        assert_eq!(
            Uart::new(LineConfig::clean(0), 0).unwrap_err(),
            LinkError::ZeroBaud
        );
    }
}
