//! Teaching: a demonstration to a task program, as a forward pipeline of
//! stages, each its own module with its own input and output (the paper's
//! §4-6):
//!
//! 1. [`trace`](super::trace): the cable simulated along the
//!    demonstration, every sample classified → [`Trace`];
//! 2. [`runs`](super::runs): the contact runs, mistakes filtered →
//!    [`ContactRuns`];
//! 3. [`pieces`](super::pieces): the pieces of motion and the rests →
//!    [`Pieces`];
//! 4. [`steps`](super::steps): the rows of Fig. 7 → [`Steps`](super::steps::Steps);
//! 5. [`sizing`](super::sizing): the transfers after established contacts
//!    sized in the nominal world → [`SizedProgram`](super::sizing::SizedProgram);
//! 6. [`replay`](super::replay): the program run as `dlonet exec --level
//!    0` runs it, wrenches recorded, outcomes checked → [`Replay`].
//!
//! [`teach`] only chains them.

use nalgebra::Isometry3;

use super::demo::Demonstration;
use super::pieces::{pieces, PieceSettings, Pieces};
use super::program::Program;
use super::replay::{replay, Replay};
use super::runs::{contact_runs, ContactRuns, Mistake, RunSettings};
use super::sizing::{size_transfers, Header, RunError, TransferSettings, TransferSizing};
use super::steps::steps;
use super::trace::{trace, Trace, TraceError};
use crate::contact::{ContactState, StabilityParams};
use crate::dlo::Dlo;
use crate::exec::{ExecOptions, PerturbedWorld};
use crate::scene::{Scene, Task};
use crate::sim::{RodModel, SimError, World};
use crate::skills::SimCounts;

pub use super::sizing::{end_force_along, press_depth, size_transfer, TransferLimit};

/// Settings of every stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TeachSettings {
    /// Stage 2: the mistake filter.
    pub runs: RunSettings,
    /// Stage 3: the pieces of motion.
    pub pieces: PieceSettings,
    /// Stage 5: the transfers after established contacts.
    pub transfers: TransferSettings,
    /// Stages 5 and 6 run the program as `dlonet exec` does, with these options.
    pub exec: ExecOptions,
}

impl TeachSettings {
    /// The defaults for `cable` gripped `grip_distance` (m) from its manipulated end.
    pub fn new(cable: &Dlo, grip_distance: f64) -> Self {
        TeachSettings {
            runs: RunSettings::new(cable, grip_distance),
            pieces: PieceSettings::new(),
            transfers: TransferSettings::default(),
            exec: ExecOptions::default(),
        }
    }
}

/// Why a program cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum TeachError {
    /// The task is not in the scene.
    #[error("{file}: no task `{task}` (the scene has: {available})")]
    NoTask {
        /// The scene file.
        file: String,
        /// The task asked for.
        task: String,
        /// The scene's tasks.
        available: String,
    },
    /// The scene has several tasks and none was named.
    #[error("{file}: the scene has several tasks ({available}); name one with --task")]
    WhichTask {
        /// The scene file.
        file: String,
        /// The scene's tasks.
        available: String,
    },
    /// The cable of the scene and task cannot be simulated.
    #[error("{file}: cable or grip of task `{task}`: {source}")]
    Cable {
        /// The scene file.
        file: String,
        /// The task.
        task: String,
        /// The simulator's complaint.
        source: SimError,
    },
    /// The demonstration cannot be simulated.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The cable never touches the environment: there is no contact
    /// situation to change, and so nothing to teach.
    #[error(
        "{file}:{first}-{last}: the cable never touches the environment along the demonstration \
         (nothing to teach: a program is made of contact changes)"
    )]
    NoContact {
        /// The demonstration file.
        file: String,
        /// Its first sample's line.
        first: usize,
        /// Its last sample's line.
        last: usize,
    },
    /// The generated program cannot be run (a bug if it happens).
    #[error(transparent)]
    Run(#[from] RunError),
}

impl TeachError {
    /// Whether the input (scene, task, demonstration) is at fault rather
    /// than the solver or the generator.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, TeachError::Trace(TraceError::Solver { .. }) | TeachError::Run(_))
    }
}

/// What teaching produced: the program and every stage's output.
#[derive(Clone, Debug)]
pub struct Taught {
    /// The program (stage 6's, with its wrenches).
    pub program: Program,
    /// Stage 1.
    pub trace: Trace,
    /// Stage 2.
    pub runs: ContactRuns,
    /// Stage 3.
    pub pieces: Pieces,
    /// Stage 5's sizing of the transfers after established contacts.
    pub transfers: Vec<TransferSizing>,
    /// Stage 6.
    pub replay: Replay,
    /// The simulator's work over the stages: trace, sizing, replay.
    pub counts: TeachCounts,
}

/// The simulator's work per stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TeachCounts {
    /// Following the demonstration (stage 1).
    pub trace: SimCounts,
    /// Running and probing to size the transfers (stage 5).
    pub sizing: SimCounts,
    /// The replay (stage 6).
    pub replay: SimCounts,
}

impl TeachCounts {
    /// All stages together.
    pub fn total(&self) -> SimCounts {
        [self.trace, self.sizing, self.replay].into_iter().sum()
    }
}

impl Taught {
    /// The situations dropped as mistakes (stage 2).
    pub fn mistakes(&self) -> &[Mistake] {
        &self.runs.mistakes
    }

    /// Whether the task's goal holds after the replay in the nominal world.
    pub fn goal_reached(&self) -> bool {
        self.replay.goal_reached
    }

    /// Whether the task's goal holds at the end of the demonstration itself
    /// (as simulated): a demonstration that misses it taught a program that
    /// does what it did.
    pub fn demonstration_reaches_goal(&self) -> bool {
        self.trace.records.last().is_some_and(|r| r.goal)
    }

    /// Steps whose replay did not end as demonstrated (see [`Replay::problems`]).
    pub fn replay_problems(&self) -> &[String] {
        &self.replay.problems
    }

    /// Steps whose replay differs from the demonstration only in incidental
    /// body contacts (see [`Replay::incidental`]).
    pub fn replay_incidental(&self) -> &[String] {
        &self.replay.incidental
    }
}

/// Makes the program of `task` in the nominal world `pw` (whose scene and
/// cable it is) from `demo`: the six stages chained.
pub fn teach(
    pw: &mut PerturbedWorld,
    task: &Task,
    demo: &Demonstration,
    settings: &TeachSettings,
) -> Result<Taught, TeachError> {
    let end = pw.world.model.grip.end;
    let trace = trace(&mut pw.world, demo, &task.goal)?;
    if !trace.records.iter().any(|r| r.part.states().iter().any(ContactState::touches_environment)) {
        let line = |i: usize| trace.records[i].line;
        return Err(TeachError::NoContact {
            file: demo.file.clone(),
            first: line(0),
            last: line(trace.records.len() - 1),
        });
    }
    let runs = contact_runs(&trace, end, &settings.runs);
    let pieces = pieces(&trace, &runs, &settings.pieces);
    let params = StabilityParams::nominal(&pw.world.model.dlo, pw.world.model.grip.distance);
    let steps = steps(&pw.world.env, &params, &trace, &runs, &pieces, end);
    let scene = pw.world.env.name().to_string();
    let header =
        Header { scene: &scene, task: &task.name, start: trace.records[0].pose, grip: pw.world.model.grip };
    let sized = size_transfers(pw, &header, steps, &settings.transfers, &settings.exec, &demo.file)?;
    let transfers = sized.transfers.clone();
    let sizing = sized.counts;
    let replay = replay(pw, sized, &settings.exec, &demo.file)?;
    let counts = TeachCounts { trace: trace.counts, sizing, replay: replay.counts };
    Ok(Taught { program: replay.program.clone(), trace, runs, pieces, transfers, replay, counts })
}

/// The nominal world of `task` in `scene`: the cable model from the scene
/// and the task's grip, the cable straight at `pose`.
pub fn world_for(scene: Scene, task: &Task, pose: &Isometry3<f64>) -> Result<PerturbedWorld, TeachError> {
    let file = scene.file().to_string();
    let cable = |source| TeachError::Cable { file: file.clone(), task: task.name.clone(), source };
    let model = RodModel::new(scene.cable(), task.grip).map_err(cable)?;
    Ok(PerturbedWorld::nominal(World::new(scene, model, pose).map_err(cable)?))
}
