//! Open-loop execution of a task program: the paper's own system (§6) and
//! the baseline the net must beat.
//!
//! The robot starts at the program's start pose (the cable settled there)
//! and runs the steps in order, with no feedback but each step's own stop
//! condition, as the paper's sensors give it:
//! - a `move` with a fixed distance (a transfer) travels that distance; its
//!   situation is recorded, not checked;
//! - any other `move` is a guarded move along the step's direction that
//!   stops only on the step's expected transition: the manipulated part of
//!   the situation (gripper to manipulated end) the same contact as the
//!   step's target ([`crate::contact::same_contact`]),
//!   and every transient or in-stable state of the target (or the step's
//!   `passed` list, when given) passed on the way, in order. A target with
//!   such a state is Fig. 7's row of a transient or spontaneous transition:
//!   the guarded move cannot stop in it, so it stops in the stable
//!   situation after it, which the following `nop` names. Another stable
//!   situation met first does not stop the robot (its sensors wait for the
//!   expected transition): the move goes on in the same direction. The
//!   maximal distance reached without the transition is the failure
//!   "transition not observed";
//! - a `nop` moves nothing and checks the situation against its target
//!   ("unexpected situation" otherwise): it is the stable situation the
//!   preceding transition was to end in, the one point where the program
//!   states the situation without a motion to observe it by. By default
//!   ([`NopCheck::ReliedOn`]) it checks the part of the situation the rest
//!   of the program relies on ([`relied_on`]): the manipulated end's state,
//!   and the body's contacts the next move presses on, not incidental ones
//!   (after the snap past V148 the body may or may not rest on the bore's
//!   mouth's side edge E4_12, and the push into the bore goes away from it);
//!   [`NopCheck::Strict`] checks the whole manipulated part, and
//!   [`NopCheck::Off`] nothing;
//! - `open` ends the program (the gripper is not simulated opening: the
//!   goal is checked with the cable still held).
//!
//! The first failing step stops the run. The run succeeds when the task's
//! goal holds at the end, however it ended.
//!
//! Every step reports the simulator's work (increments, Newton iterations,
//! snaps, summed over its guarded moves), and the run their sums.
//!
//! Robot time is modelled with a nominal speed for force-guarded motion,
//! [`ROBOT_SPEED`], and turn rate, [`ROBOT_TURN_RATE_DEG`]: each motion
//! takes the longer of its translation and rotation times.

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use super::motion::{MotionResult, Risk};
use super::perturb::{Perturbation, PerturbedWorld, SceneSource};
use super::ExecError;
use crate::contact::EnvPrimitive;
use crate::contact::{
    classify_with, guiding, same_contact, ContactSituation, ContactState, Stability, StabilityParams,
    Tolerances, TransitionClass,
};
use crate::dlo::CableEnd;
use crate::pbd::{Command, Program, ProgramError, ProgramStep};
use crate::scene::Scene;
use crate::sim::{StepStatus, Wrench};
use crate::skills::{
    motion_direction, GuardSettings, MotionPrimitive, MoveOutcome, MoveStatus, SimCounts, Slope,
};

/// Nominal gripper speed of a guarded move, m/s (force-guarded motion in
/// contact, a typical industrial setting).
pub const ROBOT_SPEED: f64 = 0.02;

/// Nominal gripper turn rate, degrees per second.
pub const ROBOT_TURN_RATE_DEG: f64 = 30.0;

/// A move within this angle of a face's plane slides along it rather
/// than pressing on it, degrees (the angle within which teaching has a
/// move follow a face).
pub const PRESS_ANGLE_DEG: f64 = 5.0;

/// What a `nop` checks of its target situation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NopCheck {
    /// Nothing.
    Off,
    /// The part the rest of the program relies on ([`relied_on`]).
    ReliedOn,
    /// The whole manipulated part, as [`same_contact`] compares it.
    Strict,
}

/// How the open-loop executor runs a program.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ExecOptions {
    /// The guarded-move controller (increment, force limit).
    pub guard: GuardSettings,
    /// What every `nop` checks (see the module documentation).
    pub nops: NopCheck,
    /// Fail a step whenever the force guard trips (see the module
    /// documentation); by default the guard only ends the motion.
    pub abort_on_force_limit: bool,
}

impl Default for ExecOptions {
    fn default() -> Self {
        ExecOptions { guard: GuardSettings::default(), nops: NopCheck::ReliedOn, abort_on_force_limit: false }
    }
}

/// Why a run did not reach its goal, or why a step stopped it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCause {
    /// The cable found no equilibrium at the start pose, or the gripper
    /// collides there.
    StartFailed,
    /// A guarded move reached its maximal distance without its expected
    /// transition.
    TransitionNotObserved,
    /// A `nop` found another situation than its target.
    UnexpectedSituation,
    /// The gripper force crossed the guard's limit.
    WrenchLimit,
    /// The gripper's collision sphere would touch the environment.
    GripperCollision,
    /// The simulator could not follow (no convergence, non-finite numbers).
    SimulationFailed,
    /// Every step ran, but the goal does not hold.
    GoalNotReached,
}

impl FailureCause {
    /// The cause in words, as reports and tables print it.
    pub fn as_str(self) -> &'static str {
        match self {
            FailureCause::StartFailed => "start failed",
            FailureCause::TransitionNotObserved => "transition not observed",
            FailureCause::UnexpectedSituation => "unexpected situation",
            FailureCause::WrenchLimit => "wrench limit",
            FailureCause::GripperCollision => "gripper collision",
            FailureCause::SimulationFailed => "simulation failed",
            FailureCause::GoalNotReached => "goal not reached",
        }
    }
}

/// A failure: where and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    /// The program step (index into `steps`), None for the start and the goal.
    pub step: Option<usize>,
    /// The cause.
    pub cause: FailureCause,
    /// What was expected and what happened, for people.
    pub message: String,
}

/// What one program step did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// Index of the step in the program.
    pub index: usize,
    /// The robot command.
    pub command: Command,
    /// The program's transition class for the step.
    pub transition: Option<TransitionClass>,
    /// The class of what happened (from the situations before and after and
    /// the states passed); None for `nop` and `open`.
    pub observed_transition: Option<TransitionClass>,
    /// The program's target situation (the manipulated part).
    pub expected_situation: String,
    /// The manipulated part of the situation after the step, ASCII notation.
    pub observed_situation: String,
    /// The transient and in-stable states passed during the step.
    pub passed: Vec<String>,
    /// Other stable situations a guarded move met before its expected one
    /// (it went on through them), manipulated parts in ASCII notation.
    pub went_past: Vec<String>,
    /// Gripper travel along the step's direction, m (what its minimal and
    /// maximal distances refer to).
    pub distance_m: f64,
    /// Length of the gripper's path, m.
    pub path_m: f64,
    /// Largest gripper force during the step, N.
    pub max_force_n: f64,
    /// Modelled robot time of the step, s.
    pub robot_time_s: f64,
    /// How the last guarded move of the step stopped (None for `nop`, `open`).
    pub move_status: Option<MoveStatus>,
    /// `ok`, or the step's failure cause.
    pub status: String,
    /// The simulated gripper wrench at the end of the step's last guarded
    /// move (gripper frame; None for `nop` and `open`).
    pub wrench_after: Option<Wrench>,
    /// The simulator's work over the step's guarded moves.
    #[serde(flatten)]
    pub counts: SimCounts,
    /// Newton iterations of each gripper increment of the step, in order.
    pub increment_iterations: Vec<usize>,
}

/// The result of running a program open loop in a perturbed world: the
/// keys of DESIGN §12 for `exec` and the cause of failure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExecReport {
    /// The scene's name.
    pub scene: String,
    /// The task's name.
    pub task: String,
    /// The uncertainty level X.
    pub level: f64,
    /// The seed of the perturbation.
    pub seed: u64,
    /// The world's perturbation.
    pub perturbation: Perturbation,
    /// Whether the task's goal holds at the end.
    pub success: bool,
    /// The contact situation at the end, V_S to V_E, ASCII notation.
    pub final_situation: String,
    /// Its manipulated part (gripper to manipulated end), as programs write it.
    pub final_part: String,
    /// Where the cable end the goal concerns is at the end, m (world).
    pub end_position_m: [f64; 3],
    /// The steps run, in order (the run stops at the first failing one).
    pub steps: Vec<StepRecord>,
    /// Gripper path length over all steps, m.
    pub motion_length_m: f64,
    /// Modelled robot time over all steps, s.
    pub robot_time_s: f64,
    /// The simulator's work over all steps' guarded moves.
    #[serde(flatten)]
    pub counts: SimCounts,
    /// Why the goal was not reached (None on success).
    pub failure: Option<Failure>,
    /// The step failure that stopped the run, if one did (also on success:
    /// the goal may already hold when a last transfer trips the force limit).
    pub stopped_by: Option<Failure>,
    /// Wall time of the whole run (world building included), s.
    pub wall_seconds: f64,
}

/// Checks that `program` (read from `file`) is for `scene` and, when given,
/// `task`, with a grip on the cable.
pub fn check_program(
    scene: &Scene,
    program: &Program,
    file: &str,
    task: Option<&str>,
) -> Result<(), ProgramError> {
    let bad = |field: &str, expected: String| ProgramError::Invalid {
        file: file.to_string(),
        field: field.to_string(),
        expected,
    };
    if program.scene != scene.name() {
        return Err(bad(
            "scene",
            format!("\"{}\" (the scene's name), found \"{}\"", scene.name(), program.scene),
        ));
    }
    if let Some(t) = task {
        if program.task != t {
            return Err(bad("task", format!("\"{t}\" (--task), found \"{}\"", program.task)));
        }
    }
    if scene.task(&program.task).is_none() {
        let names: Vec<&str> = scene.tasks().iter().map(|t| t.name.as_str()).collect();
        return Err(bad(
            "task",
            format!("one of the scene's tasks ({}), found \"{}\"", names.join(", "), program.task),
        ));
    }
    let length = scene.cable().length;
    if program.grip.distance > length {
        return Err(bad("grip.distance", format!("at most the cable's length {length} m")));
    }
    for (i, step) in program.steps.iter().enumerate() {
        let situation = step.situation.parse::<ContactSituation>().map(|s| s.states().to_vec());
        let passed = step.passed.iter().map(|p| p.parse::<ContactState>());
        let named = [("situation", situation.unwrap_or_default())]
            .into_iter()
            .chain([("passed", passed.filter_map(Result::ok).collect())]);
        for (field, states) in named {
            if let Some(missing) = states.iter().find_map(|s| missing_feature(scene, s)) {
                return Err(bad(
                    &format!("steps[{i}].{field}"),
                    format!("features of scene {} ({missing})", scene.name()),
                ));
            }
        }
    }
    Ok(())
}

/// What a state names that the scene lacks, in words (None when the scene has it).
fn missing_feature(scene: &Scene, s: &ContactState) -> Option<String> {
    let (kind, name, found) = match s.env() {
        EnvPrimitive::Face(n) => ("face", n, scene.face_by_name(n).is_some()),
        EnvPrimitive::Edge(n) => ("edge", n, scene.edge_by_name(n).is_some()),
        EnvPrimitive::Vertex(n) => ("vertex", n, scene.vertex_by_name(n).is_some()),
        EnvPrimitive::Nothing | EnvPrimitive::Gripper => return None,
    };
    (!found).then(|| format!("it has no {kind} {name}, in `{s}`"))
}

/// Whether a motion along `d` (unit) presses the cable onto the feature of
/// state `s`: into a face by more than [`PRESS_ANGLE_DEG`]; into a convex
/// edge or vertex through all its faces (the solid is their intersection),
/// into a concave one through any (free space is). A feature the scene
/// lacks counts as pressed.
fn presses(scene: &Scene, s: &ContactState, d: &Vector3<f64>) -> bool {
    let into = |f: usize| d.dot(&scene.faces()[f].normal) < -PRESS_ANGLE_DEG.to_radians().sin();
    match s.env() {
        EnvPrimitive::Face(n) => scene.face_by_name(n).is_none_or(into),
        EnvPrimitive::Edge(n) => scene.edge_by_name(n).is_none_or(|e| {
            let e = &scene.edges()[e];
            if e.convex {
                e.faces.iter().all(|&f| into(f))
            } else {
                e.faces.iter().any(|&f| into(f))
            }
        }),
        EnvPrimitive::Vertex(n) => scene.vertex_by_name(n).is_none_or(|v| {
            let v = &scene.vertices()[v];
            if v.edges.iter().all(|&e| scene.edges()[e].convex) {
                v.faces.iter().all(|&f| into(f))
            } else {
                v.faces.iter().any(|&f| into(f))
            }
        }),
        EnvPrimitive::Nothing | EnvPrimitive::Gripper => false,
    }
}

/// The part of a manipulated part `part` the rest of a program relies on
/// after a `nop`: the manipulated end's state, and the body's contact
/// states the next move, along `next` (unit; None when no move follows),
/// presses on (`presses`). Contacts of the body the next move leaves or
/// slides along are incidental: the program neither made them nor needs them.
pub fn relied_on(
    scene: &Scene,
    part: &[ContactState],
    end: CableEnd,
    next: Option<&Vector3<f64>>,
) -> Vec<ContactState> {
    let end_state = match end {
        CableEnd::Start => part.first(),
        CableEnd::End => part.last(),
    };
    let body = part
        .iter()
        .filter(|s| s.cable() == crate::contact::CablePrimitive::Edge && s.touches_environment())
        .filter(|s| next.is_some_and(|d| presses(scene, s, d)));
    end_state.into_iter().chain(body).cloned().collect()
}

/// Reads a situation of a program (already validated) and keeps its
/// manipulated part, so that a whole situation and a part compare alike.
fn target_part(text: &str, end: CableEnd) -> Vec<ContactState> {
    text.parse::<ContactSituation>().map(|s| s.manipulated_part(end).to_vec()).unwrap_or_default()
}

fn ascii(states: &[ContactState]) -> String {
    states.iter().map(ToString::to_string).collect::<Vec<_>>().join(" & ")
}

/// States in the paper's notation, joined by ` ∧ `.
pub fn paper(states: &[ContactState]) -> String {
    states.iter().map(ToString::to_string).collect::<Vec<_>>().join(" ∧ ")
}

/// Whether `needle` occurs in `hay` in order (not necessarily adjacent).
fn is_subsequence(needle: &[ContactState], hay: &[ContactState]) -> bool {
    let mut it = hay.iter();
    needle.iter().all(|n| it.any(|h| h == n))
}

/// The step's own bookkeeping while it runs.
struct StepRun {
    passed: Vec<ContactState>,
    went_past: Vec<String>,
    distance: f64,
    path: f64,
    max_force: f64,
    status: Option<MoveStatus>,
    wrench: Option<Wrench>,
    counts: SimCounts,
    increment_iterations: Vec<usize>,
}

impl StepRun {
    fn new() -> Self {
        StepRun {
            passed: Vec::new(),
            went_past: Vec::new(),
            distance: 0.0,
            path: 0.0,
            max_force: 0.0,
            status: None,
            wrench: None,
            counts: SimCounts::default(),
            increment_iterations: Vec::new(),
        }
    }

    fn add(&mut self, o: &MoveOutcome, from: &Isometry3<f64>, to: &Isometry3<f64>) {
        for s in &o.passed {
            if self.passed.last() != Some(s) {
                self.passed.push(s.clone());
            }
        }
        self.distance += o.distance;
        self.path += (to.translation.vector - from.translation.vector).norm();
        let f = o.wrench_trace.iter().map(|w| w.wrench.force.norm()).fold(0.0, f64::max);
        self.max_force = self.max_force.max(f);
        self.status = Some(o.status);
        self.counts += o.counts;
        self.increment_iterations.extend(o.wrench_trace.iter().map(|w| w.newton_iterations));
        if let Some(w) = o.wrench_trace.last() {
            self.wrench = Some(w.wrench);
        }
    }
}

/// The failure of a guarded move that stopped for another reason than its
/// transition (or, for a transfer, its distance), `done` (m) into the step.
fn move_failure(o: &MoveOutcome, limit: f64, done: f64) -> (FailureCause, String) {
    match o.status {
        MoveStatus::WrenchLimit => {
            (FailureCause::WrenchLimit, format!("gripper force above {limit} N after {done:.4} m"))
        }
        MoveStatus::SimulationFailed if o.sim_status == StepStatus::GripperCollision => {
            (FailureCause::GripperCollision, format!("the gripper touches the environment after {done:.4} m"))
        }
        _ => (FailureCause::SimulationFailed, format!("simulator: {:?} after {done:.4} m", o.sim_status)),
    }
}

/// Runs one `move`; Some(failure) when it does not do what the step says.
fn run_move(
    pw: &mut PerturbedWorld,
    step: &ProgramStep,
    index: usize,
    file: &str,
    opts: &ExecOptions,
    run: &mut StepRun,
) -> Result<Option<(FailureCause, String)>, ExecError> {
    let step_err = |source| ExecError::Step { file: file.to_string(), step: index, source };
    let Some(primitive) = step.primitive() else { return Ok(None) };
    let end = pw.world.model.grip.end;
    if primitive.fixed_distance.is_some() {
        let from = pw.gripper_pose();
        let o = pw.guarded_move(&primitive, &opts.guard).map_err(step_err)?;
        run.add(&o, &from, &pw.gripper_pose());
        let done = matches!(o.status, MoveStatus::Transferred | MoveStatus::ForceReached)
            || (o.status == MoveStatus::WrenchLimit && !opts.abort_on_force_limit);
        return Ok((!done).then(|| move_failure(&o, opts.guard.force_limit, run.distance)));
    }
    if let Some(aim) = &step.aim {
        return run_aimed(pw, step, aim, file, index, opts, run);
    }
    let target = target_part(&step.situation, end);
    let required: Vec<ContactState> = if step.passed.is_empty() {
        target.iter().filter(|s| s.stability() != Stability::Stable).cloned().collect()
    } else {
        step.passed.iter().filter_map(|s| s.parse().ok()).collect()
    };
    let final_target = target.iter().all(|s| s.stability() == Stability::Stable).then_some(&target);
    // The direction is fixed when the move starts (a slope along a face is
    // the face met there); a move resumed past another situation keeps it.
    let direction = motion_direction(&pw.world, &primitive).map_err(step_err)?;
    loop {
        let rest = primitive.max_distance - run.distance;
        if rest <= 1e-9 {
            break;
        }
        let chunk = MotionPrimitive {
            direction,
            slope: Slope::None,
            orientation: primitive.orientation,
            turn_distance: primitive.turn_distance.map(|t| (t - run.distance).max(0.0)),
            min_distance: (primitive.min_distance - run.distance).max(0.0),
            max_distance: rest,
            fixed_distance: None,
            force_target: None,
        };
        let from = pw.gripper_pose();
        let o = pw.guarded_move(&chunk, &opts.guard).map_err(step_err)?;
        run.add(&o, &from, &pw.gripper_pose());
        let part = o.situation.manipulated_part(end);
        // Body crossings of edges neither guide the end nor hold the body
        // (`contact::guiding`): a move has reached its target when the
        // guiding states are the target's.
        let reached = is_subsequence(&required, &run.passed)
            && final_target.is_none_or(|t| same_contact(part, t) || guiding(part) == guiding(t));
        match o.status {
            MoveStatus::WrenchLimit if reached && !opts.abort_on_force_limit => return Ok(None),
            MoveStatus::SituationChanged | MoveStatus::Transferred | MoveStatus::ForceReached => {
                if reached {
                    return Ok(None);
                }
                run.went_past.push(ascii(part));
                if o.distance <= 0.0 {
                    break;
                }
            }
            MoveStatus::MaxDistance => break,
            _ => return Ok(Some(move_failure(&o, opts.guard.force_limit, run.distance))),
        }
    }
    let part = paper(observe(pw, &opts.guard).manipulated_part(end));
    Ok(Some((
        FailureCause::TransitionNotObserved,
        format!(
            "expected {} within {} m{}, at the end {part}",
            paper(&target),
            primitive.max_distance,
            if required.is_empty() { String::new() } else { format!(" passing {}", paper(&required)) }
        ),
    )))
}

/// Runs a move that came from a net as the net ran it
/// ([`super::motion::run_motion`]): it has done its step when the guiding
/// states of the situation where it ended are its target's.
fn run_aimed(
    pw: &mut PerturbedWorld,
    step: &ProgramStep,
    aim: &str,
    file: &str,
    index: usize,
    opts: &ExecOptions,
    run: &mut StepRun,
) -> Result<Option<(FailureCause, String)>, ExecError> {
    let end = pw.world.model.grip.end;
    let target = target_part(&step.situation, end);
    let result = super::motion::run_motion(
        pw,
        step,
        step.press.as_deref(),
        Some(aim),
        &opts.guard,
        &mut |o, from, to| {
            run.add(o, from, to);
        },
    )
    .map_err(|source| ExecError::Step { file: file.to_string(), step: index, source })?;
    let done = run.distance;
    let arrival = match result {
        MotionResult::Arrived(a) => a,
        MotionResult::Lost(risk) => {
            let (cause, what) = match risk {
                Risk::ForceLimit => {
                    (FailureCause::WrenchLimit, format!("gripper force above {} N", opts.guard.force_limit))
                }
                Risk::GripperCollision => {
                    (FailureCause::GripperCollision, "the gripper touches the environment".to_string())
                }
                Risk::SimulationFailed => {
                    (FailureCause::SimulationFailed, "the simulator found no equilibrium".into())
                }
                Risk::CableLost => {
                    (FailureCause::TransitionNotObserved, "the cable end left every contact".into())
                }
            };
            return Ok(Some((cause, format!("{what} after {done:.4} m"))));
        }
    };
    let part = arrival.situation.manipulated_part(end);
    // The net's path may go on from an outcome other than the aim: the
    // step is judged by the situation it expects, as the path was.
    if guiding(part) == guiding(&target) {
        return Ok(None);
    }
    Ok(Some((
        FailureCause::TransitionNotObserved,
        format!(
            "expected {} on the way to {aim} within {} m, at the end {}",
            paper(&target),
            step.max_distance_m,
            paper(part)
        ),
    )))
}

/// The contact situation as the robot's observer sees it: classified with
/// the guard's stability parameters (the nominal cable's, set by
/// [`run_program`]), else with the simulated cable's.
fn observe(pw: &PerturbedWorld, guard: &GuardSettings) -> ContactSituation {
    let w = &pw.world;
    let params =
        guard.stability.unwrap_or_else(|| StabilityParams::nominal(&w.model.dlo, w.model.grip.distance));
    classify_with(&w.env, &w.model, &w.state, &Tolerances::default(), &params)
}

/// A `nop`'s check of the situation `found` (manipulated part) against its
/// target `step.situation`, the next step being `next`; Some(message) when
/// it fails.
fn check_nop(
    pw: &PerturbedWorld,
    step: &ProgramStep,
    next: Option<&ProgramStep>,
    found: &[ContactState],
    check: NopCheck,
) -> Result<Option<String>, crate::skills::SkillError> {
    let target = target_part(&step.situation, pw.world.model.grip.end);
    compare_parts(pw, &target, found, next, check)
}

/// Whether the manipulated part `found` is the `target` as far as `check`
/// looks, the program's next step being `next`: Some(message) when it is
/// not. With [`NopCheck::ReliedOn`] only what the next move relies on is
/// compared ([`relied_on`]); [`NopCheck::Off`] compares nothing.
pub(crate) fn compare_parts(
    pw: &PerturbedWorld,
    target: &[ContactState],
    found: &[ContactState],
    next: Option<&ProgramStep>,
    check: NopCheck,
) -> Result<Option<String>, crate::skills::SkillError> {
    let end = pw.world.model.grip.end;
    let expected = |what: String| format!("expected {}, found {what}", paper(target));
    match check {
        NopCheck::Off => Ok(None),
        NopCheck::Strict => Ok((!same_contact(found, target)).then(|| expected(paper(found)))),
        NopCheck::ReliedOn => {
            let direction = match next.and_then(ProgramStep::primitive) {
                Some(p) => Some(motion_direction(&pw.world, &p)?),
                None => None,
            };
            let scene = &pw.world.env;
            let want = relied_on(scene, target, end, direction.as_ref());
            let have = relied_on(scene, found, end, direction.as_ref());
            Ok((want != have).then(|| {
                expected(format!("{} (relied on: {}, found {})", paper(found), paper(&want), paper(&have)))
            }))
        }
    }
}

/// Runs step `index` of `program` (read from `file`) in `pw`, from where
/// the previous steps left it: what it did, and why it failed if it did.
pub fn run_step(
    pw: &mut PerturbedWorld,
    program: &Program,
    index: usize,
    file: &str,
    opts: &ExecOptions,
) -> Result<(StepRecord, Option<Failure>), ExecError> {
    let end = pw.world.model.grip.end;
    let step = &program.steps[index];
    let part_now = |pw: &PerturbedWorld| observe(pw, &opts.guard).manipulated_part(end).to_vec();
    let before_pose = pw.gripper_pose();
    let before = part_now(pw);
    let mut run = StepRun::new();
    let failed = match step.command {
        Command::Move => run_move(pw, step, index, file, opts, &mut run)?,
        Command::Nop => check_nop(pw, step, program.steps.get(index + 1), &before, opts.nops)
            .map_err(|source| ExecError::Step { file: file.to_string(), step: index + 1, source })?
            .map(|m| (FailureCause::UnexpectedSituation, m)),
        Command::Open => None,
    };
    let after_pose = pw.gripper_pose();
    let after = part_now(pw);
    let observed_transition = (step.command == Command::Move).then(|| {
        let sit = |s: &[ContactState]| ContactSituation::new(s.to_vec()).ok();
        match (sit(&before), sit(&after)) {
            (Some(a), Some(b)) => Some(TransitionClass::between(&a, &b, &run.passed)),
            _ => None,
        }
    });
    let angle = (before_pose.rotation.inverse() * after_pose.rotation).angle().to_degrees();
    let record = StepRecord {
        index,
        command: step.command,
        transition: step.transition,
        observed_transition: observed_transition.flatten(),
        expected_situation: step.situation.clone(),
        observed_situation: ascii(&after),
        passed: run.passed.iter().map(ToString::to_string).collect(),
        went_past: run.went_past.clone(),
        distance_m: run.distance,
        path_m: run.path,
        max_force_n: run.max_force,
        robot_time_s: (run.path / ROBOT_SPEED).max(angle / ROBOT_TURN_RATE_DEG),
        move_status: run.status,
        status: failed.as_ref().map_or("ok", |(c, _)| c.as_str()).to_string(),
        wrench_after: run.wrench,
        counts: run.counts,
        increment_iterations: run.increment_iterations.clone(),
    };
    Ok((record, failed.map(|(cause, message)| Failure { step: Some(index), cause, message })))
}

/// Brings the cable to equilibrium at the program's start pose: the
/// gripper wrench there, or the failure when it cannot.
pub fn start_program(
    pw: &mut PerturbedWorld,
    program: &Program,
) -> Result<Result<Wrench, Failure>, ExecError> {
    let start = program.start.to_isometry();
    let report = pw.move_gripper(&start).map_err(|e| ExecError::Perturb(e.into()))?;
    if report.status == StepStatus::Converged {
        return Ok(Ok(report.wrench));
    }
    Ok(Err(Failure {
        step: None,
        cause: FailureCause::StartFailed,
        message: format!("settling at the start pose: {:?}", report.status),
    }))
}

/// Runs `program` open loop in `pw` (see the module documentation). The
/// world's cable is at the program's start pose, not yet settled.
/// `file` names the program in errors.
pub fn execute(
    pw: &mut PerturbedWorld,
    program: &Program,
    file: &str,
    opts: &ExecOptions,
) -> Result<(Vec<StepRecord>, Option<Failure>), ExecError> {
    execute_recorded(pw, program, file, opts, &mut |_, _| {})
}

/// [`execute`], calling `on_step` with the world and the record after
/// every step run (a trace's recording hook).
pub fn execute_recorded(
    pw: &mut PerturbedWorld,
    program: &Program,
    file: &str,
    opts: &ExecOptions,
    on_step: &mut dyn FnMut(&PerturbedWorld, &StepRecord),
) -> Result<(Vec<StepRecord>, Option<Failure>), ExecError> {
    if let Err(failure) = start_program(pw, program)? {
        return Ok((Vec::new(), Some(failure)));
    }
    let mut records = Vec::with_capacity(program.steps.len());
    for index in 0..program.steps.len() {
        let (record, failure) = run_step(pw, program, index, file, opts)?;
        on_step(pw, &record);
        records.push(record);
        if failure.is_some() {
            return Ok((records, failure));
        }
        if program.steps[index].command == Command::Open {
            break;
        }
    }
    Ok((records, None))
}

/// Runs `program` (read from `file`) open loop in the world of (`level`,
/// `seed`) built from `source`, and reports. The program must fit the scene
/// ([`check_program`]).
pub fn run_program(
    source: &SceneSource,
    program: &Program,
    file: &str,
    level: f64,
    seed: u64,
    opts: &ExecOptions,
) -> Result<ExecReport, ExecError> {
    run_program_recorded(source, program, file, level, seed, opts, &mut |_, _| {})
}

/// [`run_program`], calling `on_step` after every step ([`execute_recorded`]).
pub fn run_program_recorded(
    source: &SceneSource,
    program: &Program,
    file: &str,
    level: f64,
    seed: u64,
    opts: &ExecOptions,
    on_step: &mut dyn FnMut(&PerturbedWorld, &StepRecord),
) -> Result<ExecReport, ExecError> {
    let clock = Instant::now();
    check_program(source.nominal(), program, file, None)?;
    let start = program.start.to_isometry();
    let mut pw = source.perturbed_world(program.grip, &start, level, seed)?;
    // The observer knows the nominal cable only.
    let mut opts = *opts;
    opts.guard
        .stability
        .get_or_insert(StabilityParams::nominal(source.nominal().cable(), program.grip.distance));
    let opts = &opts;
    let (steps, stopped_by) = execute_recorded(&mut pw, program, file, opts, on_step)?;
    let situation = observe(&pw, &opts.guard);
    // check_program made sure the task exists.
    let success = pw.goal_holds(&program.task).unwrap_or(false);
    let goal_end = pw.world.env.task(&program.task).map_or(pw.world.model.grip.end, |t| t.goal.end());
    let (tip, _) = pw.end_point(goal_end);
    let failure = match (&stopped_by, success) {
        (_, true) => None,
        (Some(f), false) => Some(f.clone()),
        (None, false) => Some(Failure {
            step: None,
            cause: FailureCause::GoalNotReached,
            message: format!(
                "every step ran; the goal does not hold with the end at {:.4?} m",
                tip.coords.as_slice()
            ),
        }),
    };
    Ok(ExecReport {
        scene: source.nominal().name().to_string(),
        task: program.task.clone(),
        level,
        seed,
        perturbation: pw.perturbation.clone(),
        success,
        final_situation: situation.to_ascii(),
        final_part: ascii(situation.manipulated_part(pw.world.model.grip.end)),
        end_position_m: tip.coords.into(),
        motion_length_m: steps.iter().map(|s| s.path_m).sum(),
        robot_time_s: steps.iter().map(|s| s.robot_time_s).sum(),
        counts: steps.iter().map(|s| s.counts).sum(),
        steps,
        failure,
        stopped_by,
        wall_seconds: clock.elapsed().as_secs_f64(),
    })
}
