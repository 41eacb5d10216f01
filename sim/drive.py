"""The holder drive: controls that make the force-driven holder realise the case's base history.

The actuator `drive` (models/pipette.py) applies F = M_b ctrl - M_b w_s^2 q - 2 M_b w_s qdot (the
holder's own tiny fluid drag cancelled in the bias). MuJoCo's Euler step is semi-implicit:
v_{n+1} = v_n + dt a_n, q_{n+1} = q_n + dt v_{n+1}, so v_n = (q_n - q_{n-1}) / dt. With the
discrete references

    b_n = b(n dt),   v_n = (b_n - b_{n-1}) / dt,   a_n = (b_{n+1} - 2 b_n + b_{n-1}) / dt^2,
    ctrl_n = a_n + w_s^2 b_n + 2 w_s v_n      (b_{-1} = 0: the holder is at rest before t = 0)

an unloaded holder lands on q_n = b_n exactly; the chain's reaction (a 1e-4 perturbation of the
heavy holder) is what the servo w_s corrects. The impulsive start needs nothing special: a_0 =
b_1 / dt^2 is the discrete impulse that sets the holder moving at b_1 / dt ~ b'(0+) while the
chain, at rest, gets the mass-weighted response -M_hh^-1 M_hb of an impulse on the base.
"""

from __future__ import annotations

import numpy as np

from icsi_pipette.models.excitation import BaseMotion


def references(base: BaseMotion, *, timestep: float, steps: np.ndarray, amplitude: float) -> np.ndarray:
    """Base positions b_n in model units at the step indices `steps` (K,) -> (K,)."""
    return amplitude * base(np.asarray(steps) * timestep)


def controls(base: BaseMotion, *, timestep: float, steps: int, amplitude: float, servo_omega: float,
             start: int = 0) -> np.ndarray:
    """ctrl_n for the steps n = start..start+steps-1 (steps,), model units."""
    n = np.arange(start - 1, start + steps + 1)  # b_{n-1} .. b_{n+1}
    b = amplitude * base(np.maximum(n, 0) * timestep)
    b[n < 0] = 0.0
    prev, cur, nxt = b[:-2], b[1:-1], b[2:]
    v = (cur - prev) / timestep
    a = (nxt - 2 * cur + prev) / timestep**2
    return a + servo_omega**2 * cur + 2 * servo_omega * v
