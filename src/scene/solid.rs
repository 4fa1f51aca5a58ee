//! Solids: boxes, convex hulls and closed triangle meshes, placed in world
//! coordinates, with their planar polygons for feature extraction.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::spec::{SolidKind, SolidSpec};
use super::SceneError;

/// One planar polygon of a solid's boundary: indices into the solid's
/// vertices, counter-clockwise seen from outside, and its outward unit normal.
#[derive(Clone, Debug)]
pub struct SolidPolygon {
    /// Vertex indices, counter-clockwise seen from outside.
    pub vertices: Vec<usize>,
    /// Outward unit normal (world frame).
    pub normal: Vector3<f64>,
}

/// What a solid is made of, as the collision module needs it.
#[derive(Clone, Debug)]
pub enum SolidShape {
    /// A box with half extents (m) at a pose (world frame).
    Box {
        /// Half extents, m.
        half_extents: Vector3<f64>,
        /// Pose of the box centre and axes in the world frame.
        pose: Isometry3<f64>,
    },
    /// A convex polyhedron: the solid's vertices are its hull's vertices.
    Convex,
    /// A closed, manifold, outward-oriented triangle mesh (the solid's
    /// polygons are its triangles).
    Mesh,
}

/// One solid of the environment, in world coordinates (m).
#[derive(Clone, Debug)]
pub struct Solid {
    /// Its name: the file's `name`, else `solids[i]`.
    pub name: String,
    /// What kind of solid the file declared.
    pub kind: SolidKind,
    /// Vertices, world frame, m.
    pub vertices: Vec<Point3<f64>>,
    /// Planar boundary polygons; their index is the solid's local face
    /// index (it does not depend on the world transform).
    pub polygons: Vec<SolidPolygon>,
    /// Collision representation.
    pub shape: SolidShape,
}

/// A bad value in a solid, reported against its field.
pub(crate) struct FieldError {
    pub field: String,
    pub line: Option<usize>,
    pub expected: String,
}

type Res<T> = Result<T, FieldError>;

fn ferr(field: &str, line: Option<usize>, expected: impl Into<String>) -> FieldError {
    FieldError { field: field.to_string(), line, expected: expected.into() }
}

fn finite3(v: &[f64; 3], field: &str, line: Option<usize>) -> Res<Vector3<f64>> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::new(v[0], v[1], v[2]))
    } else {
        Err(ferr(field, line, format!("three finite numbers, got {v:?}")))
    }
}

/// A rotation from roll-pitch-yaw degrees (R = Rz Ry Rx) or a quaternion
/// [w, x, y, z]; at most one of them.
pub(crate) fn rotation(
    rpy_deg: Option<[f64; 3]>,
    quaternion: Option<[f64; 4]>,
    field: &str,
    line: Option<usize>,
) -> Res<UnitQuaternion<f64>> {
    match (rpy_deg, quaternion) {
        (Some(_), Some(_)) => Err(ferr(field, line, "either rpy_deg or quaternion, not both")),
        (Some(r), None) => {
            let v = finite3(&r, &format!("{field}rpy_deg"), line)?;
            Ok(UnitQuaternion::from_euler_angles(v.x.to_radians(), v.y.to_radians(), v.z.to_radians()))
        }
        (None, Some(q)) => {
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !q.iter().all(|x| x.is_finite()) || (n - 1.0).abs() > 1e-3 {
                return Err(ferr(
                    &format!("{field}quaternion"),
                    line,
                    format!("a unit quaternion [w, x, y, z] (norm within 1e-3 of 1), got {q:?}"),
                ));
            }
            Ok(UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])))
        }
        (None, None) => Ok(UnitQuaternion::identity()),
    }
}

/// Vertex indices of a convex planar point set ordered counter-clockwise
/// about `normal`.
pub(crate) fn order_ccw(points: &[Point3<f64>], idx: &[usize], normal: &Vector3<f64>) -> Vec<usize> {
    let c = idx.iter().fold(Vector3::zeros(), |s, &i| s + points[i].coords) / idx.len() as f64;
    let (e1, e2) = plane_basis(normal);
    let mut with_angle: Vec<(f64, usize)> = idx
        .iter()
        .map(|&i| {
            let d = points[i].coords - c;
            (d.dot(&e2).atan2(d.dot(&e1)), i)
        })
        .collect();
    with_angle.sort_by(|a, b| a.0.total_cmp(&b.0));
    with_angle.into_iter().map(|(_, i)| i).collect()
}

/// A right-handed orthonormal basis (e1, e2) of the plane with normal `n`
/// (e1 x e2 = n), chosen deterministically from n.
pub fn plane_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.6 {
        Vector3::x()
    } else if n.y.abs() < 0.6 {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let e1 = (a - n * a.dot(n)).normalize();
    let e2 = n.cross(&e1);
    (e1, e2)
}

/// Builds solid `index` of the file in world coordinates.
pub(crate) fn build_solid(
    spec: &SolidSpec,
    index: usize,
    line: usize,
    line_of: &dyn Fn(std::ops::Range<usize>) -> usize,
    base_dir: &Path,
    world: &Isometry3<f64>,
) -> Result<Solid, SolidBuildError> {
    let f = format!("solids[{index}].");
    let l = Some(line);
    // The line of a value where it is given, else the solid's.
    let at = |span: std::ops::Range<usize>| Some(line_of(span));
    let kind = *spec.kind.get_ref();
    let not_for = |present: bool, key: &str| -> Res<()> {
        if present {
            Err(ferr(&format!("{f}{key}"), l, format!("no `{key}` for a solid of kind {}", kind_name(kind))))
        } else {
            Ok(())
        }
    };
    let rot_line = spec.rpy_deg.as_ref().map(|s| s.span()).or(spec.quaternion.as_ref().map(|s| s.span()));
    let rot = rotation(
        spec.rpy_deg.as_ref().map(|s| *s.get_ref()),
        spec.quaternion.as_ref().map(|s| *s.get_ref()),
        &f,
        rot_line.map_or(l, at),
    )?;
    let name = spec.name.clone().unwrap_or_else(|| format!("solids[{index}]"));
    match kind {
        SolidKind::Box => {
            not_for(spec.points.is_some(), "points")?;
            not_for(spec.file.is_some(), "file")?;
            not_for(spec.scale.is_some(), "scale")?;
            not_for(spec.translation.is_some(), "translation (a box is placed by `center`)")?;
            let c = spec
                .center
                .as_ref()
                .ok_or_else(|| ferr(&format!("{f}center"), l, "the box centre [x, y, z] (missing)"))?;
            let h = spec
                .half_extents
                .as_ref()
                .ok_or_else(|| ferr(&format!("{f}half_extents"), l, "three positive numbers (missing)"))?;
            let c = finite3(c.get_ref(), &format!("{f}center"), at(c.span()))?;
            let hl = at(h.span());
            let h = *h.get_ref();
            if !h.iter().all(|x| x.is_finite() && *x > 0.0) {
                return Err(ferr(
                    &format!("{f}half_extents"),
                    hl,
                    format!("three positive numbers, got {h:?}"),
                )
                .into());
            }
            let local = Isometry3::from_parts(Translation3::from(c), rot);
            let pose = world * local;
            let he = Vector3::new(h[0], h[1], h[2]);
            let vertices: Vec<Point3<f64>> = (0..8)
                .map(|i| {
                    let s = |bit: usize, v: f64| if i & bit != 0 { v } else { -v };
                    pose * Point3::new(s(1, he.x), s(2, he.y), s(4, he.z))
                })
                .collect();
            // Local face order +x, -x, +y, -y, +z, -z.
            let mut polygons = Vec::with_capacity(6);
            for axis in 0..3 {
                for sign in [1.0, -1.0] {
                    let bit = 1 << axis;
                    let idx: Vec<usize> = (0..8).filter(|i| (i & bit != 0) == (sign > 0.0)).collect();
                    let mut ln = Vector3::zeros();
                    ln[axis] = sign;
                    let normal = pose.rotation * ln;
                    polygons.push(SolidPolygon { vertices: order_ccw(&vertices, &idx, &normal), normal });
                }
            }
            Ok(Solid { name, kind, vertices, polygons, shape: SolidShape::Box { half_extents: he, pose } })
        }
        SolidKind::Convex => {
            not_for(spec.center.is_some(), "center (a convex solid is placed by `translation`)")?;
            not_for(spec.half_extents.is_some(), "half_extents")?;
            not_for(spec.file.is_some(), "file")?;
            not_for(spec.scale.is_some(), "scale")?;
            let pts = spec
                .points
                .as_ref()
                .ok_or_else(|| ferr(&format!("{f}points"), l, "a list of [x, y, z] points (missing)"))?;
            let pl = at(pts.span());
            let mut local = Vec::new();
            for (k, p) in pts.get_ref().iter().enumerate() {
                local.push(Point3::from(finite3(p, &format!("{f}points[{k}]"), pl)?));
            }
            let t = match &spec.translation {
                Some(t) => finite3(t.get_ref(), &format!("{f}translation"), at(t.span()))?,
                None => Vector3::zeros(),
            };
            let pose = world * Isometry3::from_parts(Translation3::from(t), rot);
            let (hull_pts, polys) =
                convex_polygons(&local).map_err(|e| ferr(&format!("{f}points"), pl, e))?;
            let vertices: Vec<Point3<f64>> = hull_pts.iter().map(|p| pose * p).collect();
            let polygons = polys
                .into_iter()
                .map(|(vertices, n)| SolidPolygon { vertices, normal: pose.rotation * n })
                .collect();
            Ok(Solid { name, kind, vertices, polygons, shape: SolidShape::Convex })
        }
        SolidKind::Mesh => {
            not_for(spec.center.is_some(), "center (a mesh is placed by `translation`)")?;
            not_for(spec.half_extents.is_some(), "half_extents")?;
            not_for(spec.points.is_some(), "points")?;
            let file = spec
                .file
                .as_ref()
                .ok_or_else(|| ferr(&format!("{f}file"), l, "the path of an OBJ or STL file (missing)"))?;
            let scale = match &spec.scale {
                Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 => *s.get_ref(),
                Some(s) => {
                    return Err(ferr(
                        &format!("{f}scale"),
                        at(s.span()),
                        format!("a positive number, got {}", s.get_ref()),
                    )
                    .into())
                }
                None => 1.0,
            };
            let t = match &spec.translation {
                Some(t) => finite3(t.get_ref(), &format!("{f}translation"), at(t.span()))?,
                None => Vector3::zeros(),
            };
            let pose = world * Isometry3::from_parts(Translation3::from(t), rot);
            let path = base_dir.join(file.get_ref());
            let file_line = line_of(file.span());
            let mesh_err = |problem: String| SolidBuildError::Mesh {
                field: format!("{f}file"),
                line: file_line,
                mesh: path.display().to_string(),
                problem,
            };
            let (verts, tris) = load_mesh(&path).map_err(mesh_err)?;
            let (verts, tris) = validate_mesh(verts, tris).map_err(mesh_err)?;
            let vertices: Vec<Point3<f64>> =
                verts.iter().map(|p| pose * Point3::from(p.coords * scale)).collect();
            let polygons = tris
                .iter()
                .map(|t| {
                    let n = (vertices[t[1]] - vertices[t[0]])
                        .cross(&(vertices[t[2]] - vertices[t[0]]))
                        .normalize();
                    SolidPolygon { vertices: t.to_vec(), normal: n }
                })
                .collect();
            Ok(Solid { name, kind, vertices, polygons, shape: SolidShape::Mesh })
        }
    }
}

/// Why a solid could not be built.
pub(crate) enum SolidBuildError {
    Field(FieldError),
    Mesh { field: String, line: usize, mesh: String, problem: String },
}

impl From<FieldError> for SolidBuildError {
    fn from(e: FieldError) -> Self {
        SolidBuildError::Field(e)
    }
}

impl SolidBuildError {
    pub(crate) fn into_scene_error(self, file: &str) -> SceneError {
        match self {
            SolidBuildError::Field(e) => SceneError::Invalid {
                file: file.to_string(),
                line: e.line,
                field: e.field,
                expected: e.expected,
            },
            SolidBuildError::Mesh { field, line, mesh, problem } => {
                SceneError::Mesh { file: file.to_string(), line, field, mesh, problem }
            }
        }
    }
}

fn kind_name(k: SolidKind) -> &'static str {
    match k {
        SolidKind::Box => "box",
        SolidKind::Convex => "convex",
        SolidKind::Mesh => "mesh",
    }
}

/// Hull of `points`: the hull's vertices and its faces as convex polygons
/// (coplanar hull triangles merged), each with its outward normal.
#[allow(clippy::type_complexity)]
fn convex_polygons(
    points: &[Point3<f64>],
) -> Result<(Vec<Point3<f64>>, Vec<(Vec<usize>, Vector3<f64>)>), String> {
    if points.len() < 4 {
        return Err(format!("at least 4 points spanning a volume, got {}", points.len()));
    }
    let scale = bbox_diagonal(points);
    let tol = 1e-9 * scale.max(1e-3);
    if affine_extent(points) <= tol {
        return Err("points that span a volume (these are coplanar: zero volume)".into());
    }
    let (hull, tris) = super::collide::convex_hull(points)?;
    let mut planes: Vec<(Vector3<f64>, f64)> = Vec::new();
    for t in &tris {
        let n = (hull[t[1]] - hull[t[0]]).cross(&(hull[t[2]] - hull[t[0]]));
        let norm = n.norm();
        if norm <= tol * tol {
            continue;
        }
        let n = n / norm;
        let d = n.dot(&hull[t[0]].coords);
        if !planes.iter().any(|(m, e)| m.dot(&n) > 1.0 - 1e-9 && (e - d).abs() <= tol) {
            planes.push((n, d));
        }
    }
    let mut polys = Vec::new();
    for (n, d) in planes {
        let idx: Vec<usize> =
            (0..hull.len()).filter(|&i| (n.dot(&hull[i].coords) - d).abs() <= tol * 10.0).collect();
        if idx.len() >= 3 {
            polys.push((order_ccw(&hull, &idx, &n), n));
        }
    }
    Ok((hull, polys))
}

/// Diagonal of the bounding box of `points`, m.
pub(crate) fn bbox_diagonal(points: &[Point3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    (hi - lo).norm()
}

/// The smallest of: the spread of the points, their distance from the line
/// through the farthest pair, from the plane through three of them. Zero
/// when the points do not span a volume.
fn affine_extent(points: &[Point3<f64>]) -> f64 {
    let p0 = points[0];
    let far = |f: &dyn Fn(&Point3<f64>) -> f64| -> (usize, f64) {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, f(p)))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a })
    };
    let (i1, d1) = far(&|p| (p - p0).norm());
    if d1 == 0.0 {
        return 0.0;
    }
    let u = (points[i1] - p0) / d1;
    let (i2, d2) = far(&|p| {
        let w = p - p0;
        (w - u * w.dot(&u)).norm()
    });
    if d2 == 0.0 {
        return 0.0;
    }
    let n = u.cross(&(points[i2] - p0)).normalize();
    let (_, d3) = far(&|p| (p - p0).dot(&n).abs());
    d1.min(d2).min(d3)
}

type RawMesh = (Vec<Point3<f64>>, Vec<[usize; 3]>);

/// Reads an OBJ (tobj) or STL (stl_io) file into vertices and triangles.
fn load_mesh(path: &Path) -> Result<RawMesh, String> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !path.exists() {
        return Err("file not found".into());
    }
    match ext.as_str() {
        "obj" => {
            let opts = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
            let (models, _) =
                tobj::load_obj(path, &opts).map_err(|e| format!("not a readable OBJ file: {e}"))?;
            let mut verts = Vec::new();
            let mut tris = Vec::new();
            for m in models {
                let base = verts.len();
                let p = &m.mesh.positions;
                for c in p.chunks(3) {
                    if c.len() == 3 {
                        verts.push(Point3::new(c[0] as f64, c[1] as f64, c[2] as f64));
                    }
                }
                for t in m.mesh.indices.chunks(3) {
                    if t.len() == 3 {
                        tris.push([base + t[0] as usize, base + t[1] as usize, base + t[2] as usize]);
                    }
                }
            }
            Ok((verts, tris))
        }
        "stl" => {
            let mut f = std::fs::File::open(path).map_err(|e| format!("cannot open: {e}"))?;
            let m = stl_io::read_stl(&mut f).map_err(|e| format!("not a readable STL file: {e}"))?;
            let verts =
                m.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect();
            let tris = m.faces.iter().map(|t| t.vertices).collect();
            Ok((verts, tris))
        }
        _ => Err(format!("expected an .obj or .stl file, got extension `{ext}`")),
    }
}

/// Welds coincident vertices and checks that the mesh is a closed,
/// manifold, consistently oriented surface without degenerate triangles that
/// encloses a volume; turns it outward if it is inside out.
pub(crate) fn validate_mesh(verts: Vec<Point3<f64>>, tris: Vec<[usize; 3]>) -> Result<RawMesh, String> {
    if tris.is_empty() {
        return Err("no triangles".into());
    }
    if let Some((i, p)) = verts.iter().enumerate().find(|(_, p)| !p.coords.iter().all(|x| x.is_finite())) {
        return Err(format!("vertex {i} is not finite: {:?}", p.coords.as_slice()));
    }
    // Weld exactly coincident vertices (OBJ writers often repeat them).
    let mut welded: Vec<Point3<f64>> = Vec::new();
    let mut map = Vec::with_capacity(verts.len());
    let mut seen: HashMap<[u64; 3], usize> = HashMap::new();
    for p in &verts {
        let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        let id = *seen.entry(key).or_insert_with(|| {
            welded.push(*p);
            welded.len() - 1
        });
        map.push(id);
    }
    let mut out = Vec::with_capacity(tris.len());
    for (k, t) in tris.iter().enumerate() {
        if t.iter().any(|&i| i >= map.len()) {
            return Err(format!("triangle {k} refers to a missing vertex"));
        }
        out.push([map[t[0]], map[t[1]], map[t[2]]]);
    }
    let diag = bbox_diagonal(&welded);
    for (k, t) in out.iter().enumerate() {
        let a = (welded[t[1]] - welded[t[0]]).cross(&(welded[t[2]] - welded[t[0]])).norm() / 2.0;
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || a <= 1e-12 * diag * diag {
            return Err(format!("triangle {k} is degenerate (zero area)"));
        }
    }
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for (k, t) in out.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if let Some(other) = directed.insert((a, b), k) {
                let users = out
                    .iter()
                    .filter(|u| {
                        (0..3).any(|j| {
                            let (p, q) = (u[j], u[(j + 1) % 3]);
                            (p == a && q == b) || (p == b && q == a)
                        })
                    })
                    .count();
                return Err(if users > 2 {
                    format!(
                        "not manifold: the edge between vertices {a} and {b} is shared by {users} triangles"
                    )
                } else {
                    format!(
                        "not consistently oriented: triangles {other} and {k} run through the edge {a}->{b} in the same direction"
                    )
                });
            }
        }
    }
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            return Err(format!(
                "not closed: the edge between vertices {a} and {b} borders only one triangle"
            ));
        }
    }
    let volume: f64 = out
        .iter()
        .map(|t| welded[t[0]].coords.dot(&welded[t[1]].coords.cross(&welded[t[2]].coords)) / 6.0)
        .sum();
    if volume.abs() <= 1e-12 * diag.powi(3) {
        return Err("encloses no volume".into());
    }
    if volume < 0.0 {
        for t in &mut out {
            t.swap(1, 2);
        }
    }
    Ok((welded, out))
}
