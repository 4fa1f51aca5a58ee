//! The face a hole opens in, as probing sees it: its plane coordinates,
//! its border edges as lines with outward normals, and the probe plan
//! drawn from those features (never from a scene's name).

use nalgebra::{Point3, Vector3};

use super::fit::EdgeProbe;
use crate::scene::{Hole, Scene};

/// A face's plane: an origin (the scene origin projected onto it) and two
/// orthonormal in-plane axes, the first along the world x projected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// The outward unit normal.
    pub normal: Vector3<f64>,
    /// First in-plane axis.
    pub e1: Vector3<f64>,
    /// Second in-plane axis (normal x e1).
    pub e2: Vector3<f64>,
    /// The origin, m.
    pub origin: Point3<f64>,
}

impl Plane {
    /// The plane of a face through `point` with unit `normal`.
    pub fn new(normal: Vector3<f64>, point: &Point3<f64>) -> Self {
        let x = Vector3::x();
        let seed = if (x - normal * normal.dot(&x)).norm() > 0.1 { x } else { Vector3::y() };
        let e1 = (seed - normal * normal.dot(&seed)).normalize();
        let e2 = normal.cross(&e1);
        let origin = Point3::from(normal * normal.dot(&point.coords));
        Plane { normal, e1, e2, origin }
    }

    /// Plane coordinates of `p`, m.
    pub fn coords(&self, p: &Point3<f64>) -> [f64; 2] {
        let d = p - self.origin;
        [d.dot(&self.e1), d.dot(&self.e2)]
    }

    /// The in-plane vector of plane coordinates `v`.
    pub fn vector(&self, v: [f64; 2]) -> Vector3<f64> {
        self.e1 * v[0] + self.e2 * v[1]
    }
}

/// A border edge of the face: a segment of its outer loop, plane
/// coordinates, with its outward in-plane unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Border {
    /// Start of the segment (counter-clockwise about the normal).
    pub a: [f64; 2],
    /// Its end.
    pub b: [f64; 2],
    /// Outward unit normal in the plane.
    pub normal: [f64; 2],
}

impl Border {
    /// Its length, m.
    pub fn length(&self) -> f64 {
        ((self.b[0] - self.a[0]).powi(2) + (self.b[1] - self.a[1]).powi(2)).sqrt()
    }

    /// The point at `f` of the way from `a` to `b`.
    pub fn at(&self, f: f64) -> [f64; 2] {
        [self.a[0] + f * (self.b[0] - self.a[0]), self.a[1] + f * (self.b[1] - self.a[1])]
    }

    /// The fraction of the way of the foot of `p`, and `p`'s distance to
    /// the line along the outward normal (positive inside).
    pub fn foot(&self, p: [f64; 2]) -> (f64, f64) {
        let (dx, dy) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        let l2 = dx * dx + dy * dy;
        let f = ((p[0] - self.a[0]) * dx + (p[1] - self.a[1]) * dy) / l2;
        let inside = self.normal[0] * (self.a[0] - p[0]) + self.normal[1] * (self.a[1] - p[1]);
        (f, inside)
    }

    /// A probe of this edge found at `point`.
    pub fn probe(&self, point: [f64; 2]) -> EdgeProbe {
        EdgeProbe { point, line_point: self.a, normal: self.normal }
    }
}

/// A face's plane and border edges, and the holes in it.
#[derive(Clone, Debug)]
pub struct FaceModel {
    /// The face's name.
    pub name: String,
    /// Its plane.
    pub plane: Plane,
    /// Its outer loop's segments.
    pub borders: Vec<Border>,
    /// The openings in it: centre (plane coordinates) and the radius of a
    /// disc holding the opening, m.
    pub openings: Vec<([f64; 2], f64)>,
}

impl FaceModel {
    /// The face `hole` opens in.
    pub fn of_hole(scene: &Scene, hole: &Hole) -> Self {
        let face = &scene.faces()[hole.face];
        let loop0 = face.outline.first().cloned().unwrap_or_default();
        let plane = Plane::new(face.normal, loop0.first().unwrap_or(&hole.center));
        let pts: Vec<[f64; 2]> = loop0.iter().map(|p| plane.coords(p)).collect();
        let borders = (0..pts.len())
            .filter_map(|i| {
                let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let l = (dx * dx + dy * dy).sqrt();
                // (b - a) x n in plane coordinates: (dy, -dx).
                (l > 1e-6).then(|| Border { a, b, normal: [dy / l, -dx / l] })
            })
            .collect();
        let openings = scene
            .holes()
            .iter()
            .filter(|h| h.face == hole.face)
            .map(|h| (plane.coords(&h.center), 0.5 * (h.size[0].powi(2) + h.size[1].powi(2)).sqrt()))
            .collect();
        FaceModel { name: face.name.clone(), plane, borders, openings }
    }

    /// Whether the straight path from `p` to `q` keeps `clear` (m) off
    /// every opening's disc.
    pub fn path_clear(&self, p: [f64; 2], q: [f64; 2], clear: f64) -> bool {
        let path = [p, q];
        self.openings.iter().all(|(c, r)| super::spiral::distance_to_path(&path, *c) > r + clear)
    }
}

/// One planned probe: the border edge, where on it (fraction), and the
/// end's start point inside the face (plane coordinates of the nominal
/// model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedProbe {
    /// Index into [`FaceModel::borders`].
    pub border: usize,
    /// Fraction of the way along it.
    pub at: f64,
}

/// The probe plan from the end's first contact `c0` (plane coordinates):
/// two probes on the nearest border edge A whose path from `c0` stays
/// `clear` (m) off the openings (the first at `c0`'s foot, the second 40 %
/// of the edge's length along it, toward the side with more room), then two on the edge
/// B adjacent to A at the second probe's side (20 % and 55 % of its length
/// from the shared corner). None when no edge pair qualifies.
pub fn plan(face: &FaceModel, c0: [f64; 2], clear: f64) -> Option<Vec<PlannedProbe>> {
    let n = face.borders.len();
    let a = (0..n)
        .filter_map(|i| {
            let e = &face.borders[i];
            let (f, inside) = e.foot(c0);
            let ok = (0.1..=0.9).contains(&f) && inside > 0.0 && face.path_clear(c0, e.at(f), clear);
            ok.then_some((i, f, inside))
        })
        .min_by(|x, y| x.2.total_cmp(&y.2))?;
    let (ia, f1, _) = a;
    let f2 = if f1 >= 0.5 { (f1 - 0.4).max(0.1) } else { (f1 + 0.4).min(0.9) };
    // The neighbour at the second probe's side: before A when moving
    // toward a, after it toward b.
    let ib = if f2 < f1 { (ia + n - 1) % n } else { (ia + 1) % n };
    let (ea, eb) = (&face.borders[ia], &face.borders[ib]);
    let cross = ea.normal[0] * eb.normal[1] - ea.normal[1] * eb.normal[0];
    if cross.abs() < 0.5 {
        return None;
    }
    // On B, fractions from the corner it shares with A.
    let from_corner = |f: f64| if ib == (ia + 1) % n { f } else { 1.0 - f };
    Some(vec![
        PlannedProbe { border: ia, at: f1 },
        PlannedProbe { border: ia, at: f2 },
        PlannedProbe { border: ib, at: from_corner(0.2) },
        PlannedProbe { border: ib, at: from_corner(0.55) },
    ])
}
