//! Runs exploration of a task in the worlds of some seeds and prints, per
//! world, each probe's residual against the true pose beside the end's
//! true deviation from its nominal offset, and the fit's error: to see
//! where the fit's error comes from.
//!
//! ```text
//! cargo run --release --example explore_one -- scenes/unguided_hole insert LEVEL SEED_FROM COUNT
//! ```

use anyhow::{bail, Context, Result};
use dlonet::exec::SceneSource;
use dlonet::explore::{explore, fit_error, Explorer};
use dlonet::scene::scene_file;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, task, level, from, count] = args.as_slice() else {
        bail!("usage: explore_one SCENE TASK LEVEL SEED_FROM COUNT");
    };
    let source = SceneSource::load(&scene_file(std::path::Path::new(scene)))?;
    let level: f64 = level.parse().context("LEVEL")?;
    let from: u64 = from.parse().context("SEED_FROM")?;
    let count: u64 = count.parse().context("COUNT")?;
    let ex = Explorer::cached(&source, task)?;
    println!(
        "kappa {:.2} mm, by contact {:.2} mm, by touch {:.2} mm, sigma {:.2} mm",
        ex.calibration.kappa * 1e3,
        ex.calibration.kappa_contact * 1e3,
        ex.calibration.kappa_touch * 1e3,
        ex.sigma * 1e3
    );
    let guard = ex.guard(&source);
    for seed in from..from + count {
        let mut pw = source.perturbed_world(ex.task().grip, &ex.task().start, level, seed)?;
        pw.settle()?;
        let (p, _) = pw.end_point(ex.task().grip.end);
        let dev = p.coords - pw.gripper_pose().translation.vector - ex.end_offset();
        let truth = pw.perturbation.clone();
        let e = explore(&ex, &mut pw, &guard, level);
        let ok = pw.goal_holds(&ex.task().name).unwrap_or(false);
        let (tip, tangent) = pw.end_point(ex.task().grip.end);
        let hole = truth.environment() * ex.hole_centre();
        println!(
            "   end at the close: {:.1?} mm from the true hole centre, tangent {:.2?}",
            ((tip - hole) * 1e3).as_slice(),
            tangent.as_slice()
        );
        let f = fit_error(&ex, &e, &truth, dev);
        let tp0 = ex.true_pose(&truth);
        println!(
            "seed {seed} ok {ok} fail {:?} mu {:.2} env ({:.1},{:.1}) mm yaw {:.2} deg dev ({:.1},{:.1},{:.1}) mm local {} fallback {} motion {:.0} mm",
            e.failure, truth.friction,
            tp0.x * 1e3, tp0.y * 1e3, tp0.yaw.to_degrees(),
            dev.x * 1e3, dev.y * 1e3, dev.z * 1e3, e.local_search, e.fallback.map(|f| f.name()).unwrap_or_default(), e.motion_m * 1e3
        );
        println!(
            "   measured shift {:?} mm vs true dev ({:.1},{:.1})",
            e.end_shift.map(|v| [(v[0] * 1e4).round() / 10.0, (v[1] * 1e4).round() / 10.0]),
            dev.x * 1e3,
            dev.y * 1e3
        );
        if let Some(fit) = &e.fit {
            println!(
                "   fit ({:.1},{:.1}) mm yaw {:.2} deg rms {:.2} mm rejected {:?}  err {:?}",
                fit.pose.x * 1e3,
                fit.pose.y * 1e3,
                fit.pose.yaw.to_degrees(),
                fit.rms * 1e3,
                fit.rejected,
                f
            );
        }
        for pr in &e.probes {
            let ep = ex.edge_probe(pr);
            let tp = ex.true_pose(&truth);
            let r = dlonet::explore::fit::residual(&ep, &tp);
            let (s, c) = tp.yaw.sin_cos();
            let n = [c * ep.normal[0] - s * ep.normal[1], s * ep.normal[0] + c * ep.normal[1]];
            let along = n[0] * dev.x + n[1] * dev.y;
            let res = |q: [f64; 2]| {
                dlonet::explore::fit::residual(
                    &ex.edge_probe(&dlonet::explore::ProbeRecord { point: q, ..pr.clone() }),
                    &tp,
                ) * 1e3
            };
            let located = pr.slide.located.map(|q| (res(q) * 100.0).round() / 100.0);
            println!("      slide: hanging {:+.2} located {located:?}", res(pr.slide.hanging));
            println!(
                "   probe border {} touches {} residual {:+.2} mm (end's shift along the normal {:+.2} mm)",
                pr.border,
                pr.touches,
                r * 1e3,
                along * 1e3
            );
        }
    }
    Ok(())
}
