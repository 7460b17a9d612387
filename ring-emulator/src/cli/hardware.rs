//! `loopy serve-bus` and `loopy drive`.

use std::io::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use cell_firmware::params::DYNAMIXEL_IDS;
use cell_firmware::JointLimits;
use clap::Args;
use hal_dynamixel::decoder::RxStats;

use super::args::{choice, BodyArgs, ModelArgs, TraceArgs};
use super::report::Figures;
use super::signals::HARDWARE_STOP_HELP;
use super::CliError;
use crate::body::{Friction, ServoModel};
use crate::hardware::drive::{
    experiment_schedule, ConfigError, BAUD_MAX, BAUD_MIN, CYCLE_MS_MAX, JOINT_LIMIT_MAX,
    MARGIN_US_MAX, PROFILE_VELOCITY_MAX, RETRIES_MAX,
};
use crate::hardware::serve_bus::{MAX_RETURN_DELAY_US, MAX_TIME_SCALE};
use crate::hardware::{
    drive, DriveConfig, DriveError, OnStop, ReadMode, ServeBus, ServeConfig, ServeError, Step,
};
use crate::jobs::experiment::Kind;
use crate::jobs::run::TRACE_DT;
use crate::jobs::Stop;
use crate::output::budget::trace_stopped_note;
use crate::output::paths::{check_outputs, Output};
use crate::output::trace::check_trace;
use crate::output::OutputError;
use crate::parse::{
    duration, parse_bus_cells, parse_bus_id_list, parse_cells_per_bus, parse_kind, real, real32,
    seconds, whole, BusIdList, PROBABILITY, SEED,
};
use crate::sim::bus::HARDWARE_CELLS_MAX;
use cell_firmware::Bound;

/// Robot seconds per wall second, for `serve-bus` and `drive` alike.
const TIME_SCALE: Bound<f64> = Bound::<f64>::positive_to(MAX_TIME_SCALE);

/// Arguments of `loopy serve-bus`.
#[derive(Args, Debug)]
#[command(after_help = HARDWARE_STOP_HELP)]
pub(crate) struct ServeBusArgs {
    /// Number of servos, 3 to 253 on one ID space (IDs 0..N-1), up to 4048 with --cells-per-bus.
    #[arg(long, default_value_t = 36, allow_negative_numbers = true, value_parser = parse_bus_cells)]
    pub cells: u16,
    /// Two pseudo-terminals, IDs 0..N/2-1 and N/2..N-1 (0-17 and 18-35), as on the lab robot.
    #[arg(long, conflicts_with = "cells_per_bus")]
    pub split: bool,
    /// Servos per bus, 1 to 253: one pseudo-terminal per bus (at most 16),
    /// cell i the ID i % K on the bus i / K, as `run --cells-per-bus`.
    #[arg(long, value_name = "K", allow_negative_numbers = true, value_parser = parse_cells_per_bus)]
    pub cells_per_bus: Option<u16>,
    /// Return Delay Time of every servo at power-on, us, 0 to 508 (factory: 500).
    #[arg(long, value_name = "US", allow_negative_numbers = true, value_parser = whole::<u32>("--return-delay-us", Bound::whole(0, MAX_RETURN_DELAY_US.into())))]
    pub return_delay_us: Option<u32>,
    /// Robot seconds per wall second, > 0 and <= 1000 (for tests; `drive`
    /// must use the same value).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true, value_parser = real("--time-scale", TIME_SCALE))]
    pub time_scale: f64,
    /// Stop after this many wall seconds (default: until Ctrl-C).
    #[arg(long, allow_negative_numbers = true, value_parser = seconds("--wall-seconds"))]
    pub wall_seconds: Option<f64>,
    /// Stop answering at this wall second after start, as if unplugged...
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = duration("--unplug-at"))]
    pub unplug_at: Option<f64>,
    /// ...for this many wall seconds.
    #[arg(long, value_name = "S", default_value_t = 1.0, allow_negative_numbers = true, value_parser = duration("--unplug-for"))]
    pub unplug_for: f64,
    /// The ring's body on the floor.
    #[command(flatten)]
    pub body: BodyArgs,
    /// Ignore FAST_SYNC_READ / FAST_BULK_READ like servo firmware older than v45.
    #[arg(long)]
    pub no_fast_read: bool,
    /// Write the body's trace.csv (one row per 10 ms body step, or per
    /// --trace-every) here on exit.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Rows and size limits of trace.csv.
    #[command(flatten)]
    pub trace: TraceArgs,
}

/// Arguments of `loopy drive`.
#[derive(Args, Debug)]
#[command(after_help = HARDWARE_STOP_HELP)]
pub(crate) struct DriveArgs {
    /// Serial port of the servos (repeat for a second adapter).
    #[arg(long = "port", value_name = "DEV", required = true)]
    pub ports: Vec<String>,
    /// Servos per bus, 1 to 253, for rings over several buses: a --port per
    /// bus in order, cell i the ID i % K on the port i / K (without it: one
    /// ID space of at most 253 servos, cell i the ID i, on any port).
    #[arg(long, value_name = "K", allow_negative_numbers = true, value_parser = parse_cells_per_bus)]
    pub cells_per_bus: Option<u16>,
    /// Baud rate the servos are set to, 9600 to 10500000.
    #[arg(long, default_value_t = 4_000_000, allow_negative_numbers = true, value_parser = whole::<u32>("--baud", Bound::whole(BAUD_MIN.into(), BAUD_MAX.into())))]
    pub baud: u32,
    /// The cell model and its parameters.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Robot seconds to drive after the start ramp (default 600, or the
    /// whole experiment).
    #[arg(long, allow_negative_numbers = true, value_parser = seconds("--seconds"))]
    pub seconds: Option<f64>,
    /// Compute this many robot seconds of chemistry before the robot moves
    /// (300: start from the formed 3-lobe pattern instead of the noise).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = duration("--prerun"))]
    pub prerun: f64,
    /// Amplitude of the initial noise, 0 to 1 (default: the cell's, 0.01).
    #[arg(long, allow_negative_numbers = true, value_parser = real32("--noise", PROBABILITY))]
    pub noise: Option<f32>,
    /// Seed of the initial noise.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = whole::<u64>("--seed", SEED))]
    pub seed: u64,
    /// Servos whose torque is turned off (the paper's actuator failure), e.g.
    /// `0,5,9`; each ID once, below --cells ("": none).
    #[arg(long, value_name = "ID,...", default_value = "", allow_negative_numbers = true, value_parser = parse_bus_id_list)]
    pub fail: BusIdList,
    /// A change at robot time T after the ramp (repeatable): `300:v=2`,
    /// `600:beta=300`, `900:fail=3,4`, `1200:restore=3`.
    #[arg(long = "step", value_name = "T:KEY=VALUE", allow_hyphen_values = true, value_parser = Step::parse)]
    pub steps: Vec<Step>,
    /// The schedule of one of the paper's experiments: wave-speed (v),
    /// lobe-size (beta), lobe-count (gamma_act), failure (one more servo off
    /// per step, IDs 0, 1, 2, ...).
    #[arg(long, value_name = "KIND", value_parser = parse_kind)]
    pub experiment: Option<Kind>,
    /// Robot seconds per experiment step (the paper: 300).
    #[arg(long, default_value = "300", allow_negative_numbers = true, value_parser = seconds("--step-seconds"))]
    pub step_seconds: f64,
    /// Robot seconds at the base parameters before the experiment's first step.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = duration("--warmup"))]
    pub warmup: f64,
    /// Robot seconds of the start ramp from the present shape.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true, value_parser = duration("--ramp"))]
    pub ramp: f64,
    /// Shortest control cycle, wall ms, 0 to 1000 (0: as fast as the bus goes).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true, value_parser = real("--cycle-ms", Bound::closed(0.0, CYCLE_MS_MAX)))]
    pub cycle_ms: f64,
    /// Profile Velocity of every servo, 0 to 32767 (0.229 rpm units; 0: unlimited).
    #[arg(long, default_value_t = 200, allow_negative_numbers = true, value_parser = whole::<u32>("--profile-velocity", Bound::whole(0, PROFILE_VELOCITY_MAX.into())))]
    pub profile_velocity: u32,
    /// Joint limit, rad, > 0 and <= 3.1: goals are clamped to +-this (also
    /// the servos' position limits).
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true, value_parser = real32("--joint-limit", Bound::<f64>::positive_to(JOINT_LIMIT_MAX)))]
    pub joint_limit: f32,
    /// What the end of the run or Ctrl-C does.
    #[arg(long, default_value = "hold", value_parser = choice::<OnStop>())]
    pub on_stop: OnStop,
    /// How present positions are read.
    #[arg(long, default_value = "auto", value_parser = choice::<ReadMode>())]
    pub read: ReadMode,
    /// Extra reply time for USB latency and scheduling, us, 0 to 1000000.
    #[arg(long, default_value_t = 3_000, allow_negative_numbers = true, value_parser = whole::<u32>("--margin-us", Bound::whole(0, MARGIN_US_MAX.into())))]
    pub margin_us: u32,
    /// Re-reads of servos that did not answer, per cycle, 0 to 100.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = whole::<u32>("--retries", Bound::whole(0, RETRIES_MAX.into())))]
    pub retries: u32,
    /// Robot seconds per wall second, > 0 and <= 1000: 1 on hardware;
    /// against `serve-bus --time-scale K` use the same K.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true, value_parser = real("--time-scale", TIME_SCALE))]
    pub time_scale: f64,
    /// Output directory (summary.json, trace.csv, hardware.json, ring.html).
    #[arg(long, default_value = "out-robot")]
    pub out: PathBuf,
    /// Rows and size limits of trace.csv.
    #[command(flatten)]
    pub trace: TraceArgs,
}

/// `loopy serve-bus`: until `stop` (or --wall-seconds), then writes its
/// trace.
pub(crate) fn cmd_serve_bus(a: ServeBusArgs, stop: &Stop) -> Result<(), CliError> {
    let out = a.out.as_deref().map(|p| Output::dir("--out", p));
    check_outputs(&[], out.as_slice())?;
    let mut cfg = ServeConfig::new(a.cells);
    cfg.split = a.split;
    cfg.cells_per_bus = a.cells_per_bus;
    cfg.return_delay_us = a.return_delay_us;
    cfg.time_scale = a.time_scale;
    cfg.out = a.out.clone();
    cfg.no_fast_read = a.no_fast_read;
    cfg.body = a.body.body((Friction::Viscous, ServoModel::Stiff));
    cfg.trace_every_s = a.trace.trace_every;
    cfg.max_output_bytes = a.trace.budget.max_output_bytes();
    if let (Some(wall), Some(_)) = (a.wall_seconds, &a.out) {
        // The length is known: refuse up front, as run does.
        let every = cfg.trace_interval();
        let rows = (wall * cfg.time_scale / every).ceil() as u64 + 1;
        check_trace(usize::from(cfg.cells), every, rows, cfg.max_output_bytes)
            .map_err(|e| ServeError::Output(OutputError::TooLarge(e)))?;
    }
    let limit = cfg.max_output_bytes;
    let server = ServeBus::start(cfg)?;
    {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{}", server.paths().join(" "));
        let _ = out.flush();
    }
    let ids = match a.cells_per_bus {
        Some(k) => format!("IDs 0..{} on each bus", k.min(a.cells) - 1),
        None => format!("IDs 0..{}", a.cells - 1),
    };
    eprintln!(
        "serving {} XM430-W210 servos ({ids}) on {}; torque off, ring a circle; Ctrl-C stops",
        a.cells,
        server.paths().join(" and ")
    );
    let t0 = Instant::now();
    let mut unplugged = false;
    let mut unstuffed_seen = 0;
    let mut warned_at: Option<Instant> = None;
    while stop.requested().is_none() {
        let w = t0.elapsed().as_secs_f64();
        // The first such packet at once, then at most every 10 s.
        let u = server.rx_stats().unstuffed_packets;
        if u > unstuffed_seen && warned_at.is_none_or(|t| t.elapsed() >= Duration::from_secs(10)) {
            eprintln!("{}", unstuffed_warning(u));
            unstuffed_seen = u;
            warned_at = Some(Instant::now());
        }
        if a.wall_seconds.is_some_and(|s| w >= s) {
            break;
        }
        if let Some(at) = a.unplug_at {
            if !unplugged && w >= at {
                unplugged = true;
                server.unplug_for(Duration::from_secs_f64(a.unplug_for.max(0.0)));
                eprintln!("unplugged for {} s", a.unplug_for);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let r = server.stop()?;
    eprintln!(
        "stopped after {:.1} s of robot time ({} body steps), {} bytes received, {} replies sent",
        r.robot_seconds, r.steps, r.bytes_in, r.replies
    );
    eprintln!("{}", rx_summary(&r.rx));
    if let Some(t) = r.trace_stopped_at_s {
        eprintln!("warning: {}", trace_stopped_note(t, limit));
    }
    for f in &r.files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

/// What a client that did not stuff `FF FF FD` should read.
fn unstuffed_warning(total: u32) -> String {
    format!(
        "warning: {total} packet(s) so far carried FF FF FD unstuffed (the official \
         ROBOTIS SDK sends values with these bytes so); executed as the e-manual's \
         reception rules read them, as a servo does. See docs/hardware.md"
    )
}

/// The servos' receive statistics, one line.
fn rx_summary(rx: &RxStats) -> String {
    format!(
        "servo receivers: {} packets, {} CRC errors, {} bad lengths, {} garbage bytes, \
         {} with FF FF FD unstuffed, {} partial packets timed out",
        rx.packets,
        rx.crc_errors,
        rx.length_errors,
        rx.skipped_bytes,
        rx.unstuffed_packets,
        rx.timed_out
    )
}

/// `loopy drive`: until the end of the run or `stop`, then the safe stop
/// and the results.
pub(crate) fn cmd_drive(a: DriveArgs, stop: &Stop) -> Result<(), CliError> {
    check_outputs(&[], &[Output::dir("--out", &a.out)])?;
    let p = a.model.params_for(a.experiment)?;
    let one_id_space = a.cells_per_bus.is_none() && p.cells > DYNAMIXEL_IDS;
    let Some(bus_cells) = u16::try_from(p.cells)
        .ok()
        .filter(|&n| u32::from(n) <= HARDWARE_CELLS_MAX && !one_id_space)
    else {
        return Err(DriveError::from(ConfigError::TooManyCells(p.cells)).into());
    };
    let mut cfg = DriveConfig::new(a.ports.clone(), p, a.model.preset.name());
    cfg.cells_per_bus = a.cells_per_bus;
    cfg.baud = a.baud;
    cfg.seed = a.seed;
    cfg.noise = a.noise;
    cfg.prerun_s = a.prerun;
    cfg.seconds = a.seconds.unwrap_or(600.0);
    if let Some(kind) = a.experiment {
        let (steps, total) = experiment_schedule(kind, bus_cells, a.warmup, a.step_seconds);
        cfg.schedule = steps;
        cfg.seconds = a.seconds.unwrap_or(total);
    }
    cfg.schedule.extend(a.steps.iter().cloned());
    cfg.time_scale = a.time_scale;
    cfg.cycle_ms = a.cycle_ms;
    cfg.ramp_s = a.ramp;
    cfg.fail = a.fail.0.clone();
    cfg.profile_velocity = a.profile_velocity;
    cfg.limits = JointLimits {
        min_rad: -a.joint_limit,
        max_rad: a.joint_limit,
    };
    cfg.on_stop = a.on_stop;
    cfg.read = a.read;
    cfg.margin_us = a.margin_us;
    cfg.retries = a.retries;
    cfg.out = Some(a.out.clone());
    cfg.trace_every_s = a.trace.trace_every.unwrap_or(TRACE_DT);
    cfg.max_output_bytes = a.trace.budget.max_output_bytes();
    cfg.verbose = true;
    let o = drive(&cfg, stop)?;
    let s = &o.summary;
    let h = &o.stats;
    println!(
        "{} servos on {}, preset {}, {:.1} s of robot time in {:.1} s",
        s.cells,
        h.ports.join(" + "),
        s.preset,
        s.seconds,
        h.wall_s
    );
    println!(
        "cycles             {} ({} reads), bus time per cycle mean {:.2} ms, p50 {:.2}, p99 {:.2}, max {:.2}",
        h.cycles, h.read_mode, h.cycle_ms_mean, h.cycle_ms_p50, h.cycle_ms_p99, h.cycle_ms_max
    );
    let e = &h.errors;
    println!(
        "bus errors         timeouts {}, crc {}, framing {}, status {}, io {}; retries {} ({} recovered); cycles with a missing reading {}",
        e.timeouts, e.crc, e.framing, e.status, e.io, h.retries, h.retry_successes, h.cycles_with_missing
    );
    for (id, a) in &h.servo_alerts {
        println!(
            "servo alerts       servo {id}: {} alert(s), last {}; {} reboot(s), {} recovery(ies)",
            a.alerts,
            a.last_errors.join(", "),
            a.reboots,
            a.recoveries
        );
    }
    println!("{}", Figures(s));
    println!(
        "stop               {}{}",
        h.on_stop,
        if h.interrupted { " (Ctrl-C)" } else { "" }
    );
    println!("wrote              {}", a.out.display());
    Ok(())
}
