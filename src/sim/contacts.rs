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
//! Friction acts at a cable *site*: a node (all its pairs together: a node
//! in a corner touches two or three pieces) or a segment's point on an edge.
//! It is Coulomb's law as a stick spring about an anchor capped at
//! mu lambda (a Huber potential: quadratic up to the limit, then linear),
//! lambda the site's total normal force and the spring in the plane normal
//! to the resultant of its pairs' normal forces. In a right-angled corner
//! that is the wedge's own law (the end can slide only along the edge,
//! which lies in both faces, against mu (N1 + N2)); in a shallow corner it
//! keeps friction well defined where the split of the normal force between
//! two nearly parallel faces is not. The normal force, the tangent plane and
//! the material point are *lagged*: fixed for a whole Newton solve, so that
//! the friction term is a potential too (Li et al. 2020, "Incremental
//! Potential Contact"). The solver then updates them from the solution and
//! solves again until they agree ([`Pairs::update_lag`]). The anchor
//! carries the spring's stretch from the last equilibrium (return mapping
//! at commit): a stuck contact holds exactly, with no creep under a steady
//! load, so the friction angle of a cable on an incline is mu's exactly.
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

/// Lagged friction agrees with its solution when each site's friction
/// force changes by less than this fraction of its Coulomb limit: 1 % of
/// mu, which is known to far less (a cable's mu varies by tens of per cent
/// with its surface; the uncertainty model draws it from 0.2-0.5). The
/// friction angle on a flat support is exact whatever the fraction (its
/// normal force does not depend on friction).
pub(crate) const LAG_AGREEMENT: f64 = 1e-2;

/// ... or all sites' friction forces together by less than this fraction of
/// the cable's load scale (its weight): a contact just touching carries a
/// normal force of a few millinewtons, whose friction (a hundredth of the
/// weight moves the free stretch of paper_block's cable by a tenth of a
/// millimetre) no measurement or outcome here could resolve. (Summed: a
/// cable lying along a face has many such contacts, and together they hold
/// it.)
pub(crate) const LAG_FLOOR: f64 = 1e-2;

/// How far beyond contact a pair is listed, m: the nodes may move this far
/// from where the list was built before it must be rebuilt.
pub(crate) const LIST_MARGIN: f64 = 5e-3;

/// Which part of the cable touches which piece.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum PairKey {
    /// Node `node`'s sphere against piece `piece`.
    Node { node: usize, piece: usize },
    /// Segment `segment`'s axis against edge `edge` of piece `piece`.
    Edge { segment: usize, piece: usize, edge: usize },
}

/// Where on the cable friction acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SiteKey {
    /// A node, with all its pairs.
    Node(usize),
    /// A segment's point on one edge.
    Edge { segment: usize, piece: usize, edge: usize },
}

impl PairKey {
    fn site(&self) -> SiteKey {
        match *self {
            PairKey::Node { node, .. } => SiteKey::Node(node),
            PairKey::Edge { segment, piece, edge } => SiteKey::Edge { segment, piece, edge },
        }
    }

    fn piece(&self) -> usize {
        match *self {
            PairKey::Node { piece, .. } | PairKey::Edge { piece, .. } => piece,
        }
    }
}

/// What a pair remembers from the last equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PairMemory {
    pub key: PairKey,
    /// The environment's edge (edge pairs).
    pub ends: [Vector3<f64>; 2],
    /// Penalty stiffness, N/m.
    pub stiffness: f64,
    /// Unit normal into free space.
    pub normal: Vector3<f64>,
}

/// What a friction site remembers from the last equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SiteMemory {
    pub key: SiteKey,
    /// Normal force of its pairs, N.
    pub normal_force: f64,
    /// The friction's plane normal.
    pub normal: Vector3<f64>,
    /// Contact parameter along the segment (edge sites).
    pub t: f64,
    /// Stretch of the friction spring (tangential), m.
    pub spring: Vector3<f64>,
    /// Whether friction held it in place.
    pub stick: bool,
}

/// The contacts of the last equilibrium.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct ContactMemory {
    pub pairs: Vec<PairMemory>,
    pub sites: Vec<SiteMemory>,
}

impl ContactMemory {
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.sites.clear();
    }
}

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

/// One friction site during an increment; its lagged quantities are fixed
/// during a Newton solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Site {
    pub key: SiteKey,
    /// Lagged contact parameter along the segment (node sites: the node's
    /// own end of its segment).
    pub t: f64,
    /// Lagged normal of the friction's plane.
    pub normal: Vector3<f64>,
    /// Lagged normal force, N.
    pub normal_force: f64,
    /// Stick stiffness, N/m.
    pub stiffness: f64,
    /// Where the material point would be with no tangential force, m.
    pub anchor: Vector3<f64>,
    /// Spring stretch inherited from the last equilibrium, m.
    pub spring0: Vector3<f64>,
    /// Whether the site was stuck at the last equilibrium (None: new).
    pub was_stick: Option<bool>,
    /// A site made during a snap has been anchored where it landed.
    pub landed: bool,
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
fn segment_segment(p0: &Vector3<f64>, p1: &Vector3<f64>, q0: &Vector3<f64>, q1: &Vector3<f64>) -> (f64, f64) {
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

/// Where a node's material point sits: (segment, t), at its own end of a
/// segment.
fn node_site(node: usize, n: usize) -> (usize, f64) {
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
}

impl Site {
    fn point(&self, x: &[Vector3<f64>]) -> (usize, f64) {
        match self.key {
            SiteKey::Node(node) => node_site(node, x.len() - 1),
            SiteKey::Edge { segment, .. } => (segment, self.t),
        }
    }

    /// Material point of the cable at the lagged site.
    pub fn material_point(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let (j, t) = self.point(x);
        x[j] * (1.0 - t) + x[j + 1] * t
    }

    /// Tangential displacement from the anchor in the lagged plane, m.
    pub fn slip_vector(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let d = self.material_point(x) - self.anchor;
        d - self.normal * self.normal.dot(&d)
    }

    /// The anchor for the lagged plane and material point: the material
    /// point at the increment's start less the inherited stretch.
    fn anchor_from(&self, x_start: &[Vector3<f64>]) -> Vector3<f64> {
        self.material_point(x_start) - (self.spring0 - self.normal * self.normal.dot(&self.spring0))
    }

    /// The friction force on the cable at `x` (N), whether it sticks, and
    /// the spring's stretch.
    fn force(&self, mu: f64, x: &[Vector3<f64>]) -> (Vector3<f64>, bool, Vector3<f64>) {
        let s = self.slip_vector(x);
        let slip = s.norm();
        let (_, fmag, stick) = friction_potential(slip, self.stiffness, mu * self.normal_force);
        let dir = if slip > 0.0 { s / slip } else { Vector3::zeros() };
        (-dir * fmag, stick, s)
    }
}

/// The contact pairs and friction sites of one increment, and the
/// environment queries that find them.
#[derive(Clone, Debug, Default)]
pub(crate) struct Pairs {
    pub list: Vec<Pair>,
    pub sites: Vec<Site>,
    /// Node positions when the list was built.
    pub built_at: Vec<Vector3<f64>>,
    /// Per node: distance to the nearest piece when the list was built
    /// (infinite when there is none), m.
    pub clearance: Vec<f64>,
    prox: Vec<Proximity>,
    edges: Vec<EdgeCandidate>,
    /// Per site, the normal forces of the last two lagging rounds: lagged
    /// (solved with) and measured from the solution.
    lam_in: Vec<f64>,
    lam_out: Vec<f64>,
    lam_prev: Vec<(f64, f64)>,
}

/// A site's normal force, plane normal and contact parameter measured from
/// its pairs' geometry.
struct Measured {
    normal_force: f64,
    normal: Vector3<f64>,
    t: f64,
    /// How many of the site's pairs touch.
    touching: usize,
}

impl Pairs {
    /// Starts an increment: forgets the lists of any earlier attempt.
    pub fn clear(&mut self) {
        self.list.clear();
        self.sites.clear();
    }

    /// Lists every pair within the radius plus [`LIST_MARGIN`] at `x`, and
    /// their sites, keeping what is already listed (pairs, and sites with
    /// their lagged state) and taking the memory of the last equilibrium
    /// for the rest. `x_start` (the last equilibrium) places new anchors.
    pub fn build<E: Environment + ?Sized>(
        &mut self,
        env: &E,
        model: &RodModel,
        memory: &ContactMemory,
        x: &[Vector3<f64>],
        x_start: &[Vector3<f64>],
    ) {
        let r = model.dlo.radius;
        let reach = r + LIST_MARGIN;
        let n = model.segments();
        self.built_at.clear();
        self.built_at.extend_from_slice(x);
        self.clearance.clear();
        let add = |list: &mut Vec<Pair>, key: PairKey, ends: [Vector3<f64>; 2], normal: Vector3<f64>| {
            if list.iter().any(|p| p.key == key) {
                return;
            }
            let mut p = Pair { key, ends, stiffness: model.contact_stiffness, normal, remembered: false };
            if let Some(m) = memory.pairs.iter().find(|m| m.key == key) {
                p.stiffness = m.stiffness;
                p.normal = m.normal;
                p.remembered = true;
            }
            list.push(p);
        };
        let mut list = std::mem::take(&mut self.list);
        for m in &memory.pairs {
            add(&mut list, m.key, m.ends, m.normal);
        }
        for (i, xi) in x.iter().enumerate() {
            let xi = Point3::from(*xi);
            self.clearance.push(env.clearance(&xi));
            self.prox.clear();
            env.point_proximity(&xi, reach, &mut self.prox);
            for p in &self.prox {
                if p.distance.is_finite() && p.normal.iter().all(|v| v.is_finite()) {
                    add(
                        &mut list,
                        PairKey::Node { node: i, piece: p.piece },
                        [Vector3::zeros(); 2],
                        p.normal,
                    );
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
                    let normal = if dist > 1e-12 { w / dist } else { Vector3::z() };
                    add(
                        &mut list,
                        PairKey::Edge { segment: j, piece: e.piece, edge: e.edge },
                        e.ends,
                        normal,
                    );
                }
            }
        }
        // A site for every pair, from memory where there is one.
        for p in &list {
            let key = p.key.site();
            if self.sites.iter().any(|s| s.key == key) {
                continue;
            }
            let t = match p.key {
                PairKey::Node { node, .. } => node_site(node, n).1,
                PairKey::Edge { .. } => p.geometry_t(x),
            };
            let mut site = Site {
                key,
                t,
                normal: p.normal,
                normal_force: 0.0,
                stiffness: p.stiffness,
                anchor: Vector3::zeros(),
                spring0: Vector3::zeros(),
                was_stick: None,
                landed: false,
            };
            if let Some(m) = memory.sites.iter().find(|m| m.key == key) {
                site.t = if matches!(key, SiteKey::Edge { .. }) { m.t } else { t };
                site.normal = m.normal;
                site.normal_force = m.normal_force;
                site.spring0 = m.spring - m.normal * m.normal.dot(&m.spring);
                site.was_stick = Some(m.stick);
            }
            site.anchor = site.anchor_from(x_start);
            self.sites.push(site);
        }
        self.list = list;
        self.lam_prev.clear();
        self.lam_in.clear();
        self.lam_in.extend(self.sites.iter().map(|s| s.normal_force));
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
            if !(pen > 0.0 && g.weight > 0.0) {
                continue;
            }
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
        for s in &self.sites {
            let mu_n = mu * s.normal_force;
            if !(mu_n > 0.0) {
                continue;
            }
            let u = s.slip_vector(x);
            let slip = u.norm();
            let (e, fmag, stick) = friction_potential(slip, s.stiffness, mu_n);
            e_friction += e;
            let (j, t) = s.point(x);
            let (w0, w1) = (1.0 - t, t);
            let plane = Matrix3::identity() - s.normal * s.normal.transpose();
            let hf = if slip > 0.0 {
                let dir = u / slip;
                if let Some(gr) = grad.as_deref_mut() {
                    gr[j] += dir * (fmag * w0);
                    gr[j + 1] += dir * (fmag * w1);
                }
                if stick {
                    plane * s.stiffness
                } else {
                    (plane - dir * dir.transpose()) * (mu_n / slip)
                }
            } else {
                plane * s.stiffness
            };
            if let Some(h) = hessian.as_deref_mut() {
                add_pair_blocks(h, j, j + 1, w0, w1, &hf);
            }
        }
        (e_contact.is_finite() && e_friction.is_finite()).then_some((e_contact, e_friction))
    }

    /// Each site's normal force, plane normal and contact parameter at `x`,
    /// from its pairs: the sum of their normal forces, the direction of
    /// their resultant.
    fn measure<E: Environment + ?Sized>(
        &self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
    ) -> Vec<Measured> {
        let r = model.dlo.radius;
        let mut out: Vec<Measured> = self
            .sites
            .iter()
            .map(|s| Measured { normal_force: 0.0, normal: Vector3::zeros(), t: s.t, touching: 0 })
            .collect();
        for p in &self.list {
            let g = p.geometry(env, x);
            let pen = r - g.distance;
            if !(pen > 0.0 && g.weight > 0.0) {
                continue;
            }
            let Some(k) = self.sites.iter().position(|s| s.key == p.key.site()) else { continue };
            let f = g.weight * p.stiffness * pen;
            out[k].normal_force += f;
            out[k].normal += g.normal * f;
            out[k].touching += 1;
            if matches!(p.key, PairKey::Edge { .. }) {
                out[k].t = g.t;
            }
        }
        for (m, s) in out.iter_mut().zip(&self.sites) {
            let l = m.normal.norm();
            m.normal = if l > 0.0 { m.normal / l } else { s.normal };
        }
        out
    }

    /// Updates every site's lagged normal force, plane normal and contact
    /// point from the solution `x`, the anchors from `x_start`, and
    /// stiffens pairs that penetrate more than 1 % of the radius. Returns
    /// whether the solution disagrees with the lagged potential it solved:
    /// some site's friction force, recomputed with the solution's own
    /// normal force, plane and contact point, differs by more than
    /// [`LAG_AGREEMENT`] of its Coulomb limit while all sites' together
    /// change by more than [`LAG_FLOOR`] of the cable's load scale, or a
    /// stiffness changed. With `land`, a site made during this increment is
    /// anchored where the solution first has it touch (see
    /// `increment::Attempt::Snap`).
    ///
    /// The normal forces are updated by a secant step over the last two
    /// rounds rather than taken as they come: a pushed end's normal force
    /// depends on its own friction (through the cable's bending; an end
    /// wedged in a corner, strongly), and plain substitution can converge by
    /// as little as a few per cent per round, or swing. `accelerate` is
    /// false for the first update of an increment, whose solve started from
    /// the predictor.
    #[allow(clippy::too_many_arguments)]
    pub fn update_lag<E: Environment + ?Sized>(
        &mut self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        x_start: &[Vector3<f64>],
        accelerate: bool,
        land: bool,
    ) -> bool {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        let floor = LAG_FLOOR * model.force_scale;
        let mut changed = false;
        let (mut total_change, mut off_limit) = (0.0, false);
        for p in self.list.iter_mut() {
            let pen = r - p.geometry(env, x).distance;
            if pen > 0.01 * r {
                p.stiffness *= (pen / (0.004 * r)).clamp(2.0, 100.0);
                changed = true;
            }
        }
        let measured = self.measure(env, model, x);
        if !accelerate {
            self.lam_prev.clear();
        }
        self.lam_out.clear();
        for (s, m) in self.sites.iter_mut().zip(&measured) {
            let (before, _, _) = s.force(mu, x);
            let had = s.normal_force > 0.0;
            s.normal_force = m.normal_force;
            // A site touching several pieces (a corner) keeps its plane for
            // the increment: the resultant's direction follows the split of
            // the normal force between the faces, which a round's solution
            // may move far, while the friction it gives does not.
            if m.touching == 1 || !had {
                s.normal = m.normal;
            }
            s.t = m.t;
            if land && s.was_stick.is_none() && !s.landed && m.normal_force > 0.0 {
                // A contact made during a snap: anchored where it landed.
                s.landed = true;
                s.anchor = s.material_point(x);
            } else if !s.landed {
                s.anchor = s.anchor_from(x_start);
            }
            let (after, _, _) = s.force(mu, x);
            let change = (after - before).norm();
            total_change += change;
            off_limit |= change > LAG_AGREEMENT * mu * m.normal_force;
            self.lam_out.push(m.normal_force);
        }
        // A secant step on each site's normal force: the slope rho of the
        // map from the lagged normal force to the solution's, over the last
        // two rounds, and the fixed point of that linear map,
        // lambda_in + (lambda_out - lambda_in) / (1 - rho).
        if self.lam_prev.len() == self.sites.len() {
            for (k, s) in self.sites.iter_mut().enumerate() {
                let (in_prev, out_prev) = self.lam_prev[k];
                let d_in = self.lam_in[k] - in_prev;
                if self.lam_out[k] > 0.0 && d_in.abs() > 0.0 {
                    // rho < 0 (the force swings) damps; 0 < rho < 1
                    // extrapolates (at most tenfold); rho > 1 (substitution
                    // runs away: friction lowering the normal force that
                    // bounds it) steps back toward the fixed point.
                    let rho = match (self.lam_out[k] - out_prev) / d_in {
                        r if r.is_nan() => 0.0,
                        r if r > 0.9 && r <= 1.0 => 0.9,
                        r if r > 1.0 && r < 1.1 => 1.1,
                        r => r.clamp(-100.0, 10.0),
                    };
                    let step = self.lam_out[k] - self.lam_in[k];
                    let secant = self.lam_in[k] + step / (1.0 - rho);
                    // A secant through zero would switch the friction off:
                    // plain substitution instead.
                    s.normal_force = if secant > 0.0 { secant } else { self.lam_out[k] };
                }
            }
        }
        self.lam_prev.clear();
        self.lam_prev.extend(self.lam_in.iter().zip(&self.lam_out).map(|(a, b)| (*a, *b)));
        self.lam_in.clear();
        self.lam_in.extend(self.sites.iter().map(|s| s.normal_force));
        changed || (off_limit && total_change > floor)
    }

    /// The contacts at `x` (those that touch), and the memory to keep.
    /// Also returns whether a contact was made, lost or started to slip,
    /// and the deepest penetration (m).
    pub fn contacts<E: Environment + ?Sized>(
        &self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        previous: &ContactMemory,
        contacts: &mut Vec<Contact>,
        memory: &mut ContactMemory,
    ) -> (bool, f64) {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        contacts.clear();
        memory.clear();
        let measured = self.measure(env, model, x);
        let mut event = false;
        let mut deepest: f64 = 0.0;
        // The sites first: their friction, return-mapped.
        let mut state: Vec<(Vector3<f64>, FrictionState, Vector3<f64>)> =
            Vec::with_capacity(self.sites.len());
        for (s, m) in self.sites.iter().zip(&measured) {
            let (force, stick, u) = s.force(mu, x);
            let friction = if stick && mu > 0.0 { FrictionState::Stick } else { FrictionState::Slip };
            // A sliding contact's spring stays at the limit.
            let limit = mu * m.normal_force / s.stiffness;
            let spring = if u.norm() > limit && u.norm() > 0.0 { u * (limit / u.norm()) } else { u };
            state.push((force, friction, spring));
            if m.normal_force > 0.0 {
                event |= s.was_stick == Some(true) && friction == FrictionState::Slip;
                memory.sites.push(SiteMemory {
                    key: s.key,
                    normal_force: m.normal_force,
                    normal: m.normal,
                    t: m.t,
                    spring,
                    stick: friction == FrictionState::Stick,
                });
            }
        }
        for p in &self.list {
            let g = p.geometry(env, x);
            let pen = r - g.distance;
            if !(pen > 0.0 && g.weight > 0.0) {
                continue;
            }
            let normal_force = g.weight * p.stiffness * pen;
            let Some(k) = self.sites.iter().position(|s| s.key == p.key.site()) else { continue };
            let (force, friction, spring) = state[k];
            // The site's friction shared by its pairs' normal forces.
            let share =
                if measured[k].normal_force > 0.0 { normal_force / measured[k].normal_force } else { 0.0 };
            event |= !p.remembered;
            deepest = deepest.max(pen);
            contacts.push(Contact {
                segment: g.segment,
                t: g.t,
                piece: p.key.piece(),
                surface_point: Point3::from(g.surface),
                normal: g.normal,
                rounded: g.rounded,
                normal_force,
                friction_force: force * share,
                friction,
                penetration: pen,
                spring,
                stiffness: p.stiffness,
            });
            memory.pairs.push(PairMemory {
                key: p.key,
                ends: p.ends,
                stiffness: p.stiffness,
                normal: g.normal,
            });
        }
        // A contact of the last equilibrium with no successor: lost.
        event |= previous.pairs.iter().any(|m| !memory.pairs.iter().any(|k| k.key == m.key));
        (event, deepest)
    }
}

impl Pair {
    /// The cable's closest-point parameter of an edge pair at `x`.
    fn geometry_t(&self, x: &[Vector3<f64>]) -> f64 {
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

    #[test]
    fn friction_is_a_spring_then_coulomb() {
        let (e, f, stick) = friction_potential(1e-6, 1e4, 0.1);
        assert!(stick && (f - 1e-2).abs() < 1e-15 && (e - 0.5e-8).abs() < 1e-20);
        let (_, f, stick) = friction_potential(1e-3, 1e4, 0.1);
        assert!(!stick && f == 0.1);
    }
}
