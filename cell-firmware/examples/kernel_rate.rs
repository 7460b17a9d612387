//! Cell updates per CPU second of the ring kernel and of the per-cell step
//! (Linux: reads the thread's CPU time from /proc). On a loaded machine the
//! criterion bench (wall clock) understates the kernel; this shows what one
//! core does while it runs.
//!
//! `cargo run --release -p cell-firmware --example kernel_rate`
use cell_firmware::model::{step_cells, step_ring};
use cell_firmware::{CellConfig, Morphogens, Preset};
use std::hint::black_box;
/// CPU seconds of this thread (utime + stime from /proc, 1/100 s ticks).
fn cpu_secs() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
fn main() {
    for &n in &[36usize, 1000, 1_000_000] {
        let p = Preset::Calibrated3Lobes.params(36);
        let cells: Vec<Morphogens> = (0..n)
            .map(|i| CellConfig::new(i as u32, p).initial_state())
            .collect();
        let mut act: Vec<f32> = cells.iter().map(|c| c.act).collect();
        let mut inh: Vec<f32> = cells.iter().map(|c| c.inh).collect();
        let mut pas: Vec<f32> = cells.iter().map(|c| c.pas).collect();
        let (mut na, mut ni, mut np) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let iters = 4_000_000_000 / n;
        let (t0, w0) = (cpu_secs(), std::time::Instant::now());
        for _ in 0..iters {
            step_ring(&act, &inh, &pas, &mut na, &mut ni, &mut np, black_box(&p)).unwrap();
            std::mem::swap(&mut act, &mut na);
            std::mem::swap(&mut inh, &mut ni);
            std::mem::swap(&mut pas, &mut np);
        }
        let (cpu, wall) = (cpu_secs() - t0, w0.elapsed().as_secs_f64());
        let u = (iters * n) as f64;
        println!(
            "step_ring N={n}: {:.0} M/s per CPU second ({:.0} M/s wall)",
            u / cpu / 1e6,
            u / wall / 1e6
        );
        let mut cur = cells.clone();
        let mut next = cells.clone();
        let iters = iters / 3;
        let (t0, w0) = (cpu_secs(), std::time::Instant::now());
        for _ in 0..iters {
            step_cells(&cur, &mut next, black_box(&p)).unwrap();
            std::mem::swap(&mut cur, &mut next);
        }
        let (cpu, wall) = (cpu_secs() - t0, w0.elapsed().as_secs_f64());
        let u = (iters * n) as f64;
        println!(
            "step_cells N={n}: {:.0} M/s per CPU second ({:.0} M/s wall)",
            u / cpu / 1e6,
            u / wall / 1e6
        );
        black_box((&act, &cur));
    }
}
