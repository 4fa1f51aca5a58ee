//! Collision geometry: every parry call and every conversion between
//! nalgebra and parry's glam types lives here.
//!
//! Each solid is one convex piece or one mesh piece:
//! - boxes are parry `Cuboid`s, convex solids `ConvexPolyhedron`s. Outside
//!   a piece, parry gives the closest point. Inside (penetration) parry's
//!   answer for a `ConvexPolyhedron` is unreliable, so the piece's own face
//!   planes decide: the signed distance is the largest plane distance, the
//!   normal that plane's. For a segment the deepest point minimises a
//!   maximum of affine functions of the segment parameter: it lies at an
//!   end or where two of them cross, and all those candidates are tried.
//! - non-convex meshes are one oriented parry `TriMesh` each. A TriMesh is
//!   hollow for parry's queries, so "inside" comes from `contains_point`
//!   (pseudo-normals) and sets the sign. We chose a TriMesh over a convex
//!   decomposition because a decomposition (V-HACD) only approximates the
//!   surface, and the features the contact classifier names must be the
//!   mesh's own. The cost: one candidate per mesh (its closest point), so a
//!   segment touching two walls of a mesh's slot at once sees only the
//!   nearer; and a segment that crosses a mesh's surface is resolved by
//!   sampling the signed point distance along it (17 samples, then a
//!   golden-section refinement), which is approximate for a non-convex mesh.
//!
//! A bounding-box test per piece comes first, so far pieces cost nothing.
//!
//! Each piece answers on its own, one candidate per piece. At a concave
//! edge between two pieces (a floor box and a wall box) both faces are thus
//! reported; inside one mesh piece only the nearer is (see above). Near a
//! seam between flush pieces (two stacked boxes making one face) both
//! pieces answer too: on the seam line with the same distance and normal,
//! a little off it the neighbour through its edge, farther and with a
//! tilted normal. A caller summing penalty forces over candidates counts
//! such a contact twice there; tests/scene_collide.rs checks the cases
//! against hand-computed distances.

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::{Pose, Vector as PVec};
use parry3d_f64::query::{self, ClosestPoints, PointQuery};
use parry3d_f64::shape::{ConvexPolyhedron, Cuboid, Segment, Shape, TriMesh, TriMeshFlags};

use super::solid::{Solid, SolidShape};
use crate::sim::{Environment, Proximity};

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

enum PieceShape {
    Cuboid(Cuboid),
    Convex(ConvexPolyhedron),
    Mesh(TriMesh),
}

struct Piece {
    pose: Pose,
    shape: PieceShape,
    lo: Point3<f64>,
    hi: Point3<f64>,
    /// Outward face planes (n, d) with n.x = d on the face (convex pieces).
    planes: Vec<(Vector3<f64>, f64)>,
    /// Triangle normals (mesh pieces), for points exactly on the surface.
    tri_normals: Vec<(Point3<f64>, Vector3<f64>)>,
}

/// The collision representation of a scene's solids.
pub(crate) struct Collision {
    pieces: Vec<Piece>,
}

impl std::fmt::Debug for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Collision {{ {} pieces }}", self.pieces.len())
    }
}

/// One signed-distance answer of a piece.
struct Hit {
    t: f64,
    surface: Point3<f64>,
    normal: Vector3<f64>,
    distance: f64,
}

impl Piece {
    fn shape(&self) -> &dyn Shape {
        match &self.shape {
            PieceShape::Cuboid(c) => c,
            PieceShape::Convex(c) => c,
            PieceShape::Mesh(m) => m,
        }
    }

    fn near_box(&self, lo: &Point3<f64>, hi: &Point3<f64>, margin: f64) -> bool {
        (0..3).all(|k| lo[k] <= self.hi[k] + margin && hi[k] >= self.lo[k] - margin)
    }

    /// Largest plane distance and its plane (convex pieces).
    fn plane_distance(&self, p: &Point3<f64>) -> (f64, usize) {
        self.planes
            .iter()
            .enumerate()
            .map(|(i, (n, d))| (n.dot(&p.coords) - d, i))
            .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
    }

    fn contains(&self, p: &Point3<f64>) -> bool {
        match &self.shape {
            PieceShape::Mesh(m) => m.contains_point(&self.pose, pv(p)),
            _ => self.plane_distance(p).0 <= 0.0,
        }
    }

    /// Signed distance from `p` to the surface, the closest surface point
    /// and the unit normal into free space there.
    fn point_hit(&self, p: &Point3<f64>) -> Hit {
        if let PieceShape::Mesh(m) = &self.shape {
            let q = np(m.project_point(&self.pose, pv(p), false).point);
            let inside = m.contains_point(&self.pose, pv(p));
            let w = p - q;
            let d = w.norm();
            let normal = if d > 1e-12 {
                if inside {
                    -w / d
                } else {
                    w / d
                }
            } else {
                self.mesh_normal_at(&q)
            };
            return Hit { t: 0.0, surface: q, normal, distance: if inside { -d } else { d } };
        }
        let (sd, i) = self.plane_distance(p);
        if sd <= 0.0 {
            let n = self.planes[i].0;
            return Hit { t: 0.0, surface: p - n * sd, normal: n, distance: sd };
        }
        let q = np(self.shape().project_point(&self.pose, pv(p), false).point);
        let w = p - q;
        let d = w.norm();
        let normal = if d > 1e-12 { w / d } else { self.planes[i].0 };
        Hit { t: 0.0, surface: q, normal, distance: d }
    }

    /// Whether a hit's normal is not a face normal: the closest point is on
    /// an edge or a vertex of the piece.
    fn is_rounded(&self, h: &Hit) -> bool {
        if h.distance <= 0.0 {
            return false;
        }
        let face_normal = match &self.shape {
            PieceShape::Mesh(_) => self.mesh_normal_at(&h.surface),
            _ => self.planes[self.plane_distance(&(h.surface + h.normal * 1e-9)).1].0,
        };
        face_normal.dot(&h.normal) < 1.0 - 1e-9
    }

    fn mesh_normal_at(&self, q: &Point3<f64>) -> Vector3<f64> {
        // Rare path: a query exactly on the surface. The triangle whose
        // plane passes nearest the point gives the normal.
        self.tri_normals
            .iter()
            .min_by(|a, b| (q - a.0).dot(&a.1).abs().total_cmp(&(q - b.0).dot(&b.1).abs()))
            .map(|x| x.1)
            .unwrap_or_else(Vector3::z)
    }

    fn segment_hit(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64) -> Option<Hit> {
        let seg = Segment::new(pv(a), pv(b));
        let ab = b - a;
        let t_of = |p: &Point3<f64>| {
            let l2 = ab.norm_squared();
            if l2 > 0.0 {
                ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let separated = match query::closest_points(&Pose::IDENTITY, &seg, &self.pose, self.shape(), max_dist)
        {
            Ok(ClosestPoints::Disjoint) => return None,
            Ok(ClosestPoints::WithinMargin(p1, p2)) => Some((np(p1), np(p2))),
            Ok(ClosestPoints::Intersecting) | Err(_) => None,
        };
        if let Some((p1, p2)) = separated {
            let w = p1 - p2;
            let d = w.norm();
            let inside = matches!(self.shape, PieceShape::Mesh(_)) && self.contains(&p1);
            if d > 1e-12 && !inside {
                return Some(Hit { t: t_of(&p1), surface: p2, normal: w / d, distance: d });
            }
        }
        let hit = match &self.shape {
            PieceShape::Mesh(_) => self.deepest_on_mesh(a, b),
            _ => self.deepest_on_convex(a, b),
        };
        (hit.distance <= max_dist).then_some(hit)
    }

    fn deepest_on_convex(&self, a: &Point3<f64>, b: &Point3<f64>) -> Hit {
        let ab = b - a;
        let lines: Vec<(f64, f64)> =
            self.planes.iter().map(|(n, d)| (n.dot(&a.coords) - d, n.dot(&ab))).collect();
        let f = |t: f64| lines.iter().map(|(al, be)| al + be * t).fold(f64::NEG_INFINITY, f64::max);
        let mut best = (f(0.0), 0.0);
        let mut consider = |t: f64| {
            if (0.0..=1.0).contains(&t) {
                let v = f(t);
                if v < best.0 {
                    best = (v, t);
                }
            }
        };
        consider(1.0);
        for i in 0..lines.len() {
            for j in i + 1..lines.len() {
                let db = lines[i].1 - lines[j].1;
                if db.abs() > 1e-15 {
                    consider((lines[j].0 - lines[i].0) / db);
                }
            }
        }
        let (_, t) = best;
        let x = a + ab * t;
        let mut h = self.point_hit(&x);
        h.t = t;
        h
    }

    fn deepest_on_mesh(&self, a: &Point3<f64>, b: &Point3<f64>) -> Hit {
        let at = |t: f64| {
            let mut h = self.point_hit(&(a + (b - a) * t));
            h.t = t;
            h
        };
        let n = 16;
        let mut best = at(0.0);
        for k in 1..=n {
            let h = at(k as f64 / n as f64);
            if h.distance < best.distance {
                best = h;
            }
        }
        let (mut lo, mut hi) = ((best.t - 1.0 / n as f64).max(0.0), (best.t + 1.0 / n as f64).min(1.0));
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..30 {
            let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if at(x1).distance < at(x2).distance {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        let h = at((lo + hi) / 2.0);
        if h.distance < best.distance {
            h
        } else {
            best
        }
    }
}

impl Collision {
    /// Builds the pieces of `solids` (world frame).
    pub(crate) fn new(solids: &[Solid]) -> Result<Collision, String> {
        let mut pieces = Vec::new();
        for (si, s) in solids.iter().enumerate() {
            let mut lo = Point3::from(Vector3::repeat(f64::INFINITY));
            let mut hi = Point3::from(Vector3::repeat(f64::NEG_INFINITY));
            for p in &s.vertices {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
            let planes = s
                .polygons
                .iter()
                .map(|p| (p.normal, p.normal.dot(&s.vertices[p.vertices[0]].coords)))
                .collect();
            let (pose, shape, planes, tri_normals) = match &s.shape {
                SolidShape::Box { half_extents, pose } => {
                    let q = pose.rotation;
                    let rot = parry3d_f64::math::Rotation::from_xyzw(q.i, q.j, q.k, q.w);
                    let t = pose.translation.vector;
                    let pose = Pose::from_parts(PVec::new(t.x, t.y, t.z), rot);
                    let he = PVec::new(half_extents.x, half_extents.y, half_extents.z);
                    (pose, PieceShape::Cuboid(Cuboid::new(he)), planes, Vec::new())
                }
                SolidShape::Convex => {
                    let pts: Vec<PVec> = s.vertices.iter().map(pv).collect();
                    let c = ConvexPolyhedron::from_convex_hull(&pts)
                        .ok_or_else(|| format!("solid {} ({}): no convex hull", si, s.name))?;
                    (Pose::IDENTITY, PieceShape::Convex(c), planes, Vec::new())
                }
                SolidShape::Mesh => {
                    let v: Vec<PVec> = s.vertices.iter().map(pv).collect();
                    let idx: Vec<[u32; 3]> = s
                        .polygons
                        .iter()
                        .map(|p| [p.vertices[0] as u32, p.vertices[1] as u32, p.vertices[2] as u32])
                        .collect();
                    let m = TriMesh::with_flags(v, idx, TriMeshFlags::ORIENTED)
                        .map_err(|e| format!("solid {} ({}): {e:?}", si, s.name))?;
                    let tn = s.polygons.iter().map(|p| (s.vertices[p.vertices[0]], p.normal)).collect();
                    (Pose::IDENTITY, PieceShape::Mesh(m), Vec::new(), tn)
                }
            };
            pieces.push(Piece { pose, shape, lo, hi, planes, tri_normals });
        }
        Ok(Collision { pieces })
    }

    /// Whether `p` is inside (or on) a solid.
    pub(crate) fn contains(&self, p: &Point3<f64>) -> bool {
        self.pieces.iter().any(|pc| pc.near_box(p, p, 0.0) && pc.contains(p))
    }

    /// Signed distance from `p` to the environment, m (negative inside).
    pub(crate) fn distance(&self, p: &Point3<f64>) -> f64 {
        self.pieces.iter().map(|pc| pc.point_hit(p).distance).fold(f64::INFINITY, f64::min)
    }
}

impl Environment for super::Scene {
    fn segment_proximity(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        let (lo, hi) = (a.inf(b), a.sup(b));
        for (i, pc) in self.collision.pieces.iter().enumerate() {
            if !pc.near_box(&lo, &hi, max_dist) {
                continue;
            }
            if let Some(h) = pc.segment_hit(a, b, max_dist) {
                out.push(Proximity {
                    t: h.t,
                    surface_point: h.surface,
                    normal: h.normal,
                    distance: h.distance,
                    piece: i,
                    rounded: pc.is_rounded(&h),
                });
            }
        }
    }

    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        for (i, pc) in self.collision.pieces.iter().enumerate() {
            if !pc.near_box(p, p, max_dist) {
                continue;
            }
            let h = pc.point_hit(p);
            if h.distance <= max_dist {
                out.push(Proximity {
                    t: 0.0,
                    surface_point: h.surface,
                    normal: h.normal,
                    distance: h.distance,
                    piece: i,
                    rounded: pc.is_rounded(&h),
                });
            }
        }
    }

    fn contains_point(&self, p: &Point3<f64>) -> bool {
        self.collision.contains(p)
    }
}
