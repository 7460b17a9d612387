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
        trace_layout: Default::default(),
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

/// A 2,000-cell ring among 1,000 pegs 4 mm outside it (inside the contact
/// margin: every peg is a contact row), against the same
/// ring with one far peg: with the BVH broad phase the step costs the
/// contacts, not cells x obstacles.
fn large(c: &mut Criterion) {
    use nalgebra::Point2;
    use ring_emulator::body::{Body, BodyConfig};
    use ring_emulator::world::{Obstacle, Shape};
    const N: usize = 2000;
    let r = 0.1 / (2.0 * (std::f64::consts::PI / N as f64).sin());
    let peg = |x: f64, y: f64| Obstacle {
        shape: Shape::Circle {
            center: Point2::new(x, y),
            radius: 0.05,
        },
        movable: None,
        contact_friction: 0.3,
        line: 0,
    };
    let ring_pegs: Vec<Obstacle> = (0..1000)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 1000.0;
            peg((r + 0.054) * a.cos(), (r + 0.054) * a.sin())
        })
        .collect();
    let mut g = c.benchmark_group("world-large");
    g.sample_size(10);
    for (name, obstacles) in [
        ("1 far peg", vec![peg(10.0 * r, 0.0)]),
        ("1000 pegs", ring_pegs),
    ] {
        let world = Arc::new(World::new(
            obstacles,
            Vec::new(),
            None,
            None,
            Path::new("bench"),
        ));
        let mut body = Body::circle(N, BodyConfig::default()).unwrap();
        body.set_world(world);
        let on = vec![true; N];
        let mut goals = vec![0.0; N];
        let mut t = 0.0;
        let mut step = move |body: &mut Body| {
            t += 0.01;
            for (i, g) in goals.iter_mut().enumerate() {
                let x = std::f64::consts::TAU * 50.0 * i as f64 / N as f64;
                *g = std::f64::consts::TAU / N as f64 + 0.002 + 0.004 * (x - 0.7 * t).cos();
            }
            body.step(&goals, &on, 0.01).unwrap();
        };
        for _ in 0..50 {
            step(&mut body);
        }
        let contacts = body.world().map_or(0, |w| w.contact_forces().len());
        println!("{name}: {contacts} contacts after 0.5 s");
        g.bench_function(format!("2000 cells, {name}, one 10 ms step"), |b| {
            b.iter(|| step(&mut body))
        });
    }
    g.finish();
}

criterion_group!(benches, world, large);
criterion_main!(benches);
