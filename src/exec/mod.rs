//! Execution in a simulated "real" world (DESIGN §10): the perturbed world
//! every strategy runs in ([`perturb`]) and the paper's own baseline, the
//! open-loop program ([`open_loop`]).

pub mod motion;
pub mod open_loop;
pub mod perturb;
pub mod stats;
pub mod trace;

pub(crate) use open_loop::compare_parts;
pub use open_loop::{
    check_program, execute, execute_recorded, relied_on, run_program, run_program_recorded, run_step,
    start_program, ExecOptions, ExecReport, Failure, FailureCause, NopCheck, StepRecord, PRESS_ANGLE_DEG,
    ROBOT_SPEED, ROBOT_TURN_RATE_DEG,
};
pub use perturb::{max_level, PerturbError, Perturbation, PerturbedWorld, SceneSource, PERTURBATION_STREAM};
pub use stats::wilson_interval;

/// Why a program cannot be executed (bad input; a run that fails is an
/// [`ExecReport`] with a [`Failure`], not an error).
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    /// The scene file cannot be read or built.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The program file cannot be read, or does not fit the scene or task.
    #[error(transparent)]
    Program(#[from] crate::pbd::ProgramError),
    /// The world cannot be perturbed as asked.
    #[error(transparent)]
    Perturb(#[from] PerturbError),
    /// A step's motion cannot be executed (a field the program's own checks
    /// cannot see, such as a slope on a vertical direction).
    #[error("{file}: steps[{step}]: cannot execute: {source}")]
    Step {
        /// The program file.
        file: String,
        /// The step's index.
        step: usize,
        /// What the skill said.
        source: crate::skills::SkillError,
    },
    /// A command-line argument out of its range.
    #[error("argument {name} = {value}: expected {expected}")]
    Argument {
        /// The argument, e.g. `--level`.
        name: &'static str,
        /// Its value as given.
        value: String,
        /// What was expected.
        expected: String,
    },
}
