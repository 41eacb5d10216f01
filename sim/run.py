"""Run the MuJoCo pipette: traces at stations (`trace`), and the linearised model's modes (`modes`).

The model is models/pipette.py's; the holder is driven by sim/drive.py's controls; the steps run
in C through mujoco.rollout in chunks (a progress bar on long runs). The dt divides the case's
output interval, so the output samples are simulation states (no interpolation) unless the case
fixes a dt that does not, in which case the tip is interpolated with a cubic spline.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from typing import Sequence

import mujoco
import numpy as np
from mujoco import rollout

from icsi_pipette.errors import SimulationError
from icsi_pipette.models import pipette, units
from icsi_pipette.models.case import Case, planar_only
from icsi_pipette.sim import drive
from icsi_pipette.trace import Mode, Trace

CHUNK = 20_000  # steps per rollout call: bounds memory, paces the progress bar
PROGRESS_STEPS = 200_000  # runs longer than this show a progress bar (on a terminal)
TRACKING_LIMIT = 1e-3  # max |q_base - b| in units of a0 before the run is refused
DRAG_POINTS = 3  # Gauss points per segment for the nonlinear drag (ChainDrag)
_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_INERTIA", "mjWARN_CNSTRFULL")


@dataclasses.dataclass(frozen=True)
class Run:
    """A finished simulation on the case's output grid.

    t_star: (S,); w_star: (S, K) absolute lateral deflection / a0 at `stations` (K,);
    base_star: (S,) realised holder position / a0; meta: N, dt, steps, wall time, tracking error.
    """

    t_star: np.ndarray
    stations: np.ndarray
    w_star: np.ndarray
    base_star: np.ndarray
    meta: dict
    w_z_star: np.ndarray | None = None  # 3D cases: (S, K) out-of-plane deflection / a0 (w_star is y)


STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS  # the state the runners save, restore and record


def _state_size(model: mujoco.MjModel) -> int:
    return mujoco.mj_stateSize(model, STATE)


def _get_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    state = np.empty(_state_size(model))
    mujoco.mj_getState(model, data, state, STATE)
    return state


@dataclasses.dataclass(frozen=True)
class _Clock:
    """A run's time base: dt, the model amplitude (units of the base), the drive's holder mass and
    servo frequency, the output grid t_out (S,), the step count and the output stride in steps
    (0: the output interval is no multiple of dt, the samples are interpolated)."""

    dt: float
    amp: float
    holder_mass: float
    servo_omega: float
    t_out: np.ndarray
    steps: int
    stride: int

    def meta(self, model: mujoco.MjModel, *, calibration: str, tracking_error: float, linear: bool,
             t0: float, **extra) -> dict:
        """The Trace.meta entries every runner reports (extra: the runner's own, last)."""
        return {"segments": segment_count(model), "timestep_star": self.dt, "calibration": calibration,
                "steps": self.steps, "tracking_error": tracking_error,
                "integrator": mujoco.mjtIntegrator(model.opt.integrator).name,
                "kinematics": "linear" if linear else "geometric", "model_amplitude": self.amp,
                "holder_mass": self.holder_mass, "servo_omega": self.servo_omega,
                "drag": "native" if model.nplugin else ("inertia-box" if model.opt.viscosity else "none"), **extra,
                "wall_s": time.perf_counter() - t0}


def _clock(case: Case, model: mujoco.MjModel, linear: bool) -> _Clock:
    dt = float(model.opt.timestep)
    mass_b, omega_s = drive.drive_parameters(model)
    t_out = case.time_grid()
    ratio = pipette.output_interval(case) / dt
    stride = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-6 else 0
    return _Clock(dt=dt, amp=units.units(case, linear=linear).amplitude, holder_mass=mass_b, servo_omega=omega_s,
                  t_out=t_out, steps=int(math.ceil(t_out[-1] / dt - 1e-9)), stride=stride)


def segment_count(model: mujoco.MjModel) -> int:
    """N: the bodies seg_0 .. seg_{N-1} of the chain."""
    return sum(1 for i in range(model.nbody) if model.body(i).name.startswith("seg_"))


def _layout(model: mujoco.MjModel) -> tuple[int, np.ndarray, np.ndarray]:
    """qpos addresses in the FULLPHYSICS state (time first): base, hinges (N,), segment lengths (N,)."""
    n = segment_count(model)
    base = 1 + model.joint("base_slide").qposadr[0]
    hinges = 1 + np.array([model.joint(f"hinge_{i}").qposadr[0] for i in range(n)])
    return int(base), hinges, segment_lengths(model)


def segment_lengths(model: mujoco.MjModel) -> np.ndarray:
    """(N,) segment lengths: the distance to the next segment's origin, the last one's to the tip site."""
    n = segment_count(model)
    return np.array([model.body(f"seg_{i + 1}").pos[0] for i in range(n - 1)] + [model.site("tip").pos[0]])


def lateral(states: np.ndarray, model: mujoco.MjModel, stations: np.ndarray) -> np.ndarray:
    """Exact planar kinematics: lateral position (model units) of the material points at arc
    lengths `stations` (K,) from states (T, nstate) -> (T, K)."""
    base, hinges, h = _layout(model)
    phi = np.cumsum(states[:, hinges], axis=1)  # absolute segment angles (T, N)
    ends = np.concatenate([np.zeros((len(states), 1)), np.cumsum(h * np.sin(phi), axis=1)], axis=1)
    s_nodes = np.concatenate([[0.0], np.cumsum(h)])
    out = np.empty((len(states), len(stations)))
    for k, s in enumerate(stations):
        i = int(np.clip(np.searchsorted(s_nodes, s, side="right") - 1, 0, len(h) - 1))
        out[:, k] = ends[:, i] + (s - s_nodes[i]) * np.sin(phi[:, i])
    return states[:, [base]] + out


def check_warnings(data: mujoco.MjData, where: str) -> None:
    for name in _WARNINGS:
        w = data.warning[getattr(mujoco.mjtWarning, name)]
        if w.number:
            raise SimulationError(f"MuJoCo reported {name} (DOF {w.lastinfo}, {w.number}x) {where}: the run went "
                                  f"unstable and MuJoCo reset it; lower mujoco.timestep_star or leave it automatic")


def _show_progress(steps: int, progress: bool | None) -> bool:
    if progress is not None:
        return progress
    return steps > PROGRESS_STEPS and sys.stderr.isatty() and "PYTEST_CURRENT_TEST" not in os.environ


def _progress_bar(case: Case, steps: int, progress: bool | None):
    """A tqdm bar for long runs on a terminal (None otherwise)."""
    if not _show_progress(steps, progress):
        return None
    from tqdm import tqdm

    return tqdm(total=steps, unit="step", desc=f"mujoco {case.name}", leave=False)


def simulate(case: Case, *, stations: Sequence[float] = (1.0,), segments: int | None = None,
             model: mujoco.MjModel | None = None, progress: bool | None = None, linear: bool | None = None) -> Run:
    """Drive the holder through the case's base history and record the stations (x* in [0, 1]).

    linear: displacements shrunk by units.LINEAR_SCALE (the linear PDE) or the true a0/L
    (geometric); None = pipette.KINEMATICS of the case's fidelity.
    """
    if case.tilt is not None:
        return _simulate_3d(case, stations=stations, segments=segments, model=model, progress=progress, linear=linear)
    return _simulate(case, stations=stations, segments=segments, model=model, progress=progress, linear=linear)[0]


def _kinematics(case: Case, linear: bool | None) -> bool:
    """linear kinematics: as asked, else the case's fidelity's (pipette.KINEMATICS)."""
    return pipette.KINEMATICS[case.mujoco.fidelity] == "linear" if linear is None else linear


def _stations(stations: Sequence[float]) -> np.ndarray:
    out = np.asarray(stations, dtype=float)
    if np.any((out < 0) | (out > 1)):
        raise SimulationError(f"stations {out}: must be in [0, 1] (x* = x / L)")
    return out


def _chunk(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray, ctrl: np.ndarray, *, case: Case,
           done: int, drag: "ChainDrag | None" = None) -> np.ndarray:
    """The states (k, nstate) after each of the k = len(ctrl) steps from `state` (rollout in C, or a
    Python mj_step loop when the nonlinear drag must be applied before each step); a NaN or a MuJoCo
    warning stops the run with where it happened."""
    k, dt = len(ctrl), float(model.opt.timestep)
    if drag is None:
        states = rollout.rollout(model, data, state, ctrl[None], nstep=k)[0][0]
    else:
        states = _advance_with_drag(model, data, state, ctrl, drag)
    if not np.all(np.isfinite(states)):
        raise SimulationError(f"{case.name}: NaN/Inf in the MuJoCo state after step {done} "
                              f"(dt = {dt:g}, N = {segment_count(model)}): the run diverged")
    check_warnings(data, f"in {case.name} between t* = {done * dt:.4g} and {(done + k) * dt:.4g}")
    return states


def _simulate(case: Case, *, stations: Sequence[float], segments: int | None, model: mujoco.MjModel | None,
              progress: bool | None, linear: bool | None, reaction: bool = False) -> tuple[Run, np.ndarray | None]:
    """simulate(); with reaction=True also the pinned tip's lateral reaction (S,) in model force
    units at the output samples (`pin_reaction`; needs output samples that are states)."""
    t0 = time.perf_counter()
    linear, stations = _kinematics(case, linear), _stations(stations)
    cal_name = "given model"
    if model is None:
        des = pipette.design(case, segments=segments)
        cal_name = des.calibration.source
        model = pipette.build_model(case, design=des)
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR  # we read the state, not sensors
    clk = _clock(case, model, linear)
    dt, amp, omega_s, t_out, steps, stride = clk.dt, clk.amp, clk.servo_omega, clk.t_out, clk.steps, clk.stride

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    state = _get_state(model, data)
    i_drive = model.actuator("drive").id
    base_i, _, _ = _layout(model)
    drag = ChainDrag(case, model, linear=linear) if case.drag is not None else None

    kept_t, kept_states = [0.0], [state.copy()]
    track = 0.0
    bar = _progress_bar(case, steps, progress)
    done = 0
    while done < steps:
        k = min(CHUNK, steps - done)
        ctrl = np.zeros((k, model.nu))
        ctrl[:, i_drive] = drive.controls(case.base, timestep=dt, steps=k, amplitude=amp, servo_omega=omega_s,
                                          start=done)
        states = _chunk(model, data, state, ctrl, case=case, done=done, drag=drag)
        n_idx = done + 1 + np.arange(k)
        ref = drive.references(case.base, timestep=dt, steps=n_idx, amplitude=amp)
        track = max(track, float(np.max(np.abs(states[:, base_i] - ref))) / amp)
        if stride:
            sel = np.nonzero(n_idx % stride == 0)[0]
        else:
            sel = np.arange(k)
        kept_t.extend((n_idx[sel] * dt).tolist())
        kept_states.extend(states[sel])
        state = states[-1].copy()
        done += k
        if bar is not None:
            bar.update(k)
    if bar is not None:
        bar.close()
    kept_states = np.asarray(kept_states)
    kept_t = np.asarray(kept_t)
    w_model = lateral(kept_states, model, stations)
    base_model = kept_states[:, base_i]
    if stride:
        idx = np.rint(t_out / (stride * dt)).astype(int)
        w_model, base_model = w_model[idx], base_model[idx]
    else:
        from scipy.interpolate import CubicSpline

        w_model = CubicSpline(kept_t, w_model, axis=0)(t_out)
        base_model = CubicSpline(kept_t, base_model)(t_out)
    if track > TRACKING_LIMIT:
        raise SimulationError(f"{case.name}: the holder missed the base history by {track:.3g} a0 "
                              f"(limit {TRACKING_LIMIT:g} a0); the drive cannot follow this base motion at dt = {dt:g}")
    force = None
    if reaction:
        if not stride:
            raise SimulationError(f"{case.name}: the pinned reaction needs a timestep dividing the output interval "
                                  f"{pipette.output_interval(case):g} (mujoco.timestep_star = {dt:g})")
        force = pin_reaction(model, kept_states[idx], idx * stride, case=case, amplitude=amp)
    meta = clk.meta(model, calibration=cal_name, tracking_error=track, linear=linear, t0=t0)
    return Run(t_star=t_out, stations=stations, w_star=w_model / amp,
               base_star=base_model / amp, meta=meta), force


class ChainDrag:
    """The nonlinear drag (Case.drag) on the chain as generalised forces, from the current state.

    Per segment i (absolute angle phi_i, proximal lateral velocity ydot_i), DRAG_POINTS Gauss points
    at arc length s along it move laterally (world y) with v = ydot_i + s cos(phi_i) phi_i'; the
    force per length -f(v) (units.model_drag) times the point's weight is mapped by virtual power:
    Q_base = sum F, Q_phi_k = cos(phi_k) (h_k sum_{i>k} F_i + sum_g s_kg F_kg), and hinge j gets
    sum_{k>=j} Q_phi_k (phi_k is the sum of hinges 0..k). Explicit, like MuJoCo's passive forces.
    The cumulative sums are products with triangular matrices (faster than np.cumsum at N ~ 16).
    """

    def __init__(self, case: Case, model: mujoco.MjModel, *, linear: bool):
        n = segment_count(model)
        self.a, self.b = units.model_drag_coefficients(case, linear=linear)
        self.base_v = int(model.joint("base_slide").dofadr[0])
        self.hinge_q = _contiguous([model.joint(f"hinge_{i}").qposadr[0] for i in range(n)])
        self.hinge_v = _contiguous([model.joint(f"hinge_{i}").dofadr[0] for i in range(n)])
        _, _, self.h = _layout(model)
        xg, wg = np.polynomial.legendre.leggauss(DRAG_POINTS)
        self.s = self.h[:, None] * (1 + xg[None, :]) / 2  # (N, G) arc length along each segment
        self.w = self.h[:, None] * wg[None, :] / 2
        self.cum = np.tril(np.ones((n, n)))  # phi = cum @ hinge angles
        self.before = np.tril(self.cum, -1) * self.h[None, :]  # ydot_i - ydot_0 = before @ (cos phi phi')
        self.ones = np.ones(DRAG_POINTS)

    def apply(self, data: mujoco.MjData) -> None:
        phi = self.cum @ data.qpos[self.hinge_q]
        tangential = np.cos(phi) * (self.cum @ data.qvel[self.hinge_v])  # lateral velocity per arc length
        ydot = self.before @ tangential + data.qvel[self.base_v]
        v = ydot[:, None] + self.s * tangential[:, None]
        av = np.abs(v)
        f = -(self.a * av + self.b * np.cbrt(av)) * v * self.w  # (N, G) point forces (units.model_drag)
        fi = f @ self.ones
        q_phi = np.cos(phi) * (self.before.T @ fi + (self.s * f) @ self.ones)  # before.T @ fi = h_k sum_{i>k} F_i
        data.qfrc_applied[self.base_v] = fi.sum()
        data.qfrc_applied[self.hinge_v] = self.cum.T @ q_phi


def _contiguous(addresses: list[int]) -> slice | np.ndarray:
    """A slice for consecutive addresses (cheaper to index mjData with), else the index array."""
    a = np.asarray(addresses)
    return slice(int(a[0]), int(a[-1]) + 1) if np.all(np.diff(a) == 1) else a


def _advance_with_drag(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray, ctrl: np.ndarray,
                       drag: ChainDrag) -> np.ndarray:
    """mj_step from `state` through ctrl (k, nu) with the drag applied before each step: the states
    after each step (k, nstate), as rollout returns them (rollout cannot call Python)."""
    mujoco.mj_setState(model, data, state, STATE)
    states = np.empty((len(ctrl), _state_size(model)))
    for j, u in enumerate(ctrl):
        data.ctrl[:] = u
        drag.apply(data)
        mujoco.mj_step(model, data)
        mujoco.mj_getState(model, data, states[j], STATE)
    return states


def pin_reaction(model: mujoco.MjModel, states: np.ndarray, step_index: np.ndarray, *, case: Case,
                 amplitude: float) -> np.ndarray:
    """Lateral force (S,) the pinned tip exerts on the membrane, model units, for FULLPHYSICS
    states (S, nstate) reached after step_index (S,) steps: the world-y row of the connect
    `membrane_pin` in efc_force, from mj_forward with that step's drive control (the force the
    Euler step from that state applies). efc_force acts on the tip (J = J_tip - J_anchor); the
    membrane gets its opposite."""
    eq = model.equality("membrane_pin").id
    data = mujoco.MjData(model)
    i_drive = model.actuator("drive").id
    _, omega_s = drive.drive_parameters(model)
    out = np.empty(len(states))
    for j, (state, n) in enumerate(zip(states, step_index)):
        mujoco.mj_setState(model, data, state, STATE)
        data.ctrl[i_drive] = drive.controls(case.base, timestep=model.opt.timestep, steps=1, amplitude=amplitude,
                                            servo_omega=omega_s, start=int(n))[0]
        mujoco.mj_forward(model, data)
        rows = np.nonzero((data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (data.efc_id == eq))[0]
        if len(rows) != 3:
            raise SimulationError(f"membrane_pin: expected 3 connect rows in efc data, found {len(rows)}")
        out[j] = -data.efc_force[rows[1]]  # rows: x, y, z of pos_tip - pos_anchor (world frame)
    return out


def trace(case: Case, *, station: float = 1.0, segments: int | None = None, progress: bool | None = None,
          linear: bool | None = None) -> Trace:
    """Absolute lateral deflection w*(station, t*) on case.time_grid() from the MuJoCo chain."""
    run = simulate(case, stations=(station,), segments=segments, progress=progress, linear=linear)
    return Trace(method="mujoco", station=station, t_star=run.t_star, w_star=run.w_star[:, 0],
                 base_star=run.base_star, meta=run.meta,
                 w_z_star=None if run.w_z_star is None else run.w_z_star[:, 0])


# ------------------------------------------------------------------------------ 3D chain (tilt variant)
def positions(states: np.ndarray, model: mujoco.MjModel, stations: np.ndarray) -> np.ndarray:
    """Exact 3D kinematics: world positions (T, K, 3) of the material points at arc lengths
    `stations` (K,), from the segment frames of FULLPHYSICS states (T, nstate) (mj_kinematics)."""
    h = segment_lengths(model)
    n = len(h)
    s_nodes = np.concatenate([[0.0], np.cumsum(h)])
    seg = [int(np.clip(np.searchsorted(s_nodes, s, side="right") - 1, 0, n - 1)) for s in stations]
    bodies = [model.body(f"seg_{i}").id for i in seg]
    offset = np.asarray(stations) - s_nodes[seg]
    data = mujoco.MjData(model)
    out = np.empty((len(states), len(stations), 3))
    for j, st in enumerate(states):
        mujoco.mj_setState(model, data, st, STATE)
        mujoco.mj_kinematics(model, data)
        out[j] = data.xpos[bodies] + offset[:, None] * data.xmat[bodies].reshape(-1, 3, 3)[:, :, 0]
    return out


def static_start(model: mujoco.MjModel, amplitude: float, *, iterations: int = 4) -> np.ndarray:
    """qpos of the chain's static equilibrium under the dead load membrane_load (holder at 0, at rest):
    Newton on the hinge rows of qfrc_passive + qfrc_actuator, Jacobian by central differences."""
    data = mujoco.MjData(model)
    hinges = [i for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    qa = np.array([model.jnt_qposadr[i] for i in hinges])
    va = np.array([model.jnt_dofadr[i] for i in hinges])
    i_load = model.actuator("membrane_load").id

    def residual(q: np.ndarray) -> np.ndarray:
        mujoco.mj_resetData(model, data)
        data.qpos[qa] = q
        data.ctrl[i_load] = amplitude
        mujoco.mj_forward(model, data)
        return (data.qfrc_passive + data.qfrc_actuator)[va].copy()

    q = np.zeros(len(qa))
    eps = 1e-4 * amplitude
    for _ in range(iterations):
        r = residual(q)
        jac = np.empty((len(q), len(q)))
        for k in range(len(q)):
            dq = np.zeros(len(q))
            dq[k] = eps
            jac[:, k] = (residual(q + dq) - residual(q - dq)) / (2 * eps)
        q = q - np.linalg.solve(jac, r)
    qpos = model.qpos0.copy()
    qpos[qa] = q
    return qpos


def _simulate_3d(case: Case, *, stations: Sequence[float], segments: int | None, model: mujoco.MjModel | None,
                 progress: bool | None, linear: bool | None) -> Run:
    """simulate() for a 3D case (models/pipette.py's 3D chain): two drives (y: the case's base,
    z: out_of_plane x the phase-shifted base), the chain starting at rest in its static equilibrium
    under the dead load; w_star (y) and w_z_star (z) from exact kinematics."""
    t0 = time.perf_counter()
    linear, stations = _kinematics(case, linear), _stations(stations)
    cal_name = "given model"
    if model is None:
        des = pipette.design_3d(case, segments=segments)
        cal_name = " | ".join(f"plane {j}: {d.calibration.source}" for j, d in enumerate(des, start=1))
        model = pipette.build_model(case, design=des)
    clk = _clock(case, model, linear)
    dt, amp, omega_s, t_out, steps, stride = clk.dt, clk.amp, clk.servo_omega, clk.t_out, clk.steps, clk.stride
    if not stride:
        raise SimulationError(f"{case.name}: a 3D run needs a timestep dividing the output interval "
                              f"{pipette.output_interval(case):g} (mujoco.timestep_star = {dt:g})")
    tl = case.tilt
    base_z = dataclasses.replace(case.base, phase=tl.phase)
    drives = ((model.actuator("drive").id, case.base, amp, model.joint("base_slide").qposadr[0]),
              (model.actuator("drive_z").id, base_z, amp * tl.out_of_plane, model.joint("base_slide_z").qposadr[0]))
    data = mujoco.MjData(model)
    if tl.lateral_load:
        data.qpos[:] = static_start(model, amp)
    mujoco.mj_forward(model, data)
    state = _get_state(model, data)
    kept = [state.copy()]
    track = [0.0, 0.0]
    bar = _progress_bar(case, steps, progress)
    done = 0
    while done < steps:
        k = min(CHUNK, steps - done)
        ctrl = np.zeros((k, model.nu))
        for i_act, base, a, _ in drives:
            ctrl[:, i_act] = drive.controls(base, timestep=dt, steps=k, amplitude=a, servo_omega=omega_s, start=done)
        if tl.lateral_load:
            ctrl[:, model.actuator("membrane_load").id] = amp
        states = _chunk(model, data, state, ctrl, case=case, done=done)
        n_idx = done + 1 + np.arange(k)
        for j, (_, base, a, adr) in enumerate(drives):
            ref = drive.references(base, timestep=dt, steps=n_idx, amplitude=a)
            track[j] = max(track[j], float(np.max(np.abs(states[:, 1 + adr] - ref))) / amp)
        kept.extend(states[n_idx % stride == 0])
        state = states[-1].copy()
        done += k
        if bar is not None:
            bar.update(k)
    if bar is not None:
        bar.close()
    kept = np.asarray(kept)[np.rint(t_out / (stride * dt)).astype(int)]
    if max(track) > TRACKING_LIMIT:
        raise SimulationError(f"{case.name}: the holder missed the base history by {max(track):.3g} a0 "
                              f"(limit {TRACKING_LIMIT:g} a0) at dt = {dt:g}")
    pos = positions(kept, model, stations)
    meta = clk.meta(model, calibration=cal_name, tracking_error=track[0], linear=linear, t0=t0,
                    tracking_error_z=track[1], chain="3D (two principal hinges per segment)")
    return Run(t_star=t_out, stations=stations, w_star=pos[:, :, 1] / amp,
               base_star=kept[:, 1 + drives[0][3]] / amp, meta=meta, w_z_star=pos[:, :, 2] / amp)


# ------------------------------------------------------------------------------ modes
def locked_model(case: Case, *, segments: int | None = None) -> mujoco.MjModel:
    """The pipette model with the holder welded to the world (base_slide, drive, base sensors removed)."""
    spec = pipette.build_spec(case, segments=segments)
    for name in ("base_pos", "base_vel"):
        spec.delete(spec.sensor(name))
    spec.delete(spec.actuator("drive"))
    spec.delete(spec.joint("base_slide"))
    return spec.compile()


def linearise(model: mujoco.MjModel, *, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of qacc about qpos0 at rest: (dqacc/dq, dqacc/dv), each (nv, nv).

    Every joint here is a hinge or a slide (nq = nv), so qpos perturbations are plain additions.
    """
    data = mujoco.MjData(model)
    nv = model.nv
    a_q, a_v = np.zeros((nv, nv)), np.zeros((nv, nv))
    for j in range(nv):
        for sign in (1, -1):
            for which, mat in (("q", a_q), ("v", a_v)):
                mujoco.mj_resetData(model, data)
                (data.qpos if which == "q" else data.qvel)[j] += sign * eps
                mujoco.mj_forward(model, data)
                mat[:, j] += sign * data.qacc / (2 * eps)
    return a_q, a_v


def _euler_equivalent(omega: float, drag: float, dt: float) -> tuple[float, float]:
    """The continuous mode (omega_n, kappa_n) whose exact roots exp(s dt) are the roots of
    semi-implicit Euler's modal map z^2 - (2 - c dt - w^2 dt^2) z + (1 - c dt) for a model mode
    (w, c): s_1 s_2 = omega_n^2, -(s_1 + s_2) = kappa_n, s = ln z / dt (either root pair)."""
    z = np.roots([1.0, -(2.0 - drag * dt - omega**2 * dt**2), 1.0 - drag * dt]).astype(complex)
    s = np.log(z) / dt
    return float(np.sqrt(np.abs(s[0] * s[1]))), float(-np.real(s[0] + s[1]))


def modes(case: Case, *, count: int = 10, segments: int | None = None, discrete: bool = True) -> list[Mode]:
    """Natural frequencies of the linearised MuJoCo chain (holder held), lowest first.

    omega_n from the undamped part dqacc/dq (eigenvalues -omega^2; past a flutter point |omega|);
    drag per mode from the left/right eigenvectors, c_n = y^H (-dqacc/dv) x / y^H x (= the engine's
    c for every mode when the drag is mass-proportional). discrete=True (default) reports what the
    Euler run shows: the continuous mode whose exact roots are the roots of the Euler step of
    (omega_n, c_n) (`_euler_equivalent`); damping ratio = kappa_n / (2 omega_n).
    """
    planar_only(case, "mujoco modes (3D: each principal plane, models/pipette.py plane_cases)")
    model = locked_model(case, segments=segments)
    dt = float(model.opt.timestep)
    a_q, a_v = linearise(model)
    # drop the light axial anchor of a pinned tip: no stiffness, decoupled to first order
    keep = [i for i in range(model.nv) if model.jnt_type[model.dof_jntid[i]] == mujoco.mjtJoint.mjJNT_HINGE]
    a_q, a_v = a_q[np.ix_(keep, keep)], a_v[np.ix_(keep, keep)]
    lam, right = np.linalg.eig(a_q)
    left = np.linalg.inv(right).conj().T
    omega = np.sqrt(-lam.astype(complex))
    order = np.argsort(np.abs(omega))
    out = []
    for n, i in enumerate(order[:count], start=1):
        x, y = right[:, i], left[:, i]
        c = float(np.real((y.conj() @ (-a_v) @ x) / (y.conj() @ x)))
        w = float(np.abs(omega[i]))
        if discrete:
            w, c = _euler_equivalent(w, c, dt)
        out.append(Mode(n=n, omega=w, damping_ratio=c / (2 * w)))
    return out


# ------------------------------------------------------------------------------ derived outputs
def profiles(case: Case, x: np.ndarray, *, segments: int | None = None, progress: bool | None = None) -> np.ndarray:
    """w*(x_p, t_s): (S, P) on case.time_grid() for stations x (P,) in [0, 1] (one run)."""
    planar_only(case, "mujoco profiles (3D: simulate gives w_star and w_z_star)")
    x = np.atleast_1d(np.asarray(x, dtype=float))
    return simulate(case, stations=x, segments=segments, progress=progress).w_star


def shear_force(case: Case, *, segments: int | None = None) -> dict:
    r"""Tip shear force, the columns of compare/analytic.py's shear_force: {"t_star", "force", "unit", "meta"}.

    spring: F_s = k_L a0 w*(1, t) (N for physical cases, else in units of k_L a0).
    pinned: the lateral force of the tip on the membrane, read from the engine's constraint force
    (efc_force of the equality membrane_pin, `pin_reaction`), the beam's EI a0/L^3 w*'''(1, t)
    (N for physical cases, else in units of EI a0/L^3). As in analytic.py it converges only with a
    smooth onset (an impulsive start rings every mode's shear with O(1) weight).
    """
    from icsi_pipette.errors import PipetteError

    planar_only(case, "mujoco shear_force (3D: compare/tilt.py shear_force on the traces)")
    tip = case.groups.tip
    if tip not in ("spring", "pinned"):
        raise PipetteError(f"shear_force --method mujoco: tip = {tip} carries no shear (accepted: tip = spring or pinned)")
    p = case.physical
    if tip == "spring":
        tr = trace(case, station=1.0, segments=segments)
        if p is not None:
            return {"t_star": tr.t_star, "force": units.spring_force(case, tr.w_star), "unit": "N", "meta": tr.meta}
        return {"t_star": tr.t_star, "force": tr.w_star.copy(), "unit": "k_L a0", "meta": tr.meta}
    r, force = _simulate(case, stations=(0.5,), segments=segments, model=None, progress=None, linear=None,
                         reaction=True)
    # model units: EI = lambda, L = 1 and one a0 = the model amplitude, so this is in EI a0 / L^3
    scaled = force / (case.groups.lam * r.meta["model_amplitude"])
    meta = {**r.meta, "onset": case.base.onset}
    if p is not None:
        return {"t_star": r.t_star, "force": units.tip_reaction(case, scaled), "unit": "N",
                "meta": meta}
    return {"t_star": r.t_star, "force": scaled, "unit": "EI a0/L^3", "meta": meta}
