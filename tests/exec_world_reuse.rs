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

/// The secant predictor a state carries is a warm start, not physics:
/// a guarded move from a state with it and from the same state without
/// it (as if the cable had come to rest by another path) ends in the
/// same discrete outcome, with wrenches and nodes equal to within the
/// solver's tolerance. paper_block's real motions: the net's candidates
/// from each first node, the transfers among them going on along the
/// approach that reached the node (where the predictor is used).
#[test]
fn predictor_changes_no_outcome() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let mut predicted = 0;
    for task in ["A", "B"] {
        let guard = guard(&source, task);
        for k in 0..2 {
            let mut pw = world(&source, task, k);
            pw.settle().expect("settles");
            let s0 = pw.world.state.clone();
            let tol = pw.world.options.tolerance * pw.world.model.force_scale;
            // A converged clamp force is off by at most the residuals of
            // the free nodes it balances.
            let force_tol = pw.world.model.nodes() as f64 * tol;
            let torque_tol = force_tol * pw.world.model.dlo.length;
            let node_tol = 1e-3 * pw.world.model.dlo.radius;
            for m1 in motions(&source, &pw, &guard) {
                let (_, s1) = run(&mut pw, &s0, &m1, &guard);
                if !s1.has_predictor() {
                    continue;
                }
                pw.world.state = s1.clone();
                for m2 in motions(&source, &pw, &guard) {
                    let (warm, s_warm) = run(&mut pw, &s1, &m2, &guard);
                    let mut rested = s1.clone();
                    rested.forget_predictor();
                    let (cold, s_cold) = run(&mut pw, &rested, &m2, &guard);
                    let what = format!("task {task}, particle {k}, {m1:?} then {m2:?}");
                    assert_eq!(warm.status, cold.status, "{what}");
                    assert_eq!(warm.sim_status, cold.sim_status, "{what}");
                    assert_eq!(warm.situation, cold.situation, "{what}");
                    assert_eq!(warm.passed, cold.passed, "{what}");
                    assert_eq!(warm.wrench_trace.len(), cold.wrench_trace.len(), "{what}");
                    assert!((warm.distance - cold.distance).abs() < 1e-9, "{what}");
                    for (a, b) in warm.wrench_trace.iter().zip(&cold.wrench_trace) {
                        assert!((a.wrench.force - b.wrench.force).norm() <= force_tol, "{what}: {a:?} {b:?}");
                        assert!(
                            (a.wrench.torque - b.wrench.torque).norm() <= torque_tol,
                            "{what}: {a:?} {b:?}"
                        );
                    }
                    let dn = s_warm
                        .nodes
                        .iter()
                        .zip(&s_cold.nodes)
                        .map(|(a, b)| (a - b).norm())
                        .fold(0.0, f64::max);
                    assert!(dn <= node_tol, "{what}: nodes differ by {dn} m");
                    predicted += usize::from(warm != cold);
                }
            }
        }
    }
    // Some moves must have used the predictor, or nothing was tested.
    assert!(predicted > 0, "no move went on along its predictor");
}
