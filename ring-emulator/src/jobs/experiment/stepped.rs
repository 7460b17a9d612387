//! One run of an experiment as a sweep's job: its warm-up, steps and path
//! on a [`Runner`], the files it writes (`summary.json`, `timeseries.csv`,
//! `path.json`), and the reading back of those files for the experiment.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::runner::{Runner, StepAcc};
use super::{
    check, light, timeseries, CellPath, FailureOrder, Kind, Resolved, Row, StepResult, StepSchedule,
};
use crate::jobs::error::JobError;
use crate::jobs::guard::Guard;
use crate::jobs::sweep::{RunArgs, MAX_RECORD_BYTES};
use crate::measure::recorder::{mean_or_nan, physics_info};
use crate::measure::{mean_std, omega_mc_analytic};
use crate::output::{OutputDir, PhysicsInfo, SUMMARY_FILE};

/// The `summary.json` of one run of an experiment: what it ran, its steps
/// (keyed by their index, zero-padded, so that the sweep's table has a
/// column per step and figure, e.g. `steps.2.omega_mc`) and the path.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSummary {
    /// The experiment.
    pub experiment: Kind,
    /// The stepped quantity.
    pub param: String,
    /// failure: the order.
    pub order: Option<FailureOrder>,
    /// failure: the cells in the order they failed.
    pub failure_order: Option<Vec<u32>>,
    /// Cells in the ring.
    pub cells: usize,
    /// The preset's name.
    pub preset: String,
    /// Simulation mode's name.
    pub mode: String,
    /// The body model and its settings.
    pub physics: PhysicsInfo,
    /// Seed of the initial noise.
    pub seed: u64,
    /// Robot seconds simulated, the path run included.
    pub seconds: f64,
    /// Robot seconds simulated per wall second.
    pub real_time_factor: f64,
    /// The steps by index.
    pub steps: BTreeMap<String, StepResult>,
    /// wave-speed: the path, its points in `path.json`.
    pub path: Option<CellPath>,
}

/// `path.json`: the points of the wave-speed path.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathPoints {
    xs: Vec<f64>,
    ys: Vec<f64>,
    speeds: Vec<f64>,
    ring: Vec<[f64; 2]>,
}

impl PathPoints {
    fn of(p: &CellPath) -> Self {
        PathPoints {
            xs: p.xs.clone(),
            ys: p.ys.clone(),
            speeds: p.speeds.clone(),
            ring: p.ring.clone(),
        }
    }

    fn fill(&mut self, p: &mut CellPath) {
        p.xs = std::mem::take(&mut self.xs);
        p.ys = std::mem::take(&mut self.ys);
        p.speeds = std::mem::take(&mut self.speeds);
        p.ring = std::mem::take(&mut self.ring);
    }
}

/// One finished run, read back from its directory (its path with the
/// points of `path.json`).
pub(super) struct RunFiles {
    pub(super) summary: RunSummary,
    pub(super) rows: Vec<Row>,
}

pub(super) fn read_run(dir: &Path) -> Result<RunFiles, JobError> {
    use crate::output::read::{read_json, read_text};
    const WHAT: &str = "an experiment run's file";
    let mut summary: RunSummary = read_json(&dir.join(SUMMARY_FILE), MAX_RECORD_BYTES, WHAT)?;
    if let Some(path) = &mut summary.path {
        let mut points: PathPoints = read_json(&dir.join(PATH_FILE), MAX_RECORD_BYTES, WHAT)?;
        points.fill(path);
    }
    let file = dir.join(TIMESERIES_FILE);
    let rows = timeseries::read_timeseries(&file, &read_text(&file, MAX_RECORD_BYTES, WHAT)?)?;
    Ok(RunFiles { summary, rows })
}

/// A run's `path.json`.
const PATH_FILE: &str = "path.json";
/// The rows of `timeseries.csv`.
const TIMESERIES_FILE: &str = "timeseries.csv";

/// What one continuous run of an experiment gives.
struct RunPart {
    /// failure: the order in which its cells failed.
    cells: Option<Vec<u32>>,
    steps: Vec<StepResult>,
    rows: Vec<Row>,
    path: Option<CellPath>,
    /// Robot seconds it simulated.
    simulated: f64,
}

/// Runs one stepped run of a sweep (`args` with its `steps`), the `index`-th
/// of its experiment, writing its `summary.json`, `timeseries.csv` and,
/// for wave-speed, `path.json` into `dir` (a sweep's staging directory).
pub fn run_stepped(
    args: &RunArgs,
    steps: &StepSchedule,
    index: usize,
    guard: &Guard,
    dir: &Path,
) -> Result<(), JobError> {
    let spec = steps.spec(args, guard);
    let resolved = Resolved::new(&spec)?;
    let values = check(&resolved)?;
    let started = Instant::now();
    let part = run_one(&resolved, &values, index, steps.order)?;
    let wall = started.elapsed().as_secs_f64();
    let width = values.len().saturating_sub(1).to_string().len();
    let points = part.path.as_ref().map(PathPoints::of);
    let summary = RunSummary {
        experiment: spec.kind,
        param: spec.kind.param().to_string(),
        order: steps.order,
        failure_order: part.cells,
        cells: resolved.ring.params.cells as usize,
        preset: spec.base.preset.clone(),
        mode: resolved.mode.name().to_string(),
        physics: physics_info(&resolved.ring.body),
        seed: resolved.ring.seed,
        seconds: part.simulated,
        real_time_factor: part.simulated / wall.max(1e-9),
        steps: part
            .steps
            .into_iter()
            .map(|s| (format!("{:0width$}", s.step), s))
            .collect(),
        path: part.path,
    };
    let mut out = OutputDir::create(dir)?;
    timeseries::write_timeseries(&mut out, &part.rows)?;
    if let Some(points) = &points {
        out.write_json(PATH_FILE, points)?;
    }
    out.write_json(SUMMARY_FILE, &summary)?;
    guard.stop.check()?;
    out.commit()?;
    Ok(())
}

/// Run `run_idx` of `spec` (failure: in `order`): the warm-up, the steps
/// and, for wave-speed, the path.
fn run_one(
    spec: &Resolved<'_>,
    values: &[f64],
    run_idx: usize,
    order: Option<FailureOrder>,
) -> Result<RunPart, JobError> {
    let n = spec.ring.params.cells as usize;
    let cells = order.map(|o| o.cells(n, spec.ring.seed));
    let mut r = Runner::new(spec, run_idx)?;
    r.advance(spec.warmup_seconds, "warmup", -1, f64::NAN, None)?;
    let mut steps = Vec::with_capacity(values.len());
    for (i, &v) in values.iter().enumerate() {
        steps.push(run_step(&mut r, spec, i, v, order, cells.as_deref())?);
    }
    let mut path = None;
    if spec.kind == Kind::WaveSpeed && spec.path_max_seconds > 0.0 {
        path = Some(r.follow_cell(0, spec.path_max_seconds, values[values.len() - 1])?);
    }
    Ok(RunPart {
        cells,
        steps,
        rows: std::mem::take(&mut r.rows),
        path,
        simulated: r.ring.time_s(),
    })
}

/// One step of a run: the change, the settled half measured.
fn run_step(
    r: &mut Runner<'_>,
    spec: &Resolved<'_>,
    i: usize,
    v: f64,
    order: Option<FailureOrder>,
    cells: Option<&[u32]>,
) -> Result<StepResult, JobError> {
    let dt = f64::from(spec.ring.params.dt);
    let n = spec.ring.params.cells as usize;
    let mut p = spec.ring.params;
    match cells {
        Some(c) => {
            for &id in &c[..v as usize] {
                r.ring.set_torque(id as usize, false);
            }
            r.failed = v as usize;
        }
        None => {
            p.set(spec.kind.param(), v as f32)
                .map_err(|error| JobError::StepParam {
                    param: spec.kind.param(),
                    value: v,
                    error,
                })?;
            r.ring.set_params(p)?;
        }
    }
    let t0 = r.ring.time_s();
    let half = (spec.step_seconds / 2.0 / dt).round() * dt;
    r.advance(half, "step", i as i64, v, None)?;
    r.recorder.start_window();
    let (settled_from, centroid_from) =
        (r.ring.time_s(), light::centroid(r.ring.body().positions()));
    let mut acc = StepAcc::default();
    r.advance(
        spec.step_seconds - half,
        "step",
        i as i64,
        v,
        Some(&mut acc),
    )?;
    let w = r.recorder.window_summary();
    let drift = (spec.kind == Kind::Light).then(|| {
        let to = light::centroid(r.ring.body().positions());
        light::Drift::new(centroid_from, to, r.ring.time_s() - settled_from)
    });
    let pv = f64::from(r.ring.config().params.v);
    let ps = f64::from(r.ring.config().params.s);
    Ok(StepResult {
        step: i,
        param: spec.kind.param().to_string(),
        value: v,
        mode: order.map(|o| o.name().to_string()),
        t0,
        t1: r.ring.time_s(),
        omega_mc: w.map_or(f64::NAN, |w| w.omega_mc),
        omega_mc_std: mean_std(&acc.mc).1,
        omega_me: w.map_or(f64::NAN, |w| w.omega_me),
        omega_me_std: mean_std(&acc.me).1,
        omega_ce: w.map_or(f64::NAN, |w| w.omega_ce),
        omega_ce_std: w.map_or(f64::NAN, |w| w.omega_ce_std),
        omega_mc_analytic: omega_mc_analytic(pv, n, ps),
        lobes: acc.lobes() as u32,
        amplitude: mean_or_nan(&acc.amplitude),
        turning_distance: mean_or_nan(&acc.turning),
        drift,
    })
}
