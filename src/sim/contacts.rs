//! Contact and friction terms of the incremental potential (DESIGN §4).
//!
//! A contact is a *pair*: a node's sphere against a piece of the
//! environment (point-face, point-edge, point-vertex in one: the exact
//! distance to a convex piece is continuously differentiable outside it),
//! or a segment's axis against a convex edge of a piece (a cable lying
//! across an edge between its nodes). Each pair's normal term is the
//! penalty k/2 (r - d)^2 on the capsule's penetration, d the exact distance
//! of its axis from the surface, queried from the environment at every
//! evaluation: the potential is one function of the node positions,
//! whatever the line search tries, and no contact plane is ever stale.
//!
//! Friction is Coulomb's law as a stick spring about an anchor capped at
//! mu lambda (a Huber potential: quadratic up to the limit, then linear),
//! with the normal force lambda, the tangent plane and the material point
//! of the contact *lagged*: fixed for a whole Newton solve, so that the
//! friction term is a potential too (Li et al. 2020, "Incremental Potential
//! Contact"). The solver then updates them from the solution and solves
//! again until they agree ([`Pairs::update_lag`]). The anchor carries the
//! spring's stretch from the last equilibrium (return mapping at commit):
//! a stuck contact holds exactly, with no creep under a steady load, so the
//! friction angle of a cable on an incline is mu's exactly.
//!
//! A segment-edge pair counts where a node pair does not see the edge: its
//! weight fades smoothly to zero as the segment turns parallel to the edge
//! (where the nodes lie as close to the edge as any point between them, and
//! where the segment-segment distance stops being differentiable). Near a
//! node both kinds may hold the same point of the cable; that changes the
//! penetration under a load, never the force, which equilibrium decides.

use nalgebra::{Matrix3, Point3, Vector3};

use super::banded::BandedMatrix;
use super::env::{EdgeCandidate, Environment, Proximity};
use super::model::RodModel;
use super::state::{Contact, FrictionState};

/// A segment-edge pair has full weight above this angle between the
/// segment and the edge (sin^2 of 5 degrees): below it, a cable segment of
/// length l touching the edge at its middle has its nodes within
/// (l/2 sin a)^2 / (2 r) of the edge's distance, under 1 % of the radius
/// for a segment up to four radii long.
const PARALLEL_SIN2: f64 = 0.007_596;

/// Which part of the cable touches which piece.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum PairKey {
    /// Node `node`'s sphere against piece `piece`.
    Node { node: usize, piece: usize },
    /// Segment `segment`'s axis against edge `edge` of piece `piece`.
    Edge { segment: usize, piece: usize, edge: usize },
}

/// What a pair remembers from the last equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PairMemory {
    pub key: PairKey,
    /// The environment's edge (edge pairs).
    pub ends: [Vector3<f64>; 2],
    /// Penalty stiffness (normal and tangential), N/m.
    pub stiffness: f64,
    /// Normal force, N.
    pub normal_force: f64,
    /// Unit normal into free space.
    pub normal: Vector3<f64>,
    /// Contact parameter along the segment (edge pairs).
    pub t: f64,
    /// Stretch of the friction spring (tangential), m.
    pub spring: Vector3<f64>,
    /// Whether friction held it in place.
    pub stick: bool,
}

/// One pair as the solver tracks it during an increment.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pair {
    pub key: PairKey,
    /// The environment's edge (edge pairs).
    pub ends: [Vector3<f64>; 2],
    pub stiffness: f64,
    /// Lagged contact parameter along the segment (node pairs: the node's
    /// own end of its segment).
    pub t: f64,
    /// Lagged normal: the friction's tangent plane is normal to it.
    pub normal: Vector3<f64>,
    /// Lagged normal force, N.
    pub normal_force: f64,
    /// Friction anchor: where the material point would be with no
    /// tangential force, m (fixed during a Newton solve).
    pub anchor: Vector3<f64>,
    /// Spring stretch inherited from the last equilibrium, m.
    pub spring0: Vector3<f64>,
    /// Whether the pair was stuck at the last equilibrium (None: new).
    pub was_stick: Option<bool>,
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
    /// The distance's curvature across the normal (a node pair on an edge
    /// or vertex): the Hessian of the distance is (I - n n^T - e e^T) / d,
    /// e the edge direction (zero at a vertex).
    pub edge: Option<Vector3<f64>>,
}

/// Closest points of segments [p0, p1] and [q0, q1]: parameters (s, u).
fn segment_segment(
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

/// Huber friction about the anchor: (energy, force magnitude along the
/// slip direction, stuck) for slip `slip` (m), stiffness `k` (N/m) and
/// limit `mu_n` (N).
#[inline]
pub(crate) fn friction_potential(slip: f64, k: f64, mu_n: f64) -> (f64, f64, bool) {
    if k * slip <= mu_n {
        (0.5 * k * slip * slip, k * slip, true)
    } else {
        (mu_n * slip - mu_n * mu_n / (2.0 * k), mu_n, false)
    }
}

fn add_pair_blocks(h: &mut BandedMatrix, i: usize, j: usize, wi: f64, wj: f64, m: &Matrix3<f64>) {
    // Adds (w w^T) (x) m over nodes i < j with weights wi, wj.
    h.add_block(i, i, &(m * (wi * wi)));
    h.add_block(j, j, &(m * (wj * wj)));
    h.add_block(j, i, &(m * (wi * wj)));
}

/// Where a pair's material point sits: (segment, t) with node pairs at
/// their own end of a segment.
fn node_site(node: usize, n: usize) -> (usize, f64) {
    if node < n {
        (node, 0.0)
    } else {
        (n - 1, 1.0)
    }
}

impl Pair {
    fn site(&self, n: usize) -> (usize, f64) {
        match self.key {
            PairKey::Node { node, .. } => node_site(node, n),
            PairKey::Edge { segment, .. } => (segment, self.t),
        }
    }

    /// Material point of the cable at the lagged site.
    pub fn material_point(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let (j, t) = self.site(x.len() - 1);
        x[j] * (1.0 - t) + x[j + 1] * t
    }

    /// Tangential displacement from the anchor in the lagged plane, m.
    pub fn slip_vector(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let d = self.material_point(x) - self.anchor;
        d - self.normal * self.normal.dot(&d)
    }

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
}

/// The contact pairs of one increment and the environment queries that
/// find them.
#[derive(Clone, Debug, Default)]
pub(crate) struct Pairs {
    pub list: Vec<Pair>,
    /// Node positions when the list was built.
    pub built_at: Vec<Vector3<f64>>,
    /// Per node: distance to the nearest piece when the list was built
    /// (infinite when there is none), m.
    pub clearance: Vec<f64>,
    prox: Vec<Proximity>,
    edges: Vec<EdgeCandidate>,
    /// Normal forces of the lagging rounds: lagged (solved with), and
    /// measured from the solution, this round and the one before.
    lam_in: Vec<f64>,
    lam_out: Vec<f64>,
    lam_prev: Vec<(f64, f64)>,
}

/// How far beyond contact a pair is listed, m: the nodes may move this far
/// from where the list was built before it must be rebuilt.
pub(crate) const LIST_MARGIN: f64 = 5e-3;

impl Pairs {
    /// Lists every pair within the radius plus [`LIST_MARGIN`] at `x`,
    /// keeping the lagged state of pairs already listed and taking the
    /// memory of the last equilibrium for new ones. `x_start` (the last
    /// equilibrium) places new anchors.
    pub fn build<E: Environment + ?Sized>(
        &mut self,
        env: &E,
        model: &RodModel,
        memory: &[PairMemory],
        x: &[Vector3<f64>],
        x_start: &[Vector3<f64>],
    ) {
        let r = model.dlo.radius;
        let reach = r + LIST_MARGIN;
        let n = model.segments();
        let old = std::mem::take(&mut self.list);
        self.built_at.clear();
        self.built_at.extend_from_slice(x);
        self.clearance.clear();
        let mut list = Vec::with_capacity(old.len() + 4);
        for (i, xi) in x.iter().enumerate() {
            let xi = Point3::from(*xi);
            self.clearance.push(env.clearance(&xi));
            self.prox.clear();
            env.point_proximity(&xi, reach, &mut self.prox);
            for p in &self.prox {
                if p.distance.is_finite() && p.normal.iter().all(|v| v.is_finite()) {
                    let key = PairKey::Node { node: i, piece: p.piece };
                    list.push(self.make(key, [Vector3::zeros(); 2], p.normal, node_site(i, n).1, &old, memory));
                }
            }
        }
        for j in 0..n {
            self.edges.clear();
            env.edges_near(&Point3::from(x[j]), &Point3::from(x[j + 1]), reach, &mut self.edges);
            for e in &self.edges {
                let (s, u) = segment_segment(&x[j], &x[j + 1], &e.ends[0], &e.ends[1]);
                let w = (x[j] + (x[j + 1] - x[j]) * s) - (e.ends[0] + (e.ends[1] - e.ends[0]) * u);
                let dist = w.norm();
                if dist <= reach && dist.is_finite() {
                    let key = PairKey::Edge { segment: j, piece: e.piece, edge: e.edge };
                    let normal = if dist > 1e-12 { w / dist } else { Vector3::z() };
                    list.push(self.make(key, e.ends, normal, s, &old, memory));
                }
            }
        }
        // Pairs listed before, and pairs remembered from the last
        // equilibrium, stay listed even if they moved away: their lagged
        // friction is part of the potential until the next update.
        for o in &old {
            if !list.iter().any(|p| p.key == o.key) {
                list.push(*o);
            }
        }
        for m in memory {
            if !list.iter().any(|p| p.key == m.key) {
                list.push(self.make(m.key, m.ends, m.normal, m.t, &old, memory));
            }
        }
        for p in list.iter_mut() {
            if !old.iter().any(|o| o.key == p.key) {
                p.anchor = p.material_point(x_start) - p.spring0;
            }
        }
        self.list = list;
        self.lam_prev.clear();
        self.lam_in.clear();
        self.lam_in.extend(self.list.iter().map(|p| p.normal_force));
    }

    fn make(
        &self,
        key: PairKey,
        ends: [Vector3<f64>; 2],
        normal: Vector3<f64>,
        t: f64,
        old: &[Pair],
        memory: &[PairMemory],
    ) -> Pair {
        if let Some(o) = old.iter().find(|o| o.key == key) {
            return *o;
        }
        let mut p = Pair {
            key,
            ends,
            stiffness: 0.0,
            t,
            normal,
            normal_force: 0.0,
            anchor: Vector3::zeros(),
            spring0: Vector3::zeros(),
            was_stick: None,
        };
        if let Some(m) = memory.iter().find(|m| m.key == key) {
            p.stiffness = m.stiffness;
            p.normal_force = m.normal_force;
            p.normal = m.normal;
            if matches!(key, PairKey::Edge { .. }) {
                p.t = m.t;
            }
            p.spring0 = m.spring - m.normal * m.normal.dot(&m.spring);
            p.was_stick = Some(m.stick);
        }
        p
    }

    /// Gives every pair without a stiffness the model's.
    pub fn default_stiffness(&mut self, k: f64) {
        for p in self.list.iter_mut().filter(|p| p.stiffness == 0.0) {
            p.stiffness = k;
        }
    }

    /// The largest distance a node has moved since the list was built, m.
    pub fn moved(&self, x: &[Vector3<f64>]) -> f64 {
        x.iter().zip(&self.built_at).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
    }

    /// Contact and friction energy (J) at `x`, adding their gradient and
    /// (Gauss-Newton) Hessian when asked. None when a number is not finite.
    pub fn energy<E: Environment + ?Sized>(
        &self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        mut grad: Option<&mut [Vector3<f64>]>,
        mut hessian: Option<&mut BandedMatrix>,
    ) -> Option<(f64, f64)> {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        let (mut e_contact, mut e_friction) = (0.0, 0.0);
        for p in &self.list {
            let k = p.stiffness;
            let g = p.geometry(env, x);
            let pen = r - g.distance;
            if pen > 0.0 && g.weight > 0.0 {
                if !(g.distance.is_finite() && g.normal.iter().all(|v| v.is_finite())) {
                    return None;
                }
                let phi = 0.5 * k * pen * pen;
                e_contact += g.weight * phi;
                let (j, w0, w1) = (g.segment, 1.0 - g.t, g.t);
                if let Some(gr) = grad.as_deref_mut() {
                    let f = g.normal * (-g.weight * k * pen);
                    gr[j] += f * w0 + g.weight_grad * (-phi);
                    gr[j + 1] += f * w1 + g.weight_grad * phi;
                }
                if let Some(h) = hessian.as_deref_mut() {
                    let mut nn = g.normal * g.normal.transpose() * (g.weight * k);
                    if let Some(e) = g.edge {
                        // The normal turns as the node moves round an edge or
                        // vertex: the penalty's curvature, -k pen Hess(d).
                        let across = Matrix3::identity() - g.normal * g.normal.transpose() - e * e.transpose();
                        nn -= across * (k * pen / g.distance.max(1e-3 * r));
                    }
                    if g.t <= 0.0 {
                        h.add_block(j, j, &nn);
                    } else if g.t >= 1.0 {
                        h.add_block(j + 1, j + 1, &nn);
                    } else {
                        add_pair_blocks(h, j, j + 1, w0, w1, &nn);
                    }
                }
            }
            let mu_n = mu * p.normal_force;
            if mu_n > 0.0 {
                let s = p.slip_vector(x);
                let slip = s.norm();
                let (e, fmag, stick) = friction_potential(slip, k, mu_n);
                e_friction += e;
                let (j, t) = p.site(x.len() - 1);
                let (w0, w1) = (1.0 - t, t);
                let plane = Matrix3::identity() - p.normal * p.normal.transpose();
                let hf = if slip > 0.0 {
                    let dir = s / slip;
                    if let Some(gr) = grad.as_deref_mut() {
                        gr[j] += dir * (fmag * w0);
                        gr[j + 1] += dir * (fmag * w1);
                    }
                    if stick {
                        plane * k
                    } else {
                        (plane - dir * dir.transpose()) * (mu_n / slip)
                    }
                } else {
                    plane * k
                };
                if let Some(h) = hessian.as_deref_mut() {
                    add_pair_blocks(h, j, j + 1, w0, w1, &hf);
                }
            }
        }
        (e_contact.is_finite() && e_friction.is_finite()).then_some((e_contact, e_friction))
    }

    /// The friction force on the cable of pair `p` at `x` (N, world).
    fn friction_force(p: &Pair, mu: f64, x: &[Vector3<f64>]) -> (Vector3<f64>, bool, Vector3<f64>) {
        let s = p.slip_vector(x);
        let slip = s.norm();
        let (_, fmag, stick) = friction_potential(slip, p.stiffness, mu * p.normal_force);
        let dir = if slip > 0.0 { s / slip } else { Vector3::zeros() };
        (-dir * fmag, stick, s)
    }

    /// Updates every pair's lagged normal force, normal and contact point
    /// from the solution `x`, the anchors from `x_start`, and stiffens pairs
    /// that penetrate more than 1 % of the radius. Returns whether the
    /// solution disagrees with the lagged potential it solved: some pair's
    /// friction force, recomputed with the solution's own normal force,
    /// normal and contact point, differs by more than `tol` (N) or 0.1 % of
    /// its Coulomb limit (mu itself is known to no better), or a stiffness
    /// changed. With `land`, a pair made during this increment is anchored
    /// where the solution has it (see `increment::Attempt::Snap`).
    ///
    /// The normal forces are updated by a secant step over the last two
    /// rounds rather than taken as they come: a pushed end's normal force
    /// depends on its own friction (through the cable's bending; an end
    /// wedged in a corner, strongly), and plain substitution can converge by
    /// as little as a few per cent per round. `accelerate` is false for the
    /// first update of an increment, whose solve also had other lagged
    /// quantities to settle.
    pub fn update_lag<E: Environment + ?Sized>(
        &mut self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        x_start: &[Vector3<f64>],
        tol: f64,
        accelerate: bool,
        land: bool,
    ) -> bool {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        let mut changed = false;
        if !accelerate {
            self.lam_prev.clear();
        }
        self.lam_out.clear();
        for p in self.list.iter_mut() {
            let g = p.geometry(env, x);
            let pen = (r - g.distance).max(0.0);
            let lam_out = g.weight * p.stiffness * pen;
            let (before, _, _) = Self::friction_force(p, mu, x);
            let mut solved = *p;
            solved.normal_force = lam_out;
            if pen > 0.0 {
                solved.normal = g.normal;
                if matches!(p.key, PairKey::Edge { .. }) {
                    solved.t = g.t;
                }
            }
            solved.anchor = if land && p.was_stick.is_none() {
                // A contact made during a snap: anchored where it landed.
                solved.material_point(x)
            } else {
                solved.material_point(x_start) - (p.spring0 - solved.normal * solved.normal.dot(&p.spring0))
            };
            let (after, _, _) = Self::friction_force(&solved, mu, x);
            if (after - before).norm() > tol.max(1e-3 * mu * lam_out.max(p.normal_force)) {
                if std::env::var_os("DLONET_TRACE3").is_some() {
                    eprintln!("      disagree {:?}: dF {:.3e} lam in {:.3e} out {:.3e} before {:?} after {:?}", p.key, (after - before).norm(), p.normal_force, lam_out, before.as_slice(), after.as_slice());
                }
                changed = true;
            }
            if pen > 0.01 * r {
                solved.stiffness *= (pen / (0.004 * r)).clamp(2.0, 100.0);
                changed = true;
            }
            self.lam_out.push(lam_out);
            *p = solved;
        }
        // A secant step on the normal forces: the slope rho of the map from
        // the lagged normal forces to the solution's, estimated over the
        // last two rounds, and the fixed point of that linear map,
        // lambda_in + (lambda_out - lambda_in) / (1 - rho).
        if self.lam_prev.len() == self.list.len() {
            let (mut num, mut den) = (0.0, 0.0);
            for k in 0..self.list.len() {
                let d_in = self.lam_in[k] - self.lam_prev[k].0;
                let d_out = self.lam_out[k] - self.lam_prev[k].1;
                num += d_in * d_out;
                den += d_in * d_in;
            }
            if den > 0.0 {
                // rho < 0 (the forces swing) damps: lambda_in plus a fraction
                // 1 / (1 - rho) of the change; 0 < rho <= 0.9 extrapolates, at
                // most tenfold.
                let rho = (num / den).clamp(-100.0, 0.9);
                for (k, p) in self.list.iter_mut().enumerate() {
                    if self.lam_out[k] > 0.0 {
                        let step = self.lam_out[k] - self.lam_in[k];
                        p.normal_force = (self.lam_in[k] + step / (1.0 - rho)).max(0.0);
                    }
                }
            }
        }
        if std::env::var_os("DLONET_TRACE2").is_some() {
            for (k, p) in self.list.iter().enumerate() {
                if self.lam_out[k] > 0.0 || self.lam_in[k] > 0.0 {
                    eprintln!("      pair {:?}: in {:.6e} out {:.6e} next {:.6e}", p.key, self.lam_in[k], self.lam_out[k], p.normal_force);
                }
            }
        }
        self.lam_prev.clear();
        self.lam_prev.extend(self.lam_in.iter().zip(&self.lam_out).map(|(a, b)| (*a, *b)));
        self.lam_in.clear();
        self.lam_in.extend(self.list.iter().map(|p| p.normal_force));
        changed
    }

    /// The contacts at `x` (those that touch), and the memory to keep.
    /// Also returns whether a contact was made, lost or started to slip,
    /// and the deepest penetration (m).
    pub fn contacts<E: Environment + ?Sized>(
        &self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        previous: &[PairMemory],
        contacts: &mut Vec<Contact>,
        memory: &mut Vec<PairMemory>,
    ) -> (bool, f64) {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        contacts.clear();
        memory.clear();
        let mut event = false;
        let mut deepest: f64 = 0.0;
        for p in &self.list {
            let g = p.geometry(env, x);
            let pen = r - g.distance;
            if !(pen > 0.0 && g.weight > 0.0) {
                continue;
            }
            let normal_force = g.weight * p.stiffness * pen;
            let (force, stick, s) = Self::friction_force(p, mu, x);
            let friction = if stick && mu > 0.0 { FrictionState::Stick } else { FrictionState::Slip };
            // Return mapping: a sliding contact's spring stays at the limit.
            let limit = mu * normal_force / p.stiffness;
            let spring = if s.norm() > limit && s.norm() > 0.0 { s * (limit / s.norm()) } else { s };
            event |= match p.was_stick {
                None => true,
                Some(was) => was && friction == FrictionState::Slip,
            };
            deepest = deepest.max(pen);
            contacts.push(Contact {
                segment: g.segment,
                t: g.t,
                piece: match p.key {
                    PairKey::Node { piece, .. } | PairKey::Edge { piece, .. } => piece,
                },
                surface_point: Point3::from(g.surface),
                normal: g.normal,
                rounded: g.rounded,
                normal_force,
                friction_force: force,
                friction,
                penetration: pen,
                spring,
                stiffness: p.stiffness,
            });
            memory.push(PairMemory {
                key: p.key,
                ends: p.ends,
                stiffness: p.stiffness,
                normal_force,
                normal: g.normal,
                t: g.t,
                spring,
                stick: friction == FrictionState::Stick,
            });
        }
        // A contact of the last equilibrium with no successor: lost.
        event |= previous.iter().any(|m| !memory.iter().any(|k| k.key == m.key));
        (event, deepest)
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
            let (p0, p1, q0, q1) = (Vector3::from(p0), Vector3::from(p1), Vector3::from(q0), Vector3::from(q1));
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

    #[test]
    fn friction_is_a_spring_then_coulomb() {
        let (e, f, stick) = friction_potential(1e-6, 1e4, 0.1);
        assert!(stick && (f - 1e-2).abs() < 1e-15 && (e - 0.5e-8).abs() < 1e-20);
        let (_, f, stick) = friction_potential(1e-3, 1e4, 0.1);
        assert!(!stick && f == 0.1);
    }
}
