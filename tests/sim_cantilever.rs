//! The free rod against the planar elastica (an ODE shooting solution written
//! in tests/common): cantilevers under their own weight and under a tip load.

mod common;

use common::elastica;
use dlonet::dlo::{CableEnd, Dlo, Grip, GRAVITY};
use dlonet::sim::{step, FreeSpace, RodModel, RodState, StepOptions, StepReport, StepStatus, Workspace};
use nalgebra::{Isometry3, Vector3};

fn cable(length: f64, ei: f64, q: f64, n: usize) -> Dlo {
    Dlo {
        length,
        radius: 0.002,
        bending_stiffness: ei,
        mass_per_length: q,
        friction: 0.0,
        segments: n,
        rest_curvature: [0.0, 0.0],
    }
}

/// Clamp at the origin pointing +x (the grip at the start node, the
/// manipulated end V_E at the tip), solved from straight.
fn solve(dlo: &Dlo, tip_load: Option<f64>) -> (RodModel, StepReport) {
    let grip = Grip { end: CableEnd::End, distance: dlo.length };
    let mut model = RodModel::new(dlo, grip).expect("valid");
    if let Some(p) = tip_load {
        model = model.with_end_force(CableEnd::End, Vector3::new(0.0, 0.0, -p)).expect("finite");
    }
    assert_eq!(model.grip_node, 0);
    let pose = Isometry3::identity();
    let mut state = RodState::new_straight(&model, &pose).expect("valid");
    let mut ws = Workspace::new();
    let opts = StepOptions { max_iterations: 200, ..StepOptions::default() };
    let report = step(&FreeSpace, &model, &mut state, &mut ws, &pose, &opts).expect("valid input");
    assert_eq!(report.status, StepStatus::Converged, "{report:?}");
    assert!(report.residual <= 1e-6 * model.force_scale);
    assert!(report.max_strain < 1e-3, "strain {}", report.max_strain);
    assert!(report.nodes.iter().all(|x| x.y.abs() < 1e-12), "planar");
    (model, report)
}

fn tip_error(report: &StepReport, l: f64, ei: f64, q: f64, p: f64) -> (f64, f64) {
    let r = elastica(l, ei, q, p);
    let tip = report.nodes.last().expect("nodes");
    let err = ((tip.x - r.tip.0).powi(2) + (tip.z - r.tip.1).powi(2)).sqrt();
    (err, -r.tip.1)
}

#[test]
fn cantilever_under_own_weight_within_a_thousandth_of_the_elastica() {
    let (l, q) = (0.5, 0.05);
    for ei in [1.0, 0.01, 0.002] {
        let (_, report) = solve(&cable(l, ei, q, 50), None);
        let (err, deflection) = tip_error(&report, l, ei, q * GRAVITY, 0.0);
        eprintln!(
            "EI {ei}: deflection {deflection:.6} m, tip error {:.3e} ({:.4} %), {} iterations",
            err,
            100.0 * err / deflection,
            report.iterations
        );
        assert!(err < 1e-3 * deflection, "EI {ei}: tip error {err} of deflection {deflection}");
    }
}

#[test]
fn cantilever_error_shrinks_with_refinement() {
    let (l, q) = (0.5, 0.05);
    for ei in [0.01, 0.002] {
        let errs: Vec<f64> = [12, 25, 50, 100]
            .iter()
            .map(|&n| tip_error(&solve(&cable(l, ei, q, n), None).1, l, ei, q * GRAVITY, 0.0).0)
            .collect();
        eprintln!("EI {ei}: errors {errs:?}");
        for w in errs.windows(2) {
            assert!(w[1] < 0.5 * w[0], "EI {ei}: errors {errs:?} do not shrink");
        }
    }
}

#[test]
fn tip_loaded_weightless_cantilever_within_a_thousandth() {
    let (l, ei) = (0.5, 0.01);
    for load in [1.0, 5.0] {
        let p = load * ei / (l * l);
        let (_, report) = solve(&cable(l, ei, 1e-9, 50), Some(p));
        let (err, deflection) = tip_error(&report, l, ei, 1e-9 * GRAVITY, p);
        eprintln!(
            "PL^2/EI {load}: deflection {deflection:.6}, error {err:.3e}, {} iterations",
            report.iterations
        );
        assert!(err < 1e-3 * deflection, "load {load}: {err} vs {deflection}");
    }
}

#[test]
fn clamp_wrench_balances_the_loads() {
    let (l, ei, q) = (0.5, 0.01, 0.05);
    let (model, report) = solve(&cable(l, ei, q, 50), None);
    let weight = q * l * GRAVITY;
    // The cable pulls the gripper down by its weight (gripper frame = world).
    assert!((report.wrench.force - Vector3::new(0.0, 0.0, -weight)).norm() < 1e-6 * weight);
    // Its torque about the grip point is the weight's moment.
    let moment: f64 = model.node_masses.iter().zip(&report.nodes).map(|(m, x)| m * GRAVITY * x.x).sum();
    assert!(
        (report.wrench.torque.y - moment).abs() < 1e-6 * moment,
        "{} vs {moment}",
        report.wrench.torque.y
    );
    // And it matches the elastica's root moment to discretisation accuracy.
    let r = elastica(l, ei, q * GRAVITY, 0.0);
    let root = -ei * r.root_curvature;
    assert!((report.wrench.torque.y - root).abs() < 2e-3 * root, "{} vs {root}", report.wrench.torque.y);
}

#[test]
fn grip_in_the_middle_gives_two_symmetric_cantilevers() {
    // Gripped at mid-length, pointing +x: both halves are cantilevers of L/2.
    let dlo = cable(0.6, 0.004, 0.04, 100);
    let model = RodModel::new(&dlo, Grip { end: CableEnd::Start, distance: 0.3 }).expect("valid");
    let pose = Isometry3::identity();
    let mut state = RodState::new_straight(&model, &pose).expect("valid");
    let mut ws = Workspace::new();
    let report =
        step(&FreeSpace, &model, &mut state, &mut ws, &pose, &StepOptions::default()).expect("valid");
    assert_eq!(report.status, StepStatus::Converged);
    let r = elastica(0.3, 0.004, 0.04 * GRAVITY, 0.0);
    let (a, b) = (report.nodes[0], report.nodes[100]);
    // The gripper's +x points toward the manipulated end V_S = node 0.
    for (tip, sign) in [(a, 1.0), (b, -1.0)] {
        let err = ((sign * tip.x - r.tip.0).powi(2) + (tip.z - r.tip.1).powi(2)).sqrt();
        assert!(err < 1e-3 * -r.tip.1, "tip {tip:?} vs {:?}", r.tip);
    }
    assert!(report.wrench.torque.norm() < 1e-6 * 0.04 * GRAVITY, "balanced: {:?}", report.wrench.torque);
}
