//! The contact formalism against the paper: Fig. 7's transitions, and the
//! notation's round trip over random situations.

use dlonet::contact::{
    CablePrimitive, ContactSituation, ContactState, Dimension, EnvPrimitive, Stability, TransitionClass,
};
use proptest::prelude::*;

fn sit(text: &str) -> ContactSituation {
    text.parse().unwrap_or_else(|e| panic!("{text}: {e}"))
}

fn state(text: &str) -> ContactState {
    text.parse().unwrap_or_else(|e| panic!("{text}: {e}"))
}

/// Each row of the paper's Fig. 7 that carries a transition, with the
/// situation before it, the situation after, and the T or I state passed.
#[test]
fn fig7_rows_get_the_papers_transition_classes() {
    use TransitionClass::*;
    let a = |s: &str| format!("{s} & E/N & E/G & E/N & V_E/N");
    let b = |s: &str| format!("V_S/N & E/N & E/G & E/N & {s}");
    let rows: Vec<(String, String, Vec<&str>, TransitionClass)> = vec![
        // First sub-task (hole A).
        (a("V_S/N"), a("V_S/F1"), vec![], Establishing),
        (a("V_S/F1"), a("V_S/F1"), vec![], Transfer),
        (a("V_S/F1"), a("V_S/E14^S"), vec![], Establishing),
        (a("V_S/E14^S"), a("V_S/E14^S"), vec![], Transfer),
        (a("V_S/E14^S"), a("V_S/V148^I"), vec![], Spontaneous),
        (a("V_S/V148^I"), a("V_S/F1 & E/F1"), vec![], Spontaneous),
        (a("V_S/E14^S"), a("V_S/F1 & E/F1"), vec!["V_S/V148^I"], Spontaneous),
        // Second sub-task (hole B).
        (b("V_E/N"), b("V_E/F1"), vec![], Establishing),
        (b("V_E/F1"), b("V_E/E12^T"), vec![], Transient),
        (b("V_E/F1"), b("V_E/F2"), vec!["V_E/E12^T"], Transient),
        (b("V_E/F2"), b("V_E/F3"), vec!["V_E/E23^I"], Spontaneous),
        // The same with E23 transient, as this cable has it (contact::stability).
        (b("V_E/F2"), b("V_E/F3"), vec!["V_E/E23^T"], Transient),
        (b("V_E/F3"), b("E/F4 & V_E/E34^S"), vec![], Establishing),
        // Fig. 7's establishing row in two moves: the end into the corner, then
        // the body onto F4, which the end touches already; the body loses a
        // degree of freedom, so this establishes a contact too.
        (b("V_E/F3"), b("V_E/E34^S"), vec![], Establishing),
        (b("V_E/E34^S"), b("E/F4 & V_E/E34^S"), vec![], Establishing),
        (b("E/F4 & V_E/E34^S"), b("E/E34^LS & V_E/E34^S"), vec![], PointLine),
        (b("E/E34^LS & V_E/E34^S"), b("E/E34^LS & V_E/E34^S"), vec![], Transfer),
        // The reverse directions and the other dimension change.
        (a("V_S/F1"), a("V_S/N"), vec![], Releasing),
        (a("V_S/E14^S"), a("V_S/F1"), vec![], Releasing),
        (a("V_S/F1"), a("V_S/F1 & E/F1"), vec![], PointLine),
        (a("V_S/F1 & E/F1"), a("V_S/F1"), vec![], PointLine),
    ];
    for (from, to, passed, expected) in rows {
        let passed: Vec<ContactState> = passed.into_iter().map(state).collect();
        let got = TransitionClass::between(&sit(&from), &sit(&to), &passed);
        assert_eq!(got, expected, "{from}  ->  {to}  via {passed:?}");
    }
}

fn feature_name(kind: char) -> impl Strategy<Value = String> {
    let n = match kind {
        'F' => 1,
        'E' => 2,
        _ => 3,
    };
    (prop::collection::vec(1u32..30, n), prop::option::of("[a-c]")).prop_map(move |(nums, suffix)| {
        let sep = if nums.iter().any(|&k| k > 9) { "_" } else { "" };
        let body = nums.iter().map(u32::to_string).collect::<Vec<_>>().join(sep);
        format!("{kind}{body}{}", suffix.unwrap_or_default())
    })
}

fn any_state() -> impl Strategy<Value = ContactState> {
    let cable = prop_oneof![
        Just(CablePrimitive::StartVertex),
        Just(CablePrimitive::EndVertex),
        Just(CablePrimitive::Edge)
    ];
    let env = prop_oneof![
        Just(EnvPrimitive::Nothing),
        Just(EnvPrimitive::Gripper),
        feature_name('F').prop_map(EnvPrimitive::Face),
        feature_name('E').prop_map(EnvPrimitive::Edge),
        feature_name('V').prop_map(EnvPrimitive::Vertex),
    ];
    let stability =
        prop_oneof![Just(Stability::Stable), Just(Stability::Transient), Just(Stability::Instable)];
    let dimension = prop_oneof![Just(Dimension::Point), Just(Dimension::Line)];
    // Draw any combination and keep those Fig. 2 lists.
    (cable, env, stability, dimension)
        .prop_filter_map("not in Fig. 2", |(c, e, s, d)| ContactState::new(c, e, s, d).ok())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn notation_round_trips(states in prop::collection::vec(any_state(), 1..12)) {
        let s = ContactSituation::new(states.clone()).unwrap();
        prop_assert_eq!(&s.to_string().parse::<ContactSituation>().unwrap(), &s);
        prop_assert_eq!(&s.to_ascii().parse::<ContactSituation>().unwrap(), &s);
        // Merging keeps the order and drops only repeats of a neighbour.
        let mut expected = states;
        expected.dedup();
        prop_assert_eq!(s.states(), &expected[..]);
    }
}
