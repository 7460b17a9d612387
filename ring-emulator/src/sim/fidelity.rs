//! The fidelity engine: every cell a `cell_firmware::Cell` (or the same
//! firmware in QEMU) with its two incoming UARTs and its servo.
//!
//! Each UART direction is stored with the cell that receives it, so a cell
//! reads only what it owns and writes into its neighbours' inboxes. Bytes
//! sent at time t cannot arrive before t plus one byte time, so the order in
//! which cells tick within a tick does not matter.
//!
//! Splitting the ring over two threads was tried and measured: with a
//! handshake every tick (about 3 us of work per half) it ran slower than one
//! thread on the 2-core machines here, so the engine is single-threaded.

use cell_firmware::{
    Cell, CellStats, FrameDecoder, Morphogens, NeighbourStatus, ParamError, Params, ReadingError,
    Side, WireStats,
};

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
    /// Its virtual servo.
    servo: VirtualServo,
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

#[derive(Clone, Copy, Debug)]
enum Inbox {
    FromLeft,
    FromRight,
}

/// Keeps the first failure of a tick.
fn error_slot(first: &mut Option<QemuCellError>, cell: usize, error: QemuError) {
    first.get_or_insert(QemuCellError { cell, error });
}

/// All cells of a fidelity ring.
#[derive(Debug)]
pub struct Fidelity {
    nodes: Vec<Node>,
    /// Cell-ticks with a neighbour mirrored.
    timeouts: u64,
    /// Cell-ticks on which the cell advanced.
    advances: u64,
}

impl Fidelity {
    /// Wires `cells` and `servos` (cell i drives servo i) into a ring whose
    /// every UART direction behaves as `line`.
    pub fn new(
        cells: Vec<Brain>,
        servos: Vec<VirtualServo>,
        line: LineConfig,
        seed: u64,
    ) -> Result<Fidelity, LinkError> {
        let n = cells.len();
        let mut nodes = Vec::with_capacity(n);
        for (i, (brain, servo)) in cells.into_iter().zip(servos).enumerate() {
            // Link i-1 -> i and link i+1 -> i, seeded per link and direction.
            let from_left = seed.wrapping_add(((i + n - 1) % n) as u64);
            let from_right = seed.wrapping_add(i as u64) ^ 0x9E37_79B9_7F4A_7C15;
            nodes.push(Node {
                brain,
                servo,
                from_left: Uart::new(line, from_left)?,
                from_right: Uart::new(line, from_right)?,
                muted_until: 0,
            });
        }
        Ok(Fidelity {
            nodes,
            timeouts: 0,
            advances: 0,
        })
    }

    /// One tick of every cell at time `now`; `torque_on[i]` is what cell i
    /// commands its servo.
    pub fn tick(&mut self, now: Nanos, torque_on: &[bool]) -> Result<(), QemuCellError> {
        let now_us = now / 1000;
        // The first QEMU failure of the tick.
        let mut error_first: Option<QemuCellError> = None;
        let n = self.nodes.len();
        // QEMU cells get their input first so that they compute while the
        // host cells tick; what they send is collected in the second pass.
        for (cell, node) in self.nodes.iter_mut().enumerate() {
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
                if let Err(error) = q.cell.send(&q.inbox.0, &q.inbox.1) {
                    error_slot(&mut error_first, cell, error);
                }
            }
        }
        for i in 0..n {
            let torque_on = torque_on[i];
            let Node {
                brain,
                servo,
                from_left,
                from_right,
                muted_until,
            } = &mut self.nodes[i];
            let muted = now < *muted_until;
            match brain {
                Brain::Host(cell) => {
                    from_left.deliver(now, |b| cell.receive(Side::Left, b));
                    from_right.deliver(now, |b| cell.receive(Side::Right, b));
                    let out = cell.tick();
                    servo.command(now_us, out.command.ticks, torque_on);
                    self.timeouts += u64::from(out.left != NeighbourStatus::Live)
                        + u64::from(out.right != NeighbourStatus::Live);
                    self.advances += u64::from(out.advanced);
                    if !muted {
                        self.send_both(now, i, out.to_left.as_bytes(), out.to_right.as_bytes());
                    }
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
                        Err(error) => {
                            error_slot(&mut error_first, i, error);
                            continue;
                        }
                    };
                    let last = &mut q.last;
                    let before = last.map(|(step, _)| step);
                    q.own
                        .feed(&out.to_left, |f| *last = Some((f.step, f.state)));
                    let after = last.map(|(step, _)| step);
                    self.advances += u64::from(before.is_some() && after != before);
                    for packet in &out.servo_packets {
                        servo.deliver_packet(packet);
                    }
                    // The firmware drives its own servo; a failure is
                    // injected from the host side of the bus.
                    servo.set_torque(now_us, torque_on);
                    if !muted {
                        self.send_both(now, i, &out.to_left, &out.to_right);
                    }
                }
            }
        }
        match error_first {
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
