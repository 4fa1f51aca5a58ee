//! Teaching, stage 6: the replay check (the paper's §5: "the PbD system can
//! be used to further examine ... such a task-description"). The sized
//! program is run in the nominal world exactly as `dlonet exec --level 0`
//! runs it; the expected wrenches before and after every step are recorded
//! from that run, and every step's outcome is compared with the stable
//! situation the demonstration reached there.
//!
//! Input: the [`SizedProgram`] of stage 5 and the nominal world. Output: a
//! [`Replay`]: the program with its wrenches, exec's record of every step,
//! the failure that stopped the run if one did, where the replay's
//! situations differ from the demonstration's in what the program relies on
//! (the problems) and only in incidental contacts (the notes; the strict
//! nop check makes every difference a problem), and whether the task's goal
//! holds at the end.

use super::program::Program;
use super::sizing::{RunError, SizedProgram};
use crate::contact::{same_contact, ContactSituation};
use crate::exec::{compare_parts, execute, ExecOptions, Failure, NopCheck, PerturbedWorld, StepRecord};
use crate::sim::RodState;
use crate::skills::SimCounts;

/// What stage 6 gives.
#[derive(Clone, Debug)]
pub struct Replay {
    /// The program, with the expected wrenches of every step that ran.
    pub program: Program,
    /// exec's record of every step that ran.
    pub records: Vec<StepRecord>,
    /// The step failure that stopped the run, if one did.
    pub failure: Option<Failure>,
    /// Steps whose outcome differs from the demonstration's: the failure,
    /// and situations that differ from the demonstrated ones in what the
    /// rest of the program relies on ([`crate::exec::relied_on`]).
    pub problems: Vec<String>,
    /// Steps whose situation differs from the demonstrated one only in
    /// incidental contacts of the body.
    pub incidental: Vec<String>,
    /// Whether the task's goal holds after the run.
    pub goal_reached: bool,
    /// The simulator's work over the run.
    pub counts: SimCounts,
}

/// Stage 6: replays `sized` in the nominal world `pw` (see the module
/// docs); `file` names the demonstration in messages.
pub fn replay(
    pw: &mut PerturbedWorld,
    sized: SizedProgram,
    opts: &ExecOptions,
    file: &str,
) -> Result<Replay, RunError> {
    let SizedProgram { mut program, expect, .. } = sized;
    let start = program.start.to_isometry();
    pw.world.state = RodState::new_straight(&pw.world.model, &start)
        .map_err(|e| crate::exec::ExecError::Perturb(e.into()))?;
    let start_wrench = crate::exec::start_program(pw, &program)?.ok();
    pw.world.state = RodState::new_straight(&pw.world.model, &start)
        .map_err(|e| crate::exec::ExecError::Perturb(e.into()))?;
    let (records, failure) = execute(pw, &program, file, opts)?;
    let mut problems = Vec::new();
    let mut incidental = Vec::new();
    let mut wrench = start_wrench;
    for r in &records {
        let step = &mut program.steps[r.index];
        step.wrench_before = wrench;
        if r.wrench_after.is_some() {
            wrench = r.wrench_after;
        }
        step.wrench_after = wrench;
        let observed = r.observed_situation.parse::<ContactSituation>().ok();
        if let (Some(want), Some(got)) = (&expect[r.index], observed) {
            if !same_contact(got.states(), want.states()) {
                let end = pw.world.model.grip.end;
                let (want_part, got_part) = (want.manipulated_part(end), got.manipulated_part(end));
                let next = program.steps.get(r.index + 1);
                let check = if opts.nops == NopCheck::Strict { NopCheck::Strict } else { NopCheck::ReliedOn };
                let relied = compare_parts(pw, want_part, got_part, next, check).map_err(|source| {
                    crate::exec::ExecError::Step { file: file.to_string(), step: r.index + 1, source }
                })?;
                let line = format!("step {}: ends in {got}, demonstrated {want}", r.index);
                match relied {
                    Some(_) => problems.push(line),
                    None => incidental.push(line),
                }
            }
        }
    }
    if let Some(f) = &failure {
        let at = f.step.map_or("the start".to_string(), |i| format!("step {i}"));
        problems.push(format!("{at}: {}: {}", f.cause.as_str(), f.message));
    }
    let goal_reached = pw.goal_holds(&program.task).unwrap_or(false);
    let counts = records.iter().map(|r| r.counts).sum();
    Ok(Replay { program, records, failure, problems, incidental, goal_reached, counts })
}
