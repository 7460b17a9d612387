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
mod results;
mod runner;
mod stepped;
mod timeseries;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::JobError;
use super::guard::{check_seconds, Guard};
use super::sweep::{
    run_spec, run_sweep, Job, RunArgs, SweepError, SweepOptions, SweepRun, SweepSpec,
};
use crate::body::{Friction, ServoModel};
use crate::measure::recorder::{params_map, physics_info};
use crate::output::budget::{check_rows, Remedy, TIMESERIES_ROW_BYTES};
use crate::output::OutputDir;
use crate::sim::{Mode, RingConfig};
use morphospace::Shard;
pub use results::{CellPath, ExperimentInfo, ExperimentOutcome, Row, StepResult};
use stepped::read_run;
pub use stepped::{run_stepped, RunSummary};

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
        path = path.or(s.path);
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
