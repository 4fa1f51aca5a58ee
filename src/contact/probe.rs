//! Stability by simulation: [`probe_stability`] checks a feature's class by
//! trying it, the way the geometric class of [`super::stability`] is derived.
//!
//! The geometric argument is about the cable's end sliding on a face A
//! toward the feature, pressed onto A, the cable held at ψ to A. The probe
//! does exactly that, in the simulator, from every face A of the feature
//! (each arrival) and under small perturbations (±10° on ψ at 45°;
//! sideways offsets of the start can be added in [`ProbeSettings`]): the
//! end is put down on A a little before the feature, pressed by the
//! transfer depth, and slid toward the feature until it leaves the arrival
//! face, and on: a little (4 mm in the paper's hold), and further while
//! the end rests in a state that is not stable, as a guarded move carries
//! it on, until it leaves that state, the gripper's force passes
//! [`ProbeSettings::force_limit`] or the run-up is used up twice over (an
//! end perched on a convex edge goes over it: pressed, the cable first
//! takes up centimetres of the motion by bending before friction lets it
//! slide over). Then, from where it came to rest, small motions (2 mm
//! toward the feature and both ways along it) follow. Each run ends in a
//! state of the end.
//!
//! - every run ends at the feature: it holds the end, **S** (for an edge,
//!   sliding along it into the corner at its end still counts as held; for
//!   a vertex, ending in one of its concave edges, or sliding along one into
//!   the corner at its other end);
//! - no run ends there, and from each arrival face every run ends in one and
//!   the same state in contact: the end passes on to a known neighbour, **T**;
//! - anything else: **I**. That is different outcomes under small
//!   perturbations, the end losing contact, or a run that the quasi-static
//!   simulator cannot follow. The last happens when the end falls off a
//!   convex edge and no equilibrium is found near the last one, even as a
//!   snap-through; where the end lands is then not known.
//!
//! # Holds
//!
//! A run's start is the cable held straight, by a [`ProbeHold`]: the free
//! length ℓ, the angle ψ, the press d and the clamp. The paper's hold comes
//! first (the task's ℓ, 45°, 1 cm, the 15 mm gripper sphere); where it is
//! out of reach from a face (the sphere or the straight cable would be
//! inside a solid), the cable's heading is turned about the face normal,
//! and then the next hold is tried. Each arrival takes the first hold and
//! heading at which any of its runs is in reach, and reports that hold's
//! [`StabilityParams`]: the geometric class it is compared with is the one
//! computed with those. Arrivals with no start in reach, or whose start
//! the simulator fails to reach, are skipped; with none left the feature is
//! not probed.
//!
//! Inside the 12 mm bores no 15 mm gripper fits, and from outside the
//! cable cannot arrive on a bore's ceiling (it would leave the ceiling
//! downward while the sphere stays 15 mm above the floor) or its back wall
//! (ψ near 90°). So [`ProbeSettings::nominal`] goes on with a thin clamp, no
//! wider than the cable, nearly flat on the face (ψ = 11°, which fits a
//! 12 mm bore with its perturbations), at free lengths of 2.5 and 1.5 cm
//! (the shorter fits the 15 mm bore B with the heading turned 60°), pressed
//! by 8 % of the free length (β ≈ 4° at both), sliding 1 mm on. Back walls
//! are then reached only from the faces beside them. The class is a
//! property of the cable's contact with the environment; the gripper's size
//! only limits which robot reaches it. The flat hold's β differs from the
//! paper's 31°, but every edge in the bores is a right angle, concave or
//! convex, whose class is the same for any β between 0 and ψ (α_c is at
//! least 106.7°, above 90°; a 90° drop exceeds ψ), so the agreement there
//! holds for the paper's hold too.
//!
//! What "held" means is shared with the geometric rule: the end stays in
//! the corner of the feature, or slides from it along a concave edge into
//! the next corner (an edge's end into the vertex at its end and on along
//! that vertex's concave edges; a vertex's end along one of its concave
//! edges to the vertex at its other end). By the paper's strict wording a
//! small motion that moves the end from V124 into E24 changes the state;
//! here it stays held, as an end sliding along E14 stays held.
//!
//! Only the free stretch is simulated: the probe's cable is the scene's cut
//! at the grip, which is clamped (position and tangent), so the part behind
//! it has no effect on the end. Its segments are the scene cable's, or
//! shorter, so that the free stretch has at least [`MIN_FREE_SEGMENTS`];
//! its solver tolerance and contact stiffness are the whole cable's.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::classify::classify;
use super::stability::{StabilityParams, NOMINAL_GRIP_ANGLE_DEG, NOMINAL_PRESS_DEPTH};
use super::state::Stability;
use crate::dlo::{CableEnd, Dlo, Grip, GRAVITY};
use crate::scene::{FeatureRef, Scene, GRIPPER_RADIUS};
use crate::sim::{gripper_collides, RodModel, SimError, StepStatus, Workspace, World};

/// How the probe holds the cable at a run's start (see the module
/// documentation). SI units, angles in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeHold {
    /// Free length ℓ between the grip and the probed end, m.
    pub free_length: f64,
    /// The cable's angle ψ to the arrival face.
    pub grip_angle_deg: f64,
    /// The transfer pressing the end onto the arrival face, d, m.
    pub press_depth: f64,
    /// Radius of the clamp's collision sphere around the grip point, m.
    pub gripper_radius: f64,
    /// Gap between the end and the arrival face before the press, m.
    pub lift: f64,
    /// How far before the feature the end is put down, m.
    pub run_up: f64,
    /// How far the gripper slides on at least once the end has left the
    /// arrival face, m (see the module documentation for further).
    pub run_on: f64,
    /// Turns of the cable's heading about the arrival face's normal, away
    /// from straight at the feature, tried in order until a start is in
    /// reach.
    pub heading_turns_deg: Vec<f64>,
}

impl ProbeHold {
    /// The geometric argument's parameters for this hold of `cable`.
    pub fn params(&self, cable: &Dlo) -> StabilityParams {
        StabilityParams {
            friction: cable.friction,
            bending_stiffness: cable.bending_stiffness,
            free_length: self.free_length,
            grip_angle_deg: self.grip_angle_deg,
            press_depth: self.press_depth,
        }
    }
}

/// Settings of the stability probe. SI units, angles in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSettings {
    /// The cable end that is probed.
    pub end: CableEnd,
    /// The holds tried in order, per arrival face.
    pub holds: Vec<ProbeHold>,
    /// Perturbations of ψ tried, at ψ = 45°; other holds take them in
    /// proportion to the room ψ has to 0° and 90° (min(ψ, 90° − ψ) / 45°).
    pub angle_offsets_deg: Vec<f64>,
    /// Sideways offsets of the start along the feature tried, m.
    pub side_offsets: Vec<f64>,
    /// Length of the small motions after the slide, m.
    pub small_motion: f64,
    /// The gripper force at which a feature blocks the run on past it, N
    /// (the guarded moves' 5 N).
    pub force_limit: f64,
}

impl ProbeSettings {
    /// The paper's hold first (45° grip, 1 cm transfer, the 15 mm gripper,
    /// `cable` gripped as `grip`), then the thin clamp's holds for the bores
    /// at 2.5 and 1.5 cm (see the module documentation).
    pub fn nominal(cable: &Dlo, grip: Grip) -> Self {
        let turns =
            |t: &[f64]| -> Vec<f64> { std::iter::once(0.0).chain(t.iter().flat_map(|&a| [a, -a])).collect() };
        // The thin clamp: ψ = 11° fits a 12 mm bore with the ±2.4° offsets; the
        // press keeps β ≈ 4° at both free lengths.
        let thin = |free_length: f64| ProbeHold {
            free_length,
            grip_angle_deg: 11.0,
            press_depth: 0.08 * free_length,
            gripper_radius: cable.radius,
            lift: 0.001,
            run_up: 0.005,
            run_on: 0.001,
            heading_turns_deg: turns(&[30.0, 60.0]),
        };
        ProbeSettings {
            end: grip.end,
            holds: vec![
                ProbeHold {
                    free_length: grip.distance,
                    grip_angle_deg: NOMINAL_GRIP_ANGLE_DEG,
                    press_depth: NOMINAL_PRESS_DEPTH,
                    gripper_radius: GRIPPER_RADIUS,
                    lift: 0.003,
                    run_up: 0.008,
                    run_on: 0.004,
                    heading_turns_deg: turns(&[30.0]),
                },
                thin(0.025),
                thin(0.015),
            ],
            angle_offsets_deg: vec![-10.0, 0.0, 10.0],
            side_offsets: vec![0.0],
            small_motion: 0.002,
            force_limit: 5.0,
        }
    }
}

/// The outcomes of one arrival face.
#[derive(Clone, Debug, PartialEq)]
pub struct Arrival {
    /// The face the end slid on.
    pub face: String,
    /// The hold's parameters: the geometric class of this arrival is the
    /// one computed with these.
    pub params: StabilityParams,
    /// The turn of the cable's heading from straight at the feature, degrees.
    pub heading_turn_deg: f64,
    /// How many of the perturbed runs were in reach at that hold and
    /// heading (the others are left out; one alone cannot show outcomes
    /// that differ under perturbation).
    pub runs: usize,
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
    s.holds.iter().try_for_each(check_hold)?;
    let name = scene.feature_name(feature).to_string();
    let mut arrivals = Vec::new();
    for &face in &faces {
        let Some(u) = approach_direction(scene, feature, face, &point) else { continue };
        let n = scene.faces()[face].normal;
        let side = along.map_or_else(|| n.cross(&u), |a| a.normalize());
        let path = Path { point, u, n, side };
        if let Some(Reached { hold, turn, runs, outcomes }) = arrive(scene, s, &path)? {
            arrivals.push(Arrival {
                face: scene.faces()[face].name.clone(),
                params: hold.params(scene.cable()),
                heading_turn_deg: turn,
                runs,
                outcomes,
            });
        }
    }
    let mut held = vec![name];
    let concave_edges =
        |v: usize| scene.vertices()[v].edges.iter().map(|&e| &scene.edges()[e]).filter(|e| !e.convex);
    match feature {
        FeatureRef::Edge(i) => {
            for &v in scene.edges()[i].vertices.iter().flatten() {
                held.push(scene.vertices()[v].name.clone());
                held.extend(concave_edges(v).map(|e| e.name.clone()));
            }
        }
        FeatureRef::Vertex(i) => {
            for e in concave_edges(i) {
                held.push(e.name.clone());
                held.extend(e.vertices.iter().flatten().map(|&v| scene.vertices()[v].name.clone()));
            }
        }
        FeatureRef::Face(_) => {}
    }
    let class = judge(&held, &arrivals);
    Ok(ProbeReport { class, arrivals })
}

/// One arrival's geometry: the feature's point, the approach direction u in
/// the face (unit, toward the feature), the face's normal n and the
/// sideways direction of the small motions.
struct Path {
    point: Point3<f64>,
    u: Vector3<f64>,
    n: Vector3<f64>,
    side: Vector3<f64>,
}

/// An arrival that could be run: its hold, heading turn (degrees), how many
/// of its perturbed runs were in reach and their outcomes.
struct Reached<'s> {
    hold: &'s ProbeHold,
    turn: f64,
    runs: usize,
    outcomes: Vec<String>,
}

/// The first hold and heading at which any run of the arrival is in reach,
/// with the outcomes of its runs; None if there is none.
fn arrive<'s>(scene: &Scene, s: &'s ProbeSettings, path: &Path) -> Result<Option<Reached<'s>>, SimError> {
    let runs: Vec<(f64, f64)> =
        s.angle_offsets_deg.iter().flat_map(|&da| s.side_offsets.iter().map(move |&ds| (da, ds))).collect();
    for hold in &s.holds {
        let psi = hold.grip_angle_deg;
        let scale = psi.min(90.0 - psi).max(0.0) / NOMINAL_GRIP_ANGLE_DEG;
        for &turn in &hold.heading_turns_deg {
            let results: Vec<Result<Option<Vec<String>>, SimError>> = runs
                .par_iter()
                .map(|&(da, ds)| {
                    let angle = psi + da * scale;
                    let start =
                        path.point - path.u * (hold.run_up + press_slide(hold, angle, turn)) + path.side * ds;
                    run_arrival(scene, s, hold, path, &start, angle, turn)
                })
                .collect();
            let mut outcomes = Vec::new();
            let mut in_reach = 0;
            for r in results {
                if let Some(o) = r? {
                    outcomes.extend(o);
                    in_reach += 1;
                }
            }
            if in_reach > 0 {
                return Ok(Some(Reached { hold, turn, runs: in_reach, outcomes }));
            }
        }
    }
    Ok(None)
}

/// The fewest segments the probe's free stretch is cut into.
pub const MIN_FREE_SEGMENTS: usize = 8;

/// The probe's cable: the scene's, cut at the grip `free_length` (m) from
/// the probed end and clamped there, with the whole cable's load scale
/// (see the module documentation).
fn probe_model(cable: &Dlo, end: CableEnd, free_length: f64) -> Result<RodModel, SimError> {
    if !(free_length > 0.0 && free_length <= cable.length) {
        return Err(SimError::Input {
            field: "free_length",
            expected: "a hold's free length within the cable",
        });
    }
    let segment = cable.length / cable.segments as f64;
    let segments = ((free_length / segment).ceil() as usize).max(MIN_FREE_SEGMENTS);
    let cut = Dlo { length: free_length, segments, ..cable.clone() };
    let whole_weight = cable.mass_per_length * cable.length * GRAVITY;
    RodModel::new(&cut, Grip { end, distance: free_length })?.with_force_scale(whole_weight)
}

/// Checks a hold's numbers: finite, positive where they are lengths.
fn check_hold(hold: &ProbeHold) -> Result<(), SimError> {
    let lengths = [hold.press_depth, hold.lift, hold.run_up, hold.run_on];
    let finite = lengths.iter().chain([&hold.grip_angle_deg, &hold.gripper_radius]).all(|v| v.is_finite());
    if !finite || lengths.iter().any(|&v| v < 0.0) || hold.gripper_radius < 0.0 {
        return Err(SimError::Input { field: "probe hold", expected: "finite, non-negative lengths" });
    }
    if !(0.0..90.0).contains(&hold.grip_angle_deg) {
        return Err(SimError::Input {
            field: "grip_angle_deg",
            expected: "a hold's angle in [0, 90) degrees",
        });
    }
    Ok(())
}

/// The class from the outcomes (see the module documentation). `held`
/// names the features where the end counts as still held: the feature
/// itself, for an edge the vertices at its ends and their concave edges,
/// into which a wedged end may slide along the edge (under gravity on an
/// inclined edge), and for a vertex its concave edges and the vertices at
/// their ends.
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

/// What a slide's move that did not converge makes of its run: out of reach
/// (None) where the clamp would touch the scene, else an outcome that the
/// simulator could not follow, marked `?`.
fn cut_short(status: StepStatus, end_state: &str) -> Option<Vec<String>> {
    (status != StepStatus::GripperCollision).then(|| vec![format!("{end_state}?")])
}

/// Newton iterations per increment in the probe's runs: an end wedged in a
/// corner and dragged along it (the small motions along E45) takes up to
/// about a thousand at the onset of slip, more than the simulator's default.
const PROBE_ITERATIONS: usize = 1000;

/// The slide's increment, m.
const STEP: f64 = 1e-3;

/// How far the press slides the end toward the feature, m: d tan ψ along
/// the cable's heading (see the module documentation), its part along the
/// path for a heading turned `turn_deg`.
fn press_slide(hold: &ProbeHold, angle_deg: f64, turn_deg: f64) -> f64 {
    hold.press_depth * angle_deg.to_radians().tan() * turn_deg.to_radians().cos()
}

/// One run: put the end down on the face before the feature, press, slide
/// past it, then the small motions, the cable held as `hold` at `angle_deg`
/// to the face, its heading turned `turn_deg`. None when the start is out of
/// reach.
fn run_arrival(
    scene: &Scene,
    s: &ProbeSettings,
    hold: &ProbeHold,
    path: &Path,
    start: &Point3<f64>,
    angle_deg: f64,
    turn_deg: f64,
) -> Result<Option<Vec<String>>, SimError> {
    let Path { u, n, side, .. } = path;
    let model = probe_model(scene.cable(), s.end, hold.free_length)?;
    let r = model.dlo.radius;
    let psi = angle_deg.to_radians();
    let tip = start + n * (r + hold.lift);
    // The heading turned about the face normal; the end still slides on
    // toward the feature, with the cable at an angle to its path.
    let heading =
        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(*n), turn_deg.to_radians()) * u;
    let tangent = heading * psi.cos() - n * psi.sin();
    let grip = tip - tangent * hold.free_length;
    let rotation =
        UnitQuaternion::rotation_between(&Vector3::x(), &tangent).unwrap_or_else(UnitQuaternion::identity);
    let pose = Isometry3::from_parts(Translation3::from(grip.coords), rotation);
    if gripper_collides(scene, &pose, hold.gripper_radius) {
        return Ok(None);
    }
    let mut w = World::new(scene, model, &pose)?;
    w.options.gripper_radius = hold.gripper_radius;
    w.options.max_iterations = PROBE_ITERATIONS;
    if w.state.nodes.iter().any(|x| scene.contains_point(&Point3::from(*x))) {
        return Ok(None);
    }
    let end = s.end;
    let tip_state = |w: &World<&Scene>| -> String {
        classify(w.env, &w.model, &w.state).end_state(end).map(ToString::to_string).unwrap_or_default()
    };
    // The gripper moved by d: the simulator's status and the gripper force (N).
    let push = |w: &mut World<&Scene>, d: Vector3<f64>| -> Result<(StepStatus, f64), SimError> {
        let mut p = w.state.pose;
        p.translation.vector += d;
        let r = w.move_to(&p)?;
        Ok((r.status, r.wrench.force.norm()))
    };
    let go = |w: &mut World<&Scene>, d: Vector3<f64>| -> Result<StepStatus, SimError> { Ok(push(w, d)?.0) };
    // Settle, put down, press.
    for d in [Vector3::zeros(), -n * (hold.lift + hold.press_depth)] {
        if go(&mut w, d)? != StepStatus::Converged {
            return Ok(None);
        }
    }
    let on_arrival_face = tip_state(&w);
    let on_a_face = classify(w.env, &w.model, &w.state)
        .end_state(end)
        .is_some_and(|st| matches!(st.env(), crate::contact::EnvPrimitive::Face(_)));
    // Slide toward the feature until the end leaves the arrival face, then
    // on for `run_on` (a transient end passes on to the next face there).
    // The clamp must clear the scene all the way: a run on which it would
    // not is out of reach, like its start.
    let reach = 2.0 * (hold.run_up + press_slide(hold, angle_deg, turn_deg));
    let steps = if on_a_face { (reach / STEP).ceil() as usize } else { 0 };
    for _ in 0..steps {
        let status = go(&mut w, u * STEP)?;
        if status != StepStatus::Converged {
            return Ok(cut_short(status, &tip_state(&w)));
        }
        if tip_state(&w) != on_arrival_face {
            break;
        }
    }
    let status = go(&mut w, u * hold.run_on)?;
    if status != StepStatus::Converged {
        return Ok(cut_short(status, &tip_state(&w)));
    }
    // On from there while the end rests in a state that is not stable (an
    // end perched on a convex edge), as a guarded move carries it on (it
    // cannot stop there), until the end leaves it, the feature blocks the
    // gripper (its force passes the limit) or the reach is used up.
    let arrived = tip_state(&w);
    let unstable = |w: &World<&Scene>| {
        classify(w.env, &w.model, &w.state)
            .end_state(end)
            .is_some_and(|st| st.stability() != Stability::Stable)
    };
    let mut on = hold.run_on;
    while on < reach && unstable(&w) && tip_state(&w) == arrived {
        let (status, force) = push(&mut w, u * STEP)?;
        if status != StepStatus::Converged {
            return Ok(cut_short(status, &tip_state(&w)));
        }
        on += STEP;
        if force > s.force_limit {
            break;
        }
    }
    // The small motions; one the clamp cannot make is left out.
    let mut outcomes = vec![tip_state(&w)];
    for d in [*u, *side, -side] {
        let mut moved = World {
            env: w.env,
            model: w.model.clone(),
            state: w.state.clone(),
            workspace: Workspace::new(),
            options: w.options.clone(),
        };
        match go(&mut moved, d * s.small_motion)? {
            StepStatus::Converged => outcomes.push(tip_state(&moved)),
            StepStatus::GripperCollision => {}
            _ => outcomes.push(format!("{}?", tip_state(&moved))),
        }
    }
    Ok(Some(outcomes))
}
