//! Simulator benchmarks (figures in BENCHMARKS.md).

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use dlonet::dlo::{CableEnd, Dlo, Grip};
use dlonet::sim::{step, FreeSpace, RodModel, RodState, StepOptions, StepStatus, Workspace};
use nalgebra::Isometry3;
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

/// Static cantilever from straight (EI = 0.01, L = 0.5, 0.05 kg/m).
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

criterion_group!(benches, static_cantilever);
criterion_main!(benches);
