//! Contact classification: from a simulated cable state to the paper's
//! contact situation (§2, Fig. 2).
//!
//! The simulator's contacts (segment, point on the environment, normal) are
//! mapped to named features:
//! - a contact point within [`Tolerances::feature`] of a vertex is on that
//!   vertex, else within it of an edge on that edge, else on the face whose
//!   region holds it;
//! - the contacts of one cable site (the start cap, the end cap, or one
//!   body segment) are merged: touching two faces of one edge at once (a
//!   cable in a concave corner) is that edge, touching three faces or a
//!   face and an edge that meet at a vertex is that vertex;
//! - the end caps are V_S and V_E: a contact of an end segment whose end
//!   node lies within [`Tolerances::touch`] of the contact plane touches with
//!   the cap; a body segment is E; the two segments at the grip node are the
//!   gripped stretch E/G;
//! - a body segment on an edge is a line contact (E/E^L) when it runs along
//!   the edge within [`Tolerances::line_angle_deg`], else a crossing (E/E^P);
//! - stability comes from the feature's geometry ([`super::stability`]) with
//!   [`StabilityParams::nominal`] for the cable and its grip.
//!
//! Tolerances are fractions of the cable radius, so that they scale with
//! the cable: a contact point is on a vertex or an edge when it is within
//! 0.4 r of it (the simulator's surface points lie on a convex edge to about
//! 1e-7 m, while a capsule resting on a face next to an edge touches it at
//! least r away from a concave corner's other face).

use nalgebra::{Point3, Vector3};

use super::stability::{edge_stability, vertex_stability, StabilityParams};
use super::state::{CablePrimitive, ContactSituation, ContactState, Dimension, EnvPrimitive, Stability};
use crate::scene::{FeatureRef, Scene};
use crate::sim::{RodModel, RodState};

/// Classification tolerances, as fractions of the cable radius (and one angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// An end node within this many radii of a contact plane touches it with its cap.
    pub touch: f64,
    /// A contact point within this many radii of a vertex or an edge is on it.
    pub feature: f64,
    /// A body segment within this angle (degrees) of an edge's direction lies along it.
    pub line_angle_deg: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { touch: 0.2, feature: 0.4, line_angle_deg: 20.0 }
    }
}

/// Where on the cable a contact acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Site {
    Start,
    End,
    Body(usize),
}

/// The contact situation of `state` (cable `model` in `scene`) with the
/// default tolerances and the nominal stability parameters.
pub fn classify(scene: &Scene, model: &RodModel, state: &RodState) -> ContactSituation {
    let params = StabilityParams::nominal(&model.dlo, model.grip.distance);
    classify_with(scene, model, state, &Tolerances::default(), &params)
}

/// [`classify`] with explicit tolerances and stability parameters.
pub fn classify_with(
    scene: &Scene,
    model: &RodModel,
    state: &RodState,
    tol: &Tolerances,
    params: &StabilityParams,
) -> ContactSituation {
    let r = model.dlo.radius;
    let n = model.segments();
    let g = model.grip_node;
    let gripped = |seg: usize| seg + 1 == g || seg == g;

    // (site, feature, normal force) per contact, strongest first within a site.
    let mut marks: Vec<(Site, FeatureRef, f64)> = Vec::with_capacity(2 * state.contacts.len());
    for c in &state.contacts {
        let Some(f) = locate(scene, &c.surface_point, tol.feature * r) else { continue };
        let cap_gap = |node: usize| c.normal.dot(&(state.nodes[node] - c.surface_point.coords)) - r;
        let len = model.rest_lengths[c.segment];
        let mut body = true;
        if c.segment == 0 && cap_gap(0) <= tol.touch * r {
            marks.push((Site::Start, f, c.normal_force));
            body = c.t * len > 1.5 * r;
        }
        if c.segment + 1 == n && cap_gap(n) <= tol.touch * r {
            marks.push((Site::End, f, c.normal_force));
            body = (1.0 - c.t) * len > 1.5 * r;
        }
        if body && !gripped(c.segment) {
            marks.push((Site::Body(c.segment), f, c.normal_force));
        }
    }

    let state_at = |site: Site, cable: CablePrimitive| -> ContactState {
        let seg = match site {
            Site::Start => 0,
            Site::End => n - 1,
            Site::Body(s) => s,
        };
        let mut here: Vec<(FeatureRef, f64)> =
            marks.iter().filter(|m| m.0 == site).map(|m| (m.1, m.2)).collect();
        if here.is_empty() {
            return ContactState::free(cable);
        }
        here.sort_by(|a, b| b.1.total_cmp(&a.1));
        let point = match site {
            Site::Start => state.nodes[0],
            Site::End => state.nodes[n],
            Site::Body(_) => (state.nodes[seg] + state.nodes[seg + 1]) * 0.5,
        };
        // A capsule wedged in a corner of free-space angle a has its axis r / sin(a / 2)
        // from the edge: 1.41 r at 90 degrees, 2.6 r at 45.
        let feature = merge(scene, &here, &Point3::from(point), r * (3.0 + tol.feature));
        let tangent = state.nodes[seg + 1] - state.nodes[seg];
        feature_state(scene, cable, feature, &tangent, tol, params)
    };

    let mut states = Vec::with_capacity(n + 2);
    states.push(state_at(Site::Start, CablePrimitive::StartVertex));
    let gripper =
        ContactState::new(CablePrimitive::Edge, EnvPrimitive::Gripper, Stability::Stable, Dimension::Line)
            .unwrap_or_else(|_| ContactState::free(CablePrimitive::Edge));
    let free_body = ContactState::free(CablePrimitive::Edge);
    for seg in 0..n {
        if gripped(seg) {
            states.push(gripper.clone());
        } else if marks.iter().any(|m| m.0 == Site::Body(seg)) {
            states.push(state_at(Site::Body(seg), CablePrimitive::Edge));
        } else {
            states.push(free_body.clone());
        }
    }
    states.push(state_at(Site::End, CablePrimitive::EndVertex));
    // Never empty: it holds at least the two end states.
    ContactSituation::new(states).unwrap_or_else(|_| unreachable_situation())
}

fn unreachable_situation() -> ContactSituation {
    ContactSituation::new([ContactState::free(CablePrimitive::StartVertex)])
        .expect("a one-state situation is valid")
}

/// The feature a surface point lies on within `tol` (m): the nearest vertex
/// within tol, else the nearest edge within tol, else the nearest face within
/// tol. Allocation-free: the classifier calls it per contact.
pub fn locate(scene: &Scene, p: &Point3<f64>, tol: f64) -> Option<FeatureRef> {
    let nearest = |it: &mut dyn Iterator<Item = (FeatureRef, f64)>| {
        it.filter(|x| x.1 <= tol).min_by(|a, b| a.1.total_cmp(&b.1)).map(|x| x.0)
    };
    let vertices = &mut scene
        .vertices()
        .iter()
        .enumerate()
        .map(|(i, v)| (FeatureRef::Vertex(i), (p - v.position).norm()));
    if let Some(v) = nearest(vertices) {
        return Some(v);
    }
    let edges = &mut scene
        .edges()
        .iter()
        .enumerate()
        .map(|(i, _)| (FeatureRef::Edge(i), scene.distance_to_feature(FeatureRef::Edge(i), p)));
    if let Some(e) = nearest(edges) {
        return Some(e);
    }
    let faces = &mut scene
        .faces()
        .iter()
        .enumerate()
        .filter(|(_, f)| {
            f.outline.first().and_then(|l| l.first()).is_some_and(|q| f.normal.dot(&(p - q)).abs() <= tol)
        })
        .map(|(i, _)| (FeatureRef::Face(i), scene.distance_to_feature(FeatureRef::Face(i), p)));
    nearest(faces)
}

/// Faces a feature belongs to (itself for a face).
fn faces_of(scene: &Scene, f: FeatureRef) -> Vec<usize> {
    match f {
        FeatureRef::Face(i) => vec![i],
        FeatureRef::Edge(i) => scene.edges()[i].faces.to_vec(),
        FeatureRef::Vertex(i) => scene.vertices()[i].faces.clone(),
    }
}

/// One feature for the contacts of one cable site: the single one, or the
/// smallest feature all of them belong to (an edge of two touched faces, a
/// vertex of three) within `reach` of the cable, else the strongest.
fn merge(scene: &Scene, here: &[(FeatureRef, f64)], point: &Point3<f64>, reach: f64) -> FeatureRef {
    let first = here[0].0;
    if here.iter().all(|h| h.0 == first) {
        return first;
    }
    if let Some(v) = here.iter().find_map(|h| matches!(h.0, FeatureRef::Vertex(_)).then_some(h.0)) {
        return v;
    }
    let faces: Vec<usize> = here.iter().flat_map(|h| faces_of(scene, h.0)).collect();
    let covers = |fs: &[usize]| faces.iter().all(|f| fs.contains(f));
    let near = |f: FeatureRef| scene.distance_to_feature(f, point) <= reach;
    let edge = scene
        .edges()
        .iter()
        .enumerate()
        .filter(|(_, e)| covers(&e.faces))
        .map(|(i, _)| (FeatureRef::Edge(i), scene.distance_to_feature(FeatureRef::Edge(i), point)))
        .filter(|(_, d)| *d <= reach)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(f, _)| f);
    if let Some(e) = edge {
        return e;
    }
    scene
        .vertices()
        .iter()
        .enumerate()
        .filter(|(i, v)| covers(&v.faces) && near(FeatureRef::Vertex(*i)))
        .map(|(i, _)| FeatureRef::Vertex(i))
        .next()
        .unwrap_or(first)
}

/// The geometric stability class of a feature (faces are stable).
pub fn feature_stability(scene: &Scene, f: FeatureRef, params: &StabilityParams) -> Stability {
    match f {
        FeatureRef::Face(_) => Stability::Stable,
        FeatureRef::Edge(i) => {
            let e = &scene.edges()[i];
            edge_stability(e.free_angle_deg, e.convex, params)
        }
        FeatureRef::Vertex(i) => {
            let edges: Vec<(f64, bool)> = scene.vertices()[i]
                .edges
                .iter()
                .map(|&e| (scene.edges()[e].free_angle_deg, scene.edges()[e].convex))
                .collect();
            vertex_stability(&edges, params)
        }
    }
}

/// The contact state of a cable primitive touching feature `f`.
fn feature_state(
    scene: &Scene,
    cable: CablePrimitive,
    f: FeatureRef,
    tangent: &Vector3<f64>,
    tol: &Tolerances,
    params: &StabilityParams,
) -> ContactState {
    let name = scene.feature_name(f).to_string();
    let stability = feature_stability(scene, f, params);
    let body = cable == CablePrimitive::Edge;
    let (env, stability, dimension) = match f {
        FeatureRef::Face(_) => (
            EnvPrimitive::Face(name),
            Stability::Stable,
            if body { Dimension::Line } else { Dimension::Point },
        ),
        FeatureRef::Vertex(_) => (EnvPrimitive::Vertex(name), stability, Dimension::Point),
        FeatureRef::Edge(i) if body => {
            let e = &scene.edges()[i];
            let dir = (e.ends[1] - e.ends[0]).normalize();
            let along = tangent.normalize().dot(&dir).abs() >= tol.line_angle_deg.to_radians().cos();
            if along && e.convex {
                // Along a ridge the body may roll off to either side (Fig. 2's
                // E/E^LI); the convex-edge rule of `stability` is about the end.
                (EnvPrimitive::Edge(name), Stability::Instable, Dimension::Line)
            } else if along {
                (EnvPrimitive::Edge(name), stability, Dimension::Line)
            } else {
                // A crossing rests on the edge: Fig. 2 lists it as stable.
                (EnvPrimitive::Edge(name), Stability::Stable, Dimension::Point)
            }
        }
        FeatureRef::Edge(_) => (EnvPrimitive::Edge(name), stability, Dimension::Point),
    };
    ContactState::new(cable, env, stability, dimension).unwrap_or_else(|_| ContactState::free(cable))
}
