//! Perturbation sampling: level 0 is the nominal world, the sample
//! statistics of many seeds match DESIGN §6's model (the numbers written
//! here from DESIGN, not read from the scene), the perturbed scene is the
//! nominal one moved rigidly about the scene file's origin (checked with a
//! rotation formula written here), and a seed is one world, on any thread.

use std::path::{Path, PathBuf};

use dlonet::dlo::{CableEnd, Grip};
use dlonet::exec::{PerturbError, Perturbation, SceneSource};
use dlonet::scene::Scene;
use dlonet::sim::{RodModel, World};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

fn paper_block() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml")
}

/// DESIGN §6 level 1, in SI units.
const TRANSLATION_SD: [f64; 3] = [0.003, 0.003, 0.001];
const ROTATION_SD_DEG: [f64; 3] = [1.0, 1.0, 2.0];
const REST_CURVATURE_SD: f64 = 2.0;
const EI_LOG_SIGMA: f64 = 0.2;
const FRICTION_RANGE: [f64; 2] = [0.2, 0.5];
const NOMINAL_FRICTION: f64 = 0.3;
const GRIP_SD: f64 = 0.002;
const GRIP_ANGLE_SD_DEG: f64 = 3.0;

/// Mean and mean square of a sample.
fn moments(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    (v.iter().sum::<f64>() / n, v.iter().map(|x| x * x).sum::<f64>() / n)
}

/// A zero-mean normal sample of standard deviation `sd`: the mean within
/// 4.5 standard errors, the mean square within 4.5 of its standard errors
/// (sd^2 sqrt(2 / n)).
fn assert_normal(what: &str, v: &[f64], sd: f64) {
    let n = v.len() as f64;
    let (m, ms) = moments(v);
    assert!(m.abs() < 4.5 * sd / n.sqrt(), "{what}: mean {m} for sd {sd}");
    assert!((ms / (sd * sd) - 1.0).abs() < 4.5 * (2.0 / n).sqrt(), "{what}: mean square {ms} for sd {sd}");
}

fn samples(source: &SceneSource, level: f64, n: u64) -> Vec<Perturbation> {
    (0..n).map(|seed| source.sample(level, seed).expect("level is valid")).collect()
}

#[test]
fn the_scene_carries_the_design_model() {
    // The sampler reads the scene's model; make sure it is DESIGN §6's, so
    // that the statistics below test the sampler against DESIGN.
    let s = SceneSource::load(&paper_block()).expect("paper_block loads");
    let u = s.nominal().uncertainty();
    assert_eq!(u.environment.translation_sd, TRANSLATION_SD);
    assert_eq!(u.environment.rotation_sd_deg, ROTATION_SD_DEG);
    assert_eq!(u.rest_curvature_sd, REST_CURVATURE_SD);
    assert_eq!(u.bending_stiffness_log_sigma, EI_LOG_SIGMA);
    assert_eq!(u.friction_range, FRICTION_RANGE);
    assert_eq!(u.grip_distance_sd, GRIP_SD);
    assert_eq!(u.grip_angle_sd_deg, GRIP_ANGLE_SD_DEG);
    assert_eq!(s.nominal().cable().friction, NOMINAL_FRICTION);
}

#[test]
fn sample_statistics_match_the_model() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let n = 20_000;
    for level in [1.0, 2.0] {
        let p = samples(&source, level, n);
        for i in 0..3 {
            let t: Vec<f64> = p.iter().map(|p| p.environment_translation[i]).collect();
            assert_normal(&format!("translation {i} at {level}"), &t, level * TRANSLATION_SD[i]);
            // The rotation read back from the isometry the world is built with.
            let r: Vec<f64> = p.iter().map(|p| p.environment().rotation.scaled_axis()[i]).collect();
            assert_normal(&format!("rotation {i} at {level}"), &r, level * ROTATION_SD_DEG[i].to_radians());
            let t2: Vec<f64> = p.iter().map(|p| p.environment().translation.vector[i]).collect();
            assert_eq!(t, t2);
        }
        // Rest curvature: |kappa| ~ N(0, sd) in a uniform direction, so
        // E|kappa|^2 = sd^2 and each component carries half of it.
        let k0: Vec<f64> = p.iter().map(|p| p.rest_curvature_offset[0]).collect();
        let k1: Vec<f64> = p.iter().map(|p| p.rest_curvature_offset[1]).collect();
        let sd = level * REST_CURVATURE_SD;
        assert_normal(&format!("rest curvature x at {level}"), &k0, sd / 2f64.sqrt());
        assert_normal(&format!("rest curvature y at {level}"), &k1, sd / 2f64.sqrt());
        let ei: Vec<f64> = p.iter().map(|p| p.bending_stiffness_factor.ln()).collect();
        assert_normal(&format!("ln EI factor at {level}"), &ei, level * EI_LOG_SIGMA);
        let g: Vec<f64> = p.iter().map(|p| p.grip_distance_offset).collect();
        assert_normal(&format!("grip distance at {level}"), &g, level * GRIP_SD);
        // The grip tilt: a rotation about an axis normal to the gripper's x,
        // of angle N(0, sd): components y, z each with half the variance.
        assert!(p.iter().all(|p| p.grip_tilt[0] == 0.0));
        let sd = level * GRIP_ANGLE_SD_DEG.to_radians();
        for i in 1..3 {
            let c: Vec<f64> = p.iter().map(|p| p.grip_tilt[i]).collect();
            assert_normal(&format!("grip tilt {i} at {level}"), &c, sd / 2f64.sqrt());
        }
        let angle: Vec<f64> = p.iter().map(|p| p.hold().angle()).collect();
        let (_, ms) = moments(&angle);
        assert!((ms / (sd * sd) - 1.0).abs() < 4.5 * (2.0 / n as f64).sqrt(), "grip angle mean square {ms}");
        // Friction uniform on [mu0 + X (lo - mu0), mu0 + X (hi - mu0)].
        let (lo, hi) = (
            NOMINAL_FRICTION + level * (FRICTION_RANGE[0] - NOMINAL_FRICTION),
            NOMINAL_FRICTION + level * (FRICTION_RANGE[1] - NOMINAL_FRICTION),
        );
        let mu: Vec<f64> = p.iter().map(|p| p.friction).collect();
        assert!(mu.iter().all(|&m| (lo..=hi).contains(&m)), "mu outside [{lo}, {hi}]");
        let w = hi - lo;
        let centred: Vec<f64> = mu.iter().map(|m| m - (lo + hi) / 2.0).collect();
        let (m, ms) = moments(&centred);
        let var = w * w / 12.0;
        assert!(m.abs() < 4.5 * (var / n as f64).sqrt(), "mu mean off by {m}");
        // A uniform's square about its centre has variance w^4/80 - (w^2/12)^2.
        let sd_ms = (w.powi(4) / 80.0 - var * var).sqrt() / (n as f64).sqrt();
        assert!((ms - var).abs() < 4.5 * sd_ms, "mu variance {ms} vs {var}");
        assert!(mu.iter().any(|&m| m < lo + 0.01 * w) && mu.iter().any(|&m| m > hi - 0.01 * w));
    }
}

#[test]
fn draws_are_independent_across_quantities_and_seeds() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let p = samples(&source, 1.0, 20_000);
    let z = |f: &dyn Fn(&Perturbation) -> f64| -> Vec<f64> {
        let v: Vec<f64> = p.iter().map(f).collect();
        let (m, ms) = moments(&v);
        let sd = (ms - m * m).sqrt();
        v.iter().map(|x| (x - m) / sd).collect()
    };
    let corr = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / a.len() as f64;
    let tx = z(&|p| p.environment_translation[0]);
    let ty = z(&|p| p.environment_translation[1]);
    let ei = z(&|p| p.bending_stiffness_factor.ln());
    let mu = z(&|p| p.friction);
    let limit = 4.5 / (p.len() as f64).sqrt();
    assert!(corr(&tx, &ty).abs() < limit);
    assert!(corr(&ei, &mu).abs() < limit);
    // Neighbouring seeds are not related.
    assert!(corr(&tx[1..], &tx[..tx.len() - 1]).abs() < limit);
}

#[test]
fn level_zero_is_the_nominal_world() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let nominal = Scene::load(&paper_block()).expect("paper_block loads");
    for seed in [0, 1, 12345] {
        let p = source.sample(0.0, seed).expect("level 0");
        assert_eq!(p, Perturbation::nominal(NOMINAL_FRICTION, seed), "seed {seed}");
        let t = nominal.task("B").expect("task B");
        let mut pw = source.perturbed_world(t.grip, &t.start, 0.0, seed).expect("world");
        assert_eq!(&pw.world.model.dlo, nominal.cable());
        assert_eq!(pw.world.model.grip, t.grip);
        assert_eq!(pw.hold.angle(), 0.0);
        for (a, b) in pw.world.env.vertices().iter().zip(nominal.vertices()) {
            assert_eq!((a.name.as_str(), a.position), (b.name.as_str(), b.position));
        }
        // The same cable settled at the same pose as the scripted paper test does it.
        let model = RodModel::new(nominal.cable(), t.grip).expect("cable");
        let mut direct =
            World::new(Scene::load(&paper_block()).expect("loads"), model, &t.start).expect("world");
        direct.move_to(&t.start).expect("settle");
        pw.settle().expect("settle");
        assert_eq!(pw.world.state.nodes, direct.state.nodes);
        assert_eq!(pw.gripper_pose(), t.start);
    }
}

/// Rotation of `v` about the unit axis of `r` by |r| (Rodrigues), written
/// out here as the reference for the scene's rigid motion.
fn rodrigues(r: [f64; 3], v: Vector3<f64>) -> Vector3<f64> {
    let r = Vector3::from(r);
    let a = r.norm();
    if a == 0.0 {
        return v;
    }
    let k = r / a;
    v * a.cos() + k.cross(&v) * a.sin() + k * k.dot(&v) * (1.0 - a.cos())
}

#[test]
fn the_environment_moves_rigidly_about_the_scene_origin() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let nominal = source.nominal();
    let t = nominal.task("A").expect("task A");
    for seed in [3, 4] {
        let pw = source.perturbed_world(t.grip, &t.start, 2.0, seed).expect("world");
        let p = &pw.perturbation;
        assert!(Vector3::from(p.environment_rotation).norm() > 1e-3);
        let moved = |x: Point3<f64>| {
            rodrigues(p.environment_rotation, x.coords) + Vector3::from(p.environment_translation)
        };
        for name in ["V148", "V234", "V5_16_17"] {
            let (Some(a), Some(b)) = (pw.world.env.vertex_by_name(name), nominal.vertex_by_name(name)) else {
                panic!("{name} in both scenes");
            };
            let got = pw.world.env.vertices()[a].position.coords;
            let want = moved(nominal.vertices()[b].position);
            assert!((got - want).norm() < 1e-9, "{name}: {got} vs {want}");
        }
        let (ha, hb) = (&pw.world.env.holes()[0], &nominal.holes()[0]);
        assert!((ha.center.coords - moved(hb.center)).norm() < 1e-9);
        assert!(
            (ha.axis.into_inner() - rodrigues(p.environment_rotation, hb.axis.into_inner())).norm() < 1e-12
        );
        // The world's task poses move with the scene, but the robot commands
        // the nominal ones: the gripper is where it was told.
        let g = pw.gripper_pose();
        assert_eq!(g.translation, t.start.translation);
        assert!(g.rotation.angle_to(&t.start.rotation) < 1e-12);
    }
}

#[test]
fn the_cable_and_grip_carry_the_perturbation() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let nominal = source.nominal();
    let t = nominal.task("B").expect("task B");
    let pw = source.perturbed_world(t.grip, &t.start, 1.0, 7).expect("world");
    let p = &pw.perturbation;
    let c = &pw.world.model.dlo;
    assert_eq!(c.bending_stiffness, nominal.cable().bending_stiffness * p.bending_stiffness_factor);
    assert_eq!(c.friction, p.friction);
    assert_eq!(c.rest_curvature, p.rest_curvature_offset); // nominal is straight
    assert_eq!(
        pw.world.model.grip,
        Grip { end: CableEnd::End, distance: t.grip.distance + p.grip_distance_offset }
    );
    // The clamped section's tangent leaves the gripper's x by the tilt angle.
    let tilt = Vector3::from(p.grip_tilt).norm();
    let cable_x = pw.world.state.pose.rotation * Vector3::x();
    let gripper_x = t.start.rotation * Vector3::x();
    assert!((cable_x.angle(&gripper_x) - tilt).abs() < 1e-9);
    let straight =
        pw.world.state.nodes[pw.world.model.segments()] - pw.world.state.nodes[pw.world.model.grip_node];
    assert!((straight.normalize() - cable_x).norm() < 1e-9, "the cable starts straight along the clamp");
}

#[test]
fn levels_scale_the_same_draws() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    for seed in 0..20 {
        let (a, b) = (source.sample(1.0, seed).expect("1"), source.sample(2.0, seed).expect("2"));
        for i in 0..3 {
            assert!((b.environment_translation[i] - 2.0 * a.environment_translation[i]).abs() < 1e-15);
            assert!((b.environment_rotation[i] - 2.0 * a.environment_rotation[i]).abs() < 1e-15);
        }
        assert!((b.bending_stiffness_factor.ln() - 2.0 * a.bending_stiffness_factor.ln()).abs() < 1e-12);
        assert!((b.friction - NOMINAL_FRICTION - 2.0 * (a.friction - NOMINAL_FRICTION)).abs() < 1e-12);
    }
}

#[test]
fn a_seed_is_one_world_on_any_thread() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    let sequential = samples(&source, 1.5, 200);
    let parallel: Vec<Perturbation> =
        (0..200u64).into_par_iter().map(|seed| source.sample(1.5, seed).expect("level")).collect();
    assert_eq!(sequential, parallel);
    assert_ne!(sequential[0], sequential[1]);
    let t = source.nominal().task("A").expect("task A");
    let settle = |seed| {
        let mut w = source.perturbed_world(t.grip, &t.start, 1.0, seed).expect("world");
        w.settle().expect("settle");
        w.world.state.nodes
    };
    let (a, b, c) = (settle(5), settle(5), settle(6));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn a_bad_level_is_refused() {
    let source = SceneSource::load(&paper_block()).expect("paper_block loads");
    for level in [-0.5, f64::NAN, f64::INFINITY] {
        assert!(matches!(source.sample(level, 0), Err(PerturbError::Level(_))), "level {level}");
    }
    // Beyond the model's own range: three standard deviations of the 3°
    // grip angle pass a quarter turn at level 10.
    let (max, _) = source.max_level();
    assert!((max - 90.0 / (3.0 * 3.0)).abs() < 1e-12, "{max}");
    assert!(source.sample(max, 0).is_ok());
    match source.sample(1e9, 0) {
        Err(e @ PerturbError::LevelTooHigh { .. }) => assert!(e.to_string().contains("quarter turn"), "{e}"),
        other => panic!("expected too high a level, got {other:?}"),
    }
}
