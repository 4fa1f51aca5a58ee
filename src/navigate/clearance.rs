//! What a gripper collision tells the robot about its world (issue 13).
//!
//! The gripper is a sphere of [`GRIPPER_RADIUS`] about the grip point
//! (DESIGN §4). A motion stops on a gripper collision when its next
//! increment would take the sphere into the environment: the gripper was
//! free where it stopped and would not have been an increment on. The
//! nominal model says how far the surface it met (the one the increment
//! closes on first) should have been from there, and along which normal
//! `n`; so the collision measures how far the world's environment (the
//! model's, moved rigidly) has come toward the gripper along `n`: the
//! model's clearance there, less half the share of the increment along
//! `n` ([`Encroachment`]; it may be negative, an environment farther than
//! the model has it). It measures one component of the move. At another
//! surface whose normal `n'` is close to `n`, the move brings it closer by
//! the measured depth times `n · n'`, and the components across `n`, not
//! measured, change that by at most `|n' - n|` times the move's size;
//! the measurement is used only where that stays within an increment (the
//! move's size taken at 3 sd of the environment's pose noise at the
//! gripper). Elsewhere (a wall facing the other way, the side of the
//! piece it met) it says nothing certain: used there as a translation
//! along `n`, it left out approaches onto u_channel's other wall, whose
//! normal is 47 degrees off. The environment's rotation, zero on
//! average, is not modelled.
//!
//! Every link whose gripper path would then meet the environment is left
//! out of the policy for the rest of the trial, as a recovery's blame is:
//! in a fixed world it would stop as the one that collided did. Links are
//! checked as the collision is seen, each from where the robot runs its
//! source node's links (a free node's home, else where the gripper stood
//! at that node, else its particles' mean), and again from where the
//! gripper is when the policy chooses one. A link's gripper path is a
//! straight line along its direction to its expected stop (its
//! particles' mean travel; the grip point moves straight while the
//! gripper turns), then its press, if it has one, along the press's
//! direction for its length. The gripper is free where the path starts
//! when it stands there, or has stood there in this world; a depth that
//! would put it inside there is cut to what leaves it free (from a
//! particles' mean, the cut is an assumption).
//!
//! On u_channel at level 1 the pushes that line the end up with the bore
//! pivot the held end down and take the gripper to within a millimetre or
//! two of the channel's walls; where the channel sits higher under the
//! gripper (its tilt, the grip's), every such pivot met the walls in
//! turn, four links and three recoveries, while the push that keeps the
//! gripper higher stayed in the net unchosen.

use nalgebra::{Matrix3, Point3, Unit, Vector3};

use super::policy::Policy;
use super::run::{Drive, Trial};
use crate::net::approach::{rotation_covariance, SPREAD_SD};
use crate::net::Net;
use crate::scene::{Scene, GRIPPER_RADIUS};
use crate::sim::{Environment, Proximity};

/// How far the world's environment has come toward the gripper along
/// `normal` where a gripper collision measured it (module
/// docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Encroachment {
    /// The normal of the surface the gripper met
    /// (pointing out of the environment, toward the gripper).
    pub normal: Unit<Vector3<f64>>,
    /// How far the environment came along `normal`, m (negative: it is
    /// farther than the model has it).
    pub depth: f64,
    /// How far a surface's normal may be from `normal`, as the length of
    /// their difference, for the measurement to hold there (module docs).
    pub aligned_within: f64,
}

/// What a gripper that met the environment at `at` (its last free pose's
/// grip point, world frame), with at most `increment` (m) still to go
/// along unit `heading`, measures of the world whose environment moves by
/// `covariance` (m², at `at`): None when no surface of the model is within
/// [`SPREAD_SD`] sd of that move of the gripper, or the move measured is
/// beyond that (the gripper met something the model does not have).
pub fn encroachment(
    scene: &Scene,
    at: &Point3<f64>,
    heading: &Vector3<f64>,
    increment: f64,
    covariance: &Matrix3<f64>,
) -> Option<Encroachment> {
    let reach = SPREAD_SD * covariance.trace().max(0.0).sqrt();
    let mut near = Vec::new();
    scene.point_proximity(at, GRIPPER_RADIUS + reach, &mut near);
    // Free here, met an increment on: the increment closes the gap to a
    // surface by its share along the normal (a push along a wall's top
    // barely does), and the surface met is the one it closes on first.
    let closing = |q: &Proximity| increment * (-heading.dot(&q.normal)).max(0.0);
    let met = near.iter().min_by(|a, b| (a.distance - closing(a)).total_cmp(&(b.distance - closing(b))))?;
    let normal = Unit::try_new(met.normal, 1e-12)?;
    let depth = met.distance - GRIPPER_RADIUS - 0.5 * closing(met);
    let sd = (normal.transpose() * covariance * normal.into_inner())[(0, 0)].max(0.0).sqrt();
    // The move's components across `normal` are not measured: at a
    // surface whose normal differs by `d` (the difference's length) they
    // change the prediction by up to `d` times the move's size, at most
    // `reach` (3 sd of it), which is to stay within an increment.
    let aligned_within = increment / reach.max(f64::MIN_POSITIVE);
    (depth.abs() <= SPREAD_SD * sd).then_some(Encroachment { normal, depth, aligned_within })
}

/// Whether the gripper, moved from `from` along unit `direction` for
/// `length` m, meets the surfaces `e` measured, moved as it says (the depth
/// cut to leave the gripper free at `from`, module docs), looking at
/// least every `step` m.
pub fn path_collides(
    scene: &Scene,
    e: &Encroachment,
    from: &Point3<f64>,
    direction: &Vector3<f64>,
    length: f64,
    step: f64,
) -> bool {
    let mut near = Vec::new();
    let facing = |q: &Proximity| q.normal.dot(&e.normal);
    let aligned = |q: &Proximity| (q.normal - e.normal.into_inner()).norm() <= e.aligned_within;
    scene.point_proximity(from, GRIPPER_RADIUS + e.depth.abs(), &mut near);
    let depth = near
        .iter()
        .filter(|q| aligned(q) && facing(q) * e.depth > 0.0)
        .map(|q| (q.distance - GRIPPER_RADIUS) / facing(q) - FREE_MARGIN * e.depth.signum())
        .fold(e.depth, |d, cut| if e.depth > 0.0 { d.min(cut) } else { d.max(cut) });
    let mut s = 0.0_f64;
    loop {
        // The path's end is looked at too: it is where a path that comes
        // closer comes closest.
        let t = s.min(length);
        let p = from + direction * t;
        // No surface comes closer than the whole depth: far from all of
        // them, the path may skip ahead by the free distance.
        let free = scene.distance(&p) - GRIPPER_RADIUS - depth.abs();
        if free > step {
            s += free;
        } else {
            near.clear();
            scene.point_proximity(&p, GRIPPER_RADIUS + depth.abs(), &mut near);
            if near.iter().any(|q| aligned(q) && q.distance - GRIPPER_RADIUS - depth * facing(q) <= 0.0) {
                return true;
            }
            s += step;
        }
        if t >= length {
            return false;
        }
    }
}

/// How far inside its free start a depth cut to leave it free keeps the
/// surfaces, m (a micrometre: the start is not itself a collision).
const FREE_MARGIN: f64 = 1e-6;

/// Where `net`'s link `link` is expected to stop, m: its particles' mean
/// travel over all outcomes; None for a link no particle completed.
fn expected_stop(net: &Net, link: usize) -> Option<f64> {
    let l = &net.links[link];
    let reached: usize = l.outcomes.iter().map(|o| o.count).sum();
    (reached > 0)
        .then(|| l.outcomes.iter().map(|o| o.distance_mean * o.count as f64).sum::<f64>() / reached as f64)
}

/// The mean gripper position of `net`'s node `node`'s particles, m.
fn particles_grip(net: &Net, node: usize) -> Option<Point3<f64>> {
    let particles = &net.nodes[node].particles;
    let n = particles.len();
    (n > 0).then(|| {
        Point3::from(
            particles.iter().map(|p| Vector3::from(p.gripper.position)).sum::<Vector3<f64>>() / n as f64,
        )
    })
}

/// Whether `net`'s link `link`, run with the gripper at `from`, meets the
/// environment of `scene` moved as any of `known` says on its way to its
/// expected stop (module docs).
pub fn link_collides(
    scene: &Scene,
    net: &Net,
    link: usize,
    from: &Point3<f64>,
    known: &[Encroachment],
    step: f64,
) -> bool {
    let Some(direction) = Unit::try_new(Vector3::from(net.links[link].step.direction), 1e-12) else {
        return false;
    };
    let Some(stop) = expected_stop(net, link) else { return false };
    let end = from + direction.into_inner() * stop;
    // A press goes on from the stop, along its own direction.
    let press = net.links[link].press.as_ref().and_then(|p| {
        let d = Unit::try_new(Vector3::from(p.direction), 1e-12)?;
        Some((d, p.fixed_distance_m.unwrap_or(p.max_distance_m)))
    });
    known.iter().any(|e| {
        path_collides(scene, e, from, &direction, stop, step)
            || press.is_some_and(|(d, length)| path_collides(scene, e, &end, &d, length, step))
    })
}

impl Trial<'_, '_> {
    /// After link `link`'s gripper met the environment: what it tells
    /// (module docs) joins what the trial knows, and the links that would
    /// meet it too are left out of the policy, each run from where the
    /// robot runs its source node's links: a free node's home
    /// (`Trial::home`), else where the gripper stood at that node since the
    /// start last moved, else its particles' mean. A collision the
    /// model cannot explain by a move of the environment within
    /// [`SPREAD_SD`] sd of its pose noise at the level (its translation,
    /// and its rotation at the gripper's lever arm from the scene's
    /// origin) teaches nothing.
    pub(super) fn learn_from_collision(&self, s: &mut Drive, link: usize) {
        let scene = self.source.nominal();
        let at = Point3::from(self.pw.gripper_pose().translation.vector);
        let noise = &scene.uncertainty().environment;
        let translation = Vector3::from(noise.translation_sd) * self.level;
        let covariance = Matrix3::from_diagonal(&translation.component_mul(&translation))
            + rotation_covariance(noise, self.level, &at.coords);
        let net = self.nav.net;
        let Some(heading) = Unit::try_new(Vector3::from(net.links[link].step.direction), 1e-12) else {
            return;
        };
        let Some(e) = encroachment(scene, &at, &heading, self.guard.increment, &covariance) else { return };
        s.encroachments.push(e);
        let mut changed = false;
        for l in 0..net.links.len() {
            let source = net.links[l].source;
            let home = self.home(source).map(|(h, _)| Point3::from(h.translation.vector));
            let Some(from) =
                home.or_else(|| s.stood.get(&source).copied()).or_else(|| particles_grip(net, source))
            else {
                continue;
            };
            if !s.banned[l] && link_collides(scene, net, l, &from, &[e], self.guard.increment) {
                s.banned[l] = true;
                changed = true;
            }
        }
        if changed {
            s.replanned = Some(Policy::without(net, self.nav.policy.horizon, &s.banned));
        }
    }

    /// Whether link `link`, run from `from` (where the gripper is, or the
    /// pose it returns to first), would meet the environment as the
    /// trial's gripper collisions have shown it: then it is left out.
    pub(super) fn leave_out_if_colliding(&self, s: &mut Drive, link: usize, from: &Point3<f64>) -> bool {
        let net = self.nav.net;
        let collides = !s.encroachments.is_empty()
            && link_collides(self.source.nominal(), net, link, from, &s.encroachments, self.guard.increment);
        if collides {
            s.banned[link] = true;
            s.replanned = Some(Policy::without(net, self.nav.policy.horizon, &s.banned));
        }
        collides
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u_channel() -> Scene {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        Scene::load(&root.join("scenes/u_channel/scene.toml")).expect("a shipped scene")
    }

    /// 2 mm sd along each axis: 6 mm at 3 sd.
    fn two_mm() -> Matrix3<f64> {
        Matrix3::identity() * 4e-6
    }

    /// Over the right wall's top (y -0.022..-0.012, z = 0.035), in its
    /// middle: the gripper at `z` meets that face first.
    fn over_right_wall(x: f64, z: f64) -> Point3<f64> {
        Point3::new(x, -0.017, z)
    }

    /// The gripper stopped 2 mm above where the model has the wall's top
    /// touch it (17 mm up), going along the wall: the wall came 2 mm up.
    fn measured() -> Encroachment {
        let scene = u_channel();
        encroachment(&scene, &over_right_wall(0.1, 0.052), &Vector3::x(), 1e-3, &two_mm())
            .expect("a measurement")
    }

    #[test]
    fn a_collision_measures_the_clearance_the_model_left() {
        let e = measured();
        assert!((e.depth - 0.002).abs() < 1e-9, "{}", e.depth);
        assert!((e.normal.into_inner() - Vector3::z()).norm() < 1e-9);
        // Coming down onto the face, the last increment closes half a
        // millimetre of the gap on average.
        let scene = u_channel();
        let down =
            encroachment(&scene, &over_right_wall(0.1, 0.052), &-Vector3::z(), 1e-3, &two_mm()).unwrap();
        assert!((down.depth - 0.0015).abs() < 1e-9, "{}", down.depth);
        // More than 3 sd of the noise along the normal: not the model's
        // environment moved.
        let tight = Matrix3::identity() * 1e-7;
        assert_eq!(encroachment(&scene, &over_right_wall(0.1, 0.052), &Vector3::x(), 1e-3, &tight), None);
    }

    /// A path from 25 mm over the right wall's top at x = 0.05 down to
    /// `end_z` at x = 0.15.
    fn descends_to(scene: &Scene, e: &Encroachment, y: f64, end_z: f64) -> bool {
        let from = Point3::new(0.05, y, 0.060);
        let to = Point3::new(0.15, y, end_z);
        let d = to - from;
        path_collides(scene, e, &from, &d.normalize(), d.norm(), 1e-3)
    }

    #[test]
    fn a_path_meets_the_wall_where_it_comes_closer_than_the_measured_move() {
        let scene = u_channel();
        let e = measured();
        // 1.5 mm of the model's clearance at the path's end, the wall 2 mm
        // up: it meets it; 2.5 mm: it passes.
        assert!(descends_to(&scene, &e, -0.017, 0.0515));
        assert!(!descends_to(&scene, &e, -0.017, 0.0525));
        // The left wall (y 0.012..0.022) at the same height: its top faces
        // the same way, and comes as close.
        assert!(descends_to(&scene, &e, 0.017, 0.0515));
    }

    #[test]
    fn a_face_turned_from_the_measured_one_is_not_what_was_measured() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::load(&root.join("scenes/paper_block/scene.toml")).expect("a shipped scene");
        // Met 2 mm short of the floor F1 (z = 0, facing +z), going along it.
        let e = encroachment(&scene, &Point3::new(0.0, -0.05, 0.017), &Vector3::x(), 1e-3, &two_mm())
            .expect("a measurement");
        assert!((e.depth - 0.002).abs() < 1e-9, "{}", e.depth);
        // The ramp F2 rises 15 degrees from x = 0.05: its normal is 15
        // degrees off, where the move's unmeasured components could change
        // the prediction by 2 sin(7.5 deg) of the move's 3-sd size (10 mm),
        // 2.7 mm. Down its normal to 1.5 mm of the model's clearance, which
        // a 2 mm move along F1's normal would take to -0.4 mm: not known.
        let n = Vector3::new(-(15f64.to_radians().sin()), 0.0, 15f64.to_radians().cos());
        let on_ramp = Point3::new(0.075, -0.05, 0.025 * 15f64.to_radians().tan());
        let end = on_ramp + n * (GRIPPER_RADIUS + 0.0015);
        assert!((scene.distance(&end) - GRIPPER_RADIUS - 0.0015).abs() < 1e-9);
        assert!(!path_collides(&scene, &e, &(end + n * 0.01), &-n, 0.01, 1e-3));
    }

    #[test]
    fn a_path_shorter_than_a_step_is_looked_at_at_its_end() {
        let scene = u_channel();
        let e = measured();
        // 2.5 mm of the model's clearance, 0.8 mm down: 1.7 mm left, the
        // wall 2 mm up (helper-16's case).
        let from = over_right_wall(0.1, 0.0525);
        assert!(path_collides(&scene, &e, &from, &-Vector3::z(), 0.0008, 1e-3));
    }

    #[test]
    fn the_move_is_cut_to_leave_the_gripper_free_where_it_starts() {
        let scene = u_channel();
        let e = measured();
        // The gripper stands free 1.5 mm above the model's wall top: the
        // wall came at most that far here, so along the wall it passes,
        // and half a millimetre down it meets it.
        let from = over_right_wall(0.05, 0.0515);
        assert!(!path_collides(&scene, &e, &from, &Vector3::x(), 0.1, 1e-3));
        let down = Vector3::new(0.1, 0.0, -0.0005);
        assert!(path_collides(&scene, &e, &from, &down.normalize(), down.norm(), 1e-3));
    }
}
