//! Independent references and analytic environments shared by the simulator
//! tests. Nothing here calls the simulator's own solver.
#![allow(dead_code)]

use dlonet::scene::{Scene, SolidShape};
use dlonet::sim::{EdgeCandidate, Environment, Proximity, RodModel, StepReport, StepStatus};
use nalgebra::{Point3, Vector3};

/// The planar elastica of a cantilever clamped horizontally at the origin,
/// loaded by a uniform weight `q` (N/m, downward) and a vertical tip force
/// `p_down` (N, downward; negative pushes up): the exact (inextensible
/// Euler-Bernoulli) large-deflection solution, by shooting on the root
/// curvature with RK4 and bisection.
#[derive(Clone, Copy, Debug)]
pub struct Elastica {
    /// Tip position (x, z), m.
    pub tip: (f64, f64),
    /// Root curvature theta'(0), 1/m (the root moment is EI theta'(0)).
    pub root_curvature: f64,
    /// Tip angle, rad.
    pub tip_angle: f64,
}

/// theta'' = V(s) cos(theta) / EI, theta(0) = 0, theta'(L) = 0, where V(s)
/// is the downward shear: the load carried beyond s (tip force included).
fn shoot(l: f64, ei: f64, theta0: f64, shear: &dyn Fn(f64) -> f64, m0: f64, steps: usize) -> [f64; 4] {
    let h = l / steps as f64;
    let f = |s: f64, y: [f64; 4]| -> [f64; 4] { [y[1], shear(s) * y[0].cos() / ei, y[0].cos(), y[0].sin()] };
    let mut y = [theta0, m0, 0.0, 0.0];
    for k in 0..steps {
        let s = k as f64 * h;
        let k1 = f(s, y);
        let y2: [f64; 4] = std::array::from_fn(|i| y[i] + 0.5 * h * k1[i]);
        let k2 = f(s + 0.5 * h, y2);
        let y3: [f64; 4] = std::array::from_fn(|i| y[i] + 0.5 * h * k2[i]);
        let k3 = f(s + 0.5 * h, y3);
        let y4: [f64; 4] = std::array::from_fn(|i| y[i] + h * k3[i]);
        let k4 = f(s + h, y4);
        for i in 0..4 {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    y
}

pub fn elastica(l: f64, ei: f64, q: f64, p_down: f64) -> Elastica {
    let bound = 1.05 * (q.abs() * l * l / 2.0 + p_down.abs() * l) / ei + 1e-9;
    elastica_with_shear(l, ei, bound, &|s| q * (l - s) + p_down)
}

/// The same clamped elastica for any distributed load, given by its shear
/// `shear(s)` (N, downward: the load carried between s and the tip, tip force
/// included). `bound` bounds |theta'(0)| (1/m): at least |max shear| L / EI.
pub fn elastica_with_shear(l: f64, ei: f64, bound: f64, shear: &dyn Fn(f64) -> f64) -> Elastica {
    elastica_inclined(l, ei, 0.0, bound, shear)
}

/// The same with the clamp inclined at `theta0` (rad, positive up) to the
/// horizontal; the loads stay vertical.
pub fn elastica_inclined(l: f64, ei: f64, theta0: f64, bound: f64, shear: &dyn Fn(f64) -> f64) -> Elastica {
    let steps = 4000;
    let (mut lo, mut hi) = (-bound, bound);
    let f_lo = shoot(l, ei, theta0, shear, lo, steps)[1];
    assert!(f_lo <= 0.0, "bracket");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if shoot(l, ei, theta0, shear, mid, steps)[1] <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-15 * bound {
            break;
        }
    }
    let m0 = 0.5 * (lo + hi);
    let y = shoot(l, ei, theta0, shear, m0, steps);
    Elastica { tip: (y[2], y[3]), root_curvature: m0, tip_angle: y[0] }
}

/// A solid half-space {x : n.(x - p) <= 0}, i.e. free space on the side the
/// unit normal `n` points to.
#[derive(Clone, Copy, Debug)]
pub struct HalfSpace {
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
}

impl HalfSpace {
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>) -> Self {
        HalfSpace { point, normal: normal.normalize() }
    }
    pub fn signed(&self, x: &Vector3<f64>) -> f64 {
        self.normal.dot(&(x - self.point))
    }
}

/// A convex solid as the intersection of half-spaces (a box, a wedge, an
/// edge as two half-planes). Exact distance from outside by projecting onto
/// each face, each edge (pair of faces) and vertex (triple) and keeping the
/// nearest feasible one: independent of any collision library.
#[derive(Clone, Debug)]
pub struct Convex {
    pub faces: Vec<HalfSpace>,
}

impl Convex {
    /// Whether a separated closest point at distance `d` with normal `n` lies
    /// on an edge or a vertex (no face has that normal).
    pub fn is_rounded(&self, d: f64, n: &Vector3<f64>) -> bool {
        d > 0.0 && !self.faces.iter().any(|f| f.normal.dot(n) > 1.0 - 1e-9)
    }

    pub fn contains(&self, x: &Vector3<f64>, tol: f64) -> bool {
        self.faces.iter().all(|f| f.signed(x) <= tol)
    }

    /// Closest point of the solid to `x` (x itself when inside) and the
    /// signed distance (negative inside: minus the depth below the nearest face).
    pub fn closest(&self, x: &Vector3<f64>) -> (Vector3<f64>, f64, Vector3<f64>) {
        let tol = 1e-12;
        if self.contains(x, 0.0) {
            let (k, f) = self
                .faces
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.signed(x).total_cmp(&b.1.signed(x)))
                .expect("faces");
            let _ = k;
            let d = f.signed(x);
            return (x - f.normal * d, d, f.normal);
        }
        let mut best: Option<(Vector3<f64>, f64)> = None;
        let mut consider = |c: Vector3<f64>| {
            if self.contains(&c, 1e-9) {
                let d = (x - c).norm();
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((c, d));
                }
            }
        };
        let m = self.faces.len();
        for i in 0..m {
            let f = &self.faces[i];
            consider(x - f.normal * f.signed(x));
            for j in (i + 1)..m {
                let g = &self.faces[j];
                // Closest point of the line f ∩ g to x.
                let dir = f.normal.cross(&g.normal);
                if dir.norm() < tol {
                    continue;
                }
                if let Some(p0) = solve3(
                    [f.normal, g.normal, dir],
                    [f.normal.dot(&f.point), g.normal.dot(&g.point), dir.dot(x)],
                ) {
                    consider(p0);
                }
                for k in (j + 1)..m {
                    let h = &self.faces[k];
                    if let Some(v) = solve3(
                        [f.normal, g.normal, h.normal],
                        [f.normal.dot(&f.point), g.normal.dot(&g.point), h.normal.dot(&h.point)],
                    ) {
                        consider(v);
                    }
                }
            }
        }
        let (c, d) = best.expect("non-empty convex solid");
        (c, d, (x - c) / d)
    }
}

fn solve3(rows: [Vector3<f64>; 3], rhs: [f64; 3]) -> Option<Vector3<f64>> {
    let m = nalgebra::Matrix3::from_rows(&[rows[0].transpose(), rows[1].transpose(), rows[2].transpose()]);
    let inv = m.try_inverse()?;
    Some(inv * Vector3::new(rhs[0], rhs[1], rhs[2]))
}

/// A union of convex solids, each one piece.
#[derive(Clone, Debug)]
pub struct Solids {
    pub pieces: Vec<Convex>,
}

impl Solids {
    pub fn floor() -> Self {
        Solids { pieces: vec![Convex { faces: vec![HalfSpace::new(Vector3::zeros(), Vector3::z())] }] }
    }

    /// A scene's box and convex solids as intersections of the half-spaces
    /// of their boundary polygons: the scene's geometry without parry.
    pub fn from_scene(scene: &Scene) -> Self {
        let pieces = scene
            .solids()
            .iter()
            .map(|s| {
                assert!(!matches!(s.shape, SolidShape::Mesh), "convex solids only");
                let faces = s
                    .polygons
                    .iter()
                    .map(|p| HalfSpace::new(s.vertices[p.vertices[0]].coords, p.normal))
                    .collect();
                Convex { faces }
            })
            .collect();
        Solids { pieces }
    }

    /// Deepest penetration of any capsule (segment [x_j, x_j+1] of radius
    /// `radius`) into any piece, m (0 when none touches).
    pub fn max_penetration(&self, nodes: &[Vector3<f64>], radius: f64) -> f64 {
        let mut worst: f64 = 0.0;
        for w in nodes.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let len = (b - a).norm();
            for c in &self.pieces {
                // The distance is 1-Lipschitz along the segment: a cheap
                // lower bound from the ends skips far pieces.
                let (da, db) = (c.closest(a).1, c.closest(b).1);
                if 0.5 * (da + db - len) > radius {
                    continue;
                }
                let (_, _, d, _) = segment_to_convex(c, a, b);
                worst = worst.max(radius - d);
            }
        }
        worst
    }
}

/// Largest relative error of a segment length against its rest length.
pub fn max_length_error(model: &RodModel, nodes: &[Vector3<f64>]) -> f64 {
    model
        .rest_lengths
        .iter()
        .enumerate()
        .map(|(j, l)| ((nodes[j + 1] - nodes[j]).norm() / l - 1.0).abs())
        .fold(0.0, f64::max)
}

/// The check every contact test makes after every step: the step converged,
/// no capsule penetrates more than 2 % of the radius (measured here against
/// the half-space geometry, and as the solver saw it at every internal
/// increment), segment lengths are within 0.1 % of rest and add up to the
/// cable's length.
pub fn check_step(solids: &Solids, model: &RodModel, report: &StepReport, label: &str) {
    assert_eq!(
        report.status,
        StepStatus::Converged,
        "{label}: {:?} residual {}",
        report.status,
        report.residual
    );
    let r = model.dlo.radius;
    let pen = solids.max_penetration(&report.nodes, r);
    assert!(pen <= 0.02 * r, "{label}: penetration {pen:.3e} m > 2 % of the radius");
    assert!(
        report.max_penetration <= 0.02 * r,
        "{label}: penetration {:.3e} m during the step",
        report.max_penetration
    );
    let total: f64 = model.rest_lengths.iter().sum();
    assert!((total - model.dlo.length).abs() < 1e-12 * model.dlo.length);
    let strain = max_length_error(model, &report.nodes);
    assert!(strain <= 1e-3, "{label}: segment length error {strain:.3e}");
    assert!(report.max_strain <= 1e-3, "{label}: length error {:.3e} during the step", report.max_strain);
}

/// Distance from a segment to a convex piece: minimise over the segment
/// parameter by golden-section search on the (convex) distance function,
/// refined at both ends. Slow but independent.
fn segment_to_convex(
    c: &Convex,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
) -> (f64, Vector3<f64>, f64, Vector3<f64>) {
    if let [f] = c.faces.as_slice() {
        // A single half-space: the nearer end point (the start on a tie).
        let (da, db) = (f.signed(a), f.signed(b));
        let (t, p, d) = if db < da { (1.0, b, db) } else { (0.0, a, da) };
        return (t, p - f.normal * d, d, f.normal);
    }
    let dist = |t: f64| c.closest(&(a + (b - a) * t)).1;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let m1 = hi - r * (hi - lo);
        let m2 = lo + r * (hi - lo);
        if dist(m1) <= dist(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let mut t = 0.5 * (lo + hi);
    for cand in [0.0, 1.0] {
        if dist(cand) <= dist(t) + 1e-15 {
            t = cand;
        }
    }
    let p = a + (b - a) * t;
    let (cp, d, n) = c.closest(&p);
    (t, cp, d, n)
}

impl Solids {
    fn proximity(&self, piece: usize, p: &Vector3<f64>) -> Proximity {
        let c = &self.pieces[piece];
        let (cp, d, n) = c.closest(p);
        Proximity {
            piece,
            surface_point: Point3::from(cp),
            normal: n,
            distance: d,
            rounded: c.is_rounded(d, &n),
            // The half-spaces used as environments here meet no edge.
            edge: Vector3::zeros(),
        }
    }
}

/// The analytic solids as the simulator's environment, for tests whose
/// cable touches faces only (a half-space floor): no convex edges listed.
impl Environment for Solids {
    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        for piece in 0..self.pieces.len() {
            let q = self.proximity(piece, &p.coords);
            if q.distance <= max_dist {
                out.push(q);
            }
        }
    }

    fn piece_proximity(&self, piece: usize, p: &Point3<f64>) -> Proximity {
        self.proximity(piece, &p.coords)
    }

    fn edges_near(&self, _: &Point3<f64>, _: &Point3<f64>, _: f64, _: &mut Vec<EdgeCandidate>) {}

    fn contains_point(&self, p: &Point3<f64>) -> bool {
        self.pieces.iter().any(|c| c.contains(&p.coords, 0.0))
    }

    fn clearance(&self, p: &Point3<f64>) -> f64 {
        (0..self.pieces.len()).map(|i| self.proximity(i, &p.coords).distance).fold(f64::INFINITY, f64::min)
    }
}
