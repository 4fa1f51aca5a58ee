//! The geometric stability classes against the simulated probe, on every
//! edge and vertex of paper_block.

use dlonet::contact::{feature_stability, probe_stability, ProbeSettings, StabilityParams};
use dlonet::dlo::{CableEnd, Grip};
use dlonet::scene::{FeatureRef, Scene};
use std::path::Path;

#[test]
fn geometric_and_probed_stability_on_paper_block() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block");
    // DESIGN §6's grip, task A's: 6 cm from the manipulated end. (At task
    // B's 12 cm a review run found three more disagreements, E23, E24 and
    // V3_5_16, from runs the simulator does not follow or that end on
    // different neighbours per arrival; not asserted here.)
    let grip = Grip { end: CableEnd::End, distance: 0.06 };
    let params = StabilityParams::nominal(scene.cable(), grip.distance);
    let settings = ProbeSettings::nominal(grip);
    let features: Vec<FeatureRef> = (0..scene.edges().len())
        .map(FeatureRef::Edge)
        .chain((0..scene.vertices().len()).map(FeatureRef::Vertex))
        .collect();
    let mut rows = Vec::new();
    for f in features {
        let geometric = feature_stability(&scene, f, &params);
        let probe = probe_stability(&scene, f, &settings).expect("probe");
        rows.push((scene.feature_name(f).to_string(), geometric, probe));
    }
    // Where the probe and the paper's geometric rule part, and why:
    // - E14b, E45, V124: runs that the simulator does not follow to the end
    //   (an end wedged in a corner and dragged along it; at V124 the end goes
    //   on into E14 or E24 depending on the arrival), so the probe cannot
    //   settle the class there.
    let known = ["E14b", "E45", "V124"];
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
    // The features the gripper can reach: all but 23 inside the bores (their
    // ceilings, back walls and the floor of bore B, where the straight cable
    // from a gripper sphere outside cannot arrive). Of the 54 that agree, 51
    // have a followed run (E48, E5_16 and E5_17 have none).
    eprintln!("checked {checked} of {}", rows.len());
    assert!(checked >= 51, "only {checked} features checked");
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
                format!("{}: {}", a.face, o.join(" "))
            })
            .collect();
        eprintln!("{mark} {name:10} geometric {:?} probed {:?}  {}", g, p.class, outcomes.join(" | "));
    }
}
