//! The robot as exploration drives it: its gripper commands in the
//! perturbed world, and what it may read back (its own gripper pose, each
//! guarded move's stop status and distance), never the world itself. The
//! motion it made is summed as the closed loop sums it (gripper path
//! length, m; robot time at [`crate::exec::ROBOT_SPEED`]).

use nalgebra::{Isometry3, Translation3, Vector3};

use super::ExploreError;
use crate::exec::PerturbedWorld;
use crate::sim::StepStatus;
use crate::skills::{GuardSettings, MotionPrimitive, MoveOutcome, MoveStatus, SimCounts};

/// Lift off the face between probes, m: clears the rim an end fell over
/// (its drop is about a millimetre) with margin.
pub const LIFT: f64 = 0.004;
/// Retreat after first contact before the fine press, m.
pub const BACK_OFF: f64 = 0.001;
/// The fine press's increment, m: the straight end is axially stiff
/// (about 10 N per mm at level 1), so the 1 mm increments of a guarded
/// move overshoot any contact force; 0.05 mm keeps the preload near its
/// target.
pub const PRESS_INCREMENT: f64 = 5e-5;
/// The preload the end is pressed onto the face with, N.
pub const PRESS_FORCE: f64 = 1.0;

/// How a press onto a face came out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Gripper travel to the first contact, m.
    pub distance: f64,
    /// Whether the press reached its preload.
    pub pressed: bool,
}

/// The robot: the world it acts in and what it spent.
pub struct Robot<'w> {
    /// The world (the robot only commands it and reads its own pose and
    /// move outcomes).
    pub pw: &'w mut PerturbedWorld,
    /// The guarded moves' settings.
    pub guard: GuardSettings,
    /// Gripper path length so far, m.
    pub motion: f64,
    /// The simulator's work.
    pub counts: SimCounts,
}

impl<'w> Robot<'w> {
    /// The robot in `pw` with `guard`.
    pub fn new(pw: &'w mut PerturbedWorld, guard: GuardSettings) -> Self {
        Robot { pw, guard, motion: 0.0, counts: SimCounts::default() }
    }

    /// The gripper's position, m.
    pub fn position(&self) -> Vector3<f64> {
        self.pw.gripper_pose().translation.vector
    }

    /// A guarded move with `guard`.
    pub fn guarded_with(
        &mut self,
        p: &MotionPrimitive,
        guard: &GuardSettings,
    ) -> Result<MoveOutcome, ExploreError> {
        let o = self.pw.guarded_move(p, guard)?;
        self.motion += o.distance.abs();
        self.counts += o.counts;
        if o.status == MoveStatus::SimulationFailed {
            return Err(ExploreError::Simulation(o.sim_status));
        }
        Ok(o)
    }

    /// A guarded move with the robot's settings.
    pub fn guarded(&mut self, p: &MotionPrimitive) -> Result<MoveOutcome, ExploreError> {
        let g = self.guard;
        self.guarded_with(p, &g)
    }

    /// Moves the gripper straight to `to` (same orientation) in free space.
    pub fn move_to(&mut self, to: Vector3<f64>) -> Result<(), ExploreError> {
        let from = self.pw.gripper_pose();
        let target = Isometry3::from_parts(Translation3::from(to), from.rotation);
        let r = self.pw.move_gripper(&target)?;
        self.counts.add_report(&r);
        self.motion += (to - from.translation.vector).norm();
        if r.status != StepStatus::Converged {
            return Err(ExploreError::Simulation(r.status));
        }
        Ok(())
    }

    /// Moves the gripper by `by` in free space.
    pub fn move_by(&mut self, by: Vector3<f64>) -> Result<(), ExploreError> {
        let p = self.position();
        self.move_to(p + by)
    }

    /// Descends along `down` (unit) at most `max` (m) until the end meets
    /// something (the situation changes or the force guard trips), then
    /// backs off [`BACK_OFF`] and presses on with [`PRESS_INCREMENT`] to
    /// [`PRESS_FORCE`]. None when nothing was met.
    pub fn press_on(&mut self, down: Vector3<f64>, max: f64) -> Result<Option<Contact>, ExploreError> {
        let o = self.guarded(&MotionPrimitive::guarded(down, 0.0, max))?;
        if !matches!(o.status, MoveStatus::SituationChanged | MoveStatus::WrenchLimit) {
            return Ok(None);
        }
        let distance = o.distance;
        self.guarded(&MotionPrimitive::transfer(-down, BACK_OFF))?;
        let fine = GuardSettings { increment: PRESS_INCREMENT, ..self.guard };
        let p = self.guarded_with(&MotionPrimitive::press(down, PRESS_FORCE, 3.0 * BACK_OFF), &fine)?;
        Ok(Some(Contact { distance, pressed: p.status == MoveStatus::ForceReached }))
    }

    /// Pushes the end along `down` in steps until the gripper went `depth`
    /// (m) or the end is stuck (a step that moves less than a millimetre):
    /// the gripper travel made.
    pub fn push_in(&mut self, down: Vector3<f64>, depth: f64) -> Result<f64, ExploreError> {
        let mut done = 0.0;
        while done < depth - 1e-9 {
            let o = self.guarded(&MotionPrimitive::guarded(down, 0.0, depth - done))?;
            done += o.distance;
            if o.status == MoveStatus::WrenchLimit || o.distance < 1e-3 {
                break;
            }
        }
        Ok(done)
    }
}
