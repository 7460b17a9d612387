//! Speed of a run in a world: `loopy run --mode fast` at 36 cells in a
//! world of 10 obstacles and 2 friction patches (`benches/world-bench.toml`,
//! obstacles around the ring that its lobes reach). The target is at least
//! 200x real time; each iteration runs 20 s of robot time and the real-time
//! factor is printed.
//!
//! `cargo bench -p ring-emulator --bench world`

use std::path::Path;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use ring_emulator::jobs::run::{run, RunSpec, TRACE_DT};
use ring_emulator::jobs::{Guard, Stop};
use ring_emulator::sim::faults::FaultSchedule;
use ring_emulator::sim::{Mode, RingConfig};
use ring_emulator::world::World;

const SECONDS: f64 = 20.0;

fn spec() -> RunSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/world-bench.toml");
    let world = World::read(&path).unwrap();
    assert_eq!((world.obstacles.len(), world.patches.len()), (10, 2));
    let params = cell_firmware::Preset::Calibrated3Lobes.params(36);
    let mut ring = RingConfig::new(params);
    ring.seed = 1;
    ring.world = Some(Arc::new(world));
    RunSpec {
        ring,
        mode: Mode::Fast,
        preset: "calibrated-3-lobes".into(),
        seconds: SECONDS,
        fail: Vec::new(),
        progress: false,
        trace_every: TRACE_DT,
        guard: Guard {
            max_output_bytes: u64::MAX,
            stop: Stop::default(),
        },
        faults: FaultSchedule::new(Vec::new()),
        goals: false,
    }
}

fn world(c: &mut Criterion) {
    let spec = spec();
    let o = run(&spec, None).unwrap();
    println!(
        "world run: {:.0}x real time ({} s in {:.3} s)",
        SECONDS / o.wall_s,
        SECONDS,
        o.wall_s
    );
    let mut g = c.benchmark_group("world");
    g.sample_size(10);
    g.bench_function("36 cells, 10 obstacles, 2 patches, 20 s fast", |b| {
        b.iter(|| run(&spec, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, world);
criterion_main!(benches);
