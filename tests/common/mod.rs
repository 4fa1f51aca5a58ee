//! Independent references and analytic environments shared by the simulator
//! tests. Nothing here calls the simulator's own solver.
#![allow(dead_code)]

use dlonet::sim::{Environment, Proximity};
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

/// theta'' = (q (L - s) + p) cos(theta) / EI, theta(0) = 0, theta'(L) = 0.
fn shoot(l: f64, ei: f64, q: f64, p: f64, m0: f64, steps: usize) -> [f64; 4] {
    let h = l / steps as f64;
    let f = |s: f64, y: [f64; 4]| -> [f64; 4] {
        [y[1], (q * (l - s) + p) * y[0].cos() / ei, y[0].cos(), y[0].sin()]
    };
    let mut y = [0.0, m0, 0.0, 0.0];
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
    let steps = 4000;
    let bound = 1.05 * (q.abs() * l * l / 2.0 + p_down.abs() * l) / ei + 1e-9;
    let (mut lo, mut hi) = (-bound, bound);
    let f_lo = shoot(l, ei, q, p_down, lo, steps)[1];
    assert!(f_lo <= 0.0, "bracket");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if shoot(l, ei, q, p_down, mid, steps)[1] <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-15 * bound {
            break;
        }
    }
    let m0 = 0.5 * (lo + hi);
    let y = shoot(l, ei, q, p_down, m0, steps);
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

impl Environment for Solids {
    fn segment_proximity(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        for (piece, c) in self.pieces.iter().enumerate() {
            let (t, cp, d, n) = segment_to_convex(c, &a.coords, &b.coords);
            if d <= max_dist {
                out.push(Proximity { t, surface_point: Point3::from(cp), normal: n, distance: d, piece });
            }
        }
    }

    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        for (piece, c) in self.pieces.iter().enumerate() {
            let (cp, d, n) = c.closest(&p.coords);
            if d <= max_dist {
                out.push(Proximity {
                    t: 0.0,
                    surface_point: Point3::from(cp),
                    normal: n,
                    distance: d,
                    piece,
                });
            }
        }
    }

    fn contains_point(&self, p: &Point3<f64>) -> bool {
        self.pieces.iter().any(|c| c.contains(&p.coords, 0.0))
    }
}
