//! The arguments of one sweep run, resolved from its spec: what
//! `args.json` holds, and the parameters, body and world they name.

use std::collections::BTreeMap;
use std::path::Path;

use cell_firmware::{Params, Preset, SyncMode};
use serde::{Deserialize, Serialize};

use crate::body::{Friction, ServoModel};
use crate::parse::build_params;
use crate::sim::Mode;

/// The arguments of one run, resolved: what `args.json` holds and what
/// decides whether a finished run can be kept.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunArgs {
    /// Cells in the ring.
    pub cells: u32,
    /// The preset's name.
    pub preset: String,
    /// Robot seconds.
    pub seconds: f64,
    /// `fast` or `fidelity`.
    pub mode: String,
    /// Ground friction model.
    pub friction: String,
    /// Servo model.
    pub servo: String,
    /// Cell pacing.
    pub sync: String,
    /// Cells whose torque is off from the start.
    pub fail: Vec<u32>,
    /// The fault schedule, one fault per entry as `--fault` writes it.
    pub faults: Vec<String>,
    /// Seed of the noise and the link faults.
    pub seed: u64,
    /// Probability that a link bit flips.
    pub bit_flip_rate: f64,
    /// Probability that a link byte is lost.
    pub drop_rate: f64,
    /// Robot seconds between rows of trace.csv.
    pub trace_every: f64,
    /// Parameter overrides by name (as `--param`).
    pub params: BTreeMap<String, f64>,
    /// The world file (as `--world`), if any: held whole, so a changed
    /// file runs again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<WorldSource>,
    /// Amplitude of the initial noise on q_act and q_inh, 0 to 1 (absent:
    /// the cell's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<f64>,
    /// What the run does with these arguments: `loopy run` unless a
    /// built-in sweep says otherwise.
    #[serde(default, skip_serializing_if = "Job::is_run")]
    pub job: Job,
}

/// What a sweep run does.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Job {
    /// `loopy run` of `seconds`: the trace, the figures and the summary.
    #[default]
    Run,
    /// One continuous run of a paper experiment (`loopy experiment`): a
    /// warm-up at the arguments, then parameter steps while the ring keeps
    /// going.
    Stepped(crate::jobs::experiment::StepSchedule),
    /// A point of the morphology space (`loopy morphospace`): `seconds` of
    /// fast mode at the arguments with beta and gamma_act set (unchecked
    /// beyond their own bounds: an unstable point is the map's), measuring
    /// only the final shape and chemistry.
    MorphospacePoint {
        /// The point's beta.
        beta: f64,
        /// The point's gamma_act.
        gamma_act: f64,
    },
}

impl Job {
    /// Whether this is a plain `loopy run`.
    pub fn is_run(&self) -> bool {
        *self == Job::Run
    }
}

/// A world file of a sweep: its name as the spec gives it, and its text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSource {
    /// The file, as the spec names it (relative to the spec).
    pub file: String,
    /// Its content.
    pub text: String,
}

impl Default for RunArgs {
    /// `loopy run`'s defaults.
    fn default() -> Self {
        RunArgs {
            cells: 36,
            preset: Preset::Calibrated3Lobes.name().to_string(),
            seconds: 600.0,
            mode: Mode::Fidelity.name().to_string(),
            friction: <&str>::from(Friction::Viscous).to_string(),
            servo: <&str>::from(ServoModel::Stiff).to_string(),
            sync: <&str>::from(SyncMode::Lockstep).to_string(),
            fail: Vec::new(),
            faults: Vec::new(),
            seed: 1,
            bit_flip_rate: 0.0,
            drop_rate: 0.0,
            trace_every: crate::jobs::run::TRACE_DT,
            params: BTreeMap::new(),
            world: None,
            noise: None,
            job: Job::Run,
        }
    }
}

impl RunArgs {
    /// The world, checked against this run's ring and body (as `loopy run
    /// --world` checks it), if there is one.
    pub fn world(&self) -> Result<Option<std::sync::Arc<crate::world::World>>, String> {
        let Some(source) = &self.world else {
            return Ok(None);
        };
        let chain = |e: crate::world::WorldFileError| format!("world: {}", crate::chain::Chain(&e));
        let world =
            crate::world::World::parse(Path::new(&source.file), &source.text).map_err(chain)?;
        let body = self.body()?;
        let ring = crate::body::Body::circle(self.cells as usize, body.clone())
            .map_err(|e| crate::chain::Chain(&e).to_string())?;
        world.check_clear_of(ring.positions()).map_err(chain)?;
        world.check_body(&body).map_err(chain)?;
        Ok(Some(std::sync::Arc::new(world)))
    }

    /// The body model of this run.
    pub fn body(&self) -> Result<crate::body::BodyConfig, String> {
        Ok(crate::body::BodyConfig {
            friction: self.friction.parse().map_err(|_| self.friction.clone())?,
            servo: self.servo.parse().map_err(|_| self.servo.clone())?,
            ..crate::body::BodyConfig::default()
        })
    }

    /// The parameters: the preset for the ring, then the overrides.
    pub fn params(&self) -> Result<Params, crate::parse::ArgError> {
        let preset: Preset = self
            .preset
            .parse()
            .map_err(|_| crate::parse::ArgError::Preset(self.preset.clone()))?;
        let overrides: Vec<_> = self
            .params
            .iter()
            .map(|(k, &v)| crate::parse::ParamOverride {
                key: k.clone(),
                value: v as f32,
            })
            .collect();
        build_params(preset, self.cells, &overrides)
    }
}
