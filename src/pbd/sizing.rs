//! Teaching, stage 5: the transfers after established contacts sized (the
//! paper's §6 and its footnote: "the exact amount is computed from
//! simulated force values").
//!
//! Input: the [`Steps`] of stage 4, the nominal world and the program's
//! header. Output: [`SizedProgram`], the program with every press
//! transfer's length set, and how each was sized.
//!
//! The program is run in the nominal world from its start, step by step
//! as `dlonet exec` runs it ([`crate::exec::run_step`]); where a press
//! transfer comes, its length is found from the state the steps before it
//! leave: the press depth at which the cable, a cantilever of bending
//! stiffness EI and free length l (the grip distance), pushes its end with
//! [`TransferSettings::target_force`], `d = F l^3 / (3 EI)`
//! ([`press_depth`]), rounded up to the millimetre and capped by
//! [`TransferSettings::max_transfer`]; then probed in the simulation in
//! [`TransferSettings::probe_step`] steps; where the contact situation
//! would change or the simulator cannot go on (the gripper meets the
//! environment) before, the press goes half the way there (rounded down to
//! the millimetre, at least 1 mm), so that a robot off by as much as the
//! press itself neither loses the contact nor makes the change (pressing
//! to just short of it leaves the cable on the verge: paper_block's end
//! pressed into the corner E34 with the body on F4 pops out onto F3 on the
//! next move down when pressed 6 mm, where the change comes at 6.5 mm).
//!
//! The depth is not searched on the simulated force itself: at a wall the
//! end arrives already loaded by the drag along the floor, and pressing on
//! lowers its contact force (paper_block's E14: 2.3 N at 1 mm, 1.9 N at 10
//! mm), so a force threshold would leave a 1 mm press that lets the end
//! slip off the edge in the next move.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::program::{Command, PoseRecord, Program, PROGRAM_FORMAT};
use super::steps::{words_axis, Steps};
use super::trace::manipulated_part;
use crate::contact::{same_contact, ContactSituation};
use crate::dlo::Grip;
use crate::exec::{run_step, start_program, ExecError, ExecOptions, PerturbedWorld};
use crate::scene::Scene;
use crate::sim::{RodState, SimError, StepStatus, World};
use crate::skills::SimCounts;

/// How the transfers after established contacts are sized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferSettings {
    /// The contact force a transfer after an established contact builds up
    /// at the manipulated end by the cantilever formula ([`press_depth`]),
    /// N. 0.5 N is about three times the weight of paper_block's cable
    /// (0.157 N), so that the end's contact, not the cable's weight, rules
    /// when the next move drifts a little off the face; for that cable (EI
    /// 0.004 N m^2) held 6 cm from its end (task A) it is a 9 mm press, near
    /// the paper's 1 cm; held 12 cm away (task B) it would be 72 mm, and
    /// `max_transfer` caps it.
    pub target_force: f64,
    /// The longest transfer added after a contact, m (the cable and the
    /// robot are at risk beyond).
    pub max_transfer: f64,
    /// Probe step when sizing a transfer, m.
    pub probe_step: f64,
}

impl Default for TransferSettings {
    fn default() -> Self {
        TransferSettings { target_force: 0.5, max_transfer: 0.01, probe_step: 0.5e-3 }
    }
}

/// What set a transfer's length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransferLimit {
    /// The target contact force was reached.
    Force,
    /// Pressing further would change the contact situation.
    Situation,
    /// The simulator cannot go further (the gripper meets the environment).
    Simulation,
    /// The longest transfer allowed.
    Length,
    /// The program failed before it: the formula's length, unprobed.
    Unreached,
}

impl TransferLimit {
    /// The limit in words.
    pub fn as_str(self) -> &'static str {
        match self {
            TransferLimit::Force => "force",
            TransferLimit::Situation => "situation",
            TransferLimit::Simulation => "simulation",
            TransferLimit::Length => "length",
            TransferLimit::Unreached => "unreached",
        }
    }
}

/// A transfer added after an established contact, as sized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferSizing {
    /// The program step it is.
    pub step: usize,
    /// Its length, m.
    pub distance: f64,
    /// The simulated contact force at the manipulated end at that length, N.
    pub force: f64,
    /// What limited it.
    pub limit: TransferLimit,
}

/// What stage 5 gives.
#[derive(Clone, Debug, PartialEq)]
pub struct SizedProgram {
    /// The program, every transfer sized (wrenches not yet recorded).
    pub program: Program,
    /// Per step, the stable situation it should end in (from stage 4).
    pub expect: Vec<Option<ContactSituation>>,
    /// The press transfers, as sized.
    pub transfers: Vec<TransferSizing>,
    /// The simulator's work of the sizing run and its probes.
    pub counts: SimCounts,
}

/// Why stage 5 or 6 cannot run the program (a bug if it happens: the
/// generated steps are valid moves).
#[derive(Debug, thiserror::Error)]
#[error("running the taught program in the nominal world: {0}")]
pub struct RunError(#[from] pub ExecError);

/// The contact force the manipulated end's segment exerts along `dir`
/// (unit): the normal forces of its contacts whose surfaces face against
/// `dir`, projected on it, N.
pub fn end_force_along(world: &World<Scene>, dir: &Vector3<f64>) -> f64 {
    let n = world.model.segments();
    let seg = if world.model.end_node(world.model.grip.end) == 0 { 0 } else { n - 1 };
    world
        .state
        .contacts
        .iter()
        .filter(|c| c.segment == seg)
        .map(|c| c.normal_force * (-c.normal.dot(dir)).max(0.0))
        .sum()
}

/// The press depth (m) at which a cantilever of bending stiffness
/// `bending_stiffness` (N m^2) and free length `free_length` (m) pushes its
/// end with `force` (N): `d = force l^3 / (3 EI)`, the tip deflection under
/// a tip load.
pub fn press_depth(force: f64, bending_stiffness: f64, free_length: f64) -> f64 {
    force * free_length.powi(3) / (3.0 * bending_stiffness)
}

fn mm_floor(x: f64) -> f64 {
    (x * 1e3 + 1e-9).floor().max(0.0) / 1e3
}
fn mm_ceil(x: f64) -> f64 {
    (x * 1e3 - 1e-9).ceil() / 1e3
}

/// The press wanted by the formula, capped: (length, limit if nothing else stops it).
fn wanted(world: &World<Scene>, s: &TransferSettings) -> (f64, TransferLimit) {
    let ei = world.model.dlo.bending_stiffness;
    let wanted = mm_ceil(press_depth(s.target_force, ei, world.model.grip.distance));
    if wanted > s.max_transfer {
        (mm_floor(s.max_transfer), TransferLimit::Length)
    } else {
        (wanted, TransferLimit::Force)
    }
}

/// Sizes the transfer along `dir` (unit) from the current state (see the
/// module docs): its length (m), the simulated contact force along `dir`
/// at the end there (N, [`end_force_along`]) and what set the length. The
/// world is left as found.
pub fn size_transfer(
    world: &mut World<Scene>,
    dir: &Vector3<f64>,
    s: &TransferSettings,
    counts: &mut SimCounts,
) -> Result<(f64, f64, TransferLimit), SimError> {
    let saved = world.state.clone();
    let start = manipulated_part(world);
    let p0 = world.state.pose;
    let (goal, mut limit) = wanted(world, s);
    let mut probed: Vec<(f64, f64)> = vec![(0.0, end_force_along(world, dir))];
    let mut d = 0.0;
    while d < goal - 1e-12 {
        d = (d + s.probe_step).min(goal);
        let target = Isometry3::from_parts(Translation3::from(p0.translation.vector + dir * d), p0.rotation);
        let report = world.move_to(&target)?;
        counts.add_report(&report);
        if report.status != StepStatus::Converged {
            limit = TransferLimit::Simulation;
            break;
        }
        if !same_contact(manipulated_part(world).states(), start.states()) {
            limit = TransferLimit::Situation;
            break;
        }
        probed.push((d, end_force_along(world, dir)));
    }
    world.state = saved;
    let last = probed.last().map_or(0.0, |p| p.0);
    // Short of a change, half way: a robot off by as much as the press
    // itself neither loses the contact nor makes the change.
    let distance = if last >= goal - 1e-12 { goal } else { mm_floor((last + s.probe_step) / 2.0) };
    let force = probed.iter().rev().find(|p| p.0 <= distance + 1e-12).map_or(0.0, |p| p.1);
    Ok((distance.max(1e-3), force, limit))
}

/// The program's header: scene and task, the demonstration's first pose, the grip.
pub struct Header<'a> {
    /// The scene's name.
    pub scene: &'a str,
    /// The task's name.
    pub task: &'a str,
    /// Where the gripper starts.
    pub start: Isometry3<f64>,
    /// How it holds the cable.
    pub grip: Grip,
}

/// Stage 5: sizes the press transfers of `steps` in the nominal world `pw`
/// (see the module docs); `file` names the demonstration in messages.
pub fn size_transfers(
    pw: &mut PerturbedWorld,
    header: &Header,
    steps: Steps,
    s: &TransferSettings,
    opts: &ExecOptions,
    file: &str,
) -> Result<SizedProgram, RunError> {
    let (formula, _) = wanted(&pw.world, s);
    let mut program = Program {
        format: PROGRAM_FORMAT,
        scene: header.scene.to_string(),
        task: header.task.to_string(),
        start: PoseRecord::from_isometry(&header.start),
        grip: header.grip,
        steps: Vec::with_capacity(steps.drafts.len()),
    };
    let mut expect = Vec::with_capacity(steps.drafts.len());
    let mut presses = Vec::new();
    for (i, d) in steps.drafts.into_iter().enumerate() {
        if d.press {
            presses.push(i);
        }
        program.steps.push(d.step);
        expect.push(d.expect);
    }
    let set = |program: &mut Program, i: usize, length: f64| {
        let step = &mut program.steps[i];
        step.fixed_distance_m = Some(length);
        step.min_distance_m = length;
        step.max_distance_m = length;
        step.direction_words =
            format!("{}, fixed distance {:.0} mm", words_axis(&Vector3::from(step.direction)), length * 1e3);
    };
    for &i in &presses {
        set(&mut program, i, formula);
    }
    let mut counts = SimCounts::default();
    let mut transfers = Vec::new();
    pw.world.state =
        RodState::new_straight(&pw.world.model, &header.start).map_err(|e| ExecError::Perturb(e.into()))?;
    let mut running = start_program(pw, &program)?.is_ok();
    for i in 0..program.steps.len() {
        if presses.contains(&i) {
            let sizing = if running {
                let dir = Vector3::from(program.steps[i].direction);
                let (distance, force, limit) = size_transfer(&mut pw.world, &dir, s, &mut counts)
                    .map_err(|e| ExecError::Perturb(e.into()))?;
                TransferSizing { step: i, distance, force, limit }
            } else {
                TransferSizing { step: i, distance: formula, force: 0.0, limit: TransferLimit::Unreached }
            };
            set(&mut program, i, sizing.distance);
            transfers.push(sizing);
        }
        if running && program.steps[i].command != Command::Open {
            let (record, failure) = run_step(pw, &program, i, file, opts)?;
            counts += record.counts;
            running = failure.is_none();
        }
    }
    Ok(SizedProgram { program, expect, transfers, counts })
}
