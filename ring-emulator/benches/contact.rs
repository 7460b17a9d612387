//! The contact solve: the hand-written projected Gauss-Seidel against
//! clarabel's interior point on the same problems. A 36-cell ring against a
//! frictionless wall (where the contact problem is the QP
//! `min 1/2 l^T D l + q^T l, l >= 0`, `the_contact_solve_is_clarabels_qp_solution`
//! checks both agree): each iteration times a whole body step with its PGS
//! solve inside, and clarabel's solve alone of that step's problem (D formed
//! beforehand, outside the timing). Prints the means per contact solve.
//!
//! `cargo bench -p ring-emulator --bench contact`

use std::sync::Arc;
use std::time::{Duration, Instant};

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT};
use criterion::{criterion_group, criterion_main, Criterion};
use ring_emulator::body::{Body, BodyConfig, BodyWorld};
use ring_emulator::world::World;

const CELLS: usize = 36;
const H: f64 = 0.01;

fn wave(t: f64, goals: &mut [f64]) {
    let n = goals.len();
    for (i, g) in goals.iter_mut().enumerate() {
        let x = std::f64::consts::TAU * 3.0 * i as f64 / n as f64;
        *g = std::f64::consts::TAU / n as f64 + 0.1 + 0.3 * (x - 0.7 * t).cos();
    }
}

/// One step's contact problem: the step's wall time (PGS inside), the
/// contacts `k`, the upper triangle of D's normal rows, and q.
type Problem = (Duration, usize, Vec<Vec<f64>>, Vec<f64>);

/// The ring against the wall, stepped `steps` steps: each step's problem
/// that has contacts.
fn steps(steps: usize) -> Vec<Problem> {
    let mut body = ring();
    let mut goals = vec![0.0; CELLS];
    let on = vec![true; CELLS];
    let mut out = Vec::new();
    for step in 0..steps {
        wave(step as f64 * H, &mut goals);
        let started = Instant::now();
        body.step(&goals, &on, H).unwrap();
        let took = started.elapsed();
        let (rows, d, q, _) = body.world().unwrap().last_problem(H);
        if rows == 0 {
            continue;
        }
        let (k, p, qn) = BodyWorld::normal_qp(rows, &d, &q);
        out.push((took, k, p, qn));
    }
    out
}

/// The ring at t = 0 beside a frictionless wall its lobes reach.
fn ring() -> Body {
    let text = "[[obstacle]]\nshape = \"box\"\ncenter = [0.63, 0]\nsize = [0.1, 1.0]\ncontact_friction = 0\n";
    let world = Arc::new(World::parse(std::path::Path::new("wall.toml"), text).unwrap());
    let mut body = Body::circle(CELLS, BodyConfig::default()).unwrap();
    body.set_world(world);
    body
}

fn clarabel_solve(k: usize, p: &[Vec<f64>], q: &[f64]) -> Duration {
    let p = CscMatrix::from(p);
    let a = CscMatrix::from(
        &(0..k)
            .map(|i| (0..k).map(|j| if i == j { -1.0 } else { 0.0 }).collect())
            .collect::<Vec<Vec<f64>>>(),
    );
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let started = Instant::now();
    let mut solver =
        DefaultSolver::new(&p, q, &a, &vec![0.0; k], &[NonnegativeConeT(k)], settings).unwrap();
    solver.solve();
    started.elapsed()
}

fn contact(c: &mut Criterion) {
    let problems = steps(1500);
    let n = problems.len() as u32;
    let pgs: Duration = problems.iter().map(|p| p.0).sum();
    let ipm: Duration = problems
        .iter()
        .map(|(_, k, p, q)| clarabel_solve(*k, p, q))
        .sum();
    let rows: usize = problems.iter().map(|p| p.1).sum();
    println!(
        "{n} contact solves ({:.1} contacts each): a whole body step with its PGS solve {:.1} us, \
clarabel's solve alone {:.1} us ({:.0}x)",
        rows as f64 / f64::from(n),
        (pgs / n).as_secs_f64() * 1e6,
        (ipm / n).as_secs_f64() * 1e6,
        ipm.as_secs_f64() / pgs.as_secs_f64()
    );
    let mut g = c.benchmark_group("contact");
    g.sample_size(10);
    g.bench_function(
        "36 cells against a wall, 1500 body steps, PGS inside",
        |b| {
            b.iter(|| {
                let mut body = ring();
                let mut goals = vec![0.0; CELLS];
                let on = vec![true; CELLS];
                for step in 0..1500 {
                    wave(step as f64 * H, &mut goals);
                    body.step(&goals, &on, H).unwrap();
                }
                body
            })
        },
    );
    g.bench_function("clarabel on the same contact problems", |b| {
        b.iter(|| {
            problems
                .iter()
                .map(|(_, k, p, q)| clarabel_solve(*k, p, q))
                .sum::<Duration>()
        })
    });
    g.finish();
}

criterion_group!(benches, contact);
criterion_main!(benches);
