use std::path::Path;
use std::sync::Arc;

use super::*;
use crate::body::{Body, BodyConfig, Friction};

fn parse(text: &str) -> Result<World, WorldFileError> {
    World::parse(Path::new("w.toml"), text)
}

/// The error's line and message.
fn refused(text: &str) -> (usize, String) {
    let e = parse(text).expect_err("refused");
    (e.line(), e.to_string())
}

#[test]
fn every_key_of_the_issue_reads() {
    let w = parse(
        r#"
[[obstacle]]
shape = "circle"
center = [0.7, 0.0]
radius = 0.1
[[obstacle]]
shape = "box"
center = [0.0, 2.0]
size = [0.2, 1.0]
angle_deg = 30.0
movable = true
mass = 0.5
friction = 0.4
[[obstacle]]
shape = "polygon"
points = [[2, 0], [3, 0], [3, 1], [2.5, 0.2], [2, 1]]
[[patch]]
points = [[-1, -1], [0, -1], [0, 1], [-1, 1]]
friction = "coulomb"
coefficient = 0.8
[slope]
angle_deg = 3.0
direction_deg = 90.0
[light]
position = [2.0, 0.0]
intensity = 1.0
falloff = "linear"
"#,
    )
    .unwrap();
    assert_eq!(w.obstacles.len(), 3);
    assert_eq!(
        w.obstacles[1].movable,
        Some(Movable {
            mass: 0.5,
            friction: 0.4
        })
    );
    assert_eq!(w.obstacles[1].line, 6);
    assert_eq!(w.patches[0].friction, Friction::Coulomb);
    assert!(w.patch_at(Point2::new(-0.5, 0.0)).is_some());
    assert!(w.patch_at(Point2::new(0.5, 0.0)).is_none());
    assert!((w.slope.unwrap().angle - 3f64.to_radians()).abs() < 1e-15);
    assert_eq!(w.light.unwrap().falloff, Falloff::Linear);
    assert!(w.moves_body());
}

#[test]
fn an_empty_world_and_a_light_alone_do_not_move_the_body() {
    assert!(!parse("").unwrap().moves_body());
    assert!(!parse("[light]\ndirection_deg = 90\n").unwrap().moves_body());
    assert!(!parse("[slope]\nangle_deg = 0\n").unwrap().moves_body());
}

#[test]
fn a_file_that_does_not_parse_names_its_line() {
    let (line, msg) = refused("[[obstacle]]\nshape = \"circle\"\nradius = = 0.1\n");
    assert_eq!(line, 3, "{msg}");
    assert!(msg.starts_with("w.toml:3:"), "{msg}");
}

#[test]
fn an_unknown_key_is_named_with_its_line() {
    let (line, msg) = refused(
        "[[obstacle]]\nshape = \"circle\"\ncenter = [1, 0]\nradius = 0.1\ncolour = \"red\"\n",
    );
    assert_eq!(line, 5, "{msg}");
    assert!(msg.contains("colour"), "{msg}");
    let (line, msg) = refused("[weather]\nrain = 1\n");
    assert_eq!(line, 1, "{msg}");
    assert!(msg.contains("weather"), "{msg}");
}

#[test]
fn an_out_of_range_value_is_named_with_its_line_and_bound() {
    let (line, msg) = refused("[[obstacle]]\nshape = \"circle\"\ncenter = [1, 0]\nradius = -0.1\n");
    assert_eq!(line, 4, "{msg}");
    assert!(
        msg.contains("obstacle[0].radius") && msg.contains("> 0"),
        "{msg}"
    );
    let (line, msg) = refused("\n[slope]\nangle_deg = 75\n");
    assert_eq!(line, 3, "{msg}");
    assert!(msg.contains("slope.angle_deg"), "{msg}");
    let (_, msg) = refused("[[obstacle]]\nshape = \"star\"\n");
    assert!(msg.contains("obstacle[0].shape"), "{msg}");
}

#[test]
fn a_polygon_needs_three_points() {
    let (line, msg) = refused("[[obstacle]]\nshape = \"polygon\"\npoints = [[0, 0], [1, 0]]\n");
    assert_eq!(line, 3, "{msg}");
    assert!(
        msg.contains("obstacle[0].points") && msg.contains("2 points"),
        "{msg}"
    );
}

#[test]
fn a_negative_patch_coefficient_is_refused() {
    let (line, msg) = refused(
        "[[patch]]\npoints = [[0, 0], [1, 0], [1, 1]]\nfriction = \"viscous\"\ncoefficient = -2\n",
    );
    assert_eq!(line, 4, "{msg}");
    assert!(msg.contains("patch[0].coefficient"), "{msg}");
}

#[test]
fn an_obstacle_on_the_ring_at_the_start_is_refused_by_its_line() {
    let w = parse("[[obstacle]]\nshape = \"circle\"\ncenter = [3, 0]\nradius = 0.1\n\n[[obstacle]]\nshape = \"box\"\ncenter = [0.57, 0]\nsize = [0.1, 0.1]\n").unwrap();
    let body = Body::circle(36, BodyConfig::default()).unwrap();
    let e = w.check_clear_of(body.positions()).unwrap_err();
    assert_eq!(e.line(), 6, "{e}");
    assert!(e.to_string().contains("obstacle[1]"), "{e}");
    // A peg inside the ring, clear of the links, is fine.
    let peg = parse("[[obstacle]]\nshape = \"circle\"\ncenter = [0, 0]\nradius = 0.2\n").unwrap();
    peg.check_clear_of(body.positions()).unwrap();
}

/// Goals of a 3-lobe wave travelling round a 36-cell ring at time `t`.
fn wave(t: f64, goals: &mut [f64]) {
    let n = goals.len();
    for (i, g) in goals.iter_mut().enumerate() {
        let x = std::f64::consts::TAU * 3.0 * i as f64 / n as f64;
        *g = std::f64::consts::TAU / n as f64 + 0.1 + 0.3 * (x - 0.7 * t).cos();
    }
}

fn centroid(b: &Body) -> Point2<f64> {
    let s = b
        .positions()
        .iter()
        .fold(Vector2::zeros(), |a, p| a + p.coords);
    Point2::from(s / b.len() as f64)
}

/// The centroid's displacement over 10 s (after 2 s of settling) of a
/// ring under `goals_at` in `world` (none: flat floor).
fn drift(world: Option<Arc<World>>, moving: bool) -> Vector2<f64> {
    let mut body = Body::circle(36, BodyConfig::default()).unwrap();
    if let Some(w) = world {
        body.set_world(w);
    }
    let mut goals = vec![std::f64::consts::TAU / 36.0; 36];
    let on = vec![true; 36];
    let mut c0 = centroid(&body);
    for step in 0..1200 {
        if step == 200 {
            c0 = centroid(&body);
        }
        if moving {
            wave(step as f64 * 0.01, &mut goals);
        }
        body.step(&goals, &on, 0.01).unwrap();
    }
    centroid(&body) - c0
}

/// Under viscous friction the weight's pull is balanced by the drag of
/// every cell: v = m g sin(angle) / (c l), whatever the shape does. With a
/// travelling wave the drift is measured against the same wave on the flat
/// (whose own drift is the compliant step's closure correction).
#[test]
fn a_slope_moves_the_centroid_downhill_at_the_closed_form_rate() {
    let cfg = BodyConfig::default();
    // A far peg puts the flat floor in the compliant model too.
    let peg = "[[obstacle]]\nshape = \"circle\"\ncenter = [50, 0]\nradius = 0.1\n";
    let w = Arc::new(
        parse(&format!(
            "{peg}[slope]\nangle_deg = 3\ndirection_deg = 30\n"
        ))
        .unwrap(),
    );
    let flat = Arc::new(parse(peg).unwrap());
    let rate = cfg.mass_per_cell * cfg.gravity * 3f64.to_radians().sin()
        / (cfg.viscous_coeff * cfg.link_length);
    let dir = Vector2::new(30f64.to_radians().cos(), 30f64.to_radians().sin());
    for (moving, tol) in [(false, 1e-9), (true, 1e-2)] {
        let d = (drift(Some(w.clone()), moving) - drift(Some(flat.clone()), moving)) / 10.0;
        let (along, across) = (d.dot(&dir), d.perp(&dir));
        assert!(
            (along / rate - 1.0).abs() < tol,
            "moving {moving}: {along} against {rate}"
        );
        assert!(
            across.abs() < tol * rate,
            "moving {moving}: across {across}"
        );
    }
}

/// The ring grows lobes against a wall: the contacts hold it out.
#[test]
fn a_wall_holds_the_links_out() {
    let w = Arc::new(
        parse("[[obstacle]]\nshape = \"box\"\ncenter = [0.63, 0]\nsize = [0.1, 1.0]\n").unwrap(),
    );
    let mut body = Body::circle(36, BodyConfig::default()).unwrap();
    body.set_world(w);
    let mut goals = vec![0.0; 36];
    let on = vec![true; 36];
    for step in 0..1500 {
        wave(step as f64 * 0.01, &mut goals);
        body.step(&goals, &on, 0.01).unwrap();
    }
    let s = body.world().unwrap().stats().clone();
    assert!(s.contact_substeps > 100, "{s:?}");
    assert!(s.peak_force > 0.0, "{s:?}");
    assert!(s.max_penetration < 1e-3, "{s:?}");
    // No cell beyond the wall's face.
    for p in body.positions() {
        assert!(p.x < 0.58 + 1e-3, "{p}");
    }
}

/// A movable box in the way is pushed; a fixed one is not.
#[test]
fn a_movable_box_is_pushed() {
    let w = Arc::new(
        parse("[[obstacle]]\nshape = \"box\"\ncenter = [0.64, 0]\nsize = [0.1, 0.3]\nmovable = true\nmass = 0.2\nfriction = 1.0\n")
            .unwrap(),
    );
    let mut body = Body::circle(36, BodyConfig::default()).unwrap();
    body.set_world(w);
    let mut goals = vec![0.0; 36];
    let on = vec![true; 36];
    for step in 0..1500 {
        wave(step as f64 * 0.01, &mut goals);
        body.step(&goals, &on, 0.01).unwrap();
    }
    let bw = body.world().unwrap();
    let moved = bw.displacements().next().unwrap();
    assert!(moved > 1e-3, "moved {moved}");
    assert!(bw.stats().max_penetration < 1e-3, "{:?}", bw.stats());
}

/// A viscous patch under the whole ring sets its drag: the slope's drift
/// follows the patch's coefficient, not the floor's.
#[test]
fn a_patch_sets_the_friction_of_the_points_inside() {
    let cfg = BodyConfig::default();
    let w = Arc::new(
        parse("[[patch]]\npoints = [[-5, -5], [5, -5], [5, 5], [-5, 5]]\nfriction = \"viscous\"\ncoefficient = 250\n[slope]\nangle_deg = 3\n")
            .unwrap(),
    );
    let rate =
        cfg.mass_per_cell * cfg.gravity * 3f64.to_radians().sin() / (250.0 * cfg.link_length);
    let d = drift(Some(w), false) / 10.0;
    assert!((d.x / rate - 1.0).abs() < 1e-9, "{} against {rate}", d.x);
    assert!(d.y.abs() < 1e-9 * rate);
    // A Coulomb patch on a gentle slope holds a ring at rest, but for the
    // IRLS regularisation's creep: pull / f x eps_speed = tan(3 deg) / 0.8 x 1e-4 m/s.
    let w = Arc::new(
        parse("[[patch]]\npoints = [[-5, -5], [5, -5], [5, 5], [-5, 5]]\nfriction = \"coulomb\"\ncoefficient = 0.8\n[slope]\nangle_deg = 3\n")
            .unwrap(),
    );
    let creep = 3f64.to_radians().tan() / 0.8 * cfg.coulomb_eps_speed;
    let d = drift(Some(w), false) / 10.0;
    assert!((d.norm() / creep - 1.0).abs() < 1e-6, "{d} against {creep}");
}

#[test]
fn a_slope_the_ring_would_slide_down_under_coulomb_is_refused() {
    let w = parse("[slope]\nangle_deg = 30\n").unwrap();
    let coulomb = BodyConfig {
        friction: Friction::Coulomb,
        ..BodyConfig::default()
    };
    let e = w.check_body(&coulomb).unwrap_err();
    assert_eq!(e.line(), 2);
    assert!(e.to_string().contains("slides from 25.1"), "{e}");
    w.check_body(&BodyConfig::default()).unwrap();
}

/// Without friction between link and wall the contact problem is the QP
/// `min 1/2 l^T D l + q^T l, l >= 0`: PGS agrees with clarabel's interior
/// point solution on every contact solve of a ring against a wall.
#[test]
fn the_contact_solve_is_clarabels_qp_solution() {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    };
    let w = Arc::new(
        parse("[[obstacle]]\nshape = \"box\"\ncenter = [0.63, 0]\nsize = [0.1, 1.0]\ncontact_friction = 0\n").unwrap(),
    );
    let mut body = Body::circle(36, BodyConfig::default()).unwrap();
    body.set_world(w);
    let mut goals = vec![0.0; 36];
    let on = vec![true; 36];
    let (mut compared, mut worst) = (0, 0.0f64);
    for step in 0..1500 {
        wave(step as f64 * 0.01, &mut goals);
        body.step(&goals, &on, 0.01).unwrap();
        let (rows, d, q, lambda) = body.world().unwrap().last_problem(0.01);
        if rows == 0 {
            continue;
        }
        // The normal rows (the tangential ones are held at 0 by mu = 0).
        let (k, p, qn) = crate::body::BodyWorld::normal_qp(rows, &d, &q);
        let p = CscMatrix::from(&p);
        let a = CscMatrix::from(
            &(0..k)
                .map(|i| {
                    (0..k)
                        .map(|j| if i == j { -1.0 } else { 0.0 })
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>(),
        );
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-12,
            tol_gap_rel: 1e-12,
            tol_feas: 1e-12,
            ..DefaultSettings::default()
        };
        let mut solver =
            DefaultSolver::new(&p, &qn, &a, &vec![0.0; k], &[NonnegativeConeT(k)], settings)
                .unwrap();
        solver.solve();
        assert!(matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ));
        for i in 0..k {
            // Newtons: clarabel's interior point leaves about 1e-9 N on a
            // contact PGS holds at exactly 0.
            worst = worst.max((lambda[2 * i] - solver.solution.x[i]).abs());
            assert_eq!(lambda[2 * i + 1], 0.0);
        }
        compared += 1;
    }
    assert!(compared > 100, "{compared} contact solves");
    assert!(worst < 1e-6, "PGS against clarabel: {worst:e} N");
    eprintln!("{compared} contact solves, largest difference {worst:e} N");
}
