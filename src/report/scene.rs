//! The scene as the viewer draws it: triangles of the solids' boundary
//! polygons (shaded by their normal in the page), the union's edges, the
//! paper's feature names at points on their features, and the named holes'
//! openings. All in the scene file's frame, m, rounded to 10 um; each run
//! moves it by its own environment pose.

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use crate::scene::{Scene, GRIPPER_RADIUS};

/// A named point: a label in the picture.
#[derive(Clone, Debug, Serialize)]
pub struct Label {
    /// The feature's name (F1, E34, V148, hole A).
    pub name: String,
    /// `face`, `edge`, `vertex` or `hole`.
    pub kind: &'static str,
    /// Where the label points to, m.
    pub at: [f64; 3],
}

/// An edge of the union.
#[derive(Clone, Debug, Serialize)]
pub struct EdgeLine {
    /// Its name.
    pub name: String,
    /// End points, m.
    pub ends: [[f64; 3]; 2],
    /// Whether it is convex.
    pub convex: bool,
}

/// A hole's opening: its four corners, m.
#[derive(Clone, Debug, Serialize)]
pub struct Opening {
    /// The hole's name.
    pub name: String,
    /// Corners of the rectangle, in order.
    pub corners: [[f64; 3]; 4],
    /// The bore's far end: the corners moved by its depth.
    pub bottom: [[f64; 3]; 4],
}

/// What the page needs of the scene.
#[derive(Clone, Debug, Serialize)]
pub struct SceneView {
    /// The scene's name.
    pub name: String,
    /// Triangle corners, x y z each, m.
    pub positions: Vec<f64>,
    /// The outward unit normal at each corner.
    pub normals: Vec<f64>,
    /// The union's edges.
    pub edges: Vec<EdgeLine>,
    /// Feature names and where they point.
    pub labels: Vec<Label>,
    /// The named holes.
    pub holes: Vec<Opening>,
    /// Smallest and largest corner of the scene's box, m.
    pub bounds: [[f64; 3]; 2],
    /// The cable's radius, m.
    pub cable_radius: f64,
    /// The gripper sphere's radius, m.
    pub gripper_radius: f64,
}

/// A coordinate rounded to 10 um (the page draws in f32 anyway).
fn r(x: f64) -> f64 {
    (x * 1e5).round() / 1e5
}

fn p3(p: &Point3<f64>) -> [f64; 3] {
    [r(p.x), r(p.y), r(p.z)]
}

/// Whether `q` is inside the polygon with holes `rings` (2-D, even-odd).
fn inside(rings: &[Vec<[f64; 2]>], q: [f64; 2]) -> bool {
    let mut odd = false;
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            if (a[1] > q[1]) != (b[1] > q[1]) && q[0] < a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                odd = !odd;
            }
        }
    }
    odd
}

/// A point well inside the face bounded by `outline` (normal `n`): of a
/// grid over its box, the inside point farthest from the boundary's
/// sample points (the centroid would miss an L-shaped face).
fn label_point(outline: &[Vec<Point3<f64>>], n: &Vector3<f64>) -> Option<Point3<f64>> {
    let first = outline.first()?.first()?;
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    let uv = |p: &Point3<f64>| [(p - first).dot(&e1), (p - first).dot(&e2)];
    let rings: Vec<Vec<[f64; 2]>> = outline.iter().map(|ring| ring.iter().map(uv).collect()).collect();
    let all = rings.iter().flatten();
    let (lo, hi) = all.fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), q| {
        ([lo[0].min(q[0]), lo[1].min(q[1])], [hi[0].max(q[0]), hi[1].max(q[1])])
    });
    // The boundary, sampled every 1/40 of the box's larger side.
    let step = (hi[0] - lo[0]).max(hi[1] - lo[1]) / 40.0;
    let mut border = Vec::new();
    for ring in &rings {
        for i in 0..ring.len() {
            let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let k = (len / step).ceil().max(1.0) as usize;
            border.extend((0..k).map(|j| {
                let t = j as f64 / k as f64;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            }));
        }
    }
    let mut best: Option<(f64, [f64; 2])> = None;
    for i in 0..20 {
        for j in 0..20 {
            let q = [
                lo[0] + (i as f64 + 0.5) / 20.0 * (hi[0] - lo[0]),
                lo[1] + (j as f64 + 0.5) / 20.0 * (hi[1] - lo[1]),
            ];
            if !inside(&rings, q) {
                continue;
            }
            let d =
                border.iter().map(|b| (b[0] - q[0]).powi(2) + (b[1] - q[1]).powi(2)).fold(f64::MAX, f64::min);
            if best.is_none_or(|(bd, _)| d > bd) {
                best = Some((d, q));
            }
        }
    }
    best.map(|(_, q)| first + e1 * q[0] + e2 * q[1])
}

impl SceneView {
    /// The view of `scene`.
    pub fn of(scene: &Scene) -> Self {
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let mut lo = [f64::MAX; 3];
        let mut hi = [f64::MIN; 3];
        for solid in scene.solids() {
            for poly in &solid.polygons {
                let v: Vec<&Point3<f64>> = poly.vertices.iter().map(|&i| &solid.vertices[i]).collect();
                // The polygons are convex: a fan.
                for k in 1..v.len().saturating_sub(1) {
                    for p in [v[0], v[k], v[k + 1]] {
                        positions.extend(p3(p));
                        normals.extend([r(poly.normal.x), r(poly.normal.y), r(poly.normal.z)]);
                        for a in 0..3 {
                            lo[a] = lo[a].min(p[a]);
                            hi[a] = hi[a].max(p[a]);
                        }
                    }
                }
            }
        }
        let edges: Vec<EdgeLine> = scene
            .edges()
            .iter()
            .map(|e| EdgeLine {
                name: e.name.clone(),
                ends: [p3(&e.ends[0]), p3(&e.ends[1])],
                convex: e.convex,
            })
            .collect();
        let mut labels: Vec<Label> = scene
            .faces()
            .iter()
            .filter_map(|f| {
                let at = label_point(&f.outline, &f.normal)?;
                Some(Label { name: f.name.clone(), kind: "face", at: p3(&at) })
            })
            .collect();
        labels.extend(scene.edges().iter().map(|e| Label {
            name: e.name.clone(),
            kind: "edge",
            at: p3(&nalgebra::center(&e.ends[0], &e.ends[1])),
        }));
        labels.extend(scene.vertices().iter().map(|v| Label {
            name: v.name.clone(),
            kind: "vertex",
            at: p3(&v.position),
        }));
        let holes: Vec<Opening> = scene
            .holes()
            .iter()
            .map(|h| {
                let w = h.width_direction.into_inner() * (h.size[0] / 2.0);
                let v = h.axis.cross(&h.width_direction) * (h.size[1] / 2.0);
                let c = h.center;
                let corners = [c - w - v, c + w - v, c + w + v, c - w + v];
                let depth = h.axis.into_inner() * h.depth;
                Opening {
                    name: h.name.clone(),
                    corners: corners.map(|p| p3(&p)),
                    bottom: corners.map(|p| p3(&(p + depth))),
                }
            })
            .collect();
        labels.extend(scene.holes().iter().map(|h| Label {
            name: format!("hole {}", h.name),
            kind: "hole",
            at: p3(&h.center),
        }));
        SceneView {
            name: scene.name().to_string(),
            positions,
            normals,
            edges,
            labels,
            holes,
            bounds: [lo.map(r), hi.map(r)],
            cable_radius: scene.cable().radius,
            gripper_radius: GRIPPER_RADIUS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_point_lies_inside_an_l_shaped_face() {
        // An L: the centroid of its corners (0.4, 0.4) is outside.
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.2], [0.2, 0.2], [0.2, 1.0], [0.0, 1.0]];
        let ring: Vec<Point3<f64>> = pts.iter().map(|q| Point3::new(q[0], q[1], 0.0)).collect();
        let p = label_point(&[ring], &Vector3::z()).unwrap();
        assert!(p.x < 0.2 || p.y < 0.2, "{p}");
        assert!(p.x > 0.0 && p.y > 0.0 && p.x < 1.0 && p.y < 1.0, "{p}");
    }
}
