//! One gripper increment to static equilibrium: the incremental potential,
//! its lagging rounds, and Newton's method on it.
//!
//! The potential of an increment is elastic + gravity + end force +
//! contact + friction ([`super::energy`], [`super::natural`],
//! [`super::contacts`]). Within one Newton solve it is a fixed function of
//! the node positions: the contact distances are exact, the natural
//! curvature's transported frame is differentiated exactly, and only the
//! friction's normal forces, tangent planes and anchors are lagged. Newton with a
//! backtracking line search on that one function is a descent method and
//! cannot cycle. After it converges, the lagged quantities are updated from
//! the solution and it is solved again (warm, usually in one or two
//! iterations), until they agree.
//!
//! Each Newton step turns edges rather than moving nodes linearly
//! ([`retract`]), and is scaled so that no node moves farther than it is
//! from any surface it is not yet paired with, nor more than a cable radius
//! near one (a trust region: Newton follows the nearest equilibrium instead
//! of leaping past a surface to a distant one).

use nalgebra::{Isometry3, Vector3, Vector6};

use super::banded::BandedMatrix;
use super::contacts::{ContactMemory, Pairs, LIST_MARGIN};
use super::energy::{evaluate, Context, Derivatives, Energies};
use super::model::RodModel;
use super::natural::RestFrame;
use super::solver::{StepOptions, StepStatus, Wrench};
use super::state::{LastStep, RodState, Workspace};
use super::Environment;

/// The clamp's frame at a gripper pose.
pub(crate) struct Frames {
    pub grip: Vector3<f64>,
    pub tangent: Vector3<f64>,
    pub d1: Vector3<f64>,
    pub d2: Vector3<f64>,
}

impl Frames {
    /// The energy's context at this pose, the natural curvature's frame
    /// `rest` (see [`super::natural`]).
    pub fn context<'a>(&self, model: &'a RodModel, rest: &'a RestFrame) -> Context<'a> {
        Context { model, tangent: self.tangent, rest }
    }

    /// The natural curvature's binormals carried from this pose's clamp
    /// along the shape `x`; None for a zero-length edge.
    pub fn rest_frame(&self, model: &RodModel, x: &[Vector3<f64>]) -> Option<RestFrame> {
        RestFrame::new(model, x, &self.tangent, &self.d1, &self.d2)
    }

    pub fn new(model: &RodModel, pose: &Isometry3<f64>) -> Self {
        let r = pose.rotation;
        Frames {
            grip: pose.translation.vector,
            tangent: r * Vector3::x() * model.index_sign,
            d1: r * Vector3::y(),
            d2: r * Vector3::z(),
        }
    }
}

/// The outcome of one increment, solved into the workspace (`ws.x`,
/// `ws.contacts`, `ws.memory`) without touching the state.
pub(crate) struct Increment {
    pub status: StepStatus,
    /// Accepted with the friction lagging not agreed (see [`solve_increment`]).
    pub unsettled: bool,
    pub iterations: usize,
    pub residual: f64,
    /// A contact was made or lost or started to slip.
    pub event: bool,
    pub wrench: Wrench,
    pub energies: Energies,
    pub max_penetration: f64,
}

impl Increment {
    fn failed(status: StepStatus) -> Self {
        Increment {
            status,
            unsettled: false,
            iterations: 0,
            residual: f64::INFINITY,
            event: false,
            wrench: Wrench::default(),
            energies: Energies::default(),
            max_penetration: 0.0,
        }
    }
}

/// When the gripper's motion to `pose` is the last increment's scaled by
/// c > 0 (a 6-vector with the rotation counted at the grip distance), c and
/// that increment.
fn secant_scale<'a>(
    model: &RodModel,
    state: &'a RodState,
    pose: &Isometry3<f64>,
) -> Option<(f64, &'a LastStep)> {
    let last = state.last_step.as_ref()?;
    let t = pose.translation.vector - state.pose.translation.vector;
    let w = (state.pose.rotation.inverse() * pose.rotation).scaled_axis();
    let lever = model.grip.distance.max(model.dlo.radius);
    let a = Vector6::new(t.x, t.y, t.z, w.x * lever, w.y * lever, w.z * lever);
    let (lt, lw) = (last.translation, last.rotation);
    let b = Vector6::new(lt.x, lt.y, lt.z, lw.x * lever, lw.y * lever, lw.z * lever);
    let (na, nb) = (a.norm(), b.norm());
    (na > 0.0 && nb > 0.0 && (a / na - b / nb).norm() < 1e-6).then(|| (na / nb, last))
}

/// How an increment is solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Attempt {
    /// The usual budgets; a contact made during the increment has its
    /// friction anchored where it was at the increment's start (the cable
    /// arrives gently: friction resists its whole tangential motion).
    Follow,
    /// A snap-through at the smallest increment: [`SNAP_BUDGET`] times the
    /// iterations and lagging rounds, and a contact made during the jump is
    /// anchored where it lands (in each round's solution): the jump is
    /// dynamic, and the cable comes to rest there.
    Snap,
}

/// How many times the usual iteration and lagging budgets a snap may use.
pub(crate) const SNAP_BUDGET: usize = 4;

/// Solves the increment to `pose` from the equilibrium in `state`.
pub(crate) fn solve_increment<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    state: &RodState,
    ws: &mut Workspace,
    pose: &Isometry3<f64>,
    opts: &StepOptions,
    attempt: Attempt,
) -> Increment {
    let (budget, rounds) = match attempt {
        Attempt::Follow => (opts.max_iterations, opts.max_lag_rounds),
        Attempt::Snap => (opts.max_iterations * SNAP_BUDGET, opts.max_lag_rounds * SNAP_BUDGET),
    };
    let g = model.grip_node;
    let frames = Frames::new(model, pose);
    ws.x_start.copy_from_slice(&state.nodes);

    // The predictor Newton starts from: the nodes where they were with the
    // grip point moved to the new pose, so that the first Newton step is the
    // linear response of the last equilibrium to the gripper's motion (the
    // tangent predictor of continuation methods: a stuck contact stays
    // stuck, a free cable follows the gripper); or, when the gripper goes on
    // as in the last increment, the nodes going on as they did (a secant
    // predictor, second-order along a smooth path). A cable carried
    // rigidly with the gripper would start stuck contacts a whole increment
    // away from their anchors, where friction is already sliding, and
    // Newton could descend from there into another equilibrium.
    ws.x.copy_from_slice(&ws.x_start);
    if let Some((c, last)) = secant_scale(model, state, pose) {
        for ((x, x0), d) in ws.x.iter_mut().zip(&ws.x_start).zip(&last.nodes) {
            *x = x0 + d * c;
        }
    }
    ws.x[g] = frames.grip;
    // The natural curvature's frame, lagged once per increment: carried
    // from the new clamp along the last equilibrium's shape.
    match frames.rest_frame(model, &ws.x_start) {
        Some(r) => ws.rest = r,
        None => return Increment::failed(StepStatus::NonFinite),
    }
    // A fresh list from the last equilibrium's memory: nothing of an
    // attempt at this increment that was given up (halved) carries over.
    ws.pairs.clear();
    ws.pairs.build(env, model, &state.memory, &ws.x, &ws.x_start);

    let tol = opts.tolerance * model.force_scale;
    let mut iterations = 0;
    let mut settled = false;
    let mut result = NewtonResult::failed(StepStatus::IterationLimit, 0);
    for round in 0..=rounds {
        result = newton(env, model, &frames, ws, tol, budget.saturating_sub(iterations));
        iterations += result.iterations;
        if result.status != StepStatus::Converged {
            break;
        }
        let changed =
            ws.pairs.update_lag(env, model, &ws.x, &ws.x_start, round > 0, attempt == Attempt::Snap);
        if !changed {
            settled = true;
            break;
        }
    }
    // The lagged friction never agreed. Following a motion, that is no
    // equilibrium to trust: the increment is halved. In a snap's attempt at
    // the smallest increment the state is kept and counted as unsettled: it
    // is an equilibrium of the cable with friction limits that differ from
    // its normal forces by the last round's change (measured at worst 1-8 %
    // of one contact's Coulomb limit in the open-loop baseline, where the
    // lagging swings because friction at a wedged end feeds its own normal
    // force).
    let unsettled = result.status == StepStatus::Converged && !settled;
    if unsettled && attempt == Attempt::Follow {
        result.status = StepStatus::IterationLimit;
    }

    let (event, max_penetration) =
        ws.pairs.contacts(env, model, &ws.x, &state.memory, &mut ws.contacts, &mut ws.memory);
    let r = pose.rotation;
    let f_clamp = ws.grad[g];
    let tau_clamp = frames.tangent.cross(&result.clamp_tangent_grad);
    let wrench = Wrench { force: r.inverse() * -f_clamp, torque: r.inverse() * -tau_clamp };
    Increment {
        status: result.status,
        unsettled,
        iterations,
        residual: result.residual,
        event,
        wrench,
        energies: result.energies,
        max_penetration,
    }
}

struct NewtonResult {
    status: StepStatus,
    iterations: usize,
    residual: f64,
    energies: Energies,
    clamp_tangent_grad: Vector3<f64>,
}

impl NewtonResult {
    fn failed(status: StepStatus, iterations: usize) -> Self {
        NewtonResult {
            status,
            iterations,
            residual: f64::INFINITY,
            energies: Energies::default(),
            clamp_tangent_grad: Vector3::zeros(),
        }
    }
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

/// The total potential at `x` and, with `der`, its gradient and Hessian.
fn potential<E: Environment + ?Sized>(
    env: &E,
    ctx: &Context,
    pairs: &Pairs,
    x: &[Vector3<f64>],
    der: Option<&mut Derivatives>,
) -> Option<Energies> {
    match der {
        Some(d) => {
            let mut e = evaluate(ctx, x, Some(d))?;
            let (c, f) = pairs.energy(env, ctx.model, x, Some(d.grad), d.hessian.as_deref_mut())?;
            e.contact = c;
            e.friction = f;
            Some(e)
        }
        None => {
            let mut e = evaluate(ctx, x, None)?;
            let (c, f) = pairs.energy(env, ctx.model, x, None, None)?;
            e.contact = c;
            e.friction = f;
            Some(e)
        }
    }
}

fn max_free_force(grad: &[Vector3<f64>], g: usize) -> f64 {
    grad.iter().enumerate().filter(|(i, _)| *i != g).map(|(_, v)| v.norm()).fold(0.0, f64::max)
}

/// The potential, gradient and Hessian at one configuration.
struct Evaluated {
    energies: Energies,
    clamp_tangent_grad: Vector3<f64>,
    residual: f64,
}

fn evaluate_full<E: Environment + ?Sized>(
    env: &E,
    ctx: &Context,
    pairs: &Pairs,
    x: &[Vector3<f64>],
    grad: &mut [Vector3<f64>],
    hessian: &mut BandedMatrix,
) -> Option<Evaluated> {
    let mut der = Derivatives { grad, clamp_tangent_grad: Vector3::zeros(), hessian: Some(hessian) };
    let energies = potential(env, ctx, pairs, x, Some(&mut der))?;
    let clamp_tangent_grad = der.clamp_tangent_grad;
    let residual = max_free_force(grad, ctx.model.grip_node);
    residual.is_finite().then_some(Evaluated { energies, clamp_tangent_grad, residual })
}

/// The rounding error of an energy, J: steps that change it by less cannot
/// be judged by it.
fn energy_noise(e: &Energies) -> f64 {
    1e-12
        * (e.bending.abs()
            + e.stretching.abs()
            + e.gravity.abs()
            + e.external.abs()
            + e.contact
            + e.friction
            + 1e-12)
}

/// Newton's method on the increment's potential (lagged quantities fixed).
/// The full step's trial is evaluated with its derivatives: accepted (the
/// usual case near an equilibrium), they serve the next iteration as they
/// are.
fn newton<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    frames: &Frames,
    ws: &mut Workspace,
    tol: f64,
    max_iter: usize,
) -> NewtonResult {
    let g = model.grip_node;
    let radius = model.dlo.radius;
    let Workspace {
        x,
        x_start,
        x_trial,
        delta,
        grad,
        grad_trial,
        rhs,
        hessian,
        hessian_trial,
        factor,
        pairs,
        rest,
        ..
    } = ws;
    let ctx = frames.context(model, rest);
    // The smallest stiffness the cable has: its bending over its length, N/m.
    let soft = model.dlo.bending_stiffness / model.dlo.length.powi(3);
    let Some(mut here) = evaluate_full(env, &ctx, pairs, x, grad, hessian) else {
        return NewtonResult::failed(StepStatus::NonFinite, 0);
    };
    let mut it = 0;
    let mut shift = Shift::default();
    loop {
        let finish = |status, iterations, at: &Evaluated| NewtonResult {
            status,
            iterations,
            residual: at.residual,
            energies: at.energies,
            clamp_tangent_grad: at.clamp_tangent_grad,
        };
        if here.residual <= tol {
            return finish(StepStatus::Converged, it, &here);
        }
        if it >= max_iter {
            return finish(StepStatus::IterationLimit, it, &here);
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
        if !factorize(hessian, factor, soft, &mut shift) {
            return finish(StepStatus::NonFinite, it, &here);
        }
        factor.cholesky_solve(rhs);
        // The trust region: near a surface a node moves at most a radius per
        // iteration; farther out, at most to the nearest surface it has not
        // been paired with (so that nothing passes through a solid).
        let mut scale: f64 = 1.0;
        for (i, d) in delta.iter_mut().enumerate() {
            *d = Vector3::new(rhs[3 * i], rhs[3 * i + 1], rhs[3 * i + 2]);
            let len = d.norm();
            let free = pairs.clearance[i] - radius - (x[i] - pairs.built_at[i]).norm();
            let cap = free.max(radius);
            if len > cap {
                scale = scale.min(cap / len);
            }
        }
        let mut slope = 0.0;
        for (d, gr) in delta.iter_mut().zip(grad.iter()) {
            *d *= scale;
            slope += d.dot(gr);
        }
        if !slope.is_finite() {
            return finish(StepStatus::NonFinite, it, &here);
        }
        let e0 = here.energies.total();
        let noise = energy_noise(&here.energies);
        // The full step, with its derivatives.
        let mut finite_trial = false;
        if retract(g, x, delta, 1.0, x_trial) {
            if let Some(t) = evaluate_full(env, &ctx, pairs, x_trial, grad_trial, hessian_trial) {
                finite_trial = true;
                let e1 = t.energies.total();
                // Within the energy's rounding error the energy cannot judge
                // the step: it is taken if it lowers the residual force.
                let judged_by_force = -slope <= 1e3 * noise && t.residual < here.residual;
                if e1 <= e0 + 1e-4 * slope || e1 - e0 <= noise || judged_by_force {
                    std::mem::swap(x, x_trial);
                    std::mem::swap(grad, grad_trial);
                    std::mem::swap(hessian, hessian_trial);
                    here = t;
                    if pairs.moved(x) > 0.5 * LIST_MARGIN {
                        relist(env, model, pairs, x, x_start);
                        let Some(e) = evaluate_full(env, &ctx, pairs, x, grad, hessian) else {
                            return NewtonResult::failed(StepStatus::NonFinite, it);
                        };
                        here = e;
                    }
                    continue;
                }
            }
        }
        // Backtracking on the energy alone.
        let mut alpha = 0.5;
        let mut accepted = false;
        for _ in 0..40 {
            if retract(g, x, delta, alpha, x_trial) {
                if let Some(e) = potential(env, &ctx, pairs, x_trial, None) {
                    finite_trial = true;
                    if e.total() <= e0 + 1e-4 * alpha * slope {
                        accepted = true;
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if !finite_trial {
            // Every step along the direction overflows: the environment
            // answers with numbers no equilibrium can be made of.
            return finish(StepStatus::NonFinite, it, &here);
        }
        if !accepted {
            // No descent left along the Newton direction: the iterate is at
            // the limit of floating-point resolution.
            return finish(StepStatus::IterationLimit, it, &here);
        }
        std::mem::swap(x, x_trial);
        if pairs.moved(x) > 0.5 * LIST_MARGIN {
            relist(env, model, pairs, x, x_start);
        }
        let Some(e) = evaluate_full(env, &ctx, pairs, x, grad, hessian) else {
            return NewtonResult::failed(StepStatus::NonFinite, it);
        };
        here = e;
    }
}

/// Nodes have moved far enough that a surface not yet listed might come
/// within reach: list again (the potential is the same function; only
/// terms that were zero are added).
fn relist<E: Environment + ?Sized>(
    env: &E,
    model: &RodModel,
    pairs: &mut Pairs,
    x: &[Vector3<f64>],
    x_start: &[Vector3<f64>],
) {
    pairs.build(env, model, &ContactMemory::default(), x, x_start);
}

/// The Levenberg shift of the last solve of a Newton run.
#[derive(Default)]
struct Shift {
    /// The shift lambda that made the Hessian positive definite, N/m (zero:
    /// none was needed).
    lambda: f64,
    /// The last solve tried a tenth of the shift before and needed it whole:
    /// the next starts at the shift (one factorisation instead of two), the
    /// one after tries lowering it again.
    lowering_failed: bool,
}

/// Cholesky of the Hessian `h` into `factor` (h is kept). Where it is not
/// positive definite (the exact bending and compression terms of a cable
/// far from equilibrium, or buckling) the smallest shift h + lambda I that
/// is, with lambda from a hundredth of the cable's softest stiffness `soft`
/// (N/m) up in factors of ten: a Levenberg-Marquardt step, which keeps the
/// exact curvature of every mode stiffer than lambda. `shift` is the last
/// solve's lambda (zero: none was needed): the search starts a factor of
/// ten below it, since the Hessian changes little from one iteration to the
/// next; when that failed, the next solve starts at the shift itself.
fn factorize(h: &BandedMatrix, factor: &mut BandedMatrix, soft: f64, shift: &mut Shift) -> bool {
    let floor = 1e-2 * soft;
    let mut lambda = match (shift.lambda > 0.0, shift.lowering_failed) {
        (false, _) => 0.0,
        (true, true) => shift.lambda,
        (true, false) => (0.1 * shift.lambda).max(floor),
    };
    let lowered = shift.lambda > 0.0 && lambda < shift.lambda;
    for attempt in 0..22 {
        factor.copy_from(h);
        if lambda > 0.0 {
            factor.add_identity(lambda);
        }
        if factor.cholesky_in_place(1e-13).is_ok() {
            shift.lowering_failed = lowered && attempt > 0;
            shift.lambda = lambda;
            return true;
        }
        lambda = if lambda == 0.0 { floor } else { lambda * 10.0 };
    }
    false
}

/// Elastic and gravitational energy of `state` at its own pose.
pub(crate) fn state_energies(model: &RodModel, state: &RodState) -> Energies {
    let frames = Frames::new(model, &state.pose);
    let Some(rest) = frames.rest_frame(model, &state.nodes) else { return Energies::default() };
    evaluate(&frames.context(model, &rest), &state.nodes, None).unwrap_or_default()
}
