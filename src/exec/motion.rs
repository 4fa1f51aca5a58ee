//! One motion of a net run in one world: what a link does to a particle
//! while the net is built, what `exec` does with a program step that came
//! from a net, and what the robot does when it follows a link at run time
//! (the same code, so that the net predicts what execution will see).
//!
//! A motion is a program step (a guarded move, a transfer, a retreat or
//! the release) and, after a guarded move that reached its feature, an
//! optional press: a transfer on along the same direction, ended at a
//! fixed distance as the paper's programs do, or by the force sensor at a
//! contact-force target.
//!
//! A guarded move aimed at a feature goes on past stable situations that
//! do not touch that feature (a slide toward an edge that brushes another
//! face keeps sliding), as `exec` runs a program step past situations
//! other than its target; it ends at the feature or at its maximal
//! distance.

use super::PerturbedWorld;
use crate::contact::{ContactSituation, ContactState, EnvPrimitive, StabilityParams, Tolerances};
use crate::pbd::ProgramStep;
use crate::sim::StepStatus;
use nalgebra::Isometry3;

use crate::skills::{
    motion_direction, GuardSettings, MotionPrimitive, MoveOutcome, MoveStatus, SkillError, Slope,
};

/// Farther than this from every surface, with the end touching nothing,
/// the cable is lost, m: the reach of one guarded move of a cable a few
/// decimetres long.
pub const LOST_DISTANCE: f64 = 0.2;

/// Why a motion left every situation a net can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Risk {
    /// The force guard tripped before the motion's feature was reached.
    ForceLimit,
    /// The gripper sphere touched the environment.
    GripperCollision,
    /// The manipulated end touches nothing and is far from everything.
    CableLost,
    /// The simulator found no equilibrium.
    SimulationFailed,
}

/// What the sensors saw at the end of a motion that stayed in the net.
#[derive(Clone, Debug, PartialEq)]
pub struct Arrival {
    /// The contact situation there (the observer's classification).
    pub situation: ContactSituation,
    /// The gripper wrench at the end `[fx, fy, fz, tx, ty, tz]`, N and N m
    /// (gripper frame).
    pub wrench: [f64; 6],
    /// Distance the guarded move travelled before it stopped, m (the press
    /// after it not counted: this is where the transition came).
    pub distance: f64,
    /// Gripper travel over the whole motion, press included, m.
    pub travel: f64,
    /// Why the guarded move stopped.
    pub status: MoveStatus,
    /// Whether the motion reached (or passed) the features it aimed at
    /// (true for a motion aimed at none).
    pub reached_aim: bool,
}

/// The result of a motion in one world.
#[derive(Clone, Debug, PartialEq)]
pub enum MotionResult {
    /// The motion ended in a situation the net can hold.
    Arrived(Box<Arrival>),
    /// The particle left the net.
    Lost(Risk),
}

/// The contact situation of `pw` as the robot's observer classifies it,
/// with the guard's stability parameters.
pub fn observe(pw: &PerturbedWorld, guard: &GuardSettings) -> ContactSituation {
    let w = &pw.world;
    let params =
        guard.stability.unwrap_or_else(|| StabilityParams::nominal(&w.model.dlo, w.model.grip.distance));
    crate::contact::classify_with(&w.env, &w.model, &w.state, &Tolerances::default(), &params)
}

/// Whether a contact state touches one of the features named in `target`
/// (names separated by `/`).
pub fn touches(state: &ContactState, target: &str) -> bool {
    let name = match state.env() {
        EnvPrimitive::Face(n) | EnvPrimitive::Edge(n) | EnvPrimitive::Vertex(n) => n,
        EnvPrimitive::Nothing | EnvPrimitive::Gripper => return false,
    };
    target.split('/').any(|t| t == name)
}

/// The gripper wrench at a guarded move's last increment
/// `[fx, fy, fz, tx, ty, tz]`, N and N m (gripper frame; zero without one).
pub fn wrench_of(o: &MoveOutcome) -> [f64; 6] {
    let w = o.wrench_trace.last().map(|w| w.wrench).unwrap_or_default();
    [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
}

fn failed(o: &MoveOutcome) -> Option<Risk> {
    match o.status {
        MoveStatus::SimulationFailed if o.sim_status == StepStatus::GripperCollision => {
            Some(Risk::GripperCollision)
        }
        MoveStatus::SimulationFailed => Some(Risk::SimulationFailed),
        _ => None,
    }
}

/// Each guarded move of a motion as it ran: what it did, and the gripper
/// poses before and after it.
pub type MoveLog<'a> = &'a mut dyn FnMut(&MoveOutcome, &Isometry3<f64>, &Isometry3<f64>);

/// Runs a motion in `pw` from its current state: `step` (aimed at the
/// features named in `target`, if any), then `press` once `step` reached
/// them; `log` sees every guarded move.
pub fn run_motion(
    pw: &mut PerturbedWorld,
    step: &ProgramStep,
    press: Option<&ProgramStep>,
    target: Option<&str>,
    guard: &GuardSettings,
    log: MoveLog,
) -> Result<MotionResult, SkillError> {
    let end = pw.world.model.grip.end;
    let Some(primitive) = step.primitive() else {
        // Release: the situation as it is (the goal must hold without the
        // gripper pushing; the release itself is not simulated further).
        let situation = observe(pw, guard);
        return Ok(MotionResult::Arrived(Box::new(Arrival {
            situation,
            wrench: [0.0; 6],
            distance: 0.0,
            travel: 0.0,
            status: MoveStatus::Transferred,
            reached_aim: true,
        })));
    };
    let reached = |s: &ContactSituation| {
        target.is_none_or(|t| s.manipulated_part(end).iter().any(|state| touches(state, t)))
    };
    // The direction is fixed where the motion starts (a slope along a face
    // is the face met there), as `exec` fixes it.
    let direction = motion_direction(&pw.world, &primitive)?;
    let mut distance = 0.0;
    // A motion toward a vertex passes it (an in-stable state) into what
    // lies beyond: passing the feature reaches it.
    let mut passed_target = false;
    let mut last;
    loop {
        let chunk = MotionPrimitive {
            direction,
            slope: Slope::None,
            min_distance: (primitive.min_distance - distance).max(0.0),
            turn_distance: primitive.turn_distance.map(|t| (t - distance).max(0.0)),
            max_distance: primitive.max_distance - distance,
            ..primitive.clone()
        };
        let from = pw.gripper_pose();
        let o = pw.guarded_move(&chunk, guard)?;
        log(&o, &from, &pw.gripper_pose());
        distance += o.distance;
        if let Some(risk) = failed(&o) {
            return Ok(MotionResult::Lost(risk));
        }
        passed_target |= target.is_some_and(|t| o.passed.iter().any(|s| touches(s, t)));
        let hit = passed_target || reached(&o.situation);
        let go_on = primitive.fixed_distance.is_none()
            && o.status == MoveStatus::SituationChanged
            && !hit
            && o.distance > 0.0
            && primitive.max_distance - distance > 1e-9;
        last = o;
        if !go_on {
            break;
        }
    }
    let arrived = passed_target || reached(&last.situation);
    if last.status == MoveStatus::WrenchLimit && target.is_some() && !arrived {
        return Ok(MotionResult::Lost(Risk::ForceLimit));
    }
    let stop = last.status;
    let pressed_on = arrived && stop != MoveStatus::WrenchLimit;
    match (press.and_then(ProgramStep::primitive), pressed_on) {
        (Some(press), true) => press_on(pw, &press, distance, stop, guard, log),
        _ => Ok(arrival(pw, last, distance, distance, stop, arrived)),
    }
}

/// The press of a motion that reached its aim after `distance` (m),
/// stopped by `stop`, run from the state the motion left: what
/// [`run_motion`] does after the motion (the net's build runs it apart,
/// so that a motion and its pressed variants share one simulation of the
/// motion).
pub fn press_on(
    pw: &mut PerturbedWorld,
    press: &MotionPrimitive,
    distance: f64,
    stop: MoveStatus,
    guard: &GuardSettings,
    log: MoveLog,
) -> Result<MotionResult, SkillError> {
    let from = pw.gripper_pose();
    let o = pw.guarded_move(press, guard)?;
    log(&o, &from, &pw.gripper_pose());
    if let Some(risk) = failed(&o) {
        return Ok(MotionResult::Lost(risk));
    }
    let travel = distance + o.distance;
    Ok(arrival(pw, o, distance, travel, stop, true))
}

/// Where a motion ended after its last guarded move `last`: lost when the
/// end touches nothing and is farther than [`LOST_DISTANCE`] from the
/// environment.
fn arrival(
    pw: &PerturbedWorld,
    last: MoveOutcome,
    distance: f64,
    travel: f64,
    stop: MoveStatus,
    reached_aim: bool,
) -> MotionResult {
    let end = pw.world.model.grip.end;
    let (p, _) = pw.end_point(end);
    let touches_any = last.situation.end_state(end).is_some_and(|s| *s.env() != EnvPrimitive::Nothing);
    if !touches_any && pw.world.env.distance(&p) > LOST_DISTANCE {
        return MotionResult::Lost(Risk::CableLost);
    }
    MotionResult::Arrived(Box::new(Arrival {
        wrench: wrench_of(&last),
        situation: last.situation,
        distance,
        travel,
        status: stop,
        reached_aim,
    }))
}
