//! Teaching, stage 2: contact runs. The trace cut where the contact
//! changes, and the mistakes filtered (the paper's §5: "removing unneeded
//! motions which may result from mistakes ... while demonstrating").
//!
//! Input: a [`Trace`]. Output: [`ContactRuns`], the runs of consecutive
//! samples with one contact ([`same_contact`]: a contact area created or
//! deleted, a surface added or removed, a change of contact type starts a
//! new run, as the paper's §4 has it) and the [`Mistake`]s dropped.
//!
//! A stable situation is not held, and so no step of the program, when the
//! demonstrator neither stayed in it nor pressed on it nor moved through it:
//! - a flicker: between two runs of the same contact, it lost or changed
//!   a contact while the gripper moved less than [`RunSettings::flicker_m`]
//!   (the hand's noise moving a contact in and out), however long: a
//!   contact is released by moving away, and a hand resting on a body
//!   contact may drift off and back for a second or more. Its samples
//!   merge into the runs around it;
//! - a passing situation: between two different situations, held less
//!   than [`RunSettings::touch_s`] over less than `flicker_m` of gripper motion: passed on
//!   the way from its predecessor to its successor, whose samples it joins.
//!   One held over more motion than that is a situation the motion went
//!   through, however fast the hand;
//! - an accidental touch: between two runs of the same contact, it added
//!   a contact (an end or the body brushing a face) for less than
//!   `touch_s`, and that contact carried less than
//!   [`RunSettings::touch_force`]: its duration and its force tell it from
//!   a contact meant, which is pressed on or held. Its samples merge into
//!   the runs around it.
//!
//! A run of transient or in-stable states that comes back to the stable
//! situation it left is no transition and is dropped too. Situations that
//! come back within `touch_s` of having been left go first (the old
//! contact flickering while a new one is made), then the others, the
//! briefest first: a contact that flickers on and off as it is made is
//! made where it first appears, and only what comes and goes as a whole is
//! a touch.

use super::trace::Trace;
use crate::contact::{
    essential, same_contact, CablePrimitive, ContactSituation, ContactState, EnvPrimitive, Stability,
};
use crate::dlo::{CableEnd, Dlo, GRAVITY};

/// Thresholds of the mistake filter (s, N, m); see [`RunSettings::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    /// A situation held shorter than this may be a touch or passed, s.
    pub touch_s: f64,
    /// A touch whose contact carries less than this is light, N.
    pub touch_force: f64,
    /// A situation passed over less gripper motion than this is a flicker, m.
    pub flicker_m: f64,
}

/// How deep a touch presses at most, m: no deeper than the hand's
/// unsteadiness at a haptic device (tremor and slow drift of up to 0.5 mm
/// RMS each per axis, about 3 mm at three standard deviations), where a
/// contact meant is pressed about 1 cm (Fig. 7's transfers).
pub const TOUCH_DEPTH_M: f64 = 3e-3;

impl RunSettings {
    /// The thresholds for `cable` held `grip_distance` (m) from its manipulated end:
    /// - `touch_s` 1 s: a person who touches a surface by accident feels it
    ///   through the haptic device and turns back within a reaction time
    ///   (about 0.2 s); with the slowing into and out of the turn the touch
    ///   lasts well under a second, while a contact meant is pressed on and
    ///   moved along;
    /// - `touch_force`: the most a contact carries without being pressed:
    ///   the weight of the free stretch q l (what an end resting on a face
    ///   can take of it) plus the end's stiffness along the face normal
    ///   times [`TOUCH_DEPTH_M`]. That stiffness is the cantilever's tip
    ///   stiffness 3 EI / l^3 divided by sin^2 of the angle between the
    ///   cable and the normal (only the force across the cable bends it):
    ///   twice the tip stiffness at the 45 degrees the tasks hold the cable
    ///   (Fig. 7), the steepest hold a touch is judged for. For
    ///   paper_block's cable held 6 cm from the end 0.024 + 0.333 = 0.36 N,
    ///   held 12 cm away 0.047 + 0.042 = 0.09 N;
    /// - `flicker_m` 3 mm: a little more than the cable's radius (2.5 mm
    ///   here, the scale of the contact classification's tolerances) and
    ///   several times the hand's noise: over less motion a situation
    ///   cannot be told from a contact changing under the hand's tremor.
    pub fn new(cable: &Dlo, grip_distance: f64) -> Self {
        let l = grip_distance.max(0.01);
        let weight = cable.mass_per_length * GRAVITY * l;
        let held_at = 45f64.to_radians().sin().powi(2);
        let stiffness = 3.0 * cable.bending_stiffness / l.powi(3) / held_at;
        RunSettings { touch_s: 1.0, touch_force: weight + stiffness * TOUCH_DEPTH_M, flicker_m: 3e-3 }
    }
}

/// A run of consecutive samples with one contact (after filtering).
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The manipulated part of the situation (of its first sample).
    pub part: ContactSituation,
    /// First sample.
    pub first: usize,
    /// Last sample (inclusive).
    pub last: usize,
}

impl Run {
    /// Whether every state of the part is stable.
    pub fn stable(&self) -> bool {
        self.part.states().iter().all(|s| s.stability() == Stability::Stable)
    }
}

/// Why a situation was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MistakeKind {
    /// A brief, light contact added between two runs of the same contact.
    Touch,
    /// A loss or change of contact with hardly any motion between two runs
    /// of the same contact.
    Flicker,
    /// A brief situation passed between two different ones.
    Passing,
    /// A transient or in-stable passage back to where it started.
    Returning,
}

impl MistakeKind {
    /// The kind in words.
    pub fn as_str(self) -> &'static str {
        match self {
            MistakeKind::Touch => "touch",
            MistakeKind::Flicker => "flicker",
            MistakeKind::Passing => "passing",
            MistakeKind::Returning => "returning",
        }
    }
}

/// A situation dropped from the runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Mistake {
    /// First and last line of the demonstration it held on.
    pub lines: (usize, usize),
    /// The situation (manipulated part).
    pub situation: String,
    /// How long it held, s.
    pub duration_s: f64,
    /// The largest force of the contact it made, N (0 when it made none).
    pub force_n: f64,
    /// The gripper's motion while it held, m.
    pub motion_m: f64,
    /// Why it was dropped.
    pub kind: MistakeKind,
}

/// What stage 2 gives: the runs and the mistakes dropped.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactRuns {
    /// The runs, in order, covering every sample.
    pub runs: Vec<Run>,
    /// The situations dropped, in the order they were.
    pub mistakes: Vec<Mistake>,
}

impl ContactRuns {
    /// The run holding sample `i`.
    pub fn at(&self, i: usize) -> &Run {
        let k = self.runs.partition_point(|r| r.last < i);
        &self.runs[k.min(self.runs.len() - 1)]
    }
}

/// The body's contact states of a part: neither end, gripper nor nothing.
fn body_states(part: &ContactSituation) -> Vec<ContactState> {
    essential(part.states())
        .into_iter()
        .filter(|s| s.cable() == CablePrimitive::Edge && s.touches_environment())
        .collect()
}

/// The state of the manipulated end in a part (the end whose state is not the body's).
fn end_state(part: &ContactSituation, end: CableEnd) -> Option<&ContactState> {
    part.end_state(end).filter(|s| s.cable() != CablePrimitive::Edge)
}

/// The largest force of the contact run `r` made over the one before it,
/// N: the end's when the end's state changed, the body's when the body's
/// did, each counted from the sample before the run.
fn touch_force(trace: &Trace, before: &Run, r: &Run, end: CableEnd) -> f64 {
    let Some(b) = r.first.checked_sub(1) else { return 0.0 };
    let base = &trace.records[b];
    let end_changed = end_state(&r.part, end) != end_state(&before.part, end)
        && end_state(&r.part, end).is_some_and(|s| !matches!(s.env(), EnvPrimitive::Nothing));
    let body_changed = body_states(&r.part) != body_states(&before.part) && !body_states(&r.part).is_empty();
    trace.records[r.first..=r.last]
        .iter()
        .map(|x| {
            let e = if end_changed { x.end_force - base.end_force } else { 0.0 };
            let f = if body_changed { x.body_force - base.body_force } else { 0.0 };
            e.max(f)
        })
        .fold(0.0, f64::max)
}

/// Whether `r` touches something `before` does not: the end where it was
/// free, or more of the body.
fn adds_contact(before: &ContactSituation, r: &ContactSituation, end: CableEnd) -> bool {
    let free_end =
        |p: &ContactSituation| end_state(p, end).is_none_or(|e| matches!(e.env(), EnvPrimitive::Nothing));
    (free_end(before) && !free_end(r)) || body_states(r).len() > body_states(before).len()
}

/// Whether run `k` is a situation left less than `within` (s) before it
/// began, two or more runs back.
fn reappears(trace: &Trace, runs: &[Run], k: usize, within: f64) -> bool {
    let t0 = trace.records[runs[k].first].t;
    runs[..k.saturating_sub(1)]
        .iter()
        .rev()
        .take_while(|r| t0 - trace.records[r.last].t < within)
        .any(|r| same_contact(r.part.states(), runs[k].part.states()))
}

/// The largest distance of the gripper from where it was at the run's start, m.
fn motion(trace: &Trace, r: &Run) -> f64 {
    let p0 = trace.records[r.first].pose.translation.vector;
    trace.records[r.first..=r.last]
        .iter()
        .map(|x| (x.pose.translation.vector - p0).norm())
        .fold(0.0, f64::max)
}

/// How long run `k` held: to the next run's first sample, s.
fn held(trace: &Trace, runs: &[Run], k: usize) -> f64 {
    let next = runs.get(k + 1).map_or(runs[k].last, |r| r.first);
    trace.records[next].t - trace.records[runs[k].first].t
}

/// Stage 2: the runs of `trace`, mistakes filtered (see the module docs);
/// `end` is the manipulated end.
pub fn contact_runs(trace: &Trace, end: CableEnd, s: &RunSettings) -> ContactRuns {
    let mut runs: Vec<Run> = Vec::new();
    for (i, r) in trace.records.iter().enumerate() {
        match runs.last_mut() {
            Some(last) if same_contact(last.part.states(), r.part.states()) => last.last = i,
            _ => runs.push(Run { part: r.part.clone(), first: i, last: i }),
        }
    }
    let mut mistakes = Vec::new();
    loop {
        let candidate = (1..runs.len().saturating_sub(1))
            .filter_map(|k| {
                let returning = same_contact(runs[k - 1].part.states(), runs[k + 1].part.states());
                let duration = held(trace, &runs, k);
                let still = motion(trace, &runs[k]) < s.flicker_m;
                let brief = duration < s.touch_s;
                let kind = if !runs[k].stable() {
                    (returning && runs[k - 1].stable()).then_some((MistakeKind::Returning, 0.0))
                } else if !returning {
                    (brief && still).then_some((MistakeKind::Passing, 0.0))
                } else if adds_contact(&runs[k - 1].part, &runs[k].part, end) {
                    let force = touch_force(trace, &runs[k - 1], &runs[k], end);
                    (brief && force < s.touch_force).then_some((MistakeKind::Touch, force))
                } else {
                    still.then_some((MistakeKind::Flicker, 0.0))
                };
                kind.map(|(kind, force)| (k, kind, force, duration))
            })
            .min_by_key(|c| (!reappears(trace, &runs, c.0, s.touch_s), ordered_float::OrderedFloat(c.3)));
        let Some((k, kind, force, duration)) = candidate else { break };
        mistakes.push(Mistake {
            lines: (trace.records[runs[k].first].line, trace.records[runs[k].last].line),
            situation: runs[k].part.to_string(),
            duration_s: duration,
            force_n: force,
            motion_m: motion(trace, &runs[k]),
            kind,
        });
        if kind == MistakeKind::Passing {
            let gone = runs.remove(k);
            runs[k].first = gone.first;
        } else {
            let next = runs.remove(k + 1);
            runs.remove(k);
            runs[k - 1].last = next.last;
        }
    }
    ContactRuns { runs, mistakes }
}
