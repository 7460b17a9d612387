//! Cell updates per second of the ring kernel (`step_ring`) and of the
//! per-cell reference (`step` via `step_cells`) for N = 36, 1,000, 1,000,000.
use cell_firmware::model::{step_cells, step_ring};
use cell_firmware::{CellConfig, Morphogens, Preset};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

fn ring(n: usize) -> Vec<Morphogens> {
    let p = Preset::Calibrated3Lobes.params(n as u32);
    (0..n)
        .map(|i| CellConfig::new(i as u32, p).initial_state())
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("cell-updates");
    for &n in &[36usize, 1_000, 1_000_000] {
        let p = Preset::Calibrated3Lobes.params(36);
        let cells = ring(n);
        g.throughput(Throughput::Elements(n as u64));

        let mut act: Vec<f32> = cells.iter().map(|c| c.act).collect();
        let mut inh: Vec<f32> = cells.iter().map(|c| c.inh).collect();
        let mut pas: Vec<f32> = cells.iter().map(|c| c.pas).collect();
        let (mut na, mut ni, mut np) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        g.bench_function(BenchmarkId::new("step_ring", n), |b| {
            b.iter(|| {
                step_ring(&act, &inh, &pas, &mut na, &mut ni, &mut np, black_box(&p)).unwrap();
                std::mem::swap(&mut act, &mut na);
                std::mem::swap(&mut inh, &mut ni);
                std::mem::swap(&mut pas, &mut np);
            })
        });

        let mut cur = cells.clone();
        let mut next = cells.clone();
        g.bench_function(BenchmarkId::new("step_per_cell", n), |b| {
            b.iter(|| {
                step_cells(&cur, &mut next, black_box(&p)).unwrap();
                std::mem::swap(&mut cur, &mut next);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
