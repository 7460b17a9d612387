//! The chemistry of a whole ring in structure-of-arrays form, advanced by
//! the ring kernel `cell_firmware::step_ring`, and its goals. The emulator's
//! fast mode and `loopy drive` (the cells on the host, the servos on the
//! robot) both use it, so the robot and the emulator compute exactly the
//! same goals.

use cell_firmware::{
    command, joint_angle, step_ring, CellConfig, JointLimits, ModelError, Morphogens, Params,
};
use serde::{Deserialize, Serialize};

/// Every cell's morphogens, stepped together.
#[derive(Clone, Debug)]
pub struct RingChemistry {
    act: Vec<f32>,
    inh: Vec<f32>,
    pas: Vec<f32>,
    next: [Vec<f32>; 3],
    steps: u64,
}

impl RingChemistry {
    /// The ring of `configs` (cell i is `configs[i]`), each cell at its
    /// initial state.
    pub fn new(configs: &[CellConfig]) -> RingChemistry {
        let n = configs.len();
        let init: Vec<Morphogens> = configs.iter().map(|c| c.initial_state()).collect();
        RingChemistry {
            act: init.iter().map(|m| m.act).collect(),
            inh: init.iter().map(|m| m.inh).collect(),
            pas: init.iter().map(|m| m.pas).collect(),
            next: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            steps: 0,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.act.len()
    }

    /// Whether the ring has no cells.
    pub fn is_empty(&self) -> bool {
        self.act.is_empty()
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Cell `i`'s morphogens.
    pub fn state(&self, i: usize) -> Morphogens {
        Morphogens {
            act: self.act[i],
            inh: self.inh[i],
            pas: self.pas[i],
        }
    }

    /// One step of every cell with parameters `p`, cell i reading
    /// `light[i]` (empty: a dark ring).
    pub fn step(&mut self, p: &Params, light: &[f32]) -> Result<(), ModelError> {
        let [na, ni, np] = &mut self.next;
        step_ring(&self.act, &self.inh, &self.pas, light, na, ni, np, p)?;
        std::mem::swap(&mut self.act, na);
        std::mem::swap(&mut self.inh, ni);
        std::mem::swap(&mut self.pas, np);
        self.steps += 1;
        Ok(())
    }

    /// Every cell's goal in servo ticks, as a cell commands it
    /// (`command(joint_angle(state))`); returns how many were clamped.
    pub(crate) fn goal_ticks(&self, limits: &JointLimits, out: &mut [u32]) -> u64 {
        let mut clamped = 0;
        for (i, o) in out.iter_mut().enumerate().take(self.len()) {
            let c = command(joint_angle(self.state(i)), limits);
            clamped += u64::from(c.clamped);
            *o = c.ticks;
        }
        clamped
    }
}

/// How the cells' chemistry kept its pace: in lockstep a cell advances
/// only with both neighbours' states, so lost frames show here first.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Chemistry {
    /// Ticks of the run (per cell).
    pub ticks: u64,
    /// Share of cell-ticks on which the cell advanced one step (1 on clean
    /// links, after the first tick).
    #[serde(with = "crate::nullable")]
    pub advanced_share: f64,
    /// Cells that reset themselves because their state left the band.
    pub self_resets: u64,
    /// Steps taken with a live but unhelpful neighbour mirrored.
    pub forced_steps: u64,
}
