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

mod lag;
mod pair;
mod site;

pub(crate) use pair::Pair;
use pair::{node_site, segment_segment};
pub(crate) use site::{friction_potential, Site};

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

fn add_pair_blocks(h: &mut BandedMatrix, i: usize, j: usize, wi: f64, wj: f64, m: &Matrix3<f64>) {
    // Adds (w w^T) (x) m over nodes i < j with weights wi, wj.
    h.add_block(i, i, &(m * (wi * wi)));
    h.add_block(j, j, &(m * (wj * wj)));
    h.add_block(j, i, &(m * (wi * wj)));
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
}
