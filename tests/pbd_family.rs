//! The family of demonstrations (`pbd::family`, issue 11): a member is a
//! function of its seed, the styles span the issue's ranges, the shipped
//! demonstrations are members drawn the shipped way, and `teach` on
//! members it was not tuned on gives Fig. 7's rows with their accidental
//! touches dropped.
//!
//! Seeds: segmentation and program generation were tuned on members 1-30
//! of both sub-tasks, then measured on 1001-1020; one of those (B 1017, a
//! body contact lost for a second while the hand rested, taught as a
//! release) changed the flicker rule, so 1001-1020 count as tuned too, as
//! does A 2002 (the end meeting a corner inside bore A). Seeds 3001-3020
//! were never looked at before the measurement that uses them.
//! `held_out_family_measurement` (slow, `--ignored`) teaches members
//! 3001-3020 of A and of B through the command line, one process each
//! with a time limit, runs each program with `dlonet exec --level 0`, and
//! checks issue 11's "Done when": Fig. 7's rows for at least 95 %, no
//! simulation failure, every program at its goal in the nominal world.

use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};
use std::time::{Duration, Instant};

use dlonet::pbd::family::{demo_with_style, family_demo, DemoStyle, FamilyDemo};
use dlonet::pbd::runs::MistakeKind;
use dlonet::pbd::teach::world_for;
use dlonet::pbd::trace::TraceError;
use dlonet::pbd::{teach, Demonstration, Program, TeachError, TeachSettings};
use dlonet::scene::Scene;

mod fig7;

use fig7::{fig7_b_taught, rows_differ, FIG7_A};

/// Seeds never used while tuning, for the measurement.
const HELD_OUT: std::ops::RangeInclusive<u64> = 3001..=3020;
/// Seeds for the tests that run every time (2002 was looked into once).
const CHECKED: std::ops::RangeFrom<u64> = 2001..;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scene_path() -> PathBuf {
    root().join("scenes/paper_block/scene.toml")
}

fn scene() -> Scene {
    Scene::load(&scene_path()).expect("scene")
}

fn expected(task: &str) -> Vec<(dlonet::pbd::Command, Option<dlonet::contact::TransitionClass>)> {
    if task == "A" {
        FIG7_A.to_vec()
    } else {
        fig7_b_taught()
    }
}

#[test]
fn a_member_is_a_function_of_its_seed() {
    let a = family_demo(scene(), "A", 2001).expect("member");
    let b = family_demo(scene(), "A", 2001).expect("member");
    assert_eq!(a.demo.to_csv(), b.demo.to_csv());
    assert_eq!(a.style, b.style);
    let c = family_demo(scene(), "A", 2002).expect("member");
    assert_ne!(a.demo.to_csv(), c.demo.to_csv());
    // What is written reads back as a demonstration, lines and all.
    let back = Demonstration::parse(&a.demo.to_csv(), "a.csv").expect("reads back");
    assert_eq!(back.samples.len(), a.demo.samples.len());
    assert_eq!(back.samples[7].line, a.demo.samples[7].line);
}

#[test]
fn the_styles_span_the_issues_ranges() {
    // Issue 11: 0.5-2 times the shipped speed, noise 0.1-0.5 mm and
    // 0.1-0.5 degrees with drift, 20-100 Hz, accidental touches in A and B.
    let styles: Vec<(&str, DemoStyle)> =
        ["A", "B"].iter().flat_map(|t| (1..=400).map(move |s| (*t, DemoStyle::draw(t, s)))).collect();
    let span = |f: &dyn Fn(&DemoStyle) -> f64| {
        styles
            .iter()
            .map(|(_, s)| f(s))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let within = |(lo, hi): (f64, f64), a: f64, b: f64, name: &str| {
        assert!(lo >= a && hi <= b, "{name} in [{lo}, {hi}], expected within [{a}, {b}]");
        // ... and covering it: 400 draws reach within 10 % of either end.
        assert!(lo < a + 0.1 * (b - a) && hi > b - 0.1 * (b - a), "{name} in [{lo}, {hi}] covers too little");
    };
    within(span(&|s| s.speed_factor), 0.5, 2.0, "speed factor");
    within(span(&|s| s.rate_hz), 20.0, 100.0, "rate");
    within(span(&|s| s.tremor * 1e3), 0.1, 0.5, "tremor (mm)");
    within(span(&|s| s.drift * 1e3), 0.1, 0.5, "drift (mm)");
    within(span(&|s| s.wobble.to_degrees()), 0.1, 0.5, "wobble (degrees)");
    within(span(&|s| s.drift_angle.to_degrees()), 0.1, 0.5, "angular drift (degrees)");
    for task in ["A", "B"] {
        let touches: Vec<_> = styles.iter().filter(|(t, s)| *t == task && s.touch.is_some()).collect();
        // Half of the members, within four standard deviations (10).
        assert!((touches.len() as f64 - 200.0).abs() < 40.0, "{task}: {} touches", touches.len());
        let sideways = touches.iter().filter(|(_, s)| s.touch.is_some_and(|t| t.toward[2] == 0.0)).count();
        if task == "A" {
            assert!(sideways > 60 && sideways < touches.len() - 60, "A: {sideways} bumps on the wall");
        } else {
            assert_eq!(sideways, 0, "B has no wall beside the end to bump");
        }
    }
}

#[test]
fn a_member_is_sampled_and_paused_as_its_style_says() {
    let m = family_demo(scene(), "B", 2001).expect("member");
    let s = &m.demo.samples;
    let dt = 1.0 / m.style.rate_hz;
    assert!(s.windows(2).all(|w| ((w[1].t - w[0].t) - dt).abs() < 1e-9), "rate {}", m.style.rate_hz);
    // Every recorded pause stands still but for the hand's noise: a
    // millimetre-scale wobble, where the hand moves at 7.5 mm/s or more.
    assert!(!m.pauses.is_empty());
    for &(a, b) in &m.pauses {
        let held: Vec<_> = s.iter().filter(|x| x.t >= a && x.t <= b).collect();
        let p0 = held[0].pose.translation.vector;
        let spread = held.iter().map(|x| (x.pose.translation.vector - p0).norm()).fold(0.0, f64::max);
        assert!(spread < 4e-3, "pause {a:.2}-{b:.2} s moves {spread} m");
    }
}

#[test]
fn the_shipped_demonstrations_are_members_drawn_the_shipped_way() {
    // Byte for byte, with this simulator: the nominal guarded moves the
    // waypoints come from stop where they did when the files were written.
    // A simulator that stops them elsewhere changes the members; regenerate
    // the files with examples/make_demo.rs --shipped (its docs say how).
    for (task, seed, file) in [("A", 1, "demo_a.csv"), ("B", 9, "demo_b.csv")] {
        let m = demo_with_style(scene(), task, seed, &DemoStyle::shipped(task)).expect("member");
        let shipped = std::fs::read_to_string(root().join("scenes/paper_block").join(file)).expect("file");
        assert!(m.demo.to_csv() == shipped, "{file} is not member {seed} of {task} drawn the shipped way");
    }
}

/// What teaching a member gave, in the library.
enum Outcome {
    Taught(Box<dlonet::pbd::Taught>),
    SimulationFailed(String),
}

fn teach_member(task: &str, m: &FamilyDemo) -> Outcome {
    let s = scene();
    let t = s.task(task).expect("task").clone();
    let settings = TeachSettings::new(s.cable(), t.grip.distance);
    let mut pw = world_for(s, &t, &m.demo.samples[0].pose).expect("world");
    match teach(&mut pw, &t, &m.demo, &settings) {
        Ok(taught) => Outcome::Taught(Box::new(taught)),
        Err(e @ TeachError::Trace(TraceError::Solver { .. })) => Outcome::SimulationFailed(e.to_string()),
        Err(e) => panic!("{task} {}: {e}", m.demo.file),
    }
}

#[test]
fn held_out_members_with_touches_give_fig7_and_drop_the_touch() {
    // The first members from 2001 (by their style alone) with a dip onto F1
    // in A, a bump on the wall in A, and a dip in B.
    let first = |task: &str, sideways: bool| {
        CHECKED
            .clone()
            .find(|&s| DemoStyle::draw(task, s).touch.is_some_and(|t| (t.toward[2] == 0.0) == sideways))
            .expect("a member with that touch")
    };
    for (task, seed) in [("A", first("A", false)), ("A", first("A", true)), ("B", first("B", false))] {
        let m = family_demo(scene(), task, seed).expect("member");
        let (a, b) = m.touch_window.expect("the style has a touch");
        match teach_member(task, &m) {
            Outcome::SimulationFailed(e) => {
                eprintln!("{task} {seed}: not counted, the simulator failed: {e}")
            }
            Outcome::Taught(t) => {
                if let Some(d) = rows_differ(&t.program, &expected(task)) {
                    panic!("{task} {seed}: {d}");
                }
                assert!(t.goal_reached(), "{task} {seed}: {:?}", t.replay_problems());
                // The touch is among the dropped situations, inside its window.
                let line_at =
                    |time: f64| m.demo.samples.iter().find(|x| x.t >= time).map_or(usize::MAX, |x| x.line);
                let touch = t.mistakes().iter().find(|x| {
                    x.kind == MistakeKind::Touch && x.lines.0 >= line_at(a) && x.lines.1 <= line_at(b)
                });
                assert!(
                    touch.is_some(),
                    "{task} {seed}: no touch dropped in {a:.2}-{b:.2} s: {:?}",
                    t.mistakes()
                );
            }
        }
    }
}

/// One member taught and executed through the command line.
#[derive(Debug)]
struct Measured {
    task: &'static str,
    seed: u64,
    /// The rows against Fig. 7 (None: teaching did not give a program).
    rows: Option<Result<(), String>>,
    /// Why teaching gave no program, if it did not.
    failure: Option<String>,
    simulation_failed: bool,
    /// `dlonet exec --level 0` reached the goal.
    nominal_success: Option<bool>,
    wall_s: f64,
}

/// Runs `args` with a time limit; None when it ran out.
fn run_limited(args: &[&str], limit: Duration) -> Option<std::process::Output> {
    let mut child = Process::new(env!("CARGO_BIN_EXE_dlonet"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dlonet runs");
    let clock = Instant::now();
    while child.try_wait().expect("waits").is_none() {
        if clock.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Some(child.wait_with_output().expect("output"))
}

fn measure(task: &'static str, seed: u64, dir: &Path, limit: Duration) -> Measured {
    let clock = Instant::now();
    let mut out = Measured {
        task,
        seed,
        rows: None,
        failure: None,
        simulation_failed: false,
        nominal_success: None,
        wall_s: 0.0,
    };
    let member = match family_demo(scene(), task, seed) {
        Ok(m) => m,
        Err(e) => {
            out.failure = Some(format!("the family's script: {e}"));
            out.simulation_failed = e.to_string().contains("SimulationFailed");
            return out;
        }
    };
    let csv = dir.join(format!("{task}{seed}.csv"));
    let program = dir.join(format!("{task}{seed}.json"));
    std::fs::write(&csv, member.demo.to_csv()).expect("write");
    let (s, c, p) = (scene_path(), csv.display().to_string(), program.display().to_string());
    let args = ["teach", s.to_str().expect("path"), &c, "--task", task, "-o", &p, "--json"];
    match run_limited(&args, limit) {
        None => {
            out.failure = Some(format!("teach ran out of its {} s", limit.as_secs()));
            out.simulation_failed = true;
        }
        Some(o) if !o.status.success() => {
            let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
            assert!(!err.contains("panicked"), "{task} {seed}: {err}");
            out.simulation_failed = err.contains("simulation failed");
            out.failure = Some(err);
        }
        Some(_) => {
            let taught = Program::load(&program).expect("teach -o writes a program");
            out.rows = Some(rows_differ(&taught, &expected(task)).map_or(Ok(()), Err));
            let args = ["exec", s.to_str().expect("path"), &p, "--level", "0", "--json"];
            match run_limited(&args, limit) {
                Some(o) if o.status.success() => {
                    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
                    out.nominal_success = v["success"].as_bool();
                    if v["failure"]["cause"] == "simulation_failed" {
                        out.simulation_failed = true;
                    }
                }
                Some(o) => out.failure = Some(String::from_utf8_lossy(&o.stderr).trim().to_string()),
                None => {
                    out.failure = Some(format!("exec ran out of its {} s", limit.as_secs()));
                    out.simulation_failed = true;
                }
            }
        }
    }
    out.wall_s = clock.elapsed().as_secs_f64();
    out
}

/// Issue 11's measurement on the held-out members (slow: one `teach` and
/// one `exec` per member; see README.md, "Teach").
#[test]
#[ignore]
fn held_out_family_measurement() {
    let dir = std::env::temp_dir().join(format!("dlonet_family_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let limit = Duration::from_secs(
        std::env::var("DLONET_MEMBER_LIMIT_S").ok().and_then(|v| v.parse().ok()).unwrap_or(300),
    );
    // Another held-out range, e.g. DLONET_FAMILY_SEEDS=5001-5100.
    let seeds = match std::env::var("DLONET_FAMILY_SEEDS") {
        Ok(v) => {
            let (a, b) = v.split_once('-').expect("DLONET_FAMILY_SEEDS: FIRST-LAST");
            a.trim().parse().expect("first seed")..=b.trim().parse().expect("last seed")
        }
        Err(_) => HELD_OUT,
    };
    let mut all = Vec::new();
    for task in ["A", "B"] {
        for seed in seeds.clone() {
            let m = measure(task, seed, &dir, limit);
            println!(
                "{} {:4}: rows {:<5} nominal {:<5} simulation failed {:<5} {:6.1} s {}",
                m.task,
                m.seed,
                match &m.rows {
                    Some(Ok(())) => "fig7",
                    Some(Err(_)) => "other",
                    None => "-",
                },
                m.nominal_success.map_or("-".to_string(), |b| b.to_string()),
                m.simulation_failed,
                m.wall_s,
                m.rows
                    .as_ref()
                    .and_then(|r| r.as_ref().err())
                    .or(m.failure.as_ref())
                    .map_or("", |s| s.as_str())
            );
            all.push(m);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let mut verdict = Vec::new();
    for task in ["A", "B"] {
        let of: Vec<&Measured> = all.iter().filter(|m| m.task == task).collect();
        let fig7 = of.iter().filter(|m| matches!(m.rows, Some(Ok(())))).count();
        let failed = of.iter().filter(|m| m.simulation_failed).count();
        let taught = of.iter().filter(|m| m.rows.is_some()).count();
        let at_goal = of.iter().filter(|m| m.nominal_success == Some(true)).count();
        println!(
            "{task}: {} members, Fig. 7's rows {fig7}, simulation failures {failed}, taught {taught}, \
             at the goal with exec --level 0 {at_goal}",
            of.len()
        );
        if (fig7 as f64) < 0.95 * of.len() as f64 {
            verdict.push(format!("{task}: Fig. 7's rows for {fig7} of {}, fewer than 95 %", of.len()));
        }
        if failed > 0 {
            verdict.push(format!("{task}: {failed} simulation failures"));
        }
        if at_goal < taught {
            verdict.push(format!(
                "{task}: {} taught programs miss the goal in the nominal world",
                taught - at_goal
            ));
        }
    }
    assert!(verdict.is_empty(), "issue 11 not done: {verdict:?}");
}
