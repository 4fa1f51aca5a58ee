//! Steepened approaches (issue 13): an approach from a free node with the
//! held end turned toward the face, where the gripper would otherwise come
//! too close to the environment when the end lands.
//!
//! A cable held at a slant hangs its end ahead of the gripper along the
//! approach by `L sin(alpha)`, `L` the hang's length and `alpha` its angle
//! below the plane across the approach. Where the end lands on a face
//! sunk between walls (a channel's floor), the gripper sphere is then only
//! a few millimetres above the walls' tops in the model. In the worlds
//! whose end hangs higher (rest curvature, a tilted grip, a lower face) the
//! gripper meets the wall before the end meets the face, and no shift
//! across the approach helps: the face's stretch is the same few
//! millimetres.
//!
//! Turning the gripper so that the hang turns toward the approach by
//! `theta` brings the end `L (sin(alpha + theta) - sin(alpha))` further
//! ahead. The turn asked for is the one that leaves the gripper
//! [`SPREAD_SD`] sd of the end's spread along the approach (the particles'
//! hang plus the environment's pose noise) clear of the environment where
//! the representative end lands. Its limit is the friction cone: an end
//! pushed along the cable onto a face slides aside, rather than jamming,
//! while the cable is more than `atan(mu)` from the face's normal, `mu` the
//! largest friction coefficient the level samples.
//!
//! The turn is made during the first part of the approach, while every
//! particle's end is still clear of the face, at most a cable radius of the
//! end's swing per guarded-move increment.

use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};

use super::candidates::{presses, Candidate};
use crate::contact::TransitionClass;
use crate::scene::{PoseNoise, Scene, GRIPPER_RADIUS};

/// The gripper's clearance asked for, in sd of the end's spread along the
/// approach (3 sd: 0.1 % of normal draws hang further up).
pub const SPREAD_SD: f64 = 3.0;

/// The covariance of where a held end is relative to the environment, m²:
/// the particles' hang from the gripper (`hangs`: (end, gripper), world
/// frame), built at level `built` and scaled to level `x` (linearly in sd),
/// plus the environment's translation and its rotation times the end's
/// lever arm from the scene's origin, at level `x`.
pub fn end_spread(
    hangs: &[(Vector3<f64>, Vector3<f64>)],
    noise: &PoseNoise,
    x: f64,
    built: f64,
) -> Matrix3<f64> {
    let n = hangs.len().max(1) as f64;
    let mean_end = hangs.iter().map(|(e, _)| e).sum::<Vector3<f64>>() / n;
    let mean_hang = hangs.iter().map(|(e, g)| e - g).sum::<Vector3<f64>>() / n;
    let scale = if built > 0.0 { (x / built).powi(2) } else { 1.0 };
    let mut cov = Matrix3::zeros();
    for (e, g) in hangs {
        let v = (e - g) - mean_hang;
        cov += v * v.transpose() * (scale / (n - 1.0).max(1.0));
    }
    let translation = Vector3::from(noise.translation_sd) * x;
    let rotation = Vector3::from(noise.rotation_sd_deg).map(f64::to_radians) * x;
    cov += Matrix3::from_diagonal(&translation.component_mul(&translation));
    let arm = mean_end.cross_matrix();
    cov + arm * Matrix3::from_diagonal(&rotation.component_mul(&rotation)) * arm.transpose()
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

/// A free node's particles as the steepening needs them.
pub struct Held<'a> {
    /// Each particle's (end, gripper position), world frame, m; the
    /// representative first.
    pub hangs: &'a [(Vector3<f64>, Vector3<f64>)],
    /// The representative's gripper orientation.
    pub rotation: UnitQuaternion<f64>,
    /// The environment's pose noise at level 1, the level the particles
    /// were drawn at, and the largest friction coefficient it samples.
    pub noise: &'a PoseNoise,
    /// The level.
    pub level: f64,
    /// The largest mu the level samples.
    pub mu_max: f64,
    /// The guarded move's increment, m.
    pub increment: f64,
}

/// The steepened variant of approach `c` (an establishing move onto a face
/// from a free node) with its presses, or nothing where the gripper is
/// clear enough, the hang cannot turn further, or the end would not land
/// on the face (module docs).
pub fn steepened(scene: &Scene, c: &Candidate, held: &Held<'_>) -> Vec<Candidate> {
    steepening(scene, c, held)
        .map(|(q, theta, over)| {
            let mut step = c.step.clone();
            step.orientation = Some(quat(&q));
            step.orientation_words = format!("held end turned {theta:.0} deg toward the face");
            step.direction_words = format!("{}, end turned {theta:.0} deg down", c.step.direction_words);
            step.min_distance_m = over;
            let turned = Candidate { step, target: c.target.clone(), press: None };
            let pressed = presses(Vector3::from(c.step.direction))
                .into_iter()
                .map(|p| Candidate { press: Some(p), ..turned.clone() });
            std::iter::once(turned.clone()).chain(pressed).collect()
        })
        .unwrap_or_default()
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// The orientation, the turn (degrees) and the distance to turn over (m)
/// of [`steepened`].
fn steepening(scene: &Scene, c: &Candidate, held: &Held<'_>) -> Option<(UnitQuaternion<f64>, f64, f64)> {
    if c.press.is_some()
        || c.step.transition != Some(TransitionClass::Establishing)
        || c.step.orientation.is_some()
    {
        return None;
    }
    let face = scene.faces().iter().find(|f| Some(&f.name) == c.target.as_ref())?;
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
    let nearest = held.hangs.iter().map(|(e, _)| landing(e)).fold(f64::INFINITY, f64::min);
    let free = gripper_travel(scene, &Point3::from(*rep_grip), &d, land + c.step.max_distance_m)?;
    let sd = (d.transpose() * end_spread(held.hangs, held.noise, held.level, held.level) * d)[(0, 0)]
        .max(0.0)
        .sqrt();
    let needed = SPREAD_SD * sd - (free - land);
    if needed <= 0.0 {
        return None;
    }
    let n = held.hangs.len() as f64;
    let hang = held.hangs.iter().map(|(e, g)| e - g).sum::<Vector3<f64>>() / n;
    let length = hang.norm();
    let alpha = (hang.dot(&d) / length).clamp(-1.0, 1.0).asin();
    let steepest = std::f64::consts::FRAC_PI_2 - held.mu_max.atan();
    if alpha >= steepest {
        return None;
    }
    let turned_to = ((alpha.sin() + needed / length).min(1.0)).asin().min(steepest);
    let theta = turned_to - alpha;
    let swing = length * (turned_to.sin() - alpha.sin());
    let axis = nalgebra::Unit::try_new(hang.cross(&d), 1e-12)?;
    let turn = UnitQuaternion::from_axis_angle(&axis, theta);
    // The end must still land on the face.
    let end = Point3::from(rep_grip + turn * (rep_end - rep_grip));
    super::candidates::in_front_of(scene, scene.faces().iter().position(|f| f.name == face.name)?, &end)?;
    // Turn while every end is clear of the face, at most a radius of swing
    // per increment.
    let over = ((nearest - swing) / 2.0).max(swing * held.increment / radius);
    if over + swing >= nearest {
        return None;
    }
    // Whole millimetres, as program steps give distances (a hair under one
    // is that one).
    Some((turn * held.rotation, theta.to_degrees(), (over * 1e3 - 1e-6).ceil() / 1e3))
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

    /// The gripper 0.1 m up over the channel's middle (y = 0), the end
    /// hanging (0.04, 0, -0.04) m from it, 45 degrees down along +x; three
    /// particles, the end at the hang and `spread` (m) above and below.
    fn hangs(spread: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let g = Vector3::new(0.05, 0.0, 0.1);
        [0.0, spread, -spread].iter().map(|dz| (g + Vector3::new(0.04, 0.0, -0.04 + dz), g)).collect()
    }

    /// The steepened variants of the approach onto the floor F1.
    fn turned(scene: &Scene, hangs: &[(Vector3<f64>, Vector3<f64>)]) -> Vec<Candidate> {
        let end = Point3::from(hangs[0].0);
        let down = candidates(scene, &ContactState::free(CablePrimitive::StartVertex), &end, 0.06)
            .into_iter()
            .find(|c| c.target.as_deref() == Some("F1") && c.press.is_none())
            .expect("an approach onto F1");
        let held = Held {
            hangs,
            rotation: UnitQuaternion::identity(),
            noise: &QUIET,
            level: 1.0,
            mu_max: 0.5,
            increment: 1e-3,
        };
        steepened(scene, &down, &held)
    }

    /// The angle of the hang (0.04, 0, -0.04) below the horizontal once the
    /// gripper takes candidate `c`'s orientation, degrees.
    fn hang_angle(c: &Candidate) -> f64 {
        let [w, i, j, k] = c.step.orientation.expect("an orientation");
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k));
        let h = q * Vector3::new(0.04, 0.0, -0.04);
        assert!(h.y.abs() < 1e-12, "turned in its vertical plane: {h}");
        (-h.z).atan2(h.x).to_degrees()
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
        let scene = u_channel();
        // The end lands 47.5 mm down (floor 0.01 plus the 2.5 mm radius
        // under 0.06), the gripper meets the walls at 56 mm: 8.5 mm of
        // clearance. At 4 mm sd, 3.5 mm are missing: sin(45 + theta) =
        // sin 45 + 3.5 / 56.57, theta = 5.26 degrees.
        let c = turned(&scene, &hangs(0.004));
        assert_eq!(c.len(), 3, "the turned approach and its two presses");
        assert!((hang_angle(&c[0]) - 50.262).abs() < 0.01, "{}", hang_angle(&c[0]));
        assert!(c.iter().all(|v| v.step.orientation == c[0].step.orientation));
        // Turned over half of what the lowest end (43.5 mm) has left once
        // the turn has swung it 3.5 mm: 20 mm.
        assert!((c[0].step.min_distance_m - 0.020).abs() < 1e-12, "{}", c[0].step.min_distance_m);
        assert!(c[1].press.is_some() && c[2].press.is_some());
    }

    #[test]
    fn the_turn_stops_at_the_friction_cone() {
        // At 10 mm sd, 21.5 mm are missing: more than the turn can give. It
        // stops where the cable is atan(0.5) from the floor's normal,
        // 63.43 degrees down.
        let c = turned(&u_channel(), &hangs(0.01));
        assert!((hang_angle(&c[0]) - 63.435).abs() < 0.01, "{}", hang_angle(&c[0]));
    }

    #[test]
    fn a_clear_gripper_keeps_its_orientation() {
        // At 2 mm sd, 3 sd (6 mm) are inside the 8.5 mm of clearance.
        assert!(turned(&u_channel(), &hangs(0.002)).is_empty());
    }
}
