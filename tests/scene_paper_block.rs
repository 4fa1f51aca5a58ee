//! paper_block against the figures of DESIGN §6 / issue 2, derived by hand
//! from the reconstruction (floor z = 0, ramp 15 degrees, wall y = 0.05, ...).

use std::path::Path;

use dlonet::scene::{world_transform, Scene};
use nalgebra::{Point3, Vector3};

const FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper_block/scene.toml");

fn load() -> Scene {
    Scene::load(Path::new(FILE)).unwrap_or_else(|e| panic!("{e}"))
}

fn edge<'a>(s: &'a Scene, name: &str) -> &'a dlonet::scene::Edge {
    &s.edges()[s.edge_by_name(name).unwrap_or_else(|| panic!("no edge {name}"))]
}

fn face_names(s: &Scene, e: &dlonet::scene::Edge) -> [String; 2] {
    [s.faces()[e.faces[0]].name.clone(), s.faces()[e.faces[1]].name.clone()]
}

#[test]
fn paper_faces_edges_and_vertex_v148() {
    let s = load();
    for f in ["F1", "F2", "F3", "F4", "F5", "F8"] {
        assert!(s.face_by_name(f).is_some(), "missing {f}");
    }
    let t15 = 15f64.to_radians();
    let normal = |f: &str| s.faces()[s.face_by_name(f).unwrap()].normal;
    assert!((normal("F1") - Vector3::z()).norm() < 1e-9);
    assert!((normal("F2") - Vector3::new(-t15.sin(), 0.0, t15.cos())).norm() < 1e-9);
    assert!((normal("F4") + Vector3::y()).norm() < 1e-9);
    assert!((normal("F5") + Vector3::x()).norm() < 1e-9);
    assert!((normal("F8") + Vector3::x()).norm() < 1e-9);
    // Areas from the dimensions: F1 0.2 x 0.15 plus the floor of bore A
    // (0.02 x 0.04); F3 0.1 x 0.15 plus the floor of bore B (0.06 x 0.015);
    // F8 0.04 x 0.012.
    let area = |f: &str| s.faces()[s.face_by_name(f).unwrap()].area;
    assert!((area("F1") - (0.2 * 0.15 + 0.02 * 0.04)).abs() < 1e-9);
    assert!((area("F3") - (0.1 * 0.15 + 0.06 * 0.015)).abs() < 1e-9);
    assert!((area("F8") - 0.04 * 0.012).abs() < 1e-9);
    assert!((area("F2") - 0.15 * 0.05 / t15.cos()).abs() < 1e-9);

    let expect = [("E12", ["F1", "F2"], 165.0, false), ("E23", ["F2", "F3"], 195.0, true)];
    let concave90 = [("E14", ["F1", "F4"]), ("E24", ["F2", "F4"]), ("E34", ["F3", "F4"])];
    for (name, faces, angle, convex) in
        expect.into_iter().chain(concave90.into_iter().map(|(n, f)| (n, f, 90.0, false)))
    {
        let e = edge(&s, name);
        assert_eq!(face_names(&s, e), faces.map(String::from), "{name}");
        assert!((e.free_angle_deg - angle).abs() < 1e-6, "{name}: {}", e.free_angle_deg);
        assert_eq!(e.convex, convex, "{name}");
    }
    // Lengths: E12 and E23 span the floor's depth 0.15; E24 the ramp's slant
    // 0.05 / cos 15; E34 the plateau 0.10 plus bore B's 0.06; E14 from V148
    // (x = -0.105) to the ramp foot (x = 0.05), E14b left of hole A.
    assert!((edge(&s, "E12").length - 0.15).abs() < 1e-6);
    assert!((edge(&s, "E24").length - 0.05 / t15.cos()).abs() < 1e-6);
    assert!((edge(&s, "E34").length - 0.16).abs() < 1e-6);
    assert!((edge(&s, "E14").length - 0.155).abs() < 1e-6);
    assert!((edge(&s, "E14b").length - 0.025).abs() < 1e-6);

    let v = &s.vertices()[s.vertex_by_name("V148").expect("V148")];
    assert!((v.position - Point3::new(-0.105, 0.05, 0.0)).norm() < 1e-6, "{:?}", v.position);
    let e14 = edge(&s, "E14");
    assert!(e14.vertices.contains(&s.vertex_by_name("V148")), "E14 ends at V148");
    // Neighbour links are consistent.
    for (i, e) in s.edges().iter().enumerate() {
        for f in e.faces {
            assert!(s.faces()[f].edges.contains(&i));
        }
    }
    for (i, v) in s.vertices().iter().enumerate() {
        assert!(v.faces.len() >= 3, "{}", v.name);
        for &e in &v.edges {
            assert!(s.edges()[e].vertices.contains(&Some(i)));
        }
    }
}

#[test]
fn seams_between_solids_leave_no_face_or_edge() {
    let s = load();
    // Counted by hand: F1-F5, F8, the three other walls of bore A, the
    // three other walls of bore B, and the six outer sides of the block.
    assert_eq!(s.faces().len(), 18);
    let on_plane = |n: Vector3<f64>, d: f64| {
        s.faces()
            .iter()
            .filter(|f| (f.normal - n).norm() < 1e-9 && (f.outline[0][0].coords.dot(&n) - d).abs() < 1e-9)
            .count()
    };
    assert_eq!(on_plane(Vector3::z(), 0.0), 1, "floor slab, ramp and plateau seams");
    assert_eq!(on_plane(-Vector3::y(), -0.05), 1, "the four wall boxes make one F4");
    assert_eq!(on_plane(Vector3::z(), 0.08), 1, "wall and end-wall tops merge");
    assert_eq!(on_plane(-Vector3::x(), -0.10), 0, "ramp/plateau seam at x = 0.10");
    assert_eq!(on_plane(Vector3::x(), 0.10), 0, "ramp/plateau seam at x = 0.10");
    for e in s.edges() {
        let a = e.free_angle_deg;
        assert!((a - 180.0).abs() > 1.0, "{} is flat ({a})", e.name);
        assert!([90.0, 165.0, 195.0, 270.0].iter().any(|x| (a - x).abs() < 1e-6), "{}: {a}", e.name);
    }
}

#[test]
fn rigid_motion_keeps_names_and_angles() {
    let s = load();
    let w = world_transform(30.0, Vector3::new(0.3, -0.2, 0.05));
    let r = Scene::load_with(Path::new(FILE), &w).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.faces().len(), r.faces().len());
    assert_eq!(s.edges().len(), r.edges().len());
    assert_eq!(s.vertices().len(), r.vertices().len());
    for (a, b) in s.faces().iter().zip(r.faces()) {
        assert_eq!(a.name, b.name);
        assert!((w.rotation * a.normal - b.normal).norm() < 1e-9, "{}", a.name);
        assert!((a.area - b.area).abs() < 1e-9);
    }
    for (a, b) in s.edges().iter().zip(r.edges()) {
        assert_eq!(a.name, b.name);
        assert_eq!(face_names(&s, a), face_names(&r, b));
        assert!((a.free_angle_deg - b.free_angle_deg).abs() < 1e-6, "{}", a.name);
        assert_eq!(a.convex, b.convex);
        assert!((a.length - b.length).abs() < 1e-6);
    }
    for (a, b) in s.vertices().iter().zip(r.vertices()) {
        assert_eq!(a.name, b.name);
        assert!((w * a.position - b.position).norm() < 1e-6, "{}", a.name);
    }
    let v = &r.vertices()[r.vertex_by_name("V148").unwrap()];
    assert!((w * Point3::new(-0.105, 0.05, 0.0) - v.position).norm() < 1e-6);
}

#[test]
fn goals_hold_inside_the_bores_only() {
    let s = load();
    let a = &s.task("A").unwrap().goal;
    let b = &s.task("B").unwrap().goal;
    let into_a = Vector3::y();
    // Hole A opening centre (-0.115, 0.05, 0.006), axis +y, 0.04 deep.
    assert!(a.holds(&s, &Point3::new(-0.115, 0.065, 0.003), &into_a));
    assert!(!a.holds(&s, &Point3::new(-0.115, 0.055, 0.003), &into_a), "only 5 mm deep");
    assert!(!a.holds(&s, &Point3::new(-0.10, 0.065, 0.003), &into_a), "beside the bore");
    assert!(!b.holds(&s, &Point3::new(-0.115, 0.065, 0.003), &into_a), "goal B is hole B");
    let h = 0.05 * 15f64.to_radians().tan();
    assert!(b.holds(&s, &Point3::new(0.25, 0.045, h + 0.003), &Vector3::x()));
    assert!(!b.holds(&s, &Point3::new(0.205, 0.045, h + 0.003), &Vector3::x()));
}

#[test]
fn cli_json_lists_the_paper_features() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dlonet"))
        .args(["scene", FILE, "--json"])
        .output()
        .expect("run dlonet");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let names = |k: &str| -> Vec<String> {
        v[k].as_array().unwrap().iter().map(|x| x["name"].as_str().unwrap().to_string()).collect()
    };
    for f in ["F1", "F2", "F3", "F4", "F5", "F8"] {
        assert!(names("faces").contains(&f.to_string()));
    }
    let e = v["edges"].as_array().unwrap().iter().find(|e| e["name"] == "E12").unwrap();
    assert!((e["free_angle_deg"].as_f64().unwrap() - 165.0).abs() < 1e-6);
    assert_eq!(e["convex"], false);
    // The paper's classes (§3): E12 transient, the wall's 90 degree edges
    // stable, V148 in-stable. E23, which the paper calls in-stable, drops
    // 15 degrees, less than the end's inclination of 30.7 degrees for the
    // 6 cm grip of task A (45 - 1.5 * 0.01 / 0.06 rad): the end lands on F3,
    // transient (contact::stability, "Convex edges").
    assert_eq!(e["stability"], "T");
    for (name, class) in [("E23", "T"), ("E14", "S"), ("E24", "S"), ("E34", "S")] {
        let e = v["edges"].as_array().unwrap().iter().find(|e| e["name"] == name).unwrap();
        assert_eq!(e["stability"], class, "{name}");
    }
    let e = v["edges"].as_array().unwrap().iter().find(|e| e["name"] == "E23").unwrap();
    assert!((e["free_angle_deg"].as_f64().unwrap() - 195.0).abs() < 1e-6);
    assert_eq!(e["convex"], true);
    let vx = v["vertices"].as_array().unwrap().iter().find(|x| x["name"] == "V148").unwrap();
    let p: Vec<f64> = vx["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((p[0] + 0.105).abs() < 1e-6 && (p[1] - 0.05).abs() < 1e-6 && p[2].abs() < 1e-6);
    assert_eq!(vx["stability"], "I");
}
