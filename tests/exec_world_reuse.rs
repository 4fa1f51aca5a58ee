//! A world is its cable state: a perturbed world that has run other
//! motions, given a state, runs a guarded move exactly as a fresh copy of
//! that world given the same state (bit for bit: status, situation, states
//! passed, distance, every wrench sample, the simulator's work, and the
//! final state with its friction memory). This is what lets the net
//! builder run a particle's candidates in any world of that particle, one
//! after the other or each in its own copy, and get the same net.

use std::path::{Path, PathBuf};

use dlonet::contact::{classify_with, StabilityParams, Tolerances};
use dlonet::exec::{PerturbedWorld, SceneSource};
use dlonet::net::build::particle_seed;
use dlonet::net::candidates::candidates;
use dlonet::sim::RodState;
use dlonet::skills::{GuardSettings, MotionPrimitive, MoveOutcome};

fn paper_block() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml")
}

/// Particle `k`'s world of a net build of `task` at level 1, seed 0, the
/// cable straight at the task's start.
fn world(source: &SceneSource, task: &str, k: usize) -> PerturbedWorld {
    let t = source.nominal().task(task).expect("task");
    source.perturbed_world(t.grip, &t.start, 1.0, particle_seed(0, k)).expect("world")
}

/// The guard the net builder uses (the nominal cable's stability).
fn guard(source: &SceneSource, task: &str) -> GuardSettings {
    let s = source.nominal();
    let t = s.task(task).expect("task");
    GuardSettings {
        stability: Some(StabilityParams::nominal(s.cable(), t.grip.distance)),
        ..Default::default()
    }
}

/// The net's candidate motions from the world's current state.
fn motions(source: &SceneSource, pw: &PerturbedWorld, guard: &GuardSettings) -> Vec<MotionPrimitive> {
    let w = &pw.world;
    let params = guard.stability.expect("nominal stability");
    let s = classify_with(&w.env, &w.model, &w.state, &Tolerances::default(), &params);
    let end = w.model.grip.end;
    let Some(end_state) = s.end_state(end) else { return Vec::new() };
    let (p, _) = pw.end_point(end);
    candidates(source.nominal(), end_state, &p, pw.world.model.grip.distance)
        .iter()
        .filter_map(|c| c.step.primitive())
        .collect()
}

/// Sets `s` as the net builder does and runs `m`.
fn run(
    pw: &mut PerturbedWorld,
    s: &RodState,
    m: &MotionPrimitive,
    g: &GuardSettings,
) -> (MoveOutcome, RodState) {
    pw.world.state = s.clone();
    let o = pw.guarded_move(m, g).expect("a valid motion");
    (o, pw.world.state.clone())
}

#[test]
fn a_reused_world_runs_a_move_as_a_fresh_one() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let mut compared = 0;
    for task in ["A", "B"] {
        let g = guard(&source, task);
        for k in 0..3 {
            let mut pw = world(&source, task, k);
            pw.settle().expect("settles");
            // The start, and the nodes its first motions reach.
            let start = pw.world.state.clone();
            let mut states = vec![start.clone()];
            for m in motions(&source, &pw, &g).iter().take(3) {
                states.push(run(&mut world(&source, task, k), &start, m, &g).1);
            }
            // One world runs every motion from every state in turn (the
            // earlier schedule: it has always just run another motion from
            // another state); each against a fresh world.
            let mut reused = world(&source, task, k);
            for s in &states {
                pw.world.state = s.clone();
                for (i, m) in motions(&source, &pw, &g).iter().enumerate() {
                    let (a, state_a) = run(&mut reused, s, m, &g);
                    let (b, state_b) = run(&mut world(&source, task, k), s, m, &g);
                    assert_eq!(a, b, "task {task}, particle {k}, motion {i}: the outcome");
                    assert_eq!(state_a, state_b, "task {task}, particle {k}, motion {i}: the final state");
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 100, "only {compared} moves compared");
}
