//! Mesh solids: the cube with a square through-hole (OBJ) and an STL box.

use std::path::Path;

use dlonet::scene::Scene;

fn load(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name);
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn cube_with_hole_features() {
    let s = load("cube_with_hole.toml");
    // Top and bottom annuli, four outer sides, four hole walls.
    assert_eq!(s.faces().len(), 10);
    assert_eq!(s.edges().len(), 24);
    assert_eq!(s.vertices().len(), 16);
    let concave: Vec<_> = s.edges().iter().filter(|e| !e.convex).collect();
    assert_eq!(concave.len(), 4);
    for e in &concave {
        assert!((e.free_angle_deg - 90.0).abs() < 1e-6, "{}", e.name);
        // The hole's inner corners run along z through (+-5 mm, +-5 mm).
        let d = e.ends[1] - e.ends[0];
        assert!(d.x.abs() < 1e-9 && d.y.abs() < 1e-9 && (d.z.abs() - 0.04).abs() < 1e-9);
        assert!((e.ends[0].x.abs() - 0.005).abs() < 1e-9 && (e.ends[0].y.abs() - 0.005).abs() < 1e-9);
    }
    for e in s.edges().iter().filter(|e| e.convex) {
        assert!((e.free_angle_deg - 270.0).abs() < 1e-6, "{}", e.name);
    }
    // Annulus area: 40^2 - 10^2 mm^2, and it has one hole loop.
    let top = s.faces().iter().find(|f| f.normal.z > 0.5).unwrap();
    assert!((top.area - (0.04 * 0.04 - 0.01 * 0.01)).abs() < 1e-9);
    assert_eq!(top.outline.len(), 2);
    assert_eq!(top.edges.len(), 8);
}

#[test]
fn stl_box_on_a_plate() {
    let s = load("stl_box_on_plate.toml");
    // The plate's top loses the box's 30 x 20 mm footprint; the STL box
    // adds its own five visible faces; its bottom vanishes on the plate.
    let plate_top = s.faces().iter().find(|f| f.normal.z > 0.5 && f.area > 0.005).unwrap();
    assert!((plate_top.area - (0.1 * 0.1 - 0.03 * 0.02)).abs() < 1e-9);
    assert_eq!(s.faces().len(), 6 + 5);
    let foot: Vec<_> = s.edges().iter().filter(|e| !e.convex).collect();
    assert_eq!(foot.len(), 4);
    assert!(foot.iter().all(|e| (e.free_angle_deg - 90.0).abs() < 1e-6));
    let perimeter: f64 = foot.iter().map(|e| e.length).sum();
    assert!((perimeter - 0.1).abs() < 1e-6);
}
