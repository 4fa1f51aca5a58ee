//! The quasi-static solve: gripper increments, Newton on the banded Hessian
//! with edge-rotating steps, contact search and refresh, friction return
//! mapping.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use super::banded::BandedMatrix;
use super::energy::{
    evaluate, friction_potential, rest_binormals, ContactPlane, Context, Derivatives, Energies,
};
use super::model::{RodModel, SimError, GRIPPER_RADIUS};
use super::state::{validate_pose, Contact, FrictionState, QueryCache, RodState, Workspace};
use super::{Environment, Proximity};

/// How many times the usual iteration and refresh budgets a snap-through may use.
const SNAP_BUDGET: usize = 4;

/// Solver settings for [`step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepOptions {
    /// Largest gripper translation per increment, m.
    pub max_translation: f64,
    /// Largest gripper rotation per increment, rad.
    pub max_rotation: f64,
    /// Newton iterations allowed per increment.
    pub max_iterations: usize,
    /// Convergence: the largest residual force on a free node must fall
    /// below this fraction of `RodModel::force_scale` (the cable's weight
    /// plus any end force, or the floor set for a cut stretch).
    pub tolerance: f64,
    /// Segments whose capsule is within this distance of the surface get a
    /// linearised contact (active once it penetrates), m.
    pub contact_margin: f64,
    /// Extra distance queried beyond the margin, so that a segment far from
    /// everything is not queried again until it has moved that far, m.
    pub query_lookahead: f64,
    /// Contact-refresh rounds (re-query, re-linearise, re-solve) per increment.
    pub max_refresh_rounds: usize,
    /// An increment in which a contact is made or lost or starts to slip is
    /// redone in halves down to 1 / 2^event_refinement of the full increment.
    pub event_refinement: u32,
    /// An increment that does not converge is halved down to
    /// 1 / 2^max_subdivisions of the full increment before giving up.
    pub max_subdivisions: u32,
    /// Radius of the gripper's collision sphere around the grip point, m:
    /// the paper's 15 mm ([`GRIPPER_RADIUS`]); the stability probe holds the
    /// cable with a thinner clamp inside the bores.
    pub gripper_radius: f64,
    /// A converged increment (from an equilibrium, the gripper moving) that
    /// puts a node farther than this from where the gripper's rigid motion
    /// takes it, beyond that rigid displacement itself, has jumped to a
    /// distant equilibrium: it is redone in halves like one that does not
    /// converge, and at the smallest increment taken as a snap-through, m.
    pub max_node_jump: f64,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            max_translation: 1e-3,
            max_rotation: 1f64.to_radians(),
            // Stick-slip changes at several contacts at once (an end wedged
            // in a corner and dragged along it) take a few hundred.
            max_iterations: 300,
            tolerance: 1e-6,
            contact_margin: 3e-3,
            query_lookahead: 10e-3,
            max_refresh_rounds: 6,
            event_refinement: 2,
            max_subdivisions: 6,
            gripper_radius: GRIPPER_RADIUS,
            max_node_jump: 5e-3,
        }
    }
}

impl StepOptions {
    fn validate(&self) -> Result<(), SimError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.max_translation) || !pos(self.max_rotation) {
            return Err(SimError::Input {
                field: "max_translation/max_rotation",
                expected: "finite and > 0",
            });
        }
        if !pos(self.tolerance) || !pos(self.contact_margin) || !(self.query_lookahead >= 0.0) {
            return Err(SimError::Input { field: "tolerance/contact_margin", expected: "finite and > 0" });
        }
        if self.max_iterations == 0 {
            return Err(SimError::Input { field: "max_iterations", expected: "at least 1" });
        }
        if !(self.max_node_jump.is_finite() && self.max_node_jump > 0.0) {
            return Err(SimError::Input { field: "max_node_jump", expected: "finite and > 0" });
        }
        if !(self.gripper_radius.is_finite() && self.gripper_radius >= 0.0) {
            return Err(SimError::Input { field: "gripper_radius", expected: "finite and >= 0" });
        }
        Ok(())
    }
}

/// How a step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepStatus {
    /// Every increment reached equilibrium within the tolerance.
    Converged,
    /// An increment did not converge within the iteration limit, even
    /// subdivided; the state is at the last converged increment.
    IterationLimit,
    /// A non-finite number appeared; the state was rolled back to the last
    /// converged increment.
    NonFinite,
    /// The gripper's collision sphere would touch or enter the environment;
    /// the state is at the last increment before that.
    GripperCollision,
}

/// Force and torque, N and N m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque, N m.
    pub torque: Vector3<f64>,
}

/// The outcome of [`step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// How it ended.
    pub status: StepStatus,
    /// Increments solved (accepted).
    pub increments: usize,
    /// Newton iterations over all increments tried.
    pub iterations: usize,
    /// Largest residual force on a free node at the last increment, N.
    pub residual: f64,
    /// Fraction of the requested motion done, in [0, 1].
    pub fraction: f64,
    /// Node positions at the end, m (world).
    pub nodes: Vec<Vector3<f64>>,
    /// Contacts at the end.
    pub contacts: Vec<Contact>,
    /// The simulated force-torque sensor: the wrench the cable exerts on the
    /// gripper, about the grip point, in the gripper frame (N, N m). The
    /// torque about the cable axis is zero in this twist-free model.
    pub wrench: Wrench,
    /// Bending plus axial energy, J.
    pub elastic_energy: f64,
    /// Gravitational energy (zero at z = 0), J.
    pub gravitational_energy: f64,
    /// Deepest capsule penetration at any accepted increment, m.
    pub max_penetration: f64,
    /// Largest relative segment-length error at any accepted increment.
    pub max_strain: f64,
    /// Increments that found no equilibrium near the last one, or only a
    /// distant one, and were taken as a snap-through (see [`step`]).
    pub snaps: usize,
}

/// Moves the gripper from `state.pose` to `target` and brings the cable to
/// static equilibrium along the way.
///
/// The motion is split into increments of at most `max_translation` and
/// `max_rotation` (position interpolated linearly, orientation along the
/// shortest rotation); a zero motion is one static solve at the current pose.
/// Each increment is solved to equilibrium from the previous one; it is
/// halved when it fails to converge, or converges with a node farther than
/// `max_node_jump` from where the gripper's rigid motion takes it (from an
/// equilibrium, not from a straight start), and (down
/// to `event_refinement` levels) when a contact is made, lost or starts
/// slipping. At the smallest increment, a distant equilibrium is accepted
/// and no equilibrium at all is sought again with the stick memory dropped
/// (with friction where there is memory to drop, and failing that without):
/// both count as snap-throughs.
/// Errors are for invalid input only; solver outcomes are in
/// [`StepReport::status`].
pub fn step<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    state: &mut RodState,
    ws: &mut Workspace,
    target: &Isometry3<f64>,
    opts: &StepOptions,
) -> Result<StepReport, SimError> {
    validate_pose(target)?;
    state.validate(model)?;
    opts.validate()?;
    ws.resize(model.nodes());
    let start = state.pose;
    let dist = (target.translation.vector - start.translation.vector).norm();
    let rel = start.rotation.inverse() * target.rotation;
    let rel_axis = rel.scaled_axis();
    let angle = rel_axis.norm();
    // Rounding must not add an increment: 4 mm in 1 mm increments is 4.
    let parts = |x: f64| (x * (1.0 - 1e-9)).ceil();
    let count = parts(dist / opts.max_translation).max(parts(angle / opts.max_rotation)).max(1.0);
    if !(count < 1e9) {
        return Err(SimError::Input { field: "target_pose", expected: "a reachable pose (motion too long)" });
    }
    let base = 1.0 / count;
    // A jump needs a motion to follow: a static solve may settle anywhere.
    let moving = dist > 0.0 || angle > 0.0;
    let min_fail = base / f64::from(1u32 << opts.max_subdivisions.min(30));
    let min_event = base / f64::from(1u32 << opts.event_refinement.min(30));
    let pose_at = |s: f64| -> Isometry3<f64> {
        let p = start.translation.vector + (target.translation.vector - start.translation.vector) * s;
        let r = start.rotation * UnitQuaternion::from_scaled_axis(rel_axis * s);
        Isometry3::from_parts(Translation3::from(p), r)
    };

    let mut done = 0.0;
    let mut h = base;
    let mut report = StepReport {
        status: StepStatus::Converged,
        increments: 0,
        iterations: 0,
        residual: 0.0,
        fraction: 0.0,
        nodes: Vec::new(),
        contacts: Vec::new(),
        wrench: Wrench::default(),
        elastic_energy: 0.0,
        gravitational_energy: 0.0,
        max_penetration: 0.0,
        max_strain: 0.0,
        snaps: 0,
    };
    let mut last: Option<Increment> = None;
    loop {
        let remaining = 1.0 - done;
        let h_try = if remaining <= h * (1.0 + 1e-9) { remaining } else { h };
        let pose = if h_try >= remaining { *target } else { pose_at(done + h_try) };
        if gripper_collides(env, &pose, opts.gripper_radius) {
            report.status = StepStatus::GripperCollision;
            break;
        }
        let mut inc = solve_increment(env, model, state, ws, &pose, opts);
        report.iterations += inc.iterations;
        // Converged, but far from the path: a jump to a distant equilibrium.
        let far = inc.status == StepStatus::Converged
            && moving
            && state.at_rest
            && jumped(state, ws, &pose, opts.max_node_jump);
        if (inc.status != StepStatus::Converged || far) && h_try > min_fail * (1.0 + 1e-9) {
            h = h_try / 2.0;
            continue;
        }
        // At the smallest increment a jump is accepted as the snap-through
        // it is; no equilibrium at all is sought again as one.
        let mut snapped = far;
        if inc.status != StepStatus::Converged {
            match snap_through(env, model, state, ws, &pose, opts) {
                Some(r) => {
                    report.iterations += r.iterations;
                    inc = r;
                    snapped = true;
                }
                None => {
                    report.status = inc.status;
                    report.residual = inc.residual;
                    break;
                }
            }
        }
        report.snaps += usize::from(snapped);
        if !snapped && inc.event && h_try > min_event * (1.0 + 1e-9) {
            h = h_try / 2.0;
            continue;
        }
        commit(model, state, ws, &pose);
        report.increments += 1;
        report.max_penetration = report.max_penetration.max(inc.max_penetration);
        report.max_strain = report.max_strain.max(state.max_strain(model));
        done += h_try;
        last = Some(inc);
        if h_try >= remaining {
            done = 1.0;
            break;
        }
        h = (h * 2.0).min(base);
    }
    report.fraction = done;
    report.nodes = state.nodes.clone();
    report.contacts = state.contacts.clone();
    if let Some(inc) = last {
        if report.status == StepStatus::Converged {
            report.residual = inc.residual;
        }
        report.wrench = inc.wrench;
        report.elastic_energy = inc.energies.bending + inc.energies.stretching;
        report.gravitational_energy = inc.energies.gravity;
    } else {
        let e = state_energies(model, state, ws);
        report.elastic_energy = e.bending + e.stretching;
        report.gravitational_energy = e.gravity;
    }
    Ok(report)
}

/// Solves an increment that found no equilibrium near the last one even at
/// the smallest size as a snap-through (the end springing round a corner);
/// None if that fails too. The jump is dynamic, so the stick memory means
/// nothing: where some contact remembers a stick spring, the new rest state
/// is sought with friction from fresh anchors (every contact sticking where
/// it is; on a clone, so that a double failure leaves the state as it was),
/// and failing that without friction (an equilibrium with friction too, as
/// no tangential force is needed, but one that friction might have stopped
/// short of: a wedged end slides on along a frictionless corner). A cable
/// without friction has no retry.
fn snap_through<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    state: &mut RodState,
    ws: &mut Workspace,
    pose: &Isometry3<f64>,
    opts: &StepOptions,
) -> Option<Increment> {
    if model.dlo.friction <= 0.0 {
        return None;
    }
    // The jump is long: give Newton and the contact refresh room.
    let snap_opts = StepOptions {
        max_iterations: opts.max_iterations * SNAP_BUDGET,
        max_refresh_rounds: opts.max_refresh_rounds * SNAP_BUDGET,
        ..opts.clone()
    };
    if state.contacts.iter().any(|c| c.spring != Vector3::zeros()) {
        let mut fresh = state.clone();
        for c in &mut fresh.contacts {
            c.spring = Vector3::zeros();
        }
        let r = solve_increment(env, model, &mut fresh, ws, pose, &snap_opts);
        if r.status == StepStatus::Converged {
            state.cache = fresh.cache;
            return Some(r);
        }
    }
    let mut frictionless = model.clone();
    frictionless.dlo.friction = 0.0;
    let r = solve_increment(env, &frictionless, state, ws, pose, &snap_opts);
    (r.status == StepStatus::Converged).then_some(r)
}

/// Whether the increment solved into `ws.x` moves some node more than
/// `limit` (m) farther from where the gripper's rigid motion from
/// `state.pose` to `pose` takes it than that rigid motion itself moves it: a
/// node may lag the whole rigid displacement (a tail lying on the table
/// while the gripper turns), but not more, on a path that goes on smoothly.
fn jumped(state: &RodState, ws: &Workspace, pose: &Isometry3<f64>, limit: f64) -> bool {
    let rel = pose * state.pose.inverse();
    state.nodes.iter().zip(&ws.x).any(|(before, after)| {
        let rigid = rel.transform_point(&Point3::from(*before)).coords;
        (after - rigid).norm() > limit + (rigid - before).norm()
    })
}

/// Whether a gripper sphere of `radius` (m) at `pose` touches or enters the
/// environment.
pub fn gripper_collides<E: Environment + ?Sized>(env: &E, pose: &Isometry3<f64>, radius: f64) -> bool {
    let p = Point3::from(pose.translation.vector);
    if env.contains_point(&p) {
        return true;
    }
    let mut out = Vec::new();
    env.point_proximity(&p, radius, &mut out);
    out.iter().any(|q| q.distance < radius)
}

fn state_energies(model: &RodModel, state: &RodState, ws: &mut Workspace) -> Energies {
    let frames = Frames::new(model, &state.pose);
    let clamp = rest_binormals(model, &state.nodes, &frames.tangent, &frames.d1, &frames.d2, &mut ws.rest_kb);
    let ctx =
        Context { model, tangent: frames.tangent, rest_kb: &ws.rest_kb, rest_kb_clamp: clamp, contacts: &[] };
    evaluate(&ctx, &state.nodes, None).unwrap_or_default()
}

/// The clamp's frame at a gripper pose.
struct Frames {
    grip: Vector3<f64>,
    tangent: Vector3<f64>,
    d1: Vector3<f64>,
    d2: Vector3<f64>,
}

impl Frames {
    fn new(model: &RodModel, pose: &Isometry3<f64>) -> Self {
        let r = pose.rotation;
        Frames {
            grip: pose.translation.vector,
            tangent: r * Vector3::x() * model.index_sign,
            d1: r * Vector3::y(),
            d2: r * Vector3::z(),
        }
    }
}

struct Increment {
    status: StepStatus,
    iterations: usize,
    residual: f64,
    event: bool,
    wrench: Wrench,
    energies: Energies,
    max_penetration: f64,
}

/// Solves one increment into the workspace (`ws.x`, `ws.contacts`) without
/// touching the state's nodes or contacts; [`commit`] accepts it.
fn solve_increment<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    state: &mut RodState,
    ws: &mut Workspace,
    pose: &Isometry3<f64>,
    opts: &StepOptions,
) -> Increment {
    let g = model.grip_node;
    let radius = model.dlo.radius;
    let frames = Frames::new(model, pose);
    ws.x_start.copy_from_slice(&state.nodes);
    // Rigid predictor: the cable follows the gripper's motion.
    let rel = pose * state.pose.inverse();
    for (x, x0) in ws.x.iter_mut().zip(&ws.x_start) {
        *x = rel.transform_point(&Point3::from(*x0)).coords;
    }
    ws.x[g] = frames.grip;

    // Contact memory from the last equilibrium.
    ws.old_planes.clear();
    for c in &state.contacts {
        ws.old_planes.push(ContactPlane {
            segment: c.segment,
            t: c.t,
            point: c.surface_point.coords,
            normal: c.normal,
            rounded: c.rounded,
            piece: c.piece,
            stiffness: c.stiffness,
            anchor: Vector3::zeros(),
            spring0: c.spring,
            lagged_normal: c.normal_force,
            was_stick: Some(c.friction == FrictionState::Stick),
        });
    }
    // Linearise at the start positions: the state there is separated.
    collect_planes(env, model, &mut state.cache, &ws.x_start, opts, &mut ws.search, &mut ws.planes);
    inherit(model, &mut ws.planes, &ws.old_planes, &ws.x_start, &mut ws.used);

    let tol = opts.tolerance * model.force_scale;
    let mut iterations = 0;
    let mut result;
    let mut rounds = 0;
    let mut settled = false;
    loop {
        result = newton(model, &frames, ws, tol, opts.max_iterations.saturating_sub(iterations));
        iterations += result.iterations;
        if result.status != StepStatus::Converged {
            break;
        }
        if rounds > 0 && result.iterations == 0 {
            // The refreshed linearisation is already in equilibrium.
            settled = true;
            break;
        }
        if rounds >= opts.max_refresh_rounds {
            break;
        }
        // The planes of the last refresh already hold the cable in
        // equilibrium: the linearisation is consistent. (Around a convex edge
        // the normal turns with every refresh, so exact plane equality would
        // never come.)
        if rounds > 0 && result.iterations == 0 {
            break;
        }
        rounds += 1;
        // Refresh: re-query at the equilibrium, re-linearise, stiffen contacts
        // that penetrate too deep; solve again if anything changed.
        std::mem::swap(&mut ws.planes, &mut ws.old_planes);
        collect_planes(env, model, &mut state.cache, &ws.x, opts, &mut ws.search, &mut ws.planes);
        inherit(model, &mut ws.planes, &ws.old_planes, &ws.x_start, &mut ws.used);
        let mut changed = ws.planes.len() != ws.old_planes.len()
            || ws.planes.iter().zip(&ws.old_planes).any(|(a, b)| !same_plane(a, b));
        for p in ws.planes.iter_mut() {
            let gap = p.gap(&ws.x, radius);
            if gap < -0.01 * radius {
                p.stiffness *= (-gap / (0.004 * radius)).clamp(2.0, 100.0);
                changed = true;
            }
        }
        if !changed {
            settled = true;
            break;
        }
    }
    if result.status == StepStatus::Converged && !settled {
        // Still changing after every refresh: not an equilibrium we trust.
        result.status = StepStatus::IterationLimit;
    }

    // Contacts at equilibrium, with the return-mapped friction memory.
    let mu = model.dlo.friction;
    let mut max_pen: f64 = 0.0;
    let mut event = false;
    ws.contacts.clear();
    for p in &ws.planes {
        let gap = p.gap(&ws.x, radius);
        if gap >= 0.0 {
            continue;
        }
        let normal_force = p.stiffness * -gap;
        let s = p.slip_vector(&ws.x);
        let slip = s.norm();
        let (_, fmag, stick) = friction_potential(slip, p.stiffness, mu * normal_force);
        let dir = if slip > 0.0 { s / slip } else { Vector3::zeros() };
        let friction = if stick && mu > 0.0 { FrictionState::Stick } else { FrictionState::Slip };
        let spring = if stick { s } else { dir * (mu * normal_force / p.stiffness) };
        event |= match p.was_stick {
            None => true,
            Some(was) => was && friction == FrictionState::Slip,
        };
        max_pen = max_pen.max(-gap);
        ws.contacts.push(Contact {
            segment: p.segment,
            t: p.t,
            piece: p.piece,
            surface_point: Point3::from(p.point),
            normal: p.normal_at(&ws.x),
            rounded: p.rounded,
            normal_force,
            friction_force: -dir * fmag,
            friction,
            penetration: -gap,
            spring,
            stiffness: p.stiffness,
        });
    }
    // A contact of the last equilibrium with no active successor: lost.
    let arc = |c: &Contact| model.node_arc[c.segment] + c.t * model.rest_lengths[c.segment];
    for c in &state.contacts {
        let s = arc(c);
        let reach = 1.01 * model.rest_lengths[c.segment];
        if !ws.contacts.iter().any(|d| d.piece == c.piece && (arc(d) - s).abs() <= reach) {
            event = true;
        }
    }

    // The clamp's reaction: F = dE/dx_g on the cable, tau = t x dE/dt.
    let r = pose.rotation;
    let f_clamp = ws.grad[g];
    let tau_clamp = frames.tangent.cross(&result.clamp_tangent_grad);
    let wrench = Wrench { force: r.inverse() * -f_clamp, torque: r.inverse() * -tau_clamp };
    Increment {
        status: result.status,
        iterations,
        residual: result.residual,
        event,
        wrench,
        energies: result.energies,
        max_penetration: max_pen,
    }
}

fn commit(_model: &RodModel, state: &mut RodState, ws: &mut Workspace, pose: &Isometry3<f64>) {
    state.nodes.copy_from_slice(&ws.x);
    state.pose = *pose;
    state.at_rest = true;
    std::mem::swap(&mut state.contacts, &mut ws.contacts);
}

fn same_plane(a: &ContactPlane, b: &ContactPlane) -> bool {
    a.segment == b.segment
        && a.piece == b.piece
        && a.t == b.t
        && a.stiffness == b.stiffness
        && a.rounded == b.rounded
        && if a.rounded {
            // A point contact: its normal follows the cable; only the point matters.
            (a.point - b.point).norm() < 1e-12
        } else {
            (a.normal - b.normal).norm() < 1e-12 && a.normal.dot(&(a.point - b.point)).abs() < 1e-12
        }
}

/// Scratch buffers of the contact search.
#[derive(Clone, Debug, Default)]
pub(crate) struct SearchScratch {
    /// Per segment: queried this time (not culled).
    queried: Vec<bool>,
    /// Node proximities found: (node, piece, distance).
    node_hits: Vec<(usize, usize, f64)>,
    prox: Vec<Proximity>,
}

/// Queries the environment near every segment that may be within the margin
/// of the surface and linearises each proximity as a contact plane.
///
/// Each node's sphere gets one contact per piece within reach (its closest
/// point); each segment adds one more at an interior point only where its
/// axis comes nearer to a piece than both its end nodes do (a cable lying
/// across an edge). A segment lying flat on a face is thus held at its two
/// end nodes, as a capsule's end spheres are, instead of at whichever point
/// of the face a closest-point query happens to return.
fn collect_planes<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    cache: &mut [QueryCache],
    x: &[Vector3<f64>],
    opts: &StepOptions,
    scratch: &mut SearchScratch,
    out: &mut Vec<ContactPlane>,
) {
    out.clear();
    let r = model.dlo.radius;
    let reach = r + opts.contact_margin;
    let query = reach + opts.query_lookahead;
    // Interior contacts must beat the nodes by this much (m): below it the
    // node spheres hold the capsule within 0.2 % of the radius.
    let interior_gain = 0.002 * r;
    let n = model.segments();
    let SearchScratch { queried, node_hits, prox } = scratch;
    queried.clear();
    queried.extend((0..n).map(|j| {
        let c = &cache[j];
        let moved = (x[j] - c.a).norm().max((x[j + 1] - c.b).norm());
        c.clearance - moved <= reach
    }));
    let finite = |p: &Proximity| {
        p.distance.is_finite()
            && p.t.is_finite()
            && p.normal.norm() > 0.5
            && p.normal.iter().all(|v| v.is_finite())
            && p.surface_point.coords.iter().all(|v| v.is_finite())
    };
    let plane = |segment: usize, t: f64, p: &Proximity| ContactPlane {
        segment,
        t,
        point: p.surface_point.coords,
        normal: p.normal.normalize(),
        rounded: p.rounded,
        piece: p.piece,
        stiffness: model.contact_stiffness,
        anchor: Vector3::zeros(),
        spring0: Vector3::zeros(),
        lagged_normal: 0.0,
        was_stick: None,
    };
    node_hits.clear();
    for i in 0..=n {
        let near = (i > 0 && queried[i - 1]) || (i < n && queried[i]);
        if !near {
            continue;
        }
        prox.clear();
        env.point_proximity(&Point3::from(x[i]), reach, prox);
        for p in prox.iter().filter(|p| finite(p) && p.distance <= reach) {
            node_hits.push((i, p.piece, p.distance));
            let (seg, t) = if i < n { (i, 0.0) } else { (n - 1, 1.0) };
            out.push(plane(seg, t, p));
        }
    }
    for j in 0..n {
        if !queried[j] {
            continue;
        }
        let (a, b) = (x[j], x[j + 1]);
        prox.clear();
        env.segment_proximity(&Point3::from(a), &Point3::from(b), query, prox);
        let mut clearance = query;
        for p in prox.iter().filter(|p| finite(p)) {
            clearance = clearance.min(p.distance);
            if p.distance > reach || !(p.t > 1e-9 && p.t < 1.0 - 1e-9) {
                continue;
            }
            let node_best = node_hits
                .iter()
                .filter(|h| h.1 == p.piece && (h.0 == j || h.0 == j + 1))
                .map(|h| h.2)
                .fold(f64::INFINITY, f64::min);
            if p.distance < node_best - interior_gain {
                out.push(plane(j, p.t, p));
            }
        }
        cache[j] = QueryCache { clearance, a, b };
    }
}

/// Carries stiffness and friction memory from `old` contacts to the new
/// planes (same piece, contact points within a segment length along the
/// cable) and places each friction anchor: the contact point at the start of
/// the increment minus the inherited spring stretch.
fn inherit(
    model: &RodModel,
    planes: &mut [ContactPlane],
    old: &[ContactPlane],
    x_start: &[Vector3<f64>],
    used: &mut Vec<bool>,
) {
    used.clear();
    used.resize(old.len(), false);
    let arc = |p: &ContactPlane| model.node_arc[p.segment] + p.t * model.rest_lengths[p.segment];
    let mut matched = vec![None; planes.len()];
    // Two passes: contacts at the same cable point first, then the nearest
    // remaining one within reach. A single greedy nearest-first pass lets one
    // new contact take its neighbour's memory and shift every spring along
    // the cable by a segment.
    for exact in [true, false] {
        for (m, p) in matched.iter_mut().zip(planes.iter()) {
            if m.is_some() {
                continue;
            }
            let s = arc(p);
            let reach = if exact {
                1e-9 * model.rest_lengths[p.segment]
            } else {
                1.01 * model.rest_lengths[p.segment]
            };
            let mut best: Option<(usize, f64)> = None;
            for (k, o) in old.iter().enumerate() {
                if used[k] || o.piece != p.piece {
                    continue;
                }
                let d = (arc(o) - s).abs();
                if d <= reach && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((k, d));
                }
            }
            if let Some((k, _)) = best {
                used[k] = true;
                *m = Some(k);
            }
        }
    }
    for (p, m) in planes.iter_mut().zip(matched) {
        if let Some(k) = m {
            let o = &old[k];
            p.stiffness = o.stiffness;
            p.spring0 = o.spring0 - p.normal * p.normal.dot(&o.spring0);
            p.was_stick = o.was_stick;
            p.lagged_normal = o.lagged_normal;
        }
        p.anchor = p.material_point(x_start) - p.spring0;
    }
}

struct NewtonResult {
    status: StepStatus,
    iterations: usize,
    residual: f64,
    energies: Energies,
    clamp_tangent_grad: Vector3<f64>,
}

/// Rebuilds nodes from the grip outwards with each edge turned to
/// e + alpha de and given its linearised new length |e| + e^.(alpha de): the
/// step moves along the rod's near-inextensible manifold instead of
/// stretching edges at second order as a linear update would.
fn retract(
    g: usize,
    x: &[Vector3<f64>],
    delta: &[Vector3<f64>],
    alpha: f64,
    out: &mut [Vector3<f64>],
) -> bool {
    let n = x.len() - 1;
    out[g] = x[g];
    let edge = |j: usize| -> Option<Vector3<f64>> {
        let e = x[j + 1] - x[j];
        let de = (delta[j + 1] - delta[j]) * alpha;
        let len = e.norm();
        let new_len = len + e.dot(&de) / len;
        let turned = e + de;
        let tn = turned.norm();
        if !(new_len > 0.0 && tn > 0.0 && new_len.is_finite()) {
            return None;
        }
        Some(turned * (new_len / tn))
    };
    for j in g..n {
        match edge(j) {
            Some(e) => out[j + 1] = out[j] + e,
            None => return false,
        }
    }
    for j in (0..g).rev() {
        match edge(j) {
            Some(e) => out[j] = out[j + 1] - e,
            None => return false,
        }
    }
    true
}

fn newton(model: &RodModel, frames: &Frames, ws: &mut Workspace, tol: f64, max_iter: usize) -> NewtonResult {
    let g = model.grip_node;
    let radius = model.dlo.radius;
    let curved = model.dlo.rest_curvature != [0.0, 0.0];
    let Workspace { x, x_trial, delta, grad, grad_trial, rhs, hessian, spare, rest_kb, planes, .. } = ws;
    grad_trial.resize(x.len(), Vector3::zeros());
    let mut clamp_kb = rest_binormals(model, x, &frames.tangent, &frames.d1, &frames.d2, rest_kb);
    let mut it = 0;
    loop {
        if curved && it > 0 {
            clamp_kb = rest_binormals(model, x, &frames.tangent, &frames.d1, &frames.d2, rest_kb);
        }
        for p in planes.iter_mut() {
            p.lagged_normal = p.stiffness * (-p.gap(x, radius)).max(0.0);
        }
        let ctx =
            Context { model, tangent: frames.tangent, rest_kb, rest_kb_clamp: clamp_kb, contacts: planes };
        let mut der = Derivatives { grad, clamp_tangent_grad: Vector3::zeros(), hessian: Some(hessian) };
        let Some(energies) = evaluate(&ctx, x, Some(&mut der)) else {
            return NewtonResult {
                status: StepStatus::NonFinite,
                iterations: it,
                residual: f64::INFINITY,
                energies: Energies::default(),
                clamp_tangent_grad: Vector3::zeros(),
            };
        };
        let clamp_tangent_grad = der.clamp_tangent_grad;
        let residual =
            grad.iter().enumerate().filter(|(i, _)| *i != g).map(|(_, v)| v.norm()).fold(0.0, f64::max);
        let finish = move |status, iterations| NewtonResult {
            status,
            iterations,
            residual,
            energies,
            clamp_tangent_grad,
        };
        if !residual.is_finite() {
            return finish(StepStatus::NonFinite, it);
        }
        if residual <= tol {
            return finish(StepStatus::Converged, it);
        }
        if it >= max_iter {
            return finish(StepStatus::IterationLimit, it);
        }
        it += 1;
        for k in 0..3 {
            hessian.pin(3 * g + k);
        }
        for (i, v) in grad.iter().enumerate() {
            for k in 0..3 {
                rhs[3 * i + k] = if i == g { 0.0 } else { -v[k] };
            }
        }
        if !factorize(hessian, spare) {
            return finish(StepStatus::NonFinite, it);
        }
        hessian.cholesky_solve(rhs);
        // Step-length cap: no node near the surface (of a segment with a
        // contact plane) moves more than a cable radius per iteration (the
        // whole step is scaled, to stay a descent direction), so that Newton
        // follows the nearest equilibrium in contact instead of leaping past
        // the linearised surface to a distant one. A cable with no contact
        // plane is left alone: a cantilever settles from straight in a few
        // steps.
        let step_of = |i: usize| Vector3::new(rhs[3 * i], rhs[3 * i + 1], rhs[3 * i + 2]).norm();
        let longest =
            planes.iter().map(|p| step_of(p.segment).max(step_of(p.segment + 1))).fold(0.0, f64::max);
        let scale = if longest > radius { radius / longest } else { 1.0 };
        let mut slope = 0.0;
        for (i, d) in delta.iter_mut().enumerate() {
            *d = Vector3::new(rhs[3 * i], rhs[3 * i + 1], rhs[3 * i + 2]) * scale;
            slope += d.dot(&grad[i]);
        }
        if !slope.is_finite() {
            return finish(StepStatus::NonFinite, it);
        }
        // Backtracking on the energy (the contact and friction terms frozen
        // at this iteration's linearisation and normal forces).
        let e0 = energies.total();
        let noise = 1e-12
            * (energies.bending.abs()
                + energies.stretching.abs()
                + energies.gravity.abs()
                + energies.external.abs()
                + energies.contact
                + energies.friction
                + 1e-12);
        let mut alpha = 1.0;
        let mut accepted = false;
        if -slope <= 1e3 * noise {
            // The step's energy change is within the energy's rounding
            // error, so the energy cannot judge it: accept the full step if
            // it lowers the residual force instead.
            if retract(g, x, delta, 1.0, x_trial) {
                let mut der =
                    Derivatives { grad: grad_trial, clamp_tangent_grad: Vector3::zeros(), hessian: None };
                if evaluate(&ctx, x_trial, Some(&mut der)).is_some() {
                    let r1 = grad_trial
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| *i != g)
                        .map(|(_, v)| v.norm())
                        .fold(0.0, f64::max);
                    accepted = r1 < residual;
                }
            }
        }
        for _ in 0..40 {
            if accepted {
                break;
            }
            if retract(g, x, delta, alpha, x_trial) {
                if let Some(e) = evaluate(&ctx, x_trial, None) {
                    let e1 = e.total();
                    if e1 <= e0 + 1e-4 * alpha * slope || (alpha == 1.0 && e1 - e0 <= noise) {
                        accepted = true;
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if !accepted {
            // No descent left along the Newton direction: the iterate is at
            // the limit of floating-point resolution.
            return finish(StepStatus::IterationLimit, it);
        }
        std::mem::swap(x, x_trial);
    }
}

/// Cholesky of the Hessian in `h`, shifting its diagonal until it is
/// positive definite (the exact bending Hessian can be indefinite far from
/// equilibrium). `spare` keeps a copy for the retries.
fn factorize(h: &mut BandedMatrix, spare: &mut BandedMatrix) -> bool {
    spare.copy_from(h);
    if h.cholesky_in_place(1e-13).is_ok() {
        return true;
    }
    let floor = 1e-3 * spare.mean_diagonal();
    let mut shift = 1e-6;
    for _ in 0..12 {
        h.copy_from(spare);
        h.shift_diagonal(shift, floor);
        if h.cholesky_in_place(1e-13).is_ok() {
            return true;
        }
        shift *= 10.0;
    }
    false
}
