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
                    "{} (l {} psi {} turn {}, {} runs): {}",
                    a.face,
                    a.params.free_length,
                    a.params.grip_angle_deg,
                    a.heading_turn_deg,
                    a.runs,
                    o.join(" ")
                )
            })
            .collect();
        eprintln!("{mark} {name:10} geometric {:?} probed {:?}  {}", g, p.class, outcomes.join(" | "));
    }
    let mut checked = 0;
    for (name, g, p) in &rows {
        if let Some(class) = p.class {
            assert_eq!(class, *g, "{name}: probed {class:?}, geometric {g:?}: {:?}", p.arrivals);
            // Counted as checked only where the simulator followed some run
            // to its end: a class from unfollowed runs alone (I by the
            // probe's rule) is no evidence.
            let followed = p.arrivals.iter().flat_map(|a| &a.outcomes).any(|o| !o.ends_with('?'));
            checked += usize::from(followed);
        }
    }
    // Every edge and vertex is probed (those inside the bores by the thin
    // clamp's holds), agrees, and has at least one run the simulator followed.
    let probed = rows.iter().filter(|(_, _, p)| p.class.is_some()).count();
    eprintln!("probed {probed}, checked {checked} of {}", rows.len());
    assert_eq!(probed, rows.len(), "every edge and vertex is probed");
    assert_eq!(checked, rows.len(), "only {checked} features checked");
}

#[test]
fn a_hold_out_of_range_is_an_error_naming_its_field() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let scene = Scene::load(&path).expect("paper_block");
    let e14 = scene.feature_by_name("E14").expect("E14");
    let nominal = ProbeSettings::nominal(scene.cable(), Grip { end: CableEnd::End, distance: 0.06 });
    let with_first_hold = |edit: &dyn Fn(&mut dlonet::contact::ProbeHold)| {
        let mut s = nominal.clone();
        edit(&mut s.holds[0]);
        match probe_stability(&scene, e14, &s) {
            Err(dlonet::sim::SimError::Input { field, .. }) => field,
            other => panic!("expected an input error, got {other:?}"),
        }
    };
    // Longer than the 0.40 m cable.
    assert_eq!(with_first_hold(&|h| h.free_length = 0.5), "free_length");
    assert_eq!(with_first_hold(&|h| h.press_depth = -0.01), "probe hold");
    assert_eq!(with_first_hold(&|h| h.lift = f64::NAN), "probe hold");
    assert_eq!(with_first_hold(&|h| h.grip_angle_deg = 95.0), "grip_angle_deg");
}
