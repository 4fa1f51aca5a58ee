//! Hard demonstrations (issue 11): each gives a correct program or a clear
//! error naming the file and line, exit status 2, never a panic:
//! - a contact held 10 s without motion: Fig. 7's rows;
//! - a 100 Hz jitter of 1 mm on every sample: Fig. 7's rows;
//! - a trajectory that leaves the workspace: the line where it does;
//! - a gripper that passes through the wall: the line where it enters;
//! - timestamps that repeat or go back: the line;
//! - a demonstration that never touches: its lines, nothing to teach.
//!
//! Each starts from the shipped demo_a.csv and changes what the case says.

use std::path::{Path, PathBuf};
use std::process::Command as Process;

use dlonet::pbd::teach::world_for;
use dlonet::pbd::{teach, DemoSample, Demonstration, Taught, TeachSettings};
use dlonet::scene::Scene;
use nalgebra::{Isometry3, Translation3, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

mod fig7;

use fig7::{assert_rows, FIG7_A};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scene_path() -> PathBuf {
    root().join("scenes/paper_block/scene.toml")
}

fn demo_a() -> Demonstration {
    Demonstration::load(&root().join("scenes/paper_block/demo_a.csv")).expect("demo_a")
}

fn taught(demo: &Demonstration) -> Taught {
    let scene = Scene::load(&scene_path()).expect("scene");
    let t = scene.task("A").expect("A").clone();
    let settings = TeachSettings::new(scene.cable(), t.grip.distance);
    let mut pw = world_for(scene, &t, &demo.samples[0].pose).expect("world");
    teach(&mut pw, &t, demo, &settings).unwrap_or_else(|e| panic!("{}: {e}", demo.file))
}

/// The demonstration with lines numbered as written, times from `t0`.
fn renumbered(file: &str, samples: Vec<DemoSample>) -> Demonstration {
    let samples = samples.into_iter().enumerate().map(|(i, s)| DemoSample { line: i + 2, ..s }).collect();
    Demonstration { file: file.into(), samples }
}

#[test]
fn a_contact_held_ten_seconds_without_motion_is_one_rest() {
    // Stand still 10 s in the middle of the drag along E14 (t = 3.4 s).
    let d = demo_a();
    let at = d.samples.iter().position(|s| s.t >= 3.4).expect("sample");
    let mut samples: Vec<DemoSample> = d.samples[..=at].to_vec();
    let held = d.samples[at];
    samples.extend((1..=500).map(|k| DemoSample { t: held.t + k as f64 * 0.02, ..held }));
    samples.extend(d.samples[at + 1..].iter().map(|s| DemoSample { t: s.t + 10.0, ..*s }));
    let t = taught(&renumbered("held.csv", samples));
    // Independently of the program: the hold is inside the drag along E14.
    let r = t.trace.records.iter().find(|r| r.t > held.t + 5.0).expect("record");
    assert_eq!(r.part.to_string(), "V_S/E14^S ∧ E/N ∧ E/G");
    assert_rows(&t.program, FIG7_A);
    assert!(t.goal_reached(), "{:?}", t.replay_problems());
    assert!(t.pieces.rests.iter().any(|x| t.trace.records[x.last].t - t.trace.records[x.first].t > 9.0));
}

/// Slow (about a minute: the simulator follows 600 jumps): see README.md, "Test".
#[test]
#[ignore]
fn a_hundred_hertz_jitter_of_a_millimetre_changes_nothing() {
    // demo_a resampled at 100 Hz, 1 mm (standard deviation per axis) of
    // white noise on every sample: a jittery sensor, not a hand.
    let d = demo_a();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut normal = || {
        let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let end = d.samples.last().expect("samples").t;
    let mut samples = Vec::new();
    let mut k = 0;
    for i in 0..=(end * 100.0).floor() as usize {
        let t = i as f64 * 0.01;
        while k + 2 < d.samples.len() && d.samples[k + 1].t < t {
            k += 1;
        }
        let (a, b) = (d.samples[k], d.samples[k + 1]);
        let f = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
        let p = a.pose.translation.vector.lerp(&b.pose.translation.vector, f)
            + Vector3::new(normal(), normal(), normal()) * 1e-3;
        let pose = Isometry3::from_parts(Translation3::from(p), a.pose.rotation.slerp(&b.pose.rotation, f));
        samples.push(DemoSample { t, pose, line: 0 });
    }
    let t = taught(&renumbered("jitter.csv", samples));
    assert_rows(&t.program, FIG7_A);
    assert!(t.goal_reached(), "{:?}", t.replay_problems());
}

fn dlonet(args: &[&str]) -> std::process::Output {
    Process::new(env!("CARGO_BIN_EXE_dlonet")).args(args).output().expect("binary runs")
}

/// Writes `demo` to a temporary file, teaches it with the command line,
/// expects exit status 2 and every one of `needles` in the message.
fn refused(demo: &str, name: &str, needles: &[&str]) {
    let dir = std::env::temp_dir().join(format!("dlonet_pbd_hard_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, demo).expect("write");
    let out =
        dlonet(&["teach", scene_path().to_str().expect("path"), path.to_str().expect("path"), "--task", "A"]);
    let _ = std::fs::remove_file(&path);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(!err.contains("panicked"), "{name}: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: {n:?} not in {err}");
    }
}

/// demo_a's file with line `line` (1-based) changed by `edit` on its fields.
fn edited(line: usize, edit: impl Fn(&mut Vec<String>)) -> String {
    let text = std::fs::read_to_string(root().join("scenes/paper_block/demo_a.csv")).expect("demo_a");
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 != line {
                return l.to_string();
            }
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            edit(&mut f);
            f.join(",")
        })
        .collect();
    lines.join("\n") + "\n"
}

#[test]
fn a_trajectory_that_leaves_the_workspace_is_refused_at_its_line() {
    refused(&edited(150, |f| f[1] = "3.0".into()), "away.csv", &["away.csv:150:", "leaves the workspace"]);
}

#[test]
fn a_gripper_through_the_wall_is_refused_where_it_enters() {
    // Straight at the wall F4 (y = 0.05, 8 cm high) with the gripper 7 cm
    // up, the cable hanging straight down from it (its end 1 cm above F1).
    let mut text = String::from("t,x,y,z,qw,qx,qy,qz\n");
    for i in 0..60 {
        // 2 mm a sample from y = -0.02: the 15 mm sphere reaches the wall at y = 0.035, sample 28.
        text +=
            &format!("{},-0.05,{},0.07,0.7071068,0,0.7071068,0\n", i as f64 * 0.02, -0.02 + i as f64 * 0.002);
    }
    refused(&text, "through.csv", &["through.csv:", "15 mm sphere runs into the environment"]);
    // The line named is where the sphere meets the wall (sample 28 or the next).
    let out = {
        let dir = std::env::temp_dir().join(format!("dlonet_pbd_wall_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let p = dir.join("through.csv");
        std::fs::write(&p, &text).expect("write");
        let o = dlonet(&[
            "teach",
            scene_path().to_str().expect("path"),
            p.to_str().expect("path"),
            "--task",
            "A",
        ]);
        let _ = std::fs::remove_dir_all(&dir);
        o
    };
    let err = String::from_utf8_lossy(&out.stderr);
    let line: usize = err
        .split("through.csv:")
        .nth(1)
        .and_then(|r| r.split(':').next())
        .and_then(|n| n.parse().ok())
        .expect("a line");
    assert!((29..=31).contains(&line), "line {line}: {err}");
}

#[test]
fn timestamps_that_repeat_or_go_back_are_refused_at_their_line() {
    let t99 = |f: &mut Vec<String>| f[0] = "1.9400".into();
    refused(&edited(100, t99), "repeat.csv", &["repeat.csv:100:", "not after the previous sample"]);
    refused(&edited(100, |f| f[0] = "1.5".into()), "back.csv", &["back.csv:100:", "time must increase"]);
}

#[test]
fn a_demonstration_that_never_touches_is_nothing_to_teach() {
    // demo_a lifted 10 cm: the cable swings above everything.
    let text = std::fs::read_to_string(root().join("scenes/paper_block/demo_a.csv")).expect("demo_a");
    let lifted: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return l.to_string();
            }
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            f[3] = format!("{:.7}", f[3].parse::<f64>().expect("z") + 0.1);
            f.join(",")
        })
        .collect();
    let last = lifted.len();
    refused(&(lifted.join("\n") + "\n"), "above.csv", &[&format!("above.csv:2-{last}:"), "never touches"]);
}
