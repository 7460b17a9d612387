//! `loopy`: the Loopy ring emulator's command line.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

use cell_firmware::dispersion::{analyze, growth_rate};
use cell_firmware::{Params, Preset, SyncMode};
use clap::{Args, Parser, Subcommand, ValueEnum};
use ring_emulator::bench;
use ring_emulator::body::{BodyConfig, Friction, ServoModel};
use ring_emulator::cli_args::{
    build_params, check_ids, parse_ids, parse_param, parse_preset, parse_rate, parse_seconds,
    ParamOverride,
};
use ring_emulator::ring::{Mode, RingConfig};
use ring_emulator::run::{run, RunSpec};

/// The Loopy ring emulator: N servo cells running the paper's morphogen
/// chemistry, over simulated serial links, on a simulated floor.
#[derive(Parser, Debug)]
#[command(name = "loopy", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the emulated ring and write summary.json, trace.csv, omega.png and ring.html.
    Run(RunArgs),
    /// Measure kernel throughput and real-time factors.
    Bench(BenchArgs),
    /// Print the linear growth rate of every ring mode for the given parameters.
    Dispersion(ModelArgs),
    /// List the parameter presets.
    Presets,
    /// Emulate the robot's servos and body on pseudo-terminal(s) (first stdout line: the path).
    ServeBus(ring_emulator::hardware::cli::ServeBusArgs),
    /// Drive a real (or served) robot over serial ports: cells on the host, servos on the bus.
    Drive(ring_emulator::hardware::cli::DriveArgs),
    /// Run one of the paper's experiments (live parameter steps) and write
    /// steps.json, timeseries.csv, experiment.json and figures.
    Experiment(ExperimentArgs),
    /// Map lobe count and amplitude over a beta x gamma_act grid (parallel,
    /// fast mode) beside the linear-theory prediction; `--shard K/N` splits it.
    Morphospace(MorphospaceArgs),
    /// Join morphospace shard files into one result with its heatmaps.
    Merge(MergeArgs),
}

#[derive(Args, Debug, Clone)]
struct ModelArgs {
    /// Number of cells in the ring.
    #[arg(long, default_value_t = 36, value_parser = clap::value_parser!(u16).range(3..=253))]
    cells: u16,
    /// Parameter preset (see `loopy presets`).
    #[arg(long, default_value = "calibrated-3-lobes", value_parser = parse_preset)]
    preset: Preset,
    /// Override one parameter by its paper name, e.g. `--param beta=300` (repeatable).
    #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
    params: Vec<ParamOverride>,
}

impl ModelArgs {
    fn params(&self) -> Result<Params, String> {
        build_params(self.preset, self.cells, None, &self.params)
    }
}

#[derive(Copy, Clone, Debug, ValueEnum)]
enum ModeArg {
    Fidelity,
    Fast,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
enum FrictionArg {
    Viscous,
    Coulomb,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
enum ServoArg {
    Stiff,
    TorqueLimited,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
enum SyncArg {
    Lockstep,
    FreeRunning,
}

#[derive(Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Robot seconds to run (one morphogen time unit per second).
    #[arg(long, default_value = "600", value_parser = parse_seconds)]
    seconds: f64,
    /// Seed of the initial noise and of the link faults.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// fidelity: every byte over links and servo buses; fast: direct exchange.
    #[arg(long, value_enum, default_value_t = ModeArg::Fidelity)]
    mode: ModeArg,
    /// Ground friction model.
    #[arg(long, value_enum, default_value_t = FrictionArg::Viscous)]
    friction: FrictionArg,
    /// Servo model: stiff (nearest closed shape) or torque-limited (compliant).
    #[arg(long, value_enum, default_value_t = ServoArg::Stiff)]
    servo: ServoArg,
    /// Cell pacing.
    #[arg(long, value_enum, default_value_t = SyncArg::Lockstep)]
    sync: SyncArg,
    /// Cells whose servo torque is off (the paper's actuator failure), e.g. `0,5,9`.
    #[arg(long, value_name = "ID,...", default_value = "", value_parser = parse_id_list)]
    fail: IdList,
    /// Probability that a bit on a neighbour link flips.
    #[arg(long, default_value = "0", value_parser = parse_rate)]
    bit_flip_rate: f64,
    /// Probability that a byte on a neighbour link is lost.
    #[arg(long, default_value = "0", value_parser = parse_rate)]
    drop_rate: f64,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Cells to run as Cortex-M4F firmware in QEMU (fidelity mode), e.g. `0,12,24`.
    #[arg(long, value_name = "ID,...", default_value = "", value_parser = parse_id_list)]
    qemu_cells: IdList,
    /// The crates/cell-m4f release ELF for --qemu-cells (built when not given).
    #[arg(long, value_name = "ELF")]
    firmware: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Robot seconds of each real-time-factor run.
    #[arg(long, default_value = "20", value_parser = parse_seconds)]
    seconds: f64,
}

/// A comma-separated list of cell IDs (one clap value, not many).
#[derive(Clone, Debug, Default)]
struct IdList(Vec<u16>);

fn parse_id_list(s: &str) -> Result<IdList, String> {
    parse_ids(s).map(IdList).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Bench(a) => cmd_bench(a),
        Command::Dispersion(a) => cmd_dispersion(a),
        Command::ServeBus(a) => ring_emulator::hardware::cli::cmd_serve_bus(a),
        Command::Drive(a) => ring_emulator::hardware::cli::cmd_drive(a),
        Command::Experiment(a) => cmd_experiment(a),
        Command::Morphospace(a) => cmd_morphospace(a),
        Command::Merge(a) => cmd_merge(a),
        Command::Presets => {
            for p in Preset::ALL {
                println!("{:24} {}", p.name(), p.description());
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn ring_config(model: &ModelArgs, a: &RunArgs) -> Result<RingConfig, String> {
    let mut ring = RingConfig::new(model.params()?);
    ring.seed = a.seed;
    ring.sync = match a.sync {
        SyncArg::Lockstep => SyncMode::Lockstep,
        SyncArg::FreeRunning => SyncMode::FreeRunning,
    };
    ring.body.friction = match a.friction {
        FrictionArg::Viscous => Friction::Viscous,
        FrictionArg::Coulomb => Friction::Coulomb,
    };
    ring.body.servo = match a.servo {
        ServoArg::Stiff => ServoModel::Stiff,
        ServoArg::TorqueLimited => ServoModel::TorqueLimited,
    };
    if !a.qemu_cells.0.is_empty() {
        check_ids("--qemu-cells", &a.qemu_cells.0, model.cells).map_err(|e| e.to_string())?;
        if matches!(a.mode, ModeArg::Fast) {
            return Err(
                "--qemu-cells needs --mode fidelity: QEMU cells talk over the links".into(),
            );
        }
        let version = ring_emulator::qemu::qemu_version()
            .map_err(|e| format!("--qemu-cells: {e} (install qemu-system-arm)"))?;
        eprintln!("QEMU: {version}");
        let firmware = match &a.firmware {
            Some(p) if p.exists() => p.clone(),
            Some(p) => return Err(format!("--firmware: {} does not exist", p.display())),
            None => {
                let dir =
                    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/cell-m4f");
                eprintln!("building the firmware in {}", dir.display());
                ring_emulator::qemu::build_firmware(&dir).map_err(|e| e.to_string())?
            }
        };
        ring.qemu = Some(ring_emulator::ring::QemuSetup {
            firmware,
            cells: a.qemu_cells.0.iter().map(|&i| usize::from(i)).collect(),
            timeout: std::time::Duration::from_secs(30),
        });
    }
    ring.neighbour_line.bit_flip_rate = a.bit_flip_rate;
    ring.neighbour_line.drop_rate = a.drop_rate;
    check_ids("--fail", &a.fail.0, model.cells).map_err(|e| e.to_string())?;
    Ok(ring)
}

fn cmd_run(a: RunArgs) -> Result<(), String> {
    let ring = ring_config(&a.model, &a)?;
    let mode = match a.mode {
        ModeArg::Fidelity => Mode::Fidelity,
        ModeArg::Fast => Mode::Fast,
    };
    let spec = RunSpec {
        ring,
        mode,
        preset: a.model.preset.name().to_string(),
        seconds: a.seconds,
        fail: a.fail.0.clone(),
        progress: true,
    };
    let outcome = run(&spec, Some(&a.out)).map_err(|e| e.to_string())?;
    let s = &outcome.summary;
    println!(
        "{} cells, preset {}, {} mode, {} s of robot time ({}), v = {}",
        s.cells,
        s.preset,
        s.mode,
        s.seconds,
        s.physics.describe(),
        spec.ring.params.v
    );
    println!("lobes              {}", s.lobes);
    println!(
        "omega_mc           {:+.4} rad/s (discrete theory {:+.4}, paper's continuum {:+.4})",
        s.omega_mc, s.omega_mc_discrete, s.omega_mc_analytic
    );
    println!("omega_me           {:+.4} rad/s", s.omega_me);
    println!("omega_ce           {:+.4} rad/s", s.omega_ce);
    println!("turning distance   {:.4}", s.turning_distance);
    println!(
        "closure offset     {:.4} rad per joint",
        s.closure_offset_rad
    );
    if s.real_time_factor >= 10.0 {
        println!("real-time factor   {:.0}x", s.real_time_factor);
    } else {
        println!("real-time factor   {:.2}x", s.real_time_factor);
    }
    let e = &s.link_errors;
    println!(
        "link errors        crc {}, framing {}, bad values {}, dropped bytes {}, timeouts {}",
        e.crc, e.framing, e.bad_values, e.dropped_bytes, e.timeouts
    );
    println!("wrote              {}", a.out.display());
    Ok(())
}

fn cmd_bench(a: BenchArgs) -> Result<(), String> {
    let report = bench::run_all(a.seconds).map_err(|e| e.to_string())?;
    if a.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_table());
    }
    Ok(())
}

fn cmd_dispersion(a: ModelArgs) -> Result<(), String> {
    let p = a.params()?;
    let r = analyze(&p);
    println!(
        "preset {}, N = {}, gamma_act = {}, gamma_inh = {}, beta = {}, alpha = {}, s = {}",
        a.preset.name(),
        p.cells,
        p.gamma_act,
        p.gamma_inh,
        p.beta,
        p.alpha,
        p.s
    );
    println!("{:>4}  {:>12}", "k", "growth (1/s)");
    for k in 0..=p.cells / 2 {
        let g = growth_rate(&p, k);
        let mark = if g > 0.0 { "  unstable" } else { "" };
        println!("{k:>4}  {g:>12.5}{mark}");
    }
    match (r.band, r.lobes) {
        (Some((lo, hi)), Some(l)) => {
            println!("unstable band: k = {lo}..{hi}; predicted lobes: {l}")
        }
        _ => println!(
            "no unstable mode (fastest k = {} at {:.5}/s): the ring relaxes to a circle",
            r.fastest.0, r.fastest.1
        ),
    }
    Ok(())
}

// ---- experiment, morphospace, merge (issue 6) ----
#[derive(Copy, Clone, Debug, ValueEnum)]
enum ExperimentKindArg {
    WaveSpeed,
    LobeSize,
    LobeCount,
    Failure,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
enum FailureOrderArg {
    Both,
    Sequential,
    Random,
}

#[derive(Args, Debug)]
struct ExperimentArgs {
    /// Which experiment.
    #[arg(value_enum)]
    kind: ExperimentKindArg,
    #[command(flatten)]
    model: ModelArgs,
    /// Robot seconds per step (the paper: 5 minutes).
    #[arg(long, default_value = "300", value_parser = parse_seconds)]
    step_seconds: f64,
    /// Robot seconds at the base parameters before the first step (the
    /// 3-lobe pattern needs about 250 s to form from the initial noise).
    #[arg(long, default_value = "300")]
    warmup_seconds: f64,
    /// wave-speed: after the last step, follow cell 0 for one full turn,
    /// for at most this long (0: no path figure).
    #[arg(long, default_value = "3600")]
    path_max_seconds: f64,
    /// The stepped values instead of the paper's, comma-separated (failure:
    /// failed counts, e.g. `0,6,12`).
    #[arg(
        long,
        value_name = "X,...",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    values: Option<Vec<f64>>,
    /// failure: which orders to run.
    #[arg(long, value_enum, default_value_t = FailureOrderArg::Both)]
    order: FailureOrderArg,
    /// Seed of the initial noise and of the random failure order.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// fidelity: every byte over links and servo buses; fast: direct exchange.
    #[arg(long, value_enum, default_value_t = ModeArg::Fidelity)]
    mode: ModeArg,
    /// Ground friction [default: coulomb for failure, viscous otherwise].
    #[arg(long, value_enum)]
    friction: Option<FrictionArg>,
    /// Servo model [default: torque-limited for failure, stiff otherwise].
    #[arg(long, value_enum)]
    servo: Option<ServoArg>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

fn cmd_experiment(a: ExperimentArgs) -> Result<(), String> {
    use ring_emulator::experiment::{run_experiment, ExperimentSpec, FailureOrder, Kind};
    let kind = match a.kind {
        ExperimentKindArg::WaveSpeed => Kind::WaveSpeed,
        ExperimentKindArg::LobeSize => Kind::LobeSize,
        ExperimentKindArg::LobeCount => Kind::LobeCount,
        ExperimentKindArg::Failure => Kind::Failure,
    };
    let p = build_params(a.model.preset, a.model.cells, Some(kind), &a.model.params)?;
    let mut ring = RingConfig::new(p);
    ring.seed = a.seed;
    let (friction, servo) = kind.default_physics();
    ring.body.friction = match a.friction {
        Some(FrictionArg::Viscous) => Friction::Viscous,
        Some(FrictionArg::Coulomb) => Friction::Coulomb,
        None => friction,
    };
    ring.body.servo = match a.servo {
        Some(ServoArg::Stiff) => ServoModel::Stiff,
        Some(ServoArg::TorqueLimited) => ServoModel::TorqueLimited,
        None => servo,
    };
    let mode = match a.mode {
        ModeArg::Fidelity => Mode::Fidelity,
        ModeArg::Fast => Mode::Fast,
    };
    let mut spec = ExperimentSpec::new(kind, ring, mode, a.model.preset.name());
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
    let out = run_experiment(&spec, Some(&a.out)).map_err(|e| e.to_string())?;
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
    if let Some(p) = &out.path {
        println!(
            "path: cell {} turned {:.2} rad in {:.0} s (full turn: {}); mean |tangential speed| tips {:.4} m/s, valleys {:.4} m/s",
            p.cell, p.turned_rad, p.seconds, p.full_turn, p.mean_speed_tips, p.mean_speed_valleys
        );
    }
    println!("real-time factor {:.0}x", i.real_time_factor);
    println!("wrote {}", a.out.display());
    Ok(())
}
#[derive(Args, Debug)]
struct MorphospaceArgs {
    /// Number of cells in the ring.
    #[arg(long, default_value_t = 36, value_parser = clap::value_parser!(u16).range(3..=253))]
    cells: u16,
    /// Base preset (beta and gamma_act are replaced by the grid).
    #[arg(long, default_value = "calibrated", value_parser = parse_preset)]
    preset: Preset,
    /// Override one base parameter, e.g. `--param v=0` (repeatable).
    #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
    params: Vec<ParamOverride>,
    /// The grid's beta values, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "100,150,200,225,250,300,350,400,500"
    )]
    betas: Vec<f64>,
    /// The grid's gamma_act values, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.3,0.4,0.5,0.7,0.9,1.0,1.1,1.3,1.5"
    )]
    gamma_acts: Vec<f64>,
    /// Robot seconds per grid point, from the initial noise.
    #[arg(long, default_value = "500", value_parser = parse_seconds)]
    seconds: f64,
    /// Seed of the initial noise (the same for every point).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// This run's share of the grid: points i with i % N == K (0 <= K < N).
    #[arg(long, value_name = "K/N", default_value = "0/1", value_parser = parse_shard)]
    shard: ring_emulator::experiment::morphospace::Shard,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Output directory (morphospace.json, and the heatmaps).
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

fn parse_shard(s: &str) -> Result<ring_emulator::experiment::morphospace::Shard, String> {
    ring_emulator::experiment::morphospace::Shard::parse(s)
}

#[derive(Args, Debug)]
struct MergeArgs {
    /// Shard results: morphospace.json files or the directories holding them.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output directory of the merged result.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

fn print_morphospace(m: &ring_emulator::experiment::morphospace::Morphospace) {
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
    let p = ring_emulator::run::physics_info(body);
    format!("{} friction, {} servos", p.friction, p.servo)
}

fn cmd_morphospace(a: MorphospaceArgs) -> Result<(), String> {
    use ring_emulator::experiment::morphospace::{sweep, write, MorphospaceSpec};
    let p = build_params(a.preset, a.cells, None, &a.params)?;
    let mut ring = RingConfig::new(p);
    ring.seed = a.seed;
    let spec = MorphospaceSpec {
        ring,
        preset: a.preset.name().to_string(),
        betas: a.betas,
        gamma_acts: a.gamma_acts,
        seconds: a.seconds,
        shard: a.shard,
        jobs: a.jobs,
    };
    let m = sweep(&spec).map_err(|e| e.to_string())?;
    let physics = morph_physics(&spec.ring.body);
    write(&a.out, &m, &physics).map_err(|e| e.to_string())?;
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

fn cmd_merge(a: MergeArgs) -> Result<(), String> {
    use ring_emulator::experiment::morphospace::{merge, read, write};
    let parts = a
        .shards
        .iter()
        .map(|p| read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let m = merge(&parts)?;
    let physics = morph_physics(&BodyConfig::default());
    write(&a.out, &m, &physics).map_err(|e| e.to_string())?;
    print_morphospace(&m);
    let total = m.betas.len() * m.gamma_acts.len();
    println!(
        "merged {} files: {} of {} points{}; wrote {}",
        parts.len(),
        m.points.len(),
        total,
        if m.complete() { "" } else { " (incomplete)" },
        a.out.display()
    );
    Ok(())
}
// ---- end issue 6 ----
