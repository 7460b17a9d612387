//! The world experiments (docs/environment.md): `obstacle`, `push`,
//! `terrain` and `slope`. Each is a built-in sweep (`jobs::sweep`): one run
//! of `loopy run` per case from the same start, its world written out
//! beside the runs as `case-<i>.toml`, under `runs/case-<i>-<label>/`, with
//! the sweep's `results.csv` and `results.parquet`, and resumed as a sweep
//! is. From the runs' own files it writes `world-experiment.json` and
//! `<kind>.png`: every case's world, the ring at the start (grey) and at the
//! end (blue), the last contact forces (red arrows), with its numbers.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;
use serde::Serialize;

use super::guard::Guard;
use super::run::TRACE_DT;
use super::sweep::{run_sweep, RunArgs, SweepError, SweepOptions, SweepRun, SweepSpec};
use super::JobError;
use crate::body::Friction;
use crate::jobs::experiment::morphospace::Shard;
use crate::output::{read_trace, Summary, SUMMARY_FILE};
use crate::world::draw::{world_png, Panel};
use crate::world::{World, WorldSummary};

/// A world experiment, named `"obstacle"`, ... (strum's).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, strum::EnumString, strum::IntoStaticStr, strum::VariantArray,
)]
#[strum(serialize_all = "kebab-case")]
pub enum WorldExperiment {
    /// A fixed wall beside the ring, and a peg inside it.
    Obstacle,
    /// A movable box beside the ring, light and heavy.
    Push,
    /// A friction step (tile to carpet) under the ring, Coulomb floor.
    Terrain,
    /// Tilts of the floor, viscous and Coulomb.
    Slope,
}

/// One case: a name, its world file (empty: the bare floor), its floor law.
struct Case {
    label: &'static str,
    world: String,
    friction: Friction,
}

const WALL: &str = "[[obstacle]]\nshape = \"box\"\ncenter = [0.7, 0.0]\nsize = [0.2, 1.0]\n";

/// A peg far from the ring: the bare floor in the same (compliant) model
/// as the cases with a world.
const FAR_PEG: &str = "[[obstacle]]\nshape = \"circle\"\ncenter = [50.0, 0.0]\nradius = 0.1\n";

fn slope(angle: f64) -> String {
    format!("[slope]\nangle_deg = {angle}\ndirection_deg = 0.0\n")
}

impl WorldExperiment {
    /// The command-line name (strum's).
    pub fn name(self) -> &'static str {
        self.into()
    }

    fn cases(self) -> Vec<Case> {
        let v = Friction::Viscous;
        let c = Friction::Coulomb;
        let case = |label, world: &str, friction| Case {
            label,
            world: world.to_string(),
            friction,
        };
        match self {
            WorldExperiment::Obstacle => vec![
                case("bare floor (far peg)", FAR_PEG, v),
                case("wall x 0.6..0.8", WALL, v),
                case(
                    "peg r 0.40 inside",
                    "[[obstacle]]\nshape = \"circle\"\ncenter = [0.0, 0.0]\nradius = 0.40\n",
                    v,
                ),
            ],
            WorldExperiment::Push => {
                let b = |f: f64| {
                    format!("[[obstacle]]\nshape = \"box\"\ncenter = [0.7, 0.0]\nsize = [0.2, 0.4]\nmovable = true\nmass = 0.5\nfriction = {f}\n")
                };
                vec![
                    case("box, floor 2 N s/m", &b(2.0), v),
                    case("box, floor 20 N s/m", &b(20.0), v),
                    case("box, floor 200 N s/m", &b(200.0), v),
                ]
            }
            WorldExperiment::Terrain => {
                let carpet_of = |x0: f64, mu: f64| {
                    format!("[[patch]]\npoints = [[{x0}, -5], [5, -5], [5, 5], [{x0}, 5]]\nfriction = \"coulomb\"\ncoefficient = {mu}\n")
                };
                let carpet = |x0: f64| carpet_of(x0, 0.8);
                vec![
                    case("tile (mu 0.42)", &carpet_of(-5.0, 0.4247), c),
                    case("carpet for x > 0", &carpet(0.0), c),
                    case("carpet (mu 0.8)", &carpet(-5.0), c),
                ]
            }
            WorldExperiment::Slope => vec![
                case("viscous, 1 deg", &slope(1.0), v),
                case("viscous, 3 deg", &slope(3.0), v),
                case("viscous, 5 deg", &slope(5.0), v),
                case("Coulomb, 3 deg", &slope(3.0), c),
                case("Coulomb, 15 deg", &slope(15.0), c),
                case("Coulomb, 24 deg", &slope(24.0), c),
            ],
        }
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct WorldExperimentSpec {
    /// Which experiment.
    pub kind: WorldExperiment,
    /// Every case's run but its world, floor law and length: the ring,
    /// the preset and its overrides, the mode, the servo model, the seed.
    pub base: RunArgs,
    /// Robot seconds per case.
    pub seconds: f64,
    /// Worker threads (0: one per core).
    pub jobs: usize,
    /// The limits.
    pub guard: Guard,
}

/// One case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// The case.
    pub label: String,
    /// Its run's directory, under the experiment's.
    pub dir: String,
    /// The floor law.
    pub friction: String,
    /// The run's window means, rad/s.
    pub omega_ce: f64,
    /// See `omega_ce`.
    pub omega_mc: f64,
    /// Lobes at the end.
    pub lobes: u32,
    /// The centroid's mean velocity over the run (x, y), m/s.
    pub centroid_velocity: [f64; 2],
    /// The slope's closed-form drift under viscous friction,
    /// m g sin(angle) / (c l), m/s (slope cases only).
    pub closed_form_drift: Option<f64>,
    /// The world block of the run's summary.
    pub world: Option<WorldSummary>,
}

/// A case's run directory under `runs/`: its index and its label.
fn case_id(i: usize, label: &str) -> String {
    let slug: String = label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("case-{i}-{slug}")
}

/// The world file of case `i`, written beside the runs for the reader.
fn world_file(i: usize) -> String {
    format!("case-{i}.toml")
}

/// The experiment as a sweep: one run per case, varying its label and
/// floor law.
fn sweep_of(spec: &WorldExperimentSpec) -> SweepSpec {
    let runs = spec
        .kind
        .cases()
        .into_iter()
        .enumerate()
        .map(|(i, case)| {
            let friction = <&str>::from(case.friction).to_string();
            SweepRun {
                index: i,
                id: case_id(i, case.label),
                varied: vec![
                    ("case".into(), case.label.into()),
                    ("friction".into(), friction.clone().into()),
                ],
                args: RunArgs {
                    friction,
                    seconds: spec.seconds,
                    trace_every: TRACE_DT,
                    world: Some(super::sweep::spec::WorldSource {
                        file: world_file(i),
                        text: case.world,
                    }),
                    ..spec.base.clone()
                },
            }
        })
        .collect();
    SweepSpec {
        file: PathBuf::from(format!("loopy experiment {}", spec.kind.name())),
        runs,
        varied: vec!["case".into(), "friction".into()],
        slurm: Default::default(),
    }
}

/// One finished case, from its run's files: its figures and its panel's
/// world, poses, ring at the start and at the end, and last contacts.
struct CaseRun {
    result: CaseResult,
    world: World,
    poses: Vec<[f64; 3]>,
    start: Vec<[f64; 2]>,
    end: Vec<[f64; 2]>,
    forces: Vec<crate::body::ContactForce>,
}

fn read_case(out: &Path, run: &SweepRun, label: &str) -> Result<CaseRun, JobError> {
    let dir = out.join("runs").join(&run.id);
    let s = Summary::read(dir.join(SUMMARY_FILE))?;
    let trace = read_trace(dir.join("trace.csv"))?;
    let source = run.args.world.as_ref();
    let text = source.map_or("", |w| w.text.as_str());
    let world = World::parse(Path::new(source.map_or("", |w| w.file.as_str())), text)?;
    let row = |k: usize| -> Vec<[f64; 2]> { trace.positions.get(k).cloned().unwrap_or_default() };
    let (start, end) = (row(0), row(trace.len().saturating_sub(1)));
    let centroid = |p: &[[f64; 2]]| {
        p.iter()
            .fold(Vector2::zeros(), |a, q| a + Vector2::new(q[0], q[1]))
            / p.len().max(1) as f64
    };
    let v = (centroid(&end) - centroid(&start)) / run.args.seconds;
    // The obstacles' poses at the end: the trace's last row, after the
    // sample columns that come first.
    let first = crate::world::SAMPLE_COLUMNS.len();
    let poses = trace
        .sample_values
        .last()
        .map(|v| {
            v[first.min(v.len())..]
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect()
        })
        .unwrap_or_default();
    // The args are the sweep's own, so their body model parses.
    let body = run.args.body().unwrap_or_default();
    let closed_form_drift = match (world.slope, body.friction) {
        (Some(sl), Friction::Viscous) => Some(
            body.mass_per_cell * body.gravity * sl.angle.sin()
                / (body.viscous_coeff * body.link_length),
        ),
        _ => None,
    };
    let forces = s
        .world
        .as_ref()
        .map(|w| w.last_contacts.iter().map(|c| c.force()).collect())
        .unwrap_or_default();
    Ok(CaseRun {
        result: CaseResult {
            label: label.to_string(),
            dir: format!("runs/{}", run.id),
            friction: run.args.friction.clone(),
            omega_ce: s.omega_ce,
            omega_mc: s.omega_mc,
            lobes: s.lobes,
            centroid_velocity: [v.x, v.y],
            closed_form_drift,
            world: s.world,
        },
        world,
        poses,
        start,
        end,
        forces,
    })
}

/// Runs every case of `spec` into `out` as a sweep (in parallel on every
/// core, resumed after a stop: finished cases are kept), then writes
/// `world-experiment.json` and the figure from the runs' files.
pub fn run_world_experiment(
    spec: &WorldExperimentSpec,
    out: &Path,
) -> Result<Vec<CaseResult>, JobError> {
    std::fs::create_dir_all(out).map_err(|e| super::run::dir_error("world experiment", e))?;
    let cases = spec.kind.cases();
    for (i, case) in cases.iter().enumerate() {
        std::fs::write(out.join(world_file(i)), &case.world)
            .map_err(|e| super::run::dir_error("world.toml", e))?;
    }
    let sweep = sweep_of(spec);
    let options = SweepOptions {
        out: out.to_path_buf(),
        shard: Shard::ALL,
        jobs: spec.jobs,
        progress: false,
        guard: spec.guard.clone(),
    };
    run_sweep(&sweep, &options).map_err(|e| match e {
        SweepError::Job(j) => j,
        other => JobError::Sweep(Box::new(other)),
    })?;
    let done = sweep
        .runs
        .iter()
        .zip(&cases)
        .map(|(run, case)| read_case(out, run, case.label))
        .collect::<Result<Vec<_>, _>>()?;
    let results: Vec<CaseResult> = done.iter().map(|c| c.result.clone()).collect();
    let json = serde_json::to_string_pretty(&results).unwrap_or_default();
    std::fs::write(out.join("world-experiment.json"), json + "\n")
        .map_err(|e| super::run::dir_error("world-experiment.json", e))?;
    let panels: Vec<Panel<'_>> = done
        .iter()
        .map(|c| {
            let r = &c.result;
            let mut notes = vec![format!(
                "omega_ce {:+.4} rad/s, {} lobes",
                r.omega_ce, r.lobes
            )];
            notes.push(format!(
                "centroid {:+.2}, {:+.2} mm/s",
                1e3 * r.centroid_velocity[0],
                1e3 * r.centroid_velocity[1]
            ));
            if let Some(ws) = &r.world {
                notes.push(format!(
                    "contacts {} steps, peak {:.2} N, pen. {:.1e} m, moved {:.3} m",
                    ws.contact_steps,
                    ws.peak_force_n,
                    ws.max_penetration_m,
                    ws.max_obstacle_displacement_m
                ));
            }
            Panel {
                label: r.label.clone(),
                world: Some(&c.world),
                poses: c.poses.clone(),
                ring_start: c.start.clone(),
                ring_end: c.end.clone(),
                forces: c.forces.clone(),
                notes,
            }
        })
        .collect();
    let title = format!(
        "loopy experiment {}: {} cells, preset {}, {} s per case, {} mode",
        spec.kind.name(),
        spec.base.cells,
        spec.base.preset,
        spec.seconds,
        spec.base.mode
    );
    let caption = "stiff servos through the compliant model; grey: start, blue: end; red: contact force (0.05 m/N)";
    world_png(
        &out.join(format!("{}.png", spec.kind.name())),
        &title,
        caption,
        &panels,
        1.3,
    )?;
    Ok(results)
}
