//! The blind spiral: the baseline a robot integrator runs today
//! ([`spiral_search`], see the parent module), and the local search of
//! exploration's last resort.

use nalgebra::Vector3;

use super::{cause_of, Exploration, ExploreFailure, Explorer, SPIRAL_STEP};
use crate::exec::PerturbedWorld;
use crate::explore::robot::{Robot, PRESS_FORCE, PRESS_INCREMENT};
use crate::explore::spiral::spiral_points;
use crate::explore::ExploreError;
use crate::skills::{GuardSettings, MotionPrimitive, MoveStatus};

/// The most a spiral moves along the face before it gives up, m: a cell's
/// cycle-time guard of 60 s at [`crate::exec::ROBOT_SPEED`]. The path to
/// radius `R` is about `pi R^2 / pitch`, and the pitch is half the
/// clearance: a cable 0.2 mm narrower than its hole would otherwise spiral
/// for tens of metres. On the shipped scenes the whole spiral is shorter.
pub const SPIRAL_MAX_TRAVEL: f64 = 60.0 * crate::exec::ROBOT_SPEED;

/// A spiral of the end, pressed on the face, about where it is, out to
/// `radius` (m) or [`SPIRAL_MAX_TRAVEL`]: whether the end went in (see the
/// module docs).
pub(super) fn spiral_in(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    axis: Vector3<f64>,
    radius: f64,
) -> Result<bool, ExploreError> {
    let plane = ex.face.plane;
    let centre = robot.position();
    let points = spiral_points(ex.clearance_pitch, radius, SPIRAL_STEP);
    let mut travel = 0.0;
    for w in points.windows(2) {
        if travel > SPIRAL_MAX_TRAVEL {
            break;
        }
        let here = robot.position();
        let to = centre + plane.vector(w[1]);
        let d = to - here;
        let d = d - plane.normal * plane.normal.dot(&d);
        if d.norm() < 1e-6 {
            continue;
        }
        let o = robot.guarded(&MotionPrimitive::guarded(d, 0.0, d.norm()))?;
        travel += o.distance;
        if o.status == MoveStatus::SituationChanged || o.status == MoveStatus::WrenchLimit {
            let depth = robot.push_in(axis, ex.push_depth())?;
            if depth >= ex.min_depth + 0.001 {
                return Ok(true);
            }
            // Not in: back to the face's height, pressed, and on.
            robot.move_by(-axis * (depth + 0.001))?;
            let fine = GuardSettings { increment: PRESS_INCREMENT, ..robot.guard };
            robot.guarded_with(&MotionPrimitive::press(axis, PRESS_FORCE, 0.003 + depth), &fine)?;
        }
    }
    Ok(false)
}

/// The spiral baseline in `pw` from the task's start (see the module docs).
pub fn spiral_search(
    ex: &Explorer,
    pw: &mut PerturbedWorld,
    guard: &GuardSettings,
    level: f64,
) -> Exploration {
    let mut robot = Robot::new(pw, *guard);
    let mut out = Exploration::empty(
        ex.failure.filter(|f| matches!(f, ExploreFailure::NoHoleGoal | ExploreFailure::FaceNotUpward)),
    );
    if out.failure.is_none() {
        out.failure = cause_of(run_spiral(ex, &mut robot, level));
    }
    out.motion_m = robot.motion;
    out.dwell_s = robot.dwell_s;
    out.counts = robot.counts;
    out
}

pub(super) fn run_spiral(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    level: f64,
) -> Result<Option<ExploreFailure>, ExploreError> {
    let plane = ex.face.plane;
    let n = plane.normal;
    let axis = -n;
    let margin = 3.0 * level * ex.sigma + 0.005;
    let h = plane.coords(&ex.hole_centre);
    robot.move_to(ex.gripper_for(h, ex.start_height(), 0.0))?;
    let Some(_) = robot.press_on(axis, ex.start_height() + margin)? else {
        // Nothing met: straight into the hole (or past everything). The
        // descent stopped `margin` past the face, short of the goal's
        // depth where the world is near the nominal one: push on in.
        robot.push_in(axis, ex.push_depth())?;
        return Ok(None);
    };
    let depth = robot.push_in(axis, ex.push_depth())?;
    if depth >= ex.min_depth + 0.001 {
        return Ok(None);
    }
    if depth > 0.0 {
        robot.move_by(-axis * depth)?;
    }
    if spiral_in(ex, robot, axis, 3.0 * level * ex.sigma + ex.clearance_pitch)? {
        return Ok(None);
    }
    Ok(Some(ExploreFailure::SpiralExhausted))
}
