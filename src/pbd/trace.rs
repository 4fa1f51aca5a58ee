//! Teaching, stage 1: the trace. The cable simulated along the
//! demonstration, and every sample's contact situation (the paper's §4:
//! "for each discrete time step, the system maintains a separate list of
//! all contacts").
//!
//! Input: the nominal world of the task and a [`Demonstration`]. Output: a
//! [`Trace`], one [`Record`] per sample, and more between two samples that
//! lie farther apart than [`STEP_M`] or [`STEP_DEG`]: its time and line,
//! the gripper pose, the manipulated part of the contact situation (the
//! gripper to the manipulated end, what Fig. 7 writes), the simulated
//! force-torque sensor, which is also what the demonstrator feels through
//! the haptic device, and the contact forces on the manipulated stretch.
//! The extra records make the trace observe the demonstration as a guarded
//! move observes the robot's motion, every millimetre, whatever the sample
//! rate: a hand at 60 mm/s sampled at 20 Hz moves 3 mm a sample, more than
//! the end spends on the vertex V148 before it snaps into bore A.
//!
//! A sample the program cannot be made from is an error naming the
//! demonstration's line: the gripper outside the workspace (farther from
//! the scene's solids than the cable is long, where nothing of the task
//! can happen), the gripper's 15 mm sphere in the environment (a hand that
//! passes through a wall), or a cable state the simulator cannot find (its
//! failure, reported as such).

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::demo::Demonstration;
use crate::contact::{classify, ContactSituation};
use crate::scene::{Goal, Scene};
use crate::sim::{RodState, SimError, StepStatus, World, Wrench};
use crate::skills::SimCounts;

/// The most the gripper moves between two records, m: the guarded move's
/// increment ([`crate::skills::GuardSettings`]).
pub const STEP_M: f64 = 1e-3;
/// The most the gripper turns between two records, degrees.
pub const STEP_DEG: f64 = 1.0;

/// One demonstration sample, or a point between two, with the simulated
/// cable's contact situation.
#[derive(Clone, Debug)]
pub struct Record {
    /// Time, s (interpolated between two samples).
    pub t: f64,
    /// The demonstration file's line (of the sample it leads to).
    pub line: usize,
    /// The gripper pose.
    pub pose: Isometry3<f64>,
    /// The manipulated part of the contact situation.
    pub part: ContactSituation,
    /// The simulated gripper wrench (gripper frame).
    pub wrench: Wrench,
    /// The normal force of the contacts on the manipulated end's segment, N.
    pub end_force: f64,
    /// The normal force of the contacts on the rest of the manipulated
    /// stretch (the body between the end's segment and the gripped ones), N.
    pub body_force: f64,
    /// Whether the task's goal holds.
    pub goal: bool,
    /// Whether the end the goal concerns is inside the goal's hole, at any
    /// depth (false for a goal that is no hole).
    pub in_goal_hole: bool,
}

/// The cable simulated along a demonstration.
#[derive(Clone, Debug)]
pub struct Trace {
    /// The demonstration file (for messages).
    pub file: String,
    /// The records, in time order: at least one per sample.
    pub records: Vec<Record>,
    /// The cable state at the first sample (settled), to replay from.
    pub start: RodState,
    /// The simulator's work along the demonstration.
    pub counts: SimCounts,
}

impl Trace {
    /// The translation of the gripper from sample `a` to sample `b`, m.
    pub fn chord(&self, a: usize, b: usize) -> Vector3<f64> {
        self.records[b].pose.translation.vector - self.records[a].pose.translation.vector
    }
}

/// The simulator could not follow a demonstration, or the demonstration
/// asks for what no task can be made of.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// Invalid input to the simulator (a pose it rejects).
    #[error("{file}:{line}: {source}")]
    Input {
        /// The demonstration file.
        file: String,
        /// The sample's line.
        line: usize,
        /// The simulator's complaint.
        source: SimError,
    },
    /// The gripper leaves the workspace.
    #[error(
        "{file}:{line}: the gripper at ({:.3}, {:.3}, {:.3}) m leaves the workspace (the scene's solids, \
         [{:.3}, {:.3}] x [{:.3}, {:.3}] x [{:.3}, {:.3}] m, and the cable's length {reach:.3} m around them)",
        position[0], position[1], position[2], low[0], high[0], low[1], high[1], low[2], high[2]
    )]
    Workspace {
        /// The demonstration file.
        file: String,
        /// The sample's line.
        line: usize,
        /// The grip point, m.
        position: [f64; 3],
        /// The solids' bounding box, lower corner, m.
        low: [f64; 3],
        /// Its upper corner, m.
        high: [f64; 3],
        /// How far around it the workspace reaches, m.
        reach: f64,
    },
    /// The gripper would enter the environment.
    #[error("{file}:{line}: the gripper's 15 mm sphere runs into the environment at this sample")]
    Collision {
        /// The demonstration file.
        file: String,
        /// The sample's line.
        line: usize,
    },
    /// The solver found no equilibrium.
    #[error("{file}:{line}: simulation failed: the cable simulation does not converge at this sample ({status:?})")]
    Solver {
        /// The demonstration file.
        file: String,
        /// The sample's line.
        line: usize,
        /// The simulator's status.
        status: StepStatus,
    },
}

/// The manipulated part of the current situation in `world`.
pub fn manipulated_part(world: &World<Scene>) -> ContactSituation {
    let s = classify(&world.env, &world.model, &world.state);
    ContactSituation::new(s.manipulated_part(world.model.grip.end).iter().cloned()).unwrap_or(s)
}

/// The contact forces on the manipulated stretch: (its end's segment, the
/// rest up to the gripped segments), N.
pub fn stretch_forces(world: &World<Scene>) -> (f64, f64) {
    let m = &world.model;
    let (n, g) = (m.segments(), m.grip_node);
    let at_start = m.grip.end == crate::dlo::CableEnd::Start;
    let end_segment = if at_start { 0 } else { n - 1 };
    // classify's gripped stretch: the two segments at the grip node.
    let body = |seg: usize| if at_start { seg + 1 < g } else { seg > g } && seg != end_segment;
    let (mut end, mut rest) = (0.0, 0.0);
    for c in &world.state.contacts {
        if c.segment == end_segment {
            end += c.normal_force;
        } else if body(c.segment) {
            rest += c.normal_force;
        }
    }
    (end, rest)
}

/// The bounding box of the scene's solids, m.
fn bounds(scene: &Scene) -> (Point3<f64>, Point3<f64>) {
    let mut low = Point3::from(Vector3::repeat(f64::INFINITY));
    let mut high = Point3::from(Vector3::repeat(f64::NEG_INFINITY));
    for p in scene.solids().iter().flat_map(|s| &s.vertices) {
        low = low.inf(p);
        high = high.sup(p);
    }
    (low, high)
}

/// Whether `goal` holds in `world`.
pub fn goal_holds(world: &World<Scene>, goal: &Goal) -> bool {
    let n = world.model.end_node(goal.end());
    let next = if n == 0 { 1 } else { n - 1 };
    let tip = world.state.nodes[n];
    goal.holds(&world.env, &Point3::from(tip), &(tip - world.state.nodes[next]).normalize())
}

/// Whether the end `goal` concerns is inside its hole in `world`, at any depth.
pub fn in_goal_hole(world: &World<Scene>, goal: &Goal) -> bool {
    let tip = Point3::from(world.state.nodes[world.model.end_node(goal.end())]);
    match goal {
        Goal::InHole { hole, .. } => world.env.holes()[*hole].depth_of(&tip).is_some(),
        Goal::AtFeature { .. } => false,
    }
}

/// Simulates the cable along `demo` in `world` (its state is replaced by
/// the cable straight at the first pose, settled there); `goal` is the
/// task's.
pub fn trace(world: &mut World<Scene>, demo: &Demonstration, goal: &Goal) -> Result<Trace, TraceError> {
    let file = &demo.file;
    let input = |line, source| TraceError::Input { file: file.clone(), line, source };
    let (low, high) = bounds(&world.env);
    let reach = world.model.dlo.length;
    for s in &demo.samples {
        let p = Point3::from(s.pose.translation.vector);
        let outside = (0..3).any(|k| p[k] < low[k] - reach || p[k] > high[k] + reach);
        if outside {
            return Err(TraceError::Workspace {
                file: file.clone(),
                line: s.line,
                position: p.coords.into(),
                low: low.coords.into(),
                high: high.coords.into(),
                reach,
            });
        }
    }
    let first = &demo.samples[0];
    world.state = RodState::new_straight(&world.model, &first.pose).map_err(|e| input(first.line, e))?;
    let mut records: Vec<Record> = Vec::with_capacity(demo.samples.len());
    let mut start = None;
    let mut counts = SimCounts::default();
    let mut previous: Option<(f64, Isometry3<f64>)> = None;
    for s in &demo.samples {
        let (t0, p0) = previous.unwrap_or((s.t, s.pose));
        let shift = (s.pose.translation.vector - p0.translation.vector).norm();
        let turn = p0.rotation.angle_to(&s.pose.rotation).to_degrees();
        let parts = ((shift / STEP_M).max(turn / STEP_DEG).ceil() as usize).max(1);
        for k in 1..=parts {
            let f = k as f64 / parts as f64;
            let pose = Isometry3::from_parts(
                Translation3::from(p0.translation.vector.lerp(&s.pose.translation.vector, f)),
                p0.rotation.slerp(&s.pose.rotation, f),
            );
            let report = world.move_to(&pose).map_err(|e| input(s.line, e))?;
            counts.add_report(&report);
            match report.status {
                StepStatus::Converged => {}
                StepStatus::GripperCollision => {
                    return Err(TraceError::Collision { file: file.clone(), line: s.line })
                }
                status => return Err(TraceError::Solver { file: file.clone(), line: s.line, status }),
            }
            if start.is_none() {
                start = Some(world.state.clone());
            }
            let (end_force, body_force) = stretch_forces(world);
            records.push(Record {
                t: t0 + (s.t - t0) * f,
                line: s.line,
                pose,
                part: manipulated_part(world),
                wrench: report.wrench,
                end_force,
                body_force,
                goal: goal_holds(world, goal),
                in_goal_hole: in_goal_hole(world, goal),
            });
        }
        previous = Some((s.t, s.pose));
    }
    let start = start.unwrap_or_else(|| world.state.clone());
    Ok(Trace { file: file.clone(), records, start, counts })
}
