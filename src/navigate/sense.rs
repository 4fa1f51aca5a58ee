//! What the robot senses (DESIGN §10.1), and the truth beside it for the
//! trace: one link's motion run in the world as the net's builder ran it,
//! the wrench read with the sensor's Gaussian noise, the situation
//! observer's report, and the true situation and node.

use super::belief::{Belief, Observation};
use super::report::StepRecord;
use super::run::{risk_name, standard_normal, Trial};
use super::NavigateError;
use crate::exec::motion::{observe, run_motion, MotionResult, Risk};
use crate::net::key::key_of;
use crate::skills::{MoveStatus, SimCounts};
use rand::RngExt;

/// What the robot saw of one motion, and the truth beside it.
pub(super) struct Seen {
    pub(super) status: String,
    pub(super) distance: f64,
    pub(super) travel: f64,
    pub(super) lost: Option<Risk>,
    /// Whether the guarded move met nothing new: it ran its whole reach,
    /// or the gripper met the environment first.
    pub(super) missed: bool,
    pub(super) true_wrench: [f64; 6],
    pub(super) true_situation: String,
    pub(super) true_node: Option<usize>,
    pub(super) obs: Observation,
}

impl Trial<'_, '_> {
    /// The true key's situation and node now, the world feeling `wrench`.
    pub(super) fn truth(&self, wrench: &[f64; 6]) -> (String, Option<usize>) {
        let s = observe(&self.pw, &self.guard);
        let mut key = key_of(&self.pw, &self.task, &s, wrench);
        // The turn the robot's model commanded: the in-hand correction is
        // not a turn of the net's.
        let commanded = self.pw.gripper_pose() * self.hand.inverse();
        key.turn = crate::net::key::turn_of(&self.task.start.rotation, &commanded.rotation);
        let node = self.nav.keys.get(&key).copied();
        (key.situation, node)
    }

    /// Where the gripper is in the model's frame: the robot commands
    /// `P·hand` where its model says `P`. None while the start check has
    /// moved the start (the links from there run shifted from where their
    /// particles stood).
    pub(super) fn model_gripper(&self) -> Option<[f64; 3]> {
        if self.start_shift != nalgebra::Vector3::zeros() {
            return None;
        }
        Some((self.pw.gripper_pose() * self.hand.inverse()).translation.vector.into())
    }

    pub(super) fn noisy(&mut self, w: &[f64; 6]) -> [f64; 6] {
        let s = self.opts.sensors;
        std::array::from_fn(|i| {
            w[i] + standard_normal(&mut self.noise) * if i < 3 { s.force_sd } else { s.torque_sd }
        })
    }

    pub(super) fn report(&mut self, truth: &str) -> Option<String> {
        if !self.opts.observer {
            return None;
        }
        let others: Vec<&String> = self.nav.situations.iter().filter(|s| *s != truth).collect();
        let wrong = self.errors.random::<f64>() < self.opts.sensors.observer_error;
        let pick = self.errors.random::<f64>();
        if wrong && !others.is_empty() {
            let i = ((pick * others.len() as f64) as usize).min(others.len() - 1);
            return Some(others[i].clone());
        }
        Some(truth.to_string())
    }

    /// `step` as the robot commands it: an orientation it turns the
    /// gripper to is corrected by the in-hand calibration, as every pose.
    fn in_hand(&self, step: &crate::pbd::ProgramStep) -> crate::pbd::ProgramStep {
        let mut step = step.clone();
        if let Some([w, x, y, z]) = step.orientation {
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let c = (q * self.hand.rotation).into_inner();
            step.orientation = Some([c.w, c.i, c.j, c.k]);
        }
        step
    }

    /// Runs a motion in the world and reads the sensors.
    pub(super) fn motion_of(
        &mut self,
        step: &crate::pbd::ProgramStep,
        press: Option<&crate::pbd::ProgramStep>,
        aim: Option<&str>,
    ) -> Result<Seen, NavigateError> {
        let step = &self.in_hand(step);
        let press = press.map(|p| self.in_hand(p));
        let mut travel = 0.0;
        let mut counts = SimCounts::default();
        let mut guard_wrench = [0.0; 6];
        let result = run_motion(&mut self.pw, step, press.as_ref(), aim, &self.guard, &mut |o, _, _| {
            if let Some(w) = o.wrench_trace.last() {
                let (f, t) = (w.wrench.force, w.wrench.torque);
                guard_wrench = [f.x, f.y, f.z, t.x, t.y, t.z];
            }
            travel += o.distance;
            counts.increments += o.counts.increments;
            counts.newton_iterations += o.counts.newton_iterations;
            counts.snaps += o.counts.snaps;
        })?;
        self.motion += travel;
        self.counts.increments += counts.increments;
        self.counts.newton_iterations += counts.newton_iterations;
        self.counts.snaps += counts.snaps;
        let (status, distance, true_wrench, lost) = match &result {
            MotionResult::Arrived(a) => (
                serde_json::to_value(a.status)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
                a.distance,
                a.wrench,
                None,
            ),
            // The guard's stop is read as the net recorded it when it
            // counted one a goal (`net::build`): its last wrench and the
            // gripper's travel up to it.
            MotionResult::Lost(Risk::ForceLimit) => {
                (risk_name(Risk::ForceLimit).to_string(), travel, guard_wrench, Some(Risk::ForceLimit))
            }
            MotionResult::Lost(risk) => (risk_name(*risk).to_string(), travel, [0.0; 6], Some(*risk)),
        };
        let missed = match &result {
            MotionResult::Arrived(a) => a.status == MoveStatus::MaxDistance,
            MotionResult::Lost(risk) => *risk == Risk::GripperCollision,
        };
        let (true_situation, true_node) = self.truth(&true_wrench);
        let wrench = self.noisy(&true_wrench);
        let situation = self.report(&true_situation);
        Ok(Seen {
            status,
            distance,
            travel,
            lost,
            missed,
            true_wrench,
            true_situation,
            true_node,
            obs: Observation { wrench, distance, situation, gripper: self.model_gripper() },
        })
    }

    pub(super) fn step_record(
        &self,
        kind: &'static str,
        link: Option<usize>,
        motion: String,
        score: f64,
        seen: &Seen,
        belief: &Belief,
    ) -> StepRecord {
        StepRecord {
            index: self.steps.len(),
            kind,
            link,
            motion,
            score,
            status: seen.status.clone(),
            distance_m: seen.distance,
            travel_m: seen.travel,
            wrench: seen.obs.wrench,
            observed_situation: seen.obs.situation.clone(),
            true_node: seen.true_node,
            true_situation: seen.true_situation.clone(),
            belief: self.nav.belief_entries(belief, self.opts.top),
            outside: belief.outside,
            entropy_bits: belief.entropy(),
        }
    }
}
