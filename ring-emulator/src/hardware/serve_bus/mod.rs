//! `loopy serve-bus`: the robot's hardware (servos and body mechanics, no
//! cells) as Dynamixel Protocol 2.0 buses, one pseudo-terminal each: one
//! bus, two (`split`, the lab robot's two adapters) or as many as
//! `cells_per_bus` asks for (`sim::bus`).
//!
//! Every servo is a `hal_dynamixel::Device` with the XM430-W210 control
//! table, so whatever the device side implements (PING, READ, WRITE,
//! REG_WRITE/ACTION, SYNC and BULK READ/WRITE, FAST SYNC/BULK READ, REBOOT,
//! FACTORY_RESET, CLEAR, status return levels, error numbers) works for any
//! client. A pseudo-terminal has no baud rate: any setting is accepted and
//! bytes move at memory speed; only the Return Delay Time (item 9) is waited
//! before each reply, in wall-clock time. The servos' receivers keep the
//! wall-clock time of what they hear: a partial packet whose rest does not
//! come within the packet timeout (`hal_dynamixel::decoder::packet_timeout_us`
//! of its claimed length at the servos' Baud Rate item, 57600 unless a
//! client changed it: 180 ms for the longest packet) is dropped, as a servo
//! drops it, and counted.
//!
//! Faults: [`ServeBus::raise_alert`] (a servo's Hardware Error Status, with
//! the alert bit and the Shutdown torque-off of an XM430), and
//! [`ServeBus::unplug_for`] / [`ServeBus::stall_next_reply`] on the port.
//!
//! A physics thread advances [`Body`] every `physics_dt` seconds of robot
//! time. Each step reads Goal Position, Torque Enable, Operating Mode and
//! Profile Velocity from every servo, moves the commanded angle towards the
//! goal at most at the profile velocity (0 = no limit), steps the body, and
//! writes Present Position, Present Velocity, Present Current and Moving
//! back. Robot time may run faster than wall time (`time_scale`, for tests).

use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hal_dynamixel::decoder::RxStats;
use hal_dynamixel::device::DEVICE_RX;
use hal_dynamixel::packet::code;
use hal_dynamixel::table::{addr, XM430_W210};
use hal_dynamixel::{Decoder, Device, DeviceBus, HardwareErrors, Reply};
use nalgebra::Point2;
use serialport::{SerialPort, TTYPort};

use crate::body::Body;
use crate::output::trace::TraceWriter;
use crate::output::{OutputDir, OutputError};
use crate::sim::servo::{rad_to_ticks_f64, ticks_to_rad_f64, write_present};

mod config;

pub use crate::sim::servo::VELOCITY_UNIT_RAD_S;
pub use config::{ServeConfig, ServeError};
pub(crate) use config::{MAX_RETURN_DELAY_US, MAX_SERVOS, MAX_TIME_SCALE};

fn trace_error(e: io::Error) -> ServeError {
    ServeError::Output(OutputError::Io {
        action: "write",
        path: "trace.csv".into(),
        source: e,
    })
}

/// Ticks of every joint at power-on: the ring lies as a circle.
pub fn power_on_ticks(cells: u16) -> i32 {
    rad_to_ticks_f64(std::f64::consts::TAU / f64::from(cells))
}

/// One servo's place: which bus, which device on it (by position, so a
/// servo whose ID a client changes stays the same joint), and its physics
/// state.
struct Joint {
    bus: usize,
    slot: usize,
    /// The angle the position controller is tracking (follows the goal at
    /// the profile velocity), rad.
    cmd: f64,
}

struct State {
    buses: Vec<Box<DeviceBus<MAX_SERVOS>>>,
    /// Per bus, the decoder that filters fast reads out (`no_fast_read`).
    filters: Vec<Decoder<DEVICE_RX>>,
    joints: Vec<Joint>,
    body: Body,
    steps: u64,
}

/// `trace.csv` being written, and the first write error.
type TraceState = (TraceWriter<BufWriter<File>>, Option<io::Error>);

struct Shared {
    state: Mutex<State>,
    stop: AtomicBool,
    /// Wall-clock instant (ns since `start`) until which the ports drop
    /// everything they receive (0 = plugged).
    unplugged_until_ns: AtomicU64,
    /// Microseconds to hold the next reply back (a stalled host), once.
    stall_next_us: AtomicU64,
    start: Instant,
    /// Replies written, for the report.
    replies: AtomicU64,
    /// Bytes received from clients.
    bytes_in: AtomicU64,
    cfg: ServeConfig,
    /// `trace.csv` while it is being written, with the first write error.
    trace: Mutex<Option<TraceState>>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panicked thread leaves the data usable (plain numbers).
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn unplugged(&self) -> bool {
        let until = self.unplugged_until_ns.load(Ordering::Relaxed);
        until != 0 && (self.start.elapsed().as_nanos() as u64) < until
    }
}

/// What a stopped server reports.
#[derive(Clone, Debug, Default)]
pub struct ServeReport {
    /// Body steps taken.
    pub steps: u64,
    /// Robot seconds simulated.
    pub robot_seconds: f64,
    /// Reply chunks written to the pseudo-terminals.
    pub replies: u64,
    /// Bytes received from clients.
    pub bytes_in: u64,
    /// What the servos' receivers saw, over all buses: packets, CRC and
    /// length errors, garbage bytes, packets their sender did not stuff.
    pub rx: RxStats,
    /// Files written (`trace.csv`) if `out` was set.
    pub files: Vec<PathBuf>,
    /// The robot time `trace.csv` stopped at for its size limit, if it did.
    pub trace_stopped_at_s: Option<f64>,
}

/// A running emulated robot. Dropping it stops it.
pub struct ServeBus {
    shared: Arc<Shared>,
    paths: Vec<String>,
    threads: Vec<JoinHandle<()>>,
    dir: Option<OutputDir>,
    // The slave ends stay open here so that the master never sees a hang-up
    // between clients.
    _slaves: Vec<TTYPort>,
}

impl ServeBus {
    /// Opens the pseudo-terminal(s), powers the servos on and starts the
    /// port and physics threads.
    pub fn start(cfg: ServeConfig) -> Result<ServeBus, ServeError> {
        cfg.validate()?;
        let n = usize::from(cfg.cells);
        let (nbus, place) = cfg.layout()?;
        let body = Body::circle(n, cfg.body.clone()).map_err(ServeError::Body)?;
        let mut buses: Vec<Box<DeviceBus<MAX_SERVOS>>> =
            (0..nbus).map(|_| Box::new(DeviceBus::new())).collect();
        let mut joints = Vec::with_capacity(n);
        let ticks = power_on_ticks(cfg.cells);
        for (i, &(b, id)) in place.iter().enumerate() {
            let mut d = Device::new(id, &XM430_W210);
            power_on(&mut d, ticks, cfg.return_delay_us);
            let slot = buses[b].len();
            // layout() puts at most 253 servos on a bus.
            let _ = buses[b].push(d);
            joints.push(Joint {
                bus: b,
                slot,
                cmd: body.joint_angles()[i],
            });
        }
        let mut dir = match &cfg.out {
            Some(p) => Some(OutputDir::create(p)?),
            None => None,
        };
        let trace = match &mut dir {
            Some(d) => Some((
                d.trace_writer("trace.csv", n)?
                    .with_limit(cfg.max_output_bytes),
                None,
            )),
            None => None,
        };
        let mut masters = Vec::new();
        let mut slaves = Vec::new();
        let mut paths = Vec::new();
        for _ in 0..nbus {
            let (mut master, slave) = TTYPort::pair().map_err(ServeError::Pty)?;
            master
                .set_timeout(Duration::from_millis(5))
                .map_err(ServeError::Pty)?;
            let path = slave.name().ok_or_else(|| {
                ServeError::System(
                    "name the pseudo-terminal",
                    io::Error::other("it has no device path"),
                )
            })?;
            paths.push(path);
            masters.push(master);
            slaves.push(slave);
        }
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                filters: (0..nbus).map(|_| Decoder::new()).collect(),
                buses,
                joints,
                body,
                steps: 0,
            }),
            stop: AtomicBool::new(false),
            unplugged_until_ns: AtomicU64::new(0),
            stall_next_us: AtomicU64::new(0),
            start: Instant::now(),
            replies: AtomicU64::new(0),
            bytes_in: AtomicU64::new(0),
            cfg,
            trace: Mutex::new(trace),
        });
        let mut threads = Vec::new();
        for (b, m) in masters.into_iter().enumerate() {
            let s = shared.clone();
            threads.push(
                std::thread::Builder::new()
                    .name(format!("serve-bus port {b}"))
                    .spawn(move || port_loop(m, b, &s))
                    .map_err(|e| ServeError::System("start a thread", e))?,
            );
        }
        let s = shared.clone();
        threads.push(
            std::thread::Builder::new()
                .name("serve-bus physics".into())
                .spawn(move || physics_loop(&s))
                .map_err(|e| ServeError::System("start a thread", e))?,
        );
        Ok(ServeBus {
            shared,
            paths,
            threads,
            dir,
            _slaves: slaves,
        })
    }

    /// Device paths of the pseudo-terminals, one per bus in bus order.
    pub fn paths(&self) -> &[String] {
        &self.paths
    }

    /// Stop answering (and drop everything received) for `d` of wall time,
    /// as if the USB cable were pulled. The body keeps its last goals.
    pub fn unplug_for(&self, d: Duration) {
        let until = self.shared.start.elapsed() + d;
        self.shared
            .unplugged_until_ns
            .store(until.as_nanos().max(1) as u64, Ordering::Relaxed);
    }

    /// Hold the next reply back by `d` (as a stalled host or adapter
    /// would): the client's read times out and the reply arrives late.
    pub fn stall_next_reply(&self, d: Duration) {
        self.shared
            .stall_next_us
            .store(d.as_micros() as u64, Ordering::Relaxed);
    }

    /// Robot seconds simulated so far.
    pub fn robot_seconds(&self) -> f64 {
        self.shared.lock().steps as f64 * self.shared.cfg.physics_dt
    }

    /// The body's joint angles now, rad.
    pub fn joint_angles(&self) -> Vec<f64> {
        self.shared.lock().body.joint_angles().to_vec()
    }

    /// The body's world positions now, m.
    pub fn positions(&self) -> Vec<Point2<f64>> {
        self.shared.lock().body.positions().to_vec()
    }

    /// What the servos' receivers have seen so far, over all buses.
    pub fn rx_stats(&self) -> RxStats {
        self.shared.lock().rx_stats()
    }

    /// Fault injection: the servo of `cell` detects `errors` (e.g.
    /// [`HardwareErrors::OVERLOAD`]): set in its Hardware Error Status, the
    /// alert bit on every status, torque off if a bit is in Shutdown, until
    /// a client REBOOTs it. False if there is no such servo.
    pub fn raise_alert(&self, cell: usize, errors: HardwareErrors) -> bool {
        let mut st = self.shared.lock();
        let Some(&Joint { bus, slot, .. }) = st.joints.get(cell) else {
            return false;
        };
        match st.buses[bus].devices_mut().get_mut(slot) {
            Some(d) => {
                d.raise_hardware_error(errors);
                true
            }
            None => false,
        }
    }

    /// Read access to the device of `cell`'s servo (e.g. its control table;
    /// on one bus the cell is the ID).
    pub fn with_device<R>(&self, cell: usize, f: impl FnOnce(&Device) -> R) -> Option<R> {
        let st = self.shared.lock();
        let j = st.joints.get(cell)?;
        st.buses[j.bus].devices().get(j.slot).map(f)
    }

    /// Stops the threads and writes `trace.csv` if asked to.
    pub fn stop(mut self) -> Result<ServeReport, ServeError> {
        self.halt();
        let st = self.shared.lock();
        let mut report = ServeReport {
            steps: st.steps,
            robot_seconds: st.steps as f64 * self.shared.cfg.physics_dt,
            replies: self.shared.replies.load(Ordering::Relaxed),
            bytes_in: self.shared.bytes_in.load(Ordering::Relaxed),
            rx: st.rx_stats(),
            files: Vec::new(),
            trace_stopped_at_s: None,
        };
        drop(st);
        let trace = self
            .shared
            .trace
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        if let (Some(dir), Some((tr, err))) = (self.dir.take(), trace) {
            if let Some(e) = err {
                return Err(trace_error(e));
            }
            report.trace_stopped_at_s = tr.stopped_at();
            tr.finish().map_err(trace_error)?;
            report.files = dir.commit()?;
        }
        Ok(report)
    }

    fn halt(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Drop for ServeBus {
    fn drop(&mut self) {
        self.halt();
    }
}

/// Power-on state: circle, goal = present, torque off (the default),
/// optional return delay.
fn power_on(d: &mut Device, ticks: i32, return_delay_us: Option<u32>) {
    d.set_present_position(ticks);
    d.table_mut().set_item_at(addr::GOAL_POSITION, ticks);
    if let Some(us) = return_delay_us {
        d.table_mut()
            .set_item_at(addr::RETURN_DELAY_TIME, (us / 2) as i32);
    }
}

fn sleep_until(t: Instant) {
    let now = Instant::now();
    if t > now {
        std::thread::sleep(t - now);
    }
}

/// One port: bytes in, replies out after their return delay.
fn port_loop(mut master: TTYPort, bus: usize, s: &Shared) {
    let mut buf = [0u8; 4096];
    let mut out: Vec<(u32, Vec<u8>)> = Vec::new();
    let no_fast = s.cfg.no_fast_read;
    while !s.stop.load(Ordering::Relaxed) {
        let n = match master.read(&mut buf) {
            Ok(0) => continue,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::TimedOut => continue,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => {
                // EIO while no client has the slave end open on some systems.
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
        };
        let received = Instant::now();
        let now_us = (received - s.start).as_micros() as u64;
        s.bytes_in.fetch_add(n as u64, Ordering::Relaxed);
        if s.unplugged() {
            continue;
        }
        out.clear();
        {
            let mut st = s.lock();
            let st = &mut *st;
            let db = &mut st.buses[bus];
            let mut push = |r: Reply<'_>| out.push((r.delay_us, r.bytes.to_vec()));
            if no_fast {
                let filter = &mut st.filters[bus];
                filter.expire(now_us, db.devices().first().map_or(57_600, Device::baud));
                filter.feed_at(now_us, &buf[..n], |f| {
                    if let Ok(f) = f {
                        if !matches!(f.instruction, code::FAST_SYNC_READ | code::FAST_BULK_READ) {
                            db.handle_frame(&f, &mut push);
                        }
                    }
                });
            } else {
                db.receive_at(now_us, &buf[..n], &mut push);
            }
        }
        let mut at = received;
        if !out.is_empty() {
            let stall = s.stall_next_us.swap(0, Ordering::Relaxed);
            at += Duration::from_micros(stall);
        }
        for (delay, bytes) in &out {
            at += Duration::from_micros(u64::from(*delay));
            sleep_until(at);
            if s.unplugged() {
                break;
            }
            if master
                .write_all(bytes)
                .and_then(|()| master.flush())
                .is_err()
            {
                // Nobody reads the slave end and its queue is full: drop it.
                let _ = master.clear(serialport::ClearBuffer::Output);
                break;
            }
            s.replies.fetch_add(1, Ordering::Relaxed);
            at = Instant::now();
        }
    }
}

/// Advance the body in (scaled) real time.
fn physics_loop(s: &Shared) {
    let dt = s.cfg.physics_dt;
    let period = Duration::from_secs_f64(dt / s.cfg.time_scale);
    let record = s.cfg.out.is_some();
    let every = s.cfg.trace_steps();
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let mut th: Vec<f64> = Vec::new();
    let mut next = Instant::now() + period;
    let mut goals = Vec::new();
    let mut enabled = Vec::new();
    while !s.stop.load(Ordering::Relaxed) {
        sleep_until(next);
        next += period;
        // After a stall (a loaded machine), do not try to catch up.
        let now = Instant::now();
        if next + period * 10 < now {
            next = now + period;
        }
        let (t, row) = {
            let mut guard = s.lock();
            let st = &mut *guard;
            physics_step(st, dt, &mut goals, &mut enabled);
            st.steps += 1;
            let row = record && st.steps.is_multiple_of(every);
            if row {
                pts.clear();
                pts.extend(st.body.positions().iter().map(|p| [p.x, p.y]));
                th.clear();
                th.extend_from_slice(st.body.joint_angles());
            }
            (st.steps as f64 * dt, row)
        };
        if row {
            let mut g = s.trace.lock().unwrap_or_else(|e| e.into_inner());
            if let Some((tr, err @ None)) = g.as_mut() {
                if let Err(e) = tr.push(t, &pts, &th) {
                    *err = Some(e);
                }
            }
        }
    }
}

impl State {
    fn rx_stats(&self) -> RxStats {
        let buses = self.buses.iter().map(|b| b.rx_stats());
        let filters = self.filters.iter().map(|d| d.stats());
        buses.chain(filters).fold(RxStats::ZERO, RxStats::merged)
    }
}

fn physics_step(st: &mut State, dt: f64, goals: &mut Vec<f64>, enabled: &mut Vec<bool>) {
    let n = st.joints.len();
    goals.resize(n, 0.0);
    enabled.resize(n, false);
    let theta = st.body.joint_angles().to_vec();
    for (i, j) in st.joints.iter_mut().enumerate() {
        let Some(d) = st.buses[j.bus].devices_mut().get_mut(j.slot) else {
            enabled[i] = false;
            goals[i] = theta[i];
            continue;
        };
        // Position (3) and extended position (4) modes track the goal; the
        // other modes are not modelled and leave the joint limp.
        let on = d.torque_enabled() && matches!(d.operating_mode(), 3 | 4);
        if on {
            let goal = ticks_to_rad_f64(d.goal_position());
            let pv = d.table().value_at(addr::PROFILE_VELOCITY);
            j.cmd = if pv > 0 {
                let step = f64::from(pv) * VELOCITY_UNIT_RAD_S * dt;
                j.cmd + (goal - j.cmd).clamp(-step, step)
            } else {
                goal
            };
        } else {
            j.cmd = theta[i];
        }
        goals[i] = j.cmd;
        enabled[i] = on;
    }
    if st.body.step(goals, enabled, dt).is_err() {
        return;
    }
    let theta = st.body.joint_angles();
    let vel = st.body.joint_velocities();
    let tau = st.body.joint_torques();
    for (i, j) in st.joints.iter_mut().enumerate() {
        let Some(d) = st.buses[j.bus].devices_mut().get_mut(j.slot) else {
            continue;
        };
        write_present(d, theta[i], vel[i], tau[i]);
    }
}
