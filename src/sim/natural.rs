//! The cable's natural (rest) curvature, carried along the cable from the
//! gripper by parallel transport, and the exact derivative of the bending
//! energy through that transport.
//!
//! `Dlo::rest_curvature = [k1, k2]` is the rest curvature vector (1/m) on
//! (d1, d2), the gripper frame's y and z axes at the grip. The frame is
//! carried along the current centreline edge by edge (the twist-free
//! Bishop frame): f_j = T(t_{j-1}, t_j) f_{j-1}, T the minimal rotation
//! taking one unit tangent onto the next, starting from the clamp's tangent
//! and (d1, d2). The rest binormal of the bending term at a node is then
//! r = 2 tan(kappa lbar / 2) / kappa * t x (k1 f1 + k2 f2) on the frame of the
//! node's edge nearer the grip (|r| = 2 tan(kappa lbar / 2): the discrete
//! binormal of an arc of curvature kappa over the node's Voronoi length).
//!
//! The frame is a function of the node positions: through it the bending
//! energy of a node depends on every edge between the grip and the node, a
//! dense coupling of the order of the natural curvature times the length
//! (about one for a 34 cm tail curved at 4 1/m). Differentiated exactly, it
//! leaves Newton with a banded Hessian converging only linearly (measured:
//! 40 iterations and more from straight); lagged and iterated to agreement
//! within an increment, the frame swings (30 rounds and more). So the
//! solver lags it once per increment: each increment's potential uses the
//! frame of the last equilibrium, fixed, and the frame follows the cable
//! from increment to increment (it turns little in one: at most the
//! increment's rotation of the tangents).

use nalgebra::Vector3;

use super::model::RodModel;

type V3 = Vector3<f64>;

/// The minimal rotation taking unit vector `a` onto unit vector `b`, applied to `d`.
pub(crate) fn transport(d: &V3, a: &V3, b: &V3) -> V3 {
    let c = a.dot(b);
    if c <= -1.0 + 1e-12 {
        return *d;
    }
    let k = a.cross(b);
    d * c + k.cross(d) + k * (k.dot(d) / (1.0 + c))
}

/// The natural curvature's binormals along the cable at one configuration.
/// Zero for a naturally straight cable.
#[derive(Clone, Debug, Default)]
pub(crate) struct RestFrame {
    /// Rest binormal per node (zero at the ends and the grip node).
    pub node: Vec<V3>,
    /// Rest binormals of the clamp half-cells: [before the grip, after it].
    pub clamp: [V3; 2],
}

/// 2 tan(kappa lbar / 2) / kappa: the rest binormal per unit of t x (k1 f1 + k2 f2).
fn scale(kappa: f64, lbar: f64) -> f64 {
    2.0 * (0.5 * kappa * lbar).tan() / kappa
}

impl RestFrame {
    /// The binormals of configuration `x`, the clamp's unit tangent
    /// `tangent` (toward increasing node index) and axes `d1`, `d2`. None for
    /// a zero-length edge.
    pub fn new(model: &RodModel, x: &[V3], tangent: &V3, d1: &V3, d2: &V3) -> Option<Self> {
        let n = model.segments();
        let g = model.grip_node;
        let [k1, k2] = model.dlo.rest_curvature;
        let kappa = (k1 * k1 + k2 * k2).sqrt();
        let mut rf = RestFrame { node: vec![V3::zeros(); n + 1], clamp: [V3::zeros(); 2] };
        if kappa == 0.0 {
            return Some(rf);
        }
        let binormal = |t: &V3, e1: &V3, e2: &V3, c: f64| t.cross(&(e1 * k1 + e2 * k2)) * c;
        if g < n {
            rf.clamp[1] = binormal(tangent, d1, d2, scale(kappa, 0.5 * model.rest_lengths[g]));
        }
        if g > 0 {
            rf.clamp[0] = binormal(tangent, d1, d2, scale(kappa, 0.5 * model.rest_lengths[g - 1]));
        }
        // Outward from the grip on each side; the node beyond each edge.
        for (edges, beyond) in Self::sides(n, g) {
            let (mut f1, mut f2, mut t_prev) = (*d1, *d2, *tangent);
            for (j, node) in edges.into_iter().zip(beyond) {
                let e = x[j + 1] - x[j];
                let l = e.norm();
                if !(l > 0.0) {
                    return None;
                }
                let t = e / l;
                f1 = transport(&f1, &t_prev, &t);
                f2 = transport(&f2, &t_prev, &t);
                t_prev = t;
                if node > 0 && node < n && node != g {
                    let lbar = 0.5 * (model.rest_lengths[node - 1] + model.rest_lengths[node]);
                    rf.node[node] = binormal(&t, &f1, &f2, scale(kappa, lbar));
                }
            }
        }
        Some(rf)
    }

    /// The two sides as (edges outward from the grip, the node beyond each).
    fn sides(n: usize, g: usize) -> [(Vec<usize>, Vec<usize>); 2] {
        [((g..n).collect(), (g + 1..=n).collect()), ((0..g).rev().collect(), (0..g).rev().collect())]
    }
}
