//! Candidate motions come from the scene's features (issue 12): along the
//! taught programs' own runs in the nominal world, every guarded move that
//! reaches a new feature (Fig. 7's establishing and transient rows, and
//! the slide into the snap) is among the candidates the generator makes
//! from where the cable then is, without knowing the program. The programs
//! come from demonstrations; the candidates only from the geometry: two
//! independent sources that must agree.

use std::path::Path;

use dlonet::contact::{classify_with, StabilityParams, Tolerances};
use dlonet::exec::{run_step, start_program, ExecOptions, SceneSource};
use dlonet::net::candidates::{candidates, REACH_MARGIN};
use dlonet::pbd::{Command, Program};
use nalgebra::Vector3;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The program's guarded moves, each against the candidates from the state
/// the run is in before it: (step, best angle in degrees, whether the
/// candidate's reach covers the program's maximal distance).
fn compare(program_file: &str) -> Vec<(usize, f64, bool)> {
    let source = SceneSource::load(&root().join("scenes/paper_block/scene.toml")).expect("scene");
    let path = root().join(program_file);
    let program = Program::load(&path).expect("program");
    let mut pw = source.perturbed_world(program.grip, &program.start.to_isometry(), 0.0, 0).expect("world");
    start_program(&mut pw, &program).expect("start").expect("settles");
    let opts = ExecOptions::default();
    let end = program.grip.end;
    let mut out = Vec::new();
    for (i, step) in program.steps.iter().enumerate() {
        let w = &pw.world;
        let params = StabilityParams::nominal(&w.model.dlo, w.model.grip.distance);
        let situation = classify_with(&w.env, &w.model, &w.state, &Tolerances::default(), &params);
        let state = situation.end_state(end).expect("an end state").clone();
        let (p, _) = pw.end_point(end);
        if step.command == Command::Move && step.fixed_distance_m.is_none() {
            let d = Vector3::from(step.direction);
            let all = candidates(source.nominal(), &state, &p, program.grip.distance);
            // Motions from the features, not a sweep of directions (each
            // that makes a contact also comes with the two presses after it).
            let motions = all.iter().filter(|c| c.press.is_none()).count();
            assert!(motions <= 16, "{program_file} step {i}: {motions} motions");
            assert!(all.len() <= 3 * motions, "{program_file} step {i}: {} candidates", all.len());
            let best = all
                .iter()
                .filter(|c| c.step.command == Command::Move && c.step.fixed_distance_m.is_none())
                .map(|c| {
                    let a = Vector3::from(c.step.direction).dot(&d).clamp(-1.0, 1.0).acos().to_degrees();
                    (a, c.step.max_distance_m)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((angle, reach)) = best {
                out.push((i, angle, reach + REACH_MARGIN >= step.min_distance_m));
            } else {
                out.push((i, 180.0, false));
            }
        }
        let (_, failure) = run_step(&mut pw, &program, i, &path.display().to_string(), &opts).expect("runs");
        assert!(failure.is_none(), "{program_file} step {i}: {failure:?}");
        if step.command == Command::Open {
            break;
        }
    }
    out
}

#[test]
fn the_taught_programs_guarded_moves_are_candidates_from_the_features() {
    for file in ["scenes/paper_block/program_a.json", "scenes/paper_block/program_b.json"] {
        let rows = compare(file);
        assert!(!rows.is_empty());
        for (i, angle, reach) in rows {
            // A slide toward an edge aims at its nearest point, a program at
            // where the demonstration went: within 15 degrees.
            assert!(angle <= 15.0, "{file} step {i}: nearest candidate {angle:.1} degrees off");
            assert!(reach, "{file} step {i}: no candidate reaches the program's minimal distance");
        }
    }
}

/// The end on a face, at `p`: its contact state as the observer gives it.
fn on_face(face: &str) -> dlonet::contact::ContactState {
    let s: dlonet::contact::ContactSituation =
        format!("E/G ∧ E/N ∧ V_E/{face}").parse().expect("a situation");
    s.end_state(dlonet::dlo::CableEnd::End).expect("an end state").clone()
}

#[test]
fn over_a_ramps_convex_top_edge_a_slide_follows_the_next_face() {
    let source = SceneSource::load(&root().join("scenes/paper_block/scene.toml")).expect("scene");
    let scene = source.nominal();
    // On the ramp F2 (15 degrees up in +x), 1 cm short of its top edge E23.
    let p = nalgebra::Point3::new(0.09, -0.02, 0.04 * 15f64.to_radians().tan());
    let all = candidates(scene, &on_face("F2"), &p, 0.12);
    let over: Vec<_> = all.iter().filter(|c| c.target.as_deref() == Some("F3")).collect();
    assert_eq!(over.len(), 1, "one slide over E23 onto F3: {over:?}");
    // Along F3's plane, level, toward the plateau.
    let d = Vector3::from(over[0].step.direction);
    assert!((d - Vector3::x()).norm() < 1e-6, "direction {d:?}");
    // On the plateau F3 every other edge is a box's square edge (90 degrees
    // of bend, a press rather than a slide) or a concave corner: only E23,
    // down the ramp, gets one.
    let q = nalgebra::Point3::new(0.15, -0.02, 0.0134);
    let on_f3 = candidates(scene, &on_face("F3"), &q, 0.12);
    let over: Vec<_> = on_f3.iter().filter(|c| c.target.as_deref() == Some("F2")).collect();
    assert_eq!(over.len(), 1, "{over:?}");
    let d = Vector3::from(over[0].step.direction);
    assert!(d.x < 0.0 && d.z < 0.0 && (d.z / d.x - 15f64.to_radians().tan()).abs() < 1e-3, "{d:?}");
    assert!(on_f3.iter().filter(|c| c.target.as_deref().is_some_and(|t| t.starts_with('F'))).count() == 1);
}

#[test]
fn a_move_reaches_as_far_as_the_farthest_particle_needs() {
    use dlonet::net::candidates::candidates_for;
    let source = SceneSource::load(&root().join("scenes/paper_block/scene.toml")).expect("scene");
    let scene = source.nominal();
    let near = nalgebra::Point3::new(0.15, 0.02, 0.0134);
    let far = nalgebra::Point3::new(0.15, -0.02, 0.0134);
    let reach = |points: &[nalgebra::Point3<f64>]| {
        candidates_for(scene, &on_face("F3"), points, 0.12)
            .into_iter()
            .find(|c| c.target.as_deref() == Some("E34") && c.press.is_none())
            .expect("a slide toward the wall's foot")
            .step
    };
    let (alone, both) = (reach(&[near]), reach(&[near, far]));
    // The direction is the first point's; the reach covers the second.
    assert_eq!(alone.direction, both.direction);
    assert!((both.max_distance_m - alone.max_distance_m - 0.04).abs() < 1.5e-3, "{alone:?} {both:?}");
}
