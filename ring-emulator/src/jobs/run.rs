//! The main job: run a ring for a while, measure it as motion capture would,
//! and write `summary.json`, `trace.csv` (or `trace.parquet`), the
//! angular-velocity figure and the animation (and, asked for, `goals.csv`:
//! what the body was told).
//!
//! The trace holds the initial pose at t = 0 and, by default, a row at every
//! metric sample ([`TRACE_DT`] = [`SAMPLE_DT`]), so `loopy analyze` on it
//! reproduces the run's own summary exactly.
//!
//! Everything is written through [`OutputDir`], so a run that fails leaves no
//! file that looks like a result.

use std::path::Path;
use std::time::Instant;

use nalgebra::Point2;

use super::error::{metrics_at, JobError};
use super::guard::{check_seconds, Guard, Stop};
use super::memory;
use super::observer::{with_observer, Frame};
use crate::measure::recorder::{Measured, RecorderConfig, RunAbout};
use crate::measure::recovery::Recovery;
use crate::measure::{kernel_width, smooth, Recorder, Sample, SAMPLE_DT};
use crate::output::animation::{write_html, Animation};
use crate::output::budget::{check_summary, trace_file_stopped_note};
use crate::output::goals::check_goals;
use crate::output::plot::{omega_png, OmegaPlot, OmegaSeries};
use crate::output::trace::check_trace_file;
use crate::output::GoalsWriter;
use crate::output::{OutputDir, Summary, TraceLayout};
use crate::sim::faults::ticks::run_ticks;
use crate::sim::faults::{FaultInjector, FaultSchedule};
use crate::sim::{Mode, Ring, RingConfig, RingError};
use crate::world::WorldRecorder;

/// Robot seconds between rows of `trace.csv` by default: the metric
/// sampling, so the trace holds every sample the summary was made from.
pub const TRACE_DT: f64 = SAMPLE_DT;

/// The file of [`RunSpec::goals`].
pub(crate) const GOALS_FILE: &str = "goals.csv";

/// What to run.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The ring.
    pub ring: RingConfig,
    /// Fidelity or fast.
    pub mode: Mode,
    /// Name of the preset the parameters came from (for the summary).
    pub preset: String,
    /// Robot seconds to run.
    pub seconds: f64,
    /// Cells whose servo torque is off from the start.
    pub fail: Vec<u32>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Robot seconds between rows of `trace.csv` ([`TRACE_DT`] by default),
    /// rounded to whole ticks.
    pub trace_every: f64,
    /// The trace's format and cell stride (`trace.csv` of every cell by
    /// default).
    pub trace_layout: TraceLayout,
    /// The limits the run is held to.
    pub guard: Guard,
    /// Faults to inject (fidelity mode), each at its time.
    pub faults: FaultSchedule,
    /// Also write `goals.csv`: each body step's goals and torque flags.
    pub goals: bool,
}

/// Every trace row of a run, kept in memory: time, and per row one value
/// per cell, rows one after another (row-major, `rows x cells`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceColumns {
    /// Cells per row.
    pub cells: usize,
    /// Robot time of each row, s.
    pub t: Vec<f64>,
    /// World x of each cell, m.
    pub x: Vec<f64>,
    /// World y of each cell, m.
    pub y: Vec<f64>,
    /// Joint angle of each cell, rad.
    pub theta: Vec<f64>,
    /// The morphogens q_act, q_inh and q_pas of each cell, when asked for.
    pub morphogens: Option<[Vec<f64>; 3]>,
    /// The trace's sample columns after the cells (a world's contacts and
    /// obstacle poses; none without a world that acts on the body).
    pub sample_columns: Vec<String>,
    /// Their values, row by row (`rows x sample_columns.len()`).
    pub sample_values: Vec<f64>,
}

impl TraceColumns {
    /// Empty columns for `cells` cells, with the morphogens if `morphogens`.
    pub fn new(cells: usize, morphogens: bool) -> Self {
        TraceColumns {
            cells,
            morphogens: morphogens.then(Default::default),
            ..TraceColumns::default()
        }
    }

    /// Appends the ring's row now: what `trace.csv` gets, and the morphogens.
    pub fn push(&mut self, ring: &Ring) {
        let body = ring.body();
        self.t.push(ring.time_s());
        self.x.extend(body.positions().iter().map(|p| p.x));
        self.y.extend(body.positions().iter().map(|p| p.y));
        self.theta.extend_from_slice(body.joint_angles());
        WorldRecorder::push_sample_values(body, &mut self.sample_values);
        if let Some([act, inh, pas]) = &mut self.morphogens {
            for i in 0..ring.len() {
                let m = ring.morphogens(i);
                act.push(f64::from(m.act));
                inh.push(f64::from(m.inh));
                pas.push(f64::from(m.pas));
            }
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.t.len()
    }
}

/// A finished run.
#[derive(Debug)]
pub struct RunOutcome {
    /// What `summary.json` holds.
    pub summary: Summary,
    /// The metric samples over the whole run.
    pub samples: Vec<Sample>,
    /// Wall-clock seconds of the simulation loop.
    pub wall_s: f64,
    /// The body at the end (its world's contacts and obstacle poses).
    pub body: crate::body::Body,
}

/// A progress bar on stderr over `ticks` in the indicatif `template`, or a
/// hidden one when `on` is false.
pub(crate) fn progress_bar(on: bool, ticks: u64, template: &str) -> indicatif::ProgressBar {
    if !on {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(ticks);
    b.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Positions as plain arrays (for the trace).
pub(crate) fn as_arrays(pts: &[Point2<f64>], out: &mut Vec<[f64; 2]>) {
    out.clear();
    out.extend(pts.iter().map(|p| [p.x, p.y]));
}

/// The ring of `spec`, its failed servos off; refused first when it would
/// not fit in memory (`animation`: with `ring.html`'s frames).
pub fn build_ring(spec: &RunSpec, animation: bool) -> Result<Ring, JobError> {
    check_seconds("--seconds", spec.seconds, false)?;
    check_seconds("--trace-every", spec.trace_every, false)?;
    let mut ring = memory::new_ring(spec.ring.clone(), spec.mode, animation)?;
    let n = ring.len();
    for &id in &spec.fail {
        if id as usize >= n {
            return Err(JobError::Ring(RingError::NoSuchCell {
                what: "--fail",
                cell: id as usize,
                cells: n,
            }));
        }
        ring.set_torque(id as usize, false);
    }
    Ok(ring)
}

/// What the summary says besides the measurements; `trace_stopped` is
/// the robot time `trace.csv` stopped at for its size limit.
pub(crate) fn notes(spec: &RunSpec, ring: &Ring, trace_stopped: Option<f64>) -> Vec<String> {
    let mut notes = vec![
        "omega values are rad/s of robot time, counter-clockwise positive, means over the \
         settled second half of the run"
            .to_string(),
        "the paper's transport term moves the pattern towards lower cell index, i.e. \
         clockwise for a counter-clockwise ring, so omega_mc_analytic = -2 pi v / (N s)"
            .to_string(),
    ];
    let servo = ring.servo_errors();
    if !servo.is_zero() {
        notes.push(format!("servo bus errors: {}", servo.total()));
    }
    if let Some(q) = &spec.ring.qemu {
        notes.push(format!(
            "cells {:?} ran as firmware in QEMU {} ({})",
            q.cells,
            q.board.machine(),
            q.firmware.display()
        ));
    }
    if !spec.fail.is_empty() {
        notes.push(format!("servo torque off from the start: {:?}", spec.fail));
    }
    if let Some(t) = trace_stopped {
        let file = spec.trace_layout.format.file_name();
        notes.push(trace_file_stopped_note(
            file,
            t,
            spec.guard.max_output_bytes,
        ));
    }
    notes
}

/// Runs the ring and, if `out` is given, writes the results there.
pub fn run(spec: &RunSpec, out: Option<&Path>) -> Result<RunOutcome, JobError> {
    run_into(spec, out, None)
}

/// [`run`], also keeping every trace row in `columns` (refused before the
/// run, as `trace.csv` is, when estimated above the output limit).
pub fn run_into(
    spec: &RunSpec,
    out: Option<&Path>,
    mut columns: Option<&mut TraceColumns>,
) -> Result<RunOutcome, JobError> {
    let mut ring = build_ring(spec, out.is_some())?;
    let mut injector = FaultInjector::new(spec.faults.clone(), &mut ring, spec.seconds)?;
    let mut recovery = (!spec.faults.is_empty()).then(|| Recovery::new(&ring));
    let n = ring.len();
    let dt = f64::from(spec.ring.params.dt);
    let total_ticks = run_ticks(spec.seconds, spec.ring.params.dt).unwrap_or(0);
    let sample_every = ((SAMPLE_DT / dt).round() as u64).max(1);
    let trace_every = ((spec.trace_every / dt).round() as u64).max(1);
    let physics_every = spec.ring.physics_every();
    let limit = spec.guard.max_output_bytes;
    let trace_name = spec.trace_layout.format.file_name();
    let sample_columns = WorldRecorder::sample_columns(ring.body());
    if out.is_some() || columns.is_some() {
        let every = trace_every as f64 * dt;
        let cells = spec.trace_layout.cells(n)?;
        let rows = 1 + total_ticks / trace_every;
        let format = spec.trace_layout.format;
        check_trace_file(format, cells, &sample_columns, every, rows, limit)
            .map_err(crate::output::OutputError::TooLarge)?;
    }
    if out.is_some() {
        check_summary(spec.faults.faults().len(), limit)
            .map_err(crate::output::OutputError::TooLarge)?;
        if spec.goals {
            check_goals(n, total_ticks / physics_every, limit)
                .map_err(crate::output::OutputError::TooLarge)?;
        }
    }
    let mut dir = match out {
        Some(p) => Some(OutputDir::create(p)?),
        None => None,
    };
    let trace = match &mut dir {
        Some(d) => Some(d.trace_file(&spec.trace_layout, n, &sample_columns, limit)?),
        None => None,
    };
    let mut goals = match &mut dir {
        Some(d) if spec.goals => Some(
            GoalsWriter::new(d.create_file(GOALS_FILE)?, n)
                .map_err(|e| dir_error(GOALS_FILE, e))?,
        ),
        _ => None,
    };

    let window_tick = total_ticks / 2;
    let window_from = (window_tick * spec.ring.tick_ns()) as f64 * 1e-9;
    let mut recorder = Recorder::new(&RecorderConfig {
        cells: n,
        window_from,
        capacity: (total_ticks / sample_every + 2) as usize,
    })
    .map_err(metrics_at(0.0))?;
    // The animation is only written with an output directory.
    if dir.is_some() {
        let physics = crate::measure::recorder::physics_info(&spec.ring.body);
        let mut anim = Animation::new(
            format!("Loopy: {} cells, preset {}", n, spec.preset),
            format!("{} mode, {}", spec.mode.name(), physics.describe()),
        );
        if let Some(w) = ring.body().world() {
            anim = anim.in_world(crate::world::draw::scene(w.world()));
        }
        recorder = recorder.with_animation(anim);
    }
    let bar = progress_bar(
        spec.progress,
        total_ticks,
        "{spinner} robot time {msg} [{bar:30}] {percent}% eta {eta}",
    );

    let traced = trace.is_some();
    let mut world = ring.body().world().map(|_| WorldRecorder::new(ring.body()));
    if let Some(c) = &mut columns {
        c.sample_columns.clone_from(&sample_columns);
    }
    let started = Instant::now();
    let observed = with_observer(recorder, trace, trace_name, |observer| {
        // The initial pose, as the first sample and the first trace row.
        observer.send(Frame::initial(&ring, traced));
        if let Some(c) = &mut columns {
            c.push(&ring);
        }
        for tick in 1..=total_ticks {
            for fault in injector.apply_due(&mut ring)? {
                if let Some(r) = &mut recovery {
                    r.started(fault, &ring);
                }
            }
            ring.tick()?;
            if let Some(r) = &mut recovery {
                r.observe(&ring);
            }
            let sample = tick % sample_every == 0 || tick == total_ticks;
            let row = tick % trace_every == 0;
            if (sample || (row && traced))
                && !observer.send(Frame::of(&ring, sample, row && traced))
            {
                // The observer met an error; it comes back below.
                break;
            }
            if tick % physics_every == 0 {
                if let Some(w) = &mut world {
                    w.observe(ring.time_s(), physics_every as f64 * dt, ring.body());
                }
                if let Some(g) = &mut goals {
                    let (goal, on) = ring.body_input();
                    g.push(ring.time_s(), goal, on)
                        .map_err(|e| dir_error(GOALS_FILE, e))?;
                }
            }
            if row {
                if let Some(c) = &mut columns {
                    c.push(&ring);
                }
            }
            if tick % 4096 == 0 {
                spec.guard.stop.check()?;
                bar.set_position(tick);
                bar.set_message(format!("{:.0} s", ring.time_s()));
            }
        }
        Ok(())
    });
    let ((), recorder, trace) = observed?;
    let wall_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let mut measured = recorder.finish(RunAbout {
        preset: &spec.preset,
        params: crate::measure::recorder::params_map(&spec.ring.params),
        transport: crate::measure::recorder::transport(&spec.ring.params),
        mode: spec.mode.name(),
        seconds: spec.seconds,
        wall_s,
        link_errors: ring.link_errors(),
        servo_bus: ring.servo_errors(),
        physics: crate::measure::recorder::physics_info(&spec.ring.body),
        notes: notes(spec, &ring, trace.as_ref().and_then(|t| t.stopped_at())),
    });
    measured.summary.chemistry = Some(ring.chemistry());
    if let Some(w) = &world {
        measured.summary.world = w.finish(ring.body(), measured.summary.omega_ce);
        measured.summary.physics.world = Some(crate::world::WORLD_MODEL.to_string());
    }
    if let Some(r) = recovery {
        measured.summary.faults = r.finish(&ring);
    }
    if let Some(dir) = dir {
        if let Some(tr) = trace {
            tr.finish().map_err(|e| dir_error(trace_name, e))?;
        }
        if let Some(g) = goals {
            g.finish().map_err(|e| dir_error(GOALS_FILE, e))?;
        }
        let title = format!(
            "Loopy, {} cells, preset {}, v = {}",
            n, spec.preset, spec.ring.params.v
        );
        let source = format!("{} mode", spec.mode.name());
        let plot = omega_plot(&measured.summary, &measured.samples, title, &source);
        write_results(dir, &measured, &plot, &spec.guard.stop)?;
    }
    Ok(RunOutcome {
        summary: measured.summary,
        samples: measured.samples,
        wall_s,
        body: ring.body().clone(),
    })
}

/// A failed write of `file` (a streaming writer's I/O error).
pub(crate) fn dir_error(file: &'static str, e: std::io::Error) -> JobError {
    JobError::Output(crate::output::OutputError::Io {
        action: "write",
        path: file.into(),
        source: e,
    })
}

/// Writes `omega.png`, `ring.html` and `summary.json` of a measured run
/// and commits the directory, unless `stop` was asked for meanwhile.
pub(crate) fn write_results(
    mut dir: OutputDir,
    measured: &Measured,
    plot: &OmegaPlot,
    stop: &Stop,
) -> Result<(), JobError> {
    let png = dir.partial_path("omega.png")?;
    omega_png(&png, plot)?;
    if let Some(anim) = &measured.animation {
        let html = dir.partial_path("ring.html")?;
        write_html(&html, anim)?;
    }
    dir.write_json("summary.json", &measured.summary)?;
    stop.check()?;
    dir.commit()?;
    Ok(())
}

/// The angular-velocity figure of any measured motion: smoothed with the
/// paper's kernel (5 % of all samples), the analytic omega_mc beside the
/// measured ones. A recording's gaps break the lines: each stretch between
/// gaps is smoothed on its own.
pub(crate) fn omega_plot(
    summary: &Summary,
    samples: &[Sample],
    title: String,
    source: &str,
) -> OmegaPlot {
    let width = kernel_width(samples.len(), 0.05);
    let mut t = Vec::with_capacity(samples.len());
    let mut cols: [Vec<f64>; 4] = Default::default();
    let pick: [fn(&Sample) -> f64; 4] = [
        |s| s.omega_mc,
        |s| s.omega_me,
        |s| s.omega_ce,
        |s| s.omega_ce_std,
    ];
    for seg in segments(samples) {
        if !t.is_empty() {
            // A point of no value ends the line before the gap.
            t.push(seg[0].t);
            cols.iter_mut().for_each(|c| c.push(f64::NAN));
        }
        t.extend(seg.iter().map(|s| s.t));
        for (c, f) in cols.iter_mut().zip(pick) {
            c.extend(smooth(&seg.iter().map(f).collect::<Vec<_>>(), width));
        }
    }
    let [mc, me, ce, ce_std] = cols;
    OmegaPlot {
        title,
        caption: format!(
            "{source}; {}; smoothed with a centred 5 % rectangular kernel; ±σ across cells",
            summary.physics.describe()
        ),
        omega_mc: OmegaSeries::new(mc),
        omega_me: OmegaSeries::new(me),
        omega_ce: OmegaSeries::with_sigma(ce, ce_std),
        omega_mc_analytic: vec![summary.omega_mc_analytic; t.len()],
        t,
        ..OmegaPlot::default()
    }
}

/// The stretches of `samples` between gaps ([`Sample::gap_before`]).
fn segments(samples: &[Sample]) -> Vec<&[Sample]> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, s) in samples.iter().enumerate() {
        if s.gap_before && i > start {
            out.push(&samples[start..i]);
            start = i;
        }
    }
    if start < samples.len() {
        out.push(&samples[start..]);
    }
    out
}
