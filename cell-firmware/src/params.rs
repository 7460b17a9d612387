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
//! # Bounds
//!
//! [`Params::validate`] checks each value against [`Params::LIMITS`], the
//! one statement of the bounds (the command line's `--cells` reads the
//! same entry), then `dt` against the explicit-Euler bound:
//!
//! | parameter | bound | why |
//! |---|---|---|
//! | gamma_act, gamma_inh | > 0 | diffusion; without activator diffusion nothing damps its transport |
//! | gamma_pas | >= 0 | 0 only carries q_pas, which a uniform q_pas does not notice |
//! | beta | > 0 | at 0 the inhibitor stops following the activator |
//! | alpha | 0 to [`ALPHA_MAX`] = 1 | the rest joint angle 2 pi/N + alpha^(1/3) stays inside +-2 rad for N >= 7 |
//! | v | -[`V_MAX`] to [`V_MAX`] = 100 | 50 times the paper's largest |v| |
//! | s | > 0 | grid spacing |
//! | dt | >= [`DT_MIN`] = 1e-6, and the stability bound | an f32 state stops moving below it |
//! | cells | [`CELLS_MIN`] = 3 to [`CELLS_MAX`] = 253, whole | closure; Dynamixel IDs 0..=252 |
//!
//! Every preset is inside them (tested).

use core::fmt;

/// The parameters of equations Qad, Qid, Qpd and time_update, plus the ring size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Activator diffusion rate.
    pub gamma_act: f32,
    /// Inhibitor diffusion rate.
    pub gamma_inh: f32,
    /// Passive morphogen diffusion rate (not stated in the paper; default 1.0).
    pub gamma_pas: f32,
    /// Stimulation rate.
    pub alpha: f32,
    /// Inhibition rate.
    pub beta: f32,
    /// Active transport rate (wave speed), cells of spacing `s` per time unit.
    pub v: f32,
    /// Morphogen grid spacing (the paper's cell size `s`, default 1).
    pub s: f32,
    /// Time step of the explicit Euler update.
    pub dt: f32,
    /// Number of cells in the ring.
    pub cells: u16,
}

/// Which explicit-Euler stability bound a time step breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StabilityBound {
    /// Inhibitor at the grid's highest wavenumber: `dt <= 2 / (beta + 2 gamma_inh / s)`.
    Inhibitor,
    /// Activator diffusion at the highest wavenumber: `dt <= s / gamma_act`.
    ActivatorDiffusion,
    /// Passive diffusion at the highest wavenumber: `dt <= s / gamma_pas`.
    PassiveDiffusion,
    /// Central-difference transport damped by diffusion: `dt <= gamma * s / v^2`
    /// for the activator and the passive morphogen.
    Transport,
}

impl StabilityBound {
    /// The bound as a formula.
    pub fn formula(self) -> &'static str {
        match self {
            StabilityBound::Inhibitor => "dt <= 2 / (beta + 2 gamma_inh / s)",
            StabilityBound::ActivatorDiffusion => "dt <= s / gamma_act",
            StabilityBound::PassiveDiffusion => "dt <= s / gamma_pas",
            StabilityBound::Transport => "dt <= gamma * s / v^2",
        }
    }
}

/// Fewest cells: three make the smallest closed ring.
pub const CELLS_MIN: u16 = 3;
/// Most cells: every cell's servo has its own Dynamixel ID on the robot's
/// shared buses, and IDs run 0..=252.
pub const CELLS_MAX: u16 = 253;
/// The bound of `cells`, also the command line's `--cells`.
pub const CELLS_LIMIT: Limit = Limit {
    key: "cells",
    bound: Bound::whole(CELLS_MIN as f32, CELLS_MAX as f32),
};
/// Largest stimulation. At rest every joint turns by
/// `2 pi / N + alpha^(1/3)` rad; `alpha <= 1` keeps that inside the cells'
/// default +-2 rad joint limits for every ring of 7 or more cells
/// (2 pi / 7 = 0.90 rad) and leaves 0.83 rad for the lobes at N = 36.
/// Far above it every joint sits at its limit and no lobe can show.
pub const ALPHA_MAX: f32 = 1.0;
/// Largest transport speed |v|, cells of spacing `s` per time unit: 50
/// times the paper's largest (2). Inside it the explicit-Euler transport
/// bound `dt <= gamma s / v^2` is the tighter one (|v| <= 31 for the
/// calibrated 3-lobe preset).
pub const V_MAX: f32 = 100.0;
/// Smallest time step, s. Below it an `f32` state of order 1 (spacing
/// 1.2e-7) no longer moves for rates of order 0.1, and no cell's UART
/// carries a 24-byte frame per tick (240 us at 1 Mbaud).
pub const DT_MIN: f32 = 1e-6;

pub use crate::bound::{Bound, Num};

/// One parameter's bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// The parameter's paper name.
    pub key: &'static str,
    /// The values it may take.
    pub bound: Bound<f32>,
}

impl Limit {
    /// What the bound means, in a few words (a function, not a field, so
    /// that an image that prints no message links none of the text).
    pub fn why(&self) -> &'static str {
        match self.key {
            "gamma_act" => "activator diffusion; without it nothing damps the activator's transport and the fastest mode is the grid's own",
            "gamma_inh" => "inhibitor diffusion, the lateral inhibition that makes lobes",
            "gamma_pas" => "passive diffusion; at 0 q_pas is only carried, which a uniform q_pas does not notice",
            "alpha" => "stimulation; at rest every joint turns by 2 pi/N + alpha^(1/3) rad, which alpha <= 1 keeps inside the +-2 rad joint limits for 7 or more cells",
            "beta" => "inhibition rate; at 0 the inhibitor stops following the activator",
            "v" => "transport, cells of spacing s per time unit; 50 times the paper's largest",
            "s" => "grid spacing",
            "dt" => "time step in s; below 1 us an f32 state hardly moves, and the explicit-Euler bound caps it from above",
            "cells" => "3 cells make the smallest closed ring, and each servo needs its own Dynamixel ID 0..=252",
            _ => "",
        }
    }

    /// `Ok` if `value` is inside the bound, else the error naming it.
    pub fn check(&self, value: f32) -> Result<(), ParamError> {
        if self.bound.contains(value) {
            Ok(())
        } else {
            Err(ParamError::OutOfRange {
                key: self.key,
                value,
                bound: self.bound,
            })
        }
    }
}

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
    /// The keys [`Params::set`] accepts, the paper's names.
    pub const KEYS: [&'static str; 9] = [
        "gamma_act",
        "gamma_inh",
        "gamma_pas",
        "alpha",
        "beta",
        "v",
        "s",
        "dt",
        "cells",
    ];

    /// Every parameter's bound, in [`Params::KEYS`] order. Rates are
    /// positive except gamma_pas, which may be 0.
    pub const LIMITS: [Limit; 9] = [
        Limit {
            key: "gamma_act",
            bound: Bound::<f32>::POSITIVE,
        },
        Limit {
            key: "gamma_inh",
            bound: Bound::<f32>::POSITIVE,
        },
        Limit {
            key: "gamma_pas",
            bound: Bound::closed(0.0, f32::INFINITY),
        },
        Limit {
            key: "alpha",
            bound: Bound::closed(0.0, ALPHA_MAX),
        },
        Limit {
            key: "beta",
            bound: Bound::<f32>::POSITIVE,
        },
        Limit {
            key: "v",
            bound: Bound::closed(-V_MAX, V_MAX),
        },
        Limit {
            key: "s",
            bound: Bound::<f32>::POSITIVE,
        },
        Limit {
            key: "dt",
            bound: Bound::closed(DT_MIN, f32::INFINITY),
        },
        CELLS_LIMIT,
    ];

    /// The bound of parameter `key`, if it is one.
    pub fn limit(key: &str) -> Option<&'static Limit> {
        Params::LIMITS.iter().find(|l| l.key == key)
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

    /// The largest time step the explicit Euler update stays stable with.
    ///
    /// It is the smallest of these bounds (each from `|1 + dt lambda| <= 1`
    /// for the stiffest ring mode, with the paper's `/(2s)` stencils):
    /// - inhibitor: `2 / (beta + 2 gamma_inh / s)`;
    /// - activator and passive diffusion: `s / gamma`;
    /// - transport, for the activator and the passive morphogen when their
    ///   gamma is positive: `gamma s / v^2` (central-difference transport is
    ///   undamped; diffusion damps it only below this dt).
    ///
    /// The activator's own reaction growth is the instability the model
    /// wants, not a numerical one, so it sets no bound.
    pub fn max_stable_dt(&self) -> f32 {
        self.stability_bound().0
    }

    fn stability_bound(&self) -> (f32, StabilityBound) {
        let mut best = (
            2.0 / (self.beta.max(0.0) + 2.0 * self.gamma_inh / self.s),
            StabilityBound::Inhibitor,
        );
        let mut consider = |dt: f32, bound| {
            if dt < best.0 {
                best = (dt, bound);
            }
        };
        if self.gamma_act > 0.0 {
            consider(self.s / self.gamma_act, StabilityBound::ActivatorDiffusion);
        }
        if self.gamma_pas > 0.0 {
            consider(self.s / self.gamma_pas, StabilityBound::PassiveDiffusion);
        }
        let v2 = self.v * self.v;
        if v2 > 0.0 {
            for gamma in [self.gamma_act, self.gamma_pas] {
                if gamma > 0.0 {
                    consider(gamma * self.s / v2, StabilityBound::Transport);
                }
            }
        }
        best
    }

    /// Sets one parameter by its paper name (see [`Params::KEYS`]).
    ///
    /// Rejects unknown keys, non-finite values and a `cells` outside its
    /// bound (it is stored as a whole number); other checks are left to
    /// [`Params::validate`], since a change may be one of several.
    pub fn set(&mut self, key: &str, value: f32) -> Result<(), ParamError> {
        let Some(limit) = Params::limit(key) else {
            return Err(ParamError::UnknownKey(UnknownKey::new(key)));
        };
        if key == "cells" || !value.is_finite() {
            limit.check(value)?;
        }
        match key {
            "gamma_act" => self.gamma_act = value,
            "gamma_inh" => self.gamma_inh = value,
            "gamma_pas" => self.gamma_pas = value,
            "alpha" => self.alpha = value,
            "beta" => self.beta = value,
            "v" => self.v = value,
            "s" => self.s = value,
            "dt" => self.dt = value,
            // In bound, so a whole number in 3..=253.
            "cells" => self.cells = value as u16,
            _ => return Err(ParamError::UnknownKey(UnknownKey::new(key))),
        }
        Ok(())
    }

    /// The value of one parameter by its paper name.
    pub fn get(&self, key: &str) -> Option<f32> {
        Some(match key {
            "gamma_act" => self.gamma_act,
            "gamma_inh" => self.gamma_inh,
            "gamma_pas" => self.gamma_pas,
            "alpha" => self.alpha,
            "beta" => self.beta,
            "v" => self.v,
            "s" => self.s,
            "dt" => self.dt,
            "cells" => self.cells as f32,
            _ => return None,
        })
    }
}

/// Named parameter sets: the paper's printed values and the calibrated ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// The printed values verbatim: gamma_act = 1.0, gamma_inh = 100,
    /// beta = 225, alpha = 0.001, v = 1.0, s = 1, dt = 5e-4, and
    /// gamma_pas = 1.0 (not stated in the paper). Forms no pattern.
    Paper,
    /// The calibration: as [`Preset::Paper`] but gamma_inh = 500,
    /// s = 0.75 and dt = 1e-3 ([`CALIBRATED_DT`]). Gives 3 lobes at the
    /// paper's gamma_act = 1.0.
    Calibrated,
    /// Calibrated, lobe count experiment, 3 lobes: gamma_act = 1.3 (as in the paper).
    Calibrated3Lobes,
    /// Calibrated, lobe count experiment, 4 lobes: gamma_act = 0.85 (paper: 0.9).
    Calibrated4Lobes,
    /// Calibrated, lobe count experiment, 5 lobes: gamma_act = 0.5 (paper: 0.4).
    Calibrated5Lobes,
    /// Calibrated, lobe size experiment, large lobes (beta = 100).
    CalibratedLargeLobes,
    /// Calibrated, lobe size experiment, convex shape (beta = 300).
    CalibratedConvex,
    /// Calibrated, lobe size experiment, circle (beta = 500).
    CalibratedCircle,
}

/// The calibration's inhibitor diffusion (paper: 100).
pub const CALIBRATED_GAMMA_INH: f32 = 500.0;
/// The calibration's grid spacing (paper: 1).
pub const CALIBRATED_S: f32 = 0.75;
/// The calibrated presets' time step: 1 kHz ticks. A 24-byte frame at
/// 1 Mbaud then fills a quarter of each tick on the neighbour link, leaving
/// room for the catch-up frame; 2 kHz would fill half. Every calibrated
/// preset stays below its stability bound (the circle, beta = 500, has the
/// tightest: 1.09e-3).
pub const CALIBRATED_DT: f32 = 1e-3;

impl Preset {
    /// Every preset, in documentation order.
    pub const ALL: &'static [Preset] = &[
        Preset::Paper,
        Preset::Calibrated,
        Preset::Calibrated3Lobes,
        Preset::Calibrated4Lobes,
        Preset::Calibrated5Lobes,
        Preset::CalibratedLargeLobes,
        Preset::CalibratedConvex,
        Preset::CalibratedCircle,
    ];

    /// The kebab-case name, e.g. `"calibrated-3-lobes"`.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Calibrated => "calibrated",
            Preset::Calibrated3Lobes => "calibrated-3-lobes",
            Preset::Calibrated4Lobes => "calibrated-4-lobes",
            Preset::Calibrated5Lobes => "calibrated-5-lobes",
            Preset::CalibratedLargeLobes => "calibrated-large-lobes",
            Preset::CalibratedConvex => "calibrated-convex",
            Preset::CalibratedCircle => "calibrated-circle",
        }
    }

    /// The preset with this name, if any.
    pub fn from_name(s: &str) -> Option<Preset> {
        Preset::ALL.iter().copied().find(|p| p.name() == s)
    }

    /// One line on what the preset is for.
    pub fn description(self) -> &'static str {
        match self {
            Preset::Paper => {
                "the paper's printed values verbatim (gamma_pas = 1 assumed); forms no pattern"
            }
            Preset::Calibrated => {
                "paper values with gamma_inh = 500, s = 0.75, dt = 1e-3: the calibration that forms patterns"
            }
            Preset::Calibrated3Lobes => {
                "calibrated, gamma_act = 1.3: 3 lobes (the paper's rotation experiments)"
            }
            Preset::Calibrated4Lobes => "calibrated, gamma_act = 0.85: 4 lobes",
            Preset::Calibrated5Lobes => "calibrated, gamma_act = 0.5: 5 lobes",
            Preset::CalibratedLargeLobes => "calibrated, beta = 100: large lobes",
            Preset::CalibratedConvex => "calibrated, beta = 300: weak lobes, convex shape",
            Preset::CalibratedCircle => "calibrated, beta = 500: no lobes, a circle",
        }
    }

    /// The parameters for a ring of `cells` cells.
    pub fn params(self, cells: u16) -> Params {
        let paper = Params {
            gamma_act: 1.0,
            gamma_inh: 100.0,
            gamma_pas: 1.0,
            alpha: 0.001,
            beta: 225.0,
            v: 1.0,
            s: 1.0,
            dt: 5e-4,
            cells,
        };
        let calibrated = Params {
            gamma_inh: CALIBRATED_GAMMA_INH,
            s: CALIBRATED_S,
            dt: CALIBRATED_DT,
            ..paper
        };
        match self {
            Preset::Paper => paper,
            Preset::Calibrated => calibrated,
            Preset::Calibrated3Lobes => Params {
                gamma_act: 1.3,
                ..calibrated
            },
            Preset::Calibrated4Lobes => Params {
                gamma_act: 0.85,
                ..calibrated
            },
            Preset::Calibrated5Lobes => Params {
                gamma_act: 0.5,
                ..calibrated
            },
            Preset::CalibratedLargeLobes => Params {
                beta: 100.0,
                ..calibrated
            },
            Preset::CalibratedConvex => Params {
                beta: 300.0,
                ..calibrated
            },
            Preset::CalibratedCircle => Params {
                beta: 500.0,
                ..calibrated
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_round_trip_names() {
        for &p in Preset::ALL {
            assert_eq!(Preset::from_name(p.name()), Some(p));
            p.params(36).validate().unwrap();
            assert!(!p.description().is_empty());
        }
        assert_eq!(Preset::from_name("nope"), None);
    }

    #[test]
    fn paper_preset_is_verbatim() {
        let p = Preset::Paper.params(36);
        assert_eq!(
            (p.gamma_inh, p.gamma_act, p.beta, p.alpha, p.v, p.s, p.dt),
            (100.0, 1.0, 225.0, 0.001, 1.0, 1.0, 5e-4)
        );
    }

    #[test]
    fn max_dt_matches_inhibitor_bound() {
        // 2 / (225 + 2 * 500 / 0.75) = 2 / 1558.33 = 1.2834e-3
        let p = Preset::Calibrated.params(36);
        assert!((p.max_stable_dt() - 2.0 / (225.0 + 1000.0 / 0.75)).abs() < 1e-9);
    }

    #[test]
    fn validation_errors() {
        let ok = Params {
            s: 1.0,
            ..Preset::Calibrated.params(36)
        };
        let out = |p: Params| match p.validate() {
            Err(ParamError::OutOfRange { key, value, .. }) => (key, value),
            e => panic!("{e:?}"),
        };
        let mut p = ok;
        p.alpha = f32::NAN;
        assert_eq!(out(p).0, "alpha");
        let mut p = ok;
        p.gamma_pas = -1.0;
        assert_eq!(out(p), ("gamma_pas", -1.0));
        let mut p = ok;
        p.s = 0.0;
        assert_eq!(out(p), ("s", 0.0));
        let mut p = ok;
        p.dt = 0.0;
        assert_eq!(out(p), ("dt", 0.0));
        let mut p = ok;
        p.cells = 2;
        assert_eq!(out(p), ("cells", 2.0));
        let mut p = ok;
        p.dt = 2e-3;
        let err = p.validate().unwrap_err();
        match err {
            ParamError::DtTooLarge { max_dt, bound, .. } => {
                assert_eq!(bound, StabilityBound::Inhibitor);
                assert!((max_dt - 2.0 / 1225.0).abs() < 1e-9);
            }
            e => panic!("wrong error {e:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("dt <= 2 / (beta + 2 gamma_inh / s)"), "{msg}");
        assert!(msg.contains("largest dt allowed is 0.0016"), "{msg}");
        // Transport bound: gamma_act * s / v^2 = 0.01 / 4 = 2.5e-3 < inhibitor bound
        let mut p = ok;
        p.gamma_inh = 1.0;
        p.beta = 1.0;
        p.gamma_act = 0.01;
        p.v = 2.0;
        p.dt = 3e-3;
        assert!(matches!(
            p.validate(),
            Err(ParamError::DtTooLarge {
                bound: StabilityBound::Transport,
                ..
            })
        ));
    }

    /// Each bound: its edge passes (or not, when open), just outside fails.
    #[test]
    fn every_limit_holds_at_its_edges() {
        let base = Preset::Calibrated3Lobes.params(36);
        let with = |key: &str, v: f32| {
            let mut p = base;
            match key {
                "cells" => p.cells = v as u16,
                _ => p.set(key, v).unwrap(),
            }
            p.validate()
        };
        let rejected = |key: &str, v: f32| match with(key, v) {
            Err(ParamError::OutOfRange { key: k, value, .. }) => k == key && value == v,
            _ => false,
        };
        for key in ["gamma_act", "gamma_inh", "beta", "s"] {
            assert!(rejected(key, 0.0), "{key} = 0");
            assert!(rejected(key, -1.0), "{key} = -1");
        }
        assert!(with("gamma_pas", 0.0).is_ok());
        assert!(rejected("gamma_pas", -1e-3));
        assert!(with("alpha", 0.0).is_ok());
        assert!(with("alpha", ALPHA_MAX).is_ok());
        assert!(rejected("alpha", 1.01));
        assert!(rejected("alpha", 1e30));
        assert!(rejected("alpha", -1e-3));
        // v = +-100 needs a gamma_act that keeps the transport bound.
        let mut p = base;
        p.gamma_act = 20.0;
        p.dt = 1e-5;
        for v in [-V_MAX, V_MAX] {
            p.v = v;
            assert_eq!(p.validate(), Ok(()), "v = {v}");
        }
        p.v = 100.5;
        assert!(matches!(
            p.validate(),
            Err(ParamError::OutOfRange { key: "v", .. })
        ));
        assert!(with("dt", DT_MIN).is_ok());
        assert!(rejected("dt", 9e-7));
        assert!(with("cells", 3.0).is_ok());
        assert!(with("cells", 253.0).is_ok());
        assert!(rejected("cells", 2.0));
        assert!(rejected("cells", 254.0));
    }

    #[test]
    fn limits_follow_the_keys() {
        for (l, k) in Params::LIMITS.iter().zip(Params::KEYS) {
            assert_eq!(l.key, k);
            assert!(!l.why().is_empty());
        }
        assert_eq!(Params::limit("beta").unwrap().bound, Bound::<f32>::POSITIVE);
        assert!(Params::limit("nope").is_none());
    }

    #[test]
    fn display_messages() {
        let mut p = Preset::Calibrated.params(36);
        p.beta = -1.0;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.starts_with("beta must be a finite number > 0, got -1 ("),
            "{msg}"
        );
        p = Preset::Calibrated.params(36);
        p.alpha = 1e30;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.starts_with("alpha must be a number from 0 to 1, got 1e30 ("),
            "{msg}"
        );
        p.alpha = f32::NAN;
        assert!(p.validate().unwrap_err().to_string().contains("got NaN"));
        p = Preset::Calibrated.params(2);
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.starts_with("cells must be a whole number from 3 to 253, got 2 ("),
            "{msg}"
        );
        p = Preset::Calibrated.params(36);
        p.gamma_pas = -1.0;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.starts_with("gamma_pas must be a finite number >= 0, got -1"),
            "{msg}"
        );
        p = Preset::Calibrated.params(36);
        p.v = 101.0;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.starts_with("v must be a number from -100 to 100, got 101"),
            "{msg}"
        );
        p = Preset::Calibrated.params(36);
        p.dt = 1e-7;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.starts_with("dt must be a finite number >= 1e-6, got 1e-7"),
            "{msg}"
        );
    }

    #[test]
    fn set_by_name() {
        let mut p = Preset::Paper.params(36);
        p.set("gamma_inh", 500.0).unwrap();
        p.set("s", 0.75).unwrap();
        p.set("dt", 1e-3).unwrap();
        assert_eq!(p, Preset::Calibrated.params(36));
        p.set("cells", 12.0).unwrap();
        assert_eq!(p.cells, 12);
        for bad in [2.5, 2.0, 254.0, -5.0, f32::NAN] {
            assert!(
                matches!(
                    p.set("cells", bad),
                    Err(ParamError::OutOfRange { key: "cells", .. })
                ),
                "{bad}"
            );
        }
        assert_eq!(p.cells, 12);
        assert!(matches!(
            p.set("beta", f32::INFINITY),
            Err(ParamError::OutOfRange { key: "beta", .. })
        ));
        let err = p.set("gamma_foo", 1.0).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("unknown parameter 'gamma_foo'"), "{msg}");
        assert!(msg.contains("gamma_act"), "{msg}");
        for key in Params::KEYS {
            assert!(p.get(key).is_some());
        }
        // A long non-ASCII key is cut on a char boundary.
        let long = "é".repeat(40);
        match p.set(&long, 1.0) {
            Err(ParamError::UnknownKey(k)) => assert_eq!(k.as_str(), "é".repeat(12)),
            e => panic!("{e:?}"),
        }
    }
}
