//! `loopy analyze`, `loopy replay` and `loopy export body`: motion from
//! elsewhere measured, a goal schedule replayed, the body as a file.

use std::collections::BTreeMap;
use std::path::PathBuf;

use cell_firmware::Params;
use clap::{Args, Subcommand};

use super::args::{choice, BodyArgs, BudgetArgs, WorldArgs};
use super::report::Figures;
use super::signals::JOB_STOP_HELP;
use super::CliError;
use crate::body::{BodyFile, Friction, ServoModel};
use crate::jobs::analyze::{analyze, write, Analysis, AnalyzeSpec};
use crate::jobs::replay::{replay, split_file, ReplaySpec};
use crate::jobs::run::TRACE_DT;
use crate::jobs::{JobError, Stop};
use crate::measure::recorder::physics_info;
use crate::output::paths::{check_outputs, Input, Output};
use crate::output::{OutputDir, MODEL_RECORDING};
use crate::parse::{duration, parse_cells, parse_param, real, seconds, ArgError};
use crate::recording::{read, Format, MaxGap, ReadOptions, Recording, SignedAxis};
use cell_firmware::Bound;

/// Arguments of `loopy analyze`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
pub struct AnalyzeArgs {
    /// The recording: a loopy trace.csv, a Vicon Nexus CSV (Trajectories)
    /// or a C3D file, told apart by their content.
    file: PathBuf,
    /// Output directory for summary.json, omega.png and ring.html
    /// [default: analysis, unless only --json is given].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the window's figures and the summary as one JSON file
    /// (for scripts); alone, only this file is written.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// The cells' markers in ring order, e.g. `C00,C01,...` or
    /// `Loopy:C00,...` (at least 3) [default: every labelled marker in
    /// file order].
    #[arg(long, value_name = "NAME,...", value_parser = parse_markers)]
    markers: Option<Markers>,
    /// Start of the settled window, s of the recording's time, from 0 to
    /// 100000 [default: the midpoint of the frames analysed].
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = duration("--from"))]
    from: Option<f64>,
    /// Last time analysed, s, > 0 and <= 100000 [default: the end].
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = seconds("--to"))]
    to: Option<f64>,
    /// What produced the motion, named in the summary and the figures,
    /// e.g. `mujoco-contacts`; 1 to 64 printable characters.
    #[arg(long, value_name = "NAME", default_value = MODEL_RECORDING, value_parser = parse_model)]
    model: String,
    /// The motion's transport speed or grid spacing, `v=VALUE` or
    /// `s=VALUE` (repeatable, bounds as for run); with both, the analytic
    /// omega_mc is given.
    #[arg(long = "param", value_name = "v=|s=VALUE", value_parser = parse_transport)]
    params: Vec<(String, f64)>,
    /// Longest gap of a marker that is filled by interpolation, s, from 0
    /// to 100000; longer gaps are excluded from the metrics.
    #[arg(long, value_name = "SECONDS", default_value = "0.5", allow_negative_numbers = true, value_parser = duration("--max-gap"))]
    max_gap: f64,
    /// The file's up axis (+X, -X, +Y, -Y, +Z, -Z) [default: found from the
    /// floor plane].
    #[arg(long, value_name = "AXIS", allow_hyphen_values = true, value_parser = parse_axis)]
    vertical: Option<SignedAxis>,
    /// Read the file as this format instead of telling it from the content.
    #[arg(long, value_parser = choice::<Format>())]
    format: Option<Format>,
}

impl AnalyzeArgs {
    /// `--out`, if given.
    pub(crate) fn out_dir(&self) -> Option<PathBuf> {
        self.out.clone()
    }
}

/// A `--markers` list.
#[derive(Clone, Debug, PartialEq)]
pub struct Markers(pub Vec<String>);

fn parse_markers(s: &str) -> Result<Markers, String> {
    let names: Vec<String> = s.split(',').map(|m| m.trim().to_string()).collect();
    if names.iter().any(String::is_empty) {
        return Err(format!(
            "{s:?} has an empty entry; list marker names like C00,C01,C02"
        ));
    }
    Ok(Markers(names))
}

/// Longest `--model` name.
const MODEL_MAX: usize = 64;

fn parse_model(s: &str) -> Result<String, String> {
    let ok = (1..=MODEL_MAX).contains(&s.chars().count()) && !s.chars().any(char::is_control);
    if ok {
        Ok(s.to_string())
    } else {
        Err(format!(
            "must be 1 to {MODEL_MAX} printable characters, got {} characters",
            s.chars().count()
        ))
    }
}

fn parse_axis(s: &str) -> Result<SignedAxis, String> {
    SignedAxis::parse(s)
        .ok_or_else(|| format!("{s:?} is not an axis; one of +X, -X, +Y, -Y, +Z, -Z"))
}

/// `v=VALUE` or `s=VALUE`, checked against the parameter's bound; the
/// error with its cause, since clap prints only an error's own message.
fn parse_transport(s: &str) -> Result<(String, f64), String> {
    transport(s).map_err(|e| crate::chain::Chain(&e).to_string())
}

fn transport(s: &str) -> Result<(String, f64), ArgError> {
    let o = parse_param(s)?;
    let limit = match o.key.as_str() {
        "v" | "s" => Params::limit(&o.key),
        _ => None,
    };
    let Some(limit) = limit else {
        return Err(ArgError::NotTransport(o.key));
    };
    limit.check(o.value).map_err(|error| ArgError::Param {
        key: o.key.clone(),
        error,
    })?;
    Ok((o.key, f64::from(o.value)))
}

/// The analysis `a` asks for, written to `out` (a directory) and to
/// `--json` when given; nothing is written unless it all succeeds.
pub(crate) fn analysis(
    a: &AnalyzeArgs,
    out: Option<&std::path::Path>,
    stop: &Stop,
) -> Result<(Analysis, Recording), CliError> {
    let outputs = out.iter().map(|p| Output::dir("--out", p));
    let outputs: Vec<_> = outputs
        .chain(a.json.iter().map(|p| Output::file("--json", p)))
        .collect();
    check_outputs(&[Input::new("FILE", a.file.as_path())], &outputs)?;
    let opts = ReadOptions {
        format: a.format,
        markers: a.markers.clone().map(|m| m.0),
        max_gap: MaxGap::Seconds(a.max_gap),
        vertical: a.vertical,
        ..ReadOptions::default()
    };
    let rec = read(&a.file, &opts).map_err(JobError::from)?;
    let spec = AnalyzeSpec {
        from: a.from,
        to: a.to,
        model: a.model.clone(),
        params: a.params.iter().cloned().collect::<BTreeMap<_, _>>(),
    };
    let analysis = analyze(&rec, &spec, stop)?;
    write(&analysis, &rec, out, a.json.as_deref(), stop)?;
    Ok((analysis, rec))
}

/// `loopy analyze`: nothing is written unless the whole analysis succeeds.
pub fn cmd_analyze(a: AnalyzeArgs, stop: &Stop) -> Result<(), CliError> {
    let out = match (&a.out, &a.json) {
        (None, None) => Some(PathBuf::from("analysis")),
        (o, _) => o.clone(),
    };
    let (analysis, rec) = analysis(&a, out.as_deref(), stop)?;
    let s = &analysis.measured.summary;
    let src = &rec.source;
    println!(
        "{}: {}, {} Hz, {} frames, {} markers; {} frames interpolated, {} excluded in {} gaps",
        a.file.display(),
        src.format,
        (src.frame_rate_hz * 1e4).round() / 1e4,
        src.frames,
        src.marker_count,
        src.interpolated_frames,
        src.excluded_frames,
        src.gaps.len()
    );
    let w = &analysis.window;
    println!(
        "window             t = {} to {} s ({:.3} s measured; {})",
        w.t0,
        w.t1,
        w.measured_s,
        s.physics.describe()
    );
    println!("{}", Figures(s));
    println!(
        "tangential speed   {:.4} m/s in the valleys, {:.4} m/s at the lobe tips (mean |v| about the centroid)",
        w.speed_valleys_m_s, w.speed_tips_m_s
    );
    for p in out.iter().chain(a.json.iter()) {
        println!("wrote              {}", p.display());
    }
    Ok(())
}

/// Arguments of `loopy replay`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
pub struct ReplayArgs {
    /// The goal schedule (goals.csv of `loopy run --goals`).
    #[arg(long, value_name = "FILE")]
    goals: PathBuf,
    /// The body (body.json of `loopy export body`) [default: the default
    /// body with --friction and --servo].
    #[arg(long, value_name = "FILE", conflicts_with_all = ["friction", "servo"])]
    body: Option<PathBuf>,
    #[command(flatten)]
    models: BodyArgs,
    #[command(flatten)]
    world: WorldArgs,
    /// The trace to write.
    #[arg(long, value_name = "FILE", default_value = "trace.csv")]
    out: PathBuf,
    /// Robot seconds between rows of the trace, > 0 and <= 100000.
    #[arg(long, value_name = "SECONDS", default_value_t = TRACE_DT, allow_negative_numbers = true, value_parser = seconds("--trace-every"))]
    trace_every: f64,
    #[command(flatten)]
    budget: BudgetArgs,
}

/// `loopy replay`.
pub fn cmd_replay(a: ReplayArgs, stop: &Stop) -> Result<(), CliError> {
    let inputs = [
        Input::new("--goals", a.goals.as_path()),
        Input::new("--body", a.body.as_deref()),
        Input::new("--world", a.world.world.as_deref()),
    ];
    check_outputs(&inputs, &[Output::file("--out", &a.out)])?;
    let (cells, body, carried) = match &a.body {
        Some(p) => {
            let (c, b, w) = BodyFile::read_with_world(p).map_err(JobError::from)?;
            (Some(c), b, w)
        }
        None => (
            None,
            a.models.body((Friction::Viscous, ServoModel::Stiff)),
            None,
        ),
    };
    let world = match (carried, &a.world.world) {
        (Some(_), Some(_)) => {
            return Err(ArgError::Conflict {
                flag: "--world",
                why: "the --body file carries a world already (loopy export body --world); give one of the two",
            }
            .into())
        }
        (Some(w), None) => Some(std::sync::Arc::new(w)),
        (None, Some(p)) => Some(std::sync::Arc::new(crate::world::World::read(p)?)),
        (None, None) => None,
    };
    let spec = ReplaySpec {
        goals: a.goals,
        body,
        cells,
        out: a.out,
        trace_every: a.trace_every,
        guard: a.budget.guard(stop),
        world,
    };
    let o = replay(&spec)?;
    println!(
        "replayed           {} steps, {:.3} s of robot time, {} cells ({}) in {:.1} s",
        o.steps,
        o.seconds,
        o.cells,
        physics_info(&spec.body).describe(),
        o.wall_s
    );
    println!(
        "wrote              {} ({} rows)",
        spec.out.display(),
        o.trace_rows
    );
    Ok(())
}

/// Arguments of `loopy export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    #[command(subcommand)]
    what: ExportWhat,
}

#[derive(Subcommand, Debug)]
enum ExportWhat {
    /// The body's parameters as body.json (for `loopy replay` and
    /// validation/mujoco).
    Body(ExportBodyArgs),
}

/// Arguments of `loopy export body`.
#[derive(Args, Debug)]
pub struct ExportBodyArgs {
    /// Number of cells in the ring, 3 to 16777215.
    #[arg(long, default_value_t = 36, allow_negative_numbers = true, value_parser = parse_cells)]
    cells: u32,
    #[command(flatten)]
    models: BodyArgs,
    /// Mass of one cell, kg, > 0 and <= 100 (only engines with inertia
    /// use it) [default: 0.12, an estimate].
    #[arg(long, value_name = "KG", allow_negative_numbers = true, value_parser = real("--mass-per-cell", Bound::<f64>::positive_to(100.0)))]
    mass_per_cell: Option<f64>,
    /// A world file (docs/environment.md) to carry in body.json under
    /// `world`, checked against the body and the ring at t = 0; `loopy
    /// replay --body` and validation/mujoco then run in that world.
    #[arg(long, value_name = "FILE")]
    world: Option<PathBuf>,
    /// Where to write it.
    #[arg(long, value_name = "FILE", default_value = "body.json")]
    out: PathBuf,
}

/// `loopy export`.
pub fn cmd_export(a: ExportArgs) -> Result<(), CliError> {
    match a.what {
        ExportWhat::Body(b) => {
            let world = Input::new("--world", b.world.as_deref());
            check_outputs(&[world], &[Output::file("--out", &b.out)])?;
            let mut cfg = b.models.body((Friction::Viscous, ServoModel::Stiff));
            if let Some(m) = b.mass_per_cell {
                cfg.mass_per_cell = m;
            }
            let mut file = BodyFile::new(b.cells as usize, &cfg);
            if let Some(path) = &b.world {
                let text = crate::bounded::read_to_string_within(
                    path,
                    crate::world::MAX_WORLD_FILE_BYTES,
                    "world file",
                )
                .map_err(|source| crate::world::WorldFileError::Io {
                    path: path.clone(),
                    source,
                })?;
                file = file.with_world(path, text, &cfg).map_err(JobError::from)?;
            }
            let (dir, name) = split_file(&b.out)?;
            let mut d = OutputDir::create(&dir).map_err(JobError::from)?;
            d.write(&name, file.to_json_pretty().as_bytes())
                .map_err(JobError::from)?;
            d.commit().map_err(JobError::from)?;
            println!("wrote              {}", b.out.display());
            Ok(())
        }
    }
}
