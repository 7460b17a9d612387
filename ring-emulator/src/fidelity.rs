//! The fidelity engine: every cell a `cell_firmware::Cell` with its two
//! incoming UARTs and its servo, optionally split over two threads.
//!
//! Each UART direction is stored with the cell that receives it, so a cell
//! reads only what it owns. A cell's outgoing bytes go straight into its
//! neighbour's incoming UART when that neighbour is in the same half of the
//! ring; across the two half boundaries they are deferred and handed over
//! after both halves finished the tick, stamped with the tick's time. Bytes
//! sent at time t cannot arrive before t plus one byte time, so deferring them
//! to the end of the tick changes nothing: one thread and two threads give
//! bit-identical rings (a test checks it).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

use cell_firmware::{
    Cell, FrameDecoder, Morphogens, NeighbourStatus, ParamError, Params, Side, WireStats,
};

use crate::link::{LineConfig, LinkError, Nanos, Uart};
use crate::qemu::{QemuCell, QemuError};
use crate::servo::VirtualServo;

/// What computes a cell: the cell firmware on the host, or the same firmware
/// on an emulated Cortex-M4F in QEMU.
#[derive(Debug)]
pub enum Brain {
    /// `cell_firmware::Cell` in this process.
    Host(Box<Cell>),
    /// The `crates/cell-m4f` image in a QEMU process.
    Qemu(Box<QemuBrain>),
}

/// A QEMU cell and what the host knows of it: only what it sent.
#[derive(Debug)]
pub struct QemuBrain {
    cell: QemuCell,
    booted: bool,
    /// Decodes the cell's own frames, to read its step and state.
    own: FrameDecoder,
    last: Option<(u32, Morphogens)>,
    inbox: (Vec<u8>, Vec<u8>),
}

impl QemuBrain {
    /// Wraps a started QEMU cell.
    pub fn new(cell: QemuCell) -> Self {
        QemuBrain {
            cell,
            booted: false,
            own: FrameDecoder::new(),
            last: None,
            inbox: (Vec::new(), Vec::new()),
        }
    }
}

/// One cell with what it owns: the bytes coming to it, and its servo.
#[derive(Debug)]
pub struct Node {
    /// The cell.
    pub brain: Brain,
    /// Its virtual servo.
    pub servo: VirtualServo,
    /// Bytes from cell i-1 to this cell.
    pub from_left: Uart,
    /// Bytes from cell i+1 to this cell.
    pub from_right: Uart,
}

impl Node {
    /// The cell's morphogens (a QEMU cell: as its last frame said).
    pub fn state(&self) -> Morphogens {
        match &self.brain {
            Brain::Host(c) => c.state(),
            Brain::Qemu(q) => q.last.map(|(_, m)| m).unwrap_or_default(),
        }
    }

    /// The cell's step number (a QEMU cell: as its last frame said).
    pub fn step_number(&self) -> u32 {
        match &self.brain {
            Brain::Host(c) => c.step_number(),
            Brain::Qemu(q) => q.last.map_or(0, |(s, _)| s),
        }
    }

    /// Reported in the cell's frames; a QEMU cell's servo is switched from
    /// the host side instead (see [`Half::tick`]).
    pub fn set_torque(&mut self, on: bool) {
        if let Brain::Host(c) = &mut self.brain {
            c.set_torque(on);
        }
    }

    /// New parameters; a QEMU cell keeps those it booted with.
    pub fn set_params(&mut self, p: Params) -> Result<(), String> {
        match &mut self.brain {
            Brain::Host(c) => c.set_params(p).map_err(|e: ParamError| e.to_string()),
            Brain::Qemu(_) => Err("a QEMU cell keeps the parameters of its config block".into()),
        }
    }

    /// Power cycle (host cells only).
    pub fn reboot(&mut self) {
        if let Brain::Host(c) = &mut self.brain {
            c.reboot();
        }
    }

    /// Decoder counters of one side (zero for a QEMU cell: they stay on the
    /// board).
    pub fn link_stats(&self, side: Side) -> WireStats {
        match &self.brain {
            Brain::Host(c) => c.link_stats(side),
            Brain::Qemu(_) => WireStats::default(),
        }
    }

    /// True when QEMU runs this cell.
    pub fn is_qemu(&self) -> bool {
        matches!(self.brain, Brain::Qemu(_))
    }
}

#[derive(Clone, Copy, Debug)]
enum Inbox {
    FromLeft,
    FromRight,
}

#[derive(Debug)]
struct Deferred {
    target: usize,
    inbox: Inbox,
    bytes: Vec<u8>,
}

/// A contiguous run of cells `lo..lo + nodes.len()` of a ring of `n`.
#[derive(Debug)]
struct Half {
    lo: usize,
    n: usize,
    nodes: Vec<Node>,
    /// Inputs of the tick.
    now: Nanos,
    torque_on: Vec<bool>,
    /// Sends to cells of the other half, applied after the tick.
    outbox: Vec<Deferred>,
    /// Cell-ticks with a neighbour mirrored.
    timeouts: u64,
    /// The first QEMU failure of the tick.
    error: Option<QemuError>,
}

impl Half {
    fn contains(&self, i: usize) -> bool {
        i >= self.lo && i < self.lo + self.nodes.len()
    }

    fn tick(&mut self) {
        let now = self.now;
        let now_us = now / 1000;
        // QEMU cells get their input first so that they compute while the
        // host cells tick; what they send is collected in the second pass.
        for node in &mut self.nodes {
            let Node {
                brain: Brain::Qemu(q),
                from_left,
                from_right,
                ..
            } = node
            else {
                continue;
            };
            q.inbox.0.clear();
            q.inbox.1.clear();
            from_left.deliver(now, |b| q.inbox.0.extend_from_slice(b));
            from_right.deliver(now, |b| q.inbox.1.extend_from_slice(b));
            if q.booted {
                if let Err(e) = q.cell.send(&q.inbox.0, &q.inbox.1) {
                    self.error.get_or_insert(e);
                }
            }
        }
        for j in 0..self.nodes.len() {
            let i = self.lo + j;
            let torque_on = self.torque_on[j];
            let Node {
                brain,
                servo,
                from_left,
                from_right,
            } = &mut self.nodes[j];
            match brain {
                Brain::Host(cell) => {
                    from_left.deliver(now, |b| cell.receive(Side::Left, b));
                    from_right.deliver(now, |b| cell.receive(Side::Right, b));
                    let out = cell.tick();
                    servo.command(now_us, out.command.ticks, torque_on);
                    self.timeouts += u64::from(out.left != NeighbourStatus::Live)
                        + u64::from(out.right != NeighbourStatus::Live);
                    self.send(
                        (i + self.n - 1) % self.n,
                        Inbox::FromRight,
                        out.to_left.as_bytes(),
                    );
                    self.send((i + 1) % self.n, Inbox::FromLeft, out.to_right.as_bytes());
                }
                Brain::Qemu(q) => {
                    let result = if q.booted {
                        q.cell.collect()
                    } else {
                        q.booted = true;
                        q.cell.first_tick()
                    };
                    let out = match result {
                        Ok(out) => out,
                        Err(e) => {
                            self.error.get_or_insert(e);
                            continue;
                        }
                    };
                    let last = &mut q.last;
                    q.own
                        .feed(&out.to_left, |f| *last = Some((f.step, f.state)));
                    for packet in &out.servo_packets {
                        servo.deliver_packet(packet);
                    }
                    // The firmware drives its own servo; a failure is
                    // injected from the host side of the bus.
                    servo.set_torque(now_us, torque_on);
                    self.send((i + self.n - 1) % self.n, Inbox::FromRight, &out.to_left);
                    self.send((i + 1) % self.n, Inbox::FromLeft, &out.to_right);
                }
            }
        }
    }

    fn send(&mut self, target: usize, inbox: Inbox, bytes: &[u8]) {
        if self.contains(target) {
            let now = self.now;
            self.inbox(target, inbox).send(now, bytes);
        } else {
            self.outbox.push(Deferred {
                target,
                inbox,
                bytes: bytes.to_vec(),
            });
        }
    }

    fn inbox(&mut self, target: usize, inbox: Inbox) -> &mut Uart {
        let node = &mut self.nodes[target - self.lo];
        match inbox {
            Inbox::FromLeft => &mut node.from_left,
            Inbox::FromRight => &mut node.from_right,
        }
    }

    fn deliver_deferred(&mut self, d: Deferred) {
        let now = self.now;
        self.inbox(d.target, d.inbox).send(now, &d.bytes);
    }
}

/// The upper half of the ring, ticked by a second thread.
struct Worker {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
}

struct Shared {
    half: Mutex<Half>,
    /// Ticks requested and finished; the worker runs while `done < go`.
    go: AtomicU64,
    done: AtomicU64,
    stop: AtomicBool,
}

fn lock(m: &Mutex<Half>) -> MutexGuard<'_, Half> {
    // A panic in the worker is a bug that `tick` reports; the data is still
    // there to read.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Spins, then yields, and sleeps only after about a millisecond with
/// nothing to do: ticks follow each other within microseconds, but a ring
/// can also sit idle while its owner writes files.
struct Backoff {
    spins: u32,
    idle_since: Option<std::time::Instant>,
}

impl Backoff {
    fn new() -> Self {
        Backoff {
            spins: 0,
            idle_since: None,
        }
    }

    fn reset(&mut self) {
        self.spins = 0;
        self.idle_since = None;
    }

    fn wait(&mut self) {
        self.spins = self.spins.saturating_add(1);
        if self.spins < 1_000 {
            std::hint::spin_loop();
            return;
        }
        let since = *self.idle_since.get_or_insert_with(std::time::Instant::now);
        if since.elapsed() < Duration::from_millis(1) {
            std::thread::yield_now();
        } else {
            std::thread::park_timeout(Duration::from_micros(200));
        }
    }
}

impl Worker {
    /// Starts the thread; if the OS refuses, hands the half back.
    fn spawn(half: Half) -> Result<Worker, Box<Half>> {
        // The thread starts on an empty half and gets the real one only once
        // it exists, so a refused spawn loses nothing.
        let empty = Half {
            lo: half.lo,
            n: half.n,
            nodes: Vec::new(),
            now: 0,
            torque_on: Vec::new(),
            outbox: Vec::new(),
            timeouts: 0,
            error: None,
        };
        let shared = Arc::new(Shared {
            half: Mutex::new(empty),
            go: AtomicU64::new(0),
            done: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let s = Arc::clone(&shared);
        let spawned = std::thread::Builder::new()
            .name("loopy-ring-half".into())
            .spawn(move || {
                let mut seen = 0;
                let mut backoff = Backoff::new();
                loop {
                    if s.stop.load(Ordering::Acquire) {
                        return;
                    }
                    let go = s.go.load(Ordering::Acquire);
                    if go == seen {
                        backoff.wait();
                        continue;
                    }
                    backoff.reset();
                    lock(&s.half).tick();
                    seen = go;
                    s.done.store(seen, Ordering::Release);
                }
            });
        match spawned {
            Ok(handle) => {
                *lock(&shared.half) = half;
                Ok(Worker {
                    shared,
                    handle: Some(handle),
                })
            }
            Err(_) => Err(Box::new(half)),
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

/// All cells of a fidelity ring.
pub struct Fidelity {
    main: Half,
    worker: Option<Worker>,
    ticks: u64,
}

impl Fidelity {
    /// Wires `cells` and `servos` (cell i drives servo i) into a ring whose
    /// every UART direction behaves as `line`. `threads >= 2` ticks the upper
    /// half of the ring on a second thread.
    pub fn new(
        cells: Vec<Brain>,
        servos: Vec<VirtualServo>,
        line: LineConfig,
        seed: u64,
        threads: usize,
    ) -> Result<Fidelity, LinkError> {
        let n = cells.len();
        let mut nodes = Vec::with_capacity(n);
        for (i, (cell, servo)) in cells.into_iter().zip(servos).enumerate() {
            // Link i-1 -> i and link i+1 -> i, seeded per link and direction.
            let into_i = seed.wrapping_add(((i + n - 1) % n) as u64);
            let from_right = seed.wrapping_add(i as u64) ^ 0x9E37_79B9_7F4A_7C15;
            nodes.push(Node {
                brain: cell,
                servo,
                from_left: Uart::new(line, into_i)?,
                from_right: Uart::new(line, from_right)?,
            });
        }
        let split = if threads >= 2 && n >= 8 { n / 2 } else { n };
        let upper = nodes.split_off(split);
        let half = |lo: usize, nodes: Vec<Node>| Half {
            lo,
            n,
            torque_on: vec![true; nodes.len()],
            nodes,
            now: 0,
            outbox: Vec::new(),
            timeouts: 0,
            error: None,
        };
        let mut worker = None;
        if !upper.is_empty() {
            match Worker::spawn(half(split, upper)) {
                Ok(w) => worker = Some(w),
                // No second thread to be had: run the whole ring here.
                Err(back) => nodes.extend(back.nodes),
            }
        }
        Ok(Fidelity {
            main: half(0, nodes),
            worker,
            ticks: 0,
        })
    }

    /// Whether a second thread ticks half of the ring.
    pub fn threaded(&self) -> bool {
        self.worker.is_some()
    }

    /// One tick of every cell at time `now`; `torque_on[i]` is what cell i
    /// commands its servo.
    pub fn tick(&mut self, now: Nanos, torque_on: &[bool]) -> Result<(), String> {
        let Some(w) = &self.worker else {
            self.main.now = now;
            self.main.torque_on.copy_from_slice(torque_on);
            self.main.tick();
            return match self.main.error.take() {
                Some(e) => Err(format!("QEMU cell: {e}")),
                None => Ok(()),
            };
        };
        let split = self.main.nodes.len();
        {
            let mut b = lock(&w.shared.half);
            b.now = now;
            let len = b.nodes.len();
            b.torque_on.copy_from_slice(&torque_on[split..split + len]);
        }
        self.ticks += 1;
        w.shared.go.store(self.ticks, Ordering::Release);
        if let Some(h) = &w.handle {
            h.thread().unpark();
        }
        self.main.now = now;
        self.main.torque_on.copy_from_slice(&torque_on[..split]);
        self.main.tick();
        let mut backoff = Backoff::new();
        while w.shared.done.load(Ordering::Acquire) != self.ticks {
            if w.handle.as_ref().is_none_or(|h| h.is_finished()) {
                return Err("the second ring thread stopped".into());
            }
            backoff.wait();
        }
        let mut b = lock(&w.shared.half);
        for d in std::mem::take(&mut self.main.outbox) {
            b.deliver_deferred(d);
        }
        for d in std::mem::take(&mut b.outbox) {
            self.main.deliver_deferred(d);
        }
        match self.main.error.take().or_else(|| b.error.take()) {
            Some(e) => Err(format!("QEMU cell: {e}")),
            None => Ok(()),
        }
    }

    /// Runs `f` on cell `i`'s node.
    pub fn with_node<R>(&self, i: usize, f: impl FnOnce(&Node) -> R) -> Option<R> {
        if self.main.contains(i) {
            return self.main.nodes.get(i).map(f);
        }
        let w = self.worker.as_ref()?;
        let b = lock(&w.shared.half);
        let lo = b.lo;
        b.nodes.get(i.checked_sub(lo)?).map(f)
    }

    /// Runs `f` on cell `i`'s node, mutably.
    pub fn with_node_mut<R>(&mut self, i: usize, f: impl FnOnce(&mut Node) -> R) -> Option<R> {
        if self.main.contains(i) {
            return self.main.nodes.get_mut(i).map(f);
        }
        let w = self.worker.as_ref()?;
        let mut b = lock(&w.shared.half);
        let lo = b.lo;
        b.nodes.get_mut(i.checked_sub(lo)?).map(f)
    }

    /// Runs `f` on every node in ring order.
    pub fn for_each(&self, mut f: impl FnMut(usize, &Node)) {
        for (i, node) in self.main.nodes.iter().enumerate() {
            f(i, node);
        }
        if let Some(w) = &self.worker {
            let b = lock(&w.shared.half);
            for (j, node) in b.nodes.iter().enumerate() {
                f(b.lo + j, node);
            }
        }
    }

    /// Runs `f` on every node in ring order, mutably.
    pub fn for_each_mut(&mut self, mut f: impl FnMut(usize, &mut Node)) {
        for (i, node) in self.main.nodes.iter_mut().enumerate() {
            f(i, node);
        }
        if let Some(w) = &self.worker {
            let mut b = lock(&w.shared.half);
            let lo = b.lo;
            for (j, node) in b.nodes.iter_mut().enumerate() {
                f(lo + j, node);
            }
        }
    }

    /// Cell-ticks spent with a neighbour mirrored, summed over the ring.
    pub fn timeouts(&self) -> u64 {
        self.main.timeouts
            + self
                .worker
                .as_ref()
                .map_or(0, |w| lock(&w.shared.half).timeouts)
    }
}
