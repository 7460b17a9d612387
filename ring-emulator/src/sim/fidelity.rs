//! The fidelity engine: every cell a `cell_firmware::Cell` (or the same
//! firmware in QEMU) with its two incoming UARTs and its servo.
//!
//! Each UART direction is stored with the cell that receives it, so a cell
//! reads only what it owns. A tick has two passes: every cell takes what
//! has arrived, ticks, keeps its servo and puts what it sends in its
//! outbox; then every cell's inboxes take their neighbours' outboxes. Bytes
//! sent at time t cannot arrive before t plus one byte time, so no cell
//! depends on another within a pass, and each pass runs over chunks of
//! cells on a thread pool with the same bits for any thread count.
//!
//! A pass costs a fork and a join (a few us): a 36-cell ring has about 3 us
//! of work per half, so small rings, and rings on one thread, run both
//! passes on the calling thread ([`MIN_CELLS_PER_THREAD`]).

use cell_firmware::{
    Cell, CellStats, FrameDecoder, Morphogens, NeighbourStatus, ParamError, Params, ReadingError,
    Side, WireStats,
};
use rayon::prelude::*;

use super::link::{LineConfig, LinkError, Nanos, Uart};
use super::qemu::{QemuCell, QemuError};
use super::servo::VirtualServo;

/// What computes a cell: the cell firmware on the host, or the same firmware
/// on an emulated board in QEMU.
#[derive(Debug)]
pub enum Brain {
    /// `cell_firmware::Cell` in this process.
    Host(Box<Cell>),
    /// A board image (`crates/cell-m4f`, `crates/cell-stm32f4`) in a QEMU
    /// process.
    Qemu(Box<QemuBrain>),
}

/// A QEMU cell failed; which one, and how.
#[derive(Debug, thiserror::Error)]
#[error("QEMU cell {cell}")]
pub struct QemuCellError {
    /// The cell's ring position.
    pub cell: usize,
    /// What went wrong.
    #[source]
    pub error: QemuError,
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
pub(crate) struct Node {
    /// The cell.
    brain: Brain,
    /// Its virtual servo, boxed: about 16 kB (its bus buffers and control
    /// table), so that moving it from the caller's list into the node
    /// does not hold a ring's servos twice.
    servo: Box<VirtualServo>,
    /// Bytes from cell i-1 to this cell.
    from_left: Uart,
    /// Bytes from cell i+1 to this cell.
    from_right: Uart,
    /// The cell sends nothing before this time (a fault: silent, or dead
    /// for good at `Nanos::MAX`); it still ticks.
    muted_until: Nanos,
}

impl Node {
    /// Its virtual servo.
    pub fn servo(&self) -> &VirtualServo {
        &self.servo
    }

    /// Its virtual servo, to report the body's joint or set a fault.
    pub(crate) fn servo_mut(&mut self) -> &mut VirtualServo {
        &mut self.servo
    }

    /// The line that carries the bytes of the neighbour on `side` to this
    /// cell.
    pub(crate) fn line_from(&self, side: Side) -> &Uart {
        match side {
            Side::Left => &self.from_left,
            Side::Right => &self.from_right,
        }
    }

    /// The same line, to set its faults.
    pub(crate) fn line_from_mut(&mut self, side: Side) -> &mut Uart {
        match side {
            Side::Left => &mut self.from_left,
            Side::Right => &mut self.from_right,
        }
    }

    /// Mutes the cell until robot time `t` (`Nanos::MAX`: for good): it
    /// sends nothing, and still ticks.
    pub(crate) fn mute_until(&mut self, t: Nanos) {
        self.muted_until = t;
    }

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
    /// the host side of its bus instead (see [`Fidelity::tick`]).
    pub(crate) fn set_torque(&mut self, on: bool) {
        if let Brain::Host(c) = &mut self.brain {
            c.set_torque(on);
        }
    }

    /// New parameters. Whether the cell took them: a QEMU cell keeps those
    /// of its config block.
    pub(crate) fn set_params(&mut self, p: Params) -> Result<bool, ParamError> {
        match &mut self.brain {
            Brain::Host(c) => c.set_params(p).map(|()| true),
            Brain::Qemu(_) => Ok(false),
        }
    }

    /// The cell's light reading, checked. A QEMU cell has no light input
    /// (its ring refuses a gain other than 0, see `LightError::QemuCell`),
    /// so it drops it.
    pub(crate) fn set_light(&mut self, reading: f32) -> Result<(), ReadingError> {
        match &mut self.brain {
            Brain::Host(c) => c.set_light(reading),
            Brain::Qemu(_) => cell_firmware::light::check(reading).map(drop),
        }
    }

    /// Whether the cell runs as firmware in QEMU.
    pub(crate) fn is_qemu(&self) -> bool {
        matches!(self.brain, Brain::Qemu(_))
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

    /// What the cell did to stay healthy (zero for a QEMU cell).
    pub(crate) fn cell_stats(&self) -> CellStats {
        match &self.brain {
            Brain::Host(c) => c.stats(),
            Brain::Qemu(_) => CellStats::default(),
        }
    }
}

impl Node {
    /// Cell `i`'s tick at `now`: it takes what has arrived, ticks and keeps
    /// its servo (`torque_on`: what the cell commands), and puts what it
    /// sends in `out`.
    fn tick(&mut self, i: usize, now: Nanos, torque_on: bool, out: &mut Outbox) -> TickCounts {
        let now_us = now / 1000;
        let mut counts = TickCounts::default();
        out.to_left.clear();
        out.to_right.clear();
        let Node {
            brain,
            servo,
            from_left,
            from_right,
            muted_until,
        } = self;
        let muted = now < *muted_until;
        match brain {
            Brain::Host(cell) => {
                from_left.deliver(now, |b| cell.receive(Side::Left, b));
                from_right.deliver(now, |b| cell.receive(Side::Right, b));
                let sent = cell.tick();
                servo.command(now_us, sent.command.ticks, torque_on);
                counts.timeouts = u64::from(sent.left != NeighbourStatus::Live)
                    + u64::from(sent.right != NeighbourStatus::Live);
                counts.advances = u64::from(sent.advanced);
                if !muted {
                    out.to_left.extend_from_slice(sent.to_left.as_bytes());
                    out.to_right.extend_from_slice(sent.to_right.as_bytes());
                }
            }
            Brain::Qemu(q) => {
                let result = if q.booted {
                    q.cell.collect()
                } else {
                    q.booted = true;
                    q.cell.first_tick()
                };
                let sent = match result {
                    Ok(sent) => sent,
                    Err(error) => {
                        counts.error = Some(QemuCellError { cell: i, error });
                        return counts;
                    }
                };
                let last = &mut q.last;
                let before = last.map(|(step, _)| step);
                q.own
                    .feed(&sent.to_left, |f| *last = Some((f.step, f.state)));
                let after = last.map(|(step, _)| step);
                counts.advances = u64::from(before.is_some() && after != before);
                for packet in &sent.servo_packets {
                    servo.deliver_packet(packet);
                }
                // The firmware drives its own servo; a failure is injected
                // from the host side of the bus.
                servo.set_torque(now_us, torque_on);
                if !muted {
                    out.to_left.extend_from_slice(&sent.to_left);
                    out.to_right.extend_from_slice(&sent.to_right);
                }
            }
        }
        counts
    }

    /// Cell `i`'s inboxes take what its neighbours sent at `now`.
    fn take_sent(&mut self, i: usize, now: Nanos, outboxes: &[Outbox]) {
        let n = outboxes.len();
        let from_left = &outboxes[(i + n - 1) % n].to_right;
        let from_right = &outboxes[(i + 1) % n].to_left;
        if !from_left.is_empty() {
            self.from_left.send(now, from_left);
        }
        if !from_right.is_empty() {
            self.from_right.send(now, from_right);
        }
    }
}

/// Keeps the first failure of a tick.
fn error_slot(first: &mut Option<QemuCellError>, cell: usize, error: QemuError) {
    first.get_or_insert(QemuCellError { cell, error });
}

#[derive(Clone, Copy, Debug)]
enum Inbox {
    FromLeft,
    FromRight,
}

/// Heap bytes per cell beyond the sizes [`node_bytes`] counts: the UART
/// queues, the outboxes' bytes and the servo's event list (measured at
/// 20,000 and 40,000 cells: about 600).
const NODE_HEAP_BYTES: u64 = 1024;

/// Bytes one cell of a host fidelity ring holds: its node, its boxed servo
/// (bus buffers and control table, about 16 kB) and boxed cell, its outbox,
/// and [`NODE_HEAP_BYTES`].
pub fn node_bytes() -> u64 {
    use std::mem::size_of;
    (size_of::<Node>() + size_of::<VirtualServo>() + size_of::<Cell>() + size_of::<Outbox>()) as u64
        + NODE_HEAP_BYTES
}

/// Fewest cells a thread takes in a pass: below twice this the ring ticks
/// on the calling thread (a fork and join costs about what 50 cells do).
pub const MIN_CELLS_PER_THREAD: usize = 128;

/// What a cell sent in a tick, until its neighbours' inboxes take it.
#[derive(Debug, Default)]
struct Outbox {
    to_left: Vec<u8>,
    to_right: Vec<u8>,
}

/// What the cells of a tick add to the ring's counters: sums, and the
/// failure of the lowest cell, so that any split gives the same.
#[derive(Debug, Default)]
struct TickCounts {
    timeouts: u64,
    advances: u64,
    error: Option<QemuCellError>,
}

impl TickCounts {
    fn merge(mut self, other: TickCounts) -> TickCounts {
        self.timeouts += other.timeouts;
        self.advances += other.advances;
        self.error = match (self.error, other.error) {
            (Some(a), Some(b)) => Some(if b.cell < a.cell { b } else { a }),
            (a, b) => a.or(b),
        };
        self
    }
}

/// All cells of a fidelity ring.
#[derive(Debug)]
pub struct Fidelity {
    nodes: Vec<Node>,
    /// Cell i's outbox at index i (empty between ticks).
    outboxes: Vec<Outbox>,
    /// The threads of a pass; `None`: the calling thread.
    pool: Option<rayon::ThreadPool>,
    /// Fewest cells a thread takes ([`MIN_CELLS_PER_THREAD`]).
    min_cells_per_thread: usize,
    /// The cells computed in QEMU, in ring order (their input goes out
    /// before the passes; a host ring has none and skips that loop).
    qemu_cells: Vec<usize>,
    /// Cell-ticks with a neighbour mirrored.
    timeouts: u64,
    /// Cell-ticks on which the cell advanced.
    advances: u64,
}

/// Why the fidelity engine cannot start.
#[derive(Debug, thiserror::Error)]
pub enum FidelityError {
    /// Bad link settings.
    #[error("neighbour link")]
    Link(#[source] LinkError),
    /// The thread pool did not start.
    #[error("cannot start {0} threads")]
    Threads(usize, #[source] rayon::ThreadPoolBuildError),
}

impl Fidelity {
    /// Wires `cells` and `servos` (cell i drives servo i) into a ring whose
    /// every UART direction behaves as `line`, ticked on `threads` threads
    /// (the results do not depend on it).
    pub fn new(
        cells: Vec<Brain>,
        servos: Vec<Box<VirtualServo>>,
        line: LineConfig,
        seed: u64,
        threads: usize,
    ) -> Result<Fidelity, FidelityError> {
        let n = cells.len();
        let mut nodes = Vec::with_capacity(n);
        for (i, (brain, servo)) in cells.into_iter().zip(servos).enumerate() {
            // Link i-1 -> i and link i+1 -> i, seeded per link and direction.
            let from_left = seed.wrapping_add(((i + n - 1) % n) as u64);
            let from_right = seed.wrapping_add(i as u64) ^ 0x9E37_79B9_7F4A_7C15;
            nodes.push(Node {
                brain,
                servo,
                from_left: Uart::new(line, from_left).map_err(FidelityError::Link)?,
                from_right: Uart::new(line, from_right).map_err(FidelityError::Link)?,
                muted_until: 0,
            });
        }
        let pool = if threads > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|k| format!("fidelity {k}"))
                .build()
                .map_err(|e| FidelityError::Threads(threads, e))?;
            Some(pool)
        } else {
            None
        };
        let qemu_cells = (0..n)
            .filter(|&i| matches!(nodes[i].brain, Brain::Qemu(_)))
            .collect();
        Ok(Fidelity {
            outboxes: (0..n).map(|_| Outbox::default()).collect(),
            nodes,
            pool,
            min_cells_per_thread: MIN_CELLS_PER_THREAD,
            qemu_cells,
            timeouts: 0,
            advances: 0,
        })
    }

    /// Threads a pass runs on (1: the calling thread).
    pub fn threads(&self) -> usize {
        match &self.pool {
            Some(pool) if self.nodes.len() >= 2 * self.min_cells_per_thread => {
                pool.current_num_threads()
            }
            _ => 1,
        }
    }

    /// Lets a thread take as few as `cells` cells (tests split small rings
    /// this way; the bits do not change).
    pub fn set_min_cells_per_thread(&mut self, cells: usize) {
        self.min_cells_per_thread = cells.max(1);
    }

    /// One tick of every cell at time `now`; `torque_on[i]` is what cell i
    /// commands its servo.
    pub fn tick(&mut self, now: Nanos, torque_on: &[bool]) -> Result<(), QemuCellError> {
        // The first QEMU failure of the tick.
        let mut error_first: Option<QemuCellError> = None;
        // QEMU cells get their input first so that they compute while the
        // host cells tick; what they send is collected in the first pass.
        for &cell in &self.qemu_cells {
            let Some(Node {
                brain: Brain::Qemu(q),
                from_left,
                from_right,
                ..
            }) = self.nodes.get_mut(cell)
            else {
                continue;
            };
            q.inbox.0.clear();
            q.inbox.1.clear();
            from_left.deliver(now, |b| q.inbox.0.extend_from_slice(b));
            from_right.deliver(now, |b| q.inbox.1.extend_from_slice(b));
            if q.booted {
                if let Err(error) = q.cell.send(&q.inbox.0, &q.inbox.1) {
                    error_slot(&mut error_first, cell, error);
                }
            }
        }
        let Fidelity {
            nodes,
            outboxes,
            pool,
            min_cells_per_thread: min_len,
            ..
        } = self;
        let n = nodes.len();
        let counts = match pool {
            Some(pool) if n >= 2 * *min_len => pool.install(|| {
                let counts = nodes
                    .par_iter_mut()
                    .zip(outboxes.par_iter_mut())
                    .zip(torque_on.par_iter())
                    .enumerate()
                    .with_min_len(*min_len)
                    .map(|(i, ((node, out), &on))| node.tick(i, now, on, out))
                    .reduce(TickCounts::default, TickCounts::merge);
                let outboxes = &*outboxes;
                nodes
                    .par_iter_mut()
                    .enumerate()
                    .with_min_len(*min_len)
                    .for_each(|(i, node)| node.take_sent(i, now, outboxes));
                counts
            }),
            _ => {
                let counts = nodes
                    .iter_mut()
                    .zip(outboxes.iter_mut())
                    .zip(torque_on)
                    .enumerate()
                    .map(|(i, ((node, out), &on))| node.tick(i, now, on, out))
                    .fold(TickCounts::default(), TickCounts::merge);
                for (i, node) in nodes.iter_mut().enumerate() {
                    node.take_sent(i, now, outboxes);
                }
                counts
            }
        };
        debug_assert_eq!(n, outboxes.len());
        self.timeouts += counts.timeouts;
        self.advances += counts.advances;
        match error_first.or(counts.error) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Cell `i` puts `to_left` on the wire to cell i-1 and `to_right` to
    /// cell i+1 at time `now`. Also how a fault injects bytes as if the
    /// cell had sent them.
    pub(crate) fn send_both(&mut self, now: Nanos, i: usize, to_left: &[u8], to_right: &[u8]) {
        let n = self.nodes.len();
        if i >= n {
            return;
        }
        self.send(now, (i + n - 1) % n, Inbox::FromRight, to_left);
        self.send(now, (i + 1) % n, Inbox::FromLeft, to_right);
    }

    fn send(&mut self, now: Nanos, target: usize, inbox: Inbox, bytes: &[u8]) {
        let node = &mut self.nodes[target];
        let uart = match inbox {
            Inbox::FromLeft => &mut node.from_left,
            Inbox::FromRight => &mut node.from_right,
        };
        uart.send(now, bytes);
    }

    /// Cell `i`'s node.
    pub(crate) fn node(&self, i: usize) -> Option<&Node> {
        self.nodes.get(i)
    }

    /// Cell `i`'s node, mutably.
    pub(crate) fn node_mut(&mut self, i: usize) -> Option<&mut Node> {
        self.nodes.get_mut(i)
    }

    /// Every node, in ring order.
    pub(crate) fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Every node, in ring order, mutably.
    pub(crate) fn nodes_mut(&mut self) -> &mut [Node] {
        &mut self.nodes
    }

    /// Cell-ticks spent with a neighbour mirrored, summed over the ring.
    pub fn timeouts(&self) -> u64 {
        self.timeouts
    }

    /// Cell-ticks on which a host cell advanced a step.
    pub(crate) fn advances(&self) -> u64 {
        self.advances
    }
}
