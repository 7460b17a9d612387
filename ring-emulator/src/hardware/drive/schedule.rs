//! The schedule of a robot run: parameter changes and actuator failures at
//! given robot times, as `--step T:KEY=VALUE` or one of the paper's
//! experiments.

use std::fmt;

use cell_firmware::Params;

use crate::jobs::experiment::Kind;
use crate::parse::{parse_bus_ids, parse_param, ArgError};

/// A change at a given robot time (the paper's experiment schedules).
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// Set a model parameter by its paper name (`v`, `beta`, `gamma_act`, ...).
    Param(String, f32),
    /// Turn torque off on these servos (actuator failure).
    TorqueOff(Vec<u16>),
    /// Turn torque back on on these servos.
    TorqueOn(Vec<u16>),
}

impl fmt::Display for Change {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Change::Param(k, v) => write!(f, "{k} = {v}"),
            Change::TorqueOff(ids) => write!(f, "torque off {ids:?}"),
            Change::TorqueOn(ids) => write!(f, "torque on {ids:?}"),
        }
    }
}

/// One scheduled change.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Robot seconds after the ramp.
    pub at_s: f64,
    /// What changes.
    pub change: Change,
}

/// A `--step` that does not parse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    /// Not of the form `T:KEY=VALUE`.
    #[error("expected T:KEY=VALUE (e.g. 300:v=2), got {0:?}")]
    Form(String),
    /// T is not a number.
    #[error("{0:?} is not a number of seconds")]
    Time(String),
    /// T is negative or not finite.
    #[error("step time {0} must be zero or positive")]
    TimeRange(f64),
    /// The value or ID list after the key does not parse.
    #[error(transparent)]
    Value(ArgError),
    /// A key that is neither a steppable parameter nor `fail`/`restore`.
    #[error(
        "{0}: a step sets one of {steps}, or fail=IDs / restore=IDs",
        steps = steppable().join(", ")
    )]
    Key(String),
    /// `fail=` or `restore=` without an ID.
    #[error("{0:?} names no servo; give IDs, e.g. 900:fail=3,4")]
    NoIds(String),
}

/// The parameters a step may set: all but `dt` and `cells`.
fn steppable() -> Vec<&'static str> {
    Params::KEYS
        .iter()
        .copied()
        .filter(|k| *k != "dt" && *k != "cells")
        .collect()
}

impl Step {
    /// Parses `T:KEY=VALUE`: `300:v=2`, `600:fail=3,4`, `900:restore=3`.
    pub fn parse(s: &str) -> Result<Step, StepError> {
        let (t, kv) = s.split_once(':').ok_or_else(|| StepError::Form(s.into()))?;
        let at_s: f64 = t.trim().parse().map_err(|_| StepError::Time(t.into()))?;
        if !(at_s.is_finite() && at_s >= 0.0) {
            return Err(StepError::TimeRange(at_s));
        }
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| StepError::Form(s.into()))?;
        let ids = |v: &str| match parse_bus_ids(v) {
            Ok(ids) if ids.is_empty() => Err(StepError::NoIds(s.into())),
            r => r.map_err(StepError::Value),
        };
        let change = match k.trim() {
            "fail" => Change::TorqueOff(ids(v)?),
            "restore" => Change::TorqueOn(ids(v)?),
            key if steppable().contains(&key) => {
                let p = parse_param(kv).map_err(StepError::Value)?;
                Change::Param(p.key, p.value)
            }
            key => return Err(StepError::Key(key.to_string())),
        };
        Ok(Step { at_s, change })
    }
}

/// The steps of experiment `kind` on `cells` servos: value k at
/// `warmup + k * step_s`; returns them and the total robot seconds.
pub fn experiment_schedule(kind: Kind, cells: u16, warmup: f64, step_s: f64) -> (Vec<Step>, f64) {
    let values = kind.default_values(u32::from(cells));
    let mut steps = Vec::new();
    for (k, &v) in values.iter().enumerate() {
        let at_s = warmup + k as f64 * step_s;
        let change = match kind {
            Kind::Failure => {
                // value v = v servos off: add the next one.
                if v < 1.0 {
                    continue;
                }
                Change::TorqueOff(vec![v as u16 - 1])
            }
            _ => Change::Param(kind.param().to_string(), v as f32),
        };
        steps.push(Step { at_s, change });
    }
    (steps, warmup + values.len() as f64 * step_s)
}
