//! Programming by demonstration on paper_block: `teach` on the shipped
//! demonstrations against the paper's Fig. 7 (the expected rows are typed
//! in from the paper's table, not taken from the program), the accidental
//! touch of demo B filtered out, the transfer length against the cantilever
//! formula worked by hand, the replay against `dlonet exec --level 0`, and
//! the command line (table, JSON with the simulator's work, listing, bad
//! input). tests/pbd_stages.rs has each stage on its own,
//! tests/pbd_family.rs the family of demonstrations, tests/pbd_hard.rs the
//! hard ones.

use std::path::PathBuf;
use std::process::Command as Process;
use std::sync::OnceLock;

mod fig7;

use dlonet::contact::{ContactSituation, EnvPrimitive, TransitionClass};
use dlonet::exec::{run_program, ExecOptions, SceneSource};
use dlonet::pbd::runs::MistakeKind;
use dlonet::pbd::teach::{press_depth, world_for, TransferLimit};
use dlonet::pbd::trace::trace;
use dlonet::pbd::{teach, Command, Demonstration, Program, Taught, TeachSettings};
use dlonet::scene::Scene;
use dlonet::skills::Slope;
use nalgebra::Vector3;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene_path() -> PathBuf {
    root().join("scenes/paper_block/scene.toml")
}

fn taught(task: &str, demo: &str) -> Taught {
    let scene = Scene::load(&scene_path()).expect("scene");
    let t = scene.task(task).expect("task").clone();
    let settings = TeachSettings::new(scene.cable(), t.grip.distance);
    let demo = Demonstration::load(&root().join("scenes/paper_block").join(demo)).expect("demo");
    let mut world = world_for(scene, &t, &demo.samples[0].pose).expect("world");
    teach(&mut world, &t, &demo, &settings).expect("teach")
}

fn taught_a() -> &'static Taught {
    static A: OnceLock<Taught> = OnceLock::new();
    A.get_or_init(|| taught("A", "demo_a.csv"))
}

fn taught_b() -> &'static Taught {
    static B: OnceLock<Taught> = OnceLock::new();
    B.get_or_init(|| taught("B", "demo_b.csv"))
}

use fig7::{assert_rows, fig7_b_taught, FIG7_A};
use Command::Move;
use TransitionClass::{Establishing, Transfer};

fn words(p: &Program, i: usize) -> &str {
    &p.steps[i].direction_words
}

fn part(text: &str) -> ContactSituation {
    text.parse().unwrap_or_else(|e| panic!("{text}: {e}"))
}

#[test]
fn demo_a_gives_the_rows_of_fig7_first_sub_task() {
    let t = taught_a();
    let p = &t.program;
    assert_rows(p, FIG7_A);
    // Fig. 7's directions.
    for (i, w) in
        [(1, "negative Z"), (2, "negative Z"), (3, "positive Y"), (4, "positive Y"), (5, "negative X")]
    {
        assert!(words(p, i).starts_with(w), "row {i}: {}", words(p, i));
    }
    // The target situations Fig. 7 writes, where this simulator reaches them.
    assert_eq!(part(&p.steps[1].situation), part("V_S/F1 ∧ E/N ∧ E/G"));
    assert_eq!(part(&p.steps[3].situation), part("V_S/E14^S ∧ E/N ∧ E/G"));
    assert_eq!(part(&p.steps[5].situation), part("V_S/V148^I ∧ E/N ∧ E/G"));
    assert_eq!(p.steps[5].passed, ["V_S/V148^I"]);
    // Departure: after the snap Fig. 7 has V_S/F1 ∧ E/F1 (the body on the
    // bore's floor); here the body rests across the bore's mouth edge E4_12
    // instead (tests/paper_example.rs sees the same). V_S is on F1 all the same.
    let after = part(&p.steps[6].situation);
    assert_eq!(after.states()[0].to_string(), "V_S/F1");
    assert!(after.states().iter().any(|s| matches!(s.env(), EnvPrimitive::Edge(n) if n == "E4_12")));
    // The push into bore A: the demonstrator's 1 cm (down 31° under the lintel).
    let push = &p.steps[7];
    assert!((push.fixed_distance_m.expect("fixed") - 0.01).abs() <= 1e-3, "{:?}", push.fixed_distance_m);
    assert!(push.direction[1] > 0.8 && push.direction[2] < -0.4, "{:?}", push.direction);
    assert!(t.replay_problems().is_empty(), "{:?}", t.replay_problems());
    assert!(t.goal_reached(), "goal A after the nominal replay");
    assert!(t.demonstration_reaches_goal());
}

#[test]
fn demo_b_gives_the_rows_of_fig7_second_sub_task_with_its_departures() {
    let t = taught_b();
    let p = &t.program;
    assert_rows(p, &fig7_b_taught());
    for (i, w) in [
        (1, "negative Z"),
        (2, "negative Z"),
        (3, "positive X"),
        (7, "positive Y"),
        (8, "positive Y"),
        (9, "positive Y / negative Z, with 4"),
        (11, "negative Z"),
        (12, "positive X"),
    ] {
        assert!(words(p, i).starts_with(w), "row {i}: {}", words(p, i));
    }
    assert_eq!(part(&p.steps[1].situation), part("E/G ∧ E/N ∧ V_E/F1"));
    assert_eq!(part(&p.steps[3].situation), part("E/G ∧ E/N ∧ V_E/E12^T"));
    assert_eq!(part(&p.steps[4].situation), part("E/G ∧ E/N ∧ V_E/F2"));
    assert_eq!(part(&p.steps[5].situation), part("E/G ∧ E/N ∧ V_E/E23^T"));
    assert_eq!(part(&p.steps[6].situation), part("E/G ∧ E/N ∧ V_E/F3"));
    assert_eq!(part(&p.steps[7].situation), part("E/G ∧ E/N ∧ V_E/E34^S"));
    assert_eq!(part(&p.steps[9].situation), part("E/G ∧ E/N ∧ E/F4 ∧ V_E/E34^S"));
    assert_eq!(part(&p.steps[11].situation), part("E/G ∧ E/N ∧ E/E34^LS ∧ V_E/E34^S"));
    // The slide along F1 is inside the move toward the ramp: no transition
    // is expected over its 2 cm.
    assert!(p.steps[3].min_distance_m >= 0.02, "{}", p.steps[3].min_distance_m);
    // Up the ramp the move follows F2's 15° slope.
    assert_eq!(p.steps[5].slope, Slope::FollowFace);
    let rise = p.steps[5].direction[2].asin().to_degrees();
    assert!((rise - 15.0).abs() < 2.0, "rise {rise}°");
    // The move onto the wall stays in the y-z plane, 45° down, as demonstrated.
    let d = p.steps[9].direction;
    assert!(d[0] == 0.0 && (d[1] + d[2]).abs() < 0.05, "{d:?}");
    // Orientation unchanged throughout, as in Fig. 7.
    assert!(p.steps.iter().all(|s| s.orientation.is_none()));
    assert!(t.goal_reached(), "goal B after the nominal replay: {:?}", t.replay_problems());
    assert!(t.replay.failure.is_none(), "{:?}", t.replay.failure);
}

#[test]
fn the_accidental_touch_in_demo_b_is_filtered_out() {
    // Independently of the program: the simulated demonstration does touch
    // F1 twice with free space between (the dip, then the real contact).
    let scene = Scene::load(&scene_path()).expect("scene");
    let task = scene.task("B").expect("task").clone();
    let demo = Demonstration::load(&root().join("scenes/paper_block/demo_b.csv")).expect("demo");
    let mut world = world_for(scene, &task, &demo.samples[0].pose).expect("world");
    let trace = trace(&mut world.world, &demo, &task.goal).expect("simulates");
    let on_f1 = |p: &ContactSituation| p.states().last().is_some_and(|s| s.to_string() == "V_E/F1");
    let mut touches = 0;
    let mut was = false;
    for r in trace.records.iter().take_while(|r| r.t < 8.0) {
        let now = on_f1(&r.part);
        touches += usize::from(now && !was);
        was = now;
    }
    assert_eq!(touches, 2, "the raw trace should hold the dip and the contact");
    // The program keeps one establishing contact with F1, and the filter
    // reports the dropped touch.
    let t = taught_b();
    let onto_f1 = t
        .program
        .steps
        .iter()
        .filter(|s| s.transition == Some(Establishing) && part(&s.situation) == part("E/G ∧ E/N ∧ V_E/F1"))
        .count();
    assert_eq!(onto_f1, 1);
    let touch = t.mistakes().iter().find(|m| m.situation == "E/G ∧ E/N ∧ V_E/F1").expect("the touch dropped");
    assert_eq!(touch.kind, MistakeKind::Touch, "{touch:?}");
    // Told by its duration and its force: under a second, and lighter than
    // the stretch carries unpressed.
    let settings = TeachSettings::new(Scene::load(&scene_path()).expect("scene").cable(), 0.12);
    assert!(
        touch.duration_s < settings.runs.touch_s && touch.force_n < settings.runs.touch_force,
        "{touch:?}"
    );
    // No release of F1 anywhere in the program.
    assert!(t.program.steps.iter().all(|s| s.transition != Some(TransitionClass::Releasing)));
}

#[test]
fn transfers_after_contacts_follow_the_cantilever_formula() {
    // N = 3 EI d / l^3 with N = 0.5 N, EI = 0.004 N m^2, l = 0.06 m:
    // d = 0.5 * 0.06^3 / (3 * 0.004) = 0.000108 / 0.012 = 9 mm (task A). For
    // task B's l = 0.12 m, d = 72 mm, beyond the 10 mm cap (Fig. 7's 1 cm).
    assert!((press_depth(0.5, 0.004, 0.06) - 0.009).abs() < 1e-12);
    assert!((press_depth(0.5, 0.004, 0.12) - 0.072).abs() < 1e-12);
    for (t, contacts, formula) in [(taught_a(), 2, 0.009), (taught_b(), 3, 0.010)] {
        let p = &t.program;
        let established: Vec<usize> =
            (0..p.steps.len()).filter(|&i| p.steps[i].transition == Some(Establishing)).collect();
        assert_eq!(established.len(), contacts);
        assert_eq!(t.transfers.len(), contacts);
        for &i in &established {
            let next = &p.steps[i + 1];
            assert_eq!(next.transition, Some(Transfer), "a transfer follows each established contact");
            assert_eq!(next.direction, p.steps[i].direction, "pressing on in the same direction");
            let sizing = t.transfers.iter().find(|x| x.step == i + 1).expect("sized");
            let d = next.fixed_distance_m.expect("fixed");
            match sizing.limit {
                TransferLimit::Force | TransferLimit::Length => assert!((d - formula).abs() < 1e-12, "{d}"),
                // Cut short where pressing on would change the situation.
                TransferLimit::Situation | TransferLimit::Simulation => assert!(d < formula, "{d}"),
                TransferLimit::Unreached => panic!("step {}: the replay failed before it", i + 1),
            }
            // The simulated contact at the end holds against the press.
            assert!(sizing.force > 0.1, "step {}: {} N", i + 1, sizing.force);
        }
    }
}

#[test]
fn expected_wrenches_come_with_every_step() {
    for t in [taught_a(), taught_b()] {
        let p = &t.program;
        for (i, s) in p.steps.iter().enumerate() {
            let (b, a) = (s.wrench_before.expect("before"), s.wrench_after.expect("after"));
            assert!(b.force.iter().chain(a.force.iter()).all(|v| v.is_finite()));
            if i > 0 {
                assert_eq!(Some(b), p.steps[i - 1].wrench_after, "step {i}: before = the last step's after");
            }
        }
        // Statics: the press takes the contact force at the end off the
        // gripper (gravity is unchanged), so the gripper's force changes by
        // about the simulated contact force of the sizing.
        let first_press = p.steps.iter().position(|s| s.fixed_distance_m.is_some()).expect("transfer");
        let sizing = t.transfers.iter().find(|x| x.step == first_press).expect("sized");
        let free = p.steps[first_press - 1].wrench_before.expect("before").force;
        let pressed = p.steps[first_press].wrench_after.expect("after").force;
        let change = (pressed - free).norm();
        assert!(
            change > 0.5 * sizing.force && change < 2.0 * sizing.force,
            "{change} N vs {} N",
            sizing.force
        );
    }
}

#[test]
fn guarded_moves_leave_the_documented_margins() {
    for t in [taught_a(), taught_b()] {
        for s in t.program.steps.iter().filter(|s| s.command == Move) {
            assert!(s.min_distance_m <= s.max_distance_m);
            match s.fixed_distance_m {
                Some(f) => assert_eq!((s.min_distance_m, s.max_distance_m), (f, f)),
                // min = D - (10 mm + D/4) (at least 0), max = D + 15 mm + D/2:
                // at least 25 mm apart, or max at least 15 mm when min is 0.
                None if s.min_distance_m > 0.0 => {
                    assert!(s.max_distance_m - s.min_distance_m >= 0.025 - 1e-9, "{s:?}")
                }
                None => assert!(s.max_distance_m >= 0.015 - 1e-9, "{s:?}"),
            }
            assert!((Vector3::from(s.direction).norm() - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn the_shipped_programs_load_and_have_fig7_rows() {
    let a = Program::load(&root().join("scenes/paper_block/program_a.json")).expect("program_a");
    assert_rows(&a, FIG7_A);
    let b = Program::load(&root().join("scenes/paper_block/program_b.json")).expect("program_b");
    assert_rows(&b, &fig7_b_taught());
    assert_eq!((a.task.as_str(), b.task.as_str()), ("A", "B"));
}

#[test]
fn the_replay_is_exec_in_the_nominal_world() {
    // Stage 6 runs the program as `dlonet exec --level 0` does: the same
    // steps, situations, statuses and simulator work, and the same goal.
    let source = SceneSource::load(&scene_path()).expect("scene");
    for t in [taught_a(), taught_b()] {
        let r = run_program(&source, &t.program, "taught", 0.0, 0, &ExecOptions::default()).expect("runs");
        assert_eq!(r.success, t.goal_reached());
        assert_eq!(r.steps.len(), t.replay.records.len());
        for (a, b) in r.steps.iter().zip(&t.replay.records) {
            assert_eq!(
                (&a.observed_situation, &a.status, a.counts),
                (&b.observed_situation, &b.status, b.counts),
                "step {}",
                a.index
            );
        }
        assert_eq!(r.counts, t.counts.replay);
    }
}

fn dlonet(args: &[&str]) -> std::process::Output {
    Process::new(env!("CARGO_BIN_EXE_dlonet")).args(args).output().expect("binary runs")
}

#[test]
fn teach_cli_writes_json_and_a_listing() {
    let dir = std::env::temp_dir().join(format!("dlonet_pbd_teach_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (json_path, listing_path) = (dir.join("a.json"), dir.join("a.txt"));
    let demo = root().join("scenes/paper_block/demo_a.csv");
    let out = dlonet(&[
        "teach",
        scene_path().to_str().unwrap(),
        demo.to_str().unwrap(),
        "-o",
        json_path.to_str().unwrap(),
        "--listing",
        listing_path.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let steps = v["steps"].as_array().expect("steps[]");
    assert_eq!(steps.len(), FIG7_A.len());
    for s in steps {
        for key in [
            "command",
            "transition",
            "situation",
            "direction",
            "min_distance_m",
            "max_distance_m",
            "fixed_distance_m",
        ] {
            assert!(s.get(key).is_some(), "missing {key}: {s}");
        }
    }
    assert_eq!(steps[1]["transition"], "establishing");
    assert_eq!(steps[5]["transition"], "spontaneous");
    assert_eq!(steps[8]["command"], "open");
    assert_eq!(v["teach"]["goal_reached"], true);
    // The simulator's work (issue 10's report): for the whole run, per stage
    // and per step of the replay; the run's total is the stages' sum.
    let teach = &v["teach"];
    let n = |x: &serde_json::Value| x.as_u64().expect("count");
    for key in ["increments", "newton_iterations", "snaps"] {
        let stages: u64 = ["trace", "sizing", "replay"].iter().map(|s| n(&teach["stages"][s][key])).sum();
        assert_eq!(n(&teach[key]), stages, "{key}");
        let per_step: u64 = teach["steps"].as_array().expect("steps").iter().map(|s| n(&s[key])).sum();
        assert_eq!(per_step, n(&teach["stages"]["replay"][key]), "{key}");
    }
    assert!(n(&teach["increments"]) > 0 && n(&teach["newton_iterations"]) >= n(&teach["increments"]));
    let written = Program::load(&json_path).expect("-o writes a loadable program");
    assert_eq!(written.steps.len(), FIG7_A.len());
    let listing = std::fs::read_to_string(&listing_path).expect("listing");
    let commands: Vec<&str> = listing.lines().filter(|l| !l.starts_with(';')).collect();
    assert_eq!(commands.len(), FIG7_A.len(), "one command a line:\n{listing}");
    assert_eq!(commands.iter().filter(|l| l.starts_with("MOVE_GUARDED")).count(), 3);
    assert_eq!(commands.iter().filter(|l| l.starts_with("MOVE_FIXED")).count(), 3);
    assert!(commands[8].starts_with("OPEN"));
    // Without --json: the table with Fig. 7's columns; the task is found
    // from the demonstration's first pose.
    let out = dlonet(&["teach", scene_path().to_str().unwrap(), demo.to_str().unwrap()]);
    assert!(out.status.success());
    let table = String::from_utf8_lossy(&out.stdout);
    for col in ["robot command", "motion parameter", "contact situation", "transition/skill"] {
        assert!(table.contains(col), "{table}");
    }
    assert!(table.contains("task A"));
    assert!(table.contains("simulation: ") && table.contains("Newton iterations"), "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn teach_cli_bad_input_exits_2() {
    let demo = root().join("scenes/paper_block/demo_a.csv");
    let scene = scene_path();
    let cases: [(Vec<&str>, &str); 3] = [
        (vec!["teach", scene.to_str().unwrap(), demo.to_str().unwrap(), "--task", "Z"], "no task `Z`"),
        (vec!["teach", "no_such_scene.toml", demo.to_str().unwrap()], "no_such_scene.toml"),
        (vec!["teach", scene.to_str().unwrap(), "no_such_demo.csv"], "no_such_demo.csv"),
    ];
    for (args, needle) in cases {
        let out = dlonet(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle) && !err.contains("panicked"), "{args:?}: {err}");
    }
    // A demonstration whose gripper runs into the floor.
    let dir = std::env::temp_dir().join(format!("dlonet_pbd_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("into_floor.csv");
    let mut text = String::from("t,x,y,z,qw,qx,qy,qz\n");
    for i in 0..60 {
        text += &format!("{},-0.05,-0.05,{},1,0,0,0\n", i as f64 * 0.02, 0.05 - i as f64 * 0.001);
    }
    std::fs::write(&path, text).expect("write");
    let out = dlonet(&["teach", scene_path().to_str().unwrap(), path.to_str().unwrap(), "--task", "A"]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("into_floor.csv:") && err.contains("gripper"), "{err}");
}
