//! A sweep spec (TOML): a base run, a list of runs and the axes of a grid,
//! read with serde (`deny_unknown_fields`) and checked value by value, each
//! error naming the file, the line and the bound, before any run starts.
//! The format is in docs/sweep.md.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use cell_firmware::params::{CELLS_LIMIT, CELLS_MAX};
use cell_firmware::{Bound, Params, Preset, SyncMode};
use serde::{Deserialize, Serialize};
use strum::VariantArray;
use toml::{Spanned, Value};

use crate::body::{Friction, ServoModel};
use crate::bounded::read_to_string_within;
use crate::jobs::MAX_SECONDS;
use crate::sim::faults::{Fault, FaultSchedule};
use crate::sim::Mode;

pub use super::args::{Job, RunArgs, WorldSource};

/// Most runs a spec may expand to.
pub const MAX_RUNS: usize = 100_000;
/// Largest spec file read, bytes.
pub const MAX_SPEC_BYTES: u64 = 1_000_000;
/// Most array tasks a Slurm sweep is split into (Slurm's default
/// `MaxArraySize` is 1001).
pub const MAX_SHARDS: i128 = 1000;
/// The bound of `cpus_per_task`.
pub const CPUS_PER_TASK: Bound<i128> = Bound::whole(1, 1024);

/// A spec that cannot be run: the file, the line (1-based, 0 for the whole
/// file) and what is wrong, with the bound it breaks.
#[derive(Debug, thiserror::Error)]
#[error("{}:{line}: {message}", file.display())]
pub struct SpecError {
    /// The spec file.
    pub file: PathBuf,
    /// The line of the offending value.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    /// Its place in the sweep (0-based); shards own runs by it.
    pub index: usize,
    /// Its directory under `runs/`.
    pub id: String,
    /// The values the list entry and the axes gave it, by key, as written
    /// in the spec (the table's first columns).
    pub varied: Vec<(String, serde_json::Value)>,
    /// Its arguments.
    pub args: RunArgs,
}

/// The `[slurm]` table: what each array task asks for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlurmSettings {
    /// `--time` of each task (Slurm's forms, e.g. `00:30:00`).
    pub time: Option<String>,
    /// `--mem` of each task (e.g. `2G`).
    pub mem: Option<String>,
    /// `--cpus-per-task`.
    pub cpus_per_task: Option<u32>,
    /// Array tasks (shards).
    pub shards: Option<usize>,
    /// `--partition`, if any.
    pub partition: Option<String>,
}

/// A read and checked spec.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    /// The file it was read from.
    pub file: PathBuf,
    /// Every run, in order.
    pub runs: Vec<SweepRun>,
    /// The keys the runs vary, in order (list keys, then axes).
    pub varied: Vec<String>,
    /// The `[slurm]` table.
    pub slurm: SlurmSettings,
}

/// The run keys besides the parameters (which are `Params::KEYS`).
const RUN_KEYS: [&str; 16] = [
    "cells",
    "preset",
    "seconds",
    "mode",
    "friction",
    "servo",
    "sync",
    "fail",
    "faults",
    "fault",
    "seed",
    "bit_flip_rate",
    "drop_rate",
    "trace_every",
    "world",
    "noise",
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    #[serde(default)]
    base: Keys,
    #[serde(default)]
    run: Vec<Keys>,
    #[serde(default)]
    axis: Vec<Axis>,
    #[serde(default)]
    slurm: SlurmKeys,
}

/// The keys of `[base]` and of each `[[run]]`: `loopy run`'s flags.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Keys {
    cells: Option<Spanned<Value>>,
    preset: Option<Spanned<Value>>,
    seconds: Option<Spanned<Value>>,
    mode: Option<Spanned<Value>>,
    friction: Option<Spanned<Value>>,
    servo: Option<Spanned<Value>>,
    sync: Option<Spanned<Value>>,
    fail: Option<Spanned<Value>>,
    faults: Option<Spanned<Value>>,
    fault: Option<Spanned<Value>>,
    seed: Option<Spanned<Value>>,
    bit_flip_rate: Option<Spanned<Value>>,
    drop_rate: Option<Spanned<Value>>,
    trace_every: Option<Spanned<Value>>,
    world: Option<Spanned<Value>>,
    noise: Option<Spanned<Value>>,
    params: Option<Spanned<BTreeMap<String, Spanned<Value>>>>,
}

impl Keys {
    /// The values given, in [`RUN_KEYS`] order, then the parameters.
    fn settings(&self) -> Vec<(&str, &Spanned<Value>)> {
        let fields = [
            &self.cells,
            &self.preset,
            &self.seconds,
            &self.mode,
            &self.friction,
            &self.servo,
            &self.sync,
            &self.fail,
            &self.faults,
            &self.fault,
            &self.seed,
            &self.bit_flip_rate,
            &self.drop_rate,
            &self.trace_every,
            &self.world,
            &self.noise,
        ];
        let mut out: Vec<(&str, &Spanned<Value>)> = RUN_KEYS
            .iter()
            .zip(fields)
            .filter_map(|(&k, v)| v.as_ref().map(|v| (k, v)))
            .collect();
        if let Some(p) = &self.params {
            out.extend(p.get_ref().iter().map(|(k, v)| (k.as_str(), v)));
        }
        out
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Axis {
    key: Spanned<String>,
    values: Spanned<Vec<Spanned<Value>>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SlurmKeys {
    time: Option<Spanned<String>>,
    mem: Option<Spanned<String>>,
    cpus_per_task: Option<Spanned<i64>>,
    shards: Option<Spanned<i64>>,
    partition: Option<Spanned<String>>,
}

/// The spec's text, to turn a byte offset into a line.
struct Source<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Source<'_> {
    fn line(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }

    fn error<T>(&self, span: &Spanned<T>, message: impl Into<String>) -> SpecError {
        SpecError {
            file: self.file.to_path_buf(),
            line: self.line(span.span().start),
            message: message.into(),
        }
    }
}

/// Reads and checks the spec at `path`; relative fault files are found
/// beside it.
pub fn read_spec(path: &Path) -> Result<SweepSpec, SpecError> {
    let text =
        read_to_string_within(path, MAX_SPEC_BYTES, "a sweep spec").map_err(|e| SpecError {
            file: path.to_path_buf(),
            line: 0,
            message: format!("cannot read: {e}"),
        })?;
    parse_spec(path, &text)
}

/// Parses and checks spec `text`, read from `path`.
pub fn parse_spec(path: &Path, text: &str) -> Result<SweepSpec, SpecError> {
    let src = Source { file: path, text };
    let file: SpecFile = toml::from_str(text).map_err(|e| SpecError {
        file: path.to_path_buf(),
        line: e.span().map_or(0, |s| src.line(s.start)),
        message: e.message().trim().to_string(),
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut base = RunArgs::default();
    for (key, value) in file.base.settings() {
        apply(&mut base, key, value.get_ref(), dir).map_err(|m| src.error(value, m))?;
    }
    // Every axis value is checked on its own before the grid is built.
    let mut seen: Vec<&str> = Vec::new();
    for axis in &file.axis {
        let key = axis.key.get_ref().as_str();
        if seen.contains(&key) {
            return Err(src.error(&axis.key, format!("axis {key:?} is given twice")));
        }
        seen.push(key);
        if !RUN_KEYS.contains(&key) && Params::limit(key).is_none() {
            return Err(src.error(&axis.key, unknown_key(key)));
        }
        if axis.values.get_ref().is_empty() {
            return Err(src.error(
                &axis.values,
                format!("axis {key:?} has no values (give at least one)"),
            ));
        }
        for v in axis.values.get_ref() {
            apply(&mut base.clone(), key, v.get_ref(), dir).map_err(|m| src.error(v, m))?;
        }
    }
    let entries: Vec<Vec<(&str, &Spanned<Value>)>> = if file.run.is_empty() {
        vec![Vec::new()]
    } else {
        file.run.iter().map(Keys::settings).collect()
    };
    let mut varied: Vec<String> = Vec::new();
    for (k, _) in entries.iter().flatten() {
        if !varied.iter().any(|v| v == k) {
            varied.push(k.to_string());
        }
    }
    for a in &file.axis {
        let k = a.key.get_ref();
        if varied.contains(k) {
            return Err(src.error(&a.key, format!("{k:?} is both an axis and a [[run]] key")));
        }
        varied.push(k.clone());
    }
    let lens: Vec<usize> = file.axis.iter().map(|a| a.values.get_ref().len()).collect();
    let total = lens
        .iter()
        .try_fold(entries.len(), |n, &m| n.checked_mul(m))
        .unwrap_or(usize::MAX);
    if total > MAX_RUNS {
        return Err(SpecError {
            file: path.to_path_buf(),
            line: 0,
            message: format!("the spec expands to {total} runs; at most {MAX_RUNS} are allowed"),
        });
    }
    let width = total.saturating_sub(1).to_string().len().max(4);
    let mut runs = Vec::with_capacity(total);
    for entry in &entries {
        for at in super::grid(&lens) {
            let mut settings = entry.clone();
            settings.extend(
                file.axis
                    .iter()
                    .zip(at)
                    .map(|(a, i)| (a.key.get_ref().as_str(), &a.values.get_ref()[i])),
            );
            let index = runs.len();
            runs.push(resolve(&src, dir, &base, &settings, index, width)?);
        }
    }
    Ok(SweepSpec {
        file: path.to_path_buf(),
        runs,
        varied,
        slurm: slurm_settings(&src, &file.slurm)?,
    })
}

/// The run of `settings` on top of `base`, checked as a whole.
fn resolve(
    src: &Source<'_>,
    dir: &Path,
    base: &RunArgs,
    settings: &[(&str, &Spanned<Value>)],
    index: usize,
    width: usize,
) -> Result<SweepRun, SpecError> {
    let mut args = base.clone();
    for (key, value) in settings {
        apply(&mut args, key, value.get_ref(), dir).map_err(|m| src.error(value, m))?;
    }
    let id = format!("{index:0width$}");
    let varied: Vec<(String, serde_json::Value)> = settings
        .iter()
        .map(|(k, v)| (k.to_string(), json_of(v.get_ref())))
        .collect();
    let whole_run = |m: String| {
        let what: Vec<String> = varied.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let message = format!("run {id} ({}): {m}", what.join(", "));
        match settings.first() {
            Some((_, v)) => src.error(v, message),
            None => SpecError {
                file: src.file.to_path_buf(),
                line: 0,
                message,
            },
        }
    };
    check_run(&args).map_err(whole_run)?;
    Ok(SweepRun {
        index,
        id,
        varied,
        args,
    })
}

/// What only the whole run can tell: the parameters together, the failed
/// cells against the ring, faults against the mode.
fn check_run(args: &RunArgs) -> Result<(), String> {
    let params = args
        .params()
        .map_err(|e| crate::chain::Chain(&e).to_string())?;
    if let Some(&id) = args.fail.iter().find(|&&id| id >= args.cells) {
        return Err(format!(
            "fail: cell {id} does not exist in a ring of {} cells (IDs run 0..{})",
            args.cells,
            args.cells - 1
        ));
    }
    let mode: Mode = args.mode.parse().map_err(|_| args.mode.clone())?;
    crate::sim::RingConfig::new(params)
        .check_bus(mode)
        .map_err(|e| crate::chain::Chain(&e).to_string())?;
    if !args.faults.is_empty() && mode != Mode::Fidelity {
        return Err("faults are injected in fidelity mode only (mode = \"fidelity\")".into());
    }
    args.world()?;
    Ok(())
}

/// The spec's value as the table shows it: numbers and text as given,
/// arrays as their elements joined by spaces.
fn json_of(v: &Value) -> serde_json::Value {
    match v {
        Value::Float(x) => serde_json::Number::from_f64(*x)
            .map_or(serde_json::Value::Null, serde_json::Value::Number),
        Value::Array(a) => serde_json::Value::String(
            a.iter()
                .map(|x| super::table::cell_text(&json_of(x)))
                .collect::<Vec<_>>()
                .join(" "),
        ),
        other => serde_json::to_value(other).unwrap_or(serde_json::Value::Null),
    }
}

fn kind(v: &Value) -> &'static str {
    v.type_str()
}

fn number(key: &str, v: &Value) -> Result<f64, String> {
    match v {
        Value::Integer(i) => Ok(*i as f64),
        Value::Float(x) => Ok(*x),
        other => Err(format!("{key} must be a number, got {}", kind(other))),
    }
}

fn real(key: &str, v: &Value, bound: Bound<f64>) -> Result<f64, String> {
    let x = number(key, v)?;
    if bound.contains(x) {
        Ok(x)
    } else {
        Err(format!("{key} must be {bound}, got {x}"))
    }
}

fn whole(key: &str, v: &Value, bound: Bound<i128>) -> Result<i128, String> {
    match v {
        Value::Integer(i) if bound.contains(i128::from(*i)) => Ok(i128::from(*i)),
        Value::Integer(i) => Err(format!("{key} must be {bound}, got {i}")),
        other => Err(format!("{key} must be {bound}, got {}", kind(other))),
    }
}

fn text<'v>(key: &str, v: &'v Value) -> Result<&'v str, String> {
    v.as_str()
        .ok_or_else(|| format!("{key} must be a string, got {}", kind(v)))
}

/// One of `E`'s names.
fn name<E>(key: &str, v: &Value) -> Result<String, String>
where
    E: VariantArray + FromStr + Copy + 'static,
    &'static str: From<E>,
{
    let t = text(key, v)?;
    match t.parse::<E>() {
        Ok(e) => Ok(<&str>::from(e).to_string()),
        Err(_) => {
            let names: Vec<&str> = E::VARIANTS.iter().map(|&e| e.into()).collect();
            Err(format!(
                "{key} must be one of {}, got {t:?}",
                names.join(", ")
            ))
        }
    }
}

fn array<'v>(key: &str, v: &'v Value) -> Result<&'v [Value], String> {
    v.as_array()
        .map(Vec::as_slice)
        .ok_or_else(|| format!("{key} must be an array, got {}", kind(v)))
}

/// Sets `key` of `args` to `v`; fault files are read relative to `dir`.
fn apply(args: &mut RunArgs, key: &str, v: &Value, dir: &Path) -> Result<(), String> {
    let cells = {
        let b = CELLS_LIMIT.bound;
        Bound::whole(b.min as i128, b.max as i128)
    };
    match key {
        "cells" => args.cells = whole(key, v, cells)? as u32,
        "preset" => {
            let t = text(key, v)?;
            let p: Preset = t
                .parse()
                .map_err(|_| crate::parse::ArgError::Preset(t.to_string()).to_string())?;
            args.preset = p.name().to_string();
        }
        "seconds" => args.seconds = real(key, v, Bound::<f64>::positive_to(MAX_SECONDS))?,
        "trace_every" => args.trace_every = real(key, v, Bound::<f64>::positive_to(MAX_SECONDS))?,
        "mode" => args.mode = name::<Mode>(key, v)?,
        "friction" => args.friction = name::<Friction>(key, v)?,
        "servo" => args.servo = name::<ServoModel>(key, v)?,
        "sync" => args.sync = name::<SyncMode>(key, v)?,
        "seed" => args.seed = whole(key, v, Bound::whole(0, i128::from(i64::MAX)))? as u64,
        "bit_flip_rate" => args.bit_flip_rate = real(key, v, Bound::closed(0.0, 1.0))?,
        "drop_rate" => args.drop_rate = real(key, v, Bound::closed(0.0, 1.0))?,
        "noise" => args.noise = Some(real(key, v, crate::parse::PROBABILITY)?),
        "fail" => {
            let ids = Bound::whole(0, i128::from(CELLS_MAX) - 1);
            let mut fail = Vec::new();
            for x in array(key, v)? {
                let id = whole("fail: a cell ID", x, ids)? as u32;
                if fail.contains(&id) {
                    return Err(format!("fail: cell ID {id} is listed twice"));
                }
                fail.push(id);
            }
            args.fail = fail;
        }
        "fault" => {
            let mut faults = Vec::new();
            for x in array(key, v)? {
                let f: Fault = text("fault: an entry", x)?.parse().map_err(
                    |e: crate::sim::faults::FaultError| {
                        format!("fault: {}", crate::chain::Chain(&e))
                    },
                )?;
                faults.push(f.to_string());
            }
            args.faults = faults;
        }
        "world" if text(key, v)?.is_empty() => args.world = None,
        "world" => {
            let name = text(key, v)?;
            let file = dir.join(name);
            let text = crate::bounded::read_to_string_within(
                &file,
                crate::world::MAX_WORLD_FILE_BYTES,
                "world file",
            )
            .map_err(|e| format!("world: {}: {}", file.display(), crate::chain::Chain(&e)))?;
            crate::world::World::parse(Path::new(name), &text)
                .map_err(|e| format!("world: {}", crate::chain::Chain(&e)))?;
            args.world = Some(WorldSource {
                file: name.to_string(),
                text,
            });
        }
        "faults" => {
            let file = dir.join(text(key, v)?);
            let faults = FaultSchedule::read(&file)
                .map_err(|e| format!("faults: {}", crate::chain::Chain(&e)))?;
            args.faults = faults.iter().map(ToString::to_string).collect();
        }
        _ => match Params::limit(key) {
            Some(limit) => {
                let x = number(key, v)?;
                limit
                    .check(x as f32)
                    .map_err(|e| crate::chain::Chain(&e).to_string())?;
                args.params.insert(key.to_string(), f64::from(x as f32));
            }
            None => return Err(unknown_key(key)),
        },
    }
    Ok(())
}

fn unknown_key(key: &str) -> String {
    format!(
        "unknown key {key:?} (known: {}, and the parameters {})",
        RUN_KEYS.join(", "),
        Params::KEYS.join(", ")
    )
}

fn slurm_settings(src: &Source<'_>, k: &SlurmKeys) -> Result<SlurmSettings, SpecError> {
    let mut s = SlurmSettings::default();
    if let Some(t) = &k.time {
        s.time = Some(check_time(t.get_ref()).map_err(|m| src.error(t, m))?);
    }
    if let Some(m) = &k.mem {
        s.mem = Some(check_mem(m.get_ref()).map_err(|e| src.error(m, e))?);
    }
    if let Some(c) = &k.cpus_per_task {
        let v = Value::Integer(*c.get_ref());
        s.cpus_per_task =
            Some(whole("cpus_per_task", &v, CPUS_PER_TASK).map_err(|m| src.error(c, m))? as u32);
    }
    if let Some(n) = &k.shards {
        let v = Value::Integer(*n.get_ref());
        s.shards = Some(
            whole("shards", &v, Bound::whole(1, MAX_SHARDS)).map_err(|m| src.error(n, m))? as usize,
        );
    }
    if let Some(p) = &k.partition {
        s.partition = Some(check_partition(p.get_ref()).map_err(|m| src.error(p, m))?);
    }
    Ok(s)
}

/// A Slurm `--time`: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS.
pub fn check_time(t: &str) -> Result<String, String> {
    let (days, clock) = match t.split_once('-') {
        Some((d, c)) => (Some(d), c),
        None => (None, t),
    };
    let parts: Vec<&str> = clock.split(':').collect();
    let digits = |s: &str| !s.is_empty() && s.len() <= 6 && s.bytes().all(|b| b.is_ascii_digit());
    let ok = days.is_none_or(digits) && parts.len() <= 3 && parts.iter().all(|p| digits(p));
    if ok {
        Ok(t.to_string())
    } else {
        Err(format!(
            "time must be one of Slurm's forms MINUTES, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS, got {t:?}"
        ))
    }
}

/// A Slurm `--mem`: a whole number with an optional K, M, G or T.
pub fn check_mem(m: &str) -> Result<String, String> {
    let n = m.strip_suffix(['K', 'M', 'G', 'T']).unwrap_or(m);
    if !n.is_empty() && n.len() <= 9 && n.bytes().all(|b| b.is_ascii_digit()) {
        Ok(m.to_string())
    } else {
        Err(format!(
            "mem must be a whole number with an optional K, M, G or T (e.g. 2G), got {m:?}"
        ))
    }
}

/// A Slurm partition name: letters, digits, `-`, `_`, `.`.
pub fn check_partition(p: &str) -> Result<String, String> {
    let ok = !p.is_empty()
        && p.len() <= 64
        && p.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b));
    if ok {
        Ok(p.to_string())
    } else {
        Err(format!(
            "partition must be letters, digits, '-', '_' or '.', got {p:?}"
        ))
    }
}
