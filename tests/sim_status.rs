//! How a step ends and how it is split: adaptive sub-steps where a contact
//! is made or lost or starts to slip (when asked for), and the reported
//! statuses (converged, iteration limit, non-finite caught and rolled back).

mod common;

use common::{Convex, HalfSpace, Solids};
use dlonet::dlo::{CableEnd, Dlo, Grip};
use dlonet::sim::{
    step, EdgeCandidate, Environment, FreeSpace, FrictionState, Proximity, RodModel, RodState, StepOptions,
    StepStatus, Workspace,
};
use nalgebra::{Isometry3, Point3, Vector3};

fn model(mu: f64) -> RodModel {
    let dlo = Dlo {
        length: 0.3,
        radius: 0.0025,
        bending_stiffness: 0.004,
        mass_per_length: 0.04,
        friction: mu,
        segments: 30,
        rest_curvature: [0.0, 0.0],
    };
    // Gripped at V_S, the gripper's +x toward V_E: a horizontal cantilever.
    RodModel::new(&dlo, Grip { end: CableEnd::End, distance: 0.3 }).expect("valid")
}

/// Moves the gripper by `dz` in one `step` call of 1 mm increments.
fn lower<E: Environment>(env: &E, mu: f64, z0: f64, dz: f64) -> (usize, StepStatus, RodState) {
    let m = model(mu);
    let mut ws = Workspace::new();
    let opts = refining();
    let start = Isometry3::translation(0.0, 0.0, z0);
    let (mut state, hang) = RodState::new_hanging(&m, &start, &mut ws, &opts).expect("valid");
    assert_eq!(hang.status, StepStatus::Converged);
    let r =
        step(env, &m, &mut state, &mut ws, &Isometry3::translation(0.0, 0.0, z0 + dz), &opts).expect("valid");
    (r.increments, r.status, state)
}

/// Height above z = 0 at which the hanging cable's lowest point is 2 mm
/// clear of the floor (from a free-space solve).
fn clear_height() -> f64 {
    let m = model(0.3);
    let (hang, _) =
        RodState::new_hanging(&m, &Isometry3::identity(), &mut Workspace::new(), &StepOptions::default())
            .expect("valid");
    let low = hang.nodes.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
    -low + m.dlo.radius + 0.002
}

/// Options that refine increments at contact events (off by default).
fn refining() -> StepOptions {
    StepOptions { event_refinement: 2, ..StepOptions::default() }
}

#[test]
fn increments_are_refined_where_contact_is_made_or_lost() {
    // The hanging cable reaches the floor during a 4 mm move down from 2 mm
    // above it.
    let floor = Solids::floor();
    let z0 = clear_height();
    let (free, status, _) = lower(&FreeSpace, 0.3, z0, -0.004);
    assert_eq!((free, status), (4, StepStatus::Converged), "free space: one increment per mm");
    let (touch, status, state) = lower(&floor, 0.3, z0, -0.004);
    assert_eq!(status, StepStatus::Converged);
    let low = state.nodes.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
    assert!(
        !state.contacts.is_empty(),
        "the cable reached the floor: z0 {z0}, lowest {low}, {:?}",
        state.pose.translation
    );
    assert!(touch > free, "making contact refines the increments: {touch} vs {free}");
    // Lifting it off again: contact lost, refined again.
    let m = model(0.3);
    let mut ws = Workspace::new();
    let opts = refining();
    let mut s = state.clone();
    let up = Isometry3::translation(0.0, 0.0, z0 + 0.002);
    let r = step(&floor, &m, &mut s, &mut ws, &up, &opts).expect("valid");
    assert_eq!(r.status, StepStatus::Converged);
    assert!(s.contacts.is_empty(), "lifted off");
    assert!(r.increments > 6, "losing contact refines the increments: {}", r.increments);
}

#[test]
fn slip_onset_refines_the_increments() {
    // The cable lies straight on a floor that starts 25 mm from the clamp
    // (the gripper's sphere stays clear); at rest every contact sticks. A
    // 3 mm sideways drag makes the contacts near the gripper slip.
    let floor = Solids {
        pieces: vec![Convex {
            faces: vec![
                HalfSpace::new(Vector3::zeros(), Vector3::z()),
                HalfSpace::new(Vector3::new(0.025, 0.0, 0.0), -Vector3::x()),
            ],
        }],
    };
    let m = model(0.3);
    let mut ws = Workspace::new();
    let opts = refining();
    let pose = Isometry3::translation(0.0, 0.0, m.dlo.radius);
    let mut s = RodState::new_straight(&m, &pose).expect("valid");
    let r = step(&floor, &m, &mut s, &mut ws, &pose, &opts).expect("valid");
    assert_eq!(r.status, StepStatus::Converged);
    assert!(!s.contacts.is_empty() && s.contacts.iter().all(|c| c.friction == FrictionState::Stick));
    let drag = Isometry3::translation(0.0, 0.003, m.dlo.radius);
    let r = step(&floor, &m, &mut s, &mut ws, &drag, &opts).expect("valid");
    assert_eq!(r.status, StepStatus::Converged);
    assert!(s.contacts.iter().any(|c| c.friction == FrictionState::Slip), "{:?}", s.contacts);
    assert!(r.increments > 3, "slip onset refines: {}", r.increments);
}

#[test]
fn iteration_limit_is_reported_and_the_state_kept() {
    let m = model(0.0);
    let pose = Isometry3::identity();
    let mut state = RodState::new_straight(&m, &pose).expect("valid");
    let before = state.clone();
    let mut ws = Workspace::new();
    // From straight the cable needs five Newton iterations to reach 1e-12
    // of its weight; one (four at the smallest increment, the retry's
    // budget) cannot.
    let opts =
        StepOptions { max_iterations: 1, max_subdivisions: 0, tolerance: 1e-12, ..StepOptions::default() };
    let r = step(&FreeSpace, &m, &mut state, &mut ws, &pose, &opts).expect("valid");
    assert_eq!(r.status, StepStatus::IterationLimit);
    assert!(r.residual > opts.tolerance * m.force_scale);
    assert_eq!((r.increments, r.fraction), (0, 0.0));
    assert_eq!(
        (&state.nodes, &state.pose, &state.contacts),
        (&before.nodes, &before.pose, &before.contacts),
        "an unconverged increment is not committed"
    );
    // With enough iterations the same solve converges.
    let r = step(&FreeSpace, &m, &mut state, &mut ws, &pose, &StepOptions::default()).expect("valid");
    assert_eq!(r.status, StepStatus::Converged);
}

/// An environment whose surface is absurdly far inside every solid it
/// reports: its contact energy overflows to infinity.
struct Poison;

impl Environment for Poison {
    fn point_proximity(&self, p: &Point3<f64>, _: f64, out: &mut Vec<Proximity>) {
        if p.z < 0.01 {
            out.push(self.piece_proximity(0, p));
        }
    }
    fn piece_proximity(&self, _: usize, p: &Point3<f64>) -> Proximity {
        Proximity {
            piece: 0,
            surface_point: Point3::new(p.x, p.y, 1e300),
            normal: Vector3::z(),
            distance: if p.z < 0.01 { -1e300 } else { 1.0 },
            rounded: false,
            edge: Vector3::zeros(),
        }
    }
    fn edges_near(&self, _: &Point3<f64>, _: &Point3<f64>, _: f64, _: &mut Vec<EdgeCandidate>) {}
    fn contains_point(&self, _: &Point3<f64>) -> bool {
        false
    }
    fn clearance(&self, p: &Point3<f64>) -> f64 {
        p.z.max(0.0)
    }
}

#[test]
fn non_finite_numbers_are_caught_and_rolled_back() {
    let m = model(0.3);
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    // The cantilever sags by about 0.1 m: from 0.15 m up it hangs clear of
    // the poisoned layer z < 0.01, and moving down brings it there.
    let start = Isometry3::translation(0.0, 0.0, 0.15);
    let (mut state, _) = RodState::new_hanging(&m, &start, &mut ws, &opts).expect("valid");
    assert!(state.nodes.iter().all(|x| x.z > 0.02), "the start is clear of the poison");
    let before = state.clone();
    let r =
        step(&Poison, &m, &mut state, &mut ws, &Isometry3::translation(0.0, 0.0, 0.0), &opts).expect("valid");
    assert_eq!(r.status, StepStatus::NonFinite);
    assert!(r.fraction < 1.0);
    assert!(state.nodes.iter().chain(&r.nodes).all(|x| x.iter().all(|v| v.is_finite())), "no NaN escapes");
    assert!(r.elastic_energy.is_finite() && r.gravitational_energy.is_finite());
    // The state is the last converged increment, short of the target.
    assert_eq!(r.nodes, state.nodes);
    assert!(state.pose.translation.z < before.pose.translation.z && state.pose.translation.z > 0.0);
}

#[test]
fn turning_the_gripper_over_a_cable_lying_on_the_floor_is_no_snap() {
    // The 0.3 m cantilever, lowered until its end rests on the floor with
    // high friction (mu = 2); turning the gripper 10 degrees about z in 2
    // degree increments, the end sticks and lags its rigid motion by about
    // 0.28 m x 2 degrees = 9.8 mm per increment, more than max_node_jump,
    // yet the path is smooth: no increment may be halved or count as a
    // snap-through.
    let m = model(2.0);
    let floor = Solids::floor();
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let high = Isometry3::translation(0.0, 0.0, clear_height());
    let (mut state, hang) = RodState::new_hanging(&m, &high, &mut ws, &opts).expect("valid");
    assert_eq!(hang.status, StepStatus::Converged);
    let low = Isometry3::translation(0.0, 0.0, 0.02);
    let down = step(&floor, &m, &mut state, &mut ws, &low, &opts).expect("valid");
    assert_eq!(down.status, StepStatus::Converged);
    assert!(state.contacts.iter().any(|c| c.segment + 1 == m.segments()), "the end rests on the floor");
    let end = m.segments();
    let before = state.nodes[end];
    let turned = Isometry3::new(low.translation.vector, Vector3::z() * 10f64.to_radians());
    let coarse = StepOptions { max_rotation: 2f64.to_radians(), ..opts };
    let r = step(&floor, &m, &mut state, &mut ws, &turned, &coarse).expect("valid");
    assert_eq!(r.status, StepStatus::Converged);
    let rigid = turned.transform_point(&low.inverse_transform_point(&Point3::from(before))).coords;
    assert!(
        (state.nodes[end] - before).norm() < 0.1 * (rigid - before).norm(),
        "the end lags: moved {:.4} m of {:.4}",
        (state.nodes[end] - before).norm(),
        (rigid - before).norm()
    );
    // Five increments of 2 degrees, none halved as a jump, none a snap.
    assert_eq!((r.increments, r.snaps), (5, 0));
}

#[test]
fn a_force_scale_floor_survives_an_end_force_and_never_lowers_the_scale() {
    let m = model(0.3);
    let weight = m.dlo.mass_per_length * m.dlo.length * 9.81;
    assert!((m.force_scale - weight).abs() < 1e-12);
    let raised = m.clone().with_force_scale(2.0 * weight).expect("valid");
    assert!((raised.force_scale - 2.0 * weight).abs() < 1e-12);
    // Higher scale, stiffer contacts (they are proportional).
    assert!((raised.contact_stiffness / m.contact_stiffness - 2.0).abs() < 1e-12);
    let kept = m.clone().with_force_scale(0.5 * weight).expect("valid");
    assert!((kept.force_scale - weight).abs() < 1e-12, "a floor below the weight changes nothing");
    let loaded = raised.with_end_force(CableEnd::End, Vector3::new(0.0, 0.0, -0.1 * weight)).expect("valid");
    assert!((loaded.force_scale - 2.0 * weight).abs() < 1e-12, "the floor outlives a later end force");
    assert!(m.clone().with_force_scale(f64::NAN).is_err() && m.with_force_scale(0.0).is_err());
}

#[test]
fn a_settle_from_straight_is_no_path_and_a_rounding_turn_no_motion() {
    // The same pose composed two ways differs by rounding (1e-17 to 1e-14 rad
    // of turn: exec's start pose against the world's). Settling from straight to
    // that pose must leave nothing to extrapolate: the next increment's
    // predictor would otherwise replay the whole fall from straight.
    let m = model(0.3);
    let mut ws = Workspace::new();
    let opts = StepOptions::default();
    let pose = Isometry3::translation(0.0, 0.0, 0.5);
    let rounding =
        |k: f64| pose * nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, k * 1e-14));
    let mut state = RodState::new_straight(&m, &pose).expect("valid");
    let settle = step(&FreeSpace, &m, &mut state, &mut ws, &rounding(1.0), &opts).expect("valid");
    assert_eq!(settle.status, StepStatus::Converged);
    assert_eq!(settle.increments, 1);
    assert!(settle.iterations > 0);
    // The cable hangs: a solve at (almost) the same pose has nothing to do.
    let again = step(&FreeSpace, &m, &mut state, &mut ws, &rounding(2.0), &opts).expect("valid");
    assert_eq!(again.status, StepStatus::Converged);
    assert_eq!(again.iterations, 0, "{again:?}");
    // A real motion settled from straight is no path either: the next
    // micrometre from the hanging equilibrium is a linear response, one or
    // two Newton iterations, not a replay of the fall.
    let mut state = RodState::new_straight(&m, &pose).expect("valid");
    let micro = |k: f64| Isometry3::translation(k * 1e-6, 0.0, 0.5);
    let settle = step(&FreeSpace, &m, &mut state, &mut ws, &micro(1.0), &opts).expect("valid");
    assert_eq!(settle.status, StepStatus::Converged);
    let next = step(&FreeSpace, &m, &mut state, &mut ws, &micro(2.0), &opts).expect("valid");
    assert_eq!(next.status, StepStatus::Converged);
    assert!(next.iterations <= 2, "{next:?}");
}
