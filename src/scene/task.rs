//! The task side of a scene: its holes, tasks with their goals, and the
//! uncertainty model, as types and as built from the file's
//! [`SceneSpec`] (the geometry and its named features are `mod.rs`'s).

use nalgebra::{Isometry3, Point3, Translation3, Unit, Vector3};

use super::{solid, spec, FaceId, FeatureRef, Scene, SceneError, SceneSpec, GRIPPER_RADIUS, NAME_TOL};
use crate::dlo::{CableEnd, Grip};

/// A named hole: a rectangular opening in the plane of a face and a
/// prismatic bore behind it, free space.
#[derive(Clone, Debug)]
pub struct Hole {
    /// Its name, as in the file.
    pub name: String,
    /// The face whose plane holds the opening.
    pub face: FaceId,
    /// Centre of the opening, world frame, m.
    pub center: Point3<f64>,
    /// Unit direction into the bore.
    pub axis: Unit<Vector3<f64>>,
    /// Unit direction of the opening's first side.
    pub width_direction: Unit<Vector3<f64>>,
    /// Opening size along width_direction and along axis x width_direction, m.
    pub size: [f64; 2],
    /// Bore depth, m.
    pub depth: f64,
}

impl Hole {
    /// How far a robot pushes a cable end in along the axis to seat it at
    /// least `min_depth` (m) deep: halfway from there to the bottom (at
    /// least 2 mm past it). A bent end that enters at a slant straightens
    /// as it goes, so the gripper's travel outruns the end's by
    /// millimetres; a push to just the goal's depth leaves it short.
    pub fn seating_push(&self, min_depth: f64) -> f64 {
        min_depth + 0.5 * (self.depth - min_depth).max(0.004)
    }

    /// How deep `p` is inside the bore (m along the axis from the opening),
    /// or None if `p` is not within the bore's cross-section and depth.
    pub fn depth_of(&self, p: &Point3<f64>) -> Option<f64> {
        self.depth_within(p, 0.0)
    }

    /// [`Hole::depth_of`] with `slack` (m) about the bore's walls, its
    /// opening and its bottom.
    pub fn depth_within(&self, p: &Point3<f64>, slack: f64) -> Option<f64> {
        let w = p - self.center;
        let v = self.axis.cross(&self.width_direction);
        let depth = w.dot(&self.axis);
        let inside = w.dot(&self.width_direction).abs() <= self.size[0] / 2.0 + slack
            && w.dot(&v).abs() <= self.size[1] / 2.0 + slack
            && (-slack..=self.depth + slack).contains(&depth);
        inside.then_some(depth)
    }
}

/// What counts as a task done.
#[derive(Clone, Debug, PartialEq)]
pub enum Goal {
    /// A cable end inside a hole, at least `min_depth` deep (m), its
    /// outward tangent within `max_angle_deg` of the bore axis if given.
    InHole {
        /// The cable end.
        end: CableEnd,
        /// Index into [`Scene::holes`].
        hole: usize,
        /// m
        min_depth: f64,
        /// degrees
        max_angle_deg: Option<f64>,
    },
    /// A cable end within `tolerance` (m) of a named feature.
    AtFeature {
        /// The cable end.
        end: CableEnd,
        /// The feature.
        feature: FeatureRef,
        /// m
        tolerance: f64,
    },
}

impl Goal {
    /// The cable end the goal concerns.
    pub fn end(&self) -> CableEnd {
        match self {
            Goal::InHole { end, .. } | Goal::AtFeature { end, .. } => *end,
        }
    }

    /// Whether the goal holds with the concerned cable end at `end_point`
    /// (m, world frame) and `tangent` the unit tangent there pointing out of
    /// the cable (the direction the tip moves when pushed).
    pub fn holds(&self, scene: &Scene, end_point: &Point3<f64>, tangent: &Vector3<f64>) -> bool {
        match self {
            Goal::InHole { hole, min_depth, max_angle_deg, .. } => {
                let h = &scene.holes[*hole];
                let deep = h.depth_of(end_point).is_some_and(|d| d >= *min_depth);
                let aligned = max_angle_deg.is_none_or(|a| {
                    let c = tangent.normalize().dot(&h.axis).clamp(-1.0, 1.0);
                    c.acos().to_degrees() <= a
                });
                deep && aligned
            }
            Goal::AtFeature { feature, tolerance, .. } => {
                scene.distance_to_feature(*feature, end_point) <= *tolerance
            }
        }
    }
}

/// A task: where the gripper starts, how it holds the cable, the goal.
#[derive(Clone, Debug)]
pub struct Task {
    /// Its name.
    pub name: String,
    /// Gripper pose at the start, world frame (m); +x is the cable tangent
    /// at the grip point, pointing toward the manipulated end.
    pub start: Isometry3<f64>,
    /// Where the cable is held.
    pub grip: Grip,
    /// What counts as done.
    pub goal: Goal,
}

/// Normal noise on a pose: standard deviations per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseNoise {
    /// Translation standard deviations along x, y, z, m.
    pub translation_sd: [f64; 3],
    /// Rotation standard deviations about x, y, z, degrees.
    pub rotation_sd_deg: [f64; 3],
}

/// The uncertainty model of DESIGN §6 at level 1 (sweeps scale it).
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertainty {
    /// Pose noise of the whole environment, a rigid motion; its rotations
    /// are about the origin of the scene file's frame.
    pub environment: PoseNoise,
    /// Standard deviation of the rest curvature magnitude, 1/m, in a random
    /// direction.
    pub rest_curvature_sd: f64,
    /// Sigma of the log-normal factor on the bending stiffness.
    pub bending_stiffness_log_sigma: f64,
    /// mu is uniform in this range.
    pub friction_range: [f64; 2],
    /// Standard deviation of the grip point along the cable, m.
    pub grip_distance_sd: f64,
    /// Standard deviation of the grip angle, degrees.
    pub grip_angle_sd_deg: f64,
}

impl Default for Uncertainty {
    fn default() -> Self {
        Uncertainty {
            environment: PoseNoise {
                translation_sd: [0.003, 0.003, 0.001],
                rotation_sd_deg: [1.0, 1.0, 2.0],
            },
            rest_curvature_sd: 2.0,
            bending_stiffness_log_sigma: 0.2,
            friction_range: [0.2, 0.5],
            grip_distance_sd: 0.002,
            grip_angle_sd_deg: 3.0,
        }
    }
}

impl Scene {
    pub(super) fn build_holes(&mut self, spec: &SceneSpec, text: &str) -> Result<(), SceneError> {
        for (name, h) in &spec.holes {
            let l = Some(spec::line_of(text, h.span().start));
            let f = format!("holes.{name}");
            let hs = h.get_ref();
            let face = self.face_by_name(&hs.face).ok_or_else(|| {
                self.invalid(l, format!("{f}.face"), format!("the name of a face, got `{}`", hs.face))
            })?;
            let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
            if !finite(&hs.center) || !finite(&hs.axis) || !finite(&hs.width_direction) {
                return Err(self.invalid(l, &f, "finite center, axis and width_direction"));
            }
            let axis = self.world.rotation * Vector3::from(hs.axis);
            let wd = self.world.rotation * Vector3::from(hs.width_direction);
            if axis.norm() < 1e-9 || wd.norm() < 1e-9 {
                return Err(self.invalid(l, &f, "non-zero axis and width_direction"));
            }
            let axis = Unit::new_normalize(axis);
            let wd = Unit::new_normalize(wd);
            if axis.dot(&wd).abs() > 1e-6 {
                return Err(self.invalid(
                    l,
                    format!("{f}.width_direction"),
                    "a direction perpendicular to the axis",
                ));
            }
            if !(hs.depth.is_finite() && hs.depth > 0.0) {
                return Err(self.invalid(
                    l,
                    format!("{f}.depth"),
                    format!("a positive depth (m), got {}", hs.depth),
                ));
            }
            if !hs.size.iter().all(|s| s.is_finite() && *s > 0.0) {
                return Err(self.invalid(
                    l,
                    format!("{f}.size"),
                    format!("two positive sizes (m), got {:?}", hs.size),
                ));
            }
            let diameter = 2.0 * self.cable.radius;
            let narrow = hs.size[0].min(hs.size[1]);
            if narrow < diameter {
                return Err(self.invalid(
                    l,
                    format!("{f}.size"),
                    format!("a hole at least as wide as the cable's diameter {diameter} m, got {narrow} m"),
                ));
            }
            let center = self.world * Point3::from(hs.center);
            let fc = &self.faces[face];
            if (fc.normal.dot(&center.coords) - fc.raw.offset).abs() > NAME_TOL {
                return Err(self.invalid(
                    l,
                    format!("{f}.center"),
                    format!("a point in the plane of {}", hs.face),
                ));
            }
            if axis.dot(&fc.normal) > -1.0 + 1e-6 {
                return Err(self.invalid(
                    l,
                    format!("{f}.axis"),
                    format!("the direction into {} (opposite its normal)", hs.face),
                ));
            }
            let hole = Hole {
                name: name.clone(),
                face,
                center,
                axis,
                width_direction: wd,
                size: hs.size,
                depth: hs.depth,
            };
            // The bore must be free space: probe a grid inside it.
            let v = axis.cross(&wd);
            let shrink = 1.0 - 1e-4;
            for i in 0..5 {
                for j in 0..5 {
                    for k in 0..5 {
                        let s = |m: usize| (m as f64 / 4.0 - 0.5) * shrink;
                        let p = center
                            + wd.into_inner() * (s(i) * hole.size[0])
                            + v * (s(j) * hole.size[1])
                            + axis.into_inner() * ((k as f64 / 4.0 * shrink + 0.5e-4) * hole.depth);
                        if self.collision.contains(&p) {
                            return Err(self.invalid(
                                l,
                                &f,
                                format!(
                                    "a bore of free space; the point ({:.4}, {:.4}, {:.4}) inside it is inside a solid",
                                    p.x, p.y, p.z
                                ),
                            ));
                        }
                    }
                }
            }
            self.holes.push(hole);
        }
        Ok(())
    }

    pub(super) fn build_tasks(&mut self, spec: &SceneSpec, text: &str) -> Result<(), SceneError> {
        for (name, t) in &spec.tasks {
            let l = Some(spec::line_of(text, t.span().start));
            let f = format!("tasks.{name}");
            let ts = t.get_ref();
            let grip = Grip { end: ts.grip.end, distance: ts.grip.distance };
            grip.validate(self.cable.length).map_err(|e| {
                self.invalid(l, format!("{f}.grip.distance"), format!("{}, got {}", e.expected, e.value))
            })?;
            let rot = solid::rotation(ts.start.rpy_deg, ts.start.quaternion, &format!("{f}.start."), l)
                .map_err(|e| self.invalid(e.line, e.field, e.expected))?;
            let pv = ts.start.position;
            if !pv.iter().all(|x| x.is_finite()) {
                return Err(self.invalid(
                    l,
                    format!("{f}.start.position"),
                    format!("three finite numbers, got {pv:?}"),
                ));
            }
            let start = self.world * Isometry3::from_parts(Translation3::new(pv[0], pv[1], pv[2]), rot);
            let p = Point3::from(start.translation.vector);
            if self.collision.contains(&p) {
                return Err(self.invalid(
                    l,
                    format!("{f}.start.position"),
                    format!("a gripper position in free space; {pv:?} is inside a solid"),
                ));
            }
            let clearance = self.collision.distance(&p);
            if clearance < GRIPPER_RADIUS {
                return Err(self.invalid(
                    l,
                    format!("{f}.start.position"),
                    format!(
                        "a gripper position at least {GRIPPER_RADIUS} m (the gripper sphere) from the environment; it is {clearance:.4} m away"
                    ),
                ));
            }
            // The simulator starts the cable straight along the gripper's x
            // axis through the grip point: the held end `d` along +x, the
            // rest along -x. A start whose straight cable runs through a
            // solid is a state no motion can leave.
            let x = start.rotation * Vector3::x();
            let (d, tail) = (grip.distance, self.cable.length - grip.distance);
            let n = ((d + tail) / self.cable.radius.max(1e-3)).ceil() as usize;
            for i in 0..=n {
                let t = -tail + (d + tail) * i as f64 / n as f64;
                let q = p + x * t;
                if self.collision.contains(&q) {
                    return Err(self.invalid(
                        l,
                        format!("{f}.start"),
                        format!(
                            "a start whose cable, straight along the gripper's x axis ({d} m of it toward +x, {tail:.3} m toward -x), is in free space; {t:+.4} m along x it is inside a solid"
                        ),
                    ));
                }
            }
            let g = &ts.goal;
            let goal = match (&g.hole, &g.feature) {
                (Some(h), None) => {
                    let hole = self.holes.iter().position(|x| &x.name == h).ok_or_else(|| {
                        self.invalid(
                            l,
                            format!("{f}.goal.hole"),
                            format!("the name of a declared hole, got `{h}`"),
                        )
                    })?;
                    let min_depth = g.min_depth.unwrap_or(0.0);
                    if !(min_depth.is_finite() && min_depth >= 0.0 && min_depth <= self.holes[hole].depth) {
                        return Err(self.invalid(
                            l,
                            format!("{f}.goal.min_depth"),
                            "a depth (m) within the bore's depth",
                        ));
                    }
                    if let Some(a) = g.max_angle_deg {
                        if !(a.is_finite() && a > 0.0) {
                            return Err(self.invalid(
                                l,
                                format!("{f}.goal.max_angle_deg"),
                                "a positive angle (degrees)",
                            ));
                        }
                    }
                    if g.tolerance.is_some() {
                        return Err(self.invalid(
                            l,
                            format!("{f}.goal.tolerance"),
                            "no tolerance with a hole goal (use min_depth)",
                        ));
                    }
                    Goal::InHole { end: g.end, hole, min_depth, max_angle_deg: g.max_angle_deg }
                }
                (None, Some(name)) => {
                    let feature = self.feature_by_name(name).ok_or_else(|| {
                        self.invalid(
                            l,
                            format!("{f}.goal.feature"),
                            format!("the name of a face, edge or vertex of the scene, got `{name}`"),
                        )
                    })?;
                    let tolerance = g.tolerance.unwrap_or(1.5 * self.cable.radius);
                    if !(tolerance.is_finite() && tolerance > 0.0) {
                        return Err(self.invalid(
                            l,
                            format!("{f}.goal.tolerance"),
                            "a positive distance (m)",
                        ));
                    }
                    if g.min_depth.is_some() || g.max_angle_deg.is_some() {
                        return Err(self.invalid(
                            l,
                            format!("{f}.goal"),
                            "min_depth and max_angle_deg only with `hole`",
                        ));
                    }
                    Goal::AtFeature { end: g.end, feature, tolerance }
                }
                _ => return Err(self.invalid(l, format!("{f}.goal"), "exactly one of `hole` or `feature`")),
            };
            self.tasks.push(Task { name: name.clone(), start, grip, goal });
        }
        Ok(())
    }
}

pub(super) fn uncertainty(u: &spec::UncertaintySpec) -> Result<Uncertainty, (String, String)> {
    let d = Uncertainty::default();
    let nonneg = |field: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err((format!("uncertainty.{field}"), format!("a finite number >= 0, got {v}")))
        }
    };
    let env = match &u.environment {
        None => d.environment.clone(),
        Some(e) => PoseNoise {
            translation_sd: e.translation_sd.unwrap_or(d.environment.translation_sd),
            rotation_sd_deg: e.rotation_sd_deg.unwrap_or(d.environment.rotation_sd_deg),
        },
    };
    for v in env.translation_sd {
        nonneg("environment.translation_sd", v)?;
    }
    for v in env.rotation_sd_deg {
        nonneg("environment.rotation_sd_deg", v)?;
    }
    let fr = u.friction_range.unwrap_or(d.friction_range);
    if !(fr[0].is_finite() && fr[1].is_finite() && 0.0 <= fr[0] && fr[0] <= fr[1]) {
        return Err((
            "uncertainty.friction_range".into(),
            format!("[low, high] with 0 <= low <= high, got {fr:?}"),
        ));
    }
    Ok(Uncertainty {
        environment: env,
        rest_curvature_sd: nonneg("rest_curvature_sd", u.rest_curvature_sd.unwrap_or(d.rest_curvature_sd))?,
        bending_stiffness_log_sigma: nonneg(
            "bending_stiffness_log_sigma",
            u.bending_stiffness_log_sigma.unwrap_or(d.bending_stiffness_log_sigma),
        )?,
        friction_range: fr,
        grip_distance_sd: nonneg("grip_distance_sd", u.grip_distance_sd.unwrap_or(d.grip_distance_sd))?,
        grip_angle_sd_deg: nonneg("grip_angle_sd_deg", u.grip_angle_sd_deg.unwrap_or(d.grip_angle_sd_deg))?,
    })
}
