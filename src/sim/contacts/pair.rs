//! Contact pairs: a node's sphere or a segment's axis against a piece, and
//! their geometry at a configuration.

use nalgebra::{Point3, Vector3};

use crate::sim::env::Environment;

use super::{PairKey, PARALLEL_SIN2};

/// One pair as the solver tracks it during an increment.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pair {
    pub key: PairKey,
    /// The environment's edge (edge pairs).
    pub ends: [Vector3<f64>; 2],
    /// Penalty stiffness, N/m.
    pub stiffness: f64,
    /// The last known normal (for an axis that meets the edge exactly).
    pub normal: Vector3<f64>,
    /// Whether the pair touched at the last equilibrium.
    pub remembered: bool,
}

/// The geometry of a pair at a configuration.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PairGeometry {
    /// Distance from the cable's axis to the surface, m.
    pub distance: f64,
    /// Unit normal into free space (from the surface toward the axis).
    pub normal: Vector3<f64>,
    /// Closest point of the environment, m.
    pub surface: Vector3<f64>,
    /// Segment and parameter of the cable's closest point.
    pub segment: usize,
    pub t: f64,
    /// Weight of the pair's normal term (1 but for near-parallel edges).
    pub weight: f64,
    /// d weight / d (segment vector): the fade's gradient (edge pairs).
    pub weight_grad: Vector3<f64>,
    /// Whether the surface point is on an edge or vertex (not a face).
    pub rounded: bool,
    /// On an edge of a piece the node pair sees, its direction: the
    /// distance's Hessian there is (I - n n^T - e e^T) / d (zero at a vertex).
    pub edge: Option<Vector3<f64>>,
}

/// Closest points of segments [p0, p1] and [q0, q1]: parameters (s, u).
pub(super) fn segment_segment(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> (f64, f64) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    if a <= 0.0 && e <= 0.0 {
        return (0.0, 0.0);
    }
    if a <= 0.0 {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(&r);
    if e <= 0.0 {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    let mut s = if denom > 1e-14 * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.5 };
    let mut u = (b * s + f) / e;
    if u < 0.0 {
        u = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if u > 1.0 {
        u = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, u)
}

/// Where a node's material point sits: (segment, t), at its own end of a
/// segment.
pub(super) fn node_site(node: usize, n: usize) -> (usize, f64) {
    if node < n {
        (node, 0.0)
    } else {
        (n - 1, 1.0)
    }
}

impl Pair {
    /// The pair's geometry at `x`.
    pub fn geometry<E: Environment + ?Sized>(&self, env: &E, x: &[Vector3<f64>]) -> PairGeometry {
        let n = x.len() - 1;
        match self.key {
            PairKey::Node { node, piece } => {
                let p = env.piece_proximity(piece, &Point3::from(x[node]));
                let (segment, t) = node_site(node, n);
                PairGeometry {
                    distance: p.distance,
                    normal: p.normal,
                    surface: p.surface_point.coords,
                    segment,
                    t,
                    weight: 1.0,
                    weight_grad: Vector3::zeros(),
                    rounded: p.rounded,
                    edge: p.rounded.then_some(p.edge),
                }
            }
            PairKey::Edge { segment, .. } => {
                let (a, b) = (x[segment], x[segment + 1]);
                let [q0, q1] = self.ends;
                let (s, u) = segment_segment(&a, &b, &q0, &q1);
                let pc = a + (b - a) * s;
                let pe = q0 + (q1 - q0) * u;
                let w = pc - pe;
                let dist = w.norm();
                let normal = if dist > 1e-12 { w / dist } else { self.normal };
                // Fade by sin^2 of the angle between segment and edge.
                let d = b - a;
                let e = (q1 - q0).normalize();
                let ld = d.norm();
                let (weight, weight_grad) = if ld > 0.0 {
                    let dh = d / ld;
                    let cos = dh.dot(&e);
                    let c = 1.0 - cos * cos;
                    if c >= PARALLEL_SIN2 {
                        (1.0, Vector3::zeros())
                    } else {
                        let y = c / PARALLEL_SIN2;
                        let dw_dc = 6.0 * y * (1.0 - y) / PARALLEL_SIN2;
                        let dc_dd = (e - dh * cos) * (-2.0 * cos / ld);
                        (y * y * (3.0 - 2.0 * y), dc_dd * dw_dc)
                    }
                } else {
                    (0.0, Vector3::zeros())
                };
                PairGeometry {
                    distance: dist,
                    normal,
                    surface: pe,
                    segment,
                    t: s,
                    weight,
                    weight_grad,
                    rounded: true,
                    edge: None,
                }
            }
        }
    }

    /// The cable's closest-point parameter of an edge pair at `x`.
    pub(super) fn geometry_t(&self, x: &[Vector3<f64>]) -> f64 {
        match self.key {
            PairKey::Node { .. } => 0.0,
            PairKey::Edge { segment, .. } => {
                segment_segment(&x[segment], &x[segment + 1], &self.ends[0], &self.ends[1]).0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_segment_matches_a_dense_search() {
        let cases = [
            ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, -1.0, 0.3], [0.5, 1.0, 0.3]),
            ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, -1.0, 0.3], [2.0, 1.0, 0.3]),
            ([0.0, 0.0, 0.0], [1.0, 0.2, 0.0], [-0.5, 0.5, 0.1], [0.3, 0.4, 0.9]),
            ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.2, 0.1, 0.0], [0.8, 0.1, 0.0]),
        ];
        for (p0, p1, q0, q1) in cases {
            let (p0, p1, q0, q1) =
                (Vector3::from(p0), Vector3::from(p1), Vector3::from(q0), Vector3::from(q1));
            let (s, u) = segment_segment(&p0, &p1, &q0, &q1);
            let d = ((p0 + (p1 - p0) * s) - (q0 + (q1 - q0) * u)).norm();
            let mut best = f64::INFINITY;
            for a in 0..=400 {
                for b in 0..=400 {
                    let (sa, ub) = (a as f64 / 400.0, b as f64 / 400.0);
                    best = best.min(((p0 + (p1 - p0) * sa) - (q0 + (q1 - q0) * ub)).norm());
                }
            }
            assert!(d <= best + 1e-12 && d >= best - 1e-4, "{d} vs {best}");
        }
    }
}
