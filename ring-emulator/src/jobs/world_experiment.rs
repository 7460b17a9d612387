//! The world experiments (docs/environment.md): `obstacle`, `push`,
//! `terrain` and `slope`. Each is a set of runs of `loopy run` from the
//! same start, one per case (a world file written out beside its results),
//! summed up in `world-experiment.json` and drawn in `<kind>.png`: every
//! case's world, the ring at the start (grey) and at the end (blue), the
//! last contact forces (red arrows), with its numbers.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;
use serde::Serialize;

use super::guard::Guard;
use super::run::{run, RunSpec, TRACE_DT};
use super::sweep::parallel;
use super::JobError;
use crate::body::{Body, BodyConfig, Friction};
use crate::sim::faults::FaultSchedule;
use crate::sim::{Mode, RingConfig};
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
    /// The ring (its body's friction is each case's).
    pub ring: RingConfig,
    /// Fidelity or fast.
    pub mode: Mode,
    /// The preset's name.
    pub preset: String,
    /// Robot seconds per case.
    pub seconds: f64,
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

/// A case that ran: its figures, its world, and the ring at the start and
/// at the end.
type CaseRun = (CaseResult, std::sync::Arc<World>, (Body, Body));

/// One case of `spec`, the `i`-th, run into its directory under `out`.
fn run_case(
    spec: &WorldExperimentSpec,
    out: &Path,
    i: usize,
    case: &Case,
) -> Result<CaseRun, JobError> {
    let cells = spec.ring.params.cells as usize;
    let slug: String = case
        .label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let dir: PathBuf = out.join(format!("case-{i}-{slug}"));
    let world_file = out.join(format!("case-{i}.toml"));
    std::fs::write(&world_file, &case.world).map_err(|e| super::run::dir_error("world.toml", e))?;
    let world = World::parse(&world_file, &case.world)?;
    let mut ring = spec.ring.clone();
    ring.body = BodyConfig {
        friction: case.friction,
        ..ring.body
    };
    world.check_body(&ring.body)?;
    world.check_clear_of(
        Body::circle(cells, ring.body.clone())
            .map_err(|e| JobError::Ring(crate::sim::RingError::Body(e)))?
            .positions(),
    )?;
    let world = std::sync::Arc::new(world);
    ring.world = Some(world.clone());
    let run_spec = RunSpec {
        ring: ring.clone(),
        mode: spec.mode,
        preset: spec.preset.clone(),
        seconds: spec.seconds,
        fail: Vec::new(),
        progress: false,
        trace_every: TRACE_DT,
        trace_layout: Default::default(),
        guard: spec.guard.clone(),
        faults: FaultSchedule::new(Vec::new()),
        goals: false,
    };
    let o = run(&run_spec, Some(&dir))?;
    let s = &o.summary;
    let start = Body::circle(cells, ring.body.clone())
        .map_err(|e| JobError::Ring(crate::sim::RingError::Body(e)))?;
    let centroid = |b: &Body| {
        b.positions()
            .iter()
            .fold(Vector2::zeros(), |a, p| a + p.coords)
            / cells as f64
    };
    let v = (centroid(&o.body) - centroid(&start)) / spec.seconds;
    let closed_form_drift = match (world.slope, case.friction) {
        (Some(sl), Friction::Viscous) => Some(
            ring.body.mass_per_cell * ring.body.gravity * sl.angle.sin()
                / (ring.body.viscous_coeff * ring.body.link_length),
        ),
        _ => None,
    };
    let result = CaseResult {
        label: case.label.to_string(),
        dir: dir
            .file_name()
            .map(|d| d.to_string_lossy().into_owned())
            .unwrap_or_default(),
        friction: <&str>::from(case.friction).to_string(),
        omega_ce: s.omega_ce,
        omega_mc: s.omega_mc,
        lobes: s.lobes,
        centroid_velocity: [v.x, v.y],
        closed_form_drift,
        world: s.world.clone(),
    };
    Ok((result, world, (start, o.body)))
}

/// Runs every case of `spec` into `out` (a directory per case), the cases
/// in parallel on every core (the sweep engine's [`parallel`]; each case is
/// its own run, so the results do not depend on the thread count).
pub fn run_world_experiment(
    spec: &WorldExperimentSpec,
    out: &Path,
) -> Result<Vec<CaseResult>, JobError> {
    std::fs::create_dir_all(out).map_err(|e| super::run::dir_error("world experiment", e))?;
    let cases: Vec<(usize, Case)> = spec.kind.cases().into_iter().enumerate().collect();
    let done = parallel(&cases, 0, |(i, case)| run_case(spec, out, *i, case))?;
    let mut results = Vec::new();
    let mut worlds = Vec::new();
    let mut bodies = Vec::new();
    let cells = spec.ring.params.cells as usize;
    for d in done {
        let (result, world, start_end) = d?;
        results.push(result);
        worlds.push(world);
        bodies.push(start_end);
    }
    let json = serde_json::to_string_pretty(&results).unwrap_or_default();
    std::fs::write(out.join("world-experiment.json"), json + "\n")
        .map_err(|e| super::run::dir_error("world-experiment.json", e))?;
    let arrays = |b: &Body| b.positions().iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
    let panels: Vec<Panel<'_>> = results
        .iter()
        .zip(&worlds)
        .zip(&bodies)
        .map(|((r, w), (start, end))| {
            let bw = end.world();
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
                world: Some(w),
                poses: bw.map(|b| b.poses().to_vec()).unwrap_or_default(),
                ring_start: arrays(start),
                ring_end: arrays(end),
                forces: bw.map(|b| b.contact_forces().to_vec()).unwrap_or_default(),
                notes,
            }
        })
        .collect();
    let title = format!(
        "loopy experiment {}: {} cells, preset {}, {} s per case, {} mode",
        spec.kind.name(),
        cells,
        spec.preset,
        spec.seconds,
        spec.mode.name()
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
