//! Touch-down search (issue 13): an approach from a free node that met
//! nothing where its face should be, and left the net doing so, is tried
//! again from beside the node's pose, once on either side.
//!
//! A free cable is guided by nothing, so where its end comes down depends
//! on where it hangs from the gripper and where the environment is. Both
//! are uncertain. An approach whose gripper met the environment before the
//! end met anything (`gripper_collision`), or that ran its whole reach
//! (`max_distance`) where the net has no such outcome, passed beside the
//! face it aimed at in a way the net does not know. In a fixed world it
//! would do the same again from the same pose. A robot integrator's answer
//! is a search: come down again a little to one side, then to the other.
//! (A miss the net has among the link's outcomes is the policy's to weigh,
//! and it was planned for.)
//!
//! The side-to-side axis is the one across the approach on which the end's
//! place relative to the environment spreads most: the node's particles'
//! hang from the gripper plus the environment's pose noise, at the trial's
//! level. Along it, the aimed face leaves the end's centre a free stretch
//! on either side of where the end would land in the model (to the face's
//! border, holes included, less the cable's radius). An end that passed
//! one border lands when shifted back by that border's stretch, as long as
//! it passed it by less than the stretch. The first retry assumes the
//! nearer border was passed, the second the farther one. A border more
//! than [`PASSED_SD`] sd away was not passed: that side is not tried.
//!
//! An approach from the start that ran its whole reach, or whose gripper
//! met the environment, may also have found the end on the face all
//! along: the start check (`Trial::start_on_face`) comes first, and moves
//! the start back off the face where it was so.

use nalgebra::{Isometry3, Matrix3, Point3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};

use super::belief::DISTANCE_RESOLUTION;
use super::policy::Policy;
use super::recover::{end_free, end_touches_nothing, StillStep, RETREAT_UP};
use super::run::{words, wrench_of, Drive, Trial};
use super::sense::Seen;
use super::NavigateError;
use crate::dlo::CableEnd;
use crate::exec::motion::Risk;
use crate::net::approach::{end_spread, landing_stretch};
use crate::scene::PoseNoise;
use crate::sim::StepStatus;
use crate::skills::{MotionPrimitive, MoveStatus, Slope};

/// How far out, in sd of the end's spread along the search's axis, an end
/// may have landed: a border farther than this from the model's landing
/// point was not passed (3 sd: 0.3 % of normal draws lie beyond).
pub const PASSED_SD: f64 = 3.0;

/// What the start check ([`Trial::start_on_face`]) found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StartCheck {
    /// No plain approach from the start that met nothing (its reach run,
    /// or its gripper met the environment).
    NotApplicable,
    /// The end was free: the robot is back where the attempt began.
    Free,
    /// The end lay on the face: the start moved off it.
    Moved,
    /// The approach missed again from a moved start: the move is undone
    /// and the approach left out.
    Undone,
}

impl Trial<'_, '_> {
    /// Whether approach link `l`, having seen `seen`, left the net by
    /// meeting nothing (see the module docs).
    fn missed_out_of_net(&self, l: usize, seen: &Seen) -> bool {
        let net = self.nav.net;
        match seen.lost {
            Some(Risk::GripperCollision) => true,
            None => seen.missed && net.links[l].outcomes.iter().all(|o| !end_free(&net.nodes[o.target])),
            Some(_) => false,
        }
    }

    /// The retries' shifts for approach link `l` from a free node, in the
    /// order to try them (module docs): empty where the link's motion is
    /// tilted, it aims at no face, or the face leaves no stretch.
    pub(super) fn search_shifts(&self, l: usize) -> Vec<Vector3<f64>> {
        let net = self.nav.net;
        let link = &net.links[l];
        let scene = self.source.nominal();
        let face = link.aim.as_deref().and_then(|a| scene.faces().iter().find(|f| f.name == a));
        let (Some(face), Slope::None) = (face, link.step.slope) else { return Vec::new() };
        let d = Vector3::from(link.step.direction).normalize();
        let end_of = |p: &crate::net::Particle| match self.task.grip.end {
            CableEnd::Start => p.nodes.first().copied(),
            CableEnd::End => p.nodes.last().copied(),
        };
        // A link that turns the gripper turns each hang with it (the
        // cable's held stretch as a rigid body: the turn is a few degrees).
        let target = link.step.primitive().and_then(|m| m.orientation);
        let hangs: Vec<(Vector3<f64>, Vector3<f64>)> = net.nodes[link.source]
            .particles
            .iter()
            .filter_map(|p| {
                let grip = p.gripper.to_isometry();
                let turn = target.map_or(UnitQuaternion::identity(), |q| q * grip.rotation.inverse());
                let g = grip.translation.vector;
                end_of(p).map(|e| (g + turn * (Vector3::from(e) - g), g))
            })
            .collect();
        let noise = &scene.uncertainty().environment;
        let Some((axis, sd)) = spread_axis(&hangs, noise, self.level, net.header.build.level, &d) else {
            return Vec::new();
        };
        let mean_end = hangs.iter().map(|(e, _)| e).sum::<Vector3<f64>>() / hangs.len() as f64;
        let radius = scene.cable().radius;
        // The centre's stretch to the border along u, at least a guarded
        // move's resolution (a landing at the border still has a side to
        // go back to); None past PASSED_SD.
        let stretch = |u: Vector3<f64>| {
            let s = landing_stretch(face, &Point3::from(mean_end), &d, &u)? - radius;
            (s <= PASSED_SD * sd).then_some(s.max(DISTANCE_RESOLUTION))
        };
        // Passed the border along +axis: shift back along -axis, and so on.
        let mut shifts: Vec<(f64, Vector3<f64>)> =
            [axis, -axis].into_iter().filter_map(|u| stretch(u).map(|s| (s, -u * s))).collect();
        shifts.sort_by(|a, b| a.0.total_cmp(&b.0));
        shifts.into_iter().map(|(_, v)| v).collect()
    }

    /// Runs the search after approach link `l` from free node `source`
    /// (whose links start from `home`), begun at gripper pose `began`, saw
    /// `first`: while the last attempt left the net by meeting nothing,
    /// back the way it came (unguarded) to where it began, to `home`
    /// shifted by the next of [`Trial::search_shifts`] (guarded, as every
    /// return), and the approach again from there.
    ///
    /// In the trace each attempt that is tried again is a `search` step
    /// (the last one is the caller's `link` step), each way back and
    /// shifted return a `return` step. When the last attempt still left
    /// the net, or a shifted return stops, the link and its press variants
    /// are left out of the policy (they never got to their press).
    /// Ok(Ok(Some(seen))): what the last attempt saw; Ok(Ok(None)) when the
    /// robot is back where it began with no reading to weigh: the start
    /// check ([`Trial::start_on_face`]) moved the start, or found the end
    /// free and there is no shift to try (the link is then left out);
    /// Ok(Err(cause)) when a way back or shifted return stopped (`retreat_failed`, `return_blocked`,
    /// `simulation_failed`).
    pub(super) fn touch_down_search(
        &mut self,
        s: &mut Drive,
        l: usize,
        score: f64,
        home: &Isometry3<f64>,
        began: &Isometry3<f64>,
        first: Seen,
    ) -> Result<Result<Option<Seen>, &'static str>, NavigateError> {
        if !self.missed_out_of_net(l, &first) {
            return Ok(Ok(Some(first)));
        }
        let net = self.nav.net;
        let link = &net.links[l];
        let shifts = self.search_shifts(l);
        // At the start, first whether the end lay on the face all along.
        let last_try = shifts.is_empty() || s.links_run >= self.opts.max_steps;
        let kind = if last_try { "link" } else { "search" };
        let checked = match self.start_on_face(s, l, kind, score, began, &first)? {
            Ok(StartCheck::Moved | StartCheck::Undone) => return Ok(Ok(None)),
            Ok(StartCheck::Free) => true,
            Ok(StartCheck::NotApplicable) => false,
            Err(cause) => return Ok(Err(cause)),
        };
        if checked && last_try {
            // Back at the start with nothing beside to try.
            self.ban_approach(s, l);
            return Ok(Ok(None));
        }
        let (mut seen, mut began) = (first, *began);
        for (k, shift) in shifts.iter().enumerate() {
            if !self.missed_out_of_net(l, &seen) || s.links_run >= self.opts.max_steps {
                break;
            }
            // The start check has recorded the first attempt and gone back.
            let back = if k == 0 && checked {
                Ok(())
            } else {
                let step = self.step_record("search", Some(l), words(net, l), score, &seen, &s.belief);
                self.record(step, &s.belief, &seen.true_wrench);
                let before = self.motion;
                let back = self.go_via(&[began]);
                let status = back.err().unwrap_or("returned").to_string();
                let motion = "back along the approach to where it began".to_string();
                self.record_at_rest("return", motion, status, self.motion - before, &s.belief);
                back
            };
            // The return translates only (`go_home`); the way back along
            // the approach has already restored the orientation it began at.
            let to =
                Isometry3::from_parts(Translation3::from(home.translation.vector + shift), home.rotation);
            let note = format!(
                ", shifted {:.1} mm across: touch-down search {} of {}",
                shift.norm() * 1e3,
                k + 1,
                shifts.len()
            );
            let returned = match back {
                Ok(()) => self.go_home(s, link.source, &to, &note)?,
                Err(cause) => Err(cause),
            };
            if let Err(cause) = returned {
                self.ban_approach(s, l);
                return Ok(Err(cause));
            }
            began = self.pw.gripper_pose();
            s.links_run += 1;
            seen = self.motion_of(&link.step, link.press.as_ref(), link.aim.as_deref())?;
        }
        if self.missed_out_of_net(l, &seen) {
            self.ban_approach(s, l);
        }
        Ok(Ok(Some(seen)))
    }

    /// Whether the end already lay on the face approach link `l` aims at
    /// when the link began at `began`, the start's pose, having missed
    /// (`seen`, see the module docs). A free start is the one node the
    /// robot did not reach by a guarded move, so nothing has checked it:
    /// in worlds where the face stands high or the cable hangs low the
    /// end rests on it from the start, and an approach onto it meets no
    /// change and runs its whole reach (paper_block B: 4 of 200 trials at
    /// level 1, 18 at level 2). The start's wrench does not tell: a
    /// resting end carries a few hundredths of a newton, within the
    /// sensor's noise in most of those worlds. Not only faces below: where
    /// the wall stands close the end lies against it from the start, and
    /// an approach onto it runs on until the gripper meets the wall
    /// (paper_block A, whose start hangs the end 13 mm from F4, a gap the
    /// wall's 3 sd at the gripper's lever arm exceeds: 6 of 200 trials at
    /// level 1, all of them gained when such approaches were checked too,
    /// and 13 more successes at level 2; B and u_channel the same).
    ///
    /// The check: the missed attempt is recorded (`kind`: a `search` step
    /// when the search goes on after it, else a `link` step), then back
    /// along the approach to `began` (unguarded, the way it came), then
    /// guarded back on along it by at most [`RETREAT_UP`]. A stop there
    /// with the end free after it is the end leaving the face: the robot
    /// goes on by the link's own mean landing distance (its intended
    /// outcome's), so the end hangs as high above the face as the net's
    /// particles did, and that pose becomes the start ([`Trial::start`]).
    /// Anything else: the end was free; the robot goes back down to
    /// `began` and the miss is the touch-down search's. The start moves
    /// once: when an approach checked here misses again from a moved start
    /// (moved here or by a retreat, `Trial::retreat_to_start`), what the
    /// end left was not the face below (paper_block B at level 2: an end
    /// resting against the wall F4, which a descent slides down). The move
    /// is undone and the approach left out.
    fn start_on_face(
        &mut self,
        s: &mut Drive,
        l: usize,
        kind: &'static str,
        score: f64,
        began: &Isometry3<f64>,
        seen: &Seen,
    ) -> Result<Result<StartCheck, &'static str>, NavigateError> {
        let net = self.nav.net;
        let link = &net.links[l];
        let d = Vector3::from(link.step.direction).normalize();
        let plain =
            link.step.slope == Slope::None && link.step.primitive().is_some_and(|m| m.orientation.is_none());
        let met_nothing = seen.lost.is_none() || seen.lost == Some(Risk::GripperCollision);
        if link.source != net.start || !plain || !met_nothing {
            return Ok(Ok(StartCheck::NotApplicable));
        }
        let step = self.step_record(kind, Some(l), words(net, l), score, seen, &s.belief);
        self.record(step, &s.belief, &seen.true_wrench);
        let before = self.motion;
        let back = self.go_via(&[*began]);
        let status = back.err().unwrap_or("returned").to_string();
        let motion = "back along the approach to where it began".to_string();
        self.record_at_rest("return", motion, status, self.motion - before, &s.belief);
        if let Err(cause) = back {
            return Ok(Err(cause));
        }
        let before = self.motion;
        if let Some(moved) = self.start_moved.take() {
            self.start_shift -= moved;
            self.ban_approach(s, l);
            let motion = format!(
                "start check: the approach missed again from the start moved {:.0} mm: the start is back",
                moved.norm() * 1e3
            );
            self.record_at_rest("start_check", motion, "undone".into(), 0.0, &s.belief);
            return Ok(Ok(StartCheck::Undone));
        }
        let lift = self.pw.guarded_move(&MotionPrimitive::guarded(-d, 0.0, RETREAT_UP), &self.guard)?;
        self.motion += lift.distance;
        self.counts += lift.counts;
        if lift.status == MoveStatus::SimulationFailed && lift.sim_status != StepStatus::GripperCollision {
            return Ok(Err("simulation_failed"));
        }
        let end = self.task.grip.end;
        let on_face = lift.status == MoveStatus::SituationChanged
            && !end_touches_nothing(&lift.start, end)
            && end_touches_nothing(&lift.situation, end);
        let mut motion = format!("start check: back along the approach, {:.0} mm at most", RETREAT_UP * 1e3);
        if on_face {
            // Lifted off the face: on by the landing distance, so the end
            // hangs where the particles' ends did above it.
            let landing = link
                .outcomes
                .iter()
                .find(|o| Some(o.target) == link.intended)
                .map_or(0.0, |o| o.distance_mean)
                .max(DISTANCE_RESOLUTION);
            let on = self.pw.guarded_move(&MotionPrimitive::guarded(-d, 0.0, landing), &self.guard)?;
            self.motion += on.distance;
            self.counts += on.counts;
            motion.push_str(&format!(
                "; the end left the face after {:.0} mm, on by the landing's {:.0} mm: the start",
                lift.distance * 1e3,
                on.distance * 1e3
            ));
            let moved = self.pw.gripper_pose().translation.vector - began.translation.vector;
            self.start_shift += moved;
            self.start_moved = Some(moved);
            self.new_start(s);
        } else if let Err(cause) = self.go_via(&[*began]) {
            return Ok(Err(cause));
        }
        let status = serde_json::to_value(lift.status).ok().and_then(|v| v.as_str().map(str::to_string));
        // The sensors read at rest where the check left the robot.
        let w = self.pw.settle().map(|r| wrench_of(&r)).unwrap_or_default();
        let travel = self.motion - before;
        let status = status.unwrap_or_default();
        let step = StillStep { kind: "start_check", motion, status, distance: lift.distance, travel };
        self.record_still(step, &w, &s.belief);
        Ok(Ok(if on_face { StartCheck::Moved } else { StartCheck::Free }))
    }

    /// Leaves link `l` and its press variants out of the policy.
    fn ban_approach(&self, s: &mut Drive, l: usize) {
        let nav = self.nav;
        s.banned[l] = true;
        nav.index.same_approach(l).iter().for_each(|&a| s.banned[a] = true);
        s.replanned = Some(Policy::without(nav.net, nav.policy.horizon, &s.banned));
    }
}

/// The unit axis across unit direction `d` on which the end's place
/// relative to the environment spreads most, its sign fixed so that its
/// largest component is positive, and the spread's sd along it, m; None
/// when that sd is below a guarded move's resolution. `hangs` are a node's particles' (end,
/// gripper) positions (world, m), from worlds of level `built`; their
/// spread is the cable's, scaled to level `x`. The environment's rigid
/// motion at level `x` adds its translation, and its rotation (about the
/// scene's origin) times the end's mean lever arm.
pub fn spread_axis(
    hangs: &[(Vector3<f64>, Vector3<f64>)],
    noise: &PoseNoise,
    x: f64,
    built: f64,
    d: &Vector3<f64>,
) -> Option<(Vector3<f64>, f64)> {
    if hangs.is_empty() {
        return None;
    }
    let cov = end_spread(hangs, noise, x, built);
    let across = Matrix3::identity() - d * d.transpose();
    let eigen = SymmetricEigen::new(across * cov * across);
    let k = eigen.eigenvalues.imax();
    let sd = eigen.eigenvalues[k].max(0.0).sqrt();
    if sd < DISTANCE_RESOLUTION {
        return None;
    }
    let mut axis: Vector3<f64> = eigen.eigenvectors.column(k).into();
    if axis[axis.iamax()] < 0.0 {
        axis = -axis;
    }
    Some((axis, sd))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Face;

    fn quiet() -> PoseNoise {
        PoseNoise { translation_sd: [0.0; 3], rotation_sd_deg: [0.0; 3] }
    }

    fn axis_of(
        hangs: &[(Vector3<f64>, Vector3<f64>)],
        noise: &PoseNoise,
        x: f64,
        built: f64,
        d: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        spread_axis(hangs, noise, x, built, d).map(|(axis, _)| axis)
    }

    fn shipped(name: &str) -> crate::scene::Scene {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        crate::scene::Scene::load(&root.join(format!("scenes/{name}/scene.toml"))).expect("a shipped scene")
    }

    fn face<'a>(scene: &'a crate::scene::Scene, name: &str) -> &'a Face {
        scene.faces().iter().find(|f| f.name == name).expect("the face")
    }

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) {
        assert!((a - b).norm() < 1e-9, "{a} against {b}");
    }

    #[test]
    fn the_cable_spread_sets_the_axis() {
        // Ends 4 mm either side in y (and 3 mm in z, along the approach).
        let g = Vector3::new(0.0, 0.0, 0.1);
        let hangs = [(Vector3::new(0.05, 0.004, 0.053), g), (Vector3::new(0.05, -0.004, 0.047), g)];
        close(&axis_of(&hangs, &quiet(), 1.0, 1.0, &-Vector3::z()).unwrap(), &Vector3::y());
        // Its sd: the sample sd of +-4 mm over two particles, 4 sqrt 2 mm;
        // at level 2 of worlds built at level 1, twice that.
        let sd = |x: f64| spread_axis(&hangs, &quiet(), x, 1.0, &-Vector3::z()).unwrap().1;
        assert!((sd(1.0) - 0.004 * 2f64.sqrt()).abs() < 1e-12 && (sd(2.0) - 2.0 * sd(1.0)).abs() < 1e-12);
        // Across +y only x and z remain: z.
        close(&axis_of(&hangs, &quiet(), 1.0, 1.0, &Vector3::y()).unwrap(), &Vector3::z());
        // Across a slanted approach in the y-z plane, (0, 1, 1) / sqrt 2,
        // the spread (0, 8, 6) mm keeps (0, 1, -1) / sqrt 2 times 1.4 mm.
        let d = Vector3::new(0.0, 1.0, 1.0).normalize();
        close(&axis_of(&hangs, &quiet(), 1.0, 1.0, &d).unwrap(), &Vector3::new(0.0, 1.0, -1.0).normalize());
    }

    #[test]
    fn the_environment_adds_its_translation_and_rotation() {
        let g = Vector3::new(0.0, 0.0, 0.1);
        // The cable's 1 mm in y, built at level 1, is 2 mm at level 2,
        // less than the translation's 3 x 2 mm in x.
        let hangs = [(Vector3::new(0.1, 0.0005, 0.05), g), (Vector3::new(0.1, -0.0005, 0.05), g)];
        let noise = PoseNoise { translation_sd: [0.003, 0.0, 0.001], rotation_sd_deg: [0.0; 3] };
        close(&axis_of(&hangs, &noise, 2.0, 1.0, &-Vector3::z()).unwrap(), &Vector3::x());
        // 2 degrees about z move an end 0.1 m out in x by 3.5 mm in y,
        // more than the translation's 3 mm in x.
        let one = [(Vector3::new(0.1, 0.0, 0.05), g)];
        let noise = PoseNoise { translation_sd: [0.003, 0.0, 0.0], rotation_sd_deg: [0.0, 0.0, 2.0] };
        close(&axis_of(&one, &noise, 1.0, 1.0, &-Vector3::z()).unwrap(), &Vector3::y());
        // Along the approach the spread does not count.
        let noise = PoseNoise { translation_sd: [0.0, 0.0, 0.003], rotation_sd_deg: [0.0; 3] };
        assert!(axis_of(&one, &noise, 1.0, 1.0, &-Vector3::z()).is_none());
    }

    #[test]
    fn the_stretch_runs_to_the_face_border() {
        // u_channel's floor F1 between its walls: y -0.012..0.012, x 0..0.24
        // (the bore's floor included), at z = 0.01.
        let scene = shipped("u_channel");
        let f1 = face(&scene, "F1");
        let end = Point3::new(0.09, 0.003, 0.048);
        let down = -Vector3::z();
        let s = |u: Vector3<f64>| landing_stretch(f1, &end, &down, &u).expect("inside");
        assert!((s(Vector3::y()) - 0.009).abs() < 1e-9);
        assert!((s(-Vector3::y()) - 0.015).abs() < 1e-9);
        assert!((s(-Vector3::x()) - 0.09).abs() < 1e-9, "{}", s(-Vector3::x()));
        // Landing beside the channel, on no part of F1.
        assert!(landing_stretch(f1, &Point3::new(0.09, 0.03, 0.048), &down, &Vector3::y()).is_none());
    }

    #[test]
    fn a_hole_in_the_face_is_a_border() {
        // unguided_hole's block top F1: x, y -0.04..0.04 at z = 0.04, with
        // the 10 mm square hole H in its middle.
        let scene = shipped("unguided_hole");
        let f1 = face(&scene, "F1");
        let down = -Vector3::z();
        let end = Point3::new(0.02, 0.0, 0.07);
        assert!((landing_stretch(f1, &end, &down, &-Vector3::x()).unwrap() - 0.015).abs() < 1e-9);
        assert!((landing_stretch(f1, &end, &down, &Vector3::x()).unwrap() - 0.02).abs() < 1e-9);
        assert!(landing_stretch(f1, &Point3::new(0.001, 0.0, 0.07), &down, &Vector3::x()).is_none(), "in H");
    }
}
