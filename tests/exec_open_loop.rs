//! Open-loop execution end to end (`dlonet exec`): the paper's Fig. 7
//! programs reach goals A and B in the nominal world, checked against the
//! bores' geometry as DESIGN §6 gives it; the observed transition classes
//! are Fig. 7's; a wrong expectation fails as "transition not observed" at
//! its step; a guarded move goes on through a situation it does not expect;
//! a `nop` checks its situation; bad input exits 2 naming file and field.
//!
//! The fixtures tests/data/program_{a,b}_fig7.json are written by hand after
//! tests/paper_example.rs (the motions this simulator executes): Fig. 7's
//! rows with the situations the simulator produces. Sub-task B (12 cm grip)
//! lays the body into the corner as the paper test does: +y and down at 45
//! degrees onto F4, straight down into E34 (point to line), then 10 cm
//! along E34.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scene() -> String {
    root().join("scenes/paper_block/scene.toml").display().to_string()
}

fn fixture(name: &str) -> PathBuf {
    root().join("tests/data").join(name)
}

fn dlonet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dlonet")).args(args).output().expect("binary runs")
}

fn exec_json(program: &Path, extra: &[&str]) -> Value {
    let p = program.display().to_string();
    let s = scene();
    let mut args = vec!["exec", s.as_str(), p.as_str(), "--json"];
    args.extend_from_slice(extra);
    let out = dlonet(&args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// A fixture changed by `edit`, written to a temporary file.
fn variant(name: &str, tag: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture(name)).expect("fixture")).expect("JSON");
    edit(&mut v);
    let path = std::env::temp_dir().join(format!("dlonet_exec_{}_{tag}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string_pretty(&v).expect("JSON")).expect("write");
    path
}

fn position(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [0, 1, 2].map(|i| a[i].as_f64().expect("number"))
}

/// Bore A (DESIGN §6): opening x in [-0.125, -0.105], z in [0, 0.012] in
/// the wall plane y = 0.05, 0.04 deep in +y; goal A: V_S at least 10 mm in.
fn in_bore_a(p: [f64; 3]) -> bool {
    (-0.125..=-0.105).contains(&p[0]) && (0.0..=0.012).contains(&p[2]) && (0.06..=0.09).contains(&p[1])
}

/// Bore B: opening y in [0.035, 0.05], z in [0.0134, 0.0254] in the end
/// wall x = 0.20, 0.06 deep in +x; goal B: V_E at least 10 mm in.
fn in_bore_b(p: [f64; 3]) -> bool {
    (0.035..=0.05).contains(&p[1]) && (0.0134..=0.0254).contains(&p[2]) && (0.21..=0.26).contains(&p[0])
}

/// Whether a situation's text has a transient or in-stable state: Fig. 7's
/// rows of the transitions a guarded move passes through, not stops in.
fn passes_through(situation: &Value) -> bool {
    let text = situation.as_str().expect("situation text");
    text.split(['&', '∧'])
        .any(|state| state.trim().rsplit_once('^').is_some_and(|(_, c)| c.ends_with(['T', 'I'])))
}

fn steps(r: &Value) -> &Vec<Value> {
    r["steps"].as_array().expect("steps")
}

/// Fig. 7's transition column for the moves whose situation the simulator
/// reproduces (the last pushes of each table are checked by the goal).
fn assert_fig7_transitions(r: &Value, expected: &[(usize, &str)]) {
    for &(i, class) in expected {
        let s = &steps(r)[i];
        assert_eq!(s["transition"], class, "program step {i}");
        assert_eq!(s["observed_transition"], class, "observed step {i}: {s}");
    }
}

#[test]
fn program_a_reaches_goal_a_in_the_nominal_world() {
    let r = exec_json(&fixture("program_a_fig7.json"), &["--level", "0"]);
    assert_eq!(r["success"], true, "{r:#}");
    assert!(r["failure"].is_null());
    assert!(in_bore_a(position(&r["end_position_m"])), "V_S at {}", r["end_position_m"]);
    // Every step up to the final push did what the program says.
    let s = steps(&r);
    assert_eq!(s.len(), 9);
    for step in &s[..7] {
        assert_eq!(step["status"], "ok", "{step}");
        if passes_through(&step["expected_situation"]) {
            continue;
        }
        if step["command"] == "nop" {
            // The nop after the snap names the body's incidental rest on
            // E4_12, which the default check does not require: the end's
            // state (V_S first) must agree.
            let end = |v: &Value| v.as_str().and_then(|t| t.split(" & ").next()).map(str::to_string);
            assert_eq!(end(&step["observed_situation"]), end(&step["expected_situation"]), "{step}");
        } else {
            assert_eq!(step["observed_situation"], step["expected_situation"], "{step}");
        }
    }
    assert_eq!(s[5]["passed"], serde_json::json!(["V_S/V148^I"]));
    assert_fig7_transitions(
        &r,
        &[(1, "establishing"), (2, "transfer"), (3, "establishing"), (4, "transfer")],
    );
    assert_eq!(s[5]["observed_transition"], "spontaneous");
    // The 2 cm push ends in the bore's corner, where the force guard may
    // end it: a transfer cut short by the guard is done.
    assert_eq!(s[7]["status"], "ok");
    assert!(r["stopped_by"].is_null());
    // Motion length: the steps' own travels summed.
    let total: f64 = s.iter().map(|x| x["path_m"].as_f64().expect("path")).sum();
    assert!((r["motion_length_m"].as_f64().expect("length") - total).abs() < 1e-12);
    assert!(total > 0.018 + 0.01 + 0.005 + 0.01 + 0.02);
}

#[test]
fn program_b_reaches_goal_b_in_the_nominal_world() {
    let r = exec_json(&fixture("program_b_fig7.json"), &[]);
    assert_eq!(r["success"], true, "{r:#}");
    assert!(in_bore_b(position(&r["end_position_m"])), "V_E at {}", r["end_position_m"]);
    assert!(r["stopped_by"].is_null());
    let s = steps(&r);
    assert_eq!(s.len(), 13);
    for step in s {
        assert_eq!(step["status"], "ok", "{step}");
        if step["command"] != "open" && !passes_through(&step["expected_situation"]) {
            assert_eq!(step["observed_situation"], step["expected_situation"], "{step}");
        }
    }
    assert_eq!(s[3]["passed"], serde_json::json!(["V_E/E12^T"]));
    assert_eq!(s[5]["passed"], serde_json::json!(["V_E/E23^T"]));
    assert_fig7_transitions(
        &r,
        &[
            (1, "establishing"),
            (2, "transfer"),
            (3, "transient"),
            (5, "transient"),
            (7, "establishing"),
            (8, "transfer"),
            (9, "establishing"),
            (10, "point_line"),
            (11, "transfer"),
        ],
    );
    // Robot time: at least the travel at the nominal speed.
    let length = r["motion_length_m"].as_f64().expect("length");
    assert!(r["robot_time_s"].as_f64().expect("time") >= length / dlonet::exec::ROBOT_SPEED - 1e-9);
    assert!(r["final_situation"].as_str().expect("text").ends_with("V_E/E34^S"));
}

#[test]
fn a_wrong_expected_situation_is_a_transition_not_observed() {
    // Step 7 moves +y into E34; expecting the wall F4 there instead, the
    // move runs its whole 6 cm and reports that the transition was not seen.
    let path = variant("program_b_fig7.json", "wrong", |v| {
        v["steps"][7]["situation"] = "E/G & E/N & V_E/F4".into();
    });
    let r = exec_json(&path, &[]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(r["success"], false);
    assert_eq!(r["failure"]["step"], 7);
    assert_eq!(r["failure"]["cause"], "transition_not_observed");
    let s = steps(&r);
    assert_eq!(s.len(), 8, "the run stops at the failing step");
    assert_eq!(s[7]["status"], "transition not observed");
    assert!((s[7]["distance_m"].as_f64().expect("distance") - 0.06).abs() < 1e-9, "{}", s[7]);
    // It went on through the situation the original program expected.
    assert!(s[7]["went_past"].as_array().expect("list").contains(&"E/G & E/N & V_E/E34^S".into()));
    // The text output names the cause too.
    let path = variant("program_b_fig7.json", "wrong_text", |v| {
        v["steps"][7]["situation"] = "E/G & E/N & V_E/F4".into();
    });
    let out = dlonet(&["exec", &scene(), &path.display().to_string()]);
    let _ = std::fs::remove_file(&path);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("failure at step 7: transition not observed"), "{text}");
}

#[test]
fn a_guarded_move_goes_on_through_a_situation_it_does_not_expect() {
    // Sub-task B with the ramp and the plateau in one move: +x, 10 degrees up,
    // expecting the transient E23. On the way the end comes to rest on F2
    // (a stable situation this move does not expect); the move goes on,
    // over E23 onto F3, which the next nop checks.
    let path = variant("program_b_fig7.json", "merged", |v| {
        let steps = v["steps"].as_array_mut().expect("steps");
        steps[3]["situation"] = "E/G & E/N & V_E/E23^T".into();
        steps[3]["transition"] = "transient".into();
        steps[3]["slope"] = serde_json::json!({ "degrees": 10.0 });
        steps[3]["max_distance_m"] = 0.2.into();
        steps.drain(4..6);
    });
    let r = exec_json(&path, &[]);
    let _ = std::fs::remove_file(&path);
    let s = steps(&r);
    assert_eq!(s[3]["status"], "ok", "{}", s[3]);
    assert_eq!(s[3]["went_past"], serde_json::json!(["E/G & E/N & V_E/F2"]));
    assert_eq!(s[3]["passed"], serde_json::json!(["V_E/E12^T", "V_E/E23^T"]));
    assert_eq!(s[4]["observed_situation"], "E/G & E/N & V_E/F3");
    assert_eq!(r["success"], true, "{r:#}");
}

#[test]
fn a_nop_checks_its_situation_unless_told_not_to() {
    // Fig. 7 writes the situation after the snap as V_S/F1 ∧ E/F1 ∧ ...;
    // this simulator's cable touches the bore's lintel edge instead. A nop
    // expecting the paper's situation stops the run ...
    let path = variant("program_a_fig7.json", "nop", |v| {
        v["steps"][6]["situation"] = "V_S/F1 ∧ E/F1 ∧ E/N ∧ E/G".into();
    });
    let r = exec_json(&path, &[]);
    assert_eq!(r["failure"]["step"], 6);
    assert_eq!(r["failure"]["cause"], "unexpected_situation");
    assert_eq!(r["success"], false);
    // ... and checks nothing with --no-verify-nops: the push still reaches the goal.
    let r = exec_json(&path, &["--no-verify-nops"]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(r["success"], true, "{r:#}");
    assert_eq!(steps(&r)[6]["status"], "ok");
}

#[test]
fn a_force_limit_trip_can_stop_the_run() {
    // The final push of A runs into the bore's corner: the force guard trips
    // before the 2 cm are done (the paper's lintel makes it a wedge).
    let r = exec_json(&fixture("program_a_fig7.json"), &[]);
    let push = &steps(&r)[7];
    assert_eq!(push["move_status"], "wrench_limit");
    assert!(push["distance_m"].as_f64().expect("distance") < 0.02);
    assert!(push["max_force_n"].as_f64().expect("force") > 5.0);
    // A robot that faults on the force limit stops there; the end is already
    // in bore A, so the task still succeeds, and the stop is reported.
    let strict = exec_json(&fixture("program_a_fig7.json"), &["--abort-on-force-limit"]);
    assert_eq!(strict["success"], true);
    assert!(strict["failure"].is_null());
    assert_eq!(strict["stopped_by"]["cause"], "wrench_limit");
    assert_eq!(strict["stopped_by"]["step"], 7);
}

#[test]
fn a_seed_and_level_give_one_run() {
    let strip = |mut v: Value| {
        v.as_object_mut().expect("object").remove("wall_seconds");
        v
    };
    let a = strip(exec_json(&fixture("program_a_fig7.json"), &["--level", "1", "--seed", "11"]));
    let b = strip(exec_json(&fixture("program_a_fig7.json"), &["--level", "1", "--seed", "11"]));
    assert_eq!(a, b);
    assert_eq!(a["level"], 1.0);
    assert_eq!(a["seed"], 11);
    let c = strip(exec_json(&fixture("program_a_fig7.json"), &["--level", "1", "--seed", "12"]));
    assert_ne!(a["perturbation"], c["perturbation"]);
}

/// A change to a program's JSON.
type Edit = Box<dyn FnOnce(&mut Value)>;

/// Runs `dlonet exec` expecting exit status 2 with every one of `needles`
/// in the message, and no panic.
fn bad(args: &[&str], needles: &[&str]) {
    let out = dlonet(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
}

#[test]
fn bad_input_exits_2_naming_file_and_field() {
    let s = scene();
    let a = fixture("program_a_fig7.json").display().to_string();
    // Missing files.
    bad(&["exec", &s, "/nonexistent/program.json"], &["/nonexistent/program.json"]);
    bad(&["exec", "/nonexistent/scene.toml", &a], &["/nonexistent/scene.toml"]);
    // Malformed JSON: the line is named.
    let broken = std::env::temp_dir().join(format!("dlonet_exec_{}_broken.json", std::process::id()));
    let text = std::fs::read_to_string(&a).expect("fixture");
    std::fs::write(&broken, text.replacen("\"steps\": [", "\"steps\": [,", 1)).expect("write");
    let b = broken.display().to_string();
    let line = text.lines().position(|l| l.contains("\"steps\": [")).expect("steps line") + 1;
    bad(&["exec", &s, &b], &[&b, &format!(":{line}:")]);
    let _ = std::fs::remove_file(&broken);
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("format", Box::new(|v| v["format"] = 2.into()), "format"),
        ("scene", Box::new(|v| v["scene"] = "u_channel".into()), "scene"),
        ("task", Box::new(|v| v["task"] = "C".into()), "task"),
        (
            "direction",
            Box::new(|v| v["steps"][1]["direction"] = serde_json::json!([0.0, 0.0, -2.0])),
            "steps[1].direction",
        ),
        ("grip", Box::new(|v| v["grip"]["distance"] = 0.5.into()), "grip.distance"),
        (
            "quaternion",
            Box::new(|v| v["start"]["quaternion"] = serde_json::json!([1.0, 1.0, 0.0, 0.0])),
            "start.quaternion",
        ),
        (
            "missing",
            Box::new(|v| {
                v.as_object_mut().expect("object").remove("steps");
            }),
            "steps",
        ),
    ];
    for (tag, edit, field) in cases {
        let path = variant("program_a_fig7.json", tag, edit);
        let p = path.display().to_string();
        bad(&["exec", &s, &p], &[&p, field]);
        let _ = std::fs::remove_file(&path);
    }
    // A program for another task than asked, and a bad level.
    bad(&["exec", &s, &a, "--task", "B"], &[&a, "task"]);
    bad(&["exec", &s, &a, "--level", "-1"], &["--level", "-1"]);
    bad(&["exec", &s, &a, "--level", "NaN"], &["--level"]);
}

/// The programs `dlonet teach` made from the shipped demonstrations reach
/// their goals in the nominal world (the whole path of the paper's system:
/// demonstration, program, open-loop execution).
#[test]
fn the_taught_programs_reach_their_goals_in_the_nominal_world() {
    let dir = root().join("scenes/paper_block");
    let a = exec_json(&dir.join("program_a.json"), &["--level", "0"]);
    assert_eq!(a["success"], true, "{a:#}");
    assert!(in_bore_a(position(&a["end_position_m"])), "V_S at {}", a["end_position_m"]);
    let b = exec_json(&dir.join("program_b.json"), &["--level", "0"]);
    assert_eq!(b["success"], true, "{b:#}");
    assert!(in_bore_b(position(&b["end_position_m"])), "V_E at {}", b["end_position_m"]);
}

#[test]
fn a_nop_checks_what_the_program_relies_on_and_strictly_on_request() {
    // After the snap the body may or may not rest across the bore's side
    // edge E4_12 (incidental: the demonstration touched it, a replay along
    // a slightly other path need not). A target for the nop at step 6 that
    // differs from what the run finds there only by that contact: the end's
    // state and what the push in (+y, down 17°) presses on agree, so the
    // default check passes ...
    let found = exec_json(&fixture("program_a_fig7.json"), &["--no-verify-nops"]);
    let found = steps(&found)[6]["observed_situation"].as_str().expect("situation").to_string();
    let incidental = "E/E4_12^PS & E/N & ";
    let other = if found.contains(incidental) {
        found.replace(incidental, "")
    } else {
        found.replacen(" & E/G", &format!(" & {}E/G", incidental), 1)
    };
    assert_ne!(other, found);
    let path = variant("program_a_fig7.json", "relied", |v| {
        v["steps"][6]["situation"] = other.replace('&', "∧").into();
    });
    let r = exec_json(&path, &[]);
    assert_eq!(steps(&r)[6]["status"], "ok", "{}", steps(&r)[6]);
    assert_eq!(r["success"], true);
    // ... the strict one does not.
    let strict = exec_json(&path, &["--strict-nops"]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(strict["failure"]["step"], 6, "{found} against {other}: {strict:#}");
    assert_eq!(strict["failure"]["cause"], "unexpected_situation");
    // The end elsewhere fails either way: V_S on the wall instead of the floor.
    let path = variant("program_a_fig7.json", "relied_end", |v| {
        v["steps"][6]["situation"] = "V_S/F4 ∧ E/N ∧ E/E4_12^PS ∧ E/N ∧ E/G".into();
    });
    let r = exec_json(&path, &[]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(r["failure"]["cause"], "unexpected_situation", "{r:#}");
    assert!(r["failure"]["message"].as_str().expect("message").contains("relied on: V_S/F4"), "{r:#}");
    bad(
        &[
            "exec",
            &scene(),
            &fixture("program_a_fig7.json").display().to_string(),
            "--strict-nops",
            "--no-verify-nops",
        ],
        &["--strict-nops"],
    );
}

#[test]
fn a_program_naming_a_feature_the_scene_lacks_is_refused_when_loaded() {
    let path = variant("program_a_fig7.json", "e99", |v| {
        v["steps"][3]["situation"] = "V_S/E99^S ∧ E/N ∧ E/G".into();
    });
    let p = path.display().to_string();
    bad(&["exec", &scene(), &p], &[&p, "steps[3].situation", "no edge E99"]);
    let _ = std::fs::remove_file(&path);
    let path = variant("program_b_fig7.json", "f77", |v| {
        v["steps"][4]["passed"] = serde_json::json!(["V_E/F77"]);
    });
    let p = path.display().to_string();
    bad(&["exec", &scene(), &p], &[&p, "steps[4].passed", "no face F77"]);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn an_absurd_level_is_refused_by_name_and_a_missing_scene_says_why_once() {
    let a = fixture("program_a_fig7.json").display().to_string();
    // paper_block's largest angular uncertainty is the 3° grip angle: at
    // level 10 three standard deviations are a quarter turn.
    bad(&["exec", &scene(), &a, "--level", "1e9"], &["--level", "at most 10", "quarter turn"]);
    let out = dlonet(&["exec", "/nonexistent/scene.toml", &a]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
}

#[test]
fn the_table_writes_both_situations_in_the_papers_notation_and_the_work() {
    let out = dlonet(&["exec", &scene(), &fixture("program_a_fig7.json").display().to_string()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> =
        text.lines().filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit())).collect();
    assert_eq!(rows.len(), 9, "{text}");
    for r in &rows {
        assert!(!r.contains(" & "), "ASCII notation in the table: {r}");
    }
    assert!(rows[1].matches("V_S/F1 ∧ E/N ∧ E/G").count() == 2, "expected and observed alike: {}", rows[1]);
    assert!(text.contains("simulation: ") && text.contains("Newton iterations"), "{text}");
}

#[test]
fn exec_reports_the_simulators_work_per_step_and_for_the_run() {
    let r = exec_json(&fixture("program_b_fig7.json"), &[]);
    let n = |v: &Value| v.as_u64().expect("count");
    for key in ["increments", "newton_iterations", "snaps"] {
        let sum: u64 = steps(&r).iter().map(|s| n(&s[key])).sum();
        assert_eq!(n(&r[key]), sum, "{key}: the run's is the steps' sum");
    }
    // A move makes increments (1 mm each), and a nop none.
    let s = steps(&r);
    assert!(
        n(&s[1]["increments"]) >= 10 && n(&s[1]["newton_iterations"]) >= n(&s[1]["increments"]),
        "{}",
        s[1]
    );
    assert_eq!(n(&s[0]["increments"]), 0);
}

#[test]
fn what_a_nop_relies_on_is_the_end_and_the_body_contacts_the_next_move_presses_on() {
    use dlonet::contact::{ContactSituation, ContactState};
    use dlonet::dlo::CableEnd;
    use dlonet::exec::relied_on;
    use nalgebra::Vector3;
    let scene = dlonet::scene::Scene::load(Path::new(&scene())).expect("scene");
    let part = |t: &str| t.parse::<ContactSituation>().expect("situation").states().to_vec();
    let names = |v: Vec<ContactState>| v.iter().map(ToString::to_string).collect::<Vec<_>>();
    let relies = |t: &str, end, d: Option<Vector3<f64>>| names(relied_on(&scene, &part(t), end, d.as_ref()));
    let push = Vector3::new(0.0, 1.0, -0.6).normalize();
    // The body on the floor F1 (normal +z): pressed by the push in (down 31°).
    assert_eq!(relies("V_S/F1 ∧ E/F1 ∧ E/N ∧ E/G", CableEnd::Start, Some(push)), ["V_S/F1", "E/F1"]);
    // Across the convex edge E4_12 (F4 facing -y, F12 facing +x): the push
    // goes into F4 but along F12, not into the edge.
    assert_eq!(relies("V_S/F1 ∧ E/N ∧ E/E4_12^PS ∧ E/N ∧ E/G", CableEnd::Start, Some(push)), ["V_S/F1"]);
    // Along the concave corner E34 (F3 up, F4 facing -y): down presses into
    // it, along it (+x, the push into bore B) does not.
    let corner = "E/G ∧ E/N ∧ E/E34^LS ∧ V_E/E34^S";
    assert_eq!(relies(corner, CableEnd::End, Some(-Vector3::z())), ["V_E/E34^S", "E/E34^LS"]);
    assert_eq!(relies(corner, CableEnd::End, Some(Vector3::x())), ["V_E/E34^S"]);
    // No move after the nop: the end alone.
    assert_eq!(relies(corner, CableEnd::End, None), ["V_E/E34^S"]);
}
