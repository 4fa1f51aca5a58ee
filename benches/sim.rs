//! Simulator benchmarks (figures and commands in BENCHMARKS.md).

use std::path::Path;

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use dlonet::dlo::{CableEnd, Dlo, Grip};
use dlonet::scene::Scene;
use dlonet::sim::{step, FreeSpace, RodModel, RodState, StepOptions, StepStatus, Workspace};
use nalgebra::{Isometry3, Translation3, Vector3};
use std::hint::black_box;

fn cantilever(n: usize) -> (RodModel, RodState) {
    let dlo = Dlo {
        length: 0.5,
        radius: 0.0025,
        bending_stiffness: 0.01,
        mass_per_length: 0.05,
        friction: 0.0,
        segments: n,
        rest_curvature: [0.0, 0.0],
    };
    let model = RodModel::new(&dlo, Grip { end: CableEnd::End, distance: 0.5 }).expect("valid");
    let state = RodState::new_straight(&model, &Isometry3::identity()).expect("valid");
    (model, state)
}

/// Static cantilever from straight (EI = 0.01, L = 0.5, 0.05 kg/m), n in
/// {25, 50, 100, 200}: the cost against n.
fn static_cantilever(c: &mut Criterion) {
    let mut group = c.benchmark_group("static_cantilever");
    for n in [25usize, 50, 100, 200] {
        let (model, straight) = cantilever(n);
        let mut ws = Workspace::new();
        let opts = StepOptions::default();
        let pose = Isometry3::identity();
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter_batched_ref(
                || straight.clone(),
                |state| {
                    let r = step(&FreeSpace, &model, state, &mut ws, &pose, &opts).expect("valid");
                    assert_eq!(r.status, StepStatus::Converged);
                    black_box(r.residual)
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

/// The paper_block scene and its cable (n = 50, mu = 0.3) gripped as in
/// task A, 6 cm from V_S, the tangent toward V_S pointing down at 45
/// degrees toward the wall F4.
fn paper_block() -> (Scene, RodModel, Isometry3<f64>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block loads");
    let task = scene.task("A").expect("task A").clone();
    let model = RodModel::new(scene.cable(), task.grip).expect("valid");
    (scene, model, task.start)
}

/// Drives the gripper by `offset` in 1 mm steps, asserting convergence.
fn drive(scene: &Scene, model: &RodModel, state: &mut RodState, ws: &mut Workspace, offset: Vector3<f64>) {
    let opts = StepOptions::default();
    let k = (offset.norm() / 1e-3).round() as usize;
    let start = state.pose;
    for i in 1..=k {
        let p = start.translation.vector + offset * (i as f64 / k as f64);
        let target = Isometry3::from_parts(Translation3::from(p), start.rotation);
        let r = step(scene, model, state, ws, &target, &opts).expect("valid");
        assert_eq!(r.status, StepStatus::Converged, "setup step {i}");
    }
}

/// The cable with V_S pressed into the corner E14 (floor F1 and wall F4),
/// the gripper at x = `x`: lowered 25 mm from the task's start height and
/// moved 18 mm toward the wall.
fn in_corner(scene: &Scene, model: &RodModel, start: &Isometry3<f64>, x: f64) -> RodState {
    let mut ws = Workspace::new();
    let mut pose = *start;
    pose.translation.vector.x = x;
    let (mut state, _) =
        RodState::new_hanging(model, &pose, &mut ws, &StepOptions::default()).expect("valid");
    drive(scene, model, &mut state, &mut ws, Vector3::new(0.0, 0.0, -0.025));
    drive(scene, model, &mut state, &mut ws, Vector3::new(0.0, 0.018, 0.0));
    state
}

/// One 1 mm gripper increment (along -x, E14's direction) of the paper_block
/// cable held in 2-5 active contacts with friction: `steady`, in the middle
/// of a slide along E14 (after 10 mm of it: the contacts already slip);
/// `slip_onset`, the first increment along E14 after the approach to the
/// wall (stuck contacts start to slip: an event, so it is sub-stepped).
fn contact_increment(c: &mut Criterion) {
    let (scene, model, start) = paper_block();
    let onset = in_corner(&scene, &model, &start, 0.0);
    let mut steady = onset.clone();
    drive(&scene, &model, &mut steady, &mut Workspace::new(), Vector3::new(-0.01, 0.0, 0.0));
    let mut group = c.benchmark_group("paper_block_increment_1mm");
    for (name, state) in [("steady", steady), ("slip_onset", onset)] {
        let contacts = state.contacts.len();
        assert!((2..=5).contains(&contacts), "{name}: {contacts} contacts");
        let mut target = state.pose;
        target.translation.vector.x -= 1e-3;
        let mut ws = Workspace::new();
        let opts = StepOptions::default();
        group.bench_function(name, |b| {
            b.iter_batched_ref(
                || state.clone(),
                |s| {
                    let r = step(&scene, &model, s, &mut ws, &target, &opts).expect("valid");
                    assert_eq!(r.status, StepStatus::Converged);
                    black_box(r.residual)
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

/// One Newton iteration of a contact increment, line search included: the
/// slip-onset increment (V_S wedged in the corner E14, the gripper turning
/// along -x: the friction turns at two contacts and the cable bends; about
/// 16 iterations), its time divided by its Newton iterations.
fn newton_iteration(c: &mut Criterion) {
    let (scene, model, start) = paper_block();
    let onset = in_corner(&scene, &model, &start, 0.0);
    let mut target = onset.pose;
    target.translation.vector.x -= 1e-3;
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let mut group = c.benchmark_group("newton_iteration");
    group.bench_function("paper_block_contact_n50", |b| {
        b.iter_custom(|steps| {
            let mut newton = 0;
            let mut elapsed = std::time::Duration::ZERO;
            for _ in 0..steps {
                let mut s = onset.clone();
                let t = std::time::Instant::now();
                let r = step(&scene, &model, &mut s, &mut ws, &target, &opts).expect("valid");
                elapsed += t.elapsed();
                assert_eq!(r.status, StepStatus::Converged);
                newton += r.iterations;
            }
            // Criterion divides by `steps`: report the time per Newton iteration.
            elapsed.mul_f64(steps as f64 / newton.max(1) as f64)
        })
    });
    group.finish();
}

/// A 10 cm slide of V_S along E14 in -x from an established V_S/E14
/// contact: 100 scripted 1 mm increments (the guarded move that would stop
/// at a contact change is not written yet).
fn e14_slide(c: &mut Criterion) {
    let (scene, model, start) = paper_block();
    let state = in_corner(&scene, &model, &start, 0.0);
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let targets: Vec<Isometry3<f64>> = (1..=100)
        .map(|i| {
            let mut t = state.pose;
            t.translation.vector.x -= 1e-3 * i as f64;
            t
        })
        .collect();
    let mut group = c.benchmark_group("paper_block_e14_slide");
    group.sample_size(20);
    group.bench_function("10cm", |b| {
        b.iter_batched_ref(
            || state.clone(),
            |s| {
                for t in &targets {
                    let r = step(&scene, &model, s, &mut ws, t, &opts).expect("valid");
                    assert_eq!(r.status, StepStatus::Converged);
                    // V_S stays on E14: on the floor and against the wall.
                    assert!(r.contacts.len() >= 2 && (s.nodes[0].y - 0.0475).abs() < 1e-4);
                }
                black_box(s.nodes[0])
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, static_cantilever, contact_increment, newton_iteration, e14_slide);
criterion_main!(benches);
