//! The scene's collision geometry as the simulator uses it: exact point
//! distances to each piece (in front of a face, beside an edge, off a
//! vertex, inside), the convex edges a segment may lie across, and the
//! simulator's view of them (`impl Environment for Scene`), against
//! distances worked out by hand. A box or a convex hull is one piece; a
//! mesh is one piece per triangle, so that a point in a mesh's concave
//! corner sees both walls, as it sees two boxes in a corner.

use std::path::Path;

use dlonet::scene::{Scene, SurfaceFeature, SurfacePoint};
use dlonet::sim::{EdgeCandidate, Environment, Proximity};
use nalgebra::{Point3, Vector3};

fn load(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name);
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn near(s: &Scene, p: [f64; 3], max_dist: f64) -> Vec<(usize, SurfacePoint)> {
    let mut out = Vec::new();
    s.surfaces_near(&Point3::from(p), max_dist, |i, q| out.push((i, q)));
    out
}

/// One answer: its distance, normal and feature, and that the surface
/// point is the query moved back along the normal by the distance.
fn check(q: &SurfacePoint, p: [f64; 3], distance: f64, normal: [f64; 3], feature: SurfaceFeature) {
    assert!((q.distance - distance).abs() < 1e-12, "distance {} != {distance}: {q:?}", q.distance);
    assert!((q.normal - Vector3::from(normal)).norm() < 1e-12, "normal: {q:?}");
    assert_eq!(q.feature, feature, "{q:?}");
    assert!((Point3::from(p) - q.normal * q.distance - q.point).norm() < 1e-12, "{q:?}");
}

#[test]
fn a_point_in_a_concave_corner_sees_both_faces() {
    let s = load("floor_wall.toml");
    // 3 mm above the floor, 4 mm in front of the wall.
    let out = near(&s, [0.0, 0.046, 0.003], 0.01);
    assert_eq!(out.len(), 2, "{out:?}");
    assert_eq!((out[0].0, out[1].0), (0, 1));
    check(&out[0].1, [0.0, 0.046, 0.003], 0.003, [0.0, 0.0, 1.0], SurfaceFeature::Face);
    check(&out[1].1, [0.0, 0.046, 0.003], 0.004, [0.0, -1.0, 0.0], SurfaceFeature::Face);
    // The simulator's view is the same.
    let mut prox: Vec<Proximity> = Vec::new();
    s.point_proximity(&Point3::new(0.0, 0.046, 0.003), 0.01, &mut prox);
    assert_eq!(prox.len(), 2);
    assert!((prox[1].distance - 0.004).abs() < 1e-12 && !prox[1].rounded);
}

#[test]
fn beside_an_edge_and_off_a_vertex_the_normal_turns() {
    let s = load("floor_wall.toml");
    // The wall's top edge (y = 0.05, z = 0.08, along x): 3 mm in front and
    // 4 mm above it, 5 mm from the edge along (0, -3, 4) / 5.
    let p = [0.0, 0.047, 0.084];
    let q = s.surface_point(1, &Point3::from(p));
    check(&q, p, 0.005, [0.0, -0.6, 0.8], SurfaceFeature::Edge);
    assert!((q.edge.x.abs() - 1.0).abs() < 1e-12, "along x: {q:?}");
    // Off the wall's corner (x = 0.1, y = 0.05, z = 0.08) by (2, -3, 6) mm: 7 mm.
    let p = [0.102, 0.047, 0.086];
    let q = s.surface_point(1, &Point3::from(p));
    check(&q, p, 0.007, [2.0 / 7.0, -3.0 / 7.0, 6.0 / 7.0], SurfaceFeature::Vertex);
    let mut prox: Vec<Proximity> = Vec::new();
    s.point_proximity(&Point3::from(p), 0.01, &mut prox);
    assert!(prox.iter().any(|x| x.piece == 1 && x.rounded));
}

#[test]
fn inside_a_box_the_shallowest_face_is_the_way_out() {
    let s = load("floor_wall.toml");
    // 5 mm under the floor's top, far from its sides.
    let p = [0.0, -0.05, -0.005];
    check(&s.surface_point(0, &Point3::from(p)), p, -0.005, [0.0, 0.0, 1.0], SurfaceFeature::Face);
    // 10 mm into the wall's face at mid height.
    let p = [0.0, 0.06, 0.04];
    check(&s.surface_point(1, &Point3::from(p)), p, -0.01, [0.0, -1.0, 0.0], SurfaceFeature::Face);
    assert!(s.contains_point(&Point3::new(0.0, 0.06, 0.04)));
    assert!(!s.contains_point(&Point3::new(0.0, 0.04, 0.04)));
    // 0.2 m above the floor, the wall's top 0.12 m below and 0.05 m aside.
    assert!(
        (s.distance(&Point3::new(0.0, 0.0, 0.2)) - (0.12f64.powi(2) + 0.05f64.powi(2)).sqrt()).abs() < 1e-12
    );
}

#[test]
fn far_points_see_nothing() {
    let s = load("floor_wall.toml");
    assert!(near(&s, [0.0, 0.0, 0.2], 0.1).is_empty());
    assert!(near(&s, [0.5, 0.5, 0.0], 0.05).is_empty());
    // Just beyond max_dist: the floor is 20 mm below, the limit 19.9 mm.
    assert!(near(&s, [0.0, -0.05, 0.02], 0.0199).is_empty());
    assert_eq!(near(&s, [0.0, -0.05, 0.02], 0.0201).len(), 1);
}

#[test]
fn convex_edges_near_a_segment() {
    let s = load("floor_wall.toml");
    // A segment across the wall's top edge (y = 0.05, z = 0.08) in x = 0:
    // the edge is listed, with its ends at x = -0.1 and 0.1.
    let mut out: Vec<EdgeCandidate> = Vec::new();
    s.edges_near(&Point3::new(0.0, 0.04, 0.085), &Point3::new(0.0, 0.06, 0.085), 0.006, &mut out);
    let top = out
        .iter()
        .find(|e| {
            e.piece == 1 && e.ends.iter().all(|p| (p.y - 0.05).abs() < 1e-12 && (p.z - 0.08).abs() < 1e-12)
        })
        .expect("the wall's top front edge");
    assert!((top.ends[0].x + top.ends[1].x).abs() < 1e-12 && (top.ends[0].x - top.ends[1].x).abs() > 0.19);
    // Far above, nothing.
    out.clear();
    s.edges_near(&Point3::new(0.0, 0.0, 0.5), &Point3::new(0.1, 0.0, 0.5), 0.01, &mut out);
    assert!(out.is_empty(), "{out:?}");
}

#[test]
fn a_hull_answers_from_its_faces_edges_and_vertices() {
    // paper_block's ramp is a convex hull (piece 1): the 15 degree face F2
    // rises from (x = 0.05, z = 0) to (0.10, 0.0134) between y = -0.10 and 0.08.
    let s = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block")).expect("scene");
    let a = 15f64.to_radians();
    let n = [-a.sin(), 0.0, a.cos()];
    // 3 mm above the middle of F2.
    let mid = [0.075, -0.02, 0.025 * a.tan()];
    let p = [mid[0] + 0.003 * n[0], mid[1], mid[2] + 0.003 * n[2]];
    check(&s.surface_point(1, &Point3::from(p)), p, 0.003, n, SurfaceFeature::Face);
    // Beyond the ramp's end y = -0.10 by 2 mm, level with F2's middle and
    // 2 mm above it: the edge F2 / end face, 2 sqrt 2 mm away.
    let p = [mid[0] + 0.002 * n[0], -0.102, mid[2] + 0.002 * n[2]];
    let q = s.surface_point(1, &Point3::from(p));
    assert!((q.distance - 0.002 * 2f64.sqrt()).abs() < 1e-12, "{q:?}");
    assert_eq!(q.feature, SurfaceFeature::Edge);
    // Inside, 1 mm under F2's middle: F2 is the way out.
    let p = [mid[0] - 0.001 * n[0], mid[1], mid[2] - 0.001 * n[2]];
    check(&s.surface_point(1, &Point3::from(p)), p, -0.001, n, SurfaceFeature::Face);
}

#[test]
fn a_mesh_corner_shows_both_walls() {
    // The cube with a through-hole (x, y in [-0.005, 0.005]) is one mesh,
    // split into triangles. In the hole, 2 mm from the wall x = 0.005 and
    // 3 mm from y = 0.005: both walls, each by its own triangles.
    // The OBJ file's coordinates are single precision: 1e-7 m tolerances.
    let s = load("cube_with_hole.toml");
    let p = [0.003, 0.002, 0.0];
    let out = near(&s, p, 0.0035);
    assert_eq!(out.len(), 2, "one answer per wall, whatever the triangulation: {out:?}");
    let x_wall = out.iter().map(|o| o.1).find(|q| (q.normal + Vector3::x()).norm() < 1e-7).expect("x wall");
    let y_wall = out.iter().map(|o| o.1).find(|q| (q.normal + Vector3::y()).norm() < 1e-7).expect("y wall");
    assert!((x_wall.distance - 0.002).abs() < 1e-7 && (y_wall.distance - 0.003).abs() < 1e-7, "{out:?}");
    // Outside, 3 mm beside the face x = 0.02: that face only, once.
    let out = near(&s, [0.023, 0.007, -0.004], 0.004);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!((out[0].1.distance - 0.003).abs() < 1e-7 && (out[0].1.normal - Vector3::x()).norm() < 1e-7);
    // Beside the outer edge x = y = 0.02 (along z), 3 and 4 mm off: once, 5 mm.
    let out = near(&s, [0.023, 0.024, 0.0], 0.006);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!((out[0].1.distance - 0.005).abs() < 1e-7 && out[0].1.feature == SurfaceFeature::Edge, "{out:?}");
    // Off the corner (0.02, 0.02, 0.02) by (1, 2, 2) mm: once, 3 mm.
    let out = near(&s, [0.021, 0.022, 0.022], 0.004);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!(
        (out[0].1.distance - 0.003).abs() < 1e-7 && out[0].1.feature == SurfaceFeature::Vertex,
        "{out:?}"
    );
    // Inside the solid, 6 mm under the outer face y = -0.02 and 9 mm from
    // the hole: the outer face is the way out, the distance negative.
    let p = Point3::new(0.0, -0.014, 0.0);
    assert!(s.contains_point(&p));
    let deepest = (0..s.piece_count()).map(|i| s.surface_point(i, &p)).filter(|q| q.distance < 0.0).fold(
        None,
        |best: Option<SurfacePoint>, q| match best {
            Some(b) if b.distance.abs() <= q.distance.abs() => Some(b),
            _ => Some(q),
        },
    );
    let q = deepest.expect("a face reports the inside");
    assert!((q.distance + 0.006).abs() < 1e-7 && (q.normal + Vector3::y()).norm() < 1e-7, "{q:?}");
}
