//! The obstacles as parry shapes, and the contacts of a link with them.
//!
//! Each obstacle is a shape in its own frame (a ball, a cuboid, a convex
//! polygon, or a compound of the ear-clipped triangles of a non-convex
//! polygon) at a pose: its centre (the area centroid of a polygon) and
//! turn. The fixed obstacles sit in one BVH, so a link asks only those
//! whose boxes its own box (grown by the contact margin) meets; the
//! movable ones, which move, are asked directly.

use nalgebra::{Point2, Vector2};
use parry2d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::partitioning::{Bvh, BvhBuildStrategy};
use parry2d_f64::query;
use parry2d_f64::shape::{Segment, SharedShape};

use super::{Obstacle, Shape};

/// One contact between a link and an obstacle, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// The link.
    pub link: usize,
    /// The obstacle.
    pub obstacle: usize,
    /// The point on the link, m.
    pub point: Point2<f64>,
    /// Unit normal from the obstacle towards the link.
    pub normal: Vector2<f64>,
    /// Signed distance, m: > 0 apart, < 0 the depth of penetration.
    pub gap: f64,
}

/// The obstacles' shapes, poses at t = 0 and broad phase.
#[derive(Debug, Clone)]
pub struct Geometry {
    shapes: Vec<SharedShape>,
    start: Vec<Pose>,
    /// Squared radius of gyration of each footprint about its centre, m^2.
    gyration: Vec<f64>,
    fixed: Vec<usize>,
    movable: Vec<usize>,
    bvh: Bvh,
}

fn v(p: Point2<f64>) -> Vector {
    Vector::new(p.x, p.y)
}

impl Geometry {
    /// The geometry of `obstacles` (checked: polygons simple, with area).
    pub fn new(obstacles: &[Obstacle]) -> Geometry {
        let mut shapes = Vec::with_capacity(obstacles.len());
        let mut start = Vec::with_capacity(obstacles.len());
        let mut gyration = Vec::with_capacity(obstacles.len());
        for o in obstacles {
            let (shape, pose) = match &o.shape {
                Shape::Circle { center, radius } => (
                    SharedShape::ball(*radius),
                    Pose::translation(center.x, center.y),
                ),
                Shape::Box {
                    center,
                    size,
                    angle,
                } => (
                    SharedShape::cuboid(size.x / 2.0, size.y / 2.0),
                    Pose::new(v(*center), *angle),
                ),
                Shape::Polygon { points } => {
                    let c = centroid(points);
                    let local: Vec<Point2<f64>> =
                        points.iter().map(|p| Point2::from(p - c)).collect();
                    (polygon(&local), Pose::translation(c.x, c.y))
                }
            };
            let mp = shape.mass_properties(1.0);
            let g = if mp.inv_mass > 0.0 {
                let com = mp.local_com;
                mp.principal_inertia() * mp.inv_mass + com.dot(com)
            } else {
                0.0
            };
            gyration.push(g);
            shapes.push(shape);
            start.push(pose);
        }
        let fixed: Vec<usize> = (0..obstacles.len())
            .filter(|&i| obstacles[i].movable.is_none())
            .collect();
        let movable = (0..obstacles.len())
            .filter(|&i| obstacles[i].movable.is_some())
            .collect();
        let boxes: Vec<Aabb> = fixed
            .iter()
            .map(|&i| shapes[i].compute_aabb(&start[i]))
            .collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &boxes);
        Geometry {
            shapes,
            start,
            gyration,
            fixed,
            movable,
            bvh,
        }
    }

    /// Each obstacle's pose at t = 0: (x, y, turn) of its centre.
    pub fn start_poses(&self) -> Vec<[f64; 3]> {
        self.start
            .iter()
            .map(|p| [p.translation.x, p.translation.y, p.rotation.angle()])
            .collect()
    }

    /// Squared radius of gyration of obstacle `i`'s footprint, m^2.
    pub fn gyration(&self, i: usize) -> f64 {
        self.gyration[i]
    }

    /// The first obstacle (at its pose at t = 0) the segment `a`-`b` meets.
    pub(super) fn first_overlap(&self, a: Point2<f64>, b: Point2<f64>) -> Option<usize> {
        let seg = Segment::new(v(a), v(b));
        let mut hit = None;
        self.candidates(a, b, 0.0, &self.start_poses(), |i| {
            let overlaps = query::intersection_test(
                &Pose::IDENTITY,
                &seg,
                &self.start[i],
                self.shapes[i].as_ref(),
            )
            .map_or(true, |x| x.intersecting);
            if overlaps && hit.is_none_or(|h| i < h) {
                hit = Some(i);
            }
        });
        hit
    }

    /// Calls `f` with every obstacle whose box meets the segment's box
    /// grown by `margin`: fixed ones from the BVH, movable ones at
    /// `poses` (x, y, turn per obstacle).
    fn candidates(
        &self,
        a: Point2<f64>,
        b: Point2<f64>,
        margin: f64,
        poses: &[[f64; 3]],
        mut f: impl FnMut(usize),
    ) {
        let lo = Vector::new(a.x.min(b.x) - margin, a.y.min(b.y) - margin);
        let hi = Vector::new(a.x.max(b.x) + margin, a.y.max(b.y) + margin);
        let bb = Aabb::new(lo, hi);
        for leaf in self.bvh.intersect_aabb(&bb) {
            f(self.fixed[leaf as usize]);
        }
        for &i in &self.movable {
            if self.shapes[i].compute_aabb(&pose(poses[i])).intersects(&bb) {
                f(i);
            }
        }
    }

    /// Appends to `out` the contact of link `link` (from `a` to `b`) with
    /// every obstacle closer than `margin`, the obstacles at `poses`.
    pub fn link_contacts(
        &self,
        link: usize,
        a: Point2<f64>,
        b: Point2<f64>,
        margin: f64,
        poses: &[[f64; 3]],
        out: &mut Vec<ContactPoint>,
    ) {
        let seg = Segment::new(v(a), v(b));
        self.candidates(a, b, margin, poses, |i| {
            let at = pose(poses[i]);
            if let Ok(Some(c)) =
                query::contact(&Pose::IDENTITY, &seg, &at, self.shapes[i].as_ref(), margin)
            {
                // A contact at the link's far end is the next link's, at
                // its start: one row per point keeps the contacts' matrix
                // regular.
                let ab = seg.b - seg.a;
                let t = (c.point1 - seg.a).dot(ab) / ab.length_squared().max(1e-300);
                if t > 1.0 - 1e-9 {
                    return;
                }
                out.push(ContactPoint {
                    link,
                    obstacle: i,
                    point: Point2::new(c.point1.x, c.point1.y),
                    normal: Vector2::new(-c.normal1.x, -c.normal1.y),
                    gap: c.dist,
                });
            }
        });
    }
}

/// A pose from (x, y, turn).
fn pose(p: [f64; 3]) -> Pose {
    Pose::new(Vector::new(p[0], p[1]), p[2])
}

/// Whether `p` is inside the simple polygon `poly`.
pub(super) fn inside(poly: &[Point2<f64>], p: Point2<f64>) -> bool {
    // Crossings of a ray towards +x (even-odd rule).
    let n = poly.len();
    let mut c = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                c = !c;
            }
        }
    }
    c
}

/// The area centroid of a simple polygon.
fn centroid(p: &[Point2<f64>]) -> Point2<f64> {
    let n = p.len();
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (u, w) = (p[i], p[(i + 1) % n]);
        let c = u.x * w.y - w.x * u.y;
        a += c;
        cx += (u.x + w.x) * c;
        cy += (u.y + w.y) * c;
    }
    Point2::new(cx / (3.0 * a), cy / (3.0 * a))
}

/// The shape of a counter-clockwise simple polygon: itself when convex,
/// else the compound of its ear-clipped triangles.
fn polygon(p: &[Point2<f64>]) -> SharedShape {
    let pts: Vec<Vector> = p.iter().map(|&q| v(q)).collect();
    if is_convex(p) {
        if let Some(s) = SharedShape::convex_polyline(pts.clone()) {
            return s;
        }
    }
    let parts = ear_clip(p)
        .into_iter()
        .map(|[a, b, c]| {
            (
                Pose::IDENTITY,
                SharedShape::triangle(pts[a], pts[b], pts[c]),
            )
        })
        .collect();
    SharedShape::compound(parts)
}

fn cross(o: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a - o).perp(&(b - o))
}

fn is_convex(p: &[Point2<f64>]) -> bool {
    let n = p.len();
    (0..n).all(|i| cross(p[i], p[(i + 1) % n], p[(i + 2) % n]) >= 0.0)
}

/// Ear clipping of a counter-clockwise simple polygon into n - 2
/// triangles (O(n^3) at worst; outlines are short).
fn ear_clip(p: &[Point2<f64>]) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    let mut out = Vec::with_capacity(p.len().saturating_sub(2));
    while idx.len() > 3 {
        let m = idx.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            cross(p[a], p[b], p[c]) > 0.0
                && idx.iter().all(|&q| {
                    q == a
                        || q == b
                        || q == c
                        || !(cross(p[a], p[b], p[q]) >= 0.0
                            && cross(p[b], p[c], p[q]) >= 0.0
                            && cross(p[c], p[a], p[q]) >= 0.0)
                })
        });
        // A simple polygon always has an ear; degenerate input ends here.
        let Some(k) = ear else { break };
        out.push([idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]]);
        idx.remove(k);
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}
