//! Contact states and contact situations (the paper's §2, Fig. 2), and their
//! notation: `V_S/F1 ∧ E/N ∧ E/G ∧ E/N ∧ V_E/N`, with an ASCII form using `&`.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The cable's primitive in a contact state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum CablePrimitive {
    /// V_S: the start end (node 0) with its cap.
    StartVertex,
    /// V_E: the other end (node n) with its cap.
    EndVertex,
    /// E: a stretch of the cable's body.
    Edge,
}

/// The environment's primitive in a contact state: a named feature of the
/// scene, nothing, or the gripper.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum EnvPrimitive {
    /// F: a face, by its name (`F1`).
    Face(String),
    /// E: an edge, by its name (`E14`).
    Edge(String),
    /// V: a vertex, by its name (`V148`).
    Vertex(String),
    /// N: no contact.
    Nothing,
    /// G: held by the gripper.
    Gripper,
}

/// Stability class of a contact state (paper §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Stability {
    /// S: any small motion leaves the contact state unchanged.
    Stable,
    /// T: semi-stable or transient; a small motion changes it to a state known a priori.
    Transient,
    /// I: in-stable; a small motion changes it to a state not known a priori.
    Instable,
}

impl Stability {
    /// The paper's letter: S, T or I.
    pub fn letter(self) -> char {
        match self {
            Stability::Stable => 'S',
            Stability::Transient => 'T',
            Stability::Instable => 'I',
        }
    }
}

/// Dimension of a contact state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Dimension {
    /// P: a point contact.
    Point,
    /// L: a line contact.
    Line,
}

/// One contact state: a cable primitive against an environment primitive,
/// with its stability class and dimension.
///
/// Only the combinations of Fig. 2 (plus the N and G states) can be built:
/// faces are stable, vertex contacts are point contacts (E/V^L is not
/// meaningful), V/F is a point and E/F a line contact, and a point crossing
/// of an edge by the cable's body (E/E^P) is stable.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ContactState {
    cable: CablePrimitive,
    env: EnvPrimitive,
    stability: Stability,
    dimension: Dimension,
}

/// A state or situation that is not one of Fig. 2's, or text that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotationError {
    /// A combination Fig. 2 does not list.
    #[error("`{0}` is not a meaningful contact state (Fig. 2)")]
    NotMeaningful(String),
    /// Text that is not in the notation.
    #[error("cannot read contact state `{text}`: {expected}")]
    Syntax {
        /// The offending text.
        text: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A situation with no states.
    #[error("a contact situation needs at least one contact state")]
    Empty,
}

impl ContactState {
    /// Builds a contact state, rejecting the combinations Fig. 2 does not list.
    pub fn new(
        cable: CablePrimitive,
        env: EnvPrimitive,
        stability: Stability,
        dimension: Dimension,
    ) -> Result<Self, NotationError> {
        let vertex_cable = cable != CablePrimitive::Edge;
        let ok = match &env {
            EnvPrimitive::Nothing | EnvPrimitive::Gripper => stability == Stability::Stable,
            EnvPrimitive::Face(_) => {
                stability == Stability::Stable
                    && dimension == if vertex_cable { Dimension::Point } else { Dimension::Line }
            }
            EnvPrimitive::Vertex(_) => dimension == Dimension::Point,
            EnvPrimitive::Edge(_) if vertex_cable => dimension == Dimension::Point,
            EnvPrimitive::Edge(_) => dimension == Dimension::Line || stability == Stability::Stable,
        };
        // N and G states carry no dimension of their own; store them as line
        // for the body and point for an end so that equal states compare equal.
        let dimension = match env {
            EnvPrimitive::Nothing | EnvPrimitive::Gripper => {
                if vertex_cable {
                    Dimension::Point
                } else {
                    Dimension::Line
                }
            }
            _ => dimension,
        };
        let state = ContactState { cable, env, stability, dimension };
        if ok {
            Ok(state)
        } else {
            Err(NotationError::NotMeaningful(state.to_string()))
        }
    }

    /// A state with no contact: `V_S/N`, `E/N`, `V_E/N`.
    pub fn free(cable: CablePrimitive) -> Self {
        let dimension = if cable == CablePrimitive::Edge { Dimension::Line } else { Dimension::Point };
        ContactState { cable, env: EnvPrimitive::Nothing, stability: Stability::Stable, dimension }
    }

    /// The cable's primitive.
    pub fn cable(&self) -> CablePrimitive {
        self.cable
    }
    /// The environment's primitive.
    pub fn env(&self) -> &EnvPrimitive {
        &self.env
    }
    /// The stability class.
    pub fn stability(&self) -> Stability {
        self.stability
    }
    /// The dimension.
    pub fn dimension(&self) -> Dimension {
        self.dimension
    }
    /// Whether the cable touches a feature of the environment here (not N, not G).
    pub fn touches_environment(&self) -> bool {
        matches!(self.env, EnvPrimitive::Face(_) | EnvPrimitive::Edge(_) | EnvPrimitive::Vertex(_))
    }

    /// The superscript the paper writes after the feature: `S`, `T`, `I` for
    /// edge and vertex contacts, with `P` or `L` in front for the body on an
    /// edge (E/E^PS, E/E^LT); none for faces, N and G.
    fn superscript(&self) -> Option<String> {
        let s = self.stability.letter();
        match (&self.env, self.cable) {
            (EnvPrimitive::Edge(_), CablePrimitive::Edge) => {
                let d = if self.dimension == Dimension::Line { 'L' } else { 'P' };
                Some(format!("{d}{s}"))
            }
            (EnvPrimitive::Edge(_), _) | (EnvPrimitive::Vertex(_), _) => Some(s.to_string()),
            _ => None,
        }
    }
}

impl fmt::Display for ContactState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cable = match self.cable {
            CablePrimitive::StartVertex => "V_S",
            CablePrimitive::EndVertex => "V_E",
            CablePrimitive::Edge => "E",
        };
        let env = match &self.env {
            EnvPrimitive::Face(n) | EnvPrimitive::Edge(n) | EnvPrimitive::Vertex(n) => n.as_str(),
            EnvPrimitive::Nothing => "N",
            EnvPrimitive::Gripper => "G",
        };
        write!(f, "{cable}/{env}")?;
        if let Some(sup) = self.superscript() {
            write!(f, "^{sup}")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for ContactState {
    type Err = NotationError;

    /// Reads `V_S/F1`, `E/E34^LS`, `V_E/E12^T`, `E/N`, `E/G`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let syntax = |expected| NotationError::Syntax { text: text.to_string(), expected };
        let t = text.trim();
        let (cable, rest) = t.split_once('/').ok_or(syntax("`cable/environment`, e.g. `V_S/F1`"))?;
        let cable = match cable.trim() {
            "V_S" => CablePrimitive::StartVertex,
            "V_E" => CablePrimitive::EndVertex,
            "E" => CablePrimitive::Edge,
            _ => return Err(syntax("a cable primitive V_S, V_E or E before `/`")),
        };
        let (name, sup) = match rest.split_once('^') {
            Some((n, s)) => (n.trim(), Some(s.trim())),
            None => (rest.trim(), None),
        };
        let env = match name {
            "N" => EnvPrimitive::Nothing,
            "G" => EnvPrimitive::Gripper,
            _ if is_feature_name(name, 'F') => EnvPrimitive::Face(name.to_string()),
            _ if is_feature_name(name, 'E') => EnvPrimitive::Edge(name.to_string()),
            _ if is_feature_name(name, 'V') => EnvPrimitive::Vertex(name.to_string()),
            _ => return Err(syntax("an environment primitive: N, G, or a feature name F<n>, E<ij>, V<ijk>")),
        };
        let (dimension, stability) = match sup {
            None => (None, Stability::Stable),
            Some(s) => {
                let mut chars = s.chars().peekable();
                let dimension = match chars.peek() {
                    Some('P') => Some(Dimension::Point),
                    Some('L') => Some(Dimension::Line),
                    _ => None,
                };
                if dimension.is_some() {
                    chars.next();
                }
                let stability = match chars.next() {
                    Some('S') => Stability::Stable,
                    Some('T') => Stability::Transient,
                    Some('I') => Stability::Instable,
                    _ => return Err(syntax("a superscript S, T or I (P or L before it for E/E)")),
                };
                if chars.next().is_some() {
                    return Err(syntax("nothing after the stability class"));
                }
                (dimension, stability)
            }
        };
        let default_dimension = match (&env, cable) {
            (EnvPrimitive::Face(_), CablePrimitive::Edge) => Dimension::Line,
            (EnvPrimitive::Edge(_), CablePrimitive::Edge) => {
                dimension.ok_or(syntax("E/E needs its dimension: ^PS, ^LS, ^LT or ^LI"))?
            }
            _ => Dimension::Point,
        };
        let state = ContactState::new(cable, env, stability, dimension.unwrap_or(default_dimension))?;
        // Reject spellings that print differently (a superscript where none belongs).
        if state.superscript().as_deref() != sup {
            return Err(NotationError::NotMeaningful(t.to_string()));
        }
        Ok(state)
    }
}

/// `F1`, `E14`, `E4_12`, `E14b`, `V148`: the kind letter, then digits with
/// optional `_` separators, then an optional lowercase suffix.
fn is_feature_name(name: &str, kind: char) -> bool {
    let Some(rest) = name.strip_prefix(kind) else { return false };
    let body = rest.trim_end_matches(|c: char| c.is_ascii_lowercase());
    !body.is_empty()
        && body.starts_with(|c: char| c.is_ascii_digit())
        && body.ends_with(|c: char| c.is_ascii_digit())
        && body.chars().all(|c| c.is_ascii_digit() || c == '_')
        && !body.contains("__")
}

/// The face numbers a feature name refers to: `F1` -> `[1]`, `E14` -> `[1, 4]`,
/// `E4_12` -> `[4, 12]`, `V148` -> `[1, 4, 8]`. None for a name that does not
/// follow the scheme.
pub fn face_numbers(name: &str) -> Option<Vec<u32>> {
    let kind = name.chars().next()?;
    let count = match kind {
        'F' => 1,
        'E' => 2,
        'V' => 3,
        _ => return None,
    };
    if !is_feature_name(name, kind) {
        return None;
    }
    let body = name[1..].trim_end_matches(|c: char| c.is_ascii_lowercase());
    let numbers: Vec<u32> = if body.contains('_') || count == 1 {
        body.split('_').map(|p| p.parse().ok()).collect::<Option<_>>()?
    } else {
        body.chars().map(|c| c.to_digit(10)).collect::<Option<_>>()?
    };
    (numbers.len() == count).then_some(numbers)
}

/// A contact situation: the contact states along the cable from V_S to V_E,
/// neighbouring equal states merged into one contact area.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ContactSituation {
    states: Vec<ContactState>,
}

impl ContactSituation {
    /// Builds a situation from states ordered from V_S to V_E, merging
    /// neighbouring equal states.
    pub fn new(states: impl IntoIterator<Item = ContactState>) -> Result<Self, NotationError> {
        let mut merged: Vec<ContactState> = Vec::new();
        for s in states {
            if merged.last() != Some(&s) {
                merged.push(s);
            }
        }
        if merged.is_empty() {
            return Err(NotationError::Empty);
        }
        Ok(ContactSituation { states: merged })
    }

    /// The contact states from V_S to V_E.
    pub fn states(&self) -> &[ContactState] {
        &self.states
    }

    /// The states from the manipulated end up to and including the first
    /// gripper state: the part the paper's Fig. 7 writes out. For the start
    /// end they are in cable order; for the other end, also in cable order
    /// (ending at V_E).
    pub fn manipulated_part(&self, end: crate::dlo::CableEnd) -> &[ContactState] {
        let is_g = |s: &ContactState| s.env == EnvPrimitive::Gripper;
        match end {
            crate::dlo::CableEnd::Start => {
                let k = self.states.iter().position(is_g).map_or(self.states.len(), |k| k + 1);
                &self.states[..k]
            }
            crate::dlo::CableEnd::End => {
                let k = self.states.iter().rposition(is_g).unwrap_or(0);
                &self.states[k..]
            }
        }
    }

    /// The state of a cable end: the first state for V_S, the last for V_E
    /// (a situation runs from V_S to V_E). None only for an empty slice of
    /// states, which a situation never is.
    pub fn end_state(&self, end: crate::dlo::CableEnd) -> Option<&ContactState> {
        match end {
            crate::dlo::CableEnd::Start => self.states.first(),
            crate::dlo::CableEnd::End => self.states.last(),
        }
    }

    /// The situation in the ASCII form: states joined by ` & `.
    pub fn to_ascii(&self) -> String {
        self.join(" & ")
    }

    fn join(&self, sep: &str) -> String {
        self.states.iter().map(ToString::to_string).collect::<Vec<_>>().join(sep)
    }
}

impl fmt::Display for ContactSituation {
    /// The paper's notation: states joined by ` ∧ `.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.join(" ∧ "))
    }
}

impl std::str::FromStr for ContactSituation {
    type Err = NotationError;

    /// Reads either form: states separated by `∧` or `&`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let states = text.split(['∧', '&']).map(str::parse::<ContactState>).collect::<Result<Vec<_>, _>>()?;
        ContactSituation::new(states)
    }
}

/// The states of a part of a situation that make its contact (the paper's
/// §4): a body stretch on face F_k right beside a body stretch lying along
/// an edge of F_k (E/E^L) adds neither a surface nor a type of contact
/// (rules (a) to (c) there), so it is left out, and neighbouring equal
/// states merge again. `E/F4 ∧ E/E34^LS ∧ V_E/E34^S` is the contact of
/// `E/E34^LS ∧ V_E/E34^S`: a cable lying in a corner along E34 touches F4
/// over a little more or less of its length as it moves. A crossing (E/E^P)
/// or a vertex covers nothing: the body laid onto a face beyond it is a
/// new surface.
pub fn essential(part: &[ContactState]) -> Vec<ContactState> {
    let line_along = |s: &ContactState| -> Option<Vec<u32>> {
        match &s.env {
            EnvPrimitive::Edge(n) if s.cable == CablePrimitive::Edge && s.dimension == Dimension::Line => {
                face_numbers(n)
            }
            _ => None,
        }
    };
    let redundant = |k: usize| {
        let s = &part[k];
        let EnvPrimitive::Face(n) = &s.env else { return false };
        if s.cable != CablePrimitive::Edge {
            return false;
        }
        let Some(face) = face_numbers(n).and_then(|f| f.first().copied()) else { return false };
        let beside = [k.checked_sub(1), Some(k + 1)];
        beside
            .into_iter()
            .flatten()
            .filter_map(|j| part.get(j))
            .any(|t| line_along(t).is_some_and(|f| f.contains(&face)))
    };
    let mut out: Vec<ContactState> = Vec::with_capacity(part.len());
    for (k, s) in part.iter().enumerate() {
        if !redundant(k) && out.last() != Some(s) {
            out.push(s.clone());
        }
    }
    out
}

/// The states of a part of a situation that guide its manipulated end:
/// the [`essential`] contact without the body's point contacts with edges
/// and vertices (E/E^P, E/V), neighbouring equal states merged again. A
/// cable body crossing an edge touches it at a point that moves along the
/// cable as the gripper moves; it neither guides the end nor holds the
/// body along a feature (issue 11 found such crossings incidental to
/// every program that met them), whereas a body lying on a face or along
/// an edge (E/F, E/E^L) does. The net's nodes and the execution of a
/// program's moves compare situations by this part.
pub fn guiding(part: &[ContactState]) -> Vec<ContactState> {
    let crossing = |s: &ContactState| {
        s.cable == CablePrimitive::Edge
            && s.dimension == Dimension::Point
            && matches!(s.env, EnvPrimitive::Edge(_) | EnvPrimitive::Vertex(_))
    };
    let mut out: Vec<ContactState> = Vec::with_capacity(part.len());
    for s in essential(part).into_iter().filter(|s| !crossing(s)) {
        if out.last() != Some(&s) {
            out.push(s);
        }
    }
    out
}

/// Whether two parts of situations are the same contact: equal after
/// [`essential`]. Segmentation, guarded moves and execution all count a
/// change of contact by this.
pub fn same_contact(a: &[ContactState], b: &[ContactState]) -> bool {
    a == b || essential(a) == essential(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig7_situations_read_and_print_back() {
        for text in [
            "V_S/N ∧ E/N ∧ E/G ∧ E/N ∧ V_E/N",
            "V_S/F1 ∧ E/N ∧ E/G ∧ E/N ∧ V_E/N",
            "V_S/E14^S ∧ E/N ∧ E/G ∧ E/N ∧ V_E/N",
            "V_S/V148^I ∧ E/N ∧ E/G ∧ E/N ∧ V_E/N",
            "V_S/F1 ∧ E/F1 ∧ E/N ∧ E/G ∧ E/N ∧ V_E/N",
            "V_S/N ∧ E/N ∧ E/G ∧ E/N ∧ V_E/E12^T",
            "V_S/N ∧ E/N ∧ E/G ∧ E/N ∧ E/F4 ∧ V_E/E34^S",
            "V_S/N ∧ E/N ∧ E/G ∧ E/N ∧ E/E34^LS ∧ V_E/E34^S",
        ] {
            let s: ContactSituation = text.parse().unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(s.to_string(), text);
            assert_eq!(s.to_ascii().parse::<ContactSituation>().unwrap(), s);
        }
    }

    #[test]
    fn neighbouring_equal_states_merge_into_one_area() {
        let s: ContactSituation = "V_S/F1 & E/F1 & E/F1 & E/N & E/G & E/G & E/N & V_E/N".parse().unwrap();
        assert_eq!(s.to_ascii(), "V_S/F1 & E/F1 & E/N & E/G & E/N & V_E/N");
    }

    #[test]
    fn combinations_fig2_does_not_list_are_rejected() {
        for bad in [
            "E/V148^LS",
            "V_S/F1^S",
            "E/E14^S",
            "E/E14^PT",
            "V_S/E14^LS",
            "E/F1^T",
            "X/F1",
            "V_S/Q1",
            "V_S/F",
        ] {
            assert!(bad.parse::<ContactState>().is_err(), "{bad} should be rejected");
        }
        let e = ContactState::new(
            CablePrimitive::Edge,
            EnvPrimitive::Vertex("V148".into()),
            Stability::Stable,
            Dimension::Line,
        );
        assert!(matches!(e, Err(NotationError::NotMeaningful(_))));
    }

    #[test]
    fn face_numbers_follow_the_naming_scheme() {
        assert_eq!(face_numbers("F12"), Some(vec![12]));
        assert_eq!(face_numbers("E14"), Some(vec![1, 4]));
        assert_eq!(face_numbers("E14b"), Some(vec![1, 4]));
        assert_eq!(face_numbers("E4_12"), Some(vec![4, 12]));
        assert_eq!(face_numbers("V148"), Some(vec![1, 4, 8]));
        assert_eq!(face_numbers("V1_4_12"), Some(vec![1, 4, 12]));
        assert_eq!(face_numbers("E1"), None);
        assert_eq!(face_numbers("G"), None);
    }

    #[test]
    fn manipulated_part_is_what_fig7_writes() {
        let s: ContactSituation = "V_S/N & E/N & E/G & E/N & E/E34^LS & V_E/E34^S".parse().unwrap();
        let a: Vec<String> =
            s.manipulated_part(crate::dlo::CableEnd::Start).iter().map(|x| x.to_string()).collect();
        let b: Vec<String> =
            s.manipulated_part(crate::dlo::CableEnd::End).iter().map(|x| x.to_string()).collect();
        assert_eq!(a, ["V_S/N", "E/N", "E/G"]);
        assert_eq!(b, ["E/G", "E/N", "E/E34^LS", "V_E/E34^S"]);
    }

    #[test]
    fn a_face_beside_an_edge_of_it_in_one_area_is_no_new_contact() {
        let part =
            |t: &str| -> Vec<ContactState> { t.parse::<ContactSituation>().unwrap().states().to_vec() };
        // Paper §4: no surface added or removed, no change of type.
        assert!(same_contact(
            &part("E/G & E/N & E/F4 & E/E34^LS & V_E/E34^S"),
            &part("E/G & E/N & E/E34^LS & V_E/E34^S")
        ));
        assert!(same_contact(
            &part("E/G & E/N & E/E34^LS & E/F4 & E/E34^LS & V_E/E34^S"),
            &part("E/G & E/N & E/E34^LS & V_E/E34^S")
        ));
        // The body on F4 beside the end on E34: a new contact of the body (E/F).
        assert!(!same_contact(&part("E/G & E/N & E/F4 & V_E/E34^S"), &part("E/G & E/N & V_E/E34^S")));
        // E/F to E/E: a change of type.
        assert!(!same_contact(
            &part("E/G & E/N & E/F4 & V_E/E34^S"),
            &part("E/G & E/N & E/E34^LS & V_E/E34^S")
        ));
        // A face of another edge, or one in another area, stays.
        assert!(!same_contact(
            &part("E/G & E/N & E/F5 & E/E34^LS & V_E/E34^S"),
            &part("E/G & E/N & E/E34^LS & V_E/E34^S")
        ));
        assert!(!same_contact(
            &part("E/G & E/F4 & E/N & E/E34^LS & V_E/E34^S"),
            &part("E/G & E/N & E/E34^LS & V_E/E34^S")
        ));
        // A crossing covers nothing: the body laid onto both faces of a
        // ridge, or from the floor onto the wall, touches new surfaces.
        assert!(!same_contact(&part("E/G & E/N & E/E23^PS"), &part("E/G & E/N & E/F2 & E/E23^PS & E/F3")));
        assert!(!same_contact(&part("E/G & E/N & E/F3 & E/E34^PS"), &part("E/G & E/N & E/E34^PS & E/F4")));
    }
}
