//! What the simulator needs to know of the environment, and the scene's
//! answers.
//!
//! The contact energy of the solver is a function of the node positions
//! only: every evaluation asks the environment for the exact distance from
//! a node to a piece of it, and for the convex edges a segment may lie
//! across (DESIGN §4). [`Scene`] answers from its own collision geometry
//! (`scene::Scene::surface_point` and friends); tests implement the trait
//! analytically.

use nalgebra::{Point3, Vector3};

use crate::scene::{Scene, SurfaceFeature};

/// The surface of one piece of the environment near a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity {
    /// Index of the piece (stable for a given environment).
    pub piece: usize,
    /// Closest point on the piece's surface, m.
    pub surface_point: Point3<f64>,
    /// Unit normal of the surface at `surface_point`, pointing into free
    /// space (toward the query point when it is outside).
    pub normal: Vector3<f64>,
    /// Signed distance from the query point to the surface, m; negative
    /// inside the piece.
    pub distance: f64,
    /// Whether the closest surface point lies on an edge or a vertex of the
    /// piece, where the normal turns as the query point moves.
    pub rounded: bool,
    /// On an edge, its unit direction (along which the normal does not
    /// turn); zero on a face or a vertex.
    pub edge: Vector3<f64>,
}

/// An edge of a piece where its surface turns outward: a cable segment
/// lying across it touches it between the segment's nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeCandidate {
    /// The piece.
    pub piece: usize,
    /// The edge's index within the piece (stable for a given environment).
    pub edge: usize,
    /// Its end points, m.
    pub ends: [Vector3<f64>; 2],
}

/// The environment as the simulator sees it: pieces (convex solids, or the
/// triangles of a mesh) with exact point distances and convex edges.
pub trait Environment: Sync {
    /// Appends every piece whose surface lies within `max_dist` (m) of `p`.
    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>);

    /// The exact distance from `p` to one piece, whatever the distance.
    fn piece_proximity(&self, piece: usize, p: &Point3<f64>) -> Proximity;

    /// Appends every convex edge that may come within `max_dist` (m) of
    /// the segment [a, b] (a superset is fine: the solver measures).
    fn edges_near(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<EdgeCandidate>);

    /// Whether `p` lies inside (or on) a solid.
    fn contains_point(&self, p: &Point3<f64>) -> bool;

    /// A lower bound on the distance from `p` to the nearest piece, m
    /// (infinite when there is none): how far a node may move before it can
    /// touch anything.
    fn clearance(&self, p: &Point3<f64>) -> f64;
}

/// Free space: nothing to touch.
#[derive(Clone, Copy, Debug, Default)]
pub struct FreeSpace;

impl Environment for FreeSpace {
    fn point_proximity(&self, _: &Point3<f64>, _: f64, _: &mut Vec<Proximity>) {}
    fn piece_proximity(&self, _: usize, p: &Point3<f64>) -> Proximity {
        // No piece exists to be asked about; answer "infinitely far".
        Proximity {
            piece: 0,
            surface_point: *p,
            normal: Vector3::z(),
            distance: f64::INFINITY,
            rounded: false,
            edge: Vector3::zeros(),
        }
    }
    fn edges_near(&self, _: &Point3<f64>, _: &Point3<f64>, _: f64, _: &mut Vec<EdgeCandidate>) {}
    fn contains_point(&self, _: &Point3<f64>) -> bool {
        false
    }
    fn clearance(&self, _: &Point3<f64>) -> f64 {
        f64::INFINITY
    }
}

/// A borrowed environment is one too: many simulations can share one scene.
impl<E: Environment + ?Sized> Environment for &E {
    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        (**self).point_proximity(p, max_dist, out)
    }
    fn piece_proximity(&self, piece: usize, p: &Point3<f64>) -> Proximity {
        (**self).piece_proximity(piece, p)
    }
    fn edges_near(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<EdgeCandidate>) {
        (**self).edges_near(a, b, max_dist, out)
    }
    fn contains_point(&self, p: &Point3<f64>) -> bool {
        (**self).contains_point(p)
    }
    fn clearance(&self, p: &Point3<f64>) -> f64 {
        (**self).clearance(p)
    }
}

fn proximity(piece: usize, s: crate::scene::SurfacePoint) -> Proximity {
    Proximity {
        piece,
        surface_point: s.point,
        normal: s.normal,
        distance: s.distance,
        rounded: s.feature != SurfaceFeature::Face,
        edge: s.edge,
    }
}

impl Environment for Scene {
    fn point_proximity(&self, p: &Point3<f64>, max_dist: f64, out: &mut Vec<Proximity>) {
        self.surfaces_near(p, max_dist, |i, s| out.push(proximity(i, s)));
    }

    fn piece_proximity(&self, piece: usize, p: &Point3<f64>) -> Proximity {
        proximity(piece, self.surface_point(piece, p))
    }

    fn edges_near(&self, a: &Point3<f64>, b: &Point3<f64>, max_dist: f64, out: &mut Vec<EdgeCandidate>) {
        self.convex_edges_near(a, b, max_dist, |piece, edge, ends| {
            out.push(EdgeCandidate { piece, edge, ends: *ends })
        });
    }

    fn contains_point(&self, p: &Point3<f64>) -> bool {
        Scene::contains_point(self, p)
    }

    fn clearance(&self, p: &Point3<f64>) -> f64 {
        self.clearance_bound(p)
    }
}
