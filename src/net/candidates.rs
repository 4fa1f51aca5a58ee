//! Candidate motions from a node, generated from the scene's features and
//! never from a task's script or a demonstration (DESIGN §9).
//!
//! The manipulated end's contact state says which feature it touches; the
//! candidates are the motions a person would try there, in the model's
//! (nominal) geometry:
//! - end free: an approach along the normal of each face the end is in
//!   front of (its projection onto the face's plane inside the face);
//! - end on a face: a slide toward each edge of that face, and a retreat
//!   along the face's normal; over a convex edge that bends the surface by
//!   [`MIN_BEND_DEG`] to [`MAX_BEND_DEG`] (a ramp's top or foot), also a
//!   slide along the next face's plane, aimed at that face (slope-adapted:
//!   the end is pressed onto its face on the way and lands on the next one
//!   instead of leaving the surface past the edge);
//! - end on an edge: a slide along the edge both ways, a press into it
//!   along the bisector of its faces' normals (the body swings onto a
//!   face), a press against each face (the body turns to lie along the
//!   edge: point to line), and a retreat along the bisector;
//! - end at a vertex: a slide along each of its edges, away from it;
//! - after every motion that establishes a contact (or turns the body onto
//!   an edge): the same motion followed by a press on along its direction,
//!   of a fixed distance as the paper's program steps, or to a
//!   contact-force target ended by the force sensor. A press is part of
//!   the link, not a link of its own: the pressed cable is a different
//!   state of the same contact situation, and the next motion must start
//!   from it;
//! - anywhere: release.
//!
//! Every guarded move's maximal distance is the distance to its target
//! feature plus [`REACH_MARGIN`] (beyond it the motion has missed and the
//! cable is at risk), from the farthest of the node's particles (its
//! direction is the representative particle's); its minimal distance is
//! zero (a net does not know yet where a transition will come). The
//! gripper keeps its orientation here; the build adds approaches with the
//! held end turned toward the face where the gripper would come too close
//! to the environment, or swung across toward the middle of a narrow face
//! whose border the end would land near ([`super::approach`]), and pushes
//! into the goal's
//! hole pivoted about the end toward its axis where the cable would meet
//! the rim before the end is deep enough, and ended where the end is
//! seated rather than at the bore's bottom ([`super::align`]).

use nalgebra::{Point3, Vector3};

use crate::contact::{ContactState, EnvPrimitive, TransitionClass};
use crate::pbd::steps::words_axis;
use crate::pbd::{Command, ProgramStep};
use crate::scene::Scene;
use crate::skills::Slope;

/// How far past its target feature a guarded move may go, m: a few cable
/// radii (the end slips or springs by about that much at a transition).
pub const REACH_MARGIN: f64 = 0.02;

/// The length of a transfer that presses on after a contact, m: the
/// paper's program steps press 1 cm after establishing a contact.
pub const TRANSFER_DISTANCE: f64 = 0.01;

/// The contact-force target of a press, N: a fifth of the guard's 5 N, so
/// that the slide after it (Coulomb friction up to half the press at the
/// sampled mu <= 0.5, plus the cable's bending) stays below the guard.
pub const PRESS_FORCE: f64 = 1.0;

/// The farthest a press to [`PRESS_FORCE`] may go, m.
pub const PRESS_REACH: f64 = 0.02;

/// The length of a retreat, m.
pub const RETREAT_DISTANCE: f64 = 0.02;

/// Motions farther than this are not tried, m: the reach of one guarded
/// move of a cable a few decimetres long.
pub const MAX_REACH: f64 = 0.2;

/// A candidate motion and what it aims at.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The motion as a program step (its `situation` is left empty: the
    /// build fills in the situation the motion reached).
    pub step: ProgramStep,
    /// The feature the motion aims at, by name, several separated by `/`
    /// (None: a retreat or the release, which aim at no new feature).
    pub target: Option<String>,
    /// The press after it (a transfer along the same direction), if any.
    pub press: Option<ProgramStep>,
}

fn step(
    command: Command,
    class: Option<TransitionClass>,
    d: Vector3<f64>,
    max: f64,
    fixed: Option<f64>,
) -> ProgramStep {
    ProgramStep {
        command,
        transition: class,
        situation: String::new(),
        direction: d.into(),
        direction_words: if d.norm() > 0.0 { words_axis(&d) } else { "-".into() },
        slope: Slope::None,
        orientation: None,
        orientation_words: "unchanged".into(),
        turn_distance_m: None,
        min_distance_m: 0.0,
        max_distance_m: max,
        fixed_distance_m: fixed,
        aim: None,
        press: None,
        force_target_n: None,
        passed: Vec::new(),
        wrench_before: None,
        wrench_after: None,
    }
}

/// A distance rounded up to whole millimetres, as program steps give them.
fn whole_mm(d: f64) -> f64 {
    (d * 1e3).ceil() / 1e3
}

fn guarded(d: Vector3<f64>, distance: f64, class: TransitionClass, target: &str) -> Option<Candidate> {
    guarded_reaching(d, distance, distance, class, target)
}

/// [`guarded`] for a node whose particles are `distance` from the target
/// at the representative one and up to `reach` at the farthest: the move
/// may go on as far as the farthest world needs (capped at [`MAX_REACH`]).
fn guarded_reaching(
    d: Vector3<f64>,
    distance: f64,
    reach: f64,
    class: TransitionClass,
    target: &str,
) -> Option<Candidate> {
    let n = d.norm();
    let reach = reach.max(distance).min(MAX_REACH);
    (n > 1e-9 && distance <= MAX_REACH).then(|| Candidate {
        step: step(Command::Move, Some(class), d / n, whole_mm(reach + REACH_MARGIN), None),
        target: Some(target.to_string()),
        press: None,
    })
}

/// A motion of fixed length aimed at no feature (a retreat).
fn fixed(d: Vector3<f64>, distance: f64) -> Candidate {
    Candidate {
        step: step(Command::Move, None, d.normalize(), distance, Some(distance)),
        target: None,
        press: None,
    }
}

/// The presses that may follow a motion along `d`: the paper's fixed
/// distance and the force target.
pub(crate) fn presses(d: Vector3<f64>) -> [ProgramStep; 2] {
    let transfer =
        |distance: f64| step(Command::Move, Some(TransitionClass::Transfer), d, distance, Some(distance));
    let mut force = transfer(PRESS_REACH);
    force.force_target_n = Some(PRESS_FORCE);
    force.direction_words = format!("{}, pressed to {PRESS_FORCE} N", words_axis(&d));
    // The force target first: of two presses that leave a world in the
    // same node, the first run keeps its state (`build`), and a press to a
    // force leaves the same preload whatever the perturbed geometry.
    [force, transfer(TRANSFER_DISTANCE)]
}

/// The class of reaching an edge from one of its faces: a concave edge (a
/// corner) is established, a convex one is passed over.
fn edge_class(scene: &Scene, edge: usize) -> TransitionClass {
    if scene.edges()[edge].convex {
        TransitionClass::Transient
    } else {
        TransitionClass::Establishing
    }
}

/// The point of segment `a`-`b` nearest to `p`.
fn nearest_on_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> Point3<f64> {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    a + ab * t
}

/// Whether `p` projects into face `f` (its outer loop, holes ignored).
pub(crate) fn in_front_of(scene: &Scene, f: usize, p: &Point3<f64>) -> Option<f64> {
    let face = &scene.faces()[f];
    let ring = face.outline.first()?;
    let n = face.normal;
    let d = (p - ring[0]).dot(&n);
    if d <= 0.0 {
        return None;
    }
    let q = p - n * d;
    // Inside a convex or concave polygon in its plane: the winding about n.
    let mut winding = 0.0;
    for (i, a) in ring.iter().enumerate() {
        let b = ring[(i + 1) % ring.len()];
        let (u, v) = (a - q, b - q);
        winding += u.cross(&v).dot(&n).atan2(u.dot(&v));
    }
    (winding.abs() > std::f64::consts::PI).then_some(d)
}

/// The smallest bend over a convex edge for which a slide on into the
/// next face's plane is a motion of its own, degrees: below it the two
/// directions differ by less than the gripper's sampled tilt at level 1
/// (about 3 degrees) plus the environment's rotation (about 1 degree).
pub const MIN_BEND_DEG: f64 = 5.0;

/// The largest such bend, degrees: a slide on a face along a direction
/// tilted by the bend into it still slides when the tilt is inside the
/// complement of the friction cone, tan(bend) < 1 / mu; at the largest
/// friction coefficient the worlds sample (mu <= 0.5 at level 1, 0.6 at
/// level 2) that is 59 degrees, and half of the way to a pure press
/// (45 degrees) keeps a margin.
pub const MAX_BEND_DEG: f64 = 45.0;

/// The candidates from a node whose manipulated end is in state `end`
/// at `p` (m, world), held `free_length` (m) from the gripper.
pub fn candidates(scene: &Scene, end: &ContactState, p: &Point3<f64>, free_length: f64) -> Vec<Candidate> {
    candidates_for(scene, end, std::slice::from_ref(p), free_length)
}

/// The candidates from a node whose particles' manipulated ends are all in
/// state `end`, at `points` (m, world; the first is the representative,
/// whose position sets each motion's direction). Each guarded move reaches
/// as far as the farthest of the points needs: a node's worlds differ by
/// the perturbation, and a move sized for one of them stops short in the
/// others.
pub fn candidates_for(
    scene: &Scene,
    end: &ContactState,
    points: &[Point3<f64>],
    free_length: f64,
) -> Vec<Candidate> {
    let Some(p) = points.first() else { return Vec::new() };
    // The farthest of the points by `f` (None where `f` has no distance).
    let farthest =
        |f: &dyn Fn(&Point3<f64>) -> Option<f64>| points.iter().filter_map(f).fold(0.0_f64, f64::max);
    // A press from an edge toward a face turns the free stretch onto it
    // within about its length; farther, the gripper meets the face.
    let press_reach = free_length.min(MAX_REACH);
    let mut out = Vec::new();
    let face = |name: &str| scene.faces().iter().position(|f| f.name == name);
    let edge = |name: &str| scene.edges().iter().position(|e| e.name == name);
    let vertex = |name: &str| scene.vertices().iter().position(|v| v.name == name);
    match end.env() {
        EnvPrimitive::Nothing => {
            for (i, f) in scene.faces().iter().enumerate() {
                if let Some(d) = in_front_of(scene, i, p) {
                    let reach = farthest(&|q| in_front_of(scene, i, q));
                    out.extend(guarded_reaching(-f.normal, d, reach, TransitionClass::Establishing, &f.name));
                }
            }
        }
        EnvPrimitive::Face(name) => {
            if let Some(i) = face(name) {
                let f = &scene.faces()[i];
                // The in-plane vector from a point to edge `e`'s nearest point.
                let to_edge = |e: usize, p: &Point3<f64>| {
                    let edge = &scene.edges()[e];
                    let w = nearest_on_segment(p, &edge.ends[0], &edge.ends[1]) - p;
                    w - f.normal * w.dot(&f.normal)
                };
                for &e in &f.edges {
                    let edge = &scene.edges()[e];
                    let w = to_edge(e, p);
                    let reach = farthest(&|q| Some(to_edge(e, q).norm()));
                    out.extend(guarded_reaching(w, w.norm(), reach, edge_class(scene, e), &edge.name));
                    // Over a convex edge that bends the surface by a few
                    // degrees (a ramp's top), a slide in this face's plane
                    // goes on past the edge into free space; one along the
                    // next face's plane presses the end onto this face on
                    // the way and lands it on the next face.
                    let bend = edge.free_angle_deg - 180.0;
                    if edge.convex && (MIN_BEND_DEG..=MAX_BEND_DEG).contains(&bend) && w.norm() > 1e-9 {
                        let g = if edge.faces[0] == i { edge.faces[1] } else { edge.faces[0] };
                        let next = &scene.faces()[g];
                        let along = (edge.ends[1] - edge.ends[0]).normalize();
                        let mut t = along.cross(&next.normal);
                        if t.dot(&w) < 0.0 {
                            t = -t;
                        }
                        // The end nears the edge at cos(bend) of the speed.
                        let cos = t.dot(&w.normalize()).max(0.5);
                        out.extend(guarded_reaching(
                            t,
                            w.norm() / cos,
                            reach / cos,
                            TransitionClass::Transient,
                            &next.name,
                        ));
                    }
                }
                out.push(fixed(f.normal, RETREAT_DISTANCE));
            }
        }
        EnvPrimitive::Edge(name) => {
            if let Some(i) = edge(name) {
                let e = &scene.edges()[i];
                // Along the edge's own direction (not toward its end from
                // where the end is: the edge guides, the end sits on it).
                for (k, end_point) in e.ends.iter().enumerate() {
                    let along = (end_point - e.ends[1 - k]).normalize();
                    let w = along * (end_point - p).dot(&along);
                    let reach = farthest(&|q| Some((end_point - q).dot(&along)));
                    let target = e.vertices[k].map_or(e.name.clone(), |v| scene.vertices()[v].name.clone());
                    out.extend(guarded_reaching(w, w.norm(), reach, TransitionClass::Transient, &target));
                }
                let [a, b] = e.faces;
                // Pressed against one of its faces the end stays on the edge
                // and the body turns toward lying along it (point to line).
                for f in [a, b] {
                    let n = scene.faces()[f].normal;
                    out.extend(guarded(-n, press_reach, TransitionClass::PointLine, &e.name));
                }
                let inward = -(scene.faces()[a].normal + scene.faces()[b].normal);
                if inward.norm() > 1e-9 {
                    // Pressed in along the bisector the end stays on the
                    // edge and the body swings onto one of its faces.
                    let faces = format!("{}/{}", scene.faces()[a].name, scene.faces()[b].name);
                    out.extend(guarded(inward, press_reach, TransitionClass::Establishing, &faces));
                    out.push(fixed(-inward, RETREAT_DISTANCE));
                }
            }
        }
        EnvPrimitive::Vertex(name) => {
            if let Some(i) = vertex(name) {
                let v = &scene.vertices()[i];
                for &e in &v.edges {
                    let edge = &scene.edges()[e];
                    let far = if (edge.ends[0] - v.position).norm() < (edge.ends[1] - v.position).norm() {
                        edge.ends[1]
                    } else {
                        edge.ends[0]
                    };
                    let w = far - p;
                    let reach = farthest(&|q| Some((far - q).norm()));
                    out.extend(guarded_reaching(w, w.norm(), reach, TransitionClass::Transient, &edge.name));
                }
            }
        }
        EnvPrimitive::Gripper => {}
    }
    // Every motion that makes a contact, also followed by each press.
    let pressed: Vec<Candidate> = out
        .iter()
        .filter(|c| {
            matches!(c.step.transition, Some(TransitionClass::Establishing | TransitionClass::PointLine))
        })
        .flat_map(|c| {
            presses(Vector3::from(c.step.direction))
                .into_iter()
                .map(move |p| Candidate { press: Some(p), ..c.clone() })
        })
        .collect();
    out.extend(pressed);
    out.push(Candidate {
        step: step(Command::Open, None, Vector3::zeros(), 0.0, None),
        target: None,
        press: None,
    });
    out
}
