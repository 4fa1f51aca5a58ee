//! Bad simulator input: a clear error naming the field, or a reported step
//! status, never a panic.

mod common;

use common::Solids;
use dlonet::dlo::{CableEnd, Dlo, Grip};
use dlonet::sim::{step, RodModel, RodState, SimError, StepOptions, StepStatus, Workspace};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn cable() -> Dlo {
    Dlo {
        length: 0.4,
        radius: 0.0025,
        bending_stiffness: 0.004,
        mass_per_length: 0.04,
        friction: 0.3,
        segments: 40,
        rest_curvature: [0.0, 0.0],
    }
}

fn grip() -> Grip {
    Grip { end: CableEnd::End, distance: 0.1 }
}

fn field_of(e: &SimError) -> &'static str {
    match e {
        SimError::Dlo(d) => d.field,
        SimError::Input { field, .. } => field,
        SimError::StateMismatch { .. } => "state",
    }
}

#[test]
fn bad_cable_parameters_are_named() {
    let cases: Vec<(Dlo, &str)> = vec![
        (Dlo { length: f64::NAN, ..cable() }, "length"),
        (Dlo { length: 0.0, ..cable() }, "length"),
        (Dlo { length: -0.4, ..cable() }, "length"),
        (Dlo { bending_stiffness: -0.004, ..cable() }, "bending_stiffness"),
        (Dlo { bending_stiffness: f64::NAN, ..cable() }, "bending_stiffness"),
        (Dlo { bending_stiffness: f64::INFINITY, ..cable() }, "bending_stiffness"),
        (Dlo { mass_per_length: 0.0, ..cable() }, "mass_per_length"),
        (Dlo { radius: f64::NAN, ..cable() }, "radius"),
        (Dlo { friction: -0.1, ..cable() }, "friction"),
        (Dlo { friction: f64::NAN, ..cable() }, "friction"),
        (Dlo { segments: 1, ..cable() }, "segments"),
        (Dlo { segments: 0, ..cable() }, "segments"),
        (Dlo { rest_curvature: [f64::NAN, 0.0], ..cable() }, "rest_curvature"),
    ];
    for (dlo, field) in cases {
        let e = RodModel::new(&dlo, grip()).expect_err(field);
        assert_eq!(field_of(&e), field, "{e}");
        assert!(e.to_string().contains(field), "{e}");
    }
}

#[test]
fn grip_point_off_the_cable_is_an_error() {
    for d in [-0.01, 0.41, f64::NAN, f64::INFINITY] {
        let e =
            RodModel::new(&cable(), Grip { end: CableEnd::Start, distance: d }).expect_err("off the cable");
        assert_eq!(field_of(&e), "grip_distance", "{e}");
    }
    // The ends themselves are on the cable.
    for d in [0.0, 0.4] {
        RodModel::new(&cable(), Grip { end: CableEnd::Start, distance: d }).expect("an end is on the cable");
    }
}

#[test]
fn non_finite_poses_forces_and_options_are_errors() {
    let model = RodModel::new(&cable(), grip()).expect("valid");
    let bad_pose = Isometry3::from_parts(Translation3::new(f64::NAN, 0.0, 0.1), UnitQuaternion::identity());
    assert_eq!(field_of(&RodState::new_straight(&model, &bad_pose).expect_err("NaN pose")), "gripper_pose");
    let good = Isometry3::translation(0.0, 0.0, 0.1);
    let mut state = RodState::new_straight(&model, &good).expect("valid");
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let env = Solids::floor();
    assert!(step(&env, &model, &mut state, &mut ws, &bad_pose, &opts).is_err());
    let far = Isometry3::translation(1e300, 0.0, 0.1);
    assert!(step(&env, &model, &mut state, &mut ws, &far, &opts).is_err(), "a motion too long to split");
    for o in [
        StepOptions { max_translation: f64::NAN, ..StepOptions::default() },
        StepOptions { max_translation: 0.0, ..StepOptions::default() },
        StepOptions { tolerance: -1.0, ..StepOptions::default() },
        StepOptions { max_iterations: 0, ..StepOptions::default() },
        StepOptions { gripper_radius: f64::NAN, ..StepOptions::default() },
        StepOptions { gripper_radius: -0.01, ..StepOptions::default() },
        StepOptions { max_node_jump: 0.0, ..StepOptions::default() },
    ] {
        assert!(step(&env, &model, &mut state, &mut ws, &good, &o).is_err(), "{o:?}");
    }
    assert!(model.clone().with_end_force(CableEnd::End, Vector3::new(0.0, f64::NAN, 0.0)).is_err());
    // A state of another discretisation, or with a NaN node.
    let other = RodModel::new(&Dlo { segments: 20, ..cable() }, grip()).expect("valid");
    let mut wrong = RodState::new_straight(&other, &good).expect("valid");
    assert!(matches!(
        step(&env, &model, &mut wrong, &mut ws, &good, &opts),
        Err(SimError::StateMismatch { expected: 41, found: 21 })
    ));
    let mut poisoned = state.clone();
    poisoned.nodes[7].y = f64::NAN;
    assert_eq!(
        field_of(&step(&env, &model, &mut poisoned, &mut ws, &good, &opts).expect_err("NaN")),
        "nodes"
    );
    // Nothing above changed the state.
    let fresh = RodState::new_straight(&model, &good).expect("valid");
    assert_eq!((&state.nodes, &state.pose), (&fresh.nodes, &fresh.pose));
}

#[test]
fn gripper_pose_inside_a_solid_is_a_reported_status() {
    let model = RodModel::new(&cable(), grip()).expect("valid");
    let env = Solids::floor();
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let start = Isometry3::translation(0.0, 0.0, 0.1);
    let mut state = RodState::new_straight(&model, &start).expect("valid");
    let inside = Isometry3::translation(0.0, 0.0, -0.05);
    let r = step(&env, &model, &mut state, &mut ws, &inside, &opts).expect("valid input");
    assert_eq!(r.status, StepStatus::GripperCollision);
    // It stopped before the sphere (15 mm) reached the floor.
    assert!(r.fraction < 1.0 && state.pose.translation.z >= 0.015, "{:?}", state.pose.translation);
    assert!(state.nodes.iter().all(|x| x.iter().all(|v| v.is_finite())));
    // Starting inside: nothing is moved.
    let mut buried = RodState::new_straight(&model, &inside).expect("valid");
    let before = buried.clone();
    let r = step(&env, &model, &mut buried, &mut ws, &inside, &opts).expect("valid input");
    assert_eq!(r.status, StepStatus::GripperCollision);
    assert_eq!(r.increments, 0);
    assert_eq!((&buried.nodes, &buried.pose), (&before.nodes, &before.pose));
}
