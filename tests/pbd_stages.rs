//! The stages of teaching, each on its own: the contact runs (stage 2),
//! the pieces of motion (stage 3) and the program's rows (stage 4) on
//! traces made by hand, where what a person did is known by construction
//! (no simulator: the situations, forces and poses are written down), and
//! the trace (stage 1) on a hand-made path through the simulator.
//!
//! What each case checks is what the stage's documentation promises: a
//! touch is told by its duration and its force at any sample rate, a
//! flickering contact is made where it first appears, a pause is a rest
//! and never a piece, a transition the motion does not rely on or moves
//! through is no step.

use std::path::Path;

use dlonet::contact::{ContactSituation, StabilityParams, TransitionClass};
use dlonet::dlo::CableEnd;
use dlonet::pbd::pieces::{pieces, PieceSettings, Pieces};
use dlonet::pbd::runs::{contact_runs, ContactRuns, MistakeKind, RunSettings};
use dlonet::pbd::steps::{steps, Steps};
use dlonet::pbd::teach::world_for;
use dlonet::pbd::trace::{trace, Record, Trace, TraceError, STEP_M};
use dlonet::pbd::{Command, DemoSample, Demonstration};
use dlonet::scene::Scene;
use dlonet::sim::{RodModel, RodState, Wrench};
use dlonet::skills::{SimCounts, Slope};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn scene() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml")).expect("scene")
}

/// A stretch of a hand-made trace: a situation held `secs`, the gripper
/// moving by `shift` (linearly) meanwhile, with these contact forces.
#[derive(Clone, Copy)]
struct Seg {
    part: &'static str,
    secs: f64,
    shift: [f64; 3],
    end_force: f64,
    body_force: f64,
}

fn seg(part: &'static str, secs: f64, shift: [f64; 3]) -> Seg {
    Seg { part, secs, shift, end_force: 0.0, body_force: 0.0 }
}

impl Seg {
    fn force(mut self, end: f64, body: f64) -> Self {
        self.end_force = end;
        self.body_force = body;
        self
    }
}

/// The trace of `segs` sampled at `rate` Hz from `start`, task A's cable.
fn synthetic(segs: &[Seg], rate: f64, start: [f64; 3]) -> Trace {
    let scene = scene();
    let task = scene.task("A").expect("task A").clone();
    let model = RodModel::new(scene.cable(), task.grip).expect("model");
    let q = task.start.rotation;
    let mut records = Vec::new();
    let mut p = Vector3::from(start);
    let mut t = 0.0;
    for s in segs {
        let n = (s.secs * rate).round() as usize;
        let step = Vector3::from(s.shift) / n as f64;
        let part: ContactSituation = s.part.parse().unwrap_or_else(|e| panic!("{}: {e}", s.part));
        for _ in 0..n {
            records.push(Record {
                t,
                line: records.len() + 2,
                pose: Isometry3::from_parts(Translation3::from(p), q),
                part: part.clone(),
                wrench: Wrench::default(),
                end_force: s.end_force,
                body_force: s.body_force,
                goal: false,
                in_goal_hole: false,
            });
            p += step;
            t += 1.0 / rate;
        }
    }
    let first = records[0].pose;
    Trace {
        file: "synthetic".into(),
        records,
        start: RodState::new_straight(&model, &first).expect("state"),
        counts: SimCounts::default(),
    }
}

fn settings_a() -> RunSettings {
    let s = scene();
    RunSettings::new(s.cable(), s.task("A").expect("A").grip.distance)
}

fn runs_of(trace: &Trace) -> ContactRuns {
    contact_runs(trace, CableEnd::Start, &settings_a())
}

/// The runs' situations and the time each starts.
fn summary(trace: &Trace, r: &ContactRuns) -> Vec<(String, f64)> {
    r.runs.iter().map(|x| (x.part.to_string(), trace.records[x.first].t)).collect()
}

const FREE: &str = "V_S/N ∧ E/N ∧ E/G";
const ON_F1: &str = "V_S/F1 ∧ E/N ∧ E/G";
const ON_E14: &str = "V_S/E14^S ∧ E/N ∧ E/G";

/// Down, a dip onto F1 for `dip_s` with `dip_force` N at the end, up 5 mm,
/// down again onto F1 and pressed.
fn dip(dip_s: f64, dip_force: f64) -> Vec<Seg> {
    vec![
        seg(FREE, 1.0, [0.0, 0.0, -0.015]),
        seg(ON_F1, dip_s, [0.0, 0.0, 0.0]).force(dip_force, 0.0),
        seg(FREE, 0.8, [0.0, 0.0, 0.005]),
        seg(FREE, 0.8, [0.0, 0.0, -0.005]),
        seg(ON_F1, 2.0, [0.0, 0.0, -0.010]).force(0.8, 0.0),
    ]
}

#[test]
fn a_brief_light_touch_is_dropped_at_any_sample_rate() {
    let s = settings_a();
    // The thresholds are physical: 1 s, and for task A's 6 cm grip the
    // free stretch's weight plus twice its tip stiffness times 3 mm.
    assert_eq!(s.touch_s, 1.0);
    let (q, ei, l) = (0.04 * 9.81, 0.004, 0.06);
    assert!(
        (s.touch_force - (q * l + 2.0 * 3.0 * ei / (l * l * l) * 3e-3)).abs() < 1e-9,
        "{}",
        s.touch_force
    );
    for rate in [20.0, 50.0, 100.0] {
        let t = synthetic(&dip(0.4, 0.1), rate, [-0.11, 0.0, 0.06]);
        let r = runs_of(&t);
        let got = summary(&t, &r);
        assert_eq!(got.len(), 2, "{rate} Hz: {got:?}");
        assert_eq!(got[1].0, ON_F1);
        // The contact is the second one, after the lift (3 s in).
        assert!((got[1].1 - 3.0).abs() < 0.06, "{rate} Hz: {got:?}");
        assert_eq!(r.mistakes.len(), 1, "{:?}", r.mistakes);
        assert_eq!(r.mistakes[0].kind, MistakeKind::Touch);
        assert!((r.mistakes[0].force_n - 0.1).abs() < 1e-12);
    }
}

#[test]
fn a_pressed_or_held_touch_is_a_contact() {
    // Pressed: 0.5 N is beyond what the stretch carries unpressed.
    let t = synthetic(&dip(0.4, 0.5), 50.0, [-0.11, 0.0, 0.06]);
    assert_eq!(runs_of(&t).runs.len(), 4);
    // Held: 1.5 s is longer than a hand takes to turn back from a touch.
    let t = synthetic(&dip(1.5, 0.1), 50.0, [-0.11, 0.0, 0.06]);
    assert_eq!(runs_of(&t).runs.len(), 4);
}

#[test]
fn a_contact_flickering_as_it_is_made_is_made_where_it_first_appears() {
    // On F1, the end comes into the corner E14, flickers back to F1 twice
    // (the hand's noise at the threshold), then stays.
    let segs = [
        seg(ON_F1, 1.0, [0.0, 0.01, 0.0]),
        seg(ON_E14, 0.2, [0.0, 0.0002, 0.0]),
        seg(ON_F1, 0.3, [0.0, 0.0002, 0.0]),
        seg(ON_E14, 0.1, [0.0, 0.0002, 0.0]),
        seg(ON_F1, 0.2, [0.0, 0.0002, 0.0]),
        seg(ON_E14, 2.0, [0.0, 0.005, 0.0]).force(2.0, 0.0),
    ];
    let t = synthetic(&segs, 50.0, [-0.1, 0.0, 0.03]);
    let r = runs_of(&t);
    let got = summary(&t, &r);
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(got[1].0, ON_E14);
    assert!((got[1].1 - 1.0).abs() < 0.03, "{got:?}");
}

#[test]
fn a_contact_lost_while_the_hand_rests_is_not_released() {
    // The body on the wall, the hand resting: its drift takes the body off
    // the wall for 1.5 s and back, within half a millimetre.
    let wall = "E/G ∧ E/N ∧ E/F4 ∧ V_E/E34^S";
    let corner = "E/G ∧ E/N ∧ V_E/E34^S";
    let t = synthetic(
        &[
            seg(corner, 1.0, [0.0, 0.01, -0.01]),
            seg(wall, 1.5, [0.0, 0.0003, 0.0]).force(0.3, 0.02),
            seg(corner, 1.5, [0.0, -0.0003, 0.0]).force(0.3, 0.0),
            seg(wall, 2.0, [0.0, 0.0, -0.01]).force(0.3, 0.05),
        ],
        50.0,
        [0.1, 0.0, 0.05],
    );
    let r = contact_runs(&t, CableEnd::End, &settings_a());
    assert_eq!(summary(&t, &r).iter().map(|x| x.0.as_str()).collect::<Vec<_>>(), [corner, wall]);
    assert_eq!(r.mistakes[0].kind, MistakeKind::Flicker);
    // Moving 5 mm away meanwhile is a release.
    let t = synthetic(
        &[
            seg(corner, 1.0, [0.0, 0.01, -0.01]),
            seg(wall, 1.5, [0.0, 0.0003, 0.0]).force(0.3, 0.02),
            seg(corner, 1.5, [0.0, -0.005, 0.0]).force(0.3, 0.0),
            seg(wall, 2.0, [0.0, 0.005, -0.01]).force(0.3, 0.05),
        ],
        50.0,
        [0.1, 0.0, 0.05],
    );
    assert_eq!(contact_runs(&t, CableEnd::End, &settings_a()).runs.len(), 4);
}

#[test]
fn a_situation_passed_on_the_way_joins_the_next_and_one_moved_through_stays() {
    let via = "V_S/F1 ∧ E/F1 ∧ E/N ∧ E/G";
    let passing = |secs: f64, moved: f64| {
        vec![
            seg(ON_F1, 1.0, [0.0, 0.01, 0.0]),
            seg(via, secs, [0.0, moved, 0.0]),
            seg(ON_E14, 2.0, [0.0, 0.005, 0.0]).force(2.0, 0.0),
        ]
    };
    // A moment, hardly any motion: passed.
    let t = synthetic(&passing(0.1, 0.0005), 50.0, [-0.1, 0.0, 0.03]);
    let r = runs_of(&t);
    assert_eq!(summary(&t, &r).iter().map(|x| x.0.as_str()).collect::<Vec<_>>(), [ON_F1, ON_E14]);
    assert_eq!(r.mistakes[0].kind, MistakeKind::Passing);
    assert!((t.records[r.runs[1].first].t - 1.0).abs() < 1e-9, "its samples go to the next run");
    // As brief, but over 13 mm of motion (a fast hand): a situation the motion went through.
    let t = synthetic(&passing(0.2, 0.013), 50.0, [-0.1, 0.0, 0.03]);
    assert_eq!(runs_of(&t).runs.len(), 3);
}

#[test]
fn a_transient_passage_back_to_where_it_started_is_no_transition() {
    let t = synthetic(
        &[
            seg("E/G ∧ E/N ∧ V_E/F1", 1.0, [0.01, 0.0, 0.0]),
            seg("E/G ∧ E/N ∧ V_E/E12^T", 0.1, [0.001, 0.0, 0.0]),
            seg("E/G ∧ E/N ∧ V_E/F1", 1.0, [-0.01, 0.0, 0.0]),
        ],
        50.0,
        [-0.0, 0.0, 0.03],
    );
    let r = contact_runs(&t, CableEnd::End, &settings_a());
    assert_eq!(r.runs.len(), 1);
    assert_eq!(r.mistakes[0].kind, MistakeKind::Returning);
}

fn pieces_of(trace: &Trace) -> Pieces {
    pieces(trace, &runs_of(trace), &PieceSettings::new())
}

/// The time of every cut between pieces.
fn cuts(trace: &Trace, p: &Pieces) -> Vec<f64> {
    p.pieces.iter().skip(1).map(|x| trace.records[x.first].t).collect()
}

#[test]
fn a_pause_is_a_rest_and_never_a_piece() {
    // 30 mm along +x, standing still 1.5 s, 30 mm more along +x, then 30 mm along +y.
    let segs = [
        seg(FREE, 1.5, [0.03, 0.0, 0.0]),
        seg(FREE, 1.5, [0.0, 0.0, 0.0]),
        seg(FREE, 1.5, [0.03, 0.0, 0.0]),
        seg(FREE, 1.5, [0.0, 0.03, 0.0]),
    ];
    for rate in [20.0, 100.0] {
        let t = synthetic(&segs, rate, [-0.1, -0.05, 0.3]);
        let p = pieces_of(&t);
        let c = cuts(&t, &p);
        assert_eq!(c.len(), 1, "{rate} Hz: only the corner cuts: {c:?}");
        assert!((c[0] - 4.5).abs() < 0.1, "{rate} Hz: corner at {c:?}, expected 4.5 s");
        let rest = p.rests.iter().find(|r| t.records[r.first].t < 2.0 && t.records[r.last].t > 2.5);
        assert!(rest.is_some(), "{rate} Hz: the pause is found as a rest: {:?}", p.rests);
    }
}

#[test]
fn a_hand_that_shakes_by_a_millimetre_makes_no_corners() {
    // 1 mm of white jitter per axis at 100 Hz on a straight 60 mm motion, then a turn.
    let mut t = synthetic(
        &[seg(FREE, 3.0, [0.06, 0.0, 0.0]), seg(FREE, 1.5, [0.0, 0.03, 0.0])],
        100.0,
        [-0.1, -0.05, 0.3],
    );
    let mut x: u64 = 12345;
    let mut uniform = || {
        // A fixed linear congruential sequence: the test needs noise, not quality.
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for r in &mut t.records {
        // A sum of three uniforms: about 1 mm standard deviation at 0.002 amplitude.
        let v = Vector3::from_fn(|_, _| (uniform() + uniform() + uniform()) * 0.002);
        r.pose.translation.vector += v;
    }
    let p = pieces_of(&t);
    assert_eq!(cuts(&t, &p).len(), 1, "{:?}", cuts(&t, &p));
}

#[test]
fn a_turn_inside_one_contact_must_be_real_and_between_two_transitions_need_not() {
    // 15 degrees up after 40 mm, all on F1: the hand wandering, one piece.
    let up = [0.04 * 15f64.to_radians().cos(), 0.0, 0.04 * 15f64.to_radians().sin()];
    let t = synthetic(&[seg(ON_F1, 2.0, [0.04, 0.0, 0.0]), seg(ON_F1, 2.0, up)], 50.0, [-0.1, 0.0, 0.03]);
    assert_eq!(pieces_of(&t).pieces.len(), 1);
    // The same bend with a contact change on both sides of it (onto the
    // ramp, then over its top edge): two motions.
    let t = synthetic(
        &[
            seg("E/G ∧ E/N ∧ V_E/F1", 1.5, [0.03, 0.0, 0.0]),
            seg("E/G ∧ E/N ∧ V_E/F2", 0.5, [0.01, 0.0, 0.0]),
            seg("E/G ∧ E/N ∧ V_E/F2", 1.5, up),
            seg("E/G ∧ E/N ∧ V_E/F3", 0.5, [0.01, 0.0, 0.0027]),
        ],
        50.0,
        [0.0, 0.0, 0.03],
    );
    let r = contact_runs(&t, CableEnd::End, &settings_a());
    let p = pieces(&t, &r, &PieceSettings::new());
    assert_eq!(p.pieces.len(), 2, "{:?}", cuts(&t, &p));
}

/// Stage 4 on a hand-made trace of task A's cable.
fn steps_of(t: &Trace, end: CableEnd) -> Steps {
    let s = scene();
    let task = s.task("A").expect("A");
    let params = StabilityParams::nominal(s.cable(), task.grip.distance);
    let r = contact_runs(t, end, &settings_a());
    let p = pieces(t, &r, &PieceSettings::new());
    steps(&s, &params, t, &r, &p, end)
}

fn rows(s: &Steps) -> Vec<(Command, Option<TransitionClass>)> {
    s.drafts.iter().map(|d| (d.step.command, d.step.transition)).collect()
}

use Command::{Move, Nop, Open};
use TransitionClass::{Establishing, Transfer, Transient};

#[test]
fn an_established_contact_gets_a_press_and_a_slide_in_contact_a_transfer() {
    // Down onto F1 (a wandering free approach first), pressed 1 cm, then 25 mm along +y on F1.
    let t = synthetic(
        &[
            seg(FREE, 0.5, [0.0, 0.004, 0.0]),
            seg(FREE, 1.0, [0.0, 0.0, -0.018]),
            seg(ON_F1, 1.0, [0.0, 0.0, -0.010]).force(0.8, 0.0),
            seg(ON_F1, 1.5, [0.0, 0.025, 0.0]).force(0.8, 0.0),
        ],
        50.0,
        [-0.11, 0.0, 0.062],
    );
    let s = steps_of(&t, CableEnd::Start);
    assert_eq!(
        rows(&s),
        [
            (Nop, None),
            (Move, Some(Establishing)),
            (Move, Some(Transfer)),
            (Move, Some(Transfer)),
            (Open, None)
        ]
    );
    let d = &s.drafts;
    assert_eq!(d[1].step.direction, [0.0, 0.0, -1.0], "the wandering folds into the descent");
    // The guarded move covers the 18 mm to the contact with the documented margins.
    assert_eq!((d[1].step.min_distance_m, d[1].step.max_distance_m), (0.003, 0.042));
    assert!(d[2].press && !d[3].press);
    assert_eq!(d[3].step.direction, [0.0, 1.0, 0.0]);
    assert_eq!(d[3].step.fixed_distance_m, Some(0.025));
}

#[test]
fn a_body_contact_the_motion_does_not_press_on_is_no_step() {
    // After the snap into bore A, the push in (+y, down 31 degrees) lays the
    // body across the side edge E4_12 of the bore's mouth (F4 and the
    // bore's side wall F12, facing +x); the push presses on the wall but
    // not on F12, so on the convex edge not at all: the contact is
    // incidental, the push stays a transfer.
    let push = Vector3::new(0.0, 1.0, -0.6).normalize() * 0.01;
    let t = synthetic(
        &[
            seg(ON_F1, 0.5, [0.0, 0.0, 0.0]),
            seg(ON_F1, 0.3, (push * 0.3).into()),
            seg("V_S/F1 ∧ E/N ∧ E/E4_12^PS ∧ E/N ∧ E/G", 1.0, (push * 0.7).into()),
        ],
        50.0,
        [-0.12, 0.03, 0.03],
    );
    let s = steps_of(&t, CableEnd::Start);
    assert_eq!(rows(&s), [(Nop, None), (Move, Some(Transfer)), (Open, None)]);
    // A body contact the motion presses on is a step: down onto F1 itself
    // (the end on F1 before, end and body after: point to line).
    let t = synthetic(
        &[
            seg(ON_F1, 0.5, [0.0, 0.0, 0.0]),
            seg(ON_F1, 0.5, [0.0, 0.0, -0.003]),
            seg("V_S/F1 ∧ E/F1 ∧ E/N ∧ E/G", 1.0, [0.0, 0.0, -0.005]),
        ],
        50.0,
        [-0.12, 0.0, 0.03],
    );
    let s = steps_of(&t, CableEnd::Start);
    assert_eq!(rows(&s)[1], (Move, Some(TransitionClass::PointLine)), "{:?}", rows(&s));
}

#[test]
fn a_transition_moved_through_is_no_target() {
    // Along +y on F1 into the corner E14, and on 30 mm past it (as if through).
    let t = synthetic(
        &[seg(ON_F1, 1.0, [0.0, 0.012, 0.0]), seg(ON_E14, 2.0, [0.0, 0.030, 0.0]).force(2.0, 0.0)],
        50.0,
        [-0.1, 0.0, 0.03],
    );
    assert_eq!(rows(&steps_of(&t, CableEnd::Start)), [(Nop, None), (Move, Some(Transfer)), (Open, None)]);
    // Stopping 8 mm past it: the corner was the aim.
    let t = synthetic(
        &[seg(ON_F1, 1.0, [0.0, 0.012, 0.0]), seg(ON_E14, 1.0, [0.0, 0.008, 0.0]).force(2.0, 0.0)],
        50.0,
        [-0.1, 0.0, 0.03],
    );
    assert_eq!(rows(&steps_of(&t, CableEnd::Start))[1], (Move, Some(Establishing)));
}

#[test]
fn an_end_going_from_face_to_face_has_passed_the_edge_between() {
    // From the ramp F2 onto the plateau F3 with no record on E23: the end
    // crossed the transient edge E23, a transient transition and its nop.
    let slope = [0.04 * 15f64.to_radians().cos(), 0.0, 0.04 * 15f64.to_radians().sin()];
    let t = synthetic(
        &[seg("E/G ∧ E/N ∧ V_E/F2", 1.5, slope), seg("E/G ∧ E/N ∧ V_E/F3", 0.2, [0.002, 0.0, 0.0])],
        50.0,
        [0.0, -0.0, 0.05],
    );
    let s = steps_of(&t, CableEnd::End);
    assert_eq!(rows(&s), [(Nop, None), (Move, Some(Transient)), (Nop, Some(Transient)), (Open, None)]);
    let d = &s.drafts;
    assert_eq!(d[1].step.situation.parse::<ContactSituation>().unwrap().to_string(), "E/G ∧ E/N ∧ V_E/E23^T");
    assert_eq!(d[1].step.passed, ["V_E/E23^T"]);
    assert_eq!(d[1].step.slope, Slope::FollowFace);
    assert_eq!(d[2].step.situation, "E/G ∧ E/N ∧ V_E/F3");
}

#[test]
fn nothing_after_the_goal_is_a_target() {
    let mut t = synthetic(
        &[seg(ON_F1, 1.0, [0.0, 0.012, 0.0]), seg(ON_E14, 1.0, [0.0, 0.005, 0.0]).force(2.0, 0.0)],
        50.0,
        [-0.1, 0.0, 0.03],
    );
    for r in t.records.iter_mut().skip(10) {
        r.goal = true;
    }
    assert_eq!(rows(&steps_of(&t, CableEnd::Start)), [(Nop, None), (Move, Some(Transfer)), (Open, None)]);
}

#[test]
fn contacts_inside_the_goals_hole_are_no_targets() {
    // Pushed into bore A, the end meets the corner of its floor and side
    // wall (E18) on the way in: the bore guides it, the push is a transfer.
    let mut t = synthetic(
        &[seg(ON_F1, 1.0, [0.0, 0.006, -0.003]), seg("V_S/E18^S ∧ E/N ∧ E/G", 1.0, [0.0, 0.004, -0.002])],
        50.0,
        [-0.11, 0.03, 0.03],
    );
    for r in &mut t.records {
        r.in_goal_hole = true;
    }
    assert_eq!(rows(&steps_of(&t, CableEnd::Start)), [(Nop, None), (Move, Some(Transfer)), (Open, None)]);
    for r in &mut t.records {
        r.in_goal_hole = false;
    }
    assert_eq!(rows(&steps_of(&t, CableEnd::Start))[1], (Move, Some(Establishing)));
}

/// A path of `n` samples at 50 Hz from `from` by `step` per sample, task A's start orientation.
fn path(from: [f64; 3], step: [f64; 3], n: usize) -> Demonstration {
    let q: UnitQuaternion<f64> = scene().task("A").expect("A").start.rotation;
    let samples = (0..n)
        .map(|i| DemoSample {
            t: i as f64 * 0.02,
            pose: Isometry3::from_parts(
                Translation3::from(Vector3::from(from) + Vector3::from(step) * i as f64),
                q,
            ),
            line: i + 2,
        })
        .collect();
    Demonstration { file: "path.csv".into(), samples }
}

#[test]
fn the_trace_observes_every_millimetre_and_names_lines() {
    let s = scene();
    let task = s.task("A").expect("A").clone();
    // 3 mm a sample (60 mm/s at 20 Hz, drawn at 50 Hz here) down toward F1 from task A's start.
    let demo = path([-0.11, 0.0, 0.0624], [0.0, 0.0, -0.0015], 20);
    let mut pw = world_for(s, &task, &demo.samples[0].pose).expect("world");
    let tr = trace(&mut pw.world, &demo, &task.goal).expect("traces");
    assert!(tr.records.len() >= 2 * (demo.samples.len() - 1), "{} records", tr.records.len());
    for w in tr.records.windows(2) {
        let d = (w[1].pose.translation.vector - w[0].pose.translation.vector).norm();
        assert!(d <= STEP_M + 1e-12, "{d} m between records");
        assert!(w[1].t > w[0].t && w[1].line >= w[0].line);
    }
    assert_eq!(tr.records.last().expect("records").line, demo.samples.last().expect("samples").line);
    // The end reaches F1 (it is 20 mm above it at the start).
    assert!(tr.records.iter().any(|r| r.part.to_string() == ON_F1));
    assert!(tr.counts.increments > 0 && tr.counts.newton_iterations >= tr.counts.increments);
}

#[test]
fn the_trace_refuses_a_gripper_in_the_wall_or_out_of_the_workspace_by_line() {
    let s = scene();
    let task = s.task("A").expect("A").clone();
    // Toward the wall F4 (y = 0.05) at the gripper's height: the 15 mm sphere hits it.
    let demo = path([-0.06, 0.0, 0.06], [0.0, 0.002, 0.0], 40);
    let mut pw = world_for(s, &task, &demo.samples[0].pose).expect("world");
    match trace(&mut pw.world, &demo, &task.goal) {
        Err(e @ TraceError::Collision { .. }) => {
            let TraceError::Collision { line, .. } = e else { unreachable!() };
            // The sphere's surface reaches the wall between y = 0.034 and 0.036.
            assert!((18..=21).contains(&line), "line {line}: {e}");
            assert!(e.to_string().starts_with(&format!("path.csv:{line}:")), "{e}");
        }
        other => panic!("expected a collision, got {other:?}"),
    }
    // A sample 2 m away: outside the solids' box grown by the 0.4 m cable.
    let mut demo = path([-0.06, -0.05, 0.06], [0.0, 0.0, 0.0005], 40);
    demo.samples[30].pose.translation.vector.x = 2.0;
    let s = scene();
    let mut pw = world_for(s, &task, &demo.samples[0].pose).expect("world");
    match trace(&mut pw.world, &demo, &task.goal) {
        Err(e @ TraceError::Workspace { line: 32, .. }) => {
            assert!(e.to_string().contains("workspace"), "{e}")
        }
        other => panic!("expected line 32 out of the workspace, got {other:?}"),
    }
}

#[test]
fn a_press_stops_half_way_to_a_change_of_situation() {
    use dlonet::pbd::sizing::{size_transfer, TransferLimit, TransferSettings};
    use dlonet::skills::{guarded_move, GuardSettings, MotionPrimitive, MoveStatus};
    // Task A's end down onto F1, 13 mm in front of the wall: pressed on
    // straight down it slides into the corner E14 after about 2 cm.
    let s = scene();
    let task = s.task("A").expect("A").clone();
    let mut pw = world_for(s, &task, &task.start).expect("world");
    let w = &mut pw.world;
    w.move_to(&task.start).expect("settles");
    let down = MotionPrimitive::guarded(-Vector3::z(), 0.0, 0.05);
    assert_eq!(
        guarded_move(w, &down, &GuardSettings::default()).expect("moves").status,
        MoveStatus::SituationChanged
    );
    let before = w.state.clone();
    // Asked for a 5 cm press (a force no stretch this short reaches in 1 cm).
    let settings = TransferSettings { target_force: 50.0, max_transfer: 0.05, probe_step: 0.5e-3 };
    let mut counts = SimCounts::default();
    let (d, force, limit) = size_transfer(w, &-Vector3::z(), &settings, &mut counts).expect("sizes");
    assert_eq!(limit, TransferLimit::Situation);
    assert_eq!(w.state, before, "the world is left as found");
    // Where does the situation change? Probe by hand, 0.5 mm at a time.
    let p0 = w.state.pose;
    let mut change = None;
    for k in 1..=100 {
        let target = Isometry3::from_parts(
            Translation3::from(p0.translation.vector - Vector3::z() * (k as f64 * 5e-4)),
            p0.rotation,
        );
        w.move_to(&target).expect("moves");
        if dlonet::pbd::trace::manipulated_part(w).to_string() != ON_F1 {
            change = Some(k as f64 * 5e-4);
            break;
        }
    }
    let change = change.expect("the end reaches the corner");
    assert!((d - (change / 2.0 * 1e3).floor() / 1e3).abs() < 1e-9, "press {d} m, change at {change} m");
    assert!(force > 0.0 && counts.increments > 0);
}
