//! `body.json`: a [`BodyConfig`] as a file, so that other engines build
//! the same body (validation/mujoco) and `loopy replay` can take one.
//!
//! Keys, in the order written (SI units in the names):
//!
//! | key | [`BodyConfig`] field |
//! |---|---|
//! | `cells` | the ring size (not a field) |
//! | `link_length_m` | `link_length` |
//! | `mass_per_cell_kg` | none: the quasi-static body has no mass; for engines with inertia |
//! | `friction` | `friction`: `"viscous"` or `"coulomb"` |
//! | `servo` | `servo`: `"stiff"` or `"torque-limited"` |
//! | `stiffness_nm_per_rad` | `stiffness` |
//! | `torque_limit_nm` | `torque_limit` |
//! | `servo_damping_nms_per_rad` | `servo_damping` |
//! | `friction_points_per_link` | `friction_points_per_link` |
//! | `viscous_coeff_ns_per_m2` | `viscous_coeff` |
//! | `coulomb_force_n` | `coulomb_force` |
//! | `joint_limit_rad` | `joint_limit` |
//! | `limit_stiffness_nm_per_rad` | `limit_stiffness` |
//! | `gravity_m_s2` | none: with `mass_per_cell_kg`, the weight for contact models |
//! | `coulomb_eps_speed_m_s` | `coulomb_eps_speed` (numerics) |
//! | `coulomb_iterations` | `coulomb_iterations` (numerics) |
//! | `max_substep_s` | `max_substep` (numerics) |
//! | `max_goal_step_rad` | `max_goal_step` (numerics) |
//!
//! Reading: a missing key takes its default, an unknown key is an error,
//! and every value is checked against its bound ([`BodyConfig::BOUNDS`],
//! [`CELLS_MIN`]..=[`CELLS_MAX`], [`MASS_BOUND`], [`GRAVITY_BOUND`]); each
//! error names the key, its line and the bound.

use std::fmt;
use std::path::{Path, PathBuf};

use cell_firmware::params::{CELLS_MAX, CELLS_MIN};
use serde::{Deserialize, Serialize};

use super::{BodyConfig, FieldBound, Friction, ServoModel};

/// Mass of one cell, kg: an XM430-W210 (82 g), its two brackets and screws
/// (about 20 g), the printed link, the board and cables (15-20 g). An
/// estimate (weigh a cell); only engines with inertia use it.
pub const MASS_PER_CELL_KG: f64 = 0.12;
/// Standard gravity, m/s^2.
pub const GRAVITY_M_S2: f64 = 9.81;
/// The bound of `mass_per_cell_kg`.
pub const MASS_BOUND: FieldBound = FieldBound::positive("mass_per_cell_kg", 100.0);
/// The bound of `gravity_m_s2`.
pub const GRAVITY_BOUND: FieldBound = FieldBound::positive("gravity_m_s2", 100.0);

/// The file's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyFile {
    pub cells: u64,
    pub link_length_m: f64,
    pub mass_per_cell_kg: f64,
    pub friction: String,
    pub servo: String,
    pub stiffness_nm_per_rad: f64,
    pub torque_limit_nm: f64,
    pub servo_damping_nms_per_rad: f64,
    pub friction_points_per_link: u64,
    pub viscous_coeff_ns_per_m2: f64,
    pub coulomb_force_n: f64,
    pub joint_limit_rad: f64,
    pub limit_stiffness_nm_per_rad: f64,
    pub gravity_m_s2: f64,
    pub coulomb_eps_speed_m_s: f64,
    pub coulomb_iterations: u64,
    pub max_substep_s: f64,
    pub max_goal_step_rad: f64,
}

impl Default for BodyFile {
    fn default() -> Self {
        BodyFile::new(36, &BodyConfig::default())
    }
}

/// The file's key of each [`BodyConfig::BOUNDS`] field.
const KEYS: [(&str, &str); 13] = [
    ("link_length", "link_length_m"),
    ("stiffness", "stiffness_nm_per_rad"),
    ("torque_limit", "torque_limit_nm"),
    ("servo_damping", "servo_damping_nms_per_rad"),
    ("friction_points_per_link", "friction_points_per_link"),
    ("viscous_coeff", "viscous_coeff_ns_per_m2"),
    ("coulomb_force", "coulomb_force_n"),
    ("coulomb_eps_speed", "coulomb_eps_speed_m_s"),
    ("coulomb_iterations", "coulomb_iterations"),
    ("joint_limit", "joint_limit_rad"),
    ("limit_stiffness", "limit_stiffness_nm_per_rad"),
    ("max_substep", "max_substep_s"),
    ("max_goal_step", "max_goal_step_rad"),
];

/// A `body.json` that cannot be used.
#[derive(Debug)]
pub enum BodyFileError {
    /// It could not be read.
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Not JSON, a wrong type or an unknown key (serde's message names the
    /// line and column).
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// A value outside its bound.
    Value {
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// Its line, 0 if the key is not written (a default).
        line: usize,
        /// The value as read.
        value: String,
        /// What it must be.
        bound: String,
    },
}

impl fmt::Display for BodyFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BodyFileError::Io { path, source } => {
                write!(f, "cannot read {}: {source}", path.display())
            }
            BodyFileError::Json { path, source } => write!(f, "{}: {source}", path.display()),
            BodyFileError::Value {
                path,
                key,
                line,
                value,
                bound,
            } => write!(f, "{}:{line}: {key} = {value}: {bound}", path.display()),
        }
    }
}

impl std::error::Error for BodyFileError {}

impl BodyFile {
    /// The file of a ring of `cells` cells with body `cfg`.
    pub fn new(cells: usize, cfg: &BodyConfig) -> BodyFile {
        BodyFile {
            cells: cells as u64,
            link_length_m: cfg.link_length,
            mass_per_cell_kg: MASS_PER_CELL_KG,
            friction: cfg.friction.name().into(),
            servo: cfg.servo.name().into(),
            stiffness_nm_per_rad: cfg.stiffness,
            torque_limit_nm: cfg.torque_limit,
            servo_damping_nms_per_rad: cfg.servo_damping,
            friction_points_per_link: cfg.friction_points_per_link as u64,
            viscous_coeff_ns_per_m2: cfg.viscous_coeff,
            coulomb_force_n: cfg.coulomb_force,
            joint_limit_rad: cfg.joint_limit,
            limit_stiffness_nm_per_rad: cfg.limit_stiffness,
            gravity_m_s2: GRAVITY_M_S2,
            coulomb_eps_speed_m_s: cfg.coulomb_eps_speed,
            coulomb_iterations: cfg.coulomb_iterations as u64,
            max_substep_s: cfg.max_substep,
            max_goal_step_rad: cfg.max_goal_step,
        }
    }

    /// Pretty JSON with a trailing newline.
    pub fn to_json_pretty(&self) -> String {
        // Plain numbers and strings: serialising cannot fail.
        let mut s = serde_json::to_string_pretty(self).expect("body file serialises");
        s.push('\n');
        s
    }

    /// Reads and checks `path`: the ring size and the body.
    pub fn read(path: &Path) -> Result<(usize, BodyConfig), BodyFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| BodyFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: BodyFile = serde_json::from_str(&text).map_err(|source| BodyFileError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        file.check(path, &text)
    }

    /// The ring size and body of this file, every value checked; `text` is
    /// the file's content, to name lines.
    fn check(&self, path: &Path, text: &str) -> Result<(usize, BodyConfig), BodyFileError> {
        let err = |key: &'static str, value: String, bound: String| BodyFileError::Value {
            path: path.to_path_buf(),
            key,
            line: line_of(text, key),
            value,
            bound,
        };
        let cells_ok = (u64::from(CELLS_MIN)..=u64::from(CELLS_MAX)).contains(&self.cells);
        if !cells_ok {
            return Err(err(
                "cells",
                self.cells.to_string(),
                format!("must be a whole number from {CELLS_MIN} to {CELLS_MAX}"),
            ));
        }
        for (key, v, b) in [
            ("mass_per_cell_kg", self.mass_per_cell_kg, MASS_BOUND),
            ("gravity_m_s2", self.gravity_m_s2, GRAVITY_BOUND),
        ] {
            if !b.contains(v) {
                return Err(err(key, v.to_string(), b.to_string()));
            }
        }
        let friction = Friction::from_name(&self.friction).ok_or_else(|| {
            err(
                "friction",
                format!("{:?}", self.friction),
                "must be \"viscous\" or \"coulomb\"".into(),
            )
        })?;
        let servo = ServoModel::from_name(&self.servo).ok_or_else(|| {
            err(
                "servo",
                format!("{:?}", self.servo),
                "must be \"stiff\" or \"torque-limited\"".into(),
            )
        })?;
        // Counts beyond any bound would wrap in a usize cast; the bounds
        // below name them.
        let count = |v: u64| usize::try_from(v).unwrap_or(usize::MAX);
        let cfg = BodyConfig {
            link_length: self.link_length_m,
            friction,
            servo,
            stiffness: self.stiffness_nm_per_rad,
            torque_limit: self.torque_limit_nm,
            servo_damping: self.servo_damping_nms_per_rad,
            friction_points_per_link: count(self.friction_points_per_link),
            viscous_coeff: self.viscous_coeff_ns_per_m2,
            coulomb_force: self.coulomb_force_n,
            coulomb_eps_speed: self.coulomb_eps_speed_m_s,
            coulomb_iterations: count(self.coulomb_iterations),
            joint_limit: self.joint_limit_rad,
            limit_stiffness: self.limit_stiffness_nm_per_rad,
            max_substep: self.max_substep_s,
            max_goal_step: self.max_goal_step_rad,
        };
        match cfg.validate() {
            Ok(()) => Ok((self.cells as usize, cfg)),
            Err(super::BodyError::InvalidConfig {
                field,
                value,
                bound,
            }) => {
                let key = KEYS.iter().find(|k| k.0 == field).map_or(field, |k| k.1);
                Err(err(key, value.to_string(), bound.to_string()))
            }
            // validate returns no other error.
            Err(e) => Err(err("body", String::new(), e.to_string())),
        }
    }
}

/// The 1-based line where `"key"` is written, 0 if it is not.
fn line_of(text: &str, key: &str) -> usize {
    let quoted = format!("\"{key}\"");
    text.lines()
        .position(|l| l.contains(&quoted))
        .map_or(0, |i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("loopy-body-{}-{name}.json", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_written_body_reads_back_as_the_same_config() {
        let cfg = BodyConfig {
            friction: Friction::Coulomb,
            servo: ServoModel::TorqueLimited,
            coulomb_eps_speed: 5e-3,
            ..BodyConfig::default()
        };
        let text = BodyFile::new(12, &cfg).to_json_pretty();
        let p = tmp("round-trip", &text);
        assert_eq!(BodyFile::read(&p).unwrap(), (12, cfg));
        // Every BodyConfig bound has its key.
        assert!(BodyConfig::BOUNDS
            .iter()
            .all(|b| KEYS.iter().any(|k| k.0 == b.field)));
        let _ = std::fs::remove_file(p);
    }

    #[test]
    fn missing_keys_take_the_defaults() {
        let p = tmp("partial", "{\"friction\": \"coulomb\"}");
        let (cells, cfg) = BodyFile::read(&p).unwrap();
        assert_eq!(cells, 36);
        assert_eq!(
            cfg,
            BodyConfig {
                friction: Friction::Coulomb,
                ..BodyConfig::default()
            }
        );
        let _ = std::fs::remove_file(p);
    }

    #[test]
    fn bad_values_name_key_line_and_bound() {
        let cases = [
            (
                "{\n  \"cells\": 2\n}",
                ":2: cells = 2: must be a whole number from 3 to 253",
            ),
            (
                "{\n\"servo\": \"soft\"}",
                ":2: servo = \"soft\": must be \"stiff\" or \"torque-limited\"",
            ),
            (
                "{\"stiffness_nm_per_rad\": -5}",
                ":1: stiffness_nm_per_rad = -5: must be a finite number > 0",
            ),
            (
                "{\"joint_limit_rad\": 3.5}",
                "joint_limit_rad = 3.5: must be > 0 and <= 3.14159",
            ),
            (
                "{\"max_substep_s\": 1e-9}",
                "max_substep_s = 0.000000001: must be >= 0.00001 and <= 1",
            ),
            (
                "{\"mass_per_cell_kg\": 0}",
                "mass_per_cell_kg = 0: must be > 0 and <= 100",
            ),
            (
                "{\"coulomb_iterations\": 0}",
                "coulomb_iterations = 0: must be >= 1 and <= 100",
            ),
            (
                "{\"friction_points_per_link\": 65}",
                "friction_points_per_link = 65: must be >= 0 and <= 64",
            ),
            (
                "{\"friction_points_per_link\": -1}",
                "invalid value: integer `-1`, expected u64 at line 1",
            ),
            ("{\"wheels\": 4}", "unknown field `wheels`"),
            (
                "{\"link_length_m\": \"long\"}",
                "invalid type: string \"long\", expected f64",
            ),
            ("{\"link_length_m\": 0.1", "EOF while parsing"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let p = tmp(&format!("bad{i}"), text);
            let msg = BodyFile::read(&p).unwrap_err().to_string();
            assert!(msg.contains(want), "{msg:?} should contain {want:?}");
            let _ = std::fs::remove_file(p);
        }
    }
}
