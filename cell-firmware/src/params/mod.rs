//! Model parameters under the paper's names, their validation and presets.
//!
//! # The printed values form no pattern
//!
//! With the values printed in the paper (gamma_inh = 100, gamma_act = 1.0,
//! beta = 225, alpha = 0.001, s = 1) the homogeneous rest state is linearly
//! stable for every ring mode: a Turing instability needs
//! `gamma_inh * f_a - gamma_act * beta > 0` (with `f_a = 1 - 3 alpha^(2/3)`),
//! which fails by far. [`Preset::Paper`] keeps those values verbatim anyway,
//! and [`crate::dispersion`] shows that its largest growth rate is negative.
//!
//! # Calibration
//!
//! [`Preset::Calibrated`] changes two values: gamma_inh = 500 (from 100) and
//! s = 0.75 (from 1); everything else is as printed. The lobe counts that
//! chose them, seed by seed, are in the crate README's "Calibration"
//! section (`examples/calibrate.rs` reruns the sweep). The experiment
//! presets use the gamma_act that gives the wanted count most often, which
//! differs from the paper's value for 4 and 5 lobes.
//!
//! gamma_pas is not stated in the paper. A uniform q_pas stays uniform under
//! diffusion and transport, so it matters only after a disturbance (a cell
//! reset); it defaults to 1.0.
//!
//! # One entry per parameter
//!
//! Each parameter is declared once, in `params/table.rs`: its field (named
//! as in the paper, which is also its key), unit, bound, printed value and
//! help text. The struct [`Params`], [`Params::KEYS`], [`Params::LIMITS`],
//! [`Params::get`], [`Params::set`], [`Limit::why`], the messages and
//! [`Preset::Paper`] are derived from those entries (`params/declare.rs`).
//!
//! # Bounds
//!
//! [`Params::validate`] checks each value against [`Params::LIMITS`], the
//! one statement of the bounds (the command line's `--cells` reads the
//! same entry, [`CELLS_LIMIT`]), then `dt` against the explicit-Euler bound
//! ([`Params::max_stable_dt`]). The crate README's "Bounds" lists them with
//! the reasons (a test checks that list against the table).
//!
//! Every preset is inside them (tested).

use core::fmt;

mod declare;
mod presets;
mod stability;
mod table;
#[cfg(test)]
mod tests;

pub use crate::bound::{Bound, Num};
pub use declare::Limit;
pub use presets::{Preset, CALIBRATED_DT, CALIBRATED_GAMMA_INH, CALIBRATED_S};
pub use stability::StabilityBound;
pub use table::{
    Params, ALPHA_MAX, CELLS_LIMIT, CELLS_MAX, CELLS_MIN, DT_MIN, DYNAMIXEL_IDS, V_MAX,
};

/// Longest parameter key kept in [`ParamError::UnknownKey`].
pub const MAX_KEY_LEN: usize = 24;

/// A parameter key that was not recognised, kept (truncated) for the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownKey {
    buf: [u8; MAX_KEY_LEN],
    len: u8,
}

impl UnknownKey {
    fn new(key: &str) -> Self {
        let mut buf = [0u8; MAX_KEY_LEN];
        // Cut on a char boundary so as_str stays valid UTF-8.
        let mut len = key.len().min(MAX_KEY_LEN);
        while !key.is_char_boundary(len) {
            len -= 1;
        }
        buf[..len].copy_from_slice(&key.as_bytes()[..len]);
        UnknownKey {
            buf,
            len: len as u8,
        }
    }

    /// The key as given (at most [`MAX_KEY_LEN`] bytes).
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.buf[..self.len as usize]).unwrap_or("?")
    }
}

/// Why a parameter set was rejected. Every variant names the parameter,
/// the value and the bound it breaks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamError {
    /// A value outside its parameter's bound (see [`Params::LIMITS`]).
    OutOfRange {
        /// The parameter's paper name.
        key: &'static str,
        /// The value given.
        value: f32,
        /// What it must be.
        bound: Bound<f32>,
    },
    /// The time step breaks an explicit-Euler stability bound.
    DtTooLarge {
        /// The time step given.
        dt: f32,
        /// The largest stable time step for these parameters.
        max_dt: f32,
        /// The bound that is broken (the tightest one).
        bound: StabilityBound,
    },
    /// [`Params::set`] was given a key that is no parameter.
    UnknownKey(UnknownKey),
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::OutOfRange { key, value, bound } => {
                let why = Params::limit(key).map_or("", |l| l.why());
                write!(f, "{key} must be {bound}, got {} ({why})", Num(*value))
            }
            ParamError::DtTooLarge { dt, max_dt, bound } => write!(
                f,
                "dt = {dt} breaks the explicit-Euler stability bound {}; the largest dt allowed is {max_dt}",
                bound.formula()
            ),
            ParamError::UnknownKey(key) => {
                write!(f, "unknown parameter '{}' (known:", key.as_str())?;
                for k in Params::KEYS {
                    write!(f, " {k}")?;
                }
                write!(f, ")")
            }
        }
    }
}

impl core::error::Error for ParamError {}

impl Default for Params {
    fn default() -> Self {
        Preset::Calibrated3Lobes.params(36)
    }
}

impl Params {
    /// The bound of parameter `key`, if it is one.
    pub const fn limit(key: &str) -> Option<&'static Limit> {
        let limits: &'static [Limit] = &Params::LIMITS;
        let mut i = 0;
        while i < limits.len() {
            if declare::same_key(limits[i].key, key) {
                return Some(&limits[i]);
            }
            i += 1;
        }
        None
    }

    /// Checks every value against its bound ([`Params::LIMITS`]), then `dt`
    /// against the explicit-Euler bound (see [`Params::max_stable_dt`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        for limit in &Params::LIMITS {
            // Every key of LIMITS is one of get's.
            limit.check(self.get(limit.key).unwrap_or(f32::NAN))?;
        }
        let (max_dt, bound) = self.stability_bound();
        if max_dt.is_nan() || self.dt > max_dt {
            return Err(ParamError::DtTooLarge {
                dt: self.dt,
                max_dt,
                bound,
            });
        }
        Ok(())
    }
}
