//! Contact classification benchmark (figures in BENCHMARKS.md).

use criterion::{criterion_group, criterion_main, Criterion};
use dlonet::contact::classify;
use dlonet::scene::Scene;
use dlonet::sim::{RodModel, World};
use dlonet::skills::{guarded_move, GuardSettings, MotionPrimitive};
use nalgebra::Vector3;
use std::hint::black_box;
use std::path::Path;

/// paper_block's task A cable (50 segments) followed through sub-task A (the
/// moves of tests/paper_example.rs) up to the first state with five contacts,
/// else to the end.
fn with_contacts(wanted: usize) -> World<Scene> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block");
    let task = scene.task("A").expect("task A").clone();
    let model = RodModel::new(scene.cable(), task.grip).expect("cable");
    let mut w = World::new(scene, model, &task.start).expect("world");
    w.move_to(&task.start).expect("settle");
    let s = GuardSettings { increment: 1e-3, ..GuardSettings::default() };
    for p in [
        MotionPrimitive::guarded(-Vector3::z(), 0.0, 0.05),
        MotionPrimitive::transfer(-Vector3::z(), 0.01),
        MotionPrimitive::guarded(Vector3::y(), 0.0, 0.05),
        MotionPrimitive::transfer(Vector3::y(), 0.01),
        MotionPrimitive::guarded(-Vector3::x(), 0.0, 0.08),
        MotionPrimitive::transfer(Vector3::new(0.0, 1.0, -0.3), 0.02),
        MotionPrimitive::transfer(-Vector3::z(), 0.01),
    ] {
        // Step the move 1 mm at a time to stop as soon as the count is reached.
        let total = p.fixed_distance.unwrap_or(p.max_distance);
        let mut one = p.clone();
        one.fixed_distance = Some(1e-3);
        one.min_distance = 1e-3;
        one.max_distance = 1e-3;
        for _ in 0..(total / 1e-3).round() as usize {
            guarded_move(&mut w, &one, &s).expect("move");
            if w.state.contacts.len() >= wanted {
                return w;
            }
        }
    }
    w
}

fn classify_bench(c: &mut Criterion) {
    let w = with_contacts(5);
    let contacts = w.state.contacts.len();
    let situation = classify(&w.env, &w.model, &w.state);
    eprintln!("classify: {} nodes, {contacts} contacts, {situation}", w.state.nodes.len());
    c.bench_function(&format!("classify/{}_nodes_{contacts}_contacts", w.state.nodes.len()), |b| {
        b.iter(|| black_box(classify(black_box(&w.env), &w.model, &w.state)))
    });
}

criterion_group!(benches, classify_bench);
criterion_main!(benches);
