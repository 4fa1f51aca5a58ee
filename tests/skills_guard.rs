//! The guarded move's force limit from a start already loaded past it (a
//! wedge the last motion left): a motion that unloads the cable goes on,
//! one that loads it further stops at its first increment, and one that
//! drags it at a force that stays up stops after `GuardSettings::unload`.
//! From an unloaded start the limit is the plain one. The reference is the
//! simulated force trace itself: each case checks, increment by increment,
//! that the force it went on with was falling, or that the one it stopped
//! at had risen past where it started.

use dlonet::scene::Scene;
use dlonet::sim::{RodModel, World};
use dlonet::skills::{guarded_move, GuardSettings, MotionPrimitive, MoveStatus, WrenchSample};
use nalgebra::Vector3;
use std::path::Path;

/// paper_block's task A cable at its start (its end 20 mm above F1 and
/// 13 mm in front of F4), with friction at the top of the scene's range,
/// moved 20 mm toward F4 and `down` m down with no force limit to speak
/// of: from 15 mm down the end is wedged in the corner E14 and the gripper
/// loaded past 5 N (it is 0.9 N before the wedge).
fn loaded_world(down: f64) -> World<Scene> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block loads");
    let t = scene.task("A").expect("task").clone();
    // At the top of the scene's friction range the end sticks in the corner.
    let mut cable = scene.cable().clone();
    cable.friction = 0.5;
    let model = RodModel::new(&cable, t.grip).expect("cable");
    let mut w = World::new(scene, model, &t.start).expect("world");
    w.move_to(&t.start).expect("settle");
    let free = w.state.wrench.expect("a solved state has a wrench").force.norm();
    assert!(free < 1.0, "the hanging cable weighs {free} N on the gripper");
    let strong = GuardSettings { force_limit: 1e3, ..GuardSettings::default() };
    for (d, l) in [(Vector3::y(), 0.02), (-Vector3::z(), down)] {
        guarded_move(&mut w, &MotionPrimitive::transfer(d, l), &strong).expect("into the corner");
    }
    w
}

fn force(s: &WrenchSample) -> f64 {
    s.wrench.force.norm()
}

#[test]
fn a_loaded_start_may_unload_but_not_load_further() {
    let limit = GuardSettings::default().force_limit;
    let guard = GuardSettings::default();
    // Each case starts from its own copy of the same loaded state (the
    // simulator is deterministic).
    let f0 = loaded_world(0.017).state.wrench.expect("wrench").force.norm();
    assert!(f0 > limit, "the cable should be loaded past the limit: {f0} N");

    // Up: the wedged end's load eases increment by increment while it is
    // above the limit. The move goes on.
    let up = MotionPrimitive::transfer(Vector3::z(), 0.002);
    let o = guarded_move(&mut loaded_world(0.017), &up, &guard).expect("up");
    assert_eq!(o.status, MoveStatus::Transferred, "stopped after {} m", o.distance);
    let mut before = f0;
    for s in o.wrench_trace.iter().filter(|s| force(s) > limit) {
        assert!(force(s) <= before, "{} N after {} N", force(s), before);
        before = force(s);
    }
    // The same move with the limit absolute, or from the same state with
    // its wrench unknown (as if reached unloaded), meets the plain limit at
    // its first increment.
    let absolute = GuardSettings { unload: 0.0, ..guard };
    let mut unknown = loaded_world(0.017);
    unknown.state.wrench = None;
    for (mut w, g) in [(loaded_world(0.017), absolute), (unknown, guard)] {
        let o = guarded_move(&mut w, &up, &g).expect("up");
        assert_eq!(o.status, MoveStatus::WrenchLimit);
        assert!(o.distance < 1.5e-3, "went {} m", o.distance);
    }

    // Away from F4's side (-x), the end comes free: the move runs its
    // length and ends below the limit.
    let away = MotionPrimitive::transfer(-Vector3::x(), 0.01);
    let o = guarded_move(&mut loaded_world(0.017), &away, &guard).expect("away");
    assert_eq!(o.status, MoveStatus::Transferred, "stopped after {} m", o.distance);
    assert!(force(o.wrench_trace.last().expect("samples")) < limit);

    // Wedged 20 mm down, +x drags the end along E14 at a force that
    // neither falls below the limit nor grows: the guard stops the drag
    // once it has run `unload` above the limit.
    let drag = MotionPrimitive::transfer(Vector3::x(), 0.05);
    let o = guarded_move(&mut loaded_world(0.02), &drag, &guard).expect("drag");
    assert_eq!(o.status, MoveStatus::WrenchLimit);
    assert!(o.wrench_trace.iter().all(|s| force(s) > limit));
    assert!(o.distance <= guard.unload + guard.increment + 1e-9, "dragged {} m above the limit", o.distance);

    // Down, the first increment loads it further, and the guard stops there.
    let on = MotionPrimitive::guarded(-Vector3::z(), 0.0, 0.02);
    let o = guarded_move(&mut loaded_world(0.017), &on, &guard).expect("on");
    assert_eq!(o.status, MoveStatus::WrenchLimit);
    assert!(o.distance < 1.5e-3, "went {} m", o.distance);
    assert!(force(&o.wrench_trace[0]) > f0);
}
