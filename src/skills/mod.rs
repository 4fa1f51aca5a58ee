//! Skills: the guarded move, the one motion every later stage executes
//! (DESIGN §7; the paper's §6 execution).
//!
//! A guarded move drives the gripper along a [`MotionPrimitive`] in 1 mm
//! increments, each solved to equilibrium by the simulator, and classifies
//! the contact situation after every increment. It stops when the part of
//! the situation between the gripper and the manipulated end (the part the
//! paper's Fig. 7 writes) has changed to one whose states are all stable,
//! once the minimal distance is done; when the gripper force crosses the
//! wrench threshold; at the maximal distance; or, for a transfer, at its fixed
//! distance. Transient (T) and in-stable (I) states met on the way are
//! recorded: they are the states the transition passes through.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::contact::{
    classify_with, same_contact, ContactSituation, ContactState, Stability, StabilityParams, Tolerances,
};
use crate::scene::{FeatureRef, Scene};
use crate::sim::{SimError, StepReport, StepStatus, World, Wrench};

/// The simulator's work over a motion: its [`StepReport`]s summed (issue
/// 10's report: what a task costs, not only a microbenchmark).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SimCounts {
    /// Accepted increments.
    pub increments: usize,
    /// Newton iterations over all increments tried.
    pub newton_iterations: usize,
    /// Increments taken as a snap-through.
    pub snaps: usize,
}

impl SimCounts {
    /// Adds one simulator step.
    pub fn add_report(&mut self, r: &StepReport) {
        self.increments += r.increments;
        self.newton_iterations += r.iterations;
        self.snaps += r.snaps;
    }
}

impl std::ops::AddAssign for SimCounts {
    fn add_assign(&mut self, o: SimCounts) {
        self.increments += o.increments;
        self.newton_iterations += o.newton_iterations;
        self.snaps += o.snaps;
    }
}

impl std::iter::Sum for SimCounts {
    fn sum<I: Iterator<Item = SimCounts>>(iter: I) -> Self {
        let mut total = SimCounts::default();
        for c in iter {
            total += c;
        }
        total
    }
}

/// How the direction of a motion is tilted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Slope {
    /// The direction as given.
    None,
    /// The direction turned up (toward +z) by this angle, degrees, about the
    /// horizontal axis perpendicular to it.
    Degrees(f64),
    /// The direction projected into the plane of the face the manipulated end
    /// touches at the start (unchanged when it touches no face).
    FollowFace,
}

/// A motion primitive: where the gripper goes and how far (DESIGN §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionPrimitive {
    /// Direction of the gripper's translation (world frame; normalised on use).
    pub direction: Vector3<f64>,
    /// Tilt of the direction.
    pub slope: Slope,
    /// Gripper orientation to reach, by [`Self::turn_distance`] (or else
    /// the fixed distance, or else the minimal distance); `None` keeps the
    /// orientation.
    pub orientation: Option<UnitQuaternion<f64>>,
    /// The travel over which the orientation is reached, m (None: see
    /// [`Self::orientation`]). Unlike the minimal distance, it leaves the
    /// guard watching for transitions while the gripper turns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_distance: Option<f64>,
    /// No transition is expected before this distance, m.
    pub min_distance: f64,
    /// Beyond this distance the cable or the robot is at risk, m.
    pub max_distance: f64,
    /// A transfer: move exactly this far and stop, m.
    pub fixed_distance: Option<f64>,
    /// A transfer ended by the force sensor: stop once the environment
    /// pushes back along the motion this much more than at the start, N
    /// (the fixed distance, if any, is then the farthest the press may go).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_target: Option<f64>,
}

impl MotionPrimitive {
    /// A guarded move along `direction` expecting a transition between
    /// `min_distance` and `max_distance` (m).
    pub fn guarded(direction: Vector3<f64>, min_distance: f64, max_distance: f64) -> Self {
        MotionPrimitive {
            direction,
            slope: Slope::None,
            orientation: None,
            turn_distance: None,
            min_distance,
            max_distance,
            fixed_distance: None,
            force_target: None,
        }
    }

    /// A transfer: `distance` (m) along `direction`, no transition expected.
    pub fn transfer(direction: Vector3<f64>, distance: f64) -> Self {
        MotionPrimitive {
            direction,
            slope: Slope::None,
            orientation: None,
            turn_distance: None,
            min_distance: distance,
            max_distance: distance,
            fixed_distance: Some(distance),
            force_target: None,
        }
    }

    /// A press: along `direction` until the environment pushes back
    /// `force` (N) more than at the start, at most `distance` (m).
    pub fn press(direction: Vector3<f64>, force: f64, distance: f64) -> Self {
        MotionPrimitive { force_target: Some(force), ..MotionPrimitive::transfer(direction, distance) }
    }

    /// The same primitive with a slope.
    pub fn with_slope(mut self, slope: Slope) -> Self {
        self.slope = slope;
        self
    }
}

/// Settings of the guarded-move controller.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GuardSettings {
    /// Gripper travel per classified increment, m.
    pub increment: f64,
    /// Stop when the gripper force exceeds this, N (from a start already
    /// loaded past it, see `unload`).
    pub force_limit: f64,
    /// How far a move that starts loaded past the force limit (the last
    /// motion left the cable wedged) may go on above the limit while the
    /// force does not grow past the least it has been along the move, m.
    /// The limit stands for what may not be done to the cable, and
    /// unloading it does no harm; with 0 every motion out of a wedge stops
    /// at its first increment. A wedge that a motion unloads comes free
    /// within a few millimetres (`tests/skills_guard.rs`: a lift from 16 N
    /// falls below 5 N within 3 mm); a force that stays up longer is the
    /// end dragged under friction, which the limit is for. 0 makes the
    /// limit absolute: for a push whose gripper travel is read as the
    /// end's (a loaded end is held, and the travel it is pushed on is the
    /// cable bending).
    pub unload: f64,
    /// The stability parameters the situation observer classifies with; None
    /// takes them from the simulated cable. A robot's observer knows only the
    /// nominal cable, so a perturbed world should pass the nominal ones.
    pub stability: Option<StabilityParams>,
    /// The tool centre point, in the gripper's frame, m: the point a
    /// motion's direction moves and its turn turns about (the gripper's
    /// origin when None, or zero). A robot whose in-hand calibration says
    /// its model's gripper frame sits at `D⁻¹` in the real one sets it to
    /// `D⁻¹`'s origin, so that a turn of the model's is turned about the
    /// model's origin.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tcp: Option<Vector3<f64>>,
}

impl Default for GuardSettings {
    fn default() -> Self {
        GuardSettings { increment: 1e-3, force_limit: 5.0, unload: 3e-3, stability: None, tcp: None }
    }
}

/// Why a guarded move stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MoveStatus {
    /// The contact situation changed to a stable one (after the minimal distance).
    SituationChanged,
    /// A transfer's fixed distance was done.
    Transferred,
    /// A press reached its force target.
    ForceReached,
    /// The gripper force crossed the threshold.
    WrenchLimit,
    /// The maximal distance was reached without a change.
    MaxDistance,
    /// The simulator could not follow (see [`MoveOutcome::sim_status`]).
    SimulationFailed,
}

/// One sample of the simulated force-torque sensor along a move.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WrenchSample {
    /// Distance travelled, m.
    pub distance: f64,
    /// The wrench in the gripper frame, N and N m.
    pub wrench: Wrench,
    /// Newton iterations the simulator spent on this gripper step (what one
    /// step of a real task costs; BENCHMARKS.md's per-increment figures).
    pub newton_iterations: usize,
}

/// What a guarded move did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MoveOutcome {
    /// Why it stopped.
    pub status: MoveStatus,
    /// The situation before the move.
    pub start: ContactSituation,
    /// The situation at the end.
    pub situation: ContactSituation,
    /// The transient and in-stable states of the manipulated part met on the
    /// way, in order, each once per visit.
    pub passed: Vec<ContactState>,
    /// Gripper travel, m.
    pub distance: f64,
    /// The wrench after every increment.
    pub wrench_trace: Vec<WrenchSample>,
    /// The simulator's status at the last increment.
    pub sim_status: StepStatus,
    /// The simulator's work over the move.
    #[serde(flatten)]
    pub counts: SimCounts,
}

/// A motion primitive that cannot be executed.
#[derive(Debug, thiserror::Error)]
pub enum SkillError {
    /// A field of the primitive or the settings is invalid.
    #[error("invalid motion primitive: {field} must be {expected}")]
    Primitive {
        /// The field.
        field: &'static str,
        /// What was expected.
        expected: &'static str,
    },
    /// The simulator rejected its input.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// The unit direction of `p` in the current world (slope applied).
pub fn motion_direction(world: &World<Scene>, p: &MotionPrimitive) -> Result<Vector3<f64>, SkillError> {
    let bad = |field, expected| SkillError::Primitive { field, expected };
    if !(p.direction.iter().all(|v| v.is_finite()) && p.direction.norm() > 1e-12) {
        return Err(bad("direction", "a finite non-zero vector"));
    }
    let d = p.direction.normalize();
    let d = match p.slope {
        Slope::None => d,
        Slope::Degrees(a) if a.is_finite() => {
            let horizontal = Vector3::new(d.x, d.y, 0.0);
            if horizontal.norm() < 1e-9 {
                return Err(bad("slope", "used with a direction that is not vertical"));
            }
            let h = horizontal.normalize();
            (h * a.to_radians().cos() + Vector3::z() * a.to_radians().sin()).normalize()
        }
        Slope::Degrees(_) => return Err(bad("slope", "a finite angle")),
        Slope::FollowFace => match end_face_normal(world) {
            Some(n) => {
                let t = d - n * n.dot(&d);
                if t.norm() < 1e-9 {
                    d
                } else {
                    t.normalize()
                }
            }
            None => d,
        },
    };
    Ok(d)
}

/// The normal of the face the manipulated end touches, if it touches one.
fn end_face_normal(world: &World<Scene>) -> Option<Vector3<f64>> {
    let end = world.model.end_node(world.model.grip.end);
    let n = world.model.segments();
    let seg = if end == 0 { 0 } else { n - 1 };
    let r = world.model.dlo.radius;
    let tol = Tolerances::default();
    world
        .state
        .contacts
        .iter()
        .filter(|c| c.segment == seg)
        .filter(|c| c.normal.dot(&(world.state.nodes[end] - c.surface_point.coords)) - r <= tol.touch * r)
        .max_by(|a, b| a.normal_force.total_cmp(&b.normal_force))
        .and_then(|c| match crate::contact::locate(&world.env, &c.surface_point, tol.feature * r) {
            Some(FeatureRef::Face(f)) => Some(world.env.faces()[f].normal),
            _ => None,
        })
}

/// Runs `primitive` as a guarded move in `world`.
pub fn guarded_move(
    world: &mut World<Scene>,
    primitive: &MotionPrimitive,
    settings: &GuardSettings,
) -> Result<MoveOutcome, SkillError> {
    let bad = |field, expected| SkillError::Primitive { field, expected };
    let p = primitive;
    if !(settings.increment.is_finite() && settings.increment > 0.0) {
        return Err(bad("increment", "a positive distance"));
    }
    if !(settings.force_limit > 0.0) {
        return Err(bad("force_limit", "a positive force"));
    }
    if !(settings.unload.is_finite() && settings.unload >= 0.0) {
        return Err(bad("unload", "a finite distance >= 0"));
    }
    if !(p.min_distance.is_finite() && p.min_distance >= 0.0) {
        return Err(bad("min_distance", "a finite distance >= 0"));
    }
    if !(p.max_distance.is_finite() && p.max_distance >= p.min_distance) {
        return Err(bad("max_distance", "a finite distance >= min_distance"));
    }
    if let Some(f) = p.fixed_distance {
        if !(f.is_finite() && f >= 0.0) {
            return Err(bad("fixed_distance", "a finite distance >= 0"));
        }
    }
    if let Some(f) = p.force_target {
        if !(f.is_finite() && f > 0.0) {
            return Err(bad("force_target", "a finite positive force"));
        }
    }
    if let Some(t) = p.turn_distance {
        if !(t.is_finite() && t >= 0.0) {
            return Err(bad("turn_distance", "a finite distance >= 0"));
        }
    }
    let dir = motion_direction(world, p)?;
    let end = world.model.grip.end;
    let params = settings
        .stability
        .unwrap_or_else(|| StabilityParams::nominal(&world.model.dlo, world.model.grip.distance));
    let observe =
        |w: &World<Scene>| classify_with(&w.env, &w.model, &w.state, &Tolerances::default(), &params);
    let start = observe(world);
    let start_part = start.manipulated_part(end).to_vec();
    let total = p.fixed_distance.unwrap_or(p.max_distance);
    let reorient_over =
        p.turn_distance.or(p.fixed_distance).unwrap_or(p.min_distance).max(settings.increment);
    let q0 = world.state.pose.rotation;
    let p0 = world.state.pose.translation.vector;
    // What the environment pushes back along the motion (N): the sensed
    // force, turned into the world frame, against the direction. A press
    // counts from the least push-back met along it (the sensor tared as
    // the press goes: the first millimetre may still be lifting off a
    // preload).
    let push_back = |w: &World<Scene>, f: &Vector3<f64>| -(w.state.pose.rotation * f).dot(&dir);
    let mut least_push_back = f64::INFINITY;
    // From a start loaded past the limit, the move trips when the force
    // grows, or after `GuardSettings::unload` above the limit; from an
    // unloaded start this is the plain limit.
    let loaded = world.state.wrench.map_or(0.0, |w| w.force.norm());
    let mut least_force = if settings.unload > 0.0 { loaded } else { 0.0 };
    let mut above_limit = 0.0;

    let mut outcome = MoveOutcome {
        status: MoveStatus::MaxDistance,
        situation: start.clone(),
        start,
        passed: Vec::new(),
        distance: 0.0,
        wrench_trace: Vec::new(),
        sim_status: StepStatus::Converged,
        counts: SimCounts::default(),
    };
    if p.fixed_distance.is_some() {
        outcome.status = MoveStatus::Transferred;
    }
    let mut travelled = 0.0;
    while travelled < total - 1e-12 {
        let next = (travelled + settings.increment).min(total);
        let rotation = match p.orientation {
            Some(q) => q0.slerp(&q, (next / reorient_over).min(1.0)),
            None => q0,
        };
        // The tool centre point c moves along the direction: the origin
        // is at p0 + R0 c + dir s - R(s) c.
        let lever = settings.tcp.map_or(Vector3::zeros(), |c| q0 * c - rotation * c);
        let target = Isometry3::from_parts(Translation3::from(p0 + dir * next + lever), rotation);
        let report = world.move_to(&target)?;
        outcome.counts.add_report(&report);
        outcome.sim_status = report.status;
        let done = (world.state.pose.translation.vector - lever - p0).dot(&dir);
        outcome.distance = done;
        outcome.wrench_trace.push(WrenchSample {
            distance: done,
            wrench: report.wrench,
            newton_iterations: report.iterations,
        });
        let situation = observe(world);
        let part = situation.manipulated_part(end);
        for s in part.iter().filter(|s| s.stability() != Stability::Stable) {
            if outcome.passed.last() != Some(s) {
                outcome.passed.push(s.clone());
            }
        }
        outcome.situation = situation.clone();
        if report.status != StepStatus::Converged {
            outcome.status = MoveStatus::SimulationFailed;
            break;
        }
        let force = report.wrench.force.norm();
        if force > settings.force_limit {
            above_limit += next - travelled;
        }
        travelled = next;
        if force > settings.force_limit && (force > least_force || above_limit > settings.unload + 1e-12) {
            outcome.status = MoveStatus::WrenchLimit;
            break;
        }
        least_force = least_force.min(force);
        if let Some(target) = p.force_target {
            let f = push_back(world, &report.wrench.force);
            least_push_back = least_push_back.min(f);
            if f - least_push_back >= target {
                outcome.status = MoveStatus::ForceReached;
                break;
            }
        }
        if p.fixed_distance.is_none()
            && travelled >= p.min_distance - 1e-12
            && !same_contact(part, &start_part)
            && part.iter().all(|s| s.stability() == Stability::Stable)
        {
            outcome.status = MoveStatus::SituationChanged;
            break;
        }
    }
    // A T or I state still held at the end was not passed.
    let part = outcome.situation.manipulated_part(end);
    while outcome.passed.last().is_some_and(|s| part.contains(s)) {
        outcome.passed.pop();
    }
    Ok(outcome)
}
