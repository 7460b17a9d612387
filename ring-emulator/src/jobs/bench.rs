//! `loopy bench`: cell-update throughput of the ring kernel and real-time
//! factors of the two modes. Wall-clock figures: run on a quiet machine.

use std::hint::black_box;
use std::time::Instant;

use cell_firmware::params::{CELLS_MAX, CELLS_MIN};
use cell_firmware::{step_ring, CellConfig, Preset};

use crate::sim::{Mode, Ring, RingConfig, RingError};

/// Cell updates per second of `step_ring` on a ring of `cells`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct KernelFigure {
    /// Ring size.
    pub cells: usize,
    /// Cell updates per second, best of several repetitions.
    pub cell_updates_per_s: f64,
}

/// Everything `loopy bench` measures.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BenchReport {
    /// Kernel throughput at N = 36, 1000 and 1,000,000.
    pub kernel: Vec<KernelFigure>,
    /// Robot seconds per wall second, fidelity mode, 36 cells with physics.
    pub fidelity_real_time_factor: f64,
    /// Robot seconds per wall second, fast mode, 36 cells with physics.
    pub fast_real_time_factor: f64,
}

impl BenchReport {
    /// `{"kernel": [{"cells": N, "cell_updates_per_s": X}, ...], ...}`.
    pub(crate) fn to_json(&self) -> String {
        let kernel: Vec<serde_json::Value> = self
            .kernel
            .iter()
            .map(|k| serde_json::json!({"cells": k.cells, "cell_updates_per_s": k.cell_updates_per_s}))
            .collect();
        serde_json::json!({
            "kernel": kernel,
            "fidelity_real_time_factor": self.fidelity_real_time_factor,
            "fast_real_time_factor": self.fast_real_time_factor,
        })
        .to_string()
    }

    /// A human-readable table.
    pub(crate) fn to_table(&self) -> String {
        let mut s = String::from("ring kernel (step_ring, one core)\n");
        for k in &self.kernel {
            s += &format!(
                "  N = {:>9}  {:>8.1} M cell-updates/s\n",
                k.cells,
                k.cell_updates_per_s / 1e6
            );
        }
        s += &format!(
            "36-cell ring with physics: fidelity {:.0}x real time, fast {:.0}x real time\n",
            self.fidelity_real_time_factor, self.fast_real_time_factor
        );
        s
    }
}

/// Throughput of the ring kernel on `cells` cells.
pub(crate) fn kernel_throughput(cells: usize) -> KernelFigure {
    let n = u32::try_from(cells)
        .unwrap_or(u32::MAX)
        .clamp(CELLS_MIN, CELLS_MAX);
    let p = Preset::Calibrated3Lobes.params(n);
    let init = |i: usize| CellConfig::new(i as u32, p).initial_state();
    let mut act: Vec<f32> = (0..cells).map(|i| init(i).act).collect();
    let mut inh: Vec<f32> = (0..cells).map(|i| init(i).inh).collect();
    let mut pas: Vec<f32> = vec![init(0).pas; cells];
    let (mut na, mut ni, mut np) = (vec![0.0; cells], vec![0.0; cells], vec![0.0; cells]);
    // About 2e8 updates per repetition, at least 2 steps.
    let steps = (200_000_000 / cells).max(2);
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t0 = Instant::now();
        for _ in 0..steps {
            let _ = step_ring(&act, &inh, &pas, &mut na, &mut ni, &mut np, &p);
            std::mem::swap(&mut act, &mut na);
            std::mem::swap(&mut inh, &mut ni);
            std::mem::swap(&mut pas, &mut np);
        }
        black_box(&act);
        let rate = (steps * cells) as f64 / t0.elapsed().as_secs_f64();
        best = best.max(rate);
    }
    KernelFigure {
        cells,
        cell_updates_per_s: best,
    }
}

/// Robot seconds per wall second of the default 36-cell ring.
pub fn real_time_factor(mode: Mode, seconds: f64) -> Result<f64, RingError> {
    let cfg = RingConfig::new(Preset::Calibrated3Lobes.params(36));
    let mut ring = Ring::new(cfg, mode)?;
    let ticks = (seconds / f64::from(ring.config().params.dt)).round() as u64;
    let t0 = Instant::now();
    for _ in 0..ticks {
        ring.tick()?;
    }
    Ok(ring.time_s() / t0.elapsed().as_secs_f64())
}

/// Every figure of `loopy bench`.
pub(crate) fn run_all(seconds: f64) -> Result<BenchReport, RingError> {
    let kernel = [36, 1000, 1_000_000].map(kernel_throughput).to_vec();
    Ok(BenchReport {
        kernel,
        fidelity_real_time_factor: real_time_factor(Mode::Fidelity, seconds)?,
        fast_real_time_factor: real_time_factor(Mode::Fast, seconds * 10.0)?,
    })
}
