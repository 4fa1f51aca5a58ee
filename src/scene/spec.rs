//! The scene file as written: a serde image of the TOML, kept apart from the
//! geometry built from it ([`super::Scene::build`]).
//!
//! Every table rejects unknown keys, and the values that are checked later
//! carry their source span so that a build error can name the line.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::SceneError;

/// A parsed scene file. Lengths in metres, angles in degrees, scene
/// coordinates (before any world transform), Z up.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// A short name of the scene.
    pub name: Option<String>,
    /// Free text for people.
    pub description: Option<String>,
    /// The solids whose union is the environment.
    pub solids: Vec<Spanned<SolidSpec>>,
    /// Face names, each given by a point (m) on the face.
    #[serde(default)]
    pub faces: BTreeMap<String, Spanned<[f64; 3]>>,
    /// Named holes (bores) into the environment, used by goals.
    #[serde(default)]
    pub holes: BTreeMap<String, Spanned<HoleSpec>>,
    /// The cable.
    pub cable: Spanned<CableSpec>,
    /// The tasks, by name.
    #[serde(default)]
    pub tasks: BTreeMap<String, Spanned<TaskSpec>>,
    /// The uncertainty model; every number has the DESIGN §6 default.
    #[serde(default)]
    pub uncertainty: UncertaintySpec,
}

/// The kinds of solid a scene can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolidKind {
    /// A rectangular box: `center`, `half_extents`, optional rotation.
    Box,
    /// The convex hull of `points`, optional `translation` and rotation.
    Convex,
    /// A closed triangle mesh from an OBJ or STL `file`, optional `scale`,
    /// `translation` and rotation.
    Mesh,
}

/// One solid as written. Which keys apply depends on `kind`; a key that does
/// not apply is an error.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolidSpec {
    /// What the solid is.
    pub kind: Spanned<SolidKind>,
    /// An optional name, e.g. for per-solid references.
    pub name: Option<String>,
    /// Box centre, m.
    pub center: Option<Spanned<[f64; 3]>>,
    /// Box half extents along its local axes, m.
    pub half_extents: Option<Spanned<[f64; 3]>>,
    /// Convex: the points (m, local frame) whose hull is the solid.
    pub points: Option<Spanned<Vec<[f64; 3]>>>,
    /// Mesh: path of the OBJ or STL file, relative to the scene file.
    pub file: Option<Spanned<String>>,
    /// Mesh: factor from file units to metres (default 1).
    pub scale: Option<Spanned<f64>>,
    /// Convex or mesh: translation of the local frame, m.
    pub translation: Option<Spanned<[f64; 3]>>,
    /// Rotation as roll, pitch, yaw about fixed x, y, z (R = Rz Ry Rx), degrees.
    pub rpy_deg: Option<Spanned<[f64; 3]>>,
    /// Rotation as a unit quaternion [w, x, y, z].
    pub quaternion: Option<Spanned<[f64; 4]>>,
}

/// A hole (bore) as written: a rectangular opening in the plane of a named
/// face and a prismatic bore behind it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleSpec {
    /// The face whose plane holds the opening.
    pub face: String,
    /// Centre of the opening rectangle, m.
    pub center: [f64; 3],
    /// Direction into the bore (normalised on build).
    pub axis: [f64; 3],
    /// Direction of the opening's first side (perpendicular to `axis`).
    pub width_direction: [f64; 3],
    /// Opening size [along width_direction, along axis x width_direction], m.
    pub size: [f64; 2],
    /// Depth of the bore along `axis`, m.
    pub depth: f64,
}

/// The cable as written; field names as in [`crate::dlo::Dlo`].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableSpec {
    /// m
    pub length: f64,
    /// m
    pub radius: f64,
    /// N m^2
    pub bending_stiffness: f64,
    /// kg/m
    pub mass_per_length: f64,
    /// dimensionless
    pub friction: f64,
    /// Number of segments (default 50).
    #[serde(default = "default_segments")]
    pub segments: usize,
    /// 1/m (default straight).
    #[serde(default)]
    pub rest_curvature: [f64; 2],
}

fn default_segments() -> usize {
    50
}

/// A gripper pose as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position of the grip point, m.
    pub position: [f64; 3],
    /// Orientation as roll, pitch, yaw (R = Rz Ry Rx), degrees.
    pub rpy_deg: Option<[f64; 3]>,
    /// Orientation as a unit quaternion [w, x, y, z].
    pub quaternion: Option<[f64; 4]>,
}

/// A task as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// The gripper pose at the start. Its +x axis is the cable tangent at
    /// the grip point, pointing toward the manipulated end.
    pub start: PoseSpec,
    /// Where the cable is held.
    pub grip: GripSpec,
    /// What counts as done.
    pub goal: GoalSpec,
}

/// A grip as written; fields as in [`crate::dlo::Grip`].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripSpec {
    /// The manipulated end.
    pub end: crate::dlo::CableEnd,
    /// Arc length from that end to the grip point, m.
    pub distance: f64,
}

/// A goal as written: one cable end inside a declared hole, or one cable
/// end touching a named feature.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// The cable end the goal is about.
    pub end: crate::dlo::CableEnd,
    /// A hole name (see `[holes]`).
    pub hole: Option<String>,
    /// With `hole`: how deep the end must be inside the bore, m.
    pub min_depth: Option<f64>,
    /// With `hole`: largest angle between the end's outward tangent and the
    /// bore axis, degrees (default: any).
    pub max_angle_deg: Option<f64>,
    /// A feature name (F.., E.., V..).
    pub feature: Option<String>,
    /// With `feature`: largest distance from the end point to it, m
    /// (default: 1.5 cable radii).
    pub tolerance: Option<f64>,
}

/// Normal noise on a pose, standard deviations.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseNoiseSpec {
    /// Translation standard deviations along x, y, z, m.
    pub translation_sd: Option<[f64; 3]>,
    /// Rotation standard deviations about x, y, z, degrees.
    pub rotation_sd_deg: Option<[f64; 3]>,
}

/// The uncertainty model as written; missing numbers take DESIGN §6 defaults.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// Pose noise of the whole environment.
    pub environment: Option<PoseNoiseSpec>,
    /// Rest curvature magnitude standard deviation, 1/m.
    pub rest_curvature_sd: Option<f64>,
    /// Sigma of the log-normal factor on EI.
    pub bending_stiffness_log_sigma: Option<f64>,
    /// Uniform range of mu.
    pub friction_range: Option<[f64; 2]>,
    /// Grip point standard deviation along the cable, m.
    pub grip_distance_sd: Option<f64>,
    /// Grip angle standard deviation, degrees.
    pub grip_angle_sd_deg: Option<f64>,
}

/// 1-based line number of byte offset `pos` in `text`.
pub fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// The line of `field` (a dotted path such as `cable.segments` or
/// `tasks.A.start.position`) in the table that begins on `table_line`:
/// the first line of that table, before the next table header, that sets
/// the path's most specific key found (`segments = ...`; for a key inside
/// an inline table, the line of the inline table's own key). The table's
/// line where none is found.
pub fn field_line(text: &str, table_line: usize, field: &str) -> usize {
    let lines: Vec<&str> = text.lines().collect();
    let body: Vec<(usize, &str)> = lines
        .iter()
        .enumerate()
        .skip(table_line)
        .take_while(|(_, l)| !l.trim_start().starts_with('['))
        .map(|(i, l)| (i + 1, l.trim_start()))
        .collect();
    let keys: Vec<&str> = field.split('.').map(|k| k.split('[').next().unwrap_or(k)).collect();
    for key in keys.iter().rev().filter(|k| !k.is_empty()) {
        let sets = |l: &str| l.strip_prefix(key).is_some_and(|r| r.trim_start().starts_with('='));
        if let Some((n, _)) = body.iter().find(|(_, l)| sets(l)) {
            return *n;
        }
    }
    table_line
}

/// `e` with its line moved from the table's to the field's ([`field_line`]).
pub fn at_field_line(e: SceneError, text: &str) -> SceneError {
    match e {
        SceneError::Invalid { file, line: Some(l), field, expected } => {
            SceneError::Invalid { line: Some(field_line(text, l, &field)), file, field, expected }
        }
        other => other,
    }
}

impl SceneSpec {
    /// Parses scene text; `file` only names the source in errors.
    pub fn parse(text: &str, file: &str) -> Result<SceneSpec, SceneError> {
        toml::from_str(text).map_err(|e| SceneError::Syntax {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })
    }

    /// Reads and parses a scene file.
    pub fn read(path: &Path) -> Result<(SceneSpec, String), SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| SceneError::Read { file: file.clone(), source })?;
        Ok((SceneSpec::parse(&text, &file)?, text))
    }
}

#[cfg(test)]
mod tests {
    use super::field_line;

    #[test]
    fn a_field_error_points_at_the_fields_line() {
        let text = "[cable]\nlength = 0.4\n  segments = 0\n\n[tasks.A]\nstart = { position = [0, 0, 1] }\ngrip = { end = \"start\", distance = 0.06 }\n";
        assert_eq!(field_line(text, 1, "cable.segments"), 3);
        assert_eq!(field_line(text, 1, "cable.length"), 2);
        // Inside an inline table: the inline table's key.
        assert_eq!(field_line(text, 5, "tasks.A.start.position"), 6);
        assert_eq!(field_line(text, 5, "tasks.A.grip.distance"), 7);
        // Not in the table (the next header ends it): the table's line.
        assert_eq!(field_line(text, 1, "cable.radius"), 1);
        assert_eq!(field_line(text, 5, "tasks.A"), 5);
    }
}
