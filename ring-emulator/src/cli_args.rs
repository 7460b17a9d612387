//! Parsers for the command line's compound values (`key=value`, ID lists,
//! rates), kept apart from clap so that their error messages can be tested.

use std::fmt;

use cell_firmware::{Params, Preset};

use crate::experiment::Kind;

/// A command-line value that does not parse, with the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ArgError(pub String);

impl fmt::Display for ArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ArgError {}

/// One `--param key=value` override.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamOverride {
    /// The parameter's paper name, e.g. `gamma_act`.
    pub key: String,
    /// Its new value.
    pub value: f32,
}

/// Parses `key=value`, e.g. `beta=300`.
pub fn parse_param(s: &str) -> Result<ParamOverride, ArgError> {
    let Some((key, value)) = s.split_once('=') else {
        return Err(ArgError(format!(
            "expected key=value (e.g. beta=300), got {s:?}"
        )));
    };
    let key = key.trim();
    if key.is_empty() {
        return Err(ArgError(format!("missing parameter name in {s:?}")));
    }
    let value: f32 = value
        .trim()
        .parse()
        .map_err(|_| ArgError(format!("{key}: {value:?} is not a number")))?;
    if !value.is_finite() {
        return Err(ArgError(format!("{key}: the value must be finite")));
    }
    Ok(ParamOverride {
        key: key.to_string(),
        value,
    })
}

/// Parses a preset name (see `loopy presets`).
pub fn parse_preset(s: &str) -> Result<Preset, String> {
    Preset::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
        format!("unknown preset {s:?}; choose one of: {}", names.join(", "))
    })
}

/// The parameters of a command: `preset` for `cells` cells, prepared for
/// the experiment `kind` if one is given, then the `--param` overrides, then
/// validated.
pub fn build_params(
    preset: Preset,
    cells: u16,
    kind: Option<Kind>,
    overrides: &[ParamOverride],
) -> Result<Params, String> {
    let mut p = preset.params(cells);
    if let Some(k) = kind {
        k.prepare(&mut p);
    }
    for o in overrides {
        p.set(&o.key, o.value)
            .map_err(|e| format!("--param {}: {e}", o.key))?;
    }
    p.validate().map_err(|e| format!("parameters: {e}"))?;
    Ok(p)
}

/// Parses a comma-separated list of cell IDs, e.g. `0,12,24`. Empty means
/// none. Duplicates are an error, since they hide a typing mistake.
pub fn parse_ids(s: &str) -> Result<Vec<u16>, ArgError> {
    let mut ids = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let id: u16 = part
            .parse()
            .map_err(|_| ArgError(format!("{part:?} is not a cell ID (0..65535)")))?;
        if ids.contains(&id) {
            return Err(ArgError(format!("cell ID {id} is listed twice")));
        }
        ids.push(id);
    }
    Ok(ids)
}

/// Checks that every ID names a cell of a ring of `cells`.
pub fn check_ids(flag: &str, ids: &[u16], cells: u16) -> Result<(), ArgError> {
    match ids.iter().find(|&&id| id >= cells) {
        Some(id) => Err(ArgError(format!(
            "{flag}: cell {id} does not exist in a ring of {cells} cells (IDs run 0..{})",
            cells.saturating_sub(1)
        ))),
        None => Ok(()),
    }
}

/// Parses a probability in 0..=1.
pub fn parse_rate(s: &str) -> Result<f64, ArgError> {
    let rate: f64 = s
        .trim()
        .parse()
        .map_err(|_| ArgError(format!("{s:?} is not a number")))?;
    if (0.0..=1.0).contains(&rate) {
        Ok(rate)
    } else {
        Err(ArgError(format!(
            "a rate is a probability in 0..=1, got {rate}"
        )))
    }
}

/// Parses a positive, finite number of seconds.
pub fn parse_seconds(s: &str) -> Result<f64, ArgError> {
    let t: f64 = s
        .trim()
        .parse()
        .map_err(|_| ArgError(format!("{s:?} is not a number of seconds")))?;
    if t.is_finite() && t > 0.0 {
        Ok(t)
    } else {
        Err(ArgError(format!(
            "the time must be a positive number of seconds, got {t}"
        )))
    }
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
        assert!(parse_param("beta").unwrap_err().0.contains("key=value"));
        assert!(parse_param("=3")
            .unwrap_err()
            .0
            .contains("missing parameter name"));
        assert!(parse_param("beta=x")
            .unwrap_err()
            .0
            .contains("not a number"));
        assert!(parse_param("beta=inf").unwrap_err().0.contains("finite"));
    }

    #[test]
    fn id_lists_parse_and_reject_mistakes() {
        assert_eq!(parse_ids("0,12, 24").unwrap(), vec![0, 12, 24]);
        assert_eq!(parse_ids("").unwrap(), Vec::<u16>::new());
        assert!(parse_ids("1,x").unwrap_err().0.contains("\"x\""));
        assert!(parse_ids("3,3").unwrap_err().0.contains("twice"));
        assert!(check_ids("--fail", &[1, 36], 36)
            .unwrap_err()
            .0
            .contains("IDs run 0..35"));
        assert!(check_ids("--fail", &[0, 35], 36).is_ok());
    }

    #[test]
    fn rates_and_times_are_checked() {
        assert_eq!(parse_rate("1e-4").unwrap(), 1e-4);
        assert!(parse_rate("2").is_err());
        assert!(parse_rate("-0.1").is_err());
        assert_eq!(parse_seconds("90").unwrap(), 90.0);
        assert!(parse_seconds("0").is_err());
        assert!(parse_seconds("nan").is_err());
    }
}
