//! Malformed scene files: each gives a clear message naming the file and
//! the field (and line where the parser knows it), exit status 2, no panic.

use std::path::{Path, PathBuf};
use std::process::Command;

const CABLE: &str = "
[cable]
length = 0.4
radius = 0.0025
bending_stiffness = 0.004
mass_per_length = 0.04
friction = 0.3
";

const TABLE: &str = "
[[solids]]
kind = \"box\"
center = [0.0, 0.0, -0.01]
half_extents = [0.1, 0.1, 0.01]
";

fn cube_obj() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cube_with_hole.obj"))
        .unwrap()
}

/// The cube mesh with its face lines changed by `edit`.
fn edited_cube(edit: impl Fn(&mut Vec<String>)) -> String {
    let mut faces: Vec<String> =
        cube_obj().lines().filter(|l| l.starts_with("f ")).map(String::from).collect();
    let verts: Vec<String> = cube_obj().lines().filter(|l| l.starts_with("v ")).map(String::from).collect();
    edit(&mut faces);
    format!("{}\n{}\n", verts.join("\n"), faces.join("\n"))
}

fn tetra(offset: usize, v: [[f64; 3]; 4]) -> (String, String) {
    let vs = v.iter().map(|p| format!("v {} {} {}", p[0], p[1], p[2])).collect::<Vec<_>>().join("\n");
    let o = offset;
    let fs = format!(
        "f {} {} {}\nf {} {} {}\nf {} {} {}\nf {} {} {}",
        o + 1,
        o + 3,
        o + 2,
        o + 1,
        o + 2,
        o + 4,
        o + 2,
        o + 3,
        o + 4,
        o + 3,
        o + 1,
        o + 4
    );
    (vs, fs)
}

fn mesh_scene(file: &str) -> String {
    format!("[[solids]]\nkind = \"mesh\"\nfile = \"{file}\"\n{CABLE}")
}

struct Case {
    name: &'static str,
    scene: String,
    /// Extra files (name, content) beside the scene.
    files: Vec<(&'static str, String)>,
    /// Substrings the message must contain (besides the file name).
    expect: &'static [&'static str],
}

fn cases() -> Vec<Case> {
    let s = |t: &str| t.to_string();
    let task = |start: &str, goal: &str| {
        format!("{TABLE}{CABLE}\n[tasks.T]\nstart = {{ position = {start} }}\ngrip = {{ end = \"start\", distance = 0.06 }}\ngoal = {goal}\n")
    };
    let (t1v, t1f) = tetra(0, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let (t2v, t2f) = tetra(4, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
    let two_tetra = format!("{t1v}\n{t2v}\n{t1f}\n{t2f}\n");
    vec![
        Case { name: "malformed TOML", scene: s("[[solids]\nkind = \"box\"\n"), files: vec![], expect: &["line 1"] },
        Case {
            name: "unknown solid kind",
            scene: format!("[[solids]]\nkind = \"sphere\"\nradius = 1.0\n{CABLE}"),
            files: vec![],
            expect: &["line 2", "unknown variant `sphere`", "box"],
        },
        Case {
            name: "unknown key",
            scene: format!("{TABLE}colour = \"red\"\n{CABLE}"),
            files: vec![],
            expect: &["line 6", "unknown field `colour`"],
        },
        Case {
            name: "missing key",
            scene: format!("[[solids]]\nkind = \"box\"\ncenter = [0.0, 0.0, 0.0]\n{CABLE}"),
            files: vec![],
            expect: &["line 1", "solids[0].half_extents", "three positive numbers"],
        },
        Case { name: "missing cable", scene: s(TABLE), files: vec![], expect: &["missing field `cable`"] },
        Case {
            // The field's own line, not the [cable] header's (line 7).
            name: "bad cable field",
            scene: format!("{TABLE}{}", CABLE.replace("radius = 0.0025", "radius = -0.0025")),
            files: vec![],
            expect: &["line 9:", "cable.radius"],
        },
        Case {
            name: "missing mesh file",
            scene: mesh_scene("nowhere.obj"),
            files: vec![],
            expect: &["solids[0].file", "nowhere.obj", "file not found"],
        },
        Case {
            name: "open mesh",
            scene: mesh_scene("m.obj"),
            files: vec![("m.obj", edited_cube(|f| {
                f.pop();
            }))],
            expect: &["line 3", "solids[0].file", "m.obj", "not closed"],
        },
        Case {
            name: "non-manifold mesh",
            scene: mesh_scene("m.obj"),
            // Two tetrahedra sharing one edge: four triangles on it.
            files: vec![("m.obj", two_tetra)],
            expect: &["m.obj", "not manifold"],
        },
        Case {
            name: "inconsistently oriented mesh",
            scene: mesh_scene("m.obj"),
            files: vec![("m.obj", edited_cube(|f| {
                // Turn one triangle around.
                let p: Vec<String> = f[3].split_whitespace().map(String::from).collect();
                f[3] = format!("f {} {} {}", p[1], p[3], p[2]);
            }))],
            expect: &["m.obj", "not consistently oriented"],
        },
        Case {
            name: "degenerate triangle",
            scene: mesh_scene("m.obj"),
            files: vec![("m.obj", edited_cube(|f| f.push("f 1 2 1".into())))],
            expect: &["m.obj", "degenerate"],
        },
        Case {
            name: "flat mesh",
            scene: mesh_scene("m.stl"),
            files: vec![(
                "m.stl",
                s("solid f\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n\
                   facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid f\n"),
            )],
            expect: &["m.stl", "encloses no volume"],
        },
        Case {
            name: "NaN size",
            scene: format!("[[solids]]\nkind = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [nan, 0.1, 0.1]\n{CABLE}"),
            files: vec![],
            expect: &["line 4", "solids[0].half_extents", "positive"],
        },
        Case {
            name: "infinite centre",
            scene: format!("[[solids]]\nkind = \"box\"\ncenter = [inf, 0.0, 0.0]\nhalf_extents = [0.1, 0.1, 0.1]\n{CABLE}"),
            files: vec![],
            expect: &["solids[0].center", "finite"],
        },
        Case {
            name: "zero size",
            scene: format!("{TABLE}\n[[solids]]\nkind = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [0.0, 0.1, 0.1]\n{CABLE}"),
            files: vec![],
            expect: &["line 10", "solids[1].half_extents", "positive"],
        },
        Case {
            name: "negative size",
            scene: format!("[[solids]]\nkind = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [0.1, -0.1, 0.1]\n{CABLE}"),
            files: vec![],
            expect: &["solids[0].half_extents", "positive"],
        },
        Case {
            name: "zero-volume convex solid",
            scene: format!(
                "[[solids]]\nkind = \"convex\"\npoints = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]\n{CABLE}"
            ),
            files: vec![],
            expect: &["solids[0].points", "zero volume"],
        },
        Case {
            name: "too many cable segments",
            scene: format!("{TABLE}{}segments = 100000\n", CABLE),
            files: vec![],
            expect: &["cable.segments", "at most 2000"],
        },
        Case {
            name: "negative cable radius",
            scene: format!("{TABLE}{}", CABLE.replace("radius = 0.0025", "radius = -0.0025")),
            files: vec![],
            expect: &["cable.radius", "> 0"],
        },
        Case {
            name: "face-name point on no face",
            scene: format!("{TABLE}\n[faces]\nF1 = [0.0, 0.0, 0.5]\n{CABLE}"),
            files: vec![],
            expect: &["faces.F1", "line 8", "lies on no face"],
        },
        Case {
            name: "two names for one face",
            scene: format!("{TABLE}\n[faces]\nF1 = [0.0, 0.0, 0.0]\nF2 = [0.05, 0.0, 0.0]\n{CABLE}"),
            files: vec![],
            expect: &["faces.F2", "names the same face as F1"],
        },
        Case {
            name: "goal naming no hole",
            scene: task("[0.0, 0.0, 0.1]", "{ end = \"start\", hole = \"Z\", min_depth = 0.01 }"),
            files: vec![],
            expect: &["tasks.T.goal.hole", "`Z`"],
        },
        Case {
            name: "goal naming no feature",
            scene: task("[0.0, 0.0, 0.1]", "{ end = \"start\", feature = \"E99\" }"),
            files: vec![],
            expect: &["tasks.T.goal.feature", "`E99`"],
        },
        Case {
            name: "hole narrower than the cable",
            scene: format!(
                "{TABLE}\n[faces]\nF1 = [0.0, 0.0, 0.0]\n[holes.H]\nface = \"F1\"\ncenter = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, -1.0]\n\
                 width_direction = [1.0, 0.0, 0.0]\nsize = [0.004, 0.01]\ndepth = 0.01\n{CABLE}"
            ),
            files: vec![],
            expect: &["holes.H.size", "diameter"],
        },
        Case {
            name: "task start inside a solid",
            scene: task("[0.0, 0.0, -0.005]", "{ end = \"start\", feature = \"F1\" }"),
            files: vec![],
            expect: &["tasks.T.start.position", "inside a solid"],
        },
        Case {
            name: "gripper sphere touching the table",
            scene: task("[0.0, 0.0, 0.01]", "{ end = \"start\", feature = \"F1\" }"),
            files: vec![],
            expect: &["tasks.T.start.position", "gripper sphere"],
        },
        Case {
            name: "task start whose straight cable runs through a solid",
            scene: format!("{TABLE}{CABLE}\n[faces]\nF1 = [0.0, 0.0, 0.0]\n[tasks.T]\nstart = {{ position = [0.0, 0.0, 0.1], rpy_deg = [0.0, -90.0, 0.0] }}\ngrip = {{ end = \"start\", distance = 0.06 }}\ngoal = {{ end = \"start\", feature = \"F1\" }}\n"),
            files: vec![],
            expect: &["tasks.T.start", "straight along the gripper's x axis", "inside a solid"],
        },
    ]
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dlonet-bad-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn malformed_scenes_fail_cleanly_with_status_2() {
    let cases = cases();
    assert!(cases.len() >= 12);
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let dir = temp_dir(&i.to_string());
        let path = dir.join("scene.toml");
        std::fs::write(&path, &c.scene).unwrap();
        for (name, text) in &c.files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        let out = Command::new(env!("CARGO_BIN_EXE_dlonet")).arg("scene").arg(&path).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        let file = path.display().to_string();
        // Shown with --nocapture, for reading the messages.
        println!("{}:\n  {}", c.name, err.trim().replace('\n', "\n  "));
        let mut problems = Vec::new();
        if out.status.code() != Some(2) {
            problems.push(format!("exit status {:?}", out.status.code()));
        }
        if err.contains("panicked") {
            problems.push("panicked".into());
        }
        if !err.contains(&file) {
            problems.push("file not named".into());
        }
        for e in c.expect {
            if !err.contains(e) {
                problems.push(format!("no `{e}`"));
            }
        }
        if !problems.is_empty() {
            failures.push(format!("{}: {}\n  stderr: {}", c.name, problems.join(", "), err.trim()));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_valid_base_scene_passes() {
    // The cases above differ from a valid file in one thing only.
    let dir = temp_dir("ok");
    let path = dir.join("scene.toml");
    std::fs::write(&path, format!("{TABLE}\n[faces]\nF1 = [0.0, 0.0, 0.0]\n{CABLE}\n[tasks.T]\nstart = {{ position = [0.0, 0.0, 0.1] }}\ngrip = {{ end = \"start\", distance = 0.06 }}\ngoal = {{ end = \"start\", feature = \"F1\" }}\n")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dlonet")).arg("scene").arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_scene_folder_stands_for_its_scene_toml() {
    let dir = temp_dir("folder");
    let text = format!("{TABLE}\n[faces]\nF1 = [0.0, 0.0, 0.0]\n{CABLE}\n");
    std::fs::write(dir.join("scene.toml"), &text).unwrap();
    let json = |p: &Path| {
        let out =
            Command::new(env!("CARGO_BIN_EXE_dlonet")).arg("scene").arg(p).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    assert_eq!(json(&dir), json(&dir.join("scene.toml")));
    // A folder without one names the file it looked for.
    std::fs::remove_file(dir.join("scene.toml")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dlonet")).arg("scene").arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&dir.join("scene.toml").display().to_string()), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
