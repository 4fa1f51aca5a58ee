//! Steepened approaches (issue 13): an approach from a free node with the
//! held end turned toward the face, where the gripper would otherwise come
//! too close to the environment when the end lands.
//!
//! A cable held at a slant hangs its end ahead of the gripper along the
//! approach by `L sin(alpha)`, `L` the hang's length and `alpha` its angle
//! below the plane across the approach. Where the end lands on a face
//! sunk between walls (a channel's floor), the gripper sphere is then only
//! a few millimetres above the walls' tops in the model. In the worlds
//! whose end hangs higher (rest curvature, a tilted grip) the gripper meets
//! the wall before the end meets the face, and no shift across the
//! approach helps: the face's stretch is the same few millimetres.
//!
//! Turning the gripper so that the hang turns toward the approach by
//! `theta` brings the end further ahead (the hang as a rigid body: the
//! turns are a few degrees). The turn asked for leaves the gripper
//! [`SPREAD_SD`] sd of the clearance's spread clear of the environment
//! where the representative end lands. That spread is the particles' hang
//! along the approach plus the environment's tilt times the hang: a rigid
//! shift of the environment moves the face under the end and the walls
//! under the gripper alike. Turns come in steps of the grip's own angular
//! sd at the level (finer ones the worlds' grips blur anyway), so that
//! turned nodes from different sources can merge. The limit is the
//! friction cone: an end pushed along the cable onto a face slides aside,
//! rather than jamming, while its tangent is more than `atan(mu)` from the
//! face's normal, `mu` the largest friction coefficient the level samples.
//!
//! **Swung approaches.** Where the end lands near a border of a narrow
//! face (u_channel's floor is 24 mm wide between its walls; the task's
//! start hangs the end 33 mm aside of the gripper, which the walls keep
//! near the right one, so that the end lands half a millimetre inside the
//! floor's free stretch by the left wall), the worlds whose channel lies
//! a few millimetres aside land the end on the wall's top and stop on the
//! force guard: 15 of the 25 failures of 200 trials at level 1 began so
//! (sweep seed 1, session 13's net; 8 with this variant).
//! No shift of the gripper helps there (it meets the other wall). A turn
//! about the approach's direction through the grip swings the end across
//! without moving the gripper: the swung variant turns it so that the
//! particles' mean end lands [`SPREAD_SD`] sd of its spread (the hangs'
//! and the environment's, as [`end_spread`] has it) off the nearer border
//! across the face's narrowest width through the landing point, or in
//! the middle where the face is narrower than that; in the grip's
//! angular steps, as the steepened turns, and only where the end is to go
//! more than a cable radius (less is within the grip's own scatter).
//! Steepened approaches are swung too. Faces wide enough leave the
//! approach as it is (paper_block's and unguided_hole's nets are
//! unchanged). On u_channel the closed loop went
//! from 173 to 174 of 200 on sweep seed 1 (11 trials gained, 10 lost) and
//! from 183 to 191 on fresh worlds (seed 20261218; 10 gained, 2 lost).
//!
//! The turn is made during the first part of the approach, while every
//! particle's end is still clear of the face's plane, at most a cable
//! radius of the end's swing per guarded-move increment; the guard watches
//! for transitions throughout ([`crate::skills::MotionPrimitive::turn_distance`]).
//! Online expansion (`navigate::expand`) does not turn: its particles are
//! a node's few explaining ones.

use nalgebra::{Matrix3, Point3, Unit, UnitQuaternion, Vector3};

use super::candidates::{in_front_of, presses, Candidate};
use crate::contact::TransitionClass;
use crate::scene::{Face, PoseNoise, Scene, GRIPPER_RADIUS};

/// The gripper's clearance asked for, in sd of its spread (3 sd: 0.1 % of
/// normal draws hang further up).
pub const SPREAD_SD: f64 = 3.0;

/// The sample covariance of the particles' hangs (`hangs`: (end, gripper),
/// world frame, m), built at level `built`, scaled to level `x` (linearly
/// in sd), m², and the mean hang, m.
fn hang_covariance(
    hangs: &[(Vector3<f64>, Vector3<f64>)],
    x: f64,
    built: f64,
) -> (Matrix3<f64>, Vector3<f64>) {
    let n = hangs.len().max(1) as f64;
    let mean_hang = hangs.iter().map(|(e, g)| e - g).sum::<Vector3<f64>>() / n;
    let scale = if built > 0.0 { (x / built).powi(2) } else { 1.0 };
    let mut cov = Matrix3::zeros();
    for (e, g) in hangs {
        let v = (e - g) - mean_hang;
        cov += v * v.transpose() * (scale / (n - 1.0).max(1.0));
    }
    (cov, mean_hang)
}

/// The covariance of a rotation of sd `noise.rotation_sd_deg` times `x`
/// about the world axes, seen at lever arm `arm`, m².
pub fn rotation_covariance(noise: &PoseNoise, x: f64, arm: &Vector3<f64>) -> Matrix3<f64> {
    let rotation = Vector3::from(noise.rotation_sd_deg).map(f64::to_radians) * x;
    let arm = arm.cross_matrix();
    arm * Matrix3::from_diagonal(&rotation.component_mul(&rotation)) * arm.transpose()
}

/// The covariance of where a held end is relative to the environment, m²:
/// the particles' hang from the gripper (`hangs`: (end, gripper), world
/// frame), built at level `built` and scaled to level `x` (linearly in
/// sd), plus the environment's translation and its rotation times the
/// end's lever arm from the scene's origin, at level `x`.
pub fn end_spread(
    hangs: &[(Vector3<f64>, Vector3<f64>)],
    noise: &PoseNoise,
    x: f64,
    built: f64,
) -> Matrix3<f64> {
    let (cov, _) = hang_covariance(hangs, x, built);
    let n = hangs.len().max(1) as f64;
    let mean_end = hangs.iter().map(|(e, _)| e).sum::<Vector3<f64>>() / n;
    let translation = Vector3::from(noise.translation_sd) * x;
    cov + Matrix3::from_diagonal(&translation.component_mul(&translation))
        + rotation_covariance(noise, x, &mean_end)
}

/// The covariance of where a held end is relative to where its gripper
/// meets the environment, m²: the hangs' (as [`end_spread`]) plus the
/// environment's rotation at level `x` times the mean hang (its
/// translation moves both alike).
pub fn clearance_spread(
    hangs: &[(Vector3<f64>, Vector3<f64>)],
    noise: &PoseNoise,
    x: f64,
    built: f64,
) -> Matrix3<f64> {
    let (cov, mean_hang) = hang_covariance(hangs, x, built);
    cov + rotation_covariance(noise, x, &mean_hang)
}

/// How far the gripper sphere centred at `g` travels along unit `d` before
/// it meets the environment, m; None when it does not within `reach`.
/// (Sphere tracing: each step is the free distance, which cannot pass a
/// surface.)
pub fn gripper_travel(scene: &Scene, g: &Point3<f64>, d: &Vector3<f64>, reach: f64) -> Option<f64> {
    let mut s = 0.0;
    for _ in 0..10_000 {
        let gap = scene.distance(&(g + d * s)) - GRIPPER_RADIUS;
        if gap <= 1e-6 {
            return Some(s);
        }
        s += gap;
        if s > reach {
            return None;
        }
    }
    None
}

/// How far along unit direction `u` (across `face`'s normal) from where a
/// point at `end` moving along `d` meets the face's plane the face's
/// border (its outline or one of its holes) is, m; None when `d` runs
/// along the plane, the point lands outside the face or in a hole, or no
/// border lies that way. (Along an oblique `u` the distance is the
/// gripper's shift that moves the landing point to the border.)
pub fn landing_stretch(face: &Face, end: &Point3<f64>, d: &Vector3<f64>, u: &Vector3<f64>) -> Option<f64> {
    let first = face.outline.first()?.first()?;
    let n = face.normal;
    let along = d.dot(&n);
    if along.abs() < 1e-9 {
        return None;
    }
    let q = end + d * ((first - end).dot(&n) / along);
    // In the plane: a 2-D frame (u, n x u).
    let v = n.cross(u);
    let flat = |p: &Point3<f64>| ((p - q).dot(u), (p - q).dot(&v));
    let mut nearest = f64::INFINITY;
    let mut crossings = 0;
    for ring in &face.outline {
        for (i, a) in ring.iter().enumerate() {
            let ((ax, ay), (bx, by)) = (flat(a), flat(&ring[(i + 1) % ring.len()]));
            // Where the segment crosses the u axis (y = 0), if it does.
            if (ay > 0.0) == (by > 0.0) {
                continue;
            }
            let x = ax + (bx - ax) * ay / (ay - by);
            if x > 0.0 {
                crossings += 1;
                nearest = nearest.min(x);
            }
        }
    }
    // Inside the face: an odd number of crossings ahead.
    (crossings % 2 == 1).then_some(nearest)
}

/// A free node's particles as the steepening needs them.
pub struct Held<'a> {
    /// Each particle's (end, gripper position), world frame, m; the
    /// representative first.
    pub hangs: &'a [(Vector3<f64>, Vector3<f64>)],
    /// The particles' mean outward unit tangent at the held end.
    pub tangent: Vector3<f64>,
    /// The representative's gripper orientation.
    pub rotation: UnitQuaternion<f64>,
    /// The environment's pose noise at level 1.
    pub noise: &'a PoseNoise,
    /// The level the particles were drawn at.
    pub level: f64,
    /// The sd of the grip's angle at that level, degrees: the step of the
    /// turns.
    pub grip_angle_sd_deg: f64,
    /// The largest friction coefficient the level samples.
    pub mu_max: f64,
    /// The guarded move's increment, m.
    pub increment: f64,
}

/// The steepened variant of approach `c` (an establishing move onto a face
/// from a free node) with its presses, or nothing where the gripper is
/// clear enough, the end cannot turn further, the turned end would not land
/// on the face, or there is no room to turn before it lands (module docs).
pub fn steepened(scene: &Scene, c: &Candidate, held: &Held<'_>) -> Vec<Candidate> {
    let Some(t) = steepening(scene, c, held) else { return Vec::new() };
    let mut step = c.step.clone();
    step.orientation = Some([t.orientation.w, t.orientation.i, t.orientation.j, t.orientation.k]);
    step.orientation_words = format!("held end turned {:.0} deg toward {}", t.degrees, t.face);
    step.direction_words = format!("{}, held end turned {:.0} deg", c.step.direction_words, t.degrees);
    step.turn_distance_m = Some(t.over);
    let turned = Candidate { step, target: c.target.clone(), press: None };
    let pressed = presses(Vector3::from(c.step.direction))
        .into_iter()
        .map(|p| Candidate { press: Some(p), ..turned.clone() });
    std::iter::once(turned.clone()).chain(pressed).collect()
}

/// What [`steepened`] turns to.
struct Turn {
    orientation: UnitQuaternion<f64>,
    degrees: f64,
    /// The travel to turn over, m.
    over: f64,
    face: String,
}

fn steepening(scene: &Scene, c: &Candidate, held: &Held<'_>) -> Option<Turn> {
    if c.press.is_some()
        || c.step.transition != Some(TransitionClass::Establishing)
        || c.step.orientation.is_some()
    {
        return None;
    }
    let f = scene.faces().iter().position(|f| Some(&f.name) == c.target.as_ref())?;
    let face = &scene.faces()[f];
    let d = Vector3::from(c.step.direction).normalize();
    let (rep_end, rep_grip) = held.hangs.first()?;
    let radius = scene.cable().radius;
    let on_plane = face.outline.first()?.first()?;
    let along = -d.dot(&face.normal);
    if along < 1e-9 {
        return None;
    }
    // Travel until an end at e lands on the face's plane.
    let landing = |e: &Vector3<f64>| ((Point3::from(*e) - on_plane).dot(&face.normal) - radius) / along;
    let land = landing(rep_end);
    let free = gripper_travel(scene, &Point3::from(*rep_grip), &d, land + c.step.max_distance_m)?;
    let spread = clearance_spread(held.hangs, held.noise, held.level, held.level);
    let needed = SPREAD_SD * (d.transpose() * spread * d)[(0, 0)].max(0.0).sqrt() - (free - land);
    if needed <= 0.0 {
        return None;
    }
    let n = held.hangs.len() as f64;
    let hang = held.hangs.iter().map(|(e, g)| e - g).sum::<Vector3<f64>>() / n;
    let axis = Unit::try_new(hang.cross(&d), 1e-12)?;
    let turn = |degrees: f64| UnitQuaternion::from_axis_angle(&axis, degrees.to_radians());
    // The end's advance along d by a turn, and its tangent's angle from
    // the face's normal.
    let gain = |degrees: f64| (turn(degrees) * hang - hang).dot(&d);
    let from_normal = |degrees: f64| (turn(degrees) * held.tangent).dot(&d).clamp(-1.0, 1.0).acos();
    let cone = held.mu_max.atan();
    let step = held.grip_angle_sd_deg * held.level;
    if !(step > 0.0) {
        return None;
    }
    // The first whole step that gains enough; short of it, the last one
    // inside the cone.
    let mut degrees = None;
    for k in 1..=(90.0 / step) as usize {
        let a = k as f64 * step;
        if from_normal(a) < cone {
            break;
        }
        degrees = Some(a);
        if gain(a) >= needed {
            break;
        }
    }
    let degrees = degrees?;
    let q = turn(degrees);
    // The end must still land on the face.
    in_front_of(scene, f, &Point3::from(rep_grip + q * (rep_end - rep_grip)))?;
    // Turn while every end is clear of the face's plane: a particle's end
    // comes the travel plus its own swing closer.
    let room = held
        .hangs
        .iter()
        .map(|(e, g)| landing(e) - (q * (e - g) - (e - g)).dot(&d))
        .fold(f64::INFINITY, f64::min);
    let swing = gain(degrees);
    // Whole millimetres, as program steps give distances (a hair under one
    // is that one).
    let over = ((room / 2.0).max(swing * held.increment / radius) * 1e3 - 1e-6).ceil() / 1e3;
    (over < room).then(|| Turn { orientation: q * held.rotation, degrees, over, face: face.name.clone() })
}

/// The centred variant of approach `c` (an establishing move onto a face
/// from a free node, turned or not) with its presses, or nothing where the
/// end lands clear of the face's borders (module docs).
pub fn centred(scene: &Scene, c: &Candidate, held: &Held<'_>) -> Vec<Candidate> {
    let Some(t) = centring(scene, c, held) else { return Vec::new() };
    let mut step = c.step.clone();
    step.orientation = Some([t.orientation.w, t.orientation.i, t.orientation.j, t.orientation.k]);
    let words = format!("held end swung {:.0} deg toward the middle of {}", t.degrees, t.face);
    step.orientation_words = match c.step.orientation {
        Some(_) => format!("{}, {words}", c.step.orientation_words),
        None => words,
    };
    step.direction_words = format!("{}, swung {:.0} deg", c.step.direction_words, t.degrees);
    step.turn_distance_m = Some(c.step.turn_distance_m.unwrap_or(0.0).max(t.over));
    let swung = Candidate { step, target: c.target.clone(), press: None };
    let pressed = presses(Vector3::from(c.step.direction))
        .into_iter()
        .map(|p| Candidate { press: Some(p), ..swung.clone() });
    std::iter::once(swung.clone()).chain(pressed).collect()
}

/// Directions across the approach tried for the face's narrowest width,
/// 5 degrees apart (half a turn: a width is the same both ways).
const WIDTH_DIRECTIONS: usize = 36;

fn centring(scene: &Scene, c: &Candidate, held: &Held<'_>) -> Option<Turn> {
    if c.press.is_some() || c.step.transition != Some(TransitionClass::Establishing) {
        return None;
    }
    let f = scene.faces().iter().position(|f| Some(&f.name) == c.target.as_ref())?;
    let face = &scene.faces()[f];
    let d = Vector3::from(c.step.direction).normalize();
    // Along the face's normal (as every approach from a free node is): a
    // swing about it keeps each end's height over the face.
    if (d + face.normal).norm() > 1e-6 {
        return None;
    }
    let (_, g0) = held.hangs.first()?;
    let radius = scene.cable().radius;
    // The ends as the candidate holds them (a steepened one turned).
    let q0 = c.step.primitive().and_then(|m| m.orientation).unwrap_or(held.rotation);
    let turn0 = q0 * held.rotation.inverse();
    let ends: Vec<Vector3<f64>> = held.hangs.iter().map(|(e, g)| g + turn0 * (e - g)).collect();
    let n = ends.len() as f64;
    let mean_end = Point3::from(ends.iter().sum::<Vector3<f64>>() / n);
    // The face's narrowest width through the mean end's landing point, and
    // the end's free stretch to either border along it.
    let base = Unit::try_new(d.cross(&Vector3::z()), 1e-6)
        .or_else(|| Unit::try_new(d.cross(&Vector3::x()), 1e-6))?
        .into_inner();
    let (u, plus, minus) = (0..WIDTH_DIRECTIONS)
        .filter_map(|k| {
            let a = std::f64::consts::PI * k as f64 / WIDTH_DIRECTIONS as f64;
            let u = UnitQuaternion::from_axis_angle(&Unit::new_normalize(d), a) * base;
            let plus = landing_stretch(face, &mean_end, &d, &u)? - radius;
            let minus = landing_stretch(face, &mean_end, &d, &-u)? - radius;
            Some((u, plus, minus))
        })
        .min_by(|a, b| (a.1 + a.2).total_cmp(&(b.1 + b.2)))?;
    let hangs: Vec<(Vector3<f64>, Vector3<f64>)> =
        ends.iter().zip(held.hangs).map(|(e, (_, g))| (*e, *g)).collect();
    let spread = end_spread(&hangs, held.noise, held.level, held.level);
    let sd = (u.transpose() * spread * u)[(0, 0)].max(0.0).sqrt();
    // Away from the nearer border until it is SPREAD_SD sd off, or to the
    // middle where the face is narrower than that.
    let near = plus.min(minus);
    let wanted = (SPREAD_SD * sd).min((plus + minus) / 2.0) - near;
    if wanted <= radius {
        return None;
    }
    let shift = if plus < minus { -wanted } else { wanted };
    // A turn by theta about d through the gripper moves the mean end
    // across d on a circle: its u coordinate a cos(theta) - b sin(theta).
    let arm = mean_end.coords - g0;
    let arm = arm - d * arm.dot(&d);
    let (a, b) = (arm.dot(&u), arm.dot(&d.cross(&u)));
    let r = a.hypot(b);
    let target = a + shift;
    if r < 1e-9 || target.abs() > r {
        return None;
    }
    let psi = b.atan2(a);
    let theta = [(target / r).acos() - psi, -(target / r).acos() - psi]
        .into_iter()
        .map(|t| (t + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI)
        .min_by(|x, y| x.abs().total_cmp(&y.abs()))?;
    // In whole steps of the grip's angular sd at the level, as steepened
    // turns are, so that nodes from different sources can merge.
    let step = held.grip_angle_sd_deg * held.level;
    if !(step > 0.0) {
        return None;
    }
    let whole = (theta.abs().to_degrees() / step).round() * step;
    if whole == 0.0 || whole > 90.0 {
        return None;
    }
    // Of the two senses, the one that moves the mean end toward the
    // middle, the nearer the shift wanted.
    let about = Unit::new_normalize(d);
    let (swing, _) = [whole, -whole]
        .into_iter()
        .map(|deg| {
            let q = UnitQuaternion::from_axis_angle(&about, deg.to_radians());
            let moved = (q * arm).dot(&u) - a;
            (q, moved)
        })
        .filter(|(_, moved)| moved * shift > 0.0)
        .min_by(|x, y| (x.1 - shift).abs().total_cmp(&(y.1 - shift).abs()))?;
    let degrees = whole;
    let swung = |e: &Vector3<f64>| g0 + swing * (e - g0);
    // Whole steps overshoot by up to half a step's swing: the mean end must
    // still land inside the free stretch on both sides.
    let landed = Point3::from(swung(&mean_end.coords));
    in_front_of(scene, f, &landed)?;
    for side in [u, -u] {
        if landing_stretch(face, &landed, &d, &side)? <= radius {
            return None;
        }
    }
    // Turned while every end is clear of the face's plane (the swing is
    // across the approach: it brings no end nearer the plane).
    let on_plane = face.outline.first()?.first()?;
    let along = -d.dot(&face.normal);
    if along < 1e-9 {
        return None;
    }
    let room = ends
        .iter()
        .map(|e| ((Point3::from(*e) - on_plane).dot(&face.normal) - radius) / along)
        .fold(f64::INFINITY, f64::min);
    // The end's whole swing from where the particle holds it, the
    // steepening's turn included: at most a cable radius per increment.
    let swing_mm =
        held.hangs.iter().zip(&ends).map(|((e, _), turned)| (swung(turned) - e).norm()).fold(0.0, f64::max);
    let over = ((room / 2.0).max(swing_mm * held.increment / radius) * 1e3 - 1e-6).ceil() / 1e3;
    (over < room).then(|| Turn {
        orientation: swing * q0,
        degrees: degrees.abs(),
        over,
        face: face.name.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{CablePrimitive, ContactState};
    use crate::net::candidates::candidates;

    fn u_channel() -> Scene {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        Scene::load(&root.join("scenes/u_channel/scene.toml")).expect("a shipped scene")
    }

    const QUIET: PoseNoise = PoseNoise { translation_sd: [0.0; 3], rotation_sd_deg: [0.0; 3] };

    /// Three particles held by a gripper at `g`: the end at `hang` from it
    /// and `spread` (m) above and below.
    fn hangs(g: Vector3<f64>, hang: Vector3<f64>, spread: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        [0.0, spread, -spread].iter().map(|dz| (g + hang + Vector3::z() * *dz, g)).collect()
    }

    /// The gripper 0.1 m up over the channel's middle (y = 0), the end
    /// hanging (0.04, 0, -0.04) m from it, 45 degrees down along +x.
    fn middle(spread: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        hangs(Vector3::new(0.05, 0.0, 0.1), Vector3::new(0.04, 0.0, -0.04), spread)
    }

    /// What `variant` makes of the approach onto the floor F1 of particles
    /// held at `hangs`, the gripper at `rotation`, the environment's noise
    /// `noise`.
    fn onto_floor(
        hangs: &[(Vector3<f64>, Vector3<f64>)],
        rotation: UnitQuaternion<f64>,
        noise: &PoseNoise,
        variant: fn(&Scene, &Candidate, &Held<'_>) -> Vec<Candidate>,
    ) -> Vec<Candidate> {
        let scene = u_channel();
        let end = Point3::from(hangs[0].0);
        let down = candidates(&scene, &ContactState::free(CablePrimitive::StartVertex), &end, 0.06)
            .into_iter()
            .find(|c| c.target.as_deref() == Some("F1") && c.press.is_none())
            .expect("an approach onto F1");
        let held = Held {
            hangs,
            tangent: (hangs[0].0 - hangs[0].1).normalize(),
            rotation,
            noise,
            level: 1.0,
            grip_angle_sd_deg: 3.0,
            mu_max: 0.5,
            increment: 1e-3,
        };
        variant(&scene, &down, &held)
    }

    /// The steepened variants of the approach onto the floor F1.
    fn turned_with(
        hangs: &[(Vector3<f64>, Vector3<f64>)],
        rotation: UnitQuaternion<f64>,
        noise: &PoseNoise,
    ) -> Vec<Candidate> {
        onto_floor(hangs, rotation, noise, steepened)
    }

    fn turned(hangs: &[(Vector3<f64>, Vector3<f64>)]) -> Vec<Candidate> {
        turned_with(hangs, UnitQuaternion::identity(), &QUIET)
    }

    fn orientation(c: &Candidate) -> UnitQuaternion<f64> {
        let [w, i, j, k] = c.step.orientation.expect("an orientation");
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k))
    }

    /// The angle below the horizontal of `v`, degrees.
    fn down_deg(v: &Vector3<f64>) -> f64 {
        (-v.z).atan2(v.xy().norm()).to_degrees()
    }

    #[test]
    fn the_gripper_sphere_meets_the_wall_tops() {
        let scene = u_channel();
        // Over the middle the 15 mm sphere meets both tops' inner edges
        // (y = +-0.012, z = 0.035) at z = 0.035 + sqrt(15^2 - 12^2) mm.
        let down = -Vector3::z();
        let t = gripper_travel(&scene, &Point3::new(0.05, 0.0, 0.1), &down, 0.2).expect("meets");
        assert!((t - (0.1 - 0.044)).abs() < 1e-5, "{t}");
        // 2 mm inside the right wall: 0.035 + sqrt(15^2 - 2^2) mm.
        let t = gripper_travel(&scene, &Point3::new(0.05, -0.01, 0.1), &down, 0.2).expect("meets");
        assert!((t - (0.1 - 0.035 - (0.015f64.powi(2) - 0.002f64.powi(2)).sqrt())).abs() < 1e-5, "{t}");
        // Not within a reach that ends above them.
        assert!(gripper_travel(&scene, &Point3::new(0.05, 0.0, 0.1), &down, 0.05).is_none());
    }

    #[test]
    fn the_turn_leaves_three_sd_of_clearance() {
        // The end lands 47.5 mm down (floor 0.01 plus the 2.5 mm radius
        // under 0.06), the gripper meets the walls at 56 mm: 8.5 mm of
        // clearance. At 4 mm sd, 3.5 mm are missing: sin(45 + theta) =
        // sin 45 + 3.5 / 56.57 at theta = 5.26 degrees, so the 3 degree
        // steps turn 6.
        let c = turned(&middle(0.004));
        assert_eq!(c.len(), 3, "the turned approach and its two presses");
        let hang = orientation(&c[0]) * Vector3::new(0.04, 0.0, -0.04);
        assert!(hang.y.abs() < 1e-12 && (down_deg(&hang) - 51.0).abs() < 1e-9, "{hang}");
        assert!(c.iter().all(|v| v.step.orientation == c[0].step.orientation));
        // Turned over half of what the lowest end has left: 43.5 mm to the
        // floor less its 3.94 mm swing (the hang (0.04, 0, -0.044) turned
        // 6 degrees), 19.8 mm, in whole mm. The guard watches throughout.
        assert_eq!(c[0].step.turn_distance_m, Some(0.020));
        assert_eq!(c[0].step.min_distance_m, 0.0);
        assert!(c[1].press.is_some() && c[2].press.is_some());
        // The environment's translation moves the floor and the wall tops
        // alike: the same turn.
        let shifted = PoseNoise { translation_sd: [0.003, 0.003, 0.001], rotation_sd_deg: [0.0; 3] };
        let same = turned_with(&middle(0.004), UnitQuaternion::identity(), &shifted);
        assert_eq!(same[0].step.orientation, c[0].step.orientation);
        // Its tilt by 3 degrees sd about y, at the 56.6 mm hang, adds
        // 0.04 x 0.0524 = 2.1 mm sd along z: sqrt(4^2 + 2.1^2) = 4.52 mm,
        // 5.05 mm missing, sin(45 + theta) = sin 45 + 5.05 / 56.57, theta
        // = 7.7: 9 degrees.
        let tilted = PoseNoise { translation_sd: [0.0; 3], rotation_sd_deg: [0.0, 3.0, 0.0] };
        let more = turned_with(&middle(0.004), UnitQuaternion::identity(), &tilted);
        let hang = orientation(&more[0]) * Vector3::new(0.04, 0.0, -0.04);
        assert!((down_deg(&hang) - 54.0).abs() < 1e-9, "{hang}");
    }

    #[test]
    fn the_turn_is_about_the_world_axis_across_the_hang() {
        // The task's start orientation (roll 0, pitch 45, yaw 20 degrees):
        // the gripper's +x, the tangent to the end, 45 degrees down and 20
        // degrees left of +x. The gripper over the right wall's top
        // (meeting it at 50 mm) so that the end lands mid-floor at 47.5 mm:
        // 2.5 mm of clearance, 9.5 mm missing at 4 mm sd. sin(45 + theta)
        // >= sin 45 + 9.5 / 56.57 first at 18 degrees (the tangent then
        // 27 degrees from the floor's normal, outside atan 0.5 = 26.6).
        let q0 = UnitQuaternion::from_euler_angles(0.0, 45f64.to_radians(), 20f64.to_radians());
        let hang = q0 * Vector3::new(0.04 * 2f64.sqrt(), 0.0, 0.0);
        let g = Vector3::new(0.05, -hang.y, 0.1);
        let c = turned_with(&hangs(g, hang, 0.004), q0, &QUIET);
        let x = orientation(&c[0]) * Vector3::x();
        assert!((down_deg(&x) - 63.0).abs() < 1e-9, "{x}");
        assert!((x.y.atan2(x.x).to_degrees() - 20.0).abs() < 1e-9, "turned in its own vertical plane: {x}");
    }

    #[test]
    fn the_turn_stops_at_the_friction_cone() {
        // At 10 mm sd, 21.5 mm are missing: more than the turn can give. It
        // stops at the last step whose tangent is outside the cone,
        // atan(0.5) = 26.6 degrees from the floor's normal: 63 down.
        let c = turned(&middle(0.01));
        let hang = orientation(&c[0]) * Vector3::new(0.04, 0.0, -0.04);
        assert!((down_deg(&hang) - 63.0).abs() < 1e-9, "{hang}");
    }

    #[test]
    fn a_clear_gripper_keeps_its_orientation() {
        // At 2 mm sd, 3 sd (6 mm) are inside the 8.5 mm of clearance.
        assert!(turned(&middle(0.002)).is_empty());
    }

    #[test]
    fn no_turn_without_room_to_turn_before_the_landing() {
        // The gripper 41.5 mm lower: the ends 6, 10 and 2 mm above the
        // floor, the clearance still 8.5 mm, the turn 6 degrees; its
        // 3.9 mm swing would bring the lowest end down before it is done.
        let low = hangs(Vector3::new(0.05, 0.0, 0.0585), Vector3::new(0.04, 0.0, -0.04), 0.004);
        assert!(turned(&low).is_empty());
    }

    /// The centred variants of the approach onto the floor F1, the
    /// gripper unturned.
    fn swung_with(hangs: &[(Vector3<f64>, Vector3<f64>)], noise: &PoseNoise) -> Vec<Candidate> {
        onto_floor(hangs, UnitQuaternion::identity(), noise, centred)
    }

    #[test]
    fn an_end_landing_by_the_floors_border_is_swung_toward_its_middle() {
        // The gripper over the right wall's inner edge (y = -0.01), the end
        // hanging (0.04, 0.019, -0.04) from it: it lands at y = 0.009, 0.5
        // mm inside the floor's free stretch (|y| <= 0.012 - 0.0025), 18.5
        // mm from the other side. Across the channel (y, the narrowest
        // width) the environment's 3 mm sd puts 3 sd at 9 mm, less than
        // half the width (9.5 mm): the end is to go 8.5 mm toward -y. Its
        // horizontal arm, 44.28 mm at 25.41 degrees from +x, then meets y
        // = 10.5 mm at 13.72 degrees: a turn of 11.69 about the vertical,
        // 12 in the grip's 3-degree steps.
        let g = Vector3::new(0.05, -0.01, 0.1);
        let hangs: Vec<_> =
            (0..3).map(|k| (g + Vector3::new(0.04, 0.019, -0.04 - 0.002 * k as f64), g)).collect();
        let noise = PoseNoise { translation_sd: [0.003, 0.003, 0.001], rotation_sd_deg: [0.0; 3] };
        let c = swung_with(&hangs, &noise);
        assert_eq!(c.len(), 3, "the swung approach and its two presses");
        let q = orientation(&c[0]);
        assert!((q.angle().to_degrees() - 12.0).abs() < 1e-9, "{}", q.angle().to_degrees());
        let end = g + q * Vector3::new(0.04, 0.019, -0.04);
        let r = 0.04f64.hypot(0.019);
        let expected = r * (0.019f64.atan2(0.04) - 12f64.to_radians()).sin() - 0.01;
        assert!((end.y - expected).abs() < 1e-4, "{} {expected}", end.y);
        assert!((end.z - 0.06).abs() < 1e-12, "about the vertical through the gripper: {end}");
        // Without the environment's spread the border is not at risk.
        assert!(swung_with(&hangs, &QUIET).is_empty());
        // Landing mid-floor already: no swing.
        let mid: Vec<_> =
            (0..3).map(|k| (g + Vector3::new(0.04, 0.01, -0.04 - 0.002 * k as f64), g)).collect();
        assert!(swung_with(&mid, &noise).is_empty());
    }
}
