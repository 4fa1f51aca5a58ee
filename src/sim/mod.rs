//! Quasi-static cable simulation with contact and friction (DESIGN §4).
//!
//! Model and state apart, as MuJoCo's mjModel and mjData: [`RodModel`] (the
//! immutable discretised [`Dlo`](crate::dlo::Dlo) and its grip) and an
//! [`Environment`] never change; [`RodState`] holds everything that does;
//! [`Workspace`] is scratch memory. [`step`] moves the gripper and returns a
//! [`StepReport`].
//!
//! Method, in short: nodes x_0..x_n with discrete-elastic-rod bending
//! (isotropic, twist-free) relative to a rest curvature, gravity lumped on
//! nodes, an axial penalty for inextensibility, the clamp as boundary
//! half-cells; each gripper increment is solved by Newton's method on the
//! banded Hessian (own banded Cholesky), each step turning edges rather than
//! moving nodes linearly, with an energy line search and a step-length cap
//! (the whole step scaled so that no node of a segment with a contact plane
//! moves more than one cable radius per iteration). An increment that finds
//! no equilibrium near the last one, or only one that a node reaches by a
//! jump beyond its rigid motion, is halved, and at the smallest increment
//! taken as a snap-through (see [`step`]). Contacts are
//! linearised as planes from the environment's proximities (queried only for
//! segments that may have reached the surface), with a penalty normal force
//! stiffened per contact until no capsule penetrates more than 1 % of the
//! radius, and Coulomb friction as a stick spring about an anchor capped at
//! mu N (return mapping after each increment, so results depend on the path).

pub mod banded;
pub mod cantilever;
pub(crate) mod contacts;
pub(crate) mod energy;
pub mod env;
pub(crate) mod increment;
pub mod model;
pub(crate) mod natural;
pub mod solver;
pub mod state;

pub use energy::Energies;
pub use env::{EdgeCandidate, Environment, FreeSpace, Proximity};
pub use model::{RodModel, SimError, GRIPPER_RADIUS};
pub use solver::{gripper_collides, step, StepOptions, StepReport, StepStatus, Wrench};
pub use state::{Contact, FrictionState, RodState, Workspace, World};
