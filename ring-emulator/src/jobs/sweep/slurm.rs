//! A sweep as a Slurm job array: task K of N runs `loopy sweep SPEC
//! --shard K/N --out DIR/shards/K`, and a merge job, held until every task
//! ended well (`--dependency=afterok:<array id>`), runs `loopy merge
//! DIR/shards/* --out DIR/merged`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What each array task asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmJob {
    /// The `loopy` binary the tasks run (an absolute path).
    pub loopy: PathBuf,
    /// The spec (an absolute path).
    pub spec: PathBuf,
    /// The sweep directory (an absolute path).
    pub out: PathBuf,
    /// Array tasks, one shard each.
    pub shards: usize,
    /// `--time` per task.
    pub time: String,
    /// `--mem` per task.
    pub mem: String,
    /// `--cpus-per-task` (and each task's `--jobs`).
    pub cpus_per_task: u32,
    /// `--partition`, if any.
    pub partition: Option<String>,
}

/// The scripts' file names under `DIR/slurm/`.
pub const ARRAY_SCRIPT: &str = "sweep.sbatch";
/// The merge job's script.
pub const MERGE_SCRIPT: &str = "merge.sbatch";

/// Why a Slurm step failed.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// `sbatch` is not on the PATH.
    #[error(
        "sbatch not found on PATH: --submit needs Slurm's sbatch (run it on the cluster's \
         login node); the scripts are written in {}, submit them there with `sbatch --parsable {}` \
         and then `sbatch --dependency=afterok:<array id> {}`",
        .0.display(), ARRAY_SCRIPT, MERGE_SCRIPT
    )]
    NoSbatch(PathBuf),
    /// sbatch could not be started.
    #[error("cannot start sbatch")]
    Start(#[source] std::io::Error),
    /// sbatch refused the job.
    #[error("sbatch refused {script}: {stderr}")]
    Refused {
        /// The script.
        script: &'static str,
        /// What sbatch said.
        stderr: String,
    },
    /// sbatch gave no job id.
    #[error("sbatch printed no job id for {script}: {stdout:?}")]
    NoJobId {
        /// The script.
        script: &'static str,
        /// What sbatch printed.
        stdout: String,
    },
}

/// `s` quoted for a POSIX shell.
fn sh(s: &Path) -> String {
    let s = s.to_string_lossy();
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn header(job: &SlurmJob, name: &str, cpus: u32, log: &str, array: bool) -> String {
    let mut s = String::from("#!/bin/sh\n");
    s.push_str(&format!("#SBATCH --job-name={name}\n"));
    if array {
        s.push_str(&format!("#SBATCH --array=0-{}\n", job.shards - 1));
    }
    s.push_str(&format!("#SBATCH --time={}\n", job.time));
    s.push_str(&format!("#SBATCH --mem={}\n", job.mem));
    s.push_str(&format!("#SBATCH --cpus-per-task={cpus}\n"));
    if let Some(p) = &job.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    let log = job.out.join("slurm").join(log);
    s.push_str(&format!("#SBATCH --output={}\n", log.to_string_lossy()));
    s.push_str("set -eu\n");
    s
}

/// The array script: one task per shard.
pub fn array_script(job: &SlurmJob) -> String {
    let mut s = header(job, "loopy-sweep", job.cpus_per_task, "shard-%a.out", true);
    s.push_str(&format!(
        "exec {} sweep {} --out {}/\"$SLURM_ARRAY_TASK_ID\" --shard \"$SLURM_ARRAY_TASK_ID/{}\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        sh(&job.loopy),
        sh(&job.spec),
        sh(&job.out.join("shards")),
        job.shards
    ));
    s
}

/// The merge script: every shard into `DIR/merged`.
pub fn merge_script(job: &SlurmJob) -> String {
    let mut s = header(job, "loopy-merge", 1, "merge.out", false);
    let shards: Vec<String> = (0..job.shards)
        .map(|k| sh(&job.out.join("shards").join(k.to_string())))
        .collect();
    s.push_str(&format!(
        "exec {} merge {} --out {}\n",
        sh(&job.loopy),
        shards.join(" "),
        sh(&job.out.join("merged"))
    ));
    s
}

/// Whether an executable `name` is on the PATH.
pub fn on_path(name: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            let p = d.join(name);
            p.is_file()
                && std::fs::metadata(&p).is_ok_and(|m| {
                    use std::os::unix::fs::PermissionsExt;
                    m.permissions().mode() & 0o111 != 0
                })
        })
    })
}

/// Submits `script` with `sbatch --parsable` and the extra `args`;
/// returns the job id.
fn sbatch(script: &'static str, dir: &Path, args: &[String]) -> Result<String, SlurmError> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(dir.join(script))
        .output()
        .map_err(SlurmError::Start)?;
    if !o.status.success() {
        return Err(SlurmError::Refused {
            script,
            stderr: String::from_utf8_lossy(&o.stderr).trim().to_string(),
        });
    }
    let stdout = String::from_utf8_lossy(&o.stdout).trim().to_string();
    // `--parsable` prints `ID` or `ID;CLUSTER`.
    let id = stdout.split(';').next().unwrap_or("").trim();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(SlurmError::NoJobId { script, stdout });
    }
    Ok(id.to_string())
}

/// Submits the array, then the merge held on it; returns both job ids.
pub fn submit(dir: &Path) -> Result<(String, String), SlurmError> {
    if !on_path("sbatch") {
        return Err(SlurmError::NoSbatch(dir.to_path_buf()));
    }
    let array = sbatch(ARRAY_SCRIPT, dir, &[])?;
    let merge = sbatch(
        MERGE_SCRIPT,
        dir,
        &[format!("--dependency=afterok:{array}")],
    )?;
    Ok((array, merge))
}
