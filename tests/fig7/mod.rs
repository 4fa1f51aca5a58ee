//! Fig. 7 of the paper, the robot command and transition of every row
//! typed in from its table, and this reconstruction's documented
//! departures: the independent reference the taught programs are checked
//! against (tests/pbd_teach.rs, tests/pbd_family.rs, tests/pbd_hard.rs).

#![allow(dead_code)]

use dlonet::contact::TransitionClass;
use dlonet::pbd::{Command, Program};

pub use Command::{Move, Nop, Open};
pub use TransitionClass::{Establishing, PointLine, Spontaneous, Transfer, Transient};

/// Fig. 7, first sub-task (hole A): robot command and transition/skill,
/// row by row as the paper prints them (a nop's transition is blank there).
pub const FIG7_A: &[(Command, Option<TransitionClass>)] = &[
    (Nop, None),
    (Move, Some(Establishing)), // negative Z, V_S/F1
    (Move, Some(Transfer)),     // negative Z, fixed distance 1 cm
    (Move, Some(Establishing)), // positive Y, V_S/E14^S
    (Move, Some(Transfer)),     // positive Y, fixed distance 1 cm
    (Move, Some(Spontaneous)),  // negative X, V_S/V148^I
    (Nop, None),                // V_S/F1 ∧ E/F1
    (Move, Some(Transfer)),     // positive Y, fixed distance 2 cm
    (Open, None),
];

/// Fig. 7, second sub-task (hole B).
pub const FIG7_B: &[(Command, Option<TransitionClass>)] = &[
    (Nop, None),
    (Move, Some(Establishing)), // negative Z, V_E/F1
    (Move, Some(Transfer)),     // negative Z, fixed distance 1 cm
    (Move, Some(Transfer)),     // positive X, fixed distance 2 cm
    (Move, Some(Transient)),    // positive X, V_E/E12^T
    (Nop, None),                // V_E/F2
    (Move, Some(Spontaneous)),  // positive X / positive Z, 15° slope, V_E/E23 (the paper's I)
    (Nop, None),                // V_E/F3
    (Move, Some(Establishing)), // positive Y, E/F4 ∧ V_E/E34^S
    (Move, Some(Transfer)),     // positive Y, fixed distance 1 cm
    (Move, Some(PointLine)),    // positive Y, negative Z 45°: E/E34^LS ∧ V_E/E34^S
    (Move, Some(Transfer)),     // positive X, fixed distance 5 cm
    (Open, None),
];

/// Fig. 7's second table as this reconstruction reaches it.
pub fn fig7_b_here() -> Vec<(Command, Option<TransitionClass>)> {
    // Departure 1 (physics): E23 drops 15 degrees, less than the end's
    // inclination, so the end lands on F3, a known neighbour: V_E/E23^T and a
    // transient transition where Fig. 7 writes spontaneous
    // (contact::stability, "Convex edges").
    // Departure 2 (mechanics of this cable and gripper): +y stops when the
    // end reaches the corner, V_E/E34^S; the body comes onto the wall F4 only
    // on the next, sloped move, so Fig. 7's establishing row (E/F4 ∧
    // V_E/E34^S) is two here: +y into the corner, then +y and down at 45
    // degrees onto F4, each with its transfer. End friction alone cannot
    // bend the stretch the 12.5 mm that the 15 mm gripper sphere needs
    // (tests/paper_example.rs, sub-task B, has the figures). The
    // point-to-line row (straight down into the corner, E/E34^LS) and the
    // push along E34 follow as in Fig. 7.
    let mut expected = FIG7_B.to_vec();
    assert_eq!(expected[6], (Move, Some(Spontaneous)));
    expected[6] = (Move, Some(Transient));
    expected.splice(10..10, [(Move, Some(Establishing)), (Move, Some(Transfer))]);
    expected
}

/// Fig. 7's second table as `teach` makes it from a demonstration like
/// the paper's: departures 1 and 2, and a third.
pub fn fig7_b_taught() -> Vec<(Command, Option<TransitionClass>)> {
    // Departure 3 (segmentation, issue 11): Fig. 7's "positive X fixed
    // distance 2 cm" transfer. The demonstrations (shipped and the family's)
    // slide 2 cm along F1, pause, and go on along +X toward the ramp. A
    // pause is a rest and never a piece, and pieces inside one contact
    // merge unless the direction really changes, so the slide is part of
    // the guarded move toward E12 (whose minimal distance covers it). The
    // paper's system cuts a contact-preserving transfer only where the
    // motion's direction or orientation changes significantly (its §4),
    // which Fig. 7's words do not show here. scenes/paper_block/program_b.json
    // is taught from demo_b.csv by this pipeline and has these rows.
    let mut expected = fig7_b_here();
    assert_eq!(expected[3], (Move, Some(Transfer)));
    expected.remove(3);
    expected
}

/// Where the program's rows differ from `expected` (None: they are the
/// same). A nop's transition, blank in the paper, is null for the first
/// nop and otherwise the class of the move before it (the transition it
/// completes), as `ProgramStep` documents.
pub fn rows_differ(p: &Program, expected: &[(Command, Option<TransitionClass>)]) -> Option<String> {
    let got: Vec<(Command, Option<TransitionClass>)> =
        p.steps.iter().map(|s| (s.command, s.transition)).collect();
    if got.len() != expected.len() {
        return Some(format!("{} rows, expected {}: {got:?}", got.len(), expected.len()));
    }
    for (i, (g, e)) in got.iter().zip(expected).enumerate() {
        let class = if g.0 == Nop && i > 0 { got[i - 1].1 } else { e.1 };
        if g.0 != e.0 || g.1 != class {
            return Some(format!("row {i}: {g:?}, expected {:?}: {got:?}", (e.0, class)));
        }
    }
    None
}

/// Asserts that the program's rows are `expected` (see [`rows_differ`]).
pub fn assert_rows(p: &Program, expected: &[(Command, Option<TransitionClass>)]) {
    if let Some(d) = rows_differ(p, expected) {
        panic!("{d}");
    }
}
