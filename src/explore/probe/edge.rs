//! Finding an edge of the probed face: a slide of the pressed end until
//! it falls off brackets it, touches of the hanging end pin it down (see
//! the parent module's "Why touches and not the slide's stop").

use nalgebra::Vector3;

use super::{slide_guard, Explorer, CONFIRM_DROP, LIFT, PRESS_FORCE, RETRIES, STEP_IN};
use crate::explore::robot::{Robot, BACK_OFF, PRESS_INCREMENT};
use crate::explore::ExploreError;
use crate::sim::Wrench;
use crate::skills::{GuardSettings, MotionPrimitive, MoveStatus};

/// How high above the face the end hangs between touches, m: clears the
/// face's tilt over a touch search's few millimetres with margin.
pub const POKE_LIFT: f64 = 0.0015;
/// How far below the face's height a touch may meet something and still
/// count as the face (or its rim), m: the face's tilt over the probe's
/// span (1 degree over 60 mm, 1 mm) with margin. An end past the edge
/// falls the block's height before it meets anything.
pub const POKE_DEPTH: f64 = 0.002;
/// A touch's descent increment, m: fine enough that an end coming down on
/// the rim meets it before it slips off (a coarser step lands it past the
/// rim or on it depending on where the step falls).
pub const POKE_INCREMENT: f64 = 0.0002;
/// The touch search stops when the edge is bracketed this closely, m.
pub const POKE_RESOLUTION: f64 = 0.0004;
/// The touch search's first step, m, doubled until the bracket closes.
pub const POKE_STEP: f64 = 0.001;
/// Touches a search makes at most.
pub const POKE_BUDGET: usize = 12;

/// Presses the end on the face `back` (m) inside plane point `target`
/// against the in-plane outward direction `mn`, stepping [`STEP_IN`]
/// toward `home` (a point where the end met the face) while it finds no
/// face, [`RETRIES`] times: how far inside the target's edge line it was
/// placed, m; None when it stayed off the face.
pub(super) fn place_inside(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    target: [f64; 2],
    mn: [f64; 2],
    back: f64,
    offset: f64,
    home: [f64; 2],
) -> Result<Option<f64>, ExploreError> {
    let n = ex.face.plane.normal;
    let mut start = [target[0] - mn[0] * back, target[1] - mn[1] * back];
    for _ in 0..=RETRIES {
        robot.move_to(ex.gripper_for(start, LIFT, offset))?;
        if robot.press_on(-n, LIFT + 0.003)?.is_some() {
            return Ok(Some(mn[0] * (target[0] - start[0]) + mn[1] * (target[1] - start[1])));
        }
        // Off the face (past a corner, or an edge further in than
        // predicted): up, and toward where the face was met.
        robot.move_by(n * 0.003)?;
        let (dx, dy) = (home[0] - start[0], home[1] - start[1]);
        let l = dx.hypot(dy).max(1e-9);
        let step = STEP_IN.min(l);
        start = [start[0] + dx / l * step, start[1] + dy / l * step];
    }
    Ok(None)
}

/// Lowers the hanging end, from [`POKE_LIFT`] above the face, onto plane
/// point `q` (the gripper placed by the end's measured `shift` from its
/// nominal offset, the face at `offset` along its normal): whether it met
/// something within [`POKE_DEPTH`] below the face's height. The gripper
/// goes back up to where it started.
fn touches(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    q: [f64; 2],
    offset: f64,
    shift: Vector3<f64>,
) -> Result<bool, ExploreError> {
    let n = ex.face.plane.normal;
    robot.move_to(ex.gripper_for(q, POKE_LIFT, offset) - shift)?;
    let fine = GuardSettings { increment: POKE_INCREMENT, ..robot.guard };
    let o = robot.guarded_with(&MotionPrimitive::guarded(-n, 0.0, POKE_LIFT + POKE_DEPTH), &fine)?;
    robot.move_by(n * o.distance)?;
    Ok(matches!(o.status, MoveStatus::SituationChanged | MoveStatus::WrenchLimit))
}

/// The edge crossed along the in-plane direction `mn` near plane point
/// `guess`, by touches (a touch probe's search, as a coordinate measuring
/// machine makes it): steps of [`POKE_STEP`], doubled, until one touch
/// meets the face and one does not, then bisection to
/// [`POKE_RESOLUTION`]. The midpoint of the last bracket: where the end's
/// centre stops finding the face, about its radius past the edge. None
/// when [`POKE_BUDGET`] touches do not bracket it; with the touches made.
pub(super) fn touch_edge(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    guess: [f64; 2],
    mn: [f64; 2],
    offset: f64,
    shift: Vector3<f64>,
) -> Result<Option<([f64; 2], usize)>, ExploreError> {
    let at = |s: f64| [guess[0] + s * mn[0], guess[1] + s * mn[1]];
    let mut on = touches(ex, robot, at(0.0), offset, shift)?;
    let (mut inside, mut outside) = if on { (0.0, f64::NAN) } else { (f64::NAN, 0.0) };
    let mut step = POKE_STEP;
    let mut used = 1;
    // Outward from a touch that met the face, inward from one that did not.
    while inside.is_nan() || outside.is_nan() {
        if used == POKE_BUDGET {
            return Ok(None);
        }
        let s = if on { inside + step } else { outside - step };
        let hit = touches(ex, robot, at(s), offset, shift)?;
        used += 1;
        if hit {
            inside = s;
        } else {
            outside = s;
        }
        on = hit;
        step *= 2.0;
    }
    while (outside - inside).abs() > POKE_RESOLUTION {
        if used == POKE_BUDGET {
            break;
        }
        let s = 0.5 * (inside + outside);
        if touches(ex, robot, at(s), offset, shift)? {
            inside = s;
        } else {
            outside = s;
        }
        used += 1;
    }
    Ok(Some((at(0.5 * (inside + outside)), used)))
}

/// Where a slide to an edge stopped.
pub(super) struct EdgeStop {
    /// The slide's last guarded move.
    pub(super) outcome: crate::skills::MoveOutcome,
    /// The gripper position at the stop, m.
    pub(super) gripper: Vector3<f64>,
    /// Where the end touched the face last before it fell off, from the
    /// wrench ([`Robot::sliding_contact`]), m.
    pub(super) contact: Option<Vector3<f64>>,
}

/// Slides the pressed end along `m` at most `max` (m) until it falls off
/// the face: a stop is confirmed by pushing down along `-n`; an end still
/// on the face (it stops within [`CONFIRM_DROP`]) was a lift-off or a
/// brush, and the slide goes on pressed. The last slide's outcome and the
/// gripper position where it stopped; None at the maximal distance.
pub(super) fn slide_to_edge(
    robot: &mut Robot<'_>,
    m: Vector3<f64>,
    n: Vector3<f64>,
    max: f64,
    free: &Wrench,
    height: f64,
) -> Result<Option<EdgeStop>, ExploreError> {
    let mut done = 0.0;
    while done < max - 1e-9 {
        let from = robot.position();
        let o =
            robot.guarded_with(&MotionPrimitive::guarded(m, 0.0, max - done), &slide_guard(&robot.guard))?;
        done += o.distance;
        if o.status != MoveStatus::SituationChanged {
            return Ok(None);
        }
        let g = robot.position();
        let down = robot.guarded(&MotionPrimitive::guarded(-n, 0.0, 2.0 * CONFIRM_DROP))?;
        let on_face = matches!(down.status, MoveStatus::WrenchLimit | MoveStatus::SituationChanged)
            && down.distance < CONFIRM_DROP;
        if !on_face {
            let contact = robot.sliding_contact(&from, &m, &o, free, &n, height);
            robot.move_by(n * down.distance)?;
            return Ok(Some(EdgeStop { outcome: o, gripper: g, contact }));
        }
        robot.move_by(n * (down.distance + BACK_OFF))?;
        let fine = GuardSettings { increment: PRESS_INCREMENT, ..robot.guard };
        robot.guarded_with(&MotionPrimitive::press(-n, PRESS_FORCE, 3.0 * BACK_OFF), &fine)?;
        if o.distance < 1e-4 {
            done += 1e-3;
        }
    }
    Ok(None)
}
