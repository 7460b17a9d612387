//! The explicit-Euler stability bounds of the time step.

use super::Params;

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

impl Params {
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

    /// The largest stable time step and the bound that sets it.
    pub(super) fn stability_bound(&self) -> (f32, StabilityBound) {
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
}
