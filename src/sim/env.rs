//! What the simulator needs to know of the environment.
//!
//! The simulator never calls a collision library itself: it asks an
//! [`Environment`] for the surface near each capsule. `scene::Scene`
//! implements it with parry3d-f64; tests may implement it analytically.

use nalgebra::{Point3, Vector3};

/// One piece of environment surface near a query point or segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity {
    /// Parameter in [0, 1] of the closest point along the query segment
    /// (0 for a point query).
    pub t: f64,
    /// Closest point on the environment's surface, m.
    pub surface_point: Point3<f64>,
    /// Unit normal of the surface at `surface_point`, pointing into free
    /// space (toward the query).
    pub normal: Vector3<f64>,
    /// Distance from the query's axis to the surface, m; negative when the
    /// axis is inside a solid.
    pub distance: f64,
    /// Index of the convex piece touched (stable for a given environment).
    pub piece: usize,
    /// Whether the closest surface point lies on an edge or a vertex of the
    /// piece, where the normal turns as the query moves (the simulator then
    /// models the contact as one with that point, not with a plane).
    pub rounded: bool,
}

/// The environment as the simulator sees it: a union of solids with a
/// surface that can be queried for proximity.
pub trait Environment: Sync {
    /// Appends to `out` one candidate per convex piece whose surface lies
    /// within `max_dist` (m) of the segment [a, b].
    fn segment_proximity(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>);

    /// Appends to `out` one candidate per convex piece whose surface lies
    /// within `max_dist` (m) of the point `p`.
    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>);

    /// Whether `p` lies inside (or on) a solid.
    fn contains_point(&self, p: &Point3<f64>) -> bool;
}

/// Free space: nothing to touch.
#[derive(Clone, Copy, Debug, Default)]
pub struct FreeSpace;

impl Environment for FreeSpace {
    fn segment_proximity(&self, _: &Point3<f64>, _: &Point3<f64>, _: f64, _: &mut Vec<Proximity>) {}
    fn point_proximity(&self, _: &Point3<f64>, _: f64, _: &mut Vec<Proximity>) {}
    fn contains_point(&self, _: &Point3<f64>) -> bool {
        false
    }
}

/// A borrowed environment is one too: many simulations can share one scene.
impl<E: Environment + ?Sized> Environment for &E {
    fn segment_proximity(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        (**self).segment_proximity(a, b, max_dist, out)
    }

    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        (**self).point_proximity(p, max_dist, out)
    }

    fn contains_point(&self, p: &Point3<f64>) -> bool {
        (**self).contains_point(p)
    }
}
