//! Program generation (the paper's §5-6): from the segmented demonstration
//! to the steps of Fig. 7.
//!
//! Each transition between two stable situations becomes a guarded `move`
//! along the direction of the piece of motion that made it; when it passed
//! transient or in-stable states, the move's target is the first of those
//! (the paper: "the robot motion that initiates the complete transient
//! transitions has the intermediate in-stable contact situation as its
//! target") and a `nop` follows with the stable situation it ends in. A
//! piece of motion in contact that changes nothing becomes a transfer of the
//! demonstrated length. After every established contact the generator adds
//! a transfer that presses on far enough for the contact force at the
//! manipulated end to reach [`TeachSettings::target_force`] (see
//! [`size_transfer`]).
//! The motion the demonstrator made after a transition, before turning, is
//! not kept: a guarded move stops at its transition.
//!
//! Motion parameters:
//! - the direction is the piece's chord, taken along a coordinate axis when
//!   within [`AXIS_SNAP_DEG`] of one; a piece that runs within
//!   [`SLOPE_FACE_DEG`] of the plane of a tilted face the end lies on
//!   follows that face ([`Slope::FollowFace`]), one that rises or falls more
//!   than [`SLOPE_FACE_DEG`] otherwise gets [`Slope::Degrees`];
//! - the minimal and maximal distances come from the demonstrated distance
//!   D to the transition (gripper travel along the direction):
//!   `min = D - (10 mm + D / 4)`, at least 0, and `max = D + 15 mm + D / 2`,
//!   rounded outward to the millimetre. The margins take the positioning
//!   uncertainty of DESIGN §6 (3 mm, 2 degrees at level 1) at about three
//!   standard deviations, and the relative part the cable's own variation
//!   (stiffness, rest curvature) on longer approaches;
//! - the orientation is kept unless the piece turns the gripper by more
//!   than [`TURN_DEG`]; the words give the angles of the cable tangent at
//!   the grip to the faces the manipulated end touches in the program.
//!
//! Free-space pieces before a contact is established (an approach with a
//! hesitation, the motion around a filtered touch) fold into the guarded
//! move that establishes it when they stay within [`FREE_LATERAL`] of its
//! line; otherwise they are kept as transfers.
//!
//! The program is then replayed in the nominal world (the paper's §5
//! verification): the transfers are sized there, the expected wrenches
//! before and after each step are recorded, and every step's outcome is
//! checked against its target situation.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::demo::Demonstration;
use super::program::{Command, PoseRecord, Program, ProgramStep, PROGRAM_FORMAT};
use super::segment::{self, manipulated_part, Run, SegmentSettings, Trace, TraceError};
use crate::contact::{
    same_contact, ContactSituation, ContactState, EnvPrimitive, Stability, TransitionClass,
};
use crate::dlo::CableEnd;
use crate::scene::{Scene, Task};
use crate::sim::{RodModel, SimError, StepStatus, World, Wrench};
use crate::skills::{guarded_move, GuardSettings, MoveStatus, SkillError, Slope};

/// A piece within this angle of a face's plane follows the face; a rise or
/// fall steeper than this is a slope, degrees.
pub const SLOPE_FACE_DEG: f64 = 5.0;
/// A piece that turns the gripper by more than this sets a new orientation, degrees.
pub const TURN_DEG: f64 = 3.0;
/// A direction within this angle of a coordinate axis is taken along the
/// axis: the rest is the hand's tremor, degrees.
pub const AXIS_SNAP_DEG: f64 = 3.0;
/// Free-space pieces fold into the next establishing move when they stay
/// this close to its line, m.
pub const FREE_LATERAL: f64 = 5e-3;

/// Settings of program generation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TeachSettings {
    /// The segmentation's thresholds.
    pub segment: SegmentSettings,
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
    /// The guarded moves of the replay.
    pub guard: GuardSettings,
}

impl TeachSettings {
    /// The defaults for a cable gripped `grip_distance` (m) from its end.
    pub fn new(grip_distance: f64) -> Self {
        TeachSettings {
            segment: SegmentSettings::new(grip_distance),
            target_force: 0.5,
            max_transfer: 0.01,
            probe_step: 0.5e-3,
            guard: GuardSettings::default(),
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
    /// A generated move is invalid (a bug if it happens).
    #[error("replaying step {step}: {source}")]
    Replay {
        /// The step's index.
        step: usize,
        /// The cause.
        source: SkillError,
    },
}

impl TeachError {
    /// Whether the input (scene, task, demonstration) is at fault rather than the solver.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, TeachError::Trace(TraceError::Solver { .. }) | TeachError::Replay { .. })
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
}

/// What teaching produced: the program and how it came about.
#[derive(Clone, Debug)]
pub struct Taught {
    /// The program.
    pub program: Program,
    /// The demonstration's situation runs after filtering.
    pub runs: Vec<Run>,
    /// Stable situations dropped as mistakes: (first line, last line, situation).
    pub mistakes: Vec<(usize, usize, String)>,
    /// The transfers added after established contacts.
    pub transfers: Vec<TransferSizing>,
    /// Steps whose replay in the nominal world did not end as expected.
    pub replay_problems: Vec<String>,
    /// Whether the task's goal holds after the replay.
    pub goal_reached: bool,
}

/// A step before the replay has sized and checked it.
struct Draft {
    step: ProgramStep,
    /// A transfer to size in the replay.
    sized: bool,
    /// The stable situation the step must end in.
    expect: Option<ContactSituation>,
}

/// The unit direction of a chord, on a coordinate axis when within [`AXIS_SNAP_DEG`] of one.
fn direction_of(c: &Vector3<f64>) -> Vector3<f64> {
    if c.norm() <= 1e-9 {
        return Vector3::z();
    }
    let d = c.normalize();
    let k = d.iamax();
    if d[k].abs() >= AXIS_SNAP_DEG.to_radians().cos() {
        let mut axis = Vector3::zeros();
        axis[k] = d[k].signum();
        axis
    } else {
        d
    }
}

fn words_axis(v: &Vector3<f64>) -> String {
    let names = ["X", "Y", "Z"];
    let mut parts: Vec<(f64, String)> = (0..3)
        .filter(|&k| v[k].abs() >= 0.2)
        .map(|k| (v[k].abs(), format!("{} {}", if v[k] > 0.0 { "positive" } else { "negative" }, names[k])))
        .collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    parts.into_iter().map(|p| p.1).collect::<Vec<_>>().join(", ")
}

/// The direction in words, as Fig. 7 writes it.
fn direction_words(d: &Vector3<f64>, slope: &Slope, face: Option<&str>) -> String {
    let h = Vector3::new(d.x, d.y, 0.0);
    match slope {
        Slope::None => words_axis(d),
        Slope::Degrees(a) if h.norm() > 0.0 => {
            let vertical = if *a > 0.0 { "positive Z" } else { "negative Z" };
            format!("{} / {vertical}, with {:.0}° slope", words_axis(&h.normalize()), a.abs())
        }
        Slope::Degrees(_) => words_axis(d),
        Slope::FollowFace => {
            let a = d.z.clamp(-1.0, 1.0).asin().to_degrees();
            let vertical = if a > 0.0 { "positive Z" } else { "negative Z" };
            format!(
                "{} / {vertical}, with {:.0}° slope (following {})",
                words_axis(&h.normalize()),
                a.abs(),
                face.unwrap_or("the face")
            )
        }
    }
}

/// The face the manipulated end lies on in `part`, if any.
fn end_face(part: &ContactSituation, end: CableEnd) -> Option<&str> {
    let s = part.end_state(end)?;
    match s.env() {
        EnvPrimitive::Face(n) => Some(n.as_str()),
        _ => None,
    }
}

fn mm_floor(x: f64) -> f64 {
    (x * 1e3 + 1e-9).floor().max(0.0) / 1e3
}
fn mm_ceil(x: f64) -> f64 {
    (x * 1e3 - 1e-9).ceil() / 1e3
}
fn mm_round(x: f64) -> f64 {
    (x * 1e3).round() / 1e3
}

fn nop(situation: &ContactSituation, transition: Option<TransitionClass>) -> ProgramStep {
    ProgramStep {
        command: Command::Nop,
        transition,
        situation: situation.to_string(),
        direction: [0.0; 3],
        direction_words: "-".into(),
        slope: Slope::None,
        orientation: None,
        orientation_words: "-".into(),
        min_distance_m: 0.0,
        max_distance_m: 0.0,
        fixed_distance_m: None,
        passed: Vec::new(),
        wrench_before: None,
        wrench_after: None,
    }
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.quaternion();
    [c.w, c.i, c.j, c.k]
}

/// The slope of a piece along `d` starting in situation `part`.
fn slope_of(scene: &Scene, d: &Vector3<f64>, part: &ContactSituation, end: CableEnd) -> Slope {
    let sin = SLOPE_FACE_DEG.to_radians().sin();
    let elevation = d.z.clamp(-1.0, 1.0).asin();
    if elevation.abs() < SLOPE_FACE_DEG.to_radians() || Vector3::new(d.x, d.y, 0.0).norm() < sin {
        return Slope::None;
    }
    let follows = end_face(part, end)
        .and_then(|f| scene.face_by_name(f))
        .map(|f| scene.faces()[f].normal)
        .is_some_and(|n| n.z < SLOPE_FACE_DEG.to_radians().cos() && n.dot(d).abs() < sin);
    if follows {
        Slope::FollowFace
    } else {
        Slope::Degrees(elevation.to_degrees())
    }
}

/// Angles of the cable tangent at the grip to `faces`, in words.
fn orientation_words(scene: &Scene, q: &UnitQuaternion<f64>, faces: &[usize]) -> String {
    let t = q * Vector3::x();
    let angles: Vec<String> = faces
        .iter()
        .map(|&f| {
            let face = &scene.faces()[f];
            format!("{:.0}° to {}", t.dot(&face.normal).abs().clamp(0.0, 1.0).asin().to_degrees(), face.name)
        })
        .collect();
    if angles.is_empty() {
        "as demonstrated".into()
    } else {
        format!("tangent {}", angles.join(", "))
    }
}

/// The faces the manipulated end touches in stable states of `runs`, one
/// per plane direction, in order of first contact.
fn end_faces(scene: &Scene, runs: &[Run], end: CableEnd) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for r in runs.iter().filter(|r| r.stable()) {
        let Some(s) = r.part.end_state(end) else { continue };
        let names = match s.env() {
            EnvPrimitive::Face(n) | EnvPrimitive::Edge(n) | EnvPrimitive::Vertex(n) => {
                crate::contact::face_numbers(n).unwrap_or_default()
            }
            _ => continue,
        };
        for k in names {
            let Some(f) = scene.face_by_name(&format!("F{k}")) else { continue };
            let n = scene.faces()[f].normal;
            if !out.iter().any(|&g| scene.faces()[g].normal.cross(&n).norm() < 1e-6) {
                out.push(f);
            }
        }
    }
    out
}

/// A transition between two stable runs, through transient or in-stable runs.
struct Unit {
    from: ContactSituation,
    to: ContactSituation,
    /// The first T/I situation on the way, if any.
    via: Option<ContactSituation>,
    passed: Vec<ContactState>,
    /// The first sample after `from`.
    leave: usize,
    /// The first sample of `to`.
    stop: usize,
}

fn units(runs: &[Run]) -> Vec<Unit> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < runs.len() {
        if !runs[k].stable() {
            k += 1;
            continue;
        }
        let mut j = k + 1;
        let mut passed: Vec<ContactState> = Vec::new();
        while j < runs.len() && !runs[j].stable() {
            for s in runs[j].part.states().iter().filter(|s| s.stability() != Stability::Stable) {
                if passed.last() != Some(s) {
                    passed.push(s.clone());
                }
            }
            j += 1;
        }
        if j < runs.len() {
            out.push(Unit {
                from: runs[k].part.clone(),
                to: runs[j].part.clone(),
                via: (j > k + 1).then(|| runs[k + 1].part.clone()),
                passed,
                leave: runs[k].last + 1,
                stop: runs[j].first,
            });
        }
        k = j;
    }
    out
}

/// Makes the program of `task` in `world` (whose scene and cable it is)
/// from `demo`.
pub fn teach(
    world: &mut World<Scene>,
    task: &Task,
    demo: &Demonstration,
    settings: &TeachSettings,
) -> Result<Taught, TeachError> {
    let end = world.model.grip.end;
    let trace = segment::simulate(world, demo)?;
    let runs = segment::runs(&trace, &settings.segment);
    let mistakes = mistakes_dropped(&trace, &runs);
    let cuts = segment::pieces(&trace, &settings.segment);
    let drafts = draft_steps(&world.env, &trace, &runs, &cuts, end);
    let faces = end_faces(&world.env, &runs, end);
    let mut taught = Taught {
        program: Program {
            format: PROGRAM_FORMAT,
            scene: world.env.name().to_string(),
            task: task.name.clone(),
            start: PoseRecord::from_isometry(&trace.records[0].pose),
            grip: world.model.grip,
            steps: Vec::new(),
        },
        runs,
        mistakes,
        transfers: Vec::new(),
        replay_problems: Vec::new(),
        goal_reached: false,
    };
    replay(world, &trace, drafts, &faces, settings, &mut taught)?;
    let goal = &task.goal;
    let n = world.model.end_node(goal.end());
    let next = if n == 0 { 1 } else { n - 1 };
    let tip = world.state.nodes[n];
    taught.goal_reached =
        goal.holds(&world.env, &nalgebra::Point3::from(tip), &(tip - world.state.nodes[next]).normalize());
    Ok(taught)
}

/// The stable runs of the raw trace that filtering removed.
fn mistakes_dropped(trace: &Trace, kept: &[Run]) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < trace.records.len() {
        let part = &trace.records[i].part;
        let mut j = i;
        while j + 1 < trace.records.len() && same_contact(trace.records[j + 1].part.states(), part.states()) {
            j += 1;
        }
        let covered =
            kept.iter().any(|r| same_contact(r.part.states(), part.states()) && r.first <= i && j <= r.last);
        let is_stable = part.states().iter().all(|s| s.stability() == Stability::Stable);
        if !covered && is_stable {
            out.push((trace.records[i].line, trace.records[j].line, part.to_string()));
        }
        i = j + 1;
    }
    out
}

/// The program's steps from the runs and the motion pieces (see the module docs).
fn draft_steps(scene: &Scene, trace: &Trace, runs: &[Run], cuts: &[usize], end: CableEnd) -> Vec<Draft> {
    let pos = |i: usize| trace.records[i].pose.translation.vector;
    let rot = |i: usize| trace.records[i].pose.rotation;
    let part_at = |i: usize| -> &ContactSituation {
        &runs.iter().find(|r| r.first <= i && i <= r.last).unwrap_or(&runs[runs.len() - 1]).part
    };
    let all = units(runs);
    let mut drafts =
        vec![Draft { step: nop(&runs[0].part, None), sized: false, expect: Some(runs[0].part.clone()) }];
    let mut first_move = true;
    let mut pending_free: Vec<(usize, usize)> = Vec::new();

    let transfer = |a: usize, b: usize, first_move: bool| -> Draft {
        let c = segment::chord(trace, a, b);
        let turn = rot(a).angle_to(&rot(b)).to_degrees() > TURN_DEG;
        let d = direction_of(&c);
        let part = part_at(a).clone();
        let slope = slope_of(scene, &d, &part, end);
        let length = mm_round(c.dot(&d)).max(1e-3);
        Draft {
            step: ProgramStep {
                command: Command::Move,
                transition: Some(TransitionClass::Transfer),
                situation: part.to_string(),
                direction: d.into(),
                direction_words: direction_words(&d, &slope, end_face(&part, end)),
                slope,
                orientation: turn.then(|| quat(&rot(b))),
                orientation_words: if turn || first_move { String::new() } else { "unchanged".into() },
                min_distance_m: length,
                max_distance_m: length,
                fixed_distance_m: Some(length),
                passed: Vec::new(),
                wrench_before: None,
                wrench_after: None,
            },
            sized: false,
            expect: Some(part),
        }
    };

    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let inside: Vec<&Unit> = all.iter().filter(|u| a <= u.leave && u.leave < b).collect();
        if inside.is_empty() {
            if !part_at(a).states().iter().any(ContactState::touches_environment) {
                pending_free.push((a, b));
            } else {
                for (pa, pb) in pending_free.drain(..) {
                    drafts.push(transfer(pa, pb, first_move));
                    first_move = false;
                }
                drafts.push(transfer(a, b, first_move));
                first_move = false;
            }
            continue;
        }
        let d = direction_of(&segment::chord(trace, a, b));
        let turn = rot(a).angle_to(&rot(b)).to_degrees() > TURN_DEG;
        let mut reference = a;
        for (k, u) in inside.iter().enumerate() {
            if k == 0 && !pending_free.is_empty() {
                let from = pending_free[0].0;
                let disp = pos(u.stop) - pos(from);
                let lateral = (disp - d * disp.dot(&d)).norm();
                if lateral <= FREE_LATERAL {
                    reference = from;
                    pending_free.clear();
                } else {
                    for (pa, pb) in pending_free.drain(..) {
                        drafts.push(transfer(pa, pb, first_move));
                        first_move = false;
                    }
                }
            }
            let class = TransitionClass::between(&u.from, &u.to, &u.passed);
            let dist = (pos(u.stop) - pos(reference)).dot(&d).max(0.0);
            let slope = slope_of(scene, &d, &u.from, end);
            let target = u.via.as_ref().unwrap_or(&u.to);
            drafts.push(Draft {
                step: ProgramStep {
                    command: Command::Move,
                    transition: Some(class),
                    situation: target.to_string(),
                    direction: d.into(),
                    direction_words: direction_words(&d, &slope, end_face(&u.from, end)),
                    slope,
                    orientation: (turn && k == 0).then(|| quat(&rot(b))),
                    orientation_words: if (turn && k == 0) || first_move {
                        String::new()
                    } else {
                        "unchanged".into()
                    },
                    min_distance_m: mm_floor(dist - (0.010 + dist / 4.0)),
                    max_distance_m: mm_ceil(dist + 0.015 + dist / 2.0),
                    fixed_distance_m: None,
                    passed: u.passed.iter().map(ToString::to_string).collect(),
                    wrench_before: None,
                    wrench_after: None,
                },
                sized: false,
                expect: Some(u.to.clone()),
            });
            first_move = false;
            if u.via.is_some() {
                drafts.push(Draft {
                    step: nop(&u.to, Some(class)),
                    sized: false,
                    expect: Some(u.to.clone()),
                });
            }
            if class == TransitionClass::Establishing {
                let mut t = transfer(u.stop, u.stop, false);
                t.step.direction = d.into();
                t.step.slope = Slope::None;
                t.step.direction_words = words_axis(&d);
                t.step.situation = u.to.to_string();
                t.step.orientation = None;
                t.step.orientation_words = "unchanged".into();
                t.expect = Some(u.to.clone());
                t.sized = true;
                drafts.push(t);
            }
            reference = u.stop;
        }
    }
    for (pa, pb) in pending_free.drain(..) {
        drafts.push(transfer(pa, pb, first_move));
        first_move = false;
    }
    let mut open = nop(part_at(trace.records.len() - 1), None);
    open.command = Command::Open;
    open.situation = String::new();
    drafts.push(Draft { step: open, sized: false, expect: None });
    drafts
}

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

/// The transfer after an established contact (paper §6 and its footnote):
/// the press depth of [`press_depth`] for the target force, from the
/// cable's stiffness and its free length (the grip distance), rounded up to
/// the millimetre; capped by geometry, probed in the simulation in
/// `settings.probe_step` steps: it stops short (rounded down to the
/// millimetre) of where the contact situation would change or the simulator
/// cannot go on (the gripper meets the environment), and at the longest
/// transfer. Returns the length (m), the simulated contact force along `dir`
/// at the end there (N, reported, see [`end_force_along`]) and what set the
/// length. The world is left as found.
///
/// The depth is not searched on the simulated force itself: at a wall the
/// end arrives already loaded by the drag along the floor, and pressing on
/// lowers its contact force (paper_block's E14: 2.3 N at 1 mm, 1.9 N at 10
/// mm), so a force threshold would leave a 1 mm press that lets the end
/// slip off the edge in the next move.
pub fn size_transfer(
    world: &mut World<Scene>,
    dir: &Vector3<f64>,
    settings: &TeachSettings,
) -> Result<(f64, f64, TransferLimit), SimError> {
    let saved = world.state.clone();
    let start = manipulated_part(world);
    let p0 = world.state.pose;
    let ei = world.model.dlo.bending_stiffness;
    let wanted = mm_ceil(press_depth(settings.target_force, ei, world.model.grip.distance));
    let (goal, mut limit) = if wanted > settings.max_transfer {
        (mm_floor(settings.max_transfer), TransferLimit::Length)
    } else {
        (wanted, TransferLimit::Force)
    };
    let mut probed: Vec<(f64, f64)> = vec![(0.0, end_force_along(world, dir))];
    let mut d = 0.0;
    while d < goal - 1e-12 {
        d = (d + settings.probe_step).min(goal);
        let target = Isometry3::from_parts(Translation3::from(p0.translation.vector + dir * d), p0.rotation);
        let report = world.move_to(&target)?;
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
    let distance = if last >= goal - 1e-12 { goal } else { mm_floor(last) };
    let force = probed.iter().rev().find(|p| p.0 <= distance + 1e-12).map_or(0.0, |p| p.1);
    Ok((distance, force, limit))
}

/// Replays the drafts in the nominal world from the demonstration's start:
/// sizes the transfers, records wrenches, checks outcomes.
fn replay(
    world: &mut World<Scene>,
    trace: &Trace,
    drafts: Vec<Draft>,
    faces: &[usize],
    settings: &TeachSettings,
    taught: &mut Taught,
) -> Result<(), TeachError> {
    world.state = trace.start.clone();
    let mut wrench: Wrench = trace.start_wrench;
    let q0 = trace.records[0].pose.rotation;
    let mut orientation = q0;
    for (i, mut draft) in drafts.into_iter().enumerate() {
        let s = &mut draft.step;
        s.wrench_before = Some(wrench);
        if s.command == Command::Move {
            if draft.sized {
                let dir = Vector3::from(s.direction);
                let (d, force, limit) = size_transfer(world, &dir, settings)
                    .map_err(|e| TeachError::Replay { step: i, source: e.into() })?;
                let d = d.max(1e-3);
                s.fixed_distance_m = Some(d);
                s.min_distance_m = d;
                s.max_distance_m = d;
                s.direction_words = format!("{}, fixed distance {:.0} mm", words_axis(&dir), d * 1e3);
                taught.transfers.push(TransferSizing { step: i, distance: d, force, limit });
            } else if let Some(f) = s.fixed_distance_m {
                s.direction_words = format!("{}, fixed distance {:.0} mm", s.direction_words, f * 1e3);
            }
            if let Some(q) = s.orientation {
                orientation =
                    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
            }
            if s.orientation_words.is_empty() {
                s.orientation_words = orientation_words(&world.env, &orientation, faces);
            }
            let p = s.primitive().expect("a move has a primitive");
            let o = guarded_move(world, &p, &settings.guard)
                .map_err(|e| TeachError::Replay { step: i, source: e })?;
            if let Some(last) = o.wrench_trace.last() {
                wrench = last.wrench;
            }
            let want = if s.fixed_distance_m.is_some() {
                MoveStatus::Transferred
            } else {
                MoveStatus::SituationChanged
            };
            if o.status != want {
                taught.replay_problems.push(format!(
                    "step {i} ({}): stopped with {:?} after {:.1} mm",
                    s.direction_words,
                    o.status,
                    o.distance * 1e3
                ));
            }
        }
        s.wrench_after = Some(wrench);
        if let Some(expect) = &draft.expect {
            let now = manipulated_part(world);
            if !same_contact(now.states(), expect.states()) {
                taught.replay_problems.push(format!("step {i}: ends in {now}, expected {expect}"));
            }
        }
        taught.program.steps.push(draft.step);
    }
    Ok(())
}

/// The world of `task` in `scene`: the cable model from the scene and the
/// task's grip, the cable straight at `pose`.
pub fn world_for(scene: Scene, task: &Task, pose: &Isometry3<f64>) -> Result<World<Scene>, TeachError> {
    let file = scene.file().to_string();
    let cable = |source| TeachError::Cable { file: file.clone(), task: task.name.clone(), source };
    let model = RodModel::new(scene.cable(), task.grip).map_err(cable)?;
    World::new(scene, model, pose).map_err(cable)
}
