//! The main job: run a ring for a while, measure it as motion capture would,
//! and write `summary.json`, `trace.csv`, the angular-velocity figure and the
//! animation.
//!
//! Everything is written through [`OutputDir`], so a run that fails leaves no
//! file that looks like a result.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::time::Instant;

use cell_firmware::Params;
use nalgebra::Point2;

use crate::body::{BodyConfig, Friction, ServoModel};
use crate::metrics::{
    omega_mc_analytic, omega_mc_discrete, smooth_paper, turning_distance_to_regular, Sample,
    Tracker, TrackerConfig, WindowSummary,
};
use crate::output::animation::{write_html, Animation};
use crate::output::plot::{omega_png, OmegaPlot, OmegaSeries};
use crate::output::summary::{LinkErrors, PhysicsInfo, Summary, SCHEMA_VERSION};
use crate::output::{OutputDir, OutputError};
use crate::ring::{Mode, Ring, RingConfig, RingError};

/// Robot seconds between metric samples.
pub const SAMPLE_DT: f64 = 0.02;
/// Robot seconds between rows of `trace.csv`.
pub const TRACE_DT: f64 = 0.05;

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
    pub fail: Vec<u16>,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// Why a run failed.
#[derive(Debug)]
pub enum RunError {
    /// The ring could not be built or advanced.
    Ring(RingError),
    /// Writing a result failed.
    Output(OutputError),
    /// A setting that cannot work, explained.
    Invalid(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Ring(e) => write!(f, "{e}"),
            RunError::Output(e) => write!(f, "{e}"),
            RunError::Invalid(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for RunError {}

impl From<RingError> for RunError {
    fn from(e: RingError) -> Self {
        RunError::Ring(e)
    }
}

impl From<OutputError> for RunError {
    fn from(e: OutputError) -> Self {
        RunError::Output(e)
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
}

/// The parameters as a name -> value map, in the paper's names.
pub fn params_map(p: &Params) -> BTreeMap<String, f64> {
    let mut m: BTreeMap<String, f64> = Params::KEYS
        .iter()
        .filter_map(|k| p.get(k).map(|v| (k.to_string(), f64::from(v))))
        .collect();
    m.insert("cells".into(), f64::from(p.cells));
    m
}

/// How the physics model is named in summaries and captions.
pub fn physics_info(body: &BodyConfig) -> PhysicsInfo {
    PhysicsInfo {
        friction: match body.friction {
            Friction::Viscous => "viscous",
            Friction::Coulomb => "coulomb",
        }
        .into(),
        servo: match body.servo {
            ServoModel::Stiff => "stiff",
            ServoModel::TorqueLimited => "torque-limited",
        }
        .into(),
        link_length_m: body.link_length,
    }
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

/// Positions as plain arrays (for the trace and the animation).
fn as_arrays(pts: &[Point2<f64>], out: &mut Vec<[f64; 2]>) {
    out.clear();
    out.extend(pts.iter().map(|p| [p.x, p.y]));
}

/// Runs the ring and, if `out` is given, writes the results there.
pub fn run(spec: &RunSpec, out: Option<&Path>) -> Result<RunOutcome, RunError> {
    if !(spec.seconds.is_finite() && spec.seconds > 0.0) {
        return Err(RunError::Invalid(format!(
            "--seconds must be a positive number, got {}",
            spec.seconds
        )));
    }
    let mut ring = Ring::new(spec.ring.clone(), spec.mode)?;
    let n = ring.len();
    for &id in &spec.fail {
        if usize::from(id) >= n {
            return Err(RunError::Invalid(format!(
                "--fail: cell {id} does not exist in a ring of {n} cells"
            )));
        }
        ring.set_torque(usize::from(id), false);
    }
    let mut dir = match out {
        Some(p) => Some(OutputDir::create(p)?),
        None => None,
    };
    let mut trace = match &mut dir {
        Some(d) => Some(d.trace_writer("trace.csv", n)?),
        None => None,
    };

    let dt = f64::from(spec.ring.params.dt);
    let total_ticks = (spec.seconds / dt).round() as u64;
    let sample_every = ((SAMPLE_DT / dt).round() as u64).max(1);
    let trace_every = ((TRACE_DT / dt).round() as u64).max(1);
    let window_tick = total_ticks / 2;
    let mut tracker = Tracker::new(
        n,
        TrackerConfig {
            mode: None,
            capacity: (total_ticks / sample_every + 2) as usize,
        },
    )
    .map_err(|e| RunError::Invalid(e.to_string()))?;
    let physics = physics_info(&spec.ring.body);
    // The animation is only written with an output directory.
    let mut anim = dir.is_some().then(|| {
        Animation::new(
            format!("Loopy: {} cells, preset {}", n, spec.preset),
            format!("{} mode, {}", spec.mode.name(), physics.describe()),
        )
    });
    let bar = progress_bar(
        spec.progress,
        total_ticks,
        "{spinner} robot time {msg} [{bar:30}] {percent}% eta {eta}",
    );

    let mut pts = Vec::with_capacity(n);
    let mut turning = Vec::new();
    let mut closure = Vec::new();
    let started = Instant::now();
    for tick in 1..=total_ticks {
        ring.tick()?;
        if tick % sample_every == 0 || tick == total_ticks {
            let t = ring.time_s();
            let positions = ring.body().positions();
            tracker
                .push(t, positions)
                .map_err(|e| RunError::Invalid(format!("metrics at t = {t:.3} s: {e}")))?;
            if tick >= window_tick {
                if let Ok(d) = turning_distance_to_regular(positions) {
                    turning.push(d);
                }
                closure.push(ring.body().closure_offset());
            }
            if let Some(anim) = &mut anim {
                as_arrays(positions, &mut pts);
                anim.push(t, &pts, ring.body().joint_angles());
            }
        }
        if tick == window_tick {
            tracker.start_window();
        }
        if tick % trace_every == 0 {
            if let Some(tr) = &mut trace {
                as_arrays(ring.body().positions(), &mut pts);
                tr.push(ring.time_s(), &pts, ring.body().joint_angles())
                    .map_err(|e| RunError::Invalid(format!("writing trace.csv failed: {e}")))?;
            }
        }
        if tick % 4096 == 0 {
            bar.set_position(tick);
            bar.set_message(format!("{:.0} s", ring.time_s()));
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let samples: Vec<Sample> = tracker.series().copied().collect();
    let window = tracker.window_summary();
    let lobes = settled_lobes(&samples, spec.seconds / 2.0);
    let p = &spec.ring.params;
    let (v, s) = (f64::from(p.v), f64::from(p.s));
    let errors = ring.link_errors();
    let mut notes = vec![
        "omega values are rad/s of robot time, counter-clockwise positive, means over the \
         settled second half of the run"
            .to_string(),
        "the paper's transport term moves the pattern towards lower cell index, i.e. \
         clockwise for a counter-clockwise ring, so omega_mc_analytic = -2 pi v / (N s)"
            .to_string(),
    ];
    if errors.servo_errors > 0 {
        notes.push(format!("servo bus errors: {}", errors.servo_errors));
    }
    if let Some(q) = &spec.ring.qemu {
        notes.push(format!(
            "cells {:?} ran as Cortex-M4F firmware in QEMU ({})",
            q.cells,
            q.firmware.display()
        ));
    }
    if !spec.fail.is_empty() {
        notes.push(format!("servo torque off from the start: {:?}", spec.fail));
    }
    let rot = Rotation::new(v, n, s, lobes, window);
    let summary = Summary {
        cells: n as u32,
        preset: spec.preset.clone(),
        params: params_map(p),
        seconds: spec.seconds,
        mode: spec.mode.name().to_string(),
        lobes: lobes as u32,
        omega_mc_analytic: rot.omega_mc_analytic,
        omega_mc_discrete: rot.omega_mc_discrete,
        omega_mc: rot.omega_mc,
        omega_me: rot.omega_me,
        omega_ce: rot.omega_ce,
        turning_distance: mean_or_nan(&turning),
        real_time_factor: spec.seconds / wall_s.max(1e-9),
        link_errors: LinkErrors {
            crc: errors.crc,
            framing: errors.framing,
            bad_values: errors.bad_values,
            dropped_bytes: errors.dropped_bytes,
            timeouts: errors.timeouts,
        },
        physics,
        closure_offset_rad: mean_or_nan(&closure),
        schema_version: SCHEMA_VERSION,
        notes,
    };

    if let (Some(mut dir), Some(anim)) = (dir, anim) {
        if let Some(tr) = trace {
            tr.finish()
                .map_err(|e| RunError::Invalid(format!("writing trace.csv failed: {e}")))?;
        }
        let png = dir.partial_path("omega.png")?;
        omega_png(&png, &omega_plot(&summary, &samples, spec))?;
        let html = dir.partial_path("ring.html")?;
        write_html(&html, &anim)?;
        dir.write_json("summary.json", &summary)?;
        dir.commit()?;
    }
    Ok(RunOutcome {
        summary,
        samples,
        wall_s,
    })
}

/// The mean of `x`, NaN when empty (an unmeasured value, not zero).
pub fn mean_or_nan(x: &[f64]) -> f64 {
    if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// The summary's rotation fields: the analytic and discrete omega_mc for
/// `lobes`, and the measured window means (NaN when there is no window).
pub struct Rotation {
    /// The paper's 2 pi v / (N s), signed as the module docs say.
    pub omega_mc_analytic: f64,
    /// The central difference's phase speed for `lobes` (0 without lobes).
    pub omega_mc_discrete: f64,
    /// Measured, rad/s.
    pub omega_mc: f64,
    /// Measured, rad/s.
    pub omega_me: f64,
    /// Measured, rad/s.
    pub omega_ce: f64,
}

impl Rotation {
    /// From the ring's `v`, `n`, `s`, its settled lobe count and window.
    pub fn new(v: f64, n: usize, s: f64, lobes: usize, window: Option<WindowSummary>) -> Self {
        Rotation {
            omega_mc_analytic: omega_mc_analytic(v, n, s),
            omega_mc_discrete: if lobes > 0 {
                omega_mc_discrete(v, n, s, lobes)
            } else {
                0.0
            },
            omega_mc: window.map_or(f64::NAN, |w| w.omega_mc),
            omega_me: window.map_or(f64::NAN, |w| w.omega_me),
            omega_ce: window.map_or(f64::NAN, |w| w.omega_ce),
        }
    }
}

/// The most common lobe count over the samples after `from` seconds (ties:
/// fewer lobes).
pub fn settled_lobes(samples: &[Sample], from: f64) -> usize {
    most_common_lobes(samples.iter().filter(|s| s.t >= from).map(|s| s.lobes))
}

/// The most common of the lobe counts `lobes` (ties: fewer lobes; counts
/// above 63 are taken as 63; 0 when there are none).
pub fn most_common_lobes(lobes: impl IntoIterator<Item = usize>) -> usize {
    let mut counts = [0usize; 64];
    for l in lobes {
        counts[l.min(63)] += 1;
    }
    counts
        .iter()
        .enumerate()
        .max_by_key(|&(k, c)| (*c, std::cmp::Reverse(k)))
        .map_or(0, |(k, _)| k)
}

fn omega_plot(summary: &Summary, samples: &[Sample], spec: &RunSpec) -> OmegaPlot {
    let t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let pick = |f: fn(&Sample) -> f64| smooth_paper(&samples.iter().map(f).collect::<Vec<_>>());
    OmegaPlot {
        title: format!(
            "Loopy, {} cells, preset {}, v = {}",
            summary.cells, spec.preset, spec.ring.params.v
        ),
        caption: format!(
            "{} mode; {}; smoothed with a centred 5 % rectangular kernel; ±σ across cells",
            spec.mode.name(),
            summary.physics.describe()
        ),
        omega_mc: OmegaSeries::new(pick(|s| s.omega_mc)),
        omega_me: OmegaSeries::new(pick(|s| s.omega_me)),
        omega_ce: OmegaSeries::with_sigma(pick(|s| s.omega_ce), pick(|s| s.omega_ce_std)),
        omega_mc_analytic: vec![summary.omega_mc_analytic; t.len()],
        t,
        ..OmegaPlot::default()
    }
}
