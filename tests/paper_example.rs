//! The paper's example (§3, Fig. 7) reproduced in simulation on paper_block:
//! scripted guarded moves, the contact situation asserted after every step
//! against the paper's own sequence.

use dlonet::contact::classify;
use dlonet::dlo::CableEnd;
use dlonet::scene::{world_transform, Scene};
use dlonet::sim::{RodModel, StepStatus, World};
use dlonet::skills::{guarded_move, GuardSettings, MotionPrimitive, MoveOutcome, MoveStatus, Slope};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use std::path::Path;

/// paper_block moved rigidly by `frame`, with task `task`'s cable at its
/// start pose in equilibrium.
fn world(task: &str, frame: &Isometry3<f64>) -> World<Scene> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load_with(&path, frame).expect("paper_block loads");
    let t = scene.task(task).expect("task").clone();
    let model = RodModel::new(scene.cable(), t.grip).expect("cable");
    let mut w = World::new(scene, model, &t.start).expect("world");
    let r = w.move_to(&t.start).expect("settle");
    assert_eq!(r.status, StepStatus::Converged);
    w
}

/// The manipulated part of the situation (gripper to manipulated end), ASCII.
fn part(w: &World<Scene>) -> String {
    let s = classify(&w.env, &w.model, &w.state);
    s.manipulated_part(w.model.grip.end).iter().map(ToString::to_string).collect::<Vec<_>>().join(" & ")
}

fn names(o: &MoveOutcome) -> Vec<String> {
    o.passed.iter().map(ToString::to_string).collect()
}

/// Runs a move and checks the simulator's invariants along it.
fn run(w: &mut World<Scene>, p: MotionPrimitive) -> MoveOutcome {
    let o = guarded_move(w, &p, &GuardSettings::default()).expect("valid primitive");
    assert_ne!(o.status, MoveStatus::SimulationFailed, "{:?} at {} m: {}", o.sim_status, o.distance, part(w));
    let r = w.model.dlo.radius;
    for c in &w.state.contacts {
        assert!(c.penetration <= 0.02 * r, "penetration {} m", c.penetration);
    }
    assert!(w.state.max_strain(&w.model) <= 1e-3);
    o
}

fn goal_holds(w: &World<Scene>, task: &str) -> bool {
    let goal = &w.env.task(task).expect("task").goal;
    let end = goal.end();
    let n = w.model.segments();
    let (tip, next) = match end {
        CableEnd::Start => (w.state.nodes[0], w.state.nodes[1]),
        CableEnd::End => (w.state.nodes[n], w.state.nodes[n - 1]),
    };
    goal.holds(&w.env, &Point3::from(tip), &(tip - next).normalize())
}

/// Sub-task A as the paper's Fig. 7 first table, in a world moved by `frame`;
/// returns the situation after every step.
fn sub_task_a(frame: &Isometry3<f64>) -> Vec<String> {
    let mut w = world("A", frame);
    let d = |v: [f64; 3]| frame.rotation * Vector3::from(v);
    let mut seen = vec![part(&w)];
    let o = run(&mut w, MotionPrimitive::guarded(d([0.0, 0.0, -1.0]), 0.0, 0.05));
    assert_eq!(o.status, MoveStatus::SituationChanged);
    seen.push(part(&w));
    run(&mut w, MotionPrimitive::transfer(d([0.0, 0.0, -1.0]), 0.01));
    seen.push(part(&w));
    let o = run(&mut w, MotionPrimitive::guarded(d([0.0, 1.0, 0.0]), 0.0, 0.05));
    assert_eq!(o.status, MoveStatus::SituationChanged);
    seen.push(part(&w));
    run(&mut w, MotionPrimitive::transfer(d([0.0, 1.0, 0.0]), 0.01));
    seen.push(part(&w));
    // Along E14 toward hole A: the end passes V148 and snaps into the bore.
    let o = run(&mut w, MotionPrimitive::guarded(d([-1.0, 0.0, 0.0]), 0.0, 0.08));
    assert_eq!(o.status, MoveStatus::SituationChanged);
    seen.push(format!("passed {}", names(&o).join(", ")));
    seen.push(part(&w));
    let hole = &w.env.holes()[0];
    let tip = Point3::from(w.state.nodes[0]);
    assert!(hole.depth_of(&tip).is_some(), "V_S is not in bore A after the snap: {tip}");
    // Push in (Fig. 7: +y 2 cm; a little down, under the bore's 12 mm lintel).
    run(&mut w, MotionPrimitive::transfer(d([0.0, 1.0, -0.3]), 0.02));
    assert!(goal_holds(&w, "A"), "goal A: V_S at {:?}", w.state.nodes[0]);
    seen
}

/// Sub-task B as the paper's Fig. 7 second table.
fn sub_task_b(frame: &Isometry3<f64>) -> Vec<String> {
    let mut w = world("B", frame);
    let d = |v: [f64; 3]| frame.rotation * Vector3::from(v);
    let mut seen = vec![part(&w)];
    run(&mut w, MotionPrimitive::guarded(d([0.0, 0.0, -1.0]), 0.0, 0.05));
    seen.push(part(&w));
    run(&mut w, MotionPrimitive::transfer(d([0.0, 0.0, -1.0]), 0.01));
    seen.push(part(&w));
    // +x up the ramp: through the transient E12.
    let o = run(&mut w, MotionPrimitive::guarded(d([1.0, 0.0, 0.0]), 0.0, 0.10));
    seen.push(format!("passed {}", names(&o).join(", ")));
    seen.push(part(&w));
    // Sloped along F2 over E23 onto the plateau. E23 drops 15 degrees, less
    // than the end's inclination: the end lands on F3, a transient state
    // (the paper: in-stable, see contact::stability).
    let o =
        run(&mut w, MotionPrimitive::guarded(d([1.0, 0.0, 0.0]), 0.0, 0.10).with_slope(Slope::FollowFace));
    seen.push(format!("passed {}", names(&o).join(", ")));
    seen.push(part(&w));
    // +y: the end into the corner of F3 and F4, then pressed 1 cm on. The
    // issue (after Fig. 7) has the body come onto F4 in this same move; it
    // cannot here. For the body to lie on F4 as the end arrives, the cable's
    // tangent at the end must be parallel to F4, while the gripper stays
    // 12.5 mm farther from F4 than the end's axis (its 15 mm sphere against
    // the cable's 2.5 mm radius). Before the end touches F4 the only
    // sideways load on the free stretch is friction at the end on F3, F at
    // most 0.3 of its 0.2-0.3 N normal force; a cantilever loaded so that its
    // tip tangent turns parallel is offset sideways by the tip slope times
    // the length less the tip deflection, F l^3 / (2 EI) - F l^3 / (3 EI) =
    // F l^3 / (6 EI) = 3-6 mm at l = 12 cm, not 12.5. Measured over grip
    // lengths 12-20 cm, pitches 15-45 and yaws 8-45 degrees, the body is at
    // least 0.7 mm off F4 when the end reaches E34, and F4 takes 15-40 mm
    // more +y to bend it on.
    run(&mut w, MotionPrimitive::guarded(d([0.0, 1.0, 0.0]), 0.0, 0.06));
    seen.push(part(&w));
    run(&mut w, MotionPrimitive::transfer(d([0.0, 1.0, 0.0]), 0.01));
    seen.push(part(&w));
    // +y and down at 45 degrees: the body comes onto the wall F4 ...
    let o = run(&mut w, MotionPrimitive::guarded(d([0.0, 1.0, -1.0]), 0.0, 0.06));
    assert_eq!(o.status, MoveStatus::SituationChanged);
    seen.push(part(&w));
    // ... and straight down it slides into the corner: a line along E34.
    let o = run(&mut w, MotionPrimitive::guarded(d([0.0, 0.0, -1.0]), 0.0, 0.03));
    assert_eq!(o.status, MoveStatus::SituationChanged);
    seen.push(part(&w));
    // Along E34 into bore B. The end is about 5 cm from the bore's mouth
    // here, so 10 cm take it well inside (Fig. 7: 5 cm).
    let o = run(&mut w, MotionPrimitive::transfer(d([1.0, 0.0, 0.0]), 0.10));
    assert_eq!(o.status, MoveStatus::Transferred);
    seen.push(part(&w));
    assert!(goal_holds(&w, "B"), "goal B: V_E at {:?}", w.state.nodes[w.model.segments()]);
    seen
}

/// The situations seen against the expected ones. A situation may be
/// expected as `X | Y`: either is right (see `A`).
fn expect(seen: &[String], expected: &[&str]) {
    let ok = seen.len() == expected.len()
        && seen.iter().zip(expected).all(|(s, e)| e.split(" | ").any(|alt| alt == s));
    assert!(ok, "\n got: {seen:#?}\n expected: {expected:#?}");
}

const A: &[&str] = &[
    "V_S/N & E/N & E/G",
    "V_S/F1 & E/N & E/G",
    "V_S/F1 & E/N & E/G",
    "V_S/E14^S & E/N & E/G",
    "V_S/E14^S & E/N & E/G",
    "passed V_S/V148^I",
    // After the snap the end lies on F1 inside bore A. Whether the body
    // then touches the lintel's edge E4_12 depends on where the snap lands
    // by a millimetre or two (the quasi-static solver finds the rest state
    // after a dynamic jump); the paper's Fig. 7 has the body on F1 instead.
    "V_S/F1 & E/N & E/E4_12^PS & E/N & E/G | V_S/F1 & E/N & E/G",
];

const B: &[&str] = &[
    "E/G & E/N & V_E/N",
    "E/G & E/N & V_E/F1",
    "E/G & E/N & V_E/F1",
    "passed V_E/E12^T",
    "E/G & E/N & V_E/F2",
    "passed V_E/E23^T",
    "E/G & E/N & V_E/F3",
    "E/G & E/N & V_E/E34^S",
    "E/G & E/N & V_E/E34^S",
    "E/G & E/N & E/F4 & V_E/E34^S",
    "E/G & E/N & E/E34^LS & V_E/E34^S",
    "E/G & E/N & E/E34^LS & V_E/E34^S",
];

#[test]
fn sub_task_a_follows_the_papers_situations() {
    expect(&sub_task_a(&Isometry3::identity()), A);
}

#[test]
fn sub_task_b_follows_the_papers_situations() {
    expect(&sub_task_b(&Isometry3::identity()), B);
}

#[test]
fn a_rigidly_moved_scene_gives_the_same_situations() {
    let frame = world_transform(30.0, Vector3::new(0.4, -0.25, 0.1));
    expect(&sub_task_a(&frame), A);
    expect(&sub_task_b(&frame), B);
}

/// paper_block with the ramp F2 rising `deg` degrees instead of 15, written
/// beside the test binary.
fn steep_ramp_scene(deg: f64) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block");
    let text = std::fs::read_to_string(dir.join("scene.toml")).expect("scene text");
    let h15 = "0.013397459621556135";
    let h = 0.05 * deg.to_radians().tan();
    let ramp_old = format!(
        "[0.05, -0.10, 0.0], [0.10, -0.10, 0.0], [0.10, -0.10, {h15}],\n  [0.05, 0.08, 0.0], [0.10, 0.08, 0.0], [0.10, 0.08, {h15}],"
    );
    assert!(text.contains(&ramp_old), "the ramp's points in scene.toml changed");
    let ramp_new = format!(
        "[0.05, -0.10, 0.0], [0.10, -0.10, 0.0], [0.10, -0.10, {h}],\n  [0.05, 0.08, 0.0], [0.10, 0.08, 0.0], [0.10, 0.08, {h}],"
    );
    let f2_old = "F2 = [0.075, -0.02, 0.006698729810778068]";
    assert!(text.contains(f2_old), "F2's name point in scene.toml changed");
    let f2_new = format!("F2 = [0.075, -0.02, {}]", h / 2.0);
    let text = text.replace(&ramp_old, &ramp_new).replace(f2_old, &f2_new);
    let path = std::env::temp_dir().join(format!("dlonet_steep_ramp_{}_{deg}.toml", std::process::id()));
    std::fs::write(&path, text).expect("write the variant");
    path
}

#[test]
fn a_ramp_steeper_than_the_critical_angle_makes_e12_stable() {
    // 50 degrees: E12's free-space angle is 130, below the critical 144.5 for
    // task B's 12 cm grip (90 + atan 0.3 + 45 - 1.5 * 0.01 / 0.12 rad).
    let path = steep_ramp_scene(50.0);
    let scene = Scene::load(&path).expect("variant loads");
    let _ = std::fs::remove_file(&path);
    let e12 = scene.edge_by_name("E12").expect("E12");
    assert!((scene.edges()[e12].free_angle_deg - 130.0).abs() < 1e-6);
    let t = scene.task("B").expect("task B").clone();
    let params = dlonet::contact::StabilityParams::nominal(scene.cable(), t.grip.distance);
    let geometric = dlonet::contact::feature_stability(&scene, dlonet::scene::FeatureRef::Edge(e12), &params);
    assert_eq!(geometric, dlonet::contact::Stability::Stable);
    // In simulation the end now wedges in E12 instead of sliding on to F2.
    let model = RodModel::new(scene.cable(), t.grip).expect("cable");
    let mut w = World::new(scene, model, &t.start).expect("world");
    w.move_to(&t.start).expect("settle");
    run(&mut w, MotionPrimitive::guarded(-Vector3::z(), 0.0, 0.05));
    run(&mut w, MotionPrimitive::transfer(-Vector3::z(), 0.01));
    let o = run(&mut w, MotionPrimitive::guarded(Vector3::x(), 0.0, 0.10));
    assert_eq!(o.status, MoveStatus::SituationChanged);
    assert_eq!(part(&w), "E/G & E/N & V_E/E12^S");
    // Pushing on keeps it there: the wedge holds.
    run(&mut w, MotionPrimitive::transfer(Vector3::x(), 0.01));
    assert_eq!(part(&w), "E/G & E/N & V_E/E12^S");
}

/// Sub-task A up to the snap, with the start pose turned by `yaw_deg` about
/// z and shifted by `dx` (m) along x; returns whether V_S ended in bore A and
/// the situation reached.
fn snap_outcome(yaw_deg: f64, dx: f64) -> (bool, String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block loads");
    let mut t = scene.task("A").expect("task").clone();
    t.start.rotation = UnitQuaternion::from_euler_angles(0.0, 45f64.to_radians(), yaw_deg.to_radians());
    t.start.translation.vector.x += dx;
    let model = RodModel::new(scene.cable(), t.grip).expect("cable");
    let mut w = World::new(scene, model, &t.start).expect("world");
    w.move_to(&t.start).expect("settle");
    let s = GuardSettings::default();
    for p in [
        MotionPrimitive::guarded(-Vector3::z(), 0.0, 0.05),
        MotionPrimitive::transfer(-Vector3::z(), 0.01),
        MotionPrimitive::guarded(Vector3::y(), 0.0, 0.05),
        MotionPrimitive::transfer(Vector3::y(), 0.01),
        MotionPrimitive::guarded(-Vector3::x(), 0.0, 0.08),
    ] {
        guarded_move(&mut w, &p, &s).expect("valid primitive");
    }
    let in_bore = w.env.holes()[0].depth_of(&Point3::from(w.state.nodes[0])).is_some();
    (in_bore, part(&w))
}

/// The paper's negative case (§3): dragged along E14 with its end trailing
/// (pointing away from hole A) the end snaps into the bore whatever the small
/// perturbation; pointing toward the hole (the tangent at V_S turned past 90
/// degrees to E14) the snap is no longer reliable.
#[test]
fn the_snap_is_reliable_only_with_the_end_trailing() {
    let perturbations = [(-2.0, -0.001), (-1.0, 0.0005), (0.0, 0.0), (1.0, -0.0005), (2.0, 0.001)];
    let trailing: Vec<(bool, String)> =
        perturbations.iter().map(|&(dy, dx)| snap_outcome(60.0 + dy, dx)).collect();
    eprintln!("trailing end outcomes: {trailing:?}");
    assert!(trailing.iter().all(|o| o.0), "trailing end: {trailing:#?}");
    let leading: Vec<(bool, String)> =
        perturbations.iter().map(|&(dy, dx)| snap_outcome(120.0 + dy, dx)).collect();
    eprintln!("leading end outcomes: {leading:?}");
    // Leading, the end runs past the bore's mouth (in this simulator it passes
    // for every perturbation and stops at the wall's far corner V147).
    assert!(leading.iter().any(|o| !o.0), "pointing toward hole A the snap should fail: {leading:#?}");
}
