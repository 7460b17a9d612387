//! The morphology space: lobe count and lobe amplitude over a
//! beta × gamma_act grid (nonlinear runs in fast mode, in parallel), beside
//! the linear-theory prediction of `cell_firmware::dispersion::analyze`.
//!
//! It is a built-in sweep (`jobs::sweep`): a run per grid point
//! ([`Job::MorphospacePoint`]) under `runs/point-<i>/`, its `summary.json`
//! the point's [`Point`], run with `run_sweep` on every core, resumed after
//! a stop, with the sweep's `results.csv` and `results.parquet`. Each point
//! is an independent run with the same seed, so results do not depend on
//! the thread count.
//!
//! A sweep can be split into shards (`--shard K/N` takes the grid points
//! whose index `i` has `i % N == K`, 0 <= K < N), e.g. one per task of a
//! batch-scheduler array job; [`merge`] joins the shard files.

use std::path::{Path, PathBuf};

use cell_firmware::dispersion::analyze;
use cell_firmware::model::count_lobes;
use cell_firmware::Params;
use serde::{Deserialize, Serialize};

use super::sweep_error;
use crate::jobs::error::JobError;
use crate::jobs::guard::{check_seconds, Guard, Stop};
use crate::jobs::sweep::{
    grid, read_record, run_spec, run_sweep, Job, RunArgs, SweepError, SweepOptions, SweepRun,
    SweepSpec, MAX_RECORD_BYTES,
};
use crate::measure::{exterior_angles, lobe_amplitude_from_angles, lobe_count_from_angles};
use crate::nullable;
use crate::output::plot::{heatmap_png, Heatmap};
use crate::output::read::read_json;
use crate::output::{OutputDir, SUMMARY_FILE};
use crate::sim::Mode;

/// Most grid points a sweep takes (100 x 100): `morphospace.json` then
/// stays below about 5 MB.
pub const MAX_GRID_POINTS: usize = 10_000;

/// The map's file.
pub const MORPHOSPACE_FILE: &str = "morphospace.json";

/// Version of `morphospace.json`.
pub const MORPHOSPACE_SCHEMA: u32 = 1;

/// Largest `morphospace.json` that `merge` reads, bytes: a full grid of
/// [`MAX_GRID_POINTS`] takes a few MB.
pub const MAX_SHARD_BYTES: u64 = 16_000_000;

/// The paper's lobe-size values and more, by default.
pub const DEFAULT_BETAS: [f64; 9] = [
    100.0, 150.0, 200.0, 225.0, 250.0, 300.0, 350.0, 400.0, 500.0,
];
/// The paper's lobe-count values and more, by default.
pub const DEFAULT_GAMMA_ACTS: [f64; 9] = [0.3, 0.4, 0.5, 0.7, 0.9, 1.0, 1.1, 1.3, 1.5];

/// One shard of a sweep, `k` of `n` (0 <= k < n).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard's index.
    pub k: usize,
    /// The number of shards.
    pub n: usize,
}

impl Shard {
    /// The whole grid.
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// Parses `K/N`.
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError::Form(s.to_string()))?;
        let number = |x: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|_| ShardError::Number(x.to_string()))
        };
        let (k, n) = (number(k)?, number(n)?);
        if n == 0 || k >= n {
            return Err(ShardError::Range { k, n });
        }
        Ok(Shard { k, n })
    }

    /// Whether grid point `i` belongs to this shard.
    pub fn owns(self, i: usize) -> bool {
        i % self.n == self.k
    }
}

/// A `--shard` that does not parse.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not of the form `K/N`.
    #[error("expected K/N (e.g. 0/4), got {0:?}")]
    Form(String),
    /// K or N is not a whole number.
    #[error("{0:?} is not a whole number")]
    Number(String),
    /// Not 0 <= K < N.
    #[error("shard K/N needs 0 <= K < N, got {k}/{n}")]
    Range {
        /// The index.
        k: usize,
        /// The count.
        n: usize,
    },
}

/// What to sweep.
#[derive(Clone, Debug)]
pub struct MorphospaceSpec {
    /// The run at its base parameters (beta and gamma_act are replaced):
    /// the ring, the preset and its overrides, the seed, the noise. Its
    /// mode, length and job are the sweep's.
    pub base: RunArgs,
    /// The beta values swept.
    pub betas: Vec<f64>,
    /// The gamma_act values swept.
    pub gamma_acts: Vec<f64>,
    /// Robot seconds per point.
    pub seconds: f64,
    /// The part of the grid this sweep runs.
    pub shard: Shard,
    /// Worker threads (0 = one per core).
    pub jobs: usize,
    /// Set to end the sweep early ([`JobError::Interrupted`]).
    pub stop: Stop,
}

/// One grid point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Row-major index: `gamma_act index * betas.len() + beta index`.
    pub index: usize,
    /// The point's beta.
    pub beta: f64,
    /// The point's gamma_act.
    pub gamma_act: f64,
    /// Lobes of the final shape (exterior-angle maxima, see metrics).
    pub lobes: u32,
    /// RMS exterior-angle deviation of the final shape (rad).
    #[serde(deserialize_with = "nullable::deserialize")]
    pub amplitude: f64,
    /// Lobes of the final q_act profile (maxima, range above 1e-3).
    pub lobes_chem: u32,
    /// Range of q_act around the ring at the end.
    #[serde(deserialize_with = "nullable::deserialize")]
    pub q_act_range: f64,
    /// Linear theory: predicted lobes (fastest unstable mode), `null` for a
    /// circle.
    pub theory_lobes: Option<u32>,
    /// Linear theory: unstable band (lowest, highest mode).
    pub theory_band: Option<(u32, u32)>,
    /// Linear theory: growth rate of the fastest mode k > 0 (1/s).
    #[serde(deserialize_with = "nullable::deserialize")]
    pub theory_growth: f64,
    /// Set if the point could not run (e.g. dt beyond the stability bound).
    pub error: Option<String>,
}

/// `morphospace.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Morphospace {
    /// Format version of the file ([`MORPHOSPACE_SCHEMA`]).
    pub schema_version: u32,
    /// Cells in the ring.
    pub cells: usize,
    /// Name of the base preset.
    pub preset: String,
    /// The base parameters (beta and gamma_act vary).
    pub params: std::collections::BTreeMap<String, f64>,
    /// Seed of the initial noise.
    pub seed: u64,
    /// Amplitude of the initial noise.
    pub noise: f64,
    /// Robot seconds per point.
    pub seconds: f64,
    /// Simulation mode's name.
    pub mode: String,
    /// The beta values, the grid's columns.
    pub betas: Vec<f64>,
    /// The gamma_act values, the grid's rows.
    pub gamma_acts: Vec<f64>,
    /// The shards this file holds (one after a sweep, all after a merge).
    pub shards: Vec<Shard>,
    /// The points held, by index.
    pub points: Vec<Point>,
}

impl Morphospace {
    /// Whether every grid point is present.
    pub fn complete(&self) -> bool {
        self.points.len() == self.betas.len() * self.gamma_acts.len()
    }
}

/// The parameters of point (beta, gamma_act).
fn point_params(base: &Params, beta: f64, gamma_act: f64) -> Params {
    Params {
        beta: beta as f32,
        gamma_act: gamma_act as f32,
        ..*base
    }
}

/// A point before its run: where it is, and what linear theory says.
fn point(base: &Params, (index, beta, gamma_act): (usize, f64, f64)) -> Point {
    let r = analyze(&point_params(base, beta, gamma_act));
    Point {
        index,
        beta,
        gamma_act,
        lobes: 0,
        amplitude: f64::NAN,
        lobes_chem: 0,
        q_act_range: f64::NAN,
        theory_lobes: r.lobes,
        theory_band: r.band,
        theory_growth: f64::from(r.fastest.1),
        error: None,
    }
}

/// Runs one point of a sweep (`args` at (index, beta, gamma_act)):
/// `seconds` of fast mode from the seeded noise (cut short by the guard's
/// stop), and writes its [`Point`] as `summary.json` into `dir`.
pub fn run_point(
    args: &RunArgs,
    at: (usize, f64, f64),
    guard: &Guard,
    dir: &Path,
) -> Result<(), JobError> {
    let mut cfg = run_spec(args, guard).map_err(sweep_error)?.ring;
    let mut pt = point(&cfg.params, at);
    cfg.params = point_params(&cfg.params, pt.beta, pt.gamma_act);
    let dt = cfg.params.dt;
    let mut ring = crate::jobs::memory::new_ring(cfg, Mode::Fast, false)?;
    let ticks = (args.seconds / f64::from(dt)).round() as u64;
    for tick in 1..=ticks {
        ring.tick()?;
        if tick % 4096 == 0 {
            guard.stop.check()?;
        }
    }
    let pts = ring.body().positions();
    let mut theta = vec![0.0; pts.len()];
    exterior_angles(pts, &mut theta);
    pt.lobes = lobe_count_from_angles(&theta) as u32;
    pt.amplitude = lobe_amplitude_from_angles(&theta);
    let act: Vec<f32> = (0..ring.len()).map(|i| ring.morphogens(i).act).collect();
    pt.lobes_chem = count_lobes(&act, 1e-3) as u32;
    let (lo, hi) = act
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    pt.q_act_range = f64::from(hi - lo);
    let mut out = OutputDir::create(dir)?;
    out.write_json(SUMMARY_FILE, &pt)?;
    guard.stop.check()?;
    out.commit()?;
    Ok(())
}

/// The grid as a sweep: a run per point, row-major (gamma_act the slow
/// axis, beta the fast one), varying beta and gamma_act.
fn sweep_of(spec: &MorphospaceSpec) -> SweepSpec {
    let runs = grid(&[spec.gamma_acts.len(), spec.betas.len()])
        .enumerate()
        .map(|(index, at)| {
            let (beta, gamma_act) = (spec.betas[at[1]], spec.gamma_acts[at[0]]);
            SweepRun {
                index,
                id: format!("point-{index}"),
                varied: vec![
                    ("beta".to_string(), beta.into()),
                    ("gamma_act".to_string(), gamma_act.into()),
                ],
                args: RunArgs {
                    seconds: spec.seconds,
                    mode: Mode::Fast.name().to_string(),
                    job: Job::MorphospacePoint { beta, gamma_act },
                    ..spec.base.clone()
                },
            }
        })
        .collect();
    SweepSpec {
        file: PathBuf::from("loopy morphospace"),
        runs,
        varied: vec!["beta".to_string(), "gamma_act".to_string()],
        slurm: Default::default(),
    }
}

/// Runs the shard's points into `out` as a sweep (in parallel, resumed
/// after a stop: finished points are kept) and gathers them. A point whose
/// run failed (e.g. dt beyond the stability bound) holds the error: it is
/// part of the map.
pub fn sweep(spec: &MorphospaceSpec, out: &Path) -> Result<Morphospace, JobError> {
    if spec.betas.is_empty() || spec.gamma_acts.is_empty() {
        return Err(JobError::EmptyGrid);
    }
    check_seconds("--seconds", spec.seconds, false)?;
    let points = spec.betas.len() * spec.gamma_acts.len();
    if points > MAX_GRID_POINTS {
        return Err(JobError::OutOfRange {
            what: "the grid (--betas x --gamma-acts)",
            value: points as f64,
            bound: "at most 10000 points",
        });
    }
    // A value outside its parameter's meaning is refused; a combination
    // beyond the stability bound is a point's error, part of the map.
    for (flag, key, values) in [
        ("--betas", "beta", &spec.betas),
        ("--gamma-acts", "gamma_act", &spec.gamma_acts),
    ] {
        // Both keys are parameters.
        let Some(limit) = Params::limit(key) else {
            continue;
        };
        for &v in values {
            limit
                .check(v as f32)
                .map_err(|error| JobError::Grid { flag, error })?;
        }
    }
    let guard = Guard {
        stop: spec.stop.clone(),
        ..Guard::default()
    };
    let ring = run_spec(&spec.base, &guard).map_err(sweep_error)?.ring;
    let sweep = sweep_of(spec);
    let options = SweepOptions {
        out: out.to_path_buf(),
        shard: spec.shard,
        jobs: spec.jobs,
        progress: false,
        guard,
    };
    match run_sweep(&sweep, &options) {
        Ok(_) | Err(SweepError::RunsFailed { .. }) => {}
        Err(e) => return Err(sweep_error(e)),
    }
    let record = read_record(out).map_err(sweep_error)?;
    let mut points = Vec::new();
    for r in sweep.runs.iter().filter(|r| spec.shard.owns(r.index)) {
        let Job::MorphospacePoint { beta, gamma_act } = r.args.job else {
            continue;
        };
        let mut pt = point(&ring.params, (r.index, beta, gamma_act));
        match record.errors.get(&r.id) {
            Some(e) => pt.error = Some(e.clone()),
            None => pt = read_point(&out.join("runs").join(&r.id).join(SUMMARY_FILE))?,
        }
        points.push(pt);
    }
    Ok(Morphospace {
        schema_version: MORPHOSPACE_SCHEMA,
        cells: ring.params.cells as usize,
        preset: spec.base.preset.clone(),
        params: crate::measure::recorder::params_map(&ring.params),
        seed: ring.seed,
        noise: f64::from(ring.noise),
        seconds: spec.seconds,
        mode: Mode::Fast.name().to_string(),
        betas: spec.betas.clone(),
        gamma_acts: spec.gamma_acts.clone(),
        shards: vec![spec.shard],
        points,
    })
}

fn read_point(path: &Path) -> Result<Point, JobError> {
    Ok(read_json(path, MAX_RECORD_BYTES, "a point's summary")?)
}

/// Joins shard results of the same sweep. Refuses files of different
/// sweeps, and points that two files hold with different results.
pub fn merge(parts: &[Morphospace]) -> Result<Morphospace, JobError> {
    let Some(first) = parts.first() else {
        return Err(JobError::NothingToMerge);
    };
    let mut out = first.clone();
    out.points.clear();
    out.shards.clear();
    for (i, p) in parts.iter().enumerate() {
        let same = p.schema_version == first.schema_version
            && p.cells == first.cells
            && p.preset == first.preset
            && p.params == first.params
            && p.seed == first.seed
            && p.noise == first.noise
            && p.seconds == first.seconds
            && p.betas == first.betas
            && p.gamma_acts == first.gamma_acts;
        if !same {
            return Err(JobError::OtherSweep(i + 1));
        }
        for s in &p.shards {
            if !out.shards.contains(s) {
                out.shards.push(*s);
            }
        }
        for pt in &p.points {
            let key = |q: &Point| serde_json::to_string(q).unwrap_or_default();
            match out.points.iter().find(|q| q.index == pt.index) {
                Some(q) if key(q) != key(pt) => {
                    return Err(JobError::PointDiffers {
                        index: pt.index,
                        beta: pt.beta,
                        gamma_act: pt.gamma_act,
                    })
                }
                Some(_) => {}
                None => out.points.push(pt.clone()),
            }
        }
    }
    out.points.sort_by_key(|p| p.index);
    out.shards.sort_by_key(|s| (s.n, s.k));
    Ok(out)
}

/// Writes `morphospace.json` and, for a complete grid, the two heatmaps
/// (`morphospace.png`: emulator; `morphospace_theory.png`: linear theory).
pub fn write(dir: &Path, m: &Morphospace, physics: &str) -> Result<(), JobError> {
    write_unless(dir, m, physics, &Stop::default())
}

/// [`write`](fn@write), given up (nothing left behind) if `stop` is asked for
/// before the files are committed.
pub fn write_unless(
    dir: &Path,
    m: &Morphospace,
    physics: &str,
    stop: &Stop,
) -> Result<(), JobError> {
    let mut out = OutputDir::create(dir)?;
    let (nr, nc) = (m.gamma_acts.len(), m.betas.len());
    let mut amp = vec![vec![f64::NAN; nc]; nr];
    let mut lab = vec![vec![String::new(); nc]; nr];
    let mut growth = vec![vec![f64::NAN; nc]; nr];
    let mut tlab = vec![vec![String::new(); nc]; nr];
    for p in &m.points {
        let (r, c) = (p.index / nc, p.index % nc);
        if r >= nr {
            continue;
        }
        if p.error.is_none() {
            amp[r][c] = p.amplitude;
            lab[r][c] = p.lobes.to_string();
        } else {
            lab[r][c] = "err".into();
        }
        growth[r][c] = p.theory_growth;
        tlab[r][c] = p.theory_lobes.map_or("○".to_string(), |l| l.to_string());
    }
    let caption =
        format!(
        "{} cells, preset {}, β and γ_act varied; {} s from noise {:.3}, seed {}; {} mode; {}{}",
        m.cells,
        m.preset,
        m.seconds,
        m.noise,
        m.seed,
        m.mode,
        physics,
        if m.complete() { "" } else { "; incomplete grid" }
    );
    let map = Heatmap {
        title: "Morphology space (emulator): lobes, coloured by lobe amplitude".into(),
        caption: caption.clone(),
        x_label: "inhibition rate β".into(),
        y_label: "activator diffusion γ_act".into(),
        xs: m.betas.clone(),
        ys: m.gamma_acts.clone(),
        values: amp,
        labels: Some(lab),
        value_label: "lobe amplitude (rad, RMS)".into(),
        ..Heatmap::default()
    };
    heatmap_png(out.partial_path("morphospace.png")?, &map)?;
    let theory = Heatmap {
        title: "Linear theory: fastest mode (○ = stable, a circle)".into(),
        caption: format!(
            "{} cells, preset {}; dispersion of the rest state, coloured by the fastest growth rate",
            m.cells, m.preset
        ),
        values: growth,
        labels: Some(tlab),
        value_label: "growth rate (1/s)".into(),
        ..map
    };
    heatmap_png(out.partial_path("morphospace_theory.png")?, &theory)?;
    out.write_json(MORPHOSPACE_FILE, m)?;
    stop.check()?;
    out.commit()?;
    Ok(())
}

/// Reads a `morphospace.json` (or the directory holding one).
pub fn read(path: &Path) -> Result<Morphospace, JobError> {
    let file = if path.is_dir() {
        path.join(MORPHOSPACE_FILE)
    } else {
        path.to_path_buf()
    };
    Ok(read_json(&file, MAX_SHARD_BYTES, "a shard file")?)
}
