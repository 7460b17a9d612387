//! Parsers for the values of flags and schedules (numbers in their ranges,
//! `key=value`, ID lists, presets), kept apart from clap so that their error
//! messages can be tested, and below both `cli` and `hardware` (a robot
//! schedule takes the same `key=value` and ID lists). Every parser returns
//! [`ArgError`].
//!
//! Number flags take [`whole`] or [`real`] with the flag's `Bound`, and
//! clap's `allow_negative_numbers`, so that `--cells -5` gets a range
//! message instead of "unexpected argument".

use std::fmt;

use cell_firmware::params::{CELLS_LIMIT, CELLS_MAX, CELLS_MIN, DYNAMIXEL_IDS};
use cell_firmware::Bound;
use cell_firmware::{ParamError, Params, Preset};

use crate::jobs::experiment::morphospace::{Shard, ShardError};
use crate::jobs::experiment::Kind;
use crate::jobs::MAX_SECONDS;
use crate::sim::bus::{CELLS_PER_BUS, HARDWARE_CELLS_MAX, MAX_HARDWARE_BUSES};
use crate::sim::qemu::QemuBoard;

/// A command-line value that does not parse, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ArgError {
    /// Not `key=value`.
    #[error("expected key=value (e.g. beta=300), got {0:?}")]
    NotKeyValue(String),
    /// `=value` without a name.
    #[error("missing parameter name in {0:?}")]
    NoName(String),
    /// A value that is not a number.
    #[error("{what}: {text:?} is not a number")]
    NotANumber {
        /// What it was for.
        what: String,
        /// The text given.
        text: String,
    },
    /// A number that is not finite.
    #[error("{0}: the value must be finite")]
    NotFinite(String),
    /// A number flag outside its range.
    #[error(
        "{flag} must be {range}, got {}{}",
        text.trim(),
        why.map_or(String::new(), |why| format!(" ({why})"))
    )]
    OutOfRange {
        /// The flag, e.g. `--cells`.
        flag: &'static str,
        /// The value as given.
        text: String,
        /// What it must be.
        range: FlagBound,
        /// What the range means, when a parameter's bound says it.
        why: Option<&'static str>,
    },
    /// An unknown preset.
    #[error("unknown preset {0:?}; choose one of: {names}", names = names(Preset::ALL, Preset::name))]
    Preset(String),
    /// An unknown experiment.
    #[error("unknown experiment {0:?}; choose one of: {names}", names = names(<Kind as strum::VariantArray>::VARIANTS, Kind::name))]
    Experiment(String),
    /// An unknown QEMU board.
    #[error("unknown QEMU board {0:?}; choose one of: {names}", names = names(<QemuBoard as strum::VariantArray>::VARIANTS, QemuBoard::machine))]
    Board(String),
    /// Not a cell ID.
    #[error("{0:?} is not a cell ID (a whole number from 0 to {max})", max = CELLS_MAX - 1)]
    NotAnId(String),
    /// Not a servo of a hardware ring.
    #[error("{0} is not a servo of a hardware ring (a whole number from 0 to {max}: {buses} buses of {DYNAMIXEL_IDS})", max = HARDWARE_CELLS_MAX - 1, buses = MAX_HARDWARE_BUSES)]
    NotAServo(u32),
    /// An empty entry in an ID list, e.g. `,` or `1,,2`.
    #[error("{0:?} has an empty entry; list cell IDs like 0,5,9, or give \"\" for none")]
    EmptyId(String),
    /// An ID listed twice.
    #[error("cell ID {0} is listed twice")]
    Duplicate(u32),
    /// A cell the ring does not have.
    #[error(
        "{flag}: cell {id} does not exist in a ring of {cells} cells (IDs run 0..{})",
        cells.saturating_sub(1)
    )]
    NoSuchCell {
        /// The flag.
        flag: &'static str,
        /// The cell.
        id: u32,
        /// Cells in the ring.
        cells: u32,
    },
    /// A `--param` the model refuses.
    #[error("--param {key}")]
    Param {
        /// The parameter.
        key: String,
        /// Why.
        #[source]
        error: ParamError,
    },
    /// Parameters that do not validate together.
    #[error("parameters")]
    Params(#[source] ParamError),
    /// A `--param` of `analyze` other than `v` or `s`.
    #[error(
        "--param {0}: analyze takes only v=VALUE and s=VALUE (what the motion's chemistry used)"
    )]
    NotTransport(String),
    /// A bad `--shard`.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// A flag that an input file makes one too many.
    #[error("{flag}: {why}")]
    Conflict {
        /// The flag.
        flag: &'static str,
        /// Which input gives it already.
        why: &'static str,
    },
}

impl ArgError {
    /// An out-of-range error with the reason of its bound (`why`); any
    /// other error as it is.
    pub(crate) fn because(self, why: &'static str) -> ArgError {
        match self {
            ArgError::OutOfRange {
                flag, text, range, ..
            } => ArgError::OutOfRange {
                flag,
                text,
                range,
                why: Some(why),
            },
            e => e,
        }
    }
}

/// The names of `all`, joined with ", ".
fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> String {
    all.iter().map(|&x| name(x)).collect::<Vec<_>>().join(", ")
}

/// The bound of a number flag: a whole number or a real one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlagBound {
    /// A whole-number flag (`--cells`, `--seed`, `--baud`).
    Whole(Bound<i128>),
    /// A real-number flag.
    Real(Bound<f64>),
}

impl fmt::Display for FlagBound {
    /// The bound's own phrase, so that a flag and a parameter with one bound
    /// read alike.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FlagBound::Whole(b) => b.fmt(f),
            FlagBound::Real(b) => b.fmt(f),
        }
    }
}

/// A probability.
pub(crate) const PROBABILITY: Bound<f64> = Bound::closed(0.0, 1.0);

/// A seed: any `u64`.
pub const SEED: Bound<i128> = Bound::whole(0, u64::MAX as i128);

/// `text` out of `range` for `flag`.
fn out_of_range(flag: &'static str, text: &str, range: FlagBound) -> ArgError {
    ArgError::OutOfRange {
        flag,
        text: text.to_string(),
        range,
        why: None,
    }
}

/// Parses a whole number of `bound` for `flag`.
pub(crate) fn parse_whole<T: TryFrom<i128>>(
    flag: &'static str,
    bound: Bound<i128>,
    text: &str,
) -> Result<T, ArgError> {
    let bad = || out_of_range(flag, text, FlagBound::Whole(bound));
    let n = match text.trim().parse::<i128>() {
        Ok(n) => n,
        Err(_) => {
            // 2.5 or 1e3 is a number, just not a whole one in range.
            let x: f64 = number(flag, text)?;
            if !(x.is_finite() && x.fract() == 0.0) {
                return Err(bad());
            }
            x as i128
        }
    };
    if !bound.contains(n) {
        return Err(bad());
    }
    T::try_from(n).map_err(|_| bad())
}

/// Parses a number of `bound` for `flag`.
pub(crate) fn parse_real(
    flag: &'static str,
    bound: Bound<f64>,
    text: &str,
) -> Result<f64, ArgError> {
    let x: f64 = number(flag, text)?;
    if bound.contains(x) {
        Ok(x)
    } else {
        Err(out_of_range(flag, text, FlagBound::Real(bound)))
    }
}

/// A clap value parser for a whole number of `bound`:
/// `value_parser = whole::<u64>("--seed", SEED)`.
pub fn whole<T: TryFrom<i128>>(
    flag: &'static str,
    bound: Bound<i128>,
) -> impl Fn(&str) -> Result<T, ArgError> + Clone + Send + Sync + 'static {
    move |s| parse_whole(flag, bound, s)
}

/// A clap value parser for a number of `bound`.
pub fn real(
    flag: &'static str,
    bound: Bound<f64>,
) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync + 'static {
    move |s| parse_real(flag, bound, s)
}

/// The same for an `f32` flag (checked as `f64`, then rounded).
pub(crate) fn real32(
    flag: &'static str,
    bound: Bound<f64>,
) -> impl Fn(&str) -> Result<f32, ArgError> + Clone + Send + Sync + 'static {
    move |s| parse_real(flag, bound, s).map(|x| x as f32)
}

/// Parses `--cells` with the bound of `--param cells=` (one statement of
/// it, `cell_firmware::params::CELLS_LIMIT`).
pub(crate) fn parse_cells(s: &str) -> Result<u32, ArgError> {
    let limit = &CELLS_LIMIT;
    let b = limit.bound;
    let bound = Bound::whole(b.min as i128, b.max as i128);
    parse_whole("--cells", bound, s).map_err(|e| e.because(limit.why()))
}

/// Parses the `--cells` of a command that drives servos (`serve-bus`):
/// 3 to [`HARDWARE_CELLS_MAX`]; above [`DYNAMIXEL_IDS`] only over several
/// buses (`--cells-per-bus`, checked with it).
pub(crate) fn parse_bus_cells(s: &str) -> Result<u16, ArgError> {
    let bound = Bound::whole(i128::from(CELLS_MIN), i128::from(HARDWARE_CELLS_MAX));
    parse_whole("--cells", bound, s).map_err(|e| {
        e.because("at most 16 Dynamixel buses of IDs 0..=252; above 253 give --cells-per-bus")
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
pub(crate) fn parse_param(s: &str) -> Result<ParamOverride, ArgError> {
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
pub(crate) fn parse_preset(s: &str) -> Result<Preset, ArgError> {
    s.parse().map_err(|_| ArgError::Preset(s.to_string()))
}

/// Parses an experiment name.
pub(crate) fn parse_kind(s: &str) -> Result<Kind, ArgError> {
    s.parse().map_err(|_| ArgError::Experiment(s.to_string()))
}

/// Parses a QEMU machine name.
pub(crate) fn parse_board(s: &str) -> Result<QemuBoard, ArgError> {
    s.parse().map_err(|_| ArgError::Board(s.to_string()))
}

/// Parses `--shard K/N`.
pub(crate) fn parse_shard(s: &str) -> Result<Shard, ArgError> {
    Shard::parse(s).map_err(ArgError::Shard)
}

/// The parameters of a command: `preset` for `cells` cells, prepared for
/// the experiment `kind` if one is given, then the `--param` overrides, then
/// validated.
pub(crate) fn build_params(
    preset: Preset,
    cells: u32,
    overrides: &[ParamOverride],
) -> Result<Params, ArgError> {
    apply_overrides(preset.params(cells), overrides)
}

/// `p` with `overrides` applied in order, then validated.
pub(crate) fn apply_overrides(
    mut p: Params,
    overrides: &[ParamOverride],
) -> Result<Params, ArgError> {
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
/// ([`CELLS_MAX`] or more) and a duplicate are errors, since they hide a typing
/// mistake.
pub(crate) fn parse_ids(s: &str) -> Result<Vec<u32>, ArgError> {
    let mut ids = Vec::new();
    // A list may name a third of a ring of a million cells.
    let mut seen = std::collections::HashSet::new();
    if s.trim().is_empty() {
        return Ok(ids);
    }
    for part in s.split(',').map(str::trim) {
        if part.is_empty() {
            return Err(ArgError::EmptyId(s.to_string()));
        }
        let id: u32 = part
            .parse()
            .ok()
            .filter(|&id| id < CELLS_MAX)
            .ok_or_else(|| ArgError::NotAnId(part.to_string()))?;
        if !seen.insert(id) {
            return Err(ArgError::Duplicate(id));
        }
        ids.push(id);
    }
    Ok(ids)
}

/// Parses `--cells-per-bus`, naming the Dynamixel bound.
pub(crate) fn parse_cells_per_bus(s: &str) -> Result<u16, ArgError> {
    parse_whole("--cells-per-bus", CELLS_PER_BUS, s)
        .map_err(|e| e.because("a Dynamixel bus has the servo IDs 0..252"))
}

/// Parses a list of the servos of a hardware ring (their cell indices, the
/// IDs on one bus), as [`parse_ids`] but each below [`HARDWARE_CELLS_MAX`].
pub(crate) fn parse_bus_ids(s: &str) -> Result<Vec<u16>, ArgError> {
    parse_ids(s)?
        .into_iter()
        .map(|id| {
            u16::try_from(id)
                .ok()
                .filter(|&i| u32::from(i) < HARDWARE_CELLS_MAX)
                .ok_or(ArgError::NotAServo(id))
        })
        .collect()
}

/// Checks that every ID names a cell of a ring of `cells`.
pub(crate) fn check_ids(flag: &'static str, ids: &[u32], cells: u32) -> Result<(), ArgError> {
    match ids.iter().find(|&&id| id >= cells) {
        Some(&id) => Err(ArgError::NoSuchCell { flag, id, cells }),
        None => Ok(()),
    }
}

/// Parses a probability in 0..=1 for `flag`.
pub fn rate(flag: &'static str) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync {
    real(flag, PROBABILITY)
}

/// Parses a number of seconds for `flag`, > 0 and at most
/// [`MAX_SECONDS`].
pub fn seconds(
    flag: &'static str,
) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync + 'static {
    real(flag, Bound::<f64>::positive_to(MAX_SECONDS))
}

/// Parses a number of seconds for `flag` from 0 to [`MAX_SECONDS`].
pub fn duration(
    flag: &'static str,
) -> impl Fn(&str) -> Result<f64, ArgError> + Clone + Send + Sync + 'static {
    real(flag, Bound::closed(0.0, MAX_SECONDS))
}

/// A comma-separated list of cell IDs as one clap value.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct IdList(pub Vec<u32>);

/// Parses an [`IdList`].
pub(crate) fn parse_id_list(s: &str) -> Result<IdList, ArgError> {
    parse_ids(s).map(IdList)
}

/// A comma-separated list of servo IDs on one Dynamixel bus.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct BusIdList(pub Vec<u16>);

/// Parses a [`BusIdList`].
pub(crate) fn parse_bus_id_list(s: &str) -> Result<BusIdList, ArgError> {
    parse_bus_ids(s).map(BusIdList)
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
        assert_eq!(parse_ids("").unwrap(), Vec::<u32>::new());
        assert_eq!(parse_ids(" ").unwrap(), Vec::<u32>::new());
        assert!(parse_ids("1,x").unwrap_err().to_string().contains("\"x\""));
        assert!(parse_ids("3,3").unwrap_err().to_string().contains("twice"));
        for bad in [",", "1,,2", "3,", ",4"] {
            let msg = parse_ids(bad).unwrap_err().to_string();
            assert!(msg.contains("empty entry"), "{bad}: {msg}");
        }
        for bad in ["-1", "16777215", "1e20"] {
            let msg = parse_ids(bad).unwrap_err().to_string();
            assert!(msg.contains("from 0 to 16777214"), "{bad}: {msg}");
        }
        assert!(check_ids("--fail", &[253], 253).is_err());
        assert!(check_ids("--fail", &[70_000], 100_000).is_ok());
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
        let seed = whole::<u64>("--seed", Bound::whole(0, u64::MAX.into()));
        assert_eq!(seed("18446744073709551615").unwrap(), u64::MAX);
        assert_eq!(
            seed("-5").unwrap_err().to_string(),
            "--seed must be a whole number from 0 to 18446744073709551615, got -5"
        );
        assert!(seed("2.5").unwrap_err().to_string().contains("got 2.5"));
        assert_eq!(seed("1e3").unwrap(), 1000);
        let wide = Bound::<f64>::positive_to(1e5);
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
            flag.starts_with("--cells must be a whole number from 3 to 16777215, got -5 ("),
            "{flag}"
        );
        assert_eq!(parse_cells("1000000").unwrap(), 1_000_000);
        assert_eq!(parse_cells("16777215").unwrap(), 16_777_215);
        assert!(parse_cells("16777216").is_err());
        assert!(parse_bus_cells("4048").is_ok());
        let bus = parse_bus_cells("4049").unwrap_err().to_string();
        assert!(
            bus.contains("from 3 to 4048") && bus.contains("--cells-per-bus"),
            "{bus}"
        );
        let p =
            build_params(Preset::Calibrated, 36, &[parse_param("cells=2").unwrap()]).unwrap_err();
        let p = crate::chain::Chain(&p).to_string();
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
