//! N cells in a ring, in one of two modes that share the step function.
//!
//! - [`Mode::Fidelity`]: every cell is a `cell_firmware::Cell`. The bytes it
//!   emits cross simulated UARTs ([`super::link`]) to its neighbours, and its
//!   goal reaches its virtual servo ([`super::servo`]) as Dynamixel packets.
//!   The body reads the goals out of the servos' control tables.
//! - [`Mode::Fast`]: the ring kernel advances all cells at once
//!   ([`RingChemistry`]) and the goals go straight to the body.
//!
//! Both start from the same per-cell initial state, so in lockstep over clean
//! links the morphogen traces are bit-identical step for step (a test checks
//! it). A fidelity cell needs its neighbours' frames of step t, which
//! arrive during the tick after they were sent, so its cells boot in one
//! tick before robot time 0 ([`BOOT_TICKS`]). From then on a cell takes
//! step k at robot tick k in both modes, the body takes the same goals, and
//! the two modes move the body with the same bits too.
//!
//! Robot time advances `dt` (the chemistry's time step, in seconds) per tick;
//! the body moves every `physics_every` ticks.

use cell_firmware::{
    config::Board, frames_per_tick, params::DYNAMIXEL_IDS, Cell, CellConfig, JointLimits,
    Morphogens, Params, Side, SyncMode, WireStats,
};

use super::bus::BusLayout;
use super::chemistry::RingChemistry;
use super::fidelity::{Brain, Fidelity, FidelityError, Node, QemuBrain, QemuCellError};
use super::link::{LineConfig, LineStats, Nanos, Uart};
use super::qemu::{QemuBoard, QemuCell, HOST_TIMEOUT_MS};
use super::servo::{ticks_to_rad_f64, VirtualServo};
use crate::body::{Body, BodyConfig};
use crate::sim::chemistry::Chemistry;
use crate::sim::link::LinkErrors;
use crate::sim::servo::BusErrors;

/// How the ring is simulated.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum Mode {
    /// Every byte through links and servo buses; each cell a `Cell`.
    #[strum(message = "Every byte over links and servo buses.")]
    Fidelity,
    /// Direct neighbour exchange through the same step function.
    #[strum(message = "Direct neighbour exchange.")]
    Fast,
}

impl Mode {
    /// `"fidelity"` or `"fast"` (strum's).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Everything that defines a ring.
#[derive(Clone, Debug)]
pub struct RingConfig {
    /// Model parameters (the ring size is `params.cells`).
    pub params: Params,
    /// Lockstep (default) or free-running cells (fidelity mode only).
    pub sync: SyncMode,
    /// Seed of the initial noise and of the link faults.
    pub seed: u64,
    /// Amplitude of the initial noise on q_act and q_inh.
    pub noise: f32,
    /// Ticks of silence after which a neighbour is mirrored.
    pub neighbour_timeout_ticks: u32,
    /// Joint limits of the angle command.
    pub limits: JointLimits,
    /// Each direction of each neighbour link.
    pub neighbour_line: LineConfig,
    /// Baud rate of the servo buses.
    pub servo_baud: u32,
    /// Servos per Dynamixel bus (fidelity mode): cell i has ID
    /// `i % cells_per_bus` on bus `i / cells_per_bus` ([`BusLayout`]).
    pub cells_per_bus: u16,
    /// Threads the fidelity engine ticks on; any count gives the same bits.
    pub threads: usize,
    /// Body mechanics.
    pub body: BodyConfig,
    /// Robot seconds between body steps (rounded to whole ticks).
    pub physics_dt: f64,
    /// Seconds at the torque limit before a servo reports Overload.
    pub overload_after_s: f64,
    /// Cells run as firmware in QEMU (fidelity mode, lockstep).
    pub qemu: Option<QemuSetup>,
    /// The world around the ring (`--world`), if any.
    pub world: Option<std::sync::Arc<crate::world::World>>,
}

/// Which cells run in QEMU, and on what image.
#[derive(Clone, Debug, PartialEq)]
pub struct QemuSetup {
    /// The board the image is built for.
    pub board: QemuBoard,
    /// The release ELF of that board's image.
    pub firmware: std::path::PathBuf,
    /// Ring positions of the QEMU cells.
    pub cells: Vec<usize>,
    /// How long one QEMU tick may take before the run fails.
    pub timeout: std::time::Duration,
}

impl RingConfig {
    /// Defaults: lockstep, seed 0, the cell's default noise and timeout,
    /// 1 Mbaud neighbour links with 2 us latency, 4 Mbaud servo buses of
    /// 253 servos, one thread, default body, a body step every 10 ms.
    pub fn new(params: Params) -> Self {
        let cell = CellConfig::new(0, params);
        RingConfig {
            params,
            sync: SyncMode::Lockstep,
            seed: 0,
            noise: cell.noise,
            neighbour_timeout_ticks: cell.neighbour_timeout_ticks,
            limits: cell.limits,
            neighbour_line: LineConfig {
                latency_ns: 2_000,
                ..LineConfig::clean(1_000_000)
            },
            servo_baud: 4_000_000,
            cells_per_bus: DYNAMIXEL_IDS as u16,
            threads: 1,
            body: BodyConfig::default(),
            physics_dt: 0.01,
            overload_after_s: 1.0,
            qemu: None,
            world: None,
        }
    }

    /// Every cell's configuration, cell i at index i.
    pub fn cell_configs(&self) -> Vec<CellConfig> {
        (0..self.params.cells)
            .map(|id| self.cell_config(id))
            .collect()
    }

    fn cell_config(&self, id: u32) -> CellConfig {
        CellConfig {
            id,
            params: self.params,
            mode: self.sync,
            neighbour_timeout_ticks: self.neighbour_timeout_ticks,
            seed: self.seed,
            noise: self.noise,
            limits: self.limits,
            link_frames_per_tick: frames_per_tick(self.neighbour_line.baud, self.params.dt),
        }
    }

    /// Nanoseconds of robot time per tick.
    pub fn tick_ns(&self) -> Nanos {
        (f64::from(self.params.dt) * 1e9).round() as Nanos
    }

    /// Ticks per body step (at least 1).
    pub fn physics_every(&self) -> u64 {
        ((self.physics_dt / f64::from(self.params.dt)).round() as u64).max(1)
    }

    /// Refuses servos that do not fit the Dynamixel buses of `mode`: in
    /// fidelity mode (host or QEMU cells) a bus holds at most
    /// `DYNAMIXEL_IDS` servos, each with its own ID, and a larger ring has
    /// several buses ([`RingConfig::bus_layout`]). Fast mode has no bus.
    pub fn check_bus(&self, mode: Mode) -> Result<(), RingError> {
        if mode == Mode::Fidelity {
            self.bus_layout()?;
        }
        Ok(())
    }

    /// Checks every part; the error says what to change.
    pub fn validate(&self) -> Result<(), RingError> {
        self.params.validate().map_err(RingError::Params)?;
        self.body.validate().map_err(RingError::Body)?;
        self.neighbour_line.validate().map_err(RingError::Link)?;
        if !THREADS.contains(self.threads as i128) {
            return Err(RingError::Threads(self.threads));
        }
        if self.servo_baud == 0 {
            return Err(RingError::ZeroServoBaud);
        }
        if !(self.physics_dt.is_finite() && self.physics_dt > 0.0) {
            return Err(RingError::PhysicsStep(self.physics_dt));
        }
        if self.tick_ns() == 0 {
            return Err(RingError::TickTooShort);
        }
        Ok(())
    }
}

/// Ticks fidelity's cells run before robot time 0: in the first one each
/// cell has heard no neighbour yet, so it only sends its first state. Fast
/// mode's kernel has every cell's first state at once.
pub const BOOT_TICKS: u64 = 1;

/// The bound of [`RingConfig::threads`] (`--threads`).
pub const THREADS: cell_firmware::Bound<i128> = cell_firmware::Bound::whole(1, 1024);

/// All cores the machine offers (1 if it does not say): the default of
/// [`RingConfig::threads`] where a run uses every core.
pub fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

impl RingConfig {
    /// Where each cell's servo sits: the one check of what a servo bus
    /// holds (fidelity and QEMU rings; a fast ring has no bus).
    pub fn bus_layout(&self) -> Result<BusLayout, RingError> {
        BusLayout::new(self.params.cells as usize, self.cells_per_bus).map_err(RingError::Buses)
    }
}

enum Engine {
    Fidelity(Box<Fidelity>),
    Fast(RingChemistry),
}

/// A running ring: cells, links, servos and the body on the floor.
pub struct Ring {
    cfg: RingConfig,
    mode: Mode,
    n: usize,
    tick: u64,
    tick_ns: Nanos,
    physics_every: u64,
    engine: Engine,
    body: Body,
    torque_on: Vec<bool>,
    goal_ticks: Vec<u32>,
    goals: Vec<f64>,
    enabled: Vec<bool>,
    iterations: BodyIterations,
    /// Every cell's light reading ([`Ring::set_light`]).
    light: Vec<f32>,
}

/// Solver iterations of the body steps so far (closure projection or Coulomb solve, the
/// largest in a substep, as [`crate::body::StepReport`] counts them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BodyIterations {
    /// Body steps taken.
    pub steps: u64,
    /// Iterations summed over the steps.
    pub total: u64,
    /// The most in one step.
    pub max: usize,
}

impl BodyIterations {
    /// Mean iterations per body step (0 before the first).
    pub fn mean(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.total as f64 / self.steps as f64
        }
    }
}

impl Ring {
    /// Builds the ring with every cell at its initial state and the body a
    /// regular polygon.
    pub fn new(cfg: RingConfig, mode: Mode) -> Result<Ring, RingError> {
        cfg.validate()?;
        cfg.check_bus(mode)?;
        let n = cfg.params.cells as usize;
        let configs = cfg.cell_configs();
        let engine = match mode {
            Mode::Fast => Engine::Fast(RingChemistry::new(&configs)),
            Mode::Fidelity => {
                let qemu_ids = cfg.qemu.as_ref().map_or(&[][..], |q| &q.cells[..]);
                if !qemu_ids.is_empty() && cfg.sync != SyncMode::Lockstep {
                    return Err(RingError::QemuNeedsLockstep);
                }
                if let Some(&cell) = qemu_ids.iter().find(|&&i| i >= n) {
                    return Err(RingError::NoSuchCell {
                        what: "--qemu-cells",
                        cell,
                        cells: n,
                    });
                }
                light::refuse_qemu_light(qemu_ids, cfg.params.k_light)?;
                let buses = cfg.bus_layout()?;
                let mut cells = Vec::with_capacity(n);
                for (i, c) in configs.iter().enumerate() {
                    cells.push(match &cfg.qemu {
                        Some(q) if q.cells.contains(&i) => {
                            let board = Board {
                                // The image derives its frames per tick from it.
                                neighbour_baud: cfg.neighbour_line.baud,
                                ..Board::host_clocked(buses.place(i).1, HOST_TIMEOUT_MS)
                            };
                            let cell = QemuCell::spawn(q.board, &q.firmware, c, &board, q.timeout)
                                .map_err(|error| {
                                    RingError::Qemu(QemuCellError { cell: i, error })
                                })?;
                            Brain::Qemu(Box::new(QemuBrain::new(cell)))
                        }
                        _ => Brain::Host(Box::new(Cell::new(*c).map_err(RingError::Params)?)),
                    });
                }
                let servos = (0..n)
                    .map(|i| {
                        let (bus, id) = buses.place(i);
                        VirtualServo::new(id, cfg.servo_baud, cfg.overload_after_s)
                            .map(Box::new)
                            .map_err(|error| RingError::Servo { bus, id, error })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let fidelity =
                    Fidelity::new(cells, servos, cfg.neighbour_line, cfg.seed, cfg.threads)
                        .map_err(|e| match e {
                            FidelityError::Link(e) => RingError::Link(e),
                            e => RingError::Fidelity(e),
                        })?;
                Engine::Fidelity(Box::new(fidelity))
            }
        };
        let mut body = Body::circle(n, cfg.body.clone()).map_err(RingError::Body)?;
        if let Some(w) = &cfg.world {
            body.set_world(w.clone());
        }
        let mut ring = Ring {
            tick_ns: cfg.tick_ns(),
            physics_every: cfg.physics_every(),
            cfg,
            mode,
            n,
            tick: 0,
            engine,
            body,
            torque_on: vec![true; n],
            goal_ticks: vec![0; n],
            goals: vec![0.0; n],
            enabled: vec![true; n],
            iterations: BodyIterations::default(),
            light: vec![0.0; n],
        };
        ring.read_world_light()?;
        if let Engine::Fidelity(f) = &mut ring.engine {
            for boot in 0..BOOT_TICKS {
                f.tick(boot * ring.tick_ns, &ring.torque_on)
                    .map_err(RingError::Qemu)?;
            }
        }
        Ok(ring)
    }

    /// The configuration the ring was built with (parameters as now set).
    pub fn config(&self) -> &RingConfig {
        &self.cfg
    }

    /// Fidelity or fast.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a ring has at least 3 cells.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Ticks so far.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// Robot time in seconds.
    pub fn time_s(&self) -> f64 {
        (self.tick * self.tick_ns) as f64 * 1e-9
    }

    /// The body on the floor.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// What the body was told at its latest step: each servo's goal (rad,
    /// after the tick quantisation) and whether its torque was on; the
    /// initial zeros before the first step.
    pub fn body_input(&self) -> (&[f64], &[bool]) {
        (&self.goals, &self.enabled)
    }

    /// Cell `i`'s morphogens now.
    pub fn morphogens(&self, i: usize) -> Morphogens {
        match &self.engine {
            Engine::Fidelity(f) => f.node(i).map(|n| n.state()).unwrap_or_default(),
            Engine::Fast(r) => r.state(i),
        }
    }

    /// Cell `i`'s step number.
    pub fn step_number(&self, i: usize) -> u32 {
        match &self.engine {
            Engine::Fidelity(f) => f.node(i).map_or(0, |n| n.step_number()),
            Engine::Fast(r) => r.steps() as u32,
        }
    }

    /// Turns cell `id`'s servo torque on or off (the paper's actuator
    /// failure). The cell keeps computing and talking.
    pub fn set_torque(&mut self, id: usize, on: bool) {
        if let Some(t) = self.torque_on.get_mut(id) {
            *t = on;
        }
        if let Engine::Fidelity(f) = &mut self.engine {
            if let Some(n) = f.node_mut(id) {
                n.set_torque(on);
            }
        }
    }

    /// Whether cell `id`'s torque is commanded on.
    pub fn torque_on(&self, id: usize) -> bool {
        self.torque_on.get(id).copied().unwrap_or(false)
    }

    /// Changes the parameters of every cell from the next tick on (a live
    /// parameter step, as in the paper's experiments). The ring size cannot
    /// change.
    pub fn set_params(&mut self, p: Params) -> Result<(), RingError> {
        if p.cells != self.cfg.params.cells {
            return Err(RingError::CellsChanged {
                from: self.cfg.params.cells,
                to: p.cells,
            });
        }
        if p.dt != self.cfg.params.dt {
            return Err(RingError::DtChanged);
        }
        p.validate().map_err(RingError::Params)?;
        if let Engine::Fidelity(f) = &mut self.engine {
            for (i, n) in f.nodes_mut().iter_mut().enumerate() {
                if !n.set_params(p).map_err(RingError::Params)? {
                    return Err(RingError::QemuKeepsParams(i));
                }
            }
        }
        self.cfg.params = p;
        Ok(())
    }

    /// Cell `id` loses power and comes back with its state lost.
    pub fn reboot_cell(&mut self, id: usize) {
        if let Engine::Fidelity(f) = &mut self.engine {
            if let Some(n) = f.node_mut(id) {
                n.reboot();
            }
        }
    }

    /// Cuts both directions of the link between cell `i` and cell `i+1`
    /// from `t0` to `t1` seconds of robot time (fidelity mode).
    pub fn cut_link(&mut self, i: usize, t0: f64, t1: f64) -> Result<(), RingError> {
        let cut = Some((
            self.cell_clock_at((t0 * 1e9) as Nanos),
            self.cell_clock_at((t1 * 1e9) as Nanos),
        ));
        let Engine::Fidelity(f) = &mut self.engine else {
            return Err(RingError::NoLinks);
        };
        let n = self.n;
        if i >= n {
            return Err(RingError::NoSuchCell {
                what: "link",
                cell: i,
                cells: n,
            });
        }
        let set = |uart: &mut Uart| {
            let c = *uart.config();
            uart.set_faults(c.bit_flip_rate, c.drop_rate, cut)
        };
        // Link i carries cell i -> i+1 (cell i+1's left inbox) and back.
        let nodes = f.nodes_mut();
        set(nodes[(i + 1) % n].line_from_mut(Side::Left)).map_err(RingError::Link)?;
        set(nodes[i].line_from_mut(Side::Right)).map_err(RingError::Link)?;
        Ok(())
    }

    /// Advances one tick: the chemistry one step (fidelity: every cell's
    /// tick), and the body when its step is due.
    pub fn tick(&mut self) -> Result<(), RingError> {
        let now = self.cell_clock_ns();
        match &mut self.engine {
            Engine::Fidelity(f) => f.tick(now, &self.torque_on).map_err(RingError::Qemu)?,
            Engine::Fast(r) => r
                .step(&self.cfg.params, &self.light)
                .map_err(RingError::Chemistry)?,
        }
        self.tick += 1;
        if self.tick.is_multiple_of(self.physics_every) {
            self.physics()?;
        }
        Ok(())
    }

    fn physics(&mut self) -> Result<(), RingError> {
        let dt = self.physics_every as f64 * self.tick_ns as f64 * 1e-9;
        match &self.engine {
            Engine::Fidelity(f) => {
                let (goals, enabled) = (&mut self.goals, &mut self.enabled);
                for (i, n) in f.nodes().iter().enumerate() {
                    (goals[i], enabled[i]) = n.servo().goal();
                }
            }
            Engine::Fast(r) => {
                r.goal_ticks(&self.cfg.limits, &mut self.goal_ticks);
                for i in 0..self.n {
                    self.goals[i] = ticks_to_rad_f64(self.goal_ticks[i] as i32);
                    self.enabled[i] = self.torque_on[i];
                }
            }
        }
        let report = self
            .body
            .step(&self.goals, &self.enabled, dt)
            .map_err(RingError::Body)?;
        self.iterations.steps += 1;
        self.iterations.total += report.iterations as u64;
        self.iterations.max = self.iterations.max.max(report.iterations);
        if let Engine::Fidelity(f) = &mut self.engine {
            let theta = self.body.joint_angles();
            let vel = self.body.joint_velocities();
            let tau = self.body.joint_torques();
            let sat = self.body.saturated();
            for (i, n) in f.nodes_mut().iter_mut().enumerate() {
                n.servo_mut().report(theta[i], vel[i], tau[i], sat[i], dt);
            }
        }
        self.read_world_light()
    }

    /// Solver iterations of the body steps so far.
    pub fn body_iterations(&self) -> BodyIterations {
        self.iterations
    }

    /// Errors on the neighbour links so far.
    pub fn link_errors(&self) -> LinkErrors {
        let mut e = LinkErrors::default();
        if let Engine::Fidelity(f) = &self.engine {
            let mut lines = LineStats::default();
            f.nodes().iter().for_each(|n| {
                lines.add(&n.line_from(Side::Left).stats());
                lines.add(&n.line_from(Side::Right).stats());
                for side in [Side::Left, Side::Right] {
                    let s: WireStats = n.link_stats(side);
                    e.crc += u64::from(s.crc_errors);
                    e.corrected += u64::from(s.corrected);
                    e.framing += u64::from(s.framing_errors);
                    e.bad_values += u64::from(s.bad_values) + u64::from(s.version_errors);
                }
            });
            e.dropped_bytes = lines.bytes_lost();
            e.timeouts = f.timeouts();
        }
        e
    }

    /// Cell-steps taken so far (a clean lockstep ring: every cell every
    /// tick).
    pub fn advances(&self) -> u64 {
        match &self.engine {
            Engine::Fidelity(f) => f.advances(),
            Engine::Fast(_) => self.tick * self.n as u64,
        }
    }

    /// How the chemistry kept its pace so far.
    pub fn chemistry(&self) -> Chemistry {
        let ticks = self.tick;
        match &self.engine {
            Engine::Fidelity(f) => {
                let cell_ticks = (ticks * f.nodes().len() as u64).max(1);
                let (mut self_resets, mut forced_steps) = (0, 0);
                for n in f.nodes() {
                    let s = n.cell_stats();
                    self_resets += u64::from(s.self_resets);
                    forced_steps += u64::from(s.forced_steps);
                }
                Chemistry {
                    ticks,
                    advanced_share: f.advances() as f64 / cell_ticks as f64,
                    self_resets,
                    forced_steps,
                }
            }
            // The ring kernel steps every cell every tick.
            _ => Chemistry {
                ticks,
                advanced_share: 1.0,
                ..Chemistry::default()
            },
        }
    }

    /// Errors on the servo buses so far.
    pub fn servo_errors(&self) -> BusErrors {
        let mut e = BusErrors::default();
        if let Engine::Fidelity(f) = &self.engine {
            for n in f.nodes() {
                e += n.servo().errors();
            }
        }
        e
    }

    /// Bytes carried by all neighbour links and all servo buses.
    pub fn traffic(&self) -> (u64, u64) {
        match &self.engine {
            Engine::Fidelity(f) => {
                let (mut links, mut servo) = (0, 0);
                f.nodes().iter().for_each(|n| {
                    links += n.line_from(Side::Left).stats().bytes_sent
                        + n.line_from(Side::Right).stats().bytes_sent;
                    let (a, b) = n.servo().traffic();
                    servo += a + b;
                });
                (links, servo)
            }
            Engine::Fast(_) => (0, 0),
        }
    }

    /// Bytes carried by each servo bus, to and from its servos (fidelity
    /// mode; empty in fast mode), bus `b` at index `b`.
    pub fn bus_traffic(&self) -> Vec<(u64, u64)> {
        let (Engine::Fidelity(f), Ok(buses)) = (&self.engine, self.cfg.bus_layout()) else {
            return Vec::new();
        };
        (0..buses.buses())
            .map(|b| {
                f.nodes()[buses.cells_on(b)]
                    .iter()
                    .map(|n| n.servo().traffic())
                    .fold((0, 0), |(to, from), (a, b)| (to + a, from + b))
            })
            .collect()
    }

    /// The virtual servo of cell `i` (fidelity mode).
    pub fn servo(&self, i: usize) -> Option<&VirtualServo> {
        match &self.engine {
            Engine::Fidelity(f) => f.node(i).map(Node::servo),
            Engine::Fast(_) => None,
        }
    }

    /// The fidelity engine, for fault injection (none in fast mode).
    pub fn fidelity_mut(&mut self) -> Option<&mut Fidelity> {
        match &mut self.engine {
            Engine::Fidelity(f) => Some(f),
            Engine::Fast(_) => None,
        }
    }

    /// Robot time of the next tick, ns.
    pub fn now_ns(&self) -> Nanos {
        self.tick * self.tick_ns
    }

    /// The cells' and links' clock at the next tick, ns.
    pub fn cell_clock_ns(&self) -> Nanos {
        self.cell_clock_at(self.now_ns())
    }

    /// The cells' and links' clock at robot time `robot_ns`: in fidelity
    /// mode, robot time plus the boot tick ([`BOOT_TICKS`]).
    pub fn cell_clock_at(&self, robot_ns: Nanos) -> Nanos {
        match self.engine {
            Engine::Fidelity(_) => robot_ns.saturating_add(BOOT_TICKS * self.tick_ns),
            Engine::Fast(_) => robot_ns,
        }
    }
}

mod error;
mod light;

pub use error::RingError;
pub use light::LightError;
#[cfg(test)]
mod tests;
