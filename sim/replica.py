"""The linearised calibrated chain stepped exactly as MuJoCo's semi-implicit Euler steps it: an
independent replica of the engine's run (benches and tests compare the two; it differs from the
engine only by the chain's geometric nonlinearity)."""

from __future__ import annotations

import numpy as np

from icsi_pipette.errors import CaseError
from icsi_pipette.models.chain import ChainCalibration
from icsi_pipette.models.params import Groups
from icsi_pipette.sim.calibration import linear_chain


def euler_tip(cal: ChainCalibration, groups: Groups, base, t_out: np.ndarray) -> np.ndarray:
    """Tip trace (len(t_out),) of the LINEARISED calibrated chain stepped exactly as MuJoCo's
    semi-implicit Euler steps it (explicit stiffness and drag kappa_model), the holder following
    base(t) exactly at the steps (second differences) after the impulsive start (hinge rates
    -M^-1 m_b v_b). For benches and tests: it reproduces the engine's trace up to the chain's
    geometric nonlinearity. t_out: uniform grid from 0 whose spacing is a multiple of cal.timestep.
    """
    dt = cal.timestep
    if dt is None:
        raise CaseError("euler_tip: the calibration has no timestep (calibrate with timestep=dt)")
    dto = float(t_out[1] - t_out[0])
    sub = int(round(dto / dt))
    if sub < 1 or abs(sub * dt - dto) > 1e-9 * dto:
        raise CaseError(f"euler_tip: output spacing {dto:g} is not a multiple of timestep {dt:g}")
    ch = linear_chain(groups, cal.length, cal.stiffness, mass=cal.mass, com=cal.com, inertia=cal.inertia)
    if ch.null is not None:
        raise CaseError("euler_tip: pinned tips are not replicated (the tip is held at 0)")
    steps = sub * (len(t_out) - 1)
    b = np.asarray(base(np.arange(steps + 1) * dt), float)
    vb = np.diff(b) / dt  # holder velocity during step k
    minv = np.linalg.inv(ch.mass)
    a_k, a_mb, a_kb = minv @ ch.stiffness, minv @ ch.m_b, minv @ ch.k_b
    km = cal.kappa_model
    q = np.zeros(len(ch.tip_row))
    v = -a_mb * vb[0]  # the impulse: zero absolute momentum, so no drag in step 0
    out = np.zeros(len(t_out))
    v_prev = vb[0]
    for k in range(steps):
        ab = 0.0 if k == 0 else (vb[k] - vb[k - 1]) / dt
        v = v + dt * (-a_k @ q - a_kb * b[k] - a_mb * ab - km * (v + a_mb * v_prev))
        q = q + dt * v
        v_prev = vb[k]
        if (k + 1) % sub == 0:
            out[(k + 1) // sub] = b[k + 1] + ch.tip_row @ q
    return out

