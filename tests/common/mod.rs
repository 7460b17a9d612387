//! Helpers shared by the system tests.
// Each test crate uses only some of them.
#![allow(dead_code)]

use cell_firmware::model::step_cells;
use cell_firmware::{Morphogens, Params};

/// A state's bits, for exact comparisons (-0.0 and 0.0 differ).
pub fn bits(m: Morphogens) -> [u32; 3] {
    [m.act.to_bits(), m.inh.to_bits(), m.pas.to_bits()]
}

/// `steps` steps of the centralized reference: a loop calling `step_cells`
/// on the whole ring, dark.
pub fn run(cur: &[Morphogens], p: &Params, steps: usize) -> Vec<Morphogens> {
    run_lit(cur, &[], p, steps)
}

/// [`run`] with cell i reading `light[i]` (empty: dark).
pub fn run_lit(cur: &[Morphogens], light: &[f32], p: &Params, steps: usize) -> Vec<Morphogens> {
    let mut a = cur.to_vec();
    let mut b = cur.to_vec();
    for _ in 0..steps {
        step_cells(&a, light, &mut b, p).unwrap();
        std::mem::swap(&mut a, &mut b);
    }
    a
}
