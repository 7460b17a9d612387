//! `loopy run`, `loopy bench`, `loopy dispersion` and `loopy presets`.

use std::path::PathBuf;

use cell_firmware::dispersion::{analyze, growth_rate};
use cell_firmware::params::DYNAMIXEL_IDS;
use cell_firmware::{Preset, SyncMode};
use clap::Args;

use super::args::{choice, BodyArgs, ModelArgs, OutputArgs, TraceArgs, TraceLayoutArgs, WorldArgs};
use super::report::Figures;
use super::signals::JOB_STOP_HELP;
use super::CliError;
use crate::body::{Friction, ServoModel};
use crate::jobs::bench;
use crate::jobs::run::{run, RunSpec, TRACE_DT};
use crate::jobs::{JobError, Stop};
use crate::output::paths::{check_outputs, Input, Output};
use crate::parse::{
    check_ids, parse_board, parse_cells, parse_cells_per_bus, parse_id_list, rate, seconds, whole,
    IdList, SEED,
};
use crate::sim::faults::{Fault, FaultError, FaultSchedule};
use crate::sim::qemu::{build_firmware, qemu_version, QemuBoard};
use crate::sim::ring::THREADS;
use crate::sim::{Mode, QemuSetup, RingConfig};

/// Arguments of `loopy run`.
#[derive(Args, Debug)]
#[command(after_help = JOB_STOP_HELP)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Robot seconds to run (one morphogen time unit per second), > 0 and
    /// <= 100000 (about 28 hours; memory grows about 15 MB per 1000 s).
    #[arg(long, default_value = "600", allow_negative_numbers = true, value_parser = seconds("--seconds"))]
    seconds: f64,
    /// Seed of the initial noise and of the link faults.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = whole::<u64>("--seed", SEED))]
    seed: u64,
    /// fidelity: every byte over links and servo buses; fast: direct exchange.
    #[arg(long, default_value = "fidelity", value_parser = choice::<Mode>())]
    mode: Mode,
    #[command(flatten)]
    body: BodyArgs,
    #[command(flatten)]
    world: WorldArgs,
    /// Cell pacing.
    #[arg(long, default_value = "lockstep", value_parser = choice::<SyncMode>())]
    sync: SyncMode,
    /// Cells whose servo torque is off (the paper's actuator failure), e.g.
    /// `0,5,9`; each ID once, below --cells ("": none).
    #[arg(long, value_name = "ID,...", default_value = "", allow_negative_numbers = true, value_parser = parse_id_list)]
    fail: IdList,
    /// Probability that a bit on a neighbour link flips (0 to 1).
    #[arg(long, default_value = "0", allow_negative_numbers = true, value_parser = rate("--bit-flip-rate"))]
    bit_flip_rate: f64,
    /// Probability that a byte on a neighbour link is lost (0 to 1).
    #[arg(long, default_value = "0", allow_negative_numbers = true, value_parser = rate("--drop-rate"))]
    drop_rate: f64,
    #[command(flatten)]
    output: OutputArgs,
    #[command(flatten)]
    trace: TraceArgs,
    #[command(flatten)]
    trace_layout: TraceLayoutArgs,
    /// Cells to run as board firmware in QEMU (fidelity mode), e.g.
    /// `0,12,24`; each ID once, below --cells ("": none).
    #[arg(long, value_name = "ID,...", default_value = "", allow_negative_numbers = true, value_parser = parse_id_list)]
    qemu_cells: IdList,
    /// The QEMU board of --qemu-cells: mps2-an386 (crates/cell-m4f) or
    /// netduinoplus2 (crates/cell-stm32f4).
    #[arg(long, value_name = "MACHINE", default_value = "mps2-an386", value_parser = parse_board)]
    qemu_board: QemuBoard,
    /// The board image's release ELF for --qemu-cells (built when not given).
    #[arg(long, value_name = "ELF")]
    firmware: Option<PathBuf>,
    /// A fault to inject (fidelity mode): KIND:TARGET@SECONDS[+DURATION],
    /// KIND one of reboot, silent, cut, dead, poison, servo-silent,
    /// servo-alert; TARGET a cell (for cut: link TARGET, between cell
    /// TARGET and TARGET+1); e.g. `reboot:5@100`, `cut:3@50+2` (repeatable).
    #[arg(long, value_name = "KIND:TARGET@S[+D]", value_parser = parse_fault)]
    fault: Vec<Fault>,
    /// A file of faults, one per line as for --fault (`#` comments).
    #[arg(long, value_name = "FILE")]
    faults: Option<PathBuf>,
    /// Also write goals.csv: every body step's servo goals (rad, after the
    /// tick quantisation) and torque flags, for `loopy replay` and
    /// validation/mujoco.
    #[arg(long)]
    goals: bool,
    /// Servos per Dynamixel bus in fidelity mode, 1 to 253 (a bus has the
    /// IDs 0..252): cell i has ID i % N on bus i / N.
    #[arg(long, value_name = "N", default_value_t = DYNAMIXEL_IDS as u16, allow_negative_numbers = true, value_parser = parse_cells_per_bus)]
    cells_per_bus: u16,
    /// Threads of the fidelity engine, 1 to 1024 [default: all cores]; the
    /// results are the same for any count.
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = whole::<usize>("--threads", THREADS))]
    threads: Option<usize>,
}

fn parse_fault(text: &str) -> Result<Fault, String> {
    text.parse()
        .map_err(|e: FaultError| crate::chain::Chain(&e).to_string())
}

/// The faults of --fault and --faults, in time order.
fn fault_schedule(a: &RunArgs) -> Result<FaultSchedule, CliError> {
    let mut faults = a.fault.clone();
    if let Some(path) = &a.faults {
        faults.extend(FaultSchedule::read(path).map_err(JobError::from)?);
    }
    Ok(FaultSchedule::new(faults))
}

/// The QEMU cells of `a`, the image built if needed.
fn qemu_setup(a: &RunArgs) -> Result<Option<QemuSetup>, CliError> {
    if a.qemu_cells.0.is_empty() {
        return Ok(None);
    }
    if a.mode == Mode::Fast {
        return Err(CliError::QemuNeedsFidelity);
    }
    let version = qemu_version(a.qemu_board)?;
    eprintln!("QEMU: {version}");
    let firmware = match &a.firmware {
        Some(p) if p.exists() => p.clone(),
        Some(p) => return Err(CliError::NoFile(p.clone())),
        None => {
            let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
            eprintln!("building the firmware in {}", a.qemu_board.crate_dir());
            build_firmware(&repo, a.qemu_board)?
        }
    };
    Ok(Some(QemuSetup {
        board: a.qemu_board,
        firmware,
        cells: a.qemu_cells.0.iter().map(|&i| i as usize).collect(),
        timeout: std::time::Duration::from_secs(30),
    }))
}

fn ring_config(a: &RunArgs) -> Result<RingConfig, CliError> {
    // Every check before QEMU starts or the firmware builds.
    check_ids("--fail", &a.fail.0, a.model.cells)?;
    check_ids("--qemu-cells", &a.qemu_cells.0, a.model.cells)?;
    let mut ring = RingConfig::new(a.model.params()?);
    ring.cells_per_bus = a.cells_per_bus;
    ring.check_bus(a.mode)?;
    ring.seed = a.seed;
    ring.sync = a.sync;
    ring.body = a.body.body((Friction::Viscous, ServoModel::Stiff));
    ring.world = a.world.world(a.model.cells as usize, &ring.body)?;
    ring.qemu = qemu_setup(a)?;
    ring.neighbour_line.bit_flip_rate = a.bit_flip_rate;
    ring.neighbour_line.drop_rate = a.drop_rate;
    ring.threads = a
        .threads
        .unwrap_or_else(crate::sim::ring::all_cores)
        .min(THREADS.max as usize);
    Ok(ring)
}

/// The run `a` asks for, every value checked; `stop` ends it early.
pub(crate) fn run_spec(a: &RunArgs, stop: &Stop) -> Result<RunSpec, CliError> {
    Ok(RunSpec {
        ring: ring_config(a)?,
        mode: a.mode,
        preset: a.model.preset.name().to_string(),
        seconds: a.seconds,
        fail: a.fail.0.clone(),
        progress: true,
        trace_every: a.trace.trace_every.unwrap_or(TRACE_DT),
        trace_layout: a.trace_layout.layout(),
        guard: a.trace.budget.guard(stop),
        faults: fault_schedule(a)?,
        goals: a.goals,
    })
}

/// Where `loopy run` writes, `--out`.
pub(crate) fn run_out(a: &RunArgs) -> &std::path::Path {
    &a.output.out
}

/// `loopy run`; `stop` ends it early, leaving no file behind.
pub(crate) fn cmd_run(a: RunArgs, stop: &Stop) -> Result<(), CliError> {
    let inputs = [
        Input::new("--faults", a.faults.as_deref()),
        Input::new("--firmware", a.firmware.as_deref()),
        Input::new("--world", a.world.world.as_deref()),
    ];
    check_outputs(&inputs, &[Output::dir("--out", &a.output.out)])?;
    let spec = run_spec(&a, stop)?;
    let outcome = run(&spec, Some(&a.output.out))?;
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
    println!("{}", Figures(s));
    println!("wrote              {}", a.output.out.display());
    Ok(())
}

/// Arguments of `loopy bench`.
#[derive(Args, Debug)]
pub(crate) struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Robot seconds of each real-time-factor run (--scale: of each row, default 2).
    #[arg(long, allow_negative_numbers = true, value_parser = seconds("--seconds"))]
    seconds: Option<f64>,
    /// Print the scale table instead: wall time per robot second, peak
    /// memory and body solver iterations against N, for every body model in
    /// fast mode.
    #[arg(long)]
    scale: bool,
    /// The ring sizes of --scale, e.g. 36,1000,100000.
    #[arg(long, value_name = "N,...", value_delimiter = ',', default_value = "36,253,1000,2000,8000", value_parser = parse_cells)]
    cells: Vec<u32>,
    /// With --scale: also time fidelity mode (default body, every core) at
    /// these ring sizes, e.g. 36,506,2024 [default: none].
    #[arg(long, value_name = "N,...", value_delimiter = ',', requires = "scale", value_parser = parse_cells)]
    fidelity_cells: Vec<u32>,
    /// With --scale: also draw the table as a log-log PNG here (wall time
    /// per robot second against N, the fitted slope per body model).
    #[arg(long, value_name = "FILE.png", requires = "scale")]
    plot: Option<PathBuf>,
}

/// `loopy bench`.
pub(crate) fn cmd_bench(a: BenchArgs) -> Result<(), CliError> {
    if a.scale {
        if let Some(p) = &a.plot {
            check_outputs(&[], &[Output::file("--plot", p)])?;
        }
        let rows = crate::jobs::bench_scale::scale_table(
            &a.cells,
            &a.fidelity_cells,
            a.seconds.unwrap_or(2.0),
        )?;
        if let Some(p) = &a.plot {
            crate::jobs::bench_scale::scale_png(&rows, p)?;
            eprintln!("wrote {}", p.display());
        }
        if a.json {
            println!("{}", crate::jobs::bench_scale::scale_json(&rows));
        } else {
            print!("{}", crate::jobs::bench_scale::scale_text(&rows));
        }
        return Ok(());
    }
    let report = bench::run_all(a.seconds.unwrap_or(20.0))?;
    if a.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_table());
    }
    Ok(())
}

/// `loopy dispersion`.
pub(crate) fn cmd_dispersion(a: ModelArgs) -> Result<(), CliError> {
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

/// `loopy presets`.
pub(crate) fn cmd_presets() -> Result<(), CliError> {
    for p in Preset::ALL {
        println!("{:24} {}", p.name(), p.description());
    }
    Ok(())
}
