//! The two other shipped scenes, unguided_hole (paper Fig. 8) and u_channel,
//! against features, angles, areas and distances derived by hand from the
//! dimensions written in their files' comments.

use std::path::Path;

use dlonet::dlo::CableEnd;
use dlonet::scene::{world_transform, Goal, Scene, GRIPPER_RADIUS};
use dlonet::sim::Environment;
use nalgebra::{Point3, Vector3};

fn load(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).join("scene.toml");
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < 1e-8, "{what}: {a} != {b}");
}

fn near(p: &Point3<f64>, q: [f64; 3], what: &str) {
    assert!((p - Point3::from(q)).norm() < 1e-9, "{what}: {p} != {q:?}");
}

/// Checks an edge: its two faces, free-space angle, convexity, length.
fn check_edge(s: &Scene, name: &str, faces: [&str; 2], angle: f64, length: f64) {
    let e = &s.edges()[s.edge_by_name(name).unwrap_or_else(|| panic!("{}: no edge {name}", s.name()))];
    assert_eq!([s.faces()[e.faces[0]].name.as_str(), s.faces()[e.faces[1]].name.as_str()], faces, "{name}");
    close(e.free_angle_deg, angle, name);
    assert_eq!(e.convex, angle > 180.0, "{name}");
    close(e.length, length, name);
}

fn check_face(s: &Scene, name: &str, normal: [f64; 3], area: f64) {
    let f = &s.faces()[s.face_by_name(name).unwrap_or_else(|| panic!("{}: no face {name}", s.name()))];
    assert!((f.normal - Vector3::from(normal)).norm() < 1e-9, "{name}: normal {}", f.normal);
    close(f.area, area, name);
}

fn check_vertex(s: &Scene, name: &str, at: [f64; 3]) {
    let v = &s.vertices()[s.vertex_by_name(name).unwrap_or_else(|| panic!("{}: no vertex {name}", s.name()))];
    near(&v.position, at, name);
}

/// The start pose is free: the grip point is outside every solid and at
/// least a gripper radius from them, and the straight cable it holds (the
/// manipulated end `grip` ahead along +x of the gripper, the rest behind)
/// passes through no solid.
fn start_is_free(s: &Scene, task: &str) -> f64 {
    let t = s.task(task).unwrap();
    let g = Point3::from(t.start.translation.vector);
    let tangent = t.start.rotation * Vector3::x();
    let l = s.cable().length;
    for k in 0..=400 {
        let a = t.grip.distance - l * k as f64 / 400.0;
        let p = g + tangent * a;
        assert!(!s.contains_point(&p), "{}: the start cable at {p} is inside a solid", s.name());
    }
    let mut out = Vec::new();
    s.point_proximity(&g, 1.0, &mut out);
    let clearance = out.iter().map(|p| p.distance).fold(f64::INFINITY, f64::min);
    assert!(clearance >= GRIPPER_RADIUS);
    clearance
}

// ---------------------------------------------------------------- unguided_hole

#[test]
fn unguided_hole_features() {
    let s = load("unguided_hole");
    // Table 6 faces (its top an annulus), block top with the opening, 4 block
    // sides, 4 hole walls, hole bottom: 16. Edges: hole rim 4, inner corners
    // 4, bottom 4, block rim 4, block corners 4, foot 4, table 12: 36.
    // Vertices: hole rim 4, bottom 4, block top 4, foot 4, table 8: 24.
    assert_eq!((s.faces().len(), s.edges().len(), s.vertices().len()), (16, 36, 24));
    check_face(&s, "F1", [0.0, 0.0, 1.0], 0.08 * 0.08 - 0.01 * 0.01);
    for (f, n) in
        [("F2", [1.0, 0.0, 0.0]), ("F3", [0.0, 1.0, 0.0]), ("F4", [-1.0, 0.0, 0.0]), ("F5", [0.0, -1.0, 0.0])]
    {
        check_face(&s, f, n, 0.01 * 0.03);
    }
    check_face(&s, "F6", [0.0, 0.0, 1.0], 0.01 * 0.01);
    check_face(&s, "F7", [0.0, 0.0, 1.0], 0.3 * 0.3 - 0.08 * 0.08);
    for (f, n) in [
        ("F8", [0.0, -1.0, 0.0]),
        ("F9", [1.0, 0.0, 0.0]),
        ("F10", [0.0, 1.0, 0.0]),
        ("F11", [-1.0, 0.0, 0.0]),
    ] {
        check_face(&s, f, n, 0.08 * 0.04);
    }
    // The top face keeps the opening as a hole loop.
    assert_eq!(s.faces()[s.face_by_name("F1").unwrap()].outline.len(), 2);
    // No seam face: the total surface is the table's box (0.3 x 0.3 x
    // 0.02) less the opening, plus the block's four sides, the hole's walls
    // and its bottom (the block's top takes the area its foot takes from
    // the table's top).
    let total: f64 = s.faces().iter().map(|f| f.area).sum();
    close(total, 2.0 * 0.09 - 0.0001 + 4.0 * 0.3 * 0.02 + 4.0 * 0.0032 + 4.0 * 0.0003 + 0.0001, "total area");

    for (e, f) in [("E12", ["F1", "F2"]), ("E13", ["F1", "F3"]), ("E14", ["F1", "F4"]), ("E15", ["F1", "F5"])]
    {
        check_edge(&s, e, f, 270.0, 0.01); // the hole's rim: convex
    }
    for (e, f) in [("E23", ["F2", "F3"]), ("E34", ["F3", "F4"]), ("E45", ["F4", "F5"]), ("E25", ["F2", "F5"])]
    {
        check_edge(&s, e, f, 90.0, 0.03); // inner vertical corners: concave
    }
    for (e, f) in [("E26", ["F2", "F6"]), ("E36", ["F3", "F6"]), ("E46", ["F4", "F6"]), ("E56", ["F5", "F6"])]
    {
        check_edge(&s, e, f, 90.0, 0.01); // the hole's bottom: concave
    }
    for (e, f) in
        [("E18", ["F1", "F8"]), ("E19", ["F1", "F9"]), ("E1_10", ["F1", "F10"]), ("E1_11", ["F1", "F11"])]
    {
        check_edge(&s, e, f, 270.0, 0.08);
    }
    for (e, f) in [
        ("E89", ["F8", "F9"]),
        ("E9_10", ["F9", "F10"]),
        ("E10_11", ["F10", "F11"]),
        ("E8_11", ["F8", "F11"]),
    ] {
        check_edge(&s, e, f, 270.0, 0.04);
    }
    for (e, f) in
        [("E78", ["F7", "F8"]), ("E79", ["F7", "F9"]), ("E7_10", ["F7", "F10"]), ("E7_11", ["F7", "F11"])]
    {
        check_edge(&s, e, f, 90.0, 0.08); // the block's foot
    }
    // Concave: the hole's inner corners and bottom, the block's foot.
    assert_eq!(s.edges().iter().filter(|e| !e.convex).count(), 12);
    let (h, b) = (0.005, 0.04);
    for (v, p) in [
        ("V123", [-h, -h, 0.04]),
        ("V134", [h, -h, 0.04]),
        ("V145", [h, h, 0.04]),
        ("V125", [-h, h, 0.04]),
        ("V236", [-h, -h, 0.01]),
        ("V346", [h, -h, 0.01]),
        ("V456", [h, h, 0.01]),
        ("V256", [-h, h, 0.01]),
        ("V189", [b, -b, 0.04]),
        ("V1_9_10", [b, b, 0.04]),
        ("V1_10_11", [-b, b, 0.04]),
        ("V1_8_11", [-b, -b, 0.04]),
        ("V789", [b, -b, 0.0]),
        ("V7_9_10", [b, b, 0.0]),
        ("V7_10_11", [-b, b, 0.0]),
        ("V7_8_11", [-b, -b, 0.0]),
    ] {
        check_vertex(&s, v, p);
    }
}

#[test]
fn unguided_hole_task_goal_and_uncertainty() {
    let s = load("unguided_hole");
    assert_eq!(s.tasks().len(), 1);
    let t = s.task("insert").expect("task insert");
    assert_eq!(t.grip.end, CableEnd::Start);
    close(t.grip.distance, 0.06, "grip distance");
    near(&Point3::from(t.start.translation.vector), [0.02, -0.03, 0.13], "start");
    // Pitch 90 degrees: the tangent toward V_S points straight down.
    assert!((t.start.rotation * Vector3::x() + Vector3::z()).norm() < 1e-9);
    // Clearance: above the block's top (z = 0.04) within its footprint.
    close(start_is_free(&s, "insert"), 0.13 - 0.04, "gripper clearance");

    let Goal::InHole { end, hole, min_depth, max_angle_deg } = t.goal.clone() else { panic!("a hole goal") };
    assert_eq!(end, CableEnd::Start);
    assert_eq!(s.holes()[hole].name, "H");
    close(min_depth, 0.01, "min depth");
    assert!(max_angle_deg.is_none());
    let down = -Vector3::z();
    // The opening is at z = 0.04, the bottom at z = 0.01.
    assert!(t.goal.holds(&s, &Point3::new(0.0, 0.0, 0.02), &down), "20 mm deep");
    assert!(t.goal.holds(&s, &Point3::new(0.003, -0.004, 0.0299), &down), "10.1 mm deep, off centre");
    assert!(!t.goal.holds(&s, &Point3::new(0.0, 0.0, 0.035), &down), "5 mm deep");
    assert!(!t.goal.holds(&s, &Point3::new(0.0, 0.0, 0.06), &down), "above the opening");
    assert!(!t.goal.holds(&s, &Point3::new(0.007, 0.0, 0.02), &down), "beside the hole, in the block");

    // DESIGN §6: block x, y N(0, 8 mm), yaw N(0, 5 deg); the rest default.
    let u = s.uncertainty();
    assert_eq!(u.environment.translation_sd, [0.008, 0.008, 0.001]);
    assert_eq!(u.environment.rotation_sd_deg, [1.0, 1.0, 5.0]);
    assert_eq!(u.rest_curvature_sd, 2.0);
    assert_eq!(u.bending_stiffness_log_sigma, 0.2);
    assert_eq!(u.friction_range, [0.2, 0.5]);
    assert_eq!(u.grip_distance_sd, 0.002);
    assert_eq!(u.grip_angle_sd_deg, 3.0);
}

// ---------------------------------------------------------------- u_channel

#[test]
fn u_channel_features() {
    let s = load("u_channel");
    // Faces: the 8 named (channel floor, walls, end wall, bore side, ceiling
    // and end, table top), the channel's front (a U), back, two outer
    // sides, two wall tops, the end wall's top, the table's 5 others: 20.
    // Edges: 14 inside the channel and bore, 5 more on the end wall's face,
    // 8 around the front, 2 + 2 along the wall tops, 2 + 2 along the outer
    // sides, 2 at the back, 12 on the table: 51. Vertices: 8 at the bore, 2
    // where the wall tops meet the end wall, 8 at the front, 6 on the end
    // wall's top, 2 at the back's foot, 8 on the table: 34.
    assert_eq!((s.faces().len(), s.edges().len(), s.vertices().len()), (20, 51, 34));
    // Areas: the floor 0.2 x 0.024 plus the bore's floor 0.03 x 0.012; the
    // left wall 0.2 x 0.025 plus the bore's side 0.03 x 0.022; the end wall
    // the band above the channel walls (0.044 x 0.015) plus the channel's
    // section (0.024 x 0.025) less the opening (0.012 wide, 0.022 high).
    check_face(&s, "F1", [0.0, 0.0, 1.0], 0.2 * 0.024 + 0.03 * 0.012);
    check_face(&s, "F2", [0.0, -1.0, 0.0], 0.2 * 0.025 + 0.03 * 0.022);
    check_face(&s, "F3", [0.0, 1.0, 0.0], 0.2 * 0.025);
    check_face(&s, "F4", [-1.0, 0.0, 0.0], 0.044 * 0.015 + 0.024 * 0.025 - 0.012 * 0.022);
    check_face(&s, "F5", [0.0, 1.0, 0.0], 0.03 * 0.022);
    check_face(&s, "F6", [0.0, 0.0, -1.0], 0.03 * 0.012);
    check_face(&s, "F7", [-1.0, 0.0, 0.0], 0.012 * 0.022);
    check_face(&s, "F8", [0.0, 0.0, 1.0], 0.4 * 0.2 - 0.24 * 0.044);
    // No seam face: the table's box, plus F1..F7, the channel's front (U:
    // 0.044 x 0.01 + 2 x 0.01 x 0.025), back (0.044 x 0.05), outer sides
    // (2 x 0.009), wall tops (2 x 0.2 x 0.01), the end wall's top (0.04 x
    // 0.044); the channel's footprint moves from the table top to nowhere.
    let named: f64 = ["F1", "F2", "F3", "F4", "F5", "F6", "F7"]
        .iter()
        .map(|f| s.faces()[s.face_by_name(f).unwrap()].area)
        .sum();
    let expected = (0.4 * 0.2 - 0.24 * 0.044)
        + 0.08
        + 2.0 * (0.4 + 0.2) * 0.02
        + named
        + (0.044 * 0.01 + 2.0 * 0.01 * 0.025)
        + 0.044 * 0.05
        + 2.0 * (0.24 * 0.035 + 0.04 * 0.015)
        + 2.0 * 0.2 * 0.01
        + 0.04 * 0.044;
    close(s.faces().iter().map(|f| f.area).sum(), expected, "total area");

    // The floor-left wall corner runs from the channel's front straight into
    // the bore, to its end: 0.20 + 0.03.
    check_edge(&s, "E12", ["F1", "F2"], 90.0, 0.23);
    let e12 = &s.edges()[s.edge_by_name("E12").unwrap()];
    let ends: Vec<String> = e12.vertices.iter().flatten().map(|&v| s.vertices()[v].name.clone()).collect();
    assert!(ends.contains(&"V127".to_string()), "E12 ends at the bore's end: {ends:?}");
    check_edge(&s, "E13", ["F1", "F3"], 90.0, 0.2);
    check_edge(&s, "E14", ["F1", "F4"], 90.0, 0.012);
    check_edge(&s, "E24", ["F2", "F4"], 90.0, 0.035 - 0.032);
    check_edge(&s, "E34", ["F3", "F4"], 90.0, 0.025);
    check_edge(&s, "E45", ["F4", "F5"], 270.0, 0.022);
    check_edge(&s, "E46", ["F4", "F6"], 270.0, 0.012);
    for (e, f) in [("E15", ["F1", "F5"]), ("E26", ["F2", "F6"]), ("E56", ["F5", "F6"])] {
        check_edge(&s, e, f, 90.0, 0.03);
    }
    // The bore's end: 12 mm across, 22 mm up.
    for (e, f, length) in [
        ("E17", ["F1", "F7"], 0.012),
        ("E27", ["F2", "F7"], 0.022),
        ("E57", ["F5", "F7"], 0.022),
        ("E67", ["F6", "F7"], 0.012),
    ] {
        check_edge(&s, e, f, 90.0, length);
    }
    // Concave: the 12 inside the channel and bore (all but the rim E45,
    // E46), the wall tops against the end wall (2), the channel's foot on
    // the table (front, back, two sides). Everything else convex, 270.
    let concave: Vec<&str> = s.edges().iter().filter(|e| !e.convex).map(|e| e.name.as_str()).collect();
    assert_eq!(concave.len(), 12 + 2 + 4, "{concave:?}");
    for e in s.edges() {
        let want = if e.convex { 270.0 } else { 90.0 };
        close(e.free_angle_deg, want, &e.name);
    }
    for (v, p) in [
        ("V134", [0.2, -0.012, 0.01]),
        ("V145", [0.2, 0.0, 0.01]),
        ("V456", [0.2, 0.0, 0.032]),
        ("V246", [0.2, 0.012, 0.032]),
        ("V157", [0.23, 0.0, 0.01]),
        ("V567", [0.23, 0.0, 0.032]),
        ("V267", [0.23, 0.012, 0.032]),
        ("V127", [0.23, 0.012, 0.01]),
    ] {
        check_vertex(&s, v, p);
    }
    // The bore's corner at the channel's floor and left wall is no vertex:
    // there only F1 and F2 meet (the end wall is cut away by the opening).
    assert!(s.vertices().iter().all(|v| (v.position - Point3::new(0.2, 0.012, 0.01)).norm() > 1e-6));
}

#[test]
fn u_channel_task_goal_and_uncertainty() {
    let s = load("u_channel");
    assert_eq!(s.tasks().len(), 1);
    let t = s.task("insert").expect("task insert");
    assert_eq!(t.grip.end, CableEnd::Start);
    close(t.grip.distance, 0.06, "grip distance");
    // rpy (0, 45, 20): tangent (cos 20 cos 45, sin 20 cos 45, -sin 45).
    let (c, s45, c20, s20) = (
        45f64.to_radians().cos(),
        45f64.to_radians().sin(),
        20f64.to_radians().cos(),
        20f64.to_radians().sin(),
    );
    assert!((t.start.rotation * Vector3::x() - Vector3::new(c20 * c, s20 * c, -s45)).norm() < 1e-9);
    // Nearest to the gripper at (0.05, -0.01, 0.09): the right wall's inner
    // top edge at y = -0.012, z = 0.035.
    close(start_is_free(&s, "insert"), (0.002f64.powi(2) + 0.055f64.powi(2)).sqrt(), "gripper clearance");

    let Goal::InHole { hole, min_depth, .. } = t.goal.clone() else { panic!("a hole goal") };
    assert_eq!(s.holes()[hole].name, "bore");
    close(min_depth, 0.01, "min depth");
    let along = Vector3::x();
    // The opening is at x = 0.20, the bore's end at x = 0.23.
    assert!(t.goal.holds(&s, &Point3::new(0.22, 0.006, 0.016), &along), "20 mm deep");
    assert!(
        t.goal.holds(&s, &Point3::new(0.2101, 0.0025, 0.0125), &along),
        "10.1 mm deep, on the floor in the corner"
    );
    assert!(!t.goal.holds(&s, &Point3::new(0.205, 0.006, 0.016), &along), "5 mm deep");
    assert!(!t.goal.holds(&s, &Point3::new(0.15, 0.006, 0.016), &along), "in the channel");
    assert!(!t.goal.holds(&s, &Point3::new(0.22, -0.006, 0.016), &along), "beside the bore, in the end wall");

    // No [uncertainty] table: the DESIGN §6 defaults.
    let u = s.uncertainty();
    assert_eq!(u.environment.translation_sd, [0.003, 0.003, 0.001]);
    assert_eq!(u.environment.rotation_sd_deg, [1.0, 1.0, 2.0]);
    assert_eq!(u.rest_curvature_sd, 2.0);
    assert_eq!(u.friction_range, [0.2, 0.5]);
}

#[test]
fn rigid_motion_keeps_names_and_angles() {
    for name in ["unguided_hole", "u_channel"] {
        let a = load(name);
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).join("scene.toml");
        let world = world_transform(30.0, Vector3::new(0.4, -0.2, 0.05));
        let b = Scene::load_with(&p, &world).unwrap_or_else(|e| panic!("{e}"));
        let key = |s: &Scene| -> Vec<(String, String, String, i64)> {
            s.edges()
                .iter()
                .map(|e| {
                    (
                        e.name.clone(),
                        s.faces()[e.faces[0]].name.clone(),
                        s.faces()[e.faces[1]].name.clone(),
                        (e.free_angle_deg * 1e6).round() as i64,
                    )
                })
                .collect()
        };
        assert_eq!(key(&a), key(&b), "{name}");
        for (va, vb) in a.vertices().iter().zip(b.vertices()) {
            assert_eq!(va.name, vb.name);
            assert!((world * va.position - vb.position).norm() < 1e-9, "{name} {}", va.name);
        }
        // The goal moves with the scene.
        let t = b.tasks()[0].goal.clone();
        let h = &b.holes()[match t {
            Goal::InHole { hole, .. } => hole,
            _ => unreachable!(),
        }];
        let deep = h.center + h.axis.into_inner() * 0.02;
        assert!(t.holds(&b, &deep, &h.axis));
    }
}
