//! Transition classes between consecutive contact situations (paper §2).

use super::state::{
    face_numbers, CablePrimitive, ContactSituation, ContactState, Dimension, EnvPrimitive, Stability,
};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The class of a transition between two consecutive contact situations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransitionClass {
    /// A contact is established: an end or the body touches faces it did
    /// not touch before (translatory degrees of freedom are removed).
    Establishing,
    /// A contact is released: an end or the body no longer touches some faces.
    Releasing,
    /// A feature touched before and after changes between point and line contact.
    PointLine,
    /// The transition passes through a semi-stable (T) state, whose outcome
    /// is known a priori.
    Transient,
    /// The transition passes through an in-stable (I) state, whose outcome
    /// is not known a priori.
    Spontaneous,
    /// Nothing changes: a motion that keeps the situation (for instance to
    /// build up contact force).
    Transfer,
}

impl TransitionClass {
    /// Derives the class from two consecutive situations and the states
    /// passed on the way (the T or I states a guarded move saw between
    /// them). The checks go from the most to the least specific: an I state
    /// involved makes it spontaneous, a T state transient; then a feature
    /// whose contact dimension changed; then faces added or removed.
    pub fn between(from: &ContactSituation, to: &ContactSituation, passed: &[ContactState]) -> Self {
        if from == to && passed.is_empty() {
            return TransitionClass::Transfer;
        }
        let involved = || from.states().iter().chain(to.states()).chain(passed);
        if involved().any(|s| s.stability() == Stability::Instable) {
            return TransitionClass::Spontaneous;
        }
        if involved().any(|s| s.stability() == Stability::Transient) {
            return TransitionClass::Transient;
        }
        let (dims_from, dims_to) = (feature_dimensions(from), feature_dimensions(to));
        if dims_from.iter().any(|(name, d)| dims_to.get(name).is_some_and(|e| e != d)) {
            return TransitionClass::PointLine;
        }
        let (faces_from, faces_to) = (touched_faces(from), touched_faces(to));
        if faces_to.difference(&faces_from).next().is_some() {
            TransitionClass::Establishing
        } else if faces_from.difference(&faces_to).next().is_some() {
            TransitionClass::Releasing
        } else {
            TransitionClass::Transfer
        }
    }

    /// The lowercase name used in JSON and listings.
    pub fn as_str(self) -> &'static str {
        match self {
            TransitionClass::Establishing => "establishing",
            TransitionClass::Releasing => "releasing",
            TransitionClass::PointLine => "point_line",
            TransitionClass::Transient => "transient",
            TransitionClass::Spontaneous => "spontaneous",
            TransitionClass::Transfer => "transfer",
        }
    }
}

/// For every feature the cable touches, the largest dimension of contact
/// with it (a line contact anywhere makes it a line).
fn feature_dimensions(s: &ContactSituation) -> BTreeMap<&str, Dimension> {
    let mut map = BTreeMap::new();
    for state in s.states() {
        if let EnvPrimitive::Face(n) | EnvPrimitive::Edge(n) | EnvPrimitive::Vertex(n) = state.env() {
            let d = map.entry(n.as_str()).or_insert(Dimension::Point);
            if state.dimension() == Dimension::Line {
                *d = Dimension::Line;
            }
        }
    }
    map
}

/// The faces each cable primitive touches (V_S, V_E, the body E): a face
/// itself, an edge's two faces, a vertex's three, read off the feature
/// names. The body coming onto a face that the end already touches at an
/// edge (E/F4 beside V_E/E34) takes a degree of freedom from the body, so
/// it counts as establishing.
fn touched_faces(s: &ContactSituation) -> BTreeSet<(CablePrimitive, u32)> {
    s.states()
        .iter()
        .filter_map(|state| match state.env() {
            EnvPrimitive::Face(n) | EnvPrimitive::Edge(n) | EnvPrimitive::Vertex(n) => {
                face_numbers(n).map(|f| f.into_iter().map(|k| (state.cable(), k)).collect::<Vec<_>>())
            }
            _ => None,
        })
        .flatten()
        .collect()
}
