//! A guarded move's tool centre point: with `GuardSettings::tcp` at the
//! origin of the model's gripper frame inside the real one (`D⁻¹`), a
//! turning motion commanded as the model's motion right-multiplied by `D`
//! ends at the model's end pose times `D` (rigid-body kinematics, exact to
//! rounding), and runs the model's distance. Without it, the turn swings
//! the gripper about its own origin and ends `(R1 - R0) t` away.

use dlonet::scene::Scene;
use dlonet::sim::{RodModel, World};
use dlonet::skills::{guarded_move, GuardSettings, MotionPrimitive, MoveStatus};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// paper_block's task A cable with its gripper at `pose` (the start is in
/// free space, and so is everything within a few centimetres above it).
fn world_at(pose: &Isometry3<f64>) -> World<Scene> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block loads");
    let t = scene.task("A").expect("task").clone();
    let model = RodModel::new(scene.cable(), t.grip).expect("cable");
    let mut w = World::new(scene, model, pose).expect("world");
    w.move_to(pose).expect("settle");
    w
}

fn start() -> Isometry3<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    Scene::load(&path).expect("paper_block loads").task("A").expect("task").start
}

/// Up 20 mm while turning 40 degrees about z to the model's orientation
/// `to` (a transfer: nothing to meet up there).
fn turn_up(to: UnitQuaternion<f64>) -> MotionPrimitive {
    MotionPrimitive { orientation: Some(to), ..MotionPrimitive::transfer(Vector3::z(), 0.02) }
}

#[test]
fn a_turn_about_the_tool_centre_point_is_the_model_turn_times_the_correction() {
    let p0 = start();
    let turned = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 40f64.to_radians()) * p0.rotation;
    // The model's motion, from the model's pose.
    let mut model = world_at(&p0);
    let m = guarded_move(&mut model, &turn_up(turned), &GuardSettings::default()).expect("model move");
    assert_eq!(m.status, MoveStatus::Transferred);
    let p1 = model.state.pose;

    // A correction of 9 mm and 6 degrees, as an in-hand calibration finds.
    let d = Isometry3::from_parts(
        Translation3::new(0.004, -0.007, 0.004),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 6f64.to_radians()),
    );
    let tcp = GuardSettings { tcp: Some(d.inverse().translation.vector), ..GuardSettings::default() };
    let mut real = world_at(&(p0 * d));
    let r = guarded_move(&mut real, &turn_up(turned * d.rotation), &tcp).expect("corrected move");
    assert_eq!(r.status, MoveStatus::Transferred);
    let want = p1 * d;
    let got = real.state.pose;
    let off = (got.translation.vector - want.translation.vector).norm();
    assert!(off < 1e-9, "{off} m from P1 D");
    assert!(got.rotation.angle_to(&want.rotation) < 1e-9);
    assert!((r.distance - m.distance).abs() < 1e-9, "{} against {}", r.distance, m.distance);

    // About the gripper's own origin, the same commands end (R1 - R0) t_D off.
    let mut plain = world_at(&(p0 * d));
    guarded_move(&mut plain, &turn_up(turned * d.rotation), &GuardSettings::default()).expect("plain move");
    let lever = (p1.rotation * d.translation.vector - p0.rotation * d.translation.vector).norm();
    let off = (plain.state.pose.translation.vector - want.translation.vector).norm();
    assert!(lever > 5e-3, "a 40 degree turn of a 9 mm offset moves {lever} m");
    assert!((off - lever).abs() < 1e-9, "{off} against {lever}");
}
