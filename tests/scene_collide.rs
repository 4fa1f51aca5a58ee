//! The scene as the simulator sees it (`impl Environment for Scene`):
//! proximities of segments and points near a concave edge, near a face,
//! penetrating a face, near a convex edge and far away, against distances
//! worked out by hand. One candidate comes per piece (a box, a convex hull
//! or a whole mesh): at a concave corner of two boxes both faces are
//! reported, each by its own piece; inside a single mesh only the nearer
//! wall is.

use std::path::Path;

use dlonet::scene::Scene;
use dlonet::sim::{Environment, Proximity};
use nalgebra::{Point3, Vector3};

fn load(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name);
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn segment(s: &Scene, a: [f64; 3], b: [f64; 3], max_dist: f64) -> Vec<Proximity> {
    let mut out = Vec::new();
    s.segment_proximity(&Point3::from(a), &Point3::from(b), max_dist, &mut out);
    out.sort_by_key(|p| p.piece);
    out
}

fn point(s: &Scene, p: [f64; 3], max_dist: f64) -> Vec<Proximity> {
    let mut out = Vec::new();
    s.point_proximity(&Point3::from(p), max_dist, &mut out);
    out.sort_by_key(|p| p.piece);
    out
}

/// One candidate: its piece, distance and normal, and that its surface
/// point is the segment point at t moved back along the normal by the
/// distance (so the three agree).
fn check(p: &Proximity, a: [f64; 3], b: [f64; 3], piece: usize, distance: f64, normal: [f64; 3]) {
    assert_eq!(p.piece, piece, "{p:?}");
    assert!((p.distance - distance).abs() < 1e-9, "distance {} != {distance}: {p:?}", p.distance);
    assert!((p.normal - Vector3::from(normal)).norm() < 1e-9, "normal {}: {p:?}", p.normal);
    assert!((0.0..=1.0).contains(&p.t));
    let on_axis = Point3::from(a) + (Point3::from(b) - Point3::from(a)) * p.t;
    assert!((on_axis - p.normal * p.distance - p.surface_point).norm() < 1e-9, "{p:?}");
}

#[test]
fn segment_along_a_concave_edge_sees_both_faces() {
    let s = load("floor_wall.toml");
    // 3 mm above the floor, 4 mm in front of the wall, parallel to the corner.
    let (a, b) = ([-0.05, 0.046, 0.003], [0.05, 0.046, 0.003]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 2, "{out:?}");
    check(&out[0], a, b, 0, 0.003, [0.0, 0.0, 1.0]);
    check(&out[1], a, b, 1, 0.004, [0.0, -1.0, 0.0]);
    // Coming down into the corner: both faces 4 mm from the end point.
    let (a, b) = ([0.0, 0.0, 0.03], [0.0, 0.046, 0.004]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 2, "{out:?}");
    check(&out[0], a, b, 0, 0.004, [0.0, 0.0, 1.0]);
    check(&out[1], a, b, 1, 0.004, [0.0, -1.0, 0.0]);
    assert!((out[0].t - 1.0).abs() < 1e-9 && (out[1].t - 1.0).abs() < 1e-9);
    // A point there: the same two.
    let out = point(&s, [0.0, 0.046, 0.003], 0.01);
    assert_eq!(out.len(), 2);
    check(&out[0], [0.0, 0.046, 0.003], [0.0, 0.046, 0.003], 0, 0.003, [0.0, 0.0, 1.0]);
    check(&out[1], [0.0, 0.046, 0.003], [0.0, 0.046, 0.003], 1, 0.004, [0.0, -1.0, 0.0]);
}

#[test]
fn segment_near_a_face_and_near_a_convex_edge() {
    let s = load("floor_wall.toml");
    // Rising from 10 to 20 mm over the floor, 0.1 m from the wall: only the
    // floor, nearest at the low end.
    let (a, b) = ([-0.05, -0.05, 0.01], [0.05, -0.05, 0.02]);
    let out = segment(&s, a, b, 0.015);
    assert_eq!(out.len(), 1, "{out:?}");
    check(&out[0], a, b, 0, 0.01, [0.0, 0.0, 1.0]);
    assert!(out[0].t.abs() < 1e-9);
    // Beside the wall's top edge (y = 0.05, z = 0.08): 3 mm in front and 4
    // mm above it, 5 mm from the edge along (0, -3, 4) / 5.
    let (a, b) = ([-0.02, 0.047, 0.084], [0.02, 0.047, 0.084]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 1, "{out:?}");
    check(&out[0], a, b, 1, 0.005, [0.0, -0.6, 0.8]);
}

#[test]
fn segment_penetrating_a_face() {
    let s = load("floor_wall.toml");
    // Through the floor's top: deepest at the lower end, 5 mm under it.
    let (a, b) = ([0.0, -0.05, 0.005], [0.0, -0.03, -0.005]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 1, "{out:?}");
    check(&out[0], a, b, 0, -0.005, [0.0, 0.0, 1.0]);
    assert!((out[0].t - 1.0).abs() < 1e-9);
    // Into the wall's face at mid height: 10 mm in at the far end (the
    // wall's top is 40 mm and its ends 100 mm away, so the face decides).
    let (a, b) = ([0.0, 0.04, 0.04], [0.0, 0.06, 0.04]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 1, "{out:?}");
    check(&out[0], a, b, 1, -0.01, [0.0, -1.0, 0.0]);
    assert!(s.contains_point(&Point3::new(0.0, 0.06, 0.04)));
    assert!(!s.contains_point(&Point3::new(0.0, 0.04, 0.04)));
}

#[test]
fn far_segments_and_points_see_nothing() {
    let s = load("floor_wall.toml");
    assert!(segment(&s, [0.0, 0.0, 0.5], [0.1, 0.0, 0.5], 0.05).is_empty());
    assert!(segment(&s, [0.5, 0.5, 0.0], [0.6, 0.4, 0.01], 0.05).is_empty());
    assert!(point(&s, [0.0, 0.0, 0.2], 0.1).is_empty());
    // Just beyond max_dist: the floor is 20 mm below, the limit 19.9 mm.
    assert!(segment(&s, [-0.05, -0.05, 0.02], [0.05, -0.05, 0.02], 0.0199).is_empty());
}

#[test]
fn mesh_piece_gives_one_candidate() {
    // The cube with a through-hole is one mesh piece: in the hole, 2 mm
    // from the wall x = 0.005 and 3 mm from y = 0.005, only the nearer
    // wall is reported.
    let s = load("cube_with_hole.toml");
    let (a, b) = ([0.003, 0.002, -0.01], [0.003, 0.002, 0.01]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 1, "{out:?}");
    check(&out[0], a, b, 0, 0.002, [-1.0, 0.0, 0.0]);
    // Outside, 3 mm beside the face x = 0.02.
    let (a, b) = ([0.023, -0.01, 0.0], [0.023, 0.01, 0.0]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 1, "{out:?}");
    check(&out[0], a, b, 0, 0.003, [1.0, 0.0, 0.0]);
    // Into the side y = -0.02 toward the hole: at the end (y = -0.014) 6
    // mm deep from the outer face, 9 mm from the hole's wall.
    let (a, b) = ([0.0, -0.03, 0.0], [0.0, -0.014, 0.0]);
    let out = segment(&s, a, b, 0.01);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!((out[0].distance + 0.006).abs() < 1e-6, "{out:?}");
    assert!((out[0].normal + Vector3::y()).norm() < 1e-6, "{out:?}");
    assert!((out[0].t - 1.0).abs() < 1e-6, "{out:?}");
}
