//! The closed loop on the net (DESIGN §10, issue 13): localisation,
//! navigation and recovery in a perturbed world that the robot sees only
//! through its sensors.
//!
//! - [`belief`]: a belief over the net's nodes plus an "outside the net"
//!   mass, predicted by the chosen link's outcome counts and corrected by
//!   the likelihood of the observed wrench, distance and (optionally) the
//!   situation observer's report.
//! - [`policy`]: value iteration on the net for the probability of reaching
//!   a goal node within H steps (computed once per net), and QMDP over
//!   links to act on the belief.
//! - [`run`]: one trial: the world, the sensors, the loop; and the sweep's
//!   closed-loop entry point.
//! - [`clearance`]: what a gripper collision tells of the world, and the
//!   links it leaves out.
//! - [`hand`]: the in-hand calibration, where the held cable's end is
//!   from the wrench it hangs with at the start.
//! - [`recover`]: what the loop does when the world has left the net.
//! - [`search`]: a touch-down search when an approach from a free node
//!   met nothing.
//! - [`seat`]: the push that seats the end before the robot opens on a
//!   hole goal, and what it says of the belief.
//! - [`stance`]: where the gripper stood at each outcome, a gate on the
//!   belief: hypotheses whose particles stood far from the robot's
//!   gripper go outside the net.
//! - [`sense`]: what the robot senses of one motion (the noisy wrench,
//!   the observer's report), and the truth beside it for the trace.
//! - [`report`]: what a trial reports, step by step.

pub mod belief;
pub mod clearance;
pub mod expand;
pub mod hand;
pub mod policy;
pub mod recover;
pub mod report;
pub mod run;
pub mod search;
pub mod seat;
pub mod sense;
pub mod stance;

pub use belief::{Belief, NetIndex, Observation, SensorModel};
pub use policy::{default_horizon, Policy};
pub use run::{
    closed_loop, closed_loop_explore, closed_loop_observed, run_trial, Navigator, RunOptions, RunReport,
    StepRecord,
};

/// Why a closed-loop trial cannot run (bad input or a bug; a trial that
/// fails is a [`RunReport`] with a failure cause).
#[derive(Debug, thiserror::Error)]
pub enum NavigateError {
    /// The net's task is not in the scene.
    #[error("the scene has no task {0:?} (the net's task)")]
    NoTask(String),
    /// The world cannot be perturbed as asked.
    #[error(transparent)]
    Perturb(#[from] crate::exec::PerturbError),
    /// The simulator refused its input.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// A link's motion cannot be run (a bug in the net).
    #[error(transparent)]
    Skill(#[from] crate::skills::SkillError),
    /// Exploration could not run.
    #[error(transparent)]
    Explore(#[from] crate::explore::ExploreError),
}
