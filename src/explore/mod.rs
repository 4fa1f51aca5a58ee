//! Exploration where no edge guides (DESIGN §10.4-10.5, the paper's §7 and
//! Fig. 8): probing a face's border edges to fit the environment's pose,
//! the insertion re-targeted in the corrected model, and the baseline a
//! robot integrator uses today, blind spiral search.
//!
//! - [`fit`]: the least-squares planar pose (x, y, yaw) from probe points
//!   on nominal edge lines, its residuals, outlier rejection;
//! - [`spiral`]: the Archimedean spiral, its pitch from the clearance, its
//!   length and coverage;
//! - [`face`]: the probed face's plane, border edges and openings, and the
//!   probe plan drawn from them;
//! - [`robot`]: the gripper commands and what the robot reads back;
//! - [`probe`]: probing, the fit, the model update, the insertion and the
//!   local search of last resort ([`explore`]); in `probe::edge`, the
//!   slide that brackets an edge and the touches that pin it down; in
//!   `probe::blind`, the spiral baseline ([`spiral_search`]); in
//!   `probe::trial`, the sweep's trials ([`search_trial`]), the closed
//!   loop's hook ([`probe::from_loop`]) and the fit's error against the
//!   sampled pose ([`fit_error`]).
//!
//! The robot uses only its own gripper pose, its guarded moves' stop
//! status and distance, and its wrench sensor with noise; the true world
//! is read only to judge the goal and to report the fit's error against
//! the sampled pose.

pub mod face;
pub mod fit;
pub mod probe;
pub mod robot;
pub mod spiral;

pub use fit::{fit_pose, EdgeProbe, FitStatus, PlanarPose, PoseFit};
pub use probe::{
    explore, fit_error, search_trial, spiral_search, Exploration, ExploreFailure, Explorer, FitError,
    ProbeRecord, Search, SlideRecord, EXPLORE_BELOW,
};

/// Why exploration could not run (bad input or a bug; an exploration that
/// fails is an [`Exploration`] with an [`ExploreFailure`]).
#[derive(Debug, thiserror::Error)]
pub enum ExploreError {
    /// The task is not in the scene.
    #[error("the scene has no task {0:?}")]
    NoTask(String),
    /// The world cannot be perturbed as asked.
    #[error(transparent)]
    Perturb(#[from] crate::exec::PerturbError),
    /// The simulator refused its input.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// A motion cannot be run.
    #[error(transparent)]
    Skill(#[from] crate::skills::SkillError),
    /// The simulator found no equilibrium (the world is left where no
    /// motion can go on from).
    #[error("the simulator did not converge ({0:?})")]
    Simulation(crate::sim::StepStatus),
}
