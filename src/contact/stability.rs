//! Stability classes of edges and vertices from geometry (paper §2), with
//! the critical free-space angle derived from stiffness, friction and the
//! free length of the cable.
//!
//! # The critical angle
//!
//! Take the cable's end sliding on face A toward a concave edge whose other
//! face B rises from A by θ = 180° − α (α is the free-space angle). The end
//! carries no moment, so the cable pushes on it with a force along its
//! tangent there, inclined by β below the plane of A. At the edge, the end
//! slides on up face B when that force's component along B's rising
//! direction beats friction on B:
//!
//! ```text
//! cos(β + θ) > μ sin(β + θ)   ⟺   β + θ < 90° − φ,   φ = atan μ
//! ```
//!
//! so the end wedges in the edge (stable) iff θ ≥ 90° − φ − β, i.e.
//!
//! ```text
//! α ≤ α_c = 90° + atan(μ) + β.
//! ```
//!
//! β comes from the cable's stiffness and free length. The gripper holds the
//! cable at ψ to face A (the paper's 45°) a free length ℓ from the end; the
//! transfer motion after establishing the contact presses the end down by d,
//! which takes a tip force N ≈ 3 EI d / ℓ³ (a cantilever) and turns the
//! tangent at the end toward A by N ℓ² / (2 EI) = 3 d / (2 ℓ) rad. Hence
//! β = ψ − 3 d / (2 ℓ), kept within [0, ψ]: a short, stiff stretch keeps the
//! grip angle, a long or hard-pressed one lies flat on A (β → 0, α_c → 90° +
//! atan μ, the purely frictional wedge). Gravity on the free stretch is small
//! against N for the cables here and is left out. The radius does not enter:
//! the condition is one on force directions, and the spherical cap of the
//! end meets face B along B's normal whatever its radius.
//!
//! # Convex edges
//!
//! At a convex edge face B falls away from A by the drop δ = α − 180°.
//! Once the end is just past the edge, on B, the straight stretch behind it
//! rises back toward the grip at an angle between β (pressed) and ψ (the
//! press relaxed as B falls away). If that angle exceeds δ the stretch
//! clears the edge: only the end touches, it lands on B and slides on
//! there, a known neighbour: transient, like a flat concave edge (the
//! paper's 195° edge E23 for the paper's cable, β ≈ 31°). Otherwise the
//! body comes down on the edge while the end hangs free or reaches B,
//! depending on bending and friction, which is not known a priori:
//! in-stable (every 270° edge). The rule takes the lower bound β, so it errs
//! toward in-stable. The paper calls every convex edge in-stable; that is
//! this rule's limit β → 0, a cable lying flat. The rule is about the end: a
//! body lying along a convex edge stays in-stable (Fig. 2's E/E^LI), see
//! [`super::classify()`].
//!
//! A vertex with a convex edge is in-stable: where the end goes on from it
//! (along which edge, onto which face) depends on the face it arrived from.
//! A vertex with only concave edges takes the class of its most holding
//! edge: an end arriving there is caught in the corner of any stable edge,
//! at the vertex or along that edge next to it (which of them depends on
//! the arrival), and passes on only where every edge lets it (V124: the
//! 165° E12 is transient, but E14 and E24 hold the end at the wall).

use super::state::Stability;

/// What the critical angle depends on. SI units, angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StabilityParams {
    /// Coulomb friction coefficient μ between cable and environment.
    pub friction: f64,
    /// Bending stiffness EI, N m^2.
    pub bending_stiffness: f64,
    /// Free length ℓ between the grip and the manipulated end, m.
    pub free_length: f64,
    /// Angle ψ between the gripped cable and the face it slides on, degrees.
    pub grip_angle_deg: f64,
    /// How far the transfer motion presses the end into the face, d, m.
    pub press_depth: f64,
}

/// The paper's grip angle to the contacted face, degrees (its Fig. 3/4 setup).
pub const NOMINAL_GRIP_ANGLE_DEG: f64 = 45.0;
/// The paper's transfer after establishing a contact, m (Fig. 7: 1 cm).
pub const NOMINAL_PRESS_DEPTH: f64 = 0.01;

impl StabilityParams {
    /// The parameters for a cable gripped `free_length` (m) from its
    /// manipulated end at the paper's grip angle and transfer depth.
    pub fn nominal(dlo: &crate::dlo::Dlo, free_length: f64) -> Self {
        StabilityParams {
            friction: dlo.friction,
            bending_stiffness: dlo.bending_stiffness,
            free_length,
            grip_angle_deg: NOMINAL_GRIP_ANGLE_DEG,
            press_depth: NOMINAL_PRESS_DEPTH,
        }
    }

    /// The tangent's inclination β at the end, degrees (see the module docs).
    pub fn end_inclination_deg(&self) -> f64 {
        let turn = 1.5 * self.press_depth / self.free_length.max(1e-9);
        (self.grip_angle_deg - turn.to_degrees()).clamp(0.0, self.grip_angle_deg.max(0.0))
    }
}

/// The critical free-space angle α_c in degrees: a concave edge at most this
/// wide holds the cable's end (stable), a wider one lets it slide on (transient).
pub fn critical_free_angle_deg(p: &StabilityParams) -> f64 {
    90.0 + p.friction.max(0.0).atan().to_degrees() + p.end_inclination_deg()
}

/// The stability class of an edge from its free-space angle (degrees) and
/// convexity (see the module docs for both rules).
pub fn edge_stability(free_angle_deg: f64, convex: bool, p: &StabilityParams) -> Stability {
    if convex {
        if free_angle_deg - 180.0 < p.end_inclination_deg() {
            Stability::Transient
        } else {
            Stability::Instable
        }
    } else if free_angle_deg <= critical_free_angle_deg(p) {
        Stability::Stable
    } else {
        Stability::Transient
    }
}

/// The stability class of a vertex from its edges (free-space angle in
/// degrees, convexity): in-stable if any edge is convex, else the class of
/// its most holding edge (see the module docs).
pub fn vertex_stability(edges: &[(f64, bool)], p: &StabilityParams) -> Stability {
    if edges.is_empty() || edges.iter().any(|&(_, convex)| convex) {
        return Stability::Instable;
    }
    edges.iter().map(|&(angle, _)| edge_stability(angle, false, p)).min().unwrap_or(Stability::Instable)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_cable() -> StabilityParams {
        // DESIGN §6 cable, gripped 6 cm from the end at 45°, pressed 1 cm.
        StabilityParams {
            friction: 0.3,
            bending_stiffness: 0.004,
            free_length: 0.06,
            grip_angle_deg: 45.0,
            press_depth: 0.01,
        }
    }

    #[test]
    fn frictionless_flat_end_wedges_only_up_to_a_right_angle() {
        // μ = 0 and the end lying flat: B must be at least perpendicular to
        // the push (θ >= 90°), i.e. α <= 90°, by hand.
        let p = StabilityParams { friction: 0.0, press_depth: 1.0, ..paper_cable() };
        assert_eq!(p.end_inclination_deg(), 0.0);
        assert!((critical_free_angle_deg(&p) - 90.0).abs() < 1e-12);
    }

    #[test]
    fn paper_block_edges_get_the_paper_classes() {
        let p = paper_cable();
        // β = 45° − 3·0.01/(2·0.06) rad = 45° − 14.32° ; α_c = 90 + 16.70 + 30.68.
        let expected = 90.0 + 0.3f64.atan().to_degrees() + 45.0 - (0.25f64).to_degrees();
        assert!((critical_free_angle_deg(&p) - expected).abs() < 1e-9);
        // E12.
        assert_eq!(edge_stability(165.0, false, &p), Stability::Transient);
        // E23 drops 15° < β = 30.68°: the end lands on F3.
        assert_eq!(edge_stability(195.0, true, &p), Stability::Transient);
        assert_eq!(edge_stability(270.0, true, &p), Stability::Instable);
        // E14, E24, E34.
        assert_eq!(edge_stability(90.0, false, &p), Stability::Stable);
        // V148: E14 and E18 concave at 90°, E48 convex at 270°.
        assert_eq!(vertex_stability(&[(90.0, false), (90.0, false), (270.0, true)], &p), Stability::Instable);
        assert_eq!(vertex_stability(&[(90.0, false), (90.0, false), (90.0, false)], &p), Stability::Stable);
        // V124: E12 (165°, T), E14 and E24 (90°, S): held at the wall.
        assert_eq!(vertex_stability(&[(165.0, false), (90.0, false), (90.0, false)], &p), Stability::Stable);
        // Two flat creases meeting: the end slides on.
        assert_eq!(vertex_stability(&[(170.0, false), (175.0, false)], &p), Stability::Transient);
    }

    #[test]
    fn a_flatter_cable_clears_a_shallow_convex_edge() {
        // Pressed hard, the end lies nearly flat (β = 45° − 1.5·0.05/0.06 rad
        // → 0): its tangent line clears even a 15° drop, as the paper has it.
        let flat = StabilityParams { press_depth: 0.05, ..paper_cable() };
        assert_eq!(flat.end_inclination_deg(), 0.0);
        assert_eq!(edge_stability(195.0, true, &flat), Stability::Instable);
        // β = 30.68°: drops of 30° and 31° lie either side of it.
        let p = paper_cable();
        assert_eq!(edge_stability(210.0, true, &p), Stability::Transient);
        assert_eq!(edge_stability(211.0, true, &p), Stability::Instable);
    }

    #[test]
    fn more_friction_or_a_stiffer_stretch_widens_the_stable_range() {
        let p = paper_cable();
        let more_friction = StabilityParams { friction: 0.6, ..p };
        let pressed_less = StabilityParams { press_depth: 0.002, ..p };
        assert!(critical_free_angle_deg(&more_friction) > critical_free_angle_deg(&p));
        assert!(critical_free_angle_deg(&pressed_less) > critical_free_angle_deg(&p));
    }
}
