//! The quasi-static solve of a gripper motion: increments, their halving
//! near events and instabilities, and snap-throughs. Each increment is
//! solved by `sim::increment`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use super::increment::{solve_increment, state_energies, Attempt, Increment};
use super::model::{RodModel, SimError, GRIPPER_RADIUS};
use super::state::{validate_pose, Contact, LastStep, RodState, Workspace};
use super::Environment;

/// Gripper motions below this, m (a rotation counted at the cable's
/// length), are none: rounding, not a motion to follow.
const MOTION_RESOLUTION: f64 = 1e-12;

/// Solver settings for [`step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepOptions {
    /// Largest gripper translation per increment, m.
    pub max_translation: f64,
    /// Largest gripper rotation per increment, rad.
    pub max_rotation: f64,
    /// Newton iterations allowed per increment (over its lagging rounds).
    pub max_iterations: usize,
    /// Convergence: the largest residual force on a free node must fall
    /// below this fraction of `RodModel::force_scale` (the cable's weight
    /// plus any end force, or the floor set for a cut stretch).
    pub tolerance: f64,
    /// Lagging rounds per increment: solves after the first, each with the
    /// friction's normal forces, tangent planes and anchors (and the rest
    /// curvature's frame) updated from the last solution, until they agree.
    pub max_lag_rounds: usize,
    /// An increment in which a contact is made or lost or starts to slip is
    /// redone in halves down to 1 / 2^event_refinement of the full increment.
    pub event_refinement: u32,
    /// An increment that does not converge is halved down to
    /// 1 / 2^max_subdivisions of the full increment before giving up.
    pub max_subdivisions: u32,
    /// Radius of the gripper's collision sphere around the grip point, m:
    /// the paper's 15 mm ([`GRIPPER_RADIUS`]); the stability probe holds the
    /// cable with a thinner clamp inside the bores.
    pub gripper_radius: f64,
    /// A converged increment (from an equilibrium, the gripper moving) that
    /// puts a node farther than this from where the gripper's rigid motion
    /// takes it, beyond that rigid displacement itself, has jumped to a
    /// distant equilibrium: it is redone in halves like one that does not
    /// converge, and at the smallest increment taken as a snap-through, m.
    pub max_node_jump: f64,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            max_translation: 1e-3,
            max_rotation: 1f64.to_radians(),
            max_iterations: 100,
            tolerance: 1e-6,
            max_lag_rounds: 8,
            event_refinement: 0,
            max_subdivisions: 6,
            gripper_radius: GRIPPER_RADIUS,
            max_node_jump: 5e-3,
        }
    }
}

impl StepOptions {
    fn validate(&self) -> Result<(), SimError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.max_translation) || !pos(self.max_rotation) {
            return Err(SimError::Input {
                field: "max_translation/max_rotation",
                expected: "finite and > 0",
            });
        }
        if !pos(self.tolerance) {
            return Err(SimError::Input { field: "tolerance", expected: "finite and > 0" });
        }
        if self.max_iterations == 0 {
            return Err(SimError::Input { field: "max_iterations", expected: "at least 1" });
        }
        if !(self.max_node_jump.is_finite() && self.max_node_jump > 0.0) {
            return Err(SimError::Input { field: "max_node_jump", expected: "finite and > 0" });
        }
        if !(self.gripper_radius.is_finite() && self.gripper_radius >= 0.0) {
            return Err(SimError::Input { field: "gripper_radius", expected: "finite and >= 0" });
        }
        Ok(())
    }
}

/// How a step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepStatus {
    /// Every increment reached equilibrium within the tolerance.
    Converged,
    /// An increment did not converge within the iteration limit, even
    /// subdivided; the state is at the last converged increment.
    IterationLimit,
    /// A non-finite number appeared; the state was rolled back to the last
    /// converged increment.
    NonFinite,
    /// The gripper's collision sphere would touch or enter the environment;
    /// the state is at the last increment before that.
    GripperCollision,
}

/// Force and torque, N and N m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque, N m.
    pub torque: Vector3<f64>,
}

/// The outcome of [`step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// How it ended.
    pub status: StepStatus,
    /// Increments solved (accepted).
    pub increments: usize,
    /// Newton iterations over all increments tried.
    pub iterations: usize,
    /// Largest residual force on a free node at the last increment, N.
    pub residual: f64,
    /// Fraction of the requested motion done, in [0, 1].
    pub fraction: f64,
    /// Node positions at the end, m (world).
    pub nodes: Vec<Vector3<f64>>,
    /// Contacts at the end.
    pub contacts: Vec<Contact>,
    /// The simulated force-torque sensor: the wrench the cable exerts on the
    /// gripper, about the grip point, in the frame of the clamped section
    /// (the state's `pose`; see [`crate::sim::RodState::wrench`]) (N, N m). The
    /// torque about the cable axis is zero in this twist-free model.
    pub wrench: Wrench,
    /// Bending plus axial energy, J.
    pub elastic_energy: f64,
    /// Gravitational energy (zero at z = 0), J.
    pub gravitational_energy: f64,
    /// Deepest capsule penetration at any accepted increment, m.
    pub max_penetration: f64,
    /// Largest relative segment-length error at any accepted increment.
    pub max_strain: f64,
    /// Increments that found no equilibrium near the last one, or only a
    /// distant one, and were taken as a snap-through (see [`step`]).
    pub snaps: usize,
    /// Elastic and gravitational energy the snap-throughs released (the
    /// drop from the state before each to the state after), J.
    pub snap_energy: f64,
    /// Increments accepted at the smallest size with the friction's lagged
    /// normal forces not agreeing with the solution's (to 1 % of a contact's
    /// Coulomb limit): the cable is in equilibrium with friction off by the
    /// last round's change.
    pub unsettled: usize,
}

/// Moves the gripper from `state.pose` to `target` and brings the cable to
/// static equilibrium along the way.
///
/// The motion is split into increments of at most `max_translation` and
/// `max_rotation` (position interpolated linearly, orientation along the
/// shortest rotation); a zero motion is one static solve at the current pose.
/// Each increment is solved to equilibrium from the previous one. It is
/// halved when it does not converge, or converges with a node farther than
/// `max_node_jump` from where the gripper's rigid motion takes it (from an
/// equilibrium, not from a straight start): continuation with smaller
/// gripper steps on the same potential, toward the point where the
/// equilibrium the cable is on ends. It is also halved (down to
/// `event_refinement` levels) when a contact is made, lost or starts
/// slipping. At the smallest increment a distant equilibrium is accepted as
/// the snap-through it is (the end springing off an edge, past a vertex),
/// and an increment that has not converged is given a larger iteration
/// budget on the same potential; both count as snaps, with the energy they
/// released.
/// Errors are for invalid input only; solver outcomes are in
/// [`StepReport::status`].
pub fn step<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    state: &mut RodState,
    ws: &mut Workspace,
    target: &Isometry3<f64>,
    opts: &StepOptions,
) -> Result<StepReport, SimError> {
    validate_pose(target)?;
    state.validate(model)?;
    opts.validate()?;
    ws.resize(model.nodes());
    let start = state.pose;
    let dist = (target.translation.vector - start.translation.vector).norm();
    let rel = start.rotation.inverse() * target.rotation;
    let rel_axis = rel.scaled_axis();
    let angle = rel_axis.norm();
    // Rounding must not add an increment: 4 mm in 1 mm increments is 4.
    let parts = |x: f64| (x * (1.0 - 1e-9)).ceil();
    let count = parts(dist / opts.max_translation).max(parts(angle / opts.max_rotation)).max(1.0);
    if !(count < 1e9) {
        return Err(SimError::Input { field: "target_pose", expected: "a reachable pose (motion too long)" });
    }
    let base = 1.0 / count;
    // A jump needs a motion to follow: a static solve may settle anywhere.
    // A pose that differs by rounding (a rotation of 1e-17 rad from
    // composing the same frames two ways) is no motion.
    let moving = dist > MOTION_RESOLUTION || angle * model.dlo.length > MOTION_RESOLUTION;
    let min_fail = base / f64::from(1u32 << opts.max_subdivisions.min(30));
    let min_event = base / f64::from(1u32 << opts.event_refinement.min(30));
    let pose_at = |s: f64| -> Isometry3<f64> {
        let p = start.translation.vector + (target.translation.vector - start.translation.vector) * s;
        let r = start.rotation * UnitQuaternion::from_scaled_axis(rel_axis * s);
        Isometry3::from_parts(Translation3::from(p), r)
    };

    let mut done = 0.0;
    let mut h = base;
    let mut report = StepReport {
        status: StepStatus::Converged,
        increments: 0,
        iterations: 0,
        residual: 0.0,
        fraction: 0.0,
        nodes: Vec::new(),
        contacts: Vec::new(),
        wrench: Wrench::default(),
        elastic_energy: 0.0,
        gravitational_energy: 0.0,
        max_penetration: 0.0,
        max_strain: 0.0,
        snaps: 0,
        snap_energy: 0.0,
        unsettled: 0,
    };
    let mut last: Option<Increment> = None;
    loop {
        let remaining = 1.0 - done;
        let h_try = if remaining <= h * (1.0 + 1e-9) { remaining } else { h };
        let pose = if h_try >= remaining { *target } else { pose_at(done + h_try) };
        if gripper_collides(env, &pose, opts.gripper_radius) {
            report.status = StepStatus::GripperCollision;
            break;
        }
        let mut inc = solve_increment(env, model, state, ws, &pose, opts, Attempt::Follow);
        report.iterations += inc.iterations;
        // Converged, but far from the path: a jump to a distant equilibrium.
        let far = inc.status == StepStatus::Converged
            && moving
            && state.at_rest
            && jumped(state, ws, &pose, opts.max_node_jump);
        // A static solve is not made easier by halving a motion it lacks.
        let smallest = h_try <= min_fail * (1.0 + 1e-9) || !moving;
        if (inc.status != StepStatus::Converged || far) && !smallest {
            h = h_try / 2.0;
            continue;
        }
        let mut snapped = far;
        if inc.status == StepStatus::IterationLimit {
            // The same potential with room to descend all the way.
            inc = solve_increment(env, model, state, ws, &pose, opts, Attempt::Snap);
            report.iterations += inc.iterations;
            snapped = inc.status == StepStatus::Converged
                && moving
                && state.at_rest
                && jumped(state, ws, &pose, opts.max_node_jump);
        }
        if inc.status != StepStatus::Converged {
            report.status = inc.status;
            report.residual = inc.residual;
            break;
        }
        if !snapped && inc.event && h_try > min_event * (1.0 + 1e-9) {
            h = h_try / 2.0;
            continue;
        }
        if snapped && state.at_rest {
            let before = state_energies(model, state);
            let after = inc.energies;
            let released = (before.bending + before.stretching + before.gravity)
                - (after.bending + after.stretching + after.gravity);
            report.snap_energy += released.max(0.0);
        }
        report.snaps += usize::from(snapped);
        report.unsettled += usize::from(inc.unsettled);
        let from_rest = state.at_rest;
        commit(state, ws, &pose);
        if snapped || !from_rest {
            // A jump, or a settle from a shape that was no equilibrium (a
            // straight start), is no path to extrapolate.
            state.last_step = None;
        }
        report.increments += 1;
        report.max_penetration = report.max_penetration.max(inc.max_penetration);
        report.max_strain = report.max_strain.max(state.max_strain(model));
        done += h_try;
        last = Some(inc);
        if h_try >= remaining {
            done = 1.0;
            break;
        }
        h = (h * 2.0).min(base);
    }
    report.fraction = done;
    report.nodes = state.nodes.clone();
    report.contacts = state.contacts.clone();
    if let Some(inc) = last {
        if report.status == StepStatus::Converged {
            report.residual = inc.residual;
        }
        report.wrench = inc.wrench;
        state.wrench = Some(inc.wrench);
        report.elastic_energy = inc.energies.bending + inc.energies.stretching;
        report.gravitational_energy = inc.energies.gravity;
    } else {
        let e = state_energies(model, state);
        report.elastic_energy = e.bending + e.stretching;
        report.gravitational_energy = e.gravity;
    }
    Ok(report)
}

fn commit(state: &mut RodState, ws: &mut Workspace, pose: &Isometry3<f64>) {
    let last = state.last_step.get_or_insert_with(|| LastStep {
        translation: Vector3::zeros(),
        rotation: Vector3::zeros(),
        nodes: Vec::new(),
    });
    last.translation = pose.translation.vector - state.pose.translation.vector;
    last.rotation = (state.pose.rotation.inverse() * pose.rotation).scaled_axis();
    last.nodes.clear();
    last.nodes.extend(ws.x.iter().zip(&state.nodes).map(|(a, b)| a - b));
    state.nodes.copy_from_slice(&ws.x);
    state.pose = *pose;
    state.at_rest = true;
    std::mem::swap(&mut state.contacts, &mut ws.contacts);
    std::mem::swap(&mut state.memory, &mut ws.memory);
}

/// Whether the increment solved into `ws.x` moves some node more than
/// `limit` (m) farther from where the gripper's rigid motion from
/// `state.pose` to `pose` takes it than that rigid motion itself moves it: a
/// node may lag the whole rigid displacement (a tail lying on the table
/// while the gripper turns), but not more, on a path that goes on smoothly.
fn jumped(state: &RodState, ws: &Workspace, pose: &Isometry3<f64>, limit: f64) -> bool {
    let rel = pose * state.pose.inverse();
    state.nodes.iter().zip(&ws.x).any(|(before, after)| {
        let rigid = rel.transform_point(&Point3::from(*before)).coords;
        (after - rigid).norm() > limit + (rigid - before).norm()
    })
}

/// Whether a gripper sphere of `radius` (m) at `pose` touches or enters the
/// environment.
pub fn gripper_collides<E: Environment + ?Sized>(env: &E, pose: &Isometry3<f64>, radius: f64) -> bool {
    let p = Point3::from(pose.translation.vector);
    if env.contains_point(&p) {
        return true;
    }
    let mut near = Vec::new();
    env.point_proximity(&p, radius, &mut near);
    near.iter().any(|q| q.distance < radius)
}
