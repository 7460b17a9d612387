//! Named parameter sets: the paper's printed values and the calibrated ones.

use super::Params;

/// Named parameter sets: the paper's printed values and the calibrated ones.
///
/// The names (`calibrated-3-lobes`, ...) and help texts are strum's:
/// `"paper".parse::<Preset>()`, [`Preset::name`], [`Preset::description`],
/// [`Preset::ALL`].
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
pub enum Preset {
    /// The printed values verbatim: gamma_act = 1.0, gamma_inh = 100,
    /// beta = 225, alpha = 0.001, v = 1.0, s = 1, dt = 5e-4, and
    /// gamma_pas = 1.0 (not stated in the paper). Forms no pattern.
    #[strum(
        serialize = "paper",
        message = "the paper's printed values verbatim (gamma_pas = 1 assumed); forms no pattern"
    )]
    Paper,
    /// The calibration: as [`Preset::Paper`] but gamma_inh = 500,
    /// s = 0.75 and dt = 1e-3 ([`CALIBRATED_DT`]). Gives 3 lobes at the
    /// paper's gamma_act = 1.0.
    #[strum(
        serialize = "calibrated",
        message = "paper values with gamma_inh = 500, s = 0.75, dt = 1e-3: the calibration that forms patterns"
    )]
    Calibrated,
    /// Calibrated, lobe count experiment, 3 lobes: gamma_act = 1.3 (as in the paper).
    #[strum(
        serialize = "calibrated-3-lobes",
        message = "calibrated, gamma_act = 1.3: 3 lobes (the paper's rotation experiments)"
    )]
    Calibrated3Lobes,
    /// Calibrated, lobe count experiment, 4 lobes: gamma_act = 0.85 (paper: 0.9).
    #[strum(
        serialize = "calibrated-4-lobes",
        message = "calibrated, gamma_act = 0.85: 4 lobes"
    )]
    Calibrated4Lobes,
    /// Calibrated, lobe count experiment, 5 lobes: gamma_act = 0.5 (paper: 0.4).
    #[strum(
        serialize = "calibrated-5-lobes",
        message = "calibrated, gamma_act = 0.5: 5 lobes"
    )]
    Calibrated5Lobes,
    /// Calibrated, lobe size experiment, large lobes (beta = 100).
    #[strum(
        serialize = "calibrated-large-lobes",
        message = "calibrated, beta = 100: large lobes"
    )]
    CalibratedLargeLobes,
    /// Calibrated, lobe size experiment, convex shape (beta = 300).
    #[strum(
        serialize = "calibrated-convex",
        message = "calibrated, beta = 300: weak lobes, convex shape"
    )]
    CalibratedConvex,
    /// Calibrated, lobe size experiment, circle (beta = 500).
    #[strum(
        serialize = "calibrated-circle",
        message = "calibrated, beta = 500: no lobes, a circle"
    )]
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
    /// Every preset, in documentation order (strum's `VARIANTS`, here
    /// without importing its trait).
    pub const ALL: &'static [Preset] = <Preset as strum::VariantArray>::VARIANTS;

    /// The name, e.g. `"calibrated-3-lobes"` (strum's; `str::parse` reads it).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// One line on what the preset is for (strum's message).
    pub fn description(self) -> &'static str {
        strum::EnumMessage::get_message(&self).unwrap_or_default()
    }

    /// The parameters for a ring of `cells` cells.
    pub fn params(self, cells: u32) -> Params {
        let paper = Params {
            cells,
            ..Params::PAPER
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
