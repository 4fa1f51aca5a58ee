//! The deformable linear object: the immutable cable model and how it is gripped.

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s^2.
pub const GRAVITY: f64 = 9.81;

/// The cable model (never changes during a simulation; all state lives in
/// `sim::RodState`). An isotropic, inextensible Kirchhoff rod. SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dlo {
    /// Arc length, m.
    pub length: f64,
    /// Radius of the cross-section (contact capsules), m.
    pub radius: f64,
    /// Bending stiffness EI, N m^2.
    pub bending_stiffness: f64,
    /// Mass per unit length, kg/m.
    pub mass_per_length: f64,
    /// Coulomb friction coefficient against the environment, dimensionless.
    pub friction: f64,
    /// Number of segments n of the discretisation (n + 1 nodes).
    pub segments: usize,
    /// Natural (plastic) curvature, 1/m, uniform along the cable: the two
    /// components in the plane normal to the cable, in the frame carried from
    /// the gripped section. Zero for a straight cable.
    pub rest_curvature: [f64; 2],
}

/// Which end of the cable: V_S (start, node 0) or V_E (end, node n).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CableEnd {
    /// V_S, the start end (node 0).
    Start,
    /// V_E, the other end (node n).
    End,
}

/// How the gripper holds the cable: at `distance` (m, arc length) from the
/// manipulated end `end`. The gripper frame's +x axis is the cable tangent
/// at the grip point, pointing toward the manipulated end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grip {
    /// The end the gripper manipulates.
    pub end: CableEnd,
    /// Arc length from that end to the grip point, m.
    pub distance: f64,
}

/// A cable parameter that is out of its physical range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cable parameter `{field}` = {value}: {expected}")]
pub struct DloError {
    /// The offending field's name, as in the scene file.
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

/// The most segments a cable may be discretised into. The bending
/// stiffness's condition number grows as the fourth power of the segment
/// count: a 0.4 m cantilever (EI 0.004 N m^2) converges in 3 Newton
/// iterations at 2000 segments, and at 4000 Newton no longer reaches the
/// solver's tolerance in double precision (the iteration limit, after
/// 23 s).
pub const MAX_SEGMENTS: usize = 2000;

impl Dlo {
    /// Checks every parameter: finite, positive where it must be, 2 to
    /// [`MAX_SEGMENTS`] segments, radius small against the length.
    pub fn validate(&self) -> Result<(), DloError> {
        let positive = |field: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(DloError { field, value, expected: "a finite number > 0" })
            }
        };
        positive("length", self.length)?;
        positive("radius", self.radius)?;
        positive("bending_stiffness", self.bending_stiffness)?;
        positive("mass_per_length", self.mass_per_length)?;
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(DloError {
                field: "friction",
                value: self.friction,
                expected: "a finite number >= 0",
            });
        }
        if self.segments < 2 {
            return Err(DloError { field: "segments", value: self.segments as f64, expected: "at least 2" });
        }
        if self.segments > MAX_SEGMENTS {
            return Err(DloError {
                field: "segments",
                value: self.segments as f64,
                expected: "at most 2000 (the bending stiffness's conditioning grows as n^4)",
            });
        }
        for k in self.rest_curvature {
            if !k.is_finite() {
                return Err(DloError { field: "rest_curvature", value: k, expected: "finite values (1/m)" });
            }
        }
        if self.radius * 4.0 > self.length {
            return Err(DloError {
                field: "radius",
                value: self.radius,
                expected: "at most a quarter of the length",
            });
        }
        Ok(())
    }

    /// Weight of the whole cable, N.
    pub fn weight(&self) -> f64 {
        self.mass_per_length * self.length * GRAVITY
    }
}

impl Grip {
    /// Checks that the grip point lies on the cable of length `length` (m).
    pub fn validate(&self, length: f64) -> Result<(), DloError> {
        if self.distance.is_finite() && self.distance >= 0.0 && self.distance <= length {
            Ok(())
        } else {
            Err(DloError {
                field: "grip_distance",
                value: self.distance,
                expected: "within [0, cable length]",
            })
        }
    }
}
