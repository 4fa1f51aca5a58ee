//! Teaching, stage 4: the steps of the program, Fig. 7's rows, from the
//! contact runs and the pieces of motion (the paper's §5-6).
//!
//! Input: the [`Trace`], its [`ContactRuns`] and [`Pieces`]. Output:
//! [`Steps`], the program's rows as [`Draft`]s: command, motion parameters,
//! target situation and transition class, the transfers after established
//! contacts still to be sized (stage 5), and the stable situation each step
//! should end in (checked in stage 6).
//!
//! Each transition between two stable runs becomes a guarded `move` along
//! the direction of the piece of motion that made it; when it passed
//! transient or in-stable runs (or the end went from a face to a
//! neighbouring one across an edge that is not stable, which it passes even
//! where no record caught it there), the move's target is the first of those
//! (the paper: "the robot motion that initiates the complete transient
//! transitions has the intermediate in-stable contact situation as its
//! target") and a `nop` follows with the stable situation it ends in. A
//! piece of motion in contact that changes nothing becomes a transfer of
//! the demonstrated length. After every established contact a transfer
//! presses on in the same direction (sized in stage 5). The motion the
//! demonstrator made after a transition, before turning, is not kept: a
//! guarded move stops at its transition.
//!
//! Motion parameters:
//! - the direction is the piece's chord (of the averaged motion), taken
//!   along a coordinate axis or in a coordinate plane when within
//!   [`AXIS_SNAP_DEG`] of it; a piece
//!   that runs within [`SLOPE_FACE_DEG`] of the plane of a tilted face the
//!   end lies on follows that face ([`Slope::FollowFace`]), one that rises
//!   or falls more than [`SLOPE_FACE_DEG`] otherwise gets [`Slope::Degrees`];
//! - the minimal and maximal distances come from the demonstrated distance
//!   D to the transition (gripper travel along the direction):
//!   `min = D - (10 mm + D / 4)`, at least 0, and `max = D + 15 mm + D / 2`,
//!   rounded outward to the millimetre. The margins take the positioning
//!   uncertainty of DESIGN §6 (3 mm, 2 degrees at level 1) at about three
//!   standard deviations, and the relative part the cable's own variation
//!   (stiffness, rest curvature) on longer approaches;
//! - the orientation is kept unless the piece turns the gripper by more
//!   than [`TURN_DEG`]; the words give the angles of the cable tangent at
//!   the grip to the faces the manipulated end touches in the program.
//!
//! A transition the demonstrator moved on through, by more than
//! [`PASS_THROUGH_M`] in the same piece, is no target either: the move goes
//! on to the next one, or is a transfer; nor is one made once the task's
//! goal holds (the end coming off the corner at the bottom of bore B): the
//! task is done, the motion on is a transfer; nor one the end makes inside
//! the goal's hole (the end of A meeting the corner of bore A's floor and
//! side wall on the way in): the bore guides it, the push to the goal's
//! depth is a transfer.
//!
//! A transition that changes only contacts of the body the piece's motion
//! does not press on (the body coming to rest across the side edge E4_12
//! of bore A's mouth while the end is pushed in) is incidental: no step, as a `nop`
//! does not check it either ([`crate::exec::relied_on`]).
//!
//! Free-space pieces before a contact is established (an approach with a
//! hesitation, the motion around a filtered touch) fold into the guarded
//! move that establishes it when the demonstrator ended up within
//! [`FREE_LATERAL`] of its line; otherwise they are kept as transfers.

use nalgebra::{UnitQuaternion, Vector3};

use super::pieces::Pieces;
use super::program::{Command, ProgramStep};
use super::runs::{ContactRuns, Run};
use super::trace::Trace;
use crate::contact::{
    feature_stability, CablePrimitive, ContactSituation, ContactState, Dimension, EnvPrimitive, Stability,
    StabilityParams, TransitionClass,
};
use crate::dlo::CableEnd;
use crate::exec::relied_on;
use crate::scene::{FeatureRef, Scene};
use crate::skills::Slope;

/// A piece within this angle of a face's plane follows the face; a rise or
/// fall steeper than this is a slope, degrees: the smallest slope of
/// paper_block is the ramp's 15 degrees, and the hand's direction errors
/// after axis snapping are well below.
pub const SLOPE_FACE_DEG: f64 = 5.0;
/// A piece that turns the gripper by more than this sets a new
/// orientation, degrees: the hand's wobble (0.1-0.5 degrees RMS per axis
/// with its drift, about 5 degrees at three standard deviations) stays
/// below, a deliberate re-orientation is tens of degrees.
pub const TURN_DEG: f64 = 10.0;
/// A direction within this angle of a coordinate axis or plane is taken
/// in it, degrees: the rest is the hand's tremor and drift over a piece
/// (1 mm over a 1 cm press is 6 degrees); Fig. 7's other directions are 15
/// degrees (the ramp) and more off the axes and planes.
pub const AXIS_SNAP_DEG: f64 = 10.0;
/// Free-space pieces fold into the next establishing move when they end
/// this close to its line, m: the margin its minimal distance and the
/// following guarded moves leave for positioning error (10 mm), so that
/// where along the face the contact is made does not matter to them.
pub const FREE_LATERAL: f64 = 10e-3;

/// A transition the demonstrator moved on through by more than this, in
/// the same piece, was not the piece's aim, m: a person aiming at a contact
/// stops soon after it, pressing on at most about 1 cm (Fig. 7's longest
/// press after a contact), where a guarded move stops; one who moves on
/// twice that is going somewhere else (the end leaving the corner inside
/// bore B while the push goes on).
pub const PASS_THROUGH_M: f64 = 20e-3;

/// A program step before stages 5 and 6 have sized and checked it.
#[derive(Clone, Debug, PartialEq)]
pub struct Draft {
    /// The step.
    pub step: ProgramStep,
    /// A transfer after an established contact, to size in stage 5.
    pub press: bool,
    /// The stable situation the step must end in (None for `open`).
    pub expect: Option<ContactSituation>,
}

/// What stage 4 gives: the rows of the program, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Steps {
    /// The drafts, from the first `nop` to `open`.
    pub drafts: Vec<Draft>,
}

/// The unit direction of a chord, its components that make less than
/// [`AXIS_SNAP_DEG`] with zero dropped: on a coordinate axis when within
/// that angle of one, in a coordinate plane when within it of the plane
/// (Fig. 7's move toward F4 and down at 45 degrees stays in the y-z plane).
pub fn direction_of(c: &Vector3<f64>) -> Vector3<f64> {
    if c.norm() <= 1e-9 {
        return Vector3::z();
    }
    let d = c.normalize();
    let small = AXIS_SNAP_DEG.to_radians().sin();
    let snapped = d.map(|v| if v.abs() < small { 0.0 } else { v });
    if snapped.norm() > 0.0 {
        snapped.normalize()
    } else {
        d
    }
}

/// A unit vector in Fig. 7's words ("positive X, negative Z"), components
/// of at least 0.2, largest first.
pub fn words_axis(v: &Vector3<f64>) -> String {
    // Of the direction, whatever the vector's length.
    let v = v.try_normalize(0.0).unwrap_or(*v);
    let names = ["X", "Y", "Z"];
    let mut parts: Vec<(f64, String)> = (0..3)
        .filter(|&k| v[k].abs() >= 0.2)
        .map(|k| (v[k].abs(), format!("{} {}", if v[k] > 0.0 { "positive" } else { "negative" }, names[k])))
        .collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    parts.into_iter().map(|p| p.1).collect::<Vec<_>>().join(", ")
}

/// The direction in words, as Fig. 7 writes it.
fn direction_words(d: &Vector3<f64>, slope: &Slope, face: Option<&str>) -> String {
    let h = Vector3::new(d.x, d.y, 0.0);
    let vertical = |a: f64| if a > 0.0 { "positive Z" } else { "negative Z" };
    match slope {
        Slope::None => words_axis(d),
        Slope::Degrees(a) if h.norm() > 0.0 => {
            format!("{} / {}, with {:.0}° slope", words_axis(&h.normalize()), vertical(*a), a.abs())
        }
        Slope::Degrees(_) => words_axis(d),
        Slope::FollowFace => {
            let a = d.z.clamp(-1.0, 1.0).asin().to_degrees();
            format!(
                "{} / {}, with {:.0}° slope (following {})",
                words_axis(&h.normalize()),
                vertical(a),
                a.abs(),
                face.unwrap_or("the face")
            )
        }
    }
}

/// The face the manipulated end lies on in `part`, if any.
fn end_face(part: &ContactSituation, end: CableEnd) -> Option<&str> {
    match part.end_state(end)?.env() {
        EnvPrimitive::Face(n) => Some(n.as_str()),
        _ => None,
    }
}

fn mm_floor(x: f64) -> f64 {
    (x * 1e3 + 1e-9).floor().max(0.0) / 1e3
}
fn mm_ceil(x: f64) -> f64 {
    (x * 1e3 - 1e-9).ceil() / 1e3
}
fn mm_round(x: f64) -> f64 {
    (x * 1e3).round() / 1e3
}

/// A step with no motion (`nop`; `open` with the command changed).
fn still(situation: &ContactSituation, transition: Option<TransitionClass>) -> ProgramStep {
    ProgramStep::still(Command::Nop, situation.to_string(), transition)
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.quaternion();
    [c.w, c.i, c.j, c.k]
}

/// The slope of a piece along `d` starting in situation `part`.
fn slope_of(scene: &Scene, d: &Vector3<f64>, part: &ContactSituation, end: CableEnd) -> Slope {
    let sin = SLOPE_FACE_DEG.to_radians().sin();
    let elevation = d.z.clamp(-1.0, 1.0).asin();
    if elevation.abs() < SLOPE_FACE_DEG.to_radians() || Vector3::new(d.x, d.y, 0.0).norm() < sin {
        return Slope::None;
    }
    let follows = end_face(part, end)
        .and_then(|f| scene.face_by_name(f))
        .map(|f| scene.faces()[f].normal)
        .is_some_and(|n| n.z < SLOPE_FACE_DEG.to_radians().cos() && n.dot(d).abs() < sin);
    if follows {
        Slope::FollowFace
    } else {
        Slope::Degrees(elevation.to_degrees())
    }
}

/// Angles of the cable tangent at the grip to `faces`, in words.
fn orientation_words(scene: &Scene, q: &UnitQuaternion<f64>, faces: &[usize]) -> String {
    let t = q * Vector3::x();
    let angles: Vec<String> = faces
        .iter()
        .map(|&f| {
            let face = &scene.faces()[f];
            format!("{:.0}° to {}", t.dot(&face.normal).abs().clamp(0.0, 1.0).asin().to_degrees(), face.name)
        })
        .collect();
    if angles.is_empty() {
        "as demonstrated".into()
    } else {
        format!("tangent {}", angles.join(", "))
    }
}

/// The faces the manipulated end touches in stable states of `runs`, one
/// per plane direction, in order of first contact.
fn end_faces(scene: &Scene, runs: &[Run], end: CableEnd) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for r in runs.iter().filter(|r| r.stable()) {
        let Some(s) = r.part.end_state(end) else { continue };
        let names = match s.env() {
            EnvPrimitive::Face(n) | EnvPrimitive::Edge(n) | EnvPrimitive::Vertex(n) => {
                crate::contact::face_numbers(n).unwrap_or_default()
            }
            _ => continue,
        };
        for k in names {
            let Some(f) = scene.face_by_name(&format!("F{k}")) else { continue };
            let n = scene.faces()[f].normal;
            if !out.iter().any(|&g| scene.faces()[g].normal.cross(&n).norm() < 1e-6) {
                out.push(f);
            }
        }
    }
    out
}

/// A transition between two stable runs, through transient or in-stable runs.
struct Unit {
    from: ContactSituation,
    to: ContactSituation,
    /// The first T/I situation on the way, if any.
    via: Option<ContactSituation>,
    passed: Vec<ContactState>,
    /// The first sample after `from`.
    leave: usize,
    /// The first sample of `to`.
    stop: usize,
}

/// The unstable edge between the faces the end lies on in `from` and in
/// `to`, as the end's contact state: an end that goes from a face to a
/// neighbouring one crosses their common edge, even where it did so
/// between two records (a convex edge is left in a flick).
fn crossed_edge(
    scene: &Scene,
    params: &StabilityParams,
    from: &ContactSituation,
    to: &ContactSituation,
    end: CableEnd,
) -> Option<ContactState> {
    let (a, b) = (end_face(from, end)?, end_face(to, end)?);
    let (fa, fb) = (scene.face_by_name(a)?, scene.face_by_name(b)?);
    if fa == fb {
        return None;
    }
    let e = scene.edges().iter().position(|e| e.faces.contains(&fa) && e.faces.contains(&fb))?;
    let stability = feature_stability(scene, FeatureRef::Edge(e), params);
    let cable = from.end_state(end)?.cable();
    let name = scene.edges()[e].name.clone();
    (stability != Stability::Stable)
        .then(|| ContactState::new(cable, EnvPrimitive::Edge(name), stability, Dimension::Point).ok())
        .flatten()
}

fn units(scene: &Scene, params: &StabilityParams, runs: &[Run], end: CableEnd) -> Vec<Unit> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < runs.len() {
        if !runs[k].stable() {
            k += 1;
            continue;
        }
        let mut j = k + 1;
        let mut passed: Vec<ContactState> = Vec::new();
        while j < runs.len() && !runs[j].stable() {
            for s in runs[j].part.states().iter().filter(|s| s.stability() != Stability::Stable) {
                if passed.last() != Some(s) {
                    passed.push(s.clone());
                }
            }
            j += 1;
        }
        if j < runs.len() {
            let (from, to) = (runs[k].part.clone(), runs[j].part.clone());
            let mut via = (j > k + 1).then(|| runs[k + 1].part.clone());
            if via.is_none() {
                if let Some(edge) = crossed_edge(scene, params, &from, &to, end) {
                    let states = from.states().iter().map(|s| {
                        if Some(s) == from.end_state(end) && s.cable() != CablePrimitive::Edge {
                            edge.clone()
                        } else {
                            s.clone()
                        }
                    });
                    via = ContactSituation::new(states).ok();
                    passed.push(edge);
                }
            }
            out.push(Unit { from, to, via, passed, leave: runs[k].last + 1, stop: runs[j].first });
        }
        k = j;
    }
    out
}

/// Whether a transition changes only what a motion along `d` does not rely
/// on: the manipulated end's state stays, no transient or in-stable state
/// of the end is passed, and the body's contacts the motion presses on
/// stay ([`relied_on`]).
fn incidental(scene: &Scene, u: &Unit, end: CableEnd, d: &Vector3<f64>) -> bool {
    let is_end = |s: &ContactState| s.cable() != CablePrimitive::Edge;
    relied_on(scene, u.from.states(), end, Some(d)) == relied_on(scene, u.to.states(), end, Some(d))
        && !u.passed.iter().any(is_end)
}

/// Drafting state: the rows so far, and what the next rows need to know.
struct Drafter<'a> {
    scene: &'a Scene,
    trace: &'a Trace,
    runs: &'a ContactRuns,
    pieces: &'a Pieces,
    end: CableEnd,
    faces: Vec<usize>,
    drafts: Vec<Draft>,
    /// The orientation the robot holds after the rows so far.
    orientation: UnitQuaternion<f64>,
    /// Free-space pieces not yet made rows: (first, last sample).
    pending_free: Vec<(usize, usize)>,
}

impl Drafter<'_> {
    /// The grip point at record `i`, as demonstrated (lengths and distances).
    fn pos(&self, i: usize) -> Vector3<f64> {
        self.trace.records[i].pose.translation.vector
    }

    /// The direction of the motion from record `a` to `b`, from the averaged
    /// motion (jitter at the ends does not tilt it).
    fn direction(&self, a: usize, b: usize) -> Vector3<f64> {
        direction_of(&(self.pieces.positions[b] - self.pieces.positions[a]))
    }

    fn rot(&self, i: usize) -> UnitQuaternion<f64> {
        self.trace.records[i].pose.rotation
    }

    /// The orientation a piece from `a` to `b` sets, if it turns the gripper enough.
    fn turn(&self, a: usize, b: usize) -> Option<UnitQuaternion<f64>> {
        (self.rot(a).angle_to(&self.rot(b)).to_degrees() > TURN_DEG).then(|| self.rot(b))
    }

    /// Adds a move; `orientation` the one it sets, if any.
    fn push_move(&mut self, mut step: ProgramStep, orientation: Option<UnitQuaternion<f64>>, press: bool) {
        let first = !self.drafts.iter().any(|d| d.step.command == Command::Move);
        if let Some(q) = orientation {
            self.orientation = q;
            step.orientation = Some(quat(&q));
        }
        step.orientation_words = if orientation.is_some() || first {
            orientation_words(self.scene, &self.orientation, &self.faces)
        } else {
            "unchanged".into()
        };
        let expect = step.situation.parse().ok();
        self.drafts.push(Draft { step, press, expect });
    }

    /// A transfer of the demonstrated motion from `a` to `b`.
    fn transfer(&mut self, a: usize, b: usize) {
        let c = self.pos(b) - self.pos(a);
        let d = self.direction(a, b);
        let part = self.runs.at(a).part.clone();
        let slope = slope_of(self.scene, &d, &part, self.end);
        let length = mm_round(c.dot(&d)).max(1e-3);
        let step = ProgramStep {
            command: Command::Move,
            transition: Some(TransitionClass::Transfer),
            situation: part.to_string(),
            direction: d.into(),
            direction_words: format!(
                "{}, fixed distance {:.0} mm",
                direction_words(&d, &slope, end_face(&part, self.end)),
                length * 1e3
            ),
            slope,
            min_distance_m: length,
            max_distance_m: length,
            fixed_distance_m: Some(length),
            ..still(&part, None)
        };
        let turn = self.turn(a, b);
        self.push_move(step, turn, false);
    }

    fn flush_free(&mut self) {
        for (a, b) in std::mem::take(&mut self.pending_free) {
            self.transfer(a, b);
        }
    }

    /// The rows of a piece from `a` to `b` holding transitions `inside`.
    fn transitions(&mut self, a: usize, b: usize, inside: &[&Unit]) {
        let d = self.direction(a, b);
        let turn = self.turn(a, b);
        let mut reference = a;
        for (k, u) in inside.iter().enumerate() {
            if k == 0 && !self.pending_free.is_empty() {
                let from = self.pending_free[0].0;
                let disp = self.pos(u.stop) - self.pos(from);
                if (disp - d * disp.dot(&d)).norm() <= FREE_LATERAL {
                    reference = from;
                    self.pending_free.clear();
                } else {
                    self.flush_free();
                }
            }
            let class = TransitionClass::between(&u.from, &u.to, &u.passed);
            let dist = (self.pos(u.stop) - self.pos(reference)).dot(&d).max(0.0);
            let slope = slope_of(self.scene, &d, &u.from, self.end);
            let target = u.via.as_ref().unwrap_or(&u.to);
            let step = ProgramStep {
                command: Command::Move,
                transition: Some(class),
                situation: target.to_string(),
                direction: d.into(),
                direction_words: direction_words(&d, &slope, end_face(&u.from, self.end)),
                slope,
                min_distance_m: mm_floor(dist - (0.010 + dist / 4.0)),
                max_distance_m: mm_ceil(dist + 0.015 + dist / 2.0),
                passed: u.passed.iter().map(ToString::to_string).collect(),
                ..still(target, None)
            };
            self.push_move(step, if k == 0 { turn } else { None }, false);
            if let Some(last) = self.drafts.last_mut() {
                last.expect = Some(u.to.clone());
            }
            if u.via.is_some() {
                self.drafts.push(Draft {
                    step: still(&u.to, Some(class)),
                    press: false,
                    expect: Some(u.to.clone()),
                });
            }
            if class == TransitionClass::Establishing {
                // Sized in stage 5; the formula's length until then.
                let step = ProgramStep {
                    command: Command::Move,
                    transition: Some(TransitionClass::Transfer),
                    situation: u.to.to_string(),
                    direction: d.into(),
                    direction_words: words_axis(&d),
                    ..still(&u.to, None)
                };
                self.push_move(step, None, true);
            }
            reference = u.stop;
        }
    }
}

/// Stage 4: the rows of the program (see the module docs); `end` is the
/// manipulated end, `params` the stability parameters the situations were
/// classified with.
pub fn steps(
    scene: &Scene,
    params: &StabilityParams,
    trace: &Trace,
    runs: &ContactRuns,
    pieces: &Pieces,
    end: CableEnd,
) -> Steps {
    let done = trace.records.iter().position(|r| r.goal).unwrap_or(trace.records.len());
    let guided = |u: &Unit| trace.records[u.leave.saturating_sub(1)].in_goal_hole;
    let all: Vec<Unit> =
        units(scene, params, &runs.runs, end).into_iter().filter(|u| u.stop <= done && !guided(u)).collect();
    let first = &runs.runs[0].part;
    let mut drafter = Drafter {
        scene,
        trace,
        runs,
        pieces,
        end,
        faces: end_faces(scene, &runs.runs, end),
        drafts: vec![Draft { step: still(first, None), press: false, expect: Some(first.clone()) }],
        orientation: trace.records[0].pose.rotation,
        pending_free: Vec::new(),
    };
    for p in &pieces.pieces {
        let (a, b) = (p.first, p.last);
        let d = direction_of(&(pieces.positions[b] - pieces.positions[a]));
        let at = |i: usize| trace.records[i].pose.translation.vector;
        let through = |u: &Unit| (at(b) - at(u.stop)).dot(&d) > PASS_THROUGH_M;
        let inside: Vec<&Unit> = all
            .iter()
            .filter(|u| a <= u.leave && u.leave < b && !incidental(scene, u, end, &d) && !through(u))
            .collect();
        if !inside.is_empty() {
            drafter.transitions(a, b, &inside);
        } else if runs.at(a).part.states().iter().any(ContactState::touches_environment) {
            drafter.flush_free();
            drafter.transfer(a, b);
        } else {
            drafter.pending_free.push((a, b));
        }
    }
    drafter.flush_free();
    let mut open = still(&runs.at(trace.records.len() - 1).part, None);
    open.command = Command::Open;
    open.situation = String::new();
    drafter.drafts.push(Draft { step: open, press: false, expect: None });
    Steps { drafts: drafter.drafts }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_direction_in_words_whatever_its_length() {
        // A pivoted push's whole travel, 0.165 m, mostly along +x: every
        // component is under 0.2 m, but the direction is not.
        let travel = Vector3::new(0.16, 0.0, 0.04);
        assert_eq!(words_axis(&travel), "positive X, positive Z");
        assert_eq!(words_axis(&travel.normalize()), "positive X, positive Z");
        assert_eq!(words_axis(&Vector3::new(0.0, -3.0, 0.5)), "negative Y");
    }
}
