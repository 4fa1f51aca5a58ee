//! Seating the end before the robot opens on a hole goal: a guarded push
//! of [`crate::scene::Hole::seating_push`] into the hole, along the held
//! cable's tangent at the gripper when that is within 60 degrees of the
//! hole's axis, else along the axis (the nominal model's); no farther than
//! the gripper stays clear of the model's scene. The net's goal nodes are
//! contact situations, and an end at a bore's side edge touches it at any
//! depth: an end that met the goal's contact at the mouth goes in, one
//! already deep stops at the guard. Without it, 17 of A's and 20 of B's
//! 200 level-1 trials opened with the end short of the goal's depth.
//!
//! On A the gripper holds the cable at 52 degrees to the bore's axis. A
//! push along the axis stopped at the guard after 1-2 mm (5.5-10 N, the
//! end pressed onto the bore's side wall) in the 10 of 200 level-1 trials
//! that then opened short of the goal; along the tangent, 5 did (sweep
//! seed 1). B and u_channel gained 0-2 trials. helper-19 measured the
//! angle at seat time: up to 86 degrees on B, where a tangent push went
//! 35 mm mostly sideways; within 60 degrees costs no success. Before the
//! clearance check, the tangent push ended with the gripper on the floor
//! in 68 of A's 181 seats.
//!
//! Where the push stops says little of whether the goal holds: an end
//! jammed 8 mm deep (paper_block A's goal is 10 mm) stops after 1-3 mm,
//! and so do most ends that are deep enough, pressed on the bore's edge.
//! Refusing to open on a stop short of where the goal node's particles
//! had room to go (their depth in their own build worlds) cost A 58 of
//! 160 level-1 successes (200 trials, sweep seed 1), so the robot opens
//! whatever the push did.

use super::recover::StillStep;
use super::run::Trial;
use super::NavigateError;
use crate::scene::Goal;
use crate::sim::{gripper_collides, GRIPPER_RADIUS};
use crate::skills::MotionPrimitive;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

impl Trial<'_, '_> {
    /// The seating push before the robot opens (see the module docs). A
    /// `seat` step of the trace.
    pub(super) fn seat(&mut self, belief: &super::Belief) -> Result<(), NavigateError> {
        let Goal::InHole { hole, min_depth, .. } = self.task.goal else {
            return Ok(());
        };
        let h = &self.source.nominal().holes()[hole];
        // Along the held cable's own tangent (the gripper's x axis) when
        // that is within 60 degrees of the hole's axis: pushed along itself
        // the cable is loaded as a column, not bent sideways, which presses
        // the end onto a bore wall it then sticks to. Farther out, the push
        // would go more sideways than in.
        let tangent = self.pw.gripper_pose().rotation * Vector3::x();
        let axis = h.axis.into_inner();
        let along = if tangent.dot(&axis) >= 0.5 { tangent } else { axis };
        let wanted = h.seating_push(min_depth);
        let distance = self.room(&along, wanted);
        let push = MotionPrimitive::transfer(along, distance);
        let o = self.pw.guarded_move(&push, &self.guard)?;
        self.motion += o.distance;
        self.counts += o.counts;
        let w = crate::exec::motion::wrench_of(&o);
        let mut motion = format!("seat: push into hole {}, {:.0} mm at most", h.name, distance * 1e3);
        // A push the gripper's clearance cut short, that went all the way
        // it was let: its stop is the clearance's, not the transfer's.
        let cut = distance < wanted - 1e-12;
        let status = if cut && o.status == crate::skills::MoveStatus::Transferred {
            Some("gripper_clearance".to_string())
        } else {
            serde_json::to_value(o.status).ok().and_then(|v| v.as_str().map(str::to_string))
        };
        if cut {
            motion.push_str(&format!(" (of {:.0} mm: the gripper's clearance)", wanted * 1e3));
        }
        let step = StillStep {
            kind: "seat",
            motion,
            status: status.unwrap_or_default(),
            distance: o.distance,
            travel: o.distance,
        };
        self.record_still(step, &w, belief);
        Ok(())
    }

    /// How far along unit `along` (up to `most`, m) the gripper can go
    /// with its clearance sphere off the model's scene, in guard
    /// increments: a cable held steeply would otherwise drive the gripper
    /// into the floor.
    fn room(&self, along: &Vector3<f64>, most: f64) -> f64 {
        let from = self.pw.gripper_pose().translation.vector;
        let scene = self.source.nominal();
        let step = self.guard.increment;
        let clear = |s: f64| {
            let at = Isometry3::from_parts(Translation3::from(from + along * s), UnitQuaternion::identity());
            !gripper_collides(scene, &at, GRIPPER_RADIUS)
        };
        let mut s = 0.0;
        while s < most - 1e-12 && clear((s + step).min(most)) {
            s = (s + step).min(most);
        }
        s
    }
}
