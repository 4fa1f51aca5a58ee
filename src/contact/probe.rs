//! Stability by simulation: [`probe_stability`] checks a feature's class by
//! trying it, the way the geometric class of [`super::stability`] is derived.
//!
//! The geometric argument is about the cable's end sliding on a face A
//! toward the feature, pressed onto A, the cable held at ψ to A. The probe
//! does exactly that, in the simulator, from every face A of the feature
//! (each arrival) and under small perturbations (±10° on ψ; sideways
//! offsets of the start can be added in [`ProbeSettings`]): the end is put down on A a little before the
//! feature, pressed by the transfer depth, and slid toward the feature
//! until it leaves the arrival face, and 4 mm on; then, from where it came
//! to rest, small motions (2 mm along the feature and toward it) follow. Each run ends in a state of the end.
//!
//! - every run ends at the feature: it holds the end, **S** (for an edge,
//!   sliding along it into the corner at its end still counts as held);
//! - no run ends there, and from each arrival face every run ends in one and
//!   the same state in contact: the end passes on to a known neighbour, **T**;
//! - anything else: **I**. That is different outcomes under small
//!   perturbations, the end losing contact, or a run that the quasi-static
//!   simulator cannot follow. The last happens when the end falls off a
//!   convex edge and no equilibrium is found near the last one, even as a
//!   snap-through; where the end lands is then not known.
//!
//! Where the cable held straight at the feature is out of reach (the 15 mm
//! gripper sphere or the straight cable would be inside a solid), its
//! heading is turned about the face normal, 30° either way (one heading for
//! all runs of an arrival: the first at which any is in reach), and the end
//! slides on toward the feature all the same. Arrivals with no start in
//! reach, or whose start the simulator fails to reach, are skipped; with
//! none left the feature is not probed.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::classify::classify;
use super::state::Stability;
use crate::dlo::Grip;
use crate::scene::{FeatureRef, Scene};
use crate::sim::{gripper_collides, Environment, RodModel, SimError, StepStatus, Workspace, World};

/// Settings of the stability probe. SI units, angles in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSettings {
    /// How the gripper holds the cable.
    pub grip: Grip,
    /// The cable's angle ψ to the arrival face.
    pub grip_angle_deg: f64,
    /// Perturbations of ψ tried, added to `grip_angle_deg`.
    pub angle_offsets_deg: Vec<f64>,
    /// Sideways offsets of the start along the feature tried, m.
    pub side_offsets: Vec<f64>,
    /// Turns of the cable's heading about the arrival face's normal, away
    /// from straight at the feature, tried in order until a start is in
    /// reach, degrees.
    pub heading_turns_deg: Vec<f64>,
    /// How far before the feature the end is put down, m.
    pub run_up: f64,
    /// How far the gripper slides on once the end has left the arrival face, m.
    pub run_on: f64,
    /// The transfer pressing the end onto the arrival face, m.
    pub press_depth: f64,
    /// Length of the small motions after the slide, m.
    pub small_motion: f64,
}

impl ProbeSettings {
    /// The paper's setting: 45° grip, 1 cm transfer, for a cable gripped as `grip`.
    pub fn nominal(grip: Grip) -> Self {
        ProbeSettings {
            grip,
            grip_angle_deg: super::stability::NOMINAL_GRIP_ANGLE_DEG,
            angle_offsets_deg: vec![-10.0, 0.0, 10.0],
            side_offsets: vec![0.0],
            heading_turns_deg: vec![0.0, 30.0, -30.0],
            run_up: 0.008,
            run_on: 0.004,
            press_depth: super::stability::NOMINAL_PRESS_DEPTH,
            small_motion: 0.002,
        }
    }
}

/// The outcomes of one arrival face.
#[derive(Clone, Debug, PartialEq)]
pub struct Arrival {
    /// The face the end slid on.
    pub face: String,
    /// The end's final state of every run and small motion, in the paper's notation.
    pub outcomes: Vec<String>,
}

/// What the probe found.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeReport {
    /// The probed class; None when no arrival could be run.
    pub class: Option<Stability>,
    /// The outcomes per arrival face that could be run.
    pub arrivals: Vec<Arrival>,
}

/// Probes the stability of an edge or a vertex by simulation (see the module
/// documentation). Faces are stable by definition and return S at once.
pub fn probe_stability(
    scene: &Scene,
    feature: FeatureRef,
    s: &ProbeSettings,
) -> Result<ProbeReport, SimError> {
    let (point, along, faces) = match feature {
        FeatureRef::Face(_) => {
            return Ok(ProbeReport { class: Some(Stability::Stable), arrivals: Vec::new() })
        }
        FeatureRef::Edge(i) => {
            let e = &scene.edges()[i];
            (
                Point3::from((e.ends[0].coords + e.ends[1].coords) * 0.5),
                Some(e.ends[1] - e.ends[0]),
                e.faces.to_vec(),
            )
        }
        FeatureRef::Vertex(i) => {
            let v = &scene.vertices()[i];
            (v.position, None, v.faces.clone())
        }
    };
    let name = scene.feature_name(feature).to_string();
    let mut arrivals = Vec::new();
    for &face in &faces {
        let Some(u) = approach_direction(scene, feature, face, &point) else { continue };
        let n = scene.faces()[face].normal;
        let side = along.map_or_else(|| n.cross(&u), |a| a.normalize());
        let runs: Vec<(f64, f64)> = s
            .angle_offsets_deg
            .iter()
            .flat_map(|&da| s.side_offsets.iter().map(move |&ds| (da, ds)))
            .collect();
        // One heading for all runs of the arrival: the first at which any
        // run's start is in reach.
        let mut outcomes = Vec::new();
        for &turn in &s.heading_turns_deg {
            let results: Vec<Result<Option<Vec<String>>, SimError>> = runs
                .par_iter()
                .map(|&(da, ds)| {
                    let start = point - u * s.run_up + side * ds;
                    let hold = Hold { angle_deg: s.grip_angle_deg + da, turn_deg: turn };
                    run_arrival(scene, s, &start, &u, &n, &side, hold)
                })
                .collect();
            for r in results {
                if let Some(o) = r? {
                    outcomes.extend(o);
                }
            }
            if !outcomes.is_empty() {
                break;
            }
        }
        if !outcomes.is_empty() {
            arrivals.push(Arrival { face: scene.faces()[face].name.clone(), outcomes });
        }
    }
    let mut held = vec![name];
    if let FeatureRef::Edge(i) = feature {
        for v in scene.edges()[i].vertices.iter().flatten() {
            let vertex = &scene.vertices()[*v];
            held.push(vertex.name.clone());
            held.extend(vertex.edges.iter().map(|&e| scene.edges()[e].name.clone()));
        }
    }
    let class = judge(&held, &arrivals);
    Ok(ProbeReport { class, arrivals })
}

/// The class from the outcomes (see the module documentation). `held`
/// names the features where the end counts as still held: the feature
/// itself, and for an edge the edges and vertices at its ends, into which a
/// wedged end may slide along the edge (under gravity on an inclined edge).
fn judge(held: &[String], arrivals: &[Arrival]) -> Option<Stability> {
    if arrivals.is_empty() {
        return None;
    }
    let feature_of = |o: &str| -> Option<String> {
        if o.ends_with('?') {
            return None; // the simulator could not follow: outcome unknown
        }
        o.split('/').nth(1).and_then(|e| e.split('^').next()).map(str::to_string)
    };
    let all: Vec<&String> = arrivals.iter().flat_map(|a| &a.outcomes).collect();
    if all.iter().all(|o| feature_of(o).is_some_and(|f| held.contains(&f))) {
        return Some(Stability::Stable);
    }
    let known_neighbour = arrivals.iter().all(|a| {
        let first = &a.outcomes[0];
        let moved_on = feature_of(first).is_some_and(|f| f != "N" && !held.contains(&f));
        moved_on && a.outcomes.iter().all(|o| o == first)
    });
    Some(if known_neighbour { Stability::Transient } else { Stability::Instable })
}

/// The direction in `face`'s plane from the face's inside toward the feature.
fn approach_direction(
    scene: &Scene,
    feature: FeatureRef,
    face: usize,
    point: &Point3<f64>,
) -> Option<Vector3<f64>> {
    let n = scene.faces()[face].normal;
    let candidates: Vec<Vector3<f64>> = match feature {
        FeatureRef::Edge(i) => {
            let e = &scene.edges()[i];
            let c = n.cross(&(e.ends[1] - e.ends[0])).normalize();
            vec![c, -c]
        }
        FeatureRef::Vertex(i) => {
            let v = &scene.vertices()[i];
            let mut w = Vector3::zeros();
            for &ei in &v.edges {
                let e = &scene.edges()[ei];
                if !e.faces.contains(&face) {
                    continue;
                }
                let other = if (e.ends[0] - v.position).norm() < (e.ends[1] - v.position).norm() {
                    e.ends[1]
                } else {
                    e.ends[0]
                };
                w += (other - v.position).normalize();
            }
            let w = w - n * n.dot(&w);
            if w.norm() < 1e-9 {
                return None;
            }
            vec![-w.normalize(), w.normalize()]
        }
        FeatureRef::Face(_) => return None,
    };
    // Toward the feature: a little back from it along -u lies on the face.
    candidates.into_iter().find(|u| {
        let back = point - u * 0.004;
        scene.distance_to_feature(FeatureRef::Face(face), &back) < 1e-6
    })
}

/// The slide's increment, m.
const STEP: f64 = 1e-3;

/// How the cable is held at a run's start: at `angle_deg` to the arrival
/// face, its heading turned `turn_deg` about the face normal (degrees).
#[derive(Clone, Copy)]
struct Hold {
    angle_deg: f64,
    turn_deg: f64,
}

/// One run: put the end down on the face before the feature, press, slide
/// past it, then the small motions, the cable held as `hold`. None when the
/// start is out of reach.
fn run_arrival(
    scene: &Scene,
    s: &ProbeSettings,
    start: &Point3<f64>,
    u: &Vector3<f64>,
    n: &Vector3<f64>,
    side: &Vector3<f64>,
    hold: Hold,
) -> Result<Option<Vec<String>>, SimError> {
    let Hold { angle_deg, turn_deg } = hold;
    let model = RodModel::new(scene.cable(), s.grip)?;
    let r = model.dlo.radius;
    let psi = angle_deg.to_radians();
    let lift = 0.003;
    let tip = start + n * (r + lift);
    // The heading turned about the face normal; the end still slides on
    // toward the feature, with the cable at an angle to its path.
    let heading =
        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(*n), turn_deg.to_radians()) * u;
    let tangent = heading * psi.cos() - n * psi.sin();
    let grip = tip - tangent * s.grip.distance;
    let rotation =
        UnitQuaternion::rotation_between(&Vector3::x(), &tangent).unwrap_or_else(UnitQuaternion::identity);
    let pose = Isometry3::from_parts(Translation3::from(grip.coords), rotation);
    if gripper_collides(scene, &pose) {
        return Ok(None);
    }
    let mut w = World::new(scene, model, &pose)?;
    if w.state.nodes.iter().any(|x| scene.contains_point(&Point3::from(*x))) {
        return Ok(None);
    }
    let end = s.grip.end;
    let tip_state = |w: &World<&Scene>| -> String {
        classify(w.env, &w.model, &w.state).end_state(end).map(ToString::to_string).unwrap_or_default()
    };
    let go = |w: &mut World<&Scene>, d: Vector3<f64>| -> Result<bool, SimError> {
        let mut p = w.state.pose;
        p.translation.vector += d;
        let r = w.move_to(&p)?;
        Ok(r.status == StepStatus::Converged)
    };
    // Settle, put down, press, slide on past the feature.
    if !(go(&mut w, Vector3::zeros())? && go(&mut w, -n * (lift + s.press_depth))?) {
        return Ok(None);
    }
    // Slide toward the feature until the end leaves the arrival face, then
    // on for `run_on` (a transient end passes on to the next face there).
    let on_arrival_face = tip_state(&w);
    let steps = ((s.run_up * 2.0) / STEP).ceil() as usize;
    for _ in 0..steps {
        if !go(&mut w, u * STEP)? {
            return Ok(Some(vec![format!("{}?", tip_state(&w))]));
        }
        if tip_state(&w) != on_arrival_face {
            break;
        }
    }
    if !go(&mut w, u * s.run_on)? {
        return Ok(Some(vec![format!("{}?", tip_state(&w))]));
    }
    let mut outcomes = vec![tip_state(&w)];
    for d in [*u, *side, -side] {
        let mut moved = World {
            env: w.env,
            model: w.model.clone(),
            state: w.state.clone(),
            workspace: Workspace::new(),
            options: w.options.clone(),
        };
        let ok = go(&mut moved, d * s.small_motion)?;
        outcomes.push(if ok { tip_state(&moved) } else { format!("{}?", tip_state(&moved)) });
    }
    Ok(Some(outcomes))
}
