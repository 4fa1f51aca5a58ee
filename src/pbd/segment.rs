//! Segmentation of a demonstration (the paper's §4): the cable simulated
//! along the demonstrated trajectory, the contact situation of every
//! sample, and the trajectory cut where the situation or the motion changes.
//!
//! Two kinds of cuts, as the paper has them:
//! - contact changes: a new run of samples starts whenever the manipulated
//!   part of the situation (the gripper to the manipulated end, what Fig. 7
//!   writes) changes: a contact area created or deleted, a surface added or
//!   removed, a change of contact type ([`same_contact`]);
//! - motion changes: the trajectory is split into mostly linear pieces
//!   (Douglas-Peucker on the poses, the rotation counted as the motion of
//!   the manipulated end, [`SegmentSettings::lever`] times the angle), a
//!   piece starts where the direction turns by more than
//!   [`SegmentSettings::corner_deg`], and where the hand stops for a moment
//!   (a rest, [`SegmentSettings::rest_s`]), since the direction is undefined
//!   there and a person pauses between two motions.
//!
//! Mistakes are filtered before the program is made of the runs: a stable
//! situation whose samples span less than [`SegmentSettings::mistake_m`] of
//! gripper motion (a touch, a flicker at the moment a contact is made) is
//! not a step. Between two situations of the same contact it is dropped and they merge
//! (an accidental touch); elsewhere it is a passing situation of the
//! transition from its predecessor to its successor. A run of transient or
//! in-stable states that comes back to the situation it left is dropped too.

use nalgebra::{Isometry3, Translation3, Vector3, Vector6};

use crate::contact::{classify, same_contact, ContactSituation, Stability};
use crate::pbd::demo::Demonstration;
use crate::scene::Scene;
use crate::sim::{RodState, SimError, StepStatus, World, Wrench};

/// Thresholds of the segmentation (m, s, degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentSettings {
    /// Rotations count as the motion of a point this far from the grip (the
    /// grip distance, so that a turn is measured at the manipulated end), m.
    pub lever: f64,
    /// Douglas-Peucker tolerance: a pose farther than this from the chord
    /// of its piece makes a new corner, m (four times a hand's 0.5 mm tremor).
    pub line_tolerance: f64,
    /// A corner whose pieces turn by less than this is dropped, degrees.
    pub corner_deg: f64,
    /// Pieces shorter than this (pose change, m) are merged into their neighbours.
    pub min_piece: f64,
    /// The hand rests when it stays within `rest_radius` for `rest_s`.
    pub rest_radius: f64,
    /// See `rest_radius`, s.
    pub rest_s: f64,
    /// A stable situation held over less gripper motion than this is a mistake, m.
    pub mistake_m: f64,
}

impl SegmentSettings {
    /// The defaults for a cable gripped `grip_distance` (m) from its end.
    pub fn new(grip_distance: f64) -> Self {
        SegmentSettings {
            lever: grip_distance.max(0.01),
            line_tolerance: 2e-3,
            corner_deg: 10.0,
            min_piece: 5e-3,
            rest_radius: 1.0e-3,
            rest_s: 0.4,
            mistake_m: 3e-3,
        }
    }
}

/// One demonstration sample with the simulated cable's contact situation.
#[derive(Clone, Debug)]
pub struct Record {
    /// Time, s.
    pub t: f64,
    /// The demonstration file's line.
    pub line: usize,
    /// The gripper pose.
    pub pose: Isometry3<f64>,
    /// The manipulated part of the contact situation.
    pub part: ContactSituation,
    /// The simulated gripper wrench (gripper frame).
    pub wrench: Wrench,
}

/// The cable simulated along a demonstration.
#[derive(Clone, Debug)]
pub struct Trace {
    /// One record per sample.
    pub records: Vec<Record>,
    /// The cable state at the first sample (settled), to replay from.
    pub start: RodState,
    /// The wrench at the first sample.
    pub start_wrench: Wrench,
}

/// The simulator could not follow a demonstration.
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
    /// The gripper would enter the environment.
    #[error("{file}:{line}: the gripper's 15 mm sphere runs into the environment at this sample")]
    Collision {
        /// The demonstration file.
        file: String,
        /// The sample's line.
        line: usize,
    },
    /// The solver found no equilibrium.
    #[error("{file}:{line}: the cable simulation does not converge at this sample ({status:?})")]
    Solver {
        /// The demonstration file.
        file: String,
        /// The sample's line.
        line: usize,
        /// The simulator's status.
        status: StepStatus,
    },
}

fn part_of(world: &World<Scene>) -> ContactSituation {
    let s = classify(&world.env, &world.model, &world.state);
    ContactSituation::new(s.manipulated_part(world.model.grip.end).iter().cloned())
        .unwrap_or_else(|_| s.clone())
}

/// The manipulated part of the current situation in `world`.
pub fn manipulated_part(world: &World<Scene>) -> ContactSituation {
    part_of(world)
}

/// Simulates the cable along `demo` in `world` (its state is replaced by
/// the cable hanging straight from the first pose, settled there).
pub fn simulate(world: &mut World<Scene>, demo: &Demonstration) -> Result<Trace, TraceError> {
    let file = &demo.file;
    let first = &demo.samples[0];
    let input = |line, source| TraceError::Input { file: file.clone(), line, source };
    world.state = RodState::new_straight(&world.model, &first.pose).map_err(|e| input(first.line, e))?;
    let mut records = Vec::with_capacity(demo.samples.len());
    let mut start = None;
    for s in &demo.samples {
        let report = follow(world, &s.pose).map_err(|e| input(s.line, e))?;
        match report.status {
            StepStatus::Converged => {}
            StepStatus::GripperCollision => {
                return Err(TraceError::Collision { file: file.clone(), line: s.line })
            }
            status => return Err(TraceError::Solver { file: file.clone(), line: s.line, status }),
        }
        if start.is_none() {
            start = Some((world.state.clone(), report.wrench));
        }
        records.push(Record {
            t: s.t,
            line: s.line,
            pose: s.pose,
            part: part_of(world),
            wrench: report.wrench,
        });
    }
    let (start, start_wrench) = start.unwrap_or_else(|| (world.state.clone(), Wrench::default()));
    Ok(Trace { records, start, start_wrench })
}

/// Finer sub-steps tried, with the solver's subdivision depth, when a
/// sample does not converge in one step.
const RETRIES: [(usize, u32); 3] = [(2, 8), (4, 10), (8, 12)];

/// Moves the gripper to `pose`. The solver sometimes stalls just above its
/// tolerance where a contact sits on a convex edge (a tail sliding off the
/// floor's far edge, the end crossing E23): the step is then retried from
/// the same state in [`RETRIES`] finer sub-steps before it counts as failed.
fn follow(world: &mut World<Scene>, pose: &Isometry3<f64>) -> Result<crate::sim::StepReport, SimError> {
    let before = world.state.clone();
    let mut report = world.move_to(pose)?;
    let options = world.options.clone();
    for (parts, subdivisions) in RETRIES {
        if report.status != StepStatus::IterationLimit {
            break;
        }
        world.state = before.clone();
        world.options.max_subdivisions = subdivisions;
        let a = before.pose;
        for j in 1..=parts {
            let f = j as f64 / parts as f64;
            let p = Isometry3::from_parts(
                Translation3::from(a.translation.vector.lerp(&pose.translation.vector, f)),
                a.rotation.slerp(&pose.rotation, f),
            );
            report = world.move_to(&p)?;
            if report.status != StepStatus::Converged {
                break;
            }
        }
        world.options = options.clone();
    }
    Ok(report)
}

/// A run of consecutive samples with one situation (after filtering).
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The manipulated part of the situation.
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

/// A pose as a point of the 6-d motion space: position and the rotation
/// from `origin` (axis times angle) times `lever`, m.
fn point6(pose: &Isometry3<f64>, origin: &Isometry3<f64>, lever: f64) -> Vector6<f64> {
    let p = pose.translation.vector;
    let r = (origin.rotation.inverse() * pose.rotation).scaled_axis() * lever;
    Vector6::new(p.x, p.y, p.z, r.x, r.y, r.z)
}

/// The 6-d motion points of a trace.
pub fn motion_points(trace: &Trace, s: &SegmentSettings) -> Vec<Vector6<f64>> {
    let origin = trace.records[0].pose;
    trace.records.iter().map(|r| point6(&r.pose, &origin, s.lever)).collect()
}

/// The largest distance of the run's motion points from its first one, m.
fn extent(points: &[Vector6<f64>], first: usize, last: usize) -> f64 {
    points[first..=last].iter().map(|p| (p - points[first]).norm()).fold(0.0, f64::max)
}

/// The runs of one contact ([`same_contact`]) of a trace, mistakes filtered
/// (see the module docs).
pub fn runs(trace: &Trace, s: &SegmentSettings) -> Vec<Run> {
    let points = motion_points(trace, s);
    let mut runs: Vec<Run> = Vec::new();
    for (i, r) in trace.records.iter().enumerate() {
        match runs.last_mut() {
            Some(last) if same_contact(last.part.states(), r.part.states()) => last.last = i,
            _ => runs.push(Run { part: r.part.clone(), first: i, last: i }),
        }
    }
    loop {
        // The briefest inner stable run below the threshold goes first.
        let candidate = (1..runs.len().saturating_sub(1))
            .filter(|&k| runs[k].stable())
            .map(|k| (k, extent(&points, runs[k].first, runs[k + 1].first)))
            .filter(|&(_, e)| e < s.mistake_m)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k);
        // A T/I passage that returns where it started is no transition.
        let returning = (1..runs.len().saturating_sub(1)).find(|&k| {
            !runs[k].stable()
                && same_contact(runs[k - 1].part.states(), runs[k + 1].part.states())
                && runs[k - 1].stable()
        });
        let Some(k) = candidate.or(returning) else { break };
        if same_contact(runs[k - 1].part.states(), runs[k + 1].part.states()) {
            let next = runs.remove(k + 1);
            runs.remove(k);
            runs[k - 1].last = next.last;
        } else {
            // A passing situation: its samples belong to the transition's end.
            let gone = runs.remove(k);
            runs[k].first = gone.first;
        }
    }
    runs
}

/// Douglas-Peucker on 6-d points: the indices of the corners (first and
/// last included), the distance taken to the chord segment so that a
/// reversal counts as a corner.
fn douglas_peucker(points: &[Vector6<f64>], tolerance: f64) -> Vec<usize> {
    let n = points.len();
    if n < 3 {
        return (0..n).collect();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        let (pa, pb) = (points[a], points[b]);
        let d = pb - pa;
        let l2 = d.norm_squared();
        let far = (a + 1..b)
            .map(|i| {
                let t = if l2 > 0.0 { ((points[i] - pa).dot(&d) / l2).clamp(0.0, 1.0) } else { 0.0 };
                (i, (points[i] - (pa + d * t)).norm())
            })
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((i, dist)) = far {
            if dist > tolerance {
                keep[i] = true;
                stack.push((a, i));
                stack.push((i, b));
            }
        }
    }
    (0..n).filter(|&i| keep[i]).collect()
}

/// The middle samples of the hand's rests.
fn rests(trace: &Trace, points: &[Vector6<f64>], s: &SegmentSettings) -> Vec<usize> {
    let n = points.len();
    let t = |i: usize| trace.records[i].t;
    let half = s.rest_s / 2.0;
    let (mut lo, mut hi) = (0, 0);
    let at_rest: Vec<bool> = (0..n)
        .map(|i| {
            while t(i) - t(lo) > half {
                lo += 1;
            }
            while hi + 1 < n && t(hi + 1) - t(i) <= half {
                hi += 1;
            }
            let window = &points[lo..=hi];
            let mean = window.iter().sum::<Vector6<f64>>() / window.len() as f64;
            t(hi) - t(lo) >= s.rest_s * 0.9 && window.iter().all(|p| (p - mean).norm() <= s.rest_radius)
        })
        .collect();
    let mut mids = Vec::new();
    let mut i = 0;
    while i < n {
        if at_rest[i] {
            let start = i;
            while i + 1 < n && at_rest[i + 1] {
                i += 1;
            }
            mids.push((start + i) / 2);
        }
        i += 1;
    }
    mids
}

/// Why a piece boundary is there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cut {
    End,
    Corner,
    Rest,
}

/// The boundaries of the mostly linear pieces of the motion (sample
/// indices, the first and the last sample included).
pub fn pieces(trace: &Trace, s: &SegmentSettings) -> Vec<usize> {
    let points = motion_points(trace, s);
    let n = points.len();
    let mut cuts: Vec<(usize, Cut)> = douglas_peucker(&points, s.line_tolerance)
        .into_iter()
        .map(|i| (i, if i == 0 || i + 1 == n { Cut::End } else { Cut::Corner }))
        .collect();
    for r in rests(trace, &points, s) {
        if !cuts.iter().any(|c| c.0 == r) {
            cuts.push((r, Cut::Rest));
        }
    }
    cuts.sort_by_key(|c| c.0);
    let chord = |cuts: &[(usize, Cut)], k: usize| (points[cuts[k + 1].0] - points[cuts[k].0]).norm();
    // Short pieces (an overshoot, a rest next to a corner) merge away.
    loop {
        let short = (0..cuts.len() - 1)
            .map(|k| (k, chord(&cuts, k)))
            .filter(|&(_, c)| c < s.min_piece)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = short else { break };
        if cuts.len() <= 2 {
            break;
        }
        let (a, b) = (cuts[k], cuts[k + 1]);
        let merged = match (a.1, b.1) {
            (Cut::End, _) => a,
            (_, Cut::End) => b,
            (Cut::Rest, _) => a,
            (_, Cut::Rest) => b,
            _ => ((a.0 + b.0) / 2, Cut::Corner),
        };
        cuts[k] = merged;
        cuts.remove(k + 1);
    }
    // Corners that hardly turn go; rests stay (a pause is a cut of its own).
    loop {
        let turn = |k: usize| {
            let u = points[cuts[k].0] - points[cuts[k - 1].0];
            let v = points[cuts[k + 1].0] - points[cuts[k].0];
            (u.dot(&v) / (u.norm() * v.norm()).max(1e-300)).clamp(-1.0, 1.0).acos().to_degrees()
        };
        let flat = (1..cuts.len().saturating_sub(1))
            .filter(|&k| cuts[k].1 == Cut::Corner)
            .map(|k| (k, turn(k)))
            .filter(|&(_, a)| a < s.corner_deg)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = flat else { break };
        cuts.remove(k);
    }
    cuts.into_iter().map(|c| c.0).collect()
}

/// The translation direction of the piece between samples a and b (zero if it does not move).
pub fn chord(trace: &Trace, a: usize, b: usize) -> Vector3<f64> {
    trace.records[b].pose.translation.vector - trace.records[a].pose.translation.vector
}
