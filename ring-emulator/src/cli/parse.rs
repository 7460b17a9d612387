//! Parsers for the command line's values (numbers in their ranges,
//! `key=value`, ID lists, presets), kept apart from clap so that their error
//! messages can be tested. Every parser returns [`ArgError`].
//!
//! Number flags take [`whole`] or [`real`] with the flag's [`Range`], and
//! clap's `allow_negative_numbers`, so that `--cells -5` gets a range
//! message instead of "unexpected argument".

use std::fmt;

use cell_firmware::params::{Limit, Num, CELLS_LIMIT, CELLS_MAX};
use cell_firmware::{ParamError, Params, Preset};

use crate::jobs::experiment::morphospace::{Shard, ShardError};
use crate::jobs::experiment::Kind;
use crate::jobs::MAX_SECONDS;
use crate::sim::qemu::QemuBoard;

/// A command-line value that does not parse, and why.
#[derive(Clone, Debug, PartialEq)]
pub enum ArgError {
    /// Not `key=value`.
    NotKeyValue(String),
    /// `=value` without a name.
    NoName(String),
    /// A value that is not a number.
    NotANumber {
        /// What it was for.
        what: String,
        /// The text given.
        text: String,
    },
    /// A number that is not finite.
    NotFinite(String),
    /// A number flag outside its range.
    OutOfRange {
        /// The flag, e.g. `--cells`.
        flag: &'static str,
        /// The value as given.
        text: String,
        /// What it must be.
        range: Range,
        /// What the range means, when a parameter's bound says it.
        why: Option<&'static str>,
    },
    /// An unknown preset.
    Preset(String),
    /// An unknown experiment.
    Experiment(String),
    /// An unknown QEMU board.
    Board(String),
    /// Not a cell ID.
    NotAnId(String),
    /// An empty entry in an ID list, e.g. `,` or `1,,2`.
    EmptyId(String),
    /// An ID listed twice.
    Duplicate(u16),
    /// A cell the ring does not have.
    NoSuchCell {
        /// The flag.
        flag: &'static str,
        /// The cell.
        id: u16,
        /// Cells in the ring.
        cells: u16,
    },
    /// A `--param` the model refuses.
    Param {
        /// The parameter.
        key: String,
        /// Why.
        error: ParamError,
    },
    /// Parameters that do not validate together.
    Params(ParamError),
    /// A `--param` of `analyze` other than `v` or `s`.
    NotTransport(String),
    /// A bad `--shard`.
    Shard(ShardError),
}

impl fmt::Display for ArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ArgError::NotKeyValue(s) => write!(f, "expected key=value (e.g. beta=300), got {s:?}"),
            ArgError::NoName(s) => write!(f, "missing parameter name in {s:?}"),
            ArgError::NotANumber { what, text } => write!(f, "{what}: {text:?} is not a number"),
            ArgError::NotFinite(what) => write!(f, "{what}: the value must be finite"),
            ArgError::OutOfRange {
                flag,
                text,
                range,
                why,
            } => {
                write!(f, "{flag} must be {range}, got {}", text.trim())?;
                match why {
                    Some(why) => write!(f, " ({why})"),
                    None => Ok(()),
                }
            }
            ArgError::Preset(s) => {
                let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
                write!(
                    f,
                    "unknown preset {s:?}; choose one of: {}",
                    names.join(", ")
                )
            }
            ArgError::Experiment(s) => {
                let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
                write!(
                    f,
                    "unknown experiment {s:?}; choose one of: {}",
                    names.join(", ")
                )
            }
            ArgError::Board(s) => {
                let names: Vec<&str> = QemuBoard::ALL.iter().map(|b| b.machine()).collect();
                write!(
                    f,
                    "unknown QEMU board {s:?}; choose one of: {}",
                    names.join(", ")
                )
            }
            ArgError::NotAnId(s) => write!(
                f,
                "{s:?} is not a cell ID (a whole number from 0 to {})",
                CELLS_MAX - 1
            ),
            ArgError::EmptyId(s) => write!(
                f,
                "{s:?} has an empty entry; list cell IDs like 0,5,9, or give \"\" for none"
            ),
            ArgError::Duplicate(id) => write!(f, "cell ID {id} is listed twice"),
            ArgError::NoSuchCell { flag, id, cells } => write!(
                f,
                "{flag}: cell {id} does not exist in a ring of {cells} cells (IDs run 0..{})",
                cells.saturating_sub(1)
            ),
            ArgError::Param { key, error } => write!(f, "--param {key}: {error}"),
            ArgError::Params(e) => write!(f, "parameters: {e}"),
            ArgError::NotTransport(k) => write!(
                f,
                "--param {k}: analyze takes only v=VALUE and s=VALUE (what the motion's chemistry used)"
            ),
            ArgError::Shard(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ArgError {}

/// The values a number flag takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// A whole number from `min` to `max`.
    Whole {
        /// Smallest.
        min: i128,
        /// Largest.
        max: i128,
    },
    /// A finite number from `min` (excluded when `min_open`) to `max`
    /// (`f64::INFINITY`: no upper bound).
    Real {
        /// Smallest.
        min: f64,
        /// Whether `min` itself is excluded.
        min_open: bool,
        /// Largest.
        max: f64,
    },
}

impl Range {
    /// `min..=max`.
    pub const fn closed(min: f64, max: f64) -> Range {
        Range::Real {
            min,
            min_open: false,
            max,
        }
    }

    /// `0 < value <= max`.
    pub const fn positive_to(max: f64) -> Range {
        Range::Real {
            min: 0.0,
            min_open: true,
            max,
        }
    }

    /// A probability.
    pub const PROBABILITY: Range = Range::closed(0.0, 1.0);

    /// A seed: any `u64`.
    pub const SEED: Range = Range::Whole {
        min: 0,
        max: u64::MAX as i128,
    };

    /// Any finite number.
    pub const FINITE: Range = Range::closed(f64::NEG_INFINITY, f64::INFINITY);

    /// Whether `x` is in the range.
    pub fn contains(&self, x: f64) -> bool {
        match *self {
            Range::Whole { min, max } => x.fract() == 0.0 && x >= min as f64 && x <= max as f64,
            Range::Real { min, min_open, max } => {
                x.is_finite() && (if min_open { x > min } else { x >= min }) && x <= max
            }
        }
    }
}

impl fmt::Display for Range {
    /// The same phrases as `cell_firmware::params::Bound`, so that a flag
    /// and a parameter with one bound read alike.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Range::Whole { min, max } => write!(f, "a whole number from {min} to {max}"),
            Range::Real { min, min_open, max } => {
                match (min_open, max.is_finite(), min.is_finite()) {
                    (_, false, false) => write!(f, "a finite number"),
                    (false, true, _) => write!(f, "a number from {} to {}", Num(min), Num(max)),
                    (true, true, _) => write!(f, "a number > {} and <= {}", Num(min), Num(max)),
                    (false, false, true) => write!(f, "a finite number >= {}", Num(min)),
                    (true, false, true) => write!(f, "a finite number > {}", Num(min)),
                }
            }
        }
    }
}

/// `text` out of `range` for `flag`.
fn out_of_range(flag: &'static str, text: &str, range: Range) -> ArgError {
    ArgError::OutOfRange {
        flag,
        text: text.to_string(),
        range,
        why: None,
    }
}

/// Parses a whole number of `range` (a [`Range::Whole`]) for `flag`.
pub fn parse_whole<T: TryFrom<i128>>(
    flag: &'static str,
    range: Range,
    text: &str,
) -> Result<T, ArgError> {
    let t = text.trim();
    let Ok(n) = t.parse::<i128>() else {
        // 2.5 or 1e3 is a number, just not a whole one in range.
        let x: f64 = number(flag, text)?;
        if range.contains(x) {
            return T::try_from(x as i128).map_err(|_| out_of_range(flag, text, range));
        }
        return Err(out_of_range(flag, text, range));
    };
    let inside = match range {
        Range::Whole { min, max } => (min..=max).contains(&n),
        Range::Real { .. } => range.contains(n as f64),
    };
    if !inside {
        return Err(out_of_range(flag, text, range));
    }
    T::try_from(n).map_err(|_| out_of_range(flag, text, range))
}

/// Parses a number of `range` for `flag`.
pub fn parse_real(flag: &'static str, range: Range, text: &str) -> Result<f64, ArgError> {
    let x: f64 = number(flag, text)?;
    if range.contains(x) {
        Ok(x)
    } else {
        Err(out_of_range(flag, text, range))
    }
}

/// A clap value parser for a whole number of `range`:
/// `value_parser = whole::<u64>("--seed", Range::Whole { .. })`.
pub fn whole<T: TryFrom<i128>>(
    flag: &'static str,
    range: Range,
) -> impl Fn(&str) -> Result<T, ArgError> + Clone + Send + Sync + 'static {
    move |s| parse_whole(flag, range, s)
}

/// A clap value parser for a number of `range`.
pub fn real(
    flag: &'static str,
    range: Range,
) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync + 'static {
    move |s| parse_real(flag, range, s)
}

/// The same for an `f32` flag (checked as `f64`, then rounded).
pub fn real32(
    flag: &'static str,
    range: Range,
) -> impl Fn(&str) -> Result<f32, ArgError> + Clone + Send + Sync + 'static {
    move |s| parse_real(flag, range, s).map(|x| x as f32)
}

/// The range of a whole-number parameter's bound, with its reason.
fn param_range(limit: &Limit) -> Range {
    let b = limit.bound;
    if b.whole {
        Range::Whole {
            min: b.min as i128,
            max: b.max as i128,
        }
    } else {
        Range::Real {
            min: f64::from(b.min),
            min_open: b.min_open,
            max: f64::from(b.max),
        }
    }
}

/// Parses `--cells` with the bound of `--param cells=` (one statement of
/// it, `cell_firmware::params::CELLS_LIMIT`).
pub fn parse_cells(s: &str) -> Result<u16, ArgError> {
    let limit = &CELLS_LIMIT;
    parse_whole("--cells", param_range(limit), s).map_err(|e| match e {
        ArgError::OutOfRange {
            flag, text, range, ..
        } => ArgError::OutOfRange {
            flag,
            text,
            range,
            why: Some(limit.why()),
        },
        e => e,
    })
}

/// One `--param key=value` override.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamOverride {
    /// The parameter's paper name, e.g. `gamma_act`.
    pub key: String,
    /// Its new value.
    pub value: f32,
}

/// Parses a finite number for `what`.
fn number<T: std::str::FromStr>(what: &str, text: &str) -> Result<T, ArgError> {
    text.trim().parse().map_err(|_| ArgError::NotANumber {
        what: what.to_string(),
        text: text.to_string(),
    })
}

/// Parses `key=value`, e.g. `beta=300`.
pub fn parse_param(s: &str) -> Result<ParamOverride, ArgError> {
    let (key, value) = s
        .split_once('=')
        .ok_or_else(|| ArgError::NotKeyValue(s.to_string()))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(ArgError::NoName(s.to_string()));
    }
    let value: f32 = number(key, value)?;
    if !value.is_finite() {
        return Err(ArgError::NotFinite(key.to_string()));
    }
    Ok(ParamOverride {
        key: key.to_string(),
        value,
    })
}

/// Parses a preset name (see `loopy presets`).
pub fn parse_preset(s: &str) -> Result<Preset, ArgError> {
    s.parse().map_err(|_| ArgError::Preset(s.to_string()))
}

/// Parses an experiment name.
pub fn parse_kind(s: &str) -> Result<Kind, ArgError> {
    Kind::from_name(s).ok_or_else(|| ArgError::Experiment(s.to_string()))
}

/// Parses a QEMU machine name.
pub fn parse_board(s: &str) -> Result<QemuBoard, ArgError> {
    QemuBoard::from_machine(s).ok_or_else(|| ArgError::Board(s.to_string()))
}

/// Parses `--shard K/N`.
pub fn parse_shard(s: &str) -> Result<Shard, ArgError> {
    Shard::parse(s).map_err(ArgError::Shard)
}

/// The parameters of a command: `preset` for `cells` cells, prepared for
/// the experiment `kind` if one is given, then the `--param` overrides, then
/// validated.
pub fn build_params(
    preset: Preset,
    cells: u16,
    kind: Option<Kind>,
    overrides: &[ParamOverride],
) -> Result<Params, ArgError> {
    let mut p = preset.params(cells);
    if let Some(k) = kind {
        k.prepare(&mut p);
    }
    for o in overrides {
        p.set(&o.key, o.value).map_err(|error| ArgError::Param {
            key: o.key.clone(),
            error,
        })?;
    }
    p.validate().map_err(ArgError::Params)?;
    Ok(p)
}

/// Parses a comma-separated list of cell IDs, e.g. `0,12,24`. An empty
/// string means none. An empty entry (`,`, `1,,2`, `3,`), an ID no ring has
/// (253 or more) and a duplicate are errors, since they hide a typing
/// mistake.
pub fn parse_ids(s: &str) -> Result<Vec<u16>, ArgError> {
    let mut ids = Vec::new();
    if s.trim().is_empty() {
        return Ok(ids);
    }
    for part in s.split(',').map(str::trim) {
        if part.is_empty() {
            return Err(ArgError::EmptyId(s.to_string()));
        }
        let id: u16 = part
            .parse()
            .ok()
            .filter(|&id| id < CELLS_MAX)
            .ok_or_else(|| ArgError::NotAnId(part.to_string()))?;
        if ids.contains(&id) {
            return Err(ArgError::Duplicate(id));
        }
        ids.push(id);
    }
    Ok(ids)
}

/// Checks that every ID names a cell of a ring of `cells`.
pub fn check_ids(flag: &'static str, ids: &[u16], cells: u16) -> Result<(), ArgError> {
    match ids.iter().find(|&&id| id >= cells) {
        Some(&id) => Err(ArgError::NoSuchCell { flag, id, cells }),
        None => Ok(()),
    }
}

/// Parses a probability in 0..=1 for `flag`.
pub fn rate(flag: &'static str) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync {
    real(flag, Range::PROBABILITY)
}

/// Parses a number of seconds for `flag`, > 0 and at most
/// [`MAX_SECONDS`].
pub fn seconds(
    flag: &'static str,
) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync + 'static {
    real(flag, Range::positive_to(MAX_SECONDS))
}

/// Parses a number of seconds for `flag` from 0 to [`MAX_SECONDS`].
pub fn duration(
    flag: &'static str,
) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync + 'static {
    real(flag, Range::closed(0.0, MAX_SECONDS))
}

/// A comma-separated list of cell IDs as one clap value.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct IdList(pub Vec<u16>);

/// Parses an [`IdList`].
pub fn parse_id_list(s: &str) -> Result<IdList, ArgError> {
    parse_ids(s).map(IdList)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_and_explain_errors() {
        assert_eq!(
            parse_param("beta=300").unwrap(),
            ParamOverride {
                key: "beta".into(),
                value: 300.0
            }
        );
        assert_eq!(parse_param(" v = -2 ").unwrap().value, -2.0);
        let msg = |s: &str| parse_param(s).unwrap_err().to_string();
        assert!(msg("beta").contains("key=value"));
        assert!(msg("=3").contains("missing parameter name"));
        assert!(msg("beta=x").contains("not a number"));
        assert!(msg("beta=inf").contains("finite"));
    }

    #[test]
    fn id_lists_parse_and_reject_mistakes() {
        assert_eq!(parse_ids("0,12, 24").unwrap(), vec![0, 12, 24]);
        assert_eq!(parse_ids("").unwrap(), Vec::<u16>::new());
        assert_eq!(parse_ids(" ").unwrap(), Vec::<u16>::new());
        assert!(parse_ids("1,x").unwrap_err().to_string().contains("\"x\""));
        assert!(parse_ids("3,3").unwrap_err().to_string().contains("twice"));
        for bad in [",", "1,,2", "3,", ",4"] {
            let msg = parse_ids(bad).unwrap_err().to_string();
            assert!(msg.contains("empty entry"), "{bad}: {msg}");
        }
        for bad in ["-1", "253", "70000"] {
            let msg = parse_ids(bad).unwrap_err().to_string();
            assert!(msg.contains("from 0 to 252"), "{bad}: {msg}");
        }
        assert!(check_ids("--fail", &[1, 36], 36)
            .unwrap_err()
            .to_string()
            .contains("IDs run 0..35"));
        assert!(check_ids("--fail", &[0, 35], 36).is_ok());
    }

    #[test]
    fn numbers_are_range_checked_with_the_flag_named() {
        let rate = rate("--drop-rate");
        assert_eq!(rate("1e-4").unwrap(), 1e-4);
        let msg = rate("2").unwrap_err().to_string();
        assert_eq!(msg, "--drop-rate must be a number from 0 to 1, got 2");
        assert!(rate("-0.1").is_err());
        let secs = seconds("--seconds");
        assert_eq!(secs("90").unwrap(), 90.0);
        assert!(secs("0").unwrap_err().to_string().contains("> 0"));
        assert_eq!(
            secs("1e12").unwrap_err().to_string(),
            "--seconds must be a number > 0 and <= 100000, got 1e12"
        );
        assert!(duration("--ramp")("0").is_ok());
        assert!(secs("nan").unwrap_err().to_string().contains("got nan"));
        assert!(secs("x").unwrap_err().to_string().contains("not a number"));
        let seed = whole::<u64>(
            "--seed",
            Range::Whole {
                min: 0,
                max: u64::MAX.into(),
            },
        );
        assert_eq!(seed("18446744073709551615").unwrap(), u64::MAX);
        assert_eq!(
            seed("-5").unwrap_err().to_string(),
            "--seed must be a whole number from 0 to 18446744073709551615, got -5"
        );
        assert!(seed("2.5").unwrap_err().to_string().contains("got 2.5"));
        assert_eq!(seed("1e3").unwrap(), 1000);
        let wide = Range::positive_to(1e5);
        assert_eq!(
            parse_real("--seconds", wide, "1e12")
                .unwrap_err()
                .to_string(),
            "--seconds must be a number > 0 and <= 100000, got 1e12"
        );
    }

    #[test]
    fn cells_and_param_cells_state_one_bound() {
        let flag = parse_cells("-5").unwrap_err().to_string();
        assert!(
            flag.starts_with("--cells must be a whole number from 3 to 253, got -5 ("),
            "{flag}"
        );
        assert_eq!(parse_cells("253").unwrap(), 253);
        assert!(parse_cells("254").is_err());
        let p = build_params(
            Preset::Calibrated,
            36,
            None,
            &[parse_param("cells=2").unwrap()],
        )
        .unwrap_err()
        .to_string();
        // The same bound and reason after the flag's name.
        let tail = |m: &str| {
            m.split_once(" must be ")
                .map(|(_, t)| t.replace("got 2", "got -5"))
        };
        assert_eq!(tail(&p), tail(&flag), "{p} / {flag}");
    }

    #[test]
    fn names_are_looked_up() {
        assert!(parse_preset("nope")
            .unwrap_err()
            .to_string()
            .contains("calibrated"));
        assert!(parse_kind("wave-speed").is_ok());
        assert_eq!(parse_board("netduinoplus2"), Ok(QemuBoard::Netduinoplus2));
        assert!(parse_board("x")
            .unwrap_err()
            .to_string()
            .contains("mps2-an386"));
        assert!(parse_shard("4/4").is_err());
    }
}
