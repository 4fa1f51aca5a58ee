//! Exploration (issue 14): the planar pose fit against hand-derived probe
//! points, the spiral's pitch, length and coverage against their closed
//! forms, the contact point located from a wrench against the point the
//! force was put at, the end located by the robot's noisy sensor against
//! where the world has it, and end-to-end trials on fixed seeds of
//! unguided_hole (alone and through the closed loop's hook) and of its
//! 30-degree rectangular-hole variant.

use std::path::Path;

use dlonet::exec::SceneSource;
use dlonet::explore::robot::contact_point;
use dlonet::explore::spiral::{distance_to_path, pitch_for, spiral_length, spiral_points};
use dlonet::explore::{explore, fit_pose, search_trial, EdgeProbe, Explorer, FitStatus, Search};
use dlonet::sim::Wrench;
use nalgebra::Vector3;

/// The square of half-width 0.04 m the probes lie on: its bottom edge
/// (outward normal -y) and right edge (+x), nominal.
fn bottom(point: [f64; 2]) -> EdgeProbe {
    EdgeProbe { point, line_point: [-0.04, -0.04], normal: [0.0, -1.0] }
}
fn right(point: [f64; 2]) -> EdgeProbe {
    EdgeProbe { point, line_point: [0.04, -0.04], normal: [1.0, 0.0] }
}

/// The square turned by 2 degrees and moved by (3, -2) mm: a point s along
/// the bottom edge, (s, -0.04), goes to (s c + 0.04 s2 + 0.003,
/// s s2 - 0.04 c - 0.002) with c = cos 2°, s2 = sin 2°; a point t along
/// the right edge, (0.04, t), to (0.04 c - t s2 + 0.003, 0.04 s2 + t c - 0.002).
fn exact_probes() -> Vec<EdgeProbe> {
    let (c, s2) = (2f64.to_radians().cos(), 2f64.to_radians().sin());
    let on_bottom = |s: f64| [s * c + 0.04 * s2 + 0.003, s * s2 - 0.04 * c - 0.002];
    let on_right = |t: f64| [0.04 * c - t * s2 + 0.003, 0.04 * s2 + t * c - 0.002];
    vec![bottom(on_bottom(0.02)), bottom(on_bottom(-0.012)), right(on_right(-0.024)), right(on_right(0.004))]
}

#[test]
fn fit_recovers_a_known_pose_from_exact_probes() {
    let f = fit_pose(&exact_probes(), 1e-4);
    assert_eq!(f.status, FitStatus::Explained);
    assert!((f.pose.x - 0.003).abs() < 1e-9, "{:?}", f.pose);
    assert!((f.pose.y + 0.002).abs() < 1e-9, "{:?}", f.pose);
    assert!((f.pose.yaw.to_degrees() - 2.0).abs() < 1e-7, "{:?}", f.pose);
    assert!(f.rms < 1e-9 && f.rejected.is_empty());
}

#[test]
fn fit_rejects_an_inconsistent_probe() {
    // A fifth probe, on the bottom edge at s = 0.035, found 5 mm off its
    // line (the end caught on something): dropped, the pose recovered.
    let mut probes = exact_probes();
    let (c, s2) = (2f64.to_radians().cos(), 2f64.to_radians().sin());
    let s = 0.035;
    probes.push(bottom([s * c + 0.04 * s2 + 0.003, s * s2 - 0.04 * c - 0.002 - 0.005]));
    let f = fit_pose(&probes, 0.0015);
    assert_eq!(f.status, FitStatus::Explained);
    assert_eq!(f.rejected, vec![4]);
    assert!((f.pose.x - 0.003).abs() < 1e-9 && (f.pose.y + 0.002).abs() < 1e-9, "{:?}", f.pose);
    // Its residual: 5 mm outward along the turned normal (0, -1).
    assert!((f.residuals[4] - 0.005 * c).abs() < 1e-4, "{:?}", f.residuals);
    // With four probes, one of them off by 5 mm: the one redundant
    // equation spreads it over all four (about 1.2 mm each), nothing tells
    // which to drop, and at a 0.5 mm tolerance the fit explains not all.
    let mut four = exact_probes();
    four[3].point[0] += 0.005;
    let f = fit_pose(&four, 0.0005);
    assert_eq!(f.status, FitStatus::Inconsistent, "{:?}", f.residuals);
    assert!(f.residuals.iter().all(|r| r.abs() > 0.0005), "{:?}", f.residuals);
}

#[test]
fn probes_on_parallel_edges_do_not_determine_a_pose() {
    let f = fit_pose(&[bottom([0.0, -0.04]), bottom([0.01, -0.04]), bottom([0.02, -0.04])], 0.0015);
    assert_eq!(f.status, FitStatus::Underdetermined);
}

#[test]
fn spiral_pitch_is_half_the_clearance() {
    // A 10 mm hole and a 5 mm cable leave 5 mm of clearance.
    assert!((pitch_for([0.01, 0.01], 0.0025).unwrap() - 0.0025).abs() < 1e-12);
    // 12 x 8 mm: the 8 mm side leaves 3 mm.
    assert!((pitch_for([0.012, 0.008], 0.0025).unwrap() - 0.0015).abs() < 1e-12);
    assert_eq!(pitch_for([0.004, 0.01], 0.0025), None);
}

#[test]
fn spiral_length_and_coverage() {
    let (pitch, r) = (0.0025, 0.024);
    let pts = spiral_points(pitch, r, 0.0005);
    let polyline: f64 =
        pts.windows(2).map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt()).sum();
    let exact = spiral_length(pitch, pts.last().map(|p| p[0].hypot(p[1])).unwrap());
    assert!((polyline - exact).abs() / exact < 0.01, "{polyline} vs {exact}");
    // pi R^2 / pitch: 0.72 m to 24 mm at 2.5 mm (NAVIGATION-NOTES).
    let area = std::f64::consts::PI * r * r / pitch;
    assert!((exact - area).abs() / area < 0.02, "{exact} vs {area}");
    // Every point of the disc inside the last arm is within pitch / 2 of
    // the path (plus the chords' sagitta).
    let mut worst: f64 = 0.0;
    for i in -40..=40 {
        for j in -40..=40 {
            let p = [i as f64 * 0.0005, j as f64 * 0.0005];
            if p[0].hypot(p[1]) < r - pitch {
                worst = worst.max(distance_to_path(&pts, p));
            }
        }
    }
    assert!(worst <= pitch / 2.0 + 1e-4, "{worst}");
}

#[test]
fn a_contact_is_located_from_its_wrench() {
    // A force f at p, the grip point at g: the sensor reads f and the
    // moment (p - g) x f on top of the free-hanging wrench.
    let g = Vector3::new(0.01, -0.02, 0.10);
    let p = Vector3::new(0.013, -0.024, 0.04);
    let free = Wrench { force: Vector3::new(0.0, 0.0, -0.16), torque: Vector3::new(0.003, -0.001, 0.0) };
    for f in [Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.3, -0.1, 0.8), Vector3::new(-0.2, 0.25, 0.5)] {
        let w = Wrench { force: free.force + f, torque: free.torque + (p - g).cross(&f) };
        let c = contact_point(&g, &w, &free, &Vector3::z(), 0.04).expect("a contact");
        assert!((c - p).norm() < 1e-12, "{c:?} vs {p:?} for {f:?}");
    }
    // A force along the plane locates nothing.
    let w = Wrench { force: free.force + Vector3::x(), torque: free.torque };
    assert_eq!(contact_point(&g, &w, &free, &Vector3::z(), 0.04), None);
}

#[test]
fn the_sensor_locates_where_the_end_hangs() {
    // Worlds of level 1 whose ends hang up to a centimetre off the nominal:
    // the shift the robot measures with its noisy wrench sensor against
    // the shift the world has.
    let source = SceneSource::load(Path::new("scenes/unguided_hole")).unwrap();
    let ex = Explorer::cached(&source, "insert").unwrap();
    let guard = ex.guard(&source);
    let task = ex.task().clone();
    let mut worst: f64 = 0.0;
    for seed in [11, 12, 13] {
        let mut pw = source.perturbed_world(task.grip, &task.start, 1.0, seed).unwrap();
        pw.settle().unwrap();
        let (tip, _) = pw.end_point(task.grip.end);
        let dev = tip.coords - pw.gripper_pose().translation.vector - ex.end_offset();
        let e = explore(&ex, &mut pw, &guard, 1.0);
        let shift = e.end_shift.expect("a first contact");
        // Pressing leans a bent end a little further: 10 % of its shift
        // plus the sensor's noise.
        let err = ((shift[0] - dev.x).powi(2) + (shift[1] - dev.y).powi(2)).sqrt();
        let allowed = 0.1 * dev.xy().norm() + 0.0005;
        assert!(err <= allowed, "seed {seed}: measured {shift:?}, true {dev:?}");
        worst = worst.max(err);
    }
    assert!(worst > 0.0, "a measurement without noise or error");
}

#[test]
fn exploration_inserts_on_fixed_seeds() {
    let source = SceneSource::load(Path::new("scenes/unguided_hole")).unwrap();
    for seed in [0, 3] {
        let r = search_trial(&source, "insert", 1.0, seed, Search::Explore).unwrap();
        assert!(r.success, "seed {seed}: {:?}", r.failure);
        let fit = r.fit.expect("a fit");
        // Within the local search's reach of the hole.
        assert!(fit.end_relative_mm < 6.0, "seed {seed}: {fit:?}");
    }
}

#[test]
fn the_closed_loop_explores_where_the_net_has_no_route() {
    let source = SceneSource::load(Path::new("scenes/unguided_hole")).unwrap();
    let scene = source.nominal();
    let net = dlonet::net::load(Path::new("nets/unguided_hole-insert.net.json"), Some(scene)).unwrap();
    let r = dlonet::navigate::closed_loop_explore(&source, &net, 1.0, 0).unwrap();
    assert_eq!(r.explored, Some(true));
    assert!(r.success, "{:?}", r.failure);
    // Without the hook the same trial has no route.
    let plain = dlonet::navigate::closed_loop(&source, &net, 1.0, 0).unwrap();
    assert_eq!(plain.failure.as_deref(), Some("no_route"));
}

#[test]
fn exploration_inserts_in_the_turned_rectangular_variant() {
    let source = SceneSource::load(Path::new("scenes/unguided_hole_rot30")).unwrap();
    for seed in [2, 3] {
        let r = search_trial(&source, "insert", 1.0, seed, Search::Explore).unwrap();
        assert!(r.success, "seed {seed}: {:?}", r.failure);
    }
}

/// With the world at (or near) the nominal one the end meets nothing on
/// its way down: it is in the hole, and the spiral's search pushes it on
/// to the goal's depth (it used to stop 5 mm in, short of the 10 mm goal,
/// and failed every trial below level 0.3).
#[test]
fn the_spiral_pushes_in_an_end_that_met_nothing_on_its_way_down() {
    let source = SceneSource::load(Path::new("scenes/unguided_hole")).unwrap();
    for (level, seed) in [(0.0, 0), (0.1, 5)] {
        let r = search_trial(&source, "insert", level, seed, Search::Spiral).unwrap();
        assert!(r.success, "level {level}, seed {seed}: {:?}", r.failure);
    }
}
