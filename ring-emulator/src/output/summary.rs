//! `summary.json`: the stable, documented result of one run.
//!
//! The schema is versioned by [`Summary::schema_version`] ([`SCHEMA_VERSION`]).
//! Keys appear in the order of the struct fields below, and that order is
//! part of the schema. Readers should ignore keys they do not know, so that
//! a later version may add keys at the end. Every key, its unit and an
//! example are in `ring-emulator/README-output.md`.
//!
//! Floating-point values that are not finite (NaN, ±inf: e.g. an omega that
//! could not be measured) are written as JSON `null` and read back as NaN.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::OutputError;
use super::{BusErrors, Chemistry, FaultOutcome, LinkErrors};

/// Largest `summary.json` read, bytes: a few kB, and an entry of at most
/// 384 bytes per fault of at most `sim::faults::MAX_FAULTS`.
pub const MAX_SUMMARY_BYTES: u64 = 16_000_000;

/// The version of the `summary.json` schema written by this crate.
///
/// - 1: the first schema.
/// - 2: `mode` may be `"robot"` (`loopy drive`) or `"recording"` (`loopy
///   analyze`); `servo_bus` (servo-bus errors, omitted when all zero) is
///   added at the end, and bus status errors are no longer counted under
///   `link_errors.bad_values`. `servo_alerts` (per servo, omitted when no
///   servo raised one) follows it.
/// - 3: neighbour frames carry Reed-Solomon parity: `link_errors.corrected`
///   (frames repaired) is added at the end of `link_errors`, `framing`
///   counts runs of bytes that formed no frame, `bad_values` includes
///   values outside the state band; `chemistry` (the share of cell-ticks
///   that advanced, self-resets, forced steps) is added at the end.
/// - 4: `physics.model` names what produced the motion (`"emulator"`,
///   `"recording"` or the name given to `loopy analyze --model`); `source`
///   (the recording `loopy analyze` read) is added at the end.
pub const SCHEMA_VERSION: u32 = 4;

/// The value of [`PhysicsInfo::model`] for the emulator's quasi-static body.
pub const MODEL_EMULATOR: &str = "emulator";
/// The value of [`PhysicsInfo::model`] for a recorded motion of unnamed
/// origin (`loopy analyze` without `--model`).
pub const MODEL_RECORDING: &str = "recording";
/// [`PhysicsInfo::friction`] and [`PhysicsInfo::servo`] of a motion that no
/// body model of this crate produced.
pub const NO_BODY_MODEL: &str = "none";

/// The value of [`Summary::mode`] for a run where every byte goes through
/// the simulated links and servo buses.
pub const MODE_FIDELITY: &str = "fidelity";
/// The value of [`Summary::mode`] for direct neighbour exchange.
pub const MODE_FAST: &str = "fast";
/// The value of [`Summary::mode`] for a run of the real robot (`loopy drive`).
pub(crate) const MODE_ROBOT: &str = "robot";
/// The value of [`Summary::mode`] for a recorded motion (`loopy analyze`).
pub(crate) const MODE_RECORDING: &str = "recording";

/// The result of one run, as written to `summary.json`.
///
/// Angular velocities are in rad/s of robot time, counter-clockwise positive
/// (seen from above, x right, y up), measured about the ring's centroid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of cells in the ring (N).
    pub cells: u32,
    /// Name of the parameter preset the run started from (e.g. `"paper"`).
    pub preset: String,
    /// Every model parameter actually used, by name (e.g. `beta`,
    /// `gamma_act`, `v`, `s`, `dt`), after presets and `--param` overrides.
    /// Units are those of the cell model (dimensionless morphogen units;
    /// `dt` in morphogen time units). Sorted by name.
    #[serde(with = "nullable_map")]
    pub params: BTreeMap<String, f64>,
    /// Robot time simulated, in seconds.
    #[serde(with = "crate::nullable")]
    pub seconds: f64,
    /// `"fidelity"` (every byte through links and servo buses), `"fast"`
    /// (direct neighbour exchange), `"robot"` (the real robot) or
    /// `"recording"` (a recorded motion). See [`MODE_FIDELITY`] and the
    /// other `MODE_` constants.
    pub mode: String,
    /// Number of lobes of the final shape (dominant mode of the joint-angle
    /// pattern), 0 for no pattern.
    pub lobes: u32,
    /// The paper's continuum pattern speed along the chain, 2*pi*v/(N*s),
    /// in rad/s. Positive for v > 0.
    #[serde(with = "crate::nullable")]
    pub omega_mc_analytic: f64,
    /// The central difference's phase speed for the dominant mode k,
    /// v*sin(2*pi*k/N)/(k*s), in rad/s. What the discrete model should give.
    #[serde(with = "crate::nullable")]
    pub omega_mc_discrete: f64,
    /// Measured speed of the morphogen pattern along the chain (morphology
    /// relative to the cells), rad/s, positive when the pattern moves towards
    /// higher cell indices.
    #[serde(with = "crate::nullable")]
    pub omega_mc: f64,
    /// Measured rotation of the lobe pattern in the environment (morphology
    /// relative to the environment), rad/s, CCW positive.
    #[serde(with = "crate::nullable")]
    pub omega_me: f64,
    /// Measured rotation of the cells in the environment (mean unwrapped
    /// polar angle of the cells about the centroid), rad/s, CCW positive.
    #[serde(with = "crate::nullable")]
    pub omega_ce: f64,
    /// Turning-function distance (Arkin et al.) of the final shape from the
    /// reference shape, in radians (L2 norm of the turning-function
    /// difference over unit perimeter); 0 means the same shape.
    #[serde(with = "crate::nullable")]
    pub turning_distance: f64,
    /// Robot seconds simulated per wall-clock second (higher is faster).
    #[serde(with = "crate::nullable")]
    pub real_time_factor: f64,
    /// Error counters summed over every link and servo bus of the run.
    pub link_errors: LinkErrors,
    /// The body-mechanics model that produced the motion.
    pub physics: PhysicsInfo,
    /// How far the commanded joint angles were from closing the loop, in
    /// radians: sum of the goal angles minus 2*pi, at the end of the run.
    /// The body takes the nearest closed shape; 0 means an exactly closable
    /// command.
    #[serde(with = "crate::nullable")]
    pub closure_offset_rad: f64,
    /// Version of this schema, [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Free-form remarks (warnings, calibration notes). Omitted when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Servo-bus errors, summed over every bus (schema 2). Omitted when
    /// all are zero.
    #[serde(default, skip_serializing_if = "BusErrors::is_zero")]
    pub servo_bus: BusErrors,
    /// Hardware alerts per servo by its cell (on one bus, its ID; its
    /// Hardware Error Status went nonzero), apart from `servo_bus`: an alert is no bus error. Omitted
    /// when no servo raised one.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub servo_alerts: BTreeMap<u16, ServoAlerts>,
    /// How the cells' chemistry kept its pace (emulated rings only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chemistry: Option<Chemistry>,
    /// Every fault of the run's schedule, what it cost and when the ring
    /// was back. Omitted without a schedule.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultOutcome>,
    /// The recording the motion came from (`loopy analyze`): file, format,
    /// frame rate, markers, floor and gaps, as `recording::SourceInfo`
    /// writes it (schema 4). Omitted for runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<serde_json::Value>,
    /// The world the ring ran in (`--world`): contacts, forces,
    /// penetration, obstacle displacement. Omitted without a world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<crate::world::WorldSummary>,
}

/// What one servo's hardware alerts came to (event counts).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServoAlerts {
    /// Alerts seen.
    pub alerts: u64,
    /// REBOOTs sent to clear them.
    pub reboots: u64,
    /// Times the servo was brought up again after one.
    pub recoveries: u64,
    /// Hardware Error Status (70) of the last alert, by bit name
    /// (`"overload"`, `"electrical shock"`, ...).
    pub last_errors: Vec<String>,
}

impl ServoAlerts {
    /// Counts one event of the servo's supervisor.
    pub fn count(&mut self, event: &hal_dynamixel::supervisor::Event) {
        use hal_dynamixel::supervisor::Event;
        match event {
            Event::Alert(e) => {
                self.alerts += 1;
                self.last_errors = e.names().map(String::from).collect();
            }
            Event::Rebooting => self.reboots += 1,
            Event::Up if self.reboots > 0 => self.recoveries += 1,
            _ => {}
        }
    }
}

/// The physics model of the run, named in figure captions too.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicsInfo {
    /// Ground friction model: `"viscous"` (isotropic viscous, the default)
    /// or `"coulomb"` (isotropic Coulomb); `"none"` for a recording.
    pub friction: String,
    /// Servo model: `"stiff"` (closest closed shape to the goal angles) or
    /// `"torque-limited"` (compliant); `"none"` for a recording.
    pub servo: String,
    /// Physical length of one link (joint to joint), in metres; for a
    /// recording the mean measured distance between neighbouring markers.
    #[serde(with = "crate::nullable")]
    pub link_length_m: f64,
    /// What produced the motion: [`MODEL_EMULATOR`] (this crate's
    /// quasi-static body, with the friction and servo above),
    /// [`MODEL_RECORDING`], or the name given to `loopy analyze --model`
    /// (e.g. `"mujoco-contacts"`). Schema 4; older files read as emulator.
    #[serde(default = "emulator_model")]
    pub model: String,
    /// How the body meets a world that moves it (contacts, patches,
    /// slope); omitted without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<String>,
}

fn emulator_model() -> String {
    MODEL_EMULATOR.to_string()
}

impl PhysicsInfo {
    /// A one-line description for figure captions and titles, e.g.
    /// `"viscous friction, stiff servos, link 0.100 m"` (the emulator's
    /// body); for a recording `"recorded motion, no body model, link 0.100 m
    /// measured"`, or with a model name `"mujoco-contacts (recorded motion,
    /// link 0.100 m measured)"`.
    pub fn describe(&self) -> String {
        if self.friction == NO_BODY_MODEL {
            if self.model == MODEL_RECORDING {
                format!(
                    "recorded motion, no body model, link {:.3} m measured",
                    self.link_length_m
                )
            } else {
                format!(
                    "{} (recorded motion, link {:.3} m measured)",
                    self.model, self.link_length_m
                )
            }
        } else if self.model == MODEL_EMULATOR {
            format!(
                "{} friction, {} servos, link {:.3} m",
                self.friction, self.servo, self.link_length_m
            )
        } else {
            format!(
                "{}: {} friction, {} servos, link {:.3} m",
                self.model, self.friction, self.servo, self.link_length_m
            )
        }
    }
}

impl Summary {
    /// Pretty JSON with a trailing newline, exactly what `summary.json` holds.
    pub(crate) fn to_json_pretty(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        let mut s = serde_json::to_string_pretty(self).expect("summary serialises");
        s.push('\n');
        s
    }

    /// Parses `summary.json` text.
    #[cfg(test)]
    pub(crate) fn from_json(text: &str) -> Result<Summary, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// Reads a `summary.json` file of at most [`MAX_SUMMARY_BYTES`].
    pub fn read(path: impl AsRef<Path>) -> Result<Summary, OutputError> {
        let path = path.as_ref();
        super::read::read_json(path, MAX_SUMMARY_BYTES, "a summary.json")
    }

    /// Writes `summary.json` text to `path` (not atomically; use
    /// [`OutputDir::write_json`](super::OutputDir::write_json) in runs).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), OutputError> {
        super::dir::write_file(path.as_ref(), self.to_json_pretty().as_bytes())
    }
}

/// The same for the values of a map.
mod nullable_map {
    use std::collections::BTreeMap;

    use serde::ser::SerializeMap;
    use serde::{Deserialize, Deserializer, Serializer};

    pub(crate) fn serialize<S: Serializer>(
        m: &BTreeMap<String, f64>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(m.len()))?;
        for (k, v) in m {
            let v = if v.is_finite() { Some(*v) } else { None };
            map.serialize_entry(k, &v)?;
        }
        map.end()
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<BTreeMap<String, f64>, D::Error> {
        let m = BTreeMap::<String, Option<f64>>::deserialize(d)?;
        Ok(m.into_iter()
            .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
            .collect())
    }
}
