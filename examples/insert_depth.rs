//! How deep a push along a hole's axis takes the cable end into the
//! hole's bore before the gripper force passes the guard's 5 N, per
//! perturbed world: the bound on what any plan
//! that enters the hole this way can reach (BENCHMARKS.md, "u_channel's
//! bore"). Each world runs a program's steps up to the push (stopping at
//! the first failed step), then the gripper moves along the (nominal)
//! hole's axis in 1 mm increments until the gripper force passes the limit
//! (the guard's 5 N), the simulator stops, or 200 mm.
//!
//! ```text
//! dlonet net program nets/u_channel-insert.net.json -o /tmp/u.json
//! cargo run --release --example insert_depth -- scenes/u_channel /tmp/u.json 3 40 1
//! ```
//!
//! (the net's path is onto the floor, into the corner E12, then the slide
//! into the bore: its first three steps, then the push). The push is
//! `move_gripper` increments with the guard's force test, not a guarded
//! move: it goes on past changes of situation.
//!
//! Arguments: the scene, the program, how many of its steps to run before
//! the push, the number of worlds (seeds 1..=N), the level, and optionally
//! the force limit (N; default the guard's 5 N). With one world it prints
//! every millimetre of the push.

use anyhow::{bail, Context, Result};
use dlonet::exec::{run_step, ExecOptions, SceneSource};
use dlonet::pbd::Program;
use dlonet::scene::{scene_file, Goal};
use dlonet::sim::StepStatus;
use nalgebra::{Isometry3, Translation3};
use std::path::Path;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (scene, program, steps, worlds, level, limit) = match args.as_slice() {
        [a, b, c, d, e] => (a, b, c, d, e, None),
        [a, b, c, d, e, f] => (a, b, c, d, e, Some(f)),
        _ => bail!("usage: insert_depth SCENE PROGRAM STEPS WORLDS LEVEL [FORCE_LIMIT_N]"),
    };
    let steps: usize = steps.parse().context("STEPS")?;
    let worlds: u64 = worlds.parse().context("WORLDS")?;
    let level: f64 = level.parse().context("LEVEL")?;
    let source = SceneSource::load(&scene_file(Path::new(scene)))?;
    let program = Program::load(Path::new(program))?;
    let task =
        source.nominal().task(&program.task).context("the program's task is not in the scene")?.clone();
    let Goal::InHole { hole, min_depth, .. } = task.goal else {
        bail!("task {} has no hole goal", task.name)
    };
    let axis = source.nominal().holes()[hole].axis.into_inner();
    let guard = match limit {
        Some(f) => f.parse::<f64>().context("FORCE_LIMIT_N")?,
        None => ExecOptions::default().guard.force_limit,
    };
    // One world: every millimetre of the push, depth and force.
    let verbose = worlds == 1;
    let (mut reached, mut pushed) = (0, 0);
    let mut deepest_all = Vec::new();
    'world: for seed in 1..=worlds {
        let start = program.start.to_isometry();
        let mut pw = source.perturbed_world(task.grip, &start, level, seed)?;
        pw.move_gripper(&start)?;
        for i in 0..steps.min(program.steps.len()) {
            if run_step(&mut pw, &program, i, &args[1], &ExecOptions::default())?.1.is_some() {
                println!("seed {seed}: step {i} failed");
                continue 'world;
            }
        }
        pushed += 1;
        // The world's own hole: the end's depth inside its bore, and
        // outside it how far short of the opening it is (never a depth:
        // an end beside the bore or over the wall is not in it).
        let h = pw.world.env.holes()[hole].clone();
        let depth = |pw: &dlonet::exec::PerturbedWorld| {
            let (end, _) = pw.end_point(task.grip.end);
            h.depth_of(&end).unwrap_or_else(|| (end - h.center).dot(&h.axis).min(0.0))
        };
        let g0 = pw.gripper_pose();
        let mut deepest = depth(&pw);
        let mut stop = "200 mm";
        for k in 1..=200 {
            let to = g0.translation.vector + axis * (k as f64 * 1e-3);
            let r = pw.move_gripper(&Isometry3::from_parts(Translation3::from(to), g0.rotation))?;
            if r.status != StepStatus::Converged {
                stop = "simulator";
                break;
            }
            if verbose {
                println!(
                    "  push {k:3} mm: end {:+.1} mm deep, gripper force {:.2} N",
                    depth(&pw) * 1e3,
                    r.wrench.force.norm()
                );
            }
            if r.wrench.force.norm() > guard {
                stop = "force limit";
                break;
            }
            deepest = deepest.max(depth(&pw));
        }
        println!("seed {seed}: deepest {:.1} mm (stopped by the {stop})", deepest * 1e3);
        reached += usize::from(deepest >= min_depth);
        deepest_all.push(deepest);
    }
    deepest_all.sort_by(f64::total_cmp);
    let median = deepest_all.get(deepest_all.len() / 2).map_or(f64::NAN, |d| d * 1e3);
    println!(
        "{pushed} of {worlds} worlds pushed: median deepest {median:.1} mm; at least the goal's {:.0} mm in {reached}",
        min_depth * 1e3
    );
    Ok(())
}
