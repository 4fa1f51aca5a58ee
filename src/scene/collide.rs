//! Collision geometry: exact distances from a point to each convex piece of
//! the scene, and the convex edges a cable segment can lie across.
//!
//! The simulator evaluates these inside every energy evaluation of its
//! Newton solves, so they are written here for speed (tens of nanoseconds
//! for a box) and exactness, without a general collision library:
//! - a box is its centre, axes and half extents: the closest point is the
//!   query clamped to the box in its frame;
//! - a convex hull is its face planes and polygons: outside, the closest
//!   point lies on a face the point sees (positive plane distance), in that
//!   face's polygon or on its border; inside, the signed distance is the
//!   largest plane distance (the shallowest way out);
//! - a closed triangle mesh (which need not be convex) is split into its
//!   triangles, each a piece of its own: a point in a concave corner of the
//!   mesh then sees both walls, as it sees two boxes in a corner. The sign
//!   comes from the side of the triangle's plane (outward normals).
//!
//! Outside a convex piece the distance is continuously differentiable, its
//! gradient the unit normal from the closest point: the simulator's contact
//! penalty is a smooth function of the node positions.
//!
//! Every piece also lists its convex edges (all edges of a box or a hull;
//! the edges of a mesh where its surface turns outward, each once), for the
//! simulator's test of a cable segment lying across an edge between its
//! nodes.
//!
//! parry3d-f64 is used only to build convex hulls and to tell whether a
//! point is inside a mesh.

use nalgebra::{Matrix3, Point3, Vector3};
use parry3d_f64::math::{Pose, Vector as PVec};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};

use super::solid::{Solid, SolidShape};

fn pv(p: &Point3<f64>) -> PVec {
    PVec::new(p.x, p.y, p.z)
}

fn np(v: PVec) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

/// The convex hull of `points`: its vertices and outward triangles.
#[allow(clippy::type_complexity)]
pub(crate) fn convex_hull(points: &[Point3<f64>]) -> Result<(Vec<Point3<f64>>, Vec<[usize; 3]>), String> {
    let pts: Vec<PVec> = points.iter().map(pv).collect();
    let (v, t) = parry3d_f64::transformation::try_convex_hull(&pts)
        .map_err(|e| format!("points whose convex hull is a solid ({e:?})"))?;
    Ok((
        v.into_iter().map(np).collect(),
        t.into_iter().map(|t| [t[0] as usize, t[1] as usize, t[2] as usize]).collect(),
    ))
}

/// Where on a piece's surface a closest point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceFeature {
    /// Inside a face: the normal is the face's.
    Face,
    /// On an edge: the normal turns about the edge as the point moves.
    Edge,
    /// On a vertex.
    Vertex,
}

/// The answer of a point query against one piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Signed distance from the query point to the piece's surface, m
    /// (negative inside).
    pub distance: f64,
    /// The closest point of the surface, m (world).
    pub point: Point3<f64>,
    /// Unit normal into free space there (toward the query point when it
    /// is outside).
    pub normal: Vector3<f64>,
    /// The feature the closest point lies on.
    pub feature: SurfaceFeature,
    /// Unit direction of that edge when the feature is an edge (zero
    /// otherwise): the distance grows along it at second order only.
    pub edge: Vector3<f64>,
}

/// An edge where a piece's surface turns outward, m (world).
pub type ConvexEdge = [Vector3<f64>; 2];

/// One face of a convex hull: its outward plane and its polygon
/// (counter-clockwise seen from outside).
#[derive(Clone, Debug)]
struct HullFace {
    normal: Vector3<f64>,
    offset: f64,
    polygon: Vec<Vector3<f64>>,
}

/// How a mesh triangle shares its edges and vertices (piece indices).
#[derive(Clone, Debug)]
struct TriangleVoronoi {
    /// The triangle across edge k (from vertex k to k + 1).
    neighbour: [usize; 3],
    /// Whether this triangle answers for edge k: a convex edge, reported by
    /// one of its two triangles.
    owns_edge: [bool; 3],
    /// For a vertex this triangle answers for (one per vertex), every
    /// triangle around it.
    fan: [Vec<usize>; 3],
}

#[derive(Clone, Debug)]
enum Shape {
    Box {
        center: Vector3<f64>,
        axes: Matrix3<f64>,
        half: Vector3<f64>,
    },
    Hull {
        faces: Vec<HullFace>,
    },
    /// A triangle of the closed mesh `meshes[mesh]`, with what it needs to
    /// answer only in its own part of the mesh's Voronoi regions (see
    /// [`Collision::surface_point`]).
    Triangle {
        v: [Vector3<f64>; 3],
        normal: Vector3<f64>,
        mesh: usize,
        voronoi: Box<TriangleVoronoi>,
    },
}

#[derive(Clone, Debug)]
struct Piece {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    shape: Shape,
    edges: Vec<ConvexEdge>,
}

/// Closest point to `p` on the segment [a, b] and its parameter.
fn closest_on_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (Vector3<f64>, f64) {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 { ((p - a).dot(&ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t, t)
}

/// Closest point to `p` on a convex polygon lying in the plane with unit
/// normal `n` (vertices counter-clockwise about n), the feature it lies on
/// and, on an edge, the edge's unit direction.
/// The index is that of the edge (from vertex i to i + 1) or the vertex.
fn closest_on_polygon(
    p: &Vector3<f64>,
    n: &Vector3<f64>,
    poly: &[Vector3<f64>],
) -> (Vector3<f64>, SurfaceFeature, Vector3<f64>, usize) {
    let m = poly.len();
    let inside = (0..m).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % m]);
        (b - a).cross(&(p - a)).dot(n) >= 0.0
    });
    if inside {
        let q = p - n * n.dot(&(p - poly[0]));
        return (q, SurfaceFeature::Face, Vector3::zeros(), 0);
    }
    let mut best = (f64::INFINITY, poly[0], SurfaceFeature::Vertex, Vector3::zeros(), 0);
    for i in 0..m {
        let (a, b) = (poly[i], poly[(i + 1) % m]);
        let (q, t) = closest_on_segment(p, &a, &b);
        let d2 = (p - q).norm_squared();
        if d2 < best.0 {
            best = if t > 0.0 && t < 1.0 {
                (d2, q, SurfaceFeature::Edge, (b - a).normalize(), i)
            } else {
                (d2, q, SurfaceFeature::Vertex, Vector3::zeros(), if t <= 0.0 { i } else { (i + 1) % m })
            };
        }
    }
    (best.1, best.2, best.3, best.4)
}

impl Piece {
    fn point_query(&self, p: &Vector3<f64>) -> SurfacePoint {
        match &self.shape {
            Shape::Box { center, axes, half } => {
                let q = axes.tr_mul(&(p - center));
                let mut clamped = q;
                let mut outside = 0;
                for k in 0..3 {
                    if q[k] > half[k] {
                        clamped[k] = half[k];
                        outside += 1;
                    } else if q[k] < -half[k] {
                        clamped[k] = -half[k];
                        outside += 1;
                    }
                }
                if outside == 0 {
                    let (k, depth) =
                        (0..3).map(|k| (k, q[k].abs() - half[k])).fold((0, f64::NEG_INFINITY), |a, b| {
                            if b.1 > a.1 {
                                b
                            } else {
                                a
                            }
                        });
                    let normal = axes.column(k) * q[k].signum();
                    return SurfacePoint {
                        distance: depth,
                        point: Point3::from(p - normal * depth),
                        normal,
                        feature: SurfaceFeature::Face,
                        edge: Vector3::zeros(),
                    };
                }
                let w = q - clamped;
                let d = w.norm();
                let (feature, edge) = match outside {
                    1 => (SurfaceFeature::Face, Vector3::zeros()),
                    2 => {
                        // The one axis along which the point is within the box.
                        let k = (0..3).find(|&k| q[k].abs() <= half[k]).unwrap_or(0);
                        (SurfaceFeature::Edge, axes.column(k).into_owned())
                    }
                    _ => (SurfaceFeature::Vertex, Vector3::zeros()),
                };
                SurfacePoint {
                    distance: d,
                    point: Point3::from(center + axes * clamped),
                    normal: axes * (w / d),
                    feature,
                    edge,
                }
            }
            Shape::Hull { faces } => {
                let (i_max, s_max) = faces
                    .iter()
                    .enumerate()
                    .map(|(i, f)| (i, f.normal.dot(p) - f.offset))
                    .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
                if s_max <= 0.0 {
                    let normal = faces[i_max].normal;
                    return SurfacePoint {
                        distance: s_max,
                        point: Point3::from(p - normal * s_max),
                        normal,
                        feature: SurfaceFeature::Face,
                        edge: Vector3::zeros(),
                    };
                }
                let mut best =
                    (f64::INFINITY, *p, SurfaceFeature::Face, Vector3::zeros(), faces[i_max].normal);
                for f in faces.iter().filter(|f| f.normal.dot(p) - f.offset > 0.0) {
                    let (q, feature, edge, _) = closest_on_polygon(p, &f.normal, &f.polygon);
                    let d2 = (p - q).norm_squared();
                    if d2 < best.0 {
                        best = (d2, q, feature, edge, f.normal);
                    }
                }
                let (d2, q, feature, edge, face_normal) = best;
                let d = d2.sqrt();
                let normal =
                    if d > 0.0 && feature != SurfaceFeature::Face { (p - q) / d } else { face_normal };
                SurfacePoint { distance: d, point: Point3::from(q), normal, feature, edge }
            }
            Shape::Triangle { v, normal, .. } => {
                // Unsigned here: whether a point behind the triangle is inside
                // the mesh is for the whole mesh to say (Collision::surface_point).
                let (q, feature, edge, _) = closest_on_polygon(p, normal, v);
                let w = p - q;
                let d = w.norm();
                let normal = if d > 0.0 && feature != SurfaceFeature::Face { w / d } else { *normal };
                SurfacePoint { distance: d, point: Point3::from(q), normal, feature, edge }
            }
        }
    }

    /// Lower bound on the distance from `p` to the piece (its bounding box).
    fn box_distance(&self, p: &Vector3<f64>) -> f64 {
        let mut d2 = 0.0;
        for k in 0..3 {
            let e = (self.lo[k] - p[k]).max(p[k] - self.hi[k]).max(0.0);
            d2 += e * e;
        }
        d2.sqrt()
    }

    fn near_box(&self, lo: &Vector3<f64>, hi: &Vector3<f64>, margin: f64) -> bool {
        (0..3).all(|k| lo[k] <= self.hi[k] + margin && hi[k] >= self.lo[k] - margin)
    }

    fn plane_contains(&self, p: &Vector3<f64>) -> bool {
        match &self.shape {
            Shape::Box { center, axes, half } => {
                let q = axes.tr_mul(&(p - center));
                (0..3).all(|k| q[k].abs() <= half[k])
            }
            Shape::Hull { faces } => faces.iter().all(|f| f.normal.dot(p) - f.offset <= 0.0),
            Shape::Triangle { .. } => false,
        }
    }
}

/// A closed mesh solid, kept whole for inside tests (its triangles are pieces).
struct MeshSolid {
    mesh: TriMesh,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

/// The collision representation of a scene's solids: its pieces.
pub(crate) struct Collision {
    pieces: Vec<Piece>,
    meshes: Vec<MeshSolid>,
}

impl std::fmt::Debug for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Collision {{ {} pieces, {} meshes }}", self.pieces.len(), self.meshes.len())
    }
}

fn bounds(points: impl Iterator<Item = Vector3<f64>>) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    (lo, hi)
}

/// The unique edges of polygons given by vertex indices.
fn polygon_edges(polygons: &[Vec<usize>]) -> Vec<(usize, usize)> {
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for poly in polygons {
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let e = (a.min(b), a.max(b));
            if !edges.contains(&e) {
                edges.push(e);
            }
        }
    }
    edges
}

/// Whether segment `a` lies within segment `b` (on its line, between its
/// ends), to `tol` (m).
fn edge_within(a: &ConvexEdge, b: &ConvexEdge, tol: f64) -> bool {
    a.iter().all(|p| {
        let (q, _) = closest_on_segment(p, &b[0], &b[1]);
        (p - q).norm() <= tol
    })
}

/// Where two pieces share an edge (a ramp's top edge flush with the edge of
/// the plateau it meets: one edge of the union), one of them keeps it: a
/// segment lying across it touches one edge, not two.
fn drop_shared_edges(pieces: &mut [Piece]) {
    let scale = pieces.iter().map(|p| (p.hi - p.lo).norm()).fold(0.0, f64::max).max(1e-3);
    let tol = 1e-9 * scale;
    for i in 1..pieces.len() {
        let (before, rest) = pieces.split_at_mut(i);
        let piece = &mut rest[0];
        piece.edges.retain(|e| !before.iter().any(|q| q.edges.iter().any(|f| edge_within(e, f, tol))));
        for q in before.iter_mut() {
            q.edges.retain(|f| !piece.edges.iter().any(|e| edge_within(f, e, tol)));
        }
    }
}

impl Collision {
    /// Builds the pieces of `solids` (world frame).
    pub(crate) fn new(solids: &[Solid]) -> Result<Collision, String> {
        let mut pieces = Vec::new();
        let mut meshes = Vec::new();
        for (si, s) in solids.iter().enumerate() {
            let verts: Vec<Vector3<f64>> = s.vertices.iter().map(|p| p.coords).collect();
            match &s.shape {
                SolidShape::Box { half_extents, pose } => {
                    let axes = *pose.rotation.to_rotation_matrix().matrix();
                    let center = pose.translation.vector;
                    let corner = |i: usize| {
                        let sgn = |b: usize| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
                        center
                            + axes
                                * Vector3::new(
                                    sgn(0) * half_extents.x,
                                    sgn(1) * half_extents.y,
                                    sgn(2) * half_extents.z,
                                )
                    };
                    let mut edges = Vec::with_capacity(12);
                    for i in 0..8usize {
                        for b in 0..3 {
                            if i >> b & 1 == 0 {
                                edges.push([corner(i), corner(i | 1 << b)]);
                            }
                        }
                    }
                    let (lo, hi) = bounds((0..8).map(corner));
                    pieces.push(Piece {
                        lo,
                        hi,
                        shape: Shape::Box { center, axes, half: *half_extents },
                        edges,
                    });
                }
                SolidShape::Convex => {
                    let faces: Vec<HullFace> = s
                        .polygons
                        .iter()
                        .map(|p| HullFace {
                            normal: p.normal,
                            offset: p.normal.dot(&verts[p.vertices[0]]),
                            polygon: p.vertices.iter().map(|&i| verts[i]).collect(),
                        })
                        .collect();
                    if faces.len() < 4 {
                        return Err(format!(
                            "solid {} ({}): a convex solid needs at least 4 faces",
                            si, s.name
                        ));
                    }
                    let idx: Vec<Vec<usize>> = s.polygons.iter().map(|p| p.vertices.clone()).collect();
                    let edges = polygon_edges(&idx).into_iter().map(|(a, b)| [verts[a], verts[b]]).collect();
                    let (lo, hi) = bounds(verts.iter().cloned());
                    pieces.push(Piece { lo, hi, shape: Shape::Hull { faces }, edges });
                }
                SolidShape::Mesh => {
                    let tris: Vec<[usize; 3]> =
                        s.polygons.iter().map(|p| [p.vertices[0], p.vertices[1], p.vertices[2]]).collect();
                    let first = pieces.len();
                    let across = |a: usize, b: usize| {
                        tris.iter().position(|u| (0..3).any(|m| u[m] == b && u[(m + 1) % 3] == a))
                    };
                    for (ti, t) in tris.iter().enumerate() {
                        let normal = s.polygons[ti].normal;
                        let mut edges = Vec::new();
                        let mut voronoi = TriangleVoronoi {
                            neighbour: [0; 3],
                            owns_edge: [false; 3],
                            fan: Default::default(),
                        };
                        for k in 0..3 {
                            let (a, b) = (t[k], t[(k + 1) % 3]);
                            let other = across(a, b).ok_or_else(|| {
                                format!("solid {} ({}): mesh not closed at an edge", si, s.name)
                            })?;
                            voronoi.neighbour[k] = first + other;
                            // Convex when the neighbour's far vertex lies below
                            // this triangle's plane; one triangle answers for it.
                            let far = tris[other].iter().find(|&&w| w != a && w != b).copied().unwrap_or(a);
                            let convex =
                                normal.dot(&(verts[far] - verts[a])) < -1e-9 * (verts[b] - verts[a]).norm();
                            if convex && a < b {
                                voronoi.owns_edge[k] = true;
                                edges.push([verts[a], verts[b]]);
                            }
                            // The lowest-numbered triangle around a vertex answers for it.
                            let around: Vec<usize> =
                                (0..tris.len()).filter(|&u| tris[u].contains(&t[k])).collect();
                            if around.first() == Some(&ti) {
                                voronoi.fan[k] = around.into_iter().map(|u| first + u).collect();
                            }
                        }
                        let v = [verts[t[0]], verts[t[1]], verts[t[2]]];
                        let (lo, hi) = bounds(v.iter().cloned());
                        let shape =
                            Shape::Triangle { v, normal, mesh: meshes.len(), voronoi: Box::new(voronoi) };
                        pieces.push(Piece { lo, hi, shape, edges });
                    }
                    let pts: Vec<PVec> = s.vertices.iter().map(pv).collect();
                    let idx: Vec<[u32; 3]> =
                        tris.iter().map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect();
                    let mesh = TriMesh::with_flags(pts, idx, TriMeshFlags::ORIENTED)
                        .map_err(|e| format!("solid {} ({}): {e:?}", si, s.name))?;
                    let (lo, hi) = bounds(verts.iter().cloned());
                    meshes.push(MeshSolid { mesh, lo, hi });
                }
            }
        }
        drop_shared_edges(&mut pieces);
        Ok(Collision { pieces, meshes })
    }

    /// Number of pieces.
    pub(crate) fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// The point query against one piece.
    ///
    /// A mesh triangle answers only in its own part of the mesh's Voronoi
    /// regions, so that a point near a mesh sees each face, convex edge and
    /// vertex once (and both walls of a concave corner): in front of its
    /// face; beside a convex edge it owns, when the point is not in front of
    /// the neighbour's face either; off a vertex it owns, when every
    /// triangle around the vertex has the vertex as its closest point.
    /// Elsewhere its distance is infinite. The distance to the mesh is then
    /// continuously differentiable in free space, as a convex piece's is,
    /// and a flat face made of several triangles is as flat as one.
    pub(crate) fn surface_point(&self, piece: usize, p: &Point3<f64>) -> SurfacePoint {
        let pc = &self.pieces[piece];
        let mut q = pc.point_query(&p.coords);
        let Shape::Triangle { v, normal, mesh, voronoi } = &pc.shape else { return q };
        let (_, feature, _, k) = closest_on_polygon(&p.coords, normal, v);
        let answers = match feature {
            SurfaceFeature::Face => true,
            SurfaceFeature::Edge => {
                voronoi.owns_edge[k]
                    && self.pieces[voronoi.neighbour[k]].point_query(&p.coords).feature
                        != SurfaceFeature::Face
            }
            SurfaceFeature::Vertex => {
                !voronoi.fan[k].is_empty()
                    && voronoi.fan[k].iter().all(|&u| {
                        let a = self.pieces[u].point_query(&p.coords);
                        (a.point.coords - v[k]).norm() <= 1e-12 * (1.0 + v[k].norm())
                    })
            }
        };
        if !answers {
            q.distance = f64::INFINITY;
            return q;
        }
        // Behind a triangle's face the point is inside the mesh if the mesh
        // says so, and sees the face from inside; otherwise (behind a far
        // wall) the triangle does not face it at all.
        if q.feature == SurfaceFeature::Face && normal.dot(&(p - q.point)) < 0.0 {
            if self.meshes[*mesh].mesh.contains_point(&Pose::IDENTITY, pv(p)) {
                q.distance = -q.distance;
                q.normal = *normal;
            } else {
                q.distance = f64::INFINITY;
            }
        }
        q
    }

    /// Calls `f(piece, answer)` for every piece whose surface lies within
    /// `max_dist` (m) of `p`.
    pub(crate) fn surfaces_near(
        &self,
        p: &Point3<f64>,
        max_dist: f64,
        mut f: impl FnMut(usize, SurfacePoint),
    ) {
        for (i, pc) in self.pieces.iter().enumerate() {
            if pc.box_distance(&p.coords) > max_dist {
                continue;
            }
            let q = self.surface_point(i, p);
            if q.distance <= max_dist {
                f(i, q);
            }
        }
    }

    /// Calls `f(piece, edge index, edge)` for every convex edge whose
    /// bounding box comes within `max_dist` (m) of the segment [a, b]'s.
    pub(crate) fn edges_near(
        &self,
        a: &Point3<f64>,
        b: &Point3<f64>,
        max_dist: f64,
        mut f: impl FnMut(usize, usize, &ConvexEdge),
    ) {
        let (lo, hi) = (a.coords.inf(&b.coords), a.coords.sup(&b.coords));
        for (i, pc) in self.pieces.iter().enumerate() {
            if !pc.near_box(&lo, &hi, max_dist) {
                continue;
            }
            for (k, e) in pc.edges.iter().enumerate() {
                let (elo, ehi) = (e[0].inf(&e[1]), e[0].sup(&e[1]));
                if (0..3).all(|c| lo[c] <= ehi[c] + max_dist && hi[c] >= elo[c] - max_dist) {
                    f(i, k, e);
                }
            }
        }
    }

    /// Whether `p` is inside (or on) a solid.
    pub(crate) fn contains(&self, p: &Point3<f64>) -> bool {
        let c = p.coords;
        let inside_box =
            |lo: &Vector3<f64>, hi: &Vector3<f64>| (0..3).all(|k| c[k] >= lo[k] && c[k] <= hi[k]);
        self.pieces.iter().any(|pc| inside_box(&pc.lo, &pc.hi) && pc.plane_contains(&c))
            || self
                .meshes
                .iter()
                .any(|m| inside_box(&m.lo, &m.hi) && m.mesh.contains_point(&Pose::IDENTITY, pv(p)))
    }

    /// The distance from `p` to the nearest piece's bounding box, m: a lower
    /// bound on the distance to the environment.
    pub(crate) fn box_clearance(&self, p: &Point3<f64>) -> f64 {
        self.pieces.iter().map(|pc| pc.box_distance(&p.coords)).fold(f64::INFINITY, f64::min)
    }

    /// Signed distance from `p` to the environment, m (negative inside).
    pub(crate) fn distance(&self, p: &Point3<f64>) -> f64 {
        let mut best = f64::INFINITY;
        for (i, pc) in self.pieces.iter().enumerate() {
            if pc.box_distance(&p.coords) < best.abs() {
                let d = self.surface_point(i, p).distance;
                if d < best {
                    best = d;
                }
            }
        }
        best
    }
}
