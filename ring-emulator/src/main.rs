//! `loopy`: the Loopy ring emulator's command line.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

use cell_firmware::dispersion::{analyze, growth_rate};
use cell_firmware::{Params, Preset, SyncMode};
use clap::{Args, Parser, Subcommand, ValueEnum};
use ring_emulator::bench;
use ring_emulator::body::{Friction, ServoModel};
use ring_emulator::cli_args::{
    check_ids, parse_ids, parse_param, parse_rate, parse_seconds, ParamOverride,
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
        let mut p = self.preset.params(self.cells);
        for o in &self.params {
            p.set(&o.key, o.value)
                .map_err(|e| format!("--param {}: {e}", o.key))?;
        }
        p.validate().map_err(|e| format!("parameters: {e}"))?;
        Ok(p)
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

fn parse_preset(s: &str) -> Result<Preset, String> {
    Preset::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
        format!("unknown preset {s:?}; choose one of: {}", names.join(", "))
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Bench(a) => cmd_bench(a),
        Command::Dispersion(a) => cmd_dispersion(a),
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
    println!("real-time factor   {:.0}x", s.real_time_factor);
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
