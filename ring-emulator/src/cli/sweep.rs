//! `loopy sweep`: runs from a spec, here or as a Slurm job array.

use std::path::{Path, PathBuf};

use cell_firmware::Bound;
use clap::Args;

use super::signals::JOB_STOP_HELP;
use super::CliError;
use crate::jobs::experiment::morphospace::Shard;
use crate::jobs::sweep::slurm::{self, SlurmJob, ARRAY_SCRIPT, MERGE_SCRIPT};
use crate::jobs::sweep::spec::{check_mem, check_partition, check_time, MAX_SHARDS};
use crate::jobs::sweep::{merge_sweeps, read_spec, run_sweep, SweepError, SweepOptions};
use crate::jobs::Stop;
use crate::output::paths::{check_outputs, Input, Output};
use crate::output::OutputDir;
use crate::parse::{parse_shard, whole};

/// Array tasks of `--slurm` when neither the spec nor `--shards` says.
const DEFAULT_SHARDS: usize = 100;

/// Arguments of `loopy sweep`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
pub struct SweepArgs {
    /// The sweep spec, a TOML file (docs/sweep.md).
    spec: PathBuf,
    /// Sweep directory: runs/<id>/ (each run's outputs), sweep.json,
    /// results.csv and results.parquet; with --slurm, slurm/ and shards/.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Worker threads, 0 to 256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>("--jobs", Bound::whole(0, 256)))]
    jobs: usize,
    /// This run's share of the sweep: runs i with i % N == K (0 <= K < N).
    #[arg(long, value_name = "K/N", default_value = "0/1", allow_hyphen_values = true, value_parser = parse_shard)]
    shard: Shard,
    /// Write a Slurm job array (one task per shard) and its merge job to
    /// DIR/slurm/ instead of running.
    #[arg(long)]
    slurm: bool,
    /// With --slurm: submit both with sbatch (the merge after the array).
    #[arg(long, requires = "slurm")]
    submit: bool,
    /// --slurm: array tasks, 1 to 1000 [default: the spec's, else one per
    /// run up to 100].
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<usize>("--shards", Bound::whole(1, MAX_SHARDS)))]
    shards: Option<usize>,
    /// --slurm: each task's --time [default: the spec's, else 01:00:00].
    #[arg(long, value_parser = check_time)]
    time: Option<String>,
    /// --slurm: each task's --mem [default: the spec's, else 2G].
    #[arg(long, value_parser = check_mem)]
    mem: Option<String>,
    /// --slurm: each task's --cpus-per-task, 1 to 1024 [default: the
    /// spec's, else 1].
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u32>("--cpus-per-task", crate::jobs::sweep::spec::CPUS_PER_TASK))]
    cpus_per_task: Option<u32>,
    /// --slurm: the partition [default: the spec's, else Slurm's].
    #[arg(long, value_parser = check_partition)]
    partition: Option<String>,
}

/// `loopy sweep`; `stop` ends it early, finished runs kept.
pub fn cmd_sweep(a: SweepArgs, stop: &Stop) -> Result<(), CliError> {
    check_outputs(
        &[Input::new("SPEC", a.spec.as_path())],
        &[Output::dir("--out", &a.out)],
    )?;
    let spec = read_spec(&a.spec).map_err(SweepError::from)?;
    if a.slurm {
        return write_slurm(&a, &spec);
    }
    let opt = SweepOptions {
        out: a.out.clone(),
        shard: a.shard,
        jobs: a.jobs,
        progress: true,
        guard: crate::jobs::guard::Guard {
            stop: stop.clone(),
            ..Default::default()
        },
    };
    let r = run_sweep(&spec, &opt)?;
    println!(
        "sweep {}: {} runs, shard {}/{} holds {}: ran {}, kept {} finished; wrote {}",
        a.spec.display(),
        spec.runs.len(),
        a.shard.k,
        a.shard.n,
        r.owned,
        r.ran,
        r.kept,
        a.out.join("results.csv").display()
    );
    Ok(())
}

fn absolute(p: &Path) -> Result<PathBuf, CliError> {
    std::fs::canonicalize(p).map_err(|source| {
        CliError::Sweep(SweepError::Output(crate::output::OutputError::Io {
            action: "resolve",
            path: p.to_path_buf(),
            source,
        }))
    })
}

/// `--slurm`: the scripts, and with `--submit` the jobs.
fn write_slurm(a: &SweepArgs, spec: &crate::jobs::sweep::SweepSpec) -> Result<(), CliError> {
    let s = &spec.slurm;
    let dir = a.out.join("slurm");
    let mut out = OutputDir::create(&dir).map_err(SweepError::from)?;
    let loopy = std::env::current_exe().map_err(|source| {
        SweepError::Output(crate::output::OutputError::Io {
            action: "find",
            path: PathBuf::from("the loopy binary"),
            source,
        })
    })?;
    let job = SlurmJob {
        loopy,
        spec: absolute(&a.spec)?,
        out: absolute(&a.out)?,
        shards: a
            .shards
            .or(s.shards)
            .unwrap_or(spec.runs.len().clamp(1, DEFAULT_SHARDS)),
        time: a
            .time
            .clone()
            .or(s.time.clone())
            .unwrap_or("01:00:00".into()),
        mem: a.mem.clone().or(s.mem.clone()).unwrap_or("2G".into()),
        cpus_per_task: a.cpus_per_task.or(s.cpus_per_task).unwrap_or(1),
        partition: a.partition.clone().or(s.partition.clone()),
    };
    out.write(ARRAY_SCRIPT, slurm::array_script(&job).as_bytes())
        .and_then(|()| out.write(MERGE_SCRIPT, slurm::merge_script(&job).as_bytes()))
        .map_err(SweepError::from)?;
    out.commit().map_err(SweepError::from)?;
    println!(
        "sweep {}: {} runs in {} array tasks; wrote {} and {}",
        a.spec.display(),
        spec.runs.len(),
        job.shards,
        dir.join(ARRAY_SCRIPT).display(),
        dir.join(MERGE_SCRIPT).display()
    );
    if a.submit {
        let (array, merge) = slurm::submit(&dir).map_err(SweepError::from)?;
        println!("submitted array job {array} and merge job {merge} (afterok:{array}); the table will be in {}", job.out.join("merged").display());
    } else if !slurm::on_path("sbatch") {
        eprintln!(
            "note: sbatch is not on PATH here; submit {} on the cluster's login node",
            dir.join(ARRAY_SCRIPT).display()
        );
    }
    Ok(())
}

/// `loopy merge` of sweep shard directories.
pub fn merge(shards: &[PathBuf], out: &Path, stop: &Stop) -> Result<(), CliError> {
    let r = merge_sweeps(shards, out, stop)?;
    println!(
        "merged {} shard directories: {} of {} runs{}{}; wrote {}",
        shards.len(),
        r.rows,
        r.total,
        if r.rows == r.total {
            ""
        } else {
            " (incomplete)"
        },
        if r.failed > 0 {
            format!(", {} failed", r.failed)
        } else {
            String::new()
        },
        out.join("results.csv").display()
    );
    Ok(())
}
