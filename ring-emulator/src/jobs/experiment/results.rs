//! What an experiment gives: its steps (`steps.json`), the block means
//! (`timeseries.csv`), the wave-speed path and what was run
//! (`experiment.json`).

use serde::{Deserialize, Serialize};

use super::light;
use crate::output::PhysicsInfo;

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
