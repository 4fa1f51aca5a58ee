//! Probing, the pose fit, the model update and the insertion (DESIGN
//! §10.4), and the spiral baseline (§10.5).
//!
//! **Exploration** ([`explore`]), for a task whose goal is a cable end in
//! a hole, with the gripper held as at the task's start:
//! 1. the end is lowered along the hole face's inward normal until it
//!    meets something, backed off and pressed on to [`PRESS_FORCE`]; the
//!    first contact's height against the nominal model's gives the face's
//!    offset along its normal ("z from the first contact"); the end is
//!    lifted clear and set down again finely, and the wrench locates where
//!    it touched (see "Where the end is");
//! 2. four probes of border edges of the face ([`plan`]: two on the
//!    nearest edge, two on its neighbour), each from a start point inside
//!    the face predicted by the pose fitted so far: a guarded slide of the
//!    pressed end until the situation changes (the end falls off the edge)
//!    brackets the edge, and touches pin it down (`touch_edge`: the
//!    hanging end set down at points along the slide, stepping out or in
//!    until one meets the face and one does not, then bisecting);
//! 3. the least-squares planar pose of the probes ([`fit_pose`], residual
//!    tolerance [`FIT_TOLERANCE`]); a fit that does not explain every probe
//!    is a failure (`probes_inconsistent`);
//! 4. the model moved rigidly by the fitted pose (as the perturbation moves
//!    the world: rotation about the face normal through the scene origin,
//!    then the translation), the hole taken from the moved model, the end
//!    brought over its centre and pushed in along its axis;
//! 5. if the end lands on the face instead, a small spiral about the
//!    fitted centre ([`LOCAL_SEARCH_RADIUS`]) as the last resort
//!    (`local_search_failed`);
//! 6. where probing gave no pose (a face not found, an edge not found, a
//!    fit that does not explain its probes), the blind spiral about the
//!    nominal hole as the last resort; if it fails too, the failure is
//!    probing's cause.
//!
//! **Where the end is.** The robot knows its gripper pose; the end hangs
//! about the grip distance below it, bent by its unknown rest curvature
//! and grip angle, so where it hangs is the nominal offset (the straight
//! cable along the gripper's +x) plus a shift of up to a centimetre at
//! level 1. The robot measures the shift with its wrench sensor
//! (intrinsic contact sensing, [`super::robot::contact_point`]): the end
//! set down finely on the face sticks where it touched, and the moment of
//! the contact force about the grip point places the force's line of
//! action, which meets the face's plane at the end. Averaged over half a
//! second at rest this is about 0.2 mm (the sensor noise of DESIGN §10.1).
//! Touches then place the hanging end by that measured offset.
//!
//! Why touches and not the slide's stop. Dragged pressed, the end sticks,
//! slips, hops and lags behind the gripper by what friction and the
//! cable's bend make of it (several millimetres, and of either sign when a
//! bent end flips), so the stop is only a bracket. A touch has no drag: the
//! end hangs as it was measured to hang. The boundary the touches find is
//! where the end's centre stops meeting the face, about its radius past
//! the edge; the calibration `kappa_touch`, the same first probe run in
//! the nominal model where the edge is known ([`Explorer::new`]), turns it
//! into the edge.
//!
//! **The spiral baseline** ([`spiral_search`]): the end brought over the
//! nominal hole centre, lowered and pressed on the face, then an
//! Archimedean spiral ([`super::spiral`], pitch half the clearance) out to
//! three standard deviations of the end's position uncertainty, each
//! chord a guarded move; a change of situation is tested by pushing the
//! end in; a push that does not go in resumes the spiral.
//!
//! Everything is a function of the world's seed: no random draws.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::face::{plan, FaceModel, Plane};
use super::fit::{fit_pose, least_squares_prior, EdgeProbe, FitStatus, PlanarPose, PoseFit};
use super::robot::{contact_point, Robot, LIFT, PRESS_FORCE};
use super::spiral::pitch_for;
use super::ExploreError;

mod blind;
mod edge;
mod trial;
use crate::contact::StabilityParams;
use crate::exec::{Perturbation, PerturbedWorld, SceneSource};
use crate::scene::{Goal, Task};
use crate::skills::{GuardSettings, MotionPrimitive, SimCounts};
pub use blind::spiral_search;
use blind::{run_spiral, spiral_in};
use edge::{place_inside, slide_to_edge, touch_edge};
pub use edge::{POKE_BUDGET, POKE_DEPTH, POKE_INCREMENT, POKE_LIFT, POKE_RESOLUTION, POKE_STEP};
pub use trial::{fit_error, from_loop, search_trial, Search};

/// The closed loop explores when the policy's probability of reaching the
/// goal from the belief, at the start (or after a retreat to it), is below
/// this. The shipped nets' routes that work have values of 0.6 and more
/// at their start; a value below a quarter is a route that fails three
/// times in four, worse than any retreat-and-retry budget recovers, and
/// unguided_hole's net has none at all (value 0).
pub const EXPLORE_BELOW: f64 = 0.25;
/// A probe is explained when its distance from its fitted edge line is
/// at most this, m: the guarded move's 1 mm increment (the stop comes
/// within one increment of the drop) plus the drag's spread with the
/// friction (mu from 0.2 to 0.5 at level 1). 1.5 mm left 26 of 200 level-1
/// trials of unguided_hole unexplained; the local search covers the rest.
pub const FIT_TOLERANCE: f64 = 0.0025;
/// How far inside a predicted edge a slide starts once the edge's position
/// is known from the fit so far (and the least for a new edge), m.
pub const SLIDE_IN: f64 = 0.006;
/// The local search's radius about the fitted hole centre, m.
pub const LOCAL_SEARCH_RADIUS: f64 = 0.008;
/// A start point found off the face is moved this far inward and tried
/// again, m; at most [`RETRIES`] times.
pub const STEP_IN: f64 = 0.008;
/// How much deeper than in the nominal model the first contact may come
/// and still be the face, m: a bent end meets it in a slide rather than
/// head on, up to about 7 mm late at level 1.
pub const FACE_WINDOW: f64 = 0.012;
/// Retries of a slide's start point.
pub const RETRIES: usize = 3;
/// A confirming push that goes down less than this found the face still
/// under the end, m.
pub const CONFIRM_DROP: f64 = 0.0015;
/// How far the end is lifted off after the first contact before it is
/// set down again finely to locate where it hangs, m: past the first
/// contact's coarse increment, so it leaves the face.
pub const TOUCH_CLEAR: f64 = 0.002;
/// Arc length between the spiral's way points, m.
pub const SPIRAL_STEP: f64 = 0.001;

/// Why an exploration or a spiral search failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExploreFailure {
    /// The task's goal is not a cable end in a hole.
    NoHoleGoal,
    /// The hole's face does not face up: the hanging end cannot be pressed on it.
    FaceNotUpward,
    /// The first descent met nothing, or something far from the face.
    FaceNotFound,
    /// No pair of non-parallel border edges to probe.
    NoProbePlan,
    /// A slide's start point stayed off the face.
    StartOffFace,
    /// A slide reached its maximal distance without the situation changing.
    EdgeNotFound,
    /// The fit explains not every probe.
    ProbesInconsistent,
    /// The probes do not determine the pose.
    Underdetermined,
    /// The end missed the fitted hole and the local search did not find it.
    LocalSearchFailed,
    /// The spiral reached its radius without the end going in.
    SpiralExhausted,
    /// The simulator found no equilibrium.
    SimulationFailed,
}

impl ExploreFailure {
    /// Whether probing failed before a pose was fitted, so that the blind
    /// spiral is the last resort ([`explore`]).
    pub fn falls_back(self) -> bool {
        matches!(
            self,
            ExploreFailure::FaceNotFound
                | ExploreFailure::NoProbePlan
                | ExploreFailure::StartOffFace
                | ExploreFailure::EdgeNotFound
                | ExploreFailure::ProbesInconsistent
                | ExploreFailure::Underdetermined
        )
    }

    /// The snake_case name (the sweep's failure cause).
    pub fn name(self) -> String {
        serde_json::to_value(self).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
    }
}

/// One probe as the robot recorded it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProbeRecord {
    /// The border edge's index in the face's outer loop.
    pub border: usize,
    /// The probe point in the face's plane coordinates, m.
    pub point: [f64; 2],
    /// Touches made to pin the edge down.
    pub touches: usize,
    /// The slide that bracketed the edge.
    pub slide: SlideRecord,
}

/// A probe's slide to its edge.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SlideRecord {
    /// The gripper position at the stop, m.
    pub gripper: [f64; 3],
    /// The gripper wrench read at the stop `[fx, fy, fz, tx, ty, tz]`, N
    /// and N m (world frame, without noise).
    pub wrench: [f64; 6],
    /// Slide distance to the stop, m.
    pub distance: f64,
    /// Where the end would be, hanging as it hung at the first contact,
    /// with the gripper at the stop (plane coordinates, m).
    pub hanging: [f64; 2],
    /// Where the wrench located the end's last contact before the stop
    /// (plane coordinates, m).
    pub located: Option<[f64; 2]>,
}

/// An exploration's or a spiral search's account.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Exploration {
    /// Why it gave up (None: the end was pushed in; the goal decides).
    pub failure: Option<ExploreFailure>,
    /// The probes.
    pub probes: Vec<ProbeRecord>,
    /// The fit (None: none was made).
    pub fit: Option<PoseFit>,
    /// The face's offset along its normal from the first contact, m.
    pub normal_offset: Option<f64>,
    /// The end's offset from the gripper in the face's plane as the robot
    /// measured it at the first contact, minus the nominal offset, m.
    pub end_shift: Option<[f64; 2]>,
    /// Whether the local search ran.
    pub local_search: bool,
    /// Why probing failed, when it did and the blind spiral ran as the
    /// last resort.
    pub fallback: Option<ExploreFailure>,
    /// Gripper path length, m.
    pub motion_m: f64,
    /// Time held still to read the wrench sensor, s.
    pub dwell_s: f64,
    /// The simulator's work.
    #[serde(flatten)]
    pub counts: SimCounts,
}

impl Exploration {
    /// An account of nothing done yet, or of nothing done because of `failure`.
    pub fn empty(failure: Option<ExploreFailure>) -> Self {
        Exploration {
            failure,
            probes: Vec::new(),
            fit: None,
            normal_offset: None,
            end_shift: None,
            local_search: false,
            fallback: None,
            motion_m: 0.0,
            dwell_s: 0.0,
            counts: SimCounts::default(),
        }
    }
}

/// The fitted pose's error against the world's sampled pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FitError {
    /// Translation error in the face's plane, mm.
    pub translation_mm: f64,
    /// Yaw error, degrees.
    pub yaw_deg: f64,
    /// Translation error of the hole relative to where the end hangs (the
    /// true pose shifted by the end's true deviation from its nominal
    /// offset): what the insertion depends on, mm.
    pub end_relative_mm: f64,
}

/// The first probe run in the robot's nominal model, where the face and
/// its edge are known: the references the probes in a world are read
/// against.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Calibration {
    /// Gripper travel to the first contact in the nominal model, m.
    pub contact_distance: f64,
    /// The pressed gripper's height along the face normal in the nominal
    /// model, m: the reference of the face's offset.
    pub pressed_height: f64,
    /// Probe point minus (stop gripper position + nominal end offset)
    /// along the slide in the nominal model, m.
    pub kappa: f64,
    /// Probe point minus the end's last contact located from the wrench
    /// ([`Robot::sliding_contact`]) along the slide in the nominal model, m.
    pub kappa_contact: f64,
    /// Probe point minus the boundary the touches found, along the
    /// slide in the nominal model, m: about the end's radius.
    pub kappa_touch: f64,
}

/// What an exploration of a scene's task needs, prepared once: the probed
/// face, the nominal end offset and the calibration run in the nominal model.
#[derive(Clone, Debug)]
pub struct Explorer {
    task: Task,
    face: FaceModel,
    min_depth: f64,
    normal_sd: f64,
    hole_centre: Point3<f64>,
    seating_push: f64,
    clearance_pitch: f64,
    end_offset: Vector3<f64>,
    radius: f64,
    /// What the first probe in the nominal model measured.
    pub calibration: Calibration,
    /// One standard deviation of the end's position in the face's plane
    /// per axis at level 1 (the environment's and the cable's), m.
    pub sigma: f64,
    /// One standard deviation of the environment's yaw at level 1, rad.
    pub yaw_sd: f64,
    failure: Option<ExploreFailure>,
}

/// The force guard of a probe's slide, N: a slide ends at a drop, not at a
/// wall, and the straight end's preload may overshoot the default 5 N by
/// an increment of the press (the nominal cable's axial stiffness is
/// about 100 N per mm).
pub const SLIDE_FORCE_LIMIT: f64 = 25.0;

fn slide_guard(g: &GuardSettings) -> GuardSettings {
    GuardSettings { force_limit: SLIDE_FORCE_LIMIT, ..*g }
}

fn guard_for(source: &SceneSource, task: &Task) -> GuardSettings {
    GuardSettings {
        stability: Some(StabilityParams::nominal(source.nominal().cable(), task.grip.distance)),
        ..GuardSettings::default()
    }
}

impl Explorer {
    /// Prepares task `task` of `source` (the calibration simulates the
    /// first probe in the nominal model).
    pub fn new(source: &SceneSource, task: &str) -> Result<Self, ExploreError> {
        let scene = source.nominal();
        let task = scene.task(task).ok_or_else(|| ExploreError::NoTask(task.to_string()))?.clone();
        let end_offset = task.start.rotation * Vector3::x() * task.grip.distance;
        let radius = scene.cable().radius;
        let u = scene.uncertainty();
        let env = u.environment.translation_sd[0].max(u.environment.translation_sd[1]);
        let bend = task.grip.distance
            * (u.grip_angle_sd_deg.to_radians() + u.rest_curvature_sd * task.grip.distance / 2.0);
        let sigma = (env * env + bend * bend).sqrt();
        let yaw_sd = u.environment.rotation_sd_deg[2].to_radians();
        let Goal::InHole { hole, min_depth, .. } = task.goal else {
            return Ok(Explorer::unusable(
                task,
                ExploreFailure::NoHoleGoal,
                end_offset,
                radius,
                [sigma, yaw_sd],
            ));
        };
        let h = &scene.holes()[hole];
        let face = FaceModel::of_hole(scene, h);
        if face.plane.normal.z < 0.9 {
            return Ok(Explorer::unusable(
                task,
                ExploreFailure::FaceNotUpward,
                end_offset,
                radius,
                [sigma, yaw_sd],
            ));
        }
        let clearance_pitch = pitch_for(h.size, radius).unwrap_or(radius);
        let mut ex = Explorer {
            task: task.clone(),
            face,
            min_depth,
            normal_sd: u.environment.translation_sd[2],
            hole_centre: h.center,
            seating_push: h.seating_push(min_depth),
            clearance_pitch,
            end_offset,
            radius,
            calibration: Calibration::default(),
            sigma,
            yaw_sd,
            failure: None,
        };
        // The calibration: the first probe in the nominal world.
        let nominal = Perturbation::nominal(scene.cable().friction, 0);
        let mut pw = source.world_with(task.grip, &task.start, nominal)?;
        pw.settle()?;
        let mut robot = Robot::new(&mut pw, guard_for(source, &task)).exact();
        let c0 = ex.start_contact_point();
        let free = robot.read_wrench()?;
        let Some(contact) = robot.press_on(-ex.face.plane.normal, ex.start_height() + 0.02)? else {
            ex.failure = Some(ExploreFailure::FaceNotFound);
            return Ok(ex);
        };
        ex.calibration.contact_distance = contact.distance;
        ex.calibration.pressed_height = robot.position().dot(&ex.face.plane.normal);
        let Some(steps) = plan(&ex.face, c0, radius + 0.003) else {
            ex.failure = Some(ExploreFailure::NoProbePlan);
            return Ok(ex);
        };
        let border = ex.face.borders[steps[0].border];
        let m = ex.face.plane.vector(border.normal);
        let (_, inside) = border.foot(c0);
        let height = ex.face.plane.origin.coords.dot(&ex.face.plane.normal);
        let Some(stop) = slide_to_edge(&mut robot, m, ex.face.plane.normal, inside + 0.02, &free, height)?
        else {
            ex.failure = Some(ExploreFailure::EdgeNotFound);
            return Ok(ex);
        };
        // Each way of locating the probe point, against the edge where it
        // is known.
        let plane = ex.face.plane;
        let coords = |p: Vector3<f64>| plane.coords(&Point3::from(p));
        let beyond =
            |q: [f64; 2]| border.normal[0] * (border.a[0] - q[0]) + border.normal[1] * (border.a[1] - q[1]);
        let hanging = coords(stop.gripper + end_offset);
        ex.calibration.kappa = beyond(hanging);
        ex.calibration.kappa_contact = stop.contact.map_or(ex.calibration.kappa, |c| beyond(coords(c)));
        robot.move_by(plane.normal * LIFT)?;
        let mn = border.normal;
        let coarse = along(hanging, mn, ex.calibration.kappa);
        let Some((boundary, _)) = touch_edge(&ex, &mut robot, coarse, mn, 0.0, Vector3::zeros())? else {
            ex.failure = Some(ExploreFailure::EdgeNotFound);
            return Ok(ex);
        };
        ex.calibration.kappa_touch = beyond(boundary);
        Ok(ex)
    }

    fn unusable(
        task: Task,
        failure: ExploreFailure,
        end_offset: Vector3<f64>,
        radius: f64,
        sd: [f64; 2],
    ) -> Self {
        let plane = Plane::new(Vector3::z(), &Point3::origin());
        Explorer {
            task,
            face: FaceModel { name: String::new(), plane, borders: Vec::new(), openings: Vec::new() },
            min_depth: 0.0,
            normal_sd: 0.0,
            hole_centre: Point3::origin(),
            seating_push: 0.0,
            clearance_pitch: radius,
            end_offset,
            radius,
            calibration: Calibration::default(),
            sigma: sd[0],
            yaw_sd: sd[1],
            failure: Some(failure),
        }
    }

    /// The prepared explorer of (`source`, `task`), computed once per
    /// scene fingerprint and task (the calibration is deterministic, so
    /// whichever thread computes it, it is the same).
    pub fn cached(source: &SceneSource, task: &str) -> Result<Explorer, ExploreError> {
        static CACHE: OnceLock<Mutex<HashMap<(String, String), Explorer>>> = OnceLock::new();
        let key = (crate::net::file::scene_fingerprint(source.nominal()), task.to_string());
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        if let Some(e) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return Ok(e);
        }
        let e = Explorer::new(source, task)?;
        if let Ok(mut c) = cache.lock() {
            c.insert(key, e.clone());
        }
        Ok(e)
    }

    /// How far a push into the hole goes, m ([`crate::scene::Hole::seating_push`]).
    fn push_depth(&self) -> f64 {
        self.seating_push
    }

    /// The goal hole's centre in the nominal model, m.
    pub fn hole_centre(&self) -> Point3<f64> {
        self.hole_centre
    }

    /// The task explored.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// The end's nominal offset from the gripper (the straight cable along
    /// the gripper's +x), m.
    pub fn end_offset(&self) -> Vector3<f64> {
        self.end_offset
    }

    /// The robot's guarded-move settings for exploring `source`'s task.
    pub fn guard(&self, source: &SceneSource) -> GuardSettings {
        guard_for(source, &self.task)
    }

    /// A recorded probe as the fit takes it: its point on its edge's
    /// nominal line.
    pub fn edge_probe(&self, r: &ProbeRecord) -> EdgeProbe {
        self.face.borders[r.border].probe(r.point)
    }

    /// The face's planar pose in a world perturbed by `truth` (reports
    /// only: the robot never sees it).
    pub fn true_pose(&self, truth: &Perturbation) -> PlanarPose {
        let plane = self.face.plane;
        let env = truth.environment();
        let d = env * plane.origin - plane.origin;
        let e1 = env.rotation * plane.e1;
        PlanarPose {
            x: d.dot(&plane.e1),
            y: d.dot(&plane.e2),
            yaw: e1.dot(&plane.e2).atan2(e1.dot(&plane.e1)),
        }
    }

    /// The face's plane.
    pub fn plane(&self) -> &Plane {
        &self.face.plane
    }

    /// The pitch of the spiral searches (half the clearance), m.
    pub fn pitch(&self) -> f64 {
        self.clearance_pitch
    }

    fn start_end(&self) -> Point3<f64> {
        Point3::from(self.task.start.translation.vector + self.end_offset)
    }

    fn start_contact_point(&self) -> [f64; 2] {
        self.face.plane.coords(&self.start_end())
    }

    fn start_height(&self) -> f64 {
        let p = &self.face.plane;
        (self.start_end() - p.origin).dot(&p.normal) - self.radius
    }

    /// Where the gripper goes for the end (nominally) to be at plane point
    /// `q`, `height` (m) above the face (shifted by `offset` along the normal).
    fn gripper_for(&self, q: [f64; 2], height: f64, offset: f64) -> Vector3<f64> {
        let p = &self.face.plane;
        p.origin.coords + p.vector(q) + p.normal * (height + offset + self.radius) - self.end_offset
    }

    /// The hole's centre and axis in the model moved by `pose` and `offset`
    /// along the normal (the scene moved rigidly, as the perturbation moves it).
    fn moved_hole(&self, pose: &PlanarPose, offset: f64) -> (Point3<f64>, Vector3<f64>) {
        let p = &self.face.plane;
        let motion = Isometry3::from_parts(
            Translation3::from(p.vector([pose.x, pose.y]) + p.normal * offset),
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(p.normal), pose.yaw),
        );
        let h = &self.hole_centre;
        let axis = -p.normal;
        (motion * h, motion.rotation * axis)
    }
}

/// Plane point `p` moved `k` (m) along the in-plane direction `d`.
fn along(p: [f64; 2], d: [f64; 2], k: f64) -> [f64; 2] {
    [p[0] + k * d[0], p[1] + k * d[1]]
}

/// The probed pose so far, for the next probe's prediction: the least
/// squares with the prior of the uncertainty model (`sigma` per axis, m;
/// 5 degrees of yaw per level... scaled by `level`).
fn estimate(probes: &[EdgeProbe], sigma: f64, yaw_sd: f64) -> PlanarPose {
    let refs: Vec<&EdgeProbe> = probes.iter().collect();
    // The prior's standard deviations in units of a probe's (about a third
    // of the fit's tolerance).
    let probe_sd = FIT_TOLERANCE / 3.0;
    let rel = |sd: f64| sd / probe_sd;
    least_squares_prior(&refs, Some([rel(sigma.max(1e-4)), rel(sigma.max(1e-4)), rel(yaw_sd.max(1e-3))]))
        .unwrap_or_default()
}

/// The failure cause of a run: a simulator that found no equilibrium
/// ends it as `simulation_failed`.
fn cause_of(r: Result<Option<ExploreFailure>, ExploreError>) -> Option<ExploreFailure> {
    r.unwrap_or(Some(ExploreFailure::SimulationFailed))
}

/// Runs exploration of `ex`'s task in `pw` from where it is (the gripper
/// at the task's start, the cable settled); `level` scales the search margins.
pub fn explore(ex: &Explorer, pw: &mut PerturbedWorld, guard: &GuardSettings, level: f64) -> Exploration {
    let mut robot = Robot::new(pw, *guard);
    let mut out = Exploration::empty(ex.failure);
    if out.failure.is_none() {
        out.failure = cause_of(run_exploration(ex, &mut robot, level, &mut out));
    }
    // The last resort where probing gave no pose: back to the start's
    // height and the blind spiral about the nominal hole. A failed
    // fallback keeps probing's cause.
    if out.failure.is_some_and(ExploreFailure::falls_back) {
        out.fallback = out.failure;
        let start_height = ex.task.start.translation.vector.dot(&ex.face.plane.normal);
        let up = start_height - robot.position().dot(&ex.face.plane.normal);
        let searched =
            robot.move_by(ex.face.plane.normal * up.max(0.0)).and_then(|_| run_spiral(ex, &mut robot, level));
        if matches!(searched, Ok(None)) {
            out.failure = None;
        }
    }
    out.motion_m = robot.motion;
    out.dwell_s = robot.dwell_s;
    out.counts = robot.counts;
    out
}

fn run_exploration(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    level: f64,
    out: &mut Exploration,
) -> Result<Option<ExploreFailure>, ExploreError> {
    let plane = ex.face.plane;
    let n = plane.normal;
    let margin = 3.0 * level * ex.sigma + 0.005;
    // The first contact: the face within its uncertainty along the
    // normal. Nothing there, or only deeper, the end missed the face (the
    // start is far from the hole, more than three standard deviations at
    // level 1): back up and try again nearer the hole, [`STEP_IN`] at a time.
    let face_tol = 3.0 * level * ex.normal_sd + 0.003;
    let start = robot.position();
    let free = robot.read_wrench()?;
    let mut c0 = ex.start_contact_point();
    let mut offset = None;
    for _ in 0..=RETRIES {
        let contact = robot.press_on(-n, ex.calibration.contact_distance + FACE_WINDOW)?;
        match contact {
            Some(c) if ex.calibration.contact_distance - c.distance <= face_tol => {
                // The pressed height, found in the press's fine increments.
                offset = Some(robot.position().dot(&n) - ex.calibration.pressed_height);
                break;
            }
            Some(_) => return Ok(Some(ExploreFailure::FaceNotFound)),
            None => {
                // Missed: the end hangs beside the face.
                let h = plane.coords(&ex.hole_centre);
                let (dx, dy) = (h[0] - c0[0], h[1] - c0[1]);
                let l = dx.hypot(dy).max(1e-9);
                let step = STEP_IN.min(l);
                c0 = [c0[0] + dx / l * step, c0[1] + dy / l * step];
                let up = n * (start - robot.position()).dot(&n);
                robot.move_by(up)?;
                robot.move_to(ex.gripper_for(c0, ex.start_height(), 0.0))?;
            }
        }
    }
    let Some(offset) = offset else {
        return Ok(Some(ExploreFailure::FaceNotFound));
    };
    out.normal_offset = Some(offset);
    let height = plane.origin.coords.dot(&n) + offset;
    // Where the end touched, from the pressed wrench: the end sticks where
    // it first met the face, so this is where it hangs, relative to the
    // gripper, in the plane (the insertion brings it over the hole).
    // The first contact came in coarse increments, which may have pushed
    // the end aside: lift it clear and set it down again finely.
    robot.move_by(n * TOUCH_CLEAR)?;
    let fine = GuardSettings { increment: super::robot::PRESS_INCREMENT, ..robot.guard };
    robot.guarded_with(&MotionPrimitive::press(-n, PRESS_FORCE, TOUCH_CLEAR + 0.002), &fine)?;
    let g0 = robot.position();
    let touched = contact_point(&g0, &robot.read_wrench()?, &free, &n, height);
    let lateral = |v: Vector3<f64>| v - n * v.dot(&n);
    let end_shift = touched.map(|c| lateral(c - g0) - lateral(ex.end_offset)).unwrap_or_default();
    out.end_shift = Some([end_shift.dot(&plane.e1), end_shift.dot(&plane.e2)]);
    // Probes slide clear of the openings. An end that met the face too near
    // the hole for that (after the start's retries toward it) is set down
    // again further out on the same line.
    let clear = ex.radius + 0.003;
    let mut steps = plan(&ex.face, c0, clear);
    let hole = plane.coords(&ex.hole_centre);
    let (dx, dy) = (c0[0] - hole[0], c0[1] - hole[1]);
    let l = dx.hypot(dy).max(1e-9);
    let reach = ex.face.openings.iter().map(|o| o.1).fold(0.0, f64::max) + 2.0 * clear + STEP_IN;
    // Straight out from the hole first, then to either side, then across.
    for (cx, cy) in [(dx, dy), (-dy, dx), (dy, -dx), (-dx, -dy)] {
        if steps.is_some() {
            break;
        }
        let c1 = [hole[0] + cx / l * reach, hole[1] + cy / l * reach];
        robot.move_by(n * LIFT)?;
        robot.move_to(ex.gripper_for(c1, LIFT, offset))?;
        if robot.press_on(-n, LIFT + 0.003)?.is_some() {
            c0 = c1;
            steps = plan(&ex.face, c0, clear);
        }
    }
    let Some(steps) = steps else {
        return Ok(Some(ExploreFailure::NoProbePlan));
    };
    let mut probes: Vec<EdgeProbe> = Vec::new();
    let mut measured_borders: Vec<usize> = Vec::new();
    for (k, step) in steps.iter().enumerate() {
        let border = ex.face.borders[step.border];
        let pose = estimate(&probes, level * ex.sigma, level * ex.yaw_sd);
        let (s, c) = pose.yaw.sin_cos();
        let mn = [c * border.normal[0] - s * border.normal[1], s * border.normal[0] + c * border.normal[1]];
        let m = plane.vector(mn);
        let target = pose.apply(border.at(step.at));
        let known = measured_borders.contains(&step.border);
        let (guess, slide) = {
            let max = if k == 0 {
                border.foot(c0).1.max(0.0) + margin
            } else {
                // Start inside the predicted edge: a measured edge closely
                // (the fit so far places it to a few millimetres, its yaw
                // still open), a new one by its uncertainty's worth.
                let back = if known { SLIDE_IN } else { SLIDE_IN.max(margin / 2.0) };
                let Some(start) = place_inside(ex, robot, target, mn, back, offset, c0)? else {
                    return Ok(Some(ExploreFailure::StartOffFace));
                };
                start + if known { SLIDE_IN.max(margin / 2.0) } else { margin }
            };
            let Some(stop) = slide_to_edge(robot, m, n, max, &free, height)? else {
                return Ok(Some(ExploreFailure::EdgeNotFound));
            };
            let (o, g) = (stop.outcome, stop.gripper);
            let on_line = |at: Vector3<f64>, kappa: f64| along(plane.coords(&Point3::from(at)), mn, kappa);
            let hanging = on_line(g + ex.end_offset + end_shift, ex.calibration.kappa);
            let located = stop.contact.map(|c| on_line(c, ex.calibration.kappa_contact));
            let w = o.wrench_trace.last().map(|w| robot.pw.world_wrench(&w.wrench)).unwrap_or_default();
            robot.move_by(n * LIFT)?;
            let coarse = located.unwrap_or(hanging);
            let slide = SlideRecord {
                gripper: [g.x, g.y, g.z],
                wrench: [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z],
                distance: o.distance,
                hanging,
                located,
            };
            (along(coarse, mn, -ex.calibration.kappa_touch), slide)
        };
        // The slide's stop only brackets the edge (the dragged end sticks,
        // slips and hops); touches pin it down.
        let Some((boundary, touches)) = touch_edge(ex, robot, guess, mn, offset, end_shift)? else {
            return Ok(Some(ExploreFailure::EdgeNotFound));
        };
        let point = along(boundary, mn, ex.calibration.kappa_touch);
        out.probes.push(ProbeRecord { border: step.border, point, touches, slide });
        probes.push(border.probe(point));
        measured_borders.push(step.border);
        // The touches leave the end hanging just above the face's height:
        // free to move over the face to the next probe or the hole.
    }
    let fit = fit_pose(&probes, FIT_TOLERANCE);
    let status = fit.status;
    let pose = fit.pose;
    out.fit = Some(fit);
    match status {
        FitStatus::Explained => {}
        FitStatus::Inconsistent => return Ok(Some(ExploreFailure::ProbesInconsistent)),
        FitStatus::Underdetermined => return Ok(Some(ExploreFailure::Underdetermined)),
    }
    // The model moved by the fit; the hole from it.
    let (centre, axis) = ex.moved_hole(&pose, offset);
    let q = plane.coords(&centre);
    let q = plane.coords(&(Point3::from(plane.origin.coords + plane.vector(q)) - end_shift));
    if insert_at(ex, robot, q, axis, offset)? {
        return Ok(None);
    }
    out.local_search = true;
    if spiral_in(ex, robot, axis, LOCAL_SEARCH_RADIUS.max(3.0 * level * FIT_TOLERANCE))? {
        return Ok(None);
    }
    Ok(Some(ExploreFailure::LocalSearchFailed))
}

/// Brings the end over plane point `q` [`LIFT`] above the face and pushes
/// it along `axis` (the hole's): whether it went in at least the goal's
/// depth below the face. An end that landed on the face is left pressed
/// there.
fn insert_at(
    ex: &Explorer,
    robot: &mut Robot<'_>,
    q: [f64; 2],
    axis: Vector3<f64>,
    offset: f64,
) -> Result<bool, ExploreError> {
    robot.move_to(ex.gripper_for(q, LIFT, offset))?;
    let depth = robot.push_in(axis, LIFT + ex.push_depth())?;
    if depth - LIFT >= ex.min_depth + 0.001 {
        return Ok(true);
    }
    // On the face: back off and press on lightly for the search.
    robot.move_by(-axis * 0.001)?;
    let fine = GuardSettings { increment: super::robot::PRESS_INCREMENT, ..robot.guard };
    robot.guarded_with(&MotionPrimitive::press(axis, PRESS_FORCE, 0.003), &fine)?;
    Ok(false)
}
