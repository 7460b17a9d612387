//! The command line's jobs as a library, for bindings (the Python module):
//! each takes its arguments as `loopy` would, checked by the same parsers,
//! so a value out of range fails with the command line's own words, and
//! gives back what the command writes (summary JSON, trace columns).

use std::path::PathBuf;

use cell_firmware::dispersion::{analyze as dispersion_of, growth_rate};
use cell_firmware::Params;
use clap::Parser;
use nalgebra::Point2;

use crate::chain::Chain;
use crate::cli::analyze::{analysis, AnalyzeArgs};
use crate::cli::args::ModelArgs;
use crate::cli::run::{run_out, run_spec, RunArgs};
use crate::cli::CliError;
use crate::jobs::guard::check_seconds;
use crate::jobs::run::{build_ring, notes, run_into, RunSpec, TraceColumns};
use crate::jobs::{JobError, Stop};
use crate::measure::recorder::{params_map, physics_info, transport, RecorderConfig, RunAbout};
use crate::measure::recovery::Recovery;
use crate::measure::{Recorder, SAMPLE_DT};
use crate::output::paths::{check_outputs, Input, Output};
use crate::parse::{apply_overrides, parse_param, ParamOverride};
use crate::sim::faults::{Fault, FaultInjector, FaultSchedule};
use crate::sim::{Mode, Ring};
use crate::world::WorldRecorder;

/// Why a call failed, and which kind of error a binding raises for it.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// An argument the command line refuses, in its words.
    #[error("{0}")]
    Usage(String),
    /// The job refused to start or failed (boxed: a `CliError` is large).
    #[error(transparent)]
    Cli(Box<CliError>),
}

impl From<CliError> for ApiError {
    fn from(e: CliError) -> Self {
        ApiError::Cli(Box::new(e))
    }
}

/// What kind of failure an [`ApiError`] is (a binding's exception type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// A value out of its bound or of the wrong form.
    Value,
    /// A file that could not be read or written.
    Os,
    /// The run itself failed or was stopped.
    Runtime,
}

impl ApiError {
    /// The kind: `Os` when a file operation is among the causes.
    pub fn kind(&self) -> ErrorKind {
        let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(self);
        while let Some(e) = cause {
            if e.is::<std::io::Error>() {
                return ErrorKind::Os;
            }
            cause = e.source();
        }
        let ApiError::Cli(e) = self else {
            return ErrorKind::Value;
        };
        match **e {
            CliError::NoFile(_) => ErrorKind::Os,
            CliError::Job(JobError::Metrics { .. } | JobError::Interrupted { .. }) => {
                ErrorKind::Runtime
            }
            _ => ErrorKind::Value,
        }
    }

    /// The message with its causes, as `loopy` prints it after `error: `.
    pub fn message(&self) -> String {
        Chain(self).to_string()
    }
}

/// clap's message without its `error: ` prefix, usage and tip.
fn usage(e: clap::Error) -> ApiError {
    let text = e.to_string();
    let text = text.strip_prefix("error: ").unwrap_or(&text);
    let first = text.split("\n\n").next().unwrap_or(text);
    ApiError::Usage(first.trim_end().to_string())
}

/// `loopy run ARGS` parsed.
#[derive(Parser, Debug)]
#[command(name = "loopy run", no_binary_name = true)]
struct RunCommand {
    #[command(flatten)]
    args: RunArgs,
}

/// `loopy analyze ARGS` parsed.
#[derive(Parser, Debug)]
#[command(name = "loopy analyze", no_binary_name = true)]
struct AnalyzeCommand {
    #[command(flatten)]
    args: AnalyzeArgs,
}

/// `loopy dispersion ARGS` parsed.
#[derive(Parser, Debug)]
#[command(name = "loopy dispersion", no_binary_name = true)]
struct ModelCommand {
    #[command(flatten)]
    args: ModelArgs,
}

/// The checked run of `loopy run ARGS` (its flags, without `run`) and its
/// `--out`; no progress bar.
pub fn run_request<I, T>(args: I) -> Result<(RunSpec, PathBuf), ApiError>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cmd = RunCommand::try_parse_from(args).map_err(usage)?;
    let mut spec = run_spec(&cmd.args, &Stop::default())?;
    spec.progress = false;
    Ok((spec, run_out(&cmd.args).to_path_buf()))
}

/// A finished run: the summary as `summary.json` holds it and the trace.
#[derive(Debug)]
pub struct RunResult {
    /// `summary.json`'s text.
    pub summary_json: String,
    /// Every row `trace.csv` has (or would have).
    pub trace: TraceColumns,
}

/// Runs `spec`, writing `loopy run`'s files into `out` when given.
pub fn run(
    spec: &RunSpec,
    out: Option<&std::path::Path>,
    morphogens: bool,
) -> Result<RunResult, ApiError> {
    if let Some(dir) = out {
        let faults = Input::new("--faults", None);
        check_outputs(&[faults], &[Output::dir("--out", dir)]).map_err(CliError::from)?;
    }
    let mut trace = TraceColumns::new(spec.ring.params.cells as usize, morphogens);
    let outcome = run_into(spec, out, Some(&mut trace)).map_err(CliError::from)?;
    Ok(RunResult {
        summary_json: summary_json(&outcome.summary)?,
        trace,
    })
}

/// `value` as `OutputDir::write_json` writes it.
fn summary_json<T: serde::Serialize>(value: &T) -> Result<String, ApiError> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| ApiError::Usage(format!("the summary cannot be written as JSON: {e}")))?;
    text.push('\n');
    Ok(text)
}

/// `loopy analyze ARGS` (its flags and FILE, without `analyze`): what its
/// `--json` file holds, the window and the summary; files only where
/// `--out` or `--json` say.
pub fn analyze<I, T>(args: I) -> Result<String, ApiError>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cmd = AnalyzeCommand::try_parse_from(args).map_err(usage)?;
    let out = cmd.args.out_dir();
    let (a, _) = analysis(&cmd.args, out.as_deref(), &Stop::default())?;
    summary_json(&serde_json::json!({
        "window": a.window,
        "summary": a.measured.summary,
    }))
}

/// The linear growth rate of every ring mode, as `loopy dispersion` prints it.
#[derive(Clone, Debug, PartialEq)]
pub struct Dispersion {
    /// The parameters.
    pub params: Params,
    /// Growth rate of mode k = 0..=N/2, 1/s.
    pub growth: Vec<f64>,
    /// The lowest and highest unstable mode, if any.
    pub band: Option<(u32, u32)>,
    /// The predicted lobe count (`None`: the ring relaxes to a circle).
    pub lobes: Option<u32>,
    /// The fastest growing mode k > 0 and its rate.
    pub fastest: (u32, f64),
}

/// `loopy dispersion ARGS` (its flags, without `dispersion`).
pub fn dispersion<I, T>(args: I) -> Result<Dispersion, ApiError>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cmd = ModelCommand::try_parse_from(args).map_err(usage)?;
    let p = cmd.args.params().map_err(CliError::from)?;
    let r = dispersion_of(&p);
    Ok(Dispersion {
        params: p,
        growth: (0..=p.cells / 2)
            .map(|k| f64::from(growth_rate(&p, k)))
            .collect(),
        band: r.band,
        lobes: r.lobes,
        fastest: (r.fastest.0, f64::from(r.fastest.1)),
    })
}

/// One metric sample a [`Stepper`] keeps for its summary.
#[derive(Clone, Debug)]
struct Kept {
    t: f64,
    positions: Vec<Point2<f64>>,
    angles: Vec<f64>,
    closure_offset: f64,
}

impl Kept {
    fn of(ring: &Ring) -> Kept {
        let body = ring.body();
        Kept {
            t: ring.time_s(),
            positions: body.positions().to_vec(),
            angles: body.joint_angles().to_vec(),
            closure_offset: body.closure_offset(),
        }
    }
}

/// A ring stepped by its caller, built as `loopy run` builds it: its
/// faults applied at their times, the samples of its summary kept.
pub struct Stepper {
    spec: RunSpec,
    ring: Ring,
    injectors: Vec<FaultInjector>,
    /// The clean twin that measures each fault's recovery (fidelity mode,
    /// where faults can be injected).
    recovery: Option<Recovery>,
    /// The world block's measurements, in a world.
    world: Option<WorldRecorder>,
    sample_every: u64,
    kept: Vec<Kept>,
    wall_s: f64,
}

impl Stepper {
    /// The ring of `spec`; its faults may act up to the longest run.
    pub fn new(mut spec: RunSpec) -> Result<Stepper, ApiError> {
        spec.seconds = crate::limits::MAX_SECONDS;
        let mut ring = build_ring(&spec, false).map_err(CliError::from)?;
        let faults = spec.faults.clone();
        let injector = FaultInjector::new(faults, &mut ring, spec.seconds)
            .map_err(|e| CliError::from(JobError::from(e)))?;
        let dt = f64::from(spec.ring.params.dt);
        let kept = vec![Kept::of(&ring)];
        let recovery = (spec.mode == Mode::Fidelity).then(|| Recovery::new(&ring));
        let world = ring.body().world().map(|_| WorldRecorder::new(ring.body()));
        Ok(Stepper {
            sample_every: ((SAMPLE_DT / dt).round() as u64).max(1),
            spec,
            ring,
            injectors: vec![injector],
            recovery,
            world,
            kept,
            wall_s: 0.0,
        })
    }

    /// The ring.
    pub fn ring(&self) -> &Ring {
        &self.ring
    }

    /// Advances `ticks` ticks, as `loopy run` does, up to the longest run.
    pub fn step(&mut self, ticks: u64) -> Result<(), ApiError> {
        self.step_for(ticks, std::time::Duration::MAX).map(|_| ())
    }

    /// `Ok` when `ticks` more ticks stay within the longest run.
    pub fn check_step(&self, ticks: u64) -> Result<(), ApiError> {
        let dt = f64::from(self.spec.ring.params.dt);
        let after = (self.ring.ticks().saturating_add(ticks)) as f64 * dt;
        check_seconds("the ring's time after step", after, true).map_err(CliError::from)?;
        Ok(())
    }

    /// Advances up to `ticks` ticks, as [`Stepper::step`] does, stopping
    /// after the tick that used up `budget` of wall time; returns the ticks
    /// done (at least one unless `ticks` is 0). A caller that waits for
    /// Ctrl-C steps in such slices.
    pub fn step_for(&mut self, ticks: u64, budget: std::time::Duration) -> Result<u64, ApiError> {
        self.check_step(ticks)?;
        let started = std::time::Instant::now();
        let mut done = 0;
        let physics_every = self.spec.ring.physics_every();
        let dt = f64::from(self.spec.ring.params.dt);
        while done < ticks {
            for injector in &mut self.injectors {
                let started = injector
                    .apply_due(&mut self.ring)
                    .map_err(|e| CliError::from(JobError::from(e)))?;
                if let Some(r) = &mut self.recovery {
                    for fault in started {
                        r.started(fault, &self.ring);
                    }
                }
            }
            self.ring.tick().map_err(CliError::from)?;
            if let Some(r) = &mut self.recovery {
                r.observe(&self.ring);
            }
            if let Some(w) = &mut self.world {
                if self.ring.ticks().is_multiple_of(physics_every) {
                    let t = self.ring.time_s();
                    w.observe(t, physics_every as f64 * dt, self.ring.body());
                }
            }
            if self.ring.ticks().is_multiple_of(self.sample_every) {
                self.kept.push(Kept::of(&self.ring));
            }
            done += 1;
            if started.elapsed() >= budget {
                break;
            }
        }
        self.wall_s += started.elapsed().as_secs_f64();
        Ok(done)
    }

    /// Changes parameters from the next tick on: `key=value` overrides of
    /// the present ones, bounds as for `--param`.
    pub fn set_params(&mut self, overrides: &[String]) -> Result<(), ApiError> {
        let parsed = overrides
            .iter()
            .map(|o| parse_param(o))
            .collect::<Result<Vec<ParamOverride>, _>>()
            .map_err(CliError::from)?;
        let p = apply_overrides(self.spec.ring.params, &parsed).map_err(CliError::from)?;
        self.ring.set_params(p).map_err(CliError::from)?;
        self.spec.ring.params = p;
        Ok(())
    }

    /// Turns cell `id`'s servo torque off (the paper's actuator failure).
    pub fn fail(&mut self, id: usize) -> Result<(), ApiError> {
        let cells = self.ring.len();
        let id16 = u32::try_from(id).ok().filter(|&i| (i as usize) < cells);
        let Some(id16) = id16 else {
            return Err(CliError::from(crate::sim::RingError::NoSuchCell {
                what: "fail",
                cell: id,
                cells,
            })
            .into());
        };
        self.ring.set_torque(id, false);
        if !self.spec.fail.contains(&id16) {
            self.spec.fail.push(id16);
        }
        Ok(())
    }

    /// Schedules `fault` (as for `--fault`, its time on the ring's clock;
    /// a time already passed acts before the next tick).
    pub fn inject(&mut self, fault: &str) -> Result<(), ApiError> {
        let f: Fault = fault
            .parse()
            .map_err(|e| CliError::from(JobError::from(e)))?;
        let schedule = FaultSchedule::new(vec![f]);
        let injector = FaultInjector::new(schedule, &mut self.ring, crate::limits::MAX_SECONDS)
            .map_err(|e| CliError::from(JobError::from(e)))?;
        self.injectors.push(injector);
        Ok(())
    }

    /// The summary of the run so far, as `loopy run` for this long writes
    /// it, with the recovery of every fault and the world block.
    pub fn summary_json(&self) -> Result<String, ApiError> {
        let ticks = self.ring.ticks();
        let window_from = ((ticks / 2) * self.spec.ring.tick_ns()) as f64 * 1e-9;
        let mut kept: Vec<&Kept> = self.kept.iter().collect();
        let last = Kept::of(&self.ring);
        if !ticks.is_multiple_of(self.sample_every) {
            kept.push(&last);
        }
        let mut recorder = Recorder::new(&RecorderConfig {
            cells: self.ring.len(),
            window_from,
            capacity: kept.len(),
        })
        .map_err(|e| metrics(0.0, e))?;
        for (i, k) in kept.iter().enumerate() {
            recorder
                .sample(k.t, &k.positions, &k.angles)
                .map_err(|e| metrics(k.t, e))?;
            if i > 0 {
                recorder.closure_offset(k.closure_offset);
            }
        }
        let p = &self.spec.ring.params;
        let mut measured = recorder.finish(RunAbout {
            preset: &self.spec.preset,
            params: params_map(p),
            transport: transport(p),
            mode: self.spec.mode.name(),
            seconds: self.ring.time_s(),
            wall_s: self.wall_s,
            link_errors: self.ring.link_errors(),
            servo_bus: self.ring.servo_errors(),
            physics: physics_info(&self.spec.ring.body),
            notes: notes(&self.spec, &self.ring, None),
        });
        measured.summary.chemistry = Some(self.ring.chemistry());
        if let Some(w) = &self.world {
            let omega_ce = measured.summary.omega_ce;
            measured.summary.world = w.finish(self.ring.body(), omega_ce);
            measured.summary.physics.world = Some(crate::world::WORLD_MODEL.to_string());
        }
        if let Some(r) = &self.recovery {
            measured.summary.faults = r.finish(&self.ring);
        }
        summary_json(&measured.summary)
    }
}

fn metrics(t: f64, error: crate::measure::MetricsError) -> ApiError {
    CliError::from(JobError::Metrics { t, error }).into()
}
