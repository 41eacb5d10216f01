"""Peer 1: MuJoCo 4.0.1's own 1D `flexcomp` rod (discrete elastic rod) on the paper's cantilever.

What 1D flex elasticity is in 4.0.1 (XMLreference, flex/elasticity): a discrete elastic rod. Point
masses sit at the vertices (flexcomp `mass` / number of points each); every interior vertex between
edges of lengths l0, l1 stores bending energy k |kb - kb0|^2 with k = E I / (l0 + l1) and
|kb| = 2 tan(phi/2) ~ phi, i.e. a hinge of stiffness E I / h on a uniform grid, I = pi r^4 / 4 of the
flex radius; torsion G J likewise. Stretching is not modelled (edge equality constraints keep the
edges at length); `implicit`/`implicitfast` are refused, `discrete` integrates the rod implicitly.

Model (scaled units, see bench/peers/__init__.py): a heavy holder on a lateral slider ("base_slide",
force-driven through actuator "drive" with the holder mass in the gear) holds the flexcomp "rod";
points 0 and 1 are pinned to the holder, which clamps the first edge (position and tangent).
dof="2d" keeps the vertices in the plane of motion (x, y slides relative to the holder).

Layouts (where the grid points sit; E = lam / I and mass per length 1 in both):
- "plain": points at -h, 0, h, ..., 1 (N elements over the tip): the obvious mapping. The tip vertex
  carries a full cell mass h and the clamp acts at the midpoint of the pinned edge, x = -h/2:
  both lower the frequencies by ~1/N each (measured: first frequency -2/N).
- "staggered": points at -h/2, h/2, ..., 1 - h/2 (cell centres): each free vertex carries the mass
  of its own cell and the pinned edge is symmetric about x = 0, so w'(0) = 0 is centred; the tip
  deflection is extrapolated linearly from the last two vertices.

Fluid drag c (= kappa) on absolute velocity: MuJoCo's inertia-box viscous model. flexcomp's
`inertiabox` sets the equivalent box side d of every vertex body; measured in 4.0.1 (a lateral
velocity v on one vertex, qfrc_passive): the viscous force is -6 pi mu d v for that cube, so with
mu = `viscosity` = 1, d = kappa h / (6 pi) gives the drag kappa h per vertex (tests/test_peers.py).
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from icsi_pipette.errors import CaseError
from icsi_pipette.models.params import Case
from icsi_pipette.results import Trace

from . import geometry

LAYOUTS = ("plain", "staggered")
HOLDER_MASS = 1.0e4  # x the rod's mass: its reaction moves the holder by ~1e-4 of a0, fed back
INTEGRATORS = ("discrete", "Euler", "RK4")


def _f(x: float) -> str:
    return f"{float(x):.17g}"


def model_xml(*, lam: float, kappa: float, elements: int, timestep: float, layout: str = "staggered",
              radius: float = 0.005, integrator: str = "discrete",
              edge_timeconst: float | None = None, stiffness_scale: float = 1.0) -> str:
    """MJCF of the holder + rod, scaled units (tip length 1, mass per length 1, EI = lam)."""
    if layout not in LAYOUTS:
        raise CaseError(f"flexcomp layout: {layout!r} is not one of {', '.join(LAYOUTS)}")
    if integrator not in INTEGRATORS:
        raise CaseError(f"flexcomp integrator: {integrator!r} is not one of {', '.join(INTEGRATORS)}")
    if elements < 2:
        raise CaseError(f"flexcomp elements: {elements} is out of range (accepted: >= 2)")
    n, h = elements, 1.0 / elements
    count = n + 2 if layout == "plain" else n + 1
    first = -h if layout == "plain" else -h / 2  # x of point 0
    centre = first + (count - 1) * h / 2  # a grid is centred on `pos`
    # flexcomp refuses spacing < 2 radius; the radius only sets I (E = lam / I keeps EI), so shrink it.
    radius = min(radius, 0.4 * h)
    young = stiffness_scale * lam / (math.pi * radius**4 / 4)
    solref = "" if edge_timeconst is None else f' solref="{_f(edge_timeconst)} 1"'
    box = kappa * h / (6 * math.pi) if kappa > 0 else 0.005
    return f"""<mujoco model="flexcomp_peer">
  <option timestep="{_f(timestep)}" integrator="{integrator}" gravity="0 0 0" viscosity="{1.0 if kappa > 0 else 0.0}"
          density="0"/>
  <worldbody>
    <body name="holder">
      <joint name="base_slide" type="slide" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="{_f(HOLDER_MASS)}" diaginertia="1e-6 1e-6 1e-6"/>
      <flexcomp name="rod" type="grid" dim="1" dof="2d" count="{count} 1 1" spacing="{_f(h)} 1 1"
                pos="{_f(centre)} 0 0" radius="{_f(radius)}" mass="{_f(count * h)}" inertiabox="{_f(box)}">
        <pin id="0 1"/>
        <edge equality="true"{solref}/>
        <elasticity young="{_f(young)}" poisson="0"/>
        <contact contype="0" conaffinity="0"/>
      </flexcomp>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive" joint="base_slide" gear="{_f(HOLDER_MASS)}"/>
  </actuator>
</mujoco>"""


class Rod:
    """A compiled flexcomp rod: model, data, and the addresses results are read by."""

    def __init__(self, xml: str, layout: str):
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.layout = layout
        m = self.model
        base = m.joint("base_slide")
        self.base_q, self.base_v = int(base.qposadr[0]), int(base.dofadr[0])
        self.drive = int(m.actuator("drive").id)
        # Lateral (y) slides of the vertex bodies, ordered along the rod.
        rows = []
        for j in range(m.njnt):
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE and j != base.id and abs(m.jnt_axis[j][1] - 1) < 1e-12:
                b = m.jnt_bodyid[j]
                rows.append((m.body_pos[b][0], int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])))
        rows.sort()
        self.x = np.array([r[0] for r in rows])  # (V,) rest abscissae of the free vertices
        self.lat_q = np.array([r[1] for r in rows])
        self.lat_v = np.array([r[2] for r in rows])

    def tip(self) -> float:
        """Absolute lateral deflection at x = 1 (model length units)."""
        q = self.data.qpos
        y = q[self.base_q] + q[self.lat_q[-2:]]
        if self.layout == "plain":
            return float(y[-1])
        x0, x1 = self.x[-2], self.x[-1]
        return float(y[-1] + (y[-1] - y[-2]) * (1.0 - x1) / (x1 - x0))


def simulate(case: Case, *, elements: int, timestep: float, layout: str = "staggered",
             integrator: str = "discrete", edge_timeconst: float | None = None,
             stiffness_scale: float = 1.0, amplitude: float | None = None,
             budget_s: float | None = None) -> Trace:
    """Tip trace of the flexcomp rod clamped to the force-driven holder.

    timestep must divide the output spacing of `case.time_grid()`. The holder is driven dead-beat:
    each step's force makes its position land on b(t_{k+1}) exactly (semi-implicit Euler:
    x' = x + dt v'), from the impulsive start v(0+) = b'(0+) with the rod at rest. budget_s (CPU seconds) stops a
    run early (Trace.meta["complete"] False, w_star NaN after the stop).
    edge_timeconst: solref time constant of the edge-length equality (default 2 dt, the stiffest a
    step resolves). MuJoCo's default 0.02 (here 0.02 forcing periods) lets the edges stretch under
    the rod's own inertia loads: at a0/L = 0.011 that alone added ~3 % to e_max (fig4_empty, N = 40).
    stiffness_scale multiplies E (see `calibrated_scale`); amplitude overrides a0/L.
    """
    g = case.groups
    if g.tip != "free" or g.zeta:
        raise CaseError(f"{case.name}: flexcomp peer: only the free tip without axial load is set up (tip = {g.tip})")
    geo = geometry(case)
    amp = geo["amplitude"] if amplitude is None else amplitude
    t_out = case.time_grid()
    spacing = float(t_out[1] - t_out[0])
    sub = round(spacing / timestep)
    if sub < 1 or abs(sub * timestep - spacing) > 1e-9 * spacing:
        raise CaseError(f"flexcomp timestep: {timestep:g} must divide the output spacing {spacing:g}")
    rod = Rod(model_xml(lam=g.lam, kappa=g.kappa, elements=elements, timestep=timestep, layout=layout,
                        radius=geo["outer_radius"], integrator=integrator,
                        edge_timeconst=2 * timestep if edge_timeconst is None else edge_timeconst,
                        stiffness_scale=stiffness_scale), layout)
    m, d = rod.model, rod.data
    base = case.base
    steps = sub * (len(t_out) - 1)
    t_steps = np.arange(steps + 1) * timestep
    b = amp * base(t_steps)
    b[0] = 0.0
    # Impulsive start: the holder jumps to b'(0+), the rod stays at rest in the world frame.
    v0 = amp * base.initial_velocity
    d.qvel[rod.base_v] = v0
    d.qvel[rod.lat_v] = -v0
    w = np.full(len(t_out), np.nan)
    w[0] = 0.0
    track = 0.0
    gear = HOLDER_MASS
    start = time.perf_counter()
    cpu0 = time.process_time()
    complete = True
    for k in range(steps):
        # Dead-beat: v_{k+1} = (b_{k+1} - x_k)/dt, force = M (v_{k+1} - v_k)/dt.
        v_next = (b[k + 1] - d.qpos[rod.base_q]) / timestep
        d.ctrl[rod.drive] = (v_next - d.qvel[rod.base_v]) / timestep * (HOLDER_MASS / gear)
        mujoco.mj_step(m, d)
        track = max(track, abs(d.qpos[rod.base_q] - b[k + 1]))
        if (k + 1) % sub == 0:
            w[(k + 1) // sub] = rod.tip()
            if budget_s is not None and time.process_time() - cpu0 > budget_s:
                complete = False
                break
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu0
    return Trace(method="flexcomp", station=1.0, t_star=t_out, w_star=w / amp, base_star=base(t_out),
                 meta={"elements": elements, "timestep": timestep, "steps": k + 1, "wall_s": wall, "cpu_s": cpu,
                       "layout": layout, "integrator": integrator, "complete": complete,
                       "tracking_error": track / amp, "nv": int(m.nv), "stiffness_scale": stiffness_scale})


CANTILEVER_K = (1.8751040687119611, 4.6940911329741745, 7.8547574382376126, 10.995540734875467)


def natural_frequency(*, lam: float, elements: int, mode: int = 1, layout: str = "staggered",
                      edge_timeconst: float | None = None, stiffness_scale: float = 1.0,
                      periods: float = 20.0, per_period: int = 1000) -> float:
    """Measured natural frequency of `mode` (1..4; rad per unit t*) of the rod on the holder (held
    still: no drive, 1e4 x the rod's mass): free vibration from the clamped-free mode-shape velocity,
    period from the tip's zero crossings. dt = T_n/per_period, `discrete` integrator (its frequency
    distortion is O((w dt)^2), 4e-6 at 1000 steps per period)."""
    k = CANTILEVER_K[mode - 1]
    wn = math.sqrt(lam) * k**2
    dt = 2 * math.pi / wn / per_period
    rod = Rod(model_xml(lam=lam, kappa=0.0, elements=elements, timestep=dt, layout=layout,
                        edge_timeconst=2 * dt if edge_timeconst is None else edge_timeconst,
                        stiffness_scale=stiffness_scale), layout)
    m, d = rod.model, rod.data
    s = (math.cosh(k) + math.cos(k)) / (math.sinh(k) + math.sin(k))
    x = rod.x
    shape = np.cosh(k * x) - np.cos(k * x) - s * (np.sinh(k * x) - np.sin(k * x))
    d.qvel[rod.lat_v] = 1e-4 * shape
    n = int(periods * per_period)
    y = np.empty(n)
    for i in range(n):
        mujoco.mj_step(m, d)
        y[i] = rod.tip() - d.qpos[rod.base_q]
    t = (np.arange(n) + 1) * dt
    i = np.where(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    tz = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return float(math.pi / np.mean(np.diff(tz)))


def calibrated_scale(*, lam: float, elements: int, layout: str = "staggered", periods: float = 10.0,
                     per_period: int = 500) -> float:
    """E multiplier that puts the measured first frequency on sqrt(lam) k_1^2: (w_exact / w_meas)^2
    (frequency ~ sqrt(E) for a bending-only rod). It maps the rod's stiffness onto EI mode by mode
    only approximately: the other modes keep their own O(N^-2) errors."""
    w = natural_frequency(lam=lam, elements=elements, mode=1, layout=layout, periods=periods, per_period=per_period)
    return (math.sqrt(lam) * CANTILEVER_K[0] ** 2 / w) ** 2
