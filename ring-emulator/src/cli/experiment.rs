//! `loopy experiment`, `loopy morphospace` and `loopy merge`.

use std::path::PathBuf;

use clap::Args;

use super::args::{choice, BodyArgs, BudgetArgs, ModelArgs, OutputArgs, WorldArgs};
use super::signals::JOB_STOP_HELP;
use super::CliError;
use crate::body::{BodyConfig, Friction, ServoModel};
use crate::jobs::experiment::morphospace::{
    merge, read, sweep, write_unless, Morphospace, MorphospaceSpec, Shard, MORPHOSPACE_FILE,
};
use crate::jobs::experiment::{
    run_experiment, ExperimentSpec, FailureOrder, Kind, MIN_STEP_SECONDS,
};
use crate::jobs::sweep::RunArgs;
use crate::jobs::world_experiment::{run_world_experiment, WorldExperiment, WorldExperimentSpec};
use crate::jobs::Stop;
use crate::measure::recorder::physics_info;
use crate::output::paths::{check_outputs, Input, Output};
use crate::parse::{duration, parse_kind, parse_shard, real, seconds, whole, SEED};
use crate::sim::Mode;
use cell_firmware::Bound;

/// Which orders the failure experiment runs: one [`FailureOrder`], or both.
#[derive(
    Copy,
    Clone,
    Debug,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum FailureOrderArg {
    /// Sequential, then random.
    #[strum(message = "Sequential, then random.")]
    Both,
    /// Around the chain.
    #[strum(message = "Around the chain.")]
    Sequential,
    /// In a seeded random order.
    #[strum(message = "In a seeded random order.")]
    Random,
}

/// Arguments of `loopy experiment`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
pub struct ExperimentArgs {
    /// Which experiment: wave-speed, lobe-size, lobe-count, failure or light;
    /// or a world experiment: obstacle, push, terrain or slope
    /// (docs/environment.md).
    #[arg(value_parser = parse_experiment)]
    kind: ExperimentKind,
    #[command(flatten)]
    model: ModelArgs,
    /// Robot seconds per step (the paper: 5 minutes; at least 5).
    #[arg(long, default_value = "300", allow_negative_numbers = true, value_parser = real("--step-seconds", Bound::closed(MIN_STEP_SECONDS, f64::INFINITY)))]
    step_seconds: f64,
    /// Robot seconds at the base parameters before the first step (the
    /// 3-lobe pattern needs about 250 s to form from the initial noise).
    #[arg(long, default_value = "300", allow_negative_numbers = true, value_parser = duration("--warmup-seconds"))]
    warmup_seconds: f64,
    /// wave-speed: after the last step, follow cell 0 for one full turn,
    /// for at most this long (0: no path figure).
    #[arg(long, default_value = "3600", allow_negative_numbers = true, value_parser = duration("--path-max-seconds"))]
    path_max_seconds: f64,
    /// The stepped values instead of the paper's, comma-separated (failure:
    /// failed counts, e.g. `0,6,12`); each within its parameter's bound.
    #[arg(
        long,
        value_name = "X,...",
        value_delimiter = ',',
        allow_negative_numbers = true,
        value_parser = real("--values", Bound::<f64>::FINITE)
    )]
    values: Option<Vec<f64>>,
    /// failure: which orders to run.
    #[arg(long, default_value = "both", value_parser = choice::<FailureOrderArg>())]
    order: FailureOrderArg,
    /// Seed of the initial noise and of the random failure order.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = whole::<u64>("--seed", SEED))]
    seed: u64,
    /// fidelity: every byte over links and servo buses; fast: direct exchange.
    #[arg(long, default_value = "fidelity", value_parser = choice::<Mode>())]
    mode: Mode,
    #[command(flatten)]
    body: BodyArgs,
    #[command(flatten)]
    world: WorldArgs,
    #[command(flatten)]
    output: OutputArgs,
    #[command(flatten)]
    budget: BudgetArgs,
}

/// A paper experiment or a world experiment.
#[derive(Clone, Copy, Debug)]
enum ExperimentKind {
    Paper(Kind),
    World(WorldExperiment),
}

fn parse_experiment(s: &str) -> Result<ExperimentKind, crate::parse::ArgError> {
    match s.parse::<WorldExperiment>() {
        Ok(w) => Ok(ExperimentKind::World(w)),
        Err(_) => parse_kind(s).map(ExperimentKind::Paper),
    }
}

/// The `--param` overrides, as a sweep run holds them.
fn overrides(model: &ModelArgs) -> std::collections::BTreeMap<String, f64> {
    model
        .params
        .iter()
        .map(|p| (p.key.clone(), f64::from(p.value)))
        .collect()
}

/// The run an experiment starts from: the ring, the preset and its
/// overrides, the mode, the body (`physics` where no flag names one) and
/// the seed. The parameters are checked here, naming the flags.
fn base_run(a: &ExperimentArgs, physics: (Friction, ServoModel)) -> Result<RunArgs, CliError> {
    a.model.params()?;
    let body = a.body.body(physics);
    Ok(RunArgs {
        cells: a.model.cells,
        preset: a.model.preset.name().to_string(),
        params: overrides(&a.model),
        mode: a.mode.name().to_string(),
        friction: <&str>::from(body.friction).to_string(),
        servo: <&str>::from(body.servo).to_string(),
        seed: a.seed,
        ..RunArgs::default()
    })
}

/// `loopy experiment obstacle|push|terrain|slope`: one run per case of
/// `--step-seconds` (default 600 s) each.
fn cmd_world_experiment(
    kind: WorldExperiment,
    a: &ExperimentArgs,
    stop: &Stop,
) -> Result<(), CliError> {
    let spec = WorldExperimentSpec {
        kind,
        base: base_run(a, (Friction::Viscous, ServoModel::Stiff))?,
        seconds: a.step_seconds,
        jobs: 0,
        guard: a.budget.guard(stop),
    };
    let results = run_world_experiment(&spec, &a.output.out)?;
    println!(
        "{}: {} mode, {} s per case",
        kind.name(),
        a.mode.name(),
        a.step_seconds
    );
    println!(
        "{:>24} {:>10} {:>10} {:>12} {:>12} {:>8} {:>10} {:>10}",
        "case",
        "omega_ce",
        "omega_mc",
        "vx (mm/s)",
        "vy (mm/s)",
        "contact",
        "peak (N)",
        "moved (m)"
    );
    for r in &results {
        let w = r.world.as_ref();
        println!(
            "{:>24} {:>+10.5} {:>+10.4} {:>+12.4} {:>+12.4} {:>8} {:>10.3} {:>10.4}",
            r.label,
            r.omega_ce,
            r.omega_mc,
            1e3 * r.centroid_velocity[0],
            1e3 * r.centroid_velocity[1],
            w.map_or(0, |w| w.contact_steps),
            w.map_or(0.0, |w| w.peak_force_n),
            w.map_or(0.0, |w| w.max_obstacle_displacement_m)
        );
    }
    println!("wrote {}", a.output.out.display());
    Ok(())
}

/// `loopy experiment`; `stop` ends it early, leaving no file behind.
pub fn cmd_experiment(a: ExperimentArgs, stop: &Stop) -> Result<(), CliError> {
    let kind = match a.kind {
        ExperimentKind::Paper(k) => k,
        ExperimentKind::World(w) => return cmd_world_experiment(w, &a, stop),
    };
    check_outputs(
        &[Input::new("--world", a.world.world.as_deref())],
        &[Output::dir("--out", &a.output.out)],
    )?;
    let mut base = base_run(&a, kind.default_physics())?;
    let body = a.body.body(kind.default_physics());
    // Checked here against the ring and body, as `loopy run` checks it.
    a.world.world(a.model.cells as usize, &body)?;
    base.world = a.world.source()?;
    let mut spec = ExperimentSpec::new(kind, base);
    spec.values = a.values;
    spec.step_seconds = a.step_seconds;
    spec.warmup_seconds = a.warmup_seconds;
    spec.path_max_seconds = if kind == Kind::WaveSpeed {
        a.path_max_seconds
    } else {
        0.0
    };
    spec.orders = match a.order {
        FailureOrderArg::Both => vec![FailureOrder::Sequential, FailureOrder::Random],
        FailureOrderArg::Sequential => vec![FailureOrder::Sequential],
        FailureOrderArg::Random => vec![FailureOrder::Random],
    };
    spec.progress = true;
    spec.guard = a.budget.guard(stop);
    let out = run_experiment(&spec, &a.output.out)?;
    let i = &out.info;
    println!(
        "{}: {} cells, preset {}, {} mode, {}, {} s steps after {} s warm-up",
        i.experiment,
        i.cells,
        i.preset,
        i.mode,
        i.physics.describe(),
        i.step_seconds,
        i.warmup_seconds
    );
    println!(
        "{:>10} {:>9} {:>10} {:>10} {:>10} {:>10} {:>5} {:>8}",
        "order", i.param, "omega_mc", "omega_me", "omega_ce", "ce_std", "lobes", "turning"
    );
    for s in &out.steps {
        println!(
            "{:>10} {:>9} {:>+10.4} {:>+10.4} {:>+10.5} {:>10.5} {:>5} {:>8.4}",
            s.mode.as_deref().unwrap_or("-"),
            s.value,
            s.omega_mc,
            s.omega_me,
            s.omega_ce,
            s.omega_ce_std,
            s.lobes,
            s.turning_distance
        );
    }
    for (s, d) in out.steps.iter().filter_map(|s| s.drift.map(|d| (s, d))) {
        println!(
            "k_light {:>+6}: centroid ({:+.4}, {:+.4}) -> ({:+.4}, {:+.4}) m, towards the light {:+.3} mm/s, across {:+.3} mm/s, speed {:.3} mm/s",
            s.value, d.from[0], d.from[1], d.to[0], d.to[1],
            1e3 * d.toward_light, 1e3 * d.across, 1e3 * d.speed
        );
    }
    if let Some(p) = &out.path {
        println!(
            "path: cell {} turned {:.2} rad in {:.0} s (full turn: {}); mean |tangential speed| tips {:.4} m/s, valleys {:.4} m/s",
            p.cell, p.turned_rad, p.seconds, p.full_turn, p.mean_speed_tips, p.mean_speed_valleys
        );
    }
    println!("real-time factor {:.0}x", i.real_time_factor);
    println!("wrote {}", a.output.out.display());
    Ok(())
}

/// Arguments of `loopy morphospace`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
#[command(mut_arg("preset", |a| a.default_value("calibrated")
    .help("Base preset (beta and gamma_act are replaced by the grid)")))]
pub struct MorphospaceArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The grid's beta values, comma-separated (each within beta's bound).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "100,150,200,225,250,300,350,400,500",
        allow_negative_numbers = true,
        value_parser = real("--betas", Bound::<f64>::FINITE)
    )]
    betas: Vec<f64>,
    /// The grid's gamma_act values, comma-separated (each within
    /// gamma_act's bound).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.3,0.4,0.5,0.7,0.9,1.0,1.1,1.3,1.5",
        allow_negative_numbers = true,
        value_parser = real("--gamma-acts", Bound::<f64>::FINITE)
    )]
    gamma_acts: Vec<f64>,
    /// Robot seconds per grid point, from the initial noise.
    #[arg(long, default_value = "500", allow_negative_numbers = true, value_parser = seconds("--seconds"))]
    seconds: f64,
    /// Seed of the initial noise (the same for every point).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<u64>("--seed", SEED))]
    seed: u64,
    /// This run's share of the grid: points i with i % N == K (0 <= K < N).
    #[arg(long, value_name = "K/N", default_value = "0/1", allow_hyphen_values = true, value_parser = parse_shard)]
    shard: Shard,
    /// Worker threads, 0 to 256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>("--jobs", Bound::whole(0, 256)))]
    jobs: usize,
    /// Output directory (morphospace.json, and the heatmaps).
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

/// Arguments of `loopy merge`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
pub struct MergeArgs {
    /// Shard results: morphospace.json files or the directories holding
    /// them, or sweep shard directories (holding sweep.json).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    #[command(flatten)]
    output: OutputArgs,
}

fn print_morphospace(m: &Morphospace) {
    println!(
        "{:>7} {:>9} {:>6} {:>10} {:>6} {:>7} {:>9}",
        "beta", "gamma_act", "lobes", "amplitude", "chem", "theory", "growth"
    );
    for p in &m.points {
        println!(
            "{:>7} {:>9} {:>6} {:>10.4} {:>6} {:>7} {:>+9.4}{}",
            p.beta,
            p.gamma_act,
            p.lobes,
            p.amplitude,
            p.lobes_chem,
            p.theory_lobes
                .map_or("circle".to_string(), |l| l.to_string()),
            p.theory_growth,
            p.error
                .as_ref()
                .map_or(String::new(), |e| format!("  error: {e}"))
        );
    }
}

/// The body model of a morphospace sweep (always the default one).
fn morph_physics(body: &BodyConfig) -> String {
    let p = physics_info(body);
    format!("{} friction, {} servos", p.friction, p.servo)
}

/// `loopy morphospace`; `stop` ends it early, leaving no file behind.
pub fn cmd_morphospace(a: MorphospaceArgs, stop: &Stop) -> Result<(), CliError> {
    check_outputs(&[], &[Output::dir("--out", &a.out)])?;
    a.model.params()?;
    let spec = MorphospaceSpec {
        base: RunArgs {
            cells: a.model.cells,
            preset: a.model.preset.name().to_string(),
            params: overrides(&a.model),
            seed: a.seed,
            ..RunArgs::default()
        },
        betas: a.betas,
        gamma_acts: a.gamma_acts,
        seconds: a.seconds,
        shard: a.shard,
        jobs: a.jobs,
        stop: stop.clone(),
    };
    let m = sweep(&spec, &a.out)?;
    write_unless(&a.out, &m, &morph_physics(&BodyConfig::default()), stop)?;
    print_morphospace(&m);
    println!(
        "shard {}/{}: {} of {} points; wrote {}",
        a.shard.k,
        a.shard.n,
        m.points.len(),
        m.betas.len() * m.gamma_acts.len(),
        a.out.display()
    );
    Ok(())
}

/// `loopy merge`; `stop` ends it before it commits.
pub fn cmd_merge(a: MergeArgs, stop: &Stop) -> Result<(), CliError> {
    let shards: Vec<_> = a
        .shards
        .iter()
        .map(|p| Input::new("SHARDS", p.as_path()))
        .collect();
    check_outputs(&shards, &[Output::dir("--out", &a.output.out)])?;
    let sweeps = a.shards.iter().all(|p| crate::jobs::sweep::is_sweep_dir(p));
    let morphospaces = a
        .shards
        .iter()
        .all(|p| p.is_file() || p.join(MORPHOSPACE_FILE).is_file());
    if sweeps {
        super::sweep::merge(&a.shards, &a.output.out, stop)?;
        // A `loopy sweep`'s shards; a morphospace's go on to its map.
        if !morphospaces {
            return Ok(());
        }
    }
    let parts = a
        .shards
        .iter()
        .map(|p| read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let m = merge(&parts)?;
    write_unless(
        &a.output.out,
        &m,
        &morph_physics(&BodyConfig::default()),
        stop,
    )?;
    print_morphospace(&m);
    let total = m.betas.len() * m.gamma_acts.len();
    println!(
        "merged {} files: {} of {} points{}; wrote {}",
        parts.len(),
        m.points.len(),
        total,
        if m.complete() { "" } else { " (incomplete)" },
        a.output.out.display()
    );
    Ok(())
}
