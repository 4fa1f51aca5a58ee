#!/usr/bin/env python3
"""Peers side by side: the same static cantilever in PyElastica, MuJoCo and dlonet.

A cantilever of length L, bending stiffness EI and mass per length rho_l is
clamped at the origin pointing +x under gravity -z, and brought to static
equilibrium from straight. Each simulator's tip is compared with one accurate
reference (the planar elastica under self-weight, solved below by collocation
and checked by shooting), together with the wall time it needs to get there.

Run through run.sh, which sets up the virtual environment. Not part of CI.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp, solve_ivp
from scipy.optimize import brentq

# The benchmark cantilever (SI units).
LENGTH = 0.5  # m
EI = 0.01  # N m^2
RHO_L = 0.05  # kg/m
GRAVITY = 9.81  # m/s^2, acting along -z
SEGMENTS = (25, 50, 100)

# Settling. Each dynamic run is checked every CHECK_INTERVAL of simulated time
# and steps until the tip speed has stayed below the tightest of SETTLE_SPEEDS
# over SETTLE_CHECKS consecutive checks, noting when each looser speed
# criterion was met; it then goes on (untimed) DRIFT_SIM_TIME further to find
# where it rests. The table charges the wall time up to the first check after
# which the tip stays within DRIFT_FRACTION of the peer's tip error of that rest
# position: the earliest moment any stopping rule could have stopped without
# changing the reported error by more than 1 % of itself, so a lower bound on
# the peer's time. The speed criteria are reported beside it, for what a
# stopping rule that does not know the answer costs.
SETTLE_SPEEDS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)  # m/s, loosest first
CHECK_INTERVAL = 0.01  # s of simulated time
SETTLE_CHECKS = 3
MIN_SIM_TIME = 0.2  # s: the rod starts at rest, so a zero speed at t = 0 means nothing
DRIFT_SIM_TIME = 1.0  # s
DRIFT_FRACTION = 0.01

# Mass-proportional damping rate shared by both dynamic peers, 1/s. The first
# bending mode of this cantilever has omega_1 = 1.875^2 sqrt(EI / (rho_l L^4))
# = 6.3 rad/s in the small-deflection limit, so a rate near 2 omega_1 is about
# critical for it. Scanned with the charged stop below (simulated seconds to
# stay within 1 % of the error of rest), MuJoCo h = 4 ms, n = 25 / 50 / 100:
# rate 8: 1.98 / 2.10 / 2.18, 12: 1.40 / 1.52 / 1.62, 13: 1.21 / 1.30 / 1.36,
# 15: 1.02 / 1.18 / 1.31, 16: 1.32 / 1.53 / 1.70, 20: 2.06 / 2.33 / 2.57 (the
# same at h = 10 ms); PyElastica n = 25 / 50: rate 12: 1.10 / 1.48, 13:
# 1.20 / 1.29, 15: 1.10 / 1.24. So 15, about the best for both.
DAMPING_RATE = 15.0


# --------------------------------------------------------------------------
# Reference: planar elastica under self-weight
# --------------------------------------------------------------------------
#
# Arc length s from the clamp, tangent angle theta(s) from +x (negative when the
# rod hangs down). The moment about a section at s of the weight beyond it is
# balanced by the bending moment EI theta'(s); differentiating once gives
#   EI theta'' = q (L - s) cos(theta),  theta(0) = 0,  theta'(L) = 0,
# with q = rho_l g and x' = cos(theta), z' = sin(theta), x(0) = z(0) = 0.


def _elastica_rhs(q: float, ei: float, length: float):
    def rhs(s, y):
        theta, kappa, _x, _z = y
        return np.array((kappa, q * (length - s) * np.cos(theta) / ei, np.cos(theta), np.sin(theta)))

    return rhs


def elastica_collocation(length: float, ei: float, q: float) -> np.ndarray:
    """Tip [x, y, z] by collocation (scipy solve_bvp), tight tolerance."""
    s = np.linspace(0.0, length, 401)
    # Start from the small-deflection solution.
    w_slope = -q / (6.0 * ei) * (length**3 - (length - s) ** 3)
    kappa = -q * (length - s) ** 2 / (2.0 * ei)
    guess = np.vstack((np.arctan(w_slope), kappa, s, np.zeros_like(s)))

    def bc(ya, yb):
        return np.array((ya[0], yb[1], ya[2], ya[3]))

    sol = solve_bvp(_elastica_rhs(q, ei, length), bc, s, guess, tol=1e-10, max_nodes=200000)
    if not sol.success:
        raise RuntimeError(f"elastica collocation failed: {sol.message}")
    end = sol.sol(length)
    return np.array((end[2], 0.0, end[3]))


def elastica_shooting(length: float, ei: float, q: float) -> np.ndarray:
    """Tip [x, y, z] by shooting on the root curvature theta'(0), as a second method."""
    rhs = _elastica_rhs(q, ei, length)

    def integrate(kappa0: float):
        return solve_ivp(rhs, (0.0, length), (0.0, kappa0, 0.0, 0.0), rtol=1e-12, atol=1e-14, method="DOP853")

    def end_curvature(kappa0: float) -> float:
        return integrate(kappa0).y[1, -1]

    # The linear root curvature -q L^2 / (2 EI) overestimates the magnitude
    # (the lever arm shrinks as the rod hangs), so the root lies between it and 0.
    k_lin = -q * length**2 / (2.0 * ei)
    kappa0 = brentq(end_curvature, 1.05 * k_lin, 0.0, xtol=1e-15, rtol=1e-15, maxiter=200)
    y = integrate(kappa0).y[:, -1]
    return np.array((y[2], 0.0, y[3]))


def reference_tip(length: float, ei: float, rho_l: float, g: float) -> np.ndarray:
    q = rho_l * g
    tip = elastica_collocation(length, ei, q)
    tip_shoot = elastica_shooting(length, ei, q)
    gap = np.linalg.norm(tip - tip_shoot) / abs(tip[2])
    assert gap < 1e-7, f"collocation and shooting disagree by {gap:.2e} (relative to the deflection)"
    return tip


def check_reference() -> str:
    """The reference must reproduce q L^4 / (8 EI) for a very stiff rod (EI = 1)."""
    q = RHO_L * GRAVITY
    ei_stiff = 1.0
    tip = reference_tip(LENGTH, ei_stiff, RHO_L, GRAVITY)
    linear = q * LENGTH**4 / (8.0 * ei_stiff)
    rel = abs(-tip[2] - linear) / linear
    assert rel < 1e-3, f"stiff-case elastica tip {-tip[2]:.6e} vs q L^4/(8 EI) {linear:.6e}: {rel:.3%}"
    return (
        f"reference check, EI = 1 N m^2: elastica tip deflection {-tip[2]:.6e} m, "
        f"q L^4 / (8 EI) = {linear:.6e} m, relative difference {rel * 100:.4f} % (< 0.1 %)"
    )


# --------------------------------------------------------------------------
# Dynamic settling, shared by both peers
# --------------------------------------------------------------------------


@dataclass
class Stepper:
    """A dynamic peer ready to run: advance(k) takes k steps of h seconds; points() gives the (n + 1, 3) nodes, m."""

    name: str
    n: int
    h: float  # s
    advance: Callable[[int], None]
    points: Callable[[], np.ndarray]


@dataclass
class Milestone:
    """The moment a dynamic run first met one settle criterion."""

    speed: float  # the criterion, m/s
    seconds: float  # wall time since stepping began, s
    steps: int
    tip: np.ndarray  # m
    stretch: float  # largest relative segment stretch then


@dataclass
class Trace:
    """One dynamic run from straight: the milestones met, and where the tip finally came to rest."""

    name: str
    n: int
    h: float  # time step, s
    milestones: list[Milestone] = field(default_factory=list)
    check_seconds: list[float] = field(default_factory=list)  # wall time at each check, s
    check_tips: list[np.ndarray] = field(default_factory=list)  # tip at each check, m
    check_stretch: list[float] = field(default_factory=list)  # largest relative segment stretch at each check
    rest_tip: np.ndarray | None = None  # m, DRIFT_SIM_TIME after the tightest criterion (drift runs only)
    max_stretch: float = 0.0  # largest relative segment stretch at any check
    last_tip: np.ndarray | None = None  # m, where the timed stepping stopped
    seconds: float = 0.0  # wall time of the whole timed stepping, s
    notes: list[str] = field(default_factory=list)

    @property
    def settled(self) -> bool:
        return len(self.milestones) == len(SETTLE_SPEEDS)


@dataclass
class Run:
    """One simulator's equilibrium for one n, as the table shows it."""

    simulator: str
    n: int
    tip: np.ndarray | None = None  # m
    seconds: float | None = None  # wall time to settle (dlonet: the solve's own wall time), s
    settled: bool = False
    criterion: float | None = None  # loosest speed criterion that stops close enough to rest, m/s
    sim_time: float | None = None  # simulated time to settle, s (dynamic peers)
    steps: int | None = None
    h: float | None = None  # time step, s (dynamic peers)
    stretch: float | None = None  # largest relative segment stretch at rest
    max_stretch: float | None = None  # largest relative segment stretch seen at any check during the run
    drift: float | None = None  # distance from the charged tip to the rest tip, m
    process_seconds: float | None = None  # dlonet: wall time of the whole process, s
    traces: list[Trace] = field(default_factory=list)
    charged: list[float] = field(default_factory=list)  # each repeat's wall time to the charged stop (dlonet: solve), s
    notes: list[str] = field(default_factory=list)


def blown_up(tip: np.ndarray) -> bool:
    """An explicit integrator past its stability limit: non-finite, or the tip beyond the rod's reach."""
    return not np.all(np.isfinite(tip)) or np.linalg.norm(tip) > 1.5 * LENGTH


def edge_stretch(points: np.ndarray, n: int) -> float:
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return float(np.max(np.abs(lengths / (LENGTH / n) - 1.0)))


def settle(sim: Stepper, max_wall: float, drift_check: bool) -> Trace:
    """Steps from rest until the tightest settle criterion is met.

    The wall times recorded cover the stepping only: this function's own bookkeeping at each check (copying
    the nodes, speeds, stretch) is timed separately and left out, so that checking often costs the peer nothing.

    With drift_check, the run then goes on untimed for DRIFT_SIM_TIME to find its rest position.
    """
    trace = Trace(sim.name, sim.n, sim.h)
    steps_per_check = max(1, round(CHECK_INTERVAL / sim.h))
    interval = steps_per_check * sim.h
    last_tip = None
    quiet = [0] * len(SETTLE_SPEEDS)
    steps = 0
    bookkeeping = 0.0
    start = time.perf_counter()
    while True:
        sim.advance(steps_per_check)
        stepped = time.perf_counter()
        elapsed = stepped - start - bookkeeping
        steps += steps_per_check
        pts = sim.points()
        tip = pts[-1]
        if blown_up(tip):
            trace.notes.append(f"n = {sim.n}: {sim.name} blew up at t = {steps * sim.h:.3f} s")
            break
        stretch = edge_stretch(pts, sim.n)
        trace.max_stretch = max(trace.max_stretch, stretch)
        trace.check_seconds.append(elapsed)
        trace.check_tips.append(tip.copy())
        trace.check_stretch.append(stretch)
        if last_tip is not None:
            speed = np.linalg.norm(tip - last_tip) / interval
            quiet = [q + 1 if speed < v else 0 for q, v in zip(quiet, SETTLE_SPEEDS)]
        last_tip = tip.copy()
        while not trace.settled and steps * sim.h >= MIN_SIM_TIME and quiet[len(trace.milestones)] >= SETTLE_CHECKS:
            v = SETTLE_SPEEDS[len(trace.milestones)]
            trace.milestones.append(Milestone(v, elapsed, steps, tip.copy(), stretch))
        if trace.settled:
            break
        bookkeeping += time.perf_counter() - stepped
        if elapsed > max_wall:
            trace.notes.append(f"n = {sim.n}: {sim.name} did not settle within the cap of {max_wall:g} s of wall time")
            break
    trace.seconds = elapsed
    trace.last_tip = sim.points()[-1].copy()
    if drift_check and trace.settled:
        sim.advance(max(1, round(DRIFT_SIM_TIME / sim.h)))
        trace.rest_tip = sim.points()[-1].copy()
    return trace


def rest_tolerance(trace: Trace, ref: np.ndarray) -> float:
    """How close to rest a tip must be, m: DRIFT_FRACTION of the rest position's tip error."""
    return DRIFT_FRACTION * abs(trace.rest_tip[2] - ref[2])


def charge(traces: list[Trace], ref: np.ndarray) -> Run:
    """The table's entry from repeated runs: the earliest check from which the tip stays close to rest.

    The runs are deterministic (same tips at the same checks), so the first one, which knows the rest
    position, decides the check; the wall time is the median over the runs at that check.
    """
    first = traces[0]
    run = Run(first.name, first.n, h=first.h, traces=traces, max_stretch=first.max_stretch)
    for tr in traces:
        run.notes.extend(tr.notes)
    if not all(tr.settled for tr in traces) or first.rest_tip is None:
        run.tip = first.last_tip
        run.seconds = float(np.median([tr.seconds for tr in traces]))
        return run
    tol = rest_tolerance(first, ref)
    k = len(first.check_tips)
    while k > 0 and np.linalg.norm(first.check_tips[k - 1] - first.rest_tip) <= tol:
        k -= 1
    if k == len(first.check_tips):
        run.tip = first.last_tip
        run.seconds = float(np.median([tr.seconds for tr in traces]))
        run.notes.append(
            f"n = {first.n}: {first.name} was not within {DRIFT_FRACTION * 100:g} % of its error of the rest position "
            f"even at {SETTLE_SPEEDS[-1]:g} m/s"
        )
        return run
    run.settled = True
    steps_per_check = max(1, round(CHECK_INTERVAL / first.h))
    run.tip = first.check_tips[k]
    run.stretch = first.check_stretch[k]
    run.steps = (k + 1) * steps_per_check
    run.sim_time = run.steps * first.h
    run.drift = float(np.linalg.norm(run.tip - first.rest_tip))
    run.charged = [tr.check_seconds[k] for tr in traces]
    run.seconds = float(np.median(run.charged))
    for m in first.milestones:
        if np.linalg.norm(m.tip - first.rest_tip) <= tol:
            run.criterion = m.speed
            break
    return run


def describe(run: Run) -> str:
    """A one-line account of a charged dynamic run, for the notes."""
    times = ", ".join(f"{tr.seconds:.3g}" for tr in run.traces)
    if not run.settled:
        return f"NOT settled (stepping took {times} s); " + "; ".join(run.notes)
    online = "none of the speed criteria" if run.criterion is None else f"the {run.criterion:g} m/s criterion"
    return (
        f"within {DRIFT_FRACTION * 100:g} % of its error of rest from {run.sim_time:.3g} s simulated "
        f"({run.steps} steps of {run.h:.3g} s), {run.seconds:.3g} s of wall time (median of "
        f"{', '.join(f'{s:.3g}' for s in run.charged)}); "
        f"{online} is the loosest that would have stopped it close enough; the runs to {SETTLE_SPEEDS[-1]:g} m/s "
        f"took {times} s"
    )


def repeat_settle(make: Callable[[], Stepper], repeats: int, max_wall: float, ref: np.ndarray) -> Run:
    """Builds and settles the model `repeats` times (building is not timed); the first run also finds rest."""
    return charge([settle(make(), max_wall, drift_check=(k == 0)) for k in range(repeats)], ref)


# --------------------------------------------------------------------------
# PyElastica: Cosserat rod, analytical linear damping, position Verlet
# --------------------------------------------------------------------------

# Cross-section radius of the Cosserat rod. Only E I matters for the static
# answer, but the radius also sets the stretch and shear stiffness
# (E A = 4 E I / r^2) and the explicit time step (which shrinks with r): at
# 5 mm, stretch and shear strains stay near 1e-4 under the rod's whole weight,
# which moves the tip by about 0.02 %, a small fraction of the errors below.
ELASTICA_RADIUS = 0.005  # m
# Shear modulus G = E / (2 (1 + nu)) with nu = 0, as MuJoCo's poisson = 0 below.
# A stiffer G buys nothing visible in the statics and shortens the step.
ELASTICA_SHEAR_FACTOR = 0.5
# Time step as a fraction of the explicit stability estimate below; the
# blow-up check in settle() catches a step that is too long.
ELASTICA_CFL = 0.6
ELASTICA_MAX_WALL = 300.0  # s per run, the default cap


class _EndCouple:
    """Builds a PyElastica forcing that puts +F z on the last node and -F z on the one before: an end couple."""

    @staticmethod
    def forcing(elastica):
        class EndCouple(elastica.NoForces):
            def __init__(self, force: float) -> None:
                super().__init__()
                self.force = force

            def apply_forces(self, system, time: float = 0.0) -> None:
                system.external_forces[2, -1] += self.force
                system.external_forces[2, -2] -= self.force

        return EndCouple


def elastica_stepper(n: int, gravity: bool = True, couple: float = 0.0) -> Stepper:
    import elastica

    class Simulator(elastica.BaseSystemCollection, elastica.Constraints, elastica.Forcing, elastica.Damping):
        pass

    radius = ELASTICA_RADIUS
    area = math.pi * radius**2
    inertia = math.pi * radius**4 / 4.0
    young = EI / inertia
    density = RHO_L / area
    shear = ELASTICA_SHEAR_FACTOR * young
    rod = elastica.CosseratRod.straight_rod(
        n,
        np.zeros(3),
        np.array([1.0, 0.0, 0.0]),
        np.array([0.0, 0.0, 1.0]),
        LENGTH,
        radius,
        density,
        youngs_modulus=young,
        shear_modulus=shear,
    )
    # Explicit stability: the stiffest modes are the axial/bending waves over
    # one element (speed sqrt(E / rho)) and the shear-rotation oscillation of
    # one element, omega = 2 sqrt(alpha G / rho) / r.
    dx = LENGTH / n
    wave = math.sqrt(young / density)
    omega_shear = 2.0 * math.sqrt((27.0 / 28.0) * shear / density) / radius
    dt = ELASTICA_CFL * min(dx / wave, 2.0 / omega_shear)

    sim = Simulator()
    sim.append(rod)
    sim.constrain(rod).using(elastica.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    if gravity:
        sim.add_forcing_to(rod).using(elastica.GravityForces, acc_gravity=np.array([0.0, 0.0, -GRAVITY]))
    if couple:
        sim.add_forcing_to(rod).using(_EndCouple.forcing(elastica), force=couple)
    # uniform_damping_constant is a rate (1/s): v <- v exp(-rate dt) each step.
    sim.dampen(rod).using(elastica.AnalyticalLinearDamper, uniform_damping_constant=DAMPING_RATE, time_step=dt)
    sim.finalize()
    stepper = elastica.PositionVerlet()
    clock = [0.0]

    def advance(k: int) -> None:
        t = clock[0]
        for _ in range(k):
            t = stepper.step(sim, t, dt)
        clock[0] = t

    return Stepper("PyElastica", n, dt, advance, lambda: rod.position_collection.T.copy())


def warm_up_elastica() -> float:
    """Numba compiles PyElastica's kernels on first use; do that outside the timed runs."""
    start = time.perf_counter()
    elastica_stepper(4).advance(10)
    elastica_stepper(4, gravity=False, couple=1e-3).advance(10)
    return time.perf_counter() - start


# --------------------------------------------------------------------------
# MuJoCo: 1-D flexcomp (discrete elastic rod), discrete integrator
# --------------------------------------------------------------------------

# Flex radius: only E I matters for the static answer; MuJoCo requires it to be
# below half the point spacing (2.5 mm at n = 100).
MUJOCO_RADIUS = 0.002  # m
# Step of the discrete integrator: the top of the 1-4 ms the MuJoCo docs call
# typical. Longer steps settle in less wall time but soften the edge rows:
# the h = 10 ms notes in RESULTS.md measure that.
MUJOCO_TIMESTEP = 0.004  # s
MUJOCO_FAST_TIMESTEP = 0.01  # s, for those notes
# Edge (inextensibility) equality rows: a time constant far below the step and
# the maximal impedance make them close to rigid. With MuJoCo's defaults
# (solref 0.02 1, solimp 0.9 0.95) the edges of this cantilever stretch by tens
# of percent: the notes in RESULTS.md measure that too.
MUJOCO_EDGE_SOLREF = "0.0001 1"
MUJOCO_EDGE_SOLIMP = "0.9999 0.9999 0.001"
MUJOCO_DEFAULT_SOLREF = "0.02 1"  # MuJoCo's defaults for equality rows
MUJOCO_DEFAULT_SOLIMP = "0.9 0.95 0.001"
MUJOCO_MAX_WALL = 120.0  # s per run, the default cap


def mujoco_xml(n: int, solref: str, solimp: str, timestep: float, gravity: bool) -> str:
    dx = LENGTH / n
    young = EI / (math.pi * MUJOCO_RADIUS**4 / 4.0)
    g = -GRAVITY if gravity else 0.0
    # A 1-D grid flexcomp is centred on pos: shift it so that point 0 is the origin.
    return f"""<mujoco model="cantilever">
  <option timestep="{timestep}" integrator="discrete" solver="Newton" tolerance="1e-10"
          iterations="200" gravity="0 0 {g}"/>
  <worldbody>
    <flexcomp name="rod" type="grid" dim="1" count="{n + 1} 1 1" spacing="{dx} {dx} {dx}"
              pos="{LENGTH / 2} 0 0" radius="{MUJOCO_RADIUS}" mass="{RHO_L * LENGTH}">
      <edge equality="true" solref="{solref}" solimp="{solimp}"/>
      <elasticity young="{young}" poisson="0"/>
      <pin id="0 1"/>
      <contact contype="0" conaffinity="0"/>
    </flexcomp>
  </worldbody>
</mujoco>"""


def mujoco_stepper(
    n: int,
    solref: str = MUJOCO_EDGE_SOLREF,
    solimp: str = MUJOCO_EDGE_SOLIMP,
    timestep: float = MUJOCO_TIMESTEP,
    gravity: bool = True,
    couple: float = 0.0,
) -> Stepper:
    import mujoco

    model = mujoco.MjModel.from_xml_string(mujoco_xml(n, solref, solimp, timestep, gravity))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    if np.linalg.norm(data.flexvert_xpos[0]) > 1e-12 or abs(data.flexvert_xpos[n][0] - LENGTH) > 1e-12:
        raise RuntimeError("MuJoCo flexcomp points are not where the cantilever should be")
    # flexcomp gives every point mass / npoints. Lump the rod's mass per length
    # as PyElastica does (and as a uniform rod is): q dx on interior points,
    # q dx / 2 on the free end. Points 0 and 1 are pinned, their mass is moot.
    # Damping: the same mass-proportional rate as PyElastica, on the slide dofs.
    dx = LENGTH / n
    for k in range(2, n + 1):
        body = model.flex_vertbodyid[k]
        model.body_mass[body] = RHO_L * dx if k < n else 0.5 * RHO_L * dx
        for j in range(model.body_jntnum[body]):
            joint = model.body_jntadr[body] + j
            model.dof_damping[model.jnt_dofadr[joint]] = DAMPING_RATE * model.body_mass[body]
    if couple:
        data.xfrc_applied[model.flex_vertbodyid[n], 2] = couple
        data.xfrc_applied[model.flex_vertbodyid[n - 1], 2] = -couple

    def advance(k: int) -> None:
        mujoco.mj_step(model, data, nstep=k)

    return Stepper("MuJoCo", n, model.opt.timestep, advance, lambda: data.flexvert_xpos.copy())


def mujoco_has_cable_composite() -> str:
    """Whether the installed MuJoCo still has the cable composite (removed in 4.x), for the record."""
    import mujoco

    xml = (
        '<mujoco><worldbody><composite type="cable" count="5 1 1" size="0.5">'
        '<geom type="capsule" size=".002"/></composite></worldbody></mujoco>'
    )
    try:
        mujoco.MjModel.from_xml_string(xml)
    except ValueError as err:
        return (
            f"the cable composite is absent (loading one fails: {str(err).splitlines()[0]}); the 1-D flexcomp is used"
        )
    return "the cable composite still loads in this version; the 1-D flexcomp is used all the same"


# --------------------------------------------------------------------------
# Stiffness sanity check: does each peer's bending stiffness come out as EI?
# --------------------------------------------------------------------------
#
# Gravity off, and a couple at the free end (+F z on the last node, -F z on the
# one before). Every interior section then carries the same bending moment
# M = F (x_n - x_{n-1}), exact at any deflection for forces of fixed direction,
# so the rod bends into an arc of curvature M / EI whatever the clamp does. The
# curvature is measured from the turning angles of the edges; the vertex next
# to the clamp and the last one (whose element carries the couple's shear) are
# left out. This isolates the stiffness from the clamp's O(dx) error, which the
# self-weight case mixes in.

SANITY_SEGMENTS = 25
SANITY_ANGLE = 0.1  # rad: the arc's total turning, M L / EI, a small deflection


def couple_stiffness(points: np.ndarray, force: float) -> tuple[float, float]:
    """(EI implied by the settled arc, N m^2; the relative spread of the per-vertex values)."""
    n = len(points) - 1
    edges = np.diff(points, axis=0)
    theta = np.arctan2(edges[:, 2], edges[:, 0])
    turning = np.abs(np.diff(theta))[1:-1]  # vertices 2 .. n-2
    moment = abs(force * (points[-1, 0] - points[-2, 0]))
    per_vertex = moment / (turning / (LENGTH / n))
    return float(per_vertex.mean()), float((per_vertex.max() - per_vertex.min()) / per_vertex.mean())


def stiffness_check(make: Callable[..., Stepper], max_wall: float) -> str:
    n = SANITY_SEGMENTS
    force = SANITY_ANGLE * EI / (LENGTH * (LENGTH / n))
    sim = make(n, gravity=False, couple=force)
    trace = settle(sim, max_wall, drift_check=False)
    if not trace.settled:
        return f"{sim.name}: the end-couple case did not settle ({'; '.join(trace.notes)})"
    ei, spread = couple_stiffness(sim.points(), force)
    return (
        f"stiffness check, {sim.name} (n = {n}, no gravity, end couple turning the rod by "
        f"{SANITY_ANGLE} rad): EI from the settled arc = {ei:.6g} N m^2 against the {EI} set, "
        f"ratio {ei / EI:.5f} (spread over the vertices {spread:.1e})"
    )


def dlonet_stiffness_check(binary: str) -> str:
    """dlonet has no end couple on its command line: a small tip load against P L^3 / (3 EI) instead."""
    load = 0.01 * EI / LENGTH**2  # P L^2 / EI = 0.01
    rho = 1e-9  # kg/m: the CLI needs a mass; its weight adds q L^4 / (8 EI) below
    linear = load * LENGTH**3 / (3.0 * EI) + rho * GRAVITY * LENGTH**4 / (8.0 * EI)
    parts = []
    for n in (50, 200):
        deflection = -dlonet_json(binary, n, rho, load)["tip"][2]
        parts.append(f"n = {n}: tip deflection {deflection:.6e} m, implied EI ratio {linear / deflection:.5f}")
    return (
        f"stiffness check, dlonet (P L^2 / EI = 0.01 at the tip, mass per length {rho:g} kg/m, against "
        f"P L^3 / (3 EI) + q L^4 / (8 EI) = {linear:.6e} m): " + "; ".join(parts)
    )


# --------------------------------------------------------------------------
# dlonet: the quasi-static solver under comparison
# --------------------------------------------------------------------------


def dlonet_command(binary: str, n: int, rho_l: float = RHO_L, tip_load: float = 0.0) -> list[str]:
    cmd = [
        binary, "rod", "cantilever", "--length", repr(LENGTH), "--ei", repr(EI),
        "--mass-per-length", repr(rho_l), "--segments", str(n), "--json",
    ]  # fmt: skip
    if tip_load:
        cmd += ["--tip-load", repr(tip_load)]
    return cmd


def dlonet_json(binary: str, n: int, rho_l: float = RHO_L, tip_load: float = 0.0) -> dict:
    cmd = dlonet_command(binary, n, rho_l, tip_load)
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd)} exited with {proc.returncode}: {proc.stderr.strip()}")
    out = json.loads(proc.stdout)
    if out.get("status", "converged") != "converged":
        raise RuntimeError(f"{shlex.join(cmd)} reports status {out.get('status')}")
    return out


def run_dlonet(binary: str, n: int, repeats: int) -> Run:
    """`dlonet rod cantilever ... --json`, repeated: the median solve time and the median whole-process time."""
    dlonet_json(binary, n)  # untimed: page the binary in
    solves, walls = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        out = dlonet_json(binary, n)
        walls.append(time.perf_counter() - start)
        solves.append(float(out["seconds"]))
    run = Run("dlonet", n, tip=np.array(out["tip"], dtype=float), settled=True)
    run.seconds = float(np.median(solves))
    run.charged = solves
    run.process_seconds = float(np.median(walls))
    run.notes.append(
        f"n = {n}: dlonet {out.get('iterations')} Newton iterations, residual {out.get('residual'):.2e}, solve "
        f"{run.seconds:.3e} s (median of {repeats}; min {min(solves):.3e}, max {max(solves):.3e}), whole process "
        f"{run.process_seconds:.3e} s (median; fork, exec, parse, solve, print)"
    )
    return run


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------


def tip_error(run: Run, ref: np.ndarray) -> float:
    """Relative tip deflection error, |z - z_ref| / |z_ref|."""
    if run.tip is None:
        return float("nan")
    return abs(run.tip[2] - ref[2]) / abs(ref[2])


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": platform.python_version()}
    for pkg in ("pyelastica", "mujoco", "numpy", "scipy", "numba"):
        try:
            found[pkg] = version(pkg)
        except PackageNotFoundError:
            found[pkg] = "not installed"
    return found


def machine() -> str:
    try:
        lscpu = subprocess.run(["lscpu"], check=False, capture_output=True, text=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in lscpu.splitlines() if "Model name" in ln), "?")
    except OSError:
        model = platform.processor() or "?"
    return f"{model}, {os.cpu_count()} logical CPUs (shared with other jobs), {platform.system()} {platform.release()}"


def g6(tip: np.ndarray | None) -> str:
    return "-" if tip is None else f"{tip[2]:.6f}"


def g3(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.3g}"


def goal_line(label: str, peer: Run, base: Run, ref: np.ndarray) -> str:
    """One n's verdict on the goal of issue 3 against one peer run."""
    speed_solve = peer.seconds / base.seconds
    speed_proc = peer.seconds / base.process_seconds
    err_ratio = tip_error(base, ref) / tip_error(peer, ref)

    def verdict(speedup: float) -> str:
        return "met" if speedup >= 300 and err_ratio <= 0.1 else "NOT met"

    # On a shared machine the medians carry other jobs' load; the fastest repeats show the uncontended cost.
    speed_best = min(peer.charged) / min(base.charged) if peer.charged and base.charged else float("nan")
    return (
        f"- n = {base.n}: {label} ({peer.seconds:.3g} s). dlonet's tip error is {err_ratio:.3g} of its error; "
        f"dlonet is {speed_solve:.3g} times faster counting the solve (goal {verdict(speed_solve)}; fastest repeat "
        f"against fastest repeat: {speed_best:.3g} times, goal {verdict(speed_best)}) and {speed_proc:.3g} times "
        f"faster counting the whole process (goal {verdict(speed_proc)})."
    )


def report(
    ref: np.ndarray, results: dict[int, dict[str, Run]], header: list[str], notes: list[str], extra_goal: list[str]
) -> str:
    lines = list(header)
    lines += [
        "",
        (
            f"Reference tip (planar elastica, collocation checked by shooting): x = {ref[0]:.6f} m, z = {ref[2]:.6f} m "
            f"(deflection {-ref[2]:.6f} m)."
        ),
        "",
        (
            "| n | simulator | tip z (m) | tip error (%) | wall time to settle (s; dlonet: its solve `seconds`) "
            "| dlonet whole process (s) "
            "| time ratio peer / dlonet solve | time ratio peer / dlonet process | error ratio peer / dlonet "
            "| settled | max segment stretch at rest |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    summary = []
    for n, by_sim in results.items():
        base = by_sim.get("dlonet")
        for name in ("PyElastica", "MuJoCo", "dlonet"):
            run = by_sim.get(name)
            if run is None:
                continue
            err = tip_error(run, ref)
            t_solve = t_proc = e_ratio = None
            if base is not None and name != "dlonet":
                t_solve = run.seconds / base.seconds
                t_proc = run.seconds / base.process_seconds
                e_ratio = err / tip_error(base, ref)
            lines.append(
                f"| {n} | {name} | {g6(run.tip)} | {err * 100:.4f} | {run.seconds:.3g} "
                f"| {g3(run.process_seconds)} | {g3(t_solve)} | {g3(t_proc)} | {g3(e_ratio)} "
                f"| {'yes' if run.settled else 'NO'} | {'-' if run.stretch is None else f'{run.stretch:.1e}'} |"
            )
        peers = [by_sim[s] for s in ("PyElastica", "MuJoCo") if s in by_sim and by_sim[s].settled]
        if base is not None and peers:
            fastest = min(peers, key=lambda r: r.seconds)
            summary.append(goal_line(f"the faster peer is {fastest.simulator}", fastest, base, ref))
    lines += [
        "",
        (
            "Settling of the dynamic peers. Rest = where the tip is "
            f"{DRIFT_SIM_TIME:g} s of simulated time after the tightest speed criterion. The charged stop (first "
            "row of each group, used above) is the first check after which the tip stays within "
            f"{DRIFT_FRACTION * 100:g} % of the tip error of rest; the other rows are speed criteria (tip speed "
            f"below v over {SETTLE_CHECKS} checks {CHECK_INTERVAL:g} s of simulated time apart), a stopping rule "
            "that does not know the answer: 'ok' marks those that stop close enough to rest."
        ),
        "",
        (
            "| n | simulator | stop | wall time (s, median) | steps | simulated time (s) | tip error (%) "
            "| distance to rest (m) | distance / tip error of rest | max segment stretch during the run |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, by_sim in results.items():
        for name in ("PyElastica", "MuJoCo"):
            run = by_sim.get(name)
            if run is None or not run.traces or run.traces[0].rest_tip is None:
                continue
            first = run.traces[0]
            err_rest = abs(first.rest_tip[2] - ref[2])
            rows = []
            if run.settled:
                rows.append((f"earliest within {DRIFT_FRACTION * 100:g} % (charged)", run.seconds, run.steps, run.tip))
            for k, m in enumerate(first.milestones):
                wall = float(np.median([tr.milestones[k].seconds for tr in run.traces if len(tr.milestones) > k]))
                ok = np.linalg.norm(m.tip - first.rest_tip) <= rest_tolerance(first, ref)
                rows.append((f"v < {m.speed:g} m/s{' ok' if ok else ''}", wall, m.steps, m.tip))
            for label, wall, steps, tip in rows:
                dist = float(np.linalg.norm(tip - first.rest_tip))
                lines.append(
                    f"| {n} | {name} | {label} | {wall:.3g} | {steps} | {steps * first.h:.3g} "
                    f"| {abs(tip[2] - ref[2]) / abs(ref[2]) * 100:.4f} | {dist:.2e} | {dist / err_rest:.2e} "
                    f"| {first.max_stretch:.1e} |"
                )
    summary += extra_goal
    if summary:
        lines += [
            "",
            (
                "Against the goal of issue 3 (at least 300 times faster than the faster peer at a tenth of its "
                "error or better):"
            ),
            "",
        ] + summary
    lines += ["", "Notes:", ""] + [f"- {x}" for x in notes]
    return "\n".join(lines) + "\n"


def binary_name(path: str) -> str:
    """The binary as the repository names it: the path from the repository
    root (the working directory run.sh sets) when it lies inside, else only
    its file name, so that no machine's directory layout lands in RESULTS.md."""
    full = os.path.realpath(path)
    root = os.path.realpath(os.getcwd())
    if os.path.commonpath([full, root]) == root:
        return os.path.relpath(full, root)
    return f"{os.path.basename(full)} (outside the repository)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dlonet", help="path to the dlonet binary (omit to skip dlonet)")
    parser.add_argument("--segments", type=int, nargs="+", default=list(SEGMENTS))
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per peer and n (the median is kept)")
    parser.add_argument(
        "--elastica-repeats", type=int, default=None, help="timed PyElastica runs per n (default: 3, at most --repeats)"
    )
    parser.add_argument("--dlonet-repeats", type=int, default=21)
    parser.add_argument("--elastica-max-wall", type=float, default=ELASTICA_MAX_WALL, help="cap per PyElastica run, s")
    parser.add_argument("--mujoco-max-wall", type=float, default=MUJOCO_MAX_WALL, help="cap per MuJoCo run, s")
    parser.add_argument("--skip-elastica", action="store_true")
    parser.add_argument("--skip-extras", action="store_true", help="leave out the MuJoCo default-solref and h notes")
    parser.add_argument("--output", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "RESULTS.md"))
    parser.add_argument("--command", default=None, help="the command line to record in the report")
    args = parser.parse_args()
    el_repeats = args.elastica_repeats or min(3, args.repeats)
    load_start = os.getloadavg()
    started = time.perf_counter()

    notes = [check_reference()]
    print(notes[0], flush=True)
    ref = reference_tip(LENGTH, EI, RHO_L, GRAVITY)

    if not args.skip_elastica:
        warm = warm_up_elastica()
        notes.append(f"PyElastica's numba kernels were compiled (or loaded from cache) before timing: {warm:.1f} s")

    checks = [stiffness_check(mujoco_stepper, args.mujoco_max_wall)]
    if not args.skip_elastica:
        checks.append(stiffness_check(elastica_stepper, args.elastica_max_wall))
    if args.dlonet:
        checks.append(dlonet_stiffness_check(args.dlonet))
    for line in checks:
        print(line, flush=True)

    results: dict[int, dict[str, Run]] = {}
    for n in args.segments:
        by_sim: dict[str, Run] = {}
        if not args.skip_elastica:
            by_sim["PyElastica"] = run = repeat_settle(
                lambda n=n: elastica_stepper(n), el_repeats, args.elastica_max_wall, ref
            )
            run.notes.append(f"n = {n}: PyElastica {describe(run)}")
            print(run.notes[-1], flush=True)
        by_sim["MuJoCo"] = run = repeat_settle(lambda n=n: mujoco_stepper(n), args.repeats, args.mujoco_max_wall, ref)
        run.notes.append(f"n = {n}: MuJoCo {describe(run)}")
        print(run.notes[-1], flush=True)
        if args.dlonet:
            by_sim["dlonet"] = run_dlonet(args.dlonet, n, args.dlonet_repeats)
            print(by_sim["dlonet"].notes[-1], flush=True)
        results[n] = by_sim
        for run in by_sim.values():
            notes.extend(run.notes)

    notes.append(f"MuJoCo {versions()['mujoco']}: {mujoco_has_cable_composite()}.")
    extra_goal: list[str] = []
    if not args.skip_extras:
        default = settle(
            mujoco_stepper(50, MUJOCO_DEFAULT_SOLREF, MUJOCO_DEFAULT_SOLIMP), args.mujoco_max_wall, drift_check=False
        )
        tip = default.milestones[-1].tip if default.milestones else None
        stretch = default.milestones[-1].stretch if default.milestones else float("nan")
        err = abs(tip[2] - ref[2]) / abs(ref[2]) if tip is not None else float("nan")
        line = (
            f"MuJoCo with its default edge solref / solimp ({MUJOCO_DEFAULT_SOLREF} / {MUJOCO_DEFAULT_SOLIMP}) at "
            f"n = 50: edges stretch by up to {stretch * 100:.1f} % at rest and the tip error is "
            f"{err * 100:.1f} %; the table uses {MUJOCO_EDGE_SOLREF} / {MUJOCO_EDGE_SOLIMP}."
        )
        notes.append(line)
        print(line, flush=True)
        for n in args.segments:
            fast = repeat_settle(
                lambda n=n: mujoco_stepper(n, timestep=MUJOCO_FAST_TIMESTEP), args.repeats, args.mujoco_max_wall, ref
            )
            line = (
                f"MuJoCo at h = {MUJOCO_FAST_TIMESTEP * 1e3:g} ms instead of {MUJOCO_TIMESTEP * 1e3:g} ms, n = {n}: "
                f"{describe(fast)}, tip error {tip_error(fast, ref) * 100:.3f} %, edge stretch {fast.stretch:.1e} at "
                f"rest, {fast.max_stretch:.1e} at most during the run"
            )
            base = results[n].get("dlonet")
            if base is not None and fast.settled:
                extra_goal.append(
                    goal_line(f"against MuJoCo at h = {MUJOCO_FAST_TIMESTEP * 1e3:g} ms", fast, base, ref)
                )
            notes.append(line)
            print(line, flush=True)

    ver = versions()
    command = args.command or shlex.join([sys.executable] + sys.argv)
    load_end = os.getloadavg()
    header = [
        "# Peers side by side: static cantilever from straight",
        "",
        (
            f"Cantilever: L = {LENGTH} m, EI = {EI} N m^2, mass per length {RHO_L} kg/m, g = {GRAVITY} m/s^2 (-z), "
            "clamped at the origin pointing +x, started straight, brought to static equilibrium. Written by "
            "benches/peers/compare.py through run.sh."
        ),
        "",
        f"- date (UTC): {datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M')}",
        f"- machine: {machine()}; load average {load_start[0]:.2f} at the start, {load_end[0]:.2f} at the end",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in ver.items()),
        f"- dlonet binary: {binary_name(args.dlonet) if args.dlonet else 'not run'}"
        + (f" ({os.environ['DLONET_REV']})" if "DLONET_REV" in os.environ else ""),
        f"- command: `{command}`",
        f"- whole script: {time.perf_counter() - started:.0f} s",
        "",
        (
            "Method. Tip error = |z - z_ref| / |z_ref|. Wall time to settle: PyElastica and MuJoCo step from straight "
            "(model construction, imports and JIT compilation not timed) until the tip speed has stayed below "
            f"{SETTLE_SPEEDS[-1]:g} m/s over {SETTLE_CHECKS} checks {CHECK_INTERVAL:g} s of simulated time apart, then "
            f"go on, untimed, {DRIFT_SIM_TIME:g} s to find where they rest; each is charged the wall time up to the "
            f"first check after which its tip stays within {DRIFT_FRACTION * 100:g} % of its own tip error of that "
            "rest position. That is the earliest any stopping rule could have stopped, a lower bound on the peer's "
            "time and so the comparison most favourable to the peers; the second table shows what speed criteria "
            f"({', '.join(f'{v:g}' for v in SETTLE_SPEEDS)} m/s) would have cost. Medians of {el_repeats} "
            f"PyElastica and {args.repeats} MuJoCo runs. dlonet: the solve's own wall time "
            "(the JSON `seconds`) and the whole process as Python's subprocess.run sees it (fork, exec, argument "
            f"parsing, solve, JSON out), medians of {args.dlonet_repeats} runs after one untimed run; note that the "
            "whole-process figure includes start-up costs that the peers' figures leave out. The 2 cores are shared "
            "with other jobs (load average above): medians of the peers moved by up to about 2x between runs of "
            "this script, so the goal lines also compare the fastest repeats. Both peers clamp the "
            'whole first element (PyElastica: position of node 0 and director of element 0; MuJoCo: `pin id="0 1"`) '
            f"and use the same mass-proportional damping rate {DAMPING_RATE:g} 1/s. PyElastica: CosseratRod, "
            f"r = {ELASTICA_RADIUS} m, E = EI / (pi r^4 / 4), G = {ELASTICA_SHEAR_FACTOR:g} E, AnalyticalLinearDamper "
            f"(uniform rate), PositionVerlet, dt = {ELASTICA_CFL:g} of the explicit stability estimate. MuJoCo: 1-D "
            f"flexcomp (discrete elastic rod elasticity, young = EI / (pi r^4 / 4), poisson 0), r = {MUJOCO_RADIUS} m, "
            f"edge equality with solref {MUJOCO_EDGE_SOLREF} and solimp {MUJOCO_EDGE_SOLIMP}, discrete integrator, "
            f"h = {MUJOCO_TIMESTEP} s, "
            "Newton solver, point masses re-lumped to q dx (q dx / 2 at the tip)."
        ),
        "",
        "Stiffness sanity checks (each simulator's stiffness parameter maps to the EI set):",
        "",
    ] + [f"- {c}" for c in checks]
    text = report(ref, results, header, notes, extra_goal)
    print(text)
    tmp = args.output + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
