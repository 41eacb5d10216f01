"""Peer 2: PyElastica's Cosserat rod (PyPI `pyelastica`, optional benchmark dependency).

A shearable, extensible Cosserat rod (nodes carry position and lumped mass, elements carry
directors; bending couples live on the interior Voronoi nodes), stepped with PyElastica's
symplectic PositionVerlet. Scaled units (bench/peers/__init__.py): length 1, mass per length 1 (so
density = 1/A), E = lam / I with the circle of the tube's radius of gyration (I/A of the tube, hence
its slenderness, axial and shear wave speeds), shear modulus G = E / (2 (1 + nu)) with glass
nu = 0.2 (PyElastica's default nu = 0.5 is for soft rods).

Base: a custom `ConstraintBase` prescribes node 0's position b(t) and velocity b'(t) and holds
element 0's directors, PyElastica's OneEndFixedBC with a moving base: the impulsive start is exact
(at t = 0+ node 0 moves at b'(0+), the rest of the rod is at rest). Fluid drag c on absolute
velocity: `AnalyticalLinearDamper(uniform_damping_constant=kappa)` multiplies every nodal velocity by
exp(-kappa dt) each step (dv/dt = -kappa v, i.e. force c v per length with rhoA = 1); it also damps
the element spin omega by the same rate (rotary inertia is (r/L)^2 ~ 3e-5 of the lateral: no effect
on the trace).
"""

from __future__ import annotations

import importlib.util
import math
import time

import numpy as np

from icsi_pipette.errors import CaseError, PipetteError
from icsi_pipette.models.params import Case
from icsi_pipette.results import Trace

from . import geometry

POISSON = 0.2  # glass


def available() -> bool:
    """True when pyelastica can be imported (it is an optional benchmark dependency)."""
    return importlib.util.find_spec("elastica") is not None


def version() -> str | None:
    if not available():
        return None
    from importlib.metadata import version as v

    return v("pyelastica")


def stable_timestep(*, lam: float, elements: int, radius: float) -> float:
    """Explicit stability estimate of PositionVerlet, min(2/omega_s, h/c).

    omega_s is the thickness-shear frequency of one element (its shear stiffness alpha G A against
    its rotary inertia rho I): omega_s^2 = alpha G A^2 / I = sqrt(lam)^2 (4/r^2)^2 alpha G/E with
    alpha = 4/3, G/E = 1/(2 (1 + nu)); independent of the element length, so at the tube's real
    slenderness (r ~ 0.006 L) it caps dt near 1e-5 / sqrt(lam) whatever the resolution.
    c = 2 sqrt(lam)/r is the axial wave speed (h/c: one element per step)."""
    alpha, g_over_e = 4.0 / 3.0, 1.0 / (2.0 * (1.0 + POISSON))
    omega_s = math.sqrt(lam) * 4.0 / radius**2 * math.sqrt(alpha * g_over_e)
    return min(2.0 / omega_s, (1.0 / elements) * radius / (2.0 * math.sqrt(lam)))


LAYOUTS = ("plain", "staggered")
_WARM = False


def _warm_up(ea) -> None:
    """Step a throw-away 4-element rod once, so numba's compilation (or cache load) of the rod
    kernels is not inside the first timed run."""
    global _WARM
    if _WARM:
        return

    class Tiny(ea.BaseSystemCollection):
        pass

    sim = Tiny()
    sim.append(ea.CosseratRod.straight_rod(4, np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 0, 1.0]),
                                           1.0, 0.01, 1.0, youngs_modulus=1.0, shear_modulus=0.5))
    sim.finalize()
    ea.PositionVerlet().step(sim, np.float64(0.0), np.float64(1e-6))
    _WARM = True


def _base_functions(base):
    """(b(t), b'(t)) as scalar callables: a math fast path for the decaying sine (PyElastica
    calls them four times per step; numpy's 0-d overhead would dominate the step)."""
    if base.kind == "decaying_sine" and base.onset == "impulsive":
        eta, w = base.eta, 2 * math.pi

        def pos(t):
            return math.exp(-eta * t) * math.sin(w * t)

        def vel(t):
            return math.exp(-eta * t) * (w * math.cos(w * t) - eta * math.sin(w * t))

        return pos, vel
    return (lambda t: float(base(t))), (lambda t: float(base.velocity(t)))


def simulate(case: Case, *, elements: int, timestep: float, layout: str = "staggered",
             radius_scale: float = 1.0, amplitude: float | None = None,
             budget_s: float | None = None) -> Trace:
    """Tip trace of the Cosserat rod clamped to the prescribed moving base.

    layout "plain": node 0 (clamped with element 0's directors) at x = 0, the obvious use of
    PyElastica's one-end clamp; the clamped element then stiffens the rod like a clamp at x ~ h
    (frequencies +O(1/N)). "staggered": the rod starts at x = -h/2 (element length
    h = 1/(N - 1/2)), so the clamped element is centred on x = 0 and w'(0) = 0 is centred.
    radius_scale > 1 thickens the section at fixed EI and rhoA (a shortcut: the thickness-shear
    limit on dt grows as radius^2, Timoshenko corrections as (k_n r)^2).
    timestep must divide the output spacing of `case.time_grid()`; budget_s (CPU seconds) stops a run early
    (meta["complete"] False, w_star NaN after the stop).
    """
    if not available():
        raise PipetteError("pyelastica is not installed (optional: pip install pyelastica==1.0.0)")
    import elastica as ea
    from elastica.boundary_conditions import ConstraintBase

    g = case.groups
    if g.tip != "free" or g.zeta:
        raise CaseError(f"{case.name}: elastica peer: only the free tip without axial load is set up (tip = {g.tip})")
    if elements < 4:
        raise CaseError(f"elastica elements: {elements} is out of range (accepted: >= 4, PyElastica's minimum)")
    geo = geometry(case)
    amp = geo["amplitude"] if amplitude is None else amplitude
    r = geo["gyration_radius"] * radius_scale
    if layout not in LAYOUTS:
        raise CaseError(f"elastica layout: {layout!r} is not one of {', '.join(LAYOUTS)}")
    t_out = case.time_grid()
    spacing = float(t_out[1] - t_out[0])
    sub = round(spacing / timestep)
    if sub < 1 or abs(sub * timestep - spacing) > 1e-9 * spacing:
        raise CaseError(f"elastica timestep: {timestep:g} must divide the output spacing {spacing:g}")
    area, second = math.pi * r**2, math.pi * r**4 / 4
    young = g.lam / second
    base = case.base
    b_pos, b_vel = _base_functions(base)
    h = 1.0 / elements if layout == "plain" else 1.0 / (elements - 0.5)
    x_start = 0.0 if layout == "plain" else -h / 2

    class Sim(ea.BaseSystemCollection, ea.Constraints, ea.Damping):
        pass

    class MovingClamp(ConstraintBase):
        """Node 0 follows (0, amp b(t), 0), element 0 keeps its initial directors."""

        # PyElastica passes the constrained node's position and element's directors (copies).
        def __init__(self, position: np.ndarray, directors: np.ndarray, **kwargs):
            super().__init__(**kwargs)
            self.directors = np.array(directors)

        def constrain_values(self, system, time):
            system.position_collection[0, 0] = x_start
            system.position_collection[1, 0] = amp * b_pos(time)
            system.position_collection[2, 0] = 0.0
            system.director_collection[..., 0] = self.directors

        def constrain_rates(self, system, time):
            system.velocity_collection[:, 0] = (0.0, amp * b_vel(time), 0.0)
            system.omega_collection[:, 0] = 0.0

    sim = Sim()
    rod = ea.CosseratRod.straight_rod(
        elements, np.array([x_start, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
        elements * h, r, 1.0 / area,
        youngs_modulus=young, shear_modulus=young / (2 * (1 + POISSON)))
    sim.append(rod)
    sim.constrain(rod).using(MovingClamp, constrained_position_idx=(0,), constrained_director_idx=(0,))
    if g.kappa > 0:
        sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=g.kappa, time_step=timestep)
    sim.finalize()
    stepper = ea.PositionVerlet()
    _warm_up(ea)
    steps = sub * (len(t_out) - 1)
    w = np.full(len(t_out), np.nan)
    w[0] = 0.0
    now = np.float64(0.0)
    dt = np.float64(timestep)
    complete = True
    start = time.perf_counter()
    cpu0 = time.process_time()
    k = 0
    for k in range(1, steps + 1):
        now = stepper.step(sim, now, dt)
        if k % sub == 0:
            w[k // sub] = rod.position_collection[1, -1]
            if not np.isfinite(w[k // sub]):
                complete = False  # unstable: dt above the limit
                break
            if budget_s is not None and time.process_time() - cpu0 > budget_s:
                complete = False
                break
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu0
    return Trace(method="elastica", station=1.0, t_star=t_out, w_star=w / amp, base_star=base(t_out),
                 meta={"elements": elements, "timestep": timestep, "steps": k, "wall_s": wall, "cpu_s": cpu,
                       "complete": complete, "stepper": "PositionVerlet", "radius": r, "layout": layout,
                       "pyelastica": version()})
