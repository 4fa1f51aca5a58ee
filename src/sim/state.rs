//! The mutable simulation state and the scratch workspace.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::banded::BandedMatrix;
use super::contacts::{ContactMemory, Pairs};
use super::model::{RodModel, SimError};
use super::{step, Environment, FreeSpace, StepOptions, StepReport, Wrench};

/// Whether a contact's friction holds it in place or lets it slide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionState {
    /// The tangential force is below mu N: the contact point does not slide.
    Stick,
    /// The tangential force is at mu N: the contact point slides.
    Slip,
}

/// One contact between a cable capsule and the environment, at equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Segment index (between nodes `segment` and `segment + 1`).
    pub segment: usize,
    /// Parameter of the contact point along the segment, in [0, 1].
    pub t: f64,
    /// The environment's convex piece touched (`Proximity::piece`).
    pub piece: usize,
    /// Closest point of the environment's surface, m (world).
    pub surface_point: Point3<f64>,
    /// Unit surface normal into free space (world).
    pub normal: Vector3<f64>,
    /// The surface point is on an edge or a vertex (a point contact).
    pub rounded: bool,
    /// Normal force on the cable, N (>= 0).
    pub normal_force: f64,
    /// Friction force on the cable, N (world, tangent to the surface).
    pub friction_force: Vector3<f64>,
    /// Stick or slip.
    pub friction: FrictionState,
    /// Depth of the capsule inside the surface, m (>= 0).
    pub penetration: f64,
    /// Friction memory: the stretch of the tangential stick spring (contact
    /// point minus anchor, tangent to the surface), m.
    pub spring: Vector3<f64>,
    /// Normal and tangential penalty stiffness of this contact, N/m.
    pub stiffness: f64,
}

/// One accepted increment: the gripper's motion (translation, m; rotation
/// vector in the gripper frame, rad) and every node's displacement (m).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LastStep {
    pub translation: Vector3<f64>,
    pub rotation: Vector3<f64>,
    pub nodes: Vec<Vector3<f64>>,
}

/// Everything about a simulated cable that changes (MuJoCo's mjData): node
/// positions, the gripper pose, the contacts with their friction memory.
///
/// A state is the *whole* history a motion depends on: [`step`] from a
/// state is a function of (environment, model, options, state, target)
/// alone, bit for bit, whatever the [`Workspace`] or world ran before (see
/// [`World`]), so assigning `world.state = s.clone()` restarts a world
/// exactly at `s` (what the net builder does for every particle and
/// candidate). Two kinds of history are kept here, for different reasons:
/// - physical: the contacts' friction memory (each site's stick-spring
///   stretch, i.e. its anchor, its lagged normal force and plane, stick or
///   slip) and the contacts' penalty stiffnesses. Coulomb friction is
///   path-dependent: the same nodes and pose held by different anchors are
///   different equilibria with different futures (a stuck end resists a
///   push by its spring, a sliding one does not), so the anchors must
///   travel with a particle's state;
/// - numerical: the secant predictor (`last_step`) and `at_rest`. The
///   predictor is only Newton's starting point: with or without it an
///   increment converges to the same equilibrium within the solver
///   tolerance (tested: `predictor_changes_no_outcome`), and it is kept
///   here rather than in the workspace so that a copied state also
///   reproduces a run bit for bit (a program executed in one world and the
///   net's particles, which are states copied from node to node, take the
///   same iterations).
#[derive(Clone, Debug, PartialEq)]
pub struct RodState {
    /// Node positions x_0..x_n, m (world). After setting them by hand,
    /// call [`RodState::forget_environment`].
    pub nodes: Vec<Vector3<f64>>,
    /// The gripper pose: translation = grip point (m), +x axis = cable
    /// tangent toward the manipulated end.
    pub pose: Isometry3<f64>,
    /// Contacts at the last equilibrium.
    pub contacts: Vec<Contact>,
    /// The gripper wrench at the last equilibrium (what the sensor read when
    /// the last motion stopped), in the frame of the clamped section
    /// (`pose`; a perturbed world's robot gripper holds that section turned
    /// by `exec::PerturbedWorld::hold`, which keeps its magnitude), N and
    /// N m; None for a state that is no solved equilibrium (a straight
    /// start, nodes set by hand).
    pub wrench: Option<Wrench>,
    /// The friction memory of those contacts.
    pub(crate) memory: ContactMemory,
    /// How the last accepted increment moved the gripper and the nodes:
    /// the secant predictor of the next one.
    pub(crate) last_step: Option<LastStep>,
    /// Whether the nodes are an equilibrium the solver reached (not a
    /// straight start): only then does an increment that moves them far
    /// count as a jump to a distant equilibrium.
    pub(crate) at_rest: bool,
}

fn check_pose(pose: &Isometry3<f64>) -> Result<(), SimError> {
    let q = pose.rotation.quaternion();
    if pose.translation.vector.iter().chain(q.coords.iter()).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SimError::Input { field: "gripper_pose", expected: "finite position and orientation" })
    }
}

pub(crate) fn validate_pose(pose: &Isometry3<f64>) -> Result<(), SimError> {
    check_pose(pose)
}

impl RodState {
    /// Whether the state carries a secant predictor (how the last
    /// accepted increment moved it): a warm start for the next increment,
    /// not physics.
    pub fn has_predictor(&self) -> bool {
        self.last_step.is_some()
    }

    /// Drops the secant predictor, as if the cable had come to rest by
    /// another path (the friction memory, which is physics, stays).
    pub fn forget_predictor(&mut self) {
        self.last_step = None;
    }

    /// The cable straight along the gripper's x axis through the grip point.
    pub fn new_straight(model: &RodModel, pose: &Isometry3<f64>) -> Result<Self, SimError> {
        check_pose(pose)?;
        let dir = pose.rotation * Vector3::x() * model.index_sign;
        let p = pose.translation.vector;
        let s_grip = model.arc_length(model.grip_node);
        let nodes = (0..model.nodes()).map(|i| p + dir * (model.arc_length(i) - s_grip)).collect();
        Ok(RodState {
            nodes,
            pose: *pose,
            contacts: Vec::new(),
            wrench: None,
            memory: ContactMemory::default(),
            last_step: None,
            at_rest: false,
        })
    }

    /// The cable at static equilibrium in free space, hanging from the
    /// gripper at `pose` (solved from straight), ready for use in any
    /// environment. The report says whether the solve converged.
    pub fn new_hanging(
        model: &RodModel,
        pose: &Isometry3<f64>,
        ws: &mut Workspace,
        opts: &StepOptions,
    ) -> Result<(Self, StepReport), SimError> {
        let mut state = Self::new_straight(model, pose)?;
        let report = step(&FreeSpace, model, &mut state, ws, pose, opts)?;
        // The contact search's memory is of free space; the caller will use
        // the state in its own environment. The hanging cable's wrench is
        // its own weight's, wherever it is used.
        state.forget_environment();
        state.wrench = Some(report.wrench);
        Ok((state, report))
    }

    /// Forgets what the contact search knows about the environment, and that
    /// the nodes are an equilibrium; call it before using this state with a
    /// different environment or after setting its nodes by hand.
    pub fn forget_environment(&mut self) {
        self.at_rest = false;
        self.wrench = None;
        self.contacts.clear();
        self.memory.clear();
        self.last_step = None;
    }

    /// Checks that the state fits `model` and holds finite numbers.
    pub fn validate(&self, model: &RodModel) -> Result<(), SimError> {
        if self.nodes.len() != model.nodes() {
            return Err(SimError::StateMismatch { expected: model.nodes(), found: self.nodes.len() });
        }
        if !self.nodes.iter().all(|v| v.iter().all(|c| c.is_finite())) {
            return Err(SimError::Input { field: "nodes", expected: "finite node positions" });
        }
        check_pose(&self.pose)
    }

    /// Position of a cable end, m.
    pub fn end_position(&self, model: &RodModel, end: crate::dlo::CableEnd) -> Vector3<f64> {
        self.nodes[model.end_node(end)]
    }

    /// A cable end's position, m, and its outward unit tangent (along the
    /// end segment).
    pub fn end_point(&self, model: &RodModel, end: crate::dlo::CableEnd) -> (Point3<f64>, Vector3<f64>) {
        let i = model.end_node(end);
        let next = if i == 0 { 1 } else { i - 1 };
        let tip = self.nodes[i];
        (Point3::from(tip), (tip - self.nodes[next]).normalize())
    }

    /// Largest relative deviation of a segment length from its rest length.
    pub fn max_strain(&self, model: &RodModel) -> f64 {
        model
            .rest_lengths
            .iter()
            .enumerate()
            .map(|(j, l)| ((self.nodes[j + 1] - self.nodes[j]).norm() / l - 1.0).abs())
            .fold(0.0, f64::max)
    }
}

/// Reused buffers of the solver (no allocation in the Newton loop once they
/// have grown to the rod's size). One per thread.
///
/// Scratch only: every buffer is written before it is read in each
/// increment (the contact list and friction sites are rebuilt from the
/// state's memory, the Hessians reset, the Levenberg shift lives for one
/// Newton run), so nothing a workspace held for an earlier motion or
/// another state changes a later step. Anything that should carry over
/// between increments belongs in [`RodState`].
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    pub(crate) x: Vec<Vector3<f64>>,
    pub(crate) x_start: Vec<Vector3<f64>>,
    pub(crate) x_trial: Vec<Vector3<f64>>,
    pub(crate) delta: Vec<Vector3<f64>>,
    pub(crate) grad: Vec<Vector3<f64>>,
    pub(crate) grad_trial: Vec<Vector3<f64>>,
    pub(crate) rhs: Vec<f64>,
    pub(crate) hessian: BandedMatrix,
    pub(crate) hessian_trial: BandedMatrix,
    /// The Cholesky factor of the (shifted) Hessian.
    pub(crate) factor: BandedMatrix,
    pub(crate) contacts: Vec<Contact>,
    pub(crate) memory: ContactMemory,
    pub(crate) pairs: Pairs,
    /// The natural curvature's frame of the increment being solved.
    pub(crate) rest: super::natural::RestFrame,
}

impl Workspace {
    /// An empty workspace; buffers grow on first use.
    pub fn new() -> Self {
        Self::default()
    }

    pub(crate) fn resize(&mut self, nodes: usize) {
        for v in [
            &mut self.x,
            &mut self.x_start,
            &mut self.x_trial,
            &mut self.delta,
            &mut self.grad,
            &mut self.grad_trial,
        ] {
            v.resize(nodes, Vector3::zeros());
        }
        self.rhs.resize(3 * nodes, 0.0);
    }
}

/// Runs `step` on a world that owns its environment, model, state and
/// workspace: the convenience wrapper for callers that simulate one cable.
///
/// The environment, model and options are not changed by a step and the
/// workspace is scratch, so a world is its state: setting `state` (to a
/// clone of another world's, of the same model) makes it behave exactly as
/// a fresh world given that state (`tests/exec_world_reuse.rs`).
pub struct World<E: Environment> {
    /// The environment.
    pub env: E,
    /// The discretised cable.
    pub model: RodModel,
    /// The cable's state.
    pub state: RodState,
    /// Scratch buffers.
    pub workspace: Workspace,
    /// Solver options.
    pub options: StepOptions,
}

impl<E: Environment> World<E> {
    /// A world with the cable straight at `pose`.
    pub fn new(env: E, model: RodModel, pose: &Isometry3<f64>) -> Result<Self, SimError> {
        let state = RodState::new_straight(&model, pose)?;
        Ok(World { env, model, state, workspace: Workspace::new(), options: StepOptions::default() })
    }

    /// Moves the gripper to `target` (see [`step`]).
    pub fn move_to(&mut self, target: &Isometry3<f64>) -> Result<StepReport, SimError> {
        step(&self.env, &self.model, &mut self.state, &mut self.workspace, target, &self.options)
    }
}
