//! The scene: a polyhedral environment (a union of solids) with the paper's
//! named features, the cable, the tasks and the uncertainty model.
//!
//! [`SceneSpec`] is the file as written (TOML, [`spec`]); [`Scene::build`]
//! turns it into an immutable [`Scene`] in world coordinates: solids and
//! their collision shapes ([`collide`], the only module that calls parry),
//! faces, edges and vertices of the union ([`features`]) named as in the
//! paper ([`naming`]), holes, goals and tasks.

pub mod collide;
pub mod features;
pub mod naming;
pub mod solid;
pub mod spec;
pub mod task;

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::dlo::Dlo;
pub use collide::{ConvexEdge, SurfaceFeature, SurfacePoint};
pub use solid::{Solid, SolidPolygon, SolidShape};
pub use spec::{SceneSpec, SolidKind};
pub use task::{Goal, Hole, PoseNoise, Task, Uncertainty};

/// Radius of the gripper's collision sphere around the grip point, m
/// (DESIGN §4, as in the paper's PbD system).
pub const GRIPPER_RADIUS: f64 = 0.015;

/// Why a scene could not be read or built. Every message names the file,
/// and the field and line where known.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The scene file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid TOML, or not the expected structure (toml's message
    /// carries line, column and the offending key).
    #[error("{file}: {message}")]
    Syntax {
        /// The scene file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of its range.
    #[error("{file}: {}{field}: expected {expected}", line.map(|l| format!("line {l}: ")).unwrap_or_default())]
    Invalid {
        /// The scene file.
        file: String,
        /// Line of the value, 1-based, where known.
        line: Option<usize>,
        /// Dotted path of the field, e.g. `solids[3].half_extents`.
        field: String,
        /// What was expected (and what was found).
        expected: String,
    },
    /// A mesh file that is missing or not a closed, manifold, consistently
    /// oriented, non-degenerate surface.
    #[error("{file}: line {line}: {field}: mesh {mesh}: {problem}")]
    Mesh {
        /// The scene file.
        file: String,
        /// Line of the solid's `file` key.
        line: usize,
        /// The field, e.g. `solids[0].file`.
        field: String,
        /// The mesh file's path.
        mesh: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The solids' union could not be decomposed into features.
    #[error("{file}: geometry: {message}")]
    Geometry {
        /// The scene file.
        file: String,
        /// What went wrong.
        message: String,
    },
}

/// Index of a face in [`Scene::faces`].
pub type FaceId = usize;
/// Index of an edge in [`Scene::edges`].
pub type EdgeId = usize;
/// Index of a vertex in [`Scene::vertices`].
pub type VertexId = usize;

/// A reference to one named feature of the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FeatureRef {
    /// A face.
    Face(FaceId),
    /// An edge.
    Edge(EdgeId),
    /// A vertex.
    Vertex(VertexId),
}

/// A face: a maximal connected planar region of the union's boundary with
/// one outward normal.
#[derive(Clone, Debug)]
pub struct Face {
    /// Its name, `F<n>`.
    pub name: String,
    /// n of `F<n>`.
    pub number: usize,
    /// Outward unit normal (into free space).
    pub normal: Vector3<f64>,
    /// Area, m^2.
    pub area: f64,
    /// Boundary loops, world frame, m: the outer loop (counter-clockwise
    /// about the normal) then the holes (clockwise).
    pub outline: Vec<Vec<Point3<f64>>>,
    /// The edges bounding it.
    pub edges: Vec<EdgeId>,
    /// The vertices on its boundary.
    pub vertices: Vec<VertexId>,
    raw: features::RawFace,
}

/// An edge: a straight segment where two faces meet.
#[derive(Clone, Debug)]
pub struct Edge {
    /// Its name, `E<i><j>`.
    pub name: String,
    /// The two faces, lower face number first.
    pub faces: [FaceId; 2],
    /// End points, world frame, m.
    pub ends: [Point3<f64>; 2],
    /// Vertices at `ends` (none where fewer than three faces meet).
    pub vertices: [Option<VertexId>; 2],
    /// Length, m.
    pub length: f64,
    /// The angle between the two faces measured through free space,
    /// degrees: 90 in a floor-wall corner, 270 on a box's top edge.
    pub free_angle_deg: f64,
    /// Whether the edge is convex (free-space angle above 180 degrees).
    pub convex: bool,
}

/// A vertex: a point where three or more faces meet.
#[derive(Clone, Debug)]
pub struct Vertex {
    /// Its name, `V<i><j><k>`.
    pub name: String,
    /// Position, world frame, m.
    pub position: Point3<f64>,
    /// The faces meeting here, by face number.
    pub faces: Vec<FaceId>,
    /// The edges ending here.
    pub edges: Vec<EdgeId>,
}

/// The environment and everything the file says about the task: immutable
/// once built. World frame, metres.
#[derive(Debug)]
pub struct Scene {
    name: String,
    file: String,
    world: Isometry3<f64>,
    solids: Vec<Solid>,
    faces: Vec<Face>,
    edges: Vec<Edge>,
    vertices: Vec<Vertex>,
    holes: Vec<Hole>,
    cable: Dlo,
    tasks: Vec<Task>,
    uncertainty: Uncertainty,
    tolerance: f64,
    pub(crate) collision: collide::Collision,
}

/// Tolerance for a face-name point's distance from its face, m.
pub(super) const NAME_TOL: f64 = 1e-6;

/// The scene file a path names: the path itself, or for a folder (such as
/// `scenes/paper_block`) the `scene.toml` in it.
pub fn scene_file(path: &Path) -> std::path::PathBuf {
    if path.is_dir() {
        path.join("scene.toml")
    } else {
        path.to_path_buf()
    }
}

impl Scene {
    /// Reads and builds a scene file (or a folder's `scene.toml`) with the
    /// identity world transform.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Scene::load_with(path, &Isometry3::identity())
    }

    /// Reads and builds a scene file (or a folder's `scene.toml`), the whole
    /// scene moved by `world`.
    pub fn load_with(path: &Path, world: &Isometry3<f64>) -> Result<Scene, SceneError> {
        let path = &scene_file(path);
        let (spec, text) = SceneSpec::read(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Scene::build(&spec, &text, &path.display().to_string(), base, world)
    }

    /// Builds the scene from its parsed file. `text` is the file's text (for
    /// line numbers), `file` its name in messages, `base_dir` the folder mesh
    /// paths are relative to, `world` a rigid motion applied to the whole
    /// scene (solids, face-name points, holes, task poses).
    pub fn build(
        spec: &SceneSpec,
        text: &str,
        file: &str,
        base_dir: &Path,
        world: &Isometry3<f64>,
    ) -> Result<Scene, SceneError> {
        let line = |span: std::ops::Range<usize>| spec::line_of(text, span.start);
        let invalid = |line: Option<usize>, field: String, expected: String| SceneError::Invalid {
            file: file.to_string(),
            line,
            field,
            expected,
        };
        if spec.solids.is_empty() {
            return Err(invalid(None, "solids".into(), "at least one [[solids]] table".into()));
        }
        let mut solids = Vec::new();
        for (i, s) in spec.solids.iter().enumerate() {
            let solid = solid::build_solid(s.get_ref(), i, line(s.span()), &line, base_dir, world)
                .map_err(|e| e.into_scene_error(file))?;
            solids.push(solid);
        }
        let all: Vec<Point3<f64>> = solids.iter().flat_map(|s| s.vertices.iter().cloned()).collect();
        let scale = solid::bbox_diagonal(&all).max(1e-3);
        let tolerance = 1e-8 * scale;
        let collision = collide::Collision::new(&solids)
            .map_err(|message| SceneError::Geometry { file: file.to_string(), message })?;
        let raw = features::extract(&solids, tolerance)
            .map_err(|message| SceneError::Geometry { file: file.to_string(), message })?;

        // Cable.
        let c = spec.cable.get_ref();
        let cable = Dlo {
            length: c.length,
            radius: c.radius,
            bending_stiffness: c.bending_stiffness,
            mass_per_length: c.mass_per_length,
            friction: c.friction,
            segments: c.segments,
            rest_curvature: c.rest_curvature,
        };
        cable.validate().map_err(|e| {
            let field = format!("cable.{}", e.field);
            let at = spec::field_line(text, line(spec.cable.span()), &field);
            invalid(Some(at), field, format!("{}, got {}", e.expected, e.value))
        })?;

        let mut scene = Scene {
            name: spec.name.clone().unwrap_or_else(|| {
                base_dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
            }),
            file: file.to_string(),
            world: *world,
            solids,
            faces: Vec::new(),
            edges: Vec::new(),
            vertices: Vec::new(),
            holes: Vec::new(),
            cable,
            tasks: Vec::new(),
            uncertainty: Uncertainty::default(),
            tolerance,
            collision,
        };
        scene.name_features(raw, spec, text)?;
        scene.build_holes(spec, text).map_err(|e| spec::at_field_line(e, text))?;
        scene.build_tasks(spec, text).map_err(|e| spec::at_field_line(e, text))?;
        scene.uncertainty = task::uncertainty(&spec.uncertainty).map_err(|(f, e)| invalid(None, f, e))?;
        Ok(scene)
    }

    fn invalid(
        &self,
        line: Option<usize>,
        field: impl Into<String>,
        expected: impl Into<String>,
    ) -> SceneError {
        SceneError::Invalid { file: self.file.clone(), line, field: field.into(), expected: expected.into() }
    }

    fn name_features(
        &mut self,
        raw: features::RawFeatures,
        spec: &SceneSpec,
        text: &str,
    ) -> Result<(), SceneError> {
        let world = self.world;
        let nf = raw.faces.len();
        let mut number: Vec<Option<usize>> = vec![None; nf];
        let mut given: Vec<Option<String>> = vec![None; nf];
        for (name, point) in &spec.faces {
            let l = Some(spec::line_of(text, point.span().start));
            let field = format!("faces.{name}");
            let n = naming::face_number(name)
                .ok_or_else(|| self.invalid(l, &field, "a face name F<n> with n a positive integer"))?;
            let pv = point.get_ref();
            if !pv.iter().all(|x| x.is_finite()) {
                return Err(self.invalid(l, &field, format!("a point of three finite numbers, got {pv:?}")));
            }
            let p = world * Point3::new(pv[0], pv[1], pv[2]);
            let hits: Vec<usize> = (0..nf).filter(|&f| face_contains(&raw.faces[f], &p, NAME_TOL)).collect();
            match hits.as_slice() {
                [] => {
                    return Err(self.invalid(
                        l,
                        &field,
                        format!("a point on a face of the scene; {pv:?} lies on no face"),
                    ))
                }
                [f] => {
                    if let Some(other) = &given[*f] {
                        return Err(self.invalid(
                            l,
                            &field,
                            format!("a point on a face not yet named; it names the same face as {other}"),
                        ));
                    }
                    if let Some(other) = given.iter().flatten().find(|o| naming::face_number(o) == Some(n)) {
                        return Err(self.invalid(
                            l,
                            &field,
                            format!("a name not used twice ({other} has number {n})"),
                        ));
                    }
                    number[*f] = Some(n);
                    given[*f] = Some(name.clone());
                }
                _ => {
                    return Err(self.invalid(
                        l,
                        &field,
                        format!(
                            "a point inside one face; {pv:?} lies on the boundary of {} faces",
                            hits.len()
                        ),
                    ))
                }
            }
        }
        let grid = self.tolerance * 10.0;
        let mut order: Vec<usize> = (0..nf).filter(|&f| number[f].is_none()).collect();
        let centroid = |f: usize| {
            let c = &raw.faces[f].contours[0];
            let s = c.iter().fold([0.0, 0.0], |a, q| [a[0] + q[0], a[1] + q[1]]);
            naming::scene_key(
                &world,
                &raw.faces[f].lift(&[s[0] / c.len() as f64, s[1] / c.len() as f64]),
                grid,
            )
        };
        order.sort_by_key(|&f| (raw.faces[f].key, centroid(f)));
        let mut next = 1;
        for f in order {
            while number.contains(&Some(next)) {
                next += 1;
            }
            number[f] = Some(next);
        }
        let number: Vec<usize> = number.into_iter().map(|n| n.unwrap_or(0)).collect();

        let edge_bases: Vec<String> = raw
            .edges
            .iter()
            .map(|e| {
                let mut n = [number[e.faces[0]], number[e.faces[1]]];
                n.sort();
                naming::compose('E', &n)
            })
            .collect();
        let edge_names = naming::assign_with_suffixes(&edge_bases, |i| {
            let e = &raw.edges[i];
            let len = ((e.b - e.a).norm() / grid).round() as i64;
            (std::cmp::Reverse(len), naming::scene_key(&world, &nalgebra::center(&e.a, &e.b), grid))
        });
        let vertex_bases: Vec<String> = raw
            .vertices
            .iter()
            .map(|v| {
                let mut n: Vec<usize> = v.faces.iter().map(|&f| number[f]).collect();
                n.sort();
                naming::compose('V', &n)
            })
            .collect();
        let vertex_names = naming::assign_with_suffixes(&vertex_bases, |i| {
            naming::scene_key(&world, &raw.vertices[i].position, grid)
        });

        self.faces = raw
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| Face {
                name: format!("F{}", number[i]),
                number: number[i],
                normal: f.normal,
                area: f.area,
                outline: f.contours.iter().map(|c| c.iter().map(|q| f.lift(q)).collect()).collect(),
                edges: Vec::new(),
                vertices: Vec::new(),
                raw: f.clone(),
            })
            .collect();
        self.edges = raw
            .edges
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let swap = number[e.faces[0]] > number[e.faces[1]];
                let faces = if swap { [e.faces[1], e.faces[0]] } else { e.faces };
                Edge {
                    name: edge_names[i].clone(),
                    faces,
                    ends: [e.a, e.b],
                    vertices: raw.edge_vertices[i],
                    length: (e.b - e.a).norm(),
                    free_angle_deg: e.free_angle_deg,
                    convex: e.free_angle_deg > 180.0,
                }
            })
            .collect();
        self.vertices = raw
            .vertices
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let mut faces = v.faces.clone();
                faces.sort_by_key(|&f| number[f]);
                Vertex { name: vertex_names[i].clone(), position: v.position, faces, edges: v.edges.clone() }
            })
            .collect();
        for (ei, e) in self.edges.iter().enumerate() {
            for f in e.faces {
                self.faces[f].edges.push(ei);
            }
        }
        for (vi, v) in self.vertices.iter().enumerate() {
            for &f in &v.faces {
                self.faces[f].vertices.push(vi);
            }
        }
        // Present features in name order.
        self.sort_features();
        Ok(())
    }

    /// Reorders faces, edges and vertices by name (number order for faces)
    /// and remaps every cross reference.
    fn sort_features(&mut self) {
        let mut fo: Vec<usize> = (0..self.faces.len()).collect();
        fo.sort_by_key(|&f| self.faces[f].number);
        let mut eo: Vec<usize> = (0..self.edges.len()).collect();
        eo.sort_by(|&a, &b| feature_order(&self.edges[a].name).cmp(&feature_order(&self.edges[b].name)));
        let mut vo: Vec<usize> = (0..self.vertices.len()).collect();
        vo.sort_by(|&a, &b| {
            feature_order(&self.vertices[a].name).cmp(&feature_order(&self.vertices[b].name))
        });
        let inv = |o: &[usize]| {
            let mut m = vec![0; o.len()];
            for (new, &old) in o.iter().enumerate() {
                m[old] = new;
            }
            m
        };
        let (fm, em, vm) = (inv(&fo), inv(&eo), inv(&vo));
        let mut faces: Vec<Face> = fo.iter().map(|&i| self.faces[i].clone()).collect();
        for f in &mut faces {
            f.edges = f.edges.iter().map(|&e| em[e]).collect();
            f.edges.sort();
            f.vertices = f.vertices.iter().map(|&v| vm[v]).collect();
            f.vertices.sort();
        }
        let mut edges: Vec<Edge> = eo.iter().map(|&i| self.edges[i].clone()).collect();
        for e in &mut edges {
            e.faces = [fm[e.faces[0]], fm[e.faces[1]]];
            e.vertices = [e.vertices[0].map(|v| vm[v]), e.vertices[1].map(|v| vm[v])];
        }
        let mut vertices: Vec<Vertex> = vo.iter().map(|&i| self.vertices[i].clone()).collect();
        for v in &mut vertices {
            v.faces = v.faces.iter().map(|&f| fm[f]).collect();
            v.edges = v.edges.iter().map(|&e| em[e]).collect();
            v.edges.sort();
        }
        self.faces = faces;
        self.edges = edges;
        self.vertices = vertices;
    }

    /// Number of collision pieces: each box and convex solid is one, a
    /// mesh solid is one per triangle.
    pub fn piece_count(&self) -> usize {
        self.collision.piece_count()
    }

    /// The exact distance from `p` to collision piece `piece` (signed,
    /// negative inside), its closest surface point and normal.
    pub fn surface_point(&self, piece: usize, p: &Point3<f64>) -> SurfacePoint {
        self.collision.surface_point(piece, p)
    }

    /// Calls `f(piece, answer)` for every piece whose surface is within
    /// `max_dist` (m) of `p`.
    pub fn surfaces_near(&self, p: &Point3<f64>, max_dist: f64, f: impl FnMut(usize, SurfacePoint)) {
        self.collision.surfaces_near(p, max_dist, f)
    }

    /// Calls `f(piece, edge index, edge)` for every convex edge of a piece
    /// that may come within `max_dist` (m) of the segment [a, b].
    pub fn convex_edges_near(
        &self,
        a: &Point3<f64>,
        b: &Point3<f64>,
        max_dist: f64,
        f: impl FnMut(usize, usize, &ConvexEdge),
    ) {
        self.collision.edges_near(a, b, max_dist, f)
    }

    /// Whether `p` lies inside (or on) a solid.
    pub fn contains_point(&self, p: &Point3<f64>) -> bool {
        self.collision.contains(p)
    }

    /// Signed distance from `p` to the environment, m (negative inside).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.collision.distance(p)
    }

    /// A lower bound on the distance from `p` to the environment, m: the
    /// distance to the nearest piece's bounding box (cheap).
    pub fn clearance_bound(&self, p: &Point3<f64>) -> f64 {
        self.collision.box_clearance(p)
    }

    /// The scene's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The file it was read from (as given).
    pub fn file(&self) -> &str {
        &self.file
    }
    /// The world transform it was built with.
    pub fn world(&self) -> &Isometry3<f64> {
        &self.world
    }
    /// The solids, world frame.
    pub fn solids(&self) -> &[Solid] {
        &self.solids
    }
    /// The faces, in number order.
    pub fn faces(&self) -> &[Face] {
        &self.faces
    }
    /// The edges, in name order.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }
    /// The vertices, in name order.
    pub fn vertices(&self) -> &[Vertex] {
        &self.vertices
    }
    /// The declared holes.
    pub fn holes(&self) -> &[Hole] {
        &self.holes
    }
    /// The cable model.
    pub fn cable(&self) -> &Dlo {
        &self.cable
    }
    /// The tasks, by name order.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }
    /// A task by name.
    pub fn task(&self, name: &str) -> Option<&Task> {
        self.tasks.iter().find(|t| t.name == name)
    }
    /// The uncertainty model.
    pub fn uncertainty(&self) -> &Uncertainty {
        &self.uncertainty
    }
    /// Geometric tolerance used in feature extraction, m.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// A face by name.
    pub fn face_by_name(&self, name: &str) -> Option<FaceId> {
        self.faces.iter().position(|f| f.name == name)
    }
    /// An edge by name.
    pub fn edge_by_name(&self, name: &str) -> Option<EdgeId> {
        self.edges.iter().position(|e| e.name == name)
    }
    /// A vertex by name.
    pub fn vertex_by_name(&self, name: &str) -> Option<VertexId> {
        self.vertices.iter().position(|v| v.name == name)
    }
    /// Any feature by name.
    pub fn feature_by_name(&self, name: &str) -> Option<FeatureRef> {
        self.face_by_name(name)
            .map(FeatureRef::Face)
            .or_else(|| self.edge_by_name(name).map(FeatureRef::Edge))
            .or_else(|| self.vertex_by_name(name).map(FeatureRef::Vertex))
    }
    /// The name of a feature.
    pub fn feature_name(&self, f: FeatureRef) -> &str {
        match f {
            FeatureRef::Face(i) => &self.faces[i].name,
            FeatureRef::Edge(i) => &self.edges[i].name,
            FeatureRef::Vertex(i) => &self.vertices[i].name,
        }
    }

    /// Distance (m) from `p` to a feature (the face region, the edge
    /// segment, the vertex point).
    pub fn distance_to_feature(&self, f: FeatureRef, p: &Point3<f64>) -> f64 {
        match f {
            FeatureRef::Vertex(i) => (p - self.vertices[i].position).norm(),
            FeatureRef::Edge(i) => segment_distance(&self.edges[i].ends, p),
            FeatureRef::Face(i) => {
                let face = &self.faces[i];
                let h = face.normal.dot(&p.coords) - face.raw.offset;
                let q = p - face.normal * h;
                let in_plane = if face_contains(&face.raw, &q, 0.0) {
                    0.0
                } else {
                    face.outline
                        .iter()
                        .flat_map(|l| (0..l.len()).map(move |k| [l[k], l[(k + 1) % l.len()]]))
                        .map(|s| segment_distance(&s, &q))
                        .fold(f64::INFINITY, f64::min)
                };
                (h * h + in_plane * in_plane).sqrt()
            }
        }
    }

    /// Which feature a surface point lies on within `tol` (m): a vertex if
    /// within tol of one, else an edge, else a face; None if it is farther
    /// than tol from every face.
    pub fn locate(&self, p: &Point3<f64>, tol: f64) -> Option<FeatureRef> {
        let nearest = |it: Vec<(FeatureRef, f64)>| {
            it.into_iter().filter(|x| x.1 <= tol).min_by(|a, b| a.1.total_cmp(&b.1)).map(|x| x.0)
        };
        nearest(
            (0..self.vertices.len())
                .map(|i| (FeatureRef::Vertex(i), self.distance_to_feature(FeatureRef::Vertex(i), p)))
                .collect(),
        )
        .or_else(|| {
            nearest(
                (0..self.edges.len())
                    .map(|i| (FeatureRef::Edge(i), self.distance_to_feature(FeatureRef::Edge(i), p)))
                    .collect(),
            )
        })
        .or_else(|| {
            nearest(
                (0..self.faces.len())
                    .map(|i| (FeatureRef::Face(i), self.distance_to_feature(FeatureRef::Face(i), p)))
                    .collect(),
            )
        })
    }
}

/// Sort key for feature names: base letters and numbers, then suffix.
fn feature_order(name: &str) -> (Vec<usize>, String) {
    let body = &name[1..];
    let (nums, suffix): (String, String) = if body.contains('_') {
        let mut parts: Vec<&str> = body.split('_').collect();
        let last = parts.pop().unwrap_or("");
        let digits: String = last.chars().take_while(|c| c.is_ascii_digit()).collect();
        let rest: String = last.chars().skip_while(|c| c.is_ascii_digit()).collect();
        parts.push(&last[..digits.len()]);
        (parts.join(","), rest)
    } else {
        let digits: String = body.chars().take_while(|c| c.is_ascii_digit()).collect();
        let rest: String = body.chars().skip_while(|c| c.is_ascii_digit()).collect();
        (digits.chars().map(|c| c.to_string()).collect::<Vec<_>>().join(","), rest)
    };
    (nums.split(',').filter_map(|s| s.parse().ok()).collect(), suffix)
}

fn segment_distance(s: &[Point3<f64>; 2], p: &Point3<f64>) -> f64 {
    let d = s[1] - s[0];
    let t =
        if d.norm_squared() > 0.0 { ((p - s[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
    (p - (s[0] + d * t)).norm()
}

/// Whether `p` lies on the face region within `tol` (m): near its plane and
/// inside its outer loop and outside its holes, or within tol of its boundary.
fn face_contains(f: &features::RawFace, p: &Point3<f64>, tol: f64) -> bool {
    if (f.normal.dot(&p.coords) - f.offset).abs() > tol.max(1e-12) {
        return false;
    }
    let q = f.project(p);
    let near_boundary = f.contours.iter().any(|c| {
        (0..c.len()).any(|k| {
            let (a, b) = (c[k], c[(k + 1) % c.len()]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l2 = dx * dx + dy * dy;
            let t =
                if l2 > 0.0 { (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
            ((q[0] - a[0] - t * dx).powi(2) + (q[1] - a[1] - t * dy).powi(2)).sqrt() <= tol
        })
    });
    if near_boundary {
        return true;
    }
    let winding_inside = |c: &[[f64; 2]]| {
        let mut inside = false;
        for k in 0..c.len() {
            let (a, b) = (c[k], c[(k + 1) % c.len()]);
            if (a[1] > q[1]) != (b[1] > q[1]) && q[0] < a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                inside = !inside;
            }
        }
        inside
    };
    winding_inside(&f.contours[0]) && !f.contours[1..].iter().any(|c| winding_inside(c))
}

/// A rotation about z by `deg` degrees followed by a translation: handy for
/// moving a whole scene.
pub fn world_transform(yaw_deg: f64, shift: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(shift),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
    )
}
