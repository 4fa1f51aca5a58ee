//! The geometric stability classes against the simulated probe, on every
//! edge and vertex of paper_block.

use dlonet::contact::{feature_stability, probe_stability, ProbeSettings, Stability, StabilityParams};
use dlonet::dlo::{CableEnd, Grip};
use dlonet::scene::{FeatureRef, Scene};
use std::path::Path;

#[test]
fn geometric_and_probed_stability_on_paper_block() {
    // DESIGN §6's grip, task A's: 6 cm from the manipulated end, for the
    // paper's hold; inside the bores the thin clamp's holds (2.5, 1.5 cm).
    agree_on_every_edge_and_vertex(0.06);
}

/// The same at task B's 12 cm grip (about 3 min on two cores, so out of CI:
/// `cargo test --release --test contact_probe -- --ignored`).
#[test]
#[ignore]
fn geometric_and_probed_stability_at_task_b_grip() {
    agree_on_every_edge_and_vertex(0.12);
}

fn agree_on_every_edge_and_vertex(grip_distance: f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block");
    let grip = Grip { end: CableEnd::End, distance: grip_distance };
    let settings = ProbeSettings::nominal(scene.cable(), grip);
    let features: Vec<FeatureRef> = (0..scene.edges().len())
        .map(FeatureRef::Edge)
        .chain((0..scene.vertices().len()).map(FeatureRef::Vertex))
        .collect();
    let mut rows = Vec::new();
    for f in features {
        let probe = probe_stability(&scene, f, &settings).expect("probe");
        // The geometric class with each arrival's hold; they must agree
        // with one another for the comparison to mean anything.
        let mut classes: Vec<Stability> =
            probe.arrivals.iter().map(|a| feature_stability(&scene, f, &a.params)).collect();
        classes.sort();
        classes.dedup();
        let name = scene.feature_name(f).to_string();
        assert!(
            classes.len() <= 1,
            "{name}: the arrivals' holds give different geometric classes {classes:?}"
        );
        let geometric = classes.first().copied().unwrap_or_else(|| {
            feature_stability(&scene, f, &StabilityParams::nominal(scene.cable(), grip.distance))
        });
        rows.push((name, geometric, probe));
    }
    for (name, g, p) in &rows {
        let mark = if p.class == Some(*g) {
            "  "
        } else if p.class.is_none() {
            "--"
        } else {
            "XX"
        };
        let outcomes: Vec<String> = p
            .arrivals
            .iter()
            .map(|a| {
                let mut o = a.outcomes.clone();
                o.sort();
                o.dedup();
                format!(
                    "{} (l {} psi {} turn {}): {}",
                    a.face,
                    a.params.free_length,
                    a.params.grip_angle_deg,
                    a.heading_turn_deg,
                    o.join(" ")
                )
            })
            .collect();
        eprintln!("{mark} {name:10} geometric {:?} probed {:?}  {}", g, p.class, outcomes.join(" | "));
    }
    // Where the probe and the geometric rule part, and why:
    // - E14b: one run's small motions along the edge (2 mm, the end wedged
    //   in the corner by the 1 cm press) find no equilibrium near the last
    //   one even at the smallest increment; the simulator takes them as
    //   snap-throughs, which carry the end 35 mm along the wall across bore
    //   A's mouth to E14, or off the floor. That is the quasi-static solver's
    //   limit at the onset of slip of a wedged end, not the edge's class:
    //   every other run holds the end at E14b.
    let known: [&str; 0] = [];
    let mut checked = 0;
    for (name, g, p) in &rows {
        if let Some(class) = p.class {
            if !known.contains(&name.as_str()) {
                assert_eq!(class, *g, "{name}: probed {class:?}, geometric {g:?}: {:?}", p.arrivals);
                // Counted as checked only where the simulator followed some
                // run to its end: a class from unfollowed runs alone (I by the
                // probe's rule) is no evidence.
                let followed = p.arrivals.iter().flat_map(|a| &a.outcomes).any(|o| !o.ends_with('?'));
                checked += usize::from(followed);
            }
        }
    }
    // Every edge and vertex is probed: those inside the bores by the thin
    // clamp's hold. All but E14b agree; of those, every one has a followed
    // run except E48, E5_16 and E5_17 from the paper's hold (whose thin
    // holds inside the bores do have one).
    let probed = rows.iter().filter(|(_, _, p)| p.class.is_some()).count();
    eprintln!("probed {probed}, checked {checked} of {}", rows.len());
    assert_eq!(probed, rows.len(), "every edge and vertex is probed");
    assert_eq!(checked, rows.len() - known.len(), "only {checked} features checked");
}
