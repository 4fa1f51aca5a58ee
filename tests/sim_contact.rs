//! The simulator with contact and friction against independent references
//! written here: Coulomb's law on an incline, beam theory and the elastica
//! for a tip pushed onto a face, mirror symmetry of a drape, and path
//! independence without friction. Every step of every test passes the
//! shared checker (penetration at most 2 % of the radius, segment lengths
//! within 0.1 %), measured against half-spaces built from the scene's
//! polygons rather than through parry.

mod common;

use std::path::Path;

use common::{check_step, elastica_inclined, elastica_with_shear, Solids};
use dlonet::dlo::{CableEnd, Dlo, Grip, GRAVITY};
use dlonet::scene::{Scene, SceneSpec};
use dlonet::sim::{step, Contact, FrictionState, RodModel, RodState, StepOptions, StepReport, Workspace};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A scene of the given solids (TOML `[[solids]]` tables) and a cable table.
fn scene(solids: &str) -> Scene {
    let text = format!(
        "name = \"test\"\n{solids}\n[cable]\nlength = 0.4\nradius = 0.0025\nbending_stiffness = 0.004\n\
         mass_per_length = 0.04\nfriction = 0.3\n"
    );
    let spec = SceneSpec::parse(&text, "test.toml").expect("valid TOML");
    Scene::build(&spec, &text, "test.toml", Path::new("."), &Isometry3::identity()).expect("valid scene")
}

fn cable(length: f64, ei: f64, mu: f64, n: usize) -> Dlo {
    Dlo {
        length,
        radius: 0.0025,
        bending_stiffness: ei,
        mass_per_length: 0.04,
        friction: mu,
        segments: n,
        rest_curvature: [0.0, 0.0],
    }
}

fn pose(p: Vector3<f64>, r: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), r)
}

/// Runs the gripper through `targets` one `step` each, checking every step.
fn drive(
    scene: &Scene,
    solids: &Solids,
    model: &RodModel,
    state: &mut RodState,
    opts: &StepOptions,
    targets: impl IntoIterator<Item = Isometry3<f64>>,
    label: &str,
) -> StepReport {
    let mut ws = Workspace::new();
    let mut last = None;
    for (k, t) in targets.into_iter().enumerate() {
        let r = step(scene, model, state, &mut ws, &t, opts).expect("valid input");
        check_step(solids, model, &r, &format!("{label} step {k}"));
        last = Some(r);
    }
    last.expect("at least one target")
}

/// A cable lying across an incline of angle theta along its contour line,
/// clamped at one end just off the incline's edge. Below the friction angle
/// every contact sticks and the cable stays put; above it the cable slides
/// down-slope until its bending stiffness balances what friction cannot
/// hold: q g (sin theta - mu cos theta) per length on the supported part
/// (the full q g sin theta on the short free span at the clamp). Reference:
/// the in-plane elastica under that load. The reference takes friction as
/// purely up-slope; in the simulation it opposes each point's displacement,
/// which also has a component toward the clamp (of relative size slope / 2),
/// so friction tensions the cable and stiffens it by a fraction of order
/// T L^2 / EI. With EI = 0.002 that was 1-2 % at 7-13 % deflection; with
/// EI = 0.01 the deflections are 1.3-2.6 % of L and the effect is ~0.1 %.
#[test]
fn cable_on_an_incline_sticks_below_the_friction_angle_and_slides_above() {
    let (mu, ei, l, n) = (0.3f64, 0.01, 0.4, 50);
    let r = 0.0025;
    let q = 0.04 * GRAVITY;
    // The incline starts 2.5 segments from the clamp, between two nodes (so
    // that the supported length is the same in the model and the
    // reference), and the gripper's 15 mm sphere stays clear of it.
    let edge = 2.5 * l / n as f64;
    // 0.99 and 1.01: the friction's smoothing and lagging move the
    // threshold by less than 1 % of mu.
    for ratio in [0.5f64, 0.85, 0.99, 1.01, 1.15, 1.3] {
        let theta = (ratio * mu).atan();
        let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), theta);
        let normal = rot * Vector3::z();
        let up = rot * Vector3::y();
        let half = Vector3::new(0.25, 0.25, 0.01);
        let centre = Vector3::x() * (edge + half.x) - normal * half.z;
        let sc = scene(&format!(
            "[[solids]]\nkind = \"box\"\ncenter = [{}, {}, {}]\nhalf_extents = [{}, {}, {}]\nrpy_deg = [{}, 0, 0]\n",
            centre.x,
            centre.y,
            centre.z,
            half.x,
            half.y,
            half.z,
            theta.to_degrees()
        ));
        let solids = Solids::from_scene(&sc);
        let model =
            RodModel::new(&cable(l, ei, mu, n), Grip { end: CableEnd::End, distance: l }).expect("valid");
        let grip = pose(normal * r, rot);
        let mut state = RodState::new_straight(&model, &grip).expect("valid");
        let start = state.nodes.clone();
        let opts = StepOptions::default();
        // Two static solves at the same pose: the second must not move it.
        let first = drive(&sc, &solids, &model, &mut state, &opts, [grip], "incline");
        let second = drive(&sc, &solids, &model, &mut state, &opts, [grip], "incline again");
        let tip = |nodes: &[Vector3<f64>]| nodes[n] - start[n];
        let d = tip(&second.nodes);
        assert!((tip(&first.nodes) - d).norm() < 1e-6, "a second solve moved the cable");
        let (along, down) = (d.dot(&Vector3::x()), -d.dot(&up));
        // Contacts whose friction force has reached the Coulomb limit.
        // Contacts away from the free span at the clamp (the first support
        // also carries part of the span's weight and may slip by a fraction of
        // a micrometre), slipping or with friction at the Coulomb limit.
        let far = |c: &&Contact| c.segment as f64 * l / n as f64 > edge + 0.02;
        let at_limit = |r: &StepReport| {
            r.contacts
                .iter()
                .filter(far)
                .filter(|c| c.friction_force.norm() >= (1.0 - 1e-6) * mu * c.normal_force)
                .count()
        };
        let slipping =
            first.contacts.iter().filter(far).filter(|c| c.friction == FrictionState::Slip).count();
        eprintln!(
            "tan/mu {ratio}: tip moved {:.3e} m down-slope, {:.3e} m along; {} contacts, {slipping} slipping, {} at mu N",
            down,
            along,
            second.contacts.len(),
            at_limit(&second)
        );
        if ratio < 1.0 {
            // Sticking: only the stick springs' compliance, well under 1 %
            // of a radius (sliding moves it millimetres).
            assert!(d.norm() < 0.01 * r, "stick: tip moved {d:?}");
            assert_eq!((slipping, at_limit(&second)), (0, 0), "stick: contacts slip");
        } else if ratio < 1.05 {
            // Just past the friction angle the supported part slides (too
            // little load for the elastica comparison to be meaningful).
            assert!(slipping > 0 && at_limit(&second) >= 2 * n / 5, "{slipping} slipping at {ratio}");
            assert!(down > 0.01 * r, "past the friction angle the cable slides: {down}");
        } else {
            let w_on = q * (theta.sin() - mu * theta.cos());
            let w_off = q * theta.sin();
            let shear = |s: f64| w_on * (l - s.max(edge)) + w_off * (edge - s).max(0.0);
            let reference = elastica_with_shear(l, ei, 1.05 * shear(0.0) * l / ei, &shear);
            let (rx, rz) = reference.tip;
            let err_down = (down + rz) / -rz;
            let err_along = (along - (rx - l)) / -rz;
            eprintln!(
                "  reference {:.4e} down, {:.3e} along: errors {err_down:.2e}, {err_along:.2e}",
                -rz,
                rx - l
            );
            assert!(err_down.abs() < 0.005 && err_along.abs() < 0.005, "slide vs elastica");
            // Where the cable moved, friction is at its limit.
            assert!(slipping > 0 && at_limit(&second) >= 2 * n / 5, "{slipping} slipping");
        }
    }
}

/// The gripper holds a cable 6 cm from its free end, the end resting on a
/// face, and moves 5 mm perpendicularly toward the face: the end, sliding
/// without friction, presses on the face with the force of a cantilever
/// whose tip is displaced by 5 mm.
///
/// The clamp is inclined at 20 degrees to the face. Held parallel to the
/// face, the cable could not touch it with its end: a cantilever whose tip
/// is pushed back lies between its clamp and its tip nearer the face's plane
/// than the tip, so the clamp would sit 2.5 mm below the face's plane and
/// the cable would rest on the face's boundary edge instead (and the
/// gripper's 15 mm sphere must stay clear of the face anyway).
///
/// Reference: the large-deflection elastica clamped at -20 degrees with a
/// vertical tip force (frictionless contact on a horizontal face) and the
/// cable's weight, the force found by bisection on the tip height; and beam
/// theory, P = 3 EI d / (L^3 cos^2 phi) + 3 q L / 8 (the cable-normal
/// deflection is d / cos phi), which is 3 EI d / L^3 for phi -> 0.
#[test]
fn free_end_pushed_onto_a_face_presses_as_the_elastica_says() {
    let (l_free, d, ei, r) = (0.06, 0.005, 0.004, 0.0025);
    let phi = 20f64.to_radians();
    let q = 0.04 * GRAVITY;
    // A floor; the gripper starts with the straight cable's end resting on it.
    let sc =
        scene("[[solids]]\nkind = \"box\"\ncenter = [0.0, 0.0, -0.01]\nhalf_extents = [0.2, 0.1, 0.01]\n");
    let solids = Solids::from_scene(&sc);
    let dlo = cable(0.1, ei, 0.0, 50);
    let model = RodModel::new(&dlo, Grip { end: CableEnd::End, distance: l_free }).expect("valid");
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi);
    let z0 = r + l_free * phi.sin();
    let at = |z: f64| pose(Vector3::new(0.0, 0.0, z), rot);
    let mut state = RodState::new_straight(&model, &at(z0)).expect("valid");
    let opts = StepOptions::default();
    let targets = (0..=5).map(|k| at(z0 - d * k as f64 / 5.0));
    let report = drive(&sc, &solids, &model, &mut state, &opts, targets, "push");
    let tip = report.nodes[50];
    let force: f64 = report.contacts.iter().map(|c| c.normal_force).sum();
    assert!(report.contacts.iter().all(|c| c.segment == 49 && c.t == 1.0), "only the end touches");

    // The elastica: clamp at the origin inclined at -phi, the tip
    // L sin(phi) - d below it; bisection on the upward tip force P.
    let target = -(l_free * phi.sin() - d);
    let height = |p: f64| {
        let shear = |s: f64| q * (l_free - s) - p;
        elastica_inclined(l_free, ei, -phi, 1.05 * (q * l_free + p) * l_free / ei + 1.0, &shear).tip.1
    };
    let (mut lo, mut hi) = (0.0, 10.0 * 3.0 * ei * d / l_free.powi(3));
    assert!(height(lo) < target && height(hi) > target, "bracket");
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if height(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let reference = 0.5 * (lo + hi);
    let beam = 3.0 * ei * d / (l_free.powi(3) * phi.cos().powi(2)) + 3.0 * q * l_free / 8.0;
    eprintln!(
        "push: force {force:.5} N, elastica {reference:.5} N ({:+.2} %), beam theory {beam:.5} N ({:+.2} %); \
         tip at x {:.5}, z {:.6}",
        100.0 * (force / reference - 1.0),
        100.0 * (force / beam - 1.0),
        tip.x,
        tip.z
    );
    assert!((force / reference - 1.0).abs() < 0.03, "force {force} vs elastica {reference}");
    // Beam theory leaves out the tip force's axial part P sin(phi), which
    // compresses the cable and softens it by a few per cent.
    assert!((force / beam - 1.0).abs() < 0.07, "force {force} vs beam theory {beam}");
    // The end rests on the face, and the gripper's force sensor feels the
    // push: the cable pushes the gripper up (gripper z is tilted by phi).
    assert!((tip.z - r).abs() < 0.02 * r, "tip height {}", tip.z);
    assert!((rot * report.wrench.force).z > 0.0);
}

/// A cable gripped at mid-length over the middle of a block, lowered until
/// both halves drape over the block's two parallel top edges (the gripper's
/// 15 mm sphere cannot sit on an edge, so the one-edge drape is realised as
/// its mirror pair), with friction: at every step the two halves must be
/// mirror images, node for node.
#[test]
fn cable_draped_over_an_edge_stays_symmetric() {
    let sc =
        scene("[[solids]]\nkind = \"box\"\ncenter = [0.0, 0.0, -0.05]\nhalf_extents = [0.1, 0.05, 0.05]\n");
    let solids = Solids::from_scene(&sc);
    let n = 50;
    let dlo = cable(0.4, 0.001, 0.3, n);
    let model = RodModel::new(&dlo, Grip { end: CableEnd::Start, distance: 0.2 }).expect("valid");
    assert_eq!(model.grip_node, n / 2);
    let at = |z: f64| pose(Vector3::new(0.0, 0.0, z), UnitQuaternion::identity());
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let (mut state, hang) = RodState::new_hanging(&model, &at(0.06), &mut ws, &opts).expect("valid");
    check_step(&solids, &model, &hang, "hanging");
    let mut touching = 0;
    for k in 1..=43 {
        let r = step(&sc, &model, &mut state, &mut ws, &at(0.06 - 0.001 * k as f64), &opts).expect("valid");
        check_step(&solids, &model, &r, &format!("drape step {k}"));
        let asym = (0..=n)
            .map(|i| {
                let (a, b) = (r.nodes[i], r.nodes[n - i]);
                Vector3::new(a.x + b.x, a.y - b.y, a.z - b.z).norm().max(a.y.abs())
            })
            .fold(0.0, f64::max);
        assert!(asym < 1e-6, "step {k}: asymmetry {asym:.3e} m");
        let side = |s: f64| -> f64 {
            r.contacts.iter().filter(|c| (c.surface_point.x * s) > 0.0).map(|c| c.normal_force).sum()
        };
        let (right, left) = (side(1.0), side(-1.0));
        assert!((right - left).abs() <= 1e-6 * (right + left) + 1e-12, "step {k}: {right} vs {left}");
        if right > 0.0 {
            touching += 1;
        }
    }
    eprintln!("drape: in contact over {touching} of 43 steps");
    assert!(touching > 10, "the cable must reach the edges");
}

/// Without friction the equilibrium does not depend on the path's
/// discretisation: the paper_block cable lowered onto the floor, pushed
/// toward the wall and along it, in 1 mm and in 0.5 mm increments.
#[test]
fn frictionless_final_state_does_not_depend_on_increment_size() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let sc = Scene::load(&path).expect("paper_block loads");
    let solids = Solids::from_scene(&sc);
    let task = sc.task("A").expect("task A");
    let dlo = Dlo { friction: 0.0, ..sc.cable().clone() };
    let model = RodModel::new(&dlo, task.grip).expect("valid");
    let start = task.start;
    let legs: [Vector3<f64>; 3] =
        [Vector3::new(0.0, 0.0, -0.025), Vector3::new(0.0, 0.015, 0.0), Vector3::new(0.02, 0.0, 0.0)];
    let run = |inc: f64| -> StepReport {
        let mut ws = Workspace::new();
        let opts = StepOptions { max_translation: inc, ..StepOptions::default() };
        let (mut state, hang) = RodState::new_hanging(&model, &start, &mut ws, &opts).expect("valid");
        check_step(&solids, &model, &hang, "hanging");
        let mut p = start.translation.vector;
        let mut targets = Vec::new();
        for leg in legs {
            let k = (leg.norm() / inc).round() as usize;
            for _ in 0..k {
                p += leg / k as f64;
                targets.push(pose(p, start.rotation));
            }
        }
        let r = drive(&sc, &solids, &model, &mut state, &opts, targets, &format!("{inc} m increments"));
        assert!(!r.contacts.is_empty(), "the cable touches the scene");
        r
    };
    let (a, b) = (run(1e-3), run(0.5e-3));
    let end = model.end_node(task.grip.end);
    let diff = (a.nodes[end] - b.nodes[end]).norm();
    let worst = a.nodes.iter().zip(&b.nodes).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    eprintln!(
        "path independence: tip differs by {diff:.3e} m, worst node {worst:.3e} m; {} and {} contacts",
        a.contacts.len(),
        b.contacts.len()
    );
    assert!(diff < 0.5e-3, "tip differs by {diff} m");
}
