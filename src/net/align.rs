//! Aligned insertions (issue 13): as a cable end lined up with the goal's
//! hole is pushed in, the held end is pivoted about the end toward the
//! hole's axis, where the cable would otherwise meet the hole's rim before
//! the end is deep enough.
//!
//! A cable that enters a rectangular bore at a slant, its end against one
//! side, crosses the bore as it goes in: with its end `D` deep, the body
//! meets the mouth's plane `D tan(phi)` across from the end (`phi` the
//! angle between the cable and the axis, split between the bore's two
//! directions across it). It clears the rim on the far side while that
//! offset stays below the bore's size less the cable's diameter, along
//! each direction; with `D` the goal's depth that bounds the angle
//! (`max_angle`). On u_channel the bound is about 60 degrees for a cable
//! slanting mostly down, less for one also slanting sideways; the worlds
//! whose end came in steeper (the grip's tilt, the rest curvature) jammed
//! at the bore's ceiling or side rim 3 to 9 mm deep, 13 of the 200 trials
//! at level 1, while the robot, whose gripper stood as far in as when the
//! end is seated, believed the goal reached.
//!
//! The cure a robot integrator uses for a peg: align it with the hole
//! as it goes in. Where a node's particles' mean end is in front of the
//! opening (its projection along the axis inside it, a cable radius of
//! slack) and at least the goal's depth away from it, each push into
//! the bore (a motion aimed at a vertex or edge inside it) gets a pivoted
//! variant: the gripper turns about the particles' mean end (fixed in the
//! gripper's frame) so that the cable turns toward the axis, by the angle
//! their slant exceeds the bound at [`SPREAD_SD`] sd of its spread over
//! the particles, in steps of the grip's angular sd at the level and at
//! most [`MAX_PIVOT_STEPS`]. The slant is the secant over the goal's
//! depth of cable from the end. (The body meets the mouth's plane the
//! depth over the slant's cosine of cable behind the end, up to twice as
//! far; a secant over that arc sized the pivots worse: u_channel 171 of
//! 200 instead of 175.) The variant goes the push's
//! way plus the pivot's chord in one straight move and turns over all of
//! it, so that the turn is made about the end as the end slides in. A
//! push stops about where it reaches its aim, [`REACH_MARGIN`] short of
//! its reach: turn and chord are stretched by reach over that, so the
//! pivot is whole there. The build simulates the variant as any
//! candidate, and the policy takes it where its outcomes are better. A pivot made before the push, as a link of its
//! own, lowered the gripper onto the channel's walls in the build (8 of
//! 22 particles at one node) and the policy never took it.
//!
//! A push aimed at a feature inside the bore goes on until the end meets
//! it, the bore's far corner or bottom: on paper_block's bore B, 60 mm
//! deep for a goal 10 mm deep, the gripper then comes within a few
//! millimetres of the end wall, and 7 of 27 particles pushed along E34
//! to the bore's far corner met it with the gripper. Such a push also
//! gets a seated variant: a transfer of fixed length that takes the
//! particles' mean end to the hole's seating depth
//! ([`Hole::seating_push`], halfway from the goal's depth to the bottom,
//! so that the worlds' spread about the mean has room on both sides), as
//! a peg is pushed to depth rather than to the bottom. The same particles
//! pushed so went 22 of 27 to the goal and none met the wall with the
//! gripper, against 14 of 27. (A push long enough to take the farthest
//! particle there was measured too: as many successes at level 2, and
//! twice as many trials whose first recovery followed the gripper
//! meeting the end wall, 13 against 6.) A seated push may be pivoted as
//! well, the pivot whole at its length.
//!
//! Measured on the trials that jammed (the true end as the pivot, the
//! net's links as they were): pivoting 5 degrees during the push seated 8
//! of 13, 10 degrees 11 of 13, and 39 of 40 trials that seated before
//! still did.

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};

use super::approach::SPREAD_SD;
use super::candidates::Candidate;
use super::candidates::REACH_MARGIN;
use crate::contact::TransitionClass;
use crate::pbd::steps::words_axis;
use crate::pbd::ProgramStep;
use crate::scene::{Goal, Hole, Scene, Task};
use crate::skills::Slope;

/// The largest pivot, in steps of the grip's angular sd: what the pivot
/// corrects is the worlds' spread of the slant, [`SPREAD_SD`] sd of it; a
/// node whose mean slant is off by more is not lined up with the hole.
pub const MAX_PIVOT_STEPS: f64 = 3.0;

/// One particle at a node: its end's centre, the unit secant toward the
/// end over the goal's depth of cable ([`secant`]), and its gripper pose
/// (world frame, m).
pub type HeldEnd = (Point3<f64>, Vector3<f64>, Isometry3<f64>);

/// The unit direction toward the end of the chord from the cable node
/// `arc` (m) of cable behind the end to the end, on a cable of `nodes`
/// (world, m) with segments of `segment` m; `from_start` says which end.
pub fn secant(nodes: &[Vector3<f64>], from_start: bool, arc: f64, segment: f64) -> Option<Vector3<f64>> {
    let n = nodes.len().checked_sub(1)?;
    let k = ((arc / segment - 1e-9).ceil() as usize).clamp(1, n);
    let (tip, back) = if from_start { (nodes[0], nodes[k]) } else { (nodes[n], nodes[n - k]) };
    Unit::try_new(tip - back, 1e-12).map(Unit::into_inner)
}

/// The largest angle from `hole`'s axis, rad, at which a cable of radius
/// `radius` going in along unit direction `t` reaches `depth` before its
/// body meets the rim across the bore (module docs); None for a `t` that
/// does not point into the hole.
pub fn max_angle(hole: &Hole, radius: f64, depth: f64, t: &Vector3<f64>) -> Option<f64> {
    let a = hole.axis.into_inner();
    let along = t.dot(&a);
    if along <= 0.0 || depth <= 0.0 {
        return None;
    }
    let w = hole.width_direction.into_inner();
    let v = a.cross(&w);
    let across = t - a * along;
    let Some(e) = Unit::try_new(across, 1e-12) else { return Some(std::f64::consts::FRAC_PI_2) };
    // tan(angle) times the share of the slant along each side, per the
    // room that side leaves: the tightest side bounds it.
    let room = |size: f64| (size - 2.0 * radius).max(0.0) / depth;
    let tightest = (e.dot(&w).abs() / room(hole.size[0])).max(e.dot(&v).abs() / room(hole.size[1]));
    Some((1.0 / tightest).atan())
}

/// Where feature `name` of `scene` is: a vertex's position, an edge's
/// midpoint.
fn feature_point(scene: &Scene, name: &str) -> Option<Point3<f64>> {
    let vertex = scene.vertices().iter().find(|v| v.name == name).map(|v| v.position);
    vertex.or_else(|| {
        scene.edges().iter().find(|e| e.name == name).map(|e| nalgebra::center(&e.ends[0], &e.ends[1]))
    })
}

/// The pivot (module docs) for a node whose particles are `held` (the
/// representative first), at level `level` with the grip's angular sd
/// `grip_angle_sd_deg` (at level 1): the turn, degrees, and the gripper's
/// orientation and chord that turn it about the particles' mean end.
struct Pivot {
    degrees: f64,
    /// The turn's axis (world).
    axis: Unit<Vector3<f64>>,
    /// The representative's gripper orientation.
    rotation: UnitQuaternion<f64>,
    /// From the mean end to the representative's gripper, m (world).
    to_grip: Vector3<f64>,
    hole: String,
}

impl Pivot {
    /// The gripper's orientation and chord (m) for the turn times `k`.
    fn scaled(&self, k: f64) -> (UnitQuaternion<f64>, Vector3<f64>) {
        let turn = UnitQuaternion::from_axis_angle(&self.axis, (k * self.degrees).to_radians());
        (turn * self.rotation, turn * self.to_grip - self.to_grip)
    }
}

fn pivot(scene: &Scene, task: &Task, held: &[HeldEnd], level: f64, grip_angle_sd_deg: f64) -> Option<Pivot> {
    let Goal::InHole { hole, min_depth, .. } = task.goal else { return None };
    let hole = scene.holes().get(hole)?;
    let radius = scene.cable().radius;
    let (a, w) = (hole.axis.into_inner(), hole.width_direction.into_inner());
    let v = a.cross(&w);
    if held.is_empty() {
        return None;
    }
    let n = held.len() as f64;
    let mean_end = held.iter().map(|(e, ..)| e.coords).sum::<Vector3<f64>>() / n;
    // In front of the opening, on the way in.
    let r = mean_end - hole.center.coords;
    let in_front = r.dot(&a) <= -min_depth
        && r.dot(&w).abs() <= hole.size[0] / 2.0 + radius
        && r.dot(&v).abs() <= hole.size[1] / 2.0 + radius;
    if !in_front {
        return None;
    }
    // Each particle's excess slant over its own bound.
    let excess: Vec<f64> = held
        .iter()
        .map(|(_, t, _)| max_angle(hole, radius, min_depth, t).map(|m| t.dot(&a).clamp(-1.0, 1.0).acos() - m))
        .collect::<Option<_>>()?;
    let mean = excess.iter().sum::<f64>() / n;
    let var =
        if held.len() > 1 { excess.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    let needed = (mean + SPREAD_SD * var.sqrt()).to_degrees();
    let step = grip_angle_sd_deg * level;
    if !(needed > 0.0 && step > 0.0) {
        return None;
    }
    let steps = (needed / step - 1e-9).ceil();
    if steps > MAX_PIVOT_STEPS {
        return None;
    }
    let degrees = steps * step;
    let t = held.iter().map(|(_, t, _)| t).sum::<Vector3<f64>>() / n;
    let axis = Unit::try_new(t.cross(&a), 1e-12)?;
    if degrees.to_radians() >= t.normalize().dot(&a).clamp(-1.0, 1.0).acos() {
        return None;
    }
    // The mean end in the gripper's frame, put at the representative's.
    let g0 = held[0].2;
    let arm = held.iter().map(|(e, _, g)| g.inverse_transform_point(e).coords).sum::<Vector3<f64>>() / n;
    Some(Pivot {
        degrees,
        axis,
        rotation: g0.rotation,
        to_grip: -(g0.rotation * arm),
        hole: hole.name.clone(),
    })
}

/// The pushes of `cands` into `bore`: motions aimed at a vertex or edge
/// inside it (a cable radius past the mouth's plane, within one of the
/// walls), keeping the gripper's orientation.
fn pushes_into<'a>(scene: &Scene, bore: &Hole, cands: &'a [Candidate]) -> Vec<&'a Candidate> {
    let radius = scene.cable().radius;
    cands
        .iter()
        .filter(|c| {
            c.step.orientation.is_none() && c.step.slope == Slope::None && c.step.fixed_distance_m.is_none()
        })
        .filter(|c| {
            let point = c.target.as_deref().and_then(|name| feature_point(scene, name));
            point.and_then(|p| bore.depth_within(&p, radius)).is_some_and(|depth| depth > radius)
        })
        .collect()
}

/// How far a push along unit `u` goes to take the mean of `held`'s ends
/// to `bore`'s seating depth ([`Hole::seating_push`]) for a goal
/// `min_depth` deep, m, in whole millimetres (module docs): None where
/// their mean end is not in front of the opening or in the bore (a cable
/// radius of slack about its walls), `u` is more than 60 degrees off the
/// bore's axis, or the mean end is that deep already.
pub fn seating_distance(
    bore: &Hole,
    min_depth: f64,
    radius: f64,
    u: &Vector3<f64>,
    held: &[HeldEnd],
) -> Option<f64> {
    let (a, w) = (bore.axis.into_inner(), bore.width_direction.into_inner());
    let v = a.cross(&w);
    let along = u.normalize().dot(&a);
    if along < 0.5 || held.is_empty() {
        return None;
    }
    let mean_end = held.iter().map(|(e, ..)| e.coords).sum::<Vector3<f64>>() / held.len() as f64;
    let r = mean_end - bore.center.coords;
    let across =
        r.dot(&w).abs() <= bore.size[0] / 2.0 + radius && r.dot(&v).abs() <= bore.size[1] / 2.0 + radius;
    if !across || r.dot(&a) > bore.depth {
        return None;
    }
    // The mean end to the seating depth: the ends spread about it, and the
    // seating depth is halfway between the goal's depth and the bottom,
    // so that the spread has room on both sides.
    let to_seat = (bore.seating_push(min_depth) - r.dot(&a)) / along;
    // Whole millimetres, as program steps give distances (a hair under one
    // is that one).
    let whole_mm = (to_seat * 1e3 - 1e-6).ceil() / 1e3;
    (whole_mm > 0.0).then_some(whole_mm)
}

/// `push` pivoted by `p` (module docs) over `length` m of its way, the
/// turn and chord stretched by `stretch`, and ended as `fixed` says (at
/// its whole length, or where the guard sees its aim).
fn pivot_push(push: &ProgramStep, p: &Pivot, length: f64, stretch: f64, fixed: bool) -> Option<ProgramStep> {
    let (q, chord) = p.scaled(stretch);
    let total = Vector3::from(push.direction).normalize() * length + chord;
    let norm = total.norm();
    if !norm.is_finite() {
        return None;
    }
    let mut step = push.clone();
    step.direction = Unit::try_new(total, 1e-12)?.into_inner().into();
    step.max_distance_m = norm;
    step.fixed_distance_m = fixed.then_some(norm);
    step.orientation = Some([q.w, q.i, q.j, q.k]);
    step.turn_distance_m = Some(norm);
    step.orientation_words =
        format!("pivoted {:.0} deg about the end toward hole {}'s axis by its aim", p.degrees, p.hole);
    step.direction_words = format!("{}, held end pivoted {:.0} deg", words_axis(&total), p.degrees);
    Some(step)
}

/// The variants of `cands`' pushes into the goal's hole from a node whose
/// particles are `held` (module docs): pivoted toward the hole's axis, as
/// the guard ends the push (at its aim); seated, a transfer that ends
/// where the particles' mean end is at the seating depth; and seated and
/// pivoted. A pivoted variant goes the push's way and the chord's at once,
/// turning over the whole move: at each point the gripper has turned by
/// the share of the pivot it has travelled, about the end that slides
/// along with it.
pub fn insertions(
    scene: &Scene,
    task: &Task,
    cands: &[Candidate],
    held: &[HeldEnd],
    level: f64,
    grip_angle_sd_deg: f64,
) -> Vec<Candidate> {
    let Goal::InHole { hole, min_depth, .. } = task.goal else { return Vec::new() };
    let Some(bore) = scene.holes().get(hole) else { return Vec::new() };
    let radius = scene.cable().radius;
    let pivot = pivot(scene, task, held, level, grip_angle_sd_deg);
    let mut out = Vec::new();
    for c in pushes_into(scene, bore, cands) {
        if let Some(p) = &pivot {
            // The push is expected to stop about where it reaches its aim,
            // REACH_MARGIN short of its whole reach: the turn and chord
            // are stretched so that the pivot is whole there.
            let max = c.step.max_distance_m;
            let stretch = max / (max - REACH_MARGIN).max(0.5 * max);
            out.extend(
                pivot_push(&c.step, p, max, stretch, false).map(|step| Candidate { step, ..c.clone() }),
            );
        }
        let u = Vector3::from(c.step.direction);
        let Some(s) = seating_distance(bore, min_depth, radius, &u, held) else { continue };
        if s >= c.step.max_distance_m - REACH_MARGIN {
            continue;
        }
        let mut seated = c.step.clone();
        seated.transition = Some(TransitionClass::Transfer);
        seated.max_distance_m = s;
        seated.fixed_distance_m = Some(s);
        let depth_mm = bore.seating_push(min_depth) * 1e3;
        seated.direction_words =
            format!("{}, to seat the end {depth_mm:.0} mm deep in hole {}", words_axis(&u), bore.name);
        let seated_pivoted =
            pivot.as_ref().and_then(|p| pivot_push(&seated, p, s, 1.0, true)).map(|mut step| {
                step.direction_words =
                    format!("{}, to seat the end {depth_mm:.0} mm deep", step.direction_words);
                step
            });
        // A transfer aims at no feature: it ends at its length, the goal
        // its intended target.
        // Pushes at several features inside the bore along one direction
        // seat alike: one transfer for them all.
        for step in std::iter::once(seated).chain(seated_pivoted) {
            let c = Candidate { step, target: None, press: None };
            if !out.contains(&c) {
                out.push(c);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u_channel() -> Scene {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/u_channel");
        crate::scene::Scene::load(&dir).expect("u_channel loads")
    }

    #[test]
    fn the_bound_is_the_tightest_sides_room_over_the_depth() {
        let scene = u_channel();
        let hole = &scene.holes()[0];
        // The bore: 12 mm wide (y), 22 mm high (z), axis +x; radius 2.5
        // mm, depth 10 mm. Straight down-and-in: tan = (22 - 5) / 10.
        let down = Vector3::new(1.0, 0.0, -1.0).normalize();
        let m = max_angle(hole, 0.0025, 0.01, &down).unwrap();
        assert!((m - 1.7_f64.atan()).abs() < 1e-12, "{}", m.to_degrees());
        // Sideways only: tan = (12 - 5) / 10.
        let side = Vector3::new(1.0, 1.0, 0.0).normalize();
        assert!((max_angle(hole, 0.0025, 0.01, &side).unwrap() - 0.7_f64.atan()).abs() < 1e-12);
        // Slanting both ways at once, 3-4-5 across: the share along y,
        // 0.6 / 0.7, outweighs 0.8 / 1.7 along z.
        let both = Vector3::new(1.0, 0.6, 0.8).normalize();
        let m = max_angle(hole, 0.0025, 0.01, &both).unwrap();
        assert!((m - (0.7_f64 / 0.6).atan()).abs() < 1e-12, "{}", m.to_degrees());
        // Along the axis: any depth; pointing out of the hole: none.
        assert!(
            (max_angle(hole, 0.0025, 0.01, &Vector3::x()).unwrap() - std::f64::consts::FRAC_PI_2).abs()
                < 1e-12
        );
        assert!(max_angle(hole, 0.0025, 0.01, &-Vector3::x()).is_none());
    }

    #[test]
    fn the_secant_spans_the_depth_of_cable_behind_the_end() {
        // A cable of 10 mm segments bent at its second node: the secant
        // over 15 mm reaches back two segments.
        let nodes =
            [Vector3::new(0.0, 0.0, 0.0), Vector3::new(-0.01, 0.0, 0.0), Vector3::new(-0.01, 0.0, 0.01)];
        let s = secant(&nodes, true, 0.015, 0.01).unwrap();
        assert!((s - Vector3::new(1.0, 0.0, -1.0).normalize()).norm() < 1e-12, "{s:?}");
        // Over 10 mm, one segment; from the other end, reversed.
        assert!((secant(&nodes, true, 0.01, 0.01).unwrap() - Vector3::x()).norm() < 1e-12);
        assert!((secant(&nodes, false, 0.005, 0.01).unwrap() - Vector3::z()).norm() < 1e-12);
    }

    /// Particles held as u_channel's task holds its cable, the end 60 mm
    /// ahead along the gripper's +x, each slanting `slant_deg` below the
    /// x-y plane, on the channel's floor in the corner with the left wall,
    /// 100 mm in front of the bore.
    fn held(slants_deg: &[f64]) -> Vec<HeldEnd> {
        slants_deg
            .iter()
            .map(|&s| {
                let q = UnitQuaternion::from_euler_angles(0.0, s.to_radians(), 0.0);
                let end = Point3::new(0.1, 0.0095, 0.0125);
                let t = q * Vector3::x();
                let g = Isometry3::from_parts((end.coords - t * 0.06).into(), q);
                (end, t, g)
            })
            .collect()
    }

    #[test]
    fn the_pivot_turns_about_the_end_by_the_excess_in_whole_steps() {
        let scene = u_channel();
        let task = scene.task("insert").unwrap().clone();
        // Slants of 50, 55, 60 degrees: the bound is atan 1.7 = 59.5 deg;
        // excess mean -4.5, sd 5: 3 sd over the mean is 10.5 deg: four
        // steps of 3 deg would be 12, more than three steps: no pivot.
        assert!(pivot(&scene, &task, &held(&[50.0, 55.0, 60.0]), 1.0, 3.0).is_none());
        // 52, 54, 56: mean excess -5.5, sd 2: 0.5 deg needed, one step.
        let three = held(&[52.0, 54.0, 56.0]);
        let p = pivot(&scene, &task, &three, 1.0, 3.0).expect("a pivot");
        let (_, _, g) = three[0];
        assert!((p.degrees - 3.0).abs() < 1e-12);
        let (q, chord) = p.scaled(1.0);
        assert!((q.angle_to(&g.rotation).to_degrees() - 3.0).abs() < 1e-9);
        // Toward the axis: the cable's slant below the x-y plane is less.
        let slant = |r: &UnitQuaternion<f64>| (-(r * Vector3::x()).z).asin().to_degrees();
        assert!((slant(&g.rotation) - slant(&q) - 3.0).abs() < 1e-9);
        // About the mean end, 60 mm along the gripper's +x: the gripper
        // moved by the chord keeps it where it was.
        let end = g.translation.vector + g.rotation * Vector3::new(0.06, 0.0, 0.0);
        let after = g.translation.vector + chord + q * Vector3::new(0.06, 0.0, 0.0);
        assert!((after - end).norm() < 1e-9, "{:?}", after - end);
        // An end at the bore's mouth is not on its way in: no pivot.
        let mut at_mouth = three.clone();
        for h in &mut at_mouth {
            h.0.x = 0.195;
        }
        assert!(pivot(&scene, &task, &at_mouth, 1.0, 3.0).is_none());
    }

    #[test]
    fn only_pushes_into_the_bore_are_pivoted_and_seated() {
        let scene = u_channel();
        let task = scene.task("insert").unwrap().clone();
        let three = held(&[52.0, 54.0, 56.0]);
        let push = |target: &str| {
            let mut step = crate::pbd::ProgramStep::still(crate::pbd::Command::Move, String::new(), None);
            step.direction = [1.0, 0.0, 0.0];
            step.max_distance_m = 0.15;
            Candidate { step, target: Some(target.to_string()), press: None }
        };
        // V127, the bore's far corner, is in it; V145 on its rim, in the
        // mouth's plane, and V134, the channel's corner at the end wall,
        // are not.
        let cands = [push("V127"), push("V145"), push("V134")];
        let out = insertions(&scene, &task, &cands, &three, 1.0, 3.0);
        assert_eq!(out.len(), 3, "pivoted, seated, seated and pivoted: {out:?}");
        let c = &out[0];
        assert_eq!(c.target.as_deref(), Some("V127"));
        // The push's way plus the chord, turned over the whole move, both
        // stretched so that the 3 degrees are whole 20 mm short of the
        // reach: 150 / 130 of them.
        let p = pivot(&scene, &task, &three, 1.0, 3.0).unwrap();
        let (q, chord) = p.scaled(0.15 / 0.13);
        let total = Vector3::new(0.15, 0.0, 0.0) + chord;
        let d = Vector3::from(c.step.direction) * c.step.max_distance_m;
        assert!((d - total).norm() < 1e-12, "{d:?} {total:?}");
        assert!((q.angle_to(&three[0].2.rotation).to_degrees() - 3.0 * 15.0 / 13.0).abs() < 1e-9);
        assert_eq!(c.step.turn_distance_m, Some(c.step.max_distance_m));
        assert_eq!(c.step.fixed_distance_m, None);
        // Seated: the ends are 100 mm in front of the mouth; the seating
        // depth is 10 + (30 - 10) / 2 = 20 mm: a 120 mm transfer along +x,
        // aimed at no feature.
        let seated = &out[1];
        assert_eq!(seated.target, None);
        assert_eq!(seated.step.transition, Some(TransitionClass::Transfer));
        assert_eq!(seated.step.fixed_distance_m, Some(0.12));
        assert_eq!(seated.step.direction, [1.0, 0.0, 0.0]);
        assert_eq!(seated.step.orientation, None);
        // Seated and pivoted: the whole 3 degrees over those 120 mm, the
        // chord keeping the end where it was.
        let both = &out[2];
        let (q, chord) = p.scaled(1.0);
        let total = Vector3::new(0.12, 0.0, 0.0) + chord;
        assert_eq!(both.target, None);
        assert!((both.step.fixed_distance_m.unwrap() - total.norm()).abs() < 1e-12);
        assert!((Vector3::from(both.step.direction) * total.norm() - total).norm() < 1e-12);
        let [w, i, j, k] = both.step.orientation.unwrap();
        let turned = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k));
        assert!(turned.angle_to(&q) < 1e-9);
    }

    #[test]
    fn the_seating_push_takes_the_mean_end_halfway_down_the_bore() {
        let scene = u_channel();
        let bore = &scene.holes()[0];
        let r = scene.cable().radius;
        // Ends 30 and 40 mm in front of the mouth (x = 0.2), in the
        // opening's projection: the mean 35 mm, and 20 mm more to the
        // seating depth.
        let at = |x: f64| (Point3::new(x, 0.0095, 0.0125), Vector3::x(), Isometry3::identity());
        let ends = [at(0.17), at(0.16)];
        let s = seating_distance(bore, 0.01, r, &Vector3::x(), &ends).unwrap();
        assert!((s - 0.055).abs() < 1e-12, "{s}");
        // At 45 degrees to the axis the way is longer by sqrt 2 (whole mm).
        let slant = Vector3::new(1.0, 0.0, -1.0);
        let s = seating_distance(bore, 0.01, r, &slant, &ends).unwrap();
        assert!((s - (0.055 * 2f64.sqrt() * 1e3).ceil() / 1e3).abs() < 1e-12, "{s}");
        // Past 60 degrees from the axis, or beside the opening, or seated
        // already: no seating push.
        assert!(seating_distance(bore, 0.01, r, &Vector3::new(1.0, 0.0, -2.0), &ends).is_none());
        let beside = [(Point3::new(0.17, -0.006, 0.0125), Vector3::x(), Isometry3::identity())];
        assert!(seating_distance(bore, 0.01, r, &Vector3::x(), &beside).is_none());
        assert!(seating_distance(bore, 0.01, r, &Vector3::x(), &[at(0.221)]).is_none());
    }
}
