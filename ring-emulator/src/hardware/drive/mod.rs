//! `loopy drive`: the host runs the cells in fast mode (the ring kernel
//! `cell_firmware::step_ring`, as `Mode::Fast` does) and drives real
//! Dynamixel servos over one or more serial ports.
//!
//! Each control cycle advances the chemistry to the present robot time,
//! writes every goal position with one SYNC_WRITE per port and reads every
//! present position with one FAST_SYNC_READ per port (SYNC_READ if the
//! servos do not answer fast reads). The ports are served in parallel.
//!
//! The metrics and `trace.csv` come from the present positions: the joint
//! angles are what the servos report, and the world positions are a
//! reconstruction, the stiff body model ([`Body`]) stepped with the present
//! angles as goals (nearest closed shape, placed on the floor by the
//! friction model). On hardware they are the robot's own estimate, not a
//! motion-capture measurement; `summary.json` says so in its notes.
//!
//! Safe start: scan every port (broadcast PING, then single PINGs for the
//! missing IDs), check that every ID 0..N-1 answers once with an
//! XM430-W210 model number, set position mode and the position limits
//! (EEPROM, written with torque off and only if different), set the
//! profile velocity limit, write goal = present, torque on, then ramp the
//! goals from the present shape to the chemistry's shape. Safe stop (end of
//! the run, Ctrl-C): hold the last goals with torque on, or turn torque off
//! if so configured.

mod bringup;
mod config;
mod error;
mod fallback;
mod port;
mod schedule;
mod stats;

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use cell_firmware::{CellConfig, Params};

pub use config::{
    DriveConfig, OnStop, ReadMode, BAUD_MAX, BAUD_MIN, CYCLE_MS_MAX, JOINT_LIMIT_MAX,
    MARGIN_US_MAX, PROFILE_VELOCITY_MAX, RETRIES_MAX,
};
pub use error::{ConfigError, DriveError};
pub use fallback::{Next, ReadFallback, Switch};
pub use schedule::{experiment_schedule, Change, Step, StepError};
pub use stats::DriveStats;

use crate::body::{Body, BodyConfig, ServoModel};
use crate::jobs::Stop;
use crate::measure::recorder::{
    params_map, physics_info, transport, Measured, RecorderConfig, RunAbout,
};
use crate::measure::{Recorder, Sample, SAMPLE_DT};
use crate::output::animation::{write_html, Animation};
use crate::output::budget::trace_stopped_note;
use crate::output::summary::MODE_ROBOT;
use crate::output::{LinkErrors, OutputDir, Summary, TraceWriter};
use crate::sim::servo::ticks_to_rad_f64;
use crate::sim::RingChemistry;
use port::{bus_cycle, Port, PortCycle};

/// A finished drive.
#[derive(Debug)]
pub struct DriveOutcome {
    /// As in `summary.json`.
    pub summary: Summary,
    /// As in `hardware.json`.
    pub stats: DriveStats,
    /// The metric samples.
    pub samples: Vec<Sample>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The chemistry of the cells on the host, with the schedule of changes.
struct Cells {
    chem: RingChemistry,
    params: Params,
    schedule: Vec<Step>,
    next_step: usize,
    /// Steps taken before the robot moved.
    prerun: u64,
    dt: f64,
}

impl Cells {
    fn new(cfg: &DriveConfig) -> Result<Cells, DriveError> {
        let configs: Vec<CellConfig> = (0..cfg.params.cells)
            .map(|id| cfg.cell_config(id))
            .collect();
        let mut schedule = cfg.schedule.clone();
        schedule.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        let dt = f64::from(cfg.params.dt);
        let mut cells = Cells {
            chem: RingChemistry::new(&configs),
            params: cfg.params,
            schedule,
            next_step: 0,
            prerun: (cfg.prerun_s / dt).round() as u64,
            dt,
        };
        for _ in 0..cells.prerun {
            cells
                .chem
                .step(&cells.params, &[])
                .map_err(DriveError::Chemistry)?;
        }
        Ok(cells)
    }

    /// Steps the chemistry up to robot time `t` (after the ramp), applying
    /// the scheduled changes on the way; returns the torque changes.
    fn advance_to(
        &mut self,
        t: f64,
        stats: &mut DriveStats,
        log: &dyn Fn(&str),
    ) -> Result<Vec<(Vec<u16>, bool)>, DriveError> {
        let mut torque = Vec::new();
        let target = self.prerun + (t / self.dt).floor() as u64;
        while self.chem.steps() < target {
            let tc = (self.chem.steps() - self.prerun) as f64 * self.dt;
            while self.next_step < self.schedule.len() && self.schedule[self.next_step].at_s <= tc {
                let st = &self.schedule[self.next_step];
                self.next_step += 1;
                stats.applied_steps.push((tc, st.change.to_string()));
                log(&format!("t = {tc:.2} s: {}", st.change));
                match &st.change {
                    Change::Param(k, v) => {
                        self.params.set(k, *v).map_err(|error| DriveError::Step {
                            key: k.clone(),
                            error,
                        })?
                    }
                    Change::TorqueOff(ids) => torque.push((ids.clone(), false)),
                    Change::TorqueOn(ids) => torque.push((ids.clone(), true)),
                }
            }
            self.chem
                .step(&self.params, &[])
                .map_err(DriveError::Chemistry)?;
        }
        Ok(torque)
    }
}

/// Adds one cycle's port results to the statistics; returns how many
/// readings were missing.
fn count_cycle(stats: &mut DriveStats, res: &[PortCycle]) -> usize {
    stats::note_events(stats, res);
    let mut missing = 0;
    for r in res {
        stats.errors += r.errors;
        stats.retries += r.retries;
        stats.retry_successes += r.retry_ok;
        stats.write_errors += u64::from(r.write_error);
        stats.fast_read_fallback |= r.fell_back;
        stats.fallbacks += u64::from(r.fell_back);
        stats.back_to_fast += u64::from(r.back_to_fast);
        missing += r.failed_cells.len();
        for &cell in &r.failed_cells {
            *stats.errors_per_id.entry(cell).or_default() += 1;
        }
    }
    missing
}

/// What the control loop measures and writes as it goes.
struct Watch {
    body: Body,
    recorder: Recorder,
    trace: Option<TraceWriter<BufWriter<File>>>,
    theta: Vec<f64>,
    /// Every joint of the shape reconstruction is enabled.
    enabled: Vec<bool>,
    last_good: Vec<i32>,
    last_sample_t: f64,
    last_trace_t: f64,
    trace_every: f64,
    last_body_t: f64,
    pts: Vec<[f64; 2]>,
}

impl Watch {
    /// The present readings of a cycle at robot time `t`: the world shape
    /// reconstructed from them, sampled and traced.
    fn update(&mut self, t: f64, present: &mut [Option<i32>]) -> Result<(), DriveError> {
        for (i, p) in present.iter_mut().enumerate() {
            if let Some(v) = p.take() {
                self.last_good[i] = v;
            }
            self.theta[i] = ticks_to_rad_f64(self.last_good[i]);
        }
        if t > self.last_body_t {
            self.body
                .step(&self.theta, &self.enabled, t - self.last_body_t)
                .map_err(DriveError::Body)?;
            self.last_body_t = t;
        }
        if t - self.last_sample_t >= SAMPLE_DT {
            self.recorder
                .sample(t, self.body.positions(), &self.theta)
                .map_err(|error| DriveError::Metrics { t, error })?;
            self.recorder.closure_offset(self.body.closure_offset());
            self.last_sample_t = t;
        }
        if t - self.last_trace_t >= self.trace_every {
            if let Some(tr) = &mut self.trace {
                self.pts.clear();
                self.pts
                    .extend(self.body.positions().iter().map(|q| [q.x, q.y]));
                tr.push(t, &self.pts, &self.theta)
                    .map_err(|e| DriveError::Output(trace_error(e)))?;
            }
            self.last_trace_t = t;
        }
        Ok(())
    }
}

fn trace_error(e: std::io::Error) -> crate::output::OutputError {
    crate::output::OutputError::Io {
        action: "write",
        path: "trace.csv".into(),
        source: e,
    }
}

/// The servos and the readings the ramp left in `present`.
struct Robot<'a> {
    ports: &'a mut [Port],
    present: Vec<Option<i32>>,
}

/// The run after the ramp: cycles until `cfg.seconds` of robot time or a
/// stop; returns the robot time reached.
fn control_loop(
    cfg: &DriveConfig,
    robot: Robot<'_>,
    cells: &mut Cells,
    watch: &mut Watch,
    stats: &mut DriveStats,
    stop: &Stop,
    log: &dyn Fn(&str),
) -> Result<f64, DriveError> {
    let n = cfg.params.cells as usize;
    let cycle_wall = Duration::from_secs_f64(cfg.cycle_ms / 1000.0);
    let mut goals = vec![0u32; n];
    let Robot { ports, mut present } = robot;
    let mut cycle_ms: Vec<f64> = Vec::new();
    let mut last_log = Instant::now();
    let run_t0 = Instant::now();
    loop {
        let t = (run_t0.elapsed().as_secs_f64() * cfg.time_scale).min(cfg.seconds);
        let interrupted = stop.requested().is_some();
        for (ids, on) in cells.advance_to(t, stats, log)? {
            bringup::set_torque(ports, &ids, on, stats);
        }
        stats.clamped_goals += cells.chem.goal_ticks(&cfg.limits, &mut goals);
        let c0 = Instant::now();
        let res = bus_cycle(ports, &goals, &mut present, cfg.retries);
        cycle_ms.push(c0.elapsed().as_secs_f64() * 1e3);
        stats.cycles += 1;
        let missing = count_cycle(stats, &res);
        if missing > 0 {
            stats.cycles_with_missing += 1;
            stats.last_missing_s = Some(t);
            if missing == n {
                stats.cycles_all_missing += 1;
            }
        }
        watch.update(t, &mut present)?;
        if last_log.elapsed() >= Duration::from_secs(5) {
            last_log = Instant::now();
            log(&format!(
                "t = {t:.1} s robot, {} cycles, lobes {}, errors {} (timeouts {})",
                stats.cycles,
                watch.recorder.tracker().last().lobes,
                stats.errors.total(),
                stats.errors.timeouts
            ));
        }
        if interrupted || t >= cfg.seconds {
            stats.interrupted = interrupted;
            stats.wall_s = run_t0.elapsed().as_secs_f64();
            stats.robot_s = t;
            stats.set_cycle_times(&cycle_ms);
            return Ok(t);
        }
        if let Some(w) = cycle_wall.checked_sub(c0.elapsed()) {
            std::thread::sleep(w);
        }
    }
}

/// The summary's remarks on a robot run; `trace_stopped` is the robot
/// time `trace.csv` stopped at for its size limit.
fn notes(cfg: &DriveConfig, stats: &DriveStats, trace_stopped: Option<f64>) -> Vec<String> {
    let mut notes = vec![
        "robot run (loopy drive): joint angles are the servos' present positions; world \
         positions are reconstructed from them with the stiff body model (nearest closed \
         shape, placed by the friction model), not measured"
            .to_string(),
        "omega values are rad/s of robot time, counter-clockwise positive, means over the \
         second half of the run"
            .to_string(),
        format!(
            "servo bus: {} readings failed ({} timeouts), {} retries, {} cycles with a missing \
             reading; see hardware.json",
            stats.errors.total(),
            stats.errors.timeouts,
            stats.retries,
            stats.cycles_with_missing
        ),
    ];
    if cfg.prerun_s > 0.0 {
        notes.push(format!(
            "the chemistry was computed {} s ahead before the robot moved",
            cfg.prerun_s
        ));
    }
    if !cfg.fail.is_empty() {
        notes.push(format!("servo torque off from the start: {:?}", cfg.fail));
    }
    if stats.interrupted {
        notes.push("stopped early (Ctrl-C)".into());
    }
    if let Some(t) = trace_stopped {
        notes.push(trace_stopped_note(t, cfg.max_output_bytes));
    }
    if cfg.time_scale != 1.0 {
        notes.push(format!(
            "robot time ran {}x faster than wall time (emulated robot)",
            cfg.time_scale
        ));
    }
    notes
}

/// Writes `trace.csv`, `ring.html`, `hardware.json` and `summary.json`.
fn write_files(
    mut dir: OutputDir,
    trace: Option<TraceWriter<BufWriter<File>>>,
    measured: &Measured,
    stats: &DriveStats,
) -> Result<Vec<PathBuf>, DriveError> {
    if let Some(tr) = trace {
        tr.finish()
            .map_err(|e| DriveError::Output(trace_error(e)))?;
    }
    if let Some(anim) = &measured.animation {
        write_html(&dir.partial_path("ring.html")?, anim)?;
    }
    dir.write_json("hardware.json", stats)?;
    dir.write_json("summary.json", &measured.summary)?;
    Ok(dir.commit()?)
}

/// Runs the robot until `seconds` of robot time have passed or `stop` is
/// set (Ctrl-C), then holds it (or turns torque off) and writes the results.
pub fn drive(cfg: &DriveConfig, stop: &Stop) -> Result<DriveOutcome, DriveError> {
    cfg.validate()?;
    let verbose = cfg.verbose;
    let log = move |s: &str| {
        if verbose {
            eprintln!("{s}");
        }
    };
    let n = cfg.params.cells as usize;
    let mut dir = match &cfg.out {
        Some(p) => Some(OutputDir::create(p)?),
        None => None,
    };
    let mut ports = cfg
        .ports
        .iter()
        .zip(cfg.port_cells())
        .map(|(p, cells)| {
            let base = if cfg.cells_per_bus.is_some() {
                cells.start
            } else {
                0
            };
            Port::open(p, base, cfg)
        })
        .collect::<Result<Vec<_>, _>>()?;
    bringup::scan(&mut ports, cfg, &log)?;
    let mut stats = DriveStats {
        ports: cfg.ports.clone(),
        ids_per_port: ports.iter().map(|p| p.ids.clone()).collect(),
        first_cell_per_port: match cfg.cells_per_bus {
            Some(_) => ports.iter().map(|p| p.base).collect(),
            None => Vec::new(),
        },
        failed_servos: cfg.fail.clone(),
        on_stop: cfg.on_stop.name().into(),
        ..DriveStats::default()
    };
    for p in &ports {
        log(&format!(
            "{}: servos {:?} (cells from {})",
            p.name, p.ids, p.base
        ));
    }
    bringup::setup(&mut ports, cfg, &mut stats)?;
    let start = bringup::read_start(&mut ports, n, &mut stats, &log)?;
    let mut cells = Cells::new(cfg)?;
    let mut goals = vec![0u32; n];
    stats.clamped_goals += cells.chem.goal_ticks(&cfg.limits, &mut goals);
    bringup::take_over(&mut ports, cfg, &start)?;
    log(&format!(
        "torque on ({} servos, {} off); ramp {} s",
        n - cfg.fail.len(),
        cfg.fail.len(),
        cfg.ramp_s
    ));
    let mut present = vec![None; n];
    bringup::ramp(
        &mut ports,
        cfg,
        &start,
        &goals,
        &mut present,
        stop,
        &mut stats,
    );

    let body_cfg = BodyConfig {
        servo: ServoModel::Stiff,
        ..BodyConfig::default()
    };
    let recorder = Recorder::new(&RecorderConfig {
        cells: n,
        window_from: cfg.seconds / 2.0,
        capacity: (cfg.seconds / SAMPLE_DT) as usize + 2,
    })
    .map_err(|error| DriveError::Metrics { t: 0.0, error })?;
    let trace = match &mut dir {
        Some(d) => Some(
            d.trace_writer("trace.csv", n)?
                .with_limit(cfg.max_output_bytes),
        ),
        None => None,
    };
    let mut watch = Watch {
        body: Body::circle(n, body_cfg.clone()).map_err(DriveError::Body)?,
        recorder: recorder.with_animation(Animation::new(
            format!("Loopy robot: {n} servos, preset {}", cfg.preset),
            "present positions; world positions reconstructed with the stiff body model",
        )),
        trace,
        theta: vec![0.0; n],
        enabled: vec![true; n],
        last_good: start,
        last_sample_t: f64::NEG_INFINITY,
        last_trace_t: f64::NEG_INFINITY,
        trace_every: cfg.trace_every_s,
        last_body_t: 0.0,
        pts: Vec::with_capacity(n),
    };
    let robot = Robot {
        ports: &mut ports,
        present,
    };
    let t = control_loop(cfg, robot, &mut cells, &mut watch, &mut stats, stop, &log)?;

    // Safe stop.
    if cfg.on_stop == OnStop::TorqueOff {
        stats.torque_off_unconfirmed = bringup::torque_off_confirmed(&mut ports)?;
        if !stats.torque_off_unconfirmed.is_empty() {
            eprintln!(
                "warning: torque-off not confirmed by servos {:?}: switch their power off",
                stats.torque_off_unconfirmed
            );
        }
    }
    stats.read_mode = if ports.iter().all(|p| p.reads.fast()) {
        "fast"
    } else if ports.iter().all(|p| !p.reads.fast()) {
        "sync"
    } else {
        "mixed"
    }
    .into();
    let measured = watch.recorder.finish(RunAbout {
        preset: &cfg.preset,
        params: params_map(&cells.params),
        transport: transport(&cells.params),
        mode: MODE_ROBOT,
        seconds: t,
        wall_s: stats.wall_s,
        link_errors: LinkErrors::default(),
        servo_bus: stats.errors,
        physics: physics_info(&body_cfg),
        notes: notes(
            cfg,
            &stats,
            watch.trace.as_ref().and_then(|t| t.stopped_at()),
        ),
    });
    let mut measured = measured;
    measured.summary.servo_alerts = stats.servo_alerts.clone();
    let files = match dir {
        Some(dir) => write_files(dir, watch.trace, &measured, &stats)?,
        None => Vec::new(),
    };
    Ok(DriveOutcome {
        summary: measured.summary,
        stats,
        samples: measured.samples,
        files,
    })
}
