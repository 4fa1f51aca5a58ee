//! Probes the stability of one edge or vertex by simulation and prints each
//! arrival's hold and outcomes beside the geometric class, to see why the
//! two agree or part (`tests/contact_probe.rs` does all of paper_block's).
//!
//! ```text
//! cargo run --release --example probe_one -- scenes/paper_block E45 [GRIP_DISTANCE_M]
//! ```
//!
//! The grip distance (default 0.06 m, task A's) is the paper hold's free
//! length; the thin clamp's holds inside the bores keep theirs. The probed
//! end is V_E; the scene's cable is uniform, so V_S behaves the same.

use anyhow::{anyhow, bail, Context, Result};
use dlonet::contact::{feature_stability, probe_stability, ProbeSettings};
use dlonet::dlo::{CableEnd, Grip};
use dlonet::scene::{scene_file, Scene};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene_path, feature, rest @ ..] = args.as_slice() else {
        bail!("usage: probe_one SCENE FEATURE [GRIP_DISTANCE_M]");
    };
    let distance = match rest {
        [] => 0.06,
        [d] => d.parse::<f64>().with_context(|| format!("GRIP_DISTANCE_M: not a number: {d}"))?,
        _ => bail!("usage: probe_one SCENE FEATURE [GRIP_DISTANCE_M]"),
    };
    let scene = Scene::load(&scene_file(std::path::Path::new(scene_path)))?;
    let f =
        scene.feature_by_name(feature).ok_or_else(|| anyhow!("{scene_path}: no feature named {feature}"))?;
    let settings = ProbeSettings::nominal(scene.cable(), Grip { end: CableEnd::End, distance });
    let report = probe_stability(&scene, f, &settings)?;
    println!("{feature}: probed {:?}", report.class);
    for a in &report.arrivals {
        let geometric = feature_stability(&scene, f, &a.params);
        println!(
            "  from {} (free length {} m, psi {} deg, press {} m, heading turned {} deg; geometric {geometric:?}):",
            a.face, a.params.free_length, a.params.grip_angle_deg, a.params.press_depth, a.heading_turn_deg
        );
        println!("    {}", a.outcomes.join(" "));
    }
    Ok(())
}
