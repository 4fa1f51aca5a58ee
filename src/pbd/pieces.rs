//! Teaching, stage 3: pieces of motion. The demonstrated trajectory split
//! into mostly linear pieces (the paper's §4: "additional segments can be
//! introduced whenever a significant change in the motion direction or
//! work pieces orientation occurs"), and the hand's rests found.
//!
//! Input: the [`Trace`] and its [`ContactRuns`]. Output: [`Pieces`], the
//! pieces (consecutive ones share their boundary sample) and the rests.
//!
//! The motion is a 6-d path: the grip point, and the rotation from the
//! first pose (axis times angle) times [`PieceSettings::lever`], so that a
//! deliberate turn of the gripper is a change of motion as a change of
//! direction is, and the hand's wobble is not. It is first averaged
//! over [`PieceSettings::smoothing_s`] (a hand's voluntary motion has no
//! content that fast; sensor jitter and physiological tremor do), then:
//! - corners: Douglas-Peucker with [`PieceSettings::line_tolerance`] (the
//!   distance taken to the chord segment, so that a reversal is a corner);
//! - pieces shorter than [`PieceSettings::min_piece`] merge into a
//!   neighbour (an overshoot and its return, a hesitation's wobble);
//! - a corner that turns by less than [`PieceSettings::corner_deg`] goes;
//! - a corner inside one contact situation goes unless the direction
//!   really changes, by [`PieceSettings::real_turn_deg`]: a corner stays
//!   with a smaller turn only where the contact changes on both sides of
//!   it (the 15 degree bend from F1 onto the ramp's slope is two motions,
//!   one per transition).
//!
//! Rests (the hand within [`PieceSettings::rest_radius`] for
//! [`PieceSettings::rest_s`]) are found and reported, but are no cut: a
//! pause is a rest and never a piece, and the motions before and after it
//! in one direction are one motion, however long the hand stood still.

use nalgebra::{Isometry3, Vector3, Vector6};

use super::runs::ContactRuns;
use super::trace::Trace;

/// Thresholds of the piece segmentation (m, s, degrees); see [`PieceSettings::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceSettings {
    /// A rotation (rad) counts in the 6-d motion times this, m.
    pub lever: f64,
    /// The motion is averaged over this window, s.
    pub smoothing_s: f64,
    /// A pose farther than this from the chord of its piece makes a corner, m.
    pub line_tolerance: f64,
    /// Pieces shorter than this (6-d chord, m) merge into a neighbour.
    pub min_piece: f64,
    /// A corner whose pieces turn by less than this goes, degrees.
    pub corner_deg: f64,
    /// Inside one contact situation a corner must turn by this much, degrees.
    pub real_turn_deg: f64,
    /// The hand rests when it stays within this radius ...
    pub rest_radius: f64,
    /// ... this long, s.
    pub rest_s: f64,
}

impl PieceSettings {
    /// The thresholds:
    /// - `lever`: `line_tolerance` per [`TURN_DEG`](super::steps::TURN_DEG),
    ///   17 mm per radian, so that a turn the program keeps as a new
    ///   orientation weighs as much as a translation that makes a corner,
    ///   while the hand's wobble (0.1-0.5 degrees RMS per axis, 0.1-0.3
    ///   mm here) stays in the noise; measured at the manipulated end (the
    ///   grip distance, 6-12 cm) the wobble alone would be 1-2 mm and turn
    ///   short pieces by tens of degrees;
    /// - `smoothing_s` 0.1 s: voluntary hand motion stays below about 5 Hz
    ///   (a 20 mm/s motion bends over tenths of a second), sensor jitter
    ///   and physiological tremor (8-12 Hz) lie above;
    /// - `line_tolerance` 3 mm and `min_piece` 5 mm: above the hand's noise
    ///   at a haptic device (tremor and drift, up to about 1 mm per axis
    ///   together, with the wobble of the orientation at the lever as much
    ///   again), below the 1 cm a press after a contact travels;
    /// - `corner_deg` 10: the smallest change of direction that separates two
    ///   motions of Fig. 7 is the ramp's 15 degrees;
    /// - `real_turn_deg` 30: the motions of Fig. 7 within one contact
    ///   situation turn by 45 degrees or more (pressing, then sliding or
    ///   sloping off); a stable contact tolerates a direction off by much
    ///   less (the paper's §3: the bending makes up for it), so a smaller
    ///   turn is the hand wandering, not a new motion;
    /// - `rest_radius` 1.5 mm for `rest_s` 0.5 s: a hand standing still
    ///   within its own noise (up to 1 mm with drift) for longer than a
    ///   hesitation, slower than the slowest hand motion (7.5 mm/s moves 3.75
    ///   mm in that time).
    pub fn new() -> Self {
        let line_tolerance = 3e-3;
        PieceSettings {
            lever: line_tolerance / super::steps::TURN_DEG.to_radians(),
            smoothing_s: 0.1,
            line_tolerance,
            min_piece: 5e-3,
            corner_deg: 10.0,
            real_turn_deg: 30.0,
            rest_radius: 1.5e-3,
            rest_s: 0.5,
        }
    }
}

impl Default for PieceSettings {
    fn default() -> Self {
        PieceSettings::new()
    }
}

/// A mostly linear piece of the motion: samples `first` to `last`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Piece {
    /// Its first sample (the previous piece's last).
    pub first: usize,
    /// Its last sample.
    pub last: usize,
}

/// A span of samples where the hand rests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rest {
    /// First sample at rest.
    pub first: usize,
    /// Last sample at rest.
    pub last: usize,
}

/// What stage 3 gives.
#[derive(Clone, Debug, PartialEq)]
pub struct Pieces {
    /// The pieces, in order, from the first sample to the last.
    pub pieces: Vec<Piece>,
    /// The hand's rests, in order.
    pub rests: Vec<Rest>,
    /// The grip point at every sample, averaged as the pieces were found, m.
    pub positions: Vec<Vector3<f64>>,
}

/// A pose as a point of the 6-d motion space: position and the rotation
/// from `origin` (axis times angle) times `lever`, m.
fn point6(pose: &Isometry3<f64>, origin: &Isometry3<f64>, lever: f64) -> Vector6<f64> {
    let p = pose.translation.vector;
    let r = (origin.rotation.inverse() * pose.rotation).scaled_axis() * lever;
    Vector6::new(p.x, p.y, p.z, r.x, r.y, r.z)
}

/// The 6-d motion of a trace, averaged over `s.smoothing_s` about each sample.
pub fn motion_points(trace: &Trace, s: &PieceSettings) -> Vec<Vector6<f64>> {
    let origin = trace.records[0].pose;
    let raw: Vec<Vector6<f64>> = trace.records.iter().map(|r| point6(&r.pose, &origin, s.lever)).collect();
    let t = |i: usize| trace.records[i].t;
    let half = s.smoothing_s / 2.0;
    let n = raw.len();
    let (mut lo, mut hi) = (0, 0);
    let mut sum = Vector6::zeros();
    (0..n)
        .map(|i| {
            while hi < n && t(hi) <= t(i) + half {
                sum += raw[hi];
                hi += 1;
            }
            while t(lo) < t(i) - half {
                sum -= raw[lo];
                lo += 1;
            }
            sum / (hi - lo) as f64
        })
        .collect()
}

/// Douglas-Peucker on 6-d points: the indices of the corners (first and
/// last included), the distance taken to the chord segment.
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

/// The hand's rests: the spans of samples whose window of `rest_s` about
/// them stays within `rest_radius` of its mean.
fn rests(trace: &Trace, points: &[Vector6<f64>], s: &PieceSettings) -> Vec<Rest> {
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
            // A window cut short by the trace's ends is no evidence of a rest.
            t(hi) - t(lo) >= s.rest_s * 0.8 && window.iter().all(|p| (p - mean).norm() <= s.rest_radius)
        })
        .collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if at_rest[i] {
            let first = i;
            while i + 1 < n && at_rest[i + 1] {
                i += 1;
            }
            out.push(Rest { first, last: i });
        }
        i += 1;
    }
    out
}

/// The angle between the pieces before and after corner `k` of `cuts`, degrees.
fn turn(points: &[Vector6<f64>], cuts: &[usize], k: usize) -> f64 {
    let u = points[cuts[k]] - points[cuts[k - 1]];
    let v = points[cuts[k + 1]] - points[cuts[k]];
    (u.dot(&v) / (u.norm() * v.norm()).max(1e-300)).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Stage 3: the pieces and rests of `trace` (see the module docs).
pub fn pieces(trace: &Trace, runs: &ContactRuns, s: &PieceSettings) -> Pieces {
    let points = motion_points(trace, s);
    let n = points.len();
    let rests = rests(trace, &points, s);
    let mut cuts = douglas_peucker(&points, s.line_tolerance);
    let chord = |cuts: &[usize], k: usize| (points[cuts[k + 1]] - points[cuts[k]]).norm();
    // Short pieces merge away: an inner one's two corners become one
    // between them; at the ends the end stays.
    loop {
        let short = (0..cuts.len().saturating_sub(1))
            .map(|k| (k, chord(&cuts, k)))
            .filter(|&(_, c)| c < s.min_piece)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = short else { break };
        if cuts.len() <= 2 {
            break;
        }
        if k == 0 {
            cuts.remove(1);
        } else if k + 2 == cuts.len() {
            cuts.remove(k);
        } else {
            cuts[k] = (cuts[k] + cuts[k + 1]) / 2;
            cuts.remove(k + 1);
        }
    }
    // Contact changes: the first sample after each stable run left.
    let changes: Vec<usize> = runs.runs.windows(2).map(|w| w[1].first).collect();
    let changes_in = |a: usize, b: usize| changes.iter().any(|&c| a < c && c <= b);
    loop {
        let flat = (1..cuts.len().saturating_sub(1))
            .map(|k| (k, turn(&points, &cuts, k)))
            .filter(|&(k, a)| {
                let both = changes_in(cuts[k - 1], cuts[k]) && changes_in(cuts[k], cuts[k + 1]);
                a < s.corner_deg || (a < s.real_turn_deg && !both)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = flat else { break };
        cuts.remove(k);
    }
    if cuts.len() < 2 {
        cuts = vec![0, n - 1];
    }
    let pieces = cuts.windows(2).map(|w| Piece { first: w[0], last: w[1] }).collect();
    let positions = points.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect();
    Pieces { pieces, rests, positions }
}
