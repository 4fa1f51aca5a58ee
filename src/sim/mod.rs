//! Quasi-static cable simulation with contact and friction (DESIGN §4).
//!
//! Model and state apart, as MuJoCo's mjModel and mjData: [`RodModel`] (the
//! immutable discretised [`Dlo`](crate::dlo::Dlo) and its grip) and an
//! [`Environment`] never change; [`RodState`] holds everything that does;
//! [`Workspace`] is scratch memory. [`step`] moves the gripper and returns a
//! [`StepReport`].
//!
//! Method, in short: nodes x_0..x_n with discrete-elastic-rod bending
//! (isotropic, twist-free) relative to a rest curvature carried by a
//! transported frame (`natural`, lagged once per increment), gravity
//! lumped on nodes, an axial penalty for inextensibility, the clamp as
//! boundary half-cells. Each gripper increment minimises one incremental
//! potential that stays fixed during its Newton solve (`increment`):
//! elastic + gravity + contact + friction. Contact is a quadratic penalty on
//! the exact distance from each node and each segment to the scene's convex
//! pieces and edges (`contacts`), re-measured at every evaluation, with a
//! stiffness that follows the cable's load scale and is raised until no
//! capsule penetrates more than 1 % of the radius. Friction is a smoothed
//! (Huber) Coulomb dissipation per contact site whose normal force and
//! tangent plane are lagged for the whole solve; a few outer rounds, with a
//! per-site secant, bring the lagged normal forces into agreement with the
//! solution's. Newton runs on the banded Hessian ([`banded`]: block
//! Cholesky with an adaptive Levenberg shift), with a backtracking line
//! search on that one function and a trust region bounded by the clearance
//! to the scene, so it is a descent method and cannot cycle. An increment
//! whose equilibrium is not near the last one is followed by continuation:
//! halved, and at the smallest size solved as a snap-through (more
//! iterations, friction anchors set where the cable lands) and reported
//! with the energy it released (see [`step`]). Friction is path-dependent:
//! its anchors are carried in [`RodState`] from increment to increment.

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
