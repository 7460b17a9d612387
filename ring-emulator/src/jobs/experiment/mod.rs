//! The paper's experiments, each one continuous run whose parameter
//! steps live while the ring keeps going, as on the robot. Each is a
//! built-in sweep (`jobs::sweep`): its runs (failure: one per order) run
//! side by side with `run_sweep`, resume after a stop, and are gathered
//! into the sweep's table; the experiment's files are drawn from the runs'.
//!
//!
//! - `wave-speed`: v = -2, -1, 0, 1, 2 at beta = 225;
//! - `lobe-size`: beta = 100, 225, 300, 500;
//! - `lobe-count`: gamma_act = 0.4, 0.9, 1.3;
//! - `failure`: servo torque turned off one cell more per step, 0 to N
//!   failed, once in sequence around the chain and once in seeded random
//!   order (two continuous runs from the same start);
//! - `light`: k_light = -0.004 to 0.004 with every cell reading a linear
//!   light gradient along +x ([`light`]); each step also gives the
//!   centroid's drift. The gains are small because the production they
//!   add to is: at |alpha + k_light I| of about 0.0025 the calibrated
//!   3-lobe ring stops making lobes (docs/calibration.md, "Light").
//!
//! Every run starts with a warm-up at the base parameters (the preset, plus
//! beta = 225 for wave-speed), because the 3-lobe pattern needs about 250 s
//! of robot time to grow out of the initial noise. The warm-up is not a step
//! and is left out of `steps.json` and the figures (it is in
//! `timeseries.csv`, phase `warmup`).
//!
//! Per step, over its settled second half:
//! - `omega_mc`, `omega_me`, `omega_ce`: exact window means from the
//!   tracker's unwrapped angles (rad/s, CCW positive);
//! - `omega_ce_std`: std across cells of each cell's mean rotation rate;
//! - `omega_mc_std`, `omega_me_std`: the pattern has no per-cell value, so
//!   these are the std over time of the 0.5 s block means;
//! - `lobes`: the most common lobe count of the samples, `amplitude` its mean
//!   RMS exterior-angle deviation, `turning_distance` the mean distance to
//!   the regular N-gon (sampled every 0.5 s).
//!
//! Sign: the paper's transport term moves the pattern towards lower cell
//! index, so `omega_mc` is negative for v > 0 here; the paper's figures show
//! the mirror image.
pub mod light;
pub mod morphospace;
mod plots;
mod runner;
mod timeseries;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::error::JobError;
use super::guard::{check_seconds, Guard};
use super::sweep::{
    run_spec, run_sweep, Job, RunArgs, SweepError, SweepOptions, SweepRun, SweepSpec,
    MAX_RECORD_BYTES,
};
use crate::body::{Friction, ServoModel};
use crate::measure::recorder::{mean_or_nan, params_map, physics_info};
use crate::measure::{mean_std, omega_mc_analytic};
use crate::output::budget::{check_rows, Remedy, TIMESERIES_ROW_BYTES};
use crate::output::{OutputDir, PhysicsInfo, SUMMARY_FILE};
use crate::sim::{Mode, RingConfig};
use morphospace::Shard;
use runner::{Runner, StepAcc};

/// Robot seconds between tracker samples (the same as a run's).
pub use crate::measure::SAMPLE_DT;
/// Robot seconds per row of `timeseries.csv` (block means of the samples).
pub const BLOCK_DT: f64 = 0.5;
/// Shortest step: ten blocks of [`BLOCK_DT`], so that its settled half
/// holds five.
pub const MIN_STEP_SECONDS: f64 = 10.0 * BLOCK_DT;
/// Default robot seconds per step (the paper's five minutes).
pub const DEFAULT_STEP_SECONDS: f64 = 300.0;
/// Default warm-up before the first step.
pub const DEFAULT_WARMUP_SECONDS: f64 = 300.0;
/// Default cap on the path run after the wave-speed steps.
pub const DEFAULT_PATH_MAX_SECONDS: f64 = 3600.0;

/// One of the paper's experiments, named `"wave-speed"`, ... (strum's,
/// and serde's in `args.json`).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[strum(serialize_all = "kebab-case")]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Steps in the wave speed v.
    WaveSpeed,
    /// Steps in beta (lobe size).
    LobeSize,
    /// Steps in gamma_act (lobe count).
    LobeCount,
    /// Servo torque off one cell more per step.
    Failure,
    /// Steps in the light gain k_light under a light gradient.
    Light,
}

impl Kind {
    /// The command-line name, e.g. `"wave-speed"` (strum's).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The stepped quantity: a parameter name, or `"failed"` (cells whose
    /// torque is off).
    pub fn param(self) -> &'static str {
        match self {
            Kind::WaveSpeed => "v",
            Kind::LobeSize => "beta",
            Kind::LobeCount => "gamma_act",
            Kind::Failure => "failed",
            Kind::Light => "k_light",
        }
    }

    /// The paper's schedule for a ring of `cells`.
    pub fn default_values(self, cells: u32) -> Vec<f64> {
        match self {
            Kind::WaveSpeed => vec![-2.0, -1.0, 0.0, 1.0, 2.0],
            Kind::LobeSize => vec![100.0, 225.0, 300.0, 500.0],
            Kind::LobeCount => vec![0.4, 0.9, 1.3],
            Kind::Failure => (0..=cells).map(f64::from).collect(),
            Kind::Light => vec![-0.004, -0.002, -0.001, 0.0, 0.001, 0.002, 0.004],
        }
    }

    /// What the experiment sets on top of the preset before any user
    /// override, as parameter overrides: beta = 225 for wave-speed (the
    /// paper's value).
    pub fn base_params(self) -> &'static [(&'static str, f64)] {
        match self {
            Kind::WaveSpeed => &[("beta", 225.0)],
            _ => &[],
        }
    }

    /// The physics the paper's result needs by default: Coulomb friction and
    /// torque-limited servos for the failure experiment (see docs/physics.md),
    /// viscous friction and stiff servos (the `loopy run` default) otherwise.
    pub fn default_physics(self) -> (Friction, ServoModel) {
        match self {
            Kind::Failure => (Friction::Coulomb, ServoModel::TorqueLimited),
            _ => (Friction::Viscous, ServoModel::Stiff),
        }
    }
}

/// Order in which the failure experiment turns servos off, named
/// `"sequential"` or `"random"` (strum's, and serde's).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[strum(serialize_all = "kebab-case")]
#[serde(rename_all = "kebab-case")]
pub enum FailureOrder {
    /// Cells 0, 1, 2, ... around the chain.
    Sequential,
    /// A random permutation seeded by the ring's seed.
    Random,
}

impl FailureOrder {
    /// `"sequential"` or `"random"` (strum's).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The order in which the `n` cells fail.
    pub fn cells(self, n: usize, seed: u64) -> Vec<u32> {
        let mut ids: Vec<u32> = (0..n as u32).collect();
        if self == FailureOrder::Random {
            fastrand::Rng::with_seed(seed ^ 0x6661_696c_7572_6521).shuffle(&mut ids);
        }
        ids
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct ExperimentSpec {
    /// Which experiment.
    pub kind: Kind,
    /// The run at its base parameters (the warm-up runs at these): the
    /// ring, the preset and its overrides, the mode, the body, the world,
    /// the seed. Its `seconds` and `steps` are set from the schedule.
    pub base: RunArgs,
    /// The stepped values; `None` for the paper's schedule. For `failure`
    /// these are failed counts, non-decreasing whole numbers in 0..=N.
    pub values: Option<Vec<f64>>,
    /// Robot seconds per step.
    pub step_seconds: f64,
    /// Robot seconds before the first step.
    pub warmup_seconds: f64,
    /// wave-speed only: after the last step, keep going until cell 0 has
    /// turned once about the centroid, at most this long (0 = no path).
    pub path_max_seconds: f64,
    /// failure only: the orders to run (each one continuous run).
    pub orders: Vec<FailureOrder>,
    /// Show a progress bar of the runs on stderr.
    pub progress: bool,
    /// The limits the experiment is held to (`timeseries.csv`).
    pub guard: Guard,
}

impl ExperimentSpec {
    /// The paper's schedule for `kind` from `base`, with the defaults above;
    /// `kind`'s own base parameters ([`Kind::base_params`]) are added to
    /// `base`'s overrides unless it sets them itself.
    pub fn new(kind: Kind, mut base: RunArgs) -> Self {
        for &(key, value) in kind.base_params() {
            base.params.entry(key.to_string()).or_insert(value);
        }
        ExperimentSpec {
            kind,
            base,
            values: None,
            step_seconds: DEFAULT_STEP_SECONDS,
            warmup_seconds: DEFAULT_WARMUP_SECONDS,
            path_max_seconds: if kind == Kind::WaveSpeed {
                DEFAULT_PATH_MAX_SECONDS
            } else {
                0.0
            },
            orders: vec![FailureOrder::Sequential, FailureOrder::Random],
            progress: false,
            guard: Guard::default(),
        }
    }

    /// The runs: one per failure order, else one.
    fn orders(&self) -> Vec<Option<FailureOrder>> {
        if self.kind == Kind::Failure {
            self.orders.iter().copied().map(Some).collect()
        } else {
            vec![None]
        }
    }

    /// The stepped values.
    pub fn values(&self) -> Vec<f64> {
        self.values
            .clone()
            .unwrap_or_else(|| self.kind.default_values(self.base.cells))
    }

    /// The schedule of the run in `order`, as its `args.json` holds it.
    fn schedule(&self, values: &[f64], order: Option<FailureOrder>) -> StepSchedule {
        StepSchedule {
            experiment: self.kind,
            values: values.to_vec(),
            step_seconds: self.step_seconds,
            warmup_seconds: self.warmup_seconds,
            path_max_seconds: self.path_max_seconds,
            order,
        }
    }
}

/// One continuous run of an experiment, as a sweep run's `args.json`
/// holds it: the warm-up, then the steps, then (wave-speed) the path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepSchedule {
    /// Which experiment.
    pub experiment: Kind,
    /// The stepped values (failure: failed counts).
    pub values: Vec<f64>,
    /// Robot seconds per step.
    pub step_seconds: f64,
    /// Robot seconds before the first step.
    pub warmup_seconds: f64,
    /// wave-speed: the path run's cap (0 = no path).
    pub path_max_seconds: f64,
    /// failure: the order the cells fail in.
    pub order: Option<FailureOrder>,
}

impl StepSchedule {
    /// The experiment's spec for this one run of `args`.
    fn spec(&self, args: &RunArgs, guard: &Guard) -> ExperimentSpec {
        ExperimentSpec {
            kind: self.experiment,
            base: RunArgs {
                job: Job::Run,
                ..args.clone()
            },
            values: Some(self.values.clone()),
            step_seconds: self.step_seconds,
            warmup_seconds: self.warmup_seconds,
            path_max_seconds: self.path_max_seconds,
            orders: self.order.into_iter().collect(),
            progress: false,
            guard: guard.clone(),
        }
    }

    /// Robot seconds of the warm-up and the steps (the path run comes after).
    fn seconds(&self) -> f64 {
        self.warmup_seconds + self.step_seconds * self.values.len() as f64
    }
}

/// A spec with its base run resolved into a ring and a mode; the figures
/// and the runner read both. Derefs to the spec, whose fields it extends.
pub(super) struct Resolved<'a> {
    spec: &'a ExperimentSpec,
    /// The ring at its base parameters.
    pub(super) ring: RingConfig,
    /// Fidelity or fast.
    pub(super) mode: Mode,
}

impl std::ops::Deref for Resolved<'_> {
    type Target = ExperimentSpec;
    fn deref(&self) -> &ExperimentSpec {
        self.spec
    }
}

impl<'a> Resolved<'a> {
    fn new(spec: &'a ExperimentSpec) -> Result<Self, JobError> {
        let run = run_spec(&spec.base, &spec.guard).map_err(sweep_error)?;
        Ok(Resolved {
            spec,
            ring: run.ring,
            mode: run.mode,
        })
    }
}

/// A sweep's error as a job's: a job's own error as it is.
fn sweep_error(e: SweepError) -> JobError {
    match e {
        SweepError::Job(j) => j,
        other => JobError::Sweep(Box::new(other)),
    }
}

/// One step of `steps.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepResult {
    /// Index of the step within its run (0-based).
    pub step: usize,
    /// The stepped quantity (`v`, `beta`, `gamma_act` or `failed`).
    pub param: String,
    /// Its value during the step.
    pub value: f64,
    /// failure: `"sequential"` or `"random"`; `null` otherwise.
    pub mode: Option<String>,
    /// Start of the step, s of robot time since its run began.
    #[serde(with = "crate::nullable")]
    pub t0: f64,
    /// End of the step, s of robot time since its run began.
    #[serde(with = "crate::nullable")]
    pub t1: f64,
    /// Mean pattern travel rate along the chain, rad/s.
    #[serde(with = "crate::nullable")]
    pub omega_mc: f64,
    /// Std over time of its 0.5 s block means, rad/s.
    #[serde(with = "crate::nullable")]
    pub omega_mc_std: f64,
    /// Mean pattern rotation rate in the environment, rad/s.
    #[serde(with = "crate::nullable")]
    pub omega_me: f64,
    /// Std over time of its 0.5 s block means, rad/s.
    #[serde(with = "crate::nullable")]
    pub omega_me_std: f64,
    /// Mean cell rotation rate in the environment, rad/s.
    #[serde(with = "crate::nullable")]
    pub omega_ce: f64,
    /// Std across cells of each cell's mean rotation rate, rad/s.
    #[serde(with = "crate::nullable")]
    pub omega_ce_std: f64,
    /// The paper's continuum omega_mc, -2 pi v / (N s) in our sign.
    #[serde(with = "crate::nullable")]
    pub omega_mc_analytic: f64,
    /// Most common lobe count of the step's samples.
    pub lobes: u32,
    /// Mean RMS exterior-angle deviation (rad).
    #[serde(with = "crate::nullable")]
    pub amplitude: f64,
    /// Mean turning distance to the regular N-gon (rad).
    #[serde(with = "crate::nullable")]
    pub turning_distance: f64,
    /// light: how the centroid moved over the settled half.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift: Option<light::Drift>,
}

/// One row of `timeseries.csv`: means over a block of [`BLOCK_DT`].
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Index of the run (failure: one per order).
    pub run: usize,
    /// `warmup` or `step` (the wave-speed path run adds no rows).
    pub phase: &'static str,
    /// Step index (-1 outside the steps).
    pub step: i64,
    /// End of the block, s of robot time since the run began.
    pub t: f64,
    /// The stepped quantity's value in the block.
    pub value: f64,
    /// Pattern travel rate along the chain, rad/s.
    pub omega_mc: f64,
    /// Pattern rotation rate in the environment, rad/s.
    pub omega_me: f64,
    /// Cell rotation rate in the environment, rad/s.
    pub omega_ce: f64,
    /// Std across cells of the cell rotation rate, rad/s.
    pub omega_ce_std: f64,
    /// Lobe count at the end of the block.
    pub lobes: usize,
    /// RMS exterior-angle deviation at the end of the block, rad.
    pub amplitude: f64,
    /// Turning distance to the regular N-gon at the end of the block, rad.
    pub turning_distance: f64,
    /// Servos failed (torque off).
    pub failed: usize,
}

/// The path of one cell over one turn (wave-speed).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CellPath {
    /// The cell followed.
    pub cell: usize,
    /// Parameter value during the path run.
    #[serde(with = "crate::nullable")]
    pub value: f64,
    /// Robot seconds the path run took.
    #[serde(with = "crate::nullable")]
    pub seconds: f64,
    /// Net turn of the cell about the centroid (rad, CCW positive).
    #[serde(with = "crate::nullable")]
    pub turned_rad: f64,
    /// Whether the cell completed a full turn within the cap.
    pub full_turn: bool,
    /// x of each point of the path, m.
    #[serde(skip)]
    pub xs: Vec<f64>,
    /// y of each point of the path, m.
    #[serde(skip)]
    pub ys: Vec<f64>,
    /// Tangential speed per point (m/s, CCW positive).
    #[serde(skip)]
    pub speeds: Vec<f64>,
    /// All cells at the end of the path, for context.
    #[serde(skip)]
    pub ring: Vec<[f64; 2]>,
    /// Mean |tangential speed| of the cell where its exterior angle is in
    /// the top quarter of the ring's (lobe tips).
    #[serde(with = "crate::nullable")]
    pub mean_speed_tips: f64,
    /// The same in the bottom quarter (valleys).
    #[serde(with = "crate::nullable")]
    pub mean_speed_valleys: f64,
}

/// `experiment.json`: what was run.
#[derive(Clone, Debug, Serialize)]
pub struct ExperimentInfo {
    /// The experiment's name (`wave-speed`, `lobe-size`, `lobe-count`, `failure`).
    pub experiment: String,
    /// Cells in the ring.
    pub cells: usize,
    /// Name of the base preset.
    pub preset: String,
    /// The base parameters by name.
    pub params: std::collections::BTreeMap<String, f64>,
    /// Simulation mode's name.
    pub mode: String,
    /// The body model and its settings.
    pub physics: PhysicsInfo,
    /// Seed of the initial noise.
    pub seed: u64,
    /// The stepped quantity.
    pub param: String,
    /// Its value per step (failure: failed count).
    pub values: Vec<f64>,
    /// Robot seconds per step.
    pub step_seconds: f64,
    /// Robot seconds of warm-up before the first step.
    pub warmup_seconds: f64,
    /// failure: the order in which cells failed, per run.
    pub failure_orders: Vec<(String, Vec<u32>)>,
    /// The wave-speed path, if run.
    pub path: Option<CellPath>,
    /// Robot seconds simulated per wall second of the runs (side-by-side
    /// runs each count their own wall time).
    pub real_time_factor: f64,
    /// What a reader of the results must know (sign, windows, stds).
    pub notes: Vec<String>,
}

/// A finished experiment.
#[derive(Clone, Debug)]
pub struct ExperimentOutcome {
    /// What was run (`experiment.json`).
    pub info: ExperimentInfo,
    /// One result per step (`steps.json`).
    pub steps: Vec<StepResult>,
    /// The block means (`timeseries.csv`).
    pub rows: Vec<Row>,
    /// The wave-speed path, if run.
    pub path: Option<CellPath>,
}

/// Checks the spec and returns the per-step parameters (or failed counts).
fn check(spec: &Resolved<'_>) -> Result<Vec<f64>, JobError> {
    for (what, value) in [
        ("--step-seconds", spec.step_seconds),
        ("--warmup-seconds", spec.warmup_seconds),
        ("--path-max-seconds", spec.path_max_seconds),
    ] {
        check_seconds(what, value, true)?;
    }
    if spec.step_seconds < MIN_STEP_SECONDS {
        return Err(JobError::OutOfRange {
            what: "--step-seconds",
            value: spec.step_seconds,
            bound: "at least 5 s (ten 0.5 s blocks)",
        });
    }
    let values = spec.values();
    if values.is_empty() {
        return Err(JobError::NoSteps);
    }
    let cells = spec.ring.params.cells;
    if spec.kind == Kind::Failure {
        if spec.orders.is_empty() {
            return Err(JobError::NoOrders);
        }
        let mut prev = 0.0;
        for &value in &values {
            if !(value.fract() == 0.0 && (0.0..=f64::from(cells)).contains(&value) && value >= prev)
            {
                return Err(JobError::FailureSteps { value, cells });
            }
            prev = value;
        }
    } else {
        for &value in &values {
            let mut p = spec.ring.params;
            p.set(spec.kind.param(), value as f32)
                .and_then(|()| p.validate())
                .map_err(|error| JobError::StepParam {
                    param: spec.kind.param(),
                    value,
                    error,
                })?;
        }
    }
    spec.ring.validate()?;
    // Each run keeps its rows in memory and writes them as its
    // timeseries.csv; the experiment's joins them.
    let per_run = spec.warmup_seconds + spec.step_seconds * values.len() as f64;
    let rows = (per_run / BLOCK_DT).ceil() as u64 * spec.orders().len() as u64;
    check_rows(
        "timeseries.csv",
        0,
        rows,
        TIMESERIES_ROW_BYTES,
        spec.guard.max_output_bytes,
        Remedy::FewerSteps,
    )
    .map_err(crate::output::OutputError::TooLarge)?;
    Ok(values)
}

/// A run's directory under `runs/`: its index and what it runs.
fn run_id(index: usize, kind: Kind, order: Option<FailureOrder>) -> String {
    format!(
        "run-{index}-{}",
        order.map_or(kind.name(), FailureOrder::name)
    )
}

/// The experiment as a sweep: one stepped run per failure order, else one.
fn sweep_of(spec: &ExperimentSpec, values: &[f64]) -> SweepSpec {
    let runs = spec
        .orders()
        .into_iter()
        .enumerate()
        .map(|(index, order)| {
            let steps = spec.schedule(values, order);
            SweepRun {
                index,
                id: run_id(index, spec.kind, order),
                varied: order
                    .map(|o| ("order".to_string(), o.name().into()))
                    .into_iter()
                    .collect(),
                args: RunArgs {
                    seconds: steps.seconds(),
                    job: Job::Stepped(steps),
                    ..spec.base.clone()
                },
            }
        })
        .collect();
    SweepSpec {
        file: PathBuf::from(format!("loopy experiment {}", spec.kind.name())),
        runs,
        varied: if spec.kind == Kind::Failure {
            vec!["order".to_string()]
        } else {
            Vec::new()
        },
        slurm: Default::default(),
    }
}

/// Runs the experiment into `out` as a built-in sweep (`jobs::sweep`): each
/// continuous run (failure: one per order, side by side) under
/// `runs/<id>/`, resumed after a stop, with the sweep's `results.csv` and
/// `results.parquet`. Then, from the runs' own files, it writes
/// `steps.json`, `timeseries.csv`, `experiment.json` and the figures.
pub fn run_experiment(spec: &ExperimentSpec, out: &Path) -> Result<ExperimentOutcome, JobError> {
    let resolved = Resolved::new(spec)?;
    let values = check(&resolved)?;
    let sweep = sweep_of(spec, &values);
    let options = SweepOptions {
        out: out.to_path_buf(),
        shard: Shard::ALL,
        jobs: 0,
        progress: spec.progress,
        guard: spec.guard.clone(),
    };
    run_sweep(&sweep, &options).map_err(sweep_error)?;
    let parts = sweep
        .runs
        .iter()
        .map(|r| read_run(&out.join("runs").join(&r.id)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut simulated = 0.0;
    let mut wall = 0.0;
    let mut steps = Vec::new();
    let mut rows = Vec::new();
    let mut path = None;
    let mut failure_orders = Vec::new();
    for mut part in parts {
        let s = part.summary;
        if let (Some(o), Some(c)) = (s.order, s.failure_order) {
            failure_orders.push((o.name().to_string(), c));
        }
        steps.extend(s.steps.into_values());
        rows.append(&mut part.rows);
        path = path.or(s.path.map(|mut p| {
            part.points.fill(&mut p);
            p
        }));
        simulated += s.seconds;
        wall += s.seconds / s.real_time_factor.max(1e-9);
    }

    let mut notes = vec![
        "omega values are rad/s of robot time, counter-clockwise positive; the paper's \
         transport term moves the pattern towards lower cell index, so omega_mc < 0 for \
         v > 0 (the paper's figures show the mirror image)"
            .to_string(),
        format!(
            "each run starts with {} s of warm-up at the base parameters; step means are \
             over the settled second half of each step",
            spec.warmup_seconds
        ),
        "omega_ce_std: std across cells of each cell's mean rate; omega_mc_std and \
         omega_me_std: std over time of 0.5 s means (the pattern has no per-cell value)"
            .to_string(),
    ];
    if spec.kind == Kind::Failure {
        notes.push(
            "failure: each order is its own continuous run from the same start (same seed)"
                .to_string(),
        );
    }
    let info = ExperimentInfo {
        experiment: spec.kind.name().to_string(),
        cells: resolved.ring.params.cells as usize,
        preset: spec.base.preset.clone(),
        params: params_map(&resolved.ring.params),
        mode: resolved.mode.name().to_string(),
        physics: physics_info(&resolved.ring.body),
        seed: resolved.ring.seed,
        param: spec.kind.param().to_string(),
        values,
        step_seconds: spec.step_seconds,
        warmup_seconds: spec.warmup_seconds,
        failure_orders,
        path: path.clone(),
        real_time_factor: simulated / wall.max(1e-9),
        notes,
    };
    let outcome = ExperimentOutcome {
        info,
        steps,
        rows,
        path,
    };
    let mut dir = OutputDir::create(out)?;
    timeseries::write_timeseries(&mut dir, &outcome.rows)?;
    plots::write_figures(&mut dir, &resolved, &outcome)?;
    dir.write_json("steps.json", &outcome.steps)?;
    dir.write_json("experiment.json", &outcome.info)?;
    spec.guard.stop.check()?;
    dir.commit()?;
    Ok(outcome)
}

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

/// One finished run, read back from its directory.
struct RunFiles {
    summary: RunSummary,
    rows: Vec<Row>,
    points: PathPoints,
}

fn read_run(dir: &Path) -> Result<RunFiles, JobError> {
    use crate::output::OutputError;
    let read = |name: &str| -> Result<String, JobError> {
        let path = dir.join(name);
        crate::bounded::read_to_string_within(&path, MAX_RECORD_BYTES, "an experiment run's file")
            .map_err(|source| {
                JobError::Output(OutputError::Io {
                    action: "read",
                    path,
                    source,
                })
            })
    };
    let json = |name: &str| {
        let path = dir.join(name);
        move |source| JobError::Output(OutputError::Json { path, source })
    };
    let summary: RunSummary =
        serde_json::from_str(&read(SUMMARY_FILE)?).map_err(json(SUMMARY_FILE))?;
    let points = if summary.path.is_some() {
        serde_json::from_str(&read(PATH_FILE)?).map_err(json(PATH_FILE))?
    } else {
        PathPoints::default()
    };
    let rows = timeseries::read_timeseries(&dir.join(TIMESERIES_FILE), &read(TIMESERIES_FILE)?)?;
    Ok(RunFiles {
        summary,
        rows,
        points,
    })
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
        path: part.path.clone(),
    };
    let mut out = OutputDir::create(dir)?;
    timeseries::write_timeseries(&mut out, &part.rows)?;
    if let Some(p) = &part.path {
        out.write_json(PATH_FILE, &PathPoints::of(p))?;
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
