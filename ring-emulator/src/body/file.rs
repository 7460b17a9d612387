//! `body.json`: a [`BodyConfig`] as a file, so that other engines build
//! the same body (validation/mujoco) and `loopy replay` can take one.
//!
//! Keys, in the order written: `cells` (the ring size), then every
//! [`BodyConfig`] field under its key ([`BodyConfig::FIELDS`], declared in
//! `config.rs`), SI units in the names, e.g. `link_length_m`, `friction`
//! (`"viscous"` or `"coulomb"`), `servo` (`"stiff"` or `"torque-limited"`).
//! `mass_per_cell_kg` and `gravity_m_s2` are for engines with inertia; the
//! quasi-static body has no mass. Last, and only when the file carries one
//! (`loopy export body --world`), `world`: the world file's TOML text as it
//! was written, read as `--world` reads a file.
//!
//! Reading: the file must be one JSON object of at most
//! [`MAX_BODY_FILE_BYTES`] holding every key above and no other; each value
//! is checked against its bound ([`BodyConfig::bound`], [`CELLS`]), and each
//! error names the file, and the key with its line and bound.

use core::f64::consts::PI;
use std::io::Read;
use std::path::{Path, PathBuf};

use cell_firmware::params::{CELLS_MAX, CELLS_MIN};
use cell_firmware::Bound;
use serde::{Deserialize, Serialize};
use strum::VariantArray as _;

use super::config::body_fields;
use super::{BodyConfig, BodyError, FieldValue, Friction, ServoModel};
#[cfg(doc)]
use crate::world::MAX_WORLD_FILE_BYTES;
use crate::world::{World, WorldFileError};

/// The largest world text a body file carries, bytes (a world of a
/// thousand obstacles is about 100 KiB; a world file may be larger, up to
/// [`MAX_WORLD_FILE_BYTES`], and is then given as `--world`).
pub const MAX_CARRIED_WORLD_BYTES: u64 = 3 << 20;

/// The largest body file read, bytes: a body is a few hundred bytes, and a
/// carried world's TOML text, escaped as a JSON string, at most twice
/// [`MAX_CARRIED_WORLD_BYTES`] (TOML allows no control character but tab,
/// LF and CR). A larger file is no body file (and `/dev/zero` is refused
/// unread).
pub const MAX_BODY_FILE_BYTES: u64 = 2 * MAX_CARRIED_WORLD_BYTES + (1 << 20);

/// The bound of `cells`.
pub const CELLS: Bound<u64> = Bound::whole(CELLS_MIN as u64, CELLS_MAX as u64);

macro_rules! body_file {
    ($(
        $(#[doc = $doc:literal])*
        $field:ident: $ty:ty = $default:expr, $key:ident, $unit:literal, $bound:expr;
    )*) => {
        /// The file's content: `cells`, then every [`BodyConfig`] field
        /// under its key.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct BodyFile {
            /// The ring size.
            pub cells: u64,
            $(
                #[doc = concat!("[`BodyConfig::", stringify!($field), "`].")]
                pub $key: <$ty as FieldValue>::Json,
            )*
            /// A world file's text (`loopy export body --world`).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub world: Option<String>,
        }

        impl BodyFile {
            /// The file of a ring of `cells` cells with body `cfg`.
            pub fn new(cells: usize, cfg: &BodyConfig) -> BodyFile {
                BodyFile {
                    cells: cells as u64,
                    $( $key: FieldValue::to_json(cfg.$field), )*
                    world: None,
                }
            }

            /// The body this file names, each name checked (numbers are
            /// checked by [`BodyConfig::validate`]); else the key, its value
            /// as written and what it must be.
            fn config(&self) -> Result<BodyConfig, (&'static str, String, String)> {
                Ok(BodyConfig {
                    $(
                        $field: FieldValue::from_json(&self.$key, &$bound).map_err(|must| {
                            (stringify!($key), json(&self.$key), must)
                        })?,
                    )*
                })
            }
        }
    };
}
body_fields!(body_file);

impl Default for BodyFile {
    fn default() -> Self {
        BodyFile::new(36, &BodyConfig::default())
    }
}

/// A `body.json` that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BodyFileError {
    /// It could not be read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why it could not be read.
        #[source]
        source: std::io::Error,
    },
    /// Larger than [`MAX_BODY_FILE_BYTES`].
    #[error("{}: more than {MAX_BODY_FILE_BYTES} bytes, too large for a body file", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
    },
    /// Not JSON, not an object, a wrong type, a missing or an unknown key
    /// (serde's message names the line and column).
    #[error("{}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// Why serde_json rejected it.
        #[source]
        source: serde_json::Error,
    },
    /// JSON, but not one object.
    #[error("{}: not a JSON object; a body file is one object with every key", path.display())]
    NotAnObject {
        /// The file.
        path: PathBuf,
    },
    /// The world it carries does not parse, is out of range, does not
    /// suit the body or overlaps the ring at t = 0 (the message names
    /// `FILE[world]` and the line within the world's text).
    #[error(transparent)]
    World(Box<WorldFileError>),
    /// A value outside its bound.
    #[error("{}:{line}: {key} = {value}: must be {bound}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// Its line, 0 if not found.
        line: usize,
        /// The value as read.
        value: String,
        /// What it must be.
        bound: String,
    },
}

impl BodyFile {
    /// Pretty JSON with a trailing newline.
    pub fn to_json_pretty(&self) -> String {
        // Plain numbers and strings: serialising cannot fail.
        let mut s = serde_json::to_string_pretty(self).expect("body file serialises");
        s.push('\n');
        s
    }

    /// Reads and checks `path`: the ring size and the body (and the world
    /// it may carry, checked but left out: see [`BodyFile::read_with_world`]).
    pub fn read(path: &Path) -> Result<(usize, BodyConfig), BodyFileError> {
        let (cells, cfg, _) = BodyFile::read_with_world(path)?;
        Ok((cells, cfg))
    }

    /// Reads and checks `path`: the ring size, the body, and the world it
    /// carries if any, parsed as `--world` parses a file and checked
    /// against the body and the ring at t = 0.
    pub fn read_with_world(
        path: &Path,
    ) -> Result<(usize, BodyConfig, Option<World>), BodyFileError> {
        let text = read_bounded(path)?;
        let json = |source| BodyFileError::Json {
            path: path.to_path_buf(),
            source,
        };
        // An array would fill the fields in order; only an object names them.
        let value: serde_json::Value = serde_json::from_str(&text).map_err(json)?;
        if !value.is_object() {
            return Err(BodyFileError::NotAnObject {
                path: path.to_path_buf(),
            });
        }
        let file: BodyFile = serde_json::from_str(&text).map_err(json)?;
        let (cells, cfg) = file.check(path, &text)?;
        let world = match &file.world {
            Some(w) => Some(checked_world(&world_label(path), w, cells, &cfg)?),
            None => None,
        };
        Ok((cells, cfg, world))
    }

    /// This file with the world file `path`, whose text is `text`, checked
    /// as [`BodyFile::read_with_world`] will check it.
    pub fn with_world(
        mut self,
        path: &Path,
        text: String,
        cfg: &BodyConfig,
    ) -> Result<BodyFile, BodyFileError> {
        checked_world(path, &text, self.cells as usize, cfg)?;
        self.world = Some(text);
        Ok(self)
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
        if !CELLS.contains(self.cells) {
            return Err(err("cells", self.cells.to_string(), CELLS.to_string()));
        }
        let cfg = self
            .config()
            .map_err(|(key, value, must)| err(key, value, must))?;
        match cfg.validate() {
            Ok(()) => Ok((self.cells as usize, cfg)),
            Err(BodyError::InvalidConfig {
                field,
                value,
                bound,
            }) => {
                let key = BodyConfig::field(field).map_or(field, |f| f.key);
                Err(err(key, value.to_string(), bound.to_string()))
            }
            // validate returns no other error.
            Err(e) => Err(err("body", String::new(), e.to_string())),
        }
    }
}

/// How a world error inside body file `path` names its file.
fn world_label(path: &Path) -> PathBuf {
    PathBuf::from(format!("{}[world]", path.display()))
}

/// The world of `text` (named `path`), refused when it does not suit
/// `cfg` or overlaps the circle of `cells` cells it starts as.
fn checked_world(
    path: &Path,
    text: &str,
    cells: usize,
    cfg: &BodyConfig,
) -> Result<World, BodyFileError> {
    let world_err = |e| BodyFileError::World(Box::new(e));
    if text.len() as u64 > MAX_CARRIED_WORLD_BYTES {
        return Err(world_err(WorldFileError::Value {
            path: path.to_path_buf(),
            line: 0,
            key: "world".into(),
            problem: format!(
                "{} bytes; body.json carries at most {MAX_CARRIED_WORLD_BYTES} (give a larger world as --world)",
                text.len()
            ),
        }));
    }
    let world = World::parse(path, text).map_err(world_err)?;
    world.check_body(cfg).map_err(world_err)?;
    if let Ok(ring) = super::Body::circle(cells, cfg.clone()) {
        world.check_clear_of(ring.positions()).map_err(world_err)?;
    }
    Ok(world)
}

/// The content of `path`, refused unread past [`MAX_BODY_FILE_BYTES`].
fn read_bounded(path: &Path) -> Result<String, BodyFileError> {
    let io = |source| BodyFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = || BodyFileError::TooLarge {
        path: path.to_path_buf(),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    // The length of a regular file; a device or a pipe is bounded below.
    if file.metadata().map_err(io)?.len() > MAX_BODY_FILE_BYTES {
        return Err(too_large());
    }
    let mut text = String::new();
    file.take(MAX_BODY_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > MAX_BODY_FILE_BYTES {
        return Err(too_large());
    }
    Ok(text)
}

/// A value as JSON writes it.
fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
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

    /// The default file with `key`'s value written as `value`.
    fn with(key: &str, value: &str) -> String {
        let quoted = format!("\"{key}\":");
        let mut text = String::new();
        for line in BodyFile::default().to_json_pretty().lines() {
            if line.trim_start().starts_with(&quoted) {
                let comma = if line.ends_with(',') { "," } else { "" };
                text += &format!("  {quoted} {value}{comma}\n");
            } else {
                text += &format!("{line}\n");
            }
        }
        text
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
        // `cells`, then every field's key, in order.
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim_start().strip_prefix('"')?.split('"').next())
            .collect();
        let mut want = vec!["cells"];
        want.extend(BodyConfig::FIELDS.iter().map(|f| f.key));
        assert_eq!(keys, want);
        assert_eq!(v.as_object().unwrap().len(), want.len());
        let _ = std::fs::remove_file(p);
    }

    #[test]
    fn bad_values_name_key_line_and_bound() {
        let cases = [
            (
                with("cells", "2"),
                ":2: cells = 2: must be a whole number from 3 to 16777215",
            ),
            (
                with("servo", "\"soft\""),
                ":6: servo = \"soft\": must be \"stiff\" or \"torque-limited\"",
            ),
            (
                with("stiffness_nm_per_rad", "-5"),
                ":7: stiffness_nm_per_rad = -5: must be a finite number > 0",
            ),
            (
                with("joint_limit_rad", "3.5"),
                "joint_limit_rad = 3.5: must be a number > 0 and <= 3.14159",
            ),
            (
                with("max_substep_s", "1e-9"),
                "max_substep_s = 0.000000001: must be a number from 1e-5 to 1",
            ),
            (
                with("mass_per_cell_kg", "0"),
                "mass_per_cell_kg = 0: must be a number > 0 and <= 100",
            ),
            (
                with("gravity_m_s2", "1000"),
                "gravity_m_s2 = 1000: must be a number > 0 and <= 100",
            ),
            (
                with("coulomb_iterations", "0"),
                "coulomb_iterations = 0: must be a whole number from 1 to 100",
            ),
            (
                with("friction_points_per_link", "65"),
                "friction_points_per_link = 65: must be a whole number from 0 to 64",
            ),
            (
                with("friction_points_per_link", "-1"),
                "invalid value: integer `-1`, expected u64 at line 10",
            ),
            (
                with("link_length_m", "\"long\""),
                "invalid type: string \"long\", expected f64 at line 3",
            ),
            ("{\"link_length_m\": 0.1".into(), "EOF while parsing"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let p = tmp(&format!("bad{i}"), text);
            let e = BodyFile::read(&p).unwrap_err();
            let msg = crate::chain::Chain(&e).to_string();
            assert!(msg.contains(want), "{msg:?} should contain {want:?}");
            assert!(msg.starts_with(&p.display().to_string()), "{msg:?}");
            let _ = std::fs::remove_file(p);
        }
    }

    #[test]
    fn a_file_that_is_not_one_whole_object_is_refused() {
        let whole = BodyFile::default().to_json_pretty();
        let array = format!(
            "[{}]",
            serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&whole)
                .unwrap()
                .values()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        let without_servo: String = whole
            .lines()
            .filter(|l| !l.contains("\"servo\""))
            .map(|l| format!("{l}\n"))
            .collect();
        let unknown = whole.replacen("{\n", "{\n  \"wheels\": 4,\n", 1);
        let cases = [
            ("[]".to_string(), "not a JSON object"),
            (array, "not a JSON object"),
            ("{}".to_string(), "missing field `cells`"),
            (without_servo, "missing field `servo`"),
            (unknown, "unknown field `wheels`"),
            ("3".to_string(), "not a JSON object"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let p = tmp(&format!("partial{i}"), text);
            let e = BodyFile::read(&p).unwrap_err();
            let msg = crate::chain::Chain(&e).to_string();
            assert!(msg.contains(want), "{msg:?} should contain {want:?}");
            assert!(msg.starts_with(&p.display().to_string()), "{msg:?}");
            let _ = std::fs::remove_file(p);
        }
    }

    #[test]
    fn a_file_past_the_size_bound_is_refused_unread() {
        let big = format!("{}{}", " ".repeat(MAX_BODY_FILE_BYTES as usize), whole());
        let p = tmp("large", &big);
        let msg = BodyFile::read(&p).unwrap_err().to_string();
        assert!(
            msg.contains(&format!("more than {MAX_BODY_FILE_BYTES} bytes")),
            "{msg}"
        );
        let _ = std::fs::remove_file(p);
        // A device has no length: reading stops at the bound.
        #[cfg(unix)]
        assert!(matches!(
            BodyFile::read(Path::new("/dev/zero")),
            Err(BodyFileError::TooLarge { .. })
        ));
    }

    fn whole() -> String {
        BodyFile::default().to_json_pretty()
    }
}
