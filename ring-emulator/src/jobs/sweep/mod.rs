//! Sweeps: many independent runs from one spec, spread over the cores,
//! each written atomically under `DIR/runs/<id>/`, resumed after a stop,
//! and gathered into one table (`results.csv`, `results.parquet`).
//!
//! | module | holds |
//! |---|---|
//! | [`spec`] | the TOML spec, read and checked before any run |
//! | [`table`] | the results table, CSV and Parquet |
//! | [`slurm`] | the `sbatch` array and merge scripts |
//!
//! The engine ([`parallel`]) is the one the morphology space runs on too.
//!
//! A run counts as finished when `runs/<id>/` holds its `summary.json`
//! and an `args.json` equal to the run's arguments now: a changed spec runs
//! again what it changed. A run is written to `runs/<id>.partial/` and
//! renamed into place whole.

mod args;
pub mod slurm;
pub mod spec;
pub mod table;

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::chain::Chain;
use crate::jobs::experiment::morphospace::Shard;
use crate::jobs::guard::{Guard, Stop};
use crate::jobs::run::{progress_bar, run, RunSpec};
use crate::jobs::JobError;
use crate::output::{OutputDir, OutputError, PARTIAL_SUFFIX, SUMMARY_FILE};
use crate::sim::faults::FaultSchedule;
use crate::sim::RingConfig;
pub use spec::{read_spec, Job, RunArgs, SpecError, SweepRun, SweepSpec, WorldSource};
use table::{Record, Table};

/// Version of `sweep.json`.
pub const SWEEP_SCHEMA: u32 = 1;
/// A run's arguments, beside its outputs.
pub const ARGS_FILE: &str = "args.json";
/// What a sweep directory holds besides `runs/`.
pub const SWEEP_FILE: &str = "sweep.json";
/// Largest `sweep.json` or `args.json` read, bytes.
pub const MAX_RECORD_BYTES: u64 = 256_000_000;

/// Why a sweep failed.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A job (a run, a stop).
    #[error(transparent)]
    Job(#[from] JobError),
    /// A file of the sweep.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Runs that failed; the others are in the table.
    #[error("{count} of {total} runs failed (the table's error column says why); first: run {id}: {error}")]
    RunsFailed {
        /// Failed runs.
        count: usize,
        /// Runs of this shard.
        total: usize,
        /// The first failed run.
        id: String,
        /// Its error.
        error: String,
    },
    /// Shard directories that are not of one sweep.
    #[error("{}: not a shard of the same sweep as {} (its runs or their arguments differ)", .0.display(), .1.display())]
    OtherSweep(PathBuf, PathBuf),
    /// Writing the Parquet table.
    #[error("results.parquet")]
    Parquet(#[source] parquet::errors::ParquetError),
    /// Building the Arrow table.
    #[error("results table")]
    Arrow(#[source] arrow_schema::ArrowError),
    /// A Slurm step.
    #[error(transparent)]
    Slurm(#[from] slurm::SlurmError),
}

fn io<'a>(action: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> SweepError + 'a {
    move |source| {
        SweepError::Output(OutputError::Io {
            action,
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Runs `f` over `items` on `jobs` threads (0: one per core), in order of
/// the items; the results do not depend on the thread count.
pub fn parallel<I, T, F>(items: &[I], jobs: usize, f: F) -> Result<Vec<T>, JobError>
where
    I: Sync,
    T: Send,
    F: Fn(&I) -> T + Sync + Send,
{
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(JobError::Threads)?;
    Ok(pool.install(|| items.par_iter().map(f).collect()))
}

/// The points of a grid with axes of `lens` values, in order: each point
/// the index of its value on every axis, the first axis slowest. One point
/// (no axes) for an empty `lens`; none if an axis is empty.
pub fn grid(lens: &[usize]) -> impl Iterator<Item = Vec<usize>> + '_ {
    let total: usize = lens.iter().product();
    (0..total).map(move |mut rest| {
        let mut at = vec![0; lens.len()];
        for (slot, &n) in at.iter_mut().zip(lens).rev() {
            *slot = rest % n;
            rest /= n;
        }
        at
    })
}

/// `sweep.json`: the whole sweep's runs, the shards this directory holds,
/// and the runs that failed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRecord {
    /// [`SWEEP_SCHEMA`].
    pub schema_version: u32,
    /// The spec's file name.
    pub spec: String,
    /// The keys the runs vary.
    pub varied: Vec<String>,
    /// The shards held (one after a sweep, all after a merge).
    pub shards: Vec<Shard>,
    /// Every run of the sweep, held here or not.
    pub runs: Vec<SweepRun>,
    /// Runs held that failed, by id.
    pub errors: BTreeMap<String, String>,
}

impl SweepRecord {
    fn holds(&self, index: usize) -> bool {
        self.shards.iter().any(|s| s.owns(index))
    }
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The sweep directory.
    pub out: PathBuf,
    /// The share of the runs to run here.
    pub shard: Shard,
    /// Worker threads (0: one per core).
    pub jobs: usize,
    /// A progress bar on stderr (hidden when it is no terminal).
    pub progress: bool,
    /// Each run's output limit, and the stop that ends the sweep early
    /// (finished runs stay).
    pub guard: Guard,
}

/// What a sweep did.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepReport {
    /// Runs of this shard.
    pub owned: usize,
    /// Runs run now.
    pub ran: usize,
    /// Finished runs kept from before.
    pub kept: usize,
    /// Rows of the table.
    pub rows: usize,
}

/// The `loopy run` job of `args`, under `guard`.
pub fn run_spec(args: &RunArgs, guard: &Guard) -> Result<RunSpec, SweepError> {
    let spec_err = |m: String| {
        SweepError::Spec(SpecError {
            file: PathBuf::from(ARGS_FILE),
            line: 0,
            message: m,
        })
    };
    let params = args.params().map_err(|e| spec_err(Chain(&e).to_string()))?;
    let mut ring = RingConfig::new(params);
    ring.seed = args.seed;
    ring.sync = args.sync.parse().map_err(|_| spec_err(args.sync.clone()))?;
    ring.body = args.body().map_err(spec_err)?;
    ring.world = args.world().map_err(spec_err)?;
    ring.neighbour_line.bit_flip_rate = args.bit_flip_rate;
    ring.neighbour_line.drop_rate = args.drop_rate;
    if let Some(noise) = args.noise {
        if !crate::parse::PROBABILITY.contains(noise) {
            let bound = crate::parse::PROBABILITY;
            return Err(spec_err(format!("noise must be {bound}, got {noise}")));
        }
        ring.noise = noise as f32;
    }
    let faults = FaultSchedule::parse_lines(ARGS_FILE, &args.faults.join("\n"))
        .map_err(|e| spec_err(Chain(&e).to_string()))?;
    Ok(RunSpec {
        ring,
        mode: args.mode.parse().map_err(|_| spec_err(args.mode.clone()))?,
        preset: args.preset.clone(),
        seconds: args.seconds,
        fail: args.fail.clone(),
        progress: false,
        trace_every: args.trace_every,
        trace_layout: Default::default(),
        guard: guard.clone(),
        faults: FaultSchedule::new(faults),
        goals: false,
    })
}

fn run_dir(out: &Path, id: &str) -> PathBuf {
    out.join("runs").join(id)
}

fn staging_dir(out: &Path, id: &str) -> PathBuf {
    out.join("runs").join(format!("{id}{PARTIAL_SUFFIX}"))
}

/// Whether `run` finished in `out` with the arguments it has now.
pub fn finished(out: &Path, run: &SweepRun) -> bool {
    let dir = run_dir(out, &run.id);
    if !dir.join(SUMMARY_FILE).is_file() {
        return false;
    }
    let Ok(text) =
        crate::bounded::read_to_string_within(&dir.join(ARGS_FILE), MAX_RECORD_BYTES, ARGS_FILE)
    else {
        return false;
    };
    serde_json::from_str::<RunArgs>(&text).is_ok_and(|a| a == run.args)
}

/// Runs one run into `runs/<id>.partial/` and renames it into place.
fn run_one(out: &Path, r: &SweepRun, guard: &Guard) -> Result<(), SweepError> {
    let done = run_dir(out, &r.id);
    let staging = staging_dir(out, &r.id);
    let result = (|| {
        match &r.args.job {
            Job::Run => {
                run(&run_spec(&r.args, guard)?, Some(&staging))?;
            }
            Job::Stepped(steps) => {
                crate::jobs::experiment::run_stepped(&r.args, steps, r.index, guard, &staging)?
            }
            &Job::MorphospacePoint { beta, gamma_act } => {
                let point = (r.index, beta, gamma_act);
                crate::jobs::experiment::morphospace::run_point(&r.args, point, guard, &staging)?
            }
        }
        let mut args =
            serde_json::to_string_pretty(&r.args).map_err(|source| OutputError::Json {
                path: staging.join(ARGS_FILE),
                source,
            })?;
        args.push('\n');
        let file = staging.join(ARGS_FILE);
        fs::write(&file, args).map_err(io("write", &file))?;
        if done.exists() {
            fs::remove_dir_all(&done).map_err(io("remove", &done))?;
        }
        fs::rename(&staging, &done).map_err(io("rename", &staging))
    })();
    if result.is_err() && staging.exists() {
        let _ = fs::remove_dir_all(&staging);
    }
    result
}

/// Runs the shard's runs of `spec` that are not finished, then writes
/// `sweep.json`, `results.csv` and `results.parquet` in `opt.out`.
pub fn run_sweep(spec: &SweepSpec, opt: &SweepOptions) -> Result<SweepReport, SweepError> {
    let runs = opt.out.join("runs");
    fs::create_dir_all(&runs).map_err(io("create", &runs))?;
    let owned: Vec<&SweepRun> = spec
        .runs
        .iter()
        .filter(|r| opt.shard.owns(r.index))
        .collect();
    // What a killed run left behind (only this shard's: another shard may
    // be writing its own into the same directory).
    for r in &owned {
        let staging = staging_dir(&opt.out, &r.id);
        if staging.exists() {
            fs::remove_dir_all(&staging).map_err(io("remove", &staging))?;
        }
    }
    let (kept, todo): (Vec<&SweepRun>, Vec<&SweepRun>) =
        owned.iter().partition(|r| finished(&opt.out, r));
    let bar = progress_bar(
        opt.progress,
        owned.len() as u64,
        "{spinner} runs {pos}/{len} [{bar:30}] {percent}% eta {eta}",
    );
    bar.set_position(kept.len() as u64);
    let results = parallel(&todo, opt.jobs, |r| {
        let res = run_one(&opt.out, r, &opt.guard);
        bar.inc(1);
        res
    })?;
    bar.finish_and_clear();
    opt.guard.stop.check()?;
    let mut errors = BTreeMap::new();
    for (r, res) in todo.iter().zip(results) {
        if let Err(e) = res {
            errors.insert(r.id.clone(), Chain(&e).to_string());
        }
    }
    let record = SweepRecord {
        schema_version: SWEEP_SCHEMA,
        spec: spec
            .file
            .file_name()
            .map_or(String::new(), |f| f.to_string_lossy().into_owned()),
        varied: spec.varied.clone(),
        shards: vec![opt.shard],
        runs: spec.runs.clone(),
        errors,
    };
    let rows = write_sweep(
        &opt.out,
        &record,
        &[(&record, opt.out.as_path())],
        &opt.guard.stop,
    )?;
    if let Some((id, error)) = record.errors.iter().next() {
        return Err(SweepError::RunsFailed {
            count: record.errors.len(),
            total: owned.len(),
            id: id.clone(),
            error: error.clone(),
        });
    }
    Ok(SweepReport {
        owned: owned.len(),
        ran: todo.len(),
        kept: kept.len(),
        rows,
    })
}

/// Writes `record` as `sweep.json` in `out`, and the table of the runs
/// `sources` hold (each run from the first source holding it, read from
/// that source's directory); returns the rows.
fn write_sweep(
    out: &Path,
    record: &SweepRecord,
    sources: &[(&SweepRecord, &Path)],
    stop: &Stop,
) -> Result<usize, SweepError> {
    let mut records = Vec::new();
    for run in &record.runs {
        let Some((src, dir)) = sources.iter().find(|(s, _)| s.holds(run.index)) else {
            continue;
        };
        let error = src.errors.get(&run.id).cloned();
        let summary = match error {
            Some(_) => None,
            None => Some(read_json(&run_dir(dir, &run.id).join(SUMMARY_FILE))?),
        };
        records.push(Record {
            run,
            error,
            summary,
        });
    }
    let table = Table::build(&record.varied, &records);
    let mut dir = OutputDir::create(out)?;
    dir.write("results.csv", table.to_csv().as_bytes())?;
    table.write_parquet(&dir.partial_path("results.parquet")?)?;
    dir.write_json(SWEEP_FILE, record)?;
    stop.check()?;
    dir.commit()?;
    Ok(records.len())
}

fn read_json(path: &Path) -> Result<serde_json::Value, SweepError> {
    Ok(crate::output::read::read_json(
        path,
        MAX_RECORD_BYTES,
        "a sweep file",
    )?)
}

/// Reads `dir/sweep.json`.
pub fn read_record(dir: &Path) -> Result<SweepRecord, SweepError> {
    Ok(crate::output::read::read_json(
        &dir.join(SWEEP_FILE),
        MAX_RECORD_BYTES,
        "a sweep file",
    )?)
}

/// Whether `path` is a sweep directory (it holds `sweep.json`).
pub fn is_sweep_dir(path: &Path) -> bool {
    path.join(SWEEP_FILE).is_file()
}

/// What a merge joined.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// Runs in the table.
    pub rows: usize,
    /// Runs of the sweep.
    pub total: usize,
    /// Failed runs among them.
    pub failed: usize,
}

/// Joins the shard directories `dirs` of one sweep into `out`'s
/// `sweep.json` and table: the table a local sweep of the same spec
/// writes, byte for byte, once every shard is there.
pub fn merge_sweeps(dirs: &[PathBuf], out: &Path, stop: &Stop) -> Result<MergeReport, SweepError> {
    let records = dirs
        .iter()
        .map(|d| read_record(d))
        .collect::<Result<Vec<_>, _>>()?;
    let Some(first) = records.first() else {
        return Err(SweepError::Job(JobError::NothingToMerge));
    };
    for (r, d) in records.iter().zip(dirs).skip(1) {
        if r.runs != first.runs || r.varied != first.varied {
            return Err(SweepError::OtherSweep(d.clone(), dirs[0].clone()));
        }
    }
    let mut merged = first.clone();
    merged.shards.clear();
    merged.errors.clear();
    for r in &records {
        for s in &r.shards {
            if !merged.shards.contains(s) {
                merged.shards.push(*s);
            }
        }
    }
    merged.shards.sort_by_key(|s| (s.n, s.k));
    let sources: Vec<(&SweepRecord, &Path)> = records
        .iter()
        .zip(dirs.iter().map(PathBuf::as_path))
        .collect();
    for run in &first.runs {
        if let Some((src, _)) = sources.iter().find(|(s, _)| s.holds(run.index)) {
            if let Some(e) = src.errors.get(&run.id) {
                merged.errors.insert(run.id.clone(), e.clone());
            }
        }
    }
    let rows = write_sweep(out, &merged, &sources, stop)?;
    Ok(MergeReport {
        rows,
        total: merged.runs.len(),
        failed: merged.errors.len(),
    })
}
