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

# Settling: the tip speed must stay below SETTLE_SPEED over SETTLE_CHECKS
# consecutive checks (each CHECK_INTERVAL of simulated time apart).
SETTLE_SPEED = 1e-6  # m/s
CHECK_INTERVAL = 0.01  # s of simulated time
SETTLE_CHECKS = 3
MIN_SIM_TIME = 0.2  # s: the rod starts at rest, so a zero speed at t = 0 means nothing

# Mass-proportional damping rate shared by both dynamic peers, 1/s. The first
# bending mode of this cantilever has omega_1 = 1.875^2 sqrt(EI / (rho_l L^4))
# = 6.3 rad/s in the small-deflection limit, so a rate near 2 omega_1 is about
# critical for it. A scan with MuJoCo at n = 50 settled in 4.4, 3.0, 2.5, 2.5
# and 4.9 s of simulated time for rates 6, 9, 12, 16 and 24 1/s.
DAMPING_RATE = 12.0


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
# Results
# --------------------------------------------------------------------------


@dataclass
class Run:
    """One simulator's equilibrium for one n."""

    simulator: str
    n: int
    tip: np.ndarray | None = None  # m
    seconds: float | None = None  # wall time to settle (or the solve's wall time), s
    settled: bool = False
    sim_time: float | None = None  # simulated time to settle, s (dynamic peers)
    steps: int | None = None
    stretch: float | None = None  # largest relative segment stretch at rest
    process_seconds: float | None = None  # dlonet: wall time of the whole process, s
    notes: list[str] = field(default_factory=list)


def blown_up(tip: np.ndarray) -> bool:
    """An explicit integrator past its stability limit: non-finite, or the tip beyond the rod's reach."""
    return not np.all(np.isfinite(tip)) or np.linalg.norm(tip) > 1.5 * LENGTH


class Settler:
    """Decides when a dynamic run is at rest, from the tip position sampled every CHECK_INTERVAL."""

    def __init__(self) -> None:
        self.last_tip: np.ndarray | None = None
        self.quiet = 0

    def update(self, t: float, tip: np.ndarray) -> bool:
        if self.last_tip is not None:
            speed = np.linalg.norm(tip - self.last_tip) / CHECK_INTERVAL
            self.quiet = self.quiet + 1 if speed < SETTLE_SPEED else 0
        self.last_tip = tip.copy()
        return t >= MIN_SIM_TIME and self.quiet >= SETTLE_CHECKS


# --------------------------------------------------------------------------
# PyElastica: Cosserat rod, analytical linear damping, position Verlet
# --------------------------------------------------------------------------

# Cross-section radius of the Cosserat rod. Only E I matters for the static
# answer, but the radius also sets the stretch and shear stiffness
# (E A = 4 E I / r^2) and the explicit time step (which shrinks with r): 5 mm
# keeps stretch and shear strains near 3e-4 under the rod's whole weight.
ELASTICA_RADIUS = 0.005  # m
# Shear modulus as a multiple of E: above the isotropic E / 3 so that shear is
# negligible (near-unshearable), at the price of a shorter time step.
ELASTICA_SHEAR_FACTOR = 1.0
# Time step as a fraction of the explicit stability estimate below: 0.6 is
# stable at n = 25, 50, 100; 0.7 blew up at n = 100 and 0.9 at n = 50.
ELASTICA_CFL = 0.6
ELASTICA_MAX_WALL = 240.0  # s per run


def _elastica_damper_kwargs(elastica, rate: float, dt: float) -> dict:
    """The damping keywords of the installed AnalyticalLinearDamper (the API changed across versions)."""
    import inspect

    src = inspect.getsource(elastica.AnalyticalLinearDamper.__init__)
    if "uniform_damping_constant" in src:
        return {"uniform_damping_constant": rate, "time_step": dt}
    # Older releases: one damping constant with the same meaning (a rate, 1/s).
    return {"damping_constant": rate, "time_step": dt}


def _elastica_setup(n: int):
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
    sim.add_forcing_to(rod).using(elastica.GravityForces, acc_gravity=np.array([0.0, 0.0, -GRAVITY]))
    sim.dampen(rod).using(elastica.AnalyticalLinearDamper, **_elastica_damper_kwargs(elastica, DAMPING_RATE, dt))
    sim.finalize()
    stepper = elastica.PositionVerlet()
    return sim, rod, stepper, dt


def run_elastica(n: int, max_wall: float = ELASTICA_MAX_WALL) -> Run:
    sim, rod, stepper, dt = _elastica_setup(n)
    run = Run("PyElastica", n)
    steps_per_check = max(1, round(CHECK_INTERVAL / dt))
    settler = Settler()
    t = 0.0
    steps = 0
    start = time.perf_counter()
    while True:
        for _ in range(steps_per_check):
            t = stepper.step(sim, t, dt)
        steps += steps_per_check
        tip = rod.position_collection[:, -1]
        if blown_up(tip):
            run.notes.append(f"n = {n}: PyElastica blew up at t = {t:.3f} s")
            break
        if settler.update(steps * dt, tip):
            run.settled = True
            break
        if time.perf_counter() - start > max_wall:
            run.notes.append(f"n = {n}: PyElastica did not settle within {max_wall:.0f} s of wall time")
            break
    run.seconds = time.perf_counter() - start
    run.tip = rod.position_collection[:, -1].copy()
    run.sim_time = steps * dt
    run.steps = steps
    run.stretch = float(np.max(np.abs(rod.lengths / rod.rest_lengths - 1.0)))
    run.notes.append(
        f"n = {n}: PyElastica dt = {dt:.3e} s, {steps} steps, {steps * dt:.2f} s simulated, "
        f"element stretch at rest {run.stretch:.2e}"
    )
    return run


def warm_up_elastica() -> float:
    """Numba compiles PyElastica's kernels on first use; do that outside the timed runs."""
    start = time.perf_counter()
    sim, _rod, stepper, dt = _elastica_setup(4)
    t = 0.0
    for _ in range(10):
        t = stepper.step(sim, t, dt)
    return time.perf_counter() - start


# --------------------------------------------------------------------------
# MuJoCo: 1-D flexcomp (discrete elastic rod), discrete integrator
# --------------------------------------------------------------------------

# Flex radius: only E I matters for the static answer; MuJoCo requires it to be
# below half the point spacing (2.5 mm at n = 100).
MUJOCO_RADIUS = 0.002  # m
# Step of the discrete integrator: the top of the 1-4 ms the MuJoCo docs call
# typical. Longer steps settle in less wall time but soften the edge rows
# (stretch grows roughly with h^2 n^2): see the h = 10 ms note in RESULTS.md.
MUJOCO_TIMESTEP = 0.004  # s
MUJOCO_FAST_TIMESTEP = 0.01  # s, for that note
# Edge (inextensibility) equality rows: a time constant far below the step and
# the maximal impedance make them close to rigid. With MuJoCo's defaults
# (solref 0.02 1, solimp 0.9 0.95) the edges of this cantilever stretch by up
# to ~40 % and the tip is ~40 % off.
MUJOCO_EDGE_SOLREF = "0.0001 1"
MUJOCO_EDGE_SOLIMP = "0.9999 0.9999 0.001"
MUJOCO_MAX_WALL = 120.0  # s per run


def mujoco_xml(n: int, solref: str, solimp: str, timestep: float) -> str:
    dx = LENGTH / n
    young = EI / (math.pi * MUJOCO_RADIUS**4 / 4.0)
    # A 1-D grid flexcomp is centred on pos: shift it so that point 0 is the origin.
    return f"""<mujoco model="cantilever">
  <option timestep="{timestep}" integrator="discrete" solver="Newton" tolerance="1e-10"
          iterations="200" gravity="0 0 {-GRAVITY}"/>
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


def _mujoco_setup(n: int, solref: str, solimp: str, timestep: float):
    import mujoco

    model = mujoco.MjModel.from_xml_string(mujoco_xml(n, solref, solimp, timestep))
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
    return mujoco, model, data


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
        return f"the cable composite is absent (loading one fails: {str(err).splitlines()[0]}); the 1-D flexcomp is used"
    return "the cable composite still loads in this version; the 1-D flexcomp is used all the same"


def edge_stretch(points: np.ndarray, n: int) -> float:
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return float(np.max(np.abs(lengths / (LENGTH / n) - 1.0)))


def run_mujoco(
    n: int,
    solref: str = MUJOCO_EDGE_SOLREF,
    solimp: str = MUJOCO_EDGE_SOLIMP,
    timestep: float = MUJOCO_TIMESTEP,
    max_wall: float = MUJOCO_MAX_WALL,
) -> Run:
    mujoco, model, data = _mujoco_setup(n, solref, solimp, timestep)
    run = Run("MuJoCo", n)
    h = model.opt.timestep
    steps_per_check = max(1, round(CHECK_INTERVAL / h))
    settler = Settler()
    steps = 0
    max_stretch = 0.0
    start = time.perf_counter()
    while True:
        for _ in range(steps_per_check):
            mujoco.mj_step(model, data)
        steps += steps_per_check
        tip = data.flexvert_xpos[n]
        max_stretch = max(max_stretch, edge_stretch(data.flexvert_xpos, n))
        if blown_up(tip):
            run.notes.append(f"n = {n}: MuJoCo blew up at t = {data.time:.3f} s")
            break
        if settler.update(steps * h, tip):
            run.settled = True
            break
        if time.perf_counter() - start > max_wall:
            run.notes.append(f"n = {n}: MuJoCo did not settle within {max_wall:.0f} s of wall time")
            break
    run.seconds = time.perf_counter() - start
    run.tip = data.flexvert_xpos[n].copy()
    run.sim_time = steps * h
    run.steps = steps
    final_stretch = edge_stretch(data.flexvert_xpos, n)
    run.notes.append(
        f"n = {n}: MuJoCo h = {h:.3g} s, {steps} steps, {steps * h:.2f} s simulated, "
        f"edge stretch at rest {final_stretch:.2e}, max over the run {max_stretch:.2e}"
    )
    run.stretch = final_stretch
    return run


MUJOCO_DEFAULT_SOLREF = "0.02 1"  # MuJoCo's defaults for equality rows
MUJOCO_DEFAULT_SOLIMP = "0.9 0.95 0.001"


# --------------------------------------------------------------------------
# dlonet: the quasi-static solver under comparison
# --------------------------------------------------------------------------


def run_dlonet(binary: str, n: int, repeats: int) -> Run:
    """`dlonet rod cantilever ... --json`, repeated; keeps the run with the median solve time."""
    cmd = [
        binary, "rod", "cantilever", "--length", repr(LENGTH), "--ei", repr(EI),
        "--mass-per-length", repr(RHO_L), "--segments", str(n), "--json",
    ]  # fmt: skip
    outcomes = []
    for _ in range(repeats):
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise RuntimeError(f"{shlex.join(cmd)} exited with {proc.returncode}: {proc.stderr.strip()}")
        out = json.loads(proc.stdout)
        outcomes.append((float(out["seconds"]), wall, out))
    outcomes.sort(key=lambda o: o[0])
    solve, _, out = outcomes[len(outcomes) // 2]
    walls = sorted(o[1] for o in outcomes)
    run = Run("dlonet", n, tip=np.array(out["tip"], dtype=float), seconds=solve, settled=True)
    run.process_seconds = walls[len(walls) // 2]
    run.notes.append(
        f"n = {n}: dlonet {out.get('iterations')} iterations, residual {out.get('residual')}, "
        f"solve {solve:.3e} s (median of {repeats}), whole process {run.process_seconds:.3e} s"
    )
    pts = out.get("nodes") or out.get("positions")
    if isinstance(pts, list) and len(pts) == n + 1:
        run.stretch = edge_stretch(np.array(pts, dtype=float), n)
    return run


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------


def median_run(runs: list[Run]) -> Run:
    ordered = sorted(runs, key=lambda r: r.seconds)
    return ordered[len(ordered) // 2]


def tip_error(run: Run, ref: np.ndarray) -> float:
    """Relative tip deflection error, |z - z_ref| / |z_ref|."""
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
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in lscpu.splitlines() if "Model name" in ln), "?")
    except OSError:
        model = platform.processor() or "?"
    return f"{model}, {os.cpu_count()} logical CPUs (shared with other jobs), {platform.system()} {platform.release()}"


def fmt_ratio(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.3g}"


def report(ref: np.ndarray, results: dict[int, dict[str, Run]], header: list[str], notes: list[str]) -> str:
    lines = list(header)
    lines += [
        "",
        f"Reference tip (planar elastica, collocation checked by shooting): x = {ref[0]:.6f} m, z = {ref[2]:.6f} m.",
        "",
        "| n | simulator | tip x (m) | tip z (m) | tip error (%) | wall time to settle (s) "
        "| time ratio peer/dlonet | error ratio peer/dlonet | settled | max segment stretch |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    summary = []
    for n, by_sim in results.items():
        base = by_sim.get("dlonet")
        for name in ("PyElastica", "MuJoCo", "dlonet"):
            run = by_sim.get(name)
            if run is None:
                continue
            err = tip_error(run, ref)
            t_ratio = e_ratio = None
            if base is not None and name != "dlonet":
                t_ratio = run.seconds / base.seconds if base.seconds > 0 else float("inf")
                base_err = tip_error(base, ref)
                e_ratio = err / base_err if base_err > 0 else float("inf")
            stretch = "-" if run.stretch is None else f"{run.stretch:.1e}"
            lines.append(
                f"| {n} | {name} | {run.tip[0]:.6f} | {run.tip[2]:.6f} | {err * 100:.3f} | {run.seconds:.3g} "
                f"| {fmt_ratio(t_ratio)} | {fmt_ratio(e_ratio)} | {'yes' if run.settled else 'NO'} | {stretch} |"
            )
        peers = [by_sim[s] for s in ("PyElastica", "MuJoCo") if s in by_sim]
        if base is not None and peers:
            fastest = min(peers, key=lambda r: r.seconds)
            speedup = fastest.seconds / base.seconds if base.seconds > 0 else float("inf")
            err_ratio = tip_error(base, ref) / tip_error(fastest, ref)
            met = speedup >= 300 and err_ratio <= 0.1
            summary.append(
                f"- n = {n}: the faster peer is {fastest.simulator}; dlonet is {speedup:.3g} times faster "
                f"at {err_ratio:.3g} of its tip error: goal (>= 300x faster at <= 1/10 of the error) "
                f"{'met' if met else 'NOT met'}."
            )
    if summary:
        lines += ["", "Against the goal of issue 3:", ""] + summary
    lines += ["", "Notes:", ""] + [f"- {x}" for x in notes]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dlonet", help="path to the dlonet binary (omit to skip dlonet)")
    parser.add_argument("--segments", type=int, nargs="+", default=list(SEGMENTS))
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per simulator and n (median kept)")
    parser.add_argument("--dlonet-repeats", type=int, default=21)
    parser.add_argument("--skip-elastica", action="store_true")
    parser.add_argument("--output", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "RESULTS.md"))
    parser.add_argument("--command", default=None, help="the command line to record in the report")
    args = parser.parse_args()

    notes = [check_reference()]
    print(notes[0], flush=True)
    ref = reference_tip(LENGTH, EI, RHO_L, GRAVITY)

    if not args.skip_elastica:
        warm = warm_up_elastica()
        notes.append(f"PyElastica's numba kernels were compiled (or loaded from cache) before timing: {warm:.1f} s")

    results: dict[int, dict[str, Run]] = {}
    for n in args.segments:
        by_sim: dict[str, Run] = {}
        if not args.skip_elastica:
            runs = [run_elastica(n) for _ in range(args.repeats)]
            by_sim["PyElastica"] = median_run(runs)
            print(f"n = {n}: PyElastica settle times {[round(r.seconds, 2) for r in runs]} s", flush=True)
        runs = [run_mujoco(n) for _ in range(args.repeats)]
        by_sim["MuJoCo"] = median_run(runs)
        print(f"n = {n}: MuJoCo settle times {[round(r.seconds, 3) for r in runs]} s", flush=True)
        if args.dlonet:
            by_sim["dlonet"] = run_dlonet(args.dlonet, n, args.dlonet_repeats)
            print(f"n = {n}: dlonet solve {by_sim['dlonet'].seconds:.3e} s", flush=True)
        results[n] = by_sim
        for run in by_sim.values():
            notes.extend(run.notes)

    notes.append(f"MuJoCo {versions()['mujoco']}: {mujoco_has_cable_composite()}.")
    default = run_mujoco(50, MUJOCO_DEFAULT_SOLREF, MUJOCO_DEFAULT_SOLIMP)
    notes.append(
        f"MuJoCo with its default edge solref/solimp ({MUJOCO_DEFAULT_SOLREF} / {MUJOCO_DEFAULT_SOLIMP}) at n = 50: "
        f"edges stretch by up to {default.stretch * 100:.1f} % at rest and the tip error is "
        f"{tip_error(default, ref) * 100:.1f} %; the table uses {MUJOCO_EDGE_SOLREF} / {MUJOCO_EDGE_SOLIMP}."
    )

    for n in args.segments:
        runs = [run_mujoco(n, timestep=MUJOCO_FAST_TIMESTEP) for _ in range(args.repeats)]
        fast = median_run(runs)
        line = (
            f"MuJoCo at h = {MUJOCO_FAST_TIMESTEP * 1e3:g} ms instead, n = {n}: settles in {fast.seconds:.3g} s "
            f"(median of {args.repeats}), tip error {tip_error(fast, ref) * 100:.3f} %, edge stretch {fast.stretch:.1e}"
        )
        base = results[n].get("dlonet")
        if base is not None:
            line += f", {fast.seconds / base.seconds:.3g} times dlonet's time"
        notes.append(line)
        print(line, flush=True)

    ver = versions()
    command = args.command or shlex.join([sys.executable] + sys.argv)
    header = [
        "# Peers side by side: static cantilever from straight",
        "",
        f"Cantilever: L = {LENGTH} m, EI = {EI} N m^2, mass per length {RHO_L} kg/m, g = {GRAVITY} m/s^2 (-z), "
        "clamped at the origin pointing +x, started straight, brought to static equilibrium.",
        "",
        f"- date (UTC): {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M')}",
        f"- machine: {machine()}",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in ver.items()),
        f"- dlonet binary: {args.dlonet or 'not run'}" + (f" ({os.environ['DLONET_REV']})" if "DLONET_REV" in os.environ else ""),
        f"- command: `{command}`",
        "",
        "Method. Tip error = |z - z_ref| / |z_ref|. Wall time to settle: PyElastica and MuJoCo step from straight "
        f"until the tip speed stays below {SETTLE_SPEED:g} m/s over {SETTLE_CHECKS} checks {CHECK_INTERVAL:g} s "
        "of simulated time apart (model construction and JIT compilation excluded; the median of "
        f"{args.repeats} runs); dlonet: the solve's own wall time, the JSON `seconds` (median of "
        f"{args.dlonet_repeats} runs; the whole process time is in the notes). Both peers clamp the whole first "
        f"element (PyElastica: position of node 0 and director of element 0; MuJoCo: `pin id=\"0 1\"`) and use "
        f"mass-proportional damping at {DAMPING_RATE:g} 1/s. PyElastica: CosseratRod, r = {ELASTICA_RADIUS} m, "
        f"E = EI / (pi r^4 / 4), G = {ELASTICA_SHEAR_FACTOR:g} x E, AnalyticalLinearDamper, PositionVerlet. "
        f"MuJoCo: 1-D flexcomp (discrete elastic rod elasticity), r = {MUJOCO_RADIUS} m, edge equality with "
        f"solref {MUJOCO_EDGE_SOLREF} and solimp {MUJOCO_EDGE_SOLIMP}, discrete integrator, h = "
        f"{MUJOCO_TIMESTEP} s, Newton solver, point masses re-lumped to q dx (q dx / 2 at the tip).",
    ]
    text = report(ref, results, header, notes)
    print(text)
    tmp = args.output + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
